import csv
import re

import numpy as np
import pytest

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
    # the paper's value in the unit of ours, said in each row (the paper's ITAE / 1e3, 5.42,
    # stood beside our raw ITAE, 3013.9, in one row, neither labelled)
    loc = next(r for r in rows if (r["metric"], r["algorithm"]) == ("itae_localization", "ncmowoa"))
    assert float(loc["paper"]) == 5420.0 and loc["unit"].startswith("ITAE")
    igd = next(r for r in rows if (r["metric"], r["algorithm"]) == ("igd_paper_x100", "ncmowoa"))
    assert float(igd["paper"]) == 5.27 and igd["unit"].startswith("x 1e2")
    t3 = list(csv.DictReader(open(tmp_path / "table3.csv")))
    assert [float(r["paper_moo1"]) for r in t3] == [5420.0, 6830.0, 3220.0]
    assert all(r["unit"].startswith("ITAE") for r in t3)
    fq = list(csv.DictReader(open(tmp_path / "front_quality.csv")))
    assert len(fq) == 4 * 5 * 2  # 4 step problems x 5 algorithms x 2 seeds
    assert all(float(r["igd_paper"]) >= 0 for r in fq if r["feasible"] == "True")
    assert len(res["claims"]) == 3 + len(PAPER_TABLE5) + 3 + 3
    assert all("**" in c for c in res["claims"])
    # the report's state count and k = 0 ratio are this scenario's, not the paper's (301, 1.33)
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    # (the paper's count as a count of states: a bare "301" can be in a measured time, the
    # machine's name or the folder's path, as it once was at the lowest dependency versions)
    assert "over the 5 states" in report and not re.search(r"\b301 states\b", report)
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
    # found by review: with fewer steps than GD/IGD problems, rounding listed a step twice
    # ([0, 0, 1, 1] here) and its copy entered the paired tests as a pair of its own
    keys = [(r["step"], r["algorithm"], r["seed"]) for r in res["front_quality"]]
    assert len(keys) == len(set(keys))
    assert "on 2 step problems (steps [0, 1])" in res["report"]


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
    (row,) = front_quality(run, [1], ("nsga2",), alg_seeds=1, grid_n=41, refine=5)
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


# ---------------------------------------------------------------- figures (review of plots)


def _plot_runs(steps=6, seeds=(0, 1)):
    from uavobs.planners import ParetoPlanner
    from uavobs.simulation import simulate

    sc = Scenario.paper()
    return [simulate(sc, ParetoPlanner(algorithm="ncmowoa"), seed=s, steps=steps) for s in seeds]


def _with(run, **arrays):
    import dataclasses

    return dataclasses.replace(run, arrays={**run.arrays, **arrays})


def _map(nx=4, ny=4, step=10.0, j=None):
    from uavobs.observability import ObservabilityMap

    xs, ys = step * np.arange(nx), step * np.arange(ny)
    J = np.add.outer(ys, xs) / (step * max(nx + ny - 2, 1)) * 2.0 if j is None else j
    return ObservabilityMap(xs, ys, np.asarray(J, float), (0.0, 0.0), (20.0, 20.0), 3.0, 0.01)


def test_figures_draw_the_run_arrays():
    # a regression guard: what Figs. 11/12/13 draw is the Run's arrays (t = k dt; step
    # series at t[1:]; degrees where labelled; the PCRLB as given; the line at J-hat = 1)
    import matplotlib.pyplot as plt

    from uavobs.pcrlb import pcrlb_localization
    from uavobs.plots import plot_comparison, plot_estimation, plot_trajectory_and_turn_rate

    runs = _plot_runs(seeds=(0, 1, 2))
    r = runs[0]
    np.testing.assert_allclose(r.time, r.scenario.dt * np.arange(r.n_steps + 1))
    fig = plot_trajectory_and_turn_rate(r)
    a, b = fig.axes
    np.testing.assert_allclose(a.get_lines()[0].get_xydata(), r.positions)
    np.testing.assert_allclose(
        b.get_lines()[0].get_xydata(), np.c_[r.time[1:], np.degrees(r.controls[:, 1])]
    )
    plt.close(fig)
    pc = pcrlb_localization(r)
    fig = plot_estimation(r, pcrlb=pc)
    ax = fig.axes
    np.testing.assert_allclose(
        ax[1].get_lines()[0].get_xydata(), np.c_[r.time, r.localization_error]
    )
    np.testing.assert_allclose(ax[1].get_lines()[1].get_xydata(), np.c_[r.time, pc])
    np.testing.assert_allclose(
        ax[2].get_lines()[0].get_xydata(), np.c_[r.time, np.degrees(r.bias_error)]
    )
    np.testing.assert_allclose(ax[3].get_lines()[0].get_xydata(), np.c_[r.time[1:], r.j_hat])
    assert list(ax[3].get_lines()[1].get_ydata()) == [1.0, 1.0]
    plt.close(fig)
    fig = plot_comparison({"g": runs})
    Y = np.array([x.localization_error for x in runs])
    np.testing.assert_allclose(fig.axes[1].get_lines()[0].get_ydata(), np.median(Y, axis=0))
    band = fig.axes[1].collections[0].get_paths()[0].vertices
    lo, hi = np.percentile(Y, [25, 75], axis=0)
    for v in lo, hi:  # the band's outline passes through both quartile curves
        assert all(np.isclose(band[:, 1], y).any() for y in v)
    assert "IQR" in fig.axes[1].get_lines()[0].get_label()
    plt.close(fig)


