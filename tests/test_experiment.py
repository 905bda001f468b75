"""The trained network as a policy, evaluation, and the train / evaluate commands (issue 3)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from snnpb.data import DataConfig, generate_dataset
from snnpb.episodes import EpisodeSettings, run_episodes
from snnpb.experiment import evaluate_network, training_arrays
from snnpb.imitation import NetworkPolicy
from snnpb.interactions import ALL_LABELS, parse_label
from snnpb.learning import TrainConfig, train
from snnpb.model import ModelConfig

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def orient_net():
    """A network trained (Adam, briefly) on 12 orientto-cyan+0 sequences."""
    data = generate_dataset(["orientto-cyan+0"], seed=0, config=DataConfig(target_only=2, per_dummy_colour=2))
    vi, target, concept = training_arrays(data, "hue-linear")
    result = train(
        vi,
        target,
        concept,
        ModelConfig("hue-linear"),
        TrainConfig(iterations=3000, optimiser="adam", adam_lr=1e-2, seed=0, progress=False),
    )
    return data, result


def test_network_policy_reproduces_a_trained_teacher_trajectory(orient_net):
    data, result = orient_net
    from snnpb.data import balanced_scenes

    scene, _ = balanced_scenes(
        parse_label("orientto-cyan+0"), DataConfig(target_only=2, per_dummy_colour=2), 0, 2, EpisodeSettings()
    )
    policy = NetworkPolicy(result.model, result.concept_vectors[[0] * len(scene)])
    record, _ = run_episodes(scene, policy, 40)
    for q in range(len(scene)):
        n = int(data.sequence_length[q])
        teacher_bearing = data.target_bearing[data.sequence(q)]
        net_bearing = record.target_bearing[:n, q]
        assert np.abs(net_bearing - teacher_bearing).max() < np.radians(4), f"sequence {q} drifts from the teacher"
        assert abs(net_bearing[-1]) < np.radians(6), "where the teacher came to rest, the network faces the target"


def test_evaluation_is_deterministic_and_complete(orient_net):
    _, result = orient_net
    a = evaluate_network(result.model, "1", scenes=3, seed=4)
    b = evaluate_network(result.model, "1", scenes=3, seed=4)
    np.testing.assert_array_equal(a.table.success, b.table.success)
    assert torch.equal(a.recognition.concept_vectors, b.recognition.concept_vectors)
    payload = a.to_json_dict()
    assert set(payload["cells"]) == set(ALL_LABELS) and set(payload["concept_vectors"]) == set(ALL_LABELS)
    assert payload["cells"]["orientto-cyan+0"]["trained"] and not payload["cells"]["moveto-cyan"]["trained"]
    c = evaluate_network(result.model, "1", scenes=3, seed=5)
    assert not np.array_equal(a.table.episodes["final_distance"], c.table.episodes["final_distance"]), (
        "another seed, other scenes"
    )


def test_recognition_budget_uses_the_vectors_after_n_iterations(orient_net):
    """recognition_iterations=N tests the u after N momentum steps from zero, and says so."""
    from snnpb.recognition import RecognitionConfig, recognise, recognition_dataset

    _, result = orient_net
    short = evaluate_network(result.model, "1", scenes=2, seed=4, recognition_iterations=30)
    default = evaluate_network(result.model, "1", scenes=2, seed=4)
    direct = recognise(result.model, recognition_dataset(seed=4), RecognitionConfig(iterations=30))
    assert torch.equal(short.recognition.concept_vectors, direct.concept_vectors)
    assert not torch.equal(short.recognition.concept_vectors, default.recognition.concept_vectors)
    assert short.metadata["recognition_config"]["iterations"] == 30 and short.metadata["recognition_budget"]
    assert "30 iterations" in short.metadata["recognition_method"]
    assert (
        default.metadata["recognition_config"]["iterations"] == RecognitionConfig().iterations
        and not default.metadata["recognition_budget"]
    )
    assert default.metadata["recognition_converged_gap"] < short.metadata["recognition_converged_gap"]
    with pytest.raises(ValueError, match="recognition_iterations"):
        evaluate_network(result.model, "1", scenes=2, seed=4, recognition_iterations=-1)


def _run(*args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "snnpb", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def _one_line_error(proc, *words):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


def test_train_and_evaluate_commands(tmp_path):
    ckpt, out = tmp_path / "net.pt", tmp_path / "net.json"
    trained = _run(
        "train", "--block", "1", "--setup", "hue-linear", "--seed", "0", "--iterations", "20", "--out", str(ckpt)
    )
    assert trained.returncode == 0, trained.stderr
    evaluated = _run("evaluate", "--checkpoint", str(ckpt), "--scenes", "2", "--seed", "1", "--json", str(out))
    assert evaluated.returncode == 0, evaluated.stderr
    payload = json.loads(out.read_text())
    assert set(payload["cells"]) == set(ALL_LABELS)
    assert all(0.0 <= c["success"] <= 1.0 for c in payload["cells"].values())
    assert len(payload["concept_vectors"]["moveto-blue"]) == 6 and payload["seed"] == 1
    # bad input: one line, exit code 2
    _one_line_error(_run("train", "--block", "1", "--setup", "hsv-linear", "--out", str(ckpt)), "--setup")
    _one_line_error(_run("evaluate", "--checkpoint", str(tmp_path / "missing.pt")), "missing.pt")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(ckpt.read_bytes()[:200])
    _one_line_error(_run("evaluate", "--checkpoint", str(truncated)), "truncated")
