"""Constraint-aware MOPSO (Coello Coello, Pulido & Lechuga 2004) as a pymoo ``Algorithm``.

Reference: C. A. Coello Coello, G. T. Pulido, M. S. Lechuga, "Handling multiple objectives
with particle swarm optimization", IEEE Trans. Evol. Comput. 8(3), 256-279, 2004.

The module holds small vectorised building blocks (grid, roulette, truncation, pbest rule,
bound handling, mutation) that the :class:`MOPSO` class composes; each is a pure function of
numpy arrays and a ``numpy.random.Generator`` so it can be tested on its own.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.algorithm import Algorithm
from pymoo.core.initialization import Initialization
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.sampling import Sampling
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.util.display.multi import MultiObjectiveOutput
from pymoo.util.optimum import filter_optimum

from uavobs._checks import check_int, check_real
from uavobs._plain import settings_repr
from uavobs.algorithms._own import owned_copy
from uavobs.algorithms._survival import NonDominatedFronts
from uavobs.algorithms._termination import (
    check_algorithm_kwargs,
    current_horizon,
    default_termination_for,
    describe_termination,
)
from uavobs.algorithms._variables import check_infills, check_vector_problem, sampling_setting
from uavobs.algorithms.ncmowoa import check_finite_start

#: Numerator of the hypercube fitness x / (particles in the cube); the paper uses x = 10.
#: Roulette probabilities are normalised, so any x > 0 gives the same draws.
HYPERCUBE_FITNESS_X = 10.0


# ---------------------------------------------------------------------------------------------
# Adaptive grid
# ---------------------------------------------------------------------------------------------


def _finite_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    xl, xu = problem.bounds()
    if xl is None or xu is None or not (np.all(np.isfinite(xl)) and np.all(np.isfinite(xu))):
        raise ValueError("MOPSO needs finite lower and upper bounds (problem.xl, problem.xu)")
    return np.asarray(xl, dtype=float), np.asarray(xu, dtype=float)


def grid_bounds(F: ArrayLike, n_divisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Return (lower, width) of the adaptive hypercube grid around the objective vectors F.

    As in the authors' reference code (``makeHyper``): per objective j the cell width is
    w_j = (max F_j − min F_j) / (n_divisions − 1) and the grid starts at min F_j − w_j / 2, so
    the n_divisions cells cover [min − w/2, max + w/2] and the extreme points sit in the
    middle of the first and last cells. A degenerate axis (max = min) gets the smallest
    positive width at that value, so any later point that differs on that axis lies outside
    and triggers a recomputation (the reference code's width 1 would freeze such a grid).
    Units: those of F.
    """
    F = np.asarray(F, dtype=float)
    lo, hi = F.min(axis=0), F.max(axis=0)
    width = (hi - lo) / (n_divisions - 1)
    tiny = np.spacing(np.maximum(np.abs(lo), 1.0)) * n_divisions
    width = np.where(width > 0, width, tiny)
    return lo - width / 2.0, width


def hypercube_indices(
    F: ArrayLike, lower: ArrayLike, width: np.ndarray, n_divisions: int
) -> tuple[np.ndarray, np.ndarray]:
    """Return the integer hypercube coordinates of each row of F and whether it is inside.

    idx_ij = floor((F_ij − lower_j) / width_j); row i is inside the grid when
    0 ≤ idx_ij < n_divisions for every objective j (the reference code's ``locHyper``).
    """
    idx = np.floor((np.asarray(F, dtype=float) - lower) / width)
    inside = np.all((idx >= 0) & (idx < n_divisions), axis=1)
    return np.clip(idx, 0, n_divisions - 1).astype(np.int64), inside


def cube_labels(idx: np.ndarray) -> np.ndarray:
    """Return a label 0..k−1 per row of hypercube coordinates, equal rows sharing a label.

    Labels come from ``np.unique`` over rows, so the number of objectives is not limited by
    the size of a flattened n_divisions**n_obj index.
    """
    if len(idx) == 0:
        return np.zeros(0, dtype=np.int64)
    _, labels = np.unique(idx, axis=0, return_inverse=True)
    return labels.reshape(-1).astype(np.int64)


