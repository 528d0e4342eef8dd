"""Chapter 4 reference solutions: exact properties of the updates, and the book's figures.

Runs are fewer than the book's where the stated tolerance allows (said at each test); every
expected number is either the book's, with its example or figure, or computed here.
"""
import sys

import gymnasium as gym
import numpy as np
import pytest

import rlcourse  # noqa: F401  (registers the environments)
from solutions import mc_td, td_control
from solutions.intro import Episode, run_episode, uniform_random_policy

INIT = np.r_[0.0, np.full(5, 0.5), 0.0]


def _walk():
    return gym.make("rlcourse/RandomWalk-v0")


# --- Prediction -------------------------------------------------------------------------------

def test_mc_prediction_first_and_every_visit():
    # G_0 = 1 + 0.5 * (0 + 0.5 * 2) = 1.5, G_1 = 1, G_2 = 2 (by hand).
    episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
    assert mc_td.mc_prediction([episode], np.zeros(4), 0.5)[-1].tolist() == [0, 1.5, 1.0, 0]
    every = mc_td.mc_prediction([episode], np.zeros(4), 0.5, first_visit=False)[-1]
    assert every.tolist() == [0, 1.75, 1.0, 0]


def test_mc_sample_averages_reach_the_true_values():
    # Example 6.2: v = 1/6 ... 5/6. 3000 episodes: each V(s) is a mean of >= ~1000 returns in
    # [0, 1], standard error <= 0.016; we allow 0.06.
    rng = np.random.default_rng(0)
    episodes = [run_episode(_walk(), uniform_random_policy(2), rng) for _ in range(3000)]
    values = mc_td.mc_prediction(episodes, np.zeros(7), 1.0)[-1]
    np.testing.assert_allclose(values[1:-1], np.arange(1, 6) / 6, atol=0.06)


def test_td0_update_batched_equals_one_at_a_time():
    rng = np.random.default_rng(1)
    values = rng.normal(size=(5, 7))
    states, next_states = rng.integers(7, size=(2, 5))
    rewards, terminated = rng.normal(size=5), rng.random(5) < 0.4
    one_by_one = values.copy()
    deltas = [mc_td.td0_update(one_by_one[i], states[i], rewards[i], next_states[i], terminated[i],
                               0.3, 0.9) for i in range(5)]
    flat = values.copy().reshape(-1)
    batch = mc_td.td0_update(flat, np.arange(5) * 7 + states, rewards, np.arange(5) * 7 + next_states,
                             terminated, 0.3, 0.9)
    np.testing.assert_allclose(batch, deltas)
    np.testing.assert_allclose(flat.reshape(5, 7), one_by_one)


def test_n_step_td_ends_are_td0_and_every_visit_mc():
    # n = 1 is TD(0); n longer than any episode is constant-alpha every-visit MC (section 7.1).
    policy = uniform_random_policy(2)
    td0 = mc_td.td0_prediction(_walk(), policy, INIT, 30, 0.1, 0.9, np.random.default_rng(2))
    one = mc_td.n_step_td_prediction(_walk(), policy, INIT, 1, 30, 0.1, 0.9, np.random.default_rng(2))
    np.testing.assert_allclose(one, td0, atol=1e-12)
    rng = np.random.default_rng(3)
    episodes = [run_episode(_walk(), policy, rng) for _ in range(30)]
    mc = mc_td.mc_prediction(episodes, INIT, 0.9, alpha=0.1, first_visit=False)
    long = mc_td.n_step_td_prediction(_walk(), policy, INIT, 10_000, 30, 0.1, 0.9,
                                      np.random.default_rng(3))
    np.testing.assert_allclose(long, mc, atol=1e-12)


