"""Bundle entry point of ``cablegrasp-solver`` (headless): runs ``solver.cli:main``.

PyInstaller needs a script, not a ``module:function`` reference; this is the frozen
equivalent of the ``[project.scripts]`` entry in pyproject.toml.
"""

import sys

from solver.cli import main

if __name__ == "__main__":
    sys.exit(main())
