"""Chapter 4 exercises: Monte Carlo and TD prediction, eps-greedy, Sarsa, Q-learning, Double Q."""
import textwrap
from functools import lru_cache

import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import intro, mc_td, td_control as ref

RANDOM_WALK_INIT = [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]
# Runs of the visible maximization-bias tests: 5 standard errors of the mean over that many runs
# (per-run spread of the left rate: about 0.20 for Q-learning's first 100 episodes, 0.08 for
# Double Q-learning's episodes 101..300) leave the planted bugs outside: Q-learning recording
# the last action (0.08), Double Q-learning updating both tables (0.19) or only Q_1 (0.50).
MAX_BIAS_RUNS = {"q": 40, "double": 50}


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


def _td0_cases(terminated):
    """Ten random TD(0) updates (S' != S, so that a terminal S' shows in the table)."""
    rng = np.random.default_rng(12 if terminated else 17)
    values = rng.normal(size=(10, 6))
    states = rng.integers(6, size=10)
    next_states = (states + rng.integers(1, 6, size=10)) % 6
    rewards = rng.normal(size=10).round(2)
    deltas, updated = [], []
    for v, s, r, s2 in zip(values, states, rewards, next_states):
        v = v.copy()
        deltas.append(mc_td.td0_update(v, int(s), float(r), int(s2), terminated, 0.3, 0.9))
        updated.append(v)
    return {"step_values": values, "step_states": [int(s) for s in states],
            "step_next_states": [int(s) for s in next_states], "step_rewards": [float(r) for r in rewards],
            "step_deltas": np.array(deltas, dtype=float), "step_updated": np.array(updated)}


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
    """Mean left rate and its tolerance (5 standard errors over MAX_BIAS_RUNS[name] runs)."""
    env = gym.make("rlcourse/MaxBias-v0")
    out = {}
    for name, learner, episodes, window in (("q", ref.q_learning, 100, slice(0, 100)),
                                            ("double", ref.double_q_learning, 300, slice(100, 300))):
        rates = np.array([(learner(env, episodes, 0.1, 0.1, 1.0, np.random.default_rng(300 + s), seed=s)
                           .first_actions[window] == 0).mean() for s in range(400)])
        out[f"{name}_rate"] = float(rates.mean())
        out[f"{name}_tolerance"] = float(5 * rates.std(ddof=1) / np.sqrt(MAX_BIAS_RUNS[name]))
    return out


def _final_values(learner, n=None):
    """True values and a tolerance for V after 2000 episodes of the random policy, alpha = 0.005:
    5 standard deviations of V over 12 reference runs (the largest over the states)."""
    env = gym.make("rlcourse/RandomWalk-v0")
    finals = []
    for seed in range(12):
        args = (env, intro.uniform_random_policy(2), RANDOM_WALK_INIT) + (() if n is None else (n,))
        finals.append(learner(*args, 2000, 0.005, 1.0, np.random.default_rng(400 + seed))[-1])
    spread = float(np.std(finals, axis=0, ddof=1).max())
    return {"all_true_values": env.unwrapped.true_values(), "final_tolerance": 5 * spread}


def _policy_calls(learner, n=None):
    """How many times the learner calls the policy in 50 episodes with rng = default_rng(23):
    the draws from rng decide the walk, so every correct learner makes that many calls."""
    env = gym.make("rlcourse/RandomWalk-v0")
    calls = []
    policy = lambda state, rng: calls.append(state) or int(rng.integers(2))  # noqa: E731
    args = (env, policy, RANDOM_WALK_INIT) + (() if n is None else (n,))
    learner(*args, 50, 0.1, 1.0, np.random.default_rng(23))
    return {"given_rng": np.ones(len(calls), dtype=np.int64)}


TIE_Q = [2.0, -1.0, 2.0, 2.0, 0.5]  # actions 0, 2 and 3 tie
EXPLORE_Q = [0.3, -0.2, 1.5, 0.0]  # action 2 is greedy
MASK_Q, MASK = [9.0, 1.0, 9.0, 1.0, 1.0], [0, 1, 0, 1, 1]  # the available 1, 3 and 4 tie


