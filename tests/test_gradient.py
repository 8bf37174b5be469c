"""GradientPlanner / StepModel: the CasADi model against the numpy model, IPOPT results."""

from __future__ import annotations

import math
import pickle
import re
import sys

import numpy as np
import pytest

from uavobs import Scenario
from uavobs.gradient import SOLVERS, GradientPlanner, StepModel, epsilon_front
from uavobs.gradient_checks import front_quality, local_optima_rate, states_from_run
from uavobs.observability import kappa_threshold
from uavobs.planners import GridPlanner, Planner, control_grid
from uavobs.problems.step import StepProblem
from uavobs.simulation import Run, simulate

SC = Scenario.paper()

# (position, heading, estimate): the start, mid range, near r_safe, and two cases east of
# the estimate where the bearing alpha is near ±pi, so alpha+ crosses the atan2 branch cut
CASES = [
    ((20.0, 20.0), math.atan2(260, 260), (280.0, 280.0)),
    ((190.0, 185.0), 2.1, (281.0, 279.0)),
    ((240.0, 235.0), -0.4, (280.0, 280.0)),
    ((400.0, 300.5), math.pi - 0.1, (300.0, 300.0)),
    ((340.0, 299.0), 1.3 + 6 * math.pi, (300.0, 300.0)),  # an unwrapped heading
]
COV = np.array([[40.0, 5.0, 0.01], [5.0, 30.0, -0.02], [0.01, -0.02, 0.004]])


def _numpy_FG(problem: StepProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    F, G = problem.evaluate(X, return_values_of=["F", "G"])
    return F, -G[:, 0]


def _candidates(seed: int, n: int = 300) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(*SC.speed_bounds, n), rng.uniform(*SC.turn_rate_bounds, n)])


@pytest.fixture(scope="module")
def short_run():
    """A 60-step MOO2 closed loop (grid planner), the source of realistic step states."""
    return simulate(SC, GridPlanner("separation", n=21), seed=0, steps=60)


# two more for MOO1, close to the estimate, where the clouds are too wide for the series and
# both models take the exact kernel sums (every candidate in the first, some in the second)
WIDE_CASES = [((290.0, 285.0), 0.3, (280.0, 280.0)), ((300.0, 300.0), 2.0, (330.0, 300.0))]


@pytest.mark.parametrize("objective", ["separation", "mmd", "fisher"])
def test_casadi_model_equals_numpy_model(objective):
    model = StepModel(SC, objective)
    cases = CASES + WIDE_CASES if objective == "mmd" else CASES
    n_direct, n_high, j_max = 0, 0, 0.0
    for i, (pos, head, est) in enumerate(cases):
        problem = StepProblem(
            SC,
            np.array(pos),
            head,
            np.array(est),
            covariance=COV,
            objective=objective,
            seed=100 + i,
            bias_estimate=0.05,
        )
        X = _candidates(i)
        F, g = _numpy_FG(problem, X)
        Fc, gc = model.evaluate(X, model.params(problem))
        np.testing.assert_allclose(Fc[:, 0], F[:, 0], rtol=1e-9, atol=0)
        # MOO1 included, at every J-hat up to the cap: both compute MMD_b² as
        # sum_n (A_n - B_n)², which cancels nothing (the kernel-sum form kxx + kyy - 2 kxy
        # lost ~eps / MMD_b² relative: 7e-10 at J-hat 6e5 in case 0)
        np.testing.assert_allclose(Fc[:, 1], F[:, 1], rtol=1e-9, atol=0)
        # g changes sign inside the box: relative 1e-9, and 1e-12 absolute where g ~ 0
        np.testing.assert_allclose(gc, g, rtol=1e-9, atol=1e-12)
        if objective == "mmd":
            obs = problem.observability
            v = (obs.candidate_samples(problem.next_state(X)[0]) - obs._centre) / obs.beta
            n_direct += int(np.sum(np.maximum(np.abs(v).max(axis=1), obs._rx) > model._r_max))
            n_high += int(np.sum(F[:, 1] > 1e4))
            j_max = max(j_max, float(F[:, 1].max()))
    if objective == "mmd":
        # both branches and the high-J-hat range (small MMD_b²) were exercised
        # (measured: 550 direct, 29 above 1e4, J-hat up to 6e5 of the 1e6 cap)
        assert n_direct >= 300 and n_high >= 20 and j_max >= 1e5, (n_direct, n_high, j_max)


def test_casadi_mmd_against_direct_kernel_sums_within_float64():
    """Against numpy's exact kernel sums: apart only by their float64 cancellation."""
    model = StepModel(SC, "mmd")
    kappa2 = kappa_threshold(SC.mmd_samples, SC.error_rate, SC.kernel_bound) ** 2
    for i, (pos, head, est) in enumerate(CASES):
        problem = StepProblem(
            SC,
            np.array(pos),
            head,
            np.array(est),
            objective="mmd",
            seed=200 + i,
            mmd_method="direct",
        )
        X = _candidates(10 + i)
        F, _ = _numpy_FG(problem, X)
        Fc, _ = model.evaluate(X, model.params(problem))
        rel = np.abs(Fc[:, 1] - F[:, 1]) / F[:, 1]
        # kxx + kyy - 2 kxy of O(1) means: a rounding of c eps in MMD_b² is c eps J / kappa²
        # relative in J-hat (c = 32); the CasADi value is the accurate one (test_observability)
        assert np.all(rel <= 1e-12 + 32 * np.finfo(float).eps * F[:, 1] / kappa2)


@pytest.mark.parametrize(
    "objective, steps",
    [("separation", [0, 1, 10, 30, 59]), ("fisher", [0, 10, 30, 59]), ("mmd", [1, 40])],
)
def test_weighted_no_worse_than_41_grid(short_run, objective, steps):
    planner = GradientPlanner(objective)
    assert isinstance(planner, Planner)
    for st in states_from_run(short_run, steps):
        plan = planner.plan(st)
        u = plan.control
        assert np.all(u >= SC.xl) and np.all(u <= SC.xu)
        problem = st.problem(objective)
        F, g = _numpy_FG(problem, u[None, :])
        assert g[0] >= 0.0 and plan.feasible
        np.testing.assert_allclose(plan.objectives, F[0], rtol=1e-12)
        ideal, span = planner.normalisation(plan.info["payoff_F"])
        Xg = control_grid(SC, 41)
        Fg, gg = _numpy_FG(problem, Xg)
        J_grid = planner.weighted_value(Fg[gg >= 0], ideal, span).min()
        J = planner.weighted_value(F, ideal, span)[0]
        assert J <= J_grid + 1e-6 * max(1.0, abs(J_grid))
        assert plan.info["solver_failures"] == 0
        # J-hat of the pick with the step's common random numbers, as every planner records
        assert plan.j_hat == pytest.approx(float(problem.j_hat(u[None, :])[0]), rel=1e-9)


