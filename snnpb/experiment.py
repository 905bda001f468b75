"""One experimental epoch of the paper: data, learning, recognition, imitation.

Paper, "Robot and Environment": each experiment creates training data, trains an sNNPB on a
block's interactions, and then evaluates imitation of all 36 interactions. `train_network` and
`evaluate_network` are those two halves; the command line (`python -m snnpb train`, `evaluate`)
calls them, and so do the notebooks.

Seeds: a network of seed k is trained on data of seed k and starts from weights of seed k.
Evaluation with seed s draws its 12 recognition examples and its 280 test scenes per interaction
from seed s, in streams separate from the training data.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch

from .checkpoint import checkpoint_sha256, load_checkpoint_bytes, read_checkpoint, save_result
from .data import Dataset, generate_dataset
from .episodes import EpisodeSettings
from .imitation import ImitationConfig, SuccessTable, imitation_test, network_policy_for, still_policy_for
from .interactions import ALL_INTERACTIONS, block, trained_mask
from .learning import TrainConfig, TrainResult, paper_train_config, train
from .model import SNNPB, ModelConfig, encode_motor
from .paper import TEST_SCENES
from .recognition import Recognition, RecognitionConfig, recognise, recognition_dataset
from .setups import check_model
from .validate import check_trained_block


def training_arrays(dataset: Dataset, setup: str):
    """VI (S, N_VI), MO_hat (S, N_MO) and the concept index (S,) of a block's dataset."""
    config = ModelConfig(setup)
    order = {it.index: k for k, it in enumerate(dataset.interactions)}
    vi = torch.as_tensor(dataset.vision(config.visual_code))
    target = encode_motor(torch.as_tensor(dataset.speeds), setup).to(torch.float32)
    concept = torch.as_tensor(np.array([order[int(c)] for c in dataset.step_interaction()], dtype=np.int64))
    return vi, target, concept


def train_network(
    block_name: str,
    setup: str = "hue-linear",
    seed: int = 0,
    train_config: TrainConfig | None = None,
    model_config: ModelConfig | None = None,
    settings: EpisodeSettings = EpisodeSettings(),
    out: str | None = None,
    jobs: int = 1,
    command: str | None = None,
    model: str = "snnpb",
) -> TrainResult:
    """Generate the block's data (seed), run Algorithm 1 (seed), and save a checkpoint to `out`.

    model: 'snnpb' (the paper's network), or a first-order baseline 'nnpb' / 'rnnpb'
    (`snnpb.baselines`), trained on the same data with the same rule (model_config: sNNPB only)."""
    check_model(model)
    interactions = block(block_name)
    labels = [i.label for i in interactions]
    if model == "snnpb":
        model_config = model_config or ModelConfig(setup)
        if model_config.setup != setup:
            raise ValueError(f"model_config is for setup {model_config.setup!r}, not {setup!r}")
        train_config = train_config or paper_train_config(setup)
    else:
        from .baselines import BaselineConfig, baseline_train_config

        model_config = BaselineConfig(model, setup)
        train_config = train_config or baseline_train_config(model, setup)
    if train_config.seed != seed:
        train_config = replace(train_config, seed=seed)
    if (
        model == "snnpb" and train_config.engine == "fused"
    ):  # before the data are made: say at once if it cannot be built
        from .engines.fused_build import library_for

        library_for(model_config)
    dataset = generate_dataset(interactions, seed=seed, settings=settings, jobs=jobs)
    vi, target, concept = training_arrays(dataset, setup)
    if model == "snnpb":
        result = train(vi, target, concept, model_config, train_config, n_concepts=len(interactions), labels=labels)
    else:
        from .baselines import train_baseline

        result = train_baseline(
            vi,
            target,
            concept,
            dataset.sequence_length,
            model_config,
            train_config,
            n_concepts=len(interactions),
            labels=labels,
        )
    result.metadata.update(
        {
            "block": str(block_name),
            "data_seed": seed,
            "data_steps": len(dataset),
            "mean_length": {"moveto": dataset.mean_length("moveto"), "orientto": dataset.mean_length("orientto")},
        }
    )
    if out is not None:
        save_result(out, result, block_name, labels, command=command)
    return result


