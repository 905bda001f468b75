"""C sources the kit compiles, and the cache that keeps what it compiled: the fused engine's pass
(`engines/fused_pass.c`) and the Gaussian decoder's search (`decode_search.c`).

Each source (a `Kernel`) is compiled with the system C compiler ($CC, else cc, gcc or clang;
`-O3 -march=native`), run once in a child process, and cached in `cache_folder()`/compiled, used
only where it is the user's alone (else $TMPDIR/snnpb-compiled-<uid>, else a fresh private folder).
Each library is keyed by the source, its macros, the flags, the compiler and the macros it
predefines for -march=native here (so hosts whose CPUs run other instructions never share one),
named by its sha256, with a record beside it (size, sha256, instruction sets) checked before
loading; a damaged one is compiled again once, with a note. Without a compiler `build` raises
`NativeUnavailable` in one line. Where it lives and what is safe to share: docs/results-and-caches.md.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import hashlib
import json
import os
import platform
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

NATIVE = ("-march=native",)  # the machine's vector instructions; dropped if the compiler refuses it
TARGETS = {
    "native": NATIVE,
    "avx2": ("-march=haswell",),
    "sse2": ("-march=x86-64",),
}  # instruction sets by name (x86-64): the tests and benchmarks also build older ones
COMPILERS = ("cc", "gcc", "clang")  # tried in this order when $CC is not set
KEEP_DAYS = 90  # libraries older than this are deleted when another is compiled (one in use is compiled again: seconds)


class NativeUnavailable(OSError):
    """A C source of the kit cannot be built on this machine (no C compiler, or it failed)."""


@dataclass(frozen=True)
class Kernel:
    """A C source the kit compiles, and how: its libraries are snnpb-<name>-<defines>-<key>-<sha>.so."""

    name: str  # the libraries' name after snnpb- (letters and digits)
    what: str  # what it is, in the errors' words ("the fused engine")
    source: Path  # the C file
    symbols: tuple[str, ...]  # the functions the kit calls: a library lacking one is refused
    flags: tuple[str, ...]  # always passed, before the target's instruction set
    trial: str  # Python run in a child process after TRIAL_START (`lib`; argv[2] `sizes_text`): check sizes, run once
    defines: tuple[tuple[str, int], ...] = ()  # -DNAME=value, in this order (also in the library's name)
    libraries: tuple[str, ...] = ()  # linked after the source (e.g. -lm)
    instead: str = ""  # what to do without a compiler, in the error's words

    def define_flags(self) -> list[str]:
        return [f"-D{name}={value}" for name, value in self.defines]

    def sizes_text(self) -> str:
        """The defines' values as "a,b,c" (what the trial checks the library against)."""
        return ",".join(str(value) for _, value in self.defines)


def cache_folder() -> Path | None:
    """The kit's cache of per-machine files (engine calibrations, compiled libraries):
    $SNNPB_CACHE_DIR, else $XDG_CACHE_HOME/snnpb, else ~/.cache/snnpb. None when no home folder
    is known."""
    folder = os.environ.get("SNNPB_CACHE_DIR")
    if not folder:
        base = os.environ.get("XDG_CACHE_HOME")
        if not base:
            try:
                base = str(Path.home() / ".cache")
            except RuntimeError:
                return None
        folder = os.path.join(base, "snnpb")
    return Path(folder)


def find_compiler(kernel: Kernel | None = None) -> list[str]:
    """The C compiler to build with, as a command: $CC (which may carry options, e.g. "gcc -m64"),
    else the first of cc, gcc, clang on the PATH. kernel: what needs it (for the error's words)."""
    cc = os.environ.get("CC", "").strip()
    if cc:
        return shlex.split(cc)
    for name in COMPILERS:
        path = shutil.which(name)
        if path:
            return [path]
    raise NativeUnavailable(
        f"{kernel.what if kernel else 'the kit'} needs a C compiler (cc, gcc or clang; or set $CC), and none was "
        "found: install one (Debian/Ubuntu: apt install gcc; macOS: xcode-select --install)"
        + (f" or {kernel.instead}" if kernel and kernel.instead else "")
    )


def _compiler_version(cc: list[str]) -> str:
    return _version_of(tuple(cc))


@functools.lru_cache(maxsize=None)
def _version_of(cc: tuple[str, ...]) -> str:
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError) as e:
        raise NativeUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None
    text = out.stdout or out.stderr
    return text.splitlines()[0] if text else shlex.join(cc)