def test_map_cells_are_centred_on_their_grid_points():
    # found by review: imshow got the first and last grid points as its extent, which are
    # the outer cell edges, so every cell was drawn up to half a cell off its point (5 m at
    # a 10 m grid) and the white unobservable cells did not sit inside the red J = 1 contour
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_observability_maps

    fig = plot_observability_maps([_map()])
    ext = fig.axes[0].images[0].get_extent()
    plt.close(fig)
    np.testing.assert_allclose(ext, [-5.0, 35.0, -5.0, 35.0])


def test_map_colorbar_is_washed_out_where_the_cells_are():
    # found by review: cells at or above J-hat = 1 are drawn under a white veil, but the
    # colorbar showed 1-5 in full colour, a range no cell of the map ever showed
    import matplotlib.pyplot as plt
    from matplotlib.collections import QuadMesh
    from matplotlib.colors import to_rgba

    from uavobs.plots import plot_observability_maps

    fig = plot_observability_maps([_map()])
    cax = fig.axes[-1]
    veils = [p for p in cax.patches if p.get_facecolor()[:3] == (1.0, 1.0, 1.0)]
    ys = [(p.get_y(), p.get_y() + p.get_height()) for p in veils]
    over = fig.axes[0].images[0].get_cmap().get_over()
    plt.close(fig)
    assert len(veils) == 1 and veils[0].get_alpha() == 0.85
    np.testing.assert_allclose(ys[0], (1.0, 5.0))
    top = np.asarray(to_rgba(plt.get_cmap("viridis")(1.0)))
    np.testing.assert_allclose(over, 0.15 * top + 0.85)
    # the veil stays above the colour strip, which the colorbar redraws when the norm changes
    fig = plot_observability_maps([_map()])
    cax = fig.axes[-1]
    fig.axes[0].images[0].set_clim(0.0, 4.0)
    (veil,) = [p for p in cax.patches if p.get_facecolor()[:3] == (1.0, 1.0, 1.0)]
    (solids,) = [c for c in cax.collections if isinstance(c, QuadMesh)]
    assert veil.get_zorder() > solids.get_zorder()
    plt.close(fig)
    fig = plot_observability_maps([_map()], vmax=1.0)  # nothing above 1 on the bar: no veil
    assert not [p for p in fig.axes[-1].patches if p.get_facecolor()[:3] == (1.0, 1.0, 1.0)]
    # ... but its arrow (J-hat above 1: all unobservable) is washed out as those cells are
    np.testing.assert_allclose(fig.axes[0].images[0].get_cmap().get_over(), 0.15 * top + 0.85)
    plt.close(fig)
    # below 1 the arrow also stands for observable cells (vmax < J-hat < 1): the top colour
    fig = plot_observability_maps([_map()], vmax=0.5)
    np.testing.assert_allclose(fig.axes[0].images[0].get_cmap().get_over(), top)
    plt.close(fig)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"vmax: must be a finite number > 0"):
            plot_observability_maps([_map()], vmax=bad)
    assert plt.get_fignums() == []


