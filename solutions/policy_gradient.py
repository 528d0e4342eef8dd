"""Chapter 6, policy gradient in numpy: softmax and Gaussian policies and their scores,
returns-to-go, and REINFORCE (with and without a baseline) on the short corridor.

Conventions. ``rewards[t]`` is R_{t+1}. The REINFORCE updates here are the book's (Sutton &
Barto section 13.3 and 13.4): each step's term carries the factor gamma^t,
theta <- theta + alpha * sum_t gamma^t G_t grad ln pi(A_t | S_t). They are applied once at the
end of an episode, every score evaluated at the theta the episode started with; a baseline's
w is updated step by step, as in the book's loop. (The book's pseudocode also moves theta step
by step inside that loop; on the short corridor that version is unstable: after a long
episode the later steps' scores, taken at an already lowered pi(right), push it lower still,
and in 2 of 5 runs at alpha = 2^-12 pi(right) collapsed to 0 and the goal was never reached
again.) On the short corridor gamma = 1, so the factor gamma^t is 1 there anyway.
"""
from dataclasses import dataclass

import numpy as np

from rlcourse.envs.short_corridor import LEFT, RIGHT

# x(s, a) of Example 13.1: the same for every state. Row a is the feature vector of action a.
CORRIDOR_FEATURES = np.array([[0.0, 1.0],   # x(s, left)
                              [1.0, 0.0]])  # x(s, right)
# Preferences at which pi(right) = 0.05, the start of Figures 13.1 and 13.2.
CORRIDOR_THETA0 = np.array([-0.5, 0.5]) * np.log(19.0)


def softmax_probabilities(theta, features):
    """pi(a | s) of the linear softmax policy, pi(a|s) = exp(theta . x(s,a)) / sum_b exp(theta . x(s,b)).

    Args:
        theta: shape (d,).
        features: x(s, a) of N states, shape (N, A, d) (or (A, d) for one state).

    Returns:
        float array of shape (N, A) (or (A,)): each row sums to 1.
    """
    preferences = np.asarray(features, dtype=float) @ np.asarray(theta, dtype=float)
    preferences = preferences - preferences.max(axis=-1, keepdims=True)
    weights = np.exp(preferences)
    return weights / weights.sum(axis=-1, keepdims=True)


def _check_actions(actions, n_actions, n):
    actions = np.asarray(actions)
    if actions.shape != (n,) or not np.issubdtype(actions.dtype, np.integer):
        raise ValueError(f"actions must be {n} integers, one per state, got {actions!r}")
    if np.any((actions < 0) | (actions >= n_actions)):
        raise ValueError(f"actions must lie in 0..{n_actions - 1}, got {actions}")
    return actions


@dataclass
class CorridorRun:
    """What ``reinforce_corridor`` returns: ``returns[i]`` is episode i's return; ``theta``
    the preferences after the last episode."""

    returns: np.ndarray
    theta: np.ndarray


# --- Exercises -------------------------------------------------------------------------------

def softmax_log_prob(theta, features, actions):
    """ln pi(A_n | S_n) of the linear softmax policy for each of N states.

    ln pi(a|s) = theta . x(s,a) - ln sum_b exp(theta . x(s,b)), computed stably (subtract the
    largest preference before exponentiating), so that preferences of 1000 give no overflow.

    Args:
        theta: shape (d,).
        features: x(s, a), shape (N, A, d).
        actions: the action taken in each state, ints of shape (N,).

    Returns:
        float array of shape (N,).

    Raises:
        ValueError: unless ``actions`` are N integers in 0..A-1 (``_check_actions``).
    """
    features = np.asarray(features, dtype=float)
    actions = _check_actions(actions, features.shape[1], features.shape[0])
    preferences = features @ np.asarray(theta, dtype=float)
    top = preferences.max(axis=1)
    log_normaliser = top + np.log(np.exp(preferences - top[:, None]).sum(axis=1))
    return preferences[np.arange(len(actions)), actions] - log_normaliser


