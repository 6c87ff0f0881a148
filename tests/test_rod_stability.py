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
    # a budget too small for any sub-step (2 iterations now converge here, with the
    # globalisation at the fitted force, docs/rod.md)
    opts = PathOptions(newton=SolverOptions(max_iterations=1), min_step=0.25)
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


def _straight_column(props: RodProperties, n: int, force: float, stability: str):
    """The straight clamped-clamped column at the end shortening of ``force`` (N) judged
    by one Newton iteration (the straight state is exact): converged iff stable."""
    return solve_static(props, n, (np.zeros(3), I3),
                        (np.array([0.0, 0.0, props.length * (1.0 - force / props.EA)]), I3),
                        gravity=ZERO_G,
                        options=SolverOptions(max_iterations=1, stability=stability))


def _euler_load(props: RodProperties, n: int, p_cr: float) -> float:
    """Largest compressive force (N) of a stable straight column: the shortening
    ``force L / EA`` bisected for ``force`` in [0.999, 1.001] p_cr to ~3e-8 relative."""
    def stable(force: float) -> bool:
        res = _straight_column(props, n, force, "auto")
        return res.converged and not res.neutral    # neutral: zero within round-off

    lo, hi = 0.999 * p_cr, 1.001 * p_cr
    assert stable(lo)
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    # the force of that state (the prescribed shortening times EA / L differs by ~3e-7)
    return float(np.linalg.norm(_straight_column(props, n, lo, "auto").wrench_a[:3]))


def test_euler_load_at_high_stiffness_contrast_keeps_converging():
    """Failure 9: with EA = 1e9 the Euler load stopped improving at 7.4e-5 (N = 400): the
    full [x, w] band's Cholesky resolves the lowest eigenvalue only to ~1.5e-3 eps
    (EA L^2 / EI) N^2. Decided on the condensed reduced Hessian (the default "auto" at this
    contrast) the error is the discretisation's 3.29 / N^2 (2.06e-5 at N = 400), second
    order on; the band alone (forced) still takes the straight column at 5e-5 above the
    true critical load (N = 400) for stable."""
    props = RodProperties(EA=1e9, EI1=1.0, EI2=1.5, GJ=0.8, rho_L=0.0, length=1.0)
    p_cr = 4 * np.pi**2 * props.EI1 / props.length**2
    err = {n: _euler_load(props, n, p_cr) / p_cr - 1.0 for n in (200, 400)}
    assert 0.0 < err[400] < 2.1e-5
    assert err[200] / err[400] == pytest.approx(4.0, rel=0.01)        # second order
    above = p_cr * (1.0 + 5e-5)
    assert not _straight_column(props, 400, above, "auto").converged
    assert _straight_column(props, 400, above, "band").converged       # the old floor


def test_unknown_stability_test_is_an_error():
    props = RodProperties(EA=1e6, EI1=1.0, EI2=1.0, GJ=0.5, rho_L=0.1, length=1.0)
    with pytest.raises(ValueError, match="stability"):
        solve_static(props, 10, (np.zeros(3), I3), None, options=SolverOptions(stability="x"))


def _dense(ab: np.ndarray) -> np.ndarray:
    """Symmetric dense matrix of a lower band."""
    m = ab.shape[1]
    out = np.zeros((m, m))
    for k in range(ab.shape[0]):
        idx = np.arange(m - k)
        out[idx + k, idx] = ab[k, :m - k]
        out[idx, idx + k] = ab[k, :m - k]
    return out


@pytest.mark.parametrize("case", ["clamped", "free", "family"])
def test_condensed_reduced_hessian_equals_the_band_schur_complement(case):
    """The condensed reduced Hessian C + G^T F^-1 G (element Schur complements, closure,
    pin) equals the Schur complement of the full [x, w] band on the rotations (dense,
    moderate EA so that the dense reference is exact to ~1e-11), and its Lanczos lowest
    eigenvalue the dense one: a bent clamped rod with gravity, a cantilever, the buckled
    isotropic column with its rotation family pinned."""
    from solver.rod import energy as en
    from solver.rod.banded import sub_band
    from solver.rod.model import Discretization
    from solver.rod.newton import element_hessians
    from solver.rod.problem import Clamps, Problem
    from solver.rod.stability import condense, condensed_lowest_eigenvalue
    from solver.rod.symmetry import family_pin, pin_family

    n, g = 10, np.array([0.0, 0.0, -9.81])
    props = RodProperties(EA=1e5, EI1=1.0, EI2=1.5, GJ=0.8, rho_L=0.2, length=1.0)
    if case == "clamped":
        b = (np.array([0.2, 0.1, 0.8]), Rotation.from_rotvec([0.3, 0.5, 0.2]).as_matrix())
    elif case == "free":
        b = None
    else:
        props = RodProperties(EA=1e5, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=1.0)
        b, g = (np.array([0.0, 0.0, 0.8]), I3), np.zeros(3)
    sols = solve_path(props, n, [(np.zeros(3), I3)] * 2,
                      None if b is None else [(np.array([0.0, 0.0, 1.0]), I3), b], gravity=g)
    sol = sols[-1]
    assert sol.converged
    disc = Discretization.build(props, n)
    clamps = Clamps(np.zeros(3), I3, None if b is None else b[0], None if b is None else b[1])
    loads = disc.node_loads(g)
    prob = Problem(disc, clamps, loads)
    ev = prob.evaluate(sol.node_frames, None)
    h9 = element_hessians(disc, sol.node_frames, ev.x, ev.et, SolverOptions())
    pin = family_pin(disc, clamps, loads, ev.x)
    assert (pin is not None) == (case == "family")
    full = _dense(pin_family(disc, clamps, loads, ev.x,
                             sub_band(en.assemble_band(disc, h9), prob.lo, prob.hi)))
    rot = (np.arange(full.shape[0]) % 6) >= 3
    schur = full[np.ix_(rot, rot)] - full[np.ix_(rot, ~rot)] @ np.linalg.solve(
        full[np.ix_(~rot, ~rot)], full[np.ix_(~rot, rot)])
    cond = condense(h9, clamps.free_b, pin)
    reduced = _dense(cond.band)
    if cond.g is not None:
        reduced = reduced + cond.g.T @ np.linalg.solve(cond.f, cond.g)
    # the dense reference's own round-off: eps x the axial entries EA / h = 1e6 N/m
    assert np.abs(reduced - schur).max() < 1e-10 * np.abs(schur).max()
    lowest = float(np.linalg.eigvalsh(schur)[0])
    assert lowest > 0.0
    assert condensed_lowest_eigenvalue(cond) == pytest.approx(lowest, rel=1e-8)