def test_n_step_return_is_the_books_definition():
    rewards = np.array([1.0, -2.0, 0.5])
    expected = 1.0 + 0.9 * -2.0 + 0.81 * 0.5 + 0.729 * 4.0
    assert mc_td.n_step_return(rewards, 4.0, 0.9) == pytest.approx(expected)
    with pytest.raises(ValueError, match="n must be"):
        mc_td.n_step_td_prediction(_walk(), uniform_random_policy(2), INIT, 0, 1, 0.1, 1.0,
                                   np.random.default_rng(0))


# --- Example 6.2: the random walk figure --------------------------------------------------------

TD_ALPHAS, MC_ALPHAS = (0.05, 0.1, 0.15), (0.01, 0.02, 0.03, 0.04)


@pytest.fixture(scope="module")
def walk_curves():
    rng = np.random.default_rng(4)
    return (mc_td.random_walk_rms("td", TD_ALPHAS, 100, 100, rng).rms.mean(axis=1),
            mc_td.random_walk_rms("mc", MC_ALPHAS, 100, 100, rng).rms.mean(axis=1))


def test_random_walk_curves_match_example_6_2(walk_curves):
    td, mc = walk_curves
    true_values = _walk().unwrapped.true_values()
    np.testing.assert_allclose(true_values[1:-1], np.arange(1, 6) / 6)  # 1/6 ... 5/6
    # Every curve starts at the RMS error of V = 0.5: sqrt(mean((0.5 - k/6)^2)) = 0.236.
    np.testing.assert_allclose(td[:, 0], np.sqrt(1 / 18))
    np.testing.assert_allclose(mc[:, 0], np.sqrt(1 / 18))
    # The book's figure (y axis 0..0.25, 100 runs): TD beats every MC step size late on; its
    # curves end between about 0.03 and 0.1, MC's between about 0.06 and 0.15.
    assert td[:, 75:].mean(axis=1).max() < mc[:, 75:].mean(axis=1).min()
    assert np.all((0.02 < td[:, -1]) & (td[:, -1] < 0.1)), td[:, -1]
    assert np.all((0.05 < mc[:, -1]) & (mc[:, -1] < 0.16)), mc[:, -1]
    # Larger steps learn faster at first: after 10 episodes the largest alpha is ahead of the
    # smallest (neighbouring MC step sizes are within noise of each other there).
    assert td[-1, 10] < td[0, 10] - 0.03 and mc[-1, 10] < mc[0, 10] - 0.02


@pytest.mark.slow
def test_random_walk_vectorised_equals_per_run_loop(walk_curves):
    # Same statistics from 100 per-run loops through the gymnasium API (alpha = 0.1 TD and
    # 0.02 MC): means within 4 standard errors of their difference, at episodes 10, 50, 100.
    td, mc = walk_curves
    rng = np.random.default_rng(5)
    true_values = _walk().unwrapped.true_values()
    policy = uniform_random_policy(2)
    loop_td = np.array([mc_td.rms_error(mc_td.td0_prediction(_walk(), policy, INIT, 100, 0.1, 1.0, rng),
                                        true_values) for _ in range(100)])
    loop_mc = []
    for _ in range(100):
        episodes = [run_episode(_walk(), policy, rng) for _ in range(100)]
        loop_mc.append(mc_td.rms_error(mc_td.mc_prediction(episodes, INIT, 1.0, 0.02, first_visit=False),
                                       true_values))
    for vectorised, loop in ((td[1], loop_td), (mc[1], np.array(loop_mc))):
        for e in (10, 50, 100):
            standard_error = loop[:, e].std(ddof=1) / np.sqrt(100) * np.sqrt(2)
            assert abs(loop[:, e].mean() - vectorised[e]) < 4 * standard_error


def test_random_walk_rejects_unknown_method():
    with pytest.raises(ValueError, match="method"):
        mc_td.random_walk_rms("dp", (0.1,), 1, 1, np.random.default_rng(0))


# --- Control: single updates ------------------------------------------------------------------

