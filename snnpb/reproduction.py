"""The reproduction of Figs. 5-8: every (block, setup, seed) trained and evaluated (book/choices.md, What the reproduction must show).

`reproduce` trains each network with the paper's optimiser (Algorithm 1, 30,000 iterations) and
evaluates it (recognition + imitation test), writing `block<N>-<setup>-seed<K>.pt` and `.json`
into one folder. Both files are written atomically (temporary file, then rename), so an
interrupted run loses at most the networks in hand and resumes where it stopped.

Where the networks run is `snnpb.executors`' business (here, in worker processes, or on a Dask
cluster): each is a training task (`train_task`: settings -> the checkpoint's bytes) and an
evaluation task (`evaluate_task`: settings and checkpoint -> the result's bytes), pure functions
that work in a private temporary folder; this process checks what comes back as it checks its own
files (`_take_checkpoint`, `_take_result`) and writes it. Recognition is converged unless a
budget is asked for (`recognition_iterations`, recorded and compared on resume).

What a resumed run trusts (`plan`): a result file is done only if it parses, holds a valid
success table and was made with the settings asked for now (block, setup, model, seed,
iterations, test scenes, recognition settings, result format); a checkpoint without a result is
evaluated only if it loads (finite tensors of the right shapes, typed metadata) and was trained
with those settings. A file that does not parse or validate holds nothing worth keeping: it is
made again, with a message naming it. A valid file made with other settings is finished work of
another run: `reproduce` stops before any work and names every such file and its mismatch (use
another folder, or remove the files), rather than overwrite it or mix two settings in one table.
The run holds the folder's lock (`snnpb.folder_lock`), so a second run into the same folder stops
before any work, and checks each file's settings again just before writing it.

What the readers trust (`load_results`, `load_chance`, `write_summary`): only the files a sweep
writes, named as `network_name` names a network (`result_files`), each of which must hold the
result of the network its name says (`read_network_result`); a copy or a re-evaluation beside
them under another name is not read. `write_summary` puts every mean table beside the paper's.

Length: about 780 lines, because the sweep's tasks, the checks that decide what a resumed run may trust and the readers of the shipped tables must agree on one file layout; splitting them would spread that layout over several modules.
"""

from __future__ import annotations

import json
import re
import time
from functools import partial
from pathlib import Path

import numpy as np

from .atomic import atomic_open, clean_orphans
from .folder_lock import check_writer, folder_lock
from .interactions import ALL_INTERACTIONS, COLOURS, ROW_NAMES, trained_mask
from .paper import paper_table
from .setups import AUTO_ENGINE, BASELINE_MODELS, ENGINE_CHOICES, MODELS
from .setups import VALID_SETUPS as SETUPS  # every setup, in table order
from .validate import (RESULT_FORMAT, check_cells, check_fields, check_output_folder, check_trained_block, command_line,
                       mismatches, read_json)

BLOCKS = ("1", "2", "3", "4")
SEEDS = (0, 1, 2)
PRETRAINED = Path(__file__).parent / "pretrained"


def network_name(block_name, setup: str, seed: int, model: str = "snnpb") -> str:
    """block<N>-<setup>-seed<K> for the sNNPB; block<N>-<model>-<setup>-seed<K> for a baseline."""
    return f"block{block_name}-{setup}-seed{seed}" if model == "snnpb" else f"block{block_name}-{model}-{setup}-seed{seed}"


RESULT_DEFAULTS = {"model": "snnpb", "result_format": 1, "recognition_budget": False, "engine": "blocked"}  # what a key missing from a result file means
CHECKPOINT_DEFAULTS = {"model": "snnpb", "engine": "blocked"}  # what a key missing from a checkpoint's metadata means


class StaleResults(ValueError):
    """Finished results in the output folder were made with other settings than asked for now."""


def check_result(payload: dict, where, fields=None) -> dict:
    """payload, a result, after validation (a valid success table, typed block / setup /
    train_seed); ValueError naming `where` (the file) otherwise."""
    check_cells(payload, where)
    check_fields(payload, where, fields if fields is not None else {"block": str, "setup": str, "train_seed": int})
    return payload


def read_result(path, fields=None) -> dict:
    """A result file's payload after validation (parses, then `check_result`); ValueError naming the file otherwise."""
    return check_result(read_json(path), path, fields)


def recognition_settings(model: str = "snnpb", recognition_iterations: int | None = None) -> dict:
    """The recognition settings `evaluate_network` uses for a model: converged by default, or
    stopped after `recognition_iterations` of the momentum rule (a recognition budget)."""
    from dataclasses import replace

    from .recognition import RecognitionConfig

    if model == "snnpb":
        config = RecognitionConfig()
    else:
        from .baselines import baseline_recognition_config

        config = baseline_recognition_config(model)
    return (config if recognition_iterations is None else replace(config, iterations=recognition_iterations)).to_dict()


