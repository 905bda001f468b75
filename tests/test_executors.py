"""The sweeps on executors (snnpb.executors): a local Dask cluster (a scheduler and two one-thread
worker processes on 127.0.0.1) against the local executor.

- the same tables (and the same trained weights) from `reproduce` and `what-it-takes` on Dask as
  here, and a second run over the folder redoes nothing;
- a task whose worker process dies is run again (Dask, and the local pool);
- a failing task is reported with its network's name and its error, the other network finishes,
  and the command exits non-zero.

The networks are tiny (3 iterations, 1 test scene): what is tested is where and how they run.
The injected faults are module-level functions of this file, put in place of the kit's task
functions (`reproduction.train_task`); the workers import this file to run them.
"""

import json
import os
import signal
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import torch

from snnpb import __main__ as cli
from snnpb import reproduction as R
from snnpb import sensitivity as S
from snnpb import sweep
from snnpb.engines import fused_build
from snnpb.executors import TasksFailed
from snnpb.reproduction import network_name, plan, reproduce

distributed = pytest.importorskip("distributed")

TINY = {"blocks": ["1", "2"], "setups": ["hue-linear"], "seeds": [0], "iterations": 3, "scenes": 1, "progress": False}
ENGINE = (
    "fused" if fused_build.available() is None else "blocked"
)  # what reproduce's default, auto, picks for a new folder
NAMES = [network_name(b, "hue-linear", 0) for b in TINY["blocks"]]
REAL_TRAIN_TASK = R.train_task  # the kit's, whatever a test puts in its place


@pytest.fixture(scope="module")
def scheduler():
    """The address of a local cluster: a scheduler and two one-thread worker processes."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The tiny reproduction (Blocks 1 and 2) made by the local executor, in this process."""
    folder = tmp_path_factory.mktemp("local")
    reproduce(folder=folder, **TINY)
    return folder


def results(folder) -> dict:
    return {name: json.loads((Path(folder) / f"{name}.json").read_text()) for name in NAMES}


def assert_same_result(a: dict, b: dict) -> None:
    """Every entry equal, but the errors the imitation test does not read (their last bits depend
    on the thread counts of the engine and of BLAS: a Dask worker runs on one of each), and so the
    SHA-256 of the checkpoint each was made from."""
    loose = {"final_training_error", "recognition_error", "checkpoint_sha256"}
    assert {k: v for k, v in a.items() if k not in loose} == {k: v for k, v in b.items() if k not in loose}
    assert ("final_training_error" in a) == ("final_training_error" in b)
    if "final_training_error" in a:  # a re-evaluation (the recognition budget) carries none
        assert np.isclose(a["final_training_error"], b["final_training_error"], rtol=1e-6)
    assert np.allclose(
        [a["recognition_error"][k] for k in a["cells"]], [b["recognition_error"][k] for k in a["cells"]], rtol=1e-9
    )


def assert_same_network(a, b) -> None:
    ca, cb = torch.load(a, weights_only=True), torch.load(b, weights_only=True)
    assert ca["weights"].keys() == cb["weights"].keys()
    assert all(torch.equal(ca["weights"][k], cb["weights"][k]) for k in ca["weights"]), "the same weights, bit for bit"
    assert torch.equal(ca["concept_vectors"], cb["concept_vectors"])
    assert torch.equal(ca["curve"]["iteration"], cb["curve"]["iteration"])
    same = {"seconds", "train_config", "final_error", "initial_error"}  # timing, thread count, errors as above
    assert {k: v for k, v in ca["metadata"].items() if k not in same and k != "mean_length"} == {
        k: v for k, v in cb["metadata"].items() if k not in same and k != "mean_length"
    }


def test_dask_makes_the_tables_of_the_local_executor(scheduler, local, tmp_path, capsys):
    folder = tmp_path / "dask"
    lines = reproduce(folder=folder, executor="dask", scheduler=scheduler, **TINY)
    assert sorted(lines) == sorted(
        f"{name}: mean success {100 * np.nanmean(R.cells_to_table(r)):.0f}%" for name, r in results(folder).items()
    )
    mine, theirs = results(folder), results(local)
    for name in NAMES:
        assert mine[name]["cells"] == theirs[name]["cells"], name
        assert_same_result(mine[name], theirs[name])
        assert_same_network(folder / f"{name}.pt", local / f"{name}.pt")
    assert (folder / "SUMMARY.md").read_text() == (local / "SUMMARY.md").read_text()
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in local.iterdir()), (
        "the same files, no temporary ones"
    )
    # resumed: nothing to do, nothing touched
    stamps = {p.name: p.stat().st_mtime_ns for p in folder.iterdir() if p.name != "SUMMARY.md"}
    assert reproduce(folder=folder, executor="dask", scheduler=scheduler, **TINY) == []
    assert {p.name: p.stat().st_mtime_ns for p in folder.iterdir() if p.name != "SUMMARY.md"} == stamps
    assert all(
        plan(folder, b, "hue-linear", 0, "snnpb", 3, 1, engine=ENGINE) == ("done", [], []) for b in TINY["blocks"]
    )


