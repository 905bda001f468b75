"""Honest error bars for the success tables (book/choices.md, Imitation test).

A success cell is a proportion of n test scenes (280 in the paper) for one network, and a
table's mean is over a few networks (seeds). Two kinds of noise therefore sit in every number:

- scene sampling: with the network fixed, a fresh draw of 280 scenes gives another proportion.
  `wilson_interval` is the 95% score interval of Wilson (1927) for k successes in n trials
  (good also at 0/n and n/n, where the normal interval collapses);
- recognition examples: the same network recognises other concept vectors from other examples,
  and its table moves by more than the scene noise. `interval_over_test_seeds` takes the tables of
  several test seeds (examples and scenes drawn anew) and gives the hull of their intervals;
- seed-to-seed spread: networks trained from other seeds differ, often by far more than the
  scene noise (Block 3's recombination, book/05). `t_interval` is the Student-t interval of the
  mean over seeds; it contains the scene noise of each network too.

`compare_tables` marks which differences between two tables (cells of two setups, models,
blocks) are larger than that noise: Welch's t-interval of the difference of the seed means where
both sides have at least two seeds, Newcombe's (1998, method 10) hybrid score interval of a
difference of proportions with the scenes pooled otherwise. `compare_to_reference` does the same
against a single published number (the paper's tables, of unknown n: one network of 280 scenes
is assumed, which gives the paper the benefit of the doubt for its own noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from .paper import TEST_SCENES

CONFIDENCE = 0.95  # every interval of the kit is a 95% interval
SCENES = TEST_SCENES  # test scenes per cell (paper; book/choices.md, Imitation test)


def _z(confidence: float) -> float:
    return float(stats.norm.ppf(0.5 + confidence / 2))


def wilson_interval(successes, n, confidence: float = CONFIDENCE):
    """Wilson score interval (lo, hi) for `successes` of `n` (arrays broadcast).

    centre = (k + z^2/2) / (n + z^2),  half = z sqrt(k (n - k) / n + z^2 / 4) / (n + z^2)."""
    k = np.asarray(successes, dtype=float)
    n = np.asarray(n, dtype=float)
    if np.any(n <= 0) or np.any(k < 0) or np.any(k > n):
        raise ValueError("wilson_interval needs 0 <= successes <= n and n > 0")
    z = _z(confidence)
    centre = (k + z * z / 2) / (n + z * z)
    half = z * np.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


def proportion_interval(fraction, n: int = SCENES, confidence: float = CONFIDENCE):
    """Wilson interval of a success fraction of n scenes (the fraction is rounded to k / n)."""
    k = np.rint(np.asarray(fraction, dtype=float) * n)
    return wilson_interval(k, n, confidence)


def interval_over_test_seeds(fractions, n: int = SCENES, axis: int = 0, confidence: float = CONFIDENCE):
    """(mean, lo, hi) of one network's cell evaluated at several test seeds, `axis` running over them.

    Each test seed draws fresh recognition examples (so other concept vectors) and fresh scenes; the
    interval is the hull of the test seeds' Wilson intervals, so it holds the spread over
    recognition examples as well as each draw's scene noise. With one test seed it is that seed's
    Wilson interval."""
    f = np.asarray(fractions, dtype=float)
    lo, hi = proportion_interval(f, n, confidence)
    return f.mean(axis), lo.min(axis), hi.max(axis)


def t_interval(values, axis: int = 0, confidence: float = CONFIDENCE):
    """(mean, lo, hi): Student-t interval of the mean over `axis` (seeds). NaN with one value."""
    v = np.asarray(values, dtype=float)
    m = v.shape[axis]
    mean = v.mean(axis)
    if m < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan
    half = stats.t.ppf(0.5 + confidence / 2, m - 1) * v.std(axis, ddof=1) / np.sqrt(m)
    return mean, mean - half, mean + half


def newcombe_difference(k1, n1, k2, n2, confidence: float = CONFIDENCE):
    """(d, lo, hi) for p1 - p2 by Newcombe's hybrid score interval (method 10), from the two
    Wilson intervals: lo = d - sqrt((p1 - l1)^2 + (u2 - p2)^2), hi = d + sqrt((u1 - p1)^2 + (p2 - l2)^2)."""
    k1, n1, k2, n2 = (np.asarray(x, dtype=float) for x in (k1, n1, k2, n2))
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson_interval(k1, n1, confidence)
    l2, u2 = wilson_interval(k2, n2, confidence)
    d = p1 - p2
    return d, d - np.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2), d + np.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)


def welch_difference(a, b, axis: int = 0, confidence: float = CONFIDENCE):
    """(d, lo, hi) for mean(a) - mean(b) over `axis` by Welch's t-interval (unequal variances,
    Welch-Satterthwaite degrees of freedom). Needs at least two values on each side."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    na, nb = a.shape[axis], b.shape[axis]
    if na < 2 or nb < 2:
        raise ValueError("welch_difference needs at least two seeds on each side")
    va, vb = a.var(axis, ddof=1) / na, b.var(axis, ddof=1) / nb
    se = np.sqrt(va + vb)
    with np.errstate(invalid="ignore", divide="ignore"):
        df = (va + vb) ** 2 / (va**2 / (na - 1) + vb**2 / (nb - 1))
    df = np.where(np.isfinite(df), df, na + nb - 2)  # both spreads zero: any df, the interval is 0 wide
    half = stats.t.ppf(0.5 + confidence / 2, df) * se
    d = a.mean(axis) - b.mean(axis)
    return d, d - half, d + half


