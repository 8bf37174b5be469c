"""The standard-suite benchmark machinery (benchmarks/suite.py) on a tiny setting."""

from __future__ import annotations

import math
import os
import sys
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from conftest import load_benchmark
from pymoo.core.evaluator import Evaluator
from pymoo.core.population import Population


@pytest.fixture(scope="module")
def suite():
    """benchmarks/suite.py loaded as a module (benchmarks/ is not a package)."""
    yield from load_benchmark("suite")


@pytest.fixture(scope="module")
def tiny_run(suite, tmp_path_factory):
    """One CLI run: ZDT1 and BNH, NSGA-II and NCMOWOA, 2 seeds, 2,000 evaluations."""
    out = tmp_path_factory.mktemp("suite")
    argv = ["--problems", "zdt1", "bnh", "--algorithms", "nsga2,ncmowoa", "--seeds", "2"]
    argv += ["--n-eval", "2000", "--jobs", "1", "--out", str(out), "--name", "tiny"]
    assert suite.main(argv) == 0
    return out, pd.read_csv(out / "tiny.csv"), (out / "tiny.md").read_text()


def test_raw_csv_has_one_finite_row_per_run(tiny_run):
    _, df, _ = tiny_run
    assert len(df) == 2 * 2 * 2
    assert set(zip(df["problem"], df["algorithm"], df["seed"], strict=True)) == {
        (p, a, s) for p in ("zdt1", "bnh") for a in ("nsga2", "ncmowoa") for s in (1, 2)
    }
    # every run spends exactly the budget (pop 100 divides 2,000) and keeps a feasible result
    assert (df["n_eval"] == 2000).all()
    assert df["feasible"].all() and (df["n_feasible"] >= df["n_points"]).all()
    for col in ("igd", "gd", "igd_paper", "gd_paper", "hv", "wall_s"):
        assert np.isfinite(df[col]).all(), col
    assert (df["igd"] > 0).all() and (df["hv"] > 0).all()
    # ZDT1's front lies in [0, 1]^2, so normalising by it leaves pymoo's IGD unchanged
    z = df[df["problem"] == "zdt1"]
    np.testing.assert_allclose(z["igd"], z["igd_norm"], rtol=1e-12)
    assert (df["n_ref"] == 1000).all()


def test_summary_rows_columns_and_self_test(suite, tiny_run):
    _, df, md = tiny_run
    summary = suite.summarize(df)
    assert list(summary[["problem", "algorithm"]].itertuples(index=False, name=None)) == [
        ("zdt1", "nsga2"),
        ("zdt1", "ncmowoa"),
        ("bnh", "nsga2"),
        ("bnh", "ncmowoa"),
    ]
    for col in ("igd_median", "igd_iqr", "igd_paper_median", "hv_median", "p_vs_baseline"):
        assert col in summary.columns
    assert np.isfinite(summary[["igd_median", "igd_paper_median", "hv_median"]]).all().all()
    assert (summary["n_feasible_runs"] == 2).all()
    self_p = summary.loc[summary["algorithm"] == "nsga2", "p_vs_baseline"]
    assert all(math.isnan(p) or p == 1.0 for p in self_p)
    # 2 seeds: the smallest attainable exact two-sided p is 2 / C(4, 2) = 1/3 -> no sign
    assert suite.min_attainable_p(2) == pytest.approx(1 / 3)
    assert (summary.loc[summary["algorithm"] == "ncmowoa", "p_vs_baseline"] >= 1 / 3 - 1e-12).all()
    assert (summary.loc[summary["algorithm"] == "ncmowoa", "sign"] == "=").all()
    # the Markdown carries the matrix row of each problem and a full-table row per pair
    assert "| ZDT1 | " in md and "| BNH | " in md
    assert md.count("| ZDT1 | ncmowoa | 2/2 |") == 1
    assert "(1.1, 1.1)" in md


