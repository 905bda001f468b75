"""The pymunk world: contacts, batching, differential drive and scene sampling (book/choices.md, World)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from snnpb.calibration import DEFAULT_CALIBRATION, Calibration
from snnpb.interactions import HUES_DEG
from snnpb.world import (
    FIELD_OF_VIEW,
    Arenas,
    Scene,
    WorldConfig,
    colour_hue,
    relative_polar,
    sample_scenes,
    single_scene,
    wrap_angle,
)

WORLD = WorldConfig()
CONTACT = WORLD.robot_radius + WORLD.object_radius  # centre distance at contact: 18.5 cm
B = DEFAULT_CALIBRATION.wheel_separation


def _scene_row(positions, present=(True, False)):
    n = len(positions)
    return Scene(np.asarray(positions, dtype=float), np.zeros((n, 2)), np.tile(present, (n, 1)))


# --- contacts -----------------------------------------------------------------------------------


@settings(max_examples=12, deadline=None)
@given(x=st.floats(25.0, 150.0), y=st.floats(-1.5, 1.5), dummy=st.booleans())
def test_driving_into_an_object_stops_at_contact(x, y, dummy):
    """Full speed straight at a cylinder for 200 steps: the robot never sinks more than 0.5 cm
    into it, pymunk reports the contact, and reported no contact before it."""
    scene = single_scene((x, y), "cyan", (x, y + 60.0) if dummy else None, "orange")
    arenas = Arenas(scene)
    assert not arenas.touching.any()
    distance, touching = [], []
    for _ in range(200):
        arenas.step(np.array([[1.0, 1.0]]))
        r, _ = relative_polar(arenas.pose, scene.positions)
        distance.append(r[0, 0])
        touching.append(arenas.touching[0].copy())
    distance, touching = np.array(distance), np.array(touching)
    assert distance.min() >= CONTACT - 0.5
    assert distance[-1] <= CONTACT + 0.5  # it did reach the object ...
    assert touching[-1, 0]  # ... and the contact is reported at the end
    assert not touching[:, 1].any()  # the dummy, 60 cm to the side, is never touched
    apart = distance > CONTACT + 0.5
    assert apart.any() and not touching[apart, 0].any()  # no contact reported before contact
    first = np.argmax(touching[:, 0])
    assert touching[first:, 0].all()  # pressing on, the contact persists


def test_no_contact_when_the_robot_turns_in_place_or_stands():
    scene = _scene_row([[[50.0, 0.0], [0.0, 0.0]], [[-60.0, 10.0], [0.0, 0.0]]])
    arenas = Arenas(scene)
    for _ in range(30):
        arenas.step(np.array([[-1.0, 1.0], [0.0, 0.0]]))
    assert not arenas.touching.any()


# --- batching -----------------------------------------------------------------------------------


def _drive(scene, speeds, config=WORLD):
    """Open-loop run; returns poses (T+1, N, 3) and contacts (T+1, N, K)."""
    arenas = Arenas(scene, config)
    poses, touching = [arenas.pose.copy()], [arenas.touching.copy()]
    for s in speeds:
        arenas.step(s)
        poses.append(arenas.pose.copy())
        touching.append(arenas.touching.copy())
    return np.stack(poses), np.stack(touching)


@pytest.fixture(scope="module")
def crowd():
    """1,000 random scenes driven mostly forward with random turns, so many robots hit objects."""
    rng = np.random.default_rng(7)
    n, steps = 1000, 120
    scene = sample_scenes(
        rng, np.full(n, colour_hue("cyan")), np.where(rng.random(n) < 0.2, np.nan, colour_hue("orange"))
    )
    speeds = np.empty((steps, n, 2))
    speeds[..., 0] = rng.uniform(0.2, 1.0, (steps, n))
    speeds[..., 1] = np.clip(speeds[..., 0] + rng.normal(0, 0.15, (steps, n)), -1, 1)
    poses, touching = _drive(scene, speeds)
    return scene, speeds, poses, touching


def test_crowd_has_contacts(crowd):
    *_, touching = crowd
    assert touching.any(axis=(0, 2)).sum() > 50  # the check below covers arenas with contacts


def test_arena_alone_equals_arena_among_1000(crowd):
    scene, speeds, poses, touching = crowd
    touched = np.flatnonzero(touching.any(axis=(0, 2)))
    slots = sorted({0, 1, 255, 256, 257, 511, 640, 998, 999, int(touched[0]), int(touched[-1])})
    for slot in slots:
        alone_pose, alone_touch = _drive(scene.subset([slot]), speeds[:, [slot]])
        assert np.array_equal(alone_pose[:, 0], poses[:, slot]), f"slot {slot}"
        assert np.array_equal(alone_touch[:, 0], touching[:, slot]), f"slot {slot}"


def test_result_does_not_depend_on_chunking(crowd):
    scene, speeds, poses, touching = crowd
    rows = np.arange(0, 1000, 97)  # spread over the grid, so they land in other slots again
    chunked_pose, chunked_touch = _drive(scene.subset(rows), speeds[:, rows], WorldConfig(arenas_per_space=3))
    assert np.array_equal(chunked_pose, poses[:, rows])
    assert np.array_equal(chunked_touch, touching[:, rows])


# --- differential drive -------------------------------------------------------------------------


def _open_field(n):
    return _scene_row(np.tile([[[-70.0, 70.0], [0.0, 0.0]]], (n, 1, 1)))  # object far behind-left


def test_turning_in_place():
    """vL = -vR (orientto): the robot stays where it is and turns by (vR - vL) / b per step."""
    v_right = np.array([-1.0, -0.6, -0.05, 0.0, 0.05, 0.3, 1.0])
    speeds = np.stack([-v_right, v_right], axis=1)
    poses, _ = _drive(_open_field(len(v_right)), [speeds] * 40)
    assert np.abs(poses[:, :, :2] - poses[0, :, :2]).max() < 1e-6
    turn = np.diff(poses[:, :, 2], axis=0)  # (T, N)
    # from the second step on (pymunk's first substep still integrates the previous velocity)
    assert np.allclose(turn[1:], (v_right - (-v_right)) / B, atol=1e-9, rtol=0)
    assert np.all(np.abs(turn[0]) <= np.abs(2 * v_right / B) + 1e-12)  # never overshoots


@settings(max_examples=15, deadline=None)
@given(v=st.floats(-1.0, 1.0), heading_steps=st.integers(0, 12))
def test_forward_speed_is_displacement_per_step(v, heading_steps):
    """vL = vR = v moves the robot v cm per step along its heading, without turning."""
    arenas = Arenas(_open_field(1))
    for _ in range(heading_steps):  # first turn in place to some heading
        arenas.step(np.array([[-1.0, 1.0]]))
    arenas.step(np.array([[0.0, 0.0]]))  # and come to rest
    heading = arenas.pose[0, 2]
    prev = arenas.pose.copy()
    arenas.step(np.array([[v, v]]))  # one step to get going (first substep lag)
    for _ in range(20):
        prev = arenas.pose.copy()
        arenas.step(np.array([[v, v]]))
        d = arenas.pose[0] - prev[0]
        assert d[0] == pytest.approx(v * np.cos(heading), abs=1e-6)
        assert d[1] == pytest.approx(v * np.sin(heading), abs=1e-6)
        assert abs(d[2]) < 1e-9


def test_arc_obeys_differential_drive():
    """General (vL, vR): v = (vL + vR) / 2 along the heading and omega = (vR - vL) / b."""
    v_left, v_right = 0.3, 0.8
    poses, _ = _drive(_open_field(1), [np.array([[v_left, v_right]])] * 30)
    turn = np.diff(poses[:, 0, 2])
    assert np.allclose(turn[1:], (v_right - v_left) / B, atol=1e-9)
    step = np.diff(poses[:, 0, :2], axis=0)
    assert np.allclose(np.hypot(*step[1:].T), (v_left + v_right) / 2, atol=1e-3)


def test_wheel_speeds_are_clipped():
    wild = np.array([[5.0, 5.0], [-3.0, 2.0], [1.5, -7.0], [-1.0001, 0.5]])
    tame = np.clip(wild, -1, 1)
    scene = _open_field(4)
    wild_pose, _ = _drive(scene, [wild] * 15)
    tame_pose, _ = _drive(scene, [tame] * 15)
    assert np.array_equal(wild_pose, tame_pose)
    # and not trivially: unclipped 5 cm/step would have moved the first robot 75 cm
    assert np.hypot(*wild_pose[-1, 0, :2]) < 15.0 + 1e-6


@pytest.mark.parametrize("shape", [(3,), (3, 1), (3, 3), (2, 2), (4, 2), (3, 2, 1), ()])
def test_wrong_wheel_speed_shapes(shape):
    arenas = Arenas(_open_field(3))
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        arenas.step(np.zeros(shape))
    assert arenas.steps_taken == 0


def test_scene_validation():
    with pytest.raises(ValueError):
        Scene(np.zeros((2, 2, 2)), np.zeros((2, 3)), np.ones((2, 2), bool))
    with pytest.raises(ValueError):
        Scene(np.zeros((2, 2)), np.zeros(2), np.ones(2, bool))
    with pytest.raises(ValueError, match="target"):
        Scene(np.zeros((1, 2, 2)), np.zeros((1, 2)), np.array([[False, True]]))
    with pytest.raises(ValueError, match="colour"):
        colour_hue("teal")
    with pytest.raises(ValueError):
        Arenas(_open_field(2), WorldConfig(arenas_per_space=0))


def test_single_scene():
    s = single_scene((70, -10), "yellow", (60, 40), "blue")
    assert np.array_equal(s.positions[0], [[70, -10], [60, 40]])
    assert np.allclose(np.degrees(s.hues[0]), [HUES_DEG["yellow"], HUES_DEG["blue"]])
    assert s.present.tolist() == [[True, True]]
    assert single_scene((70, 0)).present.tolist() == [[True, False]]


# --- geometry helpers ---------------------------------------------------------------------------


@given(st.floats(-1e4, 1e4))
def test_wrap_angle(a):
    w = wrap_angle(a)
    assert -np.pi <= w <= np.pi  # [-pi, pi); pi itself where a lies within rounding of -pi
    k = (a - w) / (2 * np.pi)
    assert k == pytest.approx(round(k), abs=1e-6)


def test_relative_polar_convention():
    """Bearing positive to the left (counter-clockwise), measured from the heading."""
    pose = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, np.pi / 2], [0.0, 0.0, np.pi]])
    positions = np.array([[[0.0, 50.0]], [[10.0, 30.0]], [[0.0, -20.0]]])
    r, theta = relative_polar(pose, positions)
    assert np.allclose(r[:, 0], [50, 30, 20])
    assert np.allclose(theta[:, 0], [np.pi / 2, 0.0, np.pi / 2])


# --- scene sampling -----------------------------------------------------------------------------


def _segment_distance(p, b):
    """Distance of point p from the segment 0-b (independent of the module's helper)."""
    t = np.clip(np.dot(p, b) / np.dot(b, b), 0.0, 1.0)
    return float(np.linalg.norm(p - t * b))


def _check_placement(scene, cal, world=WORLD, fov=FIELD_OF_VIEW):
    rad = world.object_radius
    for row in range(len(scene)):
        objects = [k for k in range(2) if scene.present[row, k]]
        assert objects[0] == 0
        for k in objects:
            x, y = scene.positions[row, k]
            d = np.hypot(x, y)
            assert d >= cal.min_object_distance
            # fully inside the field of view: bearing plus angular half width within 60 degrees
            assert abs(np.arctan2(y, x)) + np.arcsin(rad / d) <= fov / 2 + 1e-12
            assert cal.area_near <= x <= cal.area_near + cal.area_depth
            assert -cal.area_width / 2 <= y <= cal.area_width / 2
        if scene.present[row, 1]:
            target, dummy = scene.positions[row]
            assert np.linalg.norm(target - dummy) >= 2 * rad + cal.min_object_gap
            assert _segment_distance(dummy, target) >= cal.corridor


CALIBRATIONS = [
    DEFAULT_CALIBRATION,
    Calibration(corridor=20.0, min_object_gap=2.0),
    Calibration(corridor=0.0, min_object_distance=30.0, area_near=0.0, area_depth=100.0, area_width=80.0),
]


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1), n=st.integers(1, 60), dummy_share=st.floats(0, 1), cal=st.sampled_from(CALIBRATIONS)
)
def test_sampled_scenes_obey_the_placement_rules(seed, n, dummy_share, cal):
    rng = np.random.default_rng(seed)
    target_hues = rng.uniform(0, 2 * np.pi, n)
    dummy_hues = np.where(rng.random(n) < dummy_share, rng.uniform(0, 2 * np.pi, n), np.nan)
    scene = sample_scenes(np.random.default_rng(seed), target_hues, dummy_hues, cal)
    assert len(scene) == n
    assert np.array_equal(scene.present[:, 1], ~np.isnan(dummy_hues))
    assert scene.present[:, 0].all()
    assert np.array_equal(scene.hues[:, 0], target_hues)
    assert np.array_equal(scene.hues[scene.present[:, 1], 1], dummy_hues[~np.isnan(dummy_hues)])
    _check_placement(scene, cal)