@pytest.mark.parametrize(
    "objective, solver",
    [("separation", "ipopt"), ("fisher", "ipopt"), ("separation", "sqp"), ("fisher", "sqp")],
)
def test_epsilon_front_within_igd_001_of_grid_reference(short_run, objective, solver):
    states = states_from_run(short_run, [0, 30, 59])
    planner = GradientPlanner(objective, method="epsilon", solver=solver)
    rows = front_quality(states, planner=planner, n_grid=401, refine=11)
    for r in rows:
        assert r["igd_pymoo"] <= 0.01, r
        assert r["solver_failures"] == 0
        assert r["n_ref"] >= 1 and r["igd_paper"] <= r["igd_pymoo"] + 1e-12
        # a count of the front's calls that IPOPT solved again (none without SQP)
        limit = 0 if solver == "ipopt" else r["ipopt_calls"]
        assert isinstance(r["sqp_retries"], int) and 0 <= r["sqp_retries"] <= limit
    if solver == "sqp":
        # found by review: the rows' count could stay 0, or every call be retried (SQP's own
        # answers never used), and the loop above still pass. Measured: MOO2 10 of 209
        # retried; MOO3 (L-BFGS) a few, where the exact Hessian had most of them retried
        retried, calls = sum(r["sqp_retries"] for r in rows), sum(r["ipopt_calls"] for r in rows)
        assert (0 if objective == "fisher" else 1) <= retried < calls / 4, (retried, calls)


def test_one_point_moo3_front_is_scored_on_the_feasible_range():
    """Step 33 of the MOO1 NCMOWOA seed-0 run: on MOO3 both objectives share one minimiser.

    The grid's one point sits 1.7e-4 rad/s inside the barrier boundary, where IPOPT's lies,
    so IPOPT's point dominates it by 0.40 m² in f1 (of 14,996 m²): 0.40 "IGD" in raw
    units, 2.5e-4 on the feasible grid's range (measured at the current code), and 0 by
    IGD+ (README, "Gradient baselines").
    """
    from uavobs.planners import ParetoPlanner

    run = simulate(SC, ParetoPlanner("ncmowoa", "mmd"), seed=0, steps=34)
    (row,) = front_quality(states_from_run(run, [33]), "fisher", n_grid=401, refine=11)
    assert row["degenerate"] and row["n_ref"] == 1 and row["n_points"] == 1
    assert row["ref_dominated"] == 1 and row["igdp_pymoo"] == 0.0
    assert row["igd_pymoo"] <= 0.01, row


@pytest.mark.slow
def test_epsilon_front_mmd_within_igd_001(short_run):
    rows = front_quality(states_from_run(short_run, [0, 45]), "mmd", n_grid=401, refine=11)
    for r in rows:
        assert r["igd_pymoo"] <= 0.01, r


def test_epsilon_planner_picks_from_a_feasible_nondominated_front(short_run):
    st = states_from_run(short_run, [30])[0]
    plan = GradientPlanner("moo2", method="epsilon").plan(st)
    X, F = epsilon_front(st, "separation")
    assert plan.front_size == len(plan.front_F) >= 10
    assert plan.feasible and np.all(plan.front_X >= SC.xl) and np.all(plan.front_X <= SC.xu)
    # the chosen point is on the front, and the front is mutually non-dominated
    assert any(np.allclose(plan.objectives, f) for f in plan.front_F)
    Fr = plan.front_F
    dom = np.all(Fr[:, None] <= Fr[None], axis=2) & np.any(Fr[:, None] < Fr[None], axis=2)
    assert not dom.any()
    assert len(F) == len(X) and len(F) >= 10


@pytest.mark.parametrize("method", ["weighted", "epsilon"])
def test_failures_are_counted_and_recovered(short_run, method):
    planner = GradientPlanner("separation", method=method, max_iter=1, n_epsilon=4, n_refine=2)
    for st in states_from_run(short_run, [0, 30]):
        plan = planner.plan(st)
        assert plan.info["solver_failures"] >= 1
        assert "Maximum_Iterations_Exceeded" in plan.info["statuses"]
        assert len(plan.info["solve_times"]) == len(plan.info["statuses"])
        u = plan.control
        assert np.all(u >= SC.xl) and np.all(u <= SC.xu)
        _, g = _numpy_FG(st.problem("separation"), u[None, :])
        assert plan.feasible and g[0] >= 0.0
    assert planner.stats["failures"] >= 2 and planner.stats["steps"] == 2


def test_model_aliases_and_bad_arguments(short_run):
    st = states_from_run(short_run, [30])[0]
    for alias, name in (("moo1", "mmd"), ("moo2", "separation"), ("moo3", "fisher")):
        assert GradientPlanner(alias).objective == name
    u3 = GradientPlanner("moo3", warm_start=False).plan(st).control
    np.testing.assert_allclose(GradientPlanner("fisher", warm_start=False).plan(st).control, u3)
    with pytest.raises(ValueError, match="objective"):
        GradientPlanner("moo9")
    with pytest.raises(ValueError, match="method"):
        GradientPlanner("separation", method="newton")
    with pytest.raises(ValueError, match="starts"):
        GradientPlanner("separation", starts=0, warm_start=False)


def test_closed_loop_is_deterministic_and_feasible(tmp_path):
    runs = [simulate(SC, GradientPlanner("separation"), seed=3, steps=25) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].controls, runs[1].controls)
    assert runs[0].feasible.all()
    assert runs[0].localization_error[-1] < runs[0].localization_error[0]
    assert runs[0].planner["planner"] == "gradient"
    # the run record (JSON description of the planner) saves and loads
    runs[0].save(tmp_path / "run")
    assert Run.load(tmp_path / "run").planner == runs[0].planner


def test_pickled_planner_plans_the_same(short_run):
    st = states_from_run(short_run, [10])[0]
    planner = GradientPlanner("separation", warm_start=False)
    u = planner.plan(st).control
    clone = pickle.loads(pickle.dumps(planner))
    np.testing.assert_allclose(clone.plan(st).control, u, rtol=1e-10)


def test_states_from_run_match_the_run(short_run):
    states = states_from_run(short_run, [0, 17, 59])
    for st in states:
        ref = short_run.state(st.k)
        np.testing.assert_array_equal(st.position, ref.position)
        np.testing.assert_array_equal(st.covariance, ref.covariance)
        assert st.heading == ref.heading and st.algorithm_seed == ref.algorithm_seed
        Xc = control_grid(SC, 5)
        np.testing.assert_array_equal(
            st.problem("mmd").evaluate(Xc, return_values_of=["F"]),
            ref.problem("mmd").evaluate(Xc, return_values_of=["F"]),
        )
        # the grid planner's choice at step k is reproduced from the rebuilt state
        plan = GridPlanner("separation", n=21).plan(st)
        np.testing.assert_allclose(plan.control, short_run.controls[st.k])
    with pytest.raises(ValueError, match="steps"):
        states_from_run(short_run, [60])


