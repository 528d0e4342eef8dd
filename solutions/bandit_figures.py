"""The data behind chapter 2's figures, computed with the reference agents.

Each function reproduces one figure of Sutton & Barto (2nd ed.) or the regret experiment and
returns plain arrays; the book plots them and the tests compare them with the book's numbers.
Every method of a figure starts from a generator seeded alike, so all of them face the same
bandit problems (common random numbers): their differences are not problem-to-problem noise.
"""
import numpy as np

from rlcourse.envs import BernoulliBandits
from solutions.bandits import (BanditResult, EpsilonGreedyAgent, GradientBanditAgent, ThompsonAgent,
                               UCBAgent, run_bandit, run_testbed)

K = 10


def figure_2_2(seed=0, n_runs=2000, n_steps=1000, epsilons=(0.0, 0.01, 0.1)) -> dict[float, BanditResult]:
    """Fig 2.2: sample-average epsilon-greedy on the 10-armed testbed, one result per epsilon."""
    return {eps: run_testbed(EpsilonGreedyAgent(n_runs, K, eps), n_steps, np.random.default_rng(seed))
            for eps in epsilons}


def figure_2_4(seed=0, n_runs=2000, n_steps=1000) -> dict[str, BanditResult]:
    """Fig 2.4: UCB with c = 2 against epsilon-greedy with epsilon = 0.1."""
    return {"UCB c=2": run_testbed(UCBAgent(n_runs, K, 2.0), n_steps, np.random.default_rng(seed)),
            "epsilon-greedy 0.1": run_testbed(EpsilonGreedyAgent(n_runs, K, 0.1), n_steps,
                                              np.random.default_rng(seed))}


def figure_2_5(seed=0, n_runs=2000, n_steps=1000) -> dict[tuple[float, bool], BanditResult]:
    """Fig 2.5: the gradient bandit with and without baseline, q* near +4; keys (alpha, baseline)."""
    return {(alpha, baseline): run_testbed(GradientBanditAgent(n_runs, K, alpha, baseline),
                                           n_steps, np.random.default_rng(seed), q_mean=4.0)
            for baseline in (True, False) for alpha in (0.1, 0.4)}


def bernoulli_kl(p, q):
    """KL(Bernoulli(p) || Bernoulli(q)) in nats, elementwise."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = (np.where(p > 0, p * np.log(p / q), 0.0)
                 + np.where(p < 1, (1 - p) * np.log((1 - p) / (1 - q)), 0.0))
    return terms


def lai_robbins_constant(probs) -> float:
    """sum over suboptimal arms of Delta_a / KL(R_a || R_a*) for a Bernoulli bandit."""
    probs = np.asarray(probs, dtype=float)
    best = probs.max()
    suboptimal = probs < best
    return float(np.sum((best - probs[suboptimal]) / bernoulli_kl(probs[suboptimal], best)))


BERNOULLI_PROBS = (0.9, 0.8, 0.7, 0.6, 0.5)


def regret_curves(seed=0, n_runs=500, n_steps=5000, probs=BERNOULLI_PROBS) -> dict[str, np.ndarray]:
    """Expected cumulative regret L_t = sum_{s <= t} Delta_{A_s}, averaged over runs.

    UCB uses the Hoeffding bound U_t = sqrt(ln t / (2 N_t)), that is c = 1/sqrt(2).
    Returns arrays of shape (n_steps,), plus the Lai-Robbins curve ln(t) * constant (an
    asymptotic statement about the slope in ln t, not a bound at every finite t).
    """
    k = len(probs)
    agents = {"epsilon-greedy 0.1": EpsilonGreedyAgent(n_runs, k, 0.1),
              "UCB (Hoeffding)": UCBAgent(n_runs, k, 1 / np.sqrt(2)),
              "Thompson sampling": ThompsonAgent(n_runs, k)}
    curves = {}
    for name, agent in agents.items():
        rng = np.random.default_rng(seed)
        curves[name] = np.cumsum(run_bandit(agent, BernoulliBandits(n_runs, probs, rng), n_steps, rng).mean_regret)
    curves["Lai-Robbins curve"] = np.log(np.arange(1, n_steps + 1)) * lai_robbins_constant(probs)
    return curves
