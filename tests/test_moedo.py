"""Tests of uavobs.algorithms.moedo: the EDO update by hand, and MOEDO as a pymoo algorithm."""

import math

import numpy as np
import pytest
from pymoo.core.termination import TerminateIfAny
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.termination.max_eval import MaximumFunctionCallTermination
from pymoo.termination.max_gen import MaximumGenerationTermination

from uavobs.algorithms.moedo import (
    MOEDO,
    draw_edo_random,
    edo_coefficients,
    edo_exploitation,
    edo_exploration,
    edo_step,
    max_iterations_from_termination,
)

# ---------------------------------------------------------------------------------------------
# The update, with injected draws, against hand computations
# ---------------------------------------------------------------------------------------------


def test_coefficients_by_hand():
    # f = -1/2, d = 1/4: a = 1/1024, b = -1/32, c = -1/8
    a, b, c = edo_coefficients(-0.5, 0.25)
    assert a == pytest.approx(1 / 1024, abs=0, rel=1e-15)
    assert b == pytest.approx(-1 / 32, abs=0, rel=1e-15)
    assert c == pytest.approx(-0.125, abs=0, rel=1e-15)


def test_exploitation_winner_branch_by_hand():
    # guide (0.2, 0.4), memoryless (0.6, 0.0): mu = (0.4, 0.2), sigma2 = (0.16, 0.04)
    # V = a (0.44, -0.04) + b (0.2, 0.4) with a = 1/1024, b = -1/32
    winners = np.array([[0.9, 0.9]])
    memoryless = np.array([[0.6, 0.0]])
    guide = np.array([0.2, 0.4])
    V = edo_exploitation(winners, memoryless, np.array([True]), guide, 1 / 1024, -1 / 32, [0.5])
    expected = [0.44 / 1024 - 0.2 / 32, -0.04 / 1024 - 0.4 / 32]
    np.testing.assert_allclose(V[0], expected, rtol=1e-12)


def test_exploitation_loser_branch_by_hand():
    # same mu, sigma2; phi = e^-1 so ln(phi) = -1: V = b (0.44, -0.04) - winners
    winners = np.array([[0.9, 0.3]])
    memoryless = np.array([[0.6, 0.0]])
    guide = np.array([0.2, 0.4])
    phi = np.array([math.exp(-1.0)])
    V = edo_exploitation(winners, memoryless, np.array([False]), guide, 1 / 1024, -1 / 32, phi)
    expected = [-0.44 / 32 - 0.9, 0.04 / 32 - 0.3]
    np.testing.assert_allclose(V[0], expected, rtol=1e-12)


def test_exploration_by_hand():
    # M = (0.5, 0.5), X_r1 = (0.8, 0.2), X_r2 = (0.4, 0.6), c = 0.3:
    # D1 = (-0.3, 0.3), D2 = (0.1, -0.1), Z1 = M - D1 + D2 = (0.9, 0.1),
    # Z2 = M - D2 + D1 = (0.1, 0.9); V = X + 0.3 Z1 + 0.7 Z2 - M = X + (-0.16, 0.16)
    X = np.array([[0.25, 0.75]])
    V = edo_exploration(
        X, np.array([0.5, 0.5]), np.array([[0.8, 0.2]]), np.array([[0.4, 0.6]]), 0.3
    )
    np.testing.assert_allclose(V[0], [0.09, 0.91], rtol=1e-12)
    # the closed form X + (2c - 1)(X_r1 - X_r2) of the same equations
    np.testing.assert_allclose(V[0], X[0] + (2 * 0.3 - 1) * np.array([0.4, -0.4]), rtol=1e-12)


