"""One resumable sweep: what the reproduction, the what-it-takes grid, the recognition budget and the restarts
share; each of them only declares its items.

An `Item` is one named piece of work that leaves a result file in a folder, made from a checkpoint: its own, which
it trains first (`train`, `checkpoint`), or one already there (`source`). Each file declares what it must record to
count as finished (`Expect`). `plan` says what is left of an item: a file that does not parse or validate holds
nothing worth keeping and is made again (a note says so); a valid file made with other settings, or from another
checkpoint than the one there now, is finished work of another run, and `refuse_stale` stops the sweep before any
work. `run` does it all under the folder's lock (`folder_lock`), after removing orphaned temporary files: it runs
the rest on the local or Dask executor (`executors.run_tasks`, with progress) and `take`s each file that comes
back: parsed, validated, compared with what it must record, compared again with the file in the folder now (never
overwriting finished work), then written atomically.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import executors
from .atomic import clean_orphans
from .folder_lock import check_writer, folder_lock
from .results import cells_to_table
from .validate import (  # noqa: F401  (StaleResults and refuse_stale: a sweep's refusal)
    StaleResults,
    check_trained_block,
    checkpoint_sha256,
    made_from_another_checkpoint,
    mismatches,
    read_json,
    refuse_stale,
)


@dataclass(frozen=True)
class Expect:
    """One file an item makes, and what it must record to count as finished."""

    path: Path  # where it lies
    settings: dict  # what it must record
    defaults: dict = field(default_factory=dict)  # what a key missing from it means
    recorded: dict = field(default_factory=dict)  # checked only where the file records them (older files do not)
    check: Callable | None = None  # a result: check(payload, where) validates it (ValueError); None: a checkpoint
    setup: str | None = None  # a checkpoint from a task: the setup and model it must load as
    model: str = "snnpb"
    diverged: dict | None = None  # what a result of a training that diverged must record (the grid's), None: none

    def mismatches(self, payload: dict, strict: bool = False) -> list[str]:
        """What `payload` records otherwise than asked for; strict: `recorded` must be there too."""
        settings = self.diverged if self.diverged is not None and "diverged" in payload else self.settings
        if strict:
            return mismatches(payload, {**settings, **self.recorded}, self.defaults)
        return mismatches(payload, settings, self.defaults) + mismatches(payload, self.recorded, self.recorded)

    def read(self) -> dict:
        """The file's payload (a checkpoint: its metadata), validated; ValueError naming it otherwise."""
        from .checkpoint import load_checkpoint

        if self.check is not None:
            payload = read_json(self.path)
            self.check(payload, self.path)
            return payload
        _, u, meta, _ = load_checkpoint(self.path)
        check_trained_block(meta, len(u), self.path)
        return meta

    def parse(self, data: bytes, where: str) -> dict:
        """As `read`, for the bytes of this file that a task made."""
        from .checkpoint import load_checkpoint_bytes

        if self.check is None:
            _, u, meta, _ = load_checkpoint_bytes(data, Path(self.path).stem, setup=self.setup, model=self.model)
            check_trained_block(meta, len(u), where)
            return meta
        try:
            payload = json.loads(data)
        except ValueError as e:
            raise ValueError(f"{where} is not JSON: {e}") from None
        self.check(payload, where)
        return payload


@dataclass(frozen=True)
class Item:
    """One named piece of work: a result made from a checkpoint (trained first where `train` is given)."""

    name: str  # in the bar, the messages and the done line
    folder: Path  # the sweep's folder: a task's files are named relative to it
    spec: dict  # plain settings: all its tasks need
    result: Expect  # the file it leaves
    source: Path  # the checkpoint its result is made from
    evaluate: Callable  # module-level: evaluate(spec, checkpoint bytes, jobs) -> {result's name: bytes}
    checkpoint: Expect | None = None  # the checkpoint it trains (at `source`); None: it only evaluates
    # module-level: train(spec, *train_args) -> {its checkpoint's name: bytes} (a training that diverged: its result's)
    train: Callable | None = None
    train_args: tuple = ()  # the training's threads, progress, ...
    eval_jobs: int = 1  # processes of its imitation test
    needs_checkpoint: bool = False  # a result whose checkpoint is gone is not done (a reproduction's network)
    again: str = "evaluating again"  # what is done with a result that does not parse or validate
    work: float = 1e3  # a machine-free measure of its training's cost, for the order (an evaluation counts 1e3)

    def relative(self, path: Path) -> str:
        return Path(path).relative_to(self.folder).as_posix()


def plan(item: Item) -> tuple[str, list[str], list[str]]:
    """(action, notes, stale) of one item: action 'done', 'evaluate' or 'train'; notes: files found
    unreadable or invalid (to be made again); stale: files made with other settings."""
    notes, stale, result = [], [], item.result
    if result.path.exists():
        try:
            payload = result.read()
        except ValueError as e:
            notes.append(f"{e}: {item.again}")
        else:
            bad = result.mismatches(payload) + made_from_another_checkpoint(payload, item.source)
            if bad:
                stale.append(f"{result.path}: {', '.join(bad)}")
            elif item.needs_checkpoint and not item.source.exists():
                notes.append(f"{result.path} has no checkpoint {item.source.name}: training again")
            else:
                return "done", notes, stale
    if item.checkpoint is None:
        return "evaluate", notes, stale
    if not item.source.exists():
        return "train", notes, stale
    try:
        meta = item.checkpoint.read()
    except ValueError as e:
        notes.append(f"{e}: training again")
        return "train", notes, stale
    bad = item.checkpoint.mismatches(meta)
    if bad:
        stale.append(f"{item.source}: {', '.join(bad)}")
    return "evaluate", notes, stale


