"""The fused engine's build: `fused_pass.c` compiled for a network's layer sizes with the system C
compiler ($CC, else cc, gcc or clang; `-O3 -march=native`), run once in a child process, and cached.

The cache is `blocked.cache_folder()`/fused, used only where it is the user's alone (else
$TMPDIR/snnpb-fused-<uid>, else a fresh private folder). Each library is keyed by the source, the
sizes, the compiler and the macros it predefines for -march=native here (so hosts whose CPUs run
other instructions never share one), named by its sha256, with a record beside it (size, sha256,
instruction sets) checked before loading; a damaged one is compiled again once, with a note.
Without a compiler the engine raises `FusedUnavailable` in one line and never falls back by itself.
Why it exists, what was measured and how it was tested: book/choices.md, The two training engines.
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
from pathlib import Path

from ..model import ModelConfig
from .blocked import cache_folder

SOURCE = Path(__file__).with_name("fused_pass.c")
BLOCK_MULTIPLE = 16  # the block size must be a multiple of the vector width L of fused_pass.c (4, 8 or 16)
FLAGS = ("-O3", "-ffp-contract=fast", "-shared", "-fPIC", "-pthread")  # always
NATIVE = ("-march=native",)  # the machine's vector instructions; dropped if the compiler refuses it
TARGETS = {
    "native": NATIVE,
    "avx2": ("-march=haswell",),
    "sse2": ("-march=x86-64",),
}  # instruction sets by name (x86-64): the tests and benchmarks also build older ones
COMPILERS = ("cc", "gcc", "clang")  # tried in this order when $CC is not set
KEEP_DAYS = 90  # libraries older than this are deleted when another is compiled (one in use is compiled again: seconds)


class FusedUnavailable(OSError):
    """The fused engine cannot be built on this machine (no C compiler, or it failed)."""


def find_compiler() -> list[str]:
    """The C compiler to build with, as a command: $CC (which may carry options, e.g. "gcc -m64"),
    else the first of cc, gcc, clang on the PATH."""
    cc = os.environ.get("CC", "").strip()
    if cc:
        return shlex.split(cc)
    for name in COMPILERS:
        path = shutil.which(name)
        if path:
            return [path]
    raise FusedUnavailable(
        "the fused engine needs a C compiler (cc, gcc or clang; or set $CC), and none was found: "
        "install one (Debian/Ubuntu: apt install gcc; macOS: xcode-select --install) "
        "or train with engine='blocked'"
    )


def _sizes(config: ModelConfig) -> tuple[int, int, int, int]:
    """(NX, NH, NVR, NMO) of fused_pass.c for these layer sizes."""
    return 1 + config.n_vi, config.n_h, config.n_vr, config.n_mo


def _compiler_version(cc: list[str]) -> str:
    return _version_of(tuple(cc))


@functools.lru_cache(maxsize=None)
def _version_of(cc: tuple[str, ...]) -> str:
    try:
        out = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError) as e:
        raise FusedUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None
    text = out.stdout or out.stderr
    return text.splitlines()[0] if text else shlex.join(cc)


# ---------------------------------------------------------------------------------------------
# The cache of compiled libraries: keyed by what the CPU runs, in a folder of the user's alone,
# each library checked against the record written when it was built
# ---------------------------------------------------------------------------------------------

RECORD = ".json"  # beside each library: its record (checksum, size, the instructions it needs)
SYMBOLS = ("snnpb_sizes", "snnpb_pass", "snnpb_row_bits", "snnpb_tanh", "snnpb_scratch_floats")  # what the kit calls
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

_TRIAL = r"""
import ctypes as c, sys
lib = c.CDLL(sys.argv[1])
missing = [name for name in sys.argv[3:] if not hasattr(lib, name)]
if missing:
    sys.exit("it lacks the functions " + ", ".join(missing))
n = (c.c_int * 5)()
lib.snnpb_sizes(n)
nx, nh, nvr, nmo, width = n
if "%d,%d,%d,%d" % (nx, nh, nvr, nmo) != sys.argv[2] or width not in (4, 8, 16):
    sys.exit("it was compiled for sizes %s, not %s" % (list(n), sys.argv[2]))
C = 64
def floats(k, value=0.0):
    return (c.c_float * k)(*[value] * k)
