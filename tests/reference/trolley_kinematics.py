"""Independent solve of the trolley constraint equations on an elliptic track.

Conventions
-----------
SI units throughout (m, s, rad); angles counter-clockwise from +X. Gravity is
irrelevant (pure kinematics).

Geometry
--------
* Track (for both rollers): straight top run ``Y = +e_y`` for ``X <= 0``, the
  right half of the ellipse ``X^2/e_x^2 + Y^2/e_y^2 = 1`` (``X >= 0``), and the
  straight bottom run ``Y = -e_y`` for ``X <= 0``, with ``e_x = 0.111`` and
  ``e_y = 0.148``. A point on it is given by its arc length ``s``: ``s = X``
  on the top run (``s <= 0``), ``s`` is measured clockwise along the ellipse
  from its top ``(0, e_y)`` for ``0 <= s <= S_e`` (``S_e`` = half perimeter),
  and ``X = -(s - S_e)`` on the bottom run. On the ellipse
  ``(X, Y) = (e_x cos psi, e_y sin psi)`` with
  ``s(psi) = e_y [E(m) - E(psi | m)]``, ``m = 1 - e_x^2/e_y^2``
  (incomplete elliptic integral of the second kind,
  :func:`scipy.special.ellipeinc`), inverted by Newton's method.
* Chain path of the pin ``P_g``: straight top run ``Y = +r_g`` (``X <= 0``), the
  gear circle of radius ``r_g = 0.147`` about the origin traversed clockwise
  from its top, and the straight bottom run ``Y = -r_g``. The pin moves along
  it at ``v_g = 0.457`` m/s from ``P_g(0) = (-0.020, +0.147)`` towards +X.
* Trolley: front roller ``P_f`` and back roller ``P_b`` on the track with
  ``|P_b - P_f| = d2 + d3`` (``d2 = d3 = 0.065``); link point
  ``A1 = P_f + d2 u_w`` with ``u_w = (P_b - P_f)/|P_b - P_f|`` and
  ``theta_w = atan2(u_w)``; the link of length ``d1 = 0.100`` joins ``P_g`` to
  ``A1``: ``|A1 - P_g| = d1`` (Eq. 8), ``theta_g`` = angle of ``A1 - P_g``
  (Eq. 9).

The trolley is pulled: at ``t = 0`` the pin is ahead of (at larger X than)
``A1``, and the back roller is behind the front roller, so ``theta_w = pi`` and
``theta_g`` is just below ``pi``. The two unknown arc lengths ``(s_f, s_b)``
solve the two scalar constraints; they are found with
:func:`scipy.optimize.fsolve` (analytic Jacobian) by continuation in time
from ``t = 0`` (where the solution is in closed form) to ``t = 1.6`` s.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.optimize import fsolve
from scipy.special import ellipe, ellipeinc

E_X = 0.111
E_Y = 0.148
R_G = 0.147
V_G = 0.457
X_G0 = -0.020
D1 = 0.100
D2 = 0.065
D3 = 0.065
T_END = 1.6

_M = 1.0 - (E_X / E_Y) ** 2
_E_FULL = ellipe(_M)
S_ELLIPSE = 2.0 * E_Y * _E_FULL
"""Arc length of the half ellipse (from its top to its bottom), m."""


def _ellipse_arc(psi):
    """Arc length from the top of the ellipse to parametric angle ``psi``."""
    return E_Y * (_E_FULL - ellipeinc(psi, _M))


def _ellipse_psi(s):
    """Invert :func:`_ellipse_arc` for ``0 <= s <= S_ELLIPSE`` (Newton)."""
    psi = np.pi / 2 - np.pi * s / S_ELLIPSE
    for _ in range(60):
        ds = -E_Y * np.sqrt(1.0 - _M * np.sin(psi) ** 2)
        step = (_ellipse_arc(psi) - s) / ds
        psi -= step
        if abs(step) < 1e-16:
            break
    return psi


def track_point(s):
    """Position and unit tangent (direction of increasing ``s``) on the track.

    Parameters
    ----------
    s : float
        Arc length along the composite track, m (``s = 0`` at ``(0, e_y)``).

    Returns
    -------
    tuple of ndarray
        ``(point, tangent)``, each of shape (2,).
    """
    if s <= 0.0:
        return np.array([s, E_Y]), np.array([1.0, 0.0])
    if s >= S_ELLIPSE:
        return np.array([-(s - S_ELLIPSE), -E_Y]), np.array([-1.0, 0.0])
    psi = _ellipse_psi(s)
    point = np.array([E_X * np.cos(psi), E_Y * np.sin(psi)])
    tan = np.array([E_X * np.sin(psi), -E_Y * np.cos(psi)])  # -d/dpsi: clockwise
    return point, tan / np.hypot(*tan)


def pin_position(t):
    """Position of the chain pin ``P_g`` at time ``t`` (scalar, s), m."""
    sigma = V_G * t
    x = X_G0 + sigma
    if x <= 0.0:
        return np.array([x, R_G])
    a = x / R_G  # angle travelled clockwise on the gear from its top
    if a <= np.pi:
        return R_G * np.array([np.sin(a), np.cos(a)])
    return np.array([-(x - np.pi * R_G), -R_G])


def _residual_and_jacobian(s, pg):
    pf, tf = track_point(s[0])
    pb, tb = track_point(s[1])
    dvec = pb - pf
    rho = np.hypot(*dvec)
    u = dvec / rho
    a1 = pf + D2 * u
    lvec = a1 - pg
    lam = np.hypot(*lvec)
    w = lvec / lam
    res = np.array([rho - (D2 + D3), lam - D1])
    # d a1 / d s_f and d a1 / d s_b
    da_f = tf - (D2 / rho) * (tf - u * (u @ tf))
    da_b = (D2 / rho) * (tb - u * (u @ tb))
    jac = np.array([[-(u @ tf), u @ tb], [w @ da_f, w @ da_b]])
    return res, jac


def _solve_at(t, guess):
    pg = pin_position(t)
    s, _info, ier, msg = fsolve(
        lambda x: _residual_and_jacobian(x, pg)[0],
        guess,
        fprime=lambda x: _residual_and_jacobian(x, pg)[1],
        xtol=1e-12,
        full_output=True,
    )
    for _ in range(8):  # polish with plain Newton steps
        res, jac = _residual_and_jacobian(s, pg)
        if np.max(np.abs(res)) < 1e-15:
            break
        s = s - np.linalg.solve(jac, res)
    res, _ = _residual_and_jacobian(s, pg)
    if np.max(np.abs(res)) > 1e-13:
        raise RuntimeError(f"trolley constraints not solved at t={t}: {msg} (ier={ier})")
    return s


def _initial():
    """Closed-form solution at ``t = 0`` (all on the straight top run)."""
    pg = pin_position(0.0)
    a1x = pg[0] - np.sqrt(D1**2 - (E_Y - R_G) ** 2)
    sf = a1x + D2
    return np.array([sf, sf - (D2 + D3)])


_DT = 1e-3


@lru_cache(maxsize=1)
def _grid():
    ts = np.linspace(0.0, T_END, int(round(T_END / _DT)) + 1)
    sols = np.empty((ts.size, 2))
    sols[0] = _initial()
    for i in range(1, ts.size):
        guess = sols[i - 1] if i == 1 else 2.0 * sols[i - 1] - sols[i - 2]
        sols[i] = _solve_at(ts[i], guess)
    return ts, sols


def arc_lengths(t):
    """Arc lengths ``(s_f, s_b)`` of the front and back rollers at time ``t`` (scalar).

    Uses the continuation grid solution nearest to ``t`` as the starting guess.
    """
    if not (0.0 <= t <= T_END):
        raise ValueError("t must lie in [0, 1.6] s")
    ts, sols = _grid()
    i = int(round(t / _DT))
    if t == ts[i]:
        return sols[i].copy()
    return _solve_at(t, sols[i])


def solve(t):
    """Trolley configuration at time(s) ``t``.

    Parameters
    ----------
    t : float or array_like
        Time(s) in s, within ``[0, 1.6]``.

    Returns
    -------
    dict
        ``P_g``, ``P_f``, ``P_b``, ``A1``: positions, m, shape ``(2,)`` for scalar
        ``t`` or ``(n, 2)``; ``theta_w`` (angle of ``P_b - P_f``) and ``theta_g``
        (angle of ``A1 - P_g``), rad in ``(-pi, pi]``, scalar or ``(n,)``; and
        ``s_f``, ``s_b`` the roller arc lengths along the track, m.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    out = {k: [] for k in ("P_g", "P_f", "P_b", "A1", "theta_w", "theta_g", "s_f", "s_b")}
    for ti in tt:
        sf, sb = arc_lengths(float(ti))
        pg = pin_position(float(ti))
        pf = track_point(sf)[0]
        pb = track_point(sb)[0]
        u = (pb - pf) / np.hypot(*(pb - pf))
        a1 = pf + D2 * u
        out["P_g"].append(pg)
        out["P_f"].append(pf)
        out["P_b"].append(pb)
        out["A1"].append(a1)
        out["theta_w"].append(np.arctan2(u[1], u[0]))
        out["theta_g"].append(np.arctan2(a1[1] - pg[1], a1[0] - pg[0]))
        out["s_f"].append(sf)
        out["s_b"].append(sb)
    res = {k: np.array(v) for k, v in out.items()}
    if np.ndim(t) == 0:
        res = {k: v[0] for k, v in res.items()}
    return res
