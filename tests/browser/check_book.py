"""Open every page of the built book in headless Chromium, with no network, and check it works.

    python tests/browser/check_book.py [--html _build/html] [--json report.json] [--modes http file]

Run it after `jupyter-book build .` (CI: after the strict build, see .ci/run). It needs Debian's
`chromium` (apt-get install chromium) and Playwright for Python (requirements.txt); Playwright
drives the system Chromium, it downloads no browser of its own.

Each page is opened twice: from a server on 127.0.0.1 (what `python -m http.server` gives a
class) and as a file:// URL (the folder copied to a USB stick and `index.html` double-clicked).
Every request that would leave the machine is blocked and recorded: by a request interceptor, and
underneath it by a host-resolver rule that maps every host but 127.0.0.1 to nowhere. The check
fails (exit 1, each problem printed) unless, on every page:

- the page renders: it has a title and a heading, and no uncaught JavaScript error;
- every <img> has loaded (naturalWidth > 0), the images of matplotlib animations included;
- every local file the page asks for exists (no 404, no failed local request);
- on pages with math, MathJax has typeset every math element (`mjx-container`) and no raw TeX
  (`$...$`, `\\(`, `\\[`) is left in the text outside code;
- on pages whose notebook saved widget state (`application/vnd.jupyter.widget-state+json`), every
  saved widget view has been drawn as a widget element;
- on pages with matplotlib JS animations (`anim-state` controls), the first frame is shown;
- a widget control that works on the static page (class `snnpb-offline`: its figures are stored
  with the page, `snnpb.book.static_page`) changes the figure when moved, and every other control
  of a saved widget is disabled, so none looks live and does nothing;
- at a phone's width (390 px) the page is no wider than the screen (document scroll width <= 390:
  wide code, tables and equations scroll inside their own box), checked for every page;
- no page links to or names a placeholder repository (github.com/EXAMPLE/...);
- and no request left the machine: not one non-local request was even attempted.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import json
import re
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM_ARGS = [  # headless Chromium that stays on this machine (--headless is Playwright's)
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--no-pings",
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
]
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
WIDGET_TIMEOUT_MS = 20_000  # drawing saved widgets: embed-amd.js is 3.6 MB of JavaScript
PHONE = {"width": 390, "height": 844}  # a phone's screen in CSS pixels
PLACEHOLDER = re.compile(r"github\.com/EXAMPLE\b", re.IGNORECASE)

# runs in the page at the phone's width: how wide the document is, and what sticks out
PHONE_JS = r"""
() => {
  const W = document.documentElement.clientWidth;
  const width = Math.max(document.documentElement.scrollWidth, document.body.scrollWidth);
  const wide = [];
  if (width > W) {
    for (const e of document.querySelectorAll('main *')) {
      const r = e.getBoundingClientRect();
      if (r.right > W + 1 && r.width > 0 && !(e.parentElement && e.parentElement.getBoundingClientRect().right > W + 1)) {
        wide.push(`${e.tagName.toLowerCase()}.${String(e.className).split(' ')[0]} (to ${Math.round(r.right)} px): ${(e.textContent || '').trim().slice(0, 40)}`);
      }
      if (wide.length >= 3) break;
    }
  }
  return {width, viewport: W, wide};
}
"""

# runs in the page: each control that works offline, moved with the keyboard, changes its widget's figure
OFFLINE_JS = r"""
async () => {
  const shown = w => [...w.querySelectorAll('img')].filter(i => i.offsetParent !== null).map(i => i.src).join(' ');
  const results = [];
  for (const control of document.querySelectorAll('.snnpb-offline')) {
    const widget = control.closest('div.cell_output') || document.body;
    const handle = control.querySelector('.noUi-handle, input, select');
    if (!handle) { results.push({ok: false, what: 'no handle'}); continue; }
    const before = shown(widget);
    handle.focus();
    for (const key of ['ArrowRight', 'ArrowRight']) {
      handle.dispatchEvent(new KeyboardEvent('keydown', {key, bubbles: true}));
    }
    await new Promise(r => setTimeout(r, 400));
    results.push({ok: before !== shown(widget), what: (control.textContent || '').trim().slice(0, 40)});
  }
  const disabled = [...document.querySelectorAll('.jupyter-widgets')].filter(e => !e.closest('.snnpb-offline'))
    .flatMap(e => [...e.querySelectorAll(':scope > input, :scope > select, :scope > button, :scope > .noUi-target, :scope .widget-toggle-buttons button')])
    .filter(e => !(e.disabled || e.hasAttribute('disabled'))).length;
  return {results, enabled_elsewhere: disabled};
}
"""
MATH_TIMEOUT_MS = 20_000

# runs in the page: what the checks need, in one round trip
PAGE_FACTS_JS = r"""
() => {
  const textOutsideCode = (() => {
    const main = document.querySelector('main') || document.body;
    const clone = main.cloneNode(true);
    clone.querySelectorAll('pre, code, script, style, mjx-container, .highlight, textarea').forEach(e => e.remove());
    return clone.textContent;
  })();
  const imgs = Array.from(document.images).map(i => ({
    src: (i.currentSrc || i.src || '').slice(0, 120), ok: i.complete && i.naturalWidth > 0, id: i.id}));
  const math = Array.from(document.querySelectorAll('.math'));
  return {
    title: document.title,
    heading: (document.querySelector('main h1') || {}).textContent || '',
    images: imgs,
    math_elements: math.length,
    math_untypeset: math.filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.slice(0, 60)),
    mjx_containers: document.querySelectorAll('mjx-container').length,
    mathjax_loaded: typeof window.MathJax === 'object' && !!window.MathJax.version,
    mathjax_version: (window.MathJax && window.MathJax.version) || null,
    text: textOutsideCode,
    widget_views: document.querySelectorAll('script[type="application/vnd.jupyter.widget-view+json"]').length,
    widget_elements: document.querySelectorAll('.jupyter-widgets.widget-inline-hbox, .jupyter-widgets.widget-vbox, .jupyter-widgets.widget-hbox, .jupyter-widgets').length,
    widget_errors: document.querySelectorAll('.jupyter-widgets-error-widget').length,
    animations: document.querySelectorAll('.anim-state').length,
    animation_frames_shown: Array.from(document.querySelectorAll('img[id^="_anim_img"]')).filter(i => i.complete && i.naturalWidth > 0).length,
  };
}
"""
HINTS = {  # what to do about a blocked request, by a part of its URL
    "font-awesome/4.4.0": "matplotlib's to_jshtml() links Font Awesome 4 from a CDN: drop that <link> from the "
    "player's HTML (the book theme ships Font Awesome, the buttons keep their icons)",
    "thebe": "sphinx-thebe loads thebe from a CDN only when 'Live Code' is clicked; it was loaded on page load",
    "jsdelivr.net/npm/@jupyter-widgets": "a widget module not bundled in html-manager: vendor it (snnpb/book/assets.py)",
}
RAW_TEX = [
    (re.compile(r"\\\(|\\\)"), r"\( ... \)"),
    (re.compile(r"\\\[|\\\]"), r"\[ ... \]"),
    (re.compile(r"(?<![\w$\\])\$(?!\s)[^$\n]{1,200}(?<!\s)\$(?![\w$])"), "$...$"),
    (re.compile(r"\\begin\{"), r"\begin{...}"),
]


def serve(folder: Path):
    """A quiet static server for `folder` on 127.0.0.1 (a free port), in a daemon thread."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    handler = functools.partial(Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def pages_of(html: Path) -> list[Path]:
    """Every HTML page of the build, index first (the folders of static files excluded)."""
    skip = {"_static", "_sources", "_images"}
    pages = [p for p in sorted(html.rglob("*.html")) if not skip & set(p.relative_to(html).parts)]
    pages.sort(key=lambda p: p.name != "index.html")
    return pages