def test_runs_are_deterministic_and_front_sizes(suite):
    a = suite.run_one("zdt1", "nsga2", 3, n_eval=1000)
    b = suite.run_one("zdt1", "nsga2", 3, n_eval=1000)
    assert a["igd"] == b["igd"] and a["hv"] == b["hv"]
    # every reference front has 1000 distinct non-dominated points: pymoo's own where it
    # gives 1000, else a shipped one (benchmarks/data/, make_reference_fronts.py)
    for p in suite.PROBLEMS:
        front, n_raw = suite.reference_front_for(p)
        assert (n_raw, len(front)) == (1000, 1000), p
        assert len(np.unique(front, axis=0)) == 1000, p
    shipped = {p for p, spec in suite.PROBLEMS.items() if spec.front_file}
    assert shipped == {"zdt3", "srn", "mw1", "mw3", "c2dtlz2"}


def test_shipped_pymoo_fronts_are_pymoos_own_points(suite):
    # ZDT3, MW1 and C2DTLZ2: pymoo's analytic front, densely asked for and thinned
    from pymoo.problems import get_problem

    zdt3 = suite.reference_front_for("zdt3")[0]
    x1 = zdt3[:, 0]  # f1 = x1, and g = 1 on the set
    np.testing.assert_allclose(
        zdt3[:, 1], 1 - np.sqrt(x1) - x1 * np.sin(10 * np.pi * x1), atol=1e-12
    )
    mw1 = suite.reference_front_for("mw1")[0]
    # the same points again from pymoo's front at their own f1
    again = get_problem("mw1").pareto_front(
        ref_dirs=np.column_stack([mw1[:, 0], np.zeros(len(mw1))])
    )
    np.testing.assert_allclose(np.sort(again, axis=0), np.sort(mw1, axis=0), atol=1e-12)
    c2 = suite.reference_front_for("c2dtlz2")[0]
    np.testing.assert_allclose(np.hypot(c2[:, 0], c2[:, 1]), 1.0, atol=1e-12)
    # spread: no two neighbours closer than half the median step (no clusters)
    for p in ("zdt3", "mw1", "c2dtlz2", "srn", "mw3"):
        f = suite.reference_front_for(p)[0]
        f = (f - f.min(axis=0)) / np.ptp(f, axis=0)
        d = np.linalg.norm(np.diff(f[np.argsort(f[:, 0])], axis=0), axis=1)
        assert d.min() > 0.3 * np.median(d), p


def test_rank_sum_sign_and_infeasible_runs(suite):
    good, bad = np.linspace(0.1, 0.2, 11), np.linspace(1.0, 2.0, 11)
    p, sign = suite.rank_sum_vs(good, bad)
    # 11 seeds: scipy's normal approximation, z = (60.5 - 0.5) / sqrt(11 * 11 * 23 / 12)
    z = 60.0 / math.sqrt(11 * 11 * 23 / 12)
    assert sign == "+" and p == pytest.approx(math.erfc(z / math.sqrt(2)), rel=1e-9)
    assert p == pytest.approx(suite.min_attainable_p(11)) and p < 1e-4
    # 3 seeds (--quick): exact distribution, 2 / C(6, 3) = 0.1 -> never significant at 0.05
    assert suite.min_attainable_p(3) == pytest.approx(2 / math.comb(6, 3))
    assert suite.rank_sum_vs(bad, good)[1] == "-"
    # runs without a feasible result (NaN) rank below every feasible run
    assert suite.rank_sum_vs(good, np.full(11, np.nan))[1] == "+"
    p_nan, sign_nan = suite.rank_sum_vs(np.full(3, np.nan), np.full(3, np.nan))
    assert sign_nan == "=" and (math.isnan(p_nan) or p_nan == 1.0)


