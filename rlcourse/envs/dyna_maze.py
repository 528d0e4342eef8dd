"""The mazes of Sutton & Barto section 8.2-8.3: the Dyna maze, the blocking and the shortcut maze.

All three are 6 x 9 grids with walls. States are cell indices ``row * 9 + col`` (wall cells are
states that no move enters). Actions follow gymnasium's CliffWalking: 0 up, 1 right, 2 down,
3 left. A move into a wall or off the grid leaves the agent where it is. Every step pays 0,
except the step into the goal, which pays +1 and ends the episode.

- ``DynaMazeEnv`` (Example 8.1, Figure 8.2): start (2, 0), goal (0, 8), walls (1..3, 2),
  (4, 5) and (0..2, 7); the shortest path takes 14 steps.
- ``BlockingMazeEnv`` (Example 8.2, Figure 8.4): start (5, 3), goal (0, 8); a wall along row 3
  leaves a gap at its right end (column 8) for the first 1000 steps, then moves one cell right
  so that the gap is at its left end (column 0).
- ``ShortcutMazeEnv`` (Example 8.3, Figure 8.5): the same start and goal; the wall along row 3
  has its gap at the left end (column 0); after 3000 steps a second gap opens at its right end.

The changing mazes switch after a given number of steps (``switch_step``) counted over the
environment's whole life, across episodes: the step that takes the count to ``switch_step`` is
the last one in the old maze, wherever the agent is and even in the middle of an episode. An
agent that stands in a cell that becomes a wall simply moves out of it. ``reset`` keeps the
count; ``reset(options={"reset_clock": True})`` sets it back to 0 (a fresh maze).

``transitions(walls)`` gives the deterministic dynamics of a layout as arrays, which the
vectorised experiments use directly, and ``mdp()`` the current layout as a ``FiniteMDP``.
"""
import gymnasium as gym
import numpy as np

from rlcourse.envs.tabular import FiniteMDP

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])  # (row, col) change of each action
SHAPE = (6, 9)


def transitions(walls, goal, shape=SHAPE):
    """The dynamics of one layout: next state and reward of every (state, action).

    Args:
        walls: iterable of (row, col) wall cells.
        goal: (row, col) of the goal; moves out of it are defined as staying there.
        shape: (n_rows, n_cols).

    Returns:
        (next_state, reward): int64 array of shape (S, 4) and float array of shape (S, 4),
        S = n_rows * n_cols; the reward is 1.0 exactly for the moves that enter the goal.
    """
    n_rows, n_cols = shape
    blocked = np.zeros(shape, dtype=bool)
    for row, col in walls:
        blocked[row, col] = True
    rows, cols = np.divmod(np.arange(n_rows * n_cols), n_cols)
    target_rows = rows[:, None] + MOVES[:, 0]
    target_cols = cols[:, None] + MOVES[:, 1]
    inside = (target_rows >= 0) & (target_rows < n_rows) & (target_cols >= 0) & (target_cols < n_cols)
    inside[inside] = ~blocked[target_rows[inside], target_cols[inside]]
    next_state = np.where(inside, target_rows * n_cols + target_cols, (rows * n_cols + cols)[:, None])
    goal_state = goal[0] * n_cols + goal[1]
    next_state[goal_state] = goal_state
    reward = np.where(next_state == goal_state, 1.0, 0.0)
    reward[goal_state] = 0.0
    return next_state.astype(np.int64), reward


class MazeEnv(gym.Env):
    """A 6 x 9 maze whose walls may change once, after ``switch_step`` steps (see the module).

    Subclasses set ``start``, ``goal``, ``walls`` and, for a changing maze, ``new_walls`` and
    the default ``switch_step``.
    """

    metadata = {"render_modes": []}
    shape = SHAPE
    gamma = 0.95  # the book's discount for these mazes
    start: tuple
    goal: tuple
    walls: tuple
    new_walls: tuple | None = None
    default_switch_step: int | None = None

    def __init__(self, switch_step: int | None = None):
        switch_step = self.default_switch_step if switch_step is None else switch_step
        if self.new_walls is not None and (not isinstance(switch_step, (int, np.integer)) or switch_step < 0):
            raise ValueError(f"switch_step must be an int >= 0, got {switch_step!r}")
        self.switch_step = switch_step
        self.observation_space = gym.spaces.Discrete(self.shape[0] * self.shape[1])
        self.action_space = gym.spaces.Discrete(4)
        self.start_state = int(np.ravel_multi_index(self.start, self.shape))
        self.goal_state = int(np.ravel_multi_index(self.goal, self.shape))
        self._tables = [transitions(self.walls, self.goal, self.shape)]
        if self.new_walls is not None:
            self._tables.append(transitions(self.new_walls, self.goal, self.shape))
        self.total_steps = 0  # steps over the environment's life, across episodes
        self._state = None

    @property
    def switched(self) -> bool:
        """Whether the walls have changed (after ``switch_step`` steps)."""
        return self.new_walls is not None and self.total_steps >= self.switch_step

    def current_walls(self) -> tuple:
        return self.new_walls if self.switched else self.walls

    def table(self):
        """(next_state, reward), shapes (S, 4), of the layout in force now."""
        return self._tables[1 if self.switched else 0]

    def mdp(self, gamma: float | None = None) -> FiniteMDP:
        """The layout in force now as a FiniteMDP: P (S, 4, S), R (S, 4), the goal terminal."""
        next_state, reward = self.table()
        n_states = next_state.shape[0]
        P = (next_state[:, :, None] == np.arange(n_states)).astype(float)
        terminal = np.zeros(n_states, dtype=bool)
        terminal[self.goal_state] = True
        return FiniteMDP(P, reward, terminal, self.gamma if gamma is None else gamma)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options and options.get("reset_clock"):
            self.total_steps = 0
        self._state = self.start_state
        return self._state, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (up), 1 (right), 2 (down) or 3 (left), got {action!r}")
        if self._state is None or self._state == self.goal_state:
            raise ValueError("the episode has ended (or not begun): call reset() first")
        next_state, reward = self.table()
        s, a = self._state, int(action)
        self._state = int(next_state[s, a])
        self.total_steps += 1
        return self._state, float(reward[s, a]), self._state == self.goal_state, False, {}


class DynaMazeEnv(MazeEnv):
    """The Dyna maze of Example 8.1 (Figure 8.2)."""

    start, goal = (2, 0), (0, 8)
    walls = ((1, 2), (2, 2), (3, 2), (4, 5), (0, 7), (1, 7), (2, 7))


class BlockingMazeEnv(MazeEnv):
    """The blocking maze of Example 8.2 (Figure 8.4): the gap moves from the right to the left
    end of the wall after ``switch_step`` (default 1000) steps."""

    start, goal = (5, 3), (0, 8)
    walls = tuple((3, col) for col in range(0, 8))
    new_walls = tuple((3, col) for col in range(1, 9))
    default_switch_step = 1000


class ShortcutMazeEnv(MazeEnv):
    """The shortcut maze of Example 8.3 (Figure 8.5): a gap opens at the right end of the wall
    after ``switch_step`` (default 3000) steps, beside the one at the left end."""

    start, goal = (5, 3), (0, 8)
    walls = tuple((3, col) for col in range(1, 9))
    new_walls = tuple((3, col) for col in range(1, 8))
    default_switch_step = 3000
