"""Algorithm 1 (Eq. 10-16): exact gradients, the momentum rule, divergence guard, reproducibility."""

import numpy as np
import pytest
import torch

from snnpb.checkpoint import load_checkpoint, save_result
from snnpb.engines.blocked import BlockedGradients
from snnpb.learning import (
    ADAM_OPTIMISER,
    WEIGHT_NAMES,
    PaperMomentum,
    TrainConfig,
    TrainingDiverged,
    autograd_error,
    autograd_error_and_gradients,
    train,
)
from snnpb.model import SNNPB, ModelConfig, encode_motor, init_weights

QUIET = dict(progress=False)


def problem(setup="hue-linear", s=900, n_concepts=4, seed=0, dtype=torch.float64, shuffle=True):
    """A learnable synthetic problem: targets made by a random 'teacher' sNNPB, one u_i per concept."""
    cfg = ModelConfig(setup)
    g = torch.Generator().manual_seed(seed)
    vi = torch.rand(s, cfg.n_vi, generator=g, dtype=dtype) * (torch.rand(s, cfg.n_vi, generator=g) < 0.4)
    concept = torch.arange(s) % n_concepts if shuffle else torch.arange(s) * n_concepts // s
    teacher = SNNPB(cfg, seed=seed + 100, dtype=dtype)
    with torch.no_grad():
        for p in teacher.parameters():
            p.mul_(15)
        u = torch.randn(n_concepts, cfg.n_pb, generator=g, dtype=dtype) * 0.5
        speeds = teacher(vi, u[concept]).clamp(-1, 1) if cfg.n_mo == 2 else None
    if speeds is None:  # Gaussian setup: code the speeds a linear teacher would give
        lin = SNNPB(ModelConfig("hue-linear"), seed=seed + 100, dtype=dtype)
        with torch.no_grad():
            for p in lin.parameters():
                p.mul_(15)
            speeds = lin(vi, u[concept]).clamp(-1, 1)
    return cfg, vi, encode_motor(speeds, setup), concept, n_concepts


def random_point(cfg, n_concepts, dtype=torch.float64, seed=1):
    w = {k: v * 8 for k, v in init_weights(cfg, seed, dtype).items()}  # away from the small initial values
    u = torch.randn(n_concepts, cfg.n_pb, generator=torch.Generator().manual_seed(seed), dtype=dtype)
    return w, u


@pytest.mark.parametrize("setup", ["hue-linear", "rgb-linear", "hue-gaussian"])
@pytest.mark.parametrize("threads,block_size,per_pass", [(1, 0, 8), (2, 64, 3), (3, 100, 1)])
def test_blocked_gradients_equal_autograd(setup, threads, block_size, per_pass):
    cfg, vi, mo, concept, nc = problem(setup, s=700, n_concepts=5)
    concept = concept.clone()
    concept[concept == 3] = 4  # concept 3 has no samples: its gradient must be exactly zero
    w, u = random_point(cfg, nc)
    scale = 1.0 / len(vi)
    e_ref, gw_ref, gu_ref = autograd_error_and_gradients(w, u, vi, mo, concept, cfg.n_mo, scale)
    with BlockedGradients(
        vi.numpy(), mo.numpy(), concept.numpy(), nc, cfg, np.float64, threads, block_size, per_pass
    ) as bg:
        e, gw, gu = bg.error_and_gradients(*[w[k].numpy() for k in WEIGHT_NAMES], u.numpy(), scale)
    assert e == pytest.approx(e_ref, rel=1e-12)
    for k, g in zip(WEIGHT_NAMES, gw):
        np.testing.assert_allclose(g, gw_ref[k].numpy(), rtol=1e-10, atol=1e-13, err_msg=k)
    np.testing.assert_allclose(gu, gu_ref.numpy(), rtol=1e-10, atol=1e-13)
    assert np.all(gu[3] == 0)


