"""Project the wall time of the full reproduction (`python -m snnpb reproduce --jobs 2`): 36
networks (4 blocks x 3 setups x 3 seeds), each 30,000 iterations of Algorithm 1 and one
evaluation (recognition of the 36 interactions + 36 x 280 imitation episodes), plus the chance
tables.

    python benchmarks/bench_reproduce.py [--iterations 100] [--eval-scenes 280] [--engine auto|blocked|fused]
                                         [--fused-target native|avx2|sse2] [--json OUT]

(--engine: as `reproduce` into a new folder, auto by default, that is fused where it can be
built; --engine blocked projects a run with the shipped networks' engine. An AVX2-only CPU stood
in for on an AVX-512 one, see standin.py: `OPENBLAS_CORETYPE=Haswell ATEN_CPU_CAPABILITY=avx2
MKL_ENABLE_INSTRUCTIONS=AVX2 python benchmarks/bench_reproduce.py --fused-target avx2`.)

For every (block, setup) it times, the way `reproduce --jobs 2` runs a network (one process
per network, two at a time, training on 1 thread, evaluation in that one process):
  data      generating the block's training data (seed 0)
  train     `--iterations` iterations of Algorithm 1 (the training loop's own clock), times
            30,000, plus the rest of the call (grouping the samples, building the engine)
  eval      one evaluation per setup (its cost does not depend on the block: all 36 interactions
            are recognised and tested), of the shipped Block 1 seed-0 network, with
            `--eval-scenes` scenes per interaction (280, as reproduce; fewer are scaled to 280
            linearly, an over-estimate: the per-step overhead does not grow with the scenes)
Seeds cost the same, so each (block, setup) counts 3 times. The 36 networks are then dealt to two
workers in reproduce's order (longest first, `reproduction.expected_work`), each taking the next one when free, as its process pool does; the
projection is that schedule's length plus the chance tables. Two networks in parallel share the
machine: the figures are timed with the other core idle (or busy with whatever else runs: the
load average is printed), so the projection is a lower bound where memory bandwidth is shared.
Takes ~2-3 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402
from standin import describe_limits, instruction_limits  # noqa: E402  (beside this script)

from snnpb.checkpoint import load_checkpoint  # noqa: E402
from snnpb.data import generate_dataset  # noqa: E402
from snnpb.engines import resolve_engine  # noqa: E402
from snnpb.engines.fused_build import TARGETS  # noqa: E402
from snnpb.experiment import chance_table, training_arrays  # noqa: E402
from snnpb.imitation import ImitationConfig, imitation_test, network_policy_for  # noqa: E402
from snnpb.interactions import block  # noqa: E402
from snnpb.learning import paper_train_config, train  # noqa: E402
from snnpb.model import ModelConfig  # noqa: E402
from snnpb.recognition import recognise, recognition_dataset  # noqa: E402
from snnpb.reproduction import BLOCKS, PRETRAINED, SEEDS, SETUPS, expected_work, network_spec  # noqa: E402
from snnpb.setups import AUTO_ENGINE, ENGINE_CHOICES  # noqa: E402

FULL_ITERATIONS = 30_000
FULL_SCENES = 280


def time_training(
    vi,
    target,
    concept,
    setup: str,
    n_concepts: int,
    iterations: int,
    engine: str = "blocked",
    fused_target: str = "native",
) -> tuple[float, float]:
    """(seconds per iteration, fixed seconds per run) of Algorithm 1 on one thread: the loop's
    own clock (training metadata "seconds") over `iterations`, and the rest of the call."""
    cfg = paper_train_config(setup, iterations=iterations, seed=0, threads=1, progress=False, engine=engine)
    t = time.perf_counter()
    result = train(
        vi, target, concept, ModelConfig(setup), cfg, n_concepts=n_concepts, fused_target_flags=TARGETS[fused_target]
    )
    wall = time.perf_counter() - t
    loop = result.metadata["seconds"]
    return loop / iterations, max(wall - loop, 0.0)


def time_evaluation(setup: str, scenes: int) -> tuple[float, float]:
    """(recognition seconds, imitation seconds scaled to 280 scenes) of the shipped Block 1 seed-0
    network of the setup (outputs like a trained network's: the Gaussian decoding's work depends on
    them), in one process as under reproduce --jobs 2."""
    net = load_checkpoint(PRETRAINED / f"block1-{setup}-seed0.pt", setup=setup)[0]
    t0 = time.perf_counter()
    rec = recognise(net, recognition_dataset(seed=0, jobs=1))
    t1 = time.perf_counter()
    imitation_test(network_policy_for(net, rec.concept_vectors), ImitationConfig(scenes=scenes), seed=0, jobs=1)
    t2 = time.perf_counter()
    return t1 - t0, (t2 - t1) * FULL_SCENES / scenes


def schedule(durations: list[float], workers: int = 2) -> float:
    """Length of dealing the tasks, in order, to `workers` that each take the next one when free."""
    free = [0.0] * workers
    for d in durations:
        k = free.index(min(free))
        free[k] += d
    return max(free)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=100, help="timed training iterations per (block, setup)")
    p.add_argument("--eval-scenes", type=int, default=280, help="scenes per interaction of the timed evaluations")
    p.add_argument("--blocks", nargs="+", default=list(BLOCKS))
    p.add_argument("--setups", nargs="+", default=list(SETUPS))
    p.add_argument(
        "--engine",
        default=AUTO_ENGINE,
        choices=ENGINE_CHOICES,
        help="the sNNPB's training engine (reproduce --engine; auto, the default: fused where it can be built)",
    )
    p.add_argument(
        "--fused-target",
        choices=sorted(TARGETS),
        default="native",
        help="instruction set the fused engine is compiled for (native: this machine's)",
    )
    p.add_argument("--json")
    a = p.parse_args()
    a.engine = resolve_engine(a.engine, *(ModelConfig(s) for s in a.setups))  # as reproduce does into a new folder
    torch.set_num_threads(1)
    start = time.perf_counter()
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores){describe_limits()}")
    parts = {}
    for s in a.setups:
        rec_s, imit_s = time_evaluation(s, a.eval_scenes)  # the same for every block: 36 interactions are tested
        print(
            f"{s:12s} evaluation: recognition {rec_s:5.1f} s, imitation {imit_s:5.1f} s (at {a.eval_scenes} scenes, scaled to {FULL_SCENES})",
            flush=True,
        )
        for b in a.blocks:
            t = time.perf_counter()
            dataset = generate_dataset(block(b), seed=0, jobs=1)
            data_s = time.perf_counter() - t
            vi, target, concept = training_arrays(dataset, s)
            per_it, fixed = time_training(vi, target, concept, s, len(block(b)), a.iterations, a.engine, a.fused_target)
            train_s = fixed + FULL_ITERATIONS * per_it
            total = data_s + train_s + rec_s + imit_s
            parts[f"block{b}-{s}"] = {
                "samples": len(dataset),
                "data_seconds": round(data_s, 2),
                "ms_per_iteration": round(1e3 * per_it, 3),
                "train_seconds": round(train_s, 1),
                "recognition_seconds": round(rec_s, 2),
                "imitation_seconds": round(imit_s, 2),
                "network_seconds": round(total, 1),
            }
            print(
                f"  block {b} {len(dataset):6d} samples: data {data_s:5.1f} s, {1e3 * per_it:6.2f} ms/iteration -> train {train_s / 60:5.1f} min"
                f"  => {total / 60:5.1f} min per network",
                flush=True,
            )
    t = time.perf_counter()
    chance_table(scenes=a.eval_scenes, seed=0, jobs=2)
    chance_s = (time.perf_counter() - t) * FULL_SCENES / a.eval_scenes * len(SEEDS)
    specs = [
        network_spec(b, s, k, "snnpb", FULL_ITERATIONS, FULL_SCENES) for s in a.setups for b in a.blocks for k in SEEDS
    ]
    specs.sort(key=lambda spec: -expected_work(spec))  # reproduce's order: longest first
    order = [parts[f"block{spec['block']}-{spec['setup']}"]["network_seconds"] for spec in specs]
    serial = sum(order)
    wall = schedule(order, 2) + chance_s
    result = {
        "projected_minutes": round(wall / 60, 1),
        "engine": a.engine,
        "fused_target": a.fused_target,
        "instruction_limits": instruction_limits(),
        "networks": len(order),
        "serial_minutes": round(serial / 60, 1),
        "chance_seconds": round(chance_s, 1),
        "jobs": 2,
        "iterations_timed": a.iterations,
        "eval_scenes_timed": a.eval_scenes,
        "load_average_end": round(os.getloadavg()[0], 2),
        "benchmark_seconds": round(time.perf_counter() - start, 1),
        "parts": parts,
    }
    print(
        f"{len(order)} networks ({a.engine} engine), {serial / 60:.1f} min of work; reproduce --jobs 2 over 2 workers + chance tables: "
        f"projected {wall / 60:.1f} min   (target <= 30 min on 2 cores)"
    )
    print(f"load average at end: {os.getloadavg()[0]:.2f}; benchmark took {time.perf_counter() - start:.0f} s")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
