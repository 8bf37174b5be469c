"""Tests of the constraint-aware MOPSO (Coello Coello, Pulido & Lechuga 2004)."""

import copy
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from uavobs.algorithms.mopso import (
    MOPSO,
    cube_labels,
    enforce_bounds,
    feasible_first_front,
    grid_bounds,
    hypercube_indices,
    hypercube_roulette,
    mopso_mutation,
    mutation_probability,
    pbest_replace,
    select_leaders,
    truncate_by_density,
)

# ---------------------------------------------------------------------------------------------
# grid
# ---------------------------------------------------------------------------------------------


def test_grid_and_hypercube_indices_hand_example():
    # three points, 3 divisions: width = range / (3 - 1), grid starts half a width below
    F = np.array([[0.0, 0.0], [1.0, 2.0], [0.5, 1.0]])
    lower, width = grid_bounds(F, 3)
    np.testing.assert_allclose(width, [0.5, 1.0])
    np.testing.assert_allclose(lower, [-0.25, -0.5])
    idx, inside = hypercube_indices(F, lower, width, 3)
    np.testing.assert_array_equal(idx, [[0, 0], [2, 2], [1, 1]])
    assert inside.all()
    # (0.26, 1.49): (0.51 / 0.5, 1.99 / 1) -> cell (1, 1); (1.3, 0) and (-0.3, 0) are outside
    idx, inside = hypercube_indices(
        np.array([[0.26, 1.49], [1.3, 0.0], [-0.3, 0.0]]), lower, width, 3
    )
    np.testing.assert_array_equal(idx[0], [1, 1])
    np.testing.assert_array_equal(inside, [True, False, False])


def test_degenerate_axis_puts_any_other_value_outside():
    F = np.array([[0.3, 1.0], [0.3, 2.0]])
    lower, width = grid_bounds(F, 30)
    assert width[0] > 0
    _, inside = hypercube_indices(np.array([[0.3, 1.5], [0.3001, 1.5]]), lower, width, 30)
    np.testing.assert_array_equal(inside, [True, False])


def test_cube_labels_group_equal_rows():
    labels = cube_labels(np.array([[1, 2], [0, 0], [1, 2], [3, 0]]))
    assert labels[0] == labels[2]
    assert len(set(labels.tolist())) == 3


# ---------------------------------------------------------------------------------------------
# leader selection
# ---------------------------------------------------------------------------------------------


def test_roulette_only_occupied_cubes_and_favours_sparse_ones():
    counts = np.array([0, 1, 4, 0, 2])
    rng = np.random.default_rng(12345)
    n = 70_000
    cubes = hypercube_roulette(counts, n, rng)
    assert set(np.unique(cubes).tolist()) == {1, 2, 4}
    freq = np.bincount(cubes, minlength=5) / n
    # fitness 10/1, 10/4, 10/2 -> probabilities 4/7, 1/7, 2/7
    np.testing.assert_allclose(freq[[1, 2, 4]], [4 / 7, 1 / 7, 2 / 7], atol=0.01)
    assert freq[1] > freq[4] > freq[2]


def test_select_leaders_uniform_inside_the_drawn_cube():
    # member 0 alone in cube 0, members 1..4 share cube 1
    labels = np.array([0, 1, 1, 1, 1])
    rng = np.random.default_rng(7)
    n = 50_000
    freq = np.bincount(select_leaders(labels, n, rng), minlength=5) / n
    # P(cube 0) = 1 / (1 + 1/4) = 0.8; each member of cube 1 gets 0.2 / 4
    np.testing.assert_allclose(freq, [0.8, 0.05, 0.05, 0.05, 0.05], atol=0.01)


# ---------------------------------------------------------------------------------------------
# repository truncation
# ---------------------------------------------------------------------------------------------


def _sequential_truncation_counts(counts, max_size):
    """Remove one member of a most crowded cube at a time (the paper's rule)."""
    counts = list(counts)
    while sum(counts) > max_size:
        counts[int(np.argmax(counts))] -= 1
    return sorted(counts)


def test_truncation_hand_example():
    labels = np.array([0, 0, 0, 0, 0, 1, 2, 2])
    keep = truncate_by_density(labels, 4, np.random.default_rng(0))
    kept = np.bincount(labels[keep], minlength=3)
    assert keep.sum() == 4
    assert kept[1] == 1  # the sparsest cube is untouched
    assert sorted(kept.tolist()) == [1, 1, 2]


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.integers(min_value=1, max_value=12), min_size=1, max_size=15),
    st.integers(min_value=1, max_value=60),
    st.integers(min_value=0, max_value=2**32 - 1),
)
def test_truncation_equals_sequential_removal_from_most_crowded(counts, max_size, seed):
    labels = np.repeat(np.arange(len(counts)), counts)
    keep = truncate_by_density(labels, max_size, np.random.default_rng(seed))
    kept = np.bincount(labels[keep], minlength=len(counts))
    assert keep.sum() == min(max_size, len(labels))
    assert sorted(kept.tolist()) == _sequential_truncation_counts(counts, max_size)
    assert np.all(kept <= counts)


