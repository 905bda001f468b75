"""Benchmark: how long each widget of chapters 12 and 14 takes to answer a change of its controls.

    python benchmarks/bench_widgets.py [--json PATH] [--repeat 1] [--baseline /work/orig]

A redraw is what a slider or menu change does in JupyterLab: a new PB vector (or scene) ->
the closed-loop episode(s) -> the figure -> PNG bytes in the widget's Image. The script builds
every widget of `snnpb.book.widgets` (the PB explorer, the concept blender and the scene editor
of chapter 12 on the shipped Block 4 network and its recognised vectors; the concept composer
of chapter 14 on the same network with its trained vectors) with no kernel and no browser (the
controls' values are set from Python, which runs the same observers a slider does) and times a
fixed list of changes, each to a value not shown before (no cached answer): menu choices,
slider moves, a new scene. The first figure of each widget is drawn before the clock starts, as
in a chapter, where it is drawn when the cell runs. It prints each widget's median and the
worst of them, the figure the target is for.

--baseline DIR runs the same list, in a subprocess, with the package found in DIR (e.g. a
worktree of an older commit: `PYTHONPATH=DIR`), and reports both medians from the same run.
Give the machine's load with the numbers (`os.getloadavg`, in the JSON). On a shared machine the
CPU time per change (per widget, printed too) is what the wall time would be with the cores free.

Target: every widget's median redraw <= 0.25 s on an idle 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

TARGET_S = 0.25


WIDGETS = ("explorer", "blender", "editor", "composer")


def changes(ex, bl, ed, co):
    """[(widget name, what changes, a function that makes the change)], the fixed list."""

    def slider(k, frac):
        s = ex.sliders[k]
        return lambda: setattr(s, "value", s.value + frac * (s.max - s.min))

    return [
        ("explorer", "concept orientto-cyan+0", lambda: setattr(ex.concept, "value", "orientto-cyan+0")),
        ("explorer", "PC1 +0.10 of its range", slider(0, 0.10)),
        ("explorer", "PC2 -0.08 of its range", slider(1, -0.08)),
        ("explorer", "concept moveto-blue", lambda: setattr(ex.concept, "value", "moveto-blue")),
        ("explorer", "PC3 +0.12 of its range", slider(2, 0.12)),
        ("explorer", "concept orientto-green+18", lambda: setattr(ex.concept, "value", "orientto-green+18")),
        ("explorer", "scene cyan left, green right", lambda: setattr(ex.scene, "value", "cyan left, green right")),
        ("explorer", "PC1 -0.06 of its range", slider(0, -0.06)),
        ("blender", "w 0.25", lambda: setattr(bl.w, "value", 0.25)),
        ("blender", "w 0.65", lambda: setattr(bl.w, "value", 0.65)),
        ("blender", "w 0.35", lambda: setattr(bl.w, "value", 0.35)),
        ("blender", "w 0.85", lambda: setattr(bl.w, "value", 0.85)),
        ("blender", "to moveto-green", lambda: setattr(bl.b, "value", "moveto-green")),
        ("blender", "w 0.15", lambda: setattr(bl.w, "value", 0.15)),
        ("editor", "target x 80", lambda: setattr(ed.target_x, "value", 80.0)),
        ("editor", "target y 12", lambda: setattr(ed.target_y, "value", 12.0)),
        ("editor", "dummy x 52", lambda: setattr(ed.dummy_x, "value", 52.0)),
        ("editor", "interaction orientto+18", lambda: setattr(ed.kind, "value", "orientto+18")),
        ("editor", "target colour yellow", lambda: setattr(ed.target_colour, "value", "yellow")),
        ("editor", "dummy y -50", lambda: setattr(ed.dummy_y, "value", -50.0)),
        ("composer", "weight 1.5", lambda: setattr(co.weight, "value", 1.5)),
        ("composer", "weight 2.0", lambda: setattr(co.weight, "value", 2.0)),
        ("composer", "+ u(moveto-yellow)", lambda: setattr(co.plus, "value", "moveto-yellow")),
        ("composer", "base orientto-green+0", lambda: setattr(co.base, "value", "orientto-green+0")),
        ("composer", "weight 0.5", lambda: setattr(co.weight, "value", 0.5)),
        ("composer", "compare moveto-green", lambda: setattr(co.compare, "value", "moveto-green")),
        ("composer", "- u(moveto-blue)", lambda: setattr(co.minus, "value", "moveto-blue")),
        ("composer", "scene cyan left, green right", lambda: setattr(co.scene, "value", "cyan left, green right")),
    ]


def measure(repeat: int) -> dict:
    import snnpb
    from snnpb import arithmetic
    from snnpb.analysis.network import AnalysedNetwork
    from snnpb.book import concept_views as V
    from snnpb.book import widgets as W
    from snnpb.reproduction import PRETRAINED

    space = V.ConceptSpace.load()
    model4, concepts4, _ = arithmetic.trained_concepts(PRETRAINED / "block4-hue-linear-seed0.pt")  # as chapter 14
    net4 = AnalysedNetwork(
        model=model4, concepts=concepts4, block="4", name="block4-hue-linear-seed0 (trained vectors)"
    )
    rows = []
    for _ in range(repeat):
        ex = W.PBExplorer(space, concept="moveto-green", scene="green left, cyan right")
        bl = W.ConceptBlender(space, a="orientto-cyan+0", b="orientto-green+0", w=0.5, scene="green left, cyan right")
        ed = W.SceneEditor(
            space,
            kind="moveto",
            target_colour="green",
            target_xy=(70.0, 30.0),
            dummy_colour="cyan",
            dummy_xy=(65.0, -35.0),
        )
        co = W.Composer(
            net4,
            concepts4,
            base="orientto-cyan+0",
            plus="moveto-green",
            minus="moveto-cyan",
            compare="orientto-green+0",
            scene="green left, cyan right",
        )
        widgets = {"explorer": ex, "blender": bl, "editor": ed, "composer": co.view}
        for name, what, change in changes(ex, bl, ed, co):
            w = widgets[name]
            before, image = w.renders, w.image.value
            t0, c0 = time.perf_counter(), time.process_time()
            change()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if w.renders != before + 1 or w.image.value == image:
                raise RuntimeError(f"{name}: '{what}' did not redraw the figure once ({w.message.value})")
            rows.append({"widget": name, "change": what, "wall_s": round(wall, 4), "cpu_s": round(cpu, 4)})
    walls = [r["wall_s"] for r in rows]
    per_widget = {n: round(statistics.median(r["wall_s"] for r in rows if r["widget"] == n), 4) for n in WIDGETS}
    # CPU time of this process per change: what the wall time would be on an idle machine (a busy
    # one adds the time spent waiting for a core), so a shared machine's result can be read too
    per_widget_cpu = {n: round(statistics.median(r["cpu_s"] for r in rows if r["widget"] == n), 4) for n in WIDGETS}
    return {
        "median_redraw_s": round(statistics.median(walls), 4),
        "worst_widget_median_s": max(per_widget.values()),
        "median_cpu_s": round(statistics.median(r["cpu_s"] for r in rows), 4),
        "max_redraw_s": round(max(walls), 4),
        "per_widget_median_s": per_widget,
        "per_widget_cpu_median_s": per_widget_cpu,
        "changes": rows,
        "package": os.path.dirname(snnpb.__file__),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", help="write the results here")
    p.add_argument("--repeat", type=int, default=1, help="times through the list of changes (fresh widgets each)")
    p.add_argument("--baseline", metavar="DIR", help="also time the package found in DIR (PYTHONPATH=DIR), same run")
    p.add_argument("--_raw", action="store_true", help=argparse.SUPPRESS)  # a baseline subprocess: JSON to stdout
    args = p.parse_args(argv)
    result = measure(args.repeat)
    if args._raw:
        print(json.dumps(result))
        return 0
    result.update(target_s=TARGET_S, cores=os.cpu_count(), python=platform.python_version())
    if args.baseline:
        env = {**os.environ, "PYTHONPATH": os.path.abspath(args.baseline)}
        out = subprocess.run(
            [sys.executable, os.path.abspath(__file__), "--_raw", "--repeat", str(args.repeat)],
            env=env,
            cwd=os.path.abspath(args.baseline),
            capture_output=True,
            text=True,
            check=True,
        )
        base = json.loads(out.stdout.strip().splitlines()[-1])
        result["baseline"] = {
            k: base.get(k)
            for k in (
                "median_redraw_s",
                "worst_widget_median_s",
                "median_cpu_s",
                "max_redraw_s",
                "per_widget_median_s",
                "package",
            )
        }
    result["load_average"] = [round(x, 2) for x in os.getloadavg()]  # after the runs: 1, 5, 15 min
    per = ", ".join(f"{n} {v:.3f} s" for n, v in result["per_widget_median_s"].items())
    cpu = ", ".join(f"{n} {v:.3f} s" for n, v in result["per_widget_cpu_median_s"].items())
    line = (
        f"median redraw per widget: {per}; worst widget median {result['worst_widget_median_s']:.3f} s "
        f"(all changes: median {result['median_redraw_s']:.3f} s, CPU {result['median_cpu_s']:.3f} s); "
        f"CPU per widget (the wall time on an idle machine): {cpu}"
    )
    if "baseline" in result:
        line += (
            f"; baseline {result['baseline']['median_redraw_s']:.3f} s (CPU {result['baseline']['median_cpu_s']:.3f} s)"
        )
    print(
        line
        + f"; load {result['load_average']} on {result['cores']} cores; target: worst widget median <= {TARGET_S} s"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
