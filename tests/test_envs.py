"""Every course environment honours gymnasium's contract and its own documented facts."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.envs import BanditEnv, BernoulliBandits, GaussianBandits, RandomWalkEnv

COURSE_IDS = sorted(env_id for env_id in gym.registry if env_id.startswith("rlcourse/"))


def test_the_course_registers_its_environments():
    assert {"rlcourse/Bandit-v0", "rlcourse/RandomWalk-v0"} <= set(COURSE_IDS)


@pytest.mark.parametrize("env_id", COURSE_IDS)
def test_passes_gymnasium_check_env(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", COURSE_IDS)
def test_same_seed_same_trajectory(env_id):
    def trajectory(seed):
        env = gym.make(env_id)
        observation, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        steps = [observation]
        for _ in range(30):
            observation, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            steps.append((np.asarray(observation).tolist(), reward, terminated, truncated))
            if terminated or truncated:
                break
        return steps
    assert trajectory(3) == trajectory(3)


def test_random_walk_true_values_are_the_books():
    # Sutton & Barto Example 6.2: v(A..E) = 1/6, 2/6, ..., 5/6 under the random policy, gamma = 1.
    values = RandomWalkEnv().true_values(1.0)
    np.testing.assert_allclose(values[1:6], np.arange(1, 6) / 6, atol=1e-12)
    assert values[0] == values[6] == 0


def test_random_walk_discounted_values_satisfy_bellman():
    env = RandomWalkEnv(n_states=7)
    v = env.true_values(0.8)
    inner = np.arange(1, 8)
    reward_right = (inner + 1 == 8).astype(float)
    np.testing.assert_allclose(v[inner], 0.5 * 0.8 * v[inner - 1] + 0.5 * (reward_right + 0.8 * v[inner + 1]))


def test_random_walk_rejects_a_bad_action():
    env = RandomWalkEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(2)


def test_testbed_rewards_are_unit_normal_around_q_star():
    rng = np.random.default_rng(0)
    bandits = GaussianBandits(4000, 10, rng, q_mean=4.0)
    assert abs(bandits.q_star.mean() - 4.0) < 0.02 and abs(bandits.q_star.std() - 1.0) < 0.02
    actions = rng.integers(10, size=4000)
    noise = bandits.pull(actions) - bandits.expected_reward(actions)
    assert abs(noise.mean()) < 0.05 and abs(noise.std() - 1.0) < 0.05
    np.testing.assert_array_equal(bandits.regret(bandits.optimal_action), np.zeros(4000))


def test_bernoulli_bandit_pays_with_its_probabilities():
    rng = np.random.default_rng(1)
    bandits = BernoulliBandits(20000, [0.2, 0.7], rng)
    assert abs(bandits.pull(np.zeros(20000, dtype=int)).mean() - 0.2) < 0.015
    assert abs(bandits.pull(np.ones(20000, dtype=int)).mean() - 0.7) < 0.015
    np.testing.assert_allclose(bandits.regret(np.zeros(20000, dtype=int)), 0.5)


@pytest.mark.parametrize("actions", [np.zeros(3, dtype=int), np.full(4, 10), np.full(4, 1.5)])
def test_bandit_batches_reject_bad_actions_clearly(actions):
    with pytest.raises(ValueError, match="actions"):
        GaussianBandits(4, 10, np.random.default_rng(0)).pull(actions)


def test_bandit_env_draws_a_new_problem_per_reset_and_repeats_with_the_seed():
    env = BanditEnv()
    env.reset(seed=5)
    first = env.q_star.copy()
    env.reset(seed=6)
    assert not np.allclose(first, env.q_star)
    env.reset(seed=5)
    np.testing.assert_array_equal(first, env.q_star)
