"""The DQN figure's data: several seeds trained side by side in one batched run.

``train_dqn_batched(config, seeds)`` gives, seed by seed, what ``dqn.train_dqn(config, seed)``
gives (a test checks it), in a fraction of the time: the R networks are stacked into one
module whose layers are batched matrix products, so one forward pass and one Adam step serve
every seed. Adam works element by element, so one optimiser over the stacked parameters is R
independent optimisers; the loss is the sum over seeds of each seed's mean Huber loss, so each
seed's parameters get exactly their own gradient. Each seed keeps its own environment, replay
buffer and numpy Generator, drawn from in the same order as the single-seed loop.
"""
import numpy as np
import torch
from torch import nn

from solutions import dqn


class StackedMLP(nn.Module):
    """R copies of one ``dqn.mlp`` architecture (ReLU between layers) with their own weights.

    Input (R, B, n_in), output (R, B, n_out); run r uses the weights of ``nets[r]``.
    """

    def __init__(self, nets):
        super().__init__()
        layers = [[m for m in net.modules() if isinstance(m, nn.Linear)] for net in nets]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.stack([net[i].weight.detach().T for net in layers]).clone())
            for i in range(len(layers[0])))
        self.biases = nn.ParameterList(
            nn.Parameter(torch.stack([net[i].bias.detach()[None] for net in layers]).clone())
            for i in range(len(layers[0])))

    def forward(self, x):
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(bias, x, weight)
            if i < last:
                x = torch.relu(x)
        return x

    def unstacked(self, r: int) -> nn.Sequential:
        """Run r's network as a plain ``dqn.mlp``."""
        sizes = [self.weights[0].shape[1]] + [w.shape[2] for w in self.weights]
        net = dqn.mlp(sizes, dtype=self.weights[0].dtype)
        linears = [m for m in net.modules() if isinstance(m, nn.Linear)]
        with torch.no_grad():
            for layer, weight, bias in zip(linears, self.weights, self.biases):
                layer.weight.copy_(weight[r].T)
                layer.bias.copy_(bias[r, 0])
        return net


def _stack_batches(batches) -> dqn.Batch:
    return dqn.Batch(*(torch.stack([getattr(b, name) for b in batches])
                       for name in ("observations", "actions", "rewards", "next_observations", "terminated")))


def _loss(q_net, target_net, batch, gamma, double):
    """Sum over runs of each run's mean Huber loss; batch tensors are (R, B, ...)."""
    with torch.no_grad():
        next_target = target_net(batch.next_observations)
        if double:
            best = q_net(batch.next_observations).argmax(dim=2, keepdim=True)
        else:
            best = next_target.argmax(dim=2, keepdim=True)
        targets = batch.rewards + gamma * (1.0 - batch.terminated) * next_target.gather(2, best)[..., 0]
    taken = q_net(batch.observations).gather(2, batch.actions.long()[..., None])[..., 0]
    return nn.functional.smooth_l1_loss(taken, targets, reduction="none").mean(dim=1).sum()


def _soft_update(target_net, q_net, tau):
    with torch.no_grad():
        for target, online in zip(target_net.parameters(), q_net.parameters()):
            target.mul_(1.0 - tau).add_(online, alpha=tau)


