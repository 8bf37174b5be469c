"""The gradient planner checked against the exhaustive-grid reference (issue 5, items 2 and 5).

`front_quality` scores the epsilon-constraint fronts of `GradientPlanner` against
`uavobs.metrics.grid_reference_front` (and, beside them, the registry algorithms' fronts);
`local_optima_rate` counts how often a single-start weighted IPOPT solve lands on a worse
local optimum than the grid's; `states_from_run` rebuilds the step states of an executed
run to feed them. These read runs and score with the metrics, so they sit above
`uavobs.simulation` and `uavobs.metrics`, beside `uavobs.experiments`; `uavobs.gradient`
(the planner) imports neither.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uavobs._checks import check_real
from uavobs.gradient import (
    GradientPlanner,
    _evaluate,
    _helper_planner,
    _one_objective,
    scratch_warm_starts,
)
from uavobs.metrics import (
    check_grid_resolution,
    grid_reference_front,
    pymoo_indicators,
    reference_scale,
)
from uavobs.planners import ParetoPlanner, StepState, check_grid_n, control_grid, feasible_front
from uavobs.simulation import Run, step_seed, streams

__all__ = ["front_quality", "local_optima_rate", "states_from_run"]


def _check_grid_args(n_grid: Any, refine: Any = 0) -> None:
    """``n_grid`` an integer >= 2 and ``refine`` 0 or an integer >= 4, as ValueErrors naming
    them (``grid_reference_front`` would name its own ``n``)."""
    try:
        check_grid_resolution(n_grid, refine, n_name="n_grid")
    except TypeError as exc:
        raise ValueError(str(exc)) from None


def _check_states(states: Any) -> list[StepState]:
    """``states`` as a list of StepStates, else a TypeError naming it (a StepProblem, which
    `epsilon_front` takes, a single state or None was an AttributeError or "'StepState'
    object is not iterable", the former after the earlier states' work)."""
    hint = "a sequence of StepState (e.g. states_from_run(run, steps))"
    if isinstance(states, StepState | str | bytes) or not hasattr(states, "__iter__"):
        raise TypeError(f"states: expected {hint}, got {type(states).__name__}")
    out = list(states)
    for i, st in enumerate(out):
        if not isinstance(st, StepState):
            raise TypeError(f"states[{i}]: expected a StepState, got {type(st).__name__}")
    return out


def front_quality(
    states: Sequence[StepState],
    objective: str | None = None,
    n_grid: int = 401,
    refine: int = 11,
    algorithms: Sequence[str] = (),
    planner: GradientPlanner | None = None,
    **planner_kwargs: Any,
) -> list[dict[str, Any]]:
    """Epsilon-constraint fronts against the exhaustive-grid reference, per step state.

    For each state: the epsilon front (``GradientPlanner.epsilon_points``, no warm start
    from another state) and the reference ``uavobs.metrics.grid_reference_front(n_grid,
    refine)`` of the same step problem (same common random numbers), compared on
    objectives normalised by the reference's ideal and nadir (``pymoo_indicators``; an
    objective in which the reference front is flat, e.g. a one-point front where the
    objectives do not conflict, by its range over the feasible grid; ``degenerate`` marks
    such steps): ``igd_pymoo`` (mean distance: the acceptance number), ``igdp_pymoo``
    (IGD+), ``igd_paper`` (sqrt-sum / |P*|), ``gd_pymoo``, ``gd_paper``, ``hv`` (reference
    point 1.1, 1.1), plus
    ``solve_time`` [s] (sum of the front's solver calls), ``wall_time`` [s], ``ipopt_calls``
    (NLP calls; with ``solver="sqp"`` one that IPOPT solved again counts once),
    ``solver_failures``, ``sqp_retries`` (``solver="sqp"``: calls IPOPT solved again),
    ``n_points``, ``n_ref``, ``ref_dominated`` (reference points that an epsilon point
    strictly dominates: where the grid itself is off). For each name in
    ``algorithms`` (registry names, e.g. "ncmowoa") the algorithm's feasible first front on
    the same problem (seed = the state's ``algorithm_seed``) is scored too, under
    ``<name>_igd_pymoo`` etc. The step model is the one ``objective`` and ``planner`` name
    (they must agree, else ValueError); MOO2 ("separation") when neither does. The solver
    settings are ``planner``'s, or those of a new ``GradientPlanner(objective,
    method="epsilon", **planner_kwargs)`` (settings with a planner are a ValueError); the
    planner's warm starts are left as they were. ``algorithms`` are checked before any work.
    """
    _check_grid_args(n_grid, refine)
    states = _check_states(states)
    objective = _one_objective(
        objective, ("the planner's", None if planner is None else planner.objective)
    )
    planner = _helper_planner(planner, planner_kwargs, objective=objective, method="epsilon")
    if isinstance(algorithms, str | bytes):
        raise ValueError(
            f"algorithms: a sequence of registry names, e.g. [{algorithms!r}], got the string "
            f"{algorithms!r}"
        )
    # built (and so checked) before any work: a misspelt name failed after the first
    # state's epsilon front and reference grid
    pareto = {}
    for name in algorithms:
        try:
            pareto[name] = ParetoPlanner(name, planner.objective)
        except ValueError as exc:
            raise ValueError(f"algorithms: {exc}") from None
    with scratch_warm_starts(planner):
        return _front_quality(states, planner, n_grid, refine, pareto)


def _front_quality(
    states: Sequence[StepState],
    planner: GradientPlanner,
    n_grid: int,
    refine: int,
    pareto: dict[str, ParetoPlanner],
) -> list[dict[str, Any]]:
    hv_point = np.array([1.1, 1.1])
    out = []
    for st in states:
        problem = st.problem(planner.objective)
        log = planner._new_log()
        planner._warm = {}  # each state on its own: no warm start from another state
        t0 = time.perf_counter()
        X, _ = planner.epsilon_points(problem, log)
        wall = time.perf_counter() - t0
        F, G = _evaluate(problem, X)
        _, Fe, _ = feasible_front(X, F, G)
        Fe = np.unique(Fe, axis=0)
        _, Fr, ref_info = grid_reference_front(
            st.problem(planner.objective), n=n_grid, refine=refine
        )
        # reference points some epsilon point strictly dominates: the grid's own error
        dom = np.all(Fe[:, None] <= Fr[None], axis=2) & np.any(Fe[:, None] < Fr[None], axis=2)
        # a one-point reference front (the objectives do not conflict on this step) has no
        # range to normalise by: such objectives are scaled by their range over the
        # feasible grid instead (raw units would make the number depend on the unit)
        scale = reference_scale(ref_info)
        row = {
            "k": st.k,
            **pymoo_indicators(Fe, Fr, hv_ref_point=hv_point, scale=scale),
            "degenerate": bool(np.any(np.ptp(Fr, axis=0) == 0.0)),
            "ref_dominated": int(dom.any(axis=0).sum()),
            "solve_time": float(sum(log["solve_times"])),
            "wall_time": wall,
            "ipopt_calls": len(log["statuses"]),
            "solver_failures": log["solver_failures"],
            "sqp_retries": log["sqp_retries"],
            "n_grid": n_grid,
            "refine": refine,
        }
        for name, pp in pareto.items():
            t0 = time.perf_counter()
            algo = pp.solve(st.problem(planner.objective), st.algorithm_seed, st.scenario)
            row[f"{name}_time"] = time.perf_counter() - t0
            opt = algo.opt
            if opt is not None and len(opt) > 0 and bool(np.all(opt.get("FEAS"))):
                Fa = np.unique(opt.get("F"), axis=0)  # a copy would weigh twice in GD
                ind = pymoo_indicators(Fa, Fr, hv_ref_point=hv_point, scale=scale)
                row.update({f"{name}_{key}": v for key, v in ind.items()})
            else:
                row[f"{name}_igd_pymoo"] = row[f"{name}_igd_paper"] = float("nan")
        out.append(row)
    return out


def _check_previous_controls(previous_controls: Any, states: list[StepState]) -> np.ndarray:
    """previous_controls as an (n_states, 2) float array within each state's bounds.

    A start outside the box would be clipped by the solve without a word, so it is an error.
    """
    try:
        P = np.asarray(previous_controls, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"previous_controls: expected an ({len(states)}, 2) array of numbers, "
            f"got {type(previous_controls).__name__}"
        ) from None
    if P.shape != (len(states), 2):
        raise ValueError(
            f"previous_controls: expected shape ({len(states)}, 2), one control per state, "
            f"got {P.shape}"
        )
    if not np.all(np.isfinite(P)):
        raise ValueError("previous_controls: entries must be finite")
    for i, (u, st) in enumerate(zip(P, states, strict=True)):
        lo, hi = st.scenario.xl, st.scenario.xu
        tol = 1e-9 * np.maximum(1.0, np.abs(hi - lo))
        if np.any(u < lo - tol) or np.any(u > hi + tol):
            raise ValueError(
                f"previous_controls[{i}]: {u.tolist()} is outside the state's bounds "
                f"[{lo.tolist()}, {hi.tolist()}]"
            )
    return P


def local_optima_rate(
    states: Sequence[StepState],
    objective: str | None = None,
    n_grid: int = 401,
    start: str = "previous",
    gap: float = 1e-3,
    previous_controls: ArrayLike | None = None,
    weights: tuple[float, float] | None = None,
    planner: GradientPlanner | None = None,
) -> dict[str, Any]:
    """How often a single-start IPOPT solve lands on a worse local optimum than the grid.

    Per state, the weighted objective J = sum_j w_j (f_j - f*_j) / (f^N_j - f*_j) is fixed by
    the ideal f* and nadir f^N of the n_grid x n_grid grid's feasible first front (a range of
    0 becomes 1). J_ref = min(J over the feasible grid, J of a multi-start IPOPT solve);
    the single-start solve (one copy, no multipliers) starts from ``start``: "previous" (the
    previous step's executed control, ``previous_controls[i]``, an (n_states, 2) array of
    finite controls within each state's bounds; without it, the middle of the box), "center"
    (the middle of the box) or "straight" (max speed, zero turn rate); ``previous_controls``
    is checked always but used only by "previous". It lands on
    a worse local optimum when it fails, is infeasible, or
    (J_single - J_ref) / max(|J_ref|, 1e-3) > ``gap``. Returns the rate, the counts and the
    per-state gaps. ``planner`` (default: ``GradientPlanner(objective, weights=weights,
    starts=5, warm_start=False)``) gives the solver settings, the multi-start's starts (at
    least one, else ValueError) and,
    unless ``objective``/``weights`` are given (then they must agree with it, else
    ValueError), the step model and w; without either, MOO2 and (0.5, 0.5).
    """
    if start not in ("previous", "center", "straight"):
        raise ValueError(f"start: must be 'previous', 'center' or 'straight', got {start!r}")
    check_grid_n(n_grid, "n_grid")  # the grid is a `control_grid`
    try:
        gap = check_real("gap", gap, 0.0)
    except TypeError as exc:
        raise ValueError(str(exc)) from None
    states = _check_states(states)
    if previous_controls is not None:
        previous_controls = _check_previous_controls(previous_controls, states)
    objective = _one_objective(
        objective, ("the planner's", None if planner is None else planner.objective)
    )
    if planner is None:
        weights = (0.5, 0.5) if weights is None else weights
        planner = GradientPlanner(objective=objective, weights=weights, starts=5, warm_start=False)
    elif weights is not None and not np.array_equal(
        np.asarray(weights, dtype=float), np.asarray(planner.weights, dtype=float)
    ):
        raise ValueError(
            f"weights: {tuple(weights)!r} differ from the planner's {tuple(planner.weights)!r}; "
            "the planner's are used, so give one or the other"
        )
    n_spread = planner.starts if isinstance(planner.starts, int) else len(planner.starts)
    if n_spread == 0:
        # J_ref would be the grid's alone: the multi-start solve had no copy to run
        raise ValueError(
            f"planner: its starts={planner.starts!r} give the multi-start reference solve no "
            "start; local_optima_rate needs starts >= 1 (the default planner has 5)"
        )
    w = np.asarray(planner.weights)
    gaps, worse, failures = [], 0, 0
    for i, st in enumerate(states):
        sc = st.scenario
        problem = st.problem(planner.objective)
        X = control_grid(sc, n_grid)
        F, G = _evaluate(problem, X)
        _, Ff, feasible = feasible_front(X, F, G)
        ideal = Ff.min(axis=0)
        span = Ff.max(axis=0) - ideal
        span = np.where(span > 0, span, 1.0)
        feas = G[:, 0] <= 0.0
        Jg = ((F - ideal) / span) @ w
        J_ref = float(Jg[feas].min()) if feas.any() else np.inf
        multi = planner.weighted_solve(problem, planner.spread_starts(sc), ideal, span)
        Fm, Gm = _evaluate(problem, multi.X)
        Jm = ((Fm - ideal) / span) @ w
        if (Gm[:, 0] <= 0).any():
            J_ref = min(J_ref, float(Jm[Gm[:, 0] <= 0].min()))
        if start == "previous":
            if previous_controls is not None:
                x0 = previous_controls[i]
            else:
                x0 = 0.5 * (sc.xl + sc.xu)
        elif start == "center":
            x0 = 0.5 * (sc.xl + sc.xu)
        else:
            x0 = np.array([sc.xu[0], 0.0])
        single = planner.weighted_solve(problem, x0[None, :], ideal, span)
        Fs, Gs = _evaluate(problem, single.X)
        Js = float((((Fs - ideal) / span) @ w)[0])
        ok = single.success and Gs[0, 0] <= 0.0
        failures += not single.success
        g_rel = (Js - J_ref) / max(abs(J_ref), 1e-3)
        gaps.append(g_rel if ok else np.inf)
        worse += (not ok) or g_rel > gap
    n = len(states)
    return {
        "objective": planner.objective,
        "start": start,
        "n_states": n,
        "worse": int(worse),
        "rate": worse / n if n else float("nan"),
        "failures": int(failures),
        "gap_threshold": gap,
        "n_grid": n_grid,
        "gaps": np.array(gaps),
    }


def states_from_run(run: Run, steps: Sequence[int] | None = None) -> list[StepState]:
    """The ``StepState`` of steps ``steps`` (default all) of a saved ``Run``, same seeds.

    Per-step seeds from ``uavobs.simulation.streams(run.seed)`` exactly as in ``simulate``
    (step k's child of the samples stream, `step_seed`; algorithm seeds drawn from the
    algorithm stream); position, heading, estimate and covariance from the run's arrays.
    """
    K = run.n_steps
    st = streams(int(run.seed))
    algo_seeds = np.random.default_rng(st["algorithm"]).integers(0, 2**31 - 1, size=K)
    out = []
    if isinstance(steps, str | bytes) or (steps is not None and not hasattr(steps, "__iter__")):
        # (a bare int was a TypeError, "'int' object is not iterable")
        raise ValueError(f"steps: must be a sequence of integer steps, got {steps!r}")
    for k in range(K) if steps is None else steps:
        if isinstance(k, bool) or not isinstance(k, int | np.integer):
            raise ValueError(f"steps: each step must be an integer in [0, {K - 1}], got {k!r}")
        k = int(k)
        if not 0 <= k < K:
            raise ValueError(f"steps: each step must be in [0, {K - 1}], got {k}")
        out.append(
            StepState(
                scenario=run.scenario,
                k=k,
                position=run.positions[k].copy(),
                heading=float(run.headings[k]),
                estimate=run.estimates[k].copy(),
                covariance=run.covariances[k].copy(),
                samples_seed=step_seed(st["samples"], k),
                algorithm_seed=int(algo_seeds[k]),
            )
        )
    return out
