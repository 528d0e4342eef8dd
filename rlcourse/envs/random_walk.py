"""The random walk of Sutton & Barto Example 6.2.

States 0..n+1 in a row; 0 and n+1 are terminal, the walk starts in the middle. Action 0 moves
left, action 1 right. Reaching the right end pays +1, every other transition 0. Under the
uniform random policy with no discount the true values of the non-terminal states are
``1/(n+1), ..., n/(n+1)`` (1/6 ... 5/6 for the book's n = 5).
"""
import gymnasium as gym
import numpy as np


class RandomWalkEnv(gym.Env):
    """A row of ``n_states`` non-terminal states between two terminal ones.

    Observations are state indices 0..n_states+1 (0 and n_states+1 terminal); the start state is
    the middle one, ``(n_states + 1) // 2`` (state C for n_states = 5).
    """

    metadata = {"render_modes": []}

    def __init__(self, n_states: int = 5):
        if n_states < 1:
            raise ValueError(f"n_states must be >= 1, got {n_states}")
        self.n_states = n_states
        self.start_state = (n_states + 1) // 2
        self.observation_space = gym.spaces.Discrete(n_states + 2)
        self.action_space = gym.spaces.Discrete(2)
        self._state = self.start_state

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._state = self.start_state
        return self._state, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (left) or 1 (right), got {action!r}")
        self._state += 1 if action == 1 else -1
        terminated = self._state in (0, self.n_states + 1)
        reward = 1.0 if self._state == self.n_states + 1 else 0.0
        return self._state, reward, terminated, False, {}

    def true_values(self, gamma: float = 1.0) -> np.ndarray:
        """v of the uniform random policy for every state, shape (n_states + 2,), terminals 0.

        Solves the Bellman equations v = r + gamma P v of the random policy exactly.
        """
        n = self.n_states + 2
        p = np.zeros((n, n))
        r = np.zeros(n)
        for s in range(1, n - 1):
            p[s, s - 1] = p[s, s + 1] = 0.5
            r[s] = 0.5 if s + 1 == n - 1 else 0.0
        return np.linalg.solve(np.eye(n) - gamma * p, r)
