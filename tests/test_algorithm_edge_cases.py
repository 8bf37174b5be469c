"""Our algorithms on the awkward inputs a pymoo user meets: undefined values, short initial
samplings, all-infeasible problems, more objectives than the paper's two, bad parameters."""

import math
import warnings

import numpy as np
import pytest
from conftest import same_tie_order
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.operators.repair.rounding import RoundingRepair
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs.algorithms import MOEDO, MOPSO, NCMOWOA, get_algorithm
from uavobs.algorithms.mopso import feasible_first_front, pbest_replace
from uavobs.algorithms.ncmowoa import ncmowoa_arrays

OURS = (NCMOWOA, MOPSO, MOEDO)


class PartlyUndefined(Problem):
    """Feasible for x0 >= 0.5; the constraint (and f2) are NaN on the strip x1 > 0.7."""

    def __init__(self, nan_in: str = "G") -> None:
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)
        self.nan_in = nan_in

    def _evaluate(self, x, out, *args, **kwargs):
        strip = x[:, 1] > 0.7
        f2 = 1.0 - x[:, 0] + x[:, 1]
        g = 0.5 - x[:, 0]
        out["F"] = np.column_stack(
            [x[:, 0], np.where(strip, np.nan, f2) if self.nan_in == "F" else f2]
        )
        out["G"] = np.where(strip, np.nan, g) if self.nan_in == "G" else g


class AllInfeasible(Problem):
    def __init__(self) -> None:
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = np.column_stack([x[:, 0], 1.0 - x[:, 0]])
        out["G"] = 5.0 + x[:, 1]


@pytest.mark.parametrize("nan_in", ["G", "F"])
@pytest.mark.parametrize("rule", ["min_cv", "cv_front"])
def test_mopso_keeps_undefined_solutions_out_of_its_repository(nan_in, rule):
    res = minimize(
        PartlyUndefined(nan_in),
        MOPSO(pop_size=20, infeasible_repository=rule),
        ("n_gen", 15),
        seed=1,
    )
    algo = res.algorithm
    F, CV = algo.repository.get("F", "CV")
    assert len(F) > 0 and np.all(np.isfinite(F)) and not np.any(np.isnan(CV))
    # the defined part of the box has feasible points, and they are what is reported
    assert np.all(res.CV <= 0.0) and np.all(res.X[:, 0] >= 0.5) and np.all(res.X[:, 1] <= 0.7)


def test_mopso_repository_rules_on_undefined_values():
    F = np.array([[0.0, 1.0], [1.0, 0.0], [np.nan, 0.0], [0.5, np.inf]])
    CV = np.array([0.3, np.nan, 0.1, 0.1])
    # row 2 has a NaN objective, row 3 an infinite one, row 1 a NaN violation: only row 0 counts
    np.testing.assert_array_equal(feasible_first_front(F, CV, "min_cv"), [0])
    np.testing.assert_array_equal(feasible_first_front(F, CV, "cv_front"), [0])
    assert len(feasible_first_front(F[1:], CV[1:])) == 0
    rng = np.random.default_rng(0)
    # a defined position replaces an undefined personal best; an undefined one never replaces
    rep = pbest_replace(
        np.array([[0.0, 0.0], [np.nan, 0.0], [np.nan, 0.0]]),
        np.array([0.0, 0.0, 0.0]),
        np.array([[np.nan, 1.0], [5.0, 5.0], [np.nan, 1.0]]),
        np.array([0.0, 9.0, 0.0]),
        rng,
    )
    np.testing.assert_array_equal(rep, [True, False, False])


def test_mopso_with_every_evaluation_undefined_reports_nothing():
    class Undefined(AllInfeasible):
        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = np.full((len(x), 2), np.nan)
            out["G"] = np.full((len(x), 1), np.nan)

    res = minimize(Undefined(), MOPSO(pop_size=10), ("n_gen", 5), seed=1)
    assert res.X is None and len(res.algorithm.repository) == 0
    assert np.all((res.pop.get("X") >= 0.0) & (res.pop.get("X") <= 1.0))


@pytest.mark.parametrize("cls", OURS)
def test_least_infeasible_result_is_one_point_as_in_nsga2(cls):
    res = minimize(
        AllInfeasible(), cls(pop_size=10), ("n_gen", 4), seed=1, return_least_infeasible=True
    )
    assert len(res.opt) == 1 and res.X.shape == (1, 2) and res.CV.shape == (1, 1)
    # it is the least violating point the run evaluated (G = 5 + x1, so x1 -> 0)
    assert res.CV[0, 0] == pytest.approx(5.0 + res.X[0, 1])
    assert res.CV[0, 0] == res.algorithm.pop.get("CV").min()


@pytest.mark.parametrize("cls", OURS)
def test_explicit_n_iter_without_termination_stops_after_tp_iterations(cls):
    res = minimize(get_problem("zdt1", n_var=3), cls(pop_size=10, n_iter=5), seed=1)
    assert res.algorithm.evaluator.n_eval == 60  # the initial 10 and 5 iterations of 10


