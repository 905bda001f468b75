"""The imitation test: success condition, chance level, the teacher, the table (book/choices.md, Imitation test)."""

import json

import numpy as np
import pytest

from snnpb.atomic import write_json
from snnpb.data import DATA_STREAM, DataConfig, generate_dataset, random_scenes
from snnpb.episodes import TeacherPolicy, run_episodes
from snnpb.imitation import (
    ImitationConfig,
    SuccessMonitor,
    condition,
    imitation_scenes,
    imitation_test,
    still_policy_for,
    teacher_policy_for,
)
from snnpb.interactions import ALL_INTERACTIONS, ALL_LABELS, as_interaction, trained_mask
from snnpb.world import Scene, relative_polar, wrap_angle

DEG = np.radians(1.0)


def test_moveto_condition():
    r = np.array([20.0, 39.99, 40.0, 40.01, 100.0, 30.0])
    touching = np.array([False, False, False, False, False, True])
    ok = condition(r, np.zeros(6), touching, np.ones(6, bool), np.zeros(6))
    assert ok.tolist() == [True, True, True, False, False, False]  # within 40 cm, not touching
    # the radius is the config's
    assert (
        condition(r, np.zeros(6), touching, np.ones(6, bool), np.zeros(6), ImitationConfig(moveto_radius=25.0)).tolist()
        == [True] + [False] * 5
    )


def test_orientto_condition_with_wrap():
    offset = np.radians(np.array([18.0, 18.0, 18.0, 18.0, -30.0, 0.0, 0.0, 0.0]))
    theta = np.array([18.0 + 5.9, 18.0 - 5.9, 18.0 + 6.1, 18.0 - 6.5, -30.0 + 360.0, 179.0, -3.0, 720.0 + 2]) * DEG
    ok = condition(np.full(8, 200.0), theta, np.ones(8, bool), np.zeros(8, bool), offset)
    assert ok.tolist() == [True, True, False, False, True, False, True, True]
    # across the +-180 degree seam: theta = 179, phi = -179 differ by 2 degrees
    assert condition(
        np.array([80.0]), np.array([np.pi - DEG]), np.array([False]), np.array([False]), np.array([-np.pi + DEG])
    )[0]
    # touching and distance do not matter for orientto
    assert condition(np.array([19.0]), np.array([0.0]), np.array([True]), np.array([False]), np.array([0.0]))[0]


def test_condition_mixes_types():
    ok = condition(
        np.array([30.0, 30.0]),
        np.array([0.5, 0.5]),
        np.array([False, False]),
        np.array([True, False]),
        np.array([0.0, 0.0]),
    )
    assert ok.tolist() == [True, False]


FEW = [
    "moveto-cyan",
    "moveto-yellow",
    "orientto-blue-30",
    "orientto-green+0",
    "orientto-magenta+18",
    "orientto-orange-18",
]


def test_teacher_passes():
    table = imitation_test(teacher_policy_for, ImitationConfig(scenes=24), seed=0, interactions=FEW)
    for label in FEW:
        assert table.cell(label) >= 0.99, label
    assert np.isnan(table.cell("moveto-blue"))  # not tested
    assert np.sum(~np.isnan(table.success)) == len(FEW)
    it = as_interaction("moveto-cyan")
    assert np.all(table.episodes["longest_hold"][it.index] >= 100)
    assert np.all(table.episodes["final_distance"][it.index] <= 40)
    assert not table.episodes["final_touching"][it.index].any()


def test_still_policy_is_the_floor():
    n = 40
    orient = [i for i in ALL_INTERACTIONS if not i.is_moveto]
    table = imitation_test(still_policy_for, ImitationConfig(scenes=n), seed=0)
    assert np.all(table.success[0] == 0)  # no target starts within 40 cm
    assert np.nanmean(table.success[1:]) < 0.3
    assert np.nanmax(table.success[1:]) < 0.5
    # it passes an orientto scene exactly when the target already starts within 6 degrees
    for it in orient[::7]:
        scene = imitation_scenes(it, n, 0)
        _, theta = relative_polar(np.zeros((n, 3)), scene.positions)
        at_start = np.abs(wrap_angle(theta[:, 0] - it.offset)) <= np.radians(6)
        assert np.array_equal(table.episodes["success"][it.index], at_start)
        assert np.allclose(table.episodes["final_bearing_error"][it.index], wrap_angle(theta[:, 0] - it.offset))


def test_hold_must_be_consecutive():
    """A condition that holds 99 steps, breaks once, and holds 99 again is no success."""
    cfg = ImitationConfig()
    m = SuccessMonitor(np.array([0]), np.array([False]), np.array([0.0]), cfg)
    theta = [0.0] * 99 + [0.5] + [0.0] * 99
    for t, th in enumerate(theta):
        m.update(t + 1, np.array([[80.0]]), np.array([[th]]), np.array([[False]]))
    assert m.result()["longest_hold"][0] == 99 and not m.result()["success"][0]
    m.update(200, np.array([[80.0]]), np.array([[0.0]]), np.array([[False]]))
    assert m.result()["longest_hold"][0] == 100 and m.result()["success"][0]