# ---------------------------------------------------------------------------------------------
# The cache of compiled libraries: keyed by what the CPU runs, in a folder of the user's alone,
# each library checked against the record written when it was built
# ---------------------------------------------------------------------------------------------

RECORD = ".json"  # beside each library: its record (checksum, size, the instructions it needs)
TRIAL_START = r"""
import ctypes as c, sys
lib = c.CDLL(sys.argv[1])
missing = [name for name in sys.argv[3:] if not hasattr(lib, name)]
if missing:
    sys.exit("it lacks the functions " + ", ".join(missing))
"""  # every trial begins so: the library loaded as `lib`, its functions checked; `Kernel.trial` goes on
TRIAL_TIMEOUT_S = 60  # a new library's test run in a child process (it takes milliseconds)
CPU_FLAGS = {  # the compiler's predefined macro of an instruction set (x86) -> its name in /proc/cpuinfo
    "__SSE__": "sse",
    "__SSE2__": "sse2",
    "__SSE3__": "pni",
    "__SSSE3__": "ssse3",
    "__SSE4_1__": "sse4_1",
    "__SSE4_2__": "sse4_2",
    "__SSE4A__": "sse4a",
    "__AVX__": "avx",
    "__AVX2__": "avx2",
    "__FMA__": "fma",
    "__FMA4__": "fma4",
    "__XOP__": "xop",
    "__F16C__": "f16c",
    "__BMI__": "bmi1",
    "__BMI2__": "bmi2",
    "__LZCNT__": "abm",
    "__POPCNT__": "popcnt",
    "__MOVBE__": "movbe",
    "__ADX__": "adx",
    "__AES__": "aes",
    "__PCLMUL__": "pclmulqdq",
    "__SHA__": "sha_ni",
    "__VAES__": "vaes",
    "__VPCLMULQDQ__": "vpclmulqdq",
    "__GFNI__": "gfni",
    "__AVX512F__": "avx512f",
    "__AVX512CD__": "avx512cd",
    "__AVX512BW__": "avx512bw",
    "__AVX512DQ__": "avx512dq",
    "__AVX512VL__": "avx512vl",
    "__AVX512IFMA__": "avx512ifma",
    "__AVX512VBMI__": "avx512vbmi",
    "__AVX512VBMI2__": "avx512_vbmi2",
    "__AVX512VNNI__": "avx512_vnni",
    "__AVX512BITALG__": "avx512_bitalg",
    "__AVX512VPOPCNTDQ__": "avx512_vpopcntdq",
    "__AVX512BF16__": "avx512_bf16",
    "__AVX512FP16__": "avx512_fp16",
    "__AVXVNNI__": "avx_vnni",
}
SIGNALS = {"SIGILL": "an instruction this CPU does not have", "SIGBUS": "the file is cut short"}


class DamagedLibrary(NativeUnavailable):
    """A cached library that fails a check: it is compiled again (once)."""


class _NotCached(Exception):
    """No record (or no library) under the key: the library is compiled."""


_NOTED: set[str] = set()


def note(text: str) -> None:
    """One line on stderr, once per process."""
    if text not in _NOTED:
        _NOTED.add(text)
        print(f"note: {text}", file=sys.stderr, flush=True)


def _not_private(path: Path, follow: bool = True) -> str | None:
    """Why path is not the user's alone (None where it is): another user's, writable by its group
    or others, or (follow=False) a symbolic link. Without POSIX owners (Windows): None."""
    if not hasattr(os, "geteuid"):
        return None
    try:
        st = os.stat(path) if follow else os.lstat(path)
    except OSError as e:
        return f"cannot be examined ({e.strerror})"
    if stat.S_ISLNK(st.st_mode):
        return "is a symbolic link"
    if st.st_uid != os.geteuid():
        return f"belongs to another user (uid {st.st_uid})"
    if st.st_mode & 0o022:
        who = "others" if st.st_mode & 0o002 else "its group"
        return f"is writable by {who} (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _private_folder(folder: Path, follow: bool = True) -> bool:
    """Make folder (mode 0700) where it is missing; True where it is the user's alone, else False,
    saying why (once). False, silently, where it cannot be made."""
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError:
        return False
    problem = _not_private(folder, follow)
    if problem:
        note(f"{folder} {problem}: the kit keeps and loads no compiled library there")
    return problem is None