def test_step_switch_guide_mean_and_clipping():
    winners = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.0], [0.9, 0.8]])
    memoryless = np.array([[0.1, 0.2], [0.6, 0.6], [0.5, 0.5], [0.0, 1.0]])
    is_winner = np.array([True, False, True, False])
    f, d = 0.8, 0.5
    alpha = np.array([0.1, 0.4, 0.6, 0.9])  # exploit, exploit, explore, explore
    phi = np.array([0.5, 0.25, 0.5, 0.5])
    partners = np.array([[1, 2], [0, 3], [3, 0], [1, 2]])
    xl, xu = np.zeros(2), np.ones(2)
    V = edo_step(winners, memoryless, is_winner, f, d, alpha, phi, partners, xl, xu)

    a, b, c = f**10, f**5, d * f
    guide = np.array([0.3, 0.2])  # mean of the first three rows
    mu0 = (guide + memoryless[0]) / 2
    row0 = a * (memoryless[0] - mu0**2) + b * guide
    mu1 = (guide + memoryless[1]) / 2
    row1 = b * (memoryless[1] - mu1**2) + np.log(0.25) * winners[1]
    row2 = winners[2] + (2 * c - 1) * (winners[3] - winners[0])
    row3 = winners[3] + (2 * c - 1) * (winners[1] - winners[2])
    expected = np.clip(np.array([row0, row1, row2, row3]), 0.0, 1.0)
    np.testing.assert_allclose(V, expected, rtol=1e-12, atol=1e-15)
    # the loser row was negative before clipping: clipping to the bound happened
    assert np.all(row1 < 0) and np.all(V[1] == 0.0)


def test_draws_ranges_and_distinct_partners():
    rng = np.random.default_rng(7)
    r = draw_edo_random(rng, 5)
    assert -1.0 <= r["f"] < 1.0
    assert np.all((r["alpha"] >= 0) & (r["alpha"] < 1))
    assert np.all((r["phi"] > 0) & (r["phi"] <= 1))
    for _ in range(200):
        p = draw_edo_random(rng, 3)["partners"]
        assert np.all(p[:, 0] != p[:, 1]) and p.min() >= 0 and p.max() <= 2


# ---------------------------------------------------------------------------------------------
# Tp from the termination
# ---------------------------------------------------------------------------------------------


def test_max_iterations_from_termination():
    assert max_iterations_from_termination(MaximumGenerationTermination(30), 50) == 29
    assert max_iterations_from_termination(MaximumFunctionCallTermination(25000), 100) == 249
    assert max_iterations_from_termination(MaximumFunctionCallTermination(1001), 100) == 10
    both = TerminateIfAny(MaximumGenerationTermination(40), MaximumFunctionCallTermination(1000))
    assert max_iterations_from_termination(both, 100) == 9
    assert max_iterations_from_termination(MaximumGenerationTermination(), 50) is None


def test_tp_from_minimize_and_explicit_and_error():
    res = minimize(get_problem("zdt1"), MOEDO(), ("n_gen", 30), seed=1)
    # 30 generations = the initial population + Tp = 29 EDO iterations
    assert res.algorithm.max_iter == 29 and res.algorithm.evaluator.n_eval == 30 * 50
    res = minimize(get_problem("zdt1"), MOEDO(pop_size=20), ("n_eval", 200), seed=1)
    assert res.algorithm.max_iter == 9 and res.algorithm.evaluator.n_eval == 200
    res = minimize(get_problem("zdt1"), MOEDO(n_iter=5), ("n_gen", 30), seed=1)
    assert res.algorithm.max_iter == 5
    with pytest.raises(ValueError, match="n_iter"):
        minimize(get_problem("zdt1"), MOEDO(), seed=1)  # pymoo's default termination
    with pytest.raises(ValueError, match="n_iter"):
        minimize(get_problem("zdt1"), MOEDO(), ("time", 1.0), seed=1)


def test_invalid_parameters():
    with pytest.raises(ValueError, match="variant"):
        MOEDO(variant="octave")
    with pytest.raises(ValueError, match="pop_size"):
        MOEDO(pop_size=1)
    with pytest.raises(ValueError, match="n_iter"):
        MOEDO(n_iter=0)


# ---------------------------------------------------------------------------------------------
# As a pymoo algorithm
# ---------------------------------------------------------------------------------------------


def test_same_seed_same_front_and_other_seed_differs():
    p = get_problem("zdt2")
    F1 = minimize(p, MOEDO(), ("n_gen", 30), seed=3).F
    F2 = minimize(p, MOEDO(), ("n_gen", 30), seed=3).F
    F3 = minimize(p, MOEDO(), ("n_gen", 30), seed=4).F
    np.testing.assert_array_equal(F1, F2)
    assert F1.shape != F3.shape or not np.array_equal(F1, F3)


def test_ask_and_tell_equals_minimize():
    p = get_problem("zdt3")
    ref = minimize(p, MOEDO(), ("n_gen", 12), seed=5).F
    alg = MOEDO()
    alg.setup(p, termination=("n_gen", 12), seed=5)
    while alg.has_next():
        pop = alg.ask()
        alg.evaluator.eval(p, pop)
        alg.tell(infills=pop)
    np.testing.assert_array_equal(alg.result().F, ref)


