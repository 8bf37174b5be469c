"""The fast paths change no result: a short closed loop against a stored float64 reference,
the array engine against the pymoo Algorithm engine, the series kernel sums against exact
ones and against themselves in any batch; and coarse speed ratios measured in-process.

The stored reference ``tests/data/reference_loop.npz`` (``benchmarks/make_reference_loop.py``)
is the paper loop (MOO1, NCMOWOA, seed 0, 10 steps) with exact kernel sums and the pymoo
engine. Tolerances (issue 6): the chosen controls and positions to 1e-9 (they are in fact
bit-identical: a control can only move if some J-hat moves by far more than the series'
~1e-13, which the J-hat check would catch first), J-hat to 1e-4 relative where J-hat <= 10
(item 1's tolerance; measured ~1e-13) and to 1e-3 above it, where item 1 sets none.
"""

import time
from pathlib import Path

import numpy as np
import pytest
from conftest import same_tie_order
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pymoo.core.problem import Problem
from pymoo.optimize import minimize

from uavobs import Scenario
from uavobs.algorithms.ncmowoa import NCMOWOA, ncmowoa_arrays
from uavobs.observability import CompoundEyeSamples, MMDObservability
from uavobs.planners import ParetoPlanner
from uavobs.simulation import simulate

REFERENCE = Path(__file__).parent / "data" / "reference_loop.npz"


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def fast_run(reference):
    # the default settings: series kernel sums, the array engine
    planner = ParetoPlanner("ncmowoa", "moo1")
    return simulate(
        Scenario.paper(), planner, seed=int(reference["seed"]), steps=int(reference["steps"])
    )


def test_reference_is_the_slow_float64_loop(reference):
    made = str(reference["made_with"])
    assert "'mmd_method': 'direct'" in made and "'engine': 'pymoo'" in made
    assert reference["controls"].shape == (10, 2) and REFERENCE.stat().st_size < 100_000


