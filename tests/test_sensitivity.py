"""The "what it takes" grid (snnpb.sensitivity): variants, findings, result reading."""

import json
from pathlib import Path

import numpy as np
import pytest

from snnpb import sensitivity as S
from snnpb.interactions import ALL_INTERACTIONS


def table_with(cells: dict) -> np.ndarray:
    """(6, 6) zeros with the given {(row, column): value}."""
    t = np.zeros((6, 6))
    for (r, c), v in cells.items():
        t[r, c] = v
    return t


def test_block1_findings_pick_the_cyan_offsets():
    # rows: moveto, -30, -18, +0, +18, +30; cyan is column 1
    t = table_with({(1, 1): 0.1, (5, 1): 0.3, (2, 1): 0.5, (4, 1): 0.7, (3, 1): 0.9, (2, 2): 1.0})
    f = S.findings(t, "1")
    assert f["cyan +-30"] == pytest.approx(20.0)
    assert f["cyan +-18"] == pytest.approx(60.0)
    assert f["trained"] == pytest.approx(90.0)


def test_block2_and_block3_findings():
    t = table_with({(0, 1): 1.0, (0, 0): 0.2, (0, 2): 0.4, (3, 1): 0.8})
    f2 = S.findings(t, "2")
    assert f2["moveto others"] == pytest.approx(100 * 0.6 / 5)
    assert f2["trained"] == 100.0 and f2["orient+0 cyan"] == pytest.approx(80.0)
    f3 = S.findings(t, "3")  # untrained moveto: columns 1-5 = 1.0, 0.4, 0, 0, 0
    assert f3["moveto untrained mean"] == pytest.approx(28.0)
    assert f3["moveto untrained worst"] == 0.0
    with pytest.raises(ValueError, match="no findings"):
        S.findings(t, "4-hard")


def test_block4_findings_read_the_untrained_cells():
    from snnpb.interactions import trained_mask

    trained = trained_mask("4")
    t = np.where(trained, 1.0, 0.6)
    t[~trained] = np.linspace(0.3, 0.9, int((~trained).sum()))
    f4 = S.findings(t, "4")
    assert f4["trained mean"] == pytest.approx(100.0)
    assert f4["untrained worst"] == pytest.approx(30.0)
    assert f4["untrained mean"] == pytest.approx(60.0)


def test_paper_findings_match_the_paper_table():
    assert S.paper_findings("1") == pytest.approx({"cyan +-18": 50.5, "cyan +-30": 10.5, "trained": 89.0})
    assert S.paper_findings("3")["moveto untrained worst"] == pytest.approx(81.0)


def test_variants_change_what_they_say():
    assert S.variant("no-corridor").settings().calibration.corridor == 0.0
    assert S.variant("retina-angular").settings().retina.coverage == "angular"
    assert S.variant("area-ahead").settings().calibration.area_near == 0.0
    shipped = S.SHIPPED.settings()
    assert shipped.calibration.corridor == 40.0 and shipped.retina.coverage == "area"
    assert not S.variant("recognition-30").retrains and S.variant("pb-4").retrains
    assert len({v.name for v in S.VARIANTS}) == len(S.VARIANTS)
    with pytest.raises(ValueError, match="unknown variant"):
        S.variant("shipped")  # read from snnpb/pretrained, never run


def _write_result(folder, variant, block, seed, success=None, diverged=False, test_offset=0, test_seed=None):
    payload = {
        "variant": variant,
        "block": block,
        "train_seed": seed,
        "seed": seed + test_offset if test_seed is None else test_seed,
    }
    if diverged:
        payload["diverged"] = "training diverged at iteration 3"
    else:
        payload["cells"] = {it.label: {"success": success} for it in ALL_INTERACTIONS}
    path = S.result_path(variant, block, seed, folder, test_offset)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload))


