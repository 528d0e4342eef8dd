"""The code of chapter 4's test cells (see the package's docstring)."""
# flake8: noqa: F821  (the names are the notebook's)
from autograder.authoring.spec import EXPECTED


def one_choice_env():
    class _OneChoice(gym.Env):
        """One decision, then the end: action 1 pays +1, action 0 pays -1."""
        observation_space, action_space = gym.spaces.Discrete(2), gym.spaces.Discrete(2)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return 0, {}

        def step(self, action):
            return 1, 1.0 if action == 1 else -1.0, True, False, {}


def one_step_env():
    class _OneStep(gym.Env):
        """One step with the only action, reward 2, then the end."""
        observation_space, action_space = gym.spaces.Discrete(2), gym.spaces.Discrete(1)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return 0, {}

        def step(self, action):
            return 1, 2.0, True, False, {}


def two_steps_env():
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


def first_choice_env():
    class _FirstChoice(gym.Env):
        """Action 0 in state 0 ends the episode with reward -1; action 1 leads to state 2, where
        any action ends it with +1. An episode's return and length follow from its first action."""
        observation_space, action_space = gym.spaces.Discrete(4), gym.spaces.Discrete(2)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.state = 0
            return 0, {}

        def step(self, action):
            if self.state == 0 and action == 1:
                self.state = 2
                return 2, 0.0, False, False, {}
            reward, self.state = (1.0 if self.state == 2 else -1.0), 3
            return 3, reward, True, False, {}


def loop_env():
    class _Loop(gym.Env):
        """One state: action 1 pays +1 and stays, action 0 ends the episode with 0. Under a time
        limit an episode of action 1 is truncated in the state it started from."""
        observation_space, action_space = gym.spaces.Discrete(2), gym.spaces.Discrete(2)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return 0, {}

        def step(self, action):
            return (0, 1.0, False, False, {}) if action == 1 else (1, 0.0, True, False, {})


def visible_mc_prediction_first_visit():
    # One episode 1, 2, 1, 3 with rewards 1, 0, 2 and gamma = 0.5: G_0 = 1.5, G_1 = 1, G_2 = 2.
    # First-visit MC uses G_0 for state 1 (not G_2) and G_1 for state 2.
    episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
    history = mc_prediction([episode], np.zeros(4), 0.5)
    check_close(history, [[0, 0, 0, 0], [0, 1.5, 1.0, 0]], "mc_prediction([episode], zeros, 0.5)")


def hidden_mc_prediction_first_visit():
    episodes = [Episode(observations=o, actions=[0] * len(r), rewards=r)
                for o, r in zip(EXPECTED.observations, EXPECTED.rewards)]
    check_close(mc_prediction(episodes, np.zeros(7), 0.9)[-1], EXPECTED.first,
                "first-visit MC on 30 random-walk episodes, gamma = 0.9")


def visible_mc_prediction_every_visit():
    # Every-visit MC averages G_0 = 1.5 and G_2 = 2 for state 1.
    episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
    history = mc_prediction([episode], np.zeros(4), 0.5, first_visit=False)
    check_close(history[-1], [0, 1.75, 1.0, 0], "mc_prediction([episode], zeros, 0.5, first_visit=False)")


def hidden_mc_prediction_every_visit():
    episodes = [Episode(observations=o, actions=[0] * len(r), rewards=r)
                for o, r in zip(EXPECTED.observations, EXPECTED.rewards)]
    check_close(mc_prediction(episodes, np.zeros(7), 0.9, first_visit=False)[-1], EXPECTED.every,
                "every-visit MC on 30 random-walk episodes, gamma = 0.9")


def visible_mc_prediction_constant_alpha():
    # Constant-alpha MC: V(1) = 0.5 + 0.5 * (1.5 - 0.5) = 1.0 after the first episode.
    episode = Episode(observations=[1, 2, 1, 3], actions=[0, 0, 0], rewards=[1.0, 0.0, 2.0])
    history = mc_prediction([episode, episode], np.full(4, 0.5), 0.5, alpha=0.5)
    check_close(history[1], [0.5, 1.0, 0.75, 0.5], "constant-alpha MC after one episode")
    check_close(history[2], [0.5, 1.25, 0.875, 0.5], "constant-alpha MC after two episodes")


