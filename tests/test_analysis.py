"""The network dissection of book/choices.md, Analyses (snnpb.analysis), each on a small case with a known answer."""

import math

import numpy as np
import pytest
import torch

from snnpb.analysis import (
    AnalysedNetwork,
    behaviour_map,
    classify_distance_nodes,
    classify_nodes,
    compositionality,
    fit_offset_lines,
    fit_sc,
    fit_sinusoid,
    hue_direction_map,
    moveto_extrapolation,
    offset_direction_maps,
    one_object_vi,
    pca,
    sinusoid,
    teacher_map,
    vr_hue_direction,
)
from snnpb.interactions import ALL_INTERACTIONS, ALL_LABELS, OFFSETS_DEG
from snnpb.model import SNNPB, ModelConfig

ORIENTTO = [lab for lab in ALL_LABELS if lab.startswith("orientto")]


def compositional_concepts(seed=0, noise=0.0):
    """u = t_type + phi d + cos(psi) h_c + sin(psi) h_s (+ noise): exactly compositional when noise = 0."""
    rng = np.random.default_rng(seed)
    t_move, t_orient, d, h_c, h_s = rng.normal(size=(5, 6))
    out = {}
    for it in ALL_INTERACTIONS:
        u = (t_move if it.is_moveto else t_orient) + it.offset * d + math.cos(it.hue) * h_c + math.sin(it.hue) * h_s
        out[it.label] = u + noise * rng.normal(size=6)
    return out


# --- concept space -------------------------------------------------------------------------------


def test_exactly_compositional_concepts_score_one():
    for labels in (ALL_LABELS, ORIENTTO):
        c = compositionality(compositional_concepts(), labels)
        assert c.r2 == pytest.approx(1.0, abs=1e-9)
        assert c.r2_loo == pytest.approx(1.0, abs=1e-9)
        assert c.r2_categorical == pytest.approx(1.0, abs=1e-9)  # additive in the role fillers too
        assert c.parallelism == pytest.approx(1.0, abs=1e-9)  # every colour steps along the same d


def test_random_concepts_do_not_score():
    rng = np.random.default_rng(1)
    c = compositionality({lab: rng.normal(size=6) for lab in ALL_LABELS}, ALL_LABELS)
    assert c.r2 < 0.4 and c.r2_loo < 0.1 and c.r2_categorical_loo < 0.1
    assert abs(c.parallelism) < 0.3


def test_noise_lowers_the_score_gradually():
    scores = [compositionality(compositional_concepts(noise=s), ALL_LABELS).r2_loo for s in (0.0, 0.05, 0.5)]
    assert scores[0] > scores[1] > scores[2]
    assert scores[1] > 0.95


def test_interaction_model_captures_a_type_specific_hue_ring():
    concepts = compositional_concepts()
    extra = np.random.default_rng(2).normal(size=6)
    for it in ALL_INTERACTIONS:  # moveto gets its own hue ring direction: type x hue
        if it.is_moveto:
            concepts[it.label] = concepts[it.label] + math.cos(it.hue) * extra
    c = compositionality(concepts, ALL_LABELS)
    assert c.r2 < 0.999
    assert c.r2_interaction == pytest.approx(1.0, abs=1e-9)


def test_pca_explained_variance_sorted_and_at_most_one():
    rng = np.random.default_rng(3)
    for n in (4, 30):  # fewer rows than dimensions, and more
        x = rng.normal(size=(n, 6)) * np.array([5, 3, 2, 1, 0.5, 0.1])
        p = pca(x)
        ratio = p.explained_variance_ratio
        assert ratio.sum() <= 1 + 1e-12 and ratio.sum() == pytest.approx(1.0)
        assert np.all(np.diff(ratio) <= 1e-12) and np.all(ratio >= 0)
        assert p.cumulative(2) <= p.cumulative(3) <= 1 + 1e-12
        np.testing.assert_allclose(p.scores @ p.components + p.mean, x, atol=1e-10)  # a rotation: lossless


def test_pca_finds_the_dominant_axis():
    rng = np.random.default_rng(4)
    axis = np.array([1.0, 2.0, 0, 0, 0, -1.0]) / math.sqrt(6)
    x = rng.normal(size=(200, 1)) * 10 * axis + 0.01 * rng.normal(size=(200, 6))
    p = pca(x)
    assert p.explained_variance_ratio[0] > 0.99
    assert abs(p.components[0] @ axis) == pytest.approx(1.0, abs=1e-4)


# --- sinusoid fits -------------------------------------------------------------------------------


