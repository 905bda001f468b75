"""Dissecting trained networks: behaviour maps, concept space, sC fits and VR codes (book/choices.md, Analyses).

Sugita, Tani & Butz (2011), "Generalized Behavioral Patterns" (Figs. 9-11) and "Network Structure
Analysis" (Figs. 12-20). Every function here returns data (numpy arrays, dataclasses); the figures
are drawn by `snnpb.book` (figures_dissection) and the book chapters 08-11.

    behaviour   one object at (distance, direction, hue) -> wheel speeds, network and teacher
    concepts    PCA of the recognised concept vectors; how compositional they are
    weights     sC_ij over the six target hues fitted with a sin(psi - b) + c; c = A phi + B
    vr_codes    VR node activity against object distance, direction and hue
"""

from .behaviour import (
    DIRECTIONS_DEG,
    HUES_40_DEG,
    BehaviourMap,
    behaviour_map,
    hue_direction_map,
    hue_gap_deg,
    moveto_extrapolation,
    offset_direction_maps,
    one_object_vi,
    settling_direction,
    slope_peak_hue,
    teacher_map,
    turning_slopes,
)
from .concepts import (
    Compositionality,
    ConceptPCA,
    categorical_design,
    colour_centroids,
    compositionality,
    design_matrix,
    hue_order_correlation,
    linear_r2,
    offset_step_parallelism,
    pca,
)
from .network import AnalysedNetwork, load_network, pretrained_path
from .vr_codes import (
    DistanceCoding,
    DistanceThresholds,
    classify_distance_nodes,
    orientto_components,
    vr_activity,
    vr_distance_profiles,
    vr_hue_direction,
)
from .weights import (
    GROUPS,
    NodeRoles,
    RoleThresholds,
    SCFits,
    classify_nodes,
    fit_offset_lines,
    fit_sc,
    fit_sinusoid,
    sinusoid,
)

__all__ = [
    "AnalysedNetwork",
    "behaviour_map",
    "BehaviourMap",
    "categorical_design",
    "classify_distance_nodes",
    "classify_nodes",
    "colour_centroids",
    "Compositionality",
    "compositionality",
    "ConceptPCA",
    "design_matrix",
    "DIRECTIONS_DEG",
    "DistanceCoding",
    "DistanceThresholds",
    "fit_offset_lines",
    "fit_sc",
    "fit_sinusoid",
    "GROUPS",
    "hue_direction_map",
    "hue_gap_deg",
    "hue_order_correlation",
    "HUES_40_DEG",
    "linear_r2",
    "load_network",
    "moveto_extrapolation",
    "NodeRoles",
    "offset_direction_maps",
    "offset_step_parallelism",
    "one_object_vi",
    "orientto_components",
    "pca",
    "pretrained_path",
    "RoleThresholds",
    "SCFits",
    "settling_direction",
    "sinusoid",
    "slope_peak_hue",
    "teacher_map",
    "turning_slopes",
    "vr_activity",
    "vr_distance_profiles",
    "vr_hue_direction",
]
