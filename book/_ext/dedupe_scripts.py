"""Sphinx extension: each page loads each script once.

sphinx-thebe 0.3.1 and sphinx-togglebutton add their inline configuration scripts twice under
Sphinx 7.4 (they call `add_js_file` in an event that runs after the HTML builder has copied the
registry's scripts), so every page declares `const THEBE_JS_URL` twice and the browser reports a
SyntaxError on load. This drops exact repeats (same file or same inline body, same attributes)
from each page's script list, keeping the first. Registered in _config.yml (local_extensions).
"""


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


def setup(app):
    app.connect("html-page-context", dedupe_scripts, priority=100)  # early: a handler that returns a
    # template name ends the event (emit_firstresult); the repeats are there from the start
    return {"parallel_read_safe": True, "parallel_write_safe": True}
