"""uavobs with the rest of pymoo: pymoo's other algorithms as step solvers, and uavobs's
algorithms on problems unlike the paper's (infinite bounds, NaN objectives, mixed variables)."""

import warnings

import numpy as np
import pytest
from conftest import step_state
from pymoo.algorithms.moo.cmopso import CMOPSO
from pymoo.algorithms.moo.dnsga2 import DNSGA2
from pymoo.algorithms.moo.moead import MOEAD
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.moo.sms import SMSEMOA
from pymoo.algorithms.moo.spea2 import SPEA2
from pymoo.core.problem import ElementwiseProblem, Problem
from pymoo.core.variable import Choice, Integer, Real
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.termination.default import DefaultMultiObjectiveTermination
from pymoo.util.ref_dirs import get_reference_directions

from uavobs import Scenario
from uavobs.algorithms import MOEDO, MOPSO, NCMOWOA
from uavobs.algorithms._survival import CrowdingDistance, NonDominatedFronts
from uavobs.algorithms.ncmowoa import archive_rank, ncmowoa_arrays
from uavobs.decision import TopsisCritic
from uavobs.experiments import cells_for
from uavobs.planners import ParetoPlanner, feasible_front


def _dominated(F: np.ndarray, by: np.ndarray) -> np.ndarray:
    """Rows of F strictly dominated by some row of ``by``."""
    le = (by[None, :, :] <= F[:, None, :]).all(axis=2)
    lt = (by[None, :, :] < F[:, None, :]).any(axis=2)
    return (le & lt).any(axis=1)


def test_plan_front_keeps_feasible_members_of_a_mixed_optimum():
    # pymoo's MOPSO_CD (the registry's mopso_cd) ranks its archive by F alone, so its opt mixes
    # feasible and infeasible points; the plan's front came from the last swarm instead
    sc = Scenario.paper()
    state = step_state(sc)
    planner = ParetoPlanner("mopso_cd", "mmd", pop_size=20, n_iter=10)
    algo = planner.solve(planner.problem(state), state.algorithm_seed, sc)
    feas = algo.opt.get("FEAS")[:, 0]
    assert feas.any() and not feas.all()  # the case this test is about
    plan = planner.plan(state)
    assert plan.feasible
    # every feasible archive member that no feasible point found dominates is in the front
    # the pick is made from (it came from the last swarm alone: 17 of the archive's 120)
    X, F, CV = (np.vstack([algo.opt.get(k), algo.pop.get(k)]) for k in ("X", "F", "CV"))
    ok = CV[:, 0] <= 0.0
    Xo, Fo = algo.opt.get("X")[feas], algo.opt.get("F")[feas]
    best = ~_dominated(Fo, F[ok])
    assert best.sum() > len(plan.front_X) / 2
    front = {tuple(x) for x in plan.front_X}
    assert all(tuple(x) in front for x in Xo[best])
    # and the front lists each control once (copies weigh in CRITIC's statistics)
    assert len(np.unique(plan.front_X, axis=0)) == len(plan.front_X)


def test_pymoo_cmopso_is_not_reproducible():
    # pymoo 0.6.2: CMOPSO's elite archive truncates through SurvivalTruncation, which calls
    # the survival without random_state, so pymoo draws from a fresh unseeded generator.
    # When pymoo fixes it this test fails: drop the warning then
    runs = [
        minimize(get_problem("zdt1"), CMOPSO(pop_size=20), ("n_gen", 15), seed=1).F
        for _ in range(4)
    ]
    assert len({F.tobytes() for F in runs}) > 1


def test_planner_warns_about_cmopso():
    with pytest.warns(UserWarning, match="CMOPSO.*not reproducible"):
        ParetoPlanner(CMOPSO(pop_size=10), "mmd")


def test_no_warning_for_a_seeded_algorithm():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ParetoPlanner(SMSEMOA(pop_size=10), "mmd")
        ParetoPlanner("mopso_cd", "mmd")


def _unconstrained_only():
    rd = get_reference_directions("uniform", 2, n_partitions=9)
    yield MOEAD(ref_dirs=rd, n_neighbors=5)
    yield DNSGA2(pop_size=10)


@pytest.mark.parametrize("algorithm", list(_unconstrained_only()), ids=lambda a: type(a).__name__)
def test_planner_refuses_an_algorithm_without_constraint_handling(algorithm):
    # pymoo refuses a constrained problem only by an `assert` in setup (an AssertionError deep
    # in pymoo at the first step; gone under python -O, where the barrier is ignored)
    name = type(algorithm).__name__
    with pytest.raises(ValueError, match=f"{name}.*constraint"):
        ParetoPlanner(algorithm, "separation")


def test_sweep_refuses_it_when_the_cells_are_built():
    rd = get_reference_directions("uniform", 2, n_partitions=9)
    spec = {"kind": "pareto", "algorithm": MOEAD(ref_dirs=rd), "objective": "mmd"}
    with pytest.raises(ValueError, match="MOEAD.*constraint"):
        cells_for({"paper": Scenario.paper()}, {"moead": spec}, [0], steps=2)


