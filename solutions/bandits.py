"""Chapter 2: multi-armed bandits.

The action-selection and update rules work on one bandit (``values`` of shape (k,)) or on a
batch of independent runs at once (shape (n_runs, k)): the last axis is always the arms.
Batches are how the testbed experiments run 2000 runs in about a second.
"""
from dataclasses import dataclass

import numpy as np

from rlcourse.envs import GaussianBandits


# --- Exercises -------------------------------------------------------------------------------

def incremental_mean(estimate, count, reward):
    """The sample average after one more reward: Q_{n+1} = Q_n + (R_n - Q_n) / n.

    Args:
        estimate: Q_n, the average of the previous ``count - 1`` rewards (float or array).
        count: n, the number of rewards including this one (>= 1).
        reward: R_n, the new reward.

    Returns:
        Q_{n+1}, same shape as the inputs broadcast together.
    """
    return estimate + (reward - estimate) / count


def greedy_action(values, rng):
    """An arm of highest value, ties broken uniformly at random.

    Args:
        values: shape (k,) or (n_runs, k).
        rng: numpy Generator.

    Returns:
        int array of shape ``values.shape[:-1]`` (a 0-d array for one bandit).
    """
    values = np.asarray(values, dtype=float)
    rows = values.reshape(-1, values.shape[-1])
    choice = rows.argmax(axis=1)
    is_best = rows == np.take_along_axis(rows, choice[:, None], axis=1)
    if np.count_nonzero(is_best) > len(rows):  # some row has tied best arms
        tied = is_best.sum(axis=1) > 1
        # Among a row's best arms, the one with the largest uniform draw: each equally likely.
        noise = np.where(is_best[tied], rng.random((tied.sum(), rows.shape[1])), -1.0)
        choice[tied] = noise.argmax(axis=1)
    return choice.reshape(values.shape[:-1])


def epsilon_greedy(values, epsilon, rng):
    """With probability epsilon an arm uniformly at random, otherwise a greedy one.

    Every arm, the greedy one included, has probability epsilon / k of being the random
    choice, so a greedy arm is taken with probability 1 - epsilon + epsilon / k.

    Args:
        values: Q_t, shape (k,) or (n_runs, k).
        epsilon: exploration probability, a float or an array of shape ``values.shape[:-1]``.
        rng: numpy Generator.

    Returns:
        int array of shape ``values.shape[:-1]``.
    """
    values = np.asarray(values, dtype=float)
    batch_shape, k = values.shape[:-1], values.shape[-1]
    explore = rng.random(batch_shape) < epsilon
    random_arm = rng.integers(k, size=batch_shape)
    return np.where(explore, random_arm, greedy_action(values, rng))


def ucb_action(estimates, counts, t, c, rng):
    """The arm maximising Q_t(a) + c * sqrt(ln t / N_t(a)); an untried arm (N = 0) first.

    Args:
        estimates: Q_t, shape (k,) or (n_runs, k).
        counts: N_t, how often each arm was pulled, same shape.
        t: the current time step, counting from 1.
        c: the exploration weight (c = 2 in Fig 2.4).
        rng: numpy Generator for breaking ties.

    Returns:
        int array of shape ``estimates.shape[:-1]``.
    """
    counts = np.asarray(counts, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):  # N = 0 arms are replaced below
        bonus = c * np.sqrt(np.log(t) / counts)
    scores = np.where(counts == 0, np.inf, estimates + bonus)
    return greedy_action(scores, rng)


def beta_update(alpha, beta, action, reward):
    """The Beta posterior of each arm after a Bernoulli reward for ``action``.

    Args:
        alpha, beta: Beta parameters per arm, shape (k,) or (n_runs, k).
        action: the arm pulled, int or shape (n_runs,).
        reward: 0 or 1, same shape as ``action``.

    Returns:
        (alpha, beta): new arrays; the inputs are left unchanged.
    """
    alpha = np.array(alpha, dtype=float)
    beta = np.array(beta, dtype=float)
    pulled = np.arange(alpha.shape[-1]) == np.expand_dims(action, -1)
    success = np.expand_dims(reward, -1) == 1
    return alpha + (pulled & success), beta + (pulled & ~success)


def thompson_action(alpha, beta, rng):
    """Thompson sampling: draw q(a) ~ Beta(alpha_a, beta_a) for every arm, take the best.

    Args:
        alpha, beta: Beta parameters per arm, shape (k,) or (n_runs, k).
        rng: numpy Generator.

    Returns:
        int array of shape ``alpha.shape[:-1]``.
    """
    return greedy_action(rng.beta(alpha, beta), rng)


