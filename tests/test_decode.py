"""The fast Gaussian decoding gives exactly what the 2001-point search gave, input by input, in
numpy and in its compiled search (decode_search.c)."""

import ctypes
import dataclasses
import math

import numpy as np
import pytest
import torch

from snnpb import decoder, native
from snnpb.decoder import DECODE_GRID, decode_gaussian, gaussian_code
from snnpb.model import decode_motor


def reference_decode(g: torch.Tensor, chunk: int = 8192) -> torch.Tensor:
    """The search over all 2001 grid points, written out: squared distances less |g|^2,
    |G|^2 - 2 (((g0 G0 + g1 G1) + g2 G2) + g3 G3) + g4 G4, element by element in this order (the
    order the kit fixes), the first smallest, and the parabola through it and its neighbours."""
    g = torch.as_tensor(g)
    dtype = g.dtype if g.is_floating_point() else torch.float32
    flat = g.reshape(-1, 5).to(dtype).detach().numpy()
    v = torch.linspace(-1.0, 1.0, DECODE_GRID, dtype=torch.float64)
    grid = gaussian_code(v)  # (K, 5) float64, rounded to dtype below
    np_dtype = flat.dtype
    grid_v, grid_g, grid_g2 = (
        v.numpy().astype(np_dtype),
        grid.numpy().astype(np_dtype),
        (grid * grid).sum(-1).numpy().astype(np_dtype),
    )
    step = 2.0 / (DECODE_GRID - 1)
    out = np.empty(flat.shape[0], dtype=np_dtype)
    for a in range(0, flat.shape[0], chunk):
        x = flat[a : a + chunk]
        dot = x[:, 0:1] * grid_g[:, 0]
        for c in range(1, 5):
            dot = dot + x[:, c : c + 1] * grid_g[:, c]
        d2 = grid_g2 + dot * np_dtype.type(-2.0)
        k = np.clip(d2.argmin(1), 1, DECODE_GRID - 2)
        rows = np.arange(x.shape[0])
        lo, mid, hi = d2[rows, k - 1], d2[rows, k], d2[rows, k + 1]
        curv = lo - 2.0 * mid + hi
        with np.errstate(invalid="ignore", divide="ignore"):
            shift = np.clip(np.where(curv > 0, 0.5 * (lo - hi) / curv, 0.0), -1.0, 1.0)
        out[a : a + chunk] = np.clip(grid_v[k] + shift * step, -1.0, 1.0)
    return torch.from_numpy(out).reshape(g.shape[:-1])


def hard_codes(n: int, seed: int, dtype=torch.float32) -> torch.Tensor:
    """Codes of every kind a network may output, near-ties included: (many, 5)."""
    gen = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.rand(*s, generator=gen, dtype=torch.float64)
    rn = lambda *s: torch.randn(*s, generator=gen, dtype=torch.float64)
    grid_v = torch.linspace(-1.0, 1.0, DECODE_GRID, dtype=torch.float64)
    v = 2.2 * r(n) - 1.1  # partly outside [-1, 1]
    j = torch.randint(0, DECODE_GRID - 1, (n,), generator=gen)
    v1, v2 = 2 * r(n) - 1, 2 * r(n) - 1
    parts = [
        gaussian_code(v),  # exact codes
        gaussian_code(grid_v[j]),  # exactly on grid points
        gaussian_code(0.5 * (grid_v[j] + grid_v[j + 1])),  # halfway between two grid points: a tie
        gaussian_code(v) + 1e-4 * rn(n, 5),
        gaussian_code(v) + 0.05 * rn(n, 5),
        gaussian_code(v) + 0.4 * rn(n, 5),  # as far from the curve as trained networks' outputs
        0.5 * (gaussian_code(v1) + gaussian_code(v2)),  # equidistant from two far points: near-ties
        0.5 * (gaussian_code(v1) + gaussian_code(v2)) + 1e-6 * rn(n, 5),
        1.6 * r(n, 5) - 0.2,
        3.0 * rn(n, 5),  # far outside the code range
        50.0 * rn(n, 5),
        torch.zeros(1, 5),
        torch.full((1, 5), -1.0),
        torch.full((1, 5), 1e6),
    ]
    return torch.cat(parts).to(dtype)


