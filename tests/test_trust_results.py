"""What a results folder, a write and a checkpoint may be trusted with on a shared machine: one
test (or family) per defect, each of which failed before its fix.

4. only a file named as a network's result is read as that network's (a copy or a re-evaluation
   under another name is not), and a file that holds another network's result is refused, naming both;
5. one sweep per folder at a time: a lock file names the run that holds it, a second run stops
   before any work, a lock its run left behind does not block forever, and a file made meanwhile
   with other settings is not overwritten;
6. cleanup never removes the temporary file of a writer it cannot see (another host or container);
7. `evaluate` records the SHA-256 of the bytes it evaluated, not of the file as it is afterwards;
8. a write that fails at its flush or its close names its file, keeps the old one, leaves no temporary;
9. a checkpoint whose block does not fit its concept vectors is refused before any work, and
   recorded commands quote their paths;
and on Dask, a run without workers says so.

The networks are tiny (2-3 iterations, 1 test scene): what is tested is the bookkeeping.
"""

import errno
import hashlib
import io
import json
import os
import shlex
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch

import snnpb
import snnpb.experiment
import snnpb.results
from snnpb import __main__ as cli
from snnpb import atomic
from snnpb import reproduction as R
from snnpb import sensitivity as S
from snnpb.executors import TasksFailed
from snnpb.reproduction import load_cell_metric, load_chance, load_results, network_name, reproduce

PACKAGE_ROOT = Path(snnpb.__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(PACKAGE_ROOT)}
NAME = network_name("1", "hue-linear", 0)
TINY = {
    "blocks": ["1"],
    "setups": ["hue-linear"],
    "seeds": [0],
    "iterations": 2,
    "scenes": 1,
    "progress": False,
    "engine": "blocked",
}
TINY_ARGS = ["--blocks", "1", "--setups", "hue-linear", "--seeds", "0", "--scenes", "1", "--engine", "blocked"]
LOCK = ".snnpb-lock"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A results folder with one finished tiny network (block 1, seed 0, 2 iterations, 1 scene)."""
    folder = tmp_path_factory.mktemp("tiny")
    reproduce(folder=folder, **TINY)
    return folder


@pytest.fixture
def folder(tiny, tmp_path):
    """A fresh copy of the tiny results folder."""
    return Path(shutil.copytree(tiny, tmp_path / "results"))


def run(capsys, *argv):
    """python -m snnpb argv, in process: (exit code, stdout, stderr)."""
    try:
        rc = cli.main([str(a) for a in argv])
    except SystemExit as e:
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def no_work(*args, **kwargs):
    raise AssertionError("the work started before the checkpoint was checked")


def digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def rewritten(path, out, change) -> Path:
    """A copy of the JSON file `path` at `out`, changed by change(payload)."""
    payload = json.loads(Path(path).read_text())
    change(payload)
    Path(out).write_text(json.dumps(payload))
    return Path(out)


def every_success(value):
    def change(payload):
        for cell in payload["cells"].values():
            cell["success"] = value

    return change


def dead_pid() -> int:
    """The pid of a process that has ended."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# --- 4. a stray file is never taken for a network's result ------------------------------------


def test_4_a_re_evaluation_under_another_name_changes_no_table(folder, capsys):
    """evaluate --json RS/<name>_testseed7.json beside the sweep's files, then summary."""
    rc, _, err = run(capsys, "summary", "--out", folder)
    assert rc == 0, err
    summary, table = (folder / "SUMMARY.md").read_text(), load_results(folder)[("1", "hue-linear")][0]
    rewritten(folder / f"{NAME}.json", folder / f"{NAME}_testseed7.json", every_success(1.0))
    rewritten(folder / f"{NAME}.json", folder / f"{NAME} (copy).json", every_success(1.0))
    assert np.array_equal(load_results(folder)[("1", "hue-linear")][0], table)
    assert np.array_equal(load_results(folder, seeds=None)[("1", "hue-linear")][0], table)
    rc, _, err = run(capsys, "summary", "--out", folder)
    assert rc == 0 and (folder / "SUMMARY.md").read_text() == summary, err


