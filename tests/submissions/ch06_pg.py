"""Planted bugs and alternative answers for the chapter 6 exercises.

Each buggy or alternative function is the reference source with one edit (``_edit`` fails
loudly if the reference changed so that the edit no longer applies), or written out in full.
"""
from solutions import actor_critic, ddpg, policy_gradient

from tests.submissions.editing import edit as _edit, source_of as _source


BUGS = {
    # Scores
    "softmax_log_prob_unstable": (
        {"softmax_log_prob_values"},
        _edit(policy_gradient.softmax_log_prob,
              "log_normaliser = top + np.log(np.exp(preferences - top[:, None]).sum(axis=1))",
              "log_normaliser = np.log(np.exp(preferences).sum(axis=1))")),
    "softmax_score_sign_flipped": (  # the corridor's updates use softmax_score too
        {"softmax_score_values", "reinforce_update_values", "reinforce_baseline_values", "reinforce_corridor_learns"},
        _edit(policy_gradient.softmax_score, "return features[np.arange(len(actions)), actions] - expected",
              "return expected - features[np.arange(len(actions)), actions]")),
    "expectation_over_two_actions_only": (  # right for the corridor's two actions, wrong for four
        {"softmax_score_values"},
        _edit(policy_gradient.softmax_score, 'expected = np.einsum("na,nad->nd", probabilities, features)',
              'expected = np.einsum("na,nad->nd", probabilities[:, :2], features[:, :2])')),
    "gaussian_log_prob_without_normaliser": (
        {"gaussian_log_prob_values"},
        _edit(policy_gradient.gaussian_log_prob, "- log_std - 0.5 * np.log(2 * np.pi)", "- log_std")),
    "gaussian_log_prob_sigma_for_log_sigma": (
        {"gaussian_log_prob_values"},
        _edit(policy_gradient.gaussian_log_prob, "- log_std - 0.5 * np.log(2 * np.pi)",
              "- np.exp(log_std) - 0.5 * np.log(2 * np.pi)")),
    "gaussian_score_log_std_without_minus_one": (
        {"gaussian_score_values"},
        _edit(policy_gradient.gaussian_score, "d_log_std = (actions - mean) ** 2 / variance - 1.0",
              "d_log_std = (actions - mean) ** 2 / variance")),
    # Returns and REINFORCE
    "returns_run_across_episode_ends": (
        {"returns_to_go_values"},
        _edit(policy_gradient.returns_to_go, "future = rewards[t] + gamma * (0.0 if ends[t] else future)",
              "future = rewards[t] + gamma * future")),
    "full_return_where_reward_to_go_asked": (
        {"returns_to_go_values", "reinforce_update_values", "reinforce_baseline_values"},
        {"returns_to_go": '''
def returns_to_go(rewards, episode_ends, gamma):
    """Every step gets its episode's whole return G_0 (the trajectory estimator's weight)."""
    rewards = np.asarray(rewards, dtype=float)
    ends = np.asarray(episode_ends, dtype=bool)
    returns = np.zeros_like(rewards)
    start = 0
    for end in np.flatnonzero(ends):
        episode = rewards[start:end + 1]
        returns[start:end + 1] = np.sum(episode * gamma ** np.arange(len(episode)))
        start = end + 1
    return returns
'''}),
    "reinforce_without_gamma_t": (
        {"reinforce_update_values"},
        _edit(policy_gradient.reinforce_update, "discounts = gamma ** np.arange(len(actions))",
              "discounts = np.ones(len(actions))")),
    "baseline_indexed_by_the_action": (
        {"reinforce_baseline_values", "reinforce_corridor_learns"},
        {"reinforce_baseline_update": _source(policy_gradient.reinforce_baseline_update)
         .replace("for t, state in enumerate(states):", "for t, state in enumerate(actions):")}),
    "baseline_discount_one_step_late": (  # the corridor is undiscounted: only gamma < 1 shows it
        {"reinforce_baseline_values"},
        _edit(policy_gradient.reinforce_baseline_update, "discounts = gamma ** np.arange(len(actions))",
              "discounts = gamma ** np.arange(1, len(actions) + 1)")),
    "corridor_theta_never_kept": (
        {"reinforce_corridor_learns"},
        _edit(policy_gradient.reinforce_corridor,
              "theta, w = reinforce_baseline_update(theta, w, states, actions, rewards, alpha_theta, alpha_w, gamma)",
              "_, w = reinforce_baseline_update(theta, w, states, actions, rewards, alpha_theta, alpha_w, gamma)")),
    # torch: REINFORCE and A2C
    "reinforce_loss_ascends_the_loss": (
        {"reinforce_loss_gradient"},
        _edit(actor_critic.reinforce_loss, "return -(weights * log_probs).sum() / n_episodes",
              "return (weights * log_probs).sum() / n_episodes")),
    "nstep_bootstraps_through_terminated": (
        {"nstep_returns_values", "a2c_update_learns"},
        _edit(actor_critic.nstep_returns, "future = rewards[t] + gamma * (~terminated[t]).to(rewards.dtype) * bootstrap",
              "future = rewards[t] + gamma * bootstrap")),
    "nstep_bootstraps_a_terminal_last_step": (
        {"nstep_returns_values"},
        _edit(actor_critic.nstep_returns, "gamma * (~terminated[t]).to(rewards.dtype) * bootstrap",
              "gamma * (~terminated[t] | (t == len(rewards) - 1)).to(rewards.dtype) * bootstrap")),
    "nstep_runs_past_a_truncation": (
        {"nstep_returns_values", "a2c_update_learns"},
        _edit(actor_critic.nstep_returns, "torch.where(truncated[t] | (t == len(rewards) - 1), next_values[t], future)",
              "next_values[t] if t == len(rewards) - 1 else future")),
    "a2c_advantage_not_detached": (
        {"a2c_critic_gradient", "a2c_update_learns"},
        _edit(actor_critic.a2c_loss, "advantages = (returns - values).detach()", "advantages = returns - values")),
    "a2c_log_prob_of_the_greedy_action": (
        {"a2c_actor_gradient", "a2c_update_learns"},
        _edit(actor_critic.a2c_loss, "taken = log_pi.gather(1, torch.as_tensor(actions).long().reshape(-1, 1)).squeeze(1)",
              "taken = log_pi.max(dim=1).values")),
    "a2c_entropy_sign_flipped": (
        {"a2c_actor_gradient"},
        _edit(actor_critic.a2c_loss, "return actor + value_coef * critic - entropy_coef * entropy",
              "return actor + value_coef * critic + entropy_coef * entropy")),
    "a2c_value_coef_ignored": (
        {"a2c_critic_gradient"},
        _edit(actor_critic.a2c_loss, "return actor + value_coef * critic", "return actor + critic")),
    "a2c_update_never_zeroes_gradients": (
        {"a2c_update_learns"},
        _edit(actor_critic.a2c_update, "    optimizer.zero_grad()\n", "")),
    # DDPG
    "ddpg_target_bootstraps_through_terminated": (
        {"ddpg_target_values", "ddpg_update_values"},
        _edit(ddpg.ddpg_target, "batch.rewards + gamma * (1.0 - batch.terminated) * next_q",
              "batch.rewards + gamma * next_q")),
    "ddpg_target_keeps_the_gradient": (
        {"ddpg_target_values"},
        {"ddpg_target": '''
def ddpg_target(batch, actor_target, critic_target, gamma):
    """Computes y with autograd on: the critic's loss then reaches the target networks."""
    next_q = critic_target(batch.next_observations, actor_target(batch.next_observations))
    return batch.rewards + gamma * (1.0 - batch.terminated) * next_q
'''}),
    "ddpg_online_actor_in_the_target": (
        {"ddpg_update_values"},
        _edit(ddpg.ddpg_update, "y = ddpg_target(batch, actor_target, critic_target, gamma)",
              "y = ddpg_target(batch, actor, critic_target, gamma)")),
    "ddpg_actor_step_moves_the_critic": (
        {"ddpg_update_values"},
        _edit(ddpg.ddpg_update, "    actor_optimizer.step()\n    critic_optimizer.zero_grad()",
              "    actor_optimizer.step()\n    critic_optimizer.step()")),
    "exploration_not_clipped": (
        {"exploration_action_noise"},
        _edit(ddpg.exploration_action, "return np.clip(noisy, low, high)", "return noisy")),
}

