"""The planar constrained multibody engine.

Build a :class:`System` (bodies, joints, forces), then :func:`simulate` it; the result holds
coordinates, multipliers, joint reactions, residuals, energies and events.  The numerical
core (right-hand side, integrator, events, projection) is numba-compiled over the flat arrays
of :class:`~inversim.engine.types.Model`.
"""

from .assembly import AssemblyError, AssemblyReport, assemble
from .curves import CircularArc, CompositePath, Curve, EllipticalArc, Line, Spline
from .profiles import ConstantRate, SmoothRamp, Tabulated
from .result import Event, Result
from .simulate import SimulationError, simulate
from .system import Body, CompiledSystem, ModelError, System

__all__ = [
    "System", "Body", "CompiledSystem", "ModelError", "simulate", "SimulationError", "Result",
    "Event", "assemble", "AssemblyError", "AssemblyReport", "Curve", "Line", "CircularArc",
    "EllipticalArc", "CompositePath", "Spline", "ConstantRate", "Tabulated", "SmoothRamp",
]
