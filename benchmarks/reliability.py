"""Reliability of the closed loop: many Monte Carlo runs without NaN or divergence, and the
EKF's consistency (NEES, NIS inside their 95 % bands after burn-in).

Planner: GridPlanner(objective="mmd", n=21), an exhaustive 21 x 21 grid over (speed, turn
rate) on the MOO1 step problem picked by TOPSIS-CRITIC. It is the metaheuristic-free
reference planner, deterministic given the step's common random numbers, and fast enough
for 1,000 full 300-step runs on 2 cores; the EKF, sensor and noise are those of every run.

    python benchmarks/reliability.py [--runs 1000] [--jobs 2] [--burn-in 20]
        [--initial paper|random] [--filter ekf|iekf|ukf]

Two diagnostics of the NEES result (defaults: the paper's setting): ``--initial random``
draws each run's initial estimate from N(truth, P0) (``simulate(initial_estimate="random")``,
the seed's own stream), as the textbook NEES test assumes, instead of the paper's fixed start whose
error alone has NEES 4.32; ``--filter iekf`` replaces the EKF's update by an iterated EKF
(Gauss-Newton on the update's MAP cost, Bar-Shalom, Li & Kirubarajan 2001, sec. 10.5.2; at
most 10 iterations, NIS from the prior linearisation; defined here only for the test) and
``--filter ukf`` runs the library's unscented filter ``uavobs.estimation.BiasUKF``.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time

import numpy as np
from joblib import Parallel, delayed

import uavobs.simulation as simulation
from uavobs import Scenario
from uavobs.estimation import BiasEKF, chi2_band, measurement_function, measurement_jacobian
from uavobs.planners import GridPlanner
from uavobs.sensing import wrap


class IteratedBiasEKF(BiasEKF):
    """BiasEKF with the iterated (Gauss-Newton) update; for the NEES diagnostic only."""

    max_iterations = 10
    tol = 1e-10

    def update(self, z: float, position: np.ndarray) -> tuple[float, float]:
        xp, P = self.x, self.P
        H = measurement_jacobian(xp, position)
        y0 = wrap(z - measurement_function(xp, position))
        S0 = float(H @ P @ H + self.R)
        xi = xp
        for _ in range(self.max_iterations):
            H = measurement_jacobian(xi, position)
            PHt = P @ H
            K = PHt / float(H @ PHt + self.R)
            x_new = xp + K * (wrap(z - measurement_function(xi, position)) - H @ (xp - xi))
            done = np.max(np.abs(x_new - xi)) < self.tol
            xi = x_new
            if done:
                break
        IKH = np.eye(3) - np.outer(K, H)
        Pn = IKH @ P @ IKH.T + self.R * np.outer(K, K)
        self.x, self.P = xi, 0.5 * (Pn + Pn.T)
        self.last_innovation, self.last_S = float(y0), S0
        return float(y0), S0


FILTERS = ("ekf", "iekf", "ukf")


def one(seed: int, n: int, initial: str = "paper", filt: str = "ekf"):
    sc = Scenario.paper()
    # the diagnostic iterated EKF is registered for this process only
    simulation.FILTERS.setdefault("iekf", IteratedBiasEKF)
    run = simulation.simulate(
        sc,
        GridPlanner(objective="mmd", n=n),
        seed=seed,
        filter=filt,
        initial_estimate="scenario" if initial == "paper" else "random",
    )
    a = run.arrays
    finite = all(
        np.all(np.isfinite(a[k]))
        for k in ("positions", "estimates", "covariances", "j_hat", "nees", "nis")
    )
    eig_ok = bool(np.all(np.linalg.eigvalsh(a["covariances"]) > 0))
    return {
        "seed": seed,
        "finite": finite,
        "pd": eig_ok,
        "nees": a["nees"],
        "nis": a["nis"],
        "final_loc": float(a["localization_error"][-1]),
        "final_bias_deg": float(math.degrees(a["bias_error"][-1])),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--grid", type=int, default=21)
    ap.add_argument("--burn-in", type=int, default=20, help="steps excluded at the start")
    ap.add_argument("--initial", choices=("paper", "random"), default="paper")
    ap.add_argument("--filter", choices=tuple(FILTERS), default="ekf")
    a = ap.parse_args(argv)
    t0 = time.time()
    from tqdm import tqdm

    calls = (delayed(one)(s, a.grid, a.initial, a.filter) for s in range(a.runs))
    res = list(
        tqdm(
            Parallel(n_jobs=a.jobs, return_as="generator")(calls),
            total=a.runs,
            desc="runs",
            unit="run",
            disable=not sys.stderr.isatty(),  # a bar on a terminal only
        )
    )
    el = time.time() - t0
    n = len(res)
    nees = np.array([r["nees"] for r in res])  # (runs, K+1)
    nis = np.array([r["nis"] for r in res])  # (runs, K)
    bad = [r["seed"] for r in res if not (r["finite"] and r["pd"])]
    final_loc = np.array([r["final_loc"] for r in res])
    final_bias = np.array([r["final_bias_deg"] for r in res])
    diverged = int(np.sum(final_loc > 10.0))
    lo_e, hi_e = chi2_band(3, n)
    lo_i, hi_i = chi2_band(1, n)
    m_nees = nees.mean(axis=0)[a.burn_in + 1 :]
    m_nis = nis.mean(axis=0)[a.burn_in :]
    in_e = np.mean((m_nees >= lo_e) & (m_nees <= hi_e))
    in_i = np.mean((m_nis >= lo_i) & (m_nis <= hi_i))
    lines = [
        "# Closed-loop reliability (Monte Carlo)",
        "",
        f"Command: `python benchmarks/reliability.py --runs {a.runs} --jobs {a.jobs} "
        f"--grid {a.grid} --burn-in {a.burn_in}"
        + (f" --initial {a.initial}" if a.initial != "paper" else "")
        + (f" --filter {a.filter}" if a.filter != "ekf" else "")
        + "`  ",
        f"Machine: {platform.platform()}, Python {platform.python_version()}  ",
        f"Planner: GridPlanner(objective='mmd', n={a.grid}) on the paper scenario, 300 steps; "
        f"{n} runs (seeds 0..{n - 1}) in {el:.0f} s; initial estimate: "
        + ("the paper's fixed start" if a.initial == "paper" else "drawn from N(truth, P0)")
        + "; filter: "
        + {"ekf": "BiasEKF", "iekf": "iterated EKF (diagnostic)", "ukf": "BiasUKF"}[a.filter]
        + ".",
        "",
        f"- runs with a NaN/inf anywhere or a covariance not positive definite: {len(bad)}"
        + (f" (seeds {bad[:20]})" if bad else ""),
        f"- runs with final localization error > 10 m (diverged): {diverged}",
        f"- final localization error: median {np.median(final_loc):.3f} m, 95th percentile "
        f"{np.percentile(final_loc, 95):.3f} m, max {final_loc.max():.3f} m",
        f"- final bias error: median {np.median(final_bias):.4f} deg, 95th percentile "
        f"{np.percentile(final_bias, 95):.4f} deg",
        f"- mean NEES over runs (3 dof) inside its 95 % band [{lo_e:.3f}, {hi_e:.3f}] in "
        f"{in_e * 100:.1f} % of the steps after burn-in (target 90 %); time-average "
        f"{m_nees.mean():.3f}, min {m_nees.min():.3f}, max {m_nees.max():.3f}",
        f"- mean NIS over runs (1 dof) inside its 95 % band [{lo_i:.3f}, {hi_i:.3f}] in "
        f"{in_i * 100:.1f} % of the steps after burn-in (target 90 %); time-average "
        f"{m_nis.mean():.3f}, min {m_nis.min():.3f}, max {m_nis.max():.3f}",
        "",
        "Mean NEES by step (every 25th step): "
        + ", ".join(f"k={k}: {nees.mean(axis=0)[k]:.2f}" for k in range(0, nees.shape[1], 25)),
        "",
        "Mean NIS by step (every 25th step): "
        + ", ".join(f"k={k + 1}: {nis.mean(axis=0)[k]:.2f}" for k in range(0, nis.shape[1], 25)),
    ]
    print("\n".join(lines))
    ok = not bad and diverged == 0 and in_e >= 0.9 and in_i >= 0.9
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