def hidden_mc_prediction_constant_alpha():
    episodes = [Episode(observations=o, actions=[0] * len(r), rewards=r)
                for o, r in zip(EXPECTED.observations, EXPECTED.rewards)]
    check_close(mc_prediction(episodes, np.full(7, 0.5), 0.9, alpha=0.1)[-1], EXPECTED.constant,
                "constant-alpha first-visit MC on 30 random-walk episodes")


def visible_td0_update_step():
    # delta = 1 + 0.9 * 0.2 - 0.5 = 0.68, V(1) = 0.5 + 0.1 * 0.68 = 0.568
    values = np.array([0.0, 0.5, 0.2, 0.9])
    delta = td0_update(values, 1, 1.0, 2, False, 0.1, 0.9)
    check_close(delta, 0.68, "the TD error of td0_update(V, 1, 1.0, 2, False, 0.1, 0.9)")
    check_close(values, [0.0, 0.568, 0.2, 0.9], "V after that update")


def hidden_td0_update_step():
    deltas, tables = [], []
    for v, s, r, s2 in zip(EXPECTED.step_values, EXPECTED.step_states, EXPECTED.step_rewards, EXPECTED.step_next_states):
        values = np.array(v)
        deltas.append(td0_update(values, s, r, s2, False, 0.3, 0.9))
        tables.append(values)
    check_close(deltas, EXPECTED.step_deltas,
                "TD errors of td0_update(V, S, R, S', False, 0.3, 0.9) on random transitions")
    check_close(tables, EXPECTED.step_updated, "V after each of those updates")


def visible_td0_update_terminal():
    # S' = 3 is terminal: the target is R alone, although the table holds 0.9 there.
    values = np.array([0.0, 0.5, 0.2, 0.9])
    delta = td0_update(values, 2, 1.0, 3, True, 0.5, 0.9)
    check_close(delta, 0.8, "the TD error into a terminal state (1.0 - 0.2)")
    check_close(values, [0.0, 0.5, 0.6, 0.9], "V after an update into a terminal state")


def hidden_td0_update_terminal():
    deltas, tables = [], []
    for v, s, r, s2 in zip(EXPECTED.step_values, EXPECTED.step_states, EXPECTED.step_rewards, EXPECTED.step_next_states):
        values = np.array(v)
        deltas.append(td0_update(values, s, r, s2, True, 0.3, 0.9))
        tables.append(values)
    check_close(deltas, EXPECTED.step_deltas,
                "TD errors of td0_update(V, S, R, S', True, 0.3, 0.9) into terminal states S'")
    check_close(tables, EXPECTED.step_updated, "V after each of those updates")


def visible_td0_prediction_scripted():
    # Always right from C (state 3): only the step into the right end changes V,
    # V(5) = 0.5 + 0.5 * (1 - 0.5) = 0.75.
    env = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=100, message="the episode never ended")
    initial = [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]
    history = td0_prediction(env, replay_policy([1]), initial, 1, 0.5, 1.0, np.random.default_rng(0))
    check_close(history, [initial, [0, 0.5, 0.5, 0.5, 0.5, 0.75, 0]], "TD(0) history, one always-right episode")


def hidden_td0_prediction_scripted():
    env = gym.make("rlcourse/RandomWalk-v0")
    history = td0_prediction(env, replay_policy(EXPECTED.script), initial, 12, 0.2, 1.0, np.random.default_rng(0))
    check_close(history, EXPECTED.td0, "TD(0) history over 12 scripted random-walk episodes, gamma = 1")
    # The seed goes to the first reset: on the max-bias MDP it fixes the rewards the
    # environment draws in B (the policy always takes action 0).
    bias = gym.make("rlcourse/MaxBias-v0")
    history = td0_prediction(bias, lambda state, rng: 0, [0.0, 0.0, 0.0], 6, 0.5, 1.0,
                             np.random.default_rng(0), seed=17)
    check_close(history, EXPECTED.td0_bias, "TD(0) history over 6 episodes of the max-bias MDP with seed=17")