COMPILED = pytest.param(
    "compiled",
    marks=pytest.mark.skipif(decoder.compiled_search() is None, reason="no C compiler: the numpy search only"),
)
SEARCHES = ["numpy", COMPILED]  # each claim of equality holds for both searches


@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_decode_equals_the_full_search(dtype, search):
    x = hard_codes(8000, seed=1, dtype=dtype)
    fast, ref = decode_gaussian(x, search=search), reference_decode(x)
    assert fast.dtype == ref.dtype == dtype
    assert torch.equal(fast, ref), f"{(fast != ref).sum().item()} of {len(x)} codes decode differently"


@pytest.mark.parametrize("search", SEARCHES)
def test_near_ties_pick_the_same_grid_point(search):
    # a code equidistant (up to rounding) from two grid points: which one wins is decided by the
    # last bits of the distances, and the fast search must decide it the same way
    x = hard_codes(5000, seed=2)[2 * 5000 : 3 * 5000]  # the halfway codes
    fast, ref = decode_gaussian(x, search=search), reference_decode(x)
    assert torch.equal(fast, ref)
    assert len(set(fast.tolist())) > 1000  # many different grid points tried
    _, grid_g_t, grid_g2 = decoder.decode_grid(torch.float32)
    d2 = decoder.grid_distances(x.numpy(), grid_g_t, grid_g2)
    ties = (d2 == d2.min(1, keepdims=True)).sum(1) > 1
    assert ties.sum() > 100  # exact ties of the full search's distances: the first grid point wins


def test_a_wrong_grid_point_is_seen():
    # the equality above is not vacuous: moving the pick by one grid point changes the decoded values
    x = hard_codes(500, seed=10)[:500]
    ref = reference_decode(x)
    pick = decoder.pick
    try:
        decoder.pick = lambda d2, start, grid_v, **kw: pick(d2, start + 1, grid_v, **kw)
        assert (decode_gaussian(x, search="numpy") != ref).float().mean() > 0.9
    finally:
        decoder.pick = pick


@pytest.mark.parametrize("search", SEARCHES)
def test_unusual_inputs(search):
    x = hard_codes(200, seed=3)
    bad = torch.tensor([[math.nan, 0, 0, 0, 0], [math.inf, 0, 0, 0, 0], [-math.inf, 1, 1, 1, 1]])
    for y in (torch.cat([x, bad]), x[:200].reshape(4, -1, 5)[:, :7], x[:0], x[:1]):
        fast, ref = decode_gaussian(y, search=search), reference_decode(y)
        assert fast.shape == ref.shape == y.shape[:-1]
        assert torch.equal(fast.nan_to_num(7.0), ref.nan_to_num(7.0))


def test_codes_that_require_a_gradient():
    x = hard_codes(50, seed=8)[250:300].requires_grad_()
    fast, ref = decode_gaussian(x), reference_decode(x)
    assert torch.equal(fast, ref) and fast.requires_grad
    fast.sum().backward()
    assert x.grad is not None and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_any_batch_any_chunk_the_same_bits(dtype, search):
    # a code's decoded value depends on that code alone: decoded alone, in a short last chunk, in
    # any split of the batch or in another order, it is the same number
    x = hard_codes(300, seed=7, dtype=dtype)
    whole = decode_gaussian(x, search=search)
    assert torch.equal(whole, reference_decode(x))
    for n, chunk in ((1, 8192), (2, 8192), (3, 8192), (5, 8192), (9, 8), (17, 8), (300, 7)):
        assert torch.equal(decode_gaussian(x[:n], chunk=chunk, search=search), whole[:n]), (n, chunk)
    perm = torch.randperm(len(x), generator=torch.Generator().manual_seed(0))
    assert torch.equal(decode_gaussian(x[perm], search=search), whole[perm])
    parts = torch.cat([decode_gaussian(p, search=search) for p in torch.tensor_split(x, [1, 4, 77, 1000])])
    assert torch.equal(parts, whole)


