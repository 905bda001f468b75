"""The recognition budget: how many iterations of the paper's momentum rule recognition gets.

The paper fits each concept vector by back-propagating the averaged output error with the weights
frozen, "as during learning", but gives no iteration count. The shipped tables let recognition
converge (10,000 iterations from u = 0). This sweep (`snnpb.sweep`) re-evaluates the shipped
networks, without retraining, with recognition stopped after N iterations of the same rule from
u = 0, on a fresh evaluation seed (`EVAL_SEED_OFFSET`): `<folder>/<network>/n<N>.json`, each
recording the SHA-256 of the checkpoint it was made from. Is there one N, chosen once for all
blocks, under which all the paper's findings hold at once? The score that picks N was declared
before any result was looked at (`findings.CRITERIA`, `findings.choose`): the findings met, then
the cells within the noise of the paper's tables, then the larger N.
"""

from __future__ import annotations

from pathlib import Path

from . import sweep
from .findings import CONVERGED, CRITERIA, Criterion, choose, criteria_rows, finding_metrics, score  # noqa: F401  (the book's)
from .paper import TEST_SCENES
from .results import BUDGET, CHOICE_FILE, PRETRAINED, cells_to_table, load_choice, network_name  # noqa: F401
from .tasks import budget_task
from .validate import check_cells, read_json

BUDGETS = (10, 30, 100, 300, 1000, 10_000)  # recognition iterations; 10,000 is the converged default
EVAL_SEED_OFFSET = 100  # evaluation seed = training seed + 100: examples and scenes the shipped tables never saw
SCENES = TEST_SCENES  # imitation scenes per interaction, as the shipped tables
FORMAT_VERSION = (
    2  # of the result files; another version is finished work of other settings (2: records checkpoint_sha256)
)


def result_path(folder, network: str, iterations: int) -> Path:
    return Path(folder) / network / f"n{iterations}.json"


def _settings(network: str, iterations: int, eval_seed: int, scenes: int, checkpoint_sha256: str) -> dict:
    """What a result file must hold to count as the one asked for (and what budget_task writes)."""
    return {
        "format_version": FORMAT_VERSION,
        "network": network,
        "recognition_iterations": iterations,
        "eval_seed": eval_seed,
        "scenes": scenes,
        "checkpoint_sha256": checkpoint_sha256,
    }


def budget_item(
    folder,
    pretrained,
    block_name,
    setup: str,
    seed: int,
    n: int,
    scenes: int,
    checkpoint_sha256: str,
    eval_jobs: int = 1,
) -> sweep.Item:
    """One shipped network and one budget N as a sweep item."""
    from . import __version__

    name = network_name(block_name, setup, seed)
    settings = _settings(name, n, seed + EVAL_SEED_OFFSET, scenes, checkpoint_sha256)
    spec = {**settings, "block": str(block_name), "setup": setup, "train_seed": seed, "kit_version": __version__}
    return sweep.Item(
        f"{name} N={n}",
        Path(folder),
        spec,
        sweep.Expect(result_path(folder, name, n), settings, check=check_cells),
        Path(pretrained) / f"{name}.pt",
        budget_task,
        eval_jobs=eval_jobs,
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
    """Re-evaluate each shipped network with every recognition budget; returns the files written.

    executor 'local': `jobs` items at once in worker processes (jobs 1: here, the imitation test on
    two processes); 'dask': on the workers of the scheduler at `scheduler`. The results do not
    depend on where they ran. Raises executors.TasksFailed at the end if some failed (the others
    are written). Holds the folder's lock (`snnpb.folder_lock`; break_lock: --break-lock)."""
    from .checkpoint import checkpoint_sha256
    from .executors import check_executor

    check_executor(executor, scheduler)
    folder = Path(folder) if folder is not None else BUDGET
    pretrained = Path(pretrained) if pretrained is not None else PRETRAINED
    here, items = executor == "local" and jobs <= 1, []
    for setup in setups:
        for b in blocks:
            for seed in seeds:
                digest = checkpoint_sha256((pretrained / f"{network_name(b, setup, seed)}.pt").read_bytes())
                items += [
                    budget_item(folder, pretrained, b, setup, seed, n, scenes, digest, 2 if here else 1)
                    for n in budgets
                ]
    ran = sweep.run(
        items,
        folder,
        break_lock,
        executor=executor,
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
        desc="recognition budget",
    )
    return [item.result.path for item in ran]


def load_budget_tables(
    folder=None,
    setups=("hue-linear", "rgb-linear", "hue-gaussian"),
    blocks=("1", "2", "3", "4"),
    seeds=(0, 1, 2),
    budgets=BUDGETS,
) -> dict:
    """{(block, setup, N): {seed: (6, 6) success}} of every finished result, each validated."""
    folder, out = Path(folder) if folder is not None else BUDGET, {}
    for setup in setups:
        for b in blocks:
            for n in budgets:
                paths = {seed: result_path(folder, network_name(b, setup, seed), n) for seed in seeds}
                payloads = {seed: read_json(p) for seed, p in paths.items() if p.exists()}
                tables = {
                    seed: cells_to_table(payload)
                    for seed, payload in payloads.items()
                    if check_cells(payload, paths[seed])
                }
                if tables:
                    out[(b, setup, n)] = tables
    return out


def write_choice(folder=None, out=None) -> Path:
    """Score the finished sweep in `folder` and write {"iterations": N, "why": ..., "score": ...}
    to `out` (default snnpb/pretrained/recognition-choice.json)."""
    from .atomic import write_json

    choice = choose(load_budget_tables(folder))
    choice["command"] = (
        "python -m snnpb recognition-budget --setups hue-linear rgb-linear hue-gaussian  "
        "(then snnpb.recognition_budget.write_choice())"
    )
    return write_json(Path(out) if out is not None else PRETRAINED / CHOICE_FILE, choice)
