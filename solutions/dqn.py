"""Chapter 5, part 3: deep Q-networks (DQN and Double DQN) in torch.

The pieces are small functions so that each can be an exercise and be imported by later
chapters: a circular replay buffer with seeded sampling, the epsilon schedule, the DQN and
Double DQN targets, the loss on the taken actions, the hard and soft (Polyak) target-network
updates, one training step, and a training loop (``train_dqn``) assembled from them.

Conventions. Observations are float arrays of shape ``observation_shape``; a batch of B
transitions holds tensors of shape (B, *observation_shape) and (B,). Only ``terminated`` ends
bootstrapping: a transition cut by a time limit (``truncated``) is stored with
``terminated = False``, so that its target still bootstraps from the next state (a time limit is
not a terminal state). Random numbers come from a numpy ``Generator`` (exploration and
sampling) and from ``torch.manual_seed`` (initial weights); torch runs on one thread.
"""
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from torch import nn


@dataclass
class ReplayBuffer:
    """A circular store of transitions (S, A, R, S', terminated), column by column.

    Arrays have a first axis of length ``capacity``; slots ``0 .. size - 1`` are filled.
    ``position`` is the slot the next transition goes into: it advances by one per stored
    transition and wraps around to 0, so that once the buffer is full the oldest is replaced.
    """

    observations: np.ndarray  # (capacity, *observation_shape), float
    actions: np.ndarray  # (capacity, *action_shape), int64 for discrete actions
    rewards: np.ndarray  # (capacity,), float
    next_observations: np.ndarray  # (capacity, *observation_shape), float
    terminated: np.ndarray  # (capacity,), bool: S' is terminal (never set for a time limit)
    position: int = 0
    size: int = 0

    @property
    def capacity(self) -> int:
        return len(self.rewards)


@dataclass
class Batch:
    """B transitions as torch tensors: observations and next_observations (B, *obs_shape) of
    the buffer's float dtype, actions (B,) int64, rewards (B,) float, terminated (B,) float
    (1.0 where S' is terminal)."""

    observations: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_observations: torch.Tensor
    terminated: torch.Tensor


def new_replay_buffer(capacity, observation_shape, action_shape=(), action_dtype=np.int64,
                      dtype=np.float32) -> ReplayBuffer:
    """An empty ``ReplayBuffer`` of ``capacity`` slots (observations and rewards of ``dtype``)."""
    if int(capacity) < 1:
        raise ValueError(f"a replay buffer needs a capacity of at least 1, got {capacity}")
    capacity, observation_shape = int(capacity), tuple(observation_shape)
    return ReplayBuffer(observations=np.zeros((capacity, *observation_shape), dtype=dtype),
                        actions=np.zeros((capacity, *tuple(action_shape)), dtype=action_dtype),
                        rewards=np.zeros(capacity, dtype=dtype),
                        next_observations=np.zeros((capacity, *observation_shape), dtype=dtype),
                        terminated=np.zeros(capacity, dtype=bool))


# --- Exercises -------------------------------------------------------------------------------

def store_transition(buffer, observation, action, reward, next_observation, terminated):
    """Write one transition into ``buffer`` (a ``ReplayBuffer``), in place.

    The transition goes into slot ``buffer.position``; then ``position`` advances by one,
    wrapping around to 0 after the last slot, and ``size`` grows by one up to the capacity.

    Args:
        buffer: the ReplayBuffer, changed in place.
        observation: S, array of the buffer's observation shape.
        action: A, int (or array of the buffer's action shape).
        reward: R, float.
        next_observation: S', array of the observation shape.
        terminated: bool, whether S' is terminal (False when the episode was only truncated).

    Returns:
        None.
    """
    slot = buffer.position
    buffer.observations[slot] = observation
    buffer.actions[slot] = action
    buffer.rewards[slot] = reward
    buffer.next_observations[slot] = next_observation
    buffer.terminated[slot] = terminated
    buffer.position = (slot + 1) % buffer.capacity
    buffer.size = min(buffer.size + 1, buffer.capacity)


def sample_batch(buffer, batch_size, rng):
    """``batch_size`` transitions drawn uniformly, with replacement, from the filled slots.

    Args:
        buffer: a ReplayBuffer with ``size >= 1``.
        batch_size: B, int.
        rng: numpy Generator; the slots are ``rng.integers(buffer.size, size=batch_size)``
            (any uniform draw over the filled slots is correct).

    Returns:
        Batch of torch tensors (see ``Batch``); ``terminated`` as floats 0.0 / 1.0.

    Raises:
        ValueError: if the buffer is empty.
    """
    if buffer.size < 1:
        raise ValueError("cannot sample from an empty replay buffer")
    slots = rng.integers(buffer.size, size=batch_size)
    return Batch(observations=torch.as_tensor(buffer.observations[slots]),
                 actions=torch.as_tensor(buffer.actions[slots]),
                 rewards=torch.as_tensor(buffer.rewards[slots]),
                 next_observations=torch.as_tensor(buffer.next_observations[slots]),
                 terminated=torch.as_tensor(buffer.terminated[slots].astype(buffer.rewards.dtype)))


