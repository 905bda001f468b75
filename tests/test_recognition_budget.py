"""The recognition budget: the declared criteria, the score that picks N, and resumable results."""

import json

import numpy as np
import pytest

from snnpb import recognition_budget as rb
from snnpb.interactions import ALL_INTERACTIONS, COLOURS, ROW_NAMES, trained_mask

CYAN = COLOURS.index("cyan")
ROW = {name: r for r, name in enumerate(ROW_NAMES)}


def _table(fill: float, **cells) -> np.ndarray:
    t = np.full((6, 6), fill)
    for (row, col), v in cells.items():
        t[row, col] = v
    return t


def test_finding_metrics_read_the_cells_the_findings_name():
    t = _table(0.0)
    t[ROW["orient+0"], CYAN] = 0.9
    t[ROW["orient-30"], CYAN], t[ROW["orient+30"], CYAN] = 0.2, 0.4
    t[ROW["moveto"]] = 0.06
    m = rb.finding_metrics(t, "1")
    assert m["trained"] == pytest.approx(90)
    assert m["cyan +-30"] == pytest.approx(30)
    assert m["moveto"] == pytest.approx(6)
    t2 = _table(0.0)
    t2[ROW["moveto"]] = [0.5, 1.0, 0.3, 0.3, 0.3, 0.1]
    assert rb.finding_metrics(t2, "2")["moveto others"] == pytest.approx(30)
    assert rb.finding_metrics(t2, "2")["trained"] == pytest.approx(100)
    t3 = _table(0.0)
    t3[ROW["moveto"]] = [1.0, 0.8, 0.8, 0.8, 0.8, 0.8]
    assert rb.finding_metrics(t3, "3")["moveto untrained"] == pytest.approx(80)
    t4 = np.where(trained_mask("4"), 1.0, 0.5)
    assert rb.finding_metrics(t4, "4")["untrained"] == pytest.approx(50)


def test_criteria_thresholds_are_inclusive_and_one_sided():
    at_least = rb.Criterion("x", "4", "untrained", at_least=80)
    at_most = rb.Criterion("y", "1", "moveto", at_most=5)
    assert at_least.met(80) and not at_least.met(79.9)
    assert at_most.met(5) and not at_most.met(5.1)
    assert len(rb.CRITERIA) == 7 and {c.block for c in rb.CRITERIA} == {"1", "2", "3", "4"}


def _paper_like(block: str, good: bool) -> np.ndarray:
    """A table meeting every criterion of its block (good) or failing all of them."""
    t = np.where(trained_mask(block), 1.0 if good else 0.0, 0.0 if good else 1.0)
    if block == "3" or block == "4":
        t = np.where(trained_mask(block), 1.0, 0.9 if good else 0.1)
    return t


def _tables(good_at: dict) -> dict:
    """{(block, setup, N): {seed: table}} where block b meets its criteria at the N in good_at[b]."""
    out = {}
    for n in rb.BUDGETS:
        for b in "1234":
            out[(b, "hue-linear", n)] = {s: _paper_like(b, n in good_at[b]) for s in (0, 1, 2)}
    return out


def test_choose_prefers_most_criteria_then_larger_n():
    every = set(rb.BUDGETS)
    tables = _tables({"1": {30}, "2": every, "3": every, "4": every})
    assert rb.choose(tables)["iterations"] == 30
    tables = _tables({"1": every, "2": every, "3": every, "4": every})
    choice = rb.choose(tables)
    assert choice["iterations"] == max(rb.BUDGETS) and "every finding met" in choice["why"]


def test_choose_names_what_is_not_met():
    none = set()
    every = set(rb.BUDGETS)
    choice = rb.choose(_tables({"1": every, "2": none, "3": every, "4": every}))
    assert "Block 2" in choice["why"] and choice["score"]["criteria_met"] < 7


def test_choose_refuses_an_incomplete_sweep():
    with pytest.raises(ValueError, match="recognition-budget"):
        rb.choose({("1", "hue-linear", 10): {0: np.zeros((6, 6))}})


def _result(settings: dict, value=0.5) -> dict:
    return {**settings, "cells": {it.label: {"success": value} for it in ALL_INTERACTIONS}}


def _is_done(folder, settings: dict) -> bool:
    """Whether a resumed budget sweep in `folder` takes the result of its item with `settings` as
    done (the budget's declaration, `rb.budget_item`, planned by `sweep.plan`); StaleResults, a
    ValueError naming the file and the mismatch, where it was made with other settings."""
    from snnpb import sweep

    n, scenes, sha = settings["recognition_iterations"], settings["scenes"], settings["checkpoint_sha256"]
    item = rb.budget_item(folder, folder, "1", "hue-linear", 0, n, scenes, sha)
    assert item.result.settings == settings
    action, notes, stale = sweep.plan(item)
    print(*notes, sep="\n")
    sweep.refuse_stale(stale, folder)
    return action == "done"


