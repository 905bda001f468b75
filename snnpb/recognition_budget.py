"""The recognition budget: how many iterations of the paper's momentum rule recognition gets.

The paper fits each concept vector by back-propagating the averaged output error with the weights
frozen, "as during learning", but gives no iteration count. The shipped tables let recognition
converge (10,000 iterations from u = 0; the exact optimum is computed beside it to show that it
has). This module re-evaluates the shipped networks, without retraining, with recognition stopped
after N iterations of the same rule from u = 0, for every block and setup, on a fresh evaluation
seed (`EVAL_SEED_OFFSET`), and asks one question: is there one N, chosen once for all blocks, under
which all four findings of the paper hold at once?

The score that picks N was declared before any result was looked at (`CRITERIA`, `score`):
  1. the number of the seven findings below met by the mean of the three hue-linear networks;
  2. ties: the number of cells, over all four blocks and three setups, within the noise of the
     paper's tables (`reproduction.against_paper`);
  3. still tied: the larger N (closer to the converged default).
The success criterion of the imitation test is never changed, and nothing is tuned per block.

Results: one JSON per (network, N) in `<folder>/<network>/n<N>.json`, written atomically; a run
resumes where it stopped, and stops at a finished file made with other settings (scenes, seed, N,
or another checkpoint under the network's name: each file records its checkpoint's SHA-256). A run
holds the folder's lock (`snnpb.folder_lock`) and checks each file again just before writing it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .interactions import COLOURS, ROW_NAMES

BUDGETS = (10, 30, 100, 300, 1000, 10_000)  # recognition iterations; 10,000 is the converged default
CONVERGED = 10_000  # the shipped recognition (RecognitionConfig's default): converged, see book/02
EVAL_SEED_OFFSET = 100  # evaluation seed = training seed + 100: examples and scenes the shipped tables never saw
SCENES = 280  # imitation scenes per interaction, as the shipped tables
FORMAT_VERSION = 2  # of the result files; a file of another version is finished work of other settings (2: records checkpoint_sha256)
CYAN, ROW = COLOURS.index("cyan"), {name: r for r, name in enumerate(ROW_NAMES)}


@dataclass(frozen=True)
class Criterion:
    """One finding of the paper as a threshold on a (6, 6) mean success table [percent]."""

    name: str  # what it says, in words
    block: str  # the block whose table it reads
    metric: str  # key of `finding_metrics`
    at_least: float | None = None  # the metric must be >= this ...
    at_most: float | None = None  # ... or <= this
    short: str = ""  # a short label for tables and legends

    def met(self, value: float) -> bool:
        if self.at_least is not None:
            return value >= self.at_least
        return value <= self.at_most


CRITERIA = (  # declared before the sweep ran; hue-linear, mean of three seeds
    Criterion("Block 1 learns its one interaction", "1", "trained", at_least=80, short="B1 trained cell"),
    Criterion("Block 1 barely transfers to cyan at +-30 deg", "1", "cyan +-30", at_most=35, short="B1 cyan ±30°"),
    Criterion("Block 1 does not move to objects", "1", "moveto", at_most=5, short="B1 moveto row"),
    Criterion("Block 2 learns moveto-cyan", "2", "trained", at_least=80, short="B2 trained cell"),
    Criterion("Block 2 transfers little to the other colours", "2", "moveto others", at_most=40, short="B2 other colours"),
    Criterion("Block 3 recombines: untrained moveto", "3", "moveto untrained", at_least=75, short="B3 untrained moveto"),
    Criterion("Block 4 composes: untrained cells", "4", "untrained", at_least=80, short="B4 untrained"),
)


def finding_metrics(table, block_name) -> dict:
    """The numbers [percent] the criteria of one block read from a (6, 6) success table."""
    from .interactions import trained_mask

    t = 100 * np.asarray(table, dtype=float)
    b = str(block_name)
    trained = trained_mask(b)
    out = {"trained": float(t[trained].mean()), "untrained": float(t[~trained].mean())}
    if b == "1":
        out["cyan +-18"] = float(t[[ROW["orient-18"], ROW["orient+18"]], CYAN].mean())
        out["cyan +-30"] = float(t[[ROW["orient-30"], ROW["orient+30"]], CYAN].mean())
        out["moveto"] = float(t[ROW["moveto"]].mean())
    if b == "2":
        out["moveto others"] = float(np.delete(t[ROW["moveto"]], CYAN).mean())
    if b == "3":
        out["moveto untrained"] = float(t[ROW["moveto"]][~trained[ROW["moveto"]]].mean())
    return out


def result_path(folder, network: str, iterations: int) -> Path:
    return Path(folder) / network / f"n{iterations}.json"


def _settings(network: str, iterations: int, eval_seed: int, scenes: int, checkpoint_sha256: str) -> dict:
    """What a result file must hold to count as the one asked for (and what budget_task writes)."""
    return {"format_version": FORMAT_VERSION, "network": network, "recognition_iterations": iterations,
            "eval_seed": eval_seed, "scenes": scenes, "checkpoint_sha256": checkpoint_sha256}


def _is_done(path: Path, settings: dict) -> bool:
    """`validate.finished` for one budget result: valid cells, exactly `settings` (the checkpoint's
    SHA-256 among them)."""
    from .validate import check_cells, finished

    return finished(path, settings, check_cells, again="evaluating again")


def run_budget(blocks=("1", "2", "3", "4"), setups=("hue-linear",), seeds=(0, 1, 2), budgets=BUDGETS,
               folder=None, scenes: int = SCENES, jobs: int = 2, pretrained=None, executor: str = "local",
               scheduler: str | None = None, progress: bool = False, break_lock: bool = False) -> list[Path]:
    """Re-evaluate each shipped network with every recognition budget; returns the files written.

    Every (network, N) is one task of `snnpb.executors`: with executor 'local', `jobs` of them at
    once in worker processes (jobs 1: one at a time here, its imitation test on two processes);
    with 'dask', on the workers of the scheduler at `scheduler`. The results do not depend on
    where they ran. Raises executors.TasksFailed at the end if some failed (the others are written).
    Holds the folder's lock while it runs (`snnpb.folder_lock`; break_lock: --break-lock)."""
    from .executors import check_executor
    from .folder_lock import folder_lock
    from .reproduction import PRETRAINED

    check_executor(executor, scheduler)
    folder = Path(folder) if folder is not None else PRETRAINED / "recognition-budget"
    pretrained = Path(pretrained) if pretrained is not None else PRETRAINED
    with folder_lock(folder, break_lock):
        return _run_budget(blocks, setups, seeds, budgets, folder, scenes, jobs, pretrained, executor, scheduler,
                           progress)


