"""One sweep per results folder at a time: the lock file `<folder>/.snnpb-lock`.

A sweep that writes a folder (`reproduce`, the baselines' recognition restarts, `what-it-takes`,
`recognition-budget`) holds the folder's lock while it runs (`folder_lock`). The lock is a small
JSON file that names its run: the host, the pid, when it started and its command line. It is
created with O_EXCL, so of two runs started at once only one gets it; the other stops before any
work with a message that names the run holding it. The lock goes when its run ends, however it
ends short of a kill.

A lock left behind (kill -9, a crashed node) does not block forever:

- on this machine (the same host, boot and pid namespace, `atomic.machine_tag`) a lock whose
  process is gone, or whose pid now belongs to another process, is taken over at once, with a
  message naming the run it was left by;
- from another host or container, whose processes cannot be seen from here, the holder touches
  the file every HEARTBEAT_SECONDS; a lock untouched for STALE_SECONDS (six hours) is taken over
  with a message, and `--break-lock` takes it over at once (for when you know that run has ended).

Before each file a sweep writes, `check_writer` makes sure the folder's lock is still this run's
(or, for a write outside any sweep, that no sweep holds the folder): a run whose lock was broken
stops rather than write beside the run that took it.
"""

from __future__ import annotations

import json
import os
import shlex
import socket
import sys
import threading
import time
import uuid
from contextlib import contextmanager
from pathlib import Path

from .atomic import machine_tag, process_alive

LOCK_NAME = ".snnpb-lock"
HEARTBEAT_SECONDS = 60.0  # how often a live run touches its lock
STALE_SECONDS = 6 * 3600.0  # a lock untouched this long is taken over, whoever left it
_HELD: dict[str, "FolderLock"] = {}  # this process's locks, by resolved folder


class FolderInUse(ValueError):
    """Another run holds the folder's lock (or took this run's)."""


class FolderLock:
    """This process's lock on one folder: the record in its file, and the thread that touches it."""

    def __init__(self, folder: Path, record: dict):
        self.folder, self.record = folder, record
        self.path = folder / LOCK_NAME
        self._stop = threading.Event()
        self._heartbeat = threading.Thread(target=self._beat, name="snnpb-lock-heartbeat", daemon=True)
        self._heartbeat.start()

    def still_held(self) -> bool:
        """Whether the lock file is still this run's."""
        held = read_lock(self.path)
        return held is not None and held.get("token") == self.record["token"]

    def _beat(self) -> None:
        while not self._stop.wait(HEARTBEAT_SECONDS):
            if self.still_held():
                try:
                    os.utime(self.path)
                except OSError:
                    pass

    def release(self) -> None:
        """Stop touching the lock and remove it, if it is still this run's."""
        self._stop.set()
        _HELD.pop(_key(self.folder), None)
        if self.still_held():
            try:
                self.path.unlink()
            except OSError:
                pass


def _key(folder) -> str:
    return str(Path(folder).resolve())


def _process_start(pid: int) -> int | None:
    """When process `pid` started (clock ticks since boot, /proc/<pid>/stat), to tell a pid reused
    by another process from the one that took the lock; None where it cannot be read."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return int(stat.rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _command() -> str:
    """This process's command line, as typed where it is `python -m snnpb ...`."""
    if sys.argv and Path(sys.argv[0]).name == "__main__.py" and Path(sys.argv[0]).parent.name == "snnpb":
        return shlex.join(["python", "-m", "snnpb", *sys.argv[1:]])
    return shlex.join([Path(sys.executable).name, *sys.argv])


def _new_record() -> dict:
    pid = os.getpid()
    return {
        "host": socket.gethostname(),
        "pid": pid,
        "machine": machine_tag(),
        "process_start": _process_start(pid),
        "started": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        "command": _command(),
        "token": uuid.uuid4().hex,
    }


def read_lock(path) -> dict | None:
    """The record in a lock file; None if there is none or it cannot be read."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def _create(path: Path, record: dict) -> bool:
    """Create the lock file holding `record`; False if it exists."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    return True


