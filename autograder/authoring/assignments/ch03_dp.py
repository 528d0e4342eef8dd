"""Chapter 3 exercises: Bellman backups, policy evaluation, policy and value iteration."""
import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from rlcourse.envs.tabular import FiniteMDP, from_toy_text
from solutions import dp


def _gridworld():
    return gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()


def _gridworld5():
    return gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()


def _cliff():
    return from_toy_text(gym.make("CliffWalking-v1"), gamma=0.9)


def _frozen_lake():
    return from_toy_text(gym.make("FrozenLake-v1", is_slippery=False), gamma=0.9)


def _slippery_lake():
    return from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=0.99)


# Whole-number values for the backup: its result must still be a float array.
INTEGER_VALUES = [3, -1, 2, 0, 1]


def _random_case():
    """A small stochastic MDP, a random policy and random values."""
    rng = np.random.default_rng(30)
    P = rng.dirichlet(np.ones(5), size=(5, 3))
    R = rng.normal(size=(5, 3)).round(2)
    pi = rng.dirichlet(np.ones(3), size=5)
    v = rng.normal(size=5).round(2)
    mdp = FiniteMDP(P, R, np.zeros(5, dtype=bool), 0.8)
    return {"P": P, "R": R, "pi": pi, "v": v,
            "backup": dp.bellman_expectation_backup(mdp, pi, v), "q": dp.q_from_v(mdp, v),
            "integer_values": INTEGER_VALUES,
            "backup_int": dp.bellman_expectation_backup(mdp, pi, np.array(INTEGER_VALUES))}


def _cliff_case():
    """CliffWalking's table defines moves out of its terminal goal: they must not count."""
    mdp = _cliff()
    v = np.random.default_rng(31).normal(size=mdp.n_states).round(2)
    return {"v": v, "backup": dp.bellman_expectation_backup(mdp, dp.uniform_policy(mdp), v),
            "q": dp.q_from_v(mdp, v)}


SWEEPS = (1, 2, 3, 4, 7, 10)


def _sweeps():
    mdp = _gridworld()
    return {"snapshots": dp.evaluation_snapshots(mdp, dp.uniform_policy(mdp), SWEEPS),
            "sweeps": list(SWEEPS)}


def _converged():
    grid, grid5 = _gridworld(), _gridworld5()
    pi = dp.uniform_policy(grid)
    pi5 = dp.uniform_policy(grid5)
    return {"v_random": dp.exact_policy_value(grid, pi),
            "v_random5": dp.exact_policy_value(grid5, pi5),
            "n_sweeps": dp.policy_evaluation(grid, pi, theta=1e-3)[1],
            "n_in_place": dp.policy_evaluation_in_place(grid, pi, theta=1e-3)[1],
            "n_sweeps5": dp.policy_evaluation(grid5, pi5, theta=1e-3)[1]}


def _in_place_sweep():
    mdp, grid5 = _gridworld(), _gridworld5()
    return {"v1": dp.policy_evaluation_in_place(mdp, dp.uniform_policy(mdp), max_sweeps=1)[0],
            "v2_grid5": dp.policy_evaluation_in_place(grid5, dp.uniform_policy(grid5), max_sweeps=2)[0]}


def _exact_cases():
    """Runs that reach their limits: theta = 0 on deterministic FrozenLake (gamma 0.9), whose
    values under its optimal policy are exact after 7 sweeps, so that every later sweep changes
    nothing (only a cap can stop them); evaluation from given initial values v0 (for in-place
    evaluation not 0 in the terminal states); value iteration with a small cap."""
    lake, grid, grid5 = _frozen_lake(), _gridworld(), _gridworld5()
    lake_policy = dp.value_iteration(lake, theta=1e-12)[1]
    v0 = np.random.default_rng(33).normal(size=grid.n_states).round(2)  # terminal states too
    pi = dp.uniform_policy(grid)
    cases = {"lake_policy": lake_policy, "v0": v0,
             "pe_exact": dp.policy_evaluation(lake, lake_policy, theta=0.0, max_sweeps=12),
             "ip_exact": dp.policy_evaluation_in_place(lake, lake_policy, theta=0.0, max_sweeps=12),
             "vi_exact": dp.value_iteration(lake, theta=0.0, max_sweeps=12)[::2],
             "vi_capped": dp.value_iteration(grid5, theta=1e-8, max_sweeps=3)[::2],
             "v0_live": np.where(grid.terminal, 0.0, v0),
             "pe_v0": dp.policy_evaluation(grid, pi, theta=0.0, max_sweeps=2, v0=np.where(grid.terminal, 0.0, v0))[0],
             "ip_v0": dp.policy_evaluation_in_place(grid, pi, max_sweeps=1, v0=v0)[0]}
    return cases


