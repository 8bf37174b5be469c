"""Planners: given one step's state, return the control (and diagnostics).

``ParetoPlanner`` runs any registry algorithm on the step's ``StepProblem`` and picks the
control from the first front by a decision rule (TOPSIS-CRITIC by default);
``GridPlanner`` evaluates an exhaustive grid over the two controls (the reference).
The simulation knows planners only through the ``Planner`` protocol.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.algorithm import Algorithm
from pymoo.core.decision_making import DecisionMaking
from pymoo.core.population import Population
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from uavobs._checks import check_int, is_integer
from uavobs._plain import settings_repr
from uavobs.problems.step import MODEL_OBJECTIVE, StepProblem, resolve_objective
from uavobs.scenario import Scenario

__all__ = [
    "resolve_objective",
    "StepState",
    "Plan",
    "Planner",
    "ParetoPlanner",
    "ENGINES",
    "GridPlanner",
    "MODEL_OBJECTIVE",
    "control_grid",
    "feasible_front",
    "decision_record",
]


@dataclass(frozen=True, eq=False)  # == and hash by identity: fields hold arrays
class StepState:
    """What a planner knows at step k: p_k, theta_{k-1}, the estimate and its covariance.

    theta_{k-1} is the paper's name (eq. 1) for the heading before the control u_k, the
    ``heading`` field (= ``Run.headings[k]``, indexed by state like every state series).

    **[I-6]** (SPEC section 3) never the true target or the true bias: every prediction a
    planner makes is computed from the estimate (x̂_T, b̂), which is the same as planning
    on bias-corrected bearings Z_close = Z - b̂. A planner that wants another reading
    builds it from these fields; `simulate` gives the truth to the measurements only.

    ``samples_seed`` seeds the step's compound-eye common random numbers and
    ``algorithm_seed`` the optimizer; both come from the simulation's own streams.
    """

    scenario: Scenario
    k: int
    position: np.ndarray
    heading: float
    estimate: np.ndarray
    covariance: np.ndarray
    samples_seed: np.random.SeedSequence
    algorithm_seed: int

    def predicted_covariance(self) -> np.ndarray:
        """P + Qx: the covariance the next bearing is fused with (the EKF predicts first).

        Qx = diag(``scenario.state_process_noise``) [m², m², rad²]; equal to ``covariance``
        with the default Qx = 0.
        """
        return self.covariance + np.diag(self.scenario.state_process_noise)

    def problem(self, objective: str = "mmd", **kwargs: Any) -> StepProblem:
        """The step problem of this state for ``objective`` (mmd, separation, fisher).

        MOO3 (``"fisher"``) scores the information of the next bearing against the
        predicted covariance :meth:`predicted_covariance`, as the filter fuses it.
        """
        return StepProblem(
            self.scenario,
            self.position,
            self.heading,
            self.estimate[:2],
            covariance=self.predicted_covariance(),
            objective=objective,
            seed=self.samples_seed,
            bias_estimate=float(self.estimate[2]),
            **kwargs,
        )


@dataclass(eq=False)  # == is identity: fields hold arrays (== raised)
class Plan:
    """A planner's answer: the control and what it knows about it."""

    control: np.ndarray
    objectives: np.ndarray
    j_hat: float
    front_size: int
    feasible: bool
    front_X: np.ndarray = field(repr=False)
    front_F: np.ndarray = field(repr=False)
    n_evals: int = 0
    info: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Planner(Protocol):
    """Anything with ``plan(state) -> Plan`` and a ``describe() -> dict`` for the record."""

    def plan(self, state: StepState) -> Plan:
        """The control of one step: solve the step problem of ``state`` and pick."""
        ...

    def describe(self) -> dict[str, Any]:
        """A JSON-able description of the planner and its settings, for the run record."""
        ...


def _decision(decision):
    if decision is None:
        from uavobs.decision import TopsisCritic

        return TopsisCritic()
    if not callable(getattr(decision, "do", None)):
        raise TypeError(
            "decision: expected a pymoo DecisionMaking (an object whose do(F) returns the "
            f"index of the pick), got {decision!r}"
        )
    return decision