def softmax(preferences):
    """pi(a) = exp(H(a)) / sum_b exp(H(b)) along the last axis, safe for large H."""
    preferences = np.asarray(preferences, dtype=float)
    shifted = np.exp(preferences - preferences.max(axis=-1, keepdims=True))
    return shifted / shifted.sum(axis=-1, keepdims=True)


def gradient_bandit_update(preferences, action, reward, baseline, step_size):
    """One stochastic-gradient step on the preferences H (Sutton & Barto eq. 2.12).

    H(a) <- H(a) + step_size * (R - baseline) * (1{a = A} - pi(a)) for every arm a.

    Args:
        preferences: H_t, shape (k,) or (n_runs, k).
        action: A_t, int or shape (n_runs,).
        reward: R_t, float or shape (n_runs,).
        baseline: the reward baseline (0 for none), float or shape (n_runs,).
        step_size: alpha.

    Returns:
        H_{t+1}, a new array of the shape of ``preferences``.
    """
    preferences = np.asarray(preferences, dtype=float)
    chosen = np.arange(preferences.shape[-1]) == np.expand_dims(action, -1)
    advantage = np.expand_dims(np.asarray(reward) - baseline, -1)
    return preferences + step_size * advantage * (chosen - softmax(preferences))


@dataclass
class BanditResult:
    """Per-step averages over runs, each of shape (n_steps,)."""

    mean_reward: np.ndarray
    optimal_fraction: np.ndarray
    mean_regret: np.ndarray


def run_bandit(agent, bandits, n_steps, rng):
    """Let ``agent`` play ``bandits`` (one problem per run) for ``n_steps`` steps.

    Args:
        agent: has ``act(t, rng) -> actions`` (ints, shape (n_runs,)) and
            ``learn(actions, rewards)``; ``t`` counts from 1.
        bandits: a batch of problems with ``n_runs``, ``pull(actions) -> rewards``,
            ``optimal_action`` (shape (n_runs,)) and ``regret(actions) -> Delta`` (shape (n_runs,)).
        n_steps: steps per run.
        rng: numpy Generator handed to the agent.

    Returns:
        BanditResult: at each step, the reward, the fraction of runs that took an optimal
        action, and the regret Delta_{A_t}, each averaged over runs.
    """
    mean_reward = np.zeros(n_steps)
    optimal_fraction = np.zeros(n_steps)
    mean_regret = np.zeros(n_steps)
    for t in range(1, n_steps + 1):
        actions = agent.act(t, rng)
        rewards = bandits.pull(actions)
        agent.learn(actions, rewards)
        mean_reward[t - 1] = rewards.mean()
        optimal_fraction[t - 1] = np.mean(actions == bandits.optimal_action)
        mean_regret[t - 1] = bandits.regret(actions).mean()
    return BanditResult(mean_reward, optimal_fraction, mean_regret)


def run_testbed(agent, n_steps, rng, k=10, q_mean=0.0):
    """``run_bandit`` on ``agent.n_runs`` fresh k-armed Gaussian testbeds (q* ~ N(q_mean, 1))."""
    return run_bandit(agent, GaussianBandits(agent.n_runs, k, rng, q_mean), n_steps, rng)


