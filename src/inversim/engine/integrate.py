"""The stepping loop: explicit Runge-Kutta with error control, projection and events (numba).

One call integrates from ``t0`` towards ``t_end`` and returns at the first of: ``t_end``
reached, a guard crossing (located, the state left just past it), the step record full, or a
numerical failure.  The Python driver (``inversim.engine.simulate``) handles mode changes
between calls, so this loop never changes the constraint set itself.

The state is ``y = [q, qd, W_drive, W_dissipated, W_applied]``: the three work integrals ride
along as quadratures so that the energy balance can be closed to the integration tolerance.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from .dynamics import accelerations
from .events import EVENT_TIME_TOLERANCE, arm_open_gaps, crossed, guard_single, guard_values
from .jit import kernel
from .projection import project
from .types import GUARD_CURVE_JOIN, GUARD_SEGMENT_END, GUARD_STOP, GUARD_UNILATERAL

STATUS_DONE = 0
STATUS_EVENT = 1
STATUS_RECORD_FULL = 2
STATUS_RANK_CHANGE = 3  # the rank of the active rows changed during the last step
STATUS_STEP_TOO_SMALL = -1
STATUS_MAX_STEPS = -2
STATUS_NOT_FINITE = -3
STATUS_PROJECTION_FAILED = -4

N_EXTRA = 3  # work integrals appended to the state

# A step to a switch of the law ending this close to it (s) may have stages past it: it is
# then retried this much shorter (s), see _step_to_crossing.
PEEK_WINDOW = 1e-6
PEEK_MARGINS = (1e-8, 1e-7, 1e-6)
# A gap (m or rad) this close to zero is still at zero: see ``creeping`` in integrate().
GAP_AT_ZERO = 1e-10


@kernel(inline=True)  # one call fewer per stage (see dynamics.assemble_rows_inline)
def rhs(model, data, work, t, y, ydot):
    """``ydot = f(t, y)``; leaves the multipliers of ``(t, y)`` in ``work.lam``."""
    nq = model.mass.shape[0]
    m = accelerations(model, data, work, t, y[:nq], y[nq:2 * nq], ydot[nq:2 * nq])
    for k in range(nq):
        ydot[k] = y[nq + k]
    p_drive = 0.0
    for i in range(m):
        p_drive -= work.lam[i] * work.phit[i]
    ydot[2 * nq] = p_drive
    ydot[2 * nq + 1] = work.energy[1]
    ydot[2 * nq + 2] = work.energy[2]
    return m


@kernel
def _stages(model, data, work, c_, a_, b_, t, y, f0, h, K, y_stage, y_new, counters):
    """The stages ``K`` of one explicit Runge-Kutta step of ``h`` from ``(t, y)`` with
    ``f0 = f(t, y)``, and its solution ``y_new``; False if that is not finite."""
    n = y.shape[0]
    ns = c_.shape[0]
    for i in range(n):
        K[0, i] = f0[i]
    for s in range(1, ns):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += a_[s, j] * K[j, i]
            y_stage[i] = y[i] + h * acc
        rhs(model, data, work, t + c_[s] * h, y_stage, K[s])
        counters[2] += 1
    finite = True
    for i in range(n):
        acc = 0.0
        for s in range(ns):
            acc += b_[s] * K[s, i]
        y_new[i] = y[i] + h * acc
        if not math.isfinite(y_new[i]):
            finite = False
    return finite


@kernel(inline=True)
def _project_step(model, data, work, t, y, tol, max_iter, counters, stats, rows_ready):
    """Project the state ``y`` of an accepted step; count the iterations, keep the largest
    residuals found before projection in ``stats``; False if it did not converge.
    ``rows_ready``: the last right-hand side was at exactly ``(t, y)``."""
    nq = model.mass.shape[0]
    before, _, vel_before, iterations, converged = project(
        model, data, work, t, y[:nq], y[nq:2 * nq], tol, max_iter, True, rows_ready)
    counters[3] += iterations
    if before > stats[0]:
        stats[0] = before
    if vel_before > stats[1]:
        stats[1] = vel_before
    return converged


@kernel(inline=True)
def _copy_row(dest, row, src):
    """``dest[row, :] = src`` without the temporary copy numba makes for a slice assignment
    (the loop is a kernel: it may not allocate)."""
    for i in range(src.shape[0]):
        dest[row, i] = src[i]


@kernel
def dense(y0, y1, f0, f1, K, p, h, theta, out):
    """Continuous extension at ``t0 + theta h``: the tableau's, or cubic Hermite."""
    n = y0.shape[0]
    if p.shape[0] > 0:
        ns = p.shape[0]
        deg = p.shape[1]
        for i in range(n):
            out[i] = y0[i]
        for k in range(ns):  # each stage's weight once, not once per component
            coef = 0.0
            tp = theta
            for j in range(deg):
                coef += p[k, j] * tp
                tp *= theta
            coef *= h
            if coef != 0.0:
                for i in range(n):
                    out[i] += coef * K[k, i]
    else:
        t2 = theta * theta
        t3 = t2 * theta
        h00 = 2 * t3 - 3 * t2 + 1
        h10 = t3 - 2 * t2 + theta
        h01 = -2 * t3 + 3 * t2
        h11 = t3 - t2
        for i in range(n):
            out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]


