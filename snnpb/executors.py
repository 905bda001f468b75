"""Where the networks of a sweep run: here (`--executor local`, a process pool of `--jobs`
processes) or on a Dask cluster (`--executor dask --scheduler ADDRESS`).

A sweep (`reproduction.reproduce`, `sensitivity.run_grid`) hands `run_tasks` one `Task` per
network. A task is a module-level function of the kit and its arguments, the network's settings
(and its checkpoint as bytes, where one exists): a pure function that works in a private
temporary folder and returns the files it made as {file name: bytes}, e.g.
{"block1-hue-linear-seed0.pt": b"..."}. It never writes into the results folder, so the machine
it runs on needs no shared filesystem, only the kit installed (the same version: a task refuses
to run under another). Back on the client, the task's `then` checks the files as a local run
checks its own (they parse, validate and were made with the settings asked for), writes them
atomically under the same names, and returns the network's next task or the line that reports
it done.

A network that must be trained is two tasks, train and then evaluate (the checkpoint travels
back with the second), so its checkpoint is written the moment it exists: a run interrupted
during an evaluation keeps every finished training and resumes by evaluating, as a local run
always has. A network with a valid checkpoint and no result is one task, the evaluation.

The executors:

- "local", jobs 1: the tasks run in this process, one after the other.
- "local", jobs N: a pool of N spawned worker processes that end when this process does. A
  worker that dies (killed, out of memory) breaks the pool; its tasks run again in a fresh pool,
  up to LOST_WORKER_RETRIES times.
- "dask": a `distributed.Client` of the scheduler at ADDRESS (the package `distributed`,
  extra "cluster"). Tasks are submitted with `retries=RETRIES`: a task that raises runs again,
  perhaps on another machine (a full temporary disk, a node short of memory). A task whose
  worker dies is rescheduled by Dask itself, up to `distributed.scheduler.allowed-failures`
  times (default 3). An evaluation outranks a new training (priority), so a trained network is
  evaluated next. An interrupted client leaves nothing behind: Dask forgets the tasks of a
  client that has gone, and the next run resumes from the files. A scheduler with no worker left
  holds the tasks until one joins: after NO_WORKERS_SECONDS (60) the run says so, naming the
  scheduler, rather than wait in silence.

Progress is one tqdm bar over the networks, with done / running / failed in its postfix. A
network whose task fails is reported at once, with its name and the error; the others go on,
and `run_tasks` raises `TasksFailed`, naming every failed network, when all have ended.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
import uuid
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Callable

from .atomic import atomic_open

EXECUTORS = ("local", "dask")
RETRIES = 1  # dask: extra runs of a task that raised
LOST_WORKER_RETRIES = 3  # local pool: extra runs of a task whose worker process died (Dask's allowed-failures is 3 too)
POLL_SECONDS = 5.0  # dask: how often the bar's "running" count is refreshed between results
NO_WORKERS_SECONDS = 60.0  # dask: after how long without a worker the run says that it waits for one
CONNECT_TIMEOUT = "20s"  # dask: how long to try reaching the scheduler
INSTALL_HINT = "pip install 'snnpb[cluster]' (or distributed==2026.11.0)"


@dataclass
class Task:
    """One step of one network's work: `function(*args)` on a worker, `then(files)` here."""

    network: str  # the network's name, for the bar and the messages
    function: Callable[..., dict]  # module-level function of the kit: (*args) -> {file name: bytes}
    args: tuple  # plain data (settings, checkpoint bytes): what travels to the worker
    then: Callable[[dict], "Task | str"] = field(
        repr=False
    )  # here: check and write the files; the next task or the done line
    stage: str = "run"  # what the step does ("train", "evaluate"): task keys and messages


class TasksFailed(RuntimeError):
    """Some networks of a sweep failed; the others finished. failures: {network: error}."""

    def __init__(self, failures: dict[str, str], total: int):
        self.failures = dict(failures)
        names = "; ".join(f"{name}: {error}" for name, error in failures.items())
        super().__init__(f"{len(failures)} of {total} network(s) failed ({names})")


# --- what the tasks share ------------------------------------------------------------------------


def check_kit_version(version: str) -> None:
    """Tasks call this first: a worker with another version of the kit would make other numbers."""
    from . import __version__

    if version != __version__:
        raise RuntimeError(
            f"this worker runs snnpb {__version__}, the client {version}: install the same version on every machine"
        )


def json_bytes(payload: dict) -> bytes:
    """payload as `atomic.write_json` writes it (indent 1, key order kept, a final newline)."""
    return (json.dumps(payload, indent=1) + "\n").encode()


