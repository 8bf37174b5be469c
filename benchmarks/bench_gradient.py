"""GradientPlanner (CasADi/IPOPT) benchmark: timing, failures, front quality, local optima.

1. Closed loop on the paper scenario, seed 0: per-step IPOPT time (sum of the step's
   IPOPT calls) and per-step planner wall time (``Run.step_time``: IPOPT plus building
   the step problem, the numpy checks and J-hat of the pick), median and p95; IPOPT calls,
   failures (status not in ``SUCCESS_STATUSES``), fallbacks; the run's ITAE. Acceptance
   (issue 5): MOO2, weighted, median <= 3 ms per step, every failure counted and recovered.
   NCMOWOA on MOO1/MOO2, same seed, for scale.
2. Front quality on the benchmark step set (the lead's: 10 steps, linspace(0, K-1, 10), of
   the MOO1 NCMOWOA seed-0 reference run): epsilon-constraint front against the 401 x 401
   (+ refine 11) grid reference, IGD normalised by the reference (pymoo mean distance and
   the paper's sqrt-sum form), NCMOWOA's front on the same problems beside it.
   Acceptance: normalised IGD (pymoo) <= 0.01.
3. Local optima: how often a single-start weighted IPOPT solve lands on a worse local
   optimum than the grid reference (relative gap > 1e-3), over the reference run's steps.

    python benchmarks/bench_gradient.py [--quick] [--out benchmarks/results/gradient.txt]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections import Counter

import numpy as np

from uavobs import Scenario
from uavobs.gradient import GradientPlanner
from uavobs.gradient_checks import front_quality, local_optima_rate, states_from_run
from uavobs.planners import ParetoPlanner
from uavobs.simulation import simulate


class Recorder:
    """Wrap a planner to keep every Plan.info (simulate keeps only the arrays)."""

    def __init__(self, planner):
        self.planner = planner
        self.infos = []

    def plan(self, state):
        p = self.planner.plan(state)
        self.infos.append(p.info)
        return p

    def describe(self):
        return self.planner.describe()


def closed_loop(label, planner, steps, say):
    rec = Recorder(planner)
    t0 = time.perf_counter()
    run = simulate(Scenario.paper(), rec, seed=0, steps=steps)
    total = time.perf_counter() - t0
    st = run.step_time * 1e3
    s = run.summary()
    line = (
        f"{label:34s} steps {run.n_steps:3d}  wall/step median {np.median(st):7.2f} ms"
        f" p95 {np.percentile(st, 95):7.2f} ms"
    )
    if rec.infos and "ipopt_time" in rec.infos[0]:
        ip = np.array([i["ipopt_time"] for i in rec.infos]) * 1e3
        calls = sum(len(i["statuses"]) for i in rec.infos)
        fails = sum(i["solver_failures"] for i in rec.infos)
        fb = Counter(i["fallback"] for i in rec.infos if i["fallback"])
        iters = np.array([sum(i["iterations"]) for i in rec.infos])
        statuses = Counter(x for i in rec.infos for x in i["statuses"])
        line += (
            f"  IPOPT/step median {np.median(ip):7.2f} ms p95 {np.percentile(ip, 95):7.2f} ms"
            f"  calls {calls} failures {fails} fallbacks {dict(fb) or 0}"
            f"  iters/step median {np.median(iters):.0f}"
        )
        if set(statuses) - {"Solve_Succeeded"}:
            line += f"  statuses {dict(statuses)}"
    line += (
        f"\n{'':34s} ITAE/1e3 loc {s['itae_localization'] / 1e3:.3f} bias(deg)"
        f" {s['itae_bias_deg'] / 1e3:.3f} obs {s['itae_observability'] / 1e3:.3f}"
        f"  final loc {s['final_localization_error_m']:.3f} m"
        f"  infeasible steps {s['infeasible_steps']}  total {total:.1f} s"
    )
    say(line)
    return run, rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps and states")
    ap.add_argument("--out", default=None, help="also write the report to this file")
    a = ap.parse_args(argv)
    lines: list[str] = []

    def say(msg: str) -> None:
        print(msg, flush=True)
        lines.append(msg)

    import casadi
    import pymoo

    say(f"$ python benchmarks/bench_gradient.py{' --quick' if a.quick else ''}")
    say(
        f"# {platform.platform()}  python {platform.python_version()}  numpy {np.__version__}"
        f"  casadi {casadi.__version__}  pymoo {pymoo.__version__}  cores {os.cpu_count()}"
        f"  load avg at start {os.getloadavg()[0]:.2f}"
    )
    t_start = time.perf_counter()
    K = 40 if a.quick else Scenario.paper().n_steps

    say("\n## 1. closed loop, paper scenario, seed 0")
    closed_loop("MOO2 IPOPT weighted (default)", GradientPlanner("moo2"), K, say)
    closed_loop(
        "MOO2 IPOPT weighted, payoff norm.",
        GradientPlanner("moo2", normalization="payoff"),
        K,
        say,
    )
    closed_loop("MOO2 IPOPT weighted, starts=0", GradientPlanner("moo2", starts=0), K, say)
    closed_loop("MOO3 IPOPT weighted", GradientPlanner("moo3"), K, say)
    closed_loop("MOO1 IPOPT weighted", GradientPlanner("moo1"), K, say)
    closed_loop("MOO2 IPOPT epsilon", GradientPlanner("moo2", method="epsilon"), K, say)
    closed_loop("MOO3 IPOPT epsilon", GradientPlanner("moo3", method="epsilon"), K, say)
    closed_loop("MOO1 IPOPT epsilon (20 steps)", GradientPlanner("moo1", method="epsilon"), 20, say)
    closed_loop("MOO2 NCMOWOA", ParetoPlanner("ncmowoa", "separation"), K, say)
    ref_run, _ = closed_loop(
        "MOO1 NCMOWOA (reference run)", ParetoPlanner("ncmowoa", "mmd"), K, say
    )

    say("\n## 1b. profile of the MOO2 weighted step (one IPOPT call over 3 copies)")
    rec = Recorder(GradientPlanner("moo2"))
    run = simulate(Scenario.paper(), rec, seed=0, steps=K)
    ip = np.array([i["ipopt_time"] for i in rec.infos])
    its = np.array([sum(i["iterations"]) for i in rec.infos])
    say(
        f"IPOPT median {np.median(ip) * 1e3:.2f} ms of a {np.median(run.step_time) * 1e3:.2f} ms"
        f" step ({np.median(ip / run.step_time) * 100:.0f}%); median {np.median(its):.0f}"
        f" iterations, {np.median(ip / np.maximum(its, 1)) * 1e3:.3f} ms per iteration"
        " (CasADi's function evaluations are ~1-4 us each: the rest is IPOPT/MUMPS itself);"
        f" steps over 3 ms: {np.mean(run.step_time > 3e-3) * 100:.0f}%, the early steps that"
        f" head at the target (iterations at k < 20: median {np.median(its[:20]):.0f})"
    )

    steps = [int(round(x)) for x in np.linspace(0, ref_run.n_steps - 1, 4 if a.quick else 10)]
    states = states_from_run(ref_run, steps)
    say(f"\n## 2. front quality on steps {steps} of the MOO1 NCMOWOA seed-0 run")
    say("   epsilon front vs 401x401 + refine 11 grid reference; NCMOWOA (pop 50, 30 it.)")
    for obj in ("separation", "fisher", "mmd"):
        rows = front_quality(states, obj, n_grid=401, refine=11, algorithms=("ncmowoa",))
        for r in rows:
            say(
                f"{obj:10s} k {r['k']:3d}  eps: IGD {r['igd_pymoo']:.4f} IGD_paper"
                f" {r['igd_paper']:.5f} GD {r['gd_pymoo']:.4f} pts {r['n_points']:3d}"
                f" calls {r['ipopt_calls']:3d} fail {r['solver_failures']}"
                f" time {r['solve_time'] * 1e3:7.1f} ms | NCMOWOA: IGD"
                f" {r['ncmowoa_igd_pymoo']:.4f} IGD_paper {r['ncmowoa_igd_paper']:.5f}"
                f" time {r['ncmowoa_time'] * 1e3:6.1f} ms | ref {r['n_ref']}"
                f" ({r['ref_dominated']} dominated by eps)"
            )
        igd = np.array([r["igd_pymoo"] for r in rows])
        nc = np.array([r["ncmowoa_igd_pymoo"] for r in rows])
        t = np.array([r["solve_time"] for r in rows]) * 1e3
        say(
            f"{obj:10s} max eps IGD {igd.max():.4f} (<= 0.01: {bool(igd.max() <= 0.01)}),"
            f" median {np.median(igd):.4f}; NCMOWOA median {np.nanmedian(nc):.4f};"
            f" eps front time median {np.median(t):.0f} ms p95 {np.percentile(t, 95):.0f} ms;"
            f" failures {sum(r['solver_failures'] for r in rows)}"
        )

    say("\n## 3. local optima of a single-start weighted IPOPT solve vs the grid reference")
    say("   J = 0.5 f1~ + 0.5 f2~ normalised by the grid front's ideal/nadir;")
    say("   worse = failed, infeasible or (J_single - J_ref) / max(|J_ref|, 1e-3) > 1e-3")
    all_steps = list(range(1, ref_run.n_steps))
    for obj, ks, n_grid in (
        ("separation", all_steps if not a.quick else all_steps[::4], 401),
        ("fisher", all_steps if not a.quick else all_steps[::4], 401),
        ("mmd", all_steps[::10] if not a.quick else all_steps[::13], 401),
    ):
        sts = states_from_run(ref_run, ks)
        prev = ref_run.controls[np.array(ks) - 1]
        for start in ("previous", "center"):
            t0 = time.perf_counter()
            r = local_optima_rate(sts, obj, n_grid=n_grid, start=start, previous_controls=prev)
            g = r["gaps"][np.isfinite(r["gaps"])]
            say(
                f"{obj:10s} start {start:8s}: worse {r['worse']:3d}/{r['n_states']} = "
                f"{r['rate'] * 100:5.1f}%  failures {r['failures']}  max gap"
                f" {g.max() if g.size else float('nan'):.3g}  ({time.perf_counter() - t0:.0f} s)"
            )
    say(
        f"\n# total {time.perf_counter() - t_start:.0f} s; load avg at end {os.getloadavg()[0]:.2f}"
    )
    if a.out:
        from uavobs._io import atomic_write_text

        atomic_write_text(a.out, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
