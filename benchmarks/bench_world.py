"""Benchmark: closed-loop teacher episodes with vision, batched, against a plain per-episode loop.

    python benchmarks/bench_world.py [--jobs 2] [--scenes 280] [--baseline-scenes 4] [--json PATH]

The batched run is the imitation test of book/choices.md, Imitation test with the teacher as the policy: 36 interactions
x 280 scenes x 250 steps = 2.52 M robot-steps, every arena of a part stepped together in pymunk
Spaces of ~1,000 arenas, the retina computed for all of them at once (`imitation_test`, `jobs`
processes). The baseline does the same work one episode at a time: an `Arenas` of a single
scene, the same `see_polar` on that one arena, the same teacher and success condition, in one
process. It runs on a subsample (36 x `--baseline-scenes` episodes) and its robot-steps per
second are extrapolated; its episodes must reach the same outcome as in the batched run (the
world is bit-identical alone and among others), which the script checks.

Targets (issue 2): all 2.52 M robot-steps in <= 10 s on 2 cores, >= 20x the per-episode loop.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

from snnpb.episodes import EpisodeSettings
from snnpb.imitation import ImitationConfig, condition, imitation_scenes, imitation_test, teacher_policy_for
from snnpb.interactions import ALL_INTERACTIONS
from snnpb.teacher import teacher_speeds
from snnpb.vision import see_polar
from snnpb.world import Arenas, relative_polar

TARGET_SECONDS = 10.0
TARGET_RATIO = 20.0


def batched(scenes: int, jobs: int, config: ImitationConfig):
    t0 = time.perf_counter()
    table = imitation_test(teacher_policy_for, config, seed=0, jobs=jobs)
    return time.perf_counter() - t0, table


def per_episode_loop(
    scenes_per_interaction: int, config: ImitationConfig, settings: EpisodeSettings = EpisodeSettings()
):
    """One arena at a time, everything else as in the batched run. Returns (seconds, steps, success (36, k))."""
    success = np.zeros((36, scenes_per_interaction), dtype=bool)
    scene_sets = [
        imitation_scenes(it, config.scenes, 0, settings) for it in ALL_INTERACTIONS
    ]  # as the batched run draws them
    steps = 0
    t0 = time.perf_counter()
    for it, all_scenes in zip(ALL_INTERACTIONS, scene_sets):
        is_moveto, offset = np.array([it.is_moveto]), np.array([it.offset])
        for e in range(scenes_per_interaction):
            scene = all_scenes.subset([e])
            arenas = Arenas(scene, settings.world, settings.calibration)
            r, theta = relative_polar(arenas.pose, scene.positions)
            streak = best = 0
            for _ in range(config.steps):
                see_polar(
                    r, theta, scene.hues, scene.present, settings.world, settings.retina
                )  # what a network would read
                speeds = teacher_speeds(r[:, 0], theta[:, 0], is_moveto, offset)
                arenas.step(speeds)
                r, theta = relative_polar(arenas.pose, scene.positions)
                ok = condition(r[:, 0], theta[:, 0], arenas.touching[:, 0], is_moveto, offset, config)[0]
                streak = streak + 1 if ok else 0
                best = max(best, streak)
                steps += 1
            success[it.index, e] = best >= config.hold_steps
    return time.perf_counter() - t0, steps, success


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--jobs", type=int, default=2, help="processes for the batched run (default 2)")
    p.add_argument("--scenes", type=int, default=280, help="scenes per interaction in the batched run (default 280)")
    p.add_argument(
        "--baseline-scenes", type=int, default=4, help="scenes per interaction in the per-episode baseline (default 4)"
    )
    p.add_argument("--json", dest="json_path", help="write the numbers here as JSON")
    args = p.parse_args(argv)
    config = ImitationConfig(scenes=args.scenes)
    robot_steps = 36 * args.scenes * config.steps

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, python {platform.python_version()}"
    )
    print(
        f"batched: 36 interactions x {args.scenes} scenes x {config.steps} steps = {robot_steps / 1e6:.2f} M robot-steps, jobs={args.jobs}"
    )
    seconds, table = batched(args.scenes, args.jobs, config)
    rate = robot_steps / seconds
    print(
        f"  {seconds:.2f} s, {rate / 1e6:.3f} M robot-steps/s  (target: <= {TARGET_SECONDS:.0f} s on 2 cores: {'met' if seconds <= TARGET_SECONDS else 'MISSED'})"
    )
    print(f"  teacher success: min {np.nanmin(table.success):.3f}, mean {np.nanmean(table.success):.4f}")

    k = min(args.baseline_scenes, args.scenes)
    print(f"baseline: one arena at a time, 36 x {k} episodes x {config.steps} steps, 1 process")
    base_seconds, base_steps, base_success = per_episode_loop(k, config)
    base_rate = base_steps / base_seconds
    ratio = rate / base_rate
    same = np.array_equal(base_success, table.episodes["success"][:, :k].astype(bool))
    print(
        f"  {base_seconds:.2f} s for {base_steps} robot-steps, {base_rate:,.0f} robot-steps/s "
        f"(all {robot_steps / 1e6:.2f} M would take {robot_steps / base_rate / 60:.1f} min)"
    )
    print(f"  same outcomes as the batched run: {'yes' if same else 'NO'}")
    print(
        f"ratio batched / per-episode: {ratio:.1f}x  (target: >= {TARGET_RATIO:.0f}x: {'met' if ratio >= TARGET_RATIO else 'MISSED'})"
    )
    print(f"  per process: {rate / max(1, args.jobs) / base_rate:.1f}x")

    result = {
        "robot_steps": robot_steps,
        "seconds": round(seconds, 3),
        "robot_steps_per_s": round(rate, 1),
        "baseline_robot_steps_per_s": round(base_rate, 1),
        "ratio": round(ratio, 2),
        "jobs": args.jobs,
        "scenes": args.scenes,
        "baseline_episodes": 36 * k,
        "baseline_same_outcomes": bool(same),
        "cpus": os.cpu_count(),
        "command": "python benchmarks/bench_world.py " + " ".join(argv if argv is not None else sys.argv[1:]),
    }
    if args.json_path:
        directory = os.path.dirname(os.path.abspath(args.json_path))
        os.makedirs(directory, exist_ok=True)
        with open(args.json_path, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
        print(f"-> {args.json_path}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
