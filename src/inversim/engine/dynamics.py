"""Assembly and solution of the constrained equations of motion (numba).

``M qdd = Q + Phi_q^T lambda``, ``Phi_q qdd = gamma``.  With absolute coordinates ``M`` is
diagonal, so the multipliers come from the Schur complement
``S lambda = gamma - Phi_q M^-1 Q`` with ``S = Phi_q M^-1 Phi_q^T`` (rows x rows, symmetric
positive semi-definite) and ``qdd = M^-1 (Q + Phi_q^T lambda)``.  ``S`` is built from the
compact two-body rows without forming ``Phi_q``.  It is factored by Cholesky; a pivot that
vanishes relative to its diagonal means the active rows are dependent (a redundant constraint
or a singular pose such as a leg stretched straight), and the solve then falls back to the
eigen-decomposition, giving the minimum-norm multipliers, and reports the rank loss.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .constraints import dispatch as constraint_dispatch
from .forces import dispatch as force_dispatch
from .jit import entry

RANK_TOLERANCE = 1e-10


@njit(cache=True)
def assemble_rows(model, data, work, t, q, qd):
    """Evaluate every active constraint into the compact rows of ``work``; return the count."""
    r = 0
    for c in range(model.con_kind.shape[0]):
        if data.active[c] == 0:
            continue
        n = model.con_rows[c]
        constraint_dispatch(
            model.con_kind[c], model.con_int, model.con_float, model.blob, q, qd, t,
            data.con_state, c, r, work.rows_body, work.jac, work.phi, work.phit, work.gamma,
        )
        for k in range(n):
            work.row_con[r + k] = c
        r += n
    return r


@njit(cache=True)
def evaluate_constraint(model, data, work, c, t, q, qd, r):
    """Evaluate constraint ``c`` (active or not) into row ``r`` of ``work``."""
    constraint_dispatch(
        model.con_kind[c], model.con_int, model.con_float, model.blob, q, qd, t,
        data.con_state, c, r, work.rows_body, work.jac, work.phi, work.phit, work.gamma,
    )


@njit(cache=True)
def row_velocity(model, data, work, c, t, q, qd):
    """``Phi_q qd + Phi_t`` of constraint ``c`` (one row, active or not), via the scratch row;
    e.g. the slip velocity along a friction lock."""
    scratch = work.phi.shape[0] - 1
    evaluate_constraint(model, data, work, c, t, q, qd, scratch)
    v = work.phit[scratch]
    for slot in range(2):
        b = work.rows_body[scratch, slot]
        if b >= 0:
            for k in range(3):
                v += work.jac[scratch, 3 * slot + k] * qd[3 * b + k]
    return v


@njit(cache=True)
def jac_times(work, m, x, out):
    """``out = Phi_q x`` over the first ``m`` compact rows."""
    for i in range(m):
        s = 0.0
        for slot in range(2):
            b = work.rows_body[i, slot]
            if b >= 0:
                o = 3 * slot
                s += (work.jac[i, o] * x[3 * b] + work.jac[i, o + 1] * x[3 * b + 1]
                      + work.jac[i, o + 2] * x[3 * b + 2])
        out[i] = s


@njit(cache=True)
def add_jac_transpose(work, m, lam, scale, out):
    """``out += scale * M^-1 Phi_q^T lam`` if ``scale`` is the inverse mass, else plain."""
    for i in range(m):
        li = lam[i]
        if li == 0.0:
            continue
        for slot in range(2):
            b = work.rows_body[i, slot]
            if b >= 0:
                o = 3 * slot
                out[3 * b] += scale[3 * b] * work.jac[i, o] * li
                out[3 * b + 1] += scale[3 * b + 1] * work.jac[i, o + 1] * li
                out[3 * b + 2] += scale[3 * b + 2] * work.jac[i, o + 2] * li


@njit(cache=True)
def build_schur(model, work, m):
    """``S = Phi_q M^-1 Phi_q^T`` into ``work.S[:m, :m]``."""
    S = work.S
    inv = model.inv_mass
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for si in range(2):
                b = work.rows_body[i, si]
                if b < 0:
                    continue
                for sj in range(2):
                    if work.rows_body[j, sj] == b:
                        oi = 3 * si
                        oj = 3 * sj
                        s += (work.jac[i, oi] * inv[3 * b] * work.jac[j, oj]
                              + work.jac[i, oi + 1] * inv[3 * b + 1] * work.jac[j, oj + 1]
                              + work.jac[i, oi + 2] * inv[3 * b + 2] * work.jac[j, oj + 2])
            S[i, j] = s
            S[j, i] = s


@njit(cache=True)
def factor(work, m):
    """Cholesky of ``S`` into ``L``; returns the number of vanishing pivots (rank loss)."""
    S = work.S
    L = work.L
    deficient = 0
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if d <= RANK_TOLERANCE * max(S[j, j], 1e-300):
            deficient += 1
            L[j, j] = 0.0
            for i in range(j + 1, m):
                L[i, j] = 0.0
            continue
        d = np.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return deficient


@njit(cache=True)
def solve_factored(work, m, b, x):
    """Solve ``S x = b`` with the Cholesky factor (full rank)."""
    L = work.L
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(m - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, m):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def solve_min_norm(work, m, b, x):
    """Minimum-norm least-squares solution of ``S x = b`` (``S`` symmetric, rank deficient)."""
    S = np.ascontiguousarray(work.S[:m, :m])
    w, v = np.linalg.eigh(S)
    cutoff = RANK_TOLERANCE * max(np.max(np.abs(w)), 1e-300) * 10.0
    for i in range(m):
        x[i] = 0.0
    for k in range(m):
        if abs(w[k]) <= cutoff:
            continue
        proj = 0.0
        for i in range(m):
            proj += v[i, k] * b[i]
        proj /= w[k]
        for i in range(m):
            x[i] += v[i, k] * proj


@njit(cache=True)
def solve_schur(work, m, b, x):
    """Factor ``S`` and solve ``S x = b``; returns the rank deficiency."""
    if m == 0:
        return 0
    deficient = factor(work, m)
    if deficient == 0:
        solve_factored(work, m, b, x)
    else:
        solve_min_norm(work, m, b, x)
    return deficient


@njit(cache=True)
def friction_directions(model, data, work, t, q, qd, m):
    """Force directions ``fjac``: the Jacobian, except on the rows of normal contacts whose
    Coulomb lock slips, where the friction force ``s mu f_n`` along the lock's direction is
    added (``J_n + s mu J_t``, ``s`` the slip sign kept in ``data.slip_sign``).  Returns the
    number of such rows (0: the system stays symmetric)."""
    n_fric = 0
    scratch = work.phi.shape[0] - 1
    for i in range(m):
        for k in range(6):
            work.fjac[i, k] = work.jac[i, k]
    for i in range(m):
        c = work.row_con[i]
        p = model.con_friction_partner[c]
        if p < 0 or data.active[p] == 1 or model.con_friction[c] == 0.0:
            continue
        evaluate_constraint(model, data, work, p, t, q, qd, scratch)
        smu = data.slip_sign[c] * model.con_friction[c]
        for slot in range(2):
            # the lock acts on the same two bodies; match the slots by body
            b = work.rows_body[scratch, slot]
            for ts in range(2):
                if work.rows_body[i, ts] == b and b >= 0:
                    for k in range(3):
                        work.fjac[i, 3 * ts + k] += smu * work.jac[scratch, 3 * slot + k]
        n_fric += 1
    return n_fric


@njit(cache=True)
def build_general(model, work, m):
    """``S = Phi_q M^-1 F^T`` (``F`` the force directions), not symmetric."""
    S = work.S
    inv = model.inv_mass
    for i in range(m):
        for j in range(m):
            s = 0.0
            for si in range(2):
                b = work.rows_body[i, si]
                if b < 0:
                    continue
                for sj in range(2):
                    if work.rows_body[j, sj] == b:
                        oi = 3 * si
                        oj = 3 * sj
                        s += (work.jac[i, oi] * inv[3 * b] * work.fjac[j, oj]
                              + work.jac[i, oi + 1] * inv[3 * b + 1] * work.fjac[j, oj + 1]
                              + work.jac[i, oi + 2] * inv[3 * b + 2] * work.fjac[j, oj + 2])
            S[i, j] = s


@njit(cache=True)
def add_force_transpose(work, m, lam, scale, out):
    """``out += scale * F^T lam`` with the force directions ``fjac``."""
    for i in range(m):
        li = lam[i]
        if li == 0.0:
            continue
        for slot in range(2):
            b = work.rows_body[i, slot]
            if b >= 0:
                o = 3 * slot
                out[3 * b] += scale[3 * b] * work.fjac[i, o] * li
                out[3 * b + 1] += scale[3 * b + 1] * work.fjac[i, o + 1] * li
                out[3 * b + 2] += scale[3 * b + 2] * work.fjac[i, o + 2] * li


@njit(cache=True)
def accelerations(model, data, work, t, q, qd, qdd):
    """Accelerations ``qdd`` and multipliers ``work.lam[:m]`` at ``(t, q, qd)``; returns m.

    Written as one function on purpose: every call between separately cached numba kernels
    costs a reference-count round trip per array argument (about a microsecond for the
    ``Model``/``Data``/``Work`` tuples), so the force loop, the row assembly, the Schur
    complement, its Cholesky factorization and the back-substitution are inline here (half
    the time of the same steps as calls, measured on chain4).  The helpers above serve projection,
    events and outputs, and the rank-deficient and friction cases.
    """
    nq = q.shape[0]
    Q = work.Q
    inv = model.inv_mass
    mass = model.mass
    grav = model.gravity
    blob = model.blob
    grav_pot = 0.0
    for b in range(model.n_bodies):
        mb = mass[3 * b]
        Q[3 * b] = mb * grav[0]
        Q[3 * b + 1] = mb * grav[1]
        Q[3 * b + 2] = 0.0
        grav_pot -= mb * (grav[0] * q[3 * b] + grav[1] * q[3 * b + 1])
    pot = 0.0
    diss = 0.0
    inp = 0.0
    fk = model.frc_kind
    for f in range(fk.shape[0]):
        p_, d_, i_ = force_dispatch(fk[f], f, model.frc_int, model.frc_float, blob, q, qd, t, Q)
        pot += p_
        diss += d_
        inp += i_
    work.energy[0] = pot
    work.energy[1] = diss
    work.energy[2] = inp
    work.energy[3] = grav_pot
    # active rows
    ck = model.con_kind
    cr = model.con_rows
    act = data.active
    rb = work.rows_body
    jac = work.jac
    gam = work.gamma
    rc = work.row_con
    r = 0
    has_friction = False
    for c in range(ck.shape[0]):
        if act[c] == 0:
            continue
        constraint_dispatch(ck[c], model.con_int, model.con_float, blob, q, qd, t,
                            data.con_state, c, r, rb, jac, work.phi, work.phit, gam)
        for k in range(cr[c]):
            rc[r + k] = c
        r += cr[c]
        p = model.con_friction_partner[c]
        if p >= 0 and act[p] == 0 and model.con_friction[c] != 0.0:
            has_friction = True
    m = r
    tmp = work.tmp_q
    for k in range(nq):
        tmp[k] = inv[k] * Q[k]
    for k in range(nq):
        qdd[k] = tmp[k]
    work.rank[0] = m
    work.rank[1] = 0
    if m == 0:
        return 0
    if has_friction:
        return _accelerations_with_friction(model, data, work, t, q, qd, qdd, m)
    S = work.S
    L = work.L
    rhs = work.rhs
    lam = work.lam
    for i in range(m):
        s = 0.0
        for slot in range(2):
            b = rb[i, slot]
            if b >= 0:
                o = 3 * slot
                s += jac[i, o] * tmp[3 * b] + jac[i, o + 1] * tmp[3 * b + 1] \
                    + jac[i, o + 2] * tmp[3 * b + 2]
        rhs[i] = gam[i] - s
        for j in range(i, m):
            s = 0.0
            for si in range(2):
                b = rb[i, si]
                if b < 0:
                    continue
                for sj in range(2):
                    if rb[j, sj] == b:
                        oi = 3 * si
                        oj = 3 * sj
                        s += (jac[i, oi] * inv[3 * b] * jac[j, oj]
                              + jac[i, oi + 1] * inv[3 * b + 1] * jac[j, oj + 1]
                              + jac[i, oi + 2] * inv[3 * b + 2] * jac[j, oj + 2])
            S[i, j] = s
            S[j, i] = s
    deficient = 0
    for j in range(m):
        dd = S[j, j]
        for k in range(j):
            dd -= L[j, k] * L[j, k]
        if dd <= RANK_TOLERANCE * max(S[j, j], 1e-300):
            deficient += 1
            break
        dd = np.sqrt(dd)
        L[j, j] = dd
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / dd
    if deficient == 0:
        for i in range(m):
            s = rhs[i]
            for k in range(i):
                s -= L[i, k] * lam[k]
            lam[i] = s / L[i, i]
        for i in range(m - 1, -1, -1):
            s = lam[i]
            for k in range(i + 1, m):
                s -= L[k, i] * lam[k]
            lam[i] = s / L[i, i]
    else:
        work.rank[1] = solve_schur(work, m, rhs, lam)
    for i in range(m):
        li = lam[i]
        if li == 0.0:
            continue
        for slot in range(2):
            b = rb[i, slot]
            if b >= 0:
                o = 3 * slot
                qdd[3 * b] += inv[3 * b] * jac[i, o] * li
                qdd[3 * b + 1] += inv[3 * b + 1] * jac[i, o + 1] * li
                qdd[3 * b + 2] += inv[3 * b + 2] * jac[i, o + 2] * li
    return m


@njit(cache=True)
def _accelerations_with_friction(model, data, work, t, q, qd, qdd, m):
    """The sliding-friction case: non-symmetric ``Phi_q M^-1 F^T``; ``qdd`` holds ``M^-1 Q``."""
    friction_directions(model, data, work, t, q, qd, m)
    jac_times(work, m, work.tmp_q, work.rhs)
    for i in range(m):
        work.rhs[i] = work.gamma[i] - work.rhs[i]
    build_general(model, work, m)
    sol = np.linalg.lstsq(np.ascontiguousarray(work.S[:m, :m]),
                          np.ascontiguousarray(work.rhs[:m]), 1e-12)
    for i in range(m):
        work.lam[i] = sol[0][i]
    work.rank[1] = m - sol[2]
    add_force_transpose(work, m, work.lam, model.inv_mass, qdd)
    # power dissipated by sliding friction: -(s mu f_n) v_t >= 0
    for i in range(m):
        c = work.row_con[i]
        p = model.con_friction_partner[c]
        if p < 0 or data.active[p] == 1 or model.con_friction[c] == 0.0:
            continue
        v = row_velocity(model, data, work, p, t, q, qd)
        work.energy[1] -= data.slip_sign[c] * model.con_friction[c] * work.lam[i] * v
    return m


# cached entry points for calls from Python (see inversim.engine.jit)
accelerations_entry = entry(accelerations)
evaluate_constraint_entry = entry(evaluate_constraint)
row_velocity_entry = entry(row_velocity)