def _age(path: Path) -> float:
    try:
        return time.time() - path.stat().st_mtime
    except OSError:
        return 0.0


def _runs_here(held: dict) -> bool:
    """Whether the run that holds a lock of this machine is still running."""
    pid = held.get("pid")
    if not isinstance(pid, int) or not process_alive(pid):
        return False
    start = held.get("process_start")
    return start is None or _process_start(pid) in (None, start)


def describe(held: dict | None) -> str:
    """The run a lock record names, in words."""
    if held is None:
        return "a run whose lock file cannot be read"
    return f"pid {held.get('pid')} on {held.get('host')}, started {held.get('started')}" + (
        f" ({held['command']})" if held.get("command") else ""
    )


def _why_stale(held: dict | None, path: Path, break_lock: bool) -> str | None:
    """Why the lock at `path` may be taken over; None while its run may still be going."""
    if held is not None and held.get("machine") == machine_tag():
        return None if _runs_here(held) else f"its run ({describe(held)}) is no longer running"
    hours = _age(path) / 3600
    if hours * 3600 > STALE_SECONDS:
        return f"not refreshed for {hours:.1f} hours: its run ({describe(held)}) has ended"
    if break_lock:
        return f"broken as asked (--break-lock): {describe(held)}"
    return None


def _in_use(folder: Path, path: Path, held: dict | None) -> FolderInUse:
    if held is not None and held.get("machine") == machine_tag():
        advice = f"It runs on this machine: wait for it to end, stop it (kill {held.get('pid')}), or use another --out"
    else:
        advice = (
            "Wait for it to end, or choose another --out; if that run has ended (its machine or container went "
            f"down), run again with --break-lock (a lock untouched for {STALE_SECONDS / 3600:.0f} hours is "
            "taken over without it)"
        )
    return FolderInUse(f"{folder} is in use by another sweep: {describe(held)}; its lock is {path}. {advice}")


def _take_away(path: Path, held: dict | None) -> bool:
    """Remove the stale lock at `path` if it is still the one judged stale (`held`); False if
    another run has replaced it meanwhile (it is put back)."""
    aside = path.with_name(f"{LOCK_NAME}.stale-{uuid.uuid4().hex[:8]}")
    try:
        os.rename(path, aside)
    except FileNotFoundError:
        return False
    if read_lock(aside) != held:
        try:
            os.link(aside, path)
        except OSError:
            pass
        os.unlink(aside)
        return False
    os.unlink(aside)
    return True


def acquire(folder, break_lock: bool = False) -> FolderLock:
    """Take the lock of `folder` (created if needed) for this run; FolderInUse naming the run that
    holds it otherwise. A stale lock (see the module's docstring) is taken over, saying so."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    record = _new_record()
    for _ in range(5):
        if _create(path, record):
            lock = FolderLock(folder, record)
            _HELD[_key(folder)] = lock
            return lock
        held = read_lock(path)
        why = _why_stale(held, path, break_lock)
        if why is None:
            if held is None and not path.exists():  # released meanwhile: try again
                continue
            raise _in_use(folder, path, held)
        if _take_away(path, held):
            print(f"{path}: {why}; taking it over", flush=True)
    raise FolderInUse(f"{folder}: could not take its lock {path}: other runs keep taking it")


@contextmanager
def folder_lock(folder, break_lock: bool = False):
    """Hold the lock of `folder` for the body (`acquire`), and give it back at the end."""
    lock = acquire(folder, break_lock)
    try:
        yield lock
    finally:
        lock.release()


def check_writer(folder) -> None:
    """Before a sweep writes a file into `folder`: FolderInUse unless the folder's lock is this
    run's, or (a write outside any sweep) no run holds it."""
    path = Path(folder) / LOCK_NAME
    lock = _HELD.get(_key(folder))
    if lock is not None:
        if not lock.still_held():
            raise FolderInUse(
                f"the lock {path} of this run was taken by another ({describe(read_lock(path))}): "
                "stopping before writing beside it"
            )
        return
    if path.exists():
        raise FolderInUse(f"{folder} is in use by another sweep ({describe(read_lock(path))}): not writing there")
