"""Model-layer inputs outside the closed loop's habits: unconstrained problems for the
reference front, covariances that are not a covariance, NaN positions, wrap's edge."""

import math

import numpy as np
import pytest
from pymoo.core.problem import Problem

from uavobs import Scenario
from uavobs.estimation import chi2_band
from uavobs.metrics import grid_reference_front, igd_paper
from uavobs.observability import CompoundEyeSamples, MMDObservability, j_hat
from uavobs.pcrlb import information_matrices
from uavobs.problems import StepProblem
from uavobs.sensing import wrap


class Unconstrained(Problem):
    def __init__(self):
        super().__init__(n_var=2, n_obj=2, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1.0 - np.sqrt(X[:, 0]) + X[:, 1]])


def test_grid_reference_front_of_an_unconstrained_problem():
    X, F, info = grid_reference_front(Unconstrained(), n=21, refine=3)
    # the front is x1 = 0, f2 = 1 - sqrt(f1), every grid column x0 on it
    assert np.all(X[:, 1] == 0.0) and np.allclose(F[:, 1], 1.0 - np.sqrt(F[:, 0]))
    assert info["feasible_range"] == [1.0, 2.0] and len(F) >= 21


class NothingFeasible(Unconstrained):
    def __init__(self):
        Problem.__init__(self, n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        super()._evaluate(X, out)
        out["G"] = 1.0 - 0.5 * X[:, :1]  # > 0 everywhere on the box


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"n": 1}, ValueError, r"n: must be an integer >= 2, got 1"),
        ({"n": 0}, ValueError, r"n: must be an integer >= 2, got 0"),
        ({"n": 21.0}, TypeError, r"n: must be an integer >= 2, got 21.0"),
        ({"refine": 1}, ValueError, r"refine: must be 0 \(no finer pass\) or an integer >= 2"),
        ({"refine": -3}, ValueError, r"refine: must be an integer >= 0"),
        ({"chunk": 0}, ValueError, r"chunk: must be an integer >= 1"),
    ],
)
def test_grid_reference_front_checks_its_resolution(kwargs, error, message):
    # n = 1 divided by n - 1 = 0 and returned three box corners as a front; refine = 1 stepped
    # one cell down-left only (linspace(-1, 1, 1) is [-1]); n = 0 returned an empty front
    with pytest.raises(error, match=message):
        grid_reference_front(Unconstrained(), **kwargs)


def test_grid_reference_front_without_a_feasible_point_is_an_error():
    with pytest.raises(ValueError, match=r"problem: no feasible point on the 11 x 11 grid"):
        grid_reference_front(NothingFeasible(), n=11)
    X, F, info = grid_reference_front(Unconstrained(), n=2, refine=0)  # smallest grid works
    assert info["n_evaluations"] == 4 and np.allclose(F, [[0.0, 1.0], [1.0, 0.0]])


def test_fisher_objective_needs_a_covariance():
    sc = Scenario.paper()
    kw = dict(position=[20.0, 20.0], heading=0.7, target_estimate=[280.0, 280.0])
    for bad in (-np.eye(3), np.zeros((3, 3)), np.diag([1.0, 1.0, -1e-9])):
        with pytest.raises(ValueError, match="covariance: must be symmetric positive definite"):
            StepProblem(sc, **kw, covariance=bad, objective="fisher")
    asym = np.array([[225.0, 50.0, 0.0], [0.0, 225.0, 0.0], [0.0, 0.0, 0.01]])
    with pytest.raises(ValueError, match="symmetric positive definite"):
        StepProblem(sc, **kw, covariance=asym, objective="fisher")
    ok = StepProblem(sc, **kw, covariance=sc.P0, objective="fisher")
    assert np.all(np.isfinite(ok.evaluate(np.array([[20.0, 0.0]]), return_values_of=["F"])))


def test_chi2_band_rejects_what_has_no_band():
    from scipy.stats import chi2

    lo, hi = chi2.ppf([0.025, 0.975], 3000) / 1000
    assert chi2_band(3, 1000) == pytest.approx((lo, hi), rel=1e-12)
    for args, name in [((0,), "dof"), ((3, 0), "n_runs"), ((3, 10, 1.5), "prob"), ((2.5,), "dof")]:
        with pytest.raises(ValueError, match=rf"^{name}: must be"):
            chi2_band(*args)


def test_undefined_mmd_is_nan_not_the_cap():
    assert math.isnan(j_hat(math.nan, 0.49))
    assert j_hat(0.0, 0.49) == 1e6 and j_hat(0.49**2, 0.49) == pytest.approx(1.0)
    samples = CompoundEyeSamples.draw(np.random.default_rng(0), 10)
    obs = MMDObservability((20.0, 20.0), (280.0, 280.0), samples, 5.0, 0.01)
    J = obs.j_hat(np.array([[np.nan, 20.0], [40.0, 30.0]]))
    assert math.isnan(J[0]) and math.isfinite(J[1])
    with pytest.raises(ValueError, match="origin: must be a finite"):
        MMDObservability((np.nan, 20.0), (280.0, 280.0), samples, 5.0, 0.01)
    for kw, name in [(dict(p_max=0), "p_max"), (dict(cap=0.0), "cap"), (dict(tol=0.0), "tol")]:
        with pytest.raises(ValueError, match=rf"^{name}: must be"):
            MMDObservability((20.0, 20.0), (280.0, 280.0), samples, 5.0, 0.01, **kw)


def test_wrap_never_returns_plus_pi():
    edge = -math.pi - 4e-16
    assert np.mod(edge + math.pi, 2 * math.pi) == 2 * math.pi  # the rounding being fixed
    assert wrap(edge) == -math.pi
    assert wrap(np.array([edge, math.pi, 3 * math.pi]))[0] == -math.pi
    assert np.all(wrap(np.linspace(-20, 20, 10001)) < math.pi)


def test_pcrlb_needs_a_positive_definite_start():
    sc = Scenario.paper()
    pos = np.array([[20.0, 20.0], [30.0, 25.0]])
    with pytest.raises(ValueError, match="P0: must be symmetric positive definite"):
        information_matrices(pos, sc, P0=np.diag([1.0, 1.0, 0.0]))


def test_empty_front_error_shows_the_given_shape():
    with pytest.raises(ValueError, match=r"got \(0,\)"):
        igd_paper([], [[0.0, 1.0]])