def contextual_bandit_experiment(means, epsilon, n_steps, n_runs, rng):
    """Epsilon-greedy that tells contexts apart against epsilon-greedy that ignores them.

    At every step each run is in a context c drawn uniformly at random from the rows of
    ``means``; the learner sees c, pulls an arm a and gets a reward drawn from
    N(means[c, a], 1). The contextual learner keeps sample averages Q(c, a) and counts N(c, a),
    one table per context (all 0 at the start, updated incrementally), and chooses by
    ``epsilon_greedy`` on its current context's row Q(c, .). The blind learner plays the same
    kind of steps with one table Q(a), N(a), as in sections 1-3. Each learner plays ``n_runs``
    independent runs of ``n_steps`` steps (whether the two share the draws of contexts does
    not matter).

    Args:
        means: q(c, a), the expected reward of arm a in context c, shape (n_contexts, k).
        epsilon: the exploration probability of both learners.
        n_steps: steps per run.
        n_runs: independent runs of each learner.
        rng: numpy Generator, the only source of randomness (contexts, choices, rewards).

    Returns:
        (contextual, blind): each learner's reward per step, averaged over all steps and runs
        (two floats, in reward units).
    """
    n_contexts, k = means.shape
    runs = np.arange(n_runs)

    # One step of every run for a learner with tables Q, N of shape (n_runs, n_contexts, k)
    # that sees context seen[r] in run r (and is paid by the true one): the summed reward.
    def play(estimates, counts, seen, contexts):
        actions = epsilon_greedy(estimates[runs, seen], epsilon, rng)
        rewards = rng.normal(means[contexts, actions])
        pulled = runs, seen, actions
        counts[pulled] += 1
        estimates[pulled] += (rewards - estimates[pulled]) / counts[pulled]
        return rewards.sum()

    contextual_q, contextual_n = np.zeros((n_runs, n_contexts, k)), np.zeros((n_runs, n_contexts, k))
    blind_q, blind_n = np.zeros((n_runs, n_contexts, k)), np.zeros((n_runs, n_contexts, k))
    totals = np.zeros(2)
    for _ in range(n_steps):
        contexts = rng.integers(n_contexts, size=n_runs)
        # The blind learner takes every context for context 0, so it uses one table.
        totals += [play(contextual_q, contextual_n, contexts, contexts),
                   play(blind_q, blind_n, np.zeros_like(contexts), contexts)]
    contextual, blind = totals / (n_steps * n_runs)
    return float(contextual), float(blind)


# --- Agents: given code in the notebook, batched over runs ----------------------------------

class SampleAverageAgent:
    """Sample-average action values Q (initially 0) for ``n_runs`` runs of a k-armed bandit."""

    def __init__(self, n_runs, k):
        self.n_runs = n_runs
        self.estimates = np.zeros((n_runs, k))
        self.counts = np.zeros((n_runs, k), dtype=np.int64)
        self._row_start = np.arange(n_runs) * k  # flat index of each run's first arm

    def learn(self, actions, rewards):
        pulled = self._row_start + actions
        counts, estimates = self.counts.reshape(-1), self.estimates.reshape(-1)
        counts[pulled] += 1
        estimates[pulled] = incremental_mean(estimates[pulled], counts[pulled], rewards)


class EpsilonGreedyAgent(SampleAverageAgent):
    """Epsilon-greedy on sample averages (epsilon = 0 is the greedy method)."""

    def __init__(self, n_runs, k, epsilon):
        super().__init__(n_runs, k)
        self.epsilon = epsilon

    def act(self, t, rng):
        return epsilon_greedy(self.estimates, self.epsilon, rng)


class UCBAgent(SampleAverageAgent):
    """Upper-confidence-bound action selection on sample averages."""

    def __init__(self, n_runs, k, c):
        super().__init__(n_runs, k)
        self.c = c

    def act(self, t, rng):
        return ucb_action(self.estimates, self.counts, t, self.c, rng)


class ThompsonAgent:
    """Thompson sampling on a Bernoulli bandit with a Beta(1, 1) prior on every arm."""

    def __init__(self, n_runs, k):
        self.n_runs = n_runs
        self.alpha = np.ones((n_runs, k))
        self.beta = np.ones((n_runs, k))

    def act(self, t, rng):
        return thompson_action(self.alpha, self.beta, rng)

    def learn(self, actions, rewards):
        self.alpha, self.beta = beta_update(self.alpha, self.beta, actions, rewards)


class GradientBanditAgent:
    """Softmax over preferences H (initially 0), updated by gradient ascent.

    With ``use_baseline`` the baseline at step t is the average of the rewards before t, and
    R_1 at t = 1 (Sutton & Barto section 2.8); without it, 0.
    """

    def __init__(self, n_runs, k, step_size, use_baseline):
        self.n_runs = n_runs
        self.preferences = np.zeros((n_runs, k))
        self.step_size = step_size
        self.use_baseline = use_baseline
        self.average_reward = np.zeros(n_runs)
        self.steps = 0

    def act(self, t, rng):
        pi = softmax(self.preferences)
        u = rng.random((self.n_runs, 1))
        # Sampling from pi by inverting its cumulative distribution, run by run.
        return np.minimum((u > pi.cumsum(axis=1)).sum(axis=1), pi.shape[1] - 1)

    def learn(self, actions, rewards):
        if not self.use_baseline:
            baseline = 0.0
        elif self.steps == 0:
            baseline = rewards
        else:
            baseline = self.average_reward
        self.preferences = gradient_bandit_update(
            self.preferences, actions, rewards, baseline, self.step_size)
        self.steps += 1
        self.average_reward = incremental_mean(self.average_reward, self.steps, rewards)
