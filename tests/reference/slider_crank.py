"""Closed-form kinematics and driving torque of an in-line slider-crank.

Conventions
-----------
SI units throughout; gravity ``g`` acts along -Y. Angles are in radians,
counter-clockwise from +X. The crank (radius ``r``) turns about the origin
``O``; its pin is ``B = r (cos theta, sin theta)``. The slider ``C`` moves on
the X axis (the line through the crank centre), at

``x = r cos theta + sqrt(l^2 - r^2 sin^2 theta)``

(the branch with the slider on the +X side of the crank centre), where ``l > r``
is the rod length. The crank turns at a constant rate,
``theta(t) = omega t + theta0``. The rod angle ``phi`` is the angle of the
vector from ``B`` to ``C``: ``sin phi = -(r/l) sin theta``,
``cos phi = sqrt(l^2 - r^2 sin^2 theta) / l > 0``.

All kinematic functions take ``t`` (s, scalar or array) and return arrays of
the same shape.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp


def _check(r, l):
    if not (r > 0 and l > r):
        raise ValueError("need 0 < r < l")


def crank_angle(t, omega, theta0=0.0):
    """Crank angle ``theta = omega t + theta0``, rad."""
    return omega * np.asarray(t, dtype=float) + theta0


def _sdc(t, r, l, omega, theta0):
    _check(r, l)
    th = crank_angle(t, omega, theta0)
    s = np.sin(th)
    c = np.cos(th)
    d = np.sqrt(l**2 - (r * s) ** 2)
    return s, c, d


def slider_position(t, r, l, omega, theta0=0.0):
    """Slider position ``x = r cos theta + sqrt(l^2 - r^2 sin^2 theta)``, m."""
    s, c, d = _sdc(t, r, l, omega, theta0)
    return r * c + d


def slider_velocity(t, r, l, omega, theta0=0.0):
    """Exact slider velocity ``dx/dt = -r w s - r^2 w s c / D``, m/s (``D = sqrt(l^2 - r^2 s^2)``)."""
    s, c, d = _sdc(t, r, l, omega, theta0)
    return -r * omega * s - r**2 * omega * s * c / d


def slider_acceleration(t, r, l, omega, theta0=0.0):
    """Exact slider acceleration, m/s^2.

    ``d2x/dt2 = -r w^2 c - r^2 w^2 [(c^2 - s^2)/D + r^2 s^2 c^2 / D^3]``.
    """
    s, c, d = _sdc(t, r, l, omega, theta0)
    return -r * omega**2 * c - r**2 * omega**2 * ((c**2 - s**2) / d + r**2 * s**2 * c**2 / d**3)


def rod_angle(t, r, l, omega, theta0=0.0):
    """Rod angle ``phi = -asin(r sin theta / l)`` (from crank pin to slider), rad."""
    s, c, d = _sdc(t, r, l, omega, theta0)
    return np.arctan2(-r * s, d)


def rod_rate(t, r, l, omega, theta0=0.0):
    """Rod angular rate ``dphi/dt = -r w c / D``, rad/s."""
    s, c, d = _sdc(t, r, l, omega, theta0)
    return -r * omega * c / d


def rod_acceleration(t, r, l, omega, theta0=0.0):
    """Rod angular acceleration ``d2phi/dt2 = r w^2 s / D - r^3 w^2 s c^2 / D^3``, rad/s^2."""
    s, c, d = _sdc(t, r, l, omega, theta0)
    return r * omega**2 * s / d - r**3 * omega**2 * s * c**2 / d**3


def kinematics(t, r, l, omega, theta0=0.0):
    """All closed-form kinematic quantities at times ``t``.

    Parameters
    ----------
    t : float or array_like
        Time, s.
    r, l : float
        Crank radius and rod length, m (``0 < r < l``).
    omega : float
        Constant crank rate, rad/s.
    theta0 : float, optional
        Crank angle at ``t = 0``, rad.

    Returns
    -------
    dict
        ``theta``, ``x``, ``x_dot``, ``x_ddot``, ``phi``, ``phi_dot``,
        ``phi_ddot`` and the crank-pin position ``pin`` (shape ``(..., 2)``).
    """
    th = crank_angle(t, omega, theta0)
    return {
        "theta": th,
        "x": slider_position(t, r, l, omega, theta0),
        "x_dot": slider_velocity(t, r, l, omega, theta0),
        "x_ddot": slider_acceleration(t, r, l, omega, theta0),
        "phi": rod_angle(t, r, l, omega, theta0),
        "phi_dot": rod_rate(t, r, l, omega, theta0),
        "phi_ddot": rod_acceleration(t, r, l, omega, theta0),
        "pin": r * np.stack([np.cos(th), np.sin(th)], axis=-1),
    }


@lru_cache(maxsize=1)
def _power_balance():
    """Symbolic ``tau = (dT/dt + dV/dt) / omega`` in the single coordinate theta."""
    t, r, l, w, th0, m1, m2, m3, i1, i2, g = sp.symbols(
        "t r l omega theta0 m1 m2 m3 I1 I2 g", real=True
    )
    th = w * t + th0
    pin = sp.Matrix([r * sp.cos(th), r * sp.sin(th)])
    slider = sp.Matrix([r * sp.cos(th) + sp.sqrt(l**2 - r**2 * sp.sin(th) ** 2), 0])
    g1 = pin / 2
    g2 = (pin + slider) / 2
    rod = slider - pin
    phi = sp.atan2(rod[1], rod[0])

    def sq(v):
        return (v.T * v)[0, 0]

    kinetic = (
        sp.Rational(1, 2) * m1 * sq(g1.diff(t))
        + sp.Rational(1, 2) * i1 * th.diff(t) ** 2
        + sp.Rational(1, 2) * m2 * sq(g2.diff(t))
        + sp.Rational(1, 2) * i2 * phi.diff(t) ** 2
        + sp.Rational(1, 2) * m3 * sq(slider.diff(t))
    )
    potential = g * (m1 * g1[1] + m2 * g2[1] + m3 * slider[1])
    tau = (kinetic.diff(t) + potential.diff(t)) / w
    args = (t, r, l, w, th0, m1, m2, m3, i1, i2, g)
    return sp.lambdify(args, tau, "numpy"), sp.lambdify(args, kinetic, "numpy")


def driving_torque_virtual_work(
    r, l, omega, m1, m2, m3, theta0=0.0, I1=None, I2=None, g=9.81, gravity=True
):
    """Crank torque needed to keep the crank at constant speed (power balance).

    The torque is computed independently of any multibody formulation from the
    power balance ``tau omega = dT/dt + dV/dt``, with the kinetic energy ``T``
    and potential ``V`` written in the single coordinate ``theta(t) = omega t +
    theta0`` and differentiated symbolically with sympy (no Lagrange
    multipliers). There is no friction.

    Parameters
    ----------
    r, l : float
        Crank radius and rod length, m (``0 < r < l``).
    omega : float
        Constant crank rate, rad/s (non-zero).
    m1 : float
        Mass of the crank, a uniform bar from ``O`` to the pin, kg.
    m2 : float
        Mass of the connecting rod, a uniform bar from the pin to the slider, kg.
    m3 : float
        Mass of the slider (a point mass at ``C``), kg.
    theta0 : float, optional
        Crank angle at ``t = 0``, rad.
    I1, I2 : float, optional
        Centroidal moments of inertia of crank and rod, kg m^2 (default
        ``m1 r^2 / 12`` and ``m2 l^2 / 12``).
    g : float, optional
        Gravitational acceleration along -Y, m/s^2.
    gravity : bool, optional
        Include gravity (default True).

    Returns
    -------
    callable
        ``tau(t)``: the torque applied by the ground on the crank, N m
        (counter-clockwise positive), for ``t`` in s (scalar or array).
    """
    _check(r, l)
    if omega == 0:
        raise ValueError("omega must be non-zero")
    I1 = m1 * r**2 / 12.0 if I1 is None else I1
    I2 = m2 * l**2 / 12.0 if I2 is None else I2
    gg = g if gravity else 0.0
    tau_f, _ = _power_balance()
    p = (r, l, omega, theta0, m1, m2, m3, I1, I2, gg)

    def tau(t):
        t = np.asarray(t, dtype=float)
        return np.asarray(tau_f(t, *p), dtype=float) * np.ones_like(t)

    return tau


def kinetic_energy(r, l, omega, m1, m2, m3, theta0=0.0, I1=None, I2=None):
    """Kinetic energy ``T(t)`` of the mechanism at constant crank speed, J.

    Parameters are as in :func:`driving_torque_virtual_work`; returns a callable of ``t``.
    """
    _check(r, l)
    I1 = m1 * r**2 / 12.0 if I1 is None else I1
    I2 = m2 * l**2 / 12.0 if I2 is None else I2
    _, ke_f = _power_balance()
    p = (r, l, omega, theta0, m1, m2, m3, I1, I2, 0.0)

    def ke(t):
        t = np.asarray(t, dtype=float)
        return np.asarray(ke_f(t, *p), dtype=float) * np.ones_like(t)

    return ke
