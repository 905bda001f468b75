"""Thread settings of the numerical libraries, for code that supplies its own parallelism.

The blocked training engine (`snnpb.engines.blocked`) runs its own worker threads, one per core; numpy's
OpenBLAS and torch's kernels would otherwise start threads of their own inside every call, and
two layers of threads fight over two cores. `single_threaded_libraries()` pins both to one thread
for the duration of a `with` block and restores the previous settings afterwards.
"""

from __future__ import annotations

import contextlib
import ctypes
import os

import torch


def _openblas_thread_functions():
    """(set, get) of every OpenBLAS loaded in this process (numpy's among them), via ctypes."""
    paths = []
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                p = line.rsplit(None, 1)[-1]
                if "openblas" in os.path.basename(p).lower() and p not in paths:
                    paths.append(p)
    except OSError:  # not Linux: leave BLAS threading alone
        return []
    found = []
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for prefix in ("scipy_openblas_", "openblas_"):
            for suffix in ("64_", ""):
                s, g = (getattr(lib, f"{prefix}{n}_num_threads{suffix}", None) for n in ("set", "get"))
                if s is not None and g is not None:
                    found.append((s, g))
                    break
            else:
                continue
            break
    return found


@contextlib.contextmanager
def blas_threads(n: int):
    """Run numpy's BLAS (OpenBLAS) on n threads for the duration of a `with` block (torch left
    alone); the previous setting is restored on exit. A no-op where OpenBLAS is not found."""
    funcs = _openblas_thread_functions()
    before = [g() for _, g in funcs]
    for s, _ in funcs:
        s(int(n))
    try:
        yield
    finally:
        for (s, _), b in zip(funcs, before):
            s(int(b))


@contextlib.contextmanager
def single_threaded_libraries():
    """Run numpy's BLAS and torch's kernels on one thread each; the previous settings are
    restored on exit."""
    torch_before = torch.get_num_threads()
    with blas_threads(1):
        torch.set_num_threads(1)
        try:
            yield
        finally:
            torch.set_num_threads(torch_before)


@contextlib.contextmanager
def single_threaded_torch():
    """Torch's kernels on one thread (numpy's BLAS left alone); restored on exit."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