def test_imitation_scenes_are_fresh():
    """Test scenes are deterministic and not the training scenes of the same seed."""
    a = imitation_scenes("moveto-cyan", 50, seed=0)
    assert np.array_equal(a.positions, imitation_scenes("moveto-cyan", 50, seed=0).positions)
    train, _ = random_scenes("moveto-cyan", 50, 0, DATA_STREAM)
    assert not np.any(np.all(a.positions[:, 0] == train.positions[:, 0], axis=1))
    assert not np.array_equal(a.positions, imitation_scenes("moveto-cyan", 50, seed=1).positions)
    assert not np.array_equal(a.positions, imitation_scenes("moveto-green", 50, seed=0).positions)


def test_success_table_json(tmp_path):
    table = imitation_test(
        teacher_policy_for, ImitationConfig(scenes=6, steps=120), interactions=["orientto-cyan+0", "moveto-blue"]
    )
    table.trained = trained_mask("3")
    d = table.to_json_dict()
    assert list(d["cells"]) == list(ALL_LABELS)
    for label, cell in d["cells"].items():
        assert set(cell) == {"success", "trained"}
        assert cell["trained"] is bool(trained_mask("3")[as_interaction(label).row, as_interaction(label).column])
    assert d["cells"]["orientto-cyan+0"]["success"] == table.cell("orientto-cyan+0")
    assert d["cells"]["moveto-blue"]["trained"] and not d["cells"]["moveto-cyan"]["trained"]
    path = tmp_path / "sub" / "table.json"
    write_json(path, d)
    assert json.loads(path.read_text())["cells"]["orientto-cyan+0"] == d["cells"]["orientto-cyan+0"]
    text = table.format("title")
    assert text.splitlines()[0] == "title" and text.count("*") == 7


def test_jobs_do_not_change_the_table():
    labels = ["moveto-orange", "orientto-cyan-30", "orientto-yellow+30"]
    cfg = ImitationConfig(scenes=10, steps=150)
    one = imitation_test(teacher_policy_for, cfg, interactions=labels, jobs=1)
    two = imitation_test(teacher_policy_for, cfg, interactions=labels, jobs=2)
    assert np.array_equal(one.success, two.success, equal_nan=True)
    for key in one.episodes:
        assert np.array_equal(one.episodes[key], two.episodes[key], equal_nan=True), key


def test_jobs_do_not_change_the_record():
    its = [as_interaction(l) for l in ("moveto-cyan", "orientto-green+18", "moveto-magenta")]
    scene = Scene.concatenate([random_scenes(i, 4, 0, 9)[0] for i in its])
    per_episode = [i for i in its for _ in range(4)]
    policy = TeacherPolicy.for_interactions(per_episode)
    one, _ = run_episodes(scene, policy, 90, jobs=1)
    two, _ = run_episodes(scene, policy, 90, jobs=2)
    for name in (
        "pose",
        "speeds",
        "target_distance",
        "target_bearing",
        "touching",
        "fraction",
        "hue",
        "dominant",
        "length",
    ):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    # and with a stop rule (dataset generation), on every recorded step
    a = generate_dataset(["moveto-yellow", "orientto-blue+0"], config=DataConfig(2, 1), jobs=1)
    b = generate_dataset(["moveto-yellow", "orientto-blue+0"], config=DataConfig(2, 1), jobs=2)
    for name in ("fraction", "speeds", "pose", "sequence_length"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_run_episodes_checks_its_input():
    scene, _ = random_scenes("moveto-cyan", 3, 0, 9)
    with pytest.raises(ValueError, match="steps"):
        run_episodes(scene, TeacherPolicy.for_interactions(["moveto-cyan"] * 3), 0)
    with pytest.raises(ValueError, match="shape"):
        run_episodes(scene, lambda obs: np.zeros((2, 2)), 5)


def test_a_network_policy_follows_the_episodes_it_is_asked_about():
    """NetworkPolicy gathers the sC rows of a part's episodes once; asked about other episodes
    (or the same array changed in place) it must answer for those, as a fresh policy does."""
    import torch

    from snnpb.episodes import Observation
    from snnpb.imitation import NetworkPolicy
    from snnpb.model import SNNPB, ModelConfig
    from snnpb.vision import Retina

    net = SNNPB(ModelConfig("hue-gaussian"), seed=0)
    concepts = torch.randn(6, net.config.n_pb, generator=torch.Generator().manual_seed(1))
    rng = np.random.default_rng(0)
    retina = Retina(
        fraction=rng.uniform(0, 1, (3, 9)), hue=rng.uniform(0, 2 * np.pi, (3, 9)), dominant=np.zeros((3, 9), int)
    )
    policy = NetworkPolicy(net, concepts)
    episodes = np.array([0, 1, 2])
    answers = []
    for ep in (episodes, np.array([3, 4, 5]), episodes):
        answers.append(policy(Observation(retina, np.zeros(3), np.zeros(3), ep, 0)))
        fresh = NetworkPolicy(net, concepts)(Observation(retina, np.zeros(3), np.zeros(3), ep.copy(), 0))
        np.testing.assert_array_equal(answers[-1], fresh)
    episodes[:] = [5, 4, 3]  # the same array, other episodes
    np.testing.assert_array_equal(
        policy(Observation(retina, np.zeros(3), np.zeros(3), episodes, 0)),
        NetworkPolicy(net, concepts)(Observation(retina, np.zeros(3), np.zeros(3), np.array([5, 4, 3]), 0)),
    )
    assert not np.array_equal(answers[0], answers[1])