def hypercube_roulette(
    counts: ArrayLike,
    size: int,
    random_state: np.random.Generator,
    x: float = HYPERCUBE_FITNESS_X,
) -> np.ndarray:
    """Draw ``size`` hypercubes by roulette wheel on the fitness x / count (paper, sec. IV).

    ``counts[c]`` is the number of repository members in cube c; empty cubes have no
    fitness and are never drawn. Sparse cubes are favoured: P(c) ∝ 1 / counts[c].
    """
    counts = np.asarray(counts)
    occupied = np.flatnonzero(counts > 0)
    if len(occupied) == 0:
        raise ValueError("hypercube_roulette needs at least one occupied hypercube")
    fitness = x / counts[occupied]
    return occupied[random_state.choice(len(occupied), size=size, p=fitness / fitness.sum())]


def select_leaders(
    labels: ArrayLike,
    size: int,
    random_state: np.random.Generator,
    x: float = HYPERCUBE_FITNESS_X,
) -> np.ndarray:
    """Return ``size`` repository indices: a cube by roulette, then a member of it uniformly.

    ``labels`` is the cube label (0..k−1) of each repository member. This is the paper's
    choice of REP[h], drawn independently for every particle (as the reference code's
    ``lead`` does inside the particle loop).
    """
    labels = np.asarray(labels)
    counts = np.bincount(labels)
    cubes = hypercube_roulette(counts, size, random_state, x)
    order = np.argsort(labels, kind="stable")
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    offset = np.floor(random_state.random(size) * counts[cubes]).astype(np.int64)
    return order[starts[cubes] + offset]


def truncate_by_density(
    labels: ArrayLike, max_size: int, random_state: np.random.Generator
) -> np.ndarray:
    """Return a boolean mask keeping ``max_size`` members, removing from the most crowded cubes.

    Equivalent to removing, one at a time, a random member of a most crowded hypercube
    (ties between cubes broken at random) until ``max_size`` remain — the paper's rule that
    particles in less populated regions have priority — computed at once by water-filling:
    every cube keeps min(count, L) members for the largest level L that fits, and the
    remaining slots go to randomly chosen cubes that had more than L.
    """
    labels = np.asarray(labels)
    n = len(labels)
    if n <= max_size:
        return np.ones(n, dtype=bool)
    counts = np.bincount(labels)
    levels = np.arange(counts.max() + 1)
    kept_at_level = np.minimum(counts[None, :], levels[:, None]).sum(axis=1)
    level = int(levels[kept_at_level <= max_size].max())
    keep = np.minimum(counts, level)
    n_extra = max_size - int(keep.sum())
    if n_extra > 0:
        above = np.flatnonzero(counts > level)
        keep[random_state.choice(above, size=n_extra, replace=False)] += 1
    # a random rank inside each cube decides which members survive
    order = np.lexsort((random_state.random(n), labels))
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n) - starts[labels[order]]
    return rank < keep[labels]


# ---------------------------------------------------------------------------------------------
# Feasibility-first comparisons
# ---------------------------------------------------------------------------------------------