@dataclass
class Comparison:
    """Cell-by-cell difference a - b with its interval; `significant` where the interval excludes 0."""

    difference: np.ndarray  # (6, 6) mean(a) - mean(b), fractions
    lo: np.ndarray  # (6, 6) lower end of the 95% interval of the difference
    hi: np.ndarray  # (6, 6) upper end
    method: str  # "welch over seeds", "newcombe, scenes pooled", or the reference variant

    @property
    def significant(self) -> np.ndarray:
        """(6, 6) bool: the difference is larger than the noise (its interval excludes zero)."""
        return (self.lo > 0) | (self.hi < 0)


def compare_tables(a, b, scenes: int = SCENES, confidence: float = CONFIDENCE) -> Comparison:
    """Differences between two sets of success tables, a (n_a, ...) and b (n_b, ...) per seed.

    With two or more seeds on each side: Welch over the seed means (seed-to-seed spread, which
    includes each network's scene noise). Otherwise the scenes of all seeds are pooled and
    Newcombe's interval is used (scene noise only: say so where it is used)."""
    a, b = np.atleast_3d(np.asarray(a, dtype=float)), np.atleast_3d(np.asarray(b, dtype=float))
    if a.shape[0] >= 2 and b.shape[0] >= 2:
        d, lo, hi = welch_difference(a, b, 0, confidence)
        return Comparison(d, lo, hi, "welch over seeds")
    ka, kb = np.rint(a * scenes).sum(0), np.rint(b * scenes).sum(0)
    d, lo, hi = newcombe_difference(ka, a.shape[0] * scenes, kb, b.shape[0] * scenes, confidence)
    return Comparison(d, lo, hi, "newcombe, scenes pooled")


def compare_to_reference(
    tables, reference, scenes: int = SCENES, reference_scenes: int = SCENES, confidence: float = CONFIDENCE
) -> Comparison:
    """Our seed tables (n, ...) against one published table (...): the difference of our mean
    and the reference, with an interval whose variance adds our seed spread (s^2 / n) and the
    reference's binomial scene noise (p (1 - p) / reference_scenes), on n - 1 degrees of freedom.
    With one seed, our own scene noise (p (1 - p) / scenes) takes the place of the seed spread."""
    t = np.atleast_3d(np.asarray(tables, dtype=float))
    ref = np.asarray(reference, dtype=float)
    n = t.shape[0]
    mean = t.mean(0)
    ours = t.var(0, ddof=1) / n if n >= 2 else mean * (1 - mean) / scenes
    se = np.sqrt(ours + ref * (1 - ref) / reference_scenes)
    q = stats.t.ppf(0.5 + confidence / 2, n - 1) if n >= 2 else _z(confidence)
    d = mean - ref
    return Comparison(d, d - q * se, d + q * se, f"against a reference of {reference_scenes} scenes, {n} seeds")


def format_interval(mean, lo, hi, digits: int = 0) -> str:
    """'83 [71, 95]' in percent."""
    f = f"{{:.{digits}f}}"
    return f"{f.format(100 * mean)} [{f.format(100 * lo)}, {f.format(100 * hi)}]"


def group_means(tables, mask) -> np.ndarray:
    """(n_seeds,) each network's mean success over the cells where mask (6, 6) is True."""
    t = np.asarray(tables, dtype=float)
    return t[:, np.asarray(mask, bool)].mean(1)


@dataclass
class GroupSummary:
    """A group of cells (e.g. Block 3's untrained moveto row) over the networks of one setup."""

    per_network: np.ndarray  # (n_seeds,) mean success of the group in each network
    mean: float  # mean over networks
    seed_lo: float  # 95% t-interval of the mean over networks (seed-to-seed spread); NaN for one seed
    seed_hi: float
    scene_lo: np.ndarray  # (n_seeds,) 95% Wilson interval of each network (scenes of all cells pooled)
    scene_hi: np.ndarray
    cells: int  # cells in the group


def summarise_group(tables, mask, scenes: int = SCENES, confidence: float = CONFIDENCE) -> GroupSummary:
    """Mean success of a group of cells per network, with both kinds of interval (the t-interval
    clipped to [0, 1], the range of a success fraction)."""
    mask = np.asarray(mask, bool)
    per = group_means(tables, mask)
    mean, lo, hi = t_interval(per, confidence=confidence)
    lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
    n = int(mask.sum()) * scenes
    s_lo, s_hi = wilson_interval(np.rint(per * n), n, confidence)
    return GroupSummary(per, float(mean), float(lo), float(hi), s_lo, s_hi, int(mask.sum()))


def compare_groups(a_tables, b_tables, mask, confidence: float = CONFIDENCE):
    """(d, lo, hi, significant) for the difference of two setups' group means (cells where mask
    is True): Welch over the networks' group means, or Newcombe with one network on a side."""
    a, b = group_means(a_tables, mask), group_means(b_tables, mask)
    if len(a) >= 2 and len(b) >= 2:
        d, lo, hi = welch_difference(a, b, confidence=confidence)
    else:
        n = int(np.asarray(mask, bool).sum()) * SCENES
        d, lo, hi = newcombe_difference(np.rint(a * n).sum(), len(a) * n, np.rint(b * n).sum(), len(b) * n, confidence)
    d, lo, hi = float(d), float(lo), float(hi)
    return d, lo, hi, bool(lo > 0 or hi < 0)
