"""The blocked engine's speed settings never change a bit of its results, and its calibration
cache survives anything found in the file."""

import json

import numpy as np
import pytest
import torch

from snnpb.engines import blocked as E
from snnpb.engines.blocked import BlockedGradients
from snnpb.learning import WEIGHT_NAMES, TrainConfig, train
from snnpb.model import ModelConfig, encode_motor, init_weights


@pytest.fixture(autouse=True)
def own_cache(tmp_path, monkeypatch):
    """Every test on its own calibration cache, with this process's memory of choices emptied."""
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("SNNPB_ENGINE_CALIBRATION", raising=False)
    monkeypatch.setattr(E, "_calibrations", {})
    return tmp_path / "cache" / "engine-calibration.json"


def data(setup="hue-linear", s=2000, n_concepts=5, seed=0):
    cfg = ModelConfig(setup)
    rng = np.random.default_rng(seed)
    vi = (rng.random((s, cfg.n_vi)) * (rng.random((s, cfg.n_vi)) < 0.4)).astype(np.float32)
    speeds = torch.from_numpy(rng.uniform(-1, 1, (s, 2)).astype(np.float32))
    mo = encode_motor(speeds, setup).float().numpy()
    concept = rng.integers(0, n_concepts, s)
    concept[concept == 3] = 4  # concept 3 has no samples
    return cfg, vi, mo, concept, n_concepts


def point(cfg, nc, seed=1):
    w = init_weights(cfg, seed, torch.float32)
    rng = np.random.default_rng(seed)
    return [w[k].numpy() * 6 for k in WEIGHT_NAMES] + [rng.standard_normal((nc, cfg.n_pb)).astype(np.float32)]


def results(cfg, vi, mo, concept, nc, threads, block_size, per_pass):
    with BlockedGradients(vi, mo, concept, nc, cfg, np.float32, threads, block_size, per_pass) as bg:
        assert bg.blocks_per_pass == per_pass
        e, gw, gu = bg.error_and_gradients(*point(cfg, nc), 1.0 / len(vi))
    return [np.array([e])] + list(gw) + [gu]


@pytest.mark.parametrize("setup", ["hue-linear", "hue-gaussian"])
@pytest.mark.parametrize("block_size", [0, 100, 97])  # 97 and 100: rows that end inside a SIMD vector
def test_blocks_per_call_and_threads_change_no_bit(setup, block_size):
    cfg, vi, mo, concept, nc = data(setup)
    ref = results(cfg, vi, mo, concept, nc, 1, block_size, 1)
    assert np.isfinite(ref[0]).all() and any(np.abs(g).max() > 0 for g in ref[1:])
    for threads, per_pass in [(1, 2), (1, 5), (2, 1), (2, 3), (3, 4), (2, 64)]:
        got = results(cfg, vi, mo, concept, nc, threads, block_size, per_pass)
        for name, a, b in zip(["E", *WEIGHT_NAMES, "u"], got, ref):
            assert a.tobytes() == b.tobytes(), f"{name} differs with threads={threads}, blocks_per_pass={per_pass}"


def test_training_identical_whatever_the_calibration_chose():
    cfg, vi, mo, concept, nc = data(s=3000)
    args = (torch.from_numpy(vi), torch.from_numpy(mo), torch.from_numpy(concept), cfg)
    runs = [
        train(*args, TrainConfig(iterations=30, threads=t, block_size=200, blocks_per_pass=k, progress=False))
        for t, k in [(1, 1), (2, 3), (2, 0)]
    ]
    for r in runs[1:]:
        for k in WEIGHT_NAMES:
            assert torch.equal(r.model.weights()[k], runs[0].model.weights()[k]), k
        assert torch.equal(r.concept_vectors, runs[0].concept_vectors)
        assert np.array_equal(r.curve_error, runs[0].curve_error)
    assert runs[0].curve_error[-1] < runs[0].curve_error[0]


def engine(cfg, vi, mo, concept, nc, threads=1):
    return BlockedGradients(vi, mo, concept, nc, cfg, np.float32, threads, 64)  # 64-sample blocks: many per thread


def test_calibration_is_cached_and_reused(own_cache, monkeypatch):
    cfg, vi, mo, concept, nc = data()
    with engine(cfg, vi, mo, concept, nc) as bg:
        chosen = bg.blocks_per_pass
        assert chosen in E._candidates(bg) and len(E._candidates(bg)) > 3
        key = E.calibration_key(bg)
    entry = json.loads(own_cache.read_text())["engines"][key]
    assert entry["blocks_per_pass"] == chosen and str(chosen) in entry["min_ms"]

    def no_timing(*a, **k):
        raise AssertionError("calibrated again")

    monkeypatch.setattr(E, "calibrate", no_timing)
    monkeypatch.setattr(E, "_calibrations", {})  # a new process: only the file remembers
    entry["blocks_per_pass"] = 3
    own_cache.write_text(json.dumps({"format": E.CALIBRATION_FORMAT, "engines": {key: entry}}))
    with engine(cfg, vi, mo, concept, nc) as bg:
        assert bg.blocks_per_pass == 3  # the cached choice, no timing


