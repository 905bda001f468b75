"""The fused engine (snnpb/engines/fused.py and fused_build.py, fused_pass.c): the exact gradients of Eq. (7)-(12) to float32
rounding, results that no thread count changes, and clear errors where it cannot be used."""

import os
import time

import numpy as np
import pytest
import torch

from snnpb.engines import fused_build
from snnpb.engines.fused import FusedGradients, sparse_order
from snnpb.engines.fused_build import FusedUnavailable
from snnpb.learning import WEIGHT_NAMES, TrainConfig, autograd_error_and_gradients, train
from snnpb.model import ModelConfig, encode_motor, init_weights

QUIET = dict(progress=False)
NOT_HERE = fused_build.available()
needs_compiler = pytest.mark.skipif(NOT_HERE is not None, reason=f"the fused engine cannot be built here: {NOT_HERE}")


def sector_retina(s, n_vi, rng):
    """(s, n_vi) inputs like the retina's: 9 sectors of n_vi / 9 values, 0 where a sector is
    empty; one or two objects, each over 1-3 neighbouring sectors, the same ones for runs of
    samples (as an object stays in view from step to step)."""
    per = n_vi // 9
    vi = np.zeros((s, 9, per), np.float32)
    for obj in range(2):
        first = np.repeat(rng.integers(0, 9, s // 20 + 1), 20)[:s]
        width = np.repeat(rng.integers(1, 4, s // 20 + 1), 20)[:s]
        present = rng.random(s) < (1.0 if obj == 0 else 0.5)
        for j in range(3):
            rows = np.flatnonzero(present & (j < width) & (first + j < 9))
            vi[rows, first[rows] + j] = rng.uniform(-1, 1, (len(rows), per))
    return vi.reshape(s, n_vi)


def problem(setup="hue-linear", s=1500, n_concepts=5, seed=0, inputs="dense"):
    """Random inputs (inputs="dense": 60% of the values 0, at random; "retina": `sector_retina`),
    targets in the setup's motor code, concepts of uneven size (so that most blocks end in
    padding), concept 3 without samples."""
    cfg = ModelConfig(setup)
    rng = np.random.default_rng(seed)
    vi = (rng.random((s, cfg.n_vi)) * (rng.random((s, cfg.n_vi)) < 0.4)).astype(np.float32)
    if inputs == "retina":
        vi = sector_retina(s, cfg.n_vi, rng)
    speeds = torch.from_numpy(rng.uniform(-1, 1, (s, 2)).astype(np.float32))
    mo = encode_motor(speeds, setup).float().numpy()
    concept = np.minimum(rng.geometric(0.35, s) - 1, n_concepts - 1)
    concept[concept == 3] = 4
    return cfg, vi, mo, concept, n_concepts


def point(cfg, nc, seed=1):
    """Weights away from their small initial values, and random concept vectors (float32)."""
    w = init_weights(cfg, seed, torch.float32)
    rng = np.random.default_rng(seed)
    return [w[k].numpy() * 6 for k in WEIGHT_NAMES] + [rng.standard_normal((nc, cfg.n_pb)).astype(np.float32)]


def fused_results(cfg, vi, mo, concept, nc, threads=1, block_size=0, target_flags=fused_build.NATIVE):
    with FusedGradients(vi, mo, concept, nc, cfg, np.float32, threads, block_size, target_flags) as fg:
        e, gw, gu = fg.error_and_gradients(*point(cfg, nc), 1.0 / len(vi))
    return [np.array([e])] + list(gw) + [gu]


# fused_build.TARGETS: besides this machine's own (-march=native), the instruction sets the kernel is
# built for on other machines, where this CPU runs them too: AVX2 (8 floats a vector, 16
# registers: most laptops and AMD EPYC before Zen 4) and x86-64's baseline SSE2 (4 floats, 16)
X86 = __import__("platform").machine() in ("x86_64", "AMD64")


@needs_compiler
@pytest.mark.parametrize("setup", ["hue-linear", "rgb-linear", "hue-gaussian"])
@pytest.mark.parametrize("block_size", [0, 48, 160])  # 48: chunks shorter than 64 samples; 0: the kit's choice
@pytest.mark.parametrize("target", ["native", "avx2", "sse2"])
@pytest.mark.parametrize("inputs", ["dense", "retina"])  # retina: many rows of zeros, which the pass skips
def test_fused_gradients_equal_autograd(setup, block_size, target, inputs):
    if target != "native" and not X86:
        pytest.skip("x86 instruction sets")
    flags = fused_build.TARGETS[target]
    cfg, vi, mo, concept, nc = problem(setup, inputs=inputs)
    params = point(cfg, nc)
    w = {k: torch.from_numpy(p).double() for k, p in zip(WEIGHT_NAMES, params)}
    scale = 1.0 / len(vi)
    e_ref, gw_ref, gu_ref = autograd_error_and_gradients(
        w,
        torch.from_numpy(params[3]).double(),
        torch.from_numpy(vi).double(),
        torch.from_numpy(mo).double(),
        torch.from_numpy(concept),
        cfg.n_mo,
        scale,
    )
    got = fused_results(cfg, vi, mo, concept, nc, block_size=block_size, target_flags=flags)
    assert got[0][0] == pytest.approx(e_ref, rel=2e-5)
    for name, g, ref in zip([*WEIGHT_NAMES, "u"], got[1:], [gw_ref[k] for k in WEIGHT_NAMES] + [gu_ref]):
        ref = ref.numpy()
        np.testing.assert_allclose(g, ref, rtol=0, atol=2e-5 * np.abs(ref).max(), err_msg=name)
    assert np.all(got[4][3] == 0)  # concept 3 has no samples


@needs_compiler
@pytest.mark.parametrize("setup", ["hue-linear", "rgb-linear"])
@pytest.mark.parametrize("target", ["native", "avx2", "sse2"])
def test_skipping_the_rows_of_zeros_changes_no_bit(setup, target):
    """The pass leaves out the rows of [1; VI] that are 0 in a whole vector of samples: marking
    every row as non-zero (so that nothing is left out) must give the same bits."""
    if target != "native" and not X86:
        pytest.skip("x86 instruction sets")
    flags = fused_build.TARGETS[target]
    cfg, vi, mo, concept, nc = problem(setup, s=3000, inputs="retina")
    results = []
    with FusedGradients(vi, mo, concept, nc, cfg, np.float32, 1, 0, flags) as fg:
        rows = np.array([bin(int(m)).count("1") for m in fg.row_bits])
        assert rows.mean() < 0.5 * (1 + cfg.n_vi) and (rows == 0).any()  # much is left out, padding alone included
        for every in (False, True):
            if every:
                fg.row_bits[:] = np.uint64((1 << (1 + cfg.n_vi)) - 1)
            e, gw, gu = fg.error_and_gradients(*point(cfg, nc), 1.0 / len(vi))
            results.append([np.array([e]), *gw, gu])
    for name, a, b in zip(["E", *WEIGHT_NAMES, "u"], *results):
        assert a.tobytes() == b.tobytes(), name


def test_the_fused_order_puts_the_rows_most_often_non_zero_first():
    rng = np.random.default_rng(0)
    vi = sector_retina(2000, 27, rng)
    concept = rng.integers(0, 4, 2000)
    rows, samples = sparse_order(vi, concept)
    nonzero = (vi != 0).sum(0)
    assert sorted(rows) == list(range(27)) and np.all(np.diff(nonzero[rows]) <= 0)
    assert sorted(samples) == list(range(2000)) and np.all(np.diff(concept[samples]) >= 0)
    key = ((vi[samples][:, rows] != 0) * (2.0 ** np.arange(27))).sum(1)  # the pattern of non-zero rows, as sorted
    same = concept[samples][1:] == concept[samples][:-1]
    assert np.all(np.diff(key)[same] >= 0)


@needs_compiler
@pytest.mark.parametrize("setup", ["hue-linear", "hue-gaussian"])
def test_threads_change_no_bit(setup):
    cfg, vi, mo, concept, nc = problem(setup, s=3000)
    ref = fused_results(cfg, vi, mo, concept, nc, threads=1, block_size=96)
    for threads in (2, 3, 7):
        got = fused_results(cfg, vi, mo, concept, nc, threads=threads, block_size=96)
        for name, a, b in zip(["E", *WEIGHT_NAMES, "u"], got, ref):
            assert a.tobytes() == b.tobytes(), f"{name} differs with {threads} threads"


def _pass_in_child(queue):  # run in a forked child: a pass on 2 threads, after the parent's workers started
    cfg, vi, mo, concept, nc = problem(s=3000)
    queue.put(fused_results(cfg, vi, mo, concept, nc, threads=2, block_size=96))


@needs_compiler
def test_the_worker_threads_start_afresh_in_a_forked_child():
    """The library's worker threads do not survive a fork (the kit's evaluation forks): a child
    that runs a pass must start its own instead of waiting for the parent's forever."""
    import multiprocessing as mp

    cfg, vi, mo, concept, nc = problem(s=3000)
    ref = fused_results(cfg, vi, mo, concept, nc, threads=2, block_size=96)  # starts the parent's worker
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_pass_in_child, args=(queue,))
    child.start()
    try:
        got = queue.get(timeout=20)
    finally:
        child.join(10)
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0
    for a, b in zip(got, ref):
        assert a.tobytes() == b.tobytes()


@needs_compiler
def test_passes_from_two_python_threads_at_once_give_each_its_own_results():
    """Two engines of the same layer sizes share one library (and its workers): passes started
    at the same time from two threads run one after the other, each with its own data."""
    from concurrent.futures import ThreadPoolExecutor

    problems = [problem(s=2500, seed=seed) for seed in (0, 1)]
    alone = [fused_results(*pr, threads=2, block_size=96) for pr in problems]
    engines = [FusedGradients(vi, mo, concept, nc, cfg, np.float32, 2, 96) for cfg, vi, mo, concept, nc in problems]
    params = [point(pr[0], pr[4]) for pr in problems]

    def many(k):
        out = []
        for _ in range(20):
            e, gw, gu = engines[k].error_and_gradients(*params[k], 1.0 / len(problems[k][1]))
            out.append([np.array([e])] + list(gw) + [gu])
        return out

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(many, (0, 1)))
    for k in (0, 1):
        assert engines[k].threads_used == 2
        for got in results[k]:
            for a, b in zip(got, alone[k]):
                assert a.tobytes() == b.tobytes()


@needs_compiler
def test_training_is_reproducible_and_close_to_the_blocked_engine():
    cfg, vi, mo, concept, nc = problem(s=2000)
    runs = {
        e: train(vi, mo, concept, cfg, TrainConfig(iterations=200, engine=e, threads=t, **QUIET))
        for e, t in (("fused", 1), ("blocked", 2))
    }
    again = train(vi, mo, concept, cfg, TrainConfig(iterations=200, engine="fused", threads=2, **QUIET))
    for k in WEIGHT_NAMES:
        assert torch.equal(runs["fused"].model.weights()[k], again.model.weights()[k]), k
        torch.testing.assert_close(
            runs["fused"].model.weights()[k], runs["blocked"].model.weights()[k], rtol=0, atol=1e-4
        )
    assert runs["fused"].metadata["engine"] == "fused" and runs["blocked"].metadata["engine"] == "blocked"
    assert runs["fused"].curve_error[-1] < runs["fused"].curve_error[0]  # it descends (random targets: not far)


@needs_compiler
@pytest.mark.parametrize("target", ["native", "avx2", "sse2"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_weight_gives_a_non_finite_error(target, bad):
    """NaN or inf in the first layer's weights must not be clamped away by tanh: the training
    loop stops on a non-finite E (or on E growing), never trains on with broken weights."""
    if target != "native" and not X86:
        pytest.skip("x86 instruction sets")
    cfg, vi, mo, concept, nc = problem(s=400)
    params = point(cfg, nc)
    params[0][3, 5] = bad
    flags = fused_build.TARGETS[target]
    with FusedGradients(vi, mo, concept, nc, cfg, np.float32, 1, 0, flags) as fg:
        e, gw, _ = fg.error_and_gradients(*params, 1.0 / len(vi))
    if np.isnan(bad):
        assert np.isnan(e)
    else:  # tanh(+inf) = 1 where the input is positive, and inf * 0 = NaN where it is 0
        assert not np.isfinite(e) or not np.isfinite(gw[0]).all()


@needs_compiler
@pytest.mark.parametrize("target", ["native", "avx2", "sse2"])
def test_the_passes_tanh_is_float_accurate_and_keeps_nan(target):
    """The kernel's own rational tanh (snnpb_tanh runs it on an array) against float64 tanh:
    within 6 units in the last place of float32 everywhere, odd, and NaN stays NaN."""
    if target != "native" and not X86:
        pytest.skip("x86 instruction sets")
    lib = fused_build.library_for(ModelConfig(), fused_build.TARGETS[target])
    x = np.concatenate([np.linspace(0, 12, 400_000), np.geomspace(1e-30, 1, 20_000), [np.inf]]).astype(np.float32)
    x = np.concatenate([x, -x, np.array([np.nan, -0.0], np.float32)])
    x = np.concatenate([x, np.zeros(-len(x) % 16, np.float32)])  # whole vectors
    y = np.empty_like(x)
    lib.snnpb_tanh(len(x), x.ctypes.data, y.ctypes.data)
    exact = np.tanh(x.astype(np.float64))
    finite = ~np.isnan(x)
    ulps = np.abs(y[finite] - exact[finite]) / np.spacing(np.abs(exact[finite]).astype(np.float32)).astype(np.float64)
    assert ulps.max() <= 6, f"{ulps.max():.1f} ulp at x = {x[finite][ulps.argmax()]}"
    assert np.isnan(y[np.isnan(x)]).all()
    np.testing.assert_array_equal(np.signbit(y[finite]), np.signbit(x[finite]))  # odd, -0 included


@needs_compiler
def test_what_the_fused_engine_refuses():
    cfg, vi, mo, concept, nc = problem(s=300)
    with pytest.raises(ValueError, match="multiple of 16"):
        FusedGradients(vi, mo, concept, nc, cfg, np.float32, 1, 100)
    with pytest.raises(ValueError, match="float32"):
        FusedGradients(vi, mo, concept, nc, cfg, np.float64)
    with pytest.raises(ValueError, match="float32"):
        TrainConfig(engine="fused", dtype="float64")
    from snnpb.baselines import BaselineConfig, train_baseline

    with pytest.raises(ValueError, match="sNNPB only"):
        train_baseline(
            vi, mo, concept, np.array([len(vi)]), BaselineConfig("nnpb"), TrainConfig(engine="fused", **QUIET)
        )


def test_no_compiler_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(FusedUnavailable, match="needs a C compiler.*engine='blocked'"):
        fused_build.build_library((28, 20, 12, 2))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(FusedUnavailable, match="does not run"):
        fused_build.build_library((28, 20, 12, 2))
    fake = tmp_path / "fake-cc"  # runs, but compiles nothing: its error output is passed on
    fake.write_text(
        "#!/bin/sh\necho 'fake-cc 1.0'\n[ \"$1\" = --version ] && exit 0\necho 'fake-cc: cannot compile' >&2\nexit 1\n"
    )
    fake.chmod(0o755)
    monkeypatch.setenv("CC", f"{fake} -m64")  # $CC may carry options
    with pytest.raises(FusedUnavailable, match="(?s)failed.*cannot compile"):
        fused_build.build_library((28, 20, 12, 2))
    assert not list(tmp_path.glob("compiled/*"))  # nothing half-written is left
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert "does not run" in fused_build.available(
        ModelConfig(n_h=19)
    )  # sizes not loaded before: built now, and refused


@needs_compiler
def test_the_library_is_built_once_and_checked(tmp_path, monkeypatch):
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path))
    path = fused_build.build_library((28, 20, 12, 2))
    assert path.parent == tmp_path / "compiled" and path.exists()
    mtime = path.stat().st_mtime_ns
    assert fused_build.build_library((28, 20, 12, 2)) == path and path.stat().st_mtime_ns == mtime  # from the cache
    assert not list((tmp_path / "compiled").glob("*.tmp"))


@needs_compiler
def test_old_libraries_are_pruned_when_another_is_compiled(tmp_path, monkeypatch):
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path))
    folder = tmp_path / "compiled"
    folder.mkdir()
    day = 86400
    ages = {
        "snnpb-fused-28-20-12-2-old.so": 91 * day,
        "snnpb-fused-28-20-12-2-old.json": 91 * day,
        "snnpb-fused-28-20-12-2-recent.so": 89 * day,
        ".snnpb-fused-28-20-12-2-x.so.1.tmp": 2 * day,
        ".snnpb-fused-28-20-12-2-y.so.2.tmp": 3600,
        "someone-elses.so": 400 * day,
    }
    for name, age in ages.items():
        (folder / name).write_bytes(b"")
        os.utime(folder / name, (time.time() - age,) * 2)
    path = fused_build.build_library((28, 20, 12, 2))
    left = sorted(p.name for p in folder.iterdir())
    assert left == sorted(
        [
            path.name,
            fused_build.record_file(path).name,
            "snnpb-fused-28-20-12-2-recent.so",
            ".snnpb-fused-28-20-12-2-y.so.2.tmp",
            "someone-elses.so",
        ]
    )
    os.utime(path, (time.time() - 100 * day,) * 2)
    assert (
        fused_build.build_library((28, 20, 12, 2)) == path and path.exists()
    )  # found in the cache: nothing is compiled, nothing pruned


