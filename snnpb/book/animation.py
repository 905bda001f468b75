"""Episode playback: a recorded episode as a matplotlib animation, and as HTML/JS for a notebook.

An episode recorded by `episodes.run_episodes(..., record=True)` (a `Record`) holds, for every
step t, the robot's pose, the retina it saw (9 sectors: coverage and dominant hue, book/choices.md, Vision) and
the wheel speeds its policy chose. `animate_episode` replays one episode of it in three panels:

    top view      robot, its 120 deg field of view in 9 sectors, target and dummy, the trail so far
    retina        the nine sectors at step t, as `plots.draw_retina` draws them
    wheel speeds  vL(t) and vR(t) over the whole episode, a cursor at step t

`playback_html` renders it with `FuncAnimation.to_jshtml` (frames embedded as PNG, a JavaScript
player), small enough to store in a notebook (a few dozen palette PNG frames, `frame_png`), and identical from
run to run: matplotlib draws the frames deterministically, and the player's random element id is
replaced by one derived from the frames themselves. `playback` wraps that for `IPython.display`.

The figure is a bare `matplotlib.figure.Figure` (not made through pyplot), so building an
animation never leaves a stray static figure in a notebook's output.
"""

from __future__ import annotations

import base64
import hashlib
import io
import re
from pathlib import Path
from tempfile import TemporaryDirectory

import matplotlib
import numpy as np
from matplotlib.animation import FuncAnimation, HTMLWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle, Wedge

from ..episodes import EpisodeSettings, Record
from ..world import Scene
from .figures_world import object_colour

EVERY = 2  # default: show every 2nd step (the robot moves at most 1 cm per step)
MAX_FRAMES = 40  # default cap on frames; longer episodes are shown with a larger stride
DPI = 100  # default resolution of the frames: a 6.8 x 3.4 inch figure is 680 x 340 pixels, the book's
# column at scale 1 (at 1280 px), so its smallest text (8 pt) is 11 px on the page
FIGSIZE = (6.8, 3.4)  # inches
INTERVAL_MS = 100  # default time per frame in the player [ms]
PALETTE = 64  # colours of a frame's PNG (frame_png)


