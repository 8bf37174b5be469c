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
from uavobs.planners import GridPlanner
from uavobs.problems import StepProblem
from uavobs.sensing import wrap
from uavobs.simulation import simulate


class Unconstrained(Problem):
    def __init__(self):
        super().__init__(n_var=2, n_obj=2, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1.0 - np.sqrt(X[:, 0]) + X[:, 1]])


def test_grid_reference_front_of_an_unconstrained_problem():
    X, F, info = grid_reference_front(Unconstrained(), n=21, refine=5)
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
        ({"refine": 1}, ValueError, r"refine: must be 0 \(no finer pass\) or an integer >= 4"),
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


# ---- found by the fuzz review (scenarios inside the allowed ranges, near their edges) ----


def test_a_subnormal_error_rate_keeps_kappa_finite():
    # ln(1/a) overflowed for a < 5.6e-309, so kappa = inf and J-hat sat at its cap: MOO1's
    # f2 was constant; -ln(a) is finite for every positive float (744.4 at 5e-324)
    from uavobs.observability import kappa_threshold

    k = kappa_threshold(100, 5e-324)
    assert k == pytest.approx(math.sqrt(2 / 100) * (1 + math.sqrt(2 * 744.4400719213812)))
    assert kappa_threshold(100, 0.05) == pytest.approx(0.48759, abs=1e-5)


def test_exact_kernel_sums_of_large_clouds_are_blocked():
    # one m x m block was allocated per candidate (74.5 GiB at m = 100,000); above
    # _DIRECT_CHUNK elements the sums are now taken in blocks of samples
    import uavobs.observability as ob

    rng = np.random.default_rng(0)
    x, y = rng.normal(size=300), rng.normal(size=(3, 300))
    whole = ob._mean_kernel(x, y, 0.7), ob._self_mean_kernel(y, 0.7)
    direct = np.exp(-((y[:, :, None] - x[None, None, :]) ** 2) / (2 * 0.49)).mean(axis=(1, 2))
    np.testing.assert_allclose(whole[0], direct, rtol=1e-14)
    import tracemalloc

    def peak(f):
        tracemalloc.start()
        try:
            return f(), tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    _, whole_peak = peak(lambda: ob._self_mean_kernel(y, 0.7))
    assert whole_peak >= 300 * 300 * 8  # one 300 x 300 block of float64 at once
    chunk = ob._DIRECT_CHUNK
    try:
        ob._DIRECT_CHUNK = 1000  # 300 x 300 is now "too large": blocks of 3 samples
        (bm, bm_peak) = peak(lambda: ob._mean_kernel(x, y, 0.7))
        (bs, bs_peak) = peak(lambda: ob._self_mean_kernel(y, 0.7))
    finally:
        ob._DIRECT_CHUNK = chunk
    assert max(bm_peak, bs_peak) < 100_000  # blocks of 3 x 300, never the whole block
    blocked = bm, bs
    np.testing.assert_allclose(blocked[0], whole[0], rtol=1e-14)
    np.testing.assert_allclose(blocked[1], whole[1], rtol=1e-14)


def test_nees_of_a_numerically_singular_p_is_finite_or_inf_not_an_error():
    # a P whose Cholesky succeeds but whose LU solve meets an exact zero pivot raised
    # LinAlgError after a finished run (the CLI called it bad input, exit 2)
    from uavobs.estimation import nees

    assert nees(np.ones(3), np.diag([1.0, 0.0, 1.0])) == np.inf
    np.testing.assert_array_equal(nees(np.ones((2, 3)), np.eye(3)), [3.0, 3.0])
    sc = Scenario.paper().replace(
        bearing_noise_std=math.radians(1e-6), state_process_noise=(1e6, 1e6, 1e6)
    )
    run = simulate(sc, GridPlanner("separation", n=5), seed=17, steps=3)
    assert np.all(np.isfinite(run.nees)) and np.all(run.nees > 0)


def test_an_uncomputable_pcrlb_is_its_own_error():
    from uavobs.pcrlb import BoundUndefined, pcrlb_localization

    sc = Scenario.paper().replace(
        bearing_noise_std=math.radians(1e-6), state_process_noise=(1e6, 1e6, 1e6)
    )
    run = simulate(sc, GridPlanner("separation", n=5), seed=17, steps=3)
    # the filter-model bound (the EKF's state process noise, given as Qx) inverts each J_k
    Qx = np.diag(sc.state_process_noise)
    with pytest.raises(BoundUndefined, match=r"PCRLB: J_\d is singular in double precision"):
        pcrlb_localization(run, Qx=Qx)
    # the default, the static truth's bound, needs no inversion of J_k: computable here
    assert np.all(np.isfinite(pcrlb_localization(run)))