def test_variant_findings_summarise_seeds_and_count_divergence(tmp_path):
    _write_result(tmp_path, "pb-4", "1", 0, success=0.2)
    _write_result(tmp_path, "pb-4", "1", 1, success=0.6)
    _write_result(tmp_path, "alpha-4", "1", 0, diverged=True)
    f = S.variant_findings("pb-4", "1", tmp_path)
    assert f["seeds"] == 2 and f["diverged"] == 0
    assert f["cyan +-30"] == pytest.approx((40.0, 20.0, 60.0))
    g = S.variant_findings("alpha-4", "1", tmp_path)
    assert g["diverged"] == 1 and np.isnan(g["cyan +-30"][0])
    assert S.variant_findings("h-10", "1", tmp_path) is None
    rows = S.grid_rows([S.variant("pb-4"), S.variant("h-10")], blocks=("1",), folder=tmp_path)
    assert rows[0]["block1"]["seeds"] == 2 and rows[1]["block1"] is None


def test_a_second_test_seed_is_read_apart_from_the_first(tmp_path):
    _write_result(tmp_path, "tanh-pb", "1", 0, success=0.2)
    _write_result(tmp_path, "tanh-pb", "1", 0, success=0.6, test_offset=100)
    _write_result(tmp_path, "tanh-pb", "1", 1, success=0.4, test_offset=7)  # another offset: not the second test seed
    assert S.result_path("tanh-pb", "1", 0, tmp_path, 100).name == "block1-seed0-test100.json"
    first, second = S.load_variant("tanh-pb", "1", tmp_path), S.load_variant("tanh-pb", "1", tmp_path, test_offset=100)
    assert sorted(first) == [0] and sorted(second) == [0]
    assert first[0].mean() == pytest.approx(0.2) and second[0].mean() == pytest.approx(0.6)
    assert S.variant_findings("tanh-pb", "1", tmp_path, test_offset=100)["cyan +-30"][0] == pytest.approx(60.0)
    _write_result(tmp_path, "tanh-pb", "1", 0, success=0.6, test_offset=100, test_seed=3)  # tested on another seed
    with pytest.raises(ValueError, match="test seed 3"):
        S.load_variant("tanh-pb", "1", tmp_path, test_offset=100)
    item = S.grid_item(S.variant("tanh-pb"), "1", 2, 280, tmp_path, test_offset=100)
    assert item.spec["test_seed"] == 102 and item.result.path.name == "block1-seed2-test102.json"
    assert (
        item.checkpoint.path == S.grid_item(S.variant("tanh-pb"), "1", 2, 280, tmp_path).checkpoint.path
    )  # one network
    assert "--test-seed-offset 100" in item.spec["command"]


def test_shipped_networks_second_test_seed_is_their_converged_budget_run():
    first, second = S.load_variant("shipped", "1"), S.load_variant("shipped", "1", test_offset=100)
    assert sorted(second) == sorted(first) and len(first) >= 3
    assert not np.array_equal(first[0], second[0])  # other examples and scenes
    with pytest.raises(ValueError, match=r"K \+ 100 only"):
        S.load_variant("shipped", "1", test_offset=5)


def test_shipped_findings_come_from_the_pretrained_tables():
    f = S.variant_findings("shipped", "1")
    assert f["seeds"] == 10
    lo, hi = f["trained"][1], f["trained"][2]
    assert 0 <= lo <= f["trained"][0] <= hi <= 100


def test_grid_table_marks_missing_and_diverged(tmp_path):
    from snnpb.book.figures_explore import grid_table

    _write_result(tmp_path, "pb-4", "1", 0, success=0.25)
    _write_result(tmp_path, "alpha-4", "1", 0, diverged=True)
    rows = S.grid_rows(
        [S.variant("pb-4"), S.variant("alpha-4"), S.variant("h-10")], blocks=("1", "2", "3"), folder=tmp_path
    )
    table = grid_table(rows).rows
    assert table[0][0] == "pb-4" and table[0][1] == "25 (25-25)" and table[0][-1] == "-"
    assert "diverged" in table[1] and table[2][1:] == ["-"] * 5
    assert table[-1][1:] == ["50", "10", "18", "85", "81"]  # the paper's row


def test_the_hard_block_is_trained_not_read_from_pretrained():
    assert S.HARD.retrains and not S.HARD.train and not S.HARD.model


def test_variant_mean_skips_diverged_seeds(tmp_path):
    _write_result(tmp_path, "alpha-4", "2", 0, success=0.5)
    _write_result(tmp_path, "alpha-4", "2", 1, diverged=True)
    assert np.allclose(S.variant_mean("alpha-4", "2", tmp_path), 0.5)
    assert S.variant_mean("alpha-4", "3", tmp_path) is None


