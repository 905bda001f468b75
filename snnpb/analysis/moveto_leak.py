"""Why a network trained on one orientto interaction passes some moveto tests (book chapter 3).

A Block 1 network was never shown a moveto example, yet recognition of moveto examples finds it a
concept vector u that drives the robot forward. With the linear motor code the forward speed is
v = (vL + vR) / 2 = sum_j w_j(u) [1, VR]_j, w(u) the mean of the two wheels' rows of sC(u), Eq. (8)-(9);
`forward_drive` splits it into the bias column (j = 0), itself split into what the network gives
at u = 0 and what the direction of u adds, and each VR node. `moveto_outcomes` runs a moveto
interaction's test scenes under several concept vectors (and the teacher's orientto, which only
turns) and reports success, contact at the end, the final distance and that split.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..episodes import TeacherPolicy, run_episodes
from ..imitation import ImitationConfig, NetworkPolicy, SuccessMonitor, imitation_scenes
from ..interactions import as_interaction
from ..model import with_bias


@dataclass
class ForwardDrive:
    """Mean forward speed [cm/step] over steps and episodes, and its parts (they add up to it)."""

    speed: float
    bias_at_zero: float  # the sC bias column's part that u = 0 gives
    bias_from_u: float  # what the direction of u adds to the bias column's part
    nodes: np.ndarray  # (N_VR,) each VR node's part


def forward_drive(net, u: torch.Tensor, vi: torch.Tensor) -> ForwardDrive:
    """The forward speed of a linear-code network with concept vector u (N_PB,) over visual inputs
    vi (..., N_VI), split as in the module docstring."""
    if net.config.n_mo != 2:
        raise ValueError("the forward speed splits into sums only with the linear motor code (2 outputs)")
    with torch.no_grad():
        vr = net.sem_net(torch.as_tensor(vi, dtype=torch.float32).reshape(-1, net.config.n_vi))  # (S, N_VR)
        w = net.second_order_weights(torch.as_tensor(u, dtype=torch.float32)).mean(0)  # (1 + N_VR,)
        w0 = net.second_order_weights(torch.zeros(net.config.n_pb)).mean(0)
        parts = (with_bias(vr) * w).mean(0)  # (1 + N_VR,)
    return ForwardDrive(float(parts.sum()), float(w0[0]), float(w[0] - w0[0]), parts[1:].numpy().astype(float))


class _RecordingPolicy(NetworkPolicy):
    """A network policy that keeps every step's visual input (T, E, N_VI)."""

    def __call__(self, obs):
        self.inputs.append(obs.vision(self.net.config.visual_code).astype(np.float32))
        return super().__call__(obs)


@dataclass
class MovetoOutcome:
    """One policy on one moveto interaction's test scenes."""

    name: str
    success: float  # fraction of scenes passed (the imitation test's rule)
    touching_at_end: float  # fraction of scenes ending in contact with the target
    median_final_distance: float  # cm, robot centre to target centre
    drive: ForwardDrive | None  # None for the teacher


def moveto_outcomes(
    net,
    label: str,
    concept_vectors: dict[str, torch.Tensor],
    scenes: int = 280,
    seed: int = 100,
    config: ImitationConfig = ImitationConfig(),
) -> list[MovetoOutcome]:
    """Run the moveto interaction `label` in its test scenes (as the imitation test draws them for
    `seed`) under each named concept vector, and under the teacher's orientto+0 of the same colour."""
    it = as_interaction(label)
    if not it.is_moveto:
        raise ValueError(f"{label!r} is not a moveto interaction")
    scene = imitation_scenes(it, scenes, seed)
    out = []
    for name, u in concept_vectors.items():
        policy = _RecordingPolicy(net, torch.as_tensor(u, dtype=torch.float32).expand(scenes, -1))
        policy.inputs = []
        out.append(
            _outcome(
                name,
                scene,
                policy,
                it,
                config,
                lambda u=u, policy=policy: forward_drive(net, u, np.stack(policy.inputs)),
            )
        )
    orient = TeacherPolicy.for_interactions([as_interaction(f"orientto-{it.colour}+0")] * scenes)
    out.append(_outcome(f"teacher's orientto-{it.colour}+0", scene, orient, it, config, lambda: None))
    return out


def _outcome(name, scene, policy, it, config, drive) -> MovetoOutcome:
    n = len(scene)

    def monitor(episodes):
        return SuccessMonitor(episodes, np.ones(n, dtype=bool), np.zeros(n), config)

    _, scores = run_episodes(scene, policy, config.steps, record=False, monitor=monitor)
    return MovetoOutcome(
        name,
        float(scores["success"].mean()),
        float(scores["final_touching"].mean()),
        float(np.median(scores["final_distance"])),
        drive(),
    )
