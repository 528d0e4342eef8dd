"""Chapter 7: the mazes, the tabular model, Dyna-Q, Dyna-Q+ and certainty equivalence.

The figure checks compare with Sutton & Barto (2nd ed., 2018), section 8.2-8.3, and with the
numbers of an independent implementation quoted in issue 16 (first episode whose mean over 30
runs is below 20 steps: 29 / 6 / 3 for n = 0 / 5 / 50; cumulative reward at the last step:
blocking maze about 81 (Dyna-Q) and 140 (Dyna-Q+), shortcut maze about 299 and 365). The
reference values, the spread of ours over seeds 0-6 and the tolerances built from them are in
``solutions.dyna_figures`` (``compare_with_reference``), which the book page also prints; the
tests run the page's seed 0.
"""
import warnings
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.envs import dyna_maze
from rlcourse.envs.dyna_maze import DOWN, LEFT, RIGHT, UP
from solutions import dp, dyna, dyna_figures

MAZES = ["rlcourse/DynaMaze-v0", "rlcourse/BlockingMaze-v0", "rlcourse/ShortcutMaze-v0"]
SEED = 2024


@pytest.mark.parametrize("env_id", MAZES)
def test_check_env(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def _shortest_path(env):
    """Breadth-first search over the current layout's moves."""
    next_state, _ = env.table()
    distance, queue = {env.start_state: 0}, deque([env.start_state])
    while queue:
        s = queue.popleft()
        for s2 in next_state[s]:
            if int(s2) not in distance:
                distance[int(s2)] = distance[s] + 1
                queue.append(int(s2))
    return distance.get(env.goal_state)


def test_dyna_maze_shortest_path_is_14():
    # Sutton & Barto Example 8.1: the optimal path takes 14 steps.
    env = gym.make("rlcourse/DynaMaze-v0").unwrapped
    assert _shortest_path(env) == 14
    # Value iteration on the maze's FiniteMDP agrees: v*(start) = gamma^13 (reward 1 at step 14).
    v, _, _ = dp.value_iteration(env.mdp(), theta=1e-12)
    assert np.isclose(v[env.start_state], 0.95 ** 13)


def test_changing_mazes_path_lengths():
    # Blocking maze: 10 steps through the right-hand gap, then 16 around the left end.
    blocking = dyna_maze.BlockingMazeEnv(switch_step=0)
    assert _shortest_path(dyna_maze.BlockingMazeEnv()) == 10 and _shortest_path(blocking) == 16
    # Shortcut maze: 16 steps around the left end, then 10 through the shortcut.
    assert _shortest_path(dyna_maze.ShortcutMazeEnv()) == 16
    assert _shortest_path(dyna_maze.ShortcutMazeEnv(switch_step=0)) == 10


def test_wall_moves_at_the_step_count_in_the_middle_of_an_episode():
    env = gym.make("rlcourse/BlockingMaze-v0").unwrapped
    env.reset(seed=0)
    for _ in range(999):  # walking left along the bottom row: no episode ends
        _, _, terminated, _, _ = env.step(LEFT)
        assert not terminated
    assert not env.switched and env.table()[0][4 * 9 + 8, UP] == 3 * 9 + 8  # the right gap is open
    env.step(LEFT)  # step 1000: the last one in the old maze
    assert env.switched and env.total_steps == 1000
    assert env.table()[0][4 * 9 + 8, UP] == 4 * 9 + 8  # the right gap is closed
    assert env.table()[0][4 * 9 + 0, UP] == 3 * 9 + 0  # the left one is open
    env.reset()
    assert env.switched, "reset must not put the old wall back"
    env.reset(options={"reset_clock": True})
    assert not env.switched and env.total_steps == 0


def test_maze_rewards_and_errors():
    env = gym.make("rlcourse/DynaMaze-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(4)
    env._state = 1 * 9 + 8  # just below the goal
    state, reward, terminated, truncated, _ = env.step(UP)
    assert (state, reward, terminated, truncated) == (8, 1.0, True, False)
    with pytest.raises(ValueError, match="reset"):
        env.step(DOWN)
    with pytest.raises(ValueError, match="switch_step"):
        dyna_maze.ShortcutMazeEnv(switch_step=-1)


# --- The tabular model and Dyna-Q ------------------------------------------------------------

def test_update_model_overwrites_one_pair():
    model = dyna.TabularModel.empty(3, 2)
    dyna.update_model(model, 1, 0, 0.5, 2, True)
    dyna.update_model(model, 1, 0, -1.0, 0, False)  # deterministic: the last observation wins
    assert model.reward[1, 0] == -1.0 and model.next_state[1, 0] == 0 and not model.terminated[1, 0]
    assert model.tried.sum() == 1 and model.tried[1, 0]
    assert model.steps == 0 and not model.last_tried.any()
    assert model.next_state[2, 1] == 2 and model.reward[2, 1] == 0  # untried: back to itself


def test_sample_previous_is_uniform_over_states_then_actions():
    model = dyna.TabularModel.empty(4, 3)
    for s, a in [(0, 0), (0, 1), (0, 2), (2, 1)]:
        dyna.update_model(model, s, a, 0.0, s, False)
    rng = np.random.default_rng(0)
    draws = np.array([dyna.sample_previous(model, rng) for _ in range(6000)])
    pairs, counts = np.unique(draws, axis=0, return_counts=True)
    assert [tuple(p) for p in pairs] == [(0, 0), (0, 1), (0, 2), (2, 1)]
    # State 2 half the time, each of state 0's three actions a sixth: 5 binomial sigmas.
    expected = np.array([1 / 6, 1 / 6, 1 / 6, 1 / 2])
    assert np.all(np.abs(counts / 6000 - expected) < 5 * np.sqrt(expected * (1 - expected) / 6000))
    with pytest.raises(ValueError):
        dyna.sample_previous(dyna.TabularModel.empty(2, 2), rng)


def test_dyna_q_step_makes_exactly_n_planning_updates():
    # One pair, reward 1 into a terminal state: after 1 + n updates, Q = 1 - (1 - alpha)^(1 + n).
    for n in (0, 1, 7):
        q, model = np.zeros((2, 1)), dyna.TabularModel.empty(2, 1)
        dyna.dyna_q_step(q, model, 0, 0, 1.0, 1, True, n, 0.5, 0.9, np.random.default_rng(n))
        assert np.isclose(q[0, 0], 1 - 0.5 ** (1 + n))


def test_dyna_q_plans_from_the_model_not_the_last_transition():
    # Pair (0, 0) was seen paying 10; now (1, 0) pays 0. Planning with n = 20 from two pairs
    # must raise Q(0, 0) again, which repeating the real transition would not.
    q, model = np.zeros((3, 1)), dyna.TabularModel.empty(3, 1)
    dyna.dyna_q_step(q, model, 0, 0, 10.0, 2, True, 0, 0.5, 0.9, np.random.default_rng(0))
    dyna.dyna_q_step(q, model, 1, 0, 0.0, 2, True, 20, 0.5, 0.9, np.random.default_rng(0))
    assert q[0, 0] > 9.9 and q[1, 0] == 0.0


def test_dyna_q_plus_bonus_in_planning_only_and_tau_in_steps():
    q, model = np.zeros((3, 2)), dyna.TabularModel.empty(3, 2)
    rng = np.random.default_rng(0)
    # Three real steps in state 0 with action 0 (reward 0, staying), n = 0: the real updates
    # never see a bonus, and the clock counts steps.
    for _ in range(3):
        dyna.dyna_q_plus_step(q, model, 0, 0, 0.0, 0, False, 0, 0.5, 0.9, 1.0, rng)
    assert np.all(q == 0) and model.steps == 3 and model.last_tried[0, 0] == 3
    # tau(0, 0) = 0 (just tried), tau(0, 1) = 3 (never tried: counted from step 0).
    assert dyna.planning_reward(model, 0, 0, 1.0) == 0.0
    assert np.isclose(dyna.planning_reward(model, 0, 1, 2.0), 2 * np.sqrt(3))
    # Planning picks the never-tried action 1 of state 0 too, modelled as a self-loop.
    dyna.dyna_q_plus_step(q, model, 0, 0, 0.0, 0, False, 200, 0.5, 0.0, 1.0, rng)
    assert np.isclose(q[0, 1], np.sqrt(4)) and np.all(q[1:] == 0)  # states 1, 2 never observed


def test_dyna_q_learns_the_dyna_maze():
    env = gym.make("rlcourse/DynaMaze-v0")
    run = dyna.dyna_q(env, 5, 0.1, 0.95, 0.1, np.random.default_rng(3), n_episodes=15)
    assert len(run.lengths) == 15 and run.lengths[-5:].mean() < 25
    assert run.rewards.sum() == 15 and len(run.rewards) == run.lengths.sum()
    with pytest.raises(ValueError, match="n_episodes or n_steps"):
        dyna.dyna_q(env, 5, 0.1, 0.95, 0.1, np.random.default_rng(3))


@pytest.mark.slow
def test_vectorised_runs_match_the_loop_statistically():
    # Mean length of episodes 6..15, n = 5: loop (16 runs) against vectorised (16 runs). The two
    # draw random numbers in different orders, so only the statistics agree: within 4 standard
    # errors of the difference.
    env = gym.make("rlcourse/DynaMaze-v0")
    loop = [dyna.dyna_q(env, 5, 0.1, 0.95, 0.1, np.random.default_rng(100 + i), n_episodes=15).lengths[5:].mean()
            for i in range(16)]
    vector = dyna_figures.run_dyna(env.unwrapped, 16, 5, 0.1, 0.95, 0.1, np.random.default_rng(7),
                                   n_episodes=15).lengths[:, 5:].mean(axis=1)
    error = np.sqrt(np.var(loop, ddof=1) / 16 + np.var(vector, ddof=1) / 16)
    assert abs(np.mean(loop) - np.mean(vector)) < 4 * error + 0.5


# --- Certainty equivalence ---------------------------------------------------------------------

def test_maximum_likelihood_model_from_counts():
    counts = np.zeros((2, 2, 2), dtype=np.int64)
    counts[0, 0] = [1, 3]
    counts[1, 1] = [0, 2]
    sums = np.array([[2.0, 0.0], [0.0, -4.0]])
    P, R = dyna.maximum_likelihood_model(counts, sums)
    assert np.allclose(P[0, 0], [0.25, 0.75]) and np.allclose(P[1, 1], [0, 1])
    assert np.allclose(P[0, 1], [1, 0]) and np.allclose(P[1, 0], [0, 1])  # unvisited: stay
    assert np.allclose(R, [[0.5, 0.0], [0.0, -2.0]]) and np.all(np.isfinite(P))
    assert np.allclose(P.sum(axis=2), 1)


def test_certainty_equivalence_uses_chapter_3_value_iteration_and_converges():
    assert dyna.value_iteration is dp.value_iteration
    result = dyna_figures.certainty_equivalence_errors([200, 20_000], 4, 0.9, seed=SEED)
    small, large = result["value_error"].mean(axis=1)
    assert large < 0.05 < small  # the error of v_hat falls as N grows
    assert result["policy_loss"][1].max() < 1e-6  # with 20,000 transitions the policy is optimal


# --- The book's figures --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def figures():
    """The figures' data at the page's seed, 0 (one of the seeds 0-6 of the spreads: a second
    seed would double the tests' 12 s of CPU)."""
    return (dyna_figures.figure_8_2(seed=0), dyna_figures.figure_8_4(seed=0),
            dyna_figures.figure_8_5(seed=0))


@pytest.mark.slow
def test_figures_match_the_reference_numbers(figures):
    # The reference values, spreads and tolerances are in solutions.dyna_figures (with sources).
    for what, ours, reference, tolerance in dyna_figures.compare_with_reference(*figures):
        assert abs(ours - reference) <= tolerance, f"{what}: ours {ours}, reference {reference} +- {tolerance:.1f}"


@pytest.mark.slow
def test_figures_8_4_and_8_5_shapes(figures):
    lengths, blocking, shortcut = figures
    # The book: n = 50 near-optimal (the shortest path is 14; epsilon = 0.1 adds a few steps).
    assert 14 <= lengths[50][:, -10:].mean() < 20
    for result in (blocking, shortcut):
        assert result["Dyna-Q+"][:, -1].mean() > result["Dyna-Q"][:, -1].mean()
    # Figure 8.4: after the wall moves (step 1000) both stall, then climb again.
    q = blocking["Dyna-Q"].mean(axis=0)
    assert q[1100] - q[1000] < 0.5 * (q[1000] - q[900])
    # Figure 8.5: Dyna-Q+ finds the shortcut, so the typical (median) run earns more per step
    # after step 3000 than before; Dyna-Q's typical run does not (now and then one run does).
    def gain(curves):
        return np.median((curves[:, -1] - curves[:, 4500]) - (curves[:, 2999] - curves[:, 1500]))
    assert gain(shortcut["Dyna-Q+"]) > 20 and gain(shortcut["Dyna-Q"]) < 5


def test_comparison_fails_on_wrong_numbers():
    # The check can fail: Dyna-Q+ given Dyna-Q's numbers, and n = 0 curves for n = 50.
    lengths = {n: np.full((30, 50), 40.0) for n in (0, 5, 50)}
    lengths[0][:, 28:] = lengths[5][:, 5:] = lengths[50][:, 2:] = 15.0
    blocking = {"Dyna-Q": np.full((20, 3000), 81.0), "Dyna-Q+": np.full((20, 3000), 140.0)}
    shortcut = {"Dyna-Q": np.full((20, 6000), 299.0), "Dyna-Q+": np.full((20, 6000), 365.0)}
    rows = dyna_figures.compare_with_reference(lengths, blocking, shortcut)
    assert all(abs(ours - ref) <= tol for _, ours, ref, tol in rows)
    blocking["Dyna-Q+"] = blocking["Dyna-Q"]
    lengths[50] = lengths[0]
    rows = dyna_figures.compare_with_reference(lengths, blocking, shortcut)
    bad = [what for what, ours, ref, tol in rows if abs(ours - ref) > tol]
    assert bad == ["first episode below 20 steps, n = 50", "blocking maze, Dyna-Q+, cumulative reward at the end"]


def test_figure_8_3_planning_spreads_the_policy():
    # Sutton & Barto Figure 8.3: halfway through the second episode, without planning only the
    # state next to the goal has learned; with n = 50 a large part of the maze has a policy.
    policies = dyna_figures.greedy_policies_mid_second_episode((0, 50), seed=0)
    known = {n: np.flatnonzero(q.max(axis=1) != 0) for n, q in policies.items()}
    assert list(known[0]) == [1 * 9 + 8] and np.argmax(policies[0][17]) == UP
    assert len(known[50]) >= 10
