"""Chapter 6 torch reference code: the REINFORCE surrogate loss, n-step returns, the A2C loss
and update, and DDPG's target, update and exploration. Tiny networks with given weights
(torch.manual_seed) and fixed batches; no training runs here except the one-second corridor A2C."""
import numpy as np
import pytest
import torch

import rlcourse  # noqa: F401
from solutions import actor_critic as ac
from solutions import ddpg, dqn
from solutions import policy_gradient as pg

torch.set_num_threads(1)


def test_reinforce_loss_gradient_is_minus_the_books_estimate():
    # A linear softmax policy: -grad of the loss must equal (1/m) sum gamma^t G_t x-score, the
    # closed-form score of solutions.policy_gradient.
    rng = np.random.default_rng(0)
    features, actions = rng.normal(size=(5, 3, 4)), rng.integers(3, size=5)
    returns, steps = rng.normal(size=5), np.array([0, 1, 2, 0, 1])
    theta = torch.tensor(rng.normal(size=4), requires_grad=True)
    log_probs = torch.log_softmax(torch.tensor(features) @ theta, -1)[torch.arange(5), torch.tensor(actions)]
    ac.reinforce_loss(log_probs, torch.tensor(returns), torch.tensor(steps), 0.9, 2).backward()
    scores = pg.softmax_score(theta.detach().numpy(), features, actions)
    expected = (0.9 ** steps * returns) @ scores / 2
    np.testing.assert_allclose(-theta.grad.numpy(), expected, atol=1e-12)


def test_nstep_returns_stop_at_terminated_and_bootstrap_at_truncated():
    rewards = torch.ones(4, 2)
    next_values = torch.tensor([[5.0, 5.0], [6.0, 6.0], [7.0, 7.0], [8.0, 8.0]])
    terminated = torch.tensor([[False, False], [True, False], [False, False], [False, False]])
    truncated = torch.tensor([[False, False], [False, False], [False, True], [False, False]])
    got = ac.nstep_returns(rewards, next_values, terminated, truncated, 0.5).numpy()
    # env 0: step 1 terminal -> G_1 = 1, G_0 = 1.5; steps 2, 3 bootstrap from V(S_4) = 8: G_3 = 5, G_2 = 3.5.
    # env 1: step 2 truncated -> G_2 = 1 + 0.5 * 7 = 4.5; G_1 = 3.25, G_0 = 2.625; G_3 = 5.
    np.testing.assert_allclose(got, [[1.5, 2.625], [1.0, 3.25], [3.5, 4.5], [5.0, 5.0]])


def test_a2c_loss_critic_gradient_comes_from_the_critic_alone():
    rng = np.random.default_rng(1)
    logits = torch.tensor(rng.normal(size=(4, 3)), requires_grad=True)
    values = torch.tensor(rng.normal(size=4), requires_grad=True)
    returns = torch.tensor(rng.normal(size=4))
    ac.a2c_loss(logits, values, torch.tensor([0, 2, 1, 1]), returns, 0.5, 0.1).backward()
    np.testing.assert_allclose(values.grad.numpy(), (-2 * 0.5 * (returns - values) / 4).detach().numpy())
    # The logits' gradient is that of the actor and entropy terms alone, with a constant advantage.
    advantage = returns - values.detach()
    logits2 = logits.detach().clone().requires_grad_()
    dist2 = torch.distributions.Categorical(logits=logits2)
    (-(dist2.log_prob(torch.tensor([0, 2, 1, 1])) * advantage).mean() - 0.1 * dist2.entropy().mean()).backward()
    np.testing.assert_allclose(logits.grad.numpy(), logits2.grad.numpy(), atol=1e-12)


def test_a2c_learns_the_corridor_with_the_state_visible():
    greedy, recent = ac.a2c_corridor(100, seed=3)
    np.testing.assert_array_equal(greedy, [1, 0, 1])
    assert recent > -3.6  # the optimum is -3


