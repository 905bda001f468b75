"""The pipeline stands apart from the book layer.

The pipeline (every module of `snnpb` except the book layer `snnpb.book` and the command line
`snnpb.__main__`) must be usable without matplotlib or ipywidgets: a training run on a cluster
or a script that only evaluates networks imports neither. The figures, widgets and playback live
in `snnpb.book`, which may import the pipeline, never the other way round.
"""

from __future__ import annotations

import ast
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import snnpb

PACKAGE = Path(snnpb.__file__).resolve().parent
BOOK_LAYER = "snnpb.book"
NOT_PIPELINE = (BOOK_LAYER, "snnpb.__main__")
GUI_PACKAGES = ("matplotlib", "ipywidgets")


def pipeline_modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages([str(PACKAGE)], prefix="snnpb.")]
    return sorted(n for n in ["snnpb", *names] if not any(n == x or n.startswith(x + ".") for x in NOT_PIPELINE))


def module_path(name: str) -> Path:
    rel = Path(*name.split(".")[1:])
    return PACKAGE / rel / "__init__.py" if (PACKAGE / rel).is_dir() else (PACKAGE / rel).with_suffix(".py")


def imported_modules(name: str) -> set[str]:
    """Every module an import statement of this module names (absolute, relative resolved),
    in functions too, and `from X import Y` counted as X.Y as well (Y may be a submodule)."""
    path = module_path(name)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return found


def test_the_pipeline_is_found():
    names = pipeline_modules()
    for expected in (
        "snnpb.world",
        "snnpb.learning",
        "snnpb.recognition",
        "snnpb.imitation",
        "snnpb.reproduction",
        "snnpb.analysis",
        "snnpb.arithmetic",
    ):
        assert expected in names
    assert not any(n.startswith(BOOK_LAYER) for n in names) and "snnpb.__main__" not in names


def test_no_pipeline_module_imports_the_book_layer():
    offenders = {
        n: sorted(m for m in imported_modules(n) if m == BOOK_LAYER or m.startswith(BOOK_LAYER + "."))
        for n in pipeline_modules()
    }
    assert not {n: m for n, m in offenders.items() if m}


def test_the_import_check_sees_relative_imports():
    # the check above would be empty if it missed `from .book import x` / `from ..book.figures_world import y`
    assert "snnpb.book.figures_world" in imported_modules("snnpb.book.animation")
    assert "snnpb.book.concept_views" in imported_modules("snnpb.book.widgets")


def test_the_pipeline_imports_neither_matplotlib_nor_ipywidgets():
    # a fresh interpreter, so that nothing the tests imported before counts
    code = (
        "import importlib, json, sys\n"
        f"for name in {pipeline_modules()!r}:\n"
        "    importlib.import_module(name)\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({list(GUI_PACKAGES)!r}))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PACKAGE.parent, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_the_book_layer_does_import_them():
    # the same probe on the book layer finds matplotlib: the probe can fail
    code = "import sys, snnpb.book.figures_world; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PACKAGE.parent, check=True)
    assert out.stdout.strip() == "True"
