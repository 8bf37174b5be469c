"""NCMOWOA on MW1: feasible runs at 25,000 evaluations under each documented [I-8] option.

Issue 3 asks NCMOWOA to find feasible solutions on MW1 in each of 3 seeds (pop 100,
25,000 evaluations); the default finds them in seed 1 only. This script runs seeds 1-11
for the default and for every option that changes how constraints enter the algorithm
(``constrain_first_iteration``, ``leader_feasibility_first``, ``infeasible_leader``,
``n_leaders``) and prints, per option, the number of seeds with a feasible final front and,
for seeds 1-3, (feasible front size, smallest CV in the final population). It then runs the
default at other population sizes and budgets, and diagnoses each run that ends infeasible:
MW1's constraint g(x) - 0.15 f1 - 1 - 0.5 sin^8(2 pi sqrt(2) (g - 1.85 f1)) <= 0 ripples in
the distance function g, so at fixed f1 the violation has local minima in g; a run is
"trapped" when its least-violating member sits at one (its CV equals that local minimum's
to 1e-3) with the whole population at the same f1.

    python benchmarks/ncmowoa_mw1.py [--seeds 11]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs.algorithms import NCMOWOA

OPTIONS = [
    {},
    {"constrain_first_iteration": True},
    {"leader_feasibility_first": False},
    {"infeasible_leader": "least_violation"},
    {"n_leaders": 1},
    {"eliminate_duplicates": True},
]

BUDGETS = [(50, 500), (200, 125), (100, 500), (100, 1000)]


def mw1_cv(f1: float, g: np.ndarray) -> np.ndarray:
    """MW1's constraint value (pymoo ``MW1``) at objective f1 and distance function g."""
    f2 = g - 0.85 * f1
    return f1 + f2 - 1 - 0.5 * np.sin(2 * np.pi * np.sqrt(2) * (f2 - f1)) ** 8


def diagnose(res) -> str:
    """Where an infeasible run ended: f1 spread, the best member's (f1, g, CV), trapped?"""
    F, cv = res.pop.get("F"), res.pop.get("CV")[:, 0]
    i = int(np.argmin(cv))
    f1, g = float(F[i, 0]), float(F[i, 1] + 0.85 * F[i, 0])
    grid = np.linspace(1.0, g + 0.5, 200_001)
    c = mw1_cv(f1, grid)
    loc = np.flatnonzero((c[1:-1] < c[:-2]) & (c[1:-1] < c[2:])) + 1
    j = loc[np.argmin(np.abs(grid[loc] - g))]
    trapped = abs(c[j] - cv[i]) < 1e-3
    return (
        f"f1 in [{F[:, 0].min():.3f}, {F[:, 0].max():.3f}], best (f1 {f1:.3f}, g {g:.4f}, "
        f"CV {cv[i]:.4f}); nearest ripple minimum g {grid[j]:.4f} CV {max(c[j], 0):.4f}"
        f"{' -> trapped' if trapped else ''}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=11)
    n = ap.parse_args().seeds
    print(f"MW1, NCMOWOA(pop_size=100), ('n_gen', 250) = 25,000 evaluations, seeds 1..{n}")
    for kw in OPTIONS:
        t0 = time.perf_counter()
        out = []
        for s in range(1, n + 1):
            res = minimize(get_problem("mw1"), NCMOWOA(pop_size=100, **kw), ("n_gen", 250), seed=s)
            size = 0 if res.F is None else len(res.F)
            out.append((size, round(float(res.pop.get("CV").min()), 3)))
        name = ", ".join(f"{k}={v!r}" for k, v in kw.items()) or "default"
        print(
            f"{name:40s} feasible in {sum(o[0] > 0 for o in out):2d}/{n} seeds; "
            f"seeds 1-3 (front size, min CV): {out[:3]} ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    print("default at other population sizes and budgets:")
    for pop, n_gen in BUDGETS:
        t0 = time.perf_counter()
        ok = 0
        for s in range(1, n + 1):
            res = minimize(get_problem("mw1"), NCMOWOA(pop_size=pop), ("n_gen", n_gen), seed=s)
            ok += res.F is not None
        print(
            f"pop {pop:3d} x {n_gen:4d} generations ({pop * n_gen:,} evaluations): "
            f"feasible in {ok:2d}/{n} seeds ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    print("default (pop 100, 250 generations), runs that end infeasible:")
    for s in range(1, n + 1):
        res = minimize(get_problem("mw1"), NCMOWOA(pop_size=100), ("n_gen", 250), seed=s)
        if res.F is None:
            print(f"seed {s:2d}: {diagnose(res)}", flush=True)


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
