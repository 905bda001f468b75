"""The command line: `python -m snnpb <command> ...` (see `python -m snnpb --help`).

Every command is also a Python function of the same name in this module (`data`,
`teacher_check`, ...), so a notebook can do what the command line does.

Every command checks its output paths before any work (`snnpb.validate.check_output`): not a
folder, in a folder that can be written, not one of its inputs; and seeds are 0..2**32 - 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .atomic import write_json
from .data import DataConfig, generate_dataset
from .executors import EXECUTORS, TasksFailed, check_executor  # torch-free
from .imitation import ImitationConfig, imitation_test, teacher_policy_for
from .interactions import ALL_INTERACTIONS, VALID_BLOCKS, block
from .paper import TEST_SCENES
from .setups import ENGINE_CHOICES, VALID_SETUPS  # torch-free
from .setups import MODELS as VALID_MODELS
from .validate import SEED_MAX, check_output, check_output_folder, check_seed, command_line


def data(block_name: str, out: str, seed: int = 0, jobs: int = 1, progress: bool = True):
    """Write the training dataset of a block (book/choices.md, Datasets) to `out` (.npz)."""
    interactions = block(block_name)
    check_seed(seed)
    check_output(out, "--out")  # fail before generating, not after
    dataset = generate_dataset(interactions, seed=seed, jobs=jobs, progress="teacher episodes" if progress else None)
    dataset.metadata["block"] = str(block_name)
    dataset.metadata["command"] = command_line("data", "--block", block_name, "--seed", seed, "--out", out)
    dataset.save(out)
    print(
        f"block {block_name}: {len(interactions)} interactions, {len(dataset.sequence_length)} sequences, "
        f"{len(dataset)} steps -> {out}"
    )
    return dataset


def teacher_check(
    json_path: str | None = None,
    scenes: int = TEST_SCENES,
    sequences: int = 120,
    seed: int = 0,
    jobs: int = 1,
    progress: bool = True,
) -> dict:
    """The teacher's mean episode lengths and its success table over all 36 interactions.

    Lengths come from the datasets (book/choices.md, Datasets) of every interaction (sequences per interaction), the
    table from the imitation test (book/choices.md, Imitation test) with the teacher as the policy."""
    check_seed(seed)
    check_output(json_path, "--json")
    per_colour = max(1, (sequences - sequences // 6) // 5)
    config = DataConfig(target_only=sequences - 5 * per_colour, per_dummy_colour=per_colour)
    dataset = generate_dataset(
        ALL_INTERACTIONS, seed=seed, config=config, jobs=jobs, progress="teacher episodes" if progress else None
    )
    table = imitation_test(
        teacher_policy_for,
        ImitationConfig(scenes=scenes),
        seed=seed,
        jobs=jobs,
        progress="imitation test" if progress else None,
    )
    result = {
        "mean_length": {
            "moveto": round(dataset.mean_length("moveto"), 2),
            "orientto": round(dataset.mean_length("orientto"), 2),
        },
        "paper_mean_length": {"moveto": 70, "orientto": 20},
        **{"cells": {k: {"success": v["success"]} for k, v in table.to_json_dict()["cells"].items()}},
        "min_success": round(float(np.nanmin(table.success)), 4),
        "scenes": scenes,
        "sequences_per_interaction": config.sequences_per_interaction,
        "seed": seed,
        "command": command_line(
            "teacher-check", "--scenes", scenes, "--seed", seed, *(["--json", json_path] if json_path else [])
        ),
    }
    print(
        f"mean episode length: moveto {result['mean_length']['moveto']:.1f} steps (paper ~70), orientto {result['mean_length']['orientto']:.1f} (paper ~20)"
    )
    print(table.format("teacher success (%) in the imitation test"))
    if json_path:
        write_json(json_path, result)
        print(f"-> {json_path}")
    return result


def train(
    block_name: str,
    setup: str,
    seed: int,
    out: str,
    iterations: int | None = None,
    optimiser: str = "paper",
    jobs: int = 1,
    progress: bool = True,
    model: str = "snnpb",
    engine: str = "auto",
):
    """Train one network (the sNNPB, or a baseline: model 'nnpb' / 'rnnpb') on a block with
    Algorithm 1 and save its checkpoint to `out`. iterations: None for the model's default.
    engine: "blocked" (the shipped networks') or "fused" (compiled, faster; the sNNPB only);
    "auto": fused where it can be built, else blocked (`engines.resolve_engine`; a baseline's
    is its own)."""
    from .engines import resolve_engine
    from .experiment import train_network
    from .learning import paper_train_config
    from .model import ModelConfig, check_setup
    from .reproduction import default_iterations

    block(block_name), check_setup(setup)
    iterations = iterations or default_iterations(model)
    check_seed(seed)
    check_output(out, "--out")
    if model == "snnpb":
        engine = resolve_engine(engine, ModelConfig(setup))
        flag = ["--engine", engine]  # written out: the default, auto, depends on the machine
    else:
        flag = ["--model", model]
    command = command_line(
        "train",
        *flag,
        "--block",
        block_name,
        "--setup",
        setup,
        "--seed",
        seed,
        "--iterations",
        iterations,
        "--optimiser",
        optimiser,
        "--out",
        out,
    )
    if model == "snnpb":
        config = paper_train_config(
            setup, iterations=iterations, optimiser=optimiser, seed=seed, progress=progress, engine=engine
        )
    else:
        from .baselines import baseline_train_config

        if optimiser != "paper":
            raise ValueError(f"the {model} baseline is trained with the paper's rule only (--optimiser paper)")
        if engine == "fused":  # auto: the baselines' own engine
            raise ValueError(f"the {model} baseline is trained with the blocked engine only (--engine blocked)")
        config = baseline_train_config(model, setup, iterations=iterations, seed=seed, threads=1, progress=progress)
    result = train_network(
        block_name, setup, seed, train_config=config, out=out, jobs=jobs, command=command, model=model
    )
    note = " (a deviation from the paper's rule)" if optimiser != "paper" else ""
    print(
        f"{'' if model == 'snnpb' else model + ' '}block {block_name} {setup} seed {seed}: {iterations} iterations of {result.metadata['optimiser']}{note}, "
        f"error {result.curve_error[0]:.4g} -> {result.final_error:.4g} in {result.metadata['seconds']:.0f} s -> {out}"
    )
    return result


def evaluate(
    checkpoint: str,
    json_path: str | None = None,
    scenes: int = TEST_SCENES,
    seed: int | None = None,
    jobs: int = 1,
    progress: bool = True,
    model: str | None = None,
    recognition_iterations: int | None = None,
) -> dict:
    """Recognise all 36 interactions and run the imitation test for a saved network (any model;
    `model`, when given, must be the checkpoint's). recognition_iterations: None for converged
    recognition (the default), N to stop the momentum rule after N iterations from u = 0 and
    test those concept vectors; the result says which ("recognition_budget", "recognition_config")."""
    from .experiment import evaluate_checkpoint

    if seed is not None:
        check_seed(seed)
    _check_checkpoint_file(checkpoint)
    check_output(json_path, "--json", inputs={"--checkpoint": checkpoint})
    if progress:  # recognition has no bar of its own: say what the quiet seconds are
        print(
            f"{checkpoint}: recognising the 36 interactions from fresh teacher examples "
            "(about 10 s on 2 cores), then the imitation test",
            file=sys.stderr,
            flush=True,
        )
    evaluation = evaluate_checkpoint(
        checkpoint,
        scenes=scenes,
        seed=seed,
        jobs=jobs,
        progress=progress,
        model=model,
        recognition_iterations=recognition_iterations,
    )
    payload = evaluation.to_json_dict()
    budget = [] if recognition_iterations is None else ["--recognition-iterations", recognition_iterations]
    payload["command"] = command_line(
        "evaluate",
        "--checkpoint",
        checkpoint,
        "--scenes",
        scenes,
        "--seed",
        payload["seed"],
        *budget,
        *(["--json", json_path] if json_path else []),
    )
    meta = evaluation.metadata
    how = (
        "converged recognition"
        if recognition_iterations is None
        else f"recognition stopped after {recognition_iterations} iterations"
    )
    print(
        evaluation.table.format(
            f"block {meta['block']} {meta['setup']} (trained seed {meta['train_seed']}), test seed {meta['seed']}, {how}: "
            "success (%), * = trained"
        )
    )
    if json_path:
        write_json(json_path, payload)
        print(f"-> {json_path}")
    return payload


def recognition_budget(
    blocks=("1", "2", "3", "4"),
    setups=("hue-linear",),
    seeds=(0, 1, 2),
    budgets=None,
    out: str | None = None,
    scenes: int = TEST_SCENES,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    break_lock: bool = False,
) -> list:
    """Re-evaluate the shipped networks with recognition stopped after each of `budgets`
    iterations (`snnpb.recognition_budget.run_budget`; default out: snnpb/pretrained/recognition-budget)."""
    from .recognition_budget import BUDGETS, run_budget
    from .reproduction import PRETRAINED

    for k in seeds:
        check_seed(k, "--seeds")
    folder = Path(out) if out is not None else PRETRAINED / "recognition-budget"
    check_output_folder(folder, "--out")
    missing = [
        p
        for p in (PRETRAINED / f"block{b}-{s}-seed{k}.pt" for s in setups for b in blocks for k in seeds)
        if not p.is_file()
    ]
    if missing:
        raise ValueError(
            f"no shipped network {missing[0].name}{f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''} in {PRETRAINED}"
        )
    written = run_budget(
        tuple(blocks),
        tuple(setups),
        tuple(seeds),
        tuple(budgets or BUDGETS),
        folder=folder,
        scenes=scenes,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=True,
        break_lock=break_lock,
    )
    print(f"{len(written)} result(s) written -> {folder}")
    return written


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line on stderr (exit code 2), like every other error of the CLI."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Help)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _Help(argparse.RawDescriptionHelpFormatter):
    """--help as written: the examples line by line, and every option's default after its help
    (unless the help says it already, or there is none: a required option, a flag, None)."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if action.required or default is None or default is False or default == argparse.SUPPRESS or "default" in text:
            return text
        shown = " ".join(map(str, default)) if isinstance(default, (list, tuple)) else default
        return f"{text} (default: {shown})"


def _command(sub, name: str, help: str, *examples: str):
    """A subcommand with its help line and its examples (shown by `python -m snnpb NAME --help`)."""
    lines = "\n".join(f"  python -m snnpb {name} {e}" for e in examples)
    return sub.add_parser(
        name,
        help=help,
        description=help[0].upper() + help[1:] + ".",
        epilog=f"example{'s' if len(examples) > 1 else ''}:\n{lines}",
    )


def _check_checkpoint_file(path: str) -> None:
    """One clear line for a --checkpoint that is no checkpoint (torch's own message is about pickles)."""
    import zipfile

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    if p.is_file() and not zipfile.is_zipfile(p):
        what = (
            " (this one is JSON: a result file? its checkpoint is the .pt file of the same name)"
            if p.read_bytes()[:1] in (b"{", b"[")
            else ""
        )
        raise ValueError(
            f"--checkpoint {path}: not a checkpoint; a checkpoint is the .pt file that "
            f"`python -m snnpb train` writes{what}"
        )


def scene_figure(out: str, seed: int = 3) -> Path:
    """Draw the README's picture (a scene and its retina) to `out`; returns the file written
    (`out` itself, or `out` + '.png' when `out` has no image suffix, as matplotlib does)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    check_seed(seed)
    suffix = Path(out).suffix.lower().lstrip(".")
    real = Path(out) if suffix in Figure().canvas.get_supported_filetypes() else Path(f"{out}.png")
    check_output(real, "--out")
    from .book.figures_world import scene_figure as draw

    draw(seed).savefig(real, dpi=80)
    print(f"-> {real}")
    return real


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="python -m snnpb",
        description="The sNNPB course kit (Sugita, Tani & Butz 2011).",
        epilog="examples:\n  python -m snnpb evaluate --checkpoint snnpb/pretrained/block4-hue-linear-seed0.pt --scenes 40\n"
        "  python -m snnpb train --block 1 --out runs/block1.pt\n"
        "  python -m snnpb COMMAND --help     (each command's options, defaults and an example)",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = _command(sub, "data", "write a block's training dataset (.npz)", "--block 1 --out data/block1.npz")
    d.add_argument(
        "--block",
        required=True,
        choices=VALID_BLOCKS,
        help="the training block (Blocks 1-4 of the paper; 4-hard: Block 4 with every orientto-blue withheld)",
    )
    d.add_argument("--seed", type=_seed, default=0, help="seed of the teacher's scenes")
    d.add_argument("--out", required=True, help="output .npz path")
    d.add_argument("--jobs", type=_positive, default=1, help="processes")

    t = _command(
        sub, "teacher-check", "teacher episode lengths and success table", "--scenes 40 --json runs/teacher.json"
    )
    t.add_argument("--json", dest="json_path", help="write the result as JSON here")
    t.add_argument("--scenes", type=_positive, default=TEST_SCENES, help="imitation scenes per interaction")
    t.add_argument("--sequences", type=_positive, default=120, help="teacher sequences per interaction for the lengths")
    t.add_argument("--seed", type=_seed, default=0, help="seed of the scenes")
    t.add_argument("--jobs", type=_positive, default=1, help="processes")

    tr = _command(
        sub,
        "train",
        "train an sNNPB on a block (Algorithm 1) and save a checkpoint",
        "--block 1 --out runs/block1.pt",
        "--block 3 --setup rgb-linear --seed 2 --out runs/b3-rgb-2.pt",
    )
    tr.add_argument(
        "--block",
        required=True,
        choices=VALID_BLOCKS,
        help="the training block (Blocks 1-4 of the paper; 4-hard: Block 4 with every orientto-blue withheld)",
    )
    tr.add_argument(
        "--setup",
        default="hue-linear",
        choices=VALID_SETUPS,
        help="the retina's code and the motor code (the paper's three set-ups)",
    )
    tr.add_argument("--seed", type=_seed, default=0, help="seed of the dataset and the initial weights")
    tr.add_argument("--out", required=True, help="checkpoint path (.pt)")
    tr.add_argument(
        "--iterations", type=_positive, default=None, help="default: 30,000 (sNNPB), the recorded choice for a baseline"
    )
    tr.add_argument(
        "--optimiser", default="paper", choices=("paper", "adam"), help="adam is a deviation from the paper"
    )
    tr.add_argument(
        "--model", default="snnpb", choices=VALID_MODELS, help="the sNNPB or a first-order baseline (snnpb.baselines)"
    )
    tr.add_argument("--jobs", type=_positive, default=1, help="processes for data generation")
    tr.add_argument(
        "--engine",
        default="auto",
        choices=ENGINE_CHOICES,
        help="fused: one compiled loop, faster, needs a C compiler; blocked: the shipped networks' engine; "
        "auto (default): fused where it can be built, else blocked (snnpb.engines)",
    )

    ev = _command(
        sub,
        "evaluate",
        "recognition + imitation test of a saved network",
        "--checkpoint snnpb/pretrained/block4-hue-linear-seed0.pt --scenes 40",
    )
    ev.add_argument(
        "--checkpoint", required=True, help="a network's .pt file (python -m snnpb train, snnpb/pretrained/)"
    )
    ev.add_argument("--scenes", type=_positive, default=TEST_SCENES, help="test scenes per interaction")
    ev.add_argument("--seed", type=_seed, default=None, help="test seed (default: the network's training seed)")
    ev.add_argument("--json", dest="json_path", help="write the result as JSON here")
    ev.add_argument("--jobs", type=_positive, default=1, help="processes")
    ev.add_argument(
        "--model", default=None, choices=VALID_MODELS, help="check that the checkpoint holds this model (default: any)"
    )
    _recognition_option(ev)

    rp = _command(
        sub,
        "reproduce",
        "train and evaluate every (block, setup, seed); resumable",
        "--blocks 1 --setups hue-linear --seeds 0 --out runs/repro --jobs 2",
    )
    rp.add_argument("--blocks", nargs="+", default=["1", "2", "3", "4"], choices=VALID_BLOCKS, help="training blocks")
    rp.add_argument("--setups", nargs="+", default=list(VALID_SETUPS), choices=VALID_SETUPS, help="set-ups")
    rp.add_argument("--seeds", nargs="+", type=_seed, default=[0, 1, 2], help="training seeds")
    rp.add_argument("--out", default=None, help="folder (default: snnpb/pretrained)")
    rp.add_argument("--iterations", type=_positive, default=None, help="default: each model's (30,000 for the sNNPB)")
    rp.add_argument("--scenes", type=_positive, default=TEST_SCENES, help="test scenes per interaction")
    rp.add_argument(
        "--jobs",
        type=_positive,
        default=None,
        help="--executor local: networks trained at once (default 1, in this process)",
    )
    rp.add_argument(
        "--model",
        nargs="+",
        default=["snnpb"],
        choices=VALID_MODELS,
        help="models to run (baselines: block<N>-<model>-<setup>-seed<K>)",
    )
    rp.add_argument(
        "--engine",
        default="auto",
        choices=ENGINE_CHOICES,
        help="the sNNPB's training engine: fused is faster, needs a C compiler, and gives other last bits than the shipped "
        "networks (blocked); auto (default): the engine of the networks already in --out, else fused where it can be built",
    )
    rp.add_argument(
        "--recognition-restarts",
        action="store_true",
        help="baselines only: re-evaluate trained networks with recognition restarted from their trained concept vectors (writes <out>/restarts/)",
    )
    _recognition_option(rp)
    _executor_options(rp)
    _break_lock_option(rp)

    sm = _command(sub, "summary", "rewrite SUMMARY.md of a results folder", "--out runs/repro")
    sm.add_argument("--out", default=None, help="folder (default: snnpb/pretrained)")

    w = _command(
        sub,
        "what-it-takes",
        "the free choices varied one at a time (book/15); resumable",
        "--variants pb-10 --blocks 3 --seeds 0 --out runs/wit",
        "--hard",
    )
    w.add_argument(
        "--variants", nargs="+", default=None, help="variant names (default: all; see snnpb.sensitivity.VARIANTS)"
    )
    w.add_argument(
        "--blocks",
        nargs="+",
        default=["1", "2", "3"],
        choices=["1", "2", "3", "4"],
        help="default 1 2 3; Block 4 for the variants that made Block 3 robust (pb-10, near-30, iterations-10k)",
    )
    w.add_argument("--seeds", nargs="+", type=_seed, default=[0, 1], help="training seeds")
    w.add_argument("--scenes", type=_positive, default=140, help="test scenes per interaction")
    w.add_argument(
        "--hard", action="store_true", help="also the harder Block 4 (all orientto-blue withheld), seeds 0-2"
    )
    w.add_argument(
        "--jobs",
        type=_positive,
        default=None,
        help="--executor local: networks run at once (default 1, in this process)",
    )
    w.add_argument(
        "--out",
        default=None,
        help="folder for the results and networks (default: runs/what-it-takes; "
        "the shipped grid is in snnpb/pretrained/what-it-takes)",
    )
    _recognition_option(w, " (the variants that set their own, recognition-30 and -100, are left out)")
    w.add_argument(
        "--test-seed-offset",
        type=_seed,
        default=0,
        metavar="D",
        help="test the network of seed K on test seed K + D (fresh recognition examples and scenes; "
        "writes block<N>-seed<K>-test<K+D>.json beside the first result; run it after the first run, "
        "which trains the networks); 0: test seed K",
    )
    _executor_options(w)
    _break_lock_option(w)

    rb = _command(
        sub,
        "recognition-budget",
        "re-evaluate the shipped networks with recognition stopped after N iterations (book/15); resumable",
        "--blocks 1 --seeds 0 --budgets 30 --out runs/budget",
    )
    rb.add_argument(
        "--blocks", nargs="+", default=["1", "2", "3", "4"], choices=["1", "2", "3", "4"], help="training blocks"
    )
    rb.add_argument("--setups", nargs="+", default=["hue-linear"], choices=VALID_SETUPS, help="set-ups")
    rb.add_argument("--seeds", nargs="+", type=_seed, default=[0, 1, 2], help="training seeds of the shipped networks")
    rb.add_argument(
        "--budgets",
        nargs="+",
        type=_positive,
        default=None,
        help="recognition iterations N (default: 10 30 100 300 1000 10000, the last = converged)",
    )
    rb.add_argument("--scenes", type=_positive, default=TEST_SCENES, help="test scenes per interaction")
    rb.add_argument(
        "--jobs",
        type=_positive,
        default=None,
        help="--executor local: evaluations run at once (default 1, in this process, its imitation test on two processes)",
    )
    rb.add_argument("--out", default=None, help="folder (default: snnpb/pretrained/recognition-budget)")
    _executor_options(rb)
    _break_lock_option(rb)

    f = _command(
        sub, "scene-figure", "draw the README's picture of a scene and its retina", "--out book/images/scene.png"
    )
    f.add_argument("--out", required=True, help="output image path (.png)")
    f.add_argument("--seed", type=_seed, default=3, help="seed of the scene drawn")
    return p


def _recognition_option(parser, more: str = "") -> None:
    parser.add_argument(
        "--recognition-iterations",
        type=_positive,
        default=None,
        metavar="N",
        help="stop recognition (the paper's momentum rule from u = 0) after N iterations and test those concept vectors "
        f"(default: converged recognition){more}",
    )


def _executor_options(parser) -> None:
    parser.add_argument(
        "--executor",
        default="local",
        choices=EXECUTORS,
        help="where the networks run: local (worker processes here, --jobs) or dask (a Dask cluster, --scheduler; docs/clusters.md)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="--executor dask: the scheduler's address, e.g. tcp://host:8786",
    )


def _break_lock_option(parser) -> None:
    parser.add_argument(
        "--break-lock",
        action="store_true",
        help="take over the folder's lock (.snnpb-lock) left by a run on another host or container "
        "that has ended; a lock of this machine whose run is gone is taken over without it",
    )


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a seed (an integer from 0 to {SEED_MAX}), got {text!r}") from None
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"expected a seed from 0 to {SEED_MAX}, got {value}")
    return value


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "data":
            data(args.block, args.out, seed=args.seed, jobs=args.jobs)
        elif args.command == "teacher-check":
            teacher_check(args.json_path, scenes=args.scenes, sequences=args.sequences, seed=args.seed, jobs=args.jobs)
        elif args.command == "train":
            train(
                args.block,
                args.setup,
                args.seed,
                args.out,
                iterations=args.iterations,
                optimiser=args.optimiser,
                jobs=args.jobs,
                model=args.model,
                engine=args.engine,
            )
        elif args.command == "evaluate":
            evaluate(
                args.checkpoint,
                args.json_path,
                scenes=args.scenes,
                seed=args.seed,
                jobs=args.jobs,
                model=args.model,
                recognition_iterations=args.recognition_iterations,
            )
        elif args.command == "reproduce":
            from .reproduction import PRETRAINED, reproduce

            check_executor(args.executor, args.scheduler, args.jobs)
            if args.recognition_restarts:
                from .reproduction import evaluate_restarts

                if "snnpb" in args.model:
                    raise ValueError(
                        "--recognition-restarts is for the baselines (--model nnpb rnnpb); the sNNPB's recognition is exact"
                    )
                if args.recognition_iterations is not None or args.executor != "local":
                    raise ValueError(
                        "--recognition-restarts runs here, with the baselines' own recognition: "
                        "leave out --recognition-iterations and --executor dask"
                    )
                check_output_folder(args.out or PRETRAINED, "--out")
                evaluate_restarts(
                    args.blocks,
                    args.setups,
                    args.seeds,
                    args.model,
                    args.out or PRETRAINED,
                    scenes=args.scenes,
                    break_lock=args.break_lock,
                )
            else:
                reproduce(
                    args.blocks,
                    args.setups,
                    args.seeds,
                    args.out or PRETRAINED,
                    jobs=args.jobs or 1,
                    iterations=args.iterations,
                    scenes=args.scenes,
                    models=args.model,
                    executor=args.executor,
                    scheduler=args.scheduler,
                    recognition_iterations=args.recognition_iterations,
                    engine=args.engine,
                    break_lock=args.break_lock,
                )
        elif args.command == "summary":
            from .reproduction import PRETRAINED, write_summary

            folder = Path(args.out or PRETRAINED)
            if not folder.is_dir():
                raise ValueError(f"--out {folder} is not a folder of results")
            check_output_folder(folder, "--out")
            written = write_summary(folder)
            print(f"wrote {written}: the tables of the {len(list(folder.glob('*.json')))} result files in {folder}")
        elif args.command == "what-it-takes":
            from .sensitivity import DEFAULT_OUT, run_grid, run_hard, variants_for

            check_executor(args.executor, args.scheduler, args.jobs)
            chosen = variants_for(args.variants, args.recognition_iterations)
            out = args.out or DEFAULT_OUT
            check_output_folder(out, "--out")
            where = {
                "jobs": args.jobs or 1,
                "executor": args.executor,
                "scheduler": args.scheduler,
                "recognition_iterations": args.recognition_iterations,
                "break_lock": args.break_lock,
            }
            run_grid(
                chosen,
                args.blocks,
                args.seeds,
                scenes=args.scenes,
                folder=out,
                test_offset=args.test_seed_offset,
                **where,
            )
            if args.hard:
                run_hard(folder=out, **where)
        elif args.command == "recognition-budget":
            check_executor(args.executor, args.scheduler, args.jobs)
            recognition_budget(
                args.blocks,
                args.setups,
                args.seeds,
                args.budgets,
                args.out,
                scenes=args.scenes,
                jobs=args.jobs or 1,
                executor=args.executor,
                scheduler=args.scheduler,
                break_lock=args.break_lock,
            )
        elif args.command == "scene-figure":
            scene_figure(args.out, seed=args.seed)
    except TasksFailed as e:  # some networks failed, the others finished: each was reported as it failed
        print(f"python -m snnpb {args.command}: error: {e}", file=sys.stderr)
        return 1
    except (ValueError, FileNotFoundError, OSError, FloatingPointError) as e:
        print(f"python -m snnpb {args.command}: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
