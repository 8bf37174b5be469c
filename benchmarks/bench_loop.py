"""The full paper loop: MOO1, NCMOWOA, 300 steps, N = 50, Tp = 30, m = 100, in seconds.

``simulate(Scenario.paper(), ParetoPlanner("ncmowoa", "mmd"), seed=0)`` — the defaults:
series kernel sums and NCMOWOA's array engine — timed ``--repeats`` times (median), against
the same loop with the pymoo ``Algorithm`` engine in the same process (the same result,
checked). Then one instrumented run for the profile breakdown (objective, algorithm,
decision, EKF, bookkeeping) and an experiment with both cores: the candidate batch of
every evaluation split over two threads (numpy releases the GIL in its loops; the values
are per-candidate, so the result is the same). Exits 1 if the loop takes more than
``--limit`` (15 s, issue 6 item 3; stretch goal 8 s).

    python benchmarks/bench_loop.py [--repeats 3] [--steps 300] [--write]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import sys
import time
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import write_result  # noqa: E402

from uavobs import Scenario  # noqa: E402
from uavobs.planners import ParetoPlanner  # noqa: E402
from uavobs.simulation import simulate  # noqa: E402

LIMIT_S = 15.0
STRETCH_S = 8.0
COMPARED = ("positions", "controls", "j_hat", "estimates", "front_size", "n_evals")


def paper_loop(steps: int, seed: int = 0, **planner_kwargs):
    """One paper loop; returns (wall seconds, Run)."""
    t0 = time.perf_counter()
    run = simulate(
        Scenario.paper(), ParetoPlanner("ncmowoa", "mmd", **planner_kwargs), seed=seed, steps=steps
    )
    return time.perf_counter() - t0, run


def same_run(a, b) -> bool:
    """Whether two runs have bit-identical trajectories and decisions."""
    return all(np.array_equal(a.arrays[k], b.arrays[k]) for k in COMPARED)


class _Patch:
    """Wrap methods/functions with wall-time accumulators; restore them on exit."""

    def __init__(self, targets: dict[str, tuple[object, str]]) -> None:
        self.targets = targets
        self.acc: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.saved: list[tuple[object, str, object]] = []

    def __enter__(self) -> _Patch:
        for label, (owner, name) in self.targets.items():
            fn = getattr(owner, name)
            self.saved.append((owner, name, fn))

            def wrapper(*args, _fn=fn, _label=label, **kwargs):
                t0 = time.perf_counter()
                try:
                    return _fn(*args, **kwargs)
                finally:
                    self.acc[_label] += time.perf_counter() - t0
                    self.calls[_label] += 1

            setattr(owner, name, functools.wraps(fn)(wrapper))
        return self

    def __exit__(self, *exc: object) -> None:
        for owner, name, fn in reversed(self.saved):
            setattr(owner, name, fn)


def profile(steps: int) -> tuple[list[str], dict[str, float]]:
    """One instrumented default loop; the wall time split by stage, in ms per step."""
    import uavobs.estimation as est
    import uavobs.planners as pl
    import uavobs.problems.step as stp

    targets = {
        "plan": (pl.ParetoPlanner, "plan"),
        "setup": (pl.ParetoPlanner, "problem"),
        "solve": (pl.ParetoPlanner, "_solve"),
        "evaluate": (stp.StepProblem, "_evaluate"),
        "jhat": (stp.StepProblem, "j_hat"),
        "ekf": (est.BiasEKF, "step"),
    }
    with _Patch(targets) as p:
        wall, _ = paper_loop(steps)
    a = p.acc
    parts = {
        "objective (StepProblem._evaluate: J-hat, f1, barrier; 1,550 per step)": a["evaluate"],
        "algorithm (NCMOWOA array engine, without the objective)": a["solve"] - a["evaluate"],
        "step problem set-up (compound-eye draw, x cloud, series moments of x)": a["setup"],
        "decision (feasible first front, TOPSIS-CRITIC, J-hat of the choice)": a["plan"]
        - a["setup"]
        - a["solve"],
        "EKF (BiasEKF.step)": a["ekf"],
        "bookkeeping (simulate: state, motion, measurement, records)": wall - a["plan"] - a["ekf"],
    }
    lines = [
        f"profile of one instrumented default loop ({steps} steps, {wall:.2f} s wall, "
        f"{wall / steps * 1e3:.2f} ms/step; the timers add ~0.1 ms/step):"
    ]
    for label, t in parts.items():
        lines.append(f"  {label:80s} {t / steps * 1e3:6.2f} ms/step  {t / wall * 100:5.1f} %")
    jhat_ms = a["jhat"] / steps * 1e3
    lines.append(f"  (of the decision, J-hat of the chosen control: {jhat_ms:.2f} ms/step)")
    return lines, {k: v / steps for k, v in parts.items()}


def threads_experiment(steps: int, rounds: int = 2) -> list[str]:
    """The candidate batch split over two threads in every J-hat evaluation, against serial."""
    from uavobs.observability import MMDObservability

    serial_fn = MMDObservability.mmd_squared
    pool = ThreadPoolExecutor(2)

    def threaded(self, points):
        P = np.atleast_2d(np.asarray(points, dtype=float))
        if len(P) < 8:
            return serial_fn(self, P)
        h = len(P) // 2
        other = pool.submit(serial_fn, self, P[h:])
        return np.concatenate([serial_fn(self, P[:h]), other.result()])

    t = {"serial": [], "2 threads": []}
    runs = {}
    try:
        for _ in range(rounds):
            for mode in t:
                MMDObservability.mmd_squared = threaded if mode != "serial" else serial_fn
                w, runs[mode] = paper_loop(steps)
                t[mode].append(w)
    finally:
        MMDObservability.mmd_squared = serial_fn
        pool.shutdown()
    ms, mt = statistics.median(t["serial"]), statistics.median(t["2 threads"])
    same = same_run(runs["serial"], runs["2 threads"])
    if ms / mt >= 1.1:
        verdict = "threads help here; the planner could use them"
    else:
        verdict = (
            "no gain, the planner stays serial: each numpy pass works on ~2,500 numbers "
            "(25 candidates x 100 samples), too short for the thread hand-off and the GIL "
            "taken between passes; the second core pays off in sweeps (item 4)"
        )
    return [
        f"both cores, threads over the candidate batch ({steps} steps, {rounds} rounds, median): "
        f"serial {ms:.2f} s, 2 threads {mt:.2f} s (speed-up {ms / mt:.2f}x; same result: "
        f"{same}) -> {verdict}"
    ]


def run(repeats: int = 3, steps: int = 300, limit: float = LIMIT_S, threads: bool = True) -> dict:
    """Time the loop, the pymoo-engine baseline, the profile and the threads experiment."""
    paper_loop(5)  # warm-up
    # the default and the pymoo-engine baseline alternate, so both medians see the same load
    walls, walls_pymoo, fast, slow = [], [], None, None
    for _ in range(repeats):
        w, fast = paper_loop(steps)
        walls.append(w)
        w, slow = paper_loop(steps, engine="pymoo")
        walls_pymoo.append(w)
    wall = statistics.median(walls)
    w_pymoo = statistics.median(walls_pymoo)
    ok = wall <= limit
    lines = [
        f"paper loop, {steps} steps, N = 50, Tp = 30 (1,550 evaluations/step), m = 100, seed 0",
        f"default (array engine, series sums): median {wall:.2f} s of {repeats} "
        f"({', '.join(f'{w:.2f}' for w in walls)}), {wall / steps * 1e3:.1f} ms/step "
        f"(limit {limit:g} s, stretch {STRETCH_S:g} s) {'OK' if ok else 'FAIL'}"
        f"{', stretch met' if wall <= STRETCH_S else ''}",
        f"baseline, pymoo Algorithm engine, same process, alternating with the default: "
        f"median {w_pymoo:.2f} s of {repeats} ({', '.join(f'{w:.2f}' for w in walls_pymoo)}), "
        f"{w_pymoo / steps * 1e3:.1f} ms/step -> default is {w_pymoo / wall:.2f}x faster; "
        f"identical trajectory and decisions: {same_run(fast, slow)}",
        "planner time per step (Run.step_time, last repeat): "
        f"mean {np.mean(fast.step_time) * 1e3:.2f} ms, max {np.max(fast.step_time) * 1e3:.2f} ms",
    ]
    prof_lines, parts = profile(steps)
    lines += prof_lines
    if threads:
        lines += threads_experiment(min(steps, 100))
    return dict(lines=lines, ok=ok, wall=wall, pymoo_wall=w_pymoo, profile=parts)


def main(argv: list[str] | None = None) -> int:
    """Print the figures (and write results/loop.txt with --write); exit 1 over the limit."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--limit", type=float, default=LIMIT_S)
    ap.add_argument("--no-threads", action="store_true", help="skip the threads experiment")
    ap.add_argument("--write", action="store_true", help="write benchmarks/results/loop.txt")
    a = ap.parse_args(argv)
    res = run(a.repeats, a.steps, a.limit, threads=not a.no_threads)
    print("\n".join(res["lines"]))
    if a.write:
        write_result("loop.txt", res["lines"])
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