def test_other_pymoo_algorithms_still_accepted():
    from pymoo.algorithms.moo.sms import SMSEMOA

    assert ParetoPlanner(SMSEMOA(pop_size=10), "mmd").algorithm == "SMSEMOA"


class Sphere2(Problem):
    def __init__(self, xl, xu):
        super().__init__(n_var=2, n_obj=2, xl=xl, xu=xu)
        self.seen = []

    def _evaluate(self, X, out, *args, **kwargs):
        self.seen.append(np.array(X, dtype=float))
        out["F"] = np.column_stack([(X**2).sum(1), ((X - 2) ** 2).sum(1)])


INF = (np.full(2, -np.inf), np.full(2, np.inf))


@pytest.mark.filterwarnings(
    "ignore:invalid value encountered in add:RuntimeWarning"
)  # pymoo's sampling
@pytest.mark.parametrize("cls", [NCMOWOA, MOEDO])
def test_infinite_bounds_with_the_default_sampling_are_refused(cls):
    # FloatRandomSampling draws xl + (xu - xl) * U: NaN for infinite bounds. NCMOWOA ran on and
    # returned res.X = [[nan, nan]] without a word; MOEDO evaluated the NaN start and then
    # blamed its exploitation move (FloatingPointError at generation 2)
    problem = Sphere2(*INF)
    with pytest.raises(ValueError, match="non-finite"):
        minimize(problem, cls(pop_size=10), ("n_gen", 3), seed=1)
    assert problem.seen == []  # nothing evaluated


@pytest.mark.filterwarnings(
    "ignore:invalid value encountered in add:RuntimeWarning"
)  # pymoo's sampling
def test_array_engine_refuses_infinite_bounds_too():
    with pytest.raises(ValueError, match="non-finite"):
        ncmowoa_arrays(Sphere2(*INF), pop_size=10, n_iter=2, seed=1)


def test_a_finite_start_under_infinite_bounds_still_runs():
    start = np.random.default_rng(0).uniform(-1, 1, (10, 2))
    res = minimize(Sphere2(*INF), NCMOWOA(pop_size=10, sampling=start), ("n_gen", 3), seed=1)
    assert np.all(np.isfinite(res.F))
    res = minimize(Sphere2(None, None), NCMOWOA(pop_size=10), ("n_gen", 3), seed=1)
    assert np.all(np.isfinite(res.F))  # no bounds: pymoo samples U(0, 1), as before