def frame_steps(length: int, every: int = EVERY, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """(F,) the steps t shown as frames of an episode of `length` steps (t = 0 .. length-1).

    Every `every`-th step from 0; the stride grows so that there are at most `max_frames` frames;
    the last step is always shown.
    """
    if length < 1:
        raise ValueError(f"an episode needs at least one step, got length {length}")
    if every < 1 or max_frames < 2:
        raise ValueError(f"every must be >= 1 and max_frames >= 2, got {every} and {max_frames}")
    stride = max(int(every), int(np.ceil((length - 1) / (max_frames - 1))) if length > 1 else 1)
    steps = np.arange(0, length, stride)
    if steps[-1] != length - 1:
        steps = np.append(steps, length - 1)
    return steps


class EpisodePlayback:
    """The figure of one recorded episode and the artists that `draw(frame)` moves.

    scene: the episode's objects (row `episode`); record: its Record (time-major arrays).
    steps: the steps shown, one per frame (see `frame_steps`).
    """

    def __init__(
        self,
        scene: Scene,
        record: Record,
        episode: int,
        steps: np.ndarray,
        settings: EpisodeSettings = EpisodeSettings(),
        title: str = "",
        dpi: float = DPI,
        figsize=FIGSIZE,
        view_range: float = 140.0,
    ):
        n_steps = record.speeds.shape[0]
        _check_episode(scene, record, episode)
        if steps.min() < 0 or steps.max() >= n_steps:
            raise ValueError(f"steps must lie in 0..{n_steps - 1}, got {steps.min()}..{steps.max()}")
        self.scene, self.record, self.episode, self.steps = scene, record, episode, np.asarray(steps)
        world, retina = settings.world, settings.retina
        self.world, self.retina_config, self.view_range = world, retina, view_range
        e = episode
        length = int(record.length[e])
        self.pose = record.pose[:, e]  # (T+1, 3)
        self.speeds = np.clip(record.speeds[:, e], -1.0, 1.0)  # (T, 2) as the robot executes them

        # fixed margins, no layout engine: an engine would lay the figure out again for every frame
        self.figure = fig = Figure(figsize=figsize, dpi=dpi)
        grid = fig.add_gridspec(
            2, 2, width_ratios=(1.1, 1), left=0.1, right=0.98, bottom=0.13, top=0.91, wspace=0.2, hspace=0.85
        )
        self.ax_world = ax = fig.add_subplot(grid[:, 0])
        self.ax_retina = fig.add_subplot(grid[0, 1])
        self.ax_speeds = fig.add_subplot(grid[1, 1])

        # top view: objects (static), field of view, sector edges, trail, robot (moving)
        for k in range(scene.hues.shape[1]):
            if scene.present[e, k]:
                ax.add_patch(
                    Circle(
                        tuple(scene.positions[e, k]),
                        world.object_radius,
                        facecolor=object_colour(scene.hues[e, k]),
                        edgecolor="k",
                        lw=1.5 if k == 0 else 0.5,
                        zorder=3,
                    )
                )
        half = np.degrees(retina.field_of_view / 2)
        self.fov = Wedge((0.0, 0.0), view_range, -half, half, color="gold", alpha=0.15, zorder=1)
        ax.add_patch(self.fov)
        self.edges = retina.field_of_view * (np.arange(retina.n_sectors + 1) / retina.n_sectors - 0.5)  # (10,) [rad]
        self.sector_lines = [ax.plot([], [], color="goldenrod", lw=0.5, alpha=0.6, zorder=1)[0] for _ in self.edges]
        ax.plot(*self.pose[: length + 1, :2].T, color="0.8", lw=0.8, ls=":", zorder=2)  # the whole path, faint
        self.trail = ax.plot([], [], color="0.25", lw=1.4, zorder=2)[0]
        self.robot = Circle((0.0, 0.0), world.robot_radius, facecolor="white", edgecolor="k", zorder=4)
        ax.add_patch(self.robot)
        self.heading = ax.plot([], [], color="k", lw=2, zorder=5)[0]
        ax.set_aspect("equal")
        ax.set_xlim(-75, 140)
        ax.set_ylim(-95, 95)
        ax.set_xlabel("x [cm]", fontsize=8)
        ax.set_ylabel("y [cm]", fontsize=8, labelpad=2)
        ax.set_title(title or f"episode {e}", fontsize=9)
        self.clock = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=8)

        # retina: as plots.draw_retina, with patches whose height and colour change
        n = retina.n_sectors
        ar = self.ax_retina
        self.bars, self.values = [], []
        for s in range(n):
            ar.add_patch(Rectangle((s, 0), 1, 1, facecolor="white", edgecolor="0.6", lw=0.8))
            bar = Rectangle((s, 0.5), 1, 0.0, facecolor="white", edgecolor="none")
            ar.add_patch(bar)
            self.bars.append(bar)
            self.values.append(ar.text(s + 0.5, -0.1, "", ha="center", va="top", fontsize=8))
        ar.set_xlim(0, n)
        ar.set_ylim(-0.35, 1.05)
        ar.set_xticks([0, n / 2, n], [f"+{half:.0f}°", "0°", f"-{half:.0f}°"])
        ar.set_yticks([])
        ar.set_title("retina: coverage and dominant colour", fontsize=9)

        # wheel speeds: the whole episode, a cursor at step t
        asp = self.ax_speeds
        t = np.arange(length)
        asp.plot(t, self.speeds[:length, 0], color="tab:blue", lw=1.2, label="vL")
        asp.plot(t, self.speeds[:length, 1], color="tab:red", lw=1.2, label="vR")
        self.cursor = asp.axvline(0, color="0.3", lw=0.8)
        self.dots = asp.plot([0, 0], [0, 0], "o", color="k", ms=3)[0]
        asp.axhline(0, color="0.7", lw=0.5)
        asp.set_xlim(-0.5, max(length - 0.5, 1))
        asp.set_ylim(-1.08, 1.08)
        asp.set_xlabel("step t", fontsize=8, labelpad=1)
        asp.set_ylabel("cm/step", fontsize=8)
        asp.legend(fontsize=8, loc="lower right", ncol=2)
        asp.set_title("wheel speeds", fontsize=9)
        for a in (ax, ar, asp):
            a.tick_params(labelsize=8)
        self.moving = self.draw(0)  # the artists every frame moves

    def draw(self, frame: int):
        """Move every artist to step self.steps[frame]; returns the artists changed."""
        t = int(self.steps[frame])
        x, y, heading = self.pose[t]
        r = self.world.robot_radius
        self.robot.set_center((x, y))
        self.heading.set_data([x, x + r * np.cos(heading)], [y, y + r * np.sin(heading)])
        half = np.degrees(self.retina_config.field_of_view / 2)
        self.fov.set_center((x, y))
        self.fov.set_theta1(np.degrees(heading) - half)
        self.fov.set_theta2(np.degrees(heading) + half)
        for line, edge in zip(self.sector_lines, self.edges):
            a = heading + edge
            line.set_data([x, x + self.view_range * np.cos(a)], [y, y + self.view_range * np.sin(a)])
        self.trail.set_data(self.pose[: t + 1, 0], self.pose[: t + 1, 1])
        fraction = self.record.fraction[t, self.episode]  # (9,)
        hue = self.record.hue[t, self.episode]  # (9,)
        for bar, text, f, h in zip(self.bars, self.values, fraction, hue):
            bar.set_y(0.5 - f / 2)
            bar.set_height(f)
            bar.set_facecolor(object_colour(h) if f > 0 else "white")
            text.set_text(f"{f:.2f}")
        self.cursor.set_xdata([t, t])
        self.dots.set_data([t, t], self.speeds[t])
        self.clock.set_text(
            f"step {t}, distance to target {self.record.target_distance[t, self.episode]:.0f} cm, "
            f"bearing {np.degrees(self.record.target_bearing[t, self.episode]):+.0f}°"
        )
        return [
            self.robot,
            self.heading,
            self.fov,
            *self.sector_lines,
            self.trail,
            *self.bars,
            *self.values,
            self.cursor,
            self.dots,
            self.clock,
        ]