def dominates(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-wise Pareto dominance (minimisation): A_i ≤ B_i everywhere and < somewhere."""
    return np.all(A <= B, axis=1) & np.any(A < B, axis=1)


INFEASIBLE_REPOSITORY_RULES = ("min_cv", "cv_front")
BOUND_HANDLING_RULES = ("reverse", "clip")


def _defined(F: np.ndarray, CV: np.ndarray) -> np.ndarray:
    """Rows with finite objectives and a defined (not NaN) violation."""
    return np.all(np.isfinite(F), axis=1) & ~np.isnan(CV)


def feasible_first_front(F: ArrayLike, CV: ArrayLike, infeasible: str = "min_cv") -> np.ndarray:
    """Return the indices of the repository a candidate set (F, CV) yields, feasibility first.

    If any candidate is feasible (CV ≤ 0): the non-dominated feasible ones — a feasible
    solution always beats an infeasible one. While none is feasible, ``infeasible`` decides:

    - ``"min_cv"``: the least-violating solutions, i.e. those whose CV equals the minimum,
      reduced to the non-dominated among them. This is the non-dominated set under the
      2004 paper's constraint rule (feasible beats infeasible, lower violation beats
      higher), with Pareto dominance on F deciding between equal violations.
    - ``"cv_front"``: the solutions non-dominated in (CV, f1, ..., fM), i.e. the violation
      counts as one more objective until something is feasible. The least-violating
      solutions are always in it; it also keeps trade-offs, so the swarm has more than one
      leader while it searches for the feasible region.

    A solution with a non-finite objective or an undefined (NaN) violation never enters, so
    the result is empty when no candidate has both.
    Solutions with identical (F, CV) are kept once (the last one, i.e. the newest when the
    candidates are ordered old → new), as the reference code replaces a repository member
    by an equal newcomer.
    """
    if infeasible not in INFEASIBLE_REPOSITORY_RULES:
        raise ValueError(
            f"infeasible must be one of {INFEASIBLE_REPOSITORY_RULES}, got {infeasible!r}"
        )
    F = np.asarray(F, dtype=float)
    CV = np.asarray(CV, dtype=float).reshape(-1)
    valid = _defined(F, CV)
    feasible = valid & (CV <= 0.0)
    if feasible.any():
        cand, G = np.flatnonzero(feasible), F
    elif not valid.any():
        return np.zeros(0, dtype=np.int64)
    elif infeasible == "min_cv":
        cand, G = np.flatnonzero(valid & (CV == CV[valid].min())), F
    else:
        cand, G = np.flatnonzero(valid), np.column_stack([CV, F])
    front = cand[NonDominatedFronts().do(G[cand], only_non_dominated_front=True)]
    # drop duplicates, keeping the newest copy
    rows = np.column_stack([F[front], CV[front]])
    _, first_in_reversed = np.unique(rows[::-1], axis=0, return_index=True)
    return np.sort(front[len(front) - 1 - first_in_reversed])


def pbest_replace(
    F_new: np.ndarray,
    CV_new: ArrayLike,
    F_pbest: np.ndarray,
    CV_pbest: ArrayLike,
    random_state: np.random.Generator,
) -> np.ndarray:
    """Return a mask of particles whose personal best becomes the new position (paper, 7f).

    Feasibility first: a feasible position beats an infeasible one, and between two
    infeasible ones the smaller CV wins. Otherwise (both feasible, or equal CV) Pareto
    dominance decides; if neither dominates the other one of the two is kept at random
    (probability 1/2 each, a coin drawn for every particle). A position with a non-finite
    objective or a NaN violation never replaces a personal best, and such a personal best is
    replaced by any position that has neither.
    """
    CV_new = np.asarray(CV_new, dtype=float).reshape(-1)
    CV_pbest = np.asarray(CV_pbest, dtype=float).reshape(-1)
    coin = random_state.random(len(CV_new)) < 0.5
    feas_new, feas_pb = CV_new <= 0.0, CV_pbest <= 0.0
    new_dom = dominates(F_new, F_pbest)
    pb_dom = dominates(F_pbest, F_new)
    by_dominance = new_dom | (~pb_dom & coin)
    by_violation = np.where(
        feas_new != feas_pb, feas_new, np.where(CV_new == CV_pbest, by_dominance, CV_new < CV_pbest)
    )
    rule = np.where(feas_new & feas_pb, by_dominance, by_violation)
    valid_new = _defined(F_new, CV_new)
    return np.where(valid_new & _defined(F_pbest, CV_pbest), rule, valid_new)


# ---------------------------------------------------------------------------------------------
# Moves
# ---------------------------------------------------------------------------------------------


def enforce_bounds(
    X: np.ndarray, V: np.ndarray, xl: np.ndarray, xu: np.ndarray, rule: str = "reverse"
) -> tuple[np.ndarray, np.ndarray]:
    """Clip positions to [xl, xu]; with ``rule="reverse"`` also multiply their velocity by −1.

    ``"reverse"`` is the paper's step 7c: a decision variable that leaves its bounds takes
    the bound's value and its velocity is reversed so the particle searches in the opposite
    direction. ``"clip"`` keeps the velocity (not the published rule; on ZDT1, whose
    optimum lies on the bounds x_i = 0, it converges much faster: benchmarks/mopso_audit.py).
    """
    if rule == "clip":
        return np.clip(X, xl, xu), V
    out = (X < xl) | (X > xu)
    return np.clip(X, xl, xu), np.where(out, -V, V)


def mutation_probability(t: int, n_iter: int, mutation_rate: float) -> float:
    """Return (1 − t / (n_iter · pM))^1.5 for t < n_iter · pM, else 0 (paper, sec. IV-B).

    This one factor is both the share of particles mutated and the fraction of each
    variable's range the mutation may move over; t = 0, 1, ... counts PSO iterations.
    """
    horizon = n_iter * mutation_rate
    if horizon <= 0 or t >= horizon:
        return 0.0
    return float((1.0 - t / horizon) ** 1.5)


def mopso_mutation(
    X: ArrayLike,
    xl: np.ndarray,
    xu: np.ndarray,
    t: int,
    n_iter: int,
    mutation_rate: float,
    random_state: np.random.Generator,
    range_scale: float = 1.0,
) -> np.ndarray:
    """Apply the paper's non-uniform mutation to every row of X (sec. IV-B, Fig. 3).

    With p = :func:`mutation_probability`, each particle is mutated with probability p; a
    mutated particle gets one uniformly chosen variable k redrawn uniformly from
    [max(xl_k, x_k − r), min(xu_k, x_k + r)] with r = p · (xu_k − xl_k). At t = 0 every
    particle is mutated over the full range of a variable; both the share and the range
    shrink with t and vanish at t = n_iter · pM. (The authors' C code uses r/2:
    ``range_scale=0.5``; ``benchmarks/mopso_audit.py`` measures it.)
    """
    X = np.array(X, dtype=float, copy=True)
    n: int  # declared: numpy's stubs give Any, and the draws below would type as scalars
    d: int
    n, d = X.shape
    p = mutation_probability(t, n_iter, mutation_rate)
    # draws are made whatever p is, so the stream does not depend on the schedule
    hit = random_state.random(n) < p
    k = random_state.integers(0, d, size=n)
    u = random_state.random(n)
    rows = np.flatnonzero(hit)
    if len(rows) == 0:
        return X
    kk = k[rows]
    r = range_scale * p * (xu[kk] - xl[kk])
    lo = np.maximum(xl[kk], X[rows, kk] - r)
    hi = np.minimum(xu[kk], X[rows, kk] + r)
    X[rows, kk] = lo + u[rows] * (hi - lo)
    return X


def _velocities(pop: Population, n_var: int) -> np.ndarray:
    """The velocities of the particles of ``pop``, shape (n, n_var); 0 for a particle that
    has none (a new Individual a callback put in ``pop``: it starts at rest, as the initial
    particles do)."""
    V = [ind.get("V") for ind in pop]
    return np.array([np.zeros(n_var) if v is None else v for v in V], dtype=float)


# ---------------------------------------------------------------------------------------------
# The algorithm
# ---------------------------------------------------------------------------------------------


class MOPSO(Algorithm):
    """Constraint-aware MOPSO of Coello Coello, Pulido & Lechuga (IEEE TEVC 8(3), 2004).

    One iteration (paper, sec. IV, step 7), for every particle i:

    - leader REP[h]: a hypercube of the repository's adaptive grid is drawn by roulette
      wheel on the fitness x / (members in the cube), x = 10, then a member of it uniformly
      (:func:`select_leaders`), independently per particle as in the authors' code;
    - velocity v = w·v + c1·r1·(pbest − x) + c2·r2·(REP[h] − x), r1, r2 ~ U(0, 1) drawn per
      component; position x = x + v; no velocity clamp (the paper has none);
    - bounds (7c): a component leaving [xl, xu] is set to the bound and its velocity × (−1);
    - mutation (sec. IV-B): the non-uniform operator of :func:`mopso_mutation`, active while
      t < n_iter · mutation_rate (t = 0 on the first flight);
    - evaluation, then the repository update (7e), then the pbest update (7f).

    Repository (``self.repository``; pymoo's ``self.archive`` is left alone): the
    non-dominated solutions found so far under the feasibility-first rule of
    :func:`feasible_first_front` — the feasible non-dominated solutions, or, while none is
    feasible, the least-violating ones (``infeasible_repository="min_cv"``, the default and
    the 2004 paper's rule that lower violation wins) or the (CV, F) front (``"cv_front"``).
    It is rebuilt from (repository ∪ new positions) every iteration. The grid has
    ``n_divisions`` cells per objective (30 in the paper) around the repository
    (:func:`grid_bounds`) and is recomputed only when a member falls outside it or the
    repository turns feasible (the paper's adaptive grid). Above ``repository_size``,
    members are removed from the most crowded hypercubes (:func:`truncate_by_density`).
    This batch update keeps the set the paper's one-at-a-time insertion aims for; it differs
    only in that a newcomer in the most crowded cube may stay while an older member of that
    cube goes.

    pbest (7f, :func:`pbest_replace`): replaced when the new position dominates it, kept
    when dominated, picked at random when neither dominates; feasibility first (a feasible
    position beats an infeasible one, the smaller CV wins between infeasible ones).

    Initialisation as in the paper: positions from ``sampling`` (uniform in the bounds),
    velocities 0, pbest = initial positions, repository = their non-dominated set. A
    sampling array or Population with more rows than ``pop_size`` flies its first
    ``pop_size`` rows (all of them may enter the repository); one with fewer is filled up to
    ``pop_size`` particles uniform in the bounds, drawn from the algorithm's generator.
    The result is the repository once it holds a feasible solution (until then its one
    least-violating member, as NSGA-II reports). The repository and the personal bests own
    their members (copies) and take solutions only from ``tell``: a solution a callback
    sets on a particle of ``algorithm.pop`` moves that particle (its next flight starts
    there), but neither changes nor enters the repository or pbest: only the positions
    ``tell`` receives are candidates; a new Individual put in a particle's place starts
    at rest (velocity 0), and adding or removing particles is refused. No
    evaluation happens outside pymoo's infill/advance cycle, and the termination is never
    set here except as a default when ``n_iter`` is given without one.

    Parameters beyond the paper: ``w``, ``c1``, ``c2`` default to the uavobs paper's Table 4
    (0.45, 1.2, 1.2; the 2004 paper uses w = 0.4 and no acceleration factors, i.e. 1, 1);
    ``pop_size`` 50 (uavobs Table 2; 100 in the 2004 paper); ``repository_size`` defaults to
    ``pop_size`` (the 2004 paper uses 100, its population size). The mutation schedule
    needs the number of PSO iterations: ``n_iter`` if given (and then, without a
    termination, ``("n_gen", n_iter + 1)`` becomes the default termination), else it is
    read from the termination at setup (:func:`iterations_from_termination`); with neither,
    setup raises ``ValueError``. Problems need finite bounds.

    Measured (pop 100, 250 generations, seeds 1-3): ZDT1 median pymoo IGD 0.0239, limited by
    the velocity reversal at the bounds (ZDT1's optimum lies on x_i = 0); MW1 finds no
    feasible solution with ``"min_cv"`` (a single leader collapses the swarm) but does
    with ``"cv_front"`` (7 of seeds 1-10).

    Args:
        pop_size: number of particles.
        w: inertia weight.
        c1: cognitive acceleration coefficient (pbest term).
        c2: social acceleration coefficient (leader term).
        n_divisions: grid divisions per objective.
        mutation_rate: pM of the mutation schedule, in [0, 1]; 0 disables mutation.
        repository_size: maximum repository size (default ``pop_size``).
        infeasible_repository: ``"min_cv"`` or ``"cv_front"``, the repository while no
            feasible solution is known (see :func:`feasible_first_front`).
        n_iter: number of PSO iterations after the initial population (mutation horizon).
        bound_handling: ``"reverse"`` (the 2004 paper: clip and reverse the velocity) or
            ``"clip"`` (clip, keep the velocity: not the published rule; ZDT1 IGD ≈ 0.008
            instead of 0.024, see :func:`enforce_bounds`).
        sampling: initial sampling (default uniform random in the bounds).
        repair: a pymoo ``Repair`` applied to the unevaluated initial particles and to
            every new position after the flight, the bound rule and the mutation, before
            it is evaluated (the repaired position is the particle's; its velocity stays).
            None (default): no repair.
        output: pymoo display output (default ``MultiObjectiveOutput``).
        **kwargs: passed to pymoo's ``Algorithm`` (termination, seed, save_history, ...).
    """

    def __init__(
        self,
        pop_size: int = 50,
        w: float = 0.45,
        c1: float = 1.2,
        c2: float = 1.2,
        n_divisions: int = 30,
        mutation_rate: float = 0.5,
        repository_size: int | None = None,
        infeasible_repository: str = "min_cv",
        n_iter: int | None = None,
        bound_handling: str = "reverse",
        sampling: Sampling | Population | np.ndarray | None = None,
        output: Any = None,
        repair: Repair | None = None,
        **kwargs: Any,
    ) -> None:
        check_int("pop_size", pop_size, 1)
        check_real("w", w, 0.0, 1.0)
        check_real("c1", c1, 0.0)
        check_real("c2", c2, 0.0)
        check_int("n_divisions", n_divisions, 2)
        check_real("mutation_rate", mutation_rate, 0.0, 1.0)
        check_int("repository_size", repository_size, 1, allow_none=True)
        if infeasible_repository not in INFEASIBLE_REPOSITORY_RULES:
            raise ValueError(
                f"infeasible_repository must be one of {INFEASIBLE_REPOSITORY_RULES}, "
                f"got {infeasible_repository!r}"
            )
        check_int("n_iter", n_iter, 1, allow_none=True)
        if bound_handling not in BOUND_HANDLING_RULES:
            raise ValueError(
                f"bound_handling must be one of {BOUND_HANDLING_RULES}, got {bound_handling!r}"
            )
        kwargs = default_termination_for(n_iter, kwargs)
        check_algorithm_kwargs("MOPSO", kwargs)
        super().__init__(output=output if output is not None else MultiObjectiveOutput(), **kwargs)
        self.bound_handling = bound_handling
        self.pop_size = int(pop_size)
        self.w = float(w)
        self.c1 = float(c1)
        self.c2 = float(c2)
        self.n_divisions = int(n_divisions)
        self.mutation_rate = float(mutation_rate)
        self.repository_size = self.pop_size if repository_size is None else int(repository_size)
        self.infeasible_repository = infeasible_repository
        # pymoo's Algorithm.n_iter is the generation counter, so the horizon lives elsewhere
        self.n_iter_requested = None if n_iter is None else int(n_iter)
        self.max_iter: int | None = None
        self.repair = repair
        self.initialization = Initialization(
            sampling if sampling is not None else FloatRandomSampling(), repair=repair
        )
        self.repository: Population = Population.empty()
        self.pbest: Population | None = None
        self.grid_lower: np.ndarray | None = None
        self.grid_width: np.ndarray | None = None
        self.repository_labels = np.zeros(0, dtype=np.int64)
        self._repository_feasible = False
        self._pending_V: np.ndarray | None = None

    def __repr__(self) -> str:
        # pymoo fills in its own output; ``n_iter`` is pymoo's generation counter there
        return settings_repr(
            self,
            skip=("output",),
            values={
                "n_iter": self.n_iter_requested,
                "sampling": sampling_setting(self.initialization, None),
            },
        )

    @property
    def xl(self) -> np.ndarray:
        """The problem's lower bounds (read from ``self.problem`` at each use, so a wrapper
        that skips ``_setup``, e.g. pymoo's ``AdaptiveEpsilonConstraintHandling``, works)."""
        return _finite_bounds(self.problem)[0]

    @property
    def xu(self) -> np.ndarray:
        """The problem's upper bounds (see ``xl``)."""
        return _finite_bounds(self.problem)[1]

    def _setup(self, problem: Problem, **kwargs: Any) -> None:
        check_vector_problem("MOPSO", problem)
        _finite_bounds(problem)  # refused here, before anything is evaluated
        self.max_iter = None
        self._horizon()
        if not self.is_initialized:
            # a second setup of a swarm that has flown (pymoo allows it) keeps its archive
            self.repository = Population.empty()
            self.grid_lower = self.grid_width = None
            self.repository_labels = np.zeros(0, dtype=np.int64)
            self._repository_feasible = False

    def _horizon(self, swarm_size: int | None = None) -> int:
        """The number of iterations from ``n_iter`` or the current termination
        (`current_horizon`); the swarm keeps its size, so every flight evaluates
        ``swarm_size`` particles."""
        return current_horizon(
            self,
            self.n_iter_requested,
            lambda: (
                "MOPSO's mutation schedule needs the number of iterations, and the "
                f"termination {describe_termination(self.termination)} does not give one: "
                "use a termination with a generation or evaluation limit, e.g. ('n_gen', G), "
                "or MOPSO(n_iter=T)."
            ),
            swarm_size,
            swarm_size,
        )

    def _initialize_infill(self) -> Population:
        pop = self.initialization.do(
            self.problem, self.pop_size, algorithm=self, random_state=self.random_state
        )
        check_finite_start(pop.get("X"), self.problem, "MOPSO")
        n_short = self.pop_size - len(pop)
        if n_short > 0:
            # a sampling array or Population with fewer rows than pop_size: the swarm is
            # filled up with particles uniform in the bounds (the default sampling's draw)
            extra = FloatRandomSampling()(self.problem, n_short, random_state=self.random_state)
            if self.repair is not None:
                extra = self.repair(self.problem, extra, random_state=self.random_state)
            pop = Population.merge(pop, extra)
        return pop

    def _initialize_advance(self, infills: Population | None = None, **kwargs: Any) -> None:
        check_infills("MOPSO", infills, self.problem.n_obj)
        assert infills is not None  # checked
        # every initial point may enter the repository; a larger sampling than pop_size
        # (an array or Population given as ``sampling``) flies its first pop_size rows
        self._update_repository(infills)
        self.pop = infills[: self.pop_size] if len(infills) > self.pop_size else infills
        self.pop.set("V", np.zeros((len(self.pop), self.problem.n_var)))
        # pbest and the repository own their members: a callback that sets new values on a
        # particle of ``pop`` moves the particle only (see the class docstring)
        self.pbest = Population([owned_copy(ind) for ind in self.pop])

    def _infill(self) -> Population:
        rng = self.random_state
        assert self.pbest is not None  # set by _initialize_advance
        if len(self.pop) != len(self.pbest):
            raise ValueError(
                f"MOPSO: algorithm.pop holds {len(self.pop)} particles, the swarm "
                f"{len(self.pbest)} (one personal best each): a callback, or a caller between "
                "tell and ask, may replace particles of pop but not add or remove any"
            )
        X, V = self.pop.get("X"), _velocities(self.pop, self.problem.n_var)
        P = self.pbest.get("X")
        if len(self.repository) > 0:
            L = self.repository.get("X")[select_leaders(self.repository_labels, len(X), rng)]
        else:
            L = P  # empty repository (every evaluation so far NaN): no social pull
        r1, r2 = rng.random(X.shape), rng.random(X.shape)
        V = self.w * V + self.c1 * r1 * (P - X) + self.c2 * r2 * (L - X)
        xl, xu = _finite_bounds(self.problem)
        X, V = enforce_bounds(X + V, V, xl, xu, self.bound_handling)
        # t = 0 for the first flight: the initial population is pymoo's generation 1
        t = self.n_iter - 2
        X = mopso_mutation(X, xl, xu, t, self._horizon(len(X)), self.mutation_rate, rng)
        self._pending_V = V
        off = Population.new(X=X, V=V)
        if self.repair is not None:  # the repaired position is the particle's position
            off = self.repair(self.problem, off, random_state=self.random_state)
        return off

    def _advance(self, infills: Population | None = None, **kwargs: Any) -> None:
        check_infills("MOPSO", infills, self.problem.n_obj)
        assert infills is not None  # checked
        if len(infills) != len(self.pop):
            raise ValueError(
                f"MOPSO.tell: infills must be the {len(self.pop)} particles ask() gave, each "
                f"evaluated, got {len(infills)}"
            )
        if not infills.has("V"):
            # a caller built a new Population from the asked X: take the velocities we made
            infills.set("V", self._pending_V)
        self.pop = infills
        self._update_repository(infills)
        F_new, CV_new = infills.get("F", "CV")
        assert self.pbest is not None  # set by _initialize_advance
        F_pb, CV_pb = self.pbest.get("F", "CV")
        replace = pbest_replace(F_new, CV_new, F_pb, CV_pb, self.random_state)
        pbest = self.pbest.copy()
        for i in np.flatnonzero(replace):
            pbest[i] = owned_copy(infills[i])
        self.pbest = pbest

    def _update_repository(self, candidates: Population) -> None:
        n_own = len(self.repository)  # merged rows from n_own on are the new candidates
        merged = candidates if n_own == 0 else Population.merge(self.repository, candidates)
        F, CV = merged.get("F", "CV")
        CV = CV.reshape(-1)
        keep = feasible_first_front(F, CV, self.infeasible_repository)
        if len(keep) == 0:
            # nothing evaluated so far has finite objectives and a defined violation
            self.repository = Population.empty()
            self.repository_labels = np.zeros(0, dtype=np.int64)
            self.grid_lower = self.grid_width = None
            self._repository_feasible = False
            return
        repository, F = merged[keep], F[keep]
        feasible = bool(CV[keep[0]] <= 0.0)
        lower, width = self.grid_lower, self.grid_width  # both None, or both set
        if lower is not None and width is not None and feasible == self._repository_feasible:
            idx, inside = hypercube_indices(F, lower, width, self.n_divisions)
            recompute = not bool(inside.all())
        else:
            recompute = True
        if recompute:
            self.grid_lower, self.grid_width = grid_bounds(F, self.n_divisions)
            idx, _ = hypercube_indices(F, self.grid_lower, self.grid_width, self.n_divisions)
        labels = cube_labels(idx)
        if len(repository) > self.repository_size:
            mask = truncate_by_density(labels, self.repository_size, self.random_state)
            repository, idx, keep = repository[mask], idx[mask], keep[mask]
            labels = cube_labels(idx)
        for j in np.flatnonzero(keep >= n_own):
            repository[j] = owned_copy(repository[j])  # a candidate enters as a copy
        self.repository = repository
        self.repository_labels = labels
        self._repository_feasible = feasible

    def _set_optimum(self) -> None:
        if len(self.repository) == 0:
            self.opt = filter_optimum(self.pop, least_infeasible=True)
        elif self._repository_feasible:
            self.opt = self.repository
        else:
            # nothing feasible yet: one least-violating member, as NSGA-II reports (pymoo's
            # Algorithm.result reads X, F, G and CV from opt, so opt must be that one point)
            self.opt = filter_optimum(self.repository, least_infeasible=True)
