"""Chapter 5 exercises: linear value-function approximation, the deadly triad, DQN in torch.

Torch checks are deterministic: tiny float64 networks whose weights the test sets, fixed
batches, one thread. Student tensors (values and gradients) are reported as plain numbers and
compared with the reference's on the same inputs; learning outcomes use fixed seeds and
tolerances sized from the reference's seed-to-seed spread.
"""
from functools import lru_cache
from string import Template

import gymnasium as gym
import numpy as np
import torch

import rlcourse  # noqa: F401  (registers the environments)
from autograder.authoring.cells import ch05_fa as cells, value_error_helper
from autograder.authoring.notebooks import part_source
from autograder.authoring.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import dqn, linear_fa as fa, tile_coding as tc

torch.set_num_threads(1)

# --- Linear function approximation -------------------------------------------------------------


def _aggregation_cases():
    states = np.random.default_rng(50).integers(0, 62, size=40)
    states[:4] = [0, 61, 10, 11]  # both terminals and the edge between groups 0 and 1
    return {"agg_states": states, "agg_features": fa.aggregation_features(states, 60, 6),
            "agg_edges": fa.aggregation_features(np.array([1, 60, 0, 61]), 60, 6)}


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


def _sarsa_cases():
    """w of the hidden test's scripted runs: 4 episodes of the 3-step line, and 3 cut at 2 steps."""
    namespace = {"gym": gym, "np": np}
    exec(part_source(cells.sarsa_envs), namespace)  # our own source, as the test cell runs it
    line, tiles = namespace["_Line"], namespace["_PositionTiles"]
    return {"line_w": tc.semi_gradient_sarsa(line(), tiles(), 4, 0.25, 0.0, np.random.default_rng(0))[0],
            "cut_w": tc.semi_gradient_sarsa(line(), tiles(), 3, 0.25, 0.0, np.random.default_rng(0), max_steps=2)[0]}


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




def _helpers():
    namespace = {"nn": torch.nn, "torch": torch, "Batch": dqn.Batch}
    exec(part_source(cells.linear_helper), namespace)  # our own source, as the test cell runs it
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



CORRIDOR_CONFIG = dict(total_steps=600, hidden=(16,), learning_rate=1e-2, gamma=0.9, buffer_size=1000,
                       batch_size=32, learning_starts=100, train_every=2, target_every=50,
                       epsilon_decay_steps=300, epsilon_end=0.05)
CORRIDOR_CONFIG_SOURCE = "DQNConfig(" + ", ".join(f"{k}={v!r}" for k, v in CORRIDOR_CONFIG.items()) + ")"


def _corridor():
    namespace = {"gym": gym, "np": np}
    exec(part_source(cells.corridor_env), namespace)  # our own source, as the test cell runs it
    return namespace["_Corridor"]()


def _corridor_q(config, seed):
    """Q(s, .) of cells 0..4 after the corridor test cells' run (networks and Adam made as they make them)."""
    torch.manual_seed(seed)
    q_net, target_net = (dqn.mlp([6, *config.hidden, 2], dtype=torch.float64) for _ in range(2))
    optimizer = torch.optim.Adam(q_net.parameters(), lr=config.learning_rate)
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


def _dqn_schedule_cases():
    """What the reference dqn_learn does at each step of a 300-step corridor run, seen through
    ``on_step`` with the hidden test's own code (``cells.hidden_dqn_learn_schedule``), and the
    epsilons of the docstring's schedule at steps 1, 2, 151 and 300."""
    namespace = {"gym": gym, "np": np, "torch": torch, "dqn_learn": dqn.dqn_learn, "mlp": dqn.mlp,
                 "DQNConfig": dqn.DQNConfig, "epsilon_greedy_q": dqn.epsilon_greedy_q,
                 **{name: (lambda *args, **kwargs: None) for name in ("check_equal", "check_close")}}
    exec(part_source(cells.corridor_env), namespace)  # our own source, as the test cell runs it
    unfilled = Template(part_source(cells.hidden_dqn_learn_schedule)).substitute(
        trained_steps="None", copy_steps="None", epsilons="None")
    exec(unfilled, namespace)
    config = namespace["config"]
    epsilons = [dqn.linear_epsilon(t - 1, config.epsilon_start, config.epsilon_end, config.epsilon_decay_steps)
                for t in (1, 2, 151, 300)]
    return {"trained_steps": namespace["trained"], "copy_steps": namespace["copies"], "epsilons": epsilons}


# --- The notebook --------------------------------------------------------------------------------