def test_every_tier_of_windows_is_used_and_exact():
    # codes far from the curve leave wider spans open: each tier of every search meets some of them
    x = hard_codes(3000, seed=9)
    x = torch.cat(
        [x, 0.05 * torch.randn(300, 5, generator=torch.Generator().manual_seed(3))]
    )  # near zero: open everywhere
    mid, fine, wide = [], [], []
    spies = {
        "_any_order_distances": lambda f: lambda x, tab: mid.append(tab.shape[1]) or f(x, tab),
        "_fixed_order_distances": lambda f: lambda x, tab: fine.append(tab.shape[2]) or f(x, tab),
        "_decode_windows": lambda f: lambda x, start, width: wide.append(width) or f(x, start, width),
    }
    saved = {name: getattr(decoder, name) for name in spies}
    try:
        for name, spy in spies.items():
            setattr(decoder, name, spy(saved[name]))
        assert torch.equal(decode_gaussian(x, search="numpy"), reference_decode(x))
    finally:
        for name, f in saved.items():
            setattr(decoder, name, f)
    whole = (decoder.DECODE_GRID - 1) // decoder.MID_STRIDE + 1
    assert sorted(set(mid)) == [
        min((k + 2) * decoder.DECODE_STRIDE // decoder.MID_STRIDE + 1, whole) for k in decoder.MID_SPANS
    ], mid
    assert sorted(set(fine)) == [decoder.MID_STRIDE * (k + 2) + 3 for k in decoder.FINE_SPANS], fine
    assert sorted(wide) == [decoder.DECODE_STRIDE * (k + 2) + 3 for k in decoder.DECODE_SPANS], wide
    for spans in (decoder.MID_SPANS, decoder.FINE_SPANS, decoder.DECODE_SPANS):
        assert np.all(np.diff(spans) > 0)
    assert (
        decoder.MID_SPANS[-1] == (decoder.DECODE_GRID - 1) // decoder.DECODE_STRIDE
    )  # every coarse span meets the second search


def test_the_coarse_search_does_the_work():
    # few network-like codes may fall back to the full search, or nothing was gained
    full = decoder.full_search
    codes = hard_codes(2000, seed=4)
    try:
        for part, most in ((4, 0.01), (5, 0.1)):  # 0.05 and 0.4 from the curve (trained networks: ~0.4)
            calls = []
            decoder.full_search = lambda x, *a, calls=calls: calls.append(len(x)) or full(x, *a)
            decode_gaussian(codes[part * 2000 : (part + 1) * 2000], search="numpy")
            assert sum(calls) <= most * 2000, (part, sum(calls))
    finally:
        decoder.full_search = full


def test_near_zero_codes_avoid_the_full_search():
    # an untrained network's outputs are near zero: every coarse point stays open, yet the second
    # search (every 4th point of the grid) rules out most of it, so few codes take the full search
    full = decoder.full_search
    codes = 0.1 * torch.rand(5000, 5, generator=torch.Generator().manual_seed(8)) - 0.05
    calls = []
    try:
        decoder.full_search = lambda x, *a: calls.append(len(x)) or full(x, *a)
        got = decode_gaussian(codes, search="numpy")
    finally:
        decoder.full_search = full
    assert sum(calls) <= 0.05 * len(codes), sum(calls)
    assert torch.equal(got, reference_decode(codes))


def test_motor_decoding_of_a_network_output():
    mo = torch.cat([hard_codes(300, seed=5)[:3000], hard_codes(300, seed=6)[:3000]], dim=1)
    speeds = decode_motor(mo, "hue-gaussian")
    assert torch.equal(speeds, torch.stack([reference_decode(mo[:, :5]), reference_decode(mo[:, 5:])], dim=-1))


def test_a_shipped_gaussian_network_gives_its_shipped_cells_again():
    # the decoding drives the robots: a shipped hue-gaussian network, recognised and tested again
    # on four interactions' scenes, passes the scenes its shipped table says (within two scenes of
    # 280, for another CPU's last bits)
    import json

    from snnpb.checkpoint import load_checkpoint
    from snnpb.imitation import ImitationConfig, imitation_test, network_policy_for
    from snnpb.recognition import recognise, recognition_dataset
    from snnpb.reproduction import PRETRAINED

    name = "block4-hue-gaussian-seed0"
    net = load_checkpoint(PRETRAINED / f"{name}.pt")[0]
    shipped = json.loads((PRETRAINED / f"{name}.json").read_text())
    u = recognise(net, recognition_dataset(seed=shipped["seed"])).concept_vectors
    labels = ["moveto-green", "orientto-yellow-30", "orientto-blue-18", "orientto-orange+0"]
    table = imitation_test(
        network_policy_for(net, u),
        ImitationConfig(scenes=shipped["scenes"]),
        seed=shipped["seed"],
        interactions=labels,
        jobs=2,
    )
    for label in labels:
        assert abs(table.cell(label) - shipped["cells"][label]["success"]) <= 2 / 280 + 1e-4, label


def broken_search(tmp_path, monkeypatch, old: str, new: str):
    """The compiled search built from a copy of decode_search.c with `old` replaced by `new`."""
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path / "cache"))
    source = decoder.SEARCH_SOURCE.read_text()
    assert old in source
    copy = tmp_path / "decode_search.c"
    copy.write_text(source.replace(old, new))
    kernel = dataclasses.replace(decoder.search_kernel(), source=copy)
    return native.build(kernel)


