"""Chapter 5 linear function approximation, tile coding and the environments, against the book.

Exact numbers (the projections, the TD fixed point, Baird's expected DP) are our own solves of
the book's examples, and the issue's independent figures; sampled runs are compared with them
within tolerances stated at each test.
"""
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.envs import baird
from solutions import linear_fa as fa
from solutions import tile_coding as tc

# Sutton & Barto Figure 9.1 / 9.2 (our independent solves, 3 decimals)
MC_PROJECTION = [-0.830, -0.652, -0.466, -0.279, -0.087, 0.093, 0.279, 0.466, 0.652, 0.830]
TD_FIXED_POINT_ENDS = (-0.693, 0.731)


@pytest.fixture(scope="module")
def walk():
    env = gym.make("rlcourse/RandomWalk1000-v0").unwrapped
    p, r, _ = env.random_policy_model()
    return {"v": env.true_values(), "mu": env.on_policy_distribution(), "P": p, "r": r,
            "X": fa.aggregation_matrix()}


@pytest.mark.parametrize("env_id", ["rlcourse/RandomWalk1000-v0", "rlcourse/Baird-v0"])
def test_check_env(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_random_walk_1000_jumps_and_ends():
    env = gym.make("rlcourse/RandomWalk1000-v0")
    state, _ = env.reset(seed=0)
    assert state == 500
    for action, side in ((0, -1), (1, 1)):
        env.reset(seed=1)
        moves = []
        for _ in range(200):
            env.unwrapped._state = 500
            nxt, reward, terminated, truncated, _ = env.step(action)
            moves.append(side * (nxt - 500))
            assert reward == 0.0 and not terminated and not truncated
        assert min(moves) >= 1 and max(moves) <= 100 and len(set(moves)) > 50
    outcomes = set()
    for _ in range(100):  # from state 50, jumps of 50..100 to the left end the episode
        env.unwrapped._state = 50
        nxt, reward, terminated, _, _ = env.step(0)
        outcomes.add((reward, terminated, nxt == 0))
    assert outcomes == {(-1.0, True, True), (0.0, False, False)}
    with pytest.raises(ValueError, match="action"):
        env.step(2)


def test_random_walk_true_values_are_antisymmetric_and_near_linear(walk):
    v = walk["v"]
    assert np.allclose(v, -v[::-1], atol=1e-12)
    # Figure 9.1: v_pi runs from about -0.92 to 0.92, close to a straight line in the middle
    assert v[0] == pytest.approx(-0.92, abs=0.01) and v[499] == pytest.approx(-0.0012, abs=0.002)
    assert np.all(np.diff(v) > 0)


def test_on_policy_distribution_peaks_in_the_middle(walk):
    mu = walk["mu"]
    assert mu.sum() == pytest.approx(1.0) and np.all(mu > 0)
    # Figure 9.1's histogram: about 1.3% at the start state, under 0.2% at the ends
    assert mu.argmax() in (499, 500) and 0.012 < mu.max() < 0.015 and mu[0] < 0.002


def test_mc_projection_and_td_fixed_point_match_the_book(walk):
    w_mc = fa.mc_projection(walk["X"], walk["v"], walk["mu"])
    assert np.allclose(w_mc, MC_PROJECTION, atol=5e-4)
    assert np.sqrt(fa.value_error(w_mc, walk["X"], walk["v"], walk["mu"])) == pytest.approx(0.054, abs=5e-4)
    w_td = fa.td_fixed_point(walk["P"], walk["r"], walk["mu"], walk["X"], 1.0)
    assert (w_td[0], w_td[-1]) == pytest.approx(TD_FIXED_POINT_ENDS, abs=5e-4)
    ve_td = fa.value_error(w_td, walk["X"], walk["v"], walk["mu"])
    assert np.sqrt(ve_td) == pytest.approx(0.117, abs=5e-4)
    # the bound VE(w_TD) <= 1 / (1 - gamma) min VE holds trivially at gamma = 1; at gamma = 0.9:
    w_g = fa.td_fixed_point(walk["P"], walk["r"], walk["mu"], walk["X"], 0.9)
    v_g = np.linalg.solve(np.eye(1000) - 0.9 * walk["P"], walk["r"])
    best = fa.value_error(fa.mc_projection(walk["X"], v_g, walk["mu"]), walk["X"], v_g, walk["mu"])
    assert best < fa.value_error(w_g, walk["X"], v_g, walk["mu"]) <= best / (1 - 0.9)


def test_expected_td_update_vanishes_at_the_fixed_point(walk):
    X, mu, P, r = walk["X"], walk["mu"], walk["P"], walk["r"]
    w = fa.td_fixed_point(P, r, mu, X, 1.0)
    expected_step = sum(mu[s] * (fa.semi_gradient_td0_update(w, X[s], 0.0, np.zeros(10), False, 1.0, 1.0) - w)
                        for s in range(0, 1000, 1))  # the -w X x terms
    drift = (X.T * mu) @ (r + P @ X @ w - X @ w)
    assert np.allclose(drift, 0.0, atol=1e-12)
    assert np.abs(expected_step).max() > 0  # the update itself is not the zero map
    # A is positive definite (on-policy TD): A + A^T has positive eigenvalues
    A = (X.T * mu) @ (np.eye(1000) - P) @ X
    assert np.linalg.eigvalsh(A + A.T).min() > 0


def test_gradient_mc_closed_form_equals_sequential_updates():
    rng = np.random.default_rng(3)
    counts, outcomes = fa.random_walk_episodes_visits(5, rng)
    w, alpha = np.zeros(10), 0.1
    for c, g in zip(counts, outcomes):
        for group in np.repeat(np.arange(10), c):
            w = fa.gradient_mc_update(w, np.eye(10)[group], g, alpha)
    w_closed = np.zeros(10)
    for c, g in zip(counts, outcomes):
        w_closed = g + (1 - alpha) ** c * (w_closed - g)
    assert np.allclose(w, w_closed)
    assert counts.sum() > 5 and set(outcomes.tolist()) <= {-1.0, 1.0}


def test_aggregation_features_groups_and_terminals():
    x = fa.aggregation_features([0, 1, 100, 101, 1000, 1001], 1000, 10)
    assert x.tolist()[0] == [0.0] * 10 and x.tolist()[-1] == [0.0] * 10
    assert [int(row.argmax()) for row in x[1:5]] == [0, 0, 1, 9] and np.all(x[1:5].sum(axis=1) == 1)


def test_updates_by_hand():
    w = np.array([1.0, -1.0])
    assert fa.gradient_mc_update(w, [1.0, 2.0], 2.0, 0.5).tolist() == [2.5, 2.0]  # G - v = 3
    # delta = 1 + 0.5 * (0.5 * 1 - 1 * ... ) : v(S) = -1, v(S') = 1: delta = 1 + 0.5 + 1 = 2.5
    assert fa.semi_gradient_td0_update(w, [0.0, 1.0], 1.0, [1.0, 0.0], False, 0.1, 0.5).tolist() == [1.0, -0.75]
    assert fa.semi_gradient_td0_update(w, [0.0, 1.0], 1.0, [1.0, 0.0], True, 0.1, 0.5).tolist() == [1.0, -0.8]
    assert w.tolist() == [1.0, -1.0]


def test_baird_expected_dp_diverges_as_the_issue_states():
    X, p, r = fa.baird_dp_arrays()
    history = fa.expected_semi_gradient_dp([1, 1, 1, 1, 1, 1, 10, 1], X, p, r, 0.99, 0.01, 1000)
    assert np.allclose(history[-1, :6], 114.4, atol=0.05)
    assert history[-1, 6] == pytest.approx(6.85, abs=0.01) and history[-1, 7] == pytest.approx(335.0, abs=0.1)
    grows = [0, 1, 2, 3, 4, 5, 7]  # w_7 falls from 10 towards 6.85 while the others blow up
    assert np.all(history[-1, grows] > 3 * history[500, grows])


def test_baird_semi_gradient_td_diverges_and_tdc_converges():
    history = fa.baird_semi_gradient_td([1, 1, 1, 1, 1, 1, 10, 1], 1000, 0.01, 0.99, np.random.default_rng(0))
    assert np.abs(history[-1]).max() > 100  # Figure 11.2 left: w_8 near 300 after 1000 steps
    # Figure 11.6 (expected TDC, alpha 0.005, beta 0.05): the projected Bellman error goes to 0,
    # while VE stalls (sqrt(VE) near 2): the weights settle at a point of zero PBE, not at v_pi = 0
    ws, _ = fa.baird_expected_tdc([1, 1, 1, 1, 1, 1, 10, 1], 1000, 0.005, 0.05, 0.99)
    X, p, r = fa.baird_dp_arrays()
    pbe = [fa.projected_bellman_error(w, X, p, r, 0.99, np.full(7, 1 / 7)) for w in (ws[0], ws[-1])]
    assert pbe[0] > 50 and pbe[1] < 1e-4  # a millionth of where it started
    ve = [np.mean((X @ w) ** 2) for w in (ws[0], ws[-1])]
    assert 1.0 < np.sqrt(ve[1]) < 0.5 * np.sqrt(ve[0])


def test_baird_env_follows_the_two_actions():
    env = gym.make("rlcourse/Baird-v0")
    env.reset(seed=0)
    dashed = {env.step(baird.DASHED)[0] for _ in range(300)}
    assert dashed == set(range(6))
    assert {env.step(baird.SOLID)[0] for _ in range(20)} == {6}
    assert baird.behaviour_policy().sum(axis=1).tolist() == [1.0] * 7


# --- Tile coding ------------------------------------------------------------------------------

def test_tile_coder_one_tile_per_tiling_nearby_points_share_tiles():
    coder = tc.mountain_car_coder()
    tiles = coder.tiles((-0.5, 0.0))
    assert tiles.shape == (8,) and len(set(tiles.tolist())) == 8
    assert np.all(tiles // 81 == np.arange(8))  # no hashing needed: tiling k owns 81 tiles
    near = coder.tiles((-0.5 + 0.1, 0.0))  # half a tile away
    far = coder.tiles((0.4, 0.06))
    assert 4 <= len(set(tiles) & set(near)) < 8 and not set(tiles) & set(far)
    assert np.array_equal(coder.tiles((-5.0, 0.0)), coder.tiles((-1.2, 0.0)))  # clipped to the box


def test_tile_coder_generalises_over_a_fraction_of_a_tile():
    coder = tc.TileCoder(lows=(0.0,), highs=(1.0,), n_tilings=4, tiles_per_dim=4)
    # moving by a quarter of a tile (1/16) changes exactly one tiling's tile
    a, b = coder.tiles((0.30,)), coder.tiles((0.30 + 1 / 16,))
    assert np.sum(a != b) == 1


def test_tile_coder_hashes_into_the_table_when_tiles_do_not_fit():
    coder = tc.TileCoder(lows=(0.0, 0.0), highs=(1.0, 1.0), n_tilings=8, tiles_per_dim=20, table_size=512)
    points = np.random.default_rng(0).random((300, 2))
    tiles = np.array([coder.tiles(p) for p in points])
    assert tiles.min() >= 0 and tiles.max() < 512 and len(np.unique(tiles)) > 400
    again = np.array([coder.tiles(p) for p in points])
    assert np.array_equal(tiles, again)
    with pytest.raises(ValueError, match="lows < highs"):
        tc.TileCoder(lows=(1.0,), highs=(0.0,))


def test_mountain_car_time_limit_is_lifted():
    env = tc.mountain_car()
    env.reset(seed=0)
    for _ in range(500):
        _, _, terminated, truncated, _ = env.step(1)  # doing nothing never reaches the goal
        assert not terminated and not truncated


def test_semi_gradient_sarsa_learns_mountain_car():
    # Figure 10.2 (alpha 0.5/8): first episodes take hundreds to over a thousand steps, and
    # 50 episodes in, under 300 (book: about 200 by episode 50; measured on seeds 0-2: 150-260).
    w, steps = tc.semi_gradient_sarsa(tc.mountain_car(), tc.mountain_car_coder(), 50, 0.5 / 8, 0.0,
                                      np.random.default_rng(0), seed=0)
    assert steps[0] > 400 and steps[-10:].mean() < 300
    assert w.shape == (3, 4096) and np.count_nonzero(w) <= 3 * 8 * 81  # only real tiles learn
