"""Chapter 7, part 2: a learned dynamics model with function approximation (torch), Pendulum-v1.

The network f_theta(s, a) predicts the *change* of the observation and the reward,
(s' - s, r), from the observation s = (cos theta, sin theta, theta_dot) (shape (3,)) and the
torque a (shape (1,), in [-2, 2]); the predicted next observation is s + (the first three
outputs). Predicting the change rather than s' itself is the usual choice for a model of
physics: consecutive states are close, so the target is small and the network need not learn
the identity. Training is supervised regression with the mean squared error over the four
outputs. Planning with the model is random-shooting model-predictive control (MPC).

Everything takes an explicit ``torch.Generator`` or seed; call ``torch.set_num_threads(1)``.
"""
import gymnasium as gym
import numpy as np
import torch

OBS_DIM, ACT_DIM = 3, 1
MAX_TORQUE = 2.0


def dynamics_net(hidden=64, seed=0):
    """The model: Linear(4, hidden) - tanh - Linear(hidden, hidden) - tanh - Linear(hidden, 4),
    with weights drawn from ``torch.manual_seed(seed)``'s default initialisation."""
    generator_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Linear(4, hidden), torch.nn.Tanh(),
                              torch.nn.Linear(hidden, hidden), torch.nn.Tanh(),
                              torch.nn.Linear(hidden, 4))
    torch.random.set_rng_state(generator_state)
    return net


# --- Exercises -------------------------------------------------------------------------------

def dynamics_loss(net, obs, actions, next_obs, rewards):
    """The mean squared error of the model on a batch of transitions.

    The network's input is the concatenation [s, a] (shape (B, 4)), its target the
    concatenation [s' - s, r] (shape (B, 4)); the loss is the mean over all B * 4 squared
    differences.

    Args:
        net: a torch module mapping (B, 4) to (B, 4).
        obs: float tensor (B, 3), s.  actions: (B, 1), a.  next_obs: (B, 3), s'.
        rewards: (B,), r.

    Returns:
        a scalar tensor (differentiable with respect to the network's parameters).
    """
    prediction = net(torch.cat([obs, actions], dim=1))
    target = torch.cat([next_obs - obs, rewards[:, None]], dim=1)
    return torch.mean((prediction - target) ** 2)


def predict_next(net, obs, actions):
    """The model's next observation and reward: s' = s + f(s, a)[:3], r = f(s, a)[3].

    Args:
        net: the model.  obs: float tensor (B, 3).  actions: (B, 1).

    Returns:
        (next_obs, rewards): tensors of shapes (B, 3) and (B,).
    """
    out = net(torch.cat([obs, actions], dim=1))
    return obs + out[:, :3], out[:, 3]


# --- Given code and the page's experiment -------------------------------------------------------

def random_transitions(n_episodes, seed, episode_length=200):
    """Transitions of the uniform random policy in Pendulum-v1: (obs, actions, next_obs,
    rewards) as float32 tensors of shapes (N, 3), (N, 1), (N, 3), (N,), N = n_episodes * length."""
    env = gym.make("Pendulum-v1", max_episode_steps=episode_length)
    rng = np.random.default_rng(seed)
    rows = []
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=seed * 10_000 + episode)
        done = False
        while not done:
            action = rng.uniform(-MAX_TORQUE, MAX_TORQUE, size=1).astype(np.float32)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            rows.append((obs, action, next_obs, reward))
            obs, done = next_obs, terminated or truncated
    obs, actions, next_obs, rewards = (np.array(column, dtype=np.float32) for column in zip(*rows))
    return tuple(torch.from_numpy(x) for x in (obs, actions, next_obs, rewards))


def fit_dynamics(net, data, n_steps, lr=3e-3, batch_size=256, seed=0, loss=dynamics_loss):
    """Adam on ``loss`` over minibatches drawn (with a torch.Generator seeded by ``seed``) from
    ``data`` = (obs, actions, next_obs, rewards). Returns the loss of every step, shape (n_steps,)."""
    generator = torch.Generator().manual_seed(seed)
    optimizer = torch.optim.Adam(net.parameters(), lr=lr)
    n = data[0].shape[0]
    history = np.zeros(n_steps)
    for step in range(n_steps):
        batch = torch.randint(n, (batch_size,), generator=generator)
        value = loss(net, *(x[batch] for x in data))
        optimizer.zero_grad()
        value.backward()
        optimizer.step()
        history[step] = value.item()
    return history


