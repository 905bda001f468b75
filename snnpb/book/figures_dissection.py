"""Figures of the network dissection (Figs. 9-20, chapters 8-11): behaviour maps, the concept
space (PCA), sC fits and VR-node codes. Each takes the data an `snnpb.analysis` function returned
and draws into the Axes it is given.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .figures_world import label_colour

OFFSET_MARKERS = {-30: "v", -18: "<", 0: "o", 18: ">", 30: "^", None: "s"}  # orientto offsets; None = moveto


def plot_behaviour_map(
    ax, bm, wheel: int = 1, extrapolation=None, title: str | None = None, legend_ncol: int = 1, legend_loc: str = "best"
):
    """Fig. 9: wheel speed against direction, one line per distance; network solid, teacher dashed.
    bm: analysis.BehaviourMap; wheel 1 = vR; extrapolation: (directions_deg, v) drawn dotted."""
    cmap = plt.get_cmap("viridis")
    n = len(bm.distances)
    for k, r in enumerate(bm.distances):
        col = cmap(k / max(n - 1, 1))
        ax.plot(bm.directions_deg, bm.network[:, k, wheel], color=col, lw=1.8, label=f"{r:.0f} cm")
        ax.plot(bm.directions_deg, bm.teacher[:, k, wheel], color=col, lw=1, ls="--")
    if extrapolation is not None:
        ax.plot(*extrapolation, color="crimson", ls=":", lw=2, label="extrapolation (r = 35)")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.axvline(0, color="0.6", lw=0.5)
    ax.set_xlabel("target direction [deg] (+ = left)")
    ax.set_ylabel("vR [cm/step]" if wheel == 1 else "vL [cm/step]")
    ax.set_title(bm.label if title is None else title)
    ax.legend(fontsize=9, title="solid: network, dashed: teacher", title_fontsize=9, ncol=legend_ncol, loc=legend_loc)
    return ax


def plot_hue_direction_map(
    ax, speeds, hues_deg, directions_deg, title: str = "", wheel: int = 1, target_hue=None, vmax: float = 0.6
):
    """Fig. 10: wheel speed (colour) over object hue (x) and direction (y). speeds (n_hue, n_dir, 2)."""
    im = ax.imshow(
        speeds[..., wheel].T,
        origin="lower",
        aspect="auto",
        cmap="RdBu_r",
        vmin=-vmax,
        vmax=vmax,
        extent=[hues_deg[0], hues_deg[-1], directions_deg[0], directions_deg[-1]],
    )
    if target_hue is not None:
        ax.axvline(target_hue, color="k", ls="--", lw=1)
    ax.set_xlabel("object hue [deg]")
    ax.set_ylabel("object direction [deg]")
    ax.set_title(title)
    return im


def plot_offset_maps(ax, maps: dict, directions_deg, trained=(), wheel: int = 1):
    """Fig. 11: vR against direction for each offset; network solid, Eq. (5) dashed; untrained offsets thin."""
    cmap = plt.get_cmap("coolwarm")
    for k, (off, (net_v, teach_v)) in enumerate(sorted(maps.items())):
        col = cmap(k / max(len(maps) - 1, 1))
        ax.plot(
            directions_deg,
            net_v[:, wheel],
            color=col,
            lw=2 if off in trained else 1.2,
            label=f"{off:+d}" + (" (trained)" if off in trained else ""),
        )
        ax.plot(directions_deg, teach_v[:, wheel], color=col, lw=1, ls="--")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlabel("target direction [deg]")
    ax.set_ylabel("vR [cm/step]")
    ax.legend(fontsize=9, title="offset [deg]", title_fontsize=9)
    return ax


def plot_concept_pca(ax, scores, labels, dims=(0, 1), annotate: bool = False, title: str = ""):
    """Figs. 12-13: concept vectors on two principal axes; colour = target, marker = offset (square = moveto)."""
    from ..interactions import as_interaction

    for lab, s in zip(labels, scores):
        it = as_interaction(lab)
        ax.scatter(
            s[dims[0]],
            s[dims[1]],
            color=label_colour(lab),
            marker=OFFSET_MARKERS[it.offset_deg],
            edgecolor="k",
            linewidth=0.5,
            s=55,
            zorder=3,
        )
        if annotate:
            ax.annotate(
                lab.replace("orientto-", "").replace("moveto-", "m-"),
                (s[dims[0]], s[dims[1]]),
                fontsize=9,
                xytext=(3, 3),
                textcoords="offset points",
            )
    ax.set_xlabel(f"PC{dims[0] + 1}")
    ax.set_ylabel(f"PC{dims[1] + 1}")
    ax.set_title(title)
    return ax


def concept_pca_legend(ax, with_moveto: bool = True):
    """Marker legend for plot_concept_pca."""
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], marker=m, ls="", color="0.5", markeredgecolor="k", label=("moveto" if o is None else f"{o:+d}"))
        for o, m in OFFSET_MARKERS.items()
        if with_moveto or o is not None
    ]
    ax.legend(handles=handles, fontsize=9, title="offset", title_fontsize=9, loc="best")


def plot_explained_variance(ax, ratios: dict):
    """Explained-variance ratio per component, one bar group per set {name: ratios}."""
    width = 0.8 / len(ratios)
    for k, (name, r) in enumerate(ratios.items()):
        x = np.arange(1, len(r) + 1) + (k - (len(ratios) - 1) / 2) * width
        ax.bar(x, r, width=width, label=name)
    ax.set_xlabel("principal component")
    ax.set_ylabel("explained variance ratio")
    ax.legend(fontsize=9)
    return ax


def plot_sc_parameters(axes, fits, roles=None, wheel: int = 1):
    """Fig. 14: amplitude a, phase b [deg] and offset c of every VR node (bias unit left out) for the
    five orientto offsets and moveto; moveto's c is drawn for both wheels. axes: three Axes."""
    from ..analysis.weights import GROUPS

    n_vr = fits.a.shape[-1] - 1
    nodes = np.arange(n_vr)
    cmap = plt.get_cmap("coolwarm")
    for g, name in enumerate(GROUPS):
        col = "k" if name == "moveto" else cmap(g / 4)
        kw = dict(color=col, marker="o" if name != "moveto" else "s", ms=4, lw=1, label=name)
        axes[0].plot(nodes, fits.a[g, wheel, 1:], **kw)
        axes[1].plot(nodes, np.degrees(fits.b[g, wheel, 1:]), **kw)
        axes[2].plot(nodes, fits.c[g, wheel, 1:], **kw)
    axes[2].plot(
        nodes, fits.c[-1, 1 - wheel, 1:], color="k", marker="s", ms=4, lw=1, ls=":", label="moveto, other wheel"
    )
    for ax, name in zip(axes, ("amplitude a", "phase b [deg]", "function offset c")):
        ax.set_ylabel(name)
        ax.set_xticks(nodes)
        ax.axhline(0, color="0.7", lw=0.5)
    axes[-1].set_xlabel("VR node")
    if roles is not None:
        for k in roles.target:
            for ax in axes[:2]:
                ax.axvspan(k - 0.4, k + 0.4, color="gold", alpha=0.25, lw=0)
        for k in roles.offset:
            axes[2].axvspan(k - 0.4, k + 0.4, color="lightgreen", alpha=0.35, lw=0)
        labels = [f"{k}\n{'m' if k in roles.moveto else ''}" for k in nodes]
        axes[-1].set_xticklabels(labels)
    axes[0].legend(fontsize=9, ncol=3)
    return axes