def test_4_a_stray_file_is_not_read_by_the_other_readers(folder, monkeypatch):
    chance = load_chance(folder)[0]
    rewritten(folder / "chance-seed0.json", folder / "chance-seed0_old.json", every_success(1.0))
    assert np.array_equal(load_chance(folder)[0], chance) and np.array_equal(load_chance(folder, seeds=None)[0], chance)
    metric = load_cell_metric("median_final_distance_cm", "1", "hue-linear", folder)[0]
    rewritten(folder / f"{NAME}.json", folder / f"{NAME}_testseed7.json", every_success(1.0))
    again = load_cell_metric("median_final_distance_cm", "1", "hue-linear", folder)[0]
    assert np.array_equal(again, metric, equal_nan=True)
    monkeypatch.setattr(
        snnpb.results, "PRETRAINED", folder
    )  # the grid's "shipped" row reads the main results (the store's)
    assert np.array_equal(S.load_variant("shipped", "1")[0], load_results(folder)[("1", "hue-linear")][0])


def test_4_a_stray_file_is_not_read_by_the_grid_reader(tmp_path):
    shipped = S.result_path("recognition-30", "1", 0, S.RESULTS)
    mine = S.result_path("recognition-30", "1", 0, tmp_path)
    mine.parent.mkdir(parents=True)
    shutil.copy(shipped, mine)
    rewritten(shipped, mine.with_name("block1-seed0_copy.json"), every_success(1.0))
    assert np.array_equal(S.load_variant("recognition-30", "1", tmp_path)[0], S.load_variant("recognition-30", "1")[0])


def test_4_a_file_holding_another_networks_result_is_refused_naming_both(folder):
    impostor = folder / f"{network_name('1', 'hue-linear', 1)}.json"
    shutil.copy(folder / f"{NAME}.json", impostor)  # says train_seed 0 under seed 1's name
    for read in (load_results, R.write_summary):
        with pytest.raises(ValueError) as info:
            read(folder)
        assert str(impostor) in str(info.value) and str(folder / f"{NAME}.json") in str(info.value), str(info.value)
    shutil.copy(folder / "chance-seed0.json", folder / "chance-seed1.json")
    impostor.unlink()
    with pytest.raises(ValueError, match="chance-seed1.json.*chance-seed0.json"):
        load_chance(folder, seeds=None)


def test_4_the_shipped_folders_still_read_as_they_did():
    every = load_results(seeds=None)
    assert sorted(every[("4", "hue-linear")]) == list(range(10)) and sorted(every[("1", "hue-linear")]) == list(
        range(10)
    )
    assert sorted(load_results()[("1", "hue-linear")]) == [0, 1, 2]  # the book's tables: seeds 0-2
    assert sorted(load_results(seeds=None, model="rnnpb")[("3", "hue-linear")]) == list(range(10))
    restarts = load_results(R.PRETRAINED / R.RESTARTS, model="nnpb")
    assert set(restarts) == {("3", "hue-linear"), ("4", "hue-linear")}
    assert sorted(restarts[("4", "hue-linear")]) == [0, 1, 2]
    assert sorted(load_chance(seeds=None)) == list(range(10))
    assert sorted(S.load_variant("shipped", "3")) == list(range(10)) and sorted(S.hard_tables()) == [0, 1, 2]


# --- 5. one sweep per folder at a time ---------------------------------------------------------

WAITING_TRAINER = """
import sys, time
from pathlib import Path
import snnpb.reproduction as R
real = R.train_task
def waiting(spec, *args):
    Path(sys.argv[1]).write_text("training")
    end = time.time() + 120
    while not Path(sys.argv[2]).exists() and time.time() < end:
        time.sleep(0.05)
    return real(spec, *args)
R.train_task = waiting
from snnpb.__main__ import main
sys.exit(main(sys.argv[3:]))
"""


def wait_for(path, proc, seconds=120):
    end = time.time() + seconds
    while not Path(path).exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() < end, "the first run never started training"
        time.sleep(0.05)


