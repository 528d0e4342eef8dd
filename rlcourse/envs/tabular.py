"""Finite MDPs as arrays, and a gymnasium environment that steps through one.

A ``FiniteMDP`` holds ``P[s, a, s']`` (transition probabilities), ``R[s, a]`` (expected reward
of taking ``a`` in ``s``), a terminal mask and ``gamma``. ``P`` is either a dense numpy array
of shape (S, A, S) or a ``SparseTransitions`` holding, for every (s, a), a fixed number K of
successor states and their probabilities. Both support ``P @ v`` -> shape (S, A), the expected
value of the next state, so the dynamic-programming code is the same for either.

Terminal states are worth 0 by definition. ``P`` and ``R`` keep whatever the source defines for
transitions *out of* a terminal state (gymnasium's toy-text tables define some); code that uses
the model reads the terminal mask instead of relying on those rows.
"""
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

_PROB_ATOL = 1e-9


class SparseTransitions:
    """Transition probabilities with K successors per (state, action): shape (S, A, S) in effect.

    Args:
        next_states: int array, shape (S, A, K): ``next_states[s, a, j]`` is a successor of (s, a).
        probs: float array, shape (S, A, K): its probability. A successor may appear more than
            once (the probabilities add up) and padding entries may have probability 0.
        n_states: S, the number of states successors are drawn from.

    ``P @ v`` for ``v`` of shape (S,) gives ``sum_j probs[..., j] * v[next_states[..., j]]``,
    shape (S, A), without building the (S, A, S) array. ``P[s]`` is state s's (A, K) slice.
    """

    def __init__(self, next_states, probs, n_states: int):
        next_states = np.asarray(next_states)
        probs = np.asarray(probs, dtype=float)
        if next_states.shape != probs.shape or next_states.ndim < 1:
            raise ValueError(f"next_states and probs must have one shape, got {next_states.shape} "
                             f"and {probs.shape}")
        if not np.issubdtype(next_states.dtype, np.integer):
            raise ValueError(f"next_states must be integers, got dtype {next_states.dtype}")
        if next_states.size and (next_states.min() < 0 or next_states.max() >= n_states):
            raise ValueError(f"next_states must lie in 0..{n_states - 1}")
        self.next_states = next_states
        self.probs = probs
        self.n_states = int(n_states)
        for array in (self.next_states, self.probs):
            array.flags.writeable = False

    @property
    def shape(self) -> tuple:
        return self.probs.shape[:-1] + (self.n_states,)

    @property
    def ndim(self) -> int:
        return len(self.shape)

    def __getitem__(self, index) -> "SparseTransitions":
        return SparseTransitions(self.next_states[index], self.probs[index], self.n_states)

    def __matmul__(self, v) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if v.shape != (self.n_states,):
            raise ValueError(f"P @ v needs v of shape ({self.n_states},), got {v.shape}")
        return np.einsum("...k,...k->...", self.probs, v[self.next_states])

    def sum(self, axis) -> np.ndarray:
        """Total probability per (s, a) for ``axis=-1`` (what the checks of ``FiniteMDP`` need)."""
        if axis not in (-1, len(self.shape) - 1):
            raise ValueError("SparseTransitions only sums over the successor axis (axis=-1)")
        return self.probs.sum(axis=-1)

    def min(self) -> float:
        return float(self.probs.min()) if self.probs.size else 0.0

    def todense(self) -> np.ndarray:
        """The dense array of shape ``self.shape`` (for small models and tests only)."""
        dense = np.zeros(self.shape)
        lead = np.indices(self.probs.shape[:-1])
        index = tuple(np.broadcast_to(i[..., None], self.probs.shape) for i in lead)
        np.add.at(dense, index + (self.next_states,), self.probs)
        return dense


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite MDP (S, A, P, R, gamma) with a terminal mask.

    Attributes:
        P: transition probabilities P(s' | s, a): a float array of shape (S, A, S) or a
            ``SparseTransitions`` of that shape.
        R: expected reward R(s, a) = E[R_{t+1} | S_t = s, A_t = a], shape (S, A).
        terminal: bool, shape (S,): True for terminal states (value 0).
        gamma: discount factor in [0, 1].
    """

    P: object
    R: np.ndarray
    terminal: np.ndarray
    gamma: float

    def __post_init__(self):
        P = self.P if isinstance(self.P, SparseTransitions) else np.array(self.P, dtype=float)
        R = np.array(self.R, dtype=float)
        terminal = np.array(self.terminal, dtype=bool)
        if P.ndim != 3 or P.shape[0] != P.shape[2]:
            raise ValueError(f"P must have shape (S, A, S), got {P.shape}")
        n_states, n_actions = P.shape[:2]
        if R.shape != (n_states, n_actions):
            raise ValueError(f"R must have shape (S, A) = {(n_states, n_actions)}, got {R.shape}")
        if terminal.shape != (n_states,):
            raise ValueError(f"terminal must have shape (S,) = ({n_states},), got {terminal.shape}")
        if P.min() < 0 or not np.allclose(P.sum(axis=-1), 1.0, rtol=0, atol=_PROB_ATOL):
            raise ValueError("every P[s, a, :] must be a probability distribution (>= 0, sum 1)")
        if not 0.0 <= float(self.gamma) <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {self.gamma}")
        for array in (P, R, terminal):
            if isinstance(array, np.ndarray):
                array.flags.writeable = False
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "terminal", terminal)
        object.__setattr__(self, "gamma", float(self.gamma))

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]

    @property
    def is_sparse(self) -> bool:
        return isinstance(self.P, SparseTransitions)


def from_toy_text(env, gamma: float, sparse: bool = False) -> FiniteMDP:
    """The ``FiniteMDP`` of a gymnasium toy-text environment (FrozenLake, CliffWalking, Taxi).

    Reads ``env.unwrapped.P``, where ``P[s][a]`` is a list of ``(prob, next_state, reward,
    terminated)``. ``R[s, a]`` is the probability-weighted reward; a state is terminal when some
    transition into it reports ``terminated``.

    Args:
        env: the environment (wrapped or not).
        gamma: the discount factor to attach (the table does not define one).
        sparse: return ``P`` as ``SparseTransitions`` (K = the most successors of any (s, a))
            instead of a dense (S, A, S) array.

    Raises:
        ValueError: the environment has no table, or ``terminated`` is not a property of the
            next state alone (a reachable non-terminal state enters a terminal one without it).
    """
    table = getattr(env.unwrapped, "P", None)
    if not isinstance(table, dict):
        raise ValueError(f"{env.unwrapped!r} has no toy-text transition table P[s][a]")
    n_states = env.observation_space.n
    n_actions = env.action_space.n
    rows = [(s, a, p, s2, r, done) for s in range(n_states) for a in range(n_actions)
            for p, s2, r, done in table[s][a]]
    s, a, p, s2, r, done = (np.array(column) for column in zip(*rows))
    terminal = np.zeros(n_states, dtype=bool)
    terminal[s2[done.astype(bool)]] = True
    reachable = _reachable(env, s, s2, p, terminal)
    silent = ~done.astype(bool) & terminal[s2] & reachable[s] & ~terminal[s] & (p > 0)
    if silent.any():
        raise ValueError(f"a transition {s[silent][0]} -> {s2[silent][0]} enters a terminal state "
                         "without terminated=True: termination is not a property of the state")
    R = np.zeros((n_states, n_actions))
    np.add.at(R, (s, a), p * r)
    if not sparse:
        P = np.zeros((n_states, n_actions, n_states))
        np.add.at(P, (s, a, s2), p)
        return FiniteMDP(P, R, terminal, gamma)
    counts = np.zeros((n_states, n_actions), dtype=np.int64)
    np.add.at(counts, (s, a), 1)
    slot = np.arange(len(s)) - np.repeat(np.cumsum(counts.ravel()) - counts.ravel(), counts.ravel())
    next_states = np.repeat(np.arange(n_states)[:, None, None], n_actions, axis=1)
    next_states = np.repeat(next_states, counts.max(), axis=2)  # padding: self, probability 0
    probs = np.zeros(next_states.shape)
    next_states[s, a, slot] = s2  # rows come grouped by (s, a): slot counts within a group
    probs[s, a, slot] = p
    return FiniteMDP(SparseTransitions(next_states, probs, n_states), R, terminal, gamma)


def _reachable(env, s, s2, p, terminal) -> np.ndarray:
    """Which states an episode can visit: from the start distribution, never leaving a terminal.

    (Taxi's table defines moves out of its terminal states into states no episode reaches.)
    """
    n_states = len(terminal)
    start = getattr(env.unwrapped, "initial_state_distrib", getattr(env.unwrapped, "isd", None))
    reachable = np.ones(n_states, dtype=bool) if start is None else np.asarray(start) > 0
    while True:
        grown = reachable.copy()
        grown[s2[reachable[s] & ~terminal[s] & (p > 0)]] = True
        if np.array_equal(grown, reachable):
            return reachable
        reachable = grown


def random_sparse_mdp(n_states: int, n_actions: int, n_successors: int, gamma: float,
                      rng: np.random.Generator) -> FiniteMDP:
    """A random MDP with ``n_successors`` successors per (s, a), in the sparse layout.

    Successors are drawn uniformly (with replacement, so one may repeat), their probabilities
    from a flat Dirichlet, rewards from a standard normal; no state is terminal.
    """
    if min(n_states, n_actions, n_successors) < 1:
        raise ValueError("n_states, n_actions and n_successors must all be >= 1")
    shape = (n_states, n_actions, n_successors)
    next_states = rng.integers(n_states, size=shape)
    weights = rng.exponential(size=shape)  # normalised exponentials are Dirichlet(1, ..., 1)
    probs = weights / weights.sum(axis=-1, keepdims=True)
    R = rng.standard_normal((n_states, n_actions))
    P = SparseTransitions(next_states, probs, n_states)
    return FiniteMDP(P, R, np.zeros(n_states, dtype=bool), gamma)


class TabularEnv(gym.Env):
    """A gymnasium environment that samples its steps from a ``FiniteMDP``.

    Rewards are taken to be deterministic given (s, a), so a step pays ``R[s, a]`` exactly;
    an episode terminates on entering a terminal state.

    Args:
        mdp: the model (dense P).
        start_states: the states ``reset`` draws from uniformly.
    """

    metadata = {"render_modes": []}

    def __init__(self, mdp: FiniteMDP, start_states):
        if mdp.is_sparse:
            raise ValueError("TabularEnv needs a dense P")
        start_states = np.asarray(start_states, dtype=np.int64)
        if start_states.size == 0 or mdp.terminal[start_states].any():
            raise ValueError("start_states must be non-empty and non-terminal")
        self._mdp = mdp
        self._start_states = start_states
        self.observation_space = gym.spaces.Discrete(mdp.n_states)
        self.action_space = gym.spaces.Discrete(mdp.n_actions)
        self._state = int(start_states[0])

    def mdp(self) -> FiniteMDP:
        """The model of this environment as arrays."""
        return self._mdp

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._state = int(self.np_random.choice(self._start_states))
        return self._state, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an int in 0..{self.action_space.n - 1}, got {action!r}")
        s, a = self._state, int(action)
        reward = float(self._mdp.R[s, a])
        self._state = int(self.np_random.choice(self._mdp.n_states, p=self._mdp.P[s, a]))
        return self._state, reward, bool(self._mdp.terminal[self._state]), False, {}
