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
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import sweep
from .calibration import DEFAULT_CALIBRATION
from .episodes import EpisodeSettings
from .findings import grid_findings as findings, paper_findings  # noqa: F401  (the book reads them from here)
from .interactions import block
from .paper import LEARNING_ITERATIONS, TEST_SCENES
from .results import GRID as RESULTS
from .results import GRID_SETUP as SETUP
from .results import PRETRAINED, check_variant_result, load_variant, network_name, read_variant_result  # noqa: F401
from .validate import RESULT_FORMAT, check_output_folder, check_trained_block, command_line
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

    def settings(self) -> EpisodeSettings:
        return EpisodeSettings(retina=RetinaConfig(**self.retina), calibration=dataclasses.replace(DEFAULT_CALIBRATION, **self.calibration))


SHIPPED = Variant("shipped", "the shipped reproduction (snnpb/pretrained, every seed shipped: 10 for Blocks 3 and 4, 3 for Blocks 1 and 2; 280 scenes)")
VARIANTS = (
    Variant("recognition-30", "recognition stopped after 30 iterations (shipped: 10,000, converged)", recognition={"iterations": 30}),
    Variant("recognition-100", "recognition stopped after 100 iterations", recognition={"iterations": 100}),
    Variant("retina-angular", "retina counts a sector's angular coverage only (the alternative in book/choices.md, Vision)", retina={"coverage": "angular"}),
    Variant("no-corridor", "no clear-path corridor: the dummy may stand between robot and target", calibration={"corridor": 0.0}),
    Variant("area-ahead", "placement area in front of the robot (robot at its near edge, not its centre)", calibration={"area_near": 0.0}),
    Variant("near-30", "objects may stand 30 cm from the robot (shipped: 50 cm)", calibration={"min_object_distance": 30.0}),
    Variant("pb-4", "4 PB nodes (shipped: 6)", model={"n_pb": 4}),
    Variant("pb-10", "10 PB nodes", model={"n_pb": 10}),
    Variant("h-10", "10 hidden nodes (shipped: 20)", model={"n_h": 10}),
    Variant("h-40", "40 hidden nodes", model={"n_h": 40}),
    Variant("alpha-1", "learning coefficient alpha = 1 for W and u (shipped: 2)", train={"alpha_w": 1.0, "alpha_u": 1.0}),
    Variant("alpha-4", "alpha = 4", train={"alpha_w": 4.0, "alpha_u": 4.0}),
    Variant("iterations-10k", "10,000 learning iterations (shipped: 30,000)", train={"iterations": 10_000}),
    # the structural readings of the text (issue 33, item 3; ModelConfig and RecognitionConfig options)
    Variant("no-vr-bias", "no bias unit in VR (footnote 2: MO_i = sum_j>=1 sC_ij VR_j; shipped: VR_0 = 1)", model={"vr_bias": False}),
    Variant("no-hidden-bias", "no bias in the sem-net: H and VR nodes without biases, VR without its bias unit", model={"vi_bias": False, "h_bias": False, "vr_bias": False}),
    Variant("tanh-sc", "f_sC = tanh in Eq. (9) (shipped: linear)", model={"f_sc": "tanh"}),
    Variant("tanh-pb", "the pb-net sees tanh(u): PB squashed (shipped: u)", model={"pb_transfer": "tanh"}),
    Variant("box-1", "recognition bounded in the box |u_k| <= 1, the projected momentum rule (shipped: unbounded)", recognition={"box": 1.0}),
)
HARD = Variant("block4-hard", "Block 4 with every orientto-blue withheld (book/choices.md, Interactions and blocks), shipped settings", always_trains=True)
BY_NAME = {v.name: v for v in VARIANTS}  # the runnable variants ("shipped" is read from snnpb/pretrained)


def variant(name: str) -> Variant:
    if name not in BY_NAME:
        raise ValueError(f"unknown variant {name!r}; valid: {', '.join(BY_NAME)}")
    return BY_NAME[name]


def result_path(variant_name: str, block_name, seed: int, folder=RESULTS) -> Path:
    return Path(folder) / variant_name / f"block{block_name}-seed{seed}.json"


def checkpoint_path(v: Variant, block_name, seed: int, folder=DEFAULT_OUT) -> Path:
    """Where a retraining variant's network is kept: beside its result."""
    return Path(folder) / v.name / f"{network_name(block_name, SETUP, seed)}.pt"


def _overrides(v: Variant) -> dict:
    return {k: getattr(v, k) for k in ("model", "train", "recognition", "calibration", "retina") if getattr(v, k)}


def recognition_config(v: Variant, recognition_iterations: int | None = None):
    """The RecognitionConfig a grid network is evaluated with: the variant's, with the
    iterations of --recognition-iterations where given."""
    from .recognition import RecognitionConfig

    extra = {} if recognition_iterations is None else {"iterations": recognition_iterations}
    return RecognitionConfig(**{**v.recognition, **extra})


