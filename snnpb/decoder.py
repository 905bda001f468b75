"""The Gaussian motor code of the 'hue-gaussian' setup and its decoding (book/choices.md, Network).

Each wheel speed v is coded by five normal densities, G(v) = [f(-0.6; v), ..., f(0.6; v)] with
f(x; v) = N(x; mu=v, sigma=0.3); a network's motor output g is decoded to the v in [-1, 1] whose
G(v) is nearest to g, searched on a 2001-point grid and refined by a parabola.

The squared distances are computed by arithmetic whose order the kit fixes (`grid_distances`):
element-wise products and sums, never a matrix product, so a code's distance to a grid point has
the same bits whichever other codes or grid points share the call, and on any CPU (book/choices.md,
Reproducibility). The search runs in numpy, or (float32 codes, where a C compiler is found) in
`decode_search.c`, the same searches code by code: the same bits, about four times faster.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import threading
from pathlib import Path

import numpy as np
import torch

from . import native

GAUSS_CENTRES = (
    -0.6,
    -0.3,
    0.0,
    0.3,
    0.6,
)  # x at which each wheel's five densities are read (book/choices.md, Network)
GAUSS_SIGMA = 0.3  # standard deviation of the normal density f (book/choices.md, Network)
DECODE_GRID = 2001  # grid points on [-1, 1] for Gaussian decoding (spacing 0.001)
DECODE_STRIDE = 20  # the coarse search reads every 20th grid point (101 points)
DECODE_GROUP = 3  # codes whose windows start within this many coarse steps share one window (fewer, wider ones)
SEARCHES = ("auto", "numpy", "compiled")  # decode_gaussian's search: where it runs (the same bits)
DECODE_SPANS = (
    8,
    32,
)  # wider open coarse spans, searched in windows of grid points by tier; wider still: the full search


def gaussian_code(v: torch.Tensor) -> torch.Tensor:
    """G(v) = [f(-0.6; v), ..., f(0.6; v)], f(x; v) = N(x; mu=v, sigma=0.3). v (...) -> (..., 5)."""
    v = torch.as_tensor(v)
    centres = torch.tensor(GAUSS_CENTRES, dtype=v.dtype if v.is_floating_point() else torch.float32)
    z = (centres - v[..., None]) / GAUSS_SIGMA  # (..., 5)
    return torch.exp(-0.5 * z * z) / (GAUSS_SIGMA * math.sqrt(2.0 * math.pi))


_GRID_CACHE: dict = {}


def decode_grid(dtype) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid in numpy arrays of `dtype` (a torch or numpy float type): v (K,), G(v) transposed
    (5, K), |G(v)|^2 (K,); K = DECODE_GRID."""
    key = torch.empty(0, dtype=dtype).numpy().dtype if isinstance(dtype, torch.dtype) else np.dtype(dtype)
    if key not in _GRID_CACHE:
        v = torch.linspace(-1.0, 1.0, DECODE_GRID, dtype=torch.float64)
        g = gaussian_code(v)  # (K, 5)
        _GRID_CACHE[key] = (
            v.numpy().astype(key),
            np.ascontiguousarray(g.T.numpy().astype(key)),
            (g * g).sum(-1).numpy().astype(key),
        )
    return _GRID_CACHE[key]


def grid_distances(x: np.ndarray, grid_g_t: np.ndarray, grid_g2: np.ndarray) -> np.ndarray:
    """|G|^2 - 2 x.G for codes x (n, 5) and grid points (5, w), (w,) -> (n, w), in a fixed order.

    x.G = (((x0 G0 + x1 G1) + x2 G2) + x3 G3) + x4 G4, each product and sum rounded once, element by
    element: entry (i, k) depends on x[i] and grid point k alone (the squared distance less |x|^2)."""
    acc = x[:, :1] * grid_g_t[0]  # (n, w)
    tmp = np.empty_like(acc)
    for c in range(1, grid_g_t.shape[0]):
        np.multiply(x[:, c : c + 1], grid_g_t[c], out=tmp)
        acc += tmp
    acc *= -2.0  # exact
    acc += grid_g2
    return acc


