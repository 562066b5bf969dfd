"""Named, documented, unit-aware parameters of a ready model.

Every parameter has a name that explains itself (``pallet_spring_stiffness``), the paper's
symbol (``k_p``, accepted as an alias), an SI unit, the unit it is usually quoted in (mm,
deg), a default, a meaning, and bounds.  Values come in as numbers (SI) or strings with a
unit (``"4.68 kN/m"``); everything bad fails before a run with a message naming the
parameter, the value and what is valid.

Example
-------
>>> from inversim.models.parameters import Parameter, ParameterSet
>>> spec = [Parameter("link_length", "d1", 0.100, "m", "mm", "connecting link length",
...                   minimum=0.0, exclusive_minimum=True)]
>>> p = ParameterSet(spec).updated({"d1": "111 mm"})
>>> p["link_length"]
0.111
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..units import UnitError, format_quantity, parse_quantity


class ParameterError(ValueError):
    """A parameter value that cannot be used."""


@dataclass(frozen=True)
class Parameter:
    """One model parameter.

    Parameters
    ----------
    name : str
        Self-explaining name, used in configs, ``--set`` and sweeps.
    symbol : str
        The paper's symbol (an accepted alias), or ``""``.
    default : float or str
        Default value in SI (or a string choice for ``choices`` parameters).
    unit : str
        SI unit (a key of :data:`inversim.units.UNITS`), ``"1"`` for pure numbers.
    display_unit : str
        The unit it is shown and written in (the paper's), e.g. ``"mm"``.
    description : str
        What it means, and where the default comes from.
    minimum, maximum : float, optional
        Bounds in SI; ``exclusive_minimum`` makes the minimum strict.
    group : str
        ``"design"``, ``"operation"``, ``"bird"``, ``"simulation"``...
    source : str
        ``"paper"`` (Section 4 of the paper), ``"chosen"`` (a documented choice).
    choices : tuple of str, optional
        For a categorical parameter.
    """

    name: str
    symbol: str
    default: Any
    unit: str
    display_unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    group: str = "design"
    source: str = "paper"
    choices: tuple[str, ...] | None = None
    auto: str | None = None  # a word meaning "computed by the model" (stored as NaN)

    def parse(self, value: Any) -> Any:
        """Value in SI (or the choice), validated; raises :class:`ParameterError`."""
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(
                    f"{self.name} = {value!r}; valid: {', '.join(map(repr, self.choices))}")
            return value
        if self.auto is not None and (value == self.auto or (isinstance(value, float)
                                                             and math.isnan(value))):
            return math.nan
        try:
            x = parse_quantity(value, self.unit, name=self.name)
        except UnitError as exc:
            raise ParameterError(str(exc)) from None
        self.check(x)
        return x

    def check(self, x: float) -> None:
        shown = self.show(x)
        if self.minimum is not None:
            if (x <= self.minimum) if self.exclusive_minimum else (x < self.minimum):
                rel = ">" if self.exclusive_minimum else ">="
                raise ParameterError(
                    f"{self.name} ({self.symbol or 'no symbol'}) = {shown}; it must be {rel} "
                    f"{self.show(self.minimum)} ({self.description})")
        if self.maximum is not None and x > self.maximum:
            raise ParameterError(
                f"{self.name} ({self.symbol or 'no symbol'}) = {shown}; it must be <= "
                f"{self.show(self.maximum)} ({self.description})")

    def show(self, x: Any) -> str:
        """Text in the display unit, e.g. ``'111 mm'``."""
        if self.choices is not None or isinstance(x, str):
            return str(x)
        if self.auto is not None and isinstance(x, float) and math.isnan(x):
            return self.auto
        if self.unit == "1":
            return f"{x:.12g}"
        return format_quantity(x, self.unit, self.display_unit)


class ParameterSet(Mapping):
    """Values of a list of parameters: defaults plus overrides, all in SI.

    Accepts names and the paper's symbols as keys; ``updated`` returns a new set.
    """

    def __init__(self, spec: Iterable[Parameter], values: Mapping[str, Any] | None = None):
        self.spec = {p.name: p for p in spec}
        self.aliases = {p.symbol: p.name for p in self.spec.values() if p.symbol}
        self._values = {n: p.default for n, p in self.spec.items()}
        if values:
            self._values.update(self._resolve(values))

    def resolve_name(self, key: str) -> str:
        if key in self.spec:
            return key
        if key in self.aliases:
            return self.aliases[key]
        close = [n for n in self.spec if key.lower() in n.lower()][:5]
        hint = f"; did you mean {', '.join(close)}?" if close else \
            "; `inversim params` lists them all"
        raise ParameterError(f"unknown parameter {key!r}{hint}")

    def _resolve(self, values: Mapping[str, Any]) -> dict[str, Any]:
        out = {}
        for k, v in values.items():
            name = self.resolve_name(k)
            out[name] = self.spec[name].parse(v)
        return out

    def updated(self, values: Mapping[str, Any]) -> ParameterSet:
        new = ParameterSet(self.spec.values())
        new._values = dict(self._values)
        new._values.update(self._resolve(values))
        return new

    def __getitem__(self, key: str) -> Any:
        return self._values[self.resolve_name(key)]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def to_si(self, name: str, value: Any) -> float:
        return self.spec[self.resolve_name(name)].parse(value)

    # ------------------------------------------------------------- config files
    def to_toml(self, header: str = "") -> str:
        """TOML text that reproduces these values when read back (values with units)."""
        lines = [f"# {line}" for line in header.splitlines()] if header else []
        groups: dict[str, list[Parameter]] = {}
        for p in self.spec.values():
            groups.setdefault(p.group, []).append(p)
        for group, params in groups.items():
            lines += ["", f"[{group}]"]
            for p in params:
                v = self._values[p.name]
                sym = f" ({p.symbol})" if p.symbol else ""
                lines.append(f"# {p.description}{sym}; {p.source}")
                if isinstance(v, str) or (p.auto is not None and math.isnan(v)):
                    lines.append(f'{p.name} = "{p.show(v)}"')
                elif p.unit == "1":
                    lines.append(f"{p.name} = {_num(v)}")
                else:
                    lines.append(f'{p.name} = "{p.show(v)}"')
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, spec: Iterable[Parameter], path: str | Path) -> ParameterSet:
        """Read a design file: tables are groups (optional), keys are names or symbols."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ParameterError(f"design file {str(path)!r} does not exist") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"design file {str(path)!r} is not valid TOML: {exc}") from None
        flat: dict[str, Any] = {}
        for k, v in data.items():
            if isinstance(v, dict):
                flat.update(v)
            else:
                flat[k] = v
        try:
            return cls(spec, flat)
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None

    def table(self) -> list[dict[str, str]]:
        """Rows for ``inversim params``: name, symbol, value, unit, source, meaning."""
        return [{"name": p.name, "symbol": p.symbol, "value": p.show(self._values[p.name]),
                 "default": p.show(p.default), "unit": p.display_unit, "group": p.group,
                 "source": p.source, "meaning": p.description} for p in self.spec.values()]


def _num(v: float) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if math.isfinite(v) and float(v).is_integer() and abs(v) < 1e15:
        return f"{v:.1f}"
    return repr(float(v))