def _run_budget(blocks, setups, seeds, budgets, folder: Path, scenes: int, jobs: int, pretrained: Path, executor: str,
                scheduler, progress: bool) -> list[Path]:
    """run_budget's work, with the folder's lock held."""
    from . import __version__
    from .checkpoint import checkpoint_sha256
    from .executors import Task, run_tasks
    from .reproduction import network_name

    here = executor == "local" and jobs <= 1
    written, tasks = [], []
    for setup in setups:
        for b in blocks:
            for seed in seeds:
                name = network_name(b, setup, seed)
                checkpoint = (pretrained / f"{name}.pt").read_bytes()  # read once for all its budgets
                digest = checkpoint_sha256(checkpoint)
                settings = {n: _settings(name, n, seed + EVAL_SEED_OFFSET, scenes, digest) for n in budgets}
                todo = [n for n in budgets if not _is_done(result_path(folder, name, n), settings[n])]
                for n in todo:
                    spec = {**settings[n], "block": b, "setup": setup, "train_seed": seed, "kit_version": __version__}
                    tasks.append(Task(f"{name} N={n}", budget_task, (spec, checkpoint, 2 if here else 1),
                                      lambda files, spec=spec: _take_budget(folder, spec, files, written), "evaluate"))
    run_tasks(tasks, executor=executor, jobs=jobs, scheduler=scheduler, progress=progress, desc="recognition budget")
    return written


def budget_task(spec: dict, checkpoint: bytes, jobs: int = 1) -> dict[str, bytes]:
    """One network re-evaluated with recognition stopped after spec["recognition_iterations"]
    iterations, on the evaluation seed: {'<network>/n<N>.json': the result's bytes}. A pure
    function of spec and the checkpoint's bytes (it runs wherever the executor puts it)."""
    from .checkpoint import checkpoint_sha256, load_checkpoint_bytes
    from .executors import check_kit_version, json_bytes
    from .experiment import evaluate_network
    from .validate import check_trained_block

    check_kit_version(spec["kit_version"])
    name, n, b, setup, seed, scenes = (spec[k] for k in ("network", "recognition_iterations", "block", "setup", "train_seed", "scenes"))
    net, u, meta, _ = load_checkpoint_bytes(checkpoint, name, setup=setup)
    check_trained_block(meta, len(u), f"{name}.pt")
    evaluation = evaluate_network(net, b, scenes=scenes, seed=spec["eval_seed"], jobs=jobs,
                                  recognition_iterations=None if n == CONVERGED else n)  # N < 10,000: "recognition_budget": true
    payload = {**_settings(name, n, spec["eval_seed"], scenes, checkpoint_sha256(checkpoint)), "block": b, "setup": setup, "train_seed": seed, **evaluation.to_json_dict(),
               "recognition": "converged (the default)" if n == CONVERGED else f"momentum rule from u = 0, stopped after {n} iterations",
               "command": f"python -m snnpb recognition-budget --blocks {b} --setups {setup} --seeds {seed} --budgets {n} --scenes {scenes}"}
    return {f"{name}/n{n}.json": json_bytes(payload)}