@pytest.mark.parametrize("variant", ["paper", "matlab"])
@pytest.mark.parametrize("extra", [5, -5])
def test_telling_another_number_of_infills_than_asked_is_a_clear_error(variant, extra):
    # each offspring becomes its slot's memoryless row: 20 infills for 10 slots were once
    # accepted and broke the next ask with a numpy broadcast error
    from pymoo.core.population import Population

    p = get_problem("zdt1", n_var=4)
    alg = MOEDO(pop_size=10, variant=variant)
    alg.setup(p, termination=("n_gen", 5), seed=1)
    pop = alg.ask()
    alg.evaluator.eval(p, pop)
    alg.tell(infills=pop)
    pop = alg.ask()
    if extra > 0:
        more = Population.new("X", np.random.default_rng(0).random((extra, 4)))
        pop = Population.merge(pop, more)
    else:
        pop = pop[:extra]
    alg.evaluator.eval(p, pop)
    with pytest.raises(
        ValueError,
        match=f"infills must be the 10 solutions ask\\(\\) gave, each evaluated, got {10 + extra}",
    ):
        alg.tell(infills=pop)


@pytest.mark.parametrize("variant", ["paper", "matlab"])
def test_results_within_bounds_and_first_front(variant):
    p = get_problem("zdt3")
    res = minimize(p, MOEDO(variant=variant), ("n_gen", 30), seed=2)
    for X in (res.X, res.pop.get("X")):
        assert np.all(X >= p.xl) and np.all(X <= p.xu)
    # opt is mutually non-dominated
    F = res.F
    dominated = [np.any(np.all(F <= f, axis=1) & np.any(F < f, axis=1)) for f in F]
    assert not any(dominated)
    assert res.algorithm.archive is None  # pymoo's own archive attribute is left alone


def test_paper_variant_winner_flags_mean_survival():
    p = get_problem("zdt1")
    alg = MOEDO(pop_size=20)
    alg.setup(p, termination=("n_gen", 5), seed=1)
    for _ in range(3):
        pop = alg.ask()
        alg.evaluator.eval(p, pop)
        alg.tell(infills=pop)
    off_X = alg.off.get("X")
    survived = [np.any(np.all(alg.pop.get("X") == x, axis=1)) for x in off_X]
    np.testing.assert_array_equal(alg.is_winner, survived)
    assert 0 < alg.is_winner.sum() < len(alg.is_winner)


def test_matlab_variant_runs_and_differs():
    p = get_problem("zdt1")
    paper = minimize(p, MOEDO(variant="paper"), ("n_gen", 30), seed=1)
    matlab = minimize(p, MOEDO(variant="matlab"), ("n_gen", 30), seed=1)
    assert matlab.F is not None and len(matlab.F) >= 1
    assert matlab.F.shape != paper.F.shape or not np.allclose(matlab.F, paper.F)
    alg = matlab.algorithm
    # the MATLAB population is the last offspring, unselected; the archive is separate
    np.testing.assert_array_equal(alg.pop.get("X"), alg.memoryless)
    assert len(alg.edo_archive) <= alg.pop_size


def test_zdt1_igd_at_25k_evaluations():
    # measured (pymoo IGD on 1000 front points, pop 100, 25,000 evaluations):
    # seeds 1, 2, 3 -> 0.004854, 0.004868, 0.004848; median 0.004854
    p = get_problem("zdt1")
    pf = p.pareto_front(n_pareto_points=1000)
    igd = [
        IGD(pf)(minimize(p, MOEDO(pop_size=100), ("n_eval", 25000), seed=s).F) for s in (1, 2, 3)
    ]
    assert np.median(igd) <= 2 * 0.004854


def test_feasible_on_bnh():
    res = minimize(get_problem("bnh"), MOEDO(pop_size=100), ("n_eval", 25000), seed=1)
    assert res.F is not None and np.all(res.CV <= 0.0)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # only the unmet target, not a crash, is the expected failure
    reason="MOEDO (paper variant) finds no feasible point on MW1 at 25k evaluations, pop 100, "
    "seed 1 (min CV 1.696; feasible in 1 of 11 seeds): EDO's exploitation moves collapse "
    "variables to the lower bound and the swarm stagnates",
)
def test_feasible_on_mw1():
    res = minimize(get_problem("mw1"), MOEDO(pop_size=100), ("n_eval", 25000), seed=1)
    assert res.F is not None and np.all(res.CV <= 0.0)


