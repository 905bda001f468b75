"""What it takes: the choices of book/choices.md varied one at a time, and where a finding fails.

Three findings of the paper do not hold, or not robustly, with the shipped settings (book/03-05):
Block 1's transfer to the other cyan offsets does not fall with the offset; Block 2's moveto-cyan
transfers broadly to the other colours; Block 3's untrained moveto colours succeed on the mean of
three seeds, but single networks fail one. `VARIANTS` are the choices the paper leaves open, each
changed alone from the shipped settings; the grid is one sweep (`snnpb.sweep`) of hue-linear
networks of Blocks 1-3 under each variant (`<out>/<variant>/block<N>-seed<K>.json` and the trained
network beside it; a variant that changes only recognition evaluates the shipped networks), and the
harder Block 4 (every orientto-blue withheld, `block('4-hard')`) with the shipped settings. The
findings are scored by `snnpb.findings`; the shipped grid is read from `snnpb/pretrained/what-it-takes/`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from . import sweep
from .calibration import DEFAULT_CALIBRATION
from .episodes import EpisodeSettings
from .findings import GRID_COLUMNS, paper_findings, variant_findings, variant_mean  # noqa: F401  (the book reads them here)
from .findings import grid_findings as findings  # noqa: F401  (the book reads them from here)
from .paper import LEARNING_ITERATIONS, TEST_SCENES
from .results import GRID as RESULTS
from .results import GRID_SETUP as SETUP
from .results import (  # noqa: F401
    PRETRAINED,
    check_variant_result,
    grid_result_name,
    hard_tables,
    load_variant,
    network_name,
    read_variant_result,
)
from .tasks import evaluate_variant_task as evaluate_task  # noqa: F401  (the workers' functions)
from .tasks import train_variant_task as train_task  # noqa: F401
from .validate import RESULT_FORMAT, check_output_folder, command_line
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
        return {
            k: getattr(self, k) for k in ("model", "train", "recognition", "calibration", "retina") if getattr(self, k)
        }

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


SHIPPED = Variant(
    "shipped", "the shipped reproduction (snnpb/pretrained, every seed shipped: 10 per block; 280 scenes)"
)
VARIANTS = (
    Variant(
        "recognition-30",
        "recognition stopped after 30 iterations (shipped: 10,000, converged)",
        recognition={"iterations": 30},
    ),
    Variant("recognition-100", "recognition stopped after 100 iterations", recognition={"iterations": 100}),
    Variant(
        "retina-angular",
        "retina counts a sector's angular coverage only (the alternative in book/choices.md, Vision)",
        retina={"coverage": "angular"},
    ),
    Variant(
        "no-corridor",
        "no clear-path corridor: the dummy may stand between robot and target",
        calibration={"corridor": 0.0},
    ),
    Variant(
        "area-ahead",
        "placement area in front of the robot (robot at its near edge, not its centre)",
        calibration={"area_near": 0.0},
    ),
    Variant(
        "near-30", "objects may stand 30 cm from the robot (shipped: 50 cm)", calibration={"min_object_distance": 30.0}
    ),
    Variant("pb-4", "4 PB nodes (shipped: 6)", model={"n_pb": 4}),
    Variant("pb-10", "10 PB nodes", model={"n_pb": 10}),
    Variant("h-10", "10 hidden nodes (shipped: 20)", model={"n_h": 10}),
    Variant("h-40", "40 hidden nodes", model={"n_h": 40}),
    Variant(
        "alpha-1", "learning coefficient alpha = 1 for W and u (shipped: 2)", train={"alpha_w": 1.0, "alpha_u": 1.0}
    ),
    Variant("alpha-4", "alpha = 4", train={"alpha_w": 4.0, "alpha_u": 4.0}),
    Variant("iterations-10k", "10,000 learning iterations (shipped: 30,000)", train={"iterations": 10_000}),
    # the structural readings of the text (issue 33, item 3; ModelConfig and RecognitionConfig options)
    Variant(
        "no-vr-bias",
        "no bias unit in VR (footnote 2: MO_i = sum_j>=1 sC_ij VR_j; shipped: VR_0 = 1)",
        model={"vr_bias": False},
    ),
    Variant(
        "no-hidden-bias",
        "no bias in the sem-net: H and VR nodes without biases, VR without its bias unit",
        model={"vi_bias": False, "h_bias": False, "vr_bias": False},
    ),
    Variant("tanh-sc", "f_sC = tanh in Eq. (9) (shipped: linear)", model={"f_sc": "tanh"}),
    Variant("tanh-pb", "the pb-net sees tanh(u): PB squashed (shipped: u)", model={"pb_transfer": "tanh"}),
    Variant(
        "box-1",
        "recognition bounded in the box |u_k| <= 1, the projected momentum rule (shipped: unbounded)",
        recognition={"box": 1.0},
    ),
    Variant(
        "no-bias-tanh-pb",
        "the two readings that narrowed transfer most in Blocks 1-2 together: no-hidden-bias and tanh-pb",
        model={"vi_bias": False, "h_bias": False, "vr_bias": False, "pb_transfer": "tanh"},
    ),
)
STRUCTURAL = ("no-vr-bias", "no-hidden-bias", "tanh-sc", "tanh-pb", "box-1", "no-bias-tanh-pb")  # page 15.7
STRUCTURAL_BLOCKS = {  # the blocks each structural reading has shipped results of (page 15.7) ...
    "no-vr-bias": ("1", "2"),  # no narrower transfer in Blocks 1-2: not run further
    "no-hidden-bias": ("1", "2", "3"),
    "tanh-sc": ("1", "2"),  # no narrower transfer in Blocks 1-2: not run further
    "tanh-pb": ("1", "2", "3"),
    "box-1": ("1", "2", "3"),
    "no-bias-tanh-pb": ("1", "2", "3"),
}
STRUCTURAL_SEEDS = (0, 1, 2)  # ... with three seeds ...
STRUCTURAL_SCENES = TEST_SCENES  # ... on the shipped tables' 280 scenes, at test seeds K and K + 100
HARD = Variant(
    "block4-hard",
    "Block 4 with every orientto-blue withheld (book/choices.md, Interactions and blocks), shipped settings",
    always_trains=True,
)
BY_NAME = {v.name: v for v in VARIANTS}  # the runnable variants ("shipped" is read from snnpb/pretrained)


def variant(name: str) -> Variant:
    if name not in BY_NAME:
        raise ValueError(f"unknown variant {name!r}; valid: {', '.join(BY_NAME)}")
    return BY_NAME[name]


def result_path(variant_name: str, block_name, seed: int, folder=RESULTS, test_offset: int = 0) -> Path:
    """Where the grid result of network seed `seed` tested on test seed seed + test_offset lives."""
    return Path(folder) / variant_name / grid_result_name(block_name, seed, test_offset)


def checkpoint_path(v: Variant, block_name, seed: int, folder=DEFAULT_OUT) -> Path:
    """Where a retraining variant's network is kept: beside its result."""
    return Path(folder) / v.name / f"{network_name(block_name, SETUP, seed)}.pt"


