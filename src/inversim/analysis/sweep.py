"""Parameter sweeps: grids, explicit lists and random/LHS samples of an evaluator's inputs.

A sweep is a list of runs, each a set of parameter overrides (SI floats), evaluated through
any :class:`~inversim.analysis.evaluator.Evaluator` -- in-process, on local worker
processes or on a Dask cluster (see :mod:`inversim.analysis.execution`).

Specifications
--------------
:class:`Grid`
    Full factorial over named axes; the axes are kept (:meth:`SweepResult.to_xarray` gives
    an ``xarray.Dataset`` with the axes as dimensions).  Run order: C order, the first axis
    varies slowest (like ``itertools.product``).
:class:`ListSpec`
    An explicit list of override dicts (rows may name different parameters; a missing
    parameter takes the base/default value).
:class:`Sample`
    ``n`` random draws from independent distributions (:class:`Uniform`, :class:`Normal`,
    :class:`LogNormal`, each optionally truncated), by Latin hypercube sampling
    (:class:`scipy.stats.qmc.LatinHypercube`) or plain Monte Carlo, transformed by the
    inverse CDF.  Seeded and reproducible.

Results on disk, resuming
-------------------------
With ``out_dir``, :func:`run_sweep` writes

* ``manifest.json`` -- the specification (parameters, values, seed), the base overrides, the
  evaluator's fingerprint, the chunk size and a SHA-256 hash of all that;
* ``chunks/chunk-000012.parquet`` -- the rows of each chunk as soon as it finishes;
* ``results.parquet`` and ``results.csv`` (and ``results.nc`` for grids) at the end.

Every file is written atomically (temporary file in the same directory, then
:func:`os.replace`), so an interrupted sweep (Ctrl-C, a killed job) leaves only whole chunk
files.  Running it again with the same arguments and the same ``out_dir`` reads the finished
chunks and runs only the missing ones; the final table equals that of an uninterrupted run.
Other arguments with the same ``out_dir`` raise :class:`ValueError` (or pass
``overwrite=True``).

Text input
----------
:func:`parse_vary` reads the command-line forms ``"e_x=100mm:130mm:16"`` (16 points,
:func:`numpy.linspace`), ``"v_g=0.3,0.4,0.5"`` (a list), ``"e_x=100mm:130mm"`` (a continuous
range = uniform distribution) and ``"k_p=normal(4.68kN/m, 0.2kN/m)"``,
``"uniform(a, b)"``, ``"lognormal(median, cv)"`` (distributions), with units read by the
evaluator's :meth:`~inversim.analysis.evaluator.Evaluator.to_si`.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import itertools
import json
import math
import os
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from inversim.analysis.evaluator import (
    Evaluator,
    check_design,
    check_parameter,
    evaluator_fingerprint,
    evaluator_units,
    finite_number,
    numeric_default,
)
from inversim.analysis.execution import auto_chunk_size, resolve_workers, run_chunks
from inversim.io import atomic_write
from inversim.units import parse_quantity

__all__ = [
    "Distribution",
    "Uniform",
    "Normal",
    "LogNormal",
    "SweepSpec",
    "Grid",
    "ListSpec",
    "Sample",
    "SweepResult",
    "run_sweep",
    "load_sweep",
    "parse_vary",
    "parse_set",
    "parse_bounds",
    "spec_from_vary",
    "atomic_write",
]

MANIFEST_FORMAT = "inversim.sweep/1"
_RESERVED = ("run_id", "error", "ok")


# ---------------------------------------------------------------------------------------------
# distributions


class Distribution:
    """Base class of the sampling distributions: an inverse CDF on [0, 1] with truncation."""

    lower: float | None = None
    upper: float | None = None

    def _frozen(self):  # pragma: no cover - overridden
        raise NotImplementedError

    def _check_truncation(self) -> None:
        lo, hi = self.lower, self.upper
        if lo is not None:
            finite_number(lo, f"{type(self).__name__} lower bound")
        if hi is not None:
            finite_number(hi, f"{type(self).__name__} upper bound")
        if lo is not None and hi is not None and not lo < hi:
            raise ValueError(f"{type(self).__name__}: truncation lower {lo} must be < upper {hi}")
        a, b = self._cdf_bounds()
        if not b > a:
            raise ValueError(f"{self!r}: the truncation interval has zero probability; widen it")

    def _cdf_bounds(self) -> tuple[float, float]:
        d = self._frozen()
        a = float(d.cdf(self.lower)) if self.lower is not None else 0.0
        b = float(d.cdf(self.upper)) if self.upper is not None else 1.0
        return a, b

    def ppf(self, u: Any) -> np.ndarray:
        """Inverse CDF (of the truncated distribution) at probabilities ``u`` in [0, 1]."""
        u = np.asarray(u, dtype=float)
        d = self._frozen()
        a, b = self._cdf_bounds()
        x = np.asarray(d.ppf(a + u * (b - a)), dtype=float)
        if self.lower is not None or self.upper is not None:
            x = np.clip(
                x,
                -np.inf if self.lower is None else self.lower,
                np.inf if self.upper is None else self.upper,
            )
        return x

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable description (``{"kind": ..., parameters...}``)."""
        out: dict[str, Any] = {"kind": type(self).__name__.lower()}
        out.update({k: v for k, v in self.__dict__.items() if v is not None})
        return out

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Distribution:
        """Inverse of :meth:`to_dict`."""
        d = dict(d)
        kind = d.pop("kind")
        cls = {"uniform": Uniform, "normal": Normal, "lognormal": LogNormal}.get(kind)
        if cls is None:
            raise ValueError(f"unknown distribution kind {kind!r}")
        return cls(**d)


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform distribution on [lo, hi] (SI)."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo", finite_number(self.lo, "uniform lo"))
        object.__setattr__(self, "hi", finite_number(self.hi, "uniform hi"))
        if not self.lo < self.hi:
            raise ValueError(f"uniform({self.lo}, {self.hi}): lo must be < hi (empty range)")

    def ppf(self, u: Any) -> np.ndarray:
        """``lo + u (hi - lo)``."""
        return self.lo + np.asarray(u, dtype=float) * (self.hi - self.lo)


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal distribution ``N(mean, sd²)``, optionally truncated to [lower, upper] (SI)."""

    mean: float
    sd: float
    lower: float | None = None
    upper: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean", finite_number(self.mean, "normal mean"))
        object.__setattr__(self, "sd", finite_number(self.sd, "normal sd"))
        if not self.sd > 0:
            raise ValueError(f"normal({self.mean}, {self.sd}): sd must be > 0")
        self._check_truncation()

    def _frozen(self):
        from scipy import stats

        return stats.norm(loc=self.mean, scale=self.sd)


@dataclass(frozen=True)
class LogNormal(Distribution):
    """Log-normal distribution given by its median and coefficient of variation.

    ``ln X ~ N(ln median, σ²)`` with ``σ² = ln(1 + cv²)``, so that ``sd/mean = cv`` exactly
    and ``mean = median · exp(σ²/2)``.  Use :meth:`from_mean_sd` to give the mean and the
    standard deviation instead.  Optionally truncated to [lower, upper] (SI).
    """

    median: float
    cv: float
    lower: float | None = None
    upper: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "median", finite_number(self.median, "lognormal median"))
        object.__setattr__(self, "cv", finite_number(self.cv, "lognormal cv"))
        if not self.median > 0:
            raise ValueError(f"lognormal({self.median}, {self.cv}): median must be > 0")
        if not self.cv > 0:
            raise ValueError(f"lognormal({self.median}, {self.cv}): cv must be > 0")
        self._check_truncation()

    @property
    def sigma(self) -> float:
        """Standard deviation of ``ln X``."""
        return math.sqrt(math.log1p(self.cv**2))

    @property
    def mean(self) -> float:
        """Mean of ``X``."""
        return self.median * math.exp(0.5 * self.sigma**2)

    @classmethod
    def from_mean_sd(
        cls, mean: float, sd: float, lower: float | None = None, upper: float | None = None
    ) -> LogNormal:
        """The log-normal distribution with the given mean and standard deviation."""
        mean = finite_number(mean, "lognormal mean")
        sd = finite_number(sd, "lognormal sd")
        if not (mean > 0 and sd > 0):
            raise ValueError(f"lognormal(mean={mean}, sd={sd}): mean and sd must be > 0")
        cv = sd / mean
        return cls(mean / math.sqrt(1 + cv**2), cv, lower, upper)

    def _frozen(self):
        from scipy import stats

        return stats.lognorm(s=self.sigma, scale=self.median)


# ---------------------------------------------------------------------------------------------
# specifications


class SweepSpec:
    """Base class of sweep specifications.

    Attributes
    ----------
    kind : str
        ``"grid"``, ``"list"`` or ``"sample"``.
    names : list of str
        The parameters the specification sets.
    """

    kind = "spec"
    names: list[str]

    def rows(self) -> list[dict[str, float]]:  # pragma: no cover - overridden
        """The overrides of every run, in run order."""
        raise NotImplementedError

    def to_manifest(self) -> dict[str, Any]:  # pragma: no cover - overridden
        """JSON-serialisable description recorded in the manifest."""
        raise NotImplementedError

    def __len__(self) -> int:
        return len(self.rows())

    def renamed(self, mapping: Mapping[str, str]) -> SweepSpec:  # pragma: no cover - overridden
        """The same specification with parameters renamed (aliases -> documented names)."""
        raise NotImplementedError

    @staticmethod
    def from_manifest(d: Mapping[str, Any]) -> SweepSpec:
        """Rebuild a specification from :meth:`to_manifest` output."""
        kind = d["kind"]
        if kind == "grid":
            return Grid({k: v for k, v in d["axes"].items()})
        if kind == "list":
            return ListSpec(d["rows"])
        if kind == "sample":
            return Sample(
                {k: Distribution.from_dict(v) for k, v in d["distributions"].items()},
                d["n"],
                method=d["method"],
                seed=d["seed"],
            )
        raise ValueError(f"unknown sweep kind {kind!r} in manifest")


class Grid(SweepSpec):
    """Full-factorial grid over named axes.

    Parameters
    ----------
    axes
        ``{name: values}`` with SI values; every axis non-empty, finite, without repeats.

    Examples
    --------
    >>> g = Grid({"a": [1.0, 2.0], "b": [10.0, 20.0, 30.0]})
    >>> g.shape, len(g.rows()), g.rows()[1]
    ((2, 3), 6, {'a': 1.0, 'b': 20.0})
    """

    kind = "grid"

    def __init__(self, axes: Mapping[str, Sequence[float]]) -> None:
        if not axes:
            raise ValueError("Grid: at least one axis is required")
        self.axes: dict[str, np.ndarray] = {}
        for name, values in axes.items():
            arr = np.atleast_1d(np.asarray(values, dtype=float))
            if arr.ndim != 1 or arr.size == 0:
                raise ValueError(f"{name}: a grid axis needs at least one value")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: grid values must be finite, got {arr.tolist()}")
            if np.unique(arr).size != arr.size:
                raise ValueError(f"{name}: grid axis has repeated values {arr.tolist()}")
            self.axes[str(name)] = arr
        self.names = list(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of points along each axis."""
        return tuple(a.size for a in self.axes.values())

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    def rows(self) -> list[dict[str, float]]:
        """All grid points, the first axis varying slowest."""
        names = self.names
        return [
            dict(zip(names, (float(v) for v in combo), strict=True))
            for combo in itertools.product(*self.axes.values())
        ]

    def renamed(self, mapping: Mapping[str, str]) -> Grid:
        """The grid with its axes renamed."""
        return Grid({mapping.get(k, k): v for k, v in self.axes.items()})

    def to_manifest(self) -> dict[str, Any]:
        """``{"kind": "grid", "axes": {name: [values]}}``."""
        return {"kind": "grid", "axes": {k: v.tolist() for k, v in self.axes.items()}}

    def __repr__(self) -> str:
        return "Grid(" + ", ".join(f"{k}[{v.size}]" for k, v in self.axes.items()) + ")"