def expected_result(block_name, setup: str, seed: int, model: str, iterations: int, scenes: int,
                    recognition_iterations: int | None = None, engine: str = "blocked") -> dict:
    """The settings a network's result file must record to count as done (the sNNPB's training
    engine too: a result records it when it is not the blocked engine, RESULT_DEFAULTS)."""
    return {"network": network_name(block_name, setup, seed, model), "block": str(block_name), "setup": setup, "model": model,
            "train_seed": seed, "seed": seed, "iterations": iterations, "scenes": scenes,
            "recognition_config": recognition_settings(model, recognition_iterations),
            "recognition_budget": recognition_iterations is not None, "result_format": RESULT_FORMAT} | _engine_setting(model, engine)


def expected_checkpoint(block_name, setup: str, seed: int, model: str, iterations: int, engine: str = "blocked") -> dict:
    """The metadata a network's checkpoint must hold to be evaluated rather than trained (the
    training engine for the sNNPB only: the baselines have their own)."""
    from .learning import PAPER_OPTIMISER

    return {"block": str(block_name), "setup": setup, "model": model, "seed": seed, "iterations": iterations,
            "optimiser": PAPER_OPTIMISER} | _engine_setting(model, engine)


def _engine_setting(model: str, engine: str) -> dict:
    """The training engine a network's files must record: the sNNPB's only (the baselines have engines of their own)."""
    return {"engine": engine} if model == "snnpb" else {}


def plan(folder, block_name, setup: str, seed: int, model: str, iterations: int, scenes: int, recognition_iterations: int | None = None,
         engine: str = "blocked"):
    """(action, notes, stale) for one network: action 'done', 'evaluate' or 'train'; notes: files
    found unreadable or invalid (to be made again); stale: files made with other settings.
    recognition_iterations: None for converged recognition, else the recognition budget asked for;
    engine: the sNNPB's training engine asked for."""
    from .checkpoint import load_checkpoint, made_from_another_checkpoint

    name = network_name(block_name, setup, seed, model)
    ckpt, result = Path(folder) / f"{name}.pt", Path(folder) / f"{name}.json"
    notes, stale = [], []
    if result.exists():
        try:
            payload = read_result(result)
        except ValueError as e:
            notes.append(f"{e}: evaluating again")
        else:
            bad = mismatches(payload, expected_result(block_name, setup, seed, model, iterations, scenes, recognition_iterations, engine),
                             RESULT_DEFAULTS)
            bad += made_from_another_checkpoint(payload, ckpt)
            if bad:
                stale.append(f"{result}: {', '.join(bad)}")
            elif not ckpt.exists():  # a result without its network is not a finished network
                notes.append(f"{result} has no checkpoint {ckpt.name}: training again")
            else:
                return "done", notes, stale
    if not ckpt.exists():
        return "train", notes, stale
    try:
        _, u, meta, _ = load_checkpoint(ckpt)
        check_trained_block(meta, len(u), ckpt)
    except ValueError as e:
        notes.append(f"{e}: training again")
        return "train", notes, stale
    bad = mismatches(meta, expected_checkpoint(block_name, setup, seed, model, iterations, engine), CHECKPOINT_DEFAULTS)
    if bad:
        stale.append(f"{ckpt}: {', '.join(bad)}")
    return "evaluate", notes, stale


def refuse_stale(stale: list[str], folder) -> None:
    """Raise StaleResults naming (up to three of) `stale`, the finished files in `folder` whose
    settings differ from those asked for now; nothing when the list is empty. The runners of
    `reproduce` and of the sensitivity sweeps (`what-it-takes`) call it before they add to a folder."""
    if stale:
        more = f"; and {len(stale) - 3} more" if len(stale) > 3 else ""
        raise StaleResults(f"{len(stale)} finished file(s) in {folder} were made with other settings than asked for now "
                           f"(use another --out, or remove them to recompute): {'; '.join(stale[:3])}{more}")


# --- one network: the tasks and what the client does with their files --------------------------

def network_spec(block_name, setup: str, seed: int, model: str, iterations: int, scenes: int,
                 recognition_iterations: int | None = None, engine: str = "blocked") -> dict:
    """The settings of one network of the reproduction: all its tasks need (plain data)."""
    from . import __version__

    return {"block": str(block_name), "setup": setup, "seed": seed, "model": model, "iterations": iterations, "scenes": scenes,
            "recognition_iterations": recognition_iterations, "engine": engine, "kit_version": __version__}


def expected_work(spec: dict, action: str = "train") -> float:
    """A rough, machine-free measure of one network's cost, for scheduling only (longest first,
    so that two workers finish close together): the iterations times the block's trained
    interactions (the samples grow with them), the RNNPB's backpropagation through time counted
    3x; a network that needs evaluating only counts as one trained interaction's 1,000 iterations."""
    from .interactions import block

    if action != "train":
        return 1e3
    per_iteration = len(block(spec["block"])) * (3.0 if spec["model"] == "rnnpb" else 1.0)
    return float(spec["iterations"]) * per_iteration


