"""Live views: the figures of `snnpb.book.concept_views`, laid out once and redrawn in place.

A widget (`snnpb.book.widgets`) keeps one view; each change of a control draws only what moves
(the robot's path, the map, the nearest concepts), on a cached background, and returns PNG bytes
for an `Image` widget. That makes a redraw answer in about a tenth of a second
(`benchmarks/bench_widgets.py`), where a new figure each time took most of a second. The figures
themselves, and what they show, are the pure functions of `concept_views`.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ..world import Scene
from .concept_views import (
    FIGURE_DPI,
    STEPS,
    ConceptSpace,
    blend,
    blend_episodes,
    blend_parts,
    composition_figure,
    composition_panel,
    composition_runs,
    edited_scene,
    editor_label,
    editor_parts,
    editor_retina_panel,
    editor_runs,
    editor_scene_panel,
    explorer_parts,
    explorer_title,
    move_robot,
    pb_episode,
    sweep_end,
    turn_map,
)
from .figures_explore import plot_nearest_concepts


def png_bytes(rgba: np.ndarray, compress_level: int = 1) -> bytes:
    """PNG bytes of an (H, W, 4) RGBA canvas (light compression: ~8 ms for 900 x 300 pixels,
    the files about the size of savefig's)."""
    from matplotlib.image import imsave

    buf = io.BytesIO()
    imsave(buf, np.ascontiguousarray(rgba), format="png", pil_kwargs={"compress_level": compress_level})
    return buf.getvalue()


class LiveView:
    """A figure drawn in full once, then redrawn in place for each new state (what a widget does
    on every slider move).

    `png(**state)` builds the figure (`_build`, the same code as the figure functions) whenever
    `_static_key(**state)` changes (a new scene, new concepts); otherwise `_update` moves the
    artists that depend on the rest of the state. The layout is computed once per build; the
    artists that never change are drawn once into a cached background, and each update draws
    only the changing ones over it (blitting) and encodes the pixels as PNG. A redraw then costs
    the episode and a few artists, not a whole figure with its layout (0.13-0.2 s of CPU)."""

    dpi = FIGURE_DPI

    def __init__(self):
        self.fig, self.parts, self._key, self._background = None, {}, None, None
        self.builds = 0  # full builds so far (tests: an update that needs none makes none)

    def png(self, **state) -> bytes:
        key = self._static_key(**state)
        if self.fig is None or key != self._key:
            self.fig, self.parts = self._build(**state)
            self._key = key
            self._freeze()
            self._built(**state)
            self.builds += 1
        else:
            self._update(**state)
        return self._blit()

    def dynamic(self) -> list:
        """The artists redrawn on every update, in drawing order."""
        return [a for a in self.parts.values() if isinstance(a, Artist) and not isinstance(a, Axes)]

    def _freeze(self):
        canvas = FigureCanvasAgg(self.fig)
        self.fig.set_dpi(self.dpi)
        canvas.draw()  # the layout of the first state (constrained), then kept
        self.fig.set_layout_engine("none")
        for a in self.dynamic():
            a.set_animated(True)
        canvas.draw()  # everything but the dynamic artists
        self._background = canvas.copy_from_bbox(self.fig.bbox)

    def _blit(self) -> bytes:
        canvas = self.fig.canvas
        canvas.restore_region(self._background)
        for a in self.dynamic():
            a.set_animated(True)  # also artists made anew by an update (a legend, a redrawn Axes)
            self.fig.draw_artist(a)
        return png_bytes(np.asarray(canvas.buffer_rgba()))

    def _built(self, **state):
        """After the build's layout is frozen (e.g. draw the state the layout was not made for)."""

    def _static_key(self, **state):
        raise NotImplementedError

    def _build(self, **state):
        raise NotImplementedError

    def _update(self, **state):
        raise NotImplementedError


class ExplorerView(LiveView):
    """explorer_figure, live: png(u=..., scene=..., title=...); a new scene rebuilds it."""

    LONGEST = "orientto-magenta+30"  # the longest label: its room is kept beside the nearest concepts

    def __init__(self, space: ConceptSpace, steps: int = STEPS, k_nearest: int = 6):
        super().__init__()
        self.space, self.steps, self.k_nearest = space, steps, k_nearest

    def dynamic(self) -> list:
        near = self.parts["near"]
        return [*super().dynamic(), *_contents(near), near.yaxis]

    def _static_key(self, u, scene: Scene, title: str = ""):
        return (scene.positions.tobytes(), scene.hues.tobytes(), scene.present.tobytes())

    def _build(self, u, scene: Scene, title: str = ""):
        fig, parts = explorer_parts(self.space, u, scene, self.steps, self.k_nearest, title)
        _clear_contents(parts["near"])
        plot_nearest_concepts(parts["near"], [self.LONGEST] * self.k_nearest, [1.0] * self.k_nearest)  # layout room
        parts["near"].set_xlim(0, self._distance_axis)
        return fig, parts

    @property
    def _distance_axis(self) -> float:
        """A fixed end of the distance axis (its ticks then stay in the background): 1.25 x the
        largest distance between two recognised vectors. Longer bars end at the frame; their
        numbers still say how long they are."""
        v = self.space.vectors
        return 1.25 * float(np.linalg.norm(v[:, None] - v[None], axis=-1).max())

    def _built(self, u, scene: Scene, title: str = ""):
        self._nearest(u)

    def _nearest(self, u):
        ax = self.parts["near"]
        _clear_contents(ax)
        near = self.space.nearest(u, self.k_nearest)
        plot_nearest_concepts(ax, [lab for lab, _ in near], [dist for _, dist in near])
        ax.set_xlim(0, self._distance_axis)
        for t in ax.texts:  # a number beyond the axis stays at its end
            t.set_x(min(t.get_position()[0], 0.8 * self._distance_axis))

    def _update(self, u, scene: Scene, title: str = ""):
        p = self.parts
        record = pb_episode(self.space.net, u, scene, self.steps)
        move_robot(p, record.pose[-1, 0])
        p["trail"].set_data(record.pose[:, 0, 0], record.pose[:, 0, 1])
        p["title"].set_text(explorer_title(scene, record, self.steps, title))
        p["map"].set_data(turn_map(self.space.net, u)[..., 1].T)
        self._nearest(u)


class BlendView(LiveView):
    """blend_figure, live: png(label_a=..., label_b=..., w=..., scene=...); the sweep over w is
    run once per (label_a, label_b, scene), a new w runs one episode."""

    def __init__(self, space: ConceptSpace, steps: int = STEPS, sweep_weights=np.linspace(0, 1, 11)):
        super().__init__()
        self.space, self.steps, self.sweep_weights = space, steps, np.asarray(sweep_weights, float)

    def _static_key(self, label_a, label_b, w, scene: Scene):
        return (label_a, label_b, scene.positions.tobytes(), scene.hues.tobytes(), scene.present.tobytes())

    def _build(self, label_a, label_b, w, scene: Scene):
        fig, parts, self.sweep = blend_parts(self.space, label_a, label_b, w, scene, self.steps, self.sweep_weights)
        return fig, parts

    def _update(self, label_a, label_b, w, scene: Scene):
        p = self.parts
        pose = sweep_end(self.sweep, w)
        if pose is None:
            pose = blend_episodes(self.space, label_a, label_b, [w], scene, self.steps).pose[:, 0]
        move_robot(p, pose[-1])
        p["trail"].set_data(pose[:, 0], pose[:, 1])
        p["trail"].set_label(f"w = {w:.2f}")
        x, y, h = pose[-1]
        p["end"].set_data([x], [y])
        p["ray"].set_data([x, x + 45.0 * np.cos(h)], [y, y + 45.0 * np.sin(h)])
        ax = p["trail"].axes
        p["legend"] = ax.legend(fontsize=8, loc="lower right")  # plot_trails' legend, new label
        p["mark"].set_xdata([w, w])
        s = self.space.to_pcs(blend(self.space.vector(label_a), self.space.vector(label_b), w))
        p["star"].set_data([s[0]], [s[1]])


class EditorView(LiveView):
    """scene_editor_figure, live: png(kind=..., target_colour=..., target_xy=..., dummy_colour=...,
    dummy_xy=...). Every change moves objects: the contents of both Axes are drawn anew over
    the kept frame, ticks and layout."""

    def __init__(self, space: ConceptSpace, steps: int = STEPS):
        super().__init__()
        self.space, self.steps = space, steps

    def dynamic(self) -> list:
        scene, retina = self.parts["scene"], self.parts["retina"]
        return [*_contents(scene), scene.title, *_contents(retina)]

    def _static_key(self, **state):
        return 0

    def _build(self, kind, target_colour, target_xy, dummy_colour, dummy_xy):
        return editor_parts(self.space, kind, target_colour, target_xy, dummy_colour, dummy_xy, self.steps)

    def _update(self, kind, target_colour, target_xy, dummy_colour, dummy_xy):
        label = editor_label(kind, target_colour)
        scene = edited_scene(target_colour, target_xy, dummy_colour, dummy_xy)
        record, net_hold, teacher_hold = editor_runs(self.space, label, scene, self.steps)
        for name in ("scene", "retina"):
            _clear_contents(self.parts[name])
        editor_scene_panel(self.parts["scene"], scene, label, record, net_hold, teacher_hold)
        editor_retina_panel(self.parts["retina"], scene)


class CompositionView(LiveView):
    """composition_figure, live: png(base=..., plus=..., minus=..., weight=..., scene=..., compare=...).
    A new scene (or comparison switched on or off) rebuilds it; any other change draws the Axes'
    contents anew over the kept frame, ticks and title."""

    def __init__(self, net, concepts: dict, steps: int = 250):
        super().__init__()
        self.net, self.concepts, self.steps = net, concepts, steps

    def dynamic(self) -> list:
        return _contents(self.parts["ax"])

    def _static_key(self, base, plus, minus, weight, scene, compare):
        return scene, compare is None

    def _build(self, base, plus, minus, weight, scene, compare):
        fig = composition_figure(self.net, self.concepts, base, plus, minus, weight, scene, compare, self.steps)
        return fig, {"ax": fig.axes[0]}

    def _update(self, base, plus, minus, weight, scene, compare):
        sc, record, names = composition_runs(
            self.net, self.concepts, base, plus, minus, weight, scene, compare, self.steps
        )
        ax = self.parts["ax"]
        _clear_contents(ax)
        composition_panel(ax, sc, record, names)


def _contents(ax) -> list:
    """What an Axes shows inside its frame (patches, lines, texts, images, legend), by zorder."""
    legend = ax.get_legend()
    return sorted(
        [*ax.patches, *ax.lines, *ax.texts, *ax.images, *([legend] if legend else [])], key=lambda a: a.get_zorder()
    )


def _clear_contents(ax) -> None:
    """Remove _contents(ax); the frame, ticks and title stay."""
    for a in _contents(ax):
        a.remove()
