"""Contact models survive pickling (process pools): element arrays kept, solvers rebuilt."""

from __future__ import annotations

import pickle

import numpy as np

from solver.contact import SurfacePairModel, shapes


def test_pickled_model_gives_the_same_forces():
    model = SurfacePairModel.build(*shapes.cylinder_pair(), 0.5, n_vertices=16, n_twists=300)
    w = np.array([[0, 0, -75, 0, 0, 0], [10, -5, 20, 0.1, -0.05, 0.2]], float)
    before = {m: model.required_forces(w, m) for m in ("exact", "exact-conic", "lp", "socp")}
    model.hull()                                    # Qhull object in the cache: not picklable
    clone = pickle.loads(pickle.dumps(model))
    assert clone._cache == {} and clone._shared == {}
    for method, forces in before.items():
        np.testing.assert_allclose(clone.required_forces(w, method), forces, rtol=1e-12)
    assert clone.required_force(w[0], "hull").force == model.required_force(w[0], "hull").force
