"""Would another CasADi NLP solver meet issue 5's 3 ms MOO2 step? SQP against IPOPT.

Takes the step problems of the GradientPlanner("moo2") paper loop (seed 0, every
``--every``-th of its 300 steps) and solves the planner's own weighted NLP on each one (the
same CasADi graph: the warm copy, started at the previous step's control, and the 2
spread starts, in one call; no warm multipliers, for either solver) with

- IPOPT, as the planner calls it (``GradientPlanner.model(...).solver(3)``), and
- CasADi's ``sqpmethod`` with its built-in active-set QP solver ``qrqp`` (exact Hessian),
  with each of its ``convexify_strategy`` settings ("none" is sqpmethod's default), and
  IPOPT's iteration limit and tolerance (``max_iter`` 100, ``tol_pr`` = ``tol_du`` = 1e-8),

the solvers taking turns call by call, ``--repeats`` calls each per step (median). For each
solver it prints the median and p95 time per call, the return statuses, and the quality
of the best feasible copy: its weighted value J (the planner's grid-payoff normalisation)
against IPOPT's and against the best feasible point of a 201 x 201 control grid. A solver
counts as good enough only if it is never worse than that grid's best by more than 1e-3.

Then the closed loops themselves (issue 5's target: a median <= 3 ms per MOO2 weighted
step): ``GradientPlanner("moo2")`` against ``GradientPlanner("moo2", solver="sqp")``, the
two alternating, ``--loops`` loops each, as many on MOO3, and one each (40 steps) on MOO1;
and the epsilon-constraint fronts of either solver (MOO2, MOO3) against the grid reference
on the 10 step problems of ``bench_gradient.py``'s section 2. Last, the per-call comparison
on the MOO3 loop's step problems: IPOPT, the planner's SQP (L-BFGS on MOO3) and SQP with the
exact Hessian, which the planner used on MOO3 before and which stalls there.

    python benchmarks/casadi_solvers.py [--every 1] [--repeats 5] [--loops 3]

It prints its report; benchmarks/results/casadi_solvers.txt is that output of
``--loops 5`` under its command line.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from uavobs import Scenario
from uavobs.gradient import (
    G_MARGIN,
    NOT_COMPLEMENTARY,
    SQP_COMPLEMENTARITY_TOL,
    GradientPlanner,
    StepModel,
    _complementarity,
    _evaluate,
    control_grid,
)
from uavobs.simulation import simulate

SQP = {  # MOO2: each on top of the planner's own SQP options (gradient.SQP_OPTIONS, its limits)
    f"sqpmethod + qrqp, convexify {c}": {} if c == "none" else {"convexify_strategy": c}
    for c in ("none", "regularize", "eigen-reflect", "eigen-clip")
}
SQP_MOO3 = {  # MOO3: the planner's (L-BFGS), then the exact Hessian it does not use
    "sqpmethod + qrqp, L-BFGS (the planner's)": {},
    "sqpmethod + qrqp, exact Hessian, convexify none": {"hessian_approximation": "exact"},
}
IPOPT = "IPOPT (the planner's)"
GRID = 201
WORSE = 1e-3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--loops", type=int, default=3)
    a = ap.parse_args()
    for name in ("every", "repeats", "loops"):
        if getattr(a, name) < 1:
            ap.error(f"--{name}: must be >= 1, got {getattr(a, name)}")
    per_call("moo2", SQP, "sqpmethod + qrqp (none)", a.every, a.repeats)
    loops(a.loops)
    fronts()
    print(
        "\n## 4. MOO3: the per-call comparison above on the MOO3 loop's step problems; the "
        "planner's SQP takes L-BFGS there, the exact Hessian being the variant"
    )
    per_call("moo3", SQP_MOO3, "sqpmethod + qrqp (L-BFGS)", a.every, a.repeats)


def per_call(objective: str, variants: dict, short: str, every: int, repeats: int) -> None:
    """The per-call comparison on the step problems of the ``objective`` IPOPT loop; the first
    of ``variants`` is the planner's SQP, which the derived "then IPOPT" row (``short``) uses."""
    sc = Scenario.paper()
    gp = GradientPlanner(objective)
    from _common import Keep  # benchmarks/ is on sys.path (below)

    keep = Keep(gp)
    simulate(sc, keep, seed=0)
    model = gp.model(sc)
    n = 1 + len(gp.spread_starts(sc))
    solvers = {IPOPT: model.solver(n)}
    for k, o in variants.items():  # the planner's NLP and SQP limits (as IPOPT's), each variant
        variant = StepModel(
            sc,
            gp.objective,
            ipopt_options=model.ipopt_options,
            sqp_options={**model.sqp_options, **o},
        )
        solvers[k] = variant.solver(n, True, "sqpmethod")
    plain = next(iter(variants))
    hybrid = f"{short}, then IPOPT where it does not succeed"
    steps = list(range(0, len(keep.states), every))
    names = [*solvers, hybrid]
    times = {k: [] for k in names}
    statuses = {k: Counter() for k in names}
    iters = {k: [] for k in names}
    gap_grid = {k: [] for k in names}
    gap_ipopt = {k: [] for k in names}
    Xg = control_grid(sc, GRID)
    for k in steps:
        problem = keep.states[k].problem(gp.objective)
        _, Fp = gp.grid_payoff(problem)
        ideal, span = gp.normalisation(Fp)
        X0 = gp.spread_starts(sc)
        warm = keep.plans[k - 1].control if k else X0[0]
        X0 = np.vstack([warm, X0])
        wts = np.zeros((n, 3))
        wts[:, 0] = gp.weights[0] / span[0]
        wts[:, 1] = gp.weights[1] / span[1]
        args = {
            "x0": np.clip(X0, sc.xl, sc.xu).ravel(),
            "p": np.concatenate([model.params(problem), wts.ravel()]),
            "lbx": np.tile(sc.xl, n),
            "ubx": np.tile(sc.xu, n),
            "lbg": np.concatenate([np.full(n, G_MARGIN), np.full(n, -np.inf)]),
            "ubg": np.full(2 * n, np.inf),
        }
        Fg, Gg = _evaluate(problem, Xg)
        Jg = gp.weighted_value(Fg, ideal, span)
        best_grid = float(Jg[Gg[:, 0] <= 0].min())
        per = {name: [] for name in solvers}
        last = {}
        for _ in range(repeats):  # the solvers take turns call by call
            for name, S in solvers.items():
                t0 = time.perf_counter()
                r = S(**args)
                per[name].append(time.perf_counter() - t0)
                last[name] = (np.asarray(r["x"]).reshape(n, 2), S.stats())
                if name == plain:
                    answer = r
        # derived: SQP, then IPOPT on the step only where SQP does not succeed, or says so at
        # a point that is no KKT point (the planner's rule, `SQP_COMPLEMENTARITY_TOL`; both
        # times)
        sqp, ipopt = last[plain], last[IPOPT]
        tol = SQP_COMPLEMENTARITY_TOL * max(1.0, abs(float(np.asarray(answer["f"]).ravel()[0])))
        sqp_said_success = sqp[1].get("return_status") == "Solve_Succeeded"
        again = not sqp_said_success or _complementarity(answer, args) > tol
        last[hybrid] = (
            (  # IPOPT's stats, so "iterations ... of the last solver called" are IPOPT's
                ipopt[0],
                {
                    **ipopt[1],
                    "return_status": "IPOPT after SQP"
                    + (f" ({NOT_COMPLEMENTARY})" if sqp_said_success else "")
                    + f": {ipopt[1].get('return_status')}",
                },
            )
            if again
            else sqp
        )
        per[hybrid] = [
            t + (u if again else 0.0) for t, u in zip(per[plain], per[IPOPT], strict=True)
        ]
        best = {}
        for name, (X, st) in last.items():
            times[name].append(statistics.median(per[name]))
            statuses[name][str(st.get("return_status"))] += 1
            iters[name].append(int(st.get("iter_count", 0)))
            F, G = _evaluate(problem, np.clip(X, sc.xl, sc.xu))
            J = gp.weighted_value(F, ideal, span)
            best[name] = float(J[G[:, 0] <= 0].min()) if (G[:, 0] <= 0).any() else np.inf
            gap_grid[name].append(best[name] - best_grid)
        for name in best:
            gap_ipopt[name].append(best[name] - best[IPOPT])
    print(
        f"{objective.upper()} weighted step NLP of the GradientPlanner paper loop, seed 0: steps "
        f"{steps[0]}..{steps[-1]} every {every} ({len(steps)} steps); {n} copies per call; "
        f"median of {repeats} calls per step and solver, the solvers taking turns"
    )
    print(
        f"J: the weighted value of the best feasible copy; 'grid': the best feasible point of "
        f"a {GRID} x {GRID} control grid; 'worse' means by more than {WORSE:g}"
    )
    for name in names:
        t = np.array(times[name]) * 1e3
        gg, gi = np.array(gap_grid[name]), np.array(gap_ipopt[name])
        print(f"\n{name}")
        print(
            f"  time per call median {np.median(t):6.3f} ms  p95 {np.percentile(t, 95):6.3f} ms"
            f"  iterations median {statistics.median(iters[name]):g}"
            + (" (of the last solver called)" if name == hybrid else "")
        )
        print(f"  statuses {dict(statuses[name])}")
        print(
            f"  J - grid best: max {gg.max():.3g}; steps worse than the grid "
            f"{int((gg > WORSE).sum())} of {len(steps)}, better {int((gg < -1e-9).sum())}"
        )
        print(
            f"  J - IPOPT's J: max {gi.max():.3g}, min {gi.min():.3g}; steps worse than IPOPT "
            f"{int((gi > WORSE).sum())}"
        )
    good = [k for k in names if max(gap_grid[k]) <= WORSE]
    print(
        f"\ngood enough (never worse than the grid by more than {WORSE:g}): "
        f"{', '.join(good) or 'none'}"
    )


