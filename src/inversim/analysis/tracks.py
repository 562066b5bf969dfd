"""Video-tracked marker data: import, calibration to metres, quality checks, derived signals.

This module is the measurement side of validation.  It reads the files that digitising tools
write, turns image pixels into metres in a stated world frame, says how trustworthy the
tracks are (gaps, outliers, jitter of a fixed marker, constancy of rigid lengths) and derives
segment angles and velocities.  It does not need the simulation engine.

Conventions
-----------
Times
    Seconds, a strictly increasing 1-D array.  From a time column of the file, or from a
    frame rate: row ``i`` of the data (or the DeepLabCut frame index ``i``) is at
    ``t = i / frame_rate``.
Positions
    Each marker is an ``(n, 2)`` float array of ``x, y``; a missing point is ``NaN`` in both
    coordinates.
Units
    ``"px"`` (image pixels, as digitised) or ``"m"``.  Files in mm or cm are converted to m on
    reading (``unit="mm"``).
Image axes
    Pixel coordinates have their origin at the top-left corner and **y pointing down**
    (OpenCV, DeepLabCut, most trackers, the IBM pendulum data) unless the layout says
    otherwise: DLTdv/Argus store y up (origin bottom-left) and Tracker exports use its own
    y-up coordinate system.  ``MarkerTracks.source["y_axis"]`` records which.
World axes
    After :class:`Calibration`: metres, x to the right, y up, angles counter-clockwise from +x.
    With ``gravity=...`` the rotation is chosen so gravity points along −y.

Examples
--------
>>> import numpy as np
>>> t = np.arange(5) / 100.0
>>> tr = MarkerTracks(t, {"pivot": np.tile([100.0, 200.0], (5, 1)),
...                       "tip": np.column_stack([100 + 50 * np.cos(t), 200 + 50 * np.sin(t)])})
>>> cal = Calibration.from_known_length(tr, "pivot", "tip", "0.5 m", origin_marker="pivot")
>>> world = cal.apply(tr)
>>> world.unit, np.round(world["tip"][0], 6).tolist()
('m', [0.5, 0.0])
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from inversim.units import UNITS, UnitError, parse_quantity

__all__ = [
    "TrackFormatError",
    "MarkerTracks",
    "LAYOUTS",
    "read_tracks",
    "Calibration",
    "Gap",
    "TimeGap",
    "Outlier",
    "FixedMarkerStats",
    "RigidPairStats",
    "QualityReport",
    "assess",
    "orientation",
    "savgol_derivative",
    "velocity",
]


class TrackFormatError(ValueError):
    """A tracking file that cannot be read: unknown layout, bad cell, missing time, ..."""


# --------------------------------------------------------------------------------------------
# MarkerTracks
# --------------------------------------------------------------------------------------------


@dataclass(eq=False)
class MarkerTracks:
    """Positions of named markers over time.

    Parameters
    ----------
    times : array_like, shape (n,)
        Sample times in s, finite and strictly increasing.
    markers : mapping of str to array_like, shape (n, 2)
        ``x, y`` of each marker per sample; ``NaN`` (or inf) marks a missing point.  If one
        coordinate is missing the whole point is set missing.  Arrays are copied.
    unit : {"px", "m"}
        Unit of the positions.
    source : dict, optional
        Free metadata: file path, layout, how the time was obtained, ``y_axis`` ("down" or
        "up"), calibration applied, ...
    frames : array_like of int, shape (n,), optional
        Frame number of each sample (default ``0..n-1``); used in quality reports.

    Examples
    --------
    >>> tr = MarkerTracks([0.0, 0.1, 0.2], {"a": [[0, 0], [1, 0], [np.nan, 0]]})
    >>> tr.names, tr.n_frames, int(np.isnan(tr["a"][2, 1]))
    (['a'], 3, 1)
    >>> tr.resample([0.05, 0.15])["a"][:, 0].tolist()   # no value across the missing frame
    [0.5, nan]
    """

    times: np.ndarray
    markers: dict[str, np.ndarray]
    unit: str = "px"
    source: dict = field(default_factory=dict)
    frames: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.array(self.times, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"times must be 1-D, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            i = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ValueError(f"times must be finite; sample {i} is {t[i]}")
        if t.size > 1:
            bad = np.flatnonzero(np.diff(t) <= 0)
            if bad.size:
                i = int(bad[0])
                raise ValueError(
                    f"times must be strictly increasing; sample {i + 1} (t={float(t[i + 1])}) "
                    f"does not follow sample {i} (t={float(t[i])})"
                )
        if self.unit not in ("px", "m"):
            raise ValueError(f"unit must be 'px' or 'm', got {self.unit!r}")
        markers: dict[str, np.ndarray] = {}
        for name, xy in dict(self.markers).items():
            a = np.array(xy, dtype=float)
            if a.shape != (t.size, 2):
                raise ValueError(
                    f"marker {name!r}: positions must have shape ({t.size}, 2), got {a.shape}"
                )
            a[~np.all(np.isfinite(a), axis=1)] = np.nan
            markers[str(name)] = a
        if self.frames is None:
            frames = np.arange(t.size)
        else:
            frames = np.asarray(self.frames).astype(int)
            if frames.shape != t.shape:
                raise ValueError(f"frames must have shape {t.shape}, got {frames.shape}")
        self.times = t
        self.markers = markers
        self.frames = frames
        self.source = dict(self.source)

    # ---- basic access -----------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Marker names in order."""
        return list(self.markers)

    @property
    def n_frames(self) -> int:
        """Number of samples."""
        return int(self.times.size)

    @property
    def dt(self) -> float:
        """Median sample interval in s (NaN for fewer than two samples)."""
        return float(np.median(np.diff(self.times))) if self.times.size > 1 else math.nan

    @property
    def frame_rate(self) -> float:
        """``1 / dt`` in Hz."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """``times[-1] - times[0]`` in s."""
        return float(self.times[-1] - self.times[0]) if self.times.size else 0.0

    def __len__(self) -> int:
        return self.n_frames

    def __contains__(self, name: object) -> bool:
        return name in self.markers

    def __getitem__(self, name: str) -> np.ndarray:
        return self.markers[self._check_names([name])[0]]

    def __repr__(self) -> str:
        span = f"{self.times[0]:.6g}..{self.times[-1]:.6g} s" if self.n_frames else "empty"
        return (
            f"MarkerTracks({self.n_frames} samples, {span}, unit={self.unit!r}, "
            f"markers={self.names})"
        )

    def valid(self, name: str) -> np.ndarray:
        """Boolean mask of the samples where marker ``name`` is present."""
        return np.isfinite(self[name][:, 0])

    def _check_names(self, names: Iterable[str]) -> list[str]:
        names = list(names)
        missing = [n for n in names if n not in self.markers]
        if missing:
            raise KeyError(
                f"unknown marker(s) {missing}; the tracks have {self.names}"
            )
        return names

    def _replace(self, **changes) -> MarkerTracks:
        return dataclasses.replace(self, **changes)

    # ---- selections -------------------------------------------------------------------------
    def select(self, *names: str | Sequence[str]) -> MarkerTracks:
        """Tracks with only the given markers, in the given order.

        ``select("a", "b")`` and ``select(["a", "b"])`` are the same.
        """
        flat: list[str] = []
        for n in names:
            flat.extend([n] if isinstance(n, str) else list(n))
        flat = self._check_names(flat)
        return self._replace(markers={n: self.markers[n] for n in flat})

    def rename(self, mapping: Mapping[str, str]) -> MarkerTracks:
        """Tracks with markers renamed by ``mapping`` (old -> new); others keep their name."""
        self._check_names(mapping)
        return self._replace(markers={mapping.get(n, n): xy for n, xy in self.markers.items()})

    def slice(self, t_start: float | None = None, t_end: float | None = None) -> MarkerTracks:
        """Samples with ``t_start <= t <= t_end`` (either bound may be None)."""
        keep = np.ones(self.n_frames, dtype=bool)
        if t_start is not None:
            keep &= self.times >= t_start
        if t_end is not None:
            keep &= self.times <= t_end
        return self._replace(
            times=self.times[keep],
            markers={n: xy[keep] for n, xy in self.markers.items()},
            frames=self.frames[keep],
        )

    # ---- resampling -------------------------------------------------------------------------
    def segments(self, name: str, max_dt: float | None = None) -> list[tuple[int, int]]:
        """Contiguous runs ``(start, stop)`` (stop exclusive) where ``name`` is present.

        A run breaks at a missing point and at a time step longer than ``max_dt``
        (default 1.5 median steps: dropped frames).
        """
        ok = self.valid(name)
        if max_dt is None:
            max_dt = 1.5 * self.dt if self.n_frames > 1 else math.inf
        brk = np.zeros(self.n_frames, dtype=bool)
        brk[1:] = np.diff(self.times) > max_dt
        runs = []
        for start, stop in _true_runs(ok):
            cuts = [start] + [int(i) for i in np.flatnonzero(brk[start + 1:stop]) + start + 1]
            cuts.append(stop)
            runs.extend((a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True))
        return runs

    def resample(
        self, times: Sequence[float] | np.ndarray, method: str = "linear",
        max_dt: float | None = None,
    ) -> MarkerTracks:
        """Positions at new times, interpolated within contiguous runs only.

        Parameters
        ----------
        times : array_like
            New sample times in s (strictly increasing).
        method : {"linear", "cubic"}
            Linear interpolation, or a not-a-knot cubic spline through each run (runs of
            fewer than 4 samples fall back to linear).
        max_dt : float, optional
            Longest time step treated as continuous (default 1.5 median steps).

        Returns
        -------
        MarkerTracks
            ``NaN`` wherever a new time falls outside the data, in a gap of missing points or
            in a time step longer than ``max_dt``: values are never invented across a gap.
        """
        from scipy.interpolate import CubicSpline

        if method not in ("linear", "cubic"):
            raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
        tq = np.asarray(times, dtype=float)
        out = {}
        for name, xy in self.markers.items():
            res = np.full((tq.size, 2), np.nan)
            for a, b in self.segments(name, max_dt):
                ts = self.times[a:b]
                inside = (tq >= ts[0]) & (tq <= ts[-1])
                if not inside.any():
                    continue
                if b - a == 1:
                    res[inside] = xy[a]
                elif method == "cubic" and b - a >= 4:
                    res[inside] = CubicSpline(ts, xy[a:b], axis=0)(tq[inside])
                else:
                    for k in range(2):
                        res[inside, k] = np.interp(tq[inside], ts, xy[a:b, k])
            out[name] = res
        src = dict(self.source, resampled=method)
        return MarkerTracks(tq, out, self.unit, src)

    # ---- tables -----------------------------------------------------------------------------
    def to_frame(self, wide: bool = False) -> pd.DataFrame:
        """The tracks as a pandas DataFrame.

        Parameters
        ----------
        wide : bool
            False (default): tidy, one row per sample and marker with columns
            ``t, frame, marker, x, y``.  True: one row per sample with ``t, frame`` and
            ``<marker>_x, <marker>_y`` (the layout of simulation time series).

        The unit is in ``df.attrs["unit"]``.
        """
        if wide:
            data = {"t": self.times, "frame": self.frames}
            for n, xy in self.markers.items():
                data[f"{n}_x"] = xy[:, 0]
                data[f"{n}_y"] = xy[:, 1]
            df = pd.DataFrame(data)
        else:
            parts = [
                pd.DataFrame({"t": self.times, "frame": self.frames, "marker": n,
                              "x": xy[:, 0], "y": xy[:, 1]})
                for n, xy in self.markers.items()
            ]
            df = (pd.concat(parts, ignore_index=True) if parts else
                  pd.DataFrame(columns=["t", "frame", "marker", "x", "y"]))
        df.attrs["unit"] = self.unit
        return df

    @classmethod
    def from_frame(
        cls, df: pd.DataFrame, unit: str | None = None, time_column: str = "t",
        names: Sequence[str] | None = None,
    ) -> MarkerTracks:
        """Tracks from a DataFrame in the wide (``<name>_x, <name>_y``) or tidy layout.

        Parameters
        ----------
        df : DataFrame
            Wide: a time column and ``<name>_x``/``<name>_y`` pairs (simulation time series
            are read like this).  Tidy: columns ``t, marker, x, y``.
        unit : {"px", "m"}, optional
            Default ``df.attrs["unit"]`` or ``"m"``.
        time_column : str
            Name of the time column (s).
        names : sequence of str, optional
            Only these points (wide layout).
        """
        unit = unit or df.attrs.get("unit", "m")
        if time_column not in df.columns:
            raise KeyError(f"no time column {time_column!r}; columns are {list(df.columns)}")
        if {"marker", "x", "y"} <= set(df.columns):
            wide = df.pivot_table(index=time_column, columns="marker", values=["x", "y"],
                                  dropna=False)
            t = wide.index.to_numpy(float)
            markers = {m: np.column_stack([wide[("x", m)], wide[("y", m)]])
                       for m in df["marker"].drop_duplicates()}
            return cls(t, markers, unit)
        pairs = {}
        for c in df.columns:
            if isinstance(c, str) and c.endswith("_x") and f"{c[:-2]}_y" in df.columns:
                pairs[c[:-2]] = (c, f"{c[:-2]}_y")
        if names is not None:
            missing = [n for n in names if n not in pairs]
            if missing:
                raise KeyError(f"no columns for point(s) {missing}; points are {list(pairs)}")
            pairs = {n: pairs[n] for n in names}
        t = df[time_column].to_numpy(float)
        return cls(t, {n: df[[cx, cy]].to_numpy(float) for n, (cx, cy) in pairs.items()}, unit)


def _true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of the runs of True in a boolean array (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


# --------------------------------------------------------------------------------------------
# Reading files
# --------------------------------------------------------------------------------------------

#: Recognised file layouts and how each is recognised (also shown in error messages).
LAYOUTS: dict[str, str] = {
    "plain": "no header; numeric columns x1,y1,x2,y2,... per marker (rows are frames; "
             "a time column with time_column=<index>)",
    "wide": "a header with <name>_x,<name>_y column pairs (and optionally t or time)",
    "columns": "any CSV, with an explicit columns={'hip': ('x3', 'y3')} mapping "
               "(header names, or 0-based indices for a file without header)",
    "tracker": "Tracker (OSP) export: a row of track names (e.g. 'mass A'), "
               "then a row 't,x,y,...'",
    "dltdv": "DLTdv/Argus xypts: header pt1_cam1_X,pt1_cam1_Y,pt2_cam1_X,...",
    "deeplabcut": "DeepLabCut: header rows scorer / bodyparts / coords "
                  "(x, y, likelihood per body part)",
}

_NA = {"", "nan", "na", "n/a", "null", "none", "-", "#n/a"}
_DLT_RE = re.compile(r"^(?P<name>.+)_cam(?P<cam>\d+)_(?P<ax>[xy])$", re.IGNORECASE)
_WIDE_RE = re.compile(r"^(?P<name>.+?)[ _.](?P<ax>[xy])$", re.IGNORECASE)
_TIME_NAMES = ("t", "time", "t (s)", "time (s)", "time_s", "t_s", "time [s]", "t [s]")

_Row = tuple[int, list[str]]  # (1-based line number, cells)


def _is_number(cell: str) -> bool:
    c = cell.strip()
    if c.lower() in _NA:
        return True
    try:
        float(c)
    except ValueError:
        return False
    return True


def _row_numeric(cells: list[str]) -> bool:
    return any(c.strip() for c in cells) and all(_is_number(c) for c in cells)


def _sniff_delimiter(lines: list[str]) -> str | None:
    body = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    tail = body[-20:] if len(body) > 3 else body
    best, best_count = None, 0
    for d in (",", "\t", ";"):
        counts = [ln.count(d) for ln in tail]
        c = min(counts) if counts else 0
        if c > best_count:
            best, best_count = d, c
    if best is not None:
        return best
    if tail and all(len(ln.split()) > 1 for ln in tail):
        return None  # whitespace separated
    return ","


def _split_rows(lines: list[str], delimiter: str | None) -> list[_Row]:
    rows: list[_Row] = []
    if delimiter is None:
        for i, ln in enumerate(lines, start=1):
            if ln.strip() and not ln.lstrip().startswith("#"):
                rows.append((i, ln.split()))
        return rows
    reader = csv.reader(lines, delimiter=delimiter)
    for i, cells in enumerate(reader, start=1):
        # skip blank lines only: a row of empty fields (",,,") is a frame with no points
        if not cells or (len(cells) == 1 and not cells[0].strip()):
            continue
        if cells[0].lstrip().startswith("#"):
            continue
        rows.append((i, cells))
    return rows


def _float_matrix(rows: list[_Row], width: int, where: str) -> np.ndarray:
    """Numeric block of ``rows`` (``width`` columns); empty/NA cells become NaN."""
    out = np.full((len(rows), width), np.nan)
    for i, (lineno, cells) in enumerate(rows):
        if len(cells) > width and any(c.strip() for c in cells[width:]):
            raise TrackFormatError(
                f"{where}: line {lineno} has {len(cells)} fields, but the header defines {width}"
            )
        for j, c in enumerate(cells[:width]):
            c = c.strip()
            if c.lower() in _NA:
                continue
            try:
                out[i, j] = float(c)
            except ValueError:
                raise TrackFormatError(
                    f"{where}: line {lineno}, column {j + 1}: {c!r} is not a number"
                ) from None
    return out


def _preview(rows: list[_Row], k: int = 3) -> str:
    out = []
    for lineno, cells in rows[:k]:
        shown = cells[:8] + (["..."] if len(cells) > 8 else [])
        kind = "numeric" if _row_numeric(cells) else "text"
        out.append(f"  line {lineno}: {shown} ({len(cells)} fields, {kind})")
    return "\n".join(out)


def _layout_help() -> str:
    return "\n".join(f"  {k:<11}{v}" for k, v in LAYOUTS.items())


def _detect_layout(rows: list[_Row], columns) -> tuple[str, str]:
    if columns is not None:
        return "columns", "a columns= mapping was given"
    first = [c.strip() for c in rows[0][1]]
    low = [c.lower() for c in first]
    if low and low[0] == "scorer":
        return "deeplabcut", "the first cell is 'scorer' (DeepLabCut header rows)"
    if sum(bool(_DLT_RE.match(c)) for c in first) >= 2:
        return "dltdv", f"the header has DLTdv columns such as {first[0]!r}"
    for k in range(min(3, len(rows))):
        cells = [c.strip().lower() for c in rows[k][1]]
        if cells and cells[0] in ("t", "time") and "x" in cells and "y" in cells:
            return "tracker", f"line {rows[k][0]} is a Tracker column header {rows[k][1][:3]}"
    if sum(bool(_WIDE_RE.match(c)) for c in first) >= 2 and not _row_numeric(rows[0][1]):
        return "wide", "the header has <name>_x/<name>_y column pairs"
    if _row_numeric(rows[0][1]):
        return "plain", "the first row is numeric (no header)"
    raise TrackFormatError("")  # filled in by the caller with what was found


def _parse_rate(frame_rate) -> float:
    if isinstance(frame_rate, str):
        m = re.match(r"^\s*([-+0-9.eE]+)\s*(hz|fps|/s|1/s)?\s*$", frame_rate, re.IGNORECASE)
        if not m:
            raise ValueError(f"frame_rate: cannot read {frame_rate!r}; write e.g. 400 or '400 Hz'")
        frame_rate = float(m.group(1))
    fr = float(frame_rate)
    if not (math.isfinite(fr) and fr > 0):
        raise ValueError(f"frame_rate must be a positive number of frames per second, got {fr}")
    return fr


def _column_index(ref, header: list[str] | None, what: str, where: str) -> int:
    if isinstance(ref, (int, np.integer)):
        return int(ref)
    if isinstance(ref, str) and ref.strip().isdigit() and (header is None or ref not in header):
        return int(ref)
    if header is None:
        raise TrackFormatError(
            f"{where}: {what} refers to column {ref!r}, but the file has no header; "
            "use 0-based column indices"
        )
    stripped = [h.strip() for h in header]
    if ref in stripped:
        return stripped.index(ref)
    low = [h.lower() for h in stripped]
    if str(ref).lower() in low:
        return low.index(str(ref).lower())
    raise TrackFormatError(f"{where}: {what}: no column {ref!r}; the header has {stripped}")


def _auto_time_column(header: list[str]) -> int | None:
    for i, h in enumerate(header):
        if h.strip().lower() in _TIME_NAMES:
            return i
    return None


def _parse_plain(rows, names, time_column, where):
    width = max(len(c) for _, c in rows)
    data = _float_matrix(rows, width, where)
    file_t = None
    cols = list(range(width))
    if time_column is not None:
        ti = _column_index(time_column, None, "time_column", where)
        if not 0 <= ti < width:
            raise TrackFormatError(f"{where}: time_column {ti} is outside the {width} columns")
        file_t = data[:, ti]
        cols.remove(ti)
    if len(cols) % 2:
        raise TrackFormatError(
            f"{where}: the plain layout needs pairs of x, y columns per marker; found "
            f"{len(cols)} data column(s)"
            + (" besides the time column" if time_column is not None else "")
            + "; pass time_column=<index> if one column is time, or columns={...}"
        )
    k = len(cols) // 2
    if names is None:
        names = [f"marker{i + 1}" for i in range(k)]
    elif len(names) != k:
        raise TrackFormatError(f"{where}: {k} markers in the file but {len(names)} names given")
    markers = {n: data[:, [cols[2 * i], cols[2 * i + 1]]] for i, n in enumerate(names)}
    return file_t, None, markers, {}


def _parse_columns(rows, columns, time_column, where):
    header = None if _row_numeric(rows[0][1]) else rows[0][1]
    body = rows if header is None else rows[1:]
    width = max(len(c) for _, c in rows)
    data = _float_matrix(body, width, where)
    markers = {}
    for name, ref in columns.items():
        if isinstance(ref, str) or len(ref) != 2:
            raise TrackFormatError(
                f"{where}: columns[{name!r}] must be a pair (x column, y column), got {ref!r}"
            )
        ix = _column_index(ref[0], header, f"columns[{name!r}]", where)
        iy = _column_index(ref[1], header, f"columns[{name!r}]", where)
        markers[str(name)] = data[:, [ix, iy]]
    ti = None
    if time_column is not None:
        ti = _column_index(time_column, header, "time_column", where)
    elif header is not None:
        ti = _auto_time_column(header)
    file_t = data[:, ti] if ti is not None else None
    info = {"time_column": header[ti].strip() if (ti is not None and header) else ti}
    return file_t, None, markers, info


def _parse_wide(rows, names, time_column, where):
    header = rows[0][1]
    width = len(header)
    data = _float_matrix(rows[1:], width, where)
    pairs: dict[str, dict[str, int]] = {}
    for i, h in enumerate(header):
        m = _WIDE_RE.match(h.strip())
        if m:
            pairs.setdefault(m.group("name"), {})[m.group("ax").lower()] = i
    pairs = {n: p for n, p in pairs.items() if set(p) == {"x", "y"}}
    markers = {n: data[:, [p["x"], p["y"]]] for n, p in pairs.items()}
    if names is not None:
        if len(names) != len(markers):
            raise TrackFormatError(
                f"{where}: {len(markers)} markers {list(markers)} but {len(names)} names given"
            )
        markers = dict(zip(names, markers.values(), strict=True))
    ti = (_column_index(time_column, header, "time_column", where) if time_column is not None
          else _auto_time_column(header))
    file_t = data[:, ti] if ti is not None else None
    return file_t, None, markers, {"time_column": header[ti].strip() if ti is not None else None}


def _parse_tracker(rows, names, where):
    h = next(k for k in range(min(3, len(rows)))
             if [c.strip().lower() for c in rows[k][1]][:1] in (["t"], ["time"]))
    header = [c.strip() for c in rows[h][1]]
    label_row = [c.strip() for c in rows[h - 1][1]] if h > 0 else []
    width = len(header)
    data = _float_matrix(rows[h + 1:], width, where)
    labels = [c for c in label_row if c]
    owner: list[str | None] = []
    current = labels[0] if len(labels) == 1 else None
    for i in range(width):
        if len(labels) > 1 and i < len(label_row) and label_row[i]:
            current = label_row[i]
        owner.append(current)
    if not labels:
        owner = ["point1"] * width
    # first column of each track, its own time column if it has one, else the first one
    time_cols = [i for i, c in enumerate(header) if c.lower() in ("t", "time")]
    tracks: dict[str, dict[str, int]] = {}
    for i, c in enumerate(header):
        o = owner[i] if owner[i] is not None else (labels[0] if labels else "point1")
        cl = c.lower()
        if cl in ("x", "y") and cl not in tracks.setdefault(o, {}):
            tracks[o][cl] = i
    tracks = {n: p for n, p in tracks.items() if set(p) >= {"x", "y"}}
    if not tracks:
        raise TrackFormatError(f"{where}: Tracker header {header} has no x, y columns")
    t_of = {}
    for n, p in tracks.items():
        before = [i for i in time_cols if i < p["x"]]
        t_of[n] = before[-1] if before else time_cols[0]
    if len(set(t_of.values())) == 1:
        file_t = data[:, time_cols[0]]
        markers = {n: data[:, [p["x"], p["y"]]] for n, p in tracks.items()}
        keep = np.isfinite(file_t)
        extra = [n for n in markers if np.any(np.isfinite(markers[n][~keep]))]
        if extra:
            raise TrackFormatError(f"{where}: rows with positions but no time (track {extra[0]})")
        file_t = file_t[keep]
        markers = {n: xy[keep] for n, xy in markers.items()}
    else:  # each track has its own time column: merge on time
        allt = np.concatenate([data[:, ti] for ti in set(t_of.values())])
        file_t = np.unique(np.round(allt[np.isfinite(allt)], 9))
        markers = {}
        for n, p in tracks.items():
            tt = data[:, t_of[n]]
            ok = np.isfinite(tt)
            xy = np.full((file_t.size, 2), np.nan)
            idx = np.searchsorted(file_t, np.round(tt[ok], 9))
            xy[idx] = data[ok][:, [p["x"], p["y"]]]
            markers[n] = xy
    if names is not None:
        if len(names) != len(markers):
            raise TrackFormatError(
                f"{where}: {len(markers)} Tracker tracks {list(markers)} but {len(names)} names"
            )
        markers = dict(zip(names, markers.values(), strict=True))
    return file_t, None, markers, {"tracks": list(tracks)}


def _parse_dltdv(rows, names, camera, where):
    header = [c.strip() for c in rows[0][1]]
    found: dict[str, dict[int, dict[str, int]]] = {}
    for i, h in enumerate(header):
        m = _DLT_RE.match(h)
        if m:
            found.setdefault(m.group("name"), {}).setdefault(int(m.group("cam")), {})[
                m.group("ax").lower()] = i
    cams = sorted({c for v in found.values() for c in v})
    cam = cams[0] if camera is None else int(camera)
    if cam not in cams:
        raise TrackFormatError(f"{where}: no camera {cam}; the file has cameras {cams}")
    data = _float_matrix(rows[1:], len(header), where)
    markers = {n: data[:, [v[cam]["x"], v[cam]["y"]]] for n, v in found.items()
               if cam in v and set(v[cam]) == {"x", "y"}}
    if names is not None:
        if len(names) != len(markers):
            raise TrackFormatError(
                f"{where}: {len(markers)} DLTdv points {list(markers)} but {len(names)} names"
            )
        markers = dict(zip(names, markers.values(), strict=True))
    return None, None, markers, {"camera": cam, "cameras": cams}


def _parse_deeplabcut(rows, names, threshold, where):
    first = [[c.strip() for c in rows[k][1]] for k in range(min(4, len(rows)))]
    labels = [r[0].lower() if r else "" for r in first]
    if labels[:3] == ["scorer", "bodyparts", "coords"]:
        nh, ind_row = 3, None
    elif labels[:4] == ["scorer", "individuals", "bodyparts", "coords"]:
        nh, ind_row = 4, first[1]
    else:
        raise TrackFormatError(
            f"{where}: DeepLabCut header rows must be scorer, bodyparts, coords (or scorer, "
            f"individuals, bodyparts, coords); found {labels}"
        )
    bp_row, coords = first[nh - 2], [c.lower() for c in first[nh - 1]]
    width = len(coords)
    body = rows[nh:]
    index_cols = [i for i, c in enumerate(coords) if c not in ("x", "y", "likelihood")]
    groups: dict[tuple[str, str], dict[str, int]] = {}
    for i, c in enumerate(coords):
        if c in ("x", "y", "likelihood"):
            ind = ind_row[i] if ind_row is not None and i < len(ind_row) else ""
            groups.setdefault((ind, bp_row[i]), {})[c] = i
    block = _float_matrix(
        [(ln, ["" if i in index_cols else (c[i] if i < len(c) else "") for i in range(width)])
         for ln, c in body], width, where)
    frames = None
    if index_cols:
        idx = [c[index_cols[0]].strip() if index_cols[0] < len(c) else "" for _, c in body]
        if all(re.fullmatch(r"\d+", s) for s in idx):
            frames = np.array([int(s) for s in idx])
    individuals = {k[0] for k in groups}
    markers, removed = {}, {}
    for (ind, bp), g in groups.items():
        if not {"x", "y"} <= set(g):
            continue
        name = bp if len(individuals) <= 1 else f"{ind}_{bp}"
        xy = block[:, [g["x"], g["y"]]].copy()
        if "likelihood" in g and threshold is not None:
            low = block[:, g["likelihood"]] < threshold
            removed[name] = int(np.sum(low & np.isfinite(xy[:, 0])))
            xy[low] = np.nan
        markers[name] = xy
    if names is not None:
        if len(names) != len(markers):
            raise TrackFormatError(
                f"{where}: {len(markers)} body parts {list(markers)} but {len(names)} names"
            )
        removed = {new: removed.get(old, 0) for old, new in zip(markers, names, strict=True)}
        markers = dict(zip(names, markers.values(), strict=True))
    info = {"scorer": first[0][1] if len(first[0]) > 1 else None,
            "likelihood_threshold": threshold, "likelihood_removed": removed}
    return None, frames, markers, info


def read_tracks(
    path: str | Path,
    layout: str = "auto",
    columns: Mapping[str, tuple[str | int, str | int]] | None = None,
    frame_rate: float | str | None = None,
    time_column: str | int | None = None,
    unit: str | None = None,
    delimiter: str | None = None,
    *,
    names: Sequence[str] | None = None,
    likelihood_threshold: float | None = 0.6,
    camera: int | None = None,
    y_axis: str | None = None,
) -> MarkerTracks:
    """Read a marker-tracking file.

    Parameters
    ----------
    path : str or Path
        The file (text: CSV, TSV, semicolon or whitespace separated).
    layout : {"auto", "plain", "wide", "columns", "tracker", "dltdv", "deeplabcut"}
        See :data:`LAYOUTS`.  ``"auto"`` recognises the layout from the first rows, in this
        order: a ``columns`` mapping given -> "columns"; first cell ``scorer`` ->
        "deeplabcut"; ``*_cam<k>_X`` header cells -> "dltdv"; a ``t, x, y`` header within
        the first three rows -> "tracker"; ``<name>_x/<name>_y`` header pairs -> "wide";
        a numeric first row -> "plain".  The reason is kept in ``source["detected"]``.
    columns : mapping, optional
        ``{"hip": ("x3", "y3")}``: marker name -> (x column, y column), header names or
        0-based indices.
    frame_rate : float or str, optional
        Frames per second (``400`` or ``"400 Hz"``).  If given, rows are frames and
        ``t = frame / frame_rate`` (DeepLabCut: its frame index; otherwise the row number
        from 0), even if the file has a time column.
    time_column : str or int, optional
        Column holding the time in s.  Without it, a column named ``t`` or ``time`` is used
        in header layouts; Tracker exports have one.
    unit : str, optional
        Unit of the positions in the file: ``"px"`` (default, except Tracker: ``"m"``) or a
        length unit (``"m"``, ``"mm"``, ``"cm"``), converted to m.
    delimiter : str, optional
        Field separator; sniffed from the last rows if omitted (``,``, tab, ``;`` or white
        space).
    names : sequence of str, optional
        Marker names, in file order (default: from the file, ``marker1..N`` for "plain").
    likelihood_threshold : float or None
        DeepLabCut points with likelihood below this become NaN (default 0.6, DeepLabCut's
        own default ``pcutoff``); None keeps all.  Counts removed are in
        ``source["likelihood_removed"]``.
    camera : int, optional
        DLTdv camera number (default: the lowest in the file).
    y_axis : {"down", "up"}, optional
        Override the direction of the image y axis recorded in ``source["y_axis"]``
        (layout default: "up" for DLTdv and Tracker and for data in m, otherwise "down").

    Returns
    -------
    MarkerTracks

    Raises
    ------
    TrackFormatError
        Unknown layout (the message shows the first rows and lists the recognised layouts),
        a cell that is not a number (with line and column), no time information, times not
        increasing.
    FileNotFoundError
        If ``path`` does not exist.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "run.csv")
    >>> _ = open(p, "w").write("10,20,30,40\\n11,21,31,41\\n")
    >>> tr = read_tracks(p, frame_rate=400, names=["pivot", "tip"])
    >>> tr.source["layout"], tr.times.tolist(), tr["tip"][1].tolist()
    ('plain', [0.0, 0.0025], [31.0, 41.0])
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"tracking file not found: {path}")
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        try:
            text = path.read_text(encoding="latin-1")
        except Exception as exc:  # pragma: no cover - latin-1 decodes anything
            raise TrackFormatError(f"{where}: not a text file ({exc})") from None
    if "\x00" in text[:4096]:
        raise TrackFormatError(f"{where}: binary data, not a text (CSV) file")
    lines = text.splitlines()
    if delimiter is None:
        delimiter = _sniff_delimiter(lines)
    rows = _split_rows(lines, delimiter)
    if not rows:
        raise TrackFormatError(f"{where}: the file is empty (no data rows)")
    delim_txt = "white space" if delimiter is None else repr(delimiter)

    known = ("auto", *LAYOUTS)
    if layout not in known:
        raise ValueError(f"layout must be one of {known}, got {layout!r}")
    if layout == "auto":
        try:
            layout, reason = _detect_layout(rows, columns)
        except TrackFormatError:
            raise TrackFormatError(
                f"cannot recognise the layout of {where}.\nFound (delimiter {delim_txt}, "
                f"{len(rows)} rows):\n{_preview(rows)}\nRecognised layouts (layout=...):\n"
                f"{_layout_help()}\nPass layout=... or columns=... to read it explicitly."
            ) from None
    else:
        reason = "layout given"
    if columns is not None and layout not in ("columns", "plain"):
        raise ValueError(f"columns= is for the 'columns' layout, not {layout!r}")

    try:
        if layout == "plain" and columns is None:
            file_t, frames, markers, info = _parse_plain(rows, names, time_column, where)
        elif layout in ("plain", "columns"):
            if not columns:
                raise TrackFormatError(f"{where}: the 'columns' layout needs columns={{...}}")
            file_t, frames, markers, info = _parse_columns(rows, columns, time_column, where)
            layout = "columns"
        elif layout == "wide":
            file_t, frames, markers, info = _parse_wide(rows, names, time_column, where)
        elif layout == "tracker":
            file_t, frames, markers, info = _parse_tracker(rows, names, where)
        elif layout == "dltdv":
            file_t, frames, markers, info = _parse_dltdv(rows, names, camera, where)
        else:
            file_t, frames, markers, info = _parse_deeplabcut(
                rows, names, likelihood_threshold, where)
    except StopIteration:
        raise TrackFormatError(
            f"{where}: not a {layout!r} file.\n{_preview(rows)}\nThe layout means: "
            f"{LAYOUTS[layout]}"
        ) from None
    except (IndexError, KeyError) as exc:
        raise TrackFormatError(
            f"{where}: cannot read it as {layout!r} ({exc!r}).\n{_preview(rows)}\n"
            f"The layout means: {LAYOUTS[layout]}"
        ) from None
    if not markers:
        raise TrackFormatError(f"{where}: no markers found in the {layout!r} layout")
    n = next(iter(markers.values())).shape[0]
    if n == 0:
        raise TrackFormatError(f"{where}: no data rows after the header")
    if n == 1:
        # one position has no time step: no rate, velocity or alignment to compute
        raise TrackFormatError(f"{where}: 1 data row read; a track needs at least 2 samples")

    # ---- time
    if frame_rate is not None:
        fr = _parse_rate(frame_rate)
        if frames is None:
            frames = np.arange(n)
        times = frames / fr
        time_txt = f"frame / {fr:g} Hz"
    elif file_t is not None:
        times = file_t
        if not np.all(np.isfinite(times)):
            i = int(np.flatnonzero(~np.isfinite(times))[0])
            raise TrackFormatError(f"{where}: data row {i + 1} has no time value")
        time_txt = "time column" + (f" {info['time_column']!r}" if info.get("time_column")
                                    is not None else "")
        fr = None
    else:
        raise TrackFormatError(
            f"{where}: no time information in the {layout!r} layout; pass frame_rate= (frames "
            "per second; rows are frames) or time_column= (a column in s)"
        )
    if times.size > 1 and np.any(np.diff(times) <= 0):
        i = int(np.flatnonzero(np.diff(times) <= 0)[0])
        raise TrackFormatError(
            f"{where}: times are not strictly increasing at data row {i + 2} "
            f"(t={float(times[i + 1])} after t={float(times[i])})"
        )

    # ---- unit
    default_unit = "m" if layout == "tracker" else "px"
    unit_in = unit or default_unit
    if unit_in == "px":
        factor, out_unit = None, "px"
    else:
        if unit_in not in UNITS or UNITS[unit_in][1] != "m":
            raise UnitError(f"unit: {unit_in!r} is not 'px' or a length unit such as m, mm, cm")
        factor, out_unit = UNITS[unit_in][0], "m"
        markers = {k: v * factor for k, v in markers.items()}
    if y_axis is None:
        y_axis = "up" if (layout in ("dltdv", "tracker") or out_unit == "m") else "down"
    elif y_axis not in ("up", "down"):
        raise ValueError(f"y_axis must be 'up' or 'down', got {y_axis!r}")

    source = {
        "path": str(path), "layout": layout, "detected": reason, "delimiter": delimiter,
        "time": time_txt, "frame_rate": fr, "unit_in_file": unit_in, "y_axis": y_axis,
        **{k: v for k, v in info.items() if v is not None},
    }
    if layout == "tracker" and unit is None:
        source["unit_note"] = ("Tracker exports carry no unit; assumed m (pass unit='px', "
                               "'cm', ... if the Tracker scale was not set in metres)")
    return MarkerTracks(times, markers, out_unit, source, frames)


