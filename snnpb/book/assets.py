"""The book's JavaScript, served from the book itself so that it works with no network.

A built Jupyter Book 1 page loads three scripts that would otherwise come from public CDNs:
MathJax 3 (typesets the equations), RequireJS (the module loader the widget manager needs) and
`@jupyter-widgets/html-manager` (draws the widgets whose state a notebook saved). Without them a
classroom with no internet sees raw TeX and no widgets. They are taken, at the pinned versions
below, from the npm registry and committed under `book/_static/vendor/` (about 6 MB); `_config.yml`
points the book at them (`mathjax_path`, `nb_ipywidgets_js`).

    python -m snnpb.book.assets check    # every vendored file is there, unchanged (sha256), nothing extra
    python -m snnpb.book.assets fetch    # re-create the folder from the npm registry (needs npm)

`fetch` runs `npm pack NAME@VERSION`, refuses a tarball whose sha512 differs from the pinned npm
`integrity`, copies the chosen files, and records every file's sha256 in `MANIFEST.json`; `check`
(run by the tests and by CI) compares the folder with that manifest and the manifest with the
pins here. To move to a new version, change `version` and `integrity` (from
`npm view NAME@VERSION dist.integrity`) and the paths in `_config.yml`, then run `fetch`.
"""

from __future__ import annotations

import argparse
import base64
import fnmatch
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the repository (this file is snnpb/book/assets.py)
VENDOR = ROOT / "book" / "_static" / "vendor"  # served by the book as _static/vendor/
MANIFEST = "MANIFEST.json"


@dataclass(frozen=True)
class NpmPackage:
    """One npm package, pinned, and the files of it that the book serves."""

    name: str  # npm package name
    version: str  # exact version: never a range
    integrity: str  # npm's dist.integrity of the tarball ("sha512-<base64>")
    license: str  # the package's licence (from its package.json)
    folder: str  # destination folder under VENDOR
    files: tuple[str, ...]  # glob patterns, relative to the tarball's package/ folder

    def spec(self) -> str:
        return f"{self.name}@{self.version}"


PACKAGES = (
    NpmPackage(
        name="mathjax",
        version="3.2.2",
        integrity="sha512-Bt+SSVU8eBG27zChVewOicYs7Xsdt40qm4+UpHyX7k0/O9NliPc+x77k1/FEsPsjKPZGJvtRZM1vO+geW0OhGw==",
        license="Apache-2.0",
        folder="mathjax-3.2.2",
        files=(
            "LICENSE",
            "es5/tex-mml-chtml.js",  # the combined component Sphinx loads (TeX + MathML in, CHTML out)
            "es5/output/chtml/fonts/woff-v2/*.woff",  # CHTML fetches its fonts relative to the script
            "es5/input/tex/extensions/*.js",  # TeX packages that autoload/\require fetch on demand
        ),
    ),
    NpmPackage(
        name="requirejs",
        version="2.3.8",
        integrity="sha512-7/cTSLOdYkNBNJcDMWf+luFvMriVm7eYxp4BcFCsAX0wF421Vyce5SXP17c+Jd5otXKGNehIonFlyQXSowL6Mw==",
        license="MIT",
        folder="requirejs-2.3.8",
        files=("require.js",),
    ),
    NpmPackage(
        # ipywidgets 8.1 asks for html-manager ^1.0.1 (ipywidgets._version.__html_manager_version__)
        name="@jupyter-widgets/html-manager",
        version="1.0.15",
        integrity="sha512-5thBIV6ymNgmPVOHvzx+gGy8ZSKmSazhtGw4/c4xJDVzRhG9PTeQsRjF3FUTopvFi//SABeNz1yp47bCrJ3CQA==",
        license="BSD-3-Clause",
        folder="html-manager-1.0.15",
        files=(
            "dist/embed-amd.js",  # the RequireJS embedder; bundles @jupyter-widgets/base and controls
            "dist/*.woff2",  # Font Awesome (widget icons), loaded relative to embed-amd.js
            "dist/*.woff",
        ),
    ),
)


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _integrity(data: bytes) -> str:
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode()


def _npm_pack(package: NpmPackage, workdir: Path) -> bytes:
    """The package's tarball from the npm registry, checked against the pinned integrity."""
    npm = shutil.which("npm")
    if npm is None:
        raise RuntimeError(
            "`npm` is not on PATH: fetching the book's JavaScript needs Node's npm "
            "(the committed copy in book/_static/vendor/ needs nothing)"
        )
    cmd = [npm, "pack", package.spec(), "--pack-destination", str(workdir), "--json", "--silent"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"`{' '.join(cmd)}` failed:\n{done.stderr.strip()}")
    filename = json.loads(done.stdout)[0]["filename"]
    data = (workdir / filename).read_bytes()
    got = _integrity(data)
    if got != package.integrity:
        raise RuntimeError(
            f"{package.spec()}: the registry's tarball has integrity {got}, "
            f"the pinned one is {package.integrity}; refusing to use it"
        )
    return data


