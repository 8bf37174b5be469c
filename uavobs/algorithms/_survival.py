"""pymoo's survival kernels with the same results and fewer numpy calls (NCMOWOA, MOEDO, MOPSO).

NCMOWOA's planner runs rank-and-crowding twice per generation, 31 generations per step and
300 steps per paper loop, on archives of at most 100 points: there the time goes to numpy
and Python call overhead, not to arithmetic.

- `CrowdingDistance`, pymoo's "cd" crowding (``calc_crowding_distance``). pymoo sorts the
  front's columns and maps them back with 2-D fancy indexing (``F[I, np.arange(n_obj)]``,
  ``dist[J, np.arange(n_obj)]``); here each objective is one contiguous row, gathered and
  scattered through flat indices.
- `NonDominatedFronts`, pymoo's ``NonDominatedSorting`` (the default method, moocore's
  ``pareto_rank``) without the copy, the ``ranks.max()`` and the generic keyword handling
  it pays per call.
- `randomized_argsort`, pymoo's ``randomized_argsort(method="numpy")`` without its
  random-state decorator.

Each gives pymoo's answer bit for bit wherever pymoo's is right (the same values, the same
fronts in the same order, the same random draws), so a run is the same with either. With
infinite objectives and three or more objectives moocore 0.3.2, so pymoo's sorting, fails:
on -inf it can crash the interpreter, on +inf it can return wrong fronts (161 of 500 random
3-objective fronts with a few +inf, 2 of 500 4-objective ones, against a brute-force
ranking: ``benchmarks/moocore_inf.py``); `NonDominatedFronts` gives the true fronts in
both cases. ``tests/test_fast_survival.py`` compares the kernels with pymoo's on fronts
with ties, copies, constant columns, infinities and NaN.

``python benchmarks/bench_survival.py --write`` (``benchmarks/results/survival.txt``)
times them against pymoo's in one process: on an AMD EPYC host, 49 against 128 µs (51
points) and 32 against 126 µs (100 points) for the crowding distance, 40 against 45 µs for
the fronts of 95 points, 13.5 against 23.1 µs for the argsort of 50 values; the planner's
step (first 40 steps of the paper loop, alternating per step) 27.6 against 31.7 ms, its
algorithm's part 12.7 against 16.8 ms, with the same results. The absolute times move with
the host (an earlier run gave 44.3 against 50.9 ms per step); the step ratio stayed at
0.86-0.87.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from moocore import pareto_rank
from pymoo.operators.survival.rank_and_crowding.metrics import CrowdingDiversity
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

__all__ = ["CrowdingDistance", "NonDominatedFronts", "crowding_distance", "randomized_argsort"]


def crowding_distance(F: np.ndarray) -> np.ndarray:
    """Crowding distance of each row of F (n, m), as pymoo's ``get_crowding_function("cd")``.

    Fronts of at most two points get infinity everywhere. Otherwise each objective is
    sorted stably (pymoo's mergesort), its gaps to the previous and next point (infinite
    at the ends) are divided by the objective's range (a constant objective adds 0), and
    the sum over objectives is divided by m. Dimensionless, ≥ 0 or infinite.
    """
    F = np.asarray(F, dtype=float)
    n, m = F.shape
    if n <= 2:
        return np.full(n, np.inf)
    Ft = F.T.copy()  # (m, n): each objective contiguous
    # position of the k-th smallest value of objective j in the flattened Ft
    flat = Ft.argsort(axis=1, kind="stable")
    flat += _row_offsets(m, n)
    flat = flat.ravel()
    # the sorted objectives between -inf and +inf, as pymoo's two vstacks
    P = np.empty((m, n + 2))
    P[:, 0] = -np.inf
    P[:, n + 1] = np.inf
    P[:, 1 : n + 1] = Ft.take(flat).reshape(m, n)
    # max - min of the sorted values: NaN sorts last, so a NaN range stays NaN
    norm = P[:, n] - P[:, 1]
    np.copyto(norm, np.nan, where=norm == 0)
    gaps = P[:, 1:] - P[:, :-1]  # (m, n + 1): gap k lies between sorted points k-1 and k
    gaps /= norm[:, None]
    np.copyto(gaps, 0.0, where=np.isnan(gaps))
    per_objective = gaps[:, :-1] + gaps[:, 1:]  # distance to last + distance to next
    unsorted = np.empty(m * n)
    unsorted[flat] = per_objective.ravel()
    if m == 2:
        # the row sum of two terms is their one addition, in either order: every term is
        # +0, positive or +inf here (gaps of sorted values, NaN set to 0), so no signed
        # zero or NaN can tell the orders apart
        total = unsorted[:n] + unsorted[n:]
        total /= m
        return total
    # summed along rows of a C-ordered (n, m) array, as pymoo's: from m = 8 numpy sums a
    # contiguous row in another order than a strided one (1e-17 apart, which reorders ties)
    return np.ascontiguousarray(unsorted.reshape(m, n).T).sum(axis=1) / m


@functools.lru_cache(maxsize=64)
def _row_offsets(m: int, n: int) -> np.ndarray:
    """(m, 1) offsets 0, n, ..., (m - 1) n of the rows of a flattened (m, n) array
    (read-only, built once per shape)."""
    offsets = np.arange(0, m * n, n)[:, None]
    offsets.flags.writeable = False
    return offsets


class CrowdingDistance(CrowdingDiversity):
    """pymoo's "cd" crowding metric (a ``CrowdingDiversity``) computed by `crowding_distance`.

    A drop-in for ``get_crowding_function("cd")`` in ``RankAndCrowding`` or NCESS: the same
    values, so the same survivors and the same random tie-breaking.
    """

    def do(self, F: np.ndarray, n_remove: int = 0, **kwargs: Any) -> np.ndarray:
        """The crowding distance of each row of ``F`` (``n_remove`` is not used)."""
        return crowding_distance(F)

    def _do(self, F: np.ndarray, n_remove: int | None = None, **kwargs: Any) -> np.ndarray:
        return crowding_distance(F)


class NonDominatedFronts(NonDominatedSorting):
    """pymoo's ``NonDominatedSorting()`` with less overhead per call; the same fronts.

    Fronts by moocore's ``pareto_rank``, as pymoo's default method: ``do(F)`` lists the
    index arrays of the fronts in rank order, each in increasing index order, stopping
    once ``n_stop_if_ranked`` points are ranked; ``only_non_dominated_front=True`` returns
    the first front. Any other setting (an ``epsilon``, a ``dominator``, ``return_rank``,
    ``n_fronts``, extra keywords) goes to pymoo's own ``do``.

    With three or more objectives (and no ``dominator``), infinite values are first mapped
    to finite ones in the same order (`_finite_stand_ins`), on pymoo's path as well:
    moocore 0.3.2's ``pareto_rank`` can crash the interpreter (a segmentation fault) on
    -inf there (on most random 3-objective fronts with a few -inf, on some 4-objective ones
    with ties), and pymoo's sorting with it; on +inf it can return wrong fronts
    (``[[1], [0, 2]]`` for (3,3,3), (1,3,1), (inf,2,3), whose true fronts are
    ``[[1, 2], [0]]``). The map keeps every comparison, so the fronts are those of the
    original values.
    """

    def do(
        self,
        F: np.ndarray,
        return_rank: bool = False,
        only_non_dominated_front: bool = False,
        n_stop_if_ranked: int | None = None,
        n_fronts: int | None = None,
        **kwargs: Any,
    ) -> Any:
        """pymoo's ``NonDominatedSorting.do`` (same arguments and answer), with infinities in
        three or more objectives ranked through finite stand-ins of the same order."""
        F = np.asarray(F, dtype=float)
        if self.dominator is None:
            if self.epsilon is not None:
                # pymoo's epsilon: F - epsilon is ranked. Shifted before the stand-ins, which
                # the shift could otherwise round onto the values they stand beside
                F = F - self.epsilon
            if F.ndim == 2 and F.shape[1] >= 3:
                F = _finite_stand_ins(F)  # every call that reaches moocore, pymoo's too
        if (
            self.dominator is not None
            or return_rank
            or n_fronts is not None
            or kwargs
            or not len(F)
        ):
            # pymoo's own do, without the epsilon already applied
            plain = NonDominatedSorting(method=self.method, dominator=self.dominator)
            return plain.do(
                F, return_rank, only_non_dominated_front, n_stop_if_ranked, n_fronts, **kwargs
            )
        ranks = _pareto_rank(F)
        if only_non_dominated_front:
            return (ranks == 0).nonzero()[0]
        fronts = []
        n_ranked = 0
        rank = 0
        while True:
            front = (ranks == rank).nonzero()[0]
            if len(front) == 0:  # ranks run 0, 1, ..., max without a gap
                break
            fronts.append(front)
            n_ranked += len(front)
            rank += 1
            if n_stop_if_ranked is not None and n_ranked >= n_stop_if_ranked:
                break  # after the front, as pymoo: at least one front is returned
        return fronts


try:  # moocore's C kernel, as moocore.pareto_rank calls it
    from moocore._moocore import DIMENSION_MAX as _DIMENSION_MAX
    from moocore._moocore import ffi as _ffi
    from moocore._moocore import lib as _lib

    _C_PARETO_RANK = _lib.pareto_rank
except (ImportError, AttributeError):  # another moocore layout: its public function
    _C_PARETO_RANK = None


def _c_pareto_rank(F: np.ndarray) -> np.ndarray:
    n, m = F.shape
    ranks = np.empty(n, dtype=np.intc)
    _C_PARETO_RANK(
        _ffi.from_buffer("int []", ranks),
        _ffi.from_buffer("double []", F),
        _ffi.cast("size_t", n),
        _ffi.cast("uint_fast8_t", m),
    )
    return ranks


def _c_kernel_agrees() -> bool:
    """The direct call is moocore's private interface (written against moocore 0.3.2): used
    only on a moocore 0.3.x, and only if it gives moocore.pareto_rank's own answer on fronts
    with ties, copies and several ranks in 2, 3 and 4 objectives, so that another moocore's
    C signature, rank convention or wrapper falls back to the public function instead of
    ranking wrongly. (Finite fronts only: moocore 0.3.2 itself can crash on non-finite
    3-objective fronts, which `NonDominatedFronts` maps to finite stand-ins first.)"""
    import moocore

    if _C_PARETO_RANK is None or not str(getattr(moocore, "__version__", "")).startswith("0.3."):
        return False  # a moocore this was not written against: its public function
    rng = np.random.default_rng(0)
    try:
        for m in (2, 3, 4):
            F = np.ascontiguousarray(rng.integers(0, 5, size=(40, m)).astype(float))
            if not np.array_equal(_c_pareto_rank(F), pareto_rank(F)):
                return False
    except Exception:  # a changed signature (cffi's TypeError) or anything else
        return False
    return True


_C_PARETO_RANK_OK = _c_kernel_agrees()


def _pareto_rank(F: np.ndarray) -> np.ndarray:
    """``moocore.pareto_rank(F)`` for a float64 F (n, m): the same C call on the same
    numbers, without the wrapper's argument handling (``maximise`` parsing and conversions,
    half of its time on the planner's fronts of 50-100 points). Any case the wrapper
    treats specially (fewer than 2 or more than DIMENSION_MAX objectives, another dtype or
    shape) goes to moocore's function itself."""
    if (
        not _C_PARETO_RANK_OK
        or F.ndim != 2
        or F.dtype != np.float64
        or not 2 <= F.shape[1] <= _DIMENSION_MAX
    ):
        return pareto_rank(F)
    return _c_pareto_rank(np.ascontiguousarray(F))


