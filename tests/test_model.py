"""sNNPB network (Eq. 7-9), motor codes and checkpoints."""

import math
import os

import pytest
import torch

from snnpb import __version__
from snnpb.checkpoint import load_checkpoint, save_checkpoint
from snnpb.model import (
    GAUSS_SIGMA,
    SETUPS,
    SNNPB,
    ModelConfig,
    decode_gaussian,
    decode_motor,
    encode_motor,
    gaussian_code,
    init_weights,
    initial_concept_vectors,
    second_order_weights,
)


@pytest.mark.parametrize("setup,n_vi,n_mo", [("hue-linear", 27, 2), ("rgb-linear", 36, 2), ("hue-gaussian", 27, 10)])
def test_setups_fix_layer_sizes(setup, n_vi, n_mo):
    cfg = ModelConfig(setup)
    assert (cfg.n_vi, cfg.n_h, cfg.n_vr, cfg.n_pb, cfg.n_mo) == (n_vi, 20, 12, 6, n_mo)
    # bias unit everywhere: one more column than input nodes; sC has N_MO x (12 + 1) nodes
    assert cfg.weight_shapes == {"w_h_vi": (20, n_vi + 1), "w_vr_h": (12, 21), "w_sc_pb": (n_mo * 13, 7)}
    net = SNNPB(cfg)
    mo = net(torch.rand(5, n_vi), torch.zeros(6))
    assert mo.shape == (5, n_mo)


def test_bad_config_refused():
    with pytest.raises(ValueError, match="valid setups"):
        ModelConfig("hsv-linear")
    with pytest.raises(ValueError, match="n_vi"):
        ModelConfig("rgb-linear", n_vi=27)
    net = SNNPB(ModelConfig("hue-linear"))
    with pytest.raises(ValueError, match=r"\(N, 27\)"):
        net(torch.rand(3, 36), torch.zeros(6))


def test_initial_weights_uniform_and_seeded():
    cfg = ModelConfig("hue-gaussian")
    a, b, c = init_weights(cfg, 0), init_weights(cfg, 0), init_weights(cfg, 1)
    allw = torch.cat([w.flatten() for w in a.values()])
    assert allw.abs().max() <= 0.1 and allw.min() < -0.09 and allw.max() > 0.09  # spans [-0.1, 0.1]
    assert abs(float(allw.mean())) < 0.01  # uniform, centred
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not any(torch.equal(a[k], c[k]) for k in a)
    assert torch.count_nonzero(initial_concept_vectors(21, cfg)) == 0  # u_i^0 = 0


def test_forward_is_eq_7_to_9_written_out():
    """The network against the equations with explicit sums from j = 0 (node 0 = bias unit)."""
    cfg = ModelConfig("hue-linear", n_h=3, n_vr=2, n_pb=2)
    torch.manual_seed(0)
    net = SNNPB(cfg, seed=3, dtype=torch.float64)
    w1, w2, w3 = (p.detach() for p in (net.w_h_vi, net.w_vr_h, net.w_sc_pb))
    vi = torch.rand(27, dtype=torch.float64)
    u = torch.tensor([0.3, -0.7], dtype=torch.float64)
    vi0 = [1.0] + vi.tolist()
    h = [1.0] + [math.tanh(sum(w1[i, j] * vi0[j] for j in range(28))) for i in range(3)]  # Eq. (7)
    vr = [1.0] + [math.tanh(sum(w2[i, j] * h[j] for j in range(4))) for i in range(2)]  # Eq. (7)
    pb = [1.0, 0.3, -0.7]
    sc = [[sum(w3[i * 3 + j, k] * pb[k] for k in range(3)) for j in range(3)] for i in range(2)]  # Eq. (9)
    mo = [sum(sc[i][j] * vr[j] for j in range(3)) for i in range(2)]  # Eq. (8)
    got = net(vi[None], u)[0]
    assert torch.allclose(got, torch.tensor(mo, dtype=torch.float64), atol=1e-12)
    assert torch.allclose(net.second_order_weights(u), torch.tensor(sc, dtype=torch.float64), atol=1e-12)