class ListSpec(SweepSpec):
    """An explicit list of runs, each a dict of SI overrides.

    Parameters
    ----------
    rows
        Non-empty sequence of ``{name: value}``; rows may set different parameters (an
        empty dict runs the base design).
    """

    kind = "list"

    def __init__(self, rows: Sequence[Mapping[str, float]]) -> None:
        rows = list(rows)
        if not rows:
            raise ValueError("ListSpec: at least one run is required (got an empty list)")
        self._rows: list[dict[str, float]] = []
        names: dict[str, None] = {}
        for i, row in enumerate(rows):
            if not isinstance(row, Mapping):
                raise ValueError(f"ListSpec row {i}: expected a dict of overrides, got {row!r}")
            clean = {}
            for k, v in row.items():
                clean[str(k)] = finite_number(v, f"{k} (row {i})")
                names.setdefault(str(k))
            self._rows.append(clean)
        self.names = list(names)

    def __len__(self) -> int:
        return len(self._rows)

    def rows(self) -> list[dict[str, float]]:
        """The runs, as given."""
        return [dict(r) for r in self._rows]

    def renamed(self, mapping: Mapping[str, str]) -> ListSpec:
        """The list with its parameters renamed."""
        return ListSpec([{mapping.get(k, k): v for k, v in r.items()} for r in self._rows])

    def to_manifest(self) -> dict[str, Any]:
        """``{"kind": "list", "rows": [...]}``."""
        return {"kind": "list", "rows": self.rows()}

    def __repr__(self) -> str:
        return f"ListSpec({len(self._rows)} runs over {self.names})"


