"""The notebooks in book/ are stored as a clean top-to-bottom run (the book shows stored outputs).

The book is built with execution off, so what a notebook file holds is what readers see. A
notebook fails here when it was stored
- without a kernelspec (Jupyter, nbval and the book's launch buttons need one);
- with an error output in any cell;
- with execution counts that are not 1, 2, ..., n over its code cells in order: it was run out of
  order, partly, or in pieces, so its outputs may not be what a top-to-bottom run gives;
- without outputs on a code cell that must print or draw: one that calls print() or opens a
  matplotlib figure at top level, or ends in a bare expression that is not a call (stripped outputs,
  e.g. by nbstripout, or a cell never run).
The notebooks are run by `python -m snnpb.book.refresh book/text/NN_x.md` (jupytext --sync, then
nbclient top to bottom), which passes all of this.
"""

from __future__ import annotations

import ast
from pathlib import Path

import nbformat
import pytest

BOOK = Path(__file__).resolve().parents[1] / "book"
NOTEBOOKS = sorted(p for p in BOOK.glob("*.ipynb"))
FIGURE_CALLS = {"subplots", "figure", "subplot_mosaic"}  # plt.<these>() opens a figure the inline backend shows


def _top_level(tree: ast.Module):
    """Every node outside function and class bodies (those run only when called)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def must_have_output(source: str) -> str | None:
    """Why a code cell with this source must produce an output (None if it need not)."""
    lines = [l for l in source.splitlines() if not l.lstrip().startswith(("%", "!"))]  # IPython magics
    try:
        tree = ast.parse("\n".join(lines))
    except SyntaxError:
        return None
    for node in _top_level(tree):
        if isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id in ("print", "display"):
                return f"calls {f.id}()"
            if (
                isinstance(f, ast.Attribute)
                and f.attr in FIGURE_CALLS
                and isinstance(f.value, ast.Name)
                and f.value.id == "plt"
            ):
                return f"opens a figure (plt.{f.attr})"
    if (
        tree.body
        and isinstance(tree.body[-1], ast.Expr)
        and not isinstance(tree.body[-1].value, (ast.Call, ast.Constant, ast.Await))
    ):
        return "ends in an expression whose value is shown"
    return None


def problems(nb) -> list[str]:
    """What is wrong with a stored notebook (an empty list when it is a clean top-to-bottom run)."""
    found = []
    spec = nb.metadata.get("kernelspec") or {}
    if not spec.get("name") or not spec.get("display_name"):
        found.append("no kernelspec (metadata.kernelspec with name and display_name)")
    code = [(i, c) for i, c in enumerate(nb.cells) if c.cell_type == "code" and c.source.strip()]
    counts = [c.get("execution_count") for _, c in code]
    if counts != list(range(1, len(code) + 1)):
        found.append(f"execution counts {counts} are not 1..{len(code)} in order: not run top to bottom in one go")
    for i, c in code:
        for out in c.get("outputs", []):
            if out.get("output_type") == "error":
                found.append(f"cell {i}: error output {out.get('ename')}: {str(out.get('evalue'))[:100]}")
        reason = must_have_output(c.source)
        if reason and not c.get("outputs"):
            found.append(f"cell {i} {reason} but has no stored output")
    return found


def test_the_book_has_notebooks():
    assert len(NOTEBOOKS) >= 11, f"expected the chapter notebooks in {BOOK}, found {len(NOTEBOOKS)}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_is_stored_as_a_clean_run(path):
    found = problems(nbformat.read(path, as_version=4))
    assert not found, (
        f"{path.name} (re-run it: python -m snnpb.book.refresh book/text/{path.stem}.md):\n  " + "\n  ".join(found)
    )


# The checker itself, on small notebooks that break each rule.


def _notebook(*cells, kernelspec=True):
    nb = nbformat.v4.new_notebook()
    if kernelspec:
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = list(cells)
    return nb


def _code(source, count, outputs=()):
    cell = nbformat.v4.new_code_cell(source, execution_count=count)
    cell.outputs = list(outputs)
    return cell


PRINTED = nbformat.v4.new_output("stream", name="stdout", text="4\n")


def test_checker_passes_a_clean_run():
    nb = _notebook(
        nbformat.v4.new_markdown_cell("# t"),
        _code("import math", 1),
        _code("print(2 + 2)", 2, [PRINTED]),
        _code("", None),
        _code("x = 1\nx", 3, [nbformat.v4.new_output("execute_result", {"text/plain": "1"}, execution_count=3)]),
    )
    assert problems(nb) == []


def test_checker_flags_each_fault():
    assert any("kernelspec" in p for p in problems(_notebook(_code("import math", 1), kernelspec=False)))
    error = nbformat.v4.new_output("error", ename="ValueError", evalue="bad", traceback=[])
    assert any("error output ValueError" in p for p in problems(_notebook(_code("f()", 1, [error]))))
    assert any("not run top to bottom" in p for p in problems(_notebook(_code("a = 1", 2), _code("b = 2", 1))))
    assert any("not run top to bottom" in p for p in problems(_notebook(_code("a = 1", 1), _code("b = 2", 3))))
    assert any("not run top to bottom" in p for p in problems(_notebook(_code("a = 1", None), _code("b = 2", None))))
    stripped = problems(_notebook(_code("print(1)", 1), _code("fig, ax = plt.subplots()", 2), _code("x = 3\nx", 3)))
    assert [p.split(" ", 2)[1] for p in stripped] == ["0", "1", "2"], stripped


def test_output_rule_ignores_code_that_runs_only_when_called():
    assert must_have_output("def report(x):\n    print(x)") is None
    assert must_have_output("for k in range(3):\n    print(k)") == "calls print()"
    assert must_have_output("plt.tight_layout()") is None  # a call: its value may well be None
    assert must_have_output("%matplotlib inline\nimport numpy") is None


def test_notebook_tests_are_strict():
    # `pytest --nbval` compares every stored output; --nbval-lax would only check for errors
    root = BOOK.parent
    for name in ("pytest.ini", "pyproject.toml", "conftest.py", ".ci/run"):
        path = root / name
        lines = path.read_text().splitlines() if path.exists() else []
        code = "\n".join(l.split("#")[0] for l in lines)  # comments may name the option
        assert "nbval-lax" not in code, f"{name} makes the notebook tests lax"
    assert "pytest --nbval" in (root / ".ci" / "run").read_text()


# The chapters' text files (book/text/NN_x.md, paired by jupytext.toml) and notebooks agree.


def test_every_chapter_has_a_text_file_that_agrees():
    from snnpb.book import refresh

    assert {p.stem for p in (BOOK / "text").glob("*.md")} == {p.stem for p in NOTEBOOKS}
    assert refresh.check() == []


def test_the_sync_check_sees_an_edit(tmp_path):
    import shutil

    from snnpb.book import refresh

    book = tmp_path / "book"
    (book / "text").mkdir(parents=True)
    stem = NOTEBOOKS[0].stem
    shutil.copy2(NOTEBOOKS[0], book / f"{stem}.ipynb")
    text = (BOOK / "text" / f"{stem}.md").read_text()
    (book / "text" / f"{stem}.md").write_text(text.replace("\n# ", "\n# Edited: ", 1))  # written last: it wins
    found = refresh.check(book, refresh.CONFIG)
    assert found and all(stem in f for f in found)
    (book / "text" / "99_new.md").write_text(text)
    assert any("99_new.md has no notebook" in f for f in refresh.check(book, refresh.CONFIG))


def test_refresh_joins_a_cells_printing_into_one_output():
    from snnpb.book.refresh import coalesce_streams

    out = lambda name, text: nbformat.v4.new_output("stream", name=name, text=text)  # noqa: E731
    figure = nbformat.v4.new_output("display_data", {"text/plain": "<Figure>"})
    cell = _code(
        "...", 1, [out("stdout", "a\n"), out("stdout", "b\n"), out("stderr", "w\n"), figure, out("stdout", "c\n")]
    )
    coalesce_streams(cell)
    assert [(o.get("name"), o.get("text")) for o in cell.outputs] == [
        ("stdout", "a\nb\n"),
        ("stderr", "w\n"),
        (None, None),
        ("stdout", "c\n"),
    ]
