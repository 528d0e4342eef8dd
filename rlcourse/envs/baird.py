"""Baird's counterexample (Sutton & Barto Example 11.1, Figure 11.1).

Seven states 0..6 (the book's 1..7: six upper states and the lower one, state 6). Action 0
("dashed") moves to one of the six upper states uniformly at random, action 1 ("solid") to the
lower state. Every reward is 0 and the task is continuing (registered with a time limit). The
behaviour policy b takes dashed with probability 6/7 and solid with 1/7, so that the next state
is uniform over all seven; the target policy pi always takes solid. Episodes start in a state
drawn uniformly. The linear features of the book are given by ``features()``.
"""
import gymnasium as gym
import numpy as np

N_STATES, LOWER = 7, 6
DASHED, SOLID = 0, 1


def features() -> np.ndarray:
    """x(s) of the book, shape (7, 8): upper state i is 2 w_i + w_8, the lower one w_7 + 2 w_8."""
    x = np.zeros((N_STATES, 8))
    x[np.arange(6), np.arange(6)] = 2.0
    x[:6, 7] = 1.0
    x[LOWER, 6], x[LOWER, 7] = 1.0, 2.0
    return x


def behaviour_policy() -> np.ndarray:
    """b(a|s), shape (7, 2): dashed 6/7, solid 1/7 in every state."""
    return np.tile([6 / 7, 1 / 7], (N_STATES, 1))


def target_policy() -> np.ndarray:
    """pi(a|s), shape (7, 2): always solid."""
    return np.tile([0.0, 1.0], (N_STATES, 1))


def transition_matrix() -> np.ndarray:
    """P[s, a, s'], shape (7, 2, 7)."""
    p = np.zeros((N_STATES, 2, N_STATES))
    p[:, DASHED, :6] = 1 / 6
    p[:, SOLID, LOWER] = 1.0
    return p


class BairdEnv(gym.Env):
    """Observations are state numbers 0..6; rewards are always 0; never terminates."""

    metadata = {"render_modes": []}

    def __init__(self):
        self.observation_space = gym.spaces.Discrete(N_STATES)
        self.action_space = gym.spaces.Discrete(2)
        self._state = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._state = int(self.np_random.integers(N_STATES))
        return self._state, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (dashed) or 1 (solid), got {action!r}")
        self._state = int(self.np_random.integers(6)) if action == DASHED else LOWER
        return self._state, 0.0, False, False, {}