def expect_files(files, names) -> dict[str, bytes]:
    """files, a task's answer, checked to be exactly {name: bytes} for `names` (relative paths
    without '..'): a task never writes anywhere but where its network's files belong."""
    if not isinstance(files, dict) or set(files) != set(names):
        got = sorted(files) if isinstance(files, dict) else type(files).__name__
        raise ValueError(f"the task returned {got}, expected the files {sorted(names)}")
    for name, data in files.items():
        p = PurePosixPath(name)
        if p.is_absolute() or ".." in p.parts or not isinstance(data, bytes):
            raise ValueError(f"the task returned an invalid file {name!r}")
    return files


def write_bytes(path, data: bytes) -> Path:
    """Write a task's file atomically (temporary file, then rename), with the umask's mode."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


# --- the local pool's workers ----------------------------------------------------------------


def die_with_parent(parent: int) -> None:
    """Pool initializer: end this worker when the process that started it dies (Linux: the
    kernel's parent-death signal; elsewhere, and as a backstop, a thread that polls the parent)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # died before the signal was armed
        os._exit(1)

    def watch():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="snnpb-parent-watch", daemon=True).start()


def process_pool(jobs: int):
    """A spawn-context process pool of `jobs` workers that end when this process dies."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(
        jobs, mp_context=mp.get_context("spawn"), initializer=die_with_parent, initargs=(os.getpid(),)
    )


# --- progress ----------------------------------------------------------------------------------


class _Progress:
    """The bar over networks and the record of what ended how."""

    def __init__(self, total: int, desc: str, enabled: bool):
        from tqdm.auto import tqdm

        self.total, self.running, self.lines, self.failures = total, 0, [], {}
        self.bar = tqdm(total=total, desc=desc, unit="network", disable=not enabled or total == 0, file=sys.stderr)
        self.show()

    def show(self, refresh: bool = True) -> None:
        self.bar.set_postfix_str(
            f"done {len(self.lines)}, running {self.running}, failed {len(self.failures)}", refresh=refresh
        )

    def _ended(self) -> None:
        self.running = max(0, self.running - 1)
        self.show(refresh=False)
        self.bar.update(1)

    def say(self, line: str, err: bool = False) -> None:
        self.bar.write(line, file=sys.stderr if err else sys.stdout)
        (sys.stderr if err else sys.stdout).flush()

    def outcome(self, task: Task, result) -> Task | None:
        """A task's result (its files, or the exception it raised) taken in: the next task, if any."""
        if not isinstance(result, BaseException):
            try:
                nxt = task.then(result)
            except Exception as e:  # the files did not validate, or could not be written
                result = e
            else:
                if isinstance(nxt, Task):
                    return nxt
                self.lines.append(str(nxt))
                self._ended()
                self.say(f"[{len(self.lines) + len(self.failures)}/{self.total}] {nxt}")
                return None
        error = f"{type(result).__name__}: {result}" if str(result) else type(result).__name__
        self.failures[task.network] = f"{task.stage} failed: {error}"
        self._ended()
        self.say(
            f"[{len(self.lines) + len(self.failures)}/{self.total}] {task.network}: {task.stage} failed: {error}",
            err=True,
        )
        return None

    def close(self) -> None:
        self.running = 0
        self.show()
        self.bar.close()


# --- the executors ---------------------------------------------------------------------------