def test_a_result_counts_as_done_only_with_the_same_settings_and_valid_cells(tmp_path, capsys):
    settings = rb._settings("block1-hue-linear-seed0", 30, 100, 280, "ab" * 32)
    path = rb.result_path(tmp_path, "block1-hue-linear-seed0", 30)
    path.parent.mkdir()
    path.write_text(json.dumps(_result(settings)))
    assert _is_done(tmp_path, settings)
    with pytest.raises(ValueError, match=r"n30.json: scenes 280 \(asked for now: 140\)"):
        _is_done(tmp_path, rb._settings("block1-hue-linear-seed0", 30, 100, 140, "ab" * 32))
    path.rename(path.with_name("n100.json"))
    with pytest.raises(ValueError, match=r"recognition_iterations 30 \(asked for now: 100\)"):
        _is_done(tmp_path, rb._settings("block1-hue-linear-seed0", 100, 100, 280, "ab" * 32))
    path.with_name("n100.json").rename(path)
    with pytest.raises(
        ValueError, match=r"checkpoint_sha256 'abab.*' \(asked for now: 'cdcd"
    ):  # the network was trained again
        _is_done(tmp_path, rb._settings("block1-hue-linear-seed0", 30, 100, 280, "cd" * 32))
    older = {k: v for k, v in _result(settings).items() if k != "checkpoint_sha256"} | {"format_version": 1}
    path.write_text(json.dumps(older))
    with pytest.raises(ValueError, match=r"format_version 1 \(asked for now: 2\).*no checkpoint_sha256"):
        _is_done(tmp_path, settings)
    path.write_text(json.dumps(_result(settings, value=1.5)))
    assert not _is_done(tmp_path, settings)  # out of range
    path.write_text(json.dumps(_result(settings))[:-20])
    assert not _is_done(tmp_path, settings)  # truncated
    assert "evaluating again" in capsys.readouterr().out
    path.unlink()
    assert not _is_done(tmp_path, settings)


def test_run_budget_writes_resumable_results(tmp_path):
    written = rb.run_budget(blocks=("1",), seeds=(0,), budgets=(10,), folder=tmp_path, scenes=2, jobs=1)
    assert [p.name for p in written] == ["n10.json"]
    payload = json.loads(written[0].read_text())
    assert payload["recognition_iterations"] == 10 and payload["eval_seed"] == rb.EVAL_SEED_OFFSET
    assert payload["recognition_config"]["iterations"] == 10 and "stopped after 10 iterations" in payload["recognition"]
    assert payload["recognition_budget"] is True  # not the converged recognition, as the file says
    assert rb.run_budget(blocks=("1",), seeds=(0,), budgets=(10,), folder=tmp_path, scenes=2, jobs=1) == []
    from snnpb.checkpoint import checkpoint_sha256
    from snnpb.reproduction import PRETRAINED

    assert payload["checkpoint_sha256"] == checkpoint_sha256(
        (PRETRAINED / "block1-hue-linear-seed0.pt").read_bytes()
    )  # the shipped network's


def test_budget_results_of_a_network_trained_again_are_not_taken_for_its_own(tmp_path):
    import shutil

    from snnpb.reproduction import PRETRAINED

    nets = tmp_path / "nets"
    nets.mkdir()
    shutil.copy(PRETRAINED / "block1-hue-linear-seed0.pt", nets)
    rb.run_budget(
        blocks=("1",), seeds=(0,), budgets=(10,), folder=tmp_path / "budget", scenes=1, jobs=1, pretrained=nets
    )
    shutil.copy(
        PRETRAINED / "block1-hue-linear-seed1.pt", nets / "block1-hue-linear-seed0.pt"
    )  # another network, same name
    with pytest.raises(ValueError, match=r"n10.json: checkpoint_sha256"):
        rb.run_budget(
            blocks=("1",), seeds=(0,), budgets=(10,), folder=tmp_path / "budget", scenes=1, jobs=1, pretrained=nets
        )


def test_every_shipped_budget_result_records_the_shipped_checkpoint_it_was_made_from():
    from snnpb.checkpoint import checkpoint_sha256
    from snnpb.reproduction import PRETRAINED

    files = sorted((PRETRAINED / "recognition-budget").glob("*/n*.json"))
    assert (
        len(files) == 4 * 3 * 3 * len(rb.BUDGETS) + 2 * 3 * 7
    )  # blocks x setups x seeds x budgets; Blocks 1-2's seeds 3-9 converged only
    digests = {}
    for f in files:
        name = f.parent.name
        digests.setdefault(name, checkpoint_sha256((PRETRAINED / f"{name}.pt").read_bytes()))
        payload = json.loads(f.read_text())
        assert payload.get("checkpoint_sha256") == digests[name], f
        assert payload["recognition_budget"] is (payload["recognition_iterations"] != rb.CONVERGED), f


def test_budget_figure_marks_met_and_unmet_points():
    import matplotlib

    matplotlib.use("Agg")
    from snnpb.book.figures_budget import budget_values, plot_budget_curves

    every = set(rb.BUDGETS)
    tables = _tables({"1": {30}, "2": every, "3": every, "4": every})
    values = budget_values(tables)
    b1_trained = values["Block 1 learns its one interaction"]
    assert b1_trained[rb.BUDGETS.index(30)] == pytest.approx(100) and b1_trained[0] == pytest.approx(0)
    fig = plot_budget_curves(tables)
    hollow = sum(
        1
        for ax in fig.axes
        for line in ax.lines
        if matplotlib.colors.to_rgba(line.get_markerfacecolor()) == (1.0, 1.0, 1.0, 1.0)
        for _ in line.get_xdata()
    )
    unmet = sum(not c.met(values[c.name][k]) for c in rb.CRITERIA for k in range(len(rb.BUDGETS)))
    assert hollow == unmet > 0
