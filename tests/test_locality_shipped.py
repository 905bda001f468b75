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
