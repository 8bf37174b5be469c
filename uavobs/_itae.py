"""ITAE, the closed loop's error integral (SPEC 9), kept below `uavobs.simulation`.

`uavobs.metrics.itae` is the public name; `Run.summary` needs the function too, and the
simulation layer must not import the metrics layer above it (DESIGN: data flows one way).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["itae"]


def itae(e: ArrayLike, dt: float, t: ArrayLike | None = None, t0: float = 0.0) -> float:
    """Integral of time-weighted absolute error, ``sum_k t_k |e_k| dt`` (SPEC 9, Tables 3/5).

    ``e`` is the error series (K,), sampled every ``dt`` seconds. Time convention: by default
    ``t_k = t0 + k dt`` for ``k = 0..K-1`` with ``t0 = 0``, i.e. ``e_0`` is the initial error
    at t = 0 and carries no weight; ``t0 = dt`` gives the other convention (``e_0`` measured
    after the first step). An explicit ``t`` (K,) overrides both. Units: [e] * s**2; the
    paper reports ITAE / 1e3.
    """
    e = np.asarray(e, dtype=float)
    if e.ndim != 1 or e.size == 0:
        raise ValueError(f"e must be a non-empty 1-D series, got shape {e.shape}")
    if not np.all(np.isfinite(e)):
        raise ValueError("e must be finite (no NaN or inf)")
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite positive number of seconds, got {dt}")
    if t is None:
        if not np.isfinite(t0):
            raise ValueError(f"t0 must be finite, got {t0}")
        times = t0 + dt * np.arange(e.size)
    else:
        times = np.asarray(t, dtype=float)
        if times.shape != e.shape:
            raise ValueError(f"t must have the shape of e {e.shape}, got {times.shape}")
        if not np.all(np.isfinite(times)):
            raise ValueError("t must be finite (no NaN or inf)")
    return float(np.sum(times * np.abs(e)) * dt)
