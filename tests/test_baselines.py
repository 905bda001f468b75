"""First-order baselines (snnpb.baselines): first order, exact gradients, checkpoints, recognition."""

import json

import numpy as np
import pytest
import torch

from snnpb import baselines as bl
from snnpb.checkpoint import load_checkpoint, save_result
from snnpb.learning import TrainConfig
from snnpb.model import SNNPB, ModelConfig, init_weights
from snnpb.recognition import RecognitionConfig
from snnpb.reproduction import load_results, network_name

RNG = np.random.default_rng(0)


def _toy(n_seq=6, lengths=None, seed=0):
    """Random sequences: VI (S, 27), targets (S, 2), concept (S,), lengths (Q,)."""
    rng = np.random.default_rng(seed)
    lengths = np.asarray(lengths if lengths is not None else rng.integers(2, 8, n_seq))
    s = int(lengths.sum())
    concept = np.repeat(np.arange(len(lengths)) % 3, lengths)
    return rng.uniform(0, 1, (s, 27)), rng.uniform(-1, 1, (s, 2)), concept, lengths


def _scaled_weights(net, factor=5.0):
    return {k: v.detach() * factor for k, v in net._w().items()}


def test_nnpb_is_first_order_pb_only_shifts_the_hidden_bias():
    """u enters the NNPB only as an additive bias of H: MO(vi, u) equals the output for u = 0 of
    a net whose H bias is shifted by w_H<-PB u, and the readout VR -> MO has no PB input."""
    net = bl.FirstOrderPB(bl.BaselineConfig("nnpb"), seed=3, dtype=torch.float64)
    with torch.no_grad():
        net.w_h_in.mul_(10.0)
    vi = torch.rand(50, 27, dtype=torch.float64)
    u1, u2 = torch.randn(6, dtype=torch.float64), torch.randn(6, dtype=torch.float64)
    mo1, mo2 = net.forward_samples(vi, u1), net.forward_samples(vi, u2)
    assert (mo1 - mo2).abs().max() > 1e-3, "u must change the output"
    c = net.config
    w_pb = net.w_h_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb]
    shifted = {k: v.detach().clone() for k, v in net._w().items()}
    shifted["w_h_in"][:, 0] += w_pb.detach() @ u1
    assert torch.allclose(net.forward_samples(vi, torch.zeros(6, dtype=torch.float64), shifted), mo1, atol=1e-12)
    # the readout: same H, any u -> the same MO (no PB weights after H)
    h = net.hidden_step(vi, u1.expand(50, -1))
    assert torch.equal(net.readout(h), mo1)
    assert set(dict(net.named_parameters())) == set(bl.BASELINE_WEIGHT_NAMES)
    assert tuple(net.w_mo_vr.shape) == (c.n_mo, 1 + c.n_vr)  # one readout, no PB dimension
    # without PB -> H weights, u has no effect at all
    with torch.no_grad():
        net.w_h_in[:, 1 + c.n_vi : 1 + c.n_vi + c.n_pb] = 0.0
    assert torch.equal(net.forward_samples(vi, u1), net.forward_samples(vi, u2))


def test_snnpb_is_not_first_order_for_contrast():
    """The same bias-shift check fails for the sNNPB: there u scales the VR -> MO weights."""
    net = SNNPB(ModelConfig(), seed=3, dtype=torch.float64)
    with torch.no_grad():
        net.w_sc_pb.mul_(10.0)
    vi = torch.rand(50, 27, dtype=torch.float64)
    u = torch.randn(6, dtype=torch.float64)
    vr = net.sem_net(vi)
    sc_u, sc_0 = net.second_order_weights(u), net.second_order_weights(torch.zeros(6, dtype=torch.float64))
    assert (sc_u[:, 1:] - sc_0[:, 1:]).abs().max() > 1e-2  # the VR -> MO weights change with u
    assert vr.shape == (50, 12)


