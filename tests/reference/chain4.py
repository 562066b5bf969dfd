"""Independent minimal-coordinate reference for the ``chain4`` benchmark.

Conventions
-----------
SI units throughout. The plane is X-Y with gravity ``g = 9.81 m/s^2`` along
-Y. Angles are in radians, measured counter-clockwise from +X. The absolute
angle ``phi_i`` of bar *i* is the angle of the unit vector pointing from the
bar's top joint to its bottom joint (hanging straight down is ``-pi/2``).

Model
-----
A support point ``S(t) = R (cos(pi/2 - w t), sin(pi/2 - w t))`` moves
clockwise on a circle of radius ``R = 0.147`` m with ``w = 0.457 / 0.147``
rad/s. Four uniform slender bars hang in series from ``S`` by revolute joints
(joint 0 joins ``S`` to the top of bar 1; joint *i* joins the bottom of bar *i*
to the top of bar *i+1*). Every joint carries a linear rotational
spring-damper (``k = 0.5`` N m/rad, ``c = 0.01`` N m s/rad) acting on the
relative angle ``phi_{i+1} - phi_i`` (joint 0: on the absolute angle
``phi_1``), with the neutral angle equal to the initial angle. At ``t = 0``
every bar hangs straight down from ``S(0)`` and the chain translates with
``dS/dt(0)`` without rotation.

The equations of motion are derived by hand in the four absolute angles
(Lagrange / virtual work); the motion of ``S`` is a prescribed
(rheonomic) input, so there are no Lagrange multipliers. With the centre of
mass of bar *i*

``r_ci = S + sum_{j<i} L_j e(phi_j) + (L_i / 2) e(phi_i)``,
``e(phi) = (cos phi, sin phi)``,

one has ``dr_ci/dphi_j = J_ij e'(phi_j)`` with ``J_ij = L_j`` (``j < i``),
``L_i/2`` (``j = i``), ``0`` otherwise, ``e' = (-sin, cos)``. Virtual work
gives ``M(phi) phi'' = Q`` with

``M_kj = sum_i m_i J_ik J_ij cos(phi_k - phi_j) + I_k delta_kj`` and
``Q_k = -sum_i m_i J_ik e'_k . (S'' - g - sum_j J_ij e_j phi_j'^2) + Q_k^sd``.

The reaction at joint 0 (force exerted by the support on bar 1) follows from
Newton's law for the whole chain: ``F = sum_i m_i a_ci - sum_i m_i g`` with
``g = (0, -9.81)``.

The integration uses ``scipy.integrate.solve_ivp(method="DOP853",
rtol=1e-12, atol=1e-12)``; the maximum reaction magnitude is located on the
dense output with a bounded scalar optimiser.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

G = 9.81
"""Gravitational acceleration in m/s^2 (acting along -Y)."""
RADIUS = 0.147
"""Radius of the support circle in m."""
OMEGA = 0.457 / 0.147
"""Angular speed of the support point in rad/s (clockwise)."""
LENGTHS = np.array([0.07, 0.09, 0.08, 0.06])
"""Bar lengths in m."""
MASSES = np.array([0.03, 0.08, 0.10, 1.6])
"""Bar masses in kg."""
INERTIAS = MASSES * LENGTHS**2 / 12.0
"""Centroidal moments of inertia ``m L^2 / 12`` in kg m^2."""
K_SPRING = 0.5
"""Rotational spring stiffness of every joint in N m/rad."""
C_DAMP = 0.01
"""Rotational damping of every joint in N m s/rad."""
T_END = 2.0
"""End time of the benchmark in s."""
PHI0 = np.full(4, -np.pi / 2)
"""Initial absolute bar angles (hanging straight down) in rad."""

_N = 4
# J[i, j]: lever of angle j in the centre-of-mass position of bar i.
_J = np.zeros((_N, _N))
for _i in range(_N):
    _J[_i, :_i] = LENGTHS[:_i]
    _J[_i, _i] = LENGTHS[_i] / 2.0
# Lever of angle j in the free end (tip) position of bar i.
_JTIP = np.tril(np.tile(LENGTHS, (_N, 1)))
_GVEC = np.array([0.0, -G])


def support_position(t):
    """Position ``S(t)`` of the support point, shape ``(..., 2)``, in m."""
    t = np.asarray(t, dtype=float)
    a = OMEGA * t
    return RADIUS * np.stack([np.sin(a), np.cos(a)], axis=-1)


def support_velocity(t):
    """Velocity ``dS/dt`` of the support point, shape ``(..., 2)``, in m/s."""
    t = np.asarray(t, dtype=float)
    a = OMEGA * t
    return RADIUS * OMEGA * np.stack([np.cos(a), -np.sin(a)], axis=-1)


def support_acceleration(t):
    """Acceleration ``d2S/dt2`` of the support point, shape ``(..., 2)``, in m/s^2."""
    t = np.asarray(t, dtype=float)
    a = OMEGA * t
    return -RADIUS * OMEGA**2 * np.stack([np.sin(a), np.cos(a)], axis=-1)


def _joint_torques(phi, dphi):
    """Generalised spring-damper forces on the absolute angles (N m)."""
    rel = np.empty(_N)
    drel = np.empty(_N)
    rel[0] = phi[0] - PHI0[0]
    drel[0] = dphi[0]
    rel[1:] = np.diff(phi) - np.diff(PHI0)
    drel[1:] = np.diff(dphi)
    tau = -K_SPRING * rel - C_DAMP * drel  # torque of joint i on its lower bar
    q = tau.copy()
    q[:-1] -= tau[1:]  # reaction of joint i+1 on the bar above it
    return q


def _accelerations(t, phi, dphi):
    """Angular accelerations ``phi''`` from the minimal-coordinate equations."""
    e = np.stack([np.cos(phi), np.sin(phi)], axis=-1)  # (N, 2)
    ep = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)  # (N, 2)
    cosd = np.cos(phi[:, None] - phi[None, :])
    mj = (_J * MASSES[:, None]).T @ _J  # sum_i m_i J_ik J_ij
    mass = mj * cosd + np.diag(INERTIAS)
    # Acceleration of each centre of mass without the phi'' terms.
    a0 = support_acceleration(t)[None, :] - _J @ (e * dphi[:, None] ** 2)  # (N, 2)
    f = MASSES[:, None] * (a0 - _GVEC[None, :])  # (N, 2), "inertia + gravity" load
    q = -np.einsum("ik,kd,id->k", _J, ep, f) + _joint_torques(phi, dphi)
    return np.linalg.solve(mass, q)


def _rhs(t, y):
    phi = y[:_N]
    dphi = y[_N:]
    return np.concatenate([dphi, _accelerations(t, phi, dphi)])


def _com_accelerations(t, phi, dphi, ddphi):
    e = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    ep = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
    return support_acceleration(t)[None, :] + _J @ (ep * ddphi[:, None] - e * dphi[:, None] ** 2)


def _reaction_from_state(t, y):
    phi = y[:_N]
    dphi = y[_N:]
    ddphi = _accelerations(t, phi, dphi)
    ac = _com_accelerations(t, phi, dphi, ddphi)
    return MASSES @ ac - MASSES.sum() * _GVEC


def initial_state():
    """Initial state ``[phi_1..phi_4, dphi_1..dphi_4]`` (rad, rad/s)."""
    return np.concatenate([PHI0, np.zeros(_N)])


@lru_cache(maxsize=1)
def _solution():
    return solve_ivp(
        _rhs,
        (0.0, T_END),
        initial_state(),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=True,
    )


def simulate(t_eval):
    """Simulate the chain4 benchmark and sample it at ``t_eval``.

    Parameters
    ----------
    t_eval : array_like
        Sample times in s, within ``[0, 2]``.

    Returns
    -------
    dict
        ``t`` (n,), s; ``phi`` (n, 4) absolute bar angles, rad (counter-clockwise
        from +X, top joint to bottom joint); ``dphi`` (n, 4), rad/s;
        ``support`` (n, 2) position of ``S``, m; ``tips`` (n, 4, 2) free ends
        (bottom joints) of bars 1-4, m; ``tip`` (n, 2) free end of bar 4, m;
        ``reaction`` (n, 2) force exerted by the support on bar 1 at joint 0,
        N; ``reaction_norm`` (n,) its magnitude, N.
    """
    t = np.atleast_1d(np.asarray(t_eval, dtype=float))
    if np.any(t < 0.0) or np.any(t > T_END):
        raise ValueError("t_eval must lie in [0, 2] s")
    sol = _solution()
    y = sol.sol(t).T  # (n, 8); the dense output is accurate to the step tolerance
    phi = y[:, :_N]
    dphi = y[:, _N:]
    s = support_position(t)
    e = np.stack([np.cos(phi), np.sin(phi)], axis=-1)  # (n, N, 2)
    tips = s[:, None, :] + np.einsum("ij,njd->nid", _JTIP, e)
    reaction = np.array([_reaction_from_state(ti, yi) for ti, yi in zip(t, y, strict=True)])
    return {
        "t": t,
        "phi": phi,
        "dphi": dphi,
        "support": s,
        "tips": tips,
        "tip": tips[:, -1, :],
        "reaction": reaction,
        "reaction_norm": np.hypot(reaction[:, 0], reaction[:, 1]),
    }


def final_tip():
    """Free end of bar 4 at ``t = 2`` s from the integrator's last step, in m."""
    sol = _solution()
    y = sol.y[:, -1]
    phi = y[:_N]
    return support_position(T_END) + LENGTHS @ np.stack([np.cos(phi), np.sin(phi)], axis=-1)


