"""The 9-sector retina and its encodings (book/choices.md, Vision)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from snnpb.interactions import COLOURS, HUES_DEG
from snnpb.vision import VISUAL_SIZES, Retina, RetinaConfig, hue_to_rgb, see, see_polar, vertical_extent
from snnpb.world import Scene, WorldConfig, colour_hue, single_scene

WORLD = WorldConfig()
RETINA = RetinaConfig()
W = RETINA.sector_width  # 13.3 degrees
HALF_FOV = RETINA.field_of_view / 2
R_OBJ = WORLD.object_radius
ORIGIN = np.zeros((1, 3))


def half_width(d):
    return np.arcsin(R_OBJ / d)


def extent(d):
    """Vertical angle an object at distance d spans, by hand from book/choices.md, Vision (camera 7 cm up, 25 cm tall)."""
    half = RETINA.vertical_field / 2
    return min(np.arctan(7.0 / d), half) + min(np.arctan(18.0 / d), half)


def sector_edges():
    """(left, right) bearing bounds of each sector; sector 0 is the leftmost (+60 to +46.7 deg)."""
    left = HALF_FOV - W * np.arange(9)
    return left, left - W


def overlap(a_lo, a_hi, b_lo, b_hi):
    return max(0.0, min(a_hi, b_hi) - max(a_lo, b_lo))


def polar(objects):
    """see_polar inputs for one robot from [(distance, bearing, hue), ...]."""
    r = np.array([[o[0] for o in objects]], dtype=float)
    theta = np.array([[o[1] for o in objects]], dtype=float)
    hues = np.array([[o[2] for o in objects]], dtype=float)
    return r, theta, hues


def brute_force(r, theta, hues, present, rays_per_sector=4000):
    """Reference retina by ray casting: per ray, the nearest object whose silhouette it crosses."""
    left, _ = sector_edges()
    fraction = np.zeros(9)
    per_object = np.zeros((9, r.shape[1]))
    for s in range(9):
        rays = left[s] - W * (np.arange(rays_per_sector) + 0.5) / rays_per_sector
        inside = present[0] & (
            np.abs(((rays[:, None] - theta[0]) + np.pi) % (2 * np.pi) - np.pi) < np.arcsin(np.clip(R_OBJ / r[0], 0, 1))
        )
        dist = np.where(inside, r[0], np.inf)
        hit = np.isfinite(dist).any(axis=1)
        nearest = np.argmin(dist, axis=1)
        for ray in np.flatnonzero(hit):
            per_object[s, nearest[ray]] += extent(r[0, nearest[ray]]) * W / rays_per_sector
        fraction[s] = per_object[s].sum() / (W * RETINA.vertical_field)
    return np.minimum(fraction, 1.0), per_object


# --- geometry -----------------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(d=st.floats(13.0, 400.0))
def test_object_dead_ahead_is_symmetric(d):
    ret = see_polar(*polar([(d, 0.0, colour_hue("green"))]), present=[[True]])
    f = ret.fraction[0]
    assert np.allclose(f, f[::-1], atol=1e-12)
    assert f[4] > 0 and ret.dominant[0, 4] == 0
    assert np.array_equal(ret.dominant[0], ret.dominant[0, ::-1])
    # the centre sector holds the most, and coverage falls off away from it
    assert np.all(np.diff(f[:5]) >= -1e-12)


@st.composite
def objects_well_inside(draw, shift=W, margin=np.radians(1.0)):
    """1-2 objects whose silhouettes stay inside the field both as given and moved right by `shift`."""
    objs = []
    for k in range(draw(st.integers(1, 2))):
        d = draw(st.floats(20.0, 200.0))
        hw = half_width(d)
        lo, hi = -HALF_FOV + shift + hw + margin, HALF_FOV - hw - margin
        u = draw(st.floats(0.0, 1.0))
        objs.append((d, lo + u * (hi - lo), colour_hue(COLOURS[k])))
    return objs


@settings(max_examples=40, deadline=None)
@given(objs=objects_well_inside())
def test_turning_left_by_one_sector_shifts_the_retina_right(objs):
    """Rotate the robot left by one sector width: the image moves one sector to the right."""
    positions = np.array([[[d * np.cos(b), d * np.sin(b)] for d, b, _ in objs]])
    scene = Scene(positions, np.array([[h for *_, h in objs]]), np.ones((1, len(objs)), bool))
    base = see(np.array([[0.0, 0.0, 0.0]]), scene)
    turned = see(np.array([[0.0, 0.0, W]]), scene)
    assert base.fraction[0, 8] == 0 and turned.fraction[0, 0] == 0  # nothing falls off the edge
    assert np.allclose(turned.fraction[0, 1:], base.fraction[0, :-1], atol=1e-9)
    agree = turned.dominant[0, 1:] == base.dominant[0, :-1]
    # the dominant object can only differ where two objects cover a sector almost equally
    assert agree.all() or np.allclose(turned.fraction[0, 1:][~agree], base.fraction[0, :-1][~agree], atol=1e-9)
    assert np.array_equal(turned.hue[0, 1:][agree], base.hue[0, :-1][agree])


@settings(max_examples=40, deadline=None)
@given(d1=st.floats(20.0, 150.0), ratio=st.floats(1.05, 4.0), bearing=st.floats(-0.7, 0.7))
def test_hidden_object_adds_nothing(d1, ratio, bearing):
    """A farther object at the same bearing is narrower and completely hidden by the nearer one."""
    d2 = d1 * ratio
    near = (d1, bearing, colour_hue("blue"))
    far = (d2, bearing, colour_hue("orange"))
    r, theta, hues = polar([far, near])  # the hidden one is object 0, so it can not win by index
    both = see_polar(r, theta, hues, [[True, True]])
    alone = see_polar(r, theta, hues, [[False, True]])
    assert np.allclose(both.fraction, alone.fraction, atol=1e-12)
    assert np.array_equal(both.dominant, alone.dominant)
    assert np.array_equal(both.hue, alone.hue)
    assert (both.dominant[0] != 0).all()
    # the farther object alone would be seen
    assert see_polar(r, theta, hues, [[True, False]]).fraction.sum() > 0


def test_partly_hidden_object_contributes_its_uncovered_part():
    d1, d2, b2 = 50.0, 100.0, np.radians(9.0)
    near_lo, near_hi = -half_width(d1), half_width(d1)  # +-7.47 deg
    far_lo, far_hi = b2 - half_width(d2), b2 + half_width(d2)  # 5.27 .. 12.73 deg
    assert near_lo < far_lo < near_hi < far_hi  # the far object is partly behind the near one
    r, theta, hues = polar([(d1, 0.0, colour_hue("cyan")), (d2, b2, colour_hue("magenta"))])
    ret = see_polar(r, theta, hues, [[True, True]])
    left, right = sector_edges()
    for s in range(9):
        near_area = overlap(near_lo, near_hi, right[s], left[s]) * extent(d1)
        far_area = overlap(near_hi, far_hi, right[s], left[s]) * extent(d2)  # only the uncovered part
        assert ret.fraction[0, s] == pytest.approx((near_area + far_area) / (W * RETINA.vertical_field), abs=1e-12)
    # sector 3 (+6.7 .. +20 deg): 0.8 deg of the near object, 5.3 deg of the far one
    assert ret.dominant[0, 3] == 1 and ret.hue[0, 3] == pytest.approx(colour_hue("magenta"))
    assert ret.dominant[0, 4] == 0 and ret.dominant[0, 5] == 0
    # without occlusion the far object would cover more of sector 3
    alone = see_polar(r, theta, hues, [[False, True]])
    assert alone.fraction[0, 3] > ret.fraction[0, 3] - overlap(near_lo, near_hi, right[3], left[3]) * extent(d1) / (
        W * RETINA.vertical_field
    )


@st.composite
def random_objects(draw):
    k = draw(st.integers(1, 3))
    return [
        (
            draw(st.floats(13.0, 250.0)),
            draw(st.floats(-np.pi, np.pi)),
            draw(st.floats(0, 2 * np.pi)),
            draw(st.booleans()) or i == 0,
        )
        for i in range(k)
    ]


@settings(max_examples=25, deadline=None)
@given(objs=random_objects())
def test_analytic_retina_matches_ray_casting(objs):
    r, theta, hues = polar(objs)
    present = np.array([[o[3] for o in objs]])
    ret = see_polar(r, theta, hues, present)
    want, per_object = brute_force(r, theta, hues, present)
    assert np.allclose(ret.fraction[0], want, atol=3e-3)
    for s in range(9):
        if per_object[s].sum() == 0:
            assert ret.dominant[0, s] == -1
        else:
            top = np.sort(per_object[s])[::-1]
            if (
                len(top) == 1 or top[0] - top[1] > 0.01 * top[0] + 8 * W / 4000 * RETINA.vertical_field
            ):  # a clear winner
                assert ret.dominant[0, s] == np.argmax(per_object[s])


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 20),
    k=st.integers(1, 4),
    spread=st.sampled_from([20.0, 60.0, 300.0]),
    coverage=st.sampled_from(["area", "angular"]),
)
def test_fraction_always_in_unit_interval(seed, n, k, spread, coverage):
    rng = np.random.default_rng(seed)
    pose = np.column_stack([rng.uniform(-50, 50, (n, 2)), rng.uniform(-10, 10, n)])
    # objects anywhere around the robot, some right next to it (not inside it)
    bearing = rng.uniform(-np.pi, np.pi, (n, k))
    dist = WORLD.robot_radius + R_OBJ + rng.exponential(spread, (n, k))
    positions = pose[:, None, :2] + np.stack([dist * np.cos(bearing), dist * np.sin(bearing)], axis=-1)
    present = rng.random((n, k)) < 0.8
    present[:, 0] = True
    scene = Scene(positions, rng.uniform(0, 2 * np.pi, (n, k)), present)
    ret = see(pose, scene, retina=RetinaConfig(coverage=coverage))
    assert ret.fraction.shape == (n, 9)
    assert np.all((ret.fraction >= 0) & (ret.fraction <= 1))
    assert np.array_equal(ret.fraction > 0, ret.dominant >= 0)  # seen exactly where something is
    assert np.all(ret.dominant < k)
    assert np.all(present[np.arange(n)[:, None], np.maximum(ret.dominant, 0)] | (ret.dominant < 0))
    assert np.all(ret.hue[ret.empty] == 0)


def test_very_near_object_fills_the_sectors():
    ret = see_polar(*polar([(R_OBJ + 0.01, 0.0, 1.0)]), present=[[True]])
    # 7 cm below and 18 cm above at 6.5 cm away exceed the 45 degree half field: clipped
    assert np.allclose(ret.fraction[0], 1.0, rtol=0, atol=1e-12)


# --- what is seen and how much ------------------------------------------------------------------


def test_objects_behind_or_outside_the_field_are_not_seen():
    for bearing in (np.pi, -np.pi + 0.01, np.radians(120), np.radians(-90), HALF_FOV + half_width(60) + 1e-6):
        ret = see_polar(*polar([(60.0, bearing, 1.0)]), present=[[True]])
        assert np.all(ret.fraction == 0) and np.all(ret.dominant == -1), np.degrees(bearing)
    # straight behind, in world coordinates
    ret = see(ORIGIN, single_scene((-80.0, 0.0)))
    assert np.all(ret.fraction == 0)
    # half outside the field: only the inner half counts
    edge = see_polar(*polar([(60.0, HALF_FOV, 1.0)]), present=[[True]])
    assert edge.fraction[0, 0] == pytest.approx(
        half_width(60.0) * extent(60.0) / (W * RETINA.vertical_field), abs=1e-12
    )


def test_absent_objects_are_not_seen():
    ret = see(ORIGIN, Scene(np.array([[[200.0, 0.0], [60.0, 0.0]]]), np.array([[1.0, 2.0]]), np.array([[True, False]])))
    assert ret.dominant[0, 4] == 0 and ret.hue[0, 4] == 1.0


@settings(max_examples=30, deadline=None)
@given(d=st.floats(20.0, 200.0), farther=st.floats(1.01, 3.0))
def test_nearer_objects_cover_more(d, farther):
    near = see(ORIGIN, single_scene((d, 0.0))).fraction
    far = see(ORIGIN, single_scene((d * farther, 0.0))).fraction
    assert near[0, 4] > far[0, 4]
    assert near.sum() > far.sum()
    assert vertical_extent(np.array(d), WORLD, RETINA) > vertical_extent(np.array(d * farther), WORLD, RETINA)


@pytest.mark.parametrize("d", [60.0, 80.0, 140.0])
def test_coverage_in_one_sector_by_hand(d):
    """An object fully inside the centre sector: angular width / sector width ('angular'), and
    angular width x vertical extent / (sector width x vertical field) ('area', book/choices.md, Vision)."""
    assert 2 * half_width(d) < W
    objs = polar([(d, 0.0, 1.0)])
    angular = see_polar(*objs, present=[[True]], retina=RetinaConfig(coverage="angular")).fraction[0]
    area = see_polar(*objs, present=[[True]]).fraction[0]
    assert angular[4] == pytest.approx(2 * np.arcsin(6.5 / d) / np.radians(120 / 9), rel=1e-12)
    assert area[4] == pytest.approx(
        2 * np.arcsin(6.5 / d) * (np.arctan(7 / d) + np.arctan(18 / d)) / (np.radians(120 / 9) * np.radians(90)),
        rel=1e-12,
    )
    assert np.count_nonzero(angular) == np.count_nonzero(area) == 1


def test_angular_fraction_does_not_depend_on_height():
    """With 'angular' coverage the vertical extent plays no part (near and far halves alike)."""
    objs = polar([(40.0, np.radians(20), 1.0), (120.0, np.radians(-25), 2.0)])
    ret = see_polar(*objs, present=[[True, True]], retina=RetinaConfig(coverage="angular"))
    left, right = sector_edges()
    for s in range(9):
        want = sum(
            overlap(b - half_width(d), b + half_width(d), right[s], left[s])
            for d, b in [(40.0, np.radians(20)), (120.0, np.radians(-25))]
        )
        assert ret.fraction[0, s] == pytest.approx(want / W, abs=1e-12)


def test_retina_config_validation():
    with pytest.raises(ValueError, match="coverage"):
        RetinaConfig(coverage="solid")
    assert RetinaConfig().sector_width == pytest.approx(np.radians(120 / 9))
    assert np.allclose(np.degrees(RETINA.sector_centres()), 60 - 120 / 9 * (np.arange(9) + 0.5))


# --- encodings ----------------------------------------------------------------------------------


def test_encoding_sizes():
    ret = see(np.zeros((4, 3)), Scene.concatenate([single_scene((60.0, 10.0), c) for c in COLOURS[:4]]))
    assert ret.encode("hue").shape == (4, 27) == (4, VISUAL_SIZES["hue"])
    assert ret.encode("rgb").shape == (4, 36) == (4, VISUAL_SIZES["rgb"])
    with pytest.raises(ValueError, match="code"):
        ret.encode("hsv")


@pytest.mark.parametrize("colour", COLOURS)
def test_empty_and_covered_sectors_in_both_codes(colour):
    ret = see(ORIGIN, single_scene((70.0, 0.0), colour))  # covers only the centre sector
    hue = np.radians(HUES_DEG[colour])
    hue_code = ret.encode("hue").reshape(9, 3)
    rgb_code = ret.encode("rgb").reshape(9, 4)
    empty = np.arange(9) != 4
    assert np.array_equal(ret.empty[0], empty)
    assert np.all(hue_code[empty] == 0) and np.all(rgb_code[empty] == 0)  # fraction and colour
    assert hue_code[4, 0] == rgb_code[4, 0] == ret.fraction[0, 4] > 0
    assert hue_code[4, 1:] == pytest.approx([np.cos(hue), np.sin(hue)], abs=1e-12)
    assert rgb_code[4, 1:] == pytest.approx(hue_to_rgb(hue), abs=1e-12)


def test_empty_retina_is_all_zeros():
    ret = see(ORIGIN, single_scene((-100.0, 5.0), "blue"))
    assert np.all(ret.encode("hue") == 0) and np.all(ret.encode("rgb") == 0)


@pytest.mark.parametrize(
    "colour,rgb",
    [
        ("blue", (0, 0, 1)),
        ("cyan", (0, 1, 1)),
        ("green", (0, 1, 0)),
        ("yellow", (1, 1, 0)),
        ("orange", (1, 0.5, 0)),
        ("magenta", (1, 0, 1)),
    ],
)
def test_rgb_of_the_six_colours(colour, rgb):
    assert hue_to_rgb(colour_hue(colour)) == pytest.approx(rgb, abs=1e-12)


@given(st.floats(0, 2 * np.pi))
def test_hsv_to_rgb_is_a_full_colour(h):
    rgb = hue_to_rgb(h)
    assert np.all((rgb >= 0) & (rgb <= 1))
    assert rgb.max() == pytest.approx(1.0) and rgb.min() == pytest.approx(0.0, abs=1e-12)  # S = V = 1
    assert np.allclose(hue_to_rgb(h + 2 * np.pi), rgb)


def test_retina_encode_uses_dominant_colour():
    """Two objects in one sector: the colour of the one covering more area is reported."""
    r, theta, hues = polar([(60.0, np.radians(3), colour_hue("blue")), (150.0, np.radians(-4.5), colour_hue("yellow"))])
    ret = see_polar(r, theta, hues, [[True, True]])
    assert ret.dominant[0, 4] == 0
    code = ret.encode("rgb").reshape(9, 4)
    assert code[4, 1:] == pytest.approx((0, 0, 1))
    assert isinstance(ret, Retina)
