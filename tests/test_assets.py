"""The book's vendored JavaScript (snnpb.book.assets) is complete, unchanged, and what _config.yml loads."""

import io
import json
import shutil
import tarfile
from pathlib import Path

import pytest
import yaml

from snnpb.book import assets

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "book" / "_static"


def test_vendored_files_match_the_manifest_and_the_pins():
    assert assets.check() == []
    manifest = json.loads((assets.VENDOR / assets.MANIFEST).read_text())
    assert [p["name"] for p in manifest["packages"]] == [p.name for p in assets.PACKAGES]
    assert all("^" not in p.version and "~" not in p.version for p in assets.PACKAGES)  # exact pins


def test_mathjax_fonts_sit_next_to_the_script():
    # CHTML output loads its woff fonts relative to tex-mml-chtml.js: they must be served with it
    es5 = assets.VENDOR / "mathjax-3.2.2" / "es5"
    fonts = sorted((es5 / "output" / "chtml" / "fonts" / "woff-v2").glob("*.woff"))
    assert (es5 / "tex-mml-chtml.js").is_file()
    assert {"MathJax_Main-Regular.woff", "MathJax_Math-Italic.woff", "MathJax_Zero.woff"} <= {f.name for f in fonts}


def test_config_points_at_the_vendored_files():
    config = yaml.safe_load((ROOT / "_config.yml").read_text())["sphinx"]["config"]
    assert config["html_static_path"] == ["book/_static"]
    paths = [config["mathjax_path"], *config["nb_ipywidgets_js"]]
    for rel in paths:
        assert "://" not in rel, f"{rel}: a CDN address, the book must work offline"
        assert (STATIC / rel).is_file(), f"_config.yml loads _static/{rel}, which is not in book/_static"
    manifest = json.loads((assets.VENDOR / assets.MANIFEST).read_text())
    vendored = {f"vendor/{p['folder']}/{rel}" for p in manifest["packages"] for rel in p["files"]}
    assert {p for p in paths if p.startswith("vendor/")} <= vendored
    order = list(config["nb_ipywidgets_js"])
    assert order.index("vendor/requirejs-2.3.8/require.js") < order.index("offline-widgets.js") < len(order) - 1


def test_check_finds_a_changed_a_missing_and_an_extra_file(tmp_path):
    vendor = tmp_path / "vendor"
    shutil.copytree(assets.VENDOR, vendor)
    assert assets.check(vendor) == []
    (vendor / "requirejs-2.3.8" / "require.js").write_text("// not the pinned file\n")
    (vendor / "mathjax-3.2.2" / "LICENSE").unlink()
    (vendor / "stray.js").write_text("")
    found = assets.check(vendor)
    assert len(found) == 3
    assert any(p.startswith("changed:") and "require.js" in p for p in found)
    assert any(p.startswith("missing:") and "LICENSE" in p for p in found)
    assert any(p.startswith("not in the manifest:") and "stray.js" in p for p in found)


def test_check_finds_a_manifest_behind_the_pins(tmp_path):
    vendor = tmp_path / "vendor"
    shutil.copytree(assets.VENDOR, vendor)
    pins = list(assets.PACKAGES)
    pins[1] = assets.NpmPackage(**{**pins[1].__dict__, "version": "9.9.9"})
    found = assets.check(vendor, pins)
    assert any("requirejs: version '2.3.8'" in p for p in found)
    assert "run `python -m snnpb.book.assets fetch`" in assets.check(tmp_path / "empty")[0]


def _tarball(path, files):
    with tarfile.open(path, "w:gz") as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))


def test_select_takes_the_patterns_and_refuses_a_missing_one(tmp_path):
    pkg = assets.NpmPackage("demo", "1.0.0", "sha512-x", "MIT", "demo-1.0.0", ("dist/*.js", "LICENSE"))
    _tarball(tmp_path / "a.tgz", {"package/dist/a.js": b"a", "package/dist/a.js.map": b"m", "package/LICENSE": b"l"})
    assert assets._select(pkg, tmp_path / "a.tgz") == {"dist/a.js": b"a", "LICENSE": b"l"}
    _tarball(tmp_path / "b.tgz", {"package/dist/a.js": b"a"})
    with pytest.raises(RuntimeError, match="LICENSE"):
        assets._select(pkg, tmp_path / "b.tgz")


def test_integrity_is_npm_sha512():
    # npm's integrity of an empty tarball body: base64 of the sha512 of b""
    assert assets._integrity(b"") == (
        "sha512-z4PhNX7vuL3xVChQ1m2AB9Yg5AULVxXcg/SpIdNs6c5H0NE8XYXysP+DGNKHfuwvY7kxvUdBeoGlODJ6+SfaPg=="
    )