@lru_cache(maxsize=1)
def max_reaction():
    """Maximum magnitude of the joint-0 reaction over ``[0, 2]`` s.

    The magnitude is sampled on a fine grid of the dense output and the best
    sample is refined with :func:`scipy.optimize.minimize_scalar` (bounded).

    Returns
    -------
    tuple of float
        ``(t_max, f_max)``: time of the maximum in s and the magnitude in N.
    """
    sol = _solution()

    def norm(t):
        return float(np.hypot(*_reaction_from_state(t, sol.sol(t))))

    grid = np.linspace(0.0, T_END, 4001)
    vals = np.array([norm(t) for t in grid])
    i = int(np.argmax(vals))
    lo = grid[max(i - 1, 0)]
    hi = grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(
        lambda t: -norm(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
    )
    return float(res.x), float(-res.fun)


def reference_values():
    """Published reference values of the chain4 benchmark.

    Returns
    -------
    dict
        ``tip_final`` : free end of bar 4 at ``t = 2`` s, m (x, y);
        ``reaction_max`` : maximum magnitude of the joint-0 reaction, N;
        ``t_reaction_max`` : time of that maximum, s.
    """
    return {
        "tip_final": (-0.039247693279803, -0.151827136838600),
        "reaction_max": 20.8805855456,
        "t_reaction_max": 0.96827,
    }
