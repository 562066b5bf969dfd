"""Figures of one inversion run, mirroring the paper's Section 4 (Figs. 5-9) plus loads.

Every function takes an :class:`~inversim.models.inverter.Inversion` (``run_inversion()``),
builds a :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot state: safe headless,
in tests and in threads) and returns it; pass ``path=`` to save it atomically as well.

=========================  ===========================================================
function                   mirrors
=========================  ===========================================================
:func:`plot_trajectory`    Fig. 5, body trajectory with numbered still shots
:func:`plot_contact_forces` Fig. 6, the contact multipliers f_n, f_t and the regions
:func:`plot_orientation`   Fig. 7, body angular velocity (and orientation, Fig. 11)
:func:`plot_singularity`   Fig. 8, the configuration at the singularity
:func:`plot_residuals`     Fig. 9, residuals of the kinematic constraints
:func:`plot_joint_loads`   the joint forces and torques of Eq. 30 (not plotted in the paper)
:func:`plot_machine`       chain force, drive power, pallet stroke and angle (not plotted)
:func:`write_all`          all of the above into a directory (used by ``inversim run``)
:func:`animate`            a GIF of the mechanism over time (optional, needs pillow)
=========================  ===========================================================

Display units: lengths in mm, angles in degrees, forces in N, torques in N m, power in W,
time in s.  Colours are the Okabe-Ito colour-blind-safe palette; the contact regions are
Region 1 stick (blue), 2 slide (orange), 3 free (green), 4 re-contact/rocking (purple).

Example
-------
>>> from inversim.models.inverter import run_inversion
>>> run = run_inversion()                                     # doctest: +SKIP
>>> paths = write_all(run, "out/figures")                     # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Ellipse, Patch

__all__ = [
    "save_figure",
    "choose_shots",
    "plot_trajectory",
    "plot_contact_forces",
    "plot_orientation",
    "plot_singularity",
    "plot_residuals",
    "plot_joint_loads",
    "plot_machine",
    "write_all",
    "animate",
    "FIGURES",
    "REGION_NAMES",
]

MM = 1e3
DEG = 180.0 / math.pi
JOINTS = ("toe", "ankle", "knee", "hip")
JOINT_LABELS = {"toe": "toe J1", "ankle": "ankle J2", "knee": "knee J3", "hip": "hip J4"}
JOINT_SYMBOLS = {"toe": "φ1", "ankle": "φ2", "knee": "φ3", "hip": "φ4"}
# parameter names of the joint ranges
_LIMIT_PARAMS = {"toe": "toe_angle", "ankle": "ankle_angle", "knee": "knee_angle",
                 "hip": "hip_joint_angle"}

# Okabe-Ito
_BLACK, _ORANGE, _SKY, _GREEN = "#000000", "#E69F00", "#56B4E9", "#009E73"
_YELLOW, _BLUE, _VERMILLION, _PURPLE = "#F0E442", "#0072B2", "#D55E00", "#CC79A7"
_GREY, _LIGHT = "#6e6e6e", "#c8c8c8"

REGION_COLORS = {1: _BLUE, 2: _ORANGE, 3: _GREEN, 4: _PURPLE}
REGION_NAMES = {
    1: "Region 1: stick (f_n > 0, f_t > 0)",
    2: "Region 2: slide (f_n > 0, f_t = 0)",
    3: "Region 3: free (f_n = f_t = 0)",
    4: "Region 4: re-contact, rocking (f_n > 0)",
}
_SHORT_REGION = {1: "stick", 2: "slide", 3: "free", 4: "re-contact"}

PAPER_SINGULARITY_TIME = 0.72  # s, Section 4 / Fig. 7
PAPER_MAX_RESIDUAL = 0.3e-3  # m, Section 4 / Fig. 9

FIGURES = {
    "fig5_trajectory.png": "plot_trajectory",
    "fig6_contact_forces.png": "plot_contact_forces",
    "fig7_orientation.png": "plot_orientation",
    "fig8_singularity.png": "plot_singularity",
    "fig9_residuals.png": "plot_residuals",
    "joint_loads.png": "plot_joint_loads",
    "machine.png": "plot_machine",
}


# --------------------------------------------------------------------------- infrastructure
def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 150, *,
                svg: bool = False) -> Path:
    """Save ``fig`` atomically: a temporary file in the same directory, then ``os.replace``.

    The format follows the suffix (``.png``, ``.svg``, ``.pdf``); with ``svg=True`` an SVG
    copy is written beside a raster file.  Returns the path.
    """
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".") or "png"
    if fmt not in ("png", "svg", "pdf"):
        raise ValueError(f"{path}: figures are saved as .png, .svg or .pdf")
    path.parent.mkdir(parents=True, exist_ok=True)
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    targets = [(path, fmt)]
    if svg and fmt != "svg":
        targets.append((path.with_suffix(".svg"), "svg"))
    for target, f in targets:
        tmp = target.with_name(f".{target.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
        try:
            fig.savefig(tmp, format=f, dpi=dpi)
            os.replace(tmp, target)
        finally:
            if tmp.exists():
                tmp.unlink()
    return path


def _figure(figsize, nrows=1, ncols=1, **kw):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _finish(fig: Figure, path) -> Figure:
    if path is not None:
        save_figure(fig, path)
    return fig


def _style(ax) -> None:
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)


def _param(run, name: str, default=None):
    try:
        v = run.params[name]
    except (KeyError, AttributeError, TypeError, IndexError):
        return default
    try:
        v = float(v)
    except (TypeError, ValueError):
        return default
    return default if math.isnan(v) else v


def _summary(run) -> dict:
    return getattr(run, "summary", None) or {}


def _events(run) -> list:
    res = getattr(run, "result", None)
    return list(getattr(res, "events", None) or [])


def _t(run) -> np.ndarray:
    return run.series["t"].to_numpy(float)


def _col(run, name: str, scale: float = 1.0) -> np.ndarray | None:
    s = run.series
    if name not in s.columns:
        return None
    return s[name].to_numpy(float) * scale


def _index_at(run, time: float) -> int:
    t = _t(run)
    return int(np.clip(np.argmin(np.abs(t - time)), 0, t.size - 1))


def _row(run, time: float) -> dict[str, float]:
    k = _index_at(run, time)
    return {c: v for c, v in run.series.iloc[k].items()}


def _valid_time(run, x) -> float | None:
    """``x`` as a float if it is a time inside the run, else None."""
    if x is None:
        return None
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    t = _t(run)
    if not math.isfinite(x) or x < t[0] - 1e-9 or x > t[-1] + 1e-9:
        return None
    return x


def region_spans(run) -> list[tuple[float, float, int]]:
    """``(start, end, region)`` intervals; boundaries at the transition events when known."""
    t = _t(run)
    if "region" not in run.series.columns or t.size == 0:
        return []
    r = run.series["region"].to_numpy().astype(int)
    change = np.flatnonzero(r[1:] != r[:-1]) + 1
    ev = sorted(e.time for e in _events(run)
                if e.element in ("stop", "contact", "orientation")
                and e.kind in ("released", "closed"))
    bounds = []
    for k in change:
        inside = [x for x in ev if t[k - 1] < x <= t[k] + 1e-12]
        bounds.append(inside[-1] if inside else 0.5 * (t[k - 1] + t[k]))
    starts = [float(t[0]), *bounds]
    ends = [*bounds, float(t[-1])]
    regions = [int(r[0]), *(int(r[k]) for k in change)]
    return list(zip(starts, ends, regions, strict=True))


def _shade_regions(ax, run, alpha=0.13) -> list[int]:
    seen = []
    for a, b, reg in region_spans(run):
        ax.axvspan(a, b, color=REGION_COLORS.get(reg, _LIGHT), alpha=alpha, lw=0, zorder=0)
        if reg not in seen:
            seen.append(reg)
    return sorted(seen)


def _region_handles(regions: Iterable[int], alpha=0.35) -> list[Patch]:
    return [Patch(facecolor=REGION_COLORS.get(r, _LIGHT), alpha=alpha,
                  label=REGION_NAMES.get(r, f"Region {r}")) for r in regions]


def _curve_join_labels(run) -> list[tuple[float, str]]:
    """(time, 'front roller enters the turn') for each track/chain join event."""
    out, count = [], {}
    for e in _events(run):
        if e.kind != "curve_join":
            continue
        n = count.get(e.element, 0)
        count[e.element] = n + 1
        what = ("enters" if n == 0 else "leaves") if n < 2 else f"join {n + 1}"
        out.append((e.time, f"{e.element.replace('_', ' ')} {what} the turn"))
    return out


_EVENT_STYLE = {
    # kind -> (marker, colour, legend label)
    "transition": ("v", _BLACK, "contact/stop released or closed"),
    "limit": ("X", _VERMILLION, "joint end stop closes (impact)"),
    "join": ("|", _GREY, "roller passes a straight/arc join"),
}


def _classify(e) -> str | None:
    if e.kind == "curve_join":
        return "join"
    if "_limit." in str(e.element):
        return "limit" if e.kind == "closed" else None
    if e.element in ("stop", "contact") and e.kind in ("released", "closed"):
        return "transition"
    return None


def _event_rug(ax, run) -> list[Line2D]:
    """Event markers along the top edge of ``ax``; returns legend handles."""
    groups: dict[str, list[float]] = {}
    for e in _events(run):
        c = _classify(e)
        if c is not None:
            groups.setdefault(c, []).append(e.time)
    handles = []
    tr = ax.get_xaxis_transform()
    for kind, times in groups.items():
        marker, color, label = _EVENT_STYLE[kind]
        times = sorted(set(round(x, 9) for x in times))
        ms = 9 if marker == "|" else 6
        ax.plot(times, np.full(len(times), 1.0), transform=tr, ls="none", marker=marker,
                color=color, ms=ms, mew=1.4, clip_on=False, zorder=5)
        handles.append(Line2D([], [], ls="none", marker=marker, color=color, ms=ms, mew=1.4,
                              label=label))
    return handles


def _key_times(run) -> dict[str, float]:
    """The named instants of the run that exist (lift-off, legs stretched, ...)."""
    s = _summary(run)
    out = {}
    for key, label in (("slide_time", "slide starts"), ("lift_off_time", "lift-off"),
                       ("legs_stretched_time", "legs stretched"),
                       ("recontact_time", "re-contact")):
        v = _valid_time(run, s.get(key))
        if v is not None:
            out[label] = v
    return out


def _first_limit_after(run, after: float) -> tuple[float, str] | None:
    for e in _events(run):
        if e.kind == "closed" and "_limit." in str(e.element) and e.time >= after:
            joint = str(e.element).split("_limit")[0]
            side = str(e.element).split(".")[-1]
            return e.time, f"{joint} at its {side} limit"
    return None


def singularity_time(run) -> tuple[float, str]:
    """The instant of Fig. 8 and its description.

    ``summary["legs_stretched_time"]`` if the legs reached their stretched limits, else the
    time of the largest ``|body_angular_acceleration|`` (the whip of the body about the hip).
    """
    t = _valid_time(run, _summary(run).get("legs_stretched_time"))
    if t is not None:
        joint = _summary(run).get("legs_stretched_joint")
        return t, "legs stretched" + (f" ({joint} reached its limit)" if joint else "")
    acc = _col(run, "body_angular_acceleration")
    tt = _t(run)
    if acc is None or not np.isfinite(acc).any():
        return float(tt[-1]), "end of run"
    k = int(np.nanargmax(np.abs(acc)))
    return float(tt[k]), "largest body angular acceleration"


# ---------------------------------------------------------------------------- the mechanism
class _Mechanism:
    """Artists for the whole machine and bird at one instant (updated for animation)."""

    def __init__(self, ax, run, *, color=_BLACK, machine_color=_GREY, body_face=None,
                 alpha=1.0, lw=1.5, zorder=3, joint_size=4.5, roller_radius=7.0,
                 pallet_width=None, machine=True):
        self.ax = ax
        self.lam = _param(run, "body_half_length", 0.097) * MM
        self.eta = _param(run, "body_half_height", 0.057) * MM
        self.width = (pallet_width if pallet_width is not None
                      else _param(run, "pallet_width", 0.15)) * MM
        self.machine = machine
        kw = dict(alpha=alpha, zorder=zorder, solid_capstyle="round")
        mc = machine_color
        if machine:
            (self.trolley,) = ax.plot([], [], color=mc, lw=lw * 2.2, **kw)
            (self.link,) = ax.plot([], [], color=mc, lw=lw, **kw)
            (self.pin,) = ax.plot([], [], ls="none", marker="o", ms=joint_size * 0.9,
                                  mfc="white", mec=mc, alpha=alpha, zorder=zorder + 1)
            (self.spring,) = ax.plot([], [], color=mc, lw=lw * 0.6, **kw)
            self.rollers = [Circle((0, 0), roller_radius, fc="white", ec=mc, lw=lw * 0.8,
                                   alpha=alpha, zorder=zorder + 1) for _ in range(2)]
            for c in self.rollers:
                ax.add_patch(c)
        (self.pallet,) = ax.plot([], [], color=mc, lw=lw * 3.0, **kw)
        self.body = Ellipse((0, 0), 2 * self.lam, 2 * self.eta, angle=0.0,
                            fc=body_face if body_face is not None else "none",
                            ec=color, lw=lw, alpha=alpha, zorder=zorder)
        ax.add_patch(self.body)
        (self.hipline,) = ax.plot([], [], color=color, lw=lw * 0.6, ls=(0, (2, 1.5)), **kw)
        (self.leg,) = ax.plot([], [], color=color, lw=lw * 1.3, **kw)
        (self.joints,) = ax.plot([], [], ls="none", marker="o", ms=joint_size, mfc="white",
                                 mec=color, mew=lw * 0.7, alpha=alpha, zorder=zorder + 2)
        (self.centre,) = ax.plot([], [], ls="none", marker="+", ms=joint_size * 1.4,
                                 color=color, alpha=alpha, zorder=zorder + 2)

    @staticmethod
    def _p(row, name):
        return np.array([row[f"{name}_x"], row[f"{name}_y"]]) * MM

    def update(self, row, body_face=None):
        p = self._p
        th = float(row["pallet_angle"])
        u = np.array([math.cos(th), math.sin(th)])
        pc = p(row, "pallet_centre")
        ends = np.array([pc - 0.5 * self.width * u, pc + 0.5 * self.width * u])
        self.pallet.set_data(ends[:, 0], ends[:, 1])
        if self.machine:
            fr, br = p(row, "front_roller"), p(row, "back_roller")
            self.trolley.set_data([fr[0], br[0]], [fr[1], br[1]])
            for c, xy in zip(self.rollers, (fr, br), strict=True):
                c.center = tuple(xy)
            pin, a1 = p(row, "pin"), p(row, "link_pin")
            self.link.set_data([pin[0], a1[0]], [pin[1], a1[1]])
            self.pin.set_data([pin[0]], [pin[1]])
            zz = _zigzag(p(row, "trolley_axis"), pc)
            self.spring.set_data(zz[:, 0], zz[:, 1])
        leg = np.array([p(row, j) for j in JOINTS])
        self.leg.set_data(leg[:, 0], leg[:, 1])
        self.joints.set_data(leg[:, 0], leg[:, 1])
        c = p(row, "body_centre")
        self.body.set_center(tuple(c))
        self.body.set_angle(float(row["body_angle"]) * DEG)
        if body_face is not None:
            self.body.set_facecolor(body_face)
        self.hipline.set_data([leg[-1, 0], c[0]], [leg[-1, 1], c[1]])
        self.centre.set_data([c[0]], [c[1]])
        return self

    def artists(self) -> list:
        out = [self.pallet, self.body, self.hipline, self.leg, self.joints, self.centre]
        if self.machine:
            out += [self.trolley, self.link, self.pin, self.spring, *self.rollers]
        return out


def _zigzag(a: np.ndarray, b: np.ndarray, n: int = 6, amp: float = 5.0) -> np.ndarray:
    """A spring drawn from ``a`` to ``b`` (straight ends, ``n`` zigzags, mm)."""
    d = b - a
    length = float(np.hypot(*d))
    if length < 1e-9:
        return np.array([a, b])
    u = d / length
    nrm = np.array([-u[1], u[0]])
    s = np.linspace(0.2, 0.8, 2 * n + 1)
    pts = [a, a + 0.2 * d]
    for i, si in enumerate(s[1:-1]):
        pts.append(a + si * d + (amp if i % 2 == 0 else -amp) * nrm)
    pts += [a + 0.8 * d, b]
    return np.array(pts)


def _draw_track(ax, run, n=600) -> list:
    handles = []
    model = getattr(run, "model", None)
    for name, style, label in (("track", dict(color=_LIGHT, lw=2.5), "track (rollers)"),
                               ("chain", dict(color=_LIGHT, lw=1.0, ls="--"), "chain path")):
        curve = getattr(model, name, None)
        if curve is None:
            continue
        try:
            pts = np.asarray(curve.sample(n)) * MM
        except Exception:  # noqa: BLE001 - a drawing aid, never fatal
            continue
        (h,) = ax.plot(pts[:, 0], pts[:, 1], zorder=1, label=label, **style)
        handles.append(h)
    ax.plot([0], [0], marker="+", color=_GREY, ms=9, zorder=1)
    return handles


def _mechanism_points(row) -> np.ndarray:
    names = ["body_centre", *JOINTS, "pallet_centre", "front_roller", "back_roller", "pin"]
    return np.array([[row[f"{n}_x"], row[f"{n}_y"]] for n in names if f"{n}_x" in row]) * MM


# ------------------------------------------------------------------------------ still shots
def choose_shots(run, shots: int = 7, min_gap: float | None = None) -> list[tuple[float, str]]:
    """``shots`` instants for Fig. 5 with a description each, in time order.

    Chosen from the run's events like the paper's: one in Region 1, one in Region 2 (the
    slide before lift-off), lift-off, the legs stretched (or, if they never are, the whip of
    the body: the largest angular acceleration), re-contact, the end; the rest fill the
    largest gaps in time.
    """
    t = _t(run)
    t0, t1 = float(t[0]), float(t[-1])
    shots = max(int(shots), 1)
    if min_gap is None:
        min_gap = 0.4 * (t1 - t0) / (shots + 1)
    spans = region_spans(run)
    summ = _summary(run)
    lift = _valid_time(run, summ.get("lift_off_time"))
    cands: list[tuple[float, str]] = []

    def span_mid(region, before=None):
        sp = [(a, b) for a, b, r in spans if r == region and (before is None or a < before)]
        if not sp:
            return None
        a, b = max(sp, key=lambda ab: ab[1] - ab[0]) if region == 1 else sp[-1]
        return 0.5 * (a + b)

    m1 = span_mid(1)
    if m1 is not None:
        cands.append((m1, "Region 1, stick"))
    if lift is not None:
        cands.append((lift, "lift-off"))
    sing, what = singularity_time(run)
    if lift is not None or _valid_time(run, summ.get("legs_stretched_time")) is not None:
        cands.append((sing, what))
    m2 = span_mid(2, before=lift)
    if m2 is not None:
        cands.append((m2, "Region 2, slide"))
    rc = _valid_time(run, summ.get("recontact_time"))
    if rc is not None:
        cands.append((rc, "re-contact"))
    cands.insert(0, (t1, "end of run"))
    chosen: list[tuple[float, str]] = []
    for tc, label in cands:
        if len(chosen) >= shots:
            break
        if all(abs(tc - c) >= min_gap for c, _ in chosen):
            chosen.append((tc, label))
    # fill the largest gaps
    while len(chosen) < shots:
        times = sorted([t0, *(c for c, _ in chosen)])
        gaps = np.diff(times)
        if gaps.size == 0 or gaps.max() < min_gap:
            break
        k = int(np.argmax(gaps))
        tm = 0.5 * (times[k] + times[k + 1])
        if times[k] == t0 and all(c > t0 + 1e-12 for c, _ in chosen) and \
                all(abs(t0 - c) >= min_gap for c, _ in chosen):
            tm = t0 if gaps[k] < 2 * min_gap else tm
        reg = _region_at(run, tm)
        chosen.append((tm, f"Region {reg}, {_SHORT_REGION.get(reg, '')}".rstrip(", ")))
    chosen.sort()
    return [(float(t[_index_at(run, tc)]) if label not in ("lift-off",) else tc, label)
            for tc, label in chosen]


def _region_at(run, time: float) -> int:
    for a, b, r in region_spans(run):
        if a <= time <= b:
            return r
    return int(run.series["region"].iloc[_index_at(run, time)])


# ----------------------------------------------------------------------------- the figures
def plot_trajectory(run, shots: int = 7, *, path=None) -> Figure:
    """Fig. 5: the body-centre path through the regions, with numbered still shots."""
    s = run.series
    fig, axes = _figure((8.6, 9.2))
    ax = axes[0, 0]
    track_handles = _draw_track(ax, run)
    x, y = _col(run, "body_centre_x", MM), _col(run, "body_centre_y", MM)
    spans = region_spans(run)
    t = _t(run)
    # path coloured by region
    for a, b, reg in spans:
        k = (t >= a - 1e-12) & (t <= b + 1e-12)
        ka = np.flatnonzero(k)
        if ka.size == 0:
            continue
        ka = np.r_[max(ka[0] - 1, 0), ka]  # join to the previous piece
        ax.plot(x[ka], y[ka], color=REGION_COLORS.get(reg, _GREY), lw=2.6, zorder=6,
                solid_capstyle="round")
    # dashed separators from the drive shaft through the centre at each transition
    r_out = float(np.nanmax(np.hypot(x, y))) + 25.0
    for a, _b, _r in spans[1:]:
        k = _index_at(run, a)
        p = np.array([np.interp(a, t, x), np.interp(a, t, y)])
        d = p / max(np.hypot(*p), 1e-9)
        ax.plot([0.55 * r_out * d[0], r_out * d[0]], [0.55 * r_out * d[1], r_out * d[1]],
                color=_GREY, lw=0.9, ls="--", zorder=2)
        del k
    # still shots
    chosen = choose_shots(run, shots)
    pts = [np.column_stack([x, y])]
    for i, (ts, _label) in enumerate(chosen, start=1):
        row = _row(run, ts)
        reg = _region_at(run, ts)
        face = REGION_COLORS.get(reg, _LIGHT)
        m = _Mechanism(ax, run, color="#333333", machine_color=_GREY, alpha=0.9, lw=1.1,
                       zorder=3 + 0.01 * i, joint_size=3.5, roller_radius=6.0)
        m.update(row)
        m.body.set_facecolor((*_rgb(face), 0.22))
        pts.append(_mechanism_points(row))
        c = np.array([row["body_centre_x"], row["body_centre_y"]]) * MM
        d = c / max(np.hypot(*c), 1e-9)
        q = c + d * (m.lam + 22.0)
        ax.annotate(str(i), xy=q, ha="center", va="center", fontsize=10, fontweight="bold",
                    color="white", zorder=9,
                    bbox=dict(boxstyle="circle,pad=0.25", fc="#333333", ec="none"))
        pts.append(q[None, :])
    allp = np.vstack(pts)
    lo, hi = np.nanmin(allp, axis=0) - 25.0, np.nanmax(allp, axis=0) + 25.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    _style(ax)
    ax.set_title("Body trajectory and still shots (cf. paper Fig. 5)", fontsize=12)
    # shot list
    lines = [f"{i}  t = {ts:.3f} s  {label}" for i, (ts, label) in enumerate(chosen, start=1)]
    ax.text(0.015, 0.5, "still shots\n" + "\n".join(lines), transform=ax.transAxes,
            fontsize=8.5, va="center", ha="left", family="monospace", zorder=10,
            bbox=dict(boxstyle="round,pad=0.4", fc="white", ec=_LIGHT, alpha=0.92))
    regions = sorted({r for *_, r in spans})
    handles = [Line2D([], [], color=REGION_COLORS.get(r, _GREY), lw=2.6,
                      label=REGION_NAMES.get(r, f"Region {r}")) for r in regions]
    handles += [Line2D([], [], color=_GREY, lw=0.9, ls="--", label="region boundary"),
                *track_handles]
    ax.legend(handles=handles, loc="lower left", fontsize=8.5, framealpha=0.92)
    del s
    return _finish(fig, path)


def _rgb(color) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return to_rgb(color)


def plot_contact_forces(run, *, path=None) -> Figure:
    """Fig. 6: the contact multipliers f_n and f_t (and the contact torque) over time."""
    t = _t(run)
    fig, axes = _figure((8.6, 5.8), 2, 1, sharex=True, height_ratios=[3, 1.3])
    ax, axt = axes[0, 0], axes[1, 0]
    regions = _shade_regions(ax, run)
    _shade_regions(axt, run)
    fn, ft = _col(run, "f_n"), _col(run, "f_t")
    h = []
    if fn is not None:
        h += ax.plot(t, fn, color=_BLACK, lw=1.8, label="f_n, normal force on the body")
    if ft is not None:
        h += ax.plot(t, ft, color=_VERMILLION, lw=1.8, ls="--",
                     label="f_t, stop force (backward motion)")
    ax.axhline(0.0, color=_GREY, lw=0.8)
    ax.set_ylabel("contact force [N]")
    ax.set_title("Contact multipliers f_n, f_t and the regions (cf. paper Fig. 6)", fontsize=12)
    ev = _event_rug(ax, run)
    _style(ax)
    leg1 = ax.legend(handles=h + ev, loc="upper right", fontsize=8.5, framealpha=0.92)
    ax.add_artist(leg1)
    ax.legend(handles=_region_handles(regions), loc="center right", fontsize=8.5,
              framealpha=0.92)
    tau = _col(run, "contact_torque")
    if tau is not None:
        axt.plot(t, tau, color=_BLUE, lw=1.4, label="τ, contact torque on the body")
        axt.legend(loc="lower right", fontsize=8.5, framealpha=0.92)
    axt.axhline(0.0, color=_GREY, lw=0.8)
    axt.set_ylabel("torque [N·m]")
    axt.set_xlabel("time t [s]")
    _style(axt)
    axt.set_xlim(t[0], t[-1])
    return _finish(fig, path)


def _vline(ax, x, label, color, ls, text_y=0.97, side="right", fontsize=8.5):
    ax.axvline(x, color=color, ls=ls, lw=1.1, zorder=4)
    if label:
        ax.text(x, text_y, f" {label} " if side == "right" else f" {label} ",
                transform=ax.get_xaxis_transform(), rotation=90, va="top",
                ha="left" if side == "right" else "right", fontsize=fontsize, color=color)


def plot_orientation(run, *, path=None) -> Figure:
    """Fig. 7: body angular velocity (top) and orientation φ_c (bottom) over time."""
    t = _t(run)
    fig, axes = _figure((8.6, 6.6), 2, 1, sharex=True)
    axw, axa = axes[0, 0], axes[1, 0]
    regions = _shade_regions(axw, run)
    _shade_regions(axa, run)
    w = _col(run, "body_angular_velocity")
    axw.plot(t, w * DEG, color=_BLACK, lw=1.6, label="body angular velocity dφ_c/dt")
    axw.axhline(0.0, color=_GREY, lw=0.8)
    axw.set_ylabel("angular velocity [deg/s]")
    sec = axw.secondary_yaxis("right", functions=(lambda v: v / DEG, lambda v: v * DEG))
    sec.set_ylabel("[rad/s]")
    axw.set_title("Body angular velocity and orientation (cf. paper Figs. 7 and 11)",
                  fontsize=12)
    ang = _col(run, "body_angle", DEG)
    axa.plot(t, ang, color=_BLUE, lw=1.8, label="body orientation φ_c")
    th = _col(run, "pallet_angle")
    if th is not None:
        axa.plot(t, (th - math.pi) * DEG, color=_GREY, lw=1.1, ls=":",
                 label="parallel to the pallet (θ_w − 180°)")
    axa.axhline(-90.0, color=_VERMILLION, lw=1.0, ls="-.", label="inverted, −90° (target)")
    axa.axhline(0.0, color=_GREY, lw=0.8)
    axa.set_ylabel("orientation φ_c [deg]")
    axa.set_xlabel("time t [s]")
    # key instants
    keys = _key_times(run)
    for ax in (axw, axa):
        first = ax is axw
        if "lift-off" in keys:
            _vline(ax, keys["lift-off"], "lift-off" if first else None, _GREEN, "--")
        if "legs stretched" in keys:
            _vline(ax, keys["legs stretched"], "legs stretched" if first else None,
                   _VERMILLION, "-")
        else:
            lift = keys.get("lift-off")
            lim = _first_limit_after(run, lift) if lift is not None else None
            if lim is not None:
                _vline(ax, lim[0], lim[1] if first else None, _VERMILLION, "-")
        if t[0] <= PAPER_SINGULARITY_TIME <= t[-1]:
            _vline(ax, PAPER_SINGULARITY_TIME, "paper: jump at 0.72 s" if first else None,
                   _GREY, ":", side="right")
    ev = _event_rug(axw, run)
    for ax in (axw, axa):
        _style(ax)
    axw.legend(handles=axw.get_legend_handles_labels()[0] + ev, loc="lower left",
               fontsize=8.5, framealpha=0.92)
    h = axa.get_legend_handles_labels()[0] + _region_handles(regions)
    axa.legend(handles=h, loc="lower left", fontsize=8, framealpha=0.92, ncols=2)
    lo = min(-100.0, float(np.nanmin(ang)) - 10.0)
    hi = max(10.0, float(np.nanmax(ang)) + 10.0)
    axa.set_ylim(lo - 0.45 * (hi - lo), hi)  # room for the legend below the curves
    axa.set_xlim(t[0], t[-1])
    return _finish(fig, path)


def plot_singularity(run, time: float | None = None, *, ghosts: float | None = 0.03,
                     path=None) -> Figure:
    """Fig. 8: pallet, leg and body at the singularity (or ``time``), angles annotated.

    ``ghosts``: also draw the configurations this many seconds before and after, faintly, to
    show the motion (None: off).
    """
    if time is None:
        time, what = singularity_time(run)
    else:
        time, what = float(time), "requested time"
    row = _row(run, time)
    fig, axes = _figure((8.0, 7.4))
    ax = axes[0, 0]
    t = _t(run)
    pts = [_mechanism_points({k: row[k] for k in row if not k.startswith(("pin", "front",
                                                                            "back"))})]
    ghost_handles = []
    if ghosts:
        for dt, col, lab in ((-ghosts, _SKY, f"t − {ghosts * 1e3:.0f} ms"),
                             (ghosts, _ORANGE, f"t + {ghosts * 1e3:.0f} ms")):
            tg = time + dt
            if tg < t[0] - 1e-9 or tg > t[-1] + 1e-9:
                continue
            g = _Mechanism(ax, run, color=col, machine_color=col, alpha=0.55, lw=1.3,
                           zorder=2, machine=False, joint_size=4)
            grow = _row(run, tg)
            g.update(grow)
            ghost_handles.append(Line2D([], [], color=col, lw=1.5, alpha=0.7, label=lab))
    m = _Mechanism(ax, run, color=_BLACK, machine_color="#444444", lw=2.2, zorder=4,
                   joint_size=7, machine=True, roller_radius=7)
    m.update(row, body_face=(*_rgb(REGION_COLORS.get(_region_at(run, time), _LIGHT)), 0.25))
    pts.append(_mechanism_points({k: row[k] for k in row if k.startswith(("pallet",))}))
    # body axis
    c = np.array([row["body_centre_x"], row["body_centre_y"]]) * MM
    ph = float(row["body_angle"])
    ua = np.array([math.cos(ph), math.sin(ph)])
    ax.plot(*np.array([c - 1.15 * m.lam * ua, c + 1.15 * m.lam * ua]).T, color=_GREY, lw=0.8,
            ls="-.", zorder=3)
    # joint angle labels, pushed away from the bird's centroid
    leg = np.array([[row[f"{j}_x"], row[f"{j}_y"]] for j in JOINTS]) * MM
    centroid = np.vstack([leg, c]).mean(axis=0)
    at_limit = _joints_at_limit(run, row)
    for k, j in enumerate(JOINTS):
        p = leg[k]
        nb = [leg[i] for i in (k - 1, k + 1) if 0 <= i < len(JOINTS)]
        if j == "hip":
            nb = [leg[k - 1], c]
        d = p - np.mean(nb, axis=0) if nb else p - centroid
        d2 = p - centroid
        d = d / (np.hypot(*d) or 1) + 0.6 * d2 / (np.hypot(*d2) or 1)
        d = d / (np.hypot(*d) or 1)
        q = p + 48.0 * d
        val = row.get(f"{j}_angle")
        txt = f"{JOINT_LABELS[j]}\n{JOINT_SYMBOLS[j]} = {val * DEG:.0f}°" if val is not None \
            else JOINT_LABELS[j]
        if j in at_limit:
            txt += f"\n(at {at_limit[j]} limit)"
            ax.plot([p[0]], [p[1]], ls="none", marker="o", ms=15, mfc="none",
                    mec=_VERMILLION, mew=2, zorder=6)
        ax.annotate(txt, xy=p, xytext=q, ha="center", va="center", fontsize=9.5,
                    arrowprops=dict(arrowstyle="-", color=_GREY, lw=0.8, shrinkB=6),
                    bbox=dict(boxstyle="round,pad=0.25", fc="white", ec=_LIGHT, alpha=0.9),
                    zorder=7)
        pts.append(q[None, :])
    # body label
    qb = c + (c - centroid) / (np.hypot(*(c - centroid)) or 1) * (m.lam + 30.0)
    ax.annotate(f"body  φ_c = {ph * DEG:.0f}°\nω = {row['body_angular_velocity']:.1f} rad/s",
                xy=c, xytext=qb, ha="center", va="center", fontsize=9.5,
                arrowprops=dict(arrowstyle="-", color=_GREY, lw=0.8, shrinkB=4),
                bbox=dict(boxstyle="round,pad=0.25", fc="white", ec=_LIGHT, alpha=0.9),
                zorder=7)
    pts.append(qb[None, :])
    lam = m.lam
    pts.append(np.array([c - lam, c + lam]))
    allp = np.vstack(pts)
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max() + 35.0
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    _style(ax)
    ax.set_title(f"Configuration at t = {time:.3f} s, {what}\n(cf. paper Fig. 8; pallet at "
                 f"θ_w = {row['pallet_angle'] * DEG:.0f}°)", fontsize=11.5)
    handles = [Line2D([], [], color=_BLACK, lw=2.2, label=f"t = {time:.3f} s"), *ghost_handles]
    ax.legend(handles=handles, loc="lower right", fontsize=9, framealpha=0.92)
    return _finish(fig, path)


def _joints_at_limit(run, row, tol_deg: float = 0.5) -> dict[str, str]:
    out = {}
    for j in JOINTS:
        v = row.get(f"{j}_angle")
        base = _LIMIT_PARAMS[j]
        if v is None:
            continue
        for side in ("min", "max"):
            lim = _param(run, f"{base}_{side}")
            if lim is not None and abs(v - lim) * DEG <= tol_deg:
                out[j] = "lower" if side == "min" else "upper"
    return out


def _log_positive(y: np.ndarray) -> np.ndarray:
    y = np.abs(np.asarray(y, float))
    return np.where(y > 0, y, np.nan)


def plot_residuals(run, *, path=None) -> Figure:
    """Fig. 9: constraint residuals (position, velocity; log axis) and the energy balance."""
    t = _t(run)
    fig, axes = _figure((8.6, 7.0), 3, 1, sharex=True, height_ratios=[1.4, 1, 1])
    axp, axv, axe = axes[:, 0]
    rp = _col(run, "residual_position", MM)
    axp.semilogy(t, _log_positive(rp), color=_BLUE, lw=1.3,
                 label="max |position residual| of all constraints")
    axp.axhline(PAPER_MAX_RESIDUAL * MM, color=_VERMILLION, ls="--", lw=1.3,
                label="paper: max 0.3 mm (front wheel, no drift control)")
    k = int(np.nanargmax(rp)) if np.isfinite(rp).any() else 0
    axp.plot([t[k]], [max(rp[k], 1e-300)], marker="o", color=_BLUE, ms=5)
    axp.annotate(f"max {rp[k]:.2g} mm at {t[k]:.3f} s", xy=(t[k], max(rp[k], 1e-300)),
                 xytext=(8, 8), textcoords="offset points", fontsize=8.5, color=_BLUE)
    axp.set_ylabel("position residual\n[mm or mrad]")
    axp.set_title("Residuals of the kinematic constraints (cf. paper Fig. 9)", fontsize=12)
    axp.legend(loc="center right", fontsize=8.5, framealpha=0.92)
    rv = _col(run, "residual_velocity", MM)
    if rv is not None:
        axv.semilogy(t, _log_positive(rv), color=_GREEN, lw=1.3,
                     label="max |velocity residual|")
        axv.legend(loc="upper right", fontsize=8.5, framealpha=0.92)
    axv.set_ylabel("velocity residual\n[mm/s or mrad/s]")
    ee = _col(run, "energy_error", MM)
    if ee is not None:
        axe.plot(t, ee, color=_PURPLE, lw=1.3,
                 label="energy balance error (E − E₀ − work in + losses)")
        axe.legend(loc="upper left", fontsize=8.5, framealpha=0.92)
    axe.axhline(0.0, color=_GREY, lw=0.8)
    axe.set_ylabel("energy error [mJ]")
    axe.set_xlabel("time t [s]")
    for ax in (axp, axv, axe):
        _style(ax)
        _event_rug(ax, run) if ax is axp else None
    axe.set_xlim(t[0], t[-1])
    return _finish(fig, path)


def _annotate_peak(ax, t, y, unit, color, fmt="{:.3g}", use_abs=True, where="upper"):
    if y is None or not np.isfinite(y).any():
        return
    k = int(np.nanargmax(np.abs(y) if use_abs else y))
    ax.plot([t[k]], [y[k]], marker="o", ms=4.5, color=color, zorder=6)
    right = t[k] < t[0] + 0.7 * (t[-1] - t[0])
    ax.annotate(f"peak {fmt.format(y[k])} {unit}\nat {t[k]:.3f} s", xy=(t[k], y[k]),
                xytext=(10 if right else -10, -4 if y[k] >= 0 else 4),
                textcoords="offset points", ha="left" if right else "right",
                va="top" if y[k] >= 0 else "bottom", fontsize=8, color=color,
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.8),
                zorder=7)


def plot_joint_loads(run, *, path=None) -> Figure:
    """Joint force (magnitude, tension along the limb) and torque at toe, ankle, knee, hip."""
    t = _t(run)
    fig, axes = _figure((10.5, 9.0), 4, 2, sharex=True)
    for i, j in enumerate(JOINTS):
        axf, axq = axes[i, 0], axes[i, 1]
        for ax in (axf, axq):
            _shade_regions(ax, run, alpha=0.09)
        f, ten = _col(run, f"{j}_force"), _col(run, f"{j}_tension")
        if f is not None:
            axf.plot(t, f, color=_BLACK, lw=1.3, label="|F|, magnitude")
        if ten is not None:
            axf.plot(t, ten, color=_VERMILLION, lw=1.1, ls="--",
                     label="tension along the limb (> 0 pulls apart)")
        _annotate_peak(axf, t, f, "N", _BLACK, fmt="{:.0f}" if f is not None and
                       np.nanmax(f) >= 10 else "{:.2g}")
        axf.axhline(0.0, color=_GREY, lw=0.7)
        axf.set_ylabel(f"{JOINT_LABELS[j]}\nforce [N]")
        tq = _col(run, f"{j}_torque")
        if tq is not None:
            axq.plot(t, tq, color=_BLUE, lw=1.3, label="torque on the distal limb")
        _annotate_peak(axq, t, tq, "N·m", _BLUE, fmt="{:.2f}")
        axq.axhline(0.0, color=_GREY, lw=0.7)
        axq.set_ylabel(f"{JOINT_LABELS[j]}\ntorque [N·m]")
        for ax in (axf, axq):
            _style(ax)
            _event_rug(ax, run) if i == 0 else None
    axes[0, 0].set_title("Joint force", fontsize=11)
    axes[0, 1].set_title("Joint torque (spring, damper, end stop)", fontsize=11)
    axes[0, 0].legend(loc="upper left", fontsize=8, framealpha=0.92)
    axes[0, 1].legend(loc="upper left", fontsize=8, framealpha=0.92)
    handles = _region_handles(sorted({r for *_, r in region_spans(run)}))
    ev = [Line2D([], [], ls="none", marker=m, color=c, label=lab)
          for m, c, lab in _EVENT_STYLE.values()]
    fig.legend(handles=handles + ev, loc="outside lower center", ncols=3, fontsize=8.5)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes[-1, 0].set_xlim(t[0], t[-1])
    fig.suptitle("Loads in the bird's joints (Eq. 30)", fontsize=12)
    return _finish(fig, path)


def plot_machine(run, *, path=None) -> Figure:
    """Chain force, drive power, pallet stroke h and pallet angle θ_w over time."""
    t = _t(run)
    fig, axes = _figure((8.6, 8.4), 4, 1, sharex=True)
    axc, axp, axh, axa = axes[:, 0]
    specs = [(axc, "chain_force", 1.0, "chain force [N]", _BLACK,
              "force of the chain on the link pin, along the chain", "N", "{:.0f}"),
             (axp, "drive_power", 1.0, "drive power [W]", _VERMILLION,
              "power delivered by the drive (< 0: the load drives the chain)", "W", "{:.0f}"),
             (axh, "pallet_stroke", MM, "pallet stroke h [mm]", _BLUE,
              "pallet stroke h (spring compression < 0)", "mm", "{:.1f}"),
             (axa, "pallet_angle", DEG, "pallet angle θ_w [deg]", _GREEN,
              "pallet angle θ_w (180° upright, 0° upside down)", "deg", "{:.0f}")]
    joins = _curve_join_labels(run)
    for ax, name, scale, ylabel, color, label, unit, fmt in specs:
        _shade_regions(ax, run, alpha=0.08)
        y = _col(run, name, scale)
        if y is not None:
            ax.plot(t, y, color=color, lw=1.5, label=label)
            if name != "pallet_angle":
                _annotate_peak(ax, t, y, unit, color, fmt=fmt)
        ax.axhline(0.0, color=_GREY, lw=0.7)
        for tj, lab in joins:
            ax.axvline(tj, color=_GREY, lw=0.9, ls=":", zorder=1)
        ax.set_ylabel(ylabel)
        _style(ax)
        if y is not None:
            ax.legend(loc="lower left" if name != "pallet_angle" else "upper right",
                      fontsize=8, framealpha=0.92)
    # name the joins once, on the angle panel
    for tj, lab in joins:
        axa.text(tj, 0.03, f" {lab}", transform=axa.get_xaxis_transform(), rotation=90,
                 fontsize=7.5, color=_GREY, va="bottom", ha="right")
    axa.set_yticks([0, 45, 90, 135, 180])
    axa.set_xlabel("time t [s]")
    axa.set_xlim(t[0], t[-1])
    axc.set_title("The machine: drive load and pallet suspension", fontsize=12)
    return _finish(fig, path)


# ----------------------------------------------------------------------------- batch, GIF
def write_all(run, out_dir, *, svg: bool = False, dpi: int = 150) -> list[Path]:
    """Write every figure of :data:`FIGURES` into ``out_dir``; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    funcs = globals()
    for name, func in FIGURES.items():
        fig = funcs[func](run)
        written.append(save_figure(fig, out / name, dpi=dpi, svg=svg))
        if svg:
            written.append((out / name).with_suffix(".svg"))
        fig.clear()
    return written