ALTERNATIVES = {
    "loops_torch_distributions_and_other_draws": {
        "softmax_log_prob": '''
def softmax_log_prob(theta, features, actions):
    """Row by row, with the log-sum-exp of numpy's logaddexp."""
    actions = _check_actions(actions, np.shape(features)[1], len(features))
    out = []
    for x, a in zip(np.asarray(features, dtype=float), actions):
        h = x @ theta
        out.append(h[a] - np.logaddexp.reduce(h))
    return np.array(out)
''',
        "gaussian_log_prob": '''
def gaussian_log_prob(mean, log_std, actions):
    """Through torch.distributions."""
    dist = torch.distributions.Normal(torch.as_tensor(mean, dtype=torch.float64),
                                      torch.as_tensor(log_std, dtype=torch.float64).exp())
    return dist.log_prob(torch.as_tensor(actions, dtype=torch.float64)).sum(-1).numpy()
''',
        "returns_to_go": '''
def returns_to_go(rewards, episode_ends, gamma):
    """Episode by episode, with explicit powers of gamma; the batch's last step ends an episode."""
    rewards, ends = np.asarray(rewards, dtype=float), np.array(episode_ends, dtype=bool)
    if ends.shape != rewards.shape:
        raise ValueError(f"{len(ends)} episode ends for {len(rewards)} rewards")
    ends[-1:] = True
    out, start = np.zeros(len(rewards)), 0
    for end in np.flatnonzero(ends):
        for t in range(start, end + 1):
            out[t] = np.sum(rewards[t:end + 1] * gamma ** np.arange(end + 1 - t))
        start = end + 1
    return out
''',
        "reinforce_corridor": '''
def reinforce_corridor(env, n_episodes, alpha_theta, gamma, rng, alpha_w=None, theta0=CORRIDOR_THETA0):
    """Draws each action with rng.choice over both actions."""
    theta, w = np.array(theta0, dtype=float), np.zeros(env.observation_space.n)
    totals = []
    for _ in range(n_episodes):
        state, _ = env.reset()
        states, actions, rewards = [], [], []
        while True:
            action = int(rng.choice(2, p=softmax_probabilities(theta, CORRIDOR_FEATURES)))
            next_state, reward, terminated, truncated, _ = env.step(action)
            states.append(state); actions.append(action); rewards.append(reward)
            state = next_state
            if terminated or truncated:
                break
        if alpha_w is None:
            theta = reinforce_update(theta, actions, rewards, alpha_theta, gamma)
        else:
            theta, w = reinforce_baseline_update(theta, w, states, actions, rewards, alpha_theta, alpha_w, gamma)
        totals.append(float(np.sum(rewards)))
    return CorridorRun(np.array(totals), theta)
''',
        "nstep_returns": '''
def nstep_returns(rewards, next_values, terminated, truncated, gamma):
    """Environment by environment, in Python floats."""
    rewards = torch.as_tensor(rewards)
    T, E = rewards.shape
    out = torch.zeros_like(rewards)
    for e in range(E):
        g = 0.0
        for t in range(T - 1, -1, -1):
            if bool(terminated[t, e]):
                g = float(rewards[t, e])
            elif bool(truncated[t, e]) or t == T - 1:
                g = float(rewards[t, e]) + gamma * float(next_values[t, e])
            else:
                g = float(rewards[t, e]) + gamma * g
            out[t, e] = g
    return out
''',
        "a2c_loss": '''
def a2c_loss(logits, values, actions, returns, value_coef, entropy_coef):
    """With torch.distributions.Categorical and an MSE loss."""
    dist = torch.distributions.Categorical(logits=logits)
    advantages = returns - values.detach()
    actor = -(dist.log_prob(actions) * advantages).mean()
    critic = torch.nn.functional.mse_loss(values, returns.to(values.dtype))
    return actor + value_coef * critic - entropy_coef * dist.entropy().mean()
''',
        "ddpg_update": '''
def ddpg_update(batch, actor, critic, actor_target, critic_target, actor_optimizer, critic_optimizer,
                gamma, tau):
    """Freezes the critic's weights (requires_grad False) for the actor's step."""
    with torch.no_grad():
        y = batch.rewards + gamma * (1 - batch.terminated) * critic_target(
            batch.next_observations, actor_target(batch.next_observations))
    critic_optimizer.zero_grad()
    critic_loss = torch.nn.functional.mse_loss(critic(batch.observations, batch.actions), y)
    critic_loss.backward()
    critic_optimizer.step()
    for p in critic.parameters():
        p.requires_grad_(False)
    actor_optimizer.zero_grad()
    actor_loss = -critic(batch.observations, actor(batch.observations)).mean()
    actor_loss.backward()
    actor_optimizer.step()
    for p in critic.parameters():
        p.requires_grad_(True)
    with torch.no_grad():
        for net, target in ((actor, actor_target), (critic, critic_target)):
            for p, q in zip(net.parameters(), target.parameters()):
                q.copy_(tau * p + (1 - tau) * q)
    return critic_loss.item(), actor_loss.item()
''',
        "exploration_action": '''
def exploration_action(actor, observation, noise_std, low, high, rng):
    """Standard normal draws scaled by hand; np.minimum / np.maximum for the clip."""
    with torch.no_grad():
        mean = actor(torch.as_tensor(np.asarray(observation)[None], dtype=torch.float64))[0].numpy()
    noisy = mean + noise_std * rng.standard_normal(mean.shape)
    return np.minimum(np.maximum(noisy, low), high)
''',
    },
}
