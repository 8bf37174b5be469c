"""``make bench``: every speed benchmark of issue 6, one report, a non-zero exit on a miss.

Runs, in one process (the sweep's workers aside), each with medians of several runs:

1. ``bench_objective``  MOO1 objective throughput against the naive float64 broadcast, with
   the exponential floor (required >= 10x, J-hat within 1e-4 where J-hat <= 10);
2. ``bench_ncmowoa_overhead``  NCMOWOA's framework time against NSGA-II's (<= 0.5x);
3. ``bench_loop``  the full paper loop (<= 15 s; stretch 8 s), its pymoo-engine baseline,
   the profile breakdown and the two-thread experiment;
4. ``bench_sweep``  ``run_sweep`` on 8 runs, 2 workers against 1 (>= 1.7x);
5. ``bench_scaling``  cost against m and against N (Tp + 1) (table and plot; informational).

Writes ``benchmarks/results/bench.md`` (machine, versions, command, every figure) and each
benchmark's own ``results/*.txt`` (and ``scaling.png``). Exit status 1 if a requirement of
items 1-4 fails. ``--quick`` shortens everything (for a smoke test; not a record).

    python benchmarks/run_all.py [--quick] [--only objective,loop,...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop  # noqa: E402
import bench_ncmowoa_overhead  # noqa: E402
import bench_objective  # noqa: E402
import bench_scaling  # noqa: E402
import bench_sweep  # noqa: E402
from _common import RESULTS, machine_lines, write_result  # noqa: E402

from uavobs._io import atomic_write_text  # noqa: E402

BENCHES = ("objective", "overhead", "loop", "sweep", "scaling")


def _settings(quick: bool) -> dict[str, dict]:
    if quick:
        return {
            "objective": dict(repeats=3, n=300),
            "overhead": dict(repeats=3),
            "loop": dict(repeats=1, steps=60),
            "sweep": dict(steps=30, seeds=4),
            "scaling": dict(repeats=1, plot=False),
        }
    return {
        "objective": dict(repeats=9),
        "overhead": dict(repeats=15),
        "loop": dict(repeats=3, steps=300),
        "sweep": dict(steps=300, seeds=8),
        "scaling": dict(repeats=3),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks, print and write the report; 1 if a requirement fails."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (smoke test, no record)")
    ap.add_argument("--only", default=",".join(BENCHES), help=f"subset of {','.join(BENCHES)}")
    a = ap.parse_args(argv)
    only = [b.strip() for b in a.only.split(",") if b.strip()]
    unknown = sorted(set(only) - set(BENCHES))
    if unknown:
        ap.error(f"--only: unknown benchmark(s) {', '.join(unknown)}; choose from {BENCHES}")
    settings = _settings(a.quick)
    command = "python benchmarks/run_all.py" + (" --quick" if a.quick else "")
    if a.only != ",".join(BENCHES):
        command += f" --only {a.only}"
    head = machine_lines(command)
    print("\n".join(head), flush=True)

    modules = {
        "objective": (bench_objective, "objective.txt", "1. MOO1 objective throughput (m = 100)"),
        "overhead": (
            bench_ncmowoa_overhead,
            "ncmowoa_overhead.txt",
            "2. NCMOWOA framework time against NSGA-II",
        ),
        "loop": (bench_loop, "loop.txt", "3. Full paper loop, profile, both cores"),
        "sweep": (bench_sweep, "sweep.txt", "4. Sweeps: 2 workers against 1"),
        "scaling": (bench_scaling, "scaling.txt", "5. Cost growth against m and N (Tp + 1)"),
    }
    results, sections, t_start = {}, [], time.perf_counter()
    for name in only:
        module, fname, title = modules[name]
        print(f"\n== {title}", flush=True)
        t0 = time.perf_counter()
        res = module.run(**settings[name])
        res["seconds"] = time.perf_counter() - t0
        results[name] = res
        print("\n".join(res["lines"]), flush=True)
        if not a.quick:
            write_result(fname, res["lines"], command)
        sections.append((title, res))

    verdicts = []
    figures = {
        "objective": lambda r: f"worst ratio {r['worst_ratio']:.1f}x naive (>= 10x)",
        "overhead": lambda r: f"{r['ratio']:.3f}x NSGA-II (<= 0.5x)",
        "loop": lambda r: (
            f"{r['wall']:.2f} s (<= 15 s, stretch 8 s); pymoo engine {r['pymoo_wall']:.2f} s"
        ),
        "sweep": lambda r: f"{r['speedup']:.2f}x (>= 1.7x)",
    }
    for name, fig in figures.items():
        if name in results:
            ok = results[name]["ok"]
            verdicts.append((name, fig(results[name]), "OK" if ok else "FAIL"))
    total = time.perf_counter() - t_start
    failed = [n for n, _, v in verdicts if v == "FAIL"]

    md = ["# uavobs speed benchmarks (issue 6)", "", "```", *head, "```", ""]
    md += ["| item | measured | verdict |", "|---|---|---|"]
    md += [f"| {n} | {f} | {v} |" for n, f, v in verdicts]
    md += ["", f"Total benchmark time {total:.0f} s.", ""]
    for title, res in sections:
        md += [f"## {title}", "", f"({res['seconds']:.0f} s)", "", "```", *res["lines"], "```", ""]
        if "rows_m" in res:
            md += ["![cost against m and N (Tp + 1)](scaling.png)", ""]
    summary = "all requirements met" if not failed else f"FAILED: {', '.join(failed)}"
    md.append(summary)
    print(f"\n{summary} (total {total:.0f} s)")
    if not a.quick:
        atomic_write_text(RESULTS / "bench.md", "\n".join(md) + "\n")
        print(f"wrote {RESULTS / 'bench.md'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
