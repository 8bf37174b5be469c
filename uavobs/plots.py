"""The paper's figures, drawn with matplotlib; functions return the Figure.

The backend is the caller's: a notebook shows the figures inline, the CLI selects Agg
before it draws (`uavobs.cli.main`), and `png_bytes` renders any figure to PNG and closes
it. The figures are pyplot's (``plt.subplots``), so pyplot holds each one until it is
closed: a loop that draws without `png_bytes` closes its own (``plt.close(fig)``), or it
keeps every figure (about 0.7 MB each for Fig. 11).
"""

from __future__ import annotations

import contextvars
import functools
import io
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ParamSpec

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from uavobs._checks import check_real
from uavobs.observability import ObservabilityMap

if TYPE_CHECKING:
    from uavobs.simulation import Run

__all__ = [
    "png_bytes",
    "plot_observability_maps",
    "plot_trajectory_and_turn_rate",
    "plot_estimation",
    "plot_comparison",
    "plot_itae_bars",
]


_P = ParamSpec("_P")

# one style per group of runs: colour and line style both change, so groups stay apart in
# grayscale and past the 10 colours of the cycle (group i and group i + 10 differ in style)
_STYLES = ("-", "--", "-.", ":")


def _style(i: int) -> dict[str, str]:
    return {"color": f"C{i % 10}", "ls": _STYLES[(i + i // 10) % len(_STYLES)]}


# the figures made by the figure function running in this thread (or task): the ones
# `_closed_on_error` closes when it fails
_MADE: contextvars.ContextVar[list[Figure] | None] = contextvars.ContextVar(
    "uavobs_plots_made", default=None
)


def _subplots(*args: Any, **kwargs: Any) -> tuple[Figure, Any]:
    """``plt.subplots``, recording the figure for `_closed_on_error`."""
    fig, axes = plt.subplots(*args, **kwargs)
    made = _MADE.get()
    if made is not None:
        made.append(fig)
    return fig, axes


def _closed_on_error(fn: Callable[_P, Figure]) -> Callable[_P, Figure]:
    """A figure function that fails half-way closes its figure (pyplot would keep it open,
    and a notebook would show the half-drawn figure): the figures this call made
    (`_subplots`), not every figure new in pyplot meanwhile (another thread's)."""

    @functools.wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> Figure:
        made: list[Figure] = []
        token = _MADE.set(made)
        try:
            return fn(*args, **kwargs)
        except BaseException:
            for fig in made:
                plt.close(fig)
            raise
        finally:
            _MADE.reset(token)

    return wrapper


def _marker(y) -> dict[str, Any]:
    """Markers on a series' isolated finite points, those with no finite neighbour (a line
    alone draws nothing of them: a one-step run, or values separated by NaN); none else."""
    ok = np.isfinite(np.asarray(y, dtype=float).ravel())
    alone = ok.copy()
    alone[1:] &= ~ok[:-1]
    alone[:-1] &= ~ok[1:]
    idx = np.flatnonzero(alone)
    return {"marker": "o", "markevery": idx.tolist()} if idx.size else {}


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.8, text, transform=ax.transAxes, ha="center", va="center", fontsize=8, wrap=True)


def png_bytes(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (for a caller that writes its files as one set); closes it,
    also when drawing it fails (pyplot keeps every figure open until it is closed)."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()


def _cell_extent(v: np.ndarray) -> tuple[float, float]:
    """imshow's extent is the outer edges of the cells, not their centres: half a cell out
    (a single cell: half a metre)."""
    half = (v[1] - v[0]) / 2 if len(v) > 1 else 0.5
    return float(v[0] - half), float(v[-1] + half)


@_closed_on_error
def plot_observability_maps(maps: Sequence[ObservabilityMap], vmax: float = 5.0) -> Figure:
    """Fig. 9/10: J-hat heatmaps side by side, unobservable cells (J-hat >= 1) marked."""
    n = len(maps)
    if n == 0:
        raise ValueError("maps: need at least one ObservabilityMap")
    vmax = check_real("vmax", vmax, 0.0, low_open=True)
    # "compressed": the layout for fixed-aspect axes with a shared colorbar (constrained
    # layout left the titles and x labels of 2 or more maps outside the figure)
    fig, axes = _subplots(1, n, figsize=(4.6 * n, 4.2), squeeze=False, layout="compressed")
    im = None
    cmap = plt.get_cmap("viridis")
    if vmax >= 1.0:
        # the colorbar's arrow (above vmax >= 1: unobservable) as the cells show it, washed
        # out; below 1 it stays the top colour, which cells with vmax < J-hat < 1 show
        r, g, b, alpha = (0.15 * np.asarray(cmap(1.0)) + 0.85).tolist()
        cmap = cmap.with_extremes(over=(r, g, b, alpha))
    for ax, mp in zip(axes[0], maps, strict=True):
        ext = (*_cell_extent(mp.xs), *_cell_extent(mp.ys))
        im = ax.imshow(
            np.minimum(mp.J, vmax),
            origin="lower",
            extent=ext,
            cmap=cmap,
            vmin=0.0,
            vmax=vmax,
            aspect="equal",
        )
        mask = np.where(mp.unobservable, 1.0, np.nan)
        ax.imshow(
            mask,
            origin="lower",
            extent=ext,
            cmap=ListedColormap(["white"]),
            alpha=0.85,
            aspect="equal",
        )
        finite = mp.J[np.isfinite(mp.J)]
        if min(mp.J.shape) >= 2 and finite.size and finite.min() < 1.0 <= finite.max():
            ax.contour(mp.xs, mp.ys, mp.J, levels=[1.0], colors="red", linewidths=0.8)
        ax.plot(*mp.start, "o", color="tab:orange", label="start $p_0$")
        ax.plot(*mp.target, "*", color="tab:red", markersize=12, label="target")
        ax.set_title(
            f"process std {mp.process_std:g} m, bearing std "
            f"{np.degrees(mp.bearing_std):g}°\n"
            f"unobservable {mp.unobservable.mean() * 100:.1f} % of cells"
        )
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="lower right", fontsize=7)
    assert im is not None  # n >= 1 maps, so the loop ran
    cb = fig.colorbar(
        im,
        ax=axes[0].tolist(),
        shrink=0.85,
        extend="max",  # values above vmax are drawn at vmax
        label=r"$\hat J = (\kappa/\mathrm{MMD}_b)^2$ (white: $\hat J \geq 1$)",
    )
    if vmax > 1.0:
        # the colorbar as the cells show it: washed out at and above 1, like the cells
        # (above the colour strip, 1, which the colorbar redraws when the norm changes)
        cb.ax.axhspan(1.0, vmax, color="white", alpha=0.85, lw=0, zorder=1.5)
    return fig


def _save_safe_log(ax, *ys):
    """Log scale when every finite value is positive (and there is one); NaN and inf are
    not drawn either way, so they do not decide the scale."""
    v = np.concatenate([np.ravel(np.asarray(y, dtype=float)) for y in ys])
    v = v[np.isfinite(v)]
    if v.size and np.all(v > 0):
        ax.set_yscale("log")


@_closed_on_error
def plot_trajectory_and_turn_rate(run: Run) -> Figure:
    """Fig. 11: (a) UAV trajectory with the target and the estimate track, (b) turn rate."""
    fig, (a, b) = _subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    p, e = run.positions, run.estimates
    a.plot(p[:, 0], p[:, 1], "-", lw=1.2, label="UAV trajectory")
    a.plot(*p[0], "o", color="tab:blue", label="start")
    a.plot(e[:, 0], e[:, 1], "-", lw=0.9, color="tab:green", label="target estimate")
    a.plot(*run.scenario.target, "*", color="tab:red", ms=13, label="target")
    circ = np.linspace(0, 2 * np.pi, 200)
    t = np.asarray(run.scenario.target)
    a.plot(
        t[0] + run.scenario.r_safe * np.cos(circ),
        t[1] + run.scenario.r_safe * np.sin(circ),
        ":",
        color="grey",
        lw=0.8,
        label=r"$r_{safe}$",
    )
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title("(a) UAV flight trajectory")
    a.legend(fontsize=8)
    w = np.degrees(run.controls[:, 1])
    b.plot(run.time[1:], w, lw=1.0, label="turn rate", **_marker(w))
    b.axhline(
        np.degrees(run.scenario.turn_rate_bounds[1]), ls="--", color="grey", lw=0.8, label="bounds"
    )
    b.axhline(np.degrees(run.scenario.turn_rate_bounds[0]), ls="--", color="grey", lw=0.8)
    b.set_xlabel("t [s]")
    b.set_ylabel("turn rate [deg/s]")
    b.set_title("(b) turn rate")
    b.legend(fontsize=8)
    return fig


@_closed_on_error
def plot_estimation(run: Run, pcrlb: np.ndarray | None = None) -> Figure:
    """Fig. 12: (a) estimate track, (b) localization error, (c) bias error, (d) J-hat.

    ``pcrlb``, if given, is the bound on the localization RMSE at each state, shape
    (K + 1,) [m] (`uavobs.pcrlb.pcrlb_localization`), drawn over panel (b).
    """
    if pcrlb is not None:
        bound = np.asarray(pcrlb, dtype=float)
        if bound.shape != run.time.shape:
            raise ValueError(
                f"pcrlb: expected the localization bound at each of the run's "
                f"{run.time.size} states, shape {run.time.shape} [m] "
                f"(uavobs.pcrlb.pcrlb_localization(run)), got shape {bound.shape}"
            )
        pcrlb = bound
    fig, ax = _subplots(2, 2, figsize=(11, 8), constrained_layout=True)
    e = run.estimates
    ax[0, 0].plot(e[:, 0], e[:, 1], ".-", ms=2, lw=0.7, label="estimate")
    ax[0, 0].plot(*run.scenario.target, "*", color="tab:red", ms=13, label="target")
    ax[0, 0].set_xlabel("x [m]")
    ax[0, 0].set_ylabel("y [m]")
    ax[0, 0].set_title("(a) target position estimation trajectory")
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].plot(run.time, run.localization_error, lw=1.0, label="localization error")
    if pcrlb is not None:
        ax[0, 1].plot(run.time, pcrlb, "--", color="k", lw=0.9, label="PCRLB")
        ax[0, 1].legend(fontsize=8)
    _save_safe_log(ax[0, 1], run.localization_error)
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("localization error [m]")
    ax[0, 1].set_title("(b) localization error")
    ax[1, 0].plot(run.time, np.degrees(run.bias_error), lw=1.0)
    _save_safe_log(ax[1, 0], run.bias_error)
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].set_ylabel("bias error [deg]")
    ax[1, 0].set_title("(c) bearing bias estimation error")
    j = np.asarray(run.j_hat, dtype=float)
    ax[1, 1].plot(run.time[1:], j, lw=1.0, label=r"$(\kappa/\mathrm{MMD}_b)^2$", **_marker(j))
    ax[1, 1].axhline(1.0, color="tab:red", ls="--", lw=0.9, label="unobservability line")
    _save_safe_log(ax[1, 1], j)
    n_bad = int(np.sum(~np.isfinite(j)))
    if n_bad:  # a planner that does not compute J-hat reports NaN: say so, not a bare panel
        _note(ax[1, 1], f"$\\hat J$ not finite (not computed?) on {n_bad} of {j.size} steps")
        # the whole time axis, with matplotlib's own margin: a marker on the last step (a
        # value after a NaN) is drawn whole, not cut in half by the axis' edge
        t0, t1 = float(run.time[0]), float(run.time[-1])
        pad = plt.rcParams["axes.xmargin"] * (t1 - t0) if t1 > t0 else 0.5
        ax[1, 1].set_xlim(t0 - pad, t1 + pad)
    ax[1, 1].set_xlabel("t [s]")
    ax[1, 1].set_ylabel(r"$\hat J$")
    ax[1, 1].set_title("(d) distributional observability")
    ax[1, 1].legend(fontsize=8)
    return fig


