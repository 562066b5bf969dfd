"""Time profiles for prescribed motions and applied loads.

A profile maps time ``t`` (s) to ``(value, d1, d2)``: the value and its first and second
time derivatives, in the SI unit of whatever it drives (rad for a prescribed crank angle,
m for a slider, N for a force...).  Profiles are frozen dataclasses; ``compile()`` turns
one into a flat float64 array (the *blob*) that the numba function :func:`profile_eval`
reads inside a compiled right-hand side without allocating.

``breakpoints`` lists the times where the profile is less smooth than elsewhere (where a
derivative jumps, or the second derivative may), so that an integrator can stop there
instead of stepping across.

Blob layout
-----------
``blob[0]`` is the kind code, the rest depends on it (counts stored as exact integers)::

    0 constant rate     [1] initial  [2] rate
    1 tabulated linear  [1] n  [2 : 2+n] times  [2+n : 2+2n] values
    2 tabulated cubic   [1] n  [2 : 2+n] times  [2+n : 2+2n] values  [2+2n : 2+3n] slopes
                        (the spline is stored as a piecewise cubic Hermite: its knot values
                        and knot slopes determine every piece exactly)
    3 smooth ramp       [1] initial  [2] rate  [3] ramp_time

Examples
--------
>>> crank = SmoothRamp(rate=2.0, ramp_time=0.5)
>>> blob = crank.compile()
>>> profile_eval(blob, 1.0)
(1.5, 2.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .jit import kernel

__all__ = [
    "Profile",
    "ConstantRate",
    "Tabulated",
    "SmoothRamp",
    "profile_eval",
    "CONSTANT_RATE",
    "TABULATED_LINEAR",
    "TABULATED_CUBIC",
    "SMOOTH_RAMP",
]

CONSTANT_RATE = 0
TABULATED_LINEAR = 1
TABULATED_CUBIC = 2
SMOOTH_RAMP = 3


# ======================================================================= numba core
@kernel
def _find_interval(blob, base, n, t):
    """Largest j in [0, n-2] with blob[base + j] <= t (the times are increasing)."""
    lo = 0
    hi = n - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if blob[base + mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    return lo


@kernel
def _tabulated_eval(blob, t, cubic):
    n = int(blob[1])
    times = 2
    values = 2 + n
    slopes = 2 + 2 * n
    t_first = blob[times]
    t_last = blob[times + n - 1]
    # Outside the table the end slope is held: a straight line, second derivative 0.  At
    # the end knots themselves the interpolant's one-sided values are returned.
    if t < t_first:
        if cubic:
            slope = blob[slopes]
        else:
            slope = (blob[values + 1] - blob[values]) / (blob[times + 1] - t_first)
        return blob[values] + slope * (t - t_first), slope, 0.0
    if t > t_last:
        if cubic:
            slope = blob[slopes + n - 1]
        else:
            slope = (blob[values + n - 1] - blob[values + n - 2]) / (t_last - blob[times + n - 2])
        return blob[values + n - 1] + slope * (t - t_last), slope, 0.0
    j = _find_interval(blob, times, n, t)
    t0 = blob[times + j]
    h = blob[times + j + 1] - t0
    y0 = blob[values + j]
    y1 = blob[values + j + 1]
    if not cubic:
        slope = (y1 - y0) / h
        return y0 + slope * (t - t0), slope, 0.0
    m0 = blob[slopes + j] * h
    m1 = blob[slopes + j + 1] * h
    r = (t - t0) / h
    r2 = r * r
    r3 = r2 * r
    value = (
        (2.0 * r3 - 3.0 * r2 + 1.0) * y0
        + (r3 - 2.0 * r2 + r) * m0
        + (3.0 * r2 - 2.0 * r3) * y1
        + (r3 - r2) * m1
    )
    d1 = (
        (6.0 * r2 - 6.0 * r) * (y0 - y1)
        + (3.0 * r2 - 4.0 * r + 1.0) * m0
        + (3.0 * r2 - 2.0 * r) * m1
    ) / h
    d2 = ((12.0 * r - 6.0) * (y0 - y1) + (6.0 * r - 4.0) * m0 + (6.0 * r - 2.0) * m1) / (h * h)
    return value, d1, d2


@kernel
def profile_eval(blob, t):
    """Value and first and second time derivatives of the compiled profile at time ``t``.

    Parameters
    ----------
    blob : ndarray of float64
        A compiled profile (``Profile.compile()``).
    t : float
        Time (s).

    Returns
    -------
    value, d1, d2 : float
    """
    code = int(blob[0])
    if code == CONSTANT_RATE:
        return blob[1] + blob[2] * t, blob[2], 0.0
    if code == SMOOTH_RAMP:
        initial = blob[1]
        rate = blob[2]
        ramp_time = blob[3]
        if t <= 0.0:
            return initial, 0.0, 0.0
        if t >= ramp_time:
            return initial + rate * (t - 0.5 * ramp_time), rate, 0.0
        x = t / ramp_time
        x2 = x * x
        # rate * S(x) with the quintic smootherstep S = 10x^3 - 15x^4 + 6x^5 (S' = S'' = 0 at
        # both ends), integrated: T * (x^6 - 3x^5 + 5/2 x^4).
        value = initial + rate * ramp_time * x2 * x2 * (2.5 + x * (x - 3.0))
        d1 = rate * x2 * x * (10.0 + x * (6.0 * x - 15.0))
        d2 = rate / ramp_time * 30.0 * x2 * (1.0 - x) * (1.0 - x)
        return value, d1, d2
    return _tabulated_eval(blob, t, code == TABULATED_CUBIC)


@kernel
def _profile_eval_many(blob, times, out):
    for k in range(times.size):
        value, d1, d2 = profile_eval(blob, times[k])
        out[k, 0] = value
        out[k, 1] = d1
        out[k, 2] = d2


# ======================================================================= Python classes
def _finite(name: str, value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number; got {number!r}")
    return number


class Profile:
    """Common interface: ``evaluate``, ``breakpoints`` and ``compile``."""

    def _build_blob(self) -> np.ndarray:
        raise NotImplementedError

    @cached_property
    def _blob(self) -> np.ndarray:
        # Private and never handed out: compile() returns a copy.
        return self._build_blob()

    def compile(self) -> np.ndarray:
        """The float64 blob read by :func:`profile_eval` (layout in the module docstring)."""
        return self._blob.copy()

    @property
    def breakpoints(self) -> np.ndarray:
        """Times (s) where the profile is less smooth (a derivative may jump)."""
        return np.empty(0)

    def evaluate(self, t: object) -> tuple[np.ndarray | float, ...]:
        """Value, first and second derivative at time(s) ``t``, each shaped like ``t``."""
        t_array = np.asarray(t, dtype=float)
        flat = np.ascontiguousarray(t_array.ravel())
        out = np.empty((flat.size, 3))
        _profile_eval_many(self._blob, flat, out)
        if t_array.ndim == 0:
            return float(out[0, 0]), float(out[0, 1]), float(out[0, 2])
        shape = t_array.shape
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


@dataclass(frozen=True)
class ConstantRate(Profile):
    """``value = initial + rate * t``.

    Parameters
    ----------
    rate : float
        Constant first derivative (unit of the value per s).
    initial : float
        Value at t = 0.

    Examples
    --------
    >>> ConstantRate(rate=3.0, initial=1.0).evaluate(2.0)
    (7.0, 3.0, 0.0)
    """

    rate: float
    initial: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", _finite("rate", self.rate))
        object.__setattr__(self, "initial", _finite("initial", self.initial))

    def _build_blob(self) -> np.ndarray:
        return np.array([CONSTANT_RATE, self.initial, self.rate], dtype=np.float64)


def _not_a_knot_slopes(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Knot slopes of the C2 cubic spline with not-a-knot ends (needs >= 4 points).

    Interior rows make the second derivative continuous; the first and last rows make the
    third derivative continuous at the second and second-to-last knots.  Bandwidth 2 on
    each side.
    """
    n = times.size
    h = np.diff(times)
    delta = np.diff(values) / h
    lower, upper = 2, 2
    banded = np.zeros((lower + upper + 1, n))
    rhs = np.empty(n)

    def put(row: int, col: int, coefficient: float) -> None:
        banded[upper + row - col, col] = coefficient

    # Row 0: y''' equal on intervals 0 and 1, i.e. (m0+m1-2d0)/h0^2 = (m1+m2-2d1)/h1^2.
    put(0, 0, h[1] ** 2)
    put(0, 1, h[1] ** 2 - h[0] ** 2)
    put(0, 2, -(h[0] ** 2))
    rhs[0] = 2.0 * (h[1] ** 2 * delta[0] - h[0] ** 2 * delta[1])
    for i in range(1, n - 1):
        put(i, i - 1, h[i])
        put(i, i, 2.0 * (h[i - 1] + h[i]))
        put(i, i + 1, h[i - 1])
        rhs[i] = 3.0 * (h[i] * delta[i - 1] + h[i - 1] * delta[i])
    a, b = h[-2], h[-1]
    put(n - 1, n - 3, b**2)
    put(n - 1, n - 2, b**2 - a**2)
    put(n - 1, n - 1, -(a**2))
    rhs[n - 1] = 2.0 * (b**2 * delta[-2] - a**2 * delta[-1])
    from scipy.linalg import solve_banded  # only cubic tables need it: keep import fast

    return solve_banded((lower, upper), banded, rhs)


