"""An independent MOPSO (Coello, Pulido & Lechuga 2004), written without our code, on ZDT1.

`mopso_audit.py` finds our MOPSO at median IGD 0.024 on ZDT1 (pop 100, 25,000
evaluations; the issue asks 0.01) and blames the 2004 bound rule. This script tests that
claim with a second MOPSO written from the 2004 paper and the authors' C code without
reading ``uavobs/algorithms``: per-component r1, r2, v0 = 0; a repository of 100 with a
30-division adaptive grid (the C code's cell layout), leaders by roulette on hypercubes
with fitness 10 / count, truncation from the most crowded cube; the pbest rule (dominates,
or a coin toss when neither dominates); the C code's mutation schedule (1 - t / (T pM))^1.5
while t < T pM, over the full range, as ours. Both codes run ZDT1 (30 variables), pop
100, 250 generations, seeds 1..11, under the 2004 bound rule (clip and reverse the
velocity) and under clipping that keeps the velocity; IGD is pymoo's, of the repository,
on the 1000-point front, with Wilcoxon's rank-sum test between the two codes.

    python benchmarks/mopso_independent.py [--seeds 11]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from scipy.stats import ranksums

from uavobs.algorithms import MOPSO

POP, GENERATIONS, DIVISIONS = 100, 250, 30
NDS = NonDominatedSorting()


def _grid(F):
    """The C code's adaptive grid on F: DIVISIONS cells a side, the extremes at cell centres."""
    lo, hi = F.min(0), F.max(0)
    width = np.where(hi > lo, (hi - lo) / (DIVISIONS - 1), 1.0)
    return lo - width / 2, width


def _cells(F, lower, width):
    """Flat hypercube index of each row of F."""
    t = np.clip(np.floor((F - lower) / width).astype(int), 0, DIVISIONS - 1)
    return np.ravel_multi_index(t.T, (DIVISIONS,) * F.shape[1])


def _repository(RX, RF, X, F, rng):
    """Merge, keep the non-dominated distinct points, truncate from the most crowded cube;
    returns the repository's X, F and hypercubes on the grid adapted to it."""
    AX, AF = np.vstack([RX, X]), np.vstack([RF, F])
    keep = np.sort(np.unique(AF, axis=0, return_index=True)[1])
    AX, AF = AX[keep], AF[keep]
    nd = NDS.do(AF, only_non_dominated_front=True)
    AX, AF = AX[nd], AF[nd]
    cube = _cells(AF, *_grid(AF))
    while len(AF) > POP:
        values, counts = np.unique(cube, return_counts=True)
        c = rng.choice(values[counts == counts.max()])
        drop = rng.choice(np.flatnonzero(cube == c))
        AX, AF, cube = np.delete(AX, drop, 0), np.delete(AF, drop, 0), np.delete(cube, drop)
    return AX, AF, _cells(AF, *_grid(AF))


def independent_mopso(problem, seed, bound, w=0.45, c1=1.2, c2=1.2, p_mut=0.5):
    """The 2004 MOPSO as a plain loop; returns the repository's (X, F)."""
    rng = np.random.default_rng(seed)
    xl, xu = problem.xl.astype(float), problem.xu.astype(float)
    d = problem.n_var
    X = xl + rng.random((POP, d)) * (xu - xl)
    V = np.zeros_like(X)
    F = problem.evaluate(X, return_values_of=["F"])
    RX, RF, cube = _repository(X[:0], F[:0], X, F, rng)
    PX, PF = X.copy(), F.copy()
    flights = GENERATIONS - 1
    for t in range(flights):
        values, inverse, counts = np.unique(cube, return_inverse=True, return_counts=True)
        fitness = 10.0 / counts
        chosen = rng.choice(len(values), size=POP, p=fitness / fitness.sum())
        lead = np.array([rng.choice(np.flatnonzero(inverse == c)) for c in chosen])
        r1, r2 = rng.random(X.shape), rng.random(X.shape)
        V = w * V + c1 * r1 * (PX - X) + c2 * r2 * (RX[lead] - X)
        X = X + V
        out = (X < xl) | (X > xu)
        X = np.clip(X, xl, xu)
        if bound == "reverse":
            V[out] *= -1
        if t < flights * p_mut:
            pm = (1 - t / (flights * p_mut)) ** 1.5
            for i in np.flatnonzero(rng.random(POP) < pm):
                j = rng.integers(d)
                r = (xu[j] - xl[j]) * pm
                X[i, j] = rng.uniform(max(xl[j], X[i, j] - r), min(xu[j], X[i, j] + r))
        F = problem.evaluate(X, return_values_of=["F"])
        RX, RF, cube = _repository(RX, RF, X, F, rng)
        for i in range(POP):
            new_dominates = np.all(F[i] <= PF[i]) and np.any(F[i] < PF[i])
            old_dominates = np.all(PF[i] <= F[i]) and np.any(PF[i] < F[i])
            if new_dominates or (not old_dominates and rng.random() < 0.5):
                PX[i], PF[i] = X[i], F[i]
    return RX, RF


def ours(problem, seed, bound):
    algorithm = MOPSO(pop_size=POP, bound_handling="reverse" if bound == "reverse" else "clip")
    res = minimize(problem, algorithm, ("n_gen", GENERATIONS), seed=seed)
    return res.algorithm.repository.get("X"), res.algorithm.repository.get("F")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=11, help="seeds 1..N (default 11)")
    n = ap.parse_args().seeds
    problem = get_problem("zdt1")
    igd = IGD(problem.pareto_front(n_pareto_points=1000))
    print(f"ZDT1, pop {POP}, {GENERATIONS} generations (25,000 evaluations), seeds 1..{n}")
    for bound, label in (("reverse", "2004 rule: clip, reverse v"), ("keep", "clip, keep v")):
        rows = {}
        for code, run in (("ours", ours), ("independent", independent_mopso)):
            t0 = time.perf_counter()
            values, dist = [], []
            for s in range(1, n + 1):
                RX, RF = run(problem, s, bound)
                values.append(igd.do(RF))
                dist.append(9 * RX[:, 1:].mean())  # ZDT1's g - 1, 0 on the front
            rows[code] = values
            q1, med, q3 = np.percentile(values, [25, 50, 75])
            print(
                f"{label:27s} {code:12s} IGD median {med:.4f} IQR [{q1:.4f}, {q3:.4f}] | "
                f"repository g-1 median {np.median(dist):.4f} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        p = ranksums(rows["ours"], rows["independent"]).pvalue
        print(f"{label:27s} Wilcoxon rank-sum, ours against independent: p = {p:.2f}")


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
