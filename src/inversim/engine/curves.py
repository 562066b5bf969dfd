"""Planar curves parametrized by arc length: exact position, tangent and curvature.

Tracks, guides and cam outlines are built from :class:`Line`, :class:`CircularArc`,
:class:`EllipticalArc` and :class:`Spline` segments, joined into a :class:`CompositePath`.
Every curve compiles to a flat float64 array (the *blob*) that the numba functions
:func:`curve_eval`, :func:`curve_segment`, :func:`curve_length`, :func:`curve_closest` and
:func:`curve_closest_point` read inside the compiled right-hand side, with no Python objects
and no allocation.

Conventions
-----------
* Units are SI: lengths in m, angles in rad, curvature in 1/m.
* ``s`` is the arc length from the start of the curve, ``s`` in ``[0, length]``.
* The unit tangent is ``t = dC/ds``.
* The left normal is ``n = (-t_y, t_x)`` (``t`` turned a quarter turn counter-clockwise).
* The signed curvature is ``kappa = d(angle of t)/ds``, positive where the curve turns
  counter-clockwise, so that ``dt/ds = kappa * n`` and ``dn/ds = -kappa * t``.
* Open curves are extended beyond their ends along the straight line of the end tangent
  (``kappa = 0`` there), so a solver that steps slightly past an end does not fail.
* A curve whose end meets its start in position and tangent (within the tolerance, 1e-9 for a
  single segment) is *closed*: ``s`` is then taken modulo ``length`` instead of extrapolated.
* At a join between segments the curvature may jump; evaluating exactly at a join gives the
  curvature of the segment that starts there (the last segment at ``s = length``).

Blob layout
-----------
All entries are float64; counts, codes and offsets are stored as exact integers::

    blob[0]  n_segments
    blob[1]  total length (m)
    blob[2]  closed flag (1.0 closed, 0.0 open)
    blob[3 + 12*i : 3 + 12*(i+1)]   record of segment i:
        [0] type code    [1] s_start    [2] length    [3..11] nine parameters p0..p8
    after the records: tables of elliptic arcs and splines, at absolute offsets given in
    their parameters.

Segment parameters (unused ones are 0):

==============  ============================================================================
type code       parameters
==============  ============================================================================
0 line          p0, p1 start point; p2, p3 unit direction
1 circular arc  p0, p1 centre; p2 radius; p3 start angle; p4 direction (+1 ccw, -1 cw)
2 ellipse arc   p0 n_knots; p1 table offset; p2, p3 centre; p4 semi axis x; p5 semi axis y;
                p6 start parameter u0; p7 direction (+1, -1).  The curve parameter is
                ``v = (u - u0) * direction`` in ``[0, |sweep|]``.
3 spline        p0 n_knots; p1 table offset; p2 n_pieces; p3 piece offset.  The curve
                parameter is the chord length ``v`` of the interpolated points.
==============  ============================================================================

Arc-length table (ellipse and spline), at ``table offset``, in columns of n_knots entries:
``v_0 .. v_{n-1}`` (knots of the curve parameter, increasing), ``L_0 .. L_{n-1}`` (arc
length from the start of the segment to each knot, ``L_0 = 0``), ``|C'(v_k)|`` (speed at
each knot), and for splines a fourth column ``k_0 .. k_{n-1}``: the index of the cubic
piece that holds knot interval ``j`` (the last entry repeats the last piece).  Spline
pieces, at ``piece offset``, are 9 floats each: ``v_start, x0, x1, x2, x3, y0, y1, y2, y3``
with ``x(v) = x0 + x1*h + x2*h**2 + x3*h**3``, ``h = v - v_start`` (and the same for y).

Arc length s is turned into the curve parameter by locating the knot interval, starting
from a cubic Hermite interpolant of v(s), then (usually one) safeguarded Newton iterations
on ``L_j + integral(|C'|, v_j, v) - s`` with an 8-point Gauss-Legendre rule for the
integral and the exact speed ``|C'(v)|`` as derivative.  The knot table is built
adaptively so that this rule is accurate to about 1e-16 relative on every knot interval.

Examples
--------
>>> import numpy as np
>>> path = CompositePath([
...     Line((-0.3, 0.148), (0.0, 0.148)),
...     EllipticalArc((0.0, 0.0), 0.111, 0.148, np.pi / 2, -np.pi),
...     Line((0.0, -0.148), (-0.3, -0.148)),
... ])
>>> path.breakpoints.round(6).tolist()
[0.3, 0.708915]
>>> blob = path.compile()
>>> x, y, tx, ty, kappa = curve_eval(blob, 0.1)
>>> round(x, 12), round(y, 12), tx, ty, kappa
(-0.2, 0.148, 1.0, 0.0, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .jit import kernel

__all__ = [
    "Curve",
    "Line",
    "CircularArc",
    "EllipticalArc",
    "Spline",
    "CompositePath",
    "curve_eval",
    "curve_segment",
    "curve_length",
    "curve_closest",
    "curve_closest_point",
    "LINE",
    "CIRCULAR_ARC",
    "ELLIPTICAL_ARC",
    "SPLINE",
]

# ----------------------------------------------------------------------------- blob layout
HEADER_SIZE = 3
RECORD_SIZE = 12
N_PARAMS = RECORD_SIZE - 3
LINE = 0
CIRCULAR_ARC = 1
ELLIPTICAL_ARC = 2
SPLINE = 3
SPLINE_PIECE_SIZE = 9

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_GL_ORDER = _GL_NODES.size

# Relative agreement asked of one Gauss-Legendre rule and the same rule on two halves before
# an interval is accepted; the halves kept in the table are then about 2**16 times better.
_TABLE_REL_TOL = 1e-12
_TABLE_MAX_DEPTH = 40
_ELLIPSE_MAX_WIDTH = math.pi / 32.0
# Largest angle (rad) turned by Taylor polynomials instead of a sine and cosine: the ellipse's
# Gauss-Legendre nodes lie within half a knot interval (pi / 64) of its midpoint.
_SMALL_TURN = 0.05


# ======================================================================= numba core
@kernel
def curve_length(blob):
    """Total arc length (m) of the compiled curve ``blob``."""
    return blob[1]


@kernel
def _wrap(s, length):
    """``s`` modulo ``length`` in ``[0, length)``."""
    r = s - length * math.floor(s / length)
    if r >= length or r < 0.0:
        r = 0.0
    return r


@kernel
def _find_segment(blob, s):
    """Index of the last segment whose s_start <= s (0 if s is before every start)."""
    lo = 0
    hi = int(blob[0]) - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if blob[HEADER_SIZE + mid * RECORD_SIZE + 1] <= s:
            lo = mid
        else:
            hi = mid - 1
    return lo


@kernel
def curve_segment(blob, s):
    """Index of the segment of ``blob`` that holds arc length ``s``.

    Joins belong to the segment that starts there, ``s = length`` to the last segment;
    on an open curve ``s < 0`` gives 0 and ``s > length`` the last index; on a closed
    curve ``s`` is taken modulo the length.
    """
    if blob[2] != 0.0:
        s = _wrap(s, blob[1])
    return _find_segment(blob, s)


@kernel
def _find_knot(blob, base, n, value):
    """Largest j in [0, n-2] with blob[base + j] <= value (blob[base:base+n] increasing)."""
    lo = 0
    hi = n - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if blob[base + mid] <= value:
            lo = mid
        else:
            hi = mid - 1
    return lo


@kernel(inline=True)
def _ellipse_angle(blob, p, v):
    """``(cos u, sin u)`` of the elliptic segment's angle ``u = u0 + direction v`` at its
    parameter ``v`` (``p`` the blob index of parameter p0)."""
    u = blob[p + 6] + blob[p + 7] * v
    return math.cos(u), math.sin(u)


@kernel(inline=True)
def _ellipse_speed(blob, p, cu, su):
    """``|dC/dv|`` of the elliptic segment where its angle has cosine and sine ``cu, su``."""
    ax = blob[p + 4] * su
    by = blob[p + 5] * cu
    return math.sqrt(ax * ax + by * by)


@kernel(inline=True)
def _ellipse_derivs(blob, p, cu, su):
    """Point, first and second derivative with respect to v of the elliptic segment at
    parameter p0 index ``p``, from the cosine and sine of its angle ``u = u0 + direction v``:
    ``C = c + (a cos u, b sin u)``, ``C' = direction (-a sin u, b cos u)``, ``C'' = c - C``."""
    a = blob[p + 4]
    b = blob[p + 5]
    direction = blob[p + 7]
    return (blob[p + 2] + a * cu, blob[p + 3] + b * su, -direction * a * su,
            direction * b * cu, -a * cu, -b * su)