def test_gradients_match_finite_differences():
    cfg, vi, mo, concept, nc = problem("hue-gaussian", s=300, n_concepts=3)
    w, u = random_point(cfg, nc)
    scale = 1.0 / len(vi)
    with BlockedGradients(vi.numpy(), mo.numpy(), concept.numpy(), nc, cfg, np.float64, 1) as bg:
        params = [w[k].numpy().copy() for k in WEIGHT_NAMES] + [u.numpy().copy()]
        _, gw, gu = bg.error_and_gradients(*params, scale)
        grads = list(gw) + [gu]
        rng = np.random.default_rng(0)
        for p, g in zip(params, grads):  # every group: w_h_vi, w_vr_h, w_sc_pb and the u_i
            for _ in range(4):
                idx = tuple(rng.integers(0, n) for n in p.shape)
                old, h = p[idx], 1e-6
                p[idx] = old + h
                ep = bg.error_and_gradients(*params, scale)[0]
                p[idx] = old - h
                em = bg.error_and_gradients(*params, scale)[0]
                p[idx] = old
                assert g[idx] == pytest.approx((ep - em) / (2 * h), rel=1e-5, abs=1e-9)


def test_momentum_rule_by_hand():
    """Eq. (13)-(16) with alpha = 2, eta = 0.1 on x = 1 with gradients 0.5 then 0.2."""
    x = np.array([1.0])
    opt = PaperMomentum([x], [2.0], [0.1])
    opt.step([np.array([0.5])])  # Delta = 0.9*0 + 0.1*(-0.5) = -0.05;  x = 1 + 2*(-0.05) = 0.9
    assert opt.deltas[0][0] == pytest.approx(-0.05) and x[0] == pytest.approx(0.9)
    opt.step([np.array([0.2])])  # Delta = 0.9*(-0.05) + 0.1*(-0.2) = -0.065;  x = 0.9 - 0.13 = 0.77
    assert opt.deltas[0][0] == pytest.approx(-0.065) and x[0] == pytest.approx(0.77)


def test_two_iterations_of_algorithm_1_by_hand():
    """train() against the update written out with autograd gradients at W^0 and W^1."""
    cfg, vi, mo, concept, nc = problem(s=200, n_concepts=3)
    tc = TrainConfig(iterations=2, alpha_w=1.5, eta_w=0.2, alpha_u=3.0, eta_u=0.3, dtype="float64", seed=4, **QUIET)
    res = train(vi, mo, concept, cfg, tc)
    scale = 1.0 / len(vi)
    w0 = init_weights(cfg, 4, torch.float64)
    u0 = torch.zeros(nc, cfg.n_pb, dtype=torch.float64)
    _, gw0, gu0 = autograd_error_and_gradients(w0, u0, vi, mo, concept, cfg.n_mo, scale)
    dw1 = {k: 0.2 * -gw0[k] for k in w0}  # Delta W^1 = (1-eta) 0 + eta deltaW
    w1 = {k: w0[k] + 1.5 * dw1[k] for k in w0}
    du1 = 0.3 * -gu0
    u1 = u0 + 3.0 * du1
    _, gw1, gu1 = autograd_error_and_gradients(w1, u1, vi, mo, concept, cfg.n_mo, scale)
    w2 = {k: w1[k] + 1.5 * (0.8 * dw1[k] + 0.2 * -gw1[k]) for k in w0}
    u2 = u1 + 3.0 * (0.7 * du1 + 0.3 * -gu1)
    for k in w0:
        torch.testing.assert_close(res.model.weights()[k], w2[k], rtol=1e-10, atol=1e-13)
    torch.testing.assert_close(res.concept_vectors, u2, rtol=1e-10, atol=1e-13)
    e2 = float(autograd_error(w2, u2, vi, mo, concept, cfg.n_mo, scale))
    assert res.final_error == pytest.approx(e2, rel=1e-10)
    assert list(res.curve_iterations) == [0, 2] and res.metadata["error_normalisation"] == "mean"


