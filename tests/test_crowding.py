"""`CrowdingDistance` gives pymoo's "cd" crowding distance bit for bit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.operators.survival.rank_and_crowding.metrics import get_crowding_function

from uavobs.algorithms._crowding import CrowdingDistance, crowding_distance
from uavobs.algorithms.ncmowoa import crowding_function


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(
        a.view(np.int64), b.view(np.int64)
    )  # NaN payloads and the sign of zero included


def _fronts(seed: int, n_cases: int):
    rng = np.random.default_rng(seed)
    for case in range(n_cases):
        n, m = int(rng.integers(1, 130)), int(rng.integers(1, 6))
        F = rng.random((n, m))
        kind = case % 5
        if kind == 1:  # ties and copies
            F = np.round(F, 1)
        elif kind == 2:  # infinities and NaN among ties
            F = np.round(3 * F) / 3
            F[rng.random((n, m)) < 0.1] = np.nan
            F[rng.random((n, m)) < 0.05] = np.inf
            F[rng.random((n, m)) < 0.05] = -np.inf
        elif kind == 3:  # a constant column, with signed zeros
            F[:, 0] = 0.0
            F[rng.random((n, m)) < 0.3] = -0.0
        elif kind == 4:  # a two-objective non-dominated front, as NCESS meets it
            x = rng.random(n)
            F = np.column_stack([x, 1.0 - np.sqrt(x)])
        yield F


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_equals_pymoo_cd_bit_for_bit(seed):
    pymoo_cd = get_crowding_function("cd")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # inf - inf, as in pymoo
        for F in _fronts(seed, 600):
            assert _same_bits(crowding_distance(F), pymoo_cd.do(F)), F


def test_small_fronts_and_hand_values():
    np.testing.assert_array_equal(crowding_distance(np.zeros((0, 2))), np.zeros(0))
    np.testing.assert_array_equal(crowding_distance([[1.0, 2.0], [2.0, 1.0]]), [np.inf] * 2)
    # three points on a line: the middle one's gaps are 1/2 + 1/2 in each objective
    F = np.array([[0.0, 2.0], [1.0, 1.0], [2.0, 0.0]])
    np.testing.assert_array_equal(crowding_distance(F), [np.inf, 1.0, np.inf])
    # a constant objective adds nothing; copies get the gap to their twin, 0
    F = np.array([[0.0, 5.0], [1.0, 5.0], [1.0, 5.0], [3.0, 5.0]])
    np.testing.assert_array_equal(crowding_distance(F), [np.inf, 1 / 6, 1 / 3, np.inf])


def test_is_what_ncmowoa_uses_for_cd_and_survives_like_pymoo():
    assert isinstance(crowding_function("cd"), CrowdingDistance)
    assert not isinstance(crowding_function("pcd"), CrowdingDistance)
    # in pymoo's own RankAndCrowding: the same survivors with the same tie-breaking draws
    from pymoo.core.population import Population
    from pymoo.core.problem import Problem

    class Identity(Problem):
        def __init__(self):
            super().__init__(n_var=2, n_obj=2, xl=0.0, xu=1.0)

        def _evaluate(self, X, out, *args, **kwargs):
            out["F"] = X

    problem = Identity()
    for seed in range(5):
        X = np.round(np.random.default_rng(seed).random((60, 2)), 1)
        pops = [Population.new(X=X, F=X) for _ in range(2)]
        ours = RankAndCrowding(crowding_func=CrowdingDistance()).do(
            problem, pops[0], n_survive=25, random_state=np.random.default_rng(seed),
            return_indices=True,
        )  # fmt: skip
        theirs = RankAndCrowding().do(
            problem, pops[1], n_survive=25, random_state=np.random.default_rng(seed),
            return_indices=True,
        )  # fmt: skip
        assert list(ours) == list(theirs)
        np.testing.assert_array_equal(pops[0].get("crowding"), pops[1].get("crowding"))
