"""The data of Sutton & Barto Figures 8.2, 8.4 and 8.5, vectorised across runs.

Every run has its own Q table and model, stacked into arrays of shape (n_runs, S, A); one real
step of all runs, and each of their planning updates, is a handful of numpy operations on those
arrays. The algorithm is exactly ``solutions.dyna.dyna_q`` with ``dyna_q_step`` or
``dyna_q_plus_step`` (the same model, the same sampling distributions, epsilon-greedy with
random tie-breaking), only the random numbers are drawn in another order. The n planning pairs
of a real step are drawn together before the n updates: the model does not change during
planning, so neither does the distribution they come from.

Also here: the certainty-equivalence experiment on slippery FrozenLake (chapter 3's value
iteration on maximum-likelihood models from more and more random transitions).
"""
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from rlcourse.envs import dyna_maze
from rlcourse.envs.tabular import from_toy_text
from solutions import dp
from solutions.dyna import certainty_equivalence, count_transitions, maximum_likelihood_model


@dataclass
class VectorRuns:
    """``lengths`` (n_runs, n_episodes) steps per episode, or ``rewards`` (n_runs, n_steps) the
    reward of every real step; the other is None."""

    lengths: np.ndarray | None = None
    rewards: np.ndarray | None = None


def _choice(mask, rng):
    """One uniformly drawn True index along the last axis of the bool array ``mask``."""
    keys = np.where(mask, rng.random(mask.shape), -1.0)
    return keys.argmax(axis=-1)


def run_dyna(maze: dyna_maze.MazeEnv, n_runs, n, alpha, gamma, epsilon, rng, n_episodes=None,
             n_steps=None, kappa=None):
    """``n_runs`` independent runs of Dyna-Q (or Dyna-Q+ with ``kappa``) in lockstep.

    Args:
        maze: a maze environment (only its layouts, start, goal and ``switch_step`` are used; a
            changing maze switches after ``switch_step`` real steps of each run).
        n_runs, n: runs, and planning updates per real step.
        alpha, gamma, epsilon: as in ``dyna_q``.
        rng: numpy Generator.
        n_episodes: run until every run has finished this many episodes (their lengths are
            returned), or n_steps: run every run for this many steps (their rewards are returned).
        kappa: None for Dyna-Q, the bonus weight for Dyna-Q+.

    Returns:
        VectorRuns.
    """
    if (n_episodes is None) == (n_steps is None):
        raise ValueError("give exactly one of n_episodes and n_steps")
    tables = maze._tables
    switch = maze.switch_step if len(tables) > 1 else None
    n_states, n_actions = tables[0][0].shape
    runs = np.arange(n_runs)
    q = np.zeros((n_runs, n_states, n_actions))
    model_reward = np.zeros((n_runs, n_states, n_actions))
    model_next = np.broadcast_to(np.arange(n_states)[None, :, None], q.shape).copy()
    model_term = np.zeros(q.shape, dtype=bool)
    tried = np.zeros(q.shape, dtype=bool)
    last = np.zeros(q.shape, dtype=np.int64)
    state = np.full(n_runs, maze.start_state)
    goal = maze.goal_state
    lengths = np.zeros((n_runs, n_episodes or 0), dtype=np.int64)
    episodes = np.zeros(n_runs, dtype=np.int64)
    length = np.zeros(n_runs, dtype=np.int64)
    rewards = np.zeros((n_runs, n_steps or 0))
    live = np.ones(n_runs, dtype=bool)
    flat_q, q_rows = q.reshape(-1), q.reshape(-1, n_actions)  # views of q
    t = 0
    while live.any() if n_steps is None else t < n_steps:
        next_table, reward_table = tables[1 if switch is not None and t >= switch else 0]
        values = q[runs, state]
        greedy = _choice(values == values.max(axis=1, keepdims=True), rng)
        explore = rng.random(n_runs) < epsilon
        action = np.where(explore, rng.integers(n_actions, size=n_runs), greedy)
        next_state, reward = next_table[state, action], reward_table[state, action]
        terminated = next_state == goal
        t += 1
        bootstrap = np.where(terminated, 0.0, q[runs, next_state].max(axis=1))
        step = np.where(live, alpha, 0.0)  # finished runs (n_episodes) learn no more
        q[runs, state, action] += step * (reward + gamma * bootstrap - q[runs, state, action])
        model_reward[runs, state, action] = reward
        model_next[runs, state, action] = next_state
        model_term[runs, state, action] = terminated
        tried[runs, state, action] = True
        last[runs, state, action] = t
        if n > 0:
            observed = tried.any(axis=2)  # (n_runs, S)
            # Uniform among each run's observed states: the k-th of them for k uniform in 0..count-1.
            first_observed = np.argsort(~observed, axis=1, kind="stable")
            k = (rng.random((n_runs, n)) * observed.sum(axis=1, keepdims=True)).astype(np.int64)
            s = np.take_along_axis(first_observed, k, axis=1)  # (n_runs, n)
            if kappa is None:
                a = _choice(tried[runs[:, None], s], rng)
            else:
                a = rng.integers(n_actions, size=(n_runs, n))
            # The model does not change while planning: look all n pairs up at once, as (n, runs)
            # arrays, so that the j-th planning update of every run reads one contiguous row.
            pair = ((runs[:, None] * n_states + s) * n_actions + a).T  # flat index into (runs, S, A)
            r = model_reward.ravel().take(pair)
            if kappa is not None:
                r = r + kappa * np.sqrt(t - last.ravel().take(pair))
            rows = runs * n_states + model_next.ravel().take(pair)  # (run, S') into (runs * S, A)
            keep = gamma * ~model_term.ravel().take(pair)
            for j in range(n):
                old = flat_q.take(pair[j])
                target = r[j] + keep[j] * q_rows.take(rows[j], axis=0).max(axis=1)
                flat_q.put(pair[j], old + step * (target - old))  # one pair per run: no clashes
        if n_steps is not None:
            rewards[:, t - 1] = reward
        length += 1
        ended = terminated & live
        if n_episodes is not None:
            lengths[ended, episodes[ended]] = length[ended]
            episodes += ended
            live = episodes < n_episodes
        length[terminated] = 0
        state = np.where(terminated, maze.start_state, next_state)
    return VectorRuns(lengths=lengths if n_episodes is not None else None,
                      rewards=rewards if n_steps is not None else None)


