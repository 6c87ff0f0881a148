"""What a `run` imports (issue 11: the CLI run in ≤ 4 s): a run whose texts are all plain
(solver.units) never imports pint (~0.3 s of CPU), and with its contact models in the disk
cache a fresh `python -m solver run` loads no mesh library and none of SciPy's big packages
(linalg, sparse, spatial: ~0.8 s of CPU together) either, and gives the same bytes."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from desktop_helpers import write_small_scenario

#: run in a fresh interpreter: the CLI `run` of argv[1] into argv[2], then one JSON line
#: with the modules of interest it imported
_RUN = """
import json, sys
from solver.cli import main
rc = main(["run", sys.argv[1], "--out", sys.argv[2], "--quiet"])
names = ("trimesh", "pint", "scipy.linalg", "scipy.sparse", "scipy.spatial", "scipy.optimize")
print("IMPORTED " + json.dumps({"rc": rc, "modules": [n for n in names if n in sys.modules],
                                "tables": "scipy.linalg.cython_blas" in sys.modules}))
"""


def _run(scenario, out, env) -> dict:
    proc = subprocess.run([sys.executable, "-c", _RUN, str(scenario), str(out)], env=env,
                          capture_output=True, text=True, timeout=900, check=False)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("IMPORTED ")), None)
    assert proc.returncode == 0 and line is not None, proc.stderr[-3000:]
    return json.loads(line.removeprefix("IMPORTED "))


def test_a_warm_run_imports_no_mesh_library_no_pint_and_no_big_scipy_package(tmp_path):
    scenario = write_small_scenario(tmp_path / "study")
    env = {**os.environ, "CABLEGRASP_CACHE_DIR": str(tmp_path / "cache"),
           "CABLEGRASP_PLOT_WORKERS": "0"}
    env.pop("CABLEGRASP_CACHE", None)
    cold = _run(scenario, tmp_path / "cold", env)
    # the meshes were read; the texts were read without pint (solver.units' plain route)
    assert cold["rc"] == 0 and "trimesh" in cold["modules"] and "pint" not in cold["modules"]
    warm = _run(scenario, tmp_path / "warm", env)
    assert warm == {"rc": 0, "modules": [], "tables": True}
    for name in ("grasp_forces.csv", "plots"):
        a, b = tmp_path / "cold" / name, tmp_path / "warm" / name
        files = sorted(p.relative_to(a) for p in a.rglob("*")) if a.is_dir() else [None]
        for rel in files:
            x, y = (a, b) if rel is None else (a / rel, b / rel)
            assert x.read_bytes() == y.read_bytes(), x


def test_scipy_linalg_works_after_numba_took_its_tables():
    """numba gets scipy.linalg's compiled BLAS/LAPACK tables without the package
    (solver.jit.load_scipy_tables); the package imports as usual afterwards and finds
    them, and numba's BLAS works."""
    code = """
import sys
import numpy as np
from solver.jit import load_scipy_tables
load_scipy_tables()
assert "scipy.linalg" not in sys.modules and "scipy.linalg.cython_blas" in sys.modules
import numba
@numba.njit
def dot(a, b):
    return np.dot(a, b)
assert dot(np.arange(3.0), np.ones(3)) == 3.0
assert "scipy.linalg" not in sys.modules
import scipy.linalg
from scipy.linalg import cython_blas
assert cython_blas is sys.modules["scipy.linalg.cython_blas"]
assert np.allclose(scipy.linalg.solve(np.diag([2.0, 4.0]), np.ones(2)), [0.5, 0.25])
from scipy.linalg.lapack import dpbtrf
from scipy.sparse.linalg import eigsh
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-3000:]
