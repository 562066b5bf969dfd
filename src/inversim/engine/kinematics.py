"""Planar kinematics primitives shared by every constraint and force kind (numba).

Conventions
-----------
Each moving body ``i`` owns three absolute coordinates ``q[3i:3i+3] = (x, y, theta)``: the
position of its centre of mass in the ground frame and the angle of its body frame, counter-
clockwise from ground +X.  Ground has index ``-1`` and no coordinates.  A point fixed in a body
is given by its body-frame coordinates ``(u, v)`` relative to the centre of mass, so the mass
matrix is diagonal.  ``perp(a) = (-a_y, a_x)`` is the counter-clockwise quarter turn.
"""

from __future__ import annotations

import math

from .jit import kernel


@kernel(inline=True)
def rotate(theta, u, v):
    """Body-frame vector ``(u, v)`` expressed in ground: ``R(theta) (u, v)``."""
    c = math.cos(theta)
    s = math.sin(theta)
    return c * u - s * v, s * u + c * v


@kernel(inline=True)
def body_frame(q, frames, b):
    """``(cos theta_b, sin theta_b)`` of body ``b`` (``b >= 0``), memoized in ``frames[b]``
    as ``(theta, cos, sin)``: the kinds of one right-hand side use a body's angle several
    times, and its sine and cosine are the dearest part of a row.  The memo is keyed on the
    angle itself, so it can never be stale (``frames`` starts as NaN)."""
    theta = q[3 * b + 2]
    if frames[b, 0] != theta:
        frames[b, 0] = theta
        frames[b, 1] = math.cos(theta)
        frames[b, 2] = math.sin(theta)
    return frames[b, 1], frames[b, 2]


@kernel(inline=True)
def body_rotate(q, frames, b, u, v):
    """Body-frame vector ``(u, v)`` of body ``b`` (``b >= 0``) expressed in ground."""
    c, s = body_frame(q, frames, b)
    return c * u - s * v, s * u + c * v


@kernel(inline=True)
def point(q, qd, frames, b, u, v):
    """Ground position, velocity and lever arm of the body point ``(u, v)`` of body ``b``.

    Returns ``(px, py, vx, vy, rx, ry, omega)`` where ``r = R(theta)(u, v)`` is the arm from the
    centre of mass.  For ground, ``(u, v)`` already is the ground position.  ``frames`` is the
    memo of :func:`body_frame`.
    """
    if b < 0:
        return u, v, 0.0, 0.0, 0.0, 0.0, 0.0
    k = 3 * b
    rx, ry = body_rotate(q, frames, b, u, v)
    w = qd[k + 2]
    return q[k] + rx, q[k + 1] + ry, qd[k] - w * ry, qd[k + 1] + w * rx, rx, ry, w


@kernel(inline=True)
def set_row(jac, rows_body, r, slot, b, cx, cy, ct):
    """Write the Jacobian coefficients of body ``b`` into row ``r``, slot 0 or 1."""
    rows_body[r, slot] = b
    o = 3 * slot
    jac[r, o] = cx
    jac[r, o + 1] = cy
    jac[r, o + 2] = ct