@kernel
def _param_derivs(blob, p, code, j, v):
    """Point, first and second derivative with respect to the curve parameter v.

    ``p`` is the blob index of parameter p0, ``j`` the knot interval that holds v.
    """
    if code == ELLIPTICAL_ARC:
        cu, su = _ellipse_angle(blob, p, v)
        return _ellipse_derivs(blob, p, cu, su)
    n = int(blob[p])
    piece = int(blob[int(blob[p + 1]) + 3 * n + j])
    q = int(blob[p + 3]) + SPLINE_PIECE_SIZE * piece
    h = v - blob[q]
    x1 = blob[q + 2]
    x2 = blob[q + 3]
    x3 = blob[q + 4]
    y1 = blob[q + 6]
    y2 = blob[q + 7]
    y3 = blob[q + 8]
    return (
        blob[q + 1] + h * (x1 + h * (x2 + h * x3)),
        blob[q + 5] + h * (y1 + h * (y2 + h * y3)),
        x1 + h * (2.0 * x2 + 3.0 * h * x3),
        y1 + h * (2.0 * y2 + 3.0 * h * y3),
        2.0 * x2 + 6.0 * h * x3,
        2.0 * y2 + 6.0 * h * y3,
    )


@kernel
def _speed(blob, p, code, j, v):
    """|dC/dv| of an ellipse or spline segment."""
    if code == ELLIPTICAL_ARC:
        cu, su = _ellipse_angle(blob, p, v)
        return _ellipse_speed(blob, p, cu, su)
    n = int(blob[p])
    piece = int(blob[int(blob[p + 1]) + 3 * n + j])
    q = int(blob[p + 3]) + SPLINE_PIECE_SIZE * piece
    h = v - blob[q]
    dx = blob[q + 2] + h * (2.0 * blob[q + 3] + 3.0 * h * blob[q + 4])
    dy = blob[q + 6] + h * (2.0 * blob[q + 7] + 3.0 * h * blob[q + 8])
    return math.sqrt(dx * dx + dy * dy)


@kernel(inline=True)
def _small_turn(d):
    """``(cos d, sin d)`` for ``|d| <= _SMALL_TURN`` by their Taylor polynomials (the first
    omitted terms are below 1e-19), so that nearby angles cost a few multiply-adds, not a
    call of the sine and cosine."""
    d2 = d * d
    c = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0))))
    s = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0
                                                                - d2 * (1.0 / 362880.0)))))
    return c, s


@kernel(inline=True)
def _turned(cu, su, d):
    """``(cos(u + d), sin(u + d))`` from ``cos u, sin u`` (``|d| <= _SMALL_TURN``)."""
    cd, sd = _small_turn(d)
    return cu * cd - su * sd, su * cd + cu * sd


@kernel
def _ellipse_partial_length(blob, p, v0, v1):
    """Arc length between parameters v0 and v1 of an elliptic segment (inside one knot
    interval), by the Gauss-Legendre rule of :func:`_partial_length`: the nodes' angles are
    turned from the midpoint's (one sine and cosine instead of eight), and the loop over the
    nodes has no calls, so it vectorizes."""
    mid = 0.5 * (v0 + v1)
    half = 0.5 * (v1 - v0)
    if abs(half) > _SMALL_TURN:
        return _partial_length_direct(blob, p, ELLIPTICAL_ARC, 0, v0, v1)
    direction = blob[p + 7]
    cm, sm = _ellipse_angle(blob, p, mid)
    total = 0.0
    for i in range(_GL_ORDER):
        cu, su = _turned(cm, sm, direction * half * _GL_NODES[i])
        total += _GL_WEIGHTS[i] * _ellipse_speed(blob, p, cu, su)
    return total * half


@kernel
def _partial_length(blob, p, code, j, v0, v1):
    """Arc length between parameters v0 and v1 inside knot interval j (Gauss-Legendre)."""
    if code == ELLIPTICAL_ARC:
        return _ellipse_partial_length(blob, p, v0, v1)
    return _partial_length_direct(blob, p, code, j, v0, v1)