def _decode_bounds() -> tuple[float, float, float, float]:
    """Constants of the exclusion bound of `decode_gaussian`, over v in [-1, 1]:
    (max f, max |G(v)|^2, max |f''|, max |d^2/dv^2 |G(v)|^2|).

    f = A exp(-z^2/2), z = (x - v)/sigma, A = 1/(sigma sqrt(2 pi)): f'' = A (z^2 - 1) e^(-z^2/2) / sigma^2,
    largest at z = 0. The two |G|^2 figures are read on a grid 100x finer than the decoding grid
    and padded by 1% (their next derivative is below 1e3, so the padding covers what falls between)."""
    if "bounds" not in _GRID_CACHE:
        a = 1.0 / (GAUSS_SIGMA * math.sqrt(2.0 * math.pi))
        v = torch.linspace(-1.0, 1.0, 100 * (DECODE_GRID - 1) + 1, dtype=torch.float64)
        g2 = (gaussian_code(v) ** 2).sum(-1)
        h = float(v[1] - v[0])
        g2pp = (g2[2:] - 2.0 * g2[1:-1] + g2[:-2]) / (h * h)
        _GRID_CACHE["bounds"] = (a, 1.01 * float(g2.max()), a / GAUSS_SIGMA**2, 1.01 * float(g2pp.abs().max()) + 1.0)
    return _GRID_CACHE["bounds"]


def _coarse_grid(dtype) -> tuple[np.ndarray, np.ndarray]:
    """(coarse grid points' -2 G (5, C), their |G|^2 (C,)), every DECODE_STRIDE-th grid point."""
    key = ("coarse", np.dtype(dtype))
    if key not in _GRID_CACHE:
        _, grid_g_t, grid_g2 = decode_grid(dtype)
        _GRID_CACHE[key] = (np.ascontiguousarray(-2.0 * grid_g_t[:, ::DECODE_STRIDE]), grid_g2[::DECODE_STRIDE].copy())
    return _GRID_CACHE[key]


def pick(d2: np.ndarray, start: np.ndarray, grid_v: np.ndarray, axis: int = 1) -> np.ndarray:
    """Nearest grid point of each row of d2 (n, w) (grid points start .. start + w - 1; the first on
    ties, a row's first NaN where it has one), refined by a parabola through it and its neighbours.
    axis=0: d2 is (w, n), one code per column, all finite (`_first_minimum`)."""
    step = 2.0 / (DECODE_GRID - 1)
    best = d2.argmin(1) if axis == 1 else _first_minimum(d2)
    k = np.clip(start + best, 1, DECODE_GRID - 2)  # (n,) nearest interior grid point
    j = k - start
    n, w = (d2.shape[0], d2.shape[1]) if axis == 1 else (d2.shape[1], d2.shape[0])
    at = np.arange(n) * w + j if axis == 1 else j * n + np.arange(n)  # (n,) flat index of each nearest point
    along = 1 if axis == 1 else n  # flat step to the next grid point
    flat = d2.ravel()
    lo, mid, hi = (flat[at + o * along] for o in (-1, 0, 1))
    with np.errstate(invalid="ignore", divide="ignore"):  # non-finite codes give NaN, as the search
        curv = lo - 2.0 * mid + hi
        shift = np.clip(np.where(curv > 0, 0.5 * (lo - hi) / np.where(curv > 0, curv, 1), 0.0), -1.0, 1.0)
    return np.clip(grid_v[k] + (shift * step).astype(d2.dtype), -1.0, 1.0).astype(d2.dtype)


def _first_minimum(d: np.ndarray) -> np.ndarray:
    """argmin along axis 0 of d (w, n), no NaN: the first row holding each column's
    minimum, by column-wise reductions (quicker than an arg-reduction across rows)."""
    return _open_span_rows(d == d.min(0))[0]


