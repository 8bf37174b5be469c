"""An independent NCMOWOA, written from SPEC §6 alone, against ours on MW1.

`ncmowoa_mw1.py` finds our NCMOWOA feasible on MW1 in 7 of 11 seeds at 25,000 evaluations
and blames the algorithm, not the code. This script tests that claim: a second NCMOWOA,
written from SPEC §6 without reading ``uavobs/algorithms`` (a plain per-whale loop,
its own feasibility-first survival on pymoo's non-dominated sorting and crowding
distance, its own random streams), runs the same budget (pop 100, 249 WOA iterations
after the initial population = 25,000 evaluations) on the same seeds, and Fisher's exact
test compares the counts of seeds that end with a feasible first front.

Two leader rules of the second code: ``objectives`` (the three least crowded, i.e. of
largest crowding distance, of the first front ranked on objectives only, the literal
reading of §6) and ``feasible`` (of the feasible members' first front when there are any,
ours by default, [I-8]).

    python benchmarks/ncmowoa_mw1_independent.py [--seeds 22]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from scipy.stats import fisher_exact

from uavobs.algorithms import NCMOWOA

NDS = NonDominatedSorting()
POP, ITERATIONS = 100, 249  # 100 + 249 * 100 = 25,000 evaluations


def _evaluate(problem, X):
    F, G = problem.evaluate(X, return_values_of=["F", "G"])
    return F, np.maximum(0.0, G).sum(axis=1)


def _rank_and_crowding(F, n):
    """The best n rows of F by non-dominated rank, then crowding distance (stable ties)."""
    chosen: list[int] = []
    for front in NDS.do(F):
        front = np.asarray(front)
        if len(chosen) + len(front) <= n:
            chosen.extend(front)
            continue
        cd = calc_crowding_distance(F[front])
        chosen.extend(front[np.argsort(-cd, kind="stable")[: n - len(chosen)]])
        break
    return np.asarray(chosen, dtype=int)


def _ncess(F, cv, n, constrained):
    if not constrained:
        return _rank_and_crowding(F, n)
    feas, infeas = np.flatnonzero(cv <= 0), np.flatnonzero(cv > 0)
    if len(feas) >= n:
        return feas[_rank_and_crowding(F[feas], n)]
    infeas = infeas[np.argsort(cv[infeas], kind="stable")]
    return np.concatenate([feas, infeas[: n - len(feas)]]).astype(int)


def _leader(F, cv, rule):
    idx = np.arange(len(F))
    if rule == "feasible" and np.any(cv <= 0):
        idx = np.flatnonzero(cv <= 0)
    front = np.asarray(NDS.do(F[idx], only_non_dominated_front=True))
    cd = calc_crowding_distance(F[idx][front])
    return idx[front[np.argsort(-cd, kind="stable")[:3]]]


def independent_ncmowoa(problem, seed, rule, q=1.0):
    """SPEC §6 as a plain loop; returns the final population's (F, CV)."""
    rng = np.random.default_rng(seed)
    xl, xu = problem.xl.astype(float), problem.xu.astype(float)
    d = problem.n_var
    X = xl + rng.random((POP, d)) * (xu - xl)
    F, cv = _evaluate(problem, X)
    for t in range(ITERATIONS):
        a = 2.0 * (1.0 - t / ITERATIONS)
        lead = X[_leader(F, cv, rule)].mean(axis=0)
        Y = np.empty_like(X)
        for i in range(POP):
            A, C = 2.0 * a * rng.random(d) - a, 2.0 * rng.random(d)
            p, ell = rng.random(), rng.uniform(-1.0, 1.0)
            if p < 0.5 and np.all(np.abs(A) <= 1.0):
                Y[i] = lead - A * np.abs(C * lead - X[i])
            elif p < 0.5:
                Xr = X[rng.integers(POP)]
                Y[i] = Xr - A * np.abs(C * Xr - X[i])
            else:
                Y[i] = np.abs(lead - X[i]) * np.exp(q * ell) * np.cos(2 * np.pi * ell) + lead
        Y = np.clip(Y, xl, xu)
        FY, cvY = _evaluate(problem, Y)
        X, F, cv = np.vstack([X, Y]), np.vstack([F, FY]), np.concatenate([cv, cvY])
        keep = _ncess(F, cv, POP, constrained=t > 0)
        X, F, cv = X[keep], F[keep], cv[keep]
    return F, cv


def ours(problem, seed):
    res = minimize(problem, NCMOWOA(pop_size=POP), ("n_gen", ITERATIONS + 1), seed=seed)
    assert res.algorithm.evaluator.n_eval == POP * (ITERATIONS + 1)
    return res.pop.get("F"), res.pop.get("CV")[:, 0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=22, help="seeds 1..N (default 22)")
    n = ap.parse_args().seeds
    problem = get_problem("mw1")
    print(f"MW1, pop {POP}, {ITERATIONS} WOA iterations (25,000 evaluations), seeds 1..{n}")
    print("a seed counts as feasible when its final population has a member with CV <= 0")
    runs = {"ours (NCMOWOA default)": lambda s: ours(problem, s)}
    for rule, label in (("objectives", "on objectives"), ("feasible", "feasible first")):
        runs[f"independent, leader {label}"] = lambda s, rule=rule: independent_ncmowoa(
            problem, s, rule
        )
    counts = {}
    for label, run in runs.items():
        t0 = time.perf_counter()
        ok, min_cv = [], []
        for s in range(1, n + 1):
            _, cv = run(s)
            ok.append(bool(np.any(cv <= 0)))
            min_cv.append(float(cv.min()))
        counts[label] = sum(ok)
        flags = "".join("+" if o else "." for o in ok)
        print(
            f"{label:36s} feasible in {sum(ok):2d}/{n} seeds  [{flags}]  "
            f"median min CV {np.median(min_cv):.3g} ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    base = counts["ours (NCMOWOA default)"]
    for label, k in counts.items():
        if label.startswith("independent"):
            p = fisher_exact([[base, n - base], [k, n - k]]).pvalue
            print(f"Fisher's exact test, ours {base}/{n} against {label} {k}/{n}: p = {p:.2f}")


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