@kernel
def initial_step(model, data, work, t0, y0, f0, order, rtol, atol, max_step, t_span, y1, f1):
    """Hairer-Wanner's starting step (as scipy's ``select_initial_step``); ``y1``, ``f1``
    scratch."""
    n = y0.shape[0]
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol + abs(y0[i]) * rtol
        d0 += (y0[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_span, max_step)
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    rhs(model, data, work, t0 + h0, y1, f1)
    d2 = 0.0
    for i in range(n):
        sc = atol + abs(y0[i]) * rtol
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / order)
    return min(100 * h0, h1, t_span, max_step)


@kernel(inline=True)
def _just_before(lo, hi, tol):
    """The next trial after one that landed exactly on the guard's zero at ``hi``: the secant
    through a zero end returns that end again and again, leaving bisection alone to close
    the bracket (23 trials at the inverter's back-roller join, where a nearest point lands
    exactly on the join); try just before it instead."""
    return max(hi - 0.5 * tol, 0.5 * (lo + hi))


@kernel(inline=True)
def _grid_outputs(t_eval, eval_pos, out_y, y, y_new, f0, f1, K, p_, t, h, t_upto, ytmp):
    """The output times up to ``t_upto`` on the step of length ``h`` from ``t``, on its
    continuous extension, from ``eval_pos`` on; returns the next output's index."""
    while eval_pos < t_eval.shape[0] and t_eval[eval_pos] <= t_upto:
        dense(y, y_new, f0, f1, K, p_, h, (t_eval[eval_pos] - t) / h, ytmp)
        _copy_row(out_y, eval_pos, ytmp)
        eval_pos += 1
    return eval_pos


@kernel
def locate(model, data, work, g, direction, t0, h, y0, y1, f0, f1, K, p, g0, g1, ytmp):
    """Illinois iteration for guard ``g`` on the step; returns ``(theta_left, theta_right)``."""
    a, b = 0.0, 1.0
    fa, fb = g0, g1
    side = 0
    tol = (EVENT_TIME_TOLERANCE + 4e-16 * abs(t0)) / max(h, 1e-300)
    zero = 0  # 1: the far end is an exact zero, try just before it (_just_before)
    for _ in range(200):
        if b - a <= tol:
            break
        if zero == 1:
            m = _just_before(a, b, tol)
            zero = 2
        elif fb != fa:
            m = b - fb * (b - a) / (fb - fa)
        else:
            m = 0.5 * (a + b)
        if not (a < m < b) or (b - a) > 0.5 and _ % 8 == 7:
            m = 0.5 * (a + b)
        dense(y0, y1, f0, f1, K, p, h, m, ytmp)
        fm = guard_single(model, data, work, g, t0 + m * h, ytmp)
        if crossed(direction, fa, fm) or (fm == 0.0):
            if fm == 0.0 and zero == 0:
                zero = 1
            b, fb = m, fm
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = m, fm
            if side == 1:
                fb *= 0.5
            side = 1
    return a, b


@kernel
def _error_norm(K, e_, y, y_new, h, rtol, atol, n_err):
    """RMS of the embedded error estimate over ``q`` and ``qd``, scaled by the tolerances.
    The work integrals are quadratures that ride along: starting from zero, they would
    otherwise dictate the step at ``atol``."""
    ns = K.shape[0]
    err = 0.0
    for i in range(n_err):
        acc = 0.0
        for s in range(ns):
            acc += e_[s] * K[s, i]
        sc = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        err += (h * acc / sc) ** 2
    return math.sqrt(err / n_err)


@kernel(inline=True)
def _shrink(err, safety, exponent):
    """Factor on the step after a rejection with error norm ``err`` (> 1)."""
    return max(0.2, safety * err ** -exponent)