# ---------------------------------------------------------------------------------------------
# pbest rule
# ---------------------------------------------------------------------------------------------


def test_pbest_rule_dominance():
    rng = np.random.default_rng(0)
    F_pb = np.array([[1.0, 1.0], [1.0, 1.0]])
    F_new = np.array([[0.5, 1.0], [2.0, 1.0]])  # dominates / is dominated
    zero = np.zeros(2)
    np.testing.assert_array_equal(pbest_replace(F_new, zero, F_pb, zero, rng), [True, False])


def test_pbest_rule_incomparable_is_a_fair_coin():
    n = 20_000
    F_pb = np.tile([1.0, 0.0], (n, 1))
    F_new = np.tile([0.0, 1.0], (n, 1))
    zero = np.zeros(n)
    share = pbest_replace(F_new, zero, F_pb, zero, np.random.default_rng(42)).mean()
    assert abs(share - 0.5) < 0.015


def test_pbest_rule_feasibility_first():
    rng = np.random.default_rng(0)
    F_good, F_bad = np.array([[0.0, 0.0]]), np.array([[5.0, 5.0]])
    # feasible new beats infeasible pbest, even with worse F
    assert pbest_replace(F_bad, [0.0], F_good, [1.0], rng)[0]
    # infeasible new never beats a feasible pbest, even with better F
    assert not pbest_replace(F_good, [0.5], F_bad, [0.0], rng)[0]
    # both infeasible: the smaller violation wins whatever F says
    assert pbest_replace(F_bad, [0.1], F_good, [0.2], rng)[0]
    assert not pbest_replace(F_good, [0.3], F_bad, [0.2], rng)[0]


# ---------------------------------------------------------------------------------------------
# moves
# ---------------------------------------------------------------------------------------------


def test_bound_handling_clips_and_flips_velocity():
    xl, xu = np.zeros(3), np.ones(3)
    X = np.array([[-0.5, 0.5, 1.2]])
    V = np.array([[-1.0, 0.3, 0.4]])
    Xc, Vc = enforce_bounds(X, V, xl, xu)
    np.testing.assert_array_equal(Xc, [[0.0, 0.5, 1.0]])
    np.testing.assert_array_equal(Vc, [[1.0, 0.3, -0.4]])
    Xk, Vk = enforce_bounds(X, V, xl, xu, "clip")
    np.testing.assert_array_equal(Xk, [[0.0, 0.5, 1.0]])
    np.testing.assert_array_equal(Vk, V)
    with pytest.raises(ValueError, match="bound_handling"):
        MOPSO(bound_handling="reflect")


def test_mutation_schedule_hand_values():
    # T = 100 iterations, pM = 0.5: mutation lives for t < 50
    assert mutation_probability(0, 100, 0.5) == 1.0
    assert mutation_probability(25, 100, 0.5) == pytest.approx(0.5**1.5)
    assert mutation_probability(50, 100, 0.5) == 0.0
    assert mutation_probability(0, 100, 0.0) == 0.0


def test_mutation_changes_one_variable_within_its_range():
    rng = np.random.default_rng(3)
    xl, xu = np.zeros(4), np.full(4, 2.0)
    X = np.full((2000, 4), 1.0)
    t, T, pm = 25, 100, 0.5
    p = mutation_probability(t, T, pm)
    Xm = mopso_mutation(X, xl, xu, t, T, pm, rng)
    changed = Xm != X
    assert changed.sum(axis=1).max() == 1  # one variable per mutated particle
    assert abs(changed.any(axis=1).mean() - p) < 0.03
    r = p * 2.0  # half-width of the mutation range
    assert np.all(np.abs(Xm - X) <= r + 1e-12)
    # at t = 0 the whole range of a variable is reachable
    X0 = mopso_mutation(X, xl, xu, 0, T, pm, rng)
    assert X0.min() < 0.05 and X0.max() > 1.95
    # after t = T * pM nothing changes
    np.testing.assert_array_equal(mopso_mutation(X, xl, xu, 50, T, pm, rng), X)


# ---------------------------------------------------------------------------------------------
# repository
# ---------------------------------------------------------------------------------------------


