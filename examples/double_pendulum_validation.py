"""Validation on real measured motion: a double pendulum filmed on video.

Run from the repository root::

    python examples/double_pendulum_validation.py [--data DIR] [--out DIR] [--figures DIR]

The data are five runs of IBM's "Double Pendulum Chaotic" tracks (three markers at 400
frames/s, pixels, image y down), read where they lie: ``--data``, else the environment
variable ``INVERSIM_PENDULUM_DATA``, else ``../shared/data/ibm-double-pendulum`` beside the
checkout.  Nothing is copied into the repository.  Written to ``--out`` (default
``out/validation``): the figures (PNG; ``--figures`` puts them elsewhere), ``report.json``
and ``report.md``.

The workflow, one function per step (reusable for another test bed):

1. :func:`load_run` -- import the tracks, check their quality (:func:`~inversim.analysis.
   tracks.assess`: gaps, outliers, pivot jitter, arm-length constancy), drop flagged
   outliers, calibrate: origin at the pivot, gravity direction from the tracks alone (the
   time-mean direction of arm 1: over a long record the mean gravity torque about a fixed
   pivot must vanish), pixel arm lengths per run; then the measured state: absolute angles
   and Savitzky-Golay rates.
2. :func:`identify_parameters` -- fit the unknowns (``L1`` in m, i.e. the metric scale;
   ``m2/m1``; the radii of gyration; viscous friction at both joints) on part of one run:
   many short windows (multiple shooting, each started from the measured state), lengthened
   step by step (0.1 -> 0.2 -> 0.3 -> 0.5 s), plus the energy balance over the same
   interval, which sees friction best.
3. :func:`horizons` -- from measured initial states on runs not used for the fit, how long
   the prediction stays within a stated angle error, for the fitted model and for the same
   model with default parameters.
4. :func:`prediction_comparison` -- the same prediction through :func:`~inversim.analysis.
   compare.compare` (markers in metres, time alignment searched as a check).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.integrate import cumulative_trapezoid

from inversim.analysis.compare import Comparison, compare, wrap_angle
from inversim.analysis.identify import Identification, identify, prediction_horizon
from inversim.analysis.tracks import (
    Calibration,
    MarkerTracks,
    QualityReport,
    assess,
    orientation,
    read_tracks,
    savgol_derivative,
)
from inversim.engine import CompiledSystem, simulate
from inversim.interfaces.plots.validation import (
    plot_alignment,
    plot_configurations,
    plot_identification,
    plot_trajectories,
    save_figure,
)
from inversim.models.double_pendulum import (
    UNIFORM_GYRATION,
    DoublePendulum,
    angles,
    build,
    coefficients,
    energy,
    state,
)

DATA_ENV = "INVERSIM_PENDULUM_DATA"
REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO_ROOT.parent / "shared" / "data" / "ibm-double-pendulum"
RUN_NAMES = tuple(f"run{k}" for k in range(5))
FRAME_RATE = 400.0
MARKERS = ("pivot", "elbow", "tip")

NAMES = ("L1", "mass_ratio", "gyration1", "gyration2", "c1", "c2")
UNITS = {"L1": "m", "mass_ratio": "1", "gyration1": "1", "gyration2": "1",
         "c1": "N m s/rad per kg of arm 1", "c2": "N m s/rad per kg of arm 1", "roll": "rad"}
MEANING = {
    "L1": "arm 1, pivot to elbow (sets the metric scale)",
    "mass_ratio": "m2 / m1",
    "gyration1": "centroidal radius of gyration of arm 1 / L1",
    "gyration2": "centroidal radius of gyration of arm 2 / L2",
    "c1": "viscous friction at the pivot / m1",
    "c2": "viscous friction at the elbow / m1",
    "roll": "correction of the fit run's gravity direction (calibration, not transferred)",
}
DEFAULT_L1 = 0.25
"""m: the default model's guess of arm 1 (a desk-top demonstrator; no scale is published)."""
DEFAULT_X = np.array([DEFAULT_L1, 1.0, UNIFORM_GYRATION, UNIFORM_GYRATION, 0.0, 0.0])
"""Default parameters: uniform bars, equal masses, no friction, guessed scale."""
LOWER = np.array([0.02, 0.01, 0.02, 0.02, 0.0, 0.0])
UPPER = np.array([2.0, 20.0, 3.0, 3.0, 0.1, 0.1])


# --------------------------------------------------------------------------------------------
# data
# --------------------------------------------------------------------------------------------


def data_folder(path: str | os.PathLike | None = None) -> Path:
    """Where the data are: ``path``, else ``$INVERSIM_PENDULUM_DATA``, else the default
    ``../shared/data/ibm-double-pendulum`` relative to the repository root."""
    if path is not None:
        return Path(path)
    env = os.environ.get(DATA_ENV)
    return Path(env) if env else DEFAULT_DATA


def missing_data(folder: str | os.PathLike, runs=RUN_NAMES) -> str | None:
    """None if ``folder`` holds the run files, else a message naming what is missing."""
    folder = Path(folder)
    if not folder.is_dir():
        return (f"double-pendulum data folder not found: {folder} (pass --data DIR or set "
                f"{DATA_ENV})")
    absent = [f"{r}.csv" for r in runs if not (folder / f"{r}.csv").is_file()]
    if absent:
        return f"double-pendulum data incomplete: {folder} has no {', '.join(absent)}"
    return None