class Sample(SweepSpec):
    """Random sample of ``n`` runs from independent distributions.

    Parameters
    ----------
    distributions
        ``{name: Uniform | Normal | LogNormal}``.
    n
        Number of runs, ``n >= 1``.
    method
        ``"lhs"`` (Latin hypercube, :class:`scipy.stats.qmc.LatinHypercube`, scrambled) or
        ``"random"`` (independent uniform draws).  Either way the unit-cube points are
        mapped through each distribution's inverse CDF.
    seed
        Integer seed.  ``None`` draws one from the OS entropy and records it
        (:attr:`seed`); give an explicit seed to make a sweep resumable from the command line.
    """

    kind = "sample"

    def __init__(
        self,
        distributions: Mapping[str, Distribution],
        n: int,
        method: str = "lhs",
        seed: int | None = None,
    ) -> None:
        if not distributions:
            raise ValueError("Sample: at least one distribution is required")
        for name, d in distributions.items():
            if not isinstance(d, Distribution):
                raise ValueError(f"{name}: expected a Uniform, Normal or LogNormal, got {d!r}")
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n: the number of samples must be an integer >= 1 (got {n!r})")
        if method not in ("lhs", "random"):
            raise ValueError(f"method: {method!r} is not one of 'lhs', 'random'")
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % (2**63))
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
        self.distributions = {str(k): v for k, v in distributions.items()}
        self.names = list(self.distributions)
        self.n = int(n)
        self.method = method
        self.seed = int(seed)
        self._values: np.ndarray | None = None

    def __len__(self) -> int:
        return self.n

    def unit_points(self) -> np.ndarray:
        """The ``(n, d)`` points in the unit cube before the inverse-CDF transform."""
        d = len(self.names)
        if self.method == "lhs":
            from scipy.stats import qmc

            return qmc.LatinHypercube(d=d, rng=np.random.default_rng(self.seed)).random(self.n)
        return np.random.default_rng(self.seed).random((self.n, d))

    def values(self) -> np.ndarray:
        """The ``(n, d)`` sampled SI values, columns in the order of :attr:`names`."""
        if self._values is None:
            u = self.unit_points()
            cols = [self.distributions[n].ppf(u[:, j]) for j, n in enumerate(self.names)]
            self._values = np.column_stack(cols)
        return self._values.copy()

    def rows(self) -> list[dict[str, float]]:
        """One dict per sampled run."""
        vals = self.values()
        return [dict(zip(self.names, map(float, row), strict=True)) for row in vals]

    def renamed(self, mapping: Mapping[str, str]) -> Sample:
        """The sample with its parameters renamed (same draws)."""
        dists = {mapping.get(k, k): v for k, v in self.distributions.items()}
        return Sample(dists, self.n, method=self.method, seed=self.seed)

    def to_manifest(self) -> dict[str, Any]:
        """Distributions, n, method, seed and a SHA-256 of the sampled values."""
        return {
            "kind": "sample",
            "method": self.method,
            "n": self.n,
            "seed": self.seed,
            "distributions": {k: v.to_dict() for k, v in self.distributions.items()},
            "values_sha256": hashlib.sha256(
                np.ascontiguousarray(self.values(), dtype="<f8").tobytes()
            ).hexdigest(),
        }

    def __repr__(self) -> str:
        return f"Sample({self.names}, n={self.n}, method={self.method!r}, seed={self.seed})"


# ---------------------------------------------------------------------------------------------
# text parsing

_FUNC = re.compile(r"^\s*([A-Za-z_][A-Za-z_0-9]*)\s*\((.*)\)\s*$")
_VARY_HELP = (
    "write NAME=START:STOP:COUNT (e.g. e_x=100mm:130mm:16), NAME=V1,V2,... "
    "(e.g. v_g=0.3,0.4,0.5), NAME=START:STOP (a uniform range) or a distribution "
    "normal(mean,sd), uniform(lo,hi), lognormal(median,cv) (optional lo=, hi= truncation)"
)


def _split_assignment(text: str, what: str) -> tuple[str, str]:
    name, sep, value = str(text).partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name or not value:
        raise ValueError(f"{what} {text!r}: {_VARY_HELP}")
    return name, value


def _si(evaluator: Evaluator, name: str, token: str) -> float:
    token = token.strip()
    if not token:
        raise ValueError(f"{name}: empty value; {_VARY_HELP}")
    value = evaluator.to_si(name, token)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} is not a numeric parameter ({token!r} is not a number); only numeric "
            f"parameters can be varied or set here - choose {name} in the design file"
        ) from None


def _spread(evaluator: Evaluator, name: str, token: str, what: str, call: str) -> float:
    """A spread (standard deviation) of parameter ``name`` in SI: its unit, not its bounds,
    apply (a parameter > 0 still has a standard deviation > 0, not a value check on it)."""
    token = token.strip()
    unit = evaluator_units(evaluator).get(name)
    x = parse_quantity(token, unit, name=f"{name} {what}") if unit else _si(evaluator, name, token)
    if not x > 0:
        raise ValueError(f"{name}: {call}: the {what} must be > 0, got {token}")
    return x


def _parse_distribution(name: str, func: str, args: str, evaluator: Evaluator) -> Distribution:
    func = func.lower()
    positional: list[str] = []
    keyword: dict[str, str] = {}
    for part in (p.strip() for p in args.split(",")):
        if not part:
            raise ValueError(f"{name}: empty argument in {func}({args})")
        if "=" in part:
            k, _, v = part.partition("=")
            keyword[k.strip().lower()] = v.strip()
        else:
            if keyword:
                raise ValueError(f"{name}: positional argument after keyword in {func}({args})")
            positional.append(part)

    def pop(key: str, *aliases: str) -> str | None:
        for k in (key, *aliases):
            if k in keyword:
                return keyword.pop(k)
        return None

    lo_txt, hi_txt = pop("lo", "lower"), pop("hi", "upper")
    lower = _si(evaluator, name, lo_txt) if lo_txt is not None else None
    upper = _si(evaluator, name, hi_txt) if hi_txt is not None else None
    try:
        if func == "uniform":
            if len(positional) != 2 or keyword or lower is not None or upper is not None:
                raise ValueError("uniform takes exactly two arguments: uniform(lo, hi)")
            return Uniform(_si(evaluator, name, positional[0]), _si(evaluator, name, positional[1]))
        if func == "normal":
            if len(positional) != 2 or keyword:
                raise ValueError("normal takes normal(mean, sd[, lo=..., hi=...])")
            return Normal(
                _si(evaluator, name, positional[0]),
                _spread(evaluator, name, positional[1], "standard deviation", f"{func}({args})"),
                lower,
                upper,
            )
        if func == "lognormal":
            mean_txt, sd_txt = pop("mean"), pop("sd")
            median_txt, cv_txt = pop("median"), pop("cv")
            if keyword:
                raise ValueError(f"unknown argument(s) {', '.join(keyword)}")
            if mean_txt is not None or sd_txt is not None:
                if positional or mean_txt is None or sd_txt is None or median_txt or cv_txt:
                    raise ValueError("give either lognormal(median, cv) or lognormal(mean=, sd=)")
                return LogNormal.from_mean_sd(
                    _si(evaluator, name, mean_txt),
                    _spread(evaluator, name, sd_txt, "standard deviation", f"{func}({args})"),
                    lower,
                    upper,
                )
            if median_txt is not None:
                positional.insert(0, median_txt)
            if cv_txt is not None:
                positional.append(cv_txt)
            if len(positional) != 2:
                raise ValueError("lognormal takes lognormal(median, cv[, lo=..., hi=...])")
            cv = parse_quantity(positional[1], "1", name=f"{name} cv")
            if not cv > 0:
                raise ValueError(
                    f"{func}({args}): the coefficient of variation must be > 0, got {positional[1]}"
                )
            return LogNormal(_si(evaluator, name, positional[0]), cv, lower, upper)
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(name) else f"{name}: {msg}") from None
    raise ValueError(
        f"{name}: unknown distribution {func!r}; valid: normal(mean,sd), uniform(lo,hi), "
        "lognormal(median,cv)"
    )