def test_local_optima_rate_counts_against_the_grid(short_run):
    ks = [1, 2, 30]
    res = local_optima_rate(
        states_from_run(short_run, ks),
        "separation",
        n_grid=101,
        previous_controls=short_run.controls[np.array(ks) - 1],
    )
    assert res["n_states"] == 3 and 0 <= res["worse"] <= 3
    assert res["rate"] == res["worse"] / 3
    # a solve is never better than the reference by more than the grid's resolution
    assert np.all(res["gaps"] >= -1e-2)


def test_local_optima_rate_checks_previous_controls(short_run):
    ks = [1, 2]
    sts = states_from_run(short_run, ks)
    good = short_run.controls[np.array(ks) - 1]
    with pytest.raises(ValueError, match=r"previous_controls: expected shape \(2, 2\)"):
        local_optima_rate(sts, "separation", n_grid=11, previous_controls=good[:1])
    with pytest.raises(ValueError, match=r"previous_controls: expected shape \(2, 2\)"):
        local_optima_rate(sts, "separation", n_grid=11, previous_controls=good.ravel())
    bad = good.copy()
    bad[1, 1] = 10 * sts[1].scenario.xu[1]
    with pytest.raises(ValueError, match=r"previous_controls\[1\]: .* outside the state's bounds"):
        local_optima_rate(sts, "separation", n_grid=11, previous_controls=bad)
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match="previous_controls: entries must be finite"):
        local_optima_rate(sts, "separation", n_grid=11, previous_controls=bad)
    with pytest.raises(ValueError, match="previous_controls: expected an"):
        local_optima_rate(sts, "separation", n_grid=11, previous_controls=[["a", "b"], [1, 2]])


def test_fisher_model_needs_the_problems_covariance():
    # a problem built for another objective has no P: a ValueError naming it, not numpy's
    # "0-dimensional array given" from slogdet(None) (found by mypy: covariance is Optional)
    sc = Scenario()
    problem = StepProblem(sc, (0.0, 0.0), 0.0, (300.0, 300.0), objective="separation")
    with pytest.raises(ValueError, match="covariance"):
        StepModel(sc, "fisher").params(problem)


def test_warm_start_must_be_a_bool():
    with pytest.raises(TypeError, match="warm_start: must be True or False, got 'yes'"):
        GradientPlanner(warm_start="yes")


def test_a_casadi_without_its_ipopt_plugin_is_a_clear_import_error(short_run, monkeypatch):
    # casadi 3.6.0's wheel cannot load IPOPT on a machine without libgfortran (found by a
    # fresh-install review): a RuntimeError from deep inside nlpsol, now an ImportError saying
    # which casadi works; any other nlpsol error is left as it is
    import casadi

    st = states_from_run(short_run, [0])[0]

    def no_plugin(*args, **kwargs):
        raise RuntimeError(".../casadi/core/plugin_interface.hpp:292: Plugin 'ipopt' is not found.")

    monkeypatch.setattr(casadi, "nlpsol", no_plugin)
    with pytest.raises(ImportError, match=r"cannot load its IPOPT plugin.*casadi>=3\.7"):
        GradientPlanner("separation").plan(st)

    def other(*args, **kwargs):
        raise RuntimeError("something else")

    monkeypatch.setattr(casadi, "nlpsol", other)
    with pytest.raises(RuntimeError, match="something else"):
        GradientPlanner("separation").plan(st)


def test_pick_settles_near_ties_by_the_control_not_by_rounding():
    from uavobs.gradient import TIE_RTOL, _pick

    X = np.array([[40.0, 0.00348], [40.0, -0.00348], [30.0, 0.2]])
    # a mirror pair: whichever is lower by rounding, the right turn (negative) is picked
    for J in ([0.25, 0.25 + 4.4e-16, 0.9], [0.25 + 4.4e-16, 0.25, 0.9]):
        assert _pick(X, np.array(J)) == 1
    # outside the tolerance the better value wins; the second value settles ties of the first
    assert _pick(X, np.array([0.25, 0.25 + 10 * TIE_RTOL, 0.9])) == 0
    assert _pick(X, np.array([0.0, 0.0, 0.0]), np.array([3.0, 2.0, 1.0])) == 2
    assert _pick(X[[2, 0]], np.zeros(2)) == 1  # then the least |turn rate|
    # the mirror pair of MOO3's step 0, whose |turn rates| differ by rounding (2.5e-17 one way
    # for the paper's start, 1.2e-16 the other way for a start 1e-12 m off): the right turn
    for pair in (
        [[39.99999906052548, -3.4481730309534387e-03], [39.99999906052548, 3.4481730309534639e-03]],
        [[39.99999906052548, -3.4481730309534812e-03], [39.99999906052548, 3.4481730309533576e-03]],
    ):
        assert _pick(np.array(pair), np.zeros(2)) == 0
    with pytest.raises(ValueError, match="no candidate controls"):
        _pick(np.empty((0, 2)), np.empty(0))


def test_moo2_loop_does_not_flip_with_a_nanometre_start(tmp_path):
    # MOO2's step problem is mirror-symmetric about the line to the estimate: two copies reach
    # a left and a right optimum equal to rounding, and argmin picked by the last bits. A
    # start moved by +-1 nm (a review's case) gave localization ITAE 1.295 and 2.222 (x1e3)
    # against 1.525; the tie rule makes the two mirror starts fly the same loop
    for model in ("moo2", "moo3"):
        runs = [
            simulate(
                SC.replace(uav_start=(20.0, 20.0 + d)), GradientPlanner(model), seed=0, steps=60
            )
            for d in (0.0, 1e-9, -1e-9, -1e-12)
        ]
        for other in runs[1:]:
            np.testing.assert_allclose(runs[0].controls, other.controls, atol=1e-6)


