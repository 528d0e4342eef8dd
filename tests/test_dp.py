"""Dynamic programming (solutions.dp) against Sutton & Barto's published numbers and its theory.

Book numbers are printed with one decimal; they are compared within half a unit of that
decimal (0.05), inclusive, since the book prints -1.75 (Fig 4.1, k = 2) as -1.7.
"""
import tracemalloc

import gymnasium as gym
import numpy as np
import pytest

import rlcourse  # noqa: F401
from rlcourse.envs.gridworld import GridWorld4x4Env, GridWorld5x5Env
from rlcourse.envs.tabular import FiniteMDP, from_toy_text, random_sparse_mdp
from solutions import dp

PRINTED = 0.05 + 1e-9

# Sutton & Barto (2nd ed.) Fig 4.1, left column: v_k of the random policy, 4x4 gridworld.
FIG_4_1 = {
    1: [[0.0, -1.0, -1.0, -1.0], [-1.0, -1.0, -1.0, -1.0], [-1.0, -1.0, -1.0, -1.0], [-1.0, -1.0, -1.0, 0.0]],
    2: [[0.0, -1.7, -2.0, -2.0], [-1.7, -2.0, -2.0, -2.0], [-2.0, -2.0, -2.0, -1.7], [-2.0, -2.0, -1.7, 0.0]],
    3: [[0.0, -2.4, -2.9, -3.0], [-2.4, -2.9, -3.0, -2.9], [-2.9, -3.0, -2.9, -2.4], [-3.0, -2.9, -2.4, 0.0]],
    10: [[0.0, -6.1, -8.4, -9.0], [-6.1, -7.7, -8.4, -8.4], [-8.4, -8.4, -7.7, -6.1], [-9.0, -8.4, -6.1, 0.0]],
}
FIG_4_1_LIMIT = [[0.0, -14.0, -20.0, -22.0], [-14.0, -18.0, -20.0, -20.0],
                 [-20.0, -20.0, -18.0, -14.0], [-22.0, -20.0, -14.0, 0.0]]
# Fig 3.2 (right): v_pi of the random policy, 5x5 gridworld, gamma = 0.9.
FIG_3_2 = [[3.3, 8.8, 4.4, 5.3, 1.5], [1.5, 3.0, 2.3, 1.9, 0.5], [0.1, 0.7, 0.7, 0.4, -0.4],
           [-1.0, -0.4, -0.4, -0.6, -1.2], [-1.9, -1.3, -1.2, -1.4, -2.0]]
# Fig 3.5 (middle): v*, 5x5 gridworld, gamma = 0.9.
FIG_3_5 = [[22.0, 24.4, 22.0, 19.4, 17.5], [19.8, 22.0, 19.8, 17.8, 16.0], [17.8, 19.8, 17.8, 16.0, 14.4],
           [16.0, 17.8, 16.0, 14.4, 13.0], [14.4, 16.0, 14.4, 13.0, 11.7]]


@pytest.fixture(scope="module")
def grid4():
    return GridWorld4x4Env().mdp()


@pytest.fixture(scope="module")
def grid5():
    return GridWorld5x5Env().mdp()


def _random_mdp(seed, n_states=12, n_actions=3, gamma=0.9, n_terminal=0):
    rng = np.random.default_rng(seed)
    P = rng.dirichlet(np.full(n_states, 0.3), size=(n_states, n_actions))
    terminal = np.zeros(n_states, dtype=bool)
    terminal[rng.choice(n_states, n_terminal, replace=False)] = True
    return FiniteMDP(P, rng.normal(size=(n_states, n_actions)), terminal, gamma)


# --- The book's numbers ----------------------------------------------------------------------

@pytest.mark.parametrize("k", sorted(FIG_4_1))
def test_fig_4_1_values_after_k_sweeps(grid4, k):
    v = dp.evaluation_snapshots(grid4, dp.uniform_policy(grid4), [k])[0]
    np.testing.assert_allclose(v.reshape(4, 4), FIG_4_1[k], rtol=0, atol=PRINTED)