@dataclass(frozen=True)
class Tabulated(Profile):
    """Profile interpolated through tabulated ``(times, values)``.

    ``kind="cubic"``: the C2 cubic spline with not-a-knot end conditions; value and
    derivatives are those of the piecewise cubic exactly.  ``kind="linear"``: piecewise
    linear, first derivative piecewise constant, second derivative 0.

    Outside ``[times[0], times[-1]]`` the end slope is held: the profile continues as a
    straight line (linear extrapolation), with second derivative 0.

    Parameters
    ----------
    times : sequence of float
        Strictly increasing times (s), at least 2 (4 for ``kind="cubic"``).
    values : sequence of float
        Values at ``times``, same length, finite.
    kind : {"cubic", "linear"}
        Interpolation law.

    Examples
    --------
    >>> ramp = Tabulated([0.0, 1.0, 3.0], [0.0, 2.0, 2.0], kind="linear")
    >>> ramp.evaluate(0.5), ramp.evaluate(4.0)
    ((1.0, 2.0, 0.0), (2.0, 0.0, 0.0))
    >>> cubic = Tabulated([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 8.0, 27.0])  # t**3 exactly
    >>> [round(x, 12) for x in cubic.evaluate(1.5)]
    [3.375, 6.75, 9.0]
    """

    times: tuple[float, ...]
    values: tuple[float, ...]
    kind: str = "cubic"

    def __post_init__(self) -> None:
        if self.kind not in ("cubic", "linear"):
            raise ValueError(f"kind must be 'cubic' or 'linear'; got {self.kind!r}")
        times = self._vector("times", self.times)
        values = self._vector("values", self.values)
        if values.size != times.size:
            raise ValueError(
                f"values must have one entry per time: {times.size} times but {values.size} values"
            )
        minimum = 4 if self.kind == "cubic" else 2
        if times.size < minimum:
            raise ValueError(
                f"times must hold at least {minimum} points for kind={self.kind!r}; "
                f"got {times.size}"
            )
        steps = np.diff(times)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ValueError(
                f"times must be strictly increasing; times[{i}] = {float(times[i])!r} is not "
                f"greater than times[{i - 1}] = {float(times[i - 1])!r}"
            )
        object.__setattr__(self, "times", tuple(times.tolist()))
        object.__setattr__(self, "values", tuple(values.tolist()))

    @staticmethod
    def _vector(name: str, value: object) -> np.ndarray:
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a 1-D sequence of finite numbers") from None
        if array.ndim != 1:
            raise ValueError(f"{name} must be 1-D; got an array of shape {array.shape}")
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            raise ValueError(f"{name} must be finite; {name}[{bad[0]}] = {float(array[bad[0]])!r}")
        return array

    @property
    def breakpoints(self) -> np.ndarray:
        """Times where a derivative may jump.

        Linear: the interior knots (the slope jumps; the held end slopes continue the end
        pieces smoothly).  Cubic: the first and last knots, where the spline's second
        derivative drops to the 0 of the straight extrapolation.
        """
        times = np.asarray(self.times)
        if self.kind == "linear":
            return times[1:-1].copy()
        return times[[0, -1]]

    def _build_blob(self) -> np.ndarray:
        times = np.asarray(self.times)
        values = np.asarray(self.values)
        n = float(times.size)
        if self.kind == "linear":
            return np.concatenate([[TABULATED_LINEAR, n], times, values])
        slopes = _not_a_knot_slopes(times, values)
        return np.concatenate([[TABULATED_CUBIC, n], times, values, slopes])


