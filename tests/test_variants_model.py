"""The structural readings of ModelConfig (absent bias units, tanh f_sC, tanh PB): every forward path
honours them, both training engines give autograd's gradients for W and u, absent biases stay at 0,
and a default config is today's network (its record unchanged, old records load)."""

import numpy as np
import pytest
import torch

from snnpb.engines import fused_build
from snnpb.engines.blocked import BlockedGradients
from snnpb.imitation import NetworkPolicy
from snnpb.learning import WEIGHT_NAMES, TrainConfig, autograd_error_and_gradients, train
from snnpb.model import (
    SNNPB,
    ModelConfig,
    absent_bias_entries,
    encode_motor,
    fixed_order_forward,
    fixed_order_second_order_weights,
    init_weights,
    with_bias,
)

READINGS = {
    "no-vi-bias": {"vi_bias": False},
    "no-h-bias": {"h_bias": False},
    "no-vr-bias": {"vr_bias": False},
    "no-hidden-bias": {"vi_bias": False, "h_bias": False, "vr_bias": False},
    "tanh-sc": {"f_sc": "tanh"},
    "tanh-pb": {"pb_transfer": "tanh"},
    "all": {"vr_bias": False, "h_bias": False, "f_sc": "tanh", "pb_transfer": "tanh"},
}
NOT_HERE = fused_build.available()


def problem(setup="hue-linear", s=1500, nc=4, seed=0, **reading):
    cfg = ModelConfig(setup, **reading)
    rng = np.random.default_rng(seed)
    vi = (rng.random((s, cfg.n_vi)) * (rng.random((s, cfg.n_vi)) < 0.4)).astype(np.float32)
    mo = encode_motor(torch.from_numpy(rng.uniform(-1, 1, (s, 2)).astype(np.float32)), setup).float().numpy()
    concept = rng.integers(0, nc, s)
    w = init_weights(cfg, 1, torch.float32)
    params = [w[k].numpy() * 6 for k in WEIGHT_NAMES] + [rng.standard_normal((nc, cfg.n_pb)).astype(np.float32)]
    return cfg, vi, mo, concept, nc, params


def reference(cfg, vi, mo, concept, params):
    w = {k: torch.from_numpy(p).double() for k, p in zip(WEIGHT_NAMES, params, strict=False)}
    e, gw, gu = autograd_error_and_gradients(
        w,
        torch.from_numpy(params[3]).double(),
        torch.from_numpy(vi).double(),
        torch.from_numpy(mo).double(),
        torch.from_numpy(concept),
        cfg.n_mo,
        1.0 / len(vi),
        cfg,
    )
    return e, [gw[k].numpy() for k in WEIGHT_NAMES] + [gu.numpy()]


def test_a_default_config_is_recorded_as_before_and_old_records_load():
    cfg = ModelConfig("hue-linear")
    assert cfg.to_dict() == {
        "setup": "hue-linear",
        "n_vi": 27,
        "n_h": 20,
        "n_vr": 12,
        "n_pb": 6,
        "n_mo": 2,
        "init_range": 0.1,
    }
    assert ModelConfig(**cfg.to_dict()) == cfg and cfg.is_quadratic and not absent_bias_entries(cfg)
    v = ModelConfig("hue-linear", vr_bias=False, f_sc="tanh")
    assert v.to_dict()["vr_bias"] is False and v.to_dict()["f_sc"] == "tanh" and "pb_transfer" not in v.to_dict()
    assert ModelConfig(**v.to_dict()) == v and not v.is_quadratic
    with pytest.raises(ValueError, match="f_sc must be one of linear, tanh"):
        ModelConfig(f_sc="sigmoid")
    with pytest.raises(ValueError, match="vr_bias must be True or False"):
        ModelConfig(vr_bias=0)


