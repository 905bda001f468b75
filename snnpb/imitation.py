"""The imitation test: closed-loop episodes in fresh scenes and the 6 x 6 success table (book/choices.md, Imitation test).

Paper, "Testing Recognition and Imitation": each interaction is tried in 280 random scenes for
250 steps; it succeeds when the robot keeps the interaction's condition for 100 consecutive
steps. moveto: the target's centre within 40 cm and the robot not touching it. orientto: the
target's bearing within 6 degrees of the asked offset, |theta - phi| <= 6 deg.

The chance level of every table is the same test run by a policy that never moves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .data import random_scenes
from .episodes import EpisodeSettings, Monitor, Policy, TeacherPolicy, map_in_processes, run_episodes
from .interactions import ALL_INTERACTIONS, COLOURS, ROW_NAMES, Interaction, as_interaction
from .paper import HOLD_STEPS, MOVETO_RADIUS_CM, ORIENTTO_TOLERANCE_DEG, TEST_SCENES, TEST_STEPS
from .world import Scene, wrap_angle

SCENE_STREAM = 1  # seed stream of imitation scenes (datasets and recognition use others)


@dataclass(frozen=True)
class ImitationConfig:
    """The success criterion of book/choices.md, Imitation test and the size of the test."""

    scenes: int = TEST_SCENES  # fresh scenes per interaction (paper: 280)
    steps: int = TEST_STEPS  # closed-loop steps per episode (paper: 250)
    hold_steps: int = HOLD_STEPS  # consecutive steps the condition must hold (paper: 100)
    moveto_radius: float = MOVETO_RADIUS_CM  # cm: moveto target centre within this distance (paper: 40)
    orientto_tolerance: float = np.radians(ORIENTTO_TOLERANCE_DEG)  # |theta - phi| within this (paper: 6 degrees)


def condition(r, theta, touching_target, is_moveto, offset, config: ImitationConfig = ImitationConfig()) -> np.ndarray:
    """(E,) bool: the interaction's success condition holds now (book/choices.md, Imitation test)."""
    moveto_ok = (r <= config.moveto_radius) & ~touching_target
    orient_ok = np.abs(wrap_angle(theta - offset)) <= config.orientto_tolerance
    return np.where(is_moveto, moveto_ok, orient_ok)


class SuccessMonitor(Monitor):
    """Tracks the longest run of steps in which the condition held, per episode."""

    def __init__(self, episodes: np.ndarray, is_moveto: np.ndarray, offset: np.ndarray, config: ImitationConfig):
        self.is_moveto = is_moveto[episodes]  # (E,)
        self.offset = offset[episodes]  # (E,)
        self.config = config
        self.streak = np.zeros(len(episodes), dtype=int)
        self.best = np.zeros(len(episodes), dtype=int)
        self.final = None

    def update(self, t, r, theta, touching):
        ok = condition(r[:, 0], theta[:, 0], touching[:, 0], self.is_moveto, self.offset, self.config)
        self.streak = np.where(ok, self.streak + 1, 0)
        np.maximum(self.best, self.streak, out=self.best)
        self.final = (r[:, 0].copy(), wrap_angle(theta[:, 0] - self.offset), touching[:, 0].copy())

    def result(self):
        r, bearing_error, touch = self.final
        return {
            "success": self.best >= self.config.hold_steps,
            "longest_hold": self.best.copy(),
            "final_distance": r,
            "final_bearing_error": bearing_error,
            "final_touching": touch,
        }


def imitation_scenes(
    interaction: Interaction | str, n: int, seed: int, settings: EpisodeSettings = EpisodeSettings()
) -> Scene:
    """n fresh test scenes for one interaction, distributed as in training (book/choices.md, Imitation test)."""
    return random_scenes(interaction, n, seed, SCENE_STREAM, settings)[0]


@dataclass
class SuccessTable:
    """Success fractions of the 36 interactions, with every episode's outcome."""

    success: np.ndarray  # (6, 6) fraction of scenes passed; rows moveto, orient-30..+30
    episodes: dict[str, np.ndarray]  # per-episode results, each (36, scenes)
    trained: np.ndarray = field(default_factory=lambda: np.zeros((6, 6), dtype=bool))  # (6, 6)

    def cell(self, interaction: Interaction | str) -> float:
        it = as_interaction(interaction)
        return float(self.success[it.row, it.column])

    def to_json_dict(self) -> dict:
        cells = {}
        for it in ALL_INTERACTIONS:
            value = float(self.success[it.row, it.column])
            cells[it.label] = {
                "success": None if np.isnan(value) else round(value, 4),
                "trained": bool(self.trained[it.row, it.column]),
            }
        return {"cells": cells}

    def format(self, title: str = "") -> str:
        """The table as text, in percent, trained cells marked with *."""
        lines = [title] if title else []
        lines.append(f"{'':10s}" + "".join(f"{c:>9s}" for c in COLOURS))
        for r, name in enumerate(ROW_NAMES):
            cells = "".join(f"{100 * self.success[r, c]:8.0f}{'*' if self.trained[r, c] else ' '}" for c in range(6))
            lines.append(f"{name:10s}{cells}")
        return "\n".join(lines)