@dataclass
class Evaluation:
    """Recognition and imitation of all 36 interactions by one network."""

    table: SuccessTable  # (6, 6) success, trained cells marked
    recognition: Recognition  # the 36 recognised concept vectors
    metadata: dict = field(default_factory=dict)

    def to_json_dict(self) -> dict:
        payload = self.table.to_json_dict()
        ep = self.table.episodes
        for it in ALL_INTERACTIONS:
            cell = payload["cells"][it.label]
            if it.is_moveto:
                cell["touching_at_end"] = round(float(np.mean(ep["final_touching"][it.index])), 4)
                cell["median_final_distance_cm"] = round(float(np.median(ep["final_distance"][it.index])), 2)
            else:
                cell["median_abs_bearing_error_deg"] = round(
                    float(np.degrees(np.median(np.abs(ep["final_bearing_error"][it.index])))), 2
                )
        payload["concept_vectors"] = {
            it.label: [round(float(x), 6) for x in self.recognition.concept_vectors[k]]
            for k, it in enumerate(self.recognition.interactions)
        }
        payload["recognition_error"] = {
            it.label: float(self.recognition.error[k]) for k, it in enumerate(self.recognition.interactions)
        }
        payload.update(self.metadata)
        return payload


def evaluate_network(
    net: SNNPB,
    block_name: str | None = None,
    scenes: int = TEST_SCENES,
    seed: int = 0,
    recognition_config: RecognitionConfig = RecognitionConfig(),
    settings: EpisodeSettings = EpisodeSettings(),
    jobs: int = 1,
    progress: bool = False,
    recognition_starts=None,
    recognition_iterations: int | None = None,
) -> Evaluation:
    """Recognise all 36 interactions from fresh examples, then run the imitation test with the
    recognised concept vectors in `scenes` fresh scenes each.

    Recognition is the paper's momentum rule from u = 0 (`recognition.momentum_descent`); the
    vectors after its last iteration are the ones tested. By default it runs to convergence
    (RecognitionConfig.iterations = 10,000 for the sNNPB, whose result then lies within ~1e-9 of
    the exact optimum; BASELINE_RECOGNITION_ITERATIONS for a baseline). recognition_iterations=N
    stops it after N iterations instead (a recognition budget) and tests THOSE vectors. The result's
    metadata says which recognition was used ("recognition_method", "recognition_config").

    recognition_starts (K, N_PB): baselines only, a deviation from the paper's protocol (see
    `baselines.recognise_baseline`): recognition also tries these starting points."""
    baseline = getattr(net, "kind", "snnpb") == "baseline"
    if baseline and recognition_config == RecognitionConfig():
        from .baselines import baseline_recognition_config

        recognition_config = baseline_recognition_config(net.model)
    if recognition_iterations is not None:
        if recognition_iterations < 0:
            raise ValueError(f"recognition_iterations must be >= 0, got {recognition_iterations}")
        recognition_config = replace(recognition_config, iterations=int(recognition_iterations))
    examples = recognition_dataset(seed=seed, settings=settings, examples=recognition_config.examples, jobs=jobs)
    if baseline:  # not quadratic in u: gradients from the baseline's engines (snnpb.baselines)
        from .baselines import recognise_baseline

        rec = recognise_baseline(net, examples, recognition_config, starts=recognition_starts)
    else:
        if recognition_starts is not None:
            raise ValueError(
                "recognition_starts is for the baselines; the sNNPB's recognition is exact (a quadratic in u)"
            )
        rec = recognise(net, examples, recognition_config)
    table = imitation_test(
        network_policy_for(net, rec.concept_vectors),
        ImitationConfig(scenes=scenes),
        seed=seed,
        settings=settings,
        jobs=jobs,
        progress="imitation test" if progress else None,
    )
    if block_name is not None:
        table.trained = trained_mask(block_name)
    meta = {
        "seed": seed,
        "scenes": scenes,
        "recognition_config": recognition_config.to_dict(),
        "recognition_converged_gap": rec.converged_gap,
        "recognition_method": rec.method,
        "recognition_budget": recognition_iterations is not None,
    }
    if rec.lowered_alpha:  # interactions whose alpha was over the rule's stability bound (recognition.stable_alpha)
        meta["recognition_lowered_alpha"] = rec.lowered_alpha
    if baseline:  # no exact optimum: how much E_c still fell over the last 10% of the iterations
        meta["recognition_converged_gap_meaning"] = "largest drop of an E_c over the last 10% of recognition iterations"
        meta["model"] = net.model
        if recognition_starts is not None:
            meta["recognition_starts"] = int(len(recognition_starts))
            meta["recognition_chosen_start"] = {it.label: int(k) for it, k in zip(rec.interactions, rec.chosen_start)}
    return Evaluation(table=table, recognition=rec, metadata=meta)