def test_several_maps_keep_their_titles_and_labels_inside_the_figure():
    # found by review: with 2 or more maps, constrained layout put the titles above and
    # the x labels below the figure's edge (cut off in the PNG of `uavobs map`)
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_observability_maps

    fig = plot_observability_maps([_map(), _map(), _map()])
    fig.canvas.draw()
    bb = fig.get_tightbbox(fig.canvas.get_renderer())
    w, h = fig.get_size_inches()
    plt.close(fig)
    assert bb.x0 >= 0 and bb.y0 >= 0 and bb.x1 <= w and bb.y1 <= h


def test_a_map_of_one_row_or_without_a_crossing_draws():
    # found by review: a grid of one cell (or one row) failed in matplotlib's contour
    # ("Input z must be at least a (2, 2) shaped array")
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_observability_maps, png_bytes

    for mp in (_map(1, 1, j=[[3.0]]), _map(5, 1), _map(j=np.full((4, 4), 0.5))):
        assert png_bytes(plot_observability_maps([mp]))[:4] == b"\x89PNG"
    assert plt.get_fignums() == []


def test_estimation_figure_says_when_j_hat_was_not_computed():
    # found by review: a planner that reports NaN J-hat got an empty panel (d) with only the
    # unobservability line, and a linear axis from -0.05 to 0.05 s; nothing said why
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_estimation

    r = _plot_runs(seeds=(0,))[0]
    fig = plot_estimation(_with(r, j_hat=np.full(r.n_steps, np.nan)))
    texts = [t.get_text() for t in fig.axes[3].texts]
    xlim = fig.axes[3].get_xlim()
    plt.close(fig)
    assert any("not finite" in t and f"{r.n_steps} of {r.n_steps}" in t for t in texts)
    # the whole time axis with matplotlib's margin (found before: a marker on the last step
    # was cut in half by an axis ending there)
    pad = plt.rcParams["axes.xmargin"] * (r.time[-1] - r.time[0])
    assert pad > 0 and xlim == pytest.approx((r.time[0] - pad, r.time[-1] + pad))
    fig = plot_estimation(_with(r, j_hat=np.r_[np.full(r.n_steps - 1, np.nan), 2.0]))
    (line,) = fig.axes[3].get_lines()[:1]
    assert list(line.get_markevery()) == [r.n_steps - 1]  # the last step's marker, drawn whole
    assert fig.axes[3].get_xlim()[1] > r.time[-1]
    plt.close(fig)


def test_comparison_not_log_where_a_panel_has_nothing_positive_and_says_no_j_hat():
    # found by review: Figs. 13/14 set every panel to log unconditionally, so a panel with
    # no positive value (here a bias error of 0) drew nothing but a "cannot be log-scaled"
    # warning; a group without J-hat was listed in the legend and drawn nowhere
    import warnings

    import matplotlib.pyplot as plt

    from uavobs.plots import plot_comparison

    runs = _plot_runs()
    zero = [_with(r, bias_error=np.zeros_like(r.bias_error)) for r in runs]
    nan = [_with(r, j_hat=np.full(r.n_steps, np.nan)) for r in runs]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plot_comparison({"zero": zero, "user": nan})
    scales = [a.get_yscale() for a in fig.axes]
    texts = [t.get_text() for t in fig.axes[3].texts]
    plt.close(fig)
    assert scales[1:] == ["log", "linear", "log"]
    assert any("not finite" in t and "user" in t for t in texts)


def test_comparison_tells_ten_and_more_groups_apart():
    # found by review: groups 0 and 10 got the same colour and the same solid line (the
    # colour cycle has 10), so the legend could not tell them apart; a line style now
    # changes with the colour (also for grayscale)
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_comparison

    r = _plot_runs(seeds=(0,))[0]
    fig = plot_comparison({f"g{i}": [r] for i in range(12)}, with_estimates=False)
    styles = [(ln.get_color(), ln.get_linestyle()) for ln in fig.axes[0].get_lines()]
    plt.close(fig)
    assert len(set(styles)) == 12
    assert len({s for _, s in styles[:5]}) >= 4  # the paper's five: apart without colour


