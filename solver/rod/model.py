"""Rod properties and the discretisation they define.

Discretisation (see docs/rod.md): ``N`` elements of equal length ``h = L/N``; nodes
``0..N`` carry a position ``x_i`` (world, m) and a material frame ``R_i`` (columns d1, d2,
d3, world components). Each element has constant strains (helicoidal interpolation):
curvature/twist ``kappa = log(R_e^T R_{e+1}) / h`` and stretch/shear
``Gamma = J_l(h kappa)^{-1} R_e^T (x_{e+1}-x_e)/h - e3``, so arcs, helices, uniform twist
and uniform stretch are represented exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.errors import InputError

#: shear stiffness used for the Kirchhoff (shear-rigid) limit, relative to max(EI)/L^2
SHEAR_PENALTY = 1e6


@dataclass(frozen=True)
class RodProperties:
    """Effective cable parameters, SI units.

    EA: axial stiffness, N. EI1, EI2: bending stiffness about d1 and d2, N*m^2.
    GJ: torsional stiffness about d3, N*m^2. rho_L: mass per length, kg/m. length: m.
    """

    EA: float
    EI1: float
    EI2: float
    GJ: float
    rho_L: float
    length: float

    def validate(self) -> None:
        """Raise :class:`InputError` for non-finite or non-positive values."""
        for name in ("EA", "EI1", "EI2", "GJ", "length"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise InputError(f"must be a positive finite number, got {value!r}", field=name)
        if not np.isfinite(self.rho_L) or self.rho_L < 0.0:
            raise InputError(f"must be a non-negative finite number, got {self.rho_L!r}",
                             field="rho_L")


@dataclass(frozen=True)
class Discretization:
    """Derived per-element constants of a rod with ``n`` elements."""

    props: RodProperties
    n: int
    h: float
    bend: np.ndarray     # (3,) [EI1, EI2, GJ], N*m^2
    axial: np.ndarray    # (3,) [GA, GA, EA], N (GA: Kirchhoff penalty)

    @classmethod
    def build(cls, props: RodProperties, n_elements: int) -> Discretization:
        props.validate()
        if int(n_elements) != n_elements or n_elements < 2:
            raise InputError(f"must be an integer >= 2, got {n_elements!r}", field="elements")
        n = int(n_elements)
        ei_max = max(props.EI1, props.EI2, props.GJ)
        ga = max(props.EA, SHEAR_PENALTY * ei_max / props.length**2)
        return cls(props=props, n=n, h=props.length / n,
                   bend=np.array([props.EI1, props.EI2, props.GJ], dtype=float),
                   axial=np.array([ga, ga, props.EA], dtype=float))

    def node_loads(self, gravity: np.ndarray, tip_force: np.ndarray | None = None) -> np.ndarray:
        """Lumped dead loads on the nodes, (N+1, 3), N: weight ``rho_L g h`` (half at ends)."""
        w = self.props.rho_L * self.h * np.asarray(gravity, dtype=float)
        loads = np.tile(w, (self.n + 1, 1))
        loads[0] *= 0.5
        loads[-1] *= 0.5
        if tip_force is not None:
            loads[-1] += np.asarray(tip_force, dtype=float)
        return loads

    @property
    def moment_scale(self) -> float:
        """A moment scale max(EI)/L, N*m, for tolerances."""
        return float(self.bend.max() / self.props.length)
