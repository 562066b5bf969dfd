"""Exact periods of simple and compound pendulums.

Conventions
-----------
SI units throughout; gravity ``g`` acts along -Y. The amplitude is the
maximum angular excursion from the downward vertical, in radians (the sign is
irrelevant). Periods are in seconds.

The exact period of a pendulum released from rest at amplitude ``theta0`` is

``T = 4 sqrt(L_eq / g) K(k),  k = sin(theta0 / 2)``,

where ``K`` is the complete elliptic integral of the first kind with modulus
``k``. :func:`scipy.special.ellipk` takes the *parameter* ``m = k^2``, which is
what is passed here.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ellipk


def _check_amplitude(amplitude):
    a = np.abs(np.asarray(amplitude, dtype=float))
    if np.any(a >= np.pi):
        raise ValueError(
            "amplitude must be smaller than pi (the pendulum must not go over the top)"
        )
    return a


def exact_period(length, amplitude, g=9.81):
    """Exact period of a simple (point-mass) pendulum.

    Parameters
    ----------
    length : float or array_like
        Distance from the pivot to the point mass, m.
    amplitude : float or array_like
        Amplitude from the downward vertical, rad, ``|amplitude| < pi``.
    g : float, optional
        Gravitational acceleration, m/s^2 (default 9.81).

    Returns
    -------
    float or ndarray
        Period, s: ``4 sqrt(L/g) K(m = sin^2(amplitude/2))``.
    """
    a = _check_amplitude(amplitude)
    return 4.0 * np.sqrt(np.asarray(length, dtype=float) / g) * ellipk(np.sin(a / 2.0) ** 2)


def compound_exact_period(length_to_com, inertia_about_pivot, mass, amplitude, g=9.81):
    """Exact period of a compound (rigid-body) pendulum.

    Parameters
    ----------
    length_to_com : float or array_like
        Distance ``d`` from the pivot to the centre of mass, m.
    inertia_about_pivot : float or array_like
        Moment of inertia ``I_O`` about the pivot axis, kg m^2 (for a uniform
        bar of length ``L`` pivoted at one end, ``m L^2 / 3``).
    mass : float or array_like
        Mass, kg.
    amplitude : float or array_like
        Amplitude from the downward vertical, rad, ``|amplitude| < pi``.
    g : float, optional
        Gravitational acceleration, m/s^2 (default 9.81).

    Returns
    -------
    float or ndarray
        Period, s: that of a simple pendulum of equivalent length
        ``I_O / (m d)``.
    """
    eq_length = np.asarray(inertia_about_pivot, dtype=float) / (
        np.asarray(mass, dtype=float) * np.asarray(length_to_com, dtype=float)
    )
    return exact_period(eq_length, amplitude, g)