def test_second_order_weights_set_the_vr_to_mo_mapping():
    cfg = ModelConfig("hue-linear")
    net = SNNPB(cfg, seed=0)
    u1, u2 = torch.zeros(6), torch.tensor([0.5, -0.2, 0.1, 0.0, 0.3, -0.4])
    s1, s2 = net.second_order_weights(u1), net.second_order_weights(u2)
    assert s1.shape == (2, 13)
    assert (s1 - s2).abs().max() > 1e-3  # different concept -> different second-order weights
    vi = torch.rand(50, 27)
    vr = net.sem_net(vi)
    assert torch.equal(vr, net.sem_net(vi))  # the sem-net does not see u ...
    m1, m2 = net(vi, u1), net(vi, u2)
    assert (m1 - m2).abs().max() > 1e-3  # ... but the VR -> MO mapping does
    # explicitly: MO = [1, VR] sC^T for every row
    assert torch.allclose(m2, torch.cat([torch.ones(50, 1), vr], 1) @ s2.T, atol=1e-6)
    # a batch of concept vectors: (N, N_PB) -> (N, N_MO, 13), row by row the same as one at a time
    us = torch.stack([u1, u2, u2])
    assert second_order_weights(us, net.w_sc_pb, 2).shape == (3, 2, 13)
    per_row = net(vi[:3], us)
    assert torch.allclose(per_row[1], m2[1], atol=1e-6) and torch.allclose(per_row[0], m1[0], atol=1e-6)


def test_gaussian_code_values():
    g = gaussian_code(torch.tensor([0.0], dtype=torch.float64))[0]
    peak = 1.0 / (GAUSS_SIGMA * math.sqrt(2 * math.pi))
    assert g[2] == pytest.approx(peak)  # f(0; 0)
    assert g[1] == pytest.approx(peak * math.exp(-0.5))  # f(-0.3; 0): one sigma away
    assert g[0] == pytest.approx(peak * math.exp(-2.0))  # f(-0.6; 0): two sigma away
    assert torch.allclose(g, g.flip(0))  # symmetric about v = 0
    gv = gaussian_code(torch.tensor([0.3], dtype=torch.float64))[0]
    assert gv.argmax() == 3 and gv[3] == pytest.approx(peak)


def test_gaussian_decoding_round_trip():
    v = torch.rand(20_000, dtype=torch.float64) * 2 - 1
    v[:3] = torch.tensor([-1.0, 1.0, 0.0], dtype=torch.float64)
    back = decode_gaussian(gaussian_code(v))
    assert (back - v).abs().max() < 1e-3
    back32 = decode_gaussian(gaussian_code(v.float()))
    assert (back32 - v.float()).abs().max() < 1e-3
    # a noisy code still decodes to the nearest code on the grid, inside [-1, 1]
    noisy = gaussian_code(v[:2000]) + 0.05 * torch.randn(2000, 5, dtype=torch.float64)
    d = decode_gaussian(noisy)
    assert d.min() >= -1 and d.max() <= 1
    grid = torch.linspace(-1, 1, 4001, dtype=torch.float64)
    brute = grid[torch.cdist(noisy, gaussian_code(grid)).argmin(1)]
    assert (d - brute).abs().max() < 2e-3


def test_motor_encoding():
    speeds = torch.rand(100, 2) * 2 - 1
    for setup in ("hue-linear", "rgb-linear"):
        assert torch.equal(encode_motor(speeds, setup), speeds)
        assert torch.equal(decode_motor(speeds, setup), speeds)
    mo = encode_motor(speeds, "hue-gaussian")
    assert mo.shape == (100, 10)
    assert torch.allclose(mo[:, :5], gaussian_code(speeds[:, 0])) and torch.allclose(
        mo[:, 5:], gaussian_code(speeds[:, 1])
    )
    assert (decode_motor(mo, "hue-gaussian") - speeds).abs().max() < 1e-3
    with pytest.raises(ValueError):
        decode_motor(speeds, "hue-gaussian")


