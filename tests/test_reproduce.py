import csv

import numpy as np

from uavobs import Scenario
from uavobs.reproduce import PAPER_TABLE5, mc_stats, paired_shift, paired_test, reproduce


def test_stats_helpers():
    st = mc_stats([1.0, 2.0, 3.0, 4.0])
    assert st["mean"] == 2.5 and st["median"] == 2.5 and st["n"] == 4
    assert st["std"] == np.std([1, 2, 3, 4], ddof=1)
    assert paired_test([1, 2], [1, 2]) == 1.0
    assert np.isnan(paired_test([1], [2]))
    assert paired_test(np.arange(10.0), np.arange(10.0) + 1) < 0.01


def test_reproduce_small_end_to_end(tmp_path):
    sc = Scenario.paper().replace(duration=2.0, estimate_start=(290.0, 270.0, 0.1))  # 4 steps
    phases, runs = [], []
    res = reproduce(
        str(tmp_path),
        seeds=2,
        quick=True,
        jobs=1,
        scenario=sc,
        progress=lambda done, total: runs.append((done, total)),
        phase_progress=lambda *a: phases.append(a),
    )
    from uavobs.reproduce import PLANNERS, REPORT_FILES

    # every phase a person waits for reports its progress, up to done == total
    assert runs[-1] == (2 * len(PLANNERS), 2 * len(PLANNERS))
    assert [a for a in phases if a[0] == "front quality"] == [
        ("front quality", i, 4) for i in range(5)
    ]
    assert [a for a in phases if a[0] == "local optima"] == [
        ("local optima", i, 3) for i in range(4)
    ]

    # the set checked up front is the set written
    assert {p.name for p in tmp_path.iterdir()} - {"runs"} == set(REPORT_FILES)
    for name in REPORT_FILES:
        assert (tmp_path / name).stat().st_size > 0
    rows = list(csv.DictReader(open(tmp_path / "table5.csv")))
    assert len(rows) == len(PAPER_TABLE5) * 5
    fq = list(csv.DictReader(open(tmp_path / "front_quality.csv")))
    assert len(fq) == 4 * 5 * 2  # 4 step problems x 5 algorithms x 2 seeds
    assert all(float(r["igd_paper"]) >= 0 for r in fq if r["feasible"] == "True")
    assert len(res["claims"]) == 3 + len(PAPER_TABLE5) + 3 + 3
    assert all("**" in c for c in res["claims"])
    # the report's state count and k = 0 ratio are this scenario's, not the paper's (301, 1.33)
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "over the 5 states" in report and "301" not in report
    e0 = np.hypot(290.0 - 300.0, 270.0 - 300.0)  # |x_0 - x| / sqrt(tr P0), P0 15 m per axis
    text = f"one fixed estimate, the scenario's `estimate_start` (ratio {e0 / 450**0.5:.2f} at"
    assert text in report and "1.33" not in report
    # resuming does not recompute the runs
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*.json")}
    reproduce(str(tmp_path), seeds=2, quick=True, jobs=1, scenario=sc)
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*.json")}
    assert before == after and len(before) == 10 * 2


def test_one_seed_makes_every_itae_claim_undefined(tmp_path):
    # found by review: Table 3's claims said "undefined" on one seed, Table 5's ITAE claims
    # "not resolved" with p = nan
    sc = Scenario.paper().replace(duration=1.0)  # 2 steps
    res = reproduce(str(tmp_path), seeds=1, quick=True, jobs=1, scenario=sc)
    itae = [c for c in res["claims"] if "itae_" in c.split(":")[0]]
    assert len(itae) == 6
    assert all("**undefined (fewer than 2 complete pairs)**" in c for c in itae), itae


def test_paired_direction_follows_the_pairs_not_the_medians():
    # a is lower than b in 10 of 11 pairs, yet a's median is the higher one: the signed-rank
    # test is about the pairs, and so must be the direction reported with its p-value
    b = 10.0 * np.arange(11)
    a = b - 1.0
    a[5] = 50.5
    assert np.median(a) > np.median(b)
    assert paired_test(a, b) < 0.01
    assert paired_shift(a, b) < 0
    # the Hodges-Lehmann shift by hand for three pairs: d = (1, 2, 6), Walsh averages
    # 1, 1.5, 3.5, 2, 4, 6 -> median 2.75
    assert paired_shift([1.0, 2.0, 6.0], [0.0, 0.0, 0.0]) == 2.75


def test_acceptance_section_reports_the_first_five_seeds():
    from uavobs import Scenario
    from uavobs.planners import GridPlanner
    from uavobs.reproduce import acceptance_section
    from uavobs.simulation import simulate

    sc = Scenario.paper()
    runs = [simulate(sc, GridPlanner(objective="separation", n=5), seed=s, steps=2) for s in (0, 7)]
    lines = acceptance_section({"moo1_ncmowoa": runs})
    row = [x for x in lines if x.startswith("| moo1_ncmowoa")][0]
    s0 = runs[0].summary()
    assert row == (
        f"| moo1_ncmowoa | 1 | {s0['final_localization_error_m']:.3f} | "
        f"{s0['final_bias_error_deg']:.4f} | 2 of 300 |"
    )