@pytest.mark.parametrize("a,b,c", [(0.4, 0.7, -0.1), (0.05, -2.5, 0.3), (1.2, 3.0, 0.0)])
def test_fit_sinusoid_recovers_known_parameters(a, b, c):
    psi = np.radians([240.0, 180.0, 120.0, 60.0, 30.0, 300.0])  # the six target hues
    y = sinusoid(psi, a, b, c) + 0.002 * np.random.default_rng(5).normal(size=6)
    fa, fb, fc, r = fit_sinusoid(psi, y)
    assert fa == pytest.approx(a, abs=0.01)
    assert np.angle(np.exp(1j * (fb - b))) == pytest.approx(0.0, abs=0.05)
    assert fc == pytest.approx(c, abs=0.01)
    assert 0.99 < r <= 1.0


def test_fit_sinusoid_normalises_a_negative_amplitude():
    psi = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    a, b, c, r = fit_sinusoid(psi, sinusoid(psi, -0.3, 0.2, 0.05))
    assert a == pytest.approx(0.3) and np.angle(np.exp(1j * (b - 0.2 - np.pi))) == pytest.approx(0.0, abs=1e-6)
    assert -np.pi < b <= np.pi and r == pytest.approx(1.0)


def test_fit_sinusoid_of_noise_and_of_a_constant():
    psi = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    a, b, c, r = fit_sinusoid(psi, np.full(6, 0.7))
    assert a == pytest.approx(0.0, abs=1e-9) and c == pytest.approx(0.7) and r == 1.0


def test_offset_lines():
    phi = np.array(OFFSETS_DEG, float)
    c = np.stack([0.003 * phi + 0.2, -0.001 * phi - 0.5, np.array([0.1, -0.1, 0.1, -0.1, 0.1])], axis=1)
    A, B, r = fit_offset_lines(c)
    np.testing.assert_allclose(A[:2], [0.003, -0.001], atol=1e-12)
    np.testing.assert_allclose(B[:2], [0.2, -0.5], atol=1e-12)
    np.testing.assert_allclose(r[:2], [1.0, 1.0])
    assert r[2] < 0.5


def synthetic_network():
    """A network whose pb-net reads u = [cos psi, sin psi, phi, moveto?, 0, 0] linearly, so every
    sC_ij is exactly a sinusoid over hue with c = A phi + B, with A, B and the forward drive known."""
    cfg = ModelConfig("hue-linear")
    net = SNNPB(cfg, seed=0)
    w = np.zeros(cfg.weight_shapes["w_sc_pb"])  # (2 * 13, 7): columns [1, u0..u5]
    rows = lambda i, j: i * 13 + j  # noqa: E731  sC[i, j] is row i * (1 + N_VR) + j
    # VR node #0 (j = 1): target-relevant, mirrored on the two wheels: 0.4 cos psi
    w[rows(1, 1), 1], w[rows(0, 1), 1] = 0.4, -0.4
    # VR node #1 (j = 2): offset-relevant: c = 0.5 phi[rad] on the right wheel, -0.5 phi on the left
    w[rows(1, 2), 3], w[rows(0, 2), 3] = 0.5, -0.5
    # VR node #2 (j = 3): moveto forward drive, +0.3 on both wheels
    w[rows(1, 3), 4], w[rows(0, 3), 4] = 0.3, 0.3
    with torch.no_grad():
        net.w_sc_pb.copy_(torch.as_tensor(w, dtype=torch.float32))
    concepts = {
        it.label: np.array([math.cos(it.hue), math.sin(it.hue), it.offset, float(it.is_moveto), 0, 0])
        for it in ALL_INTERACTIONS
    }
    return AnalysedNetwork(model=net, concepts=concepts, block="synthetic", name="synthetic")


def test_fit_sc_and_classification_on_a_known_network():
    net = synthetic_network()
    fits = fit_sc(net)
    assert fits.sc.shape == (6, 6, 2, 13)
    np.testing.assert_allclose(fits.a[:, 1, 1], 0.4, atol=1e-5)  # 0.4 cos psi = 0.4 sin(psi + 90 deg)
    np.testing.assert_allclose(np.angle(np.exp(1j * (fits.b[:5, 1, 1] + np.pi / 2))), 0.0, atol=1e-4)
    assert fits.A[1, 2] == pytest.approx(0.5 * math.pi / 180, rel=1e-4)  # per degree
    assert fits.r_line[1, 2] == pytest.approx(1.0, abs=1e-6)
    roles = classify_nodes(fits)
    assert roles.target == [0] and roles.offset == [1] and roles.moveto == [2]
    assert roles.moveto_forward[2] == pytest.approx(0.3, abs=1e-5)


# --- behaviour maps ------------------------------------------------------------------------------


