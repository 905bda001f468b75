"""Recognition: the quadratic-form gradient is back-propagation's, W stays frozen,
and a trained interaction's concept vector is recovered."""

import numpy as np
import pytest
import torch

from snnpb.data import DataConfig, generate_dataset
from snnpb.interactions import parse_label
from snnpb.model import SNNPB, ModelConfig, encode_motor
from snnpb.recognition import RecognitionConfig, quadratic_error, quadratic_forms, recognise

LABELS = ["moveto-cyan", "orientto-green+18", "orientto-blue-30"]


@pytest.fixture(scope="module")
def small_data():
    return generate_dataset(LABELS, seed=5, config=DataConfig(target_only=2, per_dummy_colour=1))


@pytest.mark.parametrize("setup", ["hue-linear", "rgb-linear", "hue-gaussian"])
def test_quadratic_error_and_gradient_equal_backprop(small_data, setup):
    net = SNNPB(ModelConfig(setup), seed=1, dtype=torch.float64)
    q, b, e0, its = quadratic_forms(net, small_data)
    assert [i.label for i in its] == sorted(LABELS, key=lambda l: parse_label(l).index)
    u = torch.randn(len(its), net.config.n_pb, dtype=torch.float64, requires_grad=True)
    vi = torch.as_tensor(small_data.vision(net.config.visual_code), dtype=torch.float64)
    target = encode_motor(torch.as_tensor(small_data.speeds, dtype=torch.float64), setup)
    concept = torch.as_tensor(small_data.step_interaction())
    order = {it.index: k for k, it in enumerate(its)}
    rows = torch.tensor([order[int(c)] for c in concept])
    per_step = ((net(vi, u[rows]) - target) ** 2).sum(-1)  # back-propagation through Eq. (7)-(9)
    direct = torch.stack([per_step[rows == k].mean() for k in range(len(its))])
    torch.testing.assert_close(quadratic_error(q, b, e0, u), direct, rtol=1e-9, atol=1e-12)
    (g_direct,) = torch.autograd.grad(direct.sum(), u)
    u2 = u.detach().clone().requires_grad_(True)
    (g_quad,) = torch.autograd.grad(quadratic_error(q, b, e0, u2).sum(), u2)
    torch.testing.assert_close(g_quad, g_direct, rtol=1e-8, atol=1e-12)