# --------------------------------------------------------------------------------------------
# Calibration
# --------------------------------------------------------------------------------------------


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _plain(spec):
    """``spec`` for a message: numpy numbers as plain ones (not ``np.float64(0.5)``)."""
    if isinstance(spec, np.ndarray):
        return spec.tolist()
    if isinstance(spec, list):
        return [_plain(x) for x in spec]
    if isinstance(spec, tuple):
        return tuple(_plain(x) for x in spec)
    return spec.item() if isinstance(spec, np.generic) else spec


def _direction(spec, tracks: MarkerTracks | None, what: str) -> np.ndarray:
    """A direction in source coordinates from a vector or a (from, to) marker pair."""
    if (isinstance(spec, Sequence) and len(spec) == 2 and all(isinstance(s, str) for s in spec)):
        if tracks is None:
            raise ValueError(f"{what}={spec!r} names markers, so tracks are needed")
        d = tracks[spec[1]] - tracks[spec[0]]
        d = d[np.all(np.isfinite(d), axis=1)]
        if not d.size:
            raise ValueError(f"{what}: markers {spec!r} are never both present")
        # circular median of the directions: robust, and unchanged in meaning by a rotation
        ang = np.arctan2(d[:, 1], d[:, 0])
        mean = math.atan2(np.mean(np.sin(ang)), np.mean(np.cos(ang)))
        med = mean + float(np.median(np.angle(np.exp(1j * (ang - mean)))))
        v = np.array([math.cos(med), math.sin(med)])
    else:
        v = np.asarray(spec, dtype=float)
        if v.shape != (2,):
            raise ValueError(f"{what} must be a 2-vector or a pair of marker names, "
                             f"got {_plain(spec)!r}")
    if not np.all(np.isfinite(v)) or np.hypot(*v) == 0:
        raise ValueError(f"{what}: the direction {v.tolist()} is undefined")
    return v


