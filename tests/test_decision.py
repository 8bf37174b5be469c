"""Tests of uavobs.decision: CRITIC weights, TOPSIS closeness, TopsisCritic (SPEC section 7)."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pymoo.core.decision_making import DecisionMaking

from uavobs.decision import TopsisCritic, critic_weights, topsis_closeness

# the 4-point convex front of the hand computation
F4 = np.array([[0.0, 6.0], [1.0, 2.0], [2.0, 1.0], [4.0, 0.0]])

# Hand computation for F4.
# Min-max normalised: N1 = (0, 1/4, 1/2, 1), N2 = (1, 1/3, 1/6, 0).
# N1: mean 7/16, deviations (-7, -3, 1, 9)/16, sum of squares 140/256 -> var 35/192.
# N2: mean 3/8, deviations (15, -1, -5, -9)/24, sum of squares 332/576 -> var 83/432.
# Cross sum (-105 + 3 - 5 - 81)/384 = -47/96, so r12 = -47/sqrt(35*83) = -47/sqrt(2905).
# C_j = sigma_j (1 - r12) for both columns, so w_j = sigma_j / (sigma_1 + sigma_2).
S1, S2 = math.sqrt(35 / 192), math.sqrt(83 / 432)
W4 = np.array([S1, S2]) / (S1 + S2)


def _closeness_f4(w1, w2):
    # vector norms sqrt(0+1+4+16) = sqrt(21) and sqrt(36+4+1+0) = sqrt(41); ideal (0, 0),
    # anti-ideal (4 w1/sqrt(21), 6 w2/sqrt(41)) in the weighted space
    out = []
    for x, y in F4:
        dp = math.hypot(w1 * x / math.sqrt(21), w2 * y / math.sqrt(41))
        dm = math.hypot(w1 * (4 - x) / math.sqrt(21), w2 * (6 - y) / math.sqrt(41))
        out.append(dm / (dp + dm))
    return np.array(out)


def test_critic_weights_hand_computation():
    np.testing.assert_allclose(critic_weights(F4), W4, rtol=1e-14)
    assert critic_weights(F4)[0] == pytest.approx(0.4934300868873, abs=1e-12)


def test_topsis_closeness_hand_computation():
    c = topsis_closeness(F4, W4)
    np.testing.assert_allclose(c, _closeness_f4(*W4), rtol=1e-14)
    np.testing.assert_allclose(
        c, [0.4757137639, 0.7026246452, 0.6625187043, 0.5242862361], atol=1e-9
    )


def test_topsis_critic_picks_largest_closeness():
    dm = TopsisCritic()
    assert isinstance(dm, DecisionMaking)
    assert dm.do(F4) == 1
    index, w, c = dm.do(F4, return_details=True)
    assert index == 1
    np.testing.assert_allclose(w, W4, rtol=1e-14)
    assert np.argmax(c) == 1


def test_correlation_matters_with_three_objectives_by_hand():
    # three columns: N1 = (0, 1, 0, 1), N2 = (1, 0, 1, 0) = 1 - N1, N3 = (0, 0, 1, 1)
    # sigma = sqrt(1/3) each; r12 = -1, r13 = 0, r23 = 0
    # C1 = s (0 + 2 + 1) = 3s, C2 = 3s, C3 = s (1 + 1 + 0) = 2s -> w = (3, 3, 2) / 8
    F = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]])
    np.testing.assert_allclose(critic_weights(F), [3 / 8, 3 / 8, 2 / 8], rtol=1e-14)


@pytest.mark.filterwarnings("ignore:Alternatives with indices:UserWarning")
def test_matches_pymcdm_on_random_fronts():
    # test-only cross-check. pymcdm's critic_weights min-max normalises every column as a
    # profit criterion, (x - min)/(max - min); ours treats them as costs. Flipping every
    # column keeps the standard deviations and the correlation matrix, so the weights
    # agree exactly. pymcdm's vector normalisation of a cost column is 1 - x/||x||; after
    # weighting, its ideal (max) and anti-ideal (min) are the same distances as ours on
    # w x/||x|| with ideal = min, anti-ideal = max, so the closeness agrees as well.
    from pymcdm.methods import TOPSIS
    from pymcdm.normalizations import vector_normalization
    from pymcdm.weights import critic_weights as pymcdm_critic

    rng = np.random.default_rng(0)
    for _ in range(20):
        n, m = rng.integers(3, 30), rng.integers(2, 5)
        F = rng.uniform(-5.0, 10.0, size=(n, m))
        w_ref = pymcdm_critic(F)
        np.testing.assert_allclose(critic_weights(F), w_ref, rtol=1e-10, atol=1e-14)
        c_ref = TOPSIS(vector_normalization)(F, w_ref, -np.ones(m, dtype=int))
        np.testing.assert_allclose(topsis_closeness(F, w_ref), c_ref, rtol=1e-10, atol=1e-14)
        assert TopsisCritic().do(F) == int(np.argmax(c_ref))


# ---------------------------------------------------------------------------------------------
# Degenerate fronts: defined answers, never NaN
# ---------------------------------------------------------------------------------------------


def test_single_point():
    index, w, c = TopsisCritic().do(np.array([[3.0, -2.0]]), return_details=True)
    assert index == 0
    np.testing.assert_array_equal(w, [0.5, 0.5])
    np.testing.assert_array_equal(c, [0.5])
    assert TopsisCritic().do(np.array([3.0, -2.0])) == 0  # a 1-D F is one point


def test_constant_column_gets_equal_weights_by_default_and_zero_weight_on_request():
    F = np.column_stack([F4, np.full(4, 7.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division or NaN warning either
        # SPEC section 7's answer [I-9]: equal weights
        np.testing.assert_array_equal(critic_weights(F), np.full(3, 1 / 3))
        # CRITIC's limit: the constant third column gets weight 0 and 0 correlation with the
        # others, which then keep the F4 ratio sigma_1 : sigma_2 (each C_j gains one factor)
        w = critic_weights(F, constant_column="zero")
    np.testing.assert_allclose(w, [W4[0], W4[1], 0.0], rtol=1e-14)
    assert w[2] == 0.0
    # two columns, one constant
    F2 = np.array([[0.0, 1.0], [1.0, 1.0]])
    np.testing.assert_array_equal(critic_weights(F2), [0.5, 0.5])
    np.testing.assert_allclose(critic_weights(F2, "zero"), [1.0, 0.0])
    # here both rules keep F4's pick; test_a_column_constant_up_to_rounding_counts_as_constant
    # has a front where they differ
    assert TopsisCritic().do(F) == 1
    assert TopsisCritic(constant_column="zero").do(F) == 1
    with pytest.raises(ValueError, match="constant_column: must be one of"):
        TopsisCritic(constant_column="drop")
    with pytest.raises(ValueError, match="constant_column: must be one of"):
        critic_weights(F, constant_column="Equal")


def test_constant_column_pick_equals_the_equal_weight_pick_with_two_objectives():
    # the docstring's claim: with two objectives, weight 0 on a constant column and equal
    # weights give the same closeness, hence the same pick
    rng = np.random.default_rng(3)
    for _ in range(20):
        F = np.column_stack([rng.random(7), np.full(7, rng.normal())])[:, rng.permutation(2)]
        w = critic_weights(F)
        c = topsis_closeness(F, w)
        np.testing.assert_allclose(c, topsis_closeness(F, [0.5, 0.5]), rtol=1e-12)
        assert TopsisCritic().do(F) == int(np.argmax(c))


def test_a_column_constant_up_to_rounding_counts_as_constant():
    # min-max normalisation once turned a one-ulp spread into full contrast: the third
    # column took 25 % of the weight and moved the pick from 3 to 0
    F = np.array(
        [
            [0.1351, 0.934, 0.3],
            [0.3102, 0.8895, 0.3],
            [0.4858, 0.5715, 0.3],
            [0.5254, 0.3578, 0.3],
            [0.7215, 0.3219, 0.3],
        ]
    )
    G = F.copy()
    G[1, 2] = np.nextafter(0.3, 1.0)
    for rule, pick in (("zero", 3), ("equal", 0)):
        i_f, w_f, c_f = TopsisCritic(constant_column=rule).do(F, return_details=True)
        i_g, w_g, c_g = TopsisCritic(constant_column=rule).do(G, return_details=True)
        assert i_f == i_g == pick
        np.testing.assert_array_equal(w_f, w_g)
        np.testing.assert_array_equal(c_f, c_g)
    assert w_g[2] == 1 / 3
    assert critic_weights(G, "zero")[2] == 0.0
    # a real spread of 1e-9 relative is contrast (the tolerance is 1e-12)
    H = F.copy()
    H[1, 2] = 0.3 * (1 + 1e-9)
    assert critic_weights(H)[2] > 0.1
    # constant_rtol moves the line
    assert critic_weights(H, constant_rtol=1e-8)[2] == 1 / 3
    with pytest.raises(ValueError, match=r"constant_rtol: must be a number in \[0, 1\]"):
        TopsisCritic(constant_rtol=-1e-12)


def test_a_front_that_differs_by_one_ulp_is_not_picked_by_the_ulp():
    # a review's case: two points equal but for one ulp in f1 gave closeness 1 and 0, so
    # the pick followed the ulp (0 one way round, 1 the other); all points identical -> 0
    a = 0.3
    b = np.nextafter(a, 1.0)
    for F in ([[a, 0.5], [b, 0.5]], [[b, 0.5], [a, 0.5]], [[a, 0.5], [a, 0.5]]):
        index, w, c = TopsisCritic().do(F, return_details=True)
        assert index == 0
        np.testing.assert_array_equal(c, [0.5, 0.5])


def test_pymoo_prenormalisation_and_misplaced_keywords():
    F = np.array([[0.0, 1.0], [0.2, 0.5], [0.5, 0.2], [1.0, 0.0]])
    dm = TopsisCritic(zero_to_one=True, ideal=[0.0, -5.0], nadir=[10.0, 1.0])
    G = (F - np.array([0.0, -5.0])) / np.array([10.0, 6.0])
    assert dm.do(F) == TopsisCritic().do(G)
    with pytest.raises(ValueError, match="ideal/nadir: used only with zero_to_one=True"):
        TopsisCritic(ideal=[0.0, 0.0], nadir=[1.0, 1.0])
    with pytest.raises(ValueError, match="zero_to_one: needs both ideal and nadir"):
        TopsisCritic(zero_to_one=True, ideal=[0.0, 0.0])
    with pytest.raises(ValueError, match="nadir > ideal"):
        TopsisCritic(zero_to_one=True, ideal=[0.0, 0.0], nadir=[1.0, 0.0])
    with pytest.raises(TypeError):
        TopsisCritic(weights=[1.0, 0.0])  # not a TopsisCritic option: never silently ignored


def test_all_points_identical():
    F = np.tile([[2.0, 5.0, -1.0]], (6, 1))
    index, w, c = TopsisCritic().do(F, return_details=True)
    assert index == 0
    np.testing.assert_allclose(w, [1 / 3, 1 / 3, 1 / 3])
    np.testing.assert_array_equal(c, np.full(6, 0.5))  # d+ + d- = 0 -> 0.5


def test_perfectly_correlated_columns_get_equal_weights():
    # r = +1: no conflict, sum C = 0 -> equal weights (defined, not 0/0)
    F = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]])
    np.testing.assert_allclose(critic_weights(F), [0.5, 0.5])
    c = topsis_closeness(F, critic_weights(F))
    assert np.all(np.isfinite(c)) and TopsisCritic().do(F) == 0


def test_all_zero_column_and_zero_front():
    F = np.array([[0.0, 1.0], [0.0, 2.0]])
    c = topsis_closeness(F, critic_weights(F))
    np.testing.assert_allclose(c, [1.0, 0.0])
    assert TopsisCritic().do(np.zeros((3, 2))) == 0


def test_ties_go_to_lowest_index():
    F = np.array([[0.0, 1.0], [1.0, 0.0]])
    _, _, c = TopsisCritic().do(F, return_details=True)
    assert c[0] == pytest.approx(c[1])
    assert TopsisCritic().do(F) == 0
    assert TopsisCritic().do(F[::-1]) == 0
    # three points of equal closeness
    assert TopsisCritic().do(np.array([[1.0, 1.0], [1.0, 1.0], [0.0, 2.0], [2.0, 0.0]])) == 0


def test_invalid_input():
    dm = TopsisCritic()
    with pytest.raises(ValueError, match="F must be finite"):
        dm.do(np.array([[0.0, np.nan], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="F must have shape"):
        dm.do(np.empty((0, 2)))
    with pytest.raises(ValueError, match="F must have shape"):
        critic_weights(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="w must have shape"):
        topsis_closeness(F4, [1.0])
    with pytest.raises(ValueError, match="w must be finite"):
        topsis_closeness(F4, [1.0, -1.0])


# ---------------------------------------------------------------------------------------------
# Properties
# ---------------------------------------------------------------------------------------------

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
fronts = st.integers(1, 12).flatmap(
    lambda n: st.integers(1, 4).flatmap(lambda m: arrays(np.float64, (n, m), elements=finite))
)
# for the scaling property: values on a 1e-3 grid (many ties), so that scaling by at most
# 1e3 either way can neither underflow nor lose the subnormal digits the invariance needs
grid = st.integers(-(10**6), 10**6).map(lambda k: k / 1000.0)
grid_fronts = st.integers(1, 12).flatmap(
    lambda n: st.integers(1, 4).flatmap(lambda m: arrays(np.float64, (n, m), elements=grid))
)


@settings(max_examples=200, deadline=None)
@given(F=fronts)
def test_never_nan_and_well_formed(F):
    index, w, c = TopsisCritic().do(F, return_details=True)
    assert np.all(np.isfinite(w)) and np.all(w >= 0) and w.sum() == pytest.approx(1.0)
    assert np.all(np.isfinite(c)) and np.all((c >= 0) & (c <= 1))
    assert 0 <= index < len(F) and c[index] >= c.max() - 1e-12


@settings(max_examples=200, deadline=None)
@given(
    F=grid_fronts,
    scale=st.lists(st.floats(min_value=1e-3, max_value=1e3), min_size=4, max_size=4),
)
def test_invariant_to_positive_column_scaling(F, scale):
    s = np.asarray(scale[: F.shape[1]])
    index, w, c = TopsisCritic().do(F, return_details=True)
    index_s, w_s, c_s = TopsisCritic().do(F * s, return_details=True)
    np.testing.assert_allclose(w_s, w, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(c_s, c, rtol=1e-7, atol=1e-9)
    # the same point, up to ties that rounding may reorder
    assert c[index_s] >= c.max() - 1e-7


def test_do_refuses_what_it_would_ignore_and_inputs_that_are_not_real_numbers():
    dm = TopsisCritic()
    with pytest.raises(TypeError):
        dm.do(F4, return_detail=True)  # misspelt: never silently ignored
    with pytest.raises(TypeError):
        dm.do(F4, True)  # return_details is keyword-only
    with pytest.raises(TypeError, match="return_details: must be True or False"):
        dm.do(F4, return_details="no")
    with pytest.raises(ValueError, match="F must be real"):
        dm.do(np.array([[0.0, 1j], [1.0, 0.0]]))
    with pytest.raises(ValueError, match="F must be a numeric array"):
        dm.do([["0.2", "0.1"], ["0.1", "0.3"]])
    with pytest.raises(ValueError, match="F must be a numeric array"):
        dm.do([[0.2, 0.1], [0.1]])
    with pytest.raises(ValueError, match="F must be real"):
        dm.do(np.array([[0.0, 1j], [1.0, 0.0]], dtype=object))
    with pytest.raises(ValueError, match="got strings"):
        dm.do(np.array([["0.2", 0.1], [0.1, 0.3]], dtype=object))
    # real numbers held as objects are numbers (a review: refused for a while)
    from fractions import Fraction

    assert dm.do(np.array(F4, dtype=object)) == dm.do(F4) == 1
    assert dm.do([[Fraction(int(a)), Fraction(int(b))] for a, b in F4]) == 1


def test_prenormalisation_bounds_are_checked_and_recorded():
    from uavobs.planners import decision_record

    dm = TopsisCritic(zero_to_one=True, ideal=[0.0, -5.0], nadir=[10.0, 1.0])
    with pytest.raises(ValueError, match="F has 3 objectives, ideal/nadir 2"):
        dm.do(np.ones((3, 3)))
    with pytest.raises(ValueError, match="finite nadir - ideal"):
        TopsisCritic(zero_to_one=True, ideal=[-1e308, 0.0], nadir=[1e308, 1.0])
    tiny = TopsisCritic(zero_to_one=True, ideal=[0.0, 0.0], nadir=[1e-300, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="overflows; ideal/nadir are too close"):
            tiny.do(np.array([[1e10, 0.0], [0.0, 1.0]]))
    # the record holds the rule: pymoo sets ideal/nadir to 0 and 1, the bounds given stay
    rec = decision_record(dm)
    assert rec["decision"] == "TopsisCritic"
    settings = rec["decision_settings"]
    assert settings["zero_to_one"] is True
    assert settings["ideal"] == [0.0, -5.0] and settings["nadir"] == [10.0, 1.0]
    assert settings["constant_column"] == "equal"
    assert settings["constant_rtol"] == 1e-12 and settings["tie_atol"] == 1e-12


def test_given_bounds_are_copied_into_the_record():
    ideal, nadir = np.array([0.0, 0.0]), np.array([10.0, 10.0])
    dm = TopsisCritic(zero_to_one=True, ideal=ideal, nadir=nadir)
    nadir[0] = 100.0  # the caller's array is not the rule's
    assert dm.nadir.tolist() == [10.0, 10.0] and not dm.nadir.flags.writeable