@kernel(inline=True)
def _marks_a_switch(kind):
    """Whether crossing a guard of this kind changes the law within the right-hand side
    itself, so that a step across it is rejected whatever its length: a curve join (the
    curvature), a segment end (the contact's support point leaves it), a compliant stop
    (its damping).  A multiplier or a gap crossing zero changes nothing until its event."""
    return kind == GUARD_CURVE_JOIN or kind == GUARD_SEGMENT_END or kind == GUARD_STOP


@kernel
def _step_to_crossing(model, data, work, c_, a_, b_, e_, g, pre, t, y, f0, h_first, g_lo,
                      h_hi, g_hi, K, y_stage, y_new, counters, rtol, atol, n_err, tol_t,
                      adaptive, far_known, out):
    """The step from ``(t, y)`` that ends just before guard ``g`` crosses: Illinois root
    finding on the step's length, the guard evaluated at the end of the step recomputed for
    each trial length, from the bracket ``[0, h_hi]`` (values ``g_lo``, ``g_hi``; ``pre``
    the guard's sign before the crossing) and the first trial ``h_first``.

    A trial beyond the crossing has stages past it (its value is an estimate; it is only
    used to narrow the bracket).  Leaves the step of length ``out[0]`` (the bracket's near
    end, where the guard is still on the side ``pre``) in ``K`` and ``y_new`` (unless that
    length is 0), ``out[1]`` the far end, ``out[2:4]`` the guard at both; returns the error
    norm of the near step, or its error alone if that is > 1 (the caller rejects it).
    Unless ``far_known``, the far end ``h_hi`` is an estimate (from a rejected step) that no
    trial has confirmed until one lands past the crossing; if none does, the guard is tried
    at ``h_hi`` itself, and if it has not crossed there either, ``out[1]`` is -1: there is no
    crossing within ``h_hi`` and the step of ``out[0] = h_hi`` is an ordinary one.
    """
    h_lo = 0.0
    switch = _marks_a_switch(model.guard_kind[g])
    g_lo_true, g_hi_true = g_lo, g_hi
    fa, fb = g_lo, g_hi  # Illinois: the retained end's value is halved
    hk = h_first if 0.0 < h_first < h_hi else 0.5 * h_hi
    last_eval = -1.0
    err_lo = 0.0
    side = 0
    zero_seen = False
    for it in range(60):
        _stages(model, data, work, c_, a_, b_, t, y, f0, hk, K, y_stage, y_new, counters)
        gk = guard_single(model, data, work, g, t + hk, y_new)
        last_eval = hk
        if gk * pre > 0.0:
            ek = _error_norm(K, e_, y, y_new, hk, rtol, atol, n_err) if adaptive else 0.0
            if ek > 1.0 and switch and h_hi - hk <= PEEK_WINDOW:
                # Within a microsecond of a switch of the law, the stages at c = 1 (their
                # predictions differ from the step's end by its local error) may lie past it
                # and spoil the estimate: end a little shorter, so that none does; the step
                # across covers the rest (first order over ~1 us, its crossing bisected on
                # that extension: ~1e-12 of the state).
                for k in range(3):
                    hm = hk - PEEK_MARGINS[k]
                    if hm <= h_lo:
                        break
                    _stages(model, data, work, c_, a_, b_, t, y, f0, hm, K, y_stage, y_new,
                            counters)
                    gm = guard_single(model, data, work, g, t + hm, y_new)
                    if gm * pre > 0.0:
                        em = _error_norm(K, e_, y, y_new, hm, rtol, atol, n_err)
                        if em <= 1.0:
                            out[0] = hm
                            out[1] = h_hi
                            out[2] = gm
                            out[3] = g_hi_true
                            return em
            if ek > 1.0:
                out[0] = hk
                return ek
            if hk == h_hi:  # the estimated far end has not crossed: no crossing here
                out[0] = hk
                out[1] = -1.0
                return ek
            h_lo, g_lo_true, fa, err_lo = hk, gk, gk, ek
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            h_hi, g_hi_true, fb = hk, gk, gk
            far_known = True
            if side == -1:
                fa *= 0.5
            side = -1
        if h_hi - h_lo <= tol_t:
            if far_known or side == -1 or hk == h_hi:
                break
            far_known = True  # try the far end itself once
            hk = h_hi
            continue
        if side == -1 and gk == 0.0 and not zero_seen:
            zero_seen = True  # the root is exactly this length
            hk = _just_before(h_lo, h_hi, tol_t)
            continue
        hk = h_lo + (h_hi - h_lo) * fa / (fa - fb) if fa != fb else 0.5 * (h_lo + h_hi)
        if not (h_lo < hk < h_hi) or it % 8 == 7:
            hk = 0.5 * (h_lo + h_hi)
    if last_eval != h_lo and h_lo > 0.0:
        _stages(model, data, work, c_, a_, b_, t, y, f0, h_lo, K, y_stage, y_new, counters)
    out[0] = h_lo
    out[1] = h_hi
    out[2] = g_lo_true
    out[3] = g_hi_true
    return err_lo