@pytest.mark.parametrize("variant", ["paper", "matlab"])
@pytest.mark.parametrize("n_rows", [7, 15])
def test_moedo_accepts_an_initial_sampling_of_any_size(variant, n_rows):
    problem = get_problem("zdt1", n_var=3)
    X0 = np.random.default_rng(0).random((n_rows, 3))
    res = minimize(problem, MOEDO(pop_size=10, variant=variant, sampling=X0), ("n_gen", 4), seed=1)
    algo = res.algorithm
    assert len(algo.memoryless) == len(algo.pop) <= max(10, n_rows)
    if variant == "paper":
        assert len(algo.pop) == 10  # grows to (or is cut to) pop_size
        assert algo.evaluator.n_eval == n_rows + (min(n_rows, 10) + 10 + 10)


def test_registry_nsga3_follows_the_problems_number_of_objectives():
    algo = get_algorithm("nsga3", pop_size=52)
    assert algo.ref_dirs.shape == (50, 2)
    res = minimize(get_problem("dtlz2", n_obj=3), algo, ("n_gen", 30), seed=1)
    assert res.algorithm.ref_dirs.shape == (50, 3) and res.F.shape[1] == 3
    # DTLZ2's front is the unit sphere: the final front lies near it
    assert np.median(np.linalg.norm(res.F, axis=1)) < 1.1
    # an explicit number of objectives or explicit directions are used as given
    assert get_algorithm("nsga3", n_obj=3).ref_dirs.shape == (50, 3)
    two = minimize(get_problem("zdt1"), get_algorithm("nsga3"), ("n_gen", 3), seed=1)
    assert two.algorithm.ref_dirs.shape == (50, 2)


@pytest.mark.parametrize(
    "cls, kwargs, exc",
    [
        (NCMOWOA, dict(spiral_q=math.nan), ValueError),
        (NCMOWOA, dict(spiral_q=math.inf), ValueError),
        (NCMOWOA, dict(spiral_q=0.0), ValueError),
        (NCMOWOA, dict(pop_size=2.7), TypeError),
        (NCMOWOA, dict(pop_size=True), TypeError),
        (NCMOWOA, dict(pop_size="10"), TypeError),
        (NCMOWOA, dict(n_iter=2.5), TypeError),
        (NCMOWOA, dict(n_leaders=math.nan), TypeError),
        (NCMOWOA, dict(crowding_func="bogus"), ValueError),
        (MOPSO, dict(w=math.nan), ValueError),
        (MOPSO, dict(w=-1.0), ValueError),
        (MOPSO, dict(w=5.0), ValueError),
        (MOPSO, dict(c1=math.nan), ValueError),
        (MOPSO, dict(c2=-3.0), ValueError),
        (MOPSO, dict(pop_size=math.nan), TypeError),
        (MOPSO, dict(repository_size=0), ValueError),
        (MOEDO, dict(pop_size=1), ValueError),
        (MOEDO, dict(n_iter=2.5), TypeError),
    ],
)
def test_bad_parameters_name_the_parameter_and_its_range(cls, kwargs, exc):
    name = next(iter(kwargs))
    with pytest.raises(
        exc, match=rf"^{name}: must be (an integer|a finite number|a number|one of)"
    ):
        cls(**kwargs)


def test_good_parameters_of_numpy_types_are_accepted():
    algo = NCMOWOA(pop_size=np.int64(20), n_iter=np.int32(4), spiral_q=np.float32(0.5))
    assert algo.pop_size == 20 and isinstance(algo.pop_size, int) and algo.n_iter_requested == 4
    assert get_algorithm("nsga2", pop_size=np.int64(20)).pop_size == 20
    assert MOPSO(w=np.float64(0.4), c1=1, c2=2).c2 == 2.0
    with pytest.raises(ValueError, match="n_iter: must be an integer >= 0"):
        ncmowoa_arrays(get_problem("zdt1", n_var=3), 10, -1, 1)


def test_array_engine_direct_evaluate_may_return_equality_constraints():
    """``evaluate`` returning (F, G, H) counts H in the violation like pymoo does."""
    from pymoo.core.problem import Problem

    class Eq(Problem):
        def __init__(self):
            super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, n_eq_constr=1, xl=0.0, xu=1.0)

        def _evaluate(self, X, out, *args, **kwargs):
            out["F"] = np.column_stack([X[:, 0], 1.0 - X[:, 0] + X[:, 1]])
            out["G"] = X[:, 1:2] - 0.9
            out["H"] = X[:, 0:1] + X[:, 1:2] - 0.5

    problem = Eq()

    def direct(X):
        out = problem.evaluate(X, return_values_of=["F", "G", "H"], return_as_dictionary=True)
        return out["F"], out["G"], out["H"]

    with_h = ncmowoa_arrays(problem, 20, 10, 1, evaluate=direct)
    by_pymoo = ncmowoa_arrays(problem, 20, 10, 1)
    np.testing.assert_array_equal(with_h.X, by_pymoo.X)
    np.testing.assert_array_equal(with_h.CV, by_pymoo.CV)
    assert with_h.CV.max() > 0  # H made some whales infeasible


