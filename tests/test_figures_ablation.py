"""The ablation's tables (chapter 13): group means per model, and the sNNPB's difference from
each baseline, beyond the noise or not."""

import numpy as np

from snnpb.book import figures_ablation as A


def results_with(means: dict, n: int = 10, spread: float = 0.05, seed: int = 0, blocks=("3",)) -> dict:
    """{model: {(block, "hue-linear"): {seed: (6, 6)}}}: every cell of a network at its mean
    +- spread (networks differ from each other, as seeds do)."""
    rng = np.random.default_rng(seed)
    return {
        m: {
            (b, "hue-linear"): {k: np.full((6, 6), np.clip(mu + rng.uniform(-spread, spread), 0, 1)) for k in range(n)}
            for b in blocks
        }
        for m, mu in means.items()
    }


def test_masks_are_the_chapters_groups():
    assert A.untrained_moveto_block3().sum() == 5 and not A.untrained_moveto_block3()[0, 0]
    m4 = A.untrained_orientto_block4()
    assert m4.sum() == 15 and not m4[0].any()


def test_differences_beyond_and_within_the_seed_noise():
    mask = A.untrained_moveto_block3()
    far = A.differences(results_with({"snnpb": 0.85, "nnpb": 0.30, "rnnpb": 0.83}), "3", mask)
    by = {r["model"]: r for r in far}
    assert by["nnpb"]["beyond"] and by["nnpb"]["lo"] > 0.4 and by["nnpb"]["n"] == (10, 10)
    assert not by["rnnpb"]["beyond"] and by["rnnpb"]["lo"] < 0 < by["rnnpb"]["hi"]
    assert by["nnpb"]["method"] == "Welch over networks"
    text = str(A.difference_table(far))
    assert "sNNPB - nnpb" in text and "| yes |" in text and "| no |" in text and "10 vs 10 networks" in text


def test_group_rows_and_table_list_every_network():
    rows = A.group_rows(results_with({"snnpb": 0.8, "nnpb": 0.3, "rnnpb": 0.2}, n=3), "3", A.untrained_moveto_block3())
    assert [r["model"] for r in rows] == ["snnpb", "nnpb", "rnnpb"]
    assert all(len(r["summary"].per_network) == 3 for r in rows)
    assert str(A.group_table(rows)).count("\n") == 4  # header, rule, three models


def test_summary_table_gives_each_kind_its_mean_and_count():
    made = results_with({"snnpb": 0.8, "nnpb": 0.3, "rnnpb": 0.2}, blocks=("3", "4"))
    again = results_with({"nnpb": 0.6, "rnnpb": 0.5}, n=3, blocks=("3", "4"))  # restarts: three networks each
    rows = A.summary_table(made, again).rows
    assert [r[:2] for r in rows] == [
        ["Block 3: 5 moveto", "from zero"],
        ["", "with restarts"],
        ["Block 4: 15 orientto", "from zero"],
        ["", "with restarts"],
    ]
    assert rows[0][2].endswith("(10)") and rows[1][2] == "exact" and rows[1][3].endswith("(3)")
    assert 75 <= int(rows[0][2].split("%")[0]) <= 85 and 25 <= int(rows[0][3].split("%")[0]) <= 35
