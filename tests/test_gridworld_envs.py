"""The chapter 3 environments and the tabular model layer (rlcourse.envs.gridworld, .tabular)."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.envs.gridworld import DOWN, LEFT, RIGHT, UP, GridWorld4x4Env, GridWorld5x5Env
from rlcourse.envs.tabular import (FiniteMDP, SparseTransitions, TabularEnv, from_toy_text,
                                   random_sparse_mdp)

GRID_IDS = ["rlcourse/GridWorld4x4-v0", "rlcourse/GridWorld5x5-v0"]
TOY_TEXT = [("FrozenLake-v1", {"is_slippery": True}), ("FrozenLake-v1", {"is_slippery": False}),
            ("CliffWalking-v1", {}), ("Taxi-v4", {})]


@pytest.mark.parametrize("env_id", GRID_IDS)
def test_check_env(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_check_env_on_a_converted_toy_text_model():
    mdp = from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=0.9)
    check_env(TabularEnv(mdp, start_states=[0]), skip_render_check=True)


@pytest.mark.parametrize("env_id", GRID_IDS)
def test_seeded_episodes_repeat(env_id):
    def rollout():
        env = gym.make(env_id)
        observation, _ = env.reset(seed=5)
        trace = [observation]
        rng = np.random.default_rng(5)
        for _ in range(30):
            observation, reward, terminated, truncated, _ = env.step(int(rng.integers(4)))
            trace += [observation, reward]
            if terminated or truncated:
                break
        return trace
    assert rollout() == rollout()


def test_4x4_is_example_4_1():
    # Sutton & Barto Example 4.1: terminal corners, -1 on every transition, moves off the grid
    # leave the state unchanged, undiscounted.
    mdp = GridWorld4x4Env().mdp()
    assert mdp.P.shape == (16, 4, 16) and mdp.gamma == 1.0
    np.testing.assert_array_equal(np.flatnonzero(mdp.terminal), [0, 15])
    live = ~mdp.terminal
    np.testing.assert_array_equal(mdp.R[live], -1.0)
    assert mdp.P[1, LEFT, 0] == 1.0          # into the terminal corner
    assert mdp.P[1, UP, 1] == 1.0            # off the grid: stays
    assert mdp.P[5, RIGHT, 6] == 1.0 and mdp.P[5, DOWN, 9] == 1.0
    assert mdp.P[14, RIGHT, 15] == 1.0


def test_4x4_episode_ends_in_a_terminal_corner():
    env = gym.make("rlcourse/GridWorld4x4-v0")
    env.reset(seed=0)
    env.unwrapped._state = 1
    observation, reward, terminated, truncated, _ = env.step(LEFT)
    assert (observation, reward, terminated, truncated) == (0, -1.0, True, False)


def test_5x5_is_example_3_5():
    # Sutton & Barto Example 3.5: A = (0, 1) -> A' = (4, 1) with +10, B = (0, 3) -> B' = (2, 3)
    # with +5, off the grid -1 and no move, else 0; gamma = 0.9, no terminal state.
    mdp = GridWorld5x5Env().mdp()
    assert mdp.gamma == 0.9 and not mdp.terminal.any()
    np.testing.assert_array_equal(mdp.P[1, :, 21], 1.0)
    np.testing.assert_array_equal(mdp.R[1], 10.0)
    np.testing.assert_array_equal(mdp.P[3, :, 13], 1.0)
    np.testing.assert_array_equal(mdp.R[3], 5.0)
    assert mdp.R[0, UP] == -1.0 and mdp.P[0, UP, 0] == 1.0
    assert mdp.R[0, RIGHT] == 0.0 and mdp.P[0, RIGHT, 1] == 1.0
    assert mdp.R[24, DOWN] == -1.0 and mdp.R[12, LEFT] == 0.0


def test_other_gamma_changes_only_gamma():
    book, other = GridWorld5x5Env().mdp(), GridWorld5x5Env().mdp(gamma=0.5)
    assert other.gamma == 0.5
    np.testing.assert_array_equal(book.P, other.P)
    np.testing.assert_array_equal(book.R, other.R)


def test_model_is_read_only():
    mdp = GridWorld4x4Env().mdp()
    with pytest.raises(ValueError):
        mdp.P[0, 0, 0] = 0.5
    with pytest.raises(AttributeError):
        mdp.gamma = 0.5


def _table_arrays(env):
    """P, R and terminal from gymnasium's table by plain loops (independent of the converter)."""
    table, n_states, n_actions = env.unwrapped.P, env.observation_space.n, env.action_space.n
    P, R = np.zeros((n_states, n_actions, n_states)), np.zeros((n_states, n_actions))
    terminal = np.zeros(n_states, dtype=bool)
    for s in range(n_states):
        for a in range(n_actions):
            for p, s2, r, done in table[s][a]:
                P[s, a, s2] += p
                R[s, a] += p * r
                terminal[s2] |= bool(done)
    return P, R, terminal


