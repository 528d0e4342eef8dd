"""The 1000-state random walk of Sutton & Barto Example 9.1.

States 1..1000 in a row, terminal 0 (left end) and 1001 (right end). Each episode starts in
state 500. The action chooses the direction (0 left, 1 right); the walk then jumps to one of the
100 neighbouring states on that side, each with probability 1/100 (the environment draws the
distance from ``self.np_random``). A jump beyond an end lands in that end's terminal state, with
reward -1 on the left and +1 on the right; every other transition pays 0. The book's policy picks
the direction uniformly at random.
"""
import gymnasium as gym
import numpy as np


class RandomWalk1000Env(gym.Env):
    """Observations are state numbers 0..n_states+1 (0 and n_states+1 terminal)."""

    metadata = {"render_modes": []}

    def __init__(self, n_states: int = 1000, max_jump: int = 100):
        if n_states < 1 or max_jump < 1:
            raise ValueError(f"n_states and max_jump must be >= 1, got {n_states} and {max_jump}")
        self.n_states, self.max_jump = n_states, max_jump
        self.start_state = n_states // 2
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
        jump = int(self.np_random.integers(1, self.max_jump + 1))
        self._state = int(np.clip(self._state + (jump if action == 1 else -jump), 0, self.n_states + 1))
        terminated = self._state in (0, self.n_states + 1)
        reward = -1.0 if self._state == 0 else (1.0 if self._state == self.n_states + 1 else 0.0)
        return self._state, reward, terminated, False, {}

    def random_policy_model(self):
        """The Markov chain of the uniform random policy over the non-terminal states.

        Returns:
            (P, r, start): P of shape (n, n) the probabilities of moving between non-terminal
            states 1..n (row i is state i + 1; the rest of each row's mass terminates), r of
            shape (n,) the expected reward of a step from each state, start of shape (n,) the
            start distribution.
        """
        n, k = self.n_states, self.max_jump
        p, r = np.zeros((n, n)), np.zeros(n)
        for i in range(n):
            for direction in (-1, 1):
                targets = i + direction * np.arange(1, k + 1)
                inside = targets[(targets >= 0) & (targets < n)]
                p[i, inside] += 0.5 / k
                r[i] += direction * 0.5 * (k - len(inside)) / k
        start = np.zeros(n)
        start[self.start_state - 1] = 1.0
        return p, r, start

    def true_values(self) -> np.ndarray:
        """v_pi of the uniform random policy (no discount) for states 1..n, shape (n,)."""
        p, r, _ = self.random_policy_model()
        return np.linalg.solve(np.eye(self.n_states) - p, r)

    def on_policy_distribution(self) -> np.ndarray:
        """mu(s) for states 1..n, shape (n,): the expected visits per episode eta solve
        eta = start + eta P (Sutton & Barto eq. 9.2), normalised to sum to 1."""
        p, _, start = self.random_policy_model()
        eta = np.linalg.solve(np.eye(self.n_states) - p.T, start)
        return eta / eta.sum()
