"""Where the book leads out of itself: the kit's public address, set in one place.

    python -m snnpb.book.publish https://github.com/OWNER/REPO   # publish: the address, everywhere
    python -m snnpb.book.publish --unset                          # a private copy: no address anywhere
    python -m snnpb.book.publish                                  # after editing _config.yml by hand
    python -m snnpb.book.publish --check                          # does every chapter agree with it?

The one place is `repository: url:` in `_config.yml` (empty: no public copy). From it:

- the book's launch buttons (Binder, Colab) and its repository button are on when it is set and
  left out when it is not (`book/_ext/offline_book.py` decides it when the book is built);
- every chapter's first cell (`install_cell`) installs the kit from that address where it is
  missing (Colab, which opens the chapter from the repository); with no address it checks that
  the kit is installed and, if not, says how to install it from the reader's own copy;
- next to each widget, the built page links the live routes (`live_links`): Binder and Colab at
  that address, and always the reader's own JupyterLab (the book's set-up section).

Colab opens the notebook stored in the repository, so the address is written into the stored
chapters too: this command writes the cell into every `book/text/NN_x.md` and `book/NN_x.ipynb`
(outputs kept, nothing executed), and `python -m snnpb.book.refresh --check` (CI) fails while a
chapter's cell is not the one `_config.yml` gives. The build puts the configured cell in every
page whatever the stored one says, and warns when they differ.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "_config.yml"
BOOK = ROOT / "book"
MARK = "# The kit (the snnpb package):"  # how the install cell starts, whichever form it has
SETUP_PAGE = "intro"  # the book page with the set-up section (anchor #set-up)


def repository_url(config: Path = CONFIG) -> str:
    """`repository: url:` of the book's configuration ("" when no public copy is set)."""
    import yaml

    url = ((yaml.safe_load(Path(config).read_text()) or {}).get("repository") or {}).get("url") or ""
    return validate(url) if url else ""


def branch(config: Path = CONFIG) -> str:
    import yaml

    return ((yaml.safe_load(Path(config).read_text()) or {}).get("repository") or {}).get("branch") or "main"


def validate(url: str) -> str:
    """A public repository address: https://HOST/OWNER/REPO (no placeholder owner, no .git)."""
    url = url.strip().rstrip("/")
    if url.endswith(".git"):
        url = url[:-4]
    parts = urlsplit(url)
    path = [p for p in parts.path.split("/") if p]
    if parts.scheme != "https" or not parts.netloc or len(path) != 2:
        raise ValueError(f"repository address {url!r}: expected https://HOST/OWNER/REPO")
    if path[0].upper() == "EXAMPLE":
        raise ValueError(f"repository address {url!r}: EXAMPLE is a placeholder, not an owner")
    return url


def install_cell(url: str) -> str:
    """The source of every chapter's first code cell, for the address `url` ("" for none)."""
    if url:
        return "\n".join(
            [
                f"{MARK} where it is missing, as on Colab, this installs it",
                "# from the kit's repository (repository: url: in _config.yml); elsewhere it does nothing.",
                "import importlib.util, subprocess, sys",
                f'KIT = "{url}"',
                'if importlib.util.find_spec("snnpb") is None:',
                '    subprocess.run([sys.executable, "-m", "pip", "install", "-q", f"snnpb[notebooks] @ git+{KIT}"], check=True)',
                "%matplotlib inline",
            ]
        )
    return "\n".join(
        [
            f"{MARK} this checks that it is installed for this kernel;",
            "# where it is not, it says how to install it from your copy of the kit.",
            "import importlib.util",
            'if importlib.util.find_spec("snnpb") is None:',
            "    raise ModuleNotFoundError(",
            '        "the kit (snnpb) is not installed for this kernel. In a terminal, in the folder of your copy "',
            '        "of the kit (the one with README.md), run  python -m pip install -e \\".[notebooks]\\"  "',
            '        "then restart the kernel and run the notebook again.")',
            "%matplotlib inline",
        ]
    )


def live_links(
    url: str,
    notebook: str,
    branch_name: str = "main",
    setup_href: str = f"{SETUP_PAGE}.html#set-up",
    binderhub: str | None = "https://mybinder.org",
    colab: str | None = "https://colab.research.google.com",
) -> list:
    """[(label, href)] of the ways to run `notebook` (a path in the repository, book/NN_x.ipynb)
    live: Binder and Colab where the address is set (and their services are configured), and
    always the reader's own JupyterLab (the set-up section)."""
    links = []
    parts = urlsplit(url) if url else None
    if parts and parts.netloc == "github.com":
        owner, repo = [p for p in parts.path.split("/") if p]
        if binderhub:
            links.append(
                ("on Binder", f"{binderhub.rstrip('/')}/v2/gh/{owner}/{repo}/{branch_name}?urlpath=lab/tree/{notebook}")
            )
        if colab:
            links.append(("on Colab", f"{colab.rstrip('/')}/github/{owner}/{repo}/blob/{branch_name}/{notebook}"))
    links.append(("in JupyterLab on your machine", setup_href))
    return links


