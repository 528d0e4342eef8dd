"""Planted bugs and alternative answers for the chapter 7 exercises.

Each buggy or alternative function is the reference source with one edit (``_edit`` fails
loudly if the reference changed so that the edit no longer applies), or written out in full.
"""
from solutions import dyna, model_learning

from tests.submissions.editing import edit as _edit, source_of as _source


_PLUS_DIRECT = "    q_update(q, state, action, reward, next_state, terminated, alpha, gamma)\n    update_model("

BUGS = {
    # The model
    "model_keeps_the_first_observation": (
        {"update_model_entries"},
        _edit(dyna.update_model, "    model.reward[state, action] = reward\n",
              "    if model.tried[state, action]:\n        return\n    model.reward[state, action] = reward\n")),
    "model_forgets_terminated": (
        {"update_model_entries"},
        _edit(dyna.update_model, "    model.terminated[state, action] = terminated\n", "")),
    "model_not_marked_tried": (
        {"update_model_entries", "dyna_q_step_direct", "dyna_q_step_n_updates", "dyna_q_step_plans_from_model",
         "dyna_q_plus_planning_bonus"},
        _edit(dyna.update_model, "    model.tried[state, action] = True\n", "")),
    # Sampling
    "planning_from_a_pair_never_observed": (
        {"sample_previous_uniform", "dyna_q_step_n_updates", "dyna_q_step_plans_from_model"},
        _edit(dyna.sample_previous, "    state = int(states[rng.integers(states.size)])\n"
              "    actions = np.flatnonzero(model.tried[state])\n",
              "    state = int(rng.integers(model.tried.shape[0]))\n"
              "    actions = np.arange(model.tried.shape[1])\n")),
    "sampled_action_ignores_what_was_tried": (
        {"sample_previous_uniform", "dyna_q_step_plans_from_model"},
        _edit(dyna.sample_previous, "    actions = np.flatnonzero(model.tried[state])\n",
              "    actions = np.arange(model.tried.shape[1])\n")),
    "sampling_uniform_over_pairs": (
        {"sample_previous_uniform"},
        {"sample_previous": '''
def sample_previous(model, rng):
    """Uniform over the tried pairs (not over states first)."""
    pairs = np.argwhere(model.tried)
    state, action = pairs[rng.integers(len(pairs))]
    return int(state), int(action)
'''}),
    # Dyna-Q
    "direct_update_missing": (
        {"dyna_q_step_direct", "dyna_q_step_n_updates"},
        _edit(dyna.dyna_q_step, "    q_update(q, state, action, reward, next_state, terminated, alpha, gamma)\n"
              "    update_model(", "    update_model(")),
    "planning_with_the_real_transition": (
        {"dyna_q_step_plans_from_model"},
        _edit(dyna.dyna_q_step, "        q_update(q, s, a, model.reward[s, a], model.next_state[s, a], "
              "model.terminated[s, a],\n",
              "        q_update(q, state, action, reward, next_state, terminated,\n")),
    "direct_update_bootstraps_from_terminal_states": (
        {"dyna_q_step_direct"},
        _edit(dyna.dyna_q_step, "    q_update(q, state, action, reward, next_state, terminated, alpha, gamma)\n",
              "    q_update(q, state, action, reward, next_state, False, alpha, gamma)\n")),
    "one_planning_update_too_many": (
        {"dyna_q_step_direct", "dyna_q_step_n_updates"},
        _edit(dyna.dyna_q_step, "for _ in range(n):", "for _ in range(n + 1):")),
    "one_planning_update_too_few": (
        {"dyna_q_step_n_updates"},
        _edit(dyna.dyna_q_step, "for _ in range(n):", "for _ in range(n - 1):")),
    "planning_bootstraps_from_terminal_states": (
        {"dyna_q_step_plans_from_model"},
        _edit(dyna.dyna_q_step, "model.next_state[s, a], model.terminated[s, a],",
              "model.next_state[s, a], False,")),
    # Dyna-Q+
    "bonus_without_square_root": (
        {"planning_reward_values", "dyna_q_plus_planning_bonus"},
        _edit(dyna.planning_reward, "kappa * np.sqrt(tau)", "kappa * tau")),
    "kappa_inside_the_square_root": (
        {"planning_reward_values"},
        _edit(dyna.planning_reward, "kappa * np.sqrt(tau)", "np.sqrt(kappa * tau)")),
    "bonus_added_to_real_rewards_instead": (
        {"dyna_q_plus_real_reward", "dyna_q_plus_planning_bonus"},
        {"dyna_q_plus_step": _source(dyna.dyna_q_plus_step)
         .replace(_PLUS_DIRECT, "    bonus = kappa * np.sqrt(model.steps - model.last_tried[state, action])\n"
                  "    q_update(q, state, action, reward + bonus, next_state, terminated, alpha, gamma)\n"
                  "    update_model(")
         .replace("q_update(q, s, a, planning_reward(model, s, a, kappa),", "q_update(q, s, a, model.reward[s, a],")}),
    "bonus_added_to_real_and_planning_rewards": (
        {"dyna_q_plus_real_reward"},
        _edit(dyna.dyna_q_plus_step, _PLUS_DIRECT,
              "    bonus = kappa * np.sqrt(model.steps - model.last_tried[state, action])\n"
              "    q_update(q, state, action, reward + bonus, next_state, terminated, alpha, gamma)\n"
              "    update_model(")),
    "tau_not_reset_on_a_visit": (
        {"dyna_q_plus_clock", "dyna_q_plus_planning_bonus"},
        _edit(dyna.dyna_q_plus_step, "    model.last_tried[state, action] = model.steps\n", "")),
    "tau_counted_in_episodes": (
        {"dyna_q_plus_clock", "dyna_q_plus_planning_bonus"},
        _edit(dyna.dyna_q_plus_step, "    model.steps += 1\n", "    model.steps += int(terminated)\n")),
    "clock_restarts_every_episode": (
        {"dyna_q_plus_clock"},
        _edit(dyna.dyna_q_plus_step, "    model.steps += 1\n",
              "    model.steps += 1\n    if terminated:\n        model.steps = 0\n")),
    "plus_plans_only_tried_actions": (
        {"dyna_q_plus_planning_bonus"},
        _edit(dyna.dyna_q_plus_step, "        a = int(rng.integers(n_actions))\n",
              "        a = int(rng.choice(np.flatnonzero(model.tried[s])))\n")),
    # Certainty equivalence
    "model_rows_that_do_not_sum_to_one": (
        {"ml_model_probabilities"},
        _edit(dyna.maximum_likelihood_model, "counts / np.maximum(visits, 1)[:, :, None]",
              "counts / np.maximum(counts.sum(axis=(1, 2))[:, None, None], 1)")),
    "division_by_zero_for_unvisited_pairs": (
        {"ml_model_unvisited", "ml_model_rewards"},
        {"maximum_likelihood_model": '''
def maximum_likelihood_model(counts, reward_sums):
    """Divides by N(s, a) everywhere: 0 / 0 for pairs never tried."""
    counts = np.asarray(counts, dtype=float)
    visits = counts.sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return counts / visits[:, :, None], np.asarray(reward_sums, dtype=float) / visits
'''}),
    "unvisited_rows_left_empty": (
        {"ml_model_unvisited"},
        _edit(dyna.maximum_likelihood_model, "[:, :, None] + stay", "[:, :, None]")),
    "reward_sums_not_averaged": (
        {"ml_model_rewards"},
        _edit(dyna.maximum_likelihood_model, "R = reward_sums / np.maximum(visits, 1)", "R = np.asarray(reward_sums)")),
    "terminal_states_not_terminal_in_the_model": (
        {"certainty_equivalence_plan"},
        _edit(dyna.certainty_equivalence, "FiniteMDP(P, R, terminal, gamma)",
              "FiniteMDP(P, R, np.zeros(len(terminal), dtype=bool), gamma)")),
    # The torch model
    "network_target_is_next_state_not_change": (
        {"dynamics_loss_value"},
        _edit(model_learning.dynamics_loss, "torch.cat([next_obs - obs,", "torch.cat([next_obs,")),
    "loss_summed_not_averaged": (
        {"dynamics_loss_value"},
        _edit(model_learning.dynamics_loss, "torch.mean((prediction - target) ** 2)",
              "torch.sum((prediction - target) ** 2)")),
    "prediction_is_the_change_not_the_next_state": (
        {"predict_next_values"},
        _edit(model_learning.predict_next, "return obs + out[:, :3], out[:, 3]",
              "return out[:, :3], out[:, 3]")),
    "reward_read_from_the_first_output": (
        {"predict_next_values"},
        _edit(model_learning.predict_next, "return obs + out[:, :3], out[:, 3]",
              "return obs + out[:, 1:], out[:, 0]")),
}

