"""CableGrasp solver: rod FE cable mechanics, 6DLS / exact contact model, grasp forces.

Headless: this package never imports Qt.
"""

__version__ = "0.1.0"
