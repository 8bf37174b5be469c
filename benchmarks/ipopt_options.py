"""Where a weighted MOO2 IPOPT step spends its time, and whether IPOPT/MUMPS options help.

Takes the step problem of step 30 of the GradientPlanner("moo2") paper loop (seed 0), then
times the planner's own weighted IPOPT call on it (the warm copy and the spread starts, as
in the loop), each setting as the median of ``--repeats`` calls:

1. ``max_iter`` 0, 1, 2, 5 and the default: IPOPT's fixed cost per call and its cost per
   iteration (the slope);
2. the share of CasADi's function evaluations (``t_proc_nlp_*`` of the solver's stats);
3. IPOPT and MUMPS options, each alone, against the default settings, with the solution
   they reach (an option that changes the solution would also change the runs).

    python benchmarks/ipopt_options.py [--repeats 40] [--out benchmarks/results/ipopt_options.txt]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

from uavobs import Scenario
from uavobs.gradient import GradientPlanner, StepModel
from uavobs.simulation import simulate

OPTIONS = {
    "default": {},
    "mumps_scaling 0, mumps_permuting_scaling 0": {
        "mumps_scaling": 0,
        "mumps_permuting_scaling": 0,
    },
    "mumps_pivot_order 0 (AMD)": {"mumps_pivot_order": 0},
    "nlp_scaling_method none": {"nlp_scaling_method": "none"},
    "mu_strategy adaptive": {"mu_strategy": "adaptive"},
    "hessian_approximation limited-memory": {"hessian_approximation": "limited-memory"},
    "linear_solver spral": {"linear_solver": "spral"},
    "linear_solver ma27 (HSL)": {"linear_solver": "ma27"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=40)
    ap.add_argument("--step", type=int, default=30)
    a = ap.parse_args()
    gp = GradientPlanner("moo2")
    from _common import Keep  # benchmarks/ is on sys.path (below)

    keep = Keep(gp)
    simulate(Scenario.paper(), keep, seed=0, steps=a.step + 1)
    problem = keep.states[a.step].problem("separation")
    base = gp.model(problem.scenario)
    params = base.params(problem)
    X0 = gp.spread_starts(problem.scenario)
    X0 = np.vstack([X0[:1], X0])  # a warm copy and the spread starts: 3 copies, as in the loop
    _, Fp = gp.grid_payoff(problem)
    _, span = gp.normalisation(Fp)
    w = np.zeros((len(X0), 3))
    w[:, 0] = gp.weights[0] / span[0]
    w[:, 1] = gp.weights[1] / span[1]

    def interleaved(settings: dict[str, dict]) -> dict[str, tuple[float, object, dict]]:
        """Median call time per setting, the settings taking turns call by call (so that the
        host's swings fall on all of them); the last result and the solver's stats."""
        models = {}
        for label, options in settings.items():
            models[label] = StepModel(
                problem.scenario, "separation", ipopt_options={"tol": gp.tol, **options}
            )
        times: dict[str, list[float]] = {label: [] for label in settings}
        last: dict[str, object] = {}
        for _ in range(a.repeats):
            for label, model in models.items():
                res = gp.solve(model, params, X0, w)
                times[label].append(res.time)
                last[label] = res
        return {
            label: (
                statistics.median(times[label]),
                last[label],
                models[label].solver(len(X0)).stats(),
            )
            for label in settings
        }

    print(
        f"step {a.step} of the MOO2 IPOPT paper loop, seed 0; {len(X0)} copies; "
        f"medians of {a.repeats} calls per setting, the settings taking turns call by call"
    )
    print("\n## 1. fixed cost and cost per iteration")
    limits = (0, 1, 2, 5, gp.max_iter)
    out = interleaved({f"max_iter {mi}": {"max_iter": mi} for mi in limits})
    its, ts = [], []
    for label, (t, res, _) in out.items():
        its.append(res.iterations)
        ts.append(t)
        print(f"{label:13s}: {res.iterations:2d} iterations, {res.status:28s} {t * 1e3:7.3f} ms")
    slope, icpt = np.polyfit(np.array(its, dtype=float), np.array(ts), 1)
    print(
        f"least squares over these: {icpt * 1e3:.3f} ms per call "
        f"+ {slope * 1e3:.3f} ms per iteration"
    )

    print("\n## 2. CasADi's function evaluations in the default call")
    t, res, st = out[f"max_iter {gp.max_iter}"]
    fe = sum(v for k, v in st.items() if k.startswith("t_proc_nlp_"))
    print(
        f"{res.iterations} iterations, {t * 1e3:.3f} ms per call; function evaluations "
        f"{fe * 1e3:.3f} ms ({fe / t * 100:.0f} %) of the last call"
    )

    print("\n## 3. options, each alone (max_iter as the planner's)")
    settings = {}
    for label, opts in OPTIONS.items():
        probe = StepModel(
            problem.scenario, "separation", ipopt_options={"max_iter": gp.max_iter, **opts}
        )
        if gp.solve(probe, params, X0, w).status == "Invalid_Option":
            print(f"{label:45s} not available in this IPOPT build (Invalid_Option)")
            continue
        settings[label] = {"max_iter": gp.max_iter, **opts}
    out = interleaved(settings)
    t_ref, res_ref, _ = out["default"]
    for label, (t, res, _) in out.items():
        dx = float(np.max(np.abs(res.X - res_ref.X)))
        print(
            f"{label:45s} {res.iterations:2d} iterations {t * 1e3:7.3f} ms "
            f"({t / t_ref:.2f}x the default), max |u - u_default| {dx:.1e}"
        )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import run_recorded

    run_recorded(main)