def _epsilon_greedy_probabilities(q_values, epsilon, action_mask=None):
    """P(a) of an epsilon-greedy choice as ``epsilon_greedy_action`` defines it: epsilon / k for
    each of the k available actions, plus (1 - epsilon) / g for each of the g greedy ones."""
    q_values = np.asarray(q_values, dtype=float)
    available = np.ones(len(q_values), bool) if action_mask is None else np.asarray(action_mask) != 0
    greedy = available & (q_values == q_values[available].max())
    return epsilon * available / available.sum() + (1 - epsilon) * greedy / greedy.sum()


def _epsilon_greedy_cases():
    ties = _epsilon_greedy_probabilities(TIE_Q, 0.0)
    explores = _epsilon_greedy_probabilities(EXPLORE_Q, 0.8)
    mask = _epsilon_greedy_probabilities(MASK_Q, 0.6, MASK)
    one_choice = _epsilon_greedy_probabilities([-1.0, 1.0], 0.25)  # once action 1 is known to be better
    return {"tie_q": TIE_Q, "explore_q": EXPLORE_Q, "mask_q": MASK_Q, "mask": MASK,
            **{f"tie_p{a}": float(p) for a, p in enumerate(ties)},
            **{f"explore_p{a}": float(p) for a, p in enumerate(explores)},
            **{f"mask_p{a}": float(p) for a, p in enumerate(mask)},
            "one_choice_p1": float(one_choice[1])}


@lru_cache(maxsize=1)
def _cliff_values():
    """Bounds for Sarsa's Q(start, up) after 300 cliff-walking episodes, from 40 reference runs.

    Q-learning learns the optimal path's -13 there (Example 6.6); Sarsa, valuing the exploring
    policy it follows, ends far below. The upper bound lies halfway between the highest reference
    value and -13; the lower one, twice the reference range below its lowest value (the lower tail
    is long: now and then a run has just fallen).
    """
    env = gym.make("CliffWalking-v1")
    q_start = np.array([ref.sarsa(env, 300, 0.5, 0.1, 1.0, np.random.default_rng(600 + s)).q[36, 0]
                        for s in range(40)])
    low, high = float(q_start.min()), float(q_start.max())
    return {"sarsa_low": low - 2 * (high - low), "sarsa_high": (high - 13.0) / 2}


def _early_left_rate(learner, n_runs, n_episodes):
    """Mean left rate from A over the first ``n_episodes`` episodes, and the z that makes
    ``check_share``'s binomial tolerance over n_runs * n_episodes picks equal 5 standard errors
    of the mean over ``n_runs`` runs (picks within a run are correlated, so runs are the unit)."""
    env = gym.make("rlcourse/MaxBias-v0")
    rates = np.array([(learner(env, n_episodes, 0.1, 0.1, 1.0, np.random.default_rng(800 + s), seed=s)
                       .first_actions == 0).mean() for s in range(400)])
    p = float(rates.mean())
    tolerance = 5 * rates.std(ddof=1) / np.sqrt(n_runs)
    return p, float(tolerance / np.sqrt(p * (1 - p) / (n_runs * n_episodes)))


@lru_cache(maxsize=1)
def _hidden_max_bias():
    q_rate, q_z = _early_left_rate(ref.q_learning, 20, 100)
    double_rate, double_z = _early_left_rate(ref.double_q_learning, 40, 50)
    return {"early_q_rate": q_rate, "early_q_z": q_z,
            "early_double_rate": double_rate, "early_double_z": double_z}


def _one_step_double_q():
    """run.q after one Double Q step of reward 2, alpha 0.5, in 200 runs: whichever table
    learned (1 = 0.5 * 2), their average is 0.5."""
    env = _env_from_source(ONE_STEP_ENV)
    runs = [ref.double_q_learning(env, 1, 0.5, 0.1, 1.0, np.random.default_rng(40 + i)) for i in range(200)]
    return {"one_step_q": np.array([run.q for run in runs])}


def _two_steps_first_actions():
    run = ref.q_learning(_env_from_source(TWO_STEPS_ENV), 50, 0.5, 0.1, 1.0, np.random.default_rng(29))
    return {"two_steps_first_actions": run.first_actions}


