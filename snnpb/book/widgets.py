"""The widgets of chapters 12 and 14: PB explorer, concept blender, scene editor, concept composer.

Thin ipywidgets wrappers around the figures of `snnpb.book.concept_views`: controls whose every
change redraws the figure of the current values, shown as PNG bytes in an `Image` widget (why not
`ipywidgets.interact`: see `snnpb.book.concept_views`). They respond to the controls only with a
running kernel; the static book shows their stored state. ipywidgets is imported inside each
constructor, so importing this module needs only matplotlib.

Length: about 440 lines: four widgets, each a short class over the same base; the figures and views are in `concept_views` and `live_views`.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from matplotlib.figure import Figure

from ..episodes import Record
from ..interactions import COLOURS
from ..world import Scene
from .concept_views import (
    ARENA_RULE,
    KINDS,
    PRESET_SCENES,
    STEPS,
    ConceptSpace,
    blend,
    blend_figure,
    clip_to_arena,
    composition_figure,
    edited_scene,
    editor_label,
    explorer_figure,
    figure_png,
    object_bounds,
    pb_episode,
    preset_scene,
    scene_editor_figure,
)
from .live_views import BlendView, CompositionView, EditorView, ExplorerView

SLIDER_STEPS = 50  # a slider's step is 1/50 of its range: each arrow-key press moves the robot visibly
SLIDER_WIDTH = "420px"  # wide sliders: a 60 px drag moves a PC slider about a fifth of its range
BUSY = "<span style='color:#666'>drawing…</span>"  # shown while a figure or a playback is being made


class _LiveFigure:
    """Controls and an Image widget showing `self.figure()` for the current control values.

    Every change of a control redraws the figure (`render`); inside `with self.holding():`
    changes only mark it stale and it is redrawn once at the end. While it is drawn, `status`
    says "drawing…" (the kernel sends that to the page at once) and `busy` is True. A ValueError
    raised by the figure (e.g. an impossible scene) is shown as a message under the controls,
    the last figure stays; `note` explains values the widget had to change (a clipped position).
    Displaying the object shows `self.widget`.

    The figure comes from `png()`: a subclass with a live view (`live_views.LiveView`)
    redraws the figure in place, which takes a fraction of drawing it anew."""

    title = ""

    def __init__(self, controls: list, render: bool = True, observe: list | None = None):
        import ipywidgets as w

        self.image = w.Image(format="png", layout=w.Layout(max_width="100%"))
        self.message = w.HTML("")
        self.note = w.HTML("")
        self.status = w.HTML("", layout=w.Layout(min_height="1.4em"))
        self.busy = False
        self.controls = controls
        self.widget = w.VBox([*self._control_rows(), self.message, self.note, self.status, self.image])
        self._hold = 0
        self._stale = False
        self.renders = 0  # figures drawn so far (a test can check that a change redrew it)
        for c in controls if observe is None else observe:  # these redraw on every change
            c.observe(self._changed, names="value")
        if render:
            self.render()

    def _control_rows(self):
        return self.controls

    def _changed(self, change=None):
        if self._hold:
            self._stale = True
        else:
            self.render()

    @contextmanager
    def holding(self):
        """Batch control changes: the figure is redrawn once, when the block ends."""
        self._hold += 1
        try:
            yield
        finally:
            self._hold -= 1
            if not self._hold and self._stale:
                self._stale = False
                self.render()

    def figure(self) -> Figure:
        raise NotImplementedError

    def png(self) -> bytes:
        """The current figure as PNG bytes."""
        return figure_png(self.figure())

    @contextmanager
    def busy_cue(self, text: str = BUSY):
        """Show `text` in the status line (and set `busy`) while the block runs."""
        self.busy, self.status.value = True, text
        try:
            yield
        finally:
            self.busy, self.status.value = False, ""

    def render(self) -> None:
        with self.busy_cue():
            try:
                png = self.png()
            except ValueError as e:
                self.message.value = f"<span style='color:#b00'>{_escape(str(e))}</span>"
                return
            self.message.value = ""
            self.image.value = png
            self.renders += 1

    def _repr_mimebundle_(self, **kwargs):
        data = self.widget._repr_mimebundle_(**kwargs)
        data["text/plain"] = f"{self.title} (the controls respond only with a running Jupyter kernel)"
        return data


def _escape(text: str, quote: bool = True) -> str:
    import html

    return html.escape(text, quote=quote)


class PBExplorer(_LiveFigure):
    """Sliders over a network's concept space, a menu of the 36 recognised vectors, and the
    explorer_figure of the current PB vector.

    The sliders move along the principal axes of the 36 vectors ('principal components') or
    along the raw PB dimensions. Choosing a concept in the menu sets the vector to that exact
    recognised vector (`u`), and the sliders to its coordinates; moving a slider makes the
    vector '(custom)'. `playback()` animates the current episode (`snnpb.book.animation`)."""

    title = "PB explorer"
    CUSTOM = "(custom)"
    PLAY = "▶ play the episode"
    PLAYING = "⏳ making the animation…"

    def __init__(
        self,
        space: ConceptSpace,
        concept: str = "moveto-green",
        scene: str = "green left, cyan right",
        steps: int = STEPS,
        render: bool = True,
    ):
        import ipywidgets as w

        self.space, self.steps = space, steps
        self._u = space.vector(concept)  # (N_PB,) the current PB vector, exact
        ratio = space.pca.explained_variance_ratio
        self.pc_labels = [f"PC{k + 1} ({100 * ratio[k]:.0f}%)" for k in range(space.n_pb)]
        self.pb_labels = [f"PB {k + 1}" for k in range(space.n_pb)]
        style = {"description_width": "80px"}
        self.sliders = [
            w.FloatSlider(
                value=0.0,
                min=-1.0,
                max=1.0,
                step=2.0 / SLIDER_STEPS,
                readout_format=".2f",
                description=d,
                continuous_update=False,
                style=style,
                layout=w.Layout(width=SLIDER_WIDTH, max_width="100%"),
            )  # narrower on a phone
            for d in self.pc_labels
        ]
        self.mode = w.ToggleButtons(
            options=["principal components", "raw PB dimensions"],
            value="principal components",
            description="sliders",
            style={"button_width": "190px", "description_width": "80px"},
        )
        self.concept = w.Dropdown(options=[self.CUSTOM, *space.labels], value=concept, description="concept")
        self.scene = w.Dropdown(options=list(PRESET_SCENES), value=scene, description="scene")
        self.play = w.Button(description=self.PLAY)  # no icon: icons load fonts the static page lacks
        self.player = w.Output()
        self._syncing = False
        self.view = ExplorerView(space, steps)
        self._set_sliders()
        super().__init__([self.concept, self.scene, self.mode, *self.sliders], render=render, observe=[self.scene])
        self.widget.children = (*self.widget.children, self.play, self.player)
        for s in self.sliders:
            s.observe(self._slider_moved, names="value")
        self.concept.observe(self._concept_chosen, names="value")
        self.mode.observe(self._mode_changed, names="value")
        self.play.on_click(lambda _: self._play())

    def _control_rows(self):
        import ipywidgets as w

        half = (len(self.sliders) + 1) // 2
        return [
            _row([self.concept, self.scene]),
            self.mode,
            _row(
                [
                    w.VBox(self.sliders[:half], layout=w.Layout(max_width="100%")),
                    w.VBox(self.sliders[half:], layout=w.Layout(max_width="100%")),
                ]
            ),
        ]

    @property
    def raw(self) -> bool:
        return self.mode.value == "raw PB dimensions"

    @property
    def u(self) -> np.ndarray:
        """(N_PB,) the PB vector shown."""
        return self._u.copy()

    def slider_values(self) -> np.ndarray:
        return np.array([s.value for s in self.sliders])

    def set_vector(self, u) -> None:
        """Show PB vector u (N_PB,): sliders follow, the menu says which concept it is (if any)."""
        self._u = np.asarray(u, float).copy()
        match = [lab for lab in self.space.labels if np.array_equal(self.space.vector(lab), self._u)]
        with self.holding():
            self._set_sliders()
            self._syncing = True
            self.concept.value = match[0] if match else self.CUSTOM
            self._syncing = False
            self._stale = True

    def _set_sliders(self):
        """Sliders to the coordinates of self._u in the current mode (ranges included)."""
        coords = self._u if self.raw else self.space.to_pcs(self._u)
        ranges = self.space.slider_ranges(raw=self.raw)
        names = self.pb_labels if self.raw else self.pc_labels
        self._syncing = True
        try:
            for s, (lo, hi), v, name in zip(self.sliders, ranges, coords, names):
                lo, hi = min(lo, v), max(hi, v)
                s.max = max(s.max, hi)  # widen first: min may never exceed max
                s.min, s.max = lo, hi
                s.step = (hi - lo) / SLIDER_STEPS
                s.value = float(v)
                s.description = name
        finally:
            self._syncing = False

    def _slider_moved(self, change):
        if self._syncing:
            return
        coords = self.slider_values()
        self._u = coords if self.raw else self.space.to_pb(coords)
        self._syncing = True
        self.concept.value = self.CUSTOM
        self._syncing = False
        self._changed()

    def _concept_chosen(self, change):
        if self._syncing or change["new"] == self.CUSTOM:
            return
        self._u = self.space.vector(change["new"])
        self._set_sliders()
        self._changed()

    def _mode_changed(self, change):
        self._set_sliders()  # same vector, other coordinates: the figure does not change

    def current_scene(self) -> Scene:
        return preset_scene(self.scene.value)

    def _name(self) -> str:
        return self.concept.value if self.concept.value != self.CUSTOM else "custom PB vector"

    def figure(self) -> Figure:
        return explorer_figure(self.space, self._u, self.current_scene(), self.steps, title=self._name())

    def png(self) -> bytes:
        return self.view.png(u=self._u, scene=self.current_scene(), title=self._name())

    def record(self) -> Record:
        """The current episode's Record (the episode of the figure, `pb_episode`: the imitation
        test's policy)."""
        return pb_episode(self.space.net, self._u, self.current_scene(), self.steps)

    def playback(self, **kwargs):
        """The current episode as an animation player (IPython HTML), see `snnpb.book.animation.playback`."""
        from .animation import playback

        name = self.concept.value if self.concept.value != self.CUSTOM else "custom PB vector"
        return playback(self.current_scene(), self.record(), 0, title=f"{name}, {self.scene.value}", **kwargs)

    def _play(self):
        """The play button: says at once that it works (button, status line), then shows the player."""
        from IPython.display import display

        self.play.disabled, self.play.description = True, self.PLAYING
        try:
            with self.busy_cue("<span style='color:#666'>making the animation of the episode (a few seconds)…</span>"):
                self.player.clear_output(wait=True)
                html = self.playback()
                with self.player:
                    display(html)
        finally:
            self.play.disabled, self.play.description = False, self.PLAY