def linear_epsilon(step, start, end, decay_steps):
    """The exploration rate after ``step`` environment steps: linear from ``start`` to ``end``.

    epsilon_t = start + (end - start) * min(1, t / decay_steps): ``start`` at t = 0, ``end`` from
    t = decay_steps on.

    Args:
        step: t, int >= 0.
        start, end: floats in [0, 1].
        decay_steps: int >= 1.

    Returns:
        float.
    """
    fraction = min(1.0, step / decay_steps)
    return float(start + (end - start) * fraction)


def q_taken(q_net, observations, actions):
    """Q(S_i, A_i; theta) for each transition of a batch: the values of the actions taken.

    Args:
        q_net: torch module mapping (B, *obs_shape) to (B, n_actions).
        observations: tensor (B, *obs_shape).
        actions: integer tensor (B,) of any integer dtype (a buffer may store them as int16).

    Returns:
        tensor (B,), differentiable with respect to q_net's parameters.
    """
    return q_net(observations).gather(1, actions.long().unsqueeze(1)).squeeze(1)


def dqn_target(target_net, batch, gamma):
    """The DQN target y_i = R_i + gamma (1 - terminated_i) max_a Q(S'_i, a; theta^-).

    Computed without gradient (a target is a constant of the loss: semi-gradient).

    Args:
        target_net: torch module, the target network theta^-.
        batch: Batch.
        gamma: discount factor.

    Returns:
        tensor (B,) that does not require grad.
    """
    with torch.no_grad():
        next_values = target_net(batch.next_observations).max(dim=1).values
        return batch.rewards + gamma * (1.0 - batch.terminated) * next_values


def double_dqn_target(q_net, target_net, batch, gamma):
    """The Double DQN target: the online network picks, the target network evaluates.

    y_i = R_i + gamma (1 - terminated_i) Q(S'_i, argmax_a Q(S'_i, a; theta); theta^-), without
    gradient. Ties in the argmax go to the lowest index.

    Args:
        q_net: torch module, the online network theta.
        target_net: torch module, the target network theta^-.
        batch: Batch.
        gamma: discount factor.

    Returns:
        tensor (B,) that does not require grad.
    """
    with torch.no_grad():
        best = q_net(batch.next_observations).argmax(dim=1, keepdim=True)
        next_values = target_net(batch.next_observations).gather(1, best).squeeze(1)
        return batch.rewards + gamma * (1.0 - batch.terminated) * next_values


def dqn_loss(q_net, target_net, batch, gamma, double=False):
    """The DQN loss: the mean Huber loss (delta = 1) of Q(S_i, A_i; theta) against y_i.

    Args:
        q_net: the online network theta (the loss is differentiable in its parameters).
        target_net: the target network theta^-.
        batch: Batch.
        gamma: discount factor.
        double: use the Double DQN target instead of the DQN one.

    Returns:
        scalar tensor.
    """
    if double:
        targets = double_dqn_target(q_net, target_net, batch, gamma)
    else:
        targets = dqn_target(target_net, batch, gamma)
    return nn.functional.smooth_l1_loss(q_taken(q_net, batch.observations, batch.actions), targets)


def hard_update(target_net, q_net):
    """theta^- <- theta: copy every parameter (and buffer) of q_net into target_net, in place.

    Returns:
        None.
    """
    target_net.load_state_dict(q_net.state_dict())


def soft_update(target_net, q_net, tau):
    """Polyak averaging, in place: theta^- <- tau theta + (1 - tau) theta^-, parameter by parameter.

    Args:
        target_net: torch module theta^-, changed in place (without gradient).
        q_net: torch module theta of the same architecture.
        tau: float in [0, 1] (1 is the hard update).

    Returns:
        None.
    """
    with torch.no_grad():
        for target, online in zip(target_net.parameters(), q_net.parameters()):
            target.mul_(1.0 - tau).add_(online, alpha=tau)


def train_step(q_net, target_net, optimizer, batch, gamma, double=False):
    """One gradient step on the DQN loss: zero the gradients, backpropagate, step.

    Args:
        q_net, target_net: the online and target networks.
        optimizer: a torch optimizer over q_net's parameters.
        batch: Batch.
        gamma: discount factor.
        double: the Double DQN target instead of the DQN one.

    Returns:
        float, the loss before the step.
    """
    loss = dqn_loss(q_net, target_net, batch, gamma, double)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return float(loss.detach())


# --- Networks and the training loop ----------------------------------------------------------

