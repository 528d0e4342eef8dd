"""Chapter 4 exercises: Monte Carlo and TD prediction, eps-greedy, Sarsa, Q-learning, Double Q."""
from functools import lru_cache

import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from autograder.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import intro, mc_td, td_control as ref

RANDOM_WALK_INIT = [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]
MAX_BIAS_RUNS = 200


def _walk_episodes(seed, n):
    env = gym.make("rlcourse/RandomWalk-v0")
    rng = np.random.default_rng(seed)
    return [intro.run_episode(env, intro.uniform_random_policy(2), rng) for _ in range(n)]


def _mc_cases():
    episodes = _walk_episodes(11, 30)
    return {"observations": [[int(s) for s in e.observations] for e in episodes],
            "rewards": [e.rewards for e in episodes],
            "first": mc_td.mc_prediction(episodes, np.zeros(7), 0.9)[-1],
            "every": mc_td.mc_prediction(episodes, np.zeros(7), 0.9, first_visit=False)[-1],
            "constant": mc_td.mc_prediction(episodes, np.full(7, 0.5), 0.9, alpha=0.1)[-1]}


def _td0_cases():
    rng = np.random.default_rng(12)
    values = rng.normal(size=(20, 6))
    states, next_states = rng.integers(6, size=(2, 20))
    rewards, terminated = rng.normal(size=20).round(2), rng.random(20) < 0.3
    deltas, updated = [], []
    for v, s, r, s2, term in zip(values, states, rewards, next_states, terminated):
        v = v.copy()
        deltas.append(mc_td.td0_update(v, s, r, s2, term, 0.3, 0.9))
        updated.append(v)
    return {"values": values, "states": states, "next_states": next_states, "rewards": rewards,
            "terminated": terminated, "deltas": np.array(deltas, dtype=float), "updated": np.array(updated)}


SCRIPT = [int(a) for a in np.random.default_rng(13).integers(2, size=61)]


def _scripted_td():
    env = gym.make("rlcourse/RandomWalk-v0")
    return {"script": SCRIPT,
            "td0": mc_td.td0_prediction(env, mc_td.replay_policy(SCRIPT), RANDOM_WALK_INIT, 12,
                                        0.2, 1.0, np.random.default_rng(0)),
            "nstep": mc_td.n_step_td_prediction(env, mc_td.replay_policy(SCRIPT), RANDOM_WALK_INIT,
                                                3, 12, 0.2, 0.9, np.random.default_rng(0))}


def _convergence(learner, n=None):
    """Tolerance for the mean of V over episodes 500..1000: 5 spreads over 8 reference seeds."""
    env = gym.make("rlcourse/RandomWalk-v0")
    means = []
    for seed in range(8):
        args = (env, intro.uniform_random_policy(2), RANDOM_WALK_INIT)
        tail = (1000, 0.05, 1.0, np.random.default_rng(200 + seed))
        history = learner(*args, *tail) if n is None else learner(*args, n, *tail)
        means.append(history[500:].mean(axis=0)[1:-1])
    spread = float(np.std(means, axis=0, ddof=1).max())
    return {"true_values": env.unwrapped.true_values()[1:-1], "tolerance": max(5 * spread, 0.02)}


def _n_step_cases():
    rng = np.random.default_rng(14)
    cases = [(rng.normal(size=k).round(2), round(float(rng.normal()), 2)) for k in range(0, 6)]
    return {"cases": [(r.tolist(), b) for r, b in cases],
            "returns": [mc_td.n_step_return(r, b, 0.8) for r, b in cases]}


def _target_cases():
    rng = np.random.default_rng(15)
    rewards, terminated = rng.normal(size=12).round(2), rng.random(12) < 0.3
    next_q, other_q = rng.normal(size=(2, 12, 4))
    next_actions = rng.integers(4, size=12)
    return {"rewards": rewards, "terminated": terminated, "next_q": next_q, "other_q": other_q,
            "next_actions": next_actions,
            "sarsa": [ref.sarsa_target(r, q, a, 0.9, t)
                      for r, q, a, t in zip(rewards, next_q, next_actions, terminated)],
            "q_learning": ref.q_learning_target(rewards, next_q, 0.9, terminated),
            "double": ref.double_q_target(rewards, next_q, other_q, 0.9, terminated)}


