"""Tests of uavobs.algorithms.ncmowoa: the WOA step by hand, the a-schedule, the leader,
NCESS against pymoo's survival, and NCMOWOA as a pymoo algorithm (SPEC §6)."""

import math

import dill
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymoo.core.evaluator import Evaluator
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.indicators.igd import IGD
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs.algorithms.ncmowoa import (
    NCMOWOA,
    a_schedule,
    iterations_from_termination,
    woa_step,
)


class IdentityProblem(Problem):
    """F = (x1, x2) on [0, 1]², one constraint g = x1 − threshold ≤ 0."""

    def __init__(self, threshold: float = 2.0) -> None:
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)
        self.threshold = threshold

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = X.copy()
        out["G"] = (X[:, 0] - self.threshold)[:, None]


def set_population(algorithm: NCMOWOA, problem: Problem, X: np.ndarray) -> None:
    pop = Population.new(X=np.asarray(X, dtype=float))
    Evaluator().eval(problem, pop)
    algorithm.pop = pop


# ---------------------------------------------------------------------------------------------
# (a) one WOA step with injected draws, against hand computations
# ---------------------------------------------------------------------------------------------

X2 = np.array([[0.2, 0.8], [0.6, 0.4]])
LEADER = np.array([0.5, 0.5])
LO, HI = np.zeros(2), np.ones(2)


def step1(a, r1, r2, p, l, rand, q=1.0, xl=LO, xu=HI, X=X2):
    """Move the population X; return whale 0, moved with the given draws (X_r = X[rand]).

    Whale 1 gets fixed spiral draws; it is there so that X_r = X[1] exists.
    """
    out = woa_step(
        X, LEADER, a, np.array([r1, [0.5, 0.5]]), np.array([r2, [0.5, 0.5]]),
        np.array([p, 0.9]), np.array([l, 0.0]), np.array([rand, 0]), q, xl, xu,
    )  # fmt: skip
    return out[0]


def test_encircling_by_hand():
    # a = 1, r1 = (.75, .25) -> A = (.5, -.5), all |A| <= 1; r2 = (.5, 1) -> C = (1, 2)
    # D = |C*X* - X| = |(.5, 1) - (.2, .8)| = (.3, .2);  X' = X* - A*D = (.35, .6)
    got = step1(1.0, [0.75, 0.25], [0.5, 1.0], p=0.1, l=0.9, rand=1)
    np.testing.assert_allclose(got, [0.35, 0.6], atol=1e-15)


def test_encircling_when_A_is_exactly_one():
    # a = 1, r1 = (1, 0) -> A = (1, -1): |A_j| <= 1 holds with equality -> encircling
    # r2 = (.5, .5) -> C = 1, D = |X* - X| = (.3, .3); X' = X* - A*D = (.2, .8)
    got = step1(1.0, [1.0, 0.0], [0.5, 0.5], p=0.2, l=0.0, rand=1)
    np.testing.assert_allclose(got, [0.2, 0.8], atol=1e-15)


def test_search_with_random_whale_when_one_component_exceeds_one():
    # a = 2, r1 = (.9, .5) -> A = (1.6, 0): one |A_j| > 1 -> search around X_r = X[1]
    # r2 = (.25, .5) -> C = (.5, 1); D = |C*X_r - X| = |(.3, .4) - (.2, .8)| = (.1, .4)
    # X' = X_r - A*D = (.6 - .16, .4 - 0) = (.44, .4)
    got = step1(2.0, [0.9, 0.5], [0.25, 0.5], p=0.3, l=0.0, rand=1)
    np.testing.assert_allclose(got, [0.44, 0.4], atol=1e-15)
    # the same draws around the leader would give (.42, .5): the branch really differs
    assert not np.allclose(got, [0.42, 0.5])


def test_spiral_by_hand_including_p_equal_half():
    # p = .5 -> spiral; l = 0, q = 1: e^0 cos 0 = 1; D' = |X* - X| = (.3, .3); X' = (.8, .8)
    got = step1(2.0, [0.9, 0.5], [0.25, 0.5], p=0.5, l=0.0, rand=1)
    np.testing.assert_allclose(got, [0.8, 0.8], atol=1e-15)
    # l = .5, q = 1: e^.5 cos(pi) = -1.6487212707; X' = .5 - .3 * 1.6487212707 = .0053836188
    got = step1(0.3, [0.1, 0.2], [0.3, 0.4], p=0.99, l=0.5, rand=0)
    np.testing.assert_allclose(got, [0.0053836188, 0.0053836188], atol=1e-10)


