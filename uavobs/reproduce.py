"""``uavobs reproduce``: the paper's Tables 3 and 5 and Figs. 13-15 with Monte Carlo statistics.

Every closed-loop run is a cell of a sweep (``uavobs.experiments``): resumable, parallel on
local processes or a dask cluster. GD/IGD follow SPEC 9: each algorithm's final front on
a fixed set of step problems taken from a reference run (MOO1, NCMOWOA, seed 0), against
the exhaustive-grid reference front of the same step problem under the same common random
numbers. The paper's numbers (single runs) are printed beside ours.
"""

from __future__ import annotations

import csv
import io
import math
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uavobs._checks import check_int
from uavobs._io import atomic_write_files, check_not_folders
from uavobs.experiments import WORKER_TIMEOUT, cells_for, load_results, run_sweep
from uavobs.scenario import Scenario
from uavobs.simulation import Run

__all__ = [
    "PAPER_TABLE3",
    "PAPER_TABLE5",
    "reproduce",
    "mc_stats",
    "paired_test",
    "paired",
    "holm",
    "front_quality",
    "PLANNERS",
]

PAPER_TABLE3 = {  # ITAE / 1e3, MOO1 vs MOO2 (NCMOWOA)
    "itae_localization": (5.42, 8.80),
    "itae_bias": (6.83, 7.20),
    "itae_observability": (3.22, 4.61),
}
PAPER_ALGOS = ("ncmowoa", "mopso", "nsga2", "moedo", "nsga3")
PAPER_TABLE5 = {  # NCMOWOA, MOPSOA, NSGA-II, MOEDOA, NSGA-III
    "itae_localization": (5.42, 9.82, 6.40, 6.23, 6.28),
    "itae_bias": (6.83, 6.98, 6.99, 7.17, 6.53),
    "itae_observability": (3.22, 3.75, 3.70, 3.28, 4.09),
    "gd_paper_x100": (3.99, 5.87, 4.89, 6.53, 5.07),
    "igd_paper_x100": (5.27, 7.55, 7.52, 8.62, 6.90),
}
#: the hypervolume's reference point in the reference-normalised objectives (recorded in
#: every front_quality row and named in the report)
HV_REF_POINT = (1.1, 1.1)

PLANNERS: dict[str, dict[str, Any]] = {
    "moo1_ncmowoa": {"kind": "pareto", "algorithm": "ncmowoa", "objective": "mmd"},
    "moo2_ncmowoa": {"kind": "pareto", "algorithm": "ncmowoa", "objective": "separation"},
    "moo3_ncmowoa": {"kind": "pareto", "algorithm": "ncmowoa", "objective": "fisher"},
    **{
        f"moo1_{a}": {"kind": "pareto", "algorithm": a, "objective": "mmd"} for a in PAPER_ALGOS[1:]
    },
    "moo1_ipopt": {"kind": "gradient", "objective": "mmd"},
    "moo2_ipopt": {"kind": "gradient", "objective": "separation"},
    "moo3_ipopt": {"kind": "gradient", "objective": "fisher"},
}


# the files a reproduction writes into its out_dir, as one set
REPORT_FILES = (
    "front_quality.csv",
    "report.md",
    "table3.csv",
    "table5.csv",
    "fig13_moo1_vs_moo2.png",
    "fig14_algorithms.png",
    "fig15_itae.png",
)


def mc_stats(x: ArrayLike) -> dict[str, float]:
    """Mean, std (ddof=1), median, quartiles q1 and q3, and count of a Monte Carlo sample.

    The sample is one value or a 1-D sequence, not empty (ValueError); the std of one value
    is NaN (undefined with ddof=1), not 0, which would read as a spread measured to be none."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if x.ndim != 1:
        # len() counted the rows while the statistics took every value
        raise ValueError(f"x: must be a 1-D sample, got an array of shape {x.shape}")
    if x.size == 0:
        raise ValueError("x: need at least one value")
    q1, q3 = np.percentile(x, [25, 75])
    return {
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if len(x) > 1 else float("nan"),
        "median": float(np.median(x)),
        "q1": float(q1),
        "q3": float(q3),
        "n": int(len(x)),
    }


def _finite_stats(x) -> dict[str, float]:
    """`mc_stats` of the finite values of x (infeasible results are NaN); NaN when none."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if len(x):
        return mc_stats(x)
    nan = float("nan")
    return {"mean": nan, "std": nan, "median": nan, "q1": nan, "q3": nan, "n": 0}


