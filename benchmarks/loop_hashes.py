"""A numeric-change guard: SHA-256 of every non-timing array of 30 seeded short closed loops.

Run it before and after a change that should not move any result (a refactor, a speed
change, a new option with the old default); the TOTAL line must be the same. The loops:
the five paper algorithms (``ncmowoa``, ``mopso``, ``nsga2``, ``moedo``, ``nsga3``) in
``ParetoPlanner`` on MOO1 and MOO2, 25 steps each; ``GradientPlanner`` on MOO2 and MOO3,
weighted (40 steps) and epsilon-constraint (5 steps), and on MOO1 (5 steps); seeds 0 and 5
each. About 2 minutes on 2 cores. The hashes depend on numpy's SIMD level and version (as
the README's Known gaps say): compare runs on one machine and environment, e.g. two clones,

    PYTHONPATH=<clone> python benchmarks/loop_hashes.py

``benchmarks/ab_commits.py`` compares two commits' full paper loops, and their speed.
"""

from __future__ import annotations

import hashlib

import numpy as np

from uavobs import Scenario
from uavobs.gradient import GradientPlanner
from uavobs.planners import ParetoPlanner
from uavobs.simulation import simulate


def cases():
    """(name, planner factory, steps) of every loop, in order."""
    out = []
    for model in ("moo1", "moo2"):
        for alg in ("ncmowoa", "mopso", "nsga2", "moedo", "nsga3"):
            out.append((f"{model}-{alg}", lambda m=model, a=alg: ParetoPlanner(a, m), 25))
    for obj in ("moo2", "moo3"):
        out.append((f"grad-{obj}", lambda o=obj: GradientPlanner(o), 40))
        out.append((f"grad-{obj}-eps", lambda o=obj: GradientPlanner(o, method="epsilon"), 5))
    out.append(("grad-moo1", lambda: GradientPlanner("moo1"), 5))
    return out


def run_hash(run) -> bytes:
    """SHA-256 of a run's arrays but its timings, by name, with dtype and bytes."""
    h = hashlib.sha256()
    for name in sorted(run.arrays):
        if "time" in name:
            continue
        a = np.ascontiguousarray(run.arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(a.tobytes())
    return h.digest()


def main() -> None:
    total = hashlib.sha256()
    for name, make, steps in cases():
        for seed in (0, 5):
            digest = run_hash(simulate(Scenario.paper(), make(), seed=seed, steps=steps))
            print(name, seed, digest.hex()[:16], flush=True)
            total.update(digest)
    print("TOTAL", total.hexdigest())


if __name__ == "__main__":
    main()
