"""Refresh a chapter: bring its text file and notebook up to date, then re-run the notebook top to
bottom and store its outputs (what the book shows and `pytest --nbval` compares against).

    python -m snnpb.book.refresh book/text/03_block1_one_interaction.md [more chapters ...]
    python -m snnpb.book.refresh book/03_block1_one_interaction.ipynb     # either file of the pair
    python -m snnpb.book.refresh --no-execute book/text/03_*.md          # only `jupytext --sync`
    python -m snnpb.book.refresh --check                                 # CI: does every pair agree?

Each chapter `book/NN_x.ipynb` is paired with the MyST markdown file `book/text/NN_x.md`
(jupytext.toml at the repository root). The steps, per chapter:
1. `jupytext --sync` on the pair: the file changed last wins, the other gets its cells (the
   notebook keeps its outputs where the cells are unchanged);
2. the notebook is executed in place with nbclient (in `book/`, the folder `pytest --nbval` runs
   it in), stored with stable cell ids (cell-00, cell-01, ...) and without execution timing
   metadata, so that a re-run changes only the outputs that changed;
3. `jupytext --sync` again, so that the two files agree.

`--check` (run by .ci/run) syncs a copy of every pair in a temporary folder and fails when that
changes a file: a text file and its notebook disagree (one was edited and not synced), or a
chapter lacks one of its two files. It also fails when a chapter's first cell is not the install
cell for the address in _config.yml (`snnpb.book.publish`, which writes it).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BOOK = ROOT / "book"
CONFIG = ROOT / "jupytext.toml"
TEXT = BOOK / "text"
TIMEOUT_S = 600  # per cell


def pair(path) -> tuple[Path, Path]:
    """(text file, notebook) of a chapter given either of them."""
    path = Path(path).resolve()
    stem = path.stem
    text, notebook = TEXT / f"{stem}.md", BOOK / f"{stem}.ipynb"
    if path not in (text, notebook):
        raise SystemExit(f"{path}: not a chapter (expected book/text/NN_x.md or book/NN_x.ipynb)")
    if not text.exists() and not notebook.exists():
        raise SystemExit(f"{path}: neither {text} nor {notebook} exists")
    return text, notebook


def sync(path: Path) -> None:
    """`jupytext --sync path` (the repository's jupytext.toml pairs it with the other file)."""
    subprocess.run([sys.executable, "-m", "jupytext", "--sync", "--quiet", str(path)], check=True)


def execute(notebook: Path, timeout: int = TIMEOUT_S) -> None:
    """Run the notebook top to bottom in book/ and store it with its new outputs."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(notebook, as_version=4)
    NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(notebook.parent)}}
    ).execute()
    for i, cell in enumerate(nb.cells):  # stable ids keep diffs small
        cell["id"] = f"cell-{i:02d}"
        cell.get("metadata", {}).pop("execution", None)
        coalesce_streams(cell)
    nbformat.write(nb, notebook)


def coalesce_streams(cell) -> None:
    """Join consecutive stdout (or stderr) outputs of a cell into one: how a cell's printing is
    split into messages depends on the kernel's flush timing (on a busy machine a loop's lines
    arrive in two or three pieces), not on what it printed."""
    if cell.get("cell_type") != "code":
        return
    merged = []
    for out in cell.get("outputs", []):
        if (
            merged
            and out.get("output_type") == "stream"
            and merged[-1].get("output_type") == "stream"
            and merged[-1].get("name") == out.get("name")
        ):
            merged[-1]["text"] = merged[-1]["text"] + out["text"]
        else:
            merged.append(out)
    cell["outputs"] = merged


def refresh(path, run: bool = True) -> Path:
    text, notebook = pair(path)
    sync(text if text.exists() else notebook)
    if run:
        execute(notebook)
        sync(notebook)
    return notebook


def check(book: Path = BOOK, config: Path = CONFIG) -> list[str]:
    """What disagrees between the chapters' text files and notebooks (an empty list: nothing)."""
    notebooks = {p.stem for p in book.glob("*.ipynb")}
    texts = {p.stem for p in (book / "text").glob("*.md")}
    found = [f"book/{s}.ipynb has no text file book/text/{s}.md" for s in sorted(notebooks - texts)]
    found += [f"book/text/{s}.md has no notebook book/{s}.ipynb" for s in sorted(texts - notebooks)]
    with tempfile.TemporaryDirectory(prefix="snnpb-sync-check-") as tmp:
        copy = Path(tmp)
        shutil.copy2(config, copy / config.name)
        (copy / "book" / "text").mkdir(parents=True)
        pairs = sorted(notebooks & texts)
        for s in pairs:
            shutil.copy2(book / f"{s}.ipynb", copy / "book" / f"{s}.ipynb")  # copy2 keeps the times:
            shutil.copy2(book / "text" / f"{s}.md", copy / "book" / "text" / f"{s}.md")  # the newer one wins
        for s in pairs:
            sync(copy / "book" / "text" / f"{s}.md")
            for rel in (f"{s}.ipynb", f"text/{s}.md"):
                if (copy / "book" / rel).read_bytes() != (book / rel).read_bytes():
                    found.append(
                        f"book/{rel} changes under `jupytext --sync`: run python -m snnpb.book.refresh book/text/{s}.md"
                    )
    from .publish import mismatches

    return found + mismatches(book=book)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m snnpb.book.refresh", description=__doc__.split("\n\n")[0])
    parser.add_argument("chapters", nargs="*", help="book/text/NN_x.md or book/NN_x.ipynb")
    parser.add_argument("--no-execute", action="store_true", help="only jupytext --sync, keep the stored outputs")
    parser.add_argument(
        "--check", action="store_true", help="change nothing; fail if a text file and its notebook disagree"
    )
    args = parser.parse_args(argv)
    if args.check:
        found = check()
        print(
            "\n".join(found) if found else f"{len(list(BOOK.glob('*.ipynb')))} chapters: text files and notebooks agree"
        )
        return 1 if found else 0
    if not args.chapters:
        parser.error("name the chapters to refresh (or --check)")
    for path in args.chapters:
        notebook = refresh(path, run=not args.no_execute)
        print(f"-> {notebook.relative_to(BOOK.parent)}" + ("" if args.no_execute else " (executed)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
