"""Chapter 6 reference code: the short corridor (Sutton & Barto Example 13.1), scores of the
softmax and Gaussian policies, returns-to-go, REINFORCE, and Figures 13.1 and 13.2.

The book's numbers (Sutton & Barto, 2nd ed., 2018, Example 13.1 and Figures 13.1/13.2):
p* = 2 - sqrt(2) ~ 0.586 with v* ~ -11.6 (we compute -11.657), the epsilon-greedy policies
(epsilon = 0.1, so p = 0.05 or 0.95) worth about -82 and -44 (we compute -82.1 and -44.2).
"""
import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401
from rlcourse.envs.short_corridor import (LEFT, OPTIMAL_P, RIGHT, ShortCorridorEnv, corridor_value,
                                          corridor_value_derivative, transition)
from solutions import pg_figures
from solutions import policy_gradient as pg

torch.set_num_threads(1)


# --- The short corridor ----------------------------------------------------------------------

def test_corridor_passes_check_env_and_is_registered():
    check_env(ShortCorridorEnv(), skip_render_check=True)
    assert "rlcourse/ShortCorridor-v0" in gym.registry


def test_corridor_dynamics_switch_the_actions_in_state_1():
    states = np.array([0, 0, 1, 1, 2, 2])
    actions = np.array([LEFT, RIGHT, LEFT, RIGHT, LEFT, RIGHT])
    next_states, rewards, terminated = transition(states, actions)
    np.testing.assert_array_equal(next_states, [0, 1, 2, 0, 1, 3])
    np.testing.assert_array_equal(rewards, -1.0)  # the step into the goal pays -1 too
    np.testing.assert_array_equal(terminated, [False] * 5 + [True])


def test_corridor_last_step_pays_minus_one():
    env = ShortCorridorEnv()
    env.reset(seed=0)
    total = sum(env.step(a)[1] for a in (RIGHT, LEFT, RIGHT))  # 0 -> 1 -> 2 -> goal
    assert total == -3.0
    with pytest.raises(ValueError, match="ended"):
        env.step(RIGHT)
    with pytest.raises(ValueError, match="action"):
        ShortCorridorEnv().step(2)


def test_corridor_value_is_the_books():
    # Example 13.1: the optimum p* = 2 - sqrt 2 ~ 0.59 with v* ~ -11.6; epsilon-greedy at -82.1 / -44.2.
    assert OPTIMAL_P == pytest.approx(0.5858, abs=1e-4)
    assert corridor_value(OPTIMAL_P) == pytest.approx(-11.657, abs=1e-3)
    assert corridor_value(0.05) == pytest.approx(-82.1, abs=0.05)
    assert corridor_value(0.95) == pytest.approx(-44.2, abs=0.05)
    grid = np.linspace(0.01, 0.99, 9801)
    assert grid[np.argmax(corridor_value(grid))] == pytest.approx(OPTIMAL_P, abs=1e-4)
    with pytest.raises(ValueError, match="between 0 and 1"):
        corridor_value(1.0)


def test_corridor_value_solves_the_bellman_equations_and_its_derivative_is_right():
    for p in (0.1, 0.4, 0.8):
        v = pg_figures.corridor_state_values(p)
        np.testing.assert_allclose(v, [-1 + p * v[1] + (1 - p) * v[0], -1 + p * v[0] + (1 - p) * v[2],
                                       -1 + (1 - p) * v[1]], atol=1e-10)
        h = 1e-6
        numeric = (corridor_value(p + h) - corridor_value(p - h)) / (2 * h)
        assert corridor_value_derivative(p) == pytest.approx(numeric, rel=1e-6)


def test_monte_carlo_returns_match_the_closed_form():
    env = gym.make("rlcourse/ShortCorridor-v0")
    rng = np.random.default_rng(5)
    totals = []
    for _ in range(1500):
        env.reset(seed=int(rng.integers(1 << 30)))
        done, total = False, 0.0
        while not done:
            _, r, term, trunc, _ = env.step(int(rng.random() < 0.5))
            total, done = total + r, term or trunc
        totals.append(total)
    # J(0.5) = -12; the standard error of 1500 returns is about 0.25.
    assert np.mean(totals) == pytest.approx(float(corridor_value(0.5)), abs=5 * np.std(totals) / np.sqrt(1500))