@pytest.mark.parametrize("env_id,kwargs", TOY_TEXT)
def test_converter_matches_gymnasium_table(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    P, R, terminal = _table_arrays(env)
    mdp = from_toy_text(env, gamma=0.95)
    np.testing.assert_allclose(mdp.P, P, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mdp.R, R, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(mdp.terminal, terminal)
    assert mdp.gamma == 0.95
    sparse = from_toy_text(env, gamma=0.95, sparse=True)
    assert sparse.is_sparse
    np.testing.assert_allclose(sparse.P.todense(), P, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(sparse.R, mdp.R)


def test_converter_terminal_states_of_the_maps():
    lake = from_toy_text(gym.make("FrozenLake-v1"), gamma=0.9)
    np.testing.assert_array_equal(np.flatnonzero(lake.terminal), [5, 7, 11, 12, 15])  # holes, goal
    cliff = from_toy_text(gym.make("CliffWalking-v1"), gamma=0.9)
    np.testing.assert_array_equal(np.flatnonzero(cliff.terminal), [47])


def test_converter_rejects_an_env_without_a_table():
    with pytest.raises(ValueError, match="transition table"):
        from_toy_text(gym.make("rlcourse/RandomWalk-v0"), gamma=1.0)


def test_sparse_matvec_equals_dense():
    mdp = random_sparse_mdp(30, 3, 4, 0.9, np.random.default_rng(0))
    v = np.random.default_rng(1).normal(size=30)
    dense = mdp.P.todense()
    np.testing.assert_allclose(mdp.P @ v, dense @ v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(mdp.P[7] @ v, dense[7] @ v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dense.sum(axis=2), 1.0, atol=1e-12)


def test_random_sparse_mdp_is_seeded():
    a = random_sparse_mdp(50, 2, 3, 0.9, np.random.default_rng(7))
    b = random_sparse_mdp(50, 2, 3, 0.9, np.random.default_rng(7))
    np.testing.assert_array_equal(a.P.next_states, b.P.next_states)
    np.testing.assert_array_equal(a.P.probs, b.P.probs)
    np.testing.assert_array_equal(a.R, b.R)


@pytest.mark.parametrize("kwargs,message", [
    ({"P": np.ones((2, 1, 3)) / 3}, "shape"),
    ({"R": np.zeros((2, 2))}, "R must have shape"),
    ({"terminal": [False]}, "terminal must have shape"),
    ({"P": np.full((2, 1, 2), 0.4)}, "probability distribution"),
    ({"gamma": 1.5}, "gamma"),
])
def test_finite_mdp_rejects_bad_input(kwargs, message):
    good = {"P": np.full((2, 1, 2), 0.5), "R": np.zeros((2, 1)), "terminal": [False, False], "gamma": 0.9}
    with pytest.raises(ValueError, match=message):
        FiniteMDP(**{**good, **kwargs})


def test_sparse_transitions_reject_bad_input():
    with pytest.raises(ValueError, match="lie in"):
        SparseTransitions(np.array([[[5]]]), np.array([[[1.0]]]), n_states=2)
    with pytest.raises(ValueError, match="one shape"):
        SparseTransitions(np.zeros((1, 1, 2), dtype=int), np.ones((1, 1, 1)), n_states=1)
    P = SparseTransitions(np.zeros((1, 1, 1), dtype=int), np.ones((1, 1, 1)), n_states=1)
    with pytest.raises(ValueError, match="shape"):
        P @ np.zeros(3)
