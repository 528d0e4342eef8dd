"""Chapter 6 exercises: policy gradient (scores, returns-to-go, REINFORCE with and without a
baseline, A2C, DDPG)."""
from functools import lru_cache

import gymnasium as gym
import numpy as np
import torch

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import actor_critic as ac
from solutions import ddpg
from solutions import dqn
from solutions import policy_gradient as pg
from solutions.pg_figures import p_right

torch.set_num_threads(1)


def _raises_value_error(call):
    """1 if ``call()`` raises ValueError, else 0 (a report carries numbers only)."""
    try:
        call()
    except ValueError:
        return 1
    return 0


def _softmax_cases():
    rng = np.random.default_rng(61)
    theta, features, actions = rng.normal(size=3), rng.normal(size=(7, 4, 3)), rng.integers(4, size=7)
    big = np.array([[[900.0, 0.0], [0.0, 1.0], [-900.0, 0.0]]])  # preferences of +-900
    return {"theta": theta, "features": features, "actions": actions,
            "log_prob": pg.softmax_log_prob(theta, features, actions),
            "big_log_prob": pg.softmax_log_prob(np.array([1.0, 2.0]), big, np.array([1])),
            "score": pg.softmax_score(theta, features, actions),
            # an action index equal to A = 4 (there are 7 states, so only a check against A sees it)
            "log_prob_error": _raises_value_error(lambda: pg.softmax_log_prob(theta, features, np.array([0, 1, 2, 3, 4, 0, 1]))),
            "score_error": _raises_value_error(lambda: pg.softmax_score(theta, features, np.array([0, 1, 2, 3, 4, 0, 1])))}


def _gaussian_cases():
    rng = np.random.default_rng(62)
    mean, log_std, actions = rng.normal(size=(6, 2)), np.array([-0.7, 0.4]), rng.normal(size=(6, 2))
    d_mean, d_log_std = pg.gaussian_score(mean, log_std, actions)
    return {"mean": mean, "log_std": log_std, "actions": actions,
            "log_prob": pg.gaussian_log_prob(mean, log_std, actions), "d_mean": d_mean, "d_log_std": d_log_std}


def _returns_cases():
    rng = np.random.default_rng(63)
    rewards = rng.normal(size=12).round(2)
    ends = np.zeros(12, dtype=bool)
    ends[[2, 3, 8, 11]] = True  # episodes of 3, 1, 5 and 3 steps
    cut = np.zeros(7, dtype=bool)
    cut[1] = True  # an episode of 2 steps, then one the batch stops inside of
    return {"rewards": rewards, "ends": ends, "returns": pg.returns_to_go(rewards, ends, 0.8),
            "cut_returns": pg.returns_to_go(rewards[:7], cut, 0.7),
            "shape_error": _raises_value_error(lambda: pg.returns_to_go(rewards[:5], ends[:4], 0.8))}


def _reinforce_cases():
    rng = np.random.default_rng(64)
    theta = np.array([0.4, -0.3])
    actions = rng.integers(2, size=9)
    rewards = rng.normal(size=9).round(2)
    states = np.array([0, 1, 2, 1, 0, 0, 1, 2, 2])
    w = np.array([-1.0, 0.5, 2.0, 0.0])
    theta_b, w_b = pg.reinforce_baseline_update(theta, w, states, actions, rewards, 0.2, 0.3, 0.9)
    return {"theta": theta, "actions": actions, "rewards": rewards, "states": states, "w": w,
            "updated": pg.reinforce_update(theta, actions, rewards, 0.2, 0.9),
            "baseline_theta": theta_b, "baseline_w": w_b}


@lru_cache(maxsize=1)
def _plain_reinforce_band():
    """p(right) of REINFORCE without baseline (alpha 2^-13, 100 episodes, from p = 0.05)
    averaged over 3 runs: the reference's mean over 24 seeds +- 5 standard errors of a 3-run
    mean. It must exclude 0.05, the p of a theta never updated."""
    env = gym.make("rlcourse/ShortCorridor-v0", max_episode_steps=500)
    ps = np.array([p_right(pg.reinforce_corridor(env, 100, 2 ** -13, 1.0, np.random.default_rng(900 + s)).theta)
                   for s in range(24)])
    band = 5 * ps.std(ddof=1) / np.sqrt(3)
    low, high = float(ps.mean() - band), float(ps.mean() + band)
    assert low > 0.06, "the band must exclude the p(right) = 0.05 of a theta never updated"
    return {"plain_p_low": low, "plain_p_high": high}


@lru_cache(maxsize=1)
def _corridor_spread():
    """p(right) after 300 episodes with the baseline table, over 12 reference seeds: the mean
    and a band of 4 standard deviations (at least 0.1) around it; and the bounds of the mean
    return over the last 100 episodes."""
    env = gym.make("rlcourse/ShortCorridor-v0")
    runs = [pg.reinforce_corridor(env, 300, 2 ** -9, 1.0, np.random.default_rng(500 + s), alpha_w=2 ** -6)
            for s in range(12)]
    ps = np.array([p_right(r.theta) for r in runs])
    tails = np.array([r.returns[-100:].mean() for r in runs])
    band = max(4 * ps.std(ddof=1), 0.1)
    return {"p_low": float(ps.mean() - band), "p_high": float(ps.mean() + band),
            "tail_low": float(tails.min() - 3 * tails.std(ddof=1)), **_plain_reinforce_band()}