def test_comparison_refuses_empty_and_ragged_groups_by_name():
    # found by review: {} failed with StopIteration, an empty group with IndexError, runs
    # of different lengths in a group with numpy's "inhomogeneous shape"
    import matplotlib.pyplot as plt
    import pytest

    from uavobs.plots import plot_comparison

    a, b = _plot_runs(steps=3, seeds=(0,))[0], _plot_runs(steps=4, seeds=(1,))[0]
    with pytest.raises(ValueError, match="at least one group"):
        plot_comparison({})
    with pytest.raises(ValueError, match=r"groups\['x'\]: no runs"):
        plot_comparison({"x": []})
    with pytest.raises(ValueError, match=r"same number of steps, got \[3, 4\]"):
        plot_comparison({"x": [a, b]})
    assert plt.get_fignums() == []


def test_itae_bars_leave_out_missing_values_and_say_so():
    # found by review: a None (observability ITAE of a run without J-hat), NaN or inf made
    # the median NaN or inf and the bar vanished without a word; an empty list was an
    # IndexError
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_itae_bars

    keys = ("itae_localization", "itae_observability")
    table = {
        "a": {"itae_localization": [1e3, np.inf, 3e3], "itae_observability": [None, None]},
        "b": {"itae_localization": [2e3], "itae_observability": []},
    }
    fig = plot_itae_bars(table, keys)
    heights = [[p.get_height() for p in ax.patches] for ax in fig.axes]
    texts = [[t.get_text() for t in ax.texts] for ax in fig.axes]
    plt.close(fig)
    assert heights == [[2.0, 2.0], [0.0, 0.0]]
    assert texts == [["2 of 3"], ["n/a", "n/a"]]


def test_one_step_series_are_drawn_with_a_marker():
    # found by review: a 1-step run's turn rate and J-hat are one point each, which a line
    # without a marker does not draw: the panels looked empty
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_comparison, plot_estimation, plot_trajectory_and_turn_rate

    r = _plot_runs(steps=1, seeds=(0,))[0]
    figs = [plot_trajectory_and_turn_rate(r), plot_estimation(r), plot_comparison({"g": [r]})]
    lines = [figs[0].axes[1].get_lines()[0], figs[1].axes[3].get_lines()[0]]
    lines.append(figs[2].axes[3].get_lines()[0])
    markers = [ln.get_marker() for ln in lines]
    for f in figs:
        plt.close(f)
    assert markers == ["o", "o", "o"]


def test_points_between_gaps_get_markers_and_only_they():
    # found by review: a series of finite values separated by NaN (a planner that reports
    # J-hat on some steps only) drew nothing, as only a one-point series got a marker
    from uavobs.plots import _marker

    assert _marker([1.0, 2.0, 3.0]) == {}
    assert _marker([np.nan, np.nan]) == {}
    assert _marker([5.0]) == {"marker": "o", "markevery": [0]}
    y = [1.0, np.nan, 2.0, 3.0, np.nan, 4.0, np.inf, 5.0]
    assert _marker(y) == {"marker": "o", "markevery": [0, 5, 7]}
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    (line,) = ax.plot(np.arange(len(y)), y, **_marker(y))
    fig.canvas.draw()
    assert line.get_marker() == "o" and list(line.get_markevery()) == [0, 5, 7]
    plt.close(fig)


def test_a_figure_that_fails_is_closed():
    # found by review: a plot function that raised half-way left its figure open in pyplot
    # (a notebook shows it; a long session accumulates them)
    import matplotlib.pyplot as plt
    import pytest

    from uavobs.plots import plot_estimation

    r = _plot_runs(steps=3, seeds=(0,))[0]
    with pytest.raises(ValueError):
        plot_estimation(r, pcrlb=np.ones(2))  # a bound of the wrong length
    assert plt.get_fignums() == []


def test_a_failing_figure_closes_its_own_figure_not_another_threads():
    # review of 71c08b1: _closed_on_error closed every figure new in pyplot since the call
    # began, so a figure another thread made meanwhile (a server drawing in threads, joblib's
    # threading backend) was closed under it when this one failed
    import threading

    import matplotlib.pyplot as plt
    import pytest

    from uavobs.plots import plot_estimation

    r = _plot_runs(steps=3, seeds=(0,))[0]
    mine_open, made = threading.Event(), threading.Event()
    other = {}

    class Bound:  # a PCRLB of the wrong length, read while the other thread draws
        def __array__(self, dtype=None, copy=None):
            mine_open.set()
            assert made.wait(10)
            return np.ones(2)

    def draw():
        assert mine_open.wait(10)
        other["fig"] = plt.figure()
        made.set()

    before = plt.figure()  # the caller's own, open before the call
    t = threading.Thread(target=draw)
    t.start()
    try:
        with pytest.raises(ValueError):
            plot_estimation(r, pcrlb=Bound())
    finally:
        t.join()
    try:
        assert plt.fignum_exists(other["fig"].number) and plt.fignum_exists(before.number)
        assert len(plt.get_fignums()) == 2  # plot_estimation's own figure was closed
    finally:
        plt.close(other["fig"])
        plt.close(before)


