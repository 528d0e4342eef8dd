"""Chapter 5, part 2: tile coding and semi-gradient Sarsa on Mountain Car (Sutton & Barto 10.1).

A tile coder covers a box of d dimensions with ``n_tilings`` grids of ``tiles_per_dim`` tiles per
dimension, each grid offset from the first by a fraction of a tile: tiling k is displaced by
k * (1, 3, 5, ...) / n_tilings tiles (the asymmetric offsets the book recommends, section 9.5.4).
Each grid has one extra tile per dimension so that the displaced grids still cover the box. A
point activates one tile per tiling; its index in a table of ``table_size`` weights is the
tile's position in the list of all tiles when they fit (no collisions), else a fixed
multiplicative hash of it (deterministic across runs and machines, unlike Python's ``hash``).
"""
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

@dataclass(frozen=True)
class TileCoder:
    """Tile coding of the box [lows, highs] (each of shape (d,))."""

    lows: tuple
    highs: tuple
    n_tilings: int = 8
    tiles_per_dim: int = 8
    table_size: int = 4096

    def __post_init__(self):
        if len(self.lows) != len(self.highs) or any(h <= lo for lo, h in zip(self.lows, self.highs)):
            raise ValueError(f"need lows < highs of equal length, got {self.lows} and {self.highs}")
        if self.n_tilings < 1 or self.tiles_per_dim < 1 or self.table_size < 1:
            raise ValueError("n_tilings, tiles_per_dim and table_size must be >= 1")

    @property
    def n_tiles(self) -> int:
        """Tiles over all tilings (before hashing)."""
        return self.n_tilings * (self.tiles_per_dim + 1) ** len(self.lows)

    def tiles(self, point) -> np.ndarray:
        """The active tiles of ``point`` (shape (d,), clipped to the box): int64 (n_tilings,)."""
        lows, highs = np.asarray(self.lows, dtype=float), np.asarray(self.highs, dtype=float)
        scaled = (np.clip(np.asarray(point, dtype=float), lows, highs) - lows) / (highs - lows) * self.tiles_per_dim
        d, k = len(lows), np.arange(self.n_tilings)[:, None]
        offsets = k * (2 * np.arange(d) + 1) / self.n_tilings % 1.0  # (n_tilings, d), in tiles
        coords = np.floor(scaled + offsets).astype(np.int64)  # 0 .. tiles_per_dim
        flat = np.ravel_multi_index(tuple(coords.T), (self.tiles_per_dim + 1,) * d)
        index = k[:, 0] * (self.tiles_per_dim + 1) ** d + flat
        if self.n_tiles <= self.table_size:
            return index
        return (index * 2654435761) % (2 ** 32) % self.table_size  # Knuth's multiplicative hash


def mountain_car_coder(n_tilings=8, table_size=4096) -> TileCoder:
    """The book's coder for Mountain Car: 8 tilings of 8 x 8 tiles over position and velocity."""
    return TileCoder(lows=(-1.2, -0.07), highs=(0.5, 0.07), n_tilings=n_tilings, tiles_per_dim=8,
                     table_size=table_size)


def mountain_car(max_episode_steps=100_000):
    """gymnasium's MountainCar-v0 with its 200-step time limit lifted (the book has none)."""
    return gym.make("MountainCar-v0", max_episode_steps=max_episode_steps)


# --- Exercise --------------------------------------------------------------------------------

def semi_gradient_sarsa(env, coder, n_episodes, alpha, epsilon, rng, seed=None, max_steps=None):
    """Episodic semi-gradient Sarsa with tile coding (Sutton & Barto section 10.1), w starting at 0.

    q(s, a, w) is the sum of w[a, i] over the active tiles i = coder.tiles(s) (one weight table
    per action, shape (n_actions, coder.table_size)). Actions are epsilon-greedy on q, ties
    broken uniformly with ``rng``. After each step, with A' chosen in S',
    w[A, tiles(S)] += alpha * (R + q(S', A') - q(S, A)); at a terminal S' the target is R; when an
    episode is truncated the target bootstraps from the greedy action in S'. No discount.

    Args:
        env: gymnasium environment with a Box observation space and Discrete actions.
        coder: TileCoder.
        n_episodes: int.
        alpha: step size (the book divides by the number of tilings: 0.5 / 8).
        epsilon: exploration probability.
        rng: numpy Generator.
        seed: passed to the first ``env.reset``.
        max_steps: None, or a cap on the steps of each episode (the episode is then cut).

    Returns:
        (w, steps): w of shape (n_actions, table_size), steps of shape (n_episodes,) int64.
    """
    n_actions = int(env.action_space.n)
    w = np.zeros((n_actions, coder.table_size))
    steps = np.zeros(n_episodes, dtype=np.int64)

    def choose(q):
        if rng.random() < epsilon:
            return int(rng.integers(n_actions))
        best = np.flatnonzero(q == q.max())
        return int(best[0]) if len(best) == 1 else int(best[rng.integers(len(best))])

    for i in range(n_episodes):
        observation, _ = env.reset(seed=seed if i == 0 else None)
        tiles = coder.tiles(observation)
        q = w[:, tiles].sum(axis=1)
        action = choose(q)
        while True:
            observation, reward, terminated, truncated, _ = env.step(action)
            steps[i] += 1
            cut = max_steps is not None and steps[i] >= max_steps
            if terminated:
                w[action, tiles] += alpha * (reward - q[action])
                break
            next_tiles = coder.tiles(observation)
            next_q = w[:, next_tiles].sum(axis=1)
            if truncated or cut:
                w[action, tiles] += alpha * (reward + next_q.max() - q[action])
                break
            next_action = choose(next_q)
            w[action, tiles] += alpha * (reward + next_q[next_action] - q[action])
            tiles, action = next_tiles, next_action
            q = w[:, tiles].sum(axis=1)
    return w, steps


def cost_to_go(w, coder, n=40) -> tuple:
    """-max_a q(s, a, w) on an n x n grid of positions and velocities: (positions, velocities,
    values of shape (n, n), rows by velocity)."""
    positions = np.linspace(coder.lows[0], coder.highs[0], n)
    velocities = np.linspace(coder.lows[1], coder.highs[1], n)
    values = np.array([[-w[:, coder.tiles((p, v))].sum(axis=1).max() for p in positions] for v in velocities])
    return positions, velocities, values
