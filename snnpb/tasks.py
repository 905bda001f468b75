"""The work of the sweeps' items, run wherever the executor puts it (`snnpb.executors`): pure
functions from plain settings (a spec) and, for an evaluation, a checkpoint's bytes, to the files
they make, {name relative to the sweep's folder: bytes}. Each calls `executors.check_kit_version`
first, works in a private temporary folder and never writes into the results folder; the sweep's
client checks and writes what comes back (`sweep.take`). Training is Algorithm 1
(`experiment.train_network`), evaluation the recognition and imitation test (`experiment.evaluate_bytes`).
"""

from __future__ import annotations

import time
from pathlib import Path

from .findings import CONVERGED
from .interactions import block
from .results import CHECKPOINT_DEFAULTS, GRID_SETUP, RESULT_DEFAULTS, grid_result_name, network_name
from .validate import RESULT_FORMAT, command_line

BUDGET_SETTINGS = (
    "format_version",
    "network",
    "recognition_iterations",
    "eval_seed",
    "scenes",
)  # a budget result's head, from its spec


# --- the reproduction (snnpb.reproduction) --------------------------------------------------------


def train_network_task(spec: dict, threads: int = 1, progress: bool = False) -> dict[str, bytes]:
    """Train one network (Algorithm 1, the paper's rule) in a private temporary folder:
    {'<name>.pt': the checkpoint's bytes}. A pure function of spec (`network_spec`)."""
    import tempfile

    from .executors import check_kit_version
    from .experiment import train_network
    from .learning import paper_train_config

    check_kit_version(spec["kit_version"])
    block_name, setup, seed, model, iterations = (spec[k] for k in ("block", "setup", "seed", "model", "iterations"))
    name, engine = network_name(block_name, setup, seed, model), spec["engine"]
    flag = f" --engine {engine}" if model == "snnpb" else f" --model {model}"
    command = (
        f"python -m snnpb train{flag} --block {block_name} --setup {setup} --seed {seed} "
        f"--iterations {iterations} --out {name}.pt"
    )
    if model == "snnpb":
        config = paper_train_config(
            setup, iterations=iterations, seed=seed, threads=threads, progress=progress, engine=engine
        )
    else:
        from .baselines import baseline_train_config

        config = baseline_train_config(model, setup, iterations=iterations, seed=seed, threads=1, progress=progress)
    with tempfile.TemporaryDirectory(prefix="snnpb-train-") as tmp:
        ckpt = Path(tmp) / f"{name}.pt"
        train_network(block_name, setup, seed, train_config=config, out=str(ckpt), command=command, model=model)
        return {ckpt.name: ckpt.read_bytes()}


def evaluate_network_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """Recognition and the imitation test of one trained network, given its checkpoint's bytes:
    {'<name>.json': the result's bytes}. A pure function of spec and the checkpoint."""
    from .executors import check_kit_version, json_bytes
    from .experiment import evaluate_bytes

    check_kit_version(spec["kit_version"])
    b, setup, seed, model, scenes, n = (
        spec[k] for k in ("block", "setup", "seed", "model", "scenes", "recognition_iterations")
    )
    name, budget = network_name(b, setup, seed, model), "" if n is None else f" --recognition-iterations {n}"
    payload, meta, digest = evaluate_bytes(
        checkpoint, name, b, setup, model, scenes=scenes, seed=seed, jobs=jobs, recognition_iterations=n
    )
    payload.update(
        {
            "network": name,
            "block": str(b),
            "setup": setup,
            "train_seed": seed,
            "result_format": RESULT_FORMAT,
            "final_training_error": meta["final_error"],
            "iterations": meta["iterations"],
            "optimiser": meta["optimiser"],
            "checkpoint_sha256": digest,
            "command": f"python -m snnpb evaluate --checkpoint {name}.pt --scenes {scenes} --seed {seed}{budget} "
            f"--json {name}.json",
        }
    )
    if model != "snnpb":
        payload.update(
            {"model": model, "train_seconds": meta.get("seconds"), "iterations_choice": meta.get("iterations_choice")}
        )
    elif (
        meta.get("engine", CHECKPOINT_DEFAULTS["engine"]) != RESULT_DEFAULTS["engine"]
    ):  # the blocked engine's results stay as they were
        payload["engine"] = meta["engine"]
    return {f"{name}.json": json_bytes(payload)}


def restart_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """One trained baseline re-evaluated with recognition restarted from zero and from each of its
    trained concept vectors (`baselines.recognise_baseline`): {'<name>.json': the result's bytes}."""
    from .executors import json_bytes
    from .experiment import evaluate_bytes

    b, setup, k, m, name = (spec[key] for key in ("block", "setup", "seed", "model", "network"))
    payload, _, digest = evaluate_bytes(
        checkpoint, name, b, setup, m, scenes=spec["scenes"], seed=k, jobs=jobs, restarts=True
    )
    payload.update(
        {
            "network": name,
            "block": str(b),
            "setup": setup,
            "train_seed": k,
            "model": m,
            "result_format": RESULT_FORMAT,
            "checkpoint_sha256": digest,
            "recognition": "restarts: from zero and from each trained concept vector "
            "(a deviation from the paper's protocol)",
            "command": command_line(
                "reproduce", "--model", m, "--blocks", b, "--setups", setup, "--seeds", k, "--recognition-restarts"
            ),
        }
    )
    return {f"{name}.json": json_bytes(payload)}


