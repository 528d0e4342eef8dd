"""Chapter 7 exercises: the tabular model, Dyna-Q, Dyna-Q+, certainty equivalence, a torch model."""
import numpy as np
import torch

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import dp, dyna, model_learning as ml, td_control

torch.set_num_threads(1)


def _random_transitions(seed, n, n_states, n_actions):
    rng = np.random.default_rng(seed)
    return [(int(rng.integers(n_states)), int(rng.integers(n_actions)), round(float(rng.normal()), 2),
             int(rng.integers(n_states)), bool(rng.random() < 0.3)) for _ in range(n)]


def _update_model_cases():
    """Thirty transitions on a 6 x 3 model, some pairs seen twice with other outcomes."""
    transitions = _random_transitions(50, 30, 6, 3)
    model = dyna.TabularModel.empty(6, 3)
    for t in transitions:
        dyna.update_model(model, *t)
    return {"transitions": transitions, "reward": model.reward, "next_state": model.next_state,
            "terminated": model.terminated, "tried": model.tried}


# Tried pairs of the hidden sampling test (8 states, 4 actions): states 1, 4, 6 observed.
SAMPLE_TRIED = [(1, 0), (1, 3), (4, 0), (4, 1), (4, 2), (4, 3), (6, 2)]


def _sample_cases():
    """P(pair) = 1 / (3 observed states * actions tried in its state), as s * 4 + a codes."""
    per_state = {s: sum(1 for t, _ in SAMPLE_TRIED if t == s) for s, _ in SAMPLE_TRIED}
    return {"tried_pairs": SAMPLE_TRIED,
            "p_1_3": 1 / (3 * per_state[1]), "p_4_2": 1 / (3 * per_state[4]), "p_6_2": 1 / (3 * per_state[6])}


def _direct_cases():
    """Ten real transitions with n = 0 from random Q tables: Q and the model afterwards."""
    rng = np.random.default_rng(51)
    tables = rng.normal(size=(10, 5, 3)).round(2)
    transitions = _random_transitions(52, 10, 5, 3)
    after, rewards, tried = [], [], []
    for table, t in zip(tables, transitions):
        q, model = table.copy(), dyna.TabularModel.empty(5, 3)
        dyna.dyna_q_step(q, model, *t, 0, 0.3, 0.8, np.random.default_rng(0))
        after.append(q)
        rewards.append(model.reward.copy())
        tried.append(model.tried.copy())
    return {"tables": tables, "direct_transitions": transitions, "after": np.array(after),
            "model_rewards": np.array(rewards), "model_tried": np.array(tried)}


def _count_cases():
    """One pair into a terminal state, reward 2, alpha 0.2: Q = 2 (1 - 0.8^(1 + n))."""
    ns = [2, 4, 9, 30]
    return {"ns": ns, "q_after_n": [2 * (1 - 0.8 ** (1 + n)) for n in ns]}


# The model of the hidden planning test: (s, a) -> (r, s', terminated). State 5 is terminal,
# and Q holds a non-zero row there that a correct update never reads.
PLAN_MODEL = [(0, 0, 1.0, 1, False), (1, 0, 2.0, 5, True), (1, 1, -1.0, 5, True), (2, 1, 0.5, 0, False)]


def _plan_cases():
    q = np.zeros((6, 2))
    q[5] = [7.0, 7.0]
    model = dyna.TabularModel.empty(6, 2)
    for t in PLAN_MODEL:
        dyna.update_model(model, *t)
    # alpha = 1: after enough planning updates Q is the model's fixed point whatever the order.
    dyna.dyna_q_step(q, model, 3, 0, 0.0, 2, False, 400, 1.0, 0.9, np.random.default_rng(53))
    return {"plan_model": PLAN_MODEL, "planned_q": q}


