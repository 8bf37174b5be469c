"""Posterior Cramér–Rao bound: hand computation, monotonicity, closed-loop Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from uavobs import Scenario
from uavobs.pcrlb import (
    information_matrices,
    pcrlb,
    pcrlb_bias,
    pcrlb_localization,
    rmse_ratio,
)
from uavobs.planners import GridPlanner
from uavobs.simulation import simulate

SC = Scenario.paper()


def test_two_step_information_equals_hand_computation():
    # target (300, 300): from (0, 300) the range is 300 m along x, from (300, 0) along y
    positions = np.array([[20.0, 20.0], [0.0, 300.0], [300.0, 0.0]])
    R = SC.R
    J0 = np.diag([1 / 15.0**2, 1 / 15.0**2, 1 / 0.1**2])
    H1 = np.array([0.0, 1 / 300.0, 1.0])  # [-(y_T - y)/rho², (x_T - x)/rho², 1]
    H2 = np.array([-1 / 300.0, 0.0, 1.0])
    J1 = J0 + np.outer(H1, H1) / R
    J2 = J1 + np.outer(H2, H2) / R
    J = information_matrices(positions, SC)
    np.testing.assert_allclose(J, np.stack([J0, J1, J2]), rtol=1e-12)
    np.testing.assert_allclose(pcrlb(positions, SC)[2], np.linalg.inv(J2), rtol=1e-10)
    # with state process noise: J_{k+1} = (J_k^-1 + Qx)^-1 + H^T R^-1 H
    Qx = np.diag([1.0, 2.0, 1e-4])
    sc = SC.replace(state_process_noise=(1.0, 2.0, 1e-4))
    K1 = np.linalg.inv(np.linalg.inv(J0) + Qx) + np.outer(H1, H1) / R
    K2 = np.linalg.inv(np.linalg.inv(K1) + Qx) + np.outer(H2, H2) / R
    np.testing.assert_allclose(
        information_matrices(positions, sc, Qx=Qx), np.stack([J0, K1, K2]), rtol=1e-10
    )
    # by default the bound is the simulated (static) system's, whatever Qx the EKF assumes
    np.testing.assert_allclose(information_matrices(positions, sc), J, rtol=1e-12)


def test_the_default_bound_holds_for_an_ekf_with_state_process_noise():
    # found by review: the default bound used the EKF's state_process_noise, the bound of a
    # random-walk target; on the static one the EKF with Qx > 0 beat it (RMSE / bound 0.65
    # at k = 200 over 300 runs, far below Monte Carlo noise)
    from uavobs.estimation import BiasEKF
    from uavobs.sensing import measure_bearing

    sc = SC.replace(state_process_noise=(4.0, 4.0, 1e-6))
    K, N = 100, 100
    ang = 0.01 * np.arange(K + 1)
    pos = np.array(sc.target) + 300.0 * np.c_[np.cos(ang), np.sin(ang)]
    x_true = np.array([*sc.target, sc.bias])
    err2 = np.zeros(K + 1)
    for r in range(N):
        g = np.random.default_rng(r)
        x0 = x_true + np.linalg.cholesky(sc.P0) @ g.standard_normal(3)
        f = BiasEKF(x0, sc.P0, sc.R, Qx=np.diag(sc.state_process_noise))
        e = [x0 - x_true]
        for k in range(K):
            z = measure_bearing(pos[k + 1], sc.target, sc.bias, sc.bearing_noise_std, g)
            f.step(float(z), pos[k + 1])
            e.append(f.x - x_true)
        e = np.array(e)
        err2 += e[:, 0] ** 2 + e[:, 1] ** 2
    B = pcrlb(pos, sc)
    ratio = np.sqrt(err2 / N / (B[:, 0, 0] + B[:, 1, 1]))
    lower = np.sqrt(chi2.ppf(0.001, 2 * N) / (2 * N))  # 0.1 % Monte Carlo floor
    assert ratio.min() >= lower
    # the filter-model bound (Qx given) is not one on these runs
    Bq = pcrlb(pos, sc, Qx=np.diag(sc.state_process_noise))
    assert np.sqrt(err2[-1] / N / (Bq[-1, 0, 0] + Bq[-1, 1, 1])) < lower


@pytest.fixture(scope="module")
def mc_runs():
    """20 seeds of a 40-step MOO2 closed loop (grid planner)."""
    return [simulate(SC, GridPlanner("separation", n=21), seed=s, steps=40) for s in range(20)]


def test_bound_decreases_monotonically(mc_runs):
    run = mc_runs[0]
    B = pcrlb(run)
    assert B.shape == (41, 3, 3)
    for k in range(40):
        # B_k - B_{k+1} is positive semi-definite (information only grows)
        assert np.linalg.eigvalsh(B[k] - B[k + 1]).min() >= -1e-12 * np.abs(B[k]).max()
    loc, bias = pcrlb_localization(run), pcrlb_bias(run)
    assert loc.shape == bias.shape == (41,)
    assert np.all(np.diff(loc) <= 0) and np.all(np.diff(bias) <= 0)
    assert loc[0] == pytest.approx(np.sqrt(2 * 15.0**2))
    assert bias[0] == pytest.approx(0.1)


def test_ekf_covariance_approaches_the_bound(mc_runs):
    """The EKF's own P (H at the estimate) meets the bound (H at the truth) once converged."""
    for run in mc_runs[:5]:
        B = pcrlb(run)
        P = run.covariances
        tr_B = B[-1, 0, 0] + B[-1, 1, 1]
        tr_P = P[-1, 0, 0] + P[-1, 1, 1]
        assert tr_P == pytest.approx(tr_B, rel=0.2)


