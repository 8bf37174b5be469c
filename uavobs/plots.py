"""The paper's figures, drawn with matplotlib; functions return the Figure.

The backend is the caller's: a notebook shows the figures inline, the CLI selects Agg
before it draws (`uavobs.cli.main`), and `png_bytes` renders any figure to PNG and closes
it. The figures are pyplot's (``plt.subplots``), so pyplot holds each one until it is
closed: a loop that draws without `png_bytes` closes its own (``plt.close(fig)``), or it
keeps every figure (about 0.7 MB each for Fig. 11).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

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


def png_bytes(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (for a caller that writes its files as one set); closes it,
    also when drawing it fails (pyplot keeps every figure open until it is closed)."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()


def plot_observability_maps(maps: Sequence[ObservabilityMap], vmax: float = 5.0) -> Figure:
    """Fig. 9/10: J-hat heatmaps side by side, unobservable cells (J-hat >= 1) marked."""
    n = len(maps)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 4.2), squeeze=False, constrained_layout=True)
    im = None
    for ax, mp in zip(axes[0], maps, strict=True):
        ext = (mp.xs[0], mp.xs[-1], mp.ys[0], mp.ys[-1])
        im = ax.imshow(
            np.minimum(mp.J, vmax),
            origin="lower",
            extent=ext,
            cmap="viridis",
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
    assert im is not None  # plt.subplots refuses n = 0 maps, so the loop ran
    fig.colorbar(
        im,
        ax=axes[0].tolist(),
        shrink=0.85,
        label=r"$\hat J = (\kappa/\mathrm{MMD}_b)^2$ (white: $\hat J \geq 1$)",
    )
    return fig


def _save_safe_log(ax, y):
    if np.all(np.asarray(y) > 0):
        ax.set_yscale("log")


def plot_trajectory_and_turn_rate(run: Run) -> Figure:
    """Fig. 11: (a) UAV trajectory with the target and the estimate track, (b) turn rate."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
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
    b.plot(run.time[1:], np.degrees(run.controls[:, 1]), lw=1.0)
    b.axhline(np.degrees(run.scenario.turn_rate_bounds[1]), ls="--", color="grey", lw=0.8)
    b.axhline(np.degrees(run.scenario.turn_rate_bounds[0]), ls="--", color="grey", lw=0.8)
    b.set_xlabel("t [s]")
    b.set_ylabel("turn rate [deg/s]")
    b.set_title("(b) turn rate")
    return fig


def plot_estimation(run: Run, pcrlb: np.ndarray | None = None) -> Figure:
    """Fig. 12: (a) estimate track, (b) localization error, (c) bias error, (d) J-hat."""
    fig, ax = plt.subplots(2, 2, figsize=(11, 8), constrained_layout=True)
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
    ax[0, 1].set_ylabel("[m]")
    ax[0, 1].set_title("(b) localization error")
    ax[1, 0].plot(run.time, np.degrees(run.bias_error), lw=1.0)
    _save_safe_log(ax[1, 0], run.bias_error)
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].set_ylabel("[deg]")
    ax[1, 0].set_title("(c) bearing bias estimation error")
    ax[1, 1].plot(run.time[1:], run.j_hat, lw=1.0, label=r"$(\kappa/\mathrm{MMD}_b)^2$")
    ax[1, 1].axhline(1.0, color="tab:red", ls="--", lw=0.9, label="unobservability line")
    _save_safe_log(ax[1, 1], run.j_hat)
    ax[1, 1].set_xlabel("t [s]")
    ax[1, 1].set_ylabel(r"$\hat J$")
    ax[1, 1].set_title("(d) distributional observability")
    ax[1, 1].legend(fontsize=8)
    return fig


def _band(ax, t, Y, label, color=None):
    Y = np.asarray(Y)
    med = np.median(Y, axis=0)
    (line,) = ax.plot(t, med, lw=1.2, label=f"{label} (median)", color=color)
    if Y.shape[0] > 1:
        lo, hi = np.percentile(Y, [25, 75], axis=0)
        ax.fill_between(t, lo, hi, alpha=0.2, color=line.get_color())


def plot_comparison(
    groups: Mapping[str, Sequence[Run]], title: str = "", with_estimates: bool = True
) -> Figure:
    """Figs. 13/14: localization error, bias error and J-hat per group of runs.

    ``groups`` maps a label to a list of runs (Monte Carlo seeds); the median is drawn with
    the inter-quartile band.
    """
    ncols = 4 if with_estimates else 3
    fig, ax = plt.subplots(1, ncols, figsize=(4.4 * ncols, 4), constrained_layout=True)
    i = 0
    if with_estimates:
        for label, runs in groups.items():
            e = runs[0].estimates
            ax[0].plot(
                e[:, 0], e[:, 1], ".-", ms=1.5, lw=0.6, label=f"{label} (seed {runs[0].seed})"
            )
        ax[0].plot(*next(iter(groups.values()))[0].scenario.target, "*", color="tab:red", ms=12)
        ax[0].set_xlabel("x [m]")
        ax[0].set_ylabel("y [m]")
        ax[0].set_title("(a) target estimation trajectories")
        ax[0].legend(fontsize=7)
        i = 1
    for label, runs in groups.items():
        t = runs[0].time
        _band(ax[i], t, [r.localization_error for r in runs], label)
        _band(ax[i + 1], t, [np.degrees(r.bias_error) for r in runs], label)
        _band(ax[i + 2], t[1:], [r.j_hat for r in runs], label)
    ax[i + 2].axhline(1.0, color="tab:red", ls="--", lw=0.9)
    for a_, name in zip(
        ax[i:], ["localization error [m]", "bias error [deg]", r"$\hat J$"], strict=True
    ):
        a_.set_yscale("log")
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


def plot_itae_bars(
    table: Mapping[str, Mapping[str, Sequence[float]]],
    keys: Sequence[str] = ("itae_localization", "itae_bias_deg", "itae_observability"),
) -> Figure:
    """Fig. 15a: ITAE per algorithm (median with IQR error bars); ``table[label][key]`` lists."""
    labels = list(table)
    fig, ax = plt.subplots(1, len(keys), figsize=(4.4 * len(keys), 3.8), constrained_layout=True)
    for a_, key in zip(np.atleast_1d(ax), keys, strict=True):
        vals = [np.asarray(table[lab][key], dtype=float) / 1e3 for lab in labels]
        med = [np.median(v) for v in vals]
        lo = [m - np.percentile(v, 25) for m, v in zip(med, vals, strict=True)]
        hi = [np.percentile(v, 75) - m for m, v in zip(med, vals, strict=True)]
        a_.bar(labels, med, yerr=[lo, hi], capsize=3, color="tab:blue", alpha=0.8)
        a_.set_title(f"{key} / 1e3")
        a_.set_ylabel(f"ITAE / 1e3 [{_ITAE_UNITS.get(key, '-')}]")
        a_.tick_params(axis="x", rotation=30)
    return fig
