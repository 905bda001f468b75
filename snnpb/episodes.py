"""Closed-loop episodes: any policy driving the robots of many arenas at once.

A policy is a function from an `Observation` of N robots to their wheel speeds (N, 2) =
(vL, vR) in cm/step. The teacher (Eq. 1-6) reads the target's true distance and bearing; a
trained network reads only the retina (`obs.vision("hue")` or `obs.vision("rgb")`). Both go
through the same loop: observe, act, step the physics, record.

With `jobs > 1` the episodes are split into contiguous parts run in forked processes. Every
arena is independent of the others (see `world`), and the kit's policies compute each episode's
speeds from that episode's rows alone, in arithmetic whose order they fix (`model.fixed_order_affine`),
so the result does not depend on `jobs`, nor on which episodes share a batch: bit for bit on one
machine (book/choices.md, Reproducibility; tests/test_any_batch.py). A policy of your own keeps
this only if its rows do not depend on their batch (a matrix product's may, by its kernel).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from tqdm.auto import tqdm

from .calibration import DEFAULT_CALIBRATION, Calibration
from .interactions import Interaction, as_interaction
from .teacher import teacher_speeds
from .vision import Retina, RetinaConfig, see_polar
from .world import Arenas, Scene, WorldConfig, relative_polar


@dataclass
class Observation:
    """What the policies of N robots get at one step."""

    retina: Retina  # the 9-sector retina, (N, 9) arrays
    target_distance: np.ndarray  # (N,) true distance to the target centre [cm] (teacher only)
    target_bearing: np.ndarray  # (N,) true bearing of the target [rad] (teacher only)
    episodes: np.ndarray  # (N,) index of each robot's episode in the whole run
    step: int  # time step t, from 0

    def vision(self, code: str = "hue") -> np.ndarray:
        """(N, 27) hue or (N, 36) RGB visual input VI(t)."""
        return self.retina.encode(code)


Policy = Callable[[Observation], np.ndarray]


@dataclass
class TeacherPolicy:
    """The teaching program as a policy: Eq. (1)-(6) for each episode's interaction."""

    is_moveto: np.ndarray  # (E,) bool per episode
    offset: np.ndarray  # (E,) orientto offset phi [rad] per episode

    @classmethod
    def for_interactions(cls, interactions: Sequence[Interaction | str]) -> "TeacherPolicy":
        its = [as_interaction(i) for i in interactions]
        return cls(np.array([i.is_moveto for i in its]), np.array([i.offset for i in its]))

    def __call__(self, obs: Observation) -> np.ndarray:
        e = obs.episodes
        return teacher_speeds(obs.target_distance, obs.target_bearing, self.is_moveto[e], self.offset[e])


class StillPolicy:
    """A policy that never moves: the chance level of every success table (book/choices.md, Imitation test)."""

    def __call__(self, obs: Observation) -> np.ndarray:
        return np.zeros((len(obs.episodes), 2))


@dataclass
class Record:
    """Trajectories of E episodes over T steps (time-major arrays)."""

    pose: np.ndarray  # (T+1, E, 3) robot x, y [cm], heading [rad]; row 0 is the start
    speeds: np.ndarray  # (T, E, 2) wheel speeds the policy chose (before clipping)
    target_distance: np.ndarray  # (T+1, E) [cm]
    target_bearing: np.ndarray  # (T+1, E) [rad]
    touching: np.ndarray  # (T+1, E, K) contacts after each step (row 0: start)
    fraction: np.ndarray  # (T, E, 9) retina coverage seen at each step
    hue: np.ndarray  # (T, E, 9) retina dominant hue [rad]
    dominant: np.ndarray  # (T, E, 9) retina dominant object, -1 empty
    length: np.ndarray  # (E,) steps until `stop` (== T where it never stopped)


