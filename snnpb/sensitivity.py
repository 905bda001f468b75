"""What it takes: the choices of book/choices.md varied one at a time, and where a finding fails.

Three findings of the paper do not hold, or not robustly, with the shipped settings (book/03-05):

- Block 1: transfer from orient+0-cyan to the other cyan offsets falls with the offset distance
  (paper: 45-56% at +-18 deg, 4-17% at +-30 deg); ours stays near 80% at every offset.
- Block 2: training moveto-cyan transfers to moveto with other colours only weakly in the paper
  (3-38%, mean 18%); ours transfers much more broadly.
- Block 3: every untrained moveto colour succeeds (paper 81-91%); ours does on the mean of three
  seeds, but single networks fail one colour.

`VARIANTS` are the choices the paper leaves open, each changed alone from the shipped settings
(`snnpb.calibration`, `snnpb.vision.RetinaConfig`, `snnpb.model.ModelConfig`,
`snnpb.learning.paper_train_config`, `snnpb.recognition.RecognitionConfig`). `run_grid` trains
and evaluates hue-linear networks of Blocks 1-3 under each variant (a few seeds), writing one JSON
result per network atomically and skipping finished ones, so it resumes after an interruption.
A variant that changes only recognition reuses the shipped checkpoints. The networks run as the
reproduction's do (`snnpb.executors`: here, in `jobs` worker processes, or on a Dask cluster;
`train_task` and `evaluate_task` return bytes, this process checks and writes them);
`recognition_iterations` stops every evaluation's recognition after N iterations. `findings` reduces a
result table to the numbers the three findings are about; `grid_rows` makes the book's table.

The shipped grid is read from the package (`snnpb/pretrained/what-it-takes/`, RESULTS); new runs
write only into their own folder (`--out`, default `runs/what-it-takes` in the working
directory): `<out>/<variant>/block<N>-seed<K>.json` and the trained network beside it. On
resume a result counts as done only if it parses, validates and was made with the settings asked
for now (variant and its overrides, block, seed, test scenes, recognition settings, iterations,
result format); an unreadable or invalid file is made again, and a valid one made with other
settings stops the run before any work (StaleResults, naming the file and the mismatch). A run
holds its folder's lock (`snnpb.folder_lock`: a second run into the folder stops before any work)
and checks each file's settings again just before writing it; the readers read only the files a
run names (`variant_files`), each of which must hold the network its name says.

The harder Block 4 (book/choices.md, Interactions and blocks; every orientto-blue withheld, `block('4-hard')`) runs here too with
the shipped settings: it tests interpolation in hue rather than the main reproduction.

Length: about 600 lines, because the grid's variants, its tasks with their resume checks and the readers of its findings share one result layout (as `reproduction` does for the main tables).
"""

from __future__ import annotations

import dataclasses
import json
import re
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from .atomic import clean_orphans
from .folder_lock import check_writer, folder_lock
from .calibration import DEFAULT_CALIBRATION
from .episodes import EpisodeSettings
from .interactions import COLOURS, ROW_NAMES, block
from .checkpoint import made_from_another_checkpoint
from .reproduction import PRETRAINED, cells_to_table, network_name, read_network_result, refuse_stale, result_files
from .validate import (RESULT_FORMAT, check_cells, check_fields, check_output_folder, check_trained_block, command_line,
                       mismatches, read_json)
from .vision import RetinaConfig

SETUP = "hue-linear"  # the grid varies one setup: the paper's main one
GRID_BLOCKS = ("1", "2", "3")  # the blocks whose findings fail or swing
BLOCK4_VARIANTS = ("pb-10", "near-30", "iterations-10k")  # the variants that made Block 3 robust, also run on Block 4
BLOCK4_SEEDS = (0, 1, 2)  # seeds of those Block 4 runs: does compositionality survive them?
GRID_SEEDS = (0, 1)  # seeds per variant: two, to see a swing without the cost of three
GRID_SCENES = 140  # test scenes per interaction (shipped tables: 280); binomial SE <= 4.2 points
HARD_SEEDS = (0, 1, 2)  # seeds of the harder Block 4
HARD_SCENES = 280  # test scenes per interaction of the harder Block 4, as shipped
RESULTS = PRETRAINED / "what-it-takes"  # the shipped grid (read only)
DEFAULT_OUT = Path("runs") / "what-it-takes"  # where new runs write, relative to the working directory

