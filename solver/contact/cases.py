"""The broad case set of jaw geometries, friction values and loads on which the contact
routes are compared (accuracy table in docs/contact.md, property tests, benchmark).

Geometries (EC frame, metres): flat 20 × 10 mm jaws; cylindrical jaws R 10 mm, 20 mm long,
wrapping 30°, 60° and 90° each; spherical caps R 10 mm, 30° polar half-angle; V-ridges
with 45° flanks; the four surface pairs of the HV50 plug (resources/plugs/hv50). Each at
μ = 0.2, 0.5 and 1.0, uniform pressure, default refinement (≥ 300 elements per jaw).
Loads: random mixed force/torque wrenches on the plug (forces ~40 N, torques ~0.3 N·m per
component, Gaussian) plus pure forces and pure torques.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from solver.contact import shapes
from solver.contact.jaw import JawSurface
from solver.contact.pair import auto_refined, build_jaws
from solver.contact.patches import Patch

MUS = (0.2, 0.5, 1.0)


def _hv50_pair(k: int) -> tuple[Patch, Patch]:
    from solver.library import RESOURCES

    folder = RESOURCES / "plugs" / "hv50"
    return tuple(Patch.from_file(folder / f"sp{k}_{j}.stl", 1e-3, field=f"sp{k}_{j}")
                 for j in ("a", "b"))


GEOMETRIES: dict[str, Callable[[], tuple[Patch, Patch]]] = {
    "flat 20x10 mm": shapes.flat_pair,
    "arc 30 deg": lambda: shapes.cylinder_pair(half_angle=math.radians(15), n_theta=8),
    "arc 60 deg": lambda: shapes.cylinder_pair(half_angle=math.radians(30), n_theta=16),
    "arc 90 deg": lambda: shapes.cylinder_pair(half_angle=math.radians(45), n_theta=24),
    "sphere cap 30 deg": shapes.sphere_cap_pair,
    "V-groove 45 deg": shapes.v_groove_pair,
    **{f"HV50 SP{k}": (lambda k=k: _hv50_pair(k)) for k in range(1, 5)},
}


@dataclass(frozen=True)
class Case:
    """One geometry at one friction coefficient: its patches and element models."""

    geometry: str
    mu: float
    patches: tuple[Patch, Patch]
    jaws: tuple[JawSurface, JawSurface]

    @property
    def name(self) -> str:
        return f"{self.geometry}, mu {self.mu:g}"


def cases(geometries: tuple[str, ...] | None = None, mus: tuple[float, ...] = MUS
          ) -> Iterator[Case]:
    """Every (geometry, μ) of the set; patches auto-refined like ``SurfacePairModel``."""
    for name in geometries or tuple(GEOMETRIES):
        pa, pb = (auto_refined(p) for p in GEOMETRIES[name]())
        for mu in mus:
            _, ja, jb = build_jaws(pa, pb, mu, "uniform")
            yield Case(name, mu, (pa, pb), (ja, jb))


def loads(k: int, seed: int = 0, force: float = 40.0, torque: float = 0.3) -> np.ndarray:
    """k external wrenches (k, 6) on the plug (EC frame, N, N·m): mixed Gaussian loads,
    every fifth a pure force and every fifth (offset) a pure torque."""
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((k, 6))
    w[:, :3] *= force
    w[:, 3:] *= torque
    w[1::5, 3:] = 0.0
    w[3::5, :3] = 0.0
    return w
