"""The command line: errors are one line on stderr with exit code 2; `data` writes a dataset;
--recognition-iterations is recorded and compared on resume; `recognition-budget` writes its results.

The commands run as real subprocesses (`python -m snnpb ...`), so a traceback would show. A
Python start that imports the kit takes a few seconds, so the four runs start together."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from snnpb.__main__ import main
from snnpb.data import Dataset, generate_dataset
from snnpb.interactions import block

ROOT = Path(__file__).resolve().parent.parent
BLOCKER_TEXT = "I am a file, not a folder\n"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    blocker = tmp / "a-file"
    blocker.write_text(BLOCKER_TEXT)
    paths = SimpleNamespace(
        tmp=tmp, blocker=blocker, bad_out=tmp / "bad.npz", unwritable=blocker / "d.npz", good=tmp / "sub" / "block1.npz"
    )
    commands = {
        "bad_block": ["data", "--block", "9", "--out", str(paths.bad_out)],
        "no_scenes": ["teacher-check", "--scenes", "0"],
        "unwritable": ["data", "--block", "1", "--out", str(paths.unwritable)],
        "good": ["data", "--block", "1", "--seed", "0", "--out", str(paths.good)],
    }
    procs = {
        k: subprocess.Popen(
            [sys.executable, "-m", "snnpb", *a], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for k, a in commands.items()
    }
    done = {}
    for k, p in procs.items():
        out, err = p.communicate(timeout=180)
        done[k] = SimpleNamespace(returncode=p.returncode, stdout=out, stderr=err)
    return done, paths


def assert_one_line_error(proc, *words):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("python -m snnpb") and "error:" in lines[0]
    for w in words:
        assert w in lines[0]


def test_bad_block(runs):
    done, paths = runs
    assert_one_line_error(done["bad_block"], "--block", "'9'", "4-hard")
    assert not paths.bad_out.exists()


def test_teacher_check_with_no_scenes(runs):
    done, _ = runs
    assert_one_line_error(done["no_scenes"], "--scenes", "positive")


def test_data_to_an_unwritable_path(runs):
    done, paths = runs
    proc = done["unwritable"]
    assert_one_line_error(proc, str(paths.unwritable))
    assert "teacher episodes" not in proc.stderr  # refused before any episode ran
    assert paths.blocker.read_text() == BLOCKER_TEXT


def test_data_writes_a_loadable_dataset(runs):
    done, paths = runs
    proc, out = done["good"], paths.good
    assert proc.returncode == 0, proc.stderr
    assert str(out) in proc.stdout and "120 sequences" in proc.stdout
    data = Dataset.load(out, expect={"seed": 0, "interactions": ["orientto-cyan+0"], "block": "1"})
    assert len(data.sequence_length) == 120
    assert data.metadata["command"].startswith("python -m snnpb data --block 1 --seed 0")
    assert [p.name for p in out.parent.iterdir()] == [out.name]  # no temporary files left behind
    same = generate_dataset(block("1"), seed=0)  # the command does what the function does
    for name in ("fraction", "hue", "speeds", "pose", "sequence_length", "sequence_dummy"):
        assert np.array_equal(getattr(data, name), getattr(same, name)), name


@pytest.mark.parametrize(
    "args", [(), ("fly",), ("data", "--block", "1"), ("data", "--block", "1", "--out", "x.npz", "--jobs", "two")]
)
def test_other_usage_errors(args, capsys):
    """In-process (a subprocess costs seconds): argparse's usage errors are one line too."""
    with pytest.raises(SystemExit) as info:
        main(list(args))
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("python -m snnpb") and "error:" in err


