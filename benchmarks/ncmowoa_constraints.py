"""Two consequences of NCMOWOA's [I-8] constraint readings, measured against NSGA-II.

1. ``constrain_first_iteration=False`` (SPEC §6: the first WOA iteration's NCESS ignores
   the constraints): in a very short run, infeasible offspring that dominate in F replace
   the feasible parents, and the result can be empty although feasible points were
   evaluated. Problem: min (x1, x2) on [0, 1]^2 subject to x1 + x2 >= 1.5, pop 20.
2. ``infeasible_leader="front"`` (the leader, while no whale is feasible, comes from the
   non-dominated front of F, constraints ignored): with one objective that front is the
   unconstrained minimum, so the swarm is steered away from the feasible region. pymoo's
   single-objective G6 and G10, pop 50, 100 generations.

    python benchmarks/ncmowoa_constraints.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs.algorithms import NCMOWOA


class HalfPlane(Problem):
    """min (x1, x2) on [0, 1]^2 subject to x1 + x2 >= 1.5."""

    def __init__(self):
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = X.copy()
        out["G"] = 1.5 - X.sum(axis=1)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    print("1. min (x1, x2) s.t. x1 + x2 >= 1.5, pop 20, seeds 0..19: runs with no result")
    makers = {
        "ncmowoa (default)": lambda: NCMOWOA(pop_size=20),
        "ncmowoa constrain_first_iteration=True": lambda: NCMOWOA(
            pop_size=20, constrain_first_iteration=True
        ),
        "nsga2": lambda: NSGA2(pop_size=20),
    }
    for n_gen in (2, 3, 5, 31):
        for name, make in makers.items():
            empty = sum(
                minimize(HalfPlane(), make(), ("n_gen", n_gen), seed=s).X is None for s in range(20)
            )
            print(f"   ('n_gen', {n_gen:2d}) {name:40s} no result in {empty:2d}/20 seeds")
    print("2. single-objective G6, G10, pop 50, 100 generations, seeds 1..10: runs with a result")
    makers = {
        "ncmowoa (default, infeasible_leader='front')": lambda: NCMOWOA(pop_size=50),
        "ncmowoa infeasible_leader='least_violation'": lambda: NCMOWOA(
            pop_size=50, infeasible_leader="least_violation"
        ),
        "nsga2": lambda: NSGA2(pop_size=50),
    }
    for name in ("g6", "g10"):
        problem = get_problem(name)
        for label, make in makers.items():
            t0 = time.perf_counter()
            found = [minimize(problem, make(), ("n_gen", 100), seed=s) for s in range(1, 11)]
            ok = sum(r.X is not None for r in found)
            best = [float(np.min(r.F)) for r in found if r.X is not None]
            tail = f", median best f {np.median(best):.6g}" if best else ""
            print(
                f"   {name:3s} {label:46s} feasible in {ok:2d}/10{tail} "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