def is_local(url: str, port: int | None) -> bool:
    parts = urlsplit(url)
    if parts.scheme in ("file", "data", "blob", "about", "chrome-error"):
        return True
    return parts.scheme in ("http", "https") and parts.hostname == "127.0.0.1" and parts.port == port


class Checker:
    def __init__(self, html: Path, browser_path: str):
        self.html = html.resolve()
        self.browser_path = browser_path
        self.problems: list[str] = []
        self.blocked: list[dict] = []
        self.report: dict = {"pages": []}
        self.phone_mode = "http"  # the mode whose pass also opens every page at a phone's width

    def problem(self, page: str, mode: str, what: str):
        self.problems.append(f"[{mode}] {page}: {what}")

    def run(self, modes=("http", "file")):
        from playwright.sync_api import sync_playwright

        pages = pages_of(self.html)
        self.phone_mode = modes[0]
        if not pages:
            raise SystemExit(f"no HTML pages under {self.html}: build the book first (jupyter-book build .)")
        server = serve(self.html)
        port = server.server_address[1]
        profile = tempfile.mkdtemp(prefix="check-book-chromium-")
        try:
            with sync_playwright() as p:
                context = p.chromium.launch_persistent_context(
                    profile,
                    executable_path=self.browser_path,
                    headless=True,
                    args=CHROMIUM_ARGS,
                    viewport={"width": 1280, "height": 900},
                    service_workers="block",
                )
                try:
                    for mode in modes:
                        for path in pages:
                            rel = path.relative_to(self.html).as_posix()
                            url = f"http://127.0.0.1:{port}/{rel}" if mode == "http" else path.as_uri()
                            self.check_page(context, url, rel, mode, port if mode == "http" else None)
                finally:
                    context.close()
        finally:
            server.shutdown()
            shutil.rmtree(profile, ignore_errors=True)

    def check_page(self, context, url: str, rel: str, mode: str, port):
        page = context.new_page()
        errors, failed = [], []

        def route(r):
            if is_local(r.request.url, port):
                r.continue_()
            else:
                self.blocked.append({"page": rel, "mode": mode, "url": r.request.url})
                r.abort("blockedbyclient")

        page.route("**/*", route)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("requestfailed", lambda r: failed.append(f"{r.url} ({r.failure})") if is_local(r.url, port) else None)
        page.on("response", lambda r: failed.append(f"{r.url} (HTTP {r.status})") if r.status >= 400 else None)
        source = (self.html / rel).read_text(encoding="utf-8", errors="replace")
        has_widgets = WIDGET_STATE in source
        start = time.perf_counter()
        try:
            page.goto(url, wait_until="load", timeout=60_000)
        except Exception as exc:  # noqa: BLE001 - reported, not raised: check the other pages too
            self.problem(rel, mode, f"did not load: {exc}")
            page.close()
            return
        if re.search(
            r'http-equiv="refresh"', source, re.IGNORECASE
        ):  # index.html forwards to the first page: follow it
            try:
                page.wait_for_url(lambda u: u != url, timeout=10_000)
                page.wait_for_load_state("load")
            except Exception as exc:  # noqa: BLE001
                self.problem(rel, mode, f"does not forward to a page: {exc}")
            if not is_local(page.url, port):
                self.problem(rel, mode, f"forwards off the machine: {page.url}")
        # images below the fold: make every lazy image load, then wait for all of them
        page.evaluate("""async () => {
            document.querySelectorAll('img[loading="lazy"]').forEach(i => i.loading = 'eager');
            await Promise.all(Array.from(document.images).map(i => i.complete ? null :
                new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
        }""")
        if page.evaluate("() => document.querySelectorAll('.math').length") > 0:
            try:
                page.wait_for_function(
                    "() => window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=MATH_TIMEOUT_MS
                )
                page.evaluate("() => MathJax.startup.promise")
            except Exception:  # noqa: BLE001 - reported below as untypeset math
                pass
        if has_widgets:
            try:
                page.wait_for_function(
                    "() => document.querySelectorAll('.jupyter-widgets').length >= "
                    "document.querySelectorAll('script[type=\"application/vnd.jupyter.widget-view+json\"]').length",
                    timeout=WIDGET_TIMEOUT_MS,
                )
            except Exception:  # noqa: BLE001 - reported below
                pass
        page.wait_for_timeout(200)  # let late requests (fonts) start, so they are seen
        facts = page.evaluate(PAGE_FACTS_JS)
        offline = page.evaluate(OFFLINE_JS) if has_widgets and mode == "http" else None
        page.close()
        forwards = bool(re.search(r'http-equiv="refresh"', source, re.IGNORECASE))
        phone = self.check_phone(context, url, rel, mode, has_widgets, forwards) if mode == self.phone_mode else None
        seconds = time.perf_counter() - start

        if not facts["title"].strip():
            self.problem(rel, mode, "no <title>")
        if not facts["heading"].strip() and rel not in ("genindex.html", "search.html"):
            self.problem(rel, mode, "no <h1> in <main>")
        for e in errors:
            self.problem(rel, mode, f"JavaScript error: {e[:300]}")
        for f in failed:
            self.problem(rel, mode, f"failed request: {f}")
        for img in facts["images"]:
            if not img["ok"]:
                self.problem(rel, mode, f"image did not load: {img['src']}")
        if facts["math_elements"]:
            if not facts["mathjax_loaded"]:
                self.problem(rel, mode, "MathJax did not load")
            for m in facts["math_untypeset"][:5]:
                self.problem(rel, mode, f"math not typeset: {m!r}")
        for pattern, name in RAW_TEX:
            hit = pattern.search(facts["text"])
            if hit:
                context = facts["text"][max(0, hit.start() - 40) : hit.end() + 40].replace("\n", " ")
                self.problem(rel, mode, f"raw TeX ({name}) in the text: ...{context}...")
        if has_widgets:
            if facts["widget_views"] == 0:
                self.problem(rel, mode, "widget state saved but no widget view in the page")
            if facts["widget_elements"] < facts["widget_views"]:
                self.problem(
                    rel,
                    mode,
                    f"{facts['widget_views']} saved widget views, {facts['widget_elements']} widget elements drawn",
                )
            if facts["widget_errors"]:
                self.problem(rel, mode, f"{facts['widget_errors']} widgets drawn as errors")
        if facts["animations"] and facts["animation_frames_shown"] < facts["animations"]:
            self.problem(rel, mode, f"{facts['animations']} animations, {facts['animation_frames_shown']} show a frame")
        if offline:
            for r in offline["results"]:
                if not r["ok"]:
                    self.problem(rel, mode, f"a control that works offline did not change its figure: {r['what']!r}")
            if offline["enabled_elsewhere"]:
                self.problem(
                    rel,
                    mode,
                    f"{offline['enabled_elsewhere']} widget controls look live on the static page "
                    "but do nothing (not disabled)",
                )
        if PLACEHOLDER.search(source):
            self.problem(rel, mode, "names the placeholder repository github.com/EXAMPLE")
        if phone and phone["width"] > PHONE["width"]:
            self.problem(
                rel,
                mode,
                f"{phone['width']} px wide at a {PHONE['width']}-px phone screen: " + "; ".join(phone["wide"]),
            )

        self.report["pages"].append(
            {
                "page": rel,
                "mode": mode,
                "seconds": round(seconds, 2),
                "title": facts["title"],
                "images": len(facts["images"]),
                "images_loaded": sum(i["ok"] for i in facts["images"]),
                "math_elements": facts["math_elements"],
                "mjx_containers": facts["mjx_containers"],
                "mathjax_version": facts["mathjax_version"],
                "widget_state": has_widgets,
                "widget_views": facts["widget_views"],
                "widget_elements": facts["widget_elements"],
                "animations": facts["animations"],
                "errors": len(errors),
                "failed_requests": len(failed),
                "phone_scroll_width": phone["width"] if phone else None,
                "offline_controls": len(offline["results"]) if offline else 0,
            }
        )

    def check_phone(self, context, url: str, rel: str, mode: str, has_widgets: bool, forwards: bool = False):
        """The page at a phone's width: its document scroll width and what sticks out (a page
        that forwards, index.html: the page it forwards to)."""
        page = context.new_page()
        page.set_viewport_size(PHONE)
        page.route(
            "**/*",
            lambda r: r.continue_() if is_local(r.request.url, urlsplit(url).port) else r.abort("blockedbyclient"),
        )
        try:
            page.goto(url, wait_until="load", timeout=60_000)
            if forwards:
                page.wait_for_url(lambda u: u != url, timeout=10_000)
                page.wait_for_load_state("load")
            if has_widgets:
                try:
                    page.wait_for_function(
                        "() => document.querySelectorAll('.jupyter-widgets').length >= "
                        "document.querySelectorAll('script[type=\"application/vnd.jupyter.widget-view+json\"]').length",
                        timeout=WIDGET_TIMEOUT_MS,
                    )
                except Exception:  # noqa: BLE001 - the 1280-px pass reports widgets that do not draw
                    pass
            page.wait_for_timeout(300)
            return page.evaluate(PHONE_JS)
        except Exception as exc:  # noqa: BLE001
            self.problem(rel, mode, f"did not load at {PHONE['width']} px: {exc}")
            return None
        finally:
            page.close()

    def summary(self) -> dict:
        rows = self.report["pages"]
        by_mode = {}
        for mode in sorted({r["mode"] for r in rows}):
            mine = [r for r in rows if r["mode"] == mode]
            by_mode[mode] = {
                "pages": len(mine),
                "images": sum(r["images"] for r in mine),
                "images_loaded": sum(r["images_loaded"] for r in mine),
                "math_pages": sum(r["math_elements"] > 0 for r in mine),
                "mjx_containers": sum(r["mjx_containers"] for r in mine),
                "widget_pages": [r["page"] for r in mine if r["widget_state"]],
                "widget_elements": sum(r["widget_elements"] for r in mine if r["widget_state"]),
                "animation_pages": [r["page"] for r in mine if r["animations"]],
                "phone_widest": max((r["phone_scroll_width"] or 0 for r in mine), default=0),
                "phone_pages": sum(r["phone_scroll_width"] is not None for r in mine),
                "offline_controls": sum(r["offline_controls"] for r in mine),
                "requests_blocked": sum(b["mode"] == mode for b in self.blocked),
                "seconds": round(sum(r["seconds"] for r in mine), 1),
            }
        return by_mode


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--html", default=str(ROOT / "_build" / "html"), help="the built book (default: %(default)s)")
    parser.add_argument(
        "--browser",
        default=shutil.which("chromium") or "/usr/bin/chromium",
        help="the Chromium executable (default: %(default)s)",
    )
    parser.add_argument(
        "--modes",
        nargs="+",
        choices=("http", "file"),
        default=["http", "file"],
        help="open the pages from a local server, as files, or both (default)",
    )
    parser.add_argument("--json", help="write the full report (every page, every blocked request) here")
    args = parser.parse_args(argv)
    if not Path(args.browser).exists():
        print(f"no Chromium at {args.browser}: apt-get install chromium (or pass --browser)", file=sys.stderr)
        return 2
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        print("Playwright for Python is missing: python -m pip install -r requirements.txt", file=sys.stderr)
        return 2
    checker = Checker(Path(args.html), args.browser)
    checker.run(tuple(args.modes))
    summary = checker.summary()
    checker.report.update(summary=summary, blocked=checker.blocked, problems=checker.problems)
    if args.json:
        sys.path.insert(0, str(ROOT))
        from snnpb.atomic import atomic_open

        with atomic_open(args.json, "w") as f:
            json.dump(checker.report, f, indent=1)
    for mode, s in summary.items():
        widgets = (
            f"{len(s['widget_pages'])} with saved widgets ({s['widget_elements']} widget elements drawn)"
            if s["widget_pages"]
            else "no widget pages"
        )
        anims = f"{len(s['animation_pages'])} with animations" if s["animation_pages"] else "no animation pages"
        print(
            f"{mode:4s}: {s['pages']} pages in {s['seconds']} s; images {s['images_loaded']}/{s['images']} loaded; "
            f"{s['math_pages']} pages with math ({s['mjx_containers']} equations typeset); {widgets}; {anims}; "
            f"{s['requests_blocked']} non-local requests blocked"
            + (
                f"; {s['phone_pages']} pages at {PHONE['width']} px, the widest {s['phone_widest']} px"
                if s["phone_pages"]
                else ""
            )
            + (f"; {s['offline_controls']} offline controls moved" if s["offline_controls"] else "")
        )
    for b in checker.blocked[:20]:
        hint = next((h for part, h in HINTS.items() if part in b["url"]), "")
        print(f"  blocked [{b['mode']}] {b['page']}: {b['url']}" + (f"\n    hint: {hint}" if hint else ""))
    if checker.blocked:
        checker.problems.append(f"{len(checker.blocked)} requests tried to leave the machine")
    if checker.problems:
        print(f"\nFAILED: {len(checker.problems)} problems", file=sys.stderr)
        for p in checker.problems:
            print("  " + p, file=sys.stderr)
        return 1
    print("book check passed: every page renders offline")
    return 0


if __name__ == "__main__":
    sys.exit(main())
