"""Teacher datasets: content, determinism, independence and the file format (book/choices.md, Datasets)."""

import dataclasses
import json
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from snnpb.calibration import DEFAULT_CALIBRATION
from snnpb.data import (
    DATA_STREAM,
    DataConfig,
    Dataset,
    balanced_scenes,
    generate_dataset,
    random_scenes,
    settings_signature,
)
from snnpb.episodes import EpisodeSettings
from snnpb.interactions import ALL_INTERACTIONS, COLOURS, as_interaction
from snnpb.teacher import at_rest
from snnpb.vision import hue_code, rgb_code
from snnpb.world import colour_hue

SMALL = DataConfig(target_only=2, per_dummy_colour=1)  # 7 sequences per interaction
PAIR = ["moveto-green", "orientto-cyan+0"]
ARRAYS = [f.name for f in dataclasses.fields(Dataset) if f.name != "metadata"]


def assert_same(a: Dataset, b: Dataset):
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert a.metadata == b.metadata


@pytest.fixture(scope="module")
def small():
    return generate_dataset(PAIR, seed=0, config=SMALL)


@pytest.fixture(scope="module")
def saved(small, tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "small.npz"
    small.save(path)
    return path


# --- content ------------------------------------------------------------------------------------


def test_deterministic_for_a_seed(small):
    assert_same(small, generate_dataset(PAIR, seed=0, config=SMALL))


def test_another_seed_gives_other_data(small):
    other = generate_dataset(PAIR, seed=1, config=SMALL)
    assert other.metadata["seed"] == 1
    # other scenes: every sequence starts with the target somewhere else
    assert np.all(small.target_distance[small.sequence_start] != other.target_distance[other.sequence_start])
    assert not np.array_equal(small.sequence_length, other.sequence_length)


def test_default_counts_on_scene_level():
    """120 scenes per interaction: 20 with the target alone, 20 with each other colour's dummy."""
    assert DataConfig().sequences_per_interaction == 120
    for it in [ALL_INTERACTIONS[k] for k in (0, 7, 20, 35)]:
        scene, dummy = balanced_scenes(it, DataConfig(), 0, DATA_STREAM, EpisodeSettings())
        assert len(scene) == len(dummy) == 120
        assert np.sum(dummy == -1) == 20
        others = [COLOURS.index(c) for c in COLOURS if c != it.colour]
        for c in range(6):
            assert np.sum(dummy == c) == (20 if c in others else 0)
        assert np.array_equal(scene.present[:, 1], dummy >= 0)
        assert np.allclose(scene.hues[:, 0], it.hue)
        with_dummy = dummy >= 0
        assert np.allclose(scene.hues[with_dummy, 1], [colour_hue(COLOURS[c]) for c in dummy[with_dummy]])


def test_default_dataset_of_one_interaction():
    data = generate_dataset(["orientto-yellow+18"], seed=0)  # orientto episodes are short: cheap
    assert len(data.sequence_length) == 120
    assert np.sum(data.sequence_dummy == -1) == 20
    for c in COLOURS:
        assert np.sum(data.sequence_dummy == COLOURS.index(c)) == (0 if c == "yellow" else 20)
    assert np.all(data.sequence_interaction == as_interaction("orientto-yellow+18").index)
    assert 15 <= data.mean_length("orientto") <= 28  # book/choices.md, Teacher and episodes's accepted range


def test_each_interaction_gets_its_own_scenes():
    a, _ = balanced_scenes(as_interaction("moveto-cyan"), SMALL, 0, DATA_STREAM, EpisodeSettings())
    b, _ = balanced_scenes(as_interaction("moveto-green"), SMALL, 0, DATA_STREAM, EpisodeSettings())
    c, _ = balanced_scenes(as_interaction("moveto-cyan"), SMALL, 0, DATA_STREAM + 1, EpisodeSettings())
    assert np.all(np.any(a.positions[:, 0] != b.positions[:, 0], axis=1))
    assert np.all(np.any(a.positions[:, 0] != c.positions[:, 0], axis=1))


def test_small_config_counts(small):
    assert len(small.sequence_length) == 2 * 7
    assert [i.label for i in small.interactions] == PAIR
    for it in small.interactions:
        mine = small.sequence_interaction == it.index
        assert mine.sum() == 7
        dummies = small.sequence_dummy[mine]
        assert np.sum(dummies == -1) == 2
        assert sorted(dummies[dummies >= 0]) == sorted(COLOURS.index(c) for c in COLOURS if c != it.colour)
    assert small.step_interaction().shape == (len(small),)
    assert np.array_equal(small.step_interaction()[small.sequence_start], small.sequence_interaction)


def test_interaction_data_does_not_depend_on_the_others():
    """moveto-cyan alone, and in a batch after moveto-blue and before orientto-magenta+30."""
    alone = generate_dataset(["moveto-cyan"], seed=3, config=SMALL)
    mixed = generate_dataset(["orientto-magenta+30", "moveto-cyan", "moveto-blue"], seed=3, config=SMALL)
    q = np.flatnonzero(mixed.sequence_interaction == as_interaction("moveto-cyan").index)
    assert list(q) == list(range(7, 14))  # canonical order: moveto-blue first
    steps = np.concatenate([np.arange(mixed.sequence(k).start, mixed.sequence(k).stop) for k in q])
    for name in ARRAYS:
        a, b = getattr(alone, name), getattr(mixed, name)
        if name.startswith("sequence_"):
            b = b[q] - (mixed.sequence_start[q[0]] if name == "sequence_start" else 0)
        else:
            b = b[steps]
        assert np.array_equal(a, b), name


def test_vision_shapes_and_values(small):
    s = len(small)
    hue, rgb = small.vision("hue"), small.vision("rgb")
    assert hue.shape == (s, 27) and rgb.shape == (s, 36)
    assert hue.dtype == rgb.dtype == np.float32
    assert np.array_equal(hue, hue_code(small.fraction, small.hue, small.empty).astype(np.float32))
    assert np.array_equal(rgb, rgb_code(small.fraction, small.hue, small.empty).astype(np.float32))
    assert np.all(hue.reshape(s, 9, 3)[small.empty] == 0)
    assert np.all(small.fraction[small.empty] == 0) and np.all(small.fraction[~small.empty] > 0)
    with pytest.raises(ValueError, match="code"):
        small.vision("hsv")


def test_each_sequence_ends_at_the_first_rest(small):
    is_moveto = np.array([ALL_INTERACTIONS[i].is_moveto for i in small.step_interaction()])
    rest = at_rest(small.speeds.astype(np.float64), small.target_distance, is_moveto)
    last = small.sequence_start + small.sequence_length - 1
    assert rest[last].all()
    assert rest.sum() == len(last)  # no earlier step was at rest
    assert np.all(small.sequence_length < DEFAULT_CALIBRATION.max_episode_steps)
    assert np.all(small.target_distance[last[small.sequence_interaction == as_interaction("moveto-green").index]] < 36)


def test_sequences_start_at_the_start_pose(small):
    assert np.all(small.pose[small.sequence_start] == 0)
    assert np.all(small.target_distance[small.sequence_start] >= DEFAULT_CALIBRATION.min_object_distance)


def test_random_layout_scenes():
    scene, dummy = random_scenes("moveto-orange", 600, 0, 4)
    share = np.mean(dummy == -1)
    assert 0.1 < share < 0.23  # 1 in 6 without a dummy
    assert not np.any(dummy == COLOURS.index("orange"))
    again, _ = random_scenes("moveto-orange", 600, 0, 4)
    other, _ = random_scenes("moveto-orange", 600, 0, 5)
    assert np.array_equal(scene.positions, again.positions)
    assert not np.array_equal(scene.positions, other.positions)
    data = generate_dataset(["orientto-green-18"], config=SMALL, random_layout=True)
    assert len(data.sequence_length) == 7 and data.metadata["random_layout"] is True


# --- files --------------------------------------------------------------------------------------


def test_save_load_round_trip(small, saved):
    loaded = Dataset.load(saved)
    assert_same(small, loaded)
    assert loaded.metadata["interactions"] == PAIR
    assert loaded.metadata["settings"] == settings_signature(EpisodeSettings())
    assert (
        Dataset.load(
            saved, expect={"seed": 0, "interactions": PAIR, "settings": settings_signature(EpisodeSettings())}
        ).metadata["seed"]
        == 0
    )


def _refused(path, *words):
    with pytest.raises(ValueError) as info:
        Dataset.load(path)
    message = str(info.value)
    assert str(path) in message
    for w in words:
        assert w in message
    assert "\n" not in message
    return message


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_truncated_file(saved, tmp_path, keep):
    data = saved.read_bytes()
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(data[: int(len(data) * keep)])
    _refused(bad, "corrupt or truncated")


def _member_data_offsets(path):
    """Byte ranges of every member's compressed data inside the zip file."""
    ranges = []
    with zipfile.ZipFile(path) as z:
        raw = path.read_bytes()
        for info in z.infolist():
            o = info.header_offset
            name_len = int.from_bytes(raw[o + 26 : o + 28], "little")
            extra_len = int.from_bytes(raw[o + 28 : o + 30], "little")
            start = o + 30 + name_len + extra_len
            ranges.append((info.filename, start, start + info.compress_size))
    return ranges


def test_flipped_bytes_in_every_member(saved, tmp_path):
    raw = saved.read_bytes()
    ranges = _member_data_offsets(saved)
    assert {name for name, *_ in ranges} == {f"{n}.npy" for n in ARRAYS + ["metadata"]}
    for name, start, stop in ranges:
        bad = bytearray(raw)
        for pos in range(start, stop, max(1, (stop - start) // 3)):
            bad[pos] ^= 0xA5
        path = tmp_path / f"flipped-{name}.npz"
        path.write_bytes(bytes(bad))
        _refused(path, "corrupt")


@settings(max_examples=60, deadline=None)
@given(position=st.floats(0, 1, exclude_max=True), mask=st.integers(1, 255))
def test_a_flipped_byte_is_refused_or_harmless(saved, small, tmp_path_factory, position, mask):
    """Anywhere in the file: loading either refuses with a ValueError or gives the same data
    (a flip in a zip timestamp or unused field changes nothing)."""
    raw = bytearray(saved.read_bytes())
    raw[int(position * len(raw))] ^= mask
    path = tmp_path_factory.mktemp("flip") / "f.npz"
    path.write_bytes(bytes(raw))
    try:
        loaded = Dataset.load(path)
    except ValueError as e:
        assert str(path) in str(e)
    else:
        assert_same(small, loaded)


@pytest.mark.parametrize(
    "content", [b"", b"hello, not a dataset\n", b"PK\x03\x04garbage", json.dumps({"a": 1}).encode()]
)
def test_not_an_npz_file(tmp_path, content):
    path = tmp_path / "junk.npz"
    path.write_bytes(content)
    _refused(path, "not a readable snnpb dataset")


def test_a_single_npy_array_is_refused(tmp_path):
    path = tmp_path / "array.npy"
    np.save(path, np.zeros(3))
    _refused(path, "not a readable snnpb dataset", ".npz")


def test_missing_file_is_a_file_not_found_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        Dataset.load(tmp_path / "nope.npz")


@pytest.mark.parametrize("drop", ["speeds", "fraction", "metadata", "sequence_length"])
def test_missing_keys(small, tmp_path, drop):
    arrays = {n: getattr(small, n) for n in ARRAYS}
    arrays["metadata"] = np.array(json.dumps(small.metadata))
    del arrays[drop]
    path = tmp_path / "partial.npz"
    np.savez(path, **arrays)
    message = _refused(path, "missing", drop)
    assert "not an snnpb dataset" in message


def test_other_npz_file_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, weights=np.zeros(3))
    _refused(path, "missing", "speeds", "metadata")


def test_corrupt_metadata_and_format_version(small, tmp_path):
    arrays = {n: getattr(small, n) for n in ARRAYS}
    path = tmp_path / "meta.npz"
    np.savez(path, metadata=np.array("{not json"), **arrays)
    _refused(path, "metadata")
    np.savez(path, metadata=np.array(json.dumps({**small.metadata, "format_version": 99})), **arrays)
    _refused(path, "format", "99", "regenerate")


@pytest.mark.parametrize(
    "key,value",
    [
        ("seed", 1),
        ("interactions", ["moveto-green"]),
        ("stream", 3),
        ("random_layout", True),
        (
            "settings",
            settings_signature(EpisodeSettings(calibration=dataclasses.replace(DEFAULT_CALIBRATION, corridor=20.0))),
        ),
    ],
)
def test_expect_mismatch_names_the_key(saved, key, value):
    with pytest.raises(ValueError) as info:
        Dataset.load(saved, expect={key: value})
    assert f"{key}=" in str(info.value) and "expected" in str(info.value)


def _broken(small, **changes):
    fields = {n: getattr(small, n) for n in ARRAYS}
    fields.update(changes)
    return Dataset(**fields, metadata=small.metadata)


def test_check_catches_inconsistent_arrays(small):
    small.check()  # the real one is consistent
    s = len(small)
    cases = {
        "short per-step array": dict(fraction=small.fraction[:-1]),
        "short pose": dict(pose=small.pose[:-3]),
        "short per-sequence array": dict(sequence_dummy=small.sequence_dummy[:-1]),
        "lengths do not sum": dict(
            sequence_length=small.sequence_length + np.eye(len(small.sequence_length), dtype=np.int64)[0]
        ),
        "last length too long": dict(
            sequence_length=small.sequence_length + np.eye(len(small.sequence_length), dtype=np.int64)[-1]
        ),
        "starts do not match lengths": dict(
            sequence_start=small.sequence_start + np.r_[0, np.ones(len(small.sequence_start) - 1, dtype=np.int64)]
        ),
        "NaN speed": dict(speeds=np.where(np.arange(s)[:, None] == s // 2, np.nan, small.speeds).astype(np.float32)),
        "inf fraction": dict(fraction=np.where(np.arange(s)[:, None] == 1, np.inf, small.fraction).astype(np.float32)),
    }
    for change in cases.values():
        with pytest.raises(ValueError, match="dataset"):
            _broken(small, **change).check()
    # swapping two sequence lengths keeps the sum but breaks the starts
    swapped = small.sequence_length.copy()
    swapped[[0, 1]] = swapped[[1, 0]]
    assert swapped[0] != swapped[1]
    with pytest.raises(ValueError, match="sequence table"):
        _broken(small, sequence_length=swapped).check()


def test_inconsistent_file_is_refused_on_load(small, tmp_path):
    path = tmp_path / "bad.npz"
    _broken(small, target_bearing=small.target_bearing[:-1]).save(path)
    _refused(path, "disagree")


def test_save_is_atomic_and_makes_folders(small, tmp_path):
    path = tmp_path / "a" / "b" / "d.npz"
    small.save(path)
    assert path.exists() and not list(path.parent.glob("*.tmp"))
    assert_same(small, Dataset.load(path))
