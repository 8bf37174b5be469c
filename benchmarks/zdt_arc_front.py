"""The suite's ZDT1 and ZDT4 rows against a reference front spaced evenly along its length.

pymoo's ZDT1 and ZDT4 fronts (the suite's references) are ``f1 = linspace(0, 1, 1000)``,
``f2 = 1 - sqrt(f1)``: even in f1, not along the front, whose steep end f1 < 0.01 is 6.8 %
of its length but holds 1 % of the points, so a result that misses f2 in [0.9, 1] loses
little IGD there. The suite's shipped fronts (ZDT3, MW1, C2DTLZ2) are thinned by arc
length instead. This script reruns the suite's ZDT1 and ZDT4 cells (suite settings: pop
100, 25,000 evaluations, seeds 1..11, the committed table's eight columns), checks that
each run's IGD equals the committed ``suite.csv``'s, and scores the same points against a
1000-point front even in arc length (both problems have the front of g = 1). It prints,
per algorithm, the median IGD and the rank-sum sign against NSGA-II on both references.

    python benchmarks/zdt_arc_front.py [--seeds 11] [--jobs 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from suite import (  # noqa: E402
    N_EVAL,
    N_FRONT,
    POP_SIZE,
    final_points,
    make_problem,
    parse_algorithm,
    rank_sum_vs,
    reference_front_for,
)

from uavobs.algorithms import get_algorithm  # noqa: E402

PROBLEMS = ("zdt1", "zdt4")
COLUMNS = (
    "ncmowoa",
    "mopso",
    "nsga2",
    "moedo",
    "nsga3",
    "mopso_cd",
    "ncmowoa:eliminate_duplicates=true",
    "moedo:eliminate_duplicates=true",
)


def arc_length_front(n: int = N_FRONT, dense: int = 2_000_001) -> np.ndarray:
    """n points of f2 = 1 - sqrt(f1), f1 in [0, 1], evenly spaced in arc length (both ends)."""
    f1 = np.linspace(0.0, 1.0, dense) ** 2  # dense where the front is steep
    F = np.column_stack([f1, 1.0 - np.sqrt(f1)])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(F, axis=0), axis=1))])
    return F[np.searchsorted(s, np.linspace(0.0, s[-1], n)).clip(0, dense - 1)]


def run(problem: str, column: str, seed: int) -> np.ndarray:
    name, overrides = parse_algorithm(column)
    algo = get_algorithm(name, pop_size=POP_SIZE, **overrides)
    res = minimize(make_problem(problem), algo, ("n_eval", N_EVAL), seed=seed)
    return final_points(res)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=11)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    from joblib import Parallel, delayed

    seeds = list(range(1, args.seeds + 1))
    keys = [(p, c, s) for p in PROBLEMS for c in COLUMNS for s in seeds]
    t0 = time.perf_counter()
    points = Parallel(n_jobs=args.jobs)(delayed(run)(*k) for k in keys)
    arc = arc_length_front()
    steps = np.linalg.norm(np.diff(arc, axis=0), axis=1)
    committed = pd.read_csv(HERE / "results" / "suite.csv").set_index(
        ["problem", "algorithm", "seed"]
    )["igd"]
    rows = []
    for (p, c, s), P in zip(keys, points, strict=True):
        ref = reference_front_for(p)[0]
        igd = float(IGD(ref).do(P)) if len(P) else float("nan")
        igd_arc = float(IGD(arc).do(P)) if len(P) else float("nan")
        rows.append({"problem": p, "algorithm": c, "seed": s, "igd": igd, "igd_arc": igd_arc})
    df = pd.DataFrame(rows)
    print(
        f"suite settings: pop {POP_SIZE}, {N_EVAL:,} evaluations, seeds 1..{args.seeds}; "
        f"{len(keys)} runs ({time.perf_counter() - t0:.0f} s)"
    )
    print(
        f"arc-length front: {len(arc)} points, steps {steps.min():.3e}..{steps.max():.3e} "
        "(normalised objectives are the raw ones here: ideal 0, nadir 1)"
    )
    for p in PROBLEMS:
        ref = reference_front_for(p)[0]
        print(
            f"\n{p.upper()}: pymoo's front, share of points with f1 < 0.01: "
            f"{np.mean(ref[:, 0] < 0.01):.3f}; arc-length front: {np.mean(arc[:, 0] < 0.01):.3f}"
        )
        g = df[df.problem == p].set_index(["algorithm", "seed"])
        same = [
            np.array_equal(g.loc[(c, s), "igd"], committed.loc[(p, c, s)], equal_nan=True)
            for c in COLUMNS
            for s in seeds
            if (p, c, s) in committed.index
        ]
        print(
            f"runs whose IGD equals the committed suite.csv bit for bit: {sum(same)} of {len(same)}"
        )
        base = g.loc["nsga2"]
        print(f"{'algorithm':36s}{'IGD (pymoo front)':>30s}{'IGD (arc-length front)':>34s}")
        for c in COLUMNS:
            cells = []
            for col in ("igd", "igd_arc"):
                x = g.loc[c, col].to_numpy()
                med = np.nanmedian(x) if np.isfinite(x).any() else float("nan")
                if c == "nsga2":
                    cells.append(f"{med:.4g} baseline")
                else:
                    pval, sign = rank_sum_vs(x, base[col].to_numpy())
                    cells.append(f"{med:.4g} {sign} (p {pval:.2g})")
            print(f"{c:36s}{cells[0]:>30s}{cells[1]:>34s}")


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
