"""Unicycle kinematics of the UAV with additive position process noise (eqs. 1-4, 20)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["propagate_heading", "nominal_position", "step"]


def propagate_heading(
    heading: float | np.ndarray, turn_rate: ArrayLike, dt: float
) -> np.ndarray | float:
    """theta_k = theta_{k-1} + u2 * dt [rad] (heading first, then position)."""
    return heading + np.asarray(turn_rate, dtype=float) * dt


def nominal_position(
    position: ArrayLike, heading: float, speed: ArrayLike, turn_rate: ArrayLike, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free next position and heading for candidate controls (vectorised).

    theta+ = theta + u2 dt; p+ = p + V [cos theta+, sin theta+] dt.
    ``position`` (2,) or (..., 2), ``heading``, ``speed`` and ``turn_rate`` broadcast
    together (positions by their leading axes); returns ``(p_next (..., 2), theta_next)``.
    """
    theta = propagate_heading(heading, turn_rate, dt)
    V = np.asarray(speed, dtype=float)
    p = np.asarray(position, dtype=float)
    if p.shape[-1:] != (2,):
        raise ValueError(f"position: expected shape (2,) or (..., 2) [m], got {p.shape}")
    # p[..., 0], not p[0]: of an (n, 2) array p[0] is the first position, which was read as
    # every x and p[1] as every y, silently
    x = p[..., 0] + V * np.cos(theta) * dt
    y = p[..., 1] + V * np.sin(theta) * dt
    # np.stack([x, y], axis=-1) (x and y have the broadcast shape), written in place
    p_next = np.empty(np.shape(x) + (2,), dtype=np.result_type(x, y))
    p_next[..., 0] = x
    p_next[..., 1] = y
    return p_next, np.asarray(theta)


def step(
    position: ArrayLike,
    heading: float,
    control: np.ndarray,
    dt: float,
    process_noise_std: ArrayLike,
    rng: np.random.Generator,
) -> tuple[np.ndarray, float]:
    """Execute one control with process noise: p_{k+1} = p_k + V [cos, sin] dt + eps, eps ~ N(0, Q).

    Returns the new position (2,) [m] and the new heading [rad] (not wrapped: headings are
    absolute; only differences are wrapped).
    """
    p_next, theta = nominal_position(position, heading, control[0], control[1], dt)
    noise = rng.standard_normal(2) * np.asarray(process_noise_std, dtype=float)
    return p_next + noise, float(theta)