def loops(repeats: int) -> None:
    """The closed loops: GradientPlanner(obj) against GradientPlanner(obj, solver="sqp")."""
    print(
        f"\n## 2. the 300-step paper loop, seed 0: solver='ipopt' (the default) against "
        f"solver='sqp', alternating, {repeats} loops each (MOO1: 1 of 40 steps); "
        "per-step planner time "
        "(Run.step_time) median over the loop, then the median over the loops"
    )
    sc = Scenario.paper()
    for objective, n, steps in (("moo2", repeats, None), ("moo3", repeats, None), ("moo1", 1, 40)):
        res: dict[str, list] = {"ipopt": [], "sqp": []}
        for _ in range(n):
            for solver in res:
                gp = GradientPlanner(objective, solver=solver)
                run = simulate(sc, gp, seed=0, steps=steps)
                res[solver].append((float(np.median(run.step_time)), run, dict(gp.stats)))
        for solver, rows in res.items():
            ms = [r[0] * 1e3 for r in rows]
            run, stats = rows[-1][1], rows[-1][2]
            s = run.summary()
            print(
                f"{objective} {solver:5s}: per step median {statistics.median(ms):6.2f} ms "
                f"({', '.join(f'{m:.2f}' for m in ms)}); solves {stats['solves']}, failures "
                f"{stats['failures']}, fallbacks {stats['fallbacks']}, SQP retried "
                f"{stats['sqp_retries']}; ITAE/1e3 loc {s['itae_localization'] / 1e3:.3f} "
                f"bias(deg) "
                f"{s['itae_bias_deg'] / 1e3:.3f}; final loc {s['final_localization_error_m']:.3f} m"
            )