def chapters(book: Path = BOOK) -> list:
    return sorted(book.glob("[0-9][0-9]_*.ipynb"))


def _cell_block(text: str):
    """The span of the first {code-cell} block's body in a chapter's text file."""
    m = re.search(r"^```\{code-cell\}[^\n]*\n((?::[^\n]*\n)*\n?)(.*?)^```$", text, re.M | re.S)
    if not m:
        raise ValueError("no {code-cell} block")
    return m.start(2), m.end(2)


def stored_cell(notebook: Path) -> str:
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    return next(c.source for c in nb.cells if c.cell_type == "code")


def mismatches(url: str | None = None, book: Path = BOOK) -> list:
    """The chapters whose first cell (notebook or text file) is not install_cell(url)."""
    url = repository_url() if url is None else url
    want, found = install_cell(url), []
    for nb in chapters(book):
        text = book / "text" / f"{nb.stem}.md"
        if stored_cell(nb) != want:
            found.append(
                f"book/{nb.name}: its first cell is not the install cell for "
                f"{url or 'no public address'}: run python -m snnpb.book.publish"
            )
        if text.exists():
            body = text.read_text()
            start, end = _cell_block(body)
            if body[start:end].rstrip("\n") != want:
                found.append(
                    f"book/text/{text.name}: its first cell is not the install cell for "
                    f"{url or 'no public address'}: run python -m snnpb.book.publish"
                )
    return found


def write_cells(url: str, book: Path = BOOK) -> list:
    """Write install_cell(url) into every chapter (text file and notebook; outputs, ids and
    the other cells unchanged, nothing run). Returns the files changed."""
    import nbformat

    want, changed = install_cell(url), []
    for path in chapters(book):
        nb = nbformat.read(path, as_version=4)
        first = next(c for c in nb.cells if c.cell_type == "code")
        text = book / "text" / f"{path.stem}.md"
        body = text.read_text() if text.exists() else None
        if body is not None:
            start, end = _cell_block(body)
            if body[start:end].rstrip("\n") != want:
                text.write_text(body[:start] + want + "\n" + body[end:])
                changed.append(text)
        if first.source != want:  # written after the text file: the newer of the pair, as jupytext syncs
            first.source = want
            nbformat.write(nb, path)
            changed.append(path)
    return changed


def set_config_url(url: str, config: Path = CONFIG) -> None:
    """Set `repository: url:` in _config.yml, keeping the rest of the file (comments included)."""
    text = Path(config).read_text()
    new, n = re.subn(
        r"(^repository:\n(?:[ \t]+#[^\n]*\n|[ \t]+\w+:[^\n]*\n)*?[ \t]+url:)[^\n]*",
        lambda m: m.group(1) + (f" {url}" if url else ' ""'),
        text,
        count=1,
        flags=re.M,
    )
    if not n:
        raise SystemExit(f"{config}: no 'url:' under 'repository:'")
    Path(config).write_text(new)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m snnpb.book.publish", description=__doc__.split("\n\n")[0])
    p.add_argument("url", nargs="?", help="the kit's public repository, https://github.com/OWNER/REPO")
    p.add_argument("--unset", action="store_true", help="no public address: no buttons, local install cells")
    p.add_argument("--check", action="store_true", help="change nothing; fail if a chapter disagrees with _config.yml")
    args = p.parse_args(argv)
    if args.check:
        found = mismatches()
        print(
            "\n".join(found)
            if found
            else f"{len(chapters())} chapters: first cells agree with _config.yml "
            f"({repository_url() or 'no public address'})"
        )
        return 1 if found else 0
    if args.url and args.unset:
        p.error("give an address or --unset, not both")
    if args.url or args.unset:
        try:
            url = validate(args.url) if args.url else ""
        except ValueError as e:
            p.error(str(e))
        set_config_url(url)
    url = repository_url()
    changed = write_cells(url)
    print(
        f"repository address: {url or 'none (buttons left out, chapters install from the local copy)'}; "
        f"{len(changed)} chapter files rewritten"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