def test_rank_sum_small_tied_samples_get_the_exact_permutation_p(suite):
    """scipy falls back to its normal approximation whenever there are ties; at 3 seeds
    (--quick) that gave p = 0.047 ("+") for two samples each of one repeated value, where
    every one of the C(6, 3) = 20 splits is equally likely and the exact p is 2 / 20."""
    same_a, same_b = np.full(3, 0.6096), np.full(3, 0.7)
    p, sign = suite.rank_sum_vs(same_a, same_b)
    assert p == pytest.approx(0.1) and sign == "="
    # all runs infeasible (NaN = +inf, tied) against three equal values: also exactly 0.1
    assert suite.rank_sum_vs(np.full(3, np.nan), np.ones(3)) == (pytest.approx(0.1), "=")
    # against scipy's exact permutation test of the same statistic (every split), with ties
    # between the samples, for equal and unequal sizes (a review: the unequal ones with ties
    # had another two-sided convention than scipy's)
    from scipy.stats import permutation_test, rankdata

    def rank_sum_of_x(a, b):
        return rankdata(np.concatenate([a, b]))[: len(a)].sum()

    for x, y in [
        (np.array([1.0, 1.0, 2.0, np.nan]), np.array([2.0, 3.0, 3.0, 3.0])),
        (np.array([1.0, 1.0, 1.0, 2.0, 2.0]), np.array([1.0, 2.0, 3.0])),
        (np.array([1.0, 2.0]), np.array([1.0, 1.0, 1.0, 3.0, 3.0, 2.0])),
    ]:
        pooled = np.where(np.isnan(np.r_[x, y]), np.inf, np.r_[x, y])
        ref = permutation_test(
            (pooled[: len(x)], pooled[len(x) :]),
            rank_sum_of_x,
            permutation_type="independent",
            n_resamples=np.inf,
            alternative="two-sided",
        )
        assert suite.rank_sum_vs(x, y)[0] == pytest.approx(ref.pvalue)
    # no ties, or 11 seeds: scipy's p as before
    assert suite.rank_sum_vs(np.arange(3.0), np.arange(3.0) + 3)[0] == pytest.approx(0.1)
    p11, s11 = suite.rank_sum_vs(np.full(11, np.nan), np.ones(11))
    assert s11 == "-" and p11 < suite.min_attainable_p(11)


def test_f1_uniform_reference_fronts_say_so(suite):
    """ZDT1/ZDT4: pymoo's front is uniform in f1; the table's note records the share."""
    f = suite.reference_front_for("zdt1")[0]
    f = f[np.argsort(f[:, 0])]
    step = np.linalg.norm(np.diff(f, axis=0), axis=1)
    assert np.mean(f[:, 0] < 0.01) == pytest.approx(0.01)
    # the steps starting below f1 = 0.01, in objectives that are already [0, 1]
    assert step[f[:-1, 0] < 0.01].sum() / step.sum() == pytest.approx(0.068, abs=5e-4)
    for p in ("zdt1", "zdt4"):
        assert "6.8 %" in suite.PROBLEMS[p].front_note and "1 %" in suite.PROBLEMS[p].front_note


def test_final_points_keeps_feasible_non_dominated(suite):
    problem = suite.make_problem("bnh")
    # BNH: (0, 5) violates (x1 - 5)^2 + x2^2 <= 25;
    # f(1, 1) = (8, 32) dominates f(0.5, 1.5) = (10, 32.5), both feasible
    X = np.array([[0.0, 5.0], [1.0, 1.0], [1.0, 1.0], [0.5, 1.5], [0.0, 0.0]])  # (1, 1) twice
    pop = Population.new(X=X)
    Evaluator().eval(problem, pop)
    P, n_opt, n_feas = suite.final_points(SimpleNamespace(opt=pop))
    assert (n_opt, n_feas) == (5, 4)
    np.testing.assert_allclose(P, problem.evaluate(np.array([[0.0, 0.0], [1.0, 1.0]]))[0])
    P, n_opt, n_feas = suite.final_points(SimpleNamespace(opt=pop[[0]]))
    assert P.shape == (0, 2) and (n_opt, n_feas) == (1, 0)
    assert suite.final_points(SimpleNamespace(opt=None))[1:] == (0, 0)
    # a review: a feasible member with an inf or NaN objective aborted the whole suite
    odd = Population.new(
        F=np.array([[np.inf, 1.0], [1.0, 2.0], [np.nan, 0.0]]), CV=np.zeros((3, 1))
    )
    P, n_opt, n_feas = suite.final_points(SimpleNamespace(opt=odd))
    np.testing.assert_array_equal(P, [[1.0, 2.0]])
    assert (n_opt, n_feas) == (3, 3)
    P, _, n_feas = suite.final_points(SimpleNamespace(opt=odd[[0, 2]]))
    assert P.shape == (0, 2) and n_feas == 2


