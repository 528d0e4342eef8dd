"""Chapter 2 exercises: estimates, action selection, Bayesian and gradient bandits, the runner."""
import math
import textwrap

import numpy as np

from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from rlcourse.envs import BernoulliBandits, GaussianBandits
from solutions import bandits as ref


def _incremental_cases():
    rewards = np.random.default_rng(3).normal(size=20).round(2)
    return {"rewards": rewards, "mean": float(rewards.mean())}


def _ucb_cases():
    rng = np.random.default_rng(4)
    estimates = rng.normal(size=(200, 5))
    counts = rng.integers(1, 60, size=(200, 5))
    t = int(counts.sum(axis=1).max()) + 1
    return {"estimates": estimates, "counts": counts, "t": t,
            "actions": ref.ucb_action(estimates, counts, t, 1.5, rng)}


def _ucb_untried_cases():
    """50 bandits with one untried arm each (which UCB must pick) and large estimates elsewhere."""
    rng = np.random.default_rng(9)
    estimates = 5.0 + 3.0 * rng.normal(size=(50, 4))
    counts = rng.integers(1, 20, size=(50, 4))
    untried = rng.integers(4, size=50)
    counts[np.arange(50), untried] = 0
    t = int(counts.sum(axis=1).max()) + 1
    arms = ref.ucb_action(estimates, counts, t, 2.0, rng)
    assert np.array_equal(arms, untried)
    return {"estimates": estimates, "counts": counts, "t": t, "arms": arms}


def _beta_cases():
    rng = np.random.default_rng(5)
    alpha, beta = rng.integers(1, 5, size=(2, 6, 3)).astype(float)
    actions, rewards = rng.integers(3, size=6), rng.integers(2, size=6)
    new_alpha, new_beta = ref.beta_update(alpha, beta, actions, rewards)
    return {"alpha": alpha, "beta": beta, "actions": actions, "rewards": rewards,
            "new_alpha": new_alpha, "new_beta": new_beta}


def _beta_density(x, a: int, b: int):
    """The Beta(a, b) density at the points ``x`` (integer a, b)."""
    return x ** (a - 1) * (1 - x) ** (b - 1) / (math.factorial(a - 1) * math.factorial(b - 1)
                                                 / math.factorial(a + b - 1))


def _p_first_beats_second(a0: int, b0: int, a1: int, b1: int) -> float:
    """P(X > Y) for X ~ Beta(a0, b0) and Y ~ Beta(a1, b1), by integrating on a fine grid."""
    x = np.linspace(0.0, 1.0, 200_001)
    density_0, density_1 = _beta_density(x, a0, b0), _beta_density(x, a1, b1)
    cdf_1 = np.concatenate([[0.0], np.cumsum((density_1[1:] + density_1[:-1]) / 2 * np.diff(x))])
    return float(np.trapezoid(density_0 * cdf_1, x))


def _thompson_probability():
    return {"p_arm0": _p_first_beats_second(3, 2, 2, 3), "p_batch_arm0": _p_first_beats_second(2, 1, 1, 1)}


def _gradient_cases():
    rng = np.random.default_rng(6)
    preferences = rng.normal(size=(8, 4))
    actions, rewards = rng.integers(4, size=8), rng.normal(1.0, 1.0, size=8)
    baseline = rng.normal(1.0, 0.3, size=8)
    return {"preferences": preferences, "actions": actions, "rewards": rewards, "baseline": baseline,
            "updated": ref.gradient_bandit_update(preferences, actions, rewards, baseline, 0.25),
            "pi": ref.softmax(preferences),
            "pi_large": ref.softmax(np.array([[1000.0, 999.0, 998.0], [-1000.0, -1000.0, -1001.0]])),
            "pi_spread": ref.softmax(np.array(SPREAD_PREFERENCES))}


# Preferences that spread over more than 710 within a row: exp of the spread overflows.
SPREAD_PREFERENCES = [[800.0, 0.0, -5.0], [-2.0, 3.0, 760.0]]


