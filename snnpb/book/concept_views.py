"""Views of a trained network's concept space, the figures behind the PB explorer, concept blender and scene editor.

Sugita, Tani & Butz (2011), "Network Structure Analysis": after Block 4 the recognised concept
vectors u_i (the PB values of Eq. 9, one per interaction) are arranged by role: a type axis, an
offset continuum and the target colour. Here a student moves a PB vector through that space and
watches what the network does with it: the second-order weights sC = f(u) (Eq. 9) turn the same
sem-net into different behaviours (Eq. 8).

Two modules make the widgets of chapters 12 and 14:

- this one, pure functions of their parameters: `ConceptSpace` (the 36 recognised vectors of a shipped
  network and their principal axes, `snnpb.analysis.pca`), `pb_episode` / `blend_episodes`
  (closed-loop runs, `snnpb.episodes.run_episodes` with an `imitation.NetworkPolicy`),
  `edited_scene`, and the figures `explorer_figure`, `blend_figure`, `scene_editor_figure` and
  `composition_figure` (concept arithmetic, chapter 14), each
  returning a matplotlib Figure (a bare `Figure`, not a pyplot one, so nothing is drawn twice);
- `snnpb.book.widgets`, thin ipywidgets wrappers, `PBExplorer`, `ConceptBlender`, `SceneEditor`,
  `Composer`: controls whose every change redraws the figure of the current values, through the
  live views of `snnpb.book.live_views` (`ExplorerView`, `BlendView`, `EditorView`: the same
  figures, laid out once and then redrawn in place, so that a change answers in about a tenth of
  a second; `benchmarks/bench_widgets.py`).

Why not `ipywidgets.interact`: it shows the figure through an `Output` widget, and the messages an
Output widget captures while a cell runs reach a headless test runner (`pytest --nbval`) as plain
cell output while a notebook executed by nbclient stores them inside the widget, so the stored
and the re-run outputs would never agree. The wrappers draw the figure into PNG bytes shown
by an `Image` widget instead: a plain widget state, stored in the notebook, shown by the static
book, and a live view whenever a kernel runs. They respond to the controls only with a kernel.

The parts of each figure (`explorer_parts`, `blend_parts`, `editor_parts`, `composition_runs`,
`composition_panel`, `move_robot`, `turn_map`, ...) are public: `snnpb.book.live_views` lays them
out once and redraws them in place. Episodes run on the imitation test's policy
(`imitation.NetworkPolicy`), maps on `analysis.behaviour.network_speeds`: the model's Eq. (7)-(9).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
import torch
from matplotlib.figure import Figure
from matplotlib.patches import Wedge

from ..analysis.behaviour import DIRECTIONS_DEG, HUES_40_DEG, MAP_DISTANCE, network_speeds
from ..analysis.concepts import ConceptPCA, pca
from ..analysis.network import AnalysedNetwork, load_network, pretrained_path
from ..arithmetic import compose
from ..episodes import EpisodeSettings, Record, TeacherPolicy, run_episodes
from ..imitation import ImitationConfig, NetworkPolicy, SuccessMonitor
from ..interactions import ALL_LABELS, OFFSETS_DEG, as_interaction
from ..threads import single_threaded_torch
from ..vision import RetinaConfig
from ..world import Scene, WorldConfig, single_scene
from .figures_dissection import plot_concept_pca, plot_hue_direction_map
from .figures_explore import plot_nearest_concepts, plot_trails
from .figures_world import draw_retina, draw_scene, object_colour

DEFAULT_NETWORK = pretrained_path(4, "hue-linear", 0)  # the shipped Block 4 network the book explores
STEPS = 250  # closed-loop steps of every episode (the imitation test's length, book/choices.md, Imitation test)
FIGURE_DPI = 100  # resolution of the widgets' figures: a 6.8-inch view is 680 px, the column's width, so it is shown at scale 1 (9-pt text: 12.5 px)
VIEW_WIDTH = 6.8  # inches: the widgets' views in two rows, at the book's figure width (text at scale 1)
SLIDER_MARGIN = 0.5  # sliders reach this share beyond the range of the 36 recognised vectors (room to drag)
KINDS = ("moveto",) + tuple(f"orientto{o:+d}" for o in OFFSETS_DEG)  # the scene editor's interaction types

# A few scenes to drive the network in (robot frame, cm): two objects each, both in view.
PRESET_SCENES = {
    "green left, cyan right": dict(
        target_xy=(70.0, 30.0), target_colour="green", dummy_xy=(65.0, -35.0), dummy_colour="cyan"
    ),
    "cyan left, green right": dict(
        target_xy=(70.0, 30.0), target_colour="cyan", dummy_xy=(65.0, -35.0), dummy_colour="green"
    ),
    "blue ahead, magenta left": dict(
        target_xy=(90.0, -5.0), target_colour="blue", dummy_xy=(60.0, 55.0), dummy_colour="magenta"
    ),
    "yellow right, orange left": dict(
        target_xy=(75.0, -40.0), target_colour="yellow", dummy_xy=(80.0, 35.0), dummy_colour="orange"
    ),
    "cyan alone, ahead": dict(target_xy=(85.0, 10.0), target_colour="cyan"),
}


def preset_scene(name: str) -> Scene:
    """One of PRESET_SCENES as a Scene (object 0 is the scene's 'target', object 1 the other)."""
    if name not in PRESET_SCENES:
        raise ValueError(f"unknown scene {name!r}; the presets are: {', '.join(PRESET_SCENES)}")
    return single_scene(**PRESET_SCENES[name])


# ---------------------------------------------------------------------------------------------
# The concept space of one network


@dataclass
class ConceptSpace:
    """A trained network, its 36 recognised concept vectors and their principal axes.

    PCA coordinates s and PB vectors u map onto each other exactly: u = mean + s @ components
    and s = (u - mean) @ components.T (the components are a full orthonormal basis of PB space).
    """

    net: AnalysedNetwork  # W and the recognised vectors, by label
    pca: ConceptPCA  # of the 36 vectors in canonical order (ALL_LABELS)
    vectors: np.ndarray  # (36, N_PB) the recognised vectors, canonical order

    @classmethod
    def load(cls, stem=DEFAULT_NETWORK) -> "ConceptSpace":
        """Load `<stem>.pt` and `<stem>.json` (default: Block 4, hue + linear, seed 0)."""
        return cls.of(load_network(stem))

    @classmethod
    def of(cls, net: AnalysedNetwork) -> "ConceptSpace":
        vectors = net.concept_matrix(ALL_LABELS)
        return cls(net=net, pca=pca(vectors, ALL_LABELS), vectors=vectors)

    @property
    def labels(self) -> tuple[str, ...]:
        return ALL_LABELS

    @property
    def n_pb(self) -> int:
        return self.vectors.shape[1]

    def vector(self, label: str) -> np.ndarray:
        """(N_PB,) the recognised concept vector of an interaction."""
        return self.vectors[as_interaction(label).index].copy()

    def to_pb(self, pcs) -> np.ndarray:
        """(N_PB,) PB vector of PCA coordinates pcs (N_PB,)."""
        return self.pca.mean + np.asarray(pcs, float) @ self.pca.components

    def to_pcs(self, u) -> np.ndarray:
        """(N_PB,) PCA coordinates of a PB vector u (N_PB,)."""
        return (np.asarray(u, float) - self.pca.mean) @ self.pca.components.T

    def distances(self, u) -> np.ndarray:
        """(36,) Euclidean distance in PB space from u to each recognised vector, canonical order."""
        return np.linalg.norm(self.vectors - np.asarray(u, float), axis=1)

    def nearest(self, u, k: int = 5) -> list[tuple[str, float]]:
        """The k recognised concepts nearest to u: [(label, distance)], nearest first."""
        d = self.distances(u)
        order = np.argsort(d, kind="stable")[:k]
        return [(ALL_LABELS[i], float(d[i])) for i in order]

    def slider_ranges(self, raw: bool = False, margin: float = SLIDER_MARGIN) -> np.ndarray:
        """(N_PB, 2) slider limits: the range of the 36 vectors' PCA scores (or, raw=True, of
        their PB coordinates), widened by `margin` of that range on each side."""
        x = self.vectors if raw else self.pca.scores
        lo, hi = x.min(axis=0), x.max(axis=0)
        pad = margin * np.maximum(hi - lo, 1e-6)
        return np.stack([lo - pad, hi + pad], axis=1)


def blend(u_a, u_b, w: float) -> np.ndarray:
    """(N_PB,) the straight line between two concept vectors: (1 - w) u_a + w u_b."""
    return (1.0 - w) * np.asarray(u_a, float) + w * np.asarray(u_b, float)


# ---------------------------------------------------------------------------------------------
# Episodes driven by arbitrary PB vectors


def pb_episodes(
    net: AnalysedNetwork, vectors, scene: Scene, steps: int = STEPS, settings: EpisodeSettings = EpisodeSettings()
) -> Record:
    """Run the network closed-loop with each PB vector (E, N_PB) in scene row 0 (or in each of the
    scene's E rows), driven by the imitation test's own policy (`imitation.NetworkPolicy`, Eq. 7-9);
    returns the Record of the E episodes."""
    u = torch.as_tensor(np.atleast_2d(np.asarray(vectors, float)), dtype=net.model.w_sc_pb.dtype)  # (E, N_PB)
    if len(scene) == 1 and len(u) > 1:
        scene = scene.subset(np.zeros(len(u), dtype=int))
    if len(scene) != len(u):
        raise ValueError(f"{len(u)} PB vectors for a scene of {len(scene)} rows")
    with single_threaded_torch():
        record, _ = run_episodes(scene, NetworkPolicy(net.model, u), steps, settings)
    return record


class _WithTeacher:
    """Rows where `teacher_rows` is True follow the teacher, the others the network."""

    def __init__(self, network, teacher: TeacherPolicy, teacher_rows):
        self.network, self.teacher, self.rows = network, teacher, np.asarray(teacher_rows, bool)

    def __call__(self, obs) -> np.ndarray:
        rows = self.rows[obs.episodes][:, None]
        return np.where(rows, self.teacher(obs), self.network(obs))


def pb_episode(
    net: AnalysedNetwork, u, scene: Scene, steps: int = STEPS, settings: EpisodeSettings = EpisodeSettings()
) -> Record:
    """The network driven by one PB vector u (N_PB,) in a one-row scene: its Record (E = 1)."""
    return pb_episodes(net, np.asarray(u, float)[None], scene.subset([0]), steps, settings)


def blend_episodes(
    space: ConceptSpace, label_a: str, label_b: str, weights, scene: Scene, steps: int = STEPS
) -> Record:
    """One episode per blend weight w: the network with blend(u_a, u_b, w), all in scene row 0."""
    ua, ub = space.vector(label_a), space.vector(label_b)
    return pb_episodes(space.net, np.stack([blend(ua, ub, w) for w in np.atleast_1d(weights)]), scene, steps)


def object_distances(record: Record, scene: Scene, episode: int = 0, step: int = -1) -> np.ndarray:
    """(K,) distance [cm] from the robot's centre to each object of the episode at a step (NaN: absent)."""
    xy = record.pose[step, episode, :2]
    d = np.linalg.norm(scene.positions[episode] - xy, axis=1)
    return np.where(scene.present[episode], d, np.nan)


def hue_direction_speeds(
    net: AnalysedNetwork, u, hues_deg=HUES_40_DEG, directions_deg=DIRECTIONS_DEG, distance: float = MAP_DISTANCE
) -> np.ndarray:
    """(n_hue, n_dir, 2) network (vL, vR) with PB vector u for one object of each hue at each
    direction, `distance` cm away: `analysis.behaviour.hue_direction_map` (Fig. 10) for any PB
    vector, not only a recognised one."""
    hh, th = np.meshgrid(np.asarray(hues_deg, float), np.asarray(directions_deg, float), indexing="ij")
    with single_threaded_torch():  # a small grid: one thread answers sooner than two on a busy machine
        return network_speeds(net.model, u, np.full(hh.shape, float(distance)), th, hh)


ARENA = (-75.0, 140.0, -95.0, 95.0)  # x_min, x_max, y_min, y_max [cm]: the area the scene panels show (draw_scene)
ARENA_RULE = "every object stays wholly inside the arena the figure shows"


def object_bounds(world: WorldConfig = WorldConfig()) -> tuple[tuple[float, float], tuple[float, float]]:
    """((x_min, x_max), (y_min, y_max)) of an object's centre that keep it wholly inside ARENA."""
    r = world.object_radius
    return (ARENA[0] + r, ARENA[1] - r), (ARENA[2] + r, ARENA[3] - r)


def clip_to_arena(xy, name: str = "object", world: WorldConfig = WorldConfig()) -> tuple[tuple[float, float], str]:
    """(xy moved to the nearest centre inside the arena, a note saying what was changed and why,
    or "" when xy was inside)."""
    (x_lo, x_hi), (y_lo, y_hi) = object_bounds(world)
    x, y = (float(v) for v in xy)
    cx, cy = float(np.clip(x, x_lo, x_hi)), float(np.clip(y, y_lo, y_hi))
    if (cx, cy) == (x, y):
        return (x, y), ""
    return (cx, cy), (
        f"the {name} was asked for at ({x:g}, {y:g}) cm and is placed at ({cx:g}, {cy:g}): {ARENA_RULE} "
        f"(its centre within x {x_lo:g} to {x_hi:g} cm, y {y_lo:g} to {y_hi:g} cm)"
    )


def edited_scene(
    target_colour: str = "green",
    target_xy=(70.0, 30.0),
    dummy_colour: str | None = "cyan",
    dummy_xy=(65.0, -35.0),
    world: WorldConfig = WorldConfig(),
) -> Scene:
    """The scene editor's scene: a target and an optional dummy (dummy_colour None or 'none') at
    the given positions (robot frame, cm; the robot starts at the origin facing +x).

    Raises ValueError when the two objects share a colour, overlap each other, or overlap the
    robot's start position (the paper's scenes never do)."""
    if dummy_colour == "none":
        dummy_colour = None
    if dummy_colour is not None and dummy_colour == target_colour:
        raise ValueError(f"the dummy must have another colour than the target (both {target_colour})")
    reach = world.robot_radius + world.object_radius
    objects = [("target", target_xy)] + ([("dummy", dummy_xy)] if dummy_colour is not None else [])
    for name, xy in objects:
        if np.hypot(*xy) < reach:
            raise ValueError(
                f"the {name} at {tuple(np.round(xy, 1))} overlaps the robot's start position "
                f"(its centre must be at least {reach:.1f} cm from the origin)"
            )
    if dummy_colour is not None and np.hypot(*np.subtract(target_xy, dummy_xy)) < 2 * world.object_radius:
        raise ValueError(f"target and dummy overlap (centres closer than {2 * world.object_radius:.0f} cm)")
    return single_scene(
        tuple(target_xy), target_colour, None if dummy_colour is None else tuple(dummy_xy), dummy_colour
    )


# ---------------------------------------------------------------------------------------------
# The figures (pure functions of their parameters)


class ViewFigure(Figure):
    """A bare matplotlib Figure that a notebook shows as PNG even before pyplot has set up its
    inline backend (IPython looks for `_repr_png_`). Not registered with pyplot: drawing one in a
    widget callback leaves no figure behind."""

    def _repr_png_(self) -> bytes:
        return figure_png(self, dpi=100)


def _robot_artists(ax, start: int, start_lines: int):
    """The artists draw_scene added for the robot (its field-of-view wedge, body, heading line)
    since ax had `start` patches and `start_lines` lines: {"wedge", "robot", "heading"}."""
    patches, lines = ax.patches[start:], ax.lines[start_lines:]
    return {"wedge": next(p for p in patches if isinstance(p, Wedge)), "robot": patches[-1], "heading": lines[-1]}


def move_robot(parts: dict, pose, world: WorldConfig = WorldConfig(), retina: RetinaConfig = RetinaConfig()):
    """Move the robot artists of _robot_artists to pose (x, y, heading), as draw_scene draws them."""
    x, y, h = pose
    half = np.degrees(retina.field_of_view / 2)
    parts["wedge"].set_center((x, y))
    parts["wedge"].set_theta1(np.degrees(h) - half)
    parts["wedge"].set_theta2(np.degrees(h) + half)
    parts["robot"].set_center((x, y))
    parts["heading"].set_data([x, x + world.robot_radius * np.cos(h)], [y, y + world.robot_radius * np.sin(h)])


def turn_map(net: AnalysedNetwork, u) -> np.ndarray:
    """(n_hue, n_dir, 2): wheel 0 vL, wheel 1 the turning speed vR - vL."""
    speeds = hue_direction_speeds(net, u)  # (n_hue, n_dir, 2)
    return np.stack([speeds[..., 0], speeds[..., 1] - speeds[..., 0]], axis=-1)


def _map_panel(fig, ax, net: AnalysedNetwork, u, title: str):
    """Turning speed vR - vL over object hue and direction (red: turns left, blue: turns right)."""
    im = plot_hue_direction_map(ax, turn_map(net, u), HUES_40_DEG, DIRECTIONS_DEG, title=title, vmax=0.6)
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.85, label="vR - vL [cm/step] (+: turns left)")
    return im


