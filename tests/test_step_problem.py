import math

import numpy as np
import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.optimize import minimize

from uavobs.problems import StepProblem
from uavobs.problems.step import SEPARATION_CAP


def _problem(scenario, objective="mmd", seed=0, **kw):
    return StepProblem(
        scenario,
        np.array([100.0, 50.0]),
        0.3,
        np.array([280.0, 280.0]),
        covariance=scenario.P0,
        objective=objective,
        seed=seed,
        **kw,
    )


def _grid(scenario, n=21):
    V, W = np.meshgrid(
        np.linspace(*scenario.speed_bounds, n), np.linspace(*scenario.turn_rate_bounds, n)
    )
    return np.column_stack([V.ravel(), W.ravel()])


def test_shape_and_bounds(scenario):
    pr = _problem(scenario)
    assert (pr.n_var, pr.n_obj, pr.n_ieq_constr) == (2, 2, 1)
    np.testing.assert_allclose(pr.xl, [10, -math.radians(20)])
    np.testing.assert_allclose(pr.xu, [40, math.radians(20)])


@pytest.mark.parametrize("objective", ["mmd", "separation", "fisher"])
def test_deterministic_for_seed(scenario, objective):
    X = _grid(scenario, 9)
    F1, G1 = _problem(scenario, objective, seed=5).evaluate(X, return_values_of=["F", "G"])
    F2, G2 = _problem(scenario, objective, seed=5).evaluate(X, return_values_of=["F", "G"])
    np.testing.assert_array_equal(F1, F2)
    np.testing.assert_array_equal(G1, G2)
    F3 = _problem(scenario, objective, seed=6).evaluate(X, return_values_of=["F"])
    if objective == "mmd":
        assert not np.allclose(F1[:, 1], F3[:, 1])
    else:  # the other models draw no random numbers
        np.testing.assert_array_equal(F1, F3)


def test_hand_values(scenario):
    pr = _problem(scenario, "separation")
    V, w = 20.0, 0.1
    theta = 0.3 + w * 0.5
    p = np.array([100 + V * math.cos(theta) * 0.5, 50 + V * math.sin(theta) * 0.5])
    d = math.hypot(280 - p[0], 280 - p[1])
    a_now = math.atan2(230, 180)
    a_next = math.atan2(280 - p[1], 280 - p[0])
    F, G = pr.evaluate(np.array([[V, w]]), return_values_of=["F", "G"])
    assert F[0, 0] == pytest.approx((d - 50.0) ** 2)
    assert F[0, 1] == pytest.approx(1.0 / (a_next - a_now) ** 2)
    g = math.sin(2 * (theta - a_next)) * w + 0.12 * math.sin(a_next - theta) ** 2
    assert G[0, 0] == pytest.approx(-g)


def test_fisher_hand_value(scenario):
    pr = _problem(scenario, "fisher")
    X = np.array([[30.0, 0.0]])
    p = np.array([100 + 30 * math.cos(0.3) * 0.5, 50 + 30 * math.sin(0.3) * 0.5])
    dx, dy = 280 - p[0], 280 - p[1]
    r2 = dx * dx + dy * dy
    H = np.array([-dy / r2, dx / r2, 1.0])
    info = np.linalg.inv(scenario.P0) + np.outer(H, H) / scenario.R
    F = pr.evaluate(X, return_values_of=["F"])
    assert F[0, 1] == pytest.approx(-math.log(np.linalg.det(info)), rel=1e-10)


def test_mmd_objective_is_j_hat(scenario):
    pr = _problem(scenario, "mmd")
    X = _grid(scenario, 7)
    F = pr.evaluate(X, return_values_of=["F"])
    np.testing.assert_allclose(F[:, 1], pr.j_hat(X))
    assert np.all(F[:, 1] > 0)