# --- Scores ----------------------------------------------------------------------------------

def _softmax_case(seed=0, n=6, a=3, d=4):
    rng = np.random.default_rng(seed)
    return rng.normal(size=d), rng.normal(size=(n, a, d)), rng.integers(a, size=n)


def test_softmax_log_prob_and_score_match_autograd():
    theta, features, actions = _softmax_case()
    t = torch.tensor(theta, requires_grad=True)
    log_probs = torch.log_softmax(torch.tensor(features) @ t, dim=-1)[torch.arange(6), torch.tensor(actions)]
    np.testing.assert_allclose(pg.softmax_log_prob(theta, features, actions), log_probs.detach().numpy(), atol=1e-12)
    for n in range(6):
        (grad,) = torch.autograd.grad(log_probs[n], t, retain_graph=True)
        np.testing.assert_allclose(pg.softmax_score(theta, features, actions)[n], grad.numpy(), atol=1e-12)


def test_softmax_log_prob_is_stable_for_large_preferences():
    features = np.array([[[1000.0], [0.0]]])
    np.testing.assert_allclose(pg.softmax_log_prob(np.array([1.0]), features, np.array([1])), [-1000.0])
    with pytest.raises(ValueError, match="actions"):
        pg.softmax_log_prob(np.array([1.0]), features, np.array([2]))


def test_gaussian_log_prob_and_score_match_torch():
    rng = np.random.default_rng(1)
    mean, log_std, actions = rng.normal(size=(5, 2)), rng.normal(size=2) * 0.5, rng.normal(size=(5, 2))
    m, s = torch.tensor(mean, requires_grad=True), torch.tensor(np.tile(log_std, (5, 1)), requires_grad=True)
    log_prob = torch.distributions.Normal(m, s.exp()).log_prob(torch.tensor(actions)).sum(-1)
    np.testing.assert_allclose(pg.gaussian_log_prob(mean, log_std, actions), log_prob.detach().numpy(), atol=1e-12)
    log_prob.sum().backward()
    d_mean, d_log_std = pg.gaussian_score(mean, log_std, actions)
    np.testing.assert_allclose(d_mean, m.grad.numpy(), atol=1e-12)
    np.testing.assert_allclose(d_log_std, s.grad.numpy(), atol=1e-12)


def test_returns_to_go_restart_at_every_episode_end():
    rewards = [1.0, 2.0, 3.0, 4.0, 5.0]
    ends = [False, True, False, False, True]
    np.testing.assert_allclose(pg.returns_to_go(rewards, ends, 0.5), [2.0, 2.0, 3 + 0.5 * 4 + 0.25 * 5, 4 + 2.5, 5.0])
    with pytest.raises(ValueError, match="shape"):
        pg.returns_to_go(rewards, ends[:3], 0.5)


# --- REINFORCE ---------------------------------------------------------------------------------

def test_reinforce_update_is_the_books_sum_with_gamma_t():
    theta = np.array([0.3, -0.2])
    actions, rewards, gamma, alpha = [1, 0, 1], [-1.0, -2.0, 3.0], 0.9, 0.1
    p = 1 / (1 + np.exp(theta[1] - theta[0]))
    returns = [-1 + 0.9 * (-2) + 0.81 * 3, -2 + 0.9 * 3, 3.0]
    expected = theta + alpha * sum(gamma ** t * g * (a - p) * np.array([1, -1])
                                   for t, (g, a) in enumerate(zip(returns, actions)))
    np.testing.assert_allclose(pg.reinforce_update(theta, actions, rewards, alpha, gamma), expected)


