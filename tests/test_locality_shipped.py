"""The locality figures read the shipped networks at their two test seeds (analysis.locality.shipped_tables)."""

import json

import numpy as np

from snnpb.analysis.locality import shipped_tables
from snnpb.book.figures_locality import _digits, locality_table, ordering_table
from snnpb.reproduction import PRETRAINED


def _success(path):
    cells = json.loads(path.read_text())["cells"]
    return np.array([v["success"] for v in cells.values()])


def test_each_network_at_its_two_test_seeds():
    seeds, tables = shipped_tables("2", "rgb-linear")
    assert tables.shape == (len(seeds), 2, 6, 6) and {0, 1, 2} <= set(seeds)
    k = seeds.index(1)
    first = PRETRAINED / "block2-rgb-linear-seed1.json"
    second = PRETRAINED / "recognition-budget" / "block2-rgb-linear-seed1" / "n10000.json"
    assert json.loads(second.read_text())["eval_seed"] == 101
    assert sorted(tables[k, 0].ravel()) == sorted(_success(first))
    assert sorted(tables[k, 1].ravel()) == sorted(_success(second))
    assert not np.array_equal(tables[k, 0], tables[k, 1])  # scenes and examples drawn anew


def test_tables_name_every_setup_and_no_negative_zero():
    rows = locality_table("1").rows
    assert {r[0] for r in rows} == {"hue + linear", "RGB + linear", "hue + Gaussian"}
    assert len(ordering_table().rows) == 6
    assert _digits(-0.004, 2) == "0.00" and _digits(-0.006, 2) == "-0.01"


def _grid_result(folder, variant, block, seed, table, test_offset=0):
    from snnpb import sensitivity as S
    from snnpb.interactions import ALL_INTERACTIONS
    from snnpb.results import cells_to_table

    # the canonical (6, 6) order of cells_to_table, label by label
    probe = {"cells": {it.label: {"success": i / 100} for i, it in enumerate(ALL_INTERACTIONS)}}
    order = np.rint(cells_to_table(probe) * 100).astype(int)  # (6, 6) index of each cell's label
    cells = {
        it.label: {"success": float(table.ravel()[np.flatnonzero(order.ravel() == i)[0]])}
        for i, it in enumerate(ALL_INTERACTIONS)
    }
    payload = {"variant": variant, "block": block, "train_seed": seed, "seed": seed + test_offset, "cells": cells}
    path = S.result_path(variant, block, seed, folder, test_offset)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload))


def test_a_variant_is_scored_over_its_networks_and_both_test_seeds(tmp_path):
    from snnpb.analysis.locality import grid_tables, variant_score

    rng = np.random.default_rng(0)
    for seed in (0, 1, 2):
        for offset in (0, 100):
            t = rng.uniform(0.0, 0.05, (6, 6))
            t[[2, 4], 1] = 0.6  # cyan at ±18°
            t[[1, 5], 1] = 0.1 + 0.02 * seed  # cyan at ±30°
            t[3, 1] = 0.95  # the trained cell
            _grid_result(tmp_path, "tanh-pb", "1", seed, t, offset)
    _grid_result(tmp_path, "tanh-pb", "1", 3, np.zeros((6, 6)))  # one test seed only: left out
    seeds, tables = grid_tables("tanh-pb", "1", tmp_path)
    assert seeds == [0, 1, 2] and tables.shape == (3, 2, 6, 6)
    score = variant_score("tanh-pb", tmp_path, blocks=("1", "2"))
    o = score["orderings"]["1"]
    assert o["holds"] and abs(o["difference"] - 0.48) < 1e-9 and o["lo"] < 0.48 < o["hi"]
    assert "2" not in score["orderings"]  # no Block 2 results: not scored
    c = score["criteria"]
    assert set(c) == {
        "Block 1 learns its one interaction",
        "Block 1 barely transfers to cyan at +-30 deg",
        "Block 1 does not move to objects",
    }
    assert c["Block 1 learns its one interaction"].met and c["Block 1 learns its one interaction"].firm
    assert abs(c["Block 1 barely transfers to cyan at +-30 deg"].value - 12.0) < 1e-9
    assert (
        c["Block 1 barely transfers to cyan at +-30 deg"].met
        and c["Block 1 barely transfers to cyan at +-30 deg"].networks == 3
    )
