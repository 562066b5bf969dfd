"""Figures for sweeps, sensitivity analyses and flock studies.

Every function builds a :class:`matplotlib.figure.Figure` directly (no pyplot state, so it
works headless and in worker threads; PNG output uses the Agg renderer), returns it, and
saves it atomically when ``path`` is given (``.png``, ``.svg`` or ``.pdf``; see
:func:`save_figure`).

Units: pass ``units`` (``{name: unit the values are in}``, e.g. from the evaluator's
``units``/``metric_units``: SI, except metrics such as ``final_body_angle_deg`` that are
stored in degrees) to label axes; lengths are then shown in mm and angles in degrees
(override with ``display_units={name: unit}``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from inversim.interfaces.plots._files import save_figure
from inversim.units import UNITS

__all__ = [
    "save_figure",
    "plot_metric_vs_parameter",
    "plot_metric_panels",
    "plot_heatmap",
    "plot_tornado",
    "plot_morris",
    "plot_sobol",
    "plot_flock_histograms",
    "plot_flock_percentiles",
]

_PREFERRED = {"m": "mm", "rad": "deg", "rad/s": "deg/s", "kg*m^2": "g*cm^2"}
_BLUE, _ORANGE, _RED, _GREY = "#1f5f9f", "#d9822b", "#c0392b", "#7f7f7f"


def _finish(fig: Figure, path: str | os.PathLike | None) -> Figure:
    if path is not None:
        save_figure(fig, path)
    return fig


def _display(
    name: str, units: Mapping[str, str] | None, display_units: Mapping[str, str] | None
) -> tuple[float, str]:
    """(factor stored -> display, display unit) for ``name``, whose values are in
    ``units[name]`` (SI, or e.g. ``deg`` for a metric stored in degrees)."""
    stored = (units or {}).get(name)
    disp = (display_units or {}).get(name)
    if disp is None:
        if stored is None:
            return 1.0, ""
        disp = _PREFERRED.get(stored, stored)
    if disp not in UNITS:
        return 1.0, disp
    if stored is not None and stored in UNITS:
        if UNITS[stored][1] != UNITS[disp][1]:
            return 1.0, stored  # mismatched request: keep the stored unit rather than mislabel
        factor = UNITS[stored][0] / UNITS[disp][0]  # (a metric in deg stays in deg)
    else:
        factor = 1.0 / UNITS[disp][0]  # no stored unit known: SI
    return factor, ("" if disp == "1" else disp)


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def _new(figsize: tuple[float, float]) -> Figure:
    return Figure(figsize=figsize, layout="constrained")


def _style(ax) -> None:
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)


def _mark_failed(ax, x: np.ndarray, n_total: int) -> None:
    if x.size == 0:
        return
    ax.plot(
        x,
        np.full(x.size, 0.02),
        linestyle="none",
        marker="x",
        color=_RED,
        markersize=7,
        mew=1.6,
        transform=ax.get_xaxis_transform(),
        clip_on=False,
        label=f"failed run ({x.size} of {n_total})",
    )


def plot_metric_vs_parameter(
    table: pd.DataFrame,
    parameter: str,
    metric: str,
    *,
    group_by: str | None = None,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    ax=None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
    scatter: bool = False,
) -> Figure:
    """A metric against one parameter of a sweep, failed runs marked ✕ on the x axis.

    Parameters
    ----------
    table
        :attr:`SweepResult.table <inversim.analysis.sweep.SweepResult.table>`.
    parameter, metric
        Columns to plot.
    group_by
        Another parameter column: one line per value (e.g. the second axis of a grid).
    units, display_units
        See the module docstring.
    ax
        Draw into this axes instead of a new figure.
    title, path
        Title; file to save to.
    scatter
        Points only (a sample's inputs, see :func:`plot_metric_panels`); without it, points
        of distinct x along one line (a grid axis).
    """
    for c in (parameter, metric):
        if c not in table.columns:
            raise ValueError(f"no column {c!r}; columns: {', '.join(map(str, table.columns))}")
    fig = ax.figure if ax is not None else _new((6.4, 4.2))
    ax = ax if ax is not None else fig.add_subplot()
    fx, ux = _display(parameter, units, display_units)
    fy, uy = _display(metric, units, display_units)
    ok = table["ok"].to_numpy(dtype=bool) if "ok" in table.columns else np.ones(len(table), bool)
    x = table[parameter].to_numpy(dtype=float) * fx
    y = pd.to_numeric(table[metric], errors="coerce").to_numpy(dtype=float, na_value=np.nan) * fy
    groups = [(None, np.ones(len(table), bool))]
    if group_by is not None:
        if group_by not in table.columns:
            raise ValueError(f"no column {group_by!r} to group by")
        fg, ug = _display(group_by, units, display_units)
        groups = [
            (f"{group_by} = {g * fg:.4g} {ug}".strip(), (table[group_by] == g).to_numpy())
            for g in sorted(table[group_by].unique())
        ]
    for i, (label, sel) in enumerate(groups):
        s = sel & ok & np.isfinite(y)
        order = np.argsort(x[s], kind="stable")
        xs, ys = x[s][order], y[s][order]
        color = _BLUE
        if group_by is not None:
            color = matplotlib.colormaps["viridis"](i / max(1, len(groups) - 1) * 0.9)
        # a line only along a grid axis: a random or LHS sample's points (unique x, the
        # other inputs varying too) joined by a line would draw a zig-zag that is no trend
        if scatter or np.unique(xs).size < xs.size:
            ax.plot(xs, ys, "o", ms=3.5, alpha=0.6, color=color, label=label)
        else:
            ax.plot(xs, ys, "-o", ms=3.5, lw=1.5, color=color, label=label)
    _mark_failed(ax, x[~ok], len(table))
    ax.set_xlabel(_label(parameter, ux))
    ax.set_ylabel(_label(metric, uy))
    ax.set_title(title or f"{metric} vs {parameter}")
    _style(ax)
    if group_by is not None or (~ok).any():
        ax.legend(fontsize="small", frameon=False)
    return _finish(fig, path)


def plot_metric_panels(
    table: pd.DataFrame,
    parameters: Sequence[str],
    metric: str,
    *,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """One panel per parameter: a metric against each input of a sample (scatter).

    Parameters
    ----------
    table
        A sweep's result table.
    parameters
        Input columns, one panel each.
    metric
        The metric column.
    units, display_units
        See the module docstring.
    title, path
        Figure title; file to save to.
    """
    parameters = list(parameters)
    if not parameters:
        raise ValueError("parameters: at least one is required")
    ncols = min(3, len(parameters))
    nrows = math.ceil(len(parameters) / ncols)
    fig = _new((4.2 * ncols, 3.4 * nrows))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax, p in zip(axes, parameters, strict=False):
        plot_metric_vs_parameter(
            table, p, metric, units=units, display_units=display_units, ax=ax, title=p,
            scatter=True,
        )
    for ax in axes[len(parameters) :]:
        ax.set_visible(False)
    fig.suptitle(title or f"{metric} over the sample ({len(table)} runs)")
    return _finish(fig, path)


def plot_heatmap(
    dataset: Any,
    metric: str,
    x: str | None = None,
    y: str | None = None,
    *,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    cmap: str = "viridis",
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """A metric over two grid axes, from :meth:`SweepResult.to_xarray`.

    Failed runs (NaN) are shown as hatched grey cells.  Other dimensions, if any, must be
    selected beforehand (``dataset.isel(...)``).

    Parameters
    ----------
    dataset
        An ``xarray.Dataset`` with the grid axes as dimensions.
    metric
        Variable to plot.
    x, y
        Dimension names (default: the variable's two dimensions, x = the second).
    """
    if metric not in dataset:
        raise ValueError(
            f"no variable {metric!r}; variables: {', '.join(map(str, dataset.data_vars))}"
        )
    da = dataset[metric]
    dims = list(da.dims)
    if x is None or y is None:
        if len(dims) != 2:
            raise ValueError(
                f"{metric} has dimensions {dims}; give x= and y= or select down to two"
            )
        y = y or dims[0]
        x = x or next(d for d in dims if d != y)
    extra = [d for d in dims if d not in (x, y)]
    if extra:
        raise ValueError(f"{metric}: select the other dimensions {extra} first (dataset.isel)")
    units = dict(units or {})
    for name in (x, y, metric):
        u = dataset[name].attrs.get("units") if name in dataset.variables else None
        if u and name not in units:
            units[name] = u
    fx, ux = _display(x, units, display_units)
    fy, uy = _display(y, units, display_units)
    fz, uz = _display(metric, units, display_units)
    vals = da.transpose(y, x).to_numpy().astype(float) * fz
    xs = dataset[x].to_numpy().astype(float) * fx
    ys = dataset[y].to_numpy().astype(float) * fy
    fig = _new((6.6, 4.8))
    ax = fig.add_subplot()
    ax.set_facecolor("#d9d9d9")
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(vals), shading="nearest", cmap=cmap)
    bad = ~np.isfinite(vals)
    if bad.any():
        xx, yy = np.meshgrid(xs, ys)
        ax.plot(xx[bad], yy[bad], "x", color=_RED, ms=6, mew=1.4, linestyle="none")
        handles = [
            Patch(
                facecolor="#d9d9d9", edgecolor=_RED,
                label=f"no value ({int(bad.sum())}): the run failed, or the event never happened",
            )
        ]
        # below the map, not on it: a legend inside would hide cells
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14),
                  fontsize="small", frameon=False)
    if xs.size <= 12:
        ax.set_xticks(xs, [f"{v:.4g}" for v in xs])
    if ys.size <= 12:
        ax.set_yticks(ys, [f"{v:.4g}" for v in ys])
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label(_label(metric, uz))
    ax.set_xlabel(_label(x, ux))
    ax.set_ylabel(_label(y, uy))
    ax.set_title(title or f"{metric} over {x} and {y}")
    return _finish(fig, path)


def plot_tornado(
    local: pd.DataFrame,
    metric: str | None = None,
    *,
    max_bars: int = 20,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """Tornado chart of local sensitivities of one metric (output of ``local_sensitivity``).

    Bars are sorted by magnitude with the error estimate as whiskers; flagged
    (discontinuous) results are hatched and not derivatives; absolute derivatives (zero base
    value) are marked "(abs.)".

    Parameters
    ----------
    local
        Output of :func:`~inversim.analysis.sensitivity.local_sensitivity`.
    metric
        The metric (may be omitted when ``local`` holds one metric only).
    max_bars
        Largest number of bars (the largest magnitudes are kept).
    title, path
        Figure title; file to save to.
    """
    df = local[local["kind"] != "categorical"]
    if metric is None:
        metrics = df["metric"].unique()
        if len(metrics) != 1:
            raise ValueError(f"several metrics {list(metrics)}; choose one with metric=")
        metric = metrics[0]
    df = df[df["metric"] == metric]
    if df.empty:
        raise ValueError(f"no numeric local sensitivities for metric {metric!r}")
    df = df.assign(_mag=df["sensitivity"].abs().fillna(-1)).sort_values("_mag").tail(max_bars)
    fig = _new((6.8, 0.9 + 0.42 * len(df)))
    ax = fig.add_subplot()
    pos = np.arange(len(df))
    vals = df["sensitivity"].to_numpy(dtype=float)
    errs = df["sensitivity_error"].to_numpy(dtype=float)
    flagged = df["discontinuous"].to_numpy(dtype=bool)
    colors = [_BLUE if v >= 0 else _ORANGE for v in np.nan_to_num(vals)]
    bars = ax.barh(
        pos,
        np.nan_to_num(vals),
        color=colors,
        edgecolor="black",
        linewidth=0.5,
        xerr=np.where(np.isfinite(errs) & ~flagged, errs, 0),
        capsize=3,
    )
    for bar, f in zip(bars, flagged, strict=True):
        if f:
            bar.set_hatch("///")
            bar.set_alpha(0.55)
    labels = [
        f"{p}{' (abs.)' if k == 'absolute' else ''}{' (no value)' if not np.isfinite(v) else ''}"
        for p, k, v in zip(df["parameter"], df["kind"], vals, strict=True)
    ]
    ax.set_yticks(pos, labels)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_xlabel("normalised sensitivity  S = (∂y/∂p)·(p/y)")
    ax.set_title(title or f"Local sensitivity of {metric}")
    handles = [Patch(facecolor=_BLUE, label="S > 0"), Patch(facecolor=_ORANGE, label="S < 0")]
    if flagged.any():
        handles.append(
            Patch(
                facecolor="white",
                edgecolor="black",
                hatch="///",
                label="flagged: discontinuous (secant slope)",
            )
        )
    ax.legend(handles=handles, loc="best", fontsize="small", frameon=False)  # off the bars
    ax.grid(True, axis="x", alpha=0.3)
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)
    return _finish(fig, path)


def plot_morris(
    result: pd.DataFrame,
    metric: str | None = None,
    *,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """Morris μ*-σ plot with μ* confidence intervals (output of ``morris``).

    The dashed rays σ/μ* = 0.1, 0.5 and 1 separate nearly linear, monotonic, almost
    monotonic and non-linear/interacting effects (Garcia Sanchez et al. 2014).  SALib's
    elementary effects are changes of the metric per unit of the normalised range, so μ* and σ
    carry the metric's unit (``units``).

    Parameters
    ----------
    result
        Output of :func:`~inversim.analysis.sensitivity.morris`.
    metric
        The metric (may be omitted when ``result`` holds one metric only).
    units, display_units
        See the module docstring (the metric's unit labels the axes).
    title, path
        Figure title; file to save to.
    """
    df = _one_metric(result, metric)
    metric = df["metric"].iloc[0]
    f, unit = _display(metric, units, display_units)
    fig = _new((6.4, 5.0))
    ax = fig.add_subplot()
    mu, sd, conf = (df[c].to_numpy(dtype=float) * f for c in ("mu_star", "sigma", "mu_star_conf"))
    top = 1.1 * max(np.nanmax(mu + np.nan_to_num(conf)), np.nanmax(sd), 1e-12)
    for ratio, ls in ((0.1, ":"), (0.5, "--"), (1.0, "-.")):
        ax.plot([0, top], [0, ratio * top], color=_GREY, ls=ls, lw=0.9, label=f"σ/μ* = {ratio:g}")
    ax.errorbar(
        mu,
        sd,
        xerr=conf,
        fmt="o",
        color=_BLUE,
        ecolor=_BLUE,
        alpha=0.9,
        capsize=3,
        ms=6,
        label="parameters (μ* ± CI)",
    )
    for m_, s_, p in zip(mu, sd, df["parameter"], strict=True):
        right = m_ > 0.7 * top  # a name near the right edge goes to the point's left, unclipped
        ax.annotate(p, (m_, s_), textcoords="offset points", xytext=(-5 if right else 5, 4),
                    ha="right" if right else "left", fontsize="small")
    ax.set_xlim(0, top)
    ax.set_ylim(0, 1.1 * max(np.nanmax(sd), 1e-12) if np.nanmax(sd) > 0 else top)
    suffix = f" [{unit}]" if unit else ""
    ax.set_xlabel(f"μ*  (mean |elementary effect| of {metric}){suffix}")
    ax.set_ylabel(f"σ  (std. of elementary effects){suffix}")
    ax.set_title(title or f"Morris screening of {metric}")
    _style(ax)
    ax.legend(fontsize="small", frameon=False, loc="upper left")
    return _finish(fig, path)


def plot_sobol(
    result: pd.DataFrame,
    metric: str | None = None,
    *,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """First-order (S1) and total (ST) Sobol indices with confidence intervals.

    Parameters
    ----------
    result
        Output of :func:`~inversim.analysis.sensitivity.sobol`.
    metric
        The metric (may be omitted when ``result`` holds one metric only).
    title, path
        Figure title; file to save to.
    """
    df = _one_metric(result, metric)
    metric = df["metric"].iloc[0]
    k = len(df)
    fig = _new((max(4.8, 1.1 * k + 2.0), 4.2))
    ax = fig.add_subplot()
    pos = np.arange(k)
    w = 0.38
    ax.bar(
        pos - w / 2,
        df["S1"],
        w,
        yerr=df["S1_conf"],
        capsize=3,
        color=_BLUE,
        edgecolor="black",
        linewidth=0.5,
        label="first order S1",
    )
    ax.bar(
        pos + w / 2,
        df["ST"],
        w,
        yerr=df["ST_conf"],
        capsize=3,
        color=_ORANGE,
        edgecolor="black",
        linewidth=0.5,
        label="total ST",
    )
    ax.set_xticks(pos, df["parameter"], rotation=30 if k > 6 else 0)
    # the limits hold the confidence intervals too: whether they reach 0 (a parameter that
    # may not matter) or past 1 (too small a sample) is what a reader needs to see
    values = df[["S1", "ST"]].to_numpy(dtype=float)
    conf = np.nan_to_num(df[["S1_conf", "ST_conf"]].to_numpy(dtype=float))
    lo = min(0.0, float(np.nanmin(values - conf)) - 0.05)
    hi = max(1.0, float(np.nanmax(values + conf)) + 0.05)
    ax.set_ylim(lo, hi)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_ylabel("Sobol index")
    n_base = int(df["n_base"].iloc[0]) if "n_base" in df else None
    ax.set_title(title or f"Sobol indices of {metric}" + (f" (N = {n_base})" if n_base else ""))
    ax.grid(True, axis="y", alpha=0.3)
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)
    ax.legend(fontsize="small", frameon=False)
    return _finish(fig, path)


def _one_metric(result: pd.DataFrame, metric: str | None) -> pd.DataFrame:
    if metric is None:
        metrics = result["metric"].unique()
        if len(metrics) != 1:
            raise ValueError(f"several metrics {list(metrics)}; choose one with metric=")
        metric = metrics[0]
    df = result[result["metric"] == metric]
    if df.empty:
        raise ValueError(f"no results for metric {metric!r}")
    return df


def _flock_parts(flock: Any) -> tuple[pd.DataFrame, dict[str, float], dict[str, str]]:
    if isinstance(flock, pd.DataFrame):
        return flock, {}, {}
    return (
        flock.table,
        dict(getattr(flock, "thresholds", {}) or {}),
        dict(getattr(flock, "units", {}) or {}),
    )


def _flock_metrics(table: pd.DataFrame, metrics: Sequence[str] | None) -> list[str]:
    from inversim.analysis.population import BIRD_PARAMETERS

    skip = {"bird", "run_id", "ok", "error", "clean", "scale", "live_weight", *BIRD_PARAMETERS}
    if metrics is None:
        metrics = [
            c
            for c in table.columns
            if c not in skip
            and pd.api.types.is_numeric_dtype(table[c])
            and not pd.api.types.is_bool_dtype(table[c])
        ]
    metrics = list(metrics)
    for m in metrics:
        if m not in table.columns:
            raise ValueError(f"no column {m!r} in the flock table")
    if not metrics:
        raise ValueError("no numeric metrics to plot")
    return metrics


def plot_flock_histograms(
    flock: Any,
    metrics: Sequence[str] | None = None,
    thresholds: Mapping[str, float] | None = None,
    *,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    bins: int | str = "auto",
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """Histograms of flock metrics with threshold lines and the 5/50/95th percentiles.

    Parameters
    ----------
    flock
        A :class:`~inversim.analysis.population.FlockResult` (its thresholds and units are
        used) or a per-bird table.
    metrics
        Columns to plot (default: every numeric metric, without the body parameters).
    thresholds
        ``{metric: limit}`` (SI), drawn as red lines with the share of birds over them.
    """
    table, th, un = _flock_parts(flock)
    th.update(thresholds or {})
    un.update(units or {})
    metrics = _flock_metrics(table, metrics)
    ok = table["ok"].to_numpy(dtype=bool) if "ok" in table else np.ones(len(table), bool)
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = _new((4.4 * ncols, 3.3 * nrows))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax, m in zip(axes, metrics, strict=False):
        f, u = _display(m, un, display_units)
        v = pd.to_numeric(table[m], errors="coerce").to_numpy(dtype=float, na_value=np.nan)[ok]
        v = v[np.isfinite(v)] * f
        if v.size:
            ax.hist(v, bins=bins, color=_BLUE, alpha=0.8, edgecolor="white", linewidth=0.5)
            for q, ls, lab in ((5, ":", "p5 / p95"), (50, "--", "median"), (95, ":", None)):
                ax.axvline(np.percentile(v, q), color=_GREY, ls=ls, lw=1.0, label=lab)
        if m in th:
            lim = th[m] * f
            frac = float(np.mean(v > lim)) if v.size else float("nan")
            ax.axvline(
                lim,
                color=_RED,
                lw=2.0,
                label=f"limit {lim:.4g} {u}: {frac:.1%} over".replace("  ", " "),
            )
        ax.set_xlabel(_label(m, u))
        ax.set_ylabel("birds")
        ax.set_title(m)
        _style(ax)
        if ax.get_legend_handles_labels()[0]:  # no lines drawn: no legend
            ax.legend(fontsize="x-small", frameon=False)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    n_failed = int((~ok).sum())
    fig.suptitle(
        title
        or f"Flock of {len(table)} birds"
        + (f" ({n_failed} failed runs not shown)" if n_failed else "")
    )
    return _finish(fig, path)


def plot_flock_percentiles(
    flock: Any,
    metrics: Sequence[str] | None = None,
    thresholds: Mapping[str, float] | None = None,
    *,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """Empirical distribution (percentile) curves of flock metrics.

    Each panel shows the metric against the percentile of birds, with the 5/25/50/75/95th
    percentiles and the maximum marked and thresholds drawn as horizontal lines.

    Parameters
    ----------
    flock
        A :class:`~inversim.analysis.population.FlockResult` or a per-bird table.
    metrics
        Columns to plot (default: every numeric metric, without the body parameters).
    thresholds
        ``{metric: limit}`` (SI), drawn as red lines.
    units, display_units
        See the module docstring.
    title, path
        Figure title; file to save to.
    """
    table, th, un = _flock_parts(flock)
    th.update(thresholds or {})
    un.update(units or {})
    metrics = _flock_metrics(table, metrics)
    ok = table["ok"].to_numpy(dtype=bool) if "ok" in table else np.ones(len(table), bool)
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = _new((4.4 * ncols, 3.3 * nrows))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    qs = np.array([5, 25, 50, 75, 95])
    for ax, m in zip(axes, metrics, strict=False):
        f, u = _display(m, un, display_units)
        v = pd.to_numeric(table[m], errors="coerce").to_numpy(dtype=float, na_value=np.nan)[ok]
        v = np.sort(v[np.isfinite(v)] * f)
        if v.size:
            pct = 100.0 * (np.arange(1, v.size + 1) - 0.5) / v.size
            ax.plot(pct, v, color=_BLUE, lw=1.6)
            pv = np.percentile(v, qs)
            ax.plot(qs, pv, "o", color=_BLUE, ms=5)
            for q, val in zip(qs, pv, strict=True):
                # above the point up to the median, below it at p75 (the curve rises, so
                # they stay clear of it); p95 above and to its left, inside the axes and
                # apart from p75's
                ax.annotate(
                    f"p{q}: {val:.4g}",
                    (q, val),
                    textcoords="offset points",
                    xytext=(-4 if q == 95 else 4, -11 if q == 75 else 6),
                    ha="right" if q == 95 else "left",
                    fontsize="x-small",
                )
            ax.plot([100], [v[-1]], "^", color=_ORANGE, ms=6, label=f"max {v[-1]:.4g}")
        if m in th:
            ax.axhline(th[m] * f, color=_RED, lw=1.8, label=f"limit {th[m] * f:.4g} {u}".strip())
        ax.set_xlim(0, 100)
        ax.set_xlabel("percentile of birds [%]")
        ax.set_ylabel(_label(m, u))
        ax.set_title(m)
        _style(ax)
        if ax.get_legend_handles_labels()[0]:  # no lines drawn: no legend
            ax.legend(fontsize="x-small", frameon=False, loc="upper left")
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    n_failed = int((~ok).sum())
    fig.suptitle(
        title
        or f"Percentiles over {int(ok.sum())} birds"
        + (f" ({n_failed} failed runs excluded)" if n_failed else "")
    )
    return _finish(fig, path)