def decision_record(decision: DecisionMaking) -> dict[str, Any]:
    """The decision rule for a run record: its class under "decision" and its public settings
    under "decision_settings" (`uavobs._plain.plain`, one level: numbers, strings, numeric
    arrays such as PseudoWeights' ``weights``; an object setting by its class name)."""
    from uavobs._plain import plain

    described = plain(decision, depth=1)
    settings = (
        {k: v for k, v in described.items() if k != "<class>"}
        if isinstance(described, dict)
        else {}
    )
    return {"decision": type(decision).__name__, "decision_settings": settings}


def _pick(decision, F: np.ndarray) -> int:
    """The index ``decision.do(F)`` picks: an integer in [0, len(F)), or an integer array
    (pymoo's HighTradeoffPoints gives all its points) whose first entry is taken. None, an
    empty or boolean answer, a non-integer or an index outside the front is a ValueError
    naming the rule (a negative index or a mask read as 0/1 had picked a wrong point)."""
    if len(F) == 1:
        return 0
    idx = decision.do(F)
    arr = np.asarray(idx) if idx is not None else np.empty(0)
    name = type(decision).__name__
    if arr.size == 0:
        raise ValueError(
            f"decision: {name}.do(F) picked nothing ({idx!r}) on a front of {len(F)} points; "
            "it must return the index of one point"
        )
    first = arr.ravel()[0]
    if arr.dtype.kind not in "iu" or not 0 <= first < len(F):
        raise ValueError(
            f"decision: {name}.do(F) must return an integer index in [0, {len(F) - 1}] "
            f"(or an integer array, of which the first is taken), got {idx!r}"
        )
    return int(first)


def feasible_front(
    X: np.ndarray, F: np.ndarray, G: ArrayLike
) -> tuple[np.ndarray, np.ndarray, bool]:
    """First front of the feasible points of (X, F, G), or the least violating point."""
    cv = np.maximum(G, 0.0).sum(axis=1)
    feas = cv <= 0.0
    if not feas.any():
        i = int(np.argmin(cv))
        return X[[i]], F[[i]], False
    Xf, Ff = X[feas], F[feas]
    front = NonDominatedSorting().do(Ff, only_non_dominated_front=True)
    return Xf[front], Ff[front], True


def _finish(
    problem: StepProblem,
    X: np.ndarray,
    F: np.ndarray,
    feasible: bool,
    decision,
    n_evals: int,
    info: dict[str, Any],
    j_hat: Callable[[StepProblem, np.ndarray], float] | None = None,
) -> Plan:
    """Pick from the front (X, F) by ``decision``; record the pick's J-hat (``j_hat(problem, u)``,
    default the problem's own evaluator)."""
    i = _pick(decision, F)
    u = X[i].copy()
    jh = float(problem.j_hat(u[None, :])[0]) if j_hat is None else j_hat(problem, u)
    return Plan(
        control=u,
        objectives=F[i].copy(),
        j_hat=jh,
        front_size=len(F),
        feasible=feasible,
        front_X=X,
        front_F=F,
        n_evals=n_evals,
        info=info,
    )


ENGINES = ("auto", "pymoo", "arrays")
"""ParetoPlanner engines: "pymoo" runs the registry's pymoo ``Algorithm``; "arrays" runs
NCMOWOA's array engine (`uavobs.algorithms.ncmowoa.ncmowoa_arrays`, the same result);
"auto" takes "arrays" where it applies (NCMOWOA with options it supports), else "pymoo"."""

# NCMOWOA options the array engine takes; any other option (a callback, an explicit n_iter
# that decouples the a-schedule from the run length, ...) needs the pymoo Algorithm.
_ARRAY_OPTIONS = frozenset(
    {
        "spiral_q",
        "constrain_first_iteration",
        "eliminate_duplicates",
        "n_leaders",
        "leader_feasibility_first",
        "infeasible_leader",
        "crowding_func",
        "sampling",
    }
)


