"""The survival kernels of ``uavobs.algorithms._survival`` against pymoo's, in one process.

1. Per call, interleaved, median of ``--repeats`` rounds: pymoo's "cd" crowding
   (``get_crowding_function("cd")``) against `CrowdingDistance` on two-objective fronts of
   51 and 100 points; pymoo's ``NonDominatedSorting`` against `NonDominatedFronts` on 95
   points (stopping at 50 ranked, as NCESS asks); pymoo's ``randomized_argsort`` against
   ours on 50 values. Each pair is checked to give the same answer.
2. The planner step: the first ``--steps`` step problems of the paper loop (MOO1, seed 0)
   are solved by NCMOWOA's array engine with pymoo's kernels and with ours, alternating
   per step (the order flipped every other step), ``--rounds`` times; the results are
   checked equal bit for bit. The objective's own time, measured on the same candidate
   batches in the same rounds, is subtracted to give the algorithm's part.

    python benchmarks/bench_survival.py [--repeats 7] [--steps 40] [--rounds 3] [--write]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import write_result  # noqa: E402
from pymoo.operators.survival.rank_and_crowding.metrics import (  # noqa: E402
    get_crowding_function,
)
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting  # noqa: E402
from pymoo.util.randomized_argsort import randomized_argsort as pymoo_argsort  # noqa: E402

import uavobs.algorithms.ncmowoa as ncm  # noqa: E402
from uavobs import Scenario  # noqa: E402
from uavobs.algorithms._survival import (  # noqa: E402
    CrowdingDistance,
    NonDominatedFronts,
    randomized_argsort,
)
from uavobs.planners import ParetoPlanner, _direct_evaluate  # noqa: E402
from uavobs.simulation import simulate  # noqa: E402


def _per_call(fn, number: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time [µs] of ``number`` calls."""
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeats)) / number * 1e6


def _pair(label: str, p: float, o: float) -> str:
    return f"  {label:36s} pymoo {p:7.1f}, ours {o:7.1f} ({p / o:.2f}x)"


def kernel_lines(repeats: int) -> list[str]:
    rng = np.random.default_rng(0)
    lines = [f"per call, median of {repeats} interleaved rounds (µs):"]
    pymoo_cd, ours_cd = get_crowding_function("cd"), CrowdingDistance()
    for n in (51, 100):
        x = np.sort(rng.random(n))
        F = np.column_stack([x, 1.0 - np.sqrt(x)])
        assert np.array_equal(pymoo_cd.do(F), ours_cd.do(F))
        t = {"pymoo": [], "ours": []}
        for _ in range(repeats):
            t["pymoo"].append(_per_call(lambda F=F: pymoo_cd.do(F), 2000, 1))
            t["ours"].append(_per_call(lambda F=F: ours_cd.do(F), 2000, 1))
        p, o = statistics.median(t["pymoo"]), statistics.median(t["ours"])
        lines.append(
            f"  crowding distance, {n:3d}-point front: pymoo {p:7.1f}, ours {o:7.1f} ({p / o:.2f}x)"
        )
    x = rng.random(95)
    F = np.column_stack([x, 1.0 - np.sqrt(x) + 0.02 * rng.random(95)])
    pymoo_nds, ours_nds = NonDominatedSorting(), NonDominatedFronts()
    a, b = pymoo_nds.do(F, n_stop_if_ranked=50), ours_nds.do(F, n_stop_if_ranked=50)
    assert all(np.array_equal(u, v) for u, v in zip(a, b, strict=True))
    t = {"pymoo": [], "ours": []}
    for _ in range(repeats):
        t["pymoo"].append(_per_call(lambda: pymoo_nds.do(F, n_stop_if_ranked=50), 2000, 1))
        t["ours"].append(_per_call(lambda: ours_nds.do(F, n_stop_if_ranked=50), 2000, 1))
    p, o = statistics.median(t["pymoo"]), statistics.median(t["ours"])
    lines.append(
        f"  non-dominated fronts, 95 points:    pymoo {p:7.1f}, ours {o:7.1f} ({p / o:.2f}x)"
    )
    A = rng.random(50)
    g1, g2 = np.random.default_rng(1), np.random.default_rng(1)
    assert np.array_equal(
        pymoo_argsort(A, method="numpy", order="descending", random_state=g1),
        randomized_argsort(A, order="descending", random_state=g2),
    )
    t = {"pymoo": [], "ours": []}
    for _ in range(repeats):
        t["pymoo"].append(
            _per_call(
                lambda: pymoo_argsort(A, method="numpy", order="descending", random_state=g1),
                2000,
                1,
            )
        )
        t["ours"].append(
            _per_call(lambda: randomized_argsort(A, order="descending", random_state=g2), 2000, 1)
        )
    p, o = statistics.median(t["pymoo"]), statistics.median(t["ours"])
    lines.append(
        f"  randomized argsort, 50 values:      pymoo {p:7.1f}, ours {o:7.1f} ({p / o:.2f}x)"
    )
    return lines