x, y, m = floats(nx * C, 0.5), floats(C), (c.c_uint64 * (C // width))()
lib.snnpb_row_bits(c.c_long(C // width), C, x, m)
lib.snnpb_tanh(C, x, y)
lib.snnpb_scratch_floats.restype = c.c_long
k = lib.snnpb_scratch_floats()
t, mask, sc, sct = floats(nmo * C), floats(C, 1.0), floats(nmo * (nvr + 1), 0.1), floats(nvr * nmo, 0.1)
w1, w2, w2t = floats(nh * nx, 0.1), floats(nvr * (nh + 1), 0.1), floats((nh + 1) * nvr, 0.1)
def partials():
    return [floats(nh * nx), floats(nvr * (nh + 1)), floats(nmo * (nvr + 1))]
lib.snnpb_pass(1, 1, C, m, x, t, mask, sc, sct, w1, w2, w2t, floats(k), c.c_long(k), *partials(), floats(1),
               (c.c_int * 1)(0), 1, *partials())
"""  # run by `_trial` in a child process: load a library, check its functions and sizes, run each once


class DamagedLibrary(FusedUnavailable):
    """A cached library that fails a check: it is compiled again (once)."""


class _NotCached(Exception):
    """No record (or no library) under the key: the library is compiled."""


_NOTED: set[str] = set()


def _note(text: str) -> None:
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
        _note(f"{folder} {problem}: the fused engine keeps and loads no library there")
    return problem is None


def _remove_at_exit(folder: Path, pid: int) -> None:
    if os.getpid() == pid:  # not in a forked child that exits normally
        shutil.rmtree(folder, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def _fresh_private_folder() -> Path:
    """A new folder (mode 0700) of this process alone, removed at its exit: each process compiles again."""
    folder = Path(tempfile.mkdtemp(prefix="snnpb-fused-"))
    atexit.register(_remove_at_exit, folder, os.getpid())
    return folder


def _library_folder() -> Path:
    """Where the libraries are kept: `engine.cache_folder()`/fused where it is the user's alone,
    else $TMPDIR/snnpb-fused-<uid> where that is (no link), else a fresh private folder."""
    folder = cache_folder()
    if folder is not None and _private_folder(folder / "fused"):
        return folder / "fused"
    user = os.geteuid() if hasattr(os, "geteuid") else "user"
    folder = Path(tempfile.gettempdir()) / f"snnpb-fused-{user}"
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
        raise FusedUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None
    return "\n".join(sorted(out.stdout.splitlines())) if out.returncode == 0 else None


def _accepted_flags(cc: list[str], target_flags: tuple[str, ...]) -> tuple[tuple[str, ...], str]:
    """(flags to compile with, their predefined macros): FLAGS + target_flags, or FLAGS alone where
    the compiler refuses target_flags (e.g. no -march=native: portable code, slower)."""
    macros = _predefined_macros(tuple(cc), FLAGS + target_flags)
    if macros is None and target_flags:
        portable = _predefined_macros(tuple(cc), FLAGS)
        if portable is not None:
            return FLAGS, portable
    return FLAGS + target_flags, macros or ""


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


def _trial(path: Path, sizes: tuple[int, int, int, int]) -> str | None:
    """Why the library at path cannot be used here (None where it can): loaded in a child process,
    its functions and sizes checked and each run once, so that a crash (SIGILL, SIGBUS) harms nothing."""
    if not sys.executable:
        return None
    command = [sys.executable, "-I", "-S", "-c", _TRIAL, str(path), ",".join(map(str, sizes)), *SYMBOLS]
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
def _trial_once(path: str, sizes: tuple[int, int, int, int], sha256: str) -> str | None:
    return _trial(Path(path), sizes)


def _sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def record_file(library: Path) -> Path:
    """The record beside a library (snnpb-fused-<sizes>-<key>-<sha256>.so: ...-<key>.json)."""
    return library.with_name(library.name.rsplit("-", 1)[0] + RECORD)


def _read_record(record: Path) -> dict:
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
    if not (isinstance(name, str) and name.startswith("snnpb-fused-") and name.endswith(".so") and "/" not in name):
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


def cached_library(record: Path, sizes: tuple[int, int, int, int]) -> Path:
    """The library that record names, where both are the user's alone, its size and sha256 are the
    ones recorded when it was built, and this CPU runs it: /proc/cpuinfo lists every instruction set
    recorded, else a test run in a child process succeeds. Raises _NotCached (nothing there) or
    DamagedLibrary (a check failed), naming the file and the problem."""
    entry = _read_record(record)
    library = record.with_name(entry["library"])
    try:
        _check_contents(library, entry, record)
    except FileNotFoundError:  # never built, or deleted meanwhile (`prune_libraries`)
        raise _NotCached from None
    lacking = _lacking(entry["instructions"])
    if lacking != []:
        problem = _trial_once(str(library), sizes, entry["sha256"])
        if problem:
            needs = "does not run here"
            if lacking:
                needs = f"was built for instructions this CPU lacks ({', '.join(lacking)})"
            raise DamagedLibrary(f"{library} {needs}: {problem}")
    return library


def _key(sizes: tuple[int, int, int, int], cc: list[str], target_flags: tuple[str, ...], macros: str) -> str:
    """The cache key: the source, the sizes, the flags asked for, the compiler (command and version)
    and what it predefines for those flags here (`_predefined_macros`): hosts whose CPUs run other
    instructions get other keys, whatever their CPUs are called."""
    parts = [
        SOURCE.read_bytes(),
        repr((sizes, FLAGS, tuple(target_flags), cc)).encode(),
        _compiler_version(cc).encode(),
        macros.encode(),
    ]
    return hashlib.sha256(b"\0".join(parts)).hexdigest()[:16]


def _compile(cc: list[str], flags: tuple[str, ...], defines: list[str], target: Path) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(
            [*cc, *flags, *defines, str(SOURCE), "-o", str(target)], capture_output=True, text=True, timeout=300
        )
    except (OSError, subprocess.SubprocessError) as e:
        raise FusedUnavailable(f"the C compiler {shlex.join(cc)!r} does not run: {e}") from None


def prune_libraries(folder: Path, keep_days: float = KEEP_DAYS) -> list[Path]:
    """Delete the compiled libraries and their records in `folder` written more than keep_days ago
    (each change of the source, the compiler or the CPU adds one, of some 40 KB), and the leftovers
    of compilations that were stopped, more than a day old. Returns what was deleted. A library
    that a running process has loaded stays usable there (it is mapped); the next process compiles
    it again."""
    now, gone = time.time(), []
    patterns = (("snnpb-fused-*.so", keep_days), (f"snnpb-fused-*{RECORD}", keep_days), (".snnpb-fused-*.tmp", 1))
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


def _check_built(tmp: Path, cc: list[str], macros: str, sizes: tuple[int, int, int, int]) -> None:
    """Raise FusedUnavailable, in one line, where the compiler wrote no library, an empty one, or
    one that fails its test run (`_trial`)."""
    what = shlex.join(cc)
    size = tmp.stat().st_size if tmp.exists() else None
    if not size:
        wrote = "wrote no library" if size is None else "wrote an empty library"
        raise FusedUnavailable(f"compiling the fused engine with {what!r} {wrote} ({tmp}), although it exited 0")
    problem = _trial(tmp, sizes)
    if problem:
        lacking = _lacking(_instructions(macros))
        because = f"; it was compiled for {', '.join(lacking)}, which this CPU lacks" if lacking else ""
        raise FusedUnavailable(
            f"the fused engine compiled with {what!r} cannot be used: {problem}{because}; "
            f"nothing was kept in {tmp.parent}"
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


def _compile_library(
    cc: list[str], flags: tuple[str, ...], macros: str, sizes: tuple[int, int, int, int], record: Path
) -> Path:
    """Compile, check and keep the library of record (see `build_library`)."""
    prune_libraries(record.parent)
    defines = [f"-D{name}={value}" for name, value in zip(("NX", "NH", "NVR", "NMO"), sizes, strict=True)]
    tmp = record.with_name(f".{record.stem}.so.{os.getpid()}.tmp")
    try:
        out = _compile(cc, flags, defines, tmp)
        if out.returncode != 0 and flags != FLAGS:  # e.g. an assembler without the newest instructions
            flags, macros = FLAGS, _predefined_macros(tuple(cc), FLAGS) or ""
            out = _compile(cc, flags, defines, tmp)
        if out.returncode != 0:
            raise FusedUnavailable(
                f"compiling the fused engine with {shlex.join(cc)!r} failed (GCC or Clang needed):\n"
                f"{out.stderr.strip()[-2000:]}"
            )
        _check_built(tmp, cc, macros, sizes)
        return _keep(tmp, record, cc, flags, macros)
    finally:
        tmp.unlink(missing_ok=True)


def build_library(
    sizes: tuple[int, int, int, int], target_flags: tuple[str, ...] = NATIVE, use_cache: bool = True
) -> Path:
    """The compiled fused pass for these sizes: from the cache where its record checks out
    (`cached_library`; a damaged one is compiled again, with a note saying what was wrong), else
    compiled now, run once in a child process, and kept with its record (atomically, so two
    processes building at once both end with a whole library). target_flags: the instruction set
    to compile for (default this machine's; the tests also build older ones, `TARGETS`, or () for
    the compiler's baseline)."""
    cc = find_compiler()
    _compiler_version(cc)  # says plainly if it does not run
    flags, macros = _accepted_flags(cc, tuple(target_flags))
    folder = _library_folder()
    record = folder / f"snnpb-fused-{'-'.join(map(str, sizes))}-{_key(sizes, cc, target_flags, macros)}{RECORD}"
    if use_cache:
        try:
            return cached_library(record, sizes)
        except _NotCached:
            pass
        except DamagedLibrary as e:
            _note(f"{e}: compiling it again")
    return _compile_library(cc, flags, macros, sizes, record)


def _close(lib: ctypes.CDLL) -> None:
    """Unload a library that failed its checks (so that one compiled again under its name is loaded afresh)."""
    try:
        import _ctypes

        _ctypes.dlclose(lib._handle)
    except (ImportError, AttributeError, OSError):
        pass


def _open_library(path: Path, sizes: tuple[int, int, int, int]) -> ctypes.CDLL:
    """The library at path, loaded, its functions and compiled sizes checked, their argument types set."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as e:
        raise DamagedLibrary(f"{path} cannot be loaded ({str(e).removeprefix(f'{path}: ')})") from None
    missing = [name for name in SYMBOLS if not hasattr(lib, name)]
    compiled = (ctypes.c_int * 5)()
    if not missing:
        lib.snnpb_sizes(compiled)
    if missing or tuple(compiled[:4]) != tuple(sizes) or not compiled[4] or BLOCK_MULTIPLE % compiled[4]:
        _close(lib)
        what = f"was compiled for sizes {tuple(compiled)}, not {sizes}"
        if missing:
            what = f"lacks the functions {', '.join(missing)}"
        raise DamagedLibrary(f"{path} {what}")
    lib.vector_width = compiled[4]  # L: floats per vector, samples per word of snnpb_row_bits
    lib.snnpb_scratch_floats.restype = ctypes.c_long
    lib.snnpb_pass.restype = ctypes.c_int
    lib.snnpb_pass.argtypes = (
        [ctypes.c_int] * 3
        + [ctypes.c_void_p] * 10
        + [ctypes.c_long]
        + [ctypes.c_void_p] * 5
        + [ctypes.c_int]
        + [ctypes.c_void_p] * 3
    )
    lib.snnpb_row_bits.restype = None
    lib.snnpb_row_bits.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    lib.snnpb_tanh.restype = None
    lib.snnpb_tanh.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    return lib


@functools.lru_cache(maxsize=None)
def load_library(sizes: tuple[int, int, int, int], target_flags: tuple[str, ...] = NATIVE) -> ctypes.CDLL:
    """The fused pass for these sizes, built if needed (`build_library`), loaded and checked; one
    that fails the checks once loaded is compiled again, once, and then refused in one line."""
    path = build_library(sizes, target_flags)
    try:
        return _open_library(path, sizes)
    except DamagedLibrary as e:
        _note(f"{e}: compiling it again")
    return _open_library(build_library(sizes, target_flags, use_cache=False), sizes)


def library_for(config: ModelConfig, target_flags: tuple[str, ...] = NATIVE) -> ctypes.CDLL:
    """The fused pass for this network's layer sizes; raises FusedUnavailable saying why not."""
    return load_library(_sizes(config), tuple(target_flags))


def available(config: ModelConfig | None = None) -> str | None:
    """None when the fused engine can be built here for these layer sizes, else why not."""
    try:
        library_for(config or ModelConfig())
    except (FusedUnavailable, OSError) as e:
        return str(e)
    return None
