"""The chapter 4 environments: the gymnasium contract, and the dynamics the book describes."""
import subprocess
import sys
import warnings
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.envs import max_bias
from rlcourse.envs.windy_gridworld import DOWN, LEFT, RIGHT, UP


@pytest.mark.parametrize("env_id, kwargs", [
    ("rlcourse/WindyGridworld-v0", {}),
    ("rlcourse/MaxBias-v0", {}),
    ("rlcourse/MaxBias-v0", {"n_b_actions": 2}),
    ("CliffWalking-v1", {}),  # gymnasium's own (Example 6.6); pygame is not installed: no render check
])
def test_check_env(env_id, kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id, **kwargs).unwrapped, skip_render_check=True)


def test_rlcourse_never_imports_solutions():
    code = "import sys, rlcourse; sys.exit(any(m.split('.')[0] == 'solutions' for m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def _shortest_path_length(env):
    """Breadth-first search over the deterministic moves of ``env.next_state``."""
    distance, queue = {env.start_state: 0}, deque([env.start_state])
    while queue:
        state = queue.popleft()
        for action in range(4):
            following = env.next_state(state, action)
            if following not in distance:
                distance[following] = distance[state] + 1
                queue.append(following)
    return distance[env.goal_state]


def test_windy_gridworld_shortest_path_is_15():
    # Sutton & Barto Example 6.5: the optimal trajectory takes 15 steps.
    assert _shortest_path_length(gym.make("rlcourse/WindyGridworld-v0").unwrapped) == 15


def test_windy_gridworld_wind_and_edges():
    env = gym.make("rlcourse/WindyGridworld-v0").unwrapped
    cell = lambda row, col: row * 10 + col  # noqa: E731
    assert env.next_state(cell(3, 6), RIGHT) == cell(1, 7)   # column 6 blows 2 up
    assert env.next_state(cell(3, 3), DOWN) == cell(3, 3)    # down 1, wind 1 up
    assert env.next_state(cell(0, 7), UP) == cell(0, 7)      # clipped at the top
    assert env.next_state(cell(6, 0), LEFT) == cell(6, 0)    # clipped at the left edge
    state, _ = env.reset(seed=0)
    assert state == cell(3, 0)
    _, reward, terminated, truncated, _ = env.step(RIGHT)
    assert (reward, terminated, truncated) == (-1.0, False, False)


def test_windy_gridworld_rejects_bad_input():
    env = gym.make("rlcourse/WindyGridworld-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(4)
    env._state = env.goal_state
    with pytest.raises(ValueError, match="reset"):
        env.step(UP)


def test_max_bias_dynamics():
    # Example 6.7: A -left-> B (reward 0), A -right-> end (reward 0), B -any-> end, N(-0.1, 1).
    env = gym.make("rlcourse/MaxBias-v0").unwrapped
    state, info = env.reset(seed=1)
    assert state == max_bias.A and info["action_mask"].tolist() == [1, 1] + [0] * 8
    state, reward, terminated, _, info = env.step(max_bias.LEFT)
    assert (state, reward, terminated) == (max_bias.B, 0.0, False)
    assert info["action_mask"].tolist() == [1] * 10
    state, _, terminated, _, _ = env.step(7)
    assert state == max_bias.TERMINAL and terminated
    env.reset(seed=1)
    assert env.step(max_bias.RIGHT)[:3] == (max_bias.TERMINAL, 0.0, True)
    env.reset(seed=1)
    assert env.step(5)[:3] == (max_bias.A, 0.0, False)  # not available in A: like a wall


def test_max_bias_rewards_in_b_are_normal():
    rng = np.random.default_rng(2)
    n = 40_000
    _, rewards, terminated = max_bias.transition(np.full(n, max_bias.B), rng.integers(10, size=n), rng)
    assert terminated.all()
    # 5 standard errors of the mean (1 / sqrt(n)) and of the variance (sqrt(2 / n)).
    assert abs(rewards.mean() + 0.1) < 5 / np.sqrt(n)
    assert abs(rewards.var() - 1.0) < 5 * np.sqrt(2 / n)


def test_max_bias_env_and_batched_transition_agree():
    env = gym.make("rlcourse/MaxBias-v0").unwrapped
    env.reset(seed=3)
    env.step(max_bias.LEFT)
    rewards_env = [env.step(a)[1] for a in [2]]
    rng = np.random.default_rng(3)
    _, rewards_batch, _ = max_bias.transition(np.array([max_bias.B]), np.array([2]), rng)
    assert rewards_env == [float(rewards_batch[0])]


def test_max_bias_rejects_bad_input():
    with pytest.raises(ValueError, match="n_b_actions"):
        max_bias.MaxBiasEnv(n_b_actions=1)
    env = max_bias.MaxBiasEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(10)
    env.step(max_bias.RIGHT)
    with pytest.raises(ValueError, match="ended"):
        env.step(0)


def test_cliff_walking_is_the_books():
    # Example 6.6: 4 x 12, start bottom left, -1 a step, -100 and back to the start off the cliff.
    env = gym.make("CliffWalking-v1")
    state, _ = env.reset(seed=0)
    assert state == 36
    assert env.step(1)[:3] == (36, -100, False)
    env.reset(seed=0)
    rewards = [env.step(a)[1] for a in [0] + [1] * 11 + [2]]
    assert sum(rewards) == -13
