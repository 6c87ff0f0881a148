"""One-sided grasp (issue 17, "Add"): ``end_b = "free"``, the gripper at end A carries the
cable's weight and leverage.

Physics: a free cable clamped at end A with its CCI axis at angle α from straight down is
a heavy elastica; its wrench on the clamp is the cable's weight ρ_L·g·L (exact: the
lumped loads sum to it) and the moment of the weight about the clamp, compared with an
independent solution of the inextensible heavy-elastica boundary-value problem
EI θ'' = q (L − s) cos θ, θ(0) = θ0, θ'(L) = 0 (scipy solve_bvp, tol 1e-10), whose clamp
moment is EI |θ'(0)|. Hanging straight down (α = 0) the moment is zero.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from solver.cli import main
from solver.scenario import load_scenario
from solver.study import run_study

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "one_sided" / "one_sided_cu.toml"

RHO_L, EI, L, G = 0.62, 0.5, 1.0, 9.81  # HV-50-Cu (resources/cables), 1 m, gravity
ANGLES_DEG = (0.0, 30.0, 60.0, 90.0)  # CCI axis from straight down towards +x

HEAD = """\
schema = "cablegrasp.scenario/1"
name = "one-sided"
[settings]
elements = {elements}
gravity = ["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"]
{extra}
[[cables]]
name = "free cable"
type = "HV-50-Cu"
length = "1 m"
end_b = "free"
"""


def _waypoints(angles=ANGLES_DEG) -> str:
    # no plug: EC = CCI; rpy [180°, −α, 0] puts the CCI z axis at (sin α, 0, −cos α)
    return "".join(textwrap.dedent(f"""\
        [[cables.waypoints]]
        end_a = {{ position = [0, 0, 1.5], rpy = ["180 deg", "{-a!r} deg", "0 deg"] }}
        """) for a in angles)


def write_free_cable(folder: Path, elements: int = 100, extra: str = "",
                     waypoints: str | None = None) -> Path:
    path = folder / "free.toml"
    path.write_text(HEAD.format(elements=elements, extra=extra)
                    + (_waypoints() if waypoints is None else waypoints))
    return path


def heavy_elastica_moment(q: float, ei: float, length: float, theta0: float) -> float:
    """Clamp moment EI θ'(0) (N·m, signed: < 0 = the cable pulls the clamp's axis down) of
    the inextensible heavy cantilever clamped at angle θ0 from the horizontal."""
    s = np.linspace(0.0, length, 401)
    y = np.vstack([np.full_like(s, theta0), np.zeros_like(s)])

    def bc(a, b):
        return np.array([a[0] - theta0, b[1]])

    for fac in (0.25, 0.5, 1.0):  # continuation in the load
        def rhs(s, y, fac=fac):
            return np.vstack([y[1], fac * q / ei * (length - s) * np.cos(y[0])])

        sol = solve_bvp(rhs, bc, s, y, tol=1e-10, max_nodes=200_000)
        assert sol.status == 0, sol.message
        y = sol.sol(s)
    return float(ei * sol.sol(0.0)[1])


def test_bvp_reference_is_right_in_the_small_deflection_limit():
    # stiff cantilever: the moment tends to the rigid q L^2 / 2 (first correction ~ (qL^3/EI)^2)
    q = RHO_L * G
    m = heavy_elastica_moment(q, 1e4 * EI, L, 0.0)
    assert m == pytest.approx(-q * L**2 / 2, rel=1e-6)


def test_free_cable_wrench_is_its_weight_and_the_heavy_elastica_moment(tmp_path):
    res = run_study(load_scenario(write_free_cable(tmp_path)))
    cab = res.cable("free cable")
    assert set(cab.grippers) == {"a"}  # gripper b absent, not zeros
    assert set(cab.poses_ec) == {"a"}
    assert cab.status == ["ok"] * len(ANGLES_DEG)
    q = RHO_L * G
    for k, alpha in enumerate(ANGLES_DEG):
        sol = cab.rod[k]
        assert sol.converged and sol.wrench_b is None
        F, T = sol.wrench_a[:3], sol.wrench_a[3:]  # world, on the clamp, about its point
        # the whole weight hangs on gripper a (exact up to round-off)
        np.testing.assert_allclose(F, [0.0, 0.0, -q * L], rtol=0, atol=1e-9 * q * L)
        # the weight's moment about the clamp, about world +y (it tips the axis down)
        theta0 = math.radians(alpha - 90.0)
        m_ref = heavy_elastica_moment(q, EI, L, theta0)
        assert abs(T[0]) < 1e-9 and abs(T[2]) < 1e-9
        assert T[1] == pytest.approx(-m_ref, rel=1e-4, abs=1e-9 * q * L * L)
        # and the same wrench in gripper a's CCI frame
        assert np.linalg.norm(cab.grippers["a"].wrench_cci[k][:3]) == pytest.approx(q * L,
                                                                                 rel=1e-12)
    # hanging straight down: pure tension along the CCI axis (+z of the CCI frame)
    np.testing.assert_allclose(cab.grippers["a"].wrench_cci[0], [0, 0, q * L, 0, 0, 0],
                               atol=1e-9)
    # horizontal: 2.129 N·m (a rigid 1 m rod would give q L^2/2 = 3.04 N·m)
    assert abs(cab.rod[-1].wrench_a[4]) == pytest.approx(2.12924, rel=1e-5)


def test_sample_runs_and_writes_only_gripper_a(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "solver", "run", str(SAMPLE), "--out",
                           str(out), "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    with open(out / "grasp_forces.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["gripper"] for r in rows} == {"a"}
    assert {r["surface_pair"] for r in rows} == {"SP1", "SP2", "SP3", "SP4"}
    assert {r["status"] for r in rows} == {"ok"}
    q = RHO_L * G
    wp1 = [r for r in rows if r["waypoint"] == "1"]
    for r in wp1:  # supply: hanging straight down from the upright plug
        assert float(r["Fz_N"]) == pytest.approx(q * L, rel=1e-9)
        assert abs(float(r["Ty_Nm"])) < 1e-9
    # planar SP1 holding the pure axial pull: f = F / (2 μ) (SPEC 3, μ = 0.5)
    assert float(next(r for r in wp1 if r["surface_pair"] == "SP1")["required_force_N"]) \
        == pytest.approx(q * L / (2 * 0.5), rel=1e-4)
    last = [r for r in rows if r["waypoint"] == "15"]
    for r in last:  # mated horizontally: the heavy cantilever
        assert math.hypot(float(r["Fx_N"]), float(r["Fz_N"])) == pytest.approx(q * L, rel=1e-9)
        assert math.hypot(float(r["Tx_Nm"]), float(r["Ty_Nm"]), float(r["Tz_Nm"])) == \
            pytest.approx(-heavy_elastica_moment(q, EI, L, 0.0), rel=1e-4)
    # the force grows as the cable swings out (the leverage), every pair, WP 1 → 15
    for sp in ("SP1", "SP2", "SP3", "SP4"):
        f = [float(r["required_force_N"]) for r in rows
             if r["surface_pair"] == sp and r["waypoint"] in ("1", "15")]
        assert f[1] > 5 * f[0]
    doc = json.loads((out / "results.json").read_text())
    cab = doc["cables"][0]
    assert set(cab["grippers"]) == {"a"} and set(cab["ec_poses_world"]) == {"a"}
    assert doc["input"]["cables"][0]["end_b"] == "free"
    assert (out / "report.xlsx").stat().st_size > 0
    assert [p.name for p in (out / "plots").iterdir()] == ["free_cable.png"]
    assert "free cable" in proc.stdout and " b " not in proc.stdout.split("recommended")[0]


# ------------------------------------------------------------------------------ input
CLAMPED_B = 'end_b = { position = [0, 0, 0.5], rpy = ["180 deg", "0 deg", "0 deg"] }'


@pytest.mark.parametrize("case, field, fragment", [
    ("end_a_free", "cables[0].end_a", "only end B can be free"),
    ("end_b_word", "cables[0].end_b", 'expected a table (supply, mating) or "free"'),
    ("plug_b", "cables[0].plug_b", "remove plug_b"),
    ("waypoint_end_b", "cables[0].waypoints[1].end_b", "a waypoint gives only end_a"),
    ("delay_b", "cables[0].delays[0].gripper", "no gripper b to delay"),
    ("trajectory", "cables[0].trajectory", "a single plug follows"),
    ("table_b", "cables[0].wrench_table", "rows for gripper b, but end B is free"),
    ("table_plug_b", "cables[0].plug_b", "already in gripper a's measured rows"),
    ("nothing", "cables[0]", 'end_b = "free" for a free end B'),
    ("verify_text", "settings.verify", "expected true or false"),
])
def test_bad_free_end_inputs_name_file_key_and_reason(case, field, fragment, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(_bad_text(case, tmp_path))
    assert main(["check", str(path)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert ("w.csv" if case == "table_b" else "bad.toml") in err[0]
    assert field in err[0] and fragment in err[0], err[0]


def _bad_text(case: str, folder: Path) -> str:
    head = HEAD.format(elements=10, extra='verify = "yes"' if case == "verify_text" else "")
    wps = _waypoints((0.0, 30.0))
    if case == "end_a_free":
        return head.replace('end_b = "free"', 'end_a = "free"') + wps
    if case == "end_b_word":
        return head.replace('"free"', '"loose"') + wps
    plug = ('[[plugs]]\nname = "p"\nmesh = "plug.stl"\ncci = { position = [0, 0, 0], '
            'rpy = ["0 deg", "0 deg", "0 deg"] }\n')
    if case == "plug_b":
        (folder / "plug.stl").write_text("solid x\nendsolid x\n")
        return head.replace("[[cables]]", plug + "[[cables]]") + 'plug_b = "p"\n' + wps
    if case == "table_plug_b":  # a dangling plug B, but the wrenches are measured
        (folder / "plug.stl").write_text("solid x\nendsolid x\n")
        (folder / "w.csv").write_text("waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
                                      "1,a,0,0,1,0,0,0\n")
        return (head.replace("[[cables]]", plug + 'mass = "0.2 kg"\n[[cables]]')
                + 'plug_b = "p"\nwrench_table = "w.csv"\n')
    if case == "waypoint_end_b":
        return head + wps + CLAMPED_B + "\n"
    if case == "delay_b":
        return head + _automatic() + ('[[cables.delays]]\ngripper = "b"\nfrom_waypoint = 2\n'
                                      'to_waypoint = 3\ndelay = "0.1 s"\n')
    if case == "trajectory":
        return head + _automatic() + '[cables.trajectory]\nkind = "relaxed"\n'
    if case == "table_b":
        (folder / "w.csv").write_text("waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
                                      "1,a,0,0,0,0,0,0\n1,b,0,0,0,0,0,0\n")
        return head + 'wrench_table = "w.csv"\n'
    if case == "nothing":
        return head
    return head + wps  # verify_text


def _automatic() -> str:
    return textwrap.dedent("""\
        [cables.end_a]
        supply = { position = [0, 0, 1.2], rpy = ["0 deg", "0 deg", "0 deg"] }
        mating = { position = [0.5, 0.3, 1.1], rpy = ["0 deg", "90 deg", "0 deg"] }
        """)


def test_free_end_without_gravity_is_warned_about(tmp_path):
    path = tmp_path / "g0.toml"
    path.write_text(HEAD.format(elements=10, extra="").replace("-9.81 m/s^2", "0 m/s^2")
                    + _waypoints((0.0,)))
    sc = load_scenario(path)
    assert sc.cables[0].free_end_b and sc.cables[0].grippers == ("a",)
    assert any("gravity is zero" in w for w in sc.warnings)
