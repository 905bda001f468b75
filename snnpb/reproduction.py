"""The reproduction of Figs. 5-8: every (block, setup, seed) trained with Algorithm 1 and evaluated (recognition +
imitation test), as one sweep (`snnpb.sweep`) of `block<N>-<setup>-seed<K>.pt` and `.json` in one folder, with the
still robot's chance tables and SUMMARY.md (book/choices.md, What the reproduction must show). `evaluate_restarts`
re-evaluates the baselines with recognition restarts. The readers of the tables are `snnpb.results` (re-exported
here for the book).
"""

from __future__ import annotations

import itertools
from pathlib import Path

from . import __version__, sweep
from .executors import check_executor
from .findings import against_paper, group_summary  # noqa: F401  (the book reads them from here)
from .interactions import block
from .paper import LEARNING_ITERATIONS, TEST_SCENES
from .results import (  # noqa: F401  (the book and the tests read them from here)
    BLOCKS,
    CHECKPOINT_DEFAULTS,
    PRETRAINED,
    RESTARTS,
    RESULT_DEFAULTS,
    SEEDS,
    SETUPS,
    cells_to_table,
    chance_mean,
    chance_status,
    check_result,
    load_cell_metric,
    load_chance,
    load_results,
    mean_table,
    network_name,
    read_network_result,
    recorded_engine,
    result_files,
    seed_tables,
    snnpb_network_names,
    write_chance,
)
from .setups import AUTO_ENGINE, ENGINE_CHOICES
from .summary import write_summary
from .tasks import evaluate_network_task as evaluate_task  # noqa: F401  (the workers' functions)
from .tasks import restart_task
from .tasks import train_network_task as train_task  # noqa: F401
from .validate import RESULT_FORMAT, StaleResults, check_output_folder, check_seed  # noqa: F401


def default_iterations(model: str = "snnpb") -> int:
    """30,000 (the paper) for the sNNPB; the recorded choice for a baseline (baselines.BASELINE_ITERATIONS)."""
    if model == "snnpb":
        return LEARNING_ITERATIONS
    from .baselines import BASELINE_ITERATIONS, check_model

    return BASELINE_ITERATIONS[check_model(model)]


def network_spec(
    block_name,
    setup: str,
    seed: int,
    model: str,
    iterations: int,
    scenes: int,
    recognition_iterations: int | None = None,
    engine: str = "blocked",
) -> dict:
    """The settings of one network of the reproduction: all its tasks need (plain data)."""
    network = {"block": str(block_name), "setup": setup, "seed": seed, "model": model, "iterations": iterations}
    test = {"scenes": scenes, "recognition_iterations": recognition_iterations}
    return {**network, **test, "engine": engine, "kit_version": __version__}


def expected_work(spec: dict, action: str = "train") -> float:
    """A rough, machine-free measure of one network's cost, for the order only (`sweep.run`): the iterations times
    the block's trained interactions, the RNNPB's backpropagation through time counted 3x; an evaluation: 1,000."""
    if action != "train":
        return 1e3
    return float(spec["iterations"]) * len(block(spec["block"])) * (3.0 if spec["model"] == "rnnpb" else 1.0)


def network_item(folder, spec: dict, here: bool = False, progress: bool = False) -> sweep.Item:
    """One network as a sweep item: what its result and checkpoint must record (the sNNPB's training engine too: a
    result records it when it is not the blocked engine, RESULT_DEFAULTS). here: it runs in this process (training
    on two threads, the imitation test on two processes)."""
    from .experiment import recognition_settings
    from .learning import PAPER_OPTIMISER

    folder, k, n, model = Path(folder), spec["seed"], spec["recognition_iterations"], spec["model"]
    name, jobs = network_name(spec["block"], spec["setup"], k, model), 2 if here else 1
    engine = {"engine": spec["engine"]} if model == "snnpb" else {}  # the baselines have engines of their own
    common = {key: spec[key] for key in ("block", "setup", "model", "iterations")}
    tested = {"train_seed": k, "seed": k, "scenes": spec["scenes"]}
    recognition = {"recognition_config": recognition_settings(model, n), "recognition_budget": n is not None}
    result = {"network": name, **common, **tested, **recognition, "result_format": RESULT_FORMAT, **engine}
    checkpoint = {**common, "seed": k, "optimiser": PAPER_OPTIMISER, **engine}
    trained = sweep.Expect(folder / f"{name}.pt", checkpoint, CHECKPOINT_DEFAULTS, setup=spec["setup"], model=model)
    expect = sweep.Expect(folder / f"{name}.json", result, RESULT_DEFAULTS, check=check_result)
    evaluation = {"result": expect, "source": trained.path, "evaluate": evaluate_task, "eval_jobs": jobs}
    training = {"checkpoint": trained, "train": train_task, "train_args": (jobs, progress and here)}
    return sweep.Item(name, folder, spec, needs_checkpoint=True, work=expected_work(spec), **evaluation, **training)


def plan(folder, *args, **kwargs):
    """(action, notes, stale) of one network in `folder` (the other arguments: `network_spec`'s), by `sweep.plan`."""
    return sweep.plan(network_item(folder, network_spec(*args, **kwargs)))


