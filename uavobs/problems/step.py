"""The per-step decision problem (eqs. 30-32) as a pymoo ``Problem``."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.problem import Problem

from uavobs._checks import check_int, check_real
from uavobs._plain import settings_repr
from uavobs.barrier import barrier_constraint
from uavobs.dynamics import nominal_position
from uavobs.estimation import is_spd, measurement_jacobian
from uavobs.observability import J_CAP, CompoundEyeSamples, MMDObservability
from uavobs.scenario import Scenario
from uavobs.sensing import bearing, wrap

__all__ = [
    "StepProblem",
    "OBJECTIVES",
    "MODEL_OBJECTIVE",
    "resolve_objective",
    "SEPARATION_CAP",
    "safe_distance_objective",
    "separation_objective",
    "fisher_objective",
]

OBJECTIVES = ("mmd", "separation", "fisher")
MODEL_OBJECTIVE = {"moo1": "mmd", "moo2": "separation", "moo3": "fisher"}
"""The paper's model names (MOO1, MOO2) and ours (MOO3) -> StepProblem objective."""


def resolve_objective(objective: str) -> str:
    """A StepProblem objective from its own name or a model name (moo1, moo2, moo3)."""
    # a non-string (a list, a dict) is refused with the same message, not as unhashable
    name = MODEL_OBJECTIVE.get(objective, objective) if isinstance(objective, str) else None
    if name not in OBJECTIVES:
        raise ValueError(
            f"objective: must be one of {', '.join(OBJECTIVES)} or "
            f"{', '.join(MODEL_OBJECTIVE)}, got {objective!r}"
        )
    return name


SEPARATION_CAP = 1e12
"""Cap on MOO2's 1/sigma² where the separation angle sigma is 0 (finite, documented)."""


def safe_distance_objective(
    p_next: np.ndarray, target_estimate: np.ndarray, r_safe: float
) -> np.ndarray:
    """f1 = (||x-hat_T - p+|| - r_safe)² [m²] (eq. 31)."""
    d = np.hypot(target_estimate[0] - p_next[..., 0], target_estimate[1] - p_next[..., 1])
    return (d - r_safe) ** 2


def separation_objective(
    bearing_next: ArrayLike, bearing_now: float, cap: float = SEPARATION_CAP
) -> np.ndarray:
    """MOO2: J = 1 / sigma², sigma = wrap(alpha+ - alpha) (eq. 16), capped at ``cap``."""
    s2 = wrap(np.asarray(bearing_next) - bearing_now) ** 2
    return np.where(s2 > 1.0 / cap, 1.0 / np.maximum(s2, 1.0 / cap), cap)


def fisher_objective(
    p_next: ArrayLike,
    target_estimate: np.ndarray,
    bias_estimate: float,
    covariance: np.ndarray,
    R: float,
) -> np.ndarray:
    """MOO3: -log det(P^-1 + H(p+)^T R^-1 H(p+)), the one-step D-optimal information gain.

    By the matrix determinant lemma this is -log det(P^-1) - log(1 + H P H^T / R).
    """
    x = np.array([target_estimate[0], target_estimate[1], bias_estimate])
    H = measurement_jacobian(x, p_next)
    hph = np.einsum("...i,ij,...j->...", H, covariance, H)
    _, logdet_P = np.linalg.slogdet(covariance)
    return logdet_P - np.log1p(hph / R)


