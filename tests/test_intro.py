"""Chapter 1 reference code: the interaction loop, returns, Monte Carlo values."""
import gymnasium as gym
import numpy as np
import pytest

import rlcourse  # noqa: F401
from solutions.intro import discounted_returns, mc_value_estimate, run_episode, uniform_random_policy


def test_returns_match_the_definition_sum():
    rewards = np.random.default_rng(0).normal(size=40)
    gamma = 0.93
    by_definition = [sum(gamma**k * r for k, r in enumerate(rewards[t:])) for t in range(40)]
    np.testing.assert_allclose(discounted_returns(rewards, gamma), by_definition, rtol=1e-12)


def test_returns_of_an_empty_episode_are_empty():
    assert discounted_returns([], 0.9).shape == (0,)


def test_episode_records_T_plus_one_observations_and_ends_on_truncation():
    env = gym.make("rlcourse/RandomWalk-v0", max_episode_steps=7)
    episode = run_episode(env, lambda s, rng: 1 if s == 3 else 0, np.random.default_rng(0), seed=0)
    assert len(episode.actions) == len(episode.rewards) == 7 and len(episode.observations) == 8
    assert episode.truncated


def test_same_seed_same_episode():
    env = gym.make("FrozenLake-v1")
    runs = [run_episode(env, uniform_random_policy(4), np.random.default_rng(9), seed=9) for _ in range(2)]
    assert runs[0].observations == runs[1].observations and runs[0].actions == runs[1].actions


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_mc_estimate_converges_to_the_exact_value(gamma):
    env = gym.make("rlcourse/RandomWalk-v0")
    exact = env.unwrapped.true_values(gamma)[3]
    estimate, standard_error = mc_value_estimate(env, uniform_random_policy(2), gamma, 4000,
                                                 np.random.default_rng(1), seed=1)
    assert abs(estimate - exact) < 4 * standard_error  # fails with probability < 1e-4
