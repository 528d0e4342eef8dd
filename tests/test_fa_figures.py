"""Chapter 5's page numbers against the book: the figure functions the page calls, with the
page's arguments (``solutions.fa_figures`` defaults), checked against Sutton & Barto (2nd ed.)
and against the exact solutions, with the tolerances stated at each test."""
import numpy as np
import pytest

from solutions import fa_figures

# Figure 9.1 / 9.2: our exact solves; the book's plots agree to the pixel.
MC_PROJECTION = [-0.830, -0.652, -0.466, -0.279, -0.087, 0.093, 0.279, 0.466, 0.652, 0.830]


@pytest.fixture(scope="module")
def walk():
    return fa_figures.walk_figure()


def test_figure_9_1_runs_match_the_projection(walk):
    assert np.allclose(walk.w_mc, MC_PROJECTION, atol=5e-4)
    assert np.sqrt(walk.ve_mc) == pytest.approx(0.054, abs=5e-4)
    # 5 runs of 100,000 episodes at alpha 2e-5: on seeds 2024 and 0-2 no run was further than
    # 0.034 from the projection in any group; we allow 0.05.
    assert np.abs(walk.mc_runs - walk.w_mc).max() < 0.05


def test_figure_9_2_left_runs_match_the_td_fixed_point(walk):
    assert (walk.w_td[0], walk.w_td[-1]) == pytest.approx((-0.693, 0.731), abs=5e-4)
    assert np.sqrt(walk.ve_td) == pytest.approx(0.117, abs=5e-4)
    assert 2.0 < np.sqrt(walk.ve_td / walk.ve_mc) < 2.3  # the book: "roughly twice" MC's
    # iterate-averaged TD: within 0.025 of w_TD on seed 2024; we allow 0.04
    assert np.abs(walk.td_runs - walk.w_td).max() < 0.04
    # and the TD runs are clearly not at the MC projection (the end groups differ by 0.1)
    assert np.abs(walk.td_runs.mean(axis=0) - walk.w_mc).max() > 0.1


def test_figure_11_2_and_11_6():
    data = fa_figures.baird_figure()
    assert np.allclose(data["dp"][-1, :6], 114.4, atol=0.05)
    assert data["dp"][-1, 6] == pytest.approx(6.85, abs=0.01) and data["dp"][-1, 7] == pytest.approx(335.0, abs=0.1)
    # semi-gradient TD: the book's run reaches w_8 of about 300 after 1000 steps; the median of our
    # 10 runs must be in the hundreds too (measured 270-420 over seeds)
    assert np.median(data["td"][:, -1, 7]) > 100
    assert data["tdc_pbe"][-1] < 1e-4 * data["tdc_pbe"][0]
    assert 1.0 < np.sqrt(data["tdc_ve"][-1]) < 3.0  # Figure 11.6: sqrt(VE) levels off near 2


def test_figure_10_2_late_episodes():
    # One run of the page's alpha = 0.5/8 for 500 episodes: the book's 100-run curve ends at about
    # 120 steps; a single run's mean over episodes 451-500 was 124 (seed 2024); we allow 100-160.
    steps, (positions, velocities, cost) = fa_figures.mountain_car_figure(n_runs=1, alphas=(0.5 / 8,))
    assert steps[0, 0, 0] > 500
    assert 100 < steps[0, 0, -50:].mean() < 160
    assert cost.shape == (40, 40) and cost.min() >= -1.0  # -max_a q is a positive cost, about 0..120
    assert cost.max() > 50


# --- Figure 9.2 (right): n-step semi-gradient TD, 20 groups, first 10 episodes, 100 runs ---------

