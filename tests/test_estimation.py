import math

import numpy as np
import pytest

from uavobs.estimation import (
    BiasEKF,
    BiasUKF,
    chi2_band,
    measurement_function,
    measurement_jacobian,
    nees,
    nis,
)
from uavobs.sensing import measure_bearing, wrap


def test_jacobian_against_numerical(rng):
    for _ in range(20):
        x = np.array([*rng.uniform(-100, 100, 2), rng.uniform(-0.2, 0.2)])
        p = rng.uniform(-100, 100, 2)
        H = measurement_jacobian(x, p)
        num = np.empty(3)
        for i in range(3):
            e = np.zeros(3)
            e[i] = 1e-6
            num[i] = (measurement_function(x + e, p) - measurement_function(x - e, p)) / 2e-6
        np.testing.assert_allclose(H, num, rtol=1e-6, atol=1e-10)


def test_jacobian_on_the_estimate_is_finite():
    H = measurement_jacobian(np.array([1.0, 1.0, 0.0]), np.array([1.0, 1.0]))
    assert np.all(np.isfinite(H))


def test_innovation_wraps_across_pi():
    # predicted bearing just under +pi, measurement just over -pi: the innovation is small
    ekf = BiasEKF(
        x=np.array([-100.0, 1e-3, 0.0]), P=np.diag([25.0, 25.0, 1e-4]), R=math.radians(0.5) ** 2
    )
    z = -math.pi + 0.001
    h = measurement_function(ekf.x, np.zeros(2))
    assert h > 3.14
    y, S = ekf.update(z, np.zeros(2))
    assert abs(y) < 0.01
    assert y == pytest.approx(((z - h + math.pi) % (2 * math.pi)) - math.pi)


def test_update_hand_value():
    P = np.diag([100.0, 100.0, 0.01])
    ekf = BiasEKF(x=np.array([100.0, 0.0, 0.0]), P=P, R=1e-4)
    z = 0.05
    H = np.array([0.0, 0.01, 1.0])
    S = H @ P @ H + 1e-4
    K = P @ H / S
    y, S_got = ekf.update(z, np.zeros(2))
    assert S_got == pytest.approx(S)
    np.testing.assert_allclose(ekf.x, np.array([100.0, 0.0, 0.0]) + K * 0.05)
    IKH = np.eye(3) - np.outer(K, H)
    np.testing.assert_allclose(ekf.P, IKH @ P @ IKH.T + 1e-4 * np.outer(K, K))


def test_covariance_symmetric_positive_definite(rng):
    ekf = BiasEKF(
        x=np.array([280.0, 280.0, 0.17]), P=np.diag([225.0, 225.0, 0.01]), R=math.radians(0.5) ** 2
    )
    target = np.array([300.0, 300.0])
    for k in range(500):
        p = np.array([20.0 + 0.5 * k, 20.0 + 60 * math.sin(0.05 * k)])
        ekf.update(measure_bearing(p, target, math.radians(5), math.radians(0.5), rng), p)
        assert np.allclose(ekf.P, ekf.P.T, atol=0)
        assert np.all(np.linalg.eigvalsh(ekf.P) > 0)


def test_nees_nis_helpers():
    assert nees(np.array([1.0, 2.0, 0.0]), np.diag([1.0, 4.0, 1.0])) == pytest.approx(2.0)
    assert nis(0.2, 0.04) == pytest.approx(1.0)
    lo, hi = chi2_band(3, 50)
    assert lo < 3 < hi
    assert lo == pytest.approx(2.36, abs=0.02) and hi == pytest.approx(3.72, abs=0.02)


