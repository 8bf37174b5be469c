"""Biased bearing-only sensor (eqs. 13-14) and angle wrapping."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["wrap", "bearing", "measure_bearing"]


def wrap(angle: ArrayLike) -> np.ndarray | float:
    """Wrap an angle [rad] to [-pi, pi).

    The reference angle wrap of uavobs: the numpy models wrap angle differences with it.
    Two fast paths use equivalent forms that differ only at ±pi: the compound-eye clouds
    (`uavobs.observability`'s ``_mod_two_pi``, which maps the (-2e-16, 0) edge to +pi) and
    the CasADi model (``atan2(cross, dot)``).
    """
    out = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    # np.mod of a tiny negative number rounds up to 2 pi, which would give +pi
    if np.ndim(out) == 0:
        return float(out - 2.0 * np.pi) if out >= np.pi else float(out)
    out[out >= np.pi] -= 2.0 * np.pi
    return out


def bearing(source: ArrayLike, target: ArrayLike) -> np.ndarray | float:
    """Bearing atan2(t2 - s2, t1 - s1) [rad] from ``source`` to ``target``; last axis = (x, y).

    Broadcasts over leading axes. A coincident pair gives atan2(0, 0) = 0, never NaN.
    """
    s = np.asarray(source, dtype=float)
    t = np.asarray(target, dtype=float)
    out = np.arctan2(t[..., 1] - s[..., 1], t[..., 0] - s[..., 0])
    if np.ndim(out) == 0:
        return float(out)
    return out


def measure_bearing(
    position: ArrayLike,
    target: ArrayLike,
    bias: float,
    noise_std: float,
    rng: np.random.Generator,
) -> np.ndarray | float:
    """Biased noisy bearing Z = wrap(atan2(x_T - p) + b + v), v ~ N(0, noise_std²) (eq. 14).

    ``position`` has shape (..., 2); one noise draw per position. Angles in radians.
    """
    b = bearing(position, target)
    noise = rng.standard_normal(np.shape(b)) * noise_std
    return wrap(b + bias + noise)