def _pymoo_argsort(A, order="ascending", random_state=None):
    return pymoo_argsort(A, method="numpy", order=order, random_state=random_state)


KERNELS = {
    "pymoo": (get_crowding_function, NonDominatedSorting, _pymoo_argsort),
    "ours": (ncm.crowding_function, ncm.NonDominatedFronts, ncm.randomized_argsort),
}


def _use(side: str) -> None:
    ncm.crowding_function, ncm.NonDominatedFronts, ncm.randomized_argsort = KERNELS[side]


def step_lines(steps: int, rounds: int) -> list[str]:
    """The planner-step A/B (item 2 of the module docstring)."""
    captured = []
    solve = ParetoPlanner._solve

    def record(self, problem, seed, scenario):
        captured.append((problem, int(seed), self.options(scenario)))
        return solve(self, problem, seed, scenario)

    ParetoPlanner._solve = record
    try:
        simulate(Scenario.paper(), ParetoPlanner("ncmowoa", "mmd"), seed=0, steps=steps)
    finally:
        ParetoPlanner._solve = solve
    batches: list[list[np.ndarray]] = []
    for problem, seed, opts in captured:
        evaluate, seen = _direct_evaluate(problem), []

        def recording(X, evaluate=evaluate, seen=seen):
            seen.append(X.copy())
            return evaluate(X)

        ncm.ncmowoa_arrays(problem, 50, 30, seed, evaluate=recording, **opts)
        batches.append(seen)

    per_round = {"pymoo": [], "ours": [], "objective": []}
    try:
        for r in range(rounds):
            acc = dict.fromkeys(per_round, 0.0)
            for i, (problem, seed, opts) in enumerate(captured):
                out = {}
                for side in ("pymoo", "ours") if (i + r) % 2 else ("ours", "pymoo"):
                    _use(side)
                    evaluate = _direct_evaluate(problem)
                    t0 = time.perf_counter()
                    out[side] = ncm.ncmowoa_arrays(problem, 50, 30, seed, evaluate=evaluate, **opts)
                    acc[side] += time.perf_counter() - t0
                a, b = out["pymoo"], out["ours"]
                assert np.array_equal(a.X, b.X) and np.array_equal(a.F, b.F)
                assert np.array_equal(a.opt, b.opt), f"step {i}: the kernels changed the result"
                evaluate = _direct_evaluate(problem)
                t0 = time.perf_counter()
                for X in batches[i]:
                    evaluate(X)
                acc["objective"] += time.perf_counter() - t0
            for k, v in acc.items():
                per_round[k].append(v / len(captured) * 1e3)
    finally:
        _use("ours")
    med = {k: statistics.median(v) for k, v in per_round.items()}
    obj = med["objective"]
    ratios = [o / p for o, p in zip(per_round["ours"], per_round["pymoo"], strict=True)]
    return [
        f"planner step, first {steps} steps of the paper loop (MOO1, NCMOWOA array engine, "
        f"seed 0), alternating per step, median of {rounds} rounds; same results: True",
        f"  step with pymoo's kernels {med['pymoo']:.2f} ms, with ours {med['ours']:.2f} ms "
        f"(ratio per round {', '.join(f'{x:.3f}' for x in ratios)})",
        f"  objective alone {obj:.2f} ms -> algorithm's part {med['pymoo'] - obj:.2f} ms "
        f"against {med['ours'] - obj:.2f} ms",
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--write", action="store_true", help="write results/survival.txt")
    a = parser.parse_args(argv)
    lines = kernel_lines(a.repeats) + step_lines(a.steps, a.rounds)
    print("\n".join(lines))
    if a.write:
        write_result("survival.txt", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
