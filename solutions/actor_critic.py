"""Chapter 6, policy gradient in torch: the REINFORCE surrogate loss, advantage actor-critic
(A2C) with n-step returns, and REINFORCE with a fitted value baseline on CartPole.

Conventions.
- ``reinforce_loss`` is the book's REINFORCE (Sutton & Barto 13.3): each step's term carries
  gamma^t. The CartPole learners here (``train_reinforce``, ``train_a2c``) use the convention of
  most deep implementations instead and drop gamma^t (they pass ``time_steps = 0``): with the
  factor, late steps of a long episode would hardly learn at all (0.99^400 = 0.018), and the
  estimate then follows sum_t grad ln pi(A_t|S_t) A_t, the gradient of the average discounted
  value over visited states rather than of v(S_0).
- Rollouts have shape (T, E): T steps of E environments. ``terminated`` stops bootstrapping;
  ``truncated`` (a time limit) does not: the return then bootstraps from the value of the
  episode's real last observation.
- Random numbers: torch.manual_seed(seed) gives the initial weights and the action draws
  (a torch.Generator), environment resets take seeds; one torch thread.
"""
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from solutions.dqn import mlp
from solutions.policy_gradient import returns_to_go


# --- Exercises -------------------------------------------------------------------------------

def reinforce_loss(log_probs, returns, time_steps, gamma, n_episodes):
    """The REINFORCE surrogate loss: minus (1/m) sum over steps of gamma^t G_t ln pi(A_t|S_t).

    Its gradient is minus the book's REINFORCE estimate of grad J averaged over the m episodes,
    so one gradient-descent step on it is one step of gradient ascent on J. ``returns`` carry no
    gradient (they are data, or detach them).

    Args:
        log_probs: ln pi(A_t | S_t) of every step of the batch, tensor (N,) with gradient.
        returns: G_t (or G_t - b(S_t)) of every step, tensor (N,).
        time_steps: t of every step within its own episode, ints (N,).
        gamma: discount factor.
        n_episodes: m, the number of episodes in the batch.

    Returns:
        scalar tensor.
    """
    discounts = gamma ** torch.as_tensor(time_steps, dtype=log_probs.dtype)
    weights = (discounts * torch.as_tensor(returns, dtype=log_probs.dtype)).detach()
    return -(weights * log_probs).sum() / n_episodes


def nstep_returns(rewards, next_values, terminated, truncated, gamma):
    """The n-step return targets of a rollout, computed backwards from its last step.

    G_t = R_{t+1} + gamma (1 - terminated_t) * B_t, where B_t = V(S_{t+1}) (``next_values[t]``)
    at the rollout's last step and where the episode was truncated, and B_t = G_{t+1} otherwise.
    So a step bootstraps from the value of the observation it reached unless that was terminal,
    and no return runs past the end of its episode into the next one.

    Args:
        rewards: R_{t+1}, tensor (T, E).
        next_values: V(S_{t+1}) of the observation each step reached (for a truncated step, the
            episode's real last observation, not the reset one), tensor (T, E), no gradient.
        terminated, truncated: bool tensors (T, E).
        gamma: discount factor.

    Returns:
        tensor (T, E) without gradient.
    """
    rewards = torch.as_tensor(rewards)
    next_values = torch.as_tensor(next_values, dtype=rewards.dtype).detach()
    terminated, truncated = torch.as_tensor(terminated, dtype=torch.bool), torch.as_tensor(truncated, dtype=torch.bool)
    returns = torch.zeros_like(rewards)
    future = next_values[-1]
    for t in reversed(range(len(rewards))):
        bootstrap = torch.where(truncated[t] | (t == len(rewards) - 1), next_values[t], future)
        future = rewards[t] + gamma * (~terminated[t]).to(rewards.dtype) * bootstrap
        returns[t] = future
    return returns


