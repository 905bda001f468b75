"""The book's layout helpers (issue: a book students can read): tables shown as tables, figures
that fit the column with legible text, no empty panels, and the chapters' row-by-row imitation
test under a progress bar giving the same table as one call."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from snnpb.book import chapters, figures_tables
from snnpb.imitation import ImitationConfig, imitation_test, still_policy_for, teacher_policy_for

COLUMN_IN = 6.9  # the book's column at 1280 px: about 690 px at the 100 dpi of the inline figures


def fake_results():
    rng = np.random.default_rng(1)
    return {
        (b, s): {k: rng.uniform(0, 1, (6, 6)) for k in (0, 1, 2)} for b in "1234" for s in figures_tables.SETUP_TITLES
    }


def small_texts(fig, size=9):
    """The visible texts of a figure (tick labels, titles, legends, cell numbers) below `size` pt."""
    fig.canvas.draw()
    texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]
    return [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < size]


def test_markdown_table_text_and_html():
    t = figures_tables.markdown_table(["b [cm]", "moveto"], [["**8**", "78.9"], ["`6`", "a|b <c>"]])
    assert str(t).splitlines() == ["| b [cm] | moveto |", "|:---|---:|", "| **8** | 78.9 |", "| `6` | a\\|b <c> |"]
    html = t._repr_html_()
    assert html.count("<tr>") == 3 and "<b>8</b>" in html and "&lt;c&gt;" in html
    assert "<code>6</code>" in html
    assert 'style="text-align: right">78.9' in html
    with pytest.raises(ValueError):
        figures_tables.markdown_table(["a", "b"], [["only one"]])
    with pytest.raises(ValueError):
        figures_tables.markdown_table(["a", "b"], [], align="l")


@pytest.mark.parametrize(
    "make",
    [
        lambda r, c: figures_tables.plot_block_comparison("1", "hue-linear", r, c),
        lambda r, c: figures_tables.plot_seed_spread("2", "rgb-linear", r),
        lambda r, c: figures_tables.plot_setup_overview("3", r, c),
    ],
    ids=["comparison", "seed spread", "overview"],
)
def test_block_figures_fit_the_column_with_9pt_text(make):
    fig = make(fake_results(), {0: np.full((6, 6), 0.1)})
    assert fig.get_figwidth() <= COLUMN_IN
    assert small_texts(fig) == []
    plt.close(fig)


def test_no_empty_panel_where_the_paper_has_no_table():
    results, chance = fake_results(), {0: np.full((6, 6), 0.1)}
    fig = figures_tables.plot_block_comparison("3", "rgb-linear", results, chance)  # the paper shows none
    assert len(fig.axes) == 2 and "no table" in fig._suptitle.get_text()
    plt.close(fig)
    fig = figures_tables.plot_block_comparison("3", "hue-linear", results, chance)  # the paper shows one
    assert len(fig.axes) == 4
    plt.close(fig)
    fig = figures_tables.plot_setup_overview("4", results, chance)
    hidden = [ax for ax in fig.axes if not ax.get_visible()]
    assert len(hidden) == 1 and "no RGB + linear table" in fig._suptitle.get_text()
    plt.close(fig)


@pytest.mark.parametrize("policy_for", [still_policy_for, teacher_policy_for], ids=["still", "teacher"])
def test_imitation_table_row_by_row_equals_one_call(policy_for):
    config = ImitationConfig(scenes=3, steps=30, hold_steps=10)
    whole = imitation_test(policy_for, config, seed=5).success
    rows = chapters.imitation_table(policy_for, seed=5, config=config, desc="test", progress=False)
    np.testing.assert_array_equal(rows, whole)


def test_the_widget_views_fit_the_column_with_legible_text():
    # the widgets show PNGs at FIGURE_DPI: each fits the column at its natural size, so nothing
    # shrinks it, and every text is at least 10 px tall there
    from snnpb.book import concept_views as V

    space = V.ConceptSpace.load()
    scene = V.preset_scene("green left, cyan right")
    figs = [
        V.explorer_figure(space, space.vector("orientto-cyan+18"), scene, steps=60),
        V.blend_figure(space, "orientto-cyan+0", "moveto-green", 0.5, scene, steps=60, sweep_weights=[0.0, 0.5, 1.0]),
        V.scene_editor_figure(space, steps=60),
    ]
    for fig in figs:
        width_px = fig.get_size_inches()[0] * V.FIGURE_DPI
        assert width_px <= COLUMN_IN * 100, width_px
        px = [(text, size * V.FIGURE_DPI / 72) for text, size in small_texts(fig, size=10 * 72 / V.FIGURE_DPI)]
        assert not px, px