def test_dask_grid_network_is_the_local_one(scheduler, tmp_path):
    """what-it-takes on Dask: a recognition variant re-evaluates the shipped network there."""
    v = S.variant("recognition-30")
    out = {}
    for executor in ("local", "dask"):
        folder = tmp_path / executor
        S.run_grid(
            [v],
            ["1"],
            [0],
            scenes=1,
            folder=folder,
            executor=executor,
            scheduler=scheduler if executor == "dask" else None,
        )
        out[executor] = json.loads(S.result_path(v.name, "1", 0, folder).read_text())
        assert S.status(v, "1", 0, 1, folder) == (True, [], [])
    a, b = (
        {k: x for k, x in out[e].items() if k not in ("seconds", "command", "recognition_error")}
        for e in ("local", "dask")
    )
    assert a == b and out["dask"]["recognition_config"]["iterations"] == 30


def _dies_once(attempts, spec, *args):
    """train_task, but the first attempt kills the process it runs in (a lost worker)."""
    folder = Path(attempts)
    folder.mkdir(exist_ok=True)
    (folder / f"attempt-{len(list(folder.iterdir()))}-pid{os.getpid()}").touch()
    if len(list(folder.iterdir())) == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return REAL_TRAIN_TASK(spec, *args)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="kills a worker with SIGKILL")
@pytest.mark.parametrize("executor", ["dask", "local"])
def test_a_task_whose_worker_dies_runs_again(executor, scheduler, local, tmp_path, monkeypatch, capsys):
    attempts = tmp_path / "attempts"
    monkeypatch.setattr(R, "train_task", partial(_dies_once, str(attempts)))
    folder = tmp_path / "out"
    where = {"executor": "dask", "scheduler": scheduler} if executor == "dask" else {"jobs": 2}
    lines = reproduce(folder=folder, **{**TINY, "blocks": ["1"]}, **where)
    tries = sorted(p.name for p in attempts.iterdir())
    assert len(tries) == 2 and tries[0].split("-pid")[1] != tries[1].split("-pid")[1], (
        f"killed once, run again elsewhere: {tries}"
    )
    assert len(lines) == 1 and plan(folder, "1", "hue-linear", 0, "snnpb", 3, 1, engine=ENGINE) == ("done", [], [])
    assert results(local)[NAMES[0]]["cells"] == json.loads((folder / f"{NAMES[0]}.json").read_text())["cells"]
    if executor == "local":
        assert "died" in capsys.readouterr().err, "the local pool says what happened"


def _fails_for_block(block_name, spec, *args):
    """train_task, but the network of one block fails."""
    if spec["block"] == block_name:
        raise ValueError(f"injected failure for block {block_name}")
    return REAL_TRAIN_TASK(spec, *args)


