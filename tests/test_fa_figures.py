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
