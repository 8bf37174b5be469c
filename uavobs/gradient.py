"""Gradient baselines: the step problem in CasADi, solved by IPOPT (issue 5).

``StepModel`` writes the numpy ``StepProblem`` (SPEC section 4-5) as a CasADi expression
graph, built once per scenario and objective, with everything that changes from step to
step (position, heading, target estimate, covariance, the compound-eye common random
numbers and the reference cloud) passed as NLP parameters. ``GradientPlanner`` solves it
with IPOPT, either as a weighted sum of payoff-normalised objectives or by tracing the
step's Pareto front with the epsilon-constraint method and picking by TOPSIS-CRITIC.

The CasADi model equals the numpy model wherever the numpy model is continuous:

* ``wrap`` is only applied to bearing differences; in CasADi a difference of two bearings
  is computed as the angle of one direction vector rotated by the other,
  ``atan2(cross, dot)``, which equals ``wrap(a - b)`` except exactly at ±pi (numpy gives
  -pi, atan2 gives +pi). The separation angle sigma and the compound-eye samples
  ``wrap(atan2(x_T - eta_i) - alpha + v_i)`` are taken relative to the current bearing
  alpha, so they are never near ±pi in practice (that would need the UAV to overfly
  the estimate within one step).
* the barrier (eq. 30) only uses sin(2d) and sin²(d), which are 2pi-periodic, so it needs no
  wrap at all;
* caps (``SEPARATION_CAP``, ``J_CAP``) become ``1 / fmax(., 1 / cap)``, equal to the numpy
  ``where`` form;
* MMD_b² is the numpy model's series sum_n (A_n - B_n)² to its full order ``p_max`` (numpy
  stops at each candidate's own order, whose tail is below 4 tol = 4e-17), or the exact
  kernel sums where the clouds are too wide for the series, as in numpy; a CasADi
  conditional evaluates only the branch taken. f2 agrees to ~1e-12 relative up to the cap.

Everything here is deterministic: the only randomness is the step's compound-eye numbers,
which come from the ``StepState`` exactly as for the metaheuristics.
"""

from __future__ import annotations

import contextlib
import io
import math
import numbers
import re
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from uavobs._checks import check_bool, check_int, check_real, is_integer
from uavobs._plain import settings_repr
from uavobs.estimation import RHO2_MIN
from uavobs.observability import J_CAP, SERIES_P_MAX, SERIES_TOL, series_radius
from uavobs.planners import (
    Plan,
    StepState,
    _decision,
    _finish,
    control_grid,
    decision_record,
    feasible_front,
    resolve_objective,
)
from uavobs.problems.step import SEPARATION_CAP, StepProblem
from uavobs.scenario import Scenario

if TYPE_CHECKING:
    import casadi
    from pymoo.core.decision_making import DecisionMaking

__all__ = [
    "StepModel",
    "GradientPlanner",
    "SUCCESS_STATUSES",
    "G_MARGIN",
    "DEGENERATE_RTOL",
    "chosen_j_hat",
    "epsilon_front",
]

_MOVED = {"front_quality", "local_optima_rate", "states_from_run"}


def __getattr__(name: str) -> Any:
    # moved to uavobs.gradient_checks (above simulation and metrics, which they use): say
    # where, rather than a bare AttributeError (importing them here would point upward)
    if name in _MOVED:
        raise AttributeError(
            f"uavobs.gradient.{name} moved to uavobs.gradient_checks.{name} "
            f"(from uavobs.gradient_checks import {name})"
        )
    raise AttributeError(f"module 'uavobs.gradient' has no attribute {name!r}")


SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT return statuses counted as a success; every other status is a solver failure."""

SOLVERS = ("ipopt", "sqp")
"""`GradientPlanner`'s ``solver`` values: IPOPT alone, or CasADi's SQP first (`SQP_OPTIONS`)
with IPOPT from the same starts wherever the SQP call does not return "Solve_Succeeded" at a
complementary point (`SQP_COMPLEMENTARITY_TOL`)."""

SQP_HESSIANS = ("exact", "limited-memory")
"""`GradientPlanner`'s ``sqp_hessian`` values (CasADi sqpmethod's ``hessian_approximation``)."""

SQP_OPTIONS: dict[str, Any] = {
    "qpsol": "qrqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
    "print_time": False,
    "print_iteration": False,
    "print_header": False,
    "print_status": False,
    "error_on_fail": False,
}
"""CasADi ``sqpmethod`` options of ``solver="sqp"`` (silent, failures returned): its own
active-set QP solver qrqp (built into CasADi's wheels), no convexification (sqpmethod's
default; the convexified variants hit the iteration limit on 76-267 of 300 MOO2 steps and
still reached worse optima: ``python benchmarks/casadi_solvers.py``); the planner adds
IPOPT's ``max_iter``, ``tol`` (as ``tol_pr`` and ``tol_du``) and, where it is L-BFGS, its
``hessian_approximation``; on MOO3 SQP takes L-BFGS whatever IPOPT's Hessian
(`GradientPlanner`; the min-f1 payoff calls excepted: the exact Hessian, as IPOPT's)."""

COPY_RETRY_STATUSES = ("Infeasible_Problem_Detected", "Restoration_Failed")
"""IPOPT statuses of a multi-copy call that `GradientPlanner` solves again copy by copy: one
copy stuck in a part of the box from which IPOPT's restoration cannot reach the barrier's
feasible set ends the whole call, the other copies unconverged."""


def _one_copy(args: dict[str, Any], n: int, c: int, n_param: int) -> dict[str, Any]:
    """The NLP arguments of copy c alone, from those of an n-copy call (`GradientPlanner.solve`:
    variables and a-weights by copy, constraints barrier rows then f1 <= eps rows)."""
    out = {
        "x0": args["x0"][2 * c : 2 * c + 2],
        "p": np.concatenate(
            [args["p"][:n_param], args["p"][n_param + 3 * c : n_param + 3 * c + 3]]
        ),
        "lbx": args["lbx"][2 * c : 2 * c + 2],
        "ubx": args["ubx"][2 * c : 2 * c + 2],
        "lbg": args["lbg"][[c, n + c]],
        "ubg": args["ubg"][[c, n + c]],
    }
    if "lam_x0" in args:
        out["lam_x0"] = args["lam_x0"][2 * c : 2 * c + 2]
    if "lam_g0" in args:
        out["lam_g0"] = args["lam_g0"][[c, n + c]]
    return out


SQP_COMPLEMENTARITY_TOL = 1e-6
"""``solver="sqp"``: a "Solve_Succeeded" counts only where `_complementarity` of its point is at
most SQP_COMPLEMENTARITY_TOL max(1, |objective|) (the objectives are payoff-scaled, O(1));
SQP's own successes measure <= 1e-14, its false ones 4e-3..0.7 on the paper loop's steps."""

NOT_COMPLEMENTARY = "Not_Complementary"
"""``sqp_statuses`` entry of an SQP call that returned "Solve_Succeeded" at a point whose
multipliers and constraints are not complementary (`SQP_COMPLEMENTARITY_TOL`): no KKT point,
so IPOPT solved the call again (counted in ``sqp_retries``)."""


def _complementarity(r: dict[str, Any], args: dict[str, Any]) -> float:
    """max_i |lam_i| d_i over the variables and constraints of one NLP call's answer ``r`` to
    ``args``: d_i the distance of x_i (g_i) from the bound that the sign of its multiplier
    names (CasADi: lam > 0 the upper, lam < 0 the lower; 1 for an infinite bound). 0 at a KKT
    point; inf where anything is not finite."""
    worst = 0.0
    for v, lam, lo, hi in (("x", "lam_x", "lbx", "ubx"), ("g", "lam_g", "lbg", "ubg")):
        val = np.asarray(r[v], dtype=float).ravel()
        mul = np.asarray(r[lam], dtype=float).ravel()
        lower = np.broadcast_to(np.asarray(args[lo], dtype=float).ravel(), val.shape)
        upper = np.broadcast_to(np.asarray(args[hi], dtype=float).ravel(), val.shape)
        if not (np.all(np.isfinite(val)) and np.all(np.isfinite(mul))):
            return math.inf
        with np.errstate(invalid="ignore"):
            d_up = np.where(np.isfinite(upper), np.abs(upper - val), 1.0)
            d_lo = np.where(np.isfinite(lower), np.abs(val - lower), 1.0)
        c = np.where(mul > 0, mul * d_up, -mul * d_lo)
        worst = max(worst, float(c.max(initial=0.0)))
    return worst


DEGENERATE_RTOL = 1e-8
"""A payoff-table range below DEGENERATE_RTOL max(1, |f*|) counts as a one-point front."""

G_MARGIN = 1e-7
"""IPOPT is asked for g >= G_MARGIN so that its returned control passes the numpy check
g >= 0 (IPOPT relaxes constraint bounds by ``bound_relax_factor`` = 1e-8 and meets them to
its tolerance; the margin is far below any g that matters, |g| ~ 0.01..0.4)."""


TIE_RTOL = 1e-9
"""Values within TIE_RTOL max(1, |best|) of the best count as a tie (`_pick`): IPOPT meets its
optima to ~1e-8, and MOO2's step problem is mirror-symmetric about the line to the estimate
whenever the bounds and barrier are inactive, so two copies often reach two optima whose
values differ only by rounding, which differs between CPU models."""


CONTROL_TOL = 1e-7
"""Controls closer than this [m/s, rad/s] count as equal in `_pick`'s control keys: IPOPT meets
its optima to ~1e-8, and the two turns of a mirror pair differ in |turn rate| by rounding."""


def _pick(X: np.ndarray, *values: np.ndarray) -> int:
    """Index of the best of the controls X (n, 2): the least ``values[0]``, ties (TIE_RTOL)
    by the least ``values[1]`` and so on, then by the least |turn rate|, the least turn rate
    (a right turn), the least speed (each up to CONTROL_TOL), and the first index. A
    near-tie is not settled by the last bits of the values or of the controls, so the pick is
    the same on every machine and a mirror pair of optima gives the right turn whichever copy
    IPOPT meets a hair more closely."""
    X = np.asarray(X, dtype=float)
    if len(X) == 0:
        raise ValueError("_pick: no candidate controls to pick from")
    idx = np.arange(len(X))
    for v in values:
        v = np.asarray(v, dtype=float)[idx]
        best = v.min()
        idx = idx[v <= best + TIE_RTOL * max(1.0, abs(best))]
    for key in (np.abs(X[:, 1]), X[:, 1], X[:, 0]):
        k = key[idx]
        idx = idx[k <= k.min() + CONTROL_TOL]
    return int(idx[0])


def _probe_ipopt_options(options: dict[str, Any]) -> str | None:
    """Solve a one-variable problem with ``options`` (~1 ms): None if CasADi and IPOPT take
    them, else their reason (CasADi's source locations and assertion lines left out)."""
    x = _casadi().SX.sym("x")
    said = io.StringIO()
    # IPOPT explains a bad option through CasADi's Python print, i.e. sys.stdout: kept for the
    # error instead of printed (other threads' prints in this ~1 ms land there too)
    with _PROBE_LOCK, contextlib.redirect_stdout(said):
        try:
            S = _nlpsol("uavobs_probe", {"x": x, "f": (x - 1) ** 2}, _nlpsol_options(options))
            S(x0=0.0)
            status = str(S.stats().get("return_status", ""))
            error = None
        except RuntimeError as exc:
            error = str(exc)
    if error is None:
        return "Invalid_Option" if status == "Invalid_Option" else None
    lines = []
    for ln in (said.getvalue() + "\n" + error).splitlines():
        # ".../casadi/core/options.cpp:259: Assertion "..." failed:" and "Error calling
        # IpoptInterface::finalize for 'uavobs_probe':" are CasADi's internals, not the reason
        ln = _CASADI_LOCATION.sub("", ln.strip()).strip()
        if ln and not _CASADI_NOISE.match(ln):
            lines.append(ln)
    why = next((ln for ln in lines if "option" in ln.lower()), lines[-1] if lines else "")
    return why or "refused"


_CASADI_LOCATION = re.compile(r"^(\S*[\\/])?[\w.]+\.(cpp|hpp|h):\d+:\s*")
_CASADI_NOISE = re.compile(r"^(Assertion \".*\" failed:?|Error (calling|in) .*:)$")


def _check_ipopt_options(options: dict[str, Any]) -> None:
    """Solve a one-variable problem with ``options`` (~1 ms) so that an option IPOPT or CasADi
    refuses (an unknown name, a value out of range or of the wrong type) is a ValueError
    here, naming ``ipopt_options``, the option and the reason, not a RuntimeError deep inside
    the first step."""
    why = _probe_ipopt_options(options)
    if why is None:
        return
    # name the option: the first one refused on its own (each alone, ~1 ms apiece)
    for key, value in options.items():
        alone = why if len(options) == 1 else _probe_ipopt_options({key: value})
        if alone is not None:
            raise ValueError(f"ipopt_options: CasADi/IPOPT refused {key}={value!r}: {alone}")
    if why == "Invalid_Option":
        raise ValueError(f"ipopt_options: IPOPT refused one of {sorted(options)} (Invalid_Option)")
    raise ValueError(f"ipopt_options: CasADi/IPOPT refused them: {why}")


_PROBE_LOCK = threading.Lock()
"""Serialises `_check_ipopt_options`: its stdout redirection is process-wide."""


def _is_number(value: Any) -> bool:
    """A real number (Python or numpy), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _nlpsol_options(options: dict[str, Any]) -> dict[str, Any]:
    """CasADi nlpsol options: IPOPT silent, failures returned (not raised), then ``options``
    (a bare name is an IPOPT option and gets the "ipopt." prefix; CasADi's own keep theirs)."""
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "error_on_fail": False}
    opts.update(
        {
            k if "." in k or k in ("print_time", "error_on_fail", "jit") else f"ipopt.{k}": v
            for k, v in options.items()
        }
    )
    return opts


def _nlpsol(name: str, nlp: dict[str, Any], opts: dict[str, Any]):
    """``casadi.nlpsol(name, "ipopt", nlp, opts)``, a missing IPOPT plugin an ImportError."""
    ca = _casadi()
    try:
        return ca.nlpsol(name, "ipopt", nlp, opts)
    except RuntimeError as exc:
        if "Plugin 'ipopt' is not found" not in str(exc):
            raise
        raise ImportError(_NO_IPOPT.format(ca.__version__)) from exc


_NO_IPOPT = (
    "casadi {} cannot load its IPOPT plugin (a library it needs, such as libgfortran, is "
    'missing); the casadi wheels bundle them: pip install "casadi>=3.7"'
)


def _casadi():
    import casadi

    return casadi


def _evaluate(problem: StepProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F (n, 2), G (n, 1)) of the numpy step problem, without pymoo's per-call overhead."""
    out: dict[str, np.ndarray] = {}
    problem._evaluate(np.atleast_2d(np.asarray(X, dtype=float)), out)
    return out["F"], out["G"]


def chosen_j_hat(problem: StepProblem, u: ArrayLike) -> float:
    """J-hat of one control with the step's common random numbers: ``problem.j_hat(u[None])``.

    The series there (sum_n (A_n - B_n)², no cancellation) is accurate to ~1e-12 relative
    up to the cap; the exact kernel sums would lose ~eps / MMD_b² relative at large J-hat.
    For MOO2/MOO3 steps this builds the problem's observability (~0.3 ms) once.
    """
    return float(problem.j_hat(np.asarray(u, dtype=float).reshape(1, 2))[0])


def _make_plan(
    problem: StepProblem, X, F, feasible: bool, decision, n_evals: int, info: dict[str, Any]
) -> Plan:
    """planners._finish with J-hat of the pick from `chosen_j_hat` (the series, one point)."""
    return _finish(problem, X, F, feasible, decision, n_evals, info, j_hat=chosen_j_hat)


# ------------------------------------------------------------------------------------ model
class StepModel:
    """The ``StepProblem`` of one scenario and objective as CasADi expressions (SPEC 4-5).

    ``params(problem)`` packs one step's data into the parameter vector; ``evaluate(X, p)``
    gives (F (n, 2), g (n,)) for controls X (n, 2) from the CasADi graph (for tests);
    ``solver(n)`` is the IPOPT ``nlpsol`` over n independent copies of the control, each
    with its own objective weights (a1 f1 + a2 f2 + a3 f2_log) and its own bound f1 <= eps,
    so the starts of a multi-start solve (or both payoff-table solves) share one call.
    ``f2_log`` is log f2 for ``separation`` and ``mmd`` (same minimiser as f2, much better
    conditioned: f2 spans 1e1..1e12) and f2 itself for ``fisher`` (already a log).
    """

    N_BASE = 7  # px, py, theta, x-hat1, x-hat2, cos alpha, sin alpha

    def __init__(
        self,
        scenario: Scenario,
        objective: str = "separation",
        ipopt_options: dict[str, Any] | None = None,
        separation_cap: float = SEPARATION_CAP,
        j_cap: float = J_CAP,
        series_tol: float = SERIES_TOL,
        p_max: int = SERIES_P_MAX,
        sqp_options: dict[str, Any] | None = None,
    ) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        objective = resolve_objective(objective)
        self.scenario = scenario
        self.objective = objective
        self.separation_cap = check_real(
            "separation_cap", separation_cap, 0.0, low_open=True, allow_inf=True
        )
        # as StepProblem and MMDObservability check them: j_cap = -1 switched the cap off,
        # NaN made every J-hat NaN and p_max = 0 was an IndexError
        self.j_cap = check_real("j_cap", j_cap, 0.0, low_open=True)
        # the numpy series' settings (MMDObservability tol, p_max), which params() checks
        self.series_tol = check_real("series_tol", series_tol, 0.0, low_open=True)
        self.p_max = check_int("p_max", p_max, 1)
        self._r_max = series_radius(self.series_tol, self.p_max)
        self.m = scenario.mmd_samples
        if objective == "mmd":
            # e (m, 2), cos phi, sin phi, x (m), kxx, series centre, R_x, moments A (p_max)
            self.n_extra = 5 * self.m + 3 + self.p_max
        elif objective == "fisher":
            self.n_extra = 7  # upper triangle of P (6), log det P
        else:
            self.n_extra = 0
        self.n_param = self.N_BASE + self.n_extra
        self.ipopt_options = dict(ipopt_options or {})
        self.sqp_options = dict(sqp_options or {})
        self._solvers: dict[tuple[int, bool, str], Any] = {}  # by (n, with_f2, method)
        # one CasADi solver called from two threads at once corrupts the heap: its calls
        # (and the evaluations of the graph) take turns
        self._lock = threading.Lock()
        ca = _casadi()
        u = ca.SX.sym("u", 2)
        p = ca.SX.sym("p", self.n_param)
        f1, f2, f2_log, g = self._expressions(u, p)
        self._fn_f1 = ca.Function("step_model_f1", [u, p], [f1, g])
        if objective != "mmd":
            self._sym = ca.SX
            self._fn = ca.Function("step_model", [u, p], [f1, f2, f2_log, g])
            return
        # MOO1: f2 holds (d2_series, d2_direct, R); only one of the two MMD_b² graphs is
        # evaluated, through a CasADi conditional (an SX if_else would evaluate both: the
        # direct kernel sums cost twice the series)
        from uavobs.observability import kappa_threshold

        d2_series, d2_direct, R = f2
        fs = ca.Function("mmd2_series", [u, p], [d2_series])
        fd = ca.Function("mmd2_direct", [u, p], [d2_direct])
        fb = ca.Function("step_base", [u, p], [f1, g, R])
        pick = ca.Function.conditional("mmd2", [fd], fs)  # index 0: direct; otherwise series
        um, pm = ca.MX.sym("u", 2), ca.MX.sym("p", self.n_param)
        f1m, gm, Rm = fb(um, pm)
        d2 = pick(ca.if_else(Rm <= self._r_max, 1, 0), um, pm)
        kappa = kappa_threshold(self.m, scenario.error_rate, scenario.kernel_bound)
        d2 = ca.fmax(d2, kappa * kappa / self.j_cap)
        self._sym = ca.MX
        self._fn = ca.Function(
            "step_model",
            [um, pm],
            [f1m, kappa * kappa / d2, 2.0 * math.log(kappa) - ca.log(d2), gm],
        )

    # -------------------------------------------------------------- expressions
    def _expressions(self, u, p):
        ca = _casadi()
        sc = self.scenario
        dt = sc.dt
        theta = p[2] + u[1] * dt
        px = p[0] + u[0] * ca.cos(theta) * dt
        py = p[1] + u[0] * ca.sin(theta) * dt
        rx, ry = p[3] - px, p[4] - py  # x-hat - p+
        ca_, sa_ = p[5], p[6]
        r2 = rx * rx + ry * ry
        f1 = (ca.sqrt(r2) - sc.r_safe) ** 2
        alpha_next = ca.atan2(ry, rx)
        d = theta - alpha_next  # sin(2d), sin²(d) are 2pi-periodic: no wrap needed
        g = ca.sin(2.0 * d) * u[1] + sc.cbf_delta * ca.sin(d) ** 2
        if self.objective == "separation":
            sigma = ca.atan2(ca_ * ry - sa_ * rx, ca_ * rx + sa_ * ry)  # wrap(alpha+ - alpha)
            s2 = ca.fmax(sigma * sigma, 1.0 / self.separation_cap)
            f2 = 1.0 / s2
            f2_log = -ca.log(s2)
        elif self.objective == "fisher":
            q = p[self.N_BASE :]
            P11, P12, P13, P22, P23, P33, logdet = (q[i] for i in range(7))
            rho2 = ca.fmax(r2, RHO2_MIN)
            h1, h2 = -ry / rho2, rx / rho2  # H = [h1, h2, 1]
            hph = h1 * h1 * P11 + h2 * h2 * P22 + P33 + 2.0 * (h1 * h2 * P12 + h1 * P13 + h2 * P23)
            f2 = logdet - ca.log1p(hph / sc.R)
            f2_log = f2
        else:
            f2, f2_log = self._mmd(rx, ry, p), None  # the MMD_b² parts, see __init__
        return f1, f2, f2_log, g

    def _mmd(self, rx, ry, p):
        """(MMD_b² by the series, MMD_b² by the kernel sums, R) of eq. 26-28, as numpy has them.

        MMD_b² = sum_{n < P} (A_n - B_n)² with the reference cloud's moments A_n (parameters)
        and the candidate cloud's B_n = mean_j v_j^n e^{-v_j²/2} / sqrt(n!), v = (y - c) / beta
        around the numpy centre c, to the full order P = ``p_max`` (the numpy series stops at
        each candidate's own order p <= P, whose tail is below 4 tol). Where the clouds are
        too wide for P terms (R = max(max |v|, R_x) > R_max[P]) both models fall back to the
        exact kernel sums; R selects the branch (see __init__).
        """
        ca = _casadi()
        sc = self.scenario
        m, P = self.m, self.p_max
        q = p[self.N_BASE :]
        ex, ey = q[0:m], q[m : 2 * m]  # eps+_i * process std
        cphi, sphi = q[2 * m : 3 * m], q[3 * m : 4 * m]  # phi_i = alpha - v+_i * bearing std
        x = q[4 * m : 5 * m]
        kxx, centre, r_x = q[5 * m], q[5 * m + 1], q[5 * m + 2]
        A = q[5 * m + 3 : 5 * m + 3 + P]
        Rx, Ry = rx - ex, ry - ey  # x-hat - eta+_i
        # lambda wrap(atan2(x-hat - eta+_i) - phi_i): the direction rotated by -phi_i
        y = sc.expansion * ca.atan2(cphi * Ry - sphi * Rx, cphi * Rx + sphi * Ry)
        beta = sc.kernel_width
        # series: T_n = e^{-v²/2} v^n / sqrt(n!) by T_n = T_{n-1} v / sqrt(n)
        v = (y - centre) / beta
        T = ca.exp(-0.5 * v * v)
        d2_series = (A[0] - ca.sum1(T) / m) ** 2
        for n in range(1, P):
            T = T * v * (1.0 / math.sqrt(n))
            d2_series = d2_series + (A[n] - ca.sum1(T) / m) ** 2
        # exact kernel sums, for clouds too wide for the series
        c = -0.5 / (beta**2)
        iu, ju = np.triu_indices(m, 1)
        dyy = y[iu.tolist()] - y[ju.tolist()]
        kyy = (m + 2.0 * ca.sum1(ca.exp(c * dyy * dyy))) / (m * m)
        ones = ca.DM.ones(1, m)
        dxy = ca.mtimes(x, ones) - ca.mtimes(y, ones).T  # (m, m): x_i - y_j
        kxy = ca.sum1(ca.sum2(ca.exp(c * dxy * dxy))) / (m * m)
        d2_direct = kxx + kyy - 2.0 * kxy
        R = ca.fmax(ca.mmax(ca.fabs(v)), r_x)
        return d2_series, d2_direct, R

    # -------------------------------------------------------------- parameters
    def params(self, problem: StepProblem) -> np.ndarray:
        """The parameter vector of one step problem (its data and common random numbers)."""
        sc = self.scenario
        # the caps are the model's own (built into the graph): a problem built with others
        # (StepProblem(..., separation_cap=1e6) handed to epsilon_front) was solved on the
        # model's cap and scored on its own, f2 apart by up to 1e6x
        if self.objective == "separation" and problem.separation_cap != self.separation_cap:
            raise ValueError(
                f"problem: its separation_cap={problem.separation_cap:g} differs from the "
                f"model's (separation_cap={self.separation_cap:g})"
            )
        if self.objective == "mmd" and problem._mmd_kwargs["cap"] != self.j_cap:
            raise ValueError(
                f"problem: its j_cap={problem._mmd_kwargs['cap']:g} differs from the model's "
                f"(j_cap={self.j_cap:g})"
            )
        alpha = problem.bearing_now
        base = [
            problem.position[0],
            problem.position[1],
            problem.heading,
            problem.target_estimate[0],
            problem.target_estimate[1],
            math.cos(alpha),
            math.sin(alpha),
        ]
        if self.objective == "separation":
            return np.array(base)
        if self.objective == "fisher":
            P = problem.covariance
            if P is None:  # a StepProblem built for another objective without one
                raise ValueError(
                    "problem: the fisher model needs the problem's covariance (a 3x3 P); "
                    "build it with covariance=... (objective='fisher' checks it)"
                )
            _, logdet = np.linalg.slogdet(P)
            return np.array([*base, P[0, 0], P[0, 1], P[0, 2], P[1, 1], P[1, 2], P[2, 2], logdet])
        obs = problem.observability
        s = obs.samples
        e = s.position_noise_next * obs.process_std
        phi = obs.reference_bearing - s.bearing_noise_next * obs.bearing_std
        if s.m != self.m:
            raise ValueError(f"samples: the model has m={self.m}, the problem m={s.m}")
        if obs.beta != sc.kernel_width or obs.expansion != sc.expansion:
            raise ValueError("problem: its MMD settings differ from the model's scenario")
        if obs.tol != self.series_tol or obs._p_max != self.p_max:
            raise ValueError(
                f"problem: its MMD series (tol={obs.tol:g}, p_max={obs._p_max}) differs from "
                f"the model's (series_tol={self.series_tol:g}, p_max={self.p_max})"
            )
        return np.concatenate(
            [
                base,
                e[:, 0],
                e[:, 1],
                np.cos(phi),
                np.sin(phi),
                obs.x,
                [obs.kxx, obs._centre, obs._rx],
                obs._A,
            ]
        )

    def evaluate(self, X: ArrayLike, params: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(F (n, 2), g (n,)) of controls X (n, 2) from the CasADi graph (g >= 0 feasible)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        with self._lock:
            fmap = self._fn.map(len(X))
            f1, f2, _, g = fmap(X.T, np.repeat(np.asarray(params)[:, None], len(X), axis=1))
        return (
            np.column_stack([np.asarray(f1).ravel(), np.asarray(f2).ravel()]),
            np.asarray(g).ravel(),
        )

    # -------------------------------------------------------------- solver
    def solver(self, n: int, with_f2: bool = True, method: str = "ipopt") -> casadi.Function:
        """IPOPT over n copies of u: min sum_c a1_c f1_c + a2_c f2_c + a3_c f2_log_c.

        Variables: u_1..u_n (2n); parameters: the step's (n_param) then (a1, a2, a3) per
        copy; constraints: g_c >= G_MARGIN (n rows), then f1_c <= eps_c (n rows, bounds
        given per call). ``with_f2=False`` leaves f2 out of the graph (min f1 only, always
        with the exact Hessian). ``method="sqpmethod"``: the same NLP for CasADi's SQP, with
        `SQP_OPTIONS` and then ``sqp_options``. Built once per (n, with_f2, method), cached.
        """
        if method not in ("ipopt", "sqpmethod"):
            raise ValueError(f"method: must be 'ipopt' or 'sqpmethod', got {method!r}")
        n = check_int("n", n, 1)  # copies of u (-1 was a CasADi assertion, 0 an empty NLP)
        key = (n, bool(with_f2), method)
        with self._lock:
            if key not in self._solvers:
                self._solvers[key] = self._build_solver(n, bool(with_f2), method)
            return self._solvers[key]

    def _build_solver(self, n: int, with_f2: bool, method: str = "ipopt") -> casadi.Function:
        ca = _casadi()
        U = self._sym.sym("U", 2 * n)
        P = self._sym.sym("P", self.n_param + 3 * n)
        p = P[: self.n_param]
        obj = 0
        gs, f1s = [], []
        for c in range(n):
            u = U[2 * c : 2 * c + 2]
            a = P[self.n_param + 3 * c : self.n_param + 3 * c + 3]
            if with_f2:
                f1, f2, f2_log, g = self._fn(u, p)
                obj = obj + a[0] * f1 + a[1] * f2 + a[2] * f2_log
            else:
                f1, g = self._fn_f1(u, p)
                obj = obj + a[0] * f1
            gs.append(g)
            f1s.append(f1)
        nlp = {"x": U, "p": P, "f": obj, "g": ca.vertcat(*gs, *f1s)}
        if method == "sqpmethod":
            opts = {**SQP_OPTIONS, **self.sqp_options}
            if not with_f2:
                opts["hessian_approximation"] = "exact"
            return ca.nlpsol(
                f"step_sqp_{self.objective}_{n}_{int(with_f2)}", "sqpmethod", nlp, opts
            )
        opts = _nlpsol_options(self.ipopt_options)
        if not with_f2:
            opts["ipopt.hessian_approximation"] = "exact"
        return _nlpsol(f"step_{self.objective}_{n}_{int(with_f2)}", nlp, opts)

    def __getstate__(self) -> dict[str, Any]:
        # CasADi objects are rebuilt on unpickling; the model is fully defined by these
        return {
            "scenario": self.scenario,
            "objective": self.objective,
            "ipopt_options": self.ipopt_options,
            "separation_cap": self.separation_cap,
            "sqp_options": self.sqp_options,
            "j_cap": self.j_cap,
            "series_tol": self.series_tol,
            "p_max": self.p_max,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state)  # type: ignore[misc]  # rebuilds the CasADi objects


@dataclass
class _Solve:
    """One IPOPT call: final iterate per copy, multipliers, status and cost."""

    X: np.ndarray  # (n, 2), clipped to the bounds
    lam_x: np.ndarray  # (n, 2)
    lam_g: np.ndarray  # (n, 2): barrier row, f1 <= eps row
    status: str
    success: bool
    iterations: int
    n_evals: int
    time: float
    sqp_retried: bool = False  # solver="sqp": SQP did not succeed, so IPOPT solved it again
    sqp_status: str | None = None  # solver="sqp": SQP's own return status (None: no SQP call)
    complementarity: float = 0.0  # `_complementarity` of the call's point and multipliers
    objective: float = math.nan  # the NLP's objective value at the returned point


# ---------------------------------------------------------------------------------- planner
class GradientPlanner:
    """IPOPT on each step problem: weighted sum or epsilon-constraint front (issue 5).

    ``objective``: ``separation``/``moo2`` (default), ``mmd``/``moo1`` or ``fisher``/``moo3``.

    ``method="weighted"``: min w1 (f1 - f1*)/(f1^N - f1*) + w2 (f2 - f2*)/(f2^N - f2*), the
    weighted sum of objectives normalised by a payoff table: f* the ideal point, f^N the
    nadir (the other objective's value at each single-objective minimiser). With
    ``normalization="grid"`` (default) the payoff table is that of the feasible points of a
    ``norm_grid`` x ``norm_grid`` numpy grid (one IPOPT call per step); with ``"payoff"``
    it is solved by IPOPT (min f1, then min f2 as log f2, each multi-start: two more calls
    per step, ~2.5x the time). A range below ``DEGENERATE_RTOL`` max(1, |f*|) (a front that
    is one point in that objective) is replaced by max(1, |f*|). The control is the best
    feasible copy (numpy-evaluated) of the weighted solve; copies within ``TIE_RTOL`` of
    the best (e.g. a mirror pair of optima) are settled by the least |turn rate|, then the
    right turn (`_pick`), not by rounding.

    ``method="epsilon"``: the IPOPT payoff table, then min f2 (as log f2 for MOO1/MOO2)
    s.t. f1 <= eps for ``n_epsilon`` - 1 values of eps from f1^N down to just above f1*
    (the last one gives the lexicographic end of the front), each warm-started from the
    previous eps's solution (and, as a second copy, from the f1 minimiser, which is
    feasible for every eps); gaps of the front wider than ``max_gap`` (in payoff-normalised
    units) get extra eps values by bisection (up to ``n_refine``). The points are evaluated
    with the numpy model, filtered by pymoo's NDS, and the control is picked by
    ``decision`` (TOPSIS-CRITIC by default).

    Starts: ``starts`` spread starts in turn rate (an int: evenly inside the bounds at mid
    speed; or a sequence of turn rates [rad/s] inside ``turn_rate_bounds``, checked at the
    first plan) plus, with ``warm_start``, the previous
    step's solution of the same role (its point; its multipliers are passed too, but IPOPT
    reads them only with ``ipopt_options={"warm_start_init_point": "yes"}``, which is not
    the default; ``solver="sqp"``'s SQP always starts from them). All copies go into one
    IPOPT call (separable objective, block-diagonal KKT system); a call that IPOPT ends in
    `COPY_RETRY_STATUSES` (one copy whose start cannot reach the barrier's feasible set ends
    the whole call, the others unconverged) is solved again copy by copy, and the copies that
    succeed alone are its result (one entry of ``statuses``, the calls' costs summed).

    ``solver="sqp"``: each NLP call goes first to CasADi's SQP (``sqpmethod`` with its active-set QP
    solver qrqp, `SQP_OPTIONS`, the exact Hessian or, where IPOPT uses it and on MOO3, L-BFGS;
    the same ``max_iter`` and ``tol``), and again to IPOPT, from the same starts, when SQP does not
    return "Solve_Succeeded", or returns it at a point whose multipliers and constraints are not
    complementary (`SQP_COMPLEMENTARITY_TOL`: no KKT point; ``sqp_statuses`` then says
    `NOT_COMPLEMENTARY`) (``Plan.info["sqp_retries"]``; the time, iterations and evaluations
    are both calls'; ``statuses`` holds the status of the call whose result is used, SQP's or,
    after a retry, IPOPT's, and ``sqp_statuses`` SQP's own). IPOPT's ``max_iter``, ``tol`` and
    L-BFGS (``ipopt_options``' included) are SQP's too; IPOPT's other options are not (nor, on
    MOO3, ``hessian_approximation="exact"``: SQP keeps L-BFGS there). ``sqp_hessian``
    (``"exact"`` or ``"limited-memory"``; only with ``solver="sqp"``) sets SQP's Hessian
    instead of that rule (the min-f1 payoff calls keep the exact one). It pays
    off on MOO2: on the 300-step paper loop's step problems (without warm multipliers), SQP is
    ~9x cheaper per call than IPOPT, retries 13 of 300 (1 a false success), and its best copy
    is never worse than a 201 x 201 grid's best by more than IPOPT's 6e-8 in the weighted
    value; in the loop itself it is 2.4-3.2x cheaper per step (four runs) and retries 13
    (``python benchmarks/casadi_solvers.py``). On MOO3, where with the exact Hessian SQP
    stalls on 3/4 of the calls (and, with the IPOPT retries, is slower than IPOPT alone),
    L-BFGS makes it ~5.5x cheaper per call and ~2.3x per step (the median of 5 alternating
    loops each), with 11 retries in the loop; its best copy is never worse than IPOPT's by
    more than 1e-9 (before the complementarity check, a false success was 1.1e-3 worse, taken
    for a local optimum). On MOO1 (L-BFGS, as IPOPT) it is slower.
    Its controls are other optima or the same ones to its tolerance, so the runs differ from
    IPOPT's. ``Plan.n_evals`` counts the solver calls' evaluations of the objective value (each
    over all copies of the call): IPOPT's ``n_call_nlp_f`` and SQP's ``n_call_nlp_fg``, which
    evaluates the constraints with it (IPOPT counts its ``g`` calls apart, as many); neither
    count includes the derivative calls (IPOPT's ``grad_f``, SQP's ``jac_fg``) or the numpy
    grid's points.

    Every IPOPT call whose status is not in ``SUCCESS_STATUSES`` counts as a failure and
    is recovered from. ``weighted``: the best feasible point (in the weighted objective)
    among every copy's final iterate, the payoff minimisers and a ``fallback_grid`` x
    ``fallback_grid`` numpy grid. ``epsilon``: a failed eps solve's feasible iterates still
    enter the front (candidates the decision rule may pick), an infeasible one is dropped;
    an empty front falls back to the grid's feasible first front. A payoff minimiser that
    no copy of a successful IPOPT call reached feasibly comes from the grid.
    ``Plan.info`` holds ``solver_failures``, ``statuses``, ``solve_times``, ``iterations``,
    ``ipopt_time`` (all solver calls' time, SQP's too), ``sqp_retries`` (and with
    ``solver="sqp"`` ``sqp_statuses``), ``fallback`` (None, "iterate" or "grid") and, for
    ``weighted``, the payoff table ``payoff_F``; the planner keeps running totals in ``stats``.
    """

    def __init__(
        self,
        objective: str = "separation",
        method: str = "weighted",
        starts: int | Sequence[float] = 2,
        warm_start: bool = True,
        weights: tuple[float, float] = (0.5, 0.5),
        n_epsilon: int = 20,
        max_gap: float = 0.03,
        n_refine: int = 60,
        decision: DecisionMaking | None = None,
        max_iter: int = 100,
        tol: float = 1e-8,
        fallback_grid: int = 21,
        normalization: str = "grid",
        norm_grid: int = 11,
        ipopt_options: dict[str, Any] | None = None,
        solver: str = "ipopt",
        sqp_hessian: str | None = None,
    ) -> None:
        objective = resolve_objective(objective)
        if solver not in SOLVERS:
            raise ValueError(f"solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
        if sqp_hessian is not None and sqp_hessian not in SQP_HESSIANS:
            raise ValueError(
                f"sqp_hessian: must be one of {', '.join(SQP_HESSIANS)} (or None: by objective), "
                f"got {sqp_hessian!r}"
            )
        if sqp_hessian is not None and solver != "sqp":
            raise ValueError(f"sqp_hessian: only with solver='sqp', got solver={solver!r}")
        if method not in ("weighted", "epsilon"):
            raise ValueError(f"method: must be 'weighted' or 'epsilon', got {method!r}")
        if isinstance(starts, np.ndarray) and starts.ndim == 1:
            starts = starts.tolist()  # a numpy vector of turn rates is a sequence too
        if isinstance(starts, bool) or not (
            (isinstance(starts, int | np.integer) and 0 <= starts <= 64)
            or (
                isinstance(starts, Sequence)
                and not isinstance(starts, str | bytes)
                and all(_is_number(s) and math.isfinite(s) for s in starts)
            )
        ):
            raise ValueError(
                f"starts: must be an integer in [0, 64] or a sequence of turn "
                f"rates [rad/s], got {starts!r}"
            )
        # () with no warm start has no start either (each step then started from the middle
        # of the box without a word, where starts=0 is refused)
        n_starts = starts if isinstance(starts, int | np.integer) else len(starts)
        if n_starts == 0 and not warm_start:
            raise ValueError(
                "starts: need at least one start (starts >= 1, a non-empty sequence of turn "
                f"rates, or warm_start), got {starts!r}"
            )
        try:
            w = np.asarray(weights, dtype=float)
        except (TypeError, ValueError):
            w = np.full(0, np.nan)  # e.g. "ab": numpy's message names no argument
        if w.shape != (2,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError(f"weights: expected two non-negative numbers, got {weights!r}")
        if not (is_integer(n_epsilon) and 2 <= n_epsilon <= 10_000):
            raise ValueError(f"n_epsilon: must be an integer in [2, 10000], got {n_epsilon!r}")
        if not (is_integer(max_iter) and max_iter >= 1):
            raise ValueError(f"max_iter: must be an integer >= 1, got {max_iter!r}")
        try:
            tol = check_real("tol", tol, 0.0, low_open=True)
        except TypeError as exc:
            raise ValueError(str(exc)) from None
        if not (_is_number(max_gap) and max_gap > 0):  # inf allowed: no bisection
            raise ValueError(f"max_gap: must be a number > 0 (inf: no bisection), got {max_gap!r}")
        if not (is_integer(fallback_grid) and 2 <= fallback_grid <= 1001):
            raise ValueError(
                f"fallback_grid: must be an integer in [2, 1001], got {fallback_grid!r}"
            )
        if normalization not in ("grid", "payoff"):
            raise ValueError(f"normalization: must be 'grid' or 'payoff', got {normalization!r}")
        if not (is_integer(norm_grid) and 2 <= norm_grid <= 1001):
            raise ValueError(f"norm_grid: must be an integer in [2, 1001], got {norm_grid!r}")
        if not (is_integer(n_refine) and n_refine >= 0):
            raise ValueError(f"n_refine: must be an integer >= 0, got {n_refine!r}")
        if ipopt_options is not None and not isinstance(ipopt_options, dict):
            raise ValueError(f"ipopt_options: must be a dict, got {ipopt_options!r}")
        for key in ipopt_options or {}:
            if not isinstance(key, str):
                raise ValueError(f"ipopt_options: option names must be strings, got {key!r}")
        if "error_on_fail" in (ipopt_options or {}):
            # True turned every failed call into a CasADi RuntimeError out of plan()
            raise ValueError(
                "ipopt_options: error_on_fail is the planner's own (False): a failed solver "
                "call is counted (Plan.info['solver_failures']) and recovered from, not raised"
            )
        for key, value in (ipopt_options or {}).items():
            # ipopt_options' max_iter and tol replace the planner's (SQP's too), so they obey
            # the same rules: IPOPT took max_iter=True (1), 2.5 (2) or 0, and tol=nan, without
            # a word, and every solve of the planner then failed
            if not isinstance(value, numbers.Real | np.bool_):
                continue  # a string etc.: IPOPT's own refusal (the probe) says why
            name = key.removeprefix("ipopt.")
            if name == "max_iter" and not (is_integer(value) and float(value) >= 1):
                raise ValueError(
                    f"ipopt_options: {key} must be an integer >= 1 (as max_iter), got {value!r}"
                )
            if name == "tol" and (
                isinstance(value, bool | np.bool_)
                or not (math.isfinite(float(value)) and float(value) > 0)
            ):
                raise ValueError(
                    f"ipopt_options: {key} must be a finite number > 0 (as tol), got {value!r}"
                )
        if ipopt_options:  # max_iter and tol are checked above
            _check_ipopt_options({"max_iter": max_iter, "tol": tol, **ipopt_options})
        self.objective = objective
        self.method = method
        self.starts = (
            int(starts) if isinstance(starts, int | np.integer) else tuple(float(s) for s in starts)
        )
        self.warm_start = check_bool("warm_start", warm_start)
        self.weights = (float(w[0]), float(w[1]))
        self.n_epsilon = int(n_epsilon)
        self.max_gap = float(max_gap)
        self.n_refine = int(n_refine)
        self.decision = _decision(decision)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.fallback_grid = int(fallback_grid)
        self.normalization = normalization
        self.norm_grid = int(norm_grid)
        self.ipopt_options = dict(ipopt_options or {})
        self.solver = solver
        self.sqp_hessian = sqp_hessian
        self._model: StepModel | None = None
        self._warm: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.stats = {"steps": 0, "solves": 0, "failures": 0, "fallbacks": 0, "sqp_retries": 0}
        self._lock = threading.Lock()  # plan() calls from several threads take turns

    def __repr__(self) -> str:
        return settings_repr(self)

    def describe(self) -> dict[str, Any]:
        """A JSON-able description for the run record."""
        return {
            "planner": "gradient",
            "solver": self.solver,
            "objective": self.objective,
            "method": self.method,
            "starts": self.starts if isinstance(self.starts, int) else list(self.starts),
            "warm_start": self.warm_start,
            "weights": list(self.weights),
            "n_epsilon": self.n_epsilon,
            "max_gap": self.max_gap,
            "n_refine": self.n_refine,
            **decision_record(self.decision),
            "max_iter": self.max_iter,
            "tol": self.tol,
            "fallback_grid": self.fallback_grid,
            "normalization": self.normalization,
            "norm_grid": self.norm_grid,
            "ipopt_options": dict(self.ipopt_options),
            # solver="sqp": the Hessian SQP takes (sqp_hessian, or by default L-BFGS on MOO3
            # whatever IPOPT's), as the runs depend on it; a record without this key is
            # older: SQP's Hessian was IPOPT's
            **(
                {"sqp_hessian": self._solver_options()[1].get("hessian_approximation", "exact")}
                if self.solver == "sqp"
                else {}
            ),
        }

    def __getstate__(self) -> dict[str, Any]:
        # pickle, copy.copy and copy.deepcopy: CasADi solvers are rebuilt where the copy is
        # used (a copy shares none, so copies may plan in other threads), and a copy's
        # warm starts and stats are its own (copy.copy shared them)
        state = self.__dict__.copy()
        state["_model"] = None
        state["_warm"] = dict(self._warm)
        state["stats"] = dict(self.stats)
        del state["_lock"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        # a planner pickled before ``solver`` existed used IPOPT alone
        self.__dict__.setdefault("solver", "ipopt")
        self.__dict__.setdefault("sqp_hessian", None)  # and before sqp_hessian: by objective
        self.stats.setdefault("sqp_retries", 0)
        self._lock = threading.Lock()

    # -------------------------------------------------------------- building blocks
    def model(self, scenario: Scenario) -> StepModel:
        """The CasADi model for ``scenario`` (built on first use, rebuilt if it changes)."""
        if self._model is None or self._model.scenario != scenario:
            opts, sqp = self._solver_options()
            self._model = StepModel(scenario, self.objective, ipopt_options=opts, sqp_options=sqp)
        return self._model

    def _solver_options(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """IPOPT's options (the planner's, then ``ipopt_options``) and SQP's limits and Hessian."""
        opts: dict[str, Any] = {"max_iter": self.max_iter, "tol": self.tol}
        if self.objective == "mmd":
            # the exact Hessian of the 15k-term kernel sum costs ~4x its gradient, and
            # L-BFGS reaches the same optima in ~1.5x the iterations: 3x faster overall
            opts["hessian_approximation"] = "limited-memory"
        opts.update(self.ipopt_options)
        # SQP's limits and Hessian are IPOPT's as the solver gets them (ipopt_options'
        # max_iter, tol, hessian_approximation included, with or without "ipopt.")
        eff = _nlpsol_options(opts)
        tol = float(eff["ipopt.tol"])
        sqp: dict[str, Any] = {"max_iter": int(eff["ipopt.max_iter"]), "tol_pr": tol, "tol_du": tol}
        if (
            eff.get("ipopt.hessian_approximation") == "limited-memory"  # as IPOPT's: MOO1
            or self.objective == "fisher"
        ):
            # MOO3: with the exact Hessian (indefinite) qrqp's steps stall, and SQP ends
            # in "Search_Direction_Becomes_Too_Small" on ~3/4 of the loop's calls; with
            # L-BFGS it succeeds on 287 of 300 (benchmarks/casadi_solvers.py)
            sqp["hessian_approximation"] = "limited-memory"
        if self.sqp_hessian is not None:  # the user's choice over the rule above
            sqp["hessian_approximation"] = self.sqp_hessian
        return opts, sqp

    def spread_starts(self, scenario: Scenario) -> np.ndarray:
        """The spread starts (k, 2): mid speed, turn rates inside the bounds."""
        lo, hi = scenario.turn_rate_bounds
        if isinstance(self.starts, int | np.integer):
            k = int(self.starts)
            w = lo + (hi - lo) * (np.arange(k) + 0.5) / k if k else np.empty(0)
        else:
            w = np.asarray(self.starts, dtype=float)
            tol = 1e-9 * max(1.0, hi - lo)
            bad = (w < lo - tol) | (w > hi + tol)
            if bad.any():
                # clipped without a word, a start given in degrees would sit on a bound
                raise ValueError(
                    f"starts: turn rate {float(w[bad][0])!r} rad/s is outside the scenario's "
                    f"turn_rate_bounds [{lo:.6g}, {hi:.6g}] rad/s"
                )
            w = np.clip(w, lo, hi)
        V = np.full(len(w), 0.5 * sum(scenario.speed_bounds))
        return np.column_stack([V, w])

    def solve(
        self,
        model: StepModel,
        params: ArrayLike,
        X0: np.ndarray,
        a: ArrayLike,
        eps: ArrayLike | None = None,
        lam_x0: ArrayLike | None = None,
        lam_g0: ArrayLike | None = None,
        with_f2: bool = True,
    ) -> _Solve:
        """One NLP call over the copies X0 (n, 2) with weights a (n, 3), f1 <= eps (n,): IPOPT,
        or with ``solver="sqp"`` SQP first and IPOPT from the same starts where SQP does not
        return "Solve_Succeeded" at a complementary point (`SQP_COMPLEMENTARITY_TOL`; the times,
        iterations and evaluations of both are summed)."""
        sc = model.scenario
        n = len(X0)
        ub_f1 = np.full(n, np.inf) if eps is None else np.asarray(eps, dtype=float)
        args = {
            "x0": np.clip(X0, sc.xl, sc.xu).ravel(),
            "p": np.concatenate([params, np.asarray(a, dtype=float).ravel()]),
            "lbx": np.tile(sc.xl, n),
            "ubx": np.tile(sc.xu, n),
            "lbg": np.concatenate([np.full(n, G_MARGIN), np.full(n, -np.inf)]),
            "ubg": np.concatenate([np.full(n, np.inf), ub_f1]),
        }
        if lam_x0 is not None:
            args["lam_x0"] = np.asarray(lam_x0).ravel()
        if lam_g0 is not None:
            args["lam_g0"] = np.asarray(lam_g0).T.ravel()
        if self.solver == "sqp":
            first = self._call(model, model.solver(n, with_f2, "sqpmethod"), args, n, True)
            first.sqp_status = first.status
            if first.status == "Solve_Succeeded":
                tol = SQP_COMPLEMENTARITY_TOL * max(1.0, abs(first.objective))
                if first.complementarity <= tol:
                    return first
                # qrqp (error_on_fail off) can hand back a QP answer whose multipliers name
                # bounds that are not active; SQP then says "Solve_Succeeded" at a point that
                # is no KKT point (a slope, not an optimum): IPOPT solves it again
                first.sqp_status = NOT_COMPLEMENTARY
            res = self._ipopt(model, args, n, with_f2)
            res.time += first.time
            res.iterations += first.iterations
            res.n_evals += first.n_evals
            res.sqp_retried = True
            res.sqp_status = first.sqp_status
            return res
        return self._ipopt(model, args, n, with_f2)

    def _ipopt(self, model: StepModel, args: dict[str, Any], n: int, with_f2: bool) -> _Solve:
        """IPOPT on the n copies of ``args``; a call that ends in `COPY_RETRY_STATUSES` is
        solved again copy by copy, and the copies that succeed alone are its result (their
        times, iterations and evaluations, and the first call's, summed; none succeeding:
        the first call's failure, its cost included)."""
        res = self._call(model, model.solver(n, with_f2), args, n)
        if n == 1 or res.status not in COPY_RETRY_STATUSES:
            return res
        # one copy whose start IPOPT cannot bring to the barrier's feasible set (its
        # restoration ends in a local infeasibility) ends the whole call there, the others
        # unconverged: with 4 spread starts 3 of 60 random MOO2 steps fell back to the grid
        S1 = model.solver(1, with_f2)
        parts = [self._call(model, S1, _one_copy(args, n, c, model.n_param), 1) for c in range(n)]
        good = [r for r in parts if r.success]
        spent = [res, *parts]
        if not good:
            ok = res
        else:
            ok = _Solve(
                X=np.concatenate([r.X for r in good]),
                lam_x=np.concatenate([r.lam_x for r in good]),
                lam_g=np.concatenate([r.lam_g for r in good]),
                status=(
                    "Solve_Succeeded"
                    if all(r.status == "Solve_Succeeded" for r in good)
                    else "Solved_To_Acceptable_Level"
                ),
                success=True,
                iterations=0,
                n_evals=0,
                time=0.0,
                objective=float(sum(r.objective for r in good)),
            )
        ok.time = float(sum(r.time for r in spent))
        ok.iterations = int(sum(r.iterations for r in spent))
        ok.n_evals = int(sum(r.n_evals for r in spent))
        return ok

    @staticmethod
    def _call(
        model: StepModel, S: Any, args: dict[str, Any], n: int, check_kkt: bool = False
    ) -> _Solve:
        """One call of the solver ``S`` (an nlpsol of ``model``) on ``args``; with
        ``check_kkt`` (SQP's calls) its point's `_complementarity` too (else 0)."""
        sc = model.scenario
        with model._lock:  # see StepModel: one call of a solver at a time
            t0 = time.perf_counter()
            r = S(**args)
            elapsed = time.perf_counter() - t0
            st = S.stats()
        status = str(st.get("return_status", "unknown"))
        X = np.clip(np.asarray(r["x"]).reshape(n, 2), sc.xl, sc.xu)
        lam_g = np.asarray(r["lam_g"]).ravel()
        f = np.asarray(r["f"], dtype=float).ravel()
        return _Solve(
            X=X,
            lam_x=np.asarray(r["lam_x"]).reshape(n, 2),
            lam_g=np.column_stack([lam_g[:n], lam_g[n:]]),
            status=status,
            success=status in SUCCESS_STATUSES,
            iterations=int(st.get("iter_count", 0)),
            n_evals=int(st.get("n_call_nlp_f", st.get("n_call_nlp_fg", 0))),  # IPOPT, SQP
            time=elapsed,
            complementarity=_complementarity(r, args) if check_kkt else 0.0,
            objective=float(f[0]) if f.size else math.nan,
        )

    def _starts(self, role: str, scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Starts of one role: the warm start (with multipliers) first, then the spread."""
        spread = self.spread_starts(scenario)
        if len(spread) == 0 and not (self.warm_start and role in self._warm):
            spread = 0.5 * (scenario.xl + scenario.xu)[None, :]  # first step, starts=0
        X0, lx, lg = [spread], [np.zeros_like(spread)], [np.zeros((len(spread), 2))]
        if self.warm_start and role in self._warm:
            wx, wlx, wlg = self._warm[role]
            X0.insert(0, wx[None, :])
            lx.insert(0, wlx[None, :])
            lg.insert(0, wlg[None, :])
        return np.concatenate(X0), np.concatenate(lx), np.concatenate(lg)

    def _remember(self, role: str, res: _Solve, i: int) -> None:
        if res.success:
            self._warm[role] = (res.X[i].copy(), res.lam_x[i].copy(), res.lam_g[i].copy())

    @staticmethod
    def _f_scale(values: np.ndarray) -> float:
        """A positive scale of an objective from its values at the starts (IPOPT scaling)."""
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            return 1.0
        return float(max(v.max() - v.min(), 1e-3 * max(1.0, np.abs(v).max()), 1e-12))

    def payoff(
        self, problem: StepProblem, log: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Payoff table: (X (2, 2) minimisers of f1 and f2, F (2, 2)), plus all iterates.

        Two IPOPT calls (min f1; min f2, as log f2 for MOO1/MOO2), each over the warm start
        and the spread starts. A call that fails (status not in ``SUCCESS_STATUSES``) and
        infeasible copies are skipped; a minimiser that no copy of a successful call
        reached feasibly is taken from the fallback grid. Near-ties are settled by `_pick`.
        """
        model = self.model(problem.scenario)
        params = model.params(problem)
        Xp, Fp = np.empty((2, 2)), np.empty((2, 2))
        iterates = []
        for j, role in enumerate(("f1", "f2")):
            X0, lx, lg = self._starts(role, problem.scenario)
            a = np.zeros((len(X0), 3))
            if j == 0:
                a[:, 0] = 1.0 / self._f_scale(_evaluate(problem, X0)[0][:, 0])
            else:
                a[:, 2] = (
                    1.0
                    if self.objective != "fisher"
                    else 1.0 / self._f_scale(_evaluate(problem, X0)[0][:, 1])
                )
            res = self.solve(model, params, X0, a, lam_x0=lx, lam_g0=lg, with_f2=j == 1)
            self._log(log, res)
            iterates.append(res.X)
            F, G = _evaluate(problem, res.X)
            ok = (G[:, 0] <= 0.0) & res.success  # a failed call's iterates are no minimisers
            if not ok.any():
                Xg, Fg, _ = self._grid(problem)
                i = _pick(Xg, Fg[:, j], Fg[:, 1 - j])
                Xp[j], Fp[j] = Xg[i], Fg[i]
                log["fallback"] = log["fallback"] or "grid"
                continue
            cand = np.flatnonzero(ok)
            # lexicographic: best in objective j, ties broken by the other objective
            i = int(cand[_pick(res.X[cand], F[cand, j], F[cand, 1 - j])])
            Xp[j], Fp[j] = res.X[i], F[i]
            self._remember(role, res, i)
        return Xp, Fp, iterates

    def _grid(self, problem: StepProblem) -> tuple[np.ndarray, np.ndarray, bool]:
        """Feasible first front of the fallback grid (numpy model)."""
        X = control_grid(problem.scenario, self.fallback_grid)
        F, G = _evaluate(problem, X)
        return feasible_front(X, F, G)

    def _log(self, log: dict[str, Any], res: _Solve) -> None:
        log["statuses"].append(res.status)
        log["solve_times"].append(res.time)
        log["iterations"].append(res.iterations)
        log["n_evals"] += res.n_evals
        log["sqp_retries"] += res.sqp_retried
        if res.sqp_status is not None:  # solver="sqp", whose logs have the list
            log["sqp_statuses"].append(res.sqp_status)
        if not res.success:
            log["solver_failures"] += 1

    @staticmethod
    def normalisation(Fp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ideal point and (floored) range of a payoff table F (2, 2): row j minimises f_j."""
        ideal = np.array([Fp[0, 0], Fp[1, 1]])
        nadir = np.array([Fp[1, 0], Fp[0, 1]])
        scale = np.maximum(1.0, np.abs(ideal))
        span = nadir - ideal
        # a degenerate range (both minimisers agree in f_j to IPOPT's tolerance: the front
        # is one point in that objective) would blow the weights up; scale by |f*_j| then.
        # MOO3's f2 can span only ~1e-7 |f2| along a real front, hence the small threshold
        return ideal, np.where(span > DEGENERATE_RTOL * scale, span, scale)

    def weighted_value(self, F: ArrayLike, ideal: ArrayLike, span: np.ndarray) -> np.ndarray:
        """sum_j w_j (f_j - f*_j) / span_j for F (n, 2)."""
        return ((np.atleast_2d(F) - ideal) / span) @ np.asarray(self.weights)

    def weighted_solve(
        self,
        problem: StepProblem,
        X0: np.ndarray,
        ideal: ArrayLike,
        span: np.ndarray,
        lam_x0: ArrayLike | None = None,
        lam_g0: ArrayLike | None = None,
    ) -> _Solve:
        """One IPOPT call of the weighted scalarisation from the copies X0 (n, 2)."""
        model = self.model(problem.scenario)
        a = np.zeros((len(X0), 3))
        a[:, 0] = self.weights[0] / span[0]
        a[:, 1] = self.weights[1] / span[1]
        return self.solve(model, model.params(problem), X0, a, lam_x0=lam_x0, lam_g0=lam_g0)

    # -------------------------------------------------------------- plan
    def _new_log(self) -> dict[str, Any]:
        log: dict[str, Any] = {
            "solver_failures": 0,
            "statuses": [],
            "solve_times": [],
            "iterations": [],
            "n_evals": 0,
            "sqp_retries": 0,
            "fallback": None,
        }
        if self.solver == "sqp":
            log["sqp_statuses"] = []  # SQP's own status of each call (statuses: the used one's)
        return log

    def plan(self, state: StepState) -> Plan:
        """Solve the step problem of ``state`` with IPOPT and return the control.

        Calls from several threads on one planner take turns (one CasADi solver must not
        run twice at once); which thread's step a warm start comes from then depends on
        their order, so give each thread its own planner (or a copy) for reproducible runs.
        """
        with self._lock:
            return self._plan(state)

    def _plan(self, state: StepState) -> Plan:
        if state.k == 0:
            self._warm = {}  # a new run: no previous step to warm-start from
        problem = state.problem(self.objective)
        log = self._new_log()
        if self.method == "weighted":
            plan = self._plan_weighted(problem, log)
        else:
            plan = self._plan_epsilon(problem, log)
        log["ipopt_time"] = float(sum(log["solve_times"]))
        plan.info.update(log)
        self.stats["steps"] += 1
        self.stats["solves"] += len(log["statuses"])
        self.stats["failures"] += log["solver_failures"]
        self.stats["fallbacks"] += log["fallback"] is not None
        self.stats["sqp_retries"] += log["sqp_retries"]
        return plan

    def grid_payoff(
        self, problem: StepProblem, n: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Payoff table of an n x n numpy grid: lexicographic minimisers of f1 and f2.

        Rows as ``payoff``: (X (2, 2), F (2, 2)), row j the feasible grid point that is best
        in f_j (ties by the other objective); all grid points if none is feasible.
        """
        X = control_grid(problem.scenario, n or self.norm_grid)
        F, G = _evaluate(problem, X)
        feas = G[:, 0] <= 0.0
        if feas.any():
            X, F = X[feas], F[feas]
        i1 = _pick(X, F[:, 0], F[:, 1])
        i2 = _pick(X, F[:, 1], F[:, 0])
        return X[[i1, i2]], F[[i1, i2]]

    def _plan_weighted(self, problem: StepProblem, log: dict[str, Any]) -> Plan:
        if self.normalization == "payoff":
            Xp, Fp, iterates = self.payoff(problem, log)
        else:
            Xp, Fp = self.grid_payoff(problem)
            iterates = []
        ideal, span = self.normalisation(Fp)
        X0, lx, lg = self._starts("weighted", problem.scenario)
        res = self.weighted_solve(problem, X0, ideal, span, lx, lg)
        self._log(log, res)
        F, G = _evaluate(problem, res.X)
        feas = G[:, 0] <= 0.0
        J = self.weighted_value(F, ideal, span)
        info = {"payoff_F": Fp}
        if res.success and feas.any():
            cand = np.flatnonzero(feas)
            i = int(cand[_pick(res.X[cand], J[cand])])
            self._remember("weighted", res, i)
            u, f = res.X[i], F[i]
        else:
            # recover: the best feasible point among the step's IPOPT iterates, the payoff
            # minimisers and the coarse fallback grid (numpy-evaluated)
            Xg = control_grid(problem.scenario, self.fallback_grid)
            Xa = np.concatenate([res.X, Xp, *iterates, Xg])
            Fa, Ga = _evaluate(problem, Xa)
            ok = Ga[:, 0] <= 0.0
            if ok.any():
                Ja = self.weighted_value(Fa, ideal, span)
                cand = np.flatnonzero(ok)
                i = int(cand[_pick(Xa[cand], Ja[cand])])
                log["fallback"] = "grid" if i >= len(Xa) - len(Xg) else "iterate"
                u, f = Xa[i], Fa[i]
            else:
                # nothing feasible anywhere: the least violating grid point, flagged
                i = int(np.argmin(Ga[:, 0]))
                log["fallback"] = "grid"
                return _make_plan(
                    problem, Xa[[i]], Fa[[i]], False, self.decision, log["n_evals"], info
                )
        return _make_plan(
            problem, u[None, :].copy(), f[None, :].copy(), True, self.decision, log["n_evals"], info
        )

    def epsilon_points(
        self, problem: StepProblem, log: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray]:
        """All epsilon-constraint solutions of the step (X, F numpy-evaluated, feasible)."""
        model = self.model(problem.scenario)
        params = model.params(problem)
        Xp, Fp, _ = self.payoff(problem, log)
        ideal, span = self.normalisation(Fp)
        a2 = (
            np.array([0.0, 0.0, 1.0])
            if self.objective != "fisher"
            else np.array([0.0, 0.0, 1.0 / span[1]])
        )
        pts_X, pts_F = [Xp[0], Xp[1]], [Fp[0], Fp[1]]
        lo, hi = Fp[0, 0], Fp[1, 0]

        def eps_solve(eps: float, X0: np.ndarray) -> np.ndarray:
            res = self.solve(
                model, params, X0, np.tile(a2, (len(X0), 1)), eps=np.full(len(X0), eps)
            )
            self._log(log, res)
            F, G = _evaluate(problem, res.X)
            # a point may exceed eps by IPOPT's tolerance; keep any feasible one (NDS later)
            ok = G[:, 0] <= 0.0
            if ok.any():
                cand = np.flatnonzero(ok)
                i = int(cand[_pick(res.X[cand], F[cand, 1], F[cand, 0])])
                pts_X.append(res.X[i])
                pts_F.append(F[i])
                return res.X[i]
            return X0[0]

        f2_lo, f2_hi = Fp[1, 1], Fp[0, 1]
        degenerate = (hi - lo <= DEGENERATE_RTOL * max(1.0, abs(lo))) or (
            f2_hi - f2_lo <= DEGENERATE_RTOL * max(1.0, abs(f2_lo))
        )
        if not degenerate:
            # the sweep from the f2 end to the f1 end, each solve warm-started from the
            # previous eps's solution, with the f1 minimiser (feasible for every eps) as a
            # second copy so that the sweep can change branch
            x = Xp[1]
            sweep = np.linspace(hi, lo, self.n_epsilon)[1:]
            # the last eps sits just above f1*: min f2 over the (near-)minimisers of f1, the
            # lexicographic end of the front ({f1 <= f1*} itself has no interior)
            sweep[-1] = lo + 1e-6 * (hi - lo)
            for eps in sweep:
                x = eps_solve(float(eps), np.stack([x, Xp[0]]))
            # bisection of the widest gaps (payoff-normalised) of the front so far, from
            # the gap's two end points
            tried: set[tuple[int, int]] = set()
            for _ in range(self.n_refine):
                Fa = np.array(pts_F)
                front = NonDominatedSorting().do(Fa, only_non_dominated_front=True)
                order = front[np.argsort(Fa[front, 0])]
                Fn = (Fa[order] - ideal) / span
                gaps = np.hypot(*np.diff(Fn, axis=0).T)
                gaps[[(int(order[j]), int(order[j + 1])) in tried for j in range(len(gaps))]] = 0.0
                if gaps.size == 0 or gaps.max() <= self.max_gap:
                    break
                j = int(np.argmax(gaps))
                a, b = int(order[j]), int(order[j + 1])
                tried.add((a, b))
                e = 0.5 * (Fa[a, 0] + Fa[b, 0])
                eps_solve(float(e), np.stack([pts_X[a], pts_X[b]]))
        return np.array(pts_X), np.array(pts_F)

    def _plan_epsilon(self, problem: StepProblem, log: dict[str, Any]) -> Plan:
        X, _ = self.epsilon_points(problem, log)
        F, G = _evaluate(problem, X)
        Xo, Fo, feasible = feasible_front(X, F, G)
        if not feasible:
            Xo, Fo, feasible = self._grid(problem)
            log["fallback"] = "grid"
        Fo_u, keep = np.unique(Fo, axis=0, return_index=True)
        Xo = Xo[keep]
        return _make_plan(problem, Xo, Fo_u, feasible, self.decision, log["n_evals"], {})


# ------------------------------------------------------------------- front quality etc.
def _problem_of(problem_or_state: StepProblem | StepState, objective: str) -> StepProblem:
    if isinstance(problem_or_state, StepProblem):
        return problem_or_state
    return problem_or_state.problem(resolve_objective(objective))


def _one_objective(objective: str | None, *sources: tuple[str, str | None]) -> str:
    """The step model named by ``objective`` and every (what, objective) source that has
    one, which must agree (a mismatch would solve one model and score another); MOO2
    ("separation") when nothing names one."""
    named = [(what, resolve_objective(o)) for what, o in sources if o is not None]
    if objective is not None:
        named.insert(0, ("objective", resolve_objective(objective)))
    for what, o in named[1:]:
        if o != named[0][1]:
            raise ValueError(
                f"objective: {named[0][0]} is {named[0][1]!r} but {what} is {o!r}; "
                "they must name the same step model"
            )
    return named[0][1] if named else "separation"


def _helper_planner(
    planner: GradientPlanner | None, planner_kwargs: dict[str, Any], **defaults: Any
) -> GradientPlanner:
    """``planner``, or a new ``GradientPlanner(**defaults, **planner_kwargs)`` without one; both
    is a ValueError (the settings given would be ignored for the planner's)."""
    if planner is None:
        return GradientPlanner(**defaults, **planner_kwargs)
    if planner_kwargs:
        raise ValueError(
            f"planner: given with settings {', '.join(sorted(planner_kwargs))}, which only a new "
            "planner takes and the given planner's would override; set them on the planner "
            "or leave the planner out"
        )
    return planner


@contextlib.contextmanager
def scratch_warm_starts(planner: GradientPlanner):
    """For the analysis helpers (`epsilon_front`, `front_quality`): inside, ``planner`` has no
    warm starts (each problem is solved on its own) and plans nothing else (its lock is
    held); after, its warm starts are as they were, so a planner lent to them plans its next
    step as if it had not been."""
    with planner._lock:
        saved = planner._warm
        planner._warm = {}
        try:
            yield planner
        finally:
            planner._warm = saved


def epsilon_front(
    problem_or_state: StepProblem | StepState,
    objective: str | None = None,
    planner: GradientPlanner | None = None,
    **planner_kwargs: Any,
) -> tuple[np.ndarray, np.ndarray]:
    """The epsilon-constraint Pareto front (X, F) of one step problem (feasible, NDS-filtered;
    both of shape (0, 2) where no point the solves and the fallback grid reach is feasible).

    ``planner`` (or a new ``GradientPlanner(objective, method="epsilon", **planner_kwargs)``;
    settings with a planner are a ValueError) provides the solver settings, and its warm
    starts are left as they were; F is evaluated with the numpy ``StepProblem``. The step
    model is the one ``objective``, the planner and a given ``StepProblem`` name (they must
    agree, else ValueError); MOO2 ("separation") when none does.
    """
    given = problem_or_state.objective if isinstance(problem_or_state, StepProblem) else None
    objective = _one_objective(
        objective,
        ("the planner's", None if planner is None else planner.objective),
        ("the StepProblem's", given),
    )
    planner = _helper_planner(planner, planner_kwargs, objective=objective, method="epsilon")
    problem = _problem_of(problem_or_state, objective)
    with scratch_warm_starts(planner):
        X, _ = planner.epsilon_points(problem, planner._new_log())
    F, G = _evaluate(problem, X)
    Xo, Fo, feasible = feasible_front(X, F, G)
    if not feasible:
        # feasible_front's least violating point is no front point: it was returned as one
        return np.empty((0, 2)), np.empty((0, 2))
    _, keep = np.unique(Fo, axis=0, return_index=True)
    return Xo[keep], Fo[keep]