def _take_budget(folder: Path, spec: dict, files: dict, written: list) -> str:
    """Client side of budget_task: check the result (valid cells, the settings asked for), write
    it atomically; the done line."""
    import json

    from .executors import expect_files, write_bytes
    from .folder_lock import check_writer
    from .validate import check_cells, mismatches

    name, n = spec["network"], spec["recognition_iterations"]
    key = f"{name}/n{n}.json"
    data = expect_files(files, [key])[key]
    payload = json.loads(data)
    check_cells(payload, f"the result made for {key}")
    settings = _settings(name, n, spec["eval_seed"], spec["scenes"], spec["checkpoint_sha256"])
    bad = mismatches(payload, settings)
    if bad:
        raise ValueError(f"the result made for {key} does not hold what was asked: {', '.join(bad)}")
    path = result_path(folder, name, n)
    check_writer(folder)
    _is_done(path, settings)  # a file made meanwhile with other settings: ValueError naming it, not overwritten
    path.parent.mkdir(parents=True, exist_ok=True)
    written.append(write_bytes(path, data))
    mean = 100 * np.nanmean([c["success"] for c in payload["cells"].values()])
    return f"{name} N={n}: mean success {mean:.0f}%"


def load_budget_tables(folder=None, setups=("hue-linear", "rgb-linear", "hue-gaussian"), blocks=("1", "2", "3", "4"),
                       seeds=(0, 1, 2), budgets=BUDGETS) -> dict:
    """{(block, setup, N): {seed: (6, 6) success}} of every finished result."""
    from .reproduction import PRETRAINED, cells_to_table, network_name
    from .validate import check_cells, read_json

    folder = Path(folder) if folder is not None else PRETRAINED / "recognition-budget"
    out = {}
    for setup in setups:
        for b in blocks:
            for n in budgets:
                tables = {}
                for seed in seeds:
                    path = result_path(folder, network_name(b, setup, seed), n)
                    if path.exists():
                        payload = read_json(path)
                        check_cells(payload, path)
                        tables[seed] = cells_to_table(payload)
                if tables:
                    out[(b, setup, n)] = tables
    return out


def criteria_table(tables: dict, budgets=BUDGETS, setup: str = "hue-linear") -> list[dict]:
    """Per N: every criterion's value (mean over seeds of the block's table) and whether it is met."""
    rows = []
    for n in budgets:
        row = {"iterations": n, "values": {}, "met": {}}
        for c in CRITERIA:
            seeds = tables.get((c.block, setup, n))
            if not seeds:
                continue
            value = finding_metrics(np.mean(list(seeds.values()), axis=0), c.block)[c.metric]
            row["values"][c.name], row["met"][c.name] = value, c.met(value)
        rows.append(row)
    return rows


def within_paper_noise(tables: dict, n: int, setups=("hue-linear", "rgb-linear", "hue-gaussian"), blocks=("1", "2", "3", "4")) -> int | None:
    """The tie-break: cells within the noise of the paper's tables at budget N, over every block and
    setup that has results (reproduction.against_paper); None if none has."""
    from .reproduction import against_paper

    total, any_ = 0, False
    for setup in setups:
        for b in blocks:
            seeds = tables.get((b, setup, n))
            if seeds:
                vs = against_paper({(b, setup): seeds}, b, setup)
                if vs is not None:
                    total, any_ = total + vs["within"], True
    return total if any_ else None


def score(tables: dict, budgets=BUDGETS) -> list[dict]:
    """The declared score of every N: (criteria met, cells within the paper's noise, N)."""
    rows = criteria_table(tables, budgets)
    for row in rows:
        row["criteria_met"] = sum(row["met"].values())
        row["criteria_known"] = len(row["met"])
        row["within_paper_noise"] = within_paper_noise(tables, row["iterations"])
    return rows