def test_recognition_keeps_weights_and_descends_toward_the_optimum(small_data):
    net = SNNPB(ModelConfig("hue-linear"), seed=2)
    before = {k: v.clone() for k, v in net.weights().items()}
    short = recognise(net, small_data, RecognitionConfig(iterations=300))
    rec = recognise(net, small_data, RecognitionConfig(iterations=3000))
    for k, v in net.weights().items():
        assert torch.equal(v, before[k]), f"recognition changed {k}"
    tail = rec.curve[len(rec.curve) // 10 :]  # momentum may overshoot briefly at the start
    assert np.all(np.diff(tail) <= 1e-12), "the averaged error must keep falling"
    assert torch.all(rec.error <= short.error + 1e-12)
    assert torch.all(rec.exact_optimum_error <= rec.error + 1e-9), "the least-squares optimum is the minimum"


def test_recognition_recovers_a_trained_concept_vector():
    """Make targets with a known u*: recognition from zero must find it again."""
    data = generate_dataset(["orientto-cyan+0"], seed=3, config=DataConfig(target_only=4, per_dummy_colour=0))
    net = SNNPB(ModelConfig("hue-linear"), seed=4, dtype=torch.float64)
    u_true = torch.tensor([0.3, -0.2, 0.1, 0.05, -0.15, 0.25], dtype=torch.float64)
    with torch.no_grad():
        teach = net.forward(torch.as_tensor(data.vision("hue"), dtype=torch.float64), u_true)
    data.speeds = teach.numpy().astype(np.float32)  # the network's own behaviour as the examples
    rec = recognise(net, data, RecognitionConfig(iterations=20000, alpha=8.0))
    torch.testing.assert_close(rec.exact_optimum[0], u_true, rtol=0, atol=1e-4)
    assert float(rec.error[0]) < 1e-6


def test_divergence_is_reported(small_data):
    net = SNNPB(ModelConfig("hue-linear"), seed=2)
    with pytest.raises(FloatingPointError, match="iteration"):
        recognise(net, small_data, RecognitionConfig(iterations=500, alpha=1e6), stabilise=False)


@pytest.mark.parametrize("side", [0.99, 1.01])
def test_the_stability_bound_is_where_the_momentum_rule_stops_converging(side):
    """On E(u) = lam/2 u^2 the rule converges just below alpha = 2 (2 - eta) / (eta lam) and
    diverges just above it; stable_alpha keeps the first and lowers the second below the bound."""
    from snnpb.recognition import STABLE_FRACTION, momentum_descent, stable_alpha

    lam, eta = torch.tensor([7.0], dtype=torch.float64), 0.1
    bound = 2 * (2 - eta) / (eta * 7.0)
    u, _, _ = momentum_descent(
        lambda u: lam * (u - 1.0), torch.zeros(1, 1, dtype=torch.float64), 3000, side * bound, eta
    )
    assert (abs(float(u) - 1.0) < 1e-6) == (side < 1), f"alpha = {side} x bound"
    chosen = float(stable_alpha(lam, side * bound, eta)[0])
    assert chosen == (side * bound if side < 1 else pytest.approx(STABLE_FRACTION * bound))
    u, _, _ = momentum_descent(lambda u: lam * (u - 1.0), torch.zeros(1, 1, dtype=torch.float64), 3000, chosen, eta)
    assert abs(float(u) - 1.0) < 1e-9


def test_a_stiff_network_is_recognised_with_a_lowered_alpha_the_rest_unchanged(small_data):
    """Scaled-up readout weights make some E_c too stiff for alpha = 2 (as in some Gaussian-code
    Block 2 networks): recognition lowers alpha for those interactions only, reaches the exact
    optimum and says so; a network within the bound gets the configured alpha, bit for bit."""
    from snnpb.recognition import momentum_descent, quadratic_forms

    config = RecognitionConfig(iterations=3000)
    net = SNNPB(ModelConfig("hue-gaussian"), seed=3, dtype=torch.float64)
    plain = recognise(net, small_data, config)
    assert plain.lowered_alpha is None and "lowered" not in plain.method
    q, b, _, _ = quadratic_forms(net, small_data)
    grad = lambda u: (
        2.0 * (torch.einsum("ckl,cl->ck", q, torch.cat([torch.ones(len(u), 1, dtype=u.dtype), u], 1)) - b)[:, 1:]
    )
    by_hand, _, _ = momentum_descent(grad, torch.zeros(len(q), net.config.n_pb, dtype=torch.float64), 3000, 2.0, 0.1)
    assert torch.equal(plain.concept_vectors, by_hand), "within the bound: the configured alpha, unchanged"

    lam = torch.linalg.eigvalsh(2 * q[:, 1:, 1:])[:, -1]  # (C,) stiffest curvature of each E_c
    bound = 2 * (2 - 0.1) / (0.1 * 2.0)  # the largest curvature alpha = 2 converges on
    with torch.no_grad():
        net.w_sc_pb.mul_(float(torch.sqrt(1.5 * bound / lam.max())))  # curvature x scale^2: the stiffest 1.5x over
    with pytest.raises(FloatingPointError):
        recognise(net, small_data, config, stabilise=False)
    rec = recognise(net, small_data, config)
    assert rec.lowered_alpha and all(0 < a < 2.0 for a in rec.lowered_alpha.values())
    assert len(rec.lowered_alpha) == int((lam * 1.5 * bound / lam.max() > bound).sum()), "only the stiff ones"
    assert "alpha lowered" in rec.method
    torch.testing.assert_close(rec.concept_vectors, rec.exact_optimum, rtol=0, atol=1e-6)


def test_one_momentum_loop_for_every_network():
    """momentum_descent is Eq. (13)-(14) by hand, on numpy and torch alike, and leaves its start alone."""
    from snnpb.recognition import momentum_descent

    target = np.array([[1.0, -2.0], [0.5, 0.0]])
    grad = lambda u: 2.0 * (u - target)  # E_c = |u_c - target_c|^2
    u0 = np.zeros((2, 2))
    u, curve, mark = momentum_descent(
        grad, u0, 3, alpha=0.5, eta=0.2, errors=lambda u: ((u - target) ** 2).sum(-1), curve_every=2
    )
    d, x = np.zeros_like(u0), u0.copy()
    for _ in range(3):
        d = 0.8 * d + 0.2 * (-grad(x))
        x = x + 0.5 * d
    np.testing.assert_allclose(u, x, rtol=0, atol=1e-15)
    assert np.all(u0 == 0) and len(curve) == 3  # iterations 0, 2 and the last
    ut, _, _ = momentum_descent(
        lambda u: 2.0 * (u - torch.as_tensor(target)), torch.zeros(2, 2, dtype=torch.float64), 3, 0.5, 0.2
    )
    np.testing.assert_array_equal(ut.numpy(), u)


def test_the_snnpb_has_an_exact_optimum_the_method_is_named(small_data):
    net = SNNPB(ModelConfig("hue-linear"), seed=2)
    rec = recognise(net, small_data, RecognitionConfig(iterations=50))
    assert rec.exact_optimum is not None and rec.exact_optimum.shape == rec.concept_vectors.shape
    assert "from u = 0, 50 iterations" in rec.method
    assert rec.converged_gap == pytest.approx(float((rec.error - rec.exact_optimum_error).max()))