def plot_sc_over_hue(ax, fits, node: int, wheel: int = 1):
    """Fig. 15(a): sC_{wheel, node} over the six target hues, with the fitted sinusoids."""
    from ..analysis.weights import GROUPS, sinusoid

    j = node + 1  # column 0 is the bias unit
    psi = np.linspace(0, 360, 181)
    cmap = plt.get_cmap("coolwarm")
    order = np.argsort(fits.hues_deg)
    for g, name in enumerate(GROUPS):
        col = "k" if name == "moveto" else cmap(g / 4)
        ax.scatter(fits.hues_deg[order], fits.sc[g, order, wheel, j], color=col, s=14, zorder=3)
        ax.plot(
            psi,
            sinusoid(np.radians(psi), fits.a[g, wheel, j], fits.b[g, wheel, j], fits.c[g, wheel, j]),
            color=col,
            lw=1,
            label=f"{name} (R {fits.r[g, wheel, j]:.2f})",
        )
    ax.set_xlabel("target hue [deg]")
    ax.set_ylabel(f"sC[{'R' if wheel == 1 else 'L'}, node {node}]")
    ax.set_title(f"VR node {node}")
    ax.legend(fontsize=9, loc="center left", bbox_to_anchor=(1.01, 0.5))  # beside the panel
    return ax


def plot_offset_lines(ax, fits, nodes, wheel: int = 1):
    """Fig. 16(a): the fitted function offset c against phi, with the line c = A phi + B."""
    from ..interactions import OFFSETS_DEG

    phi = np.array(OFFSETS_DEG, float)
    for k in nodes:
        line = ax.plot(phi, fits.c[: len(phi), wheel, k + 1], "o", ms=5)[0]
        ax.plot(
            phi,
            fits.A[wheel, k + 1] * phi + fits.B[wheel, k + 1],
            color=line.get_color(),
            label=f"node {k}: A = {fits.A[wheel, k + 1]:+.4f}/deg",
        )
    ax.set_xlabel("offset phi [deg]")
    ax.set_ylabel("function offset c")
    ax.legend(fontsize=9, loc="center left", bbox_to_anchor=(1.01, 0.5))  # beside the panel
    return ax


def plot_vr_hue_direction(axes, activity, hues_deg, directions_deg, nodes=None):
    """Fig. 20: VR activity (colour, -1..1) over hue (x) and direction (y), one panel per node.
    activity (n_hue, n_dir, N_VR); axes: a flat sequence of Axes, one per node."""
    nodes = range(activity.shape[-1]) if nodes is None else nodes
    im = None
    for ax, k in zip(axes, nodes):
        im = ax.imshow(
            activity[..., k].T,
            origin="lower",
            aspect="auto",
            cmap="RdBu_r",
            vmin=-1,
            vmax=1,
            extent=[hues_deg[0], hues_deg[-1], directions_deg[0], directions_deg[-1]],
        )
        ax.set_title(f"VR node {k}", fontsize=10)
        ax.tick_params(labelsize=9)
    return im


def plot_distance_profiles(ax, coding, nodes, hue_index=None):
    """Figs. 17-18: VR activity against distance (object ahead); thick: mean over directions and hues,
    thin: each hue straight ahead. coding: analysis.DistanceCoding."""
    mid = coding.profiles.shape[1] // 2  # the middle direction (0 deg for the default directions)
    for k in nodes:
        line = ax.plot(
            coding.distances, coding.mean_profile[:, k], lw=2.2, label=f"node {k} (share {coding.share[k]:.2f})"
        )[0]
        hues = range(coding.profiles.shape[2]) if hue_index is None else [hue_index]
        for h in hues:
            ax.plot(coding.distances, coding.profiles[:, mid, h, k], color=line.get_color(), lw=0.5, alpha=0.6)
    ax.axvline(35, color="0.5", ls=":", lw=1)
    ax.set_xlabel("object distance [cm]")
    ax.set_ylabel("VR activity")
    ax.legend(fontsize=9)
    return ax