class HolesZDT1(Problem):
    """ZDT1 (3 variables) whose F is undefined (NaN) where x3 > 0.7."""

    def __init__(self):
        super().__init__(n_var=3, n_obj=2, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        g = 1 + 9 * X[:, 1:].mean(axis=1)
        F = np.column_stack([X[:, 0], g * (1 - np.sqrt(X[:, 0] / g))])
        F[X[:, 2] > 0.7] = np.nan
        out["F"] = F


def test_archive_rank_skips_nan_rows():
    # moocore ranks a NaN row first when it comes first: it was the optimum and the leader
    X = np.array([[0.5, 0.5], [0.1, 0.2], [0.9, 0.3]])
    F = np.array([[np.nan, np.nan], [0.1, 0.9], [0.9, 0.1]])
    cv, feas = np.zeros(3), np.ones(3, dtype=bool)
    opt, leader = archive_rank(X, F, cv, feas, NonDominatedFronts(), CrowdingDistance())
    assert sorted(opt.tolist()) == [1, 2]
    assert np.all(np.isfinite(leader))
    # the infeasible-leader branch ranks the defined rows too
    opt, leader = archive_rank(X, F, np.ones(3), ~feas, NonDominatedFronts(), CrowdingDistance())
    assert opt.tolist() != [0] and np.all(np.isfinite(leader))


@pytest.mark.parametrize("cls", [NCMOWOA, MOEDO])
def test_no_nan_optimum(cls):
    # seeds 2, 3, 4, 5, 7, 9, 10 of 1-10 reported a NaN optimum (res.F) for both algorithms
    for seed in (2, 3, 4):
        res = minimize(HolesZDT1(), cls(pop_size=20), ("n_gen", 21), seed=seed)
        assert res.F is not None and np.all(np.isfinite(res.F)), seed


class Mixed(ElementwiseProblem):
    def __init__(self):
        variables = {"x": Real(bounds=(0, 1)), "n": Integer(bounds=(0, 5)),
                     "c": Choice(options=["a", "b"])}  # fmt: skip
        super().__init__(vars=variables, n_obj=2)

    def _evaluate(self, X, out, *args, **kwargs):
        v = X["x"] + X["n"] + (X["c"] == "b")
        out["F"] = [v, (v - 3) ** 2]


@pytest.mark.parametrize("cls", [NCMOWOA, MOPSO, MOEDO])
def test_mixed_variables_refused(cls):
    # before: TypeError "'>=' not supported between instances of 'dict' and 'dict'" from
    # pymoo's sampling (NCMOWOA, MOEDO) or "ufunc 'isfinite' not supported" (MOPSO)
    with pytest.raises(TypeError, match=f"{cls.__name__}.*mixed variables.*MixedVariableGA"):
        minimize(Mixed(), cls(pop_size=10), ("n_gen", 3), seed=1)


def test_array_engine_refuses_mixed_variables_too():
    with pytest.raises(TypeError, match="mixed variables"):
        ncmowoa_arrays(Mixed(), pop_size=10, n_iter=2, seed=1)


def test_pymoo_constructors_drop_a_given_termination():
    for cls in (NSGA2, SPEA2):
        assert isinstance(cls(pop_size=10, termination=("n_gen", 3)).termination,
                          DefaultMultiObjectiveTermination)  # fmt: skip


def test_topsis_counts_a_repeated_point():
    F = np.array([[0.0, 1.0, 0.4], [0.3, 0.5, 0.9], [0.6, 0.2, 0.1], [1.0, 0.0, 0.7]])
    assert TopsisCritic().do(F) == 2
    assert TopsisCritic().do(np.vstack([F, F[[0]] * np.ones((3, 1))])) == 0


@pytest.mark.parametrize("name", ["ncmowoa", "mopso", "nsga2", "moedo", "nsga3"])
def test_an_all_feasible_optimum_is_picked_from_as_before(name):
    # the paper's algorithms: the plan's front is the feasible first front of the optimum
    sc = Scenario.paper()
    state = step_state(sc)
    planner = ParetoPlanner(name, "mmd", pop_size=20, n_iter=8)
    algo = planner.solve(planner.problem(state), state.algorithm_seed, sc)
    assert bool(np.all(algo.opt.get("FEAS")))
    Xo, Fo, feasible = feasible_front(*(algo.opt.get(k) for k in ("X", "F", "G")))
    plan = planner.plan(state)
    assert feasible and plan.feasible
    np.testing.assert_array_equal(plan.front_X, Xo)
    np.testing.assert_array_equal(plan.front_F, Fo)


class NamedReals(Problem):
    """A real-vector problem that also names its variables (all Real, bounds as vectors):
    pymoo's NSGA2 runs it as a vector problem, and so did NCMOWOA, MOPSO and MOEDO."""

    def __init__(self):
        variables = {"a": Real(bounds=(0, 1)), "b": Real(bounds=(0, 1))}
        super().__init__(vars=variables, n_obj=2, xl=np.zeros(2), xu=np.ones(2))

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1 - X[:, 0] + X[:, 1] ** 2])


@pytest.mark.parametrize("cls", [NCMOWOA, MOPSO, MOEDO])
def test_named_real_variables_with_bound_vectors_still_run(cls):
    # found by review: refused as "mixed variables (Real)", though nothing in it is mixed
    res = minimize(NamedReals(), cls(pop_size=10), ("n_gen", 3), seed=1)
    assert res.F is not None and np.all(np.isfinite(res.F))
    assert ncmowoa_arrays(NamedReals(), pop_size=10, n_iter=2, seed=1).F.shape[1] == 2


class Line(Problem):
    def __init__(self, n_var):
        super().__init__(n_var=n_var, n_obj=2, xl=-2.0, xu=2.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([(X**2).sum(1), ((X - 1) ** 2).sum(1)])


@pytest.mark.parametrize("cls", [NCMOWOA, MOPSO, MOEDO])
@pytest.mark.parametrize("n_var, shape", [(3, (12, 2)), (1, (10,))])
def test_a_sampling_array_of_another_width_is_refused_by_name(cls, n_var, shape):
    # found by review: pymoo's bare "Input dimension 2 are not equal to n_var 3!"
    # AssertionError at the first evaluation (gone under python -O), and MOPSO, which fills
    # the swarm up to pop_size, numpy's "inhomogeneous shape" ValueError
    sampling = np.zeros(shape)
    with pytest.raises(ValueError, match=rf"^sampling: {cls.__name__} needs .*n_var = {n_var}"):
        minimize(Line(n_var), cls(pop_size=10, sampling=sampling), ("n_gen", 3), seed=1)
    with pytest.raises(ValueError, match=r"^sampling: NCMOWOA needs"):
        ncmowoa_arrays(Line(n_var), pop_size=10, n_iter=2, seed=1, sampling=sampling)


def test_mopso_refuses_a_non_finite_start_as_the_others_do():
    # found by review: a NaN row of a sampling array flew as a NaN particle for the whole
    # run (NaN velocity, NaN position), evaluated at every generation
    problem = Line(3)
    sampling = np.random.default_rng(0).random((10, 3))
    sampling[4, 1] = np.nan
    for cls in (NCMOWOA, MOPSO, MOEDO):
        with pytest.raises(ValueError, match=rf"^{cls.__name__}: .*non-finite.*row 4 of 10"):
            minimize(problem, cls(pop_size=10, sampling=sampling), ("n_gen", 3), seed=1)