def explorer_title(scene: Scene, record: Record, steps: int, title: str) -> str:
    d = object_distances(record, scene)
    ends = ", ".join(f"{c} {v:.0f} cm" for c, v in zip(_object_names(scene), d) if not np.isnan(v))
    return (title + "\n" if title else "") + f"after {steps} steps: {ends}"


def explorer_parts(space: ConceptSpace, u, scene: Scene, steps: int, k_nearest: int, title: str):
    """explorer_figure and the artists that change with u: (fig, {name: artist or Axes})."""
    fig = ViewFigure(figsize=(VIEW_WIDTH, 6.0), layout="constrained")
    axes = fig.subplot_mosaic([["scene", "near"], ["map", "map"]], width_ratios=(1.25, 1), height_ratios=(1.2, 1))
    ax_scene, ax_map, ax_near = axes["scene"], axes["map"], axes["near"]
    record = pb_episode(space.net, u, scene, steps)
    draw_scene(
        ax_scene, scene, pose=record.pose[-1, 0], trail=record.pose[:, 0, :2], calibration=None, show_sectors=False
    )
    parts = _robot_artists(ax_scene, 0, 0)
    parts["trail"] = ax_scene.lines[0]
    ax_scene.set_title(explorer_title(scene, record, steps, title), fontsize=9)
    parts["title"] = ax_scene.title
    parts["map"] = _map_panel(fig, ax_map, space.net, u, f"turning, one object {MAP_DISTANCE:.0f} cm away (as Fig. 10)")
    near = space.nearest(u, k_nearest)
    plot_nearest_concepts(ax_near, [lab for lab, _ in near], [dist for _, dist in near])
    parts["near"] = ax_near
    return fig, parts