@pytest.mark.parametrize("name", list(READINGS))
def test_the_blocked_engine_gives_autograds_gradients(name):
    cfg, vi, mo, concept, nc, params = problem(**READINGS[name])
    params64 = [p.astype(np.float64) for p in params]
    e_ref, g_ref = reference(cfg, vi, mo, concept, params64)
    with BlockedGradients(vi, mo, concept, nc, cfg, np.float64, 1, 0, 1) as bg:
        e, gw, gu = bg.error_and_gradients(*params64, 1.0 / len(vi))
    assert e == pytest.approx(e_ref, rel=1e-12)
    for label, g, ref in zip([*WEIGHT_NAMES, "u"], [*gw, gu], g_ref, strict=True):
        np.testing.assert_allclose(g, ref, rtol=0, atol=1e-11 * np.abs(ref).max(), err_msg=label)
    for w_name, index in absent_bias_entries(cfg).items():
        g = gw[WEIGHT_NAMES.index(w_name)]
        assert np.all(g[index] == 0) and np.all(g_ref[WEIGHT_NAMES.index(w_name)][index] == 0)


@pytest.mark.skipif(NOT_HERE is not None, reason=f"the fused engine cannot be built here: {NOT_HERE}")
@pytest.mark.parametrize("name", list(READINGS))
def test_the_fused_engine_gives_autograds_gradients(name):
    from snnpb.engines.fused import FusedGradients

    cfg, vi, mo, concept, nc, params = problem(**READINGS[name])
    e_ref, g_ref = reference(cfg, vi, mo, concept, [p.astype(np.float64) for p in params])
    with FusedGradients(vi, mo, concept, nc, cfg, np.float32, 1) as fg:
        e, gw, gu = fg.error_and_gradients(*params, 1.0 / len(vi))
    assert e == pytest.approx(e_ref, rel=2e-5)
    for label, g, ref in zip([*WEIGHT_NAMES, "u"], [*gw, gu], g_ref, strict=True):
        np.testing.assert_allclose(g, ref, rtol=0, atol=2e-5 * np.abs(ref).max(), err_msg=label)
    for w_name, index in absent_bias_entries(cfg).items():
        assert np.all(gw[WEIGHT_NAMES.index(w_name)][index] == 0)


@pytest.mark.parametrize("name", ["no-hidden-bias", "all"])
@pytest.mark.parametrize("engine", ["blocked", "autograd"])
def test_training_holds_an_absent_bias_at_zero(name, engine):
    cfg, vi, mo, concept, nc, _ = problem(s=600, **READINGS[name])
    result = train(
        vi, mo, concept, cfg, TrainConfig(iterations=15, engine=engine, progress=False, threads=1), n_concepts=nc
    )
    w = result.model.weights()
    for w_name, index in absent_bias_entries(cfg).items():
        assert torch.all(w[w_name][index] == 0)
    assert result.final_error < result.metadata["initial_error"]


@pytest.mark.parametrize("name", list(READINGS))
def test_every_forward_path_honours_the_reading(name):
    reading = READINGS[name]
    cfg = ModelConfig("hue-linear", **reading)
    torch.manual_seed(0)
    default = SNNPB(ModelConfig("hue-linear"), seed=2, dtype=torch.float64)
    weights = {k: v * 5 for k, v in default.weights().items()}  # every bias entry non-zero
    net = SNNPB(cfg, dtype=torch.float64, weights=weights)  # the reading's entries are set to 0 on the way in
    vi = torch.rand(40, 27, dtype=torch.float64)
    u = torch.randn(40, 6, dtype=torch.float64)
    # Eq. (7)-(9) written out for the reading
    w1, w2, w3 = (weights[k].clone() for k in WEIGHT_NAMES)
    b_vi, b_h, b_vr = (float(reading.get(k, True)) for k in ("vi_bias", "h_bias", "vr_bias"))
    h = torch.tanh(vi @ w1[:, 1:].T + b_vi * w1[:, 0])
    vr = torch.tanh(h @ w2[:, 1:].T + b_h * w2[:, 0])
    p = torch.tanh(u) if reading.get("pb_transfer") == "tanh" else u
    z = (with_bias(p) @ w3.T).reshape(40, 2, 13)
    sc = torch.tanh(z) if reading.get("f_sc") == "tanh" else z
    mo = (sc[:, :, 1:] * vr[:, None, :]).sum(-1) + b_vr * sc[:, :, 0]
    assert torch.allclose(net(vi, u), mo, atol=1e-12)
    assert torch.allclose(net.sem_net(vi), vr, atol=1e-12)
    sc_net = net.second_order_weights(u)
    assert torch.allclose(sc_net[:, :, 1:], sc[:, :, 1:], atol=1e-12)
    assert torch.all(sc_net[:, :, 0] == 0) if not b_vr else torch.allclose(sc_net, sc, atol=1e-12)
    # the closed-loop policy's fixed-order path (imitation.NetworkPolicy)
    policy = NetworkPolicy(net, u)
    assert torch.allclose(policy.sc, sc_net, atol=1e-12)
    assert torch.allclose(fixed_order_second_order_weights(net, u), sc_net, atol=1e-12)
    assert torch.allclose(fixed_order_forward(net, vi, policy.sc), mo, atol=1e-12)
    # a checkpoint-style round trip keeps the reading
    again = SNNPB(ModelConfig(**cfg.to_dict()), dtype=torch.float64, weights=net.weights())
    assert torch.equal(again(vi, u), net(vi, u))


