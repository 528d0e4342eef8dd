"""The data behind chapter 4's control figures: many runs of Sarsa and Q-learning at once.

The windy gridworld and cliff walking are deterministic, so each is a table: the next state
and the reward of every (state, action). ``batched_control`` runs hundreds of independent
learners on such a table in lockstep, one array row per run, with the same updates as
``solutions.td_control.sarsa`` and ``q_learning`` (epsilon-greedy choices with random ties from
``solutions.bandits.epsilon_greedy``). A run that has finished its episodes waits for the others.

The exact numbers beside the figures come from dynamic programming on the same tables:
the expected return of an epsilon-greedy policy (``solutions.dp.exact_policy_value``) and the
best expected return any epsilon-greedy policy can reach (value iteration on the MDP whose
every action is carried out with the epsilon-greedy mixture).
"""
from dataclasses import dataclass

import numpy as np

from rlcourse.envs.tabular import FiniteMDP
from solutions.bandits import epsilon_greedy
from solutions.dp import exact_policy_value, value_iteration


@dataclass(frozen=True)
class DeterministicTable:
    """A deterministic episodic task: ``next_state``, ``reward`` of shape (S, A), ``terminal`` (S,)."""

    next_state: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    start: int

    def mdp(self, gamma: float = 1.0) -> FiniteMDP:
        """The same task as a ``FiniteMDP`` (P is 0/1)."""
        n_states, n_actions = self.next_state.shape
        P = np.zeros((n_states, n_actions, n_states))
        P[np.arange(n_states)[:, None], np.arange(n_actions)[None, :], self.next_state] = 1.0
        return FiniteMDP(P, self.reward, self.terminal, gamma)


def table_of(env) -> DeterministicTable:
    """The table of CliffWalking (from its toy-text ``P``) or of the windy gridworld.

    Raises:
        ValueError: the environment is neither, or a toy-text transition is not deterministic.
    """
    u = env.unwrapped
    n_states, n_actions = env.observation_space.n, env.action_space.n
    next_state = np.zeros((n_states, n_actions), dtype=np.int64)
    reward = np.zeros((n_states, n_actions))
    terminal = np.zeros(n_states, dtype=bool)
    if isinstance(getattr(u, "P", None), dict):
        for s in range(n_states):
            for a in range(n_actions):
                outcomes = u.P[s][a]
                if len(outcomes) != 1 or outcomes[0][0] != 1.0:
                    raise ValueError(f"transition ({s}, {a}) is not deterministic: {outcomes}")
                _, next_state[s, a], reward[s, a], done = outcomes[0]
                terminal[next_state[s, a]] |= bool(done)
        start = int(np.argmax(u.initial_state_distrib))
    elif hasattr(u, "next_state") and hasattr(u, "goal_state"):
        for s in range(n_states):
            for a in range(n_actions):
                next_state[s, a] = u.next_state(s, a)
        reward[:] = -1.0
        terminal[u.goal_state] = True
        start = int(u.start_state)
    else:
        raise ValueError(f"{u!r} is neither a toy-text environment nor the windy gridworld")
    next_state[terminal] = np.flatnonzero(terminal)[0]  # never used: episodes end there
    reward[terminal] = 0.0
    return DeterministicTable(next_state, reward, terminal, start)


@dataclass
class BatchRuns:
    """``q`` of shape (n_runs, S, A); ``returns`` and ``lengths`` of shape (n_runs, n_episodes)."""

    q: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray


def batched_control(table, method, n_runs, n_episodes, alpha, epsilon, rng, gamma=1.0):
    """``n_runs`` independent runs of "sarsa" or "q_learning" on ``table``, Q starting at 0.

    Sarsa chooses A' in S' epsilon-greedily before its update and bootstraps from Q(S', A');
    Q-learning bootstraps from max_a Q(S', a) and chooses its next action after the update.
    A terminal S' contributes 0.

    Returns:
        BatchRuns.
    """
    if method not in ("sarsa", "q_learning"):
        raise ValueError(f"method must be 'sarsa' or 'q_learning', got {method!r}")
    n_states, n_actions = table.next_state.shape
    q = np.zeros((n_runs, n_states, n_actions))
    returns = np.zeros((n_runs, n_episodes))
    lengths = np.zeros((n_runs, n_episodes), dtype=np.int64)
    state = np.full(n_runs, table.start)
    episode = np.zeros(n_runs, dtype=np.int64)
    action = epsilon_greedy(q[:, table.start], epsilon, rng)
    runs = np.flatnonzero(episode < n_episodes)
    while len(runs):
        s, a = state[runs], action[runs]
        s2, r = table.next_state[s, a], table.reward[s, a]
        ended = table.terminal[s2]
        if method == "sarsa":
            a2 = epsilon_greedy(q[runs, s2], epsilon, rng)
            bootstrap = q[runs, s2, a2]
        else:
            bootstrap = q[runs, s2].max(axis=1)
        target = r + gamma * np.where(ended, 0.0, bootstrap)
        q[runs, s, a] += alpha * (target - q[runs, s, a])
        returns[runs, episode[runs]] += r
        lengths[runs, episode[runs]] += 1
        episode[runs[ended]] += 1
        s2 = np.where(ended, table.start, s2)
        state[runs] = s2
        chosen = epsilon_greedy(q[runs, s2], epsilon, rng)
        action[runs] = np.where(ended, chosen, a2) if method == "sarsa" else chosen
        runs = runs[episode[runs] < n_episodes]
    return BatchRuns(q, returns, lengths)