def evaluate_checkpoint(
    path,
    scenes: int = TEST_SCENES,
    seed: int | None = None,
    setup: str | None = None,
    jobs: int = 1,
    progress: bool = False,
    model: str | None = None,
    recognition_iterations: int | None = None,
) -> Evaluation:
    """evaluate_network for a saved network (any model); seed defaults to its training seed;
    recognition_iterations as for evaluate_network (None: converged recognition). The file is
    read once: checked (its block too) before any work, and its SHA-256 is that of the bytes evaluated."""
    net, u, meta, _, digest = read_checkpoint(path, setup=setup, model=model)
    check_trained_block(meta, len(u), path)
    seed = int(meta["seed"]) if seed is None else seed
    evaluation = evaluate_network(
        net,
        meta["block"],
        scenes=scenes,
        seed=seed,
        jobs=jobs,
        progress=progress,
        recognition_iterations=recognition_iterations,
    )
    evaluation.metadata.update(
        {
            "checkpoint": str(path),
            "checkpoint_sha256": digest,
            "block": meta["block"],
            "setup": meta["setup"],
            "train_seed": meta["seed"],
        }
    )
    return evaluation


def chance_table(
    scenes: int = TEST_SCENES, seed: int = 0, settings: EpisodeSettings = EpisodeSettings(), jobs: int = 1
) -> SuccessTable:
    """The floor of every table: the imitation test with a robot that never moves."""
    return imitation_test(still_policy_for, ImitationConfig(scenes=scenes), seed=seed, settings=settings, jobs=jobs)


def recognition_settings(model: str = "snnpb", recognition_iterations: int | None = None) -> dict:
    """The recognition settings `evaluate_network` uses for a model: converged by default, or
    stopped after `recognition_iterations` of the momentum rule (a recognition budget)."""
    if model == "snnpb":
        config = RecognitionConfig()
    else:
        from .baselines import baseline_recognition_config

        config = baseline_recognition_config(model)
    return (config if recognition_iterations is None else replace(config, iterations=recognition_iterations)).to_dict()


def evaluate_bytes(checkpoint: bytes, name: str, block_name, setup: str, model: str | None = None, **evaluation):
    """A sweep's evaluation of a trained network from its checkpoint's bytes: loaded and checked
    (`<name>.pt` in the messages; its block too), then `evaluate_network(**evaluation)` (restarts:
    the baselines' recognition also from each trained concept vector). Returns (the result's
    payload, the checkpoint's metadata, the SHA-256 of the bytes)."""
    net, u, meta, _ = load_checkpoint_bytes(checkpoint, name, setup=setup, model=model)
    check_trained_block(meta, len(u), f"{name}.pt")
    starts = u if evaluation.pop("restarts", False) else None
    payload = evaluate_network(net, block_name, recognition_starts=starts, **evaluation).to_json_dict()
    return payload, meta, checkpoint_sha256(checkpoint)