class Linear(Problem):
    """min x0 + x1 + x2 on [0, 1]^3: the optimum is a corner, so clipping makes copies."""

    def __init__(self) -> None:
        super().__init__(n_var=3, n_obj=1, xl=0.0, xu=1.0)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = x.sum(axis=1)


@pytest.mark.parametrize("name", ["ncmowoa", "moedo", "mopso", "nsga2"])
def test_single_objective_result_is_one_point_as_in_pymoo(name):
    res = minimize(Linear(), get_algorithm(name, pop_size=20), ("n_gen", 30), seed=1)
    assert res.X.shape == (3,) and res.F.shape == (1,)
    assert res.F[0] == pytest.approx(res.X.sum())
    assert np.all(res.pop.get("F")[:, 0] >= res.F[0])


@pytest.mark.parametrize("cls", [NCMOWOA, MOEDO])
def test_reported_front_lists_each_solution_once(cls):
    # ZDT1's optimum lies on x_i = 0: clipping makes copies that stay in the archive
    res = minimize(get_problem("zdt1", n_var=10), cls(pop_size=40), ("n_gen", 60), seed=2)
    X_pop = res.pop.get("X")
    assert len(np.unique(X_pop, axis=0)) < len(X_pop), "the archive should hold copies here"
    assert len(np.unique(res.X, axis=0)) == len(res.X)
    # every archive member on the first front is represented
    front = {tuple(x) for x in res.X}
    for x, f in zip(X_pop, res.pop.get("F"), strict=True):
        if not np.any(np.all(res.pop.get("F") <= f, axis=1) & np.any(res.pop.get("F") < f, axis=1)):
            assert tuple(x) in front


def test_array_engine_reports_the_same_distinct_front():
    problem = get_problem("zdt1", n_var=10)
    res = minimize(problem, NCMOWOA(pop_size=40), ("n_gen", 60), seed=2)
    arr = ncmowoa_arrays(problem, pop_size=40, n_iter=59, seed=2)
    np.testing.assert_array_equal(arr.X[arr.opt], res.opt.get("X"))


@pytest.mark.parametrize("crowding", ["2nn", "mnn"])
def test_knn_crowding_survives_fronts_of_copies(crowding):
    # pymoo's k-nearest-neighbour crowding fails on a front of copies of one point
    res = minimize(
        get_problem("sphere", n_var=3),
        NCMOWOA(pop_size=10, crowding_func=crowding),
        ("n_gen", 8),
        seed=1,
    )
    assert res.X.shape == (3,) and np.isfinite(res.F[0])
    arr = ncmowoa_arrays(
        get_problem("sphere", n_var=3), pop_size=10, n_iter=7, seed=1, crowding_func=crowding
    )
    np.testing.assert_array_equal(arr.X[arr.opt[0]], res.X)


@pytest.mark.parametrize("cls", OURS)
def test_extending_a_checkpoint_with_a_new_termination_follows_its_horizon(cls):
    import dill
    from pymoo.termination.max_gen import MaximumGenerationTermination

    algo = cls(pop_size=20)
    minimize(get_problem("zdt1", n_var=5), algo, ("n_gen", 5), seed=3, copy_algorithm=False)
    assert algo.max_iter == 4
    algo = dill.loads(dill.dumps(algo))
    assert algo.max_iter == 4  # a resumed checkpoint keeps its own horizon
    algo.termination = MaximumGenerationTermination(40)
    res = minimize(get_problem("zdt1", n_var=5), algo, copy_algorithm=False)
    assert res.algorithm.evaluator.n_eval == 40 * 20 and res.algorithm.max_iter == 39
    if cls is NCMOWOA:
        # a = 2(1 - t/Tp) at the last iteration t = 38 of the new horizon, not 0
        assert res.algorithm.a == pytest.approx(2 * (1 - 38 / 39))


def test_tell_without_or_with_wrong_infills_is_a_clear_error():
    from pymoo.core.evaluator import Evaluator

    for cls in OURS:
        algo = cls(pop_size=10)
        algo.setup(get_problem("bnh"), termination=("n_gen", 5), seed=2)
        pop = algo.ask()
        Evaluator().eval(algo.problem, pop)
        algo.tell(infills=pop)
        algo.ask()
        with pytest.raises(ValueError, match="infills"):
            algo.tell()
    algo = MOPSO(pop_size=10)
    algo.setup(get_problem("bnh"), termination=("n_gen", 5), seed=2)
    pop = algo.ask()
    Evaluator().eval(algo.problem, pop)
    algo.tell(infills=pop)
    pop = algo.ask()[:6]
    Evaluator().eval(algo.problem, pop)
    with pytest.raises(ValueError, match="10 particles ask"):
        algo.tell(infills=pop)