@dataclass
class Run:
    """One measured run, calibrated up to the metric scale.

    Attributes
    ----------
    name : str
    tracks : MarkerTracks
        The markers as read (px, image y down).
    clean : MarkerTracks
        The same with the outlier points flagged by the quality check removed (NaN).
    quality : QualityReport
    l1_px, l2_px : float
        Median arm lengths (pivot-elbow, elbow-tip), px.
    gravity_px : ndarray
        Unit vector of gravity in image coordinates.
    t : ndarray
        Times, s.
    theta : ndarray, shape (n, 2)
        Measured absolute angles of the arms (world frame, counter-clockwise from +x,
        hanging = -pi/2), unwrapped, rad; NaN where a marker is missing.
    theta_smooth, omega : ndarray, shape (n, 2)
        Savitzky-Golay smoothed angles (rad) and rates (rad/s): the measured states.
    sg : tuple
        ``(window, polyorder)`` of the Savitzky-Golay filter.
    rotation : float
        Rotation of the calibration (rad; :class:`~inversim.analysis.tracks.Calibration`),
        which turns the image so gravity is -y.
    """

    name: str
    tracks: MarkerTracks | None
    clean: MarkerTracks | None
    quality: QualityReport | None
    l1_px: float
    l2_px: float
    gravity_px: np.ndarray
    t: np.ndarray
    theta: np.ndarray
    theta_smooth: np.ndarray
    omega: np.ndarray
    sg: tuple[int, int]
    rotation: float = 0.0

    @classmethod
    def from_angles(cls, name: str, t, theta, theta_smooth, omega, length_ratio: float,
                    sg: tuple[int, int] = (0, 0)) -> Run:
        """A run from angles alone (e.g. a simulated test bed); no tracks, arm 1 = 1 px."""
        t = np.asarray(t, dtype=float)
        return cls(name, None, None, None, 1.0, float(length_ratio), np.array([0.0, 1.0]),
                   t, np.asarray(theta, float), np.asarray(theta_smooth, float),
                   np.asarray(omega, float), sg)

    def rotated(self, roll: float) -> Run:
        """The same run in a world frame turned by ``roll`` (rad, counter-clockwise): a
        correction of the gravity direction; the angles decrease by ``roll``."""
        if roll == 0.0:
            return self
        return replace(self, theta=self.theta - roll, theta_smooth=self.theta_smooth - roll,
                       rotation=self.rotation - roll,
                       gravity_px=_rotate_image(self.gravity_px, roll))

    @property
    def length_ratio(self) -> float:
        """``L2 / L1`` from the pixel lengths."""
        return self.l2_px / self.l1_px

    @property
    def gravity_rotation_deg(self) -> float:
        """Angle of gravity in the image, deg counter-clockwise from image "down" (y up
        convention after the flip): about 90 here, the camera was on its side."""
        gx, gy = self.gravity_px[0], -self.gravity_px[1]
        return math.degrees(math.atan2(gy, gx) + math.pi / 2)

    def calibration(self, l1: float) -> Calibration:
        """Pixels to world metres given arm 1's length ``l1`` (m)."""
        if self.clean is None:
            raise ValueError(f"{self.name} has no tracks")
        return Calibration.from_scale(
            l1 / self.l1_px, self.clean, origin_marker="pivot", rotation=self.rotation,
            description=f"{self.name}: scale L1 / {self.l1_px:.2f} px, gravity from the "
                        "mean direction of arm 1")

    def world(self, l1: float) -> MarkerTracks:
        """The cleaned markers in world metres (x right, y up, gravity along -y)."""
        return self.calibration(l1).apply(self.clean)

    def measured_state(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Angles and rates at sample ``i`` (smoothed angles, Savitzky-Golay rates)."""
        return self.theta_smooth[i], self.omega[i]

    def index(self, t: float) -> int:
        """Sample nearest to time ``t``."""
        return int(np.clip(round(t * FRAME_RATE), 0, self.t.size - 1))


def load_run(folder: str | os.PathLike, name: str, sg_window: int = 21,
             sg_order: int = 5) -> Run:
    """Read, check and calibrate one run (all but the metric scale).

    Parameters
    ----------
    folder : path
        Data folder.
    name : str
        ``"run0"`` .. ``"run4"``.
    sg_window, sg_order : int
        Savitzky-Golay window (frames) and polynomial order of the measured state.

    Returns
    -------
    Run
    """
    tracks = read_tracks(Path(folder) / f"{name}.csv", frame_rate=FRAME_RATE, names=MARKERS)
    quality = assess(tracks, rigid_pairs=[("pivot", "elbow"), ("elbow", "tip")],
                     fixed=["pivot"])
    markers = {m: tracks[m].copy() for m in MARKERS}
    for o in quality.outliers:
        markers[o.marker][o.index] = np.nan
    clean = MarkerTracks(tracks.times, markers, tracks.unit, tracks.source, tracks.frames)
    l1 = np.hypot(*(clean["elbow"] - clean["pivot"]).T)
    l2 = np.hypot(*(clean["tip"] - clean["elbow"]).T)
    l1_px, l2_px = float(np.nanmedian(l1)), float(np.nanmedian(l2))
    # gravity from the tracks alone: the angular momentum about the fixed pivot stays
    # bounded, so over a long record the mean gravity torque (m1 a1 + m2 l1) g x <e1> +
    # m2 a2 g x <e2> vanishes; arm 1 dominates it, so <e1> points down
    u = (clean["elbow"] - clean["pivot"]) / l1[:, None]
    g = np.nanmean(u, axis=0)
    g /= np.hypot(*g)
    unit_cal = Calibration.from_scale(1.0 / l1_px, clean, origin_marker="pivot",
                                      gravity=tuple(g))
    w = unit_cal.apply(clean)
    pivot = np.tile(np.nanmedian(w["pivot"], axis=0), (w.n_frames, 1))
    fixed = MarkerTracks(w.times, {"pivot": pivot, "elbow": w["elbow"], "tip": w["tip"]}, "m")
    theta = np.column_stack([orientation(fixed, "pivot", "elbow"),
                             orientation(fixed, "elbow", "tip")])
    dt = 1.0 / FRAME_RATE
    smooth = savgol_derivative(theta, dt, sg_window, sg_order, deriv=0)
    omega = savgol_derivative(theta, dt, sg_window, sg_order, deriv=1)
    return Run(name, tracks, clean, quality, l1_px, l2_px, g, tracks.times.copy(), theta,
               smooth, omega, (sg_window, sg_order), unit_cal.rotation)


def _rotate_image(v, roll: float) -> np.ndarray:
    """Turn an image-coordinate direction (y down) by ``roll`` counter-clockwise as seen in
    the world (y up)."""
    c, s = math.cos(roll), math.sin(roll)
    x, y = v[0], -v[1]
    return np.array([c * x - s * y, -(s * x + c * y)])


# --------------------------------------------------------------------------------------------
# model and identification
# --------------------------------------------------------------------------------------------


def pendulum(x, run: Run) -> DoublePendulum:
    """The engine model's parameters for vector ``x`` (see :data:`NAMES`; entries beyond
    the six are ignored) on ``run``.

    ``m1 = 1 kg``: only mass ratios matter to the motion, so friction is per kg of arm 1.
    The centres of mass are at mid-length: with the radii of gyration and the mass ratio
    free this loses no generality (see ``docs/validation.md``).
    """
    l1, mu, r1, r2, c1, c2 = (float(v) for v in x[:6])
    return DoublePendulum(l1=l1, l2=l1 * run.length_ratio, m1=1.0, m2=mu, gyration1=r1,
                          gyration2=r2, c1=max(c1, 0.0), c2=max(c2, 0.0))


def compile_model(p: DoublePendulum) -> CompiledSystem:
    """The compiled engine system (friction elements always present)."""
    return build(p, always_dampers=True).compile()


def predict(p: DoublePendulum, run: Run, i0: int, n: int,
            compiled: CompiledSystem | None = None, rtol: float = 1e-8) -> np.ndarray:
    """Predicted angles ``(n, 2)`` at samples ``i0 .. i0+n-1`` from the measured state at
    ``i0``; NaN after a failed integration."""
    compiled = compiled if compiled is not None else compile_model(p)
    t = run.t[i0:i0 + n]
    th0, om0 = run.measured_state(i0)
    q0, qd0 = state(p, th0, om0)
    res = simulate(compiled, float(t[-1]), t_start=float(t[0]), t_eval=t, q0=q0, qd0=qd0,
                   rtol=rtol, atol=rtol * 1e-2, assemble=False)
    out = np.full((t.size, 2), np.nan)
    out[: res.t.size] = angles(res)
    return out


def window_starts(run: Run, span: tuple[float, float], spacing: float,
                  length: float) -> np.ndarray:
    """Sample indices every ``spacing`` s in ``span`` where a window of ``length`` s fits
    and the measured state is finite; not before the Savitzky-Golay filter has its full,
    centred window (half a window from the start of the record)."""
    n = int(round(length * FRAME_RATE)) + 1
    first = max(run.index(span[0]), run.sg[0] // 2)
    idx = np.arange(first, run.index(span[1]) - n + 2,
                    max(int(round(spacing * FRAME_RATE)), 1))
    idx = idx[idx + n <= run.t.size]
    ok = np.all(np.isfinite(run.theta_smooth[idx]) & np.isfinite(run.omega[idx]), axis=1)
    return idx[ok]


def window_residuals(p: DoublePendulum, run: Run, starts, length: float,
                     compiled: CompiledSystem | None = None) -> np.ndarray:
    """Angle errors (rad, wrapped) of predictions over windows of ``length`` s from the
    measured states at ``starts``: per window arm 1 then arm 2, in time order; measured
    gaps are left out, a failed prediction counts as pi."""
    compiled = compiled if compiled is not None else compile_model(p)
    n = int(round(length * FRAME_RATE)) + 1
    parts = []
    for i0 in starts:
        meas = run.theta[i0:i0 + n]
        err = wrap_angle(predict(p, run, int(i0), n, compiled) - meas)
        ok = np.isfinite(meas)
        parts.append(np.where(np.isfinite(err), err, math.pi).T[ok.T])
    return np.concatenate(parts)


def energy_residuals(p: DoublePendulum, run: Run, bounds) -> np.ndarray:
    """Energy balance over the intervals ``[bounds[k], bounds[k+1]]`` (sample indices), J:
    ``E(b) - E(a) + c1 int w1^2 + c2 int (w2 - w1)^2``, zero for the right friction."""
    th, om = run.theta_smooth, run.omega
    e = energy(p, th, om)
    w1, wr = om[:, 0], om[:, 1] - om[:, 0]
    d1 = cumulative_trapezoid(np.nan_to_num(w1**2), run.t, initial=0.0)
    d2 = cumulative_trapezoid(np.nan_to_num(wr**2), run.t, initial=0.0)
    a, b = np.asarray(bounds[:-1]), np.asarray(bounds[1:])
    r = e[b] - e[a] + p.c1 * (d1[b] - d1[a]) + p.c2 * (d2[b] - d2[a])
    return r[np.isfinite(r)]


@dataclass
class Fit:
    """Result of :func:`identify_parameters`.

    Attributes
    ----------
    identification : Identification
        The final joint fit (angles over the windows and the energy balance), with 95 %
        intervals; its parameters are :data:`NAMES` plus ``roll`` if fitted.
    x : ndarray
        Fitted values in that order.
    run : str
    span : (float, float)
        Part of the run used, s.
    starts : ndarray
        Window start samples.
    window : float
        Final window length, s.
    sigma_angle, sigma_energy : float
        Residual scales that weight the two blocks (rad, J per kg of arm 1).
    n_angle, n_energy : int
        Residuals in each block.
    energy_friction : Identification
        Friction from the energy balance alone (inertia held at the window fit).
    stages : list of dict
        What each stage gave (parameters, rms, evaluations, seconds).
    seconds : float
    """

    identification: Identification
    x: np.ndarray
    run: str
    span: tuple[float, float]
    starts: np.ndarray
    window: float
    sigma_angle: float
    sigma_energy: float
    n_angle: int
    n_energy: int
    energy_friction: Identification | None = None
    stages: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def names(self) -> list[str]:
        """Parameter names of the fit."""
        return list(self.identification.names)

    @property
    def values(self) -> dict[str, float]:
        """Fitted values by name."""
        return dict(zip(self.names, (float(v) for v in self.x), strict=True))

    @property
    def physical(self) -> np.ndarray:
        """The six model parameters (:data:`NAMES`), without the roll."""
        return self.x[:6].copy()

    @property
    def roll(self) -> float:
        """Fitted correction of the fit run's gravity direction, rad (0 if not fitted)."""
        return float(self.x[6]) if self.x.size > 6 else 0.0


