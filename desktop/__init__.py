"""CableGrasp desktop application (PySide6 + pyvistaqt) on top of the solver's public API.

The GUI edits a :class:`solver.scenario.Scenario` and calls the solver; it holds no
physics. Start it with ``python -m desktop [SCENARIO]`` or the ``cablegrasp`` command.
"""

import os

os.environ.setdefault("QT_API", "pyside6")