def test_targets_at_terminal_states_are_the_reward():
    q = np.array([3.0, -1.0])
    assert td_control.sarsa_target(2.0, q, 0, 0.9, True) == 2.0
    assert td_control.q_learning_target(2.0, q, 0.9, True) == 2.0
    assert td_control.double_q_target(2.0, q, q[::-1], 0.9, True) == 2.0
    assert td_control.double_q_target(2.0, q, q[::-1], 0.5, False) == pytest.approx(2.0 + 0.5 * -1.0)


def test_epsilon_greedy_action_matches_the_batched_bandit_rule():
    # One rule, two implementations (per state for speed, batched in solutions.bandits): the
    # same probabilities, 1 - eps + eps/k split over tied greedy actions, within 5 sigma.
    from solutions.bandits import epsilon_greedy
    q, n = np.array([1.0, 3.0, 3.0, 0.0]), 20_000
    rng = np.random.default_rng(6)
    single = np.bincount([td_control.epsilon_greedy_action(q, 0.2, rng) for _ in range(n)], minlength=4)
    batched = np.bincount(epsilon_greedy(np.tile(q, (n, 1)), 0.2, rng), minlength=4)
    expected = np.array([0.05, 0.45, 0.45, 0.05])
    for counts in (single, batched):
        assert np.all(np.abs(counts / n - expected) < 5 * np.sqrt(expected * (1 - expected) / n))


# --- Example 6.5: windy gridworld ---------------------------------------------------------------

def test_windy_sarsa_matches_example_6_5():
    # The book's figure: 170 episodes take about 8000 time steps (alpha 0.5, eps 0.1). Three
    # runs (the book shows one): their mean within 15%.
    env = gym.make("rlcourse/WindyGridworld-v0")
    steps = [td_control.windy_gridworld_sarsa(170, np.random.default_rng(7 + s)).lengths.sum()
             for s in range(3)]
    assert 6800 < np.mean(steps) < 9200, steps
    # Later, eps-greedy exploration keeps episodes a few steps above the 15-step minimum
    # (book: about 17); over episodes 500..1000 of one run we accept 15..22.
    long = td_control.windy_gridworld_sarsa(1000, np.random.default_rng(8))
    assert 15 <= long.lengths[500:].mean() <= 22
    # Its greedy path is then a proper path near the 15-step optimum (Sarsa learns the values of
    # the eps-greedy policy, and alpha = 0.5 keeps them noisy: over 12 seeds we saw 15 to 17).
    states, total = td_control.greedy_path(env, long.q)
    assert states[-1] == env.unwrapped.goal_state and -20 <= total <= -15, total


def test_windy_q_learning_greedy_path_takes_15_steps():
    env = gym.make("rlcourse/WindyGridworld-v0")
    run = td_control.q_learning(env, 500, 0.5, 0.1, 1.0, np.random.default_rng(9))
    states, total = td_control.greedy_path(env, run.q)
    assert total == -15 and len(states) == 16


# --- Example 6.6: cliff walking -----------------------------------------------------------------

@pytest.fixture(scope="module")
def cliff_runs():
    rng = np.random.default_rng(10)  # 5 runs of 500 episodes per method (the book averages more)
    return {m: td_control.cliff_walking_runs(m, 5, 500, rng) for m in ("sarsa", "q_learning")}


