"""Tests of uavobs.metrics: paper GD/IGD, pymoo indicators, reference fronts, ITAE (SPEC 9)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymoo.core.problem import Problem
from pymoo.indicators.gd import GD
from pymoo.indicators.igd import IGD

from uavobs.metrics import (
    gd_paper,
    grid_reference_front,
    igd_paper,
    itae,
    normalize_by_reference,
    pymoo_indicators,
    reference_front,
)

# a reference front already spanning [0, 1]^2 (normalisation is the identity on it)
REF = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
# two approximation points
APX = np.array([[0.0, 1.2], [1.0, 0.3]])
# by hand: nearest distances of APX to REF: 0.2 (to (0,1)) and 0.3 (to (1,0));
# of REF to APX: (0,1) -> 0.2, (0.5,0.5) -> sqrt(0.25+0.04) = sqrt(0.29), (1,0) -> 0.3
GD_HAND = math.sqrt(0.2**2 + 0.3**2) / 2
IGD_HAND = math.sqrt(0.2**2 + 0.29 + 0.3**2) / 3


def test_gd_igd_paper_hand_computation():
    assert gd_paper(APX, REF) == pytest.approx(GD_HAND, rel=1e-14)
    assert igd_paper(APX, REF) == pytest.approx(IGD_HAND, rel=1e-14)
    assert gd_paper(APX, REF) == pytest.approx(math.sqrt(0.13) / 2, rel=1e-14)
    assert igd_paper(APX, REF) == pytest.approx(math.sqrt(0.42) / 3, rel=1e-14)


def test_paper_forms_count_every_row_so_duplicates_lower_them():
    """Documented (gd_paper, igd_paper): the sqrt-sum over |P| rewards repeated rows."""
    assert gd_paper(np.vstack([APX, APX]), REF) == pytest.approx(GD_HAND / math.sqrt(2))
    assert igd_paper(APX, np.vstack([REF, REF])) == pytest.approx(IGD_HAND / math.sqrt(2))
    assert igd_paper(np.vstack([APX, APX]), REF) == pytest.approx(IGD_HAND)


def test_normalised_by_reference_ideal_and_nadir():
    # scale objectives by (2, 10) and shift by (3, -1): the normalised metrics do not change
    s, o = np.array([2.0, 10.0]), np.array([3.0, -1.0])
    ref, apx = REF * s + o, APX * s + o
    np.testing.assert_allclose(normalize_by_reference(apx, ref), APX, atol=1e-14)
    np.testing.assert_allclose(normalize_by_reference(ref, ref), REF, atol=1e-14)
    assert gd_paper(apx, ref) == pytest.approx(GD_HAND, rel=1e-12)
    assert igd_paper(apx, ref) == pytest.approx(IGD_HAND, rel=1e-12)


def test_degenerate_reference_range_divides_by_one():
    ref = np.array([[0.0, 5.0], [2.0, 5.0]])  # f2 has zero range -> divided by 1
    np.testing.assert_allclose(normalize_by_reference([[1.0, 7.0]], ref), [[0.5, 2.0]])
    # (0, 6) normalised is (0, 1); nearest reference point (0, 0): distance 1
    assert gd_paper([[0.0, 6.0]], ref) == pytest.approx(1.0)
    # single-point reference front: ideal = nadir, everything divided by 1
    assert igd_paper([[3.0, 4.0]], [[0.0, 0.0]]) == pytest.approx(5.0)


def test_degenerate_reference_range_uses_the_given_scale():
    # one-point front (objectives not in conflict): f1 scaled by 100, f2 by 4
    ref, scale = [[10.0, 2.0]], [100.0, 4.0]
    np.testing.assert_allclose(normalize_by_reference([[30.0, 3.0]], ref, scale), [[0.2, 0.25]])
    assert igd_paper([[30.0, 3.0]], ref, scale) == pytest.approx(math.hypot(0.2, 0.25))
    # only the flat column takes the scale: f1 spans 2 here, f2 is flat
    ref2 = np.array([[0.0, 5.0], [2.0, 5.0]])
    np.testing.assert_allclose(normalize_by_reference([[1.0, 7.0]], ref2, scale), [[0.5, 0.5]])
    out = pymoo_indicators([[9.0, 2.0]], ref, [1.1, 1.1], scale=scale)
    # the point dominates the reference point: 0.01 away, but 0 by IGD+
    assert out["igd_pymoo"] == pytest.approx(0.01) and out["igdp_pymoo"] == 0.0
    with pytest.raises(ValueError, match="scale"):
        normalize_by_reference([[1.0, 1.0]], ref, [0.0, 1.0])


def test_reference_against_itself_is_zero():
    rng = np.random.default_rng(1)
    ref = reference_front(rng.random((200, 3)))
    assert gd_paper(ref, ref) == 0.0
    assert igd_paper(ref, ref) == 0.0
    out = pymoo_indicators(ref, ref, np.full(3, 1.1))
    assert out["gd_pymoo"] == 0.0 and out["igd_pymoo"] == 0.0


def test_relation_to_pymoo_mean_distance_forms():
    # on the same normalised data, pymoo's GD of one point is that point's distance d_i, so
    # (gd_paper |P|)^2 = sum_i GD_pymoo({P_i})^2 exactly; and gd_paper |P| / sqrt(|P|) is the
    # RMS of the d_i, never below pymoo's mean distance (equal iff all d_i are equal)
    rng = np.random.default_rng(2)
    ref = reference_front(rng.random((300, 2)) * [3.0, 50.0])
    F = rng.random((40, 2)) * [3.0, 50.0] + [0.1, 2.0]
    Fn, Rn = normalize_by_reference(F, ref), normalize_by_reference(ref, ref)

    d = np.array([GD(Rn)(Fn[[i]]) for i in range(len(Fn))])
    assert (gd_paper(F, ref) * len(F)) ** 2 == pytest.approx(np.sum(d**2), rel=1e-12)
    rms = gd_paper(F, ref) * len(F) / math.sqrt(len(F))
    assert rms >= GD(Rn)(Fn) and rms == pytest.approx(math.sqrt(np.mean(d**2)), rel=1e-12)

    dh = np.array([GD(Fn)(Rn[[j]]) for j in range(len(Rn))])  # distance of ref_j to F
    assert (igd_paper(F, ref) * len(ref)) ** 2 == pytest.approx(np.sum(dh**2), rel=1e-12)
    assert igd_paper(F, ref) * len(ref) / math.sqrt(len(ref)) >= IGD(Rn)(Fn)

    # equality case: every point at the same distance 0.1 from its nearest reference point
    ref2 = np.array([[0.0, 1.0], [1.0, 0.0]])
    F2 = ref2 + [0.0, 0.1]
    out = pymoo_indicators(F2, ref2, [1.1, 1.1])
    assert out["gd_paper"] * 2 / math.sqrt(2) == pytest.approx(out["gd_pymoo"], rel=1e-12)
    assert out["gd_pymoo"] == pytest.approx(0.1, rel=1e-12)


def test_pymoo_indicators_keys_and_values():
    out = pymoo_indicators(APX, REF, [1.1, 1.1])
    assert set(out) == {
        "gd_paper",
        "igd_paper",
        "gd_pymoo",
        "igd_pymoo",
        "igdp_pymoo",
        "hv",
        "n_points",
        "n_ref",
    }
    # IGD+ by hand, d+(z, a) = |max(a - z, 0)|: (0,1) -> 0.2 (from (0,1.2)), (0.5,0.5) -> 0.5
    # (from (1,0.3): only the 0.5 by which it is worse in f1), (1,0) -> 0.3
    assert out["igdp_pymoo"] == pytest.approx((0.2 + 0.5 + 0.3) / 3)
    assert out["gd_paper"] == pytest.approx(GD_HAND)
    assert out["igd_paper"] == pytest.approx(IGD_HAND)
    assert out["gd_pymoo"] == pytest.approx((0.2 + 0.3) / 2)
    assert out["igd_pymoo"] == pytest.approx((0.2 + math.sqrt(0.29) + 0.3) / 3)
    # HV w.r.t. (1.1, 1.1): (0, 1.2) is outside; (1, 0.3) dominates 0.1 x 0.8
    assert out["hv"] == pytest.approx(0.1 * 0.8)
    assert out["n_points"] == 2 and out["n_ref"] == 3


def test_hv_normalised_and_raw():
    ref = np.array([[0.0, 10.0], [2.0, 0.0]])
    F = np.array([[1.0, 5.0]])  # normalised (0.5, 0.5)
    assert pymoo_indicators(F, ref, [1.0, 1.0])["hv"] == pytest.approx(0.25)
    raw = pymoo_indicators(F, ref, [2.0, 10.0], normalize=False)
    assert raw["hv"] == pytest.approx(1.0 * 5.0)
    assert raw["gd_pymoo"] == pytest.approx(np.sqrt(1.0 + 25.0))  # raw distance to (0, 10)


def test_reference_front_filters_dominated_and_duplicates():
    S = np.array([[1.0, 2.0], [1.0, 2.0], [2.0, 1.0], [3.0, 3.0], [1.5, 2.5], [0.5, 4.0]])
    np.testing.assert_array_equal(reference_front(S), [[0.5, 4.0], [1.0, 2.0], [2.0, 1.0]])


def test_itae_hand_computation_and_time_conventions():
    e = np.array([1.0, -2.0, 3.0])
    # t_k = k dt = (0, 0.5, 1.0): (0*1 + 0.5*2 + 1.0*3) * 0.5 = 2.0
    assert itae(e, 0.5) == pytest.approx(2.0)
    # t0 = dt: t_k = (0.5, 1.0, 1.5): (0.5 + 2 + 4.5) * 0.5 = 3.5
    assert itae(e, 0.5, t0=0.5) == pytest.approx(3.5)
    assert itae(e, 0.5, t=[1.0, 1.0, 1.0]) == pytest.approx(3.0)
    # constant unit error over K steps: dt^2 K (K - 1) / 2
    assert itae(np.ones(300), 0.5) == pytest.approx(0.25 * 300 * 299 / 2)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: gd_paper([[np.nan, 0.0]], REF), "F must be finite"),
        (lambda: igd_paper(APX, [[0.0, np.inf]]), "ref must be finite"),
        (lambda: gd_paper([[0.0, 1.0, 2.0]], REF), "F must have 2 objective columns"),
        (lambda: igd_paper(np.empty((0, 2)), REF), "F must have shape"),
        (lambda: normalize_by_reference(APX, np.zeros((2, 2, 2))), "ref must have shape"),
        (lambda: pymoo_indicators(APX, REF, [1.0]), "hv_ref_point"),
        (lambda: reference_front([[np.nan, 1.0]]), "F must be finite"),
        (lambda: itae([[1.0]], 0.5), "e must be"),
        (lambda: itae([1.0], 0.0), "dt must be"),
        (lambda: itae([1.0, 2.0], 0.5, t=[1.0]), "t must have"),
    ],
)
def test_invalid_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 40).flatmap(
        lambda n: st.lists(st.tuples(*[st.integers(0, 6).map(float)] * 2), min_size=n, max_size=n)
    )
)
def test_reference_front_is_the_non_dominated_set(points):
    """Property: every kept point is non-dominated and distinct, and every point of the set
    is one of them or dominated by one (small integer grids: many ties and copies)."""
    from uavobs.metrics import reference_front

    F = np.array(points, dtype=float)
    front = reference_front(F)
    assert len(np.unique(front, axis=0)) == len(front)

    def dominates(a, b):
        return bool(np.all(a <= b) and np.any(a < b))

    for p in front:
        assert not any(dominates(q, p) for q in F)
    for q in F:
        assert any(np.array_equal(p, q) or dominates(p, q) for p in front)


def test_reference_scale_falls_back_per_objective():
    # a review: one objective constant over the feasible grid used to drop both scales
    from uavobs.metrics import gd_paper, reference_scale

    assert reference_scale({}) is None
    np.testing.assert_array_equal(reference_scale({"feasible_range": [4.0, 0.5]}), [4.0, 0.5])
    np.testing.assert_array_equal(reference_scale({"feasible_range": [4.0, 0.0]}), [4.0, 1.0])
    np.testing.assert_array_equal(
        reference_scale({"feasible_range": [float("nan"), float("inf")]}), [1.0, 1.0]
    )
    # on a one-point front the first objective is still divided by its feasible range
    ref, F = np.array([[1.0, 2.0]]), np.array([[3.0, 2.0]])
    assert gd_paper(F, ref, reference_scale({"feasible_range": [4.0, 0.0]})) == 0.5


# ---------------------------------------------------------------------------------------------
# A review of grid_reference_front and the point checks
# ---------------------------------------------------------------------------------------------


class _Valley(Problem):
    """Front x2 = 0 for every x1: f = (x1, 1 - sqrt(x1)), as ZDT1 with two variables."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1.0 - np.sqrt(X[:, 0]) + X[:, 1] ** 2])