def parse_vary(text: str, evaluator: Evaluator) -> tuple[str, np.ndarray | Distribution]:
    """Parse one ``--vary`` argument into a parameter name and SI values or a distribution.

    Parameters
    ----------
    text
        ``"NAME=START:STOP:COUNT"`` (:func:`numpy.linspace`, COUNT >= 1),
        ``"NAME=V1,V2,..."`` or ``"NAME=V"`` (explicit values), ``"NAME=START:STOP"`` (a
        continuous range, returned as :class:`Uniform`), or a distribution
        ``"NAME=normal(mean, sd)"``, ``"uniform(lo, hi)"``, ``"lognormal(median, cv)"`` or
        ``"lognormal(mean=..., sd=...)"``; ``normal`` and ``lognormal`` take optional
        truncation ``lo=..., hi=...``.  Values carry units (``100mm``, ``4.68kN/m``); a bare
        number is SI.  The ``cv`` of ``lognormal`` is dimensionless (``0.08`` or ``8%``).
    evaluator
        Supplies the parameter names and the unit conversion (:meth:`Evaluator.to_si`).

    Returns
    -------
    name : str
    values : numpy.ndarray or Distribution

    Raises
    ------
    ValueError
        Unknown parameter, bad unit, malformed text, empty range or COUNT < 1; the message
        names the parameter and the valid forms.

    Examples
    --------
    >>> from inversim.analysis.evaluator import FunctionEvaluator
    >>> ev = FunctionEvaluator(lambda e_x: e_x, {"e_x": 0.111}, {"e_x": "m"})
    >>> parse_vary("e_x=100mm:130mm:4", ev)[1].round(4).tolist()
    [0.1, 0.11, 0.12, 0.13]
    """
    name, spec = _split_assignment(text, "--vary")
    name = check_parameter(evaluator, name)
    m = _FUNC.match(spec)
    if m:
        return name, _parse_distribution(name, m.group(1), m.group(2), evaluator)
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) == 2:
            a, b = _si(evaluator, name, parts[0]), _si(evaluator, name, parts[1])
            if a == b:
                raise ValueError(f"{name}: empty range {spec!r} (start equals stop)")
            lo, hi = min(a, b), max(a, b)
            return name, Uniform(lo, hi)
        if len(parts) != 3:
            raise ValueError(f"{name}: cannot read {spec!r}; {_VARY_HELP}")
        a, b = _si(evaluator, name, parts[0]), _si(evaluator, name, parts[1])
        count_txt = parts[2].strip()
        try:
            count = int(count_txt)
        except ValueError:
            raise ValueError(
                f"{name}: the number of points must be an integer >= 1, got {count_txt!r}"
            ) from None
        if count < 1:
            raise ValueError(f"{name}: the number of points must be >= 1, got {count}")
        if a == b and count > 1:
            raise ValueError(
                f"{name}: empty range {spec!r} (start equals stop) with {count} points"
            )
        if count == 1 and a != b:
            raise ValueError(
                f"{name}: one point cannot span {spec!r}; use COUNT >= 2 or a single value"
            )
        return name, np.linspace(a, b, count)
    values = np.array([_si(evaluator, name, t) for t in spec.split(",")], dtype=float)
    return name, values


def parse_set(text: str, evaluator: Evaluator) -> tuple[str, float]:
    """Parse ``"NAME=VALUE"`` (e.g. ``"k_p=4.68kN/m"``) into a name and an SI value.

    Parameters
    ----------
    text
        The assignment; the value may carry a unit.
    evaluator
        Supplies the parameter names and :meth:`Evaluator.to_si`.

    Returns
    -------
    name : str
        The documented parameter name.
    value : float
        SI value.

    Raises
    ------
    ValueError
        Unknown parameter, bad unit, or malformed text (naming the parameter).
    """
    name, _, value = str(text).partition("=")
    name, value = name.strip(), value.strip()
    if not name or not value:
        raise ValueError(f"--set {text!r}: write NAME=VALUE, e.g. k_p=4.68kN/m")
    name = check_parameter(evaluator, name)
    return name, _si(evaluator, name, value)


def parse_bounds(text: str, evaluator: Evaluator) -> tuple[str, tuple[float, float] | None]:
    """Parse a parameter with an optional range for global sensitivity analysis.

    ``"e_x"`` -> ``("e_x", None)``; ``"e_x=100mm:130mm"``, ``"e_x=100mm:130mm:16"`` (the
    count is ignored) or ``"e_x=uniform(100mm,130mm)"`` -> ``("e_x", (0.1, 0.13))``.

    Parameters
    ----------
    text
        ``NAME`` or ``NAME=RANGE``.
    evaluator
        Supplies the parameter names and :meth:`Evaluator.to_si`.

    Returns
    -------
    name : str
    bounds : (float, float) or None
        SI range, ``None`` when only a name was given.

    Raises
    ------
    ValueError
        Unknown parameter, bad unit, empty range, or a non-uniform distribution.
    """
    text = str(text).strip()
    if "=" not in text:
        return check_parameter(evaluator, text), None
    name, value = parse_vary(text, evaluator)
    if isinstance(value, Uniform):
        return name, (value.lo, value.hi)
    if isinstance(value, np.ndarray) and value.size >= 2:
        return name, (float(value.min()), float(value.max()))
    raise ValueError(f"{name}: a range is required here, e.g. {name}=LO:HI or uniform(LO,HI)")


