"""Regenerate ``tests/data/reference_loop.npz``: a short closed loop in the float64 reference.

The paper scenario, MOO1 with NCMOWOA, seed 0, 10 steps, run with the exact kernel sums
(``mmd_method="direct"``) and the pymoo ``Algorithm`` engine (``engine="pymoo"``) — the
slow, plain reference. ``tests/test_speed_regression.py`` runs the same loop with the
default fast settings (series kernel sums, array engine) and compares.

    python benchmarks/make_reference_loop.py [--out tests/data/reference_loop.npz]
"""

from __future__ import annotations

import argparse
import io
import platform
import sys
from pathlib import Path

import numpy as np
import pymoo

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uavobs import Scenario  # noqa: E402
from uavobs._io import atomic_write_bytes  # noqa: E402
from uavobs.planners import ParetoPlanner  # noqa: E402
from uavobs.simulation import simulate  # noqa: E402

SEED = 0
STEPS = 10
KEYS = ("positions", "headings", "estimates", "controls", "j_hat", "f1", "f2", "front_size")


def reference_run():
    """The reference loop: paper scenario, MOO1, NCMOWOA, direct sums, pymoo engine."""
    planner = ParetoPlanner("ncmowoa", "moo1", engine="pymoo", mmd_method="direct")
    return simulate(Scenario.paper(), planner, seed=SEED, steps=STEPS)


def main(argv: list[str] | None = None) -> int:
    """Run the reference loop and write its arrays (no pickle) to ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "tests" / "data" / "reference_loop.npz"))
    args = ap.parse_args(argv)
    run = reference_run()
    arrays = {k: run.arrays[k] for k in KEYS}
    arrays["seed"] = np.array(SEED)
    arrays["steps"] = np.array(STEPS)
    arrays["made_with"] = np.array(
        f"benchmarks/make_reference_loop.py; uavobs planner {run.planner}; "
        f"numpy {np.__version__}; pymoo {pymoo.__version__}; {platform.platform()}"
    )
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(args.out, buf.getvalue())  # the tests read it: never half written
    print(f"wrote {args.out} ({len(buf.getvalue())} bytes): controls {run.controls.tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