def animate(run, path, fps: int = 30, *, slowdown: float = 4.0, dpi: int = 100,
            trail: bool = True) -> Path:
    """A GIF of the whole mechanism over the run (``slowdown`` × slower than real time).

    Needs pillow (matplotlib's ``PillowWriter``); raises ``RuntimeError`` naming it if
    missing.  Written atomically.
    """
    try:
        import PIL  # noqa: F401
    except ImportError as exc:
        raise RuntimeError("animate() writes GIFs with pillow; install it with "
                           "`pip install pillow`") from exc
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"{path}: animate() writes a .gif")
    t = _t(run)
    n = max(int(round((t[-1] - t[0]) * slowdown * fps)) + 1, 2)
    frames = np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], n)).clip(0, t.size - 1))
    fig, axes = _figure((6.4, 6.8))
    ax = axes[0, 0]
    _draw_track(ax, run)
    x, y = _col(run, "body_centre_x", MM), _col(run, "body_centre_y", MM)
    pts = [np.column_stack([x, y])]
    for k in range(0, t.size, max(t.size // 60, 1)):
        pts.append(_mechanism_points(run.series.iloc[k].to_dict()))
    allp = np.vstack(pts)
    lo, hi = np.nanmin(allp, axis=0) - 30.0, np.nanmax(allp, axis=0) + 30.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    _style(ax)
    (path_line,) = ax.plot([], [], color=_GREY, lw=1.2, zorder=2)
    mech = _Mechanism(ax, run, lw=1.6, zorder=4)
    title = ax.set_title("", fontsize=11)
    handles = [Patch(color=REGION_COLORS[r], alpha=0.5, label=REGION_NAMES[r])
               for r in sorted(REGION_COLORS)]
    ax.legend(handles=handles, loc="lower left", fontsize=7.5, framealpha=0.9)
    series = run.series
    regions = series["region"].to_numpy().astype(int) if "region" in series else None

    def update(k):
        row = series.iloc[int(k)].to_dict()
        reg = int(regions[k]) if regions is not None else 0
        mech.update(row, body_face=(*_rgb(REGION_COLORS.get(reg, _LIGHT)), 0.35))
        if trail:
            path_line.set_data(x[: k + 1], y[: k + 1])
        title.set_text(f"t = {t[k]:.3f} s   {REGION_NAMES.get(reg, '')}")
        return [*mech.artists(), path_line, title]

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp.gif")
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _unused(*_a: Any) -> Sequence:  # pragma: no cover - keeps typing imports honest
    return ()
