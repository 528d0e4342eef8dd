"""The short corridor with switched actions of Sutton & Barto Example 13.1 (Figures 13.1, 13.2).

Three non-terminal states in a row, then the goal. In states 0 and 2 ``RIGHT`` moves right and
``LEFT`` moves left (walking into the wall at the left end leaves the agent in state 0); in
state 1 the actions are switched. Every step pays -1, the step into the goal included, and
gamma = 1, so a return is minus the episode's length.

The agent of the book cannot tell the states apart (every state has the same features), so
the best policy is stochastic: with p = pi(RIGHT) the value of the start state is
J(p) = (2p - 4) / (p (1 - p)) (``corridor_value``), largest at p* = 2 - sqrt(2).
The observation is the true state anyway, so that a baseline may depend on it; a policy of the
book ignores it.

``transition`` holds the dynamics once, for arrays of states and actions;
``ShortCorridorEnv`` is one episode behind the gymnasium API, and the vectorised figures call
``transition`` with one state per run.
"""
import gymnasium as gym
import numpy as np

LEFT, RIGHT = 0, 1
START, GOAL = 0, 3
N_STATES = 4  # 0, 1, 2 and the goal
REWARD = -1.0


def transition(states, actions):
    """One step from each (state, action) pair.

    Args:
        states: ints in {0, 1, 2}, shape (n,) or ().
        actions: ints in {LEFT, RIGHT}, same shape.

    Returns:
        (next_states, rewards, terminated): int, float and bool arrays of the input shape.
    """
    states, actions = np.asarray(states), np.asarray(actions)
    if np.any((states < 0) | (states >= GOAL)):
        raise ValueError("cannot step from the goal (or a state outside 0..2): the episode has ended")
    forward = np.where(states == 1, actions == LEFT, actions == RIGHT)
    next_states = np.where(forward, states + 1, np.maximum(states - 1, 0))
    return next_states, np.full(states.shape, REWARD), next_states == GOAL


def corridor_value(p):
    """v_pi(start) = J(p) of the policy that goes right with probability ``p`` (0 < p < 1).

    Solves v_0 = -1 + p v_1 + (1 - p) v_0, v_1 = -1 + p v_0 + (1 - p) v_2, v_2 = -1 + (1 - p) v_1:
    J(p) = (2p - 4) / (p (1 - p)). Array in, array out.
    """
    p = np.asarray(p, dtype=float)
    if np.any((p <= 0) | (p >= 1)):
        raise ValueError("p must lie strictly between 0 and 1 (otherwise the goal is never reached)")
    return (2 * p - 4) / (p * (1 - p))


def corridor_value_derivative(p):
    """dJ/dp of ``corridor_value``: (2p^2 - 8p + 4) / (p (1 - p))^2, zero at p* = 2 - sqrt(2)."""
    p = np.asarray(p, dtype=float)
    return (2 * p ** 2 - 8 * p + 4) / (p * (1 - p)) ** 2


OPTIMAL_P = 2 - np.sqrt(2)


class ShortCorridorEnv(gym.Env):
    """Example 13.1 behind the gymnasium API: observations 0, 1, 2 and 3 (the goal).

    Actions 0 (``LEFT``) and 1 (``RIGHT``); reward -1 on every step; ``terminated`` on reaching
    the goal. Register with a time limit for learners that may never get there.
    """

    metadata = {"render_modes": []}

    def __init__(self):
        self.observation_space = gym.spaces.Discrete(N_STATES)
        self.action_space = gym.spaces.Discrete(2)
        self._state = START

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._state = START
        return START, {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (left) or 1 (right), got {action!r}")
        if self._state == GOAL:
            raise ValueError("the episode has ended: call reset()")
        next_state, reward, terminated = transition(self._state, action)
        self._state = int(next_state)
        return self._state, float(reward), bool(terminated), False, {}