def test_nees_consistent_on_circling_observer():
    """50 Monte Carlo runs of a circling observer: mean NEES inside the 95 % chi² band.

    The observer circles the target at 1 km with the paper's initial covariance, where the
    linearisation is good. (At 150 m the first updates are strongly nonlinear, 15 m of
    position error being ~6 deg of bearing against 0.5 deg of noise, and the EKF is
    overconfident for the whole run: mean NEES ~ 4-9. That is the known EKF behaviour, not
    tested here.) The per-step means are correlated in time (same runs), so we require 80 %
    of the steps inside the per-step band and the time average inside it too.
    """
    target = np.array([300.0, 300.0])
    P0 = np.diag([15.0**2, 15.0**2, 0.1**2])
    R = math.radians(0.5) ** 2
    n_runs, n_steps, burn = 50, 300, 50
    N = np.empty((n_runs, n_steps))
    for r in range(n_runs):
        g = np.random.default_rng(1000 + r)
        x_true = np.array([*target, math.radians(5)])
        x0 = x_true + g.multivariate_normal(np.zeros(3), P0)
        ekf = BiasEKF(x=x0, P=P0, R=R)
        for k in range(n_steps):
            ang = 0.02 * k
            p = target + 1000.0 * np.array([math.cos(ang), math.sin(ang)])
            z = measure_bearing(p, target, x_true[2], math.sqrt(R), g)
            ekf.update(z, p)
            N[r, k] = nees(ekf.x - x_true, ekf.P)
    mean_nees = N.mean(axis=0)[burn:]
    lo, hi = chi2_band(3, n_runs)
    inside = np.mean((mean_nees >= lo) & (mean_nees <= hi))
    assert inside >= 0.8
    assert lo <= mean_nees.mean() <= hi


# ---------------------------------------------------------------------------------------------
# BiasUKF
# ---------------------------------------------------------------------------------------------

R_PAPER = math.radians(0.5) ** 2


def test_ukf_equals_ekf_where_the_model_is_linear():
    # 5 km away with 1 m of position spread, h is linear over the sigma set to ~1e-7 rad
    for kappa in (0.0, 1.0):
        x0, P = np.array([5000.0, 5000.0, 0.1]), np.diag([1.0, 1.0, 1e-4])
        ekf, ukf = BiasEKF(x0, P, R_PAPER), BiasUKF(x0, P, R_PAPER, kappa=kappa)
        y_e, S_e = ekf.update(0.9, np.zeros(2))
        y_u, S_u = ukf.update(0.9, np.zeros(2))
        assert y_u == pytest.approx(y_e, rel=1e-6) and S_u == pytest.approx(S_e, rel=1e-6)
        np.testing.assert_allclose(ukf.x, ekf.x, rtol=1e-9)
        np.testing.assert_allclose(ukf.P, ekf.P, rtol=1e-5, atol=1e-12)


def test_ukf_predicts_the_bearing_moments_better_than_the_linearisation():
    # 150 m from a target known to 20 m x 10 m: h is nonlinear over the prior and its mean
    # moves off h(x0). The mean and variance of h(x), x ~ N(x0, P), by 400,000 Monte Carlo
    # draws (0.00675 and 0.02159), against what each filter uses (the UKF: z - y and Pzz,
    # 0.00667 and 0.02174; the EKF: h(x0) and H P H^T + R, 0 and 0.02120). (Much closer in,
    # e.g. 63 m with 15 m of spread, the sigma set is too coarse and the UKF's mean is off.)
    x0, P = np.array([106.0, 106.0, 0.0]), np.diag([400.0, 100.0, 0.01])
    pos, z = np.zeros(2), 0.8
    draws = np.random.default_rng(5).multivariate_normal(x0, P, size=400_000)
    dev = wrap(measurement_function(draws.T, pos) - measurement_function(x0, pos))
    mc_mean, mc_var = dev.mean(), dev.var() + R_PAPER
    y_u, S_u = BiasUKF(x0, P, R_PAPER).update(z, pos)
    y_e, S_e = BiasEKF(x0, P, R_PAPER).update(z, pos)
    ukf_mean = wrap(z - y_u - measurement_function(x0, pos))
    ekf_mean = wrap(z - y_e - measurement_function(x0, pos))
    assert ekf_mean == pytest.approx(0.0, abs=1e-15)
    assert abs(ukf_mean - mc_mean) < 0.5 * abs(ekf_mean - mc_mean)
    assert abs(S_u - mc_var) < 0.5 * abs(S_e - mc_var)