def test_fig_4_1_limit(grid4):
    pi = dp.uniform_policy(grid4)
    v, _ = dp.policy_evaluation(grid4, pi, theta=1e-10)
    np.testing.assert_allclose(v.reshape(4, 4), FIG_4_1_LIMIT, rtol=0, atol=PRINTED)
    np.testing.assert_allclose(v, dp.exact_policy_value(grid4, pi), rtol=0, atol=1e-7)


def test_fig_4_1_greedy_policy_is_optimal_from_k_3(grid4):
    # Sutton & Barto on Fig 4.1: the greedy policies from the third iteration on are optimal;
    # the one after the first is not (it ties moves away from the goal).
    v_star, _, _ = dp.value_iteration(grid4, theta=1e-12)
    optimal = dp.greedy_actions(dp.q_from_v(grid4, v_star))
    live = ~grid4.terminal
    pi = dp.uniform_policy(grid4)
    for k, snapshot in zip([1, 3, 10], dp.evaluation_snapshots(grid4, pi, [1, 3, 10])):
        greedy = dp.greedy_actions(dp.q_from_v(grid4, snapshot))
        assert np.all(optimal[greedy & live[:, None]]) == (k >= 3), k
    v_pi = dp.exact_policy_value(grid4, pi)
    assert np.all(optimal[dp.greedy_actions(dp.q_from_v(grid4, v_pi)) & live[:, None]])


def test_fig_3_2(grid5):
    v, _ = dp.policy_evaluation(grid5, dp.uniform_policy(grid5), theta=1e-10)
    np.testing.assert_allclose(v.reshape(5, 5), FIG_3_2, rtol=0, atol=PRINTED)


def test_fig_3_5_value_iteration(grid5):
    v, pi, _ = dp.value_iteration(grid5, theta=1e-10)
    np.testing.assert_allclose(v.reshape(5, 5), FIG_3_5, rtol=0, atol=PRINTED)
    mask = dp.greedy_actions(dp.q_from_v(grid5, v))
    assert mask[GridWorld5x5Env.A].all() and mask[GridWorld5x5Env.B].all()  # every action jumps


def test_fig_3_5_policy_iteration(grid5):
    _, v, n_iterations, _ = dp.policy_iteration(grid5)
    np.testing.assert_allclose(v.reshape(5, 5), FIG_3_5, rtol=0, atol=PRINTED)
    assert n_iterations < 10


# --- Evaluation ------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(3))
def test_iterative_evaluation_converges_to_the_linear_solution(seed):
    mdp = _random_mdp(seed, n_terminal=2)
    pi = np.random.default_rng(seed).dirichlet(np.ones(3), size=12)
    exact = dp.exact_policy_value(mdp, pi)
    for evaluate in (dp.policy_evaluation, dp.policy_evaluation_in_place):
        v, _ = evaluate(mdp, pi, theta=1e-12)
        np.testing.assert_allclose(v, exact, rtol=0, atol=1e-9)


def test_backup_ignores_terminal_values_and_outgoing_transitions():
    # CliffWalking's table defines moves out of its terminal goal (state 47).
    cliff = from_toy_text(gym.make("CliffWalking-v1"), gamma=0.9)
    pi = dp.uniform_policy(cliff)
    v = np.random.default_rng(0).normal(size=48)
    changed = v.copy()
    changed[47] = 1e6
    backup = dp.bellman_expectation_backup(cliff, pi, v)
    np.testing.assert_array_equal(backup, dp.bellman_expectation_backup(cliff, pi, changed))
    assert backup[47] == 0.0
    np.testing.assert_array_equal(dp.q_from_v(cliff, changed)[47], 0.0)