def pendulum_step(obs, actions):
    """Pendulum-v1's true dynamics (gymnasium's equations, g = 10, m = l = 1, dt = 0.05) on
    numpy batches: obs (B, 3), actions (B, 1) -> (next_obs (B, 3), rewards (B,))."""
    cos, sin, speed = obs[:, 0], obs[:, 1], obs[:, 2]
    theta = np.arctan2(sin, cos)
    u = np.clip(actions[:, 0], -MAX_TORQUE, MAX_TORQUE)
    rewards = -(theta ** 2 + 0.1 * speed ** 2 + 0.001 * u ** 2)
    speed = np.clip(speed + (3 * 10.0 / 2 * np.sin(theta) + 3.0 * u) * 0.05, -8.0, 8.0)
    theta = theta + speed * 0.05
    return np.stack([np.cos(theta), np.sin(theta), speed], axis=1), rewards


def learned_step(net):
    """``pendulum_step``'s interface for the learned model (numpy in, numpy out)."""
    def step(obs, actions):
        with torch.no_grad():
            next_obs, rewards = predict_next(net, torch.as_tensor(obs, dtype=torch.float32),
                                             torch.as_tensor(actions, dtype=torch.float32))
        next_obs = next_obs.numpy().astype(float)
        # Keep (cos, sin) on the unit circle, so that errors do not leave the state space.
        next_obs[:, :2] /= np.linalg.norm(next_obs[:, :2], axis=1, keepdims=True)
        return next_obs, rewards.numpy().astype(float)
    return step


def multi_step_errors(step, obs, actions):
    """Prediction error after h = 1..H steps of an open-loop rollout of a model.

    Args:
        step: a model, ``step(obs (B, 3), actions (B, 1)) -> (next_obs, rewards)``.
        obs: the true observations of B trajectories, shape (B, H + 1, 3).
        actions: their actions, shape (B, H, 1).

    Returns:
        float array (H,): the mean over B of ||s_hat_h - s_h|| after h model steps.
    """
    predicted = obs[:, 0]
    errors = []
    for h in range(actions.shape[1]):
        predicted, _ = step(predicted, actions[:, h])
        errors.append(np.linalg.norm(predicted - obs[:, h + 1], axis=1).mean())
    return np.array(errors)


def random_shooting_action(step, obs, n_candidates, horizon, rng, gamma=1.0):
    """Random-shooting MPC: draw ``n_candidates`` torque sequences of length ``horizon``
    uniformly in [-2, 2], roll each out in the model ``step`` from ``obs`` (3,), and return the
    first action (shape (1,)) of the sequence with the highest predicted return."""
    plans = rng.uniform(-MAX_TORQUE, MAX_TORQUE, size=(n_candidates, horizon, 1))
    state = np.repeat(np.asarray(obs, dtype=float)[None], n_candidates, axis=0)
    returns = np.zeros(n_candidates)
    for h in range(horizon):
        state, rewards = step(state, plans[:, h])
        returns += gamma ** h * rewards
    return plans[np.argmax(returns), 0]


def mpc_episode(step, seed, n_candidates=200, horizon=15, episode_length=200, rng=None):
    """The return of one Pendulum-v1 episode (reset with ``seed``) controlled by random-shooting
    MPC with the model ``step``, or by the uniform random policy if ``step`` is None."""
    env = gym.make("Pendulum-v1", max_episode_steps=episode_length)
    rng = np.random.default_rng(seed) if rng is None else rng
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        if step is None:
            action = rng.uniform(-MAX_TORQUE, MAX_TORQUE, size=1)
        else:
            action = random_shooting_action(step, obs, n_candidates, horizon, rng)
        obs, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
        total += float(reward)
        done = terminated or truncated
    return total


def pendulum_experiment(seed=0, n_train_episodes=20, n_fit_steps=1500, horizon=50, n_mpc_episodes=3):
    """The page's experiment: fit the model on random data, measure its h-step errors on fresh
    random trajectories, and control with random-shooting MPC.

    Returns:
        dict: "loss" (n_fit_steps,), the training loss; "errors_learned" and "errors_true" (horizon,),
        the mean h-step error of the learned and the true model on 4 random trajectories;
        "returns" {"random", "true model", "learned model"}: arrays of n_mpc_episodes returns.
    """
    data = random_transitions(n_train_episodes, seed=seed)
    net = dynamics_net(64, seed=seed)
    loss = fit_dynamics(net, data, n_fit_steps, seed=seed)
    obs, actions, next_obs, _ = (x.numpy().astype(float) for x in random_transitions(4, seed=seed + 1))
    obs = obs.reshape(4, 200, 3)
    trajectories = np.concatenate([obs[:, :horizon], next_obs.reshape(4, 200, 3)[:, horizon - 1:horizon]], axis=1)
    plans = actions.reshape(4, 200, 1)[:, :horizon]
    learned = learned_step(net)
    returns = {name: np.array([mpc_episode(step, seed=1000 + seed * 100 + e) for e in range(n_mpc_episodes)])
               for name, step in (("random", None), ("true model", pendulum_step), ("learned model", learned))}
    return {"loss": loss, "errors_learned": multi_step_errors(learned, trajectories, plans),
            "errors_true": multi_step_errors(pendulum_step, trajectories, plans), "returns": returns}