def figure_8_2(ns=(0, 5, 50), n_runs=30, n_episodes=50, seed=0):
    """Steps per episode of Dyna-Q in the Dyna maze: {n: array (n_runs, n_episodes)}.

    The book's parameters: alpha 0.1, gamma 0.95, epsilon 0.1, Q = 0.
    """
    maze = dyna_maze.DynaMazeEnv()
    rng = np.random.default_rng(seed)
    return {n: run_dyna(maze, n_runs, n, 0.1, 0.95, 0.1, rng, n_episodes=n_episodes).lengths for n in ns}


def first_episode_below(lengths, threshold=20.0):
    """The first episode (1-based) whose mean length over runs is below ``threshold``; 0 if none."""
    below = np.flatnonzero(np.mean(lengths, axis=0) < threshold)
    return int(below[0]) + 1 if below.size else 0


def changing_maze(maze_cls, n_steps, n, alpha, kappa, n_runs, seed, gamma=0.95, epsilon=0.1):
    """Cumulative reward of Dyna-Q and Dyna-Q+ in a changing maze (Figures 8.4 and 8.5):
    {"Dyna-Q": array (n_runs, n_steps), "Dyna-Q+": the same}."""
    maze = maze_cls()
    rng = np.random.default_rng(seed)
    out = {}
    for name, bonus in (("Dyna-Q", None), ("Dyna-Q+", kappa)):
        runs = run_dyna(maze, n_runs, n, alpha, gamma, epsilon, rng, n_steps=n_steps, kappa=bonus)
        out[name] = np.cumsum(runs.rewards, axis=1)
    return out


def figure_8_4(n_runs=20, seed=0):
    """Blocking maze: 3000 steps, the wall moving at 1000; alpha 1.0, n 10, kappa 1e-4."""
    return changing_maze(dyna_maze.BlockingMazeEnv, 3000, 10, 1.0, 1e-4, n_runs, seed)


def figure_8_5(n_runs=20, seed=0):
    """Shortcut maze: 6000 steps, the shortcut opening at 3000; alpha 1.0, n 50, kappa 1e-3."""
    return changing_maze(dyna_maze.ShortcutMazeEnv, 6000, 50, 1.0, 1e-3, n_runs, seed)


def certainty_equivalence_errors(sizes, n_runs, gamma, seed):
    """max_s |v_hat(s) - v*(s)| on slippery FrozenLake 4x4 for models from N random transitions.

    Each run draws N transitions with (s, a) uniform over the non-terminal states and the four
    actions and s' from the true P(. | s, a), counts them, and plans the maximum-likelihood
    model with value iteration (``certainty_equivalence``). Also returns v_pi_hat, the true
    value of the model's greedy policy, as its error against v*.

    Returns:
        dict: "sizes", "value_error" and "policy_loss", the latter two of shape (len(sizes), n_runs).
    """
    mdp = from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=gamma)
    v_star, _, _ = dp.value_iteration(mdp, theta=1e-12)
    live = np.flatnonzero(~mdp.terminal)
    cdf = np.cumsum(mdp.P, axis=2)
    rng = np.random.default_rng(seed)
    value_error = np.zeros((len(sizes), n_runs))
    policy_loss = np.zeros((len(sizes), n_runs))
    for i, size in enumerate(sizes):
        for run in range(n_runs):
            s = live[rng.integers(live.size, size=size)]
            a = rng.integers(mdp.n_actions, size=size)
            s2 = np.minimum((rng.random(size)[:, None] > cdf[s, a]).sum(axis=1), mdp.n_states - 1)
            counts, sums = count_transitions(mdp.n_states, mdp.n_actions, s, a, mdp.R[s, a], s2)
            v_hat, pi_hat = certainty_equivalence(*maximum_likelihood_model(counts, sums), mdp.terminal, gamma)
            value_error[i, run] = np.max(np.abs(v_hat - v_star))
            policy_loss[i, run] = np.max(v_star - dp.exact_policy_value(mdp, pi_hat))
    return {"sizes": np.asarray(sizes), "value_error": value_error, "policy_loss": policy_loss}