ROLL_BOUND = math.radians(5.0)


def identify_parameters(run: Run, span=(0.0, 20.0), spacing: float = 0.5,
                        windows=(0.1, 0.2, 0.3, 0.5), x0=None, fit_roll: bool = False,
                        log=print) -> Fit:
    """Identify :data:`NAMES` (and the run's gravity-direction correction) on part of a run.

    Stages: (1) the inertial parameters (``L1``, ``mass_ratio``, the gyration factors; and
    ``roll``, a small rotation of the gravity direction found from the tracks) by multiple
    shooting over windows of each length in ``windows`` in turn, each window predicted from
    the measured state at its start, friction held at its start value; (2) friction from
    the energy balance over the intervals between window starts, the rest held; (3) the
    inertial parameters again at the final window length, then friction again; (4) all
    jointly, both blocks of residuals divided by their own rms from (3): the reported
    values and intervals.

    Parameters
    ----------
    run : Run
    span : (float, float)
        Part of the run to use, s.
    spacing : float
        s between window starts.
    windows : sequence of float
        Window lengths, s, shortest first (continuation: a short window keeps a chaotic
        prediction near the measurement even from a poor start; longer ones sharpen).
    x0 : array_like, optional
        Start values of :data:`NAMES` (default :data:`DEFAULT_X` with ``L1`` = 0.15 m).
    fit_roll : bool
        Identify the gravity-direction correction ``roll`` (rad) as well.
    log : callable

    Returns
    -------
    Fit
    """
    t_start = time.perf_counter()
    x = np.array(DEFAULT_X if x0 is None else x0, dtype=float)[:6]
    if x0 is None:
        x[0] = 0.15
    names = list(NAMES) + (["roll"] if fit_roll else [])
    lower = np.append(LOWER, -ROLL_BOUND)[: len(names)]
    upper = np.append(UPPER, ROLL_BOUND)[: len(names)]
    scale = np.array([0.1, 0.2, 0.1, 0.1, 1e-4, 1e-4, 0.01])[: len(names)]
    x = np.clip(np.append(x, 0.0)[: len(names)], lower, upper)
    inertial = [0, 1, 2, 3] + ([6] if fit_roll else [])
    friction = [4, 5]
    stages: list[dict] = []

    def view(z):
        return run.rotated(float(z[6])) if fit_roll else run

    def angle_res(z, starts, length):
        return window_residuals(pendulum(z, run), view(z), starts, length)

    def partial(fun, x, free):
        def resid(z):
            xx = x.copy()
            xx[free] = z
            return fun(xx)
        ident = identify(resid, x[free], names=[names[i] for i in free],
                         bounds=(lower[free], upper[free]), x_scale=scale[free])
        out = x.copy()
        out[free] = ident.x
        return out, ident

    def record(label, ident, x):
        stages.append({"stage": label, "x": dict(zip(names, map(float, x), strict=True)),
                       "rms": ident.residual_summary["rms"], "nfev": ident.nfev,
                       "seconds": round(time.perf_counter() - t_start, 2)})
        log(f"  {label}: rms {ident.residual_summary['rms']:.4g}, " + ", ".join(
            f"{n} {v:.4g}" for n, v in zip(names, x, strict=True)))

    for length in windows:
        starts = window_starts(run, span, spacing, length)
        x, ident = partial(lambda z, s=starts, ln=length: angle_res(z, s, ln), x, inertial)
        record(f"inertia, {starts.size} windows of {length:g} s", ident, x)
    length = windows[-1]
    starts = window_starts(run, span, spacing, length)
    bounds = np.append(starts, starts[-1] + int(round(spacing * FRAME_RATE)))
    bounds = bounds[bounds < run.t.size]

    def energy_res(z):
        return energy_residuals(pendulum(z, run), view(z), bounds)

    def angles_res(z):
        return angle_res(z, starts, length)

    x, ident = partial(energy_res, x, friction)
    record("friction, energy balance", ident, x)
    x, ident = partial(angles_res, x, inertial)
    record(f"inertia again, windows of {length:g} s", ident, x)
    x, ident_e = partial(energy_res, x, friction)
    record("friction again, energy balance", ident_e, x)
    s_a = float(np.sqrt(np.mean(angles_res(x) ** 2)))
    s_e = float(np.sqrt(np.mean(energy_res(x) ** 2)))
    n_e = energy_res(x).size

    def joint(z):
        return np.concatenate([angles_res(z) / s_a, energy_res(z) / s_e])

    final = identify(joint, x, names=names, bounds=(lower, upper), x_scale=scale)
    record("joint: angles and energy", final, final.x)
    return Fit(final, final.x.copy(), run.name, tuple(span), starts, length, s_a, s_e,
               final.residuals.size - n_e, n_e, ident_e, stages,
               time.perf_counter() - t_start)


