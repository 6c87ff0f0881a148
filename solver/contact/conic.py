"""One clarabel program per surface pair, built once, re-solved for each wrench.

Every gauge problem of this package (ellipsoid SOCP, vertex LP, exact element cones) has
the form: minimise the first variable f subject to ``A z + s = b``, ``s ∈ cones``, where
only the first six entries of ``b`` — the unit direction of the wrench to hold — change
between calls. Building the KKT structure once and updating ``b`` is what makes a solve
cost a fraction of a millisecond.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import clarabel
import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp


def scaled(w: np.ndarray, length: float) -> np.ndarray:
    """Wrench(es) in scaled coordinates [F, T/ℓ] (ℓ a length of the jaws, m)."""
    w = np.array(w, dtype=float)
    w[..., 3:] /= length
    return w


def unscaled(w: np.ndarray, length: float) -> np.ndarray:
    """Wrench(es) from scaled coordinates [F, T/ℓ] back to [F, T]."""
    w = np.array(w, dtype=float)
    w[..., 3:] *= length
    return w


def unit_direction(x: np.ndarray, length: float) -> tuple[np.ndarray, float]:
    """The scaled wrench of ``x`` (6,) as a unit direction and its norm; a zero wrench
    gives (zeros, 0.0). A gauge is positively homogeneous: gauge(x) = norm · gauge(unit)."""
    xs = scaled(x, length)
    norm = float(np.linalg.norm(xs))
    return (xs / norm if norm > 0 else xs), norm


class GaugeProgram:
    """``min f`` over ``z = [f, …]`` with ``A z + s = b(d)``, ``s ∈ cones``."""

    def __init__(self, A: sp.csc_matrix | np.ndarray, cones: list, tol: float):
        # SciPy's sparse matrices (~0.3 s of import) only where a conic program is built:
        # a run whose contact models come from the disk cache may never build one
        import scipy.sparse as sp

        self.A = sp.csc_matrix(A)
        nvar = self.A.shape[1]
        self.P = sp.csc_matrix((nvar, nvar))
        self.q = np.zeros(nvar)
        self.q[0] = 1.0
        self.cones = cones
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = tol
        s.presolve_enable = False
        self.settings = s
        self._solver: clarabel.DefaultSolver | None = None

    def solve(self, direction: np.ndarray):
        """Solve for the unit wrench ``direction`` (6,); returns clarabel's solution."""
        b = np.zeros(self.A.shape[0])
        b[:6] = direction
        if self._solver is None or not self._solver.is_data_update_allowed():
            self._solver = clarabel.DefaultSolver(self.P, self.q, self.A, b, self.cones,
                                                  self.settings)
        else:
            self._solver.update(b=b)
        return self._solver.solve()