def a2c_loss(logits, values, actions, returns, value_coef, entropy_coef):
    """The A2C loss: actor + value_coef * critic - entropy_coef * entropy.

    advantage A_t = G_t - V(S_t), detached, so that the actor's loss moves no critic weight;
    actor = -mean(A_t ln pi(A_t | S_t)); critic = mean((G_t - V(S_t))^2); entropy = mean over
    states of -sum_a pi(a|s) ln pi(a|s).

    Args:
        logits: action preferences, tensor (N, A) with gradient (ln pi = log_softmax(logits)).
        values: V(S_t), tensor (N,) with gradient.
        actions: A_t, int64 tensor (N,).
        returns: the targets G_t, tensor (N,) (no gradient).
        value_coef, entropy_coef: floats.

    Returns:
        scalar tensor.
    """
    log_pi = torch.log_softmax(logits, dim=-1)
    taken = log_pi.gather(1, torch.as_tensor(actions).long().reshape(-1, 1)).squeeze(1)
    advantages = (returns - values).detach()
    actor = -(advantages * taken).mean()
    critic = ((returns - values) ** 2).mean()
    entropy = -(log_pi.exp() * log_pi).sum(dim=-1).mean()
    return actor + value_coef * critic - entropy_coef * entropy


@dataclass
class Rollout:
    """T steps of E environments, as tensors: observations and next_observations (T, E, obs_dim)
    float (next_observations[t] is what step t reached, before any reset), actions (T, E) int64,
    rewards (T, E) float, terminated and truncated (T, E) bool."""

    observations: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_observations: torch.Tensor
    terminated: torch.Tensor
    truncated: torch.Tensor


def a2c_update(actor, critic, optimizer, rollout, gamma, value_coef, entropy_coef):
    """One A2C update on a rollout: n-step targets, the A2C loss, one optimizer step.

    The targets use the critic's values of ``rollout.next_observations`` without gradient
    (``nstep_returns``); the loss is ``a2c_loss`` of every step of the rollout (flattened to
    T * E rows); then zero the gradients, backpropagate and step the one ``optimizer`` (it holds
    the actor's and the critic's weights).

    Args:
        actor: observations (N, obs_dim) -> logits (N, A); critic: observations -> values (N, 1).
        optimizer: a torch optimizer over the actor's and the critic's parameters.
        rollout: Rollout.
        gamma, value_coef, entropy_coef: floats.

    Returns:
        float, the loss before the step.
    """
    with torch.no_grad():
        next_values = critic(rollout.next_observations).squeeze(-1)
    targets = nstep_returns(rollout.rewards, next_values, rollout.terminated, rollout.truncated, gamma)
    observations = rollout.observations.reshape(-1, rollout.observations.shape[-1])
    loss = a2c_loss(actor(observations), critic(observations).squeeze(-1), rollout.actions.reshape(-1),
                    targets.reshape(-1), value_coef, entropy_coef)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return float(loss.detach())


# --- Training on CartPole ----------------------------------------------------------------------

@dataclass(frozen=True)
class A2CConfig:
    """Hyperparameters of ``train_a2c``; the defaults balance CartPole-v1 in a few CPU seconds."""

    env_id: str = "CartPole-v1"
    total_steps: int = 40_000  # environment steps over all E environments
    n_envs: int = 8  # E
    n_steps: int = 32  # T, the rollout length (n of the n-step returns)
    hidden: int = 64  # one hidden layer of this width, actor and critic separate
    learning_rate: float = 1e-3  # Adam, both networks
    gamma: float = 0.99
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    eval_every: int = 4_000
    eval_episodes: int = 5


@dataclass
class PGRun:
    """What ``train_a2c`` and ``train_reinforce`` return: ``eval_steps`` (n_evals,) the env steps
    of each evaluation, ``eval_returns`` (n_evals,) the mean return of the greedy policy there,
    ``cpu_seconds`` of the training (evaluations included), the trained ``actor``."""

    eval_steps: np.ndarray
    eval_returns: np.ndarray
    cpu_seconds: float
    actor: nn.Module = field(repr=False)


def evaluate_policy(actor, env, n_episodes, seed):
    """Mean undiscounted return of the greedy (most probable) action over ``n_episodes``."""
    total = 0.0
    for i in range(n_episodes):
        observation, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            with torch.no_grad():
                action = int(actor(torch.as_tensor(observation, dtype=torch.float32)).argmax())
            observation, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
    return total / n_episodes


def _networks(env, hidden, seed):
    torch.manual_seed(seed)
    n_obs, n_actions = int(np.prod(env.observation_space.shape)), int(env.action_space.n)
    actor = mlp([n_obs, hidden, n_actions], activation=nn.Tanh)
    critic = mlp([n_obs, hidden, 1], activation=nn.Tanh)
    return actor, critic


