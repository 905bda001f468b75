"""The recognition budget: how many iterations of the paper's momentum rule recognition gets.

The paper fits each concept vector by back-propagating the averaged output error with the weights frozen, "as
during learning", but gives no iteration count. The shipped tables let recognition converge (10,000 iterations
from u = 0). This sweep (`snnpb.sweep`) re-evaluates the shipped networks, without retraining, with recognition
stopped after N iterations of the same rule from u = 0, on a fresh evaluation seed (`EVAL_SEED_OFFSET`):
`<folder>/<network>/n<N>.json`, each recording the SHA-256 of the checkpoint it was made from (read back by
`results.load_budget_tables`). Is there one N, chosen once for all blocks, under which all the paper's findings
hold at once? The score that picks N was declared before any result was looked at (`findings.CRITERIA`,
`findings.choose`): the findings met, then the cells within the noise of the paper's tables, then the larger N.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from . import __version__, sweep
from .atomic import write_json
from .executors import check_executor
from .findings import CONVERGED, CRITERIA, Criterion, choose, criteria_rows, finding_metrics, score  # noqa: F401  (the book's)
from .paper import TEST_SCENES
from .results import BUDGET, BUDGETS, CHOICE_FILE, PRETRAINED, load_budget_tables, load_choice, network_name  # noqa: F401
from .results import budget_path as result_path
from .tasks import BUDGET_SETTINGS, budget_task
from .validate import check_cells, checkpoint_sha256

EVAL_SEED_OFFSET = 100  # evaluation seed = training seed + 100: examples and scenes the shipped tables never saw
SCENES = TEST_SCENES  # imitation scenes per interaction, as the shipped tables
FORMAT_VERSION = 2  # of the result files; another version is finished work of other settings (2: checkpoint_sha256)


def _settings(network: str, iterations: int, eval_seed: int, scenes: int, checkpoint_sha256: str) -> dict:
    """What a result file must hold to count as the one asked for (and what budget_task writes)."""
    head = dict(zip(BUDGET_SETTINGS, (FORMAT_VERSION, network, iterations, eval_seed, scenes)))  # from the spec
    return {**head, "checkpoint_sha256": checkpoint_sha256}


def budget_item(
    folder, pretrained, block_name, setup: str, seed: int, n: int, scenes: int, checkpoint_sha256: str, eval_jobs=1
) -> sweep.Item:
    """One shipped network and one budget N as a sweep item."""
    name = network_name(block_name, setup, seed)
    settings = _settings(name, n, seed + EVAL_SEED_OFFSET, scenes, checkpoint_sha256)
    spec = {**settings, "block": str(block_name), "setup": setup, "train_seed": seed, "kit_version": __version__}
    expect = sweep.Expect(result_path(folder, name, n), settings, check=check_cells)
    return sweep.Item(
        f"{name} N={n}", Path(folder), spec, expect, Path(pretrained) / f"{name}.pt", budget_task, eval_jobs=eval_jobs
    )


def run_budget(
    blocks=("1", "2", "3", "4"),
    setups=("hue-linear",),
    seeds=(0, 1, 2),
    budgets=BUDGETS,
    folder=None,
    scenes: int = SCENES,
    jobs: int = 2,
    pretrained=None,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool = False,
    break_lock: bool = False,
) -> list[Path]:
    """Re-evaluate each shipped network with every recognition budget, one sweep (`sweep.run`); the files written.

    executor 'local': `jobs` items at once in worker processes (jobs 1: here, the imitation test on two processes);
    'dask': on the workers of the scheduler at `scheduler`. The results do not depend on where they ran."""
    check_executor(executor, scheduler)
    folder = Path(folder) if folder is not None else BUDGET
    pretrained = Path(pretrained) if pretrained is not None else PRETRAINED
    here, items = executor == "local" and jobs <= 1, []
    for setup, b, seed in itertools.product(setups, blocks, seeds):
        digest = checkpoint_sha256((pretrained / f"{network_name(b, setup, seed)}.pt").read_bytes())
        items += [budget_item(folder, pretrained, b, setup, seed, n, scenes, digest, 2 if here else 1) for n in budgets]
    how = {"executor": executor, "jobs": jobs, "scheduler": scheduler, "progress": progress}
    ran, _ = sweep.run(items, folder, break_lock, desc="recognition budget", **how)
    return [item.result.path for item in ran]


def write_choice(folder=None, out=None) -> Path:
    """Score the finished sweep in `folder` and write {"iterations": N, "why": ..., "score": ...}
    to `out` (default snnpb/pretrained/recognition-choice.json)."""
    choice = choose(load_budget_tables(folder))
    choice["command"] = (
        "python -m snnpb recognition-budget --setups hue-linear rgb-linear hue-gaussian  "
        "(then snnpb.recognition_budget.write_choice())"
    )
    return write_json(Path(out) if out is not None else PRETRAINED / CHOICE_FILE, choice)