def test_front_quality_scores_a_one_point_front_by_the_feasible_range(monkeypatch):
    """A step without conflict has a one-point reference front; its flat axes are divided
    by each objective's range over the feasible grid, not by 1 (raw units)."""
    import uavobs.metrics as metrics
    from uavobs.metrics import gd_paper, igd_paper, reference_scale
    from uavobs.planners import GridPlanner, ParetoPlanner
    from uavobs.reproduce import front_quality
    from uavobs.simulation import simulate

    sc = Scenario.paper().replace(duration=1.0)  # 2 steps
    run = simulate(sc, GridPlanner(n=21), seed=0)
    real = metrics.grid_reference_front
    seen = {}

    def one_point_front(problem, n, refine):
        X, F, info = real(problem, n=n, refine=refine)
        seen["info"] = info
        seen["ref"] = F[:1] + 1.0  # one point, off the algorithm's front
        return X[:1], seen["ref"], info

    monkeypatch.setattr(metrics, "grid_reference_front", one_point_front)
    (row,) = front_quality(run, [1], ("nsga2",), alg_seeds=1, grid_n=41, refine=3)
    assert row["feasible"]
    scale = reference_scale(seen["info"])
    assert scale is not None and np.all(scale > 0)
    algo = ParetoPlanner("nsga2", "mmd").solve(run.state(1).problem("mmd"), seed=1000, scenario=sc)
    F = np.unique(algo.opt.get("F"), axis=0)
    assert row["gd_paper"] == gd_paper(F, seen["ref"], scale)
    assert row["igd_paper"] == igd_paper(F, seen["ref"], scale)
    assert row["gd_paper"] != gd_paper(F, seen["ref"])  # raw units would give another value


def test_holm_adjustment_by_hand():
    from uavobs.reproduce import holm

    # sorted: a 0.01 x 3 = 0.03; c 0.03 x 2 = 0.06; b 0.04 x 1 = 0.04 -> max(0.06, 0.04)
    adj = holm({"a": 0.01, "b": 0.04, "c": 0.03, "d": float("nan")})
    assert adj["a"] == 0.03
    assert adj["c"] == adj["b"] == 0.06
    assert np.isnan(adj["d"])
    assert holm({"a": 0.6, "b": 0.7}) == {"a": 1.0, "b": 1.0}


def test_paired_drops_incomplete_pairs_and_counts_them():
    from uavobs.reproduce import _verdict, paired

    a = np.array([1.0, 2.0, np.nan, 4.0, 5.0, 6.0])
    b = np.array([2.0, 3.0, 1.0, np.nan, 6.0, 5.0])
    c = paired(a, b)
    assert c["n"] == 4 and c["n_dropped"] == 2
    assert c["n_lower"] == 3 and c["n_higher"] == 1
    assert c["p"] == paired_test([1, 2, 5, 6], [2, 3, 6, 5])
    assert c["shift"] == paired_shift([1, 2, 5, 6], [2, 3, 6, 5])
    # NaN never reaches the test: a comparison without complete pairs is undefined
    empty = paired([np.nan, 1.0], [1.0, np.nan])
    assert empty["n"] == 0 and "undefined" in _verdict(empty["shift"], empty["p"])
    # a zero shift is no difference, not "reversed"
    assert _verdict(0.0, 1.0) == "not resolved (zero paired shift)"
    assert _verdict(-1.0, 0.01) == "holds" and "reversed" in _verdict(1.0, 0.5)


def test_one_verdict_vocabulary_only_significance_holds_or_fails():
    # found by review: a reversed, non-significant result was "does not hold" in Table 3
    # and "not resolved" in Table 5
    from uavobs.reproduce import _verdict

    assert _verdict(-1.0, 0.01) == "holds"
    assert _verdict(1.0, 0.01) == "does not hold (significantly reversed)"
    assert _verdict(1.0, 0.16) == "not resolved (reversed, not significant)"
    assert _verdict(-1.0, 0.16) == "not resolved (same direction, not significant)"


def test_zero_differences_are_counted_and_named():
    from uavobs.reproduce import _pair_text, paired

    c = paired([1.0, 2.0, 3.0, 4.0], [1.0, 3.0, 4.0, 5.0])
    assert c["n_zero"] == 1 and c["n_lower"] == 3
    assert "(1 zero differences, left out of the test)" in _pair_text(c)


def test_rate_interval_is_clopper_pearson():
    from scipy.stats import binomtest

    from uavobs.reproduce import _rate_interval

    for k, n in ((0, 20), (0, 100), (3, 30), (30, 30)):
        ci = binomtest(k, n).proportion_ci(0.95, method="exact")
        np.testing.assert_allclose(_rate_interval(k, n), (ci.low, ci.high), rtol=1e-12, atol=1e-15)
    # 0 of 20 cannot rule out a rate above 5 %; 0 of 100 can
    assert _rate_interval(0, 20)[1] > 0.05 > _rate_interval(0, 100)[1]


def test_fig15_labels_the_bias_panel_in_degrees():
    # found by review: reproduce's key "itae_bias" (degrees) was not in the unit table, so
    # the committed Fig. 15's bias panel read "ITAE / 1e3 [-]"
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_itae_bars

    keys = ("itae_localization", "itae_bias", "itae_observability")
    fig = plot_itae_bars({"a": {k: [1.0, 2.0] for k in keys}}, keys)
    labels = [ax.get_ylabel() for ax in fig.axes]
    plt.close(fig)
    assert labels == ["ITAE / 1e3 [m s²]", "ITAE / 1e3 [deg s²]", "ITAE / 1e3 [s²]"]


def test_png_bytes_closes_the_figure_also_when_drawing_it_fails():
    # found by the resource review: a savefig that raised left the figure in pyplot's
    # registry, so a loop of failing renders kept every figure open
    import matplotlib.pyplot as plt
    import pytest

    from uavobs.plots import png_bytes

    fig = plt.figure()
    fig.add_subplot().plot([1.0, 2.0])
    with pytest.raises(ValueError):
        png_bytes(fig, dpi=-1)  # matplotlib refuses a negative dpi
    assert not plt.fignum_exists(fig.number)
    fig = plt.figure()
    assert png_bytes(fig).startswith(b"\x89PNG") and not plt.fignum_exists(fig.number)