@kernel
def _other_crossing(model, data, work, g_event, t, h, y, y_new, f0, f1, K, p_, g_prev, g_end,
                    ytmp, ignore_before):
    """Whether a guard other than ``g_event`` crosses on the step ``(t, y) -> y_new`` of
    length ``h`` (the last right-hand side was at its end)."""
    ng = model.guard_kind.shape[0]
    guard_values(model, data, work, t + h, y_new, g_end, True)
    for g in range(ng):
        if g != g_event and crossed(model.guard_direction[g], g_prev[g], g_end[g]):
            tl, _ = locate(model, data, work, g, model.guard_direction[g], t, h, y, y_new, f0,
                           f1, K, p_, g_prev[g], g_end[g], ytmp)
            if t + tl * h > ignore_before:
                return True
    return False


StepRecord = namedtuple("StepRecord", ["t", "h", "y0", "y1", "f1", "K", "con_state"])
"""Every accepted step, for a continuous extension of the whole run after it
(:meth:`inversim.engine.result.Result.at`): its start ``t`` and length ``h``, the state at
its start ``y0`` (projected) and end ``y1`` (before projection), the derivative there ``f1``,
its stages ``K`` (steps x stages x state) and the constraints' state at its start
(``con_state``: warm starts such as the nearest point on a curve, a friction lock's
anchor).  Empty arrays (0 rows): nothing is kept."""


def step_record(capacity: int, n_stages: int, n_state: int, n_constraints: int) -> StepRecord:
    """Uninitialized room for ``capacity`` steps (0: keep none)."""
    return StepRecord(np.empty(capacity), np.empty(capacity), np.empty((capacity, n_state)),
                      np.empty((capacity, n_state)), np.empty((capacity, n_state)),
                      np.empty((capacity, n_stages, n_state)),
                      np.empty((capacity, n_constraints)))


@kernel(inline=True)
def _keep_step(steps, pos, data, t, h, y, y_new, f1, K):
    """Record an accepted step at ``pos`` if steps are kept; returns the next position.
    ``data.con_state`` then holds the warm starts of the step's last stage, close to its
    start."""
    if steps.t.shape[0] == 0:
        return pos
    steps.t[pos] = t
    steps.h[pos] = h
    for i in range(y.shape[0]):
        steps.y0[pos, i] = y[i]
        steps.y1[pos, i] = y_new[i]
        steps.f1[pos, i] = f1[i]
    for s in range(K.shape[0]):
        for i in range(y.shape[0]):
            steps.K[pos, s, i] = K[s, i]
    for c in range(data.con_state.shape[0]):
        steps.con_state[pos, c] = data.con_state[c]
    return pos + 1


StepScratch = namedtuple("StepScratch", ["K", "y_new", "y_stage", "f0", "f1", "ytmp",
                                         "g_new", "ignored", "bracket"])
"""Scratch arrays of :func:`integrate` (from :func:`step_scratch`): passed in, so that the
loop is a kernel without numba's reference counting (which, around each call it made, cost
~7 % of chain4's compiled time)."""


def step_scratch(n_stages: int, n_state: int, n_guards: int) -> StepScratch:
    """Zeroed scratch for :func:`integrate`: a tableau of ``n_stages`` stages, a state of
    ``n_state`` entries (coordinates, velocities and the work integrals), ``n_guards``
    guards (at least one slot)."""
    g = max(n_guards, 1)
    return StepScratch(np.zeros((n_stages, n_state)), np.zeros(n_state), np.zeros(n_state),
                       np.zeros(n_state), np.zeros(n_state), np.zeros(n_state), np.zeros(g),
                       np.zeros(g, dtype=np.int64), np.zeros(4))


