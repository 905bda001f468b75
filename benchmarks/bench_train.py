"""Speed of one full-batch iteration of Algorithm 1 (Block 4, hue + linear: 91,860 samples).

Measures, in the same run and interleaved (so a busy machine hurts all alike):
  blocked   snnpb.engines.blocked.BlockedGradients + the paper's momentum rule (`train --engine blocked`,
            the shipped networks' engine and TrainConfig's default)
  fused     snnpb.engines.fused.FusedGradients + the same rule (`train --engine fused`, and the command
            line's default, auto, where it can be built: one compiled loop; skipped, with the
            reason, where no C compiler can build it)
  roofline  the same floating-point operations as the engines' matrix products, at the
            rate of the fastest of several large square SGEMMs (numpy's BLAS, 1024^3) timed
            between the rounds: on the engine's threads (wall clock) and on one thread (CPU time)
  baseline  plain vectorised PyTorch autograd: forward with sC gathered per sample,
            loss.backward(), the same momentum update by hand
and prints milliseconds per iteration (median over many single iterations) and the ratios: to
the roofline at the fastest SGEMM of the whole run (a limit; a slow minute on a shared machine
makes the ratio worse), and, paired, each round's median over the roofline timed right after it
(the median of those ratios: a slow minute slows both sides of a pair).
Two clocks: wall time, and CPU time (all threads of this process); on a machine shared with
other work the CPU-time ratio (engine CPU time / one-thread SGEMM CPU time of the same FLOPs) is
the steadier figure, since time the scheduler gives to other processes counts in neither.

    python benchmarks/bench_train.py [--data block4|synthetic] [--engines blocked fused] [--json out.json]

An AVX2-only machine (most AMD EPYCs before Zen 4, older Intel) can be stood in for on an AVX-512
one (benchmarks/standin.py: three variables that limit numpy's and PyTorch's kernels to AVX2, set
before the process starts; the roofline line names those in effect):

    OPENBLAS_CORETYPE=Haswell ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2 \
        python benchmarks/bench_train.py --fused-target avx2

The data: Block 4's training set as `train` makes it (seed 0, 2,520 teacher sequences, made in
about 2 s), or with --data synthetic data shaped like it (--samples of them): VI as the 27-value
hue retina (9 sectors x (fraction covered, cos H, sin H), empty sectors all zero, one or two
objects in view, in sectors drawn uniformly, with no order in time), targets in [-1, 1], 21
concepts of ~4,760 samples each. The fused engine skips the products of inputs that are 0 in a
whole vector of samples; the real retina has more of them (objects stay in view from one step to
the next, mostly ahead of the robot), so it is faster on the real data than on the synthetic.
The roofline counts every product, skipped or not, and the padding of the blocks (3% on Block 4).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from standin import describe_limits, instruction_limits  # noqa: E402  (beside this script)

from snnpb.engines.fused_build import TARGETS  # noqa: E402
from snnpb.interactions import block  # noqa: E402
from snnpb.learning import WEIGHT_NAMES, PaperMomentum, TrainConfig, autograd_error, error_scale, gradient_engine  # noqa: E402
from snnpb.model import VALID_SETUPS, ModelConfig, encode_motor, init_weights  # noqa: E402
from snnpb.setups import ENGINES  # noqa: E402
from snnpb.threads import blas_threads, single_threaded_libraries  # noqa: E402


def synthetic_retina(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 27) float32 hue retina: per sector (fraction, cos H, sin H); 1-2 objects, 1-4 sectors each."""
    vi = np.zeros((n, 9, 3), np.float32)
    for obj in range(2):
        present = rng.random(n) < (1.0 if obj == 0 else 5 / 6)  # a dummy in 5 of 6 episodes
        width = rng.integers(1, 5, n)  # sectors covered
        first = rng.integers(0, 9, n)
        hue = rng.uniform(0, 2 * np.pi, n)
        frac = rng.uniform(0.05, 1.0, (n, 4))
        for j in range(4):
            s = first + j
            ok = present & (j < width) & (s < 9)
            rows = np.flatnonzero(ok)
            vi[rows, s[ok], 0] = frac[ok, j]
            vi[rows, s[ok], 1] = np.cos(hue[ok])
            vi[rows, s[ok], 2] = np.sin(hue[ok])
    return vi.reshape(n, 27)


