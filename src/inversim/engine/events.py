"""Guards (event functions) and their location on the dense output (numba).

A guard is a scalar function of ``(t, q, qd)``; an event happens where it crosses zero in its
direction (-1 falling, +1 rising, 0 either).  Guards are checked after every accepted step and
a crossing is located by the Illinois method on the step's continuous extension, to
``EVENT_TIME_TOLERANCE``.  The kinds:

* unilateral constraint: its multiplier while active (falling through 0: release), its gap
  ``Phi`` while inactive (falling through 0: contact, impact);
* curve join: the nearest-point arc length of a point-on-curve constraint minus a join's arc
  length (the curvature jumps there, so the step must stop on it);
* coordinate / velocity: ``q[i] - value`` or ``qd[i] - value`` (user events, terminal or not);
* Coulomb friction at a normal contact: ``mu f_n - |f_t|`` while its tangential lock sticks
  (falling: it starts to slip), ``-s v_t`` while it slips with friction sign ``s`` (falling:
  the slip stops and the lock sticks again).
"""

from __future__ import annotations

from numba import njit

from .dynamics import accelerations, evaluate_constraint, row_velocity
from .jit import entry
from .types import (
    GUARD_COORDINATE,
    GUARD_CURVE_JOIN,
    GUARD_FRICTION,
    GUARD_UNILATERAL,
    GUARD_VELOCITY,
)

EVENT_TIME_TOLERANCE = 1e-13


@njit(cache=True)
def guard_values(model, data, work, t, y, out):
    """Every guard at ``(t, y)`` into ``out``.  Computes the multipliers once."""
    ng = model.guard_kind.shape[0]
    if ng == 0:
        return
    nq = model.mass.shape[0]
    q = y[:nq]
    qd = y[nq:2 * nq]
    qdd = work.tmp_q  # accelerations are not needed, only the multipliers
    need_lam = False
    for g in range(ng):
        kind = model.guard_kind[g]
        if kind == GUARD_UNILATERAL and data.active[model.guard_index[g]] == 1:
            need_lam = True
        if kind == GUARD_FRICTION and data.active[model.guard_index[g]] == 1:
            need_lam = True
    m = 0
    if need_lam:
        m = accelerations(model, data, work, t, q, qd, work.scratch_qd)
        for g in range(ng):
            if model.guard_kind[g] == GUARD_UNILATERAL:
                c = model.guard_index[g]
                if data.active[c] == 1:
                    value = 0.0
                    for i in range(m):
                        if work.row_con[i] == c:
                            value = work.lam[i]
                            break
                    out[g] = value
            elif model.guard_kind[g] == GUARD_FRICTION:
                c = model.guard_index[g]
                p = model.con_friction_partner[c]
                if data.active[c] == 1 and data.active[p] == 1:
                    ln = 0.0
                    lt = 0.0
                    for i in range(m):
                        if work.row_con[i] == c:
                            ln = work.lam[i]
                        elif work.row_con[i] == p:
                            lt = work.lam[i]
                    out[g] = model.con_friction[c] * ln - abs(lt)  # stick holds while > 0
    scratch = work.phi.shape[0] - 1
    for g in range(ng):
        kind = model.guard_kind[g]
        idx = model.guard_index[g]
        if kind == GUARD_UNILATERAL:
            if data.active[idx] == 0:
                master = model.con_follows[idx]
                if master >= 0 and data.active[master] == 0:
                    out[g] = 1.0  # follows a released constraint: cannot close on its own
                    continue
                evaluate_constraint(model, data, work, idx, t, q, qd, scratch)
                out[g] = work.phi[scratch]
        elif kind == GUARD_CURVE_JOIN:
            evaluate_constraint(model, data, work, idx, t, q, qd, scratch)
            out[g] = data.con_state[idx] - model.guard_value[g]
        elif kind == GUARD_FRICTION:
            p = model.con_friction_partner[idx]
            if data.active[idx] == 0:
                out[g] = 1.0  # no contact, no friction event
            elif data.active[p] == 0:
                # slipping: -s v_t > 0 while the slip goes on; it falls to 0 when it stops
                out[g] = -data.slip_sign[idx] * row_velocity(model, data, work, p, t, q, qd)
        elif kind == GUARD_COORDINATE:
            out[g] = q[idx] - model.guard_value[g]
        elif kind == GUARD_VELOCITY:
            out[g] = qd[idx] - model.guard_value[g]
    _ = qdd


@njit(cache=True)
def crossed(direction, before, after):
    """Whether a guard went from ``before`` to ``after`` through zero in ``direction``."""
    falling = before > 0.0 and after <= 0.0
    rising = before < 0.0 and after >= 0.0
    if direction < 0:
        return falling
    if direction > 0:
        return rising
    return falling or rising


# cached entry points for calls from Python (see inversim.engine.jit)
guard_values_entry = entry(guard_values)
