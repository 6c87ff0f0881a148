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


@dataclass(frozen=True)
class TipBody:
    """A rigid body hanging on a free end B (plug B of a one-sided grasp): a dead load.

    ``weight``: its weight m g (N, world components) and ``offset``: c, its centre of mass
    relative to the rod's end node N (m, components in the rod's material frame R_N at
    s = L: d1, d2, d3). Its potential is ``-W . (x_N + R_N c)``: the force part ``-W . x_N``
    is a node load on node N (:meth:`Discretization.node_loads` ``tip_force``), the
    frame-dependent part ``-W . R_N c`` is this class (energy, gradient, Hessian w.r.t. the
    body increment ``R_N <- R_N expm(w)`` of node N's frame).

    With ``G = R_N^T W`` (the weight in material components):
    ``E(w) = -G . expm(w) c = -G.c - w.(c x G) - 1/2 G.(w x (w x c)) + O(w^3)``, so the
    gradient is ``dE/dw = G x c`` (minus the weight's moment about node N, material) and
    the Hessian ``(G.c) I - (G c^T + c G^T) / 2`` (symmetric, exact at w = 0).
    """

    weight: np.ndarray   # (3,) N, world
    offset: np.ndarray   # (3,) m, material frame of node N

    def energy(self, r_n: np.ndarray) -> float:
        """Frame-dependent potential ``-W . R_N c`` (J)."""
        return -float(self.weight @ (r_n @ self.offset))

    def gradient(self, r_n: np.ndarray) -> np.ndarray:
        """``dE/dw`` at node N (N*m, material components)."""
        return np.cross(r_n.T @ self.weight, self.offset)

    def hessian(self, r_n: np.ndarray) -> np.ndarray:
        """``d2E/dw2`` at node N (3, 3), N*m/rad."""
        g = r_n.T @ self.weight
        c = self.offset
        return float(g @ c) * np.eye(3) - 0.5 * (np.outer(g, c) + np.outer(c, g))

    def scaled(self, factor: float) -> TipBody:
        """The same body with its weight times ``factor`` (load ramps)."""
        return TipBody(factor * np.asarray(self.weight, dtype=float),
                       np.asarray(self.offset, dtype=float))

    @classmethod
    def build(cls, mass: float, gravity: np.ndarray, offset: np.ndarray) -> TipBody:
        """From the mass (kg), gravity (m/s^2, world) and the offset (m, material frame)."""
        m = float(mass)
        if not np.isfinite(m) or m < 0.0:
            raise InputError(f"must be a non-negative finite number, got {mass!r}",
                             field="tip_mass")
        c = np.asarray(offset, dtype=float).reshape(3)
        if not np.all(np.isfinite(c)):
            raise InputError(f"must be finite, got {offset!r}", field="tip_offset")
        return cls(m * np.asarray(gravity, dtype=float).reshape(3), c)
