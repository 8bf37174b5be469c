"""MOEDO's two variants side by side, and how often the paper variant's winners collapse.

``variant="paper"`` (default: elitist rank-and-crowding selection fed back as the winners)
against ``variant="matlab"`` (the public code: first-objective ordering, unconditional
replacement, an archive never fed back), pop 100, 250 generations (25,000 evaluations),
pymoo IGD as in the suite (`suite.py`: its 1000-point reference fronts, scored on the
feasible, distinct, non-dominated points of ``res.opt``), seeds 1..n. A variant that ends
with no feasible point counts as a failure (shown as "-" and left out of the median).

Then the distinct winners of the paper variant on ZDT1 with 40 winners, per generation
(clipping to the bounds makes copies; a slot whose winner and memoryless row are both one
copy keeps returning it), for 11- and 31-generation runs.

    python benchmarks/moedo_variants.py [--seeds 3]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs.algorithms import MOEDO

sys.path.insert(0, str(Path(__file__).resolve().parent))
from suite import final_points, make_problem, reference_front_for  # noqa: E402

PROBLEMS = ("zdt1", "zdt3", "bnh", "mw2")


def _igd(name: str, res) -> float:
    P = final_points(res)[0]
    if len(P) == 0:
        return float("nan")
    return float(IGD(reference_front_for(name)[0])(P))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds 1..n (default 3)")
    a = ap.parse_args()
    seeds = range(1, a.seeds + 1)
    print(
        f"pop 100, 250 generations (25,000 evaluations), pymoo IGD against the suite's "
        f"reference fronts, seeds 1..{a.seeds}"
    )
    for name in PROBLEMS:
        problem = make_problem(name)
        for variant in ("paper", "matlab"):
            t0 = time.perf_counter()
            vals = []
            for s in seeds:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    res = minimize(
                        problem, MOEDO(pop_size=100, variant=variant), ("n_gen", 250), seed=s
                    )
                vals.append(_igd(name, res))
            v = np.array(vals)
            ok = np.isfinite(v)
            med = f"{np.median(v[ok]):.3g}" if ok.any() else "-"
            per = " ".join(f"{x:.3g}" if np.isfinite(x) else "-" for x in v)
            print(
                f"{name:5s} {variant:6s} median IGD {med:>8s}  feasible {ok.sum()}/{len(v)}  "
                f"per seed {per} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    zdt1 = get_problem("zdt1")
    for n_gen in (11, 31):
        stuck = 0
        print(
            f"ZDT1, paper variant, 40 winners, ('n_gen', {n_gen}): distinct winners per generation"
        )
        for s in range(1, 12):
            alg = MOEDO(pop_size=40)
            alg.setup(zdt1, termination=("n_gen", n_gen), seed=s)
            counts = []
            while alg.has_next():
                alg.next()
                counts.append(len(np.unique(alg.pop.get("X"), axis=0)))
            stuck += counts[-1] == 1
            print(
                f"  seed {s:2d}: min {min(counts):2d}, last {counts[-1]:2d}; first 8: {counts[:8]}"
            )
        print(f"  one distinct winner at the end: {stuck} of 11 seeds")


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
