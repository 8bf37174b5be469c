"""The cost of the archives' owned copies: MOPSO and MOEDO-matlab against the same algorithm
with the copies switched off, alternating in one process.

MOPSO's repository and personal bests and MOEDO's MATLAB-variant archive keep
`uavobs.algorithms._own.owned_copy`s of the individuals that enter them, so a callback's
edit of ``algorithm.pop`` cannot rewrite them. The baseline replaces ``owned_copy`` by the
identity (the archives then share the individuals of ``pop``, as before the copies), which
gives the same runs bit for bit (checked here). Per round, each variant runs ``--runs``
times on ZDT1 (2 variables), 31 generations, population 50, seeds 0..runs-1; the rounds
alternate which variant goes first; the ratio is the median over rounds of the rounds'
median-time ratios.

    python benchmarks/bench_owned_copies.py [--rounds 5] [--runs 15] [--write]
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from pymoo.optimize import minimize
from pymoo.problems import get_problem

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import write_result  # noqa: E402

import uavobs.algorithms.moedo as moedo_mod  # noqa: E402
import uavobs.algorithms.mopso as mopso_mod  # noqa: E402
from uavobs.algorithms import MOEDO, MOPSO  # noqa: E402

VARIANTS = {
    "MOPSO": lambda: MOPSO(pop_size=50),
    "MOEDO-matlab": lambda: MOEDO(pop_size=50, variant="matlab"),
}


def _runs(make, runs: int, copies: bool) -> tuple[float, list[np.ndarray]]:
    gc.collect()  # each batch starts from the same heap state
    copy = mopso_mod.owned_copy if copies else (lambda ind: ind)
    saved = mopso_mod.owned_copy, moedo_mod.owned_copy
    mopso_mod.owned_copy = moedo_mod.owned_copy = copy
    try:
        problem = get_problem("zdt1", n_var=2)
        times, fronts = [], []
        for seed in range(runs):
            t0 = time.perf_counter()
            res = minimize(problem, make(), ("n_gen", 31), seed=seed)
            times.append(time.perf_counter() - t0)
            fronts.append(res.F)
        return statistics.median(times), fronts
    finally:
        mopso_mod.owned_copy, moedo_mod.owned_copy = saved


def run(rounds: int = 5, runs: int = 15) -> dict:
    lines = [
        f"ZDT1 (2 variables), 31 generations, population 50, seeds 0..{runs - 1}; "
        f"{rounds} rounds alternating the order; times are medians of {runs} runs"
    ]
    out = {}
    for name, make in VARIANTS.items():
        _runs(make, 2, True)  # warm-up
        ratios, with_c, without = [], [], []
        same = True
        for r in range(rounds):
            order = (True, False) if r % 2 == 0 else (False, True)
            t, F = {}, {}
            for copies in order:
                t[copies], F[copies] = _runs(make, runs, copies)
            same = same and all(
                np.array_equal(a, b) for a, b in zip(F[True], F[False], strict=True)
            )
            with_c.append(t[True])
            without.append(t[False])
            ratios.append(t[True] / t[False])
        ratio = statistics.median(ratios)
        out[name] = ratio
        lines.append(
            f"{name:13s} with copies {statistics.median(with_c) * 1e3:6.1f} ms, shared "
            f"{statistics.median(without) * 1e3:6.1f} ms per run; ratio per round "
            + ", ".join(f"{x:.3f}" for x in ratios)
            + f"; median {ratio:.3f} (+{(ratio - 1) * 100:.0f} %); identical results: {same}"
        )
    return dict(lines=lines, ratios=out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--write", action="store_true", help="write results/owned_copies.txt")
    a = ap.parse_args(argv)
    res = run(a.rounds, a.runs)
    print("\n".join(res["lines"]))
    if a.write:
        write_result("owned_copies.txt", res["lines"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