def test_clipping_to_bounds_and_unbounded():
    # l = .5, q = 2: e^1 cos(pi) = -e; X' = .5 - .3e = -.3154845485 -> clipped to 0
    got = step1(1.0, [0.5, 0.5], [0.5, 0.5], p=0.7, l=0.5, rand=0, q=2.0)
    np.testing.assert_allclose(got, [0.0, 0.0], atol=0)
    got = step1(1.0, [0.5, 0.5], [0.5, 0.5], p=0.7, l=0.5, rand=0, q=2.0, xl=None, xu=None)
    np.testing.assert_allclose(got, [0.5 - 0.3 * math.e] * 2, atol=1e-15)
    # the upper bound: encircling value (.35, .6) clipped by xu = (.3, .55)
    got = step1(1.0, [0.75, 0.25], [0.5, 1.0], p=0.1, l=0.0, rand=1, xu=np.array([0.3, 0.55]))
    np.testing.assert_allclose(got, [0.3, 0.55], atol=0)


def test_all_branches_in_one_vectorised_call():
    # four whales, one per case, moved together: rows must not interact
    X = np.array([[0.2, 0.8], [0.2, 0.8], [0.2, 0.8], [0.6, 0.4]])
    r1 = np.array([[0.75, 0.25], [0.9, 0.5], [0.9, 0.5], [0.5, 0.5]])
    r2 = np.array([[0.5, 1.0], [0.25, 0.5], [0.25, 0.5], [0.5, 0.5]])
    a = 1.0
    # whale 0 encircles with a = 1 (A = (.5, -.5)); whales 1, 2 use a = 1 too, so
    # A = (.8, 0): all within 1 -> encircling, not search (unlike the a = 2 case above)
    out = woa_step(
        X, LEADER, a, r1, r2, np.array([0.1, 0.3, 0.5, 0.6]), np.array([0.9, 0.0, 0.0, 0.0]),
        np.array([1, 3, 3, 0]), 1.0, LO, HI,
    )  # fmt: skip
    # whale 1: A = (.8, 0), C = (.5, 1): D = |(.25, .5) - (.2, .8)| = (.05, .3); X' = (.46, .5)
    np.testing.assert_allclose(out[0], [0.35, 0.6], atol=1e-15)
    np.testing.assert_allclose(out[1], [0.46, 0.5], atol=1e-15)
    np.testing.assert_allclose(out[2], [0.8, 0.8], atol=1e-15)  # spiral, l = 0
    np.testing.assert_allclose(out[3], [0.6, 0.6], atol=1e-15)  # spiral from (.6, .4)


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    a=st.floats(0.0, 2.0),
    q=st.floats(0.0, 3.0),
    n=st.integers(1, 8),
    d=st.integers(1, 6),
)
def test_step_stays_in_bounds_and_a_zero_encircles_onto_leader(seed, a, q, n, d):
    rng = np.random.default_rng(seed)
    xl, xu = -rng.random(d), rng.random(d) + 0.1
    X = xl + (xu - xl) * rng.random((n, d))
    leader = xl + (xu - xl) * rng.random(d)
    r1, r2 = rng.random((n, d)), rng.random((n, d))
    p, l, idx = rng.random(n), rng.uniform(-1, 1, n), rng.integers(0, n, n)
    out = woa_step(X, leader, a, r1, r2, p, l, idx, q, xl, xu)
    assert out.shape == (n, d)
    assert np.all(out >= xl) and np.all(out <= xu)
    # a = 0 gives A = 0: every p < 0.5 whale lands exactly on the leader
    out0 = woa_step(X, leader, 0.0, r1, r2, p, l, idx, q, xl, xu)
    np.testing.assert_array_equal(out0[p < 0.5], np.broadcast_to(leader, out0[p < 0.5].shape))


# ---------------------------------------------------------------------------------------------
# (b) the a-schedule and Tp from the termination
# ---------------------------------------------------------------------------------------------


def test_a_schedule_values():
    assert a_schedule(0, 30) == 2.0
    assert a_schedule(15, 30) == pytest.approx(1.0)
    assert a_schedule(29, 30) == pytest.approx(2.0 / 30)
    assert a_schedule(30, 30) == 0.0
    assert a_schedule(45, 30) == 0.0  # clipped beyond Tp


def collect_a(termination, **kwargs):
    seen = []
    res = minimize(
        get_problem("zdt1", n_var=3), NCMOWOA(pop_size=10, **kwargs), termination,
        seed=1, callback=lambda alg: seen.append(alg.a),
    )  # fmt: skip
    return res, seen


def test_a_follows_n_gen_termination():
    res, seen = collect_a(("n_gen", 31))
    assert res.algorithm.max_iter == 30
    assert seen[0] is None  # generation 1 is the initial population, no WOA step
    np.testing.assert_allclose(seen[1:], [2.0 * (1 - t / 30) for t in range(30)])
    assert res.algorithm.evaluator.n_eval == 31 * 10


def test_n_gen_31_at_pop_50_is_1550_evaluations():
    res = minimize(get_problem("bnh"), NCMOWOA(), ("n_gen", 31), seed=1)
    assert res.algorithm.max_iter == 30
    assert res.algorithm.evaluator.n_eval == 1550


