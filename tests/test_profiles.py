"""Tests of inversim.engine.profiles against closed forms and scipy's CubicSpline."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline

from inversim.engine.profiles import (
    CONSTANT_RATE,
    SMOOTH_RAMP,
    TABULATED_CUBIC,
    TABULATED_LINEAR,
    ConstantRate,
    SmoothRamp,
    Tabulated,
    profile_eval,
)

TIMES = np.array([0.0, 0.3, 0.45, 1.0, 1.2, 2.0, 2.7])
VALUES = np.array([0.0, 0.4, 0.1, -0.3, 0.5, 0.45, 1.2])


def all_profiles():
    return {
        "constant_rate": ConstantRate(rate=2.5, initial=-0.4),
        "linear": Tabulated(TIMES, VALUES, kind="linear"),
        "cubic": Tabulated(TIMES, VALUES, kind="cubic"),
        "ramp": SmoothRamp(rate=3.0, ramp_time=0.8, initial=0.2),
    }


def test_constant_rate():
    value, d1, d2 = ConstantRate(rate=2.5, initial=-0.4).evaluate(np.array([0.0, 1.0, -2.0]))
    np.testing.assert_allclose(value, [-0.4, 2.1, -5.4], rtol=1e-15)
    np.testing.assert_array_equal(d1, 2.5)
    np.testing.assert_array_equal(d2, 0.0)
    assert ConstantRate(1.0).breakpoints.size == 0


def test_cubic_matches_scipy_not_a_knot_spline_inside_the_table():
    reference = CubicSpline(TIMES, VALUES, bc_type="not-a-knot")
    profile = Tabulated(TIMES, VALUES, kind="cubic")
    t = np.concatenate([TIMES, np.random.default_rng(3).uniform(TIMES[0], TIMES[-1], 200)])
    value, d1, d2 = profile.evaluate(t)
    np.testing.assert_allclose(value, reference(t), rtol=0, atol=1e-13)
    np.testing.assert_allclose(d1, reference(t, 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(d2, reference(t, 2), rtol=0, atol=1e-10)


def test_cubic_through_four_points_is_the_interpolating_cubic():
    times = np.array([-1.0, 0.5, 2.0, 2.2])
    cubic = np.polynomial.Polynomial([0.3, -1.0, 0.7, 0.25])
    profile = Tabulated(times, cubic(times), kind="cubic")
    t = np.linspace(-1.0, 2.2, 17)
    value, d1, d2 = profile.evaluate(t)
    np.testing.assert_allclose(value, cubic(t), atol=1e-13)
    np.testing.assert_allclose(d1, cubic.deriv()(t), atol=1e-12)
    np.testing.assert_allclose(d2, cubic.deriv(2)(t), atol=1e-11)


def test_tabulated_holds_the_end_slope_outside_the_table():
    reference = CubicSpline(TIMES, VALUES, bc_type="not-a-knot")
    profile = Tabulated(TIMES, VALUES, kind="cubic")
    for t, end in [(-0.5, TIMES[0]), (3.5, TIMES[-1])]:
        slope = reference(end, 1)
        value, d1, d2 = profile.evaluate(t)
        assert value == pytest.approx(reference(end) + slope * (t - end), abs=1e-13)
        assert d1 == pytest.approx(slope, abs=1e-12)
        assert d2 == 0.0
    linear = Tabulated(TIMES, VALUES, kind="linear")
    first_slope = (VALUES[1] - VALUES[0]) / (TIMES[1] - TIMES[0])
    last_slope = (VALUES[-1] - VALUES[-2]) / (TIMES[-1] - TIMES[-2])
    assert linear.evaluate(-1.0) == pytest.approx((VALUES[0] - first_slope, first_slope, 0.0))
    assert linear.evaluate(TIMES[-1] + 2.0) == pytest.approx(
        (VALUES[-1] + 2.0 * last_slope, last_slope, 0.0)
    )


def test_linear_matches_numpy_interp():
    profile = Tabulated(TIMES, VALUES, kind="linear")
    t = np.random.default_rng(5).uniform(TIMES[0], TIMES[-1], 300)
    value, d1, d2 = profile.evaluate(t)
    np.testing.assert_allclose(value, np.interp(t, TIMES, VALUES), rtol=0, atol=1e-15)
    index = np.searchsorted(TIMES, t, side="right") - 1
    np.testing.assert_allclose(d1, np.diff(VALUES)[index] / np.diff(TIMES)[index], rtol=1e-14)
    np.testing.assert_array_equal(d2, 0.0)


@pytest.mark.parametrize("name", list(all_profiles()))
def test_derivatives_match_finite_differences(name):
    profile = all_profiles()[name]
    h = 1e-6
    kinks = profile.breakpoints
    t = np.linspace(-0.5, 3.2, 301)
    if kinks.size:
        t = t[np.min(np.abs(t[:, None] - kinks[None, :]), axis=1) > 2 * h]
    value, d1, d2 = profile.evaluate(t)
    plus = profile.evaluate(t + h)
    minus = profile.evaluate(t - h)
    np.testing.assert_allclose((plus[0] - minus[0]) / (2 * h), d1, rtol=0, atol=1e-7)
    np.testing.assert_allclose((plus[1] - minus[1]) / (2 * h), d2, rtol=0, atol=1e-5)


@pytest.mark.parametrize("name", list(all_profiles()))
def test_numba_eval_matches_evaluate(name):
    profile = all_profiles()[name]
    blob = profile.compile()
    assert blob.dtype == np.float64 and blob.ndim == 1
    for t in (-0.3, 0.0, 0.31, 1.0, 2.7, 5.0):
        assert profile_eval(blob, t) == pytest.approx(profile.evaluate(t), abs=0.0)


def test_blob_kind_codes():
    codes = [all_profiles()[name].compile()[0] for name in all_profiles()]
    assert codes == [CONSTANT_RATE, TABULATED_LINEAR, TABULATED_CUBIC, SMOOTH_RAMP]


def test_smooth_ramp_starts_from_rest_and_joins_the_constant_rate():
    rate, ramp_time, initial = 3.0, 0.8, 0.2
    ramp = SmoothRamp(rate=rate, ramp_time=ramp_time, initial=initial)
    np.testing.assert_allclose(ramp.breakpoints, [0.0, ramp_time])
    eps = 1e-9
    for join in (0.0, ramp_time):
        before = np.array(ramp.evaluate(join - eps))
        after = np.array(ramp.evaluate(join + eps))
        np.testing.assert_allclose(before, after, rtol=0, atol=1e-7)
    assert ramp.evaluate(-1.0) == (initial, 0.0, 0.0)
    assert ramp.evaluate(0.0) == (initial, 0.0, 0.0)
    # the value is the integral of the rate, and the rate rises monotonically to `rate`
    for t in (0.1, 0.4, 0.8, 1.5):
        integral, _ = quad(lambda x: ramp.evaluate(x)[1], 0.0, t, points=[ramp_time], limit=200)
        assert ramp.evaluate(t)[0] == pytest.approx(initial + integral, abs=1e-13)
    t = np.linspace(0.0, ramp_time, 201)
    _, d1, d2 = ramp.evaluate(t)
    assert np.all(np.diff(d1) > 0.0) and d1[-1] == pytest.approx(rate, abs=1e-14)
    assert np.all(d2 >= 0.0)
    assert ramp.evaluate(2.0) == pytest.approx((initial + rate * (2.0 - ramp_time / 2), rate, 0.0))
    # half-way the quintic smootherstep gives half the rate with a peak acceleration 15/8
    assert ramp.evaluate(ramp_time / 2)[1:] == pytest.approx(
        (rate / 2, 15 * rate / (8 * ramp_time))
    )


def test_breakpoints():
    assert Tabulated(TIMES, VALUES, kind="linear").breakpoints.tolist() == TIMES[1:-1].tolist()
    assert Tabulated(TIMES, VALUES, kind="cubic").breakpoints.tolist() == [TIMES[0], TIMES[-1]]


def test_evaluate_shapes():
    profile = Tabulated(TIMES, VALUES)
    value, d1, d2 = profile.evaluate(np.zeros((2, 3)))
    assert value.shape == d1.shape == d2.shape == (2, 3)
    assert all(isinstance(x, float) for x in profile.evaluate(0.5))


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: ConstantRate(rate=np.nan), "rate"),
        (lambda: ConstantRate(rate=1.0, initial="x"), "initial"),
        (lambda: SmoothRamp(rate=1.0, ramp_time=0.0), "ramp_time"),
        (lambda: SmoothRamp(rate=1.0, ramp_time=-1.0), "ramp_time"),
        (lambda: SmoothRamp(rate=np.inf, ramp_time=1.0), "rate"),
        (lambda: Tabulated([0.0, 1.0, 1.0, 2.0], [0, 1, 2, 3]), r"times\[2\]"),
        (lambda: Tabulated([0.0, 2.0, 1.0], [0, 1, 2], kind="linear"), r"times\[2\] = 1\.0"),
        (lambda: Tabulated([0.0, 1.0, 2.0], [0, 1], kind="linear"), "values"),
        (lambda: Tabulated([0.0, 1.0, 2.0], [0, 1, 2]), "at least 4"),
        (lambda: Tabulated([0.0], [1.0], kind="linear"), "at least 2"),
        (lambda: Tabulated([0.0, np.nan], [1.0, 2.0], kind="linear"), r"times\[1\]"),
        (lambda: Tabulated([0.0, 1.0], [1.0, np.inf], kind="linear"), r"values\[1\]"),
        (lambda: Tabulated([[0.0, 1.0]], [1.0, 2.0], kind="linear"), "times must be 1-D"),
        (lambda: Tabulated([0.0, 1.0], [1.0, 2.0], kind="quadratic"), "kind"),
    ],
)
def test_bad_input_is_rejected_with_the_parameter_name(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()