@pytest.fixture
def no_compiler(tmp_path, monkeypatch):
    """$CC names no program, and no library is cached: the fused engine cannot be built."""
    monkeypatch.setenv("SNNPB_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    fused_build.load_library.cache_clear()
    yield
    monkeypatch.undo()
    fused_build.load_library.cache_clear()  # the other tests build with the real compiler again


def test_the_command_line_says_at_once_that_it_cannot_build(tmp_path, no_compiler, capsys):
    """`train --engine fused` without a working compiler stops before any data are made."""
    from snnpb.__main__ import main

    assert (
        main(["train", "--block", "1", "--engine", "fused", "--iterations", "5", "--out", str(tmp_path / "n.pt")]) == 2
    )
    assert "does not run" in capsys.readouterr().err and not (tmp_path / "n.pt").exists()
    with pytest.raises(SystemExit):
        main(["train", "--block", "1", "--engine", "fast", "--out", str(tmp_path / "n.pt")])


def test_auto_trains_with_the_blocked_engine_where_the_fused_one_cannot_be_built_and_says_why(
    tmp_path, no_compiler, capsys
):
    """--engine auto (the command line's default) without a working compiler: the blocked engine,
    with a note naming the reason; the checkpoint records the engine that ran, and its recorded
    command names it (the default would mean another engine elsewhere)."""
    from snnpb.__main__ import main
    from snnpb.checkpoint import load_checkpoint
    from snnpb.engines import resolve_engine

    assert (
        resolve_engine("blocked") == "blocked" and resolve_engine("fused") == "fused"
    )  # named: itself, whatever the machine
    capsys.readouterr()
    assert resolve_engine("auto", ModelConfig("hue-linear"), ModelConfig("rgb-linear")) == "blocked"
    err = capsys.readouterr().err
    assert "trains with the blocked engine" in err and "does not run" in err, err
    assert err.count("note:") == 1, "one note, however many layer sizes"
    out = tmp_path / "n.pt"
    assert main(["train", "--block", "1", "--iterations", "3", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "trains with the blocked engine" in err and "does not run" in err, err
    meta = load_checkpoint(out)[2]
    assert meta["engine"] == meta["train_config"]["engine"] == "blocked" and " --engine blocked " in meta["command"]


@needs_compiler
def test_auto_trains_with_the_fused_engine_where_it_can_be_built(tmp_path, capsys):
    from snnpb.__main__ import main
    from snnpb.checkpoint import load_checkpoint
    from snnpb.engines import resolve_engine

    assert resolve_engine("auto") == "fused"
    assert main(["train", "--block", "1", "--iterations", "3", "--out", str(tmp_path / "f.pt")]) == 0
    meta = load_checkpoint(tmp_path / "f.pt")[2]
    assert meta["engine"] == meta["train_config"]["engine"] == "fused" and " --engine fused " in meta["command"]
    assert "blocked engine" not in capsys.readouterr().err