def _evaluate(q_net, envs, n_episodes, gamma, seeds, dtype):
    """``dqn.evaluate_greedy`` for every run at once: (returns, start_q, discounted), each (R,)."""
    n_runs = len(envs)
    returns, start_q, discounted = (np.zeros((n_runs, n_episodes)) for _ in range(3))
    observations = [env.reset(seed=seed + 10_000)[0] for env, seed in zip(envs, seeds)]
    episode, steps = np.zeros(n_runs, dtype=np.int64), np.zeros(n_runs, dtype=np.int64)
    discount = np.ones(n_runs)
    while np.any(episode < n_episodes):
        with torch.no_grad():
            q = q_net(torch.as_tensor(np.array(observations)[:, None], dtype=dtype))[:, 0]
        for r in np.flatnonzero(episode < n_episodes):
            e = episode[r]
            if steps[r] == 0:
                start_q[r, e] = float(q[r].max())
            observations[r], reward, terminated, truncated, _ = envs[r].step(int(q[r].argmax()))
            returns[r, e] += reward
            discounted[r, e] += discount[r] * reward
            discount[r] *= gamma
            steps[r] += 1
            if terminated or truncated:
                episode[r] += 1
                steps[r], discount[r] = 0, 1.0
                if episode[r] < n_episodes:
                    observations[r] = envs[r].reset()[0]
    return returns.mean(axis=1), start_q.mean(axis=1), discounted.mean(axis=1)


def train_dqn_batched(config: dqn.DQNConfig, seeds, dtype=torch.float32) -> list:
    """``dqn.train_dqn(config, seed, dtype)`` for every seed of ``seeds``, trained side by side.

    Returns:
        list of DQNRun, one per seed, in the order of ``seeds``.
    """
    seeds = list(seeds)
    envs = [dqn.make_env(config) for _ in seeds]
    eval_envs = [dqn.make_env(config) for _ in seeds]
    obs_size, n_actions = int(np.prod(envs[0].observation_space.shape)), int(envs[0].action_space.n)
    nets = [dqn.new_q_net(config, obs_size, n_actions, seed, dtype) for seed in seeds]
    q_net, target_net = StackedMLP(nets), StackedMLP(nets)
    optimizer = dqn.new_optimizer(config, q_net.parameters())
    rngs = [np.random.default_rng(seed) for seed in seeds]
    np_dtype = np.float64 if dtype == torch.float64 else np.float32
    buffers = [dqn.new_replay_buffer(config.buffer_size, envs[0].observation_space.shape, dtype=np_dtype)
               for _ in seeds]
    observations = [env.reset(seed=seed)[0] for env, seed in zip(envs, seeds)]
    episode_returns, totals = [[] for _ in seeds], [0.0] * len(seeds)
    evaluations = []
    for t in range(1, config.total_steps + 1):
        epsilon = dqn.linear_epsilon(t - 1, config.epsilon_start, config.epsilon_end, config.epsilon_decay_steps)
        with torch.no_grad():
            q = q_net(torch.as_tensor(np.array(observations)[:, None], dtype=dtype))[:, 0]
        for r, (env, rng, buffer) in enumerate(zip(envs, rngs, buffers)):
            action = int(rng.integers(n_actions)) if rng.random() < epsilon else int(q[r].argmax())
            next_observation, reward, terminated, truncated, _ = env.step(action)
            dqn.store_transition(buffer, observations[r], action, reward, next_observation, terminated)
            totals[r] += float(reward)
            observations[r] = next_observation
            if terminated or truncated:
                episode_returns[r].append(totals[r])
                totals[r] = 0.0
                observations[r] = env.reset()[0]
        if t > config.learning_starts and t % config.train_every == 0:
            batch = _stack_batches([dqn.sample_batch(b, config.batch_size, rng) for b, rng in zip(buffers, rngs)])
            loss = _loss(q_net, target_net, batch, config.gamma, config.double)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            if config.tau is not None:
                _soft_update(target_net, q_net, config.tau)
        if config.tau is None and t % config.target_every == 0:
            target_net.load_state_dict(q_net.state_dict())
        if t % config.eval_every == 0:
            evaluations.append((t, *_evaluate(q_net, eval_envs, config.eval_episodes, config.gamma, seeds, dtype)))
    steps = np.array([e[0] for e in evaluations], dtype=np.int64)
    return [dqn.DQNRun(steps, np.array([e[1][r] for e in evaluations]), np.array([e[2][r] for e in evaluations]),
                       np.array([e[3][r] for e in evaluations]), np.array(episode_returns[r]), q_net.unstacked(r))
            for r in range(len(seeds))]
