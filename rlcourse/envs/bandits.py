"""Bandit problems: the k-armed Gaussian testbed of Sutton & Barto section 2.3 and the
Bernoulli bandit of the regret experiments.

The batch classes hold many independent runs at once (one row per run), so an experiment over
2000 runs is a handful of array operations per step. ``BanditEnv`` is one Gaussian problem
behind the gymnasium API.
"""
import gymnasium as gym
import numpy as np


class BanditBatch:
    """``n_runs`` independent k-armed bandits whose expected rewards are ``values[run, a]``."""

    def __init__(self, values: np.ndarray, rng: np.random.Generator):
        self.values = values
        self.rng = rng
        self.optimal_action = values.argmax(axis=1)
        self._best_value = values.max(axis=1)

    @property
    def n_runs(self) -> int:
        return self.values.shape[0]

    @property
    def k(self) -> int:
        return self.values.shape[1]

    def _check(self, actions) -> np.ndarray:
        actions = np.asarray(actions)
        if actions.shape != (self.n_runs,) or not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(f"expected {self.n_runs} integer actions, one per run; "
                             f"got shape {actions.shape}, dtype {actions.dtype}")
        if actions.min() < 0 or actions.max() >= self.k:
            raise ValueError(f"actions must lie in 0..{self.k - 1}, got {actions.min()}..{actions.max()}")
        return actions

    def expected_reward(self, actions) -> np.ndarray:
        """q(A) of each run's action, shape (n_runs,)."""
        actions = self._check(actions)
        return np.take_along_axis(self.values, actions[:, None], axis=1)[:, 0]

    def regret(self, actions) -> np.ndarray:
        """Delta_A = v* - q(A) of each run's action, shape (n_runs,)."""
        return self._best_value - self.expected_reward(actions)


class GaussianBandits(BanditBatch):
    """The testbed: ``q_star[run, a] ~ Normal(q_mean, 1)``; arm ``a`` pays ``Normal(q_star[run, a], 1)``.

    Args:
        n_runs: number of independent problems (rows).
        k: number of arms.
        rng: the generator that draws the problems and, later, every reward.
        q_mean: mean of the true action values (0 in Fig 2.2, +4 in Fig 2.5).
    """

    def __init__(self, n_runs: int, k: int, rng: np.random.Generator, q_mean: float = 0.0):
        if n_runs < 1 or k < 1:
            raise ValueError(f"need n_runs >= 1 and k >= 1, got n_runs={n_runs}, k={k}")
        super().__init__(rng.normal(q_mean, 1.0, size=(n_runs, k)), rng)

    @property
    def q_star(self) -> np.ndarray:
        return self.values

    def pull(self, actions) -> np.ndarray:
        """Rewards, shape (n_runs,), for one arm per run (``actions``: ints, shape (n_runs,))."""
        return self.expected_reward(actions) + self.rng.standard_normal(self.n_runs)


class BernoulliBandits(BanditBatch):
    """``n_runs`` copies of one Bernoulli bandit: arm ``a`` pays 1 with probability ``probs[a]``.

    Args:
        n_runs: number of independent runs (rows).
        probs: success probability of each arm, shape (k,).
        rng: the generator that draws every reward.
    """

    def __init__(self, n_runs: int, probs, rng: np.random.Generator):
        probs = np.asarray(probs, dtype=float)
        if probs.ndim != 1 or np.any((probs < 0) | (probs > 1)) or n_runs < 1:
            raise ValueError(f"need n_runs >= 1 and a 1-d array of probabilities, got {n_runs}, {probs}")
        super().__init__(np.tile(probs, (n_runs, 1)), rng)
        self.probs = probs

    def pull(self, actions) -> np.ndarray:
        """Rewards 0.0 or 1.0, shape (n_runs,), for one arm per run."""
        p = self.expected_reward(actions)
        return (self.rng.random(self.n_runs) < p).astype(float)


class BanditEnv(gym.Env):
    """One k-armed Gaussian bandit as a gymnasium environment.

    There is a single state (observation 0); an action is an arm, its reward a draw from
    ``Normal(q_star[a], 1)``. The problem is drawn anew at each ``reset``. The task has no end:
    the registered id truncates it after 1000 steps.
    """

    metadata = {"render_modes": []}

    def __init__(self, k: int = 10, q_mean: float = 0.0):
        self.k = k
        self.q_mean = q_mean
        self.action_space = gym.spaces.Discrete(k)
        self.observation_space = gym.spaces.Discrete(1)
        self._bandits = None

    @property
    def q_star(self) -> np.ndarray:
        """True action values of the current problem, shape (k,)."""
        return self._bandits.q_star[0]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._bandits = GaussianBandits(1, self.k, self.np_random, self.q_mean)
        return 0, {"optimal_action": int(self._bandits.optimal_action[0])}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an arm 0..{self.k - 1}, got {action!r}")
        reward = float(self._bandits.pull(np.array([action]))[0])
        return 0, reward, False, False, {}
