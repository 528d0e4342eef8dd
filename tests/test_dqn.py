"""Chapter 5 DQN pieces: the replay buffer, the epsilon schedule, the targets, the loss and its
gradient, the target-network updates, one training step and the training loop.

Torch checks use tiny networks with given weights, float64 and fixed batches; expected values
are worked out by hand (in the comments) or by plain tensor arithmetic written here.
"""
import numpy as np
import pytest
import torch
from torch import nn

from solutions import dqn

torch.set_num_threads(1)


def _filled(capacity, n, obs_dim=2):
    buffer = dqn.new_replay_buffer(capacity, (obs_dim,), dtype=np.float64)
    for i in range(n):
        dqn.store_transition(buffer, np.full(obs_dim, i), i % 3, float(i), np.full(obs_dim, i + 0.5), i % 2 == 1)
    return buffer


def _linear(weight, bias):
    """A Linear layer (float64) with the given weights: Q(s, .) = W s + b."""
    layer = nn.Linear(len(weight[0]), len(weight), dtype=torch.float64)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor(weight, dtype=torch.float64))
        layer.bias.copy_(torch.tensor(bias, dtype=torch.float64))
    return layer


def _batch(observations, actions, rewards, next_observations, terminated):
    f = lambda x: torch.tensor(x, dtype=torch.float64)  # noqa: E731
    return dqn.Batch(f(observations), torch.tensor(actions), f(rewards), f(next_observations), f(terminated))


# --- Replay buffer ----------------------------------------------------------------------------

def test_store_fills_slots_in_order_then_wraps_around():
    buffer = _filled(3, 2)
    assert (buffer.position, buffer.size) == (2, 2)
    buffer = _filled(3, 5)  # transitions 3 and 4 replace 0 and 1
    assert (buffer.position, buffer.size) == (2, 3)
    assert buffer.rewards.tolist() == [3.0, 4.0, 2.0]
    assert buffer.actions.tolist() == [0, 1, 2]
    assert buffer.observations[:, 0].tolist() == [3.0, 4.0, 2.0]
    assert buffer.next_observations[:, 0].tolist() == [3.5, 4.5, 2.5]
    assert buffer.terminated.tolist() == [True, False, False]


def test_sample_draws_only_filled_slots_uniformly_and_repeats_with_the_seed():
    buffer = _filled(10, 3)
    batch = dqn.sample_batch(buffer, 3000, np.random.default_rng(0))
    rewards = batch.rewards.numpy()
    assert set(rewards.tolist()) == {0.0, 1.0, 2.0}
    assert np.all(np.abs(np.bincount(rewards.astype(int)) / 3000 - 1 / 3) < 0.03)
    # each row is one transition: its columns belong together
    assert np.array_equal(batch.observations[:, 0].numpy(), rewards)
    assert np.array_equal(batch.next_observations[:, 1].numpy(), rewards + 0.5)
    assert np.array_equal(batch.actions.numpy(), rewards.astype(int) % 3)
    assert np.array_equal(batch.terminated.numpy(), (rewards.astype(int) % 2 == 1).astype(float))
    assert batch.actions.dtype == torch.int64 and batch.terminated.dtype == torch.float64
    again = dqn.sample_batch(buffer, 3000, np.random.default_rng(0))
    assert torch.equal(again.rewards, batch.rewards)


def test_buffer_refuses_bad_capacity_and_empty_sampling():
    with pytest.raises(ValueError, match="capacity"):
        dqn.new_replay_buffer(0, (2,))
    with pytest.raises(ValueError, match="empty"):
        dqn.sample_batch(dqn.new_replay_buffer(4, (2,)), 2, np.random.default_rng(0))


def test_buffer_holds_continuous_actions():
    buffer = dqn.new_replay_buffer(4, (3,), action_shape=(2,), action_dtype=np.float32)
    dqn.store_transition(buffer, np.ones(3), np.array([0.5, -0.5]), 1.0, np.zeros(3), False)
    batch = dqn.sample_batch(buffer, 2, np.random.default_rng(1))
    assert batch.actions.shape == (2, 2) and batch.actions[0].tolist() == [0.5, -0.5]


# --- Epsilon schedule -------------------------------------------------------------------------