def _finite_stand_ins(F: np.ndarray) -> np.ndarray:
    """F with each column's -inf (+inf) replaced by the next float below (above) its finite
    values: every <, = and > between two entries of a column is unchanged, so is Pareto
    dominance. F itself if it has no infinite value.

    Works around moocore 0.3.2, whose ``pareto_rank`` can segfault on -inf with three or
    more objectives (``tests/test_fast_survival.py`` shows it in a subprocess) and rank
    +inf wrongly there.
    """
    inf = np.isinf(F)
    if not inf.any():
        return F
    F = F.copy()
    for j in np.flatnonzero(inf.any(axis=0)):
        col = F[:, j]
        finite = col[np.isfinite(col)]
        lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 0.0)
        with np.errstate(over="ignore"):  # at ±1.8e308 the next float is ±inf: refused below
            below, above = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        if np.isinf(below) or np.isinf(above):
            raise ValueError(
                f"F: objective {j} holds infinite values beside finite ones at the limit of "
                "float64 (±1.8e308), which cannot be ordered by finite stand-ins"
            )
        col[col == -np.inf] = below
        col[col == np.inf] = above
    return F


def randomized_argsort(
    A: np.ndarray, order: str = "ascending", random_state: np.random.Generator | None = None
) -> np.ndarray:
    """pymoo's ``randomized_argsort(A, method="numpy", order=order, random_state=...)``.

    Shuffle by ``random_state.permutation(len(A))`` (the one draw), sort the shuffled
    values by numpy's quicksort and map back, so that ties come in random order; reversed
    for ``order="descending"``. Indices into A.
    """
    if random_state is None:
        raise TypeError("random_state: a numpy Generator is required")
    if order not in ("ascending", "descending"):
        raise ValueError(f"order: must be 'ascending' or 'descending', got {order!r}")
    P = random_state.permutation(len(A))
    I = P[A[P].argsort(kind="quicksort")]  # noqa: E741 (pymoo's name)
    return I[::-1] if order == "descending" else I
