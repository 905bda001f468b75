"""Fault injection: bad output paths, stale and corrupt results, damaged checkpoints, killed
processes, full disks (issue 15). One test (or parametrized family) per defect found:

1. an output that is the command's input (evaluate --json = --checkpoint) is refused;
2. an output path that is a folder, or in a folder that cannot be written, is refused before any work;
3. finished results made with other settings stop a resumed run, naming the file and the mismatch;
4. corrupt, truncated or out-of-range result files are made again, or refused by the readers, naming the file;
5. checkpoints with NaN/inf, complex or integer tensors, rows that do not match the labels, or
   mistyped metadata are refused at load, naming the file and the field;
6. the workers of `reproduce --jobs N` die with their parent;
7. `what-it-takes --out` and `reproduce --scenes`;
8. umask modes, corrupt asset manifest, symlinked vendored file, scene-figure's real path, disk
   full naming the file, orphaned temporary files, seeds named as `--seed`.

The networks are tiny (2 iterations, 1 test scene): what is tested is the bookkeeping, not the
learning. Work that must not start is replaced by a function that fails the test if called.
"""

import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

import snnpb
import snnpb.experiment
from snnpb import __main__ as cli
from snnpb import sensitivity as S
from snnpb.atomic import atomic_open
from snnpb.checkpoint import load_checkpoint
from snnpb.interactions import block
from snnpb.reproduction import load_chance, load_results, network_name, reproduce, write_summary

PACKAGE_ROOT = Path(snnpb.__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(PACKAGE_ROOT)}
NAME = network_name("1", "hue-linear", 0)
TINY = {"blocks": ["1"], "setups": ["hue-linear"], "seeds": [0], "iterations": 2, "scenes": 1, "progress": False}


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
    raise AssertionError("the work started before the output path was checked")


def digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def rewrite_json(path, change):
    payload = json.loads(Path(path).read_text())
    change(payload)
    Path(path).write_text(json.dumps(payload))


# --- 1. data loss: the output is the input --------------------------------------------------


@pytest.mark.parametrize("how", ["same path", "a link to it"])
def test_1_evaluate_refuses_to_write_over_its_checkpoint(folder, capsys, how):
    ckpt = folder / f"{NAME}.pt"
    before = digest(ckpt)
    target = ckpt
    if how == "a link to it":
        target = folder / "link.pt"
        target.symlink_to(ckpt)
    rc, _, err = run(capsys, "evaluate", "--checkpoint", ckpt, "--json", target, "--scenes", 1)
    assert rc == 2 and "--json" in err and "is the checkpoint being read" in err, err
    assert digest(ckpt) == before
    load_checkpoint(ckpt)


# --- 2. output paths checked before any work ------------------------------------------------


def _patch_work(monkeypatch):
    monkeypatch.setattr(cli, "generate_dataset", no_work)
    monkeypatch.setattr(snnpb.experiment, "train_network", no_work)
    monkeypatch.setattr(snnpb.experiment, "evaluate_checkpoint", no_work)


def _command(name, target, ckpt):
    return {
        "data": ["data", "--block", "1", "--out", target],
        "teacher-check": ["teacher-check", "--scenes", "1", "--sequences", "6", "--json", target],
        "train": ["train", "--block", "1", "--iterations", "2", "--out", target],
        "evaluate": ["evaluate", "--checkpoint", ckpt, "--scenes", "1", "--json", target],
    }[name]


@pytest.mark.parametrize("command", ["data", "teacher-check", "train", "evaluate"])
def test_2_an_output_that_is_a_folder_is_refused_before_any_work(folder, capsys, monkeypatch, command):
    _patch_work(monkeypatch)
    adir = folder / "adir"
    adir.mkdir()
    argv = _command(command, adir, folder / f"{NAME}.pt")
    rc, _, err = run(capsys, *argv)
    assert rc == 2 and "is a folder" in err and argv[-2] in err, err
    assert list(adir.iterdir()) == [] and not list(folder.glob(".*.tmp"))