def explorer_figure(
    space: ConceptSpace, u, scene: Scene, steps: int = STEPS, k_nearest: int = 6, title: str = ""
) -> Figure:
    """The PB explorer's view of PB vector u (N_PB,): the robot's trajectory in `scene` driven by
    the network with u (Eq. 7-9, closed loop), a hue x direction map for one object 90 cm away
    as in Fig. 10 but of the turning speed vR - vL (Fig. 10 shows vR; for orientto, which turns
    on the spot, vR - vL = 2 vR, and for moveto vR mixes turning with driving forward), and the
    recognised concepts nearest to u in PB space."""
    return explorer_parts(space, u, scene, steps, k_nearest, title)[0]


@dataclass
class BlendSweep:
    """Where the robot ends up for a series of blend weights (one episode each, same scene)."""

    weights: np.ndarray  # (W,) blend weights w
    heading_deg: np.ndarray  # (W,) final heading [deg], + = left of the start heading
    distances: np.ndarray  # (W, K) final distance to each object [cm] (NaN: absent)
    objects: list[str]  # (K,) colour name of each object
    record: Record  # the W episodes


def blend_sweep(
    space: ConceptSpace, label_a: str, label_b: str, scene: Scene, weights=np.linspace(0, 1, 11), steps: int = STEPS
) -> BlendSweep:
    """Run the network with blend(u_a, u_b, w) for every w in `weights` in scene row 0."""
    weights = np.asarray(weights, float)
    record = blend_episodes(space, label_a, label_b, weights, scene, steps)
    scene_w = scene.subset(np.zeros(len(weights), dtype=int))
    distances = np.stack([object_distances(record, scene_w, e) for e in range(len(weights))])
    return BlendSweep(weights, np.degrees(record.pose[-1, :, 2]), distances, _object_names(scene), record)


