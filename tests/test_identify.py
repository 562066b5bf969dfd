"""Tests of inversim.analysis.identify against known truth.

A damped oscillator with an analytic solution provides the data; the checks are that the
fitted values lie within their reported uncertainty, that the reported uncertainty matches
the actual scatter of the estimates over many noise draws, and that it scales with noise
and sample size as theory says.  Linear regression gives closed-form standard errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from inversim.analysis.identify import identify, prediction_horizon

TRUE = {"A": 0.05, "zeta": 0.08, "omega": 2 * math.pi * 1.5, "phi": 0.3}
X0 = {"A": 0.04, "zeta": 0.1, "omega": 9.0, "phi": 0.2}
NAMES = list(TRUE)


def oscillator(p, t):
    A, zeta, omega, phi = p
    wd = omega * math.sqrt(1 - zeta**2)
    return A * np.exp(-zeta * omega * t) * np.cos(wd * t + phi)


def data(sigma=1e-3, n=400, seed=0, z=None):
    t = np.linspace(0, 4, n)
    if z is None:
        z = np.random.default_rng(seed).standard_normal(n)
    return t, oscillator(list(TRUE.values()), t) + sigma * z


def fit_oscillator(t, y, **kw):
    return identify((lambda p: oscillator(p, t), y), X0, bounds={"zeta": (0, 0.99)}, **kw)


def test_recovers_damped_oscillator_within_reported_uncertainty():
    t, y = data()
    fit = fit_oscillator(t, y)
    assert fit.success and fit.names == NAMES
    for i, n in enumerate(NAMES):
        assert abs(fit.x[i] - TRUE[n]) < 3 * fit.se[i], n
        assert fit.ci_low[i] < fit.x[i] < fit.ci_high[i]
    # the interval is the Student-t quantile times the standard error
    q = (fit.ci_high - fit.x) / fit.se
    np.testing.assert_allclose(q, 1.966, atol=2e-3)  # t(0.975, 396)
    # residual sd estimates the noise
    assert fit.residual_summary["s"] == pytest.approx(1e-3, rel=0.1)
    assert fit.dof == 396 and fit.residual_summary["m"] == 400
    c = fit.corr
    np.testing.assert_allclose(c, c.T)
    np.testing.assert_allclose(np.diag(c), 1.0)
    assert np.all(np.abs(c) <= 1 + 1e-12)


def test_coverage_and_scatter_match_reported_errors():
    """Over independent noise draws the 95 % intervals cover the truth ~95 % of the time
    and the reported standard error equals the actual scatter of the estimates."""
    est, ses, inside = [], [], []
    truth = np.array(list(TRUE.values()))
    for seed in range(60):
        t, y = data(sigma=2e-3, n=200, seed=100 + seed)
        fit = fit_oscillator(t, y)
        assert fit.success
        est.append(fit.x)
        ses.append(fit.se)
        inside.append((fit.ci_low <= truth) & (truth <= fit.ci_high))
    est, ses, inside = np.array(est), np.array(ses), np.array(inside)
    assert 0.88 <= inside.mean() <= 1.0  # 240 intervals, nominal 0.95
    scatter = est.std(axis=0, ddof=1)
    np.testing.assert_allclose(scatter / ses.mean(axis=0), 1.0, atol=0.3)


def test_standard_errors_scale_with_noise_and_samples():
    z = np.random.default_rng(4).standard_normal(400)
    t, y1 = data(sigma=1e-3, z=z)
    _, y2 = data(sigma=2e-3, z=z)
    f1, f2 = fit_oscillator(t, y1), fit_oscillator(t, y2)
    np.testing.assert_allclose(f2.se / f1.se, 2.0, rtol=0.02)  # se proportional to noise
    t4, y4 = data(sigma=1e-3, n=1600, seed=5)
    f4 = fit_oscillator(t4, y4)
    np.testing.assert_allclose(f1.se / f4.se, 2.0, rtol=0.1)  # se ~ 1/sqrt(m)


def test_linear_regression_closed_form_and_scaling_invariance():
    rng = np.random.default_rng(9)
    t = np.linspace(0, 10, 80)
    y = 1.5 - 0.7 * t + rng.normal(0, 0.3, t.size)
    def res(p):
        return p[0] + p[1] * t - y
    fit = identify(res, [0.0, 0.0], names=["a", "b"])
    m = t.size
    sxx = np.sum((t - t.mean()) ** 2)
    b = np.sum((t - t.mean()) * (y - y.mean())) / sxx
    a = y.mean() - b * t.mean()
    s = math.sqrt(np.sum((a + b * t - y) ** 2) / (m - 2))
    np.testing.assert_allclose(fit.x, [a, b], rtol=1e-8)
    np.testing.assert_allclose(fit.se, [s * math.sqrt(1 / m + t.mean() ** 2 / sxx),
                                        s / math.sqrt(sxx)], rtol=1e-6)
    assert fit.corr[0, 1] == pytest.approx(-t.mean() / math.sqrt(np.mean(t**2)), rel=1e-6)
    for xs in ([1e-6, 1e3], "jac", [5.0, 5.0]):
        other = identify(res, [0.0, 0.0], names=["a", "b"], x_scale=xs)
        np.testing.assert_allclose(other.se, fit.se, rtol=1e-6)
        np.testing.assert_allclose(other.x, fit.x, rtol=1e-7)
    # known sigma: residuals in units of sigma, no rescaling by the residual variance
    fa = identify(lambda p: res(p) / 0.3, [0.0, 0.0], absolute_sigma=True)
    np.testing.assert_allclose(fa.se[1], 0.3 / math.sqrt(sxx), rtol=1e-6)
    assert fa.s2 == 1.0


def test_pair_form_with_sigma_and_missing_values():
    t, y = data()
    y_nan = y.copy()
    y_nan[::7] = np.nan
    f_pair = identify((lambda p: oscillator(p, t), y_nan), X0, sigma=1e-3, absolute_sigma=True)
    keep = np.isfinite(y_nan)
    f_res = identify(lambda p: (oscillator(p, t)[keep] - y_nan[keep]) / 1e-3, X0,
                     absolute_sigma=True)
    np.testing.assert_allclose(f_pair.x, f_res.x, rtol=1e-7)
    np.testing.assert_allclose(f_pair.se, f_res.se, rtol=1e-5)
    assert f_pair.residual_summary["m"] == keep.sum()
    with pytest.raises(ValueError, match="shape"):
        identify((lambda p: oscillator(p, t)[:-1], y), X0)


def test_not_identifiable_and_at_bound_are_reported():
    t = np.linspace(0, 1, 30)
    y = 2.0 + 0.01 * np.sin(40 * t)
    fit = identify(lambda p: p[0] + p[1] - y, [1.0, 0.5], names=["m1", "m2"])
    assert fit.rank == 1 and np.all(np.isinf(fit.se))
    assert any("not identifiable" in n for n in fit.notes)
    t, y = data()
    fb = identify((lambda p: oscillator(p, t), y), X0, bounds={"omega": (0, 9.2)})
    assert fb.at_bound[NAMES.index("omega")] and fb.x[NAMES.index("omega")] == pytest.approx(9.2)
    assert any("at a bound" in n for n in fb.notes)
    assert "(at bound)" in str(fb)


def test_bad_residuals_and_inputs():
    with pytest.raises(ValueError, match="not finite at a=-1"):
        identify(lambda p: np.array([math.sqrt(p[0]) if p[0] >= 0 else math.nan, 1.0]),
                 [-1.0], names=["a"])
    with pytest.raises(ValueError, match="outside the bounds"):
        identify(lambda p: p, [5.0], bounds=([0.0], [1.0]))
    with pytest.raises(ValueError, match="2 names"):
        identify(lambda p: p, [1.0], names=["a", "b"])


def test_readable_table_and_correlated_residual_warning():
    t, y = data()
    fit = fit_oscillator(t, y)
    text = str(fit)
    for n in NAMES:
        assert n in text
    assert "95 % interval" in text and "correlation" in text and "converged" in text
    tab = fit.table()
    assert list(tab["name"]) == NAMES and {"value", "se", "ci_low", "ci_high"} <= set(tab)
    # a model that misses a slow component leaves correlated residuals: flagged
    y_bad = y + 0.01 * np.sin(2 * np.pi * 0.2 * t)
    bad = fit_oscillator(t, y_bad)
    assert bad.residual_summary["lag1_autocorrelation"] > 0.5
    assert any("residuals are correlated" in n for n in bad.notes)


# --------------------------------------------------------------------------------------------
# prediction horizon
# --------------------------------------------------------------------------------------------


def test_prediction_horizon():
    t = np.linspace(0, 2, 201)
    err = 1e-4 * np.exp(3 * t)  # crosses 0.01 at ln(100)/3 = 1.535 s
    # Linear interpolation on a convex error: the chord lies above the curve by at most
    # dt^2/8 max e'' over the step, so it crosses early, by at most that gap over min e':
    # 0 <= exact - h <= dt^2/8 * 3 exp(3 dt) = 3.9e-5 s with dt = 0.01 s (the grid step,
    # which is all a non-interpolated answer would achieve).
    bound = 0.01**2 / 8 * 3 * math.exp(3 * 0.01)
    h = prediction_horizon(t, err, 0.01)
    assert 0 <= math.log(100) / 3 - h <= bound
    # without interpolation: the first sample above, 1.54 s
    assert prediction_horizon(t, err, 0.01, interpolate=False) == pytest.approx(1.54, abs=1e-12)
    assert prediction_horizon(t, err, 1e3) == math.inf
    assert prediction_horizon(t, err, 1e-6) == 0.0
    # measured from a later start
    assert prediction_horizon(t, err, 0.01, start=1.0) == pytest.approx(h - 1.0, abs=1e-9)
    # a short spike is ignored with min_duration; NaN samples are skipped
    e2 = err.copy()
    e2[50] = 1.0
    e2[60] = np.nan
    # the spike's crossing: linear between (0.49 s, err[49]) and (0.50 s, 1.0)
    spike = 0.49 + 0.01 * (0.01 - err[49]) / (1.0 - err[49])
    assert prediction_horizon(t, e2, 0.01) == pytest.approx(spike, abs=1e-12)
    assert prediction_horizon(t, e2, 0.01, min_duration=0.05) == pytest.approx(h, abs=1e-9)
    # several columns: the worst counts
    both = np.column_stack([err, 2 * err])
    # 2 err crosses at ln(50)/3; e''/e' is still 3, so the same bound holds
    assert 0 <= math.log(50) / 3 - prediction_horizon(t, both, 0.01) <= bound
