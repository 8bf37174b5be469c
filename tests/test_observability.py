import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from uavobs.observability import (
    J_CAP,
    CompoundEyeSamples,
    MMDObservability,
    bearing_samples,
    j_hat,
    kappa_threshold,
    mmd_biased,
    mmd_biased_squared,
    observability_map,
)


def test_kappa_paper_value():
    assert kappa_threshold(100, 0.05, 1) == pytest.approx(0.48759, abs=5e-6)
    assert kappa_threshold(400, 0.05, 1) == pytest.approx(0.48759 / 2, abs=5e-6)
    with pytest.raises(ValueError, match="error_rate: the error rate a must be in"):
        kappa_threshold(100, 1.5, 1)


def _mmd_loop(x, y, beta):
    k = lambda s, t: math.exp(-((s - t) ** 2) / (2 * beta * beta))  # noqa: E731
    m, n = len(x), len(y)
    kxx = sum(k(a, b) for a in x for b in x) / m**2
    kyy = sum(k(a, b) for a in y for b in y) / n**2
    kxy = sum(k(a, b) for a in x for b in y) / (m * n)
    return math.sqrt(max(kxx + kyy - 2 * kxy, 0.0))


def test_mmd_against_double_loop(rng):
    x = rng.normal(0, 1, 30)
    Y = rng.normal(0.5, 1.3, (4, 30))
    got = mmd_biased(x, Y, beta=0.7)
    want = [_mmd_loop(x, y, 0.7) for y in Y]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert mmd_biased(x, Y[0], beta=0.7) == pytest.approx(want[0], rel=1e-12)


vec = arrays(np.float64, 12, elements=st.floats(-5, 5))


_SAME_MULTISET = (  # y is x reordered: MMD_b² is 0 up to rounding, 0.0 one way round and
    # 2.2e-16 the other, so MMD_b is 0.0 and 1.49e-8 (found by hypothesis)
    np.array([1, 1, 0, 0, 0, 0, 1, 1.5, 0, 0, 0, 0], dtype=float),
    np.array([1.5, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0], dtype=float),
    3.0,
)


@settings(max_examples=50, deadline=None)
@given(vec, vec, st.floats(0.1, 5))
@example(*_SAME_MULTISET)
def test_mmd_properties(x, y, beta):
    assert mmd_biased(x, x, beta) == pytest.approx(0.0, abs=1e-6)
    a, b = mmd_biased(x, y, beta), mmd_biased(y, x, beta)
    assert a >= 0.0
    # symmetric up to rounding: of MMD_b², whose terms are kernel means <= 1; MMD_b is its
    # square root, which turns a rounding-level 1e-16 into 1e-8 near 0
    assert mmd_biased_squared(x, y, beta) == pytest.approx(
        mmd_biased_squared(y, x, beta), abs=1e-12
    )
    assert a == pytest.approx(b, rel=1e-9, abs=1e-7)
    # shift invariance of the kernel
    assert mmd_biased(x + 3.0, y + 3.0, beta) == pytest.approx(a, abs=1e-6)


def test_j_hat_cap_finite():
    assert j_hat(0.0, 0.5) == J_CAP
    assert j_hat(np.array([0.25, 0.0]), 0.5).tolist() == [1.0, J_CAP]


def test_samples_deterministic_for_seed():
    a = CompoundEyeSamples.draw(np.random.default_rng(3), 100)
    b = CompoundEyeSamples.draw(np.random.default_rng(3), 100)
    np.testing.assert_array_equal(a.position_noise, b.position_noise)
    assert a.m == 100