class ConceptBlender(_LiveFigure):
    """Two menus of concepts, a blend slider w in [0, 1] (steps of 1/BLEND_STEPS) and a scene:
    the blend_figure.

    `store_steps()` stores the figure of every step of w for the current menus and scene in the
    widget: the slider then switches between them in the page itself (a Stack of images linked
    to the slider's index in the browser), so it works in the static book too, with no Python
    behind the page (`snnpb.book.static_page`). A change of a menu or the scene drops them and
    redraws live again."""

    title = "concept blender"
    BLEND_STEPS = 20  # w = 0, 0.05, ..., 1: each step is a stored figure on the static page

    def __init__(
        self,
        space: ConceptSpace,
        a: str = "orientto-cyan+0",
        b: str = "orientto-green+0",
        w: float = 0.5,
        scene: str = "green left, cyan right",
        steps: int = STEPS,
        render: bool = True,
    ):
        import ipywidgets as wd

        self.space, self.steps = space, steps
        wide = {"description_width": "initial"}  # the whole description, never cut to "from (w =..."
        self.a = wd.Dropdown(options=list(space.labels), value=a, description="from (w = 0):", style=wide)
        self.b = wd.Dropdown(options=list(space.labels), value=b, description="to (w = 1):", style=wide)
        n = self.BLEND_STEPS
        self.w = wd.SelectionSlider(
            options=[(f"{k / n:.2f}", k / n) for k in range(n + 1)],
            value=round(float(w) * n) / n,
            description="blend weight w:",
            continuous_update=False,
            style=wide,
            layout=wd.Layout(width=SLIDER_WIDTH, max_width="100%"),
        )
        self.scene = wd.Dropdown(options=list(PRESET_SCENES), value=scene, description="scene")
        self.view = BlendView(space, steps)
        self.stored = None  # the Stack of stored figures, one per step of w (store_steps)
        self._link = None
        super().__init__([self.a, self.b, self.w, self.scene], render=render)

    def _control_rows(self):
        return [_row([self.a, self.b]), _row([self.w, self.scene])]

    def _changed(self, change=None):
        if self.stored is not None:
            if change is not None and change.get("owner") is self.w:
                self.image.value = self.stored.children[self.w.index].value  # what the page shows
                return
            self._drop_steps()
        super()._changed(change)

    def store_steps(self, colours: int = 64) -> int:
        """Store the figure of every step of w (menus and scene as they are) and show them instead
        of the live image; the bytes stored. PNGs with a palette of `colours` (lines and flat
        colours: 21 figures ~0.45 MB instead of ~1.5 MB)."""
        import ipywidgets as wd

        from .static_page import OFFLINE

        scene = preset_scene(self.scene.value)
        pngs = [
            palette_png(self.view.png(label_a=self.a.value, label_b=self.b.value, w=value, scene=scene), colours)
            for _, value in self.w.options
        ]
        self.stored = wd.Stack(
            [wd.Image(value=p, format="png", layout=wd.Layout(max_width="100%")) for p in pngs],
            selected_index=self.w.index,
        )
        self._link = wd.jslink((self.w, "index"), (self.stored, "selected_index"))
        self.w.add_class(OFFLINE)
        self.widget.children = tuple(self.stored if c is self.image else c for c in self.widget.children)
        self.image.value = pngs[self.w.index]
        return sum(map(len, pngs))

    def _drop_steps(self):
        from .static_page import OFFLINE

        self._link.unlink()
        self.w.remove_class(OFFLINE)
        self.widget.children = tuple(self.image if c is self.stored else c for c in self.widget.children)
        self.stored, self._link = None, None

    @property
    def u(self) -> np.ndarray:
        """(N_PB,) the blended PB vector."""
        return blend(self.space.vector(self.a.value), self.space.vector(self.b.value), self.w.value)

    def figure(self) -> Figure:
        return blend_figure(
            self.space, self.a.value, self.b.value, self.w.value, preset_scene(self.scene.value), self.steps
        )

    def png(self) -> bytes:
        return self.view.png(
            label_a=self.a.value, label_b=self.b.value, w=self.w.value, scene=preset_scene(self.scene.value)
        )