def _ddpg_setup(seed):
    torch.manual_seed(seed)
    nets = [ddpg.Actor(3, 1, (8,), 2.0, torch.float64), ddpg.Critic(3, 1, (8,), torch.float64),
            ddpg.Actor(3, 1, (8,), 2.0, torch.float64), ddpg.Critic(3, 1, (8,), torch.float64)]
    rng = np.random.default_rng(seed)
    batch = dqn.Batch(torch.tensor(rng.normal(size=(5, 3))), torch.tensor(rng.uniform(-2, 2, size=(5, 1))),
                      torch.tensor(rng.normal(size=5)), torch.tensor(rng.normal(size=(5, 3))),
                      torch.tensor([0.0, 1.0, 0.0, 0.0, 1.0], dtype=torch.float64))
    return nets, batch


def test_ddpg_target_uses_both_target_networks_and_stops_at_terminal():
    (actor, critic, actor_t, critic_t), batch = _ddpg_setup(0)
    y = ddpg.ddpg_target(batch, actor_t, critic_t, 0.9)
    q = critic_t(batch.next_observations, actor_t(batch.next_observations)).detach()
    np.testing.assert_allclose(y.numpy(), (batch.rewards + 0.9 * (1 - batch.terminated) * q).numpy())
    assert not y.requires_grad


def test_ddpg_update_actor_step_leaves_the_critic_and_targets_move_by_tau():
    (actor, critic, actor_t, critic_t), batch = _ddpg_setup(1)
    # The critic after one update must equal a critic that took only its own SGD step.
    copy = ddpg.Critic(3, 1, (8,), torch.float64)
    copy.load_state_dict(critic.state_dict())
    y = ddpg.ddpg_target(batch, actor_t, critic_t, 0.9)
    copy_opt = torch.optim.SGD(copy.parameters(), lr=0.1)
    ((copy(batch.observations, batch.actions) - y) ** 2).mean().backward()
    copy_opt.step()
    before_t = [p.detach().clone() for p in critic_t.parameters()]
    actor_before = [p.detach().clone() for p in actor.parameters()]
    ddpg.ddpg_update(batch, actor, critic, actor_t, critic_t, torch.optim.SGD(actor.parameters(), lr=0.1),
                     torch.optim.SGD(critic.parameters(), lr=0.1), 0.9, 0.25)
    for p, q in zip(critic.parameters(), copy.parameters()):
        torch.testing.assert_close(p, q)
    for target, online, old in zip(critic_t.parameters(), critic.parameters(), before_t):
        torch.testing.assert_close(target, 0.25 * online + 0.75 * old)
    assert any(not torch.equal(p, q) for p, q in zip(actor.parameters(), actor_before)), "the actor did not move"


def test_exploration_action_is_clipped_and_seeded():
    torch.manual_seed(2)
    actor = ddpg.Actor(3, 2, (8,), 1.0, torch.float64)
    low, high = np.array([-1.0, -0.1]), np.array([1.0, 0.1])
    draws = np.array([ddpg.exploration_action(actor, np.ones(3), 1.0, low, high, np.random.default_rng(i))
                      for i in range(200)])
    assert np.all(draws >= low) and np.all(draws <= high)
    assert np.mean(np.abs(draws[:, 1]) == 0.1) > 0.8  # sigma 1 against a bound of 0.1: mostly clipped
    again = ddpg.exploration_action(actor, np.ones(3), 1.0, low, high, np.random.default_rng(0))
    np.testing.assert_array_equal(again, draws[0])


def test_trainers_return_their_evaluations():
    run = ac.train_reinforce(ac.ReinforceConfig(total_steps=600, eval_every=300, eval_episodes=1), seed=0)
    assert run.eval_steps.tolist() == [300, 600] and run.eval_returns.shape == (2,)
    run = ddpg.train_ddpg(ddpg.DDPGConfig(total_steps=300, learning_starts=200, eval_every=300, eval_episodes=1), 0)
    assert run.eval_steps.tolist() == [300] and run.eval_returns[0] < 0