def _select(package: NpmPackage, tarball: Path) -> dict[str, bytes]:
    """{path inside package/: content} for the files matching package.files."""
    chosen: dict[str, bytes] = {}
    with tarfile.open(tarball) as tar:
        for member in tar.getmembers():
            if not member.isfile() or not member.name.startswith("package/"):
                continue
            rel = member.name[len("package/") :]
            if ".." in Path(rel).parts:
                raise RuntimeError(f"{package.spec()}: unsafe path {member.name!r} in the tarball")
            if any(fnmatch.fnmatchcase(rel, pattern) for pattern in package.files):
                chosen[rel] = tar.extractfile(member).read()
    for pattern in package.files:
        if not any(fnmatch.fnmatchcase(rel, pattern) for rel in chosen):
            raise RuntimeError(f"{package.spec()}: no file in the tarball matches {pattern!r}")
    return chosen


def fetch(vendor: Path = VENDOR, packages=PACKAGES) -> dict:
    """Re-create `vendor` from the npm registry; returns the manifest written into it."""
    vendor = Path(vendor)
    vendor.parent.mkdir(parents=True, exist_ok=True)
    manifest = {
        "note": "written by `python -m snnpb.book.assets fetch`; checked by `python -m snnpb.book.assets check`",
        "packages": [],
    }
    with tempfile.TemporaryDirectory(prefix=".vendor-", dir=vendor.parent) as tmp:
        tmp = Path(tmp)
        staging = tmp / "vendor"
        for package in packages:
            print(f"npm pack {package.spec()} ...", flush=True)
            tarball = tmp / "tarball.tgz"
            tarball.write_bytes(_npm_pack(package, tmp))
            files = {}
            selected = _select(package, tarball)
            for rel, data in sorted(selected.items()):
                out = staging / package.folder / rel
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_bytes(data)
                files[rel] = hashlib.sha256(data).hexdigest()
            manifest["packages"].append(
                {
                    "name": package.name,
                    "version": package.version,
                    "integrity": package.integrity,
                    "license": package.license,
                    "folder": package.folder,
                    "files": files,
                }
            )
            size = sum(len(data) for data in selected.values())
            print(f"  {len(files)} files, {size / 1e6:.2f} MB -> {vendor / package.folder}")
        (staging / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
        # swap the finished folder in: an interrupted fetch leaves the old folder as it was
        old = tmp / "old"
        if vendor.exists():
            vendor.rename(old)
        staging.rename(vendor)
    return manifest


def check(vendor: Path = VENDOR, packages=PACKAGES) -> list[str]:
    """Problems with the vendored files (an empty list when all is well)."""
    vendor = Path(vendor)
    path = vendor / MANIFEST
    if not path.exists():
        return [f"{path} is missing: run `python -m snnpb.book.assets fetch`"]
    try:
        manifest = json.loads(path.read_text())
        recorded = {p["name"]: p for p in manifest["packages"]}
        for p in recorded.values():
            if not all(isinstance(p.get(k), str) for k in ("version", "integrity", "folder")) or not isinstance(
                p.get("files"), dict
            ):
                raise TypeError(f"entry {p['name']!r} lacks version, integrity, folder or files")
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        return [f"{path} is not valid JSON ({getattr(e, 'msg', e)}): run `python -m snnpb.book.assets fetch`"]
    except (KeyError, TypeError, AttributeError) as e:
        return [
            f"{path} is not a manifest of vendored packages ({type(e).__name__}: {e}): run `python -m snnpb.book.assets fetch`"
        ]
    problems = []
    expected_files = {path.resolve()}
    for package in packages:
        entry = recorded.pop(package.name, None)
        if entry is None:
            problems.append(f"{package.spec()} is pinned in snnpb/assets.py but not in {path}")
            continue
        for key in ("version", "integrity", "folder"):
            if entry[key] != getattr(package, key):
                problems.append(
                    f"{package.name}: {key} {entry[key]!r} in {path}, "
                    f"{getattr(package, key)!r} pinned in snnpb/assets.py: run fetch"
                )
        for rel, digest in entry["files"].items():
            file = vendor / entry["folder"] / rel
            expected_files.add(file.resolve())
            if file.is_symlink():
                problems.append(f"a link, not the vendored file: {file} -> {os.readlink(file)}")
            elif not file.is_file():
                problems.append(f"missing: {file}")
            elif sha256(file) != digest:
                problems.append(f"changed: {file} (sha256 {sha256(file)}, recorded {digest})")
    for name in recorded:
        problems.append(f"{name} is in {path} but not pinned in snnpb/assets.py")
    for file in sorted(vendor.rglob("*")):
        if file.is_file() and file.resolve() not in expected_files:
            problems.append(f"not in the manifest: {file}")
    return problems


def total_size(vendor: Path = VENDOR) -> int:
    """Bytes of all files under `vendor`."""
    return sum(f.stat().st_size for f in Path(vendor).rglob("*") if f.is_file())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m snnpb.book.assets", description=__doc__.split("\n\n")[0])
    parser.add_argument("command", choices=("check", "fetch"), help="check the vendored files, or fetch them anew")
    parser.add_argument("--vendor", default=str(VENDOR), help="the folder (default: %(default)s)")
    args = parser.parse_args(argv)
    vendor = Path(args.vendor)
    if args.command == "fetch":
        fetch(vendor)
    problems = check(vendor)
    if problems:
        print(f"{len(problems)} problem(s) with {vendor}:", *problems, sep="\n  ", file=sys.stderr)
        return 1
    versions = ", ".join(p.spec() for p in PACKAGES)
    print(f"ok: {versions}; {total_size(vendor) / 1e6:.2f} MB in {vendor}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