@pytest.mark.parametrize("model", ["nnpb", "rnnpb"])
def test_gradients_against_finite_differences(model):
    """Autograd (BPTT for the RNNPB) and the hand-written engines against central differences, float64."""
    vi, tg, concept, lengths = _toy(lengths=[5, 3, 7, 2, 4, 6])
    s = len(concept)
    net = bl.FirstOrderPB(bl.BaselineConfig(model), seed=1, dtype=torch.float64)
    w = _scaled_weights(net)
    u = torch.tensor(RNG.normal(size=(3, 6)))
    data = bl.Prepared.build(vi, tg, concept, lengths, torch.float64)
    e, gw, gu = bl.baseline_error_and_gradients(net, w, u, data, 1.0 / s)

    def error(w_, u_):
        with torch.no_grad():
            return float(bl.baseline_error(net, w_, u_, data, 1.0 / s))

    h = 1e-6
    rng = np.random.default_rng(1)
    for name in bl.BASELINE_WEIGHT_NAMES:
        for _ in range(6):
            idx = tuple(int(rng.integers(n)) for n in w[name].shape)
            plus = {k: v.clone() for k, v in w.items()}
            minus = {k: v.clone() for k, v in w.items()}
            plus[name][idx] += h
            minus[name][idx] -= h
            fd = (error(plus, u) - error(minus, u)) / (2 * h)
            assert abs(fd - float(gw[name][idx])) < 1e-6 * max(1.0, abs(fd)), (name, idx)
    for _ in range(6):
        idx = (int(rng.integers(3)), int(rng.integers(6)))
        up, um = u.clone(), u.clone()
        up[idx] += h
        um[idx] -= h
        fd = (error(w, up) - error(w, um)) / (2 * h)
        assert abs(fd - float(gu[idx])) < 1e-6 * max(1.0, abs(fd))
    # the fast engines compute the same numbers
    if model == "rnnpb":
        engine = bl.RecurrentEngine(data, 3, net.config, np.float64)
    else:
        engine = bl.FirstOrderBlocked(vi, tg, concept, 3, net.config, np.float64, threads=2)
    e2, gw2, gu2 = engine.error_and_gradients(*[w[k].numpy() for k in bl.BASELINE_WEIGHT_NAMES], u.numpy(), 1.0 / s)
    engine.close()
    assert abs(e - e2) < 1e-12
    for k, g in zip(bl.BASELINE_WEIGHT_NAMES, gw2):
        np.testing.assert_allclose(g, gw[k].numpy(), atol=1e-12)
    np.testing.assert_allclose(gu2, gu.numpy(), atol=1e-12)


def test_rnnpb_context_carries_the_past():
    """Changing VI at step 0 of a sequence changes the RNNPB's output at later steps (not the NNPB's)."""
    vi, tg, concept, lengths = _toy(lengths=[6, 4])
    out = {}
    for model in ("nnpb", "rnnpb"):
        net = bl.FirstOrderPB(bl.BaselineConfig(model), seed=0, dtype=torch.float64)
        with torch.no_grad():
            net.w_h_in.mul_(20.0)
        u = torch.zeros(3, 6, dtype=torch.float64)
        a = net.forward_prepared(bl.Prepared.build(vi, tg, concept, lengths, torch.float64), u)
        vi2 = vi.copy()
        vi2[0] += 1.0  # step 0 of the first sequence
        b = net.forward_prepared(bl.Prepared.build(vi2, tg, concept, lengths, torch.float64), u)
        order = bl.Prepared.build(vi, tg, concept, lengths).order
        later = np.isin(order, np.arange(1, 6))  # rows of steps 1-5 of sequence 0
        out[model] = float((a - b).detach()[torch.as_tensor(later)].abs().max())
    assert out["nnpb"] == 0.0 and out["rnnpb"] > 1e-4


def test_policy_matches_the_training_forward_pass():
    """Closed loop: the RNNPB policy, fed a sequence step by step, gives the training forward's
    outputs (context reset at step 0, kept per episode)."""
    vi, tg, concept, lengths = _toy(lengths=[5, 5])
    net = bl.FirstOrderPB(bl.BaselineConfig("rnnpb"), seed=2)
    with torch.no_grad():
        net.w_h_in.mul_(5.0)
        net.w_mo_vr.mul_(5.0)
    u = torch.randn(3, 6)
    data = bl.Prepared.build(vi, tg, concept, lengths, torch.float32)
    ref = torch.empty(len(concept), 2)
    ref[torch.as_tensor(data.order)] = net.forward_prepared(data, u).detach()
    policy = net.make_policy(u[[0, 1]])

    class Obs:
        def __init__(self, t):
            self.step, self.episodes = t, np.array([0, 1])
            self._vi = vi[[t, 5 + t]]

        def vision(self, code):
            return self._vi

    for t in range(5):
        got = policy(Obs(t))
        np.testing.assert_allclose(got, ref[[t, 5 + t]].clamp(-1, 1).numpy(), atol=1e-5)


