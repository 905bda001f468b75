"""Interaction labels, strict parsing and the training blocks (book/choices.md, Conventions and 5)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from snnpb.interactions import (
    ALL_INTERACTIONS,
    ALL_LABELS,
    COLOURS,
    HUES_DEG,
    OFFSETS_DEG,
    ROW_NAMES,
    VALID_BLOCKS,
    VALID_FORMS,
    Interaction,
    as_interaction,
    block,
    format_label,
    parse_label,
    trained_mask,
)


def test_36_distinct_interactions():
    assert len(ALL_INTERACTIONS) == 36
    assert len(set(ALL_INTERACTIONS)) == 36
    assert len(set(ALL_LABELS)) == 36
    assert sum(i.is_moveto for i in ALL_INTERACTIONS) == 6
    orient = {(i.colour, i.offset_deg) for i in ALL_INTERACTIONS if not i.is_moveto}
    assert orient == {(c, o) for c in COLOURS for o in OFFSETS_DEG}


def test_paper_label_spelling():
    # book/choices.md, Conventions: exactly the paper's spelling, sign always written, '+0' for offset zero
    assert "moveto-cyan" in ALL_LABELS
    assert "orientto-cyan+18" in ALL_LABELS
    assert "orientto-blue-30" in ALL_LABELS
    assert "orientto-green+0" in ALL_LABELS
    assert "orientto-green0" not in ALL_LABELS and "orientto-green-0" not in ALL_LABELS


@pytest.mark.parametrize("label", ALL_LABELS)
def test_round_trip(label):
    it = parse_label(label)
    assert format_label(it) == label
    assert it.label == label == str(it)
    assert parse_label(format_label(it)) == it
    assert as_interaction(label) == it and as_interaction(it) is it


BAD_LABELS = [
    "moveto-pink",  # unknown colour
    "orientto-teal+0",
    "orientto-cyan",  # orientto without an offset
    "moveto-cyan+0",  # moveto with an offset
    "moveto-cyan-18",
    "orientto-cyan+018",  # leading zero
    "orientto-cyan+19",  # offset not one of the five
    "orientto-cyan-0",  # only '+0' is canonical
    "orientto-cyan18",  # unsigned offset
    "Moveto-cyan",  # wrong case
    "moveto-Cyan",
    "ORIENTTO-CYAN+18",
    " moveto-cyan",  # whitespace
    "moveto-cyan ",
    "moveto-cyan\n",
    "orientto-cyan +18",
    "orientto-cyan+ 18",
    "moveto cyan",
    "",
    "orient-cyan+0",  # the table row name is not a label
    "moveto-",
]


def _assert_lists_valid_forms(message: str):
    assert VALID_FORMS in message
    for colour in COLOURS:
        assert colour in message
    for offset in OFFSETS_DEG:
        assert f"{offset:+d}" in message


@pytest.mark.parametrize("label", BAD_LABELS)
def test_strict_parsing(label):
    with pytest.raises(ValueError) as info:
        parse_label(label)
    _assert_lists_valid_forms(str(info.value))
    assert repr(label) in str(info.value) or "offset" in str(info.value)


def test_non_string_label():
    with pytest.raises(ValueError) as info:
        parse_label(18)
    _assert_lists_valid_forms(str(info.value))


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(
        st.text(max_size=25),
        st.sampled_from(ALL_LABELS).flatmap(
            lambda l: st.tuples(st.just(l), st.text(max_size=3), st.text(max_size=3)).map(lambda t: t[1] + t[0] + t[2])
        ),
    )
)
def test_anything_but_a_label_is_refused(text):
    """A string parses exactly when it is one of the 36 labels (hypothesis: random text and
    labels with random characters around them)."""
    if text in ALL_LABELS:
        assert format_label(parse_label(text)) == text
    else:
        with pytest.raises(ValueError) as info:
            parse_label(text)
        _assert_lists_valid_forms(str(info.value))


@pytest.mark.parametrize(
    "args",
    [
        ("moveto", "cyan", 0),
        ("orientto", "cyan", None),
        ("orientto", "cyan", 19),
        ("turnto", "cyan", None),
        ("moveto", "pink", None),
    ],
)
def test_constructor_validates(args):
    with pytest.raises(ValueError) as info:
        Interaction(*args)
    assert VALID_FORMS in str(info.value)


def test_table_layout():
    for k, it in enumerate(ALL_INTERACTIONS):
        assert it.index == k
        assert (it.row, it.column) == divmod(k, 6)
        assert it.colour == COLOURS[it.column]
        if it.is_moveto:
            assert it.row == 0 and ROW_NAMES[0] == "moveto" and it.offset == 0.0
        else:
            assert ROW_NAMES[it.row] == f"orient{it.offset_deg:+d}"
            assert OFFSETS_DEG[it.row - 1] == it.offset_deg
            assert it.offset == pytest.approx(math.radians(it.offset_deg))
        assert it.hue == pytest.approx(math.radians(HUES_DEG[it.colour]))
    assert ROW_NAMES == ("moveto", "orient-30", "orient-18", "orient+0", "orient+18", "orient+30")
    assert COLOURS == ("blue", "cyan", "green", "yellow", "orange", "magenta")


@pytest.mark.parametrize("name,size", [("1", 1), ("2", 1), ("3", 7), ("4", 21), ("4-hard", 21)])
def test_block_sizes(name, size):
    its = block(name)
    assert len(its) == size == len(set(its))
    assert list(its) == sorted(its, key=lambda i: i.index)  # canonical order
    mask = trained_mask(name)
    assert mask.shape == (6, 6) and mask.dtype == bool and mask.sum() == size
    for it in its:
        assert mask[it.row, it.column]


def test_blocks_1_to_3():
    assert [i.label for i in block(1)] == ["orientto-cyan+0"]
    assert [i.label for i in block("2")] == ["moveto-cyan"]
    assert {i.label for i in block(3)} == {"moveto-blue"} | {f"orientto-{c}+0" for c in COLOURS}


def test_block4_constraints():
    its = set(block("4"))
    labels = {i.label for i in its}
    # the paper fixes these two as untrained
    assert "orientto-cyan-30" not in labels
    assert "orientto-cyan+18" not in labels
    assert {f"moveto-{c}" for c in COLOURS} <= labels
    orient = [i for i in its if not i.is_moveto]
    assert len(orient) == 15
    for offset in OFFSETS_DEG:
        assert len({i.colour for i in orient if i.offset_deg == offset}) >= 2
    for colour in COLOURS:
        assert len({i.offset_deg for i in orient if i.colour == colour}) >= 2


def test_block4_is_the_spec_table():
    spec = {  # book/choices.md, Interactions and blocks
        "blue": (-30, 18),
        "cyan": (-18, 0, 30),
        "green": (-30, 0, 18),
        "yellow": (-30, -18, 30),
        "orange": (-18, 18),
        "magenta": (0, 30),
    }
    want = {Interaction("moveto", c) for c in COLOURS} | {
        Interaction("orientto", c, o) for c, offs in spec.items() for o in offs
    }
    assert set(block("4")) == want
    for offset in OFFSETS_DEG:  # the choices page: every offset for three colours
        assert sum(offset in offs for offs in spec.values()) == 3


def test_block4_hard_withholds_every_orientto_blue():
    its = block("4-hard")
    assert not [i for i in its if i.colour == "blue" and not i.is_moveto]
    assert {f"moveto-{c}" for c in COLOURS} <= {i.label for i in its}
    for offset in OFFSETS_DEG:
        assert len({i.colour for i in its if i.offset_deg == offset}) >= 2


@pytest.mark.parametrize("name", ["5", "0", "4hard", "block4", "", None, 4.5])
def test_unknown_block(name):
    with pytest.raises(ValueError) as info:
        block(name)
    for valid in VALID_BLOCKS:
        assert repr(valid)[1:-1] in str(info.value)
    assert "valid blocks" in str(info.value)
    with pytest.raises(ValueError):
        trained_mask(name)


def test_valid_blocks():
    assert VALID_BLOCKS == ("1", "2", "3", "4", "4-hard")
    assert block(4) == block("4")
    assert np.array_equal(trained_mask(4), trained_mask("4"))