def test_stopping_rule_is_absolute_and_fires_at_the_first_small_change(grid4):
    pi = dp.uniform_policy(grid4)
    theta = 1e-3
    v, n = dp.policy_evaluation(grid4, pi, theta=theta)
    previous, before = (dp.evaluation_snapshots(grid4, pi, [n - 1, n - 2]))
    assert np.max(np.abs(v - previous)) < theta <= np.max(np.abs(previous - before))
    # The relative change max |dv| / |v| is undefined at the terminal states (0 / 0): a relative
    # rule would never fire here.
    assert dp.policy_evaluation(grid4, pi, theta=0.0, max_sweeps=7)[1] == 7


def test_in_place_needs_fewer_sweeps(grid4):
    pi = dp.uniform_policy(grid4)
    assert (dp.policy_evaluation_in_place(grid4, pi, theta=1e-6)[1]
            < dp.policy_evaluation(grid4, pi, theta=1e-6)[1])


def test_evaluation_does_not_change_its_inputs(grid4):
    pi = dp.uniform_policy(grid4)
    v0 = np.full(16, -3.0)
    for evaluate in (dp.policy_evaluation, dp.policy_evaluation_in_place):
        evaluate(grid4, pi, v0=v0, max_sweeps=3)
        np.testing.assert_array_equal(v0, -3.0)


def test_exact_value_rejects_a_policy_that_never_ends(grid4):
    always_up = np.zeros((16, 4))
    always_up[:, 0] = 1.0  # from the top row this bumps into the edge forever
    with pytest.raises(ValueError, match="never end"):
        dp.exact_policy_value(grid4, always_up)


# --- Improvement and control -----------------------------------------------------------------

def test_greedy_policy_breaks_ties_to_the_lowest_index():
    q = np.array([[1.0, 3.0, 3.0], [0.0, 0.0, 0.0], [2.0, 2.0 - 1e-9, 0.0], [5.0, -1.0, 5.0 + 1e-9]])
    np.testing.assert_array_equal(dp.greedy_policy(q).argmax(axis=1), [1, 0, 0, 0])
    np.testing.assert_array_equal(dp.greedy_actions(q).sum(axis=1), [2, 3, 2, 2])


MDPS = {
    "grid4": lambda: GridWorld4x4Env().mdp(),
    "grid5": lambda: GridWorld5x5Env().mdp(),
    "lake_slippery_0.99": lambda: from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=0.99),
    "cliff": lambda: from_toy_text(gym.make("CliffWalking-v1"), gamma=0.95),
    "taxi": lambda: from_toy_text(gym.make("Taxi-v4"), gamma=0.9),
    "random": lambda: _random_mdp(4, n_states=30, n_terminal=3),
}


@pytest.mark.parametrize("name", MDPS)
def test_policy_and_value_iteration_agree(name):
    mdp = MDPS[name]()
    pi_policy, v_policy, _, _ = dp.policy_iteration(mdp, theta=1e-12)
    v_value, pi_value, _ = dp.value_iteration(mdp, theta=1e-12)
    np.testing.assert_allclose(v_policy, v_value, rtol=0, atol=1e-6)
    optimal = dp.greedy_actions(dp.q_from_v(mdp, v_value)) | mdp.terminal[:, None]
    for pi in (pi_policy, pi_value):
        assert np.all(optimal[pi > 0])
        # the greedy policy's own value is v*
        np.testing.assert_allclose(dp.exact_policy_value(mdp, pi), v_value, rtol=0, atol=1e-5)


@pytest.mark.parametrize("name", MDPS)
def test_value_iteration_solves_the_bellman_optimality_equation(name):
    mdp = MDPS[name]()
    v, _, _ = dp.value_iteration(mdp, theta=1e-12)
    residual = dp.q_from_v(mdp, v).max(axis=1) - v
    assert np.max(np.abs(residual)) < 1e-10


def test_policy_iteration_stops_on_ties_without_cycling(grid4):
    # Many actions tie under v* in the 4x4 gridworld: improvement must still stop.
    _, _, n_iterations, _ = dp.policy_iteration(grid4)
    assert n_iterations <= 4


