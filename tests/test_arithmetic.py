"""Concept arithmetic (snnpb.arithmetic): exactly the stated combinations."""

import numpy as np
import pytest

from snnpb import arithmetic as ar
from snnpb.interactions import ALL_LABELS, block, trained_mask

RNG = np.random.default_rng(0)
CONCEPTS = {lab: RNG.normal(size=6) for lab in ALL_LABELS}


def _trained(b):
    return [i.label for i in block(b)]


def test_block3_moveto_is_the_stated_parallelogram():
    terms = ar.parallelograms("moveto-green", _trained("3"))
    assert [str(t) for t in terms] == ["u(moveto-blue) + u(orientto-green+0) - u(orientto-blue+0)"]
    concepts = {lab: CONCEPTS[lab] for lab in _trained("3")}
    u, used = ar.synthesise("moveto-green", concepts)
    assert np.array_equal(u, concepts["moveto-blue"] + concepts["orientto-green+0"] - concepts["orientto-blue+0"])
    assert used == terms
    assert ar.synthesise("orientto-green+18", concepts) == (None, [])  # no offset but 0 was trained: nothing to carry


def test_block4_offset_steps_and_colour_steps():
    trained = _trained("4")
    concepts = {lab: CONCEPTS[lab] for lab in trained}
    # orientto-cyan-30: colours with -30 trained are blue, green, yellow; cyan has -18, 0, +30
    by_offset = ar.parallelograms("orientto-cyan-30", trained, carriers="orientto")
    expected = {
        ("orientto-green-30", "orientto-cyan+0", "orientto-green+0"),
        ("orientto-yellow-30", "orientto-cyan-18", "orientto-yellow-18"),
        ("orientto-yellow-30", "orientto-cyan+30", "orientto-yellow+30"),
    }
    assert {(p.base, p.plus, p.minus) for p in by_offset} == expected
    by_moveto = ar.parallelograms("orientto-cyan-30", trained, carriers="moveto")
    assert {(p.base, p.plus, p.minus) for p in by_moveto} == {
        (f"orientto-{c}-30", "moveto-cyan", f"moveto-{c}") for c in ("blue", "green", "yellow")
    }
    u, terms = ar.synthesise("orientto-cyan-30", concepts)
    assert len(terms) == 6
    hand = np.mean(
        [
            concepts[a] + concepts[b] - concepts[c]
            for a, b, c in expected | {(p.base, p.plus, p.minus) for p in by_moveto}
        ],
        axis=0,
    )
    np.testing.assert_allclose(u, hand, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="carriers"):
        ar.parallelograms("orientto-cyan-30", trained, carriers="colour")


def test_synthesised_vectors_cover_the_untrained_cells():
    for b, n_untrained in (("3", 5), ("4", 15)):
        concepts = {lab: CONCEPTS[lab] for lab in _trained(b)}
        vectors, tested, terms = ar.synthesised_vectors(concepts, b)
        mask = trained_mask(b)
        assert len(tested) == n_untrained and all(terms[lab] for lab in tested)
        for lab in _trained(b):
            assert np.array_equal(vectors[ALL_LABELS.index(lab)], concepts[lab])
        assert np.isnan(vectors).any(axis=1).sum() == 36 - mask.sum() - n_untrained
    assert np.array_equal(
        ar.compose(CONCEPTS, "moveto-blue", "orientto-green+0", "orientto-blue+0", 0.5),
        CONCEPTS["moveto-blue"] + 0.5 * (CONCEPTS["orientto-green+0"] - CONCEPTS["orientto-blue+0"]),
    )


def test_additive_space_is_recovered_exactly():
    """In a perfectly compositional space, u = role vector + colour vector, every parallelogram is
    exact and every colour step is parallel and of equal length."""
    from snnpb.interactions import as_interaction

    roles = {r: RNG.normal(size=6) for r in [("moveto", None)] + [("orientto", o) for o in (-30, -18, 0, 18, 30)]}
    colours = {c: RNG.normal(size=6) for c in ("blue", "cyan", "green", "yellow", "orange", "magenta")}
    space = {
        lab: roles[(as_interaction(lab).kind, as_interaction(lab).offset_deg)] + colours[as_interaction(lab).colour]
        for lab in ALL_LABELS
    }
    trained = {lab: space[lab] for lab in _trained("4")}
    vectors, tested, _ = ar.synthesised_vectors(trained, "4")
    for lab in tested:
        np.testing.assert_allclose(vectors[ALL_LABELS.index(lab)], space[lab], atol=1e-12)
    for cosines, ratios in ar.colour_step_agreement(trained).values():
        assert len(cosines) and np.allclose(cosines, 1.0) and np.allclose(ratios, 1.0)


def test_step_scale_multiplies_the_colour_step():
    concepts = {lab: CONCEPTS[lab] for lab in _trained("3")}
    u, _ = ar.synthesise("moveto-green", concepts, step_scale=2.0)
    assert np.array_equal(
        u, concepts["moveto-blue"] + 2.0 * (concepts["orientto-green+0"] - concepts["orientto-blue+0"])
    )


def test_run_arithmetic_resumes_and_stops_at_results_of_other_settings_or_another_network(tmp_path):
    import json
    import shutil

    from snnpb.checkpoint import checkpoint_sha256
    from snnpb.reproduction import PRETRAINED

    mine = tmp_path / "block3-hue-linear-seed0.pt"
    shutil.copy(PRETRAINED / mine.name, mine)
    run = lambda scenes=1: ar.run_arithmetic(blocks=("3",), seeds=(0,), folder=tmp_path, scenes=scenes, jobs=1)
    assert len(run()) == 1
    result = tmp_path / ar.ARITHMETIC / "block3-hue-linear-seed0.json"
    assert json.loads(result.read_text())["checkpoint_sha256"] == checkpoint_sha256(mine.read_bytes())
    assert run() == []  # finished: kept
    with pytest.raises(
        ValueError, match=r"block3-hue-linear-seed0\.json: made with other settings \(scenes 1 \(asked for now: 2\)"
    ):
        run(scenes=2)
    shutil.copy(PRETRAINED / "block3-hue-linear-seed1.pt", mine)  # another network under the name
    with pytest.raises(ValueError, match=r"checkpoint_sha256 \w+\.\.\. \(the checkpoint now"):
        run()
    result.write_text("{")  # a truncated file is made again
    assert len(run()) == 1


def test_every_shipped_arithmetic_result_records_the_shipped_checkpoint_it_was_made_from():
    import json

    from snnpb.checkpoint import checkpoint_sha256
    from snnpb.reproduction import PRETRAINED

    files = sorted((PRETRAINED / ar.ARITHMETIC).glob("*.json"))
    assert len(files) == 15
    for f in files:
        payload = json.loads(f.read_text())
        assert payload.get("checkpoint_sha256") == checkpoint_sha256(
            (PRETRAINED / f"{payload['network']}.pt").read_bytes()
        ), f.name