def test_mopso_flies_pop_size_particles_from_a_larger_sampling():
    problem = get_problem("zdt1", n_var=4)
    sampling = np.random.default_rng(0).random((25, 4))
    res = minimize(problem, MOPSO(pop_size=10, sampling=sampling), ("n_evals", 255), seed=1)
    # 25 + 10 * 23 = 255 evaluations: 23 flights, and the mutation schedule's horizon is 23
    assert len(res.pop) == 10 and res.algorithm.max_iter == 23
    assert res.algorithm.evaluator.n_eval == 25 + 10 * 23


def test_mopso_fills_a_smaller_sampling_up_to_pop_size():
    # it once flew a swarm of the sampling's 4 rows for the whole run, where NSGA-II,
    # NCMOWOA and MOEDO grow to pop_size
    problem = get_problem("zdt1", n_var=5)
    sampling = np.random.default_rng(0).random((4, 5))
    res = minimize(problem, MOPSO(pop_size=10, sampling=sampling), ("n_gen", 4), seed=1)
    assert len(res.pop) == 10 and res.algorithm.evaluator.n_eval == 40
    algo = MOPSO(pop_size=10, sampling=sampling)
    algo.setup(problem, termination=("n_gen", 4), seed=1)
    pop = algo.ask()
    np.testing.assert_array_equal(pop.get("X")[:4], sampling)  # the given rows come first
    X = pop.get("X")[4:]
    assert X.shape == (6, 5) and np.all((X >= problem.xl) & (X <= problem.xu))


def test_missing_horizon_message_names_pymoos_default_termination():
    for cls in OURS:
        with pytest.raises(ValueError, match="pymoo's default"):
            minimize(get_problem("zdt1", n_var=4), cls(pop_size=10), seed=1)


def test_registry_nsga3_directions_fit_the_population_and_are_cached(capsys):
    import time

    from uavobs.algorithms._nsga3 import reference_directions

    algo = get_algorithm("nsga3", pop_size=20)
    minimize(get_problem("zdt1", n_var=4), algo, ("n_gen", 3), seed=1)
    assert capsys.readouterr().out == ""  # no pymoo warning printed
    assert algo.n_ref_dirs == 20 and len(algo.ref_dirs) == 20
    assert get_algorithm("nsga3").n_ref_dirs == 50
    first = reference_directions(3, 12)
    t0 = time.perf_counter()
    again = reference_directions(3, 12)
    assert time.perf_counter() - t0 < 0.05
    np.testing.assert_array_equal(first, again)
    again[0, 0] = -1.0  # a copy: the cache is not changed through it
    assert reference_directions(3, 12)[0, 0] != -1.0


class _Unbounded(Problem):
    """Two objectives, no bounds on the variables."""

    def __init__(self, **bounds):
        super().__init__(n_var=2, n_obj=2, **bounds)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0] ** 2, (X[:, 0] - 1) ** 2 + X[:, 1] ** 2])


@pytest.mark.parametrize("bounds", [{}, {"xl": -1.0, "xu": np.inf}])
def test_woa_and_edo_need_no_bounds_mopso_says_it_does(bounds):
    sampling = np.random.default_rng(0).random((10, 2))
    for cls in (NCMOWOA, MOEDO):
        res = minimize(
            _Unbounded(**bounds), cls(pop_size=10, sampling=sampling), ("n_gen", 5), seed=1
        )
        assert res.X is not None and np.all(np.isfinite(res.F))
        if bounds:
            assert np.all(res.X[:, 0] >= -1.0)
    with pytest.raises(ValueError, match="MOPSO needs finite lower and upper bounds"):
        minimize(_Unbounded(**bounds), MOPSO(pop_size=10, sampling=sampling), ("n_gen", 5), seed=1)


