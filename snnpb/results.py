"""The results store: where a folder's checkpoints and result files are, what they are named, and
how they are read, each file validated on every read (the success tables of Figs. 5-8, the still
robot's chance tables, the what-it-takes grid's and the recognition budget's results).

A reader takes only the files a sweep writes, under the names `network_name` gives, and each must
hold what its name says (`read_network_result`): a copy or a re-evaluation beside them under
another name is never read. `PRETRAINED` is the shipped folder.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .interactions import ALL_INTERACTIONS
from .paper import TEST_SCENES
from .setups import BASELINE_MODELS
from .setups import VALID_SETUPS as SETUPS  # every setup, in table order
from .validate import check_cells, check_fields, mismatches, read_json, refuse_stale

PRETRAINED = Path(__file__).parent / "pretrained"  # the shipped networks and results (read only)
BLOCKS = ("1", "2", "3", "4")  # the paper's training blocks
SEEDS = (0, 1, 2)  # the shipped three networks of every (block, setup)
RESTARTS = "restarts"  # subfolder of the baselines' evaluations with recognition restarts
GRID = PRETRAINED / "what-it-takes"  # the shipped what-it-takes grid
GRID_SETUP = "hue-linear"  # the grid varies one setup: the paper's main one
BUDGET = PRETRAINED / "recognition-budget"  # the shipped recognition budget
BUDGETS = (10, 30, 100, 300, 1000, 10_000)  # its recognition iterations; 10,000 is the converged default
CHOICE_FILE = "recognition-choice.json"  # in PRETRAINED: the N the budget's declared score picked


def chance_path(folder, seed: int) -> Path:
    """chance-seed<K>.json: the still robot's table on the test scenes of seed K."""
    return Path(folder) / f"chance-seed{seed}.json"


def network_name(block_name, setup: str, seed: int, model: str = "snnpb") -> str:
    """block<N>-<setup>-seed<K> for the sNNPB; block<N>-<model>-<setup>-seed<K> for a baseline."""
    return (
        f"block{block_name}-{setup}-seed{seed}" if model == "snnpb" else f"block{block_name}-{model}-{setup}-seed{seed}"
    )


RESULT_DEFAULTS = {
    "model": "snnpb",
    "result_format": 1,
    "recognition_budget": False,
    "engine": "blocked",
}  # what a key missing from a result file means


CHECKPOINT_DEFAULTS = {"model": "snnpb", "engine": "blocked"}  # what a key missing from a checkpoint's metadata means


def check_result(payload: dict, where, fields=None) -> dict:
    """payload, a result, after validation (a valid success table, typed block / setup /
    train_seed); ValueError naming `where` (the file) otherwise."""
    check_cells(payload, where)
    check_fields(payload, where, fields if fields is not None else {"block": str, "setup": str, "train_seed": int})
    return payload


def read_result(path, fields=None) -> dict:
    """A result file's payload after validation (parses, then `check_result`); ValueError naming the file otherwise."""
    return check_result(read_json(path), path, fields)


def cells_to_table(payload: dict, key: str = "success") -> np.ndarray:
    """(6, 6) of one per-cell number of a result file; NaN where a cell does not report it."""
    table = np.full((6, 6), np.nan)
    for it in ALL_INTERACTIONS:
        v = payload["cells"][it.label].get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ValueError(f"cell {it.label}: {key} is {v!r}, not a number")
        table[it.row, it.column] = np.nan if v is None else v
    return table


_RESULT_FILE = re.compile(
    rf"block(?P<block>{'|'.join(BLOCKS)})-(?:(?P<model>{'|'.join(BASELINE_MODELS)})-)?"
    rf"(?P<setup>{'|'.join(map(re.escape, SETUPS))})-seed(?P<seed>0|[1-9][0-9]*)\.json"
)


def result_files(folder, model: str = "snnpb", seeds=SEEDS) -> dict:
    """{(block, setup, seed): path} of one model's result files in `folder`: the files a sweep
    writes, named `network_name(...)`.json, and no others (a copy, a re-evaluation under another
    name, a note beside them are not a network's result). seeds: those to list (None: every seed)."""
    out = {}
    for path in sorted(Path(folder).glob("block*-seed*.json")):
        m = _RESULT_FILE.fullmatch(path.name)
        if m and (m["model"] or "snnpb") == model and (seeds is None or int(m["seed"]) in seeds):
            out[(m["block"], m["setup"], int(m["seed"]))] = path
    return out


