"""NCMOWOA: the nonlinear constrained multi-objective whale optimization algorithm.

Wang, Li, Peng, Lu, Biomimetics 2025, 10(5), 336, section 4.2 and Algorithm 2 (SPEC §6,
interpretation [I-8]). A whale population moves by the WOA update (eq. 33) around a
leader X* (eq. 37), the mean of the three first-front solutions with the largest crowding
distance (eq. 38); parents and offspring are merged and the best N kept by the nonlinear
constrained elitist selection strategy (NCESS), which is pymoo's feasibility-first
rank-and-crowding survival on every iteration after the first (the first ignores the
constraints by default, ``constrain_first_iteration``, [I-8]).

Every constant that SPEC marks as interpreted is a named constructor parameter whose
default is the SPEC value.

The algorithm's steps are pure array functions (`initial_positions`, `woa_draws`,
`woa_step`, `ncess` over `rank_and_crowding`, `archive_rank`), called both by the pymoo
``Algorithm`` `NCMOWOA` and by `ncmowoa_arrays`, a loop over the same functions on plain
arrays without pymoo's Population/Individual objects: for the same seed the two give the
same random draws in the same order and so the same final population, bit for bit
(``tests/test_ncmowoa.py``). `ncmowoa_arrays` is what the closed-loop planner runs 300
times per simulation.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.algorithm import Algorithm
from pymoo.core.callback import Callback
from pymoo.core.duplicate import DuplicateElimination
from pymoo.core.individual import Individual
from pymoo.core.initialization import Initialization
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.sampling import Sampling
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.operators.sampling.rnd import random as random_sample
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.operators.survival.rank_and_crowding.metrics import (
    FuncionalDiversityMNN,
    get_crowding_function,
)
from pymoo.util.display.multi import MultiObjectiveOutput
from pymoo.util.display.output import Output
from pymoo.util.misc import find_duplicates
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from uavobs._checks import check_bool, check_int, check_real
from uavobs._plain import settings_repr
from uavobs.algorithms._duplicates import check_eliminate_duplicates
from uavobs.algorithms._survival import CrowdingDistance, NonDominatedFronts, randomized_argsort
from uavobs.algorithms._termination import (
    check_algorithm_kwargs,
    current_horizon,
    default_termination_for,
    describe_termination,
    iterations_from_termination,
)
from uavobs.algorithms._variables import check_infills, check_vector_problem, sampling_setting

__all__ = [
    "NCMOWOA",
    "NCMOWOAArrays",
    "a_schedule",
    "archive_rank",
    "constraint_violation",
    "initial_positions",
    "iterations_from_termination",
    "ncess",
    "ncmowoa_arrays",
    "population_arrays",
    "rank_and_crowding",
    "woa_draws",
    "woa_step",
]


def a_schedule(t: int | float, max_iter: int) -> float:
    """Return the WOA coefficient a = 2 (1 − t/Tp) at iteration t (0-based), dimensionless.

    SPEC §6 step 2: a falls linearly from 2 (t = 0) towards 0 (t = Tp). t/Tp is clipped to
    [0, 1] so that a run continued beyond Tp keeps a = 0 instead of going negative.
    """
    if max_iter <= 0:
        return 0.0
    frac = min(max(float(t) / float(max_iter), 0.0), 1.0)
    return 2.0 * (1.0 - frac)


def woa_step(
    X: np.ndarray,
    leader: np.ndarray,
    a: float,
    r1: np.ndarray,
    r2: np.ndarray,
    p: np.ndarray,
    l: np.ndarray,
    rand_idx: np.ndarray,
    q: float,
    xl: ArrayLike | None,
    xu: ArrayLike | None,
) -> np.ndarray:
    """Move all whales by one WOA update (paper eq. 33, SPEC §6), vectorised, in X's units.

    With A = 2a·r1 − a and C = 2·r2 (per whale and component):

    - p < 0.5 and |A_j| ≤ 1 for every j (encircling): D = |C·X* − X_i|, X_i' = X* − A·D
    - p < 0.5 otherwise (search): D = |C·X_r − X_i|, X_i' = X_r − A·D with X_r = X[rand_idx[i]]
    - p ≥ 0.5 (spiral): X_i' = |X* − X_i|·e^{q·l}·cos(2π·l) + X*

    then clipped to [xl, xu] (skipped where a bound is None).

    Args:
        X: positions, shape (n, d).
        leader: X*, shape (d,).
        a: the schedule coefficient (see `a_schedule`).
        r1, r2: U(0, 1) draws, shape (n, d).
        p: U(0, 1) branch draws, shape (n,).
        l: U(−1, 1) spiral draws, shape (n,).
        rand_idx: index of the random whale X_r for each whale, shape (n,).
        q: the logarithmic-spiral shape constant.
        xl, xu: lower and upper bounds, shape (d,), or None.

    Returns:
        The new positions, shape (n, d).
    """
    A = 2.0 * a * r1 - a
    C = 2.0 * r2
    linear = p < 0.5
    # np.all(..., axis=1) is this reduction (ndarray.all -> logical_and.reduce)
    encircle = np.logical_and.reduce(np.abs(A) <= 1.0, axis=1)
    encircle &= linear

    # Encircling and search share one formula; only the reference point differs.
    ref = np.where(encircle[:, None], leader[None, :], X[rand_idx])
    X_lin = ref - A * np.abs(C * ref - X)
    spiral = (np.exp(q * l) * np.cos(2.0 * np.pi * l))[:, None]
    X_spi = np.abs(leader[None, :] - X) * spiral + leader[None, :]

    X_new = np.where(linear[:, None], X_lin, X_spi)
    if xl is not None or xu is not None:
        X_new.clip(xl, xu, out=X_new)  # np.clip's own call, in place on the fresh array
    return X_new


def woa_draws(
    random_state: np.random.Generator, n: int, d: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Draw one WOA iteration's random numbers (eq. 33) from ``random_state``, in this order.

    Returns r1, r2 ~ U(0, 1) of shape (n, d), p ~ U(0, 1) and l ~ U(−1, 1) of shape (n,)
    and the random-whale indices rand_idx ~ U{0, ..., n − 1} of shape (n,), dimensionless.
    Both NCMOWOA engines draw through this function, so their streams cannot drift apart.
    """
    r1 = random_state.random((n, d))
    r2 = random_state.random((n, d))
    p = random_state.random(n)
    l = random_state.uniform(-1.0, 1.0, n)
    rand_idx = random_state.integers(0, n, n)
    return r1, r2, p, l, rand_idx


