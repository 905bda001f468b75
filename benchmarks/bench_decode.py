"""Time the Gaussian decoder's two searches on the same codes: numpy (the baseline) and the compiled
search (decode_search.c), and check that they agree bit for bit.

    python benchmarks/bench_decode.py [--codes 10080] [--repeat 50]

The codes are those of one imitation-test step of one process (2 wheels x 36 interactions x 140
scenes = 10,080 by default): exact codes of speeds in [-1, 1] moved 0.4 off the curve (as trained
networks' outputs are), and near-zero ones (an untrained network's). Prints microseconds per code
for each search, the median of --repeat calls, and their ratio.
"""

import argparse
import time

import numpy as np
import torch
from standin import describe_limits

from snnpb.decoder import compiled_search, decode_gaussian, gaussian_code


def codes(n: int, seed: int = 0) -> dict[str, torch.Tensor]:
    rng = np.random.default_rng(seed)
    curve = gaussian_code(torch.from_numpy(rng.uniform(-1.0, 1.0, n))).numpy()
    return {
        "trained-like (0.4 off the curve)": torch.from_numpy(
            (curve + rng.normal(0, 0.4, curve.shape) / 5**0.5).astype(np.float32)
        ),
        "near zero (untrained)": torch.from_numpy(rng.uniform(-0.05, 0.05, (n, 5)).astype(np.float32)),
    }


def median_seconds(fn, repeat: int) -> float:
    fn()  # warm: buffers, the library
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--codes", type=int, default=10_080, help="codes per call (default: one step of the imitation test)")
    p.add_argument("--repeat", type=int, default=50)
    a = p.parse_args()
    compiled_search(required=True)  # says why not, if it cannot be built here
    print(f"{a.codes} codes per call, median of {a.repeat} calls{describe_limits()}")
    print(f"{'codes':34s}{'numpy':>12s}{'compiled':>12s}{'ratio':>8s}   same bits")
    for name, x in codes(a.codes).items():
        same = torch.equal(decode_gaussian(x, search="numpy"), decode_gaussian(x, search="compiled"))
        t = {s: median_seconds(lambda s=s, x=x: decode_gaussian(x, search=s), a.repeat) for s in ("numpy", "compiled")}
        us = {s: 1e6 * v / a.codes for s, v in t.items()}
        print(
            f"{name:34s}{us['numpy']:9.3f} us{us['compiled']:9.3f} us{t['numpy'] / t['compiled']:7.1f}x   {same}",
            flush=True,
        )


if __name__ == "__main__":
    main()
