"""Closed-loop episodes run their policy's network on one thread, whatever `jobs`."""

import numpy as np
import pytest
import torch

from snnpb.data import random_scenes
from snnpb.episodes import run_episodes
from snnpb.imitation import NetworkPolicy
from snnpb.model import SNNPB, ModelConfig


class ThreadSpy(NetworkPolicy):
    """A network policy that runs its network, then answers torch's thread count / 10 as both wheel
    speeds (recorded before clipping, so it comes back from forked workers too)."""

    def __call__(self, obs):
        super().__call__(obs)
        return np.full((len(obs.episodes), 2), torch.get_num_threads() / 10)


@pytest.mark.parametrize("jobs", [1, 2])
def test_policy_steps_run_single_threaded(jobs):
    scene, _ = random_scenes("moveto-blue", 6, seed=0, stream=1)
    net = SNNPB(ModelConfig("hue-gaussian"), seed=0)
    spy = ThreadSpy(net, torch.zeros(6, net.config.n_pb))
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        record, _ = run_episodes(scene, spy, 5, jobs=jobs)
        assert torch.get_num_threads() == 2  # restored afterwards
    finally:
        torch.set_num_threads(before)
    assert record.speeds.shape == (5, 6, 2)
    assert np.all(record.speeds == 0.1)  # one thread at every step of every episode


def test_single_threaded_steps_change_nothing():
    scene, _ = random_scenes("orientto-cyan-30", 4, seed=1, stream=1)
    net = SNNPB(ModelConfig("hue-linear"), seed=1)
    policy = NetworkPolicy(net, 0.3 * torch.ones(4, net.config.n_pb))
    a, _ = run_episodes(scene, policy, 20, jobs=1)
    b, _ = run_episodes(scene, policy, 20, jobs=2)
    assert np.array_equal(a.pose, b.pose) and np.array_equal(a.speeds, b.speeds)


def test_map_in_processes_keeps_the_order_whatever_the_jobs():
    from snnpb.episodes import map_in_processes
    from snnpb.imitation import imitation_scenes

    items = [(label, 7, 3) for label in ("moveto-yellow", "orientto-blue+0", "orientto-cyan-30")]
    one = map_in_processes(imitation_scenes, items, jobs=1)
    two = map_in_processes(imitation_scenes, items, jobs=2)
    assert len(two) == 3
    for a, b in zip(one, two):
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.hues, b.hues)
    assert not np.array_equal(one[0].hues, one[1].hues)  # three different interactions, in order
