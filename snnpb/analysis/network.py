"""A trained network together with its recognised concept vectors, by interaction label."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..checkpoint import load_checkpoint
from ..interactions import ALL_LABELS
from ..model import SNNPB

PRETRAINED = Path(__file__).resolve().parent.parent / "pretrained"


def pretrained_path(block, setup: str = "hue-linear", seed: int = 0) -> Path:
    """snnpb/pretrained/block<N>-<setup>-seed<K> (without suffix)."""
    return PRETRAINED / f"block{block}-{setup}-seed{seed}"


@dataclass
class AnalysedNetwork:
    """W (the model) and the 36 recognised concept vectors u_i (the result file's)."""

    model: SNNPB
    concepts: dict[str, np.ndarray]  # label -> (N_PB,) recognised concept vector
    block: str
    name: str

    def u(self, label: str) -> torch.Tensor:
        """(N_PB,) concept vector of an interaction, as a tensor of the model's dtype."""
        return torch.as_tensor(self.concepts[label], dtype=self.model.w_sc_pb.dtype)

    def concept_matrix(self, labels=ALL_LABELS) -> np.ndarray:
        """(len(labels), N_PB) concept vectors in the given order (default: the canonical 36)."""
        return np.stack([self.concepts[lab] for lab in labels])


def load_network(stem) -> AnalysedNetwork:
    """Load `<stem>.pt` (W) and `<stem>.json` (recognised concept vectors); stem without suffix."""
    stem = Path(stem)
    stem = stem.with_suffix("") if stem.suffix in (".pt", ".json") else stem
    model, _, meta, _ = load_checkpoint(stem.with_suffix(".pt"))
    payload = json.loads(stem.with_suffix(".json").read_text())
    concepts = {lab: np.asarray(v, dtype=np.float64) for lab, v in payload["concept_vectors"].items()}
    missing = [lab for lab in ALL_LABELS if lab not in concepts]
    if missing:
        raise ValueError(f"{stem.with_suffix('.json')} lacks concept vectors for {', '.join(missing)}")
    return AnalysedNetwork(model=model, concepts=concepts, block=str(meta["block"]), name=stem.name)
