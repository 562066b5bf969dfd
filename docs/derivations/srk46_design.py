"""How the coefficients of ``inversim.engine.integrators.srk46`` were found (rerun: ~2 min).

    python docs/derivations/srk46_design.py

1. chain4's linearized spectrum (central differences of the right-hand side along a run;
   the same at every time to ~15 %): real -360 and -140 1/s, -42 +- 84j, -7 +- 43j, +-6j.
2. The stability polynomial of a six-stage fourth-order method is
   ``R(z) = sum_{k<=4} z^k / k! + g5 z^5 + g6 z^6``.  ``g5, g6`` minimize ``max |R|`` over the
   real segment [-9, -1] and the oscillatory eigenvalues times h = 20 ms and 26 ms
   (differential evolution); the result: ``max |R| = 0.87`` there, stable on [-9.03, 0].
3. The tableau (15 entries of A, 6 of b; c = A 1) solves the eight fourth-order conditions
   and ``b^T A^3 c = g5``, ``b^T A^4 c = g6``, minimizing the squared fifth-order error
   coefficients plus 1e-6 times the squared coefficients (SLSQP from random starts; the
   best of ten kept).  Different scipy versions may land on another, equally valid tableau:
   the shipped one is checked on its own by ``tests/test_engine_analytic.py``.
"""

from math import factorial

import numpy as np
from scipy.optimize import differential_evolution, minimize

S = 6
H = 0.020  # s
SPECTRUM = np.array([-42 + 84j, -42 - 84j, -7 + 43j, -7 - 43j])  # 1/s, the oscillatory part


def amplification(z, g):
    return sum(z**k / factorial(k) for k in range(5)) + sum(
        gk * z ** (5 + j) for j, gk in enumerate(g))


def stability_coefficients():
    pts = np.concatenate([-np.linspace(1.0, 9.0, 400), SPECTRUM * H, SPECTRUM * H * 1.3])
    r = differential_evolution(lambda g: np.max(np.abs(amplification(pts, g))),
                               [(-0.02, 0.02)] * (S - 4), seed=2, tol=1e-12, maxiter=500,
                               popsize=50)
    return r.x


LOWER = np.tril_indices(S, -1)


def unpack(v):
    a = np.zeros((S, S))
    a[LOWER] = v[:len(LOWER[0])]
    return a, v[len(LOWER[0]):]


def order_conditions(v, g):
    a, b = unpack(v)
    c = a.sum(axis=1)
    ac = a @ c
    eq = [b.sum() - 1, b @ c - 1 / 2, b @ c**2 - 1 / 3, b @ ac - 1 / 6, b @ c**3 - 1 / 4,
          b @ (c * ac) - 1 / 8, b @ (a @ c**2) - 1 / 12, b @ (a @ ac) - 1 / 24]
    eq += [b @ np.linalg.matrix_power(a, k) @ c - g[k - 3] for k in range(3, S - 1)]
    return np.array(eq)


def fifth_order_errors(v):
    a, b = unpack(v)
    c = a.sum(axis=1)
    ac = a @ c
    return np.array([
        (b @ c**4 - 1 / 5) / 24, (b @ (c**2 * ac) - 1 / 10) / 2, (b @ (c * (a @ c**2)) - 1 / 15) / 2,
        b @ (c * (a @ ac)) - 1 / 30, (b @ ac**2 - 1 / 20) / 2, (b @ (a @ c**3) - 1 / 20) / 6,
        b @ (a @ (c * ac)) - 1 / 40, (b @ (a @ (a @ c**2)) - 1 / 60) / 2])


def main():
    g = stability_coefficients()
    rng = np.random.default_rng(0)
    n = len(LOWER[0]) + S
    best = None
    for _ in range(10):
        res = minimize(lambda v: np.sum(fifth_order_errors(v)**2) + 1e-6 * np.sum(v**2),
                       rng.normal(0.0, 0.3, n), method="SLSQP",
                       constraints=[{"type": "eq", "fun": order_conditions, "args": (g,)}],
                       options={"maxiter": 2000, "ftol": 1e-16})
        if res.success and np.max(np.abs(order_conditions(res.x, g))) < 1e-12 and (
                best is None or res.fun < best.fun):
            best = res
    a, b = unpack(best.x)
    np.set_printoptions(precision=17, linewidth=100)
    print("g5, g6 =", g)
    print("A =", a, sep="\n")
    print("b =", b)


if __name__ == "__main__":
    main()
