"""Chapter 5 exercises: linear value-function approximation, the deadly triad, DQN in torch.

Torch checks are deterministic: tiny float64 networks whose weights the test sets, fixed
batches, one thread. Student tensors (values and gradients) are reported as plain numbers and
compared with the reference's on the same inputs; learning outcomes use fixed seeds and
tolerances sized from the reference's seed-to-seed spread.
"""
import textwrap
from functools import lru_cache

import gymnasium as gym
import numpy as np
import torch

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import dqn, linear_fa as fa, tile_coding as tc

torch.set_num_threads(1)

# --- Linear function approximation -------------------------------------------------------------


def _aggregation_cases():
    states = np.random.default_rng(50).integers(0, 62, size=40)
    states[:4] = [0, 61, 10, 11]  # both terminals and the edge between groups 0 and 1
    return {"agg_states": states, "agg_features": fa.aggregation_features(states, 60, 6)}


def _update_cases():
    rng = np.random.default_rng(51)
    w, x, x_next = rng.normal(size=(3, 8, 4)).round(2)
    rewards, targets = rng.normal(size=(2, 8)).round(2)
    return {"w": w, "x": x, "x_next": x_next, "rewards": rewards, "targets": targets,
            "mc": [fa.gradient_mc_update(*args, 0.1) for args in zip(w, x, targets)],
            "td": [fa.semi_gradient_td0_update(a, b, r, c, False, 0.1, 0.8)
                   for a, b, r, c in zip(w, x, rewards, x_next)],
            "td_terminal": [fa.semi_gradient_td0_update(a, b, r, c, True, 0.1, 0.8)
                            for a, b, r, c in zip(w, x, rewards, x_next)]}


def _random_chain(seed, n_states=6, d=3):
    rng = np.random.default_rng(seed)
    p = rng.random((n_states, n_states))
    p = 0.9 * p / p.sum(axis=1, keepdims=True)  # a tenth of each row's mass terminates
    return p, rng.normal(size=n_states).round(2), rng.dirichlet(np.ones(n_states)), rng.normal(size=(n_states, d)).round(2)


@lru_cache(maxsize=1)
def _fixed_point_cases():
    env = gym.make("rlcourse/RandomWalk1000-v0").unwrapped
    p, r, _ = env.random_policy_model()
    w_walk = fa.td_fixed_point(p, r, env.on_policy_distribution(), fa.aggregation_matrix(), 1.0)
    p, r, mu, x = _random_chain(52)
    v = np.linalg.solve(np.eye(6) - 0.9 * p, r)
    w = fa.td_fixed_point(p, r, mu, x, 0.9)
    return {"walk_ends": [float(w_walk[0]), float(w_walk[-1])], "P": p, "r": r, "mu": mu, "X": x,
            "w_td": w, "v_pi": v, "ve_td": fa.value_error(w, x, v, mu),
            "ve_zero": fa.value_error(np.zeros(3), x, v, mu)}


def _baird_cases():
    x, p, r = fa.baird_dp_arrays()
    return {"baird_last": fa.expected_semi_gradient_dp([1, 1, 1, 1, 1, 1, 10, 1], x, p, r, 0.99, 0.01, 1000)[-1],
            "baird_other": fa.expected_semi_gradient_dp([0.5, -1, 2, 0, 1, 3, -2, 1], x, p, r, 0.9, 0.05, 40)}


@lru_cache(maxsize=1)
def _sarsa_bound():
    """Upper bound on the mean length of episodes 21..30 of 30 Mountain Car episodes (alpha
    0.5/8, epsilon 0): twice the highest of 8 reference runs (201..237 steps); the first
    episodes take 1,000 to 2,300 steps, so a learner that does not learn stays far above."""
    lengths = [tc.semi_gradient_sarsa(tc.mountain_car(), tc.mountain_car_coder(), 30, 0.5 / 8, 0.0,
                                      np.random.default_rng(700 + s), seed=s)[1][20:].mean() for s in range(8)]
    return {"sarsa_bound": float(2 * max(lengths))}


# --- DQN -----------------------------------------------------------------------------------------

def _store_cases():
    buffer = dqn.new_replay_buffer(4, (2,), dtype=np.float64)
    for i in range(7):
        dqn.store_transition(buffer, [i, -i], i % 2, float(i), [i + 1, -i], i == 6)
    return {"rewards": buffer.rewards, "observations": buffer.observations,
            "next_observations": buffer.next_observations, "actions": buffer.actions,
            "position": buffer.position, "size": buffer.size, "terminated": buffer.terminated.astype(np.int64)}


def _epsilon_cases():
    steps = [0, 1, 99, 199, 200, 201, 5000]
    return {"eps_steps": steps, "eps_values": [dqn.linear_epsilon(t, 0.8, 0.02, 200) for t in steps]}


def _net_source(name, weight, bias):
    return f"{name} = _linear({weight}, {bias})"


LINEAR_HELPER = '''
def _linear(weight, bias):
    """A float64 Linear layer with the given weights: Q(s, .) = W s + b."""
    layer = nn.Linear(len(weight[0]), len(weight), dtype=torch.float64)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor(weight, dtype=torch.float64))
        layer.bias.copy_(torch.tensor(bias, dtype=torch.float64))
    return layer


def _batch(observations, actions, rewards, next_observations, terminated):
    f = lambda values: torch.tensor(values, dtype=torch.float64)
    return Batch(f(observations), torch.tensor(actions, dtype=torch.int64), f(rewards), f(next_observations),
                 f(terminated))
'''