def _tiny_policy_batch():
    """A linear softmax policy with given weights on a fixed batch of 3 episodes."""
    torch.manual_seed(65)
    policy = torch.nn.Linear(3, 2, dtype=torch.float64)
    rng = np.random.default_rng(65)
    states = torch.as_tensor(rng.normal(size=(8, 3)))
    actions = torch.as_tensor(rng.integers(2, size=8))
    returns = torch.as_tensor(rng.normal(size=8).round(2))
    time_steps = torch.tensor([0, 1, 2, 0, 1, 0, 1, 2])
    return policy, states, actions, returns, time_steps


def _reinforce_loss_cases():
    policy, states, actions, returns, time_steps = _tiny_policy_batch()
    log_probs = torch.log_softmax(policy(states), -1).gather(1, actions[:, None]).squeeze(1)
    loss = ac.reinforce_loss(log_probs, returns, time_steps, 0.9, 3)
    loss.backward()
    return {"loss": loss.item(), "weight_grad": policy.weight.grad.numpy().copy(),
            "bias_grad": policy.bias.grad.numpy().copy()}


def _nstep_cases():
    rng = np.random.default_rng(66)
    rewards = rng.normal(size=(6, 3)).round(2)
    next_values = rng.normal(size=(6, 3)).round(2)
    terminated = np.zeros((6, 3), dtype=bool)
    truncated = np.zeros((6, 3), dtype=bool)
    terminated[[1, 4], [0, 2]] = True
    truncated[[2, 3], [1, 0]] = True
    terminated[5, 1] = True  # the rollout's last step ends an episode in env 1
    out = ac.nstep_returns(torch.as_tensor(rewards), torch.as_tensor(next_values), torch.as_tensor(terminated),
                           torch.as_tensor(truncated), 0.9)
    no_end = torch.zeros(1, 2, dtype=torch.bool)
    one_step = ac.nstep_returns(torch.as_tensor(rewards[:1, :2]), torch.as_tensor(next_values[:1, :2]), no_end, no_end, 0.9)
    return {"rewards": rewards, "next_values": next_values, "terminated": terminated, "truncated": truncated,
            "returns": out.numpy(), "one_step_returns": one_step.numpy()}


def _a2c_loss_cases():
    rng = np.random.default_rng(67)
    logits = torch.as_tensor(rng.normal(size=(6, 3)), dtype=torch.float64).requires_grad_()
    values = torch.as_tensor(rng.normal(size=6), dtype=torch.float64).requires_grad_()
    actions = torch.as_tensor(rng.integers(3, size=6))
    returns = torch.as_tensor(rng.normal(size=6).round(2))
    loss = ac.a2c_loss(logits, values, actions, returns, 0.5, 0.1)
    loss.backward()
    return {"logits": logits.detach().numpy(), "values": values.detach().numpy(), "actions": actions.numpy(),
            "returns": returns.numpy(), "loss": loss.item(), "logits_grad": logits.grad.numpy(),
            "values_grad": values.grad.numpy()}


def _a2c_nets(seed):
    torch.manual_seed(seed)
    actor, critic = torch.nn.Linear(3, 2, dtype=torch.float64), torch.nn.Linear(3, 1, dtype=torch.float64)
    return actor, critic


def _a2c_rollout(seed):
    rng = np.random.default_rng(seed)
    terminated = np.zeros((4, 2), dtype=bool)
    truncated = np.zeros((4, 2), dtype=bool)
    terminated[1, 0], truncated[2, 1] = True, True
    return ac.Rollout(torch.as_tensor(rng.normal(size=(4, 2, 3))), torch.as_tensor(rng.integers(2, size=(4, 2))),
                      torch.as_tensor(rng.normal(size=(4, 2)).round(2)), torch.as_tensor(rng.normal(size=(4, 2, 3))),
                      torch.as_tensor(terminated), torch.as_tensor(truncated))


def _flat(*nets):
    return np.concatenate([p.detach().numpy().ravel() for net in nets for p in net.parameters()])


def _a2c_update_cases():
    actor, critic = _a2c_nets(68)
    optimizer = torch.optim.SGD([*actor.parameters(), *critic.parameters()], lr=0.1)
    rollout = _a2c_rollout(68)
    losses = [ac.a2c_update(actor, critic, optimizer, rollout, 0.9, 1.0, 0.0) for _ in range(2)]
    greedy, recents = [], []
    for seed in range(10):
        g, r = ac.a2c_corridor(100, 700 + seed)
        greedy.append(g)
        recents.append(r)
    return {"update_losses": losses, "updated_params": _flat(actor, critic),
            "recent_low": float(min(recents) - 3 * np.std(recents, ddof=1))}


def _ddpg_nets(seed):
    torch.manual_seed(seed)
    nets = [ddpg.Actor(3, 1, (8,), 2.0, torch.float64), ddpg.Critic(3, 1, (8,), torch.float64),
            ddpg.Actor(3, 1, (8,), 2.0, torch.float64), ddpg.Critic(3, 1, (8,), torch.float64)]
    return nets


def _ddpg_batch(seed):
    rng = np.random.default_rng(seed)
    terminated = np.zeros(6)
    terminated[[1, 4]] = 1.0
    return dqn.Batch(torch.as_tensor(rng.normal(size=(6, 3))), torch.as_tensor(rng.uniform(-2, 2, size=(6, 1))),
                     torch.as_tensor(rng.normal(size=6).round(2)), torch.as_tensor(rng.normal(size=(6, 3))),
                     torch.as_tensor(terminated))