def fronts() -> None:
    """Epsilon-constraint fronts with either solver against the grid reference."""
    from uavobs.gradient_checks import front_quality, states_from_run
    from uavobs.planners import ParetoPlanner

    ref = simulate(Scenario.paper(), ParetoPlanner("ncmowoa", "mmd"), seed=0)
    steps = [int(round(x)) for x in np.linspace(0, ref.n_steps - 1, 10)]
    states = states_from_run(ref, steps)
    print(
        f"\n## 3. epsilon-constraint fronts on steps {steps} of the MOO1 NCMOWOA seed-0 run "
        "(as bench_gradient.py's section 2), against the 401 x 401 + refine 11 grid reference"
    )
    for objective in ("separation", "fisher"):
        for solver in ("ipopt", "sqp"):
            gp = GradientPlanner(objective, method="epsilon", solver=solver)
            rows = front_quality(states, planner=gp, n_grid=401, refine=11)
            igd = np.array([r["igd_pymoo"] for r in rows])
            t = np.array([r["solve_time"] for r in rows]) * 1e3
            print(
                f"{objective:10s} {solver:5s}: IGD max {igd.max():.4f} median {np.median(igd):.4f}"
                f"; front time median {np.median(t):6.1f} ms, p95 {np.percentile(t, 95):6.1f} ms"
                f"; calls {sum(r['ipopt_calls'] for r in rows)}, failures "
                f"{sum(r['solver_failures'] for r in rows)}, SQP retried "
                f"{sum(r['sqp_retries'] for r in rows)}"
            )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import run_recorded

    run_recorded(main)