def _band(ax, t, Y, label, style):
    """Median over runs and, with 2 or more runs, the inter-quartile band; each over the runs
    with a value (not NaN) at that time (a step no run has stays a gap; inf counts)."""
    Y = np.asarray(Y, dtype=float)
    with warnings.catch_warnings():
        # an all-NaN column is NaN (a gap); a quartile between inf and a number is NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(Y, axis=0)
        lo, hi = np.nanpercentile(Y, [25, 75], axis=0)
    n = Y.shape[0]
    name = f"{label} (median, IQR band, {n} runs)" if n > 1 else f"{label} (1 run)"
    ax.plot(t, med, lw=1.2, label=name, **style, **_marker(med))
    if n > 1:
        ax.fill_between(t, lo, hi, alpha=0.2, color=style["color"])


@_closed_on_error
def plot_comparison(
    groups: Mapping[str, Sequence[Run]], title: str = "", with_estimates: bool = True
) -> Figure:
    """Figs. 13/14: localization error, bias error and J-hat per group of runs.

    ``groups`` maps a label to a list of runs (Monte Carlo seeds) of one step count; the
    median is drawn with the inter-quartile band (over the runs with a value, not NaN).
    """
    if not groups:
        raise ValueError("groups: need at least one group of runs")
    for label, runs in groups.items():
        if len(runs) == 0:
            raise ValueError(f"groups[{label!r}]: no runs")
        if len({len(r.time) for r in runs}) > 1:
            raise ValueError(
                f"groups[{label!r}]: every run of a group must have the same number of steps, "
                f"got {sorted({r.n_steps for r in runs})}"
            )
        # the group is drawn over its first run's times: runs of another dt (the same step
        # count) had their medians taken across different times, on the wrong time axis
        if any(not np.array_equal(r.time, runs[0].time) for r in runs[1:]):
            raise ValueError(
                f"groups[{label!r}]: every run of a group must have the same times (dt), "
                f"got dt {sorted({r.scenario.dt for r in runs})} s"
            )
    ncols = 4 if with_estimates else 3
    fig, ax = _subplots(1, ncols, figsize=(4.4 * ncols, 4), constrained_layout=True)
    i = 0
    if with_estimates:
        for g, (label, runs) in enumerate(groups.items()):
            e = runs[0].estimates
            ax[0].plot(
                e[:, 0],
                e[:, 1],
                marker=".",
                ms=1.5,
                lw=0.6,
                label=f"{label} (seed {runs[0].seed})",
                **_style(g),
            )
        ax[0].plot(
            *next(iter(groups.values()))[0].scenario.target,
            "*",
            color="tab:red",
            ms=12,
            label="target",
        )
        ax[0].set_xlabel("x [m]")
        ax[0].set_ylabel("y [m]")
        ax[0].set_title("(a) target estimation trajectories")
        ax[0].legend(fontsize=7)
        i = 1
    no_j, some_j = [], []
    for g, (label, runs) in enumerate(groups.items()):
        t = runs[0].time
        _band(ax[i], t, [r.localization_error for r in runs], label, _style(g))
        _band(ax[i + 1], t, [np.degrees(r.bias_error) for r in runs], label, _style(g))
        _band(ax[i + 2], t[1:], [r.j_hat for r in runs], label, _style(g))
        gaps = sum(not np.isfinite(r.j_hat).all() for r in runs)
        if not any(np.isfinite(r.j_hat).any() for r in runs):
            no_j.append(label)
        elif gaps:  # the median there is of the other runs: said, not hidden
            some_j.append(f"{label} ({gaps} of {len(runs)} runs)")
    ax[i + 2].axhline(1.0, color="tab:red", ls="--", lw=0.9, label="unobservability line")
    said = [f"for: {', '.join(no_j)}"] if no_j else []
    said += [f"on some steps for: {', '.join(some_j)}"] if some_j else []
    if said:  # a planner that does not compute J-hat reports NaN: say so, not a bare legend
        _note(ax[i + 2], "$\\hat J$ not finite (not computed?) " + "; ".join(said))
    series = [
        [r.localization_error for rs in groups.values() for r in rs],
        [r.bias_error for rs in groups.values() for r in rs],
        [r.j_hat for rs in groups.values() for r in rs],
    ]
    for a_, name, ys in zip(
        ax[i:], ["localization error [m]", "bias error [deg]", r"$\hat J$"], series, strict=True
    ):
        _save_safe_log(a_, *ys)  # not log where a panel has nothing positive to draw
        a_.set_xlabel("t [s]")
        a_.set_ylabel(name)
        a_.set_title(name)
        a_.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


