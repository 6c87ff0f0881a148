"""Checks of one catalogue model on one surface pair (SPEC 7.4).

Gripper frame G of a pair: origin at the grasp centre c (midpoint of the jaws' pressure
centres c_A, c_B), x_G the grasp axis, z_G the approach direction (fingers point from the
gripper body towards the plug), y_G = z_G × x_G. Jaw guide point Q_j = c_j − L·z_G with L
the finger length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.grippers import GripperModel

#: The checks in the order they are reported (the first failed one is "limiting").
CHECKS = ("grip", "finger", "Fz", "Mx", "My", "Mz", "pressure")
GUIDE_LOADS = ("Fz", "Mx", "My", "Mz")
UNITS = {"grip": "N", "finger": "mm", "Fz": "N", "Mx": "N*m", "My": "N*m", "Mz": "N*m",
         "pressure": "MPa"}


@dataclass(frozen=True)
class GripperFrame:
    """Frame G in the EC frame: rotation (columns x_G, y_G, z_G), grasp centre (m) and the
    jaw guide points Q_A, Q_B (m)."""

    rotation: np.ndarray
    centre: np.ndarray
    pressure_centres: np.ndarray     # (2, 3) c_A, c_B
    guide_points: np.ndarray         # (2, 3) Q_A, Q_B
    finger_length: float


def default_approach(grasp_axis: np.ndarray) -> np.ndarray:
    """z_EC × x_G normalised; x_EC × x_G where that vanishes (SPEC 7.2)."""
    x = np.asarray(grasp_axis, float)
    for e in (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        a = np.cross(e, x)
        n = np.linalg.norm(a)
        if n > 1e-9:
            return a / n
    raise ValueError("grasp axis is zero")


def gripper_frame(model, finger_length: float, approach=None) -> GripperFrame:
    """Frame G and guide points of a surface pair model (jaws A, B; EC frame)."""
    x = np.asarray(model.grasp_axis, float)
    z = default_approach(x) if approach is None else np.asarray(approach, float)
    z = z - (z @ x) * x                       # within ±1°: make it exactly orthogonal
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    centres = np.stack([j.centroid for j in model.jaws])
    return GripperFrame(np.column_stack([x, y, z]), centres.mean(axis=0), centres,
                        centres - finger_length * z, finger_length)


def guide_loads(frame: GripperFrame, jaw_wrenches: np.ndarray) -> np.ndarray:
    """[Fz, Mx, My, Mz] (2, 4) on each jaw guide, G frame (N, N·m).

    jaw_wrenches (2, 6): each jaw's contact wrench ON THE PLUG (EC frame, torque about the
    EC origin). Negated it is the load on the jaw; its force along x_G (the grip force) is
    removed where it acts, at the jaw's pressure centre c_j, so that the result does not
    depend on where the EC origin lies; the rest is moved to Q_j and expressed in G.
    """
    R = frame.rotation
    x = R[:, 0]
    out = np.zeros((2, 4))
    for j in range(2):
        load = -np.asarray(jaw_wrenches[j], float)
        c, q = frame.pressure_centres[j], frame.guide_points[j]
        force = load[:3]
        torque_c = load[3:] - np.cross(c, force)          # about the pressure centre
        force = force - (force @ x) * x
        torque_q = torque_c + np.cross(c - q, force)
        f_g, t_g = R.T @ force, R.T @ torque_q
        out[j] = [f_g[2], t_g[0], t_g[1], t_g[2]]
    return out


def pressure_per_newton(model) -> float:
    """Largest contact pressure (Pa) per newton of grip force over both jaws: the mean
    pressure with "uniform" (1 / area projected ⟂ x_G), the profile's peak with "hertz"."""
    return float(max(np.max(j.c / j.area) for j in model.jaws))


@dataclass(frozen=True)
class CheckResult:
    """Outcome of one model on one pair: used and allowed value per check (SI), pass/fail."""

    used: dict[str, float]
    allowed: dict[str, float]

    def failed(self) -> list[str]:
        return [k for k in CHECKS if not self.used[k] <= self.allowed[k]]

    @property
    def passes(self) -> bool:
        return not self.failed()

    def margin(self, check: str) -> float:
        """(allowed − used) / allowed, in % (negative: exceeded)."""
        a = self.allowed[check]
        if math.isinf(a):
            return math.inf
        return 100.0 * (a - self.used[check]) / a

    def limiting(self) -> str:
        """The first failed check as text (``Mx 0.75 N*m > 0.5 N*m``), or the smallest
        margin when every check holds (``smallest margin: Mx 62 %``)."""
        bad = self.failed()
        if bad:
            return describe(bad[0], self.used[bad[0]], self.allowed[bad[0]])
        k = min(CHECKS, key=self.margin)
        return f"smallest margin: {k} {self.margin(k):.0f} %"


def describe(check: str, used: float, allowed: float) -> str:
    """``Mx 0.75 N*m > 0.5 N*m`` (and the same for the other checks)."""
    if check == "grip" and math.isinf(used):
        return "grip: cannot hold (no grasp force suffices)"
    if check == "grip" and math.isnan(used):
        return "grip: required force not available"
    unit = UNITS[check]
    scale = {"mm": 1e3, "MPa": 1e-6}.get(unit, 1.0)
    head = {"grip": "grip (S·F*)", "finger": "finger length"}.get(check, check)
    return f"{head} {used * scale:.4g} {unit} > {allowed * scale:.4g} {unit}"


def check_model(gm: GripperModel, design_force: float, finger_length: float,
                guide_max: dict[str, float], pressure_pa_per_n: float,
                permissible_pressure: float | None) -> CheckResult:
    """All SPEC 7.4 checks of catalogue model ``gm``; design force S·F* (N)."""
    grip = gm.grip_force_at(finger_length)
    used = {"grip": design_force, "finger": finger_length}
    allowed = {"grip": grip, "finger": gm.max_finger_length}
    for k in GUIDE_LOADS:
        used[k] = guide_max[k]
        allowed[k] = getattr(gm, f"{k}_max")
    used["pressure"] = grip * pressure_pa_per_n
    allowed["pressure"] = math.inf if permissible_pressure is None else permissible_pressure
    return CheckResult(used, allowed)