@kernel
def _partial_length_direct(blob, p, code, j, v0, v1):
    """:func:`_partial_length` with the speed evaluated at every node."""
    mid = 0.5 * (v0 + v1)
    half = 0.5 * (v1 - v0)
    total = 0.0
    for i in range(_GL_ORDER):
        total += _GL_WEIGHTS[i] * _speed(blob, p, code, j, mid + half * _GL_NODES[i])
    return total * half


@kernel(inline=True)
def _hermite_start(blob, table, n, j, r):
    """Curve parameter at the fraction ``r`` of knot interval ``j``'s arc length, from the
    cubic Hermite interpolant of v(s) (dv/ds = 1/speed at the knots): its error is
    O(interval**4), so one Newton step from it usually reaches rounding level."""
    v0 = blob[table + j]
    v1 = blob[table + j + 1]
    interval_length = blob[table + n + j + 1] - blob[table + n + j]
    r2 = r * r
    r3 = r2 * r
    return (
        (2.0 * r3 - 3.0 * r2 + 1.0) * v0
        + (r3 - 2.0 * r2 + r) * interval_length / blob[table + 2 * n + j]
        + (3.0 * r2 - 2.0 * r3) * v1
        + (r3 - r2) * interval_length / blob[table + 2 * n + j + 1]
    )


@kernel(inline=True)
def _frame(x, y, dx, dy, ddx, ddy):
    """``(x, y, tx, ty, kappa)`` from the point and its first two parameter derivatives."""
    speed = math.sqrt(dx * dx + dy * dy)
    return x, y, dx / speed, dy / speed, (dx * ddy - dy * ddx) / (speed * speed * speed)


@kernel
def _invert_arc_length(blob, p, code, s_local):
    """Curve parameter v and knot interval j at arc length ``s_local`` of a table segment."""
    n = int(blob[p])
    table = int(blob[p + 1])
    j = _find_knot(blob, table + n, n, s_local)
    v0 = blob[table + j]
    v1 = blob[table + j + 1]
    length0 = blob[table + n + j]
    interval_length = blob[table + n + j + 1] - length0
    target = s_local - length0
    if target <= 0.0:
        return v0, j
    if target >= interval_length:
        return v1, j
    v = _hermite_start(blob, table, n, j, target / interval_length)
    lo = v0
    hi = v1
    v = min(max(v, lo), hi)
    # Newton on g(v) = integral(speed, v0, v) - target; the bracket [lo, hi] only guards
    # against a bad start.  After a Newton step of dv the error in s is about
    # |speed'| dv**2 / 2, so iterating stops once that is below the rounding of s itself.
    tolerance = 1e-16 * blob[p - 1]
    for _ in range(30):
        residual = _partial_length(blob, p, code, j, v0, v) - target
        if residual > 0.0:
            hi = v
        else:
            lo = v
        _, _, dx, dy, ddx, ddy = _param_derivs(blob, p, code, j, v)
        speed = math.sqrt(dx * dx + dy * dy)
        step = residual / speed
        v_next = v - step
        newton = lo <= v_next <= hi
        if not newton:
            v_next = 0.5 * (lo + hi)
        v = v_next
        if newton:
            speed_rate = abs(dx * ddx + dy * ddy) / speed
            small = abs(step) <= 1e-3 * (v1 - v0)
            if small and 0.5 * speed_rate * step * step <= tolerance:
                break
        if hi - lo <= 1e-15 * (v1 - v0):
            break
    return v, j


@kernel
def _segment_eval(blob, index, s_local):
    """(x, y, tx, ty, kappa) at arc length ``s_local`` from the start of segment ``index``."""
    r = HEADER_SIZE + index * RECORD_SIZE
    code = int(blob[r])
    p = r + 3
    s_local = min(max(s_local, 0.0), blob[r + 2])
    if code == LINE:
        ux = blob[p + 2]
        uy = blob[p + 3]
        return blob[p] + s_local * ux, blob[p + 1] + s_local * uy, ux, uy, 0.0
    if code == CIRCULAR_ARC:
        radius = blob[p + 2]
        direction = blob[p + 4]
        angle = blob[p + 3] + direction * s_local / radius
        ca = math.cos(angle)
        sa = math.sin(angle)
        return (
            blob[p] + radius * ca,
            blob[p + 1] + radius * sa,
            -direction * sa,
            direction * ca,
            direction / radius,
        )
    v, j = _invert_arc_length(blob, p, code, s_local)
    x, y, dx, dy, ddx, ddy = _param_derivs(blob, p, code, j, v)
    return _frame(x, y, dx, dy, ddx, ddy)


@kernel
def curve_eval(blob, s):
    """Point, unit tangent and signed curvature at arc length ``s``.

    Parameters
    ----------
    blob : ndarray of float64
        A compiled curve (``Curve.compile()``).
    s : float
        Arc length (m).  Outside ``[0, length]`` an open curve is continued along the
        straight line of its end tangent (curvature 0); a closed curve wraps around.

    Returns
    -------
    x, y, tx, ty, kappa : float
        Position (m), unit tangent ``dC/ds``, signed curvature (1/m, positive ccw).
    """
    length = blob[1]
    if blob[2] != 0.0:
        s = _wrap(s, length)
    elif s < 0.0:
        x, y, tx, ty, _ = _segment_eval(blob, 0, 0.0)
        return x + s * tx, y + s * ty, tx, ty, 0.0
    elif s > length:
        last = int(blob[0]) - 1
        x, y, tx, ty, _ = _segment_eval(blob, last, blob[HEADER_SIZE + last * RECORD_SIZE + 2])
        return x + (s - length) * tx, y + (s - length) * ty, tx, ty, 0.0
    index = _find_segment(blob, s)
    return _segment_eval(blob, index, s - blob[HEADER_SIZE + index * RECORD_SIZE + 1])


@kernel
def _foot_residual(blob, px, py, s):
    """f(s) = t.(P - C) and f'(s) = kappa n.(P - C) - 1 of the closest-point condition."""
    x, y, tx, ty, kappa = curve_eval(blob, s)
    dx = px - x
    dy = py - y
    return tx * dx + ty * dy, kappa * (tx * dy - ty * dx) - 1.0


@kernel
def _distance2(blob, px, py, s):
    x, y, _, _, _ = curve_eval(blob, s)
    return (px - x) ** 2 + (py - y) ** 2