def test_errors_in_process_return_2(tmp_path, capsys):
    blocker = tmp_path / "f"
    blocker.write_text("x")
    assert main(["data", "--block", "1", "--out", str(blocker / "d.npz")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--out" in err and "is a file, not a folder" in err


def test_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    out = capsys.readouterr().out
    assert info.value.code == 0 and "data" in out and "teacher-check" in out and "examples:" in out


def test_every_option_has_help_and_every_command_an_example():
    import argparse

    from snnpb.__main__ import _parser

    commands = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert len(commands) >= 9
    for name, parser in commands.items():
        text = parser.format_help()
        assert f"python -m snnpb {name} " in text.split("example", 1)[1], name  # an example, after the options
        for action in parser._actions:
            assert action.help, f"{name} {action.option_strings}: no help"
            if action.default not in (None, False, argparse.SUPPRESS) and not action.required:
                assert "default" in parser._get_formatter()._get_help_string(action), (name, action.dest)


def test_a_result_file_as_checkpoint_is_one_clear_line(tmp_path, capsys):
    result = tmp_path / "block1-hue-linear-seed0.json"
    result.write_text('{"cells": {}}')
    assert main(["evaluate", "--checkpoint", str(result)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not a checkpoint" in err and "Weights only" not in err


# --- recognition budgets: --recognition-iterations, recognition-budget ---------------------------


@pytest.fixture(scope="module")
def budget_folder(tmp_path_factory):
    """A results folder of one tiny network evaluated with recognition stopped after 5 iterations."""
    folder = tmp_path_factory.mktemp("budget")
    assert (
        main(
            [
                "reproduce",
                "--blocks",
                "1",
                "--setups",
                "hue-linear",
                "--seeds",
                "0",
                "--iterations",
                "2",
                "--scenes",
                "1",
                "--recognition-iterations",
                "5",
                "--out",
                str(folder),
            ]
        )
        == 0
    )
    return folder


def test_reproduce_records_the_recognition_budget(budget_folder):
    payload = json.loads((budget_folder / "block1-hue-linear-seed0.json").read_text())
    assert payload["recognition_budget"] is True and payload["recognition_config"]["iterations"] == 5
    assert "--recognition-iterations 5" in payload["command"] and "5 iterations" in payload["recognition_method"]


@pytest.mark.parametrize(
    "argv, words",
    [([], "recognition_budget True (asked for now: False)"), (["--recognition-iterations", "6"], "'iterations': 5")],
)
def test_resume_compares_the_recognition(budget_folder, argv, words, capsys):
    """The converged default, or another budget, over results made with 5 iterations stops naming the file."""
    common = [
        "reproduce",
        "--blocks",
        "1",
        "--setups",
        "hue-linear",
        "--seeds",
        "0",
        "--iterations",
        "2",
        "--scenes",
        "1",
        "--out",
        str(budget_folder),
    ]
    assert (
        main([*common, "--recognition-iterations", "5"]) == 0
        and "1 of 1 networks already done" in capsys.readouterr().out
    )
    assert main([*common, *argv]) == 2
    err = capsys.readouterr().err
    assert "block1-hue-linear-seed0.json" in err and words in err, err


def test_evaluate_with_a_recognition_budget_says_so(budget_folder, tmp_path, capsys):
    ckpt = budget_folder / "block1-hue-linear-seed0.pt"
    out = {}
    for n in (None, 3):
        path = tmp_path / f"{n}.json"
        assert (
            main(
                ["evaluate", "--checkpoint", str(ckpt), "--scenes", "1", "--json", str(path)]
                + ([] if n is None else ["--recognition-iterations", str(n)])
            )
            == 0
        )
        out[n] = json.loads(path.read_text())
    printed = capsys.readouterr().out
    assert "converged recognition" in printed and "recognition stopped after 3 iterations" in printed
    assert out[None]["recognition_budget"] is False and out[None]["recognition_config"]["iterations"] == 10_000
    assert out[3]["recognition_budget"] is True and out[3]["recognition_config"]["iterations"] == 3
    assert "--recognition-iterations 3" in out[3]["command"]
    assert out[3]["concept_vectors"] != out[None]["concept_vectors"], "three iterations stop short of the optimum"
    assert out[3]["checkpoint_sha256"] == hashlib.sha256(ckpt.read_bytes()).hexdigest()  # which network it was


def test_what_it_takes_with_a_recognition_budget(tmp_path, capsys):
    from snnpb import sensitivity as S

    assert (
        main(["what-it-takes", "--variants", "recognition-30", "--recognition-iterations", "5", "--out", str(tmp_path)])
        == 2
    )
    assert "recognition-30 set their own recognition iterations" in capsys.readouterr().err
    assert not any(v.recognition for v in S.variants_for(None, 5)) and S.variants_for(None) == list(S.VARIANTS)
    # a shipped (converged) grid result is finished work of other settings for a budget run
    v = S.variant("pb-4")
    mine = S.result_path(v.name, "1", 0, tmp_path)
    mine.parent.mkdir(parents=True)
    mine.write_bytes(S.result_path(v.name, "1", 0, S.RESULTS).read_bytes())
    assert S.status(v, "1", 0, S.GRID_SCENES, tmp_path) == (True, [], [])
    done, _, stale = S.status(v, "1", 0, S.GRID_SCENES, tmp_path, recognition_iterations=5)
    assert not done and "recognition_budget False (asked for now: True)" in stale[0]


def test_recognition_budget_command(tmp_path, capsys):
    argv = [
        "recognition-budget",
        "--blocks",
        "1",
        "--seeds",
        "0",
        "--budgets",
        "10",
        "--scenes",
        "1",
        "--jobs",
        "1",
        "--out",
        str(tmp_path / "rb"),
    ]
    assert main(argv) == 0
    path = tmp_path / "rb" / "block1-hue-linear-seed0" / "n10.json"
    payload = json.loads(path.read_text())
    assert (
        payload["recognition_iterations"] == 10
        and payload["scenes"] == 1
        and payload["recognition_config"]["iterations"] == 10
    )
    assert len(payload["cells"]) == 36 and "1 result(s) written" in capsys.readouterr().out
    stamp = path.stat().st_mtime_ns
    assert main(argv) == 0 and path.stat().st_mtime_ns == stamp and "0 result(s) written" in capsys.readouterr().out
    (tmp_path / "afile").write_text("x")
    assert main([*argv[:-1], str(tmp_path / "afile")]) == 2 and "not a folder" in capsys.readouterr().err