# A scripted agent of a hidden test, defined there with this source and run here for its
# expected values.
ALTERNATING_AGENT = '''
class AlternatingAgent:
    """Run i plays arm (t + i) % 2 at step t: the rewards and regrets change from step to step."""

    def __init__(self, n_runs):
        self.n_runs = n_runs

    def act(self, t, rng):
        return (t + np.arange(self.n_runs)) % 2

    def learn(self, actions, rewards):
        pass
'''


def _alternating_case():
    """run_bandit's three averages for AlternatingAgent (3 runs, 5 steps) on arms paying 1 and 0."""
    namespace = {"np": np}
    exec(ALTERNATING_AGENT, namespace)  # our own source, as the test cell runs it
    rng = np.random.default_rng(10)
    result = ref.run_bandit(namespace["AlternatingAgent"](3), BernoulliBandits(3, [1.0, 0.0], rng), 5, rng)
    return {"alt_reward": result.mean_reward, "alt_optimal": result.optimal_fraction,
            "alt_regret": result.mean_regret}


TESTBED_RUNS, TESTBED_SEEDS = 2000, 8


def _testbed_statistics():
    """Mean and spread over seeds of the last-100-step averages of eps = 0.1 on the testbed."""
    rewards, optimal = [], []
    for seed in range(TESTBED_SEEDS):
        rng = np.random.default_rng(100 + seed)
        result = ref.run_bandit(ref.EpsilonGreedyAgent(TESTBED_RUNS, 10, 0.1),
                                GaussianBandits(TESTBED_RUNS, 10, rng), 1000, rng)
        rewards.append(result.mean_reward[-100:].mean())
        optimal.append(result.optimal_fraction[-100:].mean())
    # Five seed-to-seed standard deviations, and never tighter than 0.02, around the mean.
    return {"reward": float(np.mean(rewards)), "reward_tol": float(max(5 * np.std(rewards, ddof=1), 0.02)),
            "optimal": float(np.mean(optimal)), "optimal_tol": float(max(5 * np.std(optimal, ddof=1), 0.02))}


# The contextual bandit of the visible test: arm 0 is best in context 0, arm 2 in context 1, and
# arm 1, best on average over the two, is best in neither.
CONTEXT_MEANS = [[1.0, 0.6, 0.0], [0.0, 0.6, 1.0]]
CONTEXT_VISIBLE = {"epsilon": 0.1, "steps": 300, "runs": 500}
# The hidden tests' bandits: (means, epsilon, steps, runs). All means far below 0, so that 0 is
# an optimistic start and estimates that lag behind the sample average by a fraction of it show;
# four contexts of two arms with little exploration; two contexts with the same arms, where
# telling them apart only splits the data.
CONTEXT_HIDDEN = {
    "negative": ([[-7.0, -6.0, -7.5, -6.6], [-6.2, -7.0, -6.5, -7.1], [-7.3, -6.8, -6.0, -6.4]], 0.05, 250, 400),
    "four_contexts": ([[0.8, 0.2], [0.1, 0.5], [0.6, 0.7], [0.3, -0.4]], 0.05, 250, 400),
    "same_arms": ([[0.2, 0.9, 0.5], [0.2, 0.9, 0.5]], 0.1, 250, 400),
}
CONTEXT_SEEDS = 48


def _context_band(means, epsilon, steps, runs) -> dict:
    """Mean +- tolerance of each learner's average reward over CONTEXT_SEEDS seeds of the reference."""
    results = np.array([ref.contextual_bandit_experiment(np.array(means), epsilon, steps, runs,
                                                         np.random.default_rng(200 + seed))
                        for seed in range(CONTEXT_SEEDS)])
    # Five seed-to-seed standard deviations, and never tighter than 0.01, around the mean (16
    # seeds can underestimate the deviation by half; 48 give it within about 10%).
    tolerance = np.maximum(5 * results.std(axis=0, ddof=1), 0.01)
    # Rounded outwards to 3 decimals, so that the visible test prints short numbers.
    low = np.floor((results.mean(axis=0) - tolerance) * 1000) / 1000
    high = np.ceil((results.mean(axis=0) + tolerance) * 1000) / 1000
    return {"contextual_low": float(low[0]), "contextual_high": float(high[0]),
            "blind_low": float(low[1]), "blind_high": float(high[1])}


