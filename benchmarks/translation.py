"""Which algorithms care where the box sits: ZDT1 and ZDT6 with their variables moved or mirrored.

The ZDT problems have their Pareto set on x_2..x_n = 0, their lower bound and the origin.
Two of the registry's moves are not translation-invariant and pull towards x = 0:
WOA's ``D = |C X* - X|`` (SPEC §6) scales the leader by ``C = 2 r2`` in [0, 2], so its
steps are as large as the leader's distance from the origin and vanish only at it; EDO's
exploitation move ``a (memoryless - sigma2) + b X_guide`` subtracts the exponential
variance ``sigma2 = mu**2`` (units of x squared) from a position (units of x), with
``a = f**10`` and ``b = f**5`` small for most draws ``f ~ U(-1, 1)``. This script runs the
same problems with the decision vector written as ``x = T(y)``: the identity; the mirror
``x = 1 - y`` (the set at y = 1, the upper bound); the shifts ``x = y - 1`` and
``x = y - 100`` (y in [1, 2] and [100, 101], the set on the lower bound again). The
objectives, hence the fronts and IGD references, are unchanged, so an algorithm that does
not care where the box sits gives the same IGD in every row. Suite settings: pop 100,
25,000 evaluations, seeds 1..11, pymoo IGD of the feasible first front on the suite's
1000-point reference front; every registry algorithm and MOEDO's MATLAB variant.

    python benchmarks/translation.py [--seeds 11] [--jobs 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from pymoo.core.problem import Problem
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from suite import final_points, make_problem, reference_front_for  # noqa: E402

from uavobs.algorithms import get_algorithm  # noqa: E402

PROBLEMS = ("zdt1", "zdt6")
TRANSFORMS = {
    "identity, y in [0, 1]": (1.0, 0.0),
    "mirror x = 1 - y": (-1.0, 1.0),
    "shift x = y - 1": (1.0, -1.0),
    "shift x = y - 100": (1.0, -100.0),
}
ALGORITHMS = {
    "nsga2": {},
    "ncmowoa": {},
    "moedo": {},
    "moedo matlab": {"variant": "matlab"},
    "mopso": {},
    "nsga3": {},
    "mopso_cd": {},
}
POP, N_EVAL = 100, 25_000


class Moved(Problem):
    """``base`` evaluated at x = scale * y + offset, with y's box the image of x's."""

    def __init__(self, base: Problem, scale: float, offset: float) -> None:
        lo = (base.xl - offset) / scale
        hi = (base.xu - offset) / scale
        super().__init__(
            n_var=base.n_var, n_obj=base.n_obj, xl=np.minimum(lo, hi), xu=np.maximum(lo, hi)
        )
        self.base, self.scale, self.offset = base, scale, offset

    def _evaluate(self, y, out, *args, **kwargs):
        out["F"] = self.base.evaluate(self.scale * y + self.offset)


def run(problem: str, transform: str, algorithm: str, seed: int) -> float:
    scale, offset = TRANSFORMS[transform]
    name = algorithm.split()[0]
    algo = get_algorithm(name, pop_size=POP, **ALGORITHMS[algorithm])
    res = minimize(Moved(make_problem(problem), scale, offset), algo, ("n_eval", N_EVAL), seed=seed)
    F = final_points(res)[0]
    return float(IGD(reference_front_for(problem)[0]).do(F)) if len(F) else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=11)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    from joblib import Parallel, delayed

    seeds = range(1, args.seeds + 1)
    keys = [(p, t, a) for p in PROBLEMS for t in TRANSFORMS for a in ALGORITHMS]
    t0 = time.perf_counter()
    from tqdm import tqdm

    calls = [delayed(run)(p, t, a, s) for p, t, a in keys for s in seeds]
    flat = list(
        tqdm(
            Parallel(n_jobs=args.jobs, return_as="generator")(calls),
            total=len(calls),
            desc="runs",
            unit="run",
            disable=not sys.stderr.isatty(),  # a bar on a terminal only
        )
    )
    n = len(seeds)
    igd = {k: np.array(flat[i * n : (i + 1) * n]) for i, k in enumerate(keys)}
    print(
        f"median pymoo IGD [IQR] over seeds 1..{n}, pop {POP}, {N_EVAL:,} evaluations "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    for p in PROBLEMS:
        print(f"\n{p.upper():22s}" + "".join(f"{a:>15s}" for a in ALGORITHMS))
        for t in TRANSFORMS:
            cells = []
            for a in ALGORITHMS:
                v = igd[(p, t, a)]
                med = np.nanmedian(v)
                cells.append(f"{med:.4f}")
            print(f"{t:22s}" + "".join(f"{c:>15s}" for c in cells))
    print("\nIQR [q1, q3] of each cell:")
    for p in PROBLEMS:
        for t in TRANSFORMS:
            iqr = []
            for a in ALGORITHMS:
                q1, q3 = np.nanpercentile(igd[(p, t, a)], [25, 75])
                iqr.append(f"{a} [{q1:.4f}, {q3:.4f}]")
            print(f"{p} {t}: " + "; ".join(iqr))


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