def _name(spec: dict) -> str:
    return network_name(spec["block"], spec["setup"], spec["seed"], spec["model"])


def train_task(spec: dict, threads: int = 1, progress: bool = False) -> dict[str, bytes]:
    """Train one network (Algorithm 1, the paper's rule) in a private temporary folder:
    {'<name>.pt': the checkpoint's bytes}. A pure function of spec (`network_spec`)."""
    import tempfile

    from .executors import check_kit_version
    from .experiment import train_network
    from .learning import paper_train_config

    check_kit_version(spec["kit_version"])
    block_name, setup, seed, model, iterations = (spec[k] for k in ("block", "setup", "seed", "model", "iterations"))
    name = _name(spec)
    engine = spec["engine"]
    flag = f" --engine {engine}" if model == "snnpb" else f" --model {model}"
    command = f"python -m snnpb train{flag} --block {block_name} --setup {setup} --seed {seed} --iterations {iterations} --out {name}.pt"
    if model == "snnpb":
        config = paper_train_config(setup, iterations=iterations, seed=seed, threads=threads, progress=progress, engine=engine)
    else:
        from .baselines import baseline_train_config

        config = baseline_train_config(model, setup, iterations=iterations, seed=seed, threads=1, progress=progress)
    with tempfile.TemporaryDirectory(prefix="snnpb-train-") as tmp:
        ckpt = Path(tmp) / f"{name}.pt"
        train_network(block_name, setup, seed, train_config=config, out=str(ckpt), command=command, model=model)
        return {ckpt.name: ckpt.read_bytes()}


def evaluate_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """Recognition and the imitation test of one trained network, given its checkpoint's bytes:
    {'<name>.json': the result's bytes}. A pure function of spec and the checkpoint."""
    from .checkpoint import checkpoint_sha256, load_checkpoint_bytes
    from .executors import check_kit_version, json_bytes
    from .experiment import evaluate_network

    check_kit_version(spec["kit_version"])
    block_name, setup, seed, model, scenes, n = (spec[k] for k in ("block", "setup", "seed", "model", "scenes", "recognition_iterations"))
    name = _name(spec)
    net, u, meta, _ = load_checkpoint_bytes(checkpoint, name, setup=setup, model=model)
    check_trained_block(meta, len(u), f"{name}.pt")
    evaluation = evaluate_network(net, block_name, scenes=scenes, seed=seed, jobs=jobs, recognition_iterations=n)
    payload = evaluation.to_json_dict()
    budget = "" if n is None else f" --recognition-iterations {n}"
    payload.update({"network": name, "block": str(block_name), "setup": setup, "train_seed": seed, "result_format": RESULT_FORMAT,
                    "final_training_error": meta["final_error"], "iterations": meta["iterations"], "optimiser": meta["optimiser"],
                    "checkpoint_sha256": checkpoint_sha256(checkpoint),
                    "command": f"python -m snnpb evaluate --checkpoint {name}.pt --scenes {scenes} --seed {seed}{budget} --json {name}.json"})
    if model != "snnpb":
        payload.update({"model": model, "train_seconds": meta.get("seconds"), "iterations_choice": meta.get("iterations_choice")})
    elif meta.get("engine", CHECKPOINT_DEFAULTS["engine"]) != RESULT_DEFAULTS["engine"]:  # the blocked engine's results stay as they were
        payload["engine"] = meta["engine"]
    return {f"{name}.json": json_bytes(payload)}


def _expected(spec: dict, what: str) -> dict:
    args = (spec["block"], spec["setup"], spec["seed"], spec["model"], spec["iterations"])
    if what == "checkpoint":
        return expected_checkpoint(*args, spec["engine"])
    return expected_result(*args, spec["scenes"], spec["recognition_iterations"], spec["engine"])


def _take_checkpoint(folder, spec: dict, eval_jobs: int, files: dict):
    """Client side of train_task: check the checkpoint as `plan` would, write it, and evaluate next."""
    from .checkpoint import load_checkpoint_bytes
    from .executors import expect_files, write_bytes

    name = _name(spec)
    data = expect_files(files, [f"{name}.pt"])[f"{name}.pt"]
    _, u, meta, _ = load_checkpoint_bytes(data, name, setup=spec["setup"], model=spec["model"])
    check_trained_block(meta, len(u), f"the checkpoint trained for {name}")
    bad = mismatches(meta, _expected(spec, "checkpoint"), CHECKPOINT_DEFAULTS)
    if bad:
        raise ValueError(f"the checkpoint trained for {name} does not hold what was asked: {', '.join(bad)}")
    _check_before_write(folder, spec, "checkpoint")
    write_bytes(Path(folder) / f"{name}.pt", data)
    return _evaluation(folder, spec, eval_jobs)


