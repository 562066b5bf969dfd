"""Figures of one inversion run, mirroring the paper's Section 4 (Figs. 5-9), plus loads.

Every function takes an :class:`~inversim.models.inverter.Inversion` (``run_inversion()``),
builds a :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot state: safe headless,
in tests and in threads) and returns it; pass ``path=`` to save it as well (atomically, see
:func:`save_figure`).

============================  ========================================================
function                      mirrors
============================  ========================================================
:func:`plot_trajectory`       Fig. 5, body trajectory with numbered still shots
:func:`plot_contact_forces`   Fig. 6, the contact multipliers f_n, f_t and the regions
:func:`plot_orientation`      Fig. 7, body angular velocity (and orientation, Fig. 11)
:func:`plot_singularity`      Fig. 8, the configuration at the singularity
:func:`plot_residuals`        Fig. 9, residuals of the kinematic constraints
:func:`plot_joint_loads`      joint forces and torques (Eq. 30; not plotted in the paper)
:func:`plot_machine`          chain force, drive power, pallet stroke and angle
:func:`write_all`             all of the above into a directory (``inversim run``)
:func:`animate`               a GIF of the mechanism over time (optional, needs pillow)
============================  ========================================================

Display units: lengths in mm, angles in degrees, forces in N, torques in N m, power in W,
time in s.  Colours are the Okabe-Ito colour-blind-safe palette; the contact regions are
Region 1 stick (blue), 2 slide (orange), 3 free (green), 4 re-contact/rocking (purple).
The figures use fixed margins rather than constrained layout: ``write_all`` is part of
``inversim run`` and must stay fast.

Example
-------
>>> from inversim.models.inverter import run_inversion
>>> run = run_inversion()                                     # doctest: +SKIP
>>> paths = write_all(run, "out/figures")                     # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Ellipse, Patch

from inversim.interfaces.plots._files import save_figure
from inversim.io import atomic_path

__all__ = [
    "save_figure",
    "choose_shots",
    "region_spans",
    "singularity_time",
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
    "region_names",
    "REGION_COLORS",
]

MM = 1e3
DEG = 180.0 / math.pi
JOINTS = ("toe", "ankle", "knee", "hip")
JOINT_LABELS = {"toe": "toe J1", "ankle": "ankle J2", "knee": "knee J3", "hip": "hip J4"}
JOINT_SYMBOLS = {"toe": "φ1", "ankle": "φ2", "knee": "φ3", "hip": "φ4"}
_LIMIT_PARAMS = {"toe": "toe_angle", "ankle": "ankle_angle", "knee": "knee_angle",
                 "hip": "hip_joint_angle"}

# Okabe-Ito
_BLACK, _ORANGE, _SKY, _GREEN = "#000000", "#E69F00", "#56B4E9", "#009E73"
_BLUE, _VERMILLION, _PURPLE = "#0072B2", "#D55E00", "#CC79A7"
_GREY, _LIGHT, _DARK = "#6e6e6e", "#c8c8c8", "#333333"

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

_LEGEND = dict(fontsize=8.5, framealpha=0.92)


# --------------------------------------------------------------------------- infrastructure
def _figure(width, height, nrows=1, ncols=1, *, left=0.95, right=0.3, top=0.5, bottom=0.55,
            hspace=0.12, wspace=0.3, height_ratios=None, width_ratios=None, **kw):
    """A figure with fixed margins (inches); constrained layout is ~2x slower to draw."""
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    gs = dict(left=left / width, right=1 - right / width, top=1 - top / height,
              bottom=bottom / height, hspace=hspace, wspace=wspace)
    if height_ratios is not None:
        gs["height_ratios"] = height_ratios
    if width_ratios is not None:
        gs["width_ratios"] = width_ratios
    axes = fig.subplots(nrows, ncols, squeeze=False, gridspec_kw=gs, **kw)
    return fig, axes


def _finish(fig: Figure, path) -> Figure:
    if path is not None:
        save_figure(fig, path)
    return fig


def _title(ax, text, **kw):
    """``ax.set_title`` at a fixed height (skips matplotlib's costly automatic placement)."""
    kw.setdefault("y", 1.0)
    return ax.set_title(text, **kw)


def _style(ax) -> None:
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.spines["top"].set_visible(False)
    ax.spines["right"].set_visible(False)


def _param(run, name: str, default=None):
    try:
        v = float(run.params[name])
    except (KeyError, AttributeError, TypeError, IndexError, ValueError):
        return default
    return default if math.isnan(v) else v


def _summary(run) -> dict:
    return getattr(run, "summary", None) or {}


def _coulomb(run) -> bool:
    """Whether the run used the Coulomb contact option (its regions are stick and slip)."""
    try:
        return run.params["contact_model"] == "coulomb"
    except (KeyError, AttributeError, TypeError, IndexError):
        return False


def region_names(run) -> dict[int, str]:
    """Legend names of the regions: the paper's, or for the Coulomb option its stick (the
    friction force inside the cone) and slide (on it)."""
    if not _coulomb(run):
        return REGION_NAMES
    return {**REGION_NAMES, 1: "Region 1: stick (|f_t| ≤ μ f_n)",
            2: "Region 2: slide (|f_t| = μ f_n)"}


def _events(run) -> list:
    return list(getattr(getattr(run, "result", None), "events", None) or [])


def _t(run) -> np.ndarray:
    return run.series["t"].to_numpy(float)


def _col(run, name: str, scale: float = 1.0) -> np.ndarray | None:
    s = run.series
    if name not in s.columns:
        return None
    return s[name].to_numpy(float) * scale


def _index_at(run, time: float) -> int:
    t = _t(run)
    return int(np.argmin(np.abs(t - time)))


def _row(run, time: float) -> dict:
    return run.series.iloc[_index_at(run, time)].to_dict()


def _valid_time(run, x) -> float | None:
    """``x`` as a float if it is a finite time inside the run, else None."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    t = _t(run)
    if not math.isfinite(x) or x < t[0] - 1e-9 or x > t[-1] + 1e-9:
        return None
    return x


def _rgba(color, alpha: float) -> tuple[float, float, float, float]:
    return (*to_rgb(color), alpha)


def _unit(d: np.ndarray) -> np.ndarray:
    n = float(np.hypot(*d))
    return d / n if n > 1e-12 else np.array([0.0, 1.0])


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


def _region_at(run, time: float) -> int:
    for a, b, r in region_spans(run):
        if a <= time <= b:
            return r
    return int(run.series["region"].iloc[_index_at(run, time)])


def _shade_regions(ax, run, alpha=0.13) -> list[int]:
    seen = set()
    for a, b, reg in region_spans(run):
        ax.axvspan(a, b, color=REGION_COLORS.get(reg, _LIGHT), alpha=alpha, lw=0, zorder=0)
        seen.add(reg)
    return sorted(seen)


def _region_handles(run, regions: Iterable[int], alpha=0.35) -> list[Patch]:
    names = region_names(run)
    return [Patch(facecolor=REGION_COLORS.get(r, _LIGHT), alpha=alpha,
                  label=names.get(r, f"Region {r}")) for r in regions]


def _curve_join_labels(run) -> list[tuple[float, str]]:
    """(time, 'front roller enters the turn') for each track/chain join event."""
    out, count = [], {}
    for e in _events(run):
        if e.kind != "curve_join":
            continue
        n = count.get(e.element, 0)
        count[e.element] = n + 1
        what = ("enters" if n == 0 else "leaves") if n < 2 else f"join {n + 1} of"
        out.append((e.time, f"{str(e.element).replace('_', ' ')} {what} the turn"))
    return out


_EVENT_STYLE = {
    # kind -> (marker, colour, legend label)
    "transition": ("v", _BLACK, "contact or stop released/closed"),
    "friction": ("^", _BLACK, "Coulomb lock slips/sticks"),
    "limit": ("X", _VERMILLION, "joint end stop reached"),
    "join": ("|", _GREY, "roller passes a straight/arc join"),
}


def _classify(e) -> str | None:
    if e.kind == "curve_join":
        return "join"
    if "_limit." in str(e.element):
        return "limit" if e.kind in ("closed", "engaged") else None  # rigid / compliant
    if e.element in ("stop", "contact") and e.kind in ("released", "closed"):
        return "transition"
    if e.element == "stop" and e.kind in ("slip", "stick"):
        return "friction"
    return None


def _event_rug(ax, run) -> list[Line2D]:
    """Event markers along the top edge of ``ax``; returns their legend handles."""
    groups: dict[str, set[float]] = {}
    for e in _events(run):
        c = _classify(e)
        if c is not None:
            groups.setdefault(c, set()).add(round(float(e.time), 9))
    handles = []
    tr = ax.get_xaxis_transform()
    for kind in _EVENT_STYLE:
        if kind not in groups:
            continue
        marker, color, label = _EVENT_STYLE[kind]
        times = sorted(groups[kind])
        ms = 9 if marker == "|" else 6
        ax.plot(times, np.ones(len(times)), transform=tr, ls="none", marker=marker,
                color=color, ms=ms, mew=1.4, clip_on=False, zorder=5)
        handles.append(Line2D([], [], ls="none", marker=marker, color=color, ms=ms, mew=1.4,
                              label=label))
    return handles


def _bottom_legend(fig, handles, ncols=3, *, xlabel_space=0.55, adjust=True) -> None:
    """One legend under the axes; the bottom margin grows to fit it (fixed-margin layout)."""
    if not handles:
        return
    rows = math.ceil(len(handles) / ncols)
    height = fig.get_figheight()
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.06 / height),
               ncols=ncols, fontsize=8.5, frameon=False, columnspacing=1.6,
               handlelength=2.2, borderaxespad=0.0)
    if adjust:
        bottom = (xlabel_space + 0.12 + rows * 0.185) / height
        specs = [(ax, ax.get_subplotspec()) for ax in fig.axes]
        for gs in {ss.get_gridspec() for _, ss in specs if ss is not None}:
            gs.update(bottom=bottom)  # (repositions pyplot figures only: do it here)
        for ax, ss in specs:
            if ss is not None:
                ax.set_position(ss.get_position(fig))


def _first_limit_after(run, after: float) -> tuple[float, str] | None:
    for e in _events(run):
        if e.kind in ("closed", "engaged") and "_limit." in str(e.element) and \
                e.time >= after:
            joint, side = str(e.element).split("_limit.")
            return float(e.time), f"{joint} reaches its {side} limit"
    return None


def singularity_time(run) -> tuple[float, str]:
    """The instant of Fig. 8 and a description of it.

    ``summary["legs_stretched_time"]`` when the legs got stretched out, else the time of the
    largest ``|body_angular_acceleration|`` (the whip of the body about the hip).
    """
    t = _valid_time(run, _summary(run).get("legs_stretched_time"))
    if t is not None:
        joint = _summary(run).get("legs_stretched_joint")
        return t, "legs stretched" + (f" ({joint} nearest straight)" if joint else "")
    acc = _col(run, "body_angular_acceleration")
    tt = _t(run)
    if acc is None or not np.isfinite(acc).any():
        return float(tt[-1]), "end of run"
    k = int(np.nanargmax(np.abs(acc)))
    return float(tt[k]), "largest body angular acceleration"


# ---------------------------------------------------------------------------- the mechanism
class _Mechanism:
    """Artists for the machine and the bird at one instant (``update`` moves them)."""

    def __init__(self, ax, run, *, color=_BLACK, machine_color=_GREY, alpha=1.0, lw=1.5,
                 zorder=3.0, joint_size=4.5, roller_radius=7.0, machine=True, pallet=True):
        self.lam = _param(run, "body_half_length", 0.097) * MM
        self.eta = _param(run, "body_half_height", 0.057) * MM
        self.width = _param(run, "pallet_width", 0.15) * MM
        self.machine, self.has_pallet = machine, pallet
        edge = _rgba(color, alpha)
        medge = _rgba(machine_color, alpha)
        kw = dict(zorder=zorder, solid_capstyle="round")
        if machine:
            (self.trolley,) = ax.plot([], [], color=medge, lw=lw * 2.2, **kw)
            (self.link,) = ax.plot([], [], color=medge, lw=lw, **kw)
            (self.pin,) = ax.plot([], [], ls="none", marker="o", ms=joint_size * 0.9,
                                  mfc="white", mec=medge, zorder=zorder + 0.1)
            (self.spring,) = ax.plot([], [], color=medge, lw=lw * 0.6, **kw)
            self.rollers = [Circle((0, 0), roller_radius, fc="white", ec=medge, lw=lw * 0.8,
                                   zorder=zorder + 0.1) for _ in range(2)]
            for c in self.rollers:
                ax.add_patch(c)
        if pallet:
            (self.pallet,) = ax.plot([], [], color=medge, lw=lw * 3.0, **kw)
        self.body = Ellipse((0, 0), 2 * self.lam, 2 * self.eta, angle=0.0, fc="none", ec=edge,
                            lw=lw, zorder=zorder)
        ax.add_patch(self.body)
        (self.hipline,) = ax.plot([], [], color=edge, lw=lw * 0.7, ls=(0, (2, 1.5)), **kw)
        (self.leg,) = ax.plot([], [], color=edge, lw=lw * 1.3, **kw)
        (self.joints,) = ax.plot([], [], ls="none", marker="o", ms=joint_size, mfc="white",
                                 mec=edge, mew=lw * 0.7, zorder=zorder + 0.2)
        (self.centre,) = ax.plot([], [], ls="none", marker="+", ms=joint_size * 1.4,
                                 color=edge, zorder=zorder + 0.2)
        # the contact point when the body touches the pallet's line beyond its edge
        (self.beyond,) = ax.plot([], [], color=_rgba(_VERMILLION, alpha), lw=lw * 0.8,
                                 ls=":", zorder=zorder + 0.2)
        (self.touch,) = ax.plot([], [], ls="none", marker="x", ms=joint_size * 1.6,
                                mew=lw * 1.1, color=_rgba(_VERMILLION, alpha),
                                zorder=zorder + 0.3)
        self.touch_beyond = False

    @staticmethod
    def point(row, name) -> np.ndarray:
        return np.array([row[f"{name}_x"], row[f"{name}_y"]]) * MM

    def pallet_ends(self, row) -> np.ndarray:
        th = float(row["pallet_angle"])
        u = np.array([math.cos(th), math.sin(th)])
        pc = self.point(row, "pallet_centre")
        return np.array([pc - 0.5 * self.width * u, pc + 0.5 * self.width * u])

    def update(self, row, body_face=None):
        p = self.point
        if self.has_pallet:
            ends = self.pallet_ends(row)
            self.pallet.set_data(ends[:, 0], ends[:, 1])
        if self.machine:
            fr, br = p(row, "front_roller"), p(row, "back_roller")
            self.trolley.set_data([fr[0], br[0]], [fr[1], br[1]])
            for c, xy in zip(self.rollers, (fr, br), strict=True):
                c.center = (float(xy[0]), float(xy[1]))
            pin, a1 = p(row, "pin"), p(row, "link_pin")
            self.link.set_data([pin[0], a1[0]], [pin[1], a1[1]])
            self.pin.set_data([pin[0]], [pin[1]])
            zz = _zigzag(p(row, "trolley_axis"), p(row, "pallet_centre"))
            self.spring.set_data(zz[:, 0], zz[:, 1])
        leg = np.array([p(row, j) for j in JOINTS])
        self.leg.set_data(leg[:, 0], leg[:, 1])
        self.joints.set_data(leg[:, 0], leg[:, 1])
        c = p(row, "body_centre")
        self.body.set_center((float(c[0]), float(c[1])))
        self.body.set_angle(float(row["body_angle"]) * DEG)
        if body_face is not None:
            self.body.set_facecolor(body_face)
        self.hipline.set_data([leg[-1, 0], c[0]], [leg[-1, 1], c[1]])
        self.centre.set_data([c[0]], [c[1]])
        self.touch_beyond = False
        off = self.contact_offset(row)
        if off is not None and abs(off) > 0.5 * self.width:
            th = float(row["pallet_angle"])
            u = np.array([math.cos(th), math.sin(th)])
            pc = p(row, "pallet_centre")
            edge = pc + math.copysign(0.5 * self.width, off) * u
            cp = pc + off * u
            self.beyond.set_data([edge[0], cp[0]], [edge[1], cp[1]])
            self.touch.set_data([cp[0]], [cp[1]])
            self.touch_beyond = True
        else:
            self.beyond.set_data([], [])
            self.touch.set_data([], [])
        return self

    def contact_offset(self, row) -> float | None:
        """Where the body touches the pallet line, mm along it from the pallet centre (None:
        no contact force)."""
        fn = row.get("f_n")
        if fn is None or not fn > 0:
            return None
        th, ph = float(row["pallet_angle"]), float(row["body_angle"])
        n = np.array([math.sin(th), -math.cos(th)])
        u_w = np.array([math.cos(th), math.sin(th)])
        u, v = np.array([math.cos(ph), math.sin(ph)]), np.array([-math.sin(ph), math.cos(ph)])
        un, vn = float(u @ n), float(v @ n)
        h = math.sqrt((self.lam * un) ** 2 + (self.eta * vn) ** 2)
        if h < 1e-12:
            return None
        cp = self.point(row, "body_centre") - (self.lam ** 2 * un * u + self.eta ** 2 * vn * v) / h
        return float((cp - self.point(row, "pallet_centre")) @ u_w)

    def artists(self) -> list:
        out = [self.body, self.hipline, self.leg, self.joints, self.centre, self.beyond,
               self.touch]
        if self.has_pallet:
            out.append(self.pallet)
        if self.machine:
            out += [self.trolley, self.link, self.pin, self.spring, *self.rollers]
        return out


def _zigzag(a: np.ndarray, b: np.ndarray, n: int = 6, amp: float = 5.0) -> np.ndarray:
    """A spring from ``a`` to ``b`` (straight ends, ``n`` zigzags, ``amp`` mm)."""
    d = b - a
    if float(np.hypot(*d)) < 1e-9:
        return np.array([a, b])
    nrm = _unit(np.array([-d[1], d[0]]))
    s = np.linspace(0.2, 0.8, 2 * n + 1)
    pts = [a, a + 0.2 * d]
    pts += [a + si * d + (amp if i % 2 == 0 else -amp) * nrm for i, si in enumerate(s[1:-1])]
    pts += [a + 0.8 * d, b]
    return np.array(pts)


def _draw_track(ax, run, n=500) -> list:
    handles = []
    model = getattr(run, "model", None)
    for name, style, label in (("track", dict(color=_LIGHT, lw=2.5), "track of the rollers"),
                               ("chain", dict(color=_LIGHT, lw=1.0, ls="--"),
                                "path of the chain pin")):
        curve = getattr(model, name, None)
        if curve is None:
            continue
        try:
            pts = np.asarray(curve.sample(n), float) * MM
        except Exception:  # noqa: BLE001 - a drawing aid, never fatal
            continue
        (h,) = ax.plot(pts[:, 0], pts[:, 1], zorder=1, label=label, **style)
        handles.append(h)
    ax.plot([0], [0], marker="+", color=_GREY, ms=9, zorder=1)
    return handles


def _mechanism_points(row, names=None) -> np.ndarray:
    names = names or ["body_centre", *JOINTS, "pallet_centre", "front_roller",
                      "back_roller", "pin"]
    return np.array([[row[f"{n}_x"], row[f"{n}_y"]] for n in names if f"{n}_x" in row]) * MM


def _ellipse_points(row, lam, eta, n=24) -> np.ndarray:
    c = _Mechanism.point(row, "body_centre")
    ph = float(row["body_angle"])
    s = np.linspace(0, 2 * np.pi, n, endpoint=False)
    u, v = np.array([math.cos(ph), math.sin(ph)]), np.array([-math.sin(ph), math.cos(ph)])
    return c + np.outer(lam * np.cos(s), u) + np.outer(eta * np.sin(s), v)


# ------------------------------------------------------------------------------ still shots
def choose_shots(run, shots: int = 7, min_gap: float | None = None) -> list[tuple[float, str]]:
    """``shots`` instants for Fig. 5, each with a description, in time order.

    Picked like the paper's: one in Region 1, the slide (Region 2) before lift-off, lift-off,
    the legs stretched (or, if they never are, the largest body angular acceleration), the
    re-contact, the end; the rest fill the largest gaps in time.
    """
    t = _t(run)
    t0, t1 = float(t[0]), float(t[-1])
    shots = max(int(shots), 1)
    if min_gap is None:
        min_gap = 0.4 * (t1 - t0) / (shots + 1)
    spans = region_spans(run)
    summ = _summary(run)
    lift = _valid_time(run, summ.get("lift_off_time"))

    def span_mid(region, before=None):
        sp = [(a, b) for a, b, r in spans if r == region and (before is None or a < before)]
        if not sp:
            return None
        a, b = max(sp, key=lambda ab: ab[1] - ab[0]) if region == 1 else sp[-1]
        return 0.5 * (a + b)

    cands: list[tuple[float, str]] = [(t1, "end of run")]
    m1 = span_mid(1)
    if m1 is not None:
        cands.append((m1, "Region 1, stick"))
    if lift is not None:
        cands.append((lift, "lift-off"))
    if lift is not None or _valid_time(run, summ.get("legs_stretched_time")) is not None:
        ts, what = singularity_time(run)
        cands.append((ts, what.split(" (")[0]))
    m2 = span_mid(2, before=lift)
    if m2 is not None:
        cands.append((m2, "Region 2, slide"))
    sp4 = [(a, b) for a, b, r in spans if r == 4]
    rc = _valid_time(run, summ.get("recontact_time"))
    if sp4:  # the body back on the pallet: the middle of the first such span
        cands.append((0.5 * sum(sp4[0]), "Region 4, re-contact"))
    elif rc is not None:
        cands.append((rc, "re-contact"))
    chosen: list[tuple[float, str]] = []
    for tc, label in cands:
        if len(chosen) < shots and all(abs(tc - c) >= min_gap for c, _ in chosen):
            chosen.append((tc, label))
    while len(chosen) < shots:  # fill the largest gaps
        times = sorted({t0, *(c for c, _ in chosen)})
        gaps = np.diff(times)
        if gaps.size == 0 or gaps.max() < 2 * min_gap:
            break
        k = int(np.argmax(gaps))
        tm = 0.5 * (times[k] + times[k + 1])
        reg = _region_at(run, tm)
        chosen.append((tm, f"Region {reg}, {_SHORT_REGION.get(reg, '?')}"))
    chosen.sort()
    # snap to the output samples: a still shot draws the sample
    return [(float(t[_index_at(run, tc)]), label) for tc, label in chosen]


# ----------------------------------------------------------------------------- the figures
def plot_trajectory(run, shots: int = 7, *, path=None) -> Figure:
    """Fig. 5: the body-centre path through the regions with numbered still shots."""
    t = _t(run)
    x, y = _col(run, "body_centre_x", MM), _col(run, "body_centre_y", MM)
    spans = region_spans(run)
    chosen = choose_shots(run, shots)
    rows = [_row(run, ts) for ts, _ in chosen]
    lam = _param(run, "body_half_length", 0.097) * MM
    eta = _param(run, "body_half_height", 0.057) * MM
    # everything drawn, to place the shot numbers clear of it and to size the figure
    drawn = [np.column_stack([x, y])[::4]]
    for row in rows:
        drawn.append(_ellipse_points(row, lam, eta, 24))
        for chain in (list(JOINTS), ["pin", "link_pin"], ["front_roller", "back_roller"],
                      ["trolley_axis", "pallet_centre"]):
            drawn.append(_sample_segments(_mechanism_points(row, chain), step=12.0))
        th = float(row["pallet_angle"])
        half = 0.5 * _param(run, "pallet_width", 0.15) * MM * np.array([math.cos(th),
                                                                          math.sin(th)])
        pc = _Mechanism.point(row, "pallet_centre")
        drawn.append(_sample_segments(np.array([pc - half, pc + half]), step=12.0))
    marks = []
    for (_a0, _b0, r0), (a, _b, r1) in zip(spans[:-1], spans[1:], strict=True):
        p = np.array([np.interp(a, t, x), np.interp(a, t, y)])
        d = _unit(p)
        marks.append((np.array([p - 40.0 * d, p + 40.0 * d]), p + 47.0 * d, f"{r0}|{r1}"))
        drawn.append(_sample_segments(np.array([p - 40.0 * d, p + 56.0 * d]), step=6.0))
    obstacles = np.vstack(drawn)
    label_pts = []
    for row in rows:
        q = _place_by_ellipse(row, lam, eta, obstacles)
        label_pts.append(q)
        obstacles = np.vstack([obstacles, q[None, :]])
    allp = np.vstack([obstacles, *(_mechanism_points(r) for r in rows)])
    lo, hi = np.nanmin(allp, axis=0) - 22.0, np.nanmax(allp, axis=0) + 22.0
    w_mm, h_mm = hi - lo
    ax_h = 8.2
    ax_w = float(np.clip(ax_h * w_mm / h_mm, 4.5, 9.0))
    side = 3.9
    width, height = 0.85 + ax_w + 0.25 + side, ax_h + 0.95
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    ax = fig.add_axes([0.85 / width, 0.55 / height, ax_w / width, ax_h / height])
    track_handles = _draw_track(ax, run)
    # path coloured by region
    for a, b, reg in spans:
        ka = np.flatnonzero((t >= a - 1e-12) & (t <= b + 1e-12))
        if ka.size == 0:
            continue
        ka = np.r_[max(ka[0] - 1, 0), ka]  # join to the previous piece
        ax.plot(x[ka], y[ka], color=REGION_COLORS.get(reg, _GREY), lw=2.8, zorder=6,
                solid_capstyle="round")
    # dashed marks across the path at each region change
    for ends, qm, text in marks:
        ax.plot(ends[:, 0], ends[:, 1], color=_DARK, lw=1.0, ls="--", zorder=7)
        ax.text(qm[0], qm[1], text, fontsize=8, color=_DARK, ha="center", va="center",
                zorder=7, bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none",
                                    alpha=0.8))
    # still shots
    beyond = False
    for i, ((ts, _label), row, q) in enumerate(zip(chosen, rows, label_pts, strict=True), 1):
        face = REGION_COLORS.get(_region_at(run, ts), _LIGHT)
        m = _Mechanism(ax, run, color=_DARK, machine_color=_GREY, lw=1.1,
                       zorder=3 + 0.01 * i, joint_size=3.5, roller_radius=6.0)
        m.update(row, body_face=_rgba(face, 0.25))
        beyond |= m.touch_beyond
        ax.text(q[0], q[1], str(i), ha="center", va="center", fontsize=10, fontweight="bold",
                color="white", zorder=9,
                bbox=dict(boxstyle="circle,pad=0.25", fc=_DARK, ec="none"))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    _style(ax)
    _title(ax, "Body trajectory and still shots (cf. paper Fig. 5)", fontsize=12.5)
    # side panel: legend and the list of shots
    regions = sorted({r for *_, r in spans})
    handles = [Line2D([], [], color=REGION_COLORS.get(r, _GREY), lw=2.8,
                      label=region_names(run).get(r, f"Region {r}")) for r in regions]
    handles += [Line2D([], [], color=_DARK, lw=1.0, ls="--", label="region change (from|to)"),
                Patch(fc=_rgba(_GREY, 0.1), ec=_DARK, label="body, filled by its region"),
                *track_handles,
                Line2D([], [], ls="none", marker="+", color=_GREY, ms=9, label="drive shaft")]
    if beyond:
        handles.append(Line2D([], [], color=_VERMILLION, ls=":", marker="x", ms=6,
                              label="body touches the pallet's line\nbeyond the pallet edge"))
    x_side = (0.85 + ax_w + 0.3) / width
    fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(x_side, 1 - 0.55 / height),
               fontsize=8.5, frameon=False, title="body centre path", title_fontsize=9,
               alignment="left")
    lines = [f"{i}  {ts:5.3f} s  {label}" for i, (ts, label) in enumerate(chosen, start=1)]
    y_text = 1 - (0.55 + 0.45 + 0.205 * len(handles) + 0.35) / height
    fig.text(x_side + 0.008, y_text, "still shots\n" + "\n".join(lines), fontsize=8.5,
             va="top", ha="left", family="monospace", linespacing=1.5)
    return _finish(fig, path)


def plot_contact_forces(run, *, path=None) -> Figure:
    """Fig. 6: the contact multipliers f_n and f_t (and the contact torque) over time."""
    t = _t(run)
    fig, axes = _figure(8.8, 6.6, 2, 1, sharex=True, height_ratios=[3, 1.2], bottom=1.35,
                        top=0.6, left=0.85)
    ax, axt = axes[:, 0]
    regions = _shade_regions(ax, run)
    _shade_regions(axt, run)
    fn, ft = _col(run, "f_n"), _col(run, "f_t")
    h = []
    if fn is not None:
        h += ax.plot(t, fn, color=_BLACK, lw=1.8, label="f_n, normal force on the body")
    if ft is not None:
        h += ax.plot(t, ft, color=_VERMILLION, lw=1.8, ls="--",
                     label=("f_t, friction force along the travel" if _coulomb(run) else
                            "f_t, force of the stop (against backward motion)"))
    ax.axhline(0.0, color=_GREY, lw=0.8)
    ax.set_ylabel("contact force [N]")
    _title(ax, "Contact multipliers f_n, f_t and the regions (cf. paper Fig. 6)",
                 fontsize=12.5, pad=12)
    ev = _event_rug(ax, run)
    tau = _col(run, "contact_torque")
    if tau is not None:
        h += axt.plot(t, tau, color=_BLUE, lw=1.4, label="τ, contact torque on the body")
    axt.axhline(0.0, color=_GREY, lw=0.8)
    axt.set_ylabel("torque τ [N·m]")
    axt.set_xlabel("time t [s]")
    for a in (ax, axt):
        _style(a)
    axt.set_xlim(t[0], t[-1])
    _bottom_legend(fig, h + _region_handles(run, regions) + ev, ncols=2)
    return _finish(fig, path)


def plot_orientation(run, *, path=None) -> Figure:
    """Fig. 7: body angular velocity (top) and orientation φ_c (bottom) over time."""
    t = _t(run)
    fig, axes = _figure(8.8, 7.6, 2, 1, sharex=True, bottom=1.45, top=0.6, left=0.9,
                        right=0.75)
    axw, axa = axes[:, 0]
    regions = _shade_regions(axw, run)
    _shade_regions(axa, run)
    h = []
    w = _col(run, "body_angular_velocity")
    if w is not None:
        h += axw.plot(t, w * DEG, color=_BLACK, lw=1.6, label="body angular velocity dφ_c/dt")
    axw.axhline(0.0, color=_GREY, lw=0.8)
    axw.set_ylabel("angular velocity [deg/s]")
    sec = axw.secondary_yaxis("right", functions=(lambda v: v / DEG, lambda v: v * DEG))
    sec.set_ylabel("angular velocity [rad/s]")
    _title(axw, "Body angular velocity (cf. paper Fig. 7) and orientation (Fig. 11)",
                  fontsize=12.5, pad=12)
    ang = _col(run, "body_angle", DEG)
    h += axa.plot(t, ang, color=_BLUE, lw=1.8, label="body orientation φ_c")
    th = _col(run, "pallet_angle")
    if th is not None:
        h += axa.plot(t, (th - math.pi) * DEG, color=_GREY, lw=1.2, ls=":",
                      label="parallel to the pallet, θ_w − 180°")
    h.append(axa.axhline(-90.0, color=_VERMILLION, lw=1.0, ls="-.",
                         label="inverted, −90° (the aim)"))
    axa.set_ylabel("orientation φ_c [deg]")
    axa.set_xlabel("time t [s]")
    # key instants, named in the legend
    summ = _summary(run)
    lift = _valid_time(run, summ.get("lift_off_time"))
    marks = []
    if lift is not None:
        marks.append((lift, f"lift-off, {lift:.3f} s", _GREEN, "--"))
    st = _valid_time(run, summ.get("legs_stretched_time"))
    if st is not None:
        marks.append((st, f"legs stretched, {st:.3f} s", _VERMILLION, "-"))
    elif lift is not None and (lim := _first_limit_after(run, lift)) is not None:
        marks.append((lim[0], f"{lim[1]}, {lim[0]:.3f} s", _VERMILLION, "-"))
    if t[0] <= PAPER_SINGULARITY_TIME <= t[-1]:
        marks.append((PAPER_SINGULARITY_TIME, "paper: jump at 0.72 s", _GREY, ":"))
    for tm, label, color, ls in marks:
        for a in (axw, axa):
            ln = a.axvline(tm, color=color, ls=ls, lw=1.2, zorder=4, label=label)
        h.append(ln)
    ev = _event_rug(axw, run)
    for a in (axw, axa):
        _style(a)
    ref = ang if th is None else np.r_[ang, (th - math.pi) * DEG]
    lo = min(-100.0, float(np.nanmin(ref)) - 10.0)
    hi = max(10.0, float(np.nanmax(ref)) + 10.0)
    axa.set_ylim(lo, hi)
    axa.set_yticks(np.arange(math.ceil(lo / 45) * 45, hi + 1e-9, 45))
    axa.set_xlim(t[0], t[-1])
    _bottom_legend(fig, h + _region_handles(run, regions) + ev, ncols=3)
    return _finish(fig, path)


def _joints_at_limit(run, row, tol_deg: float = 0.5) -> dict[str, str]:
    out = {}
    for j in JOINTS:
        v = row.get(f"{j}_angle")
        if v is None:
            continue
        for side in ("min", "max"):
            lim = _param(run, f"{_LIMIT_PARAMS[j]}_{side}")
            if lim is not None and abs(v - lim) * DEG <= tol_deg:
                out[j] = "lower" if side == "min" else "upper"
    return out


def _place(anchor: np.ndarray, obstacles: np.ndarray, radii=(48.0, 62.0), n: int = 16,
           aspect: float = 0.6) -> np.ndarray:
    """The label position around ``anchor`` (mm) farthest from the ``obstacles`` points.

    ``aspect`` < 1 weighs horizontal distances less (labels are wider than tall).
    """
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    best, best_score = anchor + radii[0] * np.array([0.0, 1.0]), -np.inf
    for r in radii:
        q = anchor + r * np.column_stack([np.cos(a), np.sin(a)])  # (n, 2)
        d = obstacles[None, :, :] - q[:, None, :]
        score = np.hypot(aspect * d[..., 0], d[..., 1]).min(axis=1) - 0.15 * r
        k = int(np.argmax(score))
        if score[k] > best_score:
            best, best_score = q[k], float(score[k])
    return best


def _place_by_ellipse(row, lam: float, eta: float, obstacles: np.ndarray, gap: float = 17.0,
                      clear: float = 20.0, n: int = 36) -> np.ndarray:
    """A point ``gap`` mm outside the body ellipse, the nearest one at least ``clear`` mm from
    every obstacle (else the clearest)."""
    c = _Mechanism.point(row, "body_centre")
    ph = float(row["body_angle"])
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rel = a - ph
    r = 1.0 / np.sqrt((np.cos(rel) / lam) ** 2 + (np.sin(rel) / eta) ** 2)
    out = []
    for extra in (gap, gap + 15.0, gap + 30.0):
        q = c + (r + extra)[:, None] * np.column_stack([np.cos(a), np.sin(a)])
        d = np.hypot(*(obstacles[None, :, :] - q[:, None, :]).transpose(2, 0, 1)).min(axis=1)
        out.append((q, d, r + extra))
    for q, d, rr in out:
        ok = np.flatnonzero(d >= clear)
        if ok.size:
            return q[ok[np.argmin(rr[ok])]]
    q, d, _ = max(out, key=lambda o: o[1].max())
    return q[int(np.argmax(d))]


def _sample_segments(pts: np.ndarray, step: float = 6.0) -> np.ndarray:
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(int(np.hypot(*(b - a)) / step), 1)
        out.append(a + np.outer(np.linspace(0, 1, n + 1)[1:], b - a))
    return np.vstack(out)


def plot_singularity(run, time: float | None = None, *, ghosts: float | None = 0.03,
                     path=None) -> Figure:
    """Fig. 8: pallet, leg and body at the singularity (or at ``time``), angles annotated.

    ``ghosts``: also draw, faintly, the leg and body this many seconds before and after, to
    show the motion (None or 0: off).
    """
    if time is None:
        time, what = singularity_time(run)
    else:
        time, what = float(time), "requested time"
    t = _t(run)
    row = _row(run, time)
    fig, axes = _figure(8.0, 8.2, left=0.85, right=0.3, top=0.85, bottom=1.0)
    ax = axes[0, 0]
    handles = []
    ghost_rows = []
    if ghosts:
        for dt, col, lab in ((-ghosts, _SKY, f"t − {ghosts * 1e3:.0f} ms"),
                             (ghosts, _ORANGE, f"t + {ghosts * 1e3:.0f} ms")):
            if t[0] - 1e-9 <= time + dt <= t[-1] + 1e-9:
                g = _Mechanism(ax, run, color=col, machine_color=col, alpha=0.7, lw=1.0,
                               zorder=2, machine=False, joint_size=3.5)
                grow = _row(run, time + dt)
                g.update(grow)
                ghost_rows.append(grow)
                handles.append(Line2D([], [], color=col, lw=1.5, alpha=0.8, label=lab))
    m = _Mechanism(ax, run, color=_BLACK, machine_color=_DARK, lw=2.2, zorder=4,
                   joint_size=7, machine=False)
    reg = _region_at(run, time)
    m.update(row, body_face=_rgba(REGION_COLORS.get(reg, _LIGHT), 0.3))
    handles.insert(0, Line2D([], [], color=_BLACK, lw=2.2, label=f"t = {time:.3f} s"))
    handles.append(Patch(fc=_rgba(REGION_COLORS.get(reg, _LIGHT), 0.3), ec=_BLACK,
                         label=f"body ({region_names(run).get(reg, f'Region {reg}')})"))
    c = m.point(row, "body_centre")
    ph = float(row["body_angle"])
    ua = np.array([math.cos(ph), math.sin(ph)])
    axis_pts = np.array([c - 1.2 * m.lam * ua, c + 1.2 * m.lam * ua])
    ax.plot(axis_pts[:, 0], axis_pts[:, 1], color=_GREY, lw=0.8, ls="-.", zorder=3)
    leg = np.array([m.point(row, j) for j in JOINTS])
    pallet = m.pallet_ends(row)
    inside = _ellipse_points(row, m.lam, m.eta, 32)
    obstacles = [_sample_segments(np.vstack([leg, c])), _sample_segments(pallet), inside,
                 c + 0.6 * (inside - c), c + 0.25 * (inside[::2] - c), axis_pts]
    obstacles += [_ellipse_points(g, m.lam, m.eta, 16) for g in ghost_rows]
    obstacles += [np.array([m.point(g, j) for j in JOINTS]) for g in ghost_rows]
    obs = np.vstack(obstacles)
    extent = [obs]
    at_limit = _joints_at_limit(run, row)
    box = dict(boxstyle="round,pad=0.25", fc="white", ec=_LIGHT, alpha=0.92)
    arrow = dict(arrowstyle="-", color=_GREY, lw=0.8, shrinkB=6)
    for k, j in enumerate(JOINTS):
        p = leg[k]
        val = row.get(f"{j}_angle")
        txt = JOINT_LABELS[j]
        if val is not None and math.isfinite(val):
            txt += f"\n{JOINT_SYMBOLS[j]} = {_deg(val)}°"
        if j in at_limit:
            txt += f"\n(at its {at_limit[j]} limit)"
            ax.plot([p[0]], [p[1]], ls="none", marker="o", ms=16, mfc="none",
                    mec=_VERMILLION, mew=2, zorder=6)
        q = _place(p, obs)
        ax.annotate(txt, xy=p, xytext=q, ha="center", va="center", fontsize=9.5,
                    arrowprops=arrow, bbox=box, zorder=7)
        obs = np.vstack([obs, q + np.array([[-20, 0], [0, 0], [20, 0]])])
        extent.append(q[None, :])
    omega = row.get("body_angular_velocity", math.nan)
    qb = _place(c, obs, radii=(m.lam + 20.0, m.lam + 40.0), n=24)
    ax.annotate(f"body, φ_c = {_deg(ph)}°\nω = {_num(omega, 1)} rad/s", xy=c, xytext=qb,
                ha="center", va="center", fontsize=9.5, arrowprops=dict(arrow, shrinkB=4),
                bbox=box, zorder=7)
    extent.append(qb[None, :])
    allp = np.vstack(extent)
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float((hi - lo).max()) + 35.0
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    _style(ax)
    _title(ax, f"Configuration at t = {time:.3f} s: {what}\n(cf. paper Fig. 8; pallet at "
                 f"θ_w = {row['pallet_angle'] * DEG:.0f}°, drawn as a thick bar)", fontsize=11.5)
    _bottom_legend(fig, handles, ncols=2)
    return _finish(fig, path)


def _num(x: float, digits: int = 0) -> str:
    """``x`` rounded to ``digits`` decimals, never "-0"."""
    out = f"{float(x):.{digits}f}"
    return out.lstrip("-") if float(out) == 0 else out


def _deg(rad: float) -> str:
    return _num(float(rad) * DEG)


def _log_positive(y: np.ndarray) -> np.ndarray:
    y = np.abs(np.asarray(y, float))
    return np.where(y > 0, y, np.nan)


def _annotate_peak(ax, t, y, unit, color, fmt="{:.3g}", peak=None):
    """Mark the largest |y|, or ``peak = (time, value)`` (the summary's, refined between
    the output points: a load can peak between them)."""
    if y is None or not np.isfinite(y).any():
        return
    if peak is not None and peak[0] is not None and peak[1] is not None:
        tk, yk = float(peak[0]), float(peak[1])
    else:
        k = int(np.nanargmax(np.abs(y)))
        tk, yk = t[k], y[k]
    ax.plot([tk], [yk], marker="o", ms=4.5, color=color, zorder=6)
    right = tk < t[0] + 0.7 * (t[-1] - t[0])
    ax.annotate(f"peak {fmt.format(yk)} {unit}\nat {tk:.4f} s", xy=(tk, yk),
                xytext=(10 if right else -10, 0), textcoords="offset points",
                ha="left" if right else "right", va="top" if yk >= 0 else "bottom",
                fontsize=8, color=color, zorder=7,
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.85))


def plot_residuals(run, *, path=None) -> Figure:
    """Fig. 9: constraint residuals (position, velocity; log axes) and the energy balance."""
    t = _t(run)
    fig, axes = _figure(8.8, 7.6, 3, 1, sharex=True, height_ratios=[1.4, 1, 1], bottom=1.1,
                        top=0.6, left=1.05)
    axp, axv, axe = axes[:, 0]
    h = []
    rp = _col(run, "residual_position", MM)
    if rp is not None:
        h += axp.semilogy(t, _log_positive(rp), color=_BLUE, lw=1.2,
                          label="max |position residual| over all constraints")
    h.append(axp.axhline(PAPER_MAX_RESIDUAL * MM, color=_VERMILLION, ls="--", lw=1.3,
                         label="paper: max 0.3 mm (front wheel, no drift control)"))
    if rp is not None and np.isfinite(rp).any() and np.nanmax(rp) > 0:
        k = int(np.nanargmax(rp))
        axp.plot([t[k]], [rp[k]], marker="o", color=_BLUE, ms=5)
        right = t[k] < t[0] + 0.7 * (t[-1] - t[0])
        axp.annotate(f"max {rp[k]:.2g} mm at {t[k]:.3f} s", xy=(t[k], rp[k]),
                     xytext=(8 if right else -8, 6), textcoords="offset points",
                     ha="left" if right else "right", fontsize=8.5, color=_BLUE)
    axp.set_ylabel("position residual\n[mm or mrad]")
    _title(axp, "Residuals of the kinematic constraints (cf. paper Fig. 9)", fontsize=12.5,
                  pad=12)
    rv = _col(run, "residual_velocity", MM)
    if rv is not None:
        h += axv.semilogy(t, _log_positive(rv), color=_GREEN, lw=1.2,
                          label="max |velocity residual|")
    axv.set_ylabel("velocity residual\n[mm/s or mrad/s]")
    ee = _col(run, "energy_error")
    e_unit = "J"
    if ee is not None:
        big = float(np.nanmax(np.abs(ee))) if np.isfinite(ee).any() else 0.0
        factor, e_unit = next(((f, u) for f, u in ((1.0, "J"), (1e3, "mJ"), (1e6, "µJ"))
                               if big * f >= 1.0), (1e9, "nJ"))
        h += axe.plot(t, ee * factor, color=_PURPLE, lw=1.4,
                      label="energy balance error (energy − work in + losses − E₀)")
    axe.axhline(0.0, color=_GREY, lw=0.8)
    axe.set_ylabel(f"energy error [{e_unit}]")
    axe.set_xlabel("time t [s]")
    ev = _event_rug(axp, run)
    for a in (axp, axv, axe):
        _style(a)
    axe.set_xlim(t[0], t[-1])
    _bottom_legend(fig, h + ev, ncols=2)
    return _finish(fig, path)


def plot_joint_loads(run, *, path=None) -> Figure:
    """Joint force (magnitude, tension along the limb) and torque at toe, ankle, knee, hip."""
    t = _t(run)
    fig, axes = _figure(11.0, 9.6, 4, 2, sharex=True, bottom=1.25, top=0.85, left=1.0,
                        right=0.25, wspace=0.32)
    peaks = _summary(run).get("joints", {})
    for i, j in enumerate(JOINTS):
        axf, axq = axes[i]
        pk = peaks.get(j, {})
        for a in (axf, axq):
            _shade_regions(a, run, alpha=0.09)
            a.axhline(0.0, color=_GREY, lw=0.7)
        f, ten = _col(run, f"{j}_force"), _col(run, f"{j}_tension")
        if f is not None:
            axf.plot(t, f, color=_BLACK, lw=1.3)
            _annotate_peak(axf, t, f, "N", _BLACK, fmt="{:.0f}" if np.nanmax(f) >= 10
                           else "{:.2g}", peak=(pk.get("force_peak_time"),
                                                pk.get("force_peak")))
        if ten is not None:
            axf.plot(t, ten, color=_VERMILLION, lw=1.1, ls="--")
        axf.set_ylabel(f"{JOINT_LABELS[j]}\nforce [N]")
        tq = _col(run, f"{j}_torque")
        if tq is not None:
            axq.plot(t, tq, color=_BLUE, lw=1.3)
            _annotate_peak(axq, t, tq, "N·m", _BLUE, fmt="{:.2f}",
                           peak=(pk.get("torque_peak_time"), pk.get("torque_peak")))
        axq.set_ylabel(f"{JOINT_LABELS[j]}\ntorque [N·m]")
        for a in (axf, axq):
            _style(a)
    ev = []
    for a in axes[0]:
        ev = _event_rug(a, run)
    _title(axes[0, 0], "Joint force", fontsize=11, pad=10)
    _title(axes[0, 1], "Joint torque (spring, damper and end stop)", fontsize=11, pad=10)
    for a in axes[-1]:
        a.set_xlabel("time t [s]")
    axes[-1, 0].set_xlim(t[0], t[-1])
    fig.suptitle("Loads in the bird's joints (from the multipliers, Eq. 30)", fontsize=12.5,
                 y=1 - 0.12 / 9.6, va="top")
    lines = [Line2D([], [], color=_BLACK, lw=1.3, label="|F|, force magnitude on the distal "
                    "limb"),
             Line2D([], [], color=_VERMILLION, lw=1.1, ls="--",
                    label="tension along the limb (> 0 pulls it apart)"),
             Line2D([], [], color=_BLUE, lw=1.3, label="torque on the distal limb")]
    handles = lines + _region_handles(run, sorted({r for *_, r in region_spans(run)})) + ev
    _bottom_legend(fig, handles, ncols=3)
    return _finish(fig, path)


def plot_machine(run, *, path=None) -> Figure:
    """Chain force, drive power, pallet stroke h and pallet angle θ_w over time."""
    t = _t(run)
    fig, axes = _figure(8.8, 9.0, 4, 1, sharex=True, bottom=1.0, top=0.6, left=0.9,
                        hspace=0.3)
    axc, axp, axh, axa = axes[:, 0]
    specs = [(axc, "chain_force", 1.0, "chain force [N]", _BLACK,
              "force of the chain on the link pin, along the chain", "N", "{:.0f}"),
             (axp, "drive_power", 1.0, "drive power [W]", _VERMILLION,
              "power delivered by the drive (< 0: the load drives the chain)", "W", "{:.0f}"),
             (axh, "pallet_stroke", MM, "pallet stroke h [mm]", _BLUE,
              "pallet stroke h from the spring's nominal length", "mm", "{:.1f}"),
             (axa, "pallet_angle", DEG, "pallet angle θ_w [deg]", _GREEN,
              "pallet angle θ_w (180°: upright, 0°: upside down)", "deg", None)]
    joins = _curve_join_labels(run)
    for ax, name, scale, ylabel, color, label, unit, fmt in specs:
        _shade_regions(ax, run, alpha=0.08)
        y = _col(run, name, scale)
        if y is not None:
            ax.plot(t, y, color=color, lw=1.5)
            if fmt is not None:
                _annotate_peak(ax, t, y, unit, color, fmt=fmt)
        ax.axhline(0.0, color=_GREY, lw=0.7)
        for tj, _lab in joins:
            ax.axvline(tj, color=_GREY, lw=0.9, ls=":", zorder=1)
        ax.set_ylabel(ylabel)
        _title(ax, label, fontsize=9, loc="left", color=_DARK, pad=3)
        _style(ax)
    for tj, lab in joins:
        axa.text(tj, 0.5, f" {lab.replace(' the turn', '').replace(' roller', '')}",
                 transform=axa.get_xaxis_transform(), fontsize=7.5, color=_DARK,
                 va="center", ha="left", zorder=6,
                 bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
    axa.set_yticks([0, 45, 90, 135, 180])
    axa.set_xlabel("time t [s]")
    axa.set_xlim(t[0], t[-1])
    fig.suptitle("The machine: drive load and pallet suspension", fontsize=12.5,
                 y=1 - 0.1 / 9.0, va="top")
    handles = _region_handles(run, sorted({r for *_, r in region_spans(run)}))
    handles.append(Line2D([], [], color=_GREY, lw=0.9, ls=":",
                          label="a roller enters/leaves the turn (straight/arc join)"))
    _bottom_legend(fig, handles, ncols=3)
    return _finish(fig, path)


# ----------------------------------------------------------------------------- batch, GIF
def write_all(run, out_dir, *, svg: bool = False, dpi: int = 150) -> list[Path]:
    """Write every figure of :data:`FIGURES` into ``out_dir``; returns the paths written.

    Each file is written atomically.  ``svg=True`` adds an SVG beside each PNG.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    funcs = globals()
    for name, func in FIGURES.items():
        fig = funcs[func](run)
        written.append(save_figure(fig, out / name, dpi=dpi, svg=svg))
        if svg:
            written.append((out / name).with_suffix(".svg"))
    return written


def animate(run, path, fps: int = 30, *, slowdown: float = 4.0, dpi: int = 90,
            trail: bool = True) -> Path:
    """A GIF of the mechanism over the run, ``slowdown`` times slower than real time.

    Needs pillow (matplotlib's ``PillowWriter``): raises ``RuntimeError`` saying so if it is
    missing.  Written atomically.  Not part of :func:`write_all` (it takes seconds).
    """
    try:
        import PIL  # noqa: F401
    except ImportError as exc:
        raise RuntimeError("animate() writes GIFs with pillow, which is not installed; "
                           "install it with `pip install pillow`") from exc
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"{path}: animate() writes a .gif")
    t = _t(run)
    n = max(int(round((t[-1] - t[0]) * slowdown * fps)) + 1, 2)
    frames = np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], n)).clip(0, t.size - 1))
    fig, axes = _figure(6.6, 7.2, left=0.8, right=0.2, top=0.45, bottom=1.15)
    ax = axes[0, 0]
    _draw_track(ax, run)
    x, y = _col(run, "body_centre_x", MM), _col(run, "body_centre_y", MM)
    series = run.series
    pts = [np.column_stack([x, y])]
    for k in range(0, t.size, max(t.size // 80, 1)):
        pts.append(_mechanism_points(series.iloc[k].to_dict()))
    allp = np.vstack(pts)
    lo, hi = np.nanmin(allp, axis=0) - 30.0, np.nanmax(allp, axis=0) + 30.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    _style(ax)
    (path_line,) = ax.plot([], [], color=_GREY, lw=1.2, zorder=2)
    mech = _Mechanism(ax, run, lw=1.6, zorder=4)
    names = region_names(run)
    title = _title(ax, "", fontsize=10.5)
    regions = series["region"].to_numpy().astype(int) if "region" in series else None
    present = sorted(set(regions.tolist())) if regions is not None else []
    _bottom_legend(fig, _region_handles(run, present, alpha=0.5), ncols=2)

    def update(k):
        row = series.iloc[int(k)].to_dict()
        reg = int(regions[k]) if regions is not None else 0
        mech.update(row, body_face=_rgba(REGION_COLORS.get(reg, _LIGHT), 0.35))
        if trail:
            path_line.set_data(x[: k + 1], y[: k + 1])
        title.set_text(f"t = {t[k]:.3f} s   θ_w = {row['pallet_angle'] * DEG:.0f}°   "
                       f"{names.get(reg, '')}")
        return [*mech.artists(), path_line, title]

    anim = FuncAnimation(fig, update, frames=frames, blit=False, cache_frame_data=False)
    with atomic_path(path, suffix=".tmp.gif") as tmp:  # Pillow takes the format from it
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    return path