def _glie_cases():
    """q*(s, right) = 0.9 ** (5 - s) on the random walk with gamma 0.9 (reward 1 at the right end)."""
    return {"q_star_right": np.tile(0.9 ** (5 - np.arange(3, 6)), (10, 1))}


# Scripted environments of the hidden tests (defined in each test cell that uses one, so that
# a failing cell cannot take a later one down with it).
ONE_CHOICE_ENV = '''
class _OneChoice(gym.Env):
    """One decision, then the end: action 1 pays +1, action 0 pays -1."""
    observation_space, action_space = gym.spaces.Discrete(2), gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 1, 1.0 if action == 1 else -1.0, True, False, {}
'''

ONE_STEP_ENV = '''
class _OneStep(gym.Env):
    """One step with the only action, reward 2, then the end."""
    observation_space, action_space = gym.spaces.Discrete(2), gym.spaces.Discrete(1)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 1, 2.0, True, False, {}
'''

TWO_STEPS_ENV = '''
class _TwoSteps(gym.Env):
    """State 0 offers only action 0 (info["action_mask"]) and leads to state 1, which offers
    both actions and ends the episode: there action 1 pays +1, action 0 pays -1."""
    observation_space, action_space = gym.spaces.Discrete(3), gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.state = 0
        return 0, {"action_mask": np.array([1, 0], dtype=np.int8)}

    def step(self, action):
        if self.state == 0:
            self.state = 1
            return 1, 0.0, False, False, {"action_mask": np.array([1, 1], dtype=np.int8)}
        self.state = 2
        return 2, 1.0 if action == 1 else -1.0, True, False, {"action_mask": np.array([1, 1], dtype=np.int8)}
'''


def _env_from_source(env_source: str):
    """An instance of the environment that ``env_source`` defines."""
    namespace = {"gym": gym, "np": np}
    exec(textwrap.dedent(env_source), namespace)  # our own source, as the test cell runs it
    return next(v for v in namespace.values() if isinstance(v, type))()