def test_a_follows_n_eval_termination():
    res, seen = collect_a(("n_eval", 155))  # ceil(155 / 10) - 1 = 15 iterations
    assert res.algorithm.max_iter == 15
    np.testing.assert_allclose(seen[1:], [2.0 * (1 - t / 15) for t in range(15)])


def test_explicit_n_iter_overrides_and_clips():
    res, seen = collect_a(("n_gen", 9), n_iter=4)
    assert res.algorithm.max_iter == 4
    np.testing.assert_allclose(seen[1:], [2.0, 1.5, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0])


def test_explicit_n_iter_without_termination_runs_tp_iterations():
    res = minimize(get_problem("zdt1", n_var=3), NCMOWOA(pop_size=10, n_iter=6), seed=1)
    # initial population + 6 WOA iterations = 7 generations of 10
    assert res.algorithm.max_iter == 6
    assert res.algorithm.evaluator.n_eval == 70


def test_missing_iteration_count_raises():
    with pytest.raises(ValueError, match="n_iter"):
        minimize(get_problem("zdt1", n_var=3), NCMOWOA(pop_size=10), seed=1)
    with pytest.raises(ValueError, match="n_iter"):
        minimize(get_problem("zdt1", n_var=3), NCMOWOA(pop_size=10), ("time", 1.0), seed=1)
    assert iterations_from_termination(None, 10) is None


def test_iterations_from_a_termination_tuple_as_its_docstring_writes_it():
    # the docstring's ("n_gen", G) -> G - 1 and ("n_eval", E) -> ceil(E / N) - 1 held only
    # for pymoo's Termination objects: the tuples themselves gave None
    assert iterations_from_termination(("n_gen", 31), 50) == 30
    assert iterations_from_termination(("n_eval", 101), 50) == 2
    assert iterations_from_termination(("time", "00:00:05"), 50) is None
    with pytest.raises(ValueError, match="termination: Termination not found"):
        iterations_from_termination(("n_gens", 31), 50)


# ---------------------------------------------------------------------------------------------
# the leader (eq. 37) and the optimum
# ---------------------------------------------------------------------------------------------

FRONT_AND_DOMINATED = [[0.0, 1.0], [0.1, 0.9], [0.3, 0.7], [0.6, 0.4], [1.0, 0.0], [0.9, 0.9]]


def leader_of(threshold, **kwargs):
    problem = IdentityProblem(threshold)
    alg = NCMOWOA(pop_size=6, **kwargs)
    alg.setup(problem, termination=("n_gen", 5), seed=0)
    set_population(alg, problem, FRONT_AND_DOMINATED)
    alg._set_optimum()
    return alg.leader, alg.opt.get("X")


def test_leader_is_mean_of_three_largest_crowding_on_front():
    # crowding of the interior points (.1,.9), (.3,.7), (.6,.4) is .3, .5, .7; extremes inf
    leader, opt = leader_of(2.0)
    np.testing.assert_allclose(leader, [1.6 / 3, 1.4 / 3], atol=1e-15)
    assert sorted(map(tuple, opt)) == sorted(map(tuple, FRONT_AND_DOMINATED[:5]))


def test_leader_from_feasible_front_and_fewer_than_three():
    # x1 <= .35 feasible: front (0,1), (.1,.9), (.3,.7) -> their mean
    leader, opt = leader_of(0.35)
    np.testing.assert_allclose(leader, [0.4 / 3, 2.6 / 3], atol=1e-15)
    assert len(opt) == 3
    # x1 <= .05: one feasible point; the leader is that point
    leader, opt = leader_of(0.05)
    np.testing.assert_allclose(leader, [0.0, 1.0])
    np.testing.assert_allclose(opt, [[0.0, 1.0]])
    # leader_feasibility_first=False ignores the constraint
    leader, _ = leader_of(0.35, leader_feasibility_first=False)
    np.testing.assert_allclose(leader, [1.6 / 3, 1.4 / 3], atol=1e-15)


def test_leader_when_nothing_is_feasible():
    # threshold -1: CV = x1 + 1, nothing feasible; opt is the least infeasible (0, 1)
    leader, opt = leader_of(-1.0)
    np.testing.assert_allclose(leader, [1.6 / 3, 1.4 / 3], atol=1e-15)  # "front"
    np.testing.assert_allclose(opt, [[0.0, 1.0]])
    leader, _ = leader_of(-1.0, infeasible_leader="least_violation")
    np.testing.assert_allclose(leader, [0.4 / 3, 2.6 / 3], atol=1e-15)
    leader, _ = leader_of(-1.0, n_leaders=1, infeasible_leader="least_violation")
    np.testing.assert_allclose(leader, [0.0, 1.0])


