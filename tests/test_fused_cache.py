"""The fused engine's cache of compiled libraries (snnpb/engines/fused_build.py): keyed by the instructions the
CPU runs, kept only in a folder of the user's own, each library checked against the record the
kit wrote when it built it; a damaged one is compiled again, and what failed is said in one line.

A library that this CPU cannot run, or one that is cut short, kills the process that loads it
(SIGILL, SIGBUS), so those tests load the cache in a child process."""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from snnpb.engines import fused_build
from snnpb.model import ModelConfig

SIZES = fused_build._sizes(ModelConfig())
KIT = str(Path(fused_build.__file__).resolve().parents[2])  # the children import this copy of the kit
NOT_HERE = fused_build.available()
needs_compiler = pytest.mark.skipif(NOT_HERE is not None, reason=f"the fused engine cannot be built here: {NOT_HERE}")


def _cpu_flags() -> set[str]:
    try:
        with open("/proc/cpuinfo") as f:
            return next((set(line.split(":", 1)[1].split()) for line in f if line.startswith("flags")), set())
    except OSError:
        return set()


X86 = __import__("platform").machine() in ("x86_64", "AMD64")
needs_a_cpu_without_avx512 = pytest.mark.skipif(
    not X86 or "avx512f" in _cpu_flags(), reason="needs an x86-64 CPU without AVX-512 (to fail here)"
)

USE = f"""
import numpy as np
from snnpb.engines import fused_build
lib = fused_build.load_library({SIZES})
x = np.linspace(-3, 3, 64, dtype=np.float32)
y = np.empty_like(x)
lib.snnpb_tanh(64, x.ctypes.data, y.ctypes.data)
assert np.abs(y - np.tanh(x)).max() < 1e-5
print(lib._name)
"""  # a child's use of the cache: load the library and run its vector code


def run_kit(code: str, **env) -> subprocess.CompletedProcess:
    """Python code in a child process with this kit and the environment (plus env)."""
    env = {**os.environ, "PYTHONPATH": KIT, **env}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)


def survived(r: subprocess.CompletedProcess) -> str:
    """Why a child failed, for an assertion's message."""
    how = f"signal {signal.Signals(-r.returncode).name}" if r.returncode < 0 else f"rc={r.returncode}"
    return f"the child died: {how}\nstdout: {r.stdout}\nstderr: {r.stderr[-3000:]}"


def one_note(text: str) -> str:
    """The one note among the lines of stderr (there must be exactly one)."""
    notes = [line for line in text.splitlines() if line.startswith("note:")]
    assert len(notes) == 1, text
    return notes[0]


def compiler() -> str:
    """The system's C compiler (its program, without options)."""
    return fused_build.find_compiler()[0]


def compile_c(code: str, out: Path, *flags: str) -> bytes:
    """A shared library from C code (or from fused_pass.c where code is None), as bytes."""
    src = out.with_suffix(".c")
    if code is None:
        src = fused_build.SOURCE
        flags = (*flags, *[f"-D{n}={v}" for n, v in zip(("NX", "NH", "NVR", "NMO"), SIZES)])
    else:
        src.write_text(code)
    subprocess.run([compiler(), *fused_build.FLAGS, *flags, str(src), "-o", str(out)], check=True, capture_output=True)
    return out.read_bytes()


def plant(library: Path, data: bytes, **record) -> None:
    """Put data in the place of a cached library; where the kit keeps a record of the library
    (the fixed kit), make the record match data, as if the kit had built it (with record's
    fields besides): then only the checks other than the checksum can find it out."""
    library.write_bytes(data)
    if not hasattr(fused_build, "record_file"):
        return
    path = fused_build.record_file(library)
    entry = json.loads(path.read_text()) if path.exists() else {"library": library.name, "instructions": []}
    entry.update(sha256=__import__("hashlib").sha256(data).hexdigest(), size=len(data), **record)
    path.write_text(json.dumps(entry))