class StepProblem(Problem):
    """One closed-loop decision: choose u = (V [m/s], turn rate [rad/s]) at step k.

    Objectives (both minimised): f1 = (||x-hat_T - p+|| - r_safe)² and, by ``objective``,
    ``"mmd"`` (MOO1) J-hat = (kappa / MMD_b)², ``"separation"`` (MOO2) 1/sigma², or
    ``"fisher"`` (MOO3) the negative log-determinant of the one-step posterior information
    (needs ``covariance``). One inequality constraint G = -g <= 0 with g the barrier of
    eq. 30. The compound-eye common random numbers come from ``seed`` (an int, a
    ``SeedSequence`` or a ``Generator``) or are given as ``samples``: the same seed gives the
    same F and G for every algorithm.

    ``bias_estimate`` (or a third component of ``target_estimate``) is kept on the problem
    for the record, but no objective depends on it: the bearing's Jacobian has a constant
    bias column (1), and a common bias shifts both bearing distributions of the MMD alike.

    Parameters (what `uavobs.planners.StepState.problem` fills in from the loop):
    ``position`` p_k (2,) [m]; ``heading`` theta_{k-1} [rad], the heading before the
    control; ``target_estimate`` x-hat_T (2,) [m] or (3,) with the bias [rad];
    ``covariance`` the (3, 3) covariance the next bearing is fused with (MOO3 only;
    `StepState.predicted_covariance`); ``mmd_method`` "series" or "direct" (the float64
    reference) for the MMD kernel sums; ``j_cap`` (> 0) and ``separation_cap`` (> 0, may be
    inf) the finite values that J-hat and 1/sigma² take where MMD_b or sigma is 0 (SPEC 4).
    """

    def __init__(
        self,
        scenario: Scenario,
        position: ArrayLike,
        heading: float,
        target_estimate: ArrayLike,
        covariance: np.ndarray | None = None,
        objective: str = "mmd",
        seed: int | np.random.SeedSequence | np.random.Generator | None = 0,
        samples: CompoundEyeSamples | None = None,
        bias_estimate: float = 0.0,
        mmd_method: str = "series",
        j_cap: float = J_CAP,
        separation_cap: float = SEPARATION_CAP,
    ) -> None:
        """The step problem at ``position``/``heading`` for ``target_estimate``; see the class."""
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        objective = resolve_objective(objective)
        # copies: the caller's arrays are not the problem's (an edit of them changed f1 but
        # not the J-hat evaluator built from them)
        position = np.array(position, dtype=float)
        target_estimate = np.array(target_estimate, dtype=float)
        if position.shape != (2,) or not np.all(np.isfinite(position)):
            raise ValueError(f"position: expected 2 finite numbers [m], got {position!r}")
        if (
            target_estimate.ndim != 1
            or target_estimate.shape[0] not in (2, 3)
            or not np.all(np.isfinite(target_estimate))
        ):
            raise ValueError(
                "target_estimate: expected 2 finite numbers [m] (or 3 with the bias [rad]), "
                f"got {target_estimate!r}"
            )
        if target_estimate.shape[0] == 3:
            bias_estimate = float(target_estimate[2])
            target_estimate = target_estimate[:2]
        try:
            heading_arr = np.asarray(heading, dtype=float)
        except (TypeError, ValueError):
            heading_arr = np.full(1, np.nan)
        if heading_arr.ndim != 0 or not np.isfinite(heading_arr):
            raise ValueError(f"heading: must be one finite number [rad], got {heading!r}")
        heading = float(heading_arr)
        if objective == "fisher":
            if covariance is None:
                raise ValueError("covariance: required (3x3) for objective='fisher'")
            covariance = np.array(covariance, dtype=float)
            if covariance.shape != (3, 3) or not np.all(np.isfinite(covariance)):
                raise ValueError(
                    f"covariance: expected a finite 3x3 matrix, got shape {covariance.shape}"
                )
            if not is_spd(covariance):
                raise ValueError(
                    "covariance: must be symmetric positive definite (the EKF's P); "
                    "-log det(P^-1 + H^T R^-1 H) is undefined otherwise"
                )
        elif covariance is not None:
            covariance = copy.deepcopy(covariance)  # kept for the record, unchecked
        super().__init__(
            n_var=2, n_obj=2, n_ieq_constr=1, xl=scenario.xl, xu=scenario.xu, vtype=float
        )
        for a in (position, target_estimate, covariance):
            if isinstance(a, np.ndarray):
                a.flags.writeable = False  # the step's data, checked once: read-only
        self.scenario = scenario
        self.position = position
        self.heading = float(heading)
        self.target_estimate = target_estimate
        self.bias_estimate = float(bias_estimate)
        self.covariance = covariance
        self.objective = objective
        # a NaN cap would make f2 NaN everywhere, a negative one switch the cap off
        self.separation_cap = check_real(
            "separation_cap", separation_cap, 0.0, low_open=True, allow_inf=True
        )
        self.bearing_now = float(bearing(position, target_estimate))
        if samples is None and not isinstance(seed, np.random.SeedSequence | np.random.Generator):
            check_int("seed", seed, 0, allow_none=True)  # numpy's own errors name no field
        self._seed = seed
        if samples is None and isinstance(seed, np.random.Generator):
            # drawn now: drawn at first use, they depended on what else used the
            # generator in between (and a copy of the problem drew them for both)
            samples = CompoundEyeSamples.draw(seed, scenario.mmd_samples)
        self._samples = samples
        # checked here under the problem's own names (the J-hat evaluator, built at first
        # use for MOO2/MOO3, named them "method" and "cap", and only then)
        if mmd_method not in ("series", "direct"):
            raise ValueError(f"mmd_method: must be 'series' or 'direct', got {mmd_method!r}")
        j_cap = check_real("j_cap", j_cap, 0.0, low_open=True)
        self._mmd_kwargs: dict[str, Any] = {"method": mmd_method, "cap": j_cap}
        self._observability: MMDObservability | None = None
        if objective == "mmd":
            _ = self.observability  # built now: the MOO1 objective needs it at once

    def __setstate__(self, state: dict[str, Any]) -> None:
        # pickle and deepcopy give writeable arrays: read-only again, as built
        self.__dict__.update(state)
        for a in (self.position, self.target_estimate, self.covariance):
            if isinstance(a, np.ndarray):
                a.flags.writeable = False

    def __repr__(self) -> str:
        return settings_repr(self, skip=("scenario", "samples"))

    @property
    def samples(self) -> CompoundEyeSamples:
        """The step's compound-eye common random numbers: drawn from ``seed`` on first use
        (an int or a SeedSequence gives the same draws whenever), from a Generator at once."""
        if self._samples is None:
            seed = self._seed
            rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            self._samples = CompoundEyeSamples.draw(rng, self.scenario.mmd_samples)
        return self._samples

    @property
    def observability(self) -> MMDObservability:
        """The step's J-hat evaluator (for every objective; MOO2/MOO3 runs record J-hat too)."""
        if self._observability is None:
            sc = self.scenario
            self._observability = MMDObservability(
                self.position,
                self.target_estimate,
                self.samples,
                sc.process_noise_std,
                sc.bearing_noise_std,
                expansion=sc.expansion,
                beta=sc.kernel_width,
                error_rate=sc.error_rate,
                kernel_bound=sc.kernel_bound,
                **self._mmd_kwargs,
            )
        return self._observability

    def next_state(self, X: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Nominal next positions (n, 2) and headings (n,) of candidate controls X (n, 2)."""
        X = np.atleast_2d(X)
        return nominal_position(self.position, self.heading, X[:, 0], X[:, 1], self.scenario.dt)

    def _evaluate(self, X, out, *args, **kwargs):
        sc = self.scenario
        p_next, theta_next = self.next_state(X)
        alpha_next = np.arctan2(
            self.target_estimate[1] - p_next[:, 1], self.target_estimate[0] - p_next[:, 0]
        )
        f1 = safe_distance_objective(p_next, self.target_estimate, sc.r_safe)
        if self.objective == "mmd":
            f2 = self.observability.j_hat(p_next)
        elif self.objective == "separation":
            f2 = separation_objective(alpha_next, self.bearing_now, self.separation_cap)
        else:
            assert self.covariance is not None  # objective "fisher" requires it (__init__)
            f2 = fisher_objective(
                p_next, self.target_estimate, self.bias_estimate, self.covariance, sc.R
            )
        g = barrier_constraint(theta_next, alpha_next, X[:, 1], sc.cbf_delta)
        out["F"] = np.column_stack([f1, f2])
        out["G"] = -g[:, None]

    def j_hat(self, X: ArrayLike) -> np.ndarray:
        """J-hat of candidate controls, whatever the objective (for MOO2/MOO3 diagnostics)."""
        p_next, _ = self.next_state(X)
        return self.observability.j_hat(p_next)
