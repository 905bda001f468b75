"""Learning curve of Algorithm 1 on synthetic snapshots of Block 4 (hue + linear).

Not episodes: every sample is an independent scene (a target of the concept's colour, in 5 of 6
samples a dummy of another colour, random bearings and distances in view), seen by the retina of
snnpb.vision and labelled with the teacher's speeds of Eq. (1)-(6) for that concept. It shows how
E falls under the paper's rule with the prototype's alpha = 2, eta = 0.1 (error averaged over
samples), before alpha and eta are calibrated on real data.

    python benchmarks/learning_curve.py [--samples-per-concept 2000] [--iterations 30000] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from snnpb.interactions import COLOURS, HUES_DEG, block  # noqa: E402
from snnpb.learning import TrainConfig, train  # noqa: E402
from snnpb.model import ModelConfig, encode_motor  # noqa: E402
from snnpb.teacher import teacher_speeds  # noqa: E402
from snnpb.vision import see_polar  # noqa: E402


def snapshots(n_per_concept: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    its = block(4)
    vi, speeds, concept = [], [], []
    for i, it in enumerate(its):
        n = n_per_concept
        r = rng.uniform(40.0, 130.0, (n, 2))  # target, dummy distance [cm]
        theta = rng.uniform(-np.radians(52), np.radians(52), (n, 2))  # bearings inside the 120 deg view
        others = [c for c in COLOURS if c != it.colour]
        dummy = rng.integers(0, 5, n)
        hues = np.stack(
            [np.full(n, np.radians(HUES_DEG[it.colour])), np.radians([HUES_DEG[others[d]] for d in dummy])], axis=1
        )
        present = np.stack([np.ones(n, bool), rng.random(n) < 5 / 6], axis=1)
        vi.append(see_polar(r, theta, hues, present).encode("hue"))
        speeds.append(teacher_speeds(r[:, 0], theta[:, 0], np.full(n, it.is_moveto), np.full(n, it.offset)))
        concept.append(np.full(n, i))
    return (
        torch.tensor(np.concatenate(vi), dtype=torch.float32),
        torch.tensor(np.concatenate(speeds), dtype=torch.float32),
        torch.tensor(np.concatenate(concept)),
        [it.label for it in its],
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples-per-concept", type=int, default=2000)
    ap.add_argument("--iterations", type=int, default=30_000)
    ap.add_argument("--alpha", type=float, default=2.0)
    ap.add_argument("--eta", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    vi, speeds, concept, labels = snapshots(args.samples_per_concept, args.seed)
    cfg = ModelConfig("hue-linear")
    tc = TrainConfig(
        iterations=args.iterations,
        alpha_w=args.alpha,
        alpha_u=args.alpha,
        eta_w=args.eta,
        eta_u=args.eta,
        seed=args.seed,
        record_every=100,
        progress=False,
    )
    var = float(((speeds - speeds.mean(0)) ** 2).sum(1).mean())
    t0 = time.perf_counter()
    res = train(vi, encode_motor(speeds, cfg.setup), concept, cfg, tc, labels=labels)
    secs = time.perf_counter() - t0
    print(f"{len(vi)} samples, {len(labels)} concepts; target variance (E of the best constant) {var:.5f}")
    print(f"{args.iterations} iterations in {secs:.1f} s ({1e3 * secs / max(1, args.iterations):.2f} ms/iteration)")
    marks = [0, 100, 300, 1000, 3000, 6000, 10000, 20000, 30000]
    for t, e in zip(res.curve_iterations, res.curve_error):
        if t in marks or t == res.curve_iterations[-1]:
            print(f"  T = {t:6d}   E = {e:.6f}   ({e / var:.3f} of the variance)")
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "iteration": res.curve_iterations.tolist(),
                    "error": res.curve_error.tolist(),
                    "variance": var,
                    "seconds": secs,
                    "metadata": res.metadata,
                },
                indent=1,
            )
        )


if __name__ == "__main__":
    main()