def test_policy_speeds_clipped_and_decoded():
    for setup in SETUPS:
        cfg = ModelConfig(setup)
        net = SNNPB(cfg, seed=2)
        with torch.no_grad():
            for p in net.parameters():
                p.mul_(30)  # large weights: outputs far outside [-1, 1]
        vi = torch.rand(200, cfg.n_vi)
        s = net.wheel_speeds(vi, torch.full((6,), 0.5))
        assert s.shape == (200, 2) and s.abs().max() <= 1.0
        if setup == "hue-linear":
            assert (s.abs() == 1.0).any()  # clipping was needed
    net = SNNPB(ModelConfig("hue-gaussian"), seed=2)
    vi, u = torch.rand(30, 27), torch.rand(30, 6)
    assert torch.allclose(net.wheel_speeds(vi, u), decode_motor(net(vi, u), "hue-gaussian").clamp(-1, 1))


# --- checkpoints -------------------------------------------------------------------------------

META = {
    "block": "4",
    "interactions": ["moveto-blue", "moveto-cyan"],
    "seed": 7,
    "optimiser": "paper",
    "optimiser_settings": {"alpha_w": 2.0, "eta_w": 0.1},
    "iterations": 10,
    "final_error": 0.25,
}


def _saved(tmp_path, setup="hue-linear"):
    net = SNNPB(ModelConfig(setup), seed=5)
    u = torch.randn(2, 6)
    path = save_checkpoint(tmp_path / "net.pt", net, u, META, [0, 10], [1.0, 0.25])
    return net, u, path


def test_checkpoint_round_trip(tmp_path):
    net, u, path = _saved(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["net.pt"]  # no temporary file left behind
    net2, u2, meta, curve = load_checkpoint(path, setup="hue-linear")
    for k, w in net.weights().items():
        assert torch.equal(w, net2.weights()[k])
    assert torch.equal(u, u2)
    assert meta["version"] == __version__ and meta["command"] and meta["seed"] == 7
    assert meta["interactions"] == META["interactions"] and meta["setup"] == "hue-linear"
    assert curve["error"].tolist() == [1.0, 0.25]
    vi = torch.rand(4, 27)
    assert torch.equal(net(vi, u[0]), net2(vi, u2[0]))
    # the file is plain data: the safe loader reads it
    assert isinstance(torch.load(path, weights_only=True), dict)


def test_checkpoint_wrong_setup_refused(tmp_path):
    _, _, path = _saved(tmp_path, "rgb-linear")
    with pytest.raises(ValueError, match="'rgb-linear' network, not the 'hue-linear'"):
        load_checkpoint(path, setup="hue-linear")


def test_checkpoint_truncated_or_corrupt_refused(tmp_path):
    _, _, path = _saved(tmp_path)
    data = path.read_bytes()
    cut = tmp_path / "cut.pt"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        load_checkpoint(cut)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(os.urandom(300))
    with pytest.raises(ValueError, match="truncated or corrupt"):
        load_checkpoint(junk)
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "absent.pt")


def test_checkpoint_missing_key_refused(tmp_path):
    _, _, path = _saved(tmp_path)
    contents = torch.load(path, weights_only=True)
    del contents["metadata"]["seed"]
    torch.save(contents, tmp_path / "noseed.pt")
    with pytest.raises(ValueError, match="metadata lacks seed"):
        load_checkpoint(tmp_path / "noseed.pt")
    contents = torch.load(path, weights_only=True)
    del contents["weights"]["w_vr_h"]
    torch.save(contents, tmp_path / "now.pt")
    with pytest.raises(ValueError, match="w_vr_h"):
        load_checkpoint(tmp_path / "now.pt")
    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not an snnpb checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(ValueError, match="lacks final_error"):
        save_checkpoint(
            tmp_path / "x.pt", SNNPB(), torch.zeros(2, 6), {k: v for k, v in META.items() if k != "final_error"}
        )


def test_setups_and_models_are_named_once_without_torch():
    """snnpb.setups holds the valid setups and models; the command line reads them without torch."""
    import subprocess
    import sys

    from snnpb import baselines, model, setups

    assert model.SETUPS is setups.SETUPS and baselines.MODELS is setups.MODELS
    code = "import sys, snnpb.setups, snnpb.__main__; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    with pytest.raises(ValueError, match="valid setups"):
        setups.check_setup("hue-rgb")
    with pytest.raises(ValueError, match="valid models"):
        setups.check_model("mlp")
