import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavobs.barrier import barrier_constraint
from uavobs.dynamics import nominal_position, step
from uavobs.sensing import bearing, measure_bearing, wrap


@settings(deadline=None)  # as the suite's other @given tests: a loaded host stalls 200 ms
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_wrap_range_and_idempotent(a):
    w = wrap(a)
    assert -math.pi <= w < math.pi
    assert wrap(w) == pytest.approx(w, abs=1e-9)
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-6)


def test_wrap_values():
    np.testing.assert_allclose(
        wrap(np.array([math.pi, -math.pi, 3 * math.pi / 2, 0.1])),
        [-math.pi, -math.pi, -math.pi / 2, 0.1],
    )


def test_bearing_and_coincident_points():
    assert bearing([0, 0], [1, 1]) == pytest.approx(math.pi / 4)
    assert bearing([1, 1], [1, 1]) == 0.0
    np.testing.assert_allclose(bearing(np.array([[0, 0], [0, 1]]), [0, 2]), [math.pi / 2] * 2)


def test_measurement_noise_and_bias(rng):
    z = measure_bearing(np.zeros((20000, 2)), np.array([100.0, 0.0]), 0.1, 0.01, rng)
    assert np.mean(z) == pytest.approx(0.1, abs=3e-4)
    assert np.std(z) == pytest.approx(0.01, rel=0.03)


def test_kinematics_heading_first():
    p, th = nominal_position(np.array([0.0, 0.0]), 0.0, np.array([10.0]), np.array([0.2]), 0.5)
    assert th[0] == pytest.approx(0.1)
    np.testing.assert_allclose(p[0], [10 * math.cos(0.1) * 0.5, 10 * math.sin(0.1) * 0.5])
    p2, th2 = step(
        np.zeros(2), 0.0, np.array([10.0, 0.2]), 0.5, np.zeros(2), np.random.default_rng(0)
    )
    np.testing.assert_allclose(p2, p[0])
    assert th2 == pytest.approx(0.1)


def test_barrier_hand_values():
    # theta+ - alpha+ = 0.3 rad, u2 = 0.2 rad/s, delta = 0.12
    g = barrier_constraint(np.array([1.3]), np.array([1.0]), np.array([0.2]), 0.12)
    assert g[0] == pytest.approx(math.sin(0.6) * 0.2 + 0.12 * math.sin(0.3) ** 2)
    # heading straight at the target: h = 0, g = 0
    assert barrier_constraint(np.array([0.5]), np.array([0.5]), np.array([0.3]), 0.12)[0] == 0
    # the difference is wrapped: +2pi changes nothing
    g2 = barrier_constraint(np.array([1.3 + 2 * math.pi]), np.array([1.0]), np.array([0.2]), 0.12)
    assert g2[0] == pytest.approx(g[0])


def test_nominal_position_broadcasts_over_positions():
    # of an (n, 2) position array p[0] is the first position: it was read as every x and
    # p[1] as every y, so two UAVs at (0, 0) and (10, 10) both went to (1, 10)
    P = np.array([[0.0, 0.0], [10.0, 10.0]])
    p, th = nominal_position(P, 0.0, np.array([2.0, 2.0]), np.array([0.0, 0.0]), 0.5)
    np.testing.assert_array_equal(p, [[1.0, 0.0], [11.0, 10.0]])
    for k in range(2):  # each row as the single-position call gives it
        pk, _ = nominal_position(P[k], 0.0, 2.0, 0.0, 0.5)
        np.testing.assert_array_equal(p[k], pk)
    with pytest.raises(ValueError, match=r"^position: expected shape \(2,\)"):
        nominal_position(np.zeros(3), 0.0, 2.0, 0.0, 0.5)