@pytest.mark.parametrize(
    "field, value, message",
    [
        (
            "estimate_cov_start",
            (1e-306, 1.0, 1.0),
            r"estimate_cov_start\[0\]: must be in "
            r"\[1e-12, 1e12\] m², got 1e-306",
        ),
        (
            "estimate_cov_start",
            (1.0, 1.0, 1e20 * math.radians(1) ** 2),
            r"estimate_cov_start\[2\]: must be in \[1e-12, 1e12\] rad² \(= \[3.28281e-9, "
            r"3.2828e15\] deg²\), got 3.04617e16 rad² \(= 1e20 deg²\)",
        ),
        (
            "state_process_noise",
            (0.0, 0.0, 4e9 * math.radians(1) ** 2),
            r"state_process_noise\[2\]: must be in \[0, 1e6\] rad² \(= \[0, 3.2828e9\] deg²\), "
            r"got 1.21847e6 rad² \(= 4e9 deg²\)",
        ),
    ],
)
def test_variances_have_a_floor_and_the_bias_ones_name_both_units(field, value, message):
    # a P0 variance of 1e-306 gave NEES = inf; the bias components' messages gave only rad²
    # (a TOML file writes deg²), e.g. "got 3.046174197867086e+16" for a written 1e20
    with pytest.raises(ValueError, match=message):
        Scenario.paper().replace(**{field: value})


def test_the_deg2_bounds_a_message_shows_load_from_a_toml_file(tmp_path):
    # found by review: the shown upper bound 3.28281e15 deg² was itself rejected (rounded
    # outward); the bounds are now rounded into the range
    p = tmp_path / "edge.toml"
    p.write_text(
        "estimate_cov_start = [225.0, 225.0, 3.2828e15]\nstate_process_noise = [0, 0, 3.2828e9]\n"
    )
    sc = Scenario.from_toml(p)
    assert sc.estimate_cov_start[2] <= 1e12 and sc.state_process_noise[2] <= 1e6
    p.write_text("estimate_cov_start = [225.0, 225.0, 3.28281e-9]\n")
    assert Scenario.from_toml(p).estimate_cov_start[2] >= 1e-12


@pytest.mark.parametrize(
    "R, match", [(1e-30, "non-positive or non-finite variance"), (5e-324, "overflows")]
)
def test_a_nearly_singular_or_overflowing_bound_is_bound_undefined(R, match):
    # found by review: only an exactly singular J_k raised; a nearly singular one gave
    # negative variances (a NaN localization bound) without a word, R = 5e-324 inf/NaN
    from uavobs.pcrlb import BoundUndefined, pcrlb

    sc = Scenario.paper().replace(
        bearing_noise_std=math.radians(1e-6), state_process_noise=(1e6, 1e6, 1e6)
    )
    run = simulate(sc, GridPlanner("separation", n=5), seed=17, steps=3)
    with pytest.raises(BoundUndefined, match=match):
        pcrlb(run, R=R)


