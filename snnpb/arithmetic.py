"""Concept arithmetic: the concept vector of an untrained interaction built from trained ones.

If the sNNPB's concept space is compositional (Sugita, Tani & Butz 2011, Figs. 12-13: a type
axis, an offset continuum, a hue ring), the difference between two interactions that differ
only in their target colour should not depend on the rest of the interaction. Then the vector of
an interaction never trained can be written down without recognition, as a parallelogram:

    u(role-tau)  ~  u(role-sigma) + u(X-tau) - u(X-sigma)

where "role" is the type and offset of the target (moveto, or orientto with an offset phi), sigma
another colour, and X another role ("carrier") in which both colours were trained. In Block 3
the only parallelogram for moveto-green is

    u(moveto-green) ~ u(moveto-blue) + u(orientto-green+0) - u(orientto-blue+0),

in Block 4 an untrained orientto-tau-phi has several: the offset step phi' -> phi of a colour
sigma carried over to tau (X = orientto at phi'), or the colour step sigma -> tau read off the
moveto vectors (X = moveto). `synthesise` averages every parallelogram the trained set allows
(or those of one kind of carrier). The vectors are the *trained* concept vectors u_i of the
checkpoint (learned with W by Algorithm 1), not recognised ones: no example of the untrained
interaction is used. `arithmetic_test` then runs the imitation test (book/choices.md, Imitation test) with them, on the
same test scenes as the network's recognised evaluation (same test seed), so the two compare
scene by scene. All of this is the kit's own test; the paper does not do it.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .interactions import ALL_INTERACTIONS, COLOURS, Interaction, as_interaction, trained_mask
from .paper import TEST_SCENES

CARRIERS = ("any", "moveto", "orientto")  # which roles X may carry a colour step (see synthesise)
ARITHMETIC = "arithmetic"  # subfolder of the shipped results


def _role(it: Interaction):
    return (it.kind, it.offset_deg)


def _label(role, colour: str) -> str:
    kind, offset = role
    return f"moveto-{colour}" if kind == "moveto" else f"orientto-{colour}{offset:+d}"


@dataclass(frozen=True)
class Parallelogram:
    """u(target) ~ u(base) + u(plus) - u(minus): base = role-sigma, plus = X-tau, minus = X-sigma."""

    target: str
    base: str
    plus: str
    minus: str

    def vector(self, concepts: dict, step_scale: float = 1.0) -> np.ndarray:
        """u(base) + step_scale * (u(plus) - u(minus)); step_scale 1 is the parallelogram."""
        step = np.asarray(concepts[self.plus], float) - np.asarray(concepts[self.minus], float)
        return np.asarray(concepts[self.base], float) + step_scale * step

    def __str__(self) -> str:
        return f"u({self.base}) + u({self.plus}) - u({self.minus})"


def parallelograms(target, trained, carriers: str = "any") -> list[Parallelogram]:
    """Every parallelogram for `target` whose three corners are in `trained` (labels).

    carriers: 'any'; 'moveto' (the colour step read off moveto vectors); 'orientto' (off another
    offset: an offset step carried across colours)."""
    if carriers not in CARRIERS:
        raise ValueError(f"carriers must be one of {', '.join(CARRIERS)}, got {carriers!r}")
    t = as_interaction(target)
    have = {as_interaction(x).label for x in trained}
    roles = sorted({_role(as_interaction(x)) for x in have}, key=lambda r: (r[0], -999 if r[1] is None else r[1]))
    out = []
    for sigma in COLOURS:
        if sigma == t.colour or _label(_role(t), sigma) not in have:
            continue
        for x in roles:
            if x == _role(t) or (carriers != "any" and x[0] != carriers):
                continue
            plus, minus = _label(x, t.colour), _label(x, sigma)
            if plus in have and minus in have:
                out.append(Parallelogram(t.label, _label(_role(t), sigma), plus, minus))
    return out


def synthesise(target, concepts: dict, trained=None, carriers: str = "any", step_scale: float = 1.0):
    """(u, terms): the mean of every parallelogram for `target` over the trained concepts
    (`concepts`: label -> (N_PB,) vector; `trained`: labels allowed as corners, default all keys).
    u is None when no parallelogram exists. step_scale multiplies each colour step (1: the
    parallelogram; book/14 uses 2 for moveto carriers, whose colour steps are half as long)."""
    terms = parallelograms(target, list(concepts) if trained is None else trained, carriers)
    if not terms:
        return None, []
    return np.mean([p.vector(concepts, step_scale) for p in terms], axis=0), terms


def trained_concepts(checkpoint) -> tuple:
    """(net, {label: u_i}) of a checkpoint: W and the trained concept vectors (rows of U)."""
    from .checkpoint import load_checkpoint

    net, u, meta, _ = load_checkpoint(checkpoint)
    return net, {lab: u[k].numpy().astype(np.float64) for k, lab in enumerate(meta["interactions"])}, meta


def synthesised_vectors(concepts: dict, block, carriers: str = "any", step_scale: float = 1.0):
    """(vectors (36, N_PB) canonical order, tested labels, terms per label): every untrained
    interaction of the block with at least one parallelogram gets its synthesised vector;
    trained rows hold the trained vectors, the rest NaN."""
    mask = trained_mask(block)
    n_pb = len(next(iter(concepts.values())))
    vectors = np.full((36, n_pb), np.nan)
    terms = {}
    for it in ALL_INTERACTIONS:
        if mask[it.row, it.column]:
            vectors[it.index] = concepts[it.label]
            continue
        u, t = synthesise(it, concepts, carriers=carriers, step_scale=step_scale)
        if u is not None:
            vectors[it.index], terms[it.label] = u, t
    return vectors, list(terms), terms


def _suffix(carriers: str, step_scale: float) -> str:
    return ("" if carriers == "any" else f"-{carriers}") + ("" if step_scale == 1.0 else f"-x{step_scale:g}")


def arithmetic_test(
    checkpoint,
    scenes: int = TEST_SCENES,
    seed: int | None = None,
    carriers: str = "any",
    jobs: int = 1,
    step_scale: float = 1.0,
) -> dict:
    """Imitation test (book/choices.md, Imitation test) of the untrained interactions of a network's block with
    synthesised concept vectors. Returns a JSON-ready dict (cells, terms, vectors)."""
    import torch

    from .checkpoint import checkpoint_sha256
    from .imitation import ImitationConfig, imitation_test, network_policy_for

    net, concepts, meta = trained_concepts(checkpoint)
    seed = int(meta["seed"]) if seed is None else seed
    vectors, tested, terms = synthesised_vectors(concepts, meta["block"], carriers, step_scale)
    table = imitation_test(
        network_policy_for(net, torch.as_tensor(np.nan_to_num(vectors), dtype=torch.float32)),
        ImitationConfig(scenes=scenes),
        seed=seed,
        interactions=tested,
        jobs=jobs,
    )
    return {
        "cells": {lab: {"success": round(table.cell(lab), 4), "terms": [str(p) for p in terms[lab]]} for lab in tested},
        "synthesised_vectors": {
            lab: [round(float(x), 6) for x in vectors[as_interaction(lab).index]] for lab in tested
        },
        "block": str(meta["block"]),
        "setup": meta["setup"],
        "model": meta.get("model", "snnpb"),
        "train_seed": int(meta["seed"]),
        "seed": seed,
        "scenes": scenes,
        "carriers": carriers,
        "step_scale": step_scale,
        "checkpoint_sha256": checkpoint_sha256(Path(checkpoint).read_bytes()),
    }


def _check_arithmetic(payload: dict, path) -> None:
    if not isinstance(payload.get("cells"), dict):
        raise ValueError(f"{path}: no cells")


def run_arithmetic(
    blocks=("3", "4"),
    setup: str = "hue-linear",
    seeds=(0, 1, 2),
    folder=None,
    scenes: int = TEST_SCENES,
    carriers: str = "any",
    model: str = "snnpb",
    jobs: int = 2,
    step_scale: float = 1.0,
) -> list[str]:
    """arithmetic_test for each shipped network; writes <folder>/arithmetic/<name>.json (atomic;
    resumable: a finished file made with these settings from the network there now is kept, see
    `validate.finished`). Returns one line per network run."""
    from .atomic import write_json
    from .results import PRETRAINED, network_name
    from .validate import finished

    folder = Path(folder or PRETRAINED)
    out = folder / ARITHMETIC
    out.mkdir(parents=True, exist_ok=True)
    lines = []
    for b in blocks:
        for k in seeds:
            name = network_name(b, setup, k, model)
            path = out / f"{name}{_suffix(carriers, step_scale)}.json"
            settings = {"scenes": scenes, "carriers": carriers, "step_scale": step_scale, "seed": k}
            ckpt = folder / f"{name}.pt"
            if not ckpt.exists() or finished(path, settings, _check_arithmetic, checkpoint=ckpt, again="testing again"):
                continue
            t0 = time.perf_counter()
            payload = arithmetic_test(ckpt, scenes=scenes, carriers=carriers, jobs=jobs, step_scale=step_scale)
            payload["network"] = name
            payload["command"] = (
                f"snnpb.arithmetic.run_arithmetic(blocks=({b!r},), seeds=({k},), carriers={carriers!r}, step_scale={step_scale!r})"
            )
            write_json(path, payload)
            lines.append(f"{path.name}: {len(payload['cells'])} cells in {time.perf_counter() - t0:.0f} s")
    return lines


def load_arithmetic(
    block,
    setup: str = "hue-linear",
    folder=None,
    carriers: str = "any",
    model: str = "snnpb",
    seeds=(0, 1, 2),
    step_scale: float = 1.0,
) -> dict:
    """{seed: (6, 6) success with synthesised vectors}, NaN where a cell was not tested."""
    from .results import PRETRAINED, network_name

    out = {}
    for k in seeds:
        path = (
            Path(folder or PRETRAINED)
            / ARITHMETIC
            / f"{network_name(block, setup, k, model)}{_suffix(carriers, step_scale)}.json"
        )
        if not path.exists():
            continue
        payload = json.loads(path.read_text())
        table = np.full((6, 6), np.nan)
        for lab, cell in payload["cells"].items():
            it = as_interaction(lab)
            table[it.row, it.column] = cell["success"]
        out[k] = table
    return out


def compare_with_recognition(
    block, carriers: str = "any", setup: str = "hue-linear", folder=None, seeds=(0, 1, 2), step_scale: float = 1.0
) -> dict:
    """The untrained cells a block's synthesis covers, three ways, per network: synthesised
    vectors, recognised vectors (the shipped evaluation, same test scenes) and the still robot.
    Returns {"mask": (6, 6), "synthesised"/"recognised": intervals.GroupSummary, "chance": float,
    "paired": (mean, lo, hi) of synthesised minus recognised over networks}."""
    from . import intervals
    from .results import PRETRAINED, chance_mean, load_chance, load_results

    synth = load_arithmetic(block, setup, folder, carriers, seeds=seeds, step_scale=step_scale)
    if not synth:
        raise FileNotFoundError(
            f"no arithmetic results for Block {block} ({carriers}); run snnpb.arithmetic.run_arithmetic"
        )
    ks = sorted(synth)
    s_tab = np.stack([synth[k] for k in ks])  # (n, 6, 6), NaN where not tested
    r_all = load_results(folder or PRETRAINED, seeds=ks)[(str(block), setup)]
    r_tab = np.stack([r_all[k] for k in ks])
    mask = ~np.isnan(s_tab[0])
    s_sum, r_sum = intervals.summarise_group(np.nan_to_num(s_tab), mask), intervals.summarise_group(r_tab, mask)
    paired = intervals.t_interval(s_sum.per_network - r_sum.per_network)
    floor = chance_mean(load_chance(folder or PRETRAINED, seeds=ks))
    return {
        "mask": mask,
        "synthesised": s_sum,
        "recognised": r_sum,
        "chance": float(floor[mask].mean()),
        "paired": tuple(float(x) for x in paired),
        "tables": s_tab,
        "recognised_tables": r_tab,
    }


def colour_step_agreement(concepts: dict, trained=None) -> dict:
    """How parallel the colour steps are: for every pair of colours (sigma, tau) and every two
    roles X, Y in which both colours are trained, the cosine between u(X-tau) - u(X-sigma) and
    u(Y-tau) - u(Y-sigma). Returned per kind of role pair: 'orientto/orientto' (two offsets) and
    'moveto/orientto', with the length ratio |step X| / |step Y| (X the moveto role where there is
    one). A compositional space has cosines and ratios near 1 for both."""
    have = set(concepts if trained is None else trained)
    roles = sorted({_role(as_interaction(x)) for x in have}, key=lambda r: (r[0], -999 if r[1] is None else r[1]))
    out = {"orientto/orientto": [], "moveto/orientto": []}
    ratio = {"orientto/orientto": [], "moveto/orientto": []}
    for i, sigma in enumerate(COLOURS):
        for tau in COLOURS[i + 1 :]:
            steps = {
                x: np.asarray(concepts[_label(x, tau)]) - np.asarray(concepts[_label(x, sigma)])
                for x in roles
                if _label(x, tau) in have and _label(x, sigma) in have
            }
            keys = list(steps)
            for a in range(len(keys)):
                for b in range(a + 1, len(keys)):
                    va, vb = steps[keys[a]], steps[keys[b]]
                    kind = "orientto/orientto" if keys[a][0] == keys[b][0] == "orientto" else "moveto/orientto"
                    out[kind].append(float(va @ vb / (np.linalg.norm(va) * np.linalg.norm(vb))))
                    ratio[kind].append(float(np.linalg.norm(va) / np.linalg.norm(vb)))
    return {k: (np.array(v), np.array(ratio[k])) for k, v in out.items()}


# ---------------------------------------------------------------------------------------------
# Composing a vector by hand (book/14; the figure and widget that show the robot driven by it:
# snnpb.book.concept_views.composition_figure, snnpb.book.widgets.Composer)


def compose(
    concepts: dict, base: str, plus: str | None = None, minus: str | None = None, weight: float = 1.0
) -> np.ndarray:
    """u(base) + weight * (u(plus) - u(minus)): a parallelogram, or a walk part of the way along it."""
    u = np.asarray(concepts[base], float).copy()
    if plus and minus:
        u += weight * (np.asarray(concepts[plus], float) - np.asarray(concepts[minus], float))
    return u