@pytest.mark.parametrize("model", ["nnpb", "rnnpb"])
def test_checkpoint_round_trip(model, tmp_path):
    vi, tg, concept, lengths = _toy(lengths=[4, 5, 3])
    cfg = TrainConfig(iterations=3, progress=False, seed=4)
    result = bl.train_baseline(
        vi, tg, concept, lengths, bl.BaselineConfig(model), cfg, n_concepts=3, labels=["a", "b", "c"]
    )
    path = save_result(tmp_path / "net.pt", result, "3", ["moveto-blue", "moveto-cyan", "moveto-green"], command="test")
    net, u, meta, curve = load_checkpoint(path)
    assert isinstance(net, bl.FirstOrderPB) and net.config == result.model.config and meta["model"] == model
    for k, v in result.model.weights().items():
        assert torch.equal(net.weights()[k], v)
    assert torch.equal(u, result.concept_vectors) and len(curve["error"]) == len(result.curve_error)
    assert load_checkpoint(path, model=model)[2]["model"] == model
    with pytest.raises(ValueError, match="not the 'snnpb' one"):
        load_checkpoint(path, model="snnpb")


def test_shipped_snnpb_still_loads_as_snnpb():
    net, _, meta, _ = load_checkpoint("snnpb/pretrained/block3-hue-linear-seed0.pt", model="snnpb")
    assert isinstance(net, SNNPB) and "model" not in meta


class _FakeDataset:
    """What recognition reads from a Dataset: VI, teacher speeds, interaction per step, lengths."""

    def __init__(self, vi, speeds, interaction, lengths):
        self._vi, self.speeds, self._it, self.sequence_length = vi, speeds, interaction, np.asarray(lengths)

    def vision(self, code):
        return self._vi

    def step_interaction(self):
        return self._it


def _teacher(vi, c):
    """A concept-dependent target: three different smooth maps of the retina."""
    a = np.array([[1.0, -0.5], [-0.8, 0.9], [0.3, 0.6]])[c]  # (S, 2)
    return np.tanh(3 * (vi[:, :1] - 0.5) * a + 0.2 * a[:, ::-1])