CYAN, ROW = COLOURS.index("cyan"), {name: r for r, name in enumerate(ROW_NAMES)}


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
)
HARD = Variant("block4-hard", "Block 4 with every orientto-blue withheld (book/choices.md, Interactions and blocks), shipped settings", always_trains=True)
BY_NAME = {v.name: v for v in VARIANTS}  # the runnable variants ("shipped" is read from snnpb/pretrained)


def variant(name: str) -> Variant:
    if name not in BY_NAME:
        raise ValueError(f"unknown variant {name!r}; valid: {', '.join(BY_NAME)}")
    return BY_NAME[name]


def result_path(variant_name: str, block_name, seed: int, folder=RESULTS) -> Path:
    return Path(folder) / variant_name / f"block{block_name}-seed{seed}.json"


def check_variant_result(payload: dict, where) -> dict:
    """payload, a grid result, after validation: names its variant / block / seed, and holds
    either a valid success table or the message of a diverged training; ValueError naming `where`."""
    check_fields(payload, where, {"variant": str, "block": str, "train_seed": int})
    if "diverged" in payload:
        check_fields(payload, where, {"diverged": str})
    else:
        check_cells(payload, where)
    return payload


def read_variant_result(path) -> dict:
    """A grid result file after validation (parses, then `check_variant_result`); ValueError naming the file."""
    return check_variant_result(read_json(path), path)


def _overrides(v: Variant) -> dict:
    return {k: getattr(v, k) for k in ("model", "train", "recognition", "calibration", "retina") if getattr(v, k)}


def recognition_config(v: Variant, recognition_iterations: int | None = None):
    """The RecognitionConfig a grid network is evaluated with: the variant's, with the
    iterations of --recognition-iterations where given."""
    from .recognition import RecognitionConfig

    extra = {} if recognition_iterations is None else {"iterations": recognition_iterations}
    return RecognitionConfig(**{**v.recognition, **extra})


def expected_result(v: Variant, block_name, seed: int, scenes: int, diverged: bool = False, recognition_iterations: int | None = None) -> dict:
    """The settings a grid result must record to count as done (a diverged one: no test settings)."""
    out = {"variant": v.name, "block": str(block_name), "setup": SETUP, "train_seed": seed,
           "overrides": json.loads(json.dumps(_overrides(v))), "result_format": RESULT_FORMAT}
    if not diverged:
        out.update({"scenes": scenes, "seed": seed, "recognition_config": recognition_config(v, recognition_iterations).to_dict(),
                    "recognition_budget": recognition_iterations is not None, "iterations": v.train.get("iterations", 30_000)})
    return out


RESULT_DEFAULTS = {"result_format": 1, "recognition_budget": False}  # what a key missing from a grid result means


def checkpoint_path(v: Variant, block_name, seed: int, folder=DEFAULT_OUT) -> Path:
    """Where a retraining variant's network is kept: beside its result."""
    return Path(folder) / v.name / f"{network_name(block_name, SETUP, seed)}.pt"


def _expected_checkpoint(v: Variant, block_name, seed: int):
    """(wanted, recorded) metadata of a retraining variant's checkpoint: wanted always, recorded
    where the file records it (files of earlier versions do not)."""
    from .model import ModelConfig

    want = {"block": str(block_name), "seed": seed, "iterations": v.train.get("iterations", 30_000),
            "model_config": ModelConfig(SETUP, **v.model).to_dict()}
    recorded = {"variant": v.name, "overrides": json.loads(json.dumps(_overrides(v)))}
    return want, recorded


