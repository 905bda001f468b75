"""What it takes: the choices of book/choices.md varied one at a time, and where a finding fails.

Three findings of the paper do not hold, or not robustly, with the shipped settings (book/03-05): Block 1's
transfer to the other cyan offsets does not fall with the offset; Block 2's moveto-cyan transfers broadly to the
other colours; Block 3's untrained moveto colours succeed on the mean of three seeds, but single networks fail one.
`VARIANTS` (declared in snnpb/variants.toml) are the choices the paper leaves open, each changed alone from the
shipped settings; the grid is one sweep (`snnpb.sweep`) of hue-linear networks of Blocks 1-3 under each variant
(`<out>/<variant>/block<N>-seed<K>.json` and the trained network beside it; a variant that changes only recognition
evaluates the shipped networks), and the harder Block 4 (every orientto-blue withheld, `block('4-hard')`) with the
shipped settings. The findings are scored by `snnpb.findings`; the shipped grid is read from
`snnpb/pretrained/what-it-takes/`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from . import __version__, sweep
from .calibration import DEFAULT_CALIBRATION
from .episodes import EpisodeSettings
from .executors import check_executor
from .findings import GRID_COLUMNS, paper_findings, variant_findings, variant_mean  # noqa: F401  (the book reads them here)
from .findings import grid_findings as findings  # noqa: F401  (the book reads them from here)
from .paper import LEARNING_ITERATIONS, TEST_SCENES
from .results import GRID as RESULTS
from .results import GRID_SETUP as SETUP
from .results import PRETRAINED, check_variant_result, grid_result_name, hard_tables, load_variant, network_name  # noqa: F401
from .tasks import evaluate_variant_task as evaluate_task  # noqa: F401  (the workers' functions)
from .tasks import train_variant_task as train_task  # noqa: F401
from .validate import RESULT_FORMAT, check_output_folder, check_seed, command_line
from .vision import RetinaConfig

GRID_BLOCKS = ("1", "2", "3")  # the blocks whose findings fail or swing
BLOCK4_VARIANTS = ("pb-10", "near-30", "iterations-10k")  # the variants that made Block 3 robust, also run on Block 4
BLOCK4_SEEDS = (0, 1, 2)  # seeds of those Block 4 runs: does compositionality survive them?
GRID_SEEDS = (0, 1)  # seeds per variant: two, to see a swing without the cost of three
GRID_SCENES = 140  # test scenes per interaction (shipped tables: 280); binomial SE <= 4.2 points
HARD_SEEDS = (0, 1, 2)  # seeds of the harder Block 4
HARD_SCENES = TEST_SCENES  # test scenes per interaction of the harder Block 4, as shipped
DEFAULT_OUT = Path("runs") / "what-it-takes"  # where new runs write, relative to the working directory
RESULT_DEFAULTS = {"result_format": 1, "recognition_budget": False}  # what a key missing from a grid result means


@dataclass(frozen=True)
class Variant:
    """One choice changed from the shipped settings; every dict holds keyword overrides."""

    name: str  # short id, the result folder's name
    description: str  # what changes, in words
    model: dict = field(default_factory=dict)  # ModelConfig overrides (n_h, n_pb)
    train: dict = field(default_factory=dict)  # paper_train_config overrides (alpha_w/u, eta, iterations)
    recognition: dict = field(default_factory=dict)  # RecognitionConfig overrides (iterations)
    calibration: dict = field(default_factory=dict)  # Calibration overrides (placement, corridor)
    retina: dict = field(default_factory=dict)  # RetinaConfig overrides (coverage)
    always_trains: bool = False  # train anew even without overrides (a block the shipped set lacks)

    @property
    def retrains(self) -> bool:
        """False when only recognition changes: the shipped networks are evaluated again."""
        return bool(self.always_trains or self.model or self.train or self.calibration or self.retina)

    def overrides(self) -> dict:
        """Every override this variant makes, by the config it changes."""
        configs = ("model", "train", "recognition", "calibration", "retina")
        return {k: getattr(self, k) for k in configs if getattr(self, k)}

    def recognition_config(self, recognition_iterations: int | None = None):
        """The RecognitionConfig its networks are evaluated with: the variant's, with the
        iterations of --recognition-iterations where given."""
        from .recognition import RecognitionConfig

        extra = {} if recognition_iterations is None else {"iterations": recognition_iterations}
        return RecognitionConfig(**{**self.recognition, **extra})

    def settings(self) -> EpisodeSettings:
        return EpisodeSettings(
            retina=RetinaConfig(**self.retina), calibration=dataclasses.replace(DEFAULT_CALIBRATION, **self.calibration)
        )


_DECLARED = tomllib.loads((Path(__file__).parent / "variants.toml").read_text(encoding="utf-8"))
SHIPPED = Variant(**_DECLARED["shipped"])  # the shipped reproduction: read from snnpb/pretrained, never run
VARIANTS = tuple(Variant(**v) for v in _DECLARED["variants"])  # the runnable variants, in the grid's order
STRUCTURAL_BLOCKS = {name: tuple(blocks) for name, blocks in _DECLARED["structural_blocks"].items()}
STRUCTURAL = tuple(
    STRUCTURAL_BLOCKS
)  # the structural readings of the text (page 15.7), the blocks each has results of ...
STRUCTURAL_SEEDS = (0, 1, 2)  # ... with three seeds ...
STRUCTURAL_SCENES = TEST_SCENES  # ... on the shipped tables' 280 scenes, at test seeds K and K + 100
HARD = Variant(**_DECLARED["hard"])  # the harder Block 4, trained with the shipped settings
BY_NAME = {v.name: v for v in VARIANTS}  # the runnable variants ("shipped" is read from snnpb/pretrained)


def variant(name: str) -> Variant:
    if name not in BY_NAME:
        raise ValueError(f"unknown variant {name!r}; valid: {', '.join(BY_NAME)}")
    return BY_NAME[name]


def result_path(variant_name: str, block_name, seed: int, folder=RESULTS, test_offset: int = 0) -> Path:
    """Where the grid result of network seed `seed` tested on test seed seed + test_offset lives."""
    return Path(folder) / variant_name / grid_result_name(block_name, seed, test_offset)


def grid_item(
    v: Variant,
    block_name,
    seed: int,
    scenes: int,
    folder=DEFAULT_OUT,
    recognition_iterations: int | None = None,
    test_offset: int = 0,
) -> sweep.Item:
    """One grid network as a sweep item: what its result (a diverged one: no test settings) and, for a
    retraining variant, its checkpoint must record (variant and overrides: where recorded; files
    of earlier versions do not). test_offset: evaluate the network of seed K on test seed
    K + test_offset (fresh recognition examples and scenes; the same checkpoint, trained if missing)."""
    from .model import ModelConfig

    b, n, test_seed = str(block_name), recognition_iterations, seed + test_offset
    iterations = v.train.get("iterations", LEARNING_ITERATIONS)
    which = ["--hard"] if v is HARD else ["--variants", v.name, "--blocks", b, "--seeds", seed, "--scenes", scenes]
    budget = [] if n is None else ["--recognition-iterations", n]
    budget += ["--test-seed-offset", test_offset] if test_offset else []
    command = command_line("what-it-takes", *which, *budget, "--out", folder)
    test = {"scenes": scenes, "recognition_iterations": n, "test_seed": test_seed}
    spec = {"variant": v, "block": b, "seed": seed, **test, "command": command, "kit_version": __version__}
    overrides = json.loads(json.dumps(v.overrides()))
    head = {"variant": v.name, "block": b, "setup": SETUP, "train_seed": seed}  # the network
    diverged = {**head, "overrides": overrides, "result_format": RESULT_FORMAT}
    tested = {"scenes": scenes, "seed": test_seed, "recognition_config": v.recognition_config(n).to_dict()}
    result = {**diverged, **tested, "recognition_budget": n is not None, "iterations": iterations}
    path = result_path(v.name, b, seed, folder, test_offset)
    expect = sweep.Expect(path, result, RESULT_DEFAULTS, check=check_variant_result, diverged=diverged)
    name = f"{v.name} block {b} seed {seed}" + (f" test seed {test_seed}" if test_offset else "")
    ckpt, trains = Path(folder) / v.name / f"{network_name(b, SETUP, seed)}.pt", {}  # a network beside its result
    if v.retrains:  # the checkpoint it trains, and its training
        config = ModelConfig(SETUP, **v.model).to_dict()
        want = {"block": b, "seed": seed, "iterations": iterations, "model_config": config}
        recorded = {"variant": v.name, "overrides": overrides}
        trains = {"checkpoint": sweep.Expect(ckpt, want, recorded=recorded, setup=SETUP), "train": train_task}
    source = ckpt if v.retrains else PRETRAINED / ckpt.name  # only recognition changes: the shipped network
    return sweep.Item(name, Path(folder), spec, expect, source, evaluate_task, again="running it again", **trains)


def status(*args, **kwargs) -> tuple[bool, list[str], list[str]]:
    """(done, notes, stale) of one grid network (the arguments of `grid_item`), by `sweep.plan`."""
    action, notes, stale = sweep.plan(grid_item(*args, **kwargs))
    return action == "done", notes, stale


def _run(items, folder, break_lock: bool, desc: str, **how) -> list[Path]:
    check_executor(how["executor"], how["scheduler"])
    folder = check_output_folder(folder, "--out")
    for item in items:
        check_seed(item.spec["seed"], "--seeds")
        check_seed(item.spec["test_seed"], "--seeds plus --test-seed-offset")
    ran, _ = sweep.run(items, folder, break_lock, progress=True, desc=desc, **how)
    return [item.result.path for item in ran]


def run_grid(
    variants=VARIANTS,
    blocks=GRID_BLOCKS,
    seeds=GRID_SEEDS,
    scenes: int = GRID_SCENES,
    folder=DEFAULT_OUT,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    recognition_iterations: int | None = None,
    break_lock: bool = False,
    test_offset: int = 0,
) -> list[Path]:
    """Every (variant, block, seed) of the grid not done in `folder`, cheapest variants first, one sweep (`sweep.run`):
    jobs networks at once here (executor 'local'), or on the Dask cluster at `scheduler` ('dask');
    recognition_iterations: N to stop every evaluation's recognition after N iterations (None: each variant's own);
    test_offset: test each network of seed K on test seed K + test_offset instead (after the first run, which
    trains the networks)."""
    order = sorted(variants, key=lambda v: (v.retrains, VARIANTS.index(v) if v in VARIANTS else -1))
    items = [
        grid_item(v, b, k, scenes, folder, recognition_iterations, test_offset)
        for v, b, k in itertools.product(order, blocks, seeds)
    ]
    return _run(items, folder, break_lock, "what it takes", jobs=jobs, executor=executor, scheduler=scheduler)


def run_hard(
    seeds=HARD_SEEDS,
    scenes: int = HARD_SCENES,
    folder=DEFAULT_OUT,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    recognition_iterations: int | None = None,
    break_lock: bool = False,
) -> list[Path]:
    """The harder Block 4 (all orientto-blue withheld) with the shipped settings, one sweep (`sweep.run`)."""
    items = [grid_item(HARD, "4-hard", k, scenes, folder, recognition_iterations) for k in seeds]
    return _run(items, folder, break_lock, "block 4-hard", jobs=jobs, executor=executor, scheduler=scheduler)


def variants_for(names, recognition_iterations: int | None = None) -> list[Variant]:
    """The variants to run: the named ones (None: all). With --recognition-iterations, the
    variants that set their own recognition are left out of "all" and refused by name."""
    if names is None:
        return [v for v in VARIANTS if recognition_iterations is None or not v.recognition]
    chosen = [variant(n) for n in names]
    clash = [v.name for v in chosen if v.recognition and recognition_iterations is not None]
    if clash:
        raise ValueError(
            f"--variants {' '.join(clash)} set their own recognition iterations; "
            "leave them out, or leave out --recognition-iterations"
        )
    return chosen


def grid_rows(variants=(SHIPPED,) + VARIANTS, blocks=GRID_BLOCKS, folder=RESULTS) -> list[dict]:
    """One row per variant: its description and, per block, variant_findings (None if not run)."""
    per_block = lambda v: {f"block{b}": variant_findings(v.name, b, folder) for b in blocks}
    return [{"variant": v.name, "description": v.description, **per_block(v)} for v in variants]
