"""Shared helpers of the benchmark scripts: machine description, timing, result files."""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import io
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from uavobs._io import atomic_write_text, check_not_folders

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


class Keep:
    """Wrap a planner to keep the step states it is asked to plan and the plans it gives
    (``simulate`` keeps only the arrays)."""

    def __init__(self, planner) -> None:
        self.planner, self.states, self.plans = planner, [], []

    def plan(self, state):
        self.states.append(state)
        self.plans.append(self.planner.plan(state))
        return self.plans[-1]

    def describe(self):
        return self.planner.describe()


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
        f"cpu: {cpu}; nproc: {os.cpu_count()}; load average (1, 5, 15 min) when written: {load}",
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
    """Write ``benchmarks/results/<name>`` with the machine description, then ``lines``
    (through a temporary file and a rename: never half written)."""
    path = RESULTS / name
    head = ["# " + ln for ln in machine_lines(command)]
    atomic_write_text(path, "\n".join([*head, *lines]) + "\n")
    return path


class _Tee(io.TextIOBase):
    """A text stream that writes to ``stream`` and keeps a copy."""

    def __init__(self, stream: io.TextIOBase) -> None:
        self.stream, self.copy = stream, io.StringIO()

    def write(self, s: str) -> int:
        self.copy.write(s)
        return self.stream.write(s)

    def flush(self) -> None:
        self.stream.flush()


def run_recorded(main: Callable[[], object]) -> object:
    """Run a print-only benchmark script's ``main()`` with an ``--out PATH`` option of its own.

    Everything else on the command line is left to the script's parser. Without ``--out`` the
    script only prints; with it, what it prints is also written to PATH, headed by the line
    ``$ python benchmarks/<script> <args>``, through a temporary file and a rename once
    ``main`` has returned: a run that fails or is killed writes nothing, where a shell
    redirection would leave half a file.
    """
    # no abbreviations: "--o" must stay the script's own option (e.g. --objective)
    ap = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    ap.add_argument("--out", default=None)
    known, rest = ap.parse_known_args(sys.argv[1:])
    if known.out is not None:
        check_not_folders([known.out], "--out")  # refused now, not after the run
    script = Path(sys.argv[0]).resolve()
    try:
        shown = script.relative_to(ROOT).as_posix()
    except ValueError:
        shown = str(script)
    sys.argv = [sys.argv[0], *rest]
    if {"-h", "--help"} & set(rest):
        print(
            f"{shown} also takes --out PATH: write what it prints to PATH as well, atomically, "
            "when the run completes\n"
        )
    if known.out is None:
        return main()
    tee = _Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        result = main()
    head = "$ " + shlex.join(["python", shown, *rest]) + "\n"
    atomic_write_text(known.out, head + tee.copy.getvalue())
    return result