def grid_item(v: Variant, block_name, seed: int, scenes: int, folder, recognition_iterations: int | None = None) -> sweep.Item:
    """One grid network as a sweep item: what its result (a diverged one: no test settings) and, for a
    retraining variant, its checkpoint must record (variant and overrides: where recorded; files
    of earlier versions do not)."""
    from . import __version__
    from .model import ModelConfig

    b, n, iterations = str(block_name), recognition_iterations, v.train.get("iterations", LEARNING_ITERATIONS)
    budget = [] if n is None else ["--recognition-iterations", n]
    command = command_line("what-it-takes", "--variants", v.name, "--blocks", b, "--seeds", seed, "--scenes", scenes, *budget, "--out", folder)
    if v is HARD:
        command = command_line("what-it-takes", "--hard", *budget, "--out", folder)
    spec = {"variant": v, "block": b, "seed": seed, "scenes": scenes, "recognition_iterations": n, "command": command,
            "kit_version": __version__}
    overrides = json.loads(json.dumps(_overrides(v)))
    diverged = {"variant": v.name, "block": b, "setup": SETUP, "train_seed": seed, "overrides": overrides, "result_format": RESULT_FORMAT}
    result = {**diverged, "scenes": scenes, "seed": seed, "recognition_config": recognition_config(v, n).to_dict(),
              "recognition_budget": n is not None, "iterations": iterations}
    want = {"block": b, "seed": seed, "iterations": iterations, "model_config": ModelConfig(SETUP, **v.model).to_dict()}
    recorded = {"variant": v.name, "overrides": overrides}
    ckpt = checkpoint_path(v, b, seed, folder)
    expect = sweep.Expect(result_path(v.name, b, seed, folder), result, RESULT_DEFAULTS, check=check_variant_result, diverged=diverged)
    if not v.retrains:
        return sweep.Item(f"{v.name} block {b} seed {seed}", Path(folder), spec, expect, PRETRAINED / ckpt.name, evaluate_task,
                          again="running it again")
    return sweep.Item(f"{v.name} block {b} seed {seed}", Path(folder), spec, expect, ckpt, evaluate_task,
                      sweep.Expect(ckpt, want, recorded=recorded, setup=SETUP), train_task, again="running it again")


def status(v: Variant, block_name, seed: int, scenes: int, folder=DEFAULT_OUT, recognition_iterations: int | None = None):
    """(done, notes, stale) of one grid network in `folder` (`sweep.plan`)."""
    action, notes, stale = sweep.plan(grid_item(v, block_name, seed, scenes, folder, recognition_iterations))
    return action == "done", notes, stale


def _payload_head(spec: dict) -> dict:
    v = spec["variant"]
    return {"variant": v.name, "description": v.description, "block": spec["block"], "setup": SETUP, "train_seed": spec["seed"],
            "overrides": _overrides(v), "result_format": RESULT_FORMAT, "command": spec["command"]}


def train_task(spec: dict, progress: bool = False) -> dict[str, bytes]:
    """Train one grid network under its variant in a private temporary folder: {'<variant>/<name>.pt':
    bytes}, or, if the training diverged, {'<variant>/block<N>-seed<K>.json': the diverged result}."""
    import tempfile

    from .checkpoint import save_result
    from .executors import check_kit_version, json_bytes
    from .experiment import train_network
    from .learning import TrainingDiverged, paper_train_config
    from .model import ModelConfig

    check_kit_version(spec["kit_version"])
    v, block_name, seed = spec["variant"], spec["block"], spec["seed"]
    t0 = time.perf_counter()
    config = paper_train_config(SETUP, seed=seed, threads=1, progress=progress, **v.train)
    try:
        result = train_network(block_name, SETUP, seed, train_config=config, model_config=ModelConfig(SETUP, **v.model), settings=v.settings())
    except TrainingDiverged as e:
        payload = {**_payload_head(spec), "diverged": str(e), "seconds": round(time.perf_counter() - t0, 1)}
        return {f"{v.name}/block{block_name}-seed{seed}.json": json_bytes(payload)}
    result.metadata.update({"variant": v.name, "overrides": _overrides(v)})
    with tempfile.TemporaryDirectory(prefix="snnpb-train-") as tmp:
        ckpt = Path(tmp) / "network.pt"
        save_result(str(ckpt), result, block_name, [it.label for it in block(block_name)], command=spec["command"])
        return {f"{v.name}/{network_name(block_name, SETUP, seed)}.pt": ckpt.read_bytes()}


def evaluate_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """Evaluate one grid network (its checkpoint's bytes) under its variant's settings:
    {'<variant>/block<N>-seed<K>.json': bytes}."""
    from .checkpoint import checkpoint_sha256, load_checkpoint_bytes
    from .executors import check_kit_version, json_bytes
    from .experiment import evaluate_network

    check_kit_version(spec["kit_version"])
    v, n = spec["variant"], spec["recognition_iterations"]
    t0 = time.perf_counter()
    net, u, meta, _ = load_checkpoint_bytes(checkpoint, setup=SETUP)
    check_trained_block(meta, len(u), f"the checkpoint of {v.name}/{network_name(spec['block'], SETUP, spec['seed'])}.pt")
    evaluation = evaluate_network(net, spec["block"], scenes=spec["scenes"], seed=spec["seed"], recognition_config=recognition_config(v),
                                  settings=v.settings(), jobs=jobs, recognition_iterations=n)
    seconds = time.perf_counter() - t0 + (meta.get("seconds", 0.0) if v.retrains else 0.0)  # training (where retrained) and evaluation
    payload = {**_payload_head(spec), **evaluation.to_json_dict()}
    payload.update({"variant": v.name, "block": spec["block"], "setup": SETUP, "train_seed": spec["seed"],
                    "final_training_error": meta["final_error"], "iterations": meta["iterations"], "seconds": round(seconds, 1),
                    "checkpoint_sha256": checkpoint_sha256(checkpoint)})
    return {f"{v.name}/block{spec['block']}-seed{spec['seed']}.json": json_bytes(payload)}