def test_bearing_samples_relative_and_expanded():
    eps = np.zeros((5, 2))
    v = np.full(5, 1.0)
    y = bearing_samples(
        np.array([[0.0, 0.0]]),
        np.array([10.0, 10.0]),
        math.pi / 4,
        eps,
        v,
        np.array([1.0, 1.0]),
        0.01,
        8.0,
    )
    np.testing.assert_allclose(y, 8.0 * 0.01)
    # relative to alpha near the +-pi cut the cloud is not split
    y = bearing_samples(
        np.array([[0.0, 0.0]]),
        np.array([-10.0, 0.0]),
        math.pi,
        np.random.default_rng(0).standard_normal((100, 2)),
        np.zeros(100),
        np.array([1.0, 1.0]),
        0.0,
        1.0,
    )
    assert np.ptp(y) < 0.5


@pytest.mark.parametrize(
    "origin,target,std",
    [
        ((20.0, 20.0), (300.0, 300.0), 5.0),  # paper start, far away: narrow clouds
        ((250.0, 250.0), (300.0, 300.0), 5.0),  # near the safe distance
        ((20.0, 20.0), (60.0, 60.0), 3.0),  # Fig. 9 setting
        ((55.0, 58.0), (60.0, 60.0), 7.0),  # very close: the direct fallback
    ],
)
def test_series_matches_direct(origin, target, std):
    s = CompoundEyeSamples.draw(np.random.default_rng(7), 100)
    kw = dict(process_std=(std, std), bearing_std=math.radians(0.5))
    fast = MMDObservability(origin, target, s, method="series", **kw)
    ref = MMDObservability(origin, target, s, method="direct", **kw)
    pts = np.asarray(origin) + np.random.default_rng(1).uniform(-25, 25, (400, 2))
    a, b = fast.j_hat(pts), ref.j_hat(pts)
    mask = b <= 10
    assert mask.any()
    np.testing.assert_allclose(a[mask], b[mask], rtol=1e-8)
    np.testing.assert_allclose(fast.mmd(pts), ref.mmd(pts), atol=1e-7)


def _mmd2_longdouble(x, Y, beta):
    """MMD_b² by the exact kernel sums in x87 extended precision (~1e-19): the reference."""
    x, Y = x.astype(np.longdouble), Y.astype(np.longdouble)
    c = np.longdouble(-0.5) / np.longdouble(beta) ** 2
    kxx = np.exp(c * (x[:, None] - x[None, :]) ** 2).mean()
    kyy = np.exp(c * (Y[:, :, None] - Y[:, None, :]) ** 2).mean(axis=(1, 2))
    kxy = np.exp(c * (Y[:, :, None] - x[None, None, :]) ** 2).mean(axis=(1, 2))
    return kxx + kyy - 2 * kxy


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="needs 80-bit long double")
def test_series_keeps_relative_precision_up_to_the_cap():
    """J-hat to 2e-12 relative at every value below the cap, where MMD_b² is ~1e-7 of kxx.

    The paper start with random controls (seed 100 gives J-hat up to 6e5, the 1e6 cap being
    where MMD_b² is ~2e-7): the series sum_n (A_n - B_n)² (truncation below 4e-17) keeps
    its precision; the kernel-sum form kxx + kyy - 2 kxy in float64 loses ~eps / MMD_b²
    relative (measured 7e-10 at J-hat 6e5; the bound asserted below).
    """
    from uavobs import Scenario
    from uavobs.problems.step import StepProblem

    sc = Scenario.paper()
    start, target = np.array([20.0, 20.0]), np.array([280.0, 280.0])
    rng = np.random.default_rng(0)
    X = np.column_stack(
        [rng.uniform(*sc.speed_bounds, 300), rng.uniform(*sc.turn_rate_bounds, 300)]
    )
    heading = math.atan2(260, 260)
    problem = StepProblem(sc, start, heading, target, objective="mmd", seed=100)
    direct = StepProblem(sc, start, heading, target, objective="mmd", seed=100, mmd_method="direct")
    fast, ref = problem.observability, direct.observability
    pts = problem.next_state(X)[0]
    d2 = _mmd2_longdouble(fast.x, fast.candidate_samples(pts), fast.beta)
    exact = np.asarray(j_hat(d2.astype(float), fast.kappa), dtype=float)
    below = exact < J_CAP
    assert below.sum() == 300 and exact[below].max() > 1e5
    # measured 3.3e-13; the README claims ~1e-12
    np.testing.assert_allclose(fast.j_hat(pts)[below], exact[below], rtol=2e-12, atol=0)
    rel_direct = np.abs(ref.j_hat(pts)[below] - exact[below]) / exact[below]
    assert np.all(rel_direct <= 32 * np.finfo(float).eps * exact[below] / fast.kappa**2 + 1e-13)