@kernel
def integrate(
    model, data, work, c_, a_, b_, e_, p_, error_order, adaptive,
    t0, t_end, y, h_in, rtol, atol, max_step, max_steps, proj_tol, proj_iter,
    t_eval, eval_pos, out_y, rec_t, rec_y, rec_pos, record_steps,
    counters, stats, g_prev, ignore_before, cross_end, restart, scratch, steps, step_pos,
):
    """Integrate in place from ``t0`` towards ``t_end``; ``scratch`` a :class:`StepScratch`
    for this tableau's stage count, the state's size and the model's guards.

    Returns ``(status, t, h_next, event_guard, eval_pos, rec_pos, step_pos)``; ``steps``
    (a :class:`StepRecord`, from ``step_pos`` on) receives every accepted step if it has
    room for any (``STATUS_RECORD_FULL`` when it is full).  ``counters`` (int64):
    steps, rejected, rhs evaluations, projection iterations, rank deficiency of the
    active rows at the last step; ``stats`` (float): largest
    position and velocity residual found before projection.  ``g_prev`` holds the guard values
    at ``t0`` on entry and at the returned time on exit, except after an event: the reset
    changes them, and the restart (``restart=2``) computes them anew.  Crossings located at or before
    ``ignore_before`` are the event just handled seen again through round-off (the reset and
    projection move a guard that sits at zero by ~1e-16) and are ignored.  ``restart`` 1:
    ``g_prev`` is computed here, at ``t0`` (from the first right-hand side's multipliers);
    2: the restart after an event, also arming the gaps that sit at zero
    (:func:`~inversim.engine.events.arm_open_gaps`) and taking the rank of the active rows
    at ``t0`` as the current one (one call from Python instead of three).
    """
    n = y.shape[0]
    ns = c_.shape[0]
    nq = model.mass.shape[0]
    ng = model.guard_kind.shape[0]
    n_err = 2 * nq
    K = scratch.K
    for s in range(ns):
        for i in range(n):
            K[s, i] = 0.0
    y_new = scratch.y_new
    y_stage = scratch.y_stage
    f0 = scratch.f0
    f1 = scratch.f1
    ytmp = scratch.ytmp
    g_new = scratch.g_new
    ignored = scratch.ignored  # crossings at the start, this step
    for g in range(ignored.shape[0]):
        ignored[g] = 0
    skip_g = -1  # a guard whose crossing the event location below put at the start
    bracket = scratch.bracket
    t = t0
    rhs(model, data, work, t, y, f0)
    counters[2] += 1
    if restart > 0:
        guard_values(model, data, work, t, y, g_prev, True)
        if restart == 2:
            arm_open_gaps(model, data, g_prev)
            counters[4] = work.rank[1]
    span = t_end - t0
    if span <= 0.0:
        return STATUS_DONE, t, h_in, -1, eval_pos, rec_pos, step_pos
    if adaptive:
        h = h_in if h_in > 0.0 else initial_step(
            model, data, work, t, y, f0, error_order, rtol, atol, max_step, span, y_new, f1)
    else:
        h = h_in
    h = min(h, max_step)
    # proportional-integral step control (Gustafsson; Hairer's DOPRI5 constants): the
    # integral part damps the step-size oscillation of a stability-limited step
    beta = 0.04 if error_order >= 4 else 0.0
    exponent = 1.0 / error_order - 0.75 * beta
    # first same as last: the last stage is at c = 1 with b = a, so it is f at the step's end
    fsal = adaptive and c_[ns - 1] == 1.0 and a_[ns - 1, 0] == b_[0]
    safety = 0.9
    err_old = 1e-4
    step_rejected = False
    factor = 1.0
    # A stop at a switch of the law in time (a driven point passing a curve join, a profile
    # knot): a stage exactly at it may see either side, so end just before it and step across
    # (as at an event), and restart past it.
    t_stop = t_end
    if cross_end:
        t_stop = t_end - (1e-11 + 1e-14 * abs(t_end))
        if t_stop <= t0:
            t_stop = t0
    h_wanted = h
    while True:
        if counters[0] >= max_steps:
            return STATUS_MAX_STEPS, t, h, -1, eval_pos, rec_pos, step_pos
        if record_steps and rec_pos >= rec_t.shape[0]:
            return STATUS_RECORD_FULL, t, h, -1, eval_pos, rec_pos, step_pos
        if steps.t.shape[0] > 0 and step_pos >= steps.t.shape[0]:
            return STATUS_RECORD_FULL, t, h, -1, eval_pos, rec_pos, step_pos
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        last = False
        if t_stop <= t:
            last = True
            break
        if t + h >= t_stop - min_step:
            h_wanted = h
            h = t_stop - t
            last = True
        if h < min_step:
            return STATUS_STEP_TOO_SMALL, t, h, -1, eval_pos, rec_pos, step_pos
        finite = _stages(model, data, work, c_, a_, b_, t, y, f0, h, K, y_stage, y_new,
                         counters)
        if not adaptive and not finite:
            return STATUS_NOT_FINITE, t, h, -1, eval_pos, rec_pos, step_pos
        err = 0.0
        factor = 1.0
        if adaptive:
            err = _error_norm(K, e_, y, y_new, h, rtol, atol, n_err) if finite else 1e10
            if err <= 1.0:
                if err == 0.0:
                    factor = 10.0
                else:
                    factor = min(10.0, max(0.2, safety * err ** -exponent * err_old ** beta))
                err_old = max(err, 1e-4)
                if step_rejected:
                    factor = min(1.0, factor)
        accurate = err <= 1.0
        # A step rejected by its error estimate may straddle a guard that marks a switch of
        # the law (a curve join's curvature, a stop's damping): its stages past the switch
        # make the estimate large however short the step, so that shrinking it alone closes
        # in on the switch in a long cascade of rejections.  Such a step still brackets the
        # crossing: it goes to the event location below, which recomputes it to end there.
        watch = ng > 0 and finite
        if not accurate and not watch:
            h *= _shrink(err, safety, exponent)
            counters[1] += 1
            step_rejected = True
            continue
        t_new = t_stop if last else t + h
        if fsal:
            for i in range(n):
                f1[i] = K[ns - 1, i]
        elif adaptive:
            rhs(model, data, work, t_new, y_new, f1)  # derivative at the end of the step
            counters[2] += 1
        else:
            # a fixed step drifts off the constraints by far more than round-off (no error
            # control): project its end first, so that one right-hand side there is both the
            # end derivative (dense output, guards) and the next step's first stage
            if not _project_step(model, data, work, t_new, y_new, proj_tol, proj_iter,
                                 counters, stats, False):
                for i in range(n):
                    y[i] = y_new[i]
                return STATUS_PROJECTION_FAILED, t_new, h, -1, eval_pos, rec_pos, step_pos
            rhs(model, data, work, t_new, y_new, f1)
            counters[2] += 1
        # events on the unprojected continuous extension
        event_g = -1
        for g in range(ng):
            ignored[g] = 0
        theta_event = 2.0
        theta_before = 2.0  # the event's bracket: its guard has not yet crossed here
        creeping = False
        rows_ready = adaptive  # work holds the rows of the right-hand side at (t_new, y_new)
        if watch:
            # the last right-hand side was at (t_new, y_new): its multipliers serve the guards
            guard_values(model, data, work, t_new, y_new, g_new, True)
            for g in range(ng):
                if not accurate and not _marks_a_switch(model.guard_kind[g]):
                    continue  # the rejection is the estimate's own: no switch spoils it
                if crossed(model.guard_direction[g], g_prev[g], g_new[g]):
                    rows_ready = False  # root finding evaluates other states
                    if g == skip_g:
                        ignored[g] = 1
                        if (accurate and model.guard_kind[g] == GUARD_UNILATERAL
                                and data.active[model.guard_index[g]] == 0
                                and abs(g_new[g]) > GAP_AT_ZERO):
                            creeping = True
                        continue
                    tl, tr = locate(model, data, work, g, model.guard_direction[g], t, h,
                                    y, y_new, f0, f1, K, p_, g_prev[g], g_new[g], ytmp)
                    if t + tl * h <= ignore_before:
                        ignored[g] = 1
                        continue
                    if tr < theta_event:
                        theta_event = tr
                        theta_before = tl
                        event_g = g
        if creeping:
            # A gap released at zero whose crossing at the start was taken for the event
            # just handled, and which has gone on past zero within this step: it closes
            # again (a limit of a stretched leg released with a multiplier that pulls, its
            # gap's own acceleration closing it).  The next step sees the crossing, as an
            # event at its start: shorten this one until the gap is still at zero at its end,
            # so that the limit closes again without going past it (one step of 1.7 ms took
            # a hip limit 1.4e-4 rad past its stop).
            h *= 0.25
            counters[1] += 1
            step_rejected = True
            continue
        if not accurate and event_g < 0:
            h *= _shrink(err, safety, exponent)
            counters[1] += 1
            step_rejected = True
            continue
        if event_g >= 0:
            pre = 1.0 if g_prev[event_g] > 0.0 else -1.0
            # the guard at the far end of the crossing located on this step's extension
            dense(y, y_new, f0, f1, K, p_, h, theta_event, ytmp)
            g_right = guard_single(model, data, work, event_g, t + theta_event * h, ytmp)
            if accurate and adaptive and p_.shape[0] > 0 and \
                    not _marks_a_switch(model.guard_kind[event_g]):
                # No switch of the law at this crossing (a gap, a multiplier, a friction
                # cone, a user event): the law changes only at the event, so this accurate
                # step's continuous extension holds across it, and the state just before
                # the crossing is the extension's at the near end of the crossing located
                # on it (to EVENT_TIME_TOLERANCE).  One right-hand side there, instead of
                # the step recomputed for each trial length (~3 trials of 6 stages each).
                h_event = theta_before * h
                t_at = t + h_event
                if h_event > 0.0:
                    eval_pos = _grid_outputs(t_eval, eval_pos, out_y, y, y_new, f0, f1, K, p_,
                                             t, h, t_at, ytmp)
                    # the whole step is kept: its extension is the run up to t_at
                    step_pos = _keep_step(steps, step_pos, data, t, h, y, y_new, f1, K)
                    dense(y, y_new, f0, f1, K, p_, h, theta_before, ytmp)
                    for i in range(n):
                        y_new[i] = ytmp[i]
                    # onto the constraints, the one whose multiplier reaches zero among
                    # them: the extension is off them by its error (~1e-9 at rtol 1e-6),
                    # and a released gap left that far shut would be closed again at once
                    project(model, data, work, t_at, y_new[:nq], y_new[nq:2 * nq], proj_tol,
                            proj_iter, True, False)
                    rhs(model, data, work, t_at, y_new, f1)
                    counters[2] += 1
                    bracket[2] = guard_single(model, data, work, event_g, t_at, y_new)
                else:
                    for i in range(n):
                        y_new[i] = y[i]
                        f1[i] = f0[i]
                    bracket[2] = g_prev[event_g]
                bracket[1] = theta_event * h
                bracket[3] = g_right
            else:
                # A switch of the law, or a rejected step: the state just before the
                # crossing, from the step recomputed to end there, all of whose stages lie
                # before it: where the guard marks a switch of the law, this step's stages
                # beyond it spoil its continuous extension there, and the work integrals
                # (outside the error norm) keep that error (a stage at c = 1 just past a join
                # cost 1e-5 J of the inverter's energy balance at rtol 1e-7).  The step's
                # length is found by root finding on the guard at its end, started from the
                # crossing on this step's extension (exact for an accurate step, an estimate
                # for a rejected one).
                tol_t = 10.0 * EVENT_TIME_TOLERANCE + 4e-16 * abs(t)
                err_event = _step_to_crossing(
                    model, data, work, c_, a_, b_, e_, event_g, pre, t, y, f0, theta_before * h,
                    g_prev[event_g], theta_event * h, g_right, K, y_stage, y_new, counters,
                    rtol, atol, n_err, tol_t, adaptive, accurate, bracket)
                h_event = bracket[0]
                if bracket[1] >= 0.0 and err_event <= 1.0 and t + h_event <= ignore_before:
                    # Located at the start after all (a rejected step's extension put it later):
                    # if the guard is already past zero there, this is the event just handled
                    # seen again through round-off (a gap released at 0 that opens only slowly);
                    # take its value there as the one before the step, and retake the step.
                    g_start = guard_single(model, data, work, event_g, t, y)
                    if g_start * pre <= 0.0:
                        skip_g = event_g
                        if not accurate:
                            h *= _shrink(err, safety, exponent)
                            counters[1] += 1
                            step_rejected = True
                        continue
                if adaptive and err_event > 1.0:
                    # the step to the crossing is itself too long for the tolerance
                    h = bracket[0] * _shrink(err_event, safety, exponent)
                    counters[1] += 1
                    step_rejected = True
                    continue
                if bracket[1] < 0.0:
                    # the rejected step's crossing was not there: take the accurate step that
                    # showed it as an ordinary one
                    h = h_event
                    continue
                t_at = t + h_event
                if h_event > 0.0:
                    if fsal:
                        for i in range(n):
                            f1[i] = K[ns - 1, i]
                    else:
                        rhs(model, data, work, t_at, y_new, f1)
                        counters[2] += 1
                    if _other_crossing(model, data, work, event_g, t, h_event, y, y_new, f0, f1, K,
                                       p_, g_prev, g_new, ytmp, ignore_before):
                        # another guard crossed first (the rejected step's extension put them in
                        # the wrong order): retake this shorter, accurate step and locate again
                        h = h_event
                        continue
                    step_pos = _keep_step(steps, step_pos, data, t, h_event, y, y_new, f1, K)
                    eval_pos = _grid_outputs(t_eval, eval_pos, out_y, y, y_new, f0, f1, K, p_,
                                             t, h_event, t_at, ytmp)
                else:
                    for i in range(n):
                        y_new[i] = y[i]
                        f1[i] = f0[i]
            # Then step across the switch, to the crossing estimated between this state and
            # the far side, plus 10 ps (first order: the error is (that time)^2 times the
            # rate of f before the switch, and 10 ps times its jump after it), so that the
            # restart, whose first stage is the derivative there, already sees the law after
            # the switch.
            g_at = bracket[2]
            t_right = t + bracket[1]
            g_right = bracket[3]
            t_star = t_at
            if g_right != g_at and t_right > t_at:
                t_star = t_at + (t_right - t_at) * g_at / (g_at - g_right)
            across = (t_star - t_at) + 1e-11 + 1e-14 * abs(t)
            # The estimate can fall short (the far end's value comes from an extension or a
            # trial with stages past the switch): the restart would then find the guard on
            # its old side and report the same crossing again (a curve join twice, 1.2e-10 s
            # apart, on the inverter at rtol 3e-6).  Go on until the guard has crossed.
            short = 0.0  # an extension of this length has not crossed yet
            for _ in range(16):
                for i in range(n):
                    y[i] = y_new[i] + across * f1[i]
                if guard_single(model, data, work, event_g, t_at + across, y) * pre <= 0.0:
                    break
                short = across
                across *= 2.0
            if across - short > 1e-10 * max(1.0, abs(t)):
                # A wide bracket (the step before the switch ended short of it, or the far
                # end's value was poor): bisect on the extension, so that the restart is not
                # carried past the switch under the old law.
                lo, hi = short, across
                for _ in range(60):
                    if hi - lo <= EVENT_TIME_TOLERANCE:
                        break
                    mid = 0.5 * (lo + hi)
                    for i in range(n):
                        y[i] = y_new[i] + mid * f1[i]
                    if guard_single(model, data, work, event_g, t_at + mid, y) * pre <= 0.0:
                        hi = mid
                    else:
                        lo = mid
                across = hi + 1e-11 + 1e-14 * abs(t)
                for i in range(n):
                    y[i] = y_new[i] + across * f1[i]
            t_hit = t_at + across
            while eval_pos < t_eval.shape[0] and t_eval[eval_pos] <= t_hit:
                _copy_row(out_y, eval_pos, y)
                eval_pos += 1
            counters[0] += 1
            if record_steps:
                rec_t[rec_pos] = t_hit
                _copy_row(rec_y, rec_pos, y)
                rec_pos += 1
            # restart with the step that reached the switch (a rejected one's length was the
            # controller's choice before the switch spoilt its estimate)
            h_next = h * max(factor, 0.2) if accurate else h
            return STATUS_EVENT, t_hit, h_next, event_g, eval_pos, rec_pos, step_pos
        # dense output on the user's grid
        eval_pos = _grid_outputs(t_eval, eval_pos, out_y, y, y_new, f0, f1, K, p_, t, h, t_new,
                                 ytmp)
        step_pos = _keep_step(steps, step_pos, data, t, h, y, y_new, f1, K)
        # accept, then (adaptive: the fixed step's end is projected already) project onto
        # the constraints
        for i in range(n):
            y[i] = y_new[i]
        if adaptive and not _project_step(model, data, work, t_new, y, proj_tol, proj_iter,
                                          counters, stats, rows_ready):
            return STATUS_PROJECTION_FAILED, t_new, h, -1, eval_pos, rec_pos, step_pos
        t = t_new
        counters[0] += 1
        for i in range(n):
            f0[i] = f1[i]
        # the guards at the projected state are those before projection (it moves the state
        # by the residual, ~1e-10, far below any guard's scale), as the derivative f0 is.
        # The gap of an open unilateral constraint whose crossing at the start was ignored
        # keeps its value from before the step: if it has really gone past zero (a gap
        # released at 0 that closes again), the next step sees the crossing, now as an
        # event (taking the value after the step, it went on unseen, once by 0.85 rad).
        for g in range(ng):
            if ignored[g] == 0 or not (model.guard_kind[g] == GUARD_UNILATERAL
                                       and data.active[model.guard_index[g]] == 0):
                g_prev[g] = g_new[g]
        skip_g = -1
        if record_steps:
            rec_t[rec_pos] = t
            _copy_row(rec_y, rec_pos, y)
            rec_pos += 1
        if work.rank[1] != counters[4]:
            counters[4] = work.rank[1]
            if adaptive:
                h = min(h * factor, max_step)
            return STATUS_RANK_CHANGE, t, h, -1, eval_pos, rec_pos, step_pos
        step_rejected = False
        if last:
            break
        if adaptive:
            h = min(h * factor, max_step)
    # t_stop reached
    if adaptive:
        h = min(max(h * factor, h_wanted), max_step)  # the clipped last step says little
    if cross_end and t < t_end:
        t_past = t_end + (t_end - t)
        for i in range(n):
            y[i] += (t_past - t) * f0[i]
        while eval_pos < t_eval.shape[0] and t_eval[eval_pos] <= t_past:
            _copy_row(out_y, eval_pos, y)
            eval_pos += 1
        t = t_past
    return STATUS_DONE, t, h, -1, eval_pos, rec_pos, step_pos