def visible_td0_prediction_converges():
    # Under the random policy the true values are 1/6 ... 5/6 (Sutton & Barto Example 6.2).
    # With alpha = 0.05, V averaged over episodes 500..1000 must be close to them.
    env = gym.make("rlcourse/RandomWalk-v0")
    history = td0_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 1000,
                             0.05, 1.0, np.random.default_rng(1))
    average = history[500:].mean(axis=0)[1:-1]
    check_close(average, EXPECTED.true_values, "TD(0) values averaged over episodes 500..1000",
                atol=EXPECTED.tolerance, rtol=0)


def hidden_td0_prediction_converges():
    # Every call of the policy must get the generator handed to td0_prediction.
    rng = np.random.default_rng(23)
    given = []

    def recording_policy(state, generator):
        given.append(generator is rng)
        return int(generator.integers(2))

    td0_prediction(env, recording_policy, [0, .5, .5, .5, .5, .5, 0], 50, 0.1, 1.0, rng)
    check_equal(given, EXPECTED.given_rng, "whether each call policy(state, rng) in td0_prediction over 50 episodes "
                "got the rng given to td0_prediction (True = 1)")
    # With a smaller step size, V after the last of 2000 episodes is itself close to the truth.
    history = td0_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 2000,
                             0.005, 1.0, np.random.default_rng(24))
    check_close(history[-1], EXPECTED.all_true_values, "TD(0) values after 2000 episodes with alpha = 0.005",
                atol=EXPECTED.final_tolerance, rtol=0)


def visible_n_step_return_values():
    # 1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 10 = 4
    check_close(n_step_return([1.0, 2.0, 3.0], 10.0, 0.5), 4.0, "n_step_return([1, 2, 3], 10, 0.5)")
    check_close(n_step_return([], 10.0, 0.5), 10.0, "n_step_return([], 10, 0.5)")


def hidden_n_step_return_values():
    check_close([n_step_return(rewards, bootstrap, 0.8) for rewards, bootstrap in EXPECTED.cases], EXPECTED.returns,
                "n_step_return(rewards, bootstrap, 0.8) for 0 to 5 random rewards")


def visible_n_step_td_scripted():
    # Always right with n = 2 from C: S_1 = 4 is updated towards R_2 + R_3 = 1 at the end.
    env = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=100, message="the episode never ended")
    initial = [0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.0]
    history = n_step_td_prediction(env, replay_policy([1]), initial, 2, 1, 0.5, 1.0,
                                   np.random.default_rng(0))
    check_close(history[-1], [0, 0.5, 0.5, 0.5, 0.75, 0.75, 0], "2-step TD after one always-right episode")


def hidden_n_step_td_scripted():
    env = gym.make("rlcourse/RandomWalk-v0")
    history = n_step_td_prediction(env, replay_policy(EXPECTED.script), initial, 3, 12, 0.2, 0.9,
                                   np.random.default_rng(0))
    check_close(history, EXPECTED.nstep, "3-step TD history over 12 scripted random-walk episodes")
    history = n_step_td_prediction(env, replay_policy(EXPECTED.script), EXPECTED.terminal_init, 2, 6, 0.2, 1.0,
                                   np.random.default_rng(0))
    check_close(history, EXPECTED.nstep_terminal_init,
                "2-step TD history over 6 scripted episodes from values that are not 0 in the terminal states")
    # n = 1 is TD(0).
    history = n_step_td_prediction(env, replay_policy(EXPECTED.script), initial, 1, 12, 0.2, 1.0,
                                   np.random.default_rng(0))
    check_close(history, EXPECTED.td0, "1-step TD history over 12 scripted random-walk episodes, gamma = 1")
    # The seed goes to the first reset (the max-bias MDP draws B's rewards).
    bias = gym.make("rlcourse/MaxBias-v0")
    history = n_step_td_prediction(bias, lambda state, rng: 0, [0.0, 0.0, 0.0], 2, 6, 0.5, 1.0,
                                   np.random.default_rng(0), seed=17)
    check_close(history, EXPECTED.nstep_bias, "2-step TD history over 6 episodes of the max-bias MDP with seed=17")

    check_equal(raises_value_error(lambda: n_step_td_prediction(env, replay_policy([1]), initial, 0, 1, 0.5, 1.0,
                                                                np.random.default_rng(0))), 1,
                "1 if n_step_td_prediction raised ValueError for n = 0, else 0")


