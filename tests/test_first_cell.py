"""Every chapter opens with the same install cell, the one for the address set in `_config.yml`.

`repository: url:` in `_config.yml` is the one place the kit's public address is set
(`snnpb.book.publish`). With an address, the cell installs the kit from it where `snnpb` cannot be
imported (Colab) and does nothing where it can; with none, it checks the kit is there and, if
not, says how to install it from the reader's copy (no link or command that cannot work). Its
last line, `%matplotlib inline`, keeps the stored figures the same whatever MPLBACKEND says.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import nbformat
import pytest

from snnpb.book import publish

ROOT = Path(__file__).resolve().parents[1]
CHAPTERS = sorted((ROOT / "book").glob("[0-9][0-9]_*.ipynb"))
URL = "https://github.com/someone/snnpb-course-kit"


def _first_code_cell(path: Path) -> str:
    nb = nbformat.read(path, as_version=4)
    return next(c.source for c in nb.cells if c.cell_type == "code")


def _run_install_logic(source: str, kit_present: bool, monkeypatch) -> list:
    """Run the cell's Python lines (without the IPython magic) with the kit present or absent;
    returns the commands it would have run."""
    import importlib.util

    calls = []
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: real_find_spec(name, *a) if kit_present or name != "snnpb" else None,
    )
    monkeypatch.setattr(subprocess, "run", lambda cmd, **kw: calls.append((cmd, kw)))
    python = "\n".join(line for line in source.splitlines() if not line.lstrip().startswith("%"))
    exec(compile(python, "<first cell>", "exec"), {})
    return calls


def test_every_chapter_found():
    """15 chapters; 13 and 15 are split into pages of one question each (book/13_N_x, book/15_N_x)."""
    assert len({p.name[:2] for p in CHAPTERS}) == 15
    assert len(CHAPTERS) == 15 + 4 + 8  # the chapters, the pages 13.1-13.4, 15.1-15.7 and 15.9


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: p.stem)
def test_first_code_cell_is_the_install_cell_of_the_configured_address(path):
    source = _first_code_cell(path)
    assert source == publish.install_cell(publish.repository_url()), (
        f"{path.name}: not the install cell of _config.yml's address (python -m snnpb.book.publish)"
    )
    assert source.rstrip().splitlines()[-1] == "%matplotlib inline"
    assert publish.mismatches() == []


def test_no_placeholder_address_anywhere_in_the_book():
    for path in [
        *CHAPTERS,
        *(ROOT / "book" / "text").glob("*.md"),
        *(ROOT / "book").glob("*.md"),
        ROOT / "_config.yml",
    ]:
        assert "EXAMPLE/" not in path.read_text(), path
    with pytest.raises(ValueError, match="placeholder"):
        publish.validate("https://github.com/EXAMPLE/snnpb-course-kit")


@pytest.mark.parametrize("url", ["", URL])
def test_install_cell_does_nothing_when_the_kit_is_present(url, monkeypatch):
    assert _run_install_logic(publish.install_cell(url), kit_present=True, monkeypatch=monkeypatch) == []


def test_install_cell_installs_the_kit_from_the_address_when_missing(monkeypatch):
    calls = _run_install_logic(publish.install_cell(URL), kit_present=False, monkeypatch=monkeypatch)
    assert len(calls) == 1
    cmd, kw = calls[0]
    assert cmd[1:4] == ["-m", "pip", "install"]
    assert cmd[-1] == f"snnpb[notebooks] @ git+{URL}"
    assert kw.get("check") is True


def test_install_cell_without_an_address_says_how_to_install_from_the_copy(monkeypatch):
    with pytest.raises(ModuleNotFoundError, match=r'pip install -e "\.\[notebooks\]"'):
        _run_install_logic(publish.install_cell(""), kit_present=False, monkeypatch=monkeypatch)
    assert "http" not in publish.install_cell("")


def test_publish_writes_the_address_into_config_and_every_chapter(tmp_path):
    import shutil

    book = tmp_path / "book"
    (book / "text").mkdir(parents=True)
    for nb in CHAPTERS[:2]:
        shutil.copy(nb, book / nb.name)
        shutil.copy(ROOT / "book" / "text" / f"{nb.stem}.md", book / "text" / f"{nb.stem}.md")
    config = tmp_path / "_config.yml"
    shutil.copy(ROOT / "_config.yml", config)
    publish.set_config_url(URL, config)
    assert publish.repository_url(config) == URL
    before = [nbformat.read(p, as_version=4) for p in sorted(book.glob("*.ipynb"))]
    assert len(publish.write_cells(URL, book)) == 4 and publish.mismatches(URL, book) == []
    after = [nbformat.read(p, as_version=4) for p in sorted(book.glob("*.ipynb"))]
    for b, a in zip(before, after):  # only the first cell's source changed
        assert [c.get("outputs") for c in b.cells] == [c.get("outputs") for c in a.cells]
        assert sum(cb.source != ca.source for cb, ca in zip(b.cells, a.cells)) == 1
    publish.set_config_url("", config)
    assert publish.repository_url(config) == "" and config.read_text() == (ROOT / "_config.yml").read_text()


def test_live_links():
    assert publish.live_links("", "book/12_x.ipynb") == [("in JupyterLab on your machine", "intro.html#set-up")]
    labels = [label for label, _ in publish.live_links(URL, "book/12_x.ipynb")]
    assert labels == ["on Binder", "on Colab", "in JupyterLab on your machine"]
    hrefs = dict(publish.live_links(URL, "book/12_x.ipynb"))
    assert (
        hrefs["on Colab"]
        == "https://colab.research.google.com/github/someone/snnpb-course-kit/blob/main/book/12_x.ipynb"
    )
    assert hrefs["on Binder"].endswith("/v2/gh/someone/snnpb-course-kit/main?urlpath=lab/tree/book/12_x.ipynb")
