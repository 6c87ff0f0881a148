"""One-sided grasp with plug B dangling on the free end B (``end_b = "free"`` + ``plug_b``).

Model (solver.rod.model.TipBody, docs/rod.md "One-sided grasp"): plug B is a rigid dead
load on the rod's end frame, potential ``-m g . (x_N + R_N c)`` with ``c`` its centre of
mass offset from the cable end in the rod's material frame at s = L (d3 pointing from
the cable into the plug: ``c = Rot_x(pi) c_CCI``, SPEC section 3).

Checks:
1. Straight vertical hanging cable, CoM on the axis: the wrench on clamp A is exactly the
   total weight (rod + plug) with zero moment, the cable stretches by the exact
   ``int T/EA``; with a lateral offset the force is still exactly the total weight and the
   moment is the weights' moment about the clamp at the solved shape (global balance).
2. Horizontal heavy cantilever with the tip body against scipy ``solve_bvp`` of the
   inextensible heavy elastica ``EI th'' = (q (L - s) + P) cos th``, ``th(0) = 0``,
   ``EI th'(L) = -P (c3 cos th_L - c2 sin th_L)`` (the tip body's moment), tol 1e-10.
3. The analytic gradient and Hessian (tip term and the whole assembled band) against
   central finite differences of the energy.
4. The scenario accepts plug_b on a free end (refuses it without a mass, naming file, key
   and reason); the CLI runs the updated sample (exit 0).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from solver.cli import main
from solver.rod import RodProperties, solve_path, solve_static
from solver.rod import energy as en
from solver.rod.geometry import expm
from solver.rod.model import Discretization, TipBody
from solver.rod.problem import Clamps, Problem, straight_state
from solver.scenario import load_scenario
from solver.study import hanging_plug_load, resolve_mesh_defaults

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "one_sided" / "one_sided_plug_b_cu.toml"

G = np.array([0.0, 0.0, -9.81])
RHO_L, EI, L = 0.62, 0.5, 1.0            # HV-50-Cu, 1 m
MASS = 0.3                                # kg, plug B
# material frame at clamp A: d3 straight down (d1 = x, d2 = -y)
DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
# d3 = +x (horizontal), d1 = +y, d2 = +z: bending in the x-z plane is about d1
HORIZONTAL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _props(ea: float = 1e6) -> RodProperties:
    return RodProperties(EA=ea, EI1=EI, EI2=EI, GJ=0.35, rho_L=RHO_L, length=L)


# ------------------------------------------------------------ 1. hanging straight down
def test_hanging_cable_carries_rod_and_plug_weight_exactly():
    props = _props(ea=2e3)   # soft enough that the stretch is measurable
    w = MASS * G
    res = solve_static(props, 40, (np.zeros(3), DOWN), None, G, tip_force=w,
                       tip_offset=np.array([0.0, 0.0, 0.04]))
    assert res.converged and res.wrench_b is None
    total = (RHO_L * L + MASS) * 9.81
    np.testing.assert_allclose(res.wrench_a, [0, 0, -total, 0, 0, 0], rtol=0,
                               atol=1e-12 * total)
    # stretch: T(s) = q (L - s) + m g along the axis, dL = (q L^2 / 2 + m g L) / EA
    q = RHO_L * 9.81
    stretch = (q * L**2 / 2 + MASS * 9.81 * L) / props.EA
    x = res.state.positions
    assert x[-1, 2] == pytest.approx(-(L + stretch), rel=1e-12)
    assert np.abs(x[:, :2]).max() < 1e-12
    # the plug's weight is not allowed to vanish: without it the wrench is the rod's only
    bare = solve_static(props, 40, (np.zeros(3), DOWN), None, G)
    assert bare.wrench_a[2] == pytest.approx(-q * L, rel=1e-12)


def test_hanging_cable_with_lateral_offset_balances_all_weights():
    props = _props()
    c = np.array([0.02, -0.015, 0.04])
    w = MASS * G
    res = solve_static(props, 60, (np.zeros(3), DOWN), None, G, tip_force=w, tip_offset=c)
    assert res.converged
    total = (RHO_L * L + MASS) * 9.81
    np.testing.assert_allclose(res.wrench_a[:3], [0, 0, -total], rtol=0, atol=1e-12 * total)
    disc = Discretization.build(props, 60)
    loads = disc.node_loads(G)
    x, r = res.state.positions, res.state.frames
    com = x[-1] + r[-1] @ c
    moment = np.cross(x - x[0], loads).sum(axis=0) + np.cross(com - x[0], w)
    np.testing.assert_allclose(res.wrench_a[3:], moment, rtol=0, atol=1e-9 * total * L)
    # the offset's moment bends the cable, which swings the plug back towards below the
    # clamp: a moment far above round-off (5.3e-3 N m here) but below m g |c_lateral|
    assert 1e-3 < np.linalg.norm(moment) < MASS * 9.81 * np.hypot(c[0], c[1])


# ------------------------------------------------ 2. heavy cantilever with tip body (BVP)
C_TIP = np.array([0.0, 0.01, 0.04])    # m, material frame at s = L (c2 in-plane, c3 axial)


def _bvp_cantilever(q: float, p: float, c2: float, c3: float, ei: float, length: float
                    ) -> tuple[float, float, float]:
    """Inextensible heavy elastica clamped horizontally at s = 0 with a tip body (weight
    p at offset (c2, c3) from the tip in the (normal, tangent) frame): returns the clamp
    moment EI th'(0) (N m, < 0 = pulls the tip down) and the tip position (x, z)."""
    s = np.linspace(0.0, length, 401)
    y = np.zeros((4, s.size))
    y[2] = s
    for fac in (0.25, 0.5, 1.0):   # continuation in the load
        def rhs(s, y, fac=fac):
            return np.vstack([y[1], fac * (q * (length - s) + p) / ei * np.cos(y[0]),
                              np.cos(y[0]), np.sin(y[0])])

        def bc(a, b, fac=fac):
            lever = c3 * np.cos(b[0]) - c2 * np.sin(b[0])
            return np.array([a[0], a[2], a[3], ei * b[1] + fac * p * lever])

        sol = solve_bvp(rhs, bc, s, y, tol=1e-10, max_nodes=200_000)
        assert sol.status == 0, sol.message
        y = sol.sol(s)
    tip = sol.sol(length)
    return float(ei * sol.sol(0.0)[1]), float(tip[2]), float(tip[3])