def _greedy_cases():
    rng = np.random.default_rng(32)
    q = rng.integers(-2, 3, size=(40, 4)).astype(float)  # small integers: many exact ties
    q[::3] += rng.uniform(-1e-9, 1e-9, size=q[::3].shape)  # and some near-ties
    # One best action per state; in every other state the runner-up is 1e-5 below it, which
    # is more than atol = 1e-6, so it is not tied.
    distinct = rng.normal(size=(30, 4)).round(3)
    best = distinct.argmax(axis=1)
    runner_up = np.argsort(distinct, axis=1)[:, -2]
    rows = np.arange(0, 30, 2)
    distinct[rows, runner_up[rows]] = distinct[rows, best[rows]] - 1e-5
    return {"q": q, "mask_ties": dp.greedy_actions(q), "mask_exact": dp.greedy_actions(q, atol=0.0),
            "q_distinct": distinct, "policy_distinct": dp.greedy_policy(distinct)}


def _optimal():
    """v* and the greedy actions of q* for the three MDPs the control tests use."""
    cases = {}
    for name, mdp in (("grid5", _gridworld5()), ("grid4", _gridworld()), ("lake", _frozen_lake())):
        v_star = dp.value_iteration(mdp, theta=1e-12)[0]
        cases[f"v_{name}"] = v_star
        cases[f"mask_{name}"] = dp.greedy_actions(dp.q_from_v(mdp, v_star)) | mdp.terminal[:, None]
    return cases


def _vi_sweeps():
    return {"n_grid4": dp.value_iteration(_gridworld(), theta=1e-8)[2],
            "n_grid5": dp.value_iteration(_gridworld5(), theta=1e-8)[2]}


def _contraction():
    """The experiment's numbers: the largest contraction ratio on the pairs the test draws."""
    grid5, grid, lake = _gridworld5(), _gridworld(), _slippery_lake()
    ratio = dp.largest_contraction_ratio
    us, ws = np.random.default_rng(34).normal(size=(2, 50, grid5.n_states))
    u = np.random.default_rng(35).normal(size=(1, grid.n_states))
    pi_random = np.random.default_rng(36).dirichlet(np.ones(grid5.n_actions), size=grid5.n_states)
    us4, ws4 = np.random.default_rng(37).normal(size=(2, 30, grid.n_states))
    ul, wl = np.random.default_rng(38).normal(size=(2, 20, lake.n_states))
    pi5, pi4, pi_lake = dp.uniform_policy(grid5), dp.uniform_policy(grid), dp.uniform_policy(lake)
    cases = {"random5": ratio(grid5, us, ws, pi=pi5, sweeps=3),
             "shift4_10": ratio(grid, u, u + 1.0, pi=pi4, sweeps=10),
             "optimal5_1": ratio(grid5, us, ws), "optimal5_4": ratio(grid5, us, ws, sweeps=4),
             "other_policy5": ratio(grid5, us[:10], ws[:10], pi=pi_random, sweeps=2),
             "random4": ratio(grid, us4, ws4, pi=pi4), "optimal4_5": ratio(grid, us4, ws4, sweeps=5),
             "terminal4": ratio(grid, us4, ws4 + 10.0 * grid.terminal, pi=pi4, sweeps=2),
             "shift4_optimal_5": ratio(grid, u, u + 1.0, sweeps=5),
             "lake_random": ratio(lake, ul, wl, pi=pi_lake, sweeps=3)}
    cases["random5_shown"], cases["shift4_10_shown"] = round(cases["random5"], 4), round(cases["shift4_10"], 4)
    return cases


def _greedy_check(policy: str, name: str, described: str, deterministic: bool = False) -> str:
    """A check that ``policy`` (an expression) puts all its probability on the greedy actions
    ``$mask_<name>``, whatever the tie-breaking; ``described`` names it in the failure message."""
    option = ", deterministic=True" if deterministic else ""
    return f'        check_policy_on({policy}, $mask_{name}, "{described}"{option})\n'


def _control_hidden(function: str, unpack: str) -> str:
    """Hidden-test source for policy or value iteration: v* and a policy on the greedy actions
    of q* (any tie-breaking, and, as in the visible part, any split among tied actions) on the
    5x5 gridworld of the visible part (its ``v`` and ``pi``), the 4x4 gridworld and the
    deterministic FrozenLake.

    ``unpack`` is the assignment target of the call, naming the results ``v`` and ``pi``.
    """
    source = f"""
        check_close(v, $v_grid5, "v* of the 5x5 gridworld from {function}, every state", atol=1e-6)
""" + _greedy_check("pi", "grid5", f"the policy of {function} on the 5x5 gridworld")
    for name, make, described in (
            ("grid4", 'gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()', "the 4x4 gridworld"),
            ("lake", 'from_toy_text(gym.make("FrozenLake-v1", is_slippery=False), gamma=0.9)',
             "FrozenLake 4x4 (not slippery, gamma 0.9)")):
        source += f"""
        {unpack} = {function}({make})
        check_close(v, $v_{name}, "v* of {described} from {function}, every state", atol=1e-6)
""" + _greedy_check("pi", name, f"the policy of {function} on {described}")
    return source


