"""Distributional observability (section 3, Algorithm 1): MMD between compound-eye bearing clouds.

The compound-eye sampler draws m positions around the current point and m around the
candidate next point, plus m bearing-noise values for each. The bearing samples are taken
relative to the current bearing alpha and expanded by lambda [I-5]. The biased MMD
(V-statistic) between the two clouds, compared with the Gretton et al. (2012) threshold
kappa, gives J-hat = (kappa / MMD_b)²: J-hat < 1 means the two bearing distributions are
distinguishable at error rate a ("distributionally observable").

Everything here is pure numpy, vectorised over candidate points, with randomness passed in.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from uavobs._checks import check_array, check_generator, check_int, check_real
from uavobs._plain import settings_repr
from uavobs.scenario import MIN_KERNEL_WIDTH
from uavobs.sensing import bearing, wrap

__all__ = [
    "J_CAP",
    "SERIES_TOL",
    "SERIES_P_MAX",
    "series_radius",
    "kappa_threshold",
    "gaussian_kernel",
    "mmd_biased",
    "mmd_biased_squared",
    "j_hat",
    "CompoundEyeSamples",
    "bearing_samples",
    "MMDObservability",
    "ObservabilityMap",
    "observability_map",
]

J_CAP = 1e6
"""Cap on J-hat where MMD_b is (numerically) zero: large and finite, never inf or NaN."""

SERIES_TOL = 1e-17
"""Default truncation bound of the MMD series (its MMD_b² truncation error is below
4 SERIES_TOL; float64 rounding, ~1e-16 relative, is larger at this default)."""

SERIES_P_MAX = 128
"""Default largest series order; wider clouds fall back to the exact kernel sums."""

_TWO_PI = 2.0 * np.pi
_DIRECT_CHUNK = 1 << 22  # elements of one (n, m, m) kernel block in the direct path
_CANDIDATE_CHUNK = 1 << 22  # cloud samples (n m) of one block of candidates in mmd_squared
_UNSCALED_MAX_ORDER = 200  # orders up to which the series moments go unscaled (see _moments)


def kappa_threshold(m: int, a: float = 0.05, B: float = 1.0) -> float:
    """kappa = sqrt(2B/m) (1 + sqrt(2 ln(1/a))) (Gretton et al. 2012, MMD_b bound, eq. 27-28).

    ``m`` samples per distribution, error rate ``a`` in (0, 1), kernel bound ``B`` > 0.
    kappa_threshold(100, 0.05, 1) = 0.48759...
    """
    # a bool is no sample count (True gave kappa for m = 1)
    if not (isinstance(m, int | np.integer) and not isinstance(m, bool) and m >= 1):
        raise ValueError(f"m: must be an integer >= 1, got {m!r}")
    if not 0.0 < a < 1.0:
        raise ValueError(f"error_rate: the error rate a must be in (0, 1), got {a!r}")
    # finite: B = inf gave kappa = inf, and J-hat the cap at every point
    if not (B > 0.0 and math.isfinite(B)):
        raise ValueError(f"kernel_bound: the kernel bound B must be finite and > 0, got {B!r}")
    a = float(a)  # a numpy scalar would warn on the overflow below
    inv = 1.0 / a
    # ln(1/a) as -ln(a) where 1/a overflows (a < 5.6e-309): finite for every positive float
    log_inv = math.log(inv) if math.isfinite(inv) else -math.log(a)
    return math.sqrt(2.0 * B / m) * (1.0 + math.sqrt(2.0 * log_inv))


def _check_beta(beta: float) -> None:
    check_real("beta", beta, MIN_KERNEL_WIDTH)  # the kernel width [rad]


def gaussian_kernel(s: ArrayLike, t: ArrayLike, beta: float = 1.0) -> np.ndarray:
    """k(s, t) = exp(-(s - t)² / (2 beta²)), broadcasting."""
    _check_beta(beta)  # beta = 0 gave NaN at s = t
    d = np.asarray(s, dtype=float) - np.asarray(t, dtype=float)
    return np.exp(-(d * d) / (2.0 * beta * beta))


def _blocked_mean(a: np.ndarray, b: np.ndarray, c: float) -> float:
    """mean_ij exp(c (a_i - b_j)²) in blocks of a's samples, for one m x m' block too large
    for memory (more than _DIRECT_CHUNK elements)."""
    rows = max(1, _DIRECT_CHUNK // max(1, len(b)))
    total = 0.0
    for s in range(0, len(a), rows):
        d = a[s : s + rows, None] - b[None, :]
        np.square(d, out=d)
        d *= c
        np.exp(d, out=d)
        total += float(d.sum())
    return total / (len(a) * len(b))


def _mean_kernel(x: np.ndarray, y: np.ndarray, beta: float) -> np.ndarray:
    """mean_ij k(x_i, y_j) for x (m,) and y (n, m'), chunked over n (and, when one m x m'
    block would exceed _DIRECT_CHUNK elements, over x's samples); returns (n,)."""
    n, m2 = y.shape
    m1 = x.shape[0]
    out = np.empty(n)
    c = -0.5 / (beta * beta)
    if m1 * m2 > _DIRECT_CHUNK:
        for s in range(n):
            out[s] = _blocked_mean(x, y[s], c)
        return out
    step = max(1, _DIRECT_CHUNK // max(1, m1 * m2))
    for s in range(0, n, step):
        d = y[s : s + step, None, :] - x[None, :, None]
        np.square(d, out=d)
        d *= c
        np.exp(d, out=d)
        out[s : s + step] = d.mean(axis=(1, 2))
    return out


def _self_mean_kernel(y: np.ndarray, beta: float) -> np.ndarray:
    """mean_ij k(y_i, y_j) per row of y (n, m) (blocked as `_mean_kernel`); returns (n,)."""
    n, m = y.shape
    out = np.empty(n)
    c = -0.5 / (beta * beta)
    if m * m > _DIRECT_CHUNK:
        for s in range(n):
            out[s] = _blocked_mean(y[s], y[s], c)
        return out
    step = max(1, _DIRECT_CHUNK // max(1, m * m))
    for s in range(0, n, step):
        blk = y[s : s + step]
        d = blk[:, :, None] - blk[:, None, :]
        np.square(d, out=d)
        d *= c
        np.exp(d, out=d)
        out[s : s + step] = d.mean(axis=(1, 2))
    return out


def mmd_biased_squared(x: ArrayLike, y: ArrayLike, beta: float = 1.0) -> np.ndarray | float:
    """MMD_b² = mean k(x,x) + mean k(y,y) - 2 mean k(x,y) (biased V-statistic, eq. 26).

    ``x`` has shape (m,); ``y`` (m',) or (n, m'). Clipped at 0 against rounding.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.shape[0] < 1:
        raise ValueError(f"x: expected shape (m,) with m >= 1, got {x.shape}")
    y_arr = np.asarray(y, dtype=float)
    if y_arr.ndim not in (1, 2) or y_arr.shape[-1] < 1:
        # an empty sample set gave NaN (a mean of nothing) with numpy's warnings
        raise ValueError(f"y: expected shape (m,) or (n, m) with m >= 1, got {y_arr.shape}")
    _check_beta(beta)
    Y = np.atleast_2d(y_arr)
    kxx = _self_mean_kernel(x[None, :], beta)[0]
    val = np.maximum(kxx + _self_mean_kernel(Y, beta) - 2.0 * _mean_kernel(x, Y, beta), 0.0)
    return float(val[0]) if y_arr.ndim == 1 else val


def mmd_biased(x: ArrayLike, y: ArrayLike, beta: float = 1.0) -> np.ndarray | float:
    """MMD_b (not squared) between samples x (m,) and y (m,) or (n, m) with a Gaussian kernel."""
    return np.sqrt(mmd_biased_squared(x, y, beta))


def j_hat(mmd_squared: ArrayLike, kappa: float, cap: float = J_CAP) -> np.ndarray | float:
    """J-hat = (kappa / MMD_b)² = kappa² / MMD_b², capped at ``cap`` where MMD_b -> 0.

    A NaN MMD (from a NaN input) gives NaN, not the cap. ``kappa`` and ``cap`` must be
    finite and > 0.
    """
    # cap = 0 raised ZeroDivisionError, cap < 0 gave inf; kappa NaN gave the cap everywhere
    kappa = check_real("kappa", kappa, 0.0, low_open=True)
    cap = check_real("cap", cap, 0.0, low_open=True)
    return _j_hat(mmd_squared, kappa, cap)


def _j_hat(mmd_squared: ArrayLike, kappa: float, cap: float) -> np.ndarray | float:
    """`j_hat` with ``kappa`` and ``cap`` known to be valid (MMDObservability checked them
    once; the checks cost 3.5 us per evaluation, 0.4 % of the paper loop)."""
    d2 = np.asarray(mmd_squared, dtype=float)
    floor = kappa * kappa / cap
    out = np.where(d2 > floor, kappa * kappa / np.maximum(d2, floor), cap)
    out = np.where(np.isnan(d2), np.nan, out)  # an undefined MMD is not "unobservable"
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True, eq=False)  # == and hash by identity: fields hold arrays
class CompoundEyeSamples:
    """One step's common random numbers for the compound-eye sampler (standard normals).

    ``position_noise`` / ``position_noise_next``: (m, 2), scaled by the process-noise std to
    give eps_i, eps+_i; ``bearing_noise`` / ``bearing_noise_next``: (m,), scaled by the
    bearing-noise std to give v_i, v+_i. Drawn once per decision step and reused for every
    candidate and every algorithm, so that the step problem is deterministic.
    """

    position_noise: np.ndarray
    position_noise_next: np.ndarray
    bearing_noise: np.ndarray
    bearing_noise_next: np.ndarray

    def __post_init__(self) -> None:
        # read-only float copies, checked once: the evaluators cache values computed from
        # them, so an edit in place would make cached and fresh values disagree
        m = None
        for name, ndim in (
            ("position_noise", 2),
            ("position_noise_next", 2),
            ("bearing_noise", 1),
            ("bearing_noise_next", 1),
        ):
            try:
                a = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                a = None
            shape = "(m, 2)" if ndim == 2 else "(m,)"
            if a is None or a.ndim != ndim or (ndim == 2 and a.shape[1] != 2):
                got = "not numbers" if a is None else f"shape {a.shape}"
                raise ValueError(f"{name}: expected finite numbers of shape {shape}, got {got}")
            if m is None:
                m = a.shape[0]
            if a.shape[0] != m or m < 1:
                raise ValueError(
                    f"{name}: expected {m or 'at least 1'} rows (m samples, as "
                    f"position_noise), got shape {a.shape}"
                )
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: expected finite numbers of shape {shape}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    def __setstate__(self, state: dict) -> None:
        # pickle and deepcopy give writeable arrays: read-only again, as built
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    @classmethod
    def draw(cls, rng: np.random.Generator, m: int) -> CompoundEyeSamples:
        """Draw the standard-normal numbers for m samples per point from ``rng``."""
        if not (isinstance(m, int | np.integer) and m >= 2):
            raise ValueError(f"m: must be an integer >= 2, got {m!r}")
        check_generator("rng", rng)
        return cls(
            position_noise=rng.standard_normal((m, 2)),
            position_noise_next=rng.standard_normal((m, 2)),
            bearing_noise=rng.standard_normal(m),
            bearing_noise_next=rng.standard_normal(m),
        )

    @property
    def m(self) -> int:
        """Samples per point."""
        return self.bearing_noise.shape[0]


def bearing_samples(
    points: ArrayLike,
    target: ArrayLike,
    reference_bearing: float,
    position_noise: np.ndarray,
    bearing_noise: np.ndarray,
    process_std: ArrayLike,
    bearing_std: float,
    expansion: float,
) -> np.ndarray:
    """lambda * wrap(atan2(x_T - eta_i) - alpha + v_i), eta_i = q + eps_i, for points q (..., 2).

    Returns (..., m) samples in expanded radians. Taking the bearing relative to
    ``reference_bearing`` alpha keeps the wrap at ±pi from splitting a cloud [I-5].
    """
    q = np.asarray(points, dtype=float)
    eta = q[..., None, :] + position_noise * np.asarray(process_std, dtype=float)
    t = np.asarray(target, dtype=float)
    ang = np.arctan2(t[1] - eta[..., 1], t[0] - eta[..., 0])
    # (..., m) with m >= 2: wrap gives an array, never its 0-d float
    return expansion * cast(np.ndarray, wrap(ang - reference_bearing + bearing_noise * bearing_std))


def _mod_two_pi(a: np.ndarray, in_range: bool) -> None:
    """a <- np.mod(a, 2 pi) in place, the same values; cheap when all of a is in [-2 pi, 4 pi).

    np.mod(a, b) = fmod(a, b), plus b where the signs differ, and +0 for a zero remainder.
    On [-b, 2b) that is a + b for a < 0, a - b (exact, Sterbenz) for a >= b and a itself
    otherwise; both masks come from the original a, as np.mod sees it (a + b may round to
    b). The one difference, -0.0 kept where np.mod gives +0.0, vanishes in the - pi that
    follows. np.mod itself is several times slower than these four passes. Like np.mod, it
    gives b (not 0) for a in (-2e-16, 0); `uavobs.sensing.wrap` maps that edge to -pi, these
    clouds to +pi (a set of measure zero, kept to save a fifth pass in the hot loop).
    """
    if not in_range:
        np.mod(a, _TWO_PI, out=a)
        return
    lo = a < 0.0
    hi = a >= _TWO_PI
    np.add(a, _TWO_PI, out=a, where=lo)
    np.subtract(a, _TWO_PI, out=a, where=hi)


def _series_order_table(tol: float, p_max: int) -> np.ndarray:
    """R_max[p]: largest half-span R for which p Taylor terms meet ``tol`` (see _series)."""
    p = np.arange(1, p_max + 1)
    lgam = np.array([math.lgamma(k + 1.0) for k in p])
    # remainder <= R^(2p)/p! / (1 - R²/(p+1)) <= 2 R^(2p)/p! when R² <= (p+1)/2
    r = np.exp((np.log(tol / 2.0) + lgam) / (2.0 * p))
    return np.minimum(r, np.sqrt((p + 1) / 2.0))


@functools.lru_cache(maxsize=16)
def _order_table_cached(tol: float, p_max: int) -> np.ndarray:
    # more terms never hurt: a half-span p' terms handle is handled by p > p' terms too,
    # so the table is made non-decreasing (it already is for tol < 2)
    table = np.maximum.accumulate(_series_order_table(tol, p_max))
    table.flags.writeable = False
    return table


@functools.lru_cache(maxsize=256)
def _moment_scale(m: int, p: int) -> np.ndarray:
    """1 / (m sqrt(k!)) for k < p, by `MMDObservability._moments`' cumulative product
    (read-only, built once per (m, p))."""
    scale = np.empty(p)
    scale[0] = 1.0 / m
    scale[1:] = 1.0 / np.sqrt(np.arange(1, p))
    np.cumprod(scale, out=scale)
    scale.flags.writeable = False
    return scale


def _order_table(tol: float, p_max: int) -> np.ndarray:
    """The non-decreasing R_max table of (tol, p_max), built once per pair (read-only)."""
    return _order_table_cached(float(tol), int(p_max))


def series_radius(tol: float = SERIES_TOL, p_max: int = SERIES_P_MAX) -> float:
    """Largest scaled half-span max |v| the series handles with ``p_max`` terms at ``tol``."""
    return float(_order_table(tol, p_max)[-1])


class MMDObservability:
    """J-hat between the compound-eye cloud at ``origin`` and those at candidate points.

    Holds one step's reference cloud x (from ``origin``) and its constant term mean k(x, x),
    computed once. ``mmd_squared(points)`` / ``j_hat(points)`` evaluate a batch of candidate
    next positions (n, 2) at once.

    ``method="series"`` (default) evaluates the cross term and mean k(y, y) through the
    factorisation k(s, t) = e^{-u²/2} e^{-v²/2} e^{uv} (u, v centred and scaled by beta) and a
    Taylor series of e^{uv} truncated with a rigorous remainder bound below ``tol``: each
    candidate costs m exponentials and O(m p) multiply-adds instead of 2 m² exponentials.
    With the moments A_n of x and B_n of y, MMD_b² = sum_n (A_n - B_n)², which is computed
    as such: its truncation error is below 4 ``tol`` (absolute; the default 1e-17 is
    2e-10 of MMD_b² at the J-hat cap) and, unlike kxx + kyy - 2 kxy, it cancels no O(1)
    terms, so it keeps ~1e-16 / MMD_b relative precision where the clouds nearly coincide.
    Candidates whose cloud is too wide for ``p_max`` terms fall back to the exact kernel
    sums. ``method="direct"`` always uses the exact kernel sums (float64: absolute
    rounding ~1e-16, i.e. ~1e-16 / MMD_b² relative).

    Either way a candidate's value is a function of that candidate alone — its own series
    order, sums taken row by row — so it has the same bits in any batch: a point evaluated
    again in a later generation ties exactly with itself, as with exact sums (a batch-wide
    order would move it by ~1e-16 and could flip a tie in the optimizer).
    """

    def __init__(
        self,
        origin: ArrayLike,
        target: ArrayLike,
        samples: CompoundEyeSamples,
        process_std: ArrayLike,
        bearing_std: float,
        expansion: float = 8.0,
        beta: float = 1.0,
        kappa: float | None = None,
        error_rate: float = 0.05,
        kernel_bound: float = 1.0,
        method: str = "series",
        tol: float = SERIES_TOL,
        p_max: int = SERIES_P_MAX,
        cap: float = J_CAP,
    ) -> None:
        if method not in ("series", "direct"):
            raise ValueError(f"method: must be 'series' or 'direct', got {method!r}")
        _check_beta(beta)
        ps = np.asarray(process_std, dtype=float)
        if ps.size not in (1, 2) or not np.all(np.isfinite(ps) & (ps >= 0.0)):
            raise ValueError(
                f"process_std: must be one or two finite numbers >= 0 m, got {process_std!r}"
            )
        check_real("bearing_std", bearing_std, 0.0, math.pi, low_open=True)
        check_real("expansion", expansion, 0.0, 1e6, low_open=True)
        check_real("tol", tol, 0.0, low_open=True)
        check_int("p_max", p_max, 1)
        check_real("cap", cap, 0.0, low_open=True)
        # any array of 2 numbers, as before (a (1, 2) or (2, 1) position included)
        self.origin = check_array("origin", origin, (2,), "a finite (x, y) position [m]", True)
        self.target = check_array("target", target, (2,), "a finite (x, y) position [m]", True)
        self.samples = samples
        self.process_std = np.broadcast_to(np.asarray(process_std, dtype=float), (2,)).copy()
        self.bearing_std = float(bearing_std)
        self.expansion = float(expansion)
        self.beta = float(beta)
        # a given kappa is checked as kappa_threshold's result would be: NaN or inf gave the
        # cap at every point, 0 gave J-hat = 0 (observable) everywhere
        self.kappa = (
            kappa_threshold(samples.m, error_rate, kernel_bound)
            if kappa is None
            else check_real("kappa", kappa, 0.0, low_open=True)
        )
        self.method = method
        self.tol = float(tol)
        self.cap = float(cap)
        self.reference_bearing = float(bearing(self.origin, self.target))
        self.x = bearing_samples(
            self.origin,
            self.target,
            self.reference_bearing,
            samples.position_noise,
            samples.bearing_noise,
            self.process_std,
            self.bearing_std,
            self.expansion,
        )
        self._kxx: float | None = None  # mean k(x, x): only the exact kernel sums need it
        # series set-up: centre at the mid-range of x so R_x is as small as it can be
        self._centre = 0.5 * (self.x.min() + self.x.max())
        u = (self.x - self._centre) / self.beta
        self._rx = float(np.abs(u).max())
        self._rmax = _order_table(self.tol, p_max)
        self._p_max = p_max
        self._A = self._moments(u[None, :], p_max)[0]  # (p_max,)
        # the candidate clouds' constant parts, split by coordinate so that every
        # (n, m) intermediate is contiguous (same values as in bearing_samples)
        eps = samples.position_noise_next * self.process_std
        self._eps_next = (np.ascontiguousarray(eps[:, 0]), np.ascontiguousarray(eps[:, 1]))
        self._ups_next = samples.bearing_noise_next * self.bearing_std
        # atan2 - alpha + v + pi lies in [-pi - |v|, 3 pi + |v|]: inside [-2 pi, 4 pi) when
        # |v| < pi, where the cheap form of np.mod applies
        self._wrap_in_range = bool(np.abs(self._ups_next).max() < 0.5 * np.pi)

    def __repr__(self) -> str:
        return settings_repr(self, skip=("samples",))

    @property
    def kxx(self) -> float:
        """mean_ij k(x_i, x_j) of the reference cloud (exact kernel sums, computed once)."""
        if self._kxx is None:
            self._kxx = float(_self_mean_kernel(self.x[None, :], self.beta)[0])
        return self._kxx

    @staticmethod
    def _moments(v: np.ndarray, p: int, scaled: bool = False) -> np.ndarray:
        """M[:, n] = mean_j v_j^n e^{-v_j²/2} / sqrt(n!) for n < p; v of shape (n, m).

        ``scaled`` (or p > _UNSCALED_MAX_ORDER): by the scaled recursion, whose last bits
        differ from the unscaled products'; `mmd_squared` chooses it by the evaluator's
        p_max, never by a batch's largest order, so that a candidate's bits do not depend
        on the other candidates of its batch.
        """
        n, m = v.shape
        if scaled or p > _UNSCALED_MAX_ORDER:
            return MMDObservability._moments_scaled(v, p)
        # T_k = e^{-v²/2} v^k unscaled (|v| <= R_max[p_max] <= sqrt((p_max + 1) / 2), so
        # |v|^k < 1e270 for k < 200: no overflow), each row summed on its own
        # (np.add.reduce along the row: the same operations whatever the other rows are),
        # then scaled by 1 / (m sqrt(k!)).
        scale = _moment_scale(m, p)
        if n == 1:
            # one cloud (the reference x): every power in one cumulative product, the
            # same multiplications in the same order as the loop below
            W = np.empty((p, m))
            np.multiply(v[0], v[0], out=W[0])
            W[0] *= -0.5
            np.exp(W[0], out=W[0])
            W[1:] = v[0]
            np.cumprod(W, axis=0, out=W)
            return (np.add.reduce(W, axis=1) * scale)[None, :]
        T = np.multiply(v, v)
        T *= -0.5
        np.exp(T, out=T)
        MT = np.empty((p, n))
        np.add.reduce(T, axis=1, out=MT[0])
        for k in range(1, p):
            T *= v
            np.add.reduce(T, axis=1, out=MT[k])
        MT *= scale[:, None]
        return MT.T

    @staticmethod
    def _moments_scaled(v: np.ndarray, p: int) -> np.ndarray:
        """`_moments` by the recursion T <- T v / sqrt(k), for orders too high to go unscaled."""
        n, m = v.shape
        T = np.exp(-0.5 * v * v)
        MT = np.empty((p, n))
        np.add.reduce(T, axis=1, out=MT[0])
        inv_sqrt = 1.0 / np.sqrt(np.arange(1, p))
        for k in range(1, p):
            T *= v
            T *= inv_sqrt[k - 1]
            np.add.reduce(T, axis=1, out=MT[k])
        MT /= m
        return MT.T

    def candidate_samples(self, points: ArrayLike) -> np.ndarray:
        """The expanded bearing clouds y (n, m) at candidate next positions (n, 2).

        The same operations as ``bearing_samples`` (so the same values), done in place on
        one contiguous (n, m) array.
        """
        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 2:
            s = self.samples
            return bearing_samples(
                P,
                self.target,
                self.reference_bearing,
                s.position_noise_next,
                s.bearing_noise_next,
                self.process_std,
                self.bearing_std,
                self.expansion,
            )
        e0, e1 = self._eps_next
        dx = P[:, 0:1] + e0
        np.subtract(self.target[0], dx, out=dx)
        dy = P[:, 1:2] + e1
        np.subtract(self.target[1], dy, out=dy)
        ang = np.arctan2(dy, dx, out=dx)
        ang -= self.reference_bearing
        ang += self._ups_next
        # wrap() to [-pi, pi), then the expansion lambda
        ang += np.pi
        _mod_two_pi(ang, self._wrap_in_range)
        ang -= np.pi
        ang *= self.expansion
        return ang

    def mmd_squared(self, points: ArrayLike) -> np.ndarray:
        """MMD_b² between the origin cloud and the cloud at each candidate point (n, 2) -> (n,).

        Each candidate's value depends on that candidate alone, not on the others in the
        batch (its own series order, row-wise sums): the same point gives the same value
        bit for bit in any batch, so duplicates tie exactly, as with exact sums. Which is
        also why a large batch is evaluated in blocks of at most _CANDIDATE_CHUNK cloud
        samples (n m), with the same values: memory stays bounded as in the exact sums.
        """
        P = np.atleast_2d(np.asarray(points, dtype=float))
        rows = max(1, _CANDIDATE_CHUNK // self.samples.m)
        if P.ndim == 2 and P.shape[0] > rows:
            # whole batches held several (n, m) arrays at once: pop_size and mmd_samples,
            # both allowed up to 1e5, asked for 3 x 80 GB
            out = np.empty(P.shape[0])
            for s in range(0, P.shape[0], rows):
                out[s : s + rows] = self._mmd_squared_block(P[s : s + rows])
            return out
        return self._mmd_squared_block(P)

    def _mmd_squared_block(self, P: np.ndarray) -> np.ndarray:
        """`mmd_squared` of one block of candidate points P (n, 2)."""
        y = self.candidate_samples(P)
        n = y.shape[0]
        out = np.empty(n)
        if self.method == "direct":
            series = np.zeros(n, dtype=bool)
            n_series = 0
        else:
            v = y - self._centre
            v /= self.beta
            R = np.abs(v).max(axis=1)
            np.maximum(R, self._rx, out=R)
            # each candidate's own order: the smallest p with R <= R_max[p]; beyond the
            # table, exact sums
            series = self._rmax[-1] >= R
            n_series = int(np.count_nonzero(series))
            if n_series:
                if n_series < n:
                    v, R = v[series], R[series]
                # R_max[p] grows with p, so the first p with R <= R_max[p] is a bisection
                p_own = np.searchsorted(self._rmax, R, side="left") + 1
                p = int(p_own.max())
                # D (n, p_max): A_n - B_n up to the candidate's own order, zeros beyond, so
                # that the sums over the order have the same length and terms for every
                # candidate in every batch (the columns from p on are zero for all)
                D = np.zeros((len(v), self._p_max))
                Dp = D[:, :p]
                # MMD_b² = sum_n (A_n - B_n)² (the feature map of the truncated series):
                # no O(1) kernel means cancel, so the value keeps its relative precision
                # down to the J-hat cap, where kxx + kyy - 2 kxy loses ~eps / MMD_b²
                # the scaled recursion whenever p_max allows orders beyond the unscaled
                # range (as for the reference moments A): chosen by the batch's largest
                # order, a candidate's bits changed with the other candidates of its batch
                scaled = self._p_max > _UNSCALED_MAX_ORDER
                np.subtract(self._A[:p], self._moments(v, p, scaled), out=Dp)
                # the moments beyond each candidate's own order (n x p, built per call: a
                # cached p_max x p_max table would grow with p_max, which has no bound)
                Dp[np.arange(p)[None, :] >= p_own[:, None]] = 0.0
                np.multiply(Dp, Dp, out=Dp)
                if n_series == n:
                    out = np.add.reduce(D, axis=1)
                else:
                    out[series] = np.add.reduce(D, axis=1)
        direct = ~series
        if n_series < n:
            yd = y[direct]
            out[direct] = (
                self.kxx
                + _self_mean_kernel(yd, self.beta)
                - 2.0 * _mean_kernel(self.x, yd, self.beta)
            )
        return np.maximum(out, 0.0)

    def mmd(self, points: ArrayLike) -> np.ndarray:
        """MMD_b (not squared) for candidate points (n, 2)."""
        return np.sqrt(self.mmd_squared(points))

    def j_hat(self, points: ArrayLike) -> np.ndarray:
        """J-hat = (kappa / MMD_b)² for candidate points (n, 2), capped at ``cap``."""
        # mmd_squared is (n,): j_hat gives an array, never its 0-d float
        return cast(np.ndarray, _j_hat(self.mmd_squared(points), self.kappa, self.cap))


@dataclass(frozen=True, eq=False)  # == and hash by identity: fields hold arrays
class ObservabilityMap:
    """J-hat on a grid: ``J[i, j]`` is the value for the point (xs[j], ys[i])."""

    xs: np.ndarray
    ys: np.ndarray
    J: np.ndarray
    start: tuple[float, float]
    target: tuple[float, float]
    process_std: float
    bearing_std: float

    @property
    def unobservable(self) -> np.ndarray:
        """Boolean mask of the distributionally unobservable cells (J-hat >= 1)."""
        return self.J >= 1.0


def observability_map(
    start: tuple[float, float] = (20.0, 20.0),
    target: tuple[float, float] = (60.0, 60.0),
    extent: tuple[float, float, float, float] = (0.0, 90.0, 0.0, 90.0),
    resolution: float = 1.0,
    process_std: float = 3.0,
    bearing_std: float = math.radians(0.5),
    m: int = 100,
    expansion: float = 8.0,
    beta: float = 1.0,
    error_rate: float = 0.05,
    kernel_bound: float = 1.0,
    rng: np.random.Generator | None = None,
    chunk: int = 512,
    progress: Callable[[int, int], None] | None = None,
) -> ObservabilityMap:
    """J-hat between ``start`` and every grid point q (p+ := q), true target in place of x-hat.

    The Fig. 9/10 map: a 90 m x 90 m grid at 1 m by default. One set of compound-eye numbers
    (drawn from ``rng``, default seed 0) is shared by every cell, so the map is smooth in q.
    ``progress(done, total)`` is called after each chunk of cells.
    """
    x0, x1, y0, y1 = check_array("extent", extent, (4,), "(x0, x1, y0, y1) in m, finite")
    resolution = check_real("resolution", resolution, 0.0, low_open=True)
    # a chunk <= 0 made range() step backwards (J left as np.empty's garbage) or raise
    # numpy's unnamed "arg 3 must not be zero"
    chunk = check_int("chunk", chunk, 1)
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"extent: need x0 < x1 and y0 < y1, got {extent!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    # cells x0 + i * resolution up to x1 (inclusive within rounding), never beyond the extent
    xs = x0 + resolution * np.arange(math.floor((x1 - x0) / resolution + 1e-9) + 1)
    ys = y0 + resolution * np.arange(math.floor((y1 - y0) / resolution + 1e-9) + 1)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    obs = MMDObservability(
        start,
        target,
        CompoundEyeSamples.draw(rng, m),
        process_std=(process_std, process_std),
        bearing_std=bearing_std,
        expansion=expansion,
        beta=beta,
        error_rate=error_rate,
        kernel_bound=kernel_bound,
    )
    J = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        J[s : s + chunk] = obs.j_hat(pts[s : s + chunk])
        if progress is not None:
            progress(min(s + chunk, len(pts)), len(pts))
    return ObservabilityMap(
        xs=xs,
        ys=ys,
        J=J.reshape(gx.shape),
        start=cast(tuple[float, float], tuple(start)),
        target=cast(tuple[float, float], tuple(target)),
        process_std=float(process_std),
        bearing_std=float(bearing_std),
    )
