"""The windy gridworld of Sutton & Barto Example 6.5.

A 7 x 10 grid; the episode starts at (row 3, column 0) and ends at the goal (3, 7). Each
column has an upward wind (0 0 0 1 1 1 2 2 1 0 cells): a move from a cell is shifted up by that
cell's column's wind. Moves and wind stop at the edges. Every step costs -1 until the goal.
Actions follow gymnasium's CliffWalking: 0 up, 1 right, 2 down, 3 left.
"""
import gymnasium as gym
import numpy as np

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])  # (row, column) change per action


class WindyGridworldEnv(gym.Env):
    """Observations are cell indices ``row * n_cols + col``, as in gymnasium's CliffWalking."""

    metadata = {"render_modes": []}
    shape = (7, 10)
    wind = np.array([0, 0, 0, 1, 1, 1, 2, 2, 1, 0])
    start = (3, 0)
    goal = (3, 7)

    def __init__(self):
        n_rows, n_cols = self.shape
        self.observation_space = gym.spaces.Discrete(n_rows * n_cols)
        self.action_space = gym.spaces.Discrete(4)
        self.start_state = int(np.ravel_multi_index(self.start, self.shape))
        self.goal_state = int(np.ravel_multi_index(self.goal, self.shape))
        self._state = self.start_state

    def next_state(self, state: int, action: int) -> int:
        """Where ``action`` leads from ``state`` (both ints): the move, then the wind, clipped."""
        row, col = np.unravel_index(state, self.shape)
        row = row + MOVES[action, 0] - self.wind[col]
        col = col + MOVES[action, 1]
        row = min(max(row, 0), self.shape[0] - 1)
        col = min(max(col, 0), self.shape[1] - 1)
        return int(row * self.shape[1] + col)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._state = self.start_state
        return self._state, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (up), 1 (right), 2 (down) or 3 (left), got {action!r}")
        if self._state == self.goal_state:
            raise ValueError("the episode has ended at the goal: call reset() first")
        self._state = self.next_state(self._state, int(action))
        return self._state, -1.0, self._state == self.goal_state, False, {}