def grid_item(
    v: Variant,
    block_name,
    seed: int,
    scenes: int,
    folder,
    recognition_iterations: int | None = None,
    test_offset: int = 0,
) -> sweep.Item:
    """One grid network as a sweep item: what its result (a diverged one: no test settings) and, for a
    retraining variant, its checkpoint must record (variant and overrides: where recorded; files
    of earlier versions do not). test_offset: evaluate the network of seed K on test seed
    K + test_offset (fresh recognition examples and scenes; the same checkpoint, trained if missing)."""
    from . import __version__
    from .model import ModelConfig

    b, n, iterations = str(block_name), recognition_iterations, v.train.get("iterations", LEARNING_ITERATIONS)
    budget = [] if n is None else ["--recognition-iterations", n]
    budget += ["--test-seed-offset", test_offset] if test_offset else []
    command = command_line(
        "what-it-takes",
        "--variants",
        v.name,
        "--blocks",
        b,
        "--seeds",
        seed,
        "--scenes",
        scenes,
        *budget,
        "--out",
        folder,
    )
    if v is HARD:
        command = command_line("what-it-takes", "--hard", *budget, "--out", folder)
    spec = {
        "variant": v,
        "block": b,
        "seed": seed,
        "scenes": scenes,
        "recognition_iterations": n,
        "test_seed": seed + test_offset,
        "command": command,
        "kit_version": __version__,
    }
    overrides = json.loads(json.dumps(v.overrides()))
    diverged = {
        "variant": v.name,
        "block": b,
        "setup": SETUP,
        "train_seed": seed,
        "overrides": overrides,
        "result_format": RESULT_FORMAT,
    }
    result = {
        **diverged,
        "scenes": scenes,
        "seed": seed + test_offset,
        "recognition_config": v.recognition_config(n).to_dict(),
        "recognition_budget": n is not None,
        "iterations": iterations,
    }
    want = {"block": b, "seed": seed, "iterations": iterations, "model_config": ModelConfig(SETUP, **v.model).to_dict()}
    recorded = {"variant": v.name, "overrides": overrides}
    ckpt = checkpoint_path(v, b, seed, folder)
    expect = sweep.Expect(
        result_path(v.name, b, seed, folder, test_offset),
        result,
        RESULT_DEFAULTS,
        check=check_variant_result,
        diverged=diverged,
    )
    if not v.retrains:
        return sweep.Item(
            f"{v.name} block {b} seed {seed}" + (f" test seed {seed + test_offset}" if test_offset else ""),
            Path(folder),
            spec,
            expect,
            PRETRAINED / ckpt.name,
            evaluate_task,
            again="running it again",
        )
    return sweep.Item(
        f"{v.name} block {b} seed {seed}" + (f" test seed {seed + test_offset}" if test_offset else ""),
        Path(folder),
        spec,
        expect,
        ckpt,
        evaluate_task,
        sweep.Expect(ckpt, want, recorded=recorded, setup=SETUP),
        train_task,
        again="running it again",
    )