def test_equal_size_points_cut_large_fronts_by_pruning_crowding(suite):
    # ZDT1's exact front at 200 evenly spaced points: the cut keeps 50 of them, both ends
    # included, spread evenly enough to score within 2 % of 50 evenly spaced points
    f1 = np.linspace(0.0, 1.0, 200)
    P = np.column_stack([f1, 1.0 - np.sqrt(f1)])
    Q = suite.equal_size_points(P, 50, seed=1)
    assert Q.shape == (50, 2)
    rows = {tuple(r) for r in P}
    assert all(tuple(q) in rows for q in Q)  # a subset, no new points
    assert {0.0, 1.0} <= set(Q[:, 0])
    ref, _ = suite.reference_front_for("zdt1")
    from pymoo.indicators.igd import IGD

    floor = suite.perfect_front_igd((50,))[50]
    assert IGD(ref)(Q) == pytest.approx(floor, rel=0.02)
    # scored whole it is 4x better: the cardinality effect the cut removes
    assert IGD(ref)(P) < 0.3 * floor
    # a crowded cluster loses its points first: 150 points near f1 = 0.5 and 50 spread ones
    rng = np.random.default_rng(0)
    f1 = np.concatenate([0.5 + 1e-4 * rng.random(150), np.linspace(0.0, 1.0, 50)])
    P = np.column_stack([f1, 1.0 - np.sqrt(f1)])
    Q = suite.equal_size_points(P, 50, seed=1)
    assert np.sum(np.abs(Q[:, 0] - 0.5) < 2e-4) <= 3
    # at or below the size: returned whole, in order
    np.testing.assert_array_equal(suite.equal_size_points(P[:50], 50), P[:50])
    np.testing.assert_array_equal(suite.equal_size_points(P[:7], 50), P[:7])


def test_equal_size_igd_in_rows_summary_and_markdown(suite, tiny_run):
    _, df, md = tiny_run
    assert (df["n_points_50"] == np.minimum(df["n_points"], 50)).all()
    assert np.isfinite(df["igd_50"]).all()
    # scoring fewer of the same points can only move IGD up (or leave it)
    assert (df["igd_50"] >= df["igd"] - 1e-15).all()
    assert (df.loc[df["n_points"] > 50, "igd_50"] > df.loc[df["n_points"] > 50, "igd"]).all()
    summary = suite.summarize(df)
    for col in ("igd_50_median", "p50_vs_baseline", "sign50", "p50_holm", "sign50_holm"):
        assert col in summary.columns
    assert (summary.loc[summary["algorithm"] == "ncmowoa", "sign50"] == "=").all()
    assert "## Median pymoo IGD on at most 50 points" in md
    assert md.count("| **+/=/-** |") == 2
    # the paper's GD falls as 1/sqrt(|P|): the table says so beside its column
    assert "falls as 1/sqrt(|P|)" in md