def check_executor(executor: str, scheduler: str | None = None, jobs: int | None = None) -> None:
    """Refuse (ValueError, naming the option) an executor that cannot run as asked, before any work."""
    if executor not in EXECUTORS:
        raise ValueError(f"--executor {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if executor == "local" and scheduler is not None:
        raise ValueError("--scheduler is for --executor dask")
    if executor == "dask":
        if not scheduler:
            raise ValueError(
                "--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786; see the README, Clusters)"
            )
        if jobs is not None:
            raise ValueError(
                "--jobs is for --executor local; on a cluster, the workers started decide how many networks run at once"
            )
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ValueError(f"--executor dask needs Dask's distributed package: {INSTALL_HINT}") from None


def run_tasks(
    tasks: list[Task],
    executor: str = "local",
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    desc: str = "networks",
) -> list[str]:
    """Run every network's tasks to the end; returns the done line of each finished network.

    Raises TasksFailed at the end if any network failed (the others are finished and written)."""
    check_executor(executor, scheduler)
    bar = _Progress(len(tasks), desc, progress)
    try:
        if executor == "dask":
            _run_dask(tasks, bar, scheduler)
        elif jobs <= 1:
            _run_here(tasks, bar)
        else:
            _run_pool(tasks, bar, jobs)
    finally:
        bar.close()
    if bar.failures:
        raise TasksFailed(bar.failures, len(tasks))
    return bar.lines


def _run_here(tasks, bar: _Progress) -> None:
    queue = deque(tasks)
    while queue:
        task = queue.popleft()
        bar.running = 1
        bar.show()
        try:
            result = task.function(*task.args)
        except Exception as e:
            result = e
        nxt = bar.outcome(task, result)
        if nxt is not None:
            queue.appendleft(nxt)


def _run_pool(tasks, bar: _Progress, jobs: int) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    queue = deque((task, 0) for task in tasks)  # (task, runs lost with a worker so far)
    while queue:
        lost = []
        with _ending(process_pool(min(jobs, len(queue)))) as pool:
            pending = {}
            while queue or pending:
                while queue and len(pending) < jobs and not lost:
                    task, n = queue.popleft()
                    pending[pool.submit(task.function, *task.args)] = (task, n)
                bar.running = len(pending)
                bar.show()
                if not pending:
                    break
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    task, n = pending.pop(future)
                    error = future.exception()
                    if isinstance(error, BrokenProcessPool):
                        lost.append((task, n))
                        continue
                    nxt = bar.outcome(task, error if error is not None else future.result())
                    if nxt is not None:
                        queue.appendleft((nxt, 0))
        for task, n in reversed(lost):  # the pool broke: a worker died; its tasks (and the others in flight) run again
            if n < LOST_WORKER_RETRIES:
                bar.say(f"{task.network}: a worker process died during its {task.stage}; running it again", err=True)
                queue.appendleft((task, n + 1))
            else:
                bar.outcome(task, RuntimeError(f"its worker process died {n + 1} times"))


@contextmanager
def _ending(pool):
    """The pool, shut down at the end: after its work, or at once (its workers ended, not waited
    for) when this process stops with an exception such as Ctrl-C."""
    try:
        yield pool
    except BaseException:
        for process in list(
            (getattr(pool, "_processes", None) or {}).values()
        ):  # the executor's own record of its workers
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _running_on_workers(client, pending: dict) -> tuple[int, int | None]:
    """(how many of our networks the workers are computing now, how many workers there are; None
    where the scheduler did not say): the tasks the scheduler has given each worker, at most one per
    thread (it may hand a busy worker the next one in advance)."""
    keys = {future.key for future in pending}
    try:
        processing, threads = client.processing(), client.nthreads()
    except Exception:  # the count is for the bar and the note only
        return 0, None
    running = sum(min(len(keys.intersection(ks)), threads.get(worker, 1)) for worker, ks in processing.items())
    return running, len(threads)


class _NoWorkers:
    """Says, once per spell, that the scheduler has had no worker for NO_WORKERS_SECONDS."""

    def __init__(self, scheduler: str):
        self.scheduler, self.since, self.said = scheduler, None, False

    def check(self, workers: int | None, waiting: int, bar: _Progress) -> None:
        if workers is None:
            return
        if workers:
            self.since, self.said = None, False
            return
        now = time.monotonic()
        self.since = now if self.since is None else self.since
        if not self.said and now - self.since >= NO_WORKERS_SECONDS:
            bar.say(
                f"dask scheduler {self.scheduler}: no workers for {now - self.since:.0f} s; "
                f"{waiting} task(s) wait for one (start workers with: dask worker {self.scheduler})",
                err=True,
            )
            self.said = True


def _run_dask(tasks, bar: _Progress, scheduler: str) -> None:
    from distributed import Client, wait

    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as e:
        raise ValueError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({e})") from None
    with client:
        workers = client.scheduler_info().get("workers", {})
        bar.say(
            f"dask scheduler {scheduler}: {len(workers)} worker(s), {sum(w.get('nthreads', 0) for w in workers.values())} thread(s) now"
        )
        pending = {}

        def submit(task: Task, priority: int) -> None:
            key = f"{task.network}-{task.stage}-{uuid.uuid4().hex[:8]}"
            pending[
                client.submit(task.function, *task.args, key=key, retries=RETRIES, pure=False, priority=priority)
            ] = task

        for task in tasks:
            submit(task, 0)
        no_workers = _NoWorkers(scheduler)
        while pending:
            try:
                done, _ = wait(list(pending), timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = ()
            for future in done:
                task = pending.pop(future)
                try:
                    result = future.result() if future.status == "finished" else future.exception()
                except BaseException as e:  # cancelled (the scheduler restarted, ...)
                    if isinstance(e, (KeyboardInterrupt, SystemExit)):
                        raise
                    result = e
                future.release()
                nxt = bar.outcome(task, result)
                if nxt is not None:
                    submit(nxt, 1)  # evaluate a trained network before training the next
            bar.running, workers = _running_on_workers(client, pending)
            no_workers.check(workers, len(pending), bar)
            bar.show()