def _planning_reward_cases():
    rng = np.random.default_rng(54)
    model = dyna.TabularModel.empty(5, 3)
    model.reward[:] = rng.normal(size=(5, 3)).round(2)
    model.last_tried[:] = rng.integers(0, 40, size=(5, 3))
    model.steps = 57
    pairs = [(s, a) for s in range(5) for a in range(3)]
    return {"bonus_rewards": model.reward, "bonus_last": model.last_tried,
            "bonus_values": [dyna.planning_reward(model, s, a, 0.03) for s, a in pairs]}


# Real steps of the clock test: (s, a, r, s', terminated), an episode ending at the third one.
CLOCK_STEPS = [(0, 1, 0.0, 1, False), (1, 1, 0.0, 2, False), (2, 0, 1.0, 3, True),
               (0, 1, 0.0, 1, False), (1, 0, 0.0, 0, False)]


def _clock_cases():
    model, q = dyna.TabularModel.empty(4, 2), np.zeros((4, 2))
    for t in CLOCK_STEPS:
        dyna.dyna_q_plus_step(q, model, *t, 0, 0.5, 0.9, 0.1, np.random.default_rng(0))
    return {"clock_steps": CLOCK_STEPS, "steps_after": model.steps, "last_after": model.last_tried}


def _bonus_cases():
    """gamma = 0, alpha = 1: each planned Q(s, a) is its planning reward, in any order."""
    model, q = dyna.TabularModel.empty(5, 3), np.full((5, 3), -3.0)
    for t in [(0, 1, 0.5, 2, False), (2, 2, 1.0, 4, True)]:
        dyna.update_model(model, *t)
    model.steps, model.last_tried[0, 1], model.last_tried[2, 2] = 20, 11, 16
    dyna.dyna_q_plus_step(q, model, 2, 0, 0.0, 0, False, 300, 1.0, 0.0, 1.0, np.random.default_rng(55))
    return {"bonus_q": q}


def _ml_cases():
    rng = np.random.default_rng(56)
    counts = rng.integers(0, 4, size=(5, 3, 5)) * (rng.random((5, 3, 1)) < 0.7)
    counts[1, 2], counts[3, 0] = [0, 0, 1, 0, 0], [0, 0, 0, 0, 1]  # pairs seen once
    sums = (rng.normal(size=(5, 3)) * counts.sum(axis=2)).round(2)
    P, R = dyna.maximum_likelihood_model(counts, sums)
    unvisited = counts.sum(axis=2) == 0
    return {"counts": counts.tolist(), "sums": sums.tolist(), "R": R, "R_unvisited": R[unvisited], "unvisited": unvisited, "P_visited": P[~unvisited],
            "P_unvisited": P[unvisited]}


def _ce_cases():
    """Counts of 3000 random transitions of slippery FrozenLake (also out of terminal states)."""
    import gymnasium as gym
    from rlcourse.envs.tabular import from_toy_text
    mdp = from_toy_text(gym.make("FrozenLake-v1", is_slippery=True), gamma=0.9)
    rng = np.random.default_rng(57)
    s, a = rng.integers(16, size=3000), rng.integers(4, size=3000)
    s2 = np.array([rng.choice(16, p=mdp.P[i, j]) for i, j in zip(s, a)])
    rewards = np.where(mdp.terminal[s], 0.5, mdp.R[s, a])  # the terminal states' rows are ignored
    counts, sums = dyna.count_transitions(16, 4, s, a, rewards, s2)
    P, R = dyna.maximum_likelihood_model(counts, sums)
    v, pi = dyna.certainty_equivalence(P, R, mdp.terminal, 0.9)
    return {"lake_P": P, "lake_R": R, "lake_terminal": mdp.terminal, "lake_v": v,
            "lake_greedy": pi.argmax(axis=1)}


def _torch_batch(seed, size):
    generator = torch.Generator().manual_seed(seed)
    obs = torch.rand(size, 3, generator=generator) * 2 - 1
    actions = torch.rand(size, 1, generator=generator) * 4 - 2
    next_obs = obs + 0.1 * torch.rand(size, 3, generator=generator)
    rewards = -torch.rand(size, generator=generator) * 5
    return obs, actions, next_obs, rewards