def train_a2c(config: A2CConfig, seed: int) -> PGRun:
    """Synchronous advantage actor-critic on E copies of the environment.

    Every T steps of the E environments: n-step targets (``nstep_returns``), then one Adam step
    on ``a2c_loss``. An environment whose episode ends is reset at once; its truncated last
    observation is still used to bootstrap. Greedy evaluations every ``eval_every`` steps.
    """
    import time
    start = time.process_time()
    envs = [gym.make(config.env_id) for _ in range(config.n_envs)]
    eval_env = gym.make(config.env_id)
    actor, critic = _networks(envs[0], config.hidden, seed)
    optimizer = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=config.learning_rate)
    generator = torch.Generator().manual_seed(seed)
    observations = torch.as_tensor(np.array([env.reset(seed=seed * 100 + i)[0] for i, env in enumerate(envs)]),
                                   dtype=torch.float32)
    evaluations, steps = [], 0
    while steps < config.total_steps:
        obs, acts, rews, nexts, terms, truncs = [], [], [], [], [], []
        for _ in range(config.n_steps):
            with torch.no_grad():
                probabilities = torch.softmax(actor(observations), dim=-1)
            actions = torch.multinomial(probabilities, 1, generator=generator).squeeze(1)
            results = [env.step(int(a)) for env, a in zip(envs, actions)]
            next_obs = torch.as_tensor(np.array([r[0] for r in results]), dtype=torch.float32)
            obs.append(observations)
            acts.append(actions)
            rews.append(torch.tensor([float(r[1]) for r in results]))
            nexts.append(next_obs)
            terms.append(torch.tensor([r[2] for r in results]))
            truncs.append(torch.tensor([r[3] for r in results]))
            observations = next_obs.clone()
            for i, r in enumerate(results):
                if r[2] or r[3]:
                    observations[i] = torch.as_tensor(envs[i].reset()[0], dtype=torch.float32)
            steps += config.n_envs
            if steps % config.eval_every < config.n_envs:
                evaluations.append((steps, evaluate_policy(actor, eval_env, config.eval_episodes, seed + 10_000)))
        rollout = Rollout(torch.stack(obs), torch.stack(acts), torch.stack(rews), torch.stack(nexts),
                          torch.stack(terms), torch.stack(truncs))
        a2c_update(actor, critic, optimizer, rollout, config.gamma, config.value_coef, config.entropy_coef)
    steps_, returns_ = (np.array(c) for c in zip(*evaluations))
    return PGRun(steps_.astype(np.int64), returns_, time.process_time() - start, actor)


@dataclass(frozen=True)
class ReinforceConfig:
    """Hyperparameters of ``train_reinforce`` (REINFORCE with a fitted value baseline)."""

    env_id: str = "CartPole-v1"
    total_steps: int = 24_000
    episodes_per_batch: int = 4  # m
    hidden: int = 64
    learning_rate: float = 4e-3  # Adam, the policy
    value_learning_rate: float = 4e-3  # Adam, the baseline
    value_steps: int = 5  # regression steps on each batch
    gamma: float = 0.99
    eval_every: int = 4_000
    eval_episodes: int = 5