def test_payoff_skips_the_iterates_of_a_failed_call(short_run):
    # a call stopped by max_iter returned its last iterate as the "minimiser" of f1 (f1* 0.81
    # instead of 1.6e-15); a failed call's copies now go to the grid, as documented
    st = states_from_run(short_run, [20])[0]
    problem = st.problem("separation")
    planner = GradientPlanner("moo2", method="epsilon", max_iter=4)
    log = planner._new_log()
    _, Fp, _ = planner.payoff(problem, log)
    assert log["solver_failures"] == 2 and log["fallback"] == "grid"
    grid = GradientPlanner("moo2", fallback_grid=21)._grid(problem)[1]
    assert Fp[0, 0] == grid[:, 0].min()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"starts": "ab"}, r"starts: must be an integer in \[0, 64\] or a sequence"),
        ({"starts": [0.1, "x"]}, r"starts: must be an integer in \[0, 64\] or a sequence"),
        ({"max_gap": "a"}, r"max_gap: must be a number > 0 \(inf: no bisection\), got 'a'"),
        ({"max_gap": 0.0}, r"max_gap: must be a number > 0 \(inf: no bisection\), got 0.0"),
        ({"tol": -1.0}, r"tol: must be a finite number > 0, got -1.0"),
        ({"tol": 0.0}, r"tol: must be a finite number > 0, got 0.0"),
        ({"max_iter": True}, r"max_iter: must be an integer >= 1, got True"),
        ({"n_refine": True}, r"n_refine: must be an integer >= 0, got True"),
        ({"ipopt_options": [1]}, r"ipopt_options: must be a dict"),
        ({"ipopt_options": {"bogus_option": 1}}, r"ipopt_options: .*No such IPOPT option: bogus"),
        ({"ipopt_options": {"mu_init": -1.0}}, r'ipopt_options: .*"-1" is not a valid setting'),
        # found by review: these said ".../casadi/core/function_internal.cpp:164: Error
        # calling IpoptInterface::finalize" (CasADi's internals, no option, no reason), a
        # TypeError "argument of type 'int' is not iterable", or were taken (error_on_fail,
        # after which a failed call raised a CasADi RuntimeError out of plan())
        ({"ipopt_options": {"tol": "x"}}, r"ipopt_options: CasADi/IPOPT refused tol='x': type mis"),
        (
            {"ipopt_options": {"jit": "maybe"}},
            r"ipopt_options: CasADi/IPOPT refused jit='maybe': Illegal type for jit: OT_STRING",
        ),
        (
            {"ipopt_options": {"mu_init": 0.1, "bogus_option": 1}},
            r"ipopt_options: CasADi/IPOPT refused bogus_option=1: No such IPOPT option",
        ),
        ({"ipopt_options": {1: 2}}, r"ipopt_options: option names must be strings, got 1"),
        ({"ipopt_options": {"error_on_fail": True}}, r"ipopt_options: error_on_fail is the plan"),
        ({"weights": "ab"}, r"weights: expected two non-negative numbers, got 'ab'"),
        ({"solver": "newton"}, r"solver: must be one of ipopt, sqp, got 'newton'"),
        (
            {"solver": "sqp", "sqp_hessian": "bfgs"},
            r"sqp_hessian: must be one of exact, limited-memory \(or None: by objective\), "
            r"got 'bfgs'",
        ),
        ({"sqp_hessian": "exact"}, r"sqp_hessian: only with solver='sqp', got solver='ipopt'"),
    ],
)
def test_gradient_planner_checks_its_settings_up_front(kwargs, message, capfd):
    # each used to be a TypeError, a CasADi RuntimeError at the first plan, or (max_iter=True)
    # a planner whose every solve failed
    with pytest.raises(ValueError, match=message):
        GradientPlanner("moo2", **kwargs)
    assert capfd.readouterr().out == ""  # IPOPT's own explanation is in the error, not printed


def test_analysis_helpers_check_their_arguments(short_run):
    st = states_from_run(short_run, [1])
    for call, message in [
        (lambda: states_from_run(short_run, [1.7]), r"steps: each step must be an integer"),
        (lambda: states_from_run(short_run, "12"), r"steps: must be a sequence of integer steps"),
        # found by review: a TypeError, "'int' object is not iterable"
        (lambda: states_from_run(short_run, 5), r"steps: must be a sequence of integer steps"),
        (lambda: front_quality(st, n_grid=0), r"n_grid: must be an integer >= 2, got 0"),
        (lambda: front_quality(st, n_grid=2.5), r"n_grid: must be an integer >= 2, got 2.5"),
        (lambda: local_optima_rate(st, gap=float("nan")), r"gap: must be a finite number >= 0"),
    ]:
        with pytest.raises(ValueError, match=message):
            call()