def test_feasible_first_front_rules():
    F = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 1.0], [3.0, 3.0], [2.0, 1.0]])
    CV = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    # the infeasible ideal point is ignored; the duplicate keeps its newest copy (index 4)
    np.testing.assert_array_equal(feasible_first_front(F, CV), [1, 4])
    CV = np.array([0.5, 0.2, 0.2, 0.2, 0.9])
    np.testing.assert_array_equal(feasible_first_front(F, CV, "min_cv"), [1, 2])
    # the (CV, F) front keeps the least-violating points and the trade-off at index 0
    np.testing.assert_array_equal(feasible_first_front(F, CV, "cv_front"), [0, 1, 2])


def _batch(rng, n, n_obj, p_infeasible):
    F = rng.random((n, n_obj))
    CV = np.where(rng.random(n) < p_infeasible, rng.random(n), 0.0)
    return Population.new(X=rng.random((n, 2)), F=F, CV=CV[:, None])


@settings(max_examples=60, deadline=None)
@given(
    st.integers(min_value=0, max_value=2**32 - 1),
    st.integers(min_value=1, max_value=25),
    st.integers(min_value=2, max_value=3),
    st.sampled_from([0.0, 0.5, 1.0]),
    st.sampled_from(["min_cv", "cv_front"]),
)
def test_repository_stays_non_dominated_and_bounded(seed, max_size, n_obj, p_inf, rule):
    rng = np.random.default_rng(seed)
    alg = MOPSO(repository_size=max_size, n_divisions=5, infeasible_repository=rule)
    alg.random_state = rng
    seen_feasible = False
    for _ in range(6):
        batch = _batch(rng, 20, n_obj, p_inf)
        seen_feasible |= bool((batch.get("CV") <= 0).any())
        alg._update_repository(batch)
        F, CV = alg.repository.get("F", "CV")
        assert 1 <= len(F) <= max_size
        assert len(np.unique(np.column_stack([F, CV]), axis=0)) == len(F)
        if seen_feasible:
            assert np.all(CV <= 0)
            assert len(NonDominatedSorting().do(F, only_non_dominated_front=True)) == len(F)
        elif rule == "min_cv":
            assert np.all(CV == CV.min())
        _, inside = hypercube_indices(F, alg.grid_lower, alg.grid_width, alg.n_divisions)
        assert inside.all()
        assert len(alg.repository_labels) == len(F)


def test_repository_is_the_exact_front_when_it_fits():
    rng = np.random.default_rng(5)
    alg = MOPSO(repository_size=10_000)
    alg.random_state = rng
    batches = [_batch(rng, 30, 2, 0.3) for _ in range(4)]
    for b in batches:
        alg._update_repository(b)
    every = Population.merge(*batches)
    F, CV = every.get("F", "CV")
    expected = np.sort(F[feasible_first_front(F, CV)], axis=0)
    np.testing.assert_array_equal(np.sort(alg.repository.get("F"), axis=0), expected)


# ---------------------------------------------------------------------------------------------
# the algorithm in pymoo
# ---------------------------------------------------------------------------------------------


def test_iteration_horizon_from_termination_or_n_iter():
    zdt1 = get_problem("zdt1")
    alg = MOPSO(pop_size=50)
    alg.setup(zdt1, termination=("n_gen", 30))
    assert alg.max_iter == 29
    alg = MOPSO(pop_size=50)
    alg.setup(zdt1, termination=("n_eval", 1010))
    assert alg.max_iter == 20  # ceil(1010 / 50) - 1
    res = minimize(zdt1, MOPSO(pop_size=10, n_iter=7), seed=1)
    assert res.algorithm.max_iter == 7
    assert res.algorithm.evaluator.n_eval == 80  # the initial swarm + 7 flights
    with pytest.raises(ValueError, match="number of iterations"):
        minimize(zdt1, MOPSO(), ("time", "00:00:05"), seed=1)


def test_same_seed_same_front_and_ask_and_tell():
    problem = get_problem("zdt2")
    a = minimize(problem, MOPSO(), ("n_gen", 30), seed=1)
    b = minimize(problem, MOPSO(), ("n_gen", 30), seed=1)
    c = minimize(problem, MOPSO(), ("n_gen", 30), seed=2)
    np.testing.assert_array_equal(a.F, b.F)
    assert a.F.shape != c.F.shape or not np.array_equal(a.F, c.F)

    alg = MOPSO()
    alg.setup(problem, termination=("n_gen", 30), seed=1)
    while alg.has_next():
        pop = alg.ask()
        alg.evaluator.eval(problem, pop)
        alg.tell(infills=pop)
    np.testing.assert_array_equal(alg.result().F, a.F)
    # the repository is the result and pymoo's archive is untouched
    assert alg.archive is None
    np.testing.assert_array_equal(alg.opt.get("F"), alg.repository.get("F"))

    # telling a fresh Population built from the asked X (no velocities on it) works too
    alg = MOPSO()
    alg.setup(problem, termination=("n_gen", 30), seed=1)
    while alg.has_next():
        fresh = Population.new(X=alg.ask().get("X"))
        alg.evaluator.eval(problem, fresh)
        alg.tell(infills=fresh)
    np.testing.assert_array_equal(alg.result().F, a.F)


