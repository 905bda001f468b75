"""The table helpers and figures of the block chapters (snnpb.book.figures_tables), on made-up tables."""

import json

import matplotlib.pyplot as plt
import numpy as np
import pytest

from snnpb import reproduction
from snnpb.book import figures_tables
from snnpb.interactions import ALL_INTERACTIONS, trained_mask


def fake_results():
    rng = np.random.default_rng(0)
    return {
        ("1", "hue-linear"): {k: rng.uniform(0, 1, (6, 6)) for k in (0, 1, 2)},
        ("3", "rgb-linear"): {1: np.full((6, 6), 0.5), 0: np.full((6, 6), 0.3)},
    }


def test_seed_tables_mean_and_missing():
    results = fake_results()
    tables = reproduction.seed_tables(results, "3", "rgb-linear")
    assert tables.shape == (2, 6, 6) and tables[0, 0, 0] == 0.3  # seeds in ascending order
    assert np.allclose(reproduction.mean_table(results, 3, "rgb-linear"), 0.4)
    assert (
        reproduction.seed_tables(results, "4", "hue-linear") is None
        and reproduction.mean_table(results, "4", "hue-linear") is None
    )


def test_chance_and_above_chance():
    chance = {0: np.full((6, 6), 0.1), 1: np.full((6, 6), 0.2)}
    floor = reproduction.chance_mean(chance)
    assert np.allclose(floor, 0.15) and reproduction.chance_mean({}) is None
    success = np.full((6, 6), 0.2)
    success[0, 0] = 0.21
    above = figures_tables.above_chance(success, floor)
    assert above[0, 0] and not above[1, 1]  # 0.21 > 0.15 + 0.05, 0.2 is not
    assert figures_tables.above_chance(success, None) is None


def test_hue_distance_and_transfer_profile():
    assert (
        figures_tables.hue_distance_deg("cyan", "blue") == 60
        and figures_tables.hue_distance_deg("magenta", "orange") == 90
    )
    assert figures_tables.hue_distance_deg("cyan", "orange") == 150
    table = np.zeros((6, 6))
    table[3] = [0.5, 0.9, 0.3, 0.1, 0.2, 0.1]  # orient+0 row: blue, cyan, green, yellow, orange, magenta
    table[1:, 1] = [0.4, 0.6, 0.9, 0.8, 0.2]  # the cyan column, offsets -30 .. +30
    by_hue, by_offset = figures_tables.transfer_profile(table)
    assert by_hue == pytest.approx({0.0: 0.9, 60.0: 0.4, 120.0: 0.1, 150.0: 0.2})
    assert by_offset == pytest.approx({0.0: 0.9, 18.0: 0.7, 30.0: 0.3})
    by_hue, by_offset = figures_tables.transfer_profile(table, exclude=trained_mask(1))  # the trained cell left out
    assert 0.0 not in by_hue and 0.0 not in by_offset


def test_load_cell_metric(tmp_path):
    for seed in (0, 2):
        cells = {it.label: {"success": 0.5} for it in ALL_INTERACTIONS}
        cells["orientto-cyan-30"]["median_abs_bearing_error_deg"] = 3.0 + seed
        payload = {"cells": cells, "block": "4", "setup": "hue-linear", "train_seed": seed}
        (tmp_path / f"block4-hue-linear-seed{seed}.json").write_text(json.dumps(payload))
    out = reproduction.load_cell_metric("median_abs_bearing_error_deg", "4", "hue-linear", tmp_path)
    assert sorted(out) == [0, 2]
    assert out[2][1, 1] == 5.0 and np.isnan(out[0][0, 0])


def test_block_summary_rows():
    rows = figures_tables.block_summary(fake_results(), {0: np.zeros((6, 6))})
    assert [(r["block"], r["setup"]) for r in rows] == [("1", "hue-linear"), ("3", "rgb-linear")]
    row = rows[1]
    assert row["untrained"] == pytest.approx(0.4) and row["above_chance"] == 1.0
    assert row["paper_untrained"] is None  # the paper has no RGB table for Block 3
    assert rows[0]["paper_untrained"] is not None


def test_figures_draw_with_missing_results():
    results, chance = fake_results(), {0: np.full((6, 6), 0.1)}
    figs = [
        figures_tables.plot_block_comparison("1", "hue-linear", results, chance),
        figures_tables.plot_block_comparison("4", "rgb-linear", results),  # nothing trained, no paper table, no chance
        figures_tables.plot_seed_spread("3", "rgb-linear", results),
        figures_tables.plot_seed_spread("2", "hue-gaussian", results),
        figures_tables.plot_setup_overview("1", results, chance),
    ]
    fig, ax = plt.subplots()
    figures_tables.plot_cells_by_setup(ax, "1", [(0, 1), (3, 1)], results, chance)
    figures_tables.plot_block_summary(ax, figures_tables.block_summary(results, chance))
    for f in figs + [fig]:
        plt.close(f)


def test_difference_table_never_shows_a_signed_zero():
    import matplotlib.pyplot as plt

    diff = np.zeros((6, 6))
    diff[0, :3] = [-0.004, 0.004, -0.02]  # -0.4, +0.4 and -2 points
    fig, ax = plt.subplots()
    figures_tables.plot_difference_table(ax, diff)
    texts = {t.get_position(): t.get_text() for t in ax.texts}
    assert texts[(0, 0)] == texts[(1, 0)] == "0" and texts[(2, 0)] == "-2"
    plt.close(fig)