def _helpers():
    namespace = {"nn": torch.nn, "torch": torch, "Batch": dqn.Batch}
    exec(textwrap.dedent(LINEAR_HELPER), namespace)  # our own source, as the test cell runs it
    return namespace["_linear"], namespace["_batch"]


@lru_cache(maxsize=1)
def _torch_cases():
    """A fixed batch of 6 transitions (3 features, 3 actions) and two linear nets; every
    expected value is the reference's on these inputs."""
    rng = np.random.default_rng(53)
    online = rng.normal(size=(3, 3)).round(2), rng.normal(size=3).round(2)
    target = rng.normal(size=(3, 3)).round(2), rng.normal(size=3).round(2)
    observations, next_observations = rng.normal(size=(2, 6, 3)).round(2)
    actions = rng.integers(3, size=6)
    rewards = rng.normal(size=6).round(2)
    terminated = np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0])
    linear, make_batch = _helpers()
    batch = make_batch(observations, actions, rewards, next_observations, terminated)
    cases = {"online_w": online[0], "online_b": online[1], "target_w": target[0], "target_b": target[1],
             "obs": observations, "next_obs": next_observations, "acts": actions, "rews": rewards,
             "terms": terminated}

    def nets():
        return linear(online[0].tolist(), online[1].tolist()), linear(target[0].tolist(), target[1].tolist())

    q_net, target_net = nets()
    cases["q_taken"] = dqn.q_taken(q_net, batch.observations, batch.actions).detach().numpy()
    cases["dqn_y"] = dqn.dqn_target(target_net, batch, 0.9).numpy()
    cases["double_y"] = dqn.double_dqn_target(q_net, target_net, batch, 0.9).numpy()
    q_net, target_net = nets()
    loss = dqn.dqn_loss(q_net, target_net, batch, 0.9)
    loss.backward()
    cases["loss"] = float(loss.detach())
    cases["loss_grad_w"], cases["loss_grad_b"] = q_net.weight.grad.numpy().copy(), q_net.bias.grad.numpy().copy()
    errors = (dqn.q_taken(q_net, batch.observations, batch.actions) - dqn.dqn_target(target_net, batch, 0.9)).abs()
    assert errors.max() > 1.5, "the loss test needs errors beyond the Huber loss's quadratic part"
    q_net, target_net = nets()
    dqn.soft_update(target_net, q_net, 0.3)
    dqn.soft_update(target_net, q_net, 0.3)
    cases["soft_w"], cases["soft_b"] = target_net.weight.detach().numpy(), target_net.bias.detach().numpy()
    # train_step's batch: small values, so that every error stays in the Huber loss's quadratic part
    small = make_batch(observations * 0.2, actions, rewards * 0.2, next_observations * 0.2, terminated)
    cases.update(small_obs=observations * 0.2, small_rews=rewards * 0.2, small_next_obs=next_observations * 0.2,
                 small_online_w=online[0] * 0.2, small_online_b=online[1] * 0.2,
                 small_target_w=target[0] * 0.2, small_target_b=target[1] * 0.2)
    q_net = linear((online[0] * 0.2).tolist(), (online[1] * 0.2).tolist())
    target_net = linear((target[0] * 0.2).tolist(), (target[1] * 0.2).tolist())
    optimizer = torch.optim.SGD(q_net.parameters(), lr=0.1)
    cases["step_losses"] = []
    for _ in range(2):
        errors = (dqn.q_taken(q_net, small.observations, small.actions) - dqn.dqn_target(target_net, small, 0.9)).abs()
        assert errors.max() < 1, "train_step's errors must stay below 1"
        cases["step_losses"].append(dqn.train_step(q_net, target_net, optimizer, small, 0.9))
    cases["step_w"], cases["step_b"] = q_net.weight.detach().numpy(), q_net.bias.detach().numpy()
    return cases


CORRIDOR_ENV = '''
class _Corridor(gym.Env):
    """Positions 0..5 seen one-hot; action 1 moves right, 0 left (a wall at 0). Reaching 5
    pays +1 and ends the episode (terminated); after 20 steps an episode is cut (truncated)."""
    observation_space = gym.spaces.Box(0.0, 1.0, (6,), np.float64)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.position, self.steps = 0, 0
        return np.eye(6)[0], {}

    def step(self, action):
        self.position = max(0, self.position + (1 if action == 1 else -1))
        self.steps += 1
        terminated = self.position == 5
        return np.eye(6)[self.position], float(terminated), terminated, self.steps >= 20 and not terminated, {}
'''

CORRIDOR_CONFIG = dict(total_steps=600, hidden=(16,), learning_rate=1e-2, gamma=0.9, buffer_size=1000,
                       batch_size=32, learning_starts=100, train_every=2, target_every=50,
                       epsilon_decay_steps=300, epsilon_end=0.05)
CORRIDOR_CONFIG_SOURCE = "DQNConfig(" + ", ".join(f"{k}={v!r}" for k, v in CORRIDOR_CONFIG.items()) + ")"


