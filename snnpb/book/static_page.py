"""The chapters' widgets on the static page (the built book, no Python behind it).

A widget's saved state draws its controls and the figure of their last values; moving a control
then changes nothing, unless the chapter stored the figure of its every value (a control with the
class `OFFLINE`, see `snnpb.book.widgets.ConceptBlender.store_steps`: the vendored widget
JavaScript switches between those figures by itself). So on the page:

- `disable_static_controls` greys out every other control, so none looks live and does nothing;
- `static_note` is shown above each widget: which of its controls work on this page, and the live
  routes one click away (`snnpb.book.publish.live_links`: Binder, Colab, the reader's JupyterLab).

Both work on the saved state (the notebook's `widgets` metadata) and are applied when the book is
built (book/_ext/offline_book.py); the stored notebooks keep their live state.
"""

from __future__ import annotations

import html

WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
OFFLINE = "snnpb-offline"  # a control whose every value has its figure stored with the page
REF = "IPY_MODEL_"
STORED_BUDGET = 1_000_000  # bytes: the most figures one widget stores for the static page


def _refs(value):
    if isinstance(value, str) and value.startswith(REF):
        yield value[len(REF) :]
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _refs(v)
    elif isinstance(value, dict):
        for v in value.values():
            yield from _refs(v)


def _models(state: dict) -> dict:
    return state.get("state", state)


CONTROLS = {
    f"{name}Model"
    for name in (
        "FloatSlider",
        "IntSlider",
        "FloatRangeSlider",
        "IntRangeSlider",
        "FloatLogSlider",
        "SelectionSlider",
        "SelectionRangeSlider",
        "Dropdown",
        "Select",
        "SelectMultiple",
        "RadioButtons",
        "ToggleButtons",
        "ToggleButton",
        "Button",
        "Checkbox",
        "Text",
        "Textarea",
        "FloatText",
        "IntText",
        "BoundedFloatText",
        "BoundedIntText",
        "Play",
    )
}


def is_control(model: dict) -> bool:
    """A model the reader acts on (slider, menu, button, toggle, ...)."""
    return model.get("model_name") in CONTROLS


def works_offline(model: dict) -> bool:
    return OFFLINE in (model.get("state", {}).get("_dom_classes") or [])


def disable_static_controls(state: dict) -> int:
    """Set `disabled` on every control of the saved state that does not work offline; how many."""
    n = 0
    for model in _models(state).values():
        if is_control(model) and not works_offline(model) and not model["state"].get("disabled"):
            model.setdefault("state", {})["disabled"] = True
            n += 1
    return n


def controls_of(state: dict, model_id: str) -> list:
    """The controls in the widget tree of `model_id` (the models it refers to, transitively)."""
    models, seen, todo, found = _models(state), set(), [model_id], []
    while todo:
        mid = todo.pop(0)
        if mid in seen or mid not in models:
            continue
        seen.add(mid)
        model = models[mid]
        if is_control(model):
            found.append(model)
        todo.extend(_refs(model.get("state", {})))
    return found


def static_note(state: dict, model_id: str, links: list) -> str:
    """The HTML note shown above widget `model_id` on the static page."""
    controls = controls_of(state, model_id)
    working = [c for c in controls if works_offline(c)]
    if working:
        names = ", ".join(f"“{html.escape(str(c['state'].get('description', '')).rstrip(': '))}”" for c in working)
        head = (
            f"<strong>On this page</strong> the {names} {'slider works' if len(working) == 1 else 'controls work'}: "
            "the figure of each of its steps is stored with the page. The greyed-out controls need Python "
            "running behind the page."
        )
    else:
        head = (
            "<strong>On this page</strong> the controls are greyed out: they need Python running behind "
            "the page, and the figure shows their starting values."
        )
    routes = " · ".join(f'<a href="{html.escape(href)}">{html.escape(label)}</a>' for label, href in links)
    return f'<div class="snnpb-static-widget">{head} Run it live: {routes}.</div>'
