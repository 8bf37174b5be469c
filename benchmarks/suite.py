"""Standard-suite benchmark of every registry algorithm on pymoo's test problems (issue 3 item 7).

Problems ZDT1, ZDT2, ZDT3, ZDT4, ZDT6 and the constrained BNH, SRN, MW1, MW2, MW3 and
C2DTLZ2 (two objectives); each run is ``minimize(problem, get_algorithm(name, pop_size=100),
("n_eval", 25000), seed=s)`` for seeds 1..N (default 11). Per run: pymoo's IGD (mean
distance, raw objectives, against a locally computed reference front of up to 1000 points:
the headline number), the paper's GD/IGD (sqrt-sum form on reference-normalised
objectives, SPEC 9), hypervolume (normalised objectives, reference point 1.1 in each),
the number of feasible points in the final result and the wall time. The table gives
the median and IQR per problem x algorithm, the count of runs with a feasible result and
a Wilcoxon rank-sum test (``scipy.stats.mannwhitneyu``, two-sided) of each algorithm
against NSGA-II on pymoo IGD.

    python benchmarks/suite.py                 # full suite, 11 seeds: about 35 min on 2 cores
    python benchmarks/suite.py --quick         # ZDT1, ZDT3, BNH, MW2, 3 seeds: about 3.5 min

Writes ``<out>/suite.md`` and ``<out>/suite.csv`` (``suite_quick.*`` with ``--quick``),
atomically.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import functools
import itertools
import math
import os
import platform
import re
import shlex
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.indicators.gd import GD
from pymoo.indicators.igd import IGD
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from scipy.stats import mannwhitneyu, rankdata

from uavobs._io import atomic_write_files, atomic_write_text
from uavobs.algorithms.registry import ALGORITHMS, get_algorithm, plugin_source
from uavobs.metrics import pymoo_indicators, reference_front
from uavobs.reproduce import holm

__all__ = [
    "PROBLEMS",
    "QUICK_PROBLEMS",
    "BASELINE",
    "HV_REF_POINT",
    "ProblemSpec",
    "builtin_algorithms",
    "make_problem",
    "reference_front_for",
    "final_points",
    "equal_size_points",
    "run_one",
    "run_suite",
    "rank_sum_vs",
    "min_attainable_p",
    "summarize",
    "render_markdown",
    "write_atomic",
    "main",
]

N_EVAL = 25_000
POP_SIZE = 100
N_SEEDS = 11
N_FRONT = 1000
BASELINE = "nsga2"
EQUAL_SIZE = 50
"""Points scored by the equal-size IGD: NSGA-III's ``opt`` holds at most this many."""
HV_REF_POINT = (1.1, 1.1)
"""Hypervolume reference point in reference-normalised objectives (ideal 0, nadir 1)."""
ALPHA = 0.05
EXACT_MAX_SPLITS = 100_000
"""Tied samples with at most this many splits (C(n_x + n_y, n_x)) get an exact permutation p."""
REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "benchmarks" / "data"


def _unit_interval_dirs(n: int = N_FRONT) -> np.ndarray:
    """(n, 2) array whose first column is linspace(0, 1, n): pymoo's MW fronts overwrite col 1."""
    F = np.zeros((n, 2))
    F[:, 0] = np.linspace(0.0, 1.0, n)
    return F


@dataclass(frozen=True)
class ProblemSpec:
    """A suite problem: pymoo name, ``get_problem`` keywords and how to ask for its front."""

    label: str
    name: str
    problem_kwargs: dict[str, Any] = field(default_factory=dict)
    front_kwargs: Any = None  # callable -> kwargs of Problem.pareto_front (fresh arrays each time)
    front_note: str = ""
    front_file: str | None = None  # a shipped front (f1,f2 CSV) instead of pymoo's


