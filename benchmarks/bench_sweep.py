"""Sweeps: ``run_sweep`` on 8 runs with 2 local workers against 1, same process.

The 8 cells are 8 seeds (0-7) of the paper loop (MOO1, NCMOWOA, 300 steps, N = 50,
Tp = 30, m = 100; ``--steps`` shortens them). ``jobs=1`` runs them in this process one after
another, ``jobs=2`` in two joblib/loky worker processes (their start-up included); each
writes to a fresh temporary directory, and the two sets of results are compared. This is
done in ``--rounds`` rounds (default 2) whose order alternates (1 then 2, then 2 then 1), so
a drift of the machine's load favours neither; exits 1 if the median of the rounds'
speed-ups is below ``--min-speedup`` (1.7, issue 6 item 4).

BLAS/OpenMP threads: nothing is set here, the sweep runs as a user's would. joblib's loky
backend already caps each worker's OpenMP/BLAS threads at cpu_count // n_jobs (1 here)
unless the parent's environment sets them, and the loop does no BLAS work worth threading
(the kernel sums are numpy ufunc passes, the EKF is 3x3), so two workers cannot
oversubscribe the two cores; ``experiments.py`` needs no change for it.

    python benchmarks/bench_sweep.py [--steps 300] [--seeds 8] [--write]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import write_result  # noqa: E402

from uavobs import Scenario  # noqa: E402
from uavobs.experiments import cells_for, load_results, run_sweep  # noqa: E402

MIN_SPEEDUP = 1.7


def run(
    steps: int = 300, seeds: int = 8, min_speedup: float = MIN_SPEEDUP, rounds: int = 2
) -> dict:
    """Time the sweep with 1 and 2 workers in ``rounds`` rounds, alternating which goes
    first (1, 2 | 2, 1 | ...); the verdict is on the median of the rounds' speed-ups."""
    cells = cells_for(
        {"paper": Scenario.paper()},
        {"moo1-ncmowoa": {"kind": "pareto", "algorithm": "ncmowoa", "objective": "moo1"}},
        range(seeds),
        steps=None if steps == Scenario.paper().n_steps else steps,
    )
    per_round: list[dict[int, float]] = []
    same = True
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            times, results = {}, {}
            for jobs in (1, 2) if r % 2 == 0 else (2, 1):
                out = Path(tmp) / f"round{r}_jobs{jobs}"
                t0 = time.perf_counter()
                run_sweep(cells, out, jobs=jobs)
                times[jobs] = time.perf_counter() - t0
                results[jobs] = load_results(cells, out)
            same = same and all(
                np.array_equal(results[1][c.key].arrays[k], results[2][c.key].arrays[k])
                for c in cells
                for k in ("positions", "controls", "j_hat")
            )
            per_round.append(times)
    ratios = [t[1] / t[2] for t in per_round]
    speedup = float(np.median(ratios))
    times = {j: float(np.median([t[j] for t in per_round])) for j in (1, 2)}
    ok = speedup >= min_speedup and same
    env = ", ".join(
        f"{v}={os.environ.get(v, 'unset')}" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
    )
    env += f" in the parent (loky workers: cpu_count // 2 = {max((os.cpu_count() or 1) // 2, 1)})"
    lines = [
        f"run_sweep on {len(cells)} cells: seeds 0-{seeds - 1} of the paper loop "
        f"(MOO1, NCMOWOA, {steps} steps, N = 50, Tp = 30, m = 100); {env}",
        f"{rounds} round(s), order alternating (1, 2 | 2, 1 | ...); per round: "
        + "; ".join(
            f"jobs=1 {t[1]:.2f} s, jobs=2 {t[2]:.2f} s, {t[1] / t[2]:.2f}x" for t in per_round
        ),
        f"jobs=1 (this process): median {times[1]:.2f} s ({times[1] / len(cells):.2f} s/run)",
        f"jobs=2 (loky workers, start-up included): median {times[2]:.2f} s",
        f"speed-up {speedup:.2f}x, median of the rounds' ratios (required >= {min_speedup:g}x); "
        f"identical results: {same} {'OK' if ok else 'FAIL'}",
    ]
    return dict(lines=lines, ok=ok, speedup=speedup, times=times)


def main(argv: list[str] | None = None) -> int:
    """Print the figures (and write results/sweep.txt with --write); exit 1 on a miss."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--min-speedup", type=float, default=MIN_SPEEDUP)
    ap.add_argument("--rounds", type=int, default=2, help="rounds, order alternating")
    ap.add_argument("--write", action="store_true", help="write benchmarks/results/sweep.txt")
    a = ap.parse_args(argv)
    res = run(a.steps, a.seeds, a.min_speedup, a.rounds)
    print("\n".join(res["lines"]))
    if a.write:
        write_result("sweep.txt", res["lines"])
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
