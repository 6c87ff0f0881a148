"""The compiled kernels equal the numpy / LAPACK code they replace: element Hessians (and
so the analytic Hessian, which tests/test_rod_exact.py checks against central
differences), chord data, assembly and band products, banded Cholesky and solve, position
elimination, energy, gradient, the fused Newton-step kernels, the compiled Newton loop
and the escape step's compiled trial-energy scan."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import RodProperties, kernels
from solver.rod import energy as en
from solver.rod.model import Discretization

pytestmark = pytest.mark.skipif(not kernels.COMPILED, reason="numba not installed")


@pytest.mark.parametrize("n, spread", [(6, 0.9), (40, 0.05), (3, 2.0)])
def test_compiled_hessians_equal_numpy(n, spread):
    """Random frames and positions; ``spread`` (rad) sets the relative rotations across
    elements (above 0.5 the closed forms instead of the series are used)."""
    rng = np.random.default_rng(n)
    props = RodProperties(EA=3e6, EI1=0.7, EI2=1.9, GJ=0.4, rho_L=0.3, length=0.4)
    disc = Discretization.build(props, n)
    steps = Rotation.from_rotvec(rng.uniform(-spread, spread, (n, 3)) / np.sqrt(3)).as_matrix()
    r = np.empty((n + 1, 3, 3))
    r[0] = np.eye(3)
    for i in range(n):
        r[i + 1] = r[i] @ steps[i]
    x = np.concatenate([np.zeros((1, 3)), np.cumsum(
        disc.h * (r[:-1, :, 2] + 0.01 * rng.normal(size=(n, 3))), axis=0)])
    loads = disc.node_loads(np.array([0.0, 0.0, -9.81]))
    _, _, et = en.gradient(disc, r, x, loads)
    fast = en.element_hessians_analytic(disc, r, et)
    ref = en.element_hessians_numpy(disc, r, et)
    assert np.abs(fast - ref).max() <= 1e-12 * np.abs(ref).max()
    # chord data (relative rotations, J_l, compliances) against the numpy path
    got = en.chord_terms(disc, r, loads)
    want = en._chord_terms(disc, r, loads)
    for g, w in zip(got[:5], want[:5], strict=True):
        assert np.abs(g - w).max() <= 1e-13 * max(np.abs(w).max(), 1e-300)
    for key in ("pp", "pp2"):
        assert np.abs(got[5][key] - want[5][key]).max() <= 1e-13 * np.abs(want[5][key]).max()
    # element energy and gradient terms (compiled with the chord data's frame cache, numpy
    # without it)
    sig = rng.normal(scale=50.0, size=(n, 3))
    dx = np.diff(x, axis=0)
    fast_t = en.element_terms(r[:-1], r[1:], dx, disc, sig=sig, phi=got[4], frame=got[5])
    ref_t = en.element_terms(r[:-1], r[1:], dx, disc, sig=sig, phi=got[4], frame=None)
    for name in ("energy", "g_wa", "g_wb", "g_dx", "jli", "u", "dmat", "g_phi", "th2", "bt",
                 "dbt", "uu"):
        g, w = getattr(fast_t, name), getattr(ref_t, name)
        # beta'/th in closed form (th >= 0.1) cancels ~6 digits: its round-off differs
        tol = 1e-9 if name == "dbt" else 1e-12
        assert np.abs(g - w).max() <= tol * max(np.abs(w).max(), 1e-300), name


def test_compiled_frame_update_and_band_scaling():
    from solver.rod.banded import shift_index
    from solver.rod.geometry import expm

    rng = np.random.default_rng(3)
    r = Rotation.random(11, random_state=1).as_matrix()
    dw = rng.normal(size=(9, 3)) * 0.7
    dw[0] = 1e-6                                             # the small-angle branch
    want = r.copy()
    want[1:-1] = r[1:-1] @ expm(0.8 * dw)
    assert np.abs(kernels.rotate(r, slice(1, -1), dw, 0.8) - want).max() < 1e-14
    band = rng.normal(size=(12, 60))
    dsc = rng.uniform(0.5, 2.0, 60)
    idx, outside = shift_index(12, 60)
    ref = band * (np.append(dsc, 0.0)[idx] * dsc)
    ref[outside] = band[outside]
    assert np.abs(kernels.scale_band(band, dsc) - ref).max() < 1e-14


@pytest.mark.parametrize("n", [2, 7, 60])
def test_compiled_assembly_and_band_product_round_like_numpy(n, monkeypatch):
    """The compiled band assembly and band matrix-vector product give the numpy code's
    numbers bit for bit (same additions in the same order): path following near
    degenerate states (an isotropic column at a bifurcation) depends on round-off, so the
    kernels must not change it."""
    from solver.rod.banded import band_matvec

    rng = np.random.default_rng(n)
    props = RodProperties(EA=3e6, EI1=0.7, EI2=1.9, GJ=0.4, rho_L=0.3, length=0.4)
    disc = Discretization.build(props, n)
    h9 = rng.normal(size=(n, 9, 9))
    ab = rng.normal(size=(12, 6 * (n + 1)))
    v = rng.normal(size=6 * (n + 1))
    fast_band, fast_y = en.assemble_band(disc, h9), band_matvec(ab, v)
    fast_window = band_matvec(ab[:, 3:20], v[3:20])          # a non-contiguous window
    monkeypatch.setattr(kernels, "COMPILED", False)
    assert np.array_equal(fast_band, en.assemble_band(disc, h9))
    assert np.array_equal(fast_y, band_matvec(ab, v))
    assert np.array_equal(fast_window, band_matvec(ab[:, 3:20], v[3:20]))
    # and the product is H v of the dense symmetric matrix
    m = v.size
    dense = np.zeros((m, m))
    for k in range(12):
        j = np.arange(m - k)
        dense[j + k, j] = ab[k, j]
        dense[j, j + k] = ab[k, j]
    assert np.abs(fast_y - dense @ v).max() <= 1e-12 * np.abs(dense).sum(axis=1).max()


# --- the kernels of the Newton loop (issue 11): each against the numpy / LAPACK code it
# replaces (``kernels.COMPILED`` switched off), on random data and a solved U-bend state


def _rod_band(rng, nodes: int) -> np.ndarray:
    """Lower band (12 rows) of a random symmetric positive definite block-tridiagonal
    matrix with 6 x 6 node blocks (the structure of the rod's free-dof Hessian)."""
    m = 6 * nodes
    dense = np.zeros((m, m))
    for i in range(nodes):
        blk = rng.normal(size=(6, 6))
        dense[6 * i:6 * i + 6, 6 * i:6 * i + 6] = blk @ blk.T + 6.0 * np.eye(6)
        if i + 1 < nodes:
            off = 0.5 * rng.normal(size=(6, 6))
            dense[6 * i + 6:6 * i + 12, 6 * i:6 * i + 6] = off
            dense[6 * i:6 * i + 6, 6 * i + 6:6 * i + 12] = off.T
    ab = np.zeros((12, m))
    for k in range(min(12, m)):
        ab[k, :m - k] = dense[np.arange(k, m), np.arange(m - k)]
    return ab


@pytest.mark.parametrize("nodes", [1, 2, 9, 99])
def test_compiled_band_cholesky_equals_lapack(nodes):
    """The compiled banded Cholesky and solve (node-block version and the generic band
    loop) against LAPACK pbtrf/pbtrs: same factor and solution to round-off, the
    node-block version equal to the generic loop bit for bit (same operations in the
    same order), the same failing leading minor, ValueError for a non-finite entry."""
    from scipy.linalg import LinAlgError
    from scipy.linalg.lapack import dpbtrf, dpbtrs

    from solver.rod.banded import cho_solve, cholesky

    rng = np.random.default_rng(nodes)
    ab = _rod_band(rng, nodes)
    ref, info = dpbtrf(ab, lower=1)
    assert info == 0
    fast = cholesky(ab)
    assert np.abs(fast - ref).max() <= 1e-13 * np.abs(ref).max()
    generic = np.zeros((13, ab.shape[1]))          # 13 rows: the generic band loop
    generic[:12] = ab
    assert kernels._pbtrf(generic) == 0
    assert np.array_equal(fast, generic[:12])
    rhs = rng.normal(size=(ab.shape[1], 2))
    want, _ = dpbtrs(ref, rhs, lower=1)
    got = cho_solve(fast, rhs)
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    assert np.array_equal(got[:, 0], kernels.pbtrs(generic, rhs[:, 0]))
    dsc = rng.uniform(0.5, 2.0, ab.shape[1])
    scaled = kernels.pbtrs(fast, rhs[:, 1], dsc, 2.0 * dsc)
    assert np.array_equal(scaled, cho_solve(fast, rhs[:, 1] * dsc) * (2.0 * dsc))
    # not positive definite: the same leading minor as LAPACK reports
    bad = ab.copy()
    bad[0, ab.shape[1] // 2] = -1.0
    _, info_ref = dpbtrf(bad, lower=1)
    with pytest.raises(LinAlgError, match=f"{info_ref}-th leading minor"):
        cholesky(bad)
    bad[3, 1] = np.nan
    with pytest.raises(ValueError):
        cholesky(bad)


def _ubend_state(n: int, k: int):
    """A solved waypoint of the rod bench's U-bend: (disc, loads, clamps, frames)."""
    from solver.rod.bench import GRAVITY, PROPS, ubend_path
    from solver.rod.path import solve_path
    from solver.rod.problem import Clamps

    a, b = ubend_path(k)
    sols = solve_path(PROPS, n, a, b, GRAVITY)
    disc = Discretization.build(PROPS, n)
    return (disc, disc.node_loads(GRAVITY), Clamps(a[k][0], a[k][1], b[k][0], b[k][1]),
            sols[k].node_frames)


def test_compiled_newton_kernels_equal_numpy(monkeypatch):
    """Position elimination (closed and mixed), reduced energy, nodal gradient, the fused
    energy of trial frames, the fused Hessian system (element Hessians, band, free-dof
    band, Jacobi scaling, factor) and the linear Newton step against the numpy code
    they replace, at a U-bend state with frames perturbed off the equilibrium."""
    from solver.rod.banded import ScaledHessian, sub_band
    from solver.rod.newton import band_condition
    from solver.rod.problem import Problem, linear_step

    disc, loads, clamps, r = _ubend_state(30, 3)
    rng = np.random.default_rng(5)
    r = kernels.rotate(r, slice(1, -1), rng.normal(scale=1e-6, size=(disc.n - 1, 3)), 1.0)
    # a first-element force near the exact elimination's (the mixed iterate of Newton)
    t0 = Problem(disc, clamps, loads).evaluate(r, None).t[0] * (1.0 + 1e-4)

    def run() -> dict:
        prob = Problem(disc, clamps, loads)
        ct = en.chord_terms(disc, r, loads, check=True)
        ev = prob.evaluate(r, None, ct)
        mixed = prob.evaluate(r, t0, ct)
        h9 = en.element_hessians_analytic(disc, r, mixed.et)
        full = en.assemble_band(disc, h9)
        lin = ScaledHessian(sub_band(full, prob.lo, prob.hi))
        lin.factor(0.0)
        g_all = np.concatenate([mixed.g_x, mixed.g_w], axis=1).ravel()
        dz, df = linear_step(full, lin, prob, g_all, prob.clamp_increments(mixed.gap))
        return {"x": ev.x, "t": ev.t, "sig": ev.sig, "g_x": ev.g_x, "g_w": ev.g_w,
                "mx": mixed.x, "mg_w": mixed.g_w, "energy": prob.energy_at(mixed),
                "trial": prob.energy_chords(r)[0], "full": full, "scaled": lin.scaled,
                "factor": lin.factor(0.0), "dz": dz, "df": df}

    fast = run()
    prob = Problem(disc, clamps, loads)
    et = prob.evaluate(r, t0).et
    h9, full, band, dsc, scaled, cb = kernels.hessian_system(
        r[:-1], et.phi, et.u, et.sig, et.dmat, et.jli, et.th2, et.bt, et.dbt, et.g_phi,
        disc.axial, disc.bend, disc.h, en.NODE_PERM, en.NODE_SIGN, prob.lo, prob.hi)
    lin = ScaledHessian(sub_band(full, prob.lo, prob.hi))
    assert np.array_equal(full, fast["full"])
    assert np.array_equal(band, lin.band) and np.array_equal(dsc, lin.dsc)
    assert np.array_equal(scaled, lin.scaled)
    assert np.array_equal(cb, lin.factor(0.0))
    monkeypatch.setattr(kernels, "COMPILED", False)
    ref = run()
    eps = np.finfo(float).eps
    # the force of the exact elimination closes the chord sum on clamp B: the round-off
    # of that sum (~ n eps L) times EA / L, a force error ~ n eps EA (moments: times L);
    # the factor and the Newton step of the Jacobi-scaled band: its condition times eps
    force_tol = disc.n * eps * disc.props.EA
    cond_tol = band_condition(disc) * eps
    atol = {"t": force_tol, "sig": force_tol, "g_x": force_tol,
            "g_w": force_tol * disc.props.length}
    for key, want in ref.items():
        got = fast[key]
        scale = max(float(np.max(np.abs(want))), 1e-300)
        tol = cond_tol * scale if key in ("factor", "dz") else 1e-12 * scale
        assert np.max(np.abs(got - want)) <= tol + atol.get(key, 0.0), key
    assert np.array_equal(fast["x"][-1], clamps.p_b)       # the closure is exact


@pytest.mark.parametrize("cap", [None, 0.25])
def test_fused_trial_step_equals_its_parts(cap):
    """:func:`kernels.trial_step` (the undamped step, its length, the trial frames and
    their energy in one call) and :func:`kernels.step_frames` (the same without the
    energy) are bit for bit the separate compiled calls they fuse, with
    the rotation cap inactive and active (``cap``: of the largest increment)."""
    from solver.rod.problem import Problem

    disc, loads, clamps, r = _ubend_state(30, 3)
    rng = np.random.default_rng(5)
    r = kernels.rotate(r, slice(1, -1), rng.normal(scale=1e-6, size=(disc.n - 1, 3)), 1.0)
    prob = Problem(disc, clamps, loads)
    ev = prob.evaluate(r, prob.evaluate(r, None).t[0] * (1.0 + 1e-4))
    et = ev.et
    _, full, _, dsc, _, cb = kernels.hessian_system(
        r[:-1], et.phi, et.u, et.sig, et.dmat, et.jli, et.th2, et.bt, et.dbt, et.g_phi,
        disc.axial, disc.bend, disc.h, en.NODE_PERM, en.NODE_SIGN, prob.lo, prob.hi)
    assert cb is not None
    g_all = np.concatenate([ev.g_x, ev.g_w], axis=1).ravel()
    zc = prob.clamp_increments(ev.gap)
    dz, df = kernels.linear_step(full, cb, dsc, g_all, zc, prob.lo, prob.hi)
    dw = dz.reshape(-1, 6)[prob.free, 3:]
    big = kernels.max_abs(dw)
    assert big == float(np.abs(dw).max()) and big > 0.0
    max_step = 10.0 * big if cap is None else cap * big
    scale = min(1.0, max_step / big)
    r_try = kernels.rotate(r, prob.free, dw, scale)
    flags, e, chords, _ = kernels.energy_chords(
        r_try, disc.h, disc.axial, disc.bend, en.COS_MAX_ELEMENT_ROTATION, prob.cum, loads,
        clamps.p_a, clamps.p_b)
    got = kernels.trial_step(full, cb, dsc, g_all, zc, prob.lo, prob.hi, r, prob.free,
                             max_step, disc.h, disc.axial, disc.bend,
                             en.COS_MAX_ELEMENT_ROTATION, prob.cum, loads, clamps.p_a,
                             clamps.p_b)
    assert (got[2] == 1.0) == (cap is None) and got[2] == scale
    assert np.array_equal(got[0], dz) and np.array_equal(got[1], df)
    assert np.array_equal(got[3], r_try) and got[4] == flags == 0 and got[5] == e
    assert all(np.array_equal(a, b) for a, b in zip(got[6], chords, strict=True))
    # the predictor's part of it (no energy)
    sf = kernels.step_frames(full, cb, dsc, g_all, zc, prob.lo, prob.hi, r, prob.free,
                             max_step)
    assert np.array_equal(sf[0], dz) and np.array_equal(sf[1], df) and sf[2] == scale
    assert np.array_equal(sf[3], r_try)


def test_compiled_band_helpers_round_like_numpy(monkeypatch):
    """The window product of clamp increments, the free-dof sub-band, one-rotation log /
    exp, the pose comparison and the node curvature against the numpy code, bit for bit
    where the operations are the same (band products, sub-band, curvature), else to
    round-off (log / exp of one rotation: the batched numpy formulas)."""
    from solver.rod.banded import sparse_band_matvec, sub_band
    from solver.rod.geometry import expm, logm
    from solver.rod.path import curvature_at_nodes
    from solver.rod.problem import same_pose

    rng = np.random.default_rng(11)
    ab = rng.normal(size=(12, 96))
    zc = np.zeros(96)
    zc[-6:-3] = rng.normal(size=3)
    wide = rng.normal(size=96) * (np.arange(96) % 7 == 0)
    rots = Rotation.random(50, random_state=4).as_rotvec()
    rots[0] = [0.0, 0.0, np.pi - 1e-9]                       # near pi: the axis branch
    rots[1] = [1e-9, 0.0, 0.0]                               # the small-angle series
    mats = expm(rots)
    disc = Discretization.build(RodProperties(1e6, 1.0, 2.0, 0.5, 0.1, 0.3), 40)
    phi = rng.normal(scale=0.05, size=(40, 3))
    poses = [(np.ones(3), np.ones(3) + 1e-15), (np.eye(3), np.eye(3) + 2e-14),
             (np.zeros(3), np.array([0.0, np.nan, 0.0]))]

    def run() -> dict:
        return {"sparse": sparse_band_matvec(ab, zc), "wide": sparse_band_matvec(ab, wide),
                "sub": sub_band(ab, 6, 90), "log": np.array([logm(m) for m in mats]),
                "exp": np.array([expm(v) for v in rots]),
                "curv": curvature_at_nodes(disc, None, phi),
                "same": np.array([same_pose(p, q) for p, q in poses])}

    fast = run()
    monkeypatch.setattr(kernels, "COMPILED", False)
    ref = run()
    for key in ("sparse", "wide", "sub", "curv", "same"):
        assert np.array_equal(fast[key], ref[key]), key
    # the residual's max |.| (Newton's convergence test), NaN propagated like numpy's
    grad = rng.normal(size=(40, 3))
    assert kernels.max_abs(grad) == float(np.abs(grad).max())
    grad[7, 1] = np.nan
    assert np.isnan(kernels.max_abs(grad))
    assert list(fast["same"]) == [True, False, False]
    for key in ("log", "exp"):
        assert np.abs(fast[key] - ref[key]).max() <= 1e-14, key


def _same(p, q) -> bool:
    """Bit-for-bit equality of two field values (arrays with NaN in the same places)."""
    if isinstance(p, np.ndarray) or isinstance(q, np.ndarray):
        return (p is not None and q is not None and p.shape == q.shape
                and np.array_equal(p, q, equal_nan=True))
    if isinstance(p, float) and isinstance(q, float) and p != p and q != q:
        return True
    return p == q


def _free_end_path():
    """A cantilever (free end B) whose clamp turns by 40 deg about x in 3 waypoints."""
    from solver.rod.geometry import expm

    return [(np.zeros(3), expm(np.array([np.radians(a), 0.0, 0.0]))) for a in (0, 15, 40)]


@pytest.mark.parametrize("case", ["ubend", "ubend_not_mixed", "free_end"])
def test_compiled_newton_loop_equals_python_loop(case, monkeypatch):
    """The compiled undamped Newton loop (:func:`kernels.undamped_newton`, used by
    ``newton._Newton`` for the start and the undamped iterations) gives bit for bit the
    path of the Python loop alone: every ``WaypointSolution`` field, on the rod bench's
    U-bend from the straight start (whose first waypoints hand over to the globalised
    Python steps), with ``SolverOptions(mixed=False)``, and on a cantilever with a free
    end B. Also checks that the compiled loop ran, converged and handed over."""

    from solver.rod.bench import GRAVITY, PROPS, ubend_path
    from solver.rod.newton import SolverOptions, _Newton
    from solver.rod.path import PathOptions, solve_path

    if case == "free_end":
        a, b = _free_end_path(), None
        props = RodProperties(EA=1e6, EI1=0.5, EI2=0.8, GJ=0.4, rho_L=0.3, length=0.4)
    else:
        a, b = ubend_path(6)
        props = PROPS
    opts = PathOptions(newton=SolverOptions(mixed=case != "ubend_not_mixed"))
    codes = _record_codes(monkeypatch, "undamped_newton")
    fast = solve_path(props, 16, a, b, GRAVITY, options=opts)
    assert kernels.FAST_CONVERGED in codes
    if case != "free_end":
        assert kernels.FAST_HANDOVER in codes
    monkeypatch.setattr(_Newton, "_compiled_loop", lambda self: False)
    calls = len(codes)
    ref = solve_path(props, 16, a, b, GRAVITY, options=opts)
    assert len(codes) == calls                    # the Python loop alone
    assert all(s.converged for s in ref)
    _assert_same_solutions(fast, ref)


def _record_codes(monkeypatch, name: str) -> list[int]:
    """Patch ``kernels.<name>`` to record the status code (its first output) of each call;
    the list fills as the kernel is called."""
    codes: list[int] = []
    kernel = getattr(kernels, name)

    def counted(*args):
        out = kernel(*args)
        codes.append(out[0])
        return out

    monkeypatch.setattr(kernels, name, counted)
    return codes


def _assert_same_solutions(fast, ref) -> None:
    """Every field of every ``WaypointSolution`` of two paths, bit for bit."""
    from dataclasses import fields

    from solver.rod.path import WaypointSolution

    for got, want in zip(fast, ref, strict=True):
        for f in fields(WaypointSolution):
            assert _same(getattr(got, f.name), getattr(want, f.name)), f.name


def _escape_state(free_b: bool, jump: float):
    """A compressed, slightly twisted rod (8 elements) at rest frames ``R_z(0.05 i)``, the
    second half turned on by ``jump`` rad about d3 (one element rotates by ~``jump``), end
    B clamped 3 % closer than the length and 2 cm aside (or free): the data of an escape
    step there (Problem, ScaledHessian, frames, gradients, energy, Corrector or None)."""
    from solver.rod.banded import ScaledHessian, sub_band
    from solver.rod.geometry import expm
    from solver.rod.problem import Clamps, Problem
    from solver.rod.steps import Corrector

    n = 8
    props = RodProperties(EA=1e5, EI1=0.5, EI2=0.8, GJ=0.4, rho_L=0.3, length=0.4)
    disc = Discretization.build(props, n)
    ang = 0.05 * np.arange(n + 1)
    ang[n // 2 + 1:] += jump
    r = np.array([expm(np.array([0.0, 0.0, a])) for a in ang])
    p_b = None if free_b else np.array([0.0, 0.02, 0.97 * props.length])
    clamps = Clamps(np.zeros(3), r[0], p_b, None if free_b else r[-1])
    prob = Problem(disc, clamps, disc.node_loads(np.array([0.0, -9.81, 0.0])))
    ev = prob.evaluate(r, None)
    full = en.assemble_band(disc, en.element_hessians_analytic(disc, r, ev.et))
    lin = ScaledHessian(sub_band(full, prob.lo, prob.hi))
    g_all = np.concatenate([ev.g_x, ev.g_w], axis=1).ravel()
    corr = None if free_b else Corrector(full, ev.t[0])
    return (prob, lin, r, g_all.reshape(-1, 6)[prob.free].ravel(), ev.g_w[prob.free],
            prob.energy_at(ev), corr)


@pytest.mark.parametrize("free_b, jump, climit", [
    (False, 0.0, None), (True, 0.0, None), (False, 2.3, None), (False, 2.62, -1.0)])
def test_compiled_escape_scan_equals_python_scan(free_b, jump, climit, monkeypatch):
    """One escape step (:func:`steps.escape_step`) with the compiled trial-energy scan
    (:func:`kernels.escape_scan`) and with the Python scan: the same frames, energy, shift
    and flags, bit for bit; with the closure correction (clamped end B) and without (free
    end B), with trials beyond the largest element rotation (invalid: inf), and, with the
    geometry limit lowered to -1 (``climit``), trials with an element rotation near pi,
    which the compiled scan hands to the Python one (its flags 1)."""
    from dataclasses import fields

    from solver.rod import steps

    if climit is not None:
        monkeypatch.setattr(en, "COS_MAX_ELEMENT_ROTATION", climit)
    args = _escape_state(free_b, jump)
    flags = _record_codes(monkeypatch, "escape_scan")
    fast = steps.escape_step(*args[:5], args[5], 0.0, 0.6, args[6])
    assert flags == [1 if climit is not None else 0]
    monkeypatch.setattr(steps, "compiled_scan", lambda prob: False)
    ref = steps.escape_step(*args[:5], args[5], 0.0, 0.6, args[6])
    assert len(flags) == 1                        # the Python scan alone
    assert ref.accepted and ref.energy < args[5]
    for f in fields(ref):
        assert _same(getattr(fast, f.name), getattr(ref, f.name)), f.name


@pytest.mark.parametrize("case", ["ubend", "ubend_not_mixed", "free_end_up"])
def test_compiled_escape_scan_path_equals_python_scan(case, monkeypatch):
    """Paths with escape steps solved with the compiled escape scan and with the Python
    scan give bit for bit the same ``WaypointSolution`` fields: the rod bench's U-bend from
    the straight start (6 and, with ``SolverOptions(mixed=False)``, ~380 escape steps)
    and a cantilever standing up from its clamp that buckles under its weight (free end
    B: no closure correction)."""

    from solver.rod import steps
    from solver.rod.bench import GRAVITY, PROPS, ubend_path
    from solver.rod.geometry import expm
    from solver.rod.newton import SolverOptions
    from solver.rod.path import PathOptions, solve_path

    if case == "free_end_up":
        props = RodProperties(EA=1e6, EI1=0.01, EI2=0.012, GJ=0.008, rho_L=0.3, length=0.4)
        a = [(np.zeros(3), expm(np.array([np.radians(t), 0.0, 0.0]))) for t in (0, 10, 30)]
        b, gravity = None, np.array([0.0, 0.0, -9.81])
    else:
        props, (a, b), gravity = PROPS, ubend_path(6), GRAVITY
    opts = PathOptions(newton=SolverOptions(mixed=case != "ubend_not_mixed"))
    flags = _record_codes(monkeypatch, "escape_scan")
    fast = solve_path(props, 16, a, b, gravity, options=opts)
    assert flags and set(flags) == {0}
    calls = len(flags)
    monkeypatch.setattr(steps, "compiled_scan", lambda prob: False)
    ref = solve_path(props, 16, a, b, gravity, options=opts)
    assert len(flags) == calls                    # the Python scan alone
    assert all(s.converged for s in ref)
    _assert_same_solutions(fast, ref)
