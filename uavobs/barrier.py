"""The control-barrier constraint of eq. (30) on h = sin²(alpha - theta)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uavobs.sensing import wrap

__all__ = ["barrier_constraint"]


def barrier_constraint(
    heading_next: ArrayLike, bearing_next: ArrayLike, turn_rate: ArrayLike, delta: float
) -> np.ndarray:
    """g(u) = sin(2(theta+ - alpha+)) u2 + delta sin²(alpha+ - theta+) >= 0 (eq. 30) [I-7].

    h = sin²(alpha - theta) is 0 when the UAV heads straight at or away from the target,
    where bearings carry no range information; g >= 0 keeps h from decaying faster than
    exp(-delta t). Angles in rad, turn rate in rad/s. Feasible where g >= 0.
    """
    d = wrap(np.asarray(heading_next, dtype=float) - np.asarray(bearing_next, dtype=float))
    return np.sin(2.0 * d) * np.asarray(turn_rate, dtype=float) + delta * np.sin(d) ** 2