@pytest.mark.skipif(decoder.compiled_search() is None, reason="no C compiler")
@pytest.mark.parametrize(
    "old, new, codes",
    [
        ("k = clamp(k, 1, K - 2);", "k = clamp(k + 1, 1, K - 2);", slice(0, 4000)),  # one grid point off
        ("k = d[p] < d[k] ? p : k;", "k = d[p] <= d[k] ? p : k;", slice(10000, 15000)),  # the last on ties
    ],
    ids=["a-wrong-grid-point", "ties-to-the-last"],
)
def test_a_compiled_search_that_decodes_otherwise_is_refused(tmp_path, monkeypatch, old, new, codes):
    # the equalities above have teeth for the compiled search too: a copy that is one grid point
    # off, or that breaks exact ties the other way, decodes the hard codes otherwise, and the
    # check made when a library is loaded (against full_search) refuses it
    path = broken_search(tmp_path, monkeypatch, old, new)
    lib = ctypes.CDLL(str(path))
    lib.snnpb_decode.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 7
    x = hard_codes(5000, seed=2)[codes].numpy()
    out = np.full(len(x), np.nan, dtype=np.float32)
    left = decoder._compiled_decode(lib, x, out)
    out[left] = decoder.full_search(x[left])
    wrong = (out != reference_decode(torch.from_numpy(x)).numpy()).sum()
    assert wrong > (0.8 * len(x) if "+ 1" in new else 50), wrong  # (codes beyond [-1, 1] clip alike)
    with pytest.raises(native.DamagedLibrary, match=r"decodes \d+ of 1000 test codes unlike the numpy search"):
        decoder._open_search(path)


def test_without_a_compiler_the_numpy_search_decodes_the_same(tmp_path, monkeypatch):
    # no C compiler (or none that runs): "auto" decodes in numpy, to the same bits; "compiled"
    # says in one line why it cannot, and what to do instead
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    x = hard_codes(300, seed=11)
    decoder._load_search.cache_clear()
    try:
        assert decoder.compiled_search() is None
        assert torch.equal(decode_gaussian(x), reference_decode(x))
        with pytest.raises(native.NativeUnavailable, match="does not run") as e:
            decode_gaussian(x, search="compiled")
        assert "\n" not in str(e.value)
        monkeypatch.setenv("SNNPB_DECODER", "compiled")
        with pytest.raises(native.NativeUnavailable):
            decode_gaussian(x)
    finally:
        decoder._load_search.cache_clear()
