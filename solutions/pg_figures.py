"""The data of chapter 6's short-corridor figures, vectorised across runs (numpy).

Sutton & Barto Example 13.1 and Figures 13.1 and 13.2, and the variance of three gradient
estimators. The corridor's policy has the same features in every state
(``policy_gradient.CORRIDOR_FEATURES``), so its score is always a multiple of (1, -1):
grad ln pi(A_t) = c_t (1, -1) with c_t = 1[A_t = right] - p. The code below keeps only the
scalar c_t.

REINFORCE here follows ``policy_gradient``'s convention (the book's gamma^t factor): after
each episode, theta <- theta + alpha sum_t gamma^t delta_t grad ln pi(A_t), every score at the
theta the episode started with, and the baseline w updated step by step as in the book's loop.
"""
from dataclasses import dataclass

import numpy as np

from rlcourse.envs.short_corridor import GOAL, OPTIMAL_P, corridor_value, corridor_value_derivative, transition
from solutions.policy_gradient import CORRIDOR_THETA0

V_STAR = float(corridor_value(OPTIMAL_P))


def p_right(theta):
    """pi(right) of corridor preferences ``theta`` of shape (..., 2)."""
    theta = np.asarray(theta, dtype=float)
    return 1.0 / (1.0 + np.exp(theta[..., 1] - theta[..., 0]))


def corridor_learning_curves(n_runs, n_episodes, alpha_theta, rng, alpha_w=None, gamma=1.0,
                             theta0=CORRIDOR_THETA0, max_length=100_000):
    """REINFORCE (with the baseline v(s, w) = w of Figure 13.2 when ``alpha_w`` is given) in
    ``n_runs`` independent runs at once, one array lane per run.

    Every lane plays its episode i in lock-step with the others (steps past a lane's own end
    are masked); then each lane's w and theta are updated as ``policy_gradient.reinforce_update``
    and ``reinforce_baseline_update`` do for one run. Only the preference difference
    d = theta_right - theta_left matters (the score is c_t (1, -1)), so only d is kept:
    d <- d + 2 alpha sum_t gamma^t delta_t c_t.

    Args:
        n_runs, n_episodes: the runs and episodes per run.
        alpha_theta, alpha_w: step sizes (the book's alpha^theta, alpha^w).
        rng: numpy Generator (one uniform draw per lane and step).
        gamma: discount factor (1 in the book).
        theta0: the initial preferences, shape (2,) (default: pi(right) = 0.05).
        max_length: episodes longer than this fail loudly (a policy that never reaches the goal).

    Returns:
        float array (n_runs, n_episodes) of the undiscounted return of every episode.
    """
    d = np.full(n_runs, float(theta0[0] - theta0[1]))  # theta_right - theta_left (x(s, right) = (1, 0))
    w = np.zeros(n_runs)
    returns = np.zeros((n_runs, n_episodes))
    for i in range(n_episodes):
        state = np.zeros(n_runs, dtype=np.int64)
        active = np.ones(n_runs, dtype=bool)
        actions, masks = [], []
        while active.any():
            if len(actions) >= max_length:
                raise RuntimeError(f"an episode of {len(actions)} steps: the policy hardly reaches the goal")
            right = rng.random(n_runs) < 1.0 / (1.0 + np.exp(-d))
            actions.append(right)
            masks.append(active.copy())
            moved, _, done = transition(np.where(active, state, 0), right.astype(np.int64))
            state = np.where(active, moved, state)
            active &= ~done
        masks = np.array(masks, dtype=float)            # (T_max, n_runs): step t belongs to the episode
        rewards = -1.0 * masks                          # every step pays -1, the last one included
        g = np.zeros_like(rewards)
        future = np.zeros(n_runs)
        for t in reversed(range(len(rewards))):
            future = rewards[t] + gamma * future
            g[t] = future
        returns[:, i] = rewards.sum(axis=0)
        deltas = g.copy()
        if alpha_w:  # the book's loop: delta_t = G_t - w uses the w after steps 0..t-1
            for t in range(len(g)):
                deltas[t] = g[t] - w
                w += alpha_w * deltas[t] * masks[t]
        c = np.array(actions, dtype=float) - 1.0 / (1.0 + np.exp(-d))  # scores at the episode's theta
        discounts = gamma ** np.arange(len(g))[:, None]
        d += 2 * alpha_theta * np.sum(discounts * deltas * c * masks, axis=0)
    return returns


@dataclass
class EstimatorStudy:
    """Per-episode gradient estimates dJ/dtheta_0 of three estimators at one theta, and the
    exact value. Each estimate array has shape (n_episodes,)."""

    p: float
    exact: float
    full_return: np.ndarray
    reward_to_go: np.ndarray
    baseline: np.ndarray


def corridor_state_values(p):
    """v_pi(s) of the corridor for s = 0, 1, 2 (gamma = 1), from the Bellman equations."""
    v0 = float(corridor_value(p))
    v1 = v0 + 1.0 / p
    return np.array([v0, v1, -1.0 + (1.0 - p) * v1])


def estimator_study(p, n_episodes, rng):
    """One-episode estimates of dJ/dtheta_0 at pi(right) = ``p`` (gamma = 1), all episodes at once.

    - full return: G_0 sum_t grad ln pi(A_t), the estimator of the trajectory derivation;
    - reward-to-go: sum_t G_t grad ln pi(A_t) (causality: drop the rewards before t);
    - baseline: sum_t (G_t - v_pi(S_t)) grad ln pi(A_t), with the true state values.

    The exact gradient is dJ/dp * dp/dtheta_0 = J'(p) p (1 - p).
    """
    values = corridor_state_values(p)
    state = np.zeros(n_episodes, dtype=np.int64)
    active = np.ones(n_episodes, dtype=bool)
    sum_c, cum_c, rtg, base, g0 = (np.zeros(n_episodes) for _ in range(5))
    while active.any():
        right = rng.random(n_episodes) < p
        c = np.where(active, right - p, 0.0)
        sum_c += c
        cum_c += c
        base += np.where(active, values[np.minimum(state, GOAL - 1)], 0.0) * c
        moved, reward, done = transition(np.where(active, state, 0), right.astype(np.int64))
        reward = np.where(active, reward, 0.0)
        rtg += reward * cum_c
        g0 += reward
        state = np.where(active, moved, state)
        active &= ~done
    exact = float(corridor_value_derivative(p) * p * (1 - p))
    return EstimatorStudy(p, exact, g0 * sum_c, rtg, rtg - base)


def first_episode_within(curve, target, margin):
    """The first episode (1-based) from which the running mean of ``curve`` over 20 episodes
    stays above ``target - margin`` ... for the rest of the curve; None if it never does."""
    curve = np.asarray(curve, dtype=float)
    window = 20
    smoothed = np.convolve(curve, np.ones(window) / window, mode="valid")
    below = np.flatnonzero(smoothed < target - margin)
    if len(below) == 0:
        return 1
    if below[-1] == len(smoothed) - 1:
        return None
    return int(below[-1] + 1 + window)