def refit(fit: Fit, run: Run, span: tuple[float, float], log=print) -> Identification:
    """The joint stage of :func:`identify_parameters` again on another ``span`` of the run,
    started from ``fit`` (with its residual scales): how much the values move between
    parts of the data is the honest measure of their uncertainty when the intervals from
    the Jacobian are too narrow."""
    names = fit.names
    fit_roll = "roll" in names
    lower = np.append(LOWER, -ROLL_BOUND)[: len(names)]
    upper = np.append(UPPER, ROLL_BOUND)[: len(names)]
    scale = np.array([0.1, 0.2, 0.1, 0.1, 1e-4, 1e-4, 0.01])[: len(names)]
    step = int(np.median(np.diff(fit.starts))) if fit.starts.size > 1 else int(FRAME_RATE / 2)
    starts = window_starts(run, span, step / FRAME_RATE, fit.window)
    bounds = np.append(starts, starts[-1] + step)
    bounds = bounds[bounds < run.t.size]

    def joint(z):
        p = pendulum(z, run)
        view = run.rotated(float(z[6])) if fit_roll else run
        return np.concatenate([window_residuals(p, view, starts, fit.window) / fit.sigma_angle,
                               energy_residuals(p, view, bounds) / fit.sigma_energy])

    ident = identify(joint, np.clip(fit.x, lower, upper), names=names, bounds=(lower, upper),
                     x_scale=scale)
    log(f"  refit on t = {span[0]:g}-{span[1]:g} s: " + ", ".join(
        f"{n} {v:.4g}" for n, v in zip(names, ident.x, strict=True)))
    return ident


def roll_check(fit: Fit, run: Run) -> Identification:
    """The gravity-direction correction (rad) the fit run's windows ask for with the fitted
    parameters held: a check of the calibration's gravity direction from the tracks."""
    p = pendulum(fit.x, run)
    return identify(lambda z: window_residuals(p, run.rotated(float(z[0])), fit.starts,
                                               fit.window),
                    [0.0], names=["roll"], bounds=([-ROLL_BOUND], [ROLL_BOUND]), x_scale=[0.01])


# --------------------------------------------------------------------------------------------
# prediction horizon
# --------------------------------------------------------------------------------------------


def prediction_error(x, run: Run, i0: int, duration: float,
                     compiled: CompiledSystem | None = None):
    """``(t, predicted angles, |angle error| (n, 2))`` from the measured state at ``i0``."""
    p = pendulum(x, run)
    n = min(int(round(duration * FRAME_RATE)) + 1, run.t.size - i0)
    pred = predict(p, run, i0, n, compiled)
    err = np.abs(wrap_angle(pred - run.theta[i0:i0 + n]))
    return run.t[i0:i0 + n], pred, err


def horizons(x, run: Run, starts, threshold: float = 0.1, duration: float = 3.0) -> np.ndarray:
    """Prediction horizon (s) from each start sample: the time until the larger of the two
    arms' angle errors first exceeds ``threshold`` (rad); ``duration`` if it never does
    within ``duration`` s (a lower bound then)."""
    compiled = compile_model(pendulum(x, run))
    out = np.empty(len(starts))
    for k, i0 in enumerate(starts):
        t, _, err = prediction_error(x, run, int(i0), duration, compiled)
        h = prediction_horizon(t, err, threshold)
        out[k] = min(h, t[-1] - t[0])
    return out


def horizon_starts(run: Run, spacing: float = 0.5, duration: float = 3.0,
                   span: tuple[float, float] | None = None) -> np.ndarray:
    """Prediction start samples every ``spacing`` s (from t = 0, or within ``span``)."""
    lo, hi = span if span is not None else (0.0, run.t[-1])
    return window_starts(run, (lo, min(hi, run.t[-1])), spacing, duration)


def summarize(h: np.ndarray) -> dict:
    """Median, quartiles, mean, first (from the first start) of horizons, s."""
    q1, med, q3 = np.percentile(h, [25, 50, 75])
    return {"n": int(h.size), "first": float(h[0]), "median": float(med), "q1": float(q1),
            "q3": float(q3), "mean": float(np.mean(h)), "min": float(np.min(h)),
            "max": float(np.max(h))}


def simulated_frame(x, run: Run, i0: int, duration: float) -> pd.DataFrame:
    """A prediction from the state at ``i0`` as a table for :func:`compare`: ``t`` (the
    measured clock), points ``pivot, elbow, tip`` (m) and ``arm1_angle, arm2_angle``."""
    p = pendulum(x, run)
    n = min(int(round(duration * FRAME_RATE)) + 1, run.t.size - i0)
    t = run.t[i0:i0 + n]
    q0, qd0 = state(p, *run.measured_state(i0))
    dense = np.linspace(t[0], t[-1], 4 * (n - 1) + 1)
    res = simulate(compile_model(p), float(t[-1]), t_start=float(t[0]), t_eval=dense, q0=q0,
                   qd0=qd0, rtol=1e-9, atol=1e-11, assemble=False)
    cols = {"t": res.t}
    for point, (body, marker) in {"pivot": ("arm1", "pivot"), "elbow": ("arm1", "elbow"),
                                  "tip": ("arm2", "tip")}.items():
        xy = res.point(body, marker)
        cols[f"{point}_x"], cols[f"{point}_y"] = xy[:, 0], xy[:, 1]
    th = angles(res)
    cols["arm1_angle"], cols["arm2_angle"] = th[:, 0], th[:, 1]
    return pd.DataFrame(cols)