def test_ukf_residuals_wrap_across_pi():
    # the same update with bearing and bias estimate shifted by c so that the sigma set's
    # predicted bearings straddle +-pi: the result is the shifted result
    x0, P = np.array([-120.0, 40.0, 0.02]), np.diag([225.0, 225.0, 0.01])
    pos, z = np.zeros(2), 2.84
    ref = BiasUKF(x0, P, R_PAPER)
    y0, S0 = ref.update(z, pos)
    c = math.pi - measurement_function(x0, pos) + 0.02  # h(x0) + c just above pi
    shifted = BiasUKF(x0 + np.array([0.0, 0.0, c]), P, R_PAPER)
    y1, S1 = shifted.update(float(wrap(z + c)), pos)
    assert y1 == pytest.approx(y0, abs=1e-12) and S1 == pytest.approx(S0, rel=1e-12)
    np.testing.assert_allclose(shifted.x - np.array([0.0, 0.0, c]), ref.x, atol=1e-9)
    np.testing.assert_allclose(shifted.P, ref.P, rtol=1e-9, atol=1e-15)


def test_ukf_covariance_shrinks_and_stays_positive_definite(rng):
    ukf = BiasUKF(np.array([280.0, 280.0, 0.17]), np.diag([225.0, 225.0, 0.01]), R_PAPER)
    target = np.array([300.0, 300.0])
    for k in range(500):
        p = np.array([20.0 + 0.5 * k, 20.0 + 60 * math.sin(0.05 * k)])
        before = ukf.P.copy()
        ukf.update(measure_bearing(p, target, math.radians(5), math.radians(0.5), rng), p)
        assert np.allclose(ukf.P, ukf.P.T, atol=0)
        assert np.all(np.linalg.eigvalsh(ukf.P) > 0)
        assert np.all(np.linalg.eigvalsh(before - ukf.P) > -1e-9 * np.abs(before).max())
    assert np.hypot(*(ukf.x[:2] - target)) < 5.0