def sweep_end(sweep: BlendSweep, w: float) -> np.ndarray | None:
    """(T+1, 3) poses of the sweep's episode with weight w, or None if the sweep lacks w."""
    k = np.flatnonzero(np.isclose(sweep.weights, w, rtol=0.0, atol=1e-9))  # 0.3 is linspace's 0.30000000000000004
    return sweep.record.pose[:, k[0]] if len(k) else None


def blend_parts(
    space: ConceptSpace,
    label_a: str,
    label_b: str,
    w: float,
    scene: Scene,
    steps: int,
    sweep_weights,
    sweep: BlendSweep | None = None,
):
    """blend_figure and the artists that change with w: (fig, {name: artist}, sweep)."""
    fig = ViewFigure(figsize=(VIEW_WIDTH, 6.4), layout="constrained")
    axes = fig.subplot_mosaic([["scene", "pca"], ["sweep", "sweep"]], width_ratios=(1.15, 1), height_ratios=(1.3, 1))
    ax_scene, ax_sweep, ax_pca = axes["scene"], axes["sweep"], axes["pca"]
    sweep = blend_sweep(space, label_a, label_b, scene, sweep_weights, steps) if sweep is None else sweep
    ends = [sweep_end(sweep, 0.0), sweep_end(sweep, 1.0)]
    if ends[0] is None or ends[1] is None:  # a sweep without its ends: run them
        both = blend_episodes(space, label_a, label_b, [0.0, 1.0], scene, steps)
        ends = [both.pose[:, 0], both.pose[:, 1]]
    pose = blend_episodes(space, label_a, label_b, [w], scene, steps).pose[:, 0]  # (T+1, 3)
    draw_scene(ax_scene, scene, pose=pose[-1], calibration=None, show_sectors=False)
    parts = _robot_artists(ax_scene, 0, 0)
    n_lines = len(ax_scene.lines)
    plot_trails(
        ax_scene,
        [ends[0], ends[1], pose],
        colours=["0.55", "0.2", "crimson"],
        styles=[":", "--", "-"],
        labels=[f"w = 0: {label_a}", f"w = 1: {label_b}", f"w = {w:.2f}"],
        start=False,
        heading_ray=45.0,
    )
    parts["trail"], parts["end"], parts["ray"] = ax_scene.lines[n_lines + 6 : n_lines + 9]
    parts["legend"] = ax_scene.get_legend()
    # two lines each, so the titles of the two upper panels never run into each other
    ax_scene.set_title(f"u = (1 - w) u[{label_a}]\n+ w u[{label_b}], {steps} steps", fontsize=9)

    ax_sweep.plot(sweep.weights, sweep.heading_deg, "o-", color="k", ms=3, label="final heading [deg]")
    for k, name in enumerate(sweep.objects):
        if not np.isnan(sweep.distances[:, k]).all():
            ax_sweep.plot(
                sweep.weights,
                sweep.distances[:, k],
                "s-",
                ms=3,
                color=object_colour(scene.hues[0, k]),
                label=f"final distance to {name} [cm]",
            )
    parts["mark"] = ax_sweep.axvline(w, color="crimson", lw=1)
    ax_sweep.axhline(0, color="0.7", lw=0.5)
    ax_sweep.set_xlabel("blend weight w")
    ax_sweep.set_title("where the robot ends, for each w", fontsize=9)
    ax_sweep.legend(fontsize=8)
    ax_sweep.grid(alpha=0.3)

    plot_concept_pca(ax_pca, space.pca.scores, ALL_LABELS, title="the blend among\nthe 36 concept vectors")
    ends_pc = np.stack([space.to_pcs(space.vector(lab)) for lab in (label_a, label_b)])
    ax_pca.plot(ends_pc[:, 0], ends_pc[:, 1], color="crimson", lw=1, ls="--", zorder=2)
    s = space.to_pcs(blend(space.vector(label_a), space.vector(label_b), w))
    parts["star"] = ax_pca.plot(s[0], s[1], "*", color="crimson", ms=16, mec="k", zorder=4)[0]
    ax_pca.title.set_fontsize(9)
    return fig, parts, sweep


