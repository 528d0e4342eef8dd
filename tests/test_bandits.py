"""Chapter 2 reference code: action selection, updates, agents and the runner."""
import numpy as np
import pytest

from rlcourse.envs import BernoulliBandits, GaussianBandits
from solutions import bandit_figures, bandits as b


def test_incremental_mean_is_the_sample_mean():
    rewards = np.random.default_rng(0).normal(size=100)
    q = 0.0
    for n, r in enumerate(rewards, start=1):
        q = b.incremental_mean(q, n, r)
    assert q == pytest.approx(rewards.mean(), rel=1e-12)


def test_greedy_breaks_ties_uniformly_on_batches():
    picks = b.greedy_action(np.tile([1.0, 3.0, 3.0, 3.0], (30000, 1)), np.random.default_rng(1))
    shares = np.bincount(picks, minlength=4) / 30000
    assert shares[0] == 0 and np.all(np.abs(shares[1:] - 1 / 3) < 0.015)


def test_epsilon_greedy_greedy_arm_probability():
    eps, k = 0.3, 5
    values = np.tile(np.arange(k, dtype=float), (40000, 1))
    picks = b.epsilon_greedy(values, eps, np.random.default_rng(2))
    assert np.mean(picks == k - 1) == pytest.approx(1 - eps + eps / k, abs=0.01)


def test_ucb_prefers_untried_then_bonus():
    rng = np.random.default_rng(3)
    assert b.ucb_action(np.array([9.0, 0.0]), np.array([5, 0]), 6, 1.0, rng) == 1
    # Equal estimates: the least-tried arm has the larger bonus.
    assert b.ucb_action(np.array([1.0, 1.0]), np.array([5, 50]), 56, 1.0, rng) == 0


def test_ucb_does_not_warn_on_untried_arms():
    with np.errstate(all="raise"):
        b.ucb_action(np.zeros(3), np.zeros(3), 1, 2.0, np.random.default_rng(0))


def test_beta_update_leaves_inputs_alone_and_counts():
    alpha, beta = np.ones((2, 3)), np.ones((2, 3))
    new_alpha, new_beta = b.beta_update(alpha, beta, np.array([0, 2]), np.array([1, 0]))
    np.testing.assert_array_equal(new_alpha, [[2, 1, 1], [1, 1, 1]])
    np.testing.assert_array_equal(new_beta, [[1, 1, 1], [1, 1, 2]])
    assert alpha.sum() == beta.sum() == 6


def test_softmax_is_stable_and_normalised():
    pi = b.softmax(np.array([[1000.0, 999.0], [-1000.0, -1000.0]]))
    np.testing.assert_allclose(pi.sum(axis=1), 1.0)
    np.testing.assert_allclose(pi[0], [1 / (1 + np.exp(-1)), np.exp(-1) / (1 + np.exp(-1))])


def test_gradient_bandit_update_is_an_unbiased_gradient_of_expected_reward():
    # E_A[(q(A) - b)(1{a=A} - pi(a))] = d/dH(a) sum_b pi(b) q(b), for any baseline b.
    h, q = np.array([0.3, -0.2, 0.5]), np.array([1.0, 2.0, -0.5])
    pi = b.softmax(h)
    for baseline in (0.0, 1.7):
        expected_step = sum(pi[a] * (b.gradient_bandit_update(h, a, q[a], baseline, 1.0) - h) for a in range(3))
        numeric = [(b.softmax(h + d) @ q - b.softmax(h - d) @ q) / 2e-6 for d in np.eye(3) * 1e-6]
        np.testing.assert_allclose(expected_step, numeric, atol=1e-8)


def test_run_testbed_is_reproducible_and_shaped():
    results = [b.run_testbed(b.EpsilonGreedyAgent(50, 10, 0.1), 200, np.random.default_rng(4)) for _ in range(2)]
    assert results[0].mean_reward.shape == results[0].optimal_fraction.shape == (200,)
    np.testing.assert_array_equal(results[0].mean_reward, results[1].mean_reward)


@pytest.mark.slow
def test_batched_agent_equals_separate_single_runs_in_distribution():
    # 400 runs at once and 400 runs of one at a time give the same statistics (not the same draws).
    batch = b.run_testbed(b.EpsilonGreedyAgent(400, 10, 0.1), 300, np.random.default_rng(5))
    singles = [b.run_testbed(b.EpsilonGreedyAgent(1, 10, 0.1), 300, np.random.default_rng(1000 + i))
               for i in range(400)]
    single_mean = np.mean([r.mean_reward[-100:].mean() for r in singles])
    assert abs(batch.mean_reward[-100:].mean() - single_mean) < 0.15


def test_gradient_agent_baseline_is_the_average_of_earlier_rewards():
    agent = b.GradientBanditAgent(1, 2, 0.1, use_baseline=True)
    agent.learn(np.array([0]), np.array([2.0]))        # baseline R_1 = 2: no change
    np.testing.assert_array_equal(agent.preferences, [[0.0, 0.0]])
    agent.learn(np.array([0]), np.array([4.0]))        # baseline mean(R_1) = 2, advantage 2
    np.testing.assert_allclose(agent.preferences, [[0.1, -0.1]])


def test_bandit_batches_share_problems_across_methods_with_one_seed(monkeypatch):
    first = GaussianBandits(10, 10, np.random.default_rng(7)).q_star
    second = GaussianBandits(10, 10, np.random.default_rng(7)).q_star
    np.testing.assert_array_equal(first, second)
    # Every method of a figure faces the same problems: record the problems each one is run on.
    faced = []

    def recording(cls):
        class Recording(cls):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                faced.append(self.values.copy())
        return Recording
    monkeypatch.setattr(b, "GaussianBandits", recording(GaussianBandits))
    monkeypatch.setattr(bandit_figures, "BernoulliBandits", recording(BernoulliBandits))
    for figure in (bandit_figures.regret_curves, bandit_figures.figure_2_4, bandit_figures.figure_2_5,
                   bandit_figures.figure_2_2):
        faced.clear()
        figure(seed=7, n_runs=20, n_steps=3)
        assert len(faced) >= 2, figure.__name__
        for problems in faced[1:]:
            np.testing.assert_array_equal(problems, faced[0], err_msg=figure.__name__)
    seed_7 = faced[0]
    faced.clear()
    bandit_figures.figure_2_2(seed=8, n_runs=20, n_steps=3)
    assert faced[0].shape == seed_7.shape and not np.array_equal(faced[0], seed_7)  # the seed decides them
