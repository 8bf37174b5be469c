"""Cost growth of one closed-loop step against m (samples per cloud) and against N (Tp + 1).

Step problems are taken at 7 points of the paper loop (seed 0, steps 0, 50, ..., 299) and
re-posed with m = 25, 50, 100, 200, 400 compound-eye samples. For each m (medians over the
7 states and ``--repeats`` rounds; every setting, m and (N, Tp) alike, is measured once in
each round, so load that comes and goes spreads over the rows instead of spoiling one):

* the MOO1 objective of one step, 31 batches of 50 candidate controls (1,550 evaluations)
  drawn uniformly in the control bounds, with the default series kernel sums and with the
  exact ("direct") sums (3 batches, scaled to 31: at m = 400 they cost seconds);
* the whole planner step (NCMOWOA array engine + decision), default settings.

Then, at m = 100, the planner step for (N, Tp) = (25, 30), (50, 15), (50, 30), (50, 60),
(100, 30), (100, 60), i.e. N (Tp + 1) = 775 ... 6,100 evaluations per step.

A direct evaluation needs 2 m² kernel exponentials per candidate and grows as m²; the
series needs m exponentials and p m multiply-adds per candidate, its order p set by the
clouds' spread (not by m), so it grows at most linearly in m; the step adds the
algorithm's cost, which does not depend on m at all. Writes the table and ``results/scaling.png``.

    python benchmarks/bench_scaling.py [--repeats 3] [--write]
"""

from __future__ import annotations

import argparse
import io
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, write_result  # noqa: E402

from uavobs import Scenario  # noqa: E402
from uavobs._io import atomic_write_bytes  # noqa: E402
from uavobs.planners import ParetoPlanner  # noqa: E402
from uavobs.simulation import simulate  # noqa: E402

MS = (25, 50, 100, 200, 400)
NTP = ((25, 30), (50, 15), (50, 30), (50, 60), (100, 30), (100, 60))
STEPS = (0, 50, 100, 150, 200, 250, 299)


def _slope(x, y) -> float:
    """Least-squares slope of log y against log x."""
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def _objective_time(problem, U: np.ndarray, n_batches: int) -> float:
    """Wall time [s] of evaluating ``n_batches`` batches of 50 controls from U."""
    t0 = time.perf_counter()
    for b in range(n_batches):
        problem.do(U[50 * b : 50 * (b + 1)], ["F", "G"])
    return time.perf_counter() - t0


def states(scenario: Scenario):
    """The planner states at STEPS of the seed-0 paper loop, re-posed on ``scenario``."""
    run = simulate(Scenario.paper(), ParetoPlanner("ncmowoa", "mmd"), seed=0)
    return [replace(run.state(k), scenario=scenario) for k in STEPS]