def test_comparison_says_when_some_runs_of_a_group_have_no_j_hat():
    # review of 71c08b1: the band became a nanmedian, so a run without J-hat on some steps
    # is left out there silently (the legend says 3 runs, the median is of 2); np.median
    # had left a gap. The note names the group and how many of its runs
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_comparison

    runs = _plot_runs(seeds=(0, 1, 2))
    part = _with(runs[2], j_hat=np.where(np.arange(runs[2].n_steps) >= 2, np.nan, 1.0))
    fig = plot_comparison({"g": [runs[0], runs[1], part], "h": runs[:2]})
    texts = [t.get_text() for t in fig.axes[3].texts]
    plt.close(fig)
    assert any("some steps" in t and "g (1 of 3 runs)" in t and "h (" not in t for t in texts)


def test_mc_stats_of_one_value_has_no_std():
    # found by review: one seed gave std 0.0, printed "mean ± 0.000" as if measured
    st = mc_stats([3.0])
    assert st["mean"] == st["median"] == 3.0 and st["n"] == 1
    assert np.isnan(st["std"])


def test_stats_refuse_samples_they_would_miscount_or_broadcast():
    from uavobs.reproduce import paired

    # one row of three values: n was 1 and the std NaN; a scalar was len()'s TypeError
    with pytest.raises(
        ValueError, match=r"x: must be a 1-D sample, got an array of shape \(1, 3\)"
    ):
        mc_stats([[1.0, 2.0, 3.0]])
    assert mc_stats(3.0)["n"] == 1 and mc_stats(3.0)["mean"] == 3.0
    # a one-value b was broadcast: a shift of 0.0 for three "pairs"; unequal lengths a
    # numpy broadcasting error naming nothing
    message = "a, b: paired samples must be 1-D and of one length"
    for b in ([2.0], [1.0, 2.0]):
        for f in (paired_shift, paired_test, paired):
            with pytest.raises(ValueError, match=message):
                f([1.0, 2.0, 3.0], b)
    assert paired_shift([1.0, 2.0, 3.0], [0.0, 0.0, 0.0]) == 2.0


def test_comparison_refuses_a_group_of_runs_with_other_times():
    # found by review: runs of one step count but another dt were drawn over the first
    # run's times, their median taken across different times
    import dataclasses

    import pytest

    from uavobs.plots import plot_comparison

    r = _plot_runs(steps=3, seeds=(0,))[0]
    other = dataclasses.replace(r, scenario=r.scenario.replace(dt=1.0))
    other = _with(other, time=1.0 * np.arange(r.n_steps + 1))
    with pytest.raises(ValueError, match=r"groups\['g'\]: every run of a group must have the"):
        plot_comparison({"g": [r, other]})
    plot_comparison({"a": [r], "b": [other]})  # groups of their own: each on its own times


def test_estimation_refuses_a_pcrlb_that_is_not_the_localization_bound():
    # found by review: the full bound matrices (uavobs.pcrlb.pcrlb, the parameter's name) or
    # a series of another length failed inside matplotlib with its own words, and a
    # (K + 1, 2) array was drawn as two "PCRLB" lines
    import matplotlib.pyplot as plt
    import pytest

    from uavobs.pcrlb import pcrlb, pcrlb_localization
    from uavobs.plots import plot_estimation

    r = _plot_runs(steps=3, seeds=(0,))[0]
    before = plt.get_fignums()
    for bad in (pcrlb(r), pcrlb_localization(r)[1:], np.ones((r.n_steps + 1, 2))):
        with pytest.raises(ValueError, match="pcrlb: expected the localization bound"):
            plot_estimation(r, pcrlb=bad)
    assert plt.get_fignums() == before
    fig = plot_estimation(r, pcrlb=list(pcrlb_localization(r)))
    assert len(fig.axes[1].get_lines()) == 2
    plt.close(fig)