def evil_library(tmp_path: Path, marker: Path) -> bytes:
    """A library whose constructor leaves `marker`: it ran, if the file is there."""
    code = (
        "#include <stdio.h>\n__attribute__((constructor)) static void planted(void) "
        f'{{ FILE *f = fopen("{marker}", "w"); if (f) fclose(f); }}\n'
    )
    return compile_c(code, tmp_path / "planted.so")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder of this test's own, the system's compiler, nothing loaded."""
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    fused_build.load_library.cache_clear()
    yield tmp_path / "cache"
    monkeypatch.undo()
    fused_build.load_library.cache_clear()


def fake_compiler(tmp_path: Path, body: str) -> Path:
    """A shell script standing in for the C compiler (the real one is `cc` in it)."""
    path = tmp_path / "fake-cc"
    path.write_text(f"#!/bin/sh\ncc={compiler()}\n{body}\n")
    path.chmod(0o755)
    return path


# ---- 1. keyed by what the CPU runs ----------------------------------------------------------


@needs_compiler
@needs_a_cpu_without_avx512
def test_a_host_with_other_instructions_never_shares_its_library(cache, tmp_path):
    """Two hosts share the cache (an NFS home): the same compiler, the same CPU model name, but
    -march=native means AVX-512 on one of them (here: a compiler that adds -march=x86-64-v4 when
    FAKE_AVX512_HOST is set). This host must never load the other's library."""
    cc = fake_compiler(
        tmp_path, '[ -n "$FAKE_AVX512_HOST" ] && [ "$1" != --version ] && exec $cc "$@" -march=x86-64-v4\nexec $cc "$@"'
    )
    other = run_kit(
        "from snnpb.engines import resolve_engine\nprint(resolve_engine('auto'))", CC=str(cc), FAKE_AVX512_HOST="1"
    )
    assert other.returncode == 0, survived(other)
    here = run_kit(USE, CC=str(cc))
    assert here.returncode == 0, survived(here)
    # this CPU cannot run what the AVX-512 "host" compiles: refused there plainly, and nothing is kept
    assert other.stdout.split() == ["blocked"], other.stdout
    note = one_note(other.stderr)
    assert "SIGILL" in note and "avx512f" in note
    assert len(list(cache.glob("compiled/*.so"))) == 1


@needs_compiler
@needs_a_cpu_without_avx512
def test_foreign_cpu_library_is_rebuilt_not_loaded(cache, tmp_path):
    """A cached library (with a record as an AVX-512 host writes it) built for instructions this
    CPU lacks: compiled again, with one note naming the file and the instructions; never run."""
    path = fused_build.build_library(SIZES)
    native = path.read_bytes()
    v4 = ["avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"]
    plant(path, compile_c(None, tmp_path / "foreign.so", "-march=x86-64-v4"), instructions=sorted(_cpu_flags()) + v4)
    r = run_kit(USE)
    assert r.returncode == 0, survived(r)
    assert path.read_bytes() == native
    note = one_note(r.stderr)
    assert str(path) in note and "avx512f" in note and "compiling it again" in note


@needs_compiler
def test_the_record_names_the_instructions_the_library_needs(cache):
    """Beside each library the kit records its checksum, size and the instructions that
    -march=native resolved to (as /proc/cpuinfo names them), and loads it only if they match."""
    path = fused_build.build_library(SIZES)
    entry = json.loads(fused_build.record_file(path).read_text())
    assert entry["library"] == path.name and entry["size"] == path.stat().st_size
    assert entry["sha256"] == __import__("hashlib").sha256(path.read_bytes()).hexdigest()
    if X86 and _cpu_flags():
        assert "sse2" in entry["instructions"] and set(entry["instructions"]) <= _cpu_flags()
        assert ("avx2" in entry["instructions"]) == ("avx2" in _cpu_flags())


# ---- 2. never a folder others control ---------------------------------------------------------


@needs_compiler
def test_library_in_a_folder_others_can_write_is_not_loaded(cache, tmp_path):
    """The cache folder is writable by everyone: a library planted there under the name the kit
    computes (even with a matching record) is not loaded; the kit compiles into a private folder."""
    path = fused_build.build_library(SIZES)
    path.parent.chmod(0o777)
    marker = tmp_path / "planted-code-ran"
    plant(path, evil_library(tmp_path, marker))
    r = run_kit(USE)
    assert not marker.exists(), "the planted library's code ran"
    assert r.returncode == 0, survived(r)
    assert Path(r.stdout.split()[-1]).parent != path.parent
    assert str(path.parent) in r.stderr and "writable" in r.stderr


@needs_compiler
@pytest.mark.parametrize("made_by", ["anyone (mode 777)", "another user"])
def test_a_temporary_folder_someone_else_made_is_not_used(tmp_path, made_by, monkeypatch):
    """The cache folder cannot be made (here: its parent is a file), so the kit falls back to a
    folder under $TMPDIR: one made beforehand by someone else, holding a library under the name
    the kit computes, is not used (a fresh private one is)."""
    if made_by == "another user" and os.geteuid() != 0:
        pytest.skip("making a folder another user owns needs root")
    monkeypatch.delenv("CC", raising=False)
    (tmp_path / "file").write_text("")
    env = dict(SNNPB_CACHE_DIR=str(tmp_path / "file" / "cache"), TMPDIR=str(tmp_path / "tmp"))
    shared = tmp_path / "tmp" / f"snnpb-compiled-{os.getuid()}"
    shared.mkdir(parents=True)
    shared.chmod(0o777)
    if made_by == "another user":
        shared.chmod(0o755)
        os.chown(shared, 65534, 65534)
    first = run_kit(
        f"from snnpb.engines import fused_build\np = fused_build.build_library({SIZES})\nprint(p.name)\n"
        "r = fused_build.record_file(p) if hasattr(fused_build, 'record_file') else p\n"
        "print(r.name)\nprint(r.read_text() if r.suffix == '.json' else '{}')",
        **env,
    )
    assert first.returncode == 0, survived(first)
    name, record, text = first.stdout.split("\n", 2)
    marker = tmp_path / "planted-code-ran"
    data = evil_library(tmp_path, marker)
    (shared / name).write_bytes(data)
    if record.endswith(".json"):  # a matching record planted too
        entry = dict(json.loads(text), sha256=__import__("hashlib").sha256(data).hexdigest(), size=len(data))
        (shared / record).write_text(json.dumps(entry))
    r = run_kit(USE, **env)
    assert not marker.exists(), "the planted library's code ran"
    assert r.returncode == 0, survived(r)
    assert Path(r.stdout.split()[-1]).parent != shared and str(shared) in r.stderr