def test_ukf_bad_inputs():
    P = np.diag([225.0, 225.0, 0.01])
    with pytest.raises(ValueError, match="kappa must be > -3"):
        BiasUKF(np.zeros(3), P, R_PAPER, kappa=-3.0)
    with pytest.raises(ValueError, match="R must be a positive variance"):
        BiasUKF(np.zeros(3), P, 0.0)
    ukf = BiasUKF(np.array([100.0, 0.0, 0.0]), P, R_PAPER)
    ukf.P = np.diag([1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="not positive definite"):
        ukf.update(0.0, np.zeros(2))


@pytest.mark.parametrize("cls", [BiasEKF, BiasUKF])
def test_filters_reject_bad_construction_and_measurements(cls):
    P = np.diag([225.0, 225.0, 0.01])
    x0 = np.array([280.0, 280.0, 0.0])
    with pytest.raises(ValueError, match=f"{cls.__name__}: P must be symmetric positive definite"):
        cls(x0, np.diag([225.0, -1.0, 0.01]), R_PAPER)
    with pytest.raises(ValueError, match="P must be symmetric"):
        cls(x0, P + np.triu(np.ones((3, 3)), 1), R_PAPER)
    with pytest.raises(ValueError, match="Qx must be a finite 3x3"):
        cls(x0, P, R_PAPER, Qx=np.eye(2))
    with pytest.raises(ValueError, match="Qx must be symmetric positive semidefinite"):
        cls(x0, P, R_PAPER, Qx=-np.eye(3))
    cls(x0, P, R_PAPER, Qx=np.zeros((3, 3)))  # semidefinite Qx is allowed
    f = cls(x0, P, R_PAPER)
    for z in (math.nan, math.inf):
        with pytest.raises(ValueError, match=r"update: z must be a finite bearing \[rad\]"):
            f.update(z, np.zeros(2))
    with pytest.raises(ValueError, match="z must be one bearing"):
        f.update(np.zeros(2), 0.3)  # arguments swapped
    with pytest.raises(ValueError, match=r"position must be a finite \(x, y\) pair"):
        f.update(0.3, np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match=r"position must be a finite \(x, y\) pair"):
        f.update(0.3, np.zeros(3))
    # a rejected measurement leaves the filter untouched
    np.testing.assert_array_equal(f.x, x0)
    np.testing.assert_array_equal(f.P, P)


@pytest.mark.parametrize("cls, p_bias, noise_deg", [(BiasEKF, 1e12, 1e-6), (BiasUKF, 1e-2, 1e-10)])
def test_an_update_beyond_double_precision_is_a_filter_divergence(cls, p_bias, noise_deg):
    # found by review: a bearing noise of 1e-6 deg against a prior of 1e6 m std left the EKF
    # with a P that is not positive definite, silently (NEES around 1e12); the UKF holds
    # out longer, to 1e-10 deg
    from uavobs.estimation import FilterDivergence

    P = np.diag([1e12, 1e12, p_bias])
    R = np.radians(noise_deg) ** 2
    f = cls(np.array([280.0, 280.0, 0.1]), P, R)
    with pytest.raises(FilterDivergence, match="no longer numerically positive definite"):
        for k in range(50):
            x0, P0 = f.x.copy(), f.P.copy()
            position = np.array([20.0 + 10.0 * k, 20.0])
            f.update(float(np.arctan2(280.0 - 20.0, 280.0 - position[0])) + 0.1, position)
    np.testing.assert_array_equal(f.x, x0)  # the failed update changed nothing
    np.testing.assert_array_equal(f.P, P0)
    assert issubclass(FilterDivergence, ArithmeticError)


def test_simulate_names_the_step_of_a_filter_divergence():
    from uavobs import Scenario
    from uavobs.estimation import FilterDivergence
    from uavobs.planners import GridPlanner
    from uavobs.simulation import simulate

    sc = Scenario.paper().replace(
        bearing_noise_std=np.radians(1e-6), estimate_cov_start=(1e12, 1e12, 1e12)
    )
    with pytest.raises(FilterDivergence, match=r"^step \d+: BiasEKF: "):
        simulate(sc, GridPlanner(n=5), seed=0, steps=3)


def test_ukf_with_a_negative_centre_weight_refuses_a_negative_bearing_variance():
    # found by review: kappa = -2.9 (allowed, > -3) with a diffuse prior near the UAV gave
    # Pzz = -181 rad², a negative NIS and a P that grew by 2.2e5 m² after the measurement,
    # silently
    from uavobs.estimation import FilterDivergence

    x0, P = np.array([100.0, 0.0, 0.0]), np.diag([1e6, 1e6, 0.01])
    f = BiasUKF(x0, P, R_PAPER, kappa=-2.9)
    with pytest.raises(FilterDivergence, match="bearing variance is negative"):
        f.update(0.3, np.zeros(2))
    np.testing.assert_array_equal(f.x, x0)  # the refused update changed nothing
    np.testing.assert_array_equal(f.P, P)
    # kappa >= 0: non-negative weights, the same update goes through and shrinks P
    g = BiasUKF(x0, P, R_PAPER)
    y, S = g.update(0.3, np.zeros(2))
    assert S > R_PAPER
    assert np.linalg.eigvalsh(g.P - P).max() <= 1e-12 * np.abs(P).max()


def test_ukf_factors_a_near_singular_covariance_the_filter_accepted():
    # found by review: P (cond ~1.6e16) passes the constructor's check (and would pass the
    # last update's), but (n + kappa) P = 3 P rounds to a matrix whose Cholesky factor
    # fails: the update raised "P is not positive definite", which the docstring says only
    # an assigned P can give. sqrt(3) chol(P) is the same factor.
    from uavobs.estimation import is_spd

    P = np.array(
        [
            [66.357118873979, 42.880576716183, -19.797362363942],
            [42.880576716183, 27.973667010788, -11.88294719285],
            [-19.797362363942, -11.88294719285, 9.047022671388],
        ]
    )
    assert is_spd(P)
    f = BiasUKF(np.array([280.0, 280.0, 0.1]), P, R_PAPER)
    y, S = f.update(0.9, np.zeros(2))
    assert np.isfinite(y) and S > R_PAPER and is_spd(f.P)


@pytest.mark.parametrize(
    "kappa, exc",
    [("a", TypeError), (None, TypeError), (True, TypeError), (np.ones(2), TypeError)],
)
def test_ukf_kappa_must_be_a_number(kappa, exc):
    # found by review: a string or None gave numpy's isfinite error, an array its "truth
    # value" error, naming no field; True was taken as kappa = 1
    with pytest.raises(exc, match=r"BiasUKF: kappa must be > -3 \(n \+ kappa > 0\)"):
        BiasUKF(np.zeros(3), np.eye(3), R_PAPER, kappa=kappa)
    assert BiasUKF(np.zeros(3), np.eye(3), R_PAPER, kappa=np.array(1.0)).kappa == 1.0


@pytest.mark.parametrize("cls", [BiasEKF, BiasUKF])
def test_update_refuses_a_bearing_or_a_position_that_is_not_numbers(cls):
    # found by review: z = "0.1", b"1" and True were fused as bearings of 0.1, 1 and 1 rad;
    # None or a complex z, or a position of strings, gave float()'s errors naming nothing
    f = cls(np.array([280.0, 280.0, 0.0]), np.diag([225.0, 225.0, 0.01]), R_PAPER)
    x0, P0 = f.x.copy(), f.P.copy()
    for z in ("0.1", b"1", True, np.True_, None, 1j):
        with pytest.raises(TypeError, match=r"update: z must be a finite bearing \[rad\]"):
            f.update(z, np.zeros(2))
    for position in ("ab", ["a", "b"], [1 + 1j, 2.0], [True, False], None):
        with pytest.raises(TypeError, match=r"update: position must be a finite \(x, y\) pair"):
            f.update(0.1, position)
    with pytest.raises(ValueError, match=r"update: position must be a finite \(x, y\) pair"):
        f.update(0.1, [[0.0], [1.0, 2.0]])  # ragged
    np.testing.assert_array_equal(f.x, x0)
    np.testing.assert_array_equal(f.P, P0)
    # numbers of every kind still go through, as before
    for z, position in ((np.float32(0.1), [0, 0]), (np.array(0.1), (0.0, 0)), (0, np.zeros(2))):
        cls(x0, P0, R_PAPER).update(z, position)


def test_chi2_band_and_nis_refuse_bad_arguments():
    # found by review: prob="a" or None gave a bare TypeError from <, an array numpy's truth
    # value error; nis with S <= 0 returned a negative or NaN NIS
    for prob in ("a", None, np.array([0.5, 0.9]), True):
        with pytest.raises(TypeError, match=r"prob: must be a number in \(0, 1\)"):
            chi2_band(3, 10, prob)
    assert chi2_band(3, 10, np.array(0.9)) == chi2_band(3, 10, 0.9)
    for S in (0.0, -1.0, np.nan, np.array([1.0, 0.0])):
        with pytest.raises(ValueError, match="S: must be a positive innovation variance"):
            nis(0.1, S)


def test_chi2_band_by_hand():
    from scipy.stats import chi2

    # found by review: numpy integers multiplied in their own width, np.int32(3) *
    # np.int32(2**30) overflowed to a negative dof and the band came out (nan, nan)
    lo, hi = chi2_band(np.int32(3), np.int32(2**30))
    assert (lo, hi) == chi2_band(3, 2**30) and lo < 3 < hi

    for dof, n, prob in ((1, 1, 0.95), (3, 50, 0.95), (2, 7, 0.5), (3, 1000, 0.99)):
        lo, hi = chi2_band(dof, n, prob)
        assert lo == pytest.approx(chi2.ppf((1 - prob) / 2, dof * n) / n, rel=1e-12)
        assert hi == pytest.approx(chi2.isf((1 - prob) / 2, dof * n) / n, rel=1e-12)
