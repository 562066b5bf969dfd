"""The simulation driver: assembly, the stepping loop between events, resets, outputs.

The numba loop (:mod:`~inversim.engine.integrate`) runs with a fixed constraint set and
returns at every event; here, in Python, the mode is changed (a contact releases or closes, a
joint reaches its limit), impacts are applied, the state is made consistent again and the loop
restarts.  Events are rare (a handful per run), so this costs little.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..units import UnitError, parse_quantity
from .assembly import assemble as assemble_state
from .dynamics import accelerations_entry as accelerations
from .dynamics import evaluate_constraint_entry as evaluate_constraint
from .dynamics import row_velocity_entry as row_velocity
from .events import first_shut_gap, project_and_probe
from .integrate import (
    N_EXTRA,
    STATUS_EVENT,
    STATUS_MAX_STEPS,
    STATUS_NOT_FINITE,
    STATUS_PROJECTION_FAILED,
    STATUS_RANK_CHANGE,
    STATUS_RECORD_FULL,
    STATUS_STEP_TOO_SMALL,
    integrate,
    step_record,
    step_scratch,
)
from .integrators import METHODS
from .outputs import evaluate_segments, impact
from .projection import project_entry as project
from .result import DenseOutput, Event, Result
from .system import CompiledSystem, System
from .types import (
    GUARD_COORDINATE,
    GUARD_CURVE_JOIN,
    GUARD_FRICTION,
    GUARD_SEGMENT_END,
    GUARD_STOP,
    GUARD_UNILATERAL,
    GUARD_VELOCITY,
)

__all__ = ["simulate", "SimulationError"]

FAILURES = {
    STATUS_STEP_TOO_SMALL: "step size became too small",
    STATUS_MAX_STEPS: "maximum number of steps reached",
    STATUS_NOT_FINITE: "the state became non-finite",
    STATUS_PROJECTION_FAILED: "projection onto the constraints did not converge",
}


class SimulationError(ValueError):
    """Bad simulation settings (not a numerical outcome: those are a Result's status)."""


def simulate(
    system: System | CompiledSystem,
    t_end: float | str,
    *,
    t_start: float | str = 0.0,
    t_eval=None,
    method: str = "dopri5",
    rtol: float = 1e-9,
    atol: float = 1e-11,
    step: float | str | None = None,
    max_step: float | str = math.inf,
    max_steps: int = 1_000_000,
    max_events: int = 10_000,
    assemble: bool = True,
    fixed=(),
    projection_tolerance: float = 1e-13,
    rest_velocity: float = 1e-3,
    q0=None,
    qd0=None,
    data=None,
    event_points: bool = False,
    dense_output: bool = False,
) -> Result:
    """Simulate a system from ``t_start`` to ``t_end``.

    Parameters
    ----------
    system : System or CompiledSystem
    t_end, t_start : float or str
        End and start time, s, or a quantity such as ``"1.5 s"`` or ``"200 ms"`` (as are
        ``step`` and ``max_step``).
    t_eval : array_like, optional
        Output times, s (1-D, finite, within ``[t_start, t_end]``, increasing); by default
        every accepted step.
    method : {"dopri5", "tsit5", "rk4", "srk46"}
        Dormand-Prince 5(4) or Tsitouras 5(4) with error control (``rtol``, ``atol``), or
        with the fixed ``step``: classical Runge-Kutta, or ``srk46`` (fourth order, six
        stages, stable on the negative real axis to ``h lambda = -9.03`` against RK4's
        -2.79: for steps limited by a stiff damped mode, see
        :mod:`~inversim.engine.integrators.srk46`).  ``step`` with an adaptive method
        fixes its step too; it may not be longer than ``t_end - t_start``.
    rtol, atol : float
        Relative and absolute tolerance; ``atol`` is one number for every coordinate and
        velocity (m, rad, m/s, rad/s).
    max_step : float
        Largest step, s (adaptive methods).
    assemble : bool
        Move the initial coordinates and velocities onto the constraints first (see
        :func:`~inversim.engine.assembly.assemble`, ``fixed`` is passed to it).
    projection_tolerance : float
        Position residual (m, rad) the projection after each step iterates down to.
    rest_velocity : float
        m/s or rad/s along the constraint's row.  An impact whose rebound (restitution
        times approach velocity) would be slower than this is plastic: the constraint stays
        closed, as a resting contact.  Without it a restitution > 0 under a steady load gives
        an infinite sequence of ever smaller bounces in finite time (Zeno), and the run stops.
    q0, qd0, data
        Initial coordinates, velocities and mode flags instead of the system's.
    event_points : bool
        With ``t_eval``, also output the state on both sides of every event, at its time:
        just before it (in the mode before it) and just after its reset (in the new mode).
        A force growing into an impact or a limit peaks there, between output times, and
        a grid alone can miss most of it (the inverter's toe force: 375 N on a 2 ms grid,
        1190 N at the ankle limit's impact).  ``Result.at_event`` marks these points; the
        times are then non-decreasing (each event's time appears twice).  Without
        ``t_eval`` every accepted step is output, and the events are always included.
    dense_output : bool
        Keep every accepted step (its stages and states, ~4 kB per step for the inverter), so that
        :meth:`Result.at` evaluates the run at any time afterwards on the integrator's own
        continuous extension, e.g. to find where a force peaks between output times.

    Returns
    -------
    Result
        Its ``status`` says whether the run reached ``t_end``; numerical trouble is reported
        there, not raised.

    Examples
    --------
    >>> from inversim.engine import System, simulate
    >>> s = System()
    >>> ball = s.add_body("ball", mass=1.0, inertia=1e-3, position=(0.0, 0.0))
    >>> r = simulate(s, 0.5, t_eval=[0.0, 0.5])
    >>> round(float(r.coordinate("ball.y")[-1]), 6)   # free fall: -g t^2 / 2
    -1.22625
    """
    if not isinstance(system, System | CompiledSystem):
        raise SimulationError(f"system must be a System or CompiledSystem, got {type(system)}")
    if not isinstance(method, str) or method not in METHODS:
        raise SimulationError(f"method = {method!r}; valid: {', '.join(METHODS)}")
    # every setting as a Python float or int before it reaches the kernels: numba compiles
    # a new specialization (minutes) for an argument of another type, e.g. an int rtol
    t_start, t_end = _seconds(t_start, "t_start"), _seconds(t_end, "t_end")
    if not math.isfinite(t_start):
        raise SimulationError(f"t_start = {t_start!r} s must be finite")
    if not (math.isfinite(t_end) and t_end > t_start):
        raise SimulationError(f"t_end = {t_end!r} s must be finite and > t_start = {t_start} s")
    tab = METHODS[method]
    adaptive = tab.adaptive and step is None
    if step is not None:
        step = _seconds(step, "step")
        if not (step > 0 and math.isfinite(step)):
            raise SimulationError(f"step = {step!r} s; a positive step is required")
        span = t_end - t_start
        # the loop would shorten it to the span without a word: one step, not the one asked
        if step > span * (1 + 1e-9):
            raise SimulationError(
                f"step = {step:g} s is longer than the run, t_end - t_start = {span:g} s; "
                f"give a step of at most {span:g} s")
    if not tab.adaptive and step is None:
        raise SimulationError(f"method {method!r} is fixed-step: give step (s)")
    rest_velocity = _number(rest_velocity, "rest_velocity", "a number (m/s or rad/s)")
    if not (rest_velocity >= 0 and math.isfinite(rest_velocity)):
        raise SimulationError(f"rest_velocity = {rest_velocity!r}; a finite value >= 0 (m/s "
                              "or rad/s) is required")
    rtol = _number(rtol, "rtol", "a positive number")
    atol = _number(atol, "atol", "a positive number: one absolute tolerance for every "
                   "coordinate and velocity (per-component atol is not supported)")
    projection_tolerance = _number(projection_tolerance, "projection_tolerance",
                                   "a positive number (m, rad)")
    for name, v in (("rtol", rtol), ("atol", atol),
                    ("projection_tolerance", projection_tolerance)):
        if not (v > 0 and math.isfinite(v)):
            raise SimulationError(f"{name} = {v!r}; a positive tolerance is required")
    max_step = _seconds(max_step, "max_step")
    if not max_step > 0:
        raise SimulationError(f"max_step = {max_step!r} s; it must be > 0")
    max_steps = _count(max_steps, "max_steps", 1)
    max_events = _count(max_events, "max_events", 0)
    compiled = system.compile() if isinstance(system, System) else system
    q0 = _state_vector(compiled, q0, "q0", "coordinates")
    qd0 = _state_vector(compiled, qd0, "qd0", "velocities")
    record_steps = t_eval is None
    if not record_steps:
        t_eval_arr = _output_times(t_eval)
        if t_eval_arr[0] < t_start - 1e-12 or t_eval_arr[-1] > t_end + 1e-12:
            raise SimulationError(
                f"t_eval spans [{t_eval_arr[0]}, {t_eval_arr[-1]}] s, outside "
                f"[t_start, t_end] = [{t_start}, {t_end}] s")
    model = compiled.model
    data = data if data is not None else compiled.new_data()
    work = compiled.borrow_work()
    report = None
    if assemble:
        q, qd, report = assemble_state(compiled, data, t_start, q0, qd0, fixed=fixed,
                                       work=work)
    else:
        q = np.array(compiled.q0 if q0 is None else q0, dtype=float)
        qd = np.array(compiled.qd0 if qd0 is None else qd0, dtype=float)
    y = np.concatenate([q, qd, np.zeros(N_EXTRA)])
    ny = y.size
    if record_steps:
        t_eval_arr = np.zeros(0)
        cap = 1024
    else:
        cap = 1
    out_y = np.zeros((t_eval_arr.size, ny))
    rec_t = np.zeros(cap)
    rec_y = np.zeros((cap, ny))
    counters = np.zeros(5, dtype=np.int64)
    stats = np.zeros(2)
    ng = model.guard_kind.shape[0]
    g_prev = np.zeros(max(ng, 1))
    scratch = step_scratch(tab.c.shape[0], ny, ng)
    # room for the steps of most runs at once (np.empty: pages are touched only when
    # written): a full record returns from the loop, and the restart takes slightly
    # different steps than an uninterrupted loop would (within the tolerance)
    steps = step_record(1024 if dense_output else 0, tab.c.shape[0], ny,
                        model.con_kind.shape[0])
    step_pos = 0
    step_segment: list[int] = [0]  # the first step of each segment
    events: list[Event] = []
    # with event_points: (grid points before it, time, state before, state after) per event
    event_rows: list[tuple[int, float, np.ndarray, np.ndarray]] = []
    impact_losses: list[list] = []  # [time, energy lost, first output after, drive work]
    scale = _force_scale(compiled)
    driver = _Driver(compiled, data, work, events, impact_losses, scale, projection_tolerance,
                     rest_velocity)

    t = t_start
    driver.settle(t, y, first=True)
    if record_steps:
        rec_t[0] = t
        rec_y[0] = y
    rec_pos = 1 if record_steps else 0
    eval_pos = 0
    data.frc_state[:] = compiled.force_modes(y)  # stops the initial state penetrates
    segments = [(0, data.active.copy(), data.con_state.copy(), data.slip_sign.copy(),
                 data.frc_state.copy())]
    counters[4] = driver.rank  # of the settled mode's rows (the stops' modes change no row)
    if counters[4] > 0:
        events.append(driver.rank_event(t, y, int(counters[4])))
    stops = sorted({tb for tb, _ in compiled.time_breakpoints if t_start < tb < t_end}) + [t_end]
    stop_i = 0
    h = step if step is not None else 0.0
    status, message = "success", f"reached t_end = {t_end} s"
    if driver.unsettled:
        status, message = "failed", driver.unsettled
    n_events = 0
    ignore_before = -math.inf
    restart = 1  # integrate() computes the guards at the start (2: and re-arms, after an event)
    while status == "success":
        target = stops[stop_i]
        code, t, h_next, g_hit, eval_pos, rec_pos, step_pos = integrate(
            model, data, work, tab.c, tab.a, tab.b, tab.e, tab.p, tab.error_order, adaptive,
            t, target, y, h, rtol, atol, max_step, max_steps, projection_tolerance, 20,
            t_eval_arr, eval_pos, out_y, rec_t, rec_y, rec_pos, record_steps, counters, stats,
            g_prev, ignore_before, stop_i < len(stops) - 1, restart, scratch, steps,
            step_pos,
        )
        ignore_before = -math.inf
        restart = 0
        if adaptive:
            h = h_next
        if code == STATUS_RECORD_FULL:
            if record_steps and rec_pos >= rec_t.size:
                rec_t = np.concatenate([rec_t, np.zeros(rec_t.size)])
                rec_y = np.vstack([rec_y, np.zeros_like(rec_y)])
            if dense_output and step_pos >= steps.t.size:
                steps = type(steps)(*(np.concatenate([a, np.empty_like(a)]) for a in steps))
            continue
        if code in FAILURES:
            status = "failed"
            message = f"{FAILURES[code]} at t = {t:.9g} s" + _near_singular(compiled, data,
                                                                              work, t, y)
            break
        if code == STATUS_RANK_CHANGE:
            events.append(driver.rank_event(t, y, int(work.rank[1])))
        if code == STATUS_EVENT:
            n_events += 1
            if n_events > max_events:
                status, message = "failed", f"more than max_events = {max_events} events " \
                    f"(chattering contact?) by t = {t:.9g} s"
                break
            before = y.copy() if event_points and not record_steps else None
            terminal = driver.handle(int(g_hit), t, y)
            if driver.unsettled:
                status, message = "failed", driver.unsettled
                break
            out_index = eval_pos if not record_steps else rec_pos - 1
            if before is not None:
                # the new mode's first point is the state after the event, in the merged
                # numbering (every earlier event adds two points before the grid's)
                event_rows.append((eval_pos, t, before, y.copy()))
                out_index = eval_pos + 2 * len(event_rows) - 1
            if record_steps:
                # the point at the event belongs to the old mode; repeat it for the new one
                if rec_pos >= rec_t.size:
                    rec_t = np.concatenate([rec_t, np.zeros(rec_t.size)])
                    rec_y = np.vstack([rec_y, np.zeros_like(rec_y)])
                rec_t[rec_pos] = t
                rec_y[rec_pos] = y
                rec_pos += 1
                out_index = rec_pos - 1
            segments.append((out_index, data.active.copy(), data.con_state.copy(),
                             data.slip_sign.copy(), data.frc_state.copy()))
            step_segment.append(step_pos)
            for entry in impact_losses:
                if entry[2] is None:
                    entry[2] = out_index
            restart = 2
            ignore_before = t + 1e-12 * max(1.0, abs(t))
            if terminal:
                status = "terminated"
                message = f"terminal event {compiled.guards[g_hit].name!r} at t = {t:.9g} s"
                break
            continue
        if t >= target - 1e-15 * max(1.0, abs(target)):
            if stop_i == len(stops) - 1:
                break
            stop_i += 1
    if record_steps:
        ts = rec_t[:rec_pos].copy()
        ys = rec_y[:rec_pos].copy()
        at_event = np.zeros(ts.size, dtype=bool)
        for seg in segments[1:]:  # a restart's first point and the one before it
            at_event[max(seg[0] - 1, 0):seg[0] + 1] = True
    else:
        n_out = eval_pos
        ts, ys, at_event = _merge_event_rows(t_eval_arr[:n_out], out_y[:n_out], event_rows)
    counters_out = {
        "steps": int(counters[0]), "rejected_steps": int(counters[1]),
        "rhs_evaluations": int(counters[2]), "projection_iterations": int(counters[3]),
        "events": len(events), "max_drift_position": float(stats[0]),
        "max_drift_velocity": float(stats[1]),
    }
    result = _collect(compiled, data, work, ts, ys, segments, events, impact_losses, status,
                      message, counters_out, report, projection_tolerance)
    result.at_event = at_event
    if dense_output:
        first = np.array(step_segment, dtype=np.int64)
        which = np.searchsorted(first, np.arange(step_pos), side="right") - 1
        # views: the record was allocated for this run (and its unwritten pages never
        # touched), so nothing needs copying
        result.dense = DenseOutput(tab.p, *(a[:step_pos] for a in steps), which,
                                   [seg[1:] for seg in segments], impact_losses,
                                   projection_tolerance)
    compiled.return_work(work)  # nothing of the run refers to it any more
    return result


class _Driver:
    """Mode changes and resets between integration calls."""

    def __init__(self, compiled, data, work, events, impact_losses, scale, tol, rest_velocity):
        self.c = compiled
        self.model = compiled.model
        self.data = data
        self.work = work
        self.events = events
        self.impact_losses = impact_losses
        self.lam_tol = 1e-10 * scale
        self.tol = tol
        self.rest_velocity = rest_velocity
        self.unsettled: str | None = None  # why settle() failed, if it did
        # contacts whose lock let go at the instant being settled (see settle())
        self.just_slipped: set[int] = set()
        self.rank = 0  # rank deficiency of the active rows when settle() last looked
        self.nq = compiled.n_coordinates
        model = compiled.model
        self.unilateral_list = np.nonzero(model.con_unilateral)[0].tolist()
        self.with_friction = [int(c) for c in np.nonzero(model.con_friction_partner >= 0)[0]]

    def kinetic(self, y) -> float:
        qd = y[self.nq:2 * self.nq]
        return 0.5 * float(np.dot(self.model.mass, qd * qd))

    def project(self, t, y, velocities=True):
        nq = self.nq
        project(self.model, self.data, self.work, t, y[:nq], y[nq:2 * nq], self.tol, 20,
                velocities)

    def release(self, c: int, t: float, reason: str, value: float) -> None:
        d = self.data
        d.active[c] = 0
        name = self.c.constraint_names[c]
        self.events.append(Event(t, name, "released", {"multiplier": value, "why": reason}))
        for k in np.nonzero(self.model.con_follows == c)[0]:
            if d.active[k]:
                d.active[k] = 0
                self.events.append(Event(t, self.c.constraint_names[k], "released",
                                         {"why": f"follows {name}"}))

    def close(self, c: int, t: float, y) -> None:
        """Activate constraint ``c`` with an impact (Newton's law, its restitution; plastic if
        the rebound would be slower than ``rest_velocity``)."""
        d, nq = self.data, self.nq
        d.active[c] = 1
        t_before = self.kinetic(y)
        mask = np.zeros(self.model.con_kind.shape[0], dtype=np.int64)
        mask[c] = 1
        self.project(t, y, velocities=False)  # the impact law sets the velocities
        e = float(self.model.con_restitution[c])
        approach = self.row_rate(c, t, y)  # the gap's rate, < 0 closing
        restitution = self.model.con_restitution
        resting = e > 0.0 and e * abs(approach) < self.rest_velocity
        if resting:
            restitution = restitution.copy()
            restitution[c] = 0.0
            e = 0.0
        m = impact(self.model, d, self.work, t, y[:nq], y[nq:2 * nq], mask, restitution)
        # impulses on driven (rheonomic) rows do work: -Lambda . Phi_t
        drive_work = -float(np.dot(self.work.lam[:m], self.work.phit[:m]))
        loss = t_before - self.kinetic(y) + drive_work
        self.impact_losses.append([t, loss, None, drive_work])  # index filled in by the loop
        name = self.c.constraint_names[c]
        detail = {"energy_lost": loss, "restitution": e, "drive_impulse_work": drive_work,
                  "approach_velocity": approach}
        if resting:
            detail["resting"] = f"rebound slower than rest_velocity = {self.rest_velocity:g}"
        self.events.append(Event(t, name, "closed", detail))
        if e > 0.0:
            d.active[c] = 0  # it bounces: the gap opens again at once
            self.events.append(Event(t, name, "bounced", {}))

    def row_rate(self, p: int, t: float, y) -> float:
        """Rate of the one-row constraint ``p`` (``Phi_q qd + Phi_t``): the velocity along a
        tangential lock, or a gap's rate."""
        nq = self.nq
        return float(row_velocity(self.model, self.data, self.work, p, t, y[:nq],
                                  y[nq:2 * nq]))

    def slip(self, c: int, t: float, y, lam_t: float) -> None:
        """The lock of contact ``c`` lets go: friction keeps the direction of its force."""
        p = int(self.model.con_friction_partner[c])
        self.just_slipped.add(c)
        self.data.slip_sign[c] = 1.0 if lam_t > 0 else -1.0
        self.data.active[p] = 0
        self.events.append(Event(t, self.c.constraint_names[p], "slip",
                                 {"tangential_force": lam_t}))

    def stick(self, c: int, t: float, y) -> None:
        """The slip stopped: the lock of contact ``c`` holds again where the body is."""
        model, nq = self.model, self.nq
        p = int(model.con_friction_partner[c])
        scratch = self.work.phi.shape[0] - 1
        evaluate_constraint(model, self.data, self.work, p, t, y[:nq], y[nq:2 * nq], scratch)
        self.data.con_state[p] += float(model.con_float[p, 7]) * float(self.work.phi[scratch])
        self.data.active[p] = 1
        self.events.append(Event(t, self.c.constraint_names[p], "stick", {}))

    def multiplier_of(self, c: int, m: int) -> float:
        return float(self.multipliers(m)[c])

    def multipliers(self, m: int) -> np.ndarray:
        """Every constraint's multiplier (its first row's) from the last accelerations with
        ``m`` rows; 0 for the inactive ones."""
        lam = np.zeros(self.model.con_kind.shape[0])
        previous = -1
        # a constraint's rows are contiguous; a plain loop over <= a few dozen rows is
        # several times cheaper than the numpy masks it replaced (called at every event)
        for c, value in zip(self.work.row_con[:m].tolist(), self.work.lam[:m].tolist(),
                            strict=True):
            if c != previous:
                lam[c] = value
                previous = c
        return lam

    def settle(self, t: float, y, first: bool = False) -> None:
        """Make the mode consistent at ``t``: release unilateral constraints that would pull,
        close gaps that are shut (with an impact if approaching)."""
        model, d, nq = self.model, self.data, self.nq
        qdd = np.empty(nq)
        lam_c = np.empty(model.con_kind.shape[0])
        for _ in range(4 * max(1, model.con_kind.shape[0])):
            # project, then close the gaps found shut, in constraint order (each impact moves
            # the state the next gap is measured at); a follower only closes through its own
            # event, never by being found shut at a restart (its master may have come back far
            # past its gap).  Projection, the first gap and (none shut) the accelerations are
            # one call.
            c, m = project_and_probe(model, d, self.work, t, y[:nq], y[nq:2 * nq], self.tol,
                                     20, -1e-9, qdd, lam_c)
            changed = False
            lam = lam_c
            if c >= 0:
                while c >= 0:
                    self.close(int(c), t, y)
                    changed = True
                    c = first_shut_gap(model, d, self.work, t, y[:nq], y[nq:2 * nq], c + 1,
                                       -1e-9)
                m = accelerations(model, d, self.work, t, y[:nq], y[nq:2 * nq], qdd)
                lam = self.multipliers(m)
            self.rank = int(self.work.rank[1])
            # the held unilateral constraint pulling hardest, the first of equal ones (a loop
            # over the few of them: cheaper than numpy's masks at every event)
            worst_c, worst = -1, 0.0
            active = d.active
            for u in self.unilateral_list:
                if active[u] == 1 and (worst_c < 0 or lam[u] < worst):
                    worst_c, worst = u, float(lam[u])
            if worst < -self.lam_tol:  # (then worst_c is that constraint)
                self.release(worst_c, t, "multiplier negative at start" if first else
                             "multiplier negative after a mode change", worst)
                changed = True
            for c in self.with_friction:
                p = int(model.con_friction_partner[c])
                if changed or not d.active[c]:
                    continue
                if d.active[p]:
                    lam_n = float(lam[c])
                    lam_t = float(lam[p])
                    if model.con_friction[c] * lam_n - abs(lam_t) < -self.lam_tol:
                        self.slip(c, t, y, lam_t)
                        changed = True
                else:
                    if c in self.just_slipped:
                        # Its slip begins at this instant, where the friction force reached
                        # the cone: slip on, friction keeping the direction of its force.
                        # Its rate along the lock is the integrator's drift here (~1e-7 m/s
                        # at rtol 1e-6), and the cone test below holds within round-off at
                        # the crossing, so either test would stick it again at once and it
                        # would then stick with the friction force beyond the cone unseen,
                        # its guard starting at <= 0 (inverter, mu = 0.8: 2.2 N over 25 ms).
                        # A graze (the force touching the cone and going back in) slips
                        # briefly instead, until its slip-stops guard sticks it again.
                        continue
                    v = self.row_rate(p, t, y)
                    if abs(v) > 1e-12:
                        d.slip_sign[c] = -1.0 if v > 0 else 1.0  # friction opposes the slip
                        continue
                    # at rest on the surface: stick if the cone can hold it, else slip on
                    d.active[p] = 1
                    m2 = accelerations(model, d, self.work, t, y[:nq], y[nq:2 * nq], qdd)
                    lam_n, lam_t = self.multiplier_of(c, m2), self.multiplier_of(p, m2)
                    d.active[p] = 0
                    if model.con_friction[c] * lam_n - abs(lam_t) >= -self.lam_tol:
                        self.stick(c, t, y)
                        changed = True
                    else:
                        d.slip_sign[c] = 1.0 if lam_t > 0 else -1.0
            if not changed:
                return
        # Gaps found shut that then pull when closed, again and again: the active rows are
        # (nearly) singular there, so no consistent mode exists at this state.
        at_t = [e for e in self.events if e.time == t and e.kind in ("closed", "released")]
        names = ", ".join(dict.fromkeys(e.element for e in at_t))
        self.unsettled = (
            f"the mode could not be made consistent at t = {t:.9g} s: {names} kept closing "
            f"shut and releasing with a pulling multiplier ({len(at_t)} times), a singular "
            "contact configuration (e.g. several limits of a stretched leg at once)")

    def handle(self, g: int, t: float, y) -> bool:
        """Apply the reset of guard ``g``; returns whether the run stops."""
        self.just_slipped.clear()
        model = self.model
        kind = int(model.guard_kind[g])
        idx = int(model.guard_index[g])
        guard = self.c.guards[g]
        if kind == GUARD_UNILATERAL:
            if self.data.active[idx]:
                self.release(idx, t, "multiplier reached zero", 0.0)
            else:
                self.close(idx, t, y)
        elif kind == GUARD_SEGMENT_END:
            nq = self.nq
            m = accelerations(model, self.data, self.work, t, y[:nq], y[nq:2 * nq],
                              np.empty(nq))
            self.release(idx, t, "slid off the end of the segment", self.multiplier_of(idx, m))
        elif kind == GUARD_CURVE_JOIN:
            self.events.append(Event(t, guard.element, "curve_join",
                                     {"arc_length": float(model.guard_value[g])}))
        elif kind == GUARD_FRICTION:
            p = int(model.con_friction_partner[idx])
            if self.data.active[p]:
                nq = self.nq
                m = accelerations(model, self.data, self.work, t, y[:nq], y[nq:2 * nq],
                                  np.empty(nq))
                self.slip(idx, t, y, self.multiplier_of(p, m))
            else:
                self.stick(idx, t, y)
        elif kind == GUARD_STOP:
            nq = self.nq
            w = y[nq:2 * nq]
            bb, ba = int(model.frc_int[idx, 0]), int(model.frc_int[idx, 1])
            rate = float(model.frc_float[idx, 1]) * ((w[3 * bb + 2] if bb >= 0 else 0.0)
                                                     - (w[3 * ba + 2] if ba >= 0 else 0.0))
            engaged = rate < 0.0
            self.data.frc_state[idx] = 1.0 if engaged else 0.0
            self.events.append(Event(t, guard.element, "engaged" if engaged else "left",
                                     {"rate": rate}))
        elif kind in (GUARD_COORDINATE, GUARD_VELOCITY):
            self.events.append(Event(t, guard.name, "user", {"terminal": guard.terminal}))
        self.settle(t, y)
        return bool(guard.terminal)

    def rank_event(self, t: float, y, deficiency: int) -> Event:
        from .assembly import _rows, dependent_constraints

        nq = self.nq
        J, _, _, row_con = _rows(self.c, self.data, self.work, t, y[:nq], y[nq:2 * nq])
        names = dependent_constraints(self.c, J, row_con, tol=1e-4)
        what = "singular" if deficiency > 0 else "regular again"
        if names == [] and deficiency == 0:
            names = []
        return Event(t, ", ".join(names) if names else "constraints", "rank_change",
                     {"rank_deficiency": deficiency, "configuration": what,
                      "elements": names})


def _number(value, name: str, what: str) -> float:
    """``value`` as a float, or a TypeError saying what ``name`` must be."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} = {value!r} ({type(value).__name__}); {name} must be {what}")
    return float(value)


def _seconds(value, name: str) -> float:
    """A time in s: a number, or a quantity string such as ``"1.5 s"`` (units stay at the
    edges: :mod:`inversim.units` is a shared helper below the engine)."""
    if isinstance(value, str):
        try:
            return parse_quantity(value, "s", name=name)
        except UnitError as exc:
            raise SimulationError(str(exc)) from None
    return _number(value, name, "a time in s: a number or a quantity string such as '1.5 s'")


def _count(value, name: str, least: int) -> int:
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    ok = (isinstance(value, numbers.Real) and not isinstance(value, bool)
          and math.isfinite(value) and float(value).is_integer() and value >= least)
    if not ok:
        raise SimulationError(f"{name} = {value!r}; a whole number >= {least} is required")
    return int(value)


def _state_vector(compiled, value, name: str, what: str):
    """Initial ``q0``/``qd0`` as a float array of the model's length (None: the system's)."""
    if value is None:
        return None
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SimulationError(f"{name}: {exc}; give one number per coordinate") from None
    names = compiled.coordinate_names
    n = len(names)
    if a.shape != (n,):
        listed = ", ".join(names) if n <= 12 else f"{names[0]}, {names[1]}, ..., {names[-1]}"
        raise SimulationError(f"{name} has shape {a.shape}; the model has {n} coordinates "
                              f"({listed}): give {n} {what}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        i = int(bad[0])
        raise SimulationError(f"{name}[{i}] ({names[i]}) = {float(a[i])} is not finite")
    return a


def _output_times(t_eval) -> np.ndarray:
    """``t_eval`` checked: 1-D (or one time), finite, strictly increasing."""
    try:
        t = np.asarray(t_eval, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SimulationError(f"t_eval: {exc}; give output times in s (numbers)") from None
    if t.ndim > 1:
        raise SimulationError(f"t_eval has shape {t.shape}; give a 1-D sequence of output "
                              "times (s)")
    t = t.ravel()  # a single time
    if t.size == 0:
        raise SimulationError("t_eval is empty; give output times or None for every step")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise SimulationError(f"t_eval[{i}] = {float(t[i])} is not finite; output times must "
                              "be finite")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0])
        raise SimulationError(f"t_eval must be strictly increasing; t_eval[{i + 1}] = "
                              f"{float(t[i + 1])} s follows t_eval[{i}] = {float(t[i])} s")
    return t


def _near_singular(compiled, data, work, t, y, threshold: float = 1e-2) -> str:
    """Why a run may have stalled: the active rows nearly dependent at ``(t, y)`` (a toggle
    or dead-centre position, a limb stretched straight), as text naming the constraints
    whose rows make up the near-dependence; empty if the rows are well conditioned."""
    from .assembly import _rows, normalized_svd

    nq = compiled.n_coordinates
    if not np.all(np.isfinite(y[:2 * nq])):
        return ""
    J, phi, _, row_con = _rows(compiled, data, work, t, y[:nq], y[nq:2 * nq])
    if J.shape[0] == 0 or np.abs(phi).max() > 1e-6:
        return ""  # off the constraints (a projection gave up): no reliable diagnosis
    u, sv = normalized_svd(J)
    if sv.size < J.shape[0]:
        ratio, vector = 0.0, u[:, sv.size]
    else:
        ratio, vector = float(sv[-1] / sv[0]), u[:, -1]
    if ratio >= threshold:
        return ""
    involved = sorted({int(row_con[i]) for i in np.nonzero(np.abs(vector) > 0.1)[0]})
    names = ", ".join(compiled.constraint_names[c] for c in involved)
    return (f"; the configuration is near-singular there (smallest relative singular value of "
            f"the constraint Jacobian {ratio:.1e}; nearly dependent: {names}), e.g. a linkage "
            "at a toggle (dead-centre) position")


def evaluate_at(result: Result, times) -> Result:
    """:meth:`Result.at`: ``result`` evaluated at ``times`` on its kept steps."""
    d = result.dense
    if d is None:
        raise SimulationError("this result kept no steps: simulate(..., dense_output=True) "
                              "is needed to evaluate it between output times")
    ts = np.asarray(times, dtype=float).ravel()
    if d.t.size == 0:
        raise SimulationError("this result has no accepted step to evaluate")
    # the run ends at its last output: after an event (or before a time stop) its state
    # was carried a step of <= 1 us further on first order, where the last step's end stands
    t_first = float(d.t[0])
    t_last = float(d.t[-1] + d.h[-1])
    last_output = float(result.t[-1]) if result.t.size else -math.inf
    if result.events and result.events[-1].time >= float(d.t[-1]):
        # the last kept step holds the last event (a crossing taken from a step's extension
        # keeps that whole step): the run went no further than the event
        t_last = min(t_last, max(result.events[-1].time, last_output))
    t_last = max(t_last, last_output)
    if ts.size and not (ts.min() >= t_first - 1e-12 and ts.max() <= t_last + 1e-12):
        raise SimulationError(f"times span [{ts.min()}, {ts.max()}] s, outside the run "
                              f"[{t_first}, {t_last}] s")
    if np.any(np.diff(ts) < 0):
        raise SimulationError("times must be non-decreasing")
    compiled = result.compiled
    ys, k = d.states(ts)
    # consecutive points in one mode and in the same or neighbouring steps are evaluated as
    # one segment, in the mode of their steps, from the constraints' state (warm starts)
    # of the first one's step; a jump to a distant step starts a new one, so that every
    # warm start stays close to its point
    segments = []
    previous = 0
    for i, step in enumerate(k.tolist()):
        if i == 0 or step - previous > 1 or d.segment[step] != d.segment[previous]:
            active, _, slip_sign, frc_state = d.modes[d.segment[step]]
            segments.append((i, active, d.con_state[step], slip_sign, frc_state))
        previous = step
    # an impact's loss counts after its time (a time at an event is before it, see at())
    losses = [[t, e, int(np.searchsorted(ts, t, side="right")), w]
              for t, e, _, w in d.impact_losses]
    work = compiled.borrow_work()
    counters = dict(result.counters)
    sub = _collect(compiled, None, work, ts, ys, segments or [(0, *d.modes[0])], [], losses,
                   result.status, f"evaluated at {ts.size} times of: {result.message}",
                   counters, result.assembly, d.tol)
    compiled.return_work(work)
    sub.at_event = np.zeros(ts.size, dtype=bool)
    sub.segment = d.segment[k].copy()
    return sub


def _merge_event_rows(ts, ys, event_rows):
    """The output grid ``ts``/``ys`` with, at each event, its two states (before, after)
    inserted after the grid points that precede it; returns ``(t, y, at_event)``."""
    if not event_rows:
        return ts.copy(), ys.copy(), np.zeros(ts.size, dtype=bool)
    n = ts.size + 2 * len(event_rows)
    t_all = np.empty(n)
    y_all = np.empty((n, ys.shape[1]))
    at_event = np.zeros(n, dtype=bool)
    pos = 0
    grid = 0
    for grid_pos, t, before, after in event_rows:
        k = grid_pos - grid
        t_all[pos:pos + k] = ts[grid:grid_pos]
        y_all[pos:pos + k] = ys[grid:grid_pos]
        pos += k
        grid = grid_pos
        t_all[pos:pos + 2] = t
        y_all[pos] = before
        y_all[pos + 1] = after
        at_event[pos:pos + 2] = True
        pos += 2
    t_all[pos:] = ts[grid:]
    y_all[pos:] = ys[grid:]
    return t_all, y_all, at_event


def _force_scale(compiled) -> float:
    g = float(np.hypot(*compiled.system.gravity))
    total = float(sum(b.mass for b in compiled.system.bodies))
    return max(total * max(g, 1.0), 1e-6)


def _collect(compiled, data, work, ts, ys, segments, events, impact_losses, status, message,
             counters, report, tol) -> Result:
    model = compiled.model
    n = ts.size
    nq = compiled.n_coordinates
    rows = compiled.n_rows
    nc = model.con_kind.shape[0]
    # evaluate_segments writes every entry of these (the segments cover all n points): no
    # zeroing first (the generalized forces alone are 0.8 MB on the inverter's 801 points)
    qdd = np.empty((n, nq))
    lam = np.empty((n, rows))
    phit = np.empty((n, rows))
    gen = np.empty((n, nc, 2, 3))
    pres = np.empty((n, rows))
    vres = np.empty((n, rows))
    energy = np.empty((n, 6))
    drift = np.zeros(n)  # written only where the outputs are projected
    active = np.zeros((n, nc), dtype=bool)
    starts = np.array([min(seg[0], n) for seg in segments] + [n], dtype=np.int64)
    bounds = np.maximum.accumulate(starts)  # a segment never ends before it starts
    modes = np.array([seg[1] for seg in segments])
    evaluate_segments(model, work, bounds, modes.copy(),
                      np.array([seg[2] for seg in segments]),
                      np.array([seg[3] for seg in segments]),
                      np.array([seg[4] for seg in segments]),
                      ts, ys, True, tol, qdd, lam, phit, gen, pres, vres, energy, drift)
    for k in range(len(segments)):
        active[bounds[k]:bounds[k + 1]] = modes[k].astype(bool)
    segment = np.repeat(np.arange(len(segments)), np.diff(bounds))
    slip_sign = np.zeros((n, nc))
    for c, lock in compiled.friction_contacts:
        # the sign where the contact slips (Data keeps the last one after it sticks again)
        for k in range(len(segments)):
            slip_sign[bounds[k]:bounds[k + 1], c] = segments[k][3][c]
        slip_sign[~(active[:, c] & ~active[:, lock]), c] = 0.0
    loss = np.zeros(n)
    impulse_work = np.zeros(n)
    for _, e, index, w in impact_losses:
        loss[(index if index is not None else 0):] += e
        impulse_work[(index if index is not None else 0):] += w
    q = ys[:, :nq]
    qd = ys[:, nq:2 * nq]
    energy_d = {
        "kinetic": energy[:, 0], "potential_gravity": energy[:, 1],
        "potential_springs": energy[:, 2], "work_drive": ys[:, 2 * nq] + impulse_work,
        "dissipated": ys[:, 2 * nq + 1], "work_applied": ys[:, 2 * nq + 2],
        "impact_loss": loss, "power_drive": energy[:, 5], "power_dissipated": energy[:, 3],
        "power_applied": energy[:, 4],
    }
    return Result(compiled, status, message, counters, ts, q, qd, qdd, lam, phit, gen, pres,
                  vres, drift, active, energy_d, events, report, slip_sign=slip_sign,
                  segment=segment)