def test_calibration_is_not_misled_by_a_busy_spell(monkeypatch):
    """Other work only adds time: a candidate that is fastest when undisturbed must win even if
    a busy machine slowed most of its rounds (a median would pick another)."""
    import time

    cfg, vi, mo, concept, nc = data()
    monkeypatch.setenv("SNNPB_ENGINE_CALIBRATION", "off")
    with engine(cfg, vi, mo, concept, nc) as bg:
        run, seen = bg._run_workers, {}

        def timed_run(args):  # k = 2 undisturbed is fastest; 4 of its 8 runs meet a busy spell
            k = bg.blocks_per_pass
            seen[k] = seen.get(k, 0) + 1
            time.sleep(0.0 if k == 2 and seen[k] % 2 else 0.03 if k == 2 else 0.01)
            run(args)

        monkeypatch.setattr(bg, "_run_workers", timed_run)
        choice, fastest = E.calibrate(bg, [1, 2, 3, 4], rounds=7, budget_s=60.0)
    assert choice == 2, fastest
    assert seen[2] == 8 and fastest["2"] < min(fastest[k] for k in ("1", "3", "4"))


@pytest.mark.parametrize(
    "content",
    [
        b"{not json",
        b"\xff\xfe\x00garbage",
        b"[]",
        b'{"format": 1, "engines": []}',
        b'{"format": 999, "engines": {}}',
        b"",
        "BAD_ENTRY",
    ],
)
def test_corrupt_cache_recalibrates(own_cache, content):
    cfg, vi, mo, concept, nc = data()
    own_cache.parent.mkdir(parents=True)
    if content == "BAD_ENTRY":  # right format, impossible choices
        with engine(cfg, vi, mo, concept, nc) as bg:
            key = E.calibration_key(bg)
        E._calibrations.clear()
        content = json.dumps(
            {"format": E.CALIBRATION_FORMAT, "engines": {key: {"blocks_per_pass": 10**6}, "x": 5}}
        ).encode()
    own_cache.write_bytes(content)
    with engine(cfg, vi, mo, concept, nc) as bg:
        assert bg.blocks_per_pass in E._candidates(bg)
        key = E.calibration_key(bg)
    payload = json.loads(own_cache.read_text())  # rewritten, valid
    assert (
        payload["format"] == E.CALIBRATION_FORMAT and payload["engines"][key]["blocks_per_pass"] == bg.blocks_per_pass
    )


def test_unwritable_cache_and_calibration_off(tmp_path, monkeypatch):
    cfg, vi, mo, concept, nc = data()
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder should be")
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(blocker / "sub"))
    with engine(cfg, vi, mo, concept, nc) as bg:
        assert bg.blocks_per_pass in E._candidates(bg)
    monkeypatch.setenv("SNNPB_ENGINE_CALIBRATION", "off")
    monkeypatch.setattr(E, "_calibrations", {})
    monkeypatch.setattr(E, "calibrate", lambda *a, **k: pytest.fail("timed with calibration off"))
    with engine(cfg, vi, mo, concept, nc) as bg:
        assert bg.blocks_per_pass == E.DEFAULT_BLOCKS_PER_PASS


def test_calibration_never_chooses_a_setting_that_changes_bits(monkeypatch):
    cfg, vi, mo, concept, nc = data()
    original = E._Worker.run

    def skewed(self, w_h_vi, w_vr_h, w_vr_h_t):  # every setting but one block per call is off
        original(self, w_h_vi, w_vr_h, w_vr_h_t)
        if len(self.passes[0]["x"]) > 1:
            self.passes[0]["g_h_vi"][0, 0, 0] += 1.0

    monkeypatch.setattr(E._Worker, "run", skewed)
    with engine(cfg, vi, mo, concept, nc) as bg:
        assert bg.blocks_per_pass == 1


def test_flops_count_the_products():
    cfg, vi, mo, concept, nc = data()
    with engine(cfg, vi, mo, concept, nc) as bg:
        per_sample = 2 * (
            2 * (20 * 28 + 12 * 21 + 2 * 13) + 12 * 2 + 20 * 12
        )  # hue-linear: N_VI 27, N_H 20, N_VR 12, N_MO 2
        assert bg.flops_per_iteration == per_sample * bg.padded_samples and bg.padded_samples >= len(vi)


def test_nnpb_engine_changes_no_bit_with_blocks_per_call():
    from snnpb import baselines as bl

    cfg, vi, mo, concept, nc = data()
    net = bl.FirstOrderPB(bl.BaselineConfig("nnpb"), seed=2, dtype=torch.float32)
    w = [getattr(net, k).detach().numpy() * 6 for k in bl.BASELINE_WEIGHT_NAMES]
    u = np.random.default_rng(3).standard_normal((nc, net.config.n_pb)).astype(np.float32)
    out = []
    for threads, k in [(1, 1), (2, 3), (3, 16)]:
        with bl.FirstOrderBlocked(vi, mo, concept, nc, net.config, np.float32, threads) as eng:
            eng._use(k)
            e, gw, gu = eng.error_and_gradients(*w, u, 1.0 / len(vi))
        out.append(b"".join(np.asarray(a).tobytes() for a in (np.array([e]), *gw, gu)))
    assert out[0] == out[1] == out[2]