def _ddpg_target_cases():
    actor, critic, actor_target, critic_target = _ddpg_nets(69)
    return {"target": ddpg.ddpg_target(_ddpg_batch(69), actor_target, critic_target, 0.95).numpy()}


def _ddpg_update_cases():
    actor, critic, actor_target, critic_target = _ddpg_nets(70)
    actor_opt = torch.optim.SGD(actor.parameters(), lr=0.1)
    critic_opt = torch.optim.SGD(critic.parameters(), lr=0.1)
    stale = _ddpg_batch(70)
    critic(stale.observations, stale.actions).sum().backward()  # gradients left over from elsewhere
    losses = [ddpg.ddpg_update(_ddpg_batch(70 + i), actor, critic, actor_target, critic_target, actor_opt,
                               critic_opt, 0.95, 0.1) for i in range(2)]
    return {"ddpg_losses": losses, "actor_params": _flat(actor), "critic_params": _flat(critic),
            "target_params": _flat(actor_target, critic_target)}


def _exploration_cases():
    torch.manual_seed(71)
    actor = ddpg.Actor(3, 2, (8,), 1.0, torch.float64)
    rng = np.random.default_rng(71)
    observation = rng.normal(size=3)
    low, high = np.array([-1.0, -0.2]), np.array([1.0, 0.2])
    actions = [ddpg.exploration_action(actor, observation, 0.3, low, high, np.random.default_rng(72))
               for _ in range(1)]
    return {"observation": observation, "action": actions[0]}


SETUP = """
import numpy as np
import gymnasium as gym
import torch
from torch import nn
from dataclasses import dataclass

import rlcourse  # registers the course environments
from rlcourse.checks import check_between, check_close, check_equal

torch.set_num_threads(1)  # the grader gives each notebook one core
"""