def _remove_at_exit(folder: Path, pid: int) -> None:
    if os.getpid() == pid:  # not in a forked child that exits normally
        shutil.rmtree(folder, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def _fresh_private_folder() -> Path:
    """A new folder (mode 0700) of this process alone, removed at its exit: each process compiles again."""
    folder = Path(tempfile.mkdtemp(prefix="snnpb-compiled-"))
    atexit.register(_remove_at_exit, folder, os.getpid())
    return folder


def _library_folder() -> Path:
    """Where the libraries are kept: `cache_folder()`/compiled where it is the user's alone,
    else $TMPDIR/snnpb-compiled-<uid> where that is (no link), else a fresh private folder."""
    folder = cache_folder()
    if folder is not None and _private_folder(folder / "compiled"):
        return folder / "compiled"
    user = os.geteuid() if hasattr(os, "geteuid") else "user"
    folder = Path(tempfile.gettempdir()) / f"snnpb-compiled-{user}"
    return folder if _private_folder(folder, follow=False) else _fresh_private_folder()


@functools.lru_cache(maxsize=None)
def _predefined_macros(cc: tuple[str, ...], flags: tuple[str, ...]) -> str | None:
    """The compiler's predefined macros for these flags, sorted lines of `-dM -E`: for -march=native
    the instruction sets, CPU family and tuning it resolves to here. None if it refuses the flags."""
    try:
        out = subprocess.run(
            [*cc, *flags, "-dM", "-E", "-x", "c", os.devnull], capture_output=True, text=True, timeout=60
        )
    except (OSError, subprocess.SubprocessError) as e:
        raise NativeUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None
    return "\n".join(sorted(out.stdout.splitlines())) if out.returncode == 0 else None


def _accepted_flags(
    cc: list[str], flags: tuple[str, ...], target_flags: tuple[str, ...]
) -> tuple[tuple[str, ...], str]:
    """(flags to compile with, their predefined macros): flags + target_flags, or flags alone where
    the compiler refuses target_flags (e.g. no -march=native: portable code, slower)."""
    macros = _predefined_macros(tuple(cc), flags + target_flags)
    if macros is None and target_flags:
        portable = _predefined_macros(tuple(cc), flags)
        if portable is not None:
            return flags, portable
    return flags + target_flags, macros or ""


def _instructions(macros: str) -> list[str]:
    """The instruction sets (as /proc/cpuinfo names them) that code compiled with these macros may use."""
    names = {line.split()[1] for line in macros.splitlines() if line.startswith("#define ") and len(line.split()) > 1}
    return sorted({flag for macro, flag in CPU_FLAGS.items() if macro in names})


@functools.lru_cache(maxsize=None)
def _cpu_flags() -> frozenset[str] | None:
    """This CPU's instruction sets from /proc/cpuinfo ("flags", x86 Linux); None where it does not say."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return None


def _lacking(instructions: list[str]) -> list[str] | None:
    """Those of instructions that /proc/cpuinfo does not list; None where it lists none at all."""
    flags = _cpu_flags()
    return None if flags is None else sorted(set(instructions) - flags)


def _trial(path: Path, kernel: Kernel) -> str | None:
    """Why the library at path cannot be used here (None where it can): loaded in a child process,
    its functions and sizes checked and each run once (`Kernel.trial`), so that a crash (SIGILL,
    SIGBUS) harms nothing."""
    if not sys.executable:
        return None
    script = TRIAL_START + kernel.trial
    command = [sys.executable, "-I", "-S", "-c", script, str(path), kernel.sizes_text(), *kernel.symbols]
    try:
        out = subprocess.run(command, capture_output=True, text=True, timeout=TRIAL_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return f"its test run did not end within {TRIAL_TIMEOUT_S} s"
    except OSError as e:
        return f"its test run could not start ({e})"
    if out.returncode < 0:
        name = signal.Signals(-out.returncode).name
        return f"its test run died of {name}" + (f" ({SIGNALS[name]})" if name in SIGNALS else "")
    if out.returncode:
        lines = out.stderr.strip().splitlines() or [f"exit status {out.returncode}"]
        return lines[-1]
    return None


@functools.lru_cache(maxsize=None)
def _trial_once(path: str, kernel: Kernel, sha256: str) -> str | None:
    return _trial(Path(path), kernel)


def _sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def record_file(library: Path) -> Path:
    """The record beside a library (snnpb-<name>-<sizes>-<key>-<sha256>.so: ...-<key>.json)."""
    return library.with_name(library.name.rsplit("-", 1)[0] + RECORD)


def _read_record(record: Path, kernel: Kernel) -> dict:
    """The record's entry; _NotCached where there is none, DamagedLibrary where it is not the kit's."""
    try:
        os.lstat(record)
    except FileNotFoundError:
        raise _NotCached from None
    except OSError as e:
        raise DamagedLibrary(f"{record} cannot be examined ({e.strerror})") from None
    problem = _not_private(record, follow=False)
    if problem:
        raise DamagedLibrary(f"{record} {problem}")
    try:
        entry = json.loads(record.read_text())
        name, size, sha, needs = entry["library"], int(entry["size"]), str(entry["sha256"]), list(entry["instructions"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise DamagedLibrary(f"{record} cannot be read ({e})") from None
    if not (
        isinstance(name, str) and name.startswith(f"snnpb-{kernel.name}-") and name.endswith(".so") and "/" not in name
    ):
        raise DamagedLibrary(f"{record} names no library of the kit ({name!r})")
    return dict(library=name, size=size, sha256=sha, instructions=[str(i) for i in needs])


def _check_contents(library: Path, entry: dict, record: Path) -> None:
    """Raise DamagedLibrary where the library is not the user's alone or not what record says."""
    os.lstat(library)
    problem = _not_private(library, follow=False)
    if problem:
        raise DamagedLibrary(f"{library} {problem}")
    size = library.stat().st_size
    if size != entry["size"]:
        raise DamagedLibrary(
            f"{library} is {size} bytes, not the {entry['size']} it had when it was built (cut short or overwritten)"
        )
    if _sha256(library) != entry["sha256"]:
        raise DamagedLibrary(f"{library} is not the library the kit built (its sha256 differs from {record.name}'s)")


def cached_library(record: Path, kernel: Kernel) -> Path:
    """The library that record names, where both are the user's alone, its size and sha256 are the
    ones recorded when it was built, and this CPU runs it: /proc/cpuinfo lists every instruction set
    recorded, else a test run in a child process succeeds. Raises _NotCached (nothing there) or
    DamagedLibrary (a check failed), naming the file and the problem."""
    entry = _read_record(record, kernel)
    library = record.with_name(entry["library"])
    try:
        _check_contents(library, entry, record)
    except FileNotFoundError:  # never built, or deleted meanwhile (`prune_libraries`)
        raise _NotCached from None
    lacking = _lacking(entry["instructions"])
    if lacking != []:
        problem = _trial_once(str(library), kernel, entry["sha256"])
        if problem:
            needs = "does not run here"
            if lacking:
                needs = f"was built for instructions this CPU lacks ({', '.join(lacking)})"
            raise DamagedLibrary(f"{library} {needs}: {problem}")
    return library


def _key(kernel: Kernel, cc: list[str], target_flags: tuple[str, ...], macros: str) -> str:
    """The cache key: the source, the sizes, the flags asked for, the compiler (command and version)
    and what it predefines for those flags here (`_predefined_macros`): hosts whose CPUs run other
    instructions get other keys, whatever their CPUs are called."""
    parts = [
        kernel.source.read_bytes(),
        repr((kernel.defines, kernel.flags, tuple(target_flags), cc)).encode(),
        _compiler_version(cc).encode(),
        macros.encode(),
    ]
    return hashlib.sha256(b"\0".join(parts)).hexdigest()[:16]


def _compile(cc: list[str], flags: tuple[str, ...], kernel: Kernel, target: Path) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(
            [*cc, *flags, *kernel.define_flags(), str(kernel.source), "-o", str(target), *kernel.libraries],
            capture_output=True,
            text=True,
            timeout=300,
        )
    except (OSError, subprocess.SubprocessError) as e:
        raise NativeUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None


def prune_libraries(folder: Path, keep_days: float = KEEP_DAYS) -> list[Path]:
    """Delete the compiled libraries and their records in `folder` written more than keep_days ago
    (each change of the source, the compiler or the CPU adds one, of some 40 KB), and the leftovers
    of compilations that were stopped, more than a day old. Returns what was deleted. A library
    that a running process has loaded stays usable there (it is mapped); the next process compiles
    it again."""
    now, gone = time.time(), []
    patterns = (("snnpb-*.so", keep_days), (f"snnpb-*{RECORD}", keep_days), (".snnpb-*.tmp", 1))
    for pattern, days in patterns:
        for path in folder.glob(pattern):
            try:
                if now - path.stat().st_mtime > days * 86400:
                    path.unlink()
                    gone.append(path)
            except OSError:  # taken by another process meanwhile, or not ours to delete
                pass
    return gone


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _check_built(tmp: Path, cc: list[str], macros: str, kernel: Kernel) -> None:
    """Raise NativeUnavailable, in one line, where the compiler wrote no library, an empty one, or
    one that fails its test run (`_trial`)."""
    what = shlex.join(cc)
    size = tmp.stat().st_size if tmp.exists() else None
    if not size:
        wrote = "wrote no library" if size is None else "wrote an empty library"
        raise NativeUnavailable(f"compiling {kernel.what} with {what!r} {wrote} ({tmp}), although it exited 0")
    problem = _trial(tmp, kernel)
    if problem:
        lacking = _lacking(_instructions(macros))
        because = f"; it was compiled for {', '.join(lacking)}, which this CPU lacks" if lacking else ""
        raise NativeUnavailable(
            f"{kernel.what} compiled with {what!r} cannot be used: {problem}{because}; nothing was kept in {tmp.parent}"
        )


def _keep(tmp: Path, record: Path, cc: list[str], flags: tuple[str, ...], macros: str) -> Path:
    """Move a checked library into the cache under its sha256, then write its record (atomically)."""
    data = tmp.read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    library = record.with_name(f"{record.stem}-{sha[:12]}.so")
    os.chmod(tmp, 0o755)
    os.replace(tmp, library)
    entry = {
        "library": library.name,
        "sha256": sha,
        "size": len(data),
        "instructions": _instructions(macros),
        "compiler": _compiler_version(cc),
        "command": shlex.join([*cc, *flags]),
        "host": platform.node(),
        "built": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    _write_atomically(record, json.dumps(entry, indent=1) + "\n")
    return library


def _compile_library(cc: list[str], flags: tuple[str, ...], macros: str, kernel: Kernel, record: Path) -> Path:
    """Compile, check and keep the library of record (see `build_library`)."""
    prune_libraries(record.parent)
    tmp = record.with_name(f".{record.stem}.so.{os.getpid()}.tmp")
    try:
        out = _compile(cc, flags, kernel, tmp)
        if out.returncode != 0 and flags != kernel.flags:  # e.g. an assembler without the newest instructions
            flags, macros = kernel.flags, _predefined_macros(tuple(cc), kernel.flags) or ""
            out = _compile(cc, flags, kernel, tmp)
        if out.returncode != 0:
            raise NativeUnavailable(
                f"compiling {kernel.what} with {shlex.join(cc)!r} failed (GCC or Clang needed):\n"
                f"{out.stderr.strip()[-2000:]}"
            )
        _check_built(tmp, cc, macros, kernel)
        return _keep(tmp, record, cc, flags, macros)
    finally:
        tmp.unlink(missing_ok=True)


def build(kernel: Kernel, target_flags: tuple[str, ...] = NATIVE, use_cache: bool = True) -> Path:
    """The compiled library of kernel: from the cache where its record checks out (`cached_library`;
    a damaged one is compiled again, with a note saying what was wrong), else compiled now, run once
    in a child process, and kept with its record (atomically, so two processes building at once
    both end with a whole library). target_flags: the instruction set to compile for (default this
    machine's; the tests also build older ones, `TARGETS`, or () for the compiler's baseline)."""
    cc = find_compiler(kernel)
    _compiler_version(cc)  # says plainly if it does not run
    flags, macros = _accepted_flags(cc, kernel.flags, tuple(target_flags))
    sizes = "".join(f"-{value}" for _, value in kernel.defines)
    record = _library_folder() / f"snnpb-{kernel.name}{sizes}-{_key(kernel, cc, target_flags, macros)}{RECORD}"
    if use_cache:
        try:
            return cached_library(record, kernel)
        except _NotCached:
            pass
        except DamagedLibrary as e:
            note(f"{e}: compiling it again")
    return _compile_library(cc, flags, macros, kernel, record)


def load(kernel: Kernel, open_library, target_flags: tuple[str, ...] = NATIVE):
    """The library of kernel, built if needed (`build`) and opened by open_library(path), which loads
    and checks it; one that fails those checks (DamagedLibrary) is compiled again, once, and then
    refused in one line."""
    path = build(kernel, target_flags)
    try:
        return open_library(path)
    except DamagedLibrary as e:
        note(f"{e}: compiling it again")
    return open_library(build(kernel, target_flags, use_cache=False))


def close_library(lib: ctypes.CDLL) -> None:
    """Unload a library that failed its checks (so that one compiled again under its name is loaded afresh)."""
    try:
        import _ctypes

        _ctypes.dlclose(lib._handle)
    except (ImportError, AttributeError, OSError):
        pass