@same_tie_order
def test_short_loop_matches_the_float64_reference(reference, fast_run):
    a = fast_run.arrays
    np.testing.assert_allclose(a["controls"], reference["controls"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["positions"], reference["positions"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["headings"], reference["headings"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["estimates"], reference["estimates"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["f1"], reference["f1"], rtol=1e-9)
    np.testing.assert_array_equal(a["front_size"], reference["front_size"])
    for key in ("j_hat", "f2"):
        ref, got = reference[key], a[key]
        rel = np.abs(got - ref) / ref
        assert np.all(rel[ref <= 10.0] <= 1e-4), (key, rel)
        assert np.all(rel[ref > 10.0] <= 1e-3), (key, rel)
    # the loop passes a near-tie (step 4: the clipped corner control re-evaluated in
    # several generations) where batch-dependent rounding used to change the control
    assert np.any(reference["controls"][4] != reference["controls"][3])


def plans_equal(a, b):
    np.testing.assert_array_equal(a.control, b.control)
    np.testing.assert_array_equal(a.objectives, b.objectives)
    np.testing.assert_array_equal(a.front_X, b.front_X)
    np.testing.assert_array_equal(a.front_F, b.front_F)
    assert a.j_hat == b.j_hat and a.front_size == b.front_size
    assert a.feasible == b.feasible and a.n_evals == b.n_evals


@pytest.mark.parametrize("k", [0, 4, 9])
def test_array_engine_plan_equals_pymoo_engine_plan(fast_run, k):
    state = fast_run.state(k)
    fast = ParetoPlanner("ncmowoa", "moo1", engine="arrays").plan(state)
    slow = ParetoPlanner("ncmowoa", "moo1", engine="pymoo").plan(state)
    plans_equal(fast, slow)
    np.testing.assert_array_equal(fast.control, fast_run.controls[k])
    assert fast.n_evals == 1550


def test_engines_agree_with_options_and_on_other_objectives(fast_run):
    state = fast_run.state(2)
    for kwargs in (
        dict(objective="moo2", algorithm_kwargs={"constrain_first_iteration": True}),
        dict(objective="moo3", pop_size=20, n_iter=10),
        dict(objective="moo1", algorithm_kwargs={"infeasible_leader": "least_violation"}),
    ):
        fast = ParetoPlanner("ncmowoa", engine="arrays", **kwargs).plan(state)
        slow = ParetoPlanner("ncmowoa", engine="pymoo", **kwargs).plan(state)
        plans_equal(fast, slow)


def test_engine_and_mmd_method_parameters(fast_run):
    state = fast_run.state(1)
    assert ParetoPlanner(mmd_method="direct").problem(state).observability.method == "direct"
    assert ParetoPlanner().problem(state).observability.method == "series"
    d = ParetoPlanner(engine="pymoo", mmd_method="direct").describe()
    assert d["engine"] == "pymoo" and d["mmd_method"] == "direct"
    # "auto" falls back to the pymoo Algorithm for an option only it takes, and agrees
    kw = {"algorithm_kwargs": {"n_iter": 20}, "pop_size": 20, "n_iter": 10}
    plans_equal(
        ParetoPlanner(engine="auto", **kw).plan(state),
        ParetoPlanner(engine="pymoo", **kw).plan(state),
    )
    with pytest.raises(ValueError, match="engine"):
        ParetoPlanner(engine="fast")
    with pytest.raises(ValueError, match="engine"):
        ParetoPlanner("nsga2", engine="arrays")
    with pytest.raises(ValueError, match="engine"):
        ParetoPlanner(engine="arrays", algorithm_kwargs={"n_iter": 20})
    with pytest.raises(ValueError, match="mmd_method"):
        ParetoPlanner(mmd_method="taylor")
    # both engines refuse the same bad settings
    for engine in ("arrays", "pymoo"):
        with pytest.raises(ValueError, match="pop_size"):
            ParetoPlanner(engine=engine, pop_size=2).plan(state)


# ---------------------------------------------------------------------------------------------
# the series kernel sums: a candidate's value is its own, and it is the exact value
# ---------------------------------------------------------------------------------------------


def _observability(seed, m, std, offset, method="series"):
    rng = np.random.default_rng(seed)
    origin = rng.uniform(0.0, 300.0, 2)
    target = origin + offset
    obs = MMDObservability(
        origin, target, CompoundEyeSamples.draw(rng, m), (std, std), np.radians(0.5),
        method=method,
    )  # fmt: skip
    return obs, origin, rng


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    m=st.sampled_from([10, 25, 100, 101]),
    std=st.sampled_from([1.0, 3.0, 7.0, 20.0]),
    dist=st.floats(20.0, 400.0),
    method=st.sampled_from(["series", "direct"]),
)
# a case that tells the order mask's >= from > (a mutation review found the random draws
# alone catch it only now and then)
@example(seed=95, m=100, std=3.0, dist=200.0, method="series")
def test_a_candidate_gets_the_same_bits_in_any_batch(seed, m, std, dist, method):
    obs, origin, rng = _observability(seed, m, std, dist / np.sqrt(2.0) * np.ones(2), method)
    P = origin + rng.uniform(-30.0, 30.0, (23, 2))
    full = obs.mmd_squared(P)
    for i in (0, 7, 22):
        np.testing.assert_array_equal(obs.mmd_squared(P[i]), full[[i]])
    perm = rng.permutation(len(P))
    np.testing.assert_array_equal(obs.mmd_squared(P[perm]), full[perm])
    # far, wide clouds (more series terms, or exact sums) in the batch change nothing
    wide = np.vstack([P[:5], origin + rng.uniform(-500.0, 500.0, (6, 2))])
    np.testing.assert_array_equal(obs.mmd_squared(wide)[:5], full[:5])


@pytest.mark.parametrize("m", [25, 100, 400])
def test_series_j_hat_matches_exact_sums(m):
    worst = 0.0
    for seed, dist in ((1, 60.0), (2, 130.0), (3, 400.0)):
        for std in (3.0, 7.0):
            fast, origin, rng = _observability(seed, m, std, np.array([dist, 0.0]))
            exact, _, _ = _observability(seed, m, std, np.array([dist, 0.0]), "direct")
            P = origin + rng.uniform(-20.0, 20.0, (40, 2))
            J, Jd = fast.j_hat(P), exact.j_hat(P)
            mask = Jd <= 10.0
            if mask.any():
                worst = max(worst, float(np.max(np.abs(J[mask] - Jd[mask]) / Jd[mask])))
    assert worst <= 1e-4, worst  # measured ~1e-13


# ---------------------------------------------------------------------------------------------
# coarse speed ratios, same process, generous margins (benchmarks/ records the real figures)
# ---------------------------------------------------------------------------------------------


class Trivial(Problem):
    def __init__(self) -> None:
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1.0 + X[:, 1] - X[:, 0] ** 2])
        out["G"] = (X[:, 0] + X[:, 1] - 1.5)[:, None]


def _median_time(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def test_array_engine_is_much_cheaper_than_the_pymoo_algorithm():
    problem = Trivial()
    t_pymoo = _median_time(lambda: minimize(problem, NCMOWOA(), ("n_gen", 31), seed=1))
    t_arrays = _median_time(lambda: ncmowoa_arrays(problem, 50, 30, 1))
    # measured ~3.5x; NCMOWOA itself is already ~0.4x NSGA-II (bench_ncmowoa_overhead.py)
    assert t_pymoo / t_arrays >= 2.0, (t_pymoo, t_arrays)


def test_series_objective_is_much_cheaper_than_exact_sums():
    fast, origin, rng = _observability(4, 100, 5.0, np.array([90.0, 90.0]))
    exact, _, _ = _observability(4, 100, 5.0, np.array([90.0, 90.0]), "direct")
    P = origin + rng.uniform(-10.0, 10.0, (50, 2))
    t_fast = _median_time(lambda: fast.j_hat(P), 9)
    t_exact = _median_time(lambda: exact.j_hat(P), 5)
    assert t_exact / t_fast >= 3.0, (t_exact, t_fast)  # measured ~15x


def test_sqp_gradient_planner_is_cheaper_than_ipopt_on_moo2():
    from uavobs.gradient import GradientPlanner

    sc = Scenario.paper()
    ratios = []
    for _ in range(3):  # the two take turns: a burst of load spoils one pair, not a side
        t = {}
        for solver in ("ipopt", "sqp"):
            run = simulate(sc, GradientPlanner("moo2", solver=solver), seed=0, steps=40)
            t[solver] = float(np.median(run.step_time))
        ratios.append(t["ipopt"] / t["sqp"])
    # measured 2.4-3.2x per step over the 300-step loop (benchmarks/casadi_solvers.py), ~2.9x here
    assert np.median(ratios) >= 1.5, ratios
