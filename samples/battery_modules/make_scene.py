"""Generate the battery-modules reference scene (paper section 4.1, figure 8).

Run ``python samples/battery_modules/make_scene.py [outdir]`` (default: this folder). It
writes the scene geometry as binary STL files in millimetres, world frame, into
``outdir/scene/`` and the three scenario files ``battery_modules_cu.toml``,
``battery_modules_al.toml`` and ``battery_modules_adapted.toml`` into ``outdir``. The
scenario files refer to the plug in ``resources/plugs/hv50`` by the relative path
``../../resources/plugs/hv50/…``, i.e. they are meant to live in
``samples/battery_modules/``.

World frame: metres, z up, x along the row of modules, y from the load carrier (y < 0)
towards the back of the modules. All poses are EC-frame poses of the plugs in world.

Four battery modules stand in a row with their sockets on top. A load carrier in front
of them holds three straight, stress-free cables along world x. Cables 1 and 2 are mounted
into downward sockets (EC +z = world −z) with a 180° bend about world y; cable 1 is the
shorter one with the tighter bend. Cable 3 leaves module 3 upward, bends 90° about world
y towards +x and 90° about world z towards −y into a horizontal header on module 4: two
90° bends about two different axes. (Both plugs downward would allow only bends about one
axis: two 90° turns that bring the cable's tangent from up to down lie in one plane.)

The removal height of each cable is chosen so that the vertical removal takes about a
quarter of the whole motion: with 15 waypoints, waypoints 1–4 lie in the removal, where
the cable moves as a rigid body and stays stress-free, and the deformation starts at
waypoint 5, as in the paper.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from solver.frames import Pose  # noqa: E402
from solver.trajectory import EndMotion, MotionSettings, phase_durations  # noqa: E402

DEG = math.pi / 180.0
PLUG_DIR = "../../resources/plugs/hv50"
PLUG_NAME = "HV50 plug"
Z_CCI = 0.060
"""Distance of the CCI (back face) from the EC origin (mating face) of the HV50 plug, m."""

MOTION = MotionSettings(removal_speed=0.05, transfer_speed=0.10, rotation_speed=1.5,
                        mating_speed=0.05)
"""Nominal speeds written to ``[settings.motion]`` (SI)."""

WAYPOINTS = 15
PRE_POSE_DISTANCE = 0.030  # m
REMOVAL_FRACTION = 0.25  # share of the whole motion taken by the removal

# ---- layout (m) ----------------------------------------------------------------------
MODULE_SIZE = (0.22, 0.36, 0.15)  # x, y, z
MODULE_PITCH = 0.24  # along x; module k spans x ∈ [(k-1)·pitch, (k-1)·pitch + 0.22]
SOCKET_SIZE = (0.046, 0.034, 0.030)  # in the socket's EC frame: EC x, EC y, depth along EC +z
SOCKET_Z = MODULE_SIZE[2] + SOCKET_SIZE[2]  # mating plane of the downward sockets
CARRIER_BOX = ((-0.04, 1.00), (-0.33, -0.07), (0.0, 0.12))  # x, y, z ranges of the tray
CARRIER_SEPARATORS = (-0.16, -0.24)  # y of the thin walls between the cable rows
PLUG_AXIS_Z = 0.14  # height of the plug axes in the carrier (tray top + 20 mm)

# EC orientations (rpy, degrees; R = Rz(yaw)·Ry(pitch)·Rx(roll)).
SUPPLY_RPY_A = (180.0, 90.0, 0.0)  # EC z = world −x: plug A at the −x end, cable along +x
SUPPLY_RPY_B = (0.0, 90.0, 0.0)  # EC z = world +x: plug B at the +x end
DOWN_RPY_A = (180.0, 0.0, 0.0)  # EC z = world −z, reached from the supply by 90° about y
DOWN_RPY_B = (180.0, 0.0, 180.0)  # EC z = world −z, reached by −90° about y
SIDE_RPY_B = (0.0, 90.0, -90.0)  # EC z = world −y, reached by −90° about world z


@dataclass(frozen=True)
class CableDesign:
    """One cable of the scene: length, carrier row and the two mating poses.

    length: m. supply_center_x, supply_y: m, centre of the straight cable in the carrier.
    mating_a, mating_b: EC positions (m) in world; rpy_a, rpy_b: EC orientations (deg).
    """

    name: str
    length: float
    supply_center_x: float
    supply_y: float
    mating_a: tuple[float, float, float]
    rpy_a: tuple[float, float, float]
    mating_b: tuple[float, float, float]
    rpy_b: tuple[float, float, float]
    description: str

    def supply_poses(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """EC positions (m) of plug A and plug B in the carrier: straight, stress-free.

        CCI_B = CCI_A · Trans(0, 0, L) · Rot_x(π) with the CCI at z = −Z_CCI of the EC
        frame, so the two EC origins are L + 2·Z_CCI apart along world x.
        """
        half = (self.length + 2 * Z_CCI) / 2
        xa = round(self.supply_center_x - half, 6)
        xb = round(self.supply_center_x + half, 6)
        return (xa, self.supply_y, PLUG_AXIS_Z), (xb, self.supply_y, PLUG_AXIS_Z)


CABLES: tuple[CableDesign, ...] = (
    CableDesign("cable 1", 0.30, 0.225, -0.12,
                (0.15, 0.08, SOCKET_Z), DOWN_RPY_A, (0.30, 0.08, SOCKET_Z), DOWN_RPY_B,
                "module 1 → module 2, downward sockets 0.15 m apart along x: 180° bend about "
                "world y, the tighter one"),
    CableDesign("cable 2", 0.45, 0.51, -0.20,
                (0.38, 0.20, SOCKET_Z), DOWN_RPY_A, (0.64, 0.20, SOCKET_Z), DOWN_RPY_B,
                "module 2 → module 3, downward sockets 0.26 m apart along x: 180° bend about "
                "world y, the wider one"),
    CableDesign("cable 3", 0.40, 0.71, -0.28,
                (0.60, 0.28, SOCKET_Z), DOWN_RPY_A, (0.82, 0.11, 0.33), SIDE_RPY_B,
                "module 3 → header on module 4: up, 90° about world y towards +x, 90° about "
                "world z towards −y into a horizontal header"),
)


def _pose(position, rpy_deg) -> Pose:
    return Pose.from_rpy(position, np.asarray(rpy_deg, float) * DEG)


def end_motions(c: CableDesign, removal_height: float) -> tuple[EndMotion, EndMotion]:
    """The automatic-trajectory inputs of both plugs of cable ``c``."""
    sa, sb = c.supply_poses()
    return (EndMotion(_pose(sa, SUPPLY_RPY_A), _pose(c.mating_a, c.rpy_a), removal_height,
                      PRE_POSE_DISTANCE),
            EndMotion(_pose(sb, SUPPLY_RPY_B), _pose(c.mating_b, c.rpy_b), removal_height,
                      PRE_POSE_DISTANCE))


def removal_height(c: CableDesign) -> float:
    """Removal height (m, multiple of 5 mm) giving the removal ≈ REMOVAL_FRACTION of the motion.

    Both plugs of a cable get the same height, so the removal lifts the cable rigidly.
    """
    pt = phase_durations(*end_motions(c, 0.0), MOTION)
    rest = pt[1] + pt[2]
    t1 = REMOVAL_FRACTION / (1 - REMOVAL_FRACTION) * rest
    return round(MOTION.removal_speed * t1 / 0.005) * 0.005


# ---- geometry ------------------------------------------------------------------------
def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(extents=hi - lo)
    box.apply_translation((lo + hi) / 2)
    return box


def _socket(mating: Pose) -> trimesh.Trimesh:
    """Socket body in world (m): behind the mating face, along the insertion direction."""
    ex, ey, depth = SOCKET_SIZE
    box = trimesh.creation.box(extents=(ex, ey, depth))
    box.apply_translation((0.0, 0.0, depth / 2))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = mating.rotation, mating.position
    box.apply_transform(T)
    return box


def scene_objects() -> list[tuple[str, str, str, trimesh.Trimesh]]:
    """(name, file stem, colour, mesh in m) of every scene object."""
    out = []
    sx, sy, sz = MODULE_SIZE
    for k in range(4):
        x0 = k * MODULE_PITCH
        out.append((f"module {k + 1}", f"module_{k + 1}", "#8c96a0",
                    _box((x0, 0.0, 0.0), (x0 + sx, sy, sz))))
    for i, c in enumerate(CABLES, start=1):
        for end, pos, rpy in (("a", c.mating_a, c.rpy_a), ("b", c.mating_b, c.rpy_b)):
            mating = _pose(pos, rpy)
            sock = _socket(mating)
            lo, hi = sock.bounds
            if lo[2] > MODULE_SIZE[2] + 1e-9:  # raised header: add a post down to the module
                post = _box((lo[0], lo[1], MODULE_SIZE[2]), (hi[0], hi[1], lo[2]))
                sock = trimesh.util.concatenate([sock, post])
            out.append((f"socket cable {i} {end.upper()}", f"socket_{i}{end}", "#f28c28", sock))
    (x0, x1), (y0, y1), (z0, z1) = CARRIER_BOX
    parts = [_box((x0, y0, z0), (x1, y1, z1))]
    for yw in (y0 + 0.004, y1 - 0.004) + CARRIER_SEPARATORS:
        parts.append(_box((x0, yw - 0.002, z1), (x1, yw + 0.002, z1 + 0.03)))
    out.append(("load carrier", "carrier", "#3c6e91", trimesh.util.concatenate(parts)))
    return out


# ---- scenario files ------------------------------------------------------------------
def _num(v: float) -> str:
    text = f"{round(float(v), 6):.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _pose_toml(position, rpy_deg) -> str:
    pos = ", ".join(f'"{_num(v)} m"' for v in position)
    rpy = ", ".join(f'"{_num(v)} deg"' for v in rpy_deg)
    return f"{{ position = [{pos}], rpy = [{rpy}] }}"


def _mm(v: float) -> str:
    return f'"{_num(v * 1000)} mm"'


VARIANTS = {
    "battery_modules_cu.toml": ("battery modules, copper (reference)", "HV-50-Cu", False),
    "battery_modules_al.toml": ("battery modules, aluminium", "HV-50-Al", False),
    "battery_modules_adapted.toml": ("battery modules, copper, adapted trajectories",
                                     "HV-50-Cu", True),
}

# The adapted variant (paper section 4.3: a delay of gripper 1 over WPs 5–12 for cable 1).
# The paper's 0.08 s belongs to its own timing; here waypoints are 0.29 s apart and a delay
# of gripper a over WPs 5–12 lowers cable 1's peak by: 0.08 s → 0 %, 0.5 s → 6 %,
# 1.0 s → 22 % (SP1; measured with the rod and exact contact models). We use 1.0 s.
DELAYS = {  # cable index → (gripper, from, to, delay in s)
    0: [("a", 5, 12, 1.0)],
    2: [("b", 11, 12, 0.2)],
}


def scenario_text(title: str, cable_type: str, adapted: bool,
                  objects: list[tuple[str, str, str, trimesh.Trimesh]]) -> str:
    """The TOML text of one scenario (SPEC section 5)."""
    lines = [
        "# Battery-modules reference scene (paper section 4.1, figure 8).",
        "# Generated by make_scene.py; edit that script and re-run it instead of this file.",
        "# World frame in metres, z up; poses are plug EC frames in world.",
        'schema = "cablegrasp.scenario/1"',
        f'name = "{title}"',
        "",
        "[settings]",
        f"waypoints = {WAYPOINTS}",
        "elements = 100",
        'gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]',
        "friction = 0.5",
        'pressure = "uniform"',
        'mating_wrench = ["0 N", "0 N", "-75 N", "0 N*m", "0 N*m", "0 N*m"]',
        "",
        "[settings.motion]",
        f'removal_speed = "{_num(MOTION.removal_speed * 1000)} mm/s"',
        f'transfer_speed = "{_num(MOTION.transfer_speed * 1000)} mm/s"',
        f'rotation_speed = "{_num(MOTION.rotation_speed)} rad/s"',
        f'mating_speed = "{_num(MOTION.mating_speed * 1000)} mm/s"',
        "",
        "[[plugs]]",
        f'name = "{PLUG_NAME}"',
        f'mesh = "{PLUG_DIR}/plug.stl"',
        'mesh_unit = "mm"',
        f'cci = {{ position = ["0 mm", "0 mm", "{_num(-Z_CCI * 1000)} mm"], '
        'rpy = ["180 deg", "0 deg", "0 deg"] }',
    ]
    notes = {1: "planar, front housing (far from the CCI)",
             2: "cylindrical, front housing, same axial position as SP1",
             3: "planar, rear section (near the CCI)",
             4: "cylindrical, rear section, same axial position as SP3"}
    for i in (1, 2, 3, 4):
        lines += ["", "[[plugs.surface_pairs]]", f"# {notes[i]}", f'name = "SP{i}"',
                  f'jaw_a = "{PLUG_DIR}/sp{i}_a.stl"', f'jaw_b = "{PLUG_DIR}/sp{i}_b.stl"']
    for idx, c in enumerate(CABLES):
        h = removal_height(c)
        sa, sb = c.supply_poses()
        lines += ["", "[[cables]]", f"# {c.description}", f'name = "{c.name}"',
                  f'type = "{cable_type}"', f'length = "{_num(c.length)} m"',
                  f'plug_a = "{PLUG_NAME}"', f'plug_b = "{PLUG_NAME}"']
        for end, sup, srpy, mat, mrpy in (("a", sa, SUPPLY_RPY_A, c.mating_a, c.rpy_a),
                                          ("b", sb, SUPPLY_RPY_B, c.mating_b, c.rpy_b)):
            lines += ["", f"[cables.end_{end}]", f"supply = {_pose_toml(sup, srpy)}",
                      f"mating = {_pose_toml(mat, mrpy)}", f"removal_height = {_mm(h)}",
                      f"pre_pose_distance = {_mm(PRE_POSE_DISTANCE)}"]
        if adapted:
            for gripper, lo, hi, delay in DELAYS.get(idx, []):
                lines += ["", "[[cables.delays]]", f'gripper = "{gripper}"',
                          f"from_waypoint = {lo}", f"to_waypoint = {hi}",
                          f'delay = "{_num(delay)} s"']
    for name, stem, color, _mesh in objects:
        lines += ["", "[[scene]]", f'name = "{name}"', f'mesh = "scene/{stem}.stl"',
                  'mesh_unit = "mm"', f'color = "{color}"']
    return "\n".join(lines) + "\n"


def write_scene(outdir: str | Path) -> list[Path]:
    """Write the scene STLs (mm, world) and the three scenario TOMLs; return the paths."""
    outdir = Path(outdir)
    (outdir / "scene").mkdir(parents=True, exist_ok=True)
    objects = scene_objects()
    paths = []
    for _name, stem, _color, mesh in objects:
        mm = mesh.copy()
        mm.apply_scale(1000.0)
        path = outdir / "scene" / f"{stem}.stl"
        path.write_bytes(trimesh.exchange.stl.export_stl(mm))
        paths.append(path)
    for fname, (title, cable_type, adapted) in VARIANTS.items():
        path = outdir / fname
        path.write_text(scenario_text(title, cable_type, adapted, objects), encoding="utf-8")
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    for path in write_scene(Path(args[0]) if args else HERE):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
