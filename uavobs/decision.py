"""TOPSIS with CRITIC weights as a pymoo ``DecisionMaking`` (SPEC section 7, paper 4.2.2).

CRITIC (Diakoulaki, Mavrotas & Papayannakis 1995) weighs each objective by its contrast
(sample standard deviation of the min-max normalised column) times its conflict with the
others (sum of ``1 - r_jk`` over the Pearson correlations). TOPSIS (Hwang & Yoon 1981) ranks
the points by their relative closeness to the ideal point. Every objective is minimised.

Degenerate fronts have defined answers, never NaN:

* one point: equal weights, closeness 0.5, index 0;
* a constant column (its min-max normalisation is 0/0, its correlations NaN): **[I-9]**
  ``constant_column="equal"`` (the default, SPEC section 7's "equal weights") gives every
  objective the weight 1/m; ``constant_column="zero"`` takes CRITIC's own limit instead
  (``sigma_j = 0``, so ``C_j = 0``; its correlations count as 0, no redundancy), which
  keeps the contrast weights of the other columns. With two objectives both give the same
  closeness and pick (a constant column adds nothing to ``d+`` or ``d-``, and the closeness
  does not change when the one remaining weight is scaled); with three or more they differ;
* a column counts as constant when its range is at most ``constant_rtol`` (default
  ``CONSTANT_RTOL`` = 1e-12) of its largest magnitude, in CRITIC and in TOPSIS alike: min-max
  normalisation would turn a rounding-level spread (one ulp) into full contrast and a
  quarter of the weight, and TOPSIS's distance to the ideal would turn it into the pick;
* every column constant (all points identical), or no conflict at all (``sum C = 0``, e.g.
  all columns perfectly positively correlated): equal weights;
* a point with ``d+ + d- = 0`` (the weighted front collapses to one point): closeness 0.5;
* ties in closeness (within ``tie_atol``, default ``TIE_ATOL`` = 1e-12): the lowest index.

Rows are alternatives as given: a point listed twice counts twice in CRITIC's standard
deviations and correlations and in TOPSIS's vector normalisation, and can move the pick
(75 of 500 random 8-point 2-objective fronts with one point tripled). Pass distinct points
(``ParetoPlanner`` does).
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.decision_making import DecisionMaking

from uavobs._checks import check_bool, check_real
from uavobs._plain import settings_repr

# closeness values closer than this are a tie, resolved to the lowest index
TIE_ATOL = 1e-12

# a column whose range is at most this fraction of its largest magnitude is constant (up to
# rounding): min-max normalisation would blow a one-ulp spread up to full contrast
CONSTANT_RTOL = 1e-12

# [I-9] what a constant column does to the CRITIC weights (module docstring)
CONSTANT_COLUMN_RULES = ("equal", "zero")


def _as_front(F: ArrayLike, name: str = "F") -> np.ndarray:
    """Validate a front: a finite, non-empty real array of shape (n, n_obj), as float."""
    try:
        raw = np.asarray(F)
    except ValueError:  # a ragged nesting
        raise ValueError(f"{name} must be a numeric array of shape (n, n_obj)") from None
    if raw.dtype.kind == "c":
        raise ValueError(f"{name} must be real, got a complex array")
    if raw.dtype.kind == "O":
        # real numbers held as objects (Fraction, Decimal, a list of mixed number types)
        for v in raw.ravel():
            if isinstance(v, complex):
                raise ValueError(f"{name} must be real, got a complex number")
            if isinstance(v, str | bytes):
                raise ValueError(f"{name} must be a numeric array of shape (n, n_obj), got strings")
        try:
            raw = raw.astype(float)
        except (TypeError, ValueError):
            raise ValueError(
                f"{name} must be a numeric array of shape (n, n_obj), got non-numbers"
            ) from None
    if raw.dtype.kind not in "biuf":
        raise ValueError(
            f"{name} must be a numeric array of shape (n, n_obj), got dtype {raw.dtype}"
        )
    A = raw.astype(float)
    given = A.shape
    if A.ndim == 1:
        A = A[None, :]
    if A.ndim != 2 or A.shape[0] == 0 or A.shape[1] == 0:
        raise ValueError(f"{name} must have shape (n, n_obj) with n, n_obj >= 1, got {given}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return A


def _check_constant_column(rule: str) -> str:
    if rule not in CONSTANT_COLUMN_RULES:
        raise ValueError(f"constant_column: must be one of {CONSTANT_COLUMN_RULES}, got {rule!r}")
    return rule


def _check_constant_rtol(rtol: float) -> float:
    return check_real("constant_rtol", rtol, 0.0, 1.0)


def _unit_columns(F: np.ndarray) -> np.ndarray:
    """``F`` with every column divided by its largest magnitude (all-zero columns kept).

    Both CRITIC and TOPSIS are invariant to a positive column scale, so this changes no
    result; it only keeps squares and ranges of huge or tiny objectives in float range.
    """
    peak = np.abs(F).max(axis=0)
    return F / np.where(peak > 0.0, peak, 1.0)


def critic_weights(
    F: ArrayLike, constant_column: str = "equal", constant_rtol: float = CONSTANT_RTOL
) -> np.ndarray:
    """CRITIC objective weights ``w`` (sum 1) of a front ``F`` (n, m), SPEC section 7.

    ``N = (F - min) / (max - min)`` column-wise, ``sigma_j`` = sample std (ddof=1) of
    ``N_j``, ``r_jk`` = Pearson correlation, ``C_j = sigma_j * sum_k (1 - r_jk)``,
    ``w = C / sum C``. Degenerate cases (``constant_column``, ``constant_rtol``) as in the
    module docstring.
    """
    constant_column = _check_constant_column(constant_column)
    constant_rtol = _check_constant_rtol(constant_rtol)
    F = _unit_columns(_as_front(F))
    n, m = F.shape
    equal = np.full(m, 1.0 / m)
    if n < 2:
        return equal
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = hi - lo
    # columns are unit-scaled (largest magnitude 1, or all zero): the tolerance is relative
    constant = span <= constant_rtol
    if constant.all() or (constant.any() and constant_column == "equal"):
        return equal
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


def topsis_closeness(
    F: ArrayLike, w: ArrayLike, constant_rtol: float = CONSTANT_RTOL
) -> np.ndarray:
    """TOPSIS relative closeness ``c_i = d-_i / (d+_i + d-_i)`` of a minimised front.

    Vector normalisation of the raw ``F`` (``F_ij / sqrt(sum_i F_ij**2)``; an all-zero
    column keeps scale 1), weighted by ``w``; ideal = column minimum, anti-ideal = column
    maximum; ``d+``/``d-`` Euclidean distances to them; ``d+ + d- = 0`` gives 0.5. A column
    constant up to ``constant_rtol`` adds nothing to either distance.
    """
    constant_rtol = _check_constant_rtol(constant_rtol)
    F = _as_front(F)
    w = np.asarray(w, dtype=float)
    if w.shape != (F.shape[1],):
        raise ValueError(f"w must have shape ({F.shape[1]},), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("w must be finite and non-negative")
    F = _unit_columns(F)
    scale = np.sqrt((F**2).sum(axis=0))
    V = w * F / np.where(scale > 0.0, scale, 1.0)
    # a rounding-level spread is no spread: the pick must not follow an ulp
    V[:, F.max(axis=0) - F.min(axis=0) <= constant_rtol] = 0.0
    d_plus = np.sqrt(((V - V.min(axis=0)) ** 2).sum(axis=1))
    d_minus = np.sqrt(((V - V.max(axis=0)) ** 2).sum(axis=1))
    total = d_plus + d_minus
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(total > 0.0, d_minus / np.where(total > 0.0, total, 1.0), 0.5)
    return c


def _argmax_lowest(c: np.ndarray, tie_atol: float = TIE_ATOL) -> int:
    """Index of the largest value, ties within ``tie_atol`` going to the lowest index."""
    return int(np.flatnonzero(c >= c.max() - tie_atol)[0])


class TopsisCritic(DecisionMaking):
    """Pick one point of a front by TOPSIS with CRITIC weights (SPEC section 7).

    ``TopsisCritic().do(F)`` returns the index of the point with the largest closeness
    (ties within ``tie_atol``: lowest index); ``do(F, return_details=True)`` returns
    ``(index, weights, closeness)``. ``F`` is (n, n_obj), all objectives minimised; a 1-D
    ``F`` is one point. An empty, non-finite or non-real ``F`` raises ``ValueError``.
    ``constant_column`` ("equal", the default, or "zero") and ``constant_rtol`` settle
    constant columns as the module docstring says.

    CRITIC and TOPSIS normalise by the front itself (SPEC section 7). pymoo's
    pre-normalisation is available as for its indicators: ``TopsisCritic(zero_to_one=True,
    ideal=..., nadir=...)`` maps ``F`` by ``(F - ideal) / (nadir - ideal)`` first (this moves
    TOPSIS's vector normalisation, so it can change the pick). ``ideal``/``nadir`` without
    ``zero_to_one=True`` would be ignored and are a ``ValueError``. Unlike pymoo's own
    indicators, ``ideal``/``nadir`` keep the bounds given (pymoo sets them to 0 and 1), so a
    run record holds the rule that made the pick.
    """

    def __init__(
        self,
        zero_to_one: bool = False,
        ideal: ArrayLike | None = None,
        nadir: ArrayLike | None = None,
        constant_column: str = "equal",
        constant_rtol: float = CONSTANT_RTOL,
        tie_atol: float = TIE_ATOL,
    ) -> None:
        if not isinstance(zero_to_one, bool | np.bool_):
            raise ValueError(f"zero_to_one: must be true or false, got {zero_to_one!r}")
        constant_column = _check_constant_column(constant_column)
        constant_rtol = _check_constant_rtol(constant_rtol)
        tie_atol = check_real("tie_atol", tie_atol, 0.0)
        given = [k for k, v in (("ideal", ideal), ("nadir", nadir)) if v is not None]
        if zero_to_one and len(given) < 2:
            raise ValueError("zero_to_one: needs both ideal and nadir")
        if given and not zero_to_one:
            raise ValueError(
                f"{'/'.join(given)}: used only with zero_to_one=True (pymoo's "
                "pre-normalisation); TOPSIS-CRITIC otherwise normalises by the front itself"
            )
        if zero_to_one:
            # copies, read-only: the record keeps the bounds given, not the caller's arrays
            ideal = np.array(ideal, dtype=float)
            nadir = np.array(nadir, dtype=float)
            ideal.flags.writeable = nadir.flags.writeable = False
            with np.errstate(over="ignore"):
                span = nadir - ideal if ideal.shape == nadir.shape else None
            if (
                ideal.ndim != 1
                or span is None
                or not np.all(np.isfinite(ideal) & np.isfinite(nadir) & np.isfinite(span))
                or np.any(span <= 0.0)
            ):
                raise ValueError(
                    "ideal/nadir: must be finite vectors of one length with nadir > ideal "
                    "and a finite nadir - ideal"
                )
        super().__init__(zero_to_one=bool(zero_to_one), ideal=ideal, nadir=nadir)
        # pymoo's PreNormalization replaces the bounds by 0 and 1 once it has built the map;
        # the bounds given are what a record needs (TopsisCritic reads neither)
        self.zero_to_one = bool(zero_to_one)
        # the read-only copies with zero_to_one, else None (given without it is refused)
        self.ideal: np.ndarray | None = ideal if isinstance(ideal, np.ndarray) else None
        self.nadir: np.ndarray | None = nadir if isinstance(nadir, np.ndarray) else None
        self.constant_column = constant_column
        self.constant_rtol = constant_rtol
        self.tie_atol = tie_atol

    def __setstate__(self, state: dict) -> None:
        # pickle and deepcopy give writeable arrays: read-only again, as built
        self.__dict__.update(state)
        for a in (self.ideal, self.nadir):
            if isinstance(a, np.ndarray):
                a.flags.writeable = False

    def __repr__(self) -> str:
        return settings_repr(self)

    @overload
    def do(self, F: ArrayLike, *, return_details: Literal[False] = False) -> int: ...
    @overload
    def do(
        self, F: ArrayLike, *, return_details: Literal[True]
    ) -> tuple[int, np.ndarray, np.ndarray]: ...
    @overload
    def do(
        self, F: ArrayLike, *, return_details: bool
    ) -> int | tuple[int, np.ndarray, np.ndarray]: ...
    def do(
        self, F: ArrayLike, *, return_details: bool = False
    ) -> int | tuple[int, np.ndarray, np.ndarray]:
        """Validate ``F`` and return the chosen index (see the class docstring)."""
        return_details = check_bool("return_details", return_details)
        front = _as_front(F)
        if self.zero_to_one:
            assert self.ideal is not None  # set whenever zero_to_one is (__init__)
            if front.shape[1] != len(self.ideal):
                raise ValueError(
                    f"F has {front.shape[1]} objectives, ideal/nadir {len(self.ideal)}"
                )
            # pymoo's pre-normalisation; a tiny nadir - ideal can overflow the map
            with np.errstate(over="ignore", invalid="ignore"):
                front = self.normalization.forward(front)
            if not np.all(np.isfinite(front)):
                raise ValueError(
                    "F: (F - ideal) / (nadir - ideal) overflows; ideal/nadir are too close "
                    "for this front"
                )
        return self._do(front, return_details=bool(return_details))

    def _do(self, F: np.ndarray, return_details: bool = False, **kwargs):
        w = critic_weights(F, self.constant_column, self.constant_rtol)
        c = topsis_closeness(F, w, self.constant_rtol)
        index = _argmax_lowest(c, self.tie_atol)
        if return_details:
            return index, w, c
        return index