def test_any_problem_single_objective_and_constrained_small():
    res = minimize(get_problem("sphere"), MOEDO(), ("n_gen", 30), seed=1)
    assert res.F.shape[-1] == 1 and float(np.min(res.F)) < 0.5
    res = minimize(get_problem("srn"), MOEDO(), ("n_gen", 30), seed=1)
    assert res.F is not None and np.all(res.CV <= 0.0)


def test_dill_checkpoint_resume_equals_uninterrupted_and_history():
    dill = pytest.importorskip("dill")
    p = get_problem("zdt1")
    full = minimize(p, MOEDO(), ("n_gen", 15), seed=9, save_history=True)
    assert len(full.history) == 15

    alg = MOEDO()
    alg.setup(p, termination=("n_gen", 15), seed=9)
    for _ in range(6):
        alg.next()
    resumed = dill.loads(dill.dumps(alg))
    while resumed.has_next():
        resumed.next()
    np.testing.assert_array_equal(resumed.result().F, full.F)


def test_continuing_after_a_zero_iteration_horizon():
    """A run set up for Tp = 0 (n_gen 1) and then continued does not divide by Tp."""
    from pymoo.problems import get_problem

    problem = get_problem("zdt1", n_var=5)
    algo = MOEDO(pop_size=20)
    res = minimize(problem, algo, ("n_gen", 1), seed=1, copy_algorithm=False)
    assert algo.max_iter == 0 and len(res.F) > 0
    algo.termination = MaximumGenerationTermination(3)
    while algo.has_next():
        algo.next()
    assert algo.evaluator.n_eval == 3 * 20  # two more generations ran
    X = algo.pop.get("X")
    assert np.all(np.isfinite(X)) and np.all((X >= problem.xl) & (X <= problem.xu))


@pytest.mark.parametrize("variant", ["paper", "matlab"])
def test_eliminate_duplicates_keeps_the_winners_distinct(variant):
    """ZDT1 with 40 winners: clipping to the bounds makes copies that take over the paper
    variant's population by generation 3 (one distinct point); the option keeps it distinct."""
    from pymoo.problems import get_problem

    problem = get_problem("zdt1")
    runs = {
        ed: minimize(
            problem,
            MOEDO(pop_size=40, variant=variant, eliminate_duplicates=ed),
            ("n_gen", 11),
            seed=1,
        )
        for ed in (False, True)
    }
    source = "pop" if variant == "paper" else "edo_archive"
    n_distinct = {
        ed: len(np.unique(getattr(r.algorithm, source).get("X"), axis=0)) for ed, r in runs.items()
    }
    if variant == "paper":
        assert n_distinct[False] == 1  # the collapse the option is for
    assert n_distinct[True] == 40
    opt = runs[True].opt.get("X")
    assert len(np.unique(opt, axis=0)) == len(opt)


def test_eliminate_duplicates_copies_keep_their_originals_rank():
    # review: a copy that filled a place was ranked among the copies alone, so a copy of a
    # dominated point could be stored as rank 0 and lead the winners into EDO's guide
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.operators.repair.rounding import RoundingRepair
    from pymoo.operators.sampling.rnd import IntegerRandomSampling
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    class Grid(Problem):  # 16 distinct points for 20 winners: copies fill every generation
        def __init__(self):
            super().__init__(n_var=2, n_obj=2, xl=0, xu=3, vtype=int)

        def _evaluate(self, X, out, *args, **kwargs):
            out["F"] = np.column_stack([X[:, 0] + 0.1 * X[:, 1], 3 - X[:, 0] + 0.1 * X[:, 1]])

    class Check(Callback):
        def notify(self, algorithm):
            F = algorithm.pop.get("F")
            true = NonDominatedSorting().do(F, return_rank=True)[1]
            np.testing.assert_array_equal(algorithm.pop.get("rank").astype(int), true)
            assert np.all(np.diff(true) >= 0)  # winners best first

    for seed in (1, 2, 3):
        algo = MOEDO(
            pop_size=20,
            eliminate_duplicates=True,
            sampling=IntegerRandomSampling(),
            repair=RoundingRepair(),
        )
        minimize(Grid(), algo, ("n_gen", 10), seed=seed, callback=Check())