def visible_n_step_td_converges():
    # 3-step TD under the random policy: averaged over episodes 500..1000, close to 1/6 ... 5/6.
    env = gym.make("rlcourse/RandomWalk-v0")
    history = n_step_td_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 3,
                                   1000, 0.05, 1.0, np.random.default_rng(2))
    check_close(history[500:].mean(axis=0)[1:-1], EXPECTED.true_values,
                "3-step TD values averaged over episodes 500..1000", atol=EXPECTED.tolerance, rtol=0)


def hidden_n_step_td_converges():
    # Every call of the policy must get the generator handed to n_step_td_prediction.
    rng = np.random.default_rng(23)
    given = []

    def recording_policy(state, generator):
        given.append(generator is rng)
        return int(generator.integers(2))

    n_step_td_prediction(env, recording_policy, [0, .5, .5, .5, .5, .5, 0], 4, 50, 0.1, 1.0, rng)
    check_equal(given, EXPECTED.given_rng, "whether each call policy(state, rng) in 4-step TD over 50 episodes "
                "got the rng given to n_step_td_prediction (True = 1)")
    # 4-step TD with a smaller step size: V after the last of 2000 episodes is close to the
    # truth, in the states next to the ends too (updated after each episode has ended).
    history = n_step_td_prediction(env, uniform_random_policy(2), [0, .5, .5, .5, .5, .5, 0], 4,
                                   2000, 0.005, 1.0, np.random.default_rng(25))
    check_close(history[-1], EXPECTED.all_true_values, "4-step TD values after 2000 episodes with alpha = 0.005",
                atol=EXPECTED.final_tolerance, rtol=0)


def visible_td_versus_mc_random_walk():
    # Example 6.2 after 10 episodes, averaged over 100 runs: TD(0) with alpha = 0.1, every-visit
    # constant-alpha MC with alpha = 0.04. Both errors start at sqrt(1/18) = 0.236.
    env = gym.make("rlcourse/RandomWalk-v0")
    td_rms, mc_rms = td_versus_mc(env, 10, 100, 0.1, 0.04, np.random.default_rng(12))
    check_between(td_rms, EXPECTED.visible_td_low, EXPECTED.visible_td_high,
                  "TD(0)'s RMS error after 10 episodes (alpha 0.1), the mean of 100 runs")
    check_between(mc_rms, EXPECTED.visible_mc_low, EXPECTED.visible_mc_high,
                  "constant-alpha MC's RMS error after 10 episodes (alpha 0.04), the mean of 100 runs")


def hidden_td_versus_mc_random_walk():
    walk_of_3 = gym.make("rlcourse/RandomWalk-v0", n_states=3)
    check_close(td_versus_mc(walk_of_3, 0, 2, 0.1, 0.1, np.random.default_rng(13)), EXPECTED.initial_errors,
                "(TD, MC) errors of td_versus_mc with n_episodes = 0 on a walk of 3 states")
    rng = np.random.default_rng(14)
    td_rms, mc_rms = td_versus_mc(env, 1, 400, 0.15, 0.5, rng)
    check_between(td_rms, EXPECTED.one_episode_td_low, EXPECTED.one_episode_td_high,
                  "TD(0)'s RMS error after one episode (alpha 0.15), the mean of 400 runs")
    check_between(mc_rms, EXPECTED.one_episode_mc_low, EXPECTED.one_episode_mc_high,
                  "every-visit constant-alpha MC's RMS error after one episode (alpha 0.5), the mean of 400 runs")
    td_rms, mc_rms = td_versus_mc(walk_of_3, 5, 200, 0.2, 0.1, rng)
    check_between(td_rms, EXPECTED.short_walk_td_low, EXPECTED.short_walk_td_high,
                  "TD(0)'s RMS error on a walk of 3 states after 5 episodes (alpha 0.2), the mean of 200 runs")
    check_between(mc_rms, EXPECTED.short_walk_mc_low, EXPECTED.short_walk_mc_high,
                  "constant-alpha MC's RMS error on a walk of 3 states after 5 episodes (alpha 0.1), "
                  "the mean of 200 runs")