def test_linear_epsilon_starts_decays_and_stays():
    values = [dqn.linear_epsilon(t, 1.0, 0.1, 10) for t in (0, 1, 5, 10, 11, 1000)]
    assert np.allclose(values, [1.0, 0.91, 0.55, 0.1, 0.1, 0.1])


# --- Targets and loss -------------------------------------------------------------------------

# Q(s, .) = W s + b with two actions; s' = (1, 2) gives online Q = (3, 1), target Q = (0, 5).
ONLINE = ([[1.0, 1.0], [1.0, 0.0]], [0.0, 0.0])
TARGET = ([[2.0, -1.0], [1.0, 2.0]], [0.0, 0.0])


def test_dqn_target_bootstraps_unless_terminated_and_has_no_gradient():
    batch = _batch([[0.0, 0.0]] * 2, [0, 1], [1.0, 2.0], [[1.0, 2.0]] * 2, [0.0, 1.0])
    target = dqn.dqn_target(_linear(*TARGET), batch, 0.5)
    assert torch.allclose(target, torch.tensor([1.0 + 0.5 * 5.0, 2.0], dtype=torch.float64))
    assert not target.requires_grad


def test_double_dqn_target_selects_online_and_evaluates_target():
    batch = _batch([[0.0, 0.0]] * 2, [0, 1], [1.0, 2.0], [[1.0, 2.0]] * 2, [0.0, 1.0])
    target = dqn.double_dqn_target(_linear(*ONLINE), _linear(*TARGET), batch, 0.5)
    # online argmax is action 0 (3 > 1), the target net values it at 0
    assert torch.allclose(target, torch.tensor([1.0, 2.0], dtype=torch.float64))
    assert not target.requires_grad


def test_q_taken_gathers_the_taken_action_of_each_row():
    net = _linear(*ONLINE)
    observations = torch.tensor([[1.0, 2.0], [3.0, -1.0], [0.5, 0.5]], dtype=torch.float64)
    got = dqn.q_taken(net, observations, torch.tensor([1, 0, 1]))
    assert torch.allclose(got, torch.tensor([1.0, 2.0, 0.5], dtype=torch.float64))


def test_loss_is_huber_of_taken_q_and_its_gradient_is_the_semi_gradient():
    observations = [[1.0, 0.0], [0.0, 3.0], [1.0, 1.0]]
    batch = _batch(observations, [0, 1, 0], [0.5, -1.0, 4.0], [[1.0, 2.0], [0.0, 1.0], [2.0, 0.0]], [0, 0, 1])
    for target_is_online in (False, True):
        net = _linear(*ONLINE)
        target_net = net if target_is_online else _linear(*TARGET)
        loss = dqn.dqn_loss(net, target_net, batch, 0.9)
        with torch.no_grad():
            y = batch.rewards + 0.9 * (1 - batch.terminated) * target_net(batch.next_observations).max(1).values
            q = net(batch.observations)[torch.arange(3), batch.actions]
            diff = q - y
            huber = torch.where(diff.abs() < 1, 0.5 * diff ** 2, diff.abs() - 0.5).mean()
        assert torch.allclose(loss, huber)
        loss.backward()
        # d loss / d W[a] = mean_i clip(diff_i, -1, 1) s_i [A_i = a]: the target is a constant
        clipped = diff.clamp(-1, 1) / 3
        expected = torch.zeros(2, 2, dtype=torch.float64)
        for i in range(3):
            expected[batch.actions[i]] += clipped[i] * batch.observations[i]
        assert torch.allclose(net.weight.grad, expected)
        if not target_is_online:
            assert target_net.weight.grad is None


def test_double_loss_uses_the_double_target():
    batch = _batch([[1.0, 0.0]], [0], [0.0], [[1.0, 2.0]], [0.0])
    online, target = _linear(*ONLINE), _linear(*TARGET)
    loss = dqn.dqn_loss(online, target, batch, 1.0, double=True)
    assert torch.allclose(loss, torch.tensor(0.5, dtype=torch.float64))  # Q = 1, y = 0: 0.5 * 1 ** 2
    assert torch.allclose(dqn.dqn_loss(online, target, batch, 1.0), torch.tensor(3.5, dtype=torch.float64))