def plan(v: Variant, block_name, seed: int, scenes: int, folder=DEFAULT_OUT, recognition_iterations: int | None = None):
    """(action, notes, stale) of one grid network in `folder`: action 'done', 'evaluate' (the
    result is missing; a valid checkpoint, or the shipped one for a variant that only changes
    recognition, is there) or 'train'; notes and stale as `reproduction.plan`'s."""
    path = result_path(v.name, block_name, seed, folder)
    notes, stale = [], []
    if path.exists():
        try:
            payload = read_variant_result(path)
        except ValueError as e:
            notes.append(f"{e}: running it again")
        else:
            bad = mismatches(payload, expected_result(v, block_name, seed, scenes, "diverged" in payload, recognition_iterations), RESULT_DEFAULTS)
            bad += made_from_another_checkpoint(payload, _source_checkpoint(v, block_name, seed, folder))
            if not bad:
                return "done", notes, stale
            stale.append(f"{path}: {', '.join(bad)}")
    if not v.retrains:
        return "evaluate", notes, stale
    ckpt = checkpoint_path(v, block_name, seed, folder)
    if not ckpt.exists():
        return "train", notes, stale
    from .checkpoint import load_checkpoint

    try:
        _, _, meta, _ = load_checkpoint(ckpt, setup=SETUP)
    except ValueError as e:
        notes.append(f"{e}: training again")
        return "train", notes, stale
    want, recorded = _expected_checkpoint(v, block_name, seed)
    bad = mismatches(meta, want) + mismatches(meta, recorded, defaults=recorded)  # checked where recorded (not before this version)
    if bad:
        stale.append(f"{ckpt}: {', '.join(bad)}")
    return "evaluate", notes, stale


def status(v: Variant, block_name, seed: int, scenes: int, folder=DEFAULT_OUT, recognition_iterations: int | None = None):
    """(done, notes, stale) of one grid network in `folder` (see `plan` and the module docstring)."""
    action, notes, stale = plan(v, block_name, seed, scenes, folder, recognition_iterations)
    return action == "done", notes, stale


# --- one grid network: the tasks (snnpb.executors) and what the client does with their files ----

def grid_spec(v: Variant, block_name, seed: int, scenes: int, folder, recognition_iterations: int | None = None) -> dict:
    """The settings of one grid network: all its tasks need (the variant is a frozen dataclass)."""
    from . import __version__

    budget = [] if recognition_iterations is None else ["--recognition-iterations", recognition_iterations]
    command = command_line("what-it-takes", "--variants", v.name, "--blocks", block_name, "--seeds", seed,
                           "--scenes", scenes, *budget, "--out", folder)
    if v is HARD:
        command = command_line("what-it-takes", "--hard", *budget, "--out", folder)
    return {"variant": v, "block": str(block_name), "seed": seed, "scenes": scenes, "recognition_iterations": recognition_iterations,
            "command": command, "kit_version": __version__}


def _result_name(spec: dict) -> str:
    return f"{spec['variant'].name}/block{spec['block']}-seed{spec['seed']}.json"


def _checkpoint_name(spec: dict) -> str:
    return f"{spec['variant'].name}/{network_name(spec['block'], SETUP, spec['seed'])}.pt"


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
        return {_result_name(spec): json_bytes({**_payload_head(spec), "diverged": str(e), "seconds": round(time.perf_counter() - t0, 1)})}
    result.metadata.update({"variant": v.name, "overrides": _overrides(v)})
    with tempfile.TemporaryDirectory(prefix="snnpb-train-") as tmp:
        ckpt = Path(tmp) / "network.pt"
        save_result(str(ckpt), result, block_name, [it.label for it in block(block_name)], command=spec["command"])
        return {_checkpoint_name(spec): ckpt.read_bytes()}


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
    check_trained_block(meta, len(u), f"the checkpoint of {_checkpoint_name(spec)}")
    evaluation = evaluate_network(net, spec["block"], scenes=spec["scenes"], seed=spec["seed"], recognition_config=recognition_config(v),
                                  settings=v.settings(), jobs=jobs, recognition_iterations=n)
    seconds = time.perf_counter() - t0 + (meta.get("seconds", 0.0) if v.retrains else 0.0)  # training (where retrained) and evaluation
    payload = {**_payload_head(spec), **evaluation.to_json_dict()}
    payload.update({"variant": v.name, "block": spec["block"], "setup": SETUP, "train_seed": spec["seed"],
                    "final_training_error": meta["final_error"], "iterations": meta["iterations"], "seconds": round(seconds, 1),
                    "checkpoint_sha256": checkpoint_sha256(checkpoint)})
    return {_result_name(spec): json_bytes(payload)}