def spec_from_vary(
    varies: Sequence[tuple[str, np.ndarray | Distribution]],
    sample: str | None = None,
    n: int | None = None,
    seed: int | None = None,
) -> tuple[SweepSpec, dict[str, float]]:
    """Build a sweep specification from parsed ``--vary`` arguments.

    Parameters
    ----------
    varies
        Output of :func:`parse_vary` for each argument.
    sample
        ``None`` for a full :class:`Grid` (every argument must give values); ``"lhs"`` or
        ``"random"`` for a :class:`Sample` of ``n`` runs, where distributions are used as
        given, a list or range of values is sampled uniformly between its smallest and
        largest value, and a single value is held constant.
    n, seed
        Sample size and seed (sampling only).

    Returns
    -------
    spec : SweepSpec
    constants : dict
        Single values held constant in sampling mode (to pass as base overrides).

    Raises
    ------
    ValueError
        No parameters, a parameter given twice, a distribution in grid mode, or a bad ``n``.
    """
    if not varies:
        raise ValueError("no parameters to vary; give at least one --vary NAME=...")
    seen: set[str] = set()
    for name, _ in varies:
        if name in seen:
            raise ValueError(f"{name}: given more than once")
        seen.add(name)
    if sample is None:
        axes = {}
        for name, value in varies:
            if isinstance(value, Distribution):
                raise ValueError(
                    f"{name}: a distribution or a START:STOP range without a count needs "
                    f"sampling (--sample lhs --n N); for a grid give START:STOP:COUNT or values"
                )
            axes[name] = value
        if n is not None:
            raise ValueError("n: only used with sampling (--sample lhs|random)")
        return Grid(axes), {}
    dists: dict[str, Distribution] = {}
    constants: dict[str, float] = {}
    for name, value in varies:
        if isinstance(value, Distribution):
            dists[name] = value
        elif value.size == 1:
            constants[name] = float(value[0])
        else:
            dists[name] = Uniform(float(value.min()), float(value.max()))
    if not dists:
        raise ValueError("nothing to sample: every --vary gives a single value")
    if n is None:
        raise ValueError("n: sampling needs the number of runs (--n N, N >= 1)")
    return Sample(dists, n, method=sample, seed=seed), constants


# ---------------------------------------------------------------------------------------------
# tables


def _isnull(v: Any) -> bool:
    if v is None or v is pd.NA:
        return True
    return isinstance(v, float) and math.isnan(v)


def _kind(values: Sequence[Any]) -> str:
    """Column kind from the values alone (so that it is reproducible): null, bool, int,
    float or str (mixed kinds become str)."""
    nonnull = [v for v in values if not _isnull(v)]
    if not nonnull:
        return "null"
    if all(isinstance(v, bool | np.bool_) for v in nonnull):
        return "bool"
    if all(
        isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)
        for v in nonnull
    ):
        if len(nonnull) == len(values) and all(isinstance(v, int | np.integer) for v in nonnull):
            return "int"
        return "float"
    return "str"


def _column(values: Sequence[Any]) -> pd.Series:
    """A metric column for the pandas table (dtype from :func:`_kind`)."""
    kind = _kind(values)
    if kind == "null":
        return pd.Series([np.nan] * len(values), dtype="float64")
    if kind == "bool":
        if not any(_isnull(v) for v in values):
            return pd.Series([bool(v) for v in values], dtype=bool)
        return pd.Series([None if _isnull(v) else bool(v) for v in values], dtype="boolean")
    if kind == "int":
        return pd.Series([int(v) for v in values], dtype="int64")
    if kind == "float":
        return pd.Series([np.nan if _isnull(v) else float(v) for v in values], dtype="float64")
    return pd.Series([None if _isnull(v) else str(v) for v in values], dtype=object)


def _arrow_column(values: Sequence[Any]):
    """The same column as a pyarrow array (cheaper than pandas for the small chunk files)."""
    import pyarrow as pa

    kind = _kind(values)
    if kind == "null":
        return pa.array([None] * len(values), type=pa.float64())
    if kind == "bool":
        return pa.array([None if _isnull(v) else bool(v) for v in values], type=pa.bool_())
    if kind == "int":
        return pa.array([int(v) for v in values], type=pa.int64())
    if kind == "float":
        return pa.array([None if _isnull(v) else float(v) for v in values], type=pa.float64())
    return pa.array([None if _isnull(v) else str(v) for v in values], type=pa.string())


def _metric_names(raw: Sequence[Mapping[str, Any]], param_names: Sequence[str]) -> list[str]:
    names: dict[str, None] = {}
    for r in raw:
        for k in r["metrics"] or ():
            names.setdefault(k)
    clash = [m for m in names if m in _RESERVED or m in param_names]
    if clash:
        raise ValueError(
            f"metric name(s) {', '.join(clash)} clash with the run_id/error/ok columns or with "
            f"parameter names; rename them in the evaluator"
        )
    return list(names)


def _metric_or_status(row: Mapping[str, Any], m: str) -> Any:
    """Metric ``m`` of a raw run row; a failed run (no metrics) has ``status`` "failed", so
    that counting or filtering by status sees it (its ``error`` says why)."""
    if row["error"] is not None and m == "status":
        return "failed"
    return (row["metrics"] or {}).get(m)


def _build_table(
    raw: Sequence[Mapping[str, Any]],
    param_rows: Sequence[Mapping[str, float]],
    param_names: Sequence[str],
) -> pd.DataFrame:
    """Assemble the result table from raw run rows (sorted by run_id) and their parameters."""
    cols: dict[str, pd.Series] = {
        "run_id": pd.Series([int(r["run_id"]) for r in raw], dtype="int64")
    }
    for p in param_names:
        cols[p] = pd.Series([float(pr[p]) for pr in param_rows], dtype="float64")
    for m in _metric_names(raw, param_names):
        cols[m] = _column([_metric_or_status(r, m) for r in raw])
    cols["error"] = pd.Series([r["error"] for r in raw], dtype=object)
    cols["ok"] = pd.Series([r["error"] is None for r in raw], dtype=bool)
    return pd.DataFrame(cols)


def _build_arrow(
    raw: Sequence[Mapping[str, Any]],
    param_rows: Sequence[Mapping[str, float]],
    param_names: Sequence[str],
):
    """The rows of one chunk as a pyarrow table with the columns of :func:`_build_table`."""
    import pyarrow as pa

    cols = {"run_id": pa.array([int(r["run_id"]) for r in raw], type=pa.int64())}
    for p in param_names:
        cols[p] = pa.array([float(pr[p]) for pr in param_rows], type=pa.float64())
    for m in _metric_names(raw, param_names):
        cols[m] = _arrow_column([_metric_or_status(r, m) for r in raw])
    cols["error"] = pa.array([r["error"] for r in raw], type=pa.string())
    cols["ok"] = pa.array([r["error"] is None for r in raw], type=pa.bool_())
    return pa.table(cols)


def _raw_from_records(
    records: Sequence[Mapping[str, Any]], param_names: Sequence[str]
) -> list[dict[str, Any]]:
    skip = set(param_names) | set(_RESERVED)
    out = []
    for rec in records:
        err = rec.get("error")
        err = None if _isnull(err) else err
        metrics = None if err is not None else {k: v for k, v in rec.items() if k not in skip}
        out.append({"run_id": int(rec["run_id"]), "metrics": metrics, "error": err})
    return out


def _write_json(path: Path, data: Any) -> None:
    def w(tmp: Path) -> None:
        tmp.write_text(json.dumps(data, indent=2, default=_json_default) + "\n")

    atomic_write(path, w)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def _digest(content: Mapping[str, Any]) -> str:
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()