@pytest.fixture(scope="module")
def maps():
    out = {}
    for s in (3.0, 5.0, 7.0):
        out[("q", s)] = observability_map(process_std=s, resolution=2.0)
    for b in (0.0, 0.5, 1.0):
        out[("r", b)] = observability_map(
            process_std=3.0, bearing_std=math.radians(b) or 1e-12, resolution=2.0
        )
    return out


def _cell(mp, x, y):
    return mp.J[np.argmin(np.abs(mp.ys - y)), np.argmin(np.abs(mp.xs - x))]


def test_map_unobservable_on_segment_observable_off_it(maps):
    mp = maps[("q", 3.0)]
    # points on the segment from the start (20, 20) towards the target (60, 60)
    on = [_cell(mp, t, t) for t in (24, 30, 36, 42)]
    assert min(on) >= 1.0
    # points well off the segment
    off = [_cell(mp, 20, 60), _cell(mp, 60, 20), _cell(mp, 80, 40), _cell(mp, 10, 80)]
    assert max(off) < 1.0


def test_map_unobservable_area_grows_with_process_noise(maps):
    frac = [maps[("q", s)].unobservable.mean() for s in (3.0, 5.0, 7.0)]
    assert frac[0] < frac[1] < frac[2]
    assert frac[2] > 1.3 * frac[0]


def test_map_barely_changes_with_bearing_noise(maps):
    frac = [maps[("r", b)].unobservable.mean() for b in (0.0, 0.5, 1.0)]
    assert max(frac) - min(frac) < 0.2 * np.mean(frac)
    q_spread = maps[("q", 7.0)].unobservable.mean() - maps[("q", 3.0)].unobservable.mean()
    assert max(frac) - min(frac) < 0.5 * q_spread


def test_map_validation():
    with pytest.raises(ValueError, match="resolution"):
        observability_map(resolution=0)
    # found by review: these were accepted (an all-NaN map, reported as 0 % unobservable)
    for kwargs, field in (
        (dict(process_std=-1.0), "process_std"),
        (dict(bearing_std=float("nan")), "bearing_std"),
        (dict(beta=1e-160), "beta"),
        (dict(beta=float("inf")), "beta"),
        (dict(error_rate=1.5), "error_rate"),
    ):
        with pytest.raises(ValueError, match=f"^{field}: "):
            observability_map(resolution=45.0, **kwargs)


def test_the_smallest_kernel_width_still_gives_finite_values():
    from uavobs.observability import MIN_KERNEL_WIDTH

    res = observability_map(resolution=15.0, beta=MIN_KERNEL_WIDTH)
    assert np.all(np.isfinite(res.J))
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=20), rng.normal(size=(3, 20))
    assert np.all(np.isfinite(mmd_biased_squared(x, y, MIN_KERNEL_WIDTH)))


