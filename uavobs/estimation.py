"""EKF on x = [x_T1, x_T2, b]: stationary target, constant bearing bias (section 5.2).

Joseph-form covariance update, wrapped innovation, NEES / NIS consistency helpers; an
unscented variant (`BiasUKF`) with the same interface.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from uavobs._checks import check_real
from uavobs.sensing import wrap

__all__ = [
    "BiasEKF",
    "BiasUKF",
    "FilterDivergence",
    "measurement_function",
    "measurement_jacobian",
    "nees",
    "nis",
    "chi2_band",
    "RHO2_MIN",
    "is_spd",
]

RHO2_MIN = 1e-6
"""Floor on the squared range [m²] in the Jacobian, so a UAV on the estimate gives finite H."""


def measurement_function(x: np.ndarray, position: ArrayLike) -> np.ndarray | float:
    """h(x; p) = atan2(x2 - p2, x1 - p1) + x3 [rad] (not wrapped). Broadcasts over positions."""
    p = np.asarray(position, dtype=float)
    out = np.arctan2(x[1] - p[..., 1], x[0] - p[..., 0]) + x[2]
    return float(out) if np.ndim(out) == 0 else out


def measurement_jacobian(x: np.ndarray, position: ArrayLike) -> np.ndarray:
    """H = [-(x2 - p2)/rho², (x1 - p1)/rho², 1]; shape (..., 3) for positions (..., 2)."""
    p = np.asarray(position, dtype=float)
    dx = x[0] - p[..., 0]
    dy = x[1] - p[..., 1]
    rho2 = np.maximum(dx * dx + dy * dy, RHO2_MIN)
    return np.stack([-dy / rho2, dx / rho2, np.ones_like(rho2)], axis=-1)


def nees(error: ArrayLike, P: np.ndarray) -> np.ndarray | float:
    """Normalised estimation error squared e^T P^-1 e; broadcasts over leading axes (a
    float, numpy's float64, for one error vector and one P).

    A P that is singular in double precision (an exact zero pivot in the LU solve) while
    its Cholesky factorisation succeeds, as the filter's own check allows, gets
    ||L^-1 e||² from that factor; a P with no Cholesky factor either gets inf.
    """
    e = np.asarray(error, dtype=float)
    try:
        sol = np.linalg.solve(P, e[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return _nees_by_cholesky(e, np.asarray(P, dtype=float))
    return np.einsum("...i,...i->...", e, sol)


def _nees_by_cholesky(e: np.ndarray, P: np.ndarray) -> np.ndarray | float:
    from scipy.linalg import solve_triangular

    shape = np.broadcast_shapes(e.shape[:-1], P.shape[:-2])
    e_b = np.broadcast_to(e, (*shape, e.shape[-1])).reshape(-1, e.shape[-1])
    P_b = np.broadcast_to(P, (*shape, *P.shape[-2:])).reshape(-1, *P.shape[-2:])
    out = np.empty(len(e_b))
    for i, (ei, Pi) in enumerate(zip(e_b, P_b, strict=True)):
        try:
            v = solve_triangular(np.linalg.cholesky(Pi), ei, lower=True)
            out[i] = float(v @ v)
        except np.linalg.LinAlgError:
            out[i] = np.inf
    return out[0] if shape == () else out.reshape(shape)


def nis(innovation: ArrayLike, S: ArrayLike) -> np.ndarray | float:
    """Normalised innovation squared y² / S for the scalar bearing innovation (a float,
    numpy's float64, for scalar arguments); S > 0, else a ValueError."""
    S = np.asarray(S, dtype=float)
    if not np.all(S > 0):  # S <= 0 gave a negative NIS or NaN, silently
        raise ValueError(f"S: must be a positive innovation variance [rad²], got {S}")
    return np.asarray(innovation, dtype=float) ** 2 / S


def chi2_band(dof: int, n_runs: int = 1, prob: float = 0.95) -> tuple[float, float]:
    """Two-sided ``prob`` band of the mean of ``n_runs`` chi²(dof) variables."""
    from scipy.stats import chi2

    # a real number (a string or None gave a bare TypeError from <, an array numpy's
    # "truth value of an array" error)
    if isinstance(prob, bool | np.bool_) or not isinstance(
        prob[()] if isinstance(prob, np.ndarray) and prob.ndim == 0 else prob, numbers.Real
    ):
        raise TypeError(f"prob: must be a number in (0, 1), got {prob!r}")
    if isinstance(dof, bool) or not isinstance(dof, int | np.integer) or dof < 1:
        raise ValueError(f"dof: must be an integer >= 1, got {dof!r}")
    if isinstance(n_runs, bool) or not isinstance(n_runs, int | np.integer) or n_runs < 1:
        raise ValueError(f"n_runs: must be an integer >= 1, got {n_runs!r}")
    if not 0.0 < prob < 1.0:
        raise ValueError(f"prob: must be in (0, 1), got {prob!r}")

    # Python ints: numpy's int32/int64 product overflowed to a negative dof (a NaN band)
    dof, n_runs = int(dof), int(n_runs)
    lo = chi2.ppf((1 - prob) / 2, dof * n_runs) / n_runs
    hi = chi2.ppf(1 - (1 - prob) / 2, dof * n_runs) / n_runs
    return float(lo), float(hi)


def is_spd(M: np.ndarray, semi: bool = False) -> bool:
    """True when M is symmetric (to 1e-9 relative) and positive (semi)definite."""
    scale = max(float(np.max(np.abs(M))), np.finfo(float).tiny)
    if not np.allclose(M, M.T, rtol=0.0, atol=1e-9 * scale):
        return False
    if semi:
        return bool(np.linalg.eigvalsh(0.5 * (M + M.T)).min() >= -1e-12 * scale)
    try:
        np.linalg.cholesky(0.5 * (M + M.T))
    except np.linalg.LinAlgError:
        return False
    return True


class FilterDivergence(ArithmeticError):
    """The filter's covariance left the positive definite matrices: a numerical failure of
    the run (e.g. a bearing noise variance far too small for the prior's scale in double
    precision), not a bad argument."""


def _check_updated(name: str, P: np.ndarray, R: float) -> None:
    """Raise `FilterDivergence` unless the updated P is finite and positive definite."""
    if np.all(np.isfinite(P)):
        try:
            np.linalg.cholesky(P)
            return
        except np.linalg.LinAlgError:
            pass
        eig = "eigenvalues " + np.array2string(np.linalg.eigvalsh(P), precision=3)
    else:
        eig = "not finite"
    raise FilterDivergence(
        f"{name}: the covariance P is no longer numerically positive definite after an "
        f"update (its Cholesky factorisation fails; {eig}); the bearing noise variance "
        f"R = {R:.3g} rad² is too small "
        f"for P's scale ({float(np.max(np.abs(np.diag(P)))):.3g}) in double precision: "
        "raise bearing_noise_std or shrink estimate_cov_start"
    )


def _check_measurement(name: str, z: float, position: ArrayLike) -> tuple[float, np.ndarray]:
    """Return (z, position) as a float and a (2,) array, or raise naming the bad field."""
    if np.ndim(z) != 0:
        raise ValueError(f"{name}.update: z must be one bearing [rad], got shape {np.shape(z)}")
    # a real number (check_real's rule): a string ("0.1", b"1") or a bool was taken by
    # float(), None and complex numbers raised float()'s own TypeError naming nothing
    try:
        z = check_real("z", z)
    except TypeError:
        raise TypeError(
            f"{name}.update: z must be a finite bearing [rad] (a number), got {z!r}"
        ) from None
    except ValueError:
        raise ValueError(
            f"{name}.update: z must be a finite bearing [rad], got {float(z)}"
        ) from None
    try:
        p = np.asarray(position)
    except (TypeError, ValueError):  # ragged
        p = np.full(1, np.nan)
    if p.dtype.kind not in "iuf":  # strings, bools, complex numbers, None, objects
        raise TypeError(
            f"{name}.update: position must be a finite (x, y) pair [m] of numbers, got {position!r}"
        )
    p = p.astype(float, copy=False)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(
            f"{name}.update: position must be a finite (x, y) pair [m], got {np.array2string(p)}"
        )
    return z, p


@dataclass(eq=False)  # == is identity: fields hold arrays (== raised)
class BiasEKF:
    """Extended Kalman filter for target position and constant bearing bias.

    State x = [x_T1 m, x_T2 m, b rad], covariance P, identity transition, optional state
    process noise ``Qx`` (3x3, default 0), bearing noise variance ``R`` [rad²].
    The innovation is wrapped to [-pi, pi); P is updated in Joseph form and symmetrised.
    An update that would leave P not positive definite (or not finite) raises
    `FilterDivergence` and leaves x and P as they were before the update.
    """

    x: np.ndarray
    P: np.ndarray
    R: float
    Qx: np.ndarray | None = None

    def __post_init__(self) -> None:
        name = type(self).__name__
        try:
            x, P = np.array(self.x, dtype=float), np.array(self.P, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name}: x must be 3 numbers [x_T1 m, x_T2 m, b rad] and P a 3x3 covariance "
                f"of numbers, got x={self.x!r}, P={self.P!r}"
            ) from None
        if x.size != 3:
            raise ValueError(
                f"{name}: x must be the 3 numbers [x_T1 m, x_T2 m, b rad], got shape {x.shape}"
            )
        if P.size != 9:
            raise ValueError(f"{name}: P must be a 3x3 covariance, got shape {P.shape}")
        self.x, self.P = x.reshape(3), P.reshape(3, 3)
        if not np.all(np.isfinite(self.x)) or not np.all(np.isfinite(self.P)):
            raise ValueError(f"{name}: x and P must be finite")
        if not is_spd(self.P):
            raise ValueError(f"{name}: P must be symmetric positive definite (3x3)")
        # a real number (Python, numpy, or a 0-d array of one); not a bool or a string
        if (
            isinstance(self.R, bool | np.bool_ | str | bytes)
            or np.ndim(self.R) != 0
            or not np.issubdtype(np.asarray(self.R).dtype, np.number)
            or np.iscomplexobj(self.R)
        ):
            raise TypeError(f"{name}: R must be a positive variance [rad²], got {self.R!r}")
        if not (np.isfinite(self.R) and self.R > 0):
            raise ValueError(f"{name}: R must be a positive variance [rad²], got {self.R}")
        try:
            self.Qx = np.zeros((3, 3)) if self.Qx is None else np.array(self.Qx, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name}: Qx must be a 3x3 matrix of numbers, got {self.Qx!r}"
            ) from None
        if self.Qx.shape != (3, 3) or not np.all(np.isfinite(self.Qx)):
            raise ValueError(f"{name}: Qx must be a finite 3x3 matrix, got shape {self.Qx.shape}")
        if not is_spd(self.Qx, semi=True):
            raise ValueError(f"{name}: Qx must be symmetric positive semidefinite")
        self.last_innovation = 0.0
        self.last_S = float("nan")

    def predict(self) -> None:
        """Identity transition: x stays, P grows by Qx."""
        self.P = self.P + self.Qx

    def update(self, z: float, position: ArrayLike) -> tuple[float, float]:
        """Fuse a bearing ``z`` [rad] taken at ``position`` [m]; returns (innovation, S)."""
        z, position = _check_measurement(type(self).__name__, z, position)
        H = measurement_jacobian(self.x, position)
        y = wrap(z - measurement_function(self.x, position))
        PHt = self.P @ H
        S = float(H @ PHt + self.R)
        K = PHt / S
        x_new = self.x + K * y
        IKH = np.eye(3) - np.outer(K, H)
        P = IKH @ self.P @ IKH.T + self.R * np.outer(K, K)
        P = 0.5 * (P + P.T)
        _check_updated(type(self).__name__, P, self.R)
        self.x, self.P = x_new, P
        self.last_innovation, self.last_S = float(y), S
        return float(y), S

    def step(self, z: float, position: ArrayLike) -> tuple[float, float]:
        """predict() then update(z, position)."""
        self.predict()
        return self.update(z, position)