def _take_result(folder, spec: dict, files: dict) -> str:
    """Client side of evaluate_task: check the result as `plan` would, write it; the done line."""
    from .executors import expect_files, write_bytes

    name = _name(spec)
    path = Path(folder) / f"{name}.json"
    data = expect_files(files, [path.name])[path.name]
    try:
        payload = json.loads(data)
    except ValueError as e:
        raise ValueError(f"the result made for {name} is not JSON: {e}") from None
    check_result(payload, f"the result made for {name}")
    made_from = {k: spec[k] for k in ("checkpoint_sha256",) if k in spec}  # set by _evaluation: the bytes the task was given
    bad = mismatches(payload, {**_expected(spec, "result"), **made_from}, RESULT_DEFAULTS)
    if bad:
        raise ValueError(f"the result made for {name} does not hold what was asked: {', '.join(bad)}")
    _check_before_write(folder, spec, "result")
    write_bytes(path, data)
    return f"{name}: mean success {100 * np.nanmean(cells_to_table(payload)):.0f}%"


def _check_before_write(folder, spec: dict, what: str) -> None:
    """Before a network's file ("checkpoint" or "result") is written: the folder is still this
    run's (`folder_lock.check_writer`), and the file there now, if any, was not made with other
    settings since the run planned (finished work of another run is not overwritten; a file that
    does not load holds nothing worth keeping, as in `plan`)."""
    from .checkpoint import load_checkpoint

    check_writer(folder)
    path = Path(folder) / f"{_name(spec)}{'.pt' if what == 'checkpoint' else '.json'}"
    if not path.exists():
        return
    try:
        found = load_checkpoint(path)[2] if what == "checkpoint" else read_result(path)
    except (ValueError, FileNotFoundError):
        return
    bad = mismatches(found, _expected(spec, what), CHECKPOINT_DEFAULTS if what == "checkpoint" else RESULT_DEFAULTS)
    if bad:
        raise StaleResults(f"{path} was made meanwhile with other settings than asked for now ({', '.join(bad)}): "
                           "not overwritten")


def _evaluation(folder, spec: dict, eval_jobs: int):
    from .checkpoint import checkpoint_sha256
    from .executors import Task

    checkpoint = (Path(folder) / f"{_name(spec)}.pt").read_bytes()
    spec = {**spec, "checkpoint_sha256": checkpoint_sha256(checkpoint)}  # what its result must record
    return Task(_name(spec), evaluate_task, (spec, checkpoint, eval_jobs), partial(_take_result, folder, spec), "evaluate")


def network_task(folder, spec: dict, action: str, threads: int = 1, eval_jobs: int = 1, progress: bool = False):
    """The first task of one network: its training, or (action 'evaluate': a valid checkpoint
    without a result is in the folder) its evaluation. The local and the Dask executor run the same."""
    from .executors import Task

    if action == "evaluate":
        return _evaluation(folder, spec, eval_jobs)
    return Task(_name(spec), train_task, (spec, threads, progress), partial(_take_checkpoint, folder, spec, eval_jobs), "train")


RESTARTS = "restarts"  # subfolder of the baselines' evaluations with recognition restarts


def evaluate_restarts(blocks=("3", "4"), setups=("hue-linear",), seeds=SEEDS, models=("nnpb", "rnnpb"),
                      folder=PRETRAINED, scenes: int = 280, break_lock: bool = False) -> list[str]:
    """Re-evaluate trained baselines with recognition restarted from zero and from each of the
    network's trained concept vectors (`baselines.recognise_baseline`, a deviation from the
    paper's protocol, kept apart): writes <folder>/restarts/<name>.json; resumable, atomic; holds
    the lock of <folder>/restarts while it runs (`snnpb.folder_lock`; break_lock: --break-lock)."""
    out = Path(folder) / RESTARTS
    lines = []
    with folder_lock(out, break_lock):
        for m in models:
            for b in blocks:
                for setup in setups:
                    for k in seeds:
                        line = _restart_one(folder, out, m, b, setup, k, scenes)
                        if line is not None:
                            lines.append(line)
                            print(line, flush=True)
    return lines


