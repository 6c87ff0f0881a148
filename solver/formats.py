"""The named choices the scenario format offers, each list defined once.

The modules that implement them (``solver.contact.mesh`` reads the mesh files,
``solver.contact.pressure`` the pressure models, ``solver.study`` dispatches the contact
methods) and the ones that offer them (the scenario reader, the CLI, the desktop app)
all take them from here. This module imports nothing, so every layer may use it.
"""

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