def visible_epsilon_greedy_ties():
    # epsilon = 0 and actions 1 and 2 tie: each must be picked about half the time.
    rng = np.random.default_rng(3)
    picks = np.array([epsilon_greedy_action(np.array([1.0, 3.0, 3.0, 0.0]), 0.0, rng) for _ in range(4000)])
    check_fraction(int(np.sum(picks == 1)), 4000, 0.5, "how often tied greedy action 1 is chosen")
    check_fraction(int(np.sum(picks == 2)), 4000, 0.5, "how often tied greedy action 2 is chosen")


def hidden_epsilon_greedy_ties():
    # epsilon = 0 and actions 0, 2 and 3 of five tie: a third each, never 1 or 4.
    rng = np.random.default_rng(23)
    picks = [epsilon_greedy_action(np.array(EXPECTED.tie_q), 0.0, rng) for _ in range(6000)]
    check_share(picks, 0, EXPECTED.tie_p0, "how often action 0 is chosen, tied with 2 and 3 for the best, epsilon = 0")
    check_share(picks, 2, EXPECTED.tie_p2, "how often action 2 is chosen, tied with 0 and 3 for the best, epsilon = 0")
    check_share(picks, 3, EXPECTED.tie_p3, "how often action 3 is chosen, tied with 0 and 2 for the best, epsilon = 0")
    check_share(picks, 4, EXPECTED.tie_p4, "how often non-greedy action 4 is chosen with epsilon = 0")


def visible_epsilon_greedy_explores():
    # epsilon = 0.5, k = 4: the greedy action with 0.5 + 0.125, every other with 0.125.
    rng = np.random.default_rng(4)
    picks = np.array([epsilon_greedy_action(np.array([0.0, 1.0, -1.0, 0.5]), 0.5, rng) for _ in range(8000)])
    check_fraction(int(np.sum(picks == 1)), 8000, 0.625, "how often the greedy action is chosen")
    check_fraction(int(np.sum(picks == 0)), 8000, 0.125, "how often non-greedy action 0 is chosen")


def hidden_epsilon_greedy_explores():
    # epsilon = 0.8, k = 4: the greedy action 2 with 0.2 + 0.8 / 4, every other with 0.8 / 4.
    rng = np.random.default_rng(24)
    picks = [epsilon_greedy_action(np.array(EXPECTED.explore_q), 0.8, rng) for _ in range(6000)]
    check_share(picks, 2, EXPECTED.explore_p2, "how often the greedy action 2 of 4 is chosen with epsilon = 0.8")
    check_share(picks, 0, EXPECTED.explore_p0, "how often non-greedy action 0 of 4 is chosen with epsilon = 0.8")
    check_share(picks, 1, EXPECTED.explore_p1, "how often non-greedy action 1 of 4 is chosen with epsilon = 0.8")
    check_share(picks, 3, EXPECTED.explore_p3, "how often non-greedy action 3 of 4 is chosen with epsilon = 0.8")


def visible_epsilon_greedy_mask():
    # Only actions 1 and 3 exist: the high values of 0 and 2 must be ignored, 1 and 3 tie.
    rng = np.random.default_rng(5)
    mask = np.array([0, 1, 0, 1], dtype=np.int8)
    picks = np.array([epsilon_greedy_action(np.array([5.0, 0.0, 5.0, 0.0]), 0.5, rng, mask)
                      for _ in range(4000)])
    assert set(picks.tolist()) <= {1, 3}, f"actions outside the mask were chosen: {sorted(set(picks.tolist()))}"
    check_fraction(int(np.sum(picks == 1)), 4000, 0.5, "how often action 1 of the two available is chosen")