def _along_the_edge(states):
    """Whether the path visits row 2 above the cliff (columns 1..10)."""
    return any(s // 12 == 2 and 1 <= s % 12 <= 10 for s in states)


@pytest.mark.slow
def test_cliff_online_returns_match_example_6_6(cliff_runs):
    # Book: Sarsa's sum of rewards per episode settles near -25, Q-learning's near -50.
    # Means over episodes 100..500 of 5 runs (run-to-run spread ~5 for Sarsa, ~2 for Q).
    sarsa = np.mean([r.returns[100:].mean() for r in cliff_runs["sarsa"]])
    q = np.mean([r.returns[100:].mean() for r in cliff_runs["q_learning"]])
    assert -36 < sarsa < -20, sarsa
    assert -56 < q < -43, q


@pytest.mark.slow
def test_cliff_greedy_paths_match_example_6_6(cliff_runs):
    env = gym.make("CliffWalking-v1")
    for run in cliff_runs["q_learning"]:  # the optimal path along the edge, -13
        states, total = td_control.greedy_path(env, run.q)
        assert total == -13 and _along_the_edge(states)
    # Sarsa: a longer, safer path than the edge one, in most runs (alpha = 0.5 keeps its values
    # noisy, so one run's greedy policy can still loop; we saw 17 of 20 runs end at -17).
    totals = [td_control.greedy_path(env, r.q)[1] for r in cliff_runs["sarsa"]]
    assert sum(-25 <= total < -13 for total in totals) >= 3, totals


# --- Example 6.7, Figure 6.5: maximization bias -------------------------------------------------

@pytest.fixture(scope="module")
def max_bias_curves():
    rng = np.random.default_rng(11)  # the book's 10,000 runs x 300 episodes
    return {m: td_control.max_bias_left_fraction(m, 10_000, 300, rng) for m in ("q_learning", "double_q")}


@pytest.mark.slow
def test_max_bias_matches_figure_6_5(max_bias_curves):
    q, double = max_bias_curves["q_learning"], max_bias_curves["double_q"]
    # Episode 1: Q = 0, ties broken at random: half go left (5 binomial sigma over 10,000).
    assert abs(q[0] - 0.5) < 0.025 and abs(double[0] - 0.5) < 0.025
    # Q-learning at first strongly favours left; Double Q-learning does not.
    assert q[5:30].max() > 0.7 and q[:50].mean() > 0.5
    assert double[:50].mean() < q[:50].mean() - 0.3
    # Late on: Double Q-learning near the 5% that eps = 0.1 forces, Q-learning clearly above
    # it (book: "about 5% more often than optimal").
    assert 0.05 < double[200:].mean() < 0.09, double[200:].mean()
    assert 0.08 < q[200:].mean() < 0.18, q[200:].mean()


@pytest.mark.slow
def test_max_bias_vectorised_equals_per_run_loop(max_bias_curves):
    # 200 per-run loops through the gymnasium API; left rate over a window of episodes within
    # 4 standard errors (from the run-to-run spread) of the vectorised 10,000-run curve.
    env = gym.make("rlcourse/MaxBias-v0")
    rng = np.random.default_rng(12)
    for name, learner, window in (("q_learning", td_control.q_learning, slice(0, 60)),
                                  ("double_q", td_control.double_q_learning, slice(0, 60))):
        rates = np.array([(learner(env, 60, 0.1, 0.1, 1.0, rng, seed=run).first_actions[window] == 0).mean()
                          for run in range(200)])
        standard_error = rates.std(ddof=1) / np.sqrt(200)
        assert abs(rates.mean() - max_bias_curves[name][window].mean()) < 4 * standard_error


class _SameDraws:
    """A stand-in for a Generator that gives two implementations the same draws, whatever their order.

    Each kind of draw has a stream of its own, told apart by the function that draws: the
    explore-or-not uniforms and the random actions (epsilon-greedy), the coin of Double
    Q-learning, B's rewards (``max_bias.transition``). Greedy ties always go to the lowest
    index (the batched code breaks them by uniform noise, the per-run code by an integer), and
    the batched code's random action, drawn whether it explores or not, takes a draw only
    when it explores. Any other caller fails the test, so a renamed function cannot slip by.
    """

    def __init__(self, seed, epsilon):
        streams = np.random.default_rng(seed)
        self.streams = {kind: iter(streams.random(5000)) for kind in ("explore", "arm", "coin")}
        self.rewards = iter(streams.normal(-0.1, 1.0, 5000))
        self.epsilon, self.exploring = epsilon, None

    def _caller(self):
        return sys._getframe(2).f_code.co_name  # the function that called random(), integers()...

    def _take(self, kind, size):
        count = int(np.prod(size)) if size is not None else 1
        values = np.array([next(self.streams[kind]) for _ in range(count)])
        return float(values[0]) if size is None else values.reshape(size)

    def random(self, size=None):
        caller = self._caller()
        if caller in ("epsilon_greedy_action", "epsilon_greedy"):
            draws = self._take("explore", size)
            self.exploring = np.asarray(draws) < self.epsilon
            return draws
        if caller in ("double_q_learning", "learn"):
            return self._take("coin", size)
        if caller == "greedy_action":  # noise among tied arms: decreasing, so the lowest index wins
            return np.tile(np.linspace(1.0, 0.5, size[-1]), (size[0], 1))
        raise AssertionError(f"unexpected random() from {caller}")

    def integers(self, high, size=None):
        caller = self._caller()
        if caller not in ("epsilon_greedy_action", "epsilon_greedy"):
            raise AssertionError(f"unexpected integers() from {caller}")
        exploring = np.broadcast_to(self.exploring, () if size is None else size)
        arms = np.zeros(exploring.shape, dtype=np.int64)  # a tie (per-run code): the lowest index
        arms[exploring] = (self._take("arm", (int(exploring.sum()),)) * high).astype(np.int64)
        return int(arms) if size is None else arms

    def normal(self, loc, scale, size):
        assert self._caller() == "transition" and (loc, scale) == (-0.1, 1.0)
        return np.array([next(self.rewards) for _ in range(int(np.prod(size)))])


@pytest.mark.parametrize("method,learner", [("double_q", td_control.double_q_learning),
                                            ("q_learning", td_control.q_learning)])
def test_max_bias_batched_run_equals_the_exercise_on_the_same_draws(method, learner):
    # One run of the batched Fig 6.5 code and the exercise's learner on MaxBias-v0, fed the same
    # exploration, action, coin and reward draws: the same action in A in every episode. Ten
    # streams: one alone can hide a difference (a halved step size changed 5 of 10 here).
    n_episodes, epsilon = 300, 0.3
    env = gym.make("rlcourse/MaxBias-v0")
    env.reset(seed=0)
    for stream in range(10):
        batched = td_control.max_bias_left_fraction(method, 1, n_episodes, _SameDraws(stream, epsilon),
                                                    epsilon=epsilon)
        draws = _SameDraws(stream, epsilon)
        env.unwrapped.np_random = draws  # B's rewards from the same stream (resets without a seed keep it)
        went_left = learner(env, n_episodes, 0.1, epsilon, 1.0, draws).first_actions == 0
        assert 0.1 < went_left.mean() < 0.9  # both actions taken: the comparison can tell them apart
        np.testing.assert_array_equal(batched, went_left.astype(float), err_msg=f"stream {stream}")


def test_same_draws_tell_double_q_from_q_learning():
    # The check above can fail: on the same draws, Q-learning's choices are not Double Q-learning's.
    epsilon = 0.3
    double = td_control.max_bias_left_fraction("double_q", 1, 300, _SameDraws(5, epsilon), epsilon=epsilon)
    single = td_control.max_bias_left_fraction("q_learning", 1, 300, _SameDraws(5, epsilon), epsilon=epsilon)
    assert not np.array_equal(double, single)


def test_max_bias_rejects_unknown_method():
    with pytest.raises(ValueError, match="method"):
        td_control.max_bias_left_fraction("sarsa", 1, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="method"):
        td_control.cliff_walking_runs("double_q", 1, 1, np.random.default_rng(0))


# --- GLIE Monte Carlo control ---------------------------------------------------------------------

def test_glie_mc_control_finds_q_star_on_the_random_walk():
    # gamma = 0.9: right is optimal, q*(s, right) = 0.9 ** (5 - s) from the start state on.
    run = td_control.glie_mc_control(_walk(), 400, 0.9, np.random.default_rng(13))
    assert run.q[3:6].argmax(axis=1).tolist() == [1, 1, 1]
    np.testing.assert_allclose(run.q[3:6, 1], 0.9 ** np.arange(2, -1, -1), atol=0.05)