def _restart_one(folder, out: Path, m: str, b, setup: str, k: int, scenes: int) -> str | None:
    """One baseline network of `evaluate_restarts`: its done line, or None (no checkpoint, or done already)."""
    from .atomic import write_json
    from .checkpoint import made_from_another_checkpoint, read_checkpoint
    from .experiment import evaluate_network

    name = network_name(b, setup, k, m)
    ckpt, result = Path(folder) / f"{name}.pt", out / f"{name}.json"
    if not ckpt.exists():
        return None
    if result.exists():
        try:
            payload = read_result(result)
        except ValueError as e:
            print(f"{e}: evaluating again", flush=True)
        else:
            bad = mismatches(payload, {"block": str(b), "setup": setup, "model": m, "train_seed": k, "scenes": scenes,
                                       "result_format": RESULT_FORMAT}, RESULT_DEFAULTS)
            bad += made_from_another_checkpoint(payload, ckpt)
            refuse_stale([f"{result}: {', '.join(bad)}"] if bad else [], out)
            return None
    t0 = time.perf_counter()
    net, u, meta, _, digest = read_checkpoint(ckpt, setup=setup, model=m)
    check_trained_block(meta, len(u), ckpt)
    evaluation = evaluate_network(net, b, scenes=scenes, seed=k, jobs=2, recognition_starts=u)
    payload = evaluation.to_json_dict()
    payload.update({"network": name, "block": str(b), "setup": setup, "train_seed": k, "model": m,
                    "result_format": RESULT_FORMAT, "checkpoint_sha256": digest,
                    "recognition": "restarts: from zero and from each trained concept vector "
                                   "(a deviation from the paper's protocol)",
                    "command": command_line("reproduce", "--model", m, "--blocks", b, "--setups", setup, "--seeds", k,
                                            "--recognition-restarts")})
    check_writer(out)
    write_json(result, payload)
    mean = 100 * np.nanmean(evaluation.table.success)
    return f"{name} (restarts): done in {time.perf_counter() - t0:.0f} s, mean success {mean:.0f}%"


def default_iterations(model: str = "snnpb") -> int:
    """30,000 (the paper) for the sNNPB; the recorded choice for a baseline (baselines.BASELINE_ITERATIONS)."""
    if model == "snnpb":
        return 30_000
    from .baselines import BASELINE_ITERATIONS, check_model

    return BASELINE_ITERATIONS[check_model(model)]


def recorded_engine(folder, name: str) -> str | None:
    """The training engine that network `name`'s files in `folder` record (its result's, else
    its checkpoint's); None when it has no readable file there."""
    from .checkpoint import load_checkpoint

    result, ckpt = Path(folder) / f"{name}.json", Path(folder) / f"{name}.pt"
    try:
        if result.exists():
            return read_result(result).get("engine", RESULT_DEFAULTS["engine"])
        if ckpt.exists():
            return load_checkpoint(ckpt)[2].get("engine", CHECKPOINT_DEFAULTS["engine"])
    except ValueError:  # unreadable: made again, whatever the engine (see `plan`)
        pass
    return None


def snnpb_network_names(folder) -> list[str]:
    """The names of the sNNPB networks that have a file (.pt or .json) in `folder` (not the baselines')."""
    pattern = re.compile(rf"block({'|'.join(BLOCKS)})-({'|'.join(SETUPS)})-seed[0-9]+")
    return sorted({p.stem for p in Path(folder).glob("block*") if p.suffix in (".pt", ".json") and pattern.fullmatch(p.stem)})


def reproduction_engine(engine: str, folder, setups=SETUPS) -> str:
    """The sNNPB's training engine of a reproduction into `folder` (`engines.resolve_engine`, given
    the engines of the sNNPB networks already there, whichever blocks, setups and seeds)."""
    from .engines import resolve_engine
    from .model import ModelConfig

    found = {recorded_engine(folder, name) for name in snnpb_network_names(folder)} if engine == AUTO_ENGINE else None
    return resolve_engine(engine, *(ModelConfig(s) for s in setups), found=found, folder=folder)


def reproduce(blocks=BLOCKS, setups=SETUPS, seeds=SEEDS, folder=PRETRAINED, jobs: int = 1, iterations: int | None = None,
              progress: bool = True, scenes: int = 280, models=("snnpb",), executor: str = "local", scheduler: str | None = None,
              recognition_iterations: int | None = None, engine: str = AUTO_ENGINE,
              break_lock: bool = False) -> list[str]:
    """Train and evaluate every network not done yet (see `plan`); returns one line per network run.

    engine: the sNNPB's training engine, 'blocked' (the shipped networks') or 'fused' (faster, with
    a C compiler; its networks differ from the shipped ones in their last digits, book/choices.md,
    Learning), recorded in each checkpoint: a folder's networks of the other engine are stale;
    'auto' (the command line's default): see `reproduction_engine`.

    models: any of 'snnpb', 'nnpb', 'rnnpb' (the baselines of `snnpb.baselines`); iterations:
    None for each model's default (`default_iterations`); recognition_iterations: None for
    converged recognition, N to stop it after N iterations of the momentum rule. executor:
    'local' (jobs networks at once in worker processes; jobs 1: in this process) or 'dask' (the
    workers of the Dask scheduler at `scheduler`), see `snnpb.executors`. Raises StaleResults,
    before any work, if the folder holds finished files made with other settings, and
    executors.TasksFailed at the end if a network failed (the others finished; the chance
    tables and SUMMARY.md are written either way).

    The run holds the folder's lock (`snnpb.folder_lock`): a second run into the same folder stops
    before any work, naming this one; break_lock (--break-lock) takes over a lock left by a run of
    another host or container that has ended."""
    from .executors import check_executor
    from .validate import check_seed

    for k in seeds:
        check_seed(k, "--seeds")
    check_executor(executor, scheduler)
    if recognition_iterations is not None and (isinstance(recognition_iterations, bool) or not isinstance(recognition_iterations, int)
                                               or recognition_iterations < 1):
        raise ValueError(f"--recognition-iterations {recognition_iterations!r}: expected a positive integer")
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
    with folder_lock(folder, break_lock):
        removed = clean_orphans(folder)
        if removed:
            print(f"removed {len(removed)} temporary file(s) of an interrupted run in {folder}")
        specs = [network_spec(b, setup, k, m, iterations or default_iterations(m), scenes, recognition_iterations,
                              engine) for m in models for setup in setups for b in blocks for k in seeds]
        todo = _todo(folder, specs, seeds, scenes)
        return _run(folder, todo, len(specs), seeds, scenes, jobs, executor, scheduler, progress)