def _corridor():
    namespace = {"gym": gym, "np": np}
    exec(textwrap.dedent(CORRIDOR_ENV), namespace)  # our own source, as the test cell runs it
    return namespace["_Corridor"]()


def _corridor_q(config, seed):
    q_net, target_net, optimizer = dqn.new_networks(config, 6, 2, seed, torch.float64)
    dqn.dqn_learn(_corridor(), q_net, target_net, optimizer, config, np.random.default_rng(seed), seed=seed)
    with torch.no_grad():
        return q_net(torch.eye(6, dtype=torch.float64))[:5].numpy()


@lru_cache(maxsize=1)
def _corridor_tolerance():
    """q*(s, right) = 0.9 ** (4 - s); the tolerance is 4 times the largest distance from it over
    12 reference runs per configuration (measured: under 0.08), at least 0.1."""
    q_star = 0.9 ** (4 - np.arange(5))
    distances = []
    for extra in ({}, {"double": True, "tau": 0.05}):
        config = dqn.DQNConfig(**CORRIDOR_CONFIG, **extra)
        distances += [np.abs(_corridor_q(config, 900 + s)[:, 1] - q_star).max() for s in range(12)]
    return {"q_star": q_star, "corridor_atol": max(0.1, 4 * float(max(distances)))}


# --- The notebook --------------------------------------------------------------------------------

def _with(prefix: str, test_source: str) -> str:
    return textwrap.dedent(prefix).strip() + "\n\n\n" + textwrap.dedent(test_source).strip()


TORCH_SETUP = LINEAR_HELPER + '''

online_w, online_b, target_w, target_b = $online_w, $online_b, $target_w, $target_b
batch = _batch($obs, $acts, $rews, $next_obs, $terms)
'''