def mlp(sizes, activation=nn.ReLU, dtype=torch.float32) -> nn.Sequential:
    """A fully connected network with layer widths ``sizes`` (input first, output last) and
    ``activation`` between layers (none after the last). Initialised from torch's global
    generator: call ``torch.manual_seed`` first for given weights."""
    layers = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(n_in, n_out, dtype=dtype))
        if i < len(sizes) - 2:
            layers.append(activation())
    return nn.Sequential(*layers)


def greedy_action(q_net, observation) -> int:
    """argmax_a Q(s, a; theta) for one observation (ties to the lowest index)."""
    with torch.no_grad():
        values = q_net(torch.as_tensor(np.asarray(observation)[None], dtype=_dtype_of(q_net)))
    return int(values[0].argmax())


def epsilon_greedy_q(q_net, observation, epsilon, rng) -> int:
    """With probability epsilon a uniformly random action (from ``rng``), else greedy.

    The coin is drawn first, then (only when exploring) the action: one or two draws per step.
    """
    if rng.random() < epsilon:
        return int(rng.integers(_n_actions(q_net)))
    return greedy_action(q_net, observation)


def _dtype_of(net) -> torch.dtype:
    return next(net.parameters()).dtype


def _n_actions(net) -> int:
    return [m for m in net.modules() if isinstance(m, nn.Linear)][-1].out_features


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of ``train_dqn``; the defaults learn CartPole-v1 in a few CPU seconds."""

    env_id: str = "CartPole-v1"
    total_steps: int = 20_000  # environment steps
    hidden: tuple = (64, 64)  # widths of the hidden layers
    learning_rate: float = 1e-3  # Adam
    gamma: float = 0.99
    buffer_size: int = 20_000
    batch_size: int = 64
    learning_starts: int = 1_000  # steps of random-policy data before the first update
    train_every: int = 4  # one gradient step per this many environment steps
    target_every: int = 500  # hard target update every this many env steps (when tau is None)
    tau: float | None = None  # soft update with this tau after each gradient step instead
    epsilon_start: float = 1.0
    epsilon_end: float = 0.05
    epsilon_decay_steps: int = 8_000
    double: bool = False  # Double DQN target
    eval_every: int = 2_000  # env steps between greedy evaluations
    eval_episodes: int = 5
    max_episode_steps: int | None = None  # None: the environment's own time limit


@dataclass
class DQNRun:
    """What ``train_dqn`` returns.

    ``eval_steps`` (n_evals,) env steps at each evaluation; ``eval_returns`` (n_evals,) mean
    undiscounted return of the greedy policy there; ``start_q`` (n_evals,) mean of
    max_a Q(S_0, a) over the evaluation episodes' start states; ``start_discounted`` (n_evals,)
    their mean discounted return actually obtained (gamma of the config); ``episode_returns``
    the training episodes' returns; ``q_net`` the trained network.
    """

    eval_steps: np.ndarray
    eval_returns: np.ndarray
    start_q: np.ndarray
    start_discounted: np.ndarray
    episode_returns: np.ndarray
    q_net: nn.Module = field(repr=False)


def evaluate_greedy(q_net, env, n_episodes, gamma, seed):
    """Mean return, mean max_a Q(S_0, a) and mean discounted return of the greedy policy over
    ``n_episodes`` episodes (the first reset gets ``seed``). Returns three floats."""
    returns, start_q, discounted = [], [], []
    for i in range(n_episodes):
        observation, _ = env.reset(seed=seed if i == 0 else None)
        with torch.no_grad():
            q = q_net(torch.as_tensor(observation[None], dtype=_dtype_of(q_net)))[0]
        start_q.append(float(q.max()))
        total, g, discount, done = 0.0, 0.0, 1.0, False
        while not done:
            observation, reward, terminated, truncated, _ = env.step(greedy_action(q_net, observation))
            total += reward
            g += discount * reward
            discount *= gamma
            done = terminated or truncated
        returns.append(total)
        discounted.append(g)
    return float(np.mean(returns)), float(np.mean(start_q)), float(np.mean(discounted))


def make_env(config: DQNConfig):
    """The config's environment, with its time limit replaced when ``max_episode_steps`` is set."""
    kwargs = {} if config.max_episode_steps is None else {"max_episode_steps": config.max_episode_steps}
    return gym.make(config.env_id, **kwargs)


