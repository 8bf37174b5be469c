"""Closed-loop speed of two commits, alternating, and whether their runs are bit-identical.

Each commit is exported (``git archive``) to a temporary folder; then one closed loop
(``simulate(Scenario.paper(), ParetoPlanner(algorithm, objective), seed, steps)``) runs in
a fresh subprocess per commit and round, the two sides alternating and their order flipped
every round, so that a burst of load on a shared machine falls on both. Reports each
side's wall times, the ratio of the medians and the median of the per-round ratios, and
compares every array of the two sides' last runs but ``step_time`` bit for bit.

    python benchmarks/ab_commits.py 5791955 HEAD --objective mmd --steps 300 --rounds 7
    python benchmarks/ab_commits.py 5791955 HEAD --objective separation --steps 60 --rounds 9
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ONE_LOOP = r"""
import json, sys, time
import numpy as np
import uavobs
from uavobs import Scenario, simulate
from uavobs.planners import ParetoPlanner
algorithm, objective, steps, seed, out = sys.argv[1:6]
planner = ParetoPlanner(algorithm, objective)
t0 = time.perf_counter()
run = simulate(Scenario.paper(), planner, seed=int(seed), steps=int(steps))
wall = time.perf_counter() - t0
np.savez(out, **{k: v for k, v in run.arrays.items() if k != "step_time"})
print(json.dumps({"wall": wall, "file": uavobs.__file__}))
"""


def export(rev: str, into: Path) -> str:
    """Extract commit ``rev`` of this repository into ``into``; returns its full hash."""
    full = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--verify", f"{rev}^{{commit}}"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    into.mkdir(parents=True)
    tar_path = into / "src.tar"
    subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar_path), full],
        check=True,
    )
    with tarfile.open(tar_path) as tar:
        tar.extractall(into, filter="data")
    tar_path.unlink()
    return full


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base", help="the baseline commit (A)")
    ap.add_argument("new", nargs="?", default="HEAD", help="the changed commit (B)")
    ap.add_argument("--algorithm", default="ncmowoa")
    ap.add_argument("--objective", default="mmd")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=7)
    a = ap.parse_args()
    if a.rounds < 1 or a.steps < 1:
        ap.error("--rounds and --steps: must be integers >= 1")
    with tempfile.TemporaryDirectory(prefix="uavobs-ab-") as tmp:
        trees, walls, outs = {}, {"A": [], "B": []}, {}
        for side, rev in (("A", a.base), ("B", a.new)):
            trees[side] = Path(tmp) / side
            full = export(rev, trees[side])
            print(f"{side}: {rev} = {full[:10]}")
            outs[side] = Path(tmp) / f"{side}.npz"
        script = Path(tmp) / "one_loop.py"
        script.write_text(ONE_LOOP)
        for r in range(a.rounds):
            for side in ("A", "B") if r % 2 == 0 else ("B", "A"):
                env = dict(os.environ, PYTHONPATH=str(trees[side]))
                argv = [a.algorithm, a.objective, str(a.steps), str(a.seed), str(outs[side])]
                res = subprocess.run(
                    [sys.executable, str(script), *argv],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                )
                d = json.loads(res.stdout.strip().splitlines()[-1])
                if not d["file"].startswith(str(trees[side])):
                    raise RuntimeError(f"side {side} imported {d['file']}, not its own tree")
                walls[side].append(d["wall"])
        import numpy as np

        A, B = np.load(outs["A"]), np.load(outs["B"])
        same = set(A.files) == set(B.files) and all(
            A[k].tobytes() == B[k].tobytes() for k in A.files
        )
    ma, mb = statistics.median(walls["A"]), statistics.median(walls["B"])
    ratios = [x / y for x, y in zip(walls["A"], walls["B"], strict=True)]
    print(
        f"{a.algorithm} {a.objective}, {a.steps} steps, seed {a.seed}, {a.rounds} rounds "
        "(one subprocess per run, the order flipped every round)"
    )
    for side in ("A", "B"):
        times = " ".join(f"{w:.2f}" for w in walls[side])
        print(f"  {side}: {times}  median {statistics.median(walls[side]):.3f} s")
    print(
        f"  A / B: ratio of medians {ma / mb:.3f}x; per-round ratios median "
        f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})"
    )
    print(f"  every Run array but step_time bit-identical: {same}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import run_recorded

    run_recorded(main)