@dataclass(frozen=True)
class _Solution:
    """A finished step solve: final population, its optimum and the evaluations spent."""

    X: np.ndarray
    F: np.ndarray
    G: np.ndarray
    opt_X: np.ndarray | None
    opt_F: np.ndarray | None
    opt_G: np.ndarray | None
    opt_feasible: bool
    n_eval: int


def _direct_evaluate(problem: StepProblem):
    """F, G of a StepProblem by its vectorised model, or None to use ``problem.evaluate``.

    ``Problem.do`` is the model call plus the shape check that ``Problem.evaluate`` wraps
    in copies and dtype conversions (no-ops for the StepProblem's float64 arrays); the
    values are the same. Not used where a pymoo callback or NaN replacement is set.
    """
    if problem.callback is not None or problem.replace_nan_values_by is not None:
        return None

    def evaluate(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = problem.do(X, ["F", "G"])
        return out["F"], out["G"]

    return evaluate


#: pymoo algorithms whose runs pymoo 0.6.2 does not reproduce from the seed: CMOPSO's elite
#: archive truncates through ``SurvivalTruncation``, which calls its survival without the
#: algorithm's ``random_state`` (pymoo then draws from a fresh, unseeded generator)
_UNSEEDED = frozenset({"pymoo.algorithms.moo.cmopso.CMOPSO"})


#: pymoo algorithms that cannot run a constrained problem: their setup refuses one only by an
#: ``assert`` (an AssertionError deep in pymoo at the first step; under ``python -O`` they run
#: and ignore the constraint). By qualified name, so that no optional dependency (KGB needs
#: scikit-learn) is imported to check.
_UNCONSTRAINED_ONLY = frozenset(
    {
        "pymoo.algorithms.moo.moead.MOEAD",
        "pymoo.algorithms.moo.dnsga2.DNSGA2",
        "pymoo.algorithms.moo.kgb.KGB",
    }
)


def _listed_class(algorithm, names: frozenset[str]) -> str | None:
    """The name of the class in ``algorithm``'s MRO whose qualified name is in ``names``
    (`_UNCONSTRAINED_ONLY`, `_UNSEEDED`), or None."""
    for klass in type(algorithm).__mro__:
        if f"{klass.__module__}.{klass.__qualname__}" in names:
            return klass.__qualname__
    return None


def _own_termination(algorithm):
    """The termination an Algorithm instance was built with, or None; pymoo's defaults (NSGA2
    and GA set a convergence test with a safety cap) count as none, so the planner's Tp holds."""
    from pymoo.termination.default import DefaultTermination

    t = getattr(algorithm, "termination", None)
    return None if t is None or isinstance(t, DefaultTermination) else t


_PLANNERS_OWN = {
    "pop_size": "the planner's pop_size=",
    "termination": "the planner's n_iter= (the termination is ('n_gen', n_iter + 1))",
    "seed": "the step's algorithm_seed (StepState.algorithm_seed, from the run's seed)",
}
"""Keywords of the algorithm that `ParetoPlanner` sets itself, so ``algorithm_kwargs`` must
not: ``pop_size`` raised a TypeError at the first step, ``termination`` and ``seed`` were
silently replaced by the planner's."""


def _check_algorithm_kwargs(algorithm_kwargs: Any) -> None:
    """``algorithm_kwargs`` a dict (or None) of string keys, none of them `_PLANNERS_OWN`."""
    if algorithm_kwargs is None:
        return
    if not isinstance(algorithm_kwargs, dict):
        raise TypeError(
            "algorithm_kwargs: expected a dict of the algorithm's keyword options, got "
            f"{algorithm_kwargs!r}"
        )
    for key in algorithm_kwargs:
        if not isinstance(key, str):
            raise TypeError(f"algorithm_kwargs: option names must be strings, got {key!r}")
        if key in _PLANNERS_OWN:
            raise ValueError(
                f"algorithm_kwargs: {key} is set by the planner, from {_PLANNERS_OWN[key]}; "
                "leave it out of algorithm_kwargs"
            )


class ParetoPlanner:
    """Run a registry algorithm on each step problem and pick by ``decision``.

    ``algorithm`` is a registry name (ncmowoa, mopso, nsga2, moedo, nsga3, mopso_cd) or any
    pymoo ``Algorithm`` instance (e.g. ``SMSEMOA(pop_size=40)``), which is deep-copied for
    each step and keeps its own population size, options and termination if it has one
    (then ``pop_size`` and ``algorithm_kwargs`` must be left out, and ``n_iter`` too when
    the instance has a termination of its own; its callback object is shared by the
    copies); ``objective`` a StepProblem objective (mmd,
    separation, fisher) or a model name (moo1, moo2, moo3). Population and iterations come
    from the scenario (N, Tp) unless given, and so does NCMOWOA's spiral constant q
    (``scenario.spiral_q``) unless ``algorithm_kwargs`` sets ``spiral_q`` (`options`).
    ``algorithm_kwargs`` (a dict of the algorithm's options) must leave out what the planner
    sets itself: ``pop_size``, ``termination`` (``n_iter``) and ``seed`` (the step's
    ``algorithm_seed``); a ValueError names them. The options are checked here as
    ``get_algorithm`` checks them (an unknown one or a bad value is a ValueError or
    TypeError naming ``algorithm_kwargs``), not at the first step.
    ``decision`` defaults to TOPSIS-CRITIC; any pymoo ``DecisionMaking`` (an object whose
    ``do(F)`` returns the index of the pick in the feasible first front F, see `_pick`)
    replaces it. A registry name is read case-insensitively, as by ``get_algorithm``.

    ``engine`` ("auto", "pymoo" or "arrays", see `ENGINES`): how NCMOWOA is run. The array
    engine gives the same Plan as the pymoo ``Algorithm`` for the same seed (same draws,
    same functions; ``tests/test_speed_regression.py``) in a fraction of the time; "auto"
    uses it for "ncmowoa" unless ``algorithm_kwargs`` has an option only the pymoo class
    takes. Other algorithms always run as pymoo Algorithms. ``mmd_method`` ("series" or
    "direct", default: the StepProblem's, "series") selects how the MOO1 kernel sums are
    evaluated (`uavobs.observability.MMDObservability`); "direct" is the float64 reference.
    """

    def __init__(
        self,
        algorithm: str | Algorithm = "ncmowoa",
        objective: str = "mmd",
        decision: DecisionMaking | None = None,
        pop_size: int | None = None,
        n_iter: int | None = None,
        algorithm_kwargs: dict[str, Any] | None = None,
        engine: str = "auto",
        mmd_method: str | None = None,
    ) -> None:
        from pymoo.core.algorithm import Algorithm

        from uavobs.algorithms.registry import ALGORITHMS, default_termination

        self._template = None
        _check_algorithm_kwargs(algorithm_kwargs)
        if isinstance(algorithm, Algorithm):
            if pop_size is not None or algorithm_kwargs:
                raise ValueError(
                    "pop_size, algorithm_kwargs: set them on the Algorithm instance "
                    f"{type(algorithm).__name__}, not on the planner"
                )
            if engine == "arrays":
                raise ValueError("engine: 'arrays' runs only the registry's 'ncmowoa'")
            blind = _listed_class(algorithm, _UNCONSTRAINED_ONLY)
            if blind is not None:
                raise ValueError(
                    f"algorithm: pymoo's {blind} does not handle constraints, and every step "
                    "problem has the barrier constraint g >= 0 (pymoo refuses it only by an "
                    "assert, which python -O removes); use an algorithm with constraint "
                    "handling, e.g. NSGA2 or SMSEMOA"
                )
            if getattr(algorithm, "problem", None) is not None:
                raise ValueError(
                    f"algorithm: the {type(algorithm).__name__} instance is already set up for "
                    "a problem; pass a fresh one (each step solves a copy of it)"
                )
            if n_iter is not None and _own_termination(algorithm) is not None:
                raise ValueError(
                    f"n_iter: the {type(algorithm).__name__} instance has its own termination; "
                    "leave n_iter out (or build the instance without one)"
                )
            unseeded = _listed_class(algorithm, _UNSEEDED)
            if unseeded is not None:
                import warnings

                warnings.warn(
                    f"algorithm: pymoo's {unseeded} is not reproducible from its seed (its "
                    "archive truncation draws from an unseeded generator), so neither is a "
                    "run or a sweep cell planned with it",
                    UserWarning,
                    stacklevel=2,
                )
            self._template = algorithm
        elif not isinstance(algorithm, str) or algorithm.lower() not in ALGORITHMS:
            raise ValueError(
                f"algorithm: must be one of {', '.join(ALGORITHMS)} or a pymoo Algorithm, "
                f"got {algorithm!r}"
            )
        else:
            algorithm = algorithm.lower()  # as get_algorithm and the CLI read a name
        check_int("pop_size", pop_size, 4, allow_none=True)
        if n_iter is not None:
            default_termination(n_iter)  # the registry's check of Tp
        if self._template is None:
            # a misspelt option or a bad value is refused here, as by `get_algorithm`, and
            # so by `cells_for` before any run, not at the first step of every cell
            from uavobs.algorithms.registry import DEFAULT_POP_SIZE, get_algorithm

            try:
                get_algorithm(
                    algorithm,
                    pop_size=DEFAULT_POP_SIZE if pop_size is None else pop_size,
                    **(algorithm_kwargs or {}),
                )
            except ValueError as exc:
                raise ValueError(f"algorithm_kwargs: {exc}") from None
            except TypeError as exc:
                raise TypeError(f"algorithm_kwargs: {exc}") from None
        objective = resolve_objective(objective)
        if engine not in ENGINES:
            raise ValueError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")
        if mmd_method not in (None, "series", "direct"):
            raise ValueError(f"mmd_method: must be 'series' or 'direct', got {mmd_method!r}")
        self.algorithm = type(algorithm).__name__ if self._template is not None else algorithm
        self.objective = objective
        self.decision = _decision(decision)
        self.pop_size = pop_size
        self.n_iter = n_iter
        self.algorithm_kwargs = dict(algorithm_kwargs or {})
        self.engine = engine
        self.mmd_method = mmd_method
        array_ok = (
            self._template is None
            and algorithm == "ncmowoa"
            and set(self.algorithm_kwargs) <= _ARRAY_OPTIONS
            # a pre-evaluated initial Population is the pymoo class's business
            and not isinstance(self.algorithm_kwargs.get("sampling"), Population)
        )
        if engine == "arrays" and not array_ok:
            raise ValueError(
                "engine: 'arrays' runs only NCMOWOA with options "
                f"{', '.join(sorted(_ARRAY_OPTIONS))}; got algorithm {algorithm!r} with "
                f"{', '.join(sorted(self.algorithm_kwargs)) or 'no options'}"
            )
        self._use_arrays = engine != "pymoo" and array_ok

    def __repr__(self) -> str:
        return settings_repr(self)

    def describe(self) -> dict[str, Any]:
        """A JSON-able description for the run record."""
        d = {
            "planner": "pareto",
            "algorithm": self.algorithm,
            "objective": self.objective,
            **decision_record(self.decision),
            "pop_size": self.pop_size,
            "n_iter": self.n_iter,
            "algorithm_kwargs": dict(self.algorithm_kwargs),
        }
        if self._template is None:
            from uavobs.algorithms.registry import plugin_source

            source = plugin_source(self.algorithm)
            if source is not None:  # an installed plugin's name: where it came from
                d["algorithm_plugin"] = source
        else:
            from uavobs._plain import plain

            # an Algorithm instance: its class, population and public settings (its
            # termination, if it has one, among them)
            d["algorithm_class"] = f"{type(self._template).__module__}.{self.algorithm}"
            d["pop_size"] = getattr(self._template, "pop_size", None)
            # (a shared callback by its settings: `plain` leaves its run state out)
            d["algorithm_settings"] = plain(self._template, depth=2)
        d["engine"] = self.engine
        d["mmd_method"] = self.mmd_method or "series"
        return d

    def problem(self, state: StepState) -> StepProblem:
        """The step problem of ``state`` for this planner's objective and kernel-sum method."""
        kwargs = {} if self.mmd_method is None else {"mmd_method": self.mmd_method}
        return state.problem(self.objective, **kwargs)

    def options(self, scenario: Scenario) -> dict[str, Any]:
        """The algorithm's keyword options for ``scenario``: ``algorithm_kwargs`` and, for
        NCMOWOA, ``spiral_q`` from ``scenario.spiral_q`` unless ``algorithm_kwargs`` sets it."""
        kwargs = dict(self.algorithm_kwargs)
        if self.algorithm == "ncmowoa":
            kwargs.setdefault("spiral_q", scenario.spiral_q)
        return kwargs

    def solve(self, problem: StepProblem, seed: int, scenario: Scenario) -> Algorithm:
        """Run the configured algorithm on ``problem``; returns the pymoo algorithm, finished.

        Always the pymoo ``Algorithm`` (whatever ``engine``), for callers that want its
        ``pop``/``opt``/``evaluator``; `plan` uses the engine chosen by ``engine``.
        """
        from uavobs.algorithms.registry import default_termination, get_algorithm

        n_iter = scenario.n_iter if self.n_iter is None else self.n_iter
        termination = default_termination(n_iter)
        if self._template is not None:
            # each step solves a copy; the user's callback object is shared, not copied, so
            # it sees every step's generations
            callback = self._template.callback
            algo = copy.deepcopy(self._template, memo={id(callback): callback})
            if _own_termination(algo) is not None:
                termination = algo.termination  # the instance's own (n_iter was refused)
        else:
            pop = scenario.pop_size if self.pop_size is None else self.pop_size
            algo = get_algorithm(self.algorithm, pop_size=pop, **self.options(scenario))
        # setup + run instead of minimize(): minimize deep-copies the algorithm every call
        algo.setup(problem, termination=termination, seed=int(seed), verbose=False)
        while algo.has_next():
            algo.next()
        return algo

    def _solve(self, problem: StepProblem, seed: int, scenario: Scenario) -> _Solution:
        """Solve ``problem`` with the chosen engine and return plain arrays."""
        if not self._use_arrays:
            algo = self.solve(problem, seed, scenario)
            X, F, G = algo.pop.get("X", "F", "G")
            opt = algo.opt
            if opt is None or len(opt) == 0:
                return _Solution(X, F, G, None, None, None, False, algo.evaluator.n_eval)
            Xo, Fo, Go = opt.get("X", "F", "G")
            return _Solution(
                X, F, G, Xo, Fo, Go, bool(np.all(opt.get("FEAS"))), algo.evaluator.n_eval
            )
        from uavobs.algorithms.ncmowoa import ncmowoa_arrays
        from uavobs.algorithms.registry import default_termination

        pop = scenario.pop_size if self.pop_size is None else self.pop_size
        n_iter = scenario.n_iter if self.n_iter is None else self.n_iter
        # the registry's checks, so that both engines accept the same settings
        pop = check_int("pop_size", pop, 4)
        default_termination(n_iter)
        res = ncmowoa_arrays(
            problem,
            pop_size=pop,
            n_iter=n_iter,
            seed=int(seed),
            evaluate=_direct_evaluate(problem),
            **self.options(scenario),
        )
        o = res.opt
        return _Solution(
            res.X,
            res.F,
            res.G,
            res.X[o],
            res.F[o],
            res.G[o],
            bool(len(o) > 0 and np.all(res.CV[o] <= 0.0)),
            res.n_eval,
        )

    def plan(self, state: StepState) -> Plan:
        """Solve the step problem of ``state`` and pick a control from its first front."""
        t0 = time.perf_counter()
        problem = self.problem(state)
        sol = self._solve(problem, state.algorithm_seed, state.scenario)
        t1 = time.perf_counter()
        from uavobs.algorithms.ncmowoa import distinct_rows

        # opt_X, opt_F and opt_G are all None or all arrays (_solve)
        oX, oF, oG = sol.opt_X, sol.opt_F, sol.opt_G
        if oX is not None and oF is not None and oG is not None and sol.opt_feasible:
            X, F, G = oX, oF, oG
        elif oX is not None and oF is not None and oG is not None and len(oX):
            # an optimum with infeasible members (pymoo's MOPSO_CD ranks its archive by F
            # alone) still holds its feasible ones: rank them with the final population
            # instead of dropping the archive for the last population
            X, F, G = (np.concatenate(pair) for pair in ((oX, sol.X), (oF, sol.F), (oG, sol.G)))
        else:
            X, F, G = sol.X, sol.F, sol.G
        # each control once: copies (clipped particles, an archive holding the swarm's
        # members) would weigh twice in the decision rule's statistics and in front_size
        keep = distinct_rows(X)
        Xo, Fo, feasible = feasible_front(X[keep], F[keep], G[keep])
        plan = _finish(
            problem,
            Xo,
            Fo,
            feasible,
            self.decision,
            sol.n_eval,
            {"algorithm_time": t1 - t0},
        )
        plan.info["decision_time"] = time.perf_counter() - t1
        return plan


GRID_N_RANGE = (2, 4001)
"""Allowed grid points per axis of `control_grid` and `GridPlanner` (4001² = 16M controls)."""


def check_grid_n(n: Any, name: str = "n") -> int:
    """``n`` of `control_grid` as an int in `GRID_N_RANGE`, else a ValueError naming ``name``."""
    lo, hi = GRID_N_RANGE
    if not (is_integer(n) and lo <= n <= hi):
        raise ValueError(
            f"{name}: grid points per axis must be an integer in [{lo}, {hi}], got {n!r}"
        )
    return int(n)


def control_grid(scenario: Scenario, n: int = 101) -> np.ndarray:
    """An n x n grid over (speed, turn rate) within the scenario's bounds, shape (n², 2);
    n in [2, 4001], so that both bounds are grid points."""
    n = check_grid_n(n)
    V, W = np.meshgrid(
        np.linspace(*scenario.speed_bounds, n), np.linspace(*scenario.turn_rate_bounds, n)
    )
    return np.column_stack([V.ravel(), W.ravel()])


class GridPlanner:
    """Exhaustive n x n grid over the two controls; the feasible first front, then ``decision``."""

    def __init__(
        self, objective: str = "mmd", n: int = 101, decision: DecisionMaking | None = None
    ) -> None:
        objective = resolve_objective(objective)
        self.n = check_grid_n(n)
        self.objective = objective
        self.decision = _decision(decision)

    def __repr__(self) -> str:
        return settings_repr(self)

    def describe(self) -> dict[str, Any]:
        """A JSON-able description for the run record."""
        return {
            "planner": "grid",
            "objective": self.objective,
            "n": self.n,
            **decision_record(self.decision),
        }

    def plan(self, state: StepState) -> Plan:
        """Evaluate the grid on the step problem of ``state`` and pick from its first front."""
        problem = state.problem(self.objective)
        X = control_grid(state.scenario, self.n)
        F, G = problem.evaluate(X, return_values_of=["F", "G"])
        Xo, Fo, feasible = feasible_front(X, F, G)
        return _finish(problem, Xo, Fo, feasible, self.decision, len(X), {})


def __getattr__(name: str):
    # GradientPlanner lives in uavobs.gradient (CasADi); imported lazily to keep the
    # planners module light and free of import cycles.
    if name == "GradientPlanner":
        from uavobs.gradient import GradientPlanner

        return GradientPlanner
    raise AttributeError(f"module 'uavobs.planners' has no attribute {name!r}")
