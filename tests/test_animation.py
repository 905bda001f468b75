"""Episode playback (snnpb.book.animation): frames, artists that follow the record, reproducible HTML."""

import re

import numpy as np
import pytest

from snnpb.book import animation
from snnpb.book.figures_world import object_colour
from snnpb.data import teacher_sequences
from snnpb.episodes import EpisodeSettings, Record
from snnpb.interactions import parse_label
from snnpb.world import single_scene

FRAME = re.compile(r'frames\[\d+\] = "data:image/png;base64,')


def synthetic_record(steps=9):
    """A made-up episode: the robot drives along a curve, the retina and speeds change every step."""
    t = np.arange(steps + 1)
    pose = np.stack([3.0 * t, 0.5 * t**2, 0.1 * t], axis=1)[:, None, :]  # (T+1, 1, 3)
    rng = np.random.default_rng(0)
    fraction = rng.uniform(0, 1, (steps, 1, 9)) * (rng.uniform(size=(steps, 1, 9)) > 0.3)
    hue = rng.uniform(0, 2 * np.pi, (steps, 1, 9))
    speeds = np.stack([np.linspace(-1.5, 1.5, steps), np.linspace(0.8, -0.2, steps)], axis=1)[:, None, :]
    return Record(
        pose=pose,
        speeds=speeds,
        target_distance=np.linspace(90, 40, steps + 1)[:, None],
        target_bearing=np.linspace(0.3, 0.0, steps + 1)[:, None],
        touching=np.zeros((steps + 1, 1, 2), bool),
        fraction=fraction,
        hue=hue,
        dominant=np.zeros((steps, 1, 9), int),
        length=np.array([steps]),
    )


SCENE = single_scene((62.0, 25.0), "cyan", dummy_xy=(55.0, -40.0), dummy_colour="orange")


def test_frame_steps_stride_cap_and_last_step():
    assert list(animation.frame_steps(7, every=2)) == [0, 2, 4, 6]
    assert list(animation.frame_steps(8, every=2)) == [0, 2, 4, 6, 7]  # the last step is always shown
    s = animation.frame_steps(250, every=2, max_frames=40)
    assert len(s) <= 40 and s[0] == 0 and s[-1] == 249 and (np.diff(s) > 0).all()
    assert list(animation.frame_steps(1)) == [0]
    with pytest.raises(ValueError, match="at least one step"):
        animation.frame_steps(0)


def test_artists_follow_the_record():
    rec = synthetic_record()
    anim = animation.animate_episode(SCENE, rec, every=1)
    pb = anim.playback
    assert len(list(anim.new_frame_seq())) == len(pb.steps) == 9
    for frame in (0, 4, 8):
        pb.draw(frame)
        t = pb.steps[frame]
        x, y, h = rec.pose[t, 0]
        assert np.allclose(pb.robot.center, (x, y))
        assert np.allclose(pb.heading.get_xydata()[1], (x + 12 * np.cos(h), y + 12 * np.sin(h)))
        assert np.allclose(pb.fov.center, (x, y)) and np.isclose(pb.fov.theta1, np.degrees(h) - 60)
        assert np.allclose(pb.trail.get_xydata(), rec.pose[: t + 1, 0, :2])
        for s, bar in enumerate(pb.bars):
            f = rec.fraction[t, 0, s]
            assert np.isclose(bar.get_height(), f) and np.isclose(bar.get_y(), 0.5 - f / 2)
            if f > 0:
                assert np.allclose(bar.get_facecolor()[:3], object_colour(rec.hue[t, 0, s]))
        assert np.allclose(pb.cursor.get_xdata(), t)
        assert np.allclose(pb.dots.get_ydata(), np.clip(rec.speeds[t, 0], -1, 1))  # as the robot executes them
    anim.to_jshtml()  # render once (an animation never rendered warns when it is deleted)


def test_wrong_inputs_are_refused():
    rec = synthetic_record()
    with pytest.raises(ValueError, match="episode 3 is not in the record"):
        animation.animate_episode(SCENE, rec, episode=3)
    with pytest.raises(ValueError, match="scene has 2 rows"):
        animation.animate_episode(SCENE.subset([0, 0]), rec)


def test_teacher_episode_html_frames_size_and_reproducibility():
    rec = teacher_sequences(SCENE, [parse_label("moveto-cyan")], EpisodeSettings())
    n = int(rec.length[0])
    html = animation.playback_html(SCENE, rec, 0, title="moveto-cyan")
    steps = animation.frame_steps(n)
    assert len(FRAME.findall(html)) == len(steps) <= animation.MAX_FRAMES
    assert len(html) < 1.5e6, f"{len(html) / 1e6:.2f} MB is too much for a notebook"
    assert html == animation.playback_html(SCENE, rec, 0, title="moveto-cyan")  # same bytes on every run
    assert "://" not in html, "the player asks nothing of the network (matplotlib links Font Awesome from a CDN)"
    other = animation.playback_html(SCENE, rec, 0, title="moveto-cyan", max_frames=5)
    ids = {re.search(r'id="_anim_img(\w+)"', h).group(1) for h in (html, other)}
    assert len(ids) == 2, "different animations get different player ids"
    assert len(FRAME.findall(other)) == 5


def test_blitted_frames_match_full_draws():
    """The player's frames draw only the moving artists over a cached background; they must look
    like frames drawn whole (to_jshtml), up to antialiasing at a few edges and the palette's
    (frame_png, 64 colours) rounding of their shades."""
    import base64
    import io

    from PIL import Image

    rec = teacher_sequences(SCENE, [parse_label("moveto-cyan")], EpisodeSettings())
    fast = animation.playback_html(SCENE, rec, 0, title="moveto-cyan", max_frames=6)
    whole = animation.animate_episode(SCENE, rec, 0, title="moveto-cyan", max_frames=6).to_jshtml()
    data = re.compile(r"data:image/png;base64,([A-Za-z0-9+/=\\\n]+)")
    a, b = data.findall(fast), data.findall(whole)
    assert len(a) == len(b) == 6
    for x, y in zip(a, b):
        img = [
            np.asarray(Image.open(io.BytesIO(base64.b64decode(s.replace("\\\n", "")))).convert("RGB"), dtype=int)
            for s in (x, y)
        ]
        assert img[0].shape == img[1].shape
        differ = (np.abs(img[0] - img[1]).sum(-1) > 60).mean()
        assert differ < 0.005, f"{100 * differ:.2f}% of the pixels differ"
    assert a[0] != a[-1]  # the frames move