def block4_data(setup: str = "hue-linear"):
    """Block 4's training data, as `python -m snnpb train --block 4 --seed 0` makes it."""
    from snnpb.data import generate_dataset
    from snnpb.experiment import training_arrays

    dataset = generate_dataset(block(4), seed=0)
    vi, target, concept = training_arrays(dataset, setup)
    return vi, target, concept, len(block(4))


def make_data(samples: int, seed: int = 0, setup: str = "hue-linear"):
    rng = np.random.default_rng(seed)
    n_concepts = len(block(4))  # 21
    vi = synthetic_retina(samples, rng)
    if setup == "rgb-linear":  # same geometry, 4 values per sector: fraction, R, G, B
        v = vi.reshape(samples, 9, 3)
        rgb = np.clip(0.5 + 0.5 * np.stack([v[..., 1], v[..., 2], -v[..., 1]], -1), 0, 1) * (v[..., :1] > 0)
        vi = np.concatenate([v[..., :1], rgb], -1).reshape(samples, 36).astype(np.float32)
    speeds = torch.from_numpy(rng.uniform(-1, 1, (samples, 2)).astype(np.float32))
    target = encode_motor(speeds, setup).float()
    concept = np.sort(rng.integers(0, n_concepts, samples))  # grouped by concept, ~4,760 each
    return torch.from_numpy(vi), target, torch.from_numpy(concept), n_concepts


class Fast:
    """What snnpb.learning.train does per iteration (engine 'blocked' or 'fused', paper optimiser)."""

    def __init__(
        self,
        vi,
        target,
        concept,
        n_concepts,
        cfg: ModelConfig,
        tc: TrainConfig,
        engine: str = "blocked",
        fused_flags: tuple[str, ...] | None = None,
    ):
        tc = dataclasses.replace(tc, engine=engine)
        self.engine = gradient_engine(
            vi.numpy(), target.numpy(), concept.numpy(), n_concepts, cfg, np.float32, tc, fused_flags
        )
        w = init_weights(cfg, 0)
        self.params = [w[k].numpy().copy() for k in WEIGHT_NAMES] + [np.zeros((n_concepts, cfg.n_pb), np.float32)]
        self.opt = PaperMomentum(self.params, [tc.alpha_w] * 3 + [tc.alpha_u], [tc.eta_w] * 3 + [tc.eta_u])
        self.scale = error_scale(vi.shape[0], "mean")

    def step(self) -> float:
        e, gw, gu = self.engine.error_and_gradients(*self.params, self.scale)
        self.opt.step(list(gw) + [gu])
        return e


class Baseline:
    """Plain autograd: gathered sC per sample, loss.backward(), manual momentum update."""

    def __init__(self, vi, target, concept, n_concepts, cfg: ModelConfig, tc: TrainConfig):
        self.vi, self.target, self.concept, self.cfg, self.tc = vi, target, concept, cfg, tc
        w = init_weights(cfg, 0)
        self.w = {k: w[k].clone().requires_grad_(True) for k in WEIGHT_NAMES}
        self.u = torch.zeros(n_concepts, cfg.n_pb, requires_grad=True)
        self.delta = {k: torch.zeros_like(v) for k, v in self.w.items()} | {"u": torch.zeros_like(self.u)}
        self.scale = error_scale(vi.shape[0], "mean")

    def step(self) -> float:
        e = autograd_error(self.w, self.u, self.vi, self.target, self.concept, self.cfg.n_mo, self.scale)
        e.backward()
        with torch.no_grad():
            for name, p in list(self.w.items()) + [("u", self.u)]:
                a, eta = (self.tc.alpha_u, self.tc.eta_u) if name == "u" else (self.tc.alpha_w, self.tc.eta_w)
                d = self.delta[name]
                d.mul_(1 - eta).add_(p.grad, alpha=-eta)  # Eq. (13)/(15)
                p.add_(d, alpha=a)  # Eq. (14)/(16)
                p.grad = None
        return float(e.detach())