def test_write_atomic_replaces_without_leftovers(suite, tmp_path):
    target = tmp_path / "x.md"
    suite.write_atomic(target, "one")
    suite.write_atomic(target, "two")
    assert target.read_text() == "two"
    assert [f.name for f in tmp_path.iterdir()] == ["x.md"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_parallel_runs_match_serial(suite):
    args = (["zdt1"], ["nsga2", "ncmowoa"], [1, 2])
    serial = suite.run_suite(*args, n_eval=600, jobs=1)
    parallel = suite.run_suite(*args, n_eval=600, jobs=2)
    cols = ["problem", "algorithm", "seed", "n_eval", "igd", "igd_paper", "hv"]
    pd.testing.assert_frame_equal(serial[cols], parallel[cols])


def test_srn_reference_is_the_whole_front(suite):
    """pymoo's textbook SRN set starts at f1 = 24.5; the shipped front reaches f1's minimum
    F = (10.1, 2.61) at x = (1.1, 3.7), and no feasible point dominates any of its points."""
    from pymoo.problems import get_problem

    front, n = suite.reference_front_for("srn")
    assert n == len(front) >= 990
    assert front[:, 0].min() == pytest.approx(10.1, abs=1e-6)
    problem = get_problem("srn")
    F, G = problem.evaluate(np.array([[1.1, 3.7]]), return_values_of=["F", "G"])
    assert np.all(G <= 1e-9) and F[0] == pytest.approx([10.1, 2.61])
    assert get_problem("srn").pareto_front(n_points=100)[:, 0].min() > 24
    rng = np.random.default_rng(0)
    X = rng.uniform(-20, 20, size=(200_000, 2))
    F, G = problem.evaluate(X, return_values_of=["F", "G"])
    F = F[np.all(G <= 0, axis=1)]
    for p in front[::10]:
        assert not np.any(np.all(F <= p - 1e-6, axis=1))


def test_algorithm_options_in_a_name(suite):
    assert suite.parse_algorithm("ncmowoa") == ("ncmowoa", {})
    assert suite.parse_algorithm("ncmowoa:eliminate_duplicates=true:spiral_q=0.5") == (
        "ncmowoa",
        {"eliminate_duplicates": True, "spiral_q": 0.5},
    )
    assert suite.parse_algorithm("ncmowoa:infeasible_leader=front")[1] == {
        "infeasible_leader": "front"
    }
    with pytest.raises(ValueError, match="KEY=VALUE"):
        suite.parse_algorithm("ncmowoa:eliminate_duplicates")
    row = suite.run_one("zdt1", "ncmowoa:eliminate_duplicates=true", 1, n_eval=400, pop_size=20)
    assert row["algorithm"] == "ncmowoa:eliminate_duplicates=true" and row["feasible"]


def test_hv_is_zero_and_iqr_undefined_without_enough_runs(suite):
    row = suite.run_one("mw1", "mopso", 1, n_eval=200, pop_size=20)
    assert not row["feasible"] and row["hv"] == 0.0 and math.isnan(row["igd"])
    assert math.isnan(suite._iqr(pd.Series([0.3, np.nan])))
    assert suite._iqr(pd.Series([0.1, 0.3, np.nan])) == pytest.approx(0.1)


def _mw3_violations(F):
    """MW3's two constraints (pymoo's formulas, <= 0 feasible), which depend on F only."""
    f0, f1 = F[:, 0], F[:, 1]
    theta = 0.75 * np.pi * (np.sqrt(2) * f1 - np.sqrt(2) * f0)
    return np.column_stack(
        [f0 + f1 - 1.05 - 0.45 * np.sin(theta) ** 6, 0.85 - f0 - f1 + 0.3 * np.sin(theta) ** 2]
    )


def test_mw3_reference_is_the_true_front(suite):
    """Each shipped MW3 point is feasible and has the smallest feasible g = f1 + f2 >= 1 for
    its f1: moving it towards f2 - 1e-6 (same f1, smaller g) leaves the feasible set."""
    from pymoo.problems import get_problem

    front, _ = suite.reference_front_for("mw3")
    assert len(front) >= 900
    # pymoo's constraint values agree with the formula used here
    X = np.zeros((3, 15))
    X[:, 0] = [0.1, 0.5, 0.9]
    F, G = get_problem("mw3").evaluate(X, return_values_of=["F", "G"])
    np.testing.assert_allclose(_mw3_violations(F), G, atol=1e-12)
    assert np.all(_mw3_violations(front) <= 1e-12)
    inside = front.sum(axis=1) > 1.0 + 1e-9  # g = 1 is the bound: nothing below exists
    assert inside.sum() > 50
    below = front[inside] - np.array([0.0, 1e-6])
    assert np.all(np.any(_mw3_violations(below) > 0, axis=1))
    # pymoo's own front of the problem is dominated by it somewhere
    pymoo = get_problem("mw3").pareto_front(
        ref_dirs=np.column_stack([np.linspace(0, 1, 200), np.zeros(200)])
    )
    assert any(np.any(np.all(front <= r - 1e-9, axis=1)) for r in pymoo)


def test_mw3_reference_samples_its_steep_drops_as_the_rest(suite):
    """MW3's front has a vertical tangent near f1 = 0.3822 and 0.8536 (f2 falls by 0.03 over
    2e-4 in f1). The shipped front once took the drops for jumps: 4 gaps of 0.008-0.029
    where the median gap is 0.0015. Every gap is now within 1.5 median gaps, and the drops
    hold points strictly inside them (a point of the shipped front lies in f2 (0.62, 0.64)
    at f1 in (0.3821, 0.38215))."""
    front, _ = suite.reference_front_for("mw3")
    front = front[np.argsort(front[:, 0])]
    gaps = np.hypot(*np.diff(front, axis=0).T)  # f1, f2 both span [0, 1]: normalised
    assert gaps.max() <= 1.5 * np.median(gaps)
    drop = (front[:, 0] > 0.3821) & (front[:, 0] < 0.38215) & (front[:, 1] > 0.62)
    assert np.any(drop & (front[:, 1] < 0.64))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--algorithms", "ncmowoa:foo=1"], "unknown option(s) foo"),
        (["--algorithms", "ncmowoa:eliminate_duplicates=maybe"], "must be true or false"),
        (["--algorithms", "ncmowoa:pop_size=-3"], "use --pop-size"),
        (["--algorithms", "ncmowoa:spiral_q=-1"], "spiral_q"),
        (["--algorithms", "ncmowoa:spiral_q=nan"], "spiral_q"),
        (["--algorithms", "nsga3:n_ref_dirs=0"], "n_ref_dirs"),
        (["--algorithms", "ncmowoa:=1"], "KEY=VALUE"),
        (["--algorithms", "whale"], "unknown algorithm"),
        (["--problems", "tnk"], "unknown problem"),
        (["--name", "../../escape"], "--name: must be a file stem"),
        (["--seeds", "x"], "invalid int value"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(suite, capsys, tmp_path, argv, message):
    with pytest.raises(SystemExit) as exc:
        suite.main([*argv, "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert list(tmp_path.iterdir()) == []


def test_translation_script_moves_only_the_variables(monkeypatch):
    from pymoo.problems import get_problem

    for mod in load_benchmark("translation"):
        base = get_problem("zdt1")
        rng = np.random.default_rng(0)
        for name, (scale, offset) in mod.TRANSFORMS.items():
            moved = mod.Moved(base, scale, offset)
            # the box is the image of [0, 1]^n, and the objectives are the base's at x = T(y)
            np.testing.assert_allclose(
                np.sort([scale * moved.xl + offset, scale * moved.xu + offset], axis=0),
                [base.xl, base.xu],
                err_msg=name,
            )
            y = moved.xl + rng.random((20, base.n_var)) * (moved.xu - moved.xl)
            np.testing.assert_allclose(
                moved.evaluate(y), base.evaluate(scale * y + offset), rtol=1e-12, atol=1e-12
            )
            # the Pareto set moves with T: x_2..x_n = 0 is y = -offset / scale
            y_set = np.full((5, base.n_var), -offset / scale)
            y_set[:, 0] = (np.linspace(0, 1, 5) - offset) / scale
            F = moved.evaluate(y_set)
            np.testing.assert_allclose(F[:, 1], 1 - np.sqrt(F[:, 0]), atol=1e-9)
        monkeypatch.setattr(mod, "POP", 10)
        monkeypatch.setattr(mod, "N_EVAL", 100)
        igd = mod.run("zdt1", "shift x = y - 100", "ncmowoa", 1)
        assert math.isfinite(igd) and igd > 0


@pytest.fixture(scope="module")
def common():
    """benchmarks/_common.py loaded as a module."""
    yield from load_benchmark("_common")


def test_run_recorded_tees_and_writes_only_a_finished_run(common, tmp_path, monkeypatch, capsys):
    root = common.ROOT
    monkeypatch.chdir(root)
    out = tmp_path / "x.txt"
    seen = {}

    def main():
        seen["argv"] = list(sys.argv)
        print("first line")
        print("second", 2)

    monkeypatch.setattr(sys, "argv", ["benchmarks/x.py", "--seeds", "3", "--out", str(out)])
    common.run_recorded(main)
    assert seen["argv"] == ["benchmarks/x.py", "--seeds", "3"]  # --out is not the script's
    assert capsys.readouterr().out == "first line\nsecond 2\n"  # still printed
    assert out.read_text() == "$ python benchmarks/x.py --seeds 3\nfirst line\nsecond 2\n"

    def broken():
        print("half of a report")
        raise RuntimeError("killed")

    monkeypatch.setattr(sys, "argv", ["benchmarks/x.py", "--out", str(out)])
    with pytest.raises(RuntimeError):
        common.run_recorded(broken)
    # the earlier complete file stays, and no temporary file is left beside it
    assert out.read_text().startswith("$ python benchmarks/x.py --seeds 3\n")
    assert [f.name for f in tmp_path.iterdir()] == ["x.txt"]
    # without --out nothing is written
    monkeypatch.setattr(sys, "argv", ["benchmarks/x.py"])
    common.run_recorded(main)
    assert [f.name for f in tmp_path.iterdir()] == ["x.txt"]


def test_run_recorded_leaves_abbreviations_and_refuses_a_folder_first(
    common, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    seen = []

    def main():
        seen.append(list(sys.argv))

    # "--o" is an abbreviation of the script's own --objective, not of --out
    monkeypatch.setattr(sys, "argv", ["x.py", "--o", "mmd"])
    common.run_recorded(main)
    assert seen == [["x.py", "--o", "mmd"]] and list(tmp_path.iterdir()) == []
    # a folder as --out is refused before the run, not after it
    monkeypatch.setattr(sys, "argv", ["x.py", "--out", str(tmp_path)])
    with pytest.raises(ValueError, match="--out"):
        common.run_recorded(main)
    assert len(seen) == 1


def test_duplicate_names_would_pool_runs_and_fake_significance(suite):
    # run_suite with a seed (or problem, or algorithm) twice: 4 runs of 2 seeds in one cell,
    # where the rank test then gave signs that 2 seeds cannot give (min p 0.33)
    with pytest.raises(ValueError, match=r"seeds: each at most once, got 1 more than once"):
        suite.run_suite(["zdt1"], ["nsga2"], [1, 1, 2], n_eval=200, jobs=1)
    with pytest.raises(ValueError, match=r"algorithms: each at most once"):
        suite.run_suite(["zdt1"], ["nsga2", "nsga2"], [1], n_eval=200, jobs=1)


def test_duplicate_names_and_an_unusable_out_are_refused_before_the_runs(
    suite, capsys, tmp_path, monkeypatch
):
    # a file as --out, or a folder where suite.md goes, was a traceback after the whole run;
    # a name twice ran twice (below)
    ran = []
    monkeypatch.setattr(suite, "run_suite", lambda *a, **k: ran.append(a))
    afile = tmp_path / "afile"
    afile.write_text("keep")
    (tmp_path / "x.md").mkdir()
    for argv, message in (
        # a name given twice ran twice and was pooled into one cell of twice the runs
        (["--algorithms", "nsga2", "nsga2"], "algorithm given more than once: nsga2"),
        (["--algorithms", "nsga2,NSGA2"], "algorithm given more than once: nsga2"),
        (["--problems", "zdt1", "ZDT1"], "problem given more than once: zdt1"),
        (["--out", str(afile)], "--out: must be a folder"),
        (["--out", str(afile / "sub")], "is not writable"),
        (["--out", str(tmp_path), "--name", "x"], "x.md is a folder"),
    ):
        with pytest.raises(SystemExit) as exc:
            suite.main(["--problems", "zdt1", "--seeds", "1", "--out", str(tmp_path), *argv])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert ran == [] and afile.read_text() == "keep"


def test_the_default_algorithms_are_the_built_in_ones_not_an_installed_plugin(
    suite, monkeypatch, tmp_path
):
    # found by a fresh-install review: with the README's `myalgo` plugin installed, the
    # suite's default ran it too (not "the six registry algorithms"), and the suite notebook
    # failed (KeyError: 'myalgo') on its six plot markers
    import json

    from uavobs.algorithms import registry

    monkeypatch.setitem(registry.ALGORITHMS, "myalgo", registry.ALGORITHMS["nsga2"])
    ep = SimpleNamespace(name="myalgo", value="mypackage.module:build", dist=None)
    monkeypatch.setitem(registry._PLUGINS, "myalgo", ep)
    builtin = ["ncmowoa", "mopso", "nsga2", "moedo", "nsga3", "mopso_cd"]
    assert suite.builtin_algorithms() == builtin
    seen = []

    class Stop(Exception):
        pass

    def run_suite(problems, algorithms, *args):
        seen.append(list(algorithms))
        raise Stop

    monkeypatch.setattr(suite, "run_suite", run_suite)
    with pytest.raises(Stop):
        suite.main(["--quick", "--out", str(tmp_path)])
    with pytest.raises(Stop):
        suite.main(["--quick", "--algorithms", "myalgo", "--out", str(tmp_path)])
    assert seen == [builtin, ["myalgo"]]  # a plugin runs when named
    root = os.path.join(os.path.dirname(__file__), "..", "notebooks", "suite.ipynb")
    with open(root, encoding="utf-8") as f:
        cells = "".join("".join(c["source"]) for c in json.load(f)["cells"])
    assert "list(suite.ALGORITHMS)" not in cells and "suite.builtin_algorithms()" in cells