@pytest.mark.parametrize("objective", ["mmd", "separation", "fisher"])
def test_no_nan_inf_anywhere(scenario, objective):
    X = _grid(scenario, 41)
    for pos, est in [
        ((100.0, 50.0), (280.0, 280.0)),
        # a candidate lands exactly on the estimate: V*dt = 10 m along heading 0
        ((270.0, 280.0), (280.0, 280.0)),
    ]:
        pr = StepProblem(
            scenario, np.array(pos), 0.0, np.array(est), covariance=scenario.P0, objective=objective
        )
        Xs = np.vstack([X, [[20.0, 0.0]]])
        F, G = pr.evaluate(Xs, return_values_of=["F", "G"])
        assert np.all(np.isfinite(F)) and np.all(np.isfinite(G))


def test_separation_zero_is_capped(scenario):
    # heading straight at the estimate with no turn: sigma = 0
    pr = StepProblem(
        scenario,
        np.array([0.0, 0.0]),
        math.pi / 4,
        np.array([100.0, 100.0]),
        objective="separation",
    )
    F = pr.evaluate(np.array([[20.0, 0.0]]), return_values_of=["F"])
    assert F[0, 1] == pytest.approx(SEPARATION_CAP, rel=1e-3)
    assert np.isfinite(F[0, 1])


def test_zero_process_noise_finite(scenario):
    sc = scenario.replace(process_noise_std=(0.0, 0.0))
    pr = StepProblem(sc, np.array([270.0, 280.0]), 0.0, np.array([280.0, 280.0]))
    F = pr.evaluate(_grid(sc, 11), return_values_of=["F"])
    assert np.all(np.isfinite(F))


def test_works_with_pymoo_nsga2(scenario):
    pr = _problem(scenario)
    res = minimize(pr, NSGA2(pop_size=50), ("n_gen", 31), seed=1)
    assert res.F.ndim == 2 and res.F.shape[1] == 2
    assert np.all(res.G <= 0)
    assert np.all(res.X >= pr.xl) and np.all(res.X <= pr.xu)
    res2 = minimize(_problem(scenario), NSGA2(pop_size=50), ("n_gen", 31), seed=1)
    np.testing.assert_array_equal(res.F, res2.F)


def test_bad_arguments(scenario):
    with pytest.raises(ValueError, match="objective: must be one of"):
        _problem(scenario, "nope")
    with pytest.raises(ValueError, match="covariance: required"):
        StepProblem(scenario, np.zeros(2), 0.0, np.ones(2), objective="fisher")
    with pytest.raises(ValueError, match="position"):
        StepProblem(scenario, np.array([np.nan, 0.0]), 0.0, np.ones(2))
    with pytest.raises(TypeError, match="scenario"):
        StepProblem({}, np.zeros(2), 0.0, np.ones(2))


def test_fisher_scores_the_predicted_covariance(scenario):
    """MOO3 fuses the next bearing with P + Qx, as the EKF does after its predict step."""
    from conftest import step_state

    from uavobs.estimation import BiasEKF
    from uavobs.planners import StepState

    sc = scenario.replace(state_process_noise=(100.0, 100.0, 1e-4))
    P = scenario.P0
    state = step_state(sc, position=(100.0, 50.0), heading=0.3)
    Qx = np.diag(sc.state_process_noise)
    np.testing.assert_array_equal(state.predicted_covariance(), P + Qx)
    pr = state.problem("fisher")
    np.testing.assert_array_equal(pr.covariance, P + Qx)
    # the objective is the log det of the EKF's posterior after predict + one update
    u = np.array([30.0, 0.0])
    p_next = np.array([100 + 30 * math.cos(0.3) * 0.5, 50 + 30 * math.sin(0.3) * 0.5])
    ekf = BiasEKF(x=np.array([280.0, 280.0, 0.1]), P=P, R=sc.R, Qx=Qx)
    ekf.predict()
    H = np.array(
        [
            -(280 - p_next[1]) / np.sum((280 - p_next) ** 2),
            (280 - p_next[0]) / np.sum((280 - p_next) ** 2),
            1.0,
        ]
    )
    posterior_info = np.linalg.inv(ekf.P) + np.outer(H, H) / sc.R
    F = pr.evaluate(u[None], return_values_of=["F"])
    assert F[0, 1] == pytest.approx(-math.log(np.linalg.det(posterior_info)), rel=1e-10)
    # with the default Qx = 0 the problem keeps the filter's P exactly
    state0 = StepState(**{**state.__dict__, "scenario": scenario})
    np.testing.assert_array_equal(state0.problem("fisher").covariance, P)