def test_5_a_second_reproduce_into_the_same_folder_is_refused(tmp_path, capsys):
    """Two runs at once into one empty folder (3 and 5 iterations): the second stops, naming the first."""
    out, started, go = tmp_path / "RS", tmp_path / "started", tmp_path / "go"
    argv = ["reproduce", *TINY_ARGS, "--iterations", "5", "--out", str(out)]
    first = subprocess.Popen(
        [sys.executable, "-c", WAITING_TRAINER, str(started), str(go), *argv],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for(started, first)
        rc, _, err = run(capsys, "reproduce", *TINY_ARGS, "--iterations", "3", "--out", out)
    finally:
        go.write_text("go")
        stdout, stderr = first.communicate(timeout=300)
    assert rc == 2 and str(out) in err and "in use" in err and f"pid {first.pid}" in err, err
    assert first.returncode == 0, stderr
    assert torch.load(out / f"{NAME}.pt", weights_only=True)["metadata"]["iterations"] == 5
    assert not (out / LOCK).exists(), "the lock is gone with its run"


def test_5_the_lock_names_its_run_and_goes_with_it(folder, tmp_path):
    from snnpb.folder_lock import folder_lock

    empty = tmp_path / "empty"
    with folder_lock(empty) as lock:
        record = json.loads((empty / LOCK).read_text())
        assert record["pid"] == os.getpid() and record["host"] and lock.path == empty / LOCK
        with pytest.raises(ValueError, match=f"in use.*pid {os.getpid()}"):
            reproduce(folder=empty, **TINY)
    assert not (empty / LOCK).exists()
    with pytest.raises(ValueError, match="asked for now"):  # a run that stops gives the lock back too
        reproduce(folder=folder, **{**TINY, "iterations": 3})
    assert not (folder / LOCK).exists()


def killed_holder(folder) -> int:
    """A process that took the lock on `folder` and was killed (kill -9): its pid."""
    code = (
        "import os, signal, sys\nfrom snnpb.folder_lock import acquire\nacquire(sys.argv[1])\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(folder)], env=ENV)
    assert proc.wait(timeout=120) == -9 and (Path(folder) / LOCK).exists()
    return proc.pid


def test_5_the_lock_of_a_killed_run_on_this_machine_is_taken_over(folder, capsys):
    pid = killed_holder(folder)
    assert reproduce(folder=folder, **TINY) == []
    out = capsys.readouterr().out
    assert f"pid {pid}" in out and "taking it over" in out, out
    assert not (folder / LOCK).exists()


def test_5_a_lock_from_another_host_is_refused_until_broken_or_old(folder, capsys, monkeypatch):
    from snnpb import folder_lock

    pid = killed_holder(folder)
    rewritten(folder / LOCK, folder / LOCK, lambda r: r.update({"host": "node17", "machine": "node17_0badc0de_1"}))
    rc, _, err = run(capsys, "reproduce", *TINY_ARGS, "--iterations", "2", "--out", folder)
    assert rc == 2 and "node17" in err and f"pid {pid}" in err and "--break-lock" in err, err
    rc, out, err = run(capsys, "reproduce", *TINY_ARGS, "--iterations", "2", "--out", folder, "--break-lock")
    assert rc == 0 and "node17" in out and "--break-lock" in out, err
    pid = killed_holder(folder)
    rewritten(folder / LOCK, folder / LOCK, lambda r: r.update({"host": "node17", "machine": "node17_0badc0de_1"}))
    old = time.time() - folder_lock.STALE_SECONDS - 60
    os.utime(folder / LOCK, (old, old))
    assert reproduce(folder=folder, **TINY) == []
    assert "not refreshed" in capsys.readouterr().out


def test_5_the_grid_and_the_recognition_budget_take_the_lock(tmp_path):
    from snnpb import recognition_budget as rb
    from snnpb.folder_lock import folder_lock

    with folder_lock(tmp_path):
        with pytest.raises(ValueError, match="in use"):
            S.run_grid([S.variant("recognition-30")], ["1"], [0], scenes=1, folder=tmp_path)
        with pytest.raises(ValueError, match="in use"):
            rb.run_budget(blocks=("1",), seeds=(0,), budgets=(10,), folder=tmp_path, scenes=1)


def test_5_a_file_made_meanwhile_with_other_settings_is_not_overwritten(tiny, tmp_path, monkeypatch):
    """While the network trains, someone puts a checkpoint of other settings (2 iterations) under its name."""
    out = tmp_path / "RS"
    planted = tiny / f"{NAME}.pt"
    real = R.train_task

    def meanwhile(spec, *args):
        files = real(spec, *args)
        shutil.copy(planted, out / f"{NAME}.pt")
        return files

    monkeypatch.setattr(R, "train_task", meanwhile)
    with pytest.raises(TasksFailed, match=rf"{NAME}\.pt.*iterations 2 \(asked for now: 3\)"):
        reproduce(folder=out, **{**TINY, "iterations": 3})
    assert digest(out / f"{NAME}.pt") == digest(planted) and not (out / f"{NAME}.json").exists()


# --- 6. cleanup never removes another host's live write ------------------------------------------


def test_6_a_fresh_temporary_file_of_an_unseen_writer_is_left_alone(tmp_path):
    """A temporary file named as before (pid only): its writer may be alive on another host."""
    unseen = tmp_path / f".{NAME}.json.{dead_pid()}-k3x9q2aa.tmp"
    unseen.write_text("{")
    atomic.clean_orphans(tmp_path)
    assert unseen.exists(), "removed a file whose writer cannot be seen from here"
    old = time.time() - 2 * 86400
    os.utime(unseen, (old, old))
    assert atomic.clean_orphans(tmp_path) == [unseen] and not unseen.exists()


def test_6_a_writer_of_another_host_or_container_keeps_its_file(tmp_path, monkeypatch):
    pid = dead_pid()
    mine = tmp_path / f"{atomic.temp_prefix('a.json', pid)}k3x9q2aa.tmp"
    host, boot, namespace = atomic.machine_tag().rsplit("_", 2)
    for tag in (f"node17_{boot}_{namespace}", f"{host}_{boot}_{int(namespace) + 1}"):  # another host; another container
        monkeypatch.setattr(atomic, "machine_tag", lambda tag=tag: tag)
        theirs = tmp_path / f"{atomic.temp_prefix('a.json', pid)}k3x9q2aa.tmp"
        monkeypatch.undo()
        theirs.write_text("{")
    mine.write_text("{")
    assert atomic.clean_orphans(tmp_path) == [mine]
    assert len(list(tmp_path.glob(".a.json.*.tmp"))) == 2


def test_6_a_live_writer_in_another_process_keeps_its_file(tmp_path):
    """A writer that is alive on this machine keeps its temporary file, and its write completes."""
    go = tmp_path / "go"
    code = (
        "import sys, time\nfrom pathlib import Path\nfrom snnpb.atomic import atomic_open\n"
        "with atomic_open(sys.argv[1], 'w') as f:\n    f.write('{}')\n    f.flush()\n"
        "    while not Path(sys.argv[2]).exists():\n        time.sleep(0.05)\n"
    )
    writer = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "a.json"), str(go)], env=ENV)
    try:
        end = time.time() + 60
        while not list(tmp_path.glob(".a.json.*.tmp")):
            assert time.time() < end and writer.poll() is None
            time.sleep(0.05)
        assert atomic.clean_orphans(tmp_path) == []
    finally:
        go.write_text("go")
    assert writer.wait(timeout=60) == 0 and (tmp_path / "a.json").read_text() == "{}"