# ---------------------------------------------------------------------------------------------
# results


@dataclass
class SweepResult:
    """The outcome of :func:`run_sweep`.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per run in ``run_id`` order: ``run_id``, one column per swept parameter (SI),
        one per metric, ``error`` (``None``, ``"ExceptionType: message"``, or ``"run status
        'failed': message"``) and ``ok`` (the run finished: no exception, no failed status).
        Metric columns of failed runs are NaN / None; integer metrics become floats in a
        column that has failed runs.
    spec : SweepSpec
    parameters, metrics : list of str
    base : dict
        Base overrides applied to every run.
    out_dir : pathlib.Path or None
    digest : str
        SHA-256 of the sweep's arguments (as in ``manifest.json``).
    units : dict
        SI units of parameters/metrics advertised by the evaluator (may be empty).
    manifest : dict
        The sweep's manifest (specification, base, evaluator fingerprint, hash, status).
    """

    table: pd.DataFrame
    spec: SweepSpec
    parameters: list[str]
    metrics: list[str]
    base: dict[str, float] = field(default_factory=dict)
    out_dir: Path | None = None
    digest: str = ""
    units: dict[str, str] = field(default_factory=dict)
    manifest: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return len(self.table)

    @property
    def n_failed(self) -> int:
        """Number of failed runs (raised, or returned a failed status)."""
        return int((~self.table["ok"]).sum())

    @property
    def failed(self) -> pd.DataFrame:
        """The rows of the failed runs (parameters and error)."""
        t = self.table
        return t.loc[~t["ok"], ["run_id", *self.parameters, "error"]]

    def numeric_metrics(self) -> list[str]:
        """Metrics with a numeric (not bool) column."""
        t = self.table
        return [
            m
            for m in self.metrics
            if pd.api.types.is_numeric_dtype(t[m]) and not pd.api.types.is_bool_dtype(t[m])
        ]

    def to_xarray(self):
        """The results as an :class:`xarray.Dataset`.

        For a :class:`Grid` the dimensions are the grid axes (coordinates = the axis values);
        otherwise the dimension is ``run_id`` and the parameters are coordinates along it.
        Every metric is a variable: numeric and bool metrics as float64 with NaN for failed
        runs (a bool metric without failures stays bool); text metrics as strings (``""`` for
        failed runs).  ``ok``, ``error`` and ``run_id`` are variables too.
        """
        import xarray as xr

        t = self.table
        if isinstance(self.spec, Grid):
            dims = tuple(self.spec.axes)
            shape = self.spec.shape
            coords = {n: (n, self.spec.axes[n], self._attrs(n)) for n in dims}
        else:
            dims = ("run_id",)
            shape = (len(t),)
            coords = {"run_id": ("run_id", t["run_id"].to_numpy())}
            for p in self.parameters:
                coords[p] = ("run_id", t[p].to_numpy(dtype=float), self._attrs(p))
        data_vars = {}
        names = [*self.metrics, "ok", "error"]
        if isinstance(self.spec, Grid):
            names.append("run_id")
        for name in names:
            col = t[name]
            if pd.api.types.is_bool_dtype(col) and not col.isna().any():
                arr = col.to_numpy(dtype=bool)
            elif pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col):
                if pd.api.types.is_integer_dtype(col) and name == "run_id":
                    arr = col.to_numpy(dtype="int64")
                else:
                    arr = col.astype("float64").to_numpy(dtype=float, na_value=np.nan)
            else:
                arr = np.array(["" if _isnull(v) else str(v) for v in col], dtype=object)
            data_vars[name] = (dims, arr.reshape(shape), self._attrs(name))
        attrs = {
            "title": "inversim sweep",
            "sweep_kind": self.spec.kind,
            "sweep_sha256": self.digest,
            "n_runs": self.n_runs,
            "n_failed": self.n_failed,
        }
        return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs)

    def _attrs(self, name: str) -> dict[str, str]:
        unit = self.units.get(name)
        return {"units": unit} if unit else {}

    def save(self, out_dir: str | os.PathLike) -> Path:
        """Write ``results.parquet``, ``results.csv`` (and ``results.nc`` for grids) and
        ``manifest.json`` atomically, so that :func:`load_sweep` can read the directory.

        Returns
        -------
        pathlib.Path
            The directory.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        t = self.table
        atomic_write(out / "results.parquet", lambda p: t.to_parquet(p, index=False))
        atomic_write(out / "results.csv", lambda p: t.to_csv(p, index=False))
        if isinstance(self.spec, Grid):
            ds = self.to_xarray()
            atomic_write(out / "results.nc", lambda p: ds.to_netcdf(p, engine="scipy"))
        if self.manifest:  # last: a "complete" manifest implies complete results
            _write_json(out / "manifest.json", self.manifest)
        return out

    def summary(self, max_errors: int = 3, metrics: Sequence[str] | None = None) -> str:
        """A short, readable text summary (runs, failures, metric ranges).

        Parameters
        ----------
        max_errors
            Failed runs listed with their error.
        metrics
            Metrics to list (default all).
        """
        t = self.table
        if isinstance(self.spec, Grid):
            what = "grid " + " x ".join(f"{k}[{v.size}]" for k, v in self.spec.axes.items())
        elif isinstance(self.spec, Sample):
            what = (
                f"{self.spec.method} sample of {', '.join(self.spec.names)} (seed {self.spec.seed})"
            )
        else:
            what = f"list over {', '.join(self.spec.names) or 'the base design'}"
        lines = [
            f"{self.n_runs} runs ({what}): {self.n_runs - self.n_failed} ok, {self.n_failed} failed"
        ]
        for _, row in self.failed.head(max_errors).iterrows():
            where = ", ".join(f"{p}={row[p]:.6g}" for p in self.parameters)
            lines.append(f"  run {row['run_id']} ({where}): {row['error']}")
        if self.n_failed > max_errors:
            lines.append(f"  ... and {self.n_failed - max_errors} more failed runs")
        ok = t[t["ok"]]
        shown = self.metrics if metrics is None else [m for m in self.metrics if m in metrics]
        nm = [m for m in self.numeric_metrics() if m in shown]
        if nm and len(ok):
            width = max(len(m) for m in nm)
            lines.append(f"  {'metric':<{width}}  {'min':>11} {'median':>11} {'max':>11}")
            for m in nm:
                v = ok[m].astype(float)
                unit = self.units.get(m, "")
                n_def = int(np.isfinite(v).sum())
                if n_def == 0:
                    lines.append(f"  {m:<{width}}  undefined (NaN) in all {len(ok)} ok runs")
                    continue
                stats = f"{v.min():>11.5g} {v.median():>11.5g} {v.max():>11.5g}"
                # NaN = the event did not happen: say over how many runs the range is taken
                defined = f"  ({n_def} of {len(ok)} ok runs)" if n_def < len(ok) else ""
                lines.append(f"  {m:<{width}}  {stats} {unit}{defined}".rstrip())
        for m in shown:
            if m not in nm and len(ok):
                counts = ok[m].astype(object).value_counts(dropna=False)
                shown = ", ".join(f"{k}: {v}" for k, v in counts.head(4).items())
                more = " ..." if len(counts) > 4 else ""
                lines.append(f"  {m}: {shown}{more}")
        if self.out_dir is not None:
            lines.append(f"  results in {self.out_dir}")
        return "\n".join(lines)


class _Store:
    """The on-disk state of a sweep in ``out_dir``."""

    def __init__(self, out_dir: str | os.PathLike) -> None:
        self.dir = Path(out_dir)
        self.chunks = self.dir / "chunks"
        self.manifest_path = self.dir / "manifest.json"

    def chunk_path(self, index: int) -> Path:
        return self.chunks / f"chunk-{index:06d}.parquet"

    def _clear(self) -> None:
        self.manifest_path.unlink(missing_ok=True)
        for name in ("results.parquet", "results.csv", "results.nc"):
            (self.dir / name).unlink(missing_ok=True)
        if self.chunks.is_dir():
            for p in self.chunks.iterdir():
                if p.name.startswith("chunk-") or p.name.endswith(".tmp"):
                    p.unlink()

    def open(self, manifest: dict[str, Any], overwrite: bool) -> dict[str, Any]:
        """Start or resume; returns the manifest in force (its chunk size wins on resume)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        if self.manifest_path.exists():
            try:
                old = json.loads(self.manifest_path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                if not overwrite:
                    raise ValueError(
                        f"{self.manifest_path} cannot be read ({exc}); pass overwrite=True "
                        f"(--overwrite) to start the sweep afresh"
                    ) from exc
                old = None
            if old is not None and old.get("hash") == manifest["hash"] and not overwrite:
                self._remove_temps()
                return old
            if old is not None and not overwrite:
                raise ValueError(
                    f"{self.dir} holds a different sweep ({_differences(old, manifest)}); use "
                    f"another output directory, or overwrite=True (--overwrite) to replace it"
                )
            self._clear()
        elif self.chunks.is_dir() and any(self.chunks.glob("chunk-*.parquet")):
            if not overwrite:
                raise ValueError(
                    f"{self.chunks} holds chunk files but {self.manifest_path} is missing; "
                    f"use another output directory, or overwrite=True (--overwrite)"
                )
            self._clear()
        self.chunks.mkdir(parents=True, exist_ok=True)
        self._remove_temps()
        _write_json(self.manifest_path, manifest)
        return manifest

    def _remove_temps(self) -> None:
        for d in (self.dir, self.chunks):
            if d.is_dir():
                for p in d.glob(".*.tmp"):
                    p.unlink(missing_ok=True)

    def finished_chunks(
        self, n_chunks: int, expected: Callable[[int], list[int]], param_names: Sequence[str]
    ) -> dict[int, list[dict[str, Any]]]:
        import pyarrow.parquet as pq

        done: dict[int, list[dict[str, Any]]] = {}
        if not self.chunks.is_dir():
            return done
        for path in sorted(self.chunks.glob("chunk-*.parquet")):
            m = re.fullmatch(r"chunk-(\d+)\.parquet", path.name)
            if not m:
                continue
            index = int(m.group(1))
            try:
                records = pq.read_table(path).to_pylist()
                raw = _raw_from_records(records, param_names)
                ok = index < n_chunks and [r["run_id"] for r in raw] == expected(index)
            except Exception as exc:  # a damaged chunk is run again
                warnings.warn(f"{path}: unreadable ({exc}); it will be run again", stacklevel=3)
                ok = False
            if not ok:
                path.unlink(missing_ok=True)
                continue
            done[index] = raw
        return done

    def write_chunk(self, index: int, table: Any) -> None:
        import pyarrow.parquet as pq

        atomic_write(self.chunk_path(index), lambda p: pq.write_table(table, p))


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    diffs = []
    for key, label in (
        ("spec", "specification"),
        ("base", "base overrides"),
        ("evaluator", "evaluator/model"),
    ):
        if _digest({"x": old.get(key)}) != _digest({"x": new.get(key)}):
            diffs.append(label)
    return "different " + ", ".join(diffs) if diffs else "different manifest hash"


def _check_overrides(
    evaluator: Evaluator, values: Mapping[str, Any], what: str
) -> dict[str, float]:
    out: dict[str, float] = {}
    for given, value in values.items():
        name = check_parameter(evaluator, given)
        if name in out:
            raise ValueError(f"{name}: given more than once ({what})")
        out[name] = finite_number(value, f"{given} ({what})")
    return out


def _check_designs(
    evaluator: Evaluator,
    base: Mapping[str, float],
    spec_rows: Sequence[Mapping[str, float]],
    names: Sequence[str],
) -> None:
    """Stop a sweep none of whose designs passes the evaluator's quick check (e.g. ``--set``
    values that make every design impossible) before it runs; the first design that passes
    ends the check, so a sweep of valid designs pays for one check."""
    if not callable(getattr(evaluator, "check", None)):
        return
    errors: list[tuple[int, str]] = []
    for i, row in enumerate(spec_rows):
        try:
            check_design(evaluator, {**base, **row})
        except ValueError as exc:
            errors.append((i, str(exc)))
            continue
        except Exception:  # a check that breaks decides nothing: the runs will tell
            return
        return
    n = len(spec_rows)
    reasons = list(dict.fromkeys(msg for _, msg in errors))
    if len(reasons) == 1:
        detail = reasons[0]
    else:
        i, msg = errors[0]
        where = ", ".join(f"{p}={spec_rows[i][p]:.6g}" for p in names if p in spec_rows[i])
        detail = f"run {i} ({where}): {msg} (and {len(reasons) - 1} other reason(s))"
    what = "the design fails" if n == 1 else f"all {n} designs fail"
    raise ValueError(f"{what} the model's checks, so nothing was run: {detail}")


def _failed_status(row: dict[str, Any]) -> dict[str, Any]:
    """A run that returned ``status == "failed"`` as a failed run, so that its partial
    metrics do not enter any statistic."""
    metrics = row.get("metrics")
    if row.get("error") is not None or not metrics or metrics.get("status") != "failed":
        return row
    message = metrics.get("message")
    error = "run status 'failed'" + (f": {message}" if isinstance(message, str) and message else "")
    return {**row, "metrics": None, "error": error}


def run_sweep(
    evaluator: Evaluator,
    spec: SweepSpec,
    out_dir: str | os.PathLike | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    chunk_size: int | None = None,
    progress: bool | str = True,
    base: Mapping[str, float] | None = None,
    *,
    overwrite: bool = False,
    start_method: str | None = None,
) -> SweepResult:
    """Evaluate every run of ``spec`` and collect a table of parameters and metrics.

    Parameters
    ----------
    evaluator
        The model (see :class:`~inversim.analysis.evaluator.Evaluator`); picklable when run
        on worker processes or Dask.
    spec
        :class:`Grid`, :class:`ListSpec` or :class:`Sample`.
    out_dir
        Directory for the manifest, the chunk files and the final results (see the module
        docstring); ``None`` keeps everything in memory.  With the same arguments a sweep
        started again in the same directory resumes.
    workers
        Local worker processes (default ``os.cpu_count()``; 1 = in-process).  With a
        ``scheduler`` it only sizes the automatic chunks (default: the client's thread
        count, or 4 for an address).
    scheduler
        A Dask scheduler address (``"tcp://host:port"``) or a ``distributed.Client``: run
        the chunks on that cluster instead of local processes.
    chunk_size
        Runs per task (default: :func:`~inversim.analysis.execution.auto_chunk_size`).  When
        resuming, the chunk size recorded in the manifest is used.
    progress
        Progress bar with ETA on stderr: ``True`` when stderr is a terminal, ``"always"``,
        or ``False``.
    base
        SI overrides applied to every run (the spec's values take precedence).
    overwrite
        Replace a different sweep found in ``out_dir`` instead of raising.
    start_method
        Multiprocessing start method for local workers (default: ``"fork"`` if the process
        runs no other thread, else ``"spawn"``; see
        :func:`~inversim.analysis.execution.default_start_method`).

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Unknown parameter names, non-finite values, bad ``chunk_size``, or ``out_dir``
        holding a different sweep.
    KeyboardInterrupt
        On Ctrl-C; finished chunks stay in ``out_dir`` and a rerun resumes.

    Notes
    -----
    A run that raises, or returns ``"status": "failed"``, is recorded with ``ok=False`` and
    its ``error`` text (its metrics are dropped, so no statistic includes them); the sweep goes
    on.  Before any run, an evaluator with a ``check(overrides)`` method checks the designs:
    if none passes, :class:`ValueError` says why and nothing is run.
    """
    if not isinstance(spec, SweepSpec):
        raise ValueError(f"spec must be a Grid, ListSpec or Sample, not {type(spec).__name__}")
    base = _check_overrides(evaluator, dict(base or {}), "base")
    rename = {name: check_parameter(evaluator, name) for name in spec.names}
    if len(set(rename.values())) < len(rename):
        raise ValueError(f"the specification names a parameter twice (aliases): {list(rename)}")
    if any(k != v for k, v in rename.items()):
        spec = spec.renamed(rename)
    if chunk_size is not None and (
        isinstance(chunk_size, bool)
        or not isinstance(chunk_size, int | np.integer)
        or chunk_size < 1
    ):
        raise ValueError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    spec_rows = spec.rows()
    n = len(spec_rows)
    if n < 1:
        raise ValueError("the sweep has no runs")
    names = list(spec.names)
    fill = {p: base[p] if p in base else numeric_default(evaluator, p, "swept") for p in names}
    param_rows = [{**fill, **r} for r in spec_rows]
    _check_designs(evaluator, base, spec_rows, names)

    if scheduler is not None:
        backend, n_workers = "dask", resolve_workers(workers) if workers else 4
        if workers is None and hasattr(scheduler, "nthreads"):  # a Client: ask the cluster
            try:
                n_workers = max(1, sum(scheduler.nthreads().values()))
            except Exception:  # keep the default guess
                pass
    else:
        n_workers = resolve_workers(workers)
        backend = "local" if n_workers > 1 else "inprocess"
    content = {
        "spec": spec.to_manifest(),
        "base": base,
        "evaluator": evaluator_fingerprint(evaluator),
    }
    digest = _digest(content)
    cs = int(chunk_size) if chunk_size is not None else auto_chunk_size(n, n_workers, backend)

    store = _Store(out_dir) if out_dir is not None else None
    manifest = {
        "format": MANIFEST_FORMAT,
        "hash": digest,
        **content,
        "parameters": names,
        "n_runs": n,
        "chunk_size": cs,
        "inversim_version": _version(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "status": "running",
    }
    if store is not None:
        manifest = store.open(manifest, overwrite)
        cs = int(manifest["chunk_size"])
    n_chunks = math.ceil(n / cs)

    def ids(k: int) -> list[int]:
        return list(range(k * cs, min(n, (k + 1) * cs)))

    results: dict[int, list[dict[str, Any]]] = {}
    if store is not None:
        results.update(store.finished_chunks(n_chunks, ids, names))

    def on_result(k: int, rows: list[dict[str, Any]]) -> None:
        rows = [_failed_status(r) for r in rows]
        results[k] = rows
        if store is not None:
            store.write_chunk(k, _build_arrow(rows, [param_rows[i] for i in ids(k)], names))

    todo = [
        (k, [(i, {**base, **spec_rows[i]}) for i in ids(k)])
        for k in range(n_chunks)
        if k not in results
    ]
    run_chunks(
        evaluator,
        todo,
        on_result,
        workers=n_workers,
        scheduler=scheduler,
        progress=progress,
        total=n,
        initial=n - sum(len(p) for _, p in todo),
        start_method=start_method,
    )
    raw = [row for k in range(n_chunks) for row in results[k]]
    table = _build_table(raw, param_rows, names)
    metrics = [c for c in table.columns if c not in (*_RESERVED, *names)]
    result = SweepResult(
        table=table,
        spec=spec,
        parameters=names,
        metrics=metrics,
        base=base,
        out_dir=Path(out_dir) if out_dir is not None else None,
        digest=digest,
        units=evaluator_units(evaluator),
    )
    manifest.update(
        status="complete",
        metrics=metrics,
        n_failed=result.n_failed,
        units=result.units,
        finished=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    )
    result.manifest = manifest
    if store is not None:
        result.save(store.dir)
    return result


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("inversim")
    except Exception:  # not installed (e.g. a source checkout on sys.path)
        return "unknown"


def load_sweep(out_dir: str | os.PathLike) -> SweepResult:
    """Read a finished sweep (``manifest.json`` + ``results.parquet``) from ``out_dir``.

    Raises
    ------
    FileNotFoundError
        If the directory holds no finished sweep.
    """
    out = Path(out_dir)
    manifest = json.loads((out / "manifest.json").read_text())
    if manifest.get("status") != "complete" or not (out / "results.parquet").exists():
        raise FileNotFoundError(
            f"{out} holds no finished sweep (status {manifest.get('status')!r}); run it again "
            f"with the same arguments to resume it"
        )
    import pyarrow.parquet as pq

    names = list(manifest["parameters"])
    records = pq.read_table(out / "results.parquet").to_pylist()
    spec = SweepSpec.from_manifest(manifest["spec"])
    param_rows = [{p: rec[p] for p in names} for rec in records]
    table = _build_table(_raw_from_records(records, names), param_rows, names)
    metrics = [c for c in table.columns if c not in (*_RESERVED, *names)]
    return SweepResult(
        table=table,
        spec=spec,
        parameters=names,
        metrics=metrics,
        base=dict(manifest.get("base") or {}),
        out_dir=out,
        digest=manifest["hash"],
        units=dict(manifest.get("units") or {}),
        manifest=manifest,
    )
