"""Chapter 4 exercises: Monte Carlo and TD prediction, eps-greedy, Sarsa, Q-learning, Double Q."""
import textwrap
from functools import lru_cache

import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.cells import ch04_td as cells, value_error_helper
from autograder.authoring.notebooks import part_source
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
                                                3, 12, 0.2, 0.9, np.random.default_rng(0)),
            "nstep_terminal_init": mc_td.n_step_td_prediction(env, mc_td.replay_policy(SCRIPT), TERMINAL_INIT,
                                                              2, 6, 0.2, 1.0, np.random.default_rng(0)),
            "terminal_init": TERMINAL_INIT,
            **_seeded_max_bias()}


# Initial values with non-zero entries in the two terminal states: learning never reads or
# changes those entries (a terminal state is worth 0).
TERMINAL_INIT = [0.3, 0.5, 0.5, 0.5, 0.5, 0.5, -0.2]


def _seeded_max_bias():
    """TD(0) and 2-step TD histories on the max-bias MDP, always action 0 (left, then B's first
    action), seed 17: the environment draws B's rewards, so they depend on the seed."""
    bias = gym.make("rlcourse/MaxBias-v0")
    always_0 = lambda state, rng: 0  # noqa: E731
    return {"td0_bias": mc_td.td0_prediction(bias, always_0, [0.0, 0.0, 0.0], 6, 0.5, 1.0,
                                             np.random.default_rng(0), seed=17),
            "nstep_bias": mc_td.n_step_td_prediction(bias, always_0, [0.0, 0.0, 0.0], 2, 6, 0.5, 1.0,
                                                     np.random.default_rng(0), seed=17)}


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
    # Cut at 300 steps (73 state-action pairs, 22 falls): a whole random episode takes some
    # 15,000 steps, and their literal would cost every graded notebook a second to run.
    env = gym.make("CliffWalking-v1", max_episode_steps=300)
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


# The experiments of the td_versus_mc test cell: (states of the walk, episodes, runs, TD(0)'s
# alpha, MC's alpha). "one_episode": after one episode TD(0) has moved only the state next to
# the end it reached, while every-visit MC with a large step moves every state it visited, a
# revisited one several times, so that first-visit MC and the initial estimates are far off.
TD_VERSUS_MC = {"visible": (5, 10, 100, 0.1, 0.04), "one_episode": (5, 1, 400, 0.15, 0.5),
                "short_walk": (3, 5, 200, 0.2, 0.1)}
TD_VERSUS_MC_RUNS = 2000  # single reference runs behind each band


def _td_versus_mc_band(n_states, n_episodes, n_runs, td_alpha, mc_alpha) -> dict:
    """The band of each of td_versus_mc's two numbers, a mean over ``n_runs`` runs: the mean of
    TD_VERSUS_MC_RUNS single-run reference results +- 5 standard errors of an n_runs mean
    (the runs are independent, so any correct order of drawing passes), rounded outwards to
    3 decimals so that the visible test prints short numbers."""
    env = gym.make("rlcourse/RandomWalk-v0", n_states=n_states)
    results = np.array([mc_td.td_versus_mc(env, n_episodes, 1, td_alpha, mc_alpha, np.random.default_rng(500 + seed))
                        for seed in range(TD_VERSUS_MC_RUNS)])
    tolerance = 5 * results.std(axis=0, ddof=1) / np.sqrt(n_runs)
    low = np.floor((results.mean(axis=0) - tolerance) * 1000) / 1000
    high = np.ceil((results.mean(axis=0) + tolerance) * 1000) / 1000
    return {"td_low": float(low[0]), "td_high": float(high[0]), "mc_low": float(low[1]), "mc_high": float(high[1])}


@lru_cache(maxsize=1)
def _td_versus_mc_cases() -> dict:
    """Each experiment's bands, prefixed by its name, and the errors of the initial estimates
    (V = 0.5) on the 3-state walk, whose true values are 1/4, 1/2, 3/4."""
    values = {f"{name}_{key}": value for name, case in TD_VERSUS_MC.items()
              for key, value in _td_versus_mc_band(*case).items()}
    walk = gym.make("rlcourse/RandomWalk-v0", n_states=3)
    initial_error = float(np.sqrt(np.mean((0.5 - walk.unwrapped.true_values()[1:-1]) ** 2)))
    return {**values, "initial_errors": [initial_error, initial_error]}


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
    env = _env_from_source(cells.one_step_env)
    runs = [ref.double_q_learning(env, 1, 0.5, 0.1, 1.0, np.random.default_rng(40 + i)) for i in range(200)]
    return {"one_step_q": np.array([run.q for run in runs])}


