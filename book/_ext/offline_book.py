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

Registered in _config.yml (sphinx: local_extensions). tests/browser/check_book.py checks both.
"""

import re

# the exact tag matplotlib's animation template writes (matplotlib/_animation_data.py, JS_INCLUDE)
MATPLOTLIB_FONT_AWESOME = re.compile(
    r'<link rel="stylesheet"\s+href="https://maxcdn\.bootstrapcdn\.com/font-awesome/4\.4\.0/css/font-awesome\.min\.css">\s*')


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


def setup(app):
    # early: a handler that returns a template name ends the event (emit_firstresult)
    app.connect("html-page-context", dedupe_scripts, priority=100)
    app.connect("html-page-context", drop_cdn_font_awesome, priority=100)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
