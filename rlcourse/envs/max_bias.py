"""The maximization-bias MDP of Sutton & Barto Example 6.7 (Figure 6.5).

Episodes start in state A, which offers two actions: ``LEFT`` goes to state B, ``RIGHT`` ends
the episode; both pay 0. Every action in B ends the episode with a reward drawn from
Normal(-0.1, 1). Going left is therefore always a mistake (expected return -0.1), yet a learner
that maximises over noisy estimates of B's many actions tends to believe otherwise.

``transition`` holds the dynamics once, for arrays of states and actions; ``MaxBiasEnv`` is one
episode at a time behind the gymnasium API and the vectorised experiments call ``transition``
directly on one state per run.
"""
import gymnasium as gym
import numpy as np

A, B, TERMINAL = 0, 1, 2
LEFT, RIGHT = 0, 1


def transition(states, actions, rng, reward_mean=-0.1, reward_std=1.0):
    """One step from each of the given (state, action) pairs.

    In A, actions other than ``LEFT`` and ``RIGHT`` are not available (see ``action_mask``);
    taking one anyway leaves the agent in A with reward 0, like walking into a wall.

    Args:
        states: ints in {A, B}, shape (n,) or ().
        actions: ints, same shape.
        rng: numpy Generator for B's rewards (one normal draw per state in B).
        reward_mean, reward_std: the distribution of B's rewards.

    Returns:
        (next_states, rewards, terminated): int, float and bool arrays of the input shape.
    """
    states, actions = np.asarray(states), np.asarray(actions)
    if np.any(states == TERMINAL):
        raise ValueError("cannot step from the terminal state: the episode has ended")
    in_b = states == B
    from_a = np.where(actions == LEFT, B, np.where(actions == RIGHT, TERMINAL, A))
    next_states = np.where(in_b, TERMINAL, from_a)
    rewards = np.zeros(states.shape)
    rewards[in_b] = rng.normal(reward_mean, reward_std, size=int(np.count_nonzero(in_b)))
    return next_states, rewards, next_states == TERMINAL


def action_mask(state: int, n_actions: int) -> np.ndarray:
    """int8 mask of the actions available in ``state``, shape (n_actions,): 2 in A, all in B."""
    mask = np.ones(n_actions, dtype=np.int8)
    if state == A:
        mask[2:] = 0
    return mask


class MaxBiasEnv(gym.Env):
    """Example 6.7 behind the gymnasium API: observations 0 (A), 1 (B), 2 (terminal).

    ``info["action_mask"]`` (as in gymnasium's Taxi) marks the actions available in the new
    state: ``LEFT`` and ``RIGHT`` in A, all ``n_b_actions`` in B.

    Args:
        n_b_actions: how many actions B offers (the action space's size), at least 2. The
            book does not give the number; 10 reproduces Figure 6.5.
    """

    metadata = {"render_modes": []}

    def __init__(self, n_b_actions: int = 10, reward_mean: float = -0.1, reward_std: float = 1.0):
        if n_b_actions < 2:
            raise ValueError(f"n_b_actions must be >= 2 (A has two actions), got {n_b_actions}")
        if reward_std < 0:
            raise ValueError(f"reward_std must be >= 0, got {reward_std}")
        self.n_b_actions = n_b_actions
        self.reward_mean, self.reward_std = reward_mean, reward_std
        self.observation_space = gym.spaces.Discrete(3)
        self.action_space = gym.spaces.Discrete(n_b_actions)
        self._state = A

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._state = A
        return A, {"action_mask": action_mask(A, self.n_b_actions)}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an int in 0..{self.n_b_actions - 1}, got {action!r}")
        next_state, reward, terminated = transition(self._state, action, self.np_random,
                                                    self.reward_mean, self.reward_std)
        self._state = int(next_state)
        return (self._state, float(reward), bool(terminated), False,
                {"action_mask": action_mask(self._state, self.n_b_actions)})
