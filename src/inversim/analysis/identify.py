"""Generic parameter identification by nonlinear least squares, with honest uncertainties.

:func:`identify` wraps :func:`scipy.optimize.least_squares` and adds what a validation
needs beyond the optimum: standard errors and confidence intervals from the Jacobian at the
optimum, the correlation between parameters, a residual summary that says when those
uncertainties are optimistic, and a readable table.  :func:`prediction_horizon` is the
fidelity measure for chaotic systems, where a pointwise error grows without bound anyway.

Conventions
-----------
Residuals
    ``r(x)`` is a 1-D array of (preferably weighted, dimensionless or one-unit) residuals;
    the cost minimised is ``0.5 * sum(r**2)`` (``loss="linear"``).  With the
    ``(simulate_fn, measured)`` form, ``r = (simulate_fn(x) - measured) / sigma`` over the
    finite measured values.
Covariance
    ``cov = s² (JᵀJ)⁻¹`` with ``J = dr/dx`` at the optimum and ``s² = SSR / (m − n)``
    (m residuals, n parameters).  With ``absolute_sigma=True`` the residuals are taken to be
    already divided by their known standard deviations and ``s² = 1``.  The inverse is
    computed in scaled variables ``x / x_scale`` (``J D`` with ``D = diag(x_scale)``, then
    ``cov = D cov_scaled D``) by SVD, so parameters of very different magnitudes do not
    spoil it; directions with singular values below ``eps * max(m, n) * s_max`` are not
    identifiable and the standard errors of the parameters involved are ``inf``.
Confidence intervals
    ``x ± t(1 − (1 − confidence)/2, m − n) * se`` (Student t; normal quantile if
    ``absolute_sigma``).  They assume independent residuals and a model that is nearly
    linear over the interval; the residual summary reports the lag-1 autocorrelation, which
    for time series is often large and then makes the intervals too narrow.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, 1, 50)
>>> rng = np.random.default_rng(0)
>>> y = 2.0 + 3.0 * t + rng.normal(0, 0.1, t.size)
>>> fit = identify(lambda p: p[0] + p[1] * t - y, [1.0, 1.0], names=["a", "b"])
>>> bool(abs(fit.values["b"] - 3.0) < 3 * fit.se[1]), fit.success
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = ["Identification", "identify", "prediction_horizon"]


@dataclass
class Identification:
    """Result of :func:`identify` (SI, in the parameters' own units).

    Attributes
    ----------
    names : list of str
    x : ndarray
        Fitted values.
    se : ndarray
        Standard errors (``inf`` if not identifiable, NaN without degrees of freedom).
    ci_low, ci_high : ndarray
        Confidence interval bounds at ``confidence``.
    cov, corr : ndarray, shape (n, n)
        Covariance and correlation matrices.
    residuals, jac : ndarray
        Residuals and Jacobian at the optimum.
    cost : float
        ``0.5 * sum(loss(r**2))`` as reported by least_squares.
    ssr : float
        Sum of squared residuals.
    dof : int
        ``m - n``.
    s2 : float
        Residual variance used for the covariance (1 with ``absolute_sigma``).
    rank : int
        Numerical rank of the (scaled) Jacobian.
    status, message, success, nfev, njev
        From least_squares.
    at_bound : ndarray of bool
        Parameters on a bound at the optimum (their intervals are not meaningful).
    residual_summary : dict
        ``m, n, dof, ssr, rms, s, max_abs, lag1_autocorrelation, durbin_watson``.
    notes : list of str
        Warnings: not identifiable, at bound, strong correlation, correlated residuals.
    """

    names: list[str]
    x: np.ndarray
    se: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    confidence: float
    cov: np.ndarray
    corr: np.ndarray
    residuals: np.ndarray
    jac: np.ndarray
    cost: float
    ssr: float
    dof: int
    s2: float
    rank: int
    status: int
    message: str
    success: bool
    nfev: int
    njev: int | None
    at_bound: np.ndarray
    x0: np.ndarray
    residual_summary: dict
    notes: list[str] = field(default_factory=list)

    @property
    def values(self) -> dict[str, float]:
        """Fitted values by name."""
        return {n: float(v) for n, v in zip(self.names, self.x, strict=True)}

    def table(self) -> pd.DataFrame:
        """Parameters as a DataFrame: value, se, relative se (%), interval, x0, at_bound."""
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = 100 * self.se / np.abs(self.x)
        return pd.DataFrame({
            "name": self.names, "value": self.x, "se": self.se, "rel_se_%": rel,
            "ci_low": self.ci_low, "ci_high": self.ci_high, "x0": self.x0,
            "at_bound": self.at_bound,
        })

    def __str__(self) -> str:
        pct = f"{100 * self.confidence:g} %"
        w = max([len(n) for n in self.names] + [9])
        lines = [f"Identification: {'converged' if self.success else 'NOT converged'} "
                 f"(status {self.status}: {self.message}); {self.nfev} evaluations",
                 f"  {'parameter':<{w}} {'value':>13} {'std.err':>11} {'rel':>7}  "
                 f"{pct + ' interval':>29}"]
        for i, n in enumerate(self.names):
            rel = 100 * self.se[i] / abs(self.x[i]) if self.x[i] != 0 else math.nan
            flag = "  (at bound)" if self.at_bound[i] else ""
            lines.append(f"  {n:<{w}} {self.x[i]:13.6g} {self.se[i]:11.4g} {rel:6.2g}%  "
                         f"[{self.ci_low[i]:13.6g}, {self.ci_high[i]:13.6g}]{flag}")
        r = self.residual_summary
        lines.append(f"  residuals: m={r['m']}, n={r['n']}, dof={r['dof']}, rms {r['rms']:.4g}, "
                     f"s {r['s']:.4g}, max |r| {r['max_abs']:.4g}, lag-1 autocorrelation "
                     f"{r['lag1_autocorrelation']:.2f}")
        if len(self.names) > 1 and len(self.names) <= 8:
            lines.append("  correlation:")
            for i, n in enumerate(self.names):
                lines.append(f"    {n:<{w}} " + " ".join(f"{c:+6.2f}" for c in self.corr[i]))
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


def _as_vector(x0, names):
    if isinstance(x0, Mapping):
        names = list(x0) if names is None else list(names)
        x = np.array([float(x0[n]) for n in names])
    else:
        x = np.atleast_1d(np.asarray(x0, dtype=float)).ravel()
        names = [f"p{i}" for i in range(x.size)] if names is None else list(names)
    if len(names) != x.size:
        raise ValueError(f"{x.size} parameters but {len(names)} names")
    return x, names


def _bounds(bounds, names):
    n = len(names)
    if bounds is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    if isinstance(bounds, Mapping):
        lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
        unknown = [k for k in bounds if k not in names]
        if unknown:
            raise KeyError(f"bounds for unknown parameter(s) {unknown}; parameters are {names}")
        for k, (a, b) in bounds.items():
            i = names.index(k)
            lo[i] = -np.inf if a is None else a
            hi[i] = np.inf if b is None else b
        return lo, hi
    lo, hi = bounds
    return (np.broadcast_to(np.asarray(lo, dtype=float), (n,)).copy(),
            np.broadcast_to(np.asarray(hi, dtype=float), (n,)).copy())


def identify(
    problem: Callable[[np.ndarray], np.ndarray] | tuple,
    x0: Sequence[float] | Mapping[str, float],
    names: Sequence[str] | None = None,
    bounds=None,
    x_scale=None,
    *,
    sigma=None,
    absolute_sigma: bool = False,
    confidence: float = 0.95,
    loss: str = "linear",
    f_scale: float = 1.0,
    **least_squares_kwargs,
) -> Identification:
    """Fit parameters by least squares and report their uncertainty.

    Parameters
    ----------
    problem : callable or (simulate_fn, measured)
        Either ``residual_fn(x) -> 1-D array`` or a pair: ``simulate_fn(x)`` returns an
        array shaped like ``measured``; the residual is ``(simulate_fn(x) - measured) /
        sigma`` over the finite entries of ``measured``.
    x0 : sequence of float or mapping name -> float
        Start values (a mapping also gives the names).
    names : sequence of str, optional
        Parameter names (default ``p0, p1, ...``).
    bounds : (lower, upper) or mapping name -> (lo, hi), optional
        As in least_squares (scalars broadcast; None/inf for none).
    x_scale : array_like or "jac", optional
        Characteristic size of each parameter; default ``|x0|`` (1 where x0 is 0), so the
        trust region and the covariance inversion work in relative terms.
    sigma : float or array_like, optional
        Standard deviation of the measured values (pair form only), default 1.
    absolute_sigma : bool
        True: the residuals are already in units of their standard deviation; the
        covariance is not rescaled by the residual variance.
    confidence : float
        Level of the intervals (default 0.95).
    loss, f_scale
        Robust loss for least_squares; the covariance then uses its modified Jacobian and
        is approximate.
    **least_squares_kwargs
        Passed on (``method``, ``ftol``, ``max_nfev``, ``diff_step``, ``jac`` ...).

    Returns
    -------
    Identification

    Raises
    ------
    ValueError
        If the residuals are not finite (the parameters are named), or shapes disagree.

    Examples
    --------
    Fit an exponential decay given as simulate function and data:

    >>> t = np.linspace(0, 2, 40)
    >>> data = 3.0 * np.exp(-1.5 * t)
    >>> fit = identify((lambda p: p[0] * np.exp(-p[1] * t), data), {"A": 1.0, "k": 1.0})
    >>> {k: round(v, 6) for k, v in fit.values.items()}
    {'A': 3.0, 'k': 1.5}
    """
    from scipy import stats
    from scipy.optimize import least_squares

    x0v, names = _as_vector(x0, names)
    lo, hi = _bounds(bounds, names)
    if np.any(x0v < lo) or np.any(x0v > hi):
        bad = [n for n, v, a, b in zip(names, x0v, lo, hi, strict=True) if not a <= v <= b]
        raise ValueError(f"start values outside the bounds for {bad}")

    if callable(problem):
        raw_fn = problem
    else:
        if len(problem) != 2 or not callable(problem[0]):
            raise TypeError("problem must be residual_fn or a pair (simulate_fn, measured)")
        simulate_fn, measured = problem
        meas = np.asarray(measured, dtype=float)
        mask = np.isfinite(meas)
        sig = np.broadcast_to(np.asarray(1.0 if sigma is None else sigma, dtype=float),
                              meas.shape)

        def raw_fn(x):
            sim = np.asarray(simulate_fn(x), dtype=float)
            if sim.shape != meas.shape:
                raise ValueError(f"simulate_fn returned shape {sim.shape}, measured is "
                                 f"{meas.shape}")
            return ((sim - meas) / sig)[mask]
    if sigma is not None and callable(problem):
        raise ValueError("sigma is for the (simulate_fn, measured) form; weight residual_fn")

    def fun(x):
        r = np.atleast_1d(np.asarray(raw_fn(x), dtype=float)).ravel()
        if not np.all(np.isfinite(r)):
            vals = ", ".join(f"{n}={v:.6g}" for n, v in zip(names, x, strict=True))
            raise ValueError(f"the residuals are not finite at {vals}")
        return r

    if x_scale is None:
        xs = np.where(x0v != 0, np.abs(x0v), 1.0)
        x_scale_arg = xs
    elif isinstance(x_scale, str):
        xs, x_scale_arg = None, x_scale
    else:
        xs = np.broadcast_to(np.asarray(x_scale, dtype=float), x0v.shape).copy()
        x_scale_arg = xs
    res = least_squares(fun, x0v, bounds=(lo, hi), x_scale=x_scale_arg, loss=loss,
                        f_scale=f_scale, **least_squares_kwargs)
    r = res.fun
    J = np.atleast_2d(res.jac)
    if hasattr(J, "toarray"):
        J = J.toarray()
    m, n = J.shape
    if xs is None:  # "jac" scaling: Jacobi (column-norm) scaling for the inversion
        norms = np.linalg.norm(J, axis=0)
        xs = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    Js = J * xs
    U, S, Vt = np.linalg.svd(Js, full_matrices=False)
    tol = np.finfo(float).eps * max(m, n) * (S[0] if S.size else 0.0)
    keep = S > tol
    rank = int(keep.sum())
    cov_s = (Vt[keep].T / S[keep] ** 2) @ Vt[keep]
    cov_unit = cov_s * np.outer(xs, xs)  # (J^T J)^-1 in the parameters' units
    ssr = float(np.sum(r**2))
    dof = m - n
    notes: list[str] = []
    if absolute_sigma:
        s2 = 1.0
    elif dof > 0:
        s2 = ssr / dof
    else:
        s2 = math.nan
        notes.append(f"no degrees of freedom ({m} residuals, {n} parameters): no uncertainties")
    cov = cov_unit * s2
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    if rank < n:
        null = Vt[~keep]
        involved = np.any(np.abs(null) > 1e-8, axis=0)
        se = np.where(involved, np.inf, se)
        cov[involved, :] = np.inf
        cov[:, involved] = np.inf
        notes.append(f"Jacobian rank {rank} < {n}: not identifiable from these data: "
                     f"{[nm for nm, b in zip(names, involved, strict=True) if b]}")
    if absolute_sigma or dof <= 0:
        q = stats.norm.ppf(0.5 + confidence / 2)
    else:
        q = stats.t.ppf(0.5 + confidence / 2, dof)
    ci_low, ci_high = res.x - q * se, res.x + q * se
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)
    at_bound = np.asarray(res.active_mask != 0)
    if at_bound.any():
        notes.append(f"at a bound (interval not meaningful): "
                     f"{[nm for nm, b in zip(names, at_bound, strict=True) if b]}")
    for i in range(n):
        for j in range(i + 1, n):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > 0.95:
                notes.append(f"{names[i]} and {names[j]} are strongly correlated "
                             f"({corr[i, j]:+.3f}): the data constrain a combination")
    if m > 2 and np.sum(r**2) > 0:
        rc = r - r.mean()
        lag1 = float(np.sum(rc[1:] * rc[:-1]) / np.sum(rc**2))
        dw = float(np.sum(np.diff(r) ** 2) / np.sum(r**2))
    else:
        lag1, dw = math.nan, math.nan
    if np.isfinite(lag1) and lag1 > 0.5:
        notes.append(f"residuals are correlated (lag-1 autocorrelation {lag1:.2f}): the "
                     "standard errors assume independent residuals and are too small")
    summary = {"m": m, "n": n, "dof": dof, "ssr": ssr,
               "rms": float(np.sqrt(ssr / m)) if m else math.nan,
               "s": float(math.sqrt(s2)) if math.isfinite(s2) else math.nan,
               "max_abs": float(np.max(np.abs(r))) if m else math.nan,
               "lag1_autocorrelation": lag1, "durbin_watson": dw}
    return Identification(
        names, res.x.copy(), se, ci_low, ci_high, confidence, cov, corr, r.copy(), J,
        float(res.cost), ssr, dof, float(s2), rank, int(res.status), str(res.message),
        bool(res.success), int(res.nfev), None if res.njev is None else int(res.njev),
        at_bound, x0v, summary, notes)


def prediction_horizon(
    t,
    error,
    threshold: float,
    *,
    start: float | None = None,
    min_duration: float = 0.0,
    interpolate: bool = True,
) -> float:
    """How long a prediction stays within ``threshold``: the first exceedance, in s.

    For a chaotic system a simulation started from a measured state departs from the
    measurement after a while whatever the model; the time until the error first exceeds
    a tolerance is then the honest measure of fidelity.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times, s, increasing.
    error : array_like, shape (n,) or (n, k)
        Error magnitude; with several columns the largest counts.  NaN samples are skipped.
    threshold : float
        Tolerance, in the error's unit.
    start : float, optional
        Time the prediction starts (default ``t[0]``); the horizon is measured from it.
    min_duration : float
        Ignore excursions shorter than this (s): the error must stay above the threshold
        over ``[t_i, t_i + min_duration]``.
    interpolate : bool
        Interpolate linearly between the last sample below and the first above.

    Returns
    -------
    float
        The horizon in s (0 if the first sample already exceeds); ``inf`` if the error
        never exceeds the threshold within the data.

    Examples
    --------
    >>> t = np.linspace(0, 1, 11)
    >>> round(prediction_horizon(t, 0.3 * t, 0.1), 6)     # 0.3 t = 0.1 at t = 1/3
    0.333333
    >>> prediction_horizon(t, 0.3 * t, 1.0)
    inf
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    if e.ndim == 2:
        with np.errstate(invalid="ignore"):
            e = np.where(np.all(np.isnan(e), axis=1), np.nan, np.nanmax(
                np.where(np.isnan(e), -np.inf, e), axis=1))
    if e.shape != t.shape:
        raise ValueError(f"{t.size} times but error of shape {np.shape(error)}")
    t0 = float(t[0]) if start is None else float(start)
    sel = (t >= t0) & np.isfinite(e)
    ts, es = t[sel], e[sel]
    above = es > threshold
    for i in np.flatnonzero(above):
        if min_duration > 0:
            window = ts <= ts[i] + min_duration
            window &= ts >= ts[i]
            if not np.all(above[window]) or ts[-1] < ts[i] + min_duration:
                continue
        if i == 0 or not interpolate:
            return float(ts[i] - t0) if i > 0 else float(max(ts[0] - t0, 0.0))
        t1, t2, e1, e2 = ts[i - 1], ts[i], es[i - 1], es[i]
        tc = t1 + (threshold - e1) / (e2 - e1) * (t2 - t1)
        return float(tc - t0)
    return math.inf