# pymoo names the front-resolution keyword differently per problem; each entry asks for
# 1000 points; where pymoo cannot give 1000 (ZDT3, MW1, C2DTLZ2 filter their candidates) or
# its front is not the true one (SRN, MW3), a shipped 1000-point front is read instead
# (``front_file``, from `benchmarks/make_reference_fronts.py`).
_F1_UNIFORM = (
    "pymoo's analytic front at f1 = linspace(0, 1, 1000): uniform in f1, not in arc length "
    "as the shipped fronts, so the steep end f1 < 0.01 (6.8 % of the front's length in "
    "normalised objectives) holds 1 % of the points and weighs that little in IGD"
)
PROBLEMS: dict[str, ProblemSpec] = {
    s.name: s
    for s in (
        ProblemSpec("ZDT1", "zdt1", {}, lambda: {"n_pareto_points": N_FRONT}, _F1_UNIFORM),
        ProblemSpec("ZDT2", "zdt2", {}, lambda: {"n_pareto_points": N_FRONT}),
        ProblemSpec(
            "ZDT3",
            "zdt3",
            {},
            None,
            "pymoo's analytic front asked for 20001 points over its 5 regions, dominated "
            "region ends removed, thinned to 1000 (`benchmarks/make_reference_fronts.py`; "
            "asked for 1000 it gives 997)",
            "zdt3_front.csv",
        ),
        ProblemSpec("ZDT4", "zdt4", {}, lambda: {"n_pareto_points": N_FRONT}, _F1_UNIFORM),
        ProblemSpec("ZDT6", "zdt6", {}, lambda: {"n_pareto_points": N_FRONT}),
        ProblemSpec("BNH", "bnh", {}, lambda: {"n_points": N_FRONT}),
        ProblemSpec(
            "SRN",
            "srn",
            {},
            None,
            "ours (`benchmarks/make_reference_fronts.py`, epsilon-constraint): pymoo's textbook "
            "set x1 = -2.5 covers only f1 in [24.5, 212]; the true front runs from "
            "F = (10.1, 2.61) at x = (1.1, 3.7) to f1 = 223",
            "srn_front.csv",
        ),
        ProblemSpec(
            "MW1",
            "mw1",
            {},
            None,
            "pymoo's analytic front at 20001 candidates f1 = linspace(0, 1), its 9005 "
            "feasible points thinned to 1000 (`benchmarks/make_reference_fronts.py`; asked "
            "for 1000 it keeps 450)",
            "mw1_front.csv",
        ),
        ProblemSpec("MW2", "mw2", {}, lambda: {"ref_dirs": _unit_interval_dirs()}),
        ProblemSpec(
            "MW3",
            "mw3",
            {},
            None,
            "ours (`benchmarks/make_reference_fronts.py`, the smallest feasible g per f1): "
            "pymoo scales infeasible points of f1 + f2 = 1 outwards by 1.001 until feasible, "
            "up to 0.009 off the true front",
            "mw3_front.csv",
        ),
        ProblemSpec(
            "C2DTLZ2",
            "c2dtlz2",
            {"n_obj": 2},
            None,
            "pymoo's analytic front at 20001 Das-Dennis directions, its 10813 feasible "
            "points (r = 0.2) thinned to 1000 (`benchmarks/make_reference_fronts.py`; asked "
            "for 1000 it keeps 540)",
            "c2dtlz2_front.csv",
        ),
    )
}
"""Suite problems by pymoo name, in table order."""

QUICK_PROBLEMS = ("zdt1", "zdt3", "bnh", "mw2")
QUICK_SEEDS = 3


def make_problem(name: str) -> Problem:
    """A fresh pymoo problem instance for a suite name (``get_problem`` with its keywords)."""
    spec = PROBLEMS[name]
    return get_problem(spec.name, **spec.problem_kwargs)


@functools.cache
def reference_front_for(name: str) -> tuple[np.ndarray, int]:
    """Reference front of a suite problem and the size its source returned before filtering.

    The source is the shipped file of ``front_file`` (``benchmarks/make_reference_fronts.py``:
    the true SRN and MW3 fronts; pymoo's own ZDT3, MW1 and C2DTLZ2 fronts, densely asked
    for and thinned to 1000) or else ``Problem.pareto_front``, which caches its first answer
    whatever its arguments, so a fresh instance is asked each time. The answer is reduced to
    its non-dominated, distinct points (``uavobs.metrics.reference_front``). Returns
    ``(front (n_ref, 2), n_source)``; the array is read-only.
    """
    spec = PROBLEMS[name]
    if spec.front_file is not None:
        raw = np.loadtxt(DATA / spec.front_file, delimiter=",", comments="#", skiprows=5)
    else:
        raw = make_problem(name).pareto_front(**spec.front_kwargs())
    front = reference_front(raw)
    front.setflags(write=False)
    return front, len(raw)


def final_points(res: Any) -> tuple[np.ndarray, int, int]:
    """Feasible, non-dominated, distinct objective vectors of a result's ``opt``.

    Returns ``(P, n_opt, n_feasible)``: ``P`` of shape (k, n_obj) (k = 0 without a feasible
    point), the size of ``res.opt`` and its number of feasible members. pymoo's MOPSO-CD
    keeps an archive non-dominated in F alone, so infeasible members are filtered here for
    every algorithm alike. A feasible member with an infinite or NaN objective (no suite
    problem gives one; a problem added to the suite might) has no distance to a front: it
    counts in ``n_feasible`` but is left out of ``P``, so a run of only such members is
    scored (NaN indicators, HV 0, the worst in the rank test) as a run without a feasible
    result is, rather than aborting the whole suite.
    """
    opt = res.opt
    if opt is None or len(opt) == 0:
        return np.empty((0, 2)), 0, 0
    F = np.atleast_2d(np.asarray(opt.get("F"), dtype=float))
    feas = np.asarray(opt.get("feas"), dtype=bool).reshape(-1)
    n_feas = int(feas.sum())
    scored = feas & np.all(np.isfinite(F), axis=1)
    if not scored.any():
        return np.empty((0, F.shape[1])), len(opt), n_feas
    return reference_front(F[scored]), len(opt), n_feas


def equal_size_points(P: np.ndarray, k: int = EQUAL_SIZE, seed: int = 0) -> np.ndarray:
    """At most ``k`` of the non-dominated points ``P``, chosen by pymoo's pruning crowding.

    ``P`` as `final_points` gives it (one non-dominated front of distinct points); a set of
    ``k`` points or fewer is returned whole. A larger one is cut to ``k`` by pymoo's own
    ``RankAndCrowding(crowding_func="pcd")`` survival, which removes the most crowded point
    and recomputes the crowding distances until ``k`` remain, keeping both ends of the front
    (ties in the last removal are broken by ``seed``). The rule looks at the points alone,
    not at the reference front, so it scores no algorithm with knowledge it did not have.
    """
    P = np.atleast_2d(np.asarray(P, dtype=float))
    if len(P) <= k:
        return P
    # the points are feasible already: an unconstrained stand-in problem skips pymoo's split
    keep = RankAndCrowding(crowding_func="pcd").do(
        Problem(n_var=1, n_obj=P.shape[1]),
        Population.new(F=P),
        n_survive=int(k),
        random_state=np.random.default_rng(seed),
    )
    return np.asarray(keep.get("F"), dtype=float)


