"""Bundle entry point of ``cablegrasp`` (the desktop app): runs ``desktop.app:main``.

PyInstaller needs a script, not a ``module:function`` reference; this is the frozen
equivalent of the ``[project.gui-scripts]`` entry in pyproject.toml.
"""

import sys

from desktop.app import main

if __name__ == "__main__":
    sys.exit(main())