def reproduction_engine(engine: str, folder, setups=SETUPS) -> str:
    """The sNNPB's training engine of a reproduction into `folder` (`engines.resolve_engine`, given
    the engines of the sNNPB networks already there, whichever blocks, setups and seeds)."""
    from .engines import resolve_engine
    from .model import ModelConfig

    found = {recorded_engine(folder, name) for name in snnpb_network_names(folder)} if engine == AUTO_ENGINE else None
    return resolve_engine(engine, *(ModelConfig(s) for s in setups), found=found, folder=folder)


def reproduce(
    blocks=BLOCKS,
    setups=SETUPS,
    seeds=SEEDS,
    folder=PRETRAINED,
    jobs: int = 1,
    iterations: int | None = None,
    progress: bool = True,
    scenes: int = TEST_SCENES,
    models=("snnpb",),
    executor: str = "local",
    scheduler: str | None = None,
    recognition_iterations: int | None = None,
    engine: str = AUTO_ENGINE,
    break_lock: bool = False,
) -> list[str]:
    """Train and evaluate every network not done yet in `folder`, one sweep (`sweep.run`); one line per network run.

    engine: the sNNPB's training engine, 'blocked' (the shipped networks') or 'fused', recorded in each checkpoint
    (a folder's networks of the other engine are stale); 'auto': see `reproduction_engine`. models: any of 'snnpb',
    'nnpb', 'rnnpb'; iterations: None for each model's default; recognition_iterations: None for converged
    recognition, N to stop it after N iterations. executor 'local' (jobs at once; jobs 1: here) or 'dask' (at
    `scheduler`). The chance tables and SUMMARY.md are written at the end, also when a network failed."""
    for k in seeds:
        check_seed(k, "--seeds")
    check_executor(executor, scheduler)
    n = recognition_iterations
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ValueError(f"--recognition-iterations {n!r}: expected a positive integer")
    if engine not in ENGINE_CHOICES:
        raise ValueError(f"--engine {engine!r}: expected one of {', '.join(ENGINE_CHOICES)}")
    folder = check_output_folder(folder, "--out")
    if "snnpb" in models:
        engine = reproduction_engine(engine, folder, setups)
    if engine == "fused" and "snnpb" in models:  # say at once if it cannot be built, not network by network
        from .engines.fused_build import library_for
        from .model import ModelConfig

        for s in setups:
            library_for(ModelConfig(s))
    here = executor == "local" and jobs == 1
    items = [
        network_item(
            folder, network_spec(b, s, k, m, iterations or default_iterations(m), scenes, n, engine), here, progress
        )
        for m, s, b, k in itertools.product(models, setups, blocks, seeds)
    ]
    chance = lambda: [line for k in seeds for line in chance_status(folder, k, scenes)[1]]  # the still robot's tables
    finish = lambda: _finish(folder, seeds, scenes)  # also when a network failed
    how = {"executor": executor, "jobs": jobs, "scheduler": scheduler, "progress": progress, "desc": "reproduce"}
    return sweep.run(items, folder, break_lock, also_stale=chance, finish=finish, count="networks", **how)[1]


def _finish(folder, seeds, scenes: int) -> None:
    for seed in seeds:
        write_chance(folder, seed, scenes, report=False)  # reported while planning
    write_summary(folder)


def restart_item(folder, block_name, setup: str, seed: int, model: str, scenes: int) -> sweep.Item:
    """One trained baseline's re-evaluation with recognition restarts as a sweep item (in <folder>/restarts)."""
    b, name, out = str(block_name), network_name(block_name, setup, seed, model), Path(folder) / RESTARTS
    network = {"block": b, "setup": setup, "model": model}
    settings = {**network, "train_seed": seed, "scenes": scenes, "result_format": RESULT_FORMAT}
    spec = {"block": b, "setup": setup, "seed": seed, "model": model, "network": name, "scenes": scenes}
    expect = sweep.Expect(out / f"{name}.json", settings, RESULT_DEFAULTS, check=check_result)
    return sweep.Item(name, out, spec, expect, Path(folder) / f"{name}.pt", restart_task, eval_jobs=2)


def evaluate_restarts(
    blocks=("3", "4"),
    setups=("hue-linear",),
    seeds=SEEDS,
    models=("nnpb", "rnnpb"),
    folder=PRETRAINED,
    scenes: int = TEST_SCENES,
    break_lock: bool = False,
) -> list[str]:
    """Re-evaluate the trained baselines in `folder` that have a checkpoint with recognition restarts (a deviation
    from the paper's protocol, kept apart): <folder>/restarts/<name>.json, one sweep (`sweep.run`); the done lines."""
    out, keys = Path(folder) / RESTARTS, itertools.product(models, blocks, setups, seeds)
    items = [restart_item(folder, b, s, k, m, scenes) for m, b, s, k in keys]
    trained = [item for item in items if item.source.exists()]  # the others have nothing to re-evaluate
    _, lines = sweep.run(trained, out, break_lock, progress=False, desc="restarts")
    for line in lines:
        print(line.replace(":", " (restarts):", 1), flush=True)
    return lines