class _UnboundedCounting(Problem):
    """Two objectives around x = (1000, 1000), no bounds; counts non-finite rows it is given."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2)
        self.nonfinite = 0

    def _evaluate(self, X, out, *args, **kwargs):
        self.nonfinite += int((~np.isfinite(X)).any(axis=1).sum())
        Y = X - 1000.0
        with np.errstate(over="ignore"):  # huge but finite moves: F may overflow to inf
            out["F"] = np.column_stack([(Y**2).sum(axis=1), ((Y - 2) ** 2).sum(axis=1)])


@pytest.mark.parametrize(
    # the paper variant's overflow comes in a seed's generation: on another tie order the
    # run may end before any move overflows
    "variant",
    [pytest.param("paper", marks=same_tie_order), "matlab"],
)
def test_edo_without_bounds_raises_before_a_non_finite_move_reaches_the_problem(variant):
    # a review's case: EDO's exploitation subtracts mu**2, and nothing clips it without
    # bounds; the MATLAB variant sent 969 of 1,200 non-finite vectors here, the paper's 4
    problem = _UnboundedCounting()
    sampling = 1000.0 + np.random.default_rng(0).normal(size=(20, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy overflow warning either
        with pytest.raises(FloatingPointError, match="overflowed in variable .* finite bounds"):
            minimize(
                problem,
                MOEDO(pop_size=20, variant=variant, sampling=sampling),
                ("n_gen", 60),
                seed=1,
            )
    assert problem.nonfinite == 0


class IntegerProblem(Problem):
    """Two integer variables in [0, 10] (pymoo's vtype): a repair must round them."""

    def __init__(self) -> None:
        super().__init__(n_var=2, n_obj=2, xl=0, xu=10, vtype=int)

    def _evaluate(self, x, out, *args, **kwargs):
        out["F"] = np.column_stack([x[:, 0] ** 2 + x[:, 1], (x[:, 0] - 5) ** 2 + x[:, 1]])


class CountingRounding(RoundingRepair):
    """pymoo's RoundingRepair counting its calls and rows on the class (``minimize`` works on a
    deep copy of the algorithm, and so of its repair)."""

    calls = 0
    rows = 0

    def _do(self, problem, X, **kwargs):
        type(self).calls += 1
        type(self).rows += len(X)
        return super()._do(problem, X, **kwargs)


@pytest.mark.parametrize("name", ["ncmowoa", "mopso", "moedo", "nsga2"])
def test_repair_is_applied_to_the_initial_population_and_every_infill(name):
    from pymoo.operators.sampling.rnd import IntegerRandomSampling

    CountingRounding.calls = CountingRounding.rows = 0
    repair = CountingRounding()
    algo = get_algorithm(name, pop_size=10, sampling=IntegerRandomSampling(), repair=repair)
    res = minimize(IntegerProblem(), algo, ("n_gen", 6), seed=1, save_history=True)
    for h in res.history:
        X = h.pop.get("X")
        np.testing.assert_array_equal(X, np.round(X))
    assert np.all((res.X >= 0) & (res.X <= 10))
    if name != "nsga2":  # pymoo's mating may repair more than once per generation
        # the initial sampling (already integer, repaired all the same) and 5 infills
        assert (CountingRounding.calls, CountingRounding.rows) == (6, 60)


def test_without_repair_the_integer_problem_is_not_rounded():
    # the check above has teeth: the moves themselves leave the integer grid
    from pymoo.operators.sampling.rnd import IntegerRandomSampling

    for cls in OURS:
        res = minimize(
            IntegerProblem(),
            cls(pop_size=10, sampling=IntegerRandomSampling()),
            ("n_gen", 6),
            seed=1,
        )
        X = res.pop.get("X")
        assert not np.array_equal(X, np.round(X)), cls.__name__


@pytest.mark.parametrize("cls", [NCMOWOA, MOEDO])
def test_eliminate_duplicates_takes_bools_and_pymoos_equivalents_only(cls):
    from pymoo.core.duplicate import DefaultDuplicateElimination, NoDuplicateElimination

    assert cls(eliminate_duplicates=NoDuplicateElimination()).eliminate_duplicates is False
    assert cls(eliminate_duplicates=DefaultDuplicateElimination()).eliminate_duplicates is True
    assert cls(eliminate_duplicates=np.bool_(True)).eliminate_duplicates is True
    for bad, shown in [
        ("false", "'false'"),
        (1, "1"),
        (
            DefaultDuplicateElimination(epsilon=1e-3),
            r"DefaultDuplicateElimination\(epsilon=0.001\)",
        ),
    ]:
        with pytest.raises(
            TypeError, match=rf"eliminate_duplicates: must be True or False .*got {shown}$"
        ):
            cls(eliminate_duplicates=bad)
    # the registry lets the constructor judge pymoo's objects
    from uavobs.algorithms import get_algorithm as get

    name = cls.__name__.lower()
    assert get(name, eliminate_duplicates=NoDuplicateElimination()).eliminate_duplicates is False


def test_eliminate_duplicates_object_gives_the_same_run_as_the_bool():
    from pymoo.core.duplicate import NoDuplicateElimination

    p = get_problem("zdt1", n_var=5)
    a = minimize(p, NCMOWOA(pop_size=20, eliminate_duplicates=False), ("n_gen", 30), seed=1)
    b = minimize(
        p,
        NCMOWOA(pop_size=20, eliminate_duplicates=NoDuplicateElimination()),
        ("n_gen", 30),
        seed=1,
    )
    np.testing.assert_array_equal(a.pop.get("X"), b.pop.get("X"))


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda v: NCMOWOA(constrain_first_iteration=v), "constrain_first_iteration"),
        (lambda v: NCMOWOA(leader_feasibility_first=v), "leader_feasibility_first"),
        (
            lambda v: ncmowoa_arrays(get_problem("zdt1"), 8, 1, constrain_first_iteration=v),
            "constrain_first_iteration",
        ),
        (
            lambda v: ncmowoa_arrays(get_problem("zdt1"), 8, 1, eliminate_duplicates=v),
            "eliminate_duplicates",
        ),
    ],
)
def test_boolean_options_refuse_other_values(make, field):
    for bad in ("no", 0, None):
        with pytest.raises(TypeError, match=rf"^{field}: must be True or False"):
            make(bad)