@dataclass(frozen=True)
class Calibration:
    """A similarity transform from tracked coordinates (px, or m) to world metres.

    ``world = scale * R(rotation) @ F @ p + translation`` where ``p = (u, v)`` is a point in
    the tracks' coordinates, ``F = diag(1, -1)`` if ``flip_y`` (image y axis pointing down)
    else the identity, and ``R`` the counter-clockwise rotation by ``rotation`` in the y-up
    frame.  World axes: x to the right, y up, metres.  The transform is invertible
    (:meth:`to_source`, :meth:`invert`).

    Parameters
    ----------
    scale : float
        Metres per source unit (m/px for pixel data).
    rotation : float
        rad, counter-clockwise, applied after the flip.
    translation : (float, float)
        m, added last: the world position of the source origin.
    flip_y : bool
        Mirror the y axis first (image y down -> world y up).
    source_unit : {"px", "m"}
        Unit of the tracks this applies to.
    description : str
        How the calibration was obtained (shown by ``str``).
    residual_rms : float
        Fit residual in m (reference points), NaN if not applicable.

    Examples
    --------
    Two reference points, 100 px apart along the image x axis, are 0.5 m apart in the world:

    >>> cal = Calibration.from_reference_points([[0, 0], [100, 0]], [[1.0, 2.0], [1.5, 2.0]])
    >>> cal.scale, cal.to_world([[100, 10]]).round(6).tolist()   # y flipped: +10 px is down
    (0.005, [[1.5, 1.95]])
    >>> cal.to_source(cal.to_world([[3.0, 4.0]])).round(9).tolist()
    [[3.0, 4.0]]
    """

    scale: float
    rotation: float = 0.0
    translation: tuple[float, float] = (0.0, 0.0)
    flip_y: bool = True
    source_unit: str = "px"
    description: str = ""
    residual_rms: float = math.nan

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale must be positive and finite, got {self.scale}")
        if self.source_unit not in ("px", "m"):
            raise ValueError(f"source_unit must be 'px' or 'm', got {self.source_unit!r}")
        object.__setattr__(self, "translation", (float(self.translation[0]),
                                                 float(self.translation[1])))

    # ---- the transform ----------------------------------------------------------------------
    @property
    def matrix(self) -> np.ndarray:
        """3x3 homogeneous matrix: ``[world, 1] = M @ [u, v, 1]``."""
        m = np.eye(3)
        f = np.diag([1.0, -1.0 if self.flip_y else 1.0])
        m[:2, :2] = self.scale * _rot(self.rotation) @ f
        m[:2, 2] = self.translation
        return m

    def to_world(self, points) -> np.ndarray:
        """Map points ``(..., 2)`` in source units to world metres."""
        p = np.asarray(points, dtype=float)
        m = self.matrix
        return p @ m[:2, :2].T + m[:2, 2]

    def to_source(self, points) -> np.ndarray:
        """Map world points ``(..., 2)`` in m back to source units (inverse of to_world)."""
        w = np.asarray(points, dtype=float)
        m = self.matrix
        return (w - m[:2, 2]) @ np.linalg.inv(m[:2, :2]).T

    def apply(self, tracks: MarkerTracks) -> MarkerTracks:
        """The tracks in world metres (unit ``"m"``); the calibration goes into ``source``."""
        if tracks.unit != self.source_unit:
            raise ValueError(
                f"this calibration maps {self.source_unit!r} data, the tracks are in "
                f"{tracks.unit!r}"
            )
        src = dict(tracks.source, calibration=str(self), y_axis="up")
        return MarkerTracks(tracks.times, {n: self.to_world(xy) for n, xy in
                                           tracks.markers.items()}, "m", src, tracks.frames)

    def invert(self, tracks: MarkerTracks) -> MarkerTracks:
        """World tracks (m) back in source units: ``cal.invert(cal.apply(t))`` equals ``t``."""
        if tracks.unit != "m":
            raise ValueError(f"invert expects tracks in 'm', got {tracks.unit!r}")
        src = dict(tracks.source)
        src.pop("calibration", None)
        if self.source_unit == "px":
            src["y_axis"] = "down" if self.flip_y else "up"
        return MarkerTracks(tracks.times, {n: self.to_source(xy) for n, xy in
                                           tracks.markers.items()}, self.source_unit, src,
                            tracks.frames)

    def __str__(self) -> str:
        tx, ty = self.translation
        txt = (f"Calibration: {self.scale:.6g} m/{self.source_unit}, rotation "
               f"{math.degrees(self.rotation):.4g} deg, translation ({tx:.6g}, {ty:.6g}) m, "
               f"{'y flipped (image y down)' if self.flip_y else 'y not flipped'}")
        if math.isfinite(self.residual_rms):
            txt += f", fit residual {self.residual_rms:.3g} m rms"
        return txt + (f"\n  {self.description}" if self.description else "")

    # ---- constructors -----------------------------------------------------------------------
    @classmethod
    def from_scale(
        cls,
        scale: float | str,
        tracks: MarkerTracks | None = None,
        *,
        flip_y: bool | None = None,
        origin_marker: str | None = None,
        origin: Sequence[float] | None = None,
        x_direction=None,
        gravity=None,
        rotation: float | str | None = None,
        source_unit: str | None = None,
        description: str = "",
    ) -> Calibration:
        """A calibration from a known scale (metres per source unit) plus frame options.

        Parameters
        ----------
        scale : float or str
            m per px (e.g. ``0.001`` or ``"1 mm"`` per pixel).
        tracks : MarkerTracks, optional
            Needed for marker-based options; also gives ``source_unit`` and the default of
            ``flip_y``.
        flip_y : bool, optional
            Default: True for pixel data whose ``source["y_axis"]`` is "down" (the default
            for pixels), False otherwise.
        origin_marker : str, optional
            This marker's median position becomes the world origin (e.g. a fixed pivot).
        origin : (u, v), optional
            A point in source coordinates that becomes the world origin.
        x_direction : (u, v) or (marker_from, marker_to), optional
            Rotate so this source direction (or the circular median of the direction
            from the first marker to the second) is world +x.
        gravity : (u, v) or (marker_from, marker_to), optional
            Rotate so this source direction is world −y (e.g. ``(0, 1)`` in an upright
            image with y down, or a plumb line from its suspension to the bob).
        rotation : float or str, optional
            An explicit rotation in rad (or ``"3 deg"``).  At most one of ``x_direction``,
            ``gravity`` and ``rotation``.
        source_unit : {"px", "m"}, optional
            Default ``tracks.unit`` or "px".
        description : str
            Prefix for the description.
        """
        s = parse_quantity(scale, "m", name="scale")
        unit = source_unit or (tracks.unit if tracks is not None else "px")
        if flip_y is None:
            flip_y = unit == "px" and (tracks is None or
                                       tracks.source.get("y_axis", "down") == "down")
        f = np.diag([1.0, -1.0 if flip_y else 1.0])
        n_rot = sum(o is not None for o in (x_direction, gravity, rotation))
        if n_rot > 1:
            raise ValueError("give at most one of x_direction, gravity and rotation")
        notes = [description] if description else []
        theta = 0.0
        if rotation is not None:
            theta = parse_quantity(rotation, "rad", name="rotation")
            notes.append(f"rotation given ({math.degrees(theta):.4g} deg)")
        elif x_direction is not None:
            d = f @ _direction(x_direction, tracks, "x_direction")
            theta = -math.atan2(d[1], d[0])
            notes.append(f"rotated so {_plain(x_direction)!r} is +x")
        elif gravity is not None:
            g = f @ _direction(gravity, tracks, "gravity")
            theta = -math.pi / 2 - math.atan2(g[1], g[0])
            notes.append(f"rotated so gravity {_plain(gravity)!r} is -y")
        theta = math.remainder(theta, 2 * math.pi)
        if origin_marker is not None and origin is not None:
            raise ValueError("give origin_marker or origin, not both")
        lin = s * _rot(theta) @ f
        t = np.zeros(2)
        if origin_marker is not None:
            if tracks is None:
                raise ValueError("origin_marker needs the tracks")
            p0 = np.nanmedian(tracks[origin_marker], axis=0)
            if not np.all(np.isfinite(p0)):
                raise ValueError(f"origin_marker {origin_marker!r} has no valid positions")
            t = -lin @ p0
            notes.append(f"origin at the median of {origin_marker!r} "
                         f"({p0[0]:.6g}, {p0[1]:.6g}) {unit}")
        elif origin is not None:
            p0 = np.asarray(origin, dtype=float)
            t = -lin @ p0
            notes.append(f"origin at ({p0[0]:.6g}, {p0[1]:.6g}) {unit}")
        return cls(s, theta, (t[0], t[1]), bool(flip_y), unit, "; ".join(notes))

    @classmethod
    def from_known_length(
        cls,
        tracks: MarkerTracks,
        marker_a: str,
        marker_b: str,
        length: float | str,
        frame: int | None = None,
        **options,
    ) -> Calibration:
        """Scale from two markers a known distance apart (e.g. the ends of a rigid link).

        Parameters
        ----------
        tracks : MarkerTracks
            Tracked data (px).
        marker_a, marker_b : str
            The two markers.
        length : float or str
            Their true distance, m or a quantity (``"0.1 m"``, ``"100 mm"``).
        frame : int, optional
            Use the distance in this sample (0-based row) only; default the median distance
            over all frames where both are present (robust to outliers and to tilt out of
            the image plane in some frames).
        **options
            ``flip_y``, ``origin_marker``, ``origin``, ``x_direction``, ``gravity``,
            ``rotation`` as in :meth:`from_scale`.

        Examples
        --------
        >>> t = MarkerTracks([0, 1], {"a": [[0, 0], [0, 0]], "b": [[200, 0], [0, 202]]})
        >>> round(Calibration.from_known_length(t, "a", "b", "100 mm").scale * 201, 12)
        0.1
        """
        length_m = parse_quantity(length, "m", name="length")
        d = np.hypot(*(tracks[marker_b] - tracks[marker_a]).T)
        if frame is None:
            ok = np.isfinite(d)
            if not ok.any():
                raise ValueError(f"markers {marker_a!r} and {marker_b!r} are never both present")
            dist = float(np.median(d[ok]))
            how = f"median over {int(ok.sum())} frames"
        else:
            dist = float(d[frame])
            if not math.isfinite(dist):
                raise ValueError(f"markers {marker_a!r}/{marker_b!r} missing in row {frame}")
            how = f"row {frame}"
        if dist <= 0:
            raise ValueError(f"markers {marker_a!r} and {marker_b!r} coincide")
        desc = (f"scale from |{marker_a}-{marker_b}| = {length_m:.6g} m = {dist:.6g} "
                f"{tracks.unit} ({how})")
        return cls.from_scale(length_m / dist, tracks, description=desc, **options)

    @classmethod
    def from_reference_points(
        cls,
        pixel_points,
        world_points,
        *,
        flip_y: bool = True,
        source_unit: str = "px",
    ) -> Calibration:
        """Scale, rotation and translation from points known in both frames.

        Two points determine the transform exactly; more are fitted by least squares (the
        residual is in ``residual_rms``).

        Parameters
        ----------
        pixel_points : array_like, shape (k, 2)
            Points in source coordinates.
        world_points : array_like, shape (k, 2)
            The same points in world metres (x right, y up).
        flip_y : bool
            True (default) for image coordinates with y down.
        source_unit : {"px", "m"}
        """
        p = np.asarray(pixel_points, dtype=float)
        w = np.asarray(world_points, dtype=float)
        if p.shape != w.shape or p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
            raise ValueError("need matching (k, 2) arrays of at least two points")
        q = p.copy()
        if flip_y:
            q[:, 1] *= -1
        zq = q[:, 0] + 1j * q[:, 1]
        zw = w[:, 0] + 1j * w[:, 1]
        dq, dw = zq - zq.mean(), zw - zw.mean()
        den = float(np.sum(np.abs(dq) ** 2))
        if den == 0:
            raise ValueError("the reference points coincide")
        a = np.sum(dw * np.conj(dq)) / den  # scale * exp(i rotation)
        b = zw.mean() - a * zq.mean()
        res = zw - (a * zq + b)
        rms = float(np.sqrt(np.mean(np.abs(res) ** 2))) if p.shape[0] > 2 else math.nan
        return cls(float(abs(a)), float(np.angle(a)), (b.real, b.imag), flip_y, source_unit,
                   f"from {p.shape[0]} reference points", rms)