def busy_jiffies() -> int | None:
    """CPU time (clock ticks) the whole machine spent busy so far, from /proc/stat (Linux)."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except OSError:
        return None
    return sum(v) - v[3] - v[4]  # all but idle and iowait


def time_steps(obj, n: int, cpu: list | None = None) -> list[float]:
    """Wall milliseconds of n calls of obj.step(); their CPU milliseconds (all threads) appended to `cpu`."""
    out = []
    for _ in range(n):
        c0, t0 = time.process_time(), time.perf_counter()
        obj.step()
        out.append((time.perf_counter() - t0) * 1e3)
        if cpu is not None:
            cpu.append((time.process_time() - c0) * 1e3)
    return out


class Sgemm:
    """One large square float32 product with numpy's BLAS: its rate in FLOP per second."""

    def __init__(self, n: int = 1024):
        rng = np.random.default_rng(1)
        self.a, self.b = (rng.standard_normal((n, n)).astype(np.float32) for _ in range(2))
        self.c = np.empty((n, n), np.float32)
        self.flops = 2 * n**3

    def rates(self, threads: int, repeats: int = 3) -> tuple[list[float], list[float]]:
        """(wall rates with BLAS on `threads` threads, CPU-time rates with BLAS on one thread)."""
        wall, cpu = [], []
        for lib_threads, out in ((threads, wall), (1, cpu)):
            with blas_threads(lib_threads):
                np.matmul(self.a, self.b, out=self.c)  # warm-up
                for _ in range(repeats):
                    c0, t0 = time.thread_time(), time.perf_counter()
                    np.matmul(self.a, self.b, out=self.c)
                    dt = (time.perf_counter() - t0) if out is wall else (time.thread_time() - c0)
                    out.append(self.flops / max(dt, 1e-9))
        return wall, cpu


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--data",
        choices=("block4", "synthetic"),
        default="block4",
        help="Block 4's training set (default) or synthetic data shaped like it",
    )
    ap.add_argument("--samples", type=int, default=100_000, help="samples of the synthetic data")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds of fast and baseline")
    ap.add_argument("--fast-steps", type=int, default=100, help="timed fast iterations per round")
    ap.add_argument("--baseline-steps", type=int, default=10, help="timed baseline iterations per round")
    ap.add_argument("--threads", type=int, default=0, help="worker threads of the fast engine (0: min(2, CPUs))")
    ap.add_argument(
        "--blocks-per-pass", type=int, default=0, help="blocks per numpy call (0: calibrated, cached per machine)"
    )
    ap.add_argument("--setup", default="hue-linear", choices=VALID_SETUPS)
    ap.add_argument(
        "--engines",
        nargs="+",
        default=list(ENGINES),
        choices=ENGINES,
        help="training engines to time (fused: skipped where it cannot be built)",
    )
    ap.add_argument(
        "--fused-target",
        choices=sorted(TARGETS),
        default="native",
        help="instruction set the fused engine is compiled for (native: this machine's)",
    )
    ap.add_argument("--json", type=Path, help="write the numbers to this file")
    args = ap.parse_args(argv)

    torch.set_num_threads(2)  # the baseline uses the machine's two cores through ATen/MKL
    cfg = ModelConfig(args.setup)
    tc = TrainConfig(threads=args.threads, blocks_per_pass=args.blocks_per_pass)
    vi, target, concept, n_concepts = (
        block4_data(args.setup) if args.data == "block4" else make_data(args.samples, setup=args.setup)
    )
    engines = {}
    for name in args.engines:
        if name == "fused":
            from snnpb.engines.fused_build import available

            why = available(cfg)
            if why:
                print(f"fused engine skipped: {why}")
                continue
        engines[name] = Fast(vi, target, concept, n_concepts, cfg, tc, name, TARGETS[args.fused_target])
    base = Baseline(vi, target, concept, n_concepts, cfg, tc)
    sgemm = Sgemm()
    wall_ms, cpu_ms = {k: [] for k in engines}, {k: [] for k in engines}
    base_ms, base_cpu, rate_wall, rate_cpu = [], [], [], []
    threads = max(e.engine.threads for e in engines.values())
    busy0, own0, wall0 = busy_jiffies(), sum(os.times()[:2]), time.perf_counter()
    with single_threaded_libraries():
        for fast in engines.values():
            time_steps(fast, 20)  # warm-up
    time_steps(base, 3)
    flops = next(iter(engines.values())).engine.flops_per_iteration
    paired = {k: [] for k in engines}  # per round: (wall, CPU) ratios to the roofline timed right after
    for _ in range(args.rounds):
        start = {name: len(wall_ms[name]) for name in engines}
        for name, fast in engines.items():
            with single_threaded_libraries():
                wall_ms[name] += time_steps(fast, args.fast_steps, cpu_ms[name])
        w, c = sgemm.rates(threads)
        rate_wall, rate_cpu = rate_wall + w, rate_cpu + c
        for name, k in start.items():  # this round's medians over this round's roofline
            paired[name].append(
                (
                    statistics.median(wall_ms[name][k:]) / (flops / max(w) * 1e3),
                    statistics.median(cpu_ms[name][k:]) / (flops / max(c) * 1e3),
                )
            )
        base_ms += time_steps(base, args.baseline_steps, base_cpu)
    for fast in engines.values():
        fast.engine.close()
    if busy0 is not None:  # how much of the two cores other processes took meanwhile
        hz = os.sysconf("SC_CLK_TCK")
        others = (busy_jiffies() - busy0) / hz - (sum(os.times()[:2]) - own0)
        share = max(0.0, others) / ((time.perf_counter() - wall0) * (os.cpu_count() or 1))
        if share > 0.05:
            print(
                f"WARNING: other processes used {100 * share:.0f}% of the CPUs during the measurement; "
                "the numbers are pessimistic"
            )
    med = statistics.median
    first = next(iter(engines.values())).engine
    roof, roof_cpu = flops / max(rate_wall) * 1e3, flops / max(rate_cpu) * 1e3  # ms, at the fastest SGEMM: a limit
    b, bc = med(base_ms), med(base_cpu)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"{args.data} data: samples {first.n_samples} ({first.padded_samples} padded, blocks of {first.block_size}, {threads} thread(s)), "
        f"{n_concepts} concepts, {args.setup}; {flops / 1e6:.0f} MFLOP per iteration; load average {load:.1f} on {os.cpu_count()} CPUs"
    )
    print(
        f"SGEMM roofline, same FLOPs:    {roof:7.2f} ms wall ({threads} thread(s), {max(rate_wall) / 1e9:.0f} GFLOP/s), "
        f"{roof_cpu:6.2f} ms CPU (1 thread, {max(rate_cpu) / 1e9:.0f} GFLOP/s){describe_limits()}"
    )
    print(
        f"baseline (plain autograd):     {b:7.2f} ms/iteration wall, {bc:6.2f} ms CPU  (median of {len(base_ms)}; "
        f"min {min(base_ms):.2f})"
    )
    results = {}
    for name, fast in engines.items():
        f, fc = med(wall_ms[name]), med(cpu_ms[name])
        extra = f", {fast.engine.blocks_per_pass} blocks per call" if name == "blocked" else ""
        if name == "fused" and args.fused_target != "native":
            extra = f", built for {args.fused_target} ({' '.join(TARGETS[args.fused_target])})"
        print(f"{name} engine (Algorithm 1){extra}:")
        print(
            f"  {f:7.2f} ms/iteration wall, {fc:6.2f} ms CPU  (median of {len(wall_ms[name])}; min {min(wall_ms[name]):.2f}) "
            f"-> 30,000 iterations in {f * 30:.0f} s"
        )
        print(
            f"  / roofline: {f / roof:5.2f} x wall, {fc / roof_cpu:5.2f} x CPU time;  speed-up over autograd: "
            f"{b / f:5.2f} x wall, {bc / fc:5.2f} x CPU time"
        )
        pw, pc = med([r[0] for r in paired[name]]), med([r[1] for r in paired[name]])
        print(
            f"  / the roofline of the same round (median of {len(paired[name])} rounds): {pw:5.2f} x wall, {pc:5.2f} x CPU time"
        )
        results[name] = {
            "ms_per_iteration": f,
            "cpu_ms_per_iteration": fc,
            "roofline_ratio": f / roof,
            "roofline_ratio_cpu": fc / roof_cpu,
            "roofline_ratio_paired": pw,
            "roofline_ratio_cpu_paired": pc,
            "speedup": b / f,
            "speedup_cpu": bc / fc,
            "threads": fast.engine.threads,
        }
        if name == "blocked":
            results[name]["blocks_per_pass"] = fast.engine.blocks_per_pass
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "engines": results,
                    "baseline_ms_per_iteration": b,
                    "baseline_cpu_ms_per_iteration": bc,
                    "roofline_ms": roof,
                    "roofline_cpu_ms": roof_cpu,
                    "flops_per_iteration": flops,
                    "block_size": first.block_size,
                    "data": args.data,
                    "samples": first.n_samples,
                    "setup": args.setup,
                    "load_average": load,
                    "fused_target": args.fused_target,
                    "instruction_limits": instruction_limits(),
                },
                indent=2,
            )
            + "\n"
        )


if __name__ == "__main__":
    main()