def test_monte_carlo_mse_not_below_the_bound(mc_runs):
    ratio = rmse_ratio(mc_runs)
    assert ratio.shape == (41,)
    # mean over n runs of a 2-dof squared error / bound: at least chi²(2n) / 2n at 0.1%
    n = len(mc_runs)
    band = np.sqrt(chi2.ppf(0.001, 2 * n) / (2 * n))
    assert ratio.min() >= band
    assert ratio[1:].mean() >= 0.8
    bias_ratio = rmse_ratio(mc_runs, component="bias")
    assert bias_ratio[10:].mean() >= 0.8
    with pytest.raises(ValueError, match="component"):
        rmse_ratio(mc_runs, component="heading")


def test_bad_inputs():
    with pytest.raises(ValueError, match="scenario"):
        pcrlb(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="positions"):
        pcrlb(np.zeros((3, 3)), SC)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"P0": np.full((3, 3), np.inf)}, r"P0: expected a finite 3x3 matrix, got NaN or inf"),
        ({"P0": np.diag([np.inf, 1.0, 1.0])}, r"P0: expected a finite 3x3 matrix, got NaN or inf"),
        ({"Qx": np.eye(2)}, r"Qx: expected a finite 3x3 matrix, got shape \(2, 2\)"),
        ({"R": "a"}, r"R: must be a finite number > 0, got 'a'"),
        ({"R": np.array([1e-6, 2e-6])}, r"R: must be a finite number > 0"),
        ({"R": 0.0}, r"R: must be a finite number > 0, got 0.0"),
    ],
)
def test_bound_settings_are_checked(kwargs, message):
    # an all-inf P0 gave an all-NaN bound without a word; diag(inf, 1, 1) a LinAlgError
    positions = np.array([[20.0, 20.0], [21.0, 22.0], [22.0, 25.0]])
    with pytest.raises(ValueError, match=message):
        pcrlb(positions, Scenario.paper(), **kwargs)


def test_a_zero_dimensional_r_is_one_number():
    positions = np.array([[20.0, 20.0], [21.0, 22.0], [22.0, 25.0]])
    sc = Scenario.paper()
    np.testing.assert_array_equal(pcrlb(positions, sc, R=np.array(sc.R)), pcrlb(positions, sc))


def test_the_range_along_a_line_at_the_target_stays_at_its_prior_and_a_circle_shrinks_it():
    t = np.arange(301) * SC.dt
    target = np.array(SC.target)
    # flying straight at the target: every bearing is the same line, so the range along it
    # keeps its prior 15 m (sqrt(tr) -> 15 as the cross-range variance goes to 0)
    line = np.array(SC.uav_start) + np.outer(20.0 * t, [1.0, 1.0]) / np.sqrt(2.0)
    line = line[np.hypot(*(line - target).T) > 60.0]
    B = pcrlb(line, SC)
    direction = np.array([1.0, 1.0]) / np.sqrt(2.0)
    along = np.einsum("i,kij,j->k", direction, B[:, :2, :2], direction)
    np.testing.assert_allclose(along, 15.0**2, rtol=1e-3)
    assert pcrlb_localization(line, SC)[-1] > 14.99
    # circling the target at 100 m: every direction is seen, the bound falls well below 1 m
    circle = target + 100.0 * np.column_stack([np.cos(0.2 * t), np.sin(0.2 * t)])
    loc = pcrlb_localization(circle, SC)
    assert loc[-1] < 0.2 and np.all(np.diff(loc) <= 1e-12)
    assert pcrlb_bias(circle, SC)[-1] < pcrlb_bias(line, SC)[-1]


def test_rmse_ratio_and_pcrlb_name_inputs_that_are_not_runs_or_numbers():
    # found by review: rmse_ratio([positions]) or of ints raised AttributeError ('positions');
    # positions of strings, complex numbers or ragged rows gave numpy's errors naming nothing
    for runs in ([np.zeros((3, 2))], [1, 2], "ab"):
        with pytest.raises(TypeError, match="runs: expected Run objects"):
            rmse_ratio(runs)
    for positions in ("ab", [[0, 0], [1j, 1]], [[0.0, 0.0], [1.0]], [[True, False], [True, True]]):
        with pytest.raises(ValueError, match=r"positions: expected a Run or \(K \+ 1, 2\)"):
            pcrlb(positions, SC)
    np.testing.assert_array_equal(
        pcrlb([[20, 20], [21, 22]], SC), pcrlb(np.array([[20.0, 20], [21, 22]]), SC)
    )
