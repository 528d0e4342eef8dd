"""The k-armed Gaussian testbed of Sutton & Barto section 2.3.

``GaussianBandits`` holds many independent bandit problems at once (one per run), so an
experiment over 2000 runs is a handful of array operations per step. ``BanditEnv`` is one
such problem behind the gymnasium API.
"""
import gymnasium as gym
import numpy as np


class GaussianBandits:
    """``n_runs`` independent k-armed bandits with Gaussian rewards.

    Each run draws its true action values ``q_star[run, a] ~ Normal(q_mean, 1)``; pulling arm
    ``a`` pays ``Normal(q_star[run, a], 1)``.

    Args:
        n_runs: number of independent problems (rows).
        k: number of arms.
        rng: the generator that draws the problems and, later, every reward.
        q_mean: mean of the true action values (0 in Fig 2.2, +4 in Fig 2.5).
    """

    def __init__(self, n_runs: int, k: int, rng: np.random.Generator, q_mean: float = 0.0):
        if n_runs < 1 or k < 1:
            raise ValueError(f"need n_runs >= 1 and k >= 1, got n_runs={n_runs}, k={k}")
        self.rng = rng
        self.q_star = rng.normal(q_mean, 1.0, size=(n_runs, k))
        self.optimal_action = self.q_star.argmax(axis=1)

    @property
    def n_runs(self) -> int:
        return self.q_star.shape[0]

    @property
    def k(self) -> int:
        return self.q_star.shape[1]

    def pull(self, actions) -> np.ndarray:
        """Rewards, shape (n_runs,), for one arm per run (``actions``: ints, shape (n_runs,))."""
        actions = np.asarray(actions)
        if actions.shape != (self.n_runs,) or not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(f"pull expects {self.n_runs} integer actions, one per run; "
                             f"got shape {actions.shape}, dtype {actions.dtype}")
        if actions.min() < 0 or actions.max() >= self.k:
            raise ValueError(f"actions must lie in 0..{self.k - 1}, got {actions.min()}..{actions.max()}")
        means = np.take_along_axis(self.q_star, actions[:, None], axis=1)[:, 0]
        return means + self.rng.standard_normal(self.n_runs)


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
        reward = float(self._bandits.pull(np.array([action]))[0])
        return 0, reward, False, False, {}