@pytest.mark.parametrize("executor", ["dask", "local"])
def test_a_failing_network_is_named_the_other_finishes_and_the_command_fails(
    executor, scheduler, local, tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(R, "train_task", partial(_fails_for_block, "2"))
    folder = tmp_path / "out"
    where = ["--executor", "dask", "--scheduler", scheduler] if executor == "dask" else []
    rc = cli.main(
        [
            "reproduce",
            "--blocks",
            "1",
            "2",
            "--setups",
            "hue-linear",
            "--seeds",
            "0",
            "--iterations",
            "3",
            "--scenes",
            "1",
            "--out",
            str(folder),
            *where,
        ]
    )
    out, err = capsys.readouterr()
    assert rc == 1, err
    failed = [line for line in err.splitlines() if NAMES[1] in line and "injected failure for block 2" in line]
    assert len(failed) == 2, err  # said when it failed, and in the one-line error at the end
    assert err.strip().splitlines()[-1].startswith("python -m snnpb reproduce: error: 1 of 2 network(s) failed")
    assert f"{NAMES[0]}: mean success" in out
    assert plan(folder, "1", "hue-linear", 0, "snnpb", 3, 1, engine=ENGINE) == ("done", [], [])
    assert not (folder / f"{NAMES[1]}.pt").exists() and not (folder / f"{NAMES[1]}.json").exists()
    assert "Block 1, hue-linear" in (folder / "SUMMARY.md").read_text(), "the finished network is summarised"
    # the library raises what the command reports
    with pytest.raises(
        TasksFailed, match="block2-hue-linear-seed0: train failed: ValueError: injected failure"
    ) as info:
        reproduce(folder=folder, **TINY)
    assert list(info.value.failures) == [NAMES[1]]


def test_a_worker_of_another_kit_version_refuses(local):
    spec = R.network_spec("1", "hue-linear", 0, "snnpb", 3, 1, engine=ENGINE)
    with pytest.raises(RuntimeError, match="install the same version"):
        R.evaluate_task({**spec, "kit_version": "0.0.0-other"}, (local / f"{NAMES[0]}.pt").read_bytes())


def test_the_client_refuses_files_a_task_should_not_make(local, tmp_path):
    """A task's answer is written only under its network's names and only if it validates."""
    spec = R.network_spec("1", "hue-linear", 0, "snnpb", 3, 1, engine=ENGINE)
    good = (local / f"{NAMES[0]}.json").read_bytes()
    for files, words in [
        ({"../escape.json": good}, "expected the files"),
        ({f"{NAMES[0]}.json": b"{"}, "not JSON"),
        ({f"{NAMES[0]}.json": good.replace(b'"scenes": 1', b'"scenes": 2')}, "scenes 2 (asked for now: 1)"),
    ]:
        with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
            sweep.take(R.network_item(tmp_path, spec), files)
    assert list(tmp_path.iterdir()) == []
    assert sweep.take(R.network_item(tmp_path, spec), {f"{NAMES[0]}.json": good}).startswith(NAMES[0])
    assert (tmp_path / f"{NAMES[0]}.json").read_bytes() == good


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--executor", "dask"], "needs --scheduler"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler is for --executor dask"),
        (["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", "--jobs", "2"], "--jobs is for --executor local"),
    ],
)
def test_executor_options_are_checked_before_any_work(argv, words, tmp_path, capsys, monkeypatch):
    def no_work(*a, **k):
        raise AssertionError("work started")

    monkeypatch.setattr(R, "train_task", no_work)
    for command in (
        ["reproduce", "--blocks", "1", "--setups", "hue-linear", "--seeds", "0"],
        ["what-it-takes", "--variants", "pb-4"],
    ):
        assert cli.main([*command, *argv, "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err


def test_an_unreachable_scheduler_is_named(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("snnpb.executors.CONNECT_TIMEOUT", "2s")
    rc = cli.main(
        [
            "reproduce",
            "--blocks",
            "1",
            "--setups",
            "hue-linear",
            "--seeds",
            "0",
            "--iterations",
            "3",
            "--scenes",
            "1",
            "--executor",
            "dask",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "tcp://127.0.0.1:9" in err and "cannot reach the Dask scheduler" in err, err
    assert not list((tmp_path / "out").glob("*.pt"))


def test_dask_without_distributed_says_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "distributed", None)  # import distributed -> ImportError
    rc = cli.main(
        [
            "reproduce",
            "--blocks",
            "1",
            "--setups",
            "hue-linear",
            "--seeds",
            "0",
            "--executor",
            "dask",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "needs Dask's distributed package" in err and "snnpb[cluster]" in err, err


def test_the_recognition_budget_sweep_runs_on_a_pool_and_on_dask_with_the_same_files(scheduler, tmp_path):
    from snnpb import recognition_budget as rb

    args = {"blocks": ("1",), "seeds": (0,), "budgets": (10, 30), "scenes": 2}
    here = rb.run_budget(folder=tmp_path / "here", jobs=1, **args)
    pool = rb.run_budget(folder=tmp_path / "pool", jobs=2, **args)
    dask = rb.run_budget(folder=tmp_path / "dask", executor="dask", scheduler=scheduler, **args)
    assert len(here) == len(pool) == len(dask) == 2
    for path in here:
        rel = path.relative_to(tmp_path / "here")
        ours = json.loads(path.read_text())
        for other in ("pool", "dask"):
            theirs = json.loads((tmp_path / other / rel).read_text())
            # the same cells and concept vectors; recognition errors within their last bits (threads)
            assert_same_result(ours, theirs)
    assert (
        rb.run_budget(folder=tmp_path / "dask", executor="dask", scheduler=scheduler, **args) == []
    )  # resumes: nothing to do