@pytest.mark.parametrize("model", ["nnpb", "rnnpb"])
def test_recognition_recovers_a_trained_concept(model):
    """Train a tiny net on three concepts; recognition from fresh examples finds, for each concept,
    a vector that explains them as well as the trained u does and far better than random vectors
    (PB vectors are not unique: different u can give the same behaviour, so the test compares
    errors, not coordinates)."""
    rng = np.random.default_rng(5)
    lengths = np.full(30, 8)
    concept = np.repeat(np.arange(30) % 3, 8)
    vi = rng.uniform(0, 1, (240, 27)) * (rng.uniform(size=(240, 27)) < 0.3)
    cfg = TrainConfig(iterations=1500, progress=False, seed=0, dtype="float64", alpha_w=1.0, alpha_u=1.0)
    result = bl.train_baseline(vi, _teacher(vi, concept), concept, lengths, bl.BaselineConfig(model), cfg, n_concepts=3)
    net, trained_u = result.model, result.concept_vectors
    vi_new = rng.uniform(0, 1, (96, 27)) * (rng.uniform(size=(96, 27)) < 0.3)
    c_new = np.repeat(np.arange(12) % 3, 8)
    fake = _FakeDataset(vi_new, _teacher(vi_new, c_new), c_new, np.full(12, 8))
    rec = bl.recognise_baseline(net, fake, RecognitionConfig(iterations=1000, alpha=0.5))
    assert [i.index for i in rec.interactions] == [0, 1, 2]
    # 32 random vectors of the trained ones' spread (seeded: one of them alone may fit a concept by luck)
    random_u = torch.randn(32, 3, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * trained_u.std()
    data = bl.Prepared.build(vi_new, fake.speeds, c_new, fake.sequence_length, torch.float64)

    def per_concept_error(u):
        with torch.no_grad():
            r = ((net.forward_prepared(data, u) - data.target) ** 2).sum(-1)
        return torch.zeros(3, dtype=torch.float64).index_add(0, data.row_concept, r) / 32

    assert torch.allclose(per_concept_error(rec.concept_vectors), rec.error, atol=1e-10)
    typical_random = torch.stack([per_concept_error(u) for u in random_u]).median(0).values  # (3,)
    assert (rec.error < 0.5 * typical_random).all()
    assert (rec.error < 1.5 * per_concept_error(trained_u) + 2e-3).all()
    assert rec.curve[-1] < 0.2 * rec.curve[0]
    assert rec.exact_optimum is None and rec.exact_optimum_error is None  # not quadratic in u: no exact optimum
    assert rec.converged_gap == pytest.approx(float((rec.error_before_last_tenth - rec.error).max()))
    assert "from u = 0, 1000 iterations" in rec.method and (rec.chosen_start == 0).all()


def test_recognition_gradient_is_that_of_each_mean_error():
    """dE_c/du_c from the engines (scaled by S / S_c) equals autograd of sum_c E_c."""
    vi, tg, concept, lengths = _toy(lengths=[5, 3, 7, 2, 4, 6])
    for model in ("nnpb", "rnnpb"):
        net = bl.FirstOrderPB(bl.BaselineConfig(model), seed=1, dtype=torch.float64)
        w = _scaled_weights(net)
        u = torch.tensor(RNG.normal(size=(3, 6)))
        data = bl.Prepared.build(vi, tg, concept, lengths, torch.float64)
        counts = np.bincount(concept, minlength=3)
        uu = u.clone().requires_grad_(True)
        r = ((net.forward_prepared(data, uu, w) - data.target) ** 2).sum(-1)
        total = (torch.zeros(3, dtype=torch.float64).index_add(0, data.row_concept, r) / torch.as_tensor(counts)).sum()
        (ref,) = torch.autograd.grad(total, uu)
        engine = (
            bl.RecurrentEngine(data, 3, net.config, np.float64)
            if model == "rnnpb"
            else bl.FirstOrderBlocked(vi, tg, concept, 3, net.config, np.float64, threads=1)
        )
        _, _, g = engine.error_and_gradients(
            *[w[k].numpy() for k in bl.BASELINE_WEIGHT_NAMES], u.numpy(), 1.0 / len(concept)
        )
        np.testing.assert_allclose(g * (len(concept) / counts)[:, None], ref.numpy(), atol=1e-12)


def test_names_and_results_keep_the_snnpb_apart(tmp_path):
    assert network_name("3", "hue-linear", 0) == "block3-hue-linear-seed0"
    assert network_name("3", "hue-linear", 0, "nnpb") == "block3-nnpb-hue-linear-seed0"
    from snnpb.interactions import ALL_INTERACTIONS

    for v, extra in ((0.25, {}), (0.75, {"model": "nnpb"})):
        payload = {
            "cells": {it.label: {"success": v} for it in ALL_INTERACTIONS},
            "block": "3",
            "setup": "hue-linear",
            "train_seed": 0,
            **extra,
        }
        name = network_name("3", "hue-linear", 0, extra.get("model", "snnpb"))
        (tmp_path / f"{name}.json").write_text(json.dumps(payload))
    payload = {
        "cells": {it.label: {"success": 0.5} for it in ALL_INTERACTIONS},
        "block": "3",
        "setup": "hue-linear",
        "train_seed": 7,
    }
    (tmp_path / "block3-hue-linear-seed7.json").write_text(json.dumps(payload))
    assert load_results(tmp_path)[("3", "hue-linear")].keys() == {0}  # seeds 0-2 by default, sNNPB only
    assert float(load_results(tmp_path)[("3", "hue-linear")][0].mean()) == 0.25
    assert float(load_results(tmp_path, model="nnpb")[("3", "hue-linear")][0].mean()) == 0.75
    assert load_results(tmp_path, seeds=None)[("3", "hue-linear")].keys() == {0, 7}
    with pytest.raises(ValueError, match="valid models"):
        bl.check_model("cnn")


def test_cli_trains_a_baseline(tmp_path, capsys):
    from snnpb.__main__ import main

    out = tmp_path / "b1.pt"
    assert main(["train", "--model", "rnnpb", "--block", "1", "--iterations", "2", "--out", str(out)]) == 0
    net, u, meta, _ = load_checkpoint(out, model="rnnpb")
    assert isinstance(net, bl.FirstOrderPB) and net.config.recurrent and meta["iterations"] == 2
    assert meta["command"].startswith("python -m snnpb train --model rnnpb") and u.shape == (1, 6)
    assert "rnnpb block 1" in capsys.readouterr().out
    assert (
        main(
            ["train", "--model", "nnpb", "--optimiser", "adam", "--block", "1", "--iterations", "2", "--out", str(out)]
        )
        == 2
    )


def test_one_weight_initialisation_for_every_network():
    """The baselines start from model.init_weights, as the sNNPB does: same seed, same draws."""
    cfg = bl.BaselineConfig("rnnpb")
    net = bl.FirstOrderPB(cfg, seed=3)
    for name, w in init_weights(cfg, 3).items():
        assert torch.equal(getattr(net, name).detach(), w)
    assert init_weights(cfg, 3)["w_h_in"].abs().max() <= cfg.init_range