def test_the_option_probe_keeps_ipopts_reason_whatever_stdout_is(capsys, monkeypatch):
    # CasADi prints IPOPT's explanation through sys.stdout: with a replaced sys.stdout (pytest's
    # capsys, a notebook, a log file) an fd-level capture missed it and it leaked out; and
    # threads probing at once left fd 1 on a deleted temporary file (found by review)
    import io
    import threading

    with pytest.raises(ValueError, match=r'"-1" is not a valid setting for Option: mu_init'):
        GradientPlanner("moo2", ipopt_options={"mu_init": -1.0})
    assert capsys.readouterr().out == ""
    monkeypatch.setattr(sys, "stdout", None)  # pythonw, or a closed stdout
    GradientPlanner("moo2", ipopt_options={"mu_init": 0.1})
    assert sys.stdout is None
    monkeypatch.undo()
    log = io.StringIO()
    monkeypatch.setattr(sys, "stdout", log)
    errors = []

    def probe():
        for _ in range(10):
            try:
                GradientPlanner("moo2", ipopt_options={"mu_init": -1.0})
            except ValueError as exc:
                errors.append("is not a valid setting" in str(exc))

    threads = [threading.Thread(target=probe) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sys.stdout is log and log.getvalue() == "" and errors == [True] * 40


def test_max_gap_may_be_infinite():
    assert GradientPlanner("moo2", method="epsilon", max_gap=math.inf).max_gap == math.inf


def test_successful_solves_pass_the_numpy_barrier_check_where_it_binds(short_run):
    # G_MARGIN: IPOPT meets g >= lbg only to bound_relax_factor (1e-8), so with lbg = 0 a
    # solve that succeeds with the barrier active returns g ~ -1e-8, which the numpy check
    # g >= 0 calls infeasible (measured: 151 such copies over these states with lbg = 0)
    planner = GradientPlanner("moo2", method="epsilon")
    model = planner.model(SC)
    X0 = np.column_stack([np.linspace(*SC.speed_bounds, 9), np.linspace(*SC.turn_rate_bounds, 9)])
    n_active = 0
    for st in states_from_run(short_run, [6, 9, 12]):
        problem = st.problem("separation")
        params = model.params(problem)
        for a in ([1.0, 0.0, 0.0], [0.5, 0.5, 0.0]):
            res = planner.solve(model, params, X0, np.tile(a, (len(X0), 1)))
            assert res.success, res.status
            _, g = _numpy_FG(problem, res.X)
            active = np.abs(res.lam_g[:, 0]) > 1e-6
            n_active += int(active.sum())
            assert np.all(g >= 0.0), g.min()
    assert n_active >= 9  # the barrier binds in these states, so the check means something


def test_start_turn_rates_outside_the_bounds_are_refused():
    # found by review: they were clipped without a word (5.0, meant as degrees, became the
    # +20 deg/s bound), while local_optima_rate refuses such starts
    assert GradientPlanner(starts=[0.1, -0.2]).spread_starts(SC)[:, 1].tolist() == [0.1, -0.2]
    with pytest.raises(ValueError, match=r"starts: turn rate 5.0 rad/s is outside .* \[-0.349"):
        GradientPlanner(starts=[0.1, 5.0]).spread_starts(SC)


def test_analysis_helpers_refuse_a_second_step_model(short_run):
    # found by review: epsilon_front ignored ``objective`` beside a planner and, given a
    # StepProblem, solved the planner's model (MOO2 by default) while scoring the problem's
    st = states_from_run(short_run, [20])[0]
    p1 = st.problem("mmd")
    with pytest.raises(ValueError, match=r"objective: the planner's is 'separation' but the "):
        epsilon_front(p1, planner=GradientPlanner("moo2", method="epsilon"))
    with pytest.raises(ValueError, match=r"objective: objective is 'separation' but the Step"):
        epsilon_front(p1, "moo2")
    with pytest.raises(ValueError, match=r"objective: objective is 'mmd' but the planner's"):
        local_optima_rate([st], "moo1", n_grid=11, planner=GradientPlanner("moo2"))
    with pytest.raises(ValueError, match=r"weights: \(0.3, 0.7\) differ from the planner's"):
        local_optima_rate([st], n_grid=11, weights=(0.3, 0.7), planner=GradientPlanner("moo2"))
    with pytest.raises(ValueError, match=r"objective: objective is 'fisher' but the planner's"):
        front_quality([st], "moo3", n_grid=11, planner=GradientPlanner("moo2", method="epsilon"))
    # one source is enough: the StepProblem's model is the front's
    p2 = st.problem("separation")
    X, F = epsilon_front(p2)
    np.testing.assert_array_equal(F, _numpy_FG(p2, X)[0])
    Xa, Fa = epsilon_front(p2, planner=GradientPlanner("moo2", method="epsilon"))
    np.testing.assert_array_equal(Fa, F)


def test_integer_options_take_numpy_integers():
    # found by review: GridPlanner(n=np.int64(21)) and GradientPlanner's integer options
    # refused numpy integers, unlike uavobs._checks.check_int; stored as int (JSON record)
    g = GridPlanner(n=np.int64(21))
    G = GradientPlanner(n_epsilon=np.int32(5), max_iter=np.int64(50), n_refine=np.int64(2))
    assert type(g.n) is int and type(G.n_epsilon) is int and type(G.max_iter) is int
    with pytest.raises(ValueError, match="n: grid points per axis must be an integer"):
        GridPlanner(n=np.True_)


_SHARED_IN_THREADS = """
import threading
from uavobs import Scenario, simulate
from uavobs.gradient import GradientPlanner
from uavobs.planners import GridPlanner
sc = Scenario.paper()
run = simulate(sc, GridPlanner("moo2", n=11), seed=0, steps=6)
states = [run.state(k) for k in range(1, 6)]
gp = GradientPlanner("separation", warm_start=False)
errors = []
def work():
    try:
        for _ in range(6):
            for s in states:
                gp.plan(s)
    except Exception as exc:
        errors.append(exc)
ts = [threading.Thread(target=work) for _ in range(2)]
[t.start() for t in ts]
[t.join() for t in ts]
assert not errors, errors
assert gp.stats["steps"] == 60, gp.stats
print("ok")
"""


def test_one_planner_shared_by_two_threads_takes_turns():
    # both threads called one CasADi solver at once: the heap was corrupted (exit 139 or
    # 134, "malloc(): unsorted double linked list corrupted") in every run; in a
    # subprocess, so that a crash fails this test, not the whole session
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", _SHARED_IN_THREADS], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", (out.returncode, out.stderr[-2000:])


def test_a_copy_of_a_planner_has_its_own_warm_starts_and_stats():
    import copy

    from uavobs.planners import GridPlanner

    sc = Scenario.paper()
    run = simulate(sc, GridPlanner("moo2", n=11), seed=0, steps=12)
    gp, twin = GradientPlanner("separation"), GradientPlanner("separation")
    for k in range(3):
        gp.plan(run.state(k))
        twin.plan(run.state(k))
    for c in (copy.copy(gp), copy.deepcopy(gp)):
        assert c._model is None and c._warm.keys() == gp._warm.keys() and c._warm is not gp._warm
        c.plan(run.state(10))  # a copy's step moves neither gp's warm starts nor its stats
    assert gp.stats == twin.stats and gp.stats["steps"] == 3
    a, b = gp.plan(run.state(3)), twin.plan(run.state(3))
    np.testing.assert_array_equal(a.control, b.control)


@pytest.mark.parametrize(
    "objective, steps", [("separation", [0, 1, 10, 30, 59]), ("fisher", [0, 30, 59])]
)
def test_sqp_solver_reaches_the_grids_optimum_and_retries_with_ipopt(
    short_run, objective, steps, capfd
):
    # solver="sqp": SQP first, IPOPT again where it does not succeed
    planner = GradientPlanner(objective, solver="sqp")
    assert planner.describe()["solver"] == "sqp"
    retries = 0
    for st in states_from_run(short_run, steps):
        plan = planner.plan(st)
        u = plan.control
        problem = st.problem(objective)
        F, g = _numpy_FG(problem, u[None, :])
        assert g[0] >= 0.0 and plan.feasible and plan.info["solver_failures"] == 0
        ideal, span = planner.normalisation(plan.info["payoff_F"])
        Fg, gg = _numpy_FG(problem, control_grid(SC, 41))
        J_grid = planner.weighted_value(Fg[gg >= 0], ideal, span).min()
        J = planner.weighted_value(F, ideal, span)[0]
        assert J <= J_grid + 1e-6 * max(1.0, abs(J_grid))
        retries += plan.info["sqp_retries"]
        assert plan.info["sqp_retries"] in (0, 1)  # one call per weighted step, retried once
        # SQP's own status; the one in statuses is of the result used (SQP's, or IPOPT's)
        (sqp_status,) = plan.info["sqp_statuses"]
        assert (sqp_status == "Solve_Succeeded") == (plan.info["sqp_retries"] == 0)
        if sqp_status == "Solve_Succeeded":
            assert plan.info["statuses"] == ["Solve_Succeeded"]
    assert planner.stats["sqp_retries"] == retries
    assert planner.stats["solves"] == len(steps)
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # SQP and qrqp print nothing
    # found by review: a planner that retried every call (SQP's answer never used) passed all
    # of the above; SQP's own answer is the one used on most steps (MOO2 4 of 5; MOO3, with
    # L-BFGS, 3 of 3, where with the exact Hessian it was retried on most steps)
    assert retries < len(steps) / 2, retries


def test_a_failed_sqp_call_is_solved_again_by_ipopt(short_run):
    st = states_from_run(short_run, [30])[0]
    ref = GradientPlanner("moo2", warm_start=False).plan(st)
    planner = GradientPlanner("moo2", warm_start=False, solver="sqp")
    planner.model(SC).sqp_options["max_iter"] = 1  # SQP stops after one iteration: a failure
    plan = planner.plan(st)
    assert plan.info["sqp_retries"] == 1 and plan.info["solver_failures"] == 0
    assert plan.info["statuses"] == ["Solve_Succeeded"]  # IPOPT's, after SQP's failure
    assert plan.info["iterations"][0] == ref.info["iterations"][0] + 1  # SQP's 1 added
    # and its evaluations (n_evals: both calls'; the new n_evals test's step is not retried)
    n = len(planner.spread_starts(SC))
    sqp_fg = planner.model(SC).solver(n, True, "sqpmethod").stats()["n_call_nlp_fg"]
    assert plan.n_evals == ref.n_evals + sqp_fg and sqp_fg > 0
    np.testing.assert_array_equal(plan.control, ref.control)  # IPOPT's from the same starts
    # both fail (max_iter=1 for IPOPT too): a counted failure, recovered as IPOPT's is
    both = GradientPlanner("moo2", warm_start=False, solver="sqp", max_iter=1).plan(st)
    assert both.info["sqp_retries"] == 1 and both.info["solver_failures"] == 1
    assert both.info["statuses"] == ["Maximum_Iterations_Exceeded"] and both.feasible


def test_the_sqp_planner_pickles_and_an_older_pickle_means_ipopt(short_run):
    st = states_from_run(short_run, [10])[0]
    planner = GradientPlanner("moo2", warm_start=False, solver="sqp")
    u = planner.plan(st).control
    clone = pickle.loads(pickle.dumps(planner))
    assert clone.solver == "sqp" and clone.stats == planner.stats
    np.testing.assert_array_equal(clone.plan(st).control, u)
    # a planner pickled before `solver` existed: no solver attribute, no sqp_retries stat
    old = GradientPlanner("moo2", warm_start=False)
    state = old.__getstate__()
    del state["solver"]
    del state["sqp_hessian"]
    del state["stats"]["sqp_retries"]
    revived = GradientPlanner.__new__(GradientPlanner)
    revived.__setstate__(state)
    assert revived.solver == "ipopt" and revived.describe()["solver"] == "ipopt"
    assert revived.sqp_hessian is None and repr(revived) == repr(old)
    revived.plan(st)
    assert revived.stats["sqp_retries"] == 0 and revived.stats["steps"] == 1


def test_sqp_takes_ipopts_limits_and_hessian_as_ipopt_gets_them(short_run):
    # found by review: SQP took the planner's max_iter and tol even where ipopt_options gave
    # IPOPT others, and L-BFGS only when ipopt_options spelled it without "ipopt."
    def sqp_options(**kwargs):
        return GradientPlanner(solver="sqp", **kwargs).model(SC).sqp_options

    assert sqp_options() == {"max_iter": 100, "tol_pr": 1e-8, "tol_du": 1e-8}
    assert sqp_options(max_iter=7, tol=1e-6) == {"max_iter": 7, "tol_pr": 1e-6, "tol_du": 1e-6}
    assert sqp_options(ipopt_options={"max_iter": 300, "tol": 1e-7}) == {
        "max_iter": 300,
        "tol_pr": 1e-7,
        "tol_du": 1e-7,
    }
    lbfgs = {"max_iter": 100, "tol_pr": 1e-8, "tol_du": 1e-8}
    lbfgs["hessian_approximation"] = "limited-memory"
    for key in ("hessian_approximation", "ipopt.hessian_approximation"):
        assert sqp_options(ipopt_options={key: "limited-memory"}) == lbfgs
    assert GradientPlanner("mmd", solver="sqp").model(SC).sqp_options == lbfgs
    # the run record says which Hessian SQP takes (and nothing of SQP for IPOPT alone)
    hessians = {
        (objective, solver): GradientPlanner(objective, solver=solver).describe().get("sqp_hessian")
        for objective in ("separation", "fisher", "mmd")
        for solver in SOLVERS
    }
    assert hessians == {
        ("separation", "ipopt"): None,
        ("fisher", "ipopt"): None,
        ("mmd", "ipopt"): None,
        ("separation", "sqp"): "exact",
        ("fisher", "sqp"): "limited-memory",
        ("mmd", "sqp"): "limited-memory",
    }
    # sqp_hessian: the user's choice over the rule (e.g. the exact Hessian on MOO3), recorded
    for objective in ("separation", "fisher", "mmd"):
        for hessian in ("exact", "limited-memory"):
            gp = GradientPlanner(objective, solver="sqp", sqp_hessian=hessian)
            assert gp.model(SC).sqp_options["hessian_approximation"] == hessian
            assert gp.describe()["sqp_hessian"] == hessian
            assert f"sqp_hessian={hessian!r}" in repr(gp)
    assert "sqp_hessian" not in repr(GradientPlanner(solver="sqp"))
    # measured on this run's first 60 steps (no warm start): the exact Hessian fails on 46, SQP's
    # default L-BFGS on 8; at step 10 the first only
    st = states_from_run(short_run, [10])[0]
    exact = GradientPlanner("fisher", solver="sqp", sqp_hessian="exact", warm_start=False)
    assert exact.plan(st).info["sqp_statuses"] != ["Solve_Succeeded"]
    assert GradientPlanner("fisher", solver="sqp", warm_start=False).plan(st).info[
        "sqp_statuses"
    ] == ["Solve_Succeeded"]
    # MOO3: IPOPT's exact Hessian, SQP's L-BFGS (with the exact one SQP stalls on MOO3)
    for ipopt_options in (None, {"hessian_approximation": "exact"}):
        moo3 = GradientPlanner("fisher", solver="sqp", ipopt_options=ipopt_options).model(SC)
        assert moo3.sqp_options == lbfgs
        assert moo3.ipopt_options.get("hessian_approximation", "exact") == "exact"
    exact = {"ipopt.hessian_approximation": "exact"}
    assert (
        "hessian_approximation"
        not in GradientPlanner("mmd", solver="sqp", ipopt_options=exact).model(SC).sqp_options
    )
    # the StepModel's positional parameters before sqp_options keep their meaning
    model = StepModel(SC, "separation", None, 1e6, 50.0, 1e-16, 40)
    assert (model.j_cap, model.series_tol, model.p_max, model.sqp_options) == (50.0, 1e-16, 40, {})


@pytest.mark.parametrize("solver, key", [("ipopt", "n_call_nlp_f"), ("sqp", "n_call_nlp_fg")])
def test_plan_n_evals_counts_the_solver_calls_objective_values(short_run, solver, key):
    # one weighted step (grid normalisation): one NLP call, whose solver keeps its stats
    st = states_from_run(short_run, [30])[0]
    planner = GradientPlanner("moo2", warm_start=False, solver=solver)
    plan = planner.plan(st)
    model, n = planner.model(SC), len(planner.spread_starts(SC))
    expected = model.solver(n, True, "sqpmethod" if solver == "sqp" else "ipopt").stats()[key]
    # not retried here (a retry's sum of both counts: test_a_failed_sqp_call_...)
    assert plan.info["sqp_retries"] == 0
    assert plan.n_evals == expected > 0
    assert len(plan.info["statuses"]) == 1  # one call, so the stats above are its own


# ------------------------------------------------------------------ found by review (round 2)
def _weighted_gap(planner, plan, problem, n=201):
    """The plan's weighted value minus the best of an n x n grid's feasible points, in the
    plan's own payoff normalisation."""
    ideal, span = planner.normalisation(plan.info["payoff_F"])
    Fg, gg = _numpy_FG(problem, control_grid(SC, n))
    J_grid = planner.weighted_value(Fg[gg >= 0], ideal, span).min()
    return planner.weighted_value(plan.objectives, ideal, span)[0] - J_grid


@pytest.mark.parametrize("objective, step", [("separation", 0), ("fisher", 26)])
def test_an_sqp_success_at_no_kkt_point_is_solved_again_by_ipopt(short_run, objective, step):
    # qrqp (error_on_fail off) handed SQP multipliers on bounds that were not active, and SQP
    # said "Solve_Succeeded" on a slope: MOO2's step 0 came out 1.9e-5 worse in the weighted
    # value than the grid's best (the "2e-5" of the docstring), MOO3's step 26 0.10 worse
    st = states_from_run(short_run, [step])[0]
    problem = st.problem(objective)
    planner = GradientPlanner(objective, solver="sqp", warm_start=False)
    plan = planner.plan(st)
    assert _weighted_gap(planner, plan, problem) <= 1e-8
    ipopt = GradientPlanner(objective, warm_start=False).plan(st)
    np.testing.assert_allclose(plan.control, ipopt.control, rtol=0, atol=1e-9)
    assert plan.info["sqp_statuses"] == ["Not_Complementary"]  # gradient.NOT_COMPLEMENTARY
    assert plan.info["sqp_retries"] == 1 and plan.info["statuses"] == ["Solve_Succeeded"]


def test_complementarity_of_an_nlp_answer():
    from uavobs.gradient import _complementarity

    args = {"lbx": [0.0, 0.0], "ubx": [1.0, np.inf], "lbg": [0.0], "ubg": [np.inf]}
    kkt = {"x": [1.0, 0.5], "lam_x": [2.0, 0.0], "g": [0.0], "lam_g": [-3.0]}
    assert _complementarity(kkt, args) == 0.0  # upper bound of x0 and g's lower bound active
    # a multiplier on x1's upper bound, which is infinite (distance 1), and on g's lower bound
    # 0.25 away
    assert _complementarity({**kkt, "lam_x": [2.0, 0.5]}, args) == 0.5
    assert _complementarity({**kkt, "g": [0.25]}, args) == 0.75
    assert _complementarity({**kkt, "x": [np.nan, 0.5]}, args) == math.inf


def test_analysis_helpers_leave_a_planners_warm_starts_as_they_were(short_run):
    # epsilon_front and front_quality set the planner's warm starts to {} and then to their
    # own problem's payoff solutions: the planner's next step started elsewhere
    sts = states_from_run(short_run, [10, 11, 12])
    planner = GradientPlanner("moo2")
    planner.plan(sts[0])
    before = {k: tuple(a.copy() for a in v) for k, v in planner._warm.items()}
    assert set(before) == {"weighted"}
    epsilon_front(sts[2], planner=planner)
    front_quality([sts[2]], planner=planner, n_grid=21, refine=0)
    assert set(planner._warm) == set(before)
    for key, arrays in before.items():
        for a, b in zip(planner._warm[key], arrays, strict=True):
            np.testing.assert_array_equal(a, b)
    alone = GradientPlanner("moo2")
    alone.plan(sts[0])
    np.testing.assert_array_equal(planner.plan(sts[1]).control, alone.plan(sts[1]).control)


def test_analysis_helpers_refuse_settings_beside_a_planner(short_run):
    # they were silently ignored for the planner's (n_epsilon=3 gave the planner's 20-point
    # sweep)
    st = states_from_run(short_run, [5])[0]
    planner = GradientPlanner("moo2", method="epsilon")
    with pytest.raises(ValueError, match=r"planner: given with settings n_epsilon, n_refine"):
        epsilon_front(st, planner=planner, n_epsilon=3, n_refine=0)
    with pytest.raises(ValueError, match=r"planner: given with settings n_epsilon"):
        front_quality([st], planner=planner, n_grid=21, refine=0, n_epsilon=3)
    X, F = epsilon_front(st, n_epsilon=3, n_refine=0)  # without a planner they are its own
    assert 1 <= len(F) <= 4


def test_front_quality_checks_its_algorithms_before_any_work(short_run, monkeypatch):
    # a string was read letter by letter ("got 'n'"), and a bad name was found only after
    # the first state's epsilon front and 401 x 401 reference grid
    st = states_from_run(short_run, [5])

    def no_work(*args, **kwargs):
        raise AssertionError("the epsilon front was started before the names were checked")

    monkeypatch.setattr(GradientPlanner, "epsilon_points", no_work)
    with pytest.raises(ValueError, match=r"algorithms: a sequence of registry names, e\.g\. \["):
        front_quality(st, algorithms="ncmowoa")
    with pytest.raises(ValueError, match=r"algorithms: algorithm: must be one of ncmowoa"):
        front_quality(st, algorithms=["ncmowoa", "ncmowao"])


@pytest.mark.parametrize("starts", [0, ()])
def test_local_optima_rate_needs_a_multi_start(short_run, starts):
    # with no spread start the multi-start reference solve had no copy and J_ref was the
    # grid's alone (gaps of -0.98 against a 21-point grid, none counted worse)
    st = states_from_run(short_run, [5])
    with pytest.raises(ValueError, match=re.escape(f"planner: its starts={starts!r} give the")):
        local_optima_rate(st, n_grid=21, planner=GradientPlanner("moo2", starts=starts))


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"j_cap": -1.0}, ValueError, r"j_cap: must be a finite number > 0, got -1.0"),
        ({"j_cap": math.nan}, ValueError, r"j_cap: must be a finite number > 0, got nan"),
        ({"series_tol": 0.0}, ValueError, r"series_tol: must be a finite number > 0, got 0.0"),
        ({"p_max": 0}, ValueError, r"p_max: must be an integer >= 1, got 0"),
        ({"scenario": None}, TypeError, r"scenario: expected a Scenario, got NoneType"),
    ],
)
def test_step_model_checks_its_settings(kwargs, error, message):
    # j_cap=-1 switched MOO1's cap off and NaN made it NaN (both taken), p_max=0 was an
    # IndexError, a scenario of None an AttributeError
    kwargs = {"scenario": SC, "objective": "mmd", **kwargs}
    with pytest.raises(error, match=message):
        StepModel(**kwargs)


