"""Minimal-coordinate double pendulum of two uniform rigid bars.

Conventions
-----------
SI units throughout. Gravity ``g`` acts along -Y. Angles are in radians,
counter-clockwise from +X. The absolute angle ``theta_i`` of bar *i* is the
angle of the unit vector pointing from the bar's top joint to its bottom joint
(hanging straight down is ``-pi/2``). Bar 1 is pinned to the ground at the
origin; its bottom end is pinned to the top end of bar 2. Each bar is uniform:
its centre of mass is at mid-length and ``I_i`` is its centroidal moment of
inertia.

Optional viscous joint friction: ``c1`` acts at the pivot on the absolute angle
of bar 1 (torque ``-c1 theta1'`` on bar 1); ``c2`` acts at the middle joint on
the relative angle (torque ``-c2 (theta2' - theta1')`` on bar 2 and the
opposite torque on bar 1).

The equations of motion are derived with :mod:`sympy.physics.mechanics`
(Kane's method), lambdified, and integrated with
``scipy.integrate.solve_ivp(method="DOP853", rtol=1e-12, atol=1e-12)``.
The pivot reaction (force exerted by the ground on bar 1) follows from
Newton's law for the whole system, ``F = sum_i m_i a_ci - sum_i m_i g`` with
``g = (0, -g)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.physics import mechanics as me

_PARAM_NAMES = ("L1", "L2", "m1", "m2", "I1", "I2", "c1", "c2", "g")


@lru_cache(maxsize=1)
def _derive():
    """Derive and lambdify the equations of motion (cached)."""
    q1, q2 = me.dynamicsymbols("q1 q2")
    u1, u2 = me.dynamicsymbols("u1 u2")
    ud1, ud2 = sp.symbols("ud1 ud2")
    L1, L2, m1, m2, I1, I2, c1, c2, g = sp.symbols(" ".join(_PARAM_NAMES), real=True)

    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (q1, N.z))
    B = N.orientnew("B", "Axis", (q2, N.z))
    A.set_ang_vel(N, u1 * N.z)
    B.set_ang_vel(N, u2 * N.z)

    O = me.Point("O")
    O.set_vel(N, 0)
    G1 = O.locatenew("G1", L1 / 2 * A.x)
    P1 = O.locatenew("P1", L1 * A.x)
    G2 = P1.locatenew("G2", L2 / 2 * B.x)
    P2 = P1.locatenew("P2", L2 * B.x)
    for p in (G1, P1, G2, P2):
        p.set_vel(N, p.pos_from(O).dt(N).subs({q1.diff(): u1, q2.diff(): u2}))

    bar1 = me.RigidBody("bar1", G1, A, m1, (me.inertia(A, 0, 0, I1), G1))
    bar2 = me.RigidBody("bar2", G2, B, m2, (me.inertia(B, 0, 0, I2), G2))
    loads = [
        (G1, -m1 * g * N.y),
        (G2, -m2 * g * N.y),
        (A, (-c1 * u1 + c2 * (u2 - u1)) * N.z),
        (B, -c2 * (u2 - u1) * N.z),
    ]
    km = me.KanesMethod(N, q_ind=[q1, q2], u_ind=[u1, u2], kd_eqs=[q1.diff() - u1, q2.diff() - u2])
    fr, frstar = km.kanes_equations([bar1, bar2], loads)
    mass = km.mass_matrix
    forcing = km.forcing

    qs = sp.symbols("th1 th2")
    us = sp.symbols("om1 om2")
    sub = {q1: qs[0], q2: qs[1], u1: us[0], u2: us[1]}
    params = (L1, L2, m1, m2, I1, I2, c1, c2, g)
    args = (*qs, *us, *params)
    mass_f = sp.lambdify(args, me.msubs(mass, sub), "numpy")
    forcing_f = sp.lambdify(args, me.msubs(forcing, sub), "numpy")

    # Centre-of-mass accelerations in terms of (q, u, u') for the reaction.
    acc_sub = {u1.diff(): ud1, u2.diff(): ud2, q1.diff(): u1, q2.diff(): u2}
    acc = []
    for p in (G1, G2):
        a = p.acc(N).subs(acc_sub)
        acc.append([me.msubs(a.dot(N.x), sub), me.msubs(a.dot(N.y), sub)])
    acc_f = sp.lambdify((*args, ud1, ud2), sp.Matrix(acc), "numpy")

    pos = []
    for p in (P1, P2):
        r = p.pos_from(O)
        pos.append([me.msubs(r.dot(N.x), sub), me.msubs(r.dot(N.y), sub)])
    pos_f = sp.lambdify(args, sp.Matrix(pos), "numpy")

    vel_sub = {q1.diff(): u1, q2.diff(): u2}
    kinetic = me.msubs((bar1.kinetic_energy(N) + bar2.kinetic_energy(N)).subs(vel_sub), sub)
    potential = me.msubs(m1 * g * G1.pos_from(O).dot(N.y) + m2 * g * G2.pos_from(O).dot(N.y), sub)
    energy_f = sp.lambdify(args, kinetic + potential, "numpy")
    return mass_f, forcing_f, acc_f, pos_f, energy_f


def _param_tuple(params):
    p = dict(params)
    p.setdefault("I1", p["m1"] * p["L1"] ** 2 / 12.0)
    p.setdefault("I2", p["m2"] * p["L2"] ** 2 / 12.0)
    p.setdefault("c1", 0.0)
    p.setdefault("c2", 0.0)
    p.setdefault("g", 9.81)
    return tuple(float(p[k]) for k in _PARAM_NAMES)


def energy(params, theta, omega):
    """Total mechanical energy ``T + V`` in J (``V = 0`` at ``y = 0``).

    Parameters
    ----------
    params : dict
        See :func:`simulate`.
    theta, omega : array_like, shape (..., 2)
        Absolute angles (rad) and angular rates (rad/s) of bars 1 and 2.
    """
    th = np.asarray(theta, dtype=float)
    om = np.asarray(omega, dtype=float)
    return _derive()[4](th[..., 0], th[..., 1], om[..., 0], om[..., 1], *_param_tuple(params))


def simulate(params, theta0, omega0, t_eval):
    """Integrate the double pendulum and sample it at ``t_eval``.

    Parameters
    ----------
    params : dict
        ``L1``, ``L2`` bar lengths (m); ``m1``, ``m2`` masses (kg); optional
        ``I1``, ``I2`` centroidal inertias (kg m^2, default ``m L^2 / 12``);
        optional ``c1``, ``c2`` viscous joint friction (N m s/rad, default 0);
        optional ``g`` (m/s^2, default 9.81).
    theta0 : sequence of 2 float
        Initial absolute angles of bars 1 and 2 (rad, counter-clockwise from
        +X, from top joint to bottom joint).
    omega0 : sequence of 2 float
        Initial angular rates (rad/s).
    t_eval : array_like
        Increasing sample times (s), starting at or after ``t = 0``.

    Returns
    -------
    dict
        ``t`` (n,); ``theta`` (n, 2) absolute angles, rad; ``omega`` (n, 2),
        rad/s; ``alpha`` (n, 2) angular accelerations, rad/s^2; ``tip1``,
        ``tip2`` (n, 2) bottom ends of bars 1 and 2, m; ``reaction`` (n, 2)
        force exerted by the ground on bar 1 at the pivot, N; ``energy`` (n,)
        total mechanical energy, J.
    """
    mass_f, forcing_f, acc_f, pos_f, energy_f = _derive()
    p = _param_tuple(params)
    t = np.atleast_1d(np.asarray(t_eval, dtype=float))

    def alpha(y):
        m = np.asarray(mass_f(*y, *p), dtype=float)
        f = np.asarray(forcing_f(*y, *p), dtype=float).ravel()
        return np.linalg.solve(m, f)

    def rhs(_t, y):
        return np.concatenate([y[2:], alpha(y)])

    y0 = np.concatenate([np.asarray(theta0, float), np.asarray(omega0, float)])
    sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    if not sol.success:
        raise RuntimeError(sol.message)
    y = sol.y.T
    al = np.array([alpha(yi) for yi in y])
    masses = np.array([p[2], p[3]])
    gvec = np.array([0.0, -p[8]])
    reaction = np.empty((t.size, 2))
    tip1 = np.empty((t.size, 2))
    tip2 = np.empty((t.size, 2))
    for n, (yi, ai) in enumerate(zip(y, al, strict=True)):
        ac = np.asarray(acc_f(*yi, *p, *ai), dtype=float)  # (2 bodies, 2)
        reaction[n] = masses @ ac - masses.sum() * gvec
        r = np.asarray(pos_f(*yi, *p), dtype=float)
        tip1[n], tip2[n] = r[0], r[1]
    return {
        "t": t,
        "theta": y[:, :2],
        "omega": y[:, 2:],
        "alpha": al,
        "tip1": tip1,
        "tip2": tip2,
        "reaction": reaction,
        "energy": np.asarray(energy_f(y[:, 0], y[:, 1], y[:, 2], y[:, 3], *p), dtype=float)
        * np.ones(t.size),
    }
