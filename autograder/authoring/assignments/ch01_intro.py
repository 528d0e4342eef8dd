"""Chapter 1 exercises: the agent-environment loop, discounted returns, a Monte Carlo value."""
import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import intro


def _seeded_episode():
    env = gym.make("FrozenLake-v1", is_slippery=True)
    episode = intro.run_episode(env, lambda observation, rng: 2, np.random.default_rng(0), seed=7)
    return {"observations": [int(s) for s in episode.observations], "rewards": episode.rewards}


def _scripted_episodes():
    """An always-left random-walk episode, and a back-and-forth one cut at 6 steps."""
    left = intro.run_episode(gym.make("rlcourse/RandomWalk-v0"), lambda observation, rng: 0,
                             np.random.default_rng(1), seed=1)
    cut = intro.run_episode(gym.make("rlcourse/RandomWalk-v0", max_episode_steps=6),
                            lambda observation, rng: 1 if observation == 3 else 0,
                            np.random.default_rng(1), seed=1)
    return {"left_observations": [int(s) for s in left.observations], "left_actions": left.actions,
            "left_rewards": left.rewards, "cut_observations": [int(s) for s in cut.observations],
            "cut_rewards": cut.rewards}


def _small_returns():
    return {"integer_returns": intro.discounted_returns([2, 0, 1, 3], 0.5)}


def _returns_cases():
    rewards = np.random.default_rng(1).normal(size=50).round(3)
    return {"rewards": rewards,
            "returns_09": intro.discounted_returns(rewards, 0.9),
            "returns_1": intro.discounted_returns(rewards, 1.0)}


def _mc_discounted():
    env = gym.make("rlcourse/RandomWalk-v0")
    true_value = float(env.unwrapped.true_values(0.9)[env.unwrapped.start_state])
    # The spread of G_0, from a long reference run, sizes the tolerance of a 2000-episode estimate.
    n_long = 20_000
    _, standard_error = intro.mc_value_estimate(env, intro.uniform_random_policy(2), 0.9, n_long,
                                                np.random.default_rng(2), seed=2)
    spread = float(standard_error * np.sqrt(n_long))
    return {"true_value": true_value, "tolerance": 5 * spread / np.sqrt(2000)}


def _walk_errors():
    """Standard errors of mc_value_estimate on the random walk, gamma 1, rng = default_rng(4)."""
    env = gym.make("rlcourse/RandomWalk-v0")
    return {"walk_errors": [float(intro.mc_value_estimate(env, intro.uniform_random_policy(2), 1.0, n,
                                                          np.random.default_rng(4), seed=5)[1])
                            for n in (60, 2, 3)]}