def palette_png(png: bytes, colours: int = 64) -> bytes:
    """The PNG with a palette of `colours` (median cut): a third of the bytes for a figure of lines
    and flat colours, which looks the same."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=colours).save(buf, format="png", optimize=True)
    return buf.getvalue()


class SceneEditor(_LiveFigure):
    """Target and dummy colours and positions, an interaction type: the scene_editor_figure.

    The position sliders keep every object inside the arena the figure shows (`ARENA`): a
    position asked for outside it (in the constructor or with `place`) is moved to the nearest
    one inside, and the note under the controls says so and why; so does a slider at the edge."""

    title = "scene editor"
    POSITION_STEP = 2.0  # cm per arrow-key press

    def __init__(
        self,
        space: ConceptSpace,
        kind: str = "moveto",
        target_colour: str = "green",
        target_xy=(70.0, 30.0),
        dummy_colour: str = "cyan",
        dummy_xy=(65.0, -35.0),
        steps: int = STEPS,
        render: bool = True,
    ):
        import ipywidgets as w

        self.space, self.steps = space, steps
        (x_lo, x_hi), (y_lo, y_hi) = object_bounds()
        pos = dict(step=self.POSITION_STEP, continuous_update=False, layout=w.Layout(width="300px", max_width="100%"))
        (tx, ty), t_note = clip_to_arena(target_xy, "target")
        (dx, dy), d_note = clip_to_arena(dummy_xy, "dummy")
        self.kind = w.Dropdown(options=list(KINDS), value=kind, description="interaction")
        self.target_colour = w.Dropdown(options=list(COLOURS), value=target_colour, description="target")
        self.target_x = w.FloatSlider(value=tx, min=x_lo, max=x_hi, description="target x", **pos)
        self.target_y = w.FloatSlider(value=ty, min=y_lo, max=y_hi, description="target y", **pos)
        self.dummy_colour = w.Dropdown(options=["none", *COLOURS], value=dummy_colour or "none", description="dummy")
        self.dummy_x = w.FloatSlider(value=dx, min=x_lo, max=x_hi, description="dummy x", **pos)
        self.dummy_y = w.FloatSlider(value=dy, min=y_lo, max=y_hi, description="dummy y", **pos)
        self.view = EditorView(space, steps)
        self._clip_notes = [n for n in (t_note, d_note) if n]
        super().__init__(
            [
                self.kind,
                self.target_colour,
                self.target_x,
                self.target_y,
                self.dummy_colour,
                self.dummy_x,
                self.dummy_y,
            ],
            render=False,
        )
        self._explain()
        if render:
            self.render()

    def _control_rows(self):
        return [
            _row([self.kind]),
            _row([self.target_colour, self.target_x, self.target_y]),
            _row([self.dummy_colour, self.dummy_x, self.dummy_y]),
        ]

    def _changed(self, change=None):
        self._clip_notes = []
        self._explain()
        super()._changed(change)

    def place(self, which: str, xy) -> None:
        """Put the 'target' or the 'dummy' at xy (cm, robot frame), inside the arena (see the class)."""
        if which not in ("target", "dummy"):
            raise ValueError(f"which must be 'target' or 'dummy', got {which!r}")
        (x, y), note = clip_to_arena(xy, which)
        sx, sy = (self.target_x, self.target_y) if which == "target" else (self.dummy_x, self.dummy_y)
        with self.holding():
            sx.value, sy.value = x, y
        self._clip_notes = [note] if note else []
        self._explain()

    def _explain(self):
        """The note: positions that were clipped, and objects standing at the arena's edge."""
        notes = list(self._clip_notes)
        for name, sx, sy in (("target", self.target_x, self.target_y), ("dummy", self.dummy_x, self.dummy_y)):
            if name == "dummy" and self.dummy_colour.value == "none":
                continue
            at_edge = [s.description[-1] for s in (sx, sy) if s.value in (s.min, s.max)]
            if at_edge and not any(n.startswith(f"the {name} ") for n in notes):
                notes.append(f"the {name} is at the arena's edge ({' and '.join(at_edge)}): {ARENA_RULE}")
        self.note.value = "<br>".join(f"<span style='color:#8a5a00'>{_escape(n, quote=False)}</span>" for n in notes)

    @property
    def label(self) -> str:
        return editor_label(self.kind.value, self.target_colour.value)

    def _state(self) -> dict:
        return dict(
            kind=self.kind.value,
            target_colour=self.target_colour.value,
            target_xy=(self.target_x.value, self.target_y.value),
            dummy_colour=self.dummy_colour.value,
            dummy_xy=(self.dummy_x.value, self.dummy_y.value),
        )

    def scene(self) -> Scene:
        """The edited scene (ValueError if impossible, see edited_scene)."""
        return edited_scene(
            self.target_colour.value,
            (self.target_x.value, self.target_y.value),
            self.dummy_colour.value,
            (self.dummy_x.value, self.dummy_y.value),
        )

    def figure(self) -> Figure:
        return scene_editor_figure(self.space, steps=self.steps, **self._state())

    def png(self) -> bytes:
        return self.view.png(**self._state())