def _with_env(env_source: str, test_source: str) -> str:
    """A hidden test that first defines a scripted environment."""
    return textwrap.dedent(env_source).strip() + "\n\n\n" + textwrap.dedent(test_source).strip()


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
        deltas, tables = [], []
        for v, s, r, s2 in zip($step_values, $step_states, $step_rewards, $step_next_states):
            values = np.array(v)
            deltas.append(td0_update(values, s, r, s2, False, 0.3, 0.9))
            tables.append(values)
        check_close(deltas, $step_deltas,
                    "TD errors of td0_update(V, S, R, S', False, 0.3, 0.9) on random transitions")
        check_close(tables, $step_updated, "V after each of those updates")
    """, expected=lambda: _td0_cases(False)),
    Test("td0_update_terminal", 1, visible="""
        # S' = 3 is terminal: the target is R alone, although the table holds 0.9 there.
        values = np.array([0.0, 0.5, 0.2, 0.9])
        delta = td0_update(values, 2, 1.0, 3, True, 0.5, 0.9)
        check_close(delta, 0.8, "the TD error into a terminal state (1.0 - 0.2)")
        check_close(values, [0.0, 0.5, 0.6, 0.9], "V after an update into a terminal state")
    """, hidden="""
        deltas, tables = [], []
        for v, s, r, s2 in zip($step_values, $step_states, $step_rewards, $step_next_states):
            values = np.array(v)
            deltas.append(td0_update(values, s, r, s2, True, 0.3, 0.9))
            tables.append(values)
        check_close(deltas, $step_deltas,
                    "TD errors of td0_update(V, S, R, S', True, 0.3, 0.9) into terminal states S'")
        check_close(tables, $step_updated, "V after each of those updates")
    """, expected=lambda: _td0_cases(True)),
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
    """, hidden="""
        # Every call of the policy must get the generator handed to td0_prediction.
        rng = np.random.default_rng(23)
        given = []

        def policy(state, generator):
            given.append(generator is rng)
            return int(generator.integers(2))

        td0_prediction(env, policy, [0, .5, .5, .5, .5, .5, 0], 50, 0.1, 1.0, rng)
        check_equal(given, $given_rng, "whether each call policy(state, rng) in td0_prediction over 50 episodes "
                    "got the rng given to td0_prediction (True = 1)")
        # With a smaller step size, V after the last of 2000 episodes is itself close to the truth.
        history = td0_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 2000,
                                 0.005, 1.0, np.random.default_rng(24))
        check_close(history[-1], $all_true_values, "TD(0) values after 2000 episodes with alpha = 0.005",
                    atol=$final_tolerance, rtol=0)
    """, expected=lambda: {**_convergence(mc_td.td0_prediction), **_final_values(mc_td.td0_prediction),
                           **_policy_calls(mc_td.td0_prediction)}),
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
        check_close([n_step_return(rewards, bootstrap, 0.8) for rewards, bootstrap in $cases], $returns,
                    "n_step_return(rewards, bootstrap, 0.8) for 0 to 5 random rewards")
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
    """, hidden="""
        # Every call of the policy must get the generator handed to n_step_td_prediction.
        rng = np.random.default_rng(23)
        given = []

        def policy(state, generator):
            given.append(generator is rng)
            return int(generator.integers(2))

        n_step_td_prediction(env, policy, [0, .5, .5, .5, .5, .5, 0], 4, 50, 0.1, 1.0, rng)
        check_equal(given, $given_rng, "whether each call policy(state, rng) in 4-step TD over 50 episodes "
                    "got the rng given to n_step_td_prediction (True = 1)")
        # 4-step TD with a smaller step size: V after the last of 2000 episodes is close to the
        # truth, in the states next to the ends too (updated after each episode has ended).
        history = n_step_td_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 4,
                                       2000, 0.005, 1.0, np.random.default_rng(25))
        check_close(history[-1], $all_true_values, "4-step TD values after 2000 episodes with alpha = 0.005",
                    atol=$final_tolerance, rtol=0)
    """, expected=lambda: {**_convergence(mc_td.n_step_td_prediction, 3),
                           **_final_values(mc_td.n_step_td_prediction, 4),
                           **_policy_calls(mc_td.n_step_td_prediction, 4)}),
    Markdown("""
        ## 4. epsilon-greedy action selection from Q

        With probability $\\epsilon$ pick one of the $k$ actions uniformly, otherwise a greedy one,
        breaking ties between greedy actions uniformly at random. When an `action_mask` is given,
        only the actions it marks exist.

        The probabilities are those of chapter 2's `epsilon_greedy` (the random pick may be a
        greedy action too: a greedy action is taken with probability $(1 - \\epsilon)/g + \\epsilon/k$
        when $g$ actions tie), but the function differs, for two reasons. A bandit testbed runs
        thousands of independent bandits at once, so chapter 2 chose arms for a whole batch of
        runs in one array operation; a learner here acts in one environment, one state at a
        time, so this one returns a single `int`. And environments may offer different actions
        in different states: an **action mask** (here `info["action_mask"]`, an array with a
        nonzero entry for each action that is allowed in the current state) says which exist.
        A masked-out action is never picked, neither when exploring nor when greedy, however
        high its value, and $k$ and $g$ count allowed actions only.
    """),
    Exercise(ref.epsilon_greedy_action),
    Test("epsilon_greedy_ties", 1, visible="""
        # epsilon = 0 and actions 1 and 2 tie: each must be picked about half the time.
        rng = np.random.default_rng(3)
        picks = np.array([epsilon_greedy_action(np.array([1.0, 3.0, 3.0, 0.0]), 0.0, rng) for _ in range(4000)])
        check_fraction(int(np.sum(picks == 1)), 4000, 0.5, "how often tied greedy action 1 is chosen")
        check_fraction(int(np.sum(picks == 2)), 4000, 0.5, "how often tied greedy action 2 is chosen")
    """, hidden="""
        # epsilon = 0 and actions 0, 2 and 3 of five tie: a third each, never 1 or 4.
        rng = np.random.default_rng(23)
        picks = [epsilon_greedy_action(np.array($tie_q), 0.0, rng) for _ in range(6000)]
        check_share(picks, 0, $tie_p0, "how often action 0 is chosen, tied with 2 and 3 for the best, epsilon = 0")
        check_share(picks, 2, $tie_p2, "how often action 2 is chosen, tied with 0 and 3 for the best, epsilon = 0")
        check_share(picks, 3, $tie_p3, "how often action 3 is chosen, tied with 0 and 2 for the best, epsilon = 0")
        check_share(picks, 4, $tie_p4, "how often non-greedy action 4 is chosen with epsilon = 0")
    """, expected=_epsilon_greedy_cases),
    Test("epsilon_greedy_explores", 1, visible="""
        # epsilon = 0.5, k = 4: the greedy action with 0.5 + 0.125, every other with 0.125.
        rng = np.random.default_rng(4)
        picks = np.array([epsilon_greedy_action(np.array([0.0, 1.0, -1.0, 0.5]), 0.5, rng) for _ in range(8000)])
        check_fraction(int(np.sum(picks == 1)), 8000, 0.625, "how often the greedy action is chosen")
        check_fraction(int(np.sum(picks == 0)), 8000, 0.125, "how often non-greedy action 0 is chosen")
    """, hidden="""
        # epsilon = 0.8, k = 4: the greedy action 2 with 0.2 + 0.8 / 4, every other with 0.8 / 4.
        rng = np.random.default_rng(24)
        picks = [epsilon_greedy_action(np.array($explore_q), 0.8, rng) for _ in range(6000)]
        check_share(picks, 2, $explore_p2, "how often the greedy action 2 of 4 is chosen with epsilon = 0.8")
        check_share(picks, 0, $explore_p0, "how often non-greedy action 0 of 4 is chosen with epsilon = 0.8")
        check_share(picks, 1, $explore_p1, "how often non-greedy action 1 of 4 is chosen with epsilon = 0.8")
        check_share(picks, 3, $explore_p3, "how often non-greedy action 3 of 4 is chosen with epsilon = 0.8")
    """, expected=_epsilon_greedy_cases),
    Test("epsilon_greedy_mask", 1, visible="""
        # Only actions 1 and 3 exist: the high values of 0 and 2 must be ignored, 1 and 3 tie.
        rng = np.random.default_rng(5)
        mask = np.array([0, 1, 0, 1], dtype=np.int8)
        picks = np.array([epsilon_greedy_action(np.array([5.0, 0.0, 5.0, 0.0]), 0.5, rng, mask)
                          for _ in range(4000)])
        assert set(picks.tolist()) <= {1, 3}, f"actions outside the mask were chosen: {sorted(set(picks.tolist()))}"
        check_fraction(int(np.sum(picks == 1)), 4000, 0.5, "how often action 1 of the two available is chosen")
    """, hidden="""
        # Only actions 1, 3 and 4 exist and they tie: a third each whether exploring or not
        # (epsilon = 0.6), never 0 or 2 in spite of their high values.
        rng = np.random.default_rng(25)
        picks = [epsilon_greedy_action(np.array($mask_q), 0.6, rng, np.array($mask, dtype=np.int8))
                 for _ in range(6000)]
        check_share(picks, 0, $mask_p0, "how often action 0, outside the action mask, is chosen")
        check_share(picks, 2, $mask_p2, "how often action 2, outside the action mask, is chosen")
        check_share(picks, 1, $mask_p1, "how often action 1 is chosen, one of the tied actions the mask allows")
        check_share(picks, 3, $mask_p3, "how often action 3 is chosen, one of the tied actions the mask allows")
        check_share(picks, 4, $mask_p4, "how often action 4 is chosen, one of the tied actions the mask allows")
    """, expected=_epsilon_greedy_cases),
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
        check_close([sarsa_target(float(r), q, int(a), 0.9, bool(t))
                     for r, q, a, t in zip($rewards, $next_q, $next_actions, $terminated)], $sarsa,
                    "sarsa_target(R, Q(S', .), A', 0.9, terminated) on 12 random transitions")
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
    """, hidden="""
        # Sarsa values the exploring policy it follows: in the start state Q(start, up) ends far
        # below the -13 of the optimal edge path that Q-learning learns, because that policy
        # sometimes falls (bounds from 40 reference runs: their highest value was near -18).
        run = sarsa(env, 300, 0.5, 0.1, 1.0, np.random.default_rng(26))
        check_between(np.asarray(run.q, dtype=float)[36, 0], $sarsa_low, $sarsa_high,
                      "Sarsa's Q(start = 36, up) after 300 cliff-walking episodes (alpha 0.5, epsilon 0.1): "
                      "a target of R + gamma Q(S', A') with the A' it takes next")
    """, expected=_cliff_values),
    Exercise(ref.q_learning),
    Test("q_learning_cliff", 2, visible="""
        # Q-learning learns the optimal edge path (return -13) but, exploring beside the cliff,
        # falls often: its online return settles near -50 (book Example 6.6).
        env = gym.make("CliffWalking-v1")
        run = q_learning(env, 500, 0.5, 0.1, 1.0, np.random.default_rng(7))
        _, total = greedy_path(env, run.q)
        check_close(total, -13.0, "the return of Q-learning's greedy path")
        check_between(run.returns[100:].mean(), -60.0, -40.0, "Q-learning's average return over episodes 100..500")
    """, hidden=_with_env(ONE_CHOICE_ENV, """
        # Q-learning bootstraps from the greedy action, so Q(start, up) converges to -13, the
        # return of the optimal path (Example 6.6), although the behaviour keeps exploring.
        env = gym.make("CliffWalking-v1")
        run = q_learning(env, 300, 0.5, 0.1, 1.0, np.random.default_rng(27))
        check_close(np.asarray(run.q, dtype=float)[36, 0], -13.0,
                    "Q-learning's Q(start = 36, up) after 300 cliff-walking episodes (alpha 0.5, epsilon 0.1)",
                    atol=0.01, rtol=0)
        # One decision per episode, action 1 better: once it has been tried, epsilon-greedy with
        # epsilon = 0.25 picks it with probability 0.75 + 0.25 / 2 (the first episode barely counts).
        run = q_learning(_OneChoice(), 2000, 0.1, 0.25, 1.0, np.random.default_rng(28))
        check_share(run.first_actions, 1, $one_choice_p1,
                    "how often Q-learning with epsilon = 0.25 takes the better of two actions "
                    "in 2000 one-step episodes")
    """), expected=_epsilon_greedy_cases),
    Test("q_learning_max_bias", 1, visible="""
        # Maximization bias (Example 6.7): over its first 100 episodes Q-learning goes left from A
        # far more often than the 5% that epsilon-greedy forces.
        env = gym.make("rlcourse/MaxBias-v0")
        rng = np.random.default_rng(8)
        rate = np.mean([q_learning(env, 100, 0.1, 0.1, 1.0, rng, seed=run).first_actions == 0
                        for run in range($runs)])
        check_between(rate, $q_rate - $q_tolerance, $q_rate + $q_tolerance,
                      "Q-learning's fraction of left actions from A over episodes 1..100")
    """, hidden=_with_env(TWO_STEPS_ENV, """
        # first_actions[i] is A_0 of episode i: here always 0, the only action of the first state.
        run = q_learning(_TwoSteps(), 50, 0.5, 0.1, 1.0, np.random.default_rng(29))
        check_equal(run.first_actions, $two_steps_first_actions,
                    "first_actions of 50 episodes whose first state offers one action only (info['action_mask'])")
        # 20 more runs, episodes 1..100: the left rate near the reference's. The tolerance is 5
        # standard errors of a 20-run mean (runs, not single picks, are independent).
        rng = np.random.default_rng(30)
        picks = [q_learning(env, 100, 0.1, 0.1, 1.0, rng, seed=100 + run).first_actions for run in range(20)]
        check_share(picks, 0, $early_q_rate,
                    "Q-learning's fraction of left actions from A over episodes 1..100 of 20 runs", z=$early_q_z)
    """), expected=lambda: {"runs": MAX_BIAS_RUNS["q"], **_max_bias_rates(), **_hidden_max_bias(),
                           **_two_steps_first_actions()}),
    Exercise(ref.double_q_learning),
    Test("double_q_one_table_per_step", 1, visible="""
        # B's actions all end the episode, so a table updated at every step would copy the other
        # exactly. Updating one table per step leaves Q_1(B, .) and Q_2(B, .) different.
        env = gym.make("rlcourse/MaxBias-v0")
        run = double_q_learning(env, 100, 0.1, 0.1, 1.0, np.random.default_rng(9), seed=9)
        q1, q2 = (np.asarray(table, dtype=float) for table in run.tables)
        differs = np.abs(q1[1] - q2[1]) > 1e-8 + 1e-5 * np.abs(q2[1])  # not np.allclose(q1[1], q2[1])
        assert differs.any(), "Q_1 and Q_2 of state B are equal: was only one table updated per step?"
        check_close(run.q, (q1 + q2) / 2, "run.q, the average of the two tables")
    """, hidden=_with_env(ONE_STEP_ENV, """
        # 200 runs of one step (reward 2, alpha 0.5): the table that learns holds 1 at (0, 0), the
        # other stays 0, so exactly one of the four entries of the two tables is 1, and
        # run.q = their average holds 0.5. A fair coin picks Q_1 in about half of the runs.
        runs = [double_q_learning(_OneStep(), 1, 0.5, 0.1, 1.0, np.random.default_rng(40 + i)) for i in range(200)]
        check_share([run.tables for run in runs], 1, 0.25,
                    "share of the entries of (Q_1, Q_2) equal to 1 after one step: one table learns per step", z=0.0)
        check_close([run.q for run in runs], $one_step_q, "run.q after one step: the average (Q_1 + Q_2) / 2")
        check_share([run.tables[0][0, 0] for run in runs], 1, 0.5,
                    "how often Q_1 was the table that learned in 200 one-step runs (a fair coin decides)")
    """), expected=_one_step_double_q),
    Test("double_q_max_bias", 2, visible="""
        # Double Q-learning is essentially unaffected by maximization bias (Figure 6.5): after 100
        # episodes it goes left about as rarely as epsilon-greedy allows (5%).
        env = gym.make("rlcourse/MaxBias-v0")
        rng = np.random.default_rng(10)
        rate = np.mean([double_q_learning(env, 300, 0.1, 0.1, 1.0, rng, seed=run).first_actions[100:] == 0
                        for run in range($runs)])
        check_between(rate, $double_rate - $double_tolerance, $double_rate + $double_tolerance,
                      "Double Q-learning's fraction of left actions over episodes 101..300")
    """, hidden=_with_env(ONE_CHOICE_ENV, """
        # Episodes 1..50 of 40 more runs: the left rate near the reference's, well below the 85%
        # that maximization bias causes. The tolerance is 5 standard errors of a 40-run mean.
        rng = np.random.default_rng(31)
        picks = [double_q_learning(env, 50, 0.1, 0.1, 1.0, rng, seed=100 + run).first_actions for run in range(40)]
        check_share(picks, 0, $early_double_rate,
                    "Double Q-learning's fraction of left actions from A over episodes 1..50 of 40 runs",
                    z=$early_double_z)
        # Behaviour is epsilon-greedy on Q_1 + Q_2: with one decision per episode and epsilon = 0.25,
        # the better action is taken with probability 0.75 + 0.25 / 2.
        run = double_q_learning(_OneChoice(), 2000, 0.1, 0.25, 1.0, np.random.default_rng(32))
        check_share(run.first_actions, 1, $one_choice_p1,
                    "how often Double Q-learning with epsilon = 0.25 takes the better of two actions "
                    "in 2000 one-step episodes")
    """), expected=lambda: {"runs": MAX_BIAS_RUNS["double"], **_max_bias_rates(), **_hidden_max_bias(),
                           **_epsilon_greedy_cases()}),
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
    """, hidden="""
        # Ten more runs. Over 400 runs each of the reference and of another correct implementation,
        # Q(s, right) was never more than 0.06 from q*; returns discounted from the start of the
        # episode instead of from step t stay 0.19 below q*(5, right) = 1.
        rng = np.random.default_rng(33)
        rights = [np.asarray(glie_mc_control(env, 400, 0.9, rng).q, dtype=float)[3:6, 1] for _ in range(10)]
        check_close(rights, $q_star_right,
                    "Q(s, right) for s = 3, 4, 5 in each of 10 runs of 400 GLIE episodes (gamma 0.9)",
                    atol=0.1, rtol=0)
    """, expected=_glie_cases),
])