def test_grid_reference_front_keeps_a_point_two_refinement_grids_share_once():
    # 11 x 11 grid and 11 x 11 refinement: the front is x2 = 0 at x1 = 0, 0.02, ..., 1
    # (51 points). Offsets added to each coarse centre put a shared point an ulp apart
    # (0.01999999999999999 and 0.02000000000000002), so 16 of them were kept twice (67)
    X, F, info = grid_reference_front(_Valley(), n=11, refine=11)
    assert len(F) == info["n_front"] == 51
    np.testing.assert_allclose(np.sort(X[:, 0]), np.linspace(0.0, 1.0, 51), atol=1e-15)
    assert np.all(X[:, 1] == 0.0)
    # on ZDT1 at the default resolution: 2,001 points (there were 2,382)
    from pymoo.problems import get_problem

    _, F, info = grid_reference_front(get_problem("zdt1", n_var=2))
    assert info["n_front"] == 2001


class _OnALine(Problem):
    """f = (x1, x2) subject to x1 + x2 = 1: every point of the line is on the front."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2, n_eq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = X.copy()
        out["H"] = X[:, 0] + X[:, 1] - 1.0


def test_grid_reference_front_honours_equality_constraints():
    # H was never evaluated, so the front was [[0, 0]], a point off the constraint
    X, F, _ = grid_reference_front(_OnALine(), n=11, refine=0)
    assert len(F) == 11
    assert np.all(np.abs(X.sum(axis=1) - 1.0) <= 1e-4)


class _Boxless(Problem):
    def __init__(self, xl, xu):
        super().__init__(n_var=2, n_obj=2, xl=xl, xu=xu)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = X.copy()


@pytest.mark.parametrize(
    ("xl", "xu"), [([0.0, -np.inf], [1.0, np.inf]), (None, None), ([0.0, 1.0], [1.0, 0.0])]
)
def test_grid_reference_front_needs_a_finite_box(xl, xu):
    # infinite bounds gave a NaN "front" with a RuntimeWarning; no bounds an IndexError
    with pytest.raises(ValueError, match=r"problem: grid_reference_front needs finite bounds"):
        grid_reference_front(_Boxless(xl, xu), n=5, refine=0)


@pytest.mark.parametrize("refine", [2, 3])
def test_grid_reference_front_refuses_a_refinement_on_the_coarse_grid(refine):
    # linspace(-1, 1, 2 or 3) cells are coarse grid points only: the front was the coarse
    # one while the record said refine = 2 or 3
    with pytest.raises(ValueError, match=r"refine: must be 0 \(no finer pass\) or an integer >= 4"):
        grid_reference_front(_Valley(), n=5, refine=refine)


class _Table(Problem):
    """Three objectives looked up from a 3 x 3 table of the grid points of [0, 1]^2."""

    TABLE = np.array(
        [[2, 3, np.inf], [3, 1, 2], [1, 1, 0], [1, 2, 3], [np.inf, 0, 2], [np.inf, 1, 1]]
        + [[2, 2, 2], [0, 3, 3], [1, 2, 0]],
        dtype=float,
    )

    def __init__(self):
        super().__init__(n_var=2, n_obj=3, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = self.TABLE[
            np.rint(X[:, 0] * 2).astype(int) * 3 + np.rint(X[:, 1] * 2).astype(int)
        ]


def test_grid_reference_front_with_an_infinite_objective_in_three_objectives():
    # moocore's pareto_rank (pymoo's NonDominatedSorting) dropped (inf, 0, 2), which no
    # point dominates: nothing else has f2 = 0
    _, F, _ = grid_reference_front(_Table(), n=3, refine=0)
    assert sorted(map(tuple, F)) == [(0.0, 3.0, 3.0), (1.0, 1.0, 0.0), (np.inf, 0.0, 2.0)]


@pytest.mark.parametrize(
    "bad", [np.array([[1.0 + 5.0j, 0.0]]), [[1.0 + 1.0j, 0.0]], [["1", "0"]], [[object(), 1.0]]]
)
def test_points_that_are_not_real_numbers_are_refused(bad):
    # gd_paper dropped the imaginary part (a ComplexWarning only) and read strings as numbers
    with pytest.raises(ValueError, match=r"F must be"):
        gd_paper(bad, REF)
    with pytest.raises(ValueError, match=r"ref must be"):
        igd_paper(APX, bad)


# ---------------------------------------------------------------------------------------------
# A review of the indicator arguments (a researcher's own fronts)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("flag", ["no", "false", 0, 1, None])
def test_pymoo_indicators_normalize_is_true_or_false_only(flag):
    # "no" and "false" were read by their truth value: normalised, the opposite of asked
    with pytest.raises(TypeError, match=r"normalize: must be True or False"):
        pymoo_indicators(APX, REF, [1.1, 1.1], normalize=flag)


@pytest.mark.parametrize("bad", [["1.1", "1.1"], [1.1 + 1j, 1.1], [True, True], [object(), 1.0]])
def test_hv_ref_point_and_scale_must_be_real_numbers(bad):
    # strings were parsed as numbers (HV 0.08 for ["1.1", "1.1"]), a complex number was a
    # bare numpy TypeError naming no argument; as for F and ref (_as_points)
    with pytest.raises(TypeError, match=r"hv_ref_point: must be a finite vector of length 2"):
        pymoo_indicators(APX, REF, bad)
    with pytest.raises(TypeError, match=r"scale: must be a positive finite vector of length 2"):
        gd_paper(APX, REF, bad)
    with pytest.raises(ValueError, match=r"scale: must be a positive finite vector"):
        igd_paper(APX, REF, [1.0, -2.0])


@pytest.mark.parametrize(
    ("info", "error"),
    [
        ([4.0, 0.5], TypeError),  # not the info dict (an AttributeError)
        ({"feasible_range": [-1.0, 2.0]}, ValueError),  # a negative range was taken as 1
        ({"feasible_range": ["4", "0.5"]}, TypeError),  # strings were parsed as numbers
        ({"feasible_range": [[4.0, 0.5], [1.0, 1.0]]}, TypeError),  # a 2-D list was flattened
    ],
)
def test_reference_scale_refuses_what_no_grid_reference_front_info_holds(info, error):
    from uavobs.metrics import reference_scale

    with pytest.raises(error, match=r"info"):
        reference_scale(info)
    assert reference_scale({"feasible_range": None}) is None
