"""The result of a simulation: status, counters, time series, events, and tidy tables."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io import write_table


@dataclass
class Event:
    """Something that happened during a run.

    ``kind`` is one of ``"released"`` (a unilateral constraint's multiplier reached zero),
    ``"closed"`` (a gap closed: contact or joint limit, with an impact), ``"bounced"``,
    ``"curve_join"`` (a point passed a join of its curve), ``"user"`` (a user event),
    ``"rank_change"`` (the active constraints became dependent or independent again: a
    singular pose or a redundancy), ``"mode"`` (a mode fixed at a restart).
    """

    time: float
    element: str
    kind: str
    detail: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        extra = ", ".join(f"{k}={_fmt(v)}" for k, v in self.detail.items())
        return f"t = {self.time:.6f} s  {self.kind:<11} {self.element}" + (
            f"  ({extra})" if extra else "")


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(str(x) for x in v) + "]"
    return str(v)


@dataclass
class DenseOutput:
    """What :meth:`Result.at` needs to evaluate a run at any time: every accepted step
    (``t``, ``h``, ``y0``, ``y1``, ``f1``, ``K``, ``con_state`` as in
    :class:`~inversim.engine.integrate.StepRecord`), the tableau's dense-output
    coefficients ``p`` (empty: cubic Hermite), the segment (mode) of each step, each
    segment's mode ``(active, con_state, slip_sign, frc_state)``, the impacts and the
    projection tolerance."""

    p: np.ndarray
    t: np.ndarray
    h: np.ndarray
    y0: np.ndarray
    y1: np.ndarray
    f1: np.ndarray
    K: np.ndarray
    con_state: np.ndarray
    segment: np.ndarray
    modes: list
    impact_losses: list
    tol: float

    def states(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The integrator's states at ``times`` on its continuous extension, and the step
        each time lies in (``t < time <= t + h``; the first step for its own start).
        The formulas of the stepping loop's ``integrate.dense``, vectorized over the times
        (a kernel called per point from Python would cost a dispatch each)."""
        k = np.clip(np.searchsorted(self.t, times, side="left") - 1, 0, self.t.size - 1)
        h = self.h[k]
        theta = np.clip((times - self.t[k]) / h, 0.0, 1.0)
        if self.p.shape[0]:
            powers = theta[:, None] ** np.arange(1, self.p.shape[1] + 1)
            coef = (powers @ self.p.T) * h[:, None]  # (points, stages)
            return self.y0[k] + np.einsum("ms,msn->mn", coef, self.K[k]), k
        t2 = theta * theta
        t3 = t2 * theta
        h00, h10 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + theta
        h01, h11 = -2 * t3 + 3 * t2, t3 - t2
        f0 = self.K[k, 0]
        ys = (h00[:, None] * self.y0[k] + (h10 * h)[:, None] * f0 + h01[:, None] * self.y1[k]
              + (h11 * h)[:, None] * self.f1[k])
        return ys, k


@dataclass
class Result:
    """Outcome of :func:`~inversim.engine.simulate`.

    Attributes
    ----------
    status : str
        ``"success"`` (reached the end), ``"terminated"`` (a terminal event) or ``"failed"``.
    message : str
    counters : dict
        ``steps``, ``rejected_steps``, ``rhs_evaluations``, ``projection_iterations``,
        ``events``, ``max_drift_position`` (largest constraint residual found before a
        projection, m or rad), ``max_drift_velocity``.
    t : (n,) array
    q, qd, qdd : (n, nq) arrays
    multipliers : (n, rows) array, full row numbering (``compiled.row_labels``), 0 when inactive
    phit : (n, rows) array, explicit time derivative of each row
    generalized : (n, n_constraints, 2, 3) array
        Generalized force ``J^T lambda`` of each constraint on its body B (slot 0) and body A
        (slot 1): ``(F_x, F_y, M)`` in ground axes, ``M`` about that body's centre of mass.
    residual_position, residual_velocity : (n, rows) arrays (after projection)
    drift : (n,) array, position residual of the integrator's state before projection
    active : (n, n_constraints) bool array, the mode at each output time
    slip_sign : (n, n_constraints) array
        For a normal contact with Coulomb friction whose lock slips: the sign ``s`` of its
        friction force ``s mu f_n`` along the lock's row (the sign the lock's multiplier had
        when it let go); 0 elsewhere.
    at_event : (n,) bool array
        The points at an event, two per event at its time: the state just before it (in the
        mode before it) and just after its reset (``simulate(..., event_points=True)``, and
        always when every step is output); False at the output times asked for.
    segment : (n,) int array
        The stretch between events each point belongs to (0 before the first event; one
        more after each event, also one that changes no mode, such as a curve join).
    energy : dict of (n,) arrays
    events : list of Event
    assembly : AssemblyReport or None
    dense : DenseOutput or None
        The steps behind :meth:`at` (``simulate(..., dense_output=True)``).
    """

    compiled: Any
    status: str
    message: str
    counters: dict[str, float]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    multipliers: np.ndarray
    phit: np.ndarray
    generalized: np.ndarray
    residual_position: np.ndarray
    residual_velocity: np.ndarray
    drift: np.ndarray
    active: np.ndarray
    energy: dict[str, np.ndarray]
    events: list[Event]
    assembly: Any = None
    slip_sign: np.ndarray | None = None
    at_event: np.ndarray | None = None
    segment: np.ndarray | None = None
    dense: DenseOutput | None = None
    _trig_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def success(self) -> bool:
        return self.status in ("success", "terminated")

    def cos_sin(self, body: str | int) -> tuple[np.ndarray, np.ndarray]:
        """``(cos theta, sin theta)`` of a body's orientation over the run (body name or
        index), computed once and kept: a run's outputs ask for a body's markers and
        reactions a dozen times, and a sweep does that for every run.  Read-only."""
        if isinstance(body, (int, np.integer)):
            index = int(body)
        else:
            index = self.compiled.system.body(body).index
        cs = self._trig_cache.get(index)
        if cs is None:
            th = self.q[:, 3 * index + 2]
            cs = (np.cos(th), np.sin(th))
            for a in cs:
                a.flags.writeable = False  # shared between callers
            self._trig_cache[index] = cs
        return cs

    def at(self, times) -> Result:
        """The run evaluated at ``times`` (s, non-decreasing, within the run) on the
        integrator's own continuous extension, with everything a :class:`Result` holds
        (projected states, accelerations, multipliers, forces, residuals, energies) as at
        its output times.  Needs ``simulate(..., dense_output=True)``.

        A time exactly at an event gives the state just before it (use the result's
        ``at_event`` points for the state after).

        Examples
        --------
        >>> from inversim.engine import System, simulate
        >>> s = System()
        >>> ball = s.add_body("ball", mass=1.0, inertia=1e-3, position=(0.0, 0.0))
        >>> r = simulate(s, 0.5, t_eval=[0.0, 0.5], dense_output=True)
        >>> round(float(r.at([0.25]).coordinate("ball.y")[0]), 6)   # -g t^2 / 2
        -0.306563
        """
        from .simulate import evaluate_at

        return evaluate_at(self, times)

    def __repr__(self) -> str:
        return (f"Result(status={self.status!r}, t=[{self.t[0]:.4g}, {self.t[-1]:.4g}] s, "
                f"points={self.t.size}, steps={self.counters['steps']}, "
                f"events={len(self.events)})")

    # --------------------------------------------------------------- access
    def coordinate(self, name: str) -> np.ndarray:
        """Time series of a coordinate, e.g. ``"bar.theta"``."""
        names = self.compiled.coordinate_names
        if name not in names:
            raise KeyError(f"no coordinate {name!r}; coordinates: {', '.join(names)}")
        return self.q[:, names.index(name)]

    def point(self, body: str, point) -> np.ndarray:
        """Ground position ``(n, 2)`` of a body point (marker name or body-frame pair)."""
        b = self.compiled.system.body(body)
        u, v = b.local(point)
        if b.is_ground:
            return np.tile([u, v], (self.t.size, 1))
        i = 3 * b.index
        c, s = self.cos_sin(b.index)
        return np.column_stack([self.q[:, i] + c * u - s * v, self.q[:, i + 1] + s * u + c * v])

    def point_velocity(self, body: str, point) -> np.ndarray:
        b = self.compiled.system.body(body)
        u, v = b.local(point)
        if b.is_ground:
            return np.zeros((self.t.size, 2))
        i = 3 * b.index
        w = self.qd[:, i + 2]
        c, s = self.cos_sin(b.index)
        rx, ry = c * u - s * v, s * u + c * v
        return np.column_stack([self.qd[:, i] - w * ry, self.qd[:, i + 1] + w * rx])

    def multiplier(self, name: str) -> np.ndarray:
        """Multipliers ``(n, rows)`` of constraint ``name``."""
        return self.multipliers[:, self.compiled.rows_of(name)]

    def reaction(self, name: str):
        """Reaction of constraint ``name`` on its body B, as a pandas DataFrame.

        Columns: ``fx, fy`` (ground axes, N), ``f_along, f_across`` (body B's axes: x along,
        y across), ``magnitude``, ``moment`` (about the joint point on B, N m, or about B's
        centre of mass where the element has no point), ``active``.
        """
        import pandas as pd

        return pd.DataFrame(self.reaction_columns(name))

    def reaction_columns(self, name: str) -> dict[str, np.ndarray]:
        """The columns of :meth:`reaction` as arrays (no DataFrame: cheaper in sweeps)."""
        c = self.compiled.constraint_index.get(name)
        if c is None:
            raise KeyError(f"no constraint named {name!r}; constraints: "
                           f"{', '.join(self.compiled.constraint_names)}")
        el = self.compiled.element(name)
        gen = self.generalized[:, c, 0, :]
        fx, fy, m = gen[:, 0], gen[:, 1], gen[:, 2].copy()
        bb = el.bodies[0]
        if bb >= 0:
            body = self.compiled.system.bodies[bb]
            c_, s_ = self.cos_sin(bb)
            along = c_ * fx + s_ * fy
            across = -s_ * fx + c_ * fy
            pt = el.points.get("b")
            if pt is not None:
                u, v = body.local(pt)
                rx, ry = c_ * u - s_ * v, s_ * u + c_ * v
                m = m - (rx * fy - ry * fx)
        else:
            along, across = fx, fy
        return {
            "t": self.t, "fx": fx, "fy": fy, "f_along": along, "f_across": across,
            "magnitude": np.hypot(fx, fy), "moment": m, "active": self.active[:, c],
        }

    def driver(self, name: str):
        """Force or torque and power of a driven constraint (``driven_point``/``driven_angle``).

        Columns: ``force_x, force_y`` (on the driven body), ``force_tangential`` (along the
        path; for an angle driver: ``torque``) and ``power`` (W).
        """
        import pandas as pd

        return pd.DataFrame(self.driver_columns(name))

    def driver_columns(self, name: str) -> dict[str, np.ndarray]:
        """The columns of :meth:`driver` as arrays."""
        lam = self.multiplier(name)
        rows = self.compiled.rows_of(name)
        phit = self.phit[:, rows]
        power = -(lam * phit).sum(axis=1)
        el = self.compiled.element(name)
        if el.kind == "driven_angle":
            return {"t": self.t, "torque": lam[:, 0], "power": power}
        speed = np.hypot(phit[:, 0], phit[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            tx = np.where(speed > 0, -phit[:, 0] / speed, np.nan)
            ty = np.where(speed > 0, -phit[:, 1] / speed, np.nan)
        return {
            "t": self.t, "force_x": lam[:, 0], "force_y": lam[:, 1],
            "force_tangential": lam[:, 0] * tx + lam[:, 1] * ty, "power": power,
        }

    def energy_balance(self):
        """Energy terms and the balance error, J.

        ``error = (T + V_gravity + V_springs) - (initial) - (W_drive + W_applied
        - W_dissipated - E_impacts)``; zero up to the integration error.
        """
        import pandas as pd

        return pd.DataFrame(self.energy_balance_columns())

    def energy_balance_columns(self) -> dict[str, np.ndarray]:
        """The columns of :meth:`energy_balance` as arrays."""
        e = self.energy
        total = e["kinetic"] + e["potential_gravity"] + e["potential_springs"]
        supplied = e["work_drive"] + e["work_applied"] - e["dissipated"] - e["impact_loss"]
        return {
            "t": self.t, **{k: v for k, v in e.items()}, "mechanical": total,
            "error": (total - total[0]) - (supplied - supplied[0]),
        }

    def max_residual(self) -> tuple[float, float]:
        """Largest position and velocity residual over the outputs."""
        return (float(np.abs(self.residual_position).max(initial=0.0)),
                float(np.abs(self.residual_velocity).max(initial=0.0)))

    # --------------------------------------------------------------- export
    def to_frame(self):
        """A wide table: time, every coordinate, rate and acceleration, every multiplier and
        residual, and the energy terms; one row per output point (``at_event`` marks the
        points on both sides of an event)."""
        import pandas as pd

        cols: dict[str, np.ndarray] = {"t": self.t}
        if self.at_event is not None:
            cols["at_event"] = self.at_event
        names = self.compiled.coordinate_names
        for k, n in enumerate(names):
            cols[n] = self.q[:, k]
        for k, n in enumerate(names):
            cols[f"{n}_rate"] = self.qd[:, k]
        for k, n in enumerate(names):
            cols[f"{n}_accel"] = self.qdd[:, k]
        for k, n in enumerate(self.compiled.row_labels):
            cols[f"lambda:{n}"] = self.multipliers[:, k]
        for k, n in enumerate(self.compiled.row_labels):
            cols[f"residual:{n}"] = self.residual_position[:, k]
        for k, n in enumerate(self.compiled.row_labels):
            cols[f"residual_rate:{n}"] = self.residual_velocity[:, k]
        for k, v in self.energy.items():
            cols[f"energy:{k}"] = v
        return pd.DataFrame(cols)

    def to_parquet(self, path) -> Path:
        return write_table(self.to_frame(), path)

    def to_csv(self, path) -> Path:
        return write_table(self.to_frame(), path)