# --- 7. provenance read once ---------------------------------------------------------------------


def test_7_evaluate_hashes_the_bytes_it_evaluated(folder, capsys, monkeypatch):
    ckpt = folder / f"{NAME}.pt"
    evaluated = digest(ckpt)
    contents = torch.load(ckpt, weights_only=True)
    contents["weights"]["w_h_vi"] = contents["weights"]["w_h_vi"] + 1e-3
    retrained = folder / "retrained.pt"
    torch.save(contents, retrained)
    real = snnpb.experiment.evaluate_network

    def trained_again_meanwhile(*args, **kwargs):
        shutil.copy(retrained, ckpt)
        return real(*args, **kwargs)

    monkeypatch.setattr(snnpb.experiment, "evaluate_network", trained_again_meanwhile)
    rc, _, err = run(capsys, "evaluate", "--checkpoint", ckpt, "--scenes", 1, "--json", folder / "x.json")
    assert rc == 0, err
    assert json.loads((folder / "x.json").read_text())["checkpoint_sha256"] == evaluated != digest(ckpt)


# --- 8. every write failure names its file -------------------------------------------------------


def full_disk(monkeypatch, fails_at: str) -> None:
    """os.fdopen gives files on a full disk: their writes fail ("write"), or only their close, as on NFS ("close")."""

    class FullDisk(io.FileIO):
        def write(self, data):
            if fails_at == "write":
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return super().write(data)

        def close(self):
            was_open = not self.closed
            super().close()
            if was_open and fails_at == "close":
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def fdopen(fd, mode="r", *args, **kwargs):
        buffered = io.BufferedWriter(FullDisk(fd, "w"))
        return buffered if "b" in mode else io.TextIOWrapper(buffered)

    monkeypatch.setattr(os, "fdopen", fdopen)


@pytest.mark.parametrize("fails_at", ["write", "close"])
def test_8_a_full_disk_at_the_flush_or_close_names_the_file(folder, capsys, monkeypatch, fails_at):
    summary = folder / "SUMMARY.md"
    before = summary.read_text()
    full_disk(monkeypatch, fails_at)
    rc, _, err = run(capsys, "summary", "--out", folder)
    monkeypatch.undo()
    assert rc == 2 and f"cannot write {summary}" in err and "No space left" in err, err
    assert summary.read_text() == before and not list(folder.glob(".*.tmp"))


