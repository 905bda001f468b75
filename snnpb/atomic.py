"""Atomic file writes: a temporary file in the target's folder, renamed over the target when
complete, so an interrupted run never leaves half a file under the real name.

The temporary file is `.<name>.<host>_<boot>_<pidns>_<pid>-XXXX.tmp`: the host, the boot and the
pid namespace of the writing process (`machine_tag`) and its pid. A run killed in the middle of a
write leaves it behind; the next write to the same folder removes it (`clean_orphans`) when it is
sure the writer is gone: the file is this machine's (same host, boot and pid namespace) and its
process has ended. A writer on another host, or in another container, cannot be seen from here:
its file is left alone until it is older than ORPHAN_SECONDS (a day), and so are the files named
by earlier versions, which did not record the host. The finished file gets the mode a plain `open`
would give it (0666 less the umask), not mkstemp's private 0600. A failed write (disk full,
read-only folder, ...), whether at a write, the flush, the fsync or the close, raises an OSError
that names the file it was writing; the old file stays intact and the temporary file is removed.
"""

from __future__ import annotations

import errno
import functools
import os
import re
import socket
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

ORPHAN_SECONDS = 24 * 3600  # a temporary file of a writer that cannot be seen from here is removed after a day
_TEMP = re.compile(r"^\..+\.(?P<machine>[A-Za-z0-9-]+_[0-9a-f]+_[0-9]+)_(?P<pid>[0-9]+)-[^.]+\.tmp$")  # this version's
_PID_TEMP = re.compile(r"^\..+\.[0-9]+-[^.]+\.tmp$")  # .<name>.<pid>-XXXX.tmp of earlier versions (no host)
_OLD_TEMP = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")  # .<name>.XXXXXXXX.tmp of earlier versions (no pid)


@functools.cache
def machine_tag() -> str:
    """<host>_<boot>_<pidns>: where a pid means this process, as far as can be told from inside it
    (the host name, the first digits of the kernel's boot id, the pid namespace's number; 0 where
    the system does not say)."""
    host = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:40] or "host"
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip().replace("-", "")[:8].lower()
    except OSError:
        boot = "0"
    try:
        namespace = re.sub(r"[^0-9]", "", os.readlink("/proc/self/ns/pid")) or "0"
    except OSError:
        namespace = "0"
    return f"{host}_{boot or '0'}_{namespace}"


def temp_prefix(name: str, pid: int | None = None) -> str:
    """The start of a temporary file's name for a write of `name`: .<name>.<machine_tag>_<pid>-"""
    return f".{name}.{machine_tag()}_{os.getpid() if pid is None else pid}-"


def _umask() -> int:
    """The process's umask, read without changing it where /proc allows (Linux)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    except OSError:
        return False
    return True


def clean_orphans(folder) -> list[Path]:
    """Remove the temporary files of writes that have ended without finishing (a run killed
    mid-write); returns the removed paths. See the module's docstring for what counts as ended."""
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        path = Path(folder) / name
        if _is_orphan(path) and _remove(path):
            removed.append(path)
    return removed


def _is_orphan(path: Path) -> bool:
    """Whether `path` is a temporary file whose write has ended: this machine's with its process
    gone, or any (another machine's, or of an earlier version) older than ORPHAN_SECONDS."""
    m = _TEMP.match(path.name)
    if m and m["machine"] == machine_tag():
        return not process_alive(int(m["pid"]))
    if m or _PID_TEMP.match(path.name) or _OLD_TEMP.match(path.name):
        return _age(path) > ORPHAN_SECONDS
    return False


def _age(path: Path) -> float:
    """Seconds since `path` was last modified (0 if it cannot be read)."""
    try:
        return time.time() - path.lstat().st_mtime
    except OSError:
        return 0.0


def _remove(path: Path) -> bool:
    try:
        if path.is_file() and not path.is_symlink():
            path.unlink()
            return True
    except OSError:
        pass
    return False


def _named(e: OSError, path: Path) -> OSError:
    """e as an OSError whose message names the file being written."""
    reason = e.strerror or str(e)
    if e.errno == errno.EISDIR or path.is_dir():
        reason = "it is a folder"
    return OSError(e.errno, f"cannot write {path}: {reason}")


def _temporary_beside(path: Path) -> tuple[int, str]:
    """(fd, name) of a new temporary file in path's folder (created if needed); a named OSError otherwise."""
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "it is a folder")
        path.parent.mkdir(parents=True, exist_ok=True)
        clean_orphans(path.parent)
        return tempfile.mkstemp(prefix=temp_prefix(path.name), suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise _named(e, path) from None


def _close_quietly(f) -> OSError | None:
    """Close f after a failure; the OSError its close raised (a full disk flushing what was left), if any."""
    try:
        f.close()
    except OSError as e:
        return e
    return None


def _failed_write(e: BaseException, f, path: Path) -> BaseException:
    """What to raise when the write of `path` into f failed with e: e named if it is an OSError;
    else the OSError of f's close named, where closing failed too (torch, say, reports a full disk
    as a RuntimeError of its own); else e itself."""
    closing = _close_quietly(f)
    if isinstance(e, OSError):
        return _named(e, path)
    if isinstance(e, Exception) and closing is not None:
        return _named(closing, path)
    return e


@contextmanager
def atomic_open(path, mode: str = "wb"):
    """Open a temporary file beside `path` for writing; on success it replaces `path`."""
    path = Path(path)
    fd, tmp = _temporary_beside(path)
    try:
        try:
            os.fchmod(fd, 0o666 & ~_umask())
            f = os.fdopen(fd, mode)
        except OSError as e:
            os.close(fd)
            raise _named(e, path) from None
        try:
            yield f
            f.flush()
            os.fsync(f.fileno())
            f.close()
        except BaseException as e:
            error = _failed_write(e, f, path)
            if error is e:
                raise
            raise error from None
        try:
            os.replace(tmp, path)
        except OSError as e:
            raise _named(e, path) from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path, payload) -> Path:
    """Write `payload` as JSON (indent 1, key order kept, a final newline) atomically. Returns the path."""
    import json

    path = Path(path)
    with atomic_open(path, "w") as f:
        json.dump(payload, f, indent=1)
        f.write("\n")
    return path
