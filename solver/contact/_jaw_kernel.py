"""Compiled element loops of the 6DLS sampling (numba): the friction forces and the slip
dissipation of one jaw for many twists, from the point velocities of its elements.

:meth:`solver.contact.jaw.JawSurface.friction_wrenches` and
:meth:`~solver.contact.jaw.JawSurface.slip_support` spent most of a contact model's
build in numpy passes over (twists × elements × 3) arrays, about ten temporaries of that
size each. Here each element is visited once. The matrix products before and after stay
in numpy (BLAS), and every floating-point operation in between is the one numpy did, in
the same order (a sum over the 3 components is ``(a0 + a1) + a2``; no fastmath, no fused
multiply-add), so the results are bit-identical to the numpy formulas kept in the
docstrings below (checked in tests/test_contact_kernel.py).

Shapes: ``vel`` (k, m, 3) point velocities vᵢ = v + ω × rᵢ (m/s per unit twist) of the
m elements for k twists; ``n`` (m, 3) unit outward normals; ``muc`` (m,) μcᵢ, the friction
capacity of each element at 1 N jaw force (N).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.jit import cache_enabled

#: slip speeds below TINY_SLIP · (1 + the largest slip speed) count as sticking (no force)
TINY_SLIP = 1e-14

_JIT = {"cache": cache_enabled(__file__), "error_model": "numpy", "nogil": True}


@njit(**_JIT)
def friction_forces(vel, n, muc, out):
    """Friction force of every element for every twist into ``out`` (k, 3m), N.

    numpy: ``vt = vel − (vel·n) n``; ``s = |vt|``; ``tiny = TINY_SLIP (1 + max s)``;
    ``f = −vt · where(s > tiny, μc / max(s, tiny), 0)`` (element-major rows).
    """
    k, m = vel.shape[0], vel.shape[1]
    top = -np.inf
    for t in range(k):
        for i in range(m):
            d = vel[t, i, 0] * n[i, 0] + vel[t, i, 1] * n[i, 1] + vel[t, i, 2] * n[i, 2]
            a = vel[t, i, 0] - d * n[i, 0]
            b = vel[t, i, 1] - d * n[i, 1]
            c = vel[t, i, 2] - d * n[i, 2]
            out[t, 3 * i] = a
            out[t, 3 * i + 1] = b
            out[t, 3 * i + 2] = c
            s = math.sqrt(a * a + b * b + c * c)
            if s > top:
                top = s
    tiny = TINY_SLIP * (1.0 + top)
    for t in range(k):
        for i in range(m):
            a, b, c = out[t, 3 * i], out[t, 3 * i + 1], out[t, 3 * i + 2]
            s = math.sqrt(a * a + b * b + c * c)
            scale = muc[i] / max(s, tiny) if s > tiny else 0.0
            out[t, 3 * i] = -(a * scale)
            out[t, 3 * i + 1] = -(b * scale)
            out[t, 3 * i + 2] = -(c * scale)


@njit(**_JIT)
def slip_speeds(vel, n, mu, out):
    """μ times the tangential slip speed of every element for every twist into ``out``
    (k, m), m/s.

    numpy: ``vn = vel·n``; ``out = μ sqrt(clip(vel·vel − vn², 0))``.
    """
    k, m = vel.shape[0], vel.shape[1]
    for t in range(k):
        for i in range(m):
            x, y, z = vel[t, i, 0], vel[t, i, 1], vel[t, i, 2]
            vn = x * n[i, 0] + y * n[i, 1] + z * n[i, 2]
            q = (x * x + y * y + z * z) - vn * vn
            out[t, i] = mu * math.sqrt(max(q, 0.0))
