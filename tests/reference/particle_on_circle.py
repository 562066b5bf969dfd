"""Departure of a particle sliding on the outside of a frictionless circle.

Conventions
-----------
SI units throughout; gravity ``g`` acts along -Y. The circle of radius ``R``
is centred at the origin; the particle slides on its outside. The polar
position angle ``theta`` is measured from the top of the circle (the +Y axis),
positive in the direction of sliding (clockwise seen from +Z when sliding
towards +X); it is *not* the counter-clockwise-from-+X angle used elsewhere.
The position is ``R (sin theta, cos theta)``.

Energy conservation gives ``v^2 = v0^2 + 2 g R (cos theta0 - cos theta)``; the
normal force per unit mass, ``g cos theta - v^2 / R``, vanishes at

``cos theta_d = (v0^2 / (g R) + 2 cos theta0) / 3``.

The departure time is ``t_d = int_{theta0}^{theta_d} R dtheta / v(theta)``,
evaluated with :func:`scipy.integrate.quad` after the substitution
``theta = theta0 + u^2``, which removes the integrable ``1/sqrt`` singularity
when ``v0 = 0``.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad


def departure_angle(radius, theta0, v0=0.0, g=9.81):
    """Angle from the top at which the particle leaves the surface, rad.

    Parameters
    ----------
    radius : float
        Radius of the circle, m.
    theta0 : float
        Initial angle from the top, rad (``0 <= theta0 < pi/2``).
    v0 : float, optional
        Initial speed (tangential, in the sliding direction), m/s.
    g : float, optional
        Gravitational acceleration, m/s^2.

    Returns
    -------
    float
        ``arccos((v0^2/(g R) + 2 cos theta0) / 3)``, or ``theta0`` if the normal
        force is already non-positive at release.
    """
    c = (v0**2 / (g * radius) + 2.0 * np.cos(theta0)) / 3.0
    if c >= np.cos(theta0):
        return float(theta0)
    return float(np.arccos(c))


def departure(radius, theta0, v0=0.0, g=9.81):
    """Exact departure angle and departure time.

    Parameters
    ----------
    radius : float
        Radius of the circle, m.
    theta0 : float
        Initial angle from the top, rad (``0 <= theta0 < pi/2``).
    v0 : float, optional
        Initial speed (tangential, in the sliding direction), m/s (``>= 0``).
    g : float, optional
        Gravitational acceleration, m/s^2.

    Returns
    -------
    tuple of float
        ``(theta_depart, t_depart)`` in rad (from the top) and s.

    Raises
    ------
    ValueError
        If ``v0 = 0`` and ``theta0 = 0`` (the particle rests at the unstable
        equilibrium at the top and never departs), or arguments are out of range.
    """
    if radius <= 0 or g <= 0 or v0 < 0 or not (0.0 <= theta0 < np.pi / 2):
        raise ValueError("need radius > 0, g > 0, v0 >= 0, 0 <= theta0 < pi/2")
    if v0 == 0.0 and theta0 == 0.0:
        raise ValueError("a particle at rest at the top never departs")
    theta_d = departure_angle(radius, theta0, v0, g)
    if theta_d == theta0:
        return theta_d, 0.0

    def integrand(u):
        # R dtheta / v with theta = theta0 + u^2, dtheta = 2 u du, and
        # cos(theta0) - cos(theta) = 2 sin(theta0 + u^2/2) sin(u^2/2), written as
        # u^2 sin(theta0 + u^2/2) sinc(u^2/2) to avoid cancellation; divided by u.
        b = 0.5 * u * u
        s = np.sinc(b / np.pi)  # sin(b)/b
        q = 2.0 * g * radius * np.sin(theta0 + b) * s
        if u == 0.0:
            return 2.0 * radius / np.sqrt(q) if v0 == 0.0 else 0.0
        return 2.0 * radius / np.sqrt((v0 / u) ** 2 + q)

    upper = np.sqrt(theta_d - theta0)
    t_d, _err = quad(integrand, 0.0, upper, epsabs=1e-13, epsrel=1e-13, limit=200)
    return theta_d, float(t_d)
