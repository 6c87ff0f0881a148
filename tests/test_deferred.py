"""Stand-ins for deferred imports (solver/deferred.py): what is bound to them works, and
the real modules they load are the same as after a usual import."""

from __future__ import annotations

import subprocess
import sys


def _run(code: str) -> None:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_a_submodule_imported_while_its_package_is_deferred_is_the_packages_later():
    """A submodule imported under a stand-in (solver.deferred) becomes the real package's
    submodule when the package loads, as after a usual import: the package's __init__
    that imports it again and reads the name it binds runs (asyncio's reads
    ``coroutines.__all__``), and no module is imported twice."""
    _run("""
import sys
from solver.deferred import Deferred, defer
stand_in = defer("asyncio")
assert isinstance(sys.modules["asyncio"], Deferred)
import asyncio.coroutines
coroutines = sys.modules["asyncio.coroutines"]
assert isinstance(sys.modules["asyncio"], Deferred) and asyncio is stand_in
assert asyncio.coroutines is coroutines and "asyncio.base_events" not in sys.modules

async def three():
    return 3

assert asyncio.run(three()) == 3                        # loads the package
real = sys.modules["asyncio"]
assert type(real) is not Deferred and real.coroutines is coroutines
assert sys.modules["asyncio.coroutines"] is coroutines
assert coroutines.__spec__.name == "asyncio.coroutines" and coroutines.__spec__.origin
assert real.iscoroutinefunction(three) and asyncio.iscoroutinefunction(three)
print("ok")
""")


def test_a_deferred_submodule_loads_after_its_deferred_package_and_forwards_stay_lazy(
        tmp_path):
    """A deferred submodule whose package is deferred too loads after the package (as a
    usual import), and a forward to a name the package imports only on request (scipy's
    lazily imported submodules) is not resolved while the package loads: SciPy's
    scipy.sparse / .linalg / .csgraph cycle imports as usual, from either end, with a
    library that bound forwards to all three (as trimesh does)."""
    (tmp_path / "binds_sparse.py").write_text(
        "from scipy.sparse import coo_matrix, csgraph\n"
        "from scipy.sparse.linalg import spsolve\n")
    for first in ("from scipy.sparse.linalg import LinearOperator",
                  "from scipy.sparse import issparse", "import scipy.optimize",
                  "binds_sparse.spsolve", "binds_sparse.csgraph.laplacian"):
        _run(f"""
import sys
sys.path.insert(0, {str(tmp_path)!r})
from solver.deferred import Deferred, Forward, import_deferring
binds_sparse = import_deferring("binds_sparse", {{"scipy.sparse": ("csgraph", "coo_matrix"),
                                                 "scipy.sparse.linalg": ("spsolve",)}})
assert isinstance(sys.modules["scipy.sparse"], Deferred)
assert isinstance(binds_sparse.csgraph, Forward) and isinstance(binds_sparse.spsolve, Forward)
{first}
import scipy.sparse, scipy.sparse.linalg, scipy.sparse.csgraph
assert type(scipy.sparse) is not Deferred and type(scipy.sparse.linalg) is not Deferred
assert scipy.sparse.linalg is sys.modules["scipy.sparse.linalg"]
assert scipy.sparse.csgraph.connected_components(scipy.sparse.eye(3))[0] == 3
assert binds_sparse.coo_matrix is scipy.sparse.coo_matrix
assert binds_sparse.csgraph.connected_components(scipy.sparse.eye(2))[0] == 2
assert binds_sparse.spsolve(scipy.sparse.eye(2, format="csc"), [1.0, 2.0])[1] == 2.0
print("ok")
""")