def test_all_infeasible_result_is_none_unless_least_infeasible_requested():
    problem = IdentityProblem(-1.0)
    res = minimize(problem, NCMOWOA(pop_size=10), ("n_gen", 5), seed=1)
    assert res.F is None and len(res.algorithm.opt) == 1
    res = minimize(
        problem, NCMOWOA(pop_size=10, return_least_infeasible=True), ("n_gen", 5), seed=1
    )
    assert res.F.shape == (1, 2) and res.CV[0, 0] == pytest.approx(res.X[0, 0] + 1.0)


# ---------------------------------------------------------------------------------------------
# NCESS is pymoo's feasibility-first rank-and-crowding survival
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("threshold", [2.0, 0.5, 0.15, -1.0])
def test_ncess_equals_pymoo_rank_and_crowding(threshold):
    problem = IdentityProblem(threshold)
    alg = NCMOWOA(pop_size=20)
    alg.setup(problem, termination=("n_gen", 5), seed=0)
    for seed in range(5):
        rng = np.random.default_rng(seed)
        # a quantised grid makes ties in the splitting front, so tie-breaking is exercised
        merged = Population.new(X=np.round(rng.random((40, 2)), 1))
        Evaluator().eval(problem, merged)
        cv, feas = merged.get("CV")[:, 0], merged.get("FEAS")[:, 0]
        alg.random_state = np.random.default_rng(100 + seed)
        ours = alg._ncess(merged, cv, feas, constrained=True)
        ref = RankAndCrowding().do(
            problem, merged, n_survive=20, random_state=np.random.default_rng(100 + seed),
            return_indices=True,
        )  # fmt: skip
        assert list(ours) == list(ref)


def test_first_iteration_ignores_the_constraint_later_ones_do_not():
    # the infeasible point (0, 0) dominates everything; constrained NCESS drops it
    problem = IdentityProblem(0.5)
    X = np.array([[0.0, 0.0], [0.2, 0.9], [0.4, 0.6], [0.45, 0.5], [0.9, 0.1], [0.3, 0.95]])
    merged = Population.new(X=X)
    Evaluator().eval(problem, merged)
    merged[0].G = np.array([1.0])  # make (0, 0) infeasible by hand, CV = 1
    merged[0].CV = None
    cv, feas = merged.get("CV")[:, 0], merged.get("FEAS")[:, 0]
    alg = NCMOWOA(pop_size=3)
    alg.setup(problem, termination=("n_gen", 5), seed=0)
    assert 0 in alg._ncess(merged, cv, feas, constrained=False)
    assert 0 not in alg._ncess(merged, cv, feas, constrained=True)


# ---------------------------------------------------------------------------------------------
# (c) ZDT1 at 25,000 evaluations, (d) feasibility on MW1-3 and BNH, (i) bounds
# ---------------------------------------------------------------------------------------------


def test_zdt1_median_igd_at_25k_evaluations():
    igds = []
    for seed in (1, 2, 3):
        problem = get_problem("zdt1")  # fresh: pareto_front caches its first answer
        pf = problem.pareto_front(n_pareto_points=1000)
        assert pf.shape == (1000, 2)
        res = minimize(problem, NCMOWOA(pop_size=100), ("n_gen", 250), seed=seed)
        assert res.algorithm.evaluator.n_eval == 25_000
        assert np.all(res.X >= problem.xl) and np.all(res.X <= problem.xu)
        igds.append(IGD(pf)(res.F))
    # measured 0.00553, 0.00506, 0.00522 (seeds 1, 2, 3)
    assert np.median(igds) <= 0.01, igds


MW1_NOTE = (
    "measured at 25,000 evaluations: MW1 seeds 1, 2, 3 end with 1, 0, 0 feasible solutions "
    "(min CV 0, 0.089, 0.172): the swarm collapses to one f1 and sits in a local minimum of "
    "the violation along MW1's sin^8 constraint ripple (3 of the 4 infeasible runs of 11); "
    "no [I-8] constraint option and no population size at 25,000 evaluations does better; "
    "eliminate_duplicates=True (not the default) is feasible on seeds 1-3 but on 6 of 11 seeds "
    "against the default's 7, so it is no more reliable (benchmarks/results/ncmowoa_mw1.txt); "
    "an independent NCMOWOA written from SPEC §6 alone is feasible in 14 of 22 seeds against "
    "ours 15 of 22, Fisher p = 1.00 (benchmarks/results/ncmowoa_mw1_independent.txt)"
)