# --- Contraction -----------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(5))
def test_bellman_operators_are_gamma_contractions(seed):
    rng = np.random.default_rng(seed)
    mdp = _random_mdp(seed, gamma=[0.5, 0.9, 0.99, 0.3, 0.7][seed])
    pi = rng.dirichlet(np.ones(3), size=12)
    for _ in range(20):
        u, w = rng.normal(scale=10, size=(2, 12))
        assert dp.contraction_ratio(mdp, u, w, pi=pi) <= mdp.gamma + 1e-12
        assert dp.contraction_ratio(mdp, u, w, optimal=True) <= mdp.gamma + 1e-12


@pytest.mark.parametrize("gamma", [0.5, 0.8, 0.9, 0.99])
def test_value_iteration_error_within_the_gamma_k_bound(gamma):
    mdp = GridWorld5x5Env().mdp(gamma=gamma)
    v_star, _, _ = dp.value_iteration(mdp, theta=1e-13, max_sweeps=100_000)
    errors = dp.value_iteration_errors(mdp, v_star, 60)
    bound = gamma ** np.arange(61) * errors[0]
    assert np.all(errors <= bound + 1e-9)


# --- The sparse layout -----------------------------------------------------------------------

def test_sparse_and_dense_value_iteration_agree():
    sparse = random_sparse_mdp(200, 4, 6, 0.9, np.random.default_rng(3))
    dense = FiniteMDP(sparse.P.todense(), sparse.R, sparse.terminal, sparse.gamma)
    v_sparse, pi_sparse, n_sparse = dp.value_iteration(sparse, theta=1e-10)
    v_dense, pi_dense, n_dense = dp.value_iteration(dense, theta=1e-10)
    np.testing.assert_allclose(v_sparse, v_dense, rtol=0, atol=1e-9)
    assert n_sparse == n_dense
    np.testing.assert_allclose(dp.policy_evaluation(sparse, pi_sparse, theta=1e-10)[0],
                               dp.policy_evaluation(dense, pi_sparse, theta=1e-10)[0], atol=1e-9)


def test_sparse_path_does_not_allocate_s_by_a_by_s():
    n_states, n_actions, n_successors = 4000, 5, 8
    mdp = random_sparse_mdp(n_states, n_actions, n_successors, 0.9, np.random.default_rng(0))
    dense_bytes = n_states * n_actions * n_states * 8  # 640 MB
    tracemalloc.start()
    dp.value_iteration(mdp, theta=1e-6)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # A sweep's temporaries are a gather of v and a few (S, A) arrays: about 1.3 MB each here.
    layout_bytes = n_states * n_actions * n_successors * 8
    assert peak < 4 * layout_bytes < dense_bytes / 100, f"peak {peak / 1e6:.1f} MB"


def test_policy_iteration_warm_starts_each_evaluation():
    # Sutton & Barto section 4.3: each evaluation starts from the previous policy's values. On
    # slippery FrozenLake (gamma 0.99, theta 1e-8, the page's comparison) that saves sweeps
    # over evaluating every policy from 0, and value iteration still needs fewer sweeps.
    lake = from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=0.99)
    pi_final, v_final, n_iterations, n_sweeps = dp.policy_iteration(lake, theta=1e-8)
    pi, v, warm, cold = np.full((lake.n_states, lake.n_actions), 0.25), None, 0, 0
    for _ in range(n_iterations):
        v, sweeps = dp.policy_evaluation(lake, pi, 1e-8, v0=v)
        warm += sweeps
        cold += dp.policy_evaluation(lake, pi, 1e-8)[1]
        pi = dp.greedy_policy(dp.q_from_v(lake, v))
    assert n_sweeps == warm < cold
    # book/ch03_dp.md counts one sweep more per improvement and states both totals.
    assert (warm + n_iterations, cold + n_iterations) == (779, 885)
    assert dp.value_iteration(lake, theta=1e-8)[2] < n_sweeps
    np.testing.assert_allclose(v_final, dp.value_iteration(lake, theta=1e-12)[0], rtol=0, atol=1e-5)
