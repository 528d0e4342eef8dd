"""The gridworlds of Sutton & Barto chapters 3 and 4, with their models as arrays.

States are numbered row by row from the top-left cell (``s = row * n_cols + col``). Actions
follow gymnasium's CliffWalking: 0 up, 1 right, 2 down, 3 left. Moves are deterministic; a move
off the grid leaves the agent where it is.

- ``GridWorld4x4Env``, Example 4.1: the two shaded corners (states 0 and 15) are terminal,
  every move costs -1, undiscounted (gamma = 1).
- ``GridWorld5x5Env``, Example 3.5: any action in A = (0, 1) moves to A' = (4, 1) with +10, any
  action in B = (0, 3) moves to B' = (2, 3) with +5, a move off the grid pays -1, every other
  move 0; continuing, gamma = 0.9.

``env.unwrapped.mdp()`` returns the ``FiniteMDP``: ``P`` of shape (S, 4, S), ``R`` of shape
(S, 4), the terminal mask and the book's gamma (or another, ``mdp(gamma=0.5)``).
"""
import numpy as np

from rlcourse.envs.tabular import FiniteMDP, TabularEnv

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])  # (row, col) change of each action
ARROWS = "↑→↓←"


def _grid_moves(n_rows: int, n_cols: int):
    """Next state of every (s, a) on an open grid, shape (S, 4), and whether it hit the edge."""
    rows, cols = np.divmod(np.arange(n_rows * n_cols), n_cols)
    target_rows = rows[:, None] + MOVES[:, 0]
    target_cols = cols[:, None] + MOVES[:, 1]
    off_grid = (target_rows < 0) | (target_rows >= n_rows) | (target_cols < 0) | (target_cols >= n_cols)
    next_rows = np.where(off_grid, rows[:, None], target_rows)
    next_cols = np.where(off_grid, cols[:, None], target_cols)
    return next_rows * n_cols + next_cols, off_grid


def _deterministic_P(next_state: np.ndarray) -> np.ndarray:
    """P[s, a, s'] = 1 where s' = next_state[s, a]; shape (S, A, S)."""
    n_states = next_state.shape[0]
    return (next_state[:, :, None] == np.arange(n_states)).astype(float)


class GridWorld4x4Env(TabularEnv):
    """The 4x4 gridworld of Sutton & Barto Example 4.1 (Fig 4.1).

    Episodes start in a uniformly drawn non-terminal state and end on reaching a shaded corner.
    Terminal states are absorbing with reward 0 in the model.
    """

    shape = (4, 4)
    gamma = 1.0

    def __init__(self):
        super().__init__(self._build(self.gamma), start_states=np.arange(1, 15))

    @classmethod
    def _build(cls, gamma) -> FiniteMDP:
        next_state, _ = _grid_moves(*cls.shape)
        terminal = np.zeros(16, dtype=bool)
        terminal[[0, 15]] = True
        next_state[terminal] = np.flatnonzero(terminal)[:, None]  # absorbing
        R = np.where(terminal[:, None], 0.0, -1.0) * np.ones((1, 4))
        return FiniteMDP(_deterministic_P(next_state), R, terminal, gamma)

    def mdp(self, gamma: float | None = None) -> FiniteMDP:
        """The model as arrays, with the book's gamma = 1 unless ``gamma`` is given."""
        return super().mdp() if gamma is None else self._build(gamma)


class GridWorld5x5Env(TabularEnv):
    """The 5x5 gridworld of Sutton & Barto Example 3.5 (Figs 3.2 and 3.5).

    A continuing task: nothing terminates (register it with a time limit). Episodes start in a
    uniformly drawn cell.
    """

    shape = (5, 5)
    gamma = 0.9
    A, A_PRIME, B, B_PRIME = 1, 21, 3, 13  # (0, 1), (4, 1), (0, 3), (2, 3)

    def __init__(self):
        super().__init__(self._build(self.gamma), start_states=np.arange(25))

    @classmethod
    def _build(cls, gamma) -> FiniteMDP:
        next_state, off_grid = _grid_moves(*cls.shape)
        R = np.where(off_grid, -1.0, 0.0)
        for special, target, reward in ((cls.A, cls.A_PRIME, 10.0), (cls.B, cls.B_PRIME, 5.0)):
            next_state[special] = target
            R[special] = reward
        return FiniteMDP(_deterministic_P(next_state), R, np.zeros(25, dtype=bool), gamma)

    def mdp(self, gamma: float | None = None) -> FiniteMDP:
        """The model as arrays, with the book's gamma = 0.9 unless ``gamma`` is given."""
        return super().mdp() if gamma is None else self._build(gamma)