def blend_figure(
    space: ConceptSpace,
    label_a: str,
    label_b: str,
    w: float,
    scene: Scene,
    steps: int = STEPS,
    sweep_weights=np.linspace(0, 1, 11),
) -> Figure:
    """The concept blender's view of the blend (1 - w) u_a + w u_b: the trajectories and final
    headings with u_a (w = 0), u_b (w = 1) and the blend in `scene`; the final heading and
    distances for a sweep of w (the current w marked); and where the blend lies on the first two
    principal axes of the 36 recognised vectors."""
    return blend_parts(space, label_a, label_b, w, scene, steps, sweep_weights)[0]


def editor_runs(space: ConceptSpace, label: str, scene: Scene, steps: int):
    """The network (row 0) and the teacher (row 1) of `label` in the same scene, one run, scored
    by the imitation test's monitor: (Record of both, longest hold of each)."""
    teacher = TeacherPolicy.for_interactions([label, label])
    policy = _WithTeacher(NetworkPolicy(space.net.model, np.stack([space.net.u(label)] * 2)), teacher, [False, True])
    monitor = lambda episodes: SuccessMonitor(episodes, teacher.is_moveto, teacher.offset, ImitationConfig())
    with single_threaded_torch():
        record, scores = run_episodes(scene.subset([0, 0]), policy, steps, monitor=monitor)
    hold = scores["longest_hold"]
    return record, int(hold[0]), int(hold[1])