@pytest.mark.parametrize(
    "name",
    [
        "mw2",
        "mw3",
        "bnh",
        pytest.param(
            "mw1", marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=MW1_NOTE)
        ),
    ],
)
def test_finds_feasible_solutions_at_25k_evaluations(name):
    found = []
    for seed in (1, 2, 3):
        problem = get_problem(name)
        res = minimize(problem, NCMOWOA(pop_size=100), ("n_gen", 250), seed=seed)
        X = res.pop.get("X")
        # invariants by pytest.fail, not assert: the xfail of mw1 expects an AssertionError
        # from the target below only, so a broken invariant fails there too
        if not (np.all(X >= problem.xl) and np.all(X <= problem.xu)):
            pytest.fail(f"seed {seed}: a solution outside the bounds")
        found.append(0 if res.F is None else len(res.F))
        if res.F is not None and not np.all(res.CV <= 0.0):
            pytest.fail(f"seed {seed}: an infeasible solution in the optimum")
    assert min(found) >= 1, found


# ---------------------------------------------------------------------------------------------
# (e)-(h) behaves like a pymoo algorithm
# ---------------------------------------------------------------------------------------------

SMALL = dict(termination=("n_gen", 15))


def small_run(seed, problem=None, **kwargs):
    problem = problem or get_problem("bnh")
    return minimize(problem, NCMOWOA(pop_size=20), SMALL["termination"], seed=seed, **kwargs)


def test_same_seed_same_result_different_seed_different_result():
    a, b, c = small_run(4), small_run(4), small_run(5)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.X, b.X)
    assert a.F.shape != c.F.shape or not np.array_equal(a.F, c.F)


def test_dill_checkpoint_resume_equals_uninterrupted_run():
    problem = get_problem("mw3")
    reference = minimize(problem, NCMOWOA(pop_size=20), ("n_gen", 15), seed=7)

    alg = NCMOWOA(pop_size=20)
    alg.setup(problem, termination=("n_gen", 15), seed=7)
    for _ in range(6):
        alg.next()
    blob = dill.dumps(alg)
    for _ in range(3):
        alg.next()  # the original keeps going; the checkpoint must not be affected
    resumed = dill.loads(blob)
    assert resumed.n_gen == 7
    while resumed.has_next():
        resumed.next()
    res = resumed.result()
    np.testing.assert_array_equal(res.F, reference.F)
    np.testing.assert_array_equal(res.X, reference.X)


def test_ask_and_tell_equals_minimize():
    problem = get_problem("bnh")
    reference = small_run(3, problem)
    alg = NCMOWOA(pop_size=20)
    alg.setup(problem, termination=SMALL["termination"], seed=3)
    n_asks = 0
    while alg.has_next():
        pop = alg.ask()
        alg.evaluator.eval(problem, pop)
        alg.tell(infills=pop)
        n_asks += 1
    res = alg.result()
    assert n_asks == 15
    np.testing.assert_array_equal(res.F, reference.F)


def _injection_case():
    problem = get_problem("zdt1", n_var=4)
    x_star = np.array([0.3, 0.0, 0.0, 0.0])  # Pareto-optimal
    return problem, x_star, problem.evaluate(x_star[None])[0]


def _keeps_injected(res, x_star, f_star):
    assert any(np.array_equal(x, x_star) for x in np.atleast_2d(res.X))
    # nothing reported as optimal is dominated by the injected solution
    assert not any(np.all(f_star <= f) and np.any(f_star < f) for f in res.F)


@pytest.mark.parametrize("seed", [1, 5])
def test_a_solution_a_callback_sets_on_the_population_is_used(seed):
    # a callback giving an individual of algorithm.pop new values in place (as pymoo users
    # inject known solutions) must be seen by the next generation, as NSGA-II sees it; the
    # archive cache once kept the old values (seed 5 lost the solution, seed 1 kept it in
    # res.pop but not in res.X)
    problem, x_star, f_star = _injection_case()

    def inject(algorithm):
        if algorithm.n_gen == 3:
            algorithm.pop[0].set("X", x_star.copy())
            algorithm.pop[0].set("F", f_star.copy())

    res = minimize(problem, NCMOWOA(pop_size=10), ("n_gen", 4), seed=seed, callback=inject)
    _keeps_injected(res, x_star, f_star)


def test_a_solution_set_between_tell_and_ask_is_used():
    problem, x_star, f_star = _injection_case()
    alg = NCMOWOA(pop_size=10)
    alg.setup(problem, termination=("n_gen", 4), seed=5)
    while alg.has_next():
        if alg.n_gen == 4:
            alg.pop[0].set("X", x_star.copy())
            alg.pop[0].set("F", f_star.copy())
        pop = alg.ask()
        alg.evaluator.eval(problem, pop)
        alg.tell(infills=pop)
    _keeps_injected(alg.result(), x_star, f_star)


def test_history_and_callback_each_generation(capsys):
    calls = []
    res = small_run(2, save_history=True, callback=lambda alg: calls.append(alg.n_gen))
    assert len(res.history) == 15
    assert calls == list(range(1, 16))
    assert [h.n_gen for h in res.history] == list(range(1, 16))
    # the history snapshots are independent: early fronts differ from the final one
    assert res.history[0].evaluator.n_eval == 20 and res.history[-1].evaluator.n_eval == 300
    small_run(2, verbose=True)
    rows = [ln.split("|")[0].strip() for ln in capsys.readouterr().out.splitlines()]
    assert [int(r) for r in rows if r.isdigit()] == list(range(1, 16))


