"""pymoo's crowding distance ("cd") with the same arithmetic and fewer numpy calls.

pymoo's ``calc_crowding_distance`` sorts the front's columns and maps them back with 2-D
fancy indexing (``F[I, np.arange(n_obj)]``, ``dist[J, np.arange(n_obj)]``), whose cost grows
quickly with the front: 75 µs for 51 points and 150 µs for 100 points of a two-objective
front on the AMD EPYC host of ``benchmarks/results/loop.txt``, where NCMOWOA's planner
calls it 61 times per step (8.4 ms of a 57 ms step). `CrowdingDistance` does the same
operations on each objective as one contiguous row (flat gathers and one scatter in place
of the fancy indexing and the inverse argsort): 50 µs at either size there, and the same
values bit for bit, including ties, copies, constant columns, infinities and NaN
(``tests/test_crowding.py`` compares it with pymoo's on such fronts).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.operators.survival.rank_and_crowding.metrics import CrowdingDiversity

__all__ = ["CrowdingDistance", "crowding_distance"]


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
    flat = np.argsort(Ft, axis=1, kind="stable")
    flat += np.arange(0, m * n, n)[:, None]
    flat = flat.ravel()
    # the sorted objectives between -inf and +inf, as pymoo's two vstacks
    P = np.empty((m, n + 2))
    P[:, 0] = -np.inf
    P[:, n + 1] = np.inf
    P[:, 1 : n + 1] = Ft.ravel()[flat].reshape(m, n)
    # max - min of the sorted values: NaN sorts last, so a NaN range stays NaN
    norm = P[:, n] - P[:, 1]
    norm[norm == 0] = np.nan
    gaps = P[:, 1:] - P[:, :-1]  # (m, n + 1): gap k lies between sorted points k-1 and k
    gaps /= norm[:, None]
    gaps[np.isnan(gaps)] = 0.0
    per_objective = gaps[:, :-1] + gaps[:, 1:]  # distance to last + distance to next
    unsorted = np.empty(m * n)
    unsorted[flat] = per_objective.ravel()
    return unsorted.reshape(m, n).T.sum(axis=1) / m


class CrowdingDistance(CrowdingDiversity):
    """pymoo's "cd" crowding metric (a ``CrowdingDiversity``) computed by `crowding_distance`.

    A drop-in for ``get_crowding_function("cd")`` in ``RankAndCrowding`` or NCESS: the same
    values, so the same survivors and the same random tie-breaking.
    """

    def do(self, F: np.ndarray, n_remove: int = 0, **kwargs: Any) -> np.ndarray:
        return crowding_distance(F)

    def _do(self, F: np.ndarray, n_remove: int | None = None, **kwargs: Any) -> np.ndarray:
        return crowding_distance(F)