# --- the what-it-takes grid (snnpb.sensitivity) ---------------------------------------------------


def _variant_head(spec: dict) -> dict:
    v = spec["variant"]
    return {
        "variant": v.name,
        "description": v.description,
        "block": spec["block"],
        "setup": GRID_SETUP,
        "train_seed": spec["seed"],
        "overrides": v.overrides(),
        "result_format": RESULT_FORMAT,
        "command": spec["command"],
    }


def train_variant_task(spec: dict, progress: bool = False) -> dict[str, bytes]:
    """Train one grid network under its variant in a private temporary folder: {'<variant>/<name>.pt':
    bytes}, or, if the training diverged, {'<variant>/block<N>-seed<K>.json': the diverged result}."""
    import tempfile

    from .checkpoint import save_result
    from .executors import check_kit_version, json_bytes
    from .experiment import train_network
    from .learning import TrainingDiverged, paper_train_config
    from .model import ModelConfig

    check_kit_version(spec["kit_version"])
    v, block_name, seed = spec["variant"], spec["block"], spec["seed"]
    t0 = time.perf_counter()
    config = paper_train_config(GRID_SETUP, seed=seed, threads=1, progress=progress, **v.train)
    try:
        result = train_network(
            block_name,
            GRID_SETUP,
            seed,
            train_config=config,
            model_config=ModelConfig(GRID_SETUP, **v.model),
            settings=v.settings(),
        )
    except TrainingDiverged as e:
        payload = {**_variant_head(spec), "diverged": str(e), "seconds": round(time.perf_counter() - t0, 1)}
        return {f"{v.name}/block{block_name}-seed{seed}.json": json_bytes(payload)}
    result.metadata.update({"variant": v.name, "overrides": v.overrides()})
    with tempfile.TemporaryDirectory(prefix="snnpb-train-") as tmp:
        ckpt = Path(tmp) / "network.pt"
        save_result(str(ckpt), result, block_name, [it.label for it in block(block_name)], command=spec["command"])
        return {f"{v.name}/{network_name(block_name, GRID_SETUP, seed)}.pt": ckpt.read_bytes()}


def evaluate_variant_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """Evaluate one grid network (its checkpoint's bytes) under its variant's settings:
    {'<variant>/block<N>-seed<K>.json': bytes}."""
    from .executors import check_kit_version, json_bytes
    from .experiment import evaluate_bytes

    check_kit_version(spec["kit_version"])
    v, b, k, t0 = spec["variant"], spec["block"], spec["seed"], time.perf_counter()
    evaluation, meta, digest = evaluate_bytes(
        checkpoint,
        f"{v.name}/{network_name(b, GRID_SETUP, k)}",
        b,
        GRID_SETUP,
        scenes=spec["scenes"],
        seed=spec.get("test_seed", k),
        recognition_config=v.recognition_config(),
        settings=v.settings(),
        jobs=jobs,
        recognition_iterations=spec["recognition_iterations"],
    )
    seconds = (
        time.perf_counter() - t0 + (meta.get("seconds", 0.0) if v.retrains else 0.0)
    )  # training (where retrained) and evaluation
    payload = {
        **_variant_head(spec),
        **evaluation,
        "final_training_error": meta["final_error"],
        "iterations": meta["iterations"],
        "seconds": round(seconds, 1),
        "checkpoint_sha256": digest,
    }
    name = grid_result_name(b, k, spec.get("test_seed", k) - k)
    return {f"{v.name}/{name}": json_bytes(payload)}


# --- the recognition budget (snnpb.recognition_budget) ---------------------------------------------


def budget_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """One network re-evaluated with recognition stopped after spec["recognition_iterations"]
    iterations, on the evaluation seed: {'<network>/n<N>.json': the result's bytes}. A pure
    function of spec and the checkpoint's bytes (it runs wherever the executor puts it)."""
    from .executors import check_kit_version, json_bytes
    from .experiment import evaluate_bytes

    check_kit_version(spec["kit_version"])
    name, n, b, setup, seed, scenes = (
        spec[k] for k in ("network", "recognition_iterations", "block", "setup", "train_seed", "scenes")
    )
    evaluation, _, digest = evaluate_bytes(
        checkpoint,
        name,
        b,
        setup,
        scenes=scenes,
        seed=spec["eval_seed"],
        jobs=jobs,
        recognition_iterations=None if n == CONVERGED else n,
    )  # N < 10,000: "recognition_budget": true
    payload = {
        **{k: spec[k] for k in BUDGET_SETTINGS},
        "checkpoint_sha256": digest,
        "block": b,
        "setup": setup,
        "train_seed": seed,
        **evaluation,
        "recognition": "converged (the default)"
        if n == CONVERGED
        else f"momentum rule from u = 0, stopped after {n} iterations",
        "command": f"python -m snnpb recognition-budget --blocks {b} --setups {setup} --seeds {seed} --budgets {n} "
        f"--scenes {scenes}",
    }
    return {f"{name}/n{n}.json": json_bytes(payload)}
