"""Where one Block 4 iteration of the training engine spends its time: every numpy / torch call of
the worker pass (`snnpb.engines.blocked._Worker.run`), timed separately on one thread, beside the SGEMM
roofline of the iteration's FLOPs on one thread (benchmarks/bench_train.py prints the same roofline).

    python benchmarks/profile_engine.py [--setup hue-linear] [--iterations 20]

It checks itself: the timed calls must leave what the engine's own pass leaves, bit for bit.
The data are bench_train.py's synthetic ones (~100,000 samples, 21 concepts); the weights are
fixed random ones. Figures are CPU milliseconds per iteration (thread time), so other work on the
machine hurts them less than wall time; the calls' sum is a little above a plain iteration (each
call is timed alone).

It also prints a bound for any engine built from library calls, as this one is: the matrix products
alone, each timed with numpy's BLAS and with torch (its own BLAS) on the same arrays, the faster of
the two for every product. Whatever the element-wise work costs, an engine made of these calls
cannot come closer to the roofline than that.

`--compiled MODE` also times the whole pass as one function compiled by torch.compile (inductor,
which fuses the element-wise work into C++ loops; it needs a C++ compiler) on the same arrays, and
checks it against the engine's partial sums to float32 tolerance. MODE is torch.compile's mode
("default" or "max-autotune-no-cudagraphs", whose GEMM templates are specialised to the shapes); a
mode that fails to compile is reported, not raised.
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

from snnpb.engines.blocked import BlockedGradients  # noqa: E402
from snnpb.model import VALID_SETUPS, ModelConfig  # noqa: E402
from snnpb.threads import single_threaded_libraries  # noqa: E402

PRODUCTS = ["mm h", "mm vr", "mm mo", "e", "g_sc", "mm d_vr", "g_vr_h", "mm d_h", "g_h_vi"]  # the matrix products
NAMES = [
    "mm h",
    "tanh h",
    "mm vr",
    "tanh vr",
    "mm mo",
    "sub",
    "pad",
    "e",
    "g_sc",
    "mm d_vr",
    "tanh' vr",
    "g_vr_h",
    "mm d_h",
    "tanh' h",
    "g_h_vi",
]


def pass_calls(v, w_h_vi, w_vr_h, w_vr_h_t):
    """The calls of `_Worker.run` for one pass `v`, in order, as zero-argument functions."""
    tb = torch.ops.aten.tanh_backward.grad_input
    h, vr, hb, vrb, r, d_vr, d_h = v["h"], v["vr"], v["hb"], v["vrb"], v["r"], v["d_vr"], v["d_h"]
    return [
        lambda: np.matmul(w_h_vi, v["x"], out=h),
        lambda: np.tanh(h, out=h),
        lambda: np.matmul(w_vr_h, hb, out=vr),
        lambda: np.tanh(vr, out=vr),
        lambda: np.matmul(v["sc"], vrb, out=r),
        lambda: np.subtract(r, v["t"], out=r),
        lambda: [np.multiply(rj, mj, out=rj) for rj, mj in v["pad"]],
        lambda: np.matmul(v["r_row"], v["r_col"], out=v["e"]),
        lambda: np.matmul(r, vrb.transpose(0, 2, 1), out=v["g_sc"]),
        lambda: np.matmul(v["sc_t"], r, out=d_vr),
        lambda: tb(v["t_d_vr"], v["t_vr"], grad_input=v["t_d_vr"]),
        lambda: np.matmul(d_vr, hb.transpose(0, 2, 1), out=v["g_vr_h"]),
        lambda: np.matmul(w_vr_h_t, d_vr, out=d_h),
        lambda: tb(v["t_d_h"], v["t_h"], grad_input=v["t_d_h"]),
        lambda: np.matmul(d_h, v["x"].transpose(0, 2, 1), out=v["g_h_vi"]),
    ]


def torch_products(v, w_h_vi, w_vr_h, w_vr_h_t):
    """The same matrix products as `pass_calls` (by name), with torch.matmul on the same arrays,
    into scratch outputs of their own (the engine's buffers are left alone)."""
    t = {
        k: torch.from_numpy(np.ascontiguousarray(a))
        for k, a in dict(
            x=v["x"],
            hb=v["hb"],
            vrb=v["vrb"],
            r=v["r"],
            d_vr=v["d_vr"],
            d_h=v["d_h"],
            sc=v["sc"],
            sc_t=v["sc_t"],
            w1=w_h_vi,
            w2=w_vr_h,
            w2t=w_vr_h_t,
        ).items()
    }
    shapes = dict(
        h=v["h"].shape,
        vr=v["vr"].shape,
        r=v["r"].shape,
        e=v["e"].shape,
        g_sc=v["g_sc"].shape,
        d_vr=v["d_vr"].shape,
        g_vr_h=v["g_vr_h"].shape,
        d_h=v["d_h"].shape,
        g_h_vi=v["g_h_vi"].shape,
    )
    o = {k: torch.empty(s) for k, s in shapes.items()}
    r_row, r_col = t["r"].reshape(len(t["r"]), 1, -1), t["r"].reshape(len(t["r"]), -1, 1)
    mm = torch.matmul
    return {
        "mm h": lambda: mm(t["w1"], t["x"], out=o["h"]),
        "mm vr": lambda: mm(t["w2"], t["hb"], out=o["vr"]),
        "mm mo": lambda: mm(t["sc"], t["vrb"], out=o["r"]),
        "e": lambda: mm(r_row, r_col, out=o["e"]),
        "g_sc": lambda: mm(t["r"], t["vrb"].transpose(1, 2), out=o["g_sc"]),
        "mm d_vr": lambda: mm(t["sc_t"], t["r"], out=o["d_vr"]),
        "g_vr_h": lambda: mm(t["d_vr"], t["hb"].transpose(1, 2), out=o["g_vr_h"]),
        "mm d_h": lambda: mm(t["w2t"], t["d_vr"], out=o["d_h"]),
        "g_h_vi": lambda: mm(t["d_h"], t["x"].transpose(1, 2), out=o["g_h_vi"]),
    }


def time_calls(calls, names, iterations: int) -> dict:
    """CPU seconds per name, summed over `iterations` (after 5 warm-up ones) of every pass's calls."""
    spent = dict.fromkeys(names, 0.0)
    for it in range(5 + iterations):
        for pass_ in calls:
            for name in names:
                t0 = time.thread_time()
                pass_[name]()
                if it >= 5:
                    spent[name] += time.thread_time() - t0
    return spent


def compiled_pass(engine, w_h_vi, w_vr_h, mode: str):
    """(zero-argument function, its outputs) for the engine's whole pass over all blocks as one
    torch function compiled with torch.compile(mode=mode), forward and hand-written backward as in
    `_Worker.run` (batched over the blocks, not one pass of k blocks at a time)."""
    x, t, mask = (
        torch.from_numpy(a) for a in (engine.x, engine.t, engine.mask)
    )  # (P, 1+N_VI, C), (P, N_MO, C), (P, 1, C)
    sc = torch.from_numpy(engine.sc_blocks)  # (P, N_MO, 1+N_VR)
    w1, w2 = torch.from_numpy(w_h_vi), torch.from_numpy(w_vr_h)
    ones = torch.ones(x.shape[0], 1, x.shape[2])  # (P, 1, C) bias row

    def one_pass(x, t, mask, sc, w1, w2):
        h = torch.tanh(torch.matmul(w1, x))  # (P, N_H, C)
        hb = torch.cat([ones, h], 1)
        vr = torch.tanh(torch.matmul(w2, hb))  # (P, N_VR, C)
        vrb = torch.cat([ones, vr], 1)
        r = (torch.matmul(sc, vrb) - t) * mask  # (P, N_MO, C)
        e = (r * r).sum((1, 2))  # (P,)
        g_sc = torch.matmul(r, vrb.transpose(1, 2))
        d_vr = torch.matmul(sc[:, :, 1:].transpose(1, 2), r) * (1 - vr * vr)
        g_vr_h = torch.matmul(d_vr, hb.transpose(1, 2))
        d_h = torch.matmul(w2[:, 1:].T, d_vr) * (1 - h * h)
        g_h_vi = torch.matmul(d_h, x.transpose(1, 2))
        return g_h_vi, g_vr_h, g_sc, e

    f = torch.compile(one_pass, mode=mode)
    return lambda: f(x, t, mask, sc, w1, w2)


def time_compiled(engine, weights, mode: str, iterations: int) -> tuple[float | None, str]:
    """(CPU ms per iteration, how long compiling took) of the compiled pass, checked against the
    engine's partial sums; (None, why) when it does not compile."""
    try:
        with torch.no_grad():
            run = compiled_pass(engine, weights[0], weights[1], mode)
            t0 = time.perf_counter()
            out = run()
            compile_s = time.perf_counter() - t0
            for _ in range(3):
                run()
            spent = 0.0
            for _ in range(iterations):
                t0 = time.thread_time()
                run()
                spent += time.thread_time() - t0
    except Exception as e:  # noqa: BLE001 - a compiler bug or a missing C++ compiler is a result here
        first_line = (str(e).strip().splitlines() or [""])[0][:120]
        return None, f"failed to compile ({type(e).__name__}: {first_line})"
    mine = (engine.g_h_vi, engine.g_vr_h, engine.g_sc, engine.e_blocks.reshape(-1))
    if not all(np.allclose(o.numpy(), m, rtol=1e-3, atol=1e-3) for o, m in zip(out, mine)):
        raise SystemExit("the compiled pass does not compute what the engine computes")
    return spent / iterations * 1e3, f"compiled in {compile_s:.0f} s"


def check_against_engine(engine, weights):
    """The calls above are a copy of `_Worker.run`: they must leave the same partial gradients and
    squared residuals, bit for bit, or the profile times something the engine no longer does."""
    parts = lambda: [a.copy() for a in (engine.g_h_vi, engine.g_vr_h, engine.g_sc, engine.e_blocks)]
    profiled = parts()
    engine._workers[0].run(*weights)
    if not all(np.array_equal(a, b) for a, b in zip(profiled, parts())):
        raise SystemExit("profile_engine.py no longer matches snnpb.engines.blocked._Worker.run: update pass_calls")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--setup", default="hue-linear", choices=VALID_SETUPS)
    p.add_argument("--iterations", type=int, default=20)
    p.add_argument("--compiled", metavar="MODE", help="also time the pass compiled by torch.compile in this mode")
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
    weights = (w_h_vi, w_vr_h, w_vr_h_t)
    calls = [dict(zip(NAMES, pass_calls(v, *weights))) for v in engine._workers[0].passes]
    with single_threaded_libraries(), np.errstate(all="ignore"):
        spent = time_calls(calls, NAMES, a.iterations)
        check_against_engine(engine, weights)
        spent_torch = time_calls(
            [torch_products(v, *weights) for v in engine._workers[0].passes], PRODUCTS, a.iterations
        )
        compiled = time_compiled(engine, weights, a.compiled, a.iterations) if a.compiled else None
        _, cpu_rates = Sgemm().rates(1)
    roofline = engine.flops_per_iteration / max(cpu_rates) * 1e3
    ms = lambda seconds: seconds / a.iterations * 1e3
    total = ms(sum(spent.values()))
    products = ms(sum(spent[k] for k in PRODUCTS))
    best = ms(sum(min(spent[k], spent_torch[k]) for k in PRODUCTS))
    print(
        f"{a.setup}: blocks of {engine.block_size}, {engine.n_blocks} blocks, {engine.blocks_per_pass} per call, "
        f"{engine.flops_per_iteration / 1e6:.0f} MFLOP per iteration"
    )
    print(
        f"sum of the calls {total:.2f} ms CPU per iteration; one-thread SGEMM roofline {roofline:.2f} ms -> {total / roofline:.2f}x"
    )
    for name in NAMES:
        also = f"   torch {ms(spent_torch[name]):6.2f} ms" if name in PRODUCTS else ""
        print(f"  {name:9s} {ms(spent[name]):6.2f} ms{also}")
    print(
        f"matrix products alone: {products:.2f} ms -> {products / roofline:.2f}x the roofline (numpy, as the engine calls them); "
        f"the faster of numpy and torch for each: {best:.2f} ms -> {best / roofline:.2f}x"
    )
    print(f"element-wise calls: {total - products:.2f} ms -> {(total - products) / roofline:.2f}x the roofline")
    if compiled:
        ms_compiled, how = compiled
        timing = (
            f"{ms_compiled:.2f} ms ({how}) -> {ms_compiled / roofline:.2f}x the roofline"
            if ms_compiled is not None
            else how
        )
        print(f"the whole pass by torch.compile(mode={a.compiled!r}): {timing}")


if __name__ == "__main__":
    main()
