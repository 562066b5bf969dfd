"""Tests of inversim.engine.curves against closed forms and independent scipy references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq
from scipy.special import ellipeinc

from inversim.engine.curves import (
    CIRCULAR_ARC,
    ELLIPTICAL_ARC,
    LINE,
    SPLINE,
    CircularArc,
    CompositePath,
    EllipticalArc,
    Line,
    Spline,
    curve_closest,
    curve_closest_point,
    curve_eval,
    curve_length,
    curve_segment,
)

A, B = 0.111, 0.148  # semi axes of the right half ellipse of the reference track
RUN = 0.3  # length of the straight runs


def ellipse_length(a: float, b: float, u0: float, u1: float) -> float:
    """Arc length of (a cos u, b sin u) from u0 to u1 (signed), by the elliptic integral E."""
    m = 1.0 - (a / b) ** 2
    return b * (ellipeinc(u1, m) - ellipeinc(u0, m))


def ellipse_speed(a: float, b: float, u: float) -> float:
    return math.hypot(a * math.sin(u), b * math.cos(u))


def ellipse_param_at(a: float, b: float, u0: float, sweep: float, s: float) -> float:
    """Parametric angle at arc length s, by brentq over scipy quad (independent inversion)."""
    direction = math.copysign(1.0, sweep)

    def residual(w: float) -> float:
        length, _ = quad(
            lambda x: ellipse_speed(a, b, u0 + direction * x),
            0.0,
            w,
            epsabs=1e-16,
            epsrel=2e-14,
            limit=200,
        )
        return length - s

    # a little past the end so that quad's rounding cannot hide the sign change at s = length
    w = brentq(residual, 0.0, abs(sweep) + 1e-9, xtol=1e-15, rtol=1e-15, maxiter=200)
    return u0 + direction * w


def reference_track() -> CompositePath:
    return CompositePath(
        [
            Line((-RUN, B), (0.0, B)),
            EllipticalArc((0.0, 0.0), A, B, math.pi / 2, -math.pi),
            Line((0.0, -B), (-RUN, -B)),
        ]
    )


def eval_numba(blob: np.ndarray, s: float) -> np.ndarray:
    return np.array(curve_eval(blob, s))


# ----------------------------------------------------------------------------- line and arc
def test_line_matches_closed_form():
    line = Line((1.0, 2.0), (4.0, 6.0))
    assert line.length == pytest.approx(5.0, abs=1e-15)
    s = np.array([0.0, 1.0, 2.5, 5.0])
    expected = np.column_stack([1.0 + 0.6 * s, 2.0 + 0.8 * s])
    np.testing.assert_allclose(line.position(s), expected, atol=1e-15)
    np.testing.assert_allclose(line.tangent(s), np.tile([0.6, 0.8], (4, 1)), atol=1e-15)
    np.testing.assert_allclose(line.normal(s), np.tile([-0.8, 0.6], (4, 1)), atol=1e-15)
    np.testing.assert_array_equal(line.curvature(s), 0.0)
    assert line.breakpoints.size == 0
    assert not line.closed


@pytest.mark.parametrize("sweep", [2.0, -2.0])
def test_circular_arc_matches_closed_form(sweep):
    cx, cy, r, a0 = 0.2, -0.1, 0.35, 0.3
    arc = CircularArc((cx, cy), r, a0, sweep)
    direction = math.copysign(1.0, sweep)
    assert arc.length == pytest.approx(r * abs(sweep), rel=1e-15)
    s = np.linspace(0.0, arc.length, 7)
    angle = a0 + direction * s / r
    np.testing.assert_allclose(
        arc.position(s),
        np.column_stack([cx + r * np.cos(angle), cy + r * np.sin(angle)]),
        atol=1e-15,
    )
    np.testing.assert_allclose(
        arc.tangent(s), direction * np.column_stack([-np.sin(angle), np.cos(angle)]), atol=1e-15
    )
    np.testing.assert_allclose(arc.curvature(s), direction / r, rtol=1e-15)
    # The left normal points to the centre for a ccw arc and away from it for a cw arc.
    to_center = np.array([cx, cy]) - arc.position(s)
    np.testing.assert_allclose(np.sum(arc.normal(s) * to_center, axis=1), direction * r, rtol=1e-14)


def test_full_circle_is_closed_and_wraps():
    circle = CircularArc((0.0, 0.0), 0.5, 0.0, 2 * math.pi)
    assert circle.closed
    s = np.array([0.1, 0.7, 2.0])
    np.testing.assert_allclose(circle.position(s + circle.length), circle.position(s), atol=1e-14)
    np.testing.assert_allclose(circle.position(s - circle.length), circle.position(s), atol=1e-14)


# ----------------------------------------------------------------------------- ellipse
@pytest.mark.parametrize(
    ("a", "b", "u0", "sweep"),
    [
        (A, B, math.pi / 2, -math.pi),  # the track's right half, clockwise
        (0.3, 0.1, -0.4, 2.5),  # a > b, counter-clockwise
        (0.05, 0.2, 1.0, -4.0),  # a < b, more than a half turn
    ],
)
def test_elliptical_arc_length_matches_elliptic_integral(a, b, u0, sweep):
    arc = EllipticalArc((0.01, -0.02), a, b, u0, sweep)
    expected = abs(ellipse_length(a, b, u0, u0 + sweep))
    assert arc.length == pytest.approx(expected, rel=1e-14, abs=0.0)


@pytest.mark.parametrize(("a", "b"), [(A, B), (0.3, 0.1), (1.0, 0.02)])
def test_complete_ellipse_length(a, b):
    ellipse = EllipticalArc((0.0, 0.0), a, b, 0.0, 2 * math.pi)
    # 4 b E(m) with m = 1 - (a/b)^2, written with the incomplete integral at pi/2
    expected = 4.0 * b * ellipeinc(math.pi / 2, 1.0 - (a / b) ** 2)
    assert ellipse.length == pytest.approx(expected, rel=1e-14, abs=0.0)
    assert ellipse.closed


@pytest.mark.parametrize(
    ("a", "b", "u0", "sweep"), [(A, B, math.pi / 2, -math.pi), (0.3, 0.1, -0.4, 2.5)]
)
def test_elliptical_arc_position_tangent_curvature(a, b, u0, sweep):
    cx, cy = 0.01, -0.02
    arc = EllipticalArc((cx, cy), a, b, u0, sweep)
    direction = math.copysign(1.0, sweep)
    rng = np.random.default_rng(1)
    for s in np.concatenate([[0.0, arc.length], rng.uniform(0.0, arc.length, 8)]):
        u = ellipse_param_at(a, b, u0, sweep, s)
        expected = np.array([cx + a * math.cos(u), cy + b * math.sin(u)])
        np.testing.assert_allclose(arc.position(s), expected, rtol=0, atol=1e-13)
        derivative = direction * np.array([-a * math.sin(u), b * math.cos(u)])
        np.testing.assert_allclose(
            arc.tangent(s), derivative / np.linalg.norm(derivative), rtol=0, atol=1e-12
        )
        kappa = direction * a * b / (a**2 * math.sin(u) ** 2 + b**2 * math.cos(u) ** 2) ** 1.5
        assert arc.curvature(s) == pytest.approx(kappa, rel=1e-11)


def test_very_eccentric_ellipse_position():
    a, b = 1.0, 0.01
    arc = EllipticalArc((0.0, 0.0), a, b, 0.0, math.pi)
    for s in [1e-4, 0.3, 0.99, 1.0, 1.001, 1.9]:
        u = ellipse_param_at(a, b, 0.0, math.pi, s)
        np.testing.assert_allclose(
            arc.position(s), [a * math.cos(u), b * math.sin(u)], rtol=0, atol=1e-13
        )


# ----------------------------------------------------------------------------- composite
def test_composite_breakpoints_length_and_segments():
    track = reference_track()
    half_ellipse = 2.0 * B * ellipeinc(math.pi / 2, 1.0 - (A / B) ** 2)
    np.testing.assert_allclose(track.breakpoints, [RUN, RUN + half_ellipse], rtol=1e-14)
    assert track.length == pytest.approx(2 * RUN + half_ellipse, rel=1e-14)
    assert not track.closed
    blob = track.compile()
    assert curve_length(blob) == track.length
    assert curve_segment(blob, 0.1) == 0
    assert curve_segment(blob, RUN) == 1  # a join belongs to the segment that starts there
    assert curve_segment(blob, RUN + 0.1) == 1
    assert curve_segment(blob, track.length) == 2
    assert curve_segment(blob, -1.0) == 0
    assert curve_segment(blob, track.length + 1.0) == 2


def test_composite_continuity_and_curvature_jumps():
    track = reference_track()
    blob = track.compile()
    eps = 1e-12
    jump = B / A**2  # curvature magnitude a*b/a**3 of the ellipse at (0, +-b), u = +-pi/2
    for bp in track.breakpoints:
        before = eval_numba(blob, bp - eps)
        after = eval_numba(blob, bp + eps)
        # the tangent turns by |kappa| * 2 eps = 2.4e-11 between the two sides
        np.testing.assert_allclose(before[:4], after[:4], atol=1e-10)
    k = track.curvature(track.breakpoints[0] + np.array([-eps, eps]))
    np.testing.assert_allclose(k, [0.0, -jump], rtol=1e-12, atol=1e-12)
    k = track.curvature(track.breakpoints[1] + np.array([-eps, eps]))
    np.testing.assert_allclose(k, [-jump, 0.0], rtol=1e-9, atol=1e-12)
    # the join points themselves are where the segments say they are
    np.testing.assert_allclose(track.position(track.breakpoints), [[0.0, B], [0.0, -B]], atol=1e-14)
    np.testing.assert_allclose(
        track.tangent(track.breakpoints), [[1.0, 0.0], [-1.0, 0.0]], atol=1e-14
    )


def test_open_curve_extrapolates_along_end_tangents():
    track = reference_track()
    blob = track.compile()
    np.testing.assert_allclose(eval_numba(blob, -0.01), [-RUN - 0.01, B, 1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        eval_numba(blob, track.length + 0.02), [-RUN - 0.02, -B, -1.0, 0.0, 0.0], atol=1e-14
    )


def test_blob_layout_header_and_records():
    track = reference_track()
    blob = track.compile()
    assert blob.dtype == np.float64 and blob.ndim == 1
    assert blob[0] == 3 and blob[1] == track.length and blob[2] == 0.0
    records = blob[3 : 3 + 3 * 12].reshape(3, 12)
    np.testing.assert_array_equal(records[:, 0], [LINE, ELLIPTICAL_ARC, LINE])
    np.testing.assert_allclose(records[:, 1], np.concatenate([[0.0], track.breakpoints]))
    np.testing.assert_allclose(records.sum(axis=0)[2], track.length, rtol=1e-15)
    codes = [
        CircularArc((0, 0), 1, 0, 1).compile()[3],
        Spline([(0, 0), (1, 1), (2, 0)]).compile()[3],
    ]
    assert codes == [CIRCULAR_ARC, SPLINE]


def test_nested_composite_is_flattened():
    track = reference_track()
    tail = Line((-RUN, -B), (-2 * RUN, -B))
    longer = CompositePath([track, tail])
    assert len(longer.segments) == 4
    assert longer.length == pytest.approx(track.length + RUN, rel=1e-15)


def test_vectorized_shapes():
    track = reference_track()
    s = np.linspace(0.0, track.length, 12).reshape(3, 4)
    assert track.position(s).shape == (3, 4, 2)
    assert track.tangent(s).shape == (3, 4, 2)
    assert track.normal(s).shape == (3, 4, 2)
    assert track.curvature(s).shape == (3, 4)
    assert track.position(0.1).shape == (2,)
    assert isinstance(track.curvature(0.1), float)
    points = track.sample(50)
    assert points.shape == (50, 2)
    np.testing.assert_allclose(points[0], [-RUN, B], atol=1e-15)
    np.testing.assert_allclose(points[-1], [-RUN, -B], atol=1e-14)


# ----------------------------------------------------------------------------- splines
SPLINE_POINTS = [(0.0, 0.0), (0.2, 0.08), (0.45, 0.05), (0.6, -0.1), (0.9, -0.12), (1.1, 0.0)]
LOOP_POINTS = [(0.3, 0.0), (0.1, 0.25), (-0.2, 0.2), (-0.3, -0.05), (-0.05, -0.2), (0.25, -0.15)]


def test_spline_passes_through_its_points():
    for points, closed in [(SPLINE_POINTS, False), (LOOP_POINTS, True)]:
        spline = Spline(points, closed=closed)
        blob = spline.compile()
        dense = spline.sample(2001)
        for p in points:
            guess = spline.length * np.argmin(np.hypot(*(dense - p).T)) / 2000
            s = curve_closest(blob, p[0], p[1], guess)
            np.testing.assert_allclose(spline.position(s), p, rtol=0, atol=1e-13)


def test_spline_arc_length_against_scipy_reference():
    # Same chord-length parametrization and end conditions, evaluated by scipy; the arc
    # length integral and its inversion are done here with quad and brentq.
    points = np.array(SPLINE_POINTS)
    tau = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    reference = CubicSpline(tau, points, axis=0, bc_type="not-a-knot")
    velocity = reference.derivative()

    def length_to(v: float) -> float:
        total = 0.0
        for lo, hi in zip(tau[:-1], tau[1:], strict=True):
            if lo >= v:
                break
            total += quad(
                lambda x: np.linalg.norm(velocity(x)),
                lo,
                min(hi, v),
                epsabs=1e-16,
                epsrel=2e-14,
                limit=200,
            )[0]
        return total

    spline = Spline(SPLINE_POINTS)
    assert spline.length == pytest.approx(length_to(tau[-1]), rel=1e-14)
    for s in [0.05, 0.4, 0.77, 1.2]:
        v = brentq(lambda x, s=s: length_to(x) - s, 0.0, tau[-1], xtol=1e-15, rtol=1e-15)
        np.testing.assert_allclose(spline.position(s), reference(v), rtol=0, atol=1e-13)


def test_closed_spline_is_periodic():
    loop = Spline(LOOP_POINTS, closed=True)
    assert loop.closed
    blob = loop.compile()
    length = loop.length
    start = eval_numba(blob, 0.0)
    just_before_end = eval_numba(blob, length * (1.0 - 1e-13))
    np.testing.assert_allclose(just_before_end[:2], start[:2], atol=1e-12)
    np.testing.assert_allclose(just_before_end[2:4], start[2:4], atol=1e-10)
    # curvature continuous across the seam: compare one-sided values a little apart
    h = 1e-7
    k_left = curve_eval(blob, length - h)[4]
    k_right = curve_eval(blob, h)[4]
    assert abs(k_left - k_right) < 1e-4 * max(1.0, abs(k_right))
    s = np.array([0.05, 0.5, 1.0])
    np.testing.assert_allclose(loop.position(s + length), loop.position(s), atol=1e-14)
    repeated = Spline([*LOOP_POINTS, LOOP_POINTS[0]], closed=True)
    assert repeated.points == loop.points


# ----------------------------------------------------------------------------- derivatives
def all_curves():
    return {
        "line": Line((0.1, 0.2), (-0.3, 0.5)),
        "arc_ccw": CircularArc((0.0, 0.0), 0.2, 0.5, 3.0),
        "arc_cw": CircularArc((0.1, 0.0), 0.15, 2.0, -2.0),
        "ellipse": EllipticalArc((0.0, 0.0), A, B, math.pi / 2, -math.pi),
        "ellipse_flat": EllipticalArc((0.0, 0.0), 0.3, 0.05, 0.2, 2.0),
        "spline": Spline(SPLINE_POINTS),
        "spline_closed": Spline(LOOP_POINTS, closed=True),
        "composite": reference_track(),
    }


@pytest.mark.parametrize("name", list(all_curves()))
def test_finite_differences_of_numba_eval(name):
    curve = all_curves()[name]
    blob = curve.compile()
    h = 1e-5
    joins = np.asarray(curve.breakpoints)
    for s in np.linspace(2 * h, curve.length - 2 * h, 41):
        if joins.size and np.min(np.abs(joins - s)) < 2 * h:
            continue
        x, y, tx, ty, kappa = curve_eval(blob, s)
        plus = eval_numba(blob, s + h)
        minus = eval_numba(blob, s - h)
        dc_ds = (plus[:2] - minus[:2]) / (2 * h)
        dt_ds = (plus[2:4] - minus[2:4]) / (2 * h)
        normal = np.array([-ty, tx])
        scale = 1.0 + kappa**2
        np.testing.assert_allclose(dc_ds, [tx, ty], rtol=0, atol=1e-8 * scale)
        np.testing.assert_allclose(dt_ds, kappa * normal, rtol=0, atol=1e-6 * scale)
        n_plus = np.array([-plus[3], plus[2]])
        n_minus = np.array([-minus[3], minus[2]])
        np.testing.assert_allclose(
            (n_plus - n_minus) / (2 * h), -kappa * np.array([tx, ty]), rtol=0, atol=1e-6 * scale
        )
        assert math.hypot(tx, ty) == pytest.approx(1.0, abs=1e-15)


# ----------------------------------------------------------------------------- closest point
def reference_closest(px: float, py: float) -> float:
    """Nearest point on the reference track by brute force over each segment, refined.

    Straight runs: exact projection, clamped.  Ellipse: dense sampling of u, then brentq
    on d/du |P - E(u)|^2 = 0; arc length by the elliptic integral.
    """
    half_ellipse = 2.0 * B * ellipeinc(math.pi / 2, 1.0 - (A / B) ** 2)
    candidates = []
    x_top = min(max(px, -RUN), 0.0)
    candidates.append((math.hypot(px - x_top, py - B), x_top + RUN))
    x_bottom = min(max(px, -RUN), 0.0)
    candidates.append((math.hypot(px - x_bottom, py + B), RUN + half_ellipse - x_bottom))
    u = np.linspace(math.pi / 2, -math.pi / 2, 20001)
    distance = np.hypot(px - A * np.cos(u), py - B * np.sin(u))
    k = int(np.argmin(distance))

    def g(w: float) -> float:  # E'(w).(P - E(w))
        return -A * math.sin(w) * (px - A * math.cos(w)) + B * math.cos(w) * (py - B * math.sin(w))

    lo, hi = u[min(k + 1, u.size - 1)], u[max(k - 1, 0)]
    if g(lo) * g(hi) < 0.0:
        w = brentq(g, lo, hi, xtol=1e-16, rtol=1e-15)
    else:
        w = u[k]
    s_ellipse = RUN - ellipse_length(A, B, math.pi / 2, w)
    candidates.append((math.hypot(px - A * math.cos(w), py - B * math.sin(w)), s_ellipse))
    return min(candidates)[1]


def test_closest_matches_brute_force_reference():
    track = reference_track()
    blob = track.compile()
    rng = np.random.default_rng(7)
    s_true = rng.uniform(0.01, track.length - 0.01, 60)
    offsets = rng.uniform(-0.03, 0.03, s_true.size)
    points = track.position(s_true) + offsets[:, None] * track.normal(s_true)
    guesses = s_true + rng.uniform(-0.02, 0.02, s_true.size)
    for (px, py), guess in zip(points, guesses, strict=True):
        s = curve_closest(blob, px, py, guess)
        expected = reference_closest(px, py)
        assert s == pytest.approx(expected, abs=1e-13)
        x, y, tx, ty, _ = curve_eval(blob, s)
        assert abs(tx * (px - x) + ty * (py - y)) < 1e-13


def test_closest_warm_start_across_joins():
    track = reference_track()
    blob = track.compile()
    for s_target, guess in [
        (RUN + 0.004, RUN - 0.01),  # foot on the ellipse, guess on the top run
        (RUN - 0.004, RUN + 0.01),  # foot on the top run, guess on the ellipse
        (track.breakpoints[1] + 0.003, track.breakpoints[1] - 0.02),
        (track.breakpoints[1] - 0.003, track.breakpoints[1] + 0.02),
    ]:
        for offset in (-0.02, 0.0, 0.02):
            px, py = track.position(s_target) + offset * track.normal(s_target)
            s = curve_closest(blob, px, py, guess)
            assert s == pytest.approx(reference_closest(px, py), abs=1e-13)


def test_closest_point_on_the_ellipse_by_its_own_parameter():
    """The fast path (Newton on the ellipse's parameter, arc length computed once) gives the
    same foot point, tangent and curvature as the independent reference, also from warm
    starts on the neighbouring straight runs."""
    track = reference_track()
    blob = track.compile()
    rng = np.random.default_rng(11)
    s_true = np.concatenate([rng.uniform(RUN - 0.01, track.breakpoints[1] + 0.01, 80),
                             [RUN + 1e-9, track.breakpoints[1] - 1e-9]])
    offsets = rng.uniform(-0.02, 0.02, s_true.size)
    points = track.position(s_true) + offsets[:, None] * track.normal(s_true)
    guesses = s_true + rng.uniform(-0.01, 0.01, s_true.size)
    for (px, py), guess in zip(points, guesses, strict=True):
        s, x, y, tx, ty, kappa = curve_closest_point(blob, px, py, guess)
        expected = reference_closest(px, py)
        assert s == pytest.approx(expected, abs=1e-13)
        np.testing.assert_allclose([x, y, tx, ty], np.concatenate(
            [track.position(expected), track.tangent(expected)]), atol=1e-13)
        assert kappa == pytest.approx(float(track.curvature(expected)), rel=1e-11, abs=1e-12)


def test_closest_recovers_from_a_bad_guess_and_handles_ends():
    track = reference_track()
    blob = track.compile()
    px, py = track.position(0.6) + 0.01 * track.normal(0.6)
    for guess in (0.0, track.length, -5.0, 40.0, math.nan):
        assert curve_closest(blob, px, py, guess) == pytest.approx(
            reference_closest(px, py), abs=1e-12
        )
    # inside the curve, near the centre of the half ellipse: Newton from the start fails
    px, py = 0.0, 0.001
    assert curve_closest(blob, px, py, 0.0) == pytest.approx(reference_closest(px, py), abs=1e-12)
    # beyond the open ends the foot lies on the straight extensions
    assert curve_closest(blob, -RUN - 0.05, B + 0.01, 0.0) == pytest.approx(-0.05, abs=1e-15)
    end = track.length
    assert curve_closest(blob, -RUN - 0.05, -B, end - 0.01) == pytest.approx(end + 0.05, abs=1e-12)


def test_closest_on_closed_spline_across_the_seam():
    loop = Spline(LOOP_POINTS, closed=True)
    blob = loop.compile()
    length = loop.length
    for s_target, guess in [(0.003, length - 0.01), (length - 0.003, 0.01)]:
        px, py = loop.position(s_target) + 0.01 * loop.normal(s_target)
        s = curve_closest(blob, px, py, guess)
        assert 0.0 <= s < length
        assert s == pytest.approx(s_target, abs=1e-12)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Line((0.0, 0.0), (0.0, 0.0)), "end"),
        (lambda: Line((0.0, math.nan), (1.0, 0.0)), "start"),
        (lambda: Line((0.0, 0.0, 0.0), (1.0, 0.0)), "start"),
        (lambda: CircularArc((0.0, 0.0), -1.0, 0.0, 1.0), "radius"),
        (lambda: CircularArc((0.0, 0.0), 1.0, 0.0, 0.0), "sweep"),
        (lambda: CircularArc((0.0, 0.0), 1.0, math.inf, 1.0), "start_angle"),
        (lambda: CircularArc(("a", 0.0), 1.0, 0.0, 1.0), "center"),
        (lambda: EllipticalArc((0.0, 0.0), 0.0, 1.0, 0.0, 1.0), "semi_axis_x"),
        (lambda: EllipticalArc((0.0, 0.0), 1.0, math.nan, 0.0, 1.0), "semi_axis_y"),
        (lambda: EllipticalArc((0.0, 0.0), 1.0, 1.0, None, 1.0), "start_param"),
        (lambda: Spline([(0.0, 0.0)]), "points"),
        (lambda: Spline([(0.0, 0.0), (1.0, 0.0)], closed=True), "points"),
        (lambda: Spline([(0.0, 0.0), (1.0, 0.0), (1.0, 0.0)]), "points"),
        (lambda: Spline([(0.0, 0.0), (1.0, math.inf)]), "points"),
        (lambda: Spline([0.0, 1.0, 2.0]), "points"),
        (lambda: CompositePath([]), "segments"),
        (lambda: CompositePath([Line((0, 0), (1, 0))], tolerance=0.0), "tolerance"),
        (lambda: CompositePath([Line((0, 0), (1, 0)), "arc"]), r"segments\[1\]"),
        (lambda: reference_track().sample(1), "n"),
    ],
)
def test_bad_input_is_rejected_with_the_parameter_name(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_composite_rejects_gaps_and_kinks_naming_the_segment():
    with pytest.raises(ValueError, match=r"segment 1 starts 1\.000e-03 m away.*tolerance"):
        CompositePath([Line((0, 0), (1, 0)), Line((1.001, 0), (2, 0))])
    with pytest.raises(ValueError, match=r"segment 2 starts with a tangent turned .* rad"):
        CompositePath([Line((0, 0), (1, 0)), Line((1, 0), (2, 0)), Line((2, 0), (3, 0.1))])
    # within tolerance is accepted
    CompositePath([Line((0, 0), (1, 0)), Line((1.0 + 1e-6, 0), (2, 0))], tolerance=1e-5)