def test_itae_bars_take_one_key_given_as_a_string():
    # found by review: keys="itae_localization" was read as its characters (KeyError 'i')
    import matplotlib.pyplot as plt

    from uavobs.plots import plot_itae_bars

    fig = plot_itae_bars({"a": {"itae_localization": [1.0, 3.0]}}, keys="itae_localization")
    assert [ax.get_title() for ax in fig.axes] == ["itae_localization / 1e3"]
    plt.close(fig)


def test_acceptance_section_names_the_seeds_it_has():
    # found by review: the quick report (seeds 0-2) headed its table "seeds 0-4"
    from uavobs.planners import GridPlanner
    from uavobs.reproduce import acceptance_section
    from uavobs.simulation import simulate

    sc = Scenario.paper()
    runs = [
        simulate(sc, GridPlanner(objective="separation", n=5), seed=s, steps=1) for s in range(3)
    ]
    assert acceptance_section({"moo1_ncmowoa": runs})[0].startswith("### Final errors, seeds 0-2 (")
    assert acceptance_section({"moo1_ncmowoa": runs[:1]})[0].startswith(
        "### Final errors, seed 0 ("
    )
    assert acceptance_section({"moo1_ncmowoa": [runs[0], runs[2]]})[0].startswith(
        "### Final errors, seeds 0, 2 ("
    )


def test_report_says_which_steps_moo1_local_optima_used_and_a_half_median(monkeypatch, tmp_path):
    # found by review: MOO1's local-optima test took the first fifth of the step problems
    # (steps 0..57 of the paper run) while the text said "On 100 step problems ... steps
    # 0..299"; and the reference size median 372.5 of the quick report was printed "372"
    import uavobs.gradient_checks as gc
    import uavobs.reproduce as rp

    sc = Scenario.paper().replace(duration=4.0)  # 8 steps: 8 local-optima states, MOO1 on 5

    def fake_front_quality(run, steps, algorithms, alg_seeds, grid_n, **kw):
        return [
            {
                "step": k,
                "algorithm": a,
                "seed": 1000 + s,
                "time_s": 0.01,
                "n_ref": 372 if i < len(steps) // 2 else 373,
                **dict.fromkeys(("gd_paper", "igd_paper", "gd_pymoo", "igd_pymoo"), 0.01),
                "hv": 1.0,
            }
            for i, k in enumerate(steps)
            for a in algorithms
            for s in range(alg_seeds)
        ]

    given = {}

    def fake_local_optima_rate(states, objective, **kw):
        given[objective] = len(states)
        return {"worse": 0, "rate": 0.0, "gaps": [0.0] * len(states)}

    monkeypatch.setattr(rp, "front_quality", fake_front_quality)
    monkeypatch.setattr(gc, "local_optima_rate", fake_local_optima_rate)
    res = reproduce(str(tmp_path), seeds=1, quick=True, jobs=1, scenario=sc)
    report = res["report"]
    assert given == {"separation": 8, "mmd": 5, "fisher": 8}
    assert "reference size median 372.5 points" in report
    assert "steps 0..7; MOO1, whose solves are slow, on the first 5 of them only, steps 0..4)" in (
        report
    )
    moo1 = [c for c in res["claims"] if c.startswith("- Local optima (MOO1)")][0]
    assert "on 0 of 5 step problems (steps 0..4), rate" in moo1
    moo2 = [c for c in res["claims"] if c.startswith("- Local optima (MOO2)")][0]
    assert "on 0 of 8 step problems, rate" in moo2
    # found by review: the report of another scenario named a CLI command that runs the
    # paper's only (the paper's own reports keep their one-line command)
    assert "Command: `uavobs reproduce --seeds 1 --quick` settings, run by the library " in report
    assert "scenario other than the paper's (which this command cannot give)  \n" in report


@pytest.mark.parametrize(
    "seeds,error", [(0, ValueError), (-2, ValueError), (1.5, TypeError), (True, TypeError)]
)
def test_reproduce_checks_seeds_before_any_work(tmp_path, seeds, error):
    # review (h_cli2): seeds=0 failed after the sweep as "x: need at least one value", 1.5
    # as "'float' object cannot be interpreted as an integer", and True ran a reproduction
    with pytest.raises(error, match=r"^seeds: must be an integer >= 1, got "):
        reproduce(str(tmp_path / "r"), seeds=seeds, quick=True, jobs=1)
    assert not (tmp_path / "r").exists()
