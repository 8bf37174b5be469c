"""Copies of pymoo Individuals that an archive can own (MOPSO's repository and pbest,
MOEDO's MATLAB-variant archive)."""

from __future__ import annotations

import numpy as np
from pymoo.core.individual import Individual

__all__ = ["owned_copy"]


def owned_copy(ind: Individual) -> Individual:
    """A copy of ``ind`` that shares no array with it: neither ``ind.set(...)`` nor an
    in-place edit of its arrays (``ind.X[:] = ...``, ``ind.get("V")[:] = ...``) reaches
    the copy. The constraint-handling ``config`` stays shared, as pymoo's own copies keep
    it (its adaptive constraint handling edits that one dict in place).

    pymoo's ``Individual.copy(deep=False)`` shares the arrays, and ``deep=True`` also copies
    ``config`` (and costs ~20x more): neither fits an archive.
    """
    d = ind.__dict__.copy()
    for k, v in d.items():
        if type(v) is np.ndarray and v.size:
            d[k] = v.copy()
    if isinstance(d.get("evaluated"), set):
        d["evaluated"] = set(d["evaluated"])
    data = d.get("data")
    if isinstance(data, dict):
        d["data"] = {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in data.items()}
    c = object.__new__(type(ind))
    c.__dict__ = d
    return c