def read_network_result(path) -> dict:
    """A network's result file after validation (`read_result`), which must hold the result of
    the network its name says; ValueError naming it (and the file of the network it does hold,
    where there is one) otherwise: a result copied or renamed under another network's name."""
    path = Path(path)
    payload = read_result(path)
    model = payload.get("model", RESULT_DEFAULTS["model"])
    claims = network_name(payload["block"], payload["setup"], payload["train_seed"], model)
    if claims != path.stem:
        raise ValueError(_claims_another(path, claims, f"the result of {claims}"))
    return payload


def _claims_another(path: Path, claims: str, what: str) -> str:
    """The message for a file `path` that holds `what`, the contents of the file named `claims`."""
    other = path.with_name(f"{claims}.json")
    both = f": two files claim it, {path} and {other}" if other.exists() else ""
    return f"{path} holds {what}, not what its name says{both}; move away the one that is not what its name says"


def load_results(folder=PRETRAINED, seeds=SEEDS, model: str = "snnpb") -> dict:
    """{(block, setup): {seed: (6, 6) success}} of the result files of one model in the folder.

    seeds: the seeds to read; the default, 0-2, gives the shipped three-seed tables of the book
    even where more seeds exist (Block 4 hue-linear has ten); None reads every seed. model:
    'snnpb' (files without a "model" entry) or a baseline, 'nnpb' / 'rnnpb'."""
    out: dict = {}
    for (b, s, k), path in result_files(folder, model, seeds).items():
        out.setdefault((b, s), {})[k] = cells_to_table(read_network_result(path))
    return out


def load_cell_metric(key: str, block, setup: str, folder=None, seeds=SEEDS, model: str = "snnpb") -> dict:
    """{seed: (6, 6)} of one per-cell number of the result files of a (block, setup), e.g.
    'median_abs_bearing_error_deg' (orientto cells) or 'median_final_distance_cm' (moveto cells).
    seeds: the seeds to read (default 0-2, the shipped tables; None: every seed)."""
    out = {}
    for (b, s, k), path in result_files(folder or PRETRAINED, model, seeds).items():
        if (b, s) == (str(block), setup):
            table = cells_to_table(read_network_result(path), key)
            if not np.all(np.isnan(table) | np.isfinite(table)):
                raise ValueError(f"{path}: {key} holds a non-finite value")
            out[k] = table
    return out


def seed_tables(results: dict, block, setup: str):
    """(n_seeds, 6, 6) success of one (block, setup), seeds in ascending order; None if none yet."""
    per_seed = results.get((str(block), setup))
    if not per_seed:
        return None
    return np.stack([per_seed[k] for k in sorted(per_seed)])


def mean_table(results: dict, block, setup: str):
    """(6, 6) mean success over the seeds of one (block, setup); None if none yet."""
    tables = seed_tables(results, block, setup)
    return None if tables is None else tables.mean(0)


def chance_mean(chance: dict):
    """(6, 6) mean over seeds of the still robot's success; None before any chance file exists."""
    return np.mean([chance[k] for k in sorted(chance)], axis=0) if chance else None


def chance_status(folder, seed: int, scenes: int, report: bool = True):
    """(done, stale) of chance-seed<K>.json; an unreadable or invalid file is not done (and reported)."""
    path = chance_path(folder, seed)
    if not path.exists():
        return False, []
    try:
        payload = read_result(path, {"seed": int, "scenes": int})
    except ValueError as e:
        if report:
            print(f"{e}: computing it again", flush=True)
        return False, []
    bad = mismatches(payload, {"seed": seed, "scenes": scenes})
    return not bad, [f"{path}: {', '.join(bad)}"] if bad else []


_CHANCE_FILE = re.compile(r"chance-seed(?P<seed>0|[1-9][0-9]*)\.json")


def load_chance(folder=PRETRAINED, seeds=SEEDS) -> dict:
    """{seed: (6, 6) success} of the still robot, for the given seeds (None: every file); only the
    files named chance-seed<K>.json are read, and each must hold seed K's table."""
    out = {}
    for path in sorted(Path(folder).glob("chance-seed*.json")):
        m = _CHANCE_FILE.fullmatch(path.name)
        if m and (seeds is None or int(m["seed"]) in seeds):
            payload = read_result(path, {"seed": int})
            if payload["seed"] != int(m["seed"]):
                what = f"the still robot's table of seed {payload['seed']}"
                raise ValueError(_claims_another(path, f"chance-seed{payload['seed']}", what))
            out[payload["seed"]] = cells_to_table(payload)
    return out


