"""The cells the block chapters 03-06 share, as functions: load a block's result tables, and show
one setup's two figures with the line that counts the differences from the paper.

A chapter calls them in one line each, e.g.

    results, chance, mean, floor, trained, folder = chapters.load_block(BLOCK, retrain=RETRAIN)
    chapters.show_setup(BLOCK, "hue-linear", results, chance)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import reproduction
from ..interactions import trained_mask
from .figures_tables import SETUP_TITLES, plot_block_comparison, plot_seed_spread


class BlockTables(NamedTuple):
    results: dict  # reproduction.load_results(folder): {(block, setup): {seed: (6, 6) success}}
    chance: dict  # reproduction.load_chance(folder): {seed: (6, 6) success of a robot that never moves}
    mean: dict  # {setup: (6, 6) mean over seeds, or None when the setup is not trained yet}
    floor: np.ndarray  # (6, 6) mean chance table over the seeds' scenes
    trained: np.ndarray  # (6, 6) bool, the block's trained cells
    folder: str  # where the tables (and the checkpoints) were read from


def load_block(block: str, retrain: bool = False, folder=reproduction.PRETRAINED) -> BlockTables:
    """The block's result tables from `folder` (the shipped `snnpb/pretrained/`), or, with
    `retrain`, from a temporary folder where its nine networks are trained and evaluated anew
    (`reproduction.reproduce`, with a progress bar). Prints which seeds each setup has, and those
    of the chance tables."""
    if retrain:
        import tempfile

        folder = tempfile.mkdtemp(prefix=f"snnpb-block{block}-")
        reproduction.reproduce(blocks=(block,), folder=folder, progress=True)  # a bar over the networks
    results, chance = reproduction.load_results(folder), reproduction.load_chance(folder)
    mean = {setup: reproduction.mean_table(results, block, setup) for setup in SETUP_TITLES}
    floor, trained = reproduction.chance_mean(chance), trained_mask(block)
    for setup in SETUP_TITLES:
        print(f"Block {block}, {setup:12s}: seeds {sorted(results.get((block, setup), {}))}")
    print("chance tables for seeds", sorted(chance))
    return BlockTables(results, chance, mean, floor, trained, folder)


def show_setup(block: str, setup: str, results: dict, chance: dict) -> None:
    """One setup of a block: the four-panel comparison (ours, paper, chance, difference), the
    networks one by one, and a line counting the cells above, below and within the noise of the
    paper's (`reproduction.against_paper`). The figures are shown by the notebook's inline backend."""
    plot_block_comparison(block, setup, results, chance)
    plot_seed_spread(block, setup, results)
    vs_paper = reproduction.against_paper(results, block, setup)
    if vs_paper:
        print(
            f"{setup} against the paper (95%, {vs_paper['seeds']} seeds): {vs_paper['higher']} cells higher\n"
            f"and {vs_paper['lower']} lower beyond the noise, {vs_paper['within']} within it"
        )


def progress_bar(items, desc: str, **kwargs):
    """A tqdm bar over `items` for the chapters' longer cells: a widget bar in Jupyter, text
    elsewhere (tqdm.auto). The stored notebook keeps only its first state, which the notebook tests
    ignore (book/nbval_sanitize.cfg, the tqdm line pattern; nbval skips the widget itself)."""
    from tqdm.auto import tqdm

    return tqdm(items, desc=desc, **kwargs)


def imitation_table(
    policy_for, seed: int = 0, jobs: int = 1, desc: str = "imitation test", progress: bool = True, **kwargs
) -> np.ndarray:
    """(6, 6) success of `imitation.imitation_test(policy_for, ...)`, run one row of the table
    after the other under a progress bar. Each interaction's scenes and episodes do not depend on
    which others run beside it, so the table equals that of one call over all 36. kwargs go to
    `imitation_test` (config, settings)."""
    from ..imitation import imitation_test
    from ..interactions import ALL_INTERACTIONS

    success = np.full((6, 6), np.nan)
    for row in progress_bar(range(6), desc, unit="row", disable=not progress):
        its = [i for i in ALL_INTERACTIONS if i.row == row]
        part = imitation_test(policy_for, seed=seed, interactions=its, jobs=jobs, **kwargs).success
        success[row] = part[row]
    return success