def hidden_epsilon_greedy_mask():
    # Only actions 1, 3 and 4 exist and they tie: a third each whether exploring or not
    # (epsilon = 0.6), never 0 or 2 in spite of their high values.
    rng = np.random.default_rng(25)
    picks = [epsilon_greedy_action(np.array(EXPECTED.mask_q), 0.6, rng, np.array(EXPECTED.mask, dtype=np.int8))
             for _ in range(6000)]
    check_share(picks, 0, EXPECTED.mask_p0, "how often action 0, outside the action mask, is chosen")
    check_share(picks, 2, EXPECTED.mask_p2, "how often action 2, outside the action mask, is chosen")
    check_share(picks, 1, EXPECTED.mask_p1, "how often action 1 is chosen, one of the tied actions the mask allows")
    check_share(picks, 3, EXPECTED.mask_p3, "how often action 3 is chosen, one of the tied actions the mask allows")
    check_share(picks, 4, EXPECTED.mask_p4, "how often action 4 is chosen, one of the tied actions the mask allows")


def visible_sarsa_target_values():
    check_close(sarsa_target(1.0, np.array([2.0, 5.0]), 0, 0.5, False), 2.0, "sarsa_target(1, [2, 5], A'=0, 0.5)")
    check_close(sarsa_target(1.0, np.array([2.0, 5.0]), 0, 0.5, True), 1.0, "sarsa_target into a terminal state")


def hidden_sarsa_target_values():
    check_close([sarsa_target(float(r), q, int(a), 0.9, bool(t))
                 for r, q, a, t in zip(EXPECTED.rewards, EXPECTED.next_q, EXPECTED.next_actions, EXPECTED.terminated)], EXPECTED.sarsa,
                "sarsa_target(R, Q(S', .), A', 0.9, terminated) on 12 random transitions")


def visible_q_learning_target_values():
    check_close(q_learning_target(1.0, np.array([2.0, 5.0]), 0.5, False), 3.5, "q_learning_target(1, [2, 5], 0.5)")
    check_close(q_learning_target(1.0, np.array([2.0, 5.0]), 0.5, True), 1.0, "q_learning_target into a terminal state")


def hidden_q_learning_target_values():
    check_close(q_learning_target(EXPECTED.rewards, EXPECTED.next_q, 0.9, EXPECTED.terminated), EXPECTED.q_learning,
                "q_learning_target on a batch of 12 transitions")


def visible_double_q_target_values():
    # Q_1 picks action 1, Q_2 values it at -1: 1 + 0.5 * (-1) = 0.5.
    check_close(double_q_target(1.0, np.array([2.0, 5.0]), np.array([4.0, -1.0]), 0.5, False), 0.5,
                "double_q_target(1, Q_1=[2, 5], Q_2=[4, -1], 0.5)")
    check_close(double_q_target(1.0, np.array([2.0, 5.0]), np.array([4.0, -1.0]), 0.5, True), 1.0,
                "double_q_target into a terminal state")


def hidden_double_q_target_values():
    check_close(double_q_target(EXPECTED.rewards, EXPECTED.next_q, EXPECTED.other_q, 0.9, EXPECTED.terminated), EXPECTED.double,
                "double_q_target on a batch of 12 transitions")


def visible_sarsa_cliff():
    # Cliff walking (Sutton & Barto Example 6.6), alpha = 0.5, epsilon = 0.1: Sarsa learns the
    # safe path, and its online return settles near -25 (book); over episodes 100..500 of
    # three runs we accept an average above -40 (Q-learning's is near -50).
    env = gym.make("CliffWalking-v1")
    rng = np.random.default_rng(6)
    plateau = np.mean([sarsa(env, 500, 0.5, 0.1, 1.0, rng).returns[100:].mean() for _ in range(3)])
    check_between(plateau, -40.0, -13.0, "Sarsa's average return per episode over episodes 100..500")


def visible_q_learning_cliff():
    # Q-learning learns the optimal edge path (return -13) but, exploring beside the cliff,
    # falls often: its online return settles near -50 (book Example 6.6).
    env = gym.make("CliffWalking-v1")
    run = q_learning(env, 500, 0.5, 0.1, 1.0, np.random.default_rng(7))
    _, total = greedy_path(env, run.q)
    check_close(total, -13.0, "the return of Q-learning's greedy path")
    check_between(run.returns[100:].mean(), -60.0, -40.0, "Q-learning's average return over episodes 100..500")