def status(
    v: Variant,
    block_name,
    seed: int,
    scenes: int,
    folder=DEFAULT_OUT,
    recognition_iterations: int | None = None,
    test_offset: int = 0,
):
    """(done, notes, stale) of one grid network in `folder` (`sweep.plan`), at test seed seed + test_offset."""
    action, notes, stale = sweep.plan(
        grid_item(v, block_name, seed, scenes, folder, recognition_iterations, test_offset)
    )
    return action == "done", notes, stale


def run_network(
    v: Variant,
    block_name,
    seed: int,
    scenes: int = GRID_SCENES,
    folder=DEFAULT_OUT,
    jobs: int = 1,
    progress: bool = False,
    recognition_iterations: int | None = None,
) -> Path:
    """Train (unless only recognition changes, or a valid checkpoint is there) and evaluate one
    hue-linear network under `v`, here; writes result_path(...) atomically and returns it. A
    variant whose training diverges writes a result with `"diverged"` (the message) and no
    cells, so the grid records it rather than retrying forever."""
    item = dataclasses.replace(
        grid_item(v, block_name, seed, scenes, folder, recognition_iterations), eval_jobs=jobs, train_args=(progress,)
    )
    action, _, stale = sweep.plan(item)
    sweep.refuse_stale(stale, folder)
    sweep.run_here(item, "evaluate" if action == "done" else action)
    return item.result.path


def _run(items, folder, jobs: int, executor: str, scheduler, break_lock: bool, desc: str) -> list[Path]:
    from .executors import check_executor
    from .validate import check_seed

    check_executor(executor, scheduler)
    folder = check_output_folder(folder, "--out")
    for item in items:
        check_seed(item.spec["seed"], "--seeds")
        check_seed(item.spec["test_seed"], "--seeds plus --test-seed-offset")
    ran = sweep.run(
        items, folder, break_lock, executor=executor, jobs=jobs, scheduler=scheduler, progress=True, desc=desc
    )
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
    """Every (variant, block, seed) of the grid not done in `folder`, cheapest variants first;
    resumable. jobs networks at once here (executor 'local'), or on the Dask cluster at
    `scheduler` ('dask'); recognition_iterations: N to stop every evaluation's recognition after
    N iterations (None: each variant's own); test_offset: test each network of seed K on test
    seed K + test_offset instead (run it after the first run, which trains the networks).
    Raises executors.TasksFailed at the end if a network failed (the others finished). Holds the
    folder's lock (break_lock: --break-lock)."""
    order = sorted(variants, key=lambda v: (v.retrains, VARIANTS.index(v) if v in VARIANTS else -1))
    items = [
        grid_item(v, b, k, scenes, folder, recognition_iterations, test_offset)
        for v in order
        for b in blocks
        for k in seeds
    ]
    return _run(items, folder, jobs, executor, scheduler, break_lock, "what it takes")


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
    """The harder Block 4 (all orientto-blue withheld) with the shipped settings; resumable; holds the folder's lock."""
    items = [grid_item(HARD, "4-hard", k, scenes, folder, recognition_iterations) for k in seeds]
    return _run(items, folder, jobs, executor, scheduler, break_lock, "block 4-hard")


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
    return [
        {
            "variant": v.name,
            "description": v.description,
            **{f"block{b}": variant_findings(v.name, b, folder) for b in blocks},
        }
        for v in variants
    ]