def prediction_comparison(x, run: Run, i0: int, duration: float,
                          search: float = 0.02) -> Comparison:
    """:func:`compare` of a prediction from sample ``i0`` with the measured markers (m),
    the time offset searched in ``+-search`` s as a check of the alignment (which is
    zero by construction: the prediction starts at a measured frame)."""
    sim = simulated_frame(x, run, i0, duration)
    meas = run.world(float(x[0])).slice(run.t[i0] + search, run.t[i0] + duration - search)
    return compare(sim, meas, {"elbow": "elbow", "tip": "tip"},
                   orientations=[("elbow", "tip", "arm2_angle")], offset="search",
                   search=(-search, search))


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------

_C = {"fitted": "#d62728", "default": "#7f7f7f", "default_scaled": "#1f77b4",
      "measured": "#000000"}
_LABEL = {"fitted": "fitted", "default": "default (uniform bars, m2 = m1, no friction, "
          f"L1 = {DEFAULT_L1:g} m)", "default_scaled": "default with the fitted L1"}


def _figure(w, h, nrows=1, ncols=1, **kw):
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kw)


def figure_quality(runs: dict[str, Run], path) -> Figure:
    """Arm lengths (px) against time and against arm 1's angle, all runs: rigid to about a
    pixel, the two camera settings, and a small systematic dependence on the pose."""
    fig, axes = _figure(8.0, 5.6, 2, 2)
    for k, (name, run) in enumerate(runs.items()):
        c = f"C{k}"
        th1 = np.mod(run.theta[:, 0] + np.pi, 2 * np.pi) - np.pi
        bins = np.linspace(-np.pi, np.pi, 37)
        for j, (a, b) in enumerate((("pivot", "elbow"), ("elbow", "tip"))):
            d = np.hypot(*(run.clean[b] - run.clean[a]).T)
            n = 400  # 1-s medians
            m = d[: d.size // n * n].reshape(-1, n)
            tt = run.t[: d.size // n * n].reshape(-1, n).mean(axis=1)
            axes[0, j].plot(tt, np.nanmedian(m, axis=1), "-", color=c, lw=1.0, label=name)
            which = np.digitize(th1, bins) - 1
            med = [np.nanmedian(d[which == i]) if np.any(which == i) else np.nan
                   for i in range(bins.size - 1)]
            axes[1, j].plot(np.degrees(0.5 * (bins[1:] + bins[:-1])), np.array(med)
                            - np.nanmedian(d), "-", color=c, lw=1.0, label=name)
    for j, what in enumerate(("pivot-elbow", "elbow-tip")):
        axes[0, j].set_title(f"{what}: 1-s medians", fontsize=9)
        axes[0, j].set_xlabel("time (s)")
        axes[0, j].set_ylabel("length (px)")
        axes[1, j].set_title(f"{what}: median by arm-1 angle, minus the run's median",
                             fontsize=9)
        axes[1, j].set_xlabel("arm 1 angle (deg; -90 = hanging)")
        axes[1, j].set_ylabel("length deviation (px)")
        for a in axes[:, j]:
            a.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncols=2)
    save_figure(fig, path, dpi=90)
    return fig


def figure_error_growth(fit: Fit, run: Run, threshold: float, path) -> Figure:
    """Angle error against time since the window start, every fit window (the chaos)."""
    p = pendulum(fit.x, run)
    compiled = compile_model(p)
    n = int(round(fit.window * FRAME_RATE)) + 1
    fig, ax = _figure(7.5, 4.0)
    ax = ax[0, 0]
    curves = []
    for i0 in fit.starts:
        err = np.max(np.abs(wrap_angle(predict(p, run, int(i0), n, compiled)
                                       - run.theta[i0:i0 + n])), axis=1)
        curves.append(err)
        ax.semilogy(run.t[i0:i0 + n] - run.t[i0], err, color=_C["fitted"], lw=0.5, alpha=0.35)
    ax.semilogy(run.t[:n], np.median(curves, axis=0), color="k", lw=1.6,
                label="median over the windows")
    ax.axhline(threshold, color="k", ls="--", lw=0.8, label=f"{threshold:g} rad")
    ax.set_ylim(5e-4, 4)
    ax.set_xlabel("time since the window's measured initial state (s)")
    ax.set_ylabel("max |angle error| (rad)")
    ax.set_title(f"{run.name}, fitted model: error growth in the {fit.starts.size} fit windows",
                 fontsize=10)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save_figure(fig, path, dpi=100)
    return fig


def figure_calibration(run: Run, l1: float, path) -> Figure:
    """Calibrated stick figures (m, gravity down) over the first 0.2 s of a run."""
    w = run.world(l1)
    fig = plot_configurations(w.slice(0.0, 0.2), segments=[["pivot", "elbow", "tip"]],
                              times=np.linspace(0.0, 0.2, 6))
    fig.axes[0].set_title(f"{run.name} calibrated (x right, y up, gravity -y): first 0.2 s",
                          fontsize=10)
    save_figure(fig, path, dpi=90)
    return fig


def figure_energy(fit: Fit, run: Run, path) -> Figure:
    """Measured mechanical energy (fitted inertia) and the identified friction's decay."""
    p = pendulum(fit.x, run)
    e = energy(p, run.theta_smooth, run.omega)
    om = np.nan_to_num(run.omega)
    loss = cumulative_trapezoid(p.c1 * om[:, 0] ** 2 + p.c2 * (om[:, 1] - om[:, 0]) ** 2,
                                run.t, initial=0.0)
    i0 = int(fit.starts[0])
    fig, ax = _figure(7.5, 4.0)
    ax = ax[0, 0]
    ax.plot(run.t, e, color=_C["measured"], lw=0.6, label="measured state, fitted inertia")
    ax.plot(run.t, e[i0] - (loss - loss[i0]), color=_C["fitted"], lw=1.4,
            label="E(start) - identified viscous loss")
    ax.axvspan(*fit.span, color="0.85", zorder=0, label="part used for the fit")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mechanical energy (J per kg of arm 1)")
    ax.set_title(f"{run.name}: energy balance (friction c1 = {p.c1:.3g}, c2 = {p.c2:.3g} "
                 "N m s/rad per kg)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path, dpi=100)
    return fig


def figure_prediction(models: dict, run: Run, i0: int, duration: float, threshold: float,
                      path) -> Figure:
    """Measured and predicted angles from one measured state, and the error."""
    fig, axes = _figure(8.0, 6.0, 3, 1, sharex=True)
    t = run.t[i0:i0 + int(round(duration * FRAME_RATE)) + 1]
    for j in range(2):
        axes[j, 0].plot(t - t[0], np.degrees(run.theta[i0:i0 + t.size, j]), color="k", lw=2.2,
                        alpha=0.5, label="measured")
    for key, x in models.items():
        tt, pred, err = prediction_error(x, run, i0, duration)
        h = prediction_horizon(tt, err, threshold)
        for j in range(2):
            axes[j, 0].plot(tt - tt[0], np.degrees(pred[:, j]), color=_C[key], lw=1.0,
                            label=_LABEL[key])
        axes[2, 0].semilogy(tt - tt[0], np.max(err, axis=1), color=_C[key], lw=1.0,
                            label=f"{key}: horizon {h:.3g} s")
        if math.isfinite(h):
            axes[2, 0].axvline(h, color=_C[key], ls=":", lw=1.0)
    axes[2, 0].axhline(threshold, color="k", ls="--", lw=0.8)
    axes[0, 0].set_ylabel("arm 1 angle (deg)")
    axes[1, 0].set_ylabel("arm 2 angle (deg)")
    axes[2, 0].set_ylabel("max |angle error| (rad)")
    axes[2, 0].set_ylim(1e-4, 4)
    axes[2, 0].set_xlabel(f"time after the measured initial state at t = {t[0]:.3g} s (s)")
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[2, 0].legend(fontsize=7, loc="lower right")
    for a in axes[:, 0]:
        a.grid(True, alpha=0.3)
    axes[0, 0].set_title(f"{run.name} (held out): prediction from a measured state; threshold "
                         f"{threshold:g} rad", fontsize=10)
    save_figure(fig, path, dpi=90)
    return fig


def figure_horizons(results: dict, threshold: float, path) -> Figure:
    """Horizons per held-out run and model: box plots over the prediction starts."""
    fig, ax = _figure(8.0, 4.2)
    ax = ax[0, 0]
    runs = list(results)
    keys = ["default", "default_scaled", "fitted"]
    width = 0.25
    for j, key in enumerate(keys):
        data = [results[r][key] for r in runs]
        pos = np.arange(len(runs)) + (j - 1) * width
        bp = ax.boxplot(data, positions=pos, widths=width * 0.85, patch_artist=True,
                        showfliers=True, flierprops={"markersize": 2})
        for box in bp["boxes"]:
            box.set_facecolor(_C[key])
            box.set_alpha(0.6)
        ax.plot([], [], "s", color=_C[key], label=_LABEL[key])
    ax.set_xticks(np.arange(len(runs)), runs)
    ax.set_yscale("log")
    ax.set_ylabel("prediction horizon (s)")
    ax.set_title(f"Held-out runs: time until an arm angle is off by {threshold:g} rad "
                 "(starts every 0.5 s)", fontsize=10)
    ax.grid(True, axis="y", alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left")
    save_figure(fig, path, dpi=100)
    return fig


# --------------------------------------------------------------------------------------------
# the whole study
# --------------------------------------------------------------------------------------------


def _clean(v):
    if isinstance(v, dict):
        return {str(k): _clean(w) for k, w in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(w) for w in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def machine() -> dict:
    """Where the numbers were produced."""
    import numba
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__}


def run_study(data=None, out="out/validation", figures=None, *, fit_run="run0",
              span=(0.0, 20.0), spacing=0.5, windows=(0.1, 0.2, 0.3, 0.5),
              threshold: float = 0.1, duration: float = 3.0, start_spacing: float = 0.5,
              example_run="run1", log=print) -> dict:
    """The whole validation; returns the report (also written to ``out``).

    Parameters
    ----------
    data : path, optional
        Data folder (see :func:`data_folder`).
    out : path
        Report folder.
    figures : path, optional
        Figure folder (default ``out``).
    fit_run, span, spacing, windows
        The identification (:func:`identify_parameters`).
    threshold : float
        Angle error that ends a prediction, rad.
    duration : float
        Longest prediction, s (a horizon equal to it is a lower bound).
    start_spacing : float
        s between prediction starts on the held-out runs.
    example_run : str
        Held-out run of the example figures.
    """
    t0 = time.perf_counter()
    folder = data_folder(data)
    msg = missing_data(folder)
    if msg:
        raise FileNotFoundError(msg)
    out = Path(out)
    figures = Path(figures) if figures is not None else out
    out.mkdir(parents=True, exist_ok=True)
    figures.mkdir(parents=True, exist_ok=True)
    log(f"data: {folder}")
    runs = {name: load_run(folder, name) for name in RUN_NAMES}
    quality = {}
    for name, r in runs.items():
        q = r.quality
        a1, a2 = q.rigid[("pivot", "elbow")], q.rigid[("elbow", "tip")]
        piv = q.fixed["pivot"]
        quality[name] = {
            "frames": q.n_frames, "duration_s": q.duration, "missing": sum(q.missing.values()),
            "outliers": len(q.outliers), "pivot_rms_px": piv.rms, "pivot_p95_px": piv.p95,
            "arm1_px": r.l1_px, "arm1_sd_px": a1.sd, "arm2_px": r.l2_px, "arm2_sd_px": a2.sd,
            "arm1_drift_px": a1.drift, "arm2_drift_px": a2.drift,
            "gravity_deg_from_image_down": r.gravity_rotation_deg}
        log(f"{name}: {q.n_frames} frames, {len(q.outliers)} outliers, arms {r.l1_px:.2f} / "
            f"{r.l2_px:.2f} px (sd {a1.sd:.2f} / {a2.sd:.2f}), pivot rms {piv.rms:.2f} px, "
            f"gravity {r.gravity_rotation_deg:+.2f} deg from image down")

    log(f"identification on {fit_run}, t in {span} s, windows {windows} s every {spacing} s")
    fit = identify_parameters(runs[fit_run], span, spacing, windows, log=log)
    ident = fit.identification
    log(str(ident))
    log(f"friction from the energy balance alone:\n{fit.energy_friction}")
    # robustness: the same joint fit on each half of the span
    mid = 0.5 * (span[0] + span[1])
    halves = {f"{a:g}-{b:g} s": refit(fit, runs[fit_run], (a, b), log=log).values
              for a, b in ((span[0], mid), (mid, span[1]))}
    roll = roll_check(fit, runs[fit_run])
    log(f"gravity-direction check on {fit_run}: the windows ask for a rotation of "
        f"{math.degrees(roll.x[0]):+.3f} deg (95 % interval {math.degrees(roll.ci_low[0]):+.3f}"
        f" .. {math.degrees(roll.ci_high[0]):+.3f}); rms {roll.residual_summary['rms']:.4g} "
        f"rad against {fit.sigma_angle:.4g} without it")
    x_fit = fit.physical
    x_scaled = DEFAULT_X.copy()
    x_scaled[0] = x_fit[0]
    models = {"fitted": x_fit, "default": DEFAULT_X, "default_scaled": x_scaled}
    # the fit run in its corrected frame (its roll is a calibration of that run only)
    runs[fit_run] = runs[fit_run].rotated(fit.roll)

    # the rest of the fit run: same run, not used by the fit (a check, not held out)
    rest = horizon_starts(runs[fit_run], start_spacing, duration, (span[1], runs[fit_run].t[-1]))
    in_run = {k: summarize(horizons(x, runs[fit_run], rest, threshold, duration))
              for k, x in models.items()}
    log(f"{fit_run} after the fit span: median horizon " + ", ".join(
        f"{k} {v['median']:.3f} s" for k, v in in_run.items()))

    held_out = [n for n in RUN_NAMES if n != fit_run]
    raw: dict[str, dict[str, np.ndarray]] = {}
    table = {}
    for name in held_out:
        r = runs[name]
        starts = horizon_starts(r, start_spacing, duration)
        raw[name] = {k: horizons(x, r, starts, threshold, duration) for k, x in models.items()}
        table[name] = {k: summarize(h) for k, h in raw[name].items()}
        table[name]["starts_s"] = [float(r.t[i]) for i in starts]
        log(f"{name}: horizon median (first start) fitted {table[name]['fitted']['median']:.3f}"
            f" ({table[name]['fitted']['first']:.3f}) s, default "
            f"{table[name]['default']['median']:.3f} ({table[name]['default']['first']:.3f}) s,"
            f" default with fitted L1 {table[name]['default_scaled']['median']:.3f} s")
    pooled = {k: summarize(np.concatenate([raw[n][k] for n in held_out])) for k in models}
    wins = {k: int(sum(np.median(raw[n]["fitted"]) > np.median(raw[n][k]) for n in held_out))
            for k in ("default", "default_scaled")}
    share = {k: {n: float(np.mean(raw[n]["fitted"] > raw[n][k])) for n in held_out}
             for k in ("default", "default_scaled")}
    log("share of starts where the fitted model's horizon is longer: " + ", ".join(
        f"vs {k} " + " ".join(f"{n} {v:.0%}" for n, v in d.items()) for k, d in share.items()))
    sensitivity = {}
    for thr in (0.05, 0.2):
        sensitivity[f"{thr:g} rad"] = {
            k: float(np.median(np.concatenate([horizons(x, runs[n], horizon_starts(
                runs[n], 2.0, duration), thr, duration) for n in held_out])))
            for k, x in models.items()}
    # how much the horizon depends on which part of the fit run was used
    coarse = {n: horizon_starts(runs[n], 2.0, duration) for n in held_out}
    halves_horizon = {
        label: float(np.median(np.concatenate([horizons(np.array([v[k] for k in NAMES]),
                                                        runs[n], coarse[n], threshold,
                                                        duration) for n in held_out])))
        for label, v in {"full span": fit.values, **halves}.items()}
    log("median held-out horizon (starts every 2 s) by fit span: " + ", ".join(
        f"{k} {v:.3f} s" for k, v in halves_horizon.items()))

    # compare / align on one held-out prediction
    # (from the first start, over the fitted model's horizon there)
    ex = runs[example_run]
    i_ex = int(horizon_starts(ex, start_spacing, duration)[0])
    h_ex = float(np.clip(table[example_run]["fitted"]["first"], 0.15, 1.0))
    comp = prediction_comparison(x_fit, ex, i_ex, h_ex)
    log(str(comp))

    figure_quality(runs, figures / "quality_arm_lengths.png")
    figure_calibration(runs[fit_run], x_fit[0], figures / "calibrated_configurations.png")
    res_fig = plot_identification(ident)
    res_fig.axes[0].set_title(
        f"Identification residuals ({fit.n_angle} angle + {fit.n_energy} energy, each "
        "divided by its block rms)", fontsize=9)
    save_figure(res_fig, figures / "identification_residuals.png", dpi=80)
    figure_energy(fit, runs[fit_run], figures / "energy_balance.png")
    figure_prediction(models, ex, i_ex, 1.5, threshold,
                      figures / f"prediction_{example_run}.png")
    figure_error_growth(fit, runs[fit_run], threshold, figures / "error_growth.png")
    figure_horizons(raw, threshold, figures / "horizons.png")
    align_fig = plot_alignment(comp.alignment, unit="m")
    save_figure(align_fig, figures / "alignment.png", dpi=90)
    traj = plot_trajectories(comp, every=20, title=f"{example_run}: measured (solid) and "
                             "predicted (dashed) markers, symbols every 50 ms")
    save_figure(traj, figures / f"trajectories_{example_run}.png", dpi=80)

    report = {
        "machine": machine(),
        "data": str(folder),
        "seconds": round(time.perf_counter() - t0, 1),
        "settings": {"fit_run": fit_run, "span_s": list(span), "window_spacing_s": spacing,
                     "windows_s": list(windows), "threshold_rad": threshold,
                     "prediction_cap_s": duration, "start_spacing_s": start_spacing,
                     "savgol": list(runs[fit_run].sg), "default_x": dict(zip(
                         NAMES, map(float, DEFAULT_X), strict=True))},
        "quality": quality,
        "calibration": {n: {"arm1_px": r.l1_px, "arm2_px": r.l2_px,
                            "L2_over_L1": r.length_ratio,
                            "scale_mm_per_px": 1e3 * float(x_fit[0]) / r.l1_px,
                            "gravity_deg_from_image_down": r.gravity_rotation_deg}
                        for n, r in runs.items()},
        "fit": {"values": fit.values, "units": UNITS, "meaning": MEANING,
                "table": ident.table().to_dict("records"), "notes": ident.notes,
                "residuals": ident.residual_summary, "correlation": ident.corr,
                "roll_deg": math.degrees(fit.roll),
                "roll_check": {"deg": math.degrees(roll.x[0]),
                               "ci_deg": [math.degrees(roll.ci_low[0]),
                                          math.degrees(roll.ci_high[0])],
                               "rms_rad": roll.residual_summary["rms"]},
                "energy_only_friction": fit.energy_friction.table().to_dict("records"),
                "halves": halves,
                "halves_median_horizon_s": halves_horizon,
                "coefficients_run0_per_kg": coefficients(pendulum(x_fit, runs[fit_run])),
                "sigma_angle_rad": fit.sigma_angle, "sigma_energy": fit.sigma_energy,
                "n_windows": int(fit.starts.size), "window_s": fit.window,
                "stages": fit.stages, "seconds": round(fit.seconds, 1),
                "derived": {"L2_m_" + n: float(x_fit[0]) * r.length_ratio
                            for n, r in runs.items()}},
        "in_run_check": {"run": fit_run, "span_s": [span[1], float(runs[fit_run].t[-1])],
                         **in_run},
        "held_out": table,
        "held_out_pooled": pooled,
        "fitted_beats_median": wins,
        "share_of_starts_fitted_longer": share,
        "threshold_sensitivity_median_s": sensitivity,
        "comparison_example": {"run": example_run, "start_s": float(ex.t[i_ex]),
                               "duration_s": h_ex, **comp.to_dict()},
    }
    report = _clean(report)
    (out / "report.json").write_text(json.dumps(report, indent=2))
    (out / "report.md").write_text(markdown(report))
    log(f"written: {out / 'report.json'}, {out / 'report.md'}, figures in {figures} "
        f"({report['seconds']} s)")
    return report


def markdown(rep: dict) -> str:
    """The report as markdown tables."""
    s = rep["settings"]
    lines = ["# Double-pendulum validation report", "",
             f"Data: `{rep['data']}`. Machine: {rep['machine']['cpu']}, "
             f"{rep['machine']['cores']} cores, {rep['machine']['platform']}; Python "
             f"{rep['machine']['python']}, numpy {rep['machine']['numpy']}, numba "
             f"{rep['machine']['numba']}. Run time {rep['seconds']} s.", "",
             "## Quality and calibration", "",
             "| run | frames | outliers | arm 1 (px) | arm 2 (px) | arm sd (px) | pivot rms "
             "(px) | gravity from image down (deg) | scale (mm/px) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n, q in rep["quality"].items():
        c = rep["calibration"][n]
        lines.append(f"| {n} | {q['frames']} | {q['outliers']} | {q['arm1_px']:.2f} | "
                     f"{q['arm2_px']:.2f} | {q['arm1_sd_px']:.2f} / {q['arm2_sd_px']:.2f} | "
                     f"{q['pivot_rms_px']:.2f} | {q['gravity_deg_from_image_down']:+.2f} | "
                     f"{c['scale_mm_per_px']:.4f} |")
    f = rep["fit"]
    lines += ["", f"## Identified parameters ({s['fit_run']}, t = {s['span_s'][0]:g}-"
              f"{s['span_s'][1]:g} s, {f['n_windows']} windows of {f['window_s']:g} s)", "",
              "| parameter | meaning | value | 95 % interval | default |", "|---|---|---|---|---|"]
    for row in f["table"]:
        n = row["name"]
        unit = "" if f["units"][n] == "1" else f" {f['units'][n]}"
        lines.append(f"| {n} | {f['meaning'][n]} | {row['value']:.4g}{unit} | "
                     f"[{row['ci_low']:.4g}, {row['ci_high']:.4g}] | "
                     f"{s['default_x'][n]:.4g} |")
    lines += ["", f"Residuals: {f['residuals']['m']} (rms angle error "
              f"{f['sigma_angle_rad']:.4g} rad over the windows), lag-1 autocorrelation "
              f"{f['residuals']['lag1_autocorrelation']:.2f}: the intervals assume independent "
              "residuals and are too narrow."]
    lines += [f"- note: {n}" for n in f["notes"]]
    lines += ["", "The same joint fit on each half of the span (from the values above):", "",
              "| span | " + " | ".join(NAMES) + " | held-out median horizon (s) |",
              "|---|" + "---|" * (len(NAMES) + 1)]
    hh = f["halves_median_horizon_s"]
    lines.append("| full | " + " | ".join(f"{f['values'][n]:.4g}" for n in NAMES)
                 + f" | {hh['full span']:.3f} |")
    for label, v in f["halves"].items():
        lines.append(f"| {label} | " + " | ".join(f"{v[n]:.4g}" for n in NAMES)
                     + f" | {hh[label]:.3f} |")
    ef = {r["name"]: r for r in f["energy_only_friction"]}
    lines += ["", "Friction from the energy balance alone: " + ", ".join(
        f"{n} {ef[n]['value']:.3g} [{ef[n]['ci_low']:.3g}, {ef[n]['ci_high']:.3g}]"
        for n in ("c1", "c2")) + ".", "",
        f"Gravity direction check: the windows ask for a further "
        f"{f['roll_check']['deg']:+.3f} deg rotation ({f['roll_check']['ci_deg'][0]:+.3f} .. "
        f"{f['roll_check']['ci_deg'][1]:+.3f}).", ""]
    lines += ["", f"## Prediction horizon (threshold {s['threshold_rad']:g} rad on either arm's "
              f"angle, starts every {s['start_spacing_s']:g} s, capped at "
              f"{s['prediction_cap_s']:g} s)", "",
              "| run | starts | fitted: median [IQR] (first) | default | default, fitted L1 |",
              "|---|---|---|---|---|"]

    def cell(d):
        return f"{d['median']:.3f} [{d['q1']:.3f}, {d['q3']:.3f}] ({d['first']:.3f})"
    ir = rep["in_run_check"]
    lines.append(f"| {ir['run']} after the fit span (not held out) | {ir['fitted']['n']} | "
                 f"{cell(ir['fitted'])} | {cell(ir['default'])} | "
                 f"{cell(ir['default_scaled'])} |")
    for n, d in rep["held_out"].items():
        lines.append(f"| {n} | {d['fitted']['n']} | {cell(d['fitted'])} | {cell(d['default'])}"
                     f" | {cell(d['default_scaled'])} |")
    p = rep["held_out_pooled"]
    lines.append(f"| all held out | {p['fitted']['n']} | {cell(p['fitted'])} | "
                 f"{cell(p['default'])} | {cell(p['default_scaled'])} |")
    lines += ["", "Share of starts where the fitted model's horizon is longer: " + "; ".join(
        f"than {k}: " + ", ".join(f"{n} {v:.0%}" for n, v in d.items())
        for k, d in rep["share_of_starts_fitted_longer"].items()) + ".", ""]
    lines += ["", "Median horizon over the held-out runs at other thresholds (starts every 2 s):",
              ""]
    for thr, d in rep["threshold_sensitivity_median_s"].items():
        lines.append(f"- {thr}: " + ", ".join(f"{k} {v:.3f} s" for k, v in d.items()))
    c = rep["comparison_example"]
    lines += ["", f"## Comparison example ({c['run']}, from t = {c['start_s']:.3g} s over "
              f"{c['duration_s']:.3g} s)", "",
              f"Searched time offset {c['offset_s'] * 1e3:+.2f} ms (0 expected)."]
    for q in c["quantities"]:
        unit, k = ("mm", 1e3) if q["kind"] == "position" else ("deg", 180 / math.pi)
        lines.append(f"- {q['name']}: RMSE {q['rmse'] * k:.3g} {unit}, max "
                     f"{q['max_abs'] * k:.3g} {unit}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """Command line: ``--data DIR --out DIR --figures DIR``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", help=f"data folder (default ${DATA_ENV} or {DEFAULT_DATA})")
    ap.add_argument("--out", default="out/validation", help="report folder")
    ap.add_argument("--figures", help="figure folder (default: --out)")
    ap.add_argument("--threshold", type=float, default=0.1, help="angle error, rad")
    args = ap.parse_args(argv)
    try:
        run_study(args.data, args.out, args.figures, threshold=args.threshold)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