@kernel
def _samples_in_segment(blob, index):
    """How many sub-intervals the coarse search uses on segment ``index``."""
    r = HEADER_SIZE + index * RECORD_SIZE
    code = int(blob[r])
    if code == LINE:
        return 2
    if code == CIRCULAR_ARC:
        sweep = blob[r + 2] / blob[r + 5]
        return max(4, int(math.ceil(sweep / (math.pi / 16.0))))
    return max(4, 2 * (int(blob[r + 3]) - 1))


@kernel
def _bracketed_closest(blob, px, py, a, b, s, tolerance):
    """Newton on f inside a bracket with f(a) > 0 >= f(b), bisecting when Newton leaves it."""
    for _ in range(200):
        f, fp = _foot_residual(blob, px, py, s)
        if f > 0.0:
            a = s
        else:
            b = s
        newton = False
        s_next = 0.5 * (a + b)
        if fp < 0.0:
            candidate = s - f / fp
            if a <= candidate <= b:
                s_next = candidate
                newton = True
        step = s_next - s
        s = s_next
        if newton and abs(step) <= tolerance:
            break
        if b - a <= 1e-15 * (1.0 + abs(a)):
            break
    return s


@kernel
def _golden_closest(blob, px, py, lo, hi, tolerance):
    """Minimize the distance on [lo, hi] by golden-section search, then polish (last resort)."""
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    a = lo
    b = hi
    c = b - ratio * (b - a)
    d = a + ratio * (b - a)
    fc = _distance2(blob, px, py, c)
    fd = _distance2(blob, px, py, d)
    # The distance is flat at its minimum, so golden section alone stalls near sqrt(eps):
    # narrow the bracket, then let Newton on f finish where f changes sign across it.
    for _ in range(200):
        if b - a <= 1e-6 * (hi - lo):
            break
        if fc < fd:
            b = d
            d = c
            fd = fc
            c = b - ratio * (b - a)
            fc = _distance2(blob, px, py, c)
        else:
            a = c
            c = d
            fc = fd
            d = a + ratio * (b - a)
            fd = _distance2(blob, px, py, d)
    f_a, _ = _foot_residual(blob, px, py, a)
    f_b, _ = _foot_residual(blob, px, py, b)
    if f_a > 0.0 and f_b <= 0.0:
        return _bracketed_closest(blob, px, py, a, b, 0.5 * (a + b), tolerance)
    return 0.5 * (a + b)


@kernel
def _coarse_closest(blob, px, py, tolerance):
    """Nearest sample over the whole curve, then a bracketed refinement around it."""
    length = blob[1]
    closed = blob[2] != 0.0
    best_d2 = np.inf
    best_s = 0.0
    best_h = length
    for index in range(int(blob[0])):
        r = HEADER_SIZE + index * RECORD_SIZE
        s_start = blob[r + 1]
        seg_length = blob[r + 2]
        m = _samples_in_segment(blob, index)
        for k in range(m + 1):
            s = s_start + seg_length * k / m
            d2 = _distance2(blob, px, py, s)
            if d2 < best_d2:
                best_d2 = d2
                best_s = s
                best_h = seg_length / m
    lo = best_s - best_h
    hi = best_s + best_h
    f_lo, _ = _foot_residual(blob, px, py, lo)
    f_mid, _ = _foot_residual(blob, px, py, best_s)
    f_hi, _ = _foot_residual(blob, px, py, hi)
    if not closed:
        # Beyond an end the extension is straight, so f(s) = f(e) - (s - e): solve directly.
        if lo <= 0.0 and f_lo <= 0.0:
            return lo + f_lo
        if hi >= length and f_hi >= 0.0:
            return hi + f_hi
    if f_mid == 0.0:
        s = best_s
    elif f_lo > 0.0 and f_mid < 0.0:
        s = _bracketed_closest(blob, px, py, lo, best_s, 0.5 * (lo + best_s), tolerance)
    elif f_mid > 0.0 and f_hi <= 0.0:
        s = _bracketed_closest(blob, px, py, best_s, hi, 0.5 * (best_s + hi), tolerance)
    else:
        s = _golden_closest(blob, px, py, lo, hi, tolerance)
    if closed:
        s = _wrap(s, length)
    return s


@kernel
def curve_closest(blob, px, py, s_guess):
    """Arc length of the point of the curve nearest to ``(px, py)``.

    Newton iterations on ``f(s) = t(s).(P - C(s))`` with
    ``f'(s) = kappa(s) n(s).(P - C(s)) - 1`` start at ``s_guess`` and move freely across
    segment joins; with a warm start they converge in 1-3 evaluations to the distance
    minimum nearest the guess (which is the global one when the guess is good).  If Newton
    does not converge (point near a centre of curvature, iteration budget exhausted, guess
    not finite) a coarse search over all segments and a bracketed refinement take over.

    Parameters
    ----------
    blob : ndarray of float64
        A compiled curve.
    px, py : float
        The point (m).
    s_guess : float
        Warm start (m), e.g. the answer of the previous call.

    Returns
    -------
    float
        Arc length s of the foot point.  On an open curve it is measured on the same
        extended curve that :func:`curve_eval` evaluates, so it may be slightly outside
        ``[0, length]`` for a point beyond an end.  On a closed curve it is in
        ``[0, length)``.
    """
    length = blob[1]
    closed = blob[2] != 0.0
    tolerance = 1e-9 * length
    max_step = 0.25 * length
    s = s_guess
    if closed:
        s = _wrap(s, length)
    if math.isfinite(s):
        for _ in range(12):
            f, fp = _foot_residual(blob, px, py, s)
            # fp >= 0 near a centre of curvature: s is then not a distance minimum.
            if not fp < -0.05:
                break
            step = -f / fp
            if abs(step) > max_step:
                step = math.copysign(max_step, step)
            s += step
            if closed:
                s = _wrap(s, length)
            if abs(step) <= tolerance:
                return s
    return _coarse_closest(blob, px, py, tolerance)