@dataclass(frozen=True)
class EpisodeSettings:
    """Everything about the world an episode runs in."""

    world: WorldConfig = field(default_factory=WorldConfig)  # physics and geometry
    retina: RetinaConfig = field(default_factory=RetinaConfig)  # camera
    calibration: Calibration = DEFAULT_CALIBRATION  # wheel separation, placement, rest threshold


def run_episodes(
    scene: Scene,
    policy: Policy,
    steps: int,
    settings: EpisodeSettings = EpisodeSettings(),
    stop: Callable[[Observation, np.ndarray], np.ndarray] | None = None,
    record: bool = True,
    monitor: Callable[[np.ndarray], "Monitor"] | None = None,
    jobs: int = 1,
    progress: str | None = None,
) -> tuple[Record | None, dict[str, np.ndarray]]:
    """Run one episode per scene row for `steps` steps under `policy`.

    stop(obs, speeds) -> (E,) bool ends an episode at that step (its last recorded step); the
    run ends when every episode has stopped. monitor(episodes) makes a `Monitor` that sees the
    state after every step, for scoring without recording. Returns (Record or None, the
    monitor's results with one entry per episode). progress: a label for a tqdm bar over the
    steps (shown by the first part only when jobs > 1).
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    jobs = max(1, min(int(jobs), len(scene)))
    args = (policy, steps, settings, stop, record, monitor, progress)
    if jobs == 1:
        return _run_part(scene, np.arange(len(scene)), *args)
    bounds = np.linspace(0, len(scene), jobs + 1).astype(int)
    parts = [(scene.subset(slice(a, b)), np.arange(a, b)) for a, b in zip(bounds[:-1], bounds[1:])]
    global _FORK_ARGS
    _FORK_ARGS = args
    try:
        with mp.get_context("fork").Pool(jobs, initializer=_quiet_threads, initargs=(os.getpid(),)) as pool:
            results = pool.map(_run_forked, parts)
    finally:
        _FORK_ARGS = None
    record_parts = [r for r, _ in results]
    scores = {k: np.concatenate([s[k] for _, s in results]) for k in results[0][1]}
    return (_concatenate(record_parts) if record else None), scores


class Monitor:
    """Watches the state after every step of a run; `result()` gives (E,) arrays."""

    def update(self, t: int, r: np.ndarray, theta: np.ndarray, touching: np.ndarray) -> None:
        raise NotImplementedError

    def result(self) -> dict[str, np.ndarray]:
        raise NotImplementedError


_FORK_ARGS = None  # the policy and settings, inherited by forked workers


def map_in_processes(fn: Callable, items: Sequence, jobs: int = 1) -> list:
    """[fn(*item) for item in items], shared out among `jobs` forked processes (in order).

    For independent, deterministic pieces of work such as each interaction's scene sampling
    (seeded per interaction): the result does not depend on `jobs`. fn must be a module-level
    function and its results picklable."""
    items = list(items)
    jobs = max(1, min(int(jobs), len(items)))
    if jobs == 1:
        return [fn(*item) for item in items]
    with mp.get_context("fork").Pool(jobs, initializer=_quiet_threads, initargs=(os.getpid(),)) as pool:
        return pool.starmap(fn, items, chunksize=-(-len(items) // jobs))


def _quiet_threads(parent: int | None = None):
    """One thread per worker process: the processes already share the cores. With `parent`,
    the worker also ends when that process dies (executors.die_with_parent), so a killed run
    leaves no workers behind."""
    if parent is not None:
        from .executors import die_with_parent

        die_with_parent(parent)
    os.environ["OMP_NUM_THREADS"] = "1"
    torch = sys.modules.get("torch")  # only network policies use torch; never import it here
    if torch is not None:
        torch.set_num_threads(1)


@contextmanager
def _policies_single_threaded():
    """Keep torch on one thread while a part's episodes run, whatever `jobs`; yields pin(),
    called before every policy step: it pins torch once it is loaded (a policy may load it
    late), and the thread count it found is restored at the end.

    The policies' networks are small (N x ~40 matrices): torch's own threads only add overhead,
    and fight with the other processes over the cores (280 episodes ran ~10x slower)."""
    before = []

    def pin():
        if not before:
            torch = sys.modules.get("torch")  # never import torch here: the teacher runs without it
            if torch is not None:
                before.append(torch.get_num_threads())
                torch.set_num_threads(1)

    try:
        yield pin
    finally:
        if before and before[0] != 1:
            sys.modules["torch"].set_num_threads(before[0])


def _run_forked(part):
    return _run_part(part[0], part[1], *_FORK_ARGS)


def _concatenate(records: list[Record]) -> Record:
    fields = {}
    for name in _TIME_FIELDS:
        t_max = max(getattr(r, name).shape[0] for r in records)
        fields[name] = np.concatenate([_pad_time(getattr(r, name), t_max) for r in records], axis=1)
    return Record(**fields, length=np.concatenate([r.length for r in records]))


_TIME_FIELDS = ("pose", "speeds", "target_distance", "target_bearing", "touching", "fraction", "hue", "dominant")


def _pad_time(a: np.ndarray, t: int) -> np.ndarray:
    """Repeat the last row so parts that stopped early line up (their extra rows are unused)."""
    if a.shape[0] == t:
        return a
    return np.concatenate([a, np.repeat(a[-1:], t - a.shape[0], axis=0)], axis=0)


def _record_state(rows: dict, pose, r, theta, touching) -> None:
    """Append the state after a step (or at the start) to the recorded rows."""
    rows["pose"].append(pose.copy())
    rows["target_distance"].append(r[:, 0])
    rows["target_bearing"].append(theta[:, 0])
    rows["touching"].append(touching)


def _run_part(scene, episodes, policy, steps, settings, stop, record, monitor, progress):
    with _policies_single_threaded() as pin:
        return _run_steps(scene, episodes, policy, steps, settings, stop, record, monitor, progress, pin)


def _run_steps(scene, episodes, policy, steps, settings, stop, record, monitor, progress, pin):
    watcher = monitor(episodes) if monitor is not None else None
    bar = tqdm(total=steps, desc=progress, leave=False) if progress and episodes[0] == 0 else None
    arenas = Arenas(scene, settings.world, settings.calibration)
    e = len(scene)
    running = np.ones(e, dtype=bool)
    length = np.full(e, steps)
    rows: dict[str, list] = {name: [] for name in _TIME_FIELDS}
    r, theta = relative_polar(arenas.pose, scene.positions)  # (E, K)
    touching = arenas.touching
    if record:
        _record_state(rows, arenas.pose, r, theta, touching)
    for t in range(steps):
        retina = see_polar(r, theta, scene.hues, scene.present, settings.world, settings.retina)
        obs = Observation(retina, r[:, 0], theta[:, 0], episodes, t)
        pin()
        speeds = np.asarray(policy(obs), dtype=np.float64)
        if speeds.shape != (e, 2):
            raise ValueError(f"the policy must return wheel speeds of shape ({e}, 2), got {speeds.shape}")
        if record:
            rows["speeds"].append(speeds)
            rows["fraction"].append(retina.fraction)
            rows["hue"].append(retina.hue)
            rows["dominant"].append(retina.dominant)
        if stop is not None:
            ended = running & stop(obs, speeds)
            length[ended] = t + 1
            running &= ~ended
            if not running.any():
                break
        arenas.step(np.where(running[:, None], speeds, 0.0))
        r, theta = relative_polar(arenas.pose, scene.positions)
        touching = arenas.touching
        if record:
            _record_state(rows, arenas.pose, r, theta, touching)
        if watcher is not None:
            watcher.update(t + 1, r, theta, touching)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    scores = watcher.result() if watcher is not None else {}
    if not record:
        return None, scores
    return Record(**{name: np.stack(v) for name, v in rows.items()}, length=length), scores