def _todo(folder, specs: list[dict], seeds, scenes: int) -> list[tuple[dict, str]]:
    """(spec, action) of each network of `specs` not done in `folder` (`plan`), longest first;
    StaleResults before any work if finished files there were made with other settings."""
    todo, stale = [], []
    for spec in specs:
        action, notes, bad = plan(folder, spec["block"], spec["setup"], spec["seed"], spec["model"], spec["iterations"],
                                  scenes, spec["recognition_iterations"], spec["engine"])
        for note in notes:
            print(note, flush=True)
        stale += bad
        if action != "done":
            todo.append((spec, action))
    for seed in seeds:
        stale += _chance_status(folder, seed, scenes)[1]
    refuse_stale(stale, folder)
    todo.sort(key=lambda item: -expected_work(item[0], item[1]))  # longest first: the last networks end together
    return todo


def _run(folder, todo, total: int, seeds, scenes: int, jobs: int, executor: str, scheduler,
         progress: bool) -> list[str]:
    """Run the networks of `todo` (`snnpb.executors`), then write the chance tables and SUMMARY.md."""
    from .executors import TasksFailed, run_tasks

    here = executor == "local" and jobs == 1
    where = "here, one at a time" if here else f"{jobs} at a time" if executor == "local" else f"on the Dask cluster at {scheduler}"
    print(f"{total - len(todo)} of {total} networks already done in {folder}; {len(todo)} to run, {where}", flush=True)
    # in this process: training on two threads and the imitation test on two processes; in a worker: one core each
    tasks = [network_task(folder, spec, action, threads=2 if here else 1, eval_jobs=2 if here else 1, progress=progress and here)
             for spec, action in todo]
    try:
        lines = run_tasks(tasks, executor=executor, jobs=jobs, scheduler=scheduler, progress=progress, desc="reproduce")
    except TasksFailed:  # the other networks finished: their tables are written before the failure is raised
        _finish(folder, seeds, scenes)
        raise
    _finish(folder, seeds, scenes)
    return lines


def _finish(folder, seeds, scenes: int) -> None:
    for seed in seeds:
        write_chance(folder, seed, scenes, report=False)  # reported while planning
    write_summary(folder)


def _chance_status(folder, seed: int, scenes: int, report: bool = True):
    """(done, stale) of chance-seed<K>.json; an unreadable or invalid file is not done (and reported)."""
    path = Path(folder) / f"chance-seed{seed}.json"
    if not path.exists():
        return False, []
    try:
        payload = read_result(path, {"seed": int, "scenes": int})
    except ValueError as e:
        if report:
            print(f"{e}: computing it again", flush=True)
        return False, []
    bad = mismatches(payload, {"seed": seed, "scenes": scenes})
    return not bad, [f"{path}: {', '.join(bad)}"] if bad else []


def write_chance(folder, seed: int, scenes: int = 280, report: bool = True) -> Path:
    """chance-seed<K>.json: the still robot's table on the test scenes of seed K (skipped if done;
    remade if unreadable; StaleResults if made with other scenes)."""
    from .experiment import chance_table
    from .atomic import write_json

    path = Path(folder) / f"chance-seed{seed}.json"
    done, stale = _chance_status(folder, seed, scenes, report)
    refuse_stale(stale, folder)
    if not done:
        payload = chance_table(scenes=scenes, seed=seed, jobs=2).to_json_dict()
        payload.update({"policy": "never moves", "seed": seed, "scenes": scenes,
                        "command": f"python -m snnpb reproduce --seeds {seed}  (writes {path.name})"})
        write_json(path, payload)
    return path


_CHANCE_FILE = re.compile(r"chance-seed(?P<seed>0|[1-9][0-9]*)\.json")