def _check_episode(scene: Scene, record: Record, episode: int) -> None:
    if not 0 <= episode < record.pose.shape[1]:
        raise ValueError(f"episode {episode} is not in the record (it holds {record.pose.shape[1]} episodes)")
    if len(scene) != record.pose.shape[1]:
        raise ValueError(f"the scene has {len(scene)} rows but the record {record.pose.shape[1]} episodes")


def animate_episode(
    scene: Scene,
    record: Record,
    episode: int = 0,
    every: int = EVERY,
    max_frames: int = MAX_FRAMES,
    interval: int = INTERVAL_MS,
    dpi: float = DPI,
    title: str = "",
    settings: EpisodeSettings = EpisodeSettings(),
) -> FuncAnimation:
    """A FuncAnimation replaying episode `episode` of `record` (scene: the scenes it ran in).

    One frame per shown step (`frame_steps(record.length[episode], every, max_frames)`); the
    episode's `EpisodePlayback` (its figure and artists) is `anim.playback`.
    """
    _check_episode(scene, record, episode)
    steps = frame_steps(int(record.length[episode]), every, max_frames)
    playback = EpisodePlayback(scene, record, episode, steps, settings, title, dpi)
    anim = FuncAnimation(
        playback.figure,
        playback.draw,
        frames=len(steps),
        init_func=lambda: playback.draw(0),
        interval=interval,
        blit=False,
        repeat=True,
    )
    anim.playback = playback
    return anim


_PLAYER_ID = re.compile(r'id="_anim_img([0-9a-f]{32})"')
_CDN_LINK = re.compile(
    r'<link rel="stylesheet"\s+href="https?://[^"]*font-awesome[^"]*">\s*'
)  # to_jshtml's Font Awesome 4
_FRAME_DATA = re.compile(r"data:image/[a-z]+;base64,[A-Za-z0-9+/=\\\n]+")  # base64, split by backslash-newlines


def animation_html(anim: FuncAnimation, frame_format: str = "png", default_mode: str = "once") -> str:
    """The animation as an HTML/JS player (`to_jshtml`) with a reproducible element id.

    to_jshtml links Font Awesome 4 (the icons of its buttons) from a CDN; the link is dropped, so
    the page asks nothing of the network (the book theme and JupyterLab bring Font Awesome).
    to_jshtml names the player's elements after a random uuid. It is replaced by a hash of the
    player without its frame images and, for an `animate_episode` animation, of the episode's
    poses and shown steps: the same episode gives the same id on every run and every machine
    (even where font rendering makes the frames differ), different episodes different ids.
    """
    with matplotlib.rc_context({"animation.frame_format": frame_format}):
        html = _CDN_LINK.sub("", _jshtml(anim, default_mode))
    match = _PLAYER_ID.search(html)
    if match is None:  # a future matplotlib may name the player differently: keep its html as it is
        return html
    random_id = match.group(1)
    digest = hashlib.sha1(_FRAME_DATA.sub("", html.replace(random_id, "")).encode())
    playback = getattr(anim, "playback", None)
    if playback is not None:
        digest.update(np.ascontiguousarray(playback.pose).tobytes())
        digest.update(np.ascontiguousarray(playback.steps, dtype=np.int64).tobytes())
        digest.update(repr(playback.ax_world.get_title()).encode())
    return html.replace(random_id, digest.hexdigest()[:32])