def _take_result(folder, spec: dict, files: dict) -> str:
    """Client side of a task that made the result: check it as `plan` would, write it; the done line."""
    from .executors import expect_files, write_bytes

    name = _result_name(spec)
    data = expect_files(files, [name])[name]
    where = f"the result made for {name}"
    try:
        payload = json.loads(data)
    except ValueError as e:
        raise ValueError(f"{where} is not JSON: {e}") from None
    check_variant_result(payload, where)
    v, diverged = spec["variant"], "diverged" in payload
    bad = mismatches(payload, expected_result(v, spec["block"], spec["seed"], spec["scenes"], diverged, spec["recognition_iterations"]), RESULT_DEFAULTS)
    if bad:
        raise ValueError(f"{where} does not hold what was asked: {', '.join(bad)}")
    _check_before_write(folder, spec, name)
    write_bytes(Path(folder) / name, data)
    label = f"{v.name} block {spec['block']} seed {spec['seed']}"
    if diverged:
        return f"{label}: training diverged ({payload['diverged']})"
    return f"{label}: mean success {100 * np.nanmean(cells_to_table(payload)):.0f}%"


def _take_training(folder, spec: dict, eval_jobs: int, files: dict):
    """Client side of train_task: a diverged result is written as the network's result; a
    checkpoint is checked as `plan` would, written, and evaluated next."""
    from .checkpoint import load_checkpoint_bytes
    from .executors import expect_files, write_bytes

    if _result_name(spec) in files:
        return _take_result(folder, spec, files)
    name = _checkpoint_name(spec)
    data = expect_files(files, [name])[name]
    _, _, meta, _ = load_checkpoint_bytes(data, setup=SETUP)
    want, recorded = _expected_checkpoint(spec["variant"], spec["block"], spec["seed"])
    bad = mismatches(meta, {**want, **recorded})
    if bad:
        raise ValueError(f"the checkpoint trained for {name} does not hold what was asked: {', '.join(bad)}")
    _check_before_write(folder, spec, name)
    write_bytes(Path(folder) / name, data)
    return _evaluation(folder, spec, eval_jobs)


def _check_before_write(folder, spec: dict, name: str) -> None:
    """Before a grid file (`name`: its result or its checkpoint) is written: the folder is still this
    run's (`folder_lock.check_writer`), and the file there now, if any, was not made with other
    settings since the run planned (a file that does not load is made again, as in `plan`)."""
    from .checkpoint import load_checkpoint

    check_writer(folder)
    path = Path(folder) / name
    if not path.exists():
        return
    v, b, k = spec["variant"], spec["block"], spec["seed"]
    try:
        if path.suffix == ".pt":
            want, recorded = _expected_checkpoint(v, b, k)
            meta = load_checkpoint(path, setup=SETUP)[2]
            bad = mismatches(meta, want) + mismatches(meta, recorded, defaults=recorded)
        else:
            payload = read_variant_result(path)
            expect = expected_result(v, b, k, spec["scenes"], "diverged" in payload, spec["recognition_iterations"])
            bad = mismatches(payload, expect, RESULT_DEFAULTS)
    except (ValueError, FileNotFoundError):
        return
    if bad:
        raise ValueError(f"{path} was made meanwhile with other settings than asked for now ({', '.join(bad)}): "
                         "not overwritten")


def _source_checkpoint(v: Variant, block_name, seed: int, folder) -> Path:
    """The checkpoint a grid result is made from: the variant's own network in `folder` where it
    retrains, else the shipped network."""
    return checkpoint_path(v, block_name, seed, folder) if v.retrains else PRETRAINED / f"{network_name(block_name, SETUP, seed)}.pt"


def _evaluation(folder, spec: dict, eval_jobs: int):
    from .executors import Task

    v = spec["variant"]
    ckpt = _source_checkpoint(v, spec["block"], spec["seed"], folder)
    return Task(_result_name(spec), evaluate_task, (spec, ckpt.read_bytes(), eval_jobs), partial(_take_result, folder, spec), "evaluate")


def network_task(folder, spec: dict, action: str, eval_jobs: int = 1, progress: bool = False):
    """The first task of one grid network: its training, or (action 'evaluate') its evaluation."""
    from .executors import Task

    if action == "evaluate":
        return _evaluation(folder, spec, eval_jobs)
    return Task(_result_name(spec), train_task, (spec, progress), partial(_take_training, folder, spec, eval_jobs), "train")


