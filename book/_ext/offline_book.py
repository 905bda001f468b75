"""Sphinx extension for the offline book: pages load each script once, and nothing from a CDN.

1. sphinx-thebe 0.3.1 and sphinx-togglebutton add their inline configuration scripts twice under
   Sphinx 7.4 (they call `add_js_file` in an event that runs after the HTML builder has copied the
   registry's scripts), so every page declared `const THEBE_JS_URL` twice and the browser reported
   a SyntaxError on load. Exact repeats (same file or same inline body, same attributes) are
   dropped from each page's script list, keeping the first.
2. matplotlib's JavaScript animation player (`FuncAnimation.to_jshtml`) starts with a <link> to
   Font Awesome 4 on a public CDN, for the icons of its buttons. The book theme already ships Font
   Awesome, which draws the same `fa fa-play` icons, so the link is removed from the page: the
   stored notebooks keep it, the built book makes no request for it.

3. The kit's public address (`repository: url:` in _config.yml, see `snnpb.book.publish`) turns
   the launch buttons (Binder, Colab) and the repository button on; with no address they are left
   out, since every one of them would lead nowhere. Every chapter's first cell is the install cell
   for the configured address (the stored one is replaced on the page if it differs, with a warning:
   Colab opens the stored one, `python -m snnpb.book.publish` writes it).
4. Widgets on the static page: a control whose figure was not stored for its every value (the
   explorer's sliders, the menus) is shown disabled, and above each widget a note says which
   controls work on the page and links the live routes (Binder, Colab, the reader's JupyterLab).
   A control the chapter stored every figure of (class `snnpb-offline`, `snnpb.book.widgets`)
   keeps working: the vendored widget JavaScript switches between its stored figures.
5. The theme copies two Jinja macro files (webpack-macros.html) into _static/; they are no pages
   of the book, so they are removed from the build.
6. Every figure of a page (the chapters' output images and the book's figures) is a link to its
   image file: on a phone a tap opens it full size.

Registered in _config.yml (sphinx: local_extensions). tests/browser/check_book.py checks them.
"""

import re
from pathlib import Path

from sphinx.util import logging

LOG = logging.getLogger(__name__)
CHAPTER = re.compile(r"^book/\d\d_[\w-]+$")

# the exact tag matplotlib's animation template writes (matplotlib/_animation_data.py, JS_INCLUDE)
MATPLOTLIB_FONT_AWESOME = re.compile(
    r'<link rel="stylesheet"\s+href="https://maxcdn\.bootstrapcdn\.com/font-awesome/4\.4\.0/css/font-awesome\.min\.css">\s*'
)


def _key(script):
    """What makes two entries the same script; an inline one is added with filename None or ''."""
    attributes = getattr(script, "attributes", {}) or {}
    filename = str(getattr(script, "filename", script) or "")
    return filename, tuple(sorted((k, str(v)) for k, v in attributes.items()))


def dedupe_scripts(app, pagename, templatename, context, doctree):
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, kept = set(), []
    for script in scripts:
        key = _key(script)
        if key not in seen:
            seen.add(key)
            kept.append(script)
    scripts[:] = kept  # in place: handlers after this one add to the same list


def drop_cdn_font_awesome(app, pagename, templatename, context, doctree):
    body = context.get("body")
    if body and "font-awesome/4.4.0" in body:
        context["body"] = MATPLOTLIB_FONT_AWESOME.sub("", body)


def buttons_from_address(app, config):
    """Launch and repository buttons only where the public address is set (3.)."""
    from snnpb.book import publish

    options = config.html_theme_options
    url = options.get("repository_url") or ""
    if url:
        options["repository_url"] = url = publish.validate(url)  # a placeholder stops the build
    options["use_repository_button"] = bool(url)
    if not url:
        options.pop("launch_buttons", None)


def chapter_source(app, docname, source):
    """A chapter notebook as the page shows it: the configured install cell (3.), its widgets'
    controls disabled unless they work offline, and the live routes beside each widget (4.)."""
    if not CHAPTER.match(docname) or not app.env.doc2path(docname).endswith(".ipynb"):
        return
    import nbformat

    from snnpb.book import publish
    from snnpb.book import static_page as widgets

    nb = nbformat.reads(source[0], as_version=4)
    url = app.config.html_theme_options.get("repository_url") or ""
    first = next((c for c in nb.cells if c.cell_type == "code"), None)
    want = publish.install_cell(url)
    if first is None or not first.source.startswith(publish.MARK):
        LOG.warning(f"{docname}: the first code cell is not the install cell", location=docname)
    elif first.source != want:
        LOG.warning(
            f"{docname}: the stored install cell is not the one for {url or 'no public address'} "
            f"(_config.yml): run python -m snnpb.book.publish",
            location=docname,
        )
        first.source = want
    state = nb.metadata.get("widgets", {}).get(widgets.WIDGET_STATE)
    if state:
        notebook = f"book/{Path(app.env.doc2path(docname)).name}"
        branch = app.config.html_theme_options.get("repository_branch") or "main"
        launch = app.config.html_theme_options.get("launch_buttons") or {}
        links = publish.live_links(
            url,
            notebook,
            branch,
            setup_href=f"{publish.SETUP_PAGE}.html#set-up",
            binderhub=launch.get("binderhub_url"),
            colab=launch.get("colab_url"),
        )
        widgets.disable_static_controls(state)
        for cell in nb.cells:
            if cell.cell_type != "code":
                continue
            outputs = []
            for out in cell.get("outputs", []):
                view = out.get("data", {}).get(widgets.WIDGET_VIEW)
                if view:
                    note = widgets.static_note(state, view["model_id"], links)
                    outputs.append(nbformat.v4.new_output("display_data", data={"text/html": note}))
                outputs.append(out)
            cell["outputs"] = outputs
    source[0] = nbformat.writes(nb)


IMG = re.compile(r'(<a\b[^>]*>\s*)?(<img\b[^>]*\bsrc="([^"]*_images/[^"]+)"[^>]*>)')


def figures_open_full_size(app, pagename, templatename, context, doctree):
    """Wrap every image of the page that is not in a link yet in a link to its file (6.)."""
    body = context.get("body")
    if not body or "_images/" not in body:
        return

    def wrap(m):
        if m.group(1):  # already a link (Sphinx links a scaled figure to its file)
            return m.group(0)
        return f'<a class="snnpb-full-size" href="{m.group(3)}" title="open the figure full size">{m.group(2)}</a>'

    context["body"] = IMG.sub(wrap, body)


def drop_theme_macros(app, exception):
    """The theme's Jinja macro files in _static/ are no pages (5.)."""
    if exception is None and app.builder.format == "html":
        for name in ("webpack-macros.html", "sbt-webpack-macros.html"):
            (Path(app.outdir) / "_static" / name).unlink(missing_ok=True)


def setup(app):
    app.connect("config-inited", buttons_from_address)
    app.connect("source-read", chapter_source)
    # early: a handler that returns a template name ends the event (emit_firstresult)
    app.connect("html-page-context", dedupe_scripts, priority=100)
    app.connect("html-page-context", drop_cdn_font_awesome, priority=100)
    app.connect("html-page-context", figures_open_full_size, priority=100)
    app.connect("build-finished", drop_theme_macros)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