def test_moedo_refuses_a_one_row_sampling_by_name():
    p = get_problem("zdt1", n_var=4)
    with pytest.raises(ValueError, match="sampling: MOEDO needs at least 2 initial solutions"):
        minimize(p, MOEDO(pop_size=20, sampling=np.full((1, 4), 0.5)), ("n_gen", 5), seed=1)
    # two rows are enough: the paper variant doubles up to pop_size
    X0 = np.array([[0.5] * 4, [0.2] * 4])
    res = minimize(p, MOEDO(pop_size=20, sampling=X0), ("n_gen", 6), seed=1)
    assert len(res.pop) == 20


@pytest.mark.parametrize("cls", OURS)
def test_a_misspelt_keyword_is_a_type_error_not_ignored(cls):
    # pymoo's Algorithm swallows unknown keywords; ours name them (found by review)
    with pytest.raises(TypeError, match=rf"{cls.__name__}: unexpected keyword argument\(s\) foo"):
        cls(pop_size=10, foo=1)
    cls(pop_size=10, save_history=True, verbose=False, seed=3)  # pymoo's own still pass


@pytest.mark.parametrize("cls", OURS)
@pytest.mark.parametrize("termination, field", [(("n_gen", 0), "n_gen"), (("n_eval", 0), "n_eval")])
def test_a_termination_that_allows_nothing_is_a_clear_error(cls, termination, field):
    # pymoo (NSGA-II too) raises a ZeroDivisionError at the first update
    with pytest.raises(ValueError, match=f"termination: {field} must be > 0"):
        minimize(get_problem("zdt1", n_var=4), cls(pop_size=10), termination, seed=1)


@pytest.mark.parametrize("cls", OURS)
@pytest.mark.parametrize("termination", [("n_gen", 0.5), ("n_eval", 0.5)])
def test_a_fractional_limit_below_one_stops_after_the_initial_population(cls, termination):
    # pymoo's own algorithms accept it and stop there (review: ours raised)
    res = minimize(get_problem("zdt1", n_var=4), cls(pop_size=10), termination, seed=1)
    ref = minimize(get_problem("zdt1", n_var=4), NSGA2(pop_size=10), termination, seed=1)
    assert res.algorithm.n_gen == ref.algorithm.n_gen  # pymoo's counter: 2 after one step
    assert res.algorithm.evaluator.n_eval == ref.algorithm.evaluator.n_eval == 10
    one = minimize(get_problem("zdt1", n_var=4), cls(pop_size=10), ("n_gen", 1), seed=1)
    np.testing.assert_array_equal(res.F, one.F)  # the same run as ("n_gen", 1)


@pytest.mark.parametrize("in_place", [False, True])
@pytest.mark.parametrize(
    "make, archive",
    [
        (lambda: MOPSO(pop_size=20), "repository"),
        (lambda: MOPSO(pop_size=20), "pbest"),
        (lambda: MOEDO(pop_size=20, variant="matlab"), "edo_archive"),
    ],
)
def test_a_callbacks_edit_of_pop_leaves_the_archives_alone(make, archive, in_place):
    # found by review: the repository, pbest and MOEDO-matlab's archive held the very
    # Individuals of ``pop``, so setting values on a particle rewrote archive members
    # (5 of 7 repository members, 16 of 20 pbests), which broke the non-dominated repository
    p = get_problem("zdt1", n_var=5)
    xb = np.full(5, 0.9)
    fb = p.evaluate(xb[None])[0]
    seen = {}

    def edit(algorithm):
        if algorithm.n_gen == 3:
            seen["before"] = getattr(algorithm, archive).get("F").copy()
            for ind in algorithm.pop:
                if in_place:  # the arrays themselves (a shallow copy would share them)
                    ind.X[:] = xb
                    ind.F[:] = fb
                else:
                    ind.set("X", xb.copy())
                    ind.set("F", fb.copy())
            seen["after"] = getattr(algorithm, archive).get("F").copy()

    minimize(p, make(), ("n_gen", 4), seed=1, callback=edit)
    assert len(seen["before"]) > 1
    np.testing.assert_array_equal(seen["after"], seen["before"])


def test_the_repository_survives_a_second_setup():
    # found by review: a second setup() (pymoo allows one on a running algorithm) emptied
    # MOPSO's repository while it kept the swarm and pbest
    p = get_problem("zdt1", n_var=5)
    algo = MOPSO(pop_size=20)
    algo.setup(p, termination=("n_gen", 5), seed=1)
    while algo.has_next():
        algo.next()
    before = algo.repository.get("F").copy()
    algo.setup(p, termination=("n_gen", 6), seed=1)
    np.testing.assert_array_equal(algo.repository.get("F"), before)
    algo.next()
    assert len(algo.repository) > 0