@kernel
def _ellipse_closest(blob, index, px, py, s_local, tolerance):
    """Nearest point of the elliptic segment ``index`` to ``(px, py)`` by Newton on its
    parameter (closed-form derivatives, no arc-length inversion per iteration), from the
    parameter at arc length ``s_local``.  Returns ``(ok, s_local, x, y, tx, ty, kappa)``;
    ``ok`` is False if the foot point is not inside the segment or Newton did not settle."""
    p = HEADER_SIZE + index * RECORD_SIZE + 3
    n = int(blob[p])
    table = int(blob[p + 1])
    # start from the parameter at s_local, as the arc-length inversion does
    j = _find_knot(blob, table + n, n, s_local)
    length0 = blob[table + n + j]
    frac = (s_local - length0) / (blob[table + n + j + 1] - length0)
    v = _hermite_start(blob, table, n, j, min(max(frac, 0.0), 1.0))
    v_end = blob[table + n - 1]
    direction = blob[p + 7]
    # the angle u = u0 + direction * v is carried as (cos u, sin u) and turned by each
    # (small) Newton step, so that the sine and cosine are called once
    cu, su = _ellipse_angle(blob, p, v)
    converged = False
    for _ in range(10):
        # f = C'.(P - C) = 0 at the foot point; f' = C''.(P - C) - |C'|^2 < 0 at a minimum
        x, y, tx, ty, ddx, ddy = _ellipse_derivs(blob, p, cu, su)
        dx = px - x
        dy = py - y
        f = tx * dx + ty * dy
        fp = ddx * dx + ddy * dy - (tx * tx + ty * ty)
        if not fp < 0.0:
            return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        step = -f / fp
        v += step
        if abs(step) <= _SMALL_TURN:
            cu, su = _turned(cu, su, direction * step)
        else:
            cu, su = _ellipse_angle(blob, p, v)
        if abs(step) * math.sqrt(tx * tx + ty * ty) <= tolerance:
            converged = True
            break
    if not converged or v < 0.0 or v > v_end:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    j = _find_knot(blob, table, n, v)
    s_local = blob[table + n + j] + _partial_length(blob, p, ELLIPTICAL_ARC, j, blob[table + j],
                                                    v)
    x, y, dx, dy, ddx, ddy = _ellipse_derivs(blob, p, cu, su)
    x, y, tx, ty, kappa = _frame(x, y, dx, dy, ddx, ddy)
    return True, s_local, x, y, tx, ty, kappa


@kernel
def curve_closest_point(blob, px, py, s_guess):
    """:func:`curve_closest` and :func:`curve_eval` there in one:
    ``(s, x, y, tx, ty, kappa)`` of the curve point nearest to ``(px, py)``.

    Where the warm start lies on an elliptic arc and the foot point stays on it, Newton runs
    on the ellipse's own parameter and the arc length is computed once at the end, instead of
    inverting the arc length at every iteration (five times cheaper).
    """
    length = blob[1]
    if blob[2] == 0.0 and 0.0 <= s_guess <= length:
        index = _find_segment(blob, s_guess)
        r = HEADER_SIZE + index * RECORD_SIZE
        if int(blob[r]) == ELLIPTICAL_ARC:
            ok, s_local, x, y, tx, ty, kappa = _ellipse_closest(
                blob, index, px, py, s_guess - blob[r + 1], 1e-9 * length)
            if ok:
                return blob[r + 1] + s_local, x, y, tx, ty, kappa
    s = curve_closest(blob, px, py, s_guess)
    x, y, tx, ty, kappa = curve_eval(blob, s)
    return s, x, y, tx, ty, kappa


@kernel
def _curve_eval_many(blob, s_values, out):
    """Fill ``out[k] = curve_eval(blob, s_values[k])`` (for the vectorized Python API)."""
    for k in range(s_values.size):
        x, y, tx, ty, kappa = curve_eval(blob, s_values[k])
        out[k, 0] = x
        out[k, 1] = y
        out[k, 2] = tx
        out[k, 3] = ty
        out[k, 4] = kappa