def _rod_cantilever(n: int) -> tuple[np.ndarray, np.ndarray]:
    res = solve_path(_props(ea=1e7), n, [(np.zeros(3), HORIZONTAL)], None, gravity=G,
                     tip_mass=MASS, tip_offset=C_TIP)[0]
    assert res.converged, res.reason
    return res.wrench_a, res.centerline[-1]


def test_bvp_reference_tip_body_is_right_in_the_rigid_limit():
    # stiff: the clamp moment tends to q L^2 / 2 + P (L + c3)
    q, p = RHO_L * 9.81, MASS * 9.81
    m, _, _ = _bvp_cantilever(q, p, C_TIP[1], C_TIP[2], 1e4 * EI, L)
    assert m == pytest.approx(-(q * L**2 / 2 + p * (L + C_TIP[2])), rel=1e-5)


def test_heavy_cantilever_with_tip_body_matches_the_elastica():
    q, p = RHO_L * 9.81, MASS * 9.81
    m_ref, x_ref, z_ref = _bvp_cantilever(q, p, C_TIP[1], C_TIP[2], EI, L)
    errors = {}
    for n in (25, 50, 100):
        w, tip = _rod_cantilever(n)
        np.testing.assert_allclose(w[:3], [0, 0, -(q * L + p)], rtol=0, atol=1e-9 * (q + p))
        assert abs(w[3]) < 1e-9 and abs(w[5]) < 1e-9       # planar: about world y only
        # on the clamp about +y: minus the internal moment EI th'(0)
        errors[n] = abs(w[4] + m_ref) / abs(m_ref)
        assert np.hypot(tip[0] - x_ref, tip[2] - z_ref) < 20.0 * errors[n] * L + 1e-6
    assert errors[100] < 1e-4, errors
    # second order: each halving of h cuts the error ~4x
    assert errors[25] / errors[50] > 3.0 and errors[50] / errors[100] > 3.0, errors


# --------------------------------------------------- 3. gradient and Hessian vs FD
def test_tip_body_gradient_and_hessian_against_finite_differences():
    rng = np.random.default_rng(5)
    tip = TipBody(np.array([0.3, -0.2, -2.9]), np.array([0.012, -0.02, 0.035]))
    r = expm(rng.normal(size=3))
    eps = 1e-4
    e = np.eye(3) * eps
    g_fd = np.array([(tip.energy(r @ expm(e[i])) - tip.energy(r @ expm(-e[i]))) / (2 * eps)
                     for i in range(3)])
    h_fd = np.array([[(tip.energy(r @ expm(e[i] + e[j])) - tip.energy(r @ expm(e[i] - e[j]))
                       - tip.energy(r @ expm(-e[i] + e[j]))
                       + tip.energy(r @ expm(-e[i] - e[j]))) / (4 * eps**2)
                      for j in range(3)] for i in range(3)])
    scale = np.linalg.norm(tip.weight) * np.linalg.norm(tip.offset)
    assert np.abs(tip.gradient(r) - g_fd).max() < 1e-8 * scale
    assert np.abs(tip.hessian(r) - h_fd).max() < 1e-6 * scale