def run_network(v: Variant, block_name, seed: int, scenes: int = GRID_SCENES, folder=DEFAULT_OUT, jobs: int = 1, progress: bool = False,
                recognition_iterations: int | None = None) -> Path:
    """Train (unless only recognition changes, or a valid checkpoint is there) and evaluate one
    hue-linear network under `v`, here; writes result_path(...) atomically and returns it. A
    variant whose training diverges writes a result with `"diverged"` (the message) and no
    cells, so the grid records it rather than retrying forever."""
    from .executors import Task

    action, _, stale = plan(v, block_name, seed, scenes, folder, recognition_iterations)
    refuse_stale(stale, folder)
    task = network_task(folder, grid_spec(v, block_name, seed, scenes, folder, recognition_iterations), "evaluate" if action == "done" else action,
                        eval_jobs=jobs, progress=progress)
    while isinstance(task, Task):
        task = task.then(task.function(*task.args))
    return result_path(v.name, block_name, seed, folder)


def _todo(items, scenes: int, folder, recognition_iterations: int | None = None) -> list:
    """(variant, block, seed, action) of the items not done in folder; StaleResults before any
    work if finished files there were made with other settings."""
    from .validate import check_seed

    folder = check_output_folder(folder, "--out")
    todo, stale = [], []
    for v, b, k in items:
        check_seed(k, "--seeds")
        clean_orphans(Path(folder) / v.name)
        action, notes, bad = plan(v, b, k, scenes, folder, recognition_iterations)
        for note in notes:
            print(note, flush=True)
        stale += bad
        if action != "done":
            todo.append((v, b, k, action))
    refuse_stale(stale, folder)
    return todo


def _run(todo, scenes: int, folder, jobs: int, executor: str, scheduler, recognition_iterations, desc: str) -> list[Path]:
    from .executors import run_tasks

    tasks = [network_task(folder, grid_spec(v, b, k, scenes, folder, recognition_iterations), action) for v, b, k, action in todo]
    run_tasks(tasks, executor=executor, jobs=jobs, scheduler=scheduler, progress=True, desc=desc)
    return [result_path(v.name, b, k, folder) for v, b, k, _ in todo]


def run_grid(variants=VARIANTS, blocks=GRID_BLOCKS, seeds=GRID_SEEDS, scenes: int = GRID_SCENES, folder=DEFAULT_OUT, jobs: int = 1,
             executor: str = "local", scheduler: str | None = None, recognition_iterations: int | None = None,
             break_lock: bool = False) -> list[Path]:
    """Every (variant, block, seed) of the grid not done in `folder`, cheapest variants first;
    resumable. jobs networks at once here (executor 'local'), or on the Dask cluster at
    `scheduler` ('dask'); recognition_iterations: N to stop every evaluation's recognition after
    N iterations (None: each variant's own, converged unless it says otherwise). Raises
    executors.TasksFailed at the end if a network failed (the others finished). Holds the
    folder's lock while it runs (`snnpb.folder_lock`; break_lock: --break-lock)."""
    from .executors import check_executor

    check_executor(executor, scheduler)
    with folder_lock(check_output_folder(folder, "--out"), break_lock):
        items = [(v, b, k) for v in variants for b in blocks for k in seeds]
        todo = _todo(items, scenes, folder, recognition_iterations)
        todo.sort(key=lambda t: (t[0].retrains, VARIANTS.index(t[0]) if t[0] in VARIANTS else -1))
        return _run(todo, scenes, folder, jobs, executor, scheduler, recognition_iterations, "what it takes")


def run_hard(seeds=HARD_SEEDS, scenes: int = HARD_SCENES, folder=DEFAULT_OUT, jobs: int = 1, executor: str = "local",
             scheduler: str | None = None, recognition_iterations: int | None = None,
             break_lock: bool = False) -> list[Path]:
    """The harder Block 4 (all orientto-blue withheld) with the shipped settings; resumable; holds the folder's lock."""
    from .executors import check_executor

    check_executor(executor, scheduler)
    with folder_lock(check_output_folder(folder, "--out"), break_lock):
        todo = _todo([(HARD, "4-hard", k) for k in seeds], scenes, folder, recognition_iterations)
        return _run(todo, scenes, folder, jobs, executor, scheduler, recognition_iterations, "block 4-hard")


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