_ITAE_UNITS = {
    "itae_localization": "m s²",
    "itae_bias_deg": "deg s²",
    "itae_bias": "deg s²",  # `uavobs.reproduce`'s key: the bias ITAE in degrees
    "itae_bias_rad": "rad s²",
    "itae_observability": "s²",
}


@_closed_on_error
def plot_itae_bars(
    table: Mapping[str, Mapping[str, Sequence[float]]],
    keys: Sequence[str] = ("itae_localization", "itae_bias_deg", "itae_observability"),
) -> Figure:
    """Fig. 15a: ITAE per algorithm (median with IQR error bars); ``table[label][key]`` lists.

    The statistics are over the finite values (None, NaN and inf are left out: a run whose
    J-hat was not computed has no observability ITAE); a bar with none is marked "n/a".
    """
    labels = list(table)
    if not labels:
        raise ValueError("table: need at least one algorithm")
    if isinstance(keys, str):  # one key, not its characters (KeyError 'i' before)
        keys = (keys,)
    fig, ax = _subplots(1, len(keys), figsize=(4.4 * len(keys), 3.8), constrained_layout=True)
    for a_, key in zip(np.atleast_1d(ax), keys, strict=True):
        vals, counts = [], []
        for lab in labels:
            v = np.array([np.nan if x is None else x for x in table[lab][key]], dtype=float)
            vals.append(v[np.isfinite(v)] / 1e3)
            counts.append(v.size)
        q = np.array([np.percentile(v, [25, 50, 75]) if v.size else [0.0] * 3 for v in vals])
        err = [q[:, 1] - q[:, 0], q[:, 2] - q[:, 1]]
        a_.bar(labels, q[:, 1], yerr=err, capsize=3, color="tab:blue", alpha=0.8)
        for x, (v, n) in enumerate(zip(vals, counts, strict=True)):
            if not v.size or v.size < n:  # how many runs a bar stands for, not a silent drop
                note = "n/a" if not v.size else f"{v.size} of {n}"
                a_.text(x, q[x, 2], note, ha="center", va="bottom", fontsize=7)
        a_.set_title(f"{key} / 1e3")
        a_.set_ylabel(f"ITAE / 1e3 [{_ITAE_UNITS.get(key, '-')}]")
        a_.tick_params(axis="x", rotation=30)
    fig.suptitle("median over runs, error bars: inter-quartile range", fontsize=9)
    return fig
