"""BiasUKF against the paper's EKF from priors of growing width (σ0 = 100 m, 1 km, 10 km).

The closed loop with GridPlanner(n=21), the paper's scenario with ``estimate_cov_start``
widened on both position axes, seeds 0-3, 300 steps; prints each run's final localization
error [m]. README's known gaps quote it.

    python benchmarks/ukf_diffuse_prior.py
"""

from __future__ import annotations

import argparse
import time

from uavobs.planners import GridPlanner
from uavobs.scenario import Scenario
from uavobs.simulation import simulate


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    base = Scenario.paper()
    for sigma in (100.0, 1000.0, 10000.0):
        var = sigma**2
        sc = base.replace(estimate_cov_start=(var, var, base.estimate_cov_start[2]))
        for filt in ("ekf", "ukf"):
            t0 = time.perf_counter()
            errors = [
                simulate(sc, GridPlanner(n=21), seed=s, filter=filt).localization_error[-1]
                for s in range(4)
            ]
            print(
                f"sigma0 {sigma:>7g} m  {filt}: final localization errors [m] "
                + ", ".join(f"{e:.3g}" for e in errors)
                + f" ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