def test_step_model_solver_needs_a_copy():
    model = StepModel(SC, "separation")
    for n in (0, -1):  # an empty NLP, and a CasADi assertion about sparsity dimensions
        with pytest.raises(ValueError, match=rf"n: must be an integer >= 1, got {n}"):
            model.solver(n)


# ------------------------------------------------------------------ found by review (round 3)
@pytest.mark.parametrize(
    "options, message",
    [
        ({"max_iter": True}, r"ipopt_options: max_iter must be an integer >= 1 \(as max_iter\)"),
        ({"max_iter": 2.5}, r"ipopt_options: max_iter must be an integer >= 1 \(as max_iter\)"),
        ({"ipopt.max_iter": 0}, r"ipopt_options: ipopt.max_iter must be an integer >= 1"),
        ({"tol": math.nan}, r"ipopt_options: tol must be a finite number > 0 \(as tol\), got nan"),
        ({"ipopt.tol": math.inf}, r"ipopt_options: ipopt.tol must be a finite number > 0"),
    ],
)
def test_ipopt_options_max_iter_and_tol_obey_the_planners_rules(options, message):
    # they replace the planner's max_iter and tol (SQP's too), which refuse these; through
    # ipopt_options IPOPT took them without a word (True as 1, 2.5 as 2) and every solve of
    # every step failed ("Maximum_Iterations_Exceeded", "Search_Direction_Becomes_Too_Small")
    with pytest.raises(ValueError, match=message):
        GradientPlanner("moo2", ipopt_options=options)
    gp = GradientPlanner("moo2", ipopt_options={"max_iter": np.int64(50), "ipopt.tol": 1e-7})
    assert gp._solver_options()[1] == {"max_iter": 50, "tol_pr": 1e-7, "tol_du": 1e-7}


