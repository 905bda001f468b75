"""95% intervals (snnpb.intervals) on cases with known answers."""

import numpy as np
import pytest
from scipy import stats

from snnpb.intervals import (
    Comparison,
    compare_tables,
    compare_to_reference,
    format_interval,
    newcombe_difference,
    proportion_interval,
    t_interval,
    welch_difference,
    wilson_interval,
)


def test_wilson_at_zero_and_at_half():
    lo, hi = wilson_interval(0, 280)
    z2 = stats.norm.ppf(0.975) ** 2
    assert lo == 0.0 and hi == pytest.approx(z2 / (280 + z2), abs=1e-12)  # 0.01353: never 0 wide
    assert hi == pytest.approx(0.013534, abs=1e-6)
    lo, hi = wilson_interval(140, 280)
    assert (lo, hi) == pytest.approx((0.441833, 0.558167), abs=1e-6)  # hand value, symmetric about 0.5
    for k in (0, 1, 37, 140, 279, 280):  # scipy's own Wilson interval agrees
        ci = stats.binomtest(k, 280).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(k, 280) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_proportion_interval_and_errors():
    assert proportion_interval(0.5) == pytest.approx(wilson_interval(140, 280))
    lo, hi = wilson_interval(np.array([0, 140, 280]), 280)
    assert lo.shape == (3,) and hi[2] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def test_t_interval_by_hand():
    mean, lo, hi = t_interval([1.0, 2.0, 3.0])
    half = 4.302652729911275 / np.sqrt(3)  # t(0.975, 2) * s / sqrt(n), s = 1
    assert (mean, lo, hi) == pytest.approx((2.0, 2.0 - half, 2.0 + half))
    mean, lo, hi = t_interval(np.array([[0.5, 0.7]]))  # one seed: no spread to measure
    assert np.isnan(lo).all() and np.isnan(hi).all()


def test_newcombe_published_example():
    """Newcombe (1998), Stat. Med. 17:873, example (a): 56/70 - 48/80 = 0.2, method 10: 0.0524 to 0.3339."""
    d, lo, hi = newcombe_difference(56, 70, 48, 80)
    assert d == pytest.approx(0.2) and lo == pytest.approx(0.0524, abs=1e-4) and hi == pytest.approx(0.3339, abs=1e-4)


def test_welch_matches_scipy():
    a, b = np.array([0.91, 0.85, 0.97, 0.88]), np.array([0.55, 0.80, 0.62])
    d, lo, hi = welch_difference(a, b)
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert d == pytest.approx(a.mean() - b.mean()) and (lo, hi) == pytest.approx((ci.low, ci.high))
    with pytest.raises(ValueError, match="two seeds"):
        welch_difference(a[:1], b)


def test_compare_marks_only_differences_beyond_the_noise():
    rng = np.random.default_rng(0)
    a = np.full((3, 6, 6), 0.5) + rng.normal(0, 0.02, (3, 6, 6))
    b = a[::-1].copy() + rng.normal(0, 0.02, (3, 6, 6))
    b[:, 0, 0] = [0.1, 0.12, 0.11]  # one cell far lower
    c = compare_tables(a, b)
    assert isinstance(c, Comparison) and c.method == "welch over seeds"
    assert c.significant[0, 0] and c.significant.sum() <= 3  # the big one, and few (if any) by chance
    one = compare_tables(a[:1], b[:1])  # one seed each: scenes pooled
    assert one.method.startswith("newcombe") and one.significant[0, 0]
    # a reference number within the spread is not different; one far away is
    ref = np.full((6, 6), 0.5)
    ref[1, 1] = 0.95
    r = compare_to_reference(a, ref)
    assert r.significant[1, 1] and not r.significant[2, 2]
    assert format_interval(0.834, 0.71, 0.952) == "83 [71, 95]"


def test_group_summary_and_comparison():
    from snnpb.intervals import compare_groups, summarise_group

    mask = np.zeros((6, 6), bool)
    mask[0, 1:] = True
    a = np.zeros((3, 6, 6))
    a[:, 0, 1:] = np.array([0.9, 0.8, 1.0])[:, None]
    b = np.zeros((3, 6, 6))
    b[:, 0, 1:] = np.array([0.2, 0.5, 0.3])[:, None]
    s = summarise_group(a, mask)
    assert s.cells == 5 and s.per_network == pytest.approx([0.9, 0.8, 1.0]) and s.mean == pytest.approx(0.9)
    assert s.seed_lo < 0.9 < s.seed_hi and (s.scene_lo < s.per_network).all()
    d, lo, hi, sig = compare_groups(a, b, mask)
    assert d == pytest.approx(0.9 - 1.0 / 3) and sig and lo > 0
    assert not compare_groups(a, a[::-1], mask)[3]


def test_interval_over_test_seeds_holds_the_spread_of_recognition_examples():
    from snnpb.intervals import interval_over_test_seeds, proportion_interval

    one = interval_over_test_seeds([0.5])
    assert np.allclose(one[1:], proportion_interval(0.5))  # one test seed: its Wilson interval
    mean, lo, hi = interval_over_test_seeds([0.30, 0.55])  # two draws of examples and scenes far apart
    assert mean == pytest.approx(0.425)
    assert lo <= proportion_interval(0.30)[0] and hi >= proportion_interval(0.55)[1]
    assert hi - lo > proportion_interval(0.425)[1] - proportion_interval(0.425)[0]  # wider than scene noise alone
    table = np.array([[[0.1, 0.9]], [[0.2, 0.7]]])  # (test seeds, 1, 2 cells)
    m, lo, hi = interval_over_test_seeds(table)
    assert m.shape == lo.shape == (1, 2) and np.all(lo < m) and np.all(m < hi)


def test_locality_figures_and_ordering():
    from snnpb.analysis.locality import block1_figures, block2_figures, ordering_holds, summarise

    t = np.zeros((6, 6))
    t[1:, 1] = [0.1, 0.5, 0.9, 0.5, 0.1]  # the cyan column of a local Block 1 network
    t[0] = 0.0
    f = block1_figures(t)
    assert f == {"offset 18": 0.5, "offset 30": pytest.approx(0.1), "moveto row": 0.0}
    t2 = np.zeros((6, 6))
    t2[0] = [0.4, 0.9, 0.4, 0.1, 0.0, 0.1]  # moveto row: blue, cyan, green near; yellow, orange, magenta far
    assert block2_figures(t2) == {"near colours": 0.4, "far colours": pytest.approx(0.2 / 3)}
    rng = np.random.default_rng(0)
    local = np.clip(t + 0.02 * rng.standard_normal((5, 2, 6, 6)), 0, 1)  # 5 networks, 2 test seeds
    assert ordering_holds("1", local)["holds"]
    flat = local.copy()
    flat[..., 1:, 1] = 0.8  # transfer to every offset: no locality
    result = ordering_holds("1", flat)
    assert not result["holds"] and abs(result["difference"]) < 0.05
    s = summarise("1", local)
    assert s["offset 18"].seed_lo < s["offset 18"].mean < s["offset 18"].seed_hi
    assert len(s["offset 30"].test_seed_means) == 2