def editor_scene_panel(ax, scene: Scene, label: str, record: Record, net_hold: int, teacher_hold: int):
    need = ImitationConfig().hold_steps
    draw_scene(ax, scene, pose=record.pose[-1, 0], calibration=None)
    plot_trails(
        ax,
        [record.pose[:, 0, :2], record.pose[:, 1, :2]],
        colours=["crimson", "0.3"],
        styles=["-", "--"],
        start=False,
        labels=[f"network: condition held {net_hold} steps", f"teacher: held {teacher_hold} steps"],
    )
    verdict = "passes" if net_hold >= need else "fails"
    ax.set_title(f"{label}: the network {verdict} (needs {need} steps in a row)", fontsize=9)


def editor_retina_panel(ax, scene: Scene):
    from ..vision import see

    draw_retina(ax, see(np.zeros((1, 3)), scene))
    ax.set_title("what the robot sees at the start", fontsize=9)


def editor_parts(space: ConceptSpace, kind: str, target_colour: str, target_xy, dummy_colour, dummy_xy, steps: int):
    """scene_editor_figure and its two Axes: (fig, {"scene": Axes, "retina": Axes})."""
    label = editor_label(kind, target_colour)
    scene = edited_scene(target_colour, target_xy, dummy_colour, dummy_xy)
    record, net_hold, teacher_hold = editor_runs(space, label, scene, steps)
    fig = ViewFigure(figsize=(VIEW_WIDTH, 6.4), layout="constrained")
    ax_scene, ax_retina = fig.subplots(2, 1, height_ratios=(1.6, 1))
    editor_scene_panel(ax_scene, scene, label, record, net_hold, teacher_hold)
    editor_retina_panel(ax_retina, scene)
    return fig, {"scene": ax_scene, "retina": ax_retina}