@pytest.mark.parametrize(
    "objective, kwargs, message",
    [
        ("separation", {"separation_cap": 1e6}, r"problem: its separation_cap=1e\+06 differs"),
        ("mmd", {"j_cap": 1.0}, r"problem: its j_cap=1 differs from the model's \(j_cap=1e\+06\)"),
    ],
)
def test_a_problem_with_other_caps_is_refused_by_the_model(short_run, objective, kwargs, message):
    # the CasADi graph has the model's caps: a StepProblem built with others was solved on
    # the model's and scored on its own (MOO2 step 1 with separation_cap=1e6: f2 apart by
    # 1e6x at the f1 minimiser), e.g. by epsilon_front
    st = states_from_run(short_run, [1])[0]
    problem = st.problem(objective, **kwargs)
    with pytest.raises(ValueError, match=message):
        StepModel(SC, objective).params(problem)
    if objective == "separation":
        with pytest.raises(ValueError, match=message):
            epsilon_front(problem, n_epsilon=3, n_refine=0)
    StepModel(SC, objective).params(st.problem(objective))  # the defaults agree


def test_analysis_helpers_check_their_states_before_any_work(short_run, monkeypatch):
    # a StepProblem (which epsilon_front takes), a single state or None was an AttributeError
    # ("'StepProblem' object has no attribute 'problem'") or "'StepState' object is not
    # iterable", naming no argument; in front_quality a bad later entry came after the
    # earlier states' fronts and reference grids
    st = states_from_run(short_run, [5])[0]

    def no_work(*args, **kwargs):
        raise AssertionError("work was started before the states were checked")

    monkeypatch.setattr(GradientPlanner, "epsilon_points", no_work)
    monkeypatch.setattr(GradientPlanner, "weighted_solve", no_work)
    for helper in (front_quality, local_optima_rate):
        with pytest.raises(TypeError, match=r"states: expected a sequence of StepState .*StepSt"):
            helper(st, n_grid=11)
        with pytest.raises(TypeError, match=r"states: expected a sequence of StepState"):
            helper(None, n_grid=11)
        with pytest.raises(TypeError, match=r"states\[1\]: expected a StepState, got StepProblem"):
            helper([st, st.problem("separation")], n_grid=11)


