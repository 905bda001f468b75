import pathlib, sys; sys.path.insert(0, str(pathlib.Path(__file__).parent)); BOOK = pathlib.Path(__file__).resolve().parents[1]
from nbtools import build, execute
cells = [
("md", r"""
# 1. The robot world and its teacher

**What you will learn**
- how the simulated robot of {cite:t}`sugita2011` sees its world: a 120° view cut into nine strips;
- how the teaching program drives it for the two kinds of interaction, *moveto* and *orientto*, with equations (1)-(6) of the paper;
- which details the paper leaves open, how the kit fixes them, and how the result compares with the numbers the paper reports;
- how an imitation is scored, and what a robot that never moves scores by chance.

Everything below calls into the `snnpb` package; the notebook itself only arranges the calls and checks what it claims with `assert`.
"""),
("code", r"""
import numpy as np
import matplotlib.pyplot as plt

from snnpb import plots
from snnpb.calibration import DEFAULT_CALIBRATION, Calibration
from snnpb.data import DataConfig, dummy_clearance, generate_dataset, mean_lengths, teacher_sequences
from snnpb.episodes import EpisodeSettings
from snnpb.imitation import imitation_test, still_policy_for, teacher_policy_for
from snnpb.interactions import ALL_INTERACTIONS, block, parse_label
from snnpb.vision import see
from snnpb.world import sample_scenes, single_scene

JOBS = 2  # processes for the longer runs; the results do not depend on it
print(DEFAULT_CALIBRATION)
"""),
("md", r"""
## The arena

The robot is a cylinder 24 cm across with two wheels. It always starts at the same place, at the origin facing along $+x$. In front of it stand a *target* cylinder and, in five episodes out of six, a *dummy* of another colour. Both are placed at random in a 120 cm × 134 cm area; they must start fully inside the field of view, at least 50 cm away, apart from each other, and the dummy must stay out of a 40 cm corridor around the straight path to the target (more on that corridor below).

The six object colours are hues on the colour circle: blue 240°, cyan 180°, green 120°, yellow 60°, orange 30° and magenta 300°.

Physics runs in [pymunk](https://www.pymunk.org): contacts stop the robot, and touching an object is a real collision event.
"""),
("code", r"""
rng = np.random.default_rng(3)
scene = sample_scenes(rng, np.radians([180.0]), np.radians([30.0]))  # a cyan target, an orange dummy
retina = see(np.zeros((1, 3)), scene)

fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.2, 1]})
plots.draw_scene(ax0, scene)
ax0.set_title("top view: field of view in 9 sectors; target has the thick rim")
plots.draw_retina(ax1, retina)
plt.tight_layout()
"""),
("md", r"""
## What the robot sees

Each of the nine strips reports two things: how much of it is covered by objects, and the colour that covers most of it. The kit computes this exactly from the geometry, as the image of a small camera at the robot's centre, 7 cm above the floor: an object at distance $d$ spans $\pm\arcsin(R/d)$ horizontally and from $\arctan(7/d)$ below the horizon to $\arctan(18/d)$ above it. Nearer objects therefore fill more of a strip in both directions, and they hide whatever stands behind them.

For the network, each strip becomes three numbers (coverage, $\cos H$, $\sin H$), 27 in all; the RGB variant uses (coverage, R, G, B), 36 in all. An empty strip gives zeros.
"""),
("code", r"""
code = retina.encode("hue").reshape(9, 3)
print("sector  coverage   cos H   sin H")
for s, (f, c, si) in enumerate(code):
    print(f"{s:6d}  {f:8.3f}  {c:6.2f}  {si:6.2f}")
assert ((code[:, 0] >= 0) & (code[:, 0] <= 1)).all()
assert (code[code[:, 0] == 0, 1:] == 0).all(), "empty strips carry no colour"
print("RGB code of the same view has", retina.encode("rgb").shape[1], "values")
"""),
("md", r"""
## The teacher, equations (1)-(6)

The teaching program knows the true distance $r$ and bearing $\theta$ of the target ($\theta > 0$: to the left). For **moveto** it drives forward while turning toward the target, slowing down as it comes near; inside 36 cm the forward term changes sign around 35 cm and the turning gain rises, so the robot settles facing the target:

$$v_R = \mathrm{clip}(v_\theta + v_r),\quad v_L = \mathrm{clip}(-v_\theta + v_r),\quad
v_\theta = \begin{cases}0.25\,\theta & r \ge 36\\ 0.75\,\theta & r < 36\end{cases},\quad
v_r = \begin{cases}0.0045\,r + 0.158 & r \ge 36\\ 0.0045\,(r - 35) & r < 36\end{cases}$$

For **orientto** with offset $\varphi$ it only turns on the spot, $v_R = \mathrm{clip}(0.5\,(\theta - \varphi))$ and $v_L = -v_R$, until the target lies at bearing $\varphi$.

The wheel speeds are in cm per step, clipped to $[-1, 1]$, and turn the robot at $\omega = (v_R - v_L)/b$ with wheel separation $b$. Below: one scene, the teacher's moveto trajectory, and its orientto runs for the five offsets.
"""),
("code", r"""
labels = ["moveto-cyan"] + [f"orientto-cyan{o:+d}" for o in (-30, -18, 0, 18, 30)]
base = single_scene((62.0, 25.0), "cyan", dummy_xy=(55.0, -40.0), dummy_colour="orange")
demo = base.subset(np.zeros(len(labels), dtype=int))  # the same scene six times
record = teacher_sequences(demo, [parse_label(l) for l in labels], EpisodeSettings())

fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
plots.plot_trajectories(ax0, demo, record.pose, [0], labels=["moveto-cyan"])
ax0.set_xlim(-20, 90); ax0.set_ylim(-60, 45); ax0.set_title("moveto: drive to about 35 cm and face the target")
for e, label in enumerate(labels[1:], start=1):
    n = record.length[e] - 1  # the step at which the teacher came to rest
    ax1.plot(np.degrees(record.target_bearing[: n + 1, e]), label=label)
    ax1.axhline(parse_label(label).offset_deg, color="0.7", lw=0.5)
ax1.set_xlabel("step"); ax1.set_ylabel("target bearing θ [deg]"); ax1.legend(fontsize=7)
ax1.set_title("orientto: turn on the spot until θ = φ")
plt.tight_layout()

for e, label in enumerate(labels):
    n = record.length[e] - 1
    print(f"{label:18s} {n:4d} steps, final distance {record.target_distance[n, e]:5.1f} cm, final bearing {np.degrees(record.target_bearing[n, e]):6.1f} deg")
moved = np.hypot(*(record.pose[:, 1:, :2] - record.pose[0, 1:, :2]).transpose(2, 0, 1)).max()
assert moved < 1e-6, "orientto turns in place"
assert 35 <= record.target_distance[record.length[0] - 1, 0] < 36
"""),
("md", r"""
### The moveto episode, step by step

Press play to watch the teacher's moveto episode from above, with what the robot sees: on the left the robot, its field of view in nine sectors and its trail; on the right the nine sectors of the retina at that step (coverage and dominant colour) and the two wheel speeds over the whole episode, the cursor at the current step. The cyan target grows in the central sectors as the robot approaches, and both wheels slow down as it comes near 35 cm. (The player shows every third step; `snnpb.animation.playback` makes it from the recorded episode.)
"""),
("code", r"""
from snnpb import animation

shown = animation.frame_steps(record.length[0])
print(f"{record.length[0]} steps, {len(shown)} frames")
assert shown[-1] == record.length[0] - 1, "the player ends at the step where the teacher rests"
animation.playback(demo, record, episode=0, title="the teacher, moveto-cyan")
"""),
("md", r"""
## Calibrating what the paper leaves open

The paper gives the teacher's equations but not the robot's wheel separation $b$, where the placement area lies, nor exactly when an episode ends. It does report that a moveto episode lasts about 70 steps and an orientto episode about 20. The kit chose (all in `snnpb.calibration.Calibration`):

- the placement area is centred on the robot (it spans 67 cm behind to 67 cm ahead, 60 cm to each side); only its part inside the view and at least 50 cm away can hold objects;
- $b$ = 8 cm;
- an episode ends when both wheel speeds are below 0.02 cm/step (and, for moveto, once inside 36 cm).

The sweep below shows how the mean lengths move with $b$ and with the area's position (30 sequences per interaction; the chosen setting is marked).
"""),
("code", r"""
small = DataConfig(target_only=5, per_dummy_colour=5)
print(" b [cm]  area near edge [cm]   moveto  orientto")
sweep = {}
for b in (6.0, 8.0, 12.0):
    for near in (-67.0, -50.0):
        cal = Calibration(wheel_separation=b, area_near=near)
        m = mean_lengths(EpisodeSettings(calibration=cal), small, seed=0, jobs=JOBS)
        sweep[b, near] = m
        mark = "  <- chosen" if cal == DEFAULT_CALIBRATION else ""
        print(f"{b:7.0f}  {near:19.0f}   {m['moveto']:6.1f}  {m['orientto']:8.1f}{mark}")
print("paper:                        about 70  about 20")
"""),
("md", r"""
A wider wheel base turns the robot more slowly, which mostly lengthens orientto; moving the area away from the robot lengthens moveto. With the chosen values both means land inside the accepted ranges, moveto on the long side (about 79 against the paper's 70; the teacher's equations set how fast it approaches, so a shorter mean would need objects closer than 50 cm). The full datasets, 120 sequences for every one of the 36 interactions:
"""),
("code", r"""
full = generate_dataset(ALL_INTERACTIONS, seed=0, jobs=JOBS)
moveto_rows = np.array([ALL_INTERACTIONS[i].is_moveto for i in full.sequence_interaction])
lengths = {"moveto": full.sequence_length[moveto_rows], "orientto": full.sequence_length[~moveto_rows]}

fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
plots.plot_length_histogram(axes[0], lengths["moveto"], 70, "moveto", accepted=(55, 85))
plots.plot_length_histogram(axes[1], lengths["orientto"], 20, "orientto", accepted=(15, 28))
plt.tight_layout()
for kind, l in lengths.items():
    print(f"{kind:8s}: {len(l)} sequences, mean {l.mean():.1f} steps, median {np.median(l):.0f}")
assert 55 <= lengths["moveto"].mean() <= 85 and 15 <= lengths["orientto"].mean() <= 28
"""),
("md", r"""
## Why the dummy is kept off the path

If the dummy may stand anywhere, the teacher, which only looks at the target, sometimes drives straight into it. The network would then learn that bumping into objects is part of moving to them. The kit rejects scenes whose dummy lies within 40 cm of the straight line from the robot to the target. The clearance between the robot and the dummy over the moveto sequences:
"""),
("code", r"""
moveto = [i for i in ALL_INTERACTIONS if i.is_moveto]
clear = {}
for corridor in (0.0, 40.0):
    settings = EpisodeSettings(calibration=Calibration(corridor=corridor))
    clear[corridor] = dummy_clearance(moveto, settings, DataConfig(target_only=0, per_dummy_colour=10), seed=0, jobs=JOBS)
    g = clear[corridor]
    print(f"corridor {corridor:4.0f} cm: {len(g)} sequences, {100 * (g < 1).mean():4.1f}% come within 1 cm of the dummy, 5th percentile of clearance {np.percentile(g, 5):5.1f} cm")
assert (clear[40.0] >= 1).all() and (clear[0.0] < 1).any()
"""),
("md", r"""
## The imitation test, and chance

An imitation counts as a success when the robot keeps the interaction's condition for 100 consecutive steps within 250 steps: for moveto, its centre within 40 cm of the target's without touching it; for orientto, the target within ±6° of the asked bearing $\varphi$. Each interaction is tried in 280 fresh scenes.

The teacher itself, run as a policy, must pass nearly always, or the test would be unfair to the network. A robot that never moves gives the chance level: it can not pass moveto (targets start at least 50 cm away), but it passes orientto whenever the target happens to start at the asked bearing.
"""),
("code", r"""
teacher_table = imitation_test(teacher_policy_for, seed=0, jobs=JOBS)
chance_table = imitation_test(still_policy_for, seed=0, jobs=JOBS)

fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
plots.plot_success_table(axes[0], teacher_table.success, title="teacher as the policy (%)")
plots.plot_success_table(axes[1], chance_table.success, title="a robot that never moves: chance (%)")
plt.tight_layout()
print(f"teacher: lowest cell {100 * teacher_table.success.min():.1f}%")
print(f"chance:  moveto {100 * chance_table.success[0].mean():.1f}%, orientto {100 * chance_table.success[1:].mean():.1f}% on average")
assert teacher_table.success.min() >= 0.99
assert chance_table.success[0].max() == 0 and chance_table.success[1:].mean() < 0.2
"""),
("md", r"""
## Summary

- The world is a pymunk arena per episode; many arenas are stepped together, and an arena's trajectory does not depend on how many others run beside it.
- The retina reports coverage and dominant colour in nine strips; nearer objects fill more and hide what is behind them.
- The teacher follows equations (1)-(6) exactly. With the calibrated wheel separation and placement area, its mean episodes last about 79 (moveto) and 19 (orientto) steps, against the paper's "about 70" and "about 20".
- The teacher passes its own imitation test in every scene; standing still passes about one orientto scene in ten and no moveto scene. Every success table in this book should be read against that floor.

Next: the network that learns from these sequences.
"""),
]
build(str(BOOK / "01_world_and_teacher.ipynb"), cells)
execute(str(BOOK / "01_world_and_teacher.ipynb"))