def scene_editor_figure(
    space: ConceptSpace,
    kind: str = "moveto",
    target_colour: str = "green",
    target_xy=(70.0, 30.0),
    dummy_colour: str | None = "cyan",
    dummy_xy=(65.0, -35.0),
    steps: int = STEPS,
) -> Figure:
    """The scene editor's view: in the edited scene, the network with the recognised vector of
    `kind`-`target_colour` (solid) against the teacher of the same interaction (dashed), the
    longest run of steps each kept the imitation test's condition (book/choices.md, Imitation test), and the retina
    at the start."""
    return editor_parts(space, kind, target_colour, target_xy, dummy_colour, dummy_xy, steps)[0]


def editor_label(kind: str, target_colour: str) -> str:
    """The interaction label of a scene-editor kind ('moveto' or 'orientto+18') and colour."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; choose one of {', '.join(KINDS)}")
    return f"moveto-{target_colour}" if kind == "moveto" else f"orientto-{target_colour}{kind[len('orientto') :]}"


def scored_run(scene: Scene, policy, label: str, steps: int) -> tuple[Record, int]:
    """Run one episode, recorded, and score it with the imitation test's monitor: (Record, longest hold)."""
    teacher = TeacherPolicy.for_interactions([label])
    monitor = lambda episodes: SuccessMonitor(episodes, teacher.is_moveto, teacher.offset, ImitationConfig())
    with single_threaded_torch():
        record, scores = run_episodes(scene, policy, steps, monitor=monitor)
    return record, int(scores["longest_hold"][0])