def test_an_absent_bias_is_the_network_without_it():
    """vr_bias=False: MO_i = sum_{j>=1} sC_ij VR_j, whatever the weights of sC's bias column were."""
    base = SNNPB(ModelConfig("hue-linear"), seed=0, dtype=torch.float64)
    net = SNNPB(ModelConfig("hue-linear", vr_bias=False), dtype=torch.float64, weights=base.weights())
    vi, u = torch.rand(10, 27, dtype=torch.float64), torch.randn(6, dtype=torch.float64)
    sc = base.second_order_weights(u)
    assert torch.allclose(net(vi, u), base.sem_net(vi) @ sc[:, 1:].T, atol=1e-14)
    assert torch.all(init_weights(ModelConfig(vr_bias=False), 0)["w_sc_pb"][::13] == 0)
    w0, w1 = init_weights(ModelConfig(), 0), init_weights(ModelConfig(vr_bias=False, h_bias=False), 0)
    assert torch.equal(w0["w_h_vi"], w1["w_h_vi"]) and torch.equal(
        w0["w_vr_h"][:, 1:], w1["w_vr_h"][:, 1:]
    )  # the rest as drawn


def test_a_variant_checkpoint_keeps_its_reading_and_a_bad_one_is_refused(tmp_path):
    from snnpb.checkpoint import load_checkpoint, save_checkpoint

    cfg = ModelConfig("hue-linear", vr_bias=False, f_sc="tanh")
    net, u = SNNPB(cfg, seed=3), torch.randn(2, 6)
    meta = {
        "block": "1",
        "interactions": ["moveto-blue", "moveto-cyan"],
        "seed": 3,
        "optimiser": "x",
        "optimiser_settings": {},
        "iterations": 0,
        "final_error": 0.0,
    }
    path = save_checkpoint(tmp_path / "v.pt", net, u, meta)
    again, u2, meta2, _ = load_checkpoint(path, setup="hue-linear")
    assert again.config == cfg and meta2["model_config"]["vr_bias"] is False and torch.equal(u2, u)
    vi = torch.rand(5, 27)
    assert torch.equal(again(vi, u[0]), net(vi, u[0]))
    contents = torch.load(path, weights_only=False)
    contents["metadata"]["model_config"]["f_sc"] = "sigmoid"
    torch.save(contents, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="f_sc must be one of"):
        load_checkpoint(tmp_path / "bad.pt", setup="hue-linear")


def test_the_policy_of_a_variant_does_not_depend_on_its_batch():
    net = SNNPB(ModelConfig("hue-linear", **READINGS["all"]), seed=4)
    u, vi = torch.randn(30, 6) * 2, torch.rand(30, 27)
    sc = NetworkPolicy(net, u).sc
    whole = fixed_order_forward(net, vi, sc)
    parts = torch.cat(
        [fixed_order_forward(net, vi[a:b], NetworkPolicy(net, u[a:b]).sc) for a, b in ((0, 1), (1, 7), (7, 30))]
    )
    assert whole.numpy().tobytes() == parts.numpy().tobytes()