# The values the figures are compared with, and the spread of ours. The independent values are
# those quoted in issue 16 (another implementation: first episode whose mean over 30 runs is
# below 20 steps, 29 / 6 / 3 for n = 0 / 5 / 50; cumulative reward at the last step, 20 runs);
# Sutton & Barto (2018) section 8.2 says n = 50 is near-optimal by the third episode, n = 5 by
# about the fifth and n = 0 by about the 25th. SPREAD is the standard deviation of our statistic
# over seeds 0-6 at the figures' run counts (28.0 +- 1.0 / 5.86 +- 0.38 / 3.0 +- 0 episodes;
# blocking 83.9 +- 8.2 and 133.1 +- 2.7, shortcut 286.9 +- 2.7 and 365.1 +- 1.4).
REFERENCE_FIRST = {0: 29, 5: 6, 50: 3}
SPREAD_FIRST = {0: 1.0, 5: 0.38, 50: 0.0}
REFERENCE_REWARD = {"blocking": {"Dyna-Q": 81.0, "Dyna-Q+": 140.0}, "shortcut": {"Dyna-Q": 299.0, "Dyna-Q+": 365.0}}
SPREAD_REWARD = {"blocking": {"Dyna-Q": 8.2, "Dyna-Q+": 2.7}, "shortcut": {"Dyna-Q": 2.7, "Dyna-Q+": 1.4}}
READ_REWARD = 5.0  # "about": the independent values are rounded and read from a run


def compare_with_reference(lengths, blocking, shortcut):
    """Rows (what, ours, reference, tolerance) for the figures' numbers.

    First episodes: 4 spreads plus one episode (the values are whole episodes). Cumulative
    rewards: the reference is one 20-run mean of another implementation, so the difference of
    the two means has standard deviation sqrt(2) * SPREAD; 4 of those plus READ_REWARD.
    """
    rows = [(f"first episode below 20 steps, n = {n}", first_episode_below(lengths[n]),
             REFERENCE_FIRST[n], 4 * SPREAD_FIRST[n] + 1) for n in (0, 5, 50)]
    for maze, result in (("blocking", blocking), ("shortcut", shortcut)):
        for algorithm in ("Dyna-Q", "Dyna-Q+"):
            rows.append((f"{maze} maze, {algorithm}, cumulative reward at the end",
                         float(result[algorithm][:, -1].mean()), REFERENCE_REWARD[maze][algorithm],
                         4 * np.sqrt(2) * SPREAD_REWARD[maze][algorithm] + READ_REWARD))
    return rows


def greedy_policies_mid_second_episode(ns=(0, 50), seed=0):
    """Q halfway through the second episode of Dyna-Q in the Dyna maze (Figure 8.3), per n.

    Runs ``solutions.dyna.dyna_q_step`` (alpha 0.1, gamma 0.95, epsilon 0.1) through the first
    episode and the whole second one, keeping Q after every step of the second, and returns the
    Q after half of its steps: {n: array (S, A)}. Each n uses ``default_rng(seed)``.
    """
    from solutions.dyna import TabularModel, dyna_q_step
    from solutions.td_control import epsilon_greedy_action

    out = {}
    for n in ns:
        env = dyna_maze.DynaMazeEnv()
        rng = np.random.default_rng(seed)
        q, model = np.zeros((54, 4)), TabularModel.empty(54, 4)
        snapshots = []
        for episode in range(2):
            state, _ = env.reset(seed=seed if episode == 0 else None)
            terminated = False
            while not terminated:
                action = epsilon_greedy_action(q[state], 0.1, rng)
                next_state, reward, terminated, _, _ = env.step(action)
                dyna_q_step(q, model, state, action, reward, next_state, terminated, n, 0.1, 0.95, rng)
                state = next_state
                if episode == 1:
                    snapshots.append(q.copy())
        out[n] = snapshots[len(snapshots) // 2]
    return out