# --------------------------------------------------------------------------------------------
# Quality
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Gap:
    """A run of ``n_frames`` missing points of one marker.

    ``start_index`` is the row in the tracks; ``start_frame``/``end_frame`` the frame numbers
    and ``t_start``/``t_end`` the times of the first and the last missing sample.
    """

    marker: str
    start_index: int
    n_frames: int
    start_frame: int
    end_frame: int
    t_start: float
    t_end: float


@dataclass(frozen=True)
class TimeGap:
    """A time step longer than usual: dropped frames between two samples."""

    after_index: int
    t_before: float
    t_after: float
    missing_frames: int


@dataclass(frozen=True)
class Outlier:
    """A point that departs from its neighbours by ``size`` (source units)."""

    marker: str
    index: int
    frame: int
    t: float
    size: float
    score: float
    kind: str


@dataclass(frozen=True)
class FixedMarkerStats:
    """Scatter of a marker that should not move (source units)."""

    marker: str
    median: tuple[float, float]
    sd: tuple[float, float]
    rms: float
    p95: float
    max: float
    n: int


@dataclass(frozen=True)
class RigidPairStats:
    """Length of a segment that should be rigid (source units; drift per s)."""

    a: str
    b: str
    n: int
    mean: float
    sd: float
    min: float
    max: float
    drift_rate: float
    drift: float


