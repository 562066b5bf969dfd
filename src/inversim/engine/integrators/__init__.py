"""Explicit Runge-Kutta tableaus.  A solver is one small file defining a ``TABLEAU``;
register it in ``METHODS``.  The stepping loop (``inversim.engine.integrate``) is shared.
"""

from __future__ import annotations

from collections import namedtuple

Tableau = namedtuple("Tableau", ["name", "c", "a", "b", "e", "p", "error_order", "adaptive"])
"""``c``, ``a``, ``b``: the Butcher tableau; ``e``: weights of the embedded error estimate
(``b - b_hat``, empty for fixed-step methods); ``p``: dense-output polynomial coefficients
(``stages x degree``; empty means cubic Hermite on the step's end values); ``error_order``:
the exponent in the step-size controller (the lower order + 1)."""

from . import dopri5, rk4, srk46, tsit5  # noqa: E402

METHODS = {
    "dopri5": dopri5.TABLEAU, "tsit5": tsit5.TABLEAU, "rk4": rk4.TABLEAU, "srk46": srk46.TABLEAU,
}