def choose(tables: dict, budgets=BUDGETS) -> dict:
    """The N with the best declared score: most criteria met, then most cells within the paper's
    noise, then the larger N. Complete only when every criterion is known for every N."""
    rows = [r for r in score(tables, budgets) if r["criteria_known"] == len(CRITERIA)]
    if not rows:
        raise ValueError("no budget has results for all seven criteria yet: run `python -m snnpb recognition-budget`")
    best = max(rows, key=lambda r: (r["criteria_met"], r["within_paper_noise"] or 0, r["iterations"]))
    failed = [name for name, ok in best["met"].items() if not ok]
    why = (f"{best['criteria_met']} of {len(CRITERIA)} findings met at N = {best['iterations']} (hue-linear, mean of three seeds, "
           f"fresh evaluation seed), {best['within_paper_noise']} cells within the paper's noise over all blocks and setups"
           + (f"; not met: {'; '.join(failed)}" if failed else "; every finding met"))
    return {"iterations": best["iterations"], "why": why, "score": best}


CHOICE_FILE = "recognition-choice.json"  # in snnpb/pretrained: the N the declared score picked


def write_choice(folder=None, out=None) -> Path:
    """Score the finished sweep in `folder` and write {"iterations": N, "why": ..., "score": ...}
    to `out` (default snnpb/pretrained/recognition-choice.json)."""
    from .atomic import write_json
    from .reproduction import PRETRAINED

    choice = choose(load_budget_tables(folder))
    choice["command"] = "python -m snnpb recognition-budget --setups hue-linear rgb-linear hue-gaussian  (then snnpb.recognition_budget.write_choice())"
    return write_json(Path(out) if out is not None else PRETRAINED / CHOICE_FILE, choice)


def load_choice(path=None) -> dict:
    """The shipped recognition choice (`write_choice`)."""
    from .reproduction import PRETRAINED

    from .validate import read_json

    return read_json(Path(path or PRETRAINED / CHOICE_FILE))


def criteria_rows(tables: dict, setup: str = "hue-linear", short: bool = False) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the criteria table: one row per finding (its threshold, the paper's value,
    ours at each N [percent], a check mark where met), then the count met and the tie-break per N.
    short: a table that fits a page column (short labels, the threshold in the label, the values
    that meet their criterion in bold)."""
    from .paper import paper_table

    scored = score(tables)
    budgets = [("conv." if r["iterations"] == CONVERGED else str(r["iterations"])) for r in scored]
    header = (["finding, needs / N:", "paper"] if short else ["finding", "needs", "paper"]) + budgets
    rows = []
    for c in CRITERIA:
        need = f"≥ {c.at_least:.0f}" if c.at_least is not None else f"≤ {c.at_most:.0f}"
        paper = f"{finding_metrics(paper_table(c.block, setup), c.block)[c.metric]:.0f}"
        if short:  # met: in bold
            ours = [(f"**{r['values'][c.name]:.0f}**" if r["met"][c.name] else f"{r['values'][c.name]:.0f}") if c.name in r["values"] else "-" for r in scored]
        else:
            ours = [f"{r['values'][c.name]:.0f} ({'yes' if r['met'][c.name] else 'no'})" if c.name in r["values"] else "-" for r in scored]
        rows.append(([f"{c.short} {need.replace(' ', '')}", paper] if short else [c.name, need, paper]) + ours)
    met = [f"**{r['criteria_met']}**" for r in scored]
    noise = ["-" if r["within_paper_noise"] is None else str(r["within_paper_noise"]) for r in scored]
    rows.append((["**findings met** (7)", ""] if short else ["**findings met**", "7", ""]) + met)
    rows.append((["within paper's noise", ""] if short else ["cells within the paper's noise", "", ""]) + noise)
    return header, rows


def criteria_markdown(tables: dict, setup: str = "hue-linear") -> str:
    """criteria_rows as a Markdown table (SUMMARY.md)."""
    header, rows = criteria_rows(tables, setup)
    lines = ["| " + " | ".join(header) + " |", "|---|---|" + "---:|" * (len(header) - 2)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def summary_section(folder=None) -> list[str]:
    """Markdown lines for SUMMARY.md: every criterion at every budget, then the chosen N's mean tables."""
    from .reproduction import _summary_sections

    tables = load_budget_tables(folder)
    if not tables:
        return []
    lines = ["# Recognition budget", "",
             "The shipped networks re-evaluated on a fresh seed (training seed + 100) with recognition stopped after N",
             "iterations of the paper's momentum rule from u = 0 (`python -m snnpb recognition-budget`); 10,000 is the",
             "converged default. The findings (hue-linear, mean of three seeds; met: yes / no):", ""]
    lines += criteria_markdown(tables).splitlines() + [""]
    try:
        choice = choose(tables)
    except ValueError:
        return lines
    n = choice["iterations"]
    lines += [f"Chosen by the declared score: N = {n}. {choice['why']}.", ""]
    at_n = {(b, s): seeds for (b, s, k), seeds in tables.items() if k == n}
    lines += _summary_sections(at_n, f"recognition N = {n}, fresh seed: ")
    return lines
