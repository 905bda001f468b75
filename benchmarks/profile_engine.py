"""Where one Block 4 iteration of the training engine spends its time: every numpy / torch call of
the worker pass (`snnpb.engine._Worker.run`), timed separately on one thread, beside the SGEMM
roofline of the iteration's FLOPs on one thread (benchmarks/bench_train.py prints the same roofline).

    python benchmarks/profile_engine.py [--setup hue-linear] [--iterations 20]

It checks itself: the timed calls must leave what the engine's own pass leaves, bit for bit.
The data are bench_train.py's synthetic ones (~100,000 samples, 21 concepts); the weights are
fixed random ones. Figures are CPU milliseconds per iteration (thread time), so other work on the
machine hurts them less than wall time; the calls' sum is a little above a plain iteration (each
call is timed alone).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_train import Sgemm, make_data  # noqa: E402
from snnpb.engine import BlockedGradients  # noqa: E402
from snnpb.model import VALID_SETUPS, ModelConfig  # noqa: E402
from snnpb.threads import single_threaded_libraries  # noqa: E402

NAMES = ["mm h", "tanh h", "mm vr", "tanh vr", "mm mo", "sub", "pad", "e", "g_sc", "mm d_vr", "tanh' vr", "g_vr_h", "mm d_h",
         "tanh' h", "g_h_vi"]


def pass_calls(v, w_h_vi, w_vr_h, w_vr_h_t):
    """The calls of `_Worker.run` for one pass `v`, in order, as zero-argument functions."""
    tb = torch.ops.aten.tanh_backward.grad_input
    h, vr, hb, vrb, r, d_vr, d_h = v["h"], v["vr"], v["hb"], v["vrb"], v["r"], v["d_vr"], v["d_h"]
    return [lambda: np.matmul(w_h_vi, v["x"], out=h), lambda: np.tanh(h, out=h),
            lambda: np.matmul(w_vr_h, hb, out=vr), lambda: np.tanh(vr, out=vr),
            lambda: np.matmul(v["sc"], vrb, out=r), lambda: np.subtract(r, v["t"], out=r),
            lambda: [np.multiply(rj, mj, out=rj) for rj, mj in v["pad"]],
            lambda: np.matmul(v["r_row"], v["r_col"], out=v["e"]),
            lambda: np.matmul(r, vrb.transpose(0, 2, 1), out=v["g_sc"]),
            lambda: np.matmul(v["sc_t"], r, out=d_vr), lambda: tb(v["t_d_vr"], v["t_vr"], grad_input=v["t_d_vr"]),
            lambda: np.matmul(d_vr, hb.transpose(0, 2, 1), out=v["g_vr_h"]), lambda: np.matmul(w_vr_h_t, d_vr, out=d_h),
            lambda: tb(v["t_d_h"], v["t_h"], grad_input=v["t_d_h"]),
            lambda: np.matmul(d_h, v["x"].transpose(0, 2, 1), out=v["g_h_vi"])]


def check_against_engine(engine, weights):
    """The calls above are a copy of `_Worker.run`: they must leave the same partial gradients and
    squared residuals, bit for bit, or the profile times something the engine no longer does."""
    parts = lambda: [a.copy() for a in (engine.g_h_vi, engine.g_vr_h, engine.g_sc, engine.e_blocks)]
    profiled = parts()
    engine._workers[0].run(*weights)
    if not all(np.array_equal(a, b) for a, b in zip(profiled, parts())):
        raise SystemExit("profile_engine.py no longer matches snnpb.engine._Worker.run: update pass_calls")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--setup", default="hue-linear", choices=VALID_SETUPS)
    p.add_argument("--iterations", type=int, default=20)
    a = p.parse_args()
    cfg = ModelConfig(a.setup)
    vi, t, c, n_concepts = make_data(100_000, setup=a.setup)
    engine = BlockedGradients(vi.numpy(), t.numpy(), c.numpy(), n_concepts, cfg, np.float32, threads=1)
    rng = np.random.default_rng(0)
    w_h_vi = (rng.standard_normal((cfg.n_h, 1 + cfg.n_vi)) / 5).astype(np.float32)
    w_vr_h = (rng.standard_normal((cfg.n_vr, 1 + cfg.n_h)) / 4).astype(np.float32)
    engine.sc_blocks[...] = rng.standard_normal(engine.sc_blocks.shape[1:]).astype(np.float32)
    engine.sc_t_blocks[...] = engine.sc_blocks[:, :, 1:].transpose(0, 2, 1)
    w_vr_h_t = np.ascontiguousarray(w_vr_h[:, 1:].T)
    calls = [pass_calls(v, w_h_vi, w_vr_h, w_vr_h_t) for v in engine._workers[0].passes]
    spent = dict.fromkeys(NAMES, 0.0)
    with single_threaded_libraries(), np.errstate(all="ignore"):
        for it in range(5 + a.iterations):  # 5 warm-up iterations
            for pass_ in calls:
                for name, call in zip(NAMES, pass_):
                    t0 = time.thread_time()
                    call()
                    if it >= 5:
                        spent[name] += time.thread_time() - t0
        check_against_engine(engine, (w_h_vi, w_vr_h, w_vr_h_t))
        _, cpu_rates = Sgemm().rates(1)
    roofline = engine.flops_per_iteration / max(cpu_rates) * 1e3
    total = sum(spent.values()) / a.iterations * 1e3
    print(f"{a.setup}: blocks of {engine.block_size}, {engine.n_blocks} blocks, {engine.blocks_per_pass} per call, "
          f"{engine.flops_per_iteration / 1e6:.0f} MFLOP per iteration")
    print(f"sum of the calls {total:.2f} ms CPU per iteration; one-thread SGEMM roofline {roofline:.2f} ms -> {total / roofline:.2f}x")
    for name in NAMES:
        print(f"  {name:9s} {spent[name] / a.iterations * 1e3:6.2f} ms")


if __name__ == "__main__":
    main()
