"""Element-level contact model of one jaw on its patch.

Frames and units: EC frame, metres, newtons. All wrenches are ON THE PLUG,
w = [F, T] with T about the EC origin. Per element i (centroid rᵢ, outward plug normal nᵢ,
area Aᵢ, pressure pᵢ) the jaw exerts a normal force cᵢ(−nᵢ) with cᵢ = pᵢAᵢ and a friction
force tᵢ ⊥ nᵢ, |tᵢ| ≤ μcᵢ (Coulomb disc). The pressure is scaled so that the jaw's
resultant along its grasp-axis direction gⱼ is 1 N:  Σ cᵢ(−nᵢ·gⱼ) = 1.

Twists ξ = [v, ω] are velocities of the PLUG relative to the jaw, v at the EC origin;
the slip velocity of element i is v + ω × rᵢ and the friction opposes its tangential part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.contact.patches import Patch
from solver.contact.pressure import pressure_shape
from solver.errors import InputError


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices [v]× for v (..., 3)."""
    v = np.asarray(v, float)
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def tangent_bases(normals: np.ndarray) -> np.ndarray:
    """Orthonormal tangent bases (m, 3, 2) for unit normals (m, 3)."""
    helper = np.where(np.abs(normals[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(helper, normals)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(normals, e1)
    return np.stack([e1, e2], axis=2)


def move_wrench(w: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Wrench(es) (..., 6) with torque about point p → torque about the origin."""
    w = np.asarray(w, float)
    out = w.copy()
    out[..., 3:] = w[..., 3:] + np.cross(p, w[..., :3])
    return out


@dataclass(frozen=True)
class JawSurface:
    """One jaw's patch discretised for the contact model (EC frame, SI units)."""

    name: str
    r: np.ndarray          # (m, 3) element centroids, m
    n: np.ndarray          # (m, 3) outward plug normals
    area: np.ndarray       # (m,) m²
    c: np.ndarray          # (m,) normal force per element at 1 N jaw force, N
    axis: np.ndarray       # (3,) jaw push direction along the grasp axis (unit)
    mu: float
    pressure: str
    tangents: np.ndarray   # (m, 3, 2)

    @classmethod
    def build(cls, patch: Patch, axis: np.ndarray, mu: float, pressure: str,
              name: str) -> JawSurface:
        """Discretise ``patch`` and normalise its pressure along ``axis`` (unit, jaw push)."""
        r, n, area = patch.centroids, patch.normals, patch.areas
        p = pressure_shape(pressure, r, area, patch.vertices, field=f"{patch.field}.pressure")
        pa = p * area
        along = float(pa @ (-n @ axis))
        if along <= 1e-6 * float(pa.sum()):
            raise InputError("the jaw's pressure has no resultant along the grasp axis (the "
                             "patch does not face the other jaw along it)", file=patch.source,
                             field=patch.field)
        return cls(name=name, r=r, n=n, area=area, c=pa / along, axis=np.asarray(axis, float),
                   mu=float(mu), pressure=pressure, tangents=tangent_bases(n))

    @property
    def m(self) -> int:
        return int(len(self.c))

    @property
    def total_normal(self) -> float:
        """Σ pᵢAᵢ at 1 N jaw force (≥ 1 for curved jaws: the wedge effect), N."""
        return float(self.c.sum())

    @property
    def centroid(self) -> np.ndarray:
        """Pressure-weighted centroid of the patch (m)."""
        return (self.c @ self.r) / self.c.sum()

    def element_normal_wrenches(self) -> np.ndarray:
        """Per-element normal wrench per unit cᵢ: [−nᵢ, rᵢ × (−nᵢ)] (m, 6)."""
        return np.concatenate([-self.n, np.cross(self.r, -self.n)], axis=1)

    def normal_wrench(self) -> np.ndarray:
        """Wrench of the pressure at 1 N jaw force (6,), torque about the EC origin."""
        return self.c @ self.element_normal_wrenches()

    def tangential_maps(self) -> np.ndarray:
        """B (m, 2, 6): tangential coordinates of the point velocity u_F − rᵢ × u_T.

        For a wrench-space direction u = [u_F, u_T], the support of the element's friction
        disc is μcᵢ|Bᵢu|; the element wrench of a tangent force T τ is Bᵢᵀτ.
        """
        t = np.transpose(self.tangents, (0, 2, 1))            # (m, 2, 3)
        bt = -np.einsum("mkj,mji->mki", t, skew(self.r))      # tᵀ(−[r]×)
        return np.concatenate([t, bt], axis=2)

    # ------------------------------------------------------------------ support function
    def support(self, u: np.ndarray) -> np.ndarray:
        """Support function h(u) = Σ cᵢ(aᵢ·u + μ|Bᵢu|) of the jaw's set at 1 N, u (k, 6)."""
        u = np.atleast_2d(u)
        a = self.element_normal_wrenches()
        vel = u[:, None, :3] - np.cross(self.r[None], u[:, None, 3:])     # (k, m, 3)
        vn = np.einsum("kmi,mi->km", vel, self.n)
        vt = np.sqrt(np.clip(np.einsum("kmi,kmi->km", vel, vel) - vn**2, 0.0, None))
        return u @ (self.c @ a) + self.mu * vt @ self.c

    def friction_wrenches(self, twists: np.ndarray, chunk: int = 2_000_000) -> np.ndarray:
        """Frictional wrench (k, 6) on the plug for unit twists ξ = [v, ω] (k, 6).

        Each element contributes −μcᵢ t̂ᵢ with t̂ᵢ the unit tangential slip direction of
        v + ω × rᵢ (zero where the element does not slip). Torque about the EC origin.
        Vectorised over twists × elements, in chunks of ``chunk`` twist-element pairs.
        """
        return self.friction_and_dissipation(twists, chunk, dissipation=False)[0]

    def friction_and_dissipation(self, twists: np.ndarray, chunk: int = 2_000_000,
                                 dissipation: bool = True
                                 ) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`friction_wrenches` (k, 6) and, with ``dissipation``,
        :meth:`slip_support` (k,) of the same twists (k, 6), bit for bit.

        When all twists fit in one chunk, both come from one product of the twists with
        the point-velocity map (a third of the 6DLS sampling: a (k, 3m) array); with
        more chunks the slip support makes its own one-block product, as
        :meth:`slip_support` does (BLAS rounds a product of a different block shape
        differently).
        """
        from solver.contact import _jaw_kernel as kernel

        twists = np.atleast_2d(np.asarray(twists, float))
        jac = self.point_velocity_map()                        # (6, 3m)
        out = np.empty((len(twists), 6))
        step = max(1, chunk // max(self.m, 1))
        n = np.ascontiguousarray(self.n, dtype=float)
        muc = self.mu * self.c
        slip = None
        for s in range(0, len(twists), step):
            vel = (twists[s:s + step] @ jac).reshape(-1, self.m, 3)      # v + ω × rᵢ
            if dissipation and step >= len(twists):
                slip = self._slip_support_of(vel, n)
            f = np.empty((len(vel), 3 * self.m))
            kernel.friction_forces(vel, n, muc, f)                      # −μcᵢ t̂ᵢ
            out[s:s + step] = f @ jac.T                                  # Σ [fᵢ, rᵢ × fᵢ]
        if dissipation and slip is None:
            slip = self.slip_support(twists)
        return out, slip

    def point_velocity_map(self) -> np.ndarray:
        """J (6, 3m): twist [v, ω] (row) → point velocities v + ω × rᵢ, element-major.

        Its transpose maps element forces fᵢ to the wrench Σ [fᵢ, rᵢ × fᵢ].
        """
        m = self.m
        jac = np.zeros((6, m, 3))
        jac[:3] = np.eye(3)[:, None, :]
        jac[3:] = np.transpose(skew(self.r), (1, 0, 2))          # (ω × r)ₖ = Σⱼ ωⱼ [r]×ⱼₖ
        return jac.reshape(6, 3 * m)

    def slip_support(self, twists: np.ndarray) -> np.ndarray:
        """μ Σ cᵢ |v_t,i| for twists (k, 6): the dissipation −ξ·w(ξ) of each twist."""
        twists = np.atleast_2d(np.asarray(twists, float))
        vel = (twists @ self.point_velocity_map()).reshape(len(twists), self.m, 3)
        return self._slip_support_of(vel, np.ascontiguousarray(self.n, dtype=float))

    def _slip_support_of(self, vel: np.ndarray, n: np.ndarray) -> np.ndarray:
        """μ Σ cᵢ |v_t,i| from the point velocities vel (k, m, 3) and normals n (m, 3)."""
        from solver.contact import _jaw_kernel as kernel

        speeds = np.empty((len(vel), self.m))
        kernel.slip_speeds(vel, n, self.mu, speeds)
        return speeds @ self.c