def train_reinforce(config: ReinforceConfig, seed: int) -> PGRun:
    """Vanilla policy gradient with a fitted value baseline (the slides' algorithm).

    Collect m episodes with pi_theta; G_t by ``returns_to_go``; advantages G_t - b(S_t) with the
    baseline before its refit; refit b by ``value_steps`` Adam steps on mean (b(S_t) - G_t)^2;
    one Adam step on ``reinforce_loss`` of the advantages (deep convention: no gamma^t).
    """
    import time
    start = time.process_time()
    env, eval_env = gym.make(config.env_id), gym.make(config.env_id)
    actor, critic = _networks(env, config.hidden, seed)
    policy_opt = torch.optim.Adam(actor.parameters(), lr=config.learning_rate)
    value_opt = torch.optim.Adam(critic.parameters(), lr=config.value_learning_rate)
    generator = torch.Generator().manual_seed(seed)
    evaluations, steps, next_eval, episode = [], 0, config.eval_every, 0
    while steps < config.total_steps:
        obs, acts, rewards, ends = [], [], [], []
        for _ in range(config.episodes_per_batch):
            observation, _ = env.reset(seed=seed * 100_000 + episode)
            episode += 1
            done = False
            while not done:
                with torch.no_grad():
                    probabilities = torch.softmax(actor(torch.as_tensor(observation, dtype=torch.float32)), -1)
                action = int(torch.multinomial(probabilities, 1, generator=generator))
                obs.append(observation)
                acts.append(action)
                observation, reward, terminated, truncated, _ = env.step(action)
                rewards.append(float(reward))
                done = terminated or truncated
                ends.append(done)
                steps += 1
                if steps >= next_eval:
                    evaluations.append((steps, evaluate_policy(actor, eval_env, config.eval_episodes, seed + 10_000)))
                    next_eval += config.eval_every
        states = torch.as_tensor(np.array(obs), dtype=torch.float32)
        returns = torch.as_tensor(returns_to_go(rewards, ends, config.gamma), dtype=torch.float32)
        with torch.no_grad():
            advantages = returns - critic(states).squeeze(-1)
        for _ in range(config.value_steps):
            value_opt.zero_grad()
            ((critic(states).squeeze(-1) - returns) ** 2).mean().backward()
            value_opt.step()
        log_pi = torch.log_softmax(actor(states), dim=-1).gather(1, torch.as_tensor(acts).reshape(-1, 1)).squeeze(1)
        # Deep convention: no gamma^t factor (time_steps = 0); normalise by the steps, not the episodes.
        loss = reinforce_loss(log_pi, advantages, torch.zeros(len(acts)), config.gamma, len(acts))
        policy_opt.zero_grad()
        loss.backward()
        policy_opt.step()
    steps_, returns_ = (np.array(c) for c in zip(*evaluations))
    return PGRun(steps_.astype(np.int64), returns_, time.process_time() - start, actor)


def a2c_corridor(n_updates, seed, learning_rate=0.05, n_envs=4, n_steps=4, gamma=1.0):
    """A2C on the short corridor with the state visible (one-hot observations), linear actor and
    critic in float64, Adam, ``a2c_update`` every ``n_steps`` steps of ``n_envs`` corridors.

    A policy that sees the state can do better than Example 13.1's: right, left, right reaches
    the goal in 3 steps (return -3).

    Returns:
        (greedy, recent): the most probable action in states 0, 1, 2 after training (ints (3,)),
        and the mean return of the episodes that ended in the last quarter of the updates.
    """
    torch.manual_seed(seed)
    actor = nn.Linear(4, 2, dtype=torch.float64)
    critic = nn.Linear(4, 1, dtype=torch.float64)
    optimizer = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=learning_rate)
    generator = torch.Generator().manual_seed(seed)
    envs = [gym.make("rlcourse/ShortCorridor-v0", max_episode_steps=200) for _ in range(n_envs)]
    eye = torch.eye(4, dtype=torch.float64)
    states = [env.reset(seed=seed * 100 + i)[0] for i, env in enumerate(envs)]
    totals, recent = [0.0] * n_envs, []
    for update in range(n_updates):
        obs, acts, rews, nexts, terms, truncs = [], [], [], [], [], []
        for _ in range(n_steps):
            with torch.no_grad():
                probabilities = torch.softmax(actor(eye[states]), dim=-1)
            actions = torch.multinomial(probabilities, 1, generator=generator).squeeze(1)
            results = [env.step(int(a)) for env, a in zip(envs, actions)]
            obs.append(eye[states])
            acts.append(actions)
            rews.append(torch.tensor([r[1] for r in results], dtype=torch.float64))
            nexts.append(eye[[r[0] for r in results]])
            terms.append(torch.tensor([r[2] for r in results]))
            truncs.append(torch.tensor([r[3] for r in results]))
            states = [r[0] for r in results]
            for i, r in enumerate(results):
                totals[i] += r[1]
                if r[2] or r[3]:
                    if update >= 3 * n_updates // 4:
                        recent.append(totals[i])
                    totals[i] = 0.0
                    states[i] = envs[i].reset()[0]
        rollout = Rollout(torch.stack(obs), torch.stack(acts), torch.stack(rews), torch.stack(nexts),
                          torch.stack(terms), torch.stack(truncs))
        a2c_update(actor, critic, optimizer, rollout, gamma, 0.5, 0.0)
    with torch.no_grad():
        greedy = actor(eye[:3]).argmax(dim=-1).numpy()
    return greedy, float(np.mean(recent)) if recent else float("nan")