def _two_steps_first_actions():
    run = ref.q_learning(_env_from_source(cells.two_steps_env), 50, 0.5, 0.1, 1.0, np.random.default_rng(29))
    return {"two_steps_first_actions": run.first_actions}


def _glie_cases():
    """q*(s, right) = 0.9 ** (5 - s) on the random walk with gamma 0.9 (reward 1 at the right end),
    and the mean probability 1 - 1 / (2k) of the greedy one of two actions in episodes k = 2..8."""
    return {"q_star_right": np.tile(0.9 ** (5 - np.arange(3, 6)), (10, 1)),
            "glie_early_share": float(np.mean([1 - 1 / (2 * k) for k in range(2, 9)]))}


# The scripted environments of the hidden tests are functions of ``cells`` (one_choice_env,
# one_step_env, two_steps_env, first_choice_env, loop_env), defined in each test cell that uses one, so
# that a failing cell cannot take a later one down with it.


def _run_record_checks(call: str, name: str) -> str:
    """Hidden-check source for the ControlRun of a control learner; ``call`` is its call with
    ``{env}``, ``{n}`` and ``{seed}`` to fill in. The cell must define ``_FirstChoice``."""
    lake = call.format(env="lake", n=10, seed="np.random.default_rng(35), seed=8")
    choice = call.format(env="_FirstChoice()", n=400, seed="np.random.default_rng(36)")
    return f"""
        # The seed goes to the first reset: on slippery FrozenLake, whose slips the environment
        # draws, two runs with the same seed and the same generator seed are the same run.
        lake = gym.make("FrozenLake-v1", is_slippery=True)
        first, second = {lake}, {lake}
        check_close(np.concatenate([first.lengths - second.lengths, first.returns - second.returns]),
                    np.zeros(20), "the lengths and returns of 10 {name} episodes on slippery FrozenLake, "
                    "less those of a second run with the same seed and generator seed")
        # Each episode's return is 2 A_0 - 1 and its length 1 + A_0: what the run records must agree.
        run = {choice}
        first_actions = np.asarray(run.first_actions)
        check_close(np.asarray(run.returns, dtype=float) - (2 * first_actions - 1), np.zeros(400),
                    "the returns of 400 {name} episodes less 2 A_0 - 1 (the first action decides the return)")
        check_equal(np.asarray(run.lengths) - first_actions, np.ones(400, dtype=int),
                    "the lengths of 400 {name} episodes less A_0 (1 step after action 0, 2 after action 1)")
        check_between(first_actions[50:].mean(), 0.75, 1.0,
                      "the share of the better first action over episodes 51..400 of {name}")
"""


def _env_from_source(env_part) -> gym.Env:
    """An instance of the environment that the cell part ``env_part`` (of ``cells``) defines."""
    namespace = {"gym": gym, "np": np}
    exec(part_source(env_part), namespace)  # our own source, as the test cell runs it
    return next(v for v in namespace.values() if isinstance(v, type))()


def _with_env(env_part, test_source: str) -> str:
    """A hidden test that first defines the scripted environment of ``env_part`` (of ``cells``)."""
    return part_source(env_part) + "\n\n\n" + textwrap.dedent(test_source).strip()


def _with_first_choice(test_source: str, learner_call: str, name: str) -> str:
    """``test_source`` then the checks of ``_run_record_checks``, ``_FirstChoice`` defined first."""
    return _with_env(cells.first_choice_env, textwrap.dedent(test_source).strip() + "\n"
                     + textwrap.dedent(_run_record_checks(learner_call, name)))