ASSIGNMENT = Assignment("ch05_fa", [
    introduction("Chapter 5 exercises: value-function approximation and DQN", """
        Linear approximation writes $\\hat v(s, \\mathbf w) = \\mathbf w^\\top \\mathbf x(s)$ with a
        feature vector $\\mathbf x(s)$; a terminal state's features are all zero. Arrays: `w` and
        `x` of shape `(d,)`; a Markov chain under a fixed policy is `P` `(S, S)` between the
        non-terminal states, `r` `(S,)` expected rewards, `mu` `(S,)` the state weighting, `X`
        `(S, d)` the features. Use only the random generator `rng` you are given (a numpy
        Generator); torch networks come with their weights, torch runs on one thread, and only
        `terminated` (never `truncated`) means that the next state is terminal.
    """),
    Code("""
        from dataclasses import dataclass, field

        import numpy as np
        import gymnasium as gym
        import torch
        from torch import nn

        import rlcourse  # registers the course environments
        from rlcourse.envs import baird
        from rlcourse.checks import check_between, check_close, check_equal, check_share

        torch.set_num_threads(1)
    """, "setup"),
    Markdown("""
        ## 1. Features and the two kinds of update

        *State aggregation* splits the states into groups and gives each group one weight:
        $\\mathbf x(s)$ is the one-hot vector of the group of $s$ (tabular features are the case of
        groups of one). *Gradient Monte Carlo* moves $\\mathbf w$ along the gradient of
        $[G_t - \\hat v(S_t, \\mathbf w)]^2$; *semi-gradient TD(0)* uses the bootstrapped target
        $R + \\gamma \\hat v(S', \\mathbf w)$ but treats it as a constant: it does not differentiate
        through $\\hat v(S', \\mathbf w)$.
    """),
    Exercise(fa.aggregation_features),
    Test("aggregation_features_groups", 1, visible="""
        # 1000 states in 10 groups: states 1..100 are group 0, 101..200 group 1, ...; 0 and 1001 terminal.
        x = aggregation_features(np.array([0, 1, 100, 101, 1000, 1001]), 1000, 10)
        check_equal(np.asarray(x).argmax(axis=1)[1:5], [0, 0, 1, 9], "the groups of states 1, 100, 101, 1000")
        check_close(np.asarray(x)[[0, 5]], np.zeros((2, 10)), "the features of the terminal states 0 and 1001")
    """, hidden="""
        check_close(aggregation_features(np.array($agg_states), 60, 6), $agg_features,
                    "aggregation_features of 40 states of a 60-state walk in 6 groups")
    """, expected=_aggregation_cases),
    Exercise(fa.gradient_mc_update),
    Test("gradient_mc_update_values", 1, visible="""
        # v = 1 * 1 + (-1) * 2 = -1, G - v = 3: w + 0.5 * 3 * x
        w = np.array([1.0, -1.0])
        check_close(gradient_mc_update(w, np.array([1.0, 2.0]), 2.0, 0.5), [2.5, 2.0], "gradient_mc_update")
        check_close(w, [1.0, -1.0], "w after the call (it must not change)")
    """, hidden="""
        check_close([gradient_mc_update(np.array(w), np.array(x), g, 0.1) for w, x, g in zip($w, $x, $targets)],
                    $mc, "gradient_mc_update on 8 random (w, x, G), alpha 0.1")
    """, expected=_update_cases),
    Exercise(fa.semi_gradient_td0_update),
    Test("semi_gradient_td0_values", 2, visible="""
        # v(S) = -1, v(S') = 1: delta = 1 + 0.5 * 1 - (-1) = 2.5; only x(S) = (0, 1) is moved along.
        w = np.array([1.0, -1.0])
        new = semi_gradient_td0_update(w, np.array([0.0, 1.0]), 1.0, np.array([1.0, 0.0]), False, 0.1, 0.5)
        check_close(new, [1.0, -0.75], "semi_gradient_td0_update (a semi-gradient: along x(S) alone)")
    """, hidden="""
        check_close([semi_gradient_td0_update(np.array(w), np.array(x), r, np.array(x2), False, 0.1, 0.8)
                     for w, x, r, x2 in zip($w, $x, $rewards, $x_next)], $td,
                    "semi_gradient_td0_update on 8 random transitions, alpha 0.1, gamma 0.8")
    """, expected=_update_cases),
    Test("semi_gradient_td0_terminal", 1, visible="""
        # Into a terminal state the target is R: delta = 1 - (-1) = 2, whatever x(S') holds.
        w = np.array([1.0, -1.0])
        new = semi_gradient_td0_update(w, np.array([0.0, 1.0]), 1.0, np.array([1.0, 0.0]), True, 0.1, 0.5)
        check_close(new, [1.0, -0.8], "semi_gradient_td0_update into a terminal state")
    """, hidden="""
        check_close([semi_gradient_td0_update(np.array(w), np.array(x), r, np.array(x2), True, 0.1, 0.8)
                     for w, x, r, x2 in zip($w, $x, $rewards, $x_next)], $td_terminal,
                    "semi_gradient_td0_update on 8 random transitions into terminal states")
    """, expected=_update_cases),
    Markdown("""
        ## 2. The TD fixed point and the value error

        In expectation linear semi-gradient TD(0) moves $\\mathbf w$ by
        $\\alpha(\\mathbf b - \\mathbf A \\mathbf w)$ with $\\mathbf A = X^\\top D (I - \\gamma P) X$ and
        $\\mathbf b = X^\\top D \\mathbf r$, $D = \\mathrm{diag}(\\mu)$: it converges to
        $\\mathbf w_{TD} = \\mathbf A^{-1}\\mathbf b$. The value error is
        $\\overline{VE}(\\mathbf w) = \\sum_s \\mu(s)[v_\\pi(s) - \\hat v(s, \\mathbf w)]^2$.
    """),
    Exercise(fa.td_fixed_point),
    Test("td_fixed_point_values", 2, visible="""
        # The 1000-state random walk with 10 groups (Sutton & Barto Figure 9.2): w_TD runs from
        # about -0.693 to 0.731. Tabular features give v_pi itself, whatever mu is.
        walk = gym.make("rlcourse/RandomWalk1000-v0").unwrapped
        P, r, _ = walk.random_policy_model()
        X = np.eye(10)[np.arange(1000) // 100]
        w = np.asarray(td_fixed_point(P, r, walk.on_policy_distribution(), X, 1.0))
        check_close([w[0], w[-1]], $walk_ends, "the first and last weights of w_TD on the 1000-state walk")
        small_p = np.array([[0.0, 0.5], [0.5, 0.0]])
        tabular = td_fixed_point(small_p, np.array([1.0, 0.0]), np.array([0.5, 0.5]), np.eye(2), 1.0)
        check_close(tabular, np.linalg.solve(np.eye(2) - small_p, [1.0, 0.0]), "w_TD with tabular features (= v_pi)")
    """, hidden="""
        check_close(td_fixed_point(np.array($P), np.array($r), np.array($mu), np.array($X), 0.9), $w_td,
                    "w_TD of a random 6-state chain with 3 features, an uneven mu and gamma 0.9")
    """, expected=_fixed_point_cases),
    Exercise(fa.value_error),
    Test("value_error_values", 1, visible="""
        # mu = (0.75, 0.25), errors (1, -2): 0.75 * 1 + 0.25 * 4 = 1.75
        check_close(value_error(np.array([0.0]), np.array([[1.0], [1.0]]), np.array([1.0, -2.0]),
                                np.array([0.75, 0.25])), 1.75, "value_error of w = 0")
    """, hidden="""
        check_close(value_error(np.array($w_td), np.array($X), np.array($v_pi), np.array($mu)), $ve_td,
                    "VE(w_TD) of a random 6-state chain")
        check_close(value_error(np.zeros(3), np.array($X), np.array($v_pi), np.array($mu)), $ve_zero,
                    "VE(0) of the same chain")
    """, expected=_fixed_point_cases),
    Markdown("""
        ## 3. The deadly triad: Baird's counterexample

        Function approximation, bootstrapping and off-policy training together can diverge.
        Expected semi-gradient DP updates every state at once, weighted uniformly:
        $\\mathbf w \\leftarrow \\mathbf w + \\frac{\\alpha}{|\\mathcal S|}\\sum_s \\big(r_\\pi(s) + \\gamma \\sum_{s'}
        P_\\pi(s, s')\\hat v(s', \\mathbf w) - \\hat v(s, \\mathbf w)\\big)\\mathbf x(s)$. `baird.features()`,
        `baird.transition_matrix()` and `baird.target_policy()` give Baird's MDP.
    """),
    Exercise(fa.expected_semi_gradient_dp),
    Test("baird_expected_dp", 2, visible="""
        # Sutton & Barto Figure 11.2 (right): from w = (1, 1, 1, 1, 1, 1, 10, 1), alpha 0.01,
        # gamma 0.99, the weights blow up: after 1000 sweeps w_1 .. w_6 are about 114.4, w_8 about 335.
        X = baird.features()
        P_pi = np.einsum("sa,sat->st", baird.target_policy(), baird.transition_matrix())
        history = np.asarray(expected_semi_gradient_dp(np.array([1, 1, 1, 1, 1, 1, 10, 1.0]), X, P_pi,
                                                       np.zeros(7), 0.99, 0.01, 1000))
        check_equal(history.shape, [1001, 8], "the shape of the history (sweep 0 is w0)")
        check_close(history[-1], $baird_last, "w after 1000 sweeps", rtol=1e-6)
    """, hidden="""
        check_close(expected_semi_gradient_dp(np.array([0.5, -1, 2, 0, 1, 3, -2, 1.0]), X, P_pi, np.zeros(7),
                                              0.9, 0.05, 40), $baird_other,
                    "the history of 40 sweeps from another w0, alpha 0.05, gamma 0.9")
    """, expected=_baird_cases),
    Markdown("""
        ## 4. Semi-gradient Sarsa with tile coding on Mountain Car

        The tile coder is given: `coder.tiles(s)` returns the `coder.n_tilings` active tiles of a
        state (position, velocity). $\\hat q(s, a, \\mathbf w)$ is the sum of `w[a, i]` over those
        tiles. gymnasium's `MountainCar-v0` cuts episodes at 200 steps; `mountain_car()` lifts
        that limit, as in the book.
    """),
    Given((tc.TileCoder, tc.mountain_car_coder, tc.mountain_car), "given_tiles"),
    Exercise(tc.semi_gradient_sarsa),
    Test("sarsa_mountain_car", 2, visible="""
        # Sutton & Barto Figure 10.2, alpha = 0.5 / 8, epsilon = 0: the first episodes take
        # around 1,000 steps or more; within 30 episodes they fall near 200. Episodes are cut at
        # 3,000 steps (those of these runs take at most 2,503), so a learner that does not learn
        # is caught in seconds.
        w, steps = semi_gradient_sarsa(mountain_car(3_000), mountain_car_coder(), 30, 0.5 / 8, 0.0,
                                       np.random.default_rng(1), seed=1)
        check_equal(np.shape(w), [3, 4096], "the shape of w (one table per action)")
        check_between(np.mean(steps[20:]), 1.0, $sarsa_bound, "the mean length of episodes 21..30")
    """, hidden="""
        w, steps = semi_gradient_sarsa(mountain_car(3_000), mountain_car_coder(), 30, 0.5 / 8, 0.0,
                                       np.random.default_rng(42), seed=42)
        check_between(np.mean(np.asarray(steps)[20:]), 1.0, $sarsa_bound,
                      "the mean length of episodes 21..30 of another run")
    """, expected=_sarsa_bound),
    Markdown("""
        ## 5. DQN: experience replay

        DQN stores transitions in a circular buffer and learns from uniformly sampled batches,
        which breaks the correlation between consecutive samples.
    """),
    Given((dqn.ReplayBuffer, dqn.Batch, dqn.new_replay_buffer), "given_buffer"),
    Exercise(dqn.store_transition),
    Test("store_transition_circular", 1, visible="""
        buffer = new_replay_buffer(3, (1,), dtype=np.float64)
        for i in range(4):
            store_transition(buffer, [i], 0, float(i), [i + 1], False)
        check_close(buffer.rewards, [3.0, 1.0, 2.0], "rewards after 4 transitions into 3 slots")
        check_equal([buffer.position, buffer.size], [1, 3], "[position, size]")
    """, hidden="""
        buffer = new_replay_buffer(4, (2,), dtype=np.float64)
        for i in range(7):
            store_transition(buffer, [i, -i], i % 2, float(i), [i + 1, -i], i == 6)
        check_close(buffer.rewards, $rewards, "rewards after 7 transitions into 4 slots")
        check_close(buffer.observations, $observations, "observations after 7 transitions")
        check_close(buffer.next_observations, $next_observations, "next observations after 7 transitions")
        check_equal(buffer.actions, $actions, "actions after 7 transitions")
        check_equal(buffer.terminated, $terminated, "terminated flags after 7 transitions")
        check_equal([buffer.position, buffer.size], [$position, $size], "[position, size] after 7 transitions into 4 slots")
    """, expected=_store_cases),
    Exercise(dqn.sample_batch),
    Test("sample_batch_filled_slots", 1, visible="""
        buffer = new_replay_buffer(10, (1,), dtype=np.float64)
        for i in range(3):
            store_transition(buffer, [i], i, float(i + 1), [i + 0.5], i == 2)
        batch = sample_batch(buffer, 600, np.random.default_rng(0))
        rewards = batch.rewards.numpy()
        check_equal(sorted(set(rewards.tolist())), [1, 2, 3], "the rewards sampled: only the 3 filled slots")
        check_close(batch.observations[:, 0].numpy(), rewards - 1, "observations belong to their rewards")
    """, hidden="""
        buffer = new_replay_buffer(50, (2,), dtype=np.float64)
        for i in range(13):
            store_transition(buffer, [i, 2 * i], i % 3, float(i + 1), [i + 0.5, 0], i % 4 == 0)
        batch = sample_batch(buffer, 5000, np.random.default_rng(7))
        slots = batch.rewards.numpy() - 1
        check_share(slots, 0, 1 / 13, "how often slot 0 of the 13 filled slots is sampled")
        check_share(slots, 12, 1 / 13, "how often slot 12, the last filled one, is sampled")
        check_share(slots, -1, 0.0, "how often an unfilled slot (reward 0) is sampled", z=0.0)
        # each sampled row must hold one stored transition, column by column: these differences are 0
        check_close(np.stack([batch.observations[:, 1].numpy() - 2 * slots, batch.actions.numpy() - slots % 3,
                              batch.next_observations[:, 0].numpy() - slots - 0.5,
                              batch.terminated.numpy() - (slots % 4 == 0)]), np.zeros((4, 5000)),
                    "observations, actions, next observations and terminated of each sampled row, "
                    "less those stored with its reward")
        again = sample_batch(buffer, 5000, np.random.default_rng(7))
        check_close(again.rewards - batch.rewards, np.zeros(5000), "a second batch from the same generator seed, "
                    "less the first")
    """),
    Markdown("""
        ## 6. Exploration: the epsilon schedule

        $\\epsilon$ decays linearly from `start` to `end` over `decay_steps` steps, then stays at `end`.
        Acting is given: `epsilon_greedy_q` draws a coin from `rng`, then (when exploring) an action.
    """),
    Exercise(dqn.linear_epsilon),
    Test("linear_epsilon_values", 1, visible="""
        check_close([linear_epsilon(t, 1.0, 0.1, 10) for t in (0, 5, 10, 20)], [1.0, 0.55, 0.1, 0.1],
                    "linear_epsilon(t, 1.0, 0.1, 10) for t = 0, 5, 10, 20")
    """, hidden="""
        check_close([linear_epsilon(t, 0.8, 0.02, 200) for t in $eps_steps], $eps_values,
                    "linear_epsilon(t, 0.8, 0.02, 200) at steps around the end of the decay")
    """, expected=_epsilon_cases),
    Given((dqn.DQNConfig, dqn.mlp, dqn.greedy_action, dqn.epsilon_greedy_q, dqn._dtype_of, dqn._n_actions),
          "given_networks"),
    Markdown("""
        ## 7. Targets and the loss

        The target network $\\theta^-$ gives the DQN target
        $y = R + \\gamma (1 - \\text{terminated}) \\max_a Q(S', a; \\theta^-)$; Double DQN lets the
        online network choose, $y = R + \\gamma (1 - \\text{terminated}) Q(S', \\arg\\max_a Q(S', a; \\theta); \\theta^-)$.
        A target is a constant of the loss (semi-gradient): no gradient flows through it. The loss is
        the mean Huber loss (`smooth_l1`, $\\delta = 1$) of $Q(S, A; \\theta)$, the value of the action taken.
        The tests build tiny float64 linear networks with given weights (`_linear`) and a fixed `Batch`.
    """),
    Exercise(dqn.q_taken),
    Test("q_taken_gather", 1, visible=_with(LINEAR_HELPER, """
        net = _linear([[1.0, 1.0], [1.0, 0.0]], [0.0, 0.0])
        got = q_taken(net, torch.tensor([[1.0, 2.0], [3.0, -1.0]], dtype=torch.float64), torch.tensor([1, 0]))
        check_close(got.detach().numpy(), [1.0, 2.0], "q_taken: Q(s_0, a_0 = 1) and Q(s_1, a_1 = 0)")
    """), hidden=_with(TORCH_SETUP, """
        q_net = _linear(online_w, online_b)
        check_close(q_taken(q_net, batch.observations, batch.actions), $q_taken,
                    "q_taken on a batch of 6 transitions with 3 actions")
        check_close(q_taken(q_net, batch.observations, batch.actions.to(torch.int16)), $q_taken,
                    "q_taken on the same batch with its actions as an int16 tensor (a buffer may store them so)")
    """), expected=_torch_cases),
    Exercise(dqn.dqn_target),
    Test("dqn_target_values", 2, visible=_with(LINEAR_HELPER, """
        # The target net values s' = (1, 2) at (0, 5): y = 1 + 0.5 * 5, and just R = 2 if terminated.
        target_net = _linear([[2.0, -1.0], [1.0, 2.0]], [0.0, 0.0])
        batch = _batch([[0.0, 0.0]] * 2, [0, 1], [1.0, 2.0], [[1.0, 2.0]] * 2, [0.0, 1.0])
        y = dqn_target(target_net, batch, 0.5)
        check_close(y.detach().numpy(), [3.5, 2.0], "dqn_target")
        check_equal(int(y.requires_grad), 0, "y.requires_grad (a target is a constant)")
    """), hidden=_with(TORCH_SETUP, """
        y = dqn_target(_linear(target_w, target_b), batch, 0.9)
        check_close(y, $dqn_y, "dqn_target on a batch of 6 transitions, two of them terminal")
        check_equal(int(y.requires_grad), 0, "whether the target requires grad")
    """), expected=_torch_cases),
    Exercise(dqn.double_dqn_target),
    Test("double_dqn_target_values", 1, visible=_with(LINEAR_HELPER, """
        # Online Q(s') = (3, 1) picks action 0; the target net values it at 0: y = 1 + 0.5 * 0.
        online = _linear([[1.0, 1.0], [1.0, 0.0]], [0.0, 0.0])
        target_net = _linear([[2.0, -1.0], [1.0, 2.0]], [0.0, 0.0])
        batch = _batch([[0.0, 0.0]] * 2, [0, 1], [1.0, 2.0], [[1.0, 2.0]] * 2, [0.0, 1.0])
        check_close(double_dqn_target(online, target_net, batch, 0.5).detach().numpy(), [1.0, 2.0],
                    "double_dqn_target")
    """), hidden=_with(TORCH_SETUP, """
        y = double_dqn_target(_linear(online_w, online_b), _linear(target_w, target_b), batch, 0.9)
        check_close(y, $double_y, "double_dqn_target on a batch of 6 transitions")
        check_equal(int(y.requires_grad), 0, "whether the Double DQN target requires grad")
    """), expected=_torch_cases),
    Exercise(dqn.dqn_loss),
    Test("dqn_loss_and_gradient", 2, visible=_with(LINEAR_HELPER, """
        # One transition: Q(s, a=0) = 1, y = 0 + 1 * max(0, 5) = 5: Huber = |1 - 5| - 0.5 = 3.5;
        # with Q(s, a=0) = 4.5 the error is 0.5, in the quadratic part: 0.5 * 0.5 ** 2 = 0.125.
        batch = _batch([[1.0, 0.0]], [0], [0.0], [[1.0, 2.0]], [0.0])
        online, target_net = _linear([[1.0, 1.0], [1.0, 0.0]], [0.0, 0.0]), _linear([[2.0, -1.0], [1.0, 2.0]], [0.0, 0.0])
        check_close(dqn_loss(online, target_net, batch, 1.0).item(), 3.5, "dqn_loss (DQN target)")
        near = _linear([[4.5, 1.0], [1.0, 0.0]], [0.0, 0.0])
        check_close(dqn_loss(near, target_net, batch, 1.0).item(), 0.125, "dqn_loss with an error of 0.5")
    """), hidden=_with(TORCH_SETUP, """
        q_net = _linear(online_w, online_b)
        loss = dqn_loss(q_net, _linear(target_w, target_b), batch, 0.9)
        loss.backward()
        check_close(loss, $loss, "dqn_loss on a batch of 6 transitions")
        check_close(q_net.weight.grad, $loss_grad_w, "d loss / d W of the online network")
        check_close(q_net.bias.grad, $loss_grad_b, "d loss / d b of the online network")
    """), expected=_torch_cases),
    Markdown("""
        ## 8. Target-network updates and one training step

        The hard update copies $\\theta$ into $\\theta^-$ every so many steps; the soft (Polyak)
        update moves it a little each step, $\\theta^- \\leftarrow \\tau\\theta + (1 - \\tau)\\theta^-$.
    """),
    Exercise(dqn.hard_update),
    Test("hard_update_copies", 1, visible=_with(LINEAR_HELPER, """
        online, target_net = _linear([[1.0, 1.0], [1.0, 0.0]], [0.5, 0.0]), _linear([[2.0, -1.0], [1.0, 2.0]], [0.0, 0.0])
        hard_update(target_net, online)
        check_close(target_net.weight.detach().numpy(), [[1.0, 1.0], [1.0, 0.0]], "the target weights after hard_update")
        check_close(target_net.bias.detach().numpy(), [0.5, 0.0], "the target bias after hard_update")
    """), hidden=_with(TORCH_SETUP, """
        q_net, target_net = _linear(online_w, online_b), _linear(target_w, target_b)
        hard_update(target_net, q_net)
        with torch.no_grad():
            q_net.weight += 1.0
        check_close(target_net.weight, $online_w, "the target weights after hard_update, "
                    "once the online network has moved on (a copy, not the same tensors)")
        check_close(target_net.bias, $online_b, "the target bias after hard_update")
    """), expected=_torch_cases),
    Exercise(dqn.soft_update),
    Test("soft_update_polyak", 1, visible=_with(LINEAR_HELPER, """
        online, target_net = _linear([[1.0, 1.0], [1.0, 0.0]], [0.0, 0.0]), _linear([[2.0, -1.0], [1.0, 2.0]], [0.0, 4.0])
        soft_update(target_net, online, 0.25)
        check_close(target_net.weight.detach().numpy(), [[1.75, -0.5], [1.0, 1.5]], "0.25 theta + 0.75 theta^-")
        check_close(target_net.bias.detach().numpy(), [0.0, 3.0], "the bias after soft_update")
    """), hidden=_with(TORCH_SETUP, """
        q_net, target_net = _linear(online_w, online_b), _linear(target_w, target_b)
        soft_update(target_net, q_net, 0.3)
        soft_update(target_net, q_net, 0.3)
        check_close(target_net.weight, $soft_w, "the target weights after two soft updates, tau 0.3")
        check_close(target_net.bias, $soft_b, "the target bias after two soft updates, tau 0.3")
    """), expected=_torch_cases),
    Exercise(dqn.train_step),
    Test("train_step_sgd", 1, visible=_with(LINEAR_HELPER, """
        # SGD with lr 0.1 on the loss 0.125 of section 7 (Q = 4.5, y = 5): its gradient in W[0] is
        # (4.5 - 5) * s = (-0.5, 0), so W[0] becomes (4.5, 1) + 0.1 * (0.5, 0).
        batch = _batch([[1.0, 0.0]], [0], [0.0], [[1.0, 2.0]], [0.0])
        online, target_net = _linear([[4.5, 1.0], [1.0, 0.0]], [0.0, 0.0]), _linear([[2.0, -1.0], [1.0, 2.0]], [0.0, 0.0])
        loss = train_step(online, target_net, torch.optim.SGD(online.parameters(), lr=0.1), batch, 1.0)
        check_close(loss, 0.125, "the loss that train_step returns")
        check_close(online.weight.detach().numpy(), [[4.55, 1.0], [1.0, 0.0]], "W after one SGD step")
    """), hidden=_with(TORCH_SETUP, """
        q_net, target_net = _linear($small_online_w, $small_online_b), _linear($small_target_w, $small_target_b)
        optimizer = torch.optim.SGD(q_net.parameters(), lr=0.1)
        small = _batch($small_obs, $acts, $small_rews, $small_next_obs, $terms)
        losses = [train_step(q_net, target_net, optimizer, small, 0.9) for _ in range(2)]
        check_close(losses, $step_losses, "the losses of two train_steps on a batch of 6 transitions")
        check_close(q_net.weight, $step_w, "W after the two steps (each from zeroed gradients)")
        check_close(q_net.bias, $step_b, "b after the two steps")
    """), expected=_torch_cases),
    Markdown(f"""
        ## 9. The training loop

        Assemble the parts: act, store, sample, step, update the target network. The tests run it
        on a corridor of 6 cells (one-hot observations; +1 for reaching the right end, episodes cut
        after 20 steps), where $q_*(s, \\text{{right}}) = 0.9^{{4 - s}}$ with $\\gamma = 0.9$.
    """),
    Exercise(dqn.dqn_learn),
    Test("dqn_learn_time_limit", 1, visible=_with(CORRIDOR_ENV, f"""
        # Episodes cut at 20 steps are truncated, not terminated: only transitions into cell 5 are terminal.
        config = {CORRIDOR_CONFIG_SOURCE}
        torch.manual_seed(0)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        returns, buffer = dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2),
                                    config, np.random.default_rng(0), seed=0)
        check_equal(buffer.size, 600, "the transitions stored in 600 steps")
        check_equal(buffer.terminated.astype(int), buffer.next_observations[:, 5].astype(int),
                    "terminated flags in the buffer (1 exactly where S' is cell 5)")
    """), hidden=_with(CORRIDOR_ENV, f"""
        config = {CORRIDOR_CONFIG_SOURCE}
        torch.manual_seed(3)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        returns, buffer = dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2),
                                    config, np.random.default_rng(3), seed=3)
        check_close(buffer.terminated[:buffer.size] - buffer.next_observations[:buffer.size, 5], np.zeros(600),
                    "the terminated flags stored, less whether S' is cell 5 (cut episodes are not terminal)")
        check_equal([buffer.size, buffer.position], [600, 600], "[size, position] after 600 steps into 1000 slots")
    """)),
    Test("dqn_learn_corridor", 2, visible=_with(CORRIDOR_ENV, f"""
        # 600 steps of DQN learn q*(s, right) = 0.9 ** (4 - s) in cells 0..4 within the tolerance.
        config = {CORRIDOR_CONFIG_SOURCE}
        torch.manual_seed(1)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2), config,
                  np.random.default_rng(1), seed=1)
        with torch.no_grad():
            q = q_net(torch.eye(6, dtype=torch.float64))[:5].numpy()
        check_equal(q.argmax(axis=1), [1, 1, 1, 1, 1], "the greedy action in cells 0..4 (1 = right)")
        check_close(q[:, 1], $q_star, "Q(s, right) in cells 0..4", atol=$corridor_atol, rtol=0)
    """), hidden=_with(CORRIDOR_ENV, f"""
        # DQN with hard target updates, another seed.
        config = {CORRIDOR_CONFIG_SOURCE}
        torch.manual_seed(4)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2), config,
                  np.random.default_rng(4), seed=4)
        with torch.no_grad():
            q = q_net(torch.eye(6, dtype=torch.float64))[:5]
        check_close(q[:, 1], $q_star, "Q(s, right) in cells 0..4 after DQN with hard target updates",
                    atol=$corridor_atol, rtol=0)
        check_equal(q.argmax(dim=1), [1, 1, 1, 1, 1], "the greedy actions after DQN with hard target updates")
        # Double DQN with soft target updates (tau 0.05), another seed.
        config = {CORRIDOR_CONFIG_SOURCE[:-1] + ", double=True, tau=0.05)"}
        torch.manual_seed(5)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2), config,
                  np.random.default_rng(5), seed=5)
        with torch.no_grad():
            q = q_net(torch.eye(6, dtype=torch.float64))[:5]
        check_close(q[:, 1], $q_star, "Q(s, right) in cells 0..4 after Double DQN with soft updates",
                    atol=$corridor_atol, rtol=0)
        check_equal(q.argmax(dim=1), [1, 1, 1, 1, 1], "the greedy actions after Double DQN with soft updates")
    """), expected=_corridor_tolerance),
])