ASSIGNMENT = Assignment("ch05_fa", [
    introduction("Chapter 5 exercises: value-function approximation and DQN", """
        Linear approximation writes $\\hat v(s, \\mathbf w) = \\mathbf w^\\top \\mathbf x(s)$ with a
        feature vector $\\mathbf x(s)$; a terminal state's features are all zero. Arrays: `w` and
        `x` of shape `(d,)`; a Markov chain under a fixed policy is `P` `(S, S)` between the
        non-terminal states, `r` `(S,)` expected rewards, `mu` `(S,)` the state weighting, `X`
        `(S, d)` the features; every array argument is a numpy array (float, or int for
        states). Use only the random generator `rng` you are given (a numpy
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
    Test("aggregation_features_groups", 1, visible=cells.visible_aggregation_features_groups,
         hidden=cells.hidden_aggregation_features_groups, expected=_aggregation_cases),
    Exercise(fa.gradient_mc_update),
    Test("gradient_mc_update_values", 1, visible=cells.visible_gradient_mc_update_values,
         hidden=cells.hidden_gradient_mc_update_values, expected=_update_cases),
    Exercise(fa.semi_gradient_td0_update),
    Test("semi_gradient_td0_values", 2, visible=cells.visible_semi_gradient_td0_values,
         hidden=cells.hidden_semi_gradient_td0_values, expected=_update_cases),
    Test("semi_gradient_td0_terminal", 1, visible=cells.visible_semi_gradient_td0_terminal,
         hidden=cells.hidden_semi_gradient_td0_terminal, expected=_update_cases),
    Markdown("""
        ## 2. The TD fixed point and the value error

        In expectation linear semi-gradient TD(0) moves $\\mathbf w$ by
        $\\alpha(\\mathbf b - \\mathbf A \\mathbf w)$ with $\\mathbf A = X^\\top D (I - \\gamma P) X$ and
        $\\mathbf b = X^\\top D \\mathbf r$, $D = \\mathrm{diag}(\\mu)$: it converges to
        $\\mathbf w_{TD} = \\mathbf A^{-1}\\mathbf b$. The value error is
        $\\overline{VE}(\\mathbf w) = \\sum_s \\mu(s)[v_\\pi(s) - \\hat v(s, \\mathbf w)]^2$.
    """),
    Exercise(fa.td_fixed_point),
    Test("td_fixed_point_values", 2, visible=cells.visible_td_fixed_point_values,
         hidden=cells.hidden_td_fixed_point_values, expected=_fixed_point_cases),
    Exercise(fa.value_error),
    Test("value_error_values", 1, visible=cells.visible_value_error_values,
         hidden=cells.hidden_value_error_values, expected=_fixed_point_cases),
    Markdown("""
        ## 3. The deadly triad: Baird's counterexample

        Function approximation, bootstrapping and off-policy training together can diverge.
        Expected semi-gradient DP updates every state at once, weighted uniformly:
        $\\mathbf w \\leftarrow \\mathbf w + \\frac{\\alpha}{|\\mathcal S|}\\sum_s \\big(r_\\pi(s) + \\gamma \\sum_{s'}
        P_\\pi(s, s')\\hat v(s', \\mathbf w) - \\hat v(s, \\mathbf w)\\big)\\mathbf x(s)$. `baird.features()`,
        `baird.transition_matrix()` and `baird.target_policy()` give Baird's MDP.
    """),
    Exercise(fa.expected_semi_gradient_dp),
    Test("baird_expected_dp", 2, visible=cells.visible_baird_expected_dp,
         hidden=cells.hidden_baird_expected_dp, expected=_baird_cases),
    Markdown("""
        ## 4. Semi-gradient Sarsa with tile coding on Mountain Car

        The tile coder is given: `coder.tiles(s)` returns the `coder.n_tilings` active tiles of a
        state (position, velocity). $\\hat q(s, a, \\mathbf w)$ is the sum of `w[a, i]` over those
        tiles. gymnasium's `MountainCar-v0` cuts episodes at 200 steps; `mountain_car()` lifts
        that limit, as in the book.
    """),
    Given((tc.TileCoder, tc.mountain_car_coder, tc.mountain_car), "given_tiles"),
    Exercise(tc.semi_gradient_sarsa),
    Test("sarsa_mountain_car", 2, visible=cells.visible_sarsa_mountain_car,
         hidden=(cells.sarsa_envs, cells.hidden_sarsa_mountain_car), expected=lambda: {**_sarsa_bound(), **_sarsa_cases()}),
    Markdown("""
        ## 5. DQN: experience replay

        DQN stores transitions in a circular buffer and learns from uniformly sampled batches,
        which breaks the correlation between consecutive samples.
    """),
    Given((dqn.ReplayBuffer, dqn.Batch, dqn.new_replay_buffer), "given_buffer"),
    Exercise(dqn.store_transition),
    Test("store_transition_circular", 1, visible=cells.visible_store_transition_circular,
         hidden=cells.hidden_store_transition_circular, expected=_store_cases),
    Exercise(dqn.sample_batch),
    Test("sample_batch_filled_slots", 1, visible=cells.visible_sample_batch_filled_slots,
         hidden=(value_error_helper, cells.hidden_sample_batch_filled_slots)),
    Markdown("""
        ## 6. Exploration: the epsilon schedule

        $\\epsilon$ decays linearly from `start` to `end` over `decay_steps` steps, then stays at `end`.
        Acting is given: `epsilon_greedy_q` draws a coin from `rng`, then (when exploring) an action.
    """),
    Exercise(dqn.linear_epsilon),
    Test("linear_epsilon_values", 1, visible=cells.visible_linear_epsilon_values,
         hidden=cells.hidden_linear_epsilon_values, expected=_epsilon_cases),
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
    Test("q_taken_gather", 1, visible=(cells.linear_helper, cells.visible_q_taken_gather),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_q_taken_gather),
         expected=_torch_cases),
    Exercise(dqn.dqn_target),
    Test("dqn_target_values", 2, visible=(cells.linear_helper, cells.visible_dqn_target_values),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_dqn_target_values),
         expected=_torch_cases),
    Exercise(dqn.double_dqn_target),
    Test("double_dqn_target_values", 1, visible=(cells.linear_helper, cells.visible_double_dqn_target_values),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_double_dqn_target_values),
         expected=_torch_cases),
    Exercise(dqn.dqn_loss),
    Test("dqn_loss_and_gradient", 2, visible=(cells.linear_helper, cells.visible_dqn_loss_and_gradient),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_dqn_loss_and_gradient),
         expected=_torch_cases),
    Markdown("""
        ## 8. Target-network updates and one training step

        The hard update copies $\\theta$ into $\\theta^-$ every so many steps; the soft (Polyak)
        update moves it a little each step, $\\theta^- \\leftarrow \\tau\\theta + (1 - \\tau)\\theta^-$.
    """),
    Exercise(dqn.hard_update),
    Test("hard_update_copies", 1, visible=(cells.linear_helper, cells.visible_hard_update_copies),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_hard_update_copies),
         expected=_torch_cases),
    Exercise(dqn.soft_update),
    Test("soft_update_polyak", 1, visible=(cells.linear_helper, cells.visible_soft_update_polyak),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_soft_update_polyak),
         expected=_torch_cases),
    Exercise(dqn.train_step),
    Test("train_step_sgd", 1, visible=(cells.linear_helper, cells.visible_train_step_sgd),
         hidden=(cells.linear_helper, cells.torch_setup, cells.hidden_train_step_sgd),
         expected=_torch_cases),
    Markdown(f"""
        ## 9. The training loop

        Assemble the parts: act, store, sample, step, update the target network. The tests run it
        on a corridor of 6 cells (one-hot observations; +1 for reaching the right end, episodes cut
        after 20 steps), where $q_*(s, \\text{{right}}) = 0.9^{{4 - s}}$ with $\\gamma = 0.9$.
    """),
    Exercise(dqn.dqn_learn),
    Test("dqn_learn_time_limit", 1, visible=(cells.corridor_env, f"""
        # Episodes cut at 20 steps are truncated, not terminated: only transitions into cell 5 are terminal.
        config = {CORRIDOR_CONFIG_SOURCE}
        torch.manual_seed(0)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        returns, buffer = dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2),
                                    config, np.random.default_rng(0), seed=0)
        check_equal(buffer.size, 600, "the transitions stored in 600 steps")
        check_equal(buffer.terminated.astype(int), buffer.next_observations[:, 5].astype(int),
                    "terminated flags in the buffer (1 exactly where S' is cell 5)")
    """), hidden=(cells.corridor_env, f"""
        config = {CORRIDOR_CONFIG_SOURCE}
        torch.manual_seed(3)
        q_net, target_net = mlp([6, 16, 2], dtype=torch.float64), mlp([6, 16, 2], dtype=torch.float64)
        returns, buffer = dqn_learn(_Corridor(), q_net, target_net, torch.optim.Adam(q_net.parameters(), lr=1e-2),
                                    config, np.random.default_rng(3), seed=3)
        check_close(buffer.terminated[:buffer.size] - buffer.next_observations[:buffer.size, 5], np.zeros(600),
                    "the terminated flags stored, less whether S' is cell 5 (cut episodes are not terminal)")
        check_equal([buffer.size, buffer.position], [600, 600], "[size, position] after 600 steps into 1000 slots")
    """, cells.hidden_dqn_learn_schedule), expected=_dqn_schedule_cases),
    Test("dqn_learn_corridor", 2, visible=(cells.corridor_env, f"""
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
    """), hidden=(cells.corridor_env, f"""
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