def _full_energy(disc, loads, tip, x, r):
    return en.total_energy(disc, r, x, loads) + tip.energy(r[-1])


def test_assembled_hessian_with_tip_body_against_finite_differences():
    """The full band (all dofs, positions and rotations, rod + tip body) of a bent free
    rod away from equilibrium against central second differences of the total energy
    E(x + dx, R_i expm(w_i)) along random directions (polarisation)."""
    n = 6
    props = _props(ea=50.0)   # soft: every block of the same order
    disc = Discretization.build(props, n)
    tip = TipBody(MASS * G, np.array([0.01, -0.02, 0.04]))
    loads = disc.node_loads(G, tip.weight)
    clamps = Clamps(np.zeros(3), HORIZONTAL, None, None, tip)
    rng = np.random.default_rng(3)
    st = straight_state(disc, np.zeros(3), HORIZONTAL)
    r = st.frames.copy()
    for i in range(1, n + 1):
        r[i] = r[i] @ expm(0.15 * rng.normal(size=3))
    x = st.positions + 0.01 * rng.normal(size=st.positions.shape)
    x[0] = 0.0
    prob = Problem(disc, clamps, loads)
    g_x, g_w, et = en.gradient(disc, r, x, loads)
    bare = en.assemble_band(disc, en.element_hessians_analytic(disc, r, et))
    band = prob.add_tip_hessian(bare.copy(), r)
    ndof = 6 * (n + 1)
    dense = np.zeros((ndof, ndof))
    for k in range(band.shape[0]):
        idx = np.arange(ndof - k)
        dense[idx + k, idx] = band[k, :ndof - k]
        dense[idx, idx + k] = band[k, :ndof - k]

    def energy(z):
        z = z.reshape(n + 1, 6)
        return _full_energy(disc, loads, tip, x + z[:, :3],
                            r @ expm(z[:, 3:]))

    eps = 1e-4
    for _ in range(6):
        u, v = rng.normal(size=ndof), rng.normal(size=ndof)
        fd = (energy(eps * (u + v)) - energy(eps * (u - v)) - energy(eps * (v - u))
              + energy(-eps * (u + v))) / (4 * eps**2)
        ref = float(u @ dense @ v)
        assert fd == pytest.approx(ref, rel=1e-5, abs=1e-6 * np.abs(dense).max())
    # the tip part alone is exactly the TipBody Hessian on node N's rotation block
    j = 6 * n + 3
    diff = band - bare
    h_tip = tip.hessian(r[-1])
    tol = 1e-14 * np.abs(band).max()   # round-off of adding onto the rod's entries
    np.testing.assert_allclose(diff[0, j:j + 3], np.diag(h_tip), rtol=0, atol=tol)
    np.testing.assert_allclose(diff[1, j:j + 2], [h_tip[1, 0], h_tip[2, 1]], rtol=0, atol=tol)
    assert diff[2, j] == pytest.approx(h_tip[2, 0], abs=tol)
    diff[0, j:j + 3] = diff[1, j:j + 2] = diff[2, j] = 0.0
    assert np.abs(diff).max() == 0.0
    # and the gradient (Problem.evaluate adds the tip's on node N) against FD of the
    # reduced energy (positions eliminated)
    ev = prob.evaluate(r, None)
    for i in (n - 1, n):
        for k in range(3):
            d = np.zeros(3)
            d[k] = 1e-6
            rp, rm = r.copy(), r.copy()
            rp[i] = r[i] @ expm(d)
            rm[i] = r[i] @ expm(-d)
            fd = (prob.energy(rp) - prob.energy(rm)) / 2e-6
            assert fd == pytest.approx(ev.g_w[i, k], rel=1e-6, abs=1e-8)


# ---------------------------------------------------------------- 4. scenario and CLI
def test_scenario_accepts_plug_b_on_a_free_end_and_resolves_its_offset():
    sc = resolve_mesh_defaults(load_scenario(SAMPLE))
    cab = sc.cables[0]
    assert cab.free_end_b and cab.grippers == ("a",) and cab.plug_b == "HV50 plug"
    mass, c = hanging_plug_load(sc, cab)
    plug = sc.plug(cab.plug_b)
    assert mass == plug.mass
    # CCI at z_EC = -60 mm turned 180 deg about x: the CoM (on the axis, ahead of the CCI
    # towards the mating face) lies along +d3 (into the plug) by z_com + 60 mm
    z_com = plug.center_of_mass[2]
    np.testing.assert_allclose(c, [plug.center_of_mass[0], plug.center_of_mass[1],
                                   z_com + 0.060], atol=1e-12)
    assert c[2] > 0.0