def _object_names(scene: Scene, episode: int = 0) -> list[str]:
    """The colour name of each object of a scene row (by its hue)."""
    from ..interactions import HUES_DEG

    names = []
    for h in np.degrees(scene.hues[episode]) % 360:
        names.append(min(HUES_DEG, key=lambda c: abs((HUES_DEG[c] - h + 180) % 360 - 180)))
    return names


def figure_png(fig: Figure, dpi: float = FIGURE_DPI) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def composition_runs(
    net,
    concepts: dict,
    base: str,
    plus: str | None,
    minus: str | None,
    weight: float,
    scene: str,
    compare: str | None,
    steps: int,
):
    """The composed vector's episode (and `compare`'s) in a preset scene: (scene, Record, names)."""
    sc = preset_scene(scene)
    vecs = [compose(concepts, base, plus, minus, weight)]
    names = [f"{base}" + (f" + {weight:g} (u({plus}) - u({minus}))" if plus and minus else "")]
    if compare:
        vecs.append(np.asarray(concepts[compare], float))
        names.append(f"u({compare})")
    return sc, pb_episodes(net, np.stack(vecs), sc, steps), names


def composition_panel(ax, sc: Scene, record: Record, names: list) -> None:
    """What composition_figure shows inside its Axes (the live view redraws only this)."""
    draw_scene(ax, sc, pose=record.pose[-1, 0], calibration=None, show_sectors=False)
    plot_trails(
        ax,
        [record.pose[:, e, :3] for e in range(len(names))],
        labels=names,
        styles=["-", "--"][: len(names)],
        heading_ray=25.0,
    )


def composition_figure(
    net,
    concepts: dict,
    base: str,
    plus: str | None,
    minus: str | None,
    weight: float = 1.0,
    scene: str = "green left, cyan right",
    compare: str | None = None,
    steps: int = 250,
):
    """The robot driven by the composed vector (solid) and, for comparison, by the trained or
    recognised vector of `compare` (dashed), in one of the preset scenes (`PRESET_SCENES`).
    net: an `analysis.AnalysedNetwork`. Returns a matplotlib Figure."""
    sc, record, names = composition_runs(net, concepts, base, plus, minus, weight, scene, compare, steps)
    fig = Figure(figsize=(VIEW_WIDTH, 4.8), layout="constrained")
    ax = fig.subplots()
    composition_panel(ax, sc, record, names)
    ax.set_title(f"scene: {scene}", fontsize=9)
    return fig
