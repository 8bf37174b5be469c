"""TOPSIS with CRITIC weights as a pymoo ``DecisionMaking`` (SPEC section 7, paper 4.2.2).

CRITIC (Diakoulaki, Mavrotas & Papayannakis 1995) weighs each objective by its contrast
(sample standard deviation of the min-max normalised column) times its conflict with the
others (sum of ``1 - r_jk`` over the Pearson correlations). TOPSIS (Hwang & Yoon 1981) ranks
the points by their relative closeness to the ideal point. Every objective is minimised.

Degenerate fronts have defined answers, never NaN:

* one point: equal weights, closeness 0.5, index 0;
* a constant column: its min-max normalised column is taken as 0, so its weight is 0;
  its correlation with any column is undefined and is taken as 0 (no redundancy); a column
  counts as constant when its range is at most ``CONSTANT_RTOL`` (1e-12) of its largest
  magnitude, since min-max normalisation would turn a rounding-level spread (one ulp) into
  full contrast and a quarter of the weight;
* every column constant (all points identical), or no conflict at all (``sum C = 0``, e.g.
  all columns perfectly positively correlated): equal weights;
* a point with ``d+ + d- = 0`` (the weighted front collapses to one point): closeness 0.5;
* ties in closeness (within ``TIE_ATOL``): the lowest index wins.

SPEC section 7 names "equal weights" as the degenerate answer; it is read as the answer
when no column has any contrast (the cases above that say so). A constant column beside
varying ones takes CRITIC's own limit (``sigma_j = 0``, so ``C_j = 0``) rather than
making every weight equal: with two objectives the pick is the same either way (a constant
column adds nothing to ``d+`` or ``d-``, and the closeness does not change when the one
remaining weight is scaled); with three or more it keeps the contrast weights of the others.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.decision_making import DecisionMaking

# closeness values closer than this are a tie, resolved to the lowest index
TIE_ATOL = 1e-12

# a column whose range is at most this fraction of its largest magnitude is constant (up to
# rounding): min-max normalisation would blow a one-ulp spread up to full contrast
CONSTANT_RTOL = 1e-12


def _as_front(F: ArrayLike, name: str = "F") -> np.ndarray:
    """Validate a front: a finite, non-empty float array of shape (n, n_obj)."""
    A = np.asarray(F, dtype=float)
    given = A.shape
    if A.ndim == 1:
        A = A[None, :]
    if A.ndim != 2 or A.shape[0] == 0 or A.shape[1] == 0:
        raise ValueError(f"{name} must have shape (n, n_obj) with n, n_obj >= 1, got {given}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return A


def _unit_columns(F: np.ndarray) -> np.ndarray:
    """``F`` with every column divided by its largest magnitude (all-zero columns kept).

    Both CRITIC and TOPSIS are invariant to a positive column scale, so this changes no
    result; it only keeps squares and ranges of huge or tiny objectives in float range.
    """
    peak = np.abs(F).max(axis=0)
    return F / np.where(peak > 0.0, peak, 1.0)


def critic_weights(F: ArrayLike) -> np.ndarray:
    """CRITIC objective weights ``w`` (sum 1) of a front ``F`` (n, m), SPEC section 7.

    ``N = (F - min) / (max - min)`` column-wise, ``sigma_j`` = sample std (ddof=1) of
    ``N_j``, ``r_jk`` = Pearson correlation, ``C_j = sigma_j * sum_k (1 - r_jk)``,
    ``w = C / sum C``. Degenerate cases as in the module docstring.
    """
    F = _unit_columns(_as_front(F))
    n, m = F.shape
    equal = np.full(m, 1.0 / m)
    if n < 2:
        return equal
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = hi - lo
    # columns are unit-scaled (largest magnitude 1, or all zero): the tolerance is relative
    constant = span <= CONSTANT_RTOL
    # a constant column carries no contrast: normalise it to 0 rather than 0/0
    N = (F - lo) / np.where(constant, 1.0, span)
    N[:, constant] = 0.0
    sigma = N.std(axis=0, ddof=1)
    Z = N - N.mean(axis=0)
    norm = np.sqrt((Z**2).sum(axis=0))
    valid = norm > 0.0
    Zn = Z / np.where(valid, norm, 1.0)
    R = Zn.T @ Zn
    # undefined correlations (a zero-variance column) count as no correlation
    R[~valid, :] = 0.0
    R[:, ~valid] = 0.0
    R = np.clip(R, -1.0, 1.0)
    np.fill_diagonal(R, 1.0)
    C = sigma * (1.0 - R).sum(axis=0)
    total = C.sum()
    if not total > 0.0:
        return equal
    return C / total


def topsis_closeness(F: ArrayLike, w: ArrayLike) -> np.ndarray:
    """TOPSIS relative closeness ``c_i = d-_i / (d+_i + d-_i)`` of a minimised front.

    Vector normalisation of the raw ``F`` (``F_ij / sqrt(sum_i F_ij**2)``; an all-zero
    column keeps scale 1), weighted by ``w``; ideal = column minimum, anti-ideal = column
    maximum; ``d+``/``d-`` Euclidean distances to them; ``d+ + d- = 0`` gives 0.5.
    """
    F = _as_front(F)
    w = np.asarray(w, dtype=float)
    if w.shape != (F.shape[1],):
        raise ValueError(f"w must have shape ({F.shape[1]},), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("w must be finite and non-negative")
    F = _unit_columns(F)
    scale = np.sqrt((F**2).sum(axis=0))
    V = w * F / np.where(scale > 0.0, scale, 1.0)
    d_plus = np.sqrt(((V - V.min(axis=0)) ** 2).sum(axis=1))
    d_minus = np.sqrt(((V - V.max(axis=0)) ** 2).sum(axis=1))
    total = d_plus + d_minus
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(total > 0.0, d_minus / np.where(total > 0.0, total, 1.0), 0.5)
    return c


def _argmax_lowest(c: np.ndarray) -> int:
    """Index of the largest value, ties within ``TIE_ATOL`` going to the lowest index."""
    return int(np.flatnonzero(c >= c.max() - TIE_ATOL)[0])


class TopsisCritic(DecisionMaking):
    """Pick one point of a front by TOPSIS with CRITIC weights (SPEC section 7).

    ``TopsisCritic().do(F)`` returns the index of the point with the largest closeness
    (ties: lowest index); ``do(F, return_details=True)`` returns
    ``(index, weights, closeness)``. ``F`` is (n, n_obj), all objectives minimised; a 1-D
    ``F`` is one point. An empty or non-finite ``F`` raises ``ValueError``.

    CRITIC and TOPSIS normalise by the front itself (SPEC section 7). pymoo's
    pre-normalisation is available as for its indicators: ``TopsisCritic(zero_to_one=True,
    ideal=..., nadir=...)`` maps ``F`` by ``(F - ideal) / (nadir - ideal)`` first (this moves
    TOPSIS's vector normalisation, so it can change the pick). ``ideal``/``nadir`` without
    ``zero_to_one=True`` would be ignored and are a ``ValueError``.
    """

    def __init__(self, zero_to_one: bool = False, ideal=None, nadir=None) -> None:
        if not isinstance(zero_to_one, bool | np.bool_):
            raise ValueError(f"zero_to_one: must be true or false, got {zero_to_one!r}")
        given = [k for k, v in (("ideal", ideal), ("nadir", nadir)) if v is not None]
        if zero_to_one and len(given) < 2:
            raise ValueError("zero_to_one: needs both ideal and nadir")
        if given and not zero_to_one:
            raise ValueError(
                f"{'/'.join(given)}: used only with zero_to_one=True (pymoo's "
                "pre-normalisation); TOPSIS-CRITIC otherwise normalises by the front itself"
            )
        if zero_to_one:
            ideal = np.asarray(ideal, dtype=float)
            nadir = np.asarray(nadir, dtype=float)
            if (
                ideal.ndim != 1
                or ideal.shape != nadir.shape
                or not np.all(np.isfinite(ideal) & np.isfinite(nadir))
                or np.any(nadir <= ideal)
            ):
                raise ValueError(
                    "ideal/nadir: must be finite vectors of one length with nadir > ideal"
                )
        super().__init__(zero_to_one=bool(zero_to_one), ideal=ideal, nadir=nadir)

    def do(self, F: ArrayLike, *args, **kwargs):
        """Validate ``F`` and return the chosen index (see the class docstring)."""
        F = _as_front(F)
        # pymoo's optional pre-normalisation (identity unless zero_to_one=True was given)
        return self._do(self.normalization.forward(F), *args, **kwargs)

    def _do(self, F: np.ndarray, return_details: bool = False, **kwargs):
        w = critic_weights(F)
        c = topsis_closeness(F, w)
        index = _argmax_lowest(c)
        if return_details:
            return index, w, c
        return index