ASSIGNMENT = Assignment("ch06_pg", [
    introduction("Chapter 6 exercises: policy gradient", """
        Use only the random generators you are given (`rng`, a numpy Generator), never
        `np.random.seed`, numpy's global random functions or torch's global seed. Part 1 is
        numpy; parts 2-4 use torch (CPU, one thread). Array arguments are numpy arrays in part 1
        and torch tensors in parts 2-4, as the docstrings say (the tests never pass lists). `rewards[t]` is $R_{t+1}$. The REINFORCE
        updates follow the book's convention: the term of step $t$ carries $\\gamma^t$.
        `terminated` means the next state is terminal (its value is 0); `truncated` (a time
        limit) does not: there the return still bootstraps.
    """),
    Code(SETUP, "setup"),
    Markdown("""
        ## 1. Scores of softmax and Gaussian policies

        A linear softmax policy has preferences $h(s, a, \\theta) = \\theta^\\top x(s, a)$ and
        $\\pi(a|s) = e^{h(s,a)} / \\sum_b e^{h(s,b)}$. Its score is
        $\\nabla_\\theta \\ln \\pi(a|s) = x(s, a) - \\sum_b \\pi(b|s) x(s, b)$. Features come as an
        array `features[n, a, :]` $= x(S_n, a)$. The helpers below are given.
    """),
    Given((pg._check_actions, pg.softmax_probabilities), "given_softmax"),
    Exercise(pg.softmax_log_prob),
    Test("softmax_log_prob_values", 1, visible="""
        # Two states, two actions, theta = (1, 0): preferences (1, 0) and (0, 1).
        features = np.array([[[1.0, 0.0], [0.0, 1.0]], [[0.0, 1.0], [1.0, 0.0]]])
        got = softmax_log_prob(np.array([1.0, 0.0]), features, np.array([0, 0]))
        check_close(got, [1 - np.log(1 + np.e), -np.log(1 + np.e)], "softmax_log_prob on two states")
    """, hidden="""
        check_close(softmax_log_prob($theta, $features, $actions), $log_prob,
                    "softmax_log_prob on 7 random states with 4 actions and 3 features")
        big = np.array([[[900.0, 0.0], [0.0, 1.0], [-900.0, 0.0]]])
        check_close(softmax_log_prob(np.array([1.0, 2.0]), big, np.array([1])), $big_log_prob,
                    "softmax_log_prob with preferences of +-900 (subtract the largest before exp)")
        def raises_value_error(call):
            try:
                call()
            except ValueError:
                return 1
            except Exception:
                return 0
            return 0
        check_equal(raises_value_error(lambda: softmax_log_prob($theta, $features, np.array([0, 1, 2, 3, 4, 0, 1]))),
                    $log_prob_error, "1 if softmax_log_prob raised ValueError for an action outside 0..A-1, else 0")
    """, expected=_softmax_cases),
    Exercise(pg.softmax_score),
    Test("softmax_score_values", 1, visible="""
        # Against autograd: the gradient of torch's log_softmax for each state.
        rng = np.random.default_rng(1)
        theta, features, actions = rng.normal(size=3), rng.normal(size=(4, 2, 3)), np.array([0, 1, 1, 0])
        t = torch.tensor(theta, requires_grad=True)
        log_pi = torch.log_softmax(torch.tensor(features) @ t, dim=-1)[torch.arange(4), torch.tensor(actions)]
        autograd = np.array([torch.autograd.grad(log_pi[n], t, retain_graph=True)[0].numpy() for n in range(4)])
        check_close(softmax_score(theta, features, actions), autograd, "softmax_score against torch autograd")
    """, hidden="""
        check_close(softmax_score($theta, $features, $actions), $score,
                    "softmax_score on 7 random states with 4 actions and 3 features")
        def raises_value_error(call):
            try:
                call()
            except ValueError:
                return 1
            except Exception:
                return 0
            return 0
        check_equal(raises_value_error(lambda: softmax_score($theta, $features, np.array([0, 1, 2, 3, 4, 0, 1]))),
                    $score_error, "1 if softmax_score raised ValueError for an action outside 0..A-1, else 0")
    """, expected=_softmax_cases),
    Markdown("""
        A Gaussian policy draws each action dimension from $\\mathcal N(\\mu(s), \\sigma^2)$ with
        $\\sigma = e^{\\text{log\\_std}}$:
        $\\ln \\pi(a|s) = \\sum_i \\left[-\\frac{(a_i - \\mu_i)^2}{2\\sigma_i^2} - \\ln \\sigma_i - \\frac12 \\ln 2\\pi\\right]$.
    """),
    Exercise(pg.gaussian_log_prob),
    Test("gaussian_log_prob_values", 1, visible="""
        got = gaussian_log_prob(np.array([[0.0]]), np.array([0.0]), np.array([[1.0]]))
        check_close(got, [-0.5 - 0.5 * np.log(2 * np.pi)], "gaussian_log_prob of a = 1 under N(0, 1)")
    """, hidden="""
        check_close(gaussian_log_prob($mean, $log_std, $actions), $log_prob,
                    "gaussian_log_prob of 6 actions in 2 dimensions, log_std = (-0.7, 0.4)")
    """, expected=_gaussian_cases),
    Exercise(pg.gaussian_score),
    Test("gaussian_score_values", 1, visible="""
        # Against torch autograd on one action in 2 dimensions.
        m, s = torch.tensor([[0.5, -1.0]], requires_grad=True), torch.tensor([[0.2, -0.3]], requires_grad=True)
        torch.distributions.Normal(m, s.exp()).log_prob(torch.tensor([[1.0, 0.0]])).sum().backward()
        d_mean, d_log_std = gaussian_score(np.array([[0.5, -1.0]]), np.array([0.2, -0.3]), np.array([[1.0, 0.0]]))
        check_close(d_mean, m.grad.numpy(), "d ln pi / d mu")
        check_close(d_log_std, s.grad.numpy(), "d ln pi / d log_std")
    """, hidden="""
        d_mean, d_log_std = gaussian_score($mean, $log_std, $actions)
        check_close(d_mean, $d_mean, "d ln pi / d mu of 6 actions in 2 dimensions")
        check_close(d_log_std, $d_log_std, "d ln pi / d log_std of 6 actions in 2 dimensions")
    """, expected=_gaussian_cases),
    Markdown("""
        ## 2. Returns-to-go and REINFORCE on the short corridor

        A batch holds several episodes laid end to end; `episode_ends[t]` is true at the last step
        of each. The return-to-go $G_t$ sums the discounted rewards from step $t$ to the end of
        *its own* episode (causality: what happened before $t$ does not count).
    """),
    Exercise(pg.returns_to_go),
    Test("returns_to_go_values", 2, visible="""
        got = returns_to_go(np.array([1.0, 2.0, 3.0, 4.0]), np.array([False, True, False, True]), 0.5)
        check_close(got, [2.0, 2.0, 5.0, 4.0], "returns_to_go of two episodes of 2 steps, gamma 0.5")
    """, hidden="""
        check_close(returns_to_go($rewards, $ends, 0.8), $returns,
                    "returns_to_go of four episodes of 3, 1, 5 and 3 steps, gamma 0.8")
        cut = np.zeros(7, dtype=bool)
        cut[1] = True
        check_close(returns_to_go(np.array($rewards)[:7], cut, 0.7), $cut_returns,
                    "returns_to_go of a batch of 7 steps that stops inside its second episode, gamma 0.7")
        def raises_value_error(call):
            try:
                call()
            except ValueError:
                return 1
            except Exception:
                return 0
            return 0
        check_equal(raises_value_error(lambda: returns_to_go(np.array($rewards)[:5], np.array($ends)[:4], 0.8)), $shape_error,
                    "1 if returns_to_go raised ValueError for 5 rewards and 4 episode_ends, else 0")
    """, expected=_returns_cases),
    Markdown("""
        The short corridor (Sutton & Barto Example 13.1, `rlcourse/ShortCorridor-v0`): states 0, 1, 2
        and the goal 3, reward $-1$ on every step; in state 1 the actions are switched. The book's
        policy has the same features in every state, `CORRIDOR_FEATURES[a]` $= x(s, a)$, so it cannot
        tell the states apart. REINFORCE (book convention) after an episode:
        $\\theta \\leftarrow \\theta + \\alpha \\sum_t \\gamma^t G_t \\nabla \\ln \\pi(A_t|\\theta)$, every
        score at the $\\theta$ the episode started with.
    """),
    Code("""
        LEFT, RIGHT = 0, 1
        CORRIDOR_FEATURES = np.array([[0.0, 1.0],   # x(s, left)
                                      [1.0, 0.0]])  # x(s, right)
        CORRIDOR_THETA0 = np.array([-0.5, 0.5]) * np.log(19.0)  # pi(right) = 0.05
    """, "given_corridor"),
    Exercise(pg.reinforce_update),
    Test("reinforce_update_values", 2, visible="""
        # One episode of two steps (right, right), rewards -1, -1, gamma 1, from theta = 0
        # (p = 0.5): G = -2, -1 and scores +-0.5, so theta moves by alpha * (-1.5) * (1, -1).
        got = reinforce_update(np.zeros(2), np.array([1, 1]), np.array([-1.0, -1.0]), 0.1, 1.0)
        check_close(got, [-0.15, 0.15], "theta after one episode")
    """, hidden="""
        check_close(reinforce_update($theta, $actions, $rewards, 0.2, 0.9), $updated,
                    "theta after a random episode of 9 steps, alpha 0.2, gamma 0.9")
    """, expected=_reinforce_cases),
    Markdown("""
        With a baseline table $\\hat v(s, \\mathbf w) = w_s$: for $t = 0, \\dots, T-1$ in turn,
        $\\delta_t = G_t - w_{S_t}$ and $w_{S_t} \\leftarrow w_{S_t} + \\alpha^w \\delta_t$; then
        $\\theta \\leftarrow \\theta + \\alpha^\\theta \\sum_t \\gamma^t \\delta_t \\nabla \\ln \\pi(A_t|\\theta)$.
    """),
    Exercise(pg.reinforce_baseline_update),
    Test("reinforce_baseline_values", 2, visible="""
        # States 0, 1 then the goal, actions right, left; w = (-2, -1, 0, 0), gamma 1:
        # delta_0 = -2 - (-2) = 0 and delta_1 = -1 - (-1) = 0, so nothing moves.
        theta, w = reinforce_baseline_update(np.zeros(2), np.array([-2.0, -1.0, 0.0, 0.0]), np.array([0, 1]),
                                             np.array([1, 0]), np.array([-1.0, -1.0]), 0.5, 0.5, 1.0)
        check_close(theta, [0.0, 0.0], "theta when the baseline equals every return")
        check_close(w, [-2.0, -1.0, 0.0, 0.0], "w when the baseline equals every return")
    """, hidden="""
        w_in = np.array($w)
        theta, w = reinforce_baseline_update($theta, w_in, $states, $actions, $rewards, 0.2, 0.3, 0.9)
        check_close(theta, $baseline_theta, "theta after a random episode of 9 steps with a baseline, gamma 0.9")
        check_close(w, $baseline_w, "w after that episode (alpha_w 0.3)")
        check_close(w_in, $w, "the array w passed in, after the call (the inputs must not change)")
    """, expected=_reinforce_cases),
    Given((pg.CorridorRun,), "given_corridor_run"),
    Exercise(pg.reinforce_corridor),
    Test("reinforce_corridor_learns", 2, visible="""
        # Figure 13.2's step sizes: with the baseline, 300 episodes bring pi(right) near the best
        # p* = 2 - sqrt 2 = 0.59 and the return near v* = -11.66. Episodes are cut at 500 steps
        # (those of the runs below take at most 174), so a policy that learns the wrong way
        # is caught in seconds, not minutes.
        env = gym.make("rlcourse/ShortCorridor-v0", max_episode_steps=500)
        run = reinforce_corridor(env, 300, 2 ** -9, 1.0, np.random.default_rng(3), alpha_w=2 ** -6)
        p = softmax_probabilities(np.asarray(run.theta, dtype=float), CORRIDOR_FEATURES)[RIGHT]
        check_between(p, 0.35, 0.85, "pi(right) after 300 episodes")
        check_between(np.mean(run.returns[-100:]), -16.0, -9.0, "the mean return of episodes 201..300")
    """, hidden="""
        # Two more runs: pi(right) within 4 reference spreads of the reference's mean over 12 seeds.
        runs = [reinforce_corridor(env, 300, 2 ** -9, 1.0, np.random.default_rng(30 + i), alpha_w=2 ** -6)
                for i in range(2)]
        ps = [softmax_probabilities(np.asarray(r.theta, dtype=float), CORRIDOR_FEATURES)[RIGHT] for r in runs]
        check_between(np.mean(ps), $p_low, $p_high, "pi(right) after 300 episodes, averaged over 2 runs")
        check_between(np.mean([np.mean(r.returns[-100:]) for r in runs]), $tail_low, -3.0,
                      "the mean return of episodes 201..300 over 2 runs")
        check_equal(np.shape(runs[0].returns), (300,), "the shape of run.returns")
        # Without alpha_w: plain REINFORCE, alpha 2^-13, 100 episodes from pi(right) = 0.05.
        plain = [reinforce_corridor(env, 100, 2 ** -13, 1.0, np.random.default_rng(60 + i)) for i in range(3)]
        check_between(np.mean([softmax_probabilities(np.asarray(r.theta, dtype=float), CORRIDOR_FEATURES)[RIGHT]
                               for r in plain]), $plain_p_low, $plain_p_high,
                      "pi(right) after 100 episodes of REINFORCE without baseline, averaged over 3 runs")
    """, expected=_corridor_spread),
    Markdown("""
        ## 3. REINFORCE and A2C in torch

        The surrogate loss $L(\\theta) = -\\frac1m \\sum_{\\text{steps}} \\gamma^t G_t \\ln \\pi_\\theta(A_t|S_t)$
        has $-\\nabla L$ equal to REINFORCE's estimate of $\\nabla J$, so an optimizer that *descends*
        $L$ ascends $J$.
    """),
    Exercise(ac.reinforce_loss),
    Test("reinforce_loss_gradient", 2, visible="""
        # One step, t = 1, G = 2, gamma 0.5, one episode: L = -0.5 * 2 * ln pi.
        log_p = torch.tensor([np.log(0.25)], requires_grad=True)
        loss = reinforce_loss(log_p, torch.tensor([2.0]), torch.tensor([1]), 0.5, 1)
        loss.backward()
        check_close(loss.item(), -np.log(0.25), "the loss")
        check_close(log_p.grad.numpy(), [-1.0], "d loss / d ln pi")
    """, hidden="""
        # A linear softmax policy with given weights on a fixed batch of 3 episodes.
        torch.manual_seed(65)
        policy = nn.Linear(3, 2, dtype=torch.float64)
        rng = np.random.default_rng(65)
        states, actions = torch.as_tensor(rng.normal(size=(8, 3))), torch.as_tensor(rng.integers(2, size=8))
        returns, steps = torch.as_tensor(rng.normal(size=8).round(2)), torch.tensor([0, 1, 2, 0, 1, 0, 1, 2])
        log_probs = torch.log_softmax(policy(states), -1).gather(1, actions[:, None]).squeeze(1)
        loss = reinforce_loss(log_probs, returns, steps, 0.9, 3)
        loss.backward()
        check_close(loss.item(), $loss, "the loss on 8 steps of 3 episodes, gamma 0.9")
        check_close(policy.weight.grad, $weight_grad, "the gradient of the policy's weights")
        check_close(policy.bias.grad, $bias_grad, "the gradient of the policy's bias")
    """, expected=_reinforce_loss_cases),
    Markdown("""
        A2C collects T steps of E environments (tensors of shape (T, E)) and bootstraps the
        n-step returns from the critic:
        $G_t = R_{t+1} + \\gamma (1 - \\text{terminated}_t) B_t$ with $B_t = \\hat v(S_{t+1})$ at the
        rollout's last step and where the episode was truncated, $B_t = G_{t+1}$ otherwise.
    """),
    Exercise(ac.nstep_returns),
    Test("nstep_returns_values", 2, visible="""
        # One environment, 3 steps: rewards 1, 1, 1, V(S_3) = 10, gamma 0.5: 1.75 + ... = (3, 4, 6).
        none = torch.zeros(3, 1, dtype=torch.bool)
        got = nstep_returns(torch.ones(3, 1), torch.tensor([[0.0], [0.0], [10.0]]), none, none, 0.5)
        check_close(got, [[3.0], [4.0], [6.0]], "n-step returns without episode ends")
        ended = torch.tensor([[False], [True], [False]])
        got = nstep_returns(torch.ones(3, 1), torch.tensor([[0.0], [0.0], [10.0]]), ended, none, 0.5)
        check_close(got, [[1.5], [1.0], [6.0]], "n-step returns when step 1 ends its episode (terminated)")
    """, hidden="""
        got = nstep_returns(torch.as_tensor($rewards), torch.as_tensor($next_values), torch.as_tensor($terminated),
                            torch.as_tensor($truncated), 0.9)
        check_close(got, $returns, "n-step returns of 6 steps of 3 environments with terminated and truncated steps")
        no_end = torch.zeros(1, 2, dtype=torch.bool)
        got = nstep_returns(torch.as_tensor($rewards)[:1, :2], torch.as_tensor($next_values)[:1, :2], no_end, no_end, 0.9)
        check_close(got, $one_step_returns, "n-step returns of a rollout of one step in 2 environments")
    """, expected=_nstep_cases),
    Markdown("""
        The A2C loss: actor $-\\text{mean}(A_t \\ln \\pi(A_t|S_t))$ with the advantage
        $A_t = G_t - \\hat v(S_t)$ **detached**, plus `value_coef` times the critic's mean squared error,
        minus `entropy_coef` times the mean entropy of $\\pi(\\cdot|S_t)$.
    """),
    Exercise(ac.a2c_loss),
    Test("a2c_actor_gradient", 2, visible="""
        # Uniform logits over 2 actions, V = 0, G = 1, entropy_coef 0: d loss / d logit of the
        # taken action is -(1 - 0.5) / 1 = -0.5, of the other +0.5.
        logits = torch.zeros(1, 2, requires_grad=True)
        a2c_loss(logits, torch.zeros(1, requires_grad=True), torch.tensor([1]), torch.tensor([1.0]), 0.5, 0.0).backward()
        check_close(logits.grad.numpy(), [[0.5, -0.5]], "d loss / d logits")
    """, hidden="""
        logits = torch.tensor($logits, requires_grad=True)
        values = torch.tensor($values, requires_grad=True)
        loss = a2c_loss(logits, values, torch.tensor($actions), torch.tensor($returns), 0.5, 0.1)
        loss.backward()
        check_close(logits.grad, $logits_grad, "d loss / d logits on 6 states, 3 actions, entropy_coef 0.1")
    """, expected=_a2c_loss_cases),
    Test("a2c_critic_gradient", 1, visible="""
        # The critic learns only from its own loss: d loss / d V = -2 * value_coef * (G - V) / N.
        values = torch.tensor([0.0, 1.0], requires_grad=True)
        a2c_loss(torch.zeros(2, 2, requires_grad=True), values, torch.tensor([0, 1]), torch.tensor([1.0, 1.0]),
                 0.5, 0.0).backward()
        check_close(values.grad.numpy(), [-0.5, 0.0], "d loss / d values")
    """, hidden="""
        logits = torch.tensor($logits, requires_grad=True)
        values = torch.tensor($values, requires_grad=True)
        a2c_loss(logits, values, torch.tensor($actions), torch.tensor($returns), 0.5, 0.1).backward()
        check_close(values.grad, $values_grad, "d loss / d values on 6 states (the actor's loss must not reach them)")
    """, expected=_a2c_loss_cases),
    Markdown("""
        One A2C update puts the pieces together. The rollout comes as a `Rollout`:
    """),
    Given((ac.Rollout,), "given_rollout"),
    Exercise(ac.a2c_update),
    Markdown("""
        The test below trains A2C on the short corridor with the state visible (one-hot
        observations), where right, left, right reaches the goal in 3 steps: the loop is given and
        calls your `a2c_update`.
    """),
    Given((ac.a2c_corridor,), "given_a2c_corridor"),
    Test("a2c_update_learns", 2, visible="""
        # Two updates with SGD on a fixed rollout change the weights; then A2C on the corridor.
        torch.manual_seed(0)
        actor, critic = nn.Linear(3, 2, dtype=torch.float64), nn.Linear(3, 1, dtype=torch.float64)
        before = torch.cat([p.detach().flatten().clone() for p in [*actor.parameters(), *critic.parameters()]])
        optimizer = torch.optim.SGD([*actor.parameters(), *critic.parameters()], lr=0.1)
        none = torch.zeros(2, 1, dtype=torch.bool)
        rollout = Rollout(torch.ones(2, 1, 3, dtype=torch.float64), torch.tensor([[0], [1]]),
                          torch.ones(2, 1, dtype=torch.float64), torch.ones(2, 1, 3, dtype=torch.float64), none, none)
        a2c_update(actor, critic, optimizer, rollout, 0.9, 0.5, 0.0)
        after = torch.cat([p.detach().flatten() for p in [*actor.parameters(), *critic.parameters()]])
        assert not torch.allclose(before, after), "a2c_update did not change any weight"
        greedy, recent = a2c_corridor(100, seed=1)
        check_equal(greedy, [1, 0, 1], "the greedy actions in states 0, 1, 2 after 100 A2C updates")
    """, hidden="""
        torch.manual_seed(68)
        actor, critic = nn.Linear(3, 2, dtype=torch.float64), nn.Linear(3, 1, dtype=torch.float64)
        optimizer = torch.optim.SGD([*actor.parameters(), *critic.parameters()], lr=0.1)
        rng = np.random.default_rng(68)
        terminated, truncated = torch.zeros(4, 2, dtype=torch.bool), torch.zeros(4, 2, dtype=torch.bool)
        terminated[1, 0], truncated[2, 1] = True, True
        rollout = Rollout(torch.as_tensor(rng.normal(size=(4, 2, 3))), torch.as_tensor(rng.integers(2, size=(4, 2))),
                          torch.as_tensor(rng.normal(size=(4, 2)).round(2)), torch.as_tensor(rng.normal(size=(4, 2, 3))),
                          terminated, truncated)
        losses = [a2c_update(actor, critic, optimizer, rollout, 0.9, 1.0, 0.0) for _ in range(2)]
        check_close(losses, $update_losses, "the losses a2c_update returns on two updates with SGD (value_coef 1)")
        check_close(torch.cat([p.detach().flatten() for p in [*actor.parameters(), *critic.parameters()]]),
                    $updated_params, "the actor's and critic's weights after those two updates")
        results = [a2c_corridor(100, seed=40 + i) for i in range(2)]
        check_close([r[0] for r in results], [[1, 0, 1]] * 2, "the greedy actions after 100 A2C updates, 2 seeds")
        check_between(np.mean([r[1] for r in results]), $recent_low, -3.0,
                      "the mean return in the last 25 updates of 2 runs")
    """, expected=_a2c_update_cases),
    Markdown("""
        ## 4. DDPG

        A deterministic actor $\\mu_\\theta(s)$ and a critic $Q_\\phi(s, a)$ with target copies; the
        critic regresses on $y = r + \\gamma (1 - d) Q_{\\phi'}(s', \\mu_{\\theta'}(s'))$. The networks,
        chapter 5's `Batch` and soft update are given.
    """),
    Given((dqn.mlp, dqn.Batch, dqn.soft_update, ddpg.Actor, ddpg.Critic), "given_ddpg"),
    Exercise(ddpg.ddpg_target),
    Test("ddpg_target_values", 2, visible="""
        torch.manual_seed(0)
        actor_t, critic_t = Actor(3, 1, (4,), 2.0, torch.float64), Critic(3, 1, (4,), torch.float64)
        batch = Batch(torch.zeros(2, 3, dtype=torch.float64), torch.zeros(2, 1, dtype=torch.float64),
                      torch.tensor([1.0, 1.0], dtype=torch.float64), torch.ones(2, 3, dtype=torch.float64),
                      torch.tensor([0.0, 1.0], dtype=torch.float64))
        y = ddpg_target(batch, actor_t, critic_t, 0.5)
        q_next = critic_t(batch.next_observations, actor_t(batch.next_observations)).detach()
        check_close(y.detach(), [1.0 + 0.5 * float(q_next[0]), 1.0], "y for a step that continues and one that terminates")
        assert not y.requires_grad, "the target must carry no gradient"
    """, hidden="""
        torch.manual_seed(69)
        actor, critic = Actor(3, 1, (8,), 2.0, torch.float64), Critic(3, 1, (8,), torch.float64)
        actor_target, critic_target = Actor(3, 1, (8,), 2.0, torch.float64), Critic(3, 1, (8,), torch.float64)
        rng = np.random.default_rng(69)
        terminated = np.zeros(6)
        terminated[[1, 4]] = 1.0
        batch = Batch(torch.as_tensor(rng.normal(size=(6, 3))), torch.as_tensor(rng.uniform(-2, 2, size=(6, 1))),
                      torch.as_tensor(rng.normal(size=6).round(2)), torch.as_tensor(rng.normal(size=(6, 3))),
                      torch.as_tensor(terminated))
        y = ddpg_target(batch, actor_target, critic_target, 0.95)
        check_close(y.detach(), $target, "y on a batch of 6 with given online and target networks (gamma 0.95)")
        check_equal(int(y.requires_grad), 0, "whether y carries a gradient (it must not: compute it under torch.no_grad)")
    """, expected=_ddpg_target_cases),
    Exercise(ddpg.ddpg_update),
    Test("ddpg_update_values", 3, visible="""
        # The actor's step must leave the critic as the critic's own step left it.
        torch.manual_seed(1)
        actor, critic = Actor(3, 1, (4,), 2.0, torch.float64), Critic(3, 1, (4,), torch.float64)
        actor_t, critic_t = Actor(3, 1, (4,), 2.0, torch.float64), Critic(3, 1, (4,), torch.float64)
        a_opt, c_opt = torch.optim.SGD(actor.parameters(), lr=0.1), torch.optim.SGD(critic.parameters(), lr=0.1)
        batch = Batch(torch.ones(2, 3, dtype=torch.float64), torch.zeros(2, 1, dtype=torch.float64),
                      torch.ones(2, dtype=torch.float64), torch.ones(2, 3, dtype=torch.float64),
                      torch.zeros(2, dtype=torch.float64))
        critic_copy = Critic(3, 1, (4,), torch.float64)
        critic_copy.load_state_dict(critic.state_dict())
        y = ddpg_target(batch, actor_t, critic_t, 0.9)
        c_opt_copy = torch.optim.SGD(critic_copy.parameters(), lr=0.1)
        ((critic_copy(batch.observations, batch.actions) - y) ** 2).mean().backward()
        c_opt_copy.step()
        ddpg_update(batch, actor, critic, actor_t, critic_t, a_opt, c_opt, 0.9, 0.5)
        for p, q in zip(critic.parameters(), critic_copy.parameters()):
            check_close(p.detach(), q.detach(), "the critic's weights after one update (one critic step only)")
    """, hidden="""
        torch.manual_seed(70)
        actor, critic = Actor(3, 1, (8,), 2.0, torch.float64), Critic(3, 1, (8,), torch.float64)
        actor_target, critic_target = Actor(3, 1, (8,), 2.0, torch.float64), Critic(3, 1, (8,), torch.float64)
        actor_opt = torch.optim.SGD(actor.parameters(), lr=0.1)
        critic_opt = torch.optim.SGD(critic.parameters(), lr=0.1)
        batches = []
        for seed in (70, 71):
            rng = np.random.default_rng(seed)
            terminated = np.zeros(6)
            terminated[[1, 4]] = 1.0
            batches.append(Batch(torch.as_tensor(rng.normal(size=(6, 3))), torch.as_tensor(rng.uniform(-2, 2, size=(6, 1))),
                                 torch.as_tensor(rng.normal(size=6).round(2)), torch.as_tensor(rng.normal(size=(6, 3))),
                                 torch.as_tensor(terminated)))
        critic(batches[0].observations, batches[0].actions).sum().backward()  # gradients left over from elsewhere
        losses = [ddpg_update(b, actor, critic, actor_target, critic_target, actor_opt, critic_opt, 0.95, 0.1)
                  for b in batches]
        flat = lambda *nets: torch.cat([p.detach().flatten() for net in nets for p in net.parameters()])
        check_close(losses, $ddpg_losses, "the (critic, actor) losses of two DDPG updates")
        check_close(flat(actor), $actor_params, "the actor's weights after two updates")
        check_close(flat(critic), $critic_params, "the critic's weights after two updates")
        check_close(flat(actor_target, critic_target), $target_params, "the target networks' weights (tau 0.1)")
    """, expected=_ddpg_update_cases),
    Exercise(ddpg.exploration_action),
    Test("exploration_action_noise", 1, visible="""
        torch.manual_seed(0)
        actor = Actor(3, 2, (4,), 1.0, torch.float64)
        low, high = np.array([-1.0, -0.2]), np.array([1.0, 0.2])
        actions = np.array([exploration_action(actor, np.zeros(3), 0.5, low, high, np.random.default_rng(i))
                            for i in range(200)])
        assert np.all(actions >= low) and np.all(actions <= high), "actions outside the bounds"
        check_between(np.mean(actions[:, 1] == 0.2) + np.mean(actions[:, 1] == -0.2), 0.5, 1.0,
                      "the share of actions clipped to the narrow bounds of dimension 1")
    """, hidden="""
        torch.manual_seed(71)
        actor = Actor(3, 2, (8,), 1.0, torch.float64)
        got = exploration_action(actor, np.array($observation), 0.3, np.array([-1.0, -0.2]), np.array([1.0, 0.2]),
                                 np.random.default_rng(72))
        check_close(got, $action, "mu(s) + N(0, 0.3^2) noise drawn by rng.normal, clipped to the bounds",
                    atol=1e-6)
    """, expected=_exploration_cases),
])