def greedy_returns(table, q, max_steps=200):
    """Follow each run's greedy policy (ties to the lowest action) from the start.

    Args:
        q: shape (n_runs, S, A).

    Returns:
        (returns, paths): float array (n_runs,), NaN where the policy has not ended after
        ``max_steps`` steps (it loops), and the list of visited states of each run.
    """
    n_runs = len(q)
    greedy = q.argmax(axis=2)
    returns = np.full(n_runs, np.nan)
    paths = []
    for run in range(n_runs):
        state, total, path = table.start, 0.0, [table.start]
        for _ in range(max_steps):
            action = greedy[run, state]
            total += table.reward[state, action]
            state = int(table.next_state[state, action])
            path.append(state)
            if table.terminal[state]:
                returns[run] = total
                break
        paths.append(path)
    return returns, paths


def epsilon_greedy_probabilities(q, epsilon):
    """pi(a|s) of the epsilon-greedy policy of ``q`` (S, A), greedy ties sharing 1 - epsilon."""
    best = q == q.max(axis=1, keepdims=True)
    return epsilon / q.shape[1] + (1 - epsilon) * best / best.sum(axis=1, keepdims=True)


def epsilon_greedy_value(table, q, epsilon):
    """The exact expected return from the start of the epsilon-greedy policy of ``q`` (S, A)."""
    return float(exact_policy_value(table.mdp(), epsilon_greedy_probabilities(q, epsilon))[table.start])


def best_epsilon_greedy_value(table, epsilon):
    """The highest expected return from the start of any epsilon-greedy policy (gamma 1).

    Choosing action a under such a policy carries out a with probability 1 - epsilon and each
    action with probability epsilon / |A| besides: an MDP whose optimal (deterministic) policy
    picks the best epsilon-greedy policy, found by value iteration.
    """
    mdp = table.mdp()
    P = (1 - epsilon) * mdp.P + epsilon * mdp.P.mean(axis=1, keepdims=True)
    R = (1 - epsilon) * mdp.R + epsilon * mdp.R.mean(axis=1, keepdims=True)
    v, _, _ = value_iteration(FiniteMDP(P, R, mdp.terminal, 1.0), theta=1e-10, max_sweeps=100_000)
    return float(v[table.start])


def moving_average(x, width, axis=-1):
    """Mean of each window of ``width`` consecutive entries along ``axis`` (length n - width + 1)."""
    c = np.cumsum(np.insert(np.asarray(x, dtype=float), 0, 0.0, axis=axis), axis=axis)
    n = c.shape[axis]
    return (np.take(c, range(width, n), axis=axis) - np.take(c, range(0, n - width), axis=axis)) / width


# --- The figures' experiments ----------------------------------------------------------------

ALPHA, EPSILON = 0.5, 0.1  # Sutton & Barto's Examples 6.5 and 6.6


def cliff_walking(table, n_runs, n_episodes, rng, alpha=ALPHA, epsilon=EPSILON):
    """Example 6.6: ``{"sarsa": BatchRuns, "q_learning": BatchRuns}`` on the cliff's table."""
    return {method: batched_control(table, method, n_runs, n_episodes, alpha, epsilon, rng)
            for method in ("sarsa", "q_learning")}


def outcome_counts(returns):
    """How many runs reach each greedy return: ``{return or "loops": count}``, best first."""
    ended = returns[~np.isnan(returns)]
    values, counts = np.unique(ended, return_counts=True)
    table = {float(v): int(c) for v, c in zip(values[::-1], counts[::-1])}
    if np.isnan(returns).any():
        table["loops"] = int(np.isnan(returns).sum())
    return table