@pytest.mark.parametrize("seed, exc", [(-1, ValueError), (1.5, TypeError), ("1", TypeError)])
def test_a_bad_seed_names_the_field(scenario, seed, exc):
    # numpy's own messages ("expected non-negative integer") named no field (found by review)
    with pytest.raises(exc, match="^seed: must be an integer >= 0"):
        _problem(scenario, seed=seed)


@pytest.mark.parametrize("objective", ["mmd", "separation", "fisher"])
def test_the_bias_estimate_changes_no_objective(scenario, objective):
    # documented on StepProblem: H's bias column is 1 and the MMD clouds shift alike
    X = _grid(scenario, 9)
    F0, G0 = _problem(scenario, objective, bias_estimate=0.0).evaluate(
        X, return_values_of=["F", "G"]
    )
    F1, G1 = _problem(scenario, objective, bias_estimate=0.4).evaluate(
        X, return_values_of=["F", "G"]
    )
    np.testing.assert_array_equal(F0, F1)
    np.testing.assert_array_equal(G0, G1)


def test_the_problem_owns_its_inputs(scenario):
    # the caller's arrays were the problem's: an edit moved f1 but not the J-hat evaluator
    # (built from the old position), and voided the covariance's SPD check
    pos, est, P = np.array([100.0, 50.0]), np.array([280.0, 280.0, 0.01]), scenario.P0.copy()
    X = _grid(scenario, n=5)
    for objective in ("mmd", "fisher"):
        p = StepProblem(scenario, pos, 0.3, est, covariance=P, objective=objective, seed=0)
        F = p.evaluate(X, return_values_of=["F"])
        pos[0] += 50.0
        est[:] = 0.0
        P[0, 0] = -1.0
        np.testing.assert_array_equal(p.evaluate(X, return_values_of=["F"]), F)
        assert p.position.tolist() == [100.0, 50.0] and p.target_estimate.tolist() == [280, 280]
        for a in (p.position, p.target_estimate, p.covariance):
            with pytest.raises(ValueError, match="read-only"):
                a[0] = 1.0
        pos[:], est[:], P[:] = [100.0, 50.0], [280.0, 280.0, 0.01], scenario.P0


def test_a_generator_seed_is_drawn_from_when_the_problem_is_built(scenario):
    # drawn at first use, the samples depended on what else used the generator before it,
    # and a copy of the problem drew them for both
    import copy

    X = _grid(scenario, n=5)
    ref = _problem(scenario, "separation", seed=np.random.default_rng(0)).j_hat(X)
    rng = np.random.default_rng(0)
    p = _problem(scenario, "separation", seed=rng)
    rng.random(10)  # the caller goes on using its generator
    c = copy.copy(p)
    np.testing.assert_array_equal(c.j_hat(X), ref)
    np.testing.assert_array_equal(p.j_hat(X), ref)
    # an int seed or a SeedSequence gives the same draws whenever they are made
    np.testing.assert_array_equal(
        _problem(scenario, "separation", seed=np.random.SeedSequence(5)).j_hat(X),
        _problem(scenario, "separation", seed=np.random.SeedSequence(5)).j_hat(X),
    )


@pytest.mark.parametrize("objective", ["mmd", "separation", "fisher"])
@pytest.mark.parametrize(
    "kw, match",
    [
        ({"j_cap": 0}, "j_cap: must be a finite number > 0"),
        ({"j_cap": -1.0}, "j_cap: must be a finite number > 0"),
        ({"mmd_method": "fast"}, "mmd_method: must be 'series' or 'direct'"),
    ],
)
def test_j_hat_settings_are_checked_when_built_under_their_own_names(
    scenario, objective, kw, match
):
    # MOO2/MOO3 built the J-hat evaluator only at the first j_hat() call, and its errors
    # said "cap" and "method"
    with pytest.raises(ValueError, match=match):
        _problem(scenario, objective, **kw)