def dqn_learn(env, q_net, target_net, optimizer, config, rng, seed=None, on_step=None):
    """The DQN training loop, assembled from the parts above; returns what it stored.

    For t = 1 .. config.total_steps: act epsilon-greedily (``epsilon_greedy_q`` with
    epsilon = ``linear_epsilon(t - 1, config.epsilon_start, config.epsilon_end,
    config.epsilon_decay_steps)``), step the environment, store the transition (with
    ``terminated`` only: a time limit is not a terminal state), reset when the episode ends
    (``terminated or truncated``). Once t > config.learning_starts, every config.train_every
    steps: ``train_step`` on a ``sample_batch`` of config.batch_size (Double DQN if
    config.double), then, if config.tau is set, a ``soft_update``. Without tau, a ``hard_update``
    every config.target_every steps. The target network must start as a copy of q_net.

    Args:
        env: gymnasium environment with Box observations and Discrete actions.
        q_net, target_net: torch modules of the same architecture.
        optimizer: torch optimizer over q_net's parameters.
        config: DQNConfig.
        rng: numpy Generator for exploration and sampling.
        seed: passed to the first ``env.reset``.
        on_step: None, or a function called with t after each step (for evaluations).

    Returns:
        (episode_returns, buffer): the undiscounted return of each finished episode (a list of
        floats) and the ReplayBuffer (capacity config.buffer_size, observations of q_net's dtype).
    """
    hard_update(target_net, q_net)
    np_dtype = np.float64 if _dtype_of(q_net) == torch.float64 else np.float32
    buffer = new_replay_buffer(config.buffer_size, env.observation_space.shape, dtype=np_dtype)
    episode_returns, episode_return = [], 0.0
    observation, _ = env.reset(seed=seed)
    for t in range(1, config.total_steps + 1):
        epsilon = linear_epsilon(t - 1, config.epsilon_start, config.epsilon_end, config.epsilon_decay_steps)
        action = epsilon_greedy_q(q_net, observation, epsilon, rng)
        next_observation, reward, terminated, truncated, _ = env.step(action)
        store_transition(buffer, observation, action, reward, next_observation, terminated)
        episode_return += float(reward)
        observation = next_observation
        if terminated or truncated:
            episode_returns.append(episode_return)
            episode_return = 0.0
            observation, _ = env.reset()
        if t > config.learning_starts and t % config.train_every == 0:
            batch = sample_batch(buffer, config.batch_size, rng)
            train_step(q_net, target_net, optimizer, batch, config.gamma, config.double)
            if config.tau is not None:
                soft_update(target_net, q_net, config.tau)
        if config.tau is None and t % config.target_every == 0:
            hard_update(target_net, q_net)
        if on_step is not None:
            on_step(t)
    return episode_returns, buffer


def new_q_net(config: DQNConfig, observation_size: int, n_actions: int, seed: int, dtype=torch.float32):
    """The config's Q-network (``mlp``), its weights from torch.manual_seed(seed)."""
    torch.manual_seed(seed)
    return mlp([observation_size, *config.hidden, n_actions], dtype=dtype)


def new_optimizer(config: DQNConfig, parameters) -> torch.optim.Optimizer:
    """Adam at the config's rate, with torch's fused kernel: the same update in one pass over all
    parameters, about 0.4 of the plain loop's CPU on these small networks."""
    return torch.optim.Adam(parameters, lr=config.learning_rate, fused=True)


def new_networks(config: DQNConfig, observation_size: int, n_actions: int, seed: int, dtype=torch.float32):
    """(q_net, target_net, optimizer) for ``config``: ``new_q_net``, target_net a copy,
    ``new_optimizer`` over q_net."""
    q_net = new_q_net(config, observation_size, n_actions, seed, dtype)
    target_net = mlp([observation_size, *config.hidden, n_actions], dtype=dtype)
    hard_update(target_net, q_net)
    return q_net, target_net, new_optimizer(config, q_net.parameters())


def train_dqn(config: DQNConfig, seed: int, dtype=torch.float32) -> DQNRun:
    """DQN (or Double DQN) with experience replay and a target network, on one seed:
    ``dqn_learn`` with greedy evaluations every config.eval_every steps.

    The seed fixes everything: the initial weights (``torch.manual_seed(seed)``), the numpy
    Generator for exploration and sampling (``default_rng(seed)``), the first reset of the
    training environment (``seed``) and of every evaluation (``seed + 10_000``).
    """
    env, eval_env = make_env(config), make_env(config)
    q_net, target_net, optimizer = new_networks(config, int(np.prod(env.observation_space.shape)),
                                                int(env.action_space.n), seed, dtype)
    evaluations = []

    def evaluate(t):
        if t % config.eval_every == 0:
            evaluations.append((t, *evaluate_greedy(q_net, eval_env, config.eval_episodes, config.gamma,
                                                    seed + 10_000)))

    episode_returns, _ = dqn_learn(env, q_net, target_net, optimizer, config, np.random.default_rng(seed),
                                   seed=seed, on_step=evaluate)
    steps, returns, start_q, discounted = (np.array(column) for column in zip(*evaluations)) \
        if evaluations else (np.zeros(0),) * 4
    return DQNRun(steps.astype(np.int64), returns, start_q, discounted, np.array(episode_returns), q_net)
