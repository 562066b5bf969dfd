"""``chain4``: four bars hanging in series from a point driven around a circle.

A benchmark of the engine (issue: planar constrained multibody engine).  Planar, gravity
9.81 m/s^2 along -Y.  The support point moves clockwise on a circle of radius
``R = 0.147`` m about the origin, starting at the top, at 0.457 m/s (the paper's chain speed
on its gear radius): ``S(t) = R (cos(pi/2 - w t), sin(pi/2 - w t))``, ``w = 0.457 / 0.147``.
Four uniform slender bars (lengths 0.07, 0.09, 0.08, 0.06 m; masses 0.03, 0.08, 0.10, 1.6 kg;
``I = m L^2 / 12``) hang from it by revolute joints, each with a rotational spring-damper
(0.5 N m/rad, 0.01 N m s/rad, neutral at the initial angle; joint 0 on bar 1's absolute
angle).  Initially every bar hangs straight down and moves with ``dS/dt(0)``.

Example
-------
>>> from inversim.models.chain4 import build, tip
>>> from inversim.engine import simulate
>>> result = simulate(build(), 2.0, t_eval=[2.0])
>>> [round(float(v), 6) for v in tip(result)[-1]]
[-0.039248, -0.151827]
"""

from __future__ import annotations

import math

import numpy as np

from ..engine import CircularArc, System

RADIUS = 0.147
SPEED = 0.457
LENGTHS = (0.07, 0.09, 0.08, 0.06)
MASSES = (0.03, 0.08, 0.10, 1.6)
STIFFNESS = 0.5
DAMPING = 0.01


def build(lengths=LENGTHS, masses=MASSES, stiffness=STIFFNESS, damping=DAMPING,
          radius=RADIUS, speed=SPEED) -> System:
    """The chain4 system (bars ``bar1`` .. ``bar4``, joints ``joint0`` .. ``joint3``)."""
    system = System(name="chain4")
    circle = CircularArc((0.0, 0.0), radius, math.pi / 2, -2.0 * math.pi)
    velocity = (speed, 0.0)  # dS/dt at the top of a clockwise circle
    top = np.array([0.0, radius])
    bars = []
    for i, (length, mass) in enumerate(zip(lengths, masses, strict=True)):
        centre = top - (0.0, length / 2)
        bar = system.add_body(
            f"bar{i + 1}", mass=mass, inertia=mass * length**2 / 12, position=tuple(centre),
            angle=-math.pi / 2, velocity=velocity,
            markers={"top": (-length / 2, 0.0), "bottom": (length / 2, 0.0)},
        )
        bars.append(bar)
        top = top - (0.0, length)
    system.add_driven_point("joint0", bars[0], "top", circle, speed=speed)
    system.add_rotational_spring_damper("spring0", system.ground, bars[0], stiffness, damping)
    for i in range(1, len(bars)):
        system.add_revolute(f"joint{i}", bars[i - 1], "bottom", bars[i], "top")
        system.add_rotational_spring_damper(f"spring{i}", bars[i - 1], bars[i], stiffness,
                                            damping)
    return system


def tip(result) -> np.ndarray:
    """Ground position ``(n, 2)`` of the free end of the last bar."""
    last = result.compiled.system.bodies[-1].name
    return result.point(last, "bottom")