def test_unconstrained_problem_and_bounds():
    problem = get_problem("zdt2", n_var=5)
    res = minimize(problem, NCMOWOA(pop_size=20), ("n_gen", 20), seed=1)
    assert np.all(res.X >= problem.xl) and np.all(res.X <= problem.xu)
    assert np.all(res.CV == 0.0) and len(res.F) >= 1


@pytest.mark.parametrize(
    "kwargs",
    [dict(pop_size=0), dict(n_iter=0), dict(n_leaders=0), dict(infeasible_leader="best")],
)
def test_invalid_parameters_raise(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        NCMOWOA(**kwargs)


# ---------------------------------------------------------------------------------------------
# the array engine: the same functions and draws as the pymoo Algorithm, so the same result
# ---------------------------------------------------------------------------------------------


def _step_problem(k: int):
    from uavobs import Scenario
    from uavobs.problems.step import StepProblem

    sc = Scenario.paper()
    cases = [((20.0, 20.0), 0.3, (250.0, 240.0)), ((235.0, 230.0), 1.2, (280.0, 280.0))]
    position, heading, estimate = cases[k]
    return StepProblem(sc, np.array(position), heading, np.array(estimate), seed=k + 3)


ENGINE_PROBLEMS = {
    "step_far": lambda: _step_problem(0),
    "step_near": lambda: _step_problem(1),
    "zdt1": lambda: get_problem("zdt1"),
    "bnh": lambda: get_problem("bnh"),
    "mw2": lambda: get_problem("mw2"),
    "mw1": lambda: get_problem("mw1"),
}


def assert_same_run(problem, seed, n_gen=31, pop_size=50, **kwargs):
    from uavobs.algorithms.ncmowoa import ncmowoa_arrays

    res = minimize(problem, NCMOWOA(pop_size=pop_size, **kwargs), ("n_gen", n_gen), seed=seed)
    fast = ncmowoa_arrays(problem, pop_size, n_gen - 1, seed, **kwargs)
    alg = res.algorithm
    X, F, G, CV = alg.pop.get("X", "F", "G", "CV")
    np.testing.assert_array_equal(fast.X, X)
    np.testing.assert_array_equal(fast.F, F)
    np.testing.assert_array_equal(fast.G, G)
    np.testing.assert_array_equal(fast.CV, CV[:, 0])
    np.testing.assert_array_equal(fast.X[fast.opt], alg.opt.get("X"))
    np.testing.assert_array_equal(fast.F[fast.opt], alg.opt.get("F"))
    assert fast.n_eval == alg.evaluator.n_eval == pop_size * n_gen
    return fast


@pytest.mark.parametrize("name", list(ENGINE_PROBLEMS))
@pytest.mark.parametrize("seed", [1, 2])
def test_array_engine_equals_pymoo_algorithm(name, seed):
    fast = assert_same_run(ENGINE_PROBLEMS[name](), seed)
    assert len(fast.opt) >= 1


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(constrain_first_iteration=True),
        dict(infeasible_leader="least_violation", n_leaders=2),
        dict(leader_feasibility_first=False, spiral_q=0.5),
        dict(crowding_func="pcd"),
        dict(eliminate_duplicates=True),
    ],
)
def test_array_engine_equals_pymoo_algorithm_with_options(kwargs):
    # MW1 keeps infeasible members in the archive, so every constraint branch is taken
    assert_same_run(get_problem("mw1"), 5, n_gen=21, pop_size=20, **kwargs)
    assert_same_run(_step_problem(1), 5, n_gen=21, pop_size=20, **kwargs)


def test_array_engine_equals_setup_and_run_as_the_planner_does():
    from uavobs.algorithms.ncmowoa import ncmowoa_arrays

    problem = _step_problem(1)
    alg = NCMOWOA(pop_size=50)
    alg.setup(problem, termination=("n_gen", 31), seed=11, verbose=False)
    while alg.has_next():
        alg.next()
    fast = ncmowoa_arrays(problem, 50, 30, 11)
    np.testing.assert_array_equal(fast.X, alg.pop.get("X"))
    np.testing.assert_array_equal(fast.F, alg.pop.get("F"))
    # a different seed is a different run
    other = ncmowoa_arrays(problem, 50, 30, 12)
    assert not np.array_equal(other.X, fast.X)