@pytest.mark.parametrize(
    "name, problem",
    [("mopso", "bnh"), ("moedo", "bnh"), ("nsga3", "c2dtlz2"), ("nsga3", "bnh")],
)
def test_pymoos_adaptive_epsilon_wrapper_runs_ours(name, problem):
    # found by review: the wrapper replaces _setup without calling the wrapped one, so
    # MOPSO/MOEDO (bounds kept at setup) raised AttributeError and the registry's NSGA-III
    # (directions swapped at setup) a broadcast error; NSGA-II runs under it
    from pymoo.constraints.eps import AdaptiveEpsilonConstraintHandling

    p = get_problem(problem)
    algo = get_algorithm(name, pop_size=28)
    res = minimize(p, AdaptiveEpsilonConstraintHandling(algo), ("n_gen", 10), seed=1)
    assert res.algorithm.evaluator.wrapped.n_eval == 280  # the wrapper's own count stays 0
    assert res.F is not None and res.F.shape[1] == p.n_obj
    assert np.all(res.X >= p.xl) and np.all(res.X <= p.xu)


def test_the_registrys_mopso_cd_pickles_like_pymoos_mid_run():
    # found by review: the seeded subclass was defined inside a function, so plain pickle
    # (multiprocessing) refused it even mid-run; pymoo's own MOPSO_CD pickles mid-run
    import pickle

    p = get_problem("zdt1", n_var=5)
    algo = get_algorithm("mopso_cd", pop_size=20)
    algo.setup(p, termination=("n_gen", 6), seed=1)
    algo.next()
    algo.next()
    clone = pickle.loads(pickle.dumps(algo))
    while algo.has_next():
        algo.next()
    while clone.has_next():
        clone.next()
    np.testing.assert_array_equal(clone.result().F, algo.result().F)


def test_an_owned_copy_shares_no_array_but_the_config():
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.population import Population

    from uavobs.algorithms._own import owned_copy

    pop = Population.new(X=np.array([[0.2, 0.4]]))
    Evaluator().eval(get_problem("bnh"), pop)
    pop.set("V", np.ones((1, 2)))
    ind = pop[0]
    c = owned_copy(ind)
    assert c is not ind and type(c) is type(ind) and c.config is ind.config
    for key in ("X", "F", "G", "CV", "V"):
        np.testing.assert_array_equal(c.get(key), ind.get(key))
        assert not np.shares_memory(c.get(key), ind.get(key)), key
    ind.evaluated.add("dF")
    assert "dF" not in c.evaluated


def test_a_fresh_registry_mopso_cd_pickles_plainly():
    # found by review: pymoo 0.6.2's MOPSO_CD stores default_random_state(seed), a local
    # function, as random_state until setup, so a fresh one (and a planner or a sweep spec
    # holding it) refused plain pickle
    import pickle

    from uavobs.planners import ParetoPlanner

    p = get_problem("bnh")
    algo = get_algorithm("mopso_cd", pop_size=20)
    assert algo.random_state is None
    clone = pickle.loads(pickle.dumps(algo))
    pickle.dumps(ParetoPlanner(get_algorithm("mopso_cd"), "moo1"))
    a = minimize(p, algo, ("n_gen", 8), seed=3)
    b = minimize(p, clone, ("n_gen", 8), seed=3)
    np.testing.assert_array_equal(a.F, b.F)


def test_repr_names_tp_crowding_and_sampling_not_the_generation_counter():
    # review: n_iter, crowding_func and sampling never appeared, and after a run the repr
    # showed pymoo's generation counter as n_iter=6
    from pymoo.operators.sampling.lhs import LHS

    algos = [
        (
            NCMOWOA(pop_size=10, n_iter=4, crowding_func="mnn", sampling=LHS()),
            "NCMOWOA(pop_size=10, n_iter=4, crowding_func='mnn', sampling=<LHS>)",
        ),
        (
            MOPSO(pop_size=10, n_iter=4, sampling=LHS()),
            "MOPSO(pop_size=10, repository_size=10, n_iter=4, sampling=<LHS>)",
        ),
        (
            MOEDO(pop_size=10, n_iter=4, sampling=LHS()),
            "MOEDO(pop_size=10, n_iter=4, sampling=<LHS>)",
        ),
        (NCMOWOA(pop_size=10), "NCMOWOA(pop_size=10)"),
        (MOEDO(pop_size=10), "MOEDO(pop_size=10)"),
    ]
    for algo, text in algos:
        assert repr(algo) == text
        res = minimize(get_problem("zdt1", n_var=3), algo, ("n_gen", 3), seed=1)
        assert repr(res.algorithm) == text  # a deep copy, run: the same settings