def _row(children):
    """A row of controls that wraps onto the next line on a narrow screen (a phone)."""
    import ipywidgets as w

    return w.HBox(children, layout=w.Layout(flex_flow="row wrap"))


class Composer:
    """Drop-downs for u(base) + w (u(plus) - u(minus)) and a comparison concept, a weight slider
    and a scene menu; every change redraws `composition_figure` (an ipywidgets Image, as the
    other widgets here, so the static book shows it too), in place (`live_views.CompositionView`)."""

    def __init__(
        self,
        net,
        concepts: dict,
        base="moveto-blue",
        plus="orientto-green+0",
        minus="orientto-blue+0",
        compare="moveto-green",
        scene="green left, cyan right",
        render: bool = True,
    ):
        import ipywidgets as w

        self.net, self.concepts = net, concepts
        labels = list(concepts)
        self.base = w.Dropdown(options=labels, value=base, description="u(base)")
        self.plus = w.Dropdown(options=labels, value=plus, description="+ u(...)")
        self.minus = w.Dropdown(options=labels, value=minus, description="- u(...)")
        self.weight = w.FloatSlider(
            value=1.0, min=-0.5, max=2.0, step=0.05, description="weight", continuous_update=False
        )
        self.compare = w.Dropdown(options=["(none)", *labels], value=compare or "(none)", description="compare")
        self.scene = w.Dropdown(options=list(PRESET_SCENES), value=scene, description="scene")
        self.live = CompositionView(net, concepts)
        composer = self

        class _View(_LiveFigure):
            title = "concept arithmetic"

            def figure(self):
                return composer.figure()

            def png(self):
                return composer.live.png(**composer._state())

        self.view = _View([self.base, self.plus, self.minus, self.weight, self.compare, self.scene], render=render)
        self.widget = self.view.widget

    def _state(self) -> dict:
        return dict(
            base=self.base.value,
            plus=self.plus.value,
            minus=self.minus.value,
            weight=self.weight.value,
            scene=self.scene.value,
            compare=None if self.compare.value == "(none)" else self.compare.value,
        )

    def figure(self):
        return composition_figure(self.net, self.concepts, **self._state())

    def _repr_mimebundle_(self, **kwargs):
        return self.view._repr_mimebundle_(**kwargs)