@pytest.mark.parametrize("fails_at", ["write", "close"])
def test_8_a_checkpoint_on_a_full_disk_names_the_file(folder, monkeypatch, fails_at):
    from snnpb.checkpoint import load_checkpoint, save_checkpoint

    ckpt = folder / f"{NAME}.pt"
    before = digest(ckpt)
    net, u, meta, _ = load_checkpoint(ckpt)
    full_disk(monkeypatch, fails_at)
    with pytest.raises(OSError) as info:
        save_checkpoint(ckpt, net, u, meta)
    monkeypatch.undo()
    assert f"cannot write {ckpt}" in str(info.value) and "No space left" in str(info.value), str(info.value)
    assert digest(ckpt) == before and not list(folder.glob(".*.tmp"))


# --- 9. bad checkpoints refused before the work ----------------------------------------------------


def relabelled(folder, change) -> Path:
    ckpt = folder / f"{NAME}.pt"
    contents = torch.load(ckpt, weights_only=True)
    change(contents["metadata"])
    out = folder / "relabelled.pt"
    torch.save(contents, out)
    return out


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda meta: meta.update({"block": "9"}), "block '9'"),
        (lambda meta: meta.update({"block": "4"}), "1 concept vector"),
        (lambda meta: meta.update({"block": "4", "interactions": []}), "1 concept vector"),
    ],
)
def test_9_a_checkpoint_whose_block_does_not_fit_is_refused_before_any_work(folder, capsys, monkeypatch, change, words):
    ckpt = relabelled(folder, change)
    monkeypatch.setattr(snnpb.experiment, "evaluate_network", no_work)
    rc, _, err = run(capsys, "evaluate", "--checkpoint", ckpt, "--scenes", 1)
    assert rc == 2 and str(ckpt) in err and words in err, err


def test_9_a_relabelled_checkpoint_in_a_sweep_is_trained_again(folder, capsys):
    b4 = network_name("4", "hue-linear", 0)
    shutil.copy(relabelled(folder, lambda meta: meta.update({"block": "4"})), folder / f"{b4}.pt")
    action, notes, stale = R.plan(folder, "4", "hue-linear", 0, "snnpb", 2, 1, engine="blocked")
    assert action == "train" and stale == [] and "1 concept vector" in notes[0], notes


class Captured(Exception):
    pass


def test_9_recorded_commands_quote_paths_with_spaces(folder, capsys, monkeypatch):
    def capture(*args, command=None, **kwargs):
        raise Captured(command)

    out = folder / "sp ace" / "x y.pt"
    out.parent.mkdir()
    monkeypatch.setattr(snnpb.experiment, "train_network", capture)
    with pytest.raises(Captured) as info:
        cli.train("1", "hue-linear", 0, str(out), iterations=2, progress=False, engine="blocked")
    assert shlex.split(str(info.value))[-2:] == ["--out", str(out)], info.value
    ckpt = folder / "sp ace" / "net work.pt"
    shutil.copy(folder / f"{NAME}.pt", ckpt)
    payload = cli.evaluate(str(ckpt), str(folder / "sp ace" / "r s.json"), scenes=1, progress=False)
    words = shlex.split(payload["command"])
    assert words[words.index("--checkpoint") + 1] == str(ckpt) and words[-1] == str(folder / "sp ace" / "r s.json")


# --- Dask: no workers ----------------------------------------------------------------------------


def answer():
    return {"x": b"1"}


def test_dask_without_workers_says_so(capsys, monkeypatch):
    distributed = pytest.importorskip("distributed")
    from snnpb import executors

    monkeypatch.setattr(executors, "POLL_SECONDS", 0.2)
    monkeypatch.setattr(executors, "NO_WORKERS_SECONDS", 1.0, raising=False)
    with distributed.LocalCluster(
        n_workers=0, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        later = threading.Timer(4.0, cluster.scale, args=(1,))
        later.start()
        try:
            lines = executors.run_tasks(
                [executors.Task("net", answer, (), lambda files: "net: done")],
                executor="dask",
                scheduler=cluster.scheduler_address,
                progress=False,
            )
        finally:
            later.cancel()
        out, err = capsys.readouterr()
    assert lines == ["net: done"]
    assert "no workers" in err and cluster.scheduler_address in err, err