def nstep_td_loop(trajectories, ns, alphas, v_pi, n_groups):
    """The book's n-step semi-gradient TD pseudocode (section 9.4), one run, n and alpha at a
    time, step by step in t with tau = t - n + 1, replaying the given trajectories. Returns the
    RMS errors at the end of each episode, shape (len(ns), len(alphas), runs, episodes)."""
    states, lengths, outcomes = trajectories
    n_runs, n_episodes, _ = states.shape
    size = len(v_pi) // n_groups
    errors = np.zeros((len(ns), len(alphas), n_runs, n_episodes))
    for i, n in enumerate(ns):
        for j, alpha in enumerate(alphas):
            for run in range(n_runs):
                w = [0.0] * n_groups
                for e in range(n_episodes):
                    T = int(lengths[run, e])
                    S = [int(s) for s in states[run, e, :T]]
                    R = [0.0] * T + [float(outcomes[run, e])]  # R[k] is R_k; R_1 .. R_{T-1} = 0
                    t = 0
                    while True:
                        tau = t - n + 1
                        if tau >= 0:
                            G = sum(R[k] for k in range(tau + 1, min(tau + n, T) + 1))
                            if tau + n < T:
                                G += w[(S[tau + n] - 1) // size]
                            g = (S[tau] - 1) // size
                            w[g] += alpha * (G - w[g])
                        if tau == T - 1:
                            break
                        t += 1
                    values = np.repeat(w, size)
                    errors[i, j, run, e] = np.sqrt(np.mean((v_pi - values) ** 2))
    return errors


@pytest.fixture(scope="module")
def v_pi():
    from rlcourse.envs.random_walk_1000 import RandomWalk1000Env
    return RandomWalk1000Env().true_values()


@pytest.mark.parametrize("ns, alphas, n_groups", [((2, 64), (0.3, 0.9), 20), ((1, 5), (0.05, 1.0), 10)])
def test_nstep_study_equals_the_books_loop(v_pi, ns, alphas, n_groups):
    # same trajectories, vectorised over (n, alpha, run) against the pseudocode: equal to 1e-12
    from solutions import linear_fa as fa
    trajectories = fa.random_walk_trajectories(3, 2, np.random.default_rng(7))
    fast = fa.nstep_td_aggregation_errors(trajectories, ns, alphas, v_pi, n_groups)
    assert fast.shape == (2, 2, 3, 2)
    assert np.abs(fast - nstep_td_loop(trajectories, ns, alphas, v_pi, n_groups)).max() < 1e-12


def test_random_walk_trajectories():
    from solutions import linear_fa as fa
    states, lengths, outcomes = fa.random_walk_trajectories(4, 50, np.random.default_rng(3))
    assert states.shape[:2] == lengths.shape == outcomes.shape == (4, 50)
    assert states.shape[2] == lengths.max() and (states[:, :, 0] == 500).all()
    for s, T, g in zip(states.reshape(200, -1), lengths.ravel(), outcomes.ravel()):
        jumps = np.diff(s[:T])
        assert ((np.abs(jumps) >= 1) & (np.abs(jumps) <= 100)).all() and (s[T:] == 0).all()
        assert (s[:T] >= 1).all() and (s[:T] <= 1000).all()
        assert (g == 1 and s[T - 1] > 900) or (g == -1 and s[T - 1] <= 100)
    assert 0.3 < (outcomes == 1).mean() < 0.7  # symmetric walk: half of the exits on each side


def test_nstep_study_seeded_and_bad_input(v_pi):
    from solutions import linear_fa as fa
    first, again, other = (fa.nstep_td_study((1, 8), (0.0, 0.5), 4, 3, np.random.default_rng(s)) for s in (5, 5, 6))
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    # alpha = 0 leaves w at 0: the error is the RMS of v_pi itself, exactly
    assert np.allclose(first[:, 0], np.sqrt(np.mean(v_pi ** 2)), atol=1e-12)
    with pytest.raises(ValueError, match="ns"):
        fa.nstep_td_study((0, 2), (0.1,), 2, 2, np.random.default_rng(0))


@pytest.fixture(scope="module")
def nstep():
    return fa_figures.nstep_figure()


def test_figure_9_2_right_against_the_book(nstep):
    errors, ns, alphas = nstep.errors, nstep.ns, nstep.alphas
    assert errors.shape == (10, 21) and list(ns) == [2 ** k for k in range(10)]
    best_n, best_alpha = np.unravel_index(errors.argmin(), errors.shape)
    # The book's best curves (n = 4 and 8) bottom out at about 0.28 (read off its Figure 9.2
    # right, +-0.01). Our lowest error over seeds 0, 1, 2, 2024 was 0.285-0.291 (n = 4, alpha
    # 0.4), with a standard error over the 100 runs of 0.005; we allow 0.28 +- 0.02.
    assert errors.min() == pytest.approx(0.28, abs=0.02)
    assert 4 * nstep.sem[best_n, best_alpha] < 0.03
    assert ns[best_n] in (2, 4, 8, 16)
    assert 0.1 <= alphas[best_alpha] <= 0.6  # the book's best step sizes: about 0.2-0.4
    # n = 1 and n = 512 are worse at their own best alpha: we measured gaps of 0.06 and 0.2
    assert errors[0].min() > errors.min() + 0.03
    assert errors[-1].min() > errors.min() + 0.1
    # U-shaped in alpha: at the best n both ends are clearly worse than the bottom, and at
    # n = 512 the error rises steadily from alpha 0.1 on (the book's curve leaves the plot)
    assert min(errors[best_n, 0], errors[best_n, -1]) > errors.min() + 0.1
    assert (np.diff(errors[-1, 2:]) > 0).all() and errors[-1, -1] > 0.55
    # alpha = 0 never moves w from 0: every n gives the RMS of v_pi (about 0.54, the book's top left)
    assert np.ptp(errors[:, 0]) < 1e-12 and errors[0, 0] == pytest.approx(0.54, abs=0.01)