def test_the_shipped_grid_is_read_from_the_package_and_new_runs_write_elsewhere():
    import inspect

    import snnpb

    assert S.RESULTS.is_relative_to(Path(snnpb.__file__).parent) and S.result_path("pb-4", "1", 0).is_file()
    assert not S.DEFAULT_OUT.is_absolute(), "new runs write into the working directory"
    for run in (S.run_grid, S.run_hard):
        assert inspect.signature(run).parameters["folder"].default == S.DEFAULT_OUT


NOT_SHIPPED_YET = set()  # variants declared without shipped results (none now)


def shipped_variants():
    assert {v.name for v in S.VARIANTS if not (S.RESULTS / v.name).is_dir()} == NOT_SHIPPED_YET
    return [v for v in S.VARIANTS if v.name not in NOT_SHIPPED_YET and v.name not in S.STRUCTURAL]


def test_every_shipped_structural_result_counts_as_done_at_both_test_seeds():
    """The structural readings (page 15.7) ship seeds 0-2 at 280 scenes, each network at test seeds
    K and K + 100, on the blocks of STRUCTURAL_BLOCKS: a resumed run with their settings would redo nothing."""
    assert set(S.STRUCTURAL_BLOCKS) == set(S.STRUCTURAL)
    for name in S.STRUCTURAL:
        v = S.variant(name)
        for b in S.STRUCTURAL_BLOCKS[name]:
            for k in S.STRUCTURAL_SEEDS:
                for offset in (0, 100):
                    done = S.status(v, b, k, S.STRUCTURAL_SCENES, S.RESULTS, test_offset=offset)
                    assert done == (True, [], []), (name, b, k, offset)
    done, _, stale = S.status(S.variant("tanh-pb"), "1", 0, 140, S.RESULTS)
    assert not done and "scenes 280 (asked for now: 140)" in stale[0]


def test_every_shipped_grid_result_counts_as_done_with_its_own_settings():
    """A resumed run over the shipped folder with the shipped settings would redo nothing."""
    items = [(v, b, k, S.GRID_SCENES) for v in shipped_variants() for b in S.GRID_BLOCKS for k in S.GRID_SEEDS]
    items += [(S.HARD, "4-hard", k, S.HARD_SCENES) for k in S.HARD_SEEDS]
    for v, b, k, scenes in items:
        assert S.status(v, b, k, scenes, S.RESULTS) == (True, [], []), (v.name, b, k)
    done, _, stale = S.status(S.variant("pb-4"), "1", 0, 2, S.RESULTS)
    assert not done and "scenes 140 (asked for now: 2)" in stale[0]


def test_grid_results_from_the_shipped_networks_record_which_and_go_stale_when_it_changes(tmp_path, monkeypatch):
    """The variants that only change recognition evaluate the shipped networks: each result records
    the SHA-256 of the one it was made from, and a result from another network is not done."""
    import hashlib
    import shutil

    reusing = [v for v in shipped_variants() if not v.retrains]
    assert [v.name for v in reusing] == ["recognition-30", "recognition-100"]
    for v in reusing:
        for b in S.GRID_BLOCKS:
            for k in S.GRID_SEEDS:
                payload = json.loads(S.result_path(v.name, b, k, S.RESULTS).read_text())
                shipped = S.PRETRAINED / f"{S.network_name(b, S.SETUP, k)}.pt"
                assert payload.get("checkpoint_sha256") == hashlib.sha256(shipped.read_bytes()).hexdigest(), (
                    v.name,
                    b,
                    k,
                )
    v = S.variant("recognition-30")
    nets = tmp_path / "nets"
    nets.mkdir()
    shutil.copy(S.PRETRAINED / f"{S.network_name('1', S.SETUP, 1)}.pt", nets / f"{S.network_name('1', S.SETUP, 0)}.pt")
    monkeypatch.setattr(S, "PRETRAINED", nets)  # the shipped block 1 seed 0 trained again (here: seed 1's network)
    done, _, stale = S.status(v, "1", 0, S.GRID_SCENES, S.RESULTS)
    assert not done and "checkpoint_sha256" in stale[0], stale
