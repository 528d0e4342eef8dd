"""Chapter 6, deep deterministic policy gradient (DDPG): "DQN for continuous actions".

A deterministic actor mu_theta(s) and a critic Q_phi(s, a), each with a target copy; the
replay buffer and the target-network updates are chapter 5's (``solutions.dqn``), imported.
The critic regresses on y = r + gamma (1 - terminated) Q_target(s', mu_target(s')); the actor
ascends Q_phi(s, mu_theta(s)), its loss -mean Q_phi(s, mu_theta(s)), with the critic's weights
left as they are; then both targets move by Polyak averaging. Exploration adds Gaussian noise
to mu(s), clipped to the action bounds.
"""
import time
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from solutions.dqn import hard_update, mlp, new_replay_buffer, sample_batch, soft_update, store_transition


class Actor(nn.Module):
    """mu_theta(s) = scale * tanh(mlp(s)): actions inside [-scale, scale] (shape (B, action_dim))."""

    def __init__(self, obs_dim, action_dim, hidden, scale, dtype=torch.float32):
        super().__init__()
        self.body = mlp([obs_dim, *hidden, action_dim], dtype=dtype)
        self.scale = float(scale)

    def forward(self, observations):
        return self.scale * torch.tanh(self.body(observations))


class Critic(nn.Module):
    """Q_phi(s, a) of a batch: an mlp on the concatenation [s, a], output shape (B,)."""

    def __init__(self, obs_dim, action_dim, hidden, dtype=torch.float32):
        super().__init__()
        self.body = mlp([obs_dim + action_dim, *hidden, 1], dtype=dtype)

    def forward(self, observations, actions):
        return self.body(torch.cat([observations, actions], dim=-1)).squeeze(-1)


# --- Exercises -------------------------------------------------------------------------------

def ddpg_target(batch, actor_target, critic_target, gamma):
    """y = r + gamma (1 - terminated) Q_target(s', mu_target(s')) for a batch, without gradient.

    Args:
        batch: ``solutions.dqn.Batch`` (rewards (B,), next_observations (B, obs_dim),
            terminated (B,) floats 0/1).
        actor_target, critic_target: the target networks mu_theta', Q_phi'.
        gamma: discount factor.

    Returns:
        tensor (B,) that requires no gradient.
    """
    with torch.no_grad():
        next_q = critic_target(batch.next_observations, actor_target(batch.next_observations))
        return batch.rewards + gamma * (1.0 - batch.terminated) * next_q


def ddpg_update(batch, actor, critic, actor_target, critic_target, actor_optimizer, critic_optimizer,
                gamma, tau):
    """One DDPG update: a critic step, an actor step, then both soft target updates.

    1. Critic: one ``critic_optimizer`` step on mean (Q_phi(s, a) - y)^2, y from ``ddpg_target``.
    2. Actor: one ``actor_optimizer`` step on -mean Q_phi(s, mu_theta(s)); this step changes no
       critic weight (the critic's gradients from it are cleared before the next critic step).
    3. ``soft_update`` of actor_target and critic_target with ``tau``.

    Args:
        batch: ``solutions.dqn.Batch`` with actions (B, action_dim).
        actor, critic, actor_target, critic_target: the four networks.
        actor_optimizer, critic_optimizer: optimizers over the actor's and the critic's weights.
        gamma: discount factor; tau: Polyak coefficient.

    Returns:
        (critic_loss, actor_loss): the two losses as floats, each before its step.
    """
    y = ddpg_target(batch, actor_target, critic_target, gamma)
    critic_loss = ((critic(batch.observations, batch.actions) - y) ** 2).mean()
    critic_optimizer.zero_grad()
    critic_loss.backward()
    critic_optimizer.step()
    actor_loss = -critic(batch.observations, actor(batch.observations)).mean()
    actor_optimizer.zero_grad()
    actor_loss.backward()
    actor_optimizer.step()
    critic_optimizer.zero_grad()  # the actor's backward pass reached the critic's weights too
    soft_update(actor_target, actor, tau)
    soft_update(critic_target, critic, tau)
    return float(critic_loss.detach()), float(actor_loss.detach())