def test_reinforce_baseline_update_follows_the_books_loop_for_w():
    theta, w = np.array([0.0, 0.0]), np.array([-2.0, -1.0, 0.5, 0.0])
    new_theta, new_w = pg.reinforce_baseline_update(theta, w, [0, 1, 0], [1, 1, 0], [-1.0, -1.0, -1.0], 0.1, 0.5, 1.0)
    # G = -3, -2, -1; delta_0 = -3 - (-2) = -1 -> w0 = -2.5; delta_1 = -2 + 1 = -1 -> w1 = -1.5;
    # delta_2 = -1 + 2.5 = 1.5 -> w0 = -1.75. Scores at p = 0.5: +0.5, +0.5, -0.5 (times (1, -1)).
    np.testing.assert_allclose(new_w, [-1.75, -1.5, 0.5, 0.0])
    np.testing.assert_allclose(new_theta, 0.1 * (-0.5 - 0.5 - 0.75) * np.array([1, -1]))
    np.testing.assert_array_equal(w, [-2.0, -1.0, 0.5, 0.0])  # inputs unchanged


def test_reinforce_corridor_learns_near_the_optimum():
    env = gym.make("rlcourse/ShortCorridor-v0")
    run = pg.reinforce_corridor(env, 300, 2 ** -9, 1.0, np.random.default_rng(0), alpha_w=2 ** -6)
    assert run.returns.shape == (300,)
    assert pg_figures.p_right(run.theta) == pytest.approx(OPTIMAL_P, abs=0.2)
    assert run.returns[-100:].mean() > -15


# --- Figures 13.1 and 13.2 and the estimators ------------------------------------------------------

@pytest.fixture(scope="module")
def curves():
    """The data of the page's Figures 13.1 and 13.2, with the page's seed and call order (so the
    numbers the page prints are the ones checked here); about 10 CPU seconds."""
    rng = np.random.default_rng(2024)
    runs = {f"2^-{k}": pg_figures.corridor_learning_curves(100, 1000, 2.0 ** -k, rng) for k in (12, 13, 14)}
    runs["baseline"] = pg_figures.corridor_learning_curves(100, 1000, 2.0 ** -9, rng, alpha_w=2.0 ** -6)
    return {name: r.mean(axis=0) for name, r in runs.items()}


@pytest.mark.slow
def test_figure_13_1_reinforce_approaches_v_star(curves):
    # Fig 13.1 starts near J(0.05) = -82 and, at alpha = 2^-13, approaches v* = -11.66 by episode
    # 1000. Our mean over 100 runs: first 10 episodes about -78, last 100 about -12.2 (the spread of
    # that mean over seeds is about 0.15); we allow v* - 1.5.
    assert -90 < curves["2^-13"][:10].mean() < -65
    assert curves["2^-13"][-100:].mean() > pg_figures.V_STAR - 1.5
    assert curves["2^-12"][-100:].mean() > pg_figures.V_STAR - 1.5
    # The smaller the step size the slower the climb, as in the book's figure: over episodes
    # 201-300 our means are about -16, -23 and -34; at episode 1000 2^-14 is still about 3 below v*.
    assert curves["2^-14"][-100:].mean() < pg_figures.V_STAR - 2
    assert curves["2^-12"][200:300].mean() > curves["2^-13"][200:300].mean() > curves["2^-14"][200:300].mean()


@pytest.mark.slow
def test_figure_13_2_baseline_learns_several_times_sooner(curves):
    # Fig 13.2: with the baseline (alpha_theta 2^-9, alpha_w 2^-6) REINFORCE reaches about -11.6
    # several times sooner than without (2^-13). We measure the first episode from which the
    # 20-episode mean stays within 1.5 of v*: about 85 against about 900.
    with_baseline = pg_figures.first_episode_within(curves["baseline"], pg_figures.V_STAR, 1.5)
    without = pg_figures.first_episode_within(curves["2^-13"], pg_figures.V_STAR, 1.5)
    assert with_baseline is not None and with_baseline < 200
    assert without is None or without > 3 * with_baseline
    assert curves["baseline"][-100:].mean() == pytest.approx(pg_figures.V_STAR, abs=1.0)


def test_estimators_are_unbiased_and_their_variances_decrease():
    study = pg_figures.estimator_study(0.3, 20_000, np.random.default_rng(7))
    for estimates in (study.full_return, study.reward_to_go, study.baseline):
        assert abs(estimates.mean() - study.exact) < 5 * estimates.std() / np.sqrt(len(estimates))
    assert study.full_return.var() > 1.5 * study.reward_to_go.var() > 1.5 * 1.5 * study.baseline.var()
