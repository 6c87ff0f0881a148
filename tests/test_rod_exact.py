"""Rod model: exact constant-strain states, wrench signs and global equilibrium."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import RodProperties, solve_path, solve_static

L = 0.8
PROPS = RodProperties(EA=2e6, EI1=0.6, EI2=1.7, GJ=0.45, rho_L=0.0, length=L)
ZERO_G = (0.0, 0.0, 0.0)
A0 = (np.array([0.1, -0.2, 0.3]), Rotation.from_euler("xyz", [0.3, -0.5, 0.9]).as_matrix())


def _arc_pose(axis: int, theta: float):
    """Pose of end B for a circular arc from A0 bent by theta about material axis d1/d2."""
    p0, r0 = A0
    w = np.zeros(3)
    w[axis] = theta
    rad = L / theta
    if axis == 0:   # rotation about d1 turns d3 towards -d2
        local = np.array([0.0, -(1 - np.cos(theta)) * rad, np.sin(theta) * rad])
    else:           # rotation about d2 turns d3 towards +d1
        local = np.array([(1 - np.cos(theta)) * rad, 0.0, np.sin(theta) * rad])
    return p0 + r0 @ local, r0 @ Rotation.from_rotvec(w).as_matrix()


def _local(w, r0):
    return np.concatenate([r0.T @ w[:3], r0.T @ w[3:]])


@pytest.mark.parametrize("axis, stiffness", [(0, PROPS.EI1), (1, PROPS.EI2)])
def test_pure_bending_exact(axis, stiffness):
    thetas = [0.3, 0.6, 0.9, 1.2]
    sols = solve_path(PROPS, 40, [A0] * len(thetas), [_arc_pose(axis, t) for t in thetas],
                      gravity=ZERO_G)
    for theta, sol in zip(thetas, sols, strict=True):
        assert sol.converged, sol.reason
        m_ref = stiffness * theta / L
        wa = _local(sol.wrench_a, A0[1])
        expected = np.zeros(6)
        expected[3 + axis] = m_ref     # cable bends A's frame along +theta about d_axis
        assert np.abs(wa - expected).max() <= 1e-6 * m_ref
        assert sol.curvature == pytest.approx(theta / L, rel=1e-9)
        assert np.abs(sol.wrench_a + sol.wrench_b).max() < 1e-6 * m_ref  # no force: T_A=-T_B


def test_torsion_exact():
    for phi in (0.5, 1.5):
        pb = A0[0] + L * A0[1][:, 2]
        rb = A0[1] @ Rotation.from_rotvec([0.0, 0.0, phi]).as_matrix()
        sol = solve_path(PROPS, 30, [A0], [(pb, rb)], gravity=ZERO_G)[0]
        assert sol.converged
        wa = _local(sol.wrench_a, A0[1])
        t_ref = PROPS.GJ * phi / L
        assert np.abs(wa - [0, 0, 0, 0, 0, t_ref]).max() <= 1e-6 * t_ref


def test_stretch_exact():
    dl = 2e-3
    pb = A0[0] + (L + dl) * A0[1][:, 2]
    sol = solve_path(PROPS, 30, [A0], [(pb, A0[1])], gravity=ZERO_G)[0]
    assert sol.converged and sol.overstretch
    wa = _local(sol.wrench_a, A0[1])
    f_ref = PROPS.EA * dl / L
    assert np.abs(wa - [0, 0, f_ref, 0, 0, 0]).max() <= 1e-6 * f_ref   # pulls A along +d3
    assert any("overstretch" in w for w in sol.warnings)


def _general_path():
    ra = [Rotation.from_euler("xyz", [0.1 * k, 0.05 * k, -0.1 * k]).as_matrix()
          for k in range(5)]
    pa = [np.array([0.0, 0.02 * k, 0.0]) for k in range(5)]
    rb = [Rotation.from_euler("xyz", [np.pi * (0.8 + 0.03 * k), 0.2 + 0.1 * k, 0.3]).as_matrix()
          for k in range(5)]
    pb = [np.array([0.25 + 0.02 * k, 0.1, 0.15 - 0.03 * k]) for k in range(5)]
    return list(zip(pa, ra, strict=True)), list(zip(pb, rb, strict=True))


def test_global_equilibrium_3d_with_gravity():
    props = RodProperties(EA=5e6, EI1=0.3, EI2=0.5, GJ=0.25, rho_L=0.4, length=0.6)
    a, b = _general_path()
    g = np.array([0.0, 0.0, -9.81])
    sols = solve_path(props, 60, a, b, gravity=g)
    weight = props.rho_L * props.length * g
    for sol, (pa, _), (pb, _) in zip(sols, a, b, strict=True):
        assert sol.converged, sol.reason
        f_sum = sol.wrench_a[:3] + sol.wrench_b[:3]
        assert np.abs(f_sum - weight).max() < 1e-8 * (1 + np.abs(sol.wrench_a).max())
        # moments about the world origin: clamp torques + clamp forces + node weights
        node_w = np.tile(props.rho_L * props.length / 60 * g, (61, 1))
        node_w[[0, -1]] *= 0.5
        m_w = np.cross(sol.centerline, node_w).sum(axis=0)
        m_sum = (sol.wrench_a[3:] + np.cross(pa, sol.wrench_a[:3]) + sol.wrench_b[3:]
                 + np.cross(pb, sol.wrench_b[:3]))
        assert np.abs(m_sum - m_w).max() < 1e-8 * (1 + np.abs(sol.wrench_a).max())
        # the clamp force equals the boundary sectional force plus the end node weight
        assert np.allclose(sol.wrench_a[:3], sol.section_forces[0] + node_w[0], atol=1e-9)
        assert np.allclose(sol.wrench_b[:3], -sol.section_forces[-1] + node_w[-1], atol=1e-9)
        assert sol.stable
        assert np.allclose(sol.centerline[0], pa) and np.allclose(sol.centerline[-1], pb)


def test_wrench_is_energy_gradient_wrt_clamp_pose():
    """Finite differences of the equilibrium energy w.r.t. clamp B's pose."""
    props = RodProperties(EA=1e5, EI1=0.3, EI2=0.5, GJ=0.25, rho_L=0.4, length=0.6)
    a, b = _general_path()
    base = solve_path(props, 40, a[:1], b[:1])[0]
    state = None
    eps = 1e-6
    fd = np.zeros(6)
    pb, rb = b[0]
    for j in range(6):
        e = []
        for sgn in (1, -1):
            d = np.zeros(3)
            d[j % 3] = sgn * eps
            pose = (pb + d, rb) if j < 3 else (pb, Rotation.from_rotvec(d).as_matrix() @ rb)
            from solver.rod.statics import RodState
            state = RodState(base.node_frames, base.centerline)
            res = solve_static(props, 40, a[0], pose, initial_state=state)
            assert res.converged
            e.append(res.energy)
        fd[j] = -(e[0] - e[1]) / (2 * eps)
    assert np.abs(fd - base.wrench_b).max() < 1e-5 * np.abs(base.wrench_b).max()


def test_analytic_hessian_matches_finite_differences():
    """Exact element Hessians agree with central differences of the analytic gradient,
    also for large relative rotations (closed-form branch) and off-equilibrium chords."""
    from solver.rod import energy as en
    from solver.rod.geometry import expm
    from solver.rod.model import Discretization

    disc = Discretization.build(PROPS, 12)
    rng = np.random.default_rng(3)
    r = A0[1] @ expm(rng.normal(size=(13, 3)) * 0.5)
    x = np.cumsum(r[:, :, 2] * disc.h * 1.001, axis=0) + rng.normal(size=(13, 3)) * 1e-4
    _, _, et = en.gradient(disc, r, x, disc.node_loads(np.array([0.0, 0.0, -9.81])))
    h_fd = en.element_hessians(disc, r, x, et, 1e-5, True)
    h_an = en.element_hessians_analytic(disc, r, et)
    assert np.abs(h_an - h_fd).max() < 1e-8 * np.abs(h_fd).max()
    rot = np.abs(h_an - h_fd)[:, :6, :6].max()
    assert rot < 1e-7 * np.abs(h_fd[:, :6, :6]).max()
