"""Recognition for the structural readings: the exact gradient through sC (tanh f_sC, tanh PB) against
autograd, the momentum rule on it, and recognition bounded in a box (exact on the quadratic)."""

import itertools

import numpy as np
import pytest
import torch

from snnpb.checkpoint import load_checkpoint
from snnpb.model import SNNPB, ModelConfig, encode_motor
from snnpb.recognition import (
    RecognitionConfig,
    SCRecognitionError,
    box_minimiser,
    quadratic_error,
    quadratic_forms,
    recognise,
    recognition_dataset,
    sc_statistics,
)

NON_QUADRATIC = [{"f_sc": "tanh"}, {"pb_transfer": "tanh"}, {"f_sc": "tanh", "pb_transfer": "tanh", "vr_bias": False}]


@pytest.fixture(scope="module")
def examples():
    return recognition_dataset(seed=4, examples=1)


@pytest.fixture(scope="module")
def shipped():
    net, _, _, _ = load_checkpoint(
        "snnpb/pretrained/block2-hue-linear-seed0.pt", setup="hue-linear", dtype=torch.float64
    )
    return net


def as_reading(net, **reading):
    return SNNPB(ModelConfig("hue-linear", **reading), dtype=torch.float64, weights=net.weights())


def direct_errors(net, dataset, u):
    """E_c(u) of every interaction by the network's forward pass over every example step (autograd flows)."""
    vi = torch.as_tensor(dataset.vision(net.config.visual_code), dtype=torch.float64)
    target = encode_motor(torch.as_tensor(dataset.speeds, dtype=torch.float64), net.config.setup)
    concepts = torch.as_tensor(dataset.step_interaction())
    present = sorted(set(concepts.tolist()))
    rows = torch.as_tensor([present.index(int(c)) for c in concepts])
    mo = net(vi, u[rows])
    per_step = ((mo - target) ** 2).sum(-1)
    return torch.stack([per_step[rows == k].mean() for k in range(len(present))])


@pytest.mark.parametrize("reading", NON_QUADRATIC, ids=["tanh-sc", "tanh-pb", "tanh-both-no-vr-bias"])
def test_the_gradient_through_sc_is_autograds(shipped, examples, reading):
    net = as_reading(shipped, **reading)
    g, h, e0, interactions = sc_statistics(net, examples)
    err = SCRecognitionError(net, g, h, e0)
    u = (
        torch.randn(len(interactions), 6, generator=torch.Generator().manual_seed(0), dtype=torch.float64) * 2
    ).requires_grad_(True)
    ref = direct_errors(net, examples, u)
    (grad_ref,) = torch.autograd.grad(ref.sum(), u)
    u = u.detach().numpy()
    np.testing.assert_allclose(err.errors(u), ref.detach().numpy(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(err.gradient(u), grad_ref.numpy(), rtol=1e-9, atol=1e-11)


def test_the_error_through_sc_is_the_quadratic_for_a_linear_network(shipped, examples):
    q, b, e0, _ = quadratic_forms(shipped, examples)
    g, h, e0_sc, _ = sc_statistics(shipped, examples)
    err = SCRecognitionError(shipped, g, h, e0_sc)
    u = torch.randn(len(q), 6, dtype=torch.float64)
    np.testing.assert_allclose(err.errors(u.numpy()), quadratic_error(q, b, e0, u).numpy(), rtol=1e-10)


@pytest.mark.parametrize("reading", NON_QUADRATIC[:2], ids=["tanh-sc", "tanh-pb"])
def test_recognition_of_a_non_quadratic_network_runs_the_momentum_rule_to_a_stationary_point(
    shipped, examples, reading
):
    net = as_reading(shipped, **reading)
    rec = recognise(net, examples, RecognitionConfig())
    assert "exact gradient through sC" in rec.method and rec.exact_optimum is None
    assert rec.curve[-1] < 0.2 * rec.curve[0]
    err = SCRecognitionError(net, *sc_statistics(net, examples)[:3])
    start, end = (np.abs(err.gradient(u)).max() for u in (np.zeros((36, 6)), rec.concept_vectors.double().numpy()))
    assert end < 3e-3 * start  # the rule has come (nearly) to rest
    assert rec.converged_gap < 1e-3


def test_the_box_minimiser_is_exact(shipped, examples):
    """Against the KKT point found by trying every set of bound coordinates (3^6 of them)."""
    q, b, e0, _ = quadratic_forms(shipped, examples)
    box = 0.5
    got = box_minimiser(q, b, box)
    assert float(got.abs().max()) <= box + 1e-12
    a, g = q[:, 1:, 1:], b[:, 1:] - q[:, 1:, 0]
    for c in range(0, len(q), 5):
        best = None
        for pattern in itertools.product((-1, 0, 1), repeat=6):
            pat = torch.tensor(pattern)
            u = torch.where(pat != 0, pat * box, torch.zeros(6, dtype=torch.float64))
            free = pat == 0
            if free.any():
                u[free] = torch.linalg.solve(a[c][free][:, free], g[c][free] - a[c][free][:, ~free] @ u[~free])
            if float(u.abs().max()) <= box + 1e-12:
                e = float(quadratic_error(q[c : c + 1], b[c : c + 1], e0[c : c + 1], u[None])[0])
                best = e if best is None else min(best, e)
        assert float(quadratic_error(q[c : c + 1], b[c : c + 1], e0[c : c + 1], got[c : c + 1])[0]) == pytest.approx(
            best, abs=1e-12
        )


def test_box_bounded_recognition_comes_to_the_box_minimiser(shipped, examples):
    rec = recognise(shipped, examples, RecognitionConfig(box=0.5))
    assert "bounded in [-0.5, 0.5]" in rec.method
    assert float(rec.concept_vectors.abs().max()) <= 0.5
    assert float(rec.concept_vectors.abs().max()) == 0.5  # the bound binds somewhere in Block 2
    assert (
        rec.converged_gap < 1e-9
    )  # E_c within 1e-9 of the box's minimum (one example: flat valleys, so u itself only to ~1e-3)
    assert torch.allclose(rec.concept_vectors.double(), rec.exact_optimum.double(), atol=3e-3)
    free = recognise(shipped, examples, RecognitionConfig(iterations=2000))
    wide = recognise(
        shipped, examples, RecognitionConfig(iterations=2000, box=1e6)
    )  # never reached: the paper's recognition
    assert torch.equal(free.concept_vectors, wide.concept_vectors)
    assert torch.allclose(
        free.exact_optimum_error, wide.exact_optimum_error, atol=1e-9
    )  # (flat valleys: the minimisers themselves may differ)


def test_box_bounds_a_non_quadratic_network_too(shipped, examples):
    rec = recognise(as_reading(shipped, pb_transfer="tanh"), examples, RecognitionConfig(iterations=500, box=0.3))
    assert float(rec.concept_vectors.abs().max()) <= 0.3


def test_the_box_is_recorded_only_where_set():
    assert "box" not in RecognitionConfig().to_dict()
    assert RecognitionConfig(box=1.0).to_dict()["box"] == 1.0
    for bad in (0, -1.0, True, "1"):
        with pytest.raises(ValueError, match="box must be a positive number"):
            RecognitionConfig(box=bad)
    np.testing.assert_equal(RecognitionConfig(**RecognitionConfig(box=2.0).to_dict()).box, 2.0)