def run_network(v: Variant, block_name, seed: int, scenes: int = GRID_SCENES, folder=DEFAULT_OUT, jobs: int = 1, progress: bool = False,
                recognition_iterations: int | None = None) -> Path:
    """Train (unless only recognition changes, or a valid checkpoint is there) and evaluate one
    hue-linear network under `v`, here; writes result_path(...) atomically and returns it. A
    variant whose training diverges writes a result with `"diverged"` (the message) and no
    cells, so the grid records it rather than retrying forever."""
    item = dataclasses.replace(grid_item(v, block_name, seed, scenes, folder, recognition_iterations), eval_jobs=jobs,
                               train_args=(progress,))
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
    ran = sweep.run(items, folder, break_lock, executor=executor, jobs=jobs, scheduler=scheduler, progress=True, desc=desc)
    return [item.result.path for item in ran]


def run_grid(variants=VARIANTS, blocks=GRID_BLOCKS, seeds=GRID_SEEDS, scenes: int = GRID_SCENES, folder=DEFAULT_OUT, jobs: int = 1,
             executor: str = "local", scheduler: str | None = None, recognition_iterations: int | None = None,
             break_lock: bool = False) -> list[Path]:
    """Every (variant, block, seed) of the grid not done in `folder`, cheapest variants first;
    resumable. jobs networks at once here (executor 'local'), or on the Dask cluster at
    `scheduler` ('dask'); recognition_iterations: N to stop every evaluation's recognition after
    N iterations (None: each variant's own). Raises executors.TasksFailed at the end if a network
    failed (the others finished). Holds the folder's lock (break_lock: --break-lock)."""
    order = sorted(variants, key=lambda v: (v.retrains, VARIANTS.index(v) if v in VARIANTS else -1))
    items = [grid_item(v, b, k, scenes, folder, recognition_iterations) for v in order for b in blocks for k in seeds]
    return _run(items, folder, jobs, executor, scheduler, break_lock, "what it takes")


def run_hard(seeds=HARD_SEEDS, scenes: int = HARD_SCENES, folder=DEFAULT_OUT, jobs: int = 1, executor: str = "local",
             scheduler: str | None = None, recognition_iterations: int | None = None, break_lock: bool = False) -> list[Path]:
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
        raise ValueError(f"--variants {' '.join(clash)} set their own recognition iterations; leave them out, or leave out --recognition-iterations")
    return chosen


def variant_findings(variant_name: str, block_name, folder=RESULTS) -> dict | None:
    """{metric: (mean over seeds, min over seeds, max over seeds)}; None if nothing has run.
    With a diverged seed the metric is NaN and `diverged` counts the seeds."""
    per_seed = load_variant(variant_name, block_name, folder)
    if not per_seed:
        return None
    ok = [findings(t, block_name) for t in per_seed.values() if t is not None]
    out = {"seeds": len(per_seed), "diverged": sum(t is None for t in per_seed.values())}
    for key in findings(np.zeros((6, 6)), block_name):
        values = np.array([f[key] for f in ok]) if ok else np.array([np.nan])
        out[key] = (float(values.mean()), float(values.min()), float(values.max()))
    return out


def grid_rows(variants=(SHIPPED,) + VARIANTS, blocks=GRID_BLOCKS, folder=RESULTS) -> list[dict]:
    """One row per variant: its description and, per block, variant_findings (None if not run)."""
    return [{"variant": v.name, "description": v.description, **{f"block{b}": variant_findings(v.name, b, folder) for b in blocks}} for v in variants]


def hard_tables(folder=RESULTS) -> dict:
    """{seed: (6, 6) success} of the harder Block 4."""
    return load_variant("block4-hard", "4-hard", folder)


GRID_COLUMNS = (  # (block, metric, header) of the book's grid table
    ("1", "cyan +-18", "B1 cyan +-18"),
    ("1", "cyan +-30", "B1 cyan +-30"),
    ("2", "moveto others", "B2 moveto others"),
    ("3", "moveto untrained mean", "B3 moveto mean"),
    ("3", "moveto untrained worst", "B3 moveto worst"),
)


def variant_mean(variant_name: str, block_name, folder=RESULTS):
    """(6, 6) mean success over the seeds of one variant and block that did not diverge; None if none."""
    tables = [t for t in load_variant(variant_name, block_name, folder).values() if t is not None]
    return np.mean(tables, axis=0) if tables else None