def _mc_control_cases():
    env = gym.make("CliffWalking-v1")
    rng = np.random.default_rng(16)
    episode = intro.run_episode(env, intro.uniform_random_policy(4), rng, seed=0)
    q, counts = np.zeros((48, 4)), np.zeros((48, 4), dtype=np.int64)
    ref.mc_control_update(q, counts, episode, 0.9)
    return {"observations": [int(s) for s in episode.observations], "actions": episode.actions,
            "rewards": episode.rewards, "q": q, "counts": counts}


@lru_cache(maxsize=1)
def _max_bias_rates():
    """Mean left rate and its tolerance (5 standard errors over MAX_BIAS_RUNS runs)."""
    env = gym.make("rlcourse/MaxBias-v0")
    out = {}
    for name, learner, episodes, window in (("q", ref.q_learning, 100, slice(0, 100)),
                                            ("double", ref.double_q_learning, 300, slice(100, 300))):
        rates = np.array([(learner(env, episodes, 0.1, 0.1, 1.0, np.random.default_rng(300 + s), seed=s)
                           .first_actions[window] == 0).mean() for s in range(400)])
        out[f"{name}_rate"] = float(rates.mean())
        out[f"{name}_tolerance"] = float(5 * rates.std(ddof=1) / np.sqrt(MAX_BIAS_RUNS))
    return out


