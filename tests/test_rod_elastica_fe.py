"""Rod FE vs the independent elastica references: cantilevers, U-bend, mesh convergence."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_rod_elastica import cantilever, ubend

from solver.rod import RodProperties, solve_path, solve_static

# horizontal cantilever along world x, load in -z: d3 = x, d1 = z, d2 = d3 x d1 = -y... use
# d1 = y, d2 = z so that bending under a z-load is about d1 (EI1)
R_CANT = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def _tip_deflection(load: float, n: int, ea: float = 1e9) -> float:
    props = RodProperties(EA=ea, EI1=1.0, EI2=3.0, GJ=0.8, rho_L=0.0, length=1.0)
    state = None
    for frac in np.linspace(0.25, 1.0, 4):   # load continuation
        res = solve_static(props, n, (np.zeros(3), R_CANT), None, gravity=(0, 0, 0),
                           initial_state=state, tip_force=np.array([0.0, 0.0, -load * frac]))
        assert res.converged, res.reason
        state = res.state
    # the free-end wrench balance: the clamp carries the tip load
    assert res.wrench_a[:3] == pytest.approx([0.0, 0.0, -load], abs=1e-9 * load)
    return -res.state.positions[-1, 2]


@pytest.mark.parametrize("load, mattiasson", [(1.0, 0.30172), (2.0, 0.49346), (5.0, 0.71379),
                                              (10.0, 0.81061)])
def test_cantilever_tip_load(load, mattiasson):
    ref = -cantilever(1.0, 1.0, tip_force=(0.0, -load))["tip"][1]
    v = _tip_deflection(load, 100)
    assert v == pytest.approx(mattiasson, rel=5e-3)      # literature, 5 digits
    assert v == pytest.approx(ref, rel=5e-3)
    assert abs(v - ref) / ref < 2e-4                       # actual FE error at N = 100


def test_heavy_cantilever_gravity():
    props = RodProperties(EA=1e9, EI1=1.0, EI2=3.0, GJ=0.8, rho_L=1.0 / 9.81, length=1.0)
    sol = solve_path(props, 100, [(np.zeros(3), R_CANT)], None, gravity=(0.0, 0.0, -9.81))[0]
    assert sol.converged and sol.wrench_b is None
    v = -sol.centerline[-1, 2]
    assert v == pytest.approx(0.1234714, rel=5e-3)
    assert v == pytest.approx(-cantilever(1.0, 1.0, q=(0.0, -1.0))["tip"][1], rel=2e-4)
    # clamp carries the weight; moment about A equals the weight's moment
    assert sol.wrench_a[:3] == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)


def _ubend_path(distances, length=0.5):
    """Straight up (+z), end B swung over +x into a U (tangent -z), then ends closer."""
    a, b = [], []
    k = 12
    for i in range(1, k + 1):
        w = i / k
        a.append((np.zeros(3), np.eye(3)))
        b.append(((1 - w) * np.array([0.0, 0.0, length]) + w * np.array([distances[0], 0, 0]),
                  Rotation.from_rotvec([0.0, np.pi * w, 0.0]).as_matrix()))
    for d in distances[1:]:
        a.append((np.zeros(3), np.eye(3)))
        b.append((np.array([d, 0.0, 0.0]), Rotation.from_rotvec([0.0, np.pi, 0.0]).as_matrix()))
    return a, b


def test_ubend_against_elastica():
    props = RodProperties(EA=1e8, EI1=1.0, EI2=1.0, GJ=0.8, rho_L=0.0, length=0.5)
    dists = [0.2, 0.15, 0.1]
    a, b = _ubend_path(dists)
    sols = solve_path(props, 100, a, b, gravity=(0, 0, 0))
    assert all(s.converged for s in sols)
    for d, sol in zip(dists, sols[11:], strict=True):
        ref = ubend(d)
        f_ref = np.linalg.norm(ref["force"])
        assert np.linalg.norm(sol.wrench_a[:3]) == pytest.approx(f_ref, rel=5e-3)
        assert np.linalg.norm(sol.wrench_a[3:]) == pytest.approx(abs(ref["moment0"]), rel=5e-3)
        assert np.linalg.norm(sol.wrench_b[3:]) == pytest.approx(abs(ref["momentL"]), rel=5e-3)
        assert abs(np.linalg.norm(sol.wrench_a[:3]) / f_ref - 1) < 1e-3
    # the brief's reference values
    assert np.linalg.norm(sols[11].wrench_a[:3]) == pytest.approx(68.161, rel=1e-3)
    assert np.linalg.norm(sols[11].wrench_a[3:]) == pytest.approx(1.6613, rel=5e-3)
    assert np.linalg.norm(sols[13].wrench_a[:3]) == pytest.approx(110.890, rel=1e-3)
    assert np.linalg.norm(sols[13].wrench_a[3:]) == pytest.approx(6.9848, rel=5e-3)


def test_mesh_convergence_second_order():
    ref = -cantilever(1.0, 1.0, tip_force=(0.0, -2.0))["tip"][1]
    ns = [10, 20, 40, 80]
    errs = [abs(_tip_deflection(2.0, n) - ref) for n in ns]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.8), (errs, orders)
    assert np.all(orders < 2.3), (errs, orders)