ASSIGNMENT = Assignment("ch01_intro", [
    introduction("Chapter 1 exercises: interaction, returns and values", """
        Use only the random generator `rng` that you are given, never `np.random.seed` or numpy's
        global random functions: the same seed must give the same numbers.
    """),
    Code("""
        from dataclasses import dataclass, field

        import numpy as np
        import gymnasium as gym

        import rlcourse  # registers the course environments, e.g. "rlcourse/RandomWalk-v0"
        from rlcourse.checks import StepBudget, check_between, check_close, check_equal
    """, "setup"),
    Markdown("""
        ## 1. The agent-environment loop

        At each step $t$ the agent sees $S_t$, picks $A_t$, and the environment answers with
        $R_{t+1}$ and $S_{t+1}$. In gymnasium, `env.reset(seed=...)` returns `(observation, info)`
        and `env.step(action)` returns `(observation, reward, terminated, truncated, info)`.
        An episode ends when `terminated` (a terminal state was reached) **or** `truncated` (it
        was cut short, for example by a time limit) is true.

        A policy here is a function `policy(observation, rng) -> action`. The container for
        the episode is given:
    """),
    Given((intro.Episode,), "given_episode"),
    Markdown("""
        Write `run_episode`: reset the environment once with the given seed, then let the policy
        act until the episode ends, recording $S_0, \\dots, S_T$, $A_0, \\dots, A_{T-1}$ and
        $R_1, \\dots, R_T$ (as floats), and whether the episode was truncated.
    """),
    Exercise(intro.run_episode),
    Test("run_episode_terminates", 1, visible="""
        # The random walk starts in state 3; always moving right ends at state 6 with reward +1.
        env = gym.make("rlcourse/RandomWalk-v0")
        episode = run_episode(env, lambda observation, rng: 1, np.random.default_rng(0), seed=0)
        check_equal(episode.observations, [3, 4, 5, 6], "observations of an always-right episode")
        check_equal(episode.actions, [1, 1, 1], "actions of an always-right episode")
        check_close(episode.rewards, [0.0, 0.0, 1.0], "rewards of an always-right episode")
        assert episode.truncated is False, "an episode that reached a terminal state is not truncated"
    """, hidden="""
        episode = run_episode(env, lambda observation, rng: 0, np.random.default_rng(1), seed=1)
        check_equal(episode.observations, $left_observations, "observations of an always-left episode")
        check_equal(episode.actions, $left_actions, "actions of an always-left episode")
        check_close(episode.rewards, $left_rewards, "rewards of an always-left episode")
        check_equal(episode.truncated, 0, "truncated, for an episode that reached a terminal state")
        # The time limit falls on the very step that reaches the terminal state: step() returns
        # terminated and truncated both true, and the episode ended because it terminated.
        edge = run_episode(gym.make("rlcourse/RandomWalk-v0", max_episode_steps=3), lambda observation, rng: 0,
                           np.random.default_rng(1), seed=1)
        check_equal(edge.truncated, 0, "truncated, for an episode that reached a terminal state on the "
                    "last step its time limit allowed")
    """, expected=_scripted_episodes),
    Test("run_episode_truncates", 1, visible="""
        # Stepping right then left forever never terminates: a 4-step time limit must end it.
        env = StepBudget(gym.make("rlcourse/RandomWalk-v0", max_episode_steps=4), limit=4,
                         message="run_episode kept stepping after step() returned truncated=True")
        back_and_forth = lambda observation, rng: 1 if observation == 3 else 0
        episode = run_episode(env, back_and_forth, np.random.default_rng(0), seed=0)
        check_equal(episode.observations, [3, 4, 3, 4, 3], "observations of a time-limited episode")
        check_close(episode.rewards, [0.0, 0.0, 0.0, 0.0], "rewards of a time-limited episode")
        assert episode.truncated is True, "an episode cut off by the time limit is truncated"
    """, hidden="""
        env = StepBudget(gym.make("rlcourse/RandomWalk-v0", max_episode_steps=6), limit=6,
                         message="run_episode kept stepping after step() returned truncated=True")
        episode = run_episode(env, back_and_forth, np.random.default_rng(1), seed=1)
        check_equal(episode.observations, $cut_observations, "observations of an episode cut at 6 steps")
        check_close(episode.rewards, $cut_rewards, "rewards of an episode cut at 6 steps")
        check_equal(episode.truncated, 1, "truncated, for an episode cut off by the time limit")
    """, expected=_scripted_episodes),
    Test("run_episode_seeded", 1, visible="""
        # reset(seed=...) must be called with the seed, exactly once.
        env = StepBudget(gym.make("FrozenLake-v1", is_slippery=True), limit=100,
                         message="run_episode did not stop at the end of the episode")
        episode = run_episode(env, lambda observation, rng: 2, np.random.default_rng(0), seed=7)
        assert env.reset_seeds == [7], f"expected one reset with seed=7, got resets {env.reset_seeds}"
        assert len(episode.observations) == len(episode.rewards) + 1 == len(episode.actions) + 1, (
            "an episode of T steps has T + 1 observations, T actions and T rewards")
    """, hidden="""
        check_equal(episode.observations, $observations, "observations on slippery FrozenLake, seed 7")
        check_close(episode.rewards, $rewards, "rewards on slippery FrozenLake, seed 7")
    """, expected=_seeded_episode),
    Markdown("""
        ## 2. Discounted returns

        The return from step $t$ is $G_t = R_{t+1} + \\gamma R_{t+2} + \\gamma^2 R_{t+3} + \\dots
        = R_{t+1} + \\gamma G_{t+1}$, with $G_T = 0$ at the end of the episode. Computing every
        $G_t$ by that recursion, from the last step backwards, takes one pass.
        `rewards[t]` holds $R_{t+1}$.
    """),
    Exercise(intro.discounted_returns),
    Test("discounted_returns_small", 1, visible="""
        # G_2 = 3, G_1 = 2 + 0.5 * 3 = 3.5, G_0 = 1 + 0.5 * 3.5 = 2.75 (integer rewards, float returns)
        check_close(discounted_returns([1, 2, 3], 0.5), [2.75, 3.5, 3.0],
                    "discounted_returns([1, 2, 3], gamma=0.5)")
        check_close(discounted_returns([1.0, 2.0, 3.0], 0.0), [1.0, 2.0, 3.0],
                    "discounted_returns([1, 2, 3], gamma=0)")
    """, hidden="""
        check_close(discounted_returns([2, 0, 1, 3], 0.5), $integer_returns,
                    "discounted_returns of 4 integer rewards (python ints), gamma=0.5: the returns must be floats")
    """, expected=_small_returns),
    Test("discounted_returns_long", 2, visible="""
        check_close(discounted_returns([0.0, 0.0, 0.0, 1.0], 0.9), [0.729, 0.81, 0.9, 1.0],
                    "discounted_returns([0, 0, 0, 1], gamma=0.9)")
        check_close(discounted_returns([], 0.9), np.zeros(0), "discounted_returns([], gamma=0.9)")
    """, hidden="""
        check_close(discounted_returns($rewards, 0.9), $returns_09,
                    "discounted_returns of 50 random rewards, gamma=0.9")
        check_close(discounted_returns($rewards, 1.0), $returns_1,
                    "discounted_returns of 50 random rewards, gamma=1")
        check_close(discounted_returns([], 0.5), np.zeros(0), "discounted_returns([], gamma=0.5)")
    """, expected=_returns_cases),
    Markdown("""
        ## 3. A Monte Carlo estimate of a value

        $v_\\pi(s) = \\mathbb{E}_\\pi[G_t \\mid S_t = s]$: averaging the returns $G_0$ of many
        episodes that start in $s$ estimates it. Its standard error is the sample standard
        deviation of those returns (with `ddof=1`) divided by $\\sqrt{n}$. Seed only the first
        reset with `seed` (pass `seed=None` to later resets, so each episode continues the
        environment's random stream). The uniform random policy is given:
    """),
    Given((intro.uniform_random_policy,), "given_policy"),
    Exercise(intro.mc_value_estimate),
    Test("mc_value_estimates", 3, visible="""
        # Under the random policy the random walk's start state has value 1/2 (Sutton & Barto
        # Example 6.2). 2000 episodes give a standard error of sqrt(0.25 / 2000) = 0.011; we
        # allow 5 of them. With gamma = 0.9 the value drops below 1/2: returns are discounted.
        env = gym.make("rlcourse/RandomWalk-v0")
        estimate, _ = mc_value_estimate(env, uniform_random_policy(2), 1.0, 2000,
                                        np.random.default_rng(0), seed=0)
        check_between(estimate, 0.5 - 0.056, 0.5 + 0.056, "MC estimate of v(C), gamma=1, 2000 episodes")
        discounted, _ = mc_value_estimate(env, uniform_random_policy(2), 0.9, 2000,
                                          np.random.default_rng(1), seed=1)
        check_between(discounted, 0.0, 0.45, "MC estimate of v(C), gamma=0.9")
    """, hidden="""
        check_between(discounted, $true_value - $tolerance, $true_value + $tolerance,
                      "MC estimate of v(C), gamma=0.9, 2000 episodes, against the exact v(C)")
        # Only the first reset gets the seed: mc_value_estimate's resets, against the seeds that
        # your run_episode passes to reset for seed=5 and for seed=None.
        alone = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=1000, message="an episode never ended")
        run_episode(alone, uniform_random_policy(2), np.random.default_rng(4), seed=5)
        run_episode(alone, uniform_random_policy(2), np.random.default_rng(4), seed=None)
        first, later = alone.reset_seeds[:len(alone.reset_seeds) // 2], alone.reset_seeds[len(alone.reset_seeds) // 2:]
        walk = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=1000, message="an episode never ended")
        mc_value_estimate(walk, uniform_random_policy(2), 0.9, 4, np.random.default_rng(4), seed=5)
        check_equal(int(walk.reset_seeds == first + 3 * later), 1,
                    "whether mc_value_estimate(env, pi, 0.9, 4 episodes, rng, seed=5) resets with seed=5 "
                    "once, first, and with seed=None after that (1 = yes)")
    """, expected=_mc_discounted),
    Test("mc_standard_error", 1, visible="""
        # With gamma = 1 every return is 0 or 1, half of each: standard deviation 1/2, so the
        # standard error of 2000 episodes is 0.5 / sqrt(2000) = 0.0112.
        env = gym.make("rlcourse/RandomWalk-v0")
        _, standard_error = mc_value_estimate(env, uniform_random_policy(2), 1.0, 2000,
                                              np.random.default_rng(2), seed=2)
        check_between(standard_error, 0.009, 0.013, "standard error of the MC estimate, 2000 episodes")
    """, hidden="""
        _, standard_error = mc_value_estimate(env, uniform_random_policy(2), 1.0, 500,
                                              np.random.default_rng(3), seed=3)
        check_between(standard_error, 0.018, 0.027, "standard error of the MC estimate, 500 episodes")
        # Exactly, on small cases: the random walk is deterministic and the random policy draws
        # one number per step from rng, so the returns, and their sample standard deviation
        # (ddof=1) over sqrt(n), are fixed by the rng's seed.
        errors = [mc_value_estimate(env, uniform_random_policy(2), 1.0, n, np.random.default_rng(4), seed=5)[1]
                  for n in (60, 2, 3)]
        check_close(errors, $walk_errors, "standard errors of MC estimates of 60, 2 and 3 random-walk "
                    "episodes (gamma 1), the policy drawing from rng = default_rng(4)")
    """, expected=_walk_errors),
])