def run(repeats: int = 3, plot: bool = True) -> dict:
    """Measure the growth against m and against N (Tp + 1); return lines and the table rows."""
    base = states(Scenario.paper())
    rng = np.random.default_rng(0)
    sc0 = Scenario.paper()
    U = np.column_stack(
        [rng.uniform(*sc0.speed_bounds, 1550), rng.uniform(*sc0.turn_rate_bounds, 1550)]
    )
    # rounds outermost, every setting once per round: a burst of load then spoils one
    # sample of every row, not a whole row (the medians are over the rounds and states)
    sts_m = {m: [replace(s, scenario=sc0.replace(mmd_samples=m)) for s in base] for m in MS}
    t_m: dict[int, dict[str, list[float]]] = {
        m: {"series": [], "direct": [], "step": []} for m in MS
    }
    planners = {(N, Tp): ParetoPlanner("ncmowoa", "mmd", pop_size=N, n_iter=Tp) for N, Tp in NTP}
    t_n: dict[tuple[int, int], list[float]] = {key: [] for key in NTP}
    for _ in range(repeats):
        for m in MS:
            for st in sts_m[m]:
                t_m[m]["series"].append(_objective_time(st.problem("mmd"), U, 31))
                t_m[m]["direct"].append(
                    _objective_time(st.problem("mmd", mmd_method="direct"), U, 3) * 31 / 3
                )
                t0 = time.perf_counter()
                ParetoPlanner("ncmowoa", "mmd").plan(st)
                t_m[m]["step"].append(time.perf_counter() - t0)
        for key in NTP:
            for st in base:
                t0 = time.perf_counter()
                planners[key].plan(st)
                t_n[key].append(time.perf_counter() - t0)
    rows_m = [
        dict(
            m=m,
            series_ms=statistics.median(t_m[m]["series"]) * 1e3,
            direct_ms=statistics.median(t_m[m]["direct"]) * 1e3,
            step_ms=statistics.median(t_m[m]["step"]) * 1e3,
        )
        for m in MS
    ]
    rows_n = [
        dict(N=N, Tp=Tp, evals=N * (Tp + 1), step_ms=statistics.median(t_n[(N, Tp)]) * 1e3)
        for N, Tp in NTP
    ]

    ms = [r["m"] for r in rows_m]
    lines = [
        f"per-step cost against m (medians over {len(STEPS)} states of the seed-0 paper loop "
        f"x {repeats} rounds; 1,550 evaluations per step):",
        "   m | objective, series | objective, direct | step (series, array engine) | "
        "exponentials/step series | direct",
    ]
    for r in rows_m:
        m = r["m"]
        lines.append(
            f"{m:4d} | {r['series_ms']:10.2f} ms     | {r['direct_ms']:10.1f} ms     | "
            f"{r['step_ms']:10.2f} ms                | {1550 * m + m * m:12.3g}           | "
            f"{1550 * 2 * m * m + m * m:.3g}"
        )
    s_ser = _slope(ms, [r["series_ms"] for r in rows_m])
    s_dir = _slope(ms, [r["direct_ms"] for r in rows_m])
    s_step = _slope(ms, [r["step_ms"] for r in rows_m])
    s_ser_hi = _slope(ms[2:], [r["series_ms"] for r in rows_m[2:]])
    lines.append(
        f"log-log slopes over m = {ms[0]}..{ms[-1]}: direct {s_dir:.2f} (m²: 2), series "
        f"{s_ser:.2f} ({s_ser_hi:.2f} over m >= 100), whole step {s_step:.2f}"
    )
    lines.append(
        "where it does not grow as m²: only the exact sums do (2 m² exponentials per "
        "candidate). The series objective grows at most linearly — m exponentials and p m "
        "multiply-adds per candidate, the order p set by the clouds' spread, not by m, and "
        "the m² term k(x, x) paid once per step — and below linearly up to m = 400 here "
        f"(slope {s_ser_hi:.2f} over m >= 100), because each of its ~2p + 20 numpy passes "
        "per batch has a fixed cost that a longer pass amortises; the whole step grows "
        "slower still, as NCMOWOA's own cost (the step minus the objective, "
        f"{rows_m[0]['step_ms'] - rows_m[0]['series_ms']:.1f} ms at m = {ms[0]}) does not "
        "depend on m."
    )
    lines.append("per-step cost against N (Tp + 1) at m = 100:")
    lines.append("   N |  Tp | evaluations | step       | per evaluation")
    for r in rows_n:
        lines.append(
            f"{r['N']:4d} | {r['Tp']:3d} | {r['evals']:11d} | {r['step_ms']:7.2f} ms | "
            f"{r['step_ms'] / r['evals'] * 1e3:6.2f} us"
        )
    s_n = _slope([r["evals"] for r in rows_n], [r["step_ms"] for r in rows_n])
    by_tp = [r for r in rows_n if r["N"] == 50]
    by_n = [r for r in rows_n if r["Tp"] == 30]
    s_tp = _slope([r["Tp"] + 1 for r in by_tp], [r["step_ms"] for r in by_tp])
    s_nn = _slope([r["N"] for r in by_n], [r["step_ms"] for r in by_n])
    lines.append(
        f"log-log slopes: against N (Tp + 1) overall {s_n:.2f} (linear: 1); against Tp + 1 at "
        f"N = 50 {s_tp:.2f}; against N at Tp = 30 {s_nn:.2f}. Linear in Tp: every iteration "
        "costs the same. Below linear in N: an iteration is ~40 numpy/pymoo calls whose "
        "fixed cost does not grow with the batch, so bigger populations cost less per "
        "evaluation (the sort of 2N points grows as N log N but is small)."
    )
    if plot:
        path = _plot(rows_m, rows_n)
        lines.append(f"plot: {path.relative_to(RESULTS.parents[1])}")
    return dict(lines=lines, ok=None, rows_m=rows_m, rows_n=rows_n)


def _plot(rows_m, rows_n) -> Path:
    """The two panels (against m, log-log; against N (Tp + 1)) as results/scaling.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    m = np.array([r["m"] for r in rows_m], float)
    for key, label, mk in (
        ("direct_ms", "objective, exact sums", "s"),
        ("series_ms", "objective, series (default)", "o"),
        ("step_ms", "whole step (default)", "^"),
    ):
        a.loglog(m, [r[key] for r in rows_m], mk + "-", label=label)
    d0 = rows_m[2]["direct_ms"]
    s0 = rows_m[2]["series_ms"]
    a.loglog(m, d0 * (m / 100) ** 2, "k:", lw=1, label="∝ m²")
    a.loglog(m, s0 * (m / 100), "k--", lw=1, label="∝ m")
    a.set_xticks(m, [str(int(v)) for v in m])
    a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    a.set_xlabel("m (samples per cloud)")
    a.set_ylabel("ms per step (1,550 evaluations)")
    a.set_title("cost against m")
    a.legend(fontsize=8)
    a.grid(True, which="both", alpha=0.3)
    e = np.array([r["evals"] for r in rows_n], float)
    t = np.array([r["step_ms"] for r in rows_n])
    b.plot(e, t, "o", label="whole step (default), m = 100")
    k = float(np.sum(e * t) / np.sum(e * e))
    b.plot([0, e.max() * 1.05], [0, k * e.max() * 1.05], "k--", lw=1, label="∝ N (Tp + 1)")
    for r in rows_n:
        b.annotate(f"N={r['N']}, Tp={r['Tp']}", (r["evals"], r["step_ms"]), fontsize=7)
    b.set_xlabel("evaluations per step, N (Tp + 1)")
    b.set_ylabel("ms per step")
    b.set_title("cost against N (Tp + 1)")
    b.legend(fontsize=8)
    b.grid(True, alpha=0.3)
    fig.tight_layout()
    path = RESULTS / "scaling.png"
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())  # never a half-written figure
    return path


def main(argv: list[str] | None = None) -> int:
    """Print the tables (and write results/scaling.txt and the plot with --write)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write", action="store_true", help="write results/scaling.{txt,png}")
    a = ap.parse_args(argv)
    res = run(a.repeats, plot=a.write)
    print("\n".join(res["lines"]))
    if a.write:
        write_result("scaling.txt", res["lines"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