def _pair_arrays(a: ArrayLike, b: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``a`` and ``b`` as float arrays of paired samples: 1-D and of one length (ValueError),
    not broadcast against each other (a one-value ``b`` gave every a_i a pair)."""
    x, y = np.asarray(a, float), np.asarray(b, float)
    if x.ndim != 1 or y.ndim != 1 or len(x) != len(y):
        raise ValueError(
            f"a, b: paired samples must be 1-D and of one length, got shapes {x.shape} and "
            f"{y.shape}"
        )
    return x, y


def paired_test(a: ArrayLike, b: ArrayLike) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired samples (same seeds -> same noise).

    NaN with fewer than 2 pairs; 1.0 if every difference is zero.
    """
    from scipy.stats import wilcoxon

    a, b = _pair_arrays(a, b)
    if len(a) < 2:
        return float("nan")
    if np.all(a == b):
        return 1.0
    # zero differences are left out of the ranks (Wilcoxon's own rule); `paired` counts them
    return float(wilcoxon(a, b, zero_method="wilcox").pvalue)


def paired_shift(a: ArrayLike, b: ArrayLike) -> float:
    """Hodges-Lehmann estimate of the paired shift a - b: the median of the Walsh averages
    (d_i + d_j) / 2, i <= j, of the differences d = a - b.

    It is the location estimate that belongs to the Wilcoxon signed-rank test, so its sign is
    the direction that test's p-value is about; the difference of the two medians is not
    (it can point the other way when most pairs do).
    """
    x, y = _pair_arrays(a, b)
    d = x - y
    i, j = np.triu_indices(len(d))
    return float(np.median(0.5 * (d[i] + d[j]))) if len(d) else float("nan")


def _metric(run, key: str) -> float:
    s = run.summary()
    if key == "itae_bias":
        return s["itae_bias_deg"]
    return s[key]


def paired(a: ArrayLike, b: ArrayLike) -> dict[str, float]:
    """Paired comparison of a against b over the pairs where both are defined (not NaN).

    Keys: ``n`` pairs used, ``n_dropped`` pairs with a NaN on either side, ``p`` the
    two-sided Wilcoxon signed-rank p-value (`paired_test`), ``shift`` the Hodges-Lehmann
    shift a - b (`paired_shift`), ``n_lower`` / ``n_higher`` the pairs with a < b / a > b,
    ``n_zero`` the pairs with a == b (ranked by neither side: the test leaves them out).
    """
    x, y = _pair_arrays(a, b)
    ok = ~(np.isnan(x) | np.isnan(y))
    x, y = x[ok], y[ok]
    return {
        "n": int(ok.sum()),
        "n_dropped": int((~ok).sum()),
        "p": paired_test(x, y),
        "shift": paired_shift(x, y),
        "n_lower": int(np.sum(x < y)),
        "n_higher": int(np.sum(x > y)),
        "n_zero": int(np.sum(x == y)),
    }


def holm(pvalues: dict[str, float]) -> dict[str, float]:
    """Holm-Bonferroni adjusted p-values of one family of tests (NaN stays NaN, not counted).

    The k-th smallest of m p-values becomes max over j <= k of min(1, (m - j + 1) p_(j));
    rejecting where the adjusted p < 0.05 keeps the family-wise error rate at 5 %.
    """
    keys = [k for k, p in pvalues.items() if np.isfinite(p)]
    order = sorted(keys, key=lambda k: pvalues[k])
    m, out, running = len(order), {k: float("nan") for k in pvalues}, 0.0
    for j, k in enumerate(order):
        running = max(running, min(1.0, (m - j) * pvalues[k]))
        out[k] = running
    return out


def _pair_text(c: dict[str, float], scale: float = 1.0, p: float | None = None) -> str:
    """'shift -0.080, lower in 6 of 10 pairs, p = 0.43' (p: the adjusted one if given)."""
    p = c["p"] if p is None else p
    txt = (
        f"paired shift {c['shift'] / scale:+.3g}, lower in {c['n_lower']} of {c['n']} pairs, "
        f"p = {p:.2g}"
    )
    if c["n_dropped"]:
        txt += f" ({c['n_dropped']} pairs without a feasible result left out)"
    if c.get("n_zero"):
        txt += f" ({c['n_zero']} zero differences, left out of the test)"
    return txt


def _verdict(shift: float, p: float) -> str:
    """Verdict on "ours is lower" from a paired shift (ours - theirs) and its p-value (the
    Holm-adjusted one where the claim is one of a family). Only a significant result holds
    or fails; a non-significant one, either way round, is not resolved."""
    if not (np.isfinite(shift) and np.isfinite(p)):
        return "undefined (fewer than 2 complete pairs)"
    if shift < 0 and p < 0.05:
        return "holds"
    if shift > 0 and p < 0.05:
        return "does not hold (significantly reversed)"
    if shift < 0:
        return "not resolved (same direction, not significant)"
    if shift == 0:
        return "not resolved (zero paired shift)"
    return "not resolved (reversed, not significant)"


def _rate_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Clopper-Pearson interval of a binomial rate k / n (exact, two-sided ``level``)."""
    from scipy.stats import beta

    tail = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(tail, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - tail, k + 1, n - k))
    return lo, hi


def front_quality(
    reference_run: Run,
    steps: list[int],
    algorithms: tuple[str, ...],
    alg_seeds: int,
    grid_n: int,
    refine: int = 11,
    progress: Callable[[str], None] | None = None,
    step_progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """GD/IGD of each algorithm's final front on fixed step problems of a reference run.

    For each step k: the step problem under the reference run's common random numbers, its
    exhaustive-grid reference front (``grid_n`` x ``grid_n`` plus a ``refine`` pass), then
    each algorithm with ``alg_seeds`` seeds; its result (feasible first front) is scored:
    the paper's GD/IGD and pymoo's GD, IGD and HV on the reference-normalised objectives,
    the HV's reference point (``HV_REF_POINT``) in the columns ``hv_ref_f1``/``hv_ref_f2``.
    After each step, ``progress`` gets a log line and ``step_progress(done, total)`` the
    count of steps done.
    """
    from uavobs.metrics import grid_reference_front, pymoo_indicators, reference_scale
    from uavobs.planners import ParetoPlanner

    rows = []
    if step_progress is not None:
        step_progress(0, len(steps))
    for k in steps:
        state = reference_run.state(k)
        problem = state.problem("mmd")
        _, Fref, info = grid_reference_front(problem, n=grid_n, refine=refine)
        for alg in algorithms:
            planner = ParetoPlanner(alg, "mmd")
            for s in range(alg_seeds):
                t0 = time.perf_counter()
                algo = planner.solve(state.problem("mmd"), seed=1000 + s, scenario=state.scenario)
                dt = time.perf_counter() - t0
                opt = algo.opt
                feas = opt is not None and len(opt) > 0 and bool(np.all(opt.get("FEAS")))
                row = {
                    "step": k,
                    "algorithm": alg,
                    "seed": 1000 + s,
                    "time_s": dt,
                    "n_ref": info["n_front"],
                    "grid": grid_n,
                    "refine": refine,
                    "feasible": feas,
                }
                if feas:
                    # distinct points: a copy would weigh twice in GD (and in its sqrt-sum)
                    F = np.unique(opt.get("F"), axis=0)
                    # a one-point reference front (no conflict at this step) is
                    # normalised by each objective's range over the feasible grid
                    scale = reference_scale(info)
                    ind = pymoo_indicators(F, Fref, hv_ref_point=HV_REF_POINT, scale=scale)
                    row.update(
                        gd_paper=ind["gd_paper"],
                        igd_paper=ind["igd_paper"],
                        gd_pymoo=ind["gd_pymoo"],
                        igd_pymoo=ind["igd_pymoo"],
                        hv=ind["hv"],
                        n_front=len(F),
                    )
                else:
                    row.update(
                        gd_paper=np.nan,
                        igd_paper=np.nan,
                        gd_pymoo=np.nan,
                        igd_pymoo=np.nan,
                        hv=np.nan,
                        n_front=0,
                    )
                # the hypervolume's reference point, in the normalised objectives
                row.update(hv_ref_f1=HV_REF_POINT[0], hv_ref_f2=HV_REF_POINT[1])
                rows.append(row)
        if progress is not None:
            progress(f"front quality: step {k} done")
        if step_progress is not None:
            step_progress(len({r["step"] for r in rows}), len(steps))
    return rows


def gradient_section(
    by: dict,
    scenario: Scenario,
    quick: bool,
    claims: list[str],
    say: Callable[[str], None],
    model_progress: Callable[[int, int], None] | None = None,
) -> list[str]:
    """Issue 5: MOO1/MOO2/MOO3 x {NCMOWOA, IPOPT}, the local-optima test and RMSE/PCRLB."""
    from uavobs.gradient_checks import local_optima_rate
    from uavobs.pcrlb import rmse_ratio

    keys = ("itae_localization", "itae_bias", "itae_observability")
    lines = [
        "## Gradient baselines: MOO1 / MOO2 / MOO3 x {NCMOWOA, IPOPT}",
        "",
        "IPOPT = `GradientPlanner(method='weighted')`: the step problem in CasADi, "
        "normalised weighted sum (0.5, 0.5), 2 extra starts in turn rate plus the warm "
        "start, barrier constraint. ITAE / 1e3 mean ± std (median); time per step = "
        "median planner wall time.",
        "",
        "| model | planner | " + " | ".join(keys) + " | final loc. error [m] (median) "
        "| time/step [ms] | solver failures |",
        "|---|---|" + "---|" * (len(keys) + 3),
    ]
    for model in ("moo1", "moo2", "moo3"):
        for planner in ("ncmowoa", "ipopt"):
            runs = by[f"{model}_{planner}"]
            vals = [_fmt_stats(mc_stats([_metric(r, k) for r in runs]), 1e3) for k in keys]
            t = np.median(np.concatenate([r.step_time for r in runs])) * 1e3
            fl = np.median([r.localization_error[-1] for r in runs])
            fails = "—"
            if planner == "ipopt":
                fails = (
                    f"{int(sum(r.solver_failures.sum() for r in runs))} "
                    f"({int(sum(r.fallbacks.sum() for r in runs))} fallbacks)"
                )
            lines.append(
                f"| {model.upper()} | {planner} | "
                + " | ".join(vals)
                + f" | {fl:.3f} | {t:.1f} | {fails} |"
            )
    lines.append("")
    # one family of three tests (the three models), Holm-adjusted
    pairs = {}
    for model in ("moo1", "moo2", "moo3"):
        a = [_metric(r, "itae_localization") for r in by[f"{model}_ncmowoa"]]
        b = [_metric(r, "itae_localization") for r in by[f"{model}_ipopt"]]
        pairs[model] = (a, b, paired(a, b))
    adj = holm({m: c["p"] for m, (_, _, c) in pairs.items()})
    for model, (a, b, c) in pairs.items():
        claims.append(
            f"- Gradient vs whale ({model.upper()}, localization ITAE): the paper "
            f"argues gradient methods fall into local optima, so NCMOWOA should be lower; "
            f"ours: NCMOWOA median {np.median(a) / 1e3:.3f} vs IPOPT "
            f"{np.median(b) / 1e3:.3f} (/ 1e3), NCMOWOA - IPOPT {_pair_text(c, 1e3)} "
            f"(raw; Holm-adjusted over the three models p = {adj[model]:.2g}) -> "
            f"**{_verdict(c['shift'], adj[model])}**."
        )
    ref = by["moo1_ncmowoa"][0]
    n_states = 30 if quick else 100
    ks = sorted({int(round(x)) for x in np.linspace(0, ref.n_steps - 1, n_states)})
    n_states = len(ks)
    # MOO1, whose solves are slow, on the first fifth of them only (at least 5): its step
    # problems are the early ones, which the text says, not the whole flight's
    n_mmd = min(n_states, max(5, n_states // 5))
    states = [ref.state(k) for k in ks]
    prev = np.array([ref.controls[k - 1] if k > 0 else (scenario.xl + scenario.xu) / 2 for k in ks])
    say(f"local optima: {n_states} step problems per model (MOO1: the first {n_mmd})")
    mmd_text = (
        ""
        if n_mmd == n_states
        else f"; MOO1, whose solves are slow, on the first {n_mmd} "
        f"of them only, steps {ks[0]}..{ks[n_mmd - 1]}"
    )
    lines += [
        "### Local optima of a single-start gradient solve",
        "",
        f"On {n_states} step problems of the reference run (MOO1, NCMOWOA, seed 0; steps "
        f"{ks[0]}..{ks[-1]}{mmd_text}), one IPOPT solve of the weighted objective started "
        "from the previous executed control, against the best of a 201 x 201 grid and a "
        "multi-start solve; 'worse' = failed, infeasible, or relative gap > 1e-3.",
        "",
        "| model | worse local optimum | rate | 95 % interval (Clopper-Pearson) | largest gap |",
        "|---|---|---|---|---|",
    ]
    if model_progress is not None:
        model_progress(0, 3)
    for i, (obj, name) in enumerate((("separation", "MOO2"), ("mmd", "MOO1"), ("fisher", "MOO3"))):
        sts = states if obj != "mmd" else states[:n_mmd]
        pv = prev[: len(sts)]
        res = local_optima_rate(
            sts, objective=obj, n_grid=201, start="previous", previous_controls=pv
        )
        gaps = np.asarray(res["gaps"], dtype=float)
        lo, hi = _rate_interval(res["worse"], len(sts))
        lines.append(
            f"| {name} | {res['worse']} of {len(sts)} | {res['rate']:.3f} | "
            f"[{lo:.2g}, {hi:.2g}] | {np.nanmax(gaps) if gaps.size else float('nan'):.2g} |"
        )
        # "falls into local optima" read as: on more than 5 % of the step problems
        if lo > 0.05:
            verdict = "holds (the whole 95 % interval of the rate is above 5 %)"
        elif hi < 0.05:
            verdict = "not reproduced (the whole 95 % interval of the rate is below 5 %)"
        else:
            verdict = "not resolved (the 95 % interval of the rate contains 5 %)"
        claims.append(
            f"- Local optima ({name}): a single-start gradient solve was worse than "
            f"the global optimum on {res['worse']} of {len(sts)} step problems"
            + (f" (steps {ks[0]}..{ks[len(sts) - 1]})" if len(sts) < n_states else "")
            + ", rate "
            f"95 % interval [{lo:.2g}, {hi:.2g}] -> **{verdict}** (claim: gradient "
            "methods fall into local optima, read as a rate above 5 %)."
        )
        if model_progress is not None:
            model_progress(i + 1, 3)
    lines.append("")
    if scenario == Scenario.paper():
        start_text = "the paper's one fixed estimate"
    else:
        start_text = "one fixed estimate, the scenario's `estimate_start`"
    ratios = {
        pn: rmse_ratio(by[pn], component="localization")
        for pn in ("moo1_ncmowoa", "moo2_ncmowoa", "moo1_ipopt")
    }
    lines += [
        "### RMSE / PCRLB (Monte Carlo, each run's own bound)",
        "",
        "sqrt(mean_r e_k²) / sqrt(mean_r tr B_k), the bound being the posterior "
        "Cramér-Rao bound along each executed trajectory with J_0 = P0^-1 "
        "(`uavobs.pcrlb`). The bound averages over initial errors drawn from N(0, P0); "
        f"these runs all start from {start_text} "
        f"(ratio {ratios['moo1_ncmowoa'][0]:.2f} at k = 0), "
        "so the ratio shows how that start's error decays against the bound, and 1 is "
        "not the efficiency line here (`simulate(initial_estimate='random')` runs would "
        "make it one).",
        "",
        "| planner | k = 10 | k = 50 | k = 150 | final | mean over k >= 10 |",
        "|---|---|---|---|---|---|",
    ]
    for pn, r in ratios.items():
        pick = [r[min(k, len(r) - 1)] for k in (10, 50, 150)]
        lines.append(
            f"| {pn} | "
            + " | ".join(f"{v:.2f}" for v in pick)
            + f" | {r[-1]:.2f} | {np.mean(r[10:]):.2f} |"
        )
    lines.append("")
    lines += acceptance_section(by)
    return lines


def acceptance_section(by: dict) -> list[str]:
    """Final errors of the first five seeds per NCMOWOA model (the closed loop's acceptance:
    MOO1 localization < 1 m and bias < 0.2 deg by median; MOO2, MOO3 complete)."""
    picked = {pn: [r for r in by.get(pn, []) if r.seed < 5] for pn in by}
    # the seeds the table has (a --quick report has 0-2 only, not the 0-4 it once said)
    seeds = sorted({r.seed for runs in picked.values() for r in runs})
    if not seeds:
        seed_text = "seeds 0-4"
    elif seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 1:
        seed_text = f"seeds {seeds[0]}-{seeds[-1]}"
    else:
        seed_text = ("seed " if len(seeds) == 1 else "seeds ") + ", ".join(map(str, seeds))
    lines = [
        f"### Final errors, {seed_text} (acceptance: MOO1 median < 1 m and < 0.2 deg)",
        "",
        "| planner | runs | median final localization error [m] | median final bias "
        "error [deg] | steps completed |",
        "|---|---|---|---|---|",
    ]
    for pn in ("moo1_ncmowoa", "moo2_ncmowoa", "moo3_ncmowoa"):
        runs = picked.get(pn, [])
        if not runs:
            continue
        s = [r.summary() for r in runs]
        lines.append(
            f"| {pn} | {len(runs)} | "
            f"{np.median([x['final_localization_error_m'] for x in s]):.3f} | "
            f"{np.median([x['final_bias_error_deg'] for x in s]):.4f} | "
            f"{min(r.n_steps for r in runs)} of {runs[0].scenario.n_steps} |"
        )
    lines.append("")
    return lines


def _fmt_stats(st: dict[str, float], scale: float = 1.0, digits: int = 3) -> str:
    return (
        f"{st['mean'] / scale:.{digits}f} ± {st['std'] / scale:.{digits}f} "
        f"(median {st['median'] / scale:.{digits}f})"
    )


ITAE_UNIT = "ITAE (the report's tables show it / 1e3)"
"""The ``unit`` of the ITAE rows of table3.csv and table5.csv: the paper's values (given
there / 1e3) are scaled back to ours."""


def _times_1e3(value: float) -> float:
    """A paper value given / 1e3 in the unit of ours (5.42 -> 5420.0, not 5420.000000000001)."""
    return float(f"{value * 1e3:.12g}")


def _csv(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return ""
    keys = list(rows[0])
    for r in rows[1:]:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


def reproduce(
    out_dir: str,
    seeds: int = 10,
    quick: bool = False,
    jobs: int = 2,
    scheduler: str | None = None,
    scenario: Scenario | None = None,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
    phase_progress: Callable[[str, int, int], None] | None = None,
    errors: str = "raise",
    worker_timeout: float = WORKER_TIMEOUT,
) -> dict[str, Any]:
    """Run the reproduction into ``out_dir``; returns the tables as plain data.

    ``jobs``, ``scheduler``, ``errors`` and ``worker_timeout`` are `run_sweep`'s for the
    closed-loop runs: with ``errors="continue"`` a run that fails does not stop the others,
    and their errors are raised together (an ExceptionGroup) before any table is made.

    ``progress(done, total)`` follows the closed-loop runs; ``phase_progress(phase, done,
    total)`` the phases after them ("front quality": step problems, "local optima": step
    models); ``log`` gets a line per stage.

    ``quick``: at most 3 seeds, GD/IGD on 4 step problems with a 201 x 201 reference grid
    and 2 algorithm seeds (instead of 10 problems, 401 x 401, 5 seeds), and the local-optima
    test on 30 step problems (instead of 100; MOO1, whose solves are slow, on the first fifth
    of them, at least 5); a run with fewer steps than problems scores each step once. ``scenario``:
    the paper's by default; the
    report's text follows the one given (its state count and starting estimate).
    """
    from uavobs.plots import plot_comparison, plot_itae_bars, png_bytes

    # before any work: 0 seeds failed after the sweep, naming "x" (mc_stats's parameter), a
    # float in range() ("'float' object cannot be interpreted as an integer"), and True
    # ran a whole reproduction of one seed
    seeds = check_int("seeds", seeds, 1)
    t_start = time.time()
    scenario = scenario or Scenario.paper()
    say = log or (lambda _msg: None)
    if quick:
        seeds = min(seeds, 3)
    seed_list = list(range(seeds))
    # the report's files, refused up front if a folder is in the way (not after the runs)
    check_not_folders([os.path.join(out_dir, n) for n in REPORT_FILES], "out_dir")
    runs_dir = os.path.join(out_dir, "runs")
    cells = cells_for({"paper": scenario}, PLANNERS, seed_list)
    say(f"closed loop: {len(cells)} runs ({len(PLANNERS)} planners x {seeds} seeds) in {runs_dir}")
    from uavobs.experiments import _done

    def cached(cell) -> bool:  # what run_sweep will reuse, not every complete file
        try:
            return _done(runs_dir, cell)
        except ValueError:  # another cell's: run_sweep refuses it, with this message
            return False

    n_cached = sum(cached(c) for c in cells) if os.path.isdir(runs_dir) else 0
    run_sweep(
        cells,
        runs_dir,
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
        errors=errors,
        worker_timeout=worker_timeout,
    )
    runs = load_results(cells, runs_dir)
    by = {pn: [runs[c.key] for c in cells if c.planner_name == pn] for pn in PLANNERS}

    keys = ("itae_localization", "itae_bias", "itae_observability")
    lines = [
        "# uavobs reproduction of Wang et al. (2025), Tables 3 and 5",
        "",
        f"Command: `uavobs reproduce --seeds {seeds}{' --quick' if quick else ''}`"
        # the CLI runs the paper's scenario only: another one's report was not made by it
        + (
            ""
            if scenario == Scenario.paper()
            else " settings, run by the library function `uavobs.reproduce.reproduce` with a "
            "scenario other than the paper's (which this command cannot give)"
        )
        + "  ",
        f"Machine: {platform.platform()}, Python {platform.python_version()}, "
        f"{os.cpu_count()} cores  ",
        f"Seeds: {seed_list} (each seed: its own process, measurement and sample noise, "
        "shared by every planner, so comparisons are paired)  ",
        "ITAE = sum_k t_k |e_k| dt with t_k = k dt over the "
        f"{scenario.n_steps + 1} states (J-hat: t_k = (k+1) dt), reported / 1e3 like the "
        "paper; bias in degrees (the paper gives no unit), with a row in radians after each.",
        "",
    ]
    claims: list[str] = []
    table3_rows = []
    table3_pairs: dict[str, tuple] = {}
    lines += [
        "## Table 3: MOO1 (MMD) vs MOO2 (separation angle), NCMOWOA",
        "",
        "| ITAE / 1e3 | paper MOO1 | paper MOO2 | ours MOO1 mean ± std (median) | "
        "ours MOO2 mean ± std (median) | Wilcoxon p (raw) |",
        "|---|---|---|---|---|---|",
    ]
    for key in keys:
        a = [_metric(r, key) for r in by["moo1_ncmowoa"]]
        b = [_metric(r, key) for r in by["moo2_ncmowoa"]]
        sa, sb, p = mc_stats(a), mc_stats(b), paired_test(a, b)
        pa, pb = PAPER_TABLE3[key]
        lines.append(
            f"| {key} | {pa} | {pb} | {_fmt_stats(sa, 1e3)} | {_fmt_stats(sb, 1e3)} | {p:.3g} |"
        )
        table3_rows.append(
            {
                "metric": key,
                # the paper's ITAE / 1e3 scaled back: in the CSV, paper and ours in one unit
                # (the paper's 5.42 stood beside our 3013.9, neither labelled)
                "unit": ITAE_UNIT,
                "paper_moo1": _times_1e3(pa),
                "paper_moo2": _times_1e3(pb),
                **{f"moo1_{k}": v for k, v in sa.items()},
                **{f"moo2_{k}": v for k, v in sb.items()},
                "wilcoxon_p": p,
            }
        )
        table3_pairs[key] = (sa, sb, pa, pb, paired(a, b))
    # the three metrics are one family of claims, Holm-adjusted
    adj3 = holm({k: v[4]["p"] for k, v in table3_pairs.items()})
    for key, (sa, sb, pa, pb, c) in table3_pairs.items():
        claims.append(
            f"- Table 3, {key}: paper says MOO1 < MOO2 ({pa} < {pb}); ours: median "
            f"{sa['median'] / 1e3:.3f} vs {sb['median'] / 1e3:.3f}, MOO1 - MOO2 "
            f"{_pair_text(c, 1e3)} (raw; Holm-adjusted over the three metrics p = "
            f"{adj3[key]:.2g}) -> **{_verdict(c['shift'], adj3[key])}**."
        )
    # SPEC section 9: the paper gives the bias error no unit; the rows above are in degrees
    a = [_metric(r, "itae_bias_rad") for r in by["moo1_ncmowoa"]]
    b = [_metric(r, "itae_bias_rad") for r in by["moo2_ncmowoa"]]
    sa, sb = mc_stats(a), mc_stats(b)
    lines.append(
        f"| itae_bias [rad] | — | — | {_fmt_stats(sa, 1e3, 5)} | {_fmt_stats(sb, 1e3, 5)} "
        f"| {paired_test(a, b):.3g} |"
    )
    moo3 = by["moo3_ncmowoa"]
    lines += [
        "",
        "MOO3 (one-step D-optimal information, ours) with NCMOWOA: "
        + ", ".join(
            f"{k} {_fmt_stats(mc_stats([_metric(r, k) for r in moo3]), 1e3)}" for k in keys
        ),
        "",
    ]

    # ---------------------------------------------------------------- Table 5
    table5_rows = []
    alg_runs = {a: by[f"moo1_{a}"] for a in PAPER_ALGOS}
    n_steps = scenario.n_steps
    # distinct steps (as the local-optima test's): with fewer steps than problems, rounding
    # repeats a step, whose copy would enter the paired tests as a pair of its own
    n_fq = 4 if quick else 10
    fq_steps = sorted({int(round(x)) for x in np.linspace(0, n_steps - 1, n_fq)})
    grid_n, alg_seeds = (201, 2) if quick else (401, 5)
    say(
        f"front quality: {len(fq_steps)} step problems, {grid_n}x{grid_n} reference grid, "
        f"{alg_seeds} seeds per algorithm"
    )

    def phase(name: str) -> Callable[[int, int], None] | None:
        if phase_progress is None:
            return None
        return lambda done, total: phase_progress(name, done, total)

    fq = front_quality(
        by["moo1_ncmowoa"][0],
        fq_steps,
        PAPER_ALGOS,
        alg_seeds,
        grid_n,
        progress=say,
        step_progress=phase("front quality"),
    )
    # the report's files are written together at the end (`atomic_write_files`)
    files: dict[str, bytes | str] = {os.path.join(out_dir, "front_quality.csv"): _csv(fq)}

    def fq_values(alg, key):
        return np.array([r[key] for r in fq if r["algorithm"] == alg], dtype=float)

    lines += [
        "## Table 5: the five algorithms on MOO1",
        "",
        f"GD/IGD (paper's sqrt-sum form, x 1e2): final feasible first front of each "
        f"algorithm on {len(fq_steps)} step problems (steps {fq_steps}) of the reference "
        f"run (MOO1, NCMOWOA, seed 0), {alg_seeds} algorithm seeds each, against the "
        f"exhaustive-grid reference front ({grid_n} x {grid_n} + 11 x 11 refinement "
        f"around each front point; reference size median "
        # not int(): a median of an even count can be a half (372.5 is not 372)
        f"{np.median([r['n_ref'] for r in fq]):g} points). pymoo's mean-distance "
        "GD and IGD and the hypervolume (larger is better) are given as well.",
        "",
        "| metric | " + " | ".join(f"{a} (paper / ours)" for a in PAPER_ALGOS) + " |",
        "|---|" + "---|" * len(PAPER_ALGOS),
    ]
    ours_t5: dict[str, dict[str, dict[str, float]]] = {}
    for key, paper_vals in PAPER_TABLE5.items():
        cells_txt = []
        ours_t5[key] = {}
        for alg, pv in zip(PAPER_ALGOS, paper_vals, strict=True):
            if key.startswith(("gd_", "igd_")):
                vals = fq_values(alg, key.replace("_x100", "")) * 100
                st = _finite_stats(vals)
                txt = f"{pv} / {st['mean']:.3f} ± {st['std']:.3f} (med {st['median']:.3f})"
            else:
                st = mc_stats([_metric(r, key) for r in alg_runs[alg]])
                txt = f"{pv} / {_fmt_stats(st, 1e3)}"
            ours_t5[key][alg] = st
            cells_txt.append(txt)
            itae = not key.startswith(("gd_", "igd_"))
            table5_rows.append(
                {
                    "metric": key,
                    "algorithm": alg,
                    "unit": ITAE_UNIT if itae else "x 1e2 (as the paper's)",
                    "paper": _times_1e3(pv) if itae else pv,
                    **{k: v for k, v in st.items()},
                }
            )
        lines.append(f"| {key} | " + " | ".join(cells_txt) + " |")
        if key == "itae_bias":
            rad = [
                _fmt_stats(mc_stats([_metric(r, "itae_bias_rad") for r in alg_runs[a]]), 1e3, 5)
                for a in PAPER_ALGOS
            ]
            lines.append("| itae_bias [rad] | " + " | ".join(f"— / {t}" for t in rad) + " |")
    hv_label = f"hv (normalised, reference point ({HV_REF_POINT[0]}, {HV_REF_POINT[1]}))"
    for key, label in (
        ("gd_pymoo", "gd_pymoo (normalised)"),
        ("igd_pymoo", "igd_pymoo (normalised)"),
        ("hv", hv_label),
    ):
        st_py = {a: _finite_stats(fq_values(a, key)) for a in PAPER_ALGOS}
        lines.append(
            f"| {label} | "
            + " | ".join(
                f"— / {st_py[a]['mean']:.4f} (med {st_py[a]['median']:.4f})" for a in PAPER_ALGOS
            )
            + " |"
        )
    times = {a: np.median([r["time_s"] for r in fq if r["algorithm"] == a]) for a in PAPER_ALGOS}
    step_t = {a: np.median(np.concatenate([r.step_time for r in alg_runs[a]])) for a in PAPER_ALGOS}
    lines.append(
        "| time per step problem [ms] (GD/IGD set, median) | "
        + " | ".join(f"— / {times[a] * 1e3:.1f}" for a in PAPER_ALGOS)
        + " |"
    )
    lines.append(
        "| time per step [ms] (closed loop, median) | "
        + " | ".join(f"— / {step_t[a] * 1e3:.1f}" for a in PAPER_ALGOS)
        + " |"
    )
    lines.append("")

    # claims of Table 5: which algorithm is best on each metric, paired tests. ITAE pairs
    # are seeds (same noise for every planner); GD/IGD pairs are step problems, each
    # algorithm's value being its mean over its algorithm seeds (the seed numbers of two
    # algorithms share nothing, so only the step pairs them). Each claim is one family of
    # four tests, Holm-adjusted.
    def step_means(alg: str, key: str) -> np.ndarray:
        vals = fq_values(alg, key).reshape(len(fq_steps), alg_seeds)
        return vals.mean(axis=1)  # NaN where a seed found no feasible front

    for key, paper_vals in PAPER_TABLE5.items():
        paper_best = PAPER_ALGOS[int(np.argmin(paper_vals))]
        med = {a: ours_t5[key][a]["median"] for a in PAPER_ALGOS}
        ours_best = min(med, key=lambda a: med[a] if np.isfinite(med[a]) else math.inf)
        sample: dict[str, ArrayLike]
        if key.startswith(("gd_", "igd_")):
            sample = {a: 100 * step_means(a, key.replace("_x100", "")) for a in PAPER_ALGOS}
            unit, scale = f"{len(fq_steps)} step problems, x 1e2", 1.0
        else:
            sample = {a: [_metric(r, key) for r in alg_runs[a]] for a in PAPER_ALGOS}
            unit, scale = f"{len(seed_list)} seeds, / 1e3", 1e3
        others = [a for a in PAPER_ALGOS if a != "ncmowoa"]
        vs = {a: paired(sample["ncmowoa"], sample[a]) for a in others}
        adj = holm({a: c["p"] for a, c in vs.items()})
        better = [a for a in others if vs[a]["shift"] < 0 and adj[a] < 0.05]
        worse = [a for a in others if vs[a]["shift"] > 0 and adj[a] < 0.05]
        # the paper's claim: its best is lower than each of the other four
        rivals = [a for a in PAPER_ALGOS if a != paper_best]
        vb = {a: paired(sample[paper_best], sample[a]) for a in rivals}
        adjb = holm({a: c["p"] for a, c in vb.items()})
        beats = [a for a in rivals if vb[a]["shift"] > 0 and adjb[a] < 0.05]
        not_beaten = [a for a in rivals if not (vb[a]["shift"] < 0 and adjb[a] < 0.05)]
        if not any(np.isfinite(vb[a]["p"]) for a in rivals):
            verdict = _verdict(math.nan, math.nan)  # as Table 3's: too few pairs to test
        elif beats:
            verdict = f"does not hold ({', '.join(beats)} significantly lower than {paper_best})"
        elif not not_beaten:
            verdict = f"holds ({paper_best} significantly lower than each of the other four)"
        else:
            verdict = (
                f"not resolved ({paper_best} is not significantly lower than "
                f"{', '.join(not_beaten)}; our lowest median: {ours_best})"
            )
        if paper_best == "ncmowoa":
            basis = ""  # the verdict's tests are the NCMOWOA - other ones below
        else:
            basis = (
                f" The verdict's tests, {paper_best} - other, Holm-adjusted p: "
                + "; ".join(f"{a} {_pair_text(vb[a], scale, adjb[a])}" for a in rivals)
                + "."
            )
        claims.append(
            f"- Table 5, {key}: paper's best is {paper_best}; ours (median) is {ours_best}."
            f"{basis} NCMOWOA - other, paired Wilcoxon over {unit}, Holm-adjusted p: "
            + "; ".join(f"{a} {_pair_text(vs[a], scale, adj[a])}" for a in others)
            + f". NCMOWOA significantly lower than: {', '.join(better) or 'none'}; "
            f"significantly higher than: {', '.join(worse) or 'none'} -> **{verdict}**."
        )
    # ---------------------------------------------------------------- gradient baselines
    lines += gradient_section(by, scenario, quick, claims, say, phase("local optima"))
    p_seeds, p_steps = 2.0 ** (1 - len(seed_list)), 2.0 ** (1 - len(fq_steps))
    floor_note = (
        f"Paired tests are two-sided Wilcoxon signed-rank tests; with n pairs and no ties the "
        f"smallest attainable p is 2^(1-n): {p_seeds:.3g} for the {len(seed_list)} seeds, "
        f"{p_steps:.3g} for the {len(fq_steps)} step problems. Each claim is one of a family "
        "of tests, Holm-adjusted, which multiplies the smallest of m p-values by m: m = 3 "
        "for Table 3's metrics and for the three gradient models, m = 4 for each Table 5 "
        "claim. A claim holds or fails only when significant at 0.05 after adjustment; "
        "otherwise it is not resolved, whichever way its point estimate points."
    )
    if min(3 * p_seeds, 4 * p_steps) >= 0.05:
        floor_note += (
            " With so few pairs no paired-test claim can be significant at 0.05 (the "
            "local-optima claims use a rate interval instead)."
        )
    lines += ["## Do the paper's claims hold in our runs?", "", floor_note, "", *claims, ""]
    lines.append(
        f"Total wall time {time.time() - t_start:.0f} s; {len(cells) - n_cached} of "
        f"{len(cells)} closed-loop runs computed in this invocation, the others "
        f"reused from {runs_dir}."
    )
    report = "\n".join(lines) + "\n"
    files[os.path.join(out_dir, "report.md")] = report
    files[os.path.join(out_dir, "table3.csv")] = _csv(table3_rows)
    files[os.path.join(out_dir, "table5.csv")] = _csv(table5_rows)

    # ---------------------------------------------------------------- figures
    files[os.path.join(out_dir, "fig13_moo1_vs_moo2.png")] = png_bytes(
        plot_comparison(
            {"MOO1": by["moo1_ncmowoa"], "MOO2": by["moo2_ncmowoa"], "MOO3": moo3},
            "Fig. 13: MOO1 vs MOO2 (and MOO3), NCMOWOA",
        )
    )
    files[os.path.join(out_dir, "fig14_algorithms.png")] = png_bytes(
        plot_comparison(alg_runs, "Fig. 14: algorithms on MOO1", with_estimates=False)
    )
    itae_table = {a: {k: [_metric(r, k) for r in alg_runs[a]] for k in keys} for a in PAPER_ALGOS}
    files[os.path.join(out_dir, "fig15_itae.png")] = png_bytes(plot_itae_bars(itae_table, keys))
    atomic_write_files(files, remove_stale=True)
    return {
        "report": report,
        "table3": table3_rows,
        "table5": table5_rows,
        "front_quality": fq,
        "claims": claims,
    }
