"""The kit as a package: what `pip install <checkout>` puts on a reader's machine.

- the wheel holds every file under snnpb/ (all of pretrained/, subfolders included, and the
  book layer), and no byte-code;
- pyproject.toml declares every third-party module the package imports: module-level imports of
  the core in `dependencies`; imports inside functions and those of the figure/widget layer
  (snnpb.book) at least in an extra (`notebooks`, `book` for the maintainers' tools, `cluster` for Dask);
- requirements.txt pins every declared dependency at a version inside the declared range;
- binder/requirements.txt installs the CPU build of torch and only what the chapters need.

The wheel is built without build isolation from a copy of the package (so the checkout gets no
build/ or egg-info folder), offline, in a few seconds.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "snnpb"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
# import name -> distribution that provides it, where the two differ
PROVIDED_BY = {
    "IPython": "ipykernel",
    "PIL": "pillow",
    "yaml": "pyyaml",
}  # import name -> distribution (IPython comes with the kernel)
# what a Binder session must not install: the test tools, the book builder, the browser driver
NOT_FOR_BINDER = {
    "pytest",
    "nbval",
    "hypothesis",
    "playwright",
    "jupyter-book",
    "sphinxcontrib-bibtex",
    "sphinx",
    "setuptools",
    "ruff",
}


def shipped_files() -> set[str]:
    """Every file under snnpb/ a reader needs: all but byte-code and partial atomic writes."""
    return {
        p.relative_to(ROOT).as_posix()
        for p in PACKAGE.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in {".pyc", ".tmp"}
    }


def requirement_lines(path: Path) -> list[str]:
    """The requirement and option lines of a requirements file, comments stripped."""
    lines = (line.split(" #", 1)[0].strip() for line in path.read_text().splitlines())
    return [line for line in lines if line and not line.startswith("#")]


def pins(path: Path) -> dict[str, Version]:
    """name -> pinned version for every `name==version` line of a requirements file."""
    out = {}
    for line in requirement_lines(path):
        if line.startswith(("-", ".")):
            continue  # options and the kit itself
        req = Requirement(line)
        spec = [s for s in req.specifier if s.operator == "=="]
        if spec:
            out[canonicalize_name(req.name)] = Version(spec[0].version)
    return out


def declared(group: str | None = None) -> list[Requirement]:
    """The core dependencies (group None) or one extra's, without the kit's own extras."""
    project = PYPROJECT["project"]
    reqs = project["dependencies"] if group is None else project["optional-dependencies"][group]
    return [Requirement(r) for r in reqs if canonicalize_name(Requirement(r).name) != "snnpb"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("setuptools", reason="building the wheel without isolation needs setuptools")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(PACKAGE, src / "snnpb", ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.tmp"))
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "-w",
            str(tmp / "dist"),
            str(src),
        ],
        check=True,
        timeout=120,
    )
    (built,) = (tmp / "dist").glob("snnpb-*.whl")
    return built


def test_wheel_contains_every_shipped_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = shipped_files()
    assert any(n.startswith("snnpb/pretrained/arithmetic/") for n in expected), "the check needs subfolders"
    missing = sorted(expected - names)
    assert not missing, f"{len(missing)} of {len(expected)} files under snnpb/ are not in the wheel: {missing[:10]}"
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_wheel_metadata_declares_dependencies_and_extras(wheel):
    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    requires = {
        canonicalize_name(Requirement(line.split(":", 1)[1]).name)
        for line in meta.splitlines()
        if line.startswith("Requires-Dist:")
    }
    assert {"torch", "numpy", "scipy", "pymunk", "tqdm", "matplotlib", "ipywidgets", "jupyterlab"} <= requires
    extras = {line.split(":", 1)[1].strip() for line in meta.splitlines() if line.startswith("Provides-Extra:")}
    assert {"notebooks", "book", "test"} <= extras


def third_party_imports(path: Path) -> tuple[set[str], set[str]]:
    """(module-level, inside functions) top-level names of the non-stdlib modules a file imports."""
    tree = ast.parse(path.read_text(), filename=str(path))
    module_level, nested = set(), set()

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                names = [child.module]
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top not in {"snnpb", "__future__"}:
                    (nested if inner else module_level).add(top)
            visit(child, inner)

    visit(tree, False)
    return module_level, nested


def test_pyproject_declares_every_import():
    core = {canonicalize_name(r.name) for r in declared()}
    extras = core | {canonicalize_name(r.name) for r in declared("notebooks") + declared("book") + declared("cluster")}
    dist = lambda name: canonicalize_name(PROVIDED_BY.get(name, name))
    problems, seen = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        top, nested = third_party_imports(path)
        book_layer = rel.startswith("snnpb/book/")
        for name in top | nested:
            seen.add(name)
            allowed = extras if (book_layer or name in nested - top) else core
            if dist(name) not in allowed:
                problems.append(f"{rel}: {name}")
    assert {"torch", "numpy", "pymunk"} <= seen, "the import scan found the package's imports"
    assert not problems, (
        "imports not declared in pyproject.toml (core: dependencies; book layer: an extra): " + ", ".join(problems)
    )


def test_requirements_pin_every_declared_dependency_within_range():
    pinned = pins(ROOT / "requirements.txt")
    problems = []
    for group in [None, *PYPROJECT["project"]["optional-dependencies"]]:
        for req in declared(group):
            version = pinned.get(canonicalize_name(req.name))
            if version is None or not req.specifier.contains(version, prereleases=True):
                problems.append(f"{req} ({group or 'dependencies'}): requirements.txt has {version}")
    assert not problems, problems
    # the documented install installs the kit with every extra
    kit = [line for line in requirement_lines(ROOT / "requirements.txt") if re.match(r"(-e\s+)?\.(\[|$)", line)]
    assert kit and set(Requirement("snnpb" + kit[0].split(".", 1)[1]).extras) >= {"book", "test"}


def test_binder_installs_cpu_torch_and_only_what_the_chapters_need():
    path = ROOT / "binder" / "requirements.txt"
    lines = requirement_lines(path)
    binder, tested = pins(path), pins(ROOT / "requirements.txt")
    # torch: the CPU build, the tested version, from the CPU wheel index
    assert binder["torch"].local == "cpu" and binder["torch"].public == tested["torch"].public
    assert any(re.match(r"--(extra-)?index-url[ =]https://download\.pytorch\.org/whl/cpu/?$", l) for l in lines)
    # nothing for tests, the book build or the browser check
    names = {canonicalize_name(Requirement(l).name) for l in lines if not l.startswith(("-", "."))}
    assert not (names & NOT_FOR_BINDER) and not [n for n in names if n.startswith("sphinx")], names & NOT_FOR_BINDER
    # the kit itself, with the chapters' extra only
    kit = [l for l in lines if re.match(r"(-e\s+)?\.\[", l)]
    assert len(kit) == 1 and set(Requirement("snnpb" + kit[0].split(".", 1)[1]).extras) == {"notebooks"}
    # every other pin is the tested one, and every core dependency is pinned (a reproducible build)
    assert {n: v for n, v in binder.items() if n != "torch" and v != tested.get(n)} == {}
    assert {canonicalize_name(r.name) for r in declared()} <= set(binder)
    # the Python that repo2docker installs satisfies the package's requires-python
    runtime = (ROOT / "binder" / "runtime.txt").read_text().strip()
    assert re.fullmatch(r"python-3\.\d+", runtime)
    from packaging.specifiers import SpecifierSet

    assert Version(runtime.split("-", 1)[1]) in SpecifierSet(PYPROJECT["project"]["requires-python"])