def test_bad_public_inputs_raise_errors_that_name_the_field():
    """DESIGN: a ValueError/TypeError naming the field and its range, not numpy's text."""
    from uavobs.estimation import BiasEKF
    from uavobs.experiments import cells_for
    from uavobs.observability import observability_map
    from uavobs.planners import control_grid

    sc = Scenario.paper()
    rng = np.random.default_rng(0)
    samples = CompoundEyeSamples.draw(rng, 8)
    X = np.array([[30.0, 0.0], [40.0, 0.1]])
    args = (sc, np.zeros(2), 0.0, np.array([300.0, 300.0]))
    for cap in (math.nan, -1.0, 0.0):  # NaN made f2 NaN; a negative cap switched it off
        with pytest.raises(ValueError, match=r"separation_cap: must be a finite number > 0"):
            StepProblem(*args, objective="separation", separation_cap=cap)
    F = StepProblem(*args, objective="separation", separation_cap=1e12).evaluate(
        X, return_values_of=["F"]
    )
    f2 = F[:, 1]
    assert np.all(np.isfinite(f2))
    # inf is "no cap", as before; a 0-d array is its number
    F_inf = StepProblem(*args, objective="separation", separation_cap=math.inf).evaluate(
        X, return_values_of=["F"]
    )
    np.testing.assert_array_equal(F_inf, F)
    assert (
        StepProblem(*args, objective="separation", separation_cap=np.array(50.0)).separation_cap
        == 50.0
    )
    with pytest.raises(TypeError, match=r"rng: must be a numpy.random.Generator"):
        CompoundEyeSamples.draw(0, 5)
    with pytest.raises(TypeError, match=r"scenarios: must be a mapping of names to Scenarios"):
        cells_for([sc], {"g": {"planner": "grid"}}, [0])
    with pytest.raises(TypeError, match=r"planners: must be a mapping"):
        cells_for({"paper": sc}, ["grid"], [0])
    kw = dict(samples=samples, process_std=3.0, bearing_std=0.01)
    with pytest.raises(ValueError, match=r"origin: must be a finite \(x, y\) position \[m\]"):
        MMDObservability(np.zeros(3), np.ones(2), **kw)
    for bad in (["a", "b"], ["20", "20"], [True, False], [1j, 2]):  # numeric strings too
        with pytest.raises(TypeError, match=r"target: must be a finite \(x, y\) position"):
            MMDObservability(np.zeros(2), bad, **kw)
    # any array of two numbers is a position, as before
    obs = MMDObservability(np.zeros((1, 2)), np.array([[1.0], [2.0]]), **kw)
    assert obs.origin.shape == obs.target.shape == (2,) and obs.target.tolist() == [1.0, 2.0]
    # the legacy RandomState draws as before
    legacy = CompoundEyeSamples.draw(np.random.RandomState(0), 4)
    assert legacy.position_noise.shape == (4, 2)
    with pytest.raises(TypeError, match=r"BiasEKF: x must be 3 numbers"):
        BiasEKF(x="abc", P=np.eye(3), R=1e-4)
    with pytest.raises(TypeError, match=r"BiasEKF: R must be a positive variance \[rad²\]"):
        BiasEKF(x=np.zeros(3), P=np.eye(3), R="a")
    with pytest.raises(TypeError, match=r"BiasEKF: Qx must be a 3x3 matrix of numbers"):
        BiasEKF(x=np.zeros(3), P=np.eye(3), R=1e-4, Qx="q")
    assert BiasEKF(x=np.zeros(3), P=np.eye(3), R=np.float64(1e-4)).R == 1e-4
    with pytest.raises(TypeError, match=r"resolution: must be a finite number > 0"):
        observability_map(resolution="1")
    with pytest.raises(ValueError, match=r"extent: must be \(x0, x1, y0, y1\)"):
        observability_map(extent=(0.0, math.nan, 0.0, 1.0))
    for n in (1, 2.5, 4002, True):
        with pytest.raises(ValueError, match=r"n: grid points per axis must be an integer in"):
            control_grid(sc, n)
    assert control_grid(sc, 2).shape == (4, 2)


def test_public_mmd_helpers_refuse_what_gives_inf_nan_or_a_constant_j_hat():
    # each was accepted: kernel_bound = inf gave kappa = inf and J-hat = the cap at every
    # point; m = True gave kappa for m = 1; a given kappa of NaN gave the cap everywhere and
    # 0 gave J-hat = 0 ("observable") everywhere; j_hat's cap = 0 raised ZeroDivisionError
    # and cap < 0 gave inf; empty sample sets gave NaN with numpy's warnings; a zero kernel
    # width gave k(s, s) = NaN
    from uavobs.observability import gaussian_kernel, kappa_threshold, mmd_biased_squared

    with pytest.raises(ValueError, match=r"^kernel_bound: .* finite and > 0"):
        kappa_threshold(100, 0.05, math.inf)
    with pytest.raises(ValueError, match=r"^m: must be an integer >= 1, got True"):
        kappa_threshold(True)
    samples = CompoundEyeSamples.draw(np.random.default_rng(0), 10)
    for kappa in (math.nan, math.inf, 0.0, -0.5):
        with pytest.raises(ValueError, match=r"^kappa: must be"):
            MMDObservability((20.0, 20.0), (280.0, 280.0), samples, 5.0, 0.01, kappa=kappa)
    for cap in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match=r"^cap: must be"):
            j_hat(0.0, 0.49, cap=cap)
    with pytest.raises(ValueError, match=r"^kappa: must be"):
        j_hat(0.1, math.nan)
    with pytest.raises(ValueError, match=r"^x: expected shape \(m,\) with m >= 1"):
        mmd_biased_squared([], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^y: expected shape"):
        mmd_biased_squared([1.0], np.empty((3, 0)))
    with pytest.raises(ValueError, match=r"^beta: must be"):
        gaussian_kernel(0.0, 0.0, 0.0)
    # the values in range are unchanged
    assert kappa_threshold(100, 0.05, 1.0) == pytest.approx(0.48759, abs=1e-5)
    assert j_hat(0.0, 0.49) == 1e6 and gaussian_kernel(1.0, 1.0, 0.5) == 1.0
    assert mmd_biased_squared([0.0], [0.0]) == 0.0