def test_array_engine_with_a_direct_evaluate_and_an_initial_array():
    from uavobs.algorithms.ncmowoa import ncmowoa_arrays

    problem = _step_problem(0)
    ref = ncmowoa_arrays(problem, 20, 10, 3)

    def evaluate(X):
        out = problem.do(X, ["F", "G"])
        return out["F"], out["G"]

    fast = ncmowoa_arrays(problem, 20, 10, 3, evaluate=evaluate)
    np.testing.assert_array_equal(fast.X, ref.X)
    np.testing.assert_array_equal(fast.F, ref.F)
    # an array as the sampling is the initial population (no draw for it)
    X0 = np.full((20, 2), 0.5) * (problem.xl + problem.xu)
    res = minimize(problem, NCMOWOA(pop_size=20, sampling=X0), ("n_gen", 11), seed=3)
    fast = ncmowoa_arrays(problem, 20, 10, 3, sampling=X0)
    np.testing.assert_array_equal(fast.X, res.algorithm.pop.get("X"))
    with pytest.raises(ValueError, match="n_iter"):
        ncmowoa_arrays(problem, 20, -1, 3)
    with pytest.raises(ValueError, match="infeasible_leader"):
        ncmowoa_arrays(problem, 20, 3, 3, infeasible_leader="best")


def test_ncess_stores_rank_and_crowding_like_pymoo():
    problem = IdentityProblem(0.5)
    rng = np.random.default_rng(3)
    merged = Population.new(X=np.round(rng.random((40, 2)), 1))
    Evaluator().eval(problem, merged)
    ref = Population.new(X=merged.get("X"))
    Evaluator().eval(problem, ref)
    cv, feas = merged.get("CV")[:, 0], merged.get("FEAS")[:, 0]
    alg = NCMOWOA(pop_size=20)
    alg.setup(problem, termination=("n_gen", 5), seed=0)
    alg.random_state = np.random.default_rng(7)
    ours = alg._ncess(merged, cv, feas, constrained=True)
    theirs = RankAndCrowding().do(
        problem, ref, n_survive=20, random_state=np.random.default_rng(7), return_indices=True
    )
    assert list(ours) == list(theirs)
    for a, b in zip(merged, ref, strict=True):
        assert a.get("rank") == b.get("rank")
        assert a.get("crowding") == b.get("crowding") or (
            a.get("crowding") is None and b.get("crowding") is None
        )
    # the feasible ones are ranked, the infeasible ones (x1 > 0.5) are not, as in pymoo
    ranked = np.array([ind.get("rank") is not None for ind in merged])
    np.testing.assert_array_equal(ranked, feas)


def test_eliminate_duplicates_keeps_the_population_distinct():
    """ZDT1 with 40 whales, seed 1: clipping to the bounds makes copies, which take over the
    population (101 generations: one distinct point left by generation 10); with
    eliminate_duplicates a copy only fills places that distinct whales cannot."""
    problem = get_problem("zdt1")
    runs = {
        ed: minimize(problem, NCMOWOA(pop_size=40, eliminate_duplicates=ed), ("n_gen", 101), seed=1)
        for ed in (False, True)
    }
    n_distinct = {ed: len(np.unique(r.algorithm.pop.get("X"), axis=0)) for ed, r in runs.items()}
    assert n_distinct[False] < 10  # the collapse this option is for
    assert n_distinct[True] == 40
    assert len(np.unique(runs[True].opt.get("X"), axis=0)) == len(runs[True].opt)


def test_ncess_with_copies_fills_only_the_places_left():
    from pymoo.operators.survival.rank_and_crowding.metrics import get_crowding_function
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    from uavobs.algorithms.ncmowoa import distinct_rows, ncess

    X = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [2.0, 2.0]])
    F = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [2.0, 2.0]])
    cv, feas = np.zeros(5), np.ones(5, dtype=bool)
    np.testing.assert_array_equal(distinct_rows(X), [0, 2, 4])
    rs = np.random.default_rng(0)
    nds, cd = NonDominatedSorting(), get_crowding_function("cd")
    # without X the three copies of the best point win; with X one copy and the others
    assert sorted(ncess(F, cv, feas, 3, rs, nds, cd)) == [0, 1, 3]
    assert sorted(ncess(F, cv, feas, 3, rs, nds, cd, X=X)) == [0, 2, 4]
    # more places than distinct rows: copies fill the rest
    kept = ncess(F, cv, feas, 4, rs, nds, cd, X=X)
    assert sorted(kept[:3]) == [0, 2, 4] and kept[3] in (1, 3)