@dataclass(eq=False)
class BiasUKF(BiasEKF):
    """Unscented Kalman filter for the same state, model and interface as `BiasEKF`.

    Not in the paper (whose estimator is the EKF). The update propagates 2n + 1 sigma
    points x, x ± column i of sqrt((n + kappa) P) (lower Cholesky factor; n = 3) through
    h, with weights kappa / (n + kappa) and 1 / (2 (n + kappa)) (Julier & Uhlmann's
    symmetric set; ``kappa`` = 3 - n = 0, the default, drops the centre point). Bearing
    residuals are wrapped about h(x) before averaging, so the set may straddle ±pi; the
    innovation is wrapped to [-pi, pi). P_new = P - K Pzz K^T, symmetrised. An update that
    would leave P not positive definite raises `FilterDivergence`, as in `BiasEKF`, and so
    does one whose sigma points give a negative bearing variance (possible only with kappa <
    0, whose centre weight is negative: Pzz would fall below R, even below 0, and P grow); a
    P that is not positive definite when an update starts (possible only by assigning ``P``)
    has no sigma points and is a ValueError.

    Measured (``benchmarks/results/reliability_variants.md``, 1,000 closed-loop runs): the
    mean NEES is inside its 95 % band in 90.7 % of the steps after burn-in from the paper's
    initial estimate (EKF 85.7 %) and in 89.3 % from initial estimates drawn from N(x, P0)
    (EKF 83.9 %): better, but like the EKF overconfident in the early transient.
    """

    kappa: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        # a real number (a string, None or an array gave numpy's errors, True passed as 1)
        try:
            self.kappa = check_real("kappa", self.kappa, -3.0, low_open=True)
        except (TypeError, ValueError) as exc:
            raise type(exc)(
                f"BiasUKF: kappa must be > -3 (n + kappa > 0), got {self.kappa!r}"
            ) from None

    def update(self, z: float, position: ArrayLike) -> tuple[float, float]:
        """Fuse a bearing ``z`` [rad] taken at ``position`` [m]; returns (innovation, Pzz)."""
        z, position = _check_measurement(type(self).__name__, z, position)
        x, P = self.x, self.P
        n = len(x)
        try:
            L = np.linalg.cholesky((n + self.kappa) * P)
        except np.linalg.LinAlgError:
            # (n + kappa) P rounds differently from P: with P near singular in double
            # precision (cond ~1e17) its factor can fail where P's own, the constructor's and
            # the last update's check, succeeds; sqrt(n + kappa) L_P is the same factor
            try:
                L = np.sqrt(n + self.kappa) * np.linalg.cholesky(P)
            except np.linalg.LinAlgError:
                raise ValueError("BiasUKF: the covariance P is not positive definite") from None
        chi = np.concatenate([x[None, :], x + L.T, x - L.T])  # (2n + 1, n)
        w = np.full(2 * n + 1, 0.5 / (n + self.kappa))
        w[0] = self.kappa / (n + self.kappa)
        h0 = measurement_function(x, position)
        # (2n + 1,) sigma points: an array, never wrap's 0-d float
        dz = cast(np.ndarray, wrap(measurement_function(chi.T, position) - h0))
        dz_mean = float(w @ dz)
        dz = dz - dz_mean
        var_h = w @ (dz * dz)
        if var_h < 0.0:
            # only with kappa < 0 (a negative centre weight): a negative variance would give
            # Pzz < R, even < 0, and an update that grows P; refuse it, leaving x and P as they were
            raise FilterDivergence(
                f"BiasUKF: the sigma points' bearing variance is negative ({float(var_h):.3g} "
                f"rad²; kappa = {self.kappa} gives the centre point the weight "
                f"{w[0]:.3g}): the update is not defined; use kappa >= 0"
            )
        Pzz = float(var_h + self.R)
        Pxz = w @ ((chi - x) * dz[:, None])
        K = Pxz / Pzz
        y = float(wrap(z - (h0 + dz_mean)))
        P_new = P - Pzz * np.outer(K, K)
        P_new = 0.5 * (P_new + P_new.T)
        _check_updated(type(self).__name__, P_new, self.R)
        self.x, self.P = x + K * y, P_new
        self.last_innovation, self.last_S = y, Pzz
        return y, Pzz
