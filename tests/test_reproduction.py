"""The reproduction command: every network's files, resumable, parallel, summarised."""

import json

import numpy as np

from snnpb.reproduction import load_chance, load_results, network_name, reproduce


def test_reproduce_writes_skips_and_resumes(tmp_path):
    lines = reproduce(
        blocks=["1"],
        setups=["hue-linear"],
        seeds=[0, 1],
        folder=tmp_path,
        jobs=2,
        iterations=5,
        progress=False,
        scenes=2,
    )
    assert len(lines) == 2
    names = [network_name("1", "hue-linear", k) for k in (0, 1)]
    for name in names:
        payload = json.loads((tmp_path / f"{name}.json").read_text())
        assert payload["network"] == name and payload["iterations"] == 5 and len(payload["cells"]) == 36
        assert (tmp_path / f"{name}.pt").exists()
    assert not list(tmp_path.glob("*.tmp")), "atomic writes leave no temporary files"
    stamps = {p.name: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    assert (
        reproduce(
            blocks=["1"], setups=["hue-linear"], seeds=[0, 1], folder=tmp_path, iterations=5, progress=False, scenes=2
        )
        == []
    )
    assert all(stamps[p.name] == p.stat().st_mtime_ns for p in tmp_path.iterdir() if p.name != "SUMMARY.md"), (
        "done networks are skipped"
    )
    # an interrupted run that saved the checkpoint but not the result evaluates only
    (tmp_path / f"{names[1]}.json").unlink()
    reproduce(blocks=["1"], setups=["hue-linear"], seeds=[1], folder=tmp_path, iterations=5, progress=False, scenes=2)
    assert (tmp_path / f"{names[1]}.pt").stat().st_mtime_ns == stamps[f"{names[1]}.pt"]
    # a result whose network was deleted is not done: the network is trained (and evaluated) again
    from snnpb.reproduction import plan, recorded_engine

    before = (tmp_path / f"{names[0]}.json").read_bytes()
    (tmp_path / f"{names[0]}.pt").unlink()
    engine = recorded_engine(tmp_path, names[0])  # the default, auto, chose it for the empty folder
    assert engine in ("fused", "blocked")
    action, notes, stale = plan(tmp_path, "1", "hue-linear", 0, "snnpb", 5, 2, engine=engine)
    assert action == "train" and not stale and "has no checkpoint" in notes[0]
    reproduce(blocks=["1"], setups=["hue-linear"], seeds=[0], folder=tmp_path, iterations=5, progress=False, scenes=2)
    assert (tmp_path / f"{names[0]}.pt").exists()
    again = json.loads((tmp_path / f"{names[0]}.json").read_text())
    assert again["cells"] == json.loads(before)["cells"], (
        "the same seed on the same machine: the same network and table"
    )
    results = load_results(tmp_path)
    assert set(results) == {("1", "hue-linear")} and set(results["1", "hue-linear"]) == {0, 1}
    assert set(load_chance(tmp_path)) == {0, 1}
    assert all(np.all((t >= 0) & (t <= 1)) for t in results["1", "hue-linear"].values())
    summary = (tmp_path / "SUMMARY.md").read_text()
    assert "Block 1, hue-linear" in summary and "/ 89" in summary, "the paper's trained cell stands beside ours"
    assert "over 2 test scenes" in summary and "280" not in summary, "the header says how many scenes the files hold"


def test_against_paper_counts_cells_beyond_the_noise():
    from snnpb.paper import paper_table
    from snnpb.reproduction import against_paper

    paper = paper_table("4", "hue-linear")
    same = {("4", "hue-linear"): {k: paper + d for k, d in enumerate((-0.01, 0.0, 0.01))}}
    assert against_paper(same, "4", "hue-linear") == {"seeds": 3, "higher": 0, "lower": 0, "within": 36}
    far = {("4", "hue-linear"): {k: np.clip(paper + 0.3, 0, 1) + d for k, d in enumerate((-0.01, 0.0, 0.01))}}
    out = against_paper(far, "4", "hue-linear")
    assert out["lower"] == 0 and out["higher"] >= 30
    assert against_paper(same, "4", "rgb-linear") is None  # the paper has no RGB table for Block 4


def test_group_summary_is_the_group_mean_of_each_network():
    from snnpb.reproduction import group_summary

    mask = np.zeros((6, 6), bool)
    mask[0, 1:] = True
    tables = {k: np.full((6, 6), 0.1 * (k + 1)) for k in range(3)}
    s = group_summary({("3", "hue-linear"): tables}, "3", mask)
    assert np.allclose(s.per_network, [0.1, 0.2, 0.3]) and abs(s.mean - 0.2) < 1e-12
    assert group_summary({}, "3", mask) is None


def test_every_shipped_network_counts_as_done_with_the_default_settings():
    """`python -m snnpb reproduce` over the shipped folder would redo nothing (and stop nowhere)."""
    from snnpb.reproduction import PRETRAINED, chance_status, default_iterations, plan

    groups = [
        ("snnpb", "1234", ("hue-linear", "rgb-linear", "hue-gaussian"), (0, 1, 2)),
        ("snnpb", "34", ("hue-linear",), range(10)),
        ("nnpb", "34", ("hue-linear",), range(10)),
        ("rnnpb", "34", ("hue-linear",), range(10)),
    ]
    for model, blocks, setups, seeds in groups:
        for b in blocks:
            for s in setups:
                for k in seeds:
                    assert plan(PRETRAINED, b, s, k, model, default_iterations(model), 280) == ("done", [], []), (
                        model,
                        b,
                        s,
                        k,
                    )
    assert all(chance_status(PRETRAINED, k, 280) == (True, []) for k in range(10))
    _, _, stale = plan(PRETRAINED, "1", "hue-linear", 0, "snnpb", 29_999, 280)
    assert len(stale) == 2 and all("iterations 30000 (asked for now: 29999)" in s for s in stale), (
        stale
    )  # result and checkpoint


def test_reproduce_runs_the_longest_networks_first(tmp_path, monkeypatch):
    # two workers end close together when the long networks start first (the order of a task list
    # never changes a result: every network is independent)
    import snnpb.executors as E
    import snnpb.reproduction as R

    seen = []
    monkeypatch.setattr(E, "run_tasks", lambda tasks, **kw: seen.extend(t.network for t in tasks) or [])
    monkeypatch.setattr(R, "_finish", lambda *a: None)
    R.reproduce(
        blocks=("1", "2", "3", "4"), setups=("hue-linear",), seeds=(0,), folder=tmp_path, jobs=2, progress=False
    )
    assert [n.split("-")[0] for n in seen] == ["block4", "block3", "block1", "block2"]


def test_shipped_results_were_made_by_the_current_evaluation():
    """Every shipped result of the main runs carries the current result format (results of an
    older evaluation lacked 'recognition_method' and differed from a re-evaluation in 1-4 cells)
    and the SHA-256 of the shipped checkpoint it was made from, and recognising a shipped network again gives its shipped concept vectors: a linear one, and
    a Gaussian Block 2 one whose recognition needs the lowered alpha."""
    import torch

    from snnpb.checkpoint import checkpoint_sha256, load_checkpoint
    from snnpb.recognition import recognise, recognition_dataset
    from snnpb.reproduction import PRETRAINED

    results = sorted(PRETRAINED.glob("block*-seed*.json")) + sorted((PRETRAINED / "restarts").glob("*.json"))
    assert (
        len(results) == 36 + 14 + 42 + 40 + 12
    )  # main runs, seeds 3-9 of Blocks 3-4 (hue-linear) and of Blocks 1-2, the baselines, their restarts
    old = [p.name for p in results if "recognition_method" not in json.loads(p.read_text())]
    assert not old, old
    made_from = {p: json.loads(p.read_text()).get("checkpoint_sha256") for p in results}  # and from the shipped network
    assert all(
        made_from[p] == checkpoint_sha256((PRETRAINED / f"{json.loads(p.read_text())['network']}.pt").read_bytes())
        for p in results
    ), [p.name for p in results if made_from[p] is None][:5]
    for name in ("block4-hue-linear-seed0", "block2-hue-gaussian-seed0"):
        shipped = json.loads((PRETRAINED / f"{name}.json").read_text())
        net = load_checkpoint(PRETRAINED / f"{name}.pt")[0]
        rec = recognise(net, recognition_dataset(seed=shipped["seed"], jobs=2))
        again = torch.tensor(
            [shipped["concept_vectors"][it.label] for it in rec.interactions], dtype=rec.concept_vectors.dtype
        )
        torch.testing.assert_close(rec.concept_vectors, again, rtol=0, atol=2e-6)  # stored to 6 decimals
        assert (rec.lowered_alpha or None) == shipped.get("recognition_lowered_alpha"), name


def test_reproduce_with_the_fused_engine_records_it_and_keeps_the_engines_apart(tmp_path, capsys):
    """--engine fused: its checkpoints and results say so, and how to make them again; a folder of
    one engine's networks is stale for the other (the shipped folder for the fused engine), and
    the default, auto, goes on with a folder's own engine."""
    import pytest

    from snnpb.checkpoint import load_checkpoint
    from snnpb.engines import fused_build
    from snnpb.reproduction import PRETRAINED, StaleResults, plan

    if fused_build.available() is not None:
        pytest.skip(f"the fused engine cannot be built here: {fused_build.available()}")
    run = dict(blocks=["1"], setups=["hue-linear"], seeds=[0], folder=tmp_path, iterations=5, progress=False, scenes=1)
    reproduce(**run, engine="fused")
    name = network_name("1", "hue-linear", 0)
    meta = load_checkpoint(tmp_path / f"{name}.pt")[2]
    assert meta["engine"] == "fused" and "--engine fused" in meta["command"]
    assert json.loads((tmp_path / f"{name}.json").read_text())["engine"] == "fused"
    assert plan(tmp_path, "1", "hue-linear", 0, "snnpb", 5, 1, engine="fused") == ("done", [], [])
    with pytest.raises(StaleResults, match=r"engine 'fused' \(asked for now: 'blocked'\)"):
        reproduce(**run, engine="blocked")  # the other engine, over the fused engine's networks
    assert reproduce(**run) == []  # auto: the folder's engine, so nothing to do
    assert "training engine: fused (--engine auto: the engine of the networks already in" in capsys.readouterr().out
    (tmp_path / f"{name}.json").unlink()
    _, _, stale = plan(tmp_path, "1", "hue-linear", 0, "snnpb", 5, 1)
    assert len(stale) == 1 and "engine 'fused' (asked for now: 'blocked')" in stale[0]  # the checkpoint alone, too
    _, _, stale = plan(PRETRAINED, "1", "hue-linear", 0, "snnpb", 30_000, 280, engine="fused")
    assert len(stale) == 2 and all("engine 'blocked' (asked for now: 'fused')" in s for s in stale), (
        stale
    )  # result and checkpoint


def test_auto_goes_on_with_the_engine_of_the_folder_else_takes_the_fused_one(tmp_path, capsys):
    """reproduce's default engine, auto: the engine of the sNNPB networks already in the folder
    (any block, setup or seed: the shipped folder's is blocked), the fused one for a folder
    without any (where it can be built), and an error for a folder that holds both."""
    import shutil

    import pytest

    from snnpb.engines import fused_build
    from snnpb.reproduction import PRETRAINED, reproduction_engine

    assert reproduction_engine("fused", PRETRAINED) == "fused"  # named: itself
    assert reproduction_engine("auto", PRETRAINED) == "blocked"
    assert "already in" in capsys.readouterr().out
    new = "fused" if fused_build.available() is None else "blocked"
    assert reproduction_engine("auto", tmp_path) == new
    shipped = network_name("2", "rgb-linear", 1)
    shutil.copy(PRETRAINED / f"{shipped}.json", tmp_path)  # one network of another block and seed is enough
    shutil.copy(PRETRAINED / "block3-nnpb-hue-linear-seed0.json", tmp_path)  # a baseline's files do not count
    assert reproduction_engine("auto", tmp_path, ["hue-linear"]) == "blocked"
    other = json.loads((PRETRAINED / f"{shipped}.json").read_text()) | {"engine": "fused"}
    (tmp_path / f"{network_name('4', 'hue-linear', 7)}.json").write_text(json.dumps(other))
    with pytest.raises(ValueError, match="both training engines"):
        reproduction_engine("auto", tmp_path)