# ---- 3. a damaged library is compiled again, and what failed is said --------------------------


@needs_compiler
def test_truncated_library_is_rebuilt(cache):
    path = fused_build.build_library(SIZES)
    whole = path.read_bytes()
    os.truncate(path, len(whole) // 2)
    r = run_kit(USE)
    assert r.returncode == 0, survived(r)
    assert path.read_bytes() == whole
    note = one_note(r.stderr)
    assert str(path) in note and f"{len(whole) // 2} bytes" in note and "compiling it again" in note


@needs_compiler
def test_empty_library_is_rebuilt(cache, capsys):
    path = fused_build.build_library(SIZES)
    whole = path.read_bytes()
    path.write_bytes(b"")
    assert fused_build.available() is None
    assert path.read_bytes() == whole
    note = one_note(capsys.readouterr().err)
    assert str(path) in note and "0 bytes" in note


@needs_compiler
@pytest.mark.parametrize("record", ["as it was", "matching the planted library"])
def test_missing_symbols_library_is_rebuilt(cache, tmp_path, capsys, record):
    """A library without the engine's functions in the cache (under the name of the real one):
    compiled again, not an AttributeError, under --engine auto as under fused."""
    path = fused_build.build_library(SIZES)
    whole = path.read_bytes()
    empty = compile_c("int snnpb_unrelated = 1;\n", tmp_path / "unrelated.so")
    if record == "as it was":
        path.write_bytes(empty)
    else:
        plant(path, empty)
    assert fused_build.available() is None
    lib = fused_build.load_library(SIZES)
    assert hasattr(lib, "snnpb_pass") and path.read_bytes() == whole
    note = one_note(capsys.readouterr().err)
    assert str(path) in note and "compiling it again" in note


def test_compiler_that_writes_nothing_is_a_clear_error(cache, monkeypatch, capsys):
    """$CC=true: the compiler exits 0 and writes no library. One line naming the compiler and
    what is missing; under --engine auto the blocked engine, with that line as its note."""
    from snnpb.engines import resolve_engine

    monkeypatch.setenv("CC", shutil.which("true") or "true")
    with pytest.raises(fused_build.FusedUnavailable) as e:
        fused_build.build_library(SIZES)
    message = str(e.value)
    assert "\n" not in message and "true" in message and "wrote no library" in message
    assert not [p for p in cache.glob("compiled/*") if p.suffix != ".json"] and not list(cache.glob("compiled/*.json"))
    capsys.readouterr()
    assert resolve_engine("auto") == "blocked"
    assert "wrote no library" in one_note(capsys.readouterr().err)


@needs_compiler
def test_compiler_whose_library_lacks_the_engine_is_refused_plainly(cache, tmp_path, monkeypatch):
    """A compiler that exits 0 but builds something else (here: an empty library): the kit's
    check after building names the missing functions, in one line, and keeps nothing."""
    cc = fake_compiler(
        tmp_path,
        'out=; prev=\nfor a in "$@"; do [ "$prev" = -o ] && out=$a; prev=$a; done\n'
        '[ -n "$out" ] && exec $cc -shared -fPIC -x c /dev/null -o "$out"\nexec $cc "$@"',
    )
    monkeypatch.setenv("CC", str(cc))
    why = fused_build.available()
    assert why is not None and "\n" not in why and "snnpb_pass" in why and "lacks" in why, why
    assert not list(cache.glob("compiled/*"))


@needs_compiler
def test_a_library_that_checks_out_is_loaded_without_a_note(cache, capsys):
    path = fused_build.build_library(SIZES)
    mtime = path.stat().st_mtime_ns
    lib = fused_build.load_library(SIZES)
    x = np.zeros(64, np.float32)
    lib.snnpb_tanh(64, x.ctypes.data, x.ctypes.data)
    assert lib._name == str(path) and path.stat().st_mtime_ns == mtime
    assert "note:" not in capsys.readouterr().err