@dataclass
class QualityReport:
    """Result of :func:`assess`; ``str(report)`` is a readable summary."""

    unit: str
    n_frames: int
    duration: float
    dt: float
    markers: list[str]
    missing: dict[str, int]
    time_gaps: list[TimeGap]
    gaps: list[Gap]
    outliers: list[Outlier]
    fixed: dict[str, FixedMarkerStats]
    rigid: dict[tuple[str, str], RigidPairStats]
    settings: dict

    def gap_table(self) -> pd.DataFrame:
        """Gaps as a DataFrame."""
        return pd.DataFrame([dataclasses.asdict(g) for g in self.gaps],
                            columns=[f.name for f in dataclasses.fields(Gap)])

    def outlier_table(self) -> pd.DataFrame:
        """Outliers as a DataFrame."""
        return pd.DataFrame([dataclasses.asdict(o) for o in self.outliers],
                            columns=[f.name for f in dataclasses.fields(Outlier)])

    def to_dict(self) -> dict:
        """JSON-friendly summary."""
        return {
            "unit": self.unit, "n_frames": self.n_frames, "duration_s": self.duration,
            "dt_s": self.dt, "missing": self.missing,
            "time_gaps": [dataclasses.asdict(g) for g in self.time_gaps],
            "gaps": [dataclasses.asdict(g) for g in self.gaps],
            "outliers": [dataclasses.asdict(o) for o in self.outliers],
            "fixed": {k: dataclasses.asdict(v) for k, v in self.fixed.items()},
            "rigid": {f"{a}-{b}": dataclasses.asdict(v) for (a, b), v in self.rigid.items()},
            "settings": self.settings,
        }

    def __str__(self) -> str:
        u = self.unit
        fr = 1.0 / self.dt if self.dt > 0 else math.nan
        out = [f"Track quality: {self.n_frames} frames, {self.duration:.4g} s at {fr:.4g} Hz, "
               f"{len(self.markers)} markers, unit {u}"]
        miss = ", ".join(f"{m} {k} ({100 * k / max(self.n_frames, 1):.1f} %)"
                         for m, k in self.missing.items())
        out.append(f"Missing points: {miss}")
        if self.time_gaps:
            out.append(f"Time gaps (dropped frames): {len(self.time_gaps)}")
            for g in self.time_gaps[:10]:
                out.append(f"  after t={g.t_before:.6g} s: {g.missing_frames} frame(s) missing "
                           f"(next sample at {g.t_after:.6g} s)")
        else:
            out.append("Time gaps (dropped frames): none")
        out.append(f"Gaps (runs of missing points): {len(self.gaps)}"
                   + ("" if self.gaps else " - none"))
        for g in sorted(self.gaps, key=lambda g: -g.n_frames)[:10]:
            where = (" at the start" if g.start_index == 0 else
                     " at the end" if g.start_index + g.n_frames == self.n_frames else "")
            out.append(f"  {g.marker}: frames {g.start_frame}-{g.end_frame} ({g.n_frames} "
                       f"frame{'s' if g.n_frames > 1 else ''}, t {g.t_start:.6g}.."
                       f"{g.t_end:.6g} s){where}")
        if len(self.gaps) > 10:
            out.append(f"  ... {len(self.gaps) - 10} more (gap_table())")
        s = self.settings
        out.append(f"Outliers ({s['method']}, > {s['n_sigma']:g} robust sd): {len(self.outliers)}"
                   + ("" if self.outliers else " - none"))
        for o in sorted(self.outliers, key=lambda o: -o.size)[:10]:
            out.append(f"  {o.marker}: frame {o.frame} (t={o.t:.6g} s), {o.size:.3g} {u} "
                       f"({o.score:.1f} sd)")
        if len(self.outliers) > 10:
            out.append(f"  ... {len(self.outliers) - 10} more (outlier_table())")
        for f in self.fixed.values():
            out.append(
                f"Fixed marker {f.marker}: median ({f.median[0]:.6g}, {f.median[1]:.6g}) {u}, "
                f"sd x {f.sd[0]:.3g}, sd y {f.sd[1]:.3g}, rms {f.rms:.3g}, p95 {f.p95:.3g}, "
                f"max {f.max:.3g} {u}"
            )
        for r in self.rigid.values():
            rel = 100 * r.sd / r.mean if r.mean else math.nan
            out.append(
                f"Rigid {r.a}-{r.b}: mean {r.mean:.6g} {u}, sd {r.sd:.3g} ({rel:.2g} %), "
                f"range {r.min:.6g}..{r.max:.6g}, drift {r.drift_rate:+.3g} {u}/s "
                f"({r.drift:+.3g} {u} over the record), n={r.n}"
            )
        return "\n".join(out)