def run_one(
    problem: str,
    algorithm: str,
    seed: int,
    n_eval: int = N_EVAL,
    pop_size: int = POP_SIZE,
) -> dict[str, Any]:
    """One run and its indicators as a CSV row, determined by (problem, algorithm, seed).

    Except for ``mopso_cd``: pymoo 0.6.2's MOPSO_CD archive is truncated with an unseeded
    generator (see the Markdown notes), so its runs differ from call to call.

    Indicators are NaN when the final result has no feasible point, except ``hv``, which
    is then 0 (the hypervolume of an empty set). ``igd``/``gd`` are
    pymoo's (mean distance, raw objectives); ``igd_norm``/``gd_norm`` the same on
    reference-normalised objectives; ``igd_paper``/``gd_paper`` the paper's sqrt-sum form
    (normalised); ``hv`` the hypervolume of the normalised points w.r.t. ``HV_REF_POINT``.
    ``igd_50`` is pymoo's IGD of at most `EQUAL_SIZE` of the points (`equal_size_points`),
    so that results of different sizes are scored on equally many points;
    ``wall_s`` is the time of ``minimize`` alone, in seconds.
    """
    ref, n_pymoo = reference_front_for(problem)
    prob = make_problem(problem)
    name, overrides = parse_algorithm(algorithm)
    algo = get_algorithm(name, pop_size=pop_size, **overrides)
    t0 = time.perf_counter()
    res = minimize(prob, algo, ("n_eval", int(n_eval)), seed=int(seed), verbose=False)
    wall = time.perf_counter() - t0
    P, n_opt, n_feas = final_points(res)

    row: dict[str, Any] = {
        "problem": problem,
        "algorithm": algorithm,
        "seed": int(seed),
        "pop_size": int(pop_size),
        "n_eval_budget": int(n_eval),
        "n_eval": int(res.algorithm.evaluator.n_eval),
        "n_gen": int(res.algorithm.n_gen),
        "n_opt": n_opt,
        "n_feasible": n_feas,
        "feasible": n_feas > 0,
        "n_points": len(P),
        "n_points_50": 0,
        "n_ref": len(ref),
        "n_ref_pymoo": n_pymoo,
        "igd": np.nan,
        "igd_50": np.nan,
        "gd": np.nan,
        "igd_norm": np.nan,
        "gd_norm": np.nan,
        "igd_paper": np.nan,
        "gd_paper": np.nan,
        "hv": 0.0,  # the hypervolume of no point; the other indicators are undefined
        "wall_s": wall,
    }
    if len(P) > 0:
        ind = pymoo_indicators(P, ref, HV_REF_POINT, normalize=True)
        row.update(
            igd=float(IGD(ref)(P)),
            gd=float(GD(ref)(P)),
            igd_norm=ind["igd_pymoo"],
            gd_norm=ind["gd_pymoo"],
            igd_paper=ind["igd_paper"],
            gd_paper=ind["gd_paper"],
            hv=ind["hv"],
        )
        P50 = equal_size_points(P, EQUAL_SIZE, seed=int(seed))
        row.update(igd_50=float(IGD(ref)(P50)), n_points_50=len(P50))
    return row


def run_suite(
    problems: Sequence[str],
    algorithms: Sequence[str],
    seeds: Sequence[int],
    n_eval: int = N_EVAL,
    pop_size: int = POP_SIZE,
    jobs: int = 2,
) -> pd.DataFrame:
    """All runs (problem x algorithm x seed) as a DataFrame of `run_one` rows, in table order.

    ``jobs > 1`` spreads the runs over joblib worker processes; each run depends only on
    its (problem, algorithm, seed), so the numbers do not depend on ``jobs``.
    """
    from tqdm import tqdm

    # a name given twice ran its runs twice and `summarize` pooled them as one cell of twice
    # the runs: twice the sample in the rank test, signs 2 seeds cannot give
    for what, values in (("problems", problems), ("algorithms", algorithms), ("seeds", seeds)):
        twice = sorted({str(v) for v in values if list(values).count(v) > 1})
        if twice:
            raise ValueError(f"{what}: each at most once, got {', '.join(twice)} more than once")
    tasks = [(p, a, int(s)) for p in problems for a in algorithms for s in seeds]
    # a bar on a terminal only (stderr), so the recorded output stays the report alone
    bar = tqdm(total=len(tasks), desc="suite", unit="run", disable=not sys.stderr.isatty())
    if jobs == 1:
        rows = []
        for p, a, s in tasks:
            rows.append(run_one(p, a, s, n_eval, pop_size))
            bar.update()
    else:
        from joblib import Parallel, delayed

        # the cloudpickle joblib's workers use: its own copy up to joblib 1.5, the package
        # from 1.6 on (a cloudpickle installed beside an older joblib, e.g. by dask, is not it)
        try:
            from joblib.externals import cloudpickle
        except ImportError:
            import cloudpickle

        # Workers load this file as a module of their own: as a script (__main__) or as a
        # module loaded by path (tests, notebook) it is not importable by name there.
        if __name__ != "__main__":
            cloudpickle.register_pickle_by_value(sys.modules[__name__])
        path = str(Path(__file__).resolve())
        rows = []
        # in task order: joblib's generator yields in submission order, whatever finishes first
        for row in Parallel(n_jobs=jobs, return_as="generator")(
            delayed(_run_in_worker)(path, p, a, s, n_eval, pop_size) for p, a, s in tasks
        ):
            rows.append(row)
            bar.update()
    bar.close()
    return pd.DataFrame(rows)


