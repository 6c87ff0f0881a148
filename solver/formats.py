"""The named choices the scenario format offers, each list defined once, and how the
result files write numbers.

The modules that implement them (``solver.contact.mesh`` reads the mesh files,
``solver.contact.pressure`` the pressure models, ``solver.study`` dispatches the contact
methods) and the ones that offer them (the scenario reader, the CLI, the desktop app)
all take them from here. This module imports nothing of the project, so every layer may
use it.
"""

import math

#: Mesh files read through trimesh (lower-case suffixes).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")
#: STEP files, read through OpenCASCADE where it is installed.
STEP_SUFFIXES = (".step", ".stp")
#: Every file a plug, jaw patch or scene object may be given as.
ALL_MESH_SUFFIXES = MESH_SUFFIXES + STEP_SUFFIXES
#: Pressure distributions over a jaw patch (docs/contact.md).
PRESSURE_MODELS = ("uniform", "hertz")
#: Required-grasp-force methods: the exact conic solve (default) and the 6DLS routes.
CONTACT_METHODS = ("exact", "lp", "socp", "hull")


def csv_number(x: float | None) -> str:
    """A number as the CSV files hold it: 9 significant digits, ``inf``/``-inf``, ``nan``;
    None → empty."""
    if x is None:
        return ""
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.9g}"


def json_number(x: float | None) -> float | str | None:
    """A JSON-safe number: finite floats as they are, inf/nan as the CSV writes them."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else csv_number(x)