# --- Target-network updates -------------------------------------------------------------------

def test_hard_update_copies_and_then_stays_independent():
    online, target = _linear(*ONLINE), _linear(*TARGET)
    dqn.hard_update(target, online)
    assert torch.equal(target.weight, online.weight) and torch.equal(target.bias, online.bias)
    with torch.no_grad():
        online.weight += 1
    assert torch.equal(target.weight, torch.tensor(ONLINE[0], dtype=torch.float64))


def test_soft_update_is_polyak_averaging():
    online, target = _linear(*ONLINE), _linear(*TARGET)
    dqn.soft_update(target, online, 0.25)
    expected = 0.25 * torch.tensor(ONLINE[0]) + 0.75 * torch.tensor(TARGET[0])
    assert torch.allclose(target.weight, expected.double())
    dqn.soft_update(target, online, 1.0)
    assert torch.allclose(target.weight, online.weight)
    assert not target.weight.requires_grad or target.weight.grad is None


def test_train_step_is_one_sgd_step_on_the_loss():
    batch = _batch([[1.0, 0.0], [0.0, 2.0]], [0, 1], [1.0, 0.0], [[1.0, 2.0], [1.0, 0.0]], [0, 1])
    net, target = _linear(*ONLINE), _linear(*TARGET)
    reference = _linear(*ONLINE)
    loss = dqn.dqn_loss(reference, target, batch, 0.9)
    loss.backward()
    optimizer = torch.optim.SGD(net.parameters(), lr=0.1)
    got = dqn.train_step(net, target, optimizer, batch, 0.9)
    assert got == pytest.approx(float(loss.detach()))
    assert torch.allclose(net.weight, reference.weight - 0.1 * reference.weight.grad)
    # a second step starts from zeroed gradients: it equals one fresh step from the new weights
    fresh = _linear(net.weight.detach().tolist(), net.bias.detach().tolist())
    dqn.dqn_loss(fresh, target, batch, 0.9).backward()
    dqn.train_step(net, target, optimizer, batch, 0.9)
    assert torch.allclose(net.weight, fresh.weight - 0.1 * fresh.weight.grad)


# --- Training loop ----------------------------------------------------------------------------

SMALL = dqn.DQNConfig(total_steps=600, learning_starts=200, eval_every=300, eval_episodes=2,
                      hidden=(16,), buffer_size=500, epsilon_decay_steps=300, target_every=100)


def test_train_dqn_repeats_with_the_seed_and_differs_across_seeds():
    a, b, c = dqn.train_dqn(SMALL, 3), dqn.train_dqn(SMALL, 3), dqn.train_dqn(SMALL, 4)
    assert a.eval_steps.tolist() == [300, 600]
    assert np.array_equal(a.eval_returns, b.eval_returns) and np.array_equal(a.start_q, b.start_q)
    assert not np.array_equal(a.episode_returns, c.episode_returns)
    # the discounted return of a CartPole episode of L steps is (1 - 0.99 ** L) / 0.01 < 100
    assert np.all(a.start_discounted < 100) and np.all(a.start_discounted > 0)


def test_batched_trainer_equals_the_single_seed_trainer_seed_by_seed():
    from solutions.dqn_figures import train_dqn_batched
    for extra in ({}, {"double": True, "tau": 0.1}):
        config = dqn.DQNConfig(**{**SMALL.__dict__, "total_steps": 400, "learning_starts": 100,
                                  "eval_every": 200, **extra})
        batched = train_dqn_batched(config, [3, 8], dtype=torch.float64)
        for seed, run in zip([3, 8], batched):
            single = dqn.train_dqn(config, seed, dtype=torch.float64)
            assert np.array_equal(run.episode_returns, single.episode_returns)
            assert np.array_equal(run.eval_returns, single.eval_returns)
            assert np.allclose(run.start_q, single.start_q, rtol=1e-9, atol=1e-12)
            assert np.allclose(run.start_discounted, single.start_discounted)
            for a, b in zip(run.q_net.parameters(), single.q_net.parameters()):
                assert torch.allclose(a, b, rtol=1e-9, atol=1e-12)