def visible_q_learning_max_bias():
    # Maximization bias (Example 6.7): over its first 100 episodes Q-learning goes left from A
    # far more often than the 5% that epsilon-greedy forces.
    env = gym.make("rlcourse/MaxBias-v0")
    rng = np.random.default_rng(8)
    rate = np.mean([q_learning(env, 100, 0.1, 0.1, 1.0, rng, seed=run).first_actions == 0
                    for run in range(EXPECTED.runs)])
    check_between(rate, EXPECTED.q_rate - EXPECTED.q_tolerance, EXPECTED.q_rate + EXPECTED.q_tolerance,
                  "Q-learning's fraction of left actions from A over episodes 1..100")


def visible_double_q_one_table_per_step():
    # B's actions all end the episode, so a table updated at every step would copy the other
    # exactly. Updating one table per step leaves Q_1(B, .) and Q_2(B, .) different.
    env = gym.make("rlcourse/MaxBias-v0")
    run = double_q_learning(env, 100, 0.1, 0.1, 1.0, np.random.default_rng(9), seed=9)
    q1, q2 = (np.asarray(table, dtype=float) for table in run.tables)
    differs = np.abs(q1[1] - q2[1]) > 1e-8 + 1e-5 * np.abs(q2[1])  # not np.allclose(q1[1], q2[1])
    assert differs.any(), "Q_1 and Q_2 of state B are equal: was only one table updated per step?"
    check_close(run.q, (q1 + q2) / 2, "run.q, the average of the two tables")


def visible_double_q_max_bias():
    # Double Q-learning is essentially unaffected by maximization bias (Figure 6.5): after 100
    # episodes it goes left about as rarely as epsilon-greedy allows (5%).
    env = gym.make("rlcourse/MaxBias-v0")
    rng = np.random.default_rng(10)
    rate = np.mean([double_q_learning(env, 300, 0.1, 0.1, 1.0, rng, seed=run).first_actions[100:] == 0
                    for run in range(EXPECTED.runs)])
    check_between(rate, EXPECTED.double_rate - EXPECTED.double_tolerance, EXPECTED.double_rate + EXPECTED.double_tolerance,
                  "Double Q-learning's fraction of left actions over episodes 101..300")


def visible_mc_control_update_values():
    # Episode (s=0, a=1, r=1), (s=0, a=1, r=2), end, gamma = 0.5: G_0 = 2, G_1 = 2, Q(0, 1) = 2.
    q, counts = np.zeros((2, 2)), np.zeros((2, 2), dtype=np.int64)
    mc_control_update(q, counts, Episode(observations=[0, 0, 1], actions=[1, 1], rewards=[1.0, 2.0]), 0.5)
    check_close(q, [[0, 2.0], [0, 0]], "Q after one episode")
    check_equal(counts, [[0, 2], [0, 0]], "N after one episode (every visit counts)")


def hidden_mc_control_update_values():
    q, counts = np.zeros((48, 4)), np.zeros((48, 4), dtype=np.int64)
    episode = Episode(observations=EXPECTED.observations, actions=EXPECTED.actions, rewards=EXPECTED.rewards)
    mc_control_update(q, counts, episode, 0.9)
    check_close(q, EXPECTED.q, "Q after 300 steps of a random episode of cliff walking, gamma = 0.9")
    check_equal(counts, EXPECTED.counts, "N after that episode")


def visible_glie_mc_control_random_walk():
    # On the random walk with gamma = 0.9 the best action is always right (1), worth
    # q*(s, right) = 0.9 ** (5 - s). After 400 GLIE episodes from C (state 3), Q(s, right)
    # must be close in states 3, 4 and 5, which a greedy-in-the-limit policy keeps visiting.
    env = StepBudget(gym.make("rlcourse/RandomWalk-v0"), limit=10_000, message="an episode never ended")
    run = glie_mc_control(env, 400, 0.9, np.random.default_rng(11))
    q = np.asarray(run.q, dtype=float)
    check_equal(q[3:6].argmax(axis=1), [1, 1, 1], "the greedy action in states 3, 4, 5")
    check_close(q[3:6, 1], [0.81, 0.9, 1.0], "Q(s, right) for s = 3, 4, 5", atol=0.05, rtol=0)
