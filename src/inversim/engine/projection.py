"""Projection of positions and velocities onto the active constraints (numba).

After every accepted step the state is moved to the nearest point (in the kinetic-energy
metric ``M``) that satisfies the constraints: Newton iterations
``q <- q - M^-1 Phi_q^T S^-1 Phi`` until ``|Phi| <= tol``, then one linear correction of the
velocities ``qd <- qd - M^-1 Phi_q^T S^-1 (Phi_q qd + Phi_t)``.  This holds the residuals at
round-off instead of letting them drift (the paper reports 0.3 mm of drift).
"""

from __future__ import annotations

from .dynamics import add_transpose, assemble_rows, build_schur, jac_times, solve_schur
from .jit import entry, kernel


@kernel
def max_abs(x, m):
    v = 0.0
    for i in range(m):
        a = abs(x[i])
        if a > v:
            v = a
    return v


@kernel
def project(model, data, work, t, q, qd, tol, max_iter, velocities=True, rows_ready=False):
    """Project ``q`` then (if ``velocities``) ``qd`` in place.

    The factor of ``S`` is reused across the Newton iterations and for the velocities while
    the iterations keep converging fast (``S`` changes by the size of the correction, ~1e-10
    relative after a step); it is rebuilt when they slow down or the rows are rank deficient.
    ``rows_ready`` says that the last accelerations were evaluated at exactly this state
    (the last stage of a step): their rows, and their factor if ``work.rank[2]`` says it is
    one, serve the first iteration instead of being assembled and factored again.

    Returns ``(position_residual_before, position_residual_after, velocity_residual_before,
    iterations, converged)``.  ``work.rank[2]`` is then 2 if ``work.L`` holds a full-rank
    factor of ``S`` of the active rows at the state before the last Newton correction (or
    after it): within the residual's size of the projected state, so that the accelerations
    there may start from it (:func:`~inversim.engine.outputs.accelerations_near`).
    """
    nq = q.shape[0]
    neg_inv = work.scratch_q
    for k in range(nq):
        neg_inv[k] = -model.inv_mass[k]
    factored = False
    need_rows = True
    m = 0
    if rows_ready:
        m = work.rank[0]
        factored = work.rank[2] == 1
        need_rows = False
    before = 0.0
    after = 0.0
    it = 0
    converged = True
    while True:
        if need_rows:
            m = assemble_rows(model, data, work, t, q, qd)
        need_rows = True
        previous = after
        after = max_abs(work.phi, m)
        if it == 0:
            work.rank[2] = 0  # work.L will hold the projection's factor
            before = after
            if m == 0:
                return 0.0, 0.0, 0.0, 0, True
        else:
            if after > 0.1 * previous:
                factored = False  # slow: use the current Jacobian from now on
            if after > 0.5 * previous and after > 1e3 * tol:
                # no longer converging quadratically: the pose is singular or the step was bad
                if it >= 3:
                    converged = after <= tol
                    break
        if after <= tol:
            break
        if it >= max_iter:
            converged = False
            break
        if not factored:
            build_schur(model, work, m)
        deficient = solve_schur(work, m, work.phi, work.rhs, factored)
        factored = deficient == 0
        add_transpose(work, work.jac, m, work.rhs, neg_inv, q)
        it += 1
    if not velocities:
        return before, after, 0.0, it, converged
    if not factored:
        build_schur(model, work, m)
    jac_times(work, m, qd, work.rhs)
    for i in range(m):
        work.rhs[i] += work.phit[i]
    vel_before = max_abs(work.rhs, m)
    sol = work.lam  # borrowed as scratch; the next right-hand side overwrites it
    if solve_schur(work, m, work.rhs, sol, factored) == 0:
        work.rank[2] = 2  # work.L: a full-rank factor of these rows, at a state this close
    add_transpose(work, work.jac, m, sol, neg_inv, qd)
    return before, after, vel_before, it, converged


@kernel
def residuals_of_rows(model, data, work, m, qd, out_pos, out_vel):
    """Position and velocity residual of every row of every active constraint, from the
    ``m`` rows already assembled in ``work`` at this state (e.g. by the accelerations).

    Writes into ``out_pos``/``out_vel`` indexed by the model's full row numbering (inactive
    constraints give 0); overwrites ``work.rhs``.
    """
    jac_times(work, m, qd, work.rhs)
    for i in range(out_pos.shape[0]):
        out_pos[i] = 0.0
        out_vel[i] = 0.0
    r_full = 0
    r = 0
    for c in range(model.con_kind.shape[0]):
        n = model.con_rows[c]
        if data.active[c] == 1:
            for k in range(n):
                out_pos[r_full + k] = work.phi[r + k]
                out_vel[r_full + k] = work.rhs[r + k] + work.phit[r + k]
            r += n
        r_full += n


# cached entry points for calls from Python (see inversim.engine.jit)
project_entry = entry(project)
