"""Fronts with +inf objectives: pymoo's sorting (moocore) and ours against a brute force.

Random integer fronts (``--points`` points, values 0..3, so with ties) with each entry
+inf with probability ``--p-inf``, ``--trials`` fronts for each number of objectives. A
front counts as wrong when any point's rank differs from the brute-force rank (peel off
the points no other remaining point dominates). -inf is not tried: moocore 0.3.2 can
crash the interpreter on it (``tests/test_fast_survival.py`` shows that in a subprocess).

    python benchmarks/moocore_inf.py [--trials 500] [--points 12] [--p-inf 0.1] [--write]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import write_result  # noqa: E402


def brute_force_ranks(F: np.ndarray) -> np.ndarray:
    """Pareto rank of every row of F by repeatedly removing the non-dominated rows."""
    n = len(F)
    rank = np.full(n, -1)
    left = np.arange(n)
    r = 0
    while len(left):
        G = F[left]
        dominated = np.array(
            [np.any(np.all(G <= g, axis=1) & np.any(G < g, axis=1)) for g in G], dtype=bool
        )
        rank[left[~dominated]] = r
        left = left[dominated]
        r += 1
    return rank


def ranks_of(fronts: list[np.ndarray], n: int) -> np.ndarray:
    rank = np.full(n, -1)
    for k, front in enumerate(fronts):
        rank[front] = k
    return rank


def count_wrong(m: int, trials: int, points: int, p_inf: float, seed: int) -> tuple[int, int]:
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    from uavobs.algorithms._survival import NonDominatedFronts

    rng = np.random.default_rng(seed)
    wrong_pymoo = wrong_ours = 0
    for _ in range(trials):
        F = rng.integers(0, 4, (points, m)).astype(float)
        F[rng.random(F.shape) < p_inf] = np.inf
        truth = brute_force_ranks(F)
        wrong_pymoo += not np.array_equal(ranks_of(NonDominatedSorting().do(F), points), truth)
        wrong_ours += not np.array_equal(ranks_of(NonDominatedFronts().do(F), points), truth)
    return wrong_pymoo, wrong_ours


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--points", type=int, default=12)
    parser.add_argument("--p-inf", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--write", action="store_true", help="write results/moocore_inf.txt")
    a = parser.parse_args(argv)
    import moocore

    lines = [
        f"moocore {moocore.__version__}: {a.trials} random fronts per number of objectives, "
        f"{a.points} points, values 0..3, each entry +inf with probability {a.p_inf}, "
        f"seed {a.seed}; wrong = some rank differs from the brute force"
    ]
    for m in (2, 3, 4, 5):
        wp, wo = count_wrong(m, a.trials, a.points, a.p_inf, a.seed + m)
        lines.append(
            f"m = {m}: pymoo NonDominatedSorting wrong on {wp} of {a.trials}, "
            f"uavobs NonDominatedFronts wrong on {wo} of {a.trials}"
        )
    print("\n".join(lines))
    if a.write:
        write_result("moocore_inf.txt", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