def load_chance(folder=PRETRAINED, seeds=SEEDS) -> dict:
    """{seed: (6, 6) success} of the still robot, for the given seeds (None: every file); only the
    files named chance-seed<K>.json are read, and each must hold seed K's table."""
    out = {}
    for path in sorted(Path(folder).glob("chance-seed*.json")):
        m = _CHANCE_FILE.fullmatch(path.name)
        if m and (seeds is None or int(m["seed"]) in seeds):
            payload = read_result(path, {"seed": int})
            if payload["seed"] != int(m["seed"]):
                what = f"the still robot's table of seed {payload['seed']}"
                raise ValueError(_claims_another(path, f"chance-seed{payload['seed']}", what))
            out[payload["seed"]] = cells_to_table(payload)
    return out


def cells_to_table(payload: dict, key: str = "success") -> np.ndarray:
    """(6, 6) of one per-cell number of a result file; NaN where a cell does not report it."""
    table = np.full((6, 6), np.nan)
    for it in ALL_INTERACTIONS:
        v = payload["cells"][it.label].get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ValueError(f"cell {it.label}: {key} is {v!r}, not a number")
        table[it.row, it.column] = np.nan if v is None else v
    return table


def load_cell_metric(key: str, block, setup: str, folder=None, seeds=SEEDS, model: str = "snnpb") -> dict:
    """{seed: (6, 6)} of one per-cell number of the result files of a (block, setup), e.g.
    'median_abs_bearing_error_deg' (orientto cells) or 'median_final_distance_cm' (moveto cells).
    seeds: the seeds to read (default 0-2, the shipped tables; None: every seed)."""
    out = {}
    for (b, s, k), path in result_files(folder or PRETRAINED, model, seeds).items():
        if (b, s) == (str(block), setup):
            table = cells_to_table(read_network_result(path), key)
            if not np.all(np.isnan(table) | np.isfinite(table)):
                raise ValueError(f"{path}: {key} holds a non-finite value")
            out[k] = table
    return out


def seed_tables(results: dict, block, setup: str):
    """(n_seeds, 6, 6) success of one (block, setup), seeds in ascending order; None if none yet."""
    per_seed = results.get((str(block), setup))
    if not per_seed:
        return None
    return np.stack([per_seed[k] for k in sorted(per_seed)])


def mean_table(results: dict, block, setup: str):
    """(6, 6) mean success over the seeds of one (block, setup); None if none yet."""
    tables = seed_tables(results, block, setup)
    return None if tables is None else tables.mean(0)


def chance_mean(chance: dict):
    """(6, 6) mean over seeds of the still robot's success; None before any chance file exists."""
    return np.mean([chance[k] for k in sorted(chance)], axis=0) if chance else None




def load_results(folder=PRETRAINED, seeds=SEEDS, model: str = "snnpb") -> dict:
    """{(block, setup): {seed: (6, 6) success}} of the result files of one model in the folder.

    seeds: the seeds to read; the default, 0-2, gives the shipped three-seed tables of the book
    even where more seeds exist (Block 4 hue-linear has ten); None reads every seed. model:
    'snnpb' (files without a "model" entry) or a baseline, 'nnpb' / 'rnnpb'."""
    out: dict = {}
    for (b, s, k), path in result_files(folder, model, seeds).items():
        out.setdefault((b, s), {})[k] = cells_to_table(read_network_result(path))
    return out


_RESULT_FILE = re.compile(rf"block(?P<block>{'|'.join(BLOCKS)})-(?:(?P<model>{'|'.join(BASELINE_MODELS)})-)?"
                          rf"(?P<setup>{'|'.join(map(re.escape, SETUPS))})-seed(?P<seed>0|[1-9][0-9]*)\.json")


def result_files(folder, model: str = "snnpb", seeds=SEEDS) -> dict:
    """{(block, setup, seed): path} of one model's result files in `folder`: the files a sweep
    writes, named `network_name(...)`.json, and no others (a copy, a re-evaluation under another
    name, a note beside them are not a network's result). seeds: those to list (None: every seed)."""
    out = {}
    for path in sorted(Path(folder).glob("block*-seed*.json")):
        m = _RESULT_FILE.fullmatch(path.name)
        if m and (m["model"] or "snnpb") == model and (seeds is None or int(m["seed"]) in seeds):
            out[(m["block"], m["setup"], int(m["seed"]))] = path
    return out


def read_network_result(path) -> dict:
    """A network's result file after validation (`read_result`), which must hold the result of
    the network its name says; ValueError naming it (and the file of the network it does hold,
    where there is one) otherwise: a result copied or renamed under another network's name."""
    path = Path(path)
    payload = read_result(path)
    model = payload.get("model", RESULT_DEFAULTS["model"])
    claims = network_name(payload["block"], payload["setup"], payload["train_seed"], model)
    if claims != path.stem:
        raise ValueError(_claims_another(path, claims, f"the result of {claims}"))
    return payload


