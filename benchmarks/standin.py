"""Standing in for an AVX2-only CPU (AMD EPYC before Zen 4, most laptops, older Intel) on an
AVX-512 machine, for bench_train.py and bench_reproduce.py.

Three libraries pick their kernels at run time, each told by a variable that must be set before
the process starts (before numpy and torch are imported):

    OPENBLAS_CORETYPE=Haswell ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2 \\
        python benchmarks/bench_train.py --fused-target avx2

numpy's OpenBLAS (the roofline's SGEMM and the blocked engine's products), PyTorch's own kernels
(tanh', the autograd baseline) and PyTorch's MKL (the baseline's products) then run their AVX2
code, and --fused-target avx2 builds the fused engine for AVX2. What it does not stand in for:
another CPU's caches, clock and memory.
"""

from __future__ import annotations

import os

AVX2_ENVIRONMENT = {
    "OPENBLAS_CORETYPE": "Haswell",
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
}  # the variables above


def instruction_limits() -> dict[str, str]:
    """Which of the variables above this process was started with, and their values."""
    return {k: os.environ[k] for k in AVX2_ENVIRONMENT if os.environ.get(k)}


def describe_limits() -> str:
    """The limits as a note for a benchmark's output: '' without any."""
    limits = instruction_limits()
    return "; kernels limited by " + " ".join(f"{k}={v}" for k, v in limits.items()) if limits else ""