class _HalfPlane(Problem):
    """min (x1, x2) on [0, 1]^2 subject to x1 + x2 >= 1.5 (benchmarks/ncmowoa_constraints.py)."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = X.copy()
        out["G"] = 1.5 - X.sum(axis=1)


def test_unconstrained_first_iteration_can_empty_a_two_generation_run_as_documented():
    # [I-8] constrain_first_iteration=False: the first NCESS ranks on F alone, so the
    # infeasible offspring that dominate the feasible parents replace them all
    r = minimize(_HalfPlane(), NCMOWOA(pop_size=20), ("n_gen", 2), seed=1, save_history=True)
    assert r.history[0].pop.get("FEAS").any()  # feasible points were evaluated ...
    assert r.X is None  # ... and lost
    r = minimize(
        _HalfPlane(), NCMOWOA(pop_size=20, constrain_first_iteration=True), ("n_gen", 2), seed=1
    )
    assert r.X is not None and np.all(r.opt.get("feas"))
    # from 5 generations on the default recovers
    assert minimize(_HalfPlane(), NCMOWOA(pop_size=20), ("n_gen", 5), seed=1).X is not None


def _checkpoint_in_a_callback(problem):
    """A dill checkpoint a callback takes at generation 4 of a 6-generation run."""
    from pymoo.core.callback import Callback

    class Checkpoint(Callback):
        def notify(self, algorithm):
            if algorithm.n_gen == 4:
                self.blob = dill.dumps(algorithm)

    res = minimize(problem, NCMOWOA(pop_size=10), ("n_gen", 6), seed=1, callback=Checkpoint())
    return res.algorithm.callback.blob


def _ranks_an_edit_between_ask_and_tell(algo, problem):
    """Whether NCESS ranked the F the individuals hold after pop[0] is edited in ask/tell."""
    pop = algo.ask()
    Evaluator().eval(problem, pop)
    algo.pop[0].set("X", np.zeros(problem.n_var))
    algo.pop[0].set("F", np.array([0.0, 1.0]))
    algo.tell(infills=pop)
    return np.array_equal(algo._cache[2], algo.pop.get("F"))


def test_checkpoint_pickled_in_a_callback_sees_an_edit_between_ask_and_tell():
    # review: a pickle taken inside pymoo's loop (a checkpoint callback) kept _in_next=True,
    # so after loading, ask/tell trusted the cached archive and NCESS ranked an edited
    # individual by its old F
    problem = get_problem("zdt1", n_var=4)
    algo = dill.loads(_checkpoint_in_a_callback(problem))
    assert "_in_next" not in algo.__dict__
    assert _ranks_an_edit_between_ask_and_tell(algo, problem)


def test_eliminate_duplicates_copies_carry_their_originals_rank():
    # review: copies that filled places had no rank (None) in res.pop
    from pymoo.operators.repair.rounding import RoundingRepair
    from pymoo.operators.sampling.rnd import IntegerRandomSampling
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    class Grid(Problem):  # 16 distinct points for 20 whales
        def __init__(self):
            super().__init__(n_var=2, n_obj=2, xl=0, xu=3, vtype=int)

        def _evaluate(self, X, out, *args, **kwargs):
            out["F"] = np.column_stack([X[:, 0] + 0.1 * X[:, 1], 3 - X[:, 0] + 0.1 * X[:, 1]])

    algo = NCMOWOA(
        pop_size=20,
        eliminate_duplicates=True,
        sampling=IntegerRandomSampling(),
        repair=RoundingRepair(),
    )
    pop = minimize(Grid(), algo, ("n_gen", 10), seed=1).pop
    assert len(np.unique(pop.get("X"), axis=0)) < len(pop)
    true = NonDominatedSorting().do(pop.get("F"), return_rank=True)[1]
    np.testing.assert_array_equal(pop.get("rank").astype(int), true)


def test_a_checkpoint_written_before_getstate_existed_loads_outside_the_loop(monkeypatch):
    # review of 9f3a2f7: __getstate__ drops _in_next from new pickles only; a checkpoint
    # taken in a callback by the code before it (the whole __dict__, _in_next=True) still
    # made ask/tell trust the cached archive after loading
    problem = get_problem("zdt1", n_var=4)
    with monkeypatch.context() as m:  # the pickling of the code before __getstate__
        m.setattr(NCMOWOA, "__getstate__", lambda self: self.__dict__.copy())
        m.delattr(NCMOWOA, "__setstate__", raising=False)
        blob = _checkpoint_in_a_callback(problem)
        assert dill.loads(blob).__dict__["_in_next"] is True
    algo = dill.loads(blob)
    assert "_in_next" not in algo.__dict__
    assert _ranks_an_edit_between_ask_and_tell(algo, problem)


def test_repr_of_an_instance_from_before_crowding_func_was_kept_does_not_claim_cd():
    # review of 9f3a2f7: an NCMOWOA(crowding_func="mnn") unpickled from before
    # _crowding_func existed showed as the default "cd" (the setting left out)
    old = NCMOWOA(pop_size=10, crowding_func="mnn")
    del old.__dict__["_crowding_func"]
    assert "crowding_func=" in repr(old)
    default = NCMOWOA(pop_size=10)
    del default.__dict__["_crowding_func"]
    assert repr(default) == "NCMOWOA(pop_size=10)"
