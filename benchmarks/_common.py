"""Shared helpers of the benchmark scripts: machine description, timing, result files."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def machine_lines(command: Sequence[str] | str | None = None) -> list[str]:
    """Lines describing this machine, the versions and the command, for a results file."""
    import pymoo

    if command is None:
        command = [Path(sys.executable).name, *sys.argv]
    if not isinstance(command, str):
        command = " ".join(shlex.quote(c) for c in command)
    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "n/a"
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next(ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    threads = {k: os.environ.get(k, "unset") for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    return [
        f"command: {command}  (cwd {ROOT})",
        f"platform: {platform.platform()}",
        f"cpu: {cpu}; nproc: {os.cpu_count()}; load average at start: {load}",
        f"python {platform.python_version()}, numpy {np.__version__}, pymoo {pymoo.__version__}; "
        + ", ".join(f"{k}={v}" for k, v in threads.items()),
        f"date: {_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%dT%H:%M:%SZ')}",
    ]


def median_time(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Median wall time [s] of ``repeats`` calls of ``fn`` and all the times."""
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def exp_cost(n: int = 1 << 22, repeats: int = 7) -> float:
    """Measured cost [s] of one float64 exponential: np.exp on a large array, median."""
    x = -np.random.default_rng(0).random(n) * 10.0
    out = np.empty_like(x)
    np.exp(x, out=out)
    t, _ = median_time(lambda: np.exp(x, out=out), repeats)
    return t / n


def write_result(name: str, lines: Sequence[str], command: str | None = None) -> Path:
    """Write ``benchmarks/results/<name>`` with the machine description, then ``lines``."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / name
    head = ["# " + ln for ln in machine_lines(command)]
    tmp = path.with_name(path.name + ".tmp")  # written whole, then renamed: never half written
    tmp.write_text("\n".join([*head, *lines]) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path
