"""Validation figures: measured against simulated motion.

Every function returns a :class:`matplotlib.figure.Figure` drawn on the Agg canvas (no
pyplot, no global backend switch, safe in scripts, tests and threads) and, with
``path=...``, saves it atomically (written to a temporary file in the same directory, then
renamed, so a reader never sees half a file).  Lengths are shown in mm, angles in degrees,
times in s; x-y plots have equal aspect.

Examples
--------
>>> import numpy as np
>>> from inversim.analysis.compare import align_time
>>> t = np.linspace(0, 4, 801)
>>> fig = plot_alignment(align_time(t, np.sin(3 * t), t[100:600], np.sin(3 * t[100:600] + .3)))
>>> fig.axes[0].get_xlabel()
'time offset added to the measured clock (s)'
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from inversim.analysis.compare import Alignment, Comparison, _Interp
from inversim.analysis.identify import Identification, prediction_horizon
from inversim.analysis.tracks import MarkerTracks
from inversim.interfaces.plots._files import save_figure

__all__ = [
    "save_figure",
    "plot_trajectories",
    "plot_orientation",
    "plot_errors",
    "plot_configurations",
    "plot_alignment",
    "plot_identification",
]

_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
           "#17becf", "#7f7f7f", "#bcbd22"]
_MM = 1e3


def _figure(figsize=(7.0, 5.0), nrows=1, ncols=1, **kw):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _finish(fig: Figure, path, dpi) -> Figure:
    if path is not None:
        save_figure(fig, path, dpi)
    return fig


def _sim_frame(sim) -> pd.DataFrame:
    if isinstance(sim, MarkerTracks):
        return sim.to_frame(wide=True)
    return sim


def _unpack(measured, simulated, mapping, offset):
    if isinstance(measured, Comparison):
        c = measured
        return c.measured, c.simulated, c.mapping, c.offset
    return measured, simulated, mapping, offset or 0.0


def _sim_at(sim: pd.DataFrame, point: str, tq) -> np.ndarray:
    cols = [f"{point}_x", f"{point}_y"]
    missing = [c for c in cols if c not in sim.columns]
    if missing:
        raise KeyError(f"simulation has no columns {missing}")
    return _Interp(sim["t"].to_numpy(float), sim[cols].to_numpy(float))(tq)


def _length_scale(unit: str) -> tuple[float, str]:
    return (_MM, "mm") if unit == "m" else (1.0, unit)


def plot_trajectories(
    measured: MarkerTracks | Comparison,
    simulated: pd.DataFrame | MarkerTracks | None = None,
    mapping: Mapping[str, str] | None = None,
    offset: float = 0.0,
    *,
    every: int | None = None,
    markers: Sequence[str] | None = None,
    title: str | None = None,
    ax=None,
    path: str | Path | None = None,
    dpi: int = 150,
) -> Figure:
    """Measured (solid) and simulated (dashed) paths in the x-y plane.

    Symbols every ``every`` measured frames, at the same instants on both curves (the
    simulation at ``t + offset``), so a timing error shows as symbols apart along the path.

    Parameters
    ----------
    measured : MarkerTracks or Comparison
        Measured tracks (m, or px without a simulation), or a Comparison (then the other
        arguments come from it).
    simulated : DataFrame or MarkerTracks, optional
        Simulation time series (``t, <p>_x, <p>_y``).
    mapping : mapping, optional
        Measured marker -> simulated point (default: markers with the same name).
    offset : float
        s added to the measured clock.
    every : int, optional
        Frames between symbols (default: about 50 symbols per curve).
    markers : sequence of str, optional
        Measured markers to draw (default: the mapped ones, or all).
    """
    meas, sim, mapping, offset = _unpack(measured, simulated, mapping, offset)
    sim = _sim_frame(sim) if sim is not None else None
    if mapping is None:
        mapping = ({m: m for m in meas.names if f"{m}_x" in sim.columns} if sim is not None
                   else {})
    names = list(markers) if markers is not None else (list(mapping) or meas.names)
    k, unit = _length_scale(meas.unit)
    if ax is None:
        fig, axes = _figure((7.0, 6.0))
        ax = axes[0, 0]
    else:
        fig = ax.figure
    step = max(int(every), 1) if every is not None else max(meas.n_frames // 50, 1)
    for i, m in enumerate(names):
        c = _COLORS[i % len(_COLORS)]
        xy = meas[m] * k
        ax.plot(xy[:, 0], xy[:, 1], "-", color=c, lw=1.2, label=f"measured {m}")
        ax.plot(xy[::step, 0], xy[::step, 1], "o", color=c, ms=3.5, mfc="white")
        if sim is not None and m in mapping:
            p = mapping[m]
            ts = sim["t"].to_numpy(float)
            lo, hi = meas.times[0] + offset, meas.times[-1] + offset
            sel = (ts >= lo) & (ts <= hi)
            sxy = sim.loc[sel, [f"{p}_x", f"{p}_y"]].to_numpy(float) * k
            ax.plot(sxy[:, 0], sxy[:, 1], "--", color=c, lw=1.2, label=f"simulated {p}")
            at = _sim_at(sim, p, meas.times[::step] + offset) * k
            ax.plot(at[:, 0], at[:, 1], "x", color=c, ms=4.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.grid(True, alpha=0.3)
    sub = f"symbols every {step} frames" + (f", offset {offset:+.4g} s" if offset else "")
    ax.set_title(title or f"Trajectories ({sub})", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    return _finish(fig, path, dpi)


def plot_orientation(
    comparison: Comparison,
    names: Sequence[str] | None = None,
    *,
    path: str | Path | None = None,
    dpi: int = 150,
) -> Figure:
    """Measured and simulated segment angles over time (deg), and their wrapped difference."""
    orient = comparison.table[comparison.table["kind"] == "orientation"]
    names = list(names) if names is not None else list(dict.fromkeys(orient["name"]))
    if not names:
        raise ValueError("the comparison has no orientations (compare(..., orientations=...))")
    fig, axes = _figure((8.0, 6.0), 2, 1, sharex=True)
    a0, a1 = axes[0, 0], axes[1, 0]
    for i, n in enumerate(names):
        sub = orient[orient["name"] == n]
        c = _COLORS[i % len(_COLORS)]
        a0.plot(sub["t"], np.degrees(sub["measured_angle"]), "-", color=c, lw=1.2,
                label=f"measured {n}")
        sim_deg = np.degrees(sub["simulated_angle"].to_numpy())
        meas_deg = np.degrees(sub["measured_angle"].to_numpy())
        # show the simulated angle on the measured branch so the curves overlay
        turns = np.round((meas_deg - sim_deg) / 360.0)
        a0.plot(sub["t"], sim_deg + 360.0 * turns, "--", color=c, lw=1.2,
                label=f"simulated {n}")
        a1.plot(sub["t"], np.degrees(sub["error"]), "-", color=c, lw=1.0, label=n)
    a0.set_ylabel("angle (deg)")
    a0.legend(fontsize=8)
    a0.grid(True, alpha=0.3)
    a1.axhline(0, color="k", lw=0.6)
    a1.set_ylabel("measured − simulated (deg)")
    a1.set_xlabel("measured time (s)")
    a1.grid(True, alpha=0.3)
    a0.set_title("Orientation", fontsize=10)
    return _finish(fig, path, dpi)


def plot_errors(
    comparison: Comparison,
    names: Sequence[str] | None = None,
    *,
    threshold: float | None = None,
    path: str | Path | None = None,
    dpi: int = 150,
) -> Figure:
    """Position error (mm) over time per marker.

    With ``threshold`` (m) a horizontal line and, per marker, the prediction horizon (the
    first time the error exceeds it) are drawn.
    """
    tab = comparison.table[comparison.table["kind"] == "position"]
    names = list(names) if names is not None else list(dict.fromkeys(tab["name"]))
    fig, axes = _figure((8.0, 4.5))
    ax = axes[0, 0]
    for i, n in enumerate(names):
        sub = tab[tab["name"] == n]
        c = _COLORS[i % len(_COLORS)]
        row = comparison.summary[comparison.summary["name"] == n].iloc[0]
        ax.plot(sub["t"], sub["error"] * _MM, "-", color=c, lw=1.1,
                label=f"{n} (RMSE {row['rmse'] * _MM:.3g} mm)")
        if threshold is not None:
            h = prediction_horizon(sub["t"].to_numpy(), sub["error"].to_numpy(), threshold)
            if math.isfinite(h):
                ax.axvline(sub["t"].iloc[0] + h, color=c, ls=":", lw=1.0)
    if threshold is not None:
        ax.axhline(threshold * _MM, color="k", ls="--", lw=0.8,
                   label=f"threshold {threshold * _MM:.3g} mm")
    ax.set_xlabel("measured time (s)")
    ax.set_ylabel("|measured − simulated| (mm)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Position error (time offset {comparison.offset:+.4g} s)", fontsize=10)
    return _finish(fig, path, dpi)


def plot_configurations(
    measured: MarkerTracks | Comparison,
    simulated: pd.DataFrame | MarkerTracks | None = None,
    segments: Sequence[Sequence[str]] | None = None,
    times: Sequence[float] | None = None,
    mapping: Mapping[str, str] | None = None,
    offset: float = 0.0,
    *,
    path: str | Path | None = None,
    dpi: int = 150,
) -> Figure:
    """Stick figures of measured (solid) and simulated (dashed) configurations at instants.

    Parameters
    ----------
    measured : MarkerTracks or Comparison
    simulated : DataFrame or MarkerTracks, optional
    segments : sequence of marker sequences
        Measured marker names joined in order, e.g. ``[["pivot", "joint", "tip"]]``;
        simulated points via ``mapping`` (unmapped markers are left out of the simulated
        chain).
    times : sequence of float, optional
        Measured-clock instants (default: five evenly spread); the nearest measured frame
        is drawn, and the simulation at that time ``+ offset``.
    mapping, offset
        As in :func:`plot_trajectories`.
    """
    meas, sim, mapping, offset = _unpack(measured, simulated, mapping, offset)
    sim = _sim_frame(sim) if sim is not None else None
    mapping = dict(mapping) if mapping is not None else {}
    if segments is None:
        segments = [list(mapping) or meas.names]
    if times is None:
        times = np.linspace(meas.times[0], meas.times[-1], 5)
    k, unit = _length_scale(meas.unit)
    fig, axes = _figure((7.0, 6.0))
    ax = axes[0, 0]
    cmap = colormaps["viridis"]
    for j, tj in enumerate(times):
        c = cmap(j / max(len(times) - 1, 1) * 0.9)
        i = int(np.argmin(np.abs(meas.times - tj)))
        for seg in segments:
            pts = np.array([meas[m][i] for m in seg]) * k
            ax.plot(pts[:, 0], pts[:, 1], "-o", color=c, lw=2.0, ms=4)
            if sim is None:
                continue
            # simulated: the same chain through the mapped markers (links between two
            # mapped neighbours only)
            sp = np.array([_sim_at(sim, mapping[m], [meas.times[i] + offset])[0]
                           if m in mapping else [np.nan, np.nan] for m in seg]) * k
            ax.plot(sp[:, 0], sp[:, 1], "--s", color=c, lw=1.4, ms=3.5, mfc="white")
        ax.annotate(f"{meas.times[i]:.3g} s", pts[-1], textcoords="offset points",
                    xytext=(4, 4), fontsize=7, color=c)
    handles = [Line2D([], [], color="0.3", ls="-", marker="o", label="measured")]
    if sim is not None:
        handles.append(Line2D([], [], color="0.3", ls="--", marker="s", mfc="white",
                              label="simulated"))
    ax.legend(handles=handles, fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.grid(True, alpha=0.3)
    ax.set_title("Configurations (colour: time)", fontsize=10)
    return _finish(fig, path, dpi)


def plot_alignment(
    alignment: Alignment, *, unit: str = "", path: str | Path | None = None, dpi: int = 150,
) -> Figure:
    """RMS difference against the time offset, with the chosen offset marked."""
    fig, axes = _figure((7.0, 4.0))
    ax = axes[0, 0]
    ax.plot(alignment.offsets, alignment.rms_curve, "-", color=_COLORS[0], lw=1.2)
    ax.axvline(alignment.offset, color=_COLORS[1], ls="--", lw=1.0,
               label=f"offset {alignment.offset:+.5g} s")
    ax.plot([alignment.offset], [alignment.rms], "o", color=_COLORS[1])
    ax.set_xlabel("time offset added to the measured clock (s)")
    ax.set_ylabel(f"RMS difference{f' ({unit})' if unit else ''}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Time alignment" + (" - optimum at the search edge!" if alignment.at_edge
                                     else ""), fontsize=10)
    return _finish(fig, path, dpi)


def plot_identification(
    ident: Identification,
    t=None,
    *,
    unit: str = "",
    path: str | Path | None = None,
    dpi: int = 150,
) -> Figure:
    """Residuals at the optimum: over time (or index) and as a histogram with a normal fit."""
    r = ident.residuals
    x = np.arange(r.size) if t is None else np.asarray(t, dtype=float).ravel()
    if x.size != r.size:
        raise ValueError(f"{x.size} times for {r.size} residuals")
    fig = Figure(figsize=(9.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(1, 4)
    a0 = fig.add_subplot(gs[0, :3])
    a1 = fig.add_subplot(gs[0, 3], sharey=a0)
    a0.plot(x, r, ".", ms=2.5, color=_COLORS[0])
    a0.axhline(0, color="k", lw=0.6)
    s = ident.residual_summary["s"]
    if math.isfinite(s):
        for sgn in (-2, 2):
            a0.axhline(sgn * s, color=_COLORS[1], ls=":", lw=0.8)
    a0.set_xlabel("time (s)" if t is not None else "residual index")
    a0.set_ylabel(f"residual{f' ({unit})' if unit else ''}")
    a0.grid(True, alpha=0.3)
    a0.set_title(f"Identification residuals: rms {ident.residual_summary['rms']:.3g}, lag-1 "
                 f"autocorrelation {ident.residual_summary['lag1_autocorrelation']:.2f}",
                 fontsize=10)
    a1.hist(r, bins=max(10, min(60, r.size // 20)), orientation="horizontal",
            color=_COLORS[0], alpha=0.6, density=True)
    if math.isfinite(s) and s > 0:
        yy = np.linspace(r.min(), r.max(), 200)
        a1.plot(np.exp(-0.5 * ((yy - r.mean()) / s) ** 2) / (s * math.sqrt(2 * math.pi)), yy,
                color=_COLORS[1], lw=1.2, label="normal, sd s")
        a1.legend(fontsize=7)
    a1.set_xlabel("density")
    a1.tick_params(labelleft=False)
    return _finish(fig, path, dpi)