@dataclass(frozen=True)
class SmoothRamp(Profile):
    """Rate rising smoothly from 0 to ``rate`` over ``ramp_time``, constant after.

    The first derivative is ``rate * S(t / ramp_time)`` with the quintic smootherstep
    ``S(x) = 10x^3 - 15x^4 + 6x^5``, whose first and second derivatives vanish at both
    ends: value, first and second derivative (and the third) are continuous everywhere,
    so a machine driven by it starts from rest without a jerk spike.  Before ``t = 0`` the
    value is held at ``initial`` (at rest); after the ramp ``value = initial +
    rate * (t - ramp_time / 2)``.

    Parameters
    ----------
    rate : float
        Final rate (unit of the value per s).
    ramp_time : float
        Duration of the ramp (s), > 0.
    initial : float
        Value for t <= 0.

    Examples
    --------
    >>> SmoothRamp(rate=2.0, ramp_time=1.0).evaluate(0.5)
    (0.15625, 1.0, 3.75)
    """

    rate: float
    ramp_time: float
    initial: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", _finite("rate", self.rate))
        ramp_time = _finite("ramp_time", self.ramp_time)
        if ramp_time <= 0.0:
            raise ValueError(f"ramp_time must be a finite number > 0 (s); got {ramp_time!r}")
        object.__setattr__(self, "ramp_time", ramp_time)
        object.__setattr__(self, "initial", _finite("initial", self.initial))

    @property
    def breakpoints(self) -> np.ndarray:
        """Start and end of the ramp (the fourth derivative jumps there)."""
        return np.array([0.0, self.ramp_time])

    def _build_blob(self) -> np.ndarray:
        return np.array([SMOOTH_RAMP, self.initial, self.rate, self.ramp_time], dtype=np.float64)
