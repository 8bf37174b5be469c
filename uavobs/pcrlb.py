"""Posterior Cramér–Rao bound of [x_T1, x_T2, b] along an executed trajectory (issue 5).

The state x = [x_T1 m, x_T2 m, b rad] is static (SPEC 3), so the Fisher information
recursion of Tichavský, Muravchik & Nehorai (1998) reduces to

    J_0 = P0^-1,    J_{k+1} = J_k + H_{k+1}^T R^-1 H_{k+1}

the bound of the simulated system, whatever state process noise the EKF assumes
(``Scenario.state_process_noise`` is the filter's tuning: the truth never moves). With
``Qx=`` given, the recursion of a random-walk state, J_{k+1} = (J_k^-1 + Qx)^-1 +
H^T R^-1 H, the bound of the filter's own model: the EKF's covariance with H at the truth,
not a bound on the simulated runs (a filter with Qx > 0 beats it on the static target). R
is the bearing-noise variance and H_{k+1} the bearing Jacobian
(``uavobs.estimation.measurement_jacobian``) at the position p_{k+1} where the (k+1)-th
bearing was taken, evaluated at the TRUE target and bias. The bound on the estimation
error covariance after k bearings is B_k = J_k^-1, aligned with a ``Run``'s state series
(index 0 is the prior, before any bearing).

Evaluating H at the true state instead of averaging it over the prior is the usual
approximation for bearings-only tracking (Ristic, Arulampalam & Gordon 2004, ch. 6); the
bound is conditional on the executed trajectory, which the closed loop chooses from past
bearings, so it is a reference curve, not a strict bound for every run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from uavobs._checks import check_real
from uavobs.estimation import is_spd, measurement_jacobian
from uavobs.scenario import Scenario

if TYPE_CHECKING:
    from uavobs.simulation import Run  # annotations only: pcrlb sits below simulation

__all__ = [
    "BoundUndefined",
    "information_matrices",
    "pcrlb",
    "pcrlb_localization",
    "pcrlb_bias",
    "rmse_ratio",
]


class BoundUndefined(ArithmeticError):
    """An information matrix of the recursion is singular in double precision (e.g. a
    bearing noise variance R so small that H^T H / R swamps the prior): the bound is not
    computable there, though the run itself may be fine."""


def _inverse(J: np.ndarray, what: str, R: float) -> np.ndarray:
    try:
        return np.linalg.inv(J)
    except np.linalg.LinAlgError:
        raise BoundUndefined(
            f"PCRLB: {what} is singular in double precision (bearing noise variance "
            f"R = {R:.3g} rad² against information entries up to "
            f"{float(np.max(np.abs(J))):.3g}); the bound is not computable for this run"
        ) from None


def _positions_and_scenario(
    run_or_positions, scenario: Scenario | None
) -> tuple[np.ndarray, Scenario]:
    if hasattr(run_or_positions, "arrays") and hasattr(run_or_positions, "scenario"):
        positions = np.asarray(run_or_positions.positions, dtype=float)
        scenario = run_or_positions.scenario if scenario is None else scenario
    else:
        try:
            positions = np.asarray(run_or_positions)
        except (TypeError, ValueError):  # ragged rows
            positions = np.empty(0, dtype=object)
        # numbers: strings, None and complex numbers gave numpy's errors naming nothing
        if positions.dtype.kind not in "iuf":
            raise ValueError(
                "positions: expected a Run or (K + 1, 2) UAV positions [m] as numbers, "
                f"got {_shown(run_or_positions)}"
            )
        positions = positions.astype(float, copy=False)
    if scenario is None:
        raise ValueError("scenario: required when positions are given instead of a Run")
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    if positions.ndim != 2 or positions.shape[1] != 2 or len(positions) < 1:
        raise ValueError(f"positions: expected shape (K + 1, 2), got {positions.shape}")
    if not np.all(np.isfinite(positions)):
        raise ValueError("positions: must be finite")
    return positions, scenario


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def information_matrices(
    run_or_positions: Run | ArrayLike,
    scenario: Scenario | None = None,
    P0: ArrayLike | None = None,
    Qx: ArrayLike | None = None,
    R: float | None = None,
) -> np.ndarray:
    """Fisher information J_k (K + 1, 3, 3) along positions p_0..p_K (a ``Run`` or an array).

    J_0 = P0^-1 and J_{k+1} = (J_k^-1 + Qx)^-1 + H(p_{k+1})^T H(p_{k+1}) / R, with H at the
    scenario's true target and bias (see the module docstring). P0 and R default to the
    scenario's EKF settings, Qx to 0, the true (static) dynamics, not the EKF's
    ``state_process_noise``: a bound on the simulated runs. Units: 1/m², 1/(m rad),
    1/rad². With a Qx given the recursion inverts each J_k: `BoundUndefined` where one is
    singular in double precision.
    """
    positions, sc = _positions_and_scenario(run_or_positions, scenario)
    P0 = sc.P0 if P0 is None else _matrix("P0", P0)
    # the truth is static (SPEC 3); the EKF's state_process_noise is its tuning, not the truth's
    Qx = np.zeros((3, 3)) if Qx is None else _matrix("Qx", Qx)
    if R is not None:
        if isinstance(R, np.ndarray) and R.ndim == 0:
            R = R.item()  # a 0-d array is one number
        try:
            R = check_real("R", R, 0.0, low_open=True)
        except TypeError as exc:
            raise ValueError(f"{exc} (a variance [rad²])") from None
    R = sc.R if R is None else R
    if not is_spd(P0):
        raise ValueError("P0: must be symmetric positive definite (the bound starts at P0^-1)")
    if not is_spd(Qx, semi=True):
        raise ValueError("Qx: must be symmetric positive semidefinite")
    if not R > 0:
        raise ValueError(f"R: must be a positive variance [rad²], got {R}")
    x_true = np.array([*sc.target, sc.bias])
    H = measurement_jacobian(x_true, positions[1:])  # (K, 3): bearings after each move
    with np.errstate(over="ignore"):
        info = np.einsum("ki,kj->kij", H, H) / R
    if not np.all(np.isfinite(info)):
        raise BoundUndefined(
            f"PCRLB: the bearing information H^T H / R overflows (R = {R:.3g} rad²): the "
            "bound is not computable for this run"
        )
    J = np.empty((len(positions), 3, 3))
    J[0] = np.linalg.inv(P0)
    static = not np.any(Qx)
    for k in range(len(positions) - 1):
        if static:
            prior = J[k]
        else:
            prior = _inverse(_inverse(J[k], f"J_{k}", R) + Qx, f"J_{k}^-1 + Qx", R)
        J[k + 1] = prior + info[k]
    return 0.5 * (J + np.transpose(J, (0, 2, 1)))


def _matrix(name: str, value: Any) -> np.ndarray:
    """``value`` as a finite 3x3 float matrix, else a ValueError naming it."""
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a 3x3 matrix of numbers, got {value!r}") from None
    if m.shape != (3, 3):
        raise ValueError(f"{name}: expected a finite 3x3 matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name}: expected a finite 3x3 matrix, got NaN or inf entries")
    return m


def pcrlb(
    run_or_positions: Run | ArrayLike, scenario: Scenario | None = None, **kwargs: Any
) -> np.ndarray:
    """The posterior Cramér–Rao bound B_k = J_k^-1 (K + 1, 3, 3) [m², m rad, rad²].

    ``run_or_positions`` is a ``Run`` (its positions and scenario) or positions (K + 1, 2)
    with ``scenario``; keyword arguments go to ``information_matrices``. `BoundUndefined`
    when a J_k is singular in double precision.
    """
    J = information_matrices(run_or_positions, scenario, **kwargs)
    R = kwargs.get("R")
    if R is None:
        R = _positions_and_scenario(run_or_positions, scenario)[1].R
    B = _inverse(J, "an information matrix J_k", float(R))
    diag = np.diagonal(B, axis1=1, axis2=2)
    bad = ~np.all(np.isfinite(B), axis=(1, 2)) | np.any(diag <= 0.0, axis=1)
    if bad.any():
        # J_k nearly singular: its inverse comes out with rounding-sized, even negative,
        # variances (or overflows)
        k = int(np.flatnonzero(bad)[0])
        raise BoundUndefined(
            f"PCRLB: B_{k} = J_{k}^-1 has a non-positive or non-finite variance "
            f"(diagonal {np.array2string(diag[k], precision=3)}); J_{k} is singular in double "
            f"precision (bearing noise variance R = {float(R):.3g} rad²): the bound is not "
            "computable for this run"
        )
    return B


def pcrlb_localization(
    run: Run | ArrayLike, scenario: Scenario | None = None, **kwargs: Any
) -> np.ndarray:
    """sqrt(B_k[0, 0] + B_k[1, 1]) (K + 1,) [m]: the bound on the localization RMSE."""
    B = pcrlb(run, scenario, **kwargs)
    return np.sqrt(B[:, 0, 0] + B[:, 1, 1])


def pcrlb_bias(run: Run | ArrayLike, scenario: Scenario | None = None, **kwargs: Any) -> np.ndarray:
    """sqrt(B_k[2, 2]) (K + 1,) [rad]: the bound on the bias RMSE."""
    return np.sqrt(pcrlb(run, scenario, **kwargs)[:, 2, 2])


def rmse_ratio(runs: Sequence, component: str = "localization") -> np.ndarray:
    """RMSE over Monte Carlo runs divided by the root mean bound, per state (K + 1,).

    Each run has its own trajectory and so its own bound B_k^(r). The ratio is

        sqrt(mean_r ||e_k^(r)||²) / sqrt(mean_r tr B_k^(r))

    with e the target-position error [m] (``component="localization"``, tr over the 2x2
    position block) or the bias error [rad] (``"bias"``, B[2, 2]).

    The bound is Bayesian: with J_0 = P0^-1 it bounds the MSE averaged over the prior, so a
    ratio near 1 means an efficient estimator, and a ratio below 1 means Monte Carlo noise,
    only when each run's initial error is a draw from N(0, P0)
    (``simulate(initial_estimate="random")``). Runs that all start from one fixed estimate
    (the paper's) share one initial error, and the ratio then says how that error decays
    relative to the bound: at k = 0 it is |x_0 - x| / sqrt(tr P0) (1.33 in localization
    for the paper's start, 0.87 for its bias), and it can stay below 1 without any
    estimator beating the bound.
    """
    if component not in ("localization", "bias"):
        raise ValueError(f"component: must be 'localization' or 'bias', got {component!r}")
    runs = list(runs)
    if not runs:
        raise ValueError("runs: need at least one Run")
    for i, r in enumerate(runs):
        # a Run's positions, errors and scenario (positions alone have no errors)
        if not all(hasattr(r, a) for a in ("arrays", "scenario", "localization_error")):
            raise TypeError(
                f"runs: expected Run objects (uavobs.simulation.simulate's), got "
                f"{type(r).__name__} at index {i}"
            )
    n = len(runs[0].positions)
    if any(len(r.positions) != n for r in runs):
        raise ValueError("runs: every run must have the same number of steps")
    err2 = np.empty((len(runs), n))
    bound = np.empty((len(runs), n))
    for i, r in enumerate(runs):
        B = pcrlb(r)
        if component == "localization":
            err2[i] = r.localization_error**2
            bound[i] = B[:, 0, 0] + B[:, 1, 1]
        else:
            err2[i] = r.bias_error**2
            bound[i] = B[:, 2, 2]
    return np.sqrt(err2.mean(axis=0) / bound.mean(axis=0))
