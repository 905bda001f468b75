"""The browser check finds what it claims to find, on two tiny hand-made pages.

Needs Debian's chromium; skipped where it is missing (CI installs it before running this file
again, after the book build: see .ci/run).
"""

import base64
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_book  # noqa: E402

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (apt-get install chromium)")
PNG = base64.b64encode(
    bytes.fromhex(  # a 1 x 1 PNG
        "89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c489"
        "0000000d4944415478da63f8ffff3f0005fe02fea7d605bb0000000049454e44ae426082"
    )
).decode()


def test_check_flags_a_broken_page_and_passes_a_clean_one(tmp_path):
    (tmp_path / "index.html").write_text(
        "<html><head><title>Clean</title></head><body><main><h1>Clean</h1>"
        f'<img src="data:image/png;base64,{PNG}"><p>No math here, $5 only once.</p></main></body></html>'
    )
    (tmp_path / "broken.html").write_text(
        '<html><head><title>Broken</title><script src="https://cdn.example.org/lib.js"></script></head>'
        '<body><main><h1>Broken</h1><img src="missing.png"><p>Raw TeX: $x^2$ and \\(y\\).</p>'
        "<script>undefined_function();</script></main></body></html>"
    )
    checker = check_book.Checker(tmp_path, CHROMIUM)
    checker.run(("http", "file"))
    clean = [p for p in checker.problems if "index.html" in p]
    broken = [p for p in checker.problems if "broken.html" in p]
    assert clean == []
    for mode in ("http", "file"):
        mine = [p for p in broken if p.startswith(f"[{mode}]")]
        assert any("image did not load" in p for p in mine), mine
        assert any("raw TeX ($...$)" in p for p in mine) and any(r"raw TeX (\( ... \))" in p for p in mine), mine
        assert any("JavaScript error" in p and "undefined_function" in p for p in mine), mine
        assert any("missing.png" in p and "failed request" in p for p in mine), mine
    assert {(b["page"], b["mode"], b["url"]) for b in checker.blocked} == {
        ("broken.html", mode, "https://cdn.example.org/lib.js") for mode in ("http", "file")
    }


def test_check_flags_a_page_wider_than_a_phone_and_a_placeholder_link(tmp_path):
    (tmp_path / "index.html").write_text(
        "<html><head><title>Narrow</title></head><body><main><h1>Narrow</h1>"
        '<div style="overflow-x: auto"><pre>' + "x" * 300 + "</pre></div></main></body></html>"
    )
    (tmp_path / "wide.html").write_text(
        "<html><head><title>Wide</title></head><body><main><h1>Wide</h1>"
        '<div style="width: 600px">a block wider than a phone</div>'
        '<a href="https://github.com/EXAMPLE/snnpb-course-kit">repository</a></main></body></html>'
    )
    checker = check_book.Checker(tmp_path, CHROMIUM)
    checker.run(("http",))
    assert [p for p in checker.problems if "index.html" in p] == []
    wide = [p for p in checker.problems if "wide.html" in p]
    assert any("wide at a 390-px phone screen" in p and "div" in p for p in wide), wide
    assert any("placeholder repository" in p for p in wide), wide
    assert {r["page"]: r["phone_scroll_width"] for r in checker.report["pages"]}["index.html"] <= 390