def _jshtml(anim: FuncAnimation, default_mode: str) -> str:
    """anim.to_jshtml(default_mode=...); for an `animate_episode` animation with PNG frames the
    frames are drawn by blitting (`_BlitHTMLWriter`), the same player around them."""
    playback = getattr(anim, "playback", None)
    if playback is None or matplotlib.rcParams["animation.frame_format"] != "png":
        return anim.to_jshtml(default_mode=default_mode)
    with TemporaryDirectory() as tmp:
        path = Path(tmp, "player.html")
        anim.save(
            str(path),
            writer=_BlitHTMLWriter(playback, fps=1000 / anim._interval, embed_frames=True, default_mode=default_mode),
        )
        return path.read_text()


class _BlitHTMLWriter(HTMLWriter):
    """matplotlib's HTMLWriter (a JavaScript player with the frames embedded), whose frames draw
    only what moves: the artists of `EpisodePlayback.moving`, and those lying above them, over a
    background drawn once. A frame then costs a few artists instead of the whole figure (40
    frames: about 1 s of CPU instead of 3-5 s). Falls back to HTMLWriter's own frames where its
    private bookkeeping is not the one this was written for."""

    def __init__(self, playback: "EpisodePlayback", **kwargs):
        super().__init__(**kwargs)
        self.playback, self._background, self._layers = playback, None, []

    def grab_frame(self, **savefig_kwargs):
        known = all(hasattr(self, a) for a in ("_saved_frames", "_total_bytes", "_bytes_limit", "_hit_limit"))
        fig = self.playback.figure
        plain = (
            set(savefig_kwargs) <= {"facecolor", "transparent"}
            and not savefig_kwargs.get("transparent")
            and np.allclose(
                matplotlib.colors.to_rgba(savefig_kwargs.get("facecolor", fig.get_facecolor())), fig.get_facecolor()
            )
        )  # what Animation.save passes: the figure's own colour
        if not (plain and known and self.embed_frames and self.frame_format == "png"):
            return super().grab_frame(**savefig_kwargs)
        if self._hit_limit:
            return
        if self._background is None:
            canvas = _FrameCanvas(fig)
            self._layers = _layers_above(fig, self.playback.moving)
            for a in self._layers:
                a.set_animated(True)
            canvas.draw()  # everything that never moves
            self._background = canvas.copy_from_bbox(fig.bbox)
        canvas = fig.canvas
        canvas.restore_region(self._background)
        for a in self._layers:
            fig.draw_artist(a)
        data = base64.encodebytes(frame_png(np.asarray(canvas.buffer_rgba()))).decode("ascii")
        self._total_bytes += len(data)
        if self._total_bytes >= self._bytes_limit:
            self._hit_limit = True  # HTMLWriter warns about the limit itself when it finishes
            return
        self._saved_frames.append(data)


def frame_png(rgba: np.ndarray, colours: int = PALETTE) -> bytes:
    """PNG bytes of a frame (H, W, 4) with a palette of `colours` (median cut): flat colours and
    lines look the same, at about a third of the bytes of a full-colour PNG."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba)).convert("RGB").quantize(colors=colours).save(
        buf, format="png", optimize=True
    )
    return buf.getvalue()


class _FrameCanvas(FigureCanvasAgg):
    """An Agg canvas that ignores the animation's request to redraw the whole figure after every
    frame (`Animation._post_draw`): the writer draws what it needs itself."""

    def draw_idle(self, *args, **kwargs):
        pass


def _layers_above(fig: Figure, moving: list) -> list:
    """The moving artists and every artist of their Axes drawn above the lowest of them, in the
    order a full draw paints them (Axes by Axes, by zorder)."""
    moving_ids = {id(a) for a in moving}
    layers = []
    for ax in fig.axes:
        own = [a for a in moving if a.axes is ax]
        if not own:
            continue
        floor = min(a.get_zorder() for a in own)
        content = {id(a) for a in (*ax.patches, *ax.lines, *ax.texts, *ax.collections)}
        drawn = [
            a
            for a in ax.get_children()  # the order Axes.draw sorts (stably) by zorder
            if id(a) in moving_ids or (id(a) in content and a.get_zorder() >= floor and a.get_visible())
        ]
        layers += sorted(drawn, key=lambda a: a.get_zorder())
    return layers


def playback_html(scene: Scene, record: Record, episode: int = 0, **kwargs) -> str:
    """animation_html of animate_episode(scene, record, episode, **kwargs)."""
    return animation_html(animate_episode(scene, record, episode, **kwargs))


def playback(scene: Scene, record: Record, episode: int = 0, **kwargs):
    """The episode's player for a notebook: `IPython.display.HTML(playback_html(...))`."""
    from IPython.display import HTML

    return HTML(playback_html(scene, record, episode, **kwargs))