def test_plug_b_on_a_free_end_without_mass_is_refused(tmp_path, capsys):
    text = SAMPLE.read_text().replace("../../resources", str(ROOT / "resources"))
    head, tail = text.split('name = "HV50 plug"')
    tail = "\n".join(ln for ln in tail.splitlines() if not ln.startswith("mass ="))
    bad = tmp_path / "bad.toml"
    bad.write_text(head + 'name = "HV50 plug"' + tail)
    assert main(["check", str(bad)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert "bad.toml" in err[0] and "cables[0].plug_b" in err[0], err[0]
    assert "dead weight, which needs its mass" in err[0] and "plugs[0].mass" in err[0]


def test_sample_with_plug_b_runs_and_gripper_a_carries_its_weight(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "solver", "run", str(SAMPLE), "--out",
                           str(out), "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    with open(out / "grasp_forces.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["gripper"] for r in rows} == {"a"}
    assert {r["status"] for r in rows} == {"ok"}
    m_b = load_scenario(SAMPLE).plug("HV50 plug").mass
    total = (RHO_L * L + m_b) * 9.81
    for r in rows:
        if r["waypoint"].isdigit():   # every waypoint: hanging ... mated horizontally
            f = math.sqrt(sum(float(r[k]) ** 2 for k in ("Fx_N", "Fy_N", "Fz_N")))
            assert f == pytest.approx(total, rel=1e-9)
    doc = json.loads((out / "results.json").read_text())
    assert doc["input"]["cables"][0]["plug_b"] == "HV50 plug"
    assert set(doc["cables"][0]["grippers"]) == {"a"}
    assert doc["cables"][0]["end_b_carries_plug"] == "HV50 plug"
    import openpyxl

    inputs = openpyxl.load_workbook(out / "report.xlsx")["Inputs"]
    rows = [[c.value for c in row] for row in inputs.iter_rows()]
    end_b = [r for r in rows if str(r[0]).endswith(": end b")]
    assert len(end_b) == 1 and "carries plug HV50 plug" in end_b[0][1]
    mass = [r for r in rows if r[0] == "plug HV50 plug: mass"]
    assert len(mass) == 1 and "IN the required forces" in mass[0][3]


def test_plug_b_on_a_free_end_survives_a_save_and_reload(tmp_path):
    from solver.scenario.write import save_scenario

    sc = load_scenario(SAMPLE)
    save_scenario(sc, tmp_path / "again.toml", backup=False)
    again = load_scenario(tmp_path / "again.toml")
    assert again.cables == sc.cables and again.plugs == sc.plugs
    assert again.cables[0].plug_b == "HV50 plug" and again.cables[0].free_end_b


def test_offset_and_plug_pose_agree_on_where_the_weight_hangs():
    """Two routes through the SPEC's frames: the rod-frame offset c (hanging_plug_load,
    used by the solver) and plug B's EC pose from the end frame (hanging_plug_pose) must
    put the centre of mass at the same world point, x_N + R_N c = EC_B c_EC."""
    from types import SimpleNamespace

    from solver.study import hanging_plug_pose

    sc = resolve_mesh_defaults(load_scenario(SAMPLE))
    cab = sc.cables[0]
    _, c = hanging_plug_load(sc, cab)
    rng = np.random.default_rng(11)
    r_n = expm(rng.normal(size=3))
    x_n = rng.normal(size=3)
    sol = SimpleNamespace(converged=True, node_frames=np.array([np.eye(3), r_n]),
                          centerline=np.array([np.zeros(3), x_n]))
    pose = hanging_plug_pose(sc, cab, sol)
    com_world = pose.rotation @ np.asarray(sc.plug(cab.plug_b).center_of_mass) + pose.position
    np.testing.assert_allclose(com_world, x_n + r_n @ c, atol=1e-12)
    # the CCI of plug B sits on the cable end, its +z back along the cable (-d3)
    cci = pose @ sc.plug(cab.plug_b).cci_pose()
    np.testing.assert_allclose(cci.position, x_n, atol=1e-12)
    np.testing.assert_allclose(cci.rotation[:, 2], -r_n[:, 2], atol=1e-12)
