"""Every solution on the exercises page (book/exercises.md) runs, and its asserts hold.

The page quotes numbers from the shipped networks beside each solution; the solutions assert the
ones that matter, so a retrained network that changes them fails here and the page gets updated.
Each ```python block inside a Solution dropdown is run on its own, in a fresh namespace.
"""

import re
from pathlib import Path

import matplotlib
import pytest

PAGE = Path(__file__).resolve().parents[1] / "book" / "exercises.md"
SOLUTION = re.compile(r":::\{admonition\} Solution\n:class: dropdown\n\n```python\n(.*?)\n```", re.DOTALL)
HEADING = re.compile(r"^### (\d+\.\d+) ", re.MULTILINE)


def solutions():
    text = PAGE.read_text()
    found = []
    for match in SOLUTION.finditer(text):
        names = HEADING.findall(text, 0, match.start())
        found.append((names[-1] if names else "?", match.group(1)))
    return found


def test_every_exercise_has_a_solution():
    text = PAGE.read_text()
    names = [name for name, _ in solutions()]
    assert names == HEADING.findall(text), "each exercise heading needs exactly one Solution block"
    chapters = {name.split(".")[0] for name in names}
    assert chapters == {str(n) for n in range(1, 16)}, f"chapters with exercises: {sorted(chapters, key=int)}"
    assert all(sum(n.split(".")[0] == c for n in names) >= 2 for c in chapters), "2 or more exercises per chapter"


@pytest.fixture
def global_state_kept():
    """A solution runs in this process: whatever global state it changes must not leak into the
    tests that follow (torch's autograd switch, default dtype and thread count, numpy printing)."""
    import numpy as np
    import torch

    before = torch.is_grad_enabled(), torch.get_default_dtype(), torch.get_num_threads(), np.get_printoptions()
    yield
    after = torch.is_grad_enabled(), torch.get_default_dtype(), torch.get_num_threads(), np.get_printoptions()
    torch.set_grad_enabled(before[0])
    torch.set_default_dtype(before[1])
    torch.set_num_threads(before[2])
    np.set_printoptions(**before[3])
    assert after == before, "the solution changed global state; change it inside a `with` block instead"


@pytest.mark.parametrize("name,code", solutions(), ids=[name for name, _ in solutions()])
def test_solution_runs(name, code, capsys, global_state_kept):
    matplotlib.use("Agg")
    exec(compile(code, f"{PAGE.name}, exercise {name}", "exec"), {"__name__": f"exercise_{name}"})
    assert capsys.readouterr().out.strip(), f"exercise {name}: the solution prints nothing to compare with the text"


def test_solution_lines_fit_the_column():
    # a code block's line longer than about 77 characters runs past the book's column at 1280 px
    long = [(name, line) for name, code in solutions() for line in code.splitlines() if len(line) > 77]
    assert not long, long[:3]