ASSIGNMENT = Assignment("ch04_td", [
    introduction("Chapter 4 exercises: Monte Carlo and temporal-difference learning", """
        Use only the random generator `rng` that you are given, never `np.random.seed` or numpy's
        global random functions. Environments are used through gymnasium's `reset` and `step`;
        an episode ends when `terminated` or `truncated` is true, and only `terminated` means the
        next state is terminal (its value is 0). Every array argument (Q-values, masks) is a numpy
        array.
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
    Test("mc_prediction_first_visit", 2, visible=cells.visible_mc_prediction_first_visit,
         hidden=cells.hidden_mc_prediction_first_visit, expected=_mc_cases),
    Test("mc_prediction_every_visit", 1, visible=cells.visible_mc_prediction_every_visit,
         hidden=cells.hidden_mc_prediction_every_visit, expected=_mc_cases),
    Test("mc_prediction_constant_alpha", 1, visible=cells.visible_mc_prediction_constant_alpha,
         hidden=cells.hidden_mc_prediction_constant_alpha, expected=_mc_cases),
    Markdown("""
        ## 2. TD(0)

        TD(0) updates after every step towards the TD target $R_{t+1} + \\gamma V(S_{t+1})$; the
        TD error is $\\delta_t = R_{t+1} + \\gamma V(S_{t+1}) - V(S_t)$. A terminal state has value 0
        whatever the table holds there.
    """),
    Exercise(mc_td.td0_update),
    Test("td0_update_step", 1, visible=cells.visible_td0_update_step,
         hidden=cells.hidden_td0_update_step, expected=lambda: _td0_cases(False)),
    Test("td0_update_terminal", 1, visible=cells.visible_td0_update_terminal,
         hidden=cells.hidden_td0_update_terminal, expected=lambda: _td0_cases(True)),
    Exercise(mc_td.td0_prediction),
    Test("td0_prediction_scripted", 2, visible=cells.visible_td0_prediction_scripted,
         hidden=cells.hidden_td0_prediction_scripted, expected=_scripted_td),
    Test("td0_prediction_converges", 2, visible=cells.visible_td0_prediction_converges,
         hidden=cells.hidden_td0_prediction_converges,
         expected=lambda: {**_convergence(mc_td.td0_prediction), **_final_values(mc_td.td0_prediction),
                           **_policy_calls(mc_td.td0_prediction)}),
    Markdown("""
        ## 3. n-step TD

        The n-step return $G_{t:t+n} = R_{t+1} + \\gamma R_{t+2} + \\dots + \\gamma^{n-1} R_{t+n}
        + \\gamma^n V(S_{t+n})$ sits between TD(0) (n = 1) and Monte Carlo (n = infinity).
    """),
    Exercise(mc_td.n_step_return),
    Test("n_step_return_values", 1, visible=cells.visible_n_step_return_values,
         hidden=cells.hidden_n_step_return_values, expected=_n_step_cases),
    Exercise(mc_td.n_step_td_prediction),
    Test("n_step_td_scripted", 2, visible=cells.visible_n_step_td_scripted,
         hidden=(value_error_helper, cells.hidden_n_step_td_scripted), expected=_scripted_td),
    Test("n_step_td_converges", 1, visible=cells.visible_n_step_td_converges,
         hidden=cells.hidden_n_step_td_converges,
         expected=lambda: {**_convergence(mc_td.n_step_td_prediction, 3),
                           **_final_values(mc_td.n_step_td_prediction, 4),
                           **_policy_calls(mc_td.n_step_td_prediction, 4)}),
    Markdown("""
        ## 4. An experiment: TD(0) against Monte Carlo on the random walk

        Which learns faster from the same number of episodes, TD(0) or constant-$\\alpha$ MC? On
        the random walk of Sutton & Barto's Example 6.2 (the page's section *The random walk*)
        the book finds TD's error lower than MC's at every step size it tried. Measure it with
        your own `td0_prediction` and `mc_prediction`: in each of `n_runs` runs, both methods
        start from $V = 0.5$ and learn from `n_episodes` episodes of the uniform random policy
        ($\\gamma = 1$, MC every-visit, each method with episodes of its own), and the error of a
        run is the root mean square over the non-terminal states,
        $\\sqrt{\\frac{1}{n}\\sum_{s=1}^{n} (V(s) - v_\\pi(s))^2}$, with $v_\\pi$ from
        `env.unwrapped.true_values()`. Return the mean of each method's errors over the runs.

        The test compares TD(0) with $\\alpha = 0.1$ and MC with $\\alpha = 0.04$ after 10
        episodes, averaged over 100 runs: MC's error is larger, and it varies about five times
        as much from one run to the next, which is why its band is wider. Each band is five
        standard errors of the reference experiment, so any correct order of drawing random
        numbers passes.
    """),
    Exercise(mc_td.td_versus_mc),
    Test("td_versus_mc_random_walk", 2, visible=cells.visible_td_versus_mc_random_walk,
         hidden=cells.hidden_td_versus_mc_random_walk, expected=_td_versus_mc_cases),
    Markdown("""
        ## 5. epsilon-greedy action selection from Q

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
    Test("epsilon_greedy_ties", 1, visible=cells.visible_epsilon_greedy_ties,
         hidden=cells.hidden_epsilon_greedy_ties, expected=_epsilon_greedy_cases),
    Test("epsilon_greedy_explores", 1, visible=cells.visible_epsilon_greedy_explores,
         hidden=cells.hidden_epsilon_greedy_explores, expected=_epsilon_greedy_cases),
    Test("epsilon_greedy_mask", 1, visible=cells.visible_epsilon_greedy_mask,
         hidden=cells.hidden_epsilon_greedy_mask, expected=_epsilon_greedy_cases),
    Markdown("""
        ## 6. Sarsa, Q-learning and Double Q-learning targets

        Sarsa bootstraps from the action it will take, $R + \\gamma Q(S', A')$; Q-learning from the
        greedy one, $R + \\gamma \\max_a Q(S', a)$; Double Q-learning lets one table choose and the
        other evaluate, $R + \\gamma Q_2(S', \\arg\\max_a Q_1(S', a))$. At a terminal $S'$ each target is $R$.
    """),
    Exercise(ref.sarsa_target),
    Test("sarsa_target_values", 1, visible=cells.visible_sarsa_target_values,
         hidden=cells.hidden_sarsa_target_values, expected=_target_cases),
    Exercise(ref.q_learning_target),
    Test("q_learning_target_values", 1, visible=cells.visible_q_learning_target_values,
         hidden=cells.hidden_q_learning_target_values, expected=_target_cases),
    Exercise(ref.double_q_target),
    Test("double_q_target_values", 1, visible=cells.visible_double_q_target_values,
         hidden=cells.hidden_double_q_target_values, expected=_target_cases),
    Markdown("""
        ## 7. The learners

        Each learner starts with $Q = 0$, acts epsilon-greedily (using `info.get("action_mask")`
        when the environment gives one) and returns a `ControlRun`:
    """),
    Given((ref.ControlRun, ref.greedy_path), "given_control"),
    Exercise(ref.sarsa),
    Test("sarsa_cliff", 2, visible=cells.visible_sarsa_cliff, hidden=_with_env(cells.loop_env, _with_first_choice("""
        # Sarsa values the exploring policy it follows: in the start state Q(start, up) ends far
        # below the -13 of the optimal edge path that Q-learning learns, because that policy
        # sometimes falls (bounds from 40 reference runs: their highest value was near -18).
        run = sarsa(env, 300, 0.5, 0.1, 1.0, np.random.default_rng(26))
        check_between(np.asarray(run.q, dtype=float)[36, 0], $sarsa_low, $sarsa_high,
                      "Sarsa's Q(start = 36, up) after 300 cliff-walking episodes (alpha 0.5, epsilon 0.1): "
                      "a target of R + gamma Q(S', A') with the A' it takes next")
        # Cut by a time limit of 3 steps, an episode of action 1 bootstraps from the greedy action
        # of the state it is cut in: over 200 reference runs Q(0, 1) ended in [6.0, 9.2] (mean 7.5);
        # taking the cut for an end gives about 2.3.
        run = sarsa(gym.wrappers.TimeLimit(_Loop(), 3), 300, 0.05, 0.1, 0.9, np.random.default_rng(37))
        check_between(np.asarray(run.q, dtype=float)[0, 1], 4.5, 10.5,
                      "Sarsa's Q(0, 1) after 300 episodes cut at 3 steps by a time limit (gamma 0.9)")
        # Cut after every step, action 1's target is 1 + 0.5 max_a Q(0, a), so Q(0, 1) nears
        # 1 / (1 - 0.5) = 2 (the reference: 2.0000 in 300 of 300 runs; bootstrapping from an A'
        # drawn epsilon-greedily instead, 1.64 .. 2.00); the cut taken for an end gives 1.
        run = sarsa(gym.wrappers.TimeLimit(_Loop(), 1), 300, 0.1, 0.1, 0.5, np.random.default_rng(38))
        check_between(np.asarray(run.q, dtype=float)[0, 1], 1.4, 2.05,
                      "Sarsa's Q(0, 1) after 300 one-step episodes, each cut by a time limit (gamma 0.5)")
    """, "sarsa({env}, {n}, 0.5, 0.1, 0.9, {seed})", "Sarsa")), expected=_cliff_values),
    Exercise(ref.q_learning),
    Test("q_learning_cliff", 2, visible=cells.visible_q_learning_cliff,
         hidden=_with_env(cells.one_choice_env, _with_first_choice("""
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
    """, "q_learning({env}, {n}, 0.5, 0.1, 0.9, {seed})", "Q-learning")), expected=_epsilon_greedy_cases),
    Test("q_learning_max_bias", 1, visible=cells.visible_q_learning_max_bias,
         hidden=_with_env(cells.two_steps_env, """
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
    Test("double_q_one_table_per_step", 1, visible=cells.visible_double_q_one_table_per_step,
         hidden=_with_env(cells.one_step_env, """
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
    Test("double_q_max_bias", 2, visible=cells.visible_double_q_max_bias,
         hidden=_with_env(cells.one_choice_env, _with_first_choice("""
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
    """, "double_q_learning({env}, {n}, 0.5, 0.1, 0.9, {seed})", "Double Q-learning")), expected=lambda: {"runs": MAX_BIAS_RUNS["double"], **_max_bias_rates(), **_hidden_max_bias(),
                           **_epsilon_greedy_cases()}),
    Markdown("""
        ## 8. GLIE Monte Carlo control

        Every-visit MC estimates of $Q$ from episodes of an epsilon-greedy policy whose $\\epsilon = 1/k$
        shrinks with the episode number $k$: greedy in the limit with infinite exploration.
    """),
    Exercise(ref.mc_control_update),
    Test("mc_control_update_values", 2, visible=cells.visible_mc_control_update_values,
         hidden=cells.hidden_mc_control_update_values, expected=_mc_control_cases),
    Exercise(ref.glie_mc_control),
    Test("glie_mc_control_random_walk", 2, visible=cells.visible_glie_mc_control_random_walk,
         hidden=_with_first_choice("""
        # Ten more runs. Over 400 runs each of the reference and of another correct implementation,
        # Q(s, right) was never more than 0.06 from q*; returns discounted from the start of the
        # episode instead of from step t stay 0.19 below q*(5, right) = 1.
        rng = np.random.default_rng(33)
        rights = [np.asarray(glie_mc_control(env, 400, 0.9, rng).q, dtype=float)[3:6, 1] for _ in range(10)]
        check_close(rights, $q_star_right,
                    "Q(s, right) for s = 3, 4, 5 in each of 10 runs of 400 GLIE episodes (gamma 0.9)",
                    atol=0.1, rtol=0)
        # On _FirstChoice action 1 is greedy from episode 2 on (Q(0, 1) = 0.9 > Q(0, 0) once either
        # was tried), so episode k takes it with probability 1 - 1 / (2k); epsilon = 2 / k would
        # give 0.755 over episodes 2..8 instead of $glie_early_share.
        early = [np.asarray(glie_mc_control(_FirstChoice(), 8, 0.9, np.random.default_rng(70 + i))
                            .first_actions)[1:] for i in range(150)]
        check_share(np.concatenate(early), 1, $glie_early_share,
                    "the share of action 1 in episodes 2..8 of 150 GLIE runs on a two-action task "
                    "(epsilon = 1/k in episode k)")
    """, "glie_mc_control({env}, {n}, 0.9, {seed})", "GLIE MC control"), expected=_glie_cases),
])