def exploration_action(actor, observation, noise_std, low, high, rng):
    """mu(s) + Gaussian noise, clipped to the action bounds [low, high].

    Args:
        actor: mu_theta.
        observation: one observation, array (obs_dim,).
        noise_std: the noise's standard deviation (in action units).
        low, high: the action bounds, arrays (action_dim,).
        rng: numpy Generator: noise = rng.normal(0, noise_std, size=action_dim).

    Returns:
        numpy array (action_dim,) inside [low, high] (clipped after adding the noise).
    """
    dtype = next(actor.parameters()).dtype
    with torch.no_grad():
        mean = actor(torch.as_tensor(np.asarray(observation)[None], dtype=dtype))[0].numpy()
    noisy = mean + rng.normal(0.0, noise_std, size=mean.shape)
    return np.clip(noisy, low, high)


# --- Training on Pendulum ------------------------------------------------------------------------

@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of ``train_ddpg``; the defaults swing Pendulum-v1 up in a few CPU seconds
    per seed (the zoo's gamma 0.98 and noise 0.1; much smaller networks, buffer and budget)."""

    env_id: str = "Pendulum-v1"
    total_steps: int = 8_000
    hidden: tuple = (64, 64)
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    gamma: float = 0.98
    tau: float = 0.005
    buffer_size: int = 20_000
    batch_size: int = 64
    learning_starts: int = 1_000
    train_every: int = 1
    noise_std: float = 0.1  # as a fraction of the action bound
    eval_every: int = 2_000
    eval_episodes: int = 3


@dataclass
class DDPGRun:
    """``eval_steps`` (n_evals,), ``eval_returns`` (n_evals,) mean return of mu without noise,
    ``cpu_seconds`` of the run, the trained ``actor``."""

    eval_steps: np.ndarray
    eval_returns: np.ndarray
    cpu_seconds: float
    actor: nn.Module = field(repr=False)


def evaluate_actor(actor, env, n_episodes, seed):
    """Mean undiscounted return of mu (no noise) over ``n_episodes`` from resets seed, seed + 1, ..."""
    total = 0.0
    for i in range(n_episodes):
        observation, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            with torch.no_grad():
                action = actor(torch.as_tensor(observation[None], dtype=torch.float32))[0].numpy()
            observation, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
    return total / n_episodes


def train_ddpg(config: DDPGConfig, seed: int) -> DDPGRun:
    """DDPG on one seed: uniform random actions for ``learning_starts`` steps, then noisy mu;
    one ``ddpg_update`` per ``train_every`` steps; evaluations every ``eval_every`` steps.

    The seed fixes the weights (torch.manual_seed), exploration and sampling
    (numpy default_rng(seed)) and the resets (seed, and seed + 10_000 for evaluations).
    """
    start = time.process_time()
    env, eval_env = gym.make(config.env_id), gym.make(config.env_id)
    obs_dim, action_dim = env.observation_space.shape[0], env.action_space.shape[0]
    low, high = env.action_space.low, env.action_space.high
    torch.manual_seed(seed)
    actor, critic = Actor(obs_dim, action_dim, config.hidden, high[0]), Critic(obs_dim, action_dim, config.hidden)
    actor_target, critic_target = (Actor(obs_dim, action_dim, config.hidden, high[0]),
                                   Critic(obs_dim, action_dim, config.hidden))
    hard_update(actor_target, actor)
    hard_update(critic_target, critic)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=config.actor_lr)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=config.critic_lr)
    buffer = new_replay_buffer(config.buffer_size, (obs_dim,), action_shape=(action_dim,), action_dtype=np.float32)
    rng = np.random.default_rng(seed)
    observation, _ = env.reset(seed=seed)
    evaluations = []
    for t in range(1, config.total_steps + 1):
        if t <= config.learning_starts:
            action = rng.uniform(low, high).astype(np.float32)
        else:
            action = exploration_action(actor, observation, config.noise_std * high, low, high, rng)
        next_observation, reward, terminated, truncated, _ = env.step(action)
        store_transition(buffer, observation, action, reward, next_observation, terminated)
        observation = next_observation
        if terminated or truncated:
            observation, _ = env.reset()
        if t > config.learning_starts and t % config.train_every == 0:
            ddpg_update(sample_batch(buffer, config.batch_size, rng), actor, critic, actor_target, critic_target,
                        actor_opt, critic_opt, config.gamma, config.tau)
        if t % config.eval_every == 0:
            evaluations.append((t, evaluate_actor(actor, eval_env, config.eval_episodes, seed + 10_000)))
    steps, returns = (np.array(c) for c in zip(*evaluations))
    return DDPGRun(steps.astype(np.int64), returns, time.process_time() - start, actor)
