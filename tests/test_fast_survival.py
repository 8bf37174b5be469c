"""The survival kernels of `uavobs.algorithms._survival` give pymoo's answers bit for bit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.operators.survival.rank_and_crowding.metrics import get_crowding_function

from uavobs.algorithms._survival import CrowdingDistance, crowding_distance
from uavobs.algorithms.ncmowoa import crowding_function


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(
        a.view(np.int64), b.view(np.int64)
    )  # NaN payloads and the sign of zero included


def _fronts(seed: int, n_cases: int, max_m: int = 5):
    rng = np.random.default_rng(seed)
    for case in range(n_cases):
        n, m = int(rng.integers(1, 130)), int(rng.integers(1, max_m + 1))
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


def test_equals_pymoo_cd_bit_for_bit_with_many_objectives():
    # from 8 objectives numpy sums a contiguous row in another order than a strided one; the
    # kernel summed a transposed view and was 1e-17 off in 130-193 of 300 fronts (review)
    F = np.array(
        [
            [0.3, 0.0, 0.6, 0.3, 0.3, 0.2, 0.9, 0.4],
            [0.4, 0.6, 0.5, 0.6, 0.7, 0.4, 0.5, 0.4],
            [0.6, 0.9, 0.5, 1.0, 0.8, 0.2, 0.4, 0.0],
            [0.3, 0.5, 0.3, 0.7, 0.5, 0.2, 0.5, 0.8],
            [0.8, 0.1, 0.8, 0.0, 0.1, 0.7, 0.0, 0.2],
        ]
    )
    pymoo_cd = get_crowding_function("cd")
    assert _same_bits(crowding_distance(F), pymoo_cd.do(F))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for F in _fronts(7, 300, max_m=20):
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


@pytest.mark.parametrize("seed", [0, 1])
def test_fronts_equal_pymoo_non_dominated_sorting(seed):
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    from uavobs.algorithms._survival import NonDominatedFronts

    ours, theirs = NonDominatedFronts(), NonDominatedSorting()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for i, F in enumerate(_fronts(seed, 400)):
            if F.shape[1] >= 3 and np.isinf(F).any():
                continue  # pymoo's sorting can crash here (see below)
            n_stop = [None, 1, len(F) // 2, len(F)][i % 4]
            a, b = ours.do(F, n_stop_if_ranked=n_stop), theirs.do(F, n_stop_if_ranked=n_stop)
            assert len(a) == len(b)
            for fa, fb in zip(a, b, strict=True):
                assert fa.dtype == fb.dtype
                np.testing.assert_array_equal(fa, fb)
            first = ours.do(F, only_non_dominated_front=True)
            np.testing.assert_array_equal(first, theirs.do(F, only_non_dominated_front=True))
    # settings it does not handle go to pymoo
    F = np.random.default_rng(seed).random((30, 2))
    fronts, rank = ours.do(F, return_rank=True)
    np.testing.assert_array_equal(rank, theirs.do(F, return_rank=True)[1])
    eps = NonDominatedFronts(epsilon=0.1).do(F)
    assert [list(f) for f in eps] == [list(f) for f in NonDominatedSorting(epsilon=0.1).do(F)]
    assert ours.do(np.empty((0, 2))) == [] and len(ours.do(np.empty((0, 2)), True, True)) == 0


def _brute_force_ranks(F: np.ndarray) -> np.ndarray:
    """Pareto ranks by peeling: a point's rank is the number of fronts removed before it is
    dominated by none of the rest (dominance: <= everywhere and < somewhere)."""
    le = np.all(F[:, None, :] <= F[None, :, :], axis=2)
    lt = np.any(F[:, None, :] < F[None, :, :], axis=2)
    dominates = le & lt  # dominates[i, j]: i dominates j
    ranks = np.full(len(F), -1)
    left = np.ones(len(F), dtype=bool)
    rank = 0
    while left.any():
        front = left & ~(dominates & left[:, None]).any(axis=0)  # dominated by none left
        ranks[front] = rank
        left &= ~front
        rank += 1
    return ranks


@pytest.mark.parametrize("m", [2, 3, 4, 5])
def test_fronts_with_infinite_objectives_are_the_true_fronts(m):
    from uavobs.algorithms._survival import NonDominatedFronts

    rng = np.random.default_rng(m)
    for case in range(40):
        F = np.round(rng.random((int(rng.integers(3, 60)), m)) * 4) / 4
        F[rng.random(F.shape) < 0.08] = -np.inf
        F[rng.random(F.shape) < 0.08] = np.inf
        if case % 4 == 0:
            F[:, 0] = -np.inf  # a whole column infinite
        fronts = NonDominatedFronts().do(F)
        ranks = np.empty(len(F), dtype=int)
        for r, front in enumerate(fronts):
            ranks[front] = r
        np.testing.assert_array_equal(ranks, _brute_force_ranks(F))
        # the settings handed to pymoo's own do (return_rank) get the same stand-ins
        np.testing.assert_array_equal(NonDominatedFronts().do(F, return_rank=True)[1], ranks)
    # NaN beside infinities (the fronts on which pymoo's sorting crashed): sorted, no crash
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for F in _fronts(0, 200):
            if F.shape[1] == m:
                n_sorted = sum(len(f) for f in NonDominatedFronts().do(F))
                assert n_sorted == len(F)
    F = np.array([[-np.inf, 0.0, 1.0], [-1.7976931348623157e308, 1.0, 0.0], [0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="F: objective 0"):
        NonDominatedFronts().do(F)
    # pymoo's epsilon (F - epsilon is ranked) is applied before the stand-ins: after them, a
    # large one rounded the stand-in of +inf onto the largest finite value, a tie (review)
    F = np.array([[1.0, 0.0, 0.0], [np.inf, 0.0, 0.0]])
    assert [list(f) for f in NonDominatedFronts(epsilon=1e17).do(F)] == [[0], [1]]


def test_pymoo_sorting_crashes_on_minus_inf_with_three_objectives():
    # the moocore bug worked around above (in 3-D on most such fronts); once moocore no
    # longer crashes, the work-around can go
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting\n"
        "rng = np.random.default_rng(1)\n"
        "F = rng.random((60, 3)); F[rng.random(F.shape) < 0.05] = -np.inf\n"
        "NonDominatedSorting().do(F)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    # killed by a signal is the crash; a Python error (pymoo moved the class) is no answer
    assert proc.returncode <= 0, proc.stderr[-2000:]
    crashed = proc.returncode < 0
    import moocore

    if not crashed:
        pytest.skip(f"moocore {moocore.__version__} does not crash on -inf in 3-D (0.3.2 does)")
    assert crashed


def test_pymoo_sorting_gives_wrong_fronts_on_plus_inf_with_three_objectives():
    # moocore's other infinity bug: no crash, a wrong front. The true fronts of
    # (3,3,3), (1,3,1), (inf,2,3): nothing dominates the second or the third point
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    from uavobs.algorithms._survival import NonDominatedFronts

    F = np.array([[3.0, 3.0, 3.0], [1.0, 3.0, 1.0], [np.inf, 2.0, 3.0]])
    ours = NonDominatedFronts().do(F)
    assert [f.tolist() for f in ours] == [[1, 2], [0]]
    theirs = [f.tolist() for f in NonDominatedSorting().do(F)]
    if theirs == [[1, 2], [0]]:
        import moocore

        pytest.skip(f"moocore {moocore.__version__} ranks +inf right in 3-D (0.3.2 does not)")
    assert theirs == [[1], [0, 2]]


def test_randomized_argsort_equals_pymoo_and_draws_the_same():
    from pymoo.util.randomized_argsort import randomized_argsort as pymoo_ras

    from uavobs.algorithms._survival import randomized_argsort

    rng = np.random.default_rng(5)
    for n in (0, 1, 2, 7, 50, 101):
        A = np.round(rng.random(n), 1)  # ties, so the shuffle matters
        for order in ("ascending", "descending"):
            a, b = np.random.default_rng(n), np.random.default_rng(n)
            ours = randomized_argsort(A, order=order, random_state=a)
            theirs = pymoo_ras(A, method="numpy", order=order, random_state=b)
            np.testing.assert_array_equal(ours, theirs)
            assert a.random() == b.random()  # the same draws were taken
    with pytest.raises(ValueError, match="order"):
        randomized_argsort(A, order="up", random_state=rng)
    with pytest.raises(TypeError, match="random_state"):
        randomized_argsort(A)


@pytest.mark.parametrize("name", ["ncmowoa", "mopso", "moedo"])
def test_our_algorithms_run_on_minus_inf_with_three_objectives(name):
    # pymoo's NSGA-II, NSGA-III and MOPSO-CD crash the interpreter on this problem (moocore);
    # ours sort through NonDominatedFronts. In a subprocess, so that a crash fails one test.
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from pymoo.core.problem import Problem\n"
        "from pymoo.optimize import minimize\n"
        "from uavobs.algorithms import get_algorithm\n"
        "class P(Problem):\n"
        "    def __init__(self):\n"
        "        super().__init__(n_var=3, n_obj=3, xl=0.0, xu=1.0)\n"
        "    def _evaluate(self, X, out, *a, **k):\n"
        "        F = X.copy(); F[X[:, 0] < 0.1, 1] = -np.inf; out['F'] = F\n"
        f"res = minimize(P(), get_algorithm({name!r}), ('n_gen', 10), seed=1)\n"
        "F = res.F\n"
        "dominated = [any(np.all(g <= f) and np.any(g < f) for g in F) for f in F]\n"
        "assert not any(dominated)\n"
        # MOPSO's repository admits finite objectives only (documented); the others keep
        # the -inf points, which are Pareto-optimal here
        f"assert np.isfinite(F).all() if {name!r} == 'mopso' else np.isneginf(F[:, 1]).any()\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_bench_survival_script_runs_and_restores_the_kernels():
    from conftest import load_benchmark

    import uavobs.algorithms.ncmowoa as ncm

    before = (ncm.crowding_function, ncm.NonDominatedFronts, ncm.randomized_argsort)
    for mod in load_benchmark("bench_survival"):
        kernels = mod.kernel_lines(1)  # asserts each pair agrees
        assert len(kernels) == 5 and all("pymoo" in ln and "ours" in ln for ln in kernels[1:])
        step = mod.step_lines(2, 1)  # asserts both kernel sets give the same runs
        assert "same results: True" in step[0] and "ms" in step[1]
    assert (ncm.crowding_function, ncm.NonDominatedFronts, ncm.randomized_argsort) == before


def test_moocore_inf_script_counts_against_a_brute_force():
    from conftest import load_benchmark

    for mod in load_benchmark("moocore_inf"):
        F = np.array([[3.0, 3.0, 3.0], [1.0, 3.0, 1.0], [np.inf, 2.0, 3.0]])
        np.testing.assert_array_equal(mod.brute_force_ranks(F), [1, 0, 0])
        np.testing.assert_array_equal(
            mod.brute_force_ranks(np.array([[0.0, 1.0], [1.0, 0.0], [1.0, 1.0], [2.0, 2.0]])),
            [0, 0, 1, 2],
        )
        wrong_pymoo, wrong_ours = mod.count_wrong(3, 40, 12, 0.1, seed=4)
        assert wrong_ours == 0 and 0 <= wrong_pymoo <= 40


def test_direct_pareto_rank_call_equals_moocores_function():
    """The C kernel called without moocore's wrapper (a private interface, so checked at
    import against the public function) ranks exactly as moocore.pareto_rank."""
    import moocore
    from moocore import pareto_rank

    from uavobs.algorithms import _survival

    if _survival._C_PARETO_RANK is None or not moocore.__version__.startswith("0.3."):
        # 0.1.9-0.3.1 lack _moocore.DIMENSION_MAX: moocore.pareto_rank itself is used
        pytest.skip(f"moocore {moocore.__version__}: the direct call is only for moocore 0.3.x")
    assert _survival._C_PARETO_RANK_OK  # on the moocore this was written for
    rng = np.random.default_rng(5)
    for m in (2, 3, 4):
        for n in (1, 2, 7, 60):
            F = rng.integers(0, 6, size=(n, m)).astype(float)
            np.testing.assert_array_equal(_survival._pareto_rank(F), pareto_rank(F))
            # a strided view and float32 take the same or moocore's own path
            G = np.asfortranarray(F)
            np.testing.assert_array_equal(_survival._pareto_rank(G), pareto_rank(F))
            np.testing.assert_array_equal(
                _survival._pareto_rank(F.astype(np.float32)), pareto_rank(F.astype(np.float32))
            )
    # a kernel that disagrees (another rank convention) or whose signature changed is not used
    assert _survival._c_kernel_agrees()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_survival, "_c_pareto_rank", lambda F: pareto_rank(F) + 1)
        assert not _survival._c_kernel_agrees()

    def changed_signature(*args):
        raise TypeError("pareto_rank() takes 5 arguments (4 given)")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_survival, "_C_PARETO_RANK", changed_signature)
        assert not _survival._c_kernel_agrees()

    import moocore

    with pytest.MonkeyPatch.context() as mp:  # a moocore it was not written against
        mp.setattr(moocore, "__version__", "0.4.0")
        assert not _survival._c_kernel_agrees()
