"""The moveto leak's dissection (snnpb.analysis.moveto_leak): the forward speed's parts add up to the
network's own output, and a shipped Block 1 network's held-back moveto cell comes out again."""

import json

import pytest
import torch

from snnpb.analysis.moveto_leak import forward_drive, moveto_outcomes
from snnpb.checkpoint import load_checkpoint
from snnpb.model import SNNPB, ModelConfig
from snnpb.reproduction import PRETRAINED

BUDGET = PRETRAINED / "recognition-budget" / "block1-hue-linear-seed0"


def test_the_parts_add_up_to_the_networks_forward_speed():
    net = SNNPB(ModelConfig("hue-linear"), seed=3)
    gen = torch.Generator().manual_seed(0)
    u = torch.rand(net.config.n_pb, generator=gen) * 2 - 1
    vi = torch.rand(50, net.config.n_vi, generator=gen)
    drive = forward_drive(net, u, vi)
    with torch.no_grad():
        speeds = net.forward(vi, u)  # (50, 2): (vL, vR)
    assert drive.speed == pytest.approx(float(speeds.mean()), abs=1e-6)
    assert drive.bias_at_zero + drive.bias_from_u + drive.nodes.sum() == pytest.approx(drive.speed, abs=1e-6)
    zero = forward_drive(net, torch.zeros(net.config.n_pb), vi)
    assert zero.bias_from_u == 0.0 and zero.bias_at_zero == pytest.approx(drive.bias_at_zero)


def test_only_the_linear_code_splits():
    with pytest.raises(ValueError, match="linear motor code"):
        forward_drive(SNNPB(ModelConfig("hue-gaussian")), torch.zeros(2), torch.zeros(1, 9))


def test_a_shipped_networks_held_back_moveto_cell_comes_out_again():
    net = load_checkpoint(PRETRAINED / "block1-hue-linear-seed0.pt")[0]
    held = json.loads((BUDGET / "n300.json").read_text())
    u = {"held back": held["concept_vectors"]["moveto-green"], "u = 0": [0.0] * net.config.n_pb}
    got = {o.name: o for o in moveto_outcomes(net, "moveto-green", u, scenes=280, seed=held["eval_seed"])}
    cell = held["cells"]["moveto-green"]
    assert got["held back"].success == pytest.approx(cell["success"], abs=1e-4)
    assert got["held back"].touching_at_end == pytest.approx(cell["touching_at_end"], abs=1e-4)
    assert got["held back"].median_final_distance == pytest.approx(cell["median_final_distance_cm"], abs=0.01)
    assert got["u = 0"].success == 0.0  # orienting alone passes no moveto scene
    assert got["teacher's orientto-green+0"].success == 0.0 and got["teacher's orientto-green+0"].drive is None
    with pytest.raises(ValueError, match="not a moveto"):
        moveto_outcomes(net, "orientto-green+0", u, scenes=2)
