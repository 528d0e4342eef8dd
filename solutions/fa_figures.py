"""The data of chapter 5's figures (Sutton & Barto Figures 9.1, 9.2, 10.1, 10.2, 11.2, 11.6)
and of the DQN figure, one function per figure, with the arguments the book page uses as
defaults (the page and ``tests/test_fa_figures.py`` call the same functions)."""
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.envs import baird
from solutions import dqn, linear_fa as fa, tile_coding as tc
from solutions.dqn_figures import train_dqn_batched

BAIRD_W0 = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 10.0, 1.0)


@dataclass
class WalkFigure:
    """Figures 9.1 and 9.2 (left): states 1..1000, the true values, mu, the exact solutions and
    the learned weights of every run, (n_runs, 10)."""

    v_pi: np.ndarray
    mu: np.ndarray
    w_mc: np.ndarray
    w_td: np.ndarray
    mc_runs: np.ndarray
    td_runs: np.ndarray
    ve_mc: float
    ve_td: float


def walk_figure(seed=2024, n_runs=5, mc_episodes=100_000, mc_alpha=2e-5, td_episodes=10_000, td_alpha=2e-3):
    """Gradient MC as in the book (alpha 2e-5, 100,000 episodes) and semi-gradient TD(0) with a
    larger step and fewer episodes than the book's (alpha 2e-3, 10,000 episodes, weights averaged
    over the second half: the same fixed point, at a tenth of the cost)."""
    rng = np.random.default_rng(seed)
    env = gym.make("rlcourse/RandomWalk1000-v0").unwrapped
    p, r, _ = env.random_policy_model()
    v, mu, x = env.true_values(), env.on_policy_distribution(), fa.aggregation_matrix()
    w_mc, w_td = fa.mc_projection(x, v, mu), fa.td_fixed_point(p, r, mu, x, 1.0)
    mc_runs = np.array([fa.gradient_mc_aggregation(mc_episodes, mc_alpha, rng) for _ in range(n_runs)])
    td_runs = np.array([fa.semi_gradient_td0_aggregation(td_episodes, td_alpha, rng, average_from=td_episodes // 2)[1]
                        for _ in range(n_runs)])
    return WalkFigure(v, mu, w_mc, w_td, mc_runs, td_runs, fa.value_error(w_mc, x, v, mu), fa.value_error(w_td, x, v, mu))


@dataclass
class NStepFigure:
    """Figure 9.2 (right): ``errors[i, j]``, the RMS error of n = ns[i], alpha = alphas[j]
    averaged over the first episodes and the runs, shape (len(ns), len(alphas)); ``sem`` its
    standard error over the runs, same shape; the number of runs and episodes."""

    errors: np.ndarray
    sem: np.ndarray
    ns: np.ndarray
    alphas: np.ndarray
    n_runs: int
    n_episodes: int


NSTEP_NS = tuple(2 ** k for k in range(10))  # 1, 2, 4, ..., 512 as in the book
NSTEP_ALPHAS = tuple(np.round(np.linspace(0.0, 1.0, 21), 2))  # 0, 0.05, ..., 1


def nstep_figure(seed=2024, n_runs=100, n_episodes=10, ns=NSTEP_NS, alphas=NSTEP_ALPHAS):
    """n-step semi-gradient TD with 20 groups of 50 states, as in the book: the RMS error over
    the 1000 states at the end of each of the first 10 episodes, averaged over them and over 100
    runs, for every n and alpha (every pair on the same trajectories: common random numbers)."""
    runs = fa.nstep_td_study(ns, alphas, n_runs, n_episodes, np.random.default_rng(seed))
    return NStepFigure(runs.mean(axis=-1), runs.std(axis=-1, ddof=1) / np.sqrt(n_runs), np.array(ns),
                       np.array(alphas), n_runs, n_episodes)


def mountain_car_figure(seed=2024, n_runs=2, n_episodes=500, alphas=(0.1 / 8, 0.2 / 8, 0.5 / 8)):
    """Figure 10.2: steps per episode of semi-gradient Sarsa (8 tilings, epsilon 0) for each
    alpha, shape (len(alphas), n_runs, n_episodes); and Figure 10.1's cost-to-go after the last
    run of alpha 0.5/8: (positions, velocities, values)."""
    rng = np.random.default_rng(seed)
    coder, env = tc.mountain_car_coder(), tc.mountain_car()
    steps = np.zeros((len(alphas), n_runs, n_episodes), dtype=np.int64)
    for i, alpha in enumerate(alphas):
        for run in range(n_runs):
            w, steps[i, run] = tc.semi_gradient_sarsa(env, coder, n_episodes, alpha, 0.0, rng,
                                                      seed=int(rng.integers(2 ** 31)))
    return steps, tc.cost_to_go(w, coder)


def baird_figure(seed=2024, n_runs=10, n_steps=1000, n_sweeps=1000):
    """Figure 11.2 (semi-gradient off-policy TD, n_runs runs of n_steps; expected semi-gradient
    DP, deterministic) and Figure 11.6 (expected TDC, alpha 0.005, beta 0.05), all from the
    book's w0 with gamma 0.99. Returns a dict of histories."""
    rng = np.random.default_rng(seed)
    x, p, r = fa.baird_dp_arrays()
    td = np.array([fa.baird_semi_gradient_td(BAIRD_W0, n_steps, 0.01, 0.99, rng) for _ in range(n_runs)])
    dp = fa.expected_semi_gradient_dp(BAIRD_W0, x, p, r, 0.99, 0.01, n_sweeps)
    tdc, _ = fa.baird_expected_tdc(BAIRD_W0, n_sweeps, 0.005, 0.05, 0.99)
    mu = np.full(7, 1 / 7)
    tdc_ve = np.array([np.mean((x @ w) ** 2) for w in tdc])  # v_pi = 0
    tdc_pbe = np.array([fa.projected_bellman_error(w, x, p, r, 0.99, mu) for w in tdc])
    return {"td": td, "dp": dp, "tdc": tdc, "tdc_ve": tdc_ve, "tdc_pbe": tdc_pbe, "features": baird.features()}


FIGURE_CONFIG = dqn.DQNConfig(total_steps=15_000, hidden=(64, 64), learning_rate=2.3e-3, buffer_size=15_000,
                              batch_size=64, learning_starts=1_000, train_every=4, target_every=400,
                              epsilon_end=0.04, epsilon_decay_steps=2_500, eval_every=1_500, eval_episodes=5)


def dqn_figure(seeds=range(5), config=FIGURE_CONFIG):
    """DQN and Double DQN on CartPole-v1, every seed of ``seeds`` for each (batched runs).

    Returns:
        {"DQN": [DQNRun, ...], "Double DQN": [...]}.
    """
    return {"DQN": train_dqn_batched(config, seeds),
            "Double DQN": train_dqn_batched(dqn.DQNConfig(**{**config.__dict__, "double": True}), seeds)}