ALTERNATIVES = {
    "loops_and_other_draw_orders": {
        "sample_previous": '''
def sample_previous(model, rng):
    """Draws the action's random number first, and picks by rng.choice."""
    u = rng.random()
    observed = [s for s in range(model.tried.shape[0]) if model.tried[s].any()]
    state = int(rng.choice(observed))
    actions = [a for a in range(model.tried.shape[1]) if model.tried[state, a]]
    return state, int(actions[min(int(u * len(actions)), len(actions) - 1)])
''',
        "dyna_q_step": '''
def dyna_q_step(q, model, state, action, reward, next_state, terminated, n, alpha, gamma, rng):
    """Model first, then the direct update written out, then planning in a while loop."""
    update_model(model, state, action, reward, next_state, terminated)
    target = reward if terminated else reward + gamma * q[next_state].max()
    q[state, action] = q[state, action] + alpha * (target - q[state, action])
    done = 0
    while done < n:
        s, a = sample_previous(model, rng)
        r, s2 = model.reward[s, a], model.next_state[s, a]
        target = r if model.terminated[s, a] else r + gamma * q[s2].max()
        q[s, a] += alpha * (target - q[s, a])
        done += 1
''',
        "planning_reward": '''
def planning_reward(model, state, action, kappa):
    """tau ** 0.5."""
    return float(model.reward[state][action]) + kappa * (model.steps - int(model.last_tried[state][action])) ** 0.5
''',
        "dyna_q_plus_step": '''
def dyna_q_plus_step(q, model, state, action, reward, next_state, terminated, n, alpha, gamma,
                     kappa, rng):
    """Clock first; the pair (state, action) of each planning update as one draw of s * A + a."""
    model.steps = model.steps + 1
    model.last_tried[state, action] = model.steps
    update_model(model, state, action, reward, next_state, terminated)
    q_update(q, state, action, reward, next_state, terminated, alpha, gamma)
    n_actions = q.shape[1]
    observed = [s for s in range(q.shape[0]) if model.tried[s].any()]
    for _ in range(n):
        code = int(rng.integers(len(observed) * n_actions))
        s, a = observed[code // n_actions], code % n_actions
        r = planning_reward(model, s, a, kappa)
        q_update(q, s, a, r, model.next_state[s, a], model.terminated[s, a], alpha, gamma)
''',
        "maximum_likelihood_model": '''
def maximum_likelihood_model(counts, reward_sums):
    """Loops over pairs."""
    counts = np.asarray(counts, dtype=float)
    n_states, n_actions, _ = counts.shape
    P = np.zeros(counts.shape)
    R = np.zeros((n_states, n_actions))
    for s in range(n_states):
        for a in range(n_actions):
            total = counts[s, a].sum()
            if total == 0:
                P[s, a, s] = 1.0
            else:
                P[s, a] = counts[s, a] / total
                R[s, a] = reward_sums[s][a] / total
    return P, R
''',
        "certainty_equivalence": '''
def certainty_equivalence(P, R, terminal, gamma, theta=1e-10):
    """The same, with keyword arguments."""
    mdp = FiniteMDP(P=P, R=R, terminal=np.asarray(terminal, dtype=bool), gamma=gamma)
    v, pi, n_sweeps = value_iteration(mdp, theta=theta)
    return v, pi
''',
        "dynamics_loss": '''
def dynamics_loss(net, obs, actions, next_obs, rewards):
    """torch.nn.functional.mse_loss on the two parts, weighted by their sizes."""
    out = net(torch.cat((obs, actions), dim=-1))
    delta_loss = torch.nn.functional.mse_loss(out[:, :3], next_obs - obs)
    reward_loss = torch.nn.functional.mse_loss(out[:, 3], rewards)
    return (3 * delta_loss + reward_loss) / 4
''',
        "predict_next": '''
def predict_next(net, obs, actions):
    """Splits the output with torch.split."""
    delta, reward = torch.split(net(torch.hstack([obs, actions])), [3, 1], dim=1)
    return obs + delta, reward.squeeze(1)
''',
    },
}
