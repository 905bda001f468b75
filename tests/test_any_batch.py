"""The kit's equality claims under perturbations it controls: batch splits, orders, `jobs`, thread
counts. A claim that rests on two products of different shapes rounding alike (a matrix kernel
chosen by the row count, a sum blocked by the thread count) fails here on any CPU, not only on the
one where the shapes happen to pick other kernels (book/choices.md, Reproducibility)."""

import numpy as np
import pytest
import torch

from snnpb.baselines.networks import BaselineConfig, FirstOrderPB
from snnpb.data import random_scenes
from snnpb.episodes import run_episodes
from snnpb.imitation import NetworkPolicy
from snnpb.model import SNNPB, ModelConfig, fixed_order_affine
from snnpb.world import Scene

SPLITS = (0, 1, 3, 4, 11, 16, 17, 33, 40)  # cut points of a 48-episode batch: parts of 1, 2, 1, 7, 5, 1, 16, 7, 8
STEPS = 25


def scenes(n: int = 48) -> Scene:
    """n scenes of several interactions' layouts (targets near and far, dummies or none)."""
    parts = [
        random_scenes(label, n // 4, seed=3, stream=1)[0]
        for label in ("moveto-magenta", "orientto-cyan-30", "orientto-green+18", "moveto-blue")
    ]
    return Scene.concatenate(parts)


def policies():
    """(name, policy factory of concept vectors (E, N_PB)) for every network kind the kit evaluates."""
    for setup in ("hue-linear", "rgb-linear", "hue-gaussian"):
        net = SNNPB(ModelConfig(setup, init_range=1.0), seed=1)  # large weights: varied speeds
        yield setup, (lambda u, net=net: NetworkPolicy(net, u))
    for model in ("nnpb", "rnnpb"):
        net = FirstOrderPB(BaselineConfig(model=model, setup="hue-gaussian", init_range=1.0), seed=1)
        yield f"{model}-hue-gaussian", net.make_policy


def concept_vectors(n: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(5)
    return 2.0 * torch.rand(n, 6, generator=gen) - 1.0  # one per episode, all different


def run_in_parts(scene: Scene, make_policy, u: torch.Tensor, cuts) -> np.ndarray:
    """Poses (T+1, E, 3) of the episodes run in separate batches cut at `cuts`, joined again."""
    bounds = list(cuts) + [len(scene)]
    poses = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        record, _ = run_episodes(scene.subset(slice(a, b)), make_policy(u[a:b]), STEPS)
        poses.append(record.pose)
    return np.concatenate(poses, axis=1)


@pytest.mark.parametrize("name, make_policy", list(policies()), ids=[n for n, _ in policies()])
def test_an_episode_does_not_depend_on_its_batch(name, make_policy):
    scene = scenes()
    u = concept_vectors(len(scene))
    whole, _ = run_episodes(scene, make_policy(u), STEPS)
    moved = np.abs(whole.pose[-1] - whole.pose[0]).max(1)  # (E,)
    assert (moved > 1.0).mean() > 0.8 and len(np.unique(whole.pose[-1].round(3), axis=0)) > 40  # they went many ways
    parts = run_in_parts(scene, make_policy, u, SPLITS)
    assert np.array_equal(whole.pose, parts), f"{name}: {np.abs(whole.pose - parts).max()}"
    perm = np.random.default_rng(0).permutation(len(scene))
    shuffled, _ = run_episodes(scene.subset(perm), make_policy(u[perm]), STEPS)
    assert np.array_equal(whole.pose[:, perm], shuffled.pose)


@pytest.mark.parametrize("jobs, threads", [(1, 1), (2, 1), (3, 2), (2, 3)])
def test_episodes_do_not_depend_on_jobs_or_threads(jobs, threads):
    scene = scenes()
    net = SNNPB(ModelConfig("hue-gaussian", init_range=1.0), seed=2)
    u = concept_vectors(len(scene))
    reference, _ = run_episodes(scene, NetworkPolicy(net, u), STEPS)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        record, _ = run_episodes(scene, NetworkPolicy(net, u), STEPS, jobs=jobs)
    finally:
        torch.set_num_threads(before)
    assert np.array_equal(record.pose, reference.pose) and np.array_equal(record.speeds, reference.speeds)


def test_dropping_an_episode_is_seen():
    # the comparison above is not vacuous: a batch that lost one episode's step differs
    scene = scenes()
    u = concept_vectors(len(scene))
    make = lambda v: NetworkPolicy(SNNPB(ModelConfig("hue-linear"), seed=1), v)  # noqa: E731
    whole, _ = run_episodes(scene, make(u), STEPS)
    skipped = run_in_parts(scene.subset(np.r_[0:20, 21 : len(scene)]), make, u[np.r_[0:20, 21 : len(scene)]], (0, 17))
    assert not np.array_equal(whole.pose[:, 20:21], skipped[:, 20:21])


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_fixed_order_rows_any_batch_any_threads(threads):
    gen = torch.Generator().manual_seed(0)
    x, w = torch.rand(300, 27, generator=gen), torch.rand(20, 28, generator=gen) - 0.5
    whole = fixed_order_affine(x, w)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        parts = torch.cat([fixed_order_affine(p, w) for p in torch.tensor_split(x, [1, 2, 5, 17, 64, 65])])
    finally:
        torch.set_num_threads(before)
    assert torch.equal(whole, parts)
    # the same sums as the model's matrix product, to float rounding
    assert torch.allclose(whole, torch.cat([torch.ones(300, 1), x], 1) @ w.T, rtol=1e-5, atol=1e-5)


def test_teacher_episodes_and_datasets_do_not_depend_on_batch_or_jobs():
    from snnpb.data import DataConfig, generate_dataset
    from snnpb.episodes import TeacherPolicy

    scene = scenes()
    labels = ["moveto-magenta"] * 12 + ["orientto-cyan-30"] * 12 + ["orientto-green+18"] * 12 + ["moveto-blue"] * 12
    whole, _ = run_episodes(scene, TeacherPolicy.for_interactions(labels), STEPS)
    parts = run_in_parts(scene, lambda lab: TeacherPolicy.for_interactions(lab), np.array(labels), SPLITS)
    assert np.array_equal(whole.pose, parts)
    interactions = ["moveto-yellow", "orientto-blue+0", "orientto-magenta-18"]
    one = generate_dataset(interactions, config=DataConfig(2, 1), jobs=1)
    three = generate_dataset(interactions, config=DataConfig(2, 1), jobs=3)
    for name in ("fraction", "hue", "speeds", "pose", "sequence_length"):
        assert np.array_equal(getattr(one, name), getattr(three, name)), name