def _loss_cases():
    net = ml.dynamics_net(16, seed=3)
    batch = _torch_batch(58, 32)
    loss = ml.dynamics_loss(net, *batch)
    loss.backward()
    return {"loss": float(loss.item()), "bias_grad": net[4].bias.grad.double().numpy()}


def _predict_cases():
    net = ml.dynamics_net(16, seed=4)
    obs, actions, _, _ = _torch_batch(59, 20)
    with torch.no_grad():
        next_obs, rewards = ml.predict_next(net, obs, actions)
    return {"predicted_obs": next_obs.double().numpy(), "predicted_rewards": rewards.double().numpy()}


ASSIGNMENT = Assignment("ch07_mbrl", [
    introduction("Chapter 7 exercises: model-based RL, Dyna-Q and learned models", """
        Use only the random generator `rng` that you are given. States and actions are ints;
        the tabular model is a `TabularModel` of arrays of shape (S, A), changed in place. In the
        torch part, tensors are float32 and batches come first.
    """),
    Code("""
        from dataclasses import dataclass, field

        import numpy as np
        import gymnasium as gym
        import torch

        import rlcourse  # registers the course environments
        from rlcourse.checks import check_between, check_close, check_equal, check_share
        from rlcourse.envs.tabular import FiniteMDP

        torch.set_num_threads(1)
    """, "setup"),
    Markdown("""
        The model and the Q-learning update come given. An action that was never tried in a
        state is modelled as leading back to that state with reward 0 (`TabularModel.empty`);
        `tried` says which pairs were really seen.
    """),
    Given((dyna.TabularModel, dyna.q_update, td_control.epsilon_greedy_action), "given_model"),
    Markdown("""
        ## 1. Learning the model

        In a deterministic environment the model of a pair is simply what happened the last time
        it was tried: step (e) of tabular Dyna-Q, $Model(S, A) \\leftarrow R, S'$.
    """),
    Exercise(dyna.update_model),
    Test("update_model_entries", 1, visible="""
        # The same pair twice: the second observation replaces the first.
        model = TabularModel.empty(3, 2)
        update_model(model, 1, 0, 0.5, 2, True)
        update_model(model, 1, 0, -1.0, 0, False)
        check_close(model.reward, [[0, 0], [-1.0, 0], [0, 0]], "model.reward after two updates of (1, 0)")
        check_equal(model.next_state, [[0, 0], [0, 1], [2, 2]], "model.next_state (untried pairs lead back)")
        check_equal(model.terminated, [[0, 0], [0, 0], [0, 0]], "model.terminated after the second update")
        check_equal(model.tried, [[0, 0], [1, 0], [0, 0]], "model.tried")
    """, hidden="""
        model = TabularModel.empty(6, 3)
        for t in $transitions:
            update_model(model, *t)
        check_close(model.reward, $reward, "model.reward after 30 random transitions")
        check_equal(model.next_state, $next_state, "model.next_state after 30 random transitions")
        check_equal(model.terminated, $terminated, "model.terminated after 30 random transitions")
        check_equal(model.tried, $tried, "model.tried after 30 random transitions")
        check_equal([model.steps, int(np.abs(model.last_tried).sum())], [0, 0],
                    "model.steps and model.last_tried (update_model leaves the Dyna-Q+ clock alone)")
    """, expected=_update_model_cases),
    Markdown("""
        ## 2. Planning from what was seen

        Step (f) draws a random previously observed state, then a random action previously taken
        in it. Uniform over states first, then over that state's tried actions.
    """),
    Exercise(dyna.sample_previous),
    Test("sample_previous_uniform", 2, visible="""
        # Observed: state 0 (actions 0, 1, 2 tried) and state 2 (action 1). State 2 is drawn half
        # the time, and each of state 0's actions a sixth of the time.
        model = TabularModel.empty(4, 3)
        for s, a in [(0, 0), (0, 1), (0, 2), (2, 1)]:
            model.tried[s, a] = True
        rng = np.random.default_rng(1)
        draws = np.array([sample_previous(model, rng) for _ in range(3000)])
        assert model.tried[draws[:, 0], draws[:, 1]].all(), "sample_previous returned a pair never tried"
        check_share(draws[:, 0] * 3 + draws[:, 1], 7, 0.5, "how often (2, 1) was drawn")
        check_share(draws[:, 0] * 3 + draws[:, 1], 0, 1 / 6, "how often (0, 0) was drawn")
    """, hidden="""
        model = TabularModel.empty(8, 4)
        for s, a in $tried_pairs:
            model.tried[s, a] = True
        rng = np.random.default_rng(61)
        draws = np.array([sample_previous(model, rng) for _ in range(4000)])
        check_close(np.mean(model.tried[draws[:, 0], draws[:, 1]]), 1.0,
                    "the share of 4000 draws that were pairs tried before")
        codes = draws @ [4, 1]
        check_share(codes, 7, $p_1_3, "how often one pair of a state with two tried actions was drawn")
        check_share(codes, 18, $p_4_2, "how often one pair of a state with four tried actions was drawn")
        check_share(codes, 26, $p_6_2, "how often the pair of a state with one tried action was drawn")
    """, expected=_sample_cases),
    Markdown("""
        ## 3. One step of tabular Dyna-Q

        After a real transition: (d) the direct Q-learning update, (e) the model update, (f) $n$
        planning updates from pairs drawn by `sample_previous`, each with the model's $R$, $S'$
        and terminated flag. Use `q_update` for every update.
    """),
    Exercise(dyna.dyna_q_step),
    Test("dyna_q_step_direct", 1, visible="""
        # n = 0: only the direct update. Q(0, 1) = 0 + 0.5 * (1 + 0.9 * max(0.5, 2) - 0) = 1.4
        q, model = np.array([[0.0, 0.0], [0.0, 0.0], [0.5, 2.0]]), TabularModel.empty(3, 2)
        dyna_q_step(q, model, 0, 1, 1.0, 2, False, 0, 0.5, 0.9, np.random.default_rng(0))
        check_close(q, [[0, 1.4], [0, 0], [0.5, 2.0]], "Q after one real step with n = 0")
        check_equal(model.tried, [[0, 1], [0, 0], [0, 0]], "model.tried after that step")
    """, hidden="""
        after, rewards, tried = [], [], []
        for table, t in zip($tables, $direct_transitions):
            q, model = np.array(table), TabularModel.empty(5, 3)
            dyna_q_step(q, model, *t, 0, 0.3, 0.8, np.random.default_rng(0))
            after.append(q)
            rewards.append(model.reward.copy())
            tried.append(model.tried.copy())
        check_close(after, $after, "Q after one real step with n = 0 (random tables and transitions)")
        check_close(rewards, $model_rewards, "the model's rewards after that step")
        check_equal(tried, $model_tried, "the model's tried pairs after that step")
    """, expected=_direct_cases),
    Test("dyna_q_step_n_updates", 2, visible="""
        # One pair, reward 1 into a terminal state, alpha 0.5: the direct update and n planning
        # updates all move Q(0, 0) halfway to 1, so Q(0, 0) = 1 - 0.5 ** (1 + n).
        for n in (1, 3):
            q, model = np.zeros((2, 1)), TabularModel.empty(2, 1)
            dyna_q_step(q, model, 0, 0, 1.0, 1, True, n, 0.5, 0.9, np.random.default_rng(n))
            check_close(q[0, 0], 1 - 0.5 ** (1 + n), f"Q(0, 0) after one real step with n = {n}")
    """, hidden="""
        results = []
        for n in $ns:
            q, model = np.zeros((2, 1)), TabularModel.empty(2, 1)
            dyna_q_step(q, model, 0, 0, 2.0, 1, True, n, 0.2, 0.9, np.random.default_rng(n))
            results.append(q[0, 0])
        check_close(results, $q_after_n, "Q(0, 0) after one real step with several n (reward 2, alpha 0.2)")
    """, expected=_count_cases),
    Test("dyna_q_step_plans_from_model", 2, visible="""
        # (0, 0) was seen paying 10; now (1, 0) pays 0. Forty planning updates from the model
        # bring Q(0, 0) back near 10; repeating the real transition would leave it at 5.
        q, model = np.zeros((3, 1)), TabularModel.empty(3, 1)
        dyna_q_step(q, model, 0, 0, 10.0, 2, True, 0, 0.5, 0.9, np.random.default_rng(0))
        dyna_q_step(q, model, 1, 0, 0.0, 2, True, 40, 0.5, 0.9, np.random.default_rng(0))
        check_between(q[0, 0], 9.9, 10.0, "Q(0, 0) after planning")
        check_close(q[1, 0], 0.0, "Q(1, 0), whose only outcome is reward 0 into a terminal state")
    """, hidden="""
        # A model of four pairs (state 5 terminal, its Q row 7), then a real step (3, 0) -> 2 with
        # 400 planning updates and alpha = 1: Q ends at the model's fixed point, in any order.
        q, model = np.zeros((6, 2)), TabularModel.empty(6, 2)
        q[5] = 7.0
        for s, a, r, s2, done in $plan_model:
            model.reward[s, a], model.next_state[s, a], model.terminated[s, a], model.tried[s, a] = r, s2, done, True
        dyna_q_step(q, model, 3, 0, 0.0, 2, False, 400, 1.0, 0.9, np.random.default_rng(62))
        check_close(q, $planned_q, "Q after 400 planning updates with alpha = 1")
    """, expected=_plan_cases),
    Markdown("""
        ## 4. Dyna-Q+

        Dyna-Q+ plans with the reward $r + \\kappa \\sqrt{\\tau}$, where $\\tau(s, a)$ is the number
        of real time steps since $(s, a)$ was last tried. In our variant the bonus enters the
        *planning* updates only, and planning may choose any action of an observed state: an
        action never tried there leads back to the same state with reward 0 (the model's
        default), with $\\tau$ counted from step 0. `model.steps` counts real steps across
        episodes and `model.last_tried[s, a]` is the value of `model.steps` just after the last
        try, so a pair just tried has $\\tau = 0$.
    """),
    Exercise(dyna.planning_reward),
    Test("planning_reward_values", 1, visible="""
        # tau = 9 - 5 = 4: 0.5 + 0.1 * sqrt(4) = 0.7; a pair never tried: 0 + 0.1 * sqrt(9) = 0.3
        model = TabularModel.empty(2, 2)
        model.reward[0, 1], model.last_tried[0, 1], model.steps = 0.5, 5, 9
        check_close(planning_reward(model, 0, 1, 0.1), 0.7, "planning_reward(model, 0, 1, 0.1)")
        check_close(planning_reward(model, 1, 0, 0.1), 0.3, "planning_reward of a pair never tried")
    """, hidden="""
        model = TabularModel.empty(5, 3)
        model.reward[:], model.last_tried[:], model.steps = $bonus_rewards, $bonus_last, 57
        check_close([planning_reward(model, s, a, 0.03) for s in range(5) for a in range(3)], $bonus_values,
                    "planning_reward(model, s, a, 0.03) for every pair of a model at step 57")
    """, expected=_planning_reward_cases),
    Exercise(dyna.dyna_q_plus_step),
    Test("dyna_q_plus_real_reward", 1, visible="""
        # A pair untried for 16 steps, n = 0: the real update uses the real reward 1 alone,
        # Q(0, 1) = 0.5 * 1 = 0.5 (with the bonus it would be 0.5 * (1 + 2 * 4) = 4.5).
        q, model = np.zeros((2, 2)), TabularModel.empty(2, 2)
        model.steps = 16
        dyna_q_plus_step(q, model, 0, 1, 1.0, 1, True, 0, 0.5, 0.9, 2.0, np.random.default_rng(0))
        check_close(q, [[0, 0.5], [0, 0]], "Q after one real step of Dyna-Q+ with n = 0")
    """, hidden="""
        q, model = np.zeros((3, 2)), TabularModel.empty(3, 2)
        model.steps = 25
        dyna_q_plus_step(q, model, 2, 0, -1.0, 1, False, 0, 0.4, 0.9, 0.3, np.random.default_rng(0))
        dyna_q_plus_step(q, model, 1, 1, 2.0, 0, True, 0, 0.4, 0.9, 0.3, np.random.default_rng(0))
        check_close(q, [[0, 0], [0, 0.8], [-0.4, 0]], "Q after two real steps of Dyna-Q+ with n = 0")
    """),
    Test("dyna_q_plus_clock", 2, visible="""
        # Three real steps (n = 0), the episode ends at the second: the clock counts steps, and
        # each pair tried gets last_tried = the step count just after it.
        q, model = np.zeros((3, 2)), TabularModel.empty(3, 2)
        for s, a, r, s2, done in [(0, 1, 0.0, 1, False), (1, 0, 1.0, 2, True), (0, 1, 0.0, 1, False)]:
            dyna_q_plus_step(q, model, s, a, r, s2, done, 0, 0.5, 0.9, 0.1, np.random.default_rng(0))
        check_equal(model.steps, 3, "model.steps after three real steps")
        check_equal(model.last_tried, [[0, 3], [2, 0], [0, 0]], "model.last_tried after three real steps")
    """, hidden="""
        q, model = np.zeros((4, 2)), TabularModel.empty(4, 2)
        for t in $clock_steps:
            dyna_q_plus_step(q, model, *t, 0, 0.5, 0.9, 0.1, np.random.default_rng(0))
        check_equal(model.steps, $steps_after, "model.steps after five real steps over two episodes")
        check_equal(model.last_tried, $last_after, "model.last_tried after those five steps")
    """, expected=_clock_cases),
    Test("dyna_q_plus_planning_bonus", 2, visible="""
        # gamma = 0 and alpha = 1: each planned Q(s, a) becomes its planning reward. Only state 0
        # was observed (action 1, at step 1 of 5 so far): with n = 100, both actions get planned,
        # Q(0, 0) = 0 + 1 * sqrt(5) (never tried) and Q(0, 1) = 1 + 1 * sqrt(0) (kappa = 1).
        q, model = np.full((2, 2), -1.0), TabularModel.empty(2, 2)
        model.steps = 4
        dyna_q_plus_step(q, model, 0, 1, 1.0, 1, False, 100, 1.0, 0.0, 1.0, np.random.default_rng(2))
        check_close(q, [[np.sqrt(5), 1.0], [-1.0, -1.0]], "Q after one step of Dyna-Q+ with n = 100")
    """, hidden="""
        q, model = np.full((5, 3), -3.0), TabularModel.empty(5, 3)
        model.reward[0, 1], model.next_state[0, 1], model.tried[0, 1] = 0.5, 2, True
        model.reward[2, 2], model.next_state[2, 2], model.terminated[2, 2], model.tried[2, 2] = 1.0, 4, True, True
        model.steps, model.last_tried[0, 1], model.last_tried[2, 2] = 20, 11, 16
        dyna_q_plus_step(q, model, 2, 0, 0.0, 0, False, 300, 1.0, 0.0, 1.0, np.random.default_rng(63))
        check_close(q, $bonus_q, "Q after a step of Dyna-Q+ with 300 planning updates, gamma = 0, kappa = 1")
    """, expected=_bonus_cases),
    Markdown("""
        ## 5. Certainty equivalence

        In a stochastic MDP the maximum-likelihood model is the empirical distribution of what
        followed each pair: $\\hat P(s' \\mid s, a) = N(s, a, s') / N(s, a)$ and
        $\\hat R(s, a)$ the mean reward seen. Planning with it as if it were true is *certainty
        equivalence*: here with chapter 3's value iteration (given), on the model's arrays.
    """),
    Given((dp.q_from_v, dp.greedy_actions, dp.greedy_policy, dp.value_iteration), "given_dp"),
    Exercise(dyna.maximum_likelihood_model),
    Test("ml_model_probabilities", 1, visible="""
        # (0, 0) was followed by state 0 once and state 1 three times: P = 0.25, 0.75.
        counts = np.zeros((2, 2, 2), dtype=np.int64)
        counts[0, 0], counts[1, 0], counts[1, 1] = [1, 3], [2, 2], [0, 5]
        P, R = maximum_likelihood_model(counts, np.zeros((2, 2)))
        check_close(P[0, 0], [0.25, 0.75], "P(. | 0, 0)")
        check_close(P[1], [[0.5, 0.5], [0, 1]], "P(. | 1, a) for both actions")
    """, hidden="""
        P, R = maximum_likelihood_model($counts, $sums)
        check_close(np.asarray(P)[~np.array($unvisited)], $P_visited,
                    "P(. | s, a) of the visited pairs of random counts")
    """, expected=_ml_cases),
    Test("ml_model_unvisited", 1, visible="""
        # Pair (0, 1) was never tried: it is modelled as staying in 0 with reward 0.
        counts = np.zeros((2, 2, 2), dtype=np.int64)
        counts[0, 0] = [1, 3]
        P, R = maximum_likelihood_model(counts, np.array([[2.0, 0.0], [0.0, 0.0]]))
        check_close(P[0, 1], [1.0, 0.0], "P(. | 0, 1) of a pair never tried")
        check_close(R[0, 1], 0.0, "R(0, 1) of a pair never tried")
    """, hidden="""
        P, R = maximum_likelihood_model($counts, $sums)
        check_close(np.asarray(P)[np.array($unvisited)], $P_unvisited,
                    "P(. | s, a) of the pairs never tried (random counts)")
        check_close(np.asarray(R)[np.array($unvisited)], $R_unvisited, "R(s, a) of the pairs never tried")
    """, expected=_ml_cases),
    Test("ml_model_rewards", 1, visible="""
        # Rewards 2 + 0 + 1 + 1 = 4 after four visits of (0, 0): R = 1.
        counts = np.zeros((2, 2, 2), dtype=np.int64)
        counts[0, 0] = [1, 3]
        P, R = maximum_likelihood_model(counts, np.array([[4.0, 0.0], [0.0, 0.0]]))
        check_close(R, [[1.0, 0], [0, 0]], "R(s, a), the mean reward of each pair")
    """, hidden="""
        P, R = maximum_likelihood_model($counts, $sums)
        check_close(R, $R, "R(s, a) of random counts and reward sums")
    """, expected=_ml_cases),
    Exercise(dyna.certainty_equivalence),
    Test("certainty_equivalence_plan", 2, visible="""
        # A learned two-state model: action 1 of state 0 ends the episode (state 1) with
        # probability 0.75 and expected reward 0.75, action 0 stays with reward 0, so
        # v(0) = 0.75 / (1 - 0.9 * 0.25). The terminal state 1 seemed to pay 1 when left, which
        # its value (0) must ignore.
        P = np.array([[[1.0, 0.0], [0.25, 0.75]], [[0.0, 1.0], [0.0, 1.0]]])
        R = np.array([[0.0, 0.75], [1.0, 1.0]])
        v, pi = certainty_equivalence(P, R, np.array([False, True]), 0.9)
        check_close(v, [0.75 / (1 - 0.9 * 0.25), 0.0], "v of the model")
        check_close(pi[0], [0, 1], "the greedy policy in state 0")
    """, hidden="""
        # The maximum-likelihood model of 3000 random transitions of slippery FrozenLake, some
        # out of terminal states.
        v, pi = certainty_equivalence($lake_P, $lake_R, $lake_terminal, 0.9)
        check_close(v, $lake_v, "v of the maximum-likelihood model of FrozenLake, gamma = 0.9")
        check_equal(np.argmax(np.asarray(pi), axis=1), $lake_greedy, "its greedy actions")
    """, expected=_ce_cases),
    Markdown("""
        ## 6. A learned dynamics model (torch)

        For Pendulum-v1, a small network $f_\\theta(s, a)$ predicts the change of the
        observation and the reward, $(s' - s, r)$, from $[s, a]$ (4 numbers). The predicted
        next observation is $s + f_\\theta(s, a)_{0:3}$ and the predicted reward
        $f_\\theta(s, a)_3$. Training minimises the mean squared error over the four outputs.
    """),
    Given((ml.dynamics_net,), "given_net"),
    Exercise(ml.dynamics_loss),
    Test("dynamics_loss_value", 2, visible="""
        # A network that outputs zeros: the loss is the mean of the squared targets [s' - s, r].
        net = torch.nn.Linear(4, 4)
        torch.nn.init.zeros_(net.weight)
        torch.nn.init.zeros_(net.bias)
        obs, actions = torch.tensor([[1.0, 0.0, 0.5]]), torch.tensor([[1.0]])
        next_obs, rewards = torch.tensor([[0.0, 1.0, 0.5]]), torch.tensor([-2.0])
        loss = dynamics_loss(net, obs, actions, next_obs, rewards)
        check_close(loss.item(), (1 + 1 + 0 + 4) / 4, "the loss of the zero network on one transition")
        loss.backward()
        check_close(net.bias.grad.tolist(), [0.5, -0.5, 0.0, 1.0], "d loss / d bias of the zero network")
    """, hidden="""
        net = dynamics_net(16, seed=3)
        generator = torch.Generator().manual_seed(58)
        obs = torch.rand(32, 3, generator=generator) * 2 - 1
        actions = torch.rand(32, 1, generator=generator) * 4 - 2
        next_obs = obs + 0.1 * torch.rand(32, 3, generator=generator)
        rewards = -torch.rand(32, generator=generator) * 5
        loss = dynamics_loss(net, obs, actions, next_obs, rewards)
        loss.backward()
        check_close(loss.item(), $loss, "the loss of a random network on a batch of 32", rtol=1e-4)
        check_close(net[4].bias.grad.tolist(), $bias_grad, "d loss / d (last layer's bias) on that batch",
                    atol=1e-6, rtol=1e-4)
    """, expected=_loss_cases),
    Exercise(ml.predict_next),
    Test("predict_next_values", 2, visible="""
        # A network with output bias (0.1, 0.2, 0.3, -1) and zero weights: s' = s + (0.1, 0.2, 0.3).
        net = torch.nn.Linear(4, 4)
        torch.nn.init.zeros_(net.weight)
        with torch.no_grad():
            net.bias[:] = torch.tensor([0.1, 0.2, 0.3, -1.0])
        next_obs, rewards = predict_next(net, torch.tensor([[1.0, 0.0, 0.5]]), torch.tensor([[0.3]]))
        check_close(next_obs.tolist(), [[1.1, 0.2, 0.8]], "the predicted next observation", rtol=1e-6, atol=1e-6)
        check_close(rewards.tolist(), [-1.0], "the predicted reward")
    """, hidden="""
        net = dynamics_net(16, seed=4)
        generator = torch.Generator().manual_seed(59)
        obs = torch.rand(20, 3, generator=generator) * 2 - 1
        actions = torch.rand(20, 1, generator=generator) * 4 - 2
        with torch.no_grad():
            next_obs, rewards = predict_next(net, obs, actions)
        check_close(next_obs.tolist(), $predicted_obs, "predicted next observations of a random network",
                    atol=1e-6, rtol=1e-5)
        check_close(rewards.tolist(), $predicted_rewards, "predicted rewards of a random network",
                    atol=1e-6, rtol=1e-5)
    """, expected=_predict_cases),
])