def full_search(x: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """Decoded values of codes x (n, 5): the search over all DECODE_GRID points (the reference)."""
    grid_v, grid_g_t, grid_g2 = decode_grid(x.dtype)
    out = np.empty(len(x), dtype=x.dtype)
    for a in range(0, len(x), chunk):  # bounded memory
        d2 = grid_distances(x[a : a + chunk], grid_g_t, grid_g2)
        out[a : a + chunk] = pick(d2, np.zeros(len(d2), dtype=np.int64), grid_v)
    return out


def _decode_windows(x: np.ndarray, start: np.ndarray, width: int) -> np.ndarray:
    """Decoded values of codes x (n, 5), each searched on grid points start .. start + width - 1.

    Codes are sorted by window; those whose windows start within DECODE_GROUP coarse steps share one
    window, the union of theirs (a superset of each: the same minimum)."""
    grid_v, grid_g_t, grid_g2 = decode_grid(x.dtype)
    order = np.argsort(start.astype(np.int16), kind="stable")  # grouped by window (radix sort)
    key = start[order]
    wide = min(width + DECODE_GROUP * DECODE_STRIDE, DECODE_GRID)
    bucket = (key + 1) // (DECODE_GROUP * DECODE_STRIDE)
    cuts = np.concatenate([[0], np.flatnonzero(np.diff(bucket)) + 1, [order.size]])
    first = np.minimum(key[cuts[:-1]], DECODE_GRID - wide)  # (groups,) first grid point of each group's window
    xs = x[order]
    d2 = np.empty((order.size, wide), dtype=x.dtype)
    for a, b, k0 in zip(cuts[:-1].tolist(), cuts[1:].tolist(), first.tolist()):
        d2[a:b] = grid_distances(xs[a:b], grid_g_t[:, k0 : k0 + wide], grid_g2[k0 : k0 + wide])
    decoded = pick(d2, np.repeat(first, np.diff(cuts)), grid_v)
    out = np.empty_like(decoded)
    out[order] = decoded
    return out


def decode_gaussian(g: torch.Tensor, chunk: int = 8192, search: str = "auto") -> torch.Tensor:
    """The v in [-1, 1] whose G(v) is nearest (Euclidean) to g (..., 5) -> (...).

    A 2001-point grid (spacing 0.001) finds the nearest grid point; a parabola through the squared
    distances at it and its two neighbours then refines v (exact codes decode to within ~1e-6).
    The result is bit for bit that of `full_search`, found faster: a search of every 20th point,
    then of every 4th point near the best of those, each with a bound that rules out the rest of the
    grid, leaves a window of 11-35 points, searched with the same distances as `full_search`
    (`grid_distances`' arithmetic, entry by entry the same bits).

    The bound: d(v) = |G(v)|^2 - 2 g.G(v) has |d''| <= D(g) = max|(|G|^2)''| + 2 |g|_1 max|f''| on
    [-1, 1], so between two searched points a, b (h apart) d >= min(d(a), d(b)) - D h^2 / 8. With e
    bounding the rounding error of a computed distance (those of the two first searches may sum in
    any order), a grid point outside the window is more than 2e above the best searched distance: no
    computed distance there can reach the minimum, nor tie with it. Codes whose second search leaves
    a wider span open take wider windows (DECODE_SPANS) or the full search, as do codes that are not
    finite or that require a gradient. The searches' arrays live in per-thread buffers reused from
    call to call (`_scratch`).

    search: "numpy", "compiled" (`decode_search.c`, float32 codes; raises
    native.NativeUnavailable where it cannot be built) or "auto": $SNNPB_DECODER where set to one
    of those, else compiled where it can be built, else numpy. Both give the same bits.
    """
    if search == "auto":
        search = os.environ.get("SNNPB_DECODER") or "auto"
    if search not in SEARCHES:
        raise ValueError(f"the decoder's search must be one of {', '.join(SEARCHES)}, not {search!r} ($SNNPB_DECODER?)")
    g = torch.as_tensor(g)
    dtype = g.dtype if g.is_floating_point() else torch.float32
    flat = g.reshape(-1, len(GAUSS_CENTRES)).to(dtype)
    if flat.requires_grad and torch.is_grad_enabled():  # the speeds carry a gradient (the parabola)
        return _decode_with_gradient(flat).reshape(g.shape[:-1])
    x = np.ascontiguousarray(flat.detach().numpy())  # (n, 5)
    out = np.full(x.shape[0], np.nan, dtype=x.dtype)
    lib = None if search == "numpy" or x.dtype != np.float32 else compiled_search(required=search == "compiled")
    if lib is not None:
        left = _compiled_decode(lib, x, out)
        if left.size:
            out[left] = full_search(x[left], chunk)
    elif x.shape[0]:
        left = _decode_narrow(x, out)
        left = _decode_wide(x, left, out)
        if left.size:
            out[left] = full_search(x[left], chunk)
    return torch.from_numpy(out).reshape(g.shape[:-1])


MID_STRIDE = 4  # the second search reads every 4th grid point over the coarse intervals beside the open span
MID_SPANS = (
    0,
    1,
    2,
    5,
    20,
    100,
)  # open coarse spans (in coarse steps) the second search takes, by tier; 100: the whole grid
# (an untrained network's near-zero codes leave every coarse point open, yet every 4th point rules out most of the grid)
FINE_SPANS = (0, 1, 3, 6)  # open spans of the second search (in its steps) searched point by point, by tier


def _threshold(best: np.ndarray, l1: np.ndarray, steps: int, dtype) -> np.ndarray:
    """(n,) the distance above which a point searched every `steps` grid points rules out both its
    intervals, for codes of |g|_1 = l1 whose best searched distance is `best` (see decode_gaussian)."""
    f_max, g2_max, fpp_max, g2pp_max = _decode_bounds()
    # e >= the rounding error of a computed distance, in any summation order, |G|^2 included:
    # 6u |G|^2 + 12u |g|_1 max f; u the unit roundoff
    err = 8.0 * (np.finfo(dtype).eps / 2) * (g2_max + 8.0 * f_max * l1)
    h = steps * 2.0 / (DECODE_GRID - 1) * (1 + 1e-9)
    slack = (g2pp_max + 2.0 * fpp_max * l1) * h * h / 8.0
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite codes are sent to the full search
        thr = (best.astype(np.float64) + slack + 4.0 * err) * (1 + 1e-12) + 1e-300
        return np.nextafter(thr.astype(dtype), np.inf)


def _window_table(dtype, stride: int, points: int) -> np.ndarray:
    """(6, points, K - stride (points - 1)): for each first grid point s (last axis), rows 0-4 the
    five components of G and row 5 |G|^2 at s, s + stride, ..., s + stride (points - 1)."""
    key = ("window", np.dtype(dtype), stride, points)
    if key not in _GRID_CACHE:
        _, grid_g_t, grid_g2 = decode_grid(dtype)
        rows = np.vstack([grid_g_t, grid_g2[None]])  # (6, K)
        cols = stride * np.arange(points)[:, None] + np.arange(DECODE_GRID - stride * (points - 1))
        _GRID_CACHE[key] = np.ascontiguousarray(rows[:, cols])
    return _GRID_CACHE[key]


def _window_rows(dtype, points: int) -> np.ndarray:
    """(6, K - points + 1, points): `_window_table` of stride 1 with one window per row."""
    key = ("window-rows", np.dtype(dtype), points)
    if key not in _GRID_CACHE:
        _GRID_CACHE[key] = np.ascontiguousarray(_window_table(dtype, 1, points).transpose(0, 2, 1))
    return _GRID_CACHE[key]


def _any_order_distances(x: np.ndarray, tab: np.ndarray) -> np.ndarray:
    """|G|^2 - 2 x.G (P, m) for codes x (m, 5) and their windows tab (6, P, m), in any order."""
    d, tmp = _scratch(tab.dtype, tab.shape[1:], "mid"), _scratch(tab.dtype, tab.shape[1:], "mid-tmp")
    np.copyto(d, tab[5])
    for c in range(5):
        np.multiply(-2.0 * x[:, c], tab[c], out=tmp)
        d += tmp
    return d


def _fixed_order_distances(x: np.ndarray, tab: np.ndarray) -> np.ndarray:
    """`grid_distances` for codes x (m, 5) and their windows tab (6, m, P): the same operations on
    the same numbers, element by element, so the same bits."""
    acc, tmp = _scratch(tab.dtype, tab.shape[1:], "fine"), _scratch(tab.dtype, tab.shape[1:], "fine-tmp")
    np.multiply(x[:, :1], tab[0], out=acc)
    for c in range(1, 5):
        np.multiply(x[:, c : c + 1], tab[c], out=tmp)
        acc += tmp
    acc *= -2.0
    acc += tab[5]
    return acc


def _gather(tab: np.ndarray, at: np.ndarray, axis: int, tag: str) -> np.ndarray:
    """np.take(tab, at, axis) into a reused buffer (at within bounds)."""
    shape = list(tab.shape)
    shape[axis] = at.size
    return np.take(tab, at, axis=axis, out=_scratch(tab.dtype, tuple(shape), tag), mode="clip")


def _open_span(near: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """First index along `axis` where near (bool) is True, and the steps from it to the last."""
    first = near.argmax(axis)
    last = near.shape[axis] - 1 - np.flip(near, axis).argmax(axis)
    return first, last - first


def _coarse_table(dtype) -> np.ndarray:
    """(C, 6): -2 G and |G|^2 at every DECODE_STRIDE-th grid point, one row per point."""
    key = ("coarse-rows", np.dtype(dtype))
    if key not in _GRID_CACHE:
        tab = _window_table(dtype, DECODE_STRIDE, (DECODE_GRID - 1) // DECODE_STRIDE + 1)[:, :, 0].T  # (C, 6)
        _GRID_CACHE[key] = np.ascontiguousarray(tab * np.array([-2.0] * 5 + [1.0], dtype=dtype))
    return _GRID_CACHE[key]


_SCRATCH = threading.local()  # per thread: buffers for the searches' arrays, grown as needed


def _scratch(dtype, shape: tuple, tag: str) -> np.ndarray:
    """An array of `shape` and `dtype` for this thread and purpose `tag`, reused from call to call
    (a fresh one of several hundred kB each step costs more in page faults than the arithmetic
    that fills it). Its content is left over from the last call."""
    size = int(np.prod(shape))
    key = (np.dtype(dtype), tag)
    buffers = getattr(_SCRATCH, "buffers", None)
    if buffers is None:
        buffers = _SCRATCH.buffers = {}
    buf = buffers.get(key)
    if buf is None or buf.size < size:
        buf = buffers[key] = np.empty(max(size, 1 << 16), dtype=dtype)
    return buf[:size].reshape(shape)


def _open_span_rows(near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_open_span` along axis 0 of near (C, n) bool, by column-wise maxima (quicker than an
    arg-reduction across rows)."""
    c = near.shape[0]
    small = np.uint8 if c <= 255 else np.uint16
    down = np.arange(c, 0, -1, dtype=small)[:, None]  # C .. 1
    up = np.arange(1, c + 1, dtype=small)[:, None]  # 1 .. C
    ranks = _scratch(small, near.shape, "ranks")
    first = c - np.multiply(near, down, out=ranks).max(0).astype(np.int64)
    return first, np.multiply(near, up, out=ranks).max(0).astype(np.int64) - 1 - first


def _at_most(d: np.ndarray, thr: np.ndarray) -> np.ndarray:
    """d <= thr (broadcast over rows) into a reused buffer."""
    return np.less_equal(d, thr, out=_scratch(np.bool_, d.shape, "near"))


def _decode_narrow(x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Decode into `out` every code of x (n, 5) whose searches leave a narrow span open; return the
    rows of the others (not finite, or a wider span open)."""
    n, dtype = x.shape[0], x.dtype
    xa = np.vstack([x.T, np.ones((1, n), dtype=dtype)])  # (6, n)
    l1 = np.abs(xa[:5]).sum(0, dtype=np.float64) * (1 + 1e-5)  # (n,) |g|_1, rounded up
    # 1. every 20th grid point, all codes at once, any summation order (torch: one thread in episodes)
    coarse = _coarse_table(dtype)  # (C, 6)
    dc = _scratch(dtype, (coarse.shape[0], n), "coarse")  # (C, n)
    torch.mm(torch.from_numpy(coarse), torch.from_numpy(xa), out=torch.from_numpy(dc))
    first, span = _open_span_rows(_at_most(dc, _threshold(dc.min(0), l1, DECODE_STRIDE, dtype)))
    finite = np.isfinite(xa).all(0) & np.isfinite(l1)
    # 2. every 4th grid point over the coarse intervals beside the open span, any summation order
    found, fine_start, fine_span, lower = [], [], [], -1
    for widest in MID_SPANS:
        rows = np.flatnonzero(finite & (span > lower) & (span <= widest))
        lower = widest
        if rows.size == 0:
            continue
        points = min((widest + 2) * DECODE_STRIDE // MID_STRIDE + 1, (DECODE_GRID - 1) // MID_STRIDE + 1)
        tab = _window_table(dtype, MID_STRIDE, points)  # at most every 4th point of the whole grid
        start = np.clip(DECODE_STRIDE * (first[rows] - 1), 0, tab.shape[2] - 1)
        dm = _any_order_distances(x[rows], _gather(tab, start, 2, "mid-tab"))  # (points, m)
        first_m, span_m = _open_span_rows(_at_most(dm, _threshold(dm.min(0), l1[rows], MID_STRIDE, dtype)))
        found.append(rows)
        fine_start.append(start + MID_STRIDE * (first_m - 1) - 1)
        fine_span.append(span_m)
    if not found:
        return np.flatnonzero(np.ones(n, dtype=bool))
    rows, start, span = (np.concatenate(a) for a in (found, fine_start, fine_span))
    # 3. the window, point by point, in the arithmetic of grid_distances
    done, lower = np.zeros(n, dtype=bool), -1
    for widest in FINE_SPANS:
        sel = rows[(span > lower) & (span <= widest)]
        at = start[(span > lower) & (span <= widest)]
        lower = widest
        if sel.size == 0:
            continue
        points = (widest + 2) * MID_STRIDE + 3
        tab = _window_rows(dtype, points)
        at = np.clip(at, 0, tab.shape[1] - 1)
        d2 = _fixed_order_distances(x[sel], _gather(tab, at, 1, "fine-tab"))  # (m, points)
        out[sel] = pick(d2, at, decode_grid(dtype)[0])
        done[sel] = True
    return np.flatnonzero(~done)


def _decode_wide(x: np.ndarray, rows: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Decode into `out` the codes x[rows] whose coarse search leaves a span of up to
    DECODE_SPANS[-1] coarse steps open, in windows of grid points; return the rows left."""
    if rows.size == 0:
        return rows
    xr = x[rows]
    first_near, span, fast = _coarse_search(xr)
    lower = -1
    for widest in DECODE_SPANS:  # open spans in (lower, widest]: windows of s (widest + 2) + 3 points
        sel = np.flatnonzero(fast & (span > lower) & (span <= widest))
        lower = widest
        if sel.size:
            # the window: the intervals beside the open coarse points, one more grid point each side (parabola)
            width = DECODE_STRIDE * (widest + 2) + 3
            start = np.clip(DECODE_STRIDE * (first_near[sel] - 1) - 1, 0, DECODE_GRID - width)
            out[rows[sel]] = _decode_windows(xr[sel], start, width)
    return rows[~fast]


def _coarse_search(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For codes x (n, 5): the first coarse point the bound leaves open (n,), the coarse steps from
    it to the last open one (n,), and which codes a window search can take (n,) bool."""
    m2gc, g2c = _coarse_grid(x.dtype)
    dc = x @ m2gc + g2c  # (n, C) distances at the coarse points, within e of the exact ones
    l1 = np.abs(x).sum(1, dtype=np.float64) * (1 + 1e-5)
    near = dc <= _threshold(dc.min(1), l1, DECODE_STRIDE, x.dtype)[:, None]  # (n, C)
    first_near = near.argmax(1)  # (n,) first open coarse point (the best is always open)
    span = (near.shape[1] - 1 - near[:, ::-1].argmax(1)) - first_near  # (n,) coarse steps to the last open one
    fast = (span <= DECODE_SPANS[-1]) & np.isfinite(dc.min(1)) & np.isfinite(x).all(1)
    return first_near, span, fast


def _decode_with_gradient(flat: torch.Tensor) -> torch.Tensor:
    """`full_search` in torch operations of the same order, so that the parabola's shift carries a
    gradient to the codes flat (n, 5) -> (n,)."""
    grid_v, grid_g_t, grid_g2 = (torch.from_numpy(a) for a in decode_grid(flat.dtype))
    acc = flat[:, :1] * grid_g_t[0]  # (n, K), as grid_distances
    for c in range(1, grid_g_t.shape[0]):
        acc = acc + flat[:, c : c + 1] * grid_g_t[c]
    d2 = acc * -2.0 + grid_g2
    k = (d2.detach().argmin(1)).clamp(1, DECODE_GRID - 2)  # (n,)
    lo, mid, hi = (d2.gather(1, (k + o)[:, None])[:, 0] for o in (-1, 0, 1))
    curv = lo - 2.0 * mid + hi
    shift = torch.where(
        curv > 0, 0.5 * (lo - hi) / torch.where(curv > 0, curv, torch.ones_like(curv)), torch.zeros_like(curv)
    ).clamp(-1.0, 1.0)
    return (grid_v[k] + shift * (2.0 / (DECODE_GRID - 1))).clamp(-1.0, 1.0)


# ---------------------------------------------------------------------------------------------
# The same searches in C (decode_search.c), built and cached by snnpb.native
# ---------------------------------------------------------------------------------------------

SEARCH_SOURCE = Path(__file__).with_name("decode_search.c")
SEARCH_FLAGS = (
    "-O3",
    "-ffp-contract=off",
    "-fno-fast-math",
    "-shared",
    "-fPIC",
)  # no fused multiply-add, no reordering
_SEARCH_TRIAL = r"""
sizes = (c.c_int * 3)()
lib.snnpb_decode_sizes(sizes)
if ",".join(map(str, sizes)) != sys.argv[2]:
    sys.exit("it was compiled for sizes %s, not %s" % (list(sizes), sys.argv[2]))
k, f = sizes[0], c.c_float
lib.snnpb_decode.restype = c.c_long
left = (c.c_ubyte * 2)()
lib.snnpb_decode(c.c_long(2), (f * 10)(*[0.2] * 10), (f * (5 * k))(*[0.1] * (5 * k)), (f * k)(*[0.05] * k),
                 (f * k)(*[0.0] * k), (c.c_double * 4)(1.0, 1.0, 1.0, 1.0), (f * 2)(), left)
"""  # run by native's trial in a child process: load the library, check its sizes, run it once


def search_kernel() -> native.Kernel:
    """decode_search.c for this grid and these strides."""
    return native.Kernel(
        name="decode",
        what="the compiled Gaussian decoder",
        source=SEARCH_SOURCE,
        symbols=("snnpb_decode", "snnpb_decode_sizes"),
        flags=SEARCH_FLAGS,
        trial=_SEARCH_TRIAL,
        defines=(("K", DECODE_GRID), ("COARSE", DECODE_STRIDE), ("MID", MID_STRIDE)),
        libraries=("-lm",),
        instead="decode with search='numpy' (the same results, slower)",
    )


def _compiled_decode(lib: ctypes.CDLL, x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Decode float32 codes x (n, 5) into out (n,) with the compiled search; the rows it left."""
    grid_v, grid_g_t, grid_g2 = decode_grid(np.float32)
    bounds = _bounds_array()
    left = np.zeros(x.shape[0], dtype=np.uint8)
    pointers = (a.ctypes.data for a in (x, grid_g_t, grid_g2, grid_v, bounds, out, left))
    lib.snnpb_decode(x.shape[0], *pointers)
    return np.flatnonzero(left)


CHECK_CODES = 1000  # codes the compiled search is checked on when loaded (a miscompiled one misses most)


def _bounds_array() -> np.ndarray:
    """`_decode_bounds` as the float64 array (4,) the compiled search reads (made once)."""
    if "bounds-array" not in _GRID_CACHE:
        _GRID_CACHE["bounds-array"] = np.array(_decode_bounds(), dtype=np.float64)
    return _GRID_CACHE["bounds-array"]


def _check_codes() -> np.ndarray:
    """(CHECK_CODES, 5) float32 codes the compiled search is checked on when loaded: exact codes of
    speeds beyond [-1, 1], codes halfway between two grid points (ties), noisy and random ones (seeded)."""
    rng = np.random.default_rng(0)
    n = CHECK_CODES // 4
    grid_v = np.linspace(-1.0, 1.0, DECODE_GRID)
    halfway = 0.5 * (grid_v[:-1] + grid_v[1:])[rng.integers(0, DECODE_GRID - 1, n)]
    exact = gaussian_code(torch.from_numpy(np.concatenate([rng.uniform(-1.3, 1.3, 2 * n), halfway]))).numpy()
    noisy = exact[n : 2 * n] * rng.uniform(0.5, 1.5, (n, 1)) + rng.normal(0.0, 0.05, (n, 5))
    random = rng.normal(0.0, 0.5, (CHECK_CODES - 3 * n, 5))
    return np.vstack([exact[:n], exact[2 * n :], noisy, random]).astype(np.float32)


def _open_search(path: Path) -> ctypes.CDLL:
    """The compiled search at path, loaded, its argument types set, and checked against full_search
    (bit for bit) on `_check_codes`; DamagedLibrary where it does not agree."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as e:
        raise native.DamagedLibrary(f"{path} cannot be loaded ({e})") from None
    lib.snnpb_decode.restype = ctypes.c_long
    lib.snnpb_decode.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 7
    codes = _check_codes()
    out = np.full(len(codes), np.nan, dtype=np.float32)
    left = _compiled_decode(lib, codes, out)
    out[left] = full_search(codes[left])
    wrong = int((out.view(np.uint32) != full_search(codes).view(np.uint32)).sum())
    if wrong:
        native.close_library(lib)
        raise native.DamagedLibrary(
            f"{path} decodes {wrong} of {len(codes)} test codes unlike the numpy search (full_search)"
        )
    return lib


@functools.lru_cache(maxsize=None)
def _load_search() -> ctypes.CDLL | str:
    """The compiled search, or why it cannot be used here (cached for the process)."""
    try:
        return native.load(search_kernel(), _open_search)
    except (native.NativeUnavailable, OSError) as e:
        return str(e)


def compiled_search(required: bool = False) -> ctypes.CDLL | None:
    """The compiled search (decode_search.c), built on first use; None where it cannot be built or
    fails its check (the numpy search then runs: the same bits). required: raise instead, saying why."""
    lib = _load_search()
    if isinstance(lib, str):
        if required:
            raise native.NativeUnavailable(lib)
        return None
    return lib