def test_targets_start_beyond_the_moveto_radius():
    rng = np.random.default_rng(3)
    scene = sample_scenes(rng, np.zeros(2000), np.full(2000, 1.0))
    assert (
        np.hypot(*scene.positions[:, 0].T).min() > 40.0
    )  # book/choices.md, World: a robot that stands still fails moveto
    # the corridor is really in force: without it, dummies would lie in the way in many scenes
    free = sample_scenes(np.random.default_rng(3), np.zeros(2000), np.full(2000, 1.0), Calibration(corridor=0.0))
    in_way = [_segment_distance(d, t) < DEFAULT_CALIBRATION.corridor for t, d in free.positions]
    assert np.mean(in_way) > 0.1


def test_sampling_is_deterministic():
    hues, dummies = np.full(50, 1.0), np.where(np.arange(50) % 6 == 0, np.nan, 2.0)
    a = sample_scenes(np.random.default_rng(11), hues, dummies)
    b = sample_scenes(np.random.default_rng(11), hues, dummies)
    c = sample_scenes(np.random.default_rng(12), hues, dummies)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.present, b.present)
    assert not np.array_equal(a.positions[:, 0], c.positions[:, 0])
    assert np.all(np.any(a.positions[:, 0] != c.positions[:, 0], axis=1))  # every scene differs


def test_sampling_rejects_bad_input():
    with pytest.raises(ValueError, match="dummy_hues"):
        sample_scenes(np.random.default_rng(0), np.zeros(3), np.zeros(2))
    with pytest.raises(RuntimeError, match="converge"):
        sample_scenes(np.random.default_rng(0), np.zeros(2), np.zeros(2), Calibration(min_object_distance=500.0))