def test_teacher_map_at_hand_checked_points():
    th30 = math.radians(30.0)
    m = teacher_map("moveto-cyan", [0.0, 30.0], [100.0, 35.0])  # (dir, dist, (vL, vR))
    v_far = 0.0045 * 100 + 0.158  # Eq. (4), r >= 36: 0.608
    np.testing.assert_allclose(m[0, 0], [v_far, v_far], atol=1e-12)
    np.testing.assert_allclose(m[1, 0], [v_far - 0.25 * th30, v_far + 0.25 * th30], atol=1e-12)  # Eq. (1)-(3)
    np.testing.assert_allclose(m[0, 1], [0.0, 0.0], atol=1e-12)  # r = 35: settled
    np.testing.assert_allclose(m[1, 1], [-0.75 * th30, 0.75 * th30], atol=1e-12)  # near branch, v_r = 0
    o = teacher_map("orientto-green+18", [0.0, 30.0], [90.0])
    np.testing.assert_allclose(o[:, 0, 1], [0.5 * (0 - math.radians(18)), 0.5 * (th30 - math.radians(18))], atol=1e-12)
    np.testing.assert_allclose(o[..., 0], -o[..., 1])  # Eq. (6)


def test_moveto_extrapolation_line():
    np.testing.assert_allclose(moveto_extrapolation([0.0]), [0.0045 * 35 + 0.158])
    np.testing.assert_allclose(
        moveto_extrapolation([-40.0, 40.0]), 0.0045 * 35 + 0.158 + 0.25 * np.radians([-40.0, 40.0])
    )


def test_one_object_vi_sees_the_object_in_the_right_sector():
    vi = one_object_vi([90.0, 90.0], [50.0, -50.0], 180.0).numpy()  # left, right
    frac = vi[:, 0::3]
    assert frac[0].argmax() == 0 and frac[1].argmax() == 8  # sector 0 is the leftmost
    assert vi[0, 1] == pytest.approx(math.cos(math.pi), abs=1e-6)  # cos(hue) of cyan


def test_behaviour_maps_shapes_and_teacher():
    net = synthetic_network()
    bm = behaviour_map(net, "orientto-cyan+0", directions_deg=[-30.0, 0.0, 30.0], distances=[60.0, 90.0])
    assert bm.network.shape == bm.teacher.shape == (3, 2, 2)
    np.testing.assert_allclose(bm.teacher[:, 0, 1], 0.5 * np.radians([-30.0, 0.0, 30.0]))
    assert np.all(np.abs(bm.network) <= 1.0)
    assert hue_direction_map(net, "orientto-cyan+0", hues_deg=[0, 90, 180], directions_deg=[0, 10]).shape == (3, 2, 2)
    maps = offset_direction_maps(net, "cyan", directions_deg=[-10.0, 10.0])
    assert sorted(maps) == sorted(OFFSETS_DEG) and maps[0][0].shape == (2, 2)


def test_vr_codes_shapes():
    net = SNNPB(ModelConfig("hue-linear"), seed=1)
    assert vr_hue_direction(net, hues_deg=[0, 180], directions_deg=[-20, 0, 20]).shape == (2, 3, 12)
    d = classify_distance_nodes(net, distances=np.arange(30.0, 131.0, 10.0))
    assert d.share.shape == (12,) and np.all((d.share >= 0) & (d.share <= 1 + 1e-9))
    assert set(d.nodes) <= set(range(12))


def test_hue_order_correlation():
    from snnpb.analysis import hue_order_correlation

    ring = {
        it.label: np.array([math.cos(it.hue), math.sin(it.hue), it.offset, float(it.is_moveto), 0, 0])
        for it in ALL_INTERACTIONS
    }  # the hue circle itself, plus offset and type axes
    assert hue_order_correlation(ring, ORIENTTO) == pytest.approx(1.0)
    assert hue_order_correlation(compositional_concepts(), ORIENTTO) > 0.5  # an ellipse: still ordered
    rng = np.random.default_rng(6)
    scores = [hue_order_correlation({lab: rng.normal(size=6) for lab in ALL_LABELS}, ORIENTTO) for _ in range(20)]
    assert abs(np.mean(scores)) < 0.3


def test_orientto_components_rebuild_an_exact_eq23_network():
    from snnpb.analysis import orientto_components

    net = synthetic_network()
    fits = fit_sc(net)
    hues, dirs = [0.0, 120.0, 240.0], [-20.0, 0.0, 20.0]
    parts = orientto_components(net, fits, "green", -18, hues_deg=hues, directions_deg=dirs)
    np.testing.assert_allclose(parts["model"], parts["network"], atol=1e-5)  # Eq. (23) holds exactly here
    vr_node1 = vr_hue_direction(net.model, hues, dirs)[..., 1]  # (3, 3): the only offset-relevant node
    np.testing.assert_allclose(parts["offset"], -18 * (0.5 * math.pi / 180) * vr_node1, atol=1e-5)  # phi A VR
