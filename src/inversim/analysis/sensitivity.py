"""Design sensitivity: local (finite differences) and global (Morris screening, Sobol indices).

Local sensitivity
-----------------
:func:`local_sensitivity` gives, for every metric ``y`` and parameter ``p``, the normalised
sensitivity ``S = ∂y/∂p · p/y`` ("a 1 % change of p changes y by S %") at a base design,
from central differences with step ``h = rel_step·|p|``.  Its accuracy is checked by step
halving: the central differences ``D(h)`` and ``D(h/2)`` are compared, their difference is
reported as the error estimate, and the Richardson extrapolation
``(4 D(h/2) - D(h)) / 3`` (error O(h⁴) for a smooth metric) is reported as the derivative.

A metric is **flagged** (``discontinuous=True`` with a ``reason``), not silently
differentiated, when

* a run inside the step fails;
* a categorical metric (a string or bool, e.g. the contact-region sequence or ``status``)
  changes inside the step -- the model switched regime, so the numeric metrics may jump;
* the one-sided differences disagree grossly and do not get closer when the step is halved
  (a jump or a kink at the base point);
* the central difference does not converge under step halving (a jump inside the step).

For flagged rows the reported value is the secant slope over ``[p-h, p+h]``, which describes
the change over the step but is not a derivative.  A normalised sensitivity above
``LARGE_ELASTICITY`` (10) in magnitude gets a note: most often the metric is near 0 at the
base (a deviation from a target), and its absolute derivative (``dydp``) reads better.  When
``p = 0`` (or ``y = 0``) a normalised sensitivity does not exist: the absolute derivative
``∂y/∂p`` (SI) is reported instead (``kind="absolute"``, with a note).

Global sensitivity
------------------
:func:`morris` (elementary effects, Morris 1991 with the μ* of Campolongo et al. 2007) and
:func:`sobol` (Saltelli sampling and the Sobol/Jansen estimators, Saltelli et al. 2010)
sample the parameter box with SALib, evaluate the sample through
:func:`~inversim.analysis.sweep.run_sweep` (so it runs in parallel, can be resumed from
``out_dir`` and records failed runs) and return tidy :class:`pandas.DataFrame` objects.
SALib cannot take NaN: the trajectories (Morris) or base-sample blocks (Sobol) that contain a
failed run are excluded and counted (``on_failure="drop"``, with a warning), or the analysis
stops (``on_failure="raise"``).  A metric that is undefined (NaN) in finished runs -- an event
time when the event does not happen, such as ``recontact_time`` -- is analysed on the
groups where it is defined; with too few of them it is skipped with a note
(``df.attrs["skipped"]``) when the metrics were not named, and an error says in how many runs
it is undefined when it was asked for.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from inversim.analysis.evaluator import (
    Evaluator,
    check_design,
    check_metrics,
    check_parameter,
    finite_number,
    numeric_default,
)
from inversim.analysis.sweep import ListSpec, SweepResult, run_sweep

__all__ = ["FailedRunsError", "default_bounds", "local_sensitivity", "morris", "sobol"]

# |S| above which a note says the metric is near 0 at the base (see the module docstring)
LARGE_ELASTICITY = 10.0


class FailedRunsError(RuntimeError):
    """Runs of a global sensitivity sample failed and ``on_failure="raise"`` was asked for."""


def _parameters(evaluator: Evaluator, parameters: Sequence[str]) -> list[str]:
    if isinstance(parameters, str):
        parameters = [parameters]
    params = list(parameters)
    if not params:
        raise ValueError("parameters: at least one parameter is required")
    out: list[str] = []
    for given in params:
        p = check_parameter(evaluator, given)
        if p in out:
            raise ValueError(f"{p}: given more than once")
        numeric_default(evaluator, p, "a sensitivity parameter")
        out.append(p)
    return out


def _select_metrics(
    result: SweepResult, metrics: Sequence[str] | None, numeric_only: bool = True
) -> list[str]:
    numeric = result.numeric_metrics()
    if metrics is None:
        return numeric
    if isinstance(metrics, str):
        metrics = [metrics]
    out = []
    for m in metrics:
        if m not in result.metrics:
            raise ValueError(
                f"unknown metric {m!r}; metrics of this model: {', '.join(result.metrics)}"
            )
        if numeric_only and m not in numeric:
            raise ValueError(f"metric {m!r} is not numeric; numeric metrics: {', '.join(numeric)}")
        out.append(m)
    return out


def _steps(
    params: Sequence[str],
    p0: Mapping[str, float],
    rel_step: float | Mapping[str, float],
    abs_step: float | Mapping[str, float] | None,
) -> tuple[dict[str, float], dict[str, str]]:
    steps, notes = {}, {}
    for p in params:
        r = rel_step.get(p, 1e-2) if isinstance(rel_step, Mapping) else rel_step
        r = finite_number(r, f"rel_step of {p}")
        if not 0 < r < 1:
            raise ValueError(f"rel_step of {p} must be in (0, 1), got {r}")
        a = abs_step.get(p) if isinstance(abs_step, Mapping) else abs_step
        if p0[p] != 0:
            steps[p] = r * abs(p0[p])
        else:
            if a is None:
                h = r
                notes[p] = (
                    f"base value of {p} is 0: absolute derivative dy/dp reported; step "
                    f"h = {h:g} (rel_step x 1 SI unit; pass abs_step to choose it)"
                )
            else:
                h = finite_number(a, f"abs_step of {p}")
                if not h > 0:
                    raise ValueError(f"abs_step of {p} must be > 0, got {h}")
                notes[p] = (
                    f"base value of {p} is 0: absolute derivative dy/dp reported; step h = {h:g}"
                )
            steps[p] = h
    return steps, notes


def local_sensitivity(
    evaluator: Evaluator,
    parameters: Sequence[str],
    base: Mapping[str, float] | None = None,
    rel_step: float | Mapping[str, float] = 1e-2,
    metrics: Sequence[str] | None = None,
    *,
    abs_step: float | Mapping[str, float] | None = None,
    watch: Sequence[str] | None = None,
    conv_tol: float = 0.1,
    workers: int | None = 1,
    scheduler: Any = None,
    out_dir: str | os.PathLike | None = None,
    progress: bool | str = False,
) -> pd.DataFrame:
    """Normalised local sensitivities ``S = ∂y/∂p · p/y`` by central differences.

    Parameters
    ----------
    evaluator
        The model.
    parameters
        Names of the parameters to perturb.
    base
        SI overrides defining the base design (other parameters at their defaults).
    rel_step
        Relative step ``h/|p|`` (default 1 %), or a mapping per parameter.
    metrics
        Metrics to analyse (default: every numeric metric of the base run).  A categorical
        metric named here gets a row telling whether it changes inside the step.
    abs_step
        Absolute SI step for parameters whose base value is 0 (default ``rel_step`` x 1 SI
        unit), a number or a mapping.
    watch
        Categorical (str/bool) metrics whose change inside a step flags the numeric metrics
        of that parameter (default: all of them, e.g. ``status``, region sequences).
    conv_tol
        Relative change of the central difference under step halving above which the
        estimate is flagged as not converging (default 0.1).
    workers, scheduler, out_dir, progress
        Passed to :func:`~inversim.analysis.sweep.run_sweep` (default: in-process, since
        ``1 + 4·len(parameters)`` runs are usually too few to be worth a pool).

    Returns
    -------
    pandas.DataFrame
        One row per (metric, parameter) with columns ``metric, parameter, base_value, step,
        y0, sensitivity, sensitivity_error, kind`` (``"normalized"``, ``"absolute"`` or
        ``"categorical"``), ``S, S_error`` (normalised; NaN when ``kind != "normalized"``),
        ``dydp`` (Richardson-extrapolated derivative), ``dydp_h, dydp_h2`` (central
        differences with steps h and h/2), ``dydp_error`` (``|D(h) - D(h/2)|``, a
        conservative error estimate), ``forward, backward`` (one-sided differences with step
        h), ``discontinuous`` (flag), ``reason`` and ``note``.

    Raises
    ------
    ValueError
        Unknown parameter or metric, a non-numeric parameter, bad step, or a base design
        that fails the evaluator's ``check`` (before any run).
    RuntimeError
        If the base run itself fails.

    Examples
    --------
    >>> from inversim.analysis.evaluator import FunctionEvaluator
    >>> ev = FunctionEvaluator(lambda p: {"y": 3.0 * p**2}, {"p": 2.0})
    >>> df = local_sensitivity(ev, ["p"])
    >>> round(float(df.loc[0, "S"]), 9)
    2.0
    """
    params = _parameters(evaluator, parameters)
    base = {
        check_parameter(evaluator, k): finite_number(v, f"{k} (base)")
        for k, v in dict(base or {}).items()
    }
    conv_tol = finite_number(conv_tol, "conv_tol")
    check_metrics(evaluator, metrics, numeric=False)
    check_metrics(evaluator, watch, numeric=False)
    p0 = {p: base[p] if p in base else float(evaluator.default(p)) for p in params}
    steps, zero_notes = _steps(params, p0, rel_step, abs_step)
    try:
        check_design(evaluator, base)
    except ValueError as exc:
        raise ValueError(f"the base design cannot be run, so nothing was run: {exc}") from None

    rows: list[dict[str, float]] = [{}]
    for p in params:
        h = steps[p]
        rows += [{p: p0[p] + h}, {p: p0[p] - h}, {p: p0[p] + h / 2}, {p: p0[p] - h / 2}]
    res = run_sweep(
        evaluator,
        ListSpec(rows),
        out_dir=out_dir,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        base=base,
    )
    t = res.table
    if not bool(t.loc[0, "ok"]):
        raise RuntimeError(f"the base run failed: {t.loc[0, 'error']}")
    numeric = res.numeric_metrics()
    categorical = [m for m in res.metrics if m not in numeric]
    selected = _select_metrics(res, metrics, numeric_only=False)
    if watch is None:
        watched = categorical
    else:
        watched = [watch] if isinstance(watch, str) else list(watch)
        for w in watched:
            if w not in res.metrics:
                raise ValueError(f"watch: unknown metric {w!r}; metrics: {', '.join(res.metrics)}")

    out = []
    for i, p in enumerate(params):
        idx = [0, 1 + 4 * i, 2 + 4 * i, 3 + 4 * i, 4 + 4 * i]  # base, +h, -h, +h/2, -h/2
        sub = t.iloc[idx]
        h = steps[p]
        failed = [
            f"run failed at {p} = {sub.iloc[j][p]:.6g}: {sub.iloc[j]['error']}"
            for j in range(5)
            if not bool(sub.iloc[j]["ok"])
        ]
        changes = []
        for c in watched:
            vals = [sub.iloc[j][c] for j in range(5) if bool(sub.iloc[j]["ok"])]
            distinct = list(dict.fromkeys(_hashable(v) for v in vals))
            if len(distinct) > 1:
                others = [v for v in distinct if v != distinct[0]]
                changes.append(
                    f"{c} changes inside the step ({distinct[0]!r} at the base, "
                    f"{', '.join(repr(v) for v in others)} within ±h)"
                )
        for m in selected:
            if m in numeric:
                out.append(
                    _numeric_row(
                        m,
                        p,
                        p0[p],
                        h,
                        sub[m].to_numpy(dtype=float, na_value=np.nan),
                        failed,
                        changes,
                        zero_notes.get(p),
                        conv_tol,
                    )
                )
            else:
                vals = [sub.iloc[j][m] for j in range(5)]
                distinct = list(dict.fromkeys(_hashable(v) for v in vals))
                changed = len(distinct) > 1
                out.append(
                    _empty_row(m, p, p0[p], h, distinct[0], kind="categorical")
                    | {
                        "discontinuous": bool(changed or failed),
                        "reason": "; ".join(failed)
                        or (
                            f"{m} takes {', '.join(map(repr, distinct))} within ±h"
                            if changed
                            else ""
                        ),
                        "note": "categorical metric: not differentiable",
                    }
                )
    order = {m: i for i, m in enumerate(selected)}
    out.sort(key=lambda r: order[r["metric"]])  # stable: parameters keep their order
    df = pd.DataFrame(out, columns=_LOCAL_COLUMNS)
    df.attrs.update(
        method="local", rel_step=rel_step if not isinstance(rel_step, Mapping) else dict(rel_step)
    )
    return df


_LOCAL_COLUMNS = [
    "metric",
    "parameter",
    "base_value",
    "step",
    "y0",
    "sensitivity",
    "sensitivity_error",
    "kind",
    "S",
    "S_error",
    "dydp",
    "dydp_h",
    "dydp_h2",
    "dydp_error",
    "forward",
    "backward",
    "discontinuous",
    "reason",
    "note",
]


def _hashable(v: Any) -> Any:
    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
        return None
    if isinstance(v, np.generic):
        return v.item()
    return v


def _empty_row(m: str, p: str, p0: float, h: float, y0: Any, kind: str) -> dict[str, Any]:
    nan = float("nan")
    return {
        "metric": m,
        "parameter": p,
        "base_value": p0,
        "step": h,
        "y0": y0,
        "sensitivity": nan,
        "sensitivity_error": nan,
        "kind": kind,
        "S": nan,
        "S_error": nan,
        "dydp": nan,
        "dydp_h": nan,
        "dydp_h2": nan,
        "dydp_error": nan,
        "forward": nan,
        "backward": nan,
        "discontinuous": False,
        "reason": "",
        "note": "",
    }


def _numeric_row(
    m: str,
    p: str,
    p0: float,
    h: float,
    y: np.ndarray,
    failed: list[str],
    changes: list[str],
    zero_note: str | None,
    conv_tol: float,
) -> dict[str, Any]:
    y0, yp, ym, yp2, ym2 = (float(v) for v in y)
    row = _empty_row(m, p, p0, h, y0, kind="normalized")
    notes = [zero_note] if zero_note else []
    reasons = list(failed) + list(changes)
    if failed or not np.all(np.isfinite(y)):
        if not failed:
            reasons.append(f"{m} is not finite inside the step")
        row.update(
            discontinuous=True,
            reason="; ".join(reasons),
            note="; ".join(notes),
            kind="absolute" if (p0 == 0 or y0 == 0) else "normalized",
        )
        return row
    d1 = (yp - ym) / (2 * h)
    d2 = (yp2 - ym2) / h
    dext = (4 * d2 - d1) / 3
    err = abs(d2 - d1)
    f1, b1 = (yp - y0) / h, (y0 - ym) / h
    f2, b2 = (yp2 - y0) / (h / 2), (y0 - ym2) / (h / 2)
    # scale of a derivative of this metric: used as a floor against round-off / solver noise
    noise = 1e-3 * max(abs(v) for v in (y0, yp, ym, yp2, ym2)) / max(abs(p0), h)
    gap1, gap2 = abs(f1 - b1), abs(f2 - b2)
    if gap1 > 0.5 * max(abs(f1), abs(b1)) + noise and gap2 > 0.75 * gap1:
        reasons.append(
            f"one-sided differences disagree (forward {f1:.4g}, backward {b1:.4g}) and do not "
            f"approach each other when the step is halved: a jump or kink at the base value"
        )
    if abs(d1 - d2) > conv_tol * max(abs(d1), abs(d2)) + noise:
        reasons.append(
            f"the central difference does not converge under step halving "
            f"(D(h) = {d1:.4g}, D(h/2) = {d2:.4g}): a jump inside the step"
        )
    changes_rel = max(abs(v - y0) for v in (yp, ym, yp2, ym2)) / max(abs(y0), 1e-300)
    if reasons[len(failed) + len(changes) :] and changes_rel < 1e-4:
        reasons.append(
            f"the changes of {m} inside the step are tiny ({changes_rel:.1e} of its value): "
            f"numerical noise? try a larger rel_step"
        )
    flagged = bool(reasons)
    value = d1 if flagged else dext
    normalized = p0 != 0 and y0 != 0
    if y0 == 0 and p0 != 0:
        notes.append(f"{m} is 0 at the base: absolute derivative dy/dp reported")
    if flagged:
        notes.append("flagged: the value is the secant slope over [p-h, p+h], not a derivative")
    if normalized and abs(value * p0 / y0) > LARGE_ELASTICITY:
        # e.g. a deviation from a target (final_orientation_error_deg at -1.9 deg): the
        # elasticity is large because y0 is small, not because the metric is sensitive
        notes.append(
            f"|S| = {abs(value * p0 / y0):.3g} > {LARGE_ELASTICITY:g} because {m} is near 0 at "
            f"the base ({y0:.4g}): its absolute derivative dy/dp = {value:.4g} may read better")
    row.update(
        dydp=dext,
        dydp_h=d1,
        dydp_h2=d2,
        dydp_error=err,
        forward=f1,
        backward=b1,
        discontinuous=flagged,
        reason="; ".join(reasons),
        note="; ".join(notes),
    )
    if normalized:
        factor = p0 / y0
        row.update(
            kind="normalized",
            S=value * factor,
            S_error=err * abs(factor),
            sensitivity=value * factor,
            sensitivity_error=err * abs(factor),
        )
    else:
        row.update(kind="absolute", sensitivity=value, sensitivity_error=err)
    return row


# ---------------------------------------------------------------------------------------------
# global


def _problem(evaluator: Evaluator, bounds: Mapping[str, tuple[float, float]]) -> dict[str, Any]:
    if not bounds:
        raise ValueError("bounds: at least one parameter range is required")
    names, bb = [], []
    for given, lohi in bounds.items():
        name = check_parameter(evaluator, given)
        if name in names:
            raise ValueError(f"{name}: given more than once")
        numeric_default(evaluator, name, "a sensitivity parameter")
        try:
            lo, hi = lohi
        except (TypeError, ValueError):
            raise ValueError(f"{name}: bounds must be a (lo, hi) pair, got {lohi!r}") from None
        lo, hi = finite_number(lo, f"{name} lower bound"), finite_number(hi, f"{name} upper bound")
        if not lo < hi:
            raise ValueError(f"{name}: empty range, lower bound {lo} must be < upper bound {hi}")
        names.append(name)
        bb.append([lo, hi])
    return {"num_vars": len(names), "names": names, "bounds": bb}


def _positive_int(x: Any, what: str, minimum: int = 1) -> int:
    if isinstance(x, bool) or not isinstance(x, int | np.integer) or x < minimum:
        raise ValueError(f"{what} must be an integer >= {minimum}, got {x!r}")
    return int(x)


def _bootstrap_seed(seed: int) -> int:
    """The seed handed to SALib's Sobol bootstrap, derived from ``seed`` and never 0: SALib
    seeds its resampling only ``if seed:``, so a seed of 0 left the confidence intervals
    unseeded (they changed from run to run; a test's 0.1 bound once failed at 0.1001)."""
    return int(np.random.default_rng(seed).integers(1, 2**31))


def _seed(seed: int | None) -> int:
    if seed is None:
        return int(np.random.SeedSequence().entropy % (2**32))
    return _positive_int(seed, "seed", 0)


def _run_global(
    evaluator: Evaluator,
    X: np.ndarray,
    names: list[str],
    base: Mapping[str, float] | None,
    workers: int | None,
    scheduler: Any,
    out_dir: str | os.PathLike | None,
    progress: bool | str,
) -> SweepResult:
    rows = [dict(zip(names, map(float, x), strict=True)) for x in X]
    return run_sweep(
        evaluator,
        ListSpec(rows),
        out_dir=out_dir,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        base=base,
    )


def _groups_ok(y: np.ndarray, size: int) -> np.ndarray:
    """The groups of ``size`` runs (trajectories, base-sample blocks) without a NaN/inf."""
    return ~(~np.isfinite(y)).reshape(-1, size).any(axis=1)


def _failure_info(res: SweepResult) -> tuple[int, str]:
    failed = res.failed
    first = str(failed["error"].iloc[0]) if len(failed) else ""
    return res.n_failed, first


def _check_failures(res: SweepResult, method: str, on_failure: str) -> None:
    """Failed runs (exceptions, failed simulations) against ``on_failure``, before any metric."""
    n_failed, first = _failure_info(res)
    if n_failed == res.n_runs:
        raise FailedRunsError(f"{method}: all {n_failed} runs failed; first error: {first}")
    if n_failed and on_failure == "raise":
        raise FailedRunsError(
            f"{method}: {n_failed} of {res.n_runs} runs failed (first error: {first}); SALib "
            f"cannot use them - pass on_failure='drop' to exclude the affected groups of runs"
        )


def _why_excluded(res: SweepResult, m: str, y: np.ndarray, evaluator: Any) -> str:
    """Why runs of metric ``m`` are unusable: failed runs, and finished runs where ``m`` is
    undefined (with the evaluator's explanation of when it is)."""
    ok = res.table["ok"].to_numpy(dtype=bool)
    n_undef = int((~np.isfinite(y[ok])).sum())
    parts = []
    if n_undef:
        kind = "NaN" if np.isnan(y[ok]).sum() == n_undef else "not finite"
        text = f"{m} is undefined ({kind}) in {n_undef} of {int(ok.sum())} finished runs"
        why = (getattr(evaluator, "metric_undefined", None) or {}).get(m)
        parts.append(f"{text} ({m} is undefined when {why})" if why else text)
    n_failed, first = _failure_info(res)
    if n_failed:
        parts.append(f"{n_failed} of {res.n_runs} runs failed (first error: {first})")
    return "; ".join(parts)


def _unusable(skipped: dict[str, str], method: str, m: str, reason: str, explicit: bool) -> None:
    """A metric with too few complete groups: an error if it was asked for, else a note."""
    if explicit:
        raise ValueError(f"{method}: metric {m!r} cannot be analysed: {reason}")
    skipped[m] = reason


def _nothing_analysed(method: str, skipped: Mapping[str, str]) -> ValueError:
    shown = "; ".join(f"{m}: {r}" for m, r in list(skipped.items())[:3])
    more = f" (and {len(skipped) - 3} more metrics)" if len(skipped) > 3 else ""
    return ValueError(f"{method}: no metric can be analysed: {shown}{more}")


def morris(
    evaluator: Evaluator,
    bounds: Mapping[str, tuple[float, float]],
    trajectories: int = 10,
    levels: int = 4,
    seed: int | None = None,
    metrics: Sequence[str] | None = None,
    *,
    base: Mapping[str, float] | None = None,
    on_failure: str = "drop",
    num_resamples: int = 1000,
    conf_level: float = 0.95,
    workers: int | None = None,
    scheduler: Any = None,
    out_dir: str | os.PathLike | None = None,
    progress: bool | str = True,
) -> pd.DataFrame:
    """Morris elementary-effects screening (SALib), evaluated through ``run_sweep``.

    Parameters
    ----------
    evaluator
        The model.
    bounds
        ``{name: (lo, hi)}`` in SI; the inputs are uniform on these ranges.
    trajectories
        Number of trajectories ``r`` (>= 2); the sample has ``r·(k+1)`` runs.
    levels
        Number of grid levels ``p`` (even, >= 2).
    seed
        Seed of the sample and of the bootstrap (drawn and recorded if ``None``).
    metrics
        Numeric metrics to analyse (default all).
    base
        SI overrides of the other parameters.
    on_failure
        ``"drop"`` (exclude the trajectories with a failed run, warn, count them) or
        ``"raise"`` (:class:`FailedRunsError`).  Trajectories where a metric is undefined
        (NaN) in a finished run are excluded for that metric either way.
    num_resamples, conf_level
        Bootstrap of the confidence interval of μ*.
    workers, scheduler, out_dir, progress
        Passed to :func:`~inversim.analysis.sweep.run_sweep`.

    Returns
    -------
    pandas.DataFrame
        Columns ``metric, parameter, mu, mu_star, mu_star_conf, sigma, rank`` (1 = largest
        μ* for that metric), ``n_trajectories`` (used) and ``n_excluded``.  ``attrs`` holds
        ``method, n_runs, n_failed, seed, levels, trajectories, bounds`` and ``skipped``
        (``{metric: reason}``: default metrics with fewer than 2 usable trajectories).

    Raises
    ------
    ValueError
        Bad bounds, names, metrics or counts (before any run); a requested metric with
        fewer than 2 usable trajectories, or no metric at all that can be analysed.
    FailedRunsError
        Failed runs with ``on_failure="raise"``, or every run failed.
    """
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    problem = _problem(evaluator, bounds)
    trajectories = _positive_int(trajectories, "trajectories", 2)
    levels = _positive_int(levels, "levels", 2)
    if levels % 2:
        raise ValueError(f"levels must be even (Morris design), got {levels}")
    if on_failure not in ("drop", "raise"):
        raise ValueError(f"on_failure must be 'drop' or 'raise', got {on_failure!r}")
    seed = _seed(seed)
    check_metrics(evaluator, metrics)
    X = morris_sample.sample(problem, trajectories, num_levels=levels, seed=seed)
    names = problem["names"]
    res = _run_global(evaluator, X, names, base, workers, scheduler, out_dir, progress)
    _check_failures(res, "morris", on_failure)
    selected = _select_metrics(res, metrics)
    n_failed = res.n_failed
    k = len(names)
    out = []
    skipped: dict[str, str] = {}
    for m in selected:
        y = res.table[m].to_numpy(dtype=float, na_value=np.nan)
        keep = _groups_ok(y, k + 1)
        n_used = int(keep.sum())
        if n_used < 2:
            reason = (
                f"{_why_excluded(res, m, y, evaluator)}; only {n_used} of {trajectories} "
                f"trajectories are complete, at least 2 are needed"
            )
            _unusable(skipped, "morris", m, reason, metrics is not None)
            continue
        if n_used < trajectories:
            warnings.warn(
                f"morris: {trajectories - n_used} of {trajectories} trajectories excluded for "
                f"metric {m!r}: {_why_excluded(res, m, y, evaluator)}; the indices describe "
                f"the region where the metric is defined, not the whole box",
                stacklevel=2,
            )
        rows_keep = np.repeat(keep, k + 1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            si = morris_analyze.analyze(
                problem,
                X[rows_keep],
                y[rows_keep],
                num_resamples=num_resamples,
                conf_level=conf_level,
                print_to_console=False,
                num_levels=levels,
                seed=seed,
            )
        mu_star = np.asarray(si["mu_star"], dtype=float)
        order = np.argsort(-mu_star, kind="stable")
        rank = np.empty(k, dtype=int)
        rank[order] = np.arange(1, k + 1)
        for j, p in enumerate(names):
            out.append(
                {
                    "metric": m,
                    "parameter": p,
                    "mu": float(si["mu"][j]),
                    "mu_star": float(mu_star[j]),
                    "mu_star_conf": float(si["mu_star_conf"][j]),
                    "sigma": float(si["sigma"][j]),
                    "rank": int(rank[j]),
                    "n_trajectories": n_used,
                    "n_excluded": trajectories - n_used,
                }
            )
    df = pd.DataFrame(
        out,
        columns=[
            "metric",
            "parameter",
            "mu",
            "mu_star",
            "mu_star_conf",
            "sigma",
            "rank",
            "n_trajectories",
            "n_excluded",
        ],
    )
    if skipped and not out:
        raise _nothing_analysed("morris", skipped)
    df.attrs.update(
        method="morris",
        n_runs=res.n_runs,
        n_failed=n_failed,
        seed=seed,
        levels=levels,
        trajectories=trajectories,
        bounds={n: tuple(b) for n, b in zip(names, problem["bounds"], strict=True)},
        skipped=skipped,
    )
    return df


def sobol(
    evaluator: Evaluator,
    bounds: Mapping[str, tuple[float, float]],
    n: int,
    seed: int | None = None,
    calc_second_order: bool = False,
    metrics: Sequence[str] | None = None,
    *,
    base: Mapping[str, float] | None = None,
    on_failure: str = "drop",
    num_resamples: int = 100,
    conf_level: float = 0.95,
    workers: int | None = None,
    scheduler: Any = None,
    out_dir: str | os.PathLike | None = None,
    progress: bool | str = True,
) -> pd.DataFrame:
    """First-order and total Sobol indices (SALib, Saltelli sampling) through ``run_sweep``.

    Parameters
    ----------
    evaluator
        The model.
    bounds
        ``{name: (lo, hi)}`` in SI; the inputs are uniform on these ranges.
    n
        Base sample size ``N`` (a power of 2 for the Sobol sequence); the sample has
        ``N·(k+2)`` runs (``N·(2k+2)`` with ``calc_second_order``).
    seed
        Seed of the scrambled Sobol sequence and of the bootstrap (drawn if ``None``).
    calc_second_order
        Also estimate the pairwise indices S2 (in ``attrs["second_order"]``).
    metrics
        Numeric metrics to analyse (default all).
    base
        SI overrides of the other parameters.
    on_failure
        ``"drop"`` (exclude the base-sample blocks containing a failed run, warn, count
        them) or ``"raise"`` (:class:`FailedRunsError`).  Blocks where a metric is undefined
        (NaN) in a finished run are excluded for that metric either way.
    num_resamples, conf_level
        Bootstrap of the confidence intervals.
    workers, scheduler, out_dir, progress
        Passed to :func:`~inversim.analysis.sweep.run_sweep`.

    Returns
    -------
    pandas.DataFrame
        Columns ``metric, parameter, S1, S1_conf, ST, ST_conf`` (``*_conf``: half-width of
        the ``conf_level`` bootstrap interval), ``n_base`` (base samples used),
        ``n_excluded`` and ``note`` (e.g. a metric constant over the sample has NaN
        indices).  ``attrs`` holds ``method, n_runs, n_failed, seed, n, bounds``,
        ``skipped`` (``{metric: reason}``: default metrics with fewer than 2 usable base
        samples) and, with ``calc_second_order``, ``second_order``: a list of records ``metric, parameter_1,
        parameter_2, S2, S2_conf`` (``pd.DataFrame(df.attrs["second_order"])``).

    Raises
    ------
    ValueError
        Bad bounds, names, metrics or ``n`` (before any run); a requested metric with fewer
        than 2 usable base samples, or no metric at all that can be analysed.
    FailedRunsError
        Failed runs with ``on_failure="raise"``, or every run failed.
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    problem = _problem(evaluator, bounds)
    n = _positive_int(n, "n", 2)
    if on_failure not in ("drop", "raise"):
        raise ValueError(f"on_failure must be 'drop' or 'raise', got {on_failure!r}")
    seed = _seed(seed)
    check_metrics(evaluator, metrics)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Convergence properties.*")
        warnings.filterwarnings("ignore", message=".*balance properties.*")  # ours, below
        X = sobol_sample.sample(problem, n, calc_second_order=calc_second_order, seed=seed)
    if n & (n - 1):
        warnings.warn(
            f"sobol: n = {n} is not a power of 2; the Sobol sequence's balance properties "
            f"hold only for powers of 2",
            stacklevel=2,
        )
    names = problem["names"]
    res = _run_global(evaluator, X, names, base, workers, scheduler, out_dir, progress)
    _check_failures(res, "sobol", on_failure)
    selected = _select_metrics(res, metrics)
    n_failed = res.n_failed
    k = len(names)
    step = 2 * k + 2 if calc_second_order else k + 2
    out, second = [], []
    skipped: dict[str, str] = {}
    for m in selected:
        y = res.table[m].to_numpy(dtype=float, na_value=np.nan)
        keep = _groups_ok(y, step)
        n_used = int(keep.sum())
        if n_used < 2:
            reason = (
                f"{_why_excluded(res, m, y, evaluator)}; only {n_used} of {n} base samples are "
                f"complete, at least 2 are needed"
            )
            _unusable(skipped, "sobol", m, reason, metrics is not None)
            continue
        if n_used < n:
            warnings.warn(
                f"sobol: {n - n_used} of {n} base samples excluded for metric {m!r}: "
                f"{_why_excluded(res, m, y, evaluator)}; the indices describe the region "
                f"where the metric is defined, not the whole box (they may be biased)",
                stacklevel=2,
            )
        yk = y[np.repeat(keep, step)]
        nan = float("nan")
        if np.ptp(yk) == 0:
            for p in names:
                out.append(
                    {
                        "metric": m,
                        "parameter": p,
                        "S1": nan,
                        "S1_conf": nan,
                        "ST": nan,
                        "ST_conf": nan,
                        "n_base": n_used,
                        "n_excluded": n - n_used,
                        "note": "metric constant over the sample: indices undefined",
                    }
                )
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            si = sobol_analyze.analyze(
                problem,
                yk,
                calc_second_order=calc_second_order,
                num_resamples=num_resamples,
                conf_level=conf_level,
                print_to_console=False,
                seed=_bootstrap_seed(seed),
            )
        for j, p in enumerate(names):
            out.append(
                {
                    "metric": m,
                    "parameter": p,
                    "S1": float(si["S1"][j]),
                    "S1_conf": float(si["S1_conf"][j]),
                    "ST": float(si["ST"][j]),
                    "ST_conf": float(si["ST_conf"][j]),
                    "n_base": n_used,
                    "n_excluded": n - n_used,
                    "note": "",
                }
            )
        if calc_second_order:
            for a in range(k):
                for b in range(a + 1, k):
                    second.append(
                        {
                            "metric": m,
                            "parameter_1": names[a],
                            "parameter_2": names[b],
                            "S2": float(si["S2"][a, b]),
                            "S2_conf": float(si["S2_conf"][a, b]),
                        }
                    )
    df = pd.DataFrame(
        out,
        columns=[
            "metric",
            "parameter",
            "S1",
            "S1_conf",
            "ST",
            "ST_conf",
            "n_base",
            "n_excluded",
            "note",
        ],
    )
    if skipped and not out:
        raise _nothing_analysed("sobol", skipped)
    df.attrs.update(
        method="sobol",
        n_runs=res.n_runs,
        n_failed=n_failed,
        seed=seed,
        n=n,
        bounds={nm: tuple(b) for nm, b in zip(names, problem["bounds"], strict=True)},
        skipped=skipped,
    )
    if calc_second_order:
        df.attrs["second_order"] = second
    return df


def default_bounds(
    evaluator: Evaluator,
    parameters: Sequence[str],
    rel: float = 0.1,
    base: Mapping[str, float] | None = None,
) -> dict[str, tuple[float, float]]:
    """Ranges ``value·(1 ± rel)`` around the base/default values, for quick screening.

    Parameters
    ----------
    evaluator
        The model.
    parameters
        Parameter names.
    rel
        Relative half-width, in (0, 1).
    base
        SI overrides used instead of the defaults as centres.

    Returns
    -------
    dict
        ``{name: (lo, hi)}`` in SI.

    Raises
    ------
    ValueError
        If a parameter's base value is 0 (give its range explicitly).
    """
    base = dict(base or {})
    rel = finite_number(rel, "rel")
    if not 0 < rel < 1:
        raise ValueError(f"rel must be in (0, 1), got {rel}")
    out = {}
    for p in _parameters(evaluator, parameters):
        v = float(base.get(p, evaluator.default(p)))
        if v == 0:
            raise ValueError(f"{p}: base value is 0, so ±{rel:.0%} is no range; give {p}=LO:HI")
        lo, hi = sorted((v * (1 - rel), v * (1 + rel)))
        out[p] = (lo, hi)
    return out