def softmax_score(theta, features, actions):
    """The score grad_theta ln pi(A_n | S_n) of the linear softmax policy, in closed form:
    x(s, a) - sum_b pi(b|s) x(s, b).

    Args:
        theta: shape (d,).
        features: x(s, a), shape (N, A, d).
        actions: ints of shape (N,).

    Returns:
        float array of shape (N, d).

    Raises:
        ValueError: unless ``actions`` are N integers in 0..A-1 (``_check_actions``).
    """
    features = np.asarray(features, dtype=float)
    actions = _check_actions(actions, features.shape[1], features.shape[0])
    probabilities = softmax_probabilities(theta, features)
    expected = np.einsum("na,nad->nd", probabilities, features)
    return features[np.arange(len(actions)), actions] - expected


def gaussian_log_prob(mean, log_std, actions):
    """ln pi(a | s) of a Gaussian policy with independent action dimensions.

    ln N(a; mu, sigma^2) = -(a - mu)^2 / (2 sigma^2) - ln sigma - ln(2 pi) / 2 per dimension,
    summed over the k dimensions, with sigma = exp(log_std).

    Args:
        mean: mu(s), shape (N, k).
        log_std: ln sigma, shape (N, k) or (k,) (broadcast).
        actions: shape (N, k).

    Returns:
        float array of shape (N,).
    """
    mean, actions = np.asarray(mean, dtype=float), np.asarray(actions, dtype=float)
    log_std = np.broadcast_to(np.asarray(log_std, dtype=float), mean.shape)
    z = (actions - mean) / np.exp(log_std)
    return np.sum(-0.5 * z ** 2 - log_std - 0.5 * np.log(2 * np.pi), axis=-1)


def gaussian_score(mean, log_std, actions):
    """The Gaussian policy's score with respect to its mean and its log standard deviation.

    d ln pi / d mu = (a - mu) / sigma^2 and d ln pi / d ln sigma = (a - mu)^2 / sigma^2 - 1,
    per dimension.

    Args:
        mean, log_std, actions: as for ``gaussian_log_prob``.

    Returns:
        (d_mean, d_log_std): two float arrays of shape (N, k).
    """
    mean, actions = np.asarray(mean, dtype=float), np.asarray(actions, dtype=float)
    log_std = np.broadcast_to(np.asarray(log_std, dtype=float), mean.shape)
    variance = np.exp(2 * log_std)
    d_mean = (actions - mean) / variance
    d_log_std = (actions - mean) ** 2 / variance - 1.0
    return d_mean, d_log_std


def returns_to_go(rewards, episode_ends, gamma):
    """G_t = R_{t+1} + gamma G_{t+1} for a batch of episodes laid end to end, G = 0 after each
    episode's last step. A batch that stops inside an episode ends it there: the rewards after
    the batch are unknown, so they count as 0 (whether ``episode_ends[-1]`` is set or not).

    Args:
        rewards: R_{t+1} of every step, shape (T,).
        episode_ends: True at the last step of each episode, bools of shape (T,).
        gamma: discount factor in [0, 1].

    Returns:
        float array of shape (T,): the return from each step to the end of its own episode.

    Raises:
        ValueError: if ``episode_ends`` and ``rewards`` differ in shape.
    """
    rewards = np.asarray(rewards, dtype=float)
    ends = np.asarray(episode_ends, dtype=bool)
    if ends.shape != rewards.shape:
        raise ValueError(f"episode_ends has shape {ends.shape}, rewards {rewards.shape}")
    returns = np.zeros_like(rewards)
    future = 0.0
    for t in reversed(range(len(rewards))):
        future = rewards[t] + gamma * (0.0 if ends[t] else future)
        returns[t] = future
    return returns


