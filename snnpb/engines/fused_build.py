"""The fused engine's build: `fused_pass.c` compiled for a network's layer sizes (`-O3
-march=native -ffp-contract=fast`), checked and cached by `snnpb.native` (`build`, the cache and
its checks, shared with the Gaussian decoder's search). Without a compiler the engine raises
`FusedUnavailable` in one line and never falls back by itself. Why it exists, what was measured
and how it was tested: book/choices.md, The two training engines.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

from ..model import ModelConfig
from ..native import NATIVE, TARGETS, DamagedLibrary, Kernel, build, close_library, find_compiler, load, record_file  # noqa: F401
from ..native import NativeUnavailable as FusedUnavailable

SOURCE = Path(__file__).with_name("fused_pass.c")
BLOCK_MULTIPLE = 16  # the block size must be a multiple of the vector width L of fused_pass.c (4, 8 or 16)
FLAGS = ("-O3", "-ffp-contract=fast", "-shared", "-fPIC", "-pthread")  # always
SYMBOLS = ("snnpb_sizes", "snnpb_pass", "snnpb_row_bits", "snnpb_tanh", "snnpb_scratch_floats")  # what the kit calls
_TRIAL = r"""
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


def kernel(sizes: tuple[int, int, int, int]) -> Kernel:
    """fused_pass.c for the layer sizes (NX, NH, NVR, NMO)."""
    return Kernel(
        name="fused",
        what="the fused engine",
        source=SOURCE,
        symbols=SYMBOLS,
        flags=FLAGS,
        trial=_TRIAL,
        defines=tuple(zip(("NX", "NH", "NVR", "NMO"), sizes, strict=True)),
        instead="train with engine='blocked'",
    )


def _sizes(config: ModelConfig) -> tuple[int, int, int, int]:
    """(NX, NH, NVR, NMO) of fused_pass.c for these layer sizes."""
    return 1 + config.n_vi, config.n_h, config.n_vr, config.n_mo


def build_library(
    sizes: tuple[int, int, int, int], target_flags: tuple[str, ...] = NATIVE, use_cache: bool = True
) -> Path:
    """The compiled fused pass for these sizes (`native.build`): from the cache where its record
    checks out, else compiled now and tried once in a child process. target_flags: the instruction
    set to compile for (default this machine's; `TARGETS`, or () for the compiler's baseline)."""
    return build(kernel(sizes), target_flags, use_cache)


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
        close_library(lib)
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
    return load(kernel(sizes), lambda path: _open_library(path, sizes), target_flags)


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