def test_checkpoint_resumes_to_the_same_result():
    problem = get_problem("zdt1")
    full = minimize(problem, MOPSO(), ("n_gen", 20), seed=3)
    alg = MOPSO()
    alg.setup(problem, termination=("n_gen", 20), seed=3)
    for _ in range(8):
        alg.next()
    resumed = copy.deepcopy(alg)
    while resumed.has_next():
        resumed.next()
    np.testing.assert_array_equal(resumed.result().F, full.F)


class _AlwaysInfeasible(Problem):
    """Two objectives, one constraint g = 0.1 + (x0 − 0.7)² > 0 that is never satisfied."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1.0 - X[:, 0] + X[:, 1]])
        out["G"] = 0.1 + (X[:, 0] - 0.7) ** 2


def test_least_infeasible_when_nothing_is_feasible():
    res = minimize(
        _AlwaysInfeasible(), MOPSO(), ("n_gen", 40), seed=1, return_least_infeasible=True
    )
    assert res.X.shape == (1, 2)  # one least-violating solution is reported
    assert res.CV[0, 0] == pytest.approx(0.1, abs=1e-4)
    assert abs(res.X[0, 0] - 0.7) < 0.01


def test_bnh_feasible_front():
    res = minimize(get_problem("bnh"), MOPSO(pop_size=100), ("n_gen", 250), seed=1)
    assert res.F is not None and len(res.F) > 10
    assert np.all(res.CV <= 0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_mw1_feasible_with_cv_front(seed):
    alg = MOPSO(pop_size=100, infeasible_repository="cv_front")
    res = minimize(get_problem("mw1"), alg, ("n_gen", 250), seed=seed)
    assert res.F is not None and np.all(res.CV <= 0)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # only the unmet target, not a crash, is the expected failure
    reason="with the strict 'min_cv' repository one leader collapses the swarm on MW1; "
    "no feasible solution in seeds 1-10 at 25k evaluations",
)
def test_mw1_feasible_with_default_min_cv():
    res = minimize(get_problem("mw1"), MOPSO(pop_size=100), ("n_gen", 250), seed=1)
    assert res.F is not None and np.all(res.CV <= 0)


def _zdt1_igd(seeds=(1, 2, 3)):
    problem = get_problem("zdt1")
    # pareto_front caches its first answer, so ask for the 1000 points explicitly and once
    igd = IGD(problem.pareto_front(n_pareto_points=1000))
    start = time.perf_counter()
    values = [igd(minimize(problem, MOPSO(pop_size=100), ("n_gen", 250), seed=s).F) for s in seeds]
    return np.array(values), time.perf_counter() - start


@pytest.fixture(scope="module")
def zdt1_igd():
    return _zdt1_igd()


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # only the unmet target, not a crash, is the expected failure
    reason="measured median IGD 0.024 (0.0239, 0.0227, 0.0240): the paper's velocity "
    "reversal at the bounds slows convergence to ZDT1's optimum on x_i = 0 (repository "
    "median g-1 0.047, against 0.0098 when clipping keeps the velocity); the authors' "
    "C-code details reach 0.019 at best, only clip-and-keep-velocity 0.008 "
    "(benchmarks/results/mopso_audit.txt); a MOPSO written without our code gives 0.0248 "
    "over 11 seeds against ours 0.0239, rank-sum p = 0.16 "
    "(benchmarks/results/mopso_independent.txt)",
)
def test_zdt1_median_igd_target(zdt1_igd):
    values, _ = zdt1_igd
    assert np.median(values) <= 0.01


def test_zdt1_with_clipping_that_keeps_the_velocity():
    # not the published rule (bound_handling="clip"): measured 0.0071, 0.0081, 0.0080
    problem = get_problem("zdt1")
    igd = IGD(problem.pareto_front(n_pareto_points=1000))
    values = [
        igd(minimize(problem, MOPSO(pop_size=100, bound_handling="clip"), ("n_gen", 250), seed=s).F)
        for s in (1, 2, 3)
    ]
    assert np.median(values) <= 0.01, values


def test_zdt1_median_igd_regression(zdt1_igd):
    # guards the measured level (0.024) while the 0.01 target above is unmet
    values, seconds = zdt1_igd
    assert np.median(values) <= 0.03
    assert seconds < 60
