"""Rod model: column buckling, post-buckling, full twist, flags and input errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_rod_elastica import clamped

from solver.errors import InputError
from solver.rod import (
    Cancelled,
    PathOptions,
    RodProperties,
    SolverOptions,
    solve_path,
    solve_static,
)

I3 = np.eye(3)
ZERO_G = (0.0, 0.0, 0.0)


def test_clamped_clamped_buckling_load():
    """Largest compression with a stable straight equilibrium -> 4 pi^2 EI / L^2."""
    props = RodProperties(EA=1e5, EI1=1.0, EI2=1.5, GJ=0.8, rho_L=0.0, length=1.0)
    p_cr = 4 * np.pi**2 * props.EI1 / props.length**2
    one_step = SolverOptions(max_iterations=1)

    def stable(shortening: float) -> tuple[bool, float]:
        res = solve_static(props, 100, (np.zeros(3), I3),
                           (np.array([0.0, 0.0, 1.0 - shortening]), I3), gravity=ZERO_G,
                           options=one_step)
        return res.converged, (np.linalg.norm(res.wrench_a[:3]) if res.converged else np.nan)

    lo, hi = 0.0, 2.0 * p_cr / props.EA
    f_lo = 0.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        ok, f = stable(mid)
        if ok:
            lo, f_lo = mid, f
        else:
            hi = mid
    assert f_lo == pytest.approx(p_cr, rel=5e-3)
    assert f_lo == pytest.approx(props.EA * lo, rel=1e-9)    # straight: force = EA * dL / L


def test_post_buckled_against_elastica():
    props = RodProperties(EA=1e7, EI1=1.0, EI2=1.5, GJ=0.8, rho_L=0.0, length=1.0)
    shortenings = np.linspace(0.01, 0.1, 10)
    sols = solve_path(props, 100, [(np.zeros(3), I3)] * 10,
                      [(np.array([0.0, 0.0, 1.0 - s]), I3) for s in shortenings],
                      gravity=ZERO_G)
    assert all(s.converged and s.stable for s in sols)
    sol = sols[-1]
    ref = clamped(1.0, 1.0, (0.9, 0.0, 0.0), 0.0,
                  lambda s: 2 * np.sqrt(0.1) * np.sin(2 * np.pi * s), guess_force=(-40.0, 0.0))
    f_ref = np.linalg.norm(ref["force"])
    assert f_ref > 4 * np.pi**2          # post-buckled: above the critical load
    assert np.linalg.norm(sol.wrench_a[:3]) == pytest.approx(f_ref, rel=5e-3)
    assert np.linalg.norm(sol.wrench_a[3:]) == pytest.approx(abs(ref["moment0"]), rel=5e-3)
    # buckled about the soft axis d1: displacement along d2 (world y), none along x
    assert np.abs(sol.centerline[:, 1]).max() > 0.1
    assert np.abs(sol.centerline[:, 0]).max() < 1e-6


def test_full_twist_keeps_torque():
    props = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.5, rho_L=0.0, length=1.0)
    angles = np.linspace(np.pi / 4, 2 * np.pi, 8)
    rb = [Rotation.from_rotvec([0.0, 0.0, a]).as_matrix() for a in angles]
    sols = solve_path(props, 50, [(np.zeros(3), I3)] * 8,
                      [(np.array([0.0, 0.0, 1.0]), r) for r in rb], gravity=ZERO_G)
    for a, sol in zip(angles, sols, strict=True):
        assert sol.converged
        assert sol.wrench_a[5] == pytest.approx(props.GJ * a, rel=1e-6)
        assert sol.wrench_b[5] == pytest.approx(-props.GJ * a, rel=1e-6)
    assert np.allclose(rb[-1], I3, atol=1e-12)    # same clamp pose as at the start, torque kept


def test_overstretch_flag():
    props = RodProperties(EA=1e4, EI1=1.0, EI2=1.0, GJ=0.5, rho_L=0.1, length=1.0)
    sol = solve_path(props, 20, [(np.zeros(3), I3)], [(np.array([0.0, 0.0, 1.05]), I3)])[0]
    assert sol.overstretch and sol.converged
    assert any("overstretch" in w for w in sol.warnings)


def test_non_convergence_reported_as_nan():
    props = RodProperties(EA=1e7, EI1=1.0, EI2=2.0, GJ=0.5, rho_L=0.0, length=1.0)
    opts = PathOptions(newton=SolverOptions(max_iterations=2), min_step=0.25)
    rb = Rotation.from_rotvec([0.0, 2.5, 0.0]).as_matrix()
    sols = solve_path(props, 40, [(np.zeros(3), I3)] * 2,
                      [(np.array([0.3, 0.0, 0.2]), rb), (np.array([0.3, 0.0, 0.1]), rb)],
                      gravity=ZERO_G, options=opts)
    for sol in sols:
        assert not sol.converged
        assert sol.reason
        assert np.all(np.isnan(sol.wrench_a)) and np.all(np.isnan(sol.wrench_b))
        assert np.isnan(sol.energy)


def test_progress_and_cancel():
    props = RodProperties(EA=1e6, EI1=1.0, EI2=1.0, GJ=0.5, rho_L=0.1, length=1.0)
    a = [(np.zeros(3), I3)] * 3
    b = [(np.array([0.0, 0.0, 1.0]), I3)] * 3
    seen = []
    solve_path(props, 10, a, b, progress=lambda d, t: seen.append((d, t)))
    assert seen == [(1, 3), (2, 3), (3, 3)]
    with pytest.raises(Cancelled):
        solve_path(props, 10, a, b, cancel=lambda: True)


@pytest.mark.parametrize("kwargs, field", [({"EA": 0.0}, "EA"), ({"EI1": -1.0}, "EI1"),
                                           ({"GJ": float("nan")}, "GJ"),
                                           ({"length": 0.0}, "length"),
                                           ({"rho_L": -1.0}, "rho_L")])
def test_bad_properties(kwargs, field):
    base = {"EA": 1e6, "EI1": 1.0, "EI2": 1.0, "GJ": 0.5, "rho_L": 0.1, "length": 1.0}
    base.update(kwargs)
    with pytest.raises(InputError) as err:
        solve_path(RodProperties(**base), 10, [(np.zeros(3), I3)], None)
    assert err.value.field == field


def test_bad_inputs():
    props = RodProperties(EA=1e6, EI1=1.0, EI2=1.0, GJ=0.5, rho_L=0.1, length=1.0)
    with pytest.raises(InputError):
        solve_path(props, 1, [(np.zeros(3), I3)], None)
    with pytest.raises(InputError):
        solve_path(props, 10, [(np.zeros(3), I3)] * 2, [(np.zeros(3), I3)])
    with pytest.raises(InputError):
        solve_path(props, 10, [(np.zeros(3), 2 * I3)], None)


def test_mixed_newton_few_iterations_on_ubend():
    """Mixed Newton (end force kept as unknown) needs only a few iterations per waypoint."""
    from solver.rod import bench

    a, b = bench.ubend_path(10)
    sols = solve_path(bench.PROPS, 40, a, b, bench.GRAVITY)
    assert all(s.converged and s.stable for s in sols)
    assert np.median([s.iterations for s in sols[3:]]) <= 7   # 2 sub-steps per waypoint
