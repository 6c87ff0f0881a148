"""Shared builders for the selection tests: issue 12's flat-jaw case as scenario files."""

from __future__ import annotations

from pathlib import Path

import trimesh

from solver.contact import shapes

FLAT_CSV = "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n" + "".join(
    f"{k},a,0,30,0,0,0,0\n" for k in (1, 2, 3))

CATALOGUE = """schema = "cablegrasp.grippers/1"
vendor = "Test"
source = "illustrative"

[[models]]
model = "WEAK"            # grip force 50 N < S·F* = 60 N
part_number = "T-1"
grip_force = "50 N"
max_finger_length = "80 mm"
Fz_max = "100 N"
Mx_max = "5 N*m"
My_max = "5 N*m"
Mz_max = "5 N*m"
mass = "0.1 kg"

[[models]]
model = "SHORT"           # fingers up to 40 mm < 50 mm
part_number = "T-2"
grip_force = "100 N"
max_finger_length = "40 mm"
Fz_max = "100 N"
Mx_max = "5 N*m"
My_max = "5 N*m"
Mz_max = "5 N*m"
mass = "0.2 kg"

[[models]]
model = "SOFTGUIDE"       # Mx 0.75 N*m > 0.5 N*m
part_number = "T-3"
grip_force = "100 N"
max_finger_length = "80 mm"
Fz_max = "100 N"
Mx_max = "0.5 N*m"
My_max = "5 N*m"
Mz_max = "5 N*m"
mass = "0.3 kg"

[[models]]
model = "CRUSHER"         # 200 N on 200 mm² = 1 MPa > 0.9 MPa (180 N permissible)
part_number = "T-4"
grip_force = "200 N"
max_finger_length = "80 mm"
Fz_max = "100 N"
Mx_max = "5 N*m"
My_max = "5 N*m"
Mz_max = "5 N*m"
mass = "0.4 kg"

[[models]]
model = "GOOD"            # passes every check
part_number = "T-5"
grip_force = "100 N"
max_finger_length = "80 mm"
Fz_max = "100 N"
Mx_max = "1 N*m"
My_max = "5 N*m"
Mz_max = "5 N*m"
mass = "0.5 kg"

[[models]]
model = "HEAVY"           # passes too, but heavier
part_number = "T-6"
grip_force = "150 N"
max_finger_length = "80 mm"
Fz_max = "100 N"
Mx_max = "2 N*m"
My_max = "5 N*m"
Mz_max = "5 N*m"
mass = "0.9 kg"
"""


def _stl(path: Path, verts, faces, scale: float = 1000.0) -> None:
    trimesh.Trimesh(verts * scale, faces, process=False).export(path)


def flat_jaw_files(folder: Path, *, selection: str | None = None, pair_keys: str = "",
                   plug_keys: str = "", catalogue: str = CATALOGUE) -> Path:
    """Plug 10 × 20 × 10 mm centred on the EC origin, jaws x = ±5 mm (20 × 10 mm),
    grasp axis x; wrench table of 3 waypoints, F_y = 30 N at gripper a; CCI = EC;
    no mating wrench, no gravity. Returns the scenario path."""
    folder.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=[0.01, 0.02, 0.01])
    _stl(folder / "plug.stl", box.vertices, box.faces)
    for name, x, n in (("jaw_a", -0.005, (-1, 0, 0)), ("jaw_b", 0.005, (1, 0, 0))):
        v, f = shapes.rectangle(0.02, 0.01, centre=(x, 0, 0), normal=n, na=20, nb=10,
                                u_dir=(0, 1, 0))
        _stl(folder / f"{name}.stl", v, f)
    (folder / "wrenches.csv").write_text(FLAT_CSV)
    (folder / "grippers.toml").write_text(catalogue)
    if selection is None:
        selection = 'catalogue = "grippers.toml"\nsafety_factor = 2'
    text = f"""schema = "cablegrasp.scenario/1"
name = "flat jaws"

[settings]
gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]
friction = 0.5
mating_wrench = ["0 N", "0 N", "0 N", "0 N*m", "0 N*m", "0 N*m"]

[selection]
{selection}

[[plugs]]
name = "box"
mesh = "plug.stl"
mesh_unit = "mm"
cci = {{ position = ["0 mm", "0 mm", "0 mm"], rpy = ["0 deg", "0 deg", "0 deg"] }}
{plug_keys}

[[plugs.surface_pairs]]
name = "SP1"
jaw_a = "jaw_a.stl"
jaw_b = "jaw_b.stl"
grasp_axis = [1, 0, 0]
{pair_keys or 'approach = [0, 0, 1]' + chr(10) + 'finger_length = "50 mm"'}

[[cables]]
name = "X"
type = "HV-50-Cu"
length = "0.3 m"
plug_a = "box"
wrench_table = "wrenches.csv"
"""
    path = folder / "flat.toml"
    path.write_text(text)
    return path