def check_finite_start(X: Any, problem: Problem, owner: str) -> None:
    """ValueError if the initial positions ``X`` are not rows of ``n_var`` finite numbers
    (before any evaluation).

    pymoo's ``FloatRandomSampling`` draws ``xl + (xu - xl) * U``, NaN where a bound is
    infinite; the search would then evaluate NaN positions and report a NaN optimum. A
    sampling array of another width would reach the problem as pymoo's bare assertion (or,
    in MOPSO, numpy's "inhomogeneous shape" error).
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != problem.n_var:
        raise ValueError(
            f"sampling: {owner} needs initial solutions of n_var = {problem.n_var} values "
            f"each (an array of shape (n, {problem.n_var})), got shape {X.shape}"
        )
    if not np.all(np.isfinite(X)):
        xl, xu = problem.bounds()
        i = int(np.flatnonzero(~np.all(np.isfinite(X), axis=1))[0])
        raise ValueError(
            f"{owner}: the initial sampling gave non-finite positions (row {i} of {len(X)}; "
            f"bounds xl={xl}, xu={xu}): pymoo's FloatRandomSampling draws xl + (xu - xl) * U, "
            "NaN for an infinite bound; give finite bounds (or None, for U(0, 1) starts) or "
            "a sampling of finite positions"
        )


def initial_positions(
    problem: Problem, n: int, random_state: np.random.Generator, sampling: Any = None
) -> np.ndarray:
    """Return the initial whale positions (n, n_var), drawn as pymoo's initialization does.

    ``sampling`` None or a ``FloatRandomSampling``: uniform in the bounds, the same draw as
    ``FloatRandomSampling`` (pymoo's ``random``); another pymoo ``Sampling``: its ``do``;
    an array: those positions. A pre-evaluated ``Population`` is not accepted here.
    """
    if sampling is None or type(sampling) is FloatRandomSampling:
        X = np.asarray(random_sample(problem, n, random_state=random_state), dtype=float)
    elif isinstance(sampling, Population):
        raise TypeError("sampling: a Population needs the pymoo engine (NCMOWOA)")
    elif isinstance(sampling, np.ndarray):
        X = np.array(np.atleast_2d(sampling), dtype=float)
    else:
        X = np.asarray(sampling.do(problem, n, random_state=random_state).get("X"), dtype=float)
    check_finite_start(X, problem, "NCMOWOA")
    return X


def constraint_violation(
    G: np.ndarray | None, H: np.ndarray | None, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Return CV (n,) and feasibility (n,) of constraint rows, as pymoo's defaults define them.

    CV = Σ max(0, G) + Σ max(0, |H| − 1e-4) (``pymoo.core.individual.default_config``),
    feasible where CV ≤ 0; in the constraints' units.
    """
    cv = np.zeros(n)
    if G is not None and G.size:
        cv = np.maximum(0.0, G - 0.0).sum(axis=1)
    if H is not None and H.size:
        cv = cv + np.maximum(0.0, np.abs(H) - 1e-4).sum(axis=1)
    return cv, cv <= 0.0


def rank_and_crowding(
    F: np.ndarray,
    n_survive: int,
    random_state: np.random.Generator,
    nds: NonDominatedSorting,
    crowding: Any,
    fronts: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> np.ndarray:
    """Return the survivor indices of pymoo's ``RankAndCrowding._do`` on objectives F (n, m).

    The same steps on an array: non-dominated sorting until ``n_survive`` are ranked, whole
    fronts while they fit, and the splitting front by crowding distance (``crowding``, a
    pymoo crowding function) with ties broken by pymoo's randomized argsort (`_survival`) from
    ``random_state`` — the one random draw. Survivors come in pymoo's order. If ``fronts``
    is a list, (front indices, crowding) of every ranked front is appended to it (pymoo
    stores these as ``rank``/``crowding`` on the individuals); otherwise the crowding of
    fronts that fit whole is not computed, since it changes no survivor and no draw.
    """
    F = F.astype(float, copy=False)
    survivors: list[np.ndarray] = []
    n_kept = 0
    for front in nds.do(F, n_stop_if_ranked=n_survive):
        I = np.arange(len(front))  # noqa: E741 (pymoo's name)
        if n_kept + len(I) > n_survive:
            n_remove = n_kept + len(front) - n_survive
            cd = crowding.do(F[front, :], n_remove=n_remove)
            I = randomized_argsort(  # noqa: E741
                cd, order="descending", random_state=random_state
            )[:-n_remove]
        elif fronts is not None:
            cd = crowding.do(F[front, :], n_remove=0)
        if fronts is not None:
            fronts.append((front, cd))
        survivors.append(front[I])
        n_kept += len(I)
    return np.concatenate(survivors) if survivors else np.empty(0, dtype=int)


def distinct_rows(X: np.ndarray) -> np.ndarray:
    """Indices of the first occurrence of each distinct row of X, in increasing order.

    Rows are equal when every component is (==, as ``np.unique`` on rows decides: -0.0
    equals 0.0, a NaN equals nothing; pymoo's ``DefaultDuplicateElimination`` uses a
    distance of at most 1e-16, the same for decision vectors of ordinary magnitude). A
    stable lexicographic sort puts equal rows next to each other in their original order:
    the same answer as ``np.unique(X, axis=0, return_index=True)``, 3-4x faster on the
    small archives met here (it runs every generation, for ``opt``).
    """
    n = len(X)
    if n <= 1 or X.shape[1] == 0:
        return np.arange(min(n, 1))
    order = np.lexsort(X.T[::-1])
    Xs = X[order]
    first = np.empty(n, dtype=bool)
    first[0] = True
    first[1:] = np.any(Xs[1:] != Xs[:-1], axis=1)
    return np.sort(order[first])


def first_occurrence(X: np.ndarray) -> np.ndarray:
    """For each row of X, the index of the first row equal to it (itself if it is the
    first), with equality as `distinct_rows` decides it (every component ==)."""
    n = len(X)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(X.T[::-1])  # stable: equal rows keep their order, the first leads
    Xs = X[order]
    head = np.ones(n, dtype=bool)
    head[1:] = np.any(Xs[1:] != Xs[:-1], axis=1)
    out = np.empty(n, dtype=np.int64)
    out[order] = order[head][np.cumsum(head) - 1]
    return out


def rank_copies_as_originals(pop: Population, X: np.ndarray, kept: np.ndarray) -> None:
    """Give each copy among the survivors ``kept`` (indices into ``pop``, whose decision
    vectors are the rows of X) its original's ``rank``, as in a ranking of the whole set,
    and the crowding pymoo gives a duplicate, 0 (after every distinct point of its rank).

    With ``eliminate_duplicates`` only distinct rows are ranked together; copies that fill
    the places left were ranked among the copies alone, or not at all. Copies fill places
    only once every distinct row survives, so each original has its rank."""
    first = first_occurrence(X)
    for i in kept[first[kept] != kept]:
        pop[i].set("rank", pop[first[i]].get("rank"))
        pop[i].set("crowding", 0.0)


def optimum_rows(opt: ArrayLike, X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """The optimum reported to the user: ``opt`` (indices of the first front) with each
    distinct decision vector once, in order of first occurrence; with one objective, the
    single best one (the first minimum), as pymoo's ``filter_optimum`` gives.

    The archive itself keeps its copies (the paper's NCESS does); only ``opt`` is
    thinned, so ``res.X`` and ``res.F`` list each solution once, as NSGA-II's do.
    """
    idx = np.asarray(opt, dtype=np.int64)
    if len(idx) > 1:
        idx = idx[distinct_rows(X[idx])]
    if F.shape[1] == 1 and len(idx) > 1:
        idx = idx[[int(np.argmin(F[idx, 0]))]]
    return idx


def distinct_first(
    X: np.ndarray, n_survive: int, survive: Callable[[np.ndarray, int], np.ndarray]
) -> np.ndarray:
    """Survivors chosen among distinct decision vectors first, copies only to fill.

    ``survive(idx, k)`` picks k of the rows ``idx`` (returns positions in ``idx``). It is
    called on the first row of each distinct decision vector of X and, when those are fewer
    than ``n_survive``, once more on the remaining copies. Returns row indices of X.
    """
    first = distinct_rows(X)
    if len(first) == len(X):
        return survive(np.arange(len(X)), n_survive)
    kept = first[survive(first, min(n_survive, len(first)))]
    if len(kept) < n_survive:
        copies = np.setdiff1d(np.arange(len(X)), first)
        kept = np.concatenate([kept, copies[survive(copies, n_survive - len(kept))]])
    return kept


def ncess(
    F: np.ndarray,
    cv: np.ndarray,
    feasible: np.ndarray,
    n_survive: int,
    random_state: np.random.Generator,
    nds: NonDominatedSorting,
    crowding: Any,
    constrained: bool = True,
    fronts: list[tuple[np.ndarray, np.ndarray]] | None = None,
    X: np.ndarray | None = None,
) -> np.ndarray:
    """Return the indices of the NCESS survivors (SPEC §6) of a merged archive, in order.

    Constrained: pymoo's ``Survival.do`` with ``filter_infeasible=True`` on arrays — the
    feasible members by `rank_and_crowding`, then infeasible ones by increasing CV
    (``np.argsort``, as ``split_by_feasibility``) to fill. Unconstrained: rank-and-crowding
    over all. ``fronts`` as in `rank_and_crowding`, in indices of the merged archive.

    ``X`` (the archive's decision vectors), if given, makes copies come last: only the
    first row of each distinct decision vector competes, and copies fill the places left
    only when fewer than ``n_survive`` rows are distinct (NCMOWOA's
    ``eliminate_duplicates``).
    """
    n = len(F)
    if n == 0:
        return np.empty(0, dtype=int)
    n_survive = min(n_survive, n)
    if X is not None:
        ranked: list[bool] = []  # ranks are recorded for the distinct rows only

        def survive(idx: np.ndarray, k: int) -> np.ndarray:
            sub: list[tuple[np.ndarray, np.ndarray]] | None = (
                None if fronts is None or ranked else []
            )
            chosen = ncess(
                F[idx], cv[idx], feasible[idx], k, random_state, nds, crowding, constrained, sub
            )
            if sub is not None and fronts is not None:  # sub is a list only with fronts
                fronts.extend((idx[front], cd) for front, cd in sub)
            ranked.append(True)
            return chosen

        return distinct_first(X, n_survive, survive)
    if not constrained:
        return rank_and_crowding(F, n_survive, random_state, nds, crowding, fronts)
    feas_idx = feasible.nonzero()[0]
    infeas_idx = (~feasible).nonzero()[0]
    infeas_idx = infeas_idx[cv[infeas_idx].argsort()]
    if len(feas_idx) > 0:
        sub: list[tuple[np.ndarray, np.ndarray]] | None = None if fronts is None else []
        kept = feas_idx[
            rank_and_crowding(
                F[feas_idx], min(len(feas_idx), n_survive), random_state, nds, crowding, sub
            )
        ]
        if fronts is not None and sub is not None:  # sub is a list only with fronts
            fronts.extend((feas_idx[front], cd) for front, cd in sub)
    else:
        kept = np.empty(0, dtype=int)
    return np.concatenate([kept, infeas_idx[: n_survive - len(kept)]])


def archive_rank(
    X: np.ndarray,
    F: np.ndarray,
    cv: ArrayLike,
    feasible: np.ndarray,
    nds: NonDominatedSorting,
    crowding: Any,
    n_leaders: int = 3,
    leader_feasibility_first: bool = True,
    infeasible_leader: str = "front",
) -> tuple[np.ndarray, np.ndarray]:
    """Return the optimum indices and the leader X* (eqs. 37–38, SPEC §6 step 2) of an archive.

    Optimum: the first front of the feasible members, else the least violating member.
    Leader: the mean of the ``n_leaders`` members of the leader front with the largest
    crowding distance (see `NCMOWOA` for ``leader_feasibility_first`` and
    ``infeasible_leader``); shape (n_var,), in X's units.
    """
    defined = None
    if np.isnan(F).any():
        # a NaN objective compares false with everything: the sorting ranks such a row
        # anywhere (first, when it comes first), so it would be the optimum and the leader
        # (a NaN leader moves every whale to NaN). Undefined rows rank after all others.
        defined = ~np.isnan(F).any(axis=1)
        feasible = feasible & defined
        cv = np.where(defined, cv, np.inf)
    any_feasible = bool(feasible.any())
    if any_feasible:
        idx = feasible.nonzero()[0]
        opt = idx[nds.do(F[idx], only_non_dominated_front=True)]
    else:
        opt = np.argsort(cv, kind="stable")[:1]

    if leader_feasibility_first and any_feasible:
        front = opt
    elif leader_feasibility_first and infeasible_leader == "least_violation":
        front = None
    elif defined is not None and defined.any():
        idx = defined.nonzero()[0]
        front = idx[nds.do(F[idx], only_non_dominated_front=True)]
    else:
        front = nds.do(F, only_non_dominated_front=True)

    if front is None:
        best = np.argsort(cv, kind="stable")[:n_leaders]
    else:
        cd = crowding.do(F[front])
        # boundary points have infinite distance; ties keep front order (deterministic)
        best = front[(-cd).argsort(kind="stable")[:n_leaders]]
    # X[best].mean(axis=0): numpy's mean is this sum divided by the count
    return opt, np.add.reduce(X[best], axis=0) / len(best)


#: pymoo's crowding metrics by name (``get_crowding_function``); a callable is also accepted.
CROWDING_FUNCTIONS = ("cd", "pcd", "pruning-cd", "ce", "mnn", "2nn")


class FewDistinctSafe:
    """A pymoo k-nearest-neighbour crowding metric ("mnn", "2nn") that survives fronts of
    copies.

    pymoo's ``FuncionalDiversityMNN`` tests the front size (n > n_obj) before it removes
    duplicate objective vectors, so a front of many copies of at most n_obj distinct points
    reaches its k-nearest-neighbour search with too few points and fails (NSGA-II rarely
    meets it, its population being free of duplicates; NCESS keeps copies). Such a front
    gets what pymoo gives a small front, infinite distance, for each distinct point, and 0
    for its copies, as pymoo's duplicate filter does. Other fronts go to pymoo unchanged.
    """

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def do(self, F: np.ndarray, n_remove: int = 0, **kwargs: Any) -> np.ndarray:
        """The inner crowding of ``F``'s rows, made safe for fronts of few distinct points."""
        n, m = F.shape
        if n > m:
            copy = find_duplicates(F, epsilon=1e-32)
            if n - int(copy.sum()) <= m:
                return np.where(copy, 0.0, np.inf)
        return self.inner.do(F, n_remove=n_remove, **kwargs)


def crowding_function(name: Any) -> Any:
    """pymoo's crowding metric ``name`` (``get_crowding_function``), made safe on fronts of
    copies where pymoo's is not (`FewDistinctSafe`); "cd" is `CrowdingDistance`, pymoo's
    crowding distance bit for bit with fewer numpy calls."""
    if isinstance(name, str) and name == "cd":
        return CrowdingDistance()  # the same values as pymoo's "cd", faster (`_survival`)
    crowding = get_crowding_function(name)
    return FewDistinctSafe(crowding) if isinstance(crowding, FuncionalDiversityMNN) else crowding


def _check_options(
    pop_size: int, n_leaders: int, infeasible_leader: str, spiral_q: float, crowding_func: str
) -> None:
    """Validate the options the pymoo class and the array engine share."""
    check_int("pop_size", pop_size, 1)
    check_int("n_leaders", n_leaders, 1)
    check_real("spiral_q", spiral_q, 0.0, low_open=True)
    if infeasible_leader not in ("front", "least_violation"):
        raise ValueError(
            f"infeasible_leader must be 'front' or 'least_violation', got {infeasible_leader!r}"
        )
    if isinstance(crowding_func, str) and crowding_func not in CROWDING_FUNCTIONS:
        raise ValueError(
            f"crowding_func: must be one of {', '.join(CROWDING_FUNCTIONS)}, got {crowding_func!r}"
        )


class NCMOWOA(Algorithm):
    """Nonlinear constrained multi-objective whale optimizer (paper section 4.2, SPEC §6).

    A pymoo ``Algorithm``: works with ``minimize``, ask-and-tell, ``save_history``,
    callbacks, seeds and ``dill`` checkpoints, on any continuous pymoo problem. Its steps
    are this module's array functions; `ncmowoa_arrays` runs the same steps without pymoo's
    Population objects and gives the same result for the same seed. ``survival`` is the
    ``RankAndCrowding`` whose ``nds`` and ``crowding_func`` NCESS uses (pymoo's fronts and
    crowding, computed by the kernels of `uavobs.algorithms._survival`).

    The result (``opt``, hence ``res.X``/``res.F``) is the first front of the final archive
    (SPEC §6 step 3) with each distinct decision vector once (`optimum_rows`; one best with
    a single objective, as pymoo's ``filter_optimum``); the archive ``pop`` keeps NCESS's
    copies. The a-schedule's Tp is read from ``n_iter`` or the termination, again whenever
    ``termination`` is replaced (pymoo's recipe for extending a checkpointed run).

    Not translation-invariant (as WOA itself): ``D = |C X* - X|`` scales the leader by
    ``C = 2 r2``, so the encircling and search steps are as large as the leader's distance
    from the origin. Problems whose optimum lies at x = 0, such as the ZDT family, favour
    it: moved off the origin, ZDT1's median IGD rises from 0.0052 to 0.062-0.074 and
    ZDT6's from 0.0035 to 0.19-0.21, where NSGA-II's does not change
    (``benchmarks/translation.py``). Centre a problem's variables where that matters.
    """

    def __init__(
        self,
        pop_size: int = 50,
        spiral_q: float = 1.0,
        n_iter: int | None = None,
        constrain_first_iteration: bool = False,
        n_leaders: int = 3,
        leader_feasibility_first: bool = True,
        infeasible_leader: str = "front",
        crowding_func: str = "cd",
        eliminate_duplicates: bool | DuplicateElimination = False,
        sampling: Sampling | Population | np.ndarray = FloatRandomSampling(),  # noqa: B008
        output: Output = MultiObjectiveOutput(),  # noqa: B008 (deep-copied by setup)
        repair: Repair | None = None,
        **kwargs: Any,
    ) -> None:
        """Configure NCMOWOA.

        Args:
            pop_size: number of whales N (SPEC Table 2: 50).
            spiral_q: q, the logarithmic-spiral shape constant in eq. 33 (SPEC: 1).
            n_iter: number of WOA iterations Tp used by the a-schedule a = 2(1 − t/Tp).
                If None, Tp is taken from the termination: ("n_gen", G) → G − 1 (pymoo
                counts the initial population as generation 1), ("n_eval", E) →
                ceil(E / pop_size) − 1; in a ``TerminateIfAny`` or
                ``TerminationCollection`` the tightest of these, members without a count
                (a time limit, a convergence test, a ``RobustTermination``) being left
                out of the schedule though they may still end the run before it does;
                any other termination raises ValueError. Replacing ``termination`` (pymoo's
                recipe for extending a checkpointed run) resolves Tp again from the new
                limit. If given, ``n_iter`` overrides the termination for the schedule
                and stays fixed: iterations beyond it (a checkpoint resumed with a longer
                termination) run with a = 0; when no termination is given at all the run
                stops after Tp iterations (("n_gen", Tp + 1)).
            constrain_first_iteration: [I-8] the paper "skips the nonlinear constraint
                during the first iteration" so the archive is not emptied: with False
                (the SPEC reading) the NCESS of the first WOA iteration ranks parents and
                offspring by non-dominated sorting and crowding alone, ignoring
                constraints, and every later iteration is feasibility-first. True makes
                every iteration feasibility-first. The cost of False in a very short run:
                infeasible offspring that dominate in F can replace every feasible parent,
                and the result is empty although feasible points were evaluated (min
                (x1, x2) s.t. x1 + x2 >= 1.5, pop 20: no result in 20 of 20 seeds with
                ("n_gen", 2), 18 of 20 with 3, none from 5 on; True and NSGA-II: none;
                ``benchmarks/results/ncmowoa_constraints.txt``).
            n_leaders: [I-8] how many first-front solutions with the largest crowding
                distance are averaged into the leader X* (eq. 37: 3). A front with fewer
                members averages those there are.
            leader_feasibility_first: [I-8] the paper does not say how constraints enter
                the leader. True (default): when any archive member is feasible, the
                leader comes from the first front of the feasible members (the same set
                as ``opt``). False: always from the first front of the whole archive,
                ignoring constraints.
            infeasible_leader: [I-8] the leader when no archive member is feasible (and
                ``leader_feasibility_first``): "front" (default) ranks the whole archive
                by non-dominated sorting and crowding, ignoring constraints, as the
                paper's "fast crowding distance sorting" of the archive does;
                "least_violation" averages the ``n_leaders`` members with the smallest
                CV. On MW1 at 25,000 evaluations (pop 100, seeds 1-11) "least_violation"
                collapses the swarm onto one infeasible point and ends with no feasible
                solution in all 11 runs, "front" in 7 of 11, hence the default. With one
                objective, though, "front" is the unconstrained minimum, which steers the
                swarm away from the feasible region: pymoo's G10 (pop 50, 100
                generations) is feasible in 0 of 10 seeds with "front", 9 of 10 with
                "least_violation" (as NSGA-II), G6 in 3 and 9 of 10
                (``benchmarks/results/ncmowoa_constraints.txt``).
            crowding_func: crowding metric for NCESS and the leader (pymoo name, eq. 38 is
                the NSGA-II distance "cd", computed by `_survival.CrowdingDistance`, the
                same values as pymoo's with fewer numpy calls).
            eliminate_duplicates: [I-8] the paper's NCESS keeps the best N of the 2N
                merged whales and says nothing of copies. False (default, the paper's
                reading): copies compete like any whale. True: only one copy of each
                decision vector competes; the others fill only the places left when
                fewer than N are distinct (`ncess`), as pymoo's NSGA-II keeps its
                population free of duplicates. Clipping to the bounds makes copies; on
                problems whose optimum lies on a bound they can take over the population
                and stop the search (a whale equal to the leader has D = 0). pymoo's
                ``NoDuplicateElimination()`` means False, ``DefaultDuplicateElimination()``
                (default epsilon) True; a tolerance or custom comparison is refused.
            sampling: initial population (SPEC: uniform in the bounds). Every row is a
                whale: a sampling of another size than ``pop_size`` flies all its rows in
                the first WOA iteration (NCESS then keeps ``pop_size`` of parents and
                offspring, or all of them while there are fewer, so a small start doubles),
                where pymoo's NSGA-II makes ``pop_size`` offspring from any start.
            output: pymoo display output.
            repair: a pymoo ``Repair`` (e.g. ``RoundingRepair()`` for integer variables),
                applied as pymoo's genetic algorithms apply it: to the unevaluated initial
                solutions and to every new whale after the move and the clipping, before
                it is evaluated. None (default): no repair.
            **kwargs: passed to ``pymoo.core.algorithm.Algorithm``.
        """
        check_int("n_iter", n_iter, 1, allow_none=True)
        _check_options(pop_size, n_leaders, infeasible_leader, spiral_q, crowding_func)
        kwargs = default_termination_for(n_iter, kwargs)

        check_algorithm_kwargs("NCMOWOA", kwargs)
        super().__init__(output=output, **kwargs)

        self.pop_size = int(pop_size)
        self.spiral_q = float(spiral_q)
        # `n_iter` is pymoo's generation counter on Algorithm, so Tp lives under other names.
        self.n_iter_requested = None if n_iter is None else int(n_iter)
        self.max_iter: int | None = None
        self.constrain_first_iteration = check_bool(
            "constrain_first_iteration", constrain_first_iteration
        )
        self.n_leaders = int(n_leaders)
        self.leader_feasibility_first = check_bool(
            "leader_feasibility_first", leader_feasibility_first
        )
        self.infeasible_leader = infeasible_leader
        self.eliminate_duplicates = check_eliminate_duplicates(eliminate_duplicates)
        self.repair = repair
        self.initialization = Initialization(sampling, repair=repair)

        # NCESS's rank-and-crowding step: pymoo's survival with its feasibility split switched
        # off (Survival.do then goes straight to RankAndCrowding._do). The split itself is
        # done in `_ncess` on cached arrays, as Survival.do would do it.
        self.survival = RankAndCrowding(crowding_func=crowding_func)
        self.survival.crowding_func = crowding_function(crowding_func)
        self.survival.nds = NonDominatedFronts()  # pymoo's fronts, less overhead (`_survival`)
        self.survival.filter_infeasible = False

        self._nds = NonDominatedFronts()
        self._crowding = crowding_function(crowding_func)
        self._crowding_func = crowding_func  # the setting, for the repr (private: no fingerprint)

        # the WOA coefficient used for the latest infill (for inspection)
        self.a: float | None = None
        self._cache: tuple[Any, ...] | None = None

    # ------------------------------------------------------------------------------------
    # pymoo hooks
    # ------------------------------------------------------------------------------------

    def __repr__(self) -> str:
        # pymoo fills in its own output; ``n_iter`` is pymoo's generation counter there, so
        # Tp, the crowding metric and the sampling are read from where they are kept
        default = inspect.signature(NCMOWOA.__init__).parameters["sampling"].default
        return settings_repr(
            self,
            skip=("output",),
            values={
                "n_iter": self.n_iter_requested,
                "crowding_func": self._crowding_setting(),
                "sampling": sampling_setting(self.initialization, default),
            },
        )

    def _crowding_setting(self) -> Any:
        """The ``crowding_func`` setting; for an instance unpickled from before it was kept
        (``_crowding_func``), "cd" only if its metric is the crowding distance, else the
        metric object itself (never the default claimed for another metric)."""
        if "_crowding_func" in self.__dict__:
            return self._crowding_func
        crowding = self.__dict__.get("_crowding")
        return "cd" if crowding is None or isinstance(crowding, CrowdingDistance) else crowding

    def _setup(self, problem: Problem, **kwargs: Any) -> None:
        check_vector_problem("NCMOWOA", problem)
        self.max_iter = None
        self._horizon()

    def _horizon(self, next_batch: int | None = None) -> int:
        """Tp from ``n_iter`` or the current termination (`current_horizon`)."""
        return current_horizon(
            self,
            self.n_iter_requested,
            lambda: (
                "NCMOWOA needs the number of WOA iterations Tp for its a-schedule "
                f"a = 2(1 - t/Tp), and the termination {describe_termination(self.termination)} "
                "does not give one: pass termination=('n_gen', Tp + 1) or ('n_eval', E), "
                "or NCMOWOA(n_iter=Tp)."
            ),
            next_batch,
            doubling=True,  # NCESS keeps parents and offspring up to N
        )

    def _initialize_infill(self) -> Population:
        pop = self.initialization.do(
            self.problem, self.pop_size, algorithm=self, random_state=self.random_state
        )
        check_finite_start(pop.get("X"), self.problem, "NCMOWOA")
        return pop

    def _initialize_advance(self, infills: Population | None = None, **kwargs: Any) -> None:
        check_infills("NCMOWOA", infills, self.problem.n_obj)
        self.pop = infills

    #: True while pymoo's own loop (`next`) runs ask -> evaluate -> tell (a class default,
    #: so a checkpoint pickled before it existed still resumes)
    _in_next = False

    def __getstate__(self) -> dict[str, Any]:
        # a pickle or deep copy taken inside `next` (a checkpoint callback, save_history)
        # must not carry "inside pymoo's loop": resumed by ask and tell, its `_advance`
        # would then trust the cached archive and miss a user's edit of ``pop``
        state = self.__dict__.copy()
        state.pop("_in_next", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a checkpoint written before `__getstate__` existed may carry _in_next=True (taken
        # in a callback inside `next`): it is never "inside pymoo's loop" once loaded
        self.__dict__.update(state)
        self.__dict__.pop("_in_next", None)

    def next(self) -> None:
        """One ask -> evaluate -> tell step of pymoo's loop (``Algorithm.next``)."""
        # inside pymoo's loop only a user callback runs between one tell and the next ask;
        # `_archive` checks its cache against the individuals only where a user can have
        # changed them
        self._in_next = True
        try:
            super().next()
        finally:
            self._in_next = False

    def _infill(self) -> Population:
        # a user between tell and ask, or a callback after the last tell, may have set new
        # values on the individuals of ``self.pop``
        check = not self._in_next or type(self.callback) is not Callback
        X, _, _, _, _, leader = self._archive(check)
        n, d = X.shape
        # generation 1 is the initial population, so the first WOA iteration is t = 0
        self.a = a_schedule(self.n_iter - 2, self._horizon(n))
        r1, r2, p, l, rand_idx = woa_draws(self.random_state, n, d)
        xl, xu = self.problem.bounds()
        X_new = woa_step(X, leader, self.a, r1, r2, p, l, rand_idx, self.spiral_q, xl, xu)
        # one Individual per row, each owning a copy (a view would pin the whole array)
        off = Population([Individual(X=X_new[i].copy()) for i in range(n)])
        if self.repair is not None:
            off = self.repair(self.problem, off, random_state=self.random_state)
        return off

    def _advance(self, infills: Population | None = None, **kwargs: Any) -> None:
        check_infills("NCMOWOA", infills, self.problem.n_obj)
        assert infills is not None  # checked
        X0, F0, cv0, feas0 = self._archive(not self._in_next)[:4]
        X1, F1, cv1, feas1 = population_arrays(infills)
        merged = Population.merge(self.pop, infills)
        X = np.concatenate([X0, X1])
        F = np.concatenate([F0, F1])
        cv = np.concatenate([cv0, cv1])
        feas = np.concatenate([feas0, feas1])

        # NCESS; the first WOA iteration (generation 2) skips the constraint unless asked
        constrained = self.constrain_first_iteration or self.n_iter > 2
        idx = self._ncess(merged, cv, feas, constrained, F=F, X=X)
        self.pop = merged[idx]
        self._rank(self.pop, X[idx], F[idx], cv[idx], feas[idx])

    def _set_optimum(self) -> None:
        # the first front of the feasible members (rank 0), each distinct solution once,
        # else the least infeasible one
        X, F, _, _, opt, _ = self._archive(check=False)
        assert self.pop is not None  # pymoo's Population | None, set from initialisation on
        self.opt = self.pop[optimum_rows(opt, X, F)]

    @property
    def leader(self) -> np.ndarray:
        """The leader X* of the current population (eq. 37), shape (n_var,), in X's units;
        ValueError before the initial population has been told."""
        if self.pop is None or len(self.pop) == 0:
            raise ValueError(
                "leader: NCMOWOA has no population yet; the leader exists once the initial "
                "population has been evaluated and told (after the first generation)"
            )
        return self._archive()[5].copy()

    # ------------------------------------------------------------------------------------
    # NCESS and the archive ranking
    # ------------------------------------------------------------------------------------

    def _ncess(
        self,
        merged: Population,
        cv: np.ndarray,
        feas: np.ndarray,
        constrained: bool,
        F: np.ndarray | None = None,
        X: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return the indices of the N survivors of ``merged`` (NCESS, SPEC §6).

        `ncess` on the archive's arrays (``F`` if given, else read from ``merged``):
        constrained, pymoo's ``Survival.do`` with ``filter_infeasible=True``; otherwise
        rank-and-crowding over all. ``tests/test_ncmowoa.py`` checks the survivors equal
        ``RankAndCrowding().do(...)``. Like pymoo's survival, it stores ``rank`` and
        ``crowding`` on the ranked individuals of ``merged``.
        """
        if F is None or (X is None and self.eliminate_duplicates):
            X, F = population_arrays(merged)[:2]
        fronts: list[tuple[np.ndarray, np.ndarray]] = []
        idx = ncess(
            F,
            cv,
            feas,
            self.pop_size,
            self.random_state,
            self.survival.nds,
            self.survival.crowding_func,
            constrained=constrained and self.problem.has_constraints(),
            fronts=fronts,
            X=X if self.eliminate_duplicates else None,
        )
        for k, (front, cd) in enumerate(fronts):
            for j, i in enumerate(front):
                ind = merged[i]
                ind.set("rank", k)
                ind.set("crowding", cd[j])
        if self.eliminate_duplicates and X is not None and len(idx):
            # stored only: NCESS and the leader do not read them
            rank_copies_as_originals(merged, X, idx)
        return idx

    def _archive(self, check: bool = True) -> tuple[np.ndarray, ...]:
        """Return (X, F, CV, feasible, optimum indices, leader X*) of ``self.pop``.

        Cached per population object: assigning a new ``self.pop`` makes it re-read the
        individuals, and so does (with ``check``) giving an individual of ``self.pop`` a new
        X, F, G or H (``ind.set("F", ...)``, as a callback injecting a solution does). A
        change made inside one of those arrays in place (``ind.F[0] = ...``) is not seen.
        """
        cache = self._cache
        if (
            cache is None
            or cache[0] is not self.pop
            or (check and not _same_values(self.pop, cache[7]))
        ):
            self._rank(self.pop, *population_arrays(self.pop))
        assert self._cache is not None  # set by _rank
        return self._cache[1:7]

    def _rank(
        self, pop: Population, X: np.ndarray, F: np.ndarray, cv: np.ndarray, feas: np.ndarray
    ) -> None:
        """Rank the archive (SPEC §6 step 2, eqs. 37–38) and cache optimum and leader."""
        opt, leader = archive_rank(
            X,
            F,
            cv,
            feas,
            self._nds,
            self._crowding,
            self.n_leaders,
            self.leader_feasibility_first,
            self.infeasible_leader,
        )
        self._cache = (pop, X, F, cv, feas, opt, leader, _value_refs(pop))


def _value_refs(pop: Population) -> list[tuple[Any, Any, Any, Any]]:
    """The X, F, G and H objects each individual of ``pop`` holds (kept, so that no id is
    reused while the cache lives)."""
    return [(ind.X, ind.F, ind.G, ind.H) for ind in pop]


def _same_values(pop: Population, refs: list[tuple[Any, Any, Any, Any]]) -> bool:
    """Whether every individual of ``pop`` still holds the very arrays of ``refs``."""
    if len(pop) != len(refs):
        return False
    return all(
        ind.X is r[0] and ind.F is r[1] and ind.G is r[2] and ind.H is r[3]
        for ind, r in zip(pop, refs, strict=True)
    )


def population_arrays(pop: Population) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return X (n, d), F (n, m), CV (n,) and feasibility (n,) of a population in one pass.

    Reads the Individual properties directly: ``Population.get`` calls each property twice
    (``hasattr`` then ``getattr``), which dominated the framework time.
    """
    n = len(pop)
    if n == 0:
        return np.empty((0, 0)), np.empty((0, 0)), np.empty(0), np.empty(0, dtype=bool)
    X, F, CV, feas = zip(*[(ind.X, ind.F, ind.CV, ind.FEAS) for ind in pop], strict=True)
    return (
        np.array(X, dtype=float),
        np.array(F, dtype=float),
        np.array(CV, dtype=float).reshape(n),
        np.array(feas, dtype=bool).reshape(n),
    )


class NCMOWOAArrays(NamedTuple):
    """The final population of `ncmowoa_arrays`, as plain arrays.

    X (N, n_var), F (N, n_obj), G (N, n_ieq_constr) and CV (N,) of the final population (in
    the order of pymoo's ``algorithm.pop``), ``opt`` the indices of the optimum in it (those
    of ``algorithm.opt``) and ``n_eval`` the number of evaluations (the evaluator's count).
    """

    X: np.ndarray
    F: np.ndarray
    G: np.ndarray
    CV: np.ndarray
    opt: np.ndarray
    n_eval: int


def _pymoo_evaluate(problem: Problem, X: np.ndarray) -> tuple[np.ndarray, ...]:
    """F, G, H of X, by the call pymoo's ``Evaluator`` makes."""
    out = problem.evaluate(X, return_values_of=["F", "G", "H"], return_as_dictionary=True)
    return out["F"], out.get("G"), out.get("H")


def ncmowoa_arrays(
    problem: Problem,
    pop_size: int = 50,
    n_iter: int = 30,
    seed: int | None = None,
    *,
    spiral_q: float = 1.0,
    constrain_first_iteration: bool = False,
    n_leaders: int = 3,
    leader_feasibility_first: bool = True,
    infeasible_leader: str = "front",
    crowding_func: str = "cd",
    eliminate_duplicates: bool | DuplicateElimination = False,
    sampling: Any = None,
    evaluate: Any = None,
) -> NCMOWOAArrays:
    """Run NCMOWOA (SPEC §6) for ``n_iter`` WOA iterations on plain arrays; same result as pymoo.

    Equals ``minimize(problem, NCMOWOA(pop_size, ...), ("n_gen", n_iter + 1), seed=seed)``
    (or ``setup`` + ``run``): the same generator ``np.random.default_rng(seed)``, the same
    draws in the same order (the initial sampling, then per iteration `woa_draws` and the
    tie-breaking permutation of `rank_and_crowding`) and the same array functions, so the
    final X, F and optimum are identical bit for bit — without pymoo's Population,
    Individual and Evaluator objects, whose bookkeeping costs several times the algorithm.
    The keyword arguments are those of `NCMOWOA` that this engine supports (the ones in the
    signature; not ``repair``, ``callback`` or pymoo's other ``Algorithm`` options), and
    ``n_iter`` is both the run's length and the a-schedule's Tp. ``evaluate(X) -> (F, G)``
    or ``(F, G, H)`` may replace ``problem.evaluate`` (e.g. a vectorised model called
    directly); it must return the values ``problem.evaluate`` would (G or H None where the
    problem has none). Uses ``pop_size * (n_iter + 1)`` evaluations when the initial
    sampling has ``pop_size`` rows; each iteration evaluates one offspring per whale, so a
    smaller sampling uses fewer while the population grows (4 rows, ``pop_size=12``,
    ``n_iter=8``: 4 + 4 + 8 + 6 x 12 = 88).
    """
    check_int("n_iter", n_iter, 0)
    _check_options(pop_size, n_leaders, infeasible_leader, spiral_q, crowding_func)
    pop_size, n_iter, n_leaders = int(pop_size), int(n_iter), int(n_leaders)
    constrain_first_iteration = check_bool("constrain_first_iteration", constrain_first_iteration)
    leader_feasibility_first = check_bool("leader_feasibility_first", leader_feasibility_first)
    eliminate_duplicates = check_eliminate_duplicates(eliminate_duplicates)
    check_vector_problem("NCMOWOA", problem)
    rs = np.random.default_rng(seed)
    nds = NonDominatedFronts()
    survival_crowding = crowding_function(crowding_func)
    leader_crowding = crowding_function(crowding_func)
    xl, xu = problem.bounds()
    has_constraints = problem.has_constraints()

    def evaluated(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if evaluate is None:
            F, G, H = _pymoo_evaluate(problem, X)
        else:
            out = evaluate(X)
            F, G, H = out if len(out) == 3 else (*out, None)
        F = np.asarray(F, dtype=float).reshape(len(X), -1)
        G = np.empty((len(X), 0)) if G is None else np.asarray(G, dtype=float).reshape(len(X), -1)
        return (F, G, *constraint_violation(G, H, len(X)))

    X = initial_positions(problem, pop_size, rs, sampling)
    F, G, cv, feas = evaluated(X)
    n_eval = len(X)
    opt, leader = archive_rank(
        X, F, cv, feas, nds, leader_crowding, n_leaders, leader_feasibility_first, infeasible_leader
    )
    for t in range(n_iter):
        n, d = X.shape
        r1, r2, p, l, rand_idx = woa_draws(rs, n, d)
        X1 = woa_step(X, leader, a_schedule(t, n_iter), r1, r2, p, l, rand_idx, spiral_q, xl, xu)
        F1, G1, cv1, feas1 = evaluated(X1)
        n_eval += len(X1)
        Xm, Fm, Gm = np.concatenate([X, X1]), np.concatenate([F, F1]), np.concatenate([G, G1])
        cvm, feasm = np.concatenate([cv, cv1]), np.concatenate([feas, feas1])
        constrained = (constrain_first_iteration or t > 0) and has_constraints
        idx = ncess(
            Fm,
            cvm,
            feasm,
            pop_size,
            rs,
            nds,
            survival_crowding,
            constrained,
            X=Xm if eliminate_duplicates else None,
        )
        X, F, G, cv, feas = Xm[idx], Fm[idx], Gm[idx], cvm[idx], feasm[idx]
        opt, leader = archive_rank(
            X,
            F,
            cv,
            feas,
            nds,
            leader_crowding,
            n_leaders,
            leader_feasibility_first,
            infeasible_leader,
        )
    return NCMOWOAArrays(X=X, F=F, G=G, CV=cv, opt=optimum_rows(opt, X, F), n_eval=n_eval)