def _context_cases() -> dict:
    """The visible bandit's bands and ceilings, and each hidden bandit's bands, prefixed by its name."""
    visible = CONTEXT_VISIBLE
    values = {**_context_band(CONTEXT_MEANS, visible["epsilon"], visible["steps"], visible["runs"]),
              "context_means": CONTEXT_MEANS, **{name: value for name, value in visible.items()}}
    for name, case in CONTEXT_HIDDEN.items():
        values.update({f"{name}_{key}": value for key, value in zip(("means", "epsilon", "steps", "runs"), case)})
        values.update({f"{name}_{key}": value for key, value in _context_band(*case).items()})
    return values


ASSIGNMENT = Assignment("ch02_bandits", [
    introduction("Chapter 2 exercises: multi-armed bandits", """
        Every function works on one bandit, with values of shape `(k,)`, **and** on a batch of
        independent runs at once, shape `(n_runs, k)`: the last axis is always the arms. Numpy
        operations along `axis=-1` give you both for free. Draw random numbers only from the
        `rng` you are given. Arrays of values, counts and preferences are numpy arrays (the tests
        never pass lists).
    """),
    Code("""
        from dataclasses import dataclass

        import numpy as np

        from rlcourse.envs import BernoulliBandits, GaussianBandits
        from rlcourse.checks import check_between, check_close, check_equal, check_fraction, check_in
    """, "setup"),
    Markdown("""
        ## 1. Incremental sample averages

        After $n$ rewards, $Q_{n+1} = \\frac{1}{n}\\sum_{i=1}^{n} R_i = Q_n + \\frac{1}{n}(R_n - Q_n)$:
        the new estimate moves a fraction $1/n$ of the way towards the new reward.
    """),
    Exercise(ref.incremental_mean),
    Test("incremental_mean_values", 1, visible="""
        check_close(incremental_mean(2.0, 3, 5.0), 3.0, "incremental_mean(estimate=2.0, count=3, reward=5.0)")
        check_close(incremental_mean(0.0, 1, -1.5), -1.5, "incremental_mean(0.0, count=1, reward=-1.5)")
        check_close(incremental_mean(np.array([1.0, 2.0]), np.array([2, 4]), np.array([3.0, 2.0])),
                    [2.0, 2.0], "incremental_mean on arrays")
    """, hidden="""
        estimate = 0.0
        for n, reward in enumerate($rewards, start=1):
            estimate = incremental_mean(estimate, n, reward)
        check_close(estimate, $mean, "incremental means of 20 rewards, folded one by one")
    """, expected=_incremental_cases),
    Markdown("""
        ## 2. Greedy action selection with random tie-breaking

        $A_t = \\arg\\max_a Q_t(a)$. When several arms share the highest value, pick each of them
        with equal probability: always taking the first one (what `np.argmax` does) biases the
        agent, most visibly at the start when every estimate is 0.
    """),
    Exercise(ref.greedy_action),
    Test("greedy_action_ties", 3, visible="""
        rng = np.random.default_rng(0)
        check_equal(greedy_action(np.array([1.0, 5.0, 3.0]), rng), 1, "greedy_action([1, 5, 3])")
        check_equal(greedy_action(np.array([[1.0, 5.0, 3.0], [7.0, 0.0, -1.0]]), rng), [1, 0],
                    "greedy_action on a batch of two bandits")
        # Arms 1, 2 and 4 tie for the highest value: each should be picked a third of the time.
        values = np.array([2.0, 5.0, 5.0, 1.0, 5.0])
        picks = np.array([int(greedy_action(values, rng)) for _ in range(3000)])
        for arm in (1, 2, 4):
            check_fraction(np.sum(picks == arm), len(picks), 1 / 3,
                           f"share of greedy_action({values.tolist()}) picking arm {arm}")
        check_equal(np.sum((picks == 0) | (picks == 3)), 0, "picks of arms without the highest value")
    """, hidden="""
        check_share(greedy_action(np.zeros((4000, 2)), rng), 1, 0.5,
                    "share of arm 1 among two tied arms, greedy_action on a batch of 4000")
    """),
    Markdown("""
        ## 3. $\\epsilon$-greedy

        With probability $\\epsilon$ choose an arm uniformly at random (the greedy arm included),
        otherwise a greedy arm. The greedy arm is then chosen with probability
        $1 - \\epsilon + \\epsilon/|\\mathcal{A}|$ and every other arm with $\\epsilon/|\\mathcal{A}|$.
        `epsilon` may be a number or an array with one value per run.
    """),
    Exercise(ref.epsilon_greedy),
    Test("epsilon_greedy_probabilities", 2, visible="""
        # k = 4 and epsilon = 0.2: the greedy arm 1 with probability 0.85, the others 0.05 each.
        rng = np.random.default_rng(2)
        values = np.array([0.0, 1.0, 0.0, -1.0])
        picks = np.array([int(epsilon_greedy(values, 0.2, rng)) for _ in range(20000)])
        check_fraction(np.sum(picks == 1), len(picks), 0.85, "share of the greedy arm, epsilon=0.2, k=4")
        for arm in (0, 2, 3):
            check_fraction(np.sum(picks == arm), len(picks), 0.05, f"share of arm {arm}, epsilon=0.2, k=4")
    """, hidden="""
        # k = 3 and epsilon = 0.3: the greedy arm 2 with probability 1 - 0.3 + 0.1, the others 0.1.
        values = np.array([0.5, -1.0, 2.0])
        picks = [int(epsilon_greedy(values, 0.3, rng)) for _ in range(20000)]
        check_share(picks, 2, 0.8, "share of the greedy arm among 3 arms, epsilon=0.3")
        check_share(picks, 0, 0.1, "share of a non-greedy arm (arm 0) among 3 arms, epsilon=0.3")
        check_share(picks, 1, 0.1, "share of a non-greedy arm (arm 1) among 3 arms, epsilon=0.3")
    """),
    Test("epsilon_greedy_batch", 1, visible="""
        # On a batch, every run tosses its own coin: with epsilon = 0.5 some runs explore and
        # some do not in the same call.
        rng = np.random.default_rng(3)
        values = np.array([[0.0, 2.0, 1.0]] * 3000)
        check_equal(epsilon_greedy(values, 0.0, rng), np.ones(3000, dtype=int),
                    "epsilon_greedy with epsilon=0 on 3000 runs (always the greedy arm 1)")
        greedy_share = np.mean(np.asarray(epsilon_greedy(values, 0.5, rng)) == 1)
        check_between(greedy_share, 0.4, 0.9, "share of 3000 runs taking the greedy arm in one call, epsilon=0.5")
    """, hidden="""
        per_run = np.asarray(epsilon_greedy(values, np.repeat([0.0, 1.0], 1500), rng))
        check_equal(per_run[:1500], np.ones(1500, dtype=int), "runs given epsilon=0 in a per-run epsilon array")
        check_between((per_run[1500:] == 0).mean(), 0.2, 0.8, "share of arm 0 in runs given epsilon=1")
    """),
    Markdown("""
        ## 4. Upper confidence bounds

        $A_t = \\arg\\max_a \\left[Q_t(a) + c\\sqrt{\\ln t / N_t(a)}\\right]$, where an arm never
        tried ($N_t(a) = 0$) counts as maximising (its bound is infinite). Break ties at random
        (use your `greedy_action`). Avoid numpy warnings from dividing by zero: they go to stderr.
    """),
    Exercise(ref.ucb_action),
    Test("ucb_untried_first", 1, visible="""
        rng = np.random.default_rng(4)
        for _ in range(50):
            pick = ucb_action(np.array([5.0, 0.0, 9.0, 0.0]), np.array([3, 0, 2, 0]), 6, 2.0, rng)
            check_in(pick, [1, 3], "ucb_action(Q=[5, 0, 9, 0], N=[3, 0, 2, 0], t=6, c=2): an untried arm")
        check_in(ucb_action(np.zeros(3), np.zeros(3), 1, 2.0, rng), [0, 1, 2], "ucb_action at t=1, nothing tried")
    """, hidden="""
        check_equal(ucb_action($estimates, $counts, $t, 2.0, rng), $arms,
                    "ucb_action on 50 bandits that each have one untried arm (it must be chosen)")
    """, expected=_ucb_untried_cases),
    Test("ucb_bonus", 2, visible="""
        # Scores: 1 + 2 sqrt(ln 55 / 10) = 2.27, 1.5 + 2 sqrt(ln 55 / 40) = 2.13, 1.2 + 2 sqrt(ln 55 / 5) = 2.99
        rng = np.random.default_rng(5)
        check_equal(ucb_action(np.array([1.0, 1.5, 1.2]), np.array([10, 40, 5]), 55, 2.0, rng), 2,
                    "ucb_action(Q=[1, 1.5, 1.2], N=[10, 40, 5], t=55, c=2)")
        check_equal(ucb_action(np.array([1.0, 1.5, 1.2]), np.array([10, 40, 5]), 55, 0.1, rng), 1,
                    "ucb_action(Q=[1, 1.5, 1.2], N=[10, 40, 5], t=55, c=0.1)")
    """, hidden="""
        check_equal(ucb_action($estimates, $counts, $t, 1.5, rng), $actions,
                    "ucb_action on a batch of 200 random bandits, c=1.5")
    """, expected=_ucb_cases),
    Markdown("""
        ## 5. Bayesian bandits and Thompson sampling

        With a $\\mathrm{Beta}(\\alpha, \\beta)$ belief about a Bernoulli arm, a reward of 1 adds one
        to that arm's $\\alpha$, a reward of 0 one to its $\\beta$. Return new arrays; leave the
        inputs unchanged.
    """),
    Exercise(ref.beta_update),
    Test("beta_update_counts", 1, visible="""
        # The slides' example: prior Beta(1, 1), then rewards 1, 1, 0, 0 from arm 0.
        alpha, beta = np.ones(2), np.ones(2)
        for reward in (1, 1, 0, 0):
            alpha, beta = beta_update(alpha, beta, 0, reward)
        check_close(alpha, [3.0, 1.0], "alpha after rewards 1, 1, 0, 0 from arm 0")
        check_close(beta, [3.0, 1.0], "beta after rewards 1, 1, 0, 0 from arm 0")
        prior = np.ones(2)
        beta_update(prior, prior.copy(), 1, 1)
        check_close(prior, [1.0, 1.0], "the alpha passed in (it must not be changed in place)")
    """, hidden="""
        new_alpha, new_beta = beta_update($alpha, $beta, $actions, $rewards)
        check_close(new_alpha, $new_alpha, "alpha after one update of 6 runs at once")
        check_close(new_beta, $new_beta, "beta after one update of 6 runs at once")
    """, expected=_beta_cases),
    Markdown("""
        Thompson sampling draws one sample $\\tilde q(a) \\sim \\mathrm{Beta}(\\alpha_a, \\beta_a)$ per
        arm and plays the best sample: each arm is chosen with the probability that it is the
        best one under the current belief (probability matching).
    """),
    Exercise(ref.thompson_action),
    Test("thompson_probability_matching", 2, visible="""
        # Arm 0 ~ Beta(3, 2) (mean 0.6), arm 1 ~ Beta(2, 3) (mean 0.4): a sample of arm 0 beats
        # one of arm 1 with probability $p_arm0, so arm 0 is chosen that often, not always.
        rng = np.random.default_rng(6)
        picks = np.array([int(thompson_action(np.array([3.0, 2.0]), np.array([2.0, 3.0]), rng))
                          for _ in range(4000)])
        check_fraction(np.sum(picks == 0), 4000, $p_arm0, "share of arm 0 under Thompson sampling")
    """, hidden="""
        # A batch of 4000 runs, arm 0 ~ Beta(2, 1) against arm 1 ~ Beta(1, 1): arm 0 wins with
        # probability $p_batch_arm0.
        batch = thompson_action(np.tile([2.0, 1.0], (4000, 1)), np.tile([1.0, 1.0], (4000, 1)), rng)
        check_share(batch, 0, $p_batch_arm0, "share of arm 0 under Thompson sampling, a batch of 4000 runs")
    """, expected=_thompson_probability),
    Markdown("""
        ## 6. The gradient bandit

        Preferences $H_t(a)$ define the policy $\\pi_t(a) = e^{H_t(a)} / \\sum_b e^{H_t(b)}$. First a
        softmax that does not overflow for large preferences (subtract the maximum first), then
        the update $H_{t+1}(a) = H_t(a) + \\alpha (R_t - \\bar R_t)(\\mathbb{1}\\{a = A_t\\} - \\pi_t(a))$
        for every arm $a$, where $\\bar R_t$ is the baseline.
    """),
    Exercise(ref.softmax),
    Test("softmax_values", 1, visible="""
        check_close(softmax(np.log([1.0, 2.0, 3.0])), [1 / 6, 2 / 6, 3 / 6], "softmax(log [1, 2, 3])")
        check_close(softmax(np.array([1000.0, 1000.0])), [0.5, 0.5], "softmax([1000, 1000]) (no overflow)")
        check_close(softmax(np.zeros((2, 4))), np.full((2, 4), 0.25), "softmax of a batch of zeros")
    """, hidden="""
        check_close(softmax($preferences), $pi, "softmax of a batch of 8 random preference vectors")
        check_close(softmax(np.array([[1000.0, 999.0, 998.0], [-1000.0, -1000.0, -1001.0]])), $pi_large,
                    "softmax of preferences near +1000 and -1000 (no overflow, no division by 0)")
        check_close(softmax(np.array($spread_preferences)), $pi_spread,
                    "softmax of 2 rows whose preferences spread over more than 710 (exp of the spread overflows)")
    """, expected=lambda: {**_gradient_cases(), "spread_preferences": SPREAD_PREFERENCES}),
    Exercise(ref.gradient_bandit_update),
    Test("gradient_update_values", 2, visible="""
        # pi = 1/3 each; R - baseline = 1.5: the chosen arm gains 0.1 * 1.5 * 2/3, the others lose 0.1 * 1.5 / 3.
        check_close(gradient_bandit_update(np.zeros(3), 1, 2.0, 0.5, 0.1), [-0.05, 0.1, -0.05],
                    "gradient_bandit_update(H=0, A=1, R=2, baseline=0.5, alpha=0.1)")
    """, hidden="""
        check_close(gradient_bandit_update($preferences, $actions, $rewards, $baseline, 0.25), $updated,
                    "gradient_bandit_update on a batch of 8 runs")
    """, expected=_gradient_cases),
    Markdown("""
        ## 7. The bandit runner

        The agents below are given. Each holds `n_runs` independent runs, so one call of `act`
        chooses an arm for every run and one call of `learn` updates them all. A batch of
        bandit problems (`GaussianBandits`, `BernoulliBandits`) has `pull(actions) -> rewards`,
        `optimal_action` and `regret(actions)`.
    """),
    Given((ref.SampleAverageAgent, ref.EpsilonGreedyAgent, ref.UCBAgent, ref.ThompsonAgent,
           ref.GradientBanditAgent), "given_agents"),
    Markdown("""
        Write `run_bandit`: for $t = 1, \\dots, n$, ask the agent for actions, pull them, let the
        agent learn from the rewards, and record the averages over runs.
    """),
    Given((ref.BanditResult,), "given_result"),
    Exercise(ref.run_bandit),
    Test("run_bandit_bookkeeping", 2, visible="""
        class ScriptedAgent:
            # Always plays `arm`; remembers what it was told.
            def __init__(self, n_runs, arm):
                self.n_runs, self.arm, self.times, self.rewards = n_runs, arm, [], []
            def act(self, t, rng):
                self.times.append(t)
                return np.full(self.n_runs, self.arm)
            def learn(self, actions, rewards):
                self.rewards.append(np.asarray(rewards).tolist())

        rng = np.random.default_rng(7)
        for arm, reward, regret in ((0, 1.0, 0.0), (1, 0.0, 1.0)):
            agent = ScriptedAgent(3, arm)
            result = run_bandit(agent, BernoulliBandits(3, [1.0, 0.0], rng), 5, rng)
            check_close(result.mean_reward, np.full(5, reward), f"mean_reward when always playing arm {arm}")
            check_close(result.optimal_fraction, np.full(5, 1.0 - arm), f"optimal_fraction, always arm {arm}")
            check_close(result.mean_regret, np.full(5, regret), f"mean_regret, always arm {arm}")
            check_equal(agent.times, [1, 2, 3, 4, 5], "the t passed to agent.act")
            check_close(agent.rewards, np.full((5, 3), reward), "the rewards passed to agent.learn")
    """, hidden="""
        # Arm 1 of these two Bernoulli arms always pays 1 and arm 0 never does.
        agent = ScriptedAgent(2, 1)
        result = run_bandit(agent, BernoulliBandits(2, [0.0, 1.0], rng), 3, rng)
        check_equal(agent.times, [1, 2, 3], "the t passed to agent.act over 3 steps")
        check_close(agent.rewards, np.ones((3, 2)), "the rewards passed to agent.learn, always the paying arm")
        check_close(result.mean_reward, np.ones(3), "mean_reward when always playing an arm with a fixed payoff")
        check_close(result.optimal_fraction, np.ones(3), "optimal_fraction when always playing the best arm")
        check_close(result.mean_regret, np.zeros(3), "mean_regret when always playing the best arm")
        # Three runs that switch arms at every step: each step's averages go into that step's entry.
""" + textwrap.indent(ALTERNATING_AGENT.strip(), " " * 8) + """

        result = run_bandit(AlternatingAgent(3), BernoulliBandits(3, [1.0, 0.0], rng), 5, rng)
        check_close(result.mean_reward, $alt_reward, "mean_reward at each of 5 steps, runs switching arms every step")
        check_close(result.optimal_fraction, $alt_optimal, "optimal_fraction at each of 5 steps, runs switching arms")
        check_close(result.mean_regret, $alt_regret, "mean_regret at each of 5 steps, runs switching arms")
    """, expected=_alternating_case),
    Test("run_bandit_testbed", 2, visible="""
        # Fig 2.2 of Sutton & Barto: over the last 100 of 1000 steps, epsilon = 0.1 averages about
        # 1.35 reward and takes the optimal action about 80% of the time.
        rng = np.random.default_rng(8)
        result = run_bandit(EpsilonGreedyAgent($runs, 10, 0.1), GaussianBandits($runs, 10, rng), 1000, rng)
        check_between(result.mean_reward[-100:].mean(), 1.2, 1.55, "average reward, last 100 steps, epsilon=0.1")
        check_between(result.optimal_fraction[-100:].mean(), 0.7, 0.9, "optimal-action share, last 100 steps")
    """, hidden="""
        check_between(result.mean_reward[-100:].mean(), $reward - $reward_tol, $reward + $reward_tol,
                      "average reward over the last 100 steps against the reference runner")
        check_between(result.optimal_fraction[-100:].mean(), $optimal - $optimal_tol, $optimal + $optimal_tol,
                      "optimal-action share over the last 100 steps against the reference runner")
    """, expected=lambda: {"runs": TESTBED_RUNS, **_testbed_statistics()}),
    Markdown("""
        ## 8. An experiment: the contextual bandit

        In a contextual bandit (associative search, the last section of the chapter's page) each
        step starts in a context $c$, drawn at random and shown to the agent, and arm $a$ pays
        $q(c, a)$ on average. A learner that keeps one table $Q(c, \\cdot)$ per context can reach
        $\\frac{1}{|\\mathcal{C}|}\\sum_c \\max_a q(c, a)$ per step when contexts are equally likely; a
        learner that ignores the context is a plain bandit learner on the averaged arms and can
        reach only $\\max_a \\frac{1}{|\\mathcal{C}|}\\sum_c q(c, a)$. Which is larger, and by how
        much does each learner fall short of its ceiling in a few hundred steps?

        Write the experiment with your own `epsilon_greedy`: run both learners and return the
        average reward per step of each. The test runs it on two
        contexts where arm 0 is best in the first, arm 2 in the second, and arm 1, which pays
        0.6 in both, is the best arm on average but the best in neither: compare your two
        numbers with the ceilings 1.0 and 0.6. The tolerances are five seed-to-seed standard
        deviations of the reference experiment, so any correct order of drawing random numbers
        passes.
    """),
    Exercise(ref.contextual_bandit_experiment),
    Test("contextual_bandit_rewards", 2, visible="""
        # Arm 0 pays 1 in context 0, arm 2 pays 1 in context 1, arm 1 pays 0.6 in both: the
        # ceilings are 1.0 per step with the context and 0.6 without it.
        rng = np.random.default_rng(11)
        contextual, blind = contextual_bandit_experiment(np.array($context_means), $epsilon, $steps, $runs, rng)
        check_between(contextual, $contextual_low, $contextual_high,
                      "average reward per step of the contextual learner, epsilon=0.1, 300 steps, 500 runs")
        check_between(blind, $blind_low, $blind_high,
                      "average reward per step of the learner that ignores the context, the same experiment")
    """, hidden="""
        rng = np.random.default_rng(12)
        contextual, blind = contextual_bandit_experiment(np.array($negative_means), $negative_epsilon,
                                                         $negative_steps, $negative_runs, rng)
        check_between(contextual, $negative_contextual_low, $negative_contextual_high,
                      "contextual learner on 3 contexts of 4 arms whose means are all below 0")
        check_between(blind, $negative_blind_low, $negative_blind_high,
                      "learner ignoring the context on 3 contexts of 4 arms whose means are all below 0")
        contextual, blind = contextual_bandit_experiment(np.array($four_contexts_means), $four_contexts_epsilon,
                                                         $four_contexts_steps, $four_contexts_runs, rng)
        check_between(contextual, $four_contexts_contextual_low, $four_contexts_contextual_high,
                      "contextual learner on 4 contexts of 2 arms, epsilon=0.05")
        check_between(blind, $four_contexts_blind_low, $four_contexts_blind_high,
                      "learner ignoring the context on 4 contexts of 2 arms, epsilon=0.05")
        contextual, blind = contextual_bandit_experiment(np.array($same_arms_means), $same_arms_epsilon,
                                                         $same_arms_steps, $same_arms_runs, rng)
        check_between(contextual, $same_arms_contextual_low, $same_arms_contextual_high,
                      "contextual learner on 2 contexts whose arms pay the same")
        check_between(blind, $same_arms_blind_low, $same_arms_blind_high,
                      "learner ignoring the context on 2 contexts whose arms pay the same")
    """, expected=_context_cases),
])