def write_chance(folder, seed: int, scenes: int = TEST_SCENES, report: bool = True) -> Path:
    """chance-seed<K>.json: the still robot's table on the test scenes of seed K (skipped if done;
    remade if unreadable; StaleResults if made with other scenes)."""
    from .atomic import write_json
    from .experiment import chance_table  # the still robot's test

    path = chance_path(folder, seed)
    done, stale = chance_status(folder, seed, scenes, report)
    refuse_stale(stale, folder)
    if not done:
        payload = chance_table(scenes=scenes, seed=seed, jobs=2).to_json_dict()
        payload.update(
            {
                "policy": "never moves",
                "seed": seed,
                "scenes": scenes,
                "command": f"python -m snnpb reproduce --seeds {seed}  (writes {path.name})",
            }
        )
        write_json(path, payload)
    return path


def recorded_engine(folder, name: str) -> str | None:
    """The training engine that network `name`'s files in `folder` record (its result's, else
    its checkpoint's); None when it has no readable file there."""
    from .checkpoint import load_checkpoint

    result, ckpt = Path(folder) / f"{name}.json", Path(folder) / f"{name}.pt"
    try:
        if result.exists():
            return read_result(result).get("engine", RESULT_DEFAULTS["engine"])
        if ckpt.exists():
            return load_checkpoint(ckpt)[2].get("engine", CHECKPOINT_DEFAULTS["engine"])
    except ValueError:  # unreadable: made again, whatever the engine (see `sweep.plan`)
        pass
    return None


def snnpb_network_names(folder) -> list[str]:
    """The names of the sNNPB networks that have a file (.pt or .json) in `folder` (not the baselines')."""
    pattern = re.compile(rf"block({'|'.join(BLOCKS)})-({'|'.join(SETUPS)})-seed[0-9]+")
    return sorted(
        {p.stem for p in Path(folder).glob("block*") if p.suffix in (".pt", ".json") and pattern.fullmatch(p.stem)}
    )


# --- the what-it-takes grid (snnpb.sensitivity) -------------------------------------------------


def check_variant_result(payload: dict, where) -> dict:
    """payload, a grid result, after validation: names its variant / block / seed, and holds
    either a valid success table or the message of a diverged training; ValueError naming `where`."""
    check_fields(payload, where, {"variant": str, "block": str, "train_seed": int})
    if "diverged" in payload:
        check_fields(payload, where, {"diverged": str})
    else:
        check_cells(payload, where)
    return payload


def read_variant_result(path) -> dict:
    """A grid result file after validation (parses, then `check_variant_result`); ValueError naming the file."""
    return check_variant_result(read_json(path), path)


def grid_result_name(block_name, seed: int, test_offset: int = 0) -> str:
    """A grid result's file name in its variant's folder: block<N>-seed<K>.json for the network of
    seed K tested on test seed K (the grid's first evaluation), block<N>-seed<K>-test<K+offset>.json
    for the same network tested on test seed K + offset (recognition examples and scenes drawn anew)."""
    return f"block{block_name}-seed{seed}" + (f"-test{seed + test_offset}" if test_offset else "") + ".json"


def variant_files(variant_name: str, block_name, folder=GRID, test_offset: int = 0) -> dict:
    """{seed: path} of one variant's results of a block at test seed seed + test_offset:
    <folder>/<variant>/`grid_result_name`, no other file (a copy, a note); for 'shipped', the main
    results of the hue-linear networks (test_offset 0) or their recognition budget's converged
    evaluation (test_offset 100, recognition-budget/<network>/n10000.json)."""
    if variant_name == "shipped":
        return _shipped_files(block_name, test_offset)
    number = "0|[1-9][0-9]*"
    test = rf"-test(?P<test>{number})" if test_offset else ""
    pattern = re.compile(rf"block{re.escape(str(block_name))}-seed(?P<seed>{number}){test}\.json")
    out = {}
    for path in sorted((Path(folder) / variant_name).glob(f"block{block_name}-seed*.json")):
        m = pattern.fullmatch(path.name)
        if m and (not test_offset or int(m["test"]) == int(m["seed"]) + test_offset):
            out[int(m["seed"])] = path
    return out


