"""Sensitivity of the IPOPT closed loop to a tiny start offset, with and without the tie rule.

Each row flies ``GradientPlanner(model)`` over the 300-step paper run from the start moved
north by d (11 offsets from 0 to 1e-6 m) and counts the distinct localization ITAEs (/1e3,
3 decimals). "argmin" is the pick before 9325171 (the least value, the first copy among
exact ties: ``np.lexsort`` of the values, put in place of `uavobs.gradient._pick`), which
the last bits settle when two copies reach a mirror pair of optima; "tie rule" is
`uavobs.gradient._pick`, which settles near-ties by the control. A pick decided by
rounding is decided by the CPU model, so the number of distinct outcomes under offsets
far below any physical meaning measures how host-dependent the loop is.

    python benchmarks/gradient_ties.py [--seeds 0 1] [--write]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _common import write_result  # noqa: E402

from uavobs import Scenario, gradient, simulate  # noqa: E402

OFFSETS = (0.0, 1e-12, -1e-12, 1e-10, -1e-10, 1e-9, -1e-9, 3e-9, 1e-8, -1e-7, 1e-6)


def _argmin_pick(X: np.ndarray, *values: np.ndarray) -> int:
    """The old pick: least values[0], exact ties by values[1], ..., then the first index."""
    return int(np.lexsort(tuple(np.asarray(v) for v in reversed(values)))[0])


def run(seeds=(0, 1), models=("moo2", "moo3")) -> list[str]:
    """One line per (pick rule, model, seed): distinct outcomes over OFFSETS."""
    tie_rule = gradient._pick
    lines = [f"start offsets d [m] (north): {', '.join(f'{d:g}' for d in OFFSETS)}"]
    try:
        for label, pick in (("argmin", _argmin_pick), ("tie rule", tie_rule)):
            gradient._pick = pick
            for model in models:
                for seed in seeds:
                    t0 = time.perf_counter()
                    loc = []
                    for d in OFFSETS:
                        sc = Scenario.paper().replace(uav_start=(20.0, 20.0 + d))
                        run_ = simulate(sc, gradient.GradientPlanner(model), seed=seed)
                        loc.append(round(run_.summary()["itae_localization"] / 1e3, 3))
                    lines.append(
                        f"{label:<8} {model} seed {seed}: {len(set(loc)):2d} distinct "
                        f"localization ITAE/1e3 in [{min(loc):.3f}, {max(loc):.3f}]: "
                        f"{' '.join(f'{v:.3f}' for v in loc)} ({time.perf_counter() - t0:.0f} s)"
                    )
    finally:
        gradient._pick = tie_rule
    return lines


def main(argv: list[str] | None = None) -> int:
    """Print the table (and write results/gradient_ties.txt with --write)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--write", action="store_true", help="write results/gradient_ties.txt")
    a = ap.parse_args(argv)
    lines = run(tuple(a.seeds))
    print("\n".join(lines))
    if a.write:
        write_result("gradient_ties.txt", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