@pytest.mark.parametrize("starts", [0, (), np.array([])])
def test_no_start_at_all_is_refused_whatever_its_form(starts):
    # starts=0 without a warm start was refused, starts=() taken: each step then started
    # from the middle of the box, a start nobody asked for
    with pytest.raises(ValueError, match=r"starts: need at least one start \(starts >= 1, a non"):
        GradientPlanner("moo2", starts=starts, warm_start=False)
    assert GradientPlanner("moo2", starts=starts).spread_starts(SC).shape == (0, 2)


def test_one_copy_that_cannot_reach_the_feasible_set_does_not_sink_the_others():
    # all copies go into one IPOPT call; a start from which IPOPT's restoration cannot reach
    # the barrier's feasible set ended the whole call in "Infeasible_Problem_Detected", the
    # other copies unconverged, and the step fell back to the 21 x 21 grid (1.6e-4 worse
    # than a 201 x 201 grid's best here; more starts made it worse, 3 of 60 random MOO2 steps
    # with starts=4, and the MOO2 epsilon loop of benchmarks/results/gradient.txt had 11)
    from uavobs.planners import StepState

    st = StepState(
        SC,
        1,
        np.array([-86.5, 264.2]),
        3.02,
        np.array([300.0, 300.0, 0.0]),
        np.diag([100.0, 100.0, 0.01]),
        np.random.SeedSequence(12),
        0,
    )
    problem = st.problem("separation")
    planner = GradientPlanner("separation", starts=4, warm_start=False)
    plan = planner.plan(st)
    assert plan.info["statuses"] == ["Solve_Succeeded"] and plan.info["fallback"] is None
    assert _weighted_gap(planner, plan, problem) <= 1e-8
    assert _numpy_FG(problem, plan.control[None, :])[1][0] >= 0.0
    # the copy-by-copy calls' cost is the step's too
    assert plan.info["iterations"][0] > 100 and plan.n_evals > 100
    # the MOO2 epsilon loop's step 4 (seed 0): three such calls before
    gp = GradientPlanner("separation", method="epsilon")
    simulate(SC, gp, seed=0, steps=5)
    assert gp.stats["failures"] == 0


def test_epsilon_front_of_an_infeasible_step_is_empty():
    # found by review: "feasible, NDS-filtered", but on a step with no feasible control (turn
    # rates 0.2..0.349 rad/s only, the barrier refusing all of them) it returned the least
    # violating point as a one-point front, which nothing told apart from a real one
    from uavobs.planners import StepState

    sc = SC.replace(turn_rate_bounds=(0.2, 0.349))
    st = StepState(
        sc, 1, np.array([200.0, 300.0]), 2.36, np.array([300.0, 300.0, 0.0]),
        np.diag([100.0, 100.0, 0.01]), np.random.SeedSequence(1), 0,
    )  # fmt: skip
    problem = st.problem("separation")
    assert np.all(_numpy_FG(problem, control_grid(sc, 41))[1] < 0.0)  # nothing feasible
    X, F = epsilon_front(st, n_epsilon=4, n_refine=0)
    assert X.shape == F.shape == (0, 2)
    assert not GradientPlanner("moo2", method="epsilon", n_epsilon=4).plan(st).feasible