def _shipped_files(block_name, test_offset: int) -> dict:
    shipped = result_files(PRETRAINED, seeds=None)
    seeds = sorted(k for (b, s, k) in shipped if (b, s) == (str(block_name), GRID_SETUP))
    if test_offset == 0:
        return {k: shipped[(str(block_name), GRID_SETUP, k)] for k in seeds}
    if test_offset != SHIPPED_TEST_OFFSET:
        raise ValueError(
            f"the shipped networks have a second test seed at K + {SHIPPED_TEST_OFFSET} only, not K + {test_offset}"
        )
    budget = PRETRAINED / "recognition-budget"
    paths = {k: budget / network_name(block_name, GRID_SETUP, k) / "n10000.json" for k in seeds}
    return {k: p for k, p in paths.items() if p.is_file()}


SHIPPED_TEST_OFFSET = 100  # the shipped networks' second test seed: K + 100 (the recognition budget's converged run)


def load_variant(variant_name: str, block_name, folder=GRID, test_offset: int = 0) -> dict:
    """{seed: (6, 6) success} of one variant and block at test seed seed + test_offset; the shipped
    results for 'shipped'. A diverged network maps to None. Only the files a run names are read
    (`variant_files`)."""
    out = {}
    for seed, path in variant_files(variant_name, block_name, folder, test_offset).items():
        if variant_name == "shipped":
            payload = read_network_result(path) if test_offset == 0 else _read_shipped_budget(path, block_name, seed)
        else:
            payload = _read_named(path, variant_name, block_name, seed, seed + test_offset)
        out[seed] = None if "diverged" in payload else cells_to_table(payload)
    return out


def _read_shipped_budget(path: Path, block_name, seed: int) -> dict:
    """A shipped network's converged recognition-budget result, checked to be that network's at its second test seed."""
    payload = read_json(path)
    check_cells(payload, path)
    claims = (str(payload.get("block")), payload.get("train_seed"), payload.get("eval_seed"))
    if claims != (str(block_name), seed, seed + SHIPPED_TEST_OFFSET):
        raise ValueError(
            f"{path} holds block {claims[0]} seed {claims[1]} at test seed {claims[2]}, "
            "not what its name says; move it away"
        )
    return payload


def _read_named(path: Path, variant_name: str, block_name, seed: int, test_seed: int | None = None) -> dict:
    """A grid result that must hold the network its path names (and, given, its test seed);
    ValueError naming the file otherwise."""
    payload = read_variant_result(path)
    claims = (payload["variant"], payload["block"], payload["train_seed"])
    wrong_test = test_seed is not None and "diverged" not in payload and payload.get("seed") != test_seed
    if claims != (variant_name, str(block_name), seed) or wrong_test:
        raise ValueError(
            f"{path} holds the result of variant {claims[0]}, block {claims[1]}, seed {claims[2]}"
            f" (test seed {payload.get('seed')}), not what its name says; move it away"
        )
    return payload


def load_choice(path=None) -> dict:
    """The shipped recognition choice (`recognition_budget.write_choice`)."""
    return read_json(Path(path or PRETRAINED / CHOICE_FILE))


def hard_tables(folder=GRID) -> dict:
    """{seed: (6, 6) success} of the harder Block 4."""
    return load_variant("block4-hard", "4-hard", folder)


# --- the recognition budget (snnpb.recognition_budget) -------------------------------------------


def budget_path(folder, network: str, iterations: int) -> Path:
    """<folder>/<network>/n<N>.json: the budget's result of one network with recognition stopped after N iterations."""
    return Path(folder) / network / f"n{iterations}.json"


def load_budget_tables(folder=None, setups=SETUPS, blocks=BLOCKS, seeds=SEEDS, budgets=BUDGETS) -> dict:
    """{(block, setup, N): {seed: (6, 6) success}} of every finished budget result, each validated
    (folder: the shipped budget, BUDGET, by default)."""
    folder, out = Path(folder) if folder is not None else BUDGET, {}
    for setup in setups:
        for b in blocks:
            for n in budgets:
                paths = {seed: budget_path(folder, network_name(b, setup, seed), n) for seed in seeds}
                payloads = {seed: read_json(p) for seed, p in paths.items() if p.exists()}
                tables = {
                    seed: cells_to_table(payload)
                    for seed, payload in payloads.items()
                    if check_cells(payload, paths[seed])
                }
                if tables:
                    out[(b, setup, n)] = tables
    return out