def _claims_another(path: Path, claims: str, what: str) -> str:
    """The message for a file `path` that holds `what`, the contents of the file named `claims`."""
    other = path.with_name(f"{claims}.json")
    both = f": two files claim it, {path} and {other}" if other.exists() else ""
    return f"{path} holds {what}, not what its name says{both}; move away the one that is not what its name says"


def _table_md(title: str, cells) -> list[str]:
    lines = [f"**{title}**", "", "| | " + " | ".join(COLOURS) + " |", "|---|" + "---|" * 6]
    for r, name in enumerate(ROW_NAMES):
        lines.append(f"| {name} | " + " | ".join(cells(r, c) for c in range(6)) + " |")
    return lines + [""]


def _summary_sections(results: dict, title: str = "", with_paper: bool = True) -> list[str]:
    lines = []
    for (b, setup), per_seed in sorted(results.items()):
        tables = seed_tables(results, b, setup)
        mean, lo, hi = 100 * tables.mean(0), 100 * tables.min(0), 100 * tables.max(0)
        paper = paper_table(b, setup) if with_paper else None
        mask = trained_mask(b)

        def cell(r, c):
            text = f"{mean[r, c]:.0f} ({lo[r, c]:.0f}-{hi[r, c]:.0f})" + ("" if paper is None else f" / {100 * paper[r, c]:.0f}")
            return f"**{text}**" if mask[r, c] else text

        untrained = mean[~mask]
        lines += [f"## {title}Block {b}, {setup} ({len(per_seed)} seeds: {sorted(per_seed)})", ""]
        lines += _table_md("ours mean (range) / paper" if paper is not None or with_paper else "mean (range); the paper has no table", cell)
        lines += [f"Untrained cells: mean {untrained.mean():.0f}%, lowest {untrained.min():.0f}%.", ""]
    return lines


def write_summary(folder=PRETRAINED) -> Path:
    """SUMMARY.md: per (block, setup), our mean (min-max over seeds 0-2) beside the paper, cell by
    cell; then, where they exist, every seed of a (block, setup) that has more than three, and
    the first-order baselines (`snnpb.baselines`) on their own."""
    results = load_results(folder)
    files = [path for model in MODELS for path in result_files(folder, model, seeds=None).values()]
    scenes = sorted({read_result(p).get("scenes") for p in files} - {None})
    per_cell = f"{scenes[0]} test scenes" if len(scenes) == 1 else f"the test scenes of each network ({', '.join(map(str, scenes))})"
    lines = ["# Reproduction summary", "",
             "Generated by `python -m snnpb reproduce` (or `python -m snnpb summary`) from the result files in this folder.",
             f"Cells: success in percent over {per_cell}; ours is the mean over the seeds with the range",
             "over seeds in brackets, the paper's figure after the slash. **Bold**: trained interaction.", ""]
    lines += _summary_sections(results)
    every = load_results(folder, seeds=None)
    more = {key: per_seed for key, per_seed in every.items() if len(per_seed) > len(results.get(key, {}))}
    if more:
        lines += ["# sNNPB, every seed", "", "The tables above use seeds 0-2, as the book's block chapters do. These use every seed there is.", ""]
        lines += _summary_sections(more, "every seed: ")
    for model in ("nnpb", "rnnpb"):
        base = load_results(folder, seeds=None, model=model)
        if base:
            lines += [f"# First-order baseline: {model}", "",
                      "Same data, learning rule, recognition and test as the sNNPB (`snnpb.baselines`); the paper has no numbers for it.", ""]
            lines += _summary_sections(base, f"{model}: ", with_paper=False)
    budget = Path(folder) / "recognition-budget"
    if budget.is_dir():  # the recognition budget sweep (snnpb.recognition_budget), where it has run
        from .recognition_budget import summary_section

        lines += summary_section(budget)
    path = Path(folder) / "SUMMARY.md"
    with atomic_open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def against_paper(results: dict, block, setup: str) -> dict | None:
    """How many cells of our (block, setup) differ from the paper's table beyond the noise
    (95%: our seed-to-seed spread plus the paper's scene noise, intervals.compare_to_reference).
    {'seeds', 'higher', 'lower', 'within'}; None where the paper or we have no table."""
    from .intervals import compare_to_reference

    tables, paper = seed_tables(results, block, setup), paper_table(str(block), setup)
    if tables is None or paper is None:
        return None
    vs = compare_to_reference(tables, paper)
    higher, lower = int((vs.significant & (vs.difference > 0)).sum()), int((vs.significant & (vs.difference < 0)).sum())
    return {"seeds": len(tables), "higher": higher, "lower": lower, "within": 36 - higher - lower}


def group_summary(results: dict, block, mask, setup: str = "hue-linear"):
    """intervals.summarise_group of a group of cells (mask, (6, 6) bool) over the networks of one
    (block, setup); None if there are none yet."""
    from .intervals import summarise_group

    tables = seed_tables(results, block, setup)
    return None if tables is None else summarise_group(tables, mask)