@pytest.fixture
def read_only(tmp_path):
    """A folder this process cannot create files in (a mode-0500 folder, or /sys when root)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    for candidate in (ro, Path("/sys"), Path("/proc")):
        try:
            (candidate / ".probe").touch()
        except OSError:
            yield candidate
            ro.chmod(0o700)
            return
        (candidate / ".probe").unlink()
    ro.chmod(0o700)
    pytest.skip("no read-only folder available")


@pytest.mark.parametrize("command", ["teacher-check", "train", "evaluate"])
def test_2_an_output_in_a_read_only_folder_is_refused_before_any_work(folder, read_only, capsys, monkeypatch, command):
    _patch_work(monkeypatch)
    argv = _command(command, read_only / "out.json", folder / f"{NAME}.pt")
    rc, _, err = run(capsys, *argv)
    assert rc == 2 and "cannot write in" in err and argv[-2] in err, err


@pytest.mark.parametrize("command", ["reproduce", "what-it-takes", "summary"])
def test_2_an_output_folder_that_is_a_file_is_refused(tmp_path, capsys, monkeypatch, command):
    _patch_work(monkeypatch)
    monkeypatch.setattr(S, "train_task", no_work)  # the grid's work, were it to start
    monkeypatch.setattr(S, "evaluate_task", no_work)
    afile = tmp_path / "afile"
    afile.write_text("x")
    extra = {
        "reproduce": ["--blocks", "1", "--setups", "hue-linear", "--seeds", "0"],
        "what-it-takes": ["--variants", "recognition-30"],
        "summary": [],
    }[command]
    rc, _, err = run(capsys, command, *extra, "--out", afile)
    assert rc == 2 and "--out" in err and str(afile) in err and "not a folder" in err, err
    assert afile.read_text() == "x"


# --- 3. stale results are not trusted -------------------------------------------------------


def test_3_other_iterations_stop_the_resumed_run_naming_the_file(folder):
    stamps = {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}
    with pytest.raises(ValueError, match=rf"{NAME}\.json: .*iterations 2 \(asked for now: 3\)"):
        reproduce(folder=folder, **{**TINY, "iterations": 3})
    assert {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} == stamps, "nothing was touched"


def test_3_a_block2_checkpoint_under_a_block1_name_is_not_evaluated_as_block1(folder):
    ckpt = folder / f"{NAME}.pt"
    contents = torch.load(ckpt, weights_only=True)
    labels = [it.label for it in block("2")]
    contents["metadata"].update({"block": "2", "interactions": labels})
    contents["concept_vectors"] = torch.zeros(len(labels), contents["concept_vectors"].shape[1])
    torch.save(contents, ckpt)
    (folder / f"{NAME}.json").unlink()
    with pytest.raises(ValueError, match=rf"{NAME}\.pt: .*block '2' \(asked for now: '1'\)"):
        reproduce(folder=folder, **TINY)
    assert not (folder / f"{NAME}.json").exists()


def test_3_a_result_of_a_network_trained_again_stops_the_resumed_run(folder):
    ckpt = folder / f"{NAME}.pt"
    contents = torch.load(ckpt, weights_only=True)
    contents["weights"]["w_h_vi"] = contents["weights"]["w_h_vi"] + 1e-3  # trained again: other weights, same settings
    torch.save(contents, ckpt)
    result = folder / f"{NAME}.json"
    before = digest(result)
    with pytest.raises(
        ValueError, match=rf"{NAME}\.json: .*checkpoint_sha256 \w+\.\.\. \(the checkpoint now: \w+\.\.\.\)"
    ):
        reproduce(folder=folder, **TINY)
    assert digest(result) == before
    result.unlink()  # removed, as the message says: evaluated again, from the new checkpoint
    reproduce(folder=folder, **TINY)
    assert json.loads(result.read_text())["checkpoint_sha256"] == digest(ckpt)


def test_3_what_it_takes_with_other_scenes_stops_naming_the_file(tmp_path, monkeypatch):
    monkeypatch.setattr(S, "evaluate_task", no_work)  # the grid's work, were it to start
    shipped = S.result_path("recognition-30", "1", 0, S.RESULTS)
    mine = S.result_path("recognition-30", "1", 0, tmp_path)
    mine.parent.mkdir(parents=True)
    shutil.copy(shipped, mine)
    with pytest.raises(ValueError, match=r"block1-seed0\.json: .*scenes 140 \(asked for now: 2\)"):
        S.run_grid([S.variant("recognition-30")], ["1"], [0], scenes=2, folder=tmp_path)
    assert digest(mine) == digest(shipped)


# --- 4. corrupt result files ----------------------------------------------------------------


def test_4_a_truncated_result_is_evaluated_again_naming_the_file(folder, capsys):
    result, ckpt = folder / f"{NAME}.json", folder / f"{NAME}.pt"
    stamp = ckpt.stat().st_mtime_ns
    result.write_text(result.read_text()[:300])
    lines = reproduce(folder=folder, **TINY)
    out = capsys.readouterr().out
    assert len(lines) == 1 and str(result) in out and "not valid JSON" in out and "evaluating again" in out
    assert len(json.loads(result.read_text())["cells"]) == 36
    assert ckpt.stat().st_mtime_ns == stamp, "the network was not trained again"


def test_4_a_corrupt_chance_file_is_made_again(folder, capsys):
    chance = folder / "chance-seed0.json"
    chance.write_text('{"cells": {"moveto-blue": ')
    reproduce(folder=folder, **TINY)
    assert str(chance) in capsys.readouterr().out
    table = load_chance(folder)[0]
    assert table.shape == (6, 6) and ((table >= 0) & (table <= 1)).all()


@pytest.mark.parametrize(
    "value, words",
    [("1e999", "success"), (-5, "success"), ("NaN", "success"), (True, "success"), ("missing", "lack moveto-blue")],
)
def test_4_readers_refuse_invalid_result_values_naming_the_file(folder, value, words):
    result = folder / f"{NAME}.json"
    text = json.loads(result.read_text())
    if value == "missing":
        del text["cells"]["moveto-blue"]
        result.write_text(json.dumps(text))
    else:
        text["cells"]["moveto-blue"]["success"] = "@@"
        result.write_text(json.dumps(text).replace('"@@"', json.dumps(value) if not isinstance(value, str) else value))
    for read in (load_results, write_summary):
        with pytest.raises(ValueError, match=words) as info:
            read(folder)
        assert str(result) in str(info.value)


def test_4_a_corrupt_chance_file_is_refused_by_its_reader(folder):
    chance = folder / "chance-seed0.json"
    chance.write_text(chance.read_text()[:100])
    with pytest.raises(ValueError, match="not valid JSON") as info:
        load_chance(folder)
    assert str(chance) in str(info.value)


@pytest.mark.parametrize("damage", ["truncated", "success 7"])
def test_4_the_grid_readers_refuse_invalid_results_naming_the_file(tmp_path, damage):
    mine = S.result_path("pb-4", "1", 0, tmp_path)
    mine.parent.mkdir(parents=True)
    text = S.result_path("pb-4", "1", 0, S.RESULTS).read_text()
    mine.write_text(text[:500] if damage == "truncated" else text.replace('"success": 0.', '"success": 7.', 1))
    with pytest.raises(ValueError) as info:
        S.variant_findings("pb-4", "1", tmp_path)
    assert str(mine) in str(info.value)


# --- 5. checkpoints validated at load -------------------------------------------------------


def _damage(contents, how):
    w = contents["weights"]
    name = sorted(w)[0]
    if how == "nan weight":
        w[name][0, 0] = float("nan")
        return name
    if how == "inf weight":
        w[name][0, 0] = float("inf")
        return name
    if how == "nan concept vector":
        contents["concept_vectors"][0, 0] = float("nan")
        return "concept_vectors"
    if how == "complex weight":
        w[name] = w[name].to(torch.complex64)
        return name
    if how == "integer weight":
        w[name] = w[name].round().to(torch.int64)
        return name
    if how == "rows do not match the labels":
        contents["concept_vectors"] = torch.zeros(2, contents["concept_vectors"].shape[1])
        return "concept_vectors"
    if how == "n_h as text":
        contents["metadata"]["model_config"]["n_h"] = "20"
        return "n_h"
    raise ValueError(how)


@pytest.mark.parametrize(
    "how",
    [
        "nan weight",
        "inf weight",
        "nan concept vector",
        "complex weight",
        "integer weight",
        "rows do not match the labels",
        "n_h as text",
    ],
)
def test_5_damaged_checkpoints_are_refused_naming_the_file_and_field(folder, how):
    ckpt = folder / f"{NAME}.pt"
    contents = torch.load(ckpt, weights_only=True)
    field = _damage(contents, how)
    torch.save(contents, ckpt)
    with pytest.raises(ValueError) as info:
        load_checkpoint(ckpt)
    assert str(ckpt) in str(info.value) and field in str(info.value), str(info.value)


def test_5_evaluate_names_the_nan_not_the_recognition(folder, capsys):
    ckpt = folder / f"{NAME}.pt"
    contents = torch.load(ckpt, weights_only=True)
    _damage(contents, "nan weight")
    torch.save(contents, ckpt)
    rc, _, err = run(capsys, "evaluate", "--checkpoint", ckpt, "--scenes", 1)
    assert rc == 2 and str(ckpt) in err and "non-finite" in err and "diverged" not in err, err


# --- 6. workers die with their parent -------------------------------------------------------


def _children(pid: int, marker: bytes | None = b"spawn_main") -> list[int]:
    """Child processes of pid (those whose command line holds `marker`; None: every child)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid and (marker is None or marker in cmdline):
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _workers_die_with_their_parent(code: str, marker: bytes | None, start_s: float, running_s: float) -> None:
    """Run `code` in a child Python, wait (up to start_s) for its two worker processes, let them
    work for running_s, kill the child with SIGKILL, and assert the workers end within 10 s."""
    parent = subprocess.Popen(
        [sys.executable, "-c", code], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    workers = []
    try:
        deadline = time.monotonic() + start_s
        while len(workers) < 2 and time.monotonic() < deadline and parent.poll() is None:
            time.sleep(0.2)
            workers = _children(parent.pid, marker)
        assert len(workers) == 2, "the two workers did not start"
        time.sleep(running_s)
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [w for w in workers if _alive(w)], "workers outlived their parent"
    finally:
        if parent.poll() is None:
            parent.kill()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_6_workers_of_reproduce_jobs_die_with_their_parent(tmp_path):
    code = (
        f"from snnpb.reproduction import reproduce; reproduce(['1'], ['hue-linear'], [0, 1], {str(tmp_path)!r}, jobs=2, "
        f"iterations=10**7, progress=False, scenes=1)"
    )
    _workers_die_with_their_parent(code, b"spawn_main", start_s=60, running_s=3)  # past their start-up: training


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_6_forked_episode_workers_die_with_their_parent():
    # the imitation test's own worker processes (jobs=2, forked) end with the process that forked them
    code = (
        "from snnpb.imitation import ImitationConfig, imitation_test, teacher_policy_for; "
        "imitation_test(teacher_policy_for, ImitationConfig(scenes=20000), jobs=2)"
    )
    _workers_die_with_their_parent(code, None, start_s=120, running_s=1)


# --- 7. what-it-takes --out, reproduce --scenes ---------------------------------------------


def test_7_what_it_takes_writes_only_into_out(tmp_path, capsys):
    shipped = S.result_path("recognition-30", "1", 0, S.RESULTS)
    before = digest(shipped)
    out = tmp_path / "wit"
    rc, _, err = run(
        capsys,
        "what-it-takes",
        "--variants",
        "recognition-30",
        "--blocks",
        1,
        "--seeds",
        0,
        "--scenes",
        1,
        "--out",
        out,
    )
    assert rc == 0, err
    payload = json.loads(S.result_path("recognition-30", "1", 0, out).read_text())
    assert payload["scenes"] == 1 and payload["recognition_config"]["iterations"] == 30 and len(payload["cells"]) == 36
    assert digest(shipped) == before


def test_7_reproduce_has_scenes(folder, capsys):
    common = ["reproduce", "--blocks", 1, "--setups", "hue-linear", "--seeds", 0, "--iterations", 2, "--out", folder]
    rc, out, err = run(capsys, *common, "--scenes", 1)
    assert rc == 0 and "1 of 1 networks already done" in out, err
    rc, _, err = run(capsys, *common, "--scenes", 2)
    assert rc == 2 and "scenes 1 (asked for now: 2)" in err, err


# --- 8. the smaller ones --------------------------------------------------------------------


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_8_outputs_get_the_umask_mode(tmp_path, umask):
    old = os.umask(umask)
    try:
        with atomic_open(tmp_path / "a.json", "w") as f:
            f.write("{}")
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o666 & ~umask


def test_8_disk_full_names_the_file_and_keeps_the_old_one(folder, capsys, monkeypatch):
    summary = folder / "SUMMARY.md"
    before = summary.read_text()

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    rc, _, err = run(capsys, "summary", "--out", folder)
    assert rc == 2 and str(summary) in err and "No space left" in err, err
    assert summary.read_text() == before and not list(folder.glob(".*.tmp"))


def test_8_a_write_killed_midway_leaves_the_old_file_and_its_temp_is_removed_next_run(folder):
    result = folder / f"{NAME}.json"
    before = result.read_bytes()
    code = (
        f"import os, signal\nfrom snnpb.atomic import atomic_open\n"
        f"with atomic_open({str(result)!r}, 'w') as f:\n    f.write('{{\"cells\": ')\n    f.flush()\n    os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=ENV)
    assert proc.returncode == -signal.SIGKILL
    assert len(list(folder.glob(f".{result.name}.*.tmp"))) == 1 and result.read_bytes() == before
    assert reproduce(folder=folder, **TINY) == []
    assert not list(folder.glob(".*.tmp")), "the orphaned temporary file is removed"
    assert result.read_bytes() == before


def test_8_scene_figure_prints_the_file_it_wrote(tmp_path, capsys):
    rc, out, err = run(capsys, "scene-figure", "--out", tmp_path / "fig")
    assert rc == 0, err
    assert (tmp_path / "fig.png").is_file() and out.strip() == f"-> {tmp_path / 'fig.png'}"


@pytest.mark.parametrize(
    "argv",
    [
        ["data", "--block", "1", "--seed", "-1"],
        ["train", "--block", "1", "--seed", str(2**70)],
        ["reproduce", "--seeds", "0", "-3"],
    ],
)
def test_8_bad_seeds_name_the_option(tmp_path, capsys, monkeypatch, argv):
    _patch_work(monkeypatch)
    rc, _, err = run(
        capsys, *argv, "--out", tmp_path / ("x.npz" if argv[0] == "data" else "x.pt" if argv[0] == "train" else "r")
    )
    assert rc == 2 and ("--seed" in err) and "Traceback" not in err, err


def _assets():
    try:
        from snnpb.book import assets
    except ImportError:  # before the book's helpers moved into snnpb.book
        from snnpb import assets
    return assets


@pytest.fixture
def vendor(tmp_path):
    assets = _assets()
    return assets, Path(shutil.copytree(assets.VENDOR, tmp_path / "vendor", symlinks=True))


def test_8_a_corrupt_manifest_is_a_problem_not_a_traceback(vendor):
    assets, folder = vendor
    (folder / assets.MANIFEST).write_text('{"packages": [')
    problems = assets.check(folder)
    assert len(problems) == 1 and assets.MANIFEST in problems[0] and "JSON" in problems[0]
    assert assets.main(["check", "--vendor", str(folder)]) == 1


def test_8_a_vendored_file_replaced_by_a_link_fails_the_check(vendor, tmp_path):
    assets, folder = vendor
    victim = sorted(p for p in folder.rglob("*.js") if p.is_file())[0]
    elsewhere = tmp_path / "elsewhere.js"
    shutil.copy(victim, elsewhere)  # same bytes, same sha256
    victim.unlink()
    victim.symlink_to(elsewhere)
    problems = assets.check(folder)
    assert any(str(victim) in p and "link" in p for p in problems), problems