def test_compound_eye_samples_are_read_only_checked_copies():
    from uavobs.observability import CompoundEyeSamples

    rng = np.random.default_rng(0)
    raw = [rng.standard_normal((6, 2)), rng.standard_normal((6, 2))]
    raw += [rng.standard_normal(6).tolist(), rng.standard_normal(6).astype(np.float32)]
    s = CompoundEyeSamples(*raw)
    raw[0][0, 0] = 99.0  # the caller's array is not the samples'
    assert s.position_noise[0, 0] != 99.0 and s.m == 6
    for name in ("position_noise", "position_noise_next", "bearing_noise", "bearing_noise_next"):
        a = getattr(s, name)
        assert a.dtype == float and not a.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0.0
    drawn = CompoundEyeSamples.draw(np.random.default_rng(1), 5)
    assert not drawn.bearing_noise.flags.writeable
    bad = [
        ((raw[0][:, :1], raw[1], raw[2], raw[3]), r"position_noise: expected finite .* \(m, 2\)"),
        ((raw[0], raw[1][:5], raw[2], raw[3]), r"position_noise_next: expected 6 rows"),
        ((raw[0], raw[1], ["a"] * 6, raw[3]), r"bearing_noise: expected .*, got not numbers"),
        ((raw[0], raw[1], raw[2], [np.nan] * 6), r"bearing_noise_next: expected finite"),
    ]
    for args, message in bad:
        with pytest.raises(ValueError, match=message):
            CompoundEyeSamples(*args)


@pytest.mark.parametrize("chunk", [0, -1, -512])
def test_map_refuses_a_chunk_below_one(chunk):
    # -1 made range() step backwards, so J came back as np.empty's uninitialised memory
    # (values such as 1e298 and 4e-310, read as a map); 0 raised numpy's unnamed
    # "arg 3 must not be zero"
    with pytest.raises(ValueError, match=r"^chunk: must be an integer >= 1"):
        observability_map(extent=(0.0, 5.0, 0.0, 5.0), m=5, chunk=chunk)
    small = observability_map(extent=(0.0, 5.0, 0.0, 5.0), m=5, chunk=1)
    np.testing.assert_array_equal(small.J, observability_map(extent=(0.0, 5.0, 0.0, 5.0), m=5).J)


def test_a_candidate_has_the_same_bits_in_any_batch_beyond_the_unscaled_orders():
    # with p_max > 200 the moments went through the scaled recursion when the batch's
    # largest order passed 200 and unscaled otherwise: 103 of these 400 candidates changed
    # in the last bits with the other candidates of their batch (the class promises the
    # same bits in any batch, which keeps the optimizer's ties exact)
    samples = CompoundEyeSamples.draw(np.random.default_rng(0), 100)
    obs = MMDObservability(
        (20.0, 20.0), (60.0, 60.0), samples, (3.0, 3.0), math.radians(0.5), p_max=400
    )
    P = np.random.default_rng(3).uniform(0.0, 90.0, (400, 2))
    together = obs.mmd_squared(P)
    alone = np.array([obs.mmd_squared(p[None])[0] for p in P])
    np.testing.assert_array_equal(together, alone)
    direct = MMDObservability(
        (20.0, 20.0), (60.0, 60.0), samples, (3.0, 3.0), math.radians(0.5), method="direct"
    )
    np.testing.assert_allclose(together, direct.mmd_squared(P), rtol=1e-9, atol=1e-15)


def test_large_batches_are_evaluated_in_blocks_with_the_same_values(monkeypatch):
    # the series path held several (n, m) arrays of the whole batch at once (pop_size and
    # mmd_samples, both allowed up to 1e5, asked for 3 x 80 GB); now blocks of at most
    # _CANDIDATE_CHUNK samples, whose values are those of the whole batch bit for bit
    import tracemalloc

    import uavobs.observability as ob

    samples = CompoundEyeSamples.draw(np.random.default_rng(0), 500)
    obs = MMDObservability((20.0, 20.0), (300.0, 300.0), samples, (5.0, 5.0), 0.01)
    P = np.random.default_rng(1).uniform(0.0, 40.0, (2000, 2))
    whole = np.array([obs.mmd_squared(P[s : s + 100]) for s in range(0, 2000, 100)]).ravel()
    # raising=False: the name is new with the blocks
    monkeypatch.setattr(ob, "_CANDIDATE_CHUNK", 1 << 16, raising=False)  # 131 candidates
    tracemalloc.start()
    try:
        blocked = obs.mmd_squared(P)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    np.testing.assert_array_equal(blocked, whole)
    assert peak < 4 * (1 << 16) * 8 + 2000 * 8 * 4  # a few blocks, never 2000 x 500 (8 MB)