@pytest.mark.parametrize("cls", [NCMOWOA, MOPSO, MOEDO])
def test_repr_of_a_population_sampling_has_no_memory_address(cls):
    # review of 9f3a2f7: numpy's repr of a Population lists its Individuals by address, so
    # the repr of a run (a deep copy) differed from its algorithm's
    from pymoo.core.population import Population

    X = np.random.default_rng(0).random((6, 3))
    algo = cls(pop_size=6, sampling=Population.new(X=X))
    assert "sampling=<Population of 6>" in repr(algo) and " at 0x" not in repr(algo)
    res = minimize(get_problem("zdt1", n_var=3), algo, ("n_gen", 3), seed=1)
    assert repr(res.algorithm) == repr(algo)


def _evaluated(problem, X):
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.population import Population

    pop = Population.new(X=X)
    Evaluator().eval(problem, pop)
    return pop


@pytest.mark.parametrize("cls", OURS)
def test_a_callback_may_replace_a_member_of_pop_by_a_new_individual(cls):
    # found by review: MOPSO failed with numpy's "inhomogeneous shape" ValueError (the new
    # Individual has no velocity V); NSGA-II, NCMOWOA and MOEDO run on
    p = get_problem("zdt1", n_var=4)

    def replace(algorithm):
        if algorithm.n_gen == 2:
            pop = algorithm.pop.copy()
            pop[0] = _evaluated(p, np.zeros((1, 4)))[0]
            algorithm.pop = pop

    res = minimize(p, cls(pop_size=10), ("n_gen", 5), seed=1, callback=replace)
    assert res.algorithm.evaluator.n_eval == 50 and np.all(np.isfinite(res.F))


def test_mopsos_new_particle_starts_at_rest():
    from uavobs.algorithms.mopso import _velocities

    p = get_problem("zdt1", n_var=3)
    pop = _evaluated(p, np.full((3, 3), 0.5))
    pop.set("V", np.ones((3, 3)))
    pop[1] = _evaluated(p, np.zeros((1, 3)))[0]
    np.testing.assert_array_equal(_velocities(pop, 3), [[1, 1, 1], [0, 0, 0], [1, 1, 1]])


@pytest.mark.parametrize("cls", [MOPSO, MOEDO, lambda **k: MOEDO(variant="matlab", **k)])
@pytest.mark.parametrize("change", ["add", "remove"])
def test_a_callback_that_resizes_pop_is_refused_by_name(cls, change):
    # found by review: numpy's "operands could not be broadcast" ValueError one generation
    # later; MOPSO's personal bests and MOEDO's memoryless rows are one per slot
    from pymoo.core.population import Population

    p = get_problem("zdt1", n_var=4)

    def resize(algorithm):
        if algorithm.n_gen == 2:
            extra = _evaluated(p, np.zeros((2, 4)))
            pop = algorithm.pop
            algorithm.pop = Population.merge(pop, extra) if change == "add" else pop[:-3]

    with pytest.raises(ValueError, match=r"algorithm\.pop holds (12|7) .*not add or remove"):
        minimize(p, cls(pop_size=10), ("n_gen", 5), seed=1, callback=resize)


@pytest.mark.parametrize("variant", ["paper", "matlab"])
@pytest.mark.parametrize("infills", ["none", "unevaluated", "empty"])
def test_a_bad_first_or_later_tell_is_a_clear_error_and_can_be_retried(infills, variant):
    # found by review: the first tell() without infills was "TypeError: object of type
    # 'NoneType' has no len()" (NCMOWOA, MOEDO; the later ones were clear), unevaluated
    # infills numpy's shape errors, an empty population an IndexError or AxisError
    from pymoo.core.evaluator import Evaluator

    p = get_problem("zdt1", n_var=3)
    makers = [NCMOWOA, MOPSO, lambda **k: MOEDO(variant=variant, **k)]
    match = {"none": "needs the evaluated infills", "empty": "got none",
             "unevaluated": r"^infills: .*every solution evaluated.*10 of 10"}[infills]  # fmt: skip
    for make in makers:
        algo = make(pop_size=10)
        algo.setup(p, termination=("n_gen", 2), seed=1)
        for _ in range(2):  # the initial population's tell, then an iteration's
            pop = algo.ask()
            bad = {"none": None, "unevaluated": pop, "empty": pop[:0]}[infills]
            with pytest.raises(ValueError, match=match):
                algo.tell(infills=bad)
            Evaluator().eval(p, pop)
            algo.tell(infills=pop)  # the same step, now evaluated
        ref = minimize(p, make(pop_size=10), ("n_gen", 2), seed=1)
        np.testing.assert_array_equal(algo.pop.get("X"), ref.pop.get("X"))


def test_the_leader_before_the_first_generation_is_a_clear_error():
    # found by review: "TypeError: object of type 'NoneType' has no len()"
    algo = NCMOWOA(pop_size=10)
    with pytest.raises(ValueError, match="^leader: NCMOWOA has no population yet"):
        algo.leader  # noqa: B018
    algo.setup(get_problem("zdt1", n_var=3), termination=("n_gen", 3), seed=1)
    with pytest.raises(ValueError, match="^leader: "):
        algo.leader  # noqa: B018
    algo.next()
    assert algo.leader.shape == (3,)