ASSIGNMENT = Assignment("ch04_td", [
    introduction("Chapter 4 exercises: Monte Carlo and temporal-difference learning", """
        Use only the random generator `rng` that you are given, never `np.random.seed` or numpy's
        global random functions. Environments are used through gymnasium's `reset` and `step`;
        an episode ends when `terminated` or `truncated` is true, and only `terminated` means the
        next state is terminal (its value is 0).
    """),
    Code("""
        from dataclasses import dataclass, field

        import numpy as np
        import gymnasium as gym

        import rlcourse  # registers the course environments
        from rlcourse.checks import StepBudget, check_between, check_close, check_equal, check_fraction
    """, "setup"),
    Markdown("""
        From chapter 1 you have the episode container, the agent-environment loop, discounted
        returns and the uniform random policy. `replay_policy` is a scripted policy that plays a
        fixed list of actions, so that a test can know exactly what happens.
    """),
    Given((intro.Episode, intro.run_episode, intro.discounted_returns, intro.uniform_random_policy,
           mc_td.replay_policy), "given_chapter1"),
    Markdown("""
        ## 1. Monte Carlo prediction

        Monte Carlo prediction averages the returns that followed visits to a state. *First-visit*
        MC uses, in each episode, only the return after the first visit to $s$; *every-visit* MC
        uses the returns after all visits. The sample average is kept incrementally,
        $N(s) \\leftarrow N(s) + 1$, $V(s) \\leftarrow V(s) + \\frac{1}{N(s)}(G_t - V(s))$; constant-$\\alpha$
        MC uses $V(s) \\leftarrow V(s) + \\alpha (G_t - V(s))$ instead.
    """),
    Exercise(mc_td.mc_prediction),
    Test("mc_prediction_first_visit", 2, visible="""
        # One episode 1, 2, 1, 3 with rewards 1, 0, 2 and gamma = 0.5: G_0 = 1.5, G_1 = 1, G_2 = 2.
        # First-visit MC uses G_0 for state 1 (not G_2) and G_1 for state 2.
        episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
        history = mc_prediction([episode], np.zeros(4), 0.5)
        check_close(history, [[0, 0, 0, 0], [0, 1.5, 1.0, 0]], "mc_prediction([episode], zeros, 0.5)")
    """, hidden="""
        episodes = [Episode(observations=o, actions=[0] * len(r), rewards=r)
                    for o, r in zip($observations, $rewards)]
        check_close(mc_prediction(episodes, np.zeros(7), 0.9)[-1], $first,
                    "first-visit MC on 30 random-walk episodes, gamma = 0.9")
    """, expected=_mc_cases),
    Test("mc_prediction_every_visit", 1, visible="""
        # Every-visit MC averages G_0 = 1.5 and G_2 = 2 for state 1.
        episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
        history = mc_prediction([episode], np.zeros(4), 0.5, first_visit=False)
        check_close(history[-1], [0, 1.75, 1.0, 0], "mc_prediction([episode], zeros, 0.5, first_visit=False)")
    """, hidden="""
        episodes = [Episode(observations=o, actions=[0] * len(r), rewards=r)
                    for o, r in zip($observations, $rewards)]
        check_close(mc_prediction(episodes, np.zeros(7), 0.9, first_visit=False)[-1], $every,
                    "every-visit MC on 30 random-walk episodes, gamma = 0.9")
    """, expected=_mc_cases),
    Test("mc_prediction_constant_alpha", 1, visible="""
        # Constant-alpha MC: V(1) = 0.5 + 0.5 * (1.5 - 0.5) = 1.0 after the first episode.
        episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
        history = mc_prediction([episode, episode], np.full(4, 0.5), 0.5, alpha=0.5)
        check_close(history[1], [0.5, 1.0, 0.75, 0.5], "constant-alpha MC after one episode")
        check_close(history[2], [0.5, 1.25, 0.875, 0.5], "constant-alpha MC after two episodes")
    """, hidden="""
        episodes = [Episode(observations=o, actions=[0] * len(r), rewards=r)
                    for o, r in zip($observations, $rewards)]
        check_close(mc_prediction(episodes, np.full(7, 0.5), 0.9, alpha=0.1)[-1], $constant,
                    "constant-alpha first-visit MC on 30 random-walk episodes")
    """, expected=_mc_cases),
    Markdown("""
        ## 2. TD(0)

        TD(0) updates after every step towards the TD target $R_{t+1} + \\gamma V(S_{t+1})$; the
        TD error is $\\delta_t = R_{t+1} + \\gamma V(S_{t+1}) - V(S_t)$. A terminal state has value 0
        whatever the table holds there.
    """),
    Exercise(mc_td.td0_update),
    Test("td0_update_step", 1, visible="""
        # delta = 1 + 0.9 * 0.2 - 0.5 = 0.68, V(1) = 0.5 + 0.1 * 0.68 = 0.568
        values = np.array([0.0, 0.5, 0.2, 0.9])
        delta = td0_update(values, 1, 1.0, 2, False, 0.1, 0.9)
        check_close(delta, 0.68, "the TD error of td0_update(V, 1, 1.0, 2, False, 0.1, 0.9)")
        check_close(values, [0.0, 0.568, 0.2, 0.9], "V after that update")
    """, hidden="""
        for i, (s, r, s2) in enumerate(zip($states, $rewards, $next_states)):
            if not $terminated[i]:
                values = np.array($values[i])
                delta = td0_update(values, int(s), float(r), int(s2), False, 0.3, 0.9)
                check_close(delta, $deltas[i], f"TD error, case {i}")
                check_close(values, $updated[i], f"V after the update, case {i}")
    """, expected=_td0_cases),
    Test("td0_update_terminal", 1, visible="""
        # S' = 3 is terminal: the target is R alone, although the table holds 0.9 there.
        values = np.array([0.0, 0.5, 0.2, 0.9])
        delta = td0_update(values, 2, 1.0, 3, True, 0.5, 0.9)
        check_close(delta, 0.8, "the TD error into a terminal state (1.0 - 0.2)")
        check_close(values, [0.0, 0.5, 0.6, 0.9], "V after an update into a terminal state")
    """, hidden="""
        for i, (s, r, s2) in enumerate(zip($states, $rewards, $next_states)):
            if $terminated[i]:
                values = np.array($values[i])
                delta = td0_update(values, int(s), float(r), int(s2), True, 0.3, 0.9)
                check_close(delta, $deltas[i], f"TD error into a terminal state, case {i}")
                check_close(values, $updated[i], f"V after the update, case {i}")
    """, expected=_td0_cases),
    Exercise(mc_td.td0_prediction),
    Test("td0_prediction_scripted", 2, visible="""
        # Always right from C (state 3): only the step into the right end changes V,
        # V(5) = 0.5 + 0.5 * (1 - 0.5) = 0.75.
        env = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=100, message="the episode never ended")
        initial = [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]
        history = td0_prediction(env, replay_policy([1]), initial, 1, 0.5, 1.0, np.random.default_rng(0))
        check_close(history, [initial, [0, 0.5, 0.5, 0.5, 0.5, 0.75, 0]], "TD(0) history, one always-right episode")
    """, hidden="""
        env = gym.make("rlcourse/RandomWalk-v0")
        history = td0_prediction(env, replay_policy($script), initial, 12, 0.2, 1.0, np.random.default_rng(0))
        check_close(history, $td0, "TD(0) history over 12 scripted random-walk episodes, gamma = 1")
    """, expected=_scripted_td),
    Test("td0_prediction_converges", 2, visible="""
        # Under the random policy the true values are 1/6 ... 5/6 (Sutton & Barto Example 6.2).
        # With alpha = 0.05, V averaged over episodes 500..1000 must be close to them.
        env = gym.make("rlcourse/RandomWalk-v0")
        history = td0_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 1000,
                                 0.05, 1.0, np.random.default_rng(1))
        average = history[500:].mean(axis=0)[1:-1]
        check_close(average, $true_values, "TD(0) values averaged over episodes 500..1000",
                    atol=$tolerance, rtol=0)
    """, expected=lambda: _convergence(mc_td.td0_prediction)),
    Markdown("""
        ## 3. n-step TD

        The n-step return $G_{t:t+n} = R_{t+1} + \\gamma R_{t+2} + \\dots + \\gamma^{n-1} R_{t+n}
        + \\gamma^n V(S_{t+n})$ sits between TD(0) (n = 1) and Monte Carlo (n = infinity).
    """),
    Exercise(mc_td.n_step_return),
    Test("n_step_return_values", 1, visible="""
        # 1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 10 = 4
        check_close(n_step_return([1.0, 2.0, 3.0], 10.0, 0.5), 4.0, "n_step_return([1, 2, 3], 10, 0.5)")
        check_close(n_step_return([], 10.0, 0.5), 10.0, "n_step_return([], 10, 0.5)")
    """, hidden="""
        for (rewards, bootstrap), expected in zip($cases, $returns):
            check_close(n_step_return(rewards, bootstrap, 0.8), expected,
                        f"n_step_return({rewards}, {bootstrap}, 0.8)")
    """, expected=_n_step_cases),
    Exercise(mc_td.n_step_td_prediction),
    Test("n_step_td_scripted", 2, visible="""
        # Always right with n = 2 from C: S_1 = 4 is updated towards R_2 + R_3 = 1 at the end.
        env = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=100, message="the episode never ended")
        initial = [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]
        history = n_step_td_prediction(env, replay_policy([1]), initial, 2, 1, 0.5, 1.0,
                                       np.random.default_rng(0))
        check_close(history[-1], [0, 0.5, 0.5, 0.5, 0.75, 0.75, 0], "2-step TD after one always-right episode")
    """, hidden="""
        env = gym.make("rlcourse/RandomWalk-v0")
        history = n_step_td_prediction(env, replay_policy($script), initial, 3, 12, 0.2, 0.9,
                                       np.random.default_rng(0))
        check_close(history, $nstep, "3-step TD history over 12 scripted random-walk episodes")
    """, expected=_scripted_td),
    Test("n_step_td_converges", 1, visible="""
        # 3-step TD under the random policy: averaged over episodes 500..1000, close to 1/6 ... 5/6.
        env = gym.make("rlcourse/RandomWalk-v0")
        history = n_step_td_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 3,
                                       1000, 0.05, 1.0, np.random.default_rng(2))
        check_close(history[500:].mean(axis=0)[1:-1], $true_values,
                    "3-step TD values averaged over episodes 500..1000", atol=$tolerance, rtol=0)
    """, expected=lambda: _convergence(mc_td.n_step_td_prediction, 3)),
    Markdown("""
        ## 4. epsilon-greedy action selection from Q

        With probability $\\epsilon$ pick one of the $k$ actions uniformly, otherwise a greedy one,
        breaking ties between greedy actions uniformly at random. When an `action_mask` is given,
        only the actions it marks exist.
    """),
    Exercise(ref.epsilon_greedy_action),
    Test("epsilon_greedy_ties", 1, visible="""
        # epsilon = 0 and actions 1 and 2 tie: each must be picked about half the time.
        rng = np.random.default_rng(3)
        picks = np.array([epsilon_greedy_action(np.array([1.0, 3.0, 3.0, 0.0]), 0.0, rng) for _ in range(4000)])
        check_fraction(int(np.sum(picks == 1)), 4000, 0.5, "how often tied greedy action 1 is chosen")
        check_fraction(int(np.sum(picks == 2)), 4000, 0.5, "how often tied greedy action 2 is chosen")
    """),
    Test("epsilon_greedy_explores", 1, visible="""
        # epsilon = 0.5, k = 4: the greedy action with 0.5 + 0.125, every other with 0.125.
        rng = np.random.default_rng(4)
        picks = np.array([epsilon_greedy_action(np.array([0.0, 1.0, -1.0, 0.5]), 0.5, rng) for _ in range(8000)])
        check_fraction(int(np.sum(picks == 1)), 8000, 0.625, "how often the greedy action is chosen")
        check_fraction(int(np.sum(picks == 0)), 8000, 0.125, "how often non-greedy action 0 is chosen")
    """),
    Test("epsilon_greedy_mask", 1, visible="""
        # Only actions 1 and 3 exist: the high values of 0 and 2 must be ignored, 1 and 3 tie.
        rng = np.random.default_rng(5)
        mask = np.array([0, 1, 0, 1], dtype=np.int8)
        picks = np.array([epsilon_greedy_action(np.array([5.0, 0.0, 5.0, 0.0]), 0.5, rng, mask)
                          for _ in range(4000)])
        assert set(picks.tolist()) <= {1, 3}, f"actions outside the mask were chosen: {sorted(set(picks.tolist()))}"
        check_fraction(int(np.sum(picks == 1)), 4000, 0.5, "how often action 1 of the two available is chosen")
    """),
    Markdown("""
        ## 5. Sarsa, Q-learning and Double Q-learning targets

        Sarsa bootstraps from the action it will take, $R + \\gamma Q(S', A')$; Q-learning from the
        greedy one, $R + \\gamma \\max_a Q(S', a)$; Double Q-learning lets one table choose and the
        other evaluate, $R + \\gamma Q_2(S', \\arg\\max_a Q_1(S', a))$. At a terminal $S'$ each target is $R$.
    """),
    Exercise(ref.sarsa_target),
    Test("sarsa_target_values", 1, visible="""
        check_close(sarsa_target(1.0, np.array([2.0, 5.0]), 0, 0.5, False), 2.0, "sarsa_target(1, [2, 5], A'=0, 0.5)")
        check_close(sarsa_target(1.0, np.array([2.0, 5.0]), 0, 0.5, True), 1.0, "sarsa_target into a terminal state")
    """, hidden="""
        for i in range(len($rewards)):
            check_close(sarsa_target($rewards[i], $next_q[i], int($next_actions[i]), 0.9, bool($terminated[i])),
                        $sarsa[i], f"sarsa_target, case {i}")
    """, expected=_target_cases),
    Exercise(ref.q_learning_target),
    Test("q_learning_target_values", 1, visible="""
        check_close(q_learning_target(1.0, np.array([2.0, 5.0]), 0.5, False), 3.5, "q_learning_target(1, [2, 5], 0.5)")
        check_close(q_learning_target(1.0, np.array([2.0, 5.0]), 0.5, True), 1.0, "q_learning_target into a terminal state")
    """, hidden="""
        check_close(q_learning_target($rewards, $next_q, 0.9, $terminated), $q_learning,
                    "q_learning_target on a batch of 12 transitions")
    """, expected=_target_cases),
    Exercise(ref.double_q_target),
    Test("double_q_target_values", 1, visible="""
        # Q_1 picks action 1, Q_2 values it at -1: 1 + 0.5 * (-1) = 0.5.
        check_close(double_q_target(1.0, np.array([2.0, 5.0]), np.array([4.0, -1.0]), 0.5, False), 0.5,
                    "double_q_target(1, Q_1=[2, 5], Q_2=[4, -1], 0.5)")
        check_close(double_q_target(1.0, np.array([2.0, 5.0]), np.array([4.0, -1.0]), 0.5, True), 1.0,
                    "double_q_target into a terminal state")
    """, hidden="""
        check_close(double_q_target($rewards, $next_q, $other_q, 0.9, $terminated), $double,
                    "double_q_target on a batch of 12 transitions")
    """, expected=_target_cases),
    Markdown("""
        ## 6. The learners

        Each learner starts with $Q = 0$, acts epsilon-greedily (using `info.get("action_mask")`
        when the environment gives one) and returns a `ControlRun`:
    """),
    Given((ref.ControlRun, ref.greedy_path), "given_control"),
    Exercise(ref.sarsa),
    Test("sarsa_cliff", 2, visible="""
        # Cliff walking (Sutton & Barto Example 6.6), alpha = 0.5, epsilon = 0.1: Sarsa learns the
        # safe path, and its online return settles near -25 (book); over episodes 100..500 of
        # three runs we accept an average above -40 (Q-learning's is near -50).
        env = gym.make("CliffWalking-v1")
        rng = np.random.default_rng(6)
        plateau = np.mean([sarsa(env, 500, 0.5, 0.1, 1.0, rng).returns[100:].mean() for _ in range(3)])
        check_between(plateau, -40.0, -13.0, "Sarsa's average return per episode over episodes 100..500")
    """),
    Exercise(ref.q_learning),
    Test("q_learning_cliff", 2, visible="""
        # Q-learning learns the optimal edge path (return -13) but, exploring beside the cliff,
        # falls often: its online return settles near -50 (book Example 6.6).
        env = gym.make("CliffWalking-v1")
        run = q_learning(env, 500, 0.5, 0.1, 1.0, np.random.default_rng(7))
        _, total = greedy_path(env, run.q)
        check_close(total, -13.0, "the return of Q-learning's greedy path")
        check_between(run.returns[100:].mean(), -60.0, -40.0, "Q-learning's average return over episodes 100..500")
    """),
    Test("q_learning_max_bias", 1, visible="""
        # Maximization bias (Example 6.7): over its first 100 episodes Q-learning goes left from A
        # far more often than the 5% that epsilon-greedy forces.
        env = gym.make("rlcourse/MaxBias-v0")
        rng = np.random.default_rng(8)
        rate = np.mean([q_learning(env, 100, 0.1, 0.1, 1.0, rng, seed=run).first_actions == 0
                        for run in range($runs)])
        check_between(rate, $q_rate - $q_tolerance, $q_rate + $q_tolerance,
                      "Q-learning's fraction of left actions from A over episodes 1..100")
    """, expected=lambda: {"runs": MAX_BIAS_RUNS, **_max_bias_rates()}),
    Exercise(ref.double_q_learning),
    Test("double_q_one_table_per_step", 1, visible="""
        # B's actions all end the episode, so a table updated at every step would copy the other
        # exactly. Updating one table per step leaves Q_1(B, .) and Q_2(B, .) different.
        env = gym.make("rlcourse/MaxBias-v0")
        run = double_q_learning(env, 100, 0.1, 0.1, 1.0, np.random.default_rng(9), seed=9)
        q1, q2 = (np.asarray(table, dtype=float) for table in run.tables)
        assert not np.allclose(q1[1], q2[1]), "Q_1 and Q_2 of state B are equal: was only one table updated per step?"
        check_close(run.q, (q1 + q2) / 2, "run.q, the average of the two tables")
    """),
    Test("double_q_max_bias", 2, visible="""
        # Double Q-learning is essentially unaffected by maximization bias (Figure 6.5): after 100
        # episodes it goes left about as rarely as epsilon-greedy allows (5%).
        env = gym.make("rlcourse/MaxBias-v0")
        rng = np.random.default_rng(10)
        rate = np.mean([double_q_learning(env, 300, 0.1, 0.1, 1.0, rng, seed=run).first_actions[100:] == 0
                        for run in range($runs)])
        check_between(rate, $double_rate - $double_tolerance, $double_rate + $double_tolerance,
                      "Double Q-learning's fraction of left actions over episodes 101..300")
    """, expected=lambda: {"runs": MAX_BIAS_RUNS, **_max_bias_rates()}),
    Markdown("""
        ## 7. GLIE Monte Carlo control

        Every-visit MC estimates of $Q$ from episodes of an epsilon-greedy policy whose $\\epsilon = 1/k$
        shrinks with the episode number $k$: greedy in the limit with infinite exploration.
    """),
    Exercise(ref.mc_control_update),
    Test("mc_control_update_values", 2, visible="""
        # Episode (s=0, a=1, r=1), (s=0, a=1, r=2), end, gamma = 0.5: G_0 = 2, G_1 = 2, Q(0, 1) = 2.
        q, counts = np.zeros((2, 2)), np.zeros((2, 2), dtype=np.int64)
        mc_control_update(q, counts, Episode(observations=[0, 0, 1], actions=[1, 1], rewards=[1.0, 2.0]), 0.5)
        check_close(q, [[0, 2.0], [0, 0]], "Q after one episode")
        check_equal(counts, [[0, 2], [0, 0]], "N after one episode (every visit counts)")
    """, hidden="""
        q, counts = np.zeros((48, 4)), np.zeros((48, 4), dtype=np.int64)
        episode = Episode(observations=$observations, actions=$actions, rewards=$rewards)
        mc_control_update(q, counts, episode, 0.9)
        check_close(q, $q, "Q after a random episode of cliff walking, gamma = 0.9")
        check_equal(counts, $counts, "N after that episode")
    """, expected=_mc_control_cases),
    Exercise(ref.glie_mc_control),
    Test("glie_mc_control_random_walk", 2, visible="""
        # On the random walk with gamma = 0.9 the best action is always right (1), worth
        # q*(s, right) = 0.9 ** (5 - s). After 400 GLIE episodes from C (state 3), Q(s, right)
        # must be close in states 3, 4 and 5, which a greedy-in-the-limit policy keeps visiting.
        env = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=10_000, message="an episode never ended")
        run = glie_mc_control(env, 400, 0.9, np.random.default_rng(11))
        q = np.asarray(run.q, dtype=float)
        check_equal(q[3:6].argmax(axis=1), [1, 1, 1], "the greedy action in states 3, 4, 5")
        check_close(q[3:6, 1], [0.81, 0.9, 1.0], "Q(s, right) for s = 3, 4, 5", atol=0.05, rtol=0)
    """),
])