def reinforce_update(theta, actions, rewards, alpha, gamma):
    """theta after one episode of REINFORCE on the short corridor (the book's convention):
    theta + alpha * sum_t gamma^t G_t grad ln pi(A_t), every score at the episode's theta.

    The policy is the linear softmax over ``CORRIDOR_FEATURES`` (the same in every state).

    Args:
        theta: shape (2,).
        actions: A_0..A_{T-1}, ints of shape (T,).
        rewards: R_1..R_T, shape (T,).
        alpha: step size; gamma: discount factor.

    Returns:
        the new theta, float array of shape (2,) (``theta`` itself is not changed).
    """
    actions = np.asarray(actions)
    returns = returns_to_go(rewards, np.arange(len(actions)) == len(actions) - 1, gamma)
    features = np.broadcast_to(CORRIDOR_FEATURES, (len(actions),) + CORRIDOR_FEATURES.shape)
    scores = softmax_score(theta, features, actions)
    discounts = gamma ** np.arange(len(actions))
    return np.asarray(theta, dtype=float) + alpha * (discounts * returns) @ scores


def reinforce_baseline_update(theta, w, states, actions, rewards, alpha_theta, alpha_w, gamma):
    """(theta, w) after one episode of REINFORCE with baseline v(s, w) = w[s] (a table).

    For t = 0..T-1 in turn, as in the book's loop: delta_t = G_t - w[S_t], then
    w[S_t] <- w[S_t] + alpha_w delta_t (so a later delta sees the w updated before it). theta
    then moves by alpha_theta * sum_t gamma^t delta_t grad ln pi(A_t), every score at the theta
    the episode started with.

    Args:
        theta: shape (2,); w: the baseline's table, shape (n_states,).
        states: S_0..S_{T-1}, ints of shape (T,); actions: A_0..A_{T-1}; rewards: R_1..R_T.
        alpha_theta, alpha_w: step sizes; gamma: discount factor.

    Returns:
        (new theta of shape (2,), new w of shape (n_states,)); the inputs are not changed.
    """
    states, actions = np.asarray(states), np.asarray(actions)
    returns = returns_to_go(rewards, np.arange(len(actions)) == len(actions) - 1, gamma)
    w = np.array(w, dtype=float)
    deltas = np.zeros(len(actions))
    for t, state in enumerate(states):
        deltas[t] = returns[t] - w[state]
        w[state] += alpha_w * deltas[t]
    features = np.broadcast_to(CORRIDOR_FEATURES, (len(actions),) + CORRIDOR_FEATURES.shape)
    scores = softmax_score(theta, features, actions)
    discounts = gamma ** np.arange(len(actions))
    return np.asarray(theta, dtype=float) + alpha_theta * (discounts * deltas) @ scores, w


def reinforce_corridor(env, n_episodes, alpha_theta, gamma, rng, alpha_w=None, theta0=CORRIDOR_THETA0):
    """REINFORCE on the short corridor, with the baseline table of ``reinforce_baseline_update``
    when ``alpha_w`` is given (w starts at 0).

    Actions are drawn with ``rng`` from pi(. | theta) (right with probability
    ``softmax_probabilities(theta, CORRIDOR_FEATURES)[RIGHT]``); theta is updated after each
    episode.

    Args:
        env: the short corridor (``gym.make("rlcourse/ShortCorridor-v0")``).
        n_episodes: how many episodes; alpha_theta, alpha_w: step sizes; gamma: discount factor.
        rng: numpy Generator for the actions.
        theta0: the initial preferences, shape (2,).

    Returns:
        ``CorridorRun`` with the undiscounted return of every episode, shape (n_episodes,),
        and the final theta, shape (2,).
    """
    theta = np.array(theta0, dtype=float)
    w = np.zeros(env.observation_space.n)
    episode_returns = np.zeros(n_episodes)
    for i in range(n_episodes):
        state, _ = env.reset()
        states, actions, rewards = [], [], []
        done = False
        while not done:
            p_right = softmax_probabilities(theta, CORRIDOR_FEATURES)[RIGHT]
            action = RIGHT if rng.random() < p_right else LEFT
            next_state, reward, terminated, truncated, _ = env.step(action)
            states.append(state)
            actions.append(action)
            rewards.append(reward)
            state, done = next_state, terminated or truncated
        if alpha_w is None:
            theta = reinforce_update(theta, actions, rewards, alpha_theta, gamma)
        else:
            theta, w = reinforce_baseline_update(theta, w, states, actions, rewards, alpha_theta, alpha_w, gamma)
        episode_returns[i] = sum(rewards)
    return CorridorRun(episode_returns, theta)

