import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
import nbformat
from nbtools import build, execute
cells = [
("md", r"""
# 12. Exploring the concept space

**What you will learn**
- how a single concept vector $u$ (the PB values) switches one and the same trained network between behaviours, by moving $u$ yourself through the concept space of the Block 4 network;
- what happens *between* the recognised concepts: blending two concept vectors gives gradual changes for some pairs and a sudden switch for others;
- how the network copes with a scene you lay out yourself, next to the teacher in the same scene.

```{note}
The three widgets on this page respond only in a running Jupyter kernel: open the notebook in JupyterLab (or with the launch button at the top of the page) and run it from the top. In the static book they show their controls and the figure of their starting values; the plain call of each figure function above each widget shows the same picture, so the page reads without a kernel too.
```

The network is the shipped Block 4 network (hue retina, linear motor code, seed 0; chapter 6), with the 36 concept vectors that recognition found for it. Each view below is a function in `snnpb.widgets` that takes its parameters and returns a figure; a widget only connects controls to it.
"""),
("code", r"""
import numpy as np

from snnpb import widgets
from snnpb.episodes import TeacherPolicy, run_episodes

space = widgets.ConceptSpace.load()  # snnpb/pretrained/block4-hue-linear-seed0 (.pt: W, .json: the 36 vectors)
print(f"{space.net.name}: {len(space.labels)} recognised concept vectors with {space.n_pb} PB values each")
print("explained variance ratio of their principal components:", space.pca.explained_variance_ratio.round(3))
round_trip = max(np.abs(space.to_pb(space.to_pcs(space.vector(lab))) - space.vector(lab)).max() for lab in space.labels)
print(f"PB vector -> principal coordinates -> PB vector: largest error {round_trip:.1e}")
assert round_trip < 1e-12, "the sliders' coordinates map back onto the exact vectors"
"""),
("md", r"""
## The PB explorer

The second-order weights that connect the VR layer to the wheels are computed from the concept vector (Eq. 9), so every point $u$ of the six-dimensional PB space is a behaviour. The explorer shows three views of the current $u$:

- **trajectory**: the robot driven by the network with $u$ for 250 steps in a chosen scene (closed loop: it sees, acts, moves);
- **hue × direction map**: how fast the robot turns, $v_R - v_L$, when it sees a single object 90 cm away, over the object's hue and direction (the map of Fig. 10, here for any $u$; the paper plots $v_R$ alone, which for orientto, turning on the spot, is half of $v_R - v_L$, but for moveto also holds the forward drive). Red means turning left, blue right: where the map is red above 0° and blue below, the robot turns toward objects of that hue;
- **nearest concepts**: the recognised vectors closest to $u$ in PB space.

The sliders move $u$ along the principal axes of the 36 recognised vectors (a toggle switches them to the raw PB dimensions); the menu jumps to any recognised vector. First the plain figure for moveto-green in a scene with a green object on the left and a cyan one on the right:
"""),
("code", r"""
scene = widgets.preset_scene("green left, cyan right")
u = space.vector("moveto-green")
green, cyan = widgets.object_distances(widgets.pb_episode(space.net, u, scene), scene)
print(f"moveto-green after {widgets.STEPS} steps: {green:.0f} cm from the green object, {cyan:.0f} cm from the cyan one")
assert green < 40 < cyan, "moveto-green ends at the green object (within the test's 40 cm), away from the cyan dummy"
assert all(lab.startswith("moveto") for lab, _ in space.nearest(u, 6)), "its five nearest neighbours are the other moveto vectors"
turn = {h: np.diff(widgets.hue_direction_speeds(space.net, u, hues_deg=[h], directions_deg=[-30, 30]), axis=-1)[0, :, 0] for h in (120, 300)}
print("vR - vL with the object 30 deg right / left:", {f"hue {h}": v.round(2).tolist() for h, v in turn.items()})
assert turn[120][0] < 0 < turn[120][1] and turn[300][0] > 0 > turn[300][1], "toward green, away from magenta"
widgets.explorer_figure(space, u, scene, title="moveto-green")
"""),
("md", r"""
The robot drives to the green object and ignores the cyan one; its nearest neighbours in PB space are the other five moveto vectors, so the type of interaction is what sets them apart from the orientto ones. The map shows why it turns toward green: for hues near 120° it turns left when the object is on the left (positive directions) and right when it is on the right; for magenta, the opposite hue (300°), the pattern is reversed and the robot turns away.

**Try it** (with a kernel): choose `moveto-cyan` and see the robot take the other object; choose `orientto-green+0` and watch the map turn from all-forward into a turning pattern; then move PC1 from one end to the other. Which slider moves you between colours, which one between offsets? The percentages in the slider names are each component's share of the variance of the 36 vectors.
"""),
("code", r"""
explorer = widgets.PBExplorer(space, concept="moveto-green", scene="green left, cyan right")
assert np.array_equal(explorer.u, space.vector("moveto-green")), "the menu gives the exact recognised vector"
assert np.allclose(explorer.slider_values(), space.to_pcs(explorer.u)), "and the sliders its principal coordinates"
explorer
"""),
("md", r"""
The explorer's **play the episode** button animates the episode it shows. Here is that animation for its starting vector, moveto-green (every seventh step of 250): the green object grows in the central sectors, and the robot slows down as it nears it, still creeping forward at the end.
"""),
("code", r"""
explorer.playback()
"""),
("md", r"""
## The concept blender

What lies between two concepts? The blender drives the network with $u = (1 - w)\,u_a + w\,u_b$, the straight line from concept $a$ ($w = 0$) to concept $b$ ($w = 1$), and shows the trajectories (with each final heading as a ray: orientto only turns on the spot), where the robot ends for eleven values of $w$, and where the blend lies among the 36 vectors. Three pairs in the same scene, first as numbers: the final heading (degrees, + = left) and the final distances to the green and the cyan object.
"""),
("code", r"""
pairs = [("orientto-cyan+0", "orientto-green+0"), ("orientto-green+0", "moveto-green"), ("moveto-cyan", "moveto-green")]
sweeps = {pair: widgets.blend_sweep(space, *pair, scene) for pair in pairs}
for (a, b), s in sweeps.items():
    print(f"{a} -> {b}")
    print("  w        " + " ".join(f"{w:5.1f}" for w in s.weights))
    print("  heading  " + " ".join(f"{h:5.0f}" for h in s.heading_deg))
    for k, name in enumerate(s.objects):
        print(f"  {name:8s} " + " ".join(f"{d:5.0f}" for d in s.distances[:, k]))
for (a, b), s in sweeps.items():  # the blend's endpoints behave as the two concepts do
    for e, label in ((0, a), (-1, b)):
        alone = widgets.pb_episode(space.net, space.vector(label), scene)
        # not bit for bit: float32 sums round differently in a batch of 11 episodes than alone
        assert np.allclose(s.record.pose[:, e], alone.pose[:, 0], atol=0.02), (label, np.abs(s.record.pose[:, e] - alone.pose[:, 0]).max())
"""),
("code", r"""
orient, approach, choice = (sweeps[p] for p in pairs)
print(f"cyan+0 -> green+0: heading from {orient.heading_deg[0]:+.0f} to {orient.heading_deg[-1]:+.0f} deg, largest step between neighbouring w {np.abs(np.diff(orient.heading_deg)).max():.0f} deg")
print(f"orientto-green+0 -> moveto-green: final distance to green from {approach.distances[0, 0]:.0f} to {approach.distances[-1, 0]:.0f} cm, never growing: {bool((np.diff(approach.distances[:, 0]) <= 0.5).all())}")
print(f"moveto-cyan -> moveto-green: largest heading step {np.abs(np.diff(choice.heading_deg)).max():.0f} deg")
assert orient.heading_deg[0] < -20 and orient.heading_deg[-1] > 15 and np.abs(np.diff(orient.heading_deg)).max() < 20
assert (np.diff(approach.distances[:, 0]) <= 0.5).all() and approach.distances[0, 0] - approach.distances[-1, 0] > 40
assert np.abs(np.diff(choice.heading_deg)).max() > 60
contact = choice.record.touching[-1].any(axis=1)  # (11,) pymunk reports a contact at the last step
print("moveto blends that end touching an object: w =", choice.weights[contact].round(1).tolist())
assert not contact[0] and not contact[-1] and contact.any()
"""),
("md", r"""
The three pairs behave in three different ways:

- **orientto-cyan+0 → orientto-green+0**: the robot's final heading swings step by step from facing the cyan object to facing the green one; halfway it settles looking between the two, at neither object. The hue the robot turns toward is a continuous function of $u$, as the hue ring of chapter 9 suggests.
- **orientto-green+0 → moveto-green**: the type of interaction is continuous too: the further $w$ goes toward moveto, the further the robot drives toward the green object before it stops.
- **moveto-cyan → moveto-green**: here the behaviour jumps. For small $w$ the robot drives to cyan, beyond about the middle to green, and none of the eleven blends takes it between them: once one object is ahead, the robot keeps driving at it. A moveto toward "a colour between cyan and green" has no object to go to, so the closed loop picks one. Just past the switch the blend even drives into the green object and stays in contact with it (18 cm between the centres; the two radii add up to 18.5 cm), which neither moveto-cyan nor moveto-green does: the braking near the target is weaker between the two concepts.

The plain figure of the first pair at $w = 0.5$, and the blender widget:
"""),
("code", r"""
widgets.blend_figure(space, "orientto-cyan+0", "orientto-green+0", 0.5, scene)
"""),
("code", r"""
blender = widgets.ConceptBlender(space, a="orientto-cyan+0", b="orientto-green+0", w=0.5, scene="green left, cyan right")
assert np.allclose(blender.u, 0.5 * (space.vector("orientto-cyan+0") + space.vector("orientto-green+0")))
blender
"""),
("md", r"""
**Try it**: set the two menus to `orientto-cyan-30` and `orientto-cyan+30` and sweep $w$: does the offset change as smoothly as the hue did? Then try a pair that differs in everything, such as `moveto-blue` → `orientto-yellow+18`.

## The scene editor

The editor lays out a scene by hand: the interaction type, the target's colour and position, and a dummy of another colour (or none). The network, with the recognised vector of that interaction, runs beside the teacher in the same scene, and the figure says how long each kept the imitation test's condition (100 steps in a row make a success, chapter 1). On the right: what the robot sees at the start. Positions are in cm in the robot's start frame (it starts at the origin facing $+x$); objects outside the 120° field of view are invisible to it. The editor refuses objects that overlap each other or the robot, and a dummy of the target's colour.
"""),
("code", r"""
edited = widgets.edited_scene("green", (70.0, 30.0), "cyan", (65.0, -35.0))
net_rec = widgets.pb_episode(space.net, space.vector("moveto-green"), edited)
teacher_rec, _ = run_episodes(edited, TeacherPolicy.for_interactions(["moveto-green"]), widgets.STEPS)
d_net, d_teacher = (widgets.object_distances(r, edited)[0] for r in (net_rec, teacher_rec))
print(f"moveto-green: the network stops {d_net:.0f} cm from the target's centre, the teacher {d_teacher:.0f} cm")
assert d_net < d_teacher < 40
widgets.scene_editor_figure(space, "moveto", "green", (70.0, 30.0), "cyan", (65.0, -35.0))
"""),
("md", r"""
Both pass, and the network's path lies on the teacher's, but the network drives on to about 24 cm from the target's centre (the robot's rim is then 5 cm from the object), where the teacher stops at 35 cm. The imitation test accepts both: it asks only for 40 cm without touching. The same closer approach shows in the explorer's moveto-green trajectory above.

**Try it**: move the target to the edge of the field of view, or behind the robot; put the dummy right in front of the target; change the interaction to `orientto+30` and see the network and the teacher turn until the target is 30° to the left.
"""),
("code", r"""
editor = widgets.SceneEditor(space, kind="moveto", target_colour="green", target_xy=(70.0, 30.0), dummy_colour="cyan", dummy_xy=(65.0, -35.0))
assert np.allclose(editor.scene().positions[0], [[70.0, 30.0], [65.0, -35.0]]), "objects stand where the controls say"
assert editor.label == "moveto-green" and editor.message.value == ""
editor
"""),
("md", r"""
## Summary

- A point of the concept space is a behaviour: the concept vector sets the second-order weights, and the same sem-net then approaches, turns toward or ignores objects by colour.
- Between concepts the behaviour changes continuously where the task allows it (target hue of orientto, type of interaction) and jumps where it does not (which object to drive to).
- The Block 4 network reproduces the teacher's moveto path but parks closer to the target (about 24 cm against 35 cm), inside the imitation test's 40 cm. The paper does not report final distances, so this can not be compared with it.
- The widgets need a running kernel; the figure functions in `snnpb.widgets` (`explorer_figure`, `blend_figure`, `scene_editor_figure`) draw the same views in a script.
"""),
]
path = BOOK / "12_pb_explorer.ipynb"
build(str(path), cells)
execute(str(path))
state = nbformat.read(str(path), as_version=4).metadata.get("widgets", {}).get("application/vnd.jupyter.widget-state+json", {})
assert state.get("state"), "the widget state must be stored in the notebook (the static book shows the controls from it)"
print(f"{path.name}: {len(state['state'])} widget models stored")