def _run_in_worker(path: str, *args: Any) -> dict[str, Any]:
    """`run_one` from this file loaded once per worker process as module ``_uavobs_suite``."""
    import importlib.util

    mod = sys.modules.get("_uavobs_suite")
    if mod is None:
        spec = importlib.util.spec_from_file_location("_uavobs_suite", path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules["_uavobs_suite"] = mod
        spec.loader.exec_module(mod)
    return mod.run_one(*args)


def _exact_rank_sum_p(x: np.ndarray, y: np.ndarray) -> float:
    """Two-sided exact permutation p of the rank sum of x (mid-ranks for ties) over all
    C(n_x + n_y, n_x) splits of the pooled sample: twice the smaller tail share, at most 1,
    the convention of scipy's exact Mann-Whitney p and of ``scipy.stats.permutation_test``.
    (With ties the null distribution need not be symmetric when n_x != n_y, where "at least
    as far from the null mean" would give another p.)"""
    r = rankdata(np.concatenate([x, y]))  # inf ranks last; ties get their mid-rank
    n = len(x)
    observed = r[:n].sum()
    splits = np.fromiter(
        itertools.chain.from_iterable(itertools.combinations(range(len(r)), n)), dtype=np.intp
    ).reshape(-1, n)
    sums = r[splits].sum(axis=1)
    tol = 1e-9 * max(1.0, abs(observed))
    tail = min(np.mean(sums <= observed + tol), np.mean(sums >= observed - tol))
    return float(min(1.0, 2.0 * tail))


def rank_sum_vs(x: np.ndarray, y: np.ndarray, alpha: float = ALPHA) -> tuple[float, str]:
    """Two-sided Wilcoxon rank-sum (Mann-Whitney U) test of IGD samples x against y.

    NaN (a run without a feasible result) counts as worse than any finite IGD (+inf).
    Returns ``(p, sign)``: "+" if x is significantly *better* (smaller) than y at
    ``alpha``, "-" if significantly worse, "=" otherwise (and p = NaN if a sample is empty).

    p is scipy's (``method="auto"``: exact for samples of at most 8 without ties, else the
    normal approximation with tie and continuity corrections), except for tied samples of
    at most 8 with at most `EXACT_MAX_SPLITS` splits: there scipy's normal approximation is
    far from the truth (3 against 3 runs, each sample one repeated value: 0.047 where the
    exact p is 0.1), and the exact permutation p over every split is used instead.
    """
    x = np.where(np.isnan(x), np.inf, np.asarray(x, dtype=float))
    y = np.where(np.isnan(y), np.inf, np.asarray(y, dtype=float))
    if len(x) == 0 or len(y) == 0:
        return float("nan"), "="
    res = mannwhitneyu(x, y, alternative="two-sided")  # method "auto", see min_attainable_p
    p = float(res.pvalue)
    tied = np.unique(np.concatenate([x, y])).size < len(x) + len(y)
    if tied and min(len(x), len(y)) <= 8 and math.comb(len(x) + len(y), len(x)) <= EXACT_MAX_SPLITS:
        p = _exact_rank_sum_p(x, y)
    if not (p < alpha):
        return p, "="
    # U of x below its null mean n_x n_y / 2 <=> x tends to be smaller (better IGD)
    return p, "+" if res.statistic < len(x) * len(y) / 2.0 else "-"


def min_attainable_p(n: int) -> float:
    """Smallest p `rank_sum_vs` can give for two samples of n without ties: those of fully
    separated samples.

    For n <= 8 the p is exact (scipy's exact distribution, or `rank_sum_vs`'s permutation
    p with ties), 2 / C(2n, n), and no ties can lower it; above, scipy's normal
    approximation with continuity correction, which ties can lower.
    """
    a = np.arange(n, dtype=float)
    return float(mannwhitneyu(a, a + n, alternative="two-sided").pvalue)


def _iqr(v: pd.Series) -> float:
    """q75 - q25 of the defined values; NaN (shown as —) with fewer than two."""
    v = v.dropna()
    return float(v.quantile(0.75) - v.quantile(0.25)) if len(v) > 1 else float("nan")


def summarize(df: pd.DataFrame, baseline: str = BASELINE) -> pd.DataFrame:
    """Per problem x algorithm: medians/IQRs over feasible runs, feasible count, rank tests.

    Medians and IQRs are over the runs with a defined value (NaN if none; an IQR needs two):
    the feasible runs for IGD/GD, all runs for HV (0 without a feasible point); the rank test
    against ``baseline`` uses all runs, a run without a feasible result counting as worst.
    It is made on ``igd`` (``p_vs_baseline``, ``sign``) and on the equal-size ``igd_50``
    (``p50_vs_baseline``, ``sign50``), each also Holm-corrected over the algorithm's column
    (``p_holm``/``sign_holm``, ``p50_holm``/``sign50_holm``). When ``baseline`` is absent
    from ``df``, the p values are NaN and the signs empty.
    """
    if "igd_50" not in df.columns:  # a table written before the equal-size IGD existed
        df = df.assign(igd_50=np.nan, n_points_50=np.nan)
    rows = []
    for (prob, algo), g in df.groupby(["problem", "algorithm"], sort=False):
        row: dict[str, Any] = {
            "problem": prob,
            "algorithm": algo,
            "n_ref": int(g["n_ref"].iloc[0]),
            "n_runs": len(g),
            "n_feasible_runs": int(g["feasible"].sum()),
        }
        for col in ("igd", "igd_50", "igd_paper", "gd_paper", "hv"):
            row[f"{col}_median"] = float(g[col].median()) if g[col].notna().any() else np.nan
            row[f"{col}_iqr"] = _iqr(g[col])
        row["n_points_median"] = float(g["n_points"].median())
        row["n_points_50_median"] = float(g["n_points_50"].median())
        row["wall_s_median"] = float(g["wall_s"].median())
        base = df[(df["problem"] == prob) & (df["algorithm"] == baseline)]
        for col, p_col, s_col in (
            ("igd", "p_vs_baseline", "sign"),
            ("igd_50", "p50_vs_baseline", "sign50"),
        ):
            if len(base):
                p, sign = rank_sum_vs(g[col].to_numpy(), base[col].to_numpy())
            else:
                p, sign = float("nan"), ""
            row[p_col] = p
            row[s_col] = sign
        rows.append(row)
    out = pd.DataFrame(rows)
    _holm_column(out, "p_vs_baseline", "sign", "p_holm", "sign_holm")
    _holm_column(out, "p50_vs_baseline", "sign50", "p50_holm", "sign50_holm")
    return out


def _holm_column(out: pd.DataFrame, p_col: str, s_col: str, ph_col: str, sh_col: str) -> None:
    """Holm's correction over each algorithm's column (its tests against the baseline, one
    per problem): the adjusted p in ``ph_col`` and the sign a family-wise 5 % level would
    give in ``sh_col``."""
    out[ph_col] = np.nan
    out[sh_col] = ""
    for _algo, g in out.groupby("algorithm", sort=False):
        adj = holm({i: float(p) for i, p in zip(g.index, g[p_col], strict=True)})
        for i, p in adj.items():
            out.loc[i, ph_col] = p
            if np.isfinite(p):
                out.loc[i, sh_col] = out.loc[i, s_col] if p < ALPHA else "="


def perfect_front_igd(n_points: Sequence[int] = (50, 100, 200)) -> dict[int, float]:
    """pymoo IGD of ZDT1's exact front sampled at n evenly spaced f1 values, against the
    suite's 1000-point reference: what the number of points alone does to the score."""
    ref, _ = reference_front_for("zdt1")
    out = {}
    for n in n_points:
        f1 = np.linspace(0.0, 1.0, n)
        out[int(n)] = float(IGD(ref)(np.column_stack([f1, 1.0 - np.sqrt(f1)])))
    return out


# ----------------------------------------------------------------------------------------
# output
# ----------------------------------------------------------------------------------------


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    atomic_write_text(path, text)


def _fmt(v: float, digits: int = 4) -> str:
    return "—" if v is None or not np.isfinite(v) else f"{v:.{digits}g}"


def _fmt_p(p: float) -> str:
    if p is None or not np.isfinite(p):
        return "—"
    return f"{p:.1e}" if p < 1e-3 else f"{p:.3f}"


def _machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import joblib
    import pymoo
    import scipy

    return (
        f"{platform.system()} {platform.release()} {platform.machine()}, {cpu}, "
        f"{os.cpu_count()} logical CPUs; Python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}, pymoo {pymoo.__version__}, "
        f"pandas {pd.__version__}, joblib {joblib.__version__}"
    )


def _matrix(
    summary: pd.DataFrame,
    problems: Sequence[str],
    algorithms: Sequence[str],
    baseline: str,
    value: str,
    sign: str,
    sign_holm: str,
) -> list[str]:
    """Markdown rows of a problem x algorithm matrix of ``value`` with its signs against
    ``baseline``, the feasible counts and the +/=/- tallies (uncorrected and Holm)."""
    S = summary.set_index(["problem", "algorithm"])
    L = ["| problem | " + " | ".join(algorithms) + " |", "|---|" + "---|" * len(algorithms)]
    for p in problems:
        cells = []
        for a in algorithms:
            r = S.loc[(p, a)]
            cell = _fmt(r[value], 3)
            if a != baseline and r[sign]:
                cell += f" {r[sign]}"
            if r["n_feasible_runs"] < r["n_runs"]:
                cell += f" ({int(r['n_feasible_runs'])}/{int(r['n_runs'])})"
            cells.append(cell)
        L.append(f"| {PROBLEMS[p].label} | " + " | ".join(cells) + " |")
    if baseline in algorithms:

        def tally(column: str) -> str:
            cells = []
            for a in algorithms:
                if a == baseline:
                    cells.append("baseline")
                    continue
                s = summary[summary["algorithm"] == a][column]
                cells.append(f"{(s == '+').sum()}/{(s == '=').sum()}/{(s == '-').sum()}")
            return " | ".join(cells)

        L.append("| **+/=/-** | " + tally(sign) + " |")
        L.append("| **+/=/-, Holm per column** | " + tally(sign_holm) + " |")
    return L


def render_markdown(
    df: pd.DataFrame, summary: pd.DataFrame, meta: dict[str, Any], baseline: str = BASELINE
) -> str:
    """The Markdown report: header (command, date, machine, settings), matrix, full table."""
    problems = list(dict.fromkeys(df["problem"]))
    algorithms = list(dict.fromkeys(df["algorithm"]))
    n_seeds = df["seed"].nunique()
    S = summary.set_index(["problem", "algorithm"])
    L: list[str] = []
    L.append("# Standard-suite benchmark: registry algorithms on ZDT / constrained problems\n")
    L.append(f"- Command: `{meta['command']}`")
    L.append(f"- Date: {meta['date']}")
    L.append(f"- Machine: {meta['machine']}")
    L.append(
        f"- Settings: `minimize(problem, get_algorithm(name, pop_size={meta['pop_size']}), "
        f'("n_eval", {meta["n_eval"]}), seed=s)` for seeds {meta["seeds"]}; '
        f"algorithms {', '.join(algorithms)} with their registry defaults (options after `:` "
        f"in a name override them; `uavobs/algorithms/registry.py`); {meta['jobs']} joblib "
        "worker(s)."
    )
    L.append(f"- Total wall time: {meta['elapsed_s']:.0f} s ({len(df)} runs).")
    L.append(
        "- Final result = the feasible members of `res.opt`, reduced to distinct "
        "non-dominated points. A run without a feasible point has NaN IGD/GD and HV 0 (the "
        "hypervolume of no point); it is counted in *feasible* and enters the rank test as "
        "worse than any feasible run."
    )
    L.append(
        "- **IGD** = pymoo `IGD` (mean distance from each reference point to the nearest "
        "result point) in raw objectives, against the reference front below: the headline. "
        "**IGD_paper** = `uavobs.metrics.igd_paper` (SPEC 9: sqrt of the sum of squared "
        "distances / |P*|, objectives normalised by the reference front's ideal and nadir); "
        "**GD_paper** = `uavobs.metrics.gd_paper`, the same sum from the result's points "
        "(/ |P|), i.e. the RMS distance / sqrt(|P|): at equal distances it falls as "
        "1/sqrt(|P|), so its cells compare results of different sizes (a 1-point result "
        "on the front scores 0) and are no ranking; pymoo's GD (the mean distance, "
        "`gd` in the CSV) does not depend on |P|. "
        f"**HV** = pymoo `HV` on the same normalised objectives, reference point "
        f"{HV_REF_POINT} (the exact ZDT1 front scores 0.877)."
    )
    L.append(
        f"- IGD medians and IQR (q75 - q25) over runs with a feasible result, HV over all "
        f"runs; an IQR needs two values (— otherwise). p = two-sided "
        f"Wilcoxon rank-sum (`scipy.stats.mannwhitneyu`) of the algorithm's IGD against "
        f"{baseline}'s over the {n_seeds} seeds; sign at {ALPHA}: **+** significantly better "
        f"(lower IGD) than {baseline}, **-** significantly worse, **=** no significant "
        f"difference. Raw runs: `{meta['csv_name']}`."
    )
    p_min = min_attainable_p(n_seeds)
    if n_seeds <= 8:
        L.append(
            f"- With {n_seeds} seeds per algorithm the smallest attainable p is {p_min:.2g} "
            "(exact: scipy's exact distribution, or with tied values, e.g. several runs "
            "without a feasible result, the exact permutation p over every split)"
            + (f", so no sign can differ from **=** at {ALPHA}." if p_min >= ALPHA else ".")
        )
    else:
        L.append(
            f"- With {n_seeds} seeds per algorithm and no ties the smallest attainable p is "
            f"{p_min:.2g}; tied values (several runs without a feasible result) lower it a "
            "little, as scipy's normal approximation then corrects the variance for ties."
        )
    L.append(
        f"- The signs are per cell at {ALPHA}, not corrected for the "
        f"{len(problems)} tests in each algorithm's column; the tally row with Holm's "
        "correction per column (family-wise 5 %) follows the matrix."
    )
    ideal = perfect_front_igd()
    L.append(
        "- IGD depends on how many points a result has, not only on where they lie: ZDT1's "
        "exact front sampled at "
        + ", ".join(f"{n} evenly spaced points scores {v:.3g}" for n, v in ideal.items())
        + " against this 1000-point reference. The algorithms return fronts of different "
        "sizes (median points scored per cell below): NSGA-III's `opt` keeps at most one "
        "point per reference direction (50), pymoo's MOPSO-CD its archive (up to 200), the "
        "others up to their population of 100, so part of a difference between those cells "
        f"is the number of points. The matrix on at most {EQUAL_SIZE} points below takes "
        "that part out."
    )
    L.append(
        "- A cell marked (k/n) is the median of its k feasible runs only: it can look better "
        "than a cell of an algorithm that is feasible more often; the rank test, which counts "
        "each failed run as worst, is the comparison."
    )
    if "mopso_cd" in algorithms:
        L.append(
            "- **mopso_cd** is the registry's `SeededMOPSO_CD`: pymoo 0.6.2's own MOPSO_CD is "
            "not reproducible from its seed (`Algorithm.tell` also adds the infills to its "
            "`self.archive`, and `Archive.add` truncates an archive above 200 members with "
            "`RandomTruncation`, whose generator is unseeded: `pymoo/util/archive.py`, "
            "`random_state=None` -> `np.random.default_rng(None)`); the registry class draws "
            "that truncation from the algorithm's `random_state`, so every row here, mopso_cd "
            "included, is bit-reproducible per (problem, seed) on one type of CPU. Another "
            "CPU can change the last bits of numpy's vectorised arithmetic (its SIMD paths "
            "differ), and a run amplifies them: the per-seed values then differ a little."
        )
    L.append(
        "- Registry settings: nsga2 SBX(prob 0.9, eta 15) + PM(prob_var 0.1, eta 20); nsga3 "
        "50 Das-Dennis directions + PM(prob_var 0.1); mopso w 0.45, c1 = c2 = 1.2; ncmowoa "
        "and moedo their SPEC defaults; mopso_cd pymoo's MOPSO_CD defaults (archive 200).\n"
    )

    L.append("## Reference fronts\n")
    L.append("| problem | n_var | constraints | points asked | returned | used (n_ref) | note |")
    L.append("|---|---|---|---|---|---|---|")
    for p in problems:
        prob = make_problem(p)
        g = df[df["problem"] == p].iloc[0]
        L.append(
            f"| {PROBLEMS[p].label} | {prob.n_var} | {prob.n_ieq_constr} | {N_FRONT} | "
            f"{int(g['n_ref_pymoo'])} | {int(g['n_ref'])} | {PROBLEMS[p].front_note} |"
        )
    L.append("")

    L.append(f"## Median pymoo IGD (sign vs {baseline}; feasible runs if not all)\n")
    L.extend(_matrix(summary, problems, algorithms, baseline, "igd_median", "sign", "sign_holm"))
    L.append("")

    L.append("## Median number of points scored (feasible, distinct, non-dominated)\n")
    L.append("| problem | " + " | ".join(algorithms) + " |")
    L.append("|---|" + "---|" * len(algorithms))
    for p in problems:
        cells = [f"{S.loc[(p, a)]['n_points_median']:.0f}" for a in algorithms]
        L.append(f"| {PROBLEMS[p].label} | " + " | ".join(cells) + " |")
    L.append("")

    L.append(
        f"## Median pymoo IGD on at most {EQUAL_SIZE} points (sign vs {baseline}; feasible "
        "runs if not all)\n"
    )
    L.append(
        f"The same runs, each result cut to at most {EQUAL_SIZE} points before scoring "
        '(`equal_size_points`: pymoo\'s `RankAndCrowding(crowding_func="pcd")`, which drops '
        "the most crowded point and recomputes until "
        f"{EQUAL_SIZE} remain; smaller results are scored whole), so that the number of "
        "points no longer favours the algorithms that return more. The cut uses the points "
        "alone, not the reference front. ZDT1's exact front at "
        f"{EQUAL_SIZE} evenly spaced points scores "
        f"{perfect_front_igd((EQUAL_SIZE,))[EQUAL_SIZE]:.3g} against its reference. Signs: "
        "the rank test on these values.\n"
    )
    L.extend(
        _matrix(summary, problems, algorithms, baseline, "igd_50_median", "sign50", "sign50_holm")
    )
    L.append("")

    L.append("## Full table\n")
    L.append(
        "| problem | algorithm | feasible | IGD median | IGD IQR | IGD_paper median | "
        "IGD_paper IQR | GD_paper median | GD_paper IQR | HV median | HV IQR | p vs "
        + baseline
        + f" | sign | p Holm | sign Holm | points (median) | IGD, {EQUAL_SIZE} points, median "
        f"| sign, {EQUAL_SIZE} points | sign Holm, {EQUAL_SIZE} points | wall s (median) |"
    )
    L.append("|---|" + "---|" * 19)
    for p in problems:
        for a in algorithms:
            r = S.loc[(p, a)]
            L.append(
                f"| {PROBLEMS[p].label} | {a} | {int(r['n_feasible_runs'])}/{int(r['n_runs'])} | "
                f"{_fmt(r['igd_median'])} | {_fmt(r['igd_iqr'], 2)} | "
                f"{_fmt(r['igd_paper_median'])} | {_fmt(r['igd_paper_iqr'], 2)} | "
                f"{_fmt(r['gd_paper_median'])} | {_fmt(r['gd_paper_iqr'], 2)} | "
                f"{_fmt(r['hv_median'])} | {_fmt(r['hv_iqr'], 2)} | "
                f"{'—' if a == baseline else _fmt_p(r['p_vs_baseline'])} | "
                f"{'' if a == baseline else r['sign']} | "
                f"{'—' if a == baseline else _fmt_p(r['p_holm'])} | "
                f"{'' if a == baseline else r['sign_holm']} | "
                f"{r['n_points_median']:.0f} | {_fmt(r['igd_50_median'])} | "
                f"{'' if a == baseline else r['sign50']} | "
                f"{'' if a == baseline else r['sign50_holm']} | {r['wall_s_median']:.2f} |"
            )
    L.append("")
    wall = df.groupby("algorithm", sort=False)["wall_s"].sum()
    L.append(
        "Wall time per algorithm, summed over all its runs (s): "
        + ", ".join(f"{a} {wall[a]:.0f}" for a in algorithms)
        + f". With {meta['jobs']} workers on {os.cpu_count()} CPUs the runs share the machine."
    )
    return "\n".join(L) + "\n"


def parse_algorithm(spec: str) -> tuple[str, dict[str, Any]]:
    """``"ncmowoa:eliminate_duplicates=true:spiral_q=0.5"`` -> (registry name, overrides).

    Values are read as JSON where they parse (true, false, numbers), else kept as strings.
    The whole spec is the algorithm's label in the tables.
    """
    import json

    name, *options = spec.split(":")
    kwargs: dict[str, Any] = {}
    for opt in options:
        key, sep, value = opt.partition("=")
        if not sep or not key:
            raise ValueError(f"algorithm option {opt!r} of {spec!r}: expected KEY=VALUE")
        if key == "pop_size":
            raise ValueError(f"algorithm option pop_size of {spec!r}: use --pop-size")
        try:
            kwargs[key] = json.loads(value)
        except ValueError:
            kwargs[key] = value
    return name, kwargs


def check_algorithm(spec: str) -> None:
    """ValueError unless ``spec`` names a registry algorithm with options its constructor
    takes and accepts (`get_algorithm` checks names and values)."""
    name, kwargs = parse_algorithm(spec)
    try:
        get_algorithm(name, pop_size=POP_SIZE, **kwargs)
    except TypeError as exc:
        raise ValueError(f"{spec}: {exc}") from None


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), as the uavobs CLI."""

    def error(self, message: str) -> None:  # type: ignore[override]
        _fail(message)


def _fail(message: str) -> None:
    print(f"suite.py: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def builtin_algorithms() -> list[str]:
    """The registry's built-in names, in its order: the suite's default. `ALGORITHMS` also
    holds the names of installed plugins, which run only when named (``--algorithms``)."""
    return [a for a in ALGORITHMS if plugin_source(a) is None]


def _names(values: Sequence[str] | None, valid: Sequence[str], what: str) -> list[str] | None:
    if values is None:
        return None
    out = [v.strip().lower() for item in values for v in item.split(",") if v.strip()]
    bad = [v for v in out if v.split(":")[0] not in valid]
    if bad:
        _fail(f"unknown {what}: {', '.join(bad)} (choose from {', '.join(valid)})")
    twice = list(dict.fromkeys(v for v in out if out.count(v) > 1))
    if twice:
        _fail(f"{what} given more than once: {', '.join(twice)} (each at most once)")
    return out


def _check_out(out: Path, stem: str) -> None:
    """Fail before the runs (the full suite takes half an hour) unless ``out`` is, or can be
    made, a writable folder and its two targets are no folders."""
    if out.exists() and not out.is_dir():
        _fail(f"--out: must be a folder, got the file {out}")
    existing = next(p for p in (out, *out.parents) if p.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        _fail(f"--out: {out} is not writable ({existing} is not a writable folder)")
    for suffix in (".csv", ".md"):
        if (out / f"{stem}{suffix}").is_dir():
            _fail(f"--out: {out / (stem + suffix)} is a folder, not a file")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the suite from the command line, write the Markdown and CSV, print elapsed time."""
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="ZDT1, ZDT3, BNH, MW2 and 3 seeds")
    ap.add_argument("--seeds", type=int, default=None, help=f"seeds 1..N (default {N_SEEDS})")
    ap.add_argument("--problems", nargs="+", default=None, help="suite names, e.g. zdt1 mw2")
    ap.add_argument(
        "--algorithms",
        nargs="+",
        default=None,
        help="registry names, each optionally with options: ncmowoa:eliminate_duplicates=true",
    )
    ap.add_argument("--jobs", type=int, default=2, help="joblib worker processes")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results")
    ap.add_argument("--name", default=None, help="file stem (default suite / suite_quick)")
    ap.add_argument("--n-eval", type=int, default=N_EVAL, help="evaluations per run")
    ap.add_argument("--pop-size", type=int, default=POP_SIZE)
    args = ap.parse_args(argv)

    problems = _names(args.problems, list(PROBLEMS), "problem") or (
        list(QUICK_PROBLEMS) if args.quick else list(PROBLEMS)
    )
    algorithms = _names(args.algorithms, list(ALGORITHMS), "algorithm") or builtin_algorithms()
    for spec in algorithms:
        try:
            check_algorithm(spec)
        except ValueError as exc:
            _fail(str(exc))
    if args.name is not None and not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", args.name):
        _fail(f"--name: must be a file stem of letters, digits, '_', '.', '-', got {args.name!r}")
    n_seeds = args.seeds if args.seeds is not None else (QUICK_SEEDS if args.quick else N_SEEDS)
    if n_seeds < 1 or args.jobs < 1 or args.n_eval < 1 or args.pop_size < 4:
        ap.error("--seeds, --jobs, --n-eval must be >= 1 and --pop-size >= 4")
    seeds = list(range(1, n_seeds + 1))
    stem = args.name or ("suite_quick" if args.quick else "suite")
    _check_out(args.out, stem)

    t0 = time.perf_counter()
    df = run_suite(problems, algorithms, seeds, args.n_eval, args.pop_size, args.jobs)
    elapsed = time.perf_counter() - t0
    summary = summarize(df)

    cmd_args = list(sys.argv[1:] if argv is None else argv)
    meta = {
        "command": shlex.join(["python", "benchmarks/suite.py", *cmd_args]),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": _machine(),
        "pop_size": args.pop_size,
        "n_eval": args.n_eval,
        "seeds": f"1..{n_seeds}",
        "jobs": args.jobs,
        "elapsed_s": elapsed,
        "csv_name": f"{stem}.csv",
    }
    md = render_markdown(df, summary, meta)
    # one set: a crash cannot leave a new table beside the old runs, or the reverse
    atomic_write_files(
        {args.out / f"{stem}.csv": df.to_csv(index=False), args.out / f"{stem}.md": md}
    )
    print(md)
    print(f"wrote {args.out / (stem + '.md')} and {args.out / (stem + '.csv')}")
    print(f"elapsed {elapsed:.1f} s for {len(df)} runs with {args.jobs} job(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
