"""Datasets of teacher episodes (book/choices.md, Datasets).

Paper, "Generation of Training Data": for each trained interaction, 120 sequences in different
scenes; 20 with the target alone and 20 with a dummy of each of the five other colours. A
sequence is the visual input VI(t) and the teacher's wheel speeds at every step until the
teacher comes to rest.

A `Dataset` stores the retina itself (coverage and dominant hue of every sector), so one file
serves every visual code (`dataset.vision("hue")`, `dataset.vision("rgb")`). All steps of all
sequences are concatenated, sequence by sequence, grouped by interaction in canonical order.

Generation is deterministic: the scenes of interaction i come from the random stream
(seed, DATA_STREAM, i), so a block's data for an interaction does not depend on which other
interactions the block trains. Files are `.npz` with a JSON metadata record; a file that is
corrupt, truncated or made with other settings is refused with a message saying why.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import __version__
from .atomic import atomic_open
from .episodes import EpisodeSettings, TeacherPolicy, map_in_processes, run_episodes
from .interactions import COLOURS, Interaction, as_interaction
from .paper import SEQUENCES_PER_DUMMY_COLOUR, TARGET_ONLY_SEQUENCES
from .teacher import at_rest
from .vision import hue_code, rgb_code
from .world import Scene, colour_hue, sample_scenes

DATA_STREAM = 2  # seed stream of training sequences
RECOGNITION_STREAM = 3  # seed stream of the 12 recognition examples (book/choices.md, Recognition)
FORMAT_VERSION = 1  # bump when the file layout changes


@dataclass(frozen=True)
class DataConfig:
    """How many sequences of each kind an interaction gets."""

    target_only: int = TARGET_ONLY_SEQUENCES  # sequences with the target alone (paper: 20)
    per_dummy_colour: int = (
        SEQUENCES_PER_DUMMY_COLOUR  # sequences with a dummy, per each of the five other colours (paper: 20)
    )

    @property
    def sequences_per_interaction(self) -> int:
        return self.target_only + 5 * self.per_dummy_colour


def balanced_scenes(
    interaction: Interaction, config: DataConfig, seed: int, stream: int, settings: EpisodeSettings
) -> tuple[Scene, np.ndarray]:
    """The balanced scenes for one interaction (book/choices.md, Datasets): target alone, then 20 per other colour.

    Returns the scene and the dummy colour index per sequence (-1: none)."""
    others = [c for c in COLOURS if c != interaction.colour]
    dummy_colour = np.array(
        [-1] * config.target_only + [COLOURS.index(c) for c in others for _ in range(config.per_dummy_colour)]
    )
    dummy_hue = np.array([np.nan if d < 0 else colour_hue(COLOURS[d]) for d in dummy_colour])
    rng = np.random.default_rng([seed, stream, interaction.index])
    scene = sample_scenes(
        rng, np.full(len(dummy_colour), interaction.hue), dummy_hue, settings.calibration, settings.world
    )
    return scene, dummy_colour


def random_scenes(
    interaction: Interaction | str, n: int, seed: int, stream: int, settings: EpisodeSettings = EpisodeSettings()
) -> tuple[Scene, np.ndarray]:
    """n scenes as in training but drawn at random: 1 in 6 with the target alone, else a dummy
    of one of the five other colours. Deterministic in (seed, stream, interaction). Returns the
    scene and the dummy colour index per scene (-1: none)."""
    it = as_interaction(interaction)
    rng = np.random.default_rng([seed, stream, it.index])
    others = np.array([COLOURS.index(c) for c in COLOURS if c != it.colour])
    choice = rng.integers(0, 6, n)  # 0: no dummy; 1..5: one of the other colours
    dummy_colour = np.where(choice == 0, -1, others[np.maximum(choice - 1, 0)])
    dummy_hue = np.array([np.nan if d < 0 else colour_hue(COLOURS[d]) for d in dummy_colour])
    return sample_scenes(rng, np.full(n, it.hue), dummy_hue, settings.calibration, settings.world), dummy_colour


@dataclass
class Dataset:
    """Teacher sequences; S steps in all, Q sequences."""

    fraction: np.ndarray  # (S, 9) float32 retina coverage
    hue: np.ndarray  # (S, 9) float32 dominant hue [rad], 0 where empty
    empty: np.ndarray  # (S, 9) bool, sector sees nothing
    speeds: np.ndarray  # (S, 2) float32 teacher wheel speeds (vL, vR) = the desired MO
    target_distance: np.ndarray  # (S,) float32 [cm], what the teacher saw
    target_bearing: np.ndarray  # (S,) float32 [rad]
    pose: np.ndarray  # (S, 3) float32 robot x, y [cm], heading [rad]
    sequence_start: np.ndarray  # (Q,) int64 first step of each sequence
    sequence_length: np.ndarray  # (Q,) int64
    sequence_interaction: np.ndarray  # (Q,) int64 index into ALL_INTERACTIONS
    sequence_dummy: np.ndarray  # (Q,) int64 dummy colour index, -1 for none
    metadata: dict  # how it was made: interactions, seed, stream, configs, version

    @property
    def interactions(self) -> list[Interaction]:
        return [as_interaction(label) for label in self.metadata["interactions"]]

    def __len__(self) -> int:
        return len(self.speeds)

    def vision(self, code: str = "hue") -> np.ndarray:
        """(S, 27) hue or (S, 36) RGB visual input VI of every step."""
        if code == "hue":
            return hue_code(self.fraction, self.hue, self.empty).astype(np.float32)
        if code == "rgb":
            return rgb_code(self.fraction, self.hue, self.empty).astype(np.float32)
        raise ValueError(f"unknown visual code {code!r}; valid codes: 'hue', 'rgb'")

    def step_interaction(self) -> np.ndarray:
        """(S,) index into ALL_INTERACTIONS of every step."""
        return np.repeat(self.sequence_interaction, self.sequence_length)

    def sequence(self, q: int) -> slice:
        return slice(int(self.sequence_start[q]), int(self.sequence_start[q] + self.sequence_length[q]))

    def mean_length(self, kind: str) -> float:
        """Mean sequence length of the moveto or orientto sequences."""
        moveto = np.array([as_interaction(i).is_moveto for i in self.metadata["all_labels"]])[self.sequence_interaction]
        mask = moveto if kind == "moveto" else ~moveto
        return float(self.sequence_length[mask].mean()) if mask.any() else float("nan")

    def save(self, path) -> None:
        """Write the dataset to `path` (.npz) atomically."""
        arrays = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "metadata"}
        with atomic_open(path, "wb") as f:
            np.savez_compressed(f, metadata=np.array(json.dumps(self.metadata)), **arrays)

    @classmethod
    def load(cls, path, expect: dict | None = None) -> "Dataset":
        """Read a dataset; refuse a corrupt file or one whose metadata differs from `expect`."""
        try:
            loaded = np.load(path, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise ValueError("a single .npy array, not an .npz archive")
            with loaded as f:
                contents = {k: f[k] for k in f.files}
        except FileNotFoundError:
            raise
        except Exception as e:  # zipfile, zlib and numpy's header parser each raise their own errors
            raise ValueError(f"{path}: not a readable snnpb dataset (corrupt or truncated file: {e})") from None
        return cls._from_contents(str(path), contents, expect)

    @classmethod
    def _from_contents(cls, path: str, contents: dict, expect: dict | None) -> "Dataset":
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in contents]
        if missing:
            raise ValueError(f"{path}: not an snnpb dataset (missing {', '.join(missing)})")
        try:
            metadata = json.loads(str(contents.pop("metadata")))
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: dataset metadata is corrupt ({e})") from None
        if metadata.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"{path}: dataset format {metadata.get('format_version')!r}, this kit reads {FORMAT_VERSION}; regenerate it"
            )
        data = cls(**contents, metadata=metadata)
        data.check(path)
        for key, want in (expect or {}).items():
            if metadata.get(key) != want:
                raise ValueError(
                    f"{path}: dataset was made with {key}={metadata.get(key)!r}, expected {want!r}; regenerate it"
                )
        return data

    def check(self, path: str = "dataset") -> None:
        """Raise ValueError unless the arrays are consistent with each other."""
        s, q = len(self.speeds), len(self.sequence_length)
        per_step = ("fraction", "hue", "empty", "speeds", "target_distance", "target_bearing", "pose")
        per_sequence = ("sequence_start", "sequence_length", "sequence_interaction", "sequence_dummy")
        if any(len(getattr(self, n)) != s for n in per_step) or any(len(getattr(self, n)) != q for n in per_sequence):
            raise ValueError(f"{path}: dataset arrays disagree in length")
        if self.sequence_length.sum() != s or not np.array_equal(
            self.sequence_start,
            np.concatenate([[0], np.cumsum(self.sequence_length)[:-1]]) if q else self.sequence_start,
        ):
            raise ValueError(f"{path}: dataset sequence table does not match its steps")
        if not (np.isfinite(self.fraction).all() and np.isfinite(self.speeds).all()):
            raise ValueError(f"{path}: dataset holds non-finite values")


def teacher_sequences(
    scene: Scene,
    interactions: Sequence[Interaction],
    settings: EpisodeSettings,
    jobs: int = 1,
    progress: str | None = None,
):
    """Run the teacher in every scene until it comes to rest; returns the episodes' Record.

    interactions[e] is the interaction of scene row e."""
    teacher = TeacherPolicy.for_interactions(interactions)
    calibration = settings.calibration

    def stop(obs, speeds):
        return at_rest(speeds, obs.target_distance, teacher.is_moveto[obs.episodes], calibration)

    record, _ = run_episodes(
        scene, teacher, calibration.max_episode_steps, settings, stop=stop, record=True, jobs=jobs, progress=progress
    )
    return record


def generate_dataset(
    interactions: Sequence[Interaction | str],
    seed: int = 0,
    config: DataConfig = DataConfig(),
    settings: EpisodeSettings = EpisodeSettings(),
    stream: int = DATA_STREAM,
    random_layout: bool = False,
    jobs: int = 1,
    progress: str | None = None,
) -> Dataset:
    """Teacher sequences for each interaction: the balanced scenes (book/choices.md, Datasets), or with
    random_layout=True `config.sequences_per_interaction` random scenes (recognition, book/choices.md, Recognition)."""
    its = sorted({as_interaction(i) for i in interactions}, key=lambda i: i.index)
    if random_layout:  # each interaction's scenes are seeded on their own: sampled in parallel
        made = map_in_processes(
            random_scenes, [(it, config.sequences_per_interaction, seed, stream, settings) for it in its], jobs
        )
    else:
        made = map_in_processes(balanced_scenes, [(it, config, seed, stream, settings) for it in its], jobs)
    scenes, dummies = [s for s, _ in made], [d for _, d in made]
    per_episode = [it for it, s in zip(its, scenes) for _ in range(len(s))]
    record = teacher_sequences(Scene.concatenate(scenes), per_episode, settings, jobs=jobs, progress=progress)
    return _dataset_from_record(
        record, per_episode, np.concatenate(dummies), _metadata(its, seed, stream, config, settings, random_layout)
    )


def _dataset_from_record(record, per_episode, dummies, metadata) -> Dataset:
    lengths = record.length.astype(np.int64)  # (Q,)
    q = len(lengths)
    t_index = np.concatenate([np.arange(n) for n in lengths])  # (S,) step within its sequence
    e_index = np.repeat(np.arange(q), lengths)  # (S,) its sequence
    take = lambda a: a[t_index, e_index]  # time-major (T, E, ...) -> (S, ...)
    return Dataset(
        fraction=take(record.fraction).astype(np.float32),
        hue=take(record.hue).astype(np.float32),
        empty=take(record.dominant) < 0,
        speeds=take(record.speeds).astype(np.float32),
        target_distance=take(record.target_distance).astype(np.float32),
        target_bearing=take(record.target_bearing).astype(np.float32),
        pose=take(record.pose).astype(np.float32),
        sequence_start=np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64),
        sequence_length=lengths,
        sequence_interaction=np.array([i.index for i in per_episode], dtype=np.int64),
        sequence_dummy=np.asarray(dummies, dtype=np.int64),
        metadata=metadata,
    )


def _metadata(its, seed, stream, config, settings, random_layout) -> dict:
    from .interactions import ALL_LABELS

    return {
        "format_version": FORMAT_VERSION,
        "interactions": [i.label for i in its],
        "all_labels": list(ALL_LABELS),
        "seed": int(seed),
        "stream": int(stream),
        "random_layout": bool(random_layout),
        "data_config": dataclasses.asdict(config),
        "settings": json.loads(json.dumps(dataclasses.asdict(settings))),
        "package_version": __version__,
    }


def settings_signature(settings: EpisodeSettings) -> dict:
    """The metadata record a dataset made with these settings carries (for `expect`)."""
    return json.loads(json.dumps(dataclasses.asdict(settings)))


def mean_lengths(
    settings: EpisodeSettings = EpisodeSettings(),
    config: DataConfig = DataConfig(target_only=5, per_dummy_colour=5),
    seed: int = 0,
    jobs: int = 1,
) -> dict:
    """Mean teacher episode length per type over all 36 interactions (for calibration, book/choices.md, Teacher and episodes)."""
    from .interactions import ALL_INTERACTIONS

    dataset = generate_dataset(ALL_INTERACTIONS, seed=seed, config=config, settings=settings, jobs=jobs)
    return {"moveto": dataset.mean_length("moveto"), "orientto": dataset.mean_length("orientto")}


def dummy_clearance(
    interactions: Sequence[Interaction | str],
    settings: EpisodeSettings = EpisodeSettings(),
    config: DataConfig = DataConfig(target_only=0),
    seed: int = 0,
    jobs: int = 1,
) -> np.ndarray:
    """(Q,) smallest gap [cm] between the robot's and the dummy's surfaces over each teacher
    sequence with a dummy (negative or ~0: the teacher ran into it). Shows why the world (book/choices.md, World) keeps
    the dummy out of a corridor around the robot-target path."""
    its = sorted({as_interaction(i) for i in interactions}, key=lambda i: i.index)
    scenes, per_episode = [], []
    for it in its:
        scene, _ = balanced_scenes(it, config, seed, DATA_STREAM, settings)
        scenes.append(scene)
        per_episode += [it] * len(scene)
    scene = Scene.concatenate(scenes)
    record = teacher_sequences(scene, per_episode, settings, jobs=jobs)
    gap = np.hypot(*(record.pose[:, :, None, :2] - scene.positions[None]).transpose(3, 0, 1, 2))[..., 1]  # (T+1, E)
    alive = np.arange(gap.shape[0])[:, None] <= record.length[None, :]
    gap = np.where(alive, gap, np.inf).min(axis=0) - settings.world.robot_radius - settings.world.object_radius
    return gap[scene.present[:, 1]]