ASSIGNMENT = Assignment("ch03_dp", [
    introduction("Chapter 3 exercises: dynamic programming", r"""
        A finite MDP is a `FiniteMDP` with four fields: `P` of shape `(S, A, S)` with
        `P[s, a, s2]` $= P(s' \mid s, a)$, `R` of shape `(S, A)` with `R[s, a]` $= R(s, a)$,
        a boolean `terminal` of shape `(S,)` and `gamma`. `mdp.P @ v` is the array of
        $\sum_{s'} P(s' \mid s, a)\, v(s')$, shape `(S, A)`. A policy is an array `pi` of shape
        `(S, A)` with `pi[s, a]` $= \pi(a \mid s)$. **A terminal state is worth 0**: ignore
        `v[s]` of a terminal successor, and give terminal states the value 0. Use numpy on
        whole arrays: no Python loop over states, except in the in-place evaluation. Values `v`,
        `q` and policies are numpy arrays (the tests never pass lists).
    """),
    Code("""
        import numpy as np
        import gymnasium as gym

        import rlcourse  # registers "rlcourse/GridWorld4x4-v0" (Example 4.1) and "rlcourse/GridWorld5x5-v0" (Example 3.5)
        from rlcourse.checks import as_array, check_close, check_equal, check_policy_on
        from rlcourse.envs.tabular import FiniteMDP, from_toy_text

        # A two-state example for the first tests: state 0 stays (action 0) or moves to 1 (action 1);
        # from state 1, action 0 moves to 0 and action 1 goes to 0 or 1 with probability 1/2 each.
        tiny = FiniteMDP(P=[[[1, 0], [0, 1]], [[1, 0], [0.5, 0.5]]], R=[[1, 3], [2, -1]],
                         terminal=[False, False], gamma=0.5)
        # Three states, one action: 0 -> 1 (reward 0), 1 -> 2 (reward -1), and the terminal state 2,
        # whose table (as in some gymnasium environments) still defines a move 2 -> 0 paying 5.
        ending = FiniteMDP(P=[[[0, 1, 0]], [[0, 0, 1]], [[1, 0, 0]]], R=[[0], [-1], [5]],
                           terminal=[False, False, True], gamma=0.9)
    """, "setup"),
    Markdown(r"""
        ## 1. The Bellman expectation backup

        $$v_{k+1}(s) = \sum_{a} \pi(a \mid s) \Big(R(s, a) + \gamma \sum_{s'} P(s' \mid s, a)\, v_k(s')\Big)$$

        for every state at once. The uniform random policy is given:
    """),
    Given((dp.uniform_policy,), "given_policy"),
    Exercise(dp.bellman_expectation_backup),
    Test("backup_values", 2, visible="""
        # q(0, .) = (1 + 0.5 * 2, 3 + 0.5 * 4) = (2, 5) and q(1, .) = (2 + 0.5 * 2, -1 + 0.5 * 3) = (3, 0.5);
        # with pi(.|0) = (0.25, 0.75) and pi(.|1) = (1, 0): v_new = (0.25 * 2 + 0.75 * 5, 3) = (4.25, 3).
        # (Integer values in, float values out.)
        pi = np.array([[0.25, 0.75], [1.0, 0.0]])
        check_close(bellman_expectation_backup(tiny, pi, np.array([2, 4])), [4.25, 3.0],
                    "bellman_expectation_backup(tiny, pi, v=[2, 4])")
    """, hidden="""
        mdp = FiniteMDP($P, $R, np.zeros(5, dtype=bool), 0.8)
        check_close(bellman_expectation_backup(mdp, $pi, $v), $backup,
                    "bellman_expectation_backup on a random 5-state MDP, gamma=0.8")
        check_close(bellman_expectation_backup(mdp, $pi, np.array($integer_values)), $backup_int,
                    "bellman_expectation_backup on a random 5-state MDP, integer values v"
                    " (the result must be floats)")
    """, expected=_random_case),
    Test("backup_terminal", 1, visible="""
        # v = (1, 2, 100): 0 -> 1 gives 0 + 0.9 * 2 = 1.8; 1 -> 2 gives -1 + 0.9 * 0 = -1 (a terminal
        # successor is worth 0, whatever v[2] says); the terminal state itself gets 0.
        check_close(bellman_expectation_backup(ending, np.ones((3, 1)), np.array([1.0, 2.0, 100.0])),
                    [1.8, -1.0, 0.0], "bellman_expectation_backup(ending, pi, v=[1, 2, 100])")
    """, hidden="""
        cliff = from_toy_text(gym.make("CliffWalking-v1"), gamma=0.9)
        check_close(bellman_expectation_backup(cliff, uniform_policy(cliff), $v), $backup,
                    "bellman_expectation_backup on CliffWalking (its goal is terminal), random v")
    """, expected=_cliff_case),
    Markdown(r"""
        ## 2. Iterative policy evaluation

        Apply the backup again and again, $v_0 \to v_1 \to \dots \to v_\pi$, each sweep computed
        from the previous sweep's values only (two arrays). Stop after the first sweep whose
        largest change $\max_s |v_k(s) - v_{k-1}(s)|$ is below `theta`: an **absolute**
        tolerance. Sutton & Barto's Fig 4.1 shows $v_k$ of the random policy on the 4x4
        gridworld (every move costs 1, the shaded corners 0 and 15 are terminal, $\gamma = 1$).
    """),
    Exercise(dp.policy_evaluation),
    Test("evaluation_sweeps", 2, visible="""
        # Sutton & Barto Fig 4.1, left column, printed to one decimal. The exact v_2(1) = -1.75 is
        # printed -1.7, exactly 0.05 away, so we allow 0.06: no rounding of a correct answer fails.
        grid = gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()
        pi = uniform_policy(grid)
        for k, row in ((1, [0.0, -1.0, -1.0, -1.0]), (2, [0.0, -1.7, -2.0, -2.0]),
                       (3, [0.0, -2.4, -2.9, -3.0]), (10, [0.0, -6.1, -8.4, -9.0])):
            v, n_sweeps = policy_evaluation(grid, pi, theta=0.0, max_sweeps=k)
            check_equal(n_sweeps, k, f"sweeps run by policy_evaluation(grid, pi, theta=0, max_sweeps={k})")
            check_close(np.asarray(v)[:4], row, f"top row of v_{k} (Fig 4.1)", atol=0.06, rtol=0)
    """, hidden="""
        runs = [policy_evaluation(grid, pi, theta=0.0, max_sweeps=k) for k in $sweeps]
        check_equal([n_sweeps for _, n_sweeps in runs], $sweeps,
                    "sweeps run by policy_evaluation(grid, pi, theta=0, max_sweeps=k) for six caps k "
                    "(theta = 0 never stops early)")
        check_close([v for v, _ in runs], $snapshots,
                    "v_k of the random policy on the 4x4 gridworld, every state, for the same six caps k "
                    "(each sweep computed from the previous sweep's values only)")
        # From given initial values v0 (0 in the terminal states).
        check_close(policy_evaluation(grid, pi, theta=0.0, max_sweeps=2, v0=np.array($v0_live))[0], $pe_v0,
                    "v_2 of the random policy on the 4x4 gridworld from random initial values v0")
        # theta = 0 where the values become exact after a few sweeps: no change is below 0, so
        # only max_sweeps stops it.
        lake = from_toy_text(gym.make("FrozenLake-v1", is_slippery=False), gamma=0.9)
        v_lake, n_lake = policy_evaluation(lake, np.array($lake_policy), theta=0.0, max_sweeps=12)
        check_equal(n_lake, $pe_exact[1], "sweeps of policy_evaluation(lake, optimal pi, theta=0, max_sweeps=12) "
                    "on deterministic FrozenLake, whose values stop changing after a few sweeps")
    """, expected=lambda: {**_sweeps(), **_exact_cases()}),
    Test("evaluation_converges", 2, visible="""
        # Fig 4.1 at k = infinity: 0, -14, -20, -22 on the top row and -18 at state 5; Fig 3.2
        # (5x5 gridworld, gamma = 0.9): 3.3, 8.8, 4.4, 5.3, 1.5 on the top row. One decimal printed.
        grid = gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()
        v, _ = policy_evaluation(grid, uniform_policy(grid), theta=1e-10)
        check_close(np.asarray(v)[[0, 1, 2, 3, 5]], [0.0, -14.0, -20.0, -22.0, -18.0],
                    "v_pi of the random policy, 4x4 gridworld (Fig 4.1)", atol=0.05, rtol=0)
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        v5, _ = policy_evaluation(grid5, uniform_policy(grid5), theta=1e-10)
        check_close(np.asarray(v5)[:5], [3.3, 8.8, 4.4, 5.3, 1.5],
                    "top row of v_pi of the random policy, 5x5 gridworld (Fig 3.2)", atol=0.05, rtol=0)
        # With theta = 1e-3 the largest change first drops below 1e-3 at sweep $n_sweeps.
        _, n_sweeps = policy_evaluation(grid, uniform_policy(grid), theta=1e-3)
        check_equal(n_sweeps, $n_sweeps, "sweeps of policy_evaluation(grid, pi, theta=1e-3) "
                    "(stop on the first sweep with max_s |v_k(s) - v_{k-1}(s)| < theta)")
    """, hidden="""
        check_close(v, $v_random, "v_pi of the random policy, 4x4 gridworld, every state", atol=1e-6)
        check_close(v5, $v_random5, "v_pi of the random policy, 5x5 gridworld, every state", atol=1e-6)
        check_equal(n_sweeps, $n_sweeps, "sweeps of policy_evaluation(grid, pi, theta=1e-3) on the 4x4 gridworld "
                    "(stop on the first sweep with max_s |v_k(s) - v_{k-1}(s)| < theta)")
        check_equal(policy_evaluation(grid5, uniform_policy(grid5), theta=1e-3)[1], $n_sweeps5,
                    "sweeps of policy_evaluation(grid5, pi, theta=1e-3) on the 5x5 gridworld "
                    "(stop on the first sweep with max_s |v_k(s) - v_{k-1}(s)| < theta, an absolute tolerance)")
    """, expected=_converged),
    Markdown(r"""
        ## 3. In-place policy evaluation

        With a single array, a state's new value is used at once by the states backed up after
        it in the same sweep. Back the states up in order $0, 1, \dots, S-1$ (a Python loop over
        states is the point here). Same stopping rule as above.
    """),
    Exercise(dp.policy_evaluation_in_place),
    Test("in_place_sweep", 1, visible="""
        # One in-place sweep from v = 0 on the 4x4 gridworld: v(1) = -1 + (0 + 0 + 0 + 0) / 4 = -1,
        # then v(2) = -1 + (0 + 0 + 0 + v(1)) / 4 = -1.25, then v(3) = -1 + (0 + 0 + 0 + v(2)) / 4 = -1.3125.
        grid = gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()
        v, n_sweeps = policy_evaluation_in_place(grid, uniform_policy(grid), max_sweeps=1)
        check_close(np.asarray(v)[:4], [0.0, -1.0, -1.25, -1.3125], "top row after one in-place sweep")
    """, hidden="""
        check_close(v, $v1, "every state of the 4x4 gridworld after one in-place sweep")
        check_equal(n_sweeps, 1, "sweeps run by policy_evaluation_in_place(grid, pi, max_sweeps=1)")
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        check_close(policy_evaluation_in_place(grid5, uniform_policy(grid5), max_sweeps=2)[0], $v2_grid5,
                    "every state of the 5x5 gridworld after two in-place sweeps from v = 0 "
                    "(states backed up in order 0, 1, ..., 24, each using the values already updated)")
        check_close(policy_evaluation_in_place(grid, uniform_policy(grid), max_sweeps=1, v0=np.array($v0))[0],
                    $ip_v0, "the 4x4 gridworld after one in-place sweep from random initial values v0 "
                    "(not 0 in the terminal states, which are worth 0)")
    """, expected=lambda: {**_in_place_sweep(), **_exact_cases()}),
    Test("in_place_converges", 1, visible="""
        # In place reaches the same v_pi (Fig 4.1: 0, -14, -20, -22 on the top row) and, here, in
        # fewer sweeps than with two arrays: $n_in_place instead of $n_sweeps for theta = 1e-3.
        grid = gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()
        v, _ = policy_evaluation_in_place(grid, uniform_policy(grid), theta=1e-10)
        check_close(v, $v_random, "v_pi from in-place evaluation, theta=1e-10", atol=1e-6)
        _, n_sweeps = policy_evaluation_in_place(grid, uniform_policy(grid), theta=1e-3)
        check_equal(n_sweeps, $n_in_place, "sweeps of in-place evaluation, theta=1e-3")
    """, hidden="""
        check_close(v, $v_random, "v_pi from in-place evaluation on the 4x4 gridworld, theta=1e-10", atol=1e-6)
        check_equal(n_sweeps, $n_in_place, "sweeps of in-place evaluation on the 4x4 gridworld, theta=1e-3 "
                    "(stop on the first sweep whose largest change is below theta)")
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        check_close(policy_evaluation_in_place(grid5, uniform_policy(grid5), theta=1e-10)[0], $v_random5,
                    "v_pi from in-place evaluation on the 5x5 gridworld, theta=1e-10", atol=1e-6)
        # theta = 0 where the values become exact after a few sweeps: only max_sweeps stops it.
        lake = from_toy_text(gym.make("FrozenLake-v1", is_slippery=False), gamma=0.9)
        v_lake, n_lake = policy_evaluation_in_place(lake, np.array($lake_policy), theta=0.0, max_sweeps=12)
        check_equal(n_lake, $ip_exact[1], "sweeps of policy_evaluation_in_place(lake, optimal pi, theta=0, "
                    "max_sweeps=12) on deterministic FrozenLake, whose values stop changing after a few sweeps")
        check_close(v_lake, $ip_exact[0], "in-place v_pi of the optimal policy of deterministic FrozenLake")
    """, expected=lambda: {**_converged(), **_exact_cases()}),
    Markdown(r"""
        ## 4. Action values from state values

        $$q(s, a) = R(s, a) + \gamma \sum_{s'} P(s' \mid s, a)\, v(s'),$$

        with terminal successors worth 0 and the rows of terminal states 0.
    """),
    Exercise(dp.q_from_v),
    Test("q_values", 2, visible="""
        # The q of the backup test: q(0, .) = (2, 5), q(1, .) = (3, 0.5) for v = (2, 4).
        check_close(q_from_v(tiny, np.array([2.0, 4.0])), [[2.0, 5.0], [3.0, 0.5]], "q_from_v(tiny, v=[2, 4])")
    """, hidden="""
        mdp = FiniteMDP($P, $R, np.zeros(5, dtype=bool), 0.8)
        check_close(q_from_v(mdp, $v), $q, "q_from_v on a random stochastic 5-state MDP, gamma=0.8")
    """, expected=_random_case),
    Test("q_terminal", 1, visible="""
        # As in the backup: q(0) = 1.8, q(1) = -1 + 0.9 * 0, and the terminal state's row is 0.
        check_close(q_from_v(ending, np.array([1.0, 2.0, 100.0])), [[1.8], [-1.0], [0.0]],
                    "q_from_v(ending, v=[1, 2, 100])")
    """, hidden="""
        cliff = from_toy_text(gym.make("CliffWalking-v1"), gamma=0.9)
        check_close(q_from_v(cliff, $v), $q, "q_from_v on CliffWalking (its goal is terminal), random v")
    """, expected=_cliff_case),
    Markdown(r"""
        ## 5. Greedy policy improvement

        $\pi'(s) = \arg\max_a q(s, a)$. Several actions may tie; computed values carry rounding
        errors, so count as tied every action within `atol` of the best. `greedy_actions`
        returns all of them (Fig 4.1 draws every tied arrow); `greedy_policy` picks one per
        state and returns it as a deterministic policy of shape `(S, A)`.
    """),
    Exercise(dp.greedy_actions),
    Test("greedy_actions_ties", 1, visible="""
        q = np.array([[1.0, 3.0, 3.0], [2.0, 1.0, 0.0], [0.0, 1e-9, 0.0]])
        expected = np.array([[False, True, True], [True, False, False], [True, True, True]])
        check_equal(greedy_actions(q), expected.astype(int), "greedy_actions(q) (1e-9 is within atol=1e-6 of 0)")
    """, hidden="""
        check_equal(greedy_actions($q), $mask_ties.astype(int), "greedy_actions on 40 states with ties")
        check_equal(greedy_actions($q, atol=0.0), $mask_exact.astype(int),
                    "greedy_actions(q, atol=0) on 40 states: only exact ties count, and they do")
    """, expected=_greedy_cases),
    Exercise(dp.greedy_policy),
    Test("greedy_policy_one_hot", 2, visible="""
        q = np.array([[1.0, 3.0, 3.0], [2.0, 1.0, 0.0], [-5.0, -1.0, -2.0], [0.0, 0.0, 0.0]])
        policy = as_array(greedy_policy(q), "greedy_policy(q)", shape=(4, 3))
        assert np.all((policy == 0) | (policy == 1)) and np.all(policy.sum(axis=1) == 1), (
            f"greedy_policy(q) should put probability 1 on one action per state, got {policy.tolist()}")
        check_equal(policy[1:3].argmax(axis=1), [0, 1], "greedy actions of states 1 and 2")
        assert policy[0, 0] == 0, "state 0: action 0 is not greedy (q = 1 < 3)"
    """, hidden="""
        check_equal(greedy_policy($q_distinct), $policy_distinct,
                    "greedy_policy(q) on 30 states with one best action each (in half of them the "
                    "runner-up is 1e-5 below the best: more than atol=1e-6, so not tied)")
        policy = greedy_policy($q)
""" + _greedy_check("policy", "ties", "greedy_policy(q) on 40 states with ties", deterministic=True),
         expected=_greedy_cases),
    Markdown(r"""
        ## 6. Policy iteration

        Start from the uniform random policy; evaluate it (`policy_evaluation`), improve it
        greedily (`q_from_v`, `greedy_policy`), and repeat until improvement stops: when every
        action the policy takes is already greedy. Start each evaluation from the values of the
        previous policy (`v0=v`; from 0 the first time), as Sutton & Barto's algorithm does: the
        improved policy's values are close to them, so its evaluation needs fewer sweeps. (Stopping only when the policy is unchanged
        can cycle forever between equally good policies: Sutton & Barto, Exercise 4.4.)
    """),
    Exercise(dp.policy_iteration),
    Test("policy_iteration_optimal", 3, visible="""
        # Sutton & Barto Fig 3.5: the top row of v* on the 5x5 gridworld is 22.0, 24.4, 22.0, 19.4, 17.5.
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        pi, v, n_iterations, n_sweeps = policy_iteration(grid5)
        check_close(np.asarray(v)[:5], [22.0, 24.4, 22.0, 19.4, 17.5], "top row of v* from policy_iteration (Fig 3.5)",
                    atol=0.05, rtol=0)
""" + _greedy_check("pi", "grid5", "the policy of policy_iteration(grid5)"), hidden=_control_hidden(
        "policy_iteration", "pi, v, _, _") + """
        # The cap: max_iterations=2 stops after the second evaluation.
        check_equal(policy_iteration(grid5, max_iterations=2)[2], $pi_capped,
                    "evaluations run by policy_iteration(grid5, max_iterations=2)")
""", expected=lambda: {**_optimal(), "pi_capped": dp.policy_iteration(_gridworld5(), max_iterations=2)[2]}),
    Markdown(r"""
        ## 7. Value iteration

        $v_{k+1}(s) = \max_a \big(R(s, a) + \gamma \sum_{s'} P(s' \mid s, a)\, v_k(s')\big)$ from
        $v_0 = 0$, all states at once, with the same absolute stopping rule; then extract the
        greedy policy from the final values.
    """),
    Exercise(dp.value_iteration),
    Test("value_iteration_optimal", 2, visible="""
        # Fig 3.5 again: 22.0, 24.4, 22.0, 19.4, 17.5, and the optimal policy.
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        v, pi, n_sweeps = value_iteration(grid5)
        check_close(np.asarray(v)[:5], [22.0, 24.4, 22.0, 19.4, 17.5], "top row of v* from value_iteration (Fig 3.5)",
                    atol=0.05, rtol=0)
""" + _greedy_check("pi", "grid5", "the policy of value_iteration(grid5)"), hidden=_control_hidden(
        "value_iteration", "v, pi, _"), expected=_optimal),
    Test("value_iteration_stopping", 1, visible="""
        # theta = 1e-8: on the 4x4 gridworld the values stop changing after sweep $n_grid4.
        grid = gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()
        check_equal(value_iteration(grid, theta=1e-8)[2], $n_grid4, "sweeps of value_iteration(grid, theta=1e-8)")
    """, hidden="""
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        check_equal(value_iteration(grid5, theta=1e-8)[2], $n_grid5, "sweeps of value_iteration(grid5, theta=1e-8)")
        # The cap: max_sweeps=3 stops after sweep 3, with v_3.
        v3, _, n3 = value_iteration(grid5, theta=1e-8, max_sweeps=3)
        check_equal(n3, $vi_capped[1], "sweeps of value_iteration(grid5, theta=1e-8, max_sweeps=3)")
        check_close(v3, $vi_capped[0], "v_3 of value_iteration(grid5, max_sweeps=3)")
        # theta = 0 where the values become exact after a few sweeps: only max_sweeps stops it.
        lake = from_toy_text(gym.make("FrozenLake-v1", is_slippery=False), gamma=0.9)
        v_lake, _, n_lake = value_iteration(lake, theta=0.0, max_sweeps=12)
        check_equal(n_lake, $vi_exact[1], "sweeps of value_iteration(lake, theta=0, max_sweeps=12) on "
                    "deterministic FrozenLake, whose values stop changing after a few sweeps")
        check_close(v_lake, $vi_exact[0], "v* of deterministic FrozenLake after those sweeps")
    """, expected=lambda: {**_vi_sweeps(), **_exact_cases()}),
    Markdown(r"""
        ## 8. Experiment: how much one backup contracts

        The chapter page proves that both backups are $\gamma$-contractions in the $\infty$-norm,
        $\|T u - T w\|_\infty \le \gamma \|u - w\|_\infty$ for every pair of value functions
        $u, w$, so that $k$ sweeps bring any two at least $\gamma^k$ times closer: that is why
        policy evaluation and value iteration converge from any start, and why the page's error
        bound $\|v_k - v_*\|_\infty \le \gamma^k \|v_0 - v_*\|_\infty$ holds. Measure it instead
        of taking it on trust. For each pair $(u_i, w_i)$ apply the backup $k$ times to both (your
        `bellman_expectation_backup` for $T^\pi$; the largest entry of each row of your `q_from_v`
        for $T^*$) and return the largest ratio

        $$\max_i \frac{\|T^k u_i - T^k w_i\|_\infty}{\|u_i - w_i\|_\infty},$$

        both norms over the **non-terminal states only**: a terminal state is fixed at 0, so
        whatever $u$ and $w$ hold there is no part of the distance. A loop over the pairs is fine.

        The test runs your experiment and checks the numbers it shows. On the 5x5 gridworld
        ($\gamma = 0.9$) random pairs stay below $\gamma^k$, while a pair that differs by the same
        constant in every state, $w = u + c$, reaches $\gamma^k$ exactly: the bound cannot be
        improved. On the 4x4 gridworld ($\gamma = 1$) one sweep does not bring that pair any
        closer (ratio 1), yet ten sweeps do, because every episode ends: the contraction over
        several steps that the page mentions.
    """),
    Exercise(dp.largest_contraction_ratio),
    Test("contraction_measured", 2, visible="""
        # 5x5 gridworld (gamma = 0.9), random policy, k = 3 sweeps: over 50 random pairs the largest
        # ratio is $random5_shown, below gamma^3 = 0.729; the pair (u, u + 1) gives gamma^3 itself.
        grid5 = gym.make("rlcourse/GridWorld5x5-v0").unwrapped.mdp()
        us, ws = np.random.default_rng(34).normal(size=(2, 50, grid5.n_states))
        check_close(largest_contraction_ratio(grid5, us, ws, pi=uniform_policy(grid5), sweeps=3), $random5,
                    "largest_contraction_ratio(grid5, us, ws, pi=uniform_policy(grid5), sweeps=3), 50 random pairs")
        check_close(largest_contraction_ratio(grid5, us[:1], us[:1] + 1.0, pi=uniform_policy(grid5), sweeps=3),
                    0.9 ** 3, "ratio of the pair (u, u + 1) on grid5 after 3 sweeps (gamma^3)")
        # 4x4 gridworld (gamma = 1): one sweep leaves (u, u + 1) as far apart as before; ten sweeps
        # bring the pair to $shift4_10_shown of its distance.
        grid = gym.make("rlcourse/GridWorld4x4-v0").unwrapped.mdp()
        u = np.random.default_rng(35).normal(size=(1, grid.n_states))
        check_close(largest_contraction_ratio(grid, u, u + 1.0, pi=uniform_policy(grid), sweeps=1), 1.0,
                    "ratio of the pair (u, u + 1) on the 4x4 gridworld after one sweep")
        check_close(largest_contraction_ratio(grid, u, u + 1.0, pi=uniform_policy(grid), sweeps=10), $shift4_10,
                    "ratio of the pair (u, u + 1) on the 4x4 gridworld after ten sweeps")
    """, hidden="""
        # The optimality backup T^* (pi=None) on the same pairs.
        check_close(largest_contraction_ratio(grid5, us, ws), $optimal5_1,
                    "largest ratio of T^* (pi=None) on grid5 over 50 random pairs, one sweep (the default)")
        check_close(largest_contraction_ratio(grid5, us, ws, sweeps=4), $optimal5_4,
                    "largest ratio of T^* on grid5 over 50 random pairs, 4 sweeps")
        pi_random = np.random.default_rng(36).dirichlet(np.ones(grid5.n_actions), size=grid5.n_states)
        check_close(largest_contraction_ratio(grid5, us[:10], ws[:10], pi=pi_random, sweeps=2), $other_policy5,
                    "largest ratio of T^pi on grid5 for a random stochastic policy, 10 pairs, 2 sweeps")
        us4, ws4 = np.random.default_rng(37).normal(size=(2, 30, grid.n_states))
        check_close(largest_contraction_ratio(grid, us4, ws4, pi=uniform_policy(grid)), $random4,
                    "largest ratio of T^pi (random policy) on the 4x4 gridworld over 30 random pairs, one sweep")
        check_close(largest_contraction_ratio(grid, us4, ws4, sweeps=5), $optimal4_5,
                    "largest ratio of T^* on the 4x4 gridworld over 30 random pairs, 5 sweeps")
        check_close(largest_contraction_ratio(grid, u, u + 1.0, sweeps=5), $shift4_optimal_5,
                    "ratio of T^* for the pair (u, u + 1) on the 4x4 gridworld, 5 sweeps")
        # Pairs that differ most in the terminal states, which are no part of the distance.
        check_close(largest_contraction_ratio(grid, us4, ws4 + 10.0 * grid.terminal, pi=uniform_policy(grid), sweeps=2),
                    $terminal4, "largest ratio on the 4x4 gridworld for pairs that differ by 10 more in the "
                    "terminal states (both norms over the non-terminal states), 2 sweeps")
        lake = from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=0.99)
        ul, wl = np.random.default_rng(38).normal(size=(2, 20, lake.n_states))
        check_close(largest_contraction_ratio(lake, ul, wl, pi=uniform_policy(lake), sweeps=3), $lake_random,
                    "largest ratio of T^pi (random policy) on slippery FrozenLake (gamma 0.99, holes and goal "
                    "terminal), 20 pairs, 3 sweeps")
    """, expected=_contraction),
])