def test_blocked_and_autograd_engines_agree():
    cfg, vi, mo, concept, nc = problem("hue-gaussian", s=400, n_concepts=3)
    runs = [
        train(vi, mo, concept, cfg, TrainConfig(iterations=15, dtype="float64", engine=e, **QUIET))
        for e in ("blocked", "autograd")
    ]
    for k in WEIGHT_NAMES:
        torch.testing.assert_close(runs[0].model.weights()[k], runs[1].model.weights()[k], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(runs[0].curve_error, runs[1].curve_error, rtol=1e-10)


def test_training_decreases_the_error():
    cfg, vi, mo, concept, nc = problem(s=1500, n_concepts=4, dtype=torch.float32, shuffle=False)
    res = train(vi, mo, concept, cfg, TrainConfig(iterations=1500, record_every=50, **QUIET))
    e = res.curve_error
    assert e[-1] < 0.3 * e[0], f"error only went from {e[0]:.4f} to {e[-1]:.4f}"
    assert res.metadata["optimiser"].startswith("paper") and res.concept_vectors.abs().max() > 0
    adam = train(vi, mo, concept, cfg, TrainConfig(iterations=300, optimiser="adam", **QUIET))
    assert adam.metadata["optimiser"] == ADAM_OPTIMISER == "adam (deviation from the paper)"
    assert adam.curve_error[-1] < 0.3 * adam.curve_error[0]


def test_divergence_stops_with_the_iteration_named():
    cfg, vi, mo, concept, nc = problem(s=200, n_concepts=2, dtype=torch.float32)
    with pytest.raises(TrainingDiverged, match=r"diverged at iteration \d+ of 50: error E = (nan|inf|[0-9.e+]+)"):
        train(vi, mo, concept, cfg, TrainConfig(iterations=50, alpha_w=1e5, alpha_u=1e5, **QUIET))


def test_same_seed_bit_identical_other_seed_different():
    cfg, vi, mo, concept, nc = problem(s=3000, n_concepts=3, dtype=torch.float32)
    tc = TrainConfig(iterations=40, threads=2, block_size=256, seed=3, **QUIET)
    a, b = train(vi, mo, concept, cfg, tc), train(vi, mo, concept, cfg, tc)
    c = train(vi, mo, concept, cfg, TrainConfig(iterations=40, threads=2, block_size=256, seed=4, **QUIET))
    for k in WEIGHT_NAMES:
        assert torch.equal(a.model.weights()[k], b.model.weights()[k])
        assert not torch.equal(a.model.weights()[k], c.model.weights()[k])
    assert torch.equal(a.concept_vectors, b.concept_vectors)
    assert np.array_equal(a.curve_error, b.curve_error)


def test_inputs_checked():
    cfg, vi, mo, concept, nc = problem(s=100, n_concepts=2)
    with pytest.raises(ValueError, match="mo_target"):
        train(vi, mo[:, :1], concept, cfg, TrainConfig(iterations=1, **QUIET))
    with pytest.raises(ValueError, match="concept_index"):
        train(vi, mo, concept - 1, cfg, TrainConfig(iterations=1, **QUIET))
    with pytest.raises(ValueError, match=r"\(S, 36\)"):
        train(vi, mo, concept, ModelConfig("rgb-linear"), TrainConfig(iterations=1, **QUIET))
    with pytest.raises(ValueError, match="optimiser"):
        TrainConfig(optimiser="sgd")


def test_result_checkpoint_round_trip(tmp_path):
    cfg, vi, mo, concept, nc = problem(s=200, n_concepts=2, dtype=torch.float32)
    res = train(vi, mo, concept, cfg, TrainConfig(iterations=5, **QUIET), labels=["moveto-blue", "moveto-cyan"])
    path = save_result(tmp_path / "b.pt", res, block="test")
    net, u, meta, curve = load_checkpoint(path, "hue-linear")
    assert torch.equal(u, res.concept_vectors)
    assert meta["iterations"] == 5 and meta["optimiser"] == res.metadata["optimiser"]
    assert meta["final_error"] == pytest.approx(res.final_error)
    assert meta["interactions"] == ["moveto-blue", "moveto-cyan"] and meta["seed"] == 0
    assert np.array_equal(curve["error"].numpy(), res.curve_error)