def plan_all(items: list[Item], folder, also_stale: list[str] = ()) -> list[tuple[Item, str]]:
    """(item, action) of every item not done, its notes printed; StaleResults before any work if
    finished files were made with other settings (`also_stale`: other files of the sweep found so)."""
    todo, stale = [], list(also_stale)
    for item in items:
        action, notes, bad = plan(item)
        for note in notes:
            print(note, flush=True)
        stale += bad
        if action != "done":
            todo.append((item, action))
    refuse_stale(stale, folder)
    return todo


def first_task(item: Item, action: str):
    """The first task of an item: its training, or (action 'evaluate') its evaluation."""
    if action == "evaluate":
        return evaluation(item)
    return executors.Task(
        item.name, item.train, (item.spec, *item.train_args), lambda files: take_training(item, files), "train"
    )


def evaluation(item: Item):
    """The evaluation task of an item, given its checkpoint's bytes; its result must record their SHA-256."""
    data = item.source.read_bytes()
    sha = checkpoint_sha256(data)
    return executors.Task(
        item.name, item.evaluate, (item.spec, data, item.eval_jobs), lambda files: take(item, files, sha), "evaluate"
    )


def take_training(item: Item, files: dict):
    """Here, what a training made: its checkpoint, checked, written, then evaluated; or a diverged training's result."""
    if item.relative(item.result.path) in files:
        return take(item, files)
    _write(item, item.checkpoint, files)
    return evaluation(item)


def take(item: Item, files: dict, made_from: str | None = None) -> str:
    """Here, what an evaluation made: its result, checked (from the checkpoint of SHA-256
    `made_from`), written; the done line."""
    payload = _write(item, item.result, files, {} if made_from is None else {"checkpoint_sha256": made_from})
    if "diverged" in payload:
        return f"{item.name}: training diverged ({payload['diverged']})"
    return f"{item.name}: mean success {100 * np.nanmean(cells_to_table(payload)):.0f}%"


def _write(item: Item, expect: Expect, files: dict, also: dict | None = None) -> dict:
    """Check the file `expect` of a task's `files` (parses, validates, records what was asked and
    `also`), check the folder is still this run's and its file there now was not made meanwhile
    with other settings, then write it atomically; its payload."""
    path, name = expect.path, item.relative(expect.path)
    data = executors.expect_files(files, [name])[name]
    where = f"the {'checkpoint trained' if expect.check is None else 'result made'} for {name}"
    payload = expect.parse(data, where)
    bad = expect.mismatches(payload, strict=True) + mismatches(payload, also or {})
    if bad:
        raise ValueError(f"{where} does not hold what was asked: {', '.join(bad)}")
    check_writer(item.folder)
    if path.exists():
        try:
            found = expect.read()
        except (ValueError, FileNotFoundError):  # nothing worth keeping, as in `plan`
            found = None
        if found is not None and expect.mismatches(found):
            raise StaleResults(
                f"{path} was made meanwhile with other settings than asked for now "
                f"({', '.join(expect.mismatches(found))}): not overwritten"
            )
    path.parent.mkdir(parents=True, exist_ok=True)
    executors.write_bytes(path, data)
    return payload


def where_tasks_run(executor: str = "local", jobs: int = 1, scheduler: str | None = None, **_) -> str:
    """Where the executor runs a sweep's tasks, in words."""
    if executor != "local":
        return f"on the Dask cluster at {scheduler}"
    return "here, one at a time" if jobs == 1 else f"{jobs} at a time"


def clean(folder, items: list[Item]) -> None:
    """Remove orphaned temporary files of an interrupted run from the folders the items write to."""
    folders = {Path(folder)} | {item.result.path.parent for item in items}
    removed = [path for f in sorted(folders) if f.is_dir() for path in clean_orphans(f)]
    if removed:
        print(f"removed {len(removed)} temporary file(s) of an interrupted run in {folder}")


def run(items: list[Item], folder, break_lock=False, also_stale=lambda: [], finish=lambda: None, count="", **how):
    """The whole sweep, holding the folder's lock (break_lock: take over a dead run's): clean, plan (StaleResults
    before any work; `also_stale()`: other files of the sweep found stale), say how many `count` (a noun; "": say
    nothing) are done, run what is left on the executor (`how`: the arguments of `executors.run_tasks`), the longest
    trainings first (the last ones end together), then `finish()`, also before raising executors.TasksFailed when
    some failed (the others are written); (the items that ran, their done lines)."""
    with folder_lock(folder, break_lock):
        clean(folder, items)
        todo = plan_all(items, folder, also_stale())
        if count:
            done = f"{len(items) - len(todo)} of {len(items)} {count} already done in {folder}"
            print(f"{done}; {len(todo)} to run, {where_tasks_run(**how)}", flush=True)
        todo.sort(key=lambda t: -(t[0].work if t[1] == "train" else 1e3))
        try:
            lines = executors.run_tasks([first_task(item, action) for item, action in todo], **how)
        except executors.TasksFailed:  # the others finished
            finish()
            raise
        finish()
        return [item for item, _ in todo], lines