# --- reading results ------------------------------------------------------------------------

def load_variant(variant_name: str, block_name, folder=RESULTS) -> dict:
    """{seed: (6, 6) success} of one variant and block; the shipped results for 'shipped'.
    A diverged network maps to None. Only the files a run names are read (`variant_files`)."""
    out = {}
    for seed, path in variant_files(variant_name, block_name, folder).items():
        if variant_name == "shipped":
            payload = read_network_result(path)
        else:
            payload = _read_named(path, variant_name, block_name, seed)
        out[seed] = None if "diverged" in payload else cells_to_table(payload)
    return out


def variant_files(variant_name: str, block_name, folder=RESULTS) -> dict:
    """{seed: path} of one variant's results of a block: <folder>/<variant>/block<N>-seed<K>.json,
    no other file (a copy, a note); for 'shipped', the main results of the hue-linear networks."""
    if variant_name == "shipped":
        shipped = result_files(PRETRAINED, seeds=None)
        return {k: path for (b, s, k), path in shipped.items() if (b, s) == (str(block_name), SETUP)}
    pattern = re.compile(rf"block{re.escape(str(block_name))}-seed(?P<seed>0|[1-9][0-9]*)\.json")
    out = {}
    for path in sorted((Path(folder) / variant_name).glob(f"block{block_name}-seed*.json")):
        m = pattern.fullmatch(path.name)
        if m:
            out[int(m["seed"])] = path
    return out


def _read_named(path: Path, variant_name: str, block_name, seed: int) -> dict:
    """A grid result that must hold the network its path names; ValueError naming the file otherwise."""
    payload = read_variant_result(path)
    claims = (payload["variant"], payload["block"], payload["train_seed"])
    if claims != (variant_name, str(block_name), seed):
        raise ValueError(f"{path} holds the result of variant {claims[0]}, block {claims[1]}, seed {claims[2]}, "
                         "not what its name says; move it away")
    return payload


def findings(table: np.ndarray, block_name) -> dict:
    """The numbers (percent) the failing findings are about, from one (6, 6) success table.

    Block 1: cyan at +-18 deg and at +-30 deg (trained: orient+0-cyan); the paper's decay means
    +-30 well below +-18. Block 2: moveto with the five untrained colours. Block 3: the five
    untrained moveto colours, mean and worst. Block 4: the 15 untrained (orientto) cells, mean and
    worst, and the trained cells' mean.
    """
    t = 100 * np.asarray(table, dtype=float)
    b = str(block_name)
    if b == "1":
        return {"cyan +-18": float(np.mean(t[[ROW["orient-18"], ROW["orient+18"]], CYAN])),
                "cyan +-30": float(np.mean(t[[ROW["orient-30"], ROW["orient+30"]], CYAN])),
                "trained": float(t[ROW["orient+0"], CYAN])}
    if b == "2":
        others = [c for c in range(6) if c != CYAN]
        return {"moveto others": float(np.mean(t[ROW["moveto"], others])), "orient+0 cyan": float(t[ROW["orient+0"], CYAN]),
                "trained": float(t[ROW["moveto"], CYAN])}
    if b == "3":
        untrained = t[ROW["moveto"], 1:]
        return {"moveto untrained mean": float(untrained.mean()), "moveto untrained worst": float(untrained.min()),
                "orientto untrained mean": float(np.mean(t[[ROW[r] for r in ROW_NAMES[1:] if r != "orient+0"], :]))}
    if b == "4":
        from .interactions import trained_mask

        trained = trained_mask("4")
        return {"untrained mean": float(t[~trained].mean()), "untrained worst": float(t[~trained].min()),
                "trained mean": float(t[trained].mean())}
    raise ValueError(f"no findings defined for block {block_name!r}; the grid covers blocks {', '.join(GRID_BLOCKS + ('4',))}")


def paper_findings(block_name) -> dict:
    """findings() of the paper's hue-linear table."""
    from .paper import paper_table

    return findings(paper_table(str(block_name), SETUP), block_name)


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
