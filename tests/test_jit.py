"""numba's cache loads without its compiler's refresh (solver.jit.load_cached_without_refresh).

Each case runs in a fresh interpreter, since the loader is installed once per process and
what numba has imported is the evidence: a kernel compiled on a cache miss, then loaded
from the cache by a second process, gives the same numbers as numba's own loader, and the
load imports none of the implementation modules numba's refresh would.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

#: a kernel with what the project's kernels use: arrays (NRT allocation), BLAS (np.dot),
#: libm, a tuple return, an error path
_KERNEL = textwrap.dedent("""
    import math
    import numba
    import numpy as np

    from solver.jit import cache_enabled

    CACHE = cache_enabled(__file__)


    @numba.njit(cache=CACHE, error_model="numpy", nogil=True)
    def kernel(a, b, k):
        if k < 0:
            raise ValueError("negative k")
        out = np.empty(a.shape[0])
        for i in range(a.shape[0]):
            out[i] = math.sin(a[i, 0]) + k * math.exp(-a[i, 1] ** 2)
        return out, np.dot(a, b)
""")

#: argv[1]: the folder of kernel.py; prints one JSON line: the kernel's results, numba's
#: cache hits/misses and how often numba's compiler contexts were refreshed
_CALL = """
import json, os, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from numba.core.base import BaseContext
refreshes = []
numbas_refresh = BaseContext.refresh
def counted_refresh(self):
    refreshes.append(type(self).__name__)
    return numbas_refresh(self)
BaseContext.refresh = counted_refresh
import kernel
from numba.core import caching
if os.environ.get("OWN_LOADER"):  # numba's own loader, for comparison
    caching.Cache.load_overload = caching.Cache.load_overload.numbas
a = np.linspace(0.0, 1.0, 12).reshape(6, 2)
out, prod = kernel.kernel(a, np.array([0.5, -2.0]), 3)
try:
    kernel.kernel(a, np.array([0.5, -2.0]), -1)
    error = None
except ValueError as exc:
    error = str(exc)
stats = kernel.kernel.stats
print("RESULT " + json.dumps({
    "out": out.tolist(), "prod": prod.tolist(), "error": error,
    "hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values()),
    "refreshed": len(refreshes) > 0,
    "light_loader": getattr(caching.Cache.load_overload, "without_refresh", False)}))
"""


def _call(folder, env) -> dict:
    proc = subprocess.run([sys.executable, "-c", _CALL, str(folder)], env=env,
                          capture_output=True, text=True, timeout=600, check=False)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
    assert proc.returncode == 0 and line is not None, proc.stderr[-3000:]
    return json.loads(line.removeprefix("RESULT "))


def test_a_cached_kernel_loads_without_the_refresh_and_gives_numbas_results(tmp_path):
    (tmp_path / "kernel.py").write_text(_KERNEL)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    compiled = _call(tmp_path, env)
    # a miss compiles as before: numba's compiler refreshes its contexts itself
    assert compiled["misses"] == 1 and compiled["hits"] == 0 and compiled["refreshed"]
    assert compiled["light_loader"]
    loaded = _call(tmp_path, env)
    assert loaded["hits"] == 1 and loaded["misses"] == 0
    assert not loaded["refreshed"], "the cache load refreshed numba's compiler"
    for key in ("out", "prod", "error"):
        assert loaded[key] == compiled[key]
    assert loaded["error"] == "negative k"


def test_numbas_own_loader_gives_the_same_results(tmp_path):
    """The reference: the same kernel loaded from the same cache by numba's own method."""
    (tmp_path / "kernel.py").write_text(_KERNEL)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    light = [_call(tmp_path, env), _call(tmp_path, env)][1]
    own = _call(tmp_path, {**env, "OWN_LOADER": "1"})
    assert own["hits"] == 1 and own["refreshed"] and not own["light_loader"]
    for key in ("out", "prod", "error"):
        assert own[key] == light[key]