# ======================================================================= validation helpers
def _finite(name: str, value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number; got {number!r}")
    return number


def _positive(name: str, value: object) -> float:
    number = _finite(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0; got {number!r}")
    return number


def _nonzero(name: str, value: object) -> float:
    number = _finite(name, value)
    if number == 0.0:
        raise ValueError(f"{name} must be a finite non-zero number (its sign is the sense); got 0")
    return number


def _point(name: str, value: object) -> tuple[float, float]:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a point (x, y) of finite numbers; got {value!r}"
        ) from None
    if array.shape != (2,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a point (x, y) of finite numbers; got {value!r}")
    return float(array[0]), float(array[1])


def _gauss_legendre(speed: Callable[[np.ndarray], np.ndarray], lo: float, hi: float) -> float:
    half = 0.5 * (hi - lo)
    return float(np.dot(_GL_WEIGHTS, speed(0.5 * (lo + hi) + half * _GL_NODES)) * half)


def _arc_length_knots(
    speed: Callable[[np.ndarray], np.ndarray], start: float, stop: float, max_width: float
) -> tuple[list[float], list[float]]:
    """Knots of [start, stop] and the arc length of each knot interval.

    Intervals are halved until the Gauss-Legendre rule on the interval agrees with the rule
    on its two halves to ``_TABLE_REL_TOL`` (relative to the whole length, pro rata); the
    halves are kept, so the evaluation-time rule on any sub-interval is accurate to ~1e-16.
    """
    n_initial = max(1, math.ceil((stop - start) / max_width))
    edges = np.linspace(start, stop, n_initial + 1)
    estimate = sum(_gauss_legendre(speed, a, b) for a, b in zip(edges[:-1], edges[1:], strict=True))
    density = _TABLE_REL_TOL * estimate / (stop - start)
    knots = [start]
    lengths: list[float] = []
    stack = [(float(a), float(b), 0) for a, b in zip(edges[-2::-1], edges[:0:-1], strict=True)]
    while stack:
        a, b, depth = stack.pop()
        mid = 0.5 * (a + b)
        whole = _gauss_legendre(speed, a, b)
        left = _gauss_legendre(speed, a, mid)
        right = _gauss_legendre(speed, mid, b)
        if abs(whole - (left + right)) <= density * (b - a) or depth >= _TABLE_MAX_DEPTH:
            knots += [mid, b]
            lengths += [left, right]
        else:
            stack.append((mid, b, depth + 1))
            stack.append((a, mid, depth + 1))
    knots[-1] = stop
    return knots, lengths


def _cumulative(lengths: Sequence[float]) -> np.ndarray:
    """Cumulative sums with compensated (Neumaier) summation, starting at 0."""
    out = np.empty(len(lengths) + 1)
    out[0] = 0.0
    total = 0.0
    compensation = 0.0
    for k, term in enumerate(lengths):
        t = total + term
        if abs(total) >= abs(term):
            compensation += (total - t) + term
        else:
            compensation += (term - t) + total
        total = t
        out[k + 1] = total + compensation
    return out


# ======================================================================= Python classes
@dataclass(frozen=True)
class _SegmentParts:
    """What a segment contributes to a blob; offsets in ``params`` are relative to ``data``."""

    code: int
    length: float
    params: tuple[float, ...]
    data: np.ndarray
    offset_params: tuple[int, ...] = ()


class Curve:
    """Common interface of every curve: arc-length evaluation and compilation.

    Subclasses are frozen dataclasses.  Evaluation methods accept a scalar or an array of
    arc lengths ``s`` (m) and follow the conventions of the module docstring.
    """

    def _segment_list(self) -> tuple[_Segment, ...]:
        raise NotImplementedError

    def _closing_tolerance(self) -> float:
        """Gap (m) and tangent turn (rad) within which the curve counts as closed."""
        return 1e-9

    @cached_property
    def _blob(self) -> np.ndarray:
        # Private and never handed out: compile() returns a copy.
        return _assemble(self._segment_list(), self._closing_tolerance())

    def compile(self) -> np.ndarray:
        """The float64 blob read by the numba functions (layout in the module docstring)."""
        return self._blob.copy()

    @property
    def length(self) -> float:
        """Total arc length (m)."""
        return float(self._blob[1])

    @property
    def closed(self) -> bool:
        """True when the end meets the start in position and tangent (s wraps around)."""
        return bool(self._blob[2] != 0.0)

    @property
    def breakpoints(self) -> np.ndarray:
        """Arc lengths (m) of the joins between segments, where the curvature may jump."""
        n = int(self._blob[0])
        starts = self._blob[HEADER_SIZE + 1 : HEADER_SIZE + n * RECORD_SIZE : RECORD_SIZE]
        return np.array(starts[1:], dtype=float)

    def _evaluate(self, s: object) -> tuple[np.ndarray, tuple[int, ...]]:
        s_array = np.asarray(s, dtype=float)
        flat = np.ascontiguousarray(s_array.ravel())
        out = np.empty((flat.size, 5))
        _curve_eval_many(self._blob, flat, out)
        return out, s_array.shape

    def position(self, s: object) -> np.ndarray:
        """Point C(s), shape ``s.shape + (2,)``."""
        out, shape = self._evaluate(s)
        return out[:, 0:2].reshape(shape + (2,))

    def tangent(self, s: object) -> np.ndarray:
        """Unit tangent t = dC/ds, shape ``s.shape + (2,)``."""
        out, shape = self._evaluate(s)
        return out[:, 2:4].reshape(shape + (2,))

    def normal(self, s: object) -> np.ndarray:
        """Left unit normal n = (-t_y, t_x), shape ``s.shape + (2,)``."""
        out, shape = self._evaluate(s)
        return np.stack([-out[:, 3], out[:, 2]], axis=-1).reshape(shape + (2,))

    def curvature(self, s: object) -> np.ndarray | float:
        """Signed curvature (1/m, positive counter-clockwise), shape ``s.shape``."""
        out, shape = self._evaluate(s)
        kappa = out[:, 4].reshape(shape)
        return float(kappa) if kappa.ndim == 0 else kappa

    def sample(self, n: int) -> np.ndarray:
        """``n`` points equally spaced in arc length from start to end, shape (n, 2)."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ValueError(f"n must be an integer >= 2; got {n!r}")
        return self.position(np.linspace(0.0, self.length, int(n)))


class _Segment(Curve):
    """A single segment; compiles as a composite of one."""

    def _segment_list(self) -> tuple[_Segment, ...]:
        return (self,)

    def _parts(self) -> _SegmentParts:
        raise NotImplementedError


def _assemble(segments: Sequence[_Segment], tolerance: float) -> np.ndarray:
    """Header, records and tables of ``segments``; closed if the end meets the start."""
    parts = [segment._parts() for segment in segments]
    n = len(parts)
    records = np.zeros((n, RECORD_SIZE))
    data_chunks = []
    offset = HEADER_SIZE + n * RECORD_SIZE
    s_start = 0.0
    for i, part in enumerate(parts):
        params = list(part.params) + [0.0] * (N_PARAMS - len(part.params))
        for k in part.offset_params:
            params[k] += offset
        records[i, 0] = part.code
        records[i, 1] = s_start
        records[i, 2] = part.length
        records[i, 3:] = params
        s_start += part.length
        data_chunks.append(part.data)
        offset += part.data.size
    header = np.array([float(n), s_start, 0.0])
    blob = np.concatenate([header, records.ravel(), *data_chunks]).astype(np.float64)
    x0, y0, tx0, ty0, _ = curve_eval(blob, 0.0)
    x1, y1, tx1, ty1, _ = curve_eval(blob, s_start)
    gap = math.hypot(x1 - x0, y1 - y0)
    turn = abs(math.atan2(tx1 * ty0 - ty1 * tx0, tx1 * tx0 + ty1 * ty0))
    if gap <= tolerance and turn <= tolerance:
        blob[2] = 1.0
    return blob


@dataclass(frozen=True)
class Line(_Segment):
    """Straight segment from ``start`` to ``end``.

    Parameters
    ----------
    start, end : (float, float)
        End points (m); they must differ.

    Examples
    --------
    >>> line = Line((0.0, 0.0), (3.0, 4.0))
    >>> line.length
    5.0
    >>> line.position(2.5).tolist(), line.tangent(0.0).tolist(), line.curvature(1.0)
    ([1.5, 2.0], [0.6, 0.8], 0.0)
    """

    start: tuple[float, float]
    end: tuple[float, float]

    def __post_init__(self) -> None:
        start = _point("start", self.start)
        end = _point("end", self.end)
        if math.hypot(end[0] - start[0], end[1] - start[1]) == 0.0:
            raise ValueError(f"end must differ from start (a line needs length > 0); got {end!r}")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)

    def _parts(self) -> _SegmentParts:
        dx = self.end[0] - self.start[0]
        dy = self.end[1] - self.start[1]
        length = math.hypot(dx, dy)
        params = (self.start[0], self.start[1], dx / length, dy / length)
        return _SegmentParts(LINE, length, params, np.empty(0))


@dataclass(frozen=True)
class CircularArc(_Segment):
    """Arc of a circle: the point at polar angle ``a`` is ``center + radius*(cos a, sin a)``.

    Parameters
    ----------
    center : (float, float)
        Centre (m).
    radius : float
        Radius (m), > 0.
    start_angle : float
        Polar angle of the start point (rad).
    sweep : float
        Signed angle swept (rad), non-zero: positive counter-clockwise (curvature +1/r),
        negative clockwise (curvature -1/r).  ``|sweep| = 2*pi`` gives a closed circle.

    Examples
    --------
    >>> import numpy as np
    >>> arc = CircularArc((0.0, 0.0), 0.5, 0.0, np.pi)
    >>> round(arc.length, 9), arc.curvature(0.3)
    (1.570796327, 2.0)
    >>> np.round(arc.position(arc.length), 12).tolist()
    [-0.5, 0.0]
    """

    center: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point("center", self.center))
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "start_angle", _finite("start_angle", self.start_angle))
        object.__setattr__(self, "sweep", _nonzero("sweep", self.sweep))

    def _parts(self) -> _SegmentParts:
        direction = 1.0 if self.sweep > 0.0 else -1.0
        params = (self.center[0], self.center[1], self.radius, self.start_angle, direction)
        return _SegmentParts(CIRCULAR_ARC, self.radius * abs(self.sweep), params, np.empty(0))


@dataclass(frozen=True)
class EllipticalArc(_Segment):
    """Arc of an axis-aligned ellipse.

    The point at parametric angle ``u`` is ``center + (semi_axis_x*cos u, semi_axis_y*sin u)``;
    the arc runs from ``u = start_param`` to ``u = start_param + sweep``.  The arc length
    has no closed form: a knot table of cumulative lengths is built at construction and
    ``s`` is inverted by Newton iterations (accurate to ~1e-13 m at decimetre scale).

    Parameters
    ----------
    center : (float, float)
        Centre (m).
    semi_axis_x, semi_axis_y : float
        Semi axes along x and y (m), > 0.
    start_param : float
        Parametric angle of the start point (rad); not the polar angle unless the axes are
        equal.
    sweep : float
        Signed parametric angle swept (rad), non-zero; positive is counter-clockwise.

    Examples
    --------
    >>> import numpy as np
    >>> right_half = EllipticalArc((0.0, 0.0), 0.111, 0.148, np.pi / 2, -np.pi)
    >>> round(right_half.length, 9)
    0.408914605
    >>> np.round(right_half.position(right_half.length / 2), 12).tolist()
    [0.111, 0.0]
    >>> round(right_half.curvature(0.0), 6)  # -b / a**2 at the top, clockwise
    -12.012012
    """

    center: tuple[float, float]
    semi_axis_x: float
    semi_axis_y: float
    start_param: float
    sweep: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point("center", self.center))
        object.__setattr__(self, "semi_axis_x", _positive("semi_axis_x", self.semi_axis_x))
        object.__setattr__(self, "semi_axis_y", _positive("semi_axis_y", self.semi_axis_y))
        object.__setattr__(self, "start_param", _finite("start_param", self.start_param))
        object.__setattr__(self, "sweep", _nonzero("sweep", self.sweep))

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = self.semi_axis_x, self.semi_axis_y
        u0 = self.start_param
        direction = 1.0 if self.sweep > 0.0 else -1.0

        def speed(v: np.ndarray) -> np.ndarray:
            u = u0 + direction * v
            return np.hypot(a * np.sin(u), b * np.cos(u))

        knots, lengths = _arc_length_knots(speed, 0.0, abs(self.sweep), _ELLIPSE_MAX_WIDTH)
        knots_array = np.asarray(knots)
        return knots_array, _cumulative(lengths), speed(knots_array)

    def _parts(self) -> _SegmentParts:
        knots, cumulative, speeds = self._table
        direction = 1.0 if self.sweep > 0.0 else -1.0
        params = (
            float(knots.size),
            0.0,
            self.center[0],
            self.center[1],
            self.semi_axis_x,
            self.semi_axis_y,
            self.start_param,
            direction,
        )
        data = np.concatenate([knots, cumulative, speeds])
        return _SegmentParts(ELLIPTICAL_ARC, float(cumulative[-1]), params, data, (1,))


@dataclass(frozen=True)
class Spline(_Segment):
    """C2 cubic spline through ``points``, parametrized by chord length.

    Open splines use not-a-knot end conditions; ``closed=True`` joins the last point back to
    the first with a periodic spline (continuous position, tangent and curvature all round);
    do not repeat the first point (a repeated last point is dropped).  Position and its
    derivatives are those of the cubic pieces exactly; arc length uses the same knot table
    and Newton inversion as :class:`EllipticalArc`.

    Parameters
    ----------
    points : sequence of (float, float)
        At least 2 points (3 if closed), consecutive points distinct (m).
    closed : bool
        Close the curve periodically.

    Examples
    --------
    >>> import numpy as np
    >>> track = Spline([(0.0, 0.0), (1.0, 0.5), (2.0, 0.0), (3.0, -0.5)])
    >>> bool(np.allclose(track.position(0.0), (0.0, 0.0)))
    True
    >>> loop = Spline([(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)], closed=True)
    >>> loop.closed
    True
    """

    points: tuple[tuple[float, float], ...]
    closed: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.closed, bool | np.bool_):
            raise ValueError(f"closed must be True or False; got {self.closed!r}")
        try:
            array = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"points must be a sequence of (x, y) pairs of finite numbers; got {self.points!r}"
            ) from None
        if array.ndim != 2 or array.shape[1] != 2:
            raise ValueError(f"points must have shape (n, 2); got an array of shape {array.shape}")
        bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
        if bad.size:
            raise ValueError(f"points must be finite; point {bad[0]} is {array[bad[0]].tolist()}")
        if self.closed and array.shape[0] > 1 and np.array_equal(array[0], array[-1]):
            array = array[:-1]
        minimum = 3 if self.closed else 2
        if array.shape[0] < minimum:
            raise ValueError(
                f"points must hold at least {minimum} distinct points for "
                f"closed={bool(self.closed)}; got {array.shape[0]}"
            )
        loop = np.vstack([array, array[:1]]) if self.closed else array
        chords = np.hypot(*np.diff(loop, axis=0).T)
        repeated = np.flatnonzero(chords == 0.0)
        if repeated.size:
            i = int(repeated[0])
            raise ValueError(
                f"points must not repeat consecutively; point {(i + 1) % len(array)} equals "
                f"point {i}: {array[i].tolist()}"
            )
        object.__setattr__(self, "points", tuple((float(x), float(y)) for x, y in array))
        object.__setattr__(self, "closed", bool(self.closed))

    @cached_property
    def _pieces_and_table(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        array = np.asarray(self.points)
        loop = np.vstack([array, array[:1]]) if self.closed else array
        chords = np.hypot(*np.diff(loop, axis=0).T)
        tau = np.concatenate([[0.0], np.cumsum(chords)])
        from scipy.interpolate import CubicSpline  # only splines need it: keep import fast

        fit = CubicSpline(tau, loop, axis=0, bc_type="periodic" if self.closed else "not-a-knot")
        c = fit.c  # (4, n_pieces, 2), highest power first
        pieces = np.column_stack(
            [
                tau[:-1],
                c[3, :, 0],
                c[2, :, 0],
                c[1, :, 0],
                c[0, :, 0],
                c[3, :, 1],
                c[2, :, 1],
                c[1, :, 1],
                c[0, :, 1],
            ]
        )
        knots = [0.0]
        lengths: list[float] = []
        speeds = [float(np.hypot(pieces[0, 2], pieces[0, 6]))]
        owners: list[float] = []
        for k in range(pieces.shape[0]):
            v_start, x0, x1, x2, x3, y0, y1, y2, y3 = pieces[k]

            def speed(v: np.ndarray, v_start=v_start, x1=x1, x2=x2, x3=x3, y1=y1, y2=y2, y3=y3):
                h = v - v_start
                return np.hypot(x1 + h * (2 * x2 + 3 * h * x3), y1 + h * (2 * y2 + 3 * h * y3))

            piece_knots, piece_lengths = _arc_length_knots(
                speed, float(tau[k]), float(tau[k + 1]), 0.5 * float(chords[k])
            )
            knots += piece_knots[1:]
            lengths += piece_lengths
            speeds += speed(np.asarray(piece_knots[1:])).tolist()
            owners += [float(k)] * len(piece_lengths)
        owners.append(float(pieces.shape[0] - 1))
        return (
            pieces,
            np.asarray(knots),
            _cumulative(lengths),
            np.asarray(speeds),
            np.asarray(owners),
        )

    def _parts(self) -> _SegmentParts:
        pieces, knots, cumulative, speeds, owners = self._pieces_and_table
        n_knots = knots.size
        table = np.concatenate([knots, cumulative, speeds, owners])
        params = (float(n_knots), 0.0, float(pieces.shape[0]), float(table.size))
        data = np.concatenate([table, pieces.ravel()])
        return _SegmentParts(SPLINE, float(cumulative[-1]), params, data, (1, 3))


@dataclass(frozen=True)
class CompositePath(Curve):
    """Segments joined end to start into one arc-length parametrized path.

    Each segment keeps its exact geometry; consecutive segments must meet in position and
    tangent direction within ``tolerance`` (m for the gap, rad for the tangent turn).  The
    curvature may jump at the joins, whose arc lengths are :attr:`breakpoints`.  Nested
    composites are flattened.

    Parameters
    ----------
    segments : sequence of Line, CircularArc, EllipticalArc, Spline or CompositePath
        In order along the path.
    tolerance : float
        Largest gap (m) and tangent turn (rad) accepted at a join, > 0.

    Raises
    ------
    ValueError
        If a join is not position- or tangent-continuous; the message names the segment.

    Examples
    --------
    >>> import numpy as np
    >>> stadium = CompositePath([
    ...     Line((0.0, -1.0), (2.0, -1.0)),
    ...     CircularArc((2.0, 0.0), 1.0, -np.pi / 2, np.pi),
    ...     Line((2.0, 1.0), (0.0, 1.0)),
    ...     CircularArc((0.0, 0.0), 1.0, np.pi / 2, np.pi),
    ... ])
    >>> round(stadium.length, 9), stadium.closed
    (10.283185307, True)
    >>> stadium.curvature([1.0, 3.0]).tolist()
    [0.0, 1.0]
    """

    segments: tuple[Curve, ...]
    tolerance: float = 1e-9

    def __post_init__(self) -> None:
        tolerance = _positive("tolerance", self.tolerance)
        if isinstance(self.segments, Curve):
            raise ValueError("segments must be a sequence of curves; got a single curve")
        flat: list[_Segment] = []
        for i, segment in enumerate(self.segments):
            if isinstance(segment, CompositePath):
                flat.extend(segment._segment_list())
            elif isinstance(segment, _Segment):
                flat.append(segment)
            else:
                raise ValueError(
                    f"segments[{i}] must be a Line, CircularArc, EllipticalArc, Spline or "
                    f"CompositePath; got {type(segment).__name__}"
                )
        if not flat:
            raise ValueError("segments must hold at least one segment; got none")
        for i in range(len(flat) - 1):
            before, after = flat[i], flat[i + 1]
            end = before.position(before.length)
            end_tangent = before.tangent(before.length)
            start = after.position(0.0)
            start_tangent = after.tangent(0.0)
            gap = float(np.hypot(*(start - end)))
            if gap > tolerance:
                raise ValueError(
                    f"segment {i + 1} starts {gap:.3e} m away from the end of segment {i} "
                    f"(end {end.tolist()}, start {start.tolist()}); consecutive segments must "
                    f"meet within tolerance={tolerance:g} m"
                )
            cross = end_tangent[0] * start_tangent[1] - end_tangent[1] * start_tangent[0]
            dot = float(np.dot(end_tangent, start_tangent))
            turn = abs(math.atan2(cross, dot))
            if turn > tolerance:
                raise ValueError(
                    f"segment {i + 1} starts with a tangent turned {turn:.3e} rad from the end "
                    f"tangent of segment {i}; consecutive segments must be tangent-continuous "
                    f"within tolerance={tolerance:g} rad"
                )
        object.__setattr__(self, "segments", tuple(flat))
        object.__setattr__(self, "tolerance", tolerance)

    def _segment_list(self) -> tuple[_Segment, ...]:
        return self.segments  # type: ignore[return-value]

    def _closing_tolerance(self) -> float:
        return self.tolerance