def _resolution(values: np.ndarray) -> float:
    """Smallest step between distinct values (1 for integer pixels; ~0 for float data)."""
    v = values[np.isfinite(values)]
    if v.size > 20000:
        v = v[:: v.size // 20000 + 1]
    u = np.unique(v)
    d = np.diff(u)
    d = d[d > 0]
    return float(d.min()) if d.size else 0.0


def _loo_residual(x: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """Leave-one-out residual ``x_i - x̂_i`` with x̂ the cubic through frames i±1, i±2.

    ``x̂_i = (-x[i-2] + 4 x[i-1] + 4 x[i+1] - x[i+2]) / 6`` is exact for cubics; NaN where a
    neighbour is missing or a time break (``breaks[j]`` True between j-1 and j) is spanned.
    """
    n = x.shape[0]
    r = np.full(x.shape, np.nan)
    if n < 5:
        return r
    pred = (-x[:-4] + 4 * x[1:-3] + 4 * x[3:-1] - x[4:]) / 6.0
    r[2:-2] = x[2:-2] - pred
    if breaks.any():
        bad = np.zeros(n, dtype=bool)
        for j in np.flatnonzero(breaks):
            bad[max(j - 2, 0):j + 2] = True
        r[bad] = np.nan
    return r


def _spike_outliers(xy, breaks, n_sigma, min_size, max_passes=50):
    """Iterative leave-one-out spike detection; returns [(index, size, score)]."""
    x = xy.copy()
    found = []
    sigma = None
    for _ in range(max_passes):
        r = _loo_residual(x, breaks)
        rn = np.hypot(r[:, 0], r[:, 1])
        if sigma is None:
            ok = np.isfinite(rn)
            if ok.sum() < 5:
                return found, math.nan
            sigma = float(np.median(rn[ok]) / math.sqrt(2 * math.log(2)))
            # the per-axis residual sd in a 2-D Rayleigh sense
        thr = max(n_sigma * sigma, min_size)
        z = np.where(np.isfinite(rn), rn, 0.0)
        cand = np.flatnonzero(z > thr)
        if not cand.size:
            break
        # non-maximum suppression within +-2 frames: a spike also disturbs its neighbours
        keep = []
        for i in cand:
            lo, hi = max(i - 2, 0), min(i + 3, len(z))
            if z[i] >= z[lo:hi].max():
                keep.append(i)
        for i in keep:
            found.append((int(i), float(rn[i]), float(rn[i] / sigma) if sigma > 0 else math.inf))
            x[i] = x[i] - r[i]  # replace by the prediction so neighbours are judged fairly
    return found, sigma


def _hampel_outliers(xy, window, n_sigma, min_size):
    """Classical Hampel filter on each coordinate.

    For frame i: ``med_i`` = median of the ``2 * window + 1`` frames centred on i,
    ``MAD_i`` = median of ``|x_j - med_i|`` over the same frames, floored at the median
    MAD of the record; flagged if ``|x_i - med_i| > max(n_sigma * 1.4826 * MAD_i,
    min_size)`` for x or y.  Windows with a missing point, and the first and last
    ``window`` frames, are not tested.
    """
    from numpy.lib.stride_tricks import sliding_window_view

    n = xy.shape[0]
    w = 2 * window + 1
    if n < w:
        return []
    win = sliding_window_view(xy, w, axis=0)  # (n - w + 1, 2, w)
    med = np.median(win, axis=2)
    mad = np.median(np.abs(win - med[:, :, None]), axis=2)
    dev = xy[window:n - window] - med
    # a MAD of a few samples is itself noisy (and 0 for repeated integer pixels): the
    # median of the local MADs over the record is a floor
    floor = np.nanmedian(mad, axis=0) if np.isfinite(mad).any() else np.zeros(2)
    sig = 1.4826 * np.maximum(mad, floor)
    with np.errstate(invalid="ignore", divide="ignore"):
        flag = np.any(np.abs(dev) > np.maximum(n_sigma * sig, min_size), axis=1)
        ratio = np.abs(dev) / np.where(sig > 0, sig, np.nan)
    score = np.fmax(ratio[:, 0], ratio[:, 1])
    size = np.hypot(dev[:, 0], dev[:, 1])
    return [(int(i + window), float(size[i]), float(score[i]) if np.isfinite(score[i])
             else math.inf) for i in np.flatnonzero(flag)]


def assess(
    tracks: MarkerTracks,
    rigid_pairs: Iterable[tuple[str, str]] | None = None,
    *,
    fixed: Iterable[str] | None = None,
    method: str = "acceleration",
    n_sigma: float = 6.0,
    window: int = 3,
    min_size: float | None = None,
    max_dt_factor: float = 1.5,
) -> QualityReport:
    """Check tracks for gaps, outliers, jitter of fixed markers and non-rigid links.

    Parameters
    ----------
    tracks : MarkerTracks
    rigid_pairs : iterable of (str, str), optional
        Marker pairs on one rigid body: their distance should be constant.  Reported: mean,
        sd, min, max and drift (least-squares slope of length over time, per s, and times
        the duration).
    fixed : iterable of str, optional
        Markers that should not move (a pivot).  Default: detected, markers whose 99th
        percentile distance from their median position is under 2 % of the extent of all
        markers.  Pass ``()`` for none.  Reported: sd per axis, rms, 95th percentile and
        maximum distance from the median.
    method : {"acceleration", "position"}
        Outlier test.  "acceleration" (default): each point is compared with the cubic
        through its two neighbours on each side (``x̂_i = (-x[i-2] + 4x[i-1] + 4x[i+1] -
        x[i+2]) / 6``, a jerk-free prediction, so smooth fast motion is not penalised); the
        2-D residual is scored against its robust scale (the median residual converted to a
        Gaussian sd); points above ``n_sigma`` are flagged, replaced by the prediction and
        the test repeated, so a spike is reported once, at its own frame.  Frames within two
        of a gap or an end are not tested.  "position": the classical Hampel filter, rolling
        median and MAD of each coordinate over ``2 * window + 1`` frames (the MAD floored at
        its median over the record); suits slow or fixed markers (fast motion inflates its
        MAD, turning points bias its median).
    n_sigma : float
        Threshold in robust sd (default 6: about 1e-8 false alarms per point for Gaussian
        noise).
    window : int
        Half window of the "position" method, frames.
    min_size : float, optional
        Smallest reportable outlier, source units.  Default three times the resolution of
        the data (3 px for integer pixels), so quantisation is not reported.
    max_dt_factor : float
        A time step above this many median steps is a time gap (dropped frames).

    Returns
    -------
    QualityReport

    Examples
    --------
    >>> t = np.arange(200) / 100.0
    >>> xy = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])
    >>> xy[50] += [30.0, 0.0]; xy[120:125] = np.nan
    >>> rep = assess(MarkerTracks(t, {"m": xy}), fixed=())
    >>> [(o.frame, round(o.size)) for o in rep.outliers], [(g.start_frame, g.n_frames)
    ...                                                     for g in rep.gaps]
    ([(50, 30)], [(120, 5)])
    """
    if method not in ("acceleration", "position"):
        raise ValueError(f"method must be 'acceleration' or 'position', got {method!r}")
    t = tracks.times
    n = tracks.n_frames
    dt = tracks.dt if n > 1 else math.nan
    steps = np.diff(t)
    breaks = np.zeros(n, dtype=bool)
    time_gaps = []
    if n > 1:
        breaks[1:] = steps > max_dt_factor * dt
        for j in np.flatnonzero(breaks):
            time_gaps.append(TimeGap(int(j - 1), float(t[j - 1]), float(t[j]),
                                     int(round((t[j] - t[j - 1]) / dt)) - 1))
    gaps: list[Gap] = []
    missing: dict[str, int] = {}
    outliers: list[Outlier] = []
    scales: dict[str, float] = {}
    all_xy = np.concatenate([xy for xy in tracks.markers.values()]) if tracks.markers else \
        np.zeros((0, 2))
    finite = all_xy[np.isfinite(all_xy[:, 0])]
    extent = float(np.hypot(*(finite.max(axis=0) - finite.min(axis=0)))) if finite.size else 0.0
    if min_size is None:
        # quantisation, and a floor far below any real tracking error for noise-free data
        min_size = max(3.0 * _resolution(all_xy.ravel()), 1e-6 * extent)
    for name, xy in tracks.markers.items():
        bad = ~np.isfinite(xy[:, 0])
        missing[name] = int(bad.sum())
        for a, b in _true_runs(bad):
            gaps.append(Gap(name, a, b - a, int(tracks.frames[a]), int(tracks.frames[b - 1]),
                            float(t[a]), float(t[b - 1])))
        if method == "acceleration":
            found, scales[name] = _spike_outliers(xy, breaks, n_sigma, min_size)
        else:
            found = _hampel_outliers(xy, window, n_sigma, min_size)
        outliers.extend(Outlier(name, i, int(tracks.frames[i]), float(t[i]), size, score, method)
                        for i, size, score in found)
    outliers.sort(key=lambda o: (o.index, o.marker))

    # fixed markers
    if fixed is None:
        fixed = []
        for name, xy in tracks.markers.items():
            ok = np.isfinite(xy[:, 0])
            if ok.sum() < 2 or extent == 0:
                continue
            r = np.hypot(*(xy[ok] - np.median(xy[ok], axis=0)).T)
            if np.percentile(r, 99) < 0.02 * extent:
                fixed.append(name)
        fixed_auto = True
    else:
        fixed = tracks._check_names(fixed)
        fixed_auto = False
    fixed_stats = {}
    for name in fixed:
        xy = tracks[name]
        ok = np.isfinite(xy[:, 0])
        if not ok.any():
            continue
        med = np.median(xy[ok], axis=0)
        r = np.hypot(*(xy[ok] - med).T)
        sd = np.std(xy[ok], axis=0, ddof=1) if ok.sum() > 1 else np.zeros(2)
        fixed_stats[name] = FixedMarkerStats(
            name, (float(med[0]), float(med[1])), (float(sd[0]), float(sd[1])),
            float(np.sqrt(np.mean(r**2))), float(np.percentile(r, 95)), float(r.max()),
            int(ok.sum()))

    rigid = {}
    for a, b in rigid_pairs or ():
        tracks._check_names([a, b])
        d = np.hypot(*(tracks[b] - tracks[a]).T)
        ok = np.isfinite(d)
        if ok.sum() < 2:
            rigid[(a, b)] = RigidPairStats(a, b, int(ok.sum()), *([math.nan] * 6))
            continue
        slope = float(np.polyfit(t[ok], d[ok], 1)[0])
        rigid[(a, b)] = RigidPairStats(
            a, b, int(ok.sum()), float(d[ok].mean()), float(d[ok].std(ddof=1)),
            float(d[ok].min()), float(d[ok].max()), slope, slope * tracks.duration)

    settings = {"method": method, "n_sigma": n_sigma, "min_size": min_size,
                "window": window if method == "position" else None,
                "robust_sd": scales, "fixed_detected": fixed_auto,
                "max_dt_factor": max_dt_factor}
    return QualityReport(tracks.unit, n, tracks.duration, dt, tracks.names, missing,
                         time_gaps, gaps, outliers, fixed_stats, rigid, settings)


# --------------------------------------------------------------------------------------------
# Derived signals
# --------------------------------------------------------------------------------------------


def _unwrap_nan(a: np.ndarray) -> np.ndarray:
    out = np.full_like(a, np.nan)
    ok = np.isfinite(a)
    if ok.any():
        out[ok] = np.unwrap(a[ok])
    return out


def orientation(
    tracks: MarkerTracks, marker_from: str, marker_to: str, *, unwrap: bool = True,
) -> np.ndarray:
    """Angle of the segment ``marker_from -> marker_to`` over time, rad.

    ``atan2(dy, dx)`` in the tracks' own axes: counter-clockwise from +x for world (y-up)
    data.  For raw pixel data with y down the angle runs clockwise on screen; calibrate
    first for world angles.  Unwrapped (continuous, may leave (-pi, pi]) over the present
    samples; across a gap the smallest change is assumed.  ``NaN`` where a marker is
    missing.

    Examples
    --------
    >>> tr = MarkerTracks([0, 1, 2], {"a": [[0, 0]] * 3, "b": [[-1, 0.1], [-1, -0.1], [0, -1]]})
    >>> np.degrees(orientation(tr, "a", "b")).round(1).tolist()
    [174.3, 185.7, 270.0]
    """
    d = tracks[marker_to] - tracks[marker_from]
    a = np.arctan2(d[:, 1], d[:, 0])
    return _unwrap_nan(a) if unwrap else a


def savgol_derivative(
    values, dt: float, window: int = 11, polyorder: int = 3, deriv: int = 1,
) -> np.ndarray:
    """Savitzky-Golay derivative of uniformly sampled values, NaN-aware.

    At each sample a polynomial of degree ``polyorder`` is fitted by least squares to the
    ``window`` samples centred on it and its ``deriv``-th derivative taken
    (:func:`scipy.signal.savgol_filter`, ``mode="interp"`` at the ends of each run).  The
    result is therefore averaged over ``window * dt`` seconds: motion faster than that is
    smoothed away, and noise is amplified less than by finite differences.  Each
    contiguous run of finite values is filtered separately; runs shorter than ``window``
    give NaN.

    Parameters
    ----------
    values : array_like, shape (n,) or (n, k)
    dt : float
        Sample interval, s.
    window : int
        Odd number of samples, > ``polyorder`` (default 11: 27.5 ms at 400 frames/s).
    polyorder : int
    deriv : int
        1 velocity, 2 acceleration.
    """
    from scipy.signal import savgol_filter

    if window % 2 == 0 or window <= polyorder:
        raise ValueError(f"window must be odd and > polyorder ({polyorder}), got {window}")
    v = np.asarray(values, dtype=float)
    flat = v.ndim == 1
    v2 = v[:, None] if flat else v
    out = np.full(v2.shape, np.nan)
    ok = np.all(np.isfinite(v2), axis=1)
    for a, b in _true_runs(ok):
        if b - a >= window:
            out[a:b] = savgol_filter(v2[a:b], window, polyorder, deriv=deriv, delta=dt, axis=0,
                                     mode="interp")
    return out[:, 0] if flat else out


def velocity(
    tracks: MarkerTracks, marker: str | None = None, *, window: int = 11, polyorder: int = 3,
) -> np.ndarray | dict[str, np.ndarray]:
    """Marker velocity by a Savitzky-Golay derivative, source units per s.

    Parameters
    ----------
    tracks : MarkerTracks
        Uniformly sampled (resample first otherwise; time gaps raise).
    marker : str, optional
        One marker (returns an ``(n, 2)`` array); default all (returns a dict).
    window, polyorder
        See :func:`savgol_derivative`: the derivative is that of a degree-``polyorder``
        polynomial fitted over ``window`` frames (11 frames = 27.5 ms at 400 frames/s).

    Examples
    --------
    >>> t = np.arange(50) / 100.0
    >>> tr = MarkerTracks(t, {"m": np.column_stack([2.0 * t, t**2])}, unit="m")
    >>> velocity(tr, "m")[25].round(9).tolist()     # d/dt (2t, t^2) at t = 0.25
    [2.0, 0.5]
    """
    steps = np.diff(tracks.times)
    if steps.size and (steps.max() - steps.min()) > 1e-6 * tracks.dt + 1e-12:
        raise ValueError(
            "velocity needs uniformly sampled tracks (steps range "
            f"{steps.min():.6g}..{steps.max():.6g} s); resample() them first"
        )
    names = [marker] if marker is not None else tracks.names
    out = {n: savgol_derivative(tracks[n], tracks.dt, window, polyorder, 1) for n in names}
    return out[marker] if marker is not None else out
