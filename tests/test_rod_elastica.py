"""Independent planar elastica reference (scipy solve_bvp) and its self-checks.

Used by the other rod tests as the reference; it shares no code with solver.rod.
Planar coordinates (X, Y), tangent angle psi, t = (cos psi, sin psi); internal force
n(s) (exerted by the part beyond s on the part before s) = F + q (L - s) with F the
force on the free end / at s = L and q the distributed load per length; moment
M = EI psi', M' = -(t x n).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_bvp


def _rhs(ei: float, q: np.ndarray, length: float):
    def f(s, y, p):
        fx = p[0] + q[0] * (length - s)
        fy = p[1] + q[1] * (length - s)
        c, sn = np.cos(y[2]), np.sin(y[2])
        return np.vstack([c, sn, y[3] / ei, -(c * fy - sn * fx)])
    return f


def cantilever(ei: float, length: float, tip_force=(0.0, 0.0), q=(0.0, 0.0),
               m: int = 201) -> dict:
    """Cantilever clamped at the origin along +X; dead tip force and distributed load."""
    q = np.asarray(q, float)
    tip = np.asarray(tip_force, float)

    def bc(ya, yb):
        return np.array([ya[0], ya[1], ya[2], yb[3]])

    s = np.linspace(0.0, length, m)
    best = None
    for k in (0.25, 0.5, 0.75, 1.0):  # load continuation inside the reference
        def fk(s_, y_, k=k):
            return _rhs(ei, q * k, length)(s_, y_, tip * k)
        y0 = best.sol(s) if best is not None else np.vstack([s, 0 * s, 0 * s, 0 * s])
        best = solve_bvp(fk, bc, s, y0, tol=1e-9, max_nodes=100000)
        assert best.success, best.message
    return {"tip": best.sol(length)[:2], "moment0": float(best.sol(0.0)[3]), "sol": best}


def clamped(ei: float, length: float, end: tuple[float, float, float],
            psi0: float, guess_psi, guess_force=(0.0, 0.0), m: int = 401,
            previous: dict | None = None) -> dict:
    """Both ends clamped: start at origin with angle psi0, end at (X, Y, psi) = end."""
    q = np.zeros(2)

    def bc(ya, yb, p):
        return np.array([ya[0], ya[1], ya[2] - psi0, yb[0] - end[0], yb[1] - end[1],
                         yb[2] - end[2]])

    s = np.linspace(0.0, length, m)
    if previous is not None:
        y0 = previous["sol"].sol(s)
        p0 = previous["force"]
    else:
        psi = guess_psi(s)
        ds = np.diff(s)
        x = np.concatenate([[0.0], np.cumsum(np.cos(psi[:-1]) * ds)])
        y = np.concatenate([[0.0], np.cumsum(np.sin(psi[:-1]) * ds)])
        y0 = np.vstack([x, y, psi, ei * np.gradient(psi, s)])
        p0 = np.asarray(guess_force, float)
    sol = solve_bvp(_rhs(ei, q, length), bc, s, y0, p=p0, tol=1e-9, max_nodes=100000)
    assert sol.success, sol.message
    force = sol.p.copy()   # n(s) = F: force of the part beyond s on the part before
    return {"force": force, "moment0": float(sol.sol(0.0)[3]),
            "momentL": float(sol.sol(length)[3]), "sol": sol}


def ubend(distance: float, length: float = 0.5, ei: float = 1.0) -> dict:
    """180 deg loop: start up (+Y) at the origin, end at (distance, 0) pointing down.

    Solved by continuation in the end distance from 0.2 L... 0.4 L."""
    ref = None
    for d in sorted({0.4 * length, 0.2 * length, distance}, reverse=True):
        if d < distance:
            break
        ref = clamped(ei, length, (d, 0.0, -np.pi / 2), np.pi / 2,
                      lambda s: np.pi / 2 - 1.5 * np.pi * s / length,
                      guess_force=(-50.0, 0.0), previous=ref)
    return ref


@pytest.mark.parametrize("load, expected", [(1.0, 0.30172), (2.0, 0.49346), (5.0, 0.71379),
                                            (10.0, 0.81061)])
def test_reference_cantilever_matches_mattiasson(load, expected):
    ref = cantilever(1.0, 1.0, tip_force=(0.0, -load))
    assert -ref["tip"][1] == pytest.approx(expected, abs=1e-5)


def test_reference_heavy_cantilever():
    ref = cantilever(1.0, 1.0, q=(0.0, -1.0))
    assert -ref["tip"][1] == pytest.approx(0.1234714, abs=1e-6)


@pytest.mark.parametrize("distance, force, moment", [(0.2, 68.161, 1.6613),
                                                     (0.1, 110.890, 6.9848)])
def test_reference_ubend(distance, force, moment):
    ref = ubend(distance)
    assert np.linalg.norm(ref["force"]) == pytest.approx(force, rel=2e-5)
    assert abs(ref["moment0"]) == pytest.approx(moment, rel=2e-4)