def imitation_test(
    policy_for: Callable[[Sequence[Interaction]], Policy],
    config: ImitationConfig = ImitationConfig(),
    seed: int = 0,
    settings: EpisodeSettings = EpisodeSettings(),
    interactions: Sequence[Interaction | str] = ALL_INTERACTIONS,
    jobs: int = 1,
    progress: str | None = None,
) -> SuccessTable:
    """Run every interaction in `config.scenes` fresh scenes and score it.

    policy_for(episode_interactions) returns the policy for a run whose episode e performs
    episode_interactions[e] (the teacher reads the interaction; a network looks up its concept
    vector). Cells of interactions not tested stay NaN.
    """
    its = [as_interaction(i) for i in interactions]
    n = config.scenes
    scene = Scene.concatenate(map_in_processes(imitation_scenes, [(i, n, seed, settings) for i in its], jobs))
    per_episode = [i for i in its for _ in range(n)]
    teacher = TeacherPolicy.for_interactions(per_episode)  # the interaction of each episode
    monitor = lambda episodes: SuccessMonitor(episodes, teacher.is_moveto, teacher.offset, config)
    _, scores = run_episodes(
        scene,
        policy_for(per_episode),
        config.steps,
        settings,
        record=False,
        monitor=monitor,
        jobs=jobs,
        progress=progress,
    )
    success = np.full((6, 6), np.nan)
    episodes = {k: np.full((36, n), np.nan if v.dtype.kind == "f" else 0, dtype=v.dtype) for k, v in scores.items()}
    for k, it in enumerate(its):
        for name, v in scores.items():
            episodes[name][it.index] = v[k * n : (k + 1) * n]
        success[it.row, it.column] = scores["success"][k * n : (k + 1) * n].mean()
    return SuccessTable(success=success, episodes=episodes)


def teacher_policy_for(episode_interactions: Sequence[Interaction]) -> Policy:
    return TeacherPolicy.for_interactions(episode_interactions)


class NetworkPolicy:
    """A trained sNNPB as a policy: the retina in, decoded wheel speeds out (Eq. 7-9).

    The second-order weights sC of each episode's concept vector are computed once (they are
    fixed while an interaction unfolds, paper "Network Architecture"). Every sum runs in
    `model.fixed_order_affine`'s order, so an episode's speeds do not depend on which other episodes
    share the batch (any `jobs`), nor on the CPU's matrix kernels."""

    def __init__(self, net, episode_concepts):
        import torch  # torch is needed by network policies only; the teacher runs without it

        from .model import fixed_order_second_order_weights

        self.net = net
        u = torch.as_tensor(episode_concepts, dtype=net.w_sc_pb.dtype)  # (E, N_PB)
        self.sc = fixed_order_second_order_weights(net, u)  # (E, N_MO, 1 + N_VR) Eq. (9)
        self._episodes, self._sc_part = None, None  # the episodes of the last call and their rows of sc

    def _sc_of(self, episodes: np.ndarray):
        """sc of these episodes (N, N_MO, 1 + N_VR); a part runs the same episodes every step, so
        their rows are gathered once."""
        import torch

        if self._episodes is None or not np.array_equal(episodes, self._episodes):
            self._episodes = np.array(episodes, copy=True)
            self._sc_part = self.sc[torch.as_tensor(self._episodes)]
        return self._sc_part

    def __call__(self, obs) -> np.ndarray:
        import torch

        from .model import decode_motor, fixed_order_forward

        cfg = self.net.config
        vi = torch.as_tensor(obs.vision(cfg.visual_code), dtype=self.sc.dtype)  # (N, N_VI)
        mo = fixed_order_forward(self.net, vi, self._sc_of(obs.episodes))  # (N, N_MO), row by row
        return decode_motor(mo, cfg.setup).clamp(-1.0, 1.0).numpy()


def network_policy_for(net, concept_vectors) -> Callable[[Sequence[Interaction]], Policy]:
    """policy_for of `imitation_test` for a network; concept_vectors (36, N_PB) in canonical order."""
    import torch

    u = torch.as_tensor(concept_vectors)
    if getattr(getattr(net, "config", None), "setup", None) == "hue-gaussian":
        from .decoder import compiled_search

        compiled_search()  # the decoder's compiled search, built and checked here once, not in each forked worker
    make = getattr(net, "make_policy", None) or (
        lambda concepts: NetworkPolicy(net, concepts)
    )  # baselines bring their own

    def policy_for(episode_interactions):
        return make(u[torch.tensor([i.index for i in episode_interactions])])

    return policy_for


def still_policy_for(episode_interactions: Sequence[Interaction]) -> Policy:
    from .episodes import StillPolicy

    return StillPolicy()
