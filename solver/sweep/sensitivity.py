"""Sensitivity of each pair's governing force to each parameter (SPEC 8.2).

- **Grid**: the range (max − min) of the governing force along the parameter's axis
  with every other parameter at its median value (index (k − 1) // 2 of its k values);
  ``low`` / ``high`` are the forces at the axis's first and last value.
- **Samples** (random / latin): Spearman's rank correlation ρ of the parameter with the
  governing force (the measure), and as ``effect_N`` the change of the least-squares
  line of force over parameter across the parameter's central 90 % (p5 … p95).

Only variants whose governing value is valid (status ``ok``, a finite number) count; a
grid axis with a missing point has no effect (``nan``) and says which variant is missing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.sweep.spec import SweepSpec, Variant
from solver.sweep.task import VariantOutcome

SENSITIVITY_HEADER = ["parameter", "cable", "gripper", "surface_pair", "effect_N", "measure"]


@dataclass(frozen=True)
class SensitivityRow:
    parameter: str
    cable: str
    gripper: str
    surface_pair: str
    effect: float  # N
    measure: str
    low: float = math.nan  # N, grid: at the axis's first value (others at median)
    high: float = math.nan  # N, grid: at the axis's last value
    baseline: float = math.nan  # N, grid: every parameter at its median


def _pair_keys(outcomes: dict[int, VariantOutcome]) -> list[tuple[str, str, str]]:
    keys: list[tuple[str, str, str]] = []
    for n in sorted(outcomes):
        for r in outcomes[n].rows:
            k = (r.cable, r.gripper, r.surface_pair)
            if r.surface_pair != "-" and k not in keys:
                keys.append(k)
    return keys


def _forces(outcomes: dict[int, VariantOutcome]) -> dict[tuple, dict[int, float]]:
    """{(cable, gripper, pair): {variant: governing force}} of the valid values."""
    out: dict[tuple, dict[int, float]] = {}
    for n, o in outcomes.items():
        for r in o.rows:
            if r.status == "ok" and r.force is not None and not math.isnan(r.force):
                out.setdefault((r.cable, r.gripper, r.surface_pair), {})[n] = r.force
    return out


def sensitivity(spec: SweepSpec, variants: list[Variant],
                outcomes: dict[int, VariantOutcome]) -> list[SensitivityRow]:
    keys = _pair_keys(outcomes)
    forces = _forces(outcomes)
    if spec.mode == "grid":
        return _grid(spec, keys, forces)
    return _sampled(spec, variants, keys, forces)


def _grid(spec: SweepSpec, keys, forces) -> list[SensitivityRow]:
    counts = [len(p.values) for p in spec.parameters]
    median = [(k - 1) // 2 for k in counts]
    base_no = int(np.ravel_multi_index(median, counts)) + 1
    rows = []
    for j, p in enumerate(spec.parameters):
        numbers = []
        for i in range(counts[j]):
            idx = list(median)
            idx[j] = i
            numbers.append(int(np.ravel_multi_index(idx, counts)) + 1)
        measure = f"range over {counts[j]} values, others at their median"
        for key in keys:
            got = forces.get(key, {})
            missing = [n for n in numbers if n not in got]
            base = got.get(base_no, math.nan)
            if missing:
                rows.append(SensitivityRow(p.key, *key, math.nan,
                                           f"{measure}; no valid value in variant {missing[0]}",
                                           baseline=base))
                continue
            f = [got[n] for n in numbers]
            rows.append(SensitivityRow(p.key, *key, _range(f), measure, f[0], f[-1], base))
    return rows


def _range(f: list[float]) -> float:
    hi, lo = max(f), min(f)
    if math.isinf(hi):
        return 0.0 if math.isinf(lo) else math.inf
    return hi - lo


def _sampled(spec: SweepSpec, variants: list[Variant], keys, forces) -> list[SensitivityRow]:
    from scipy.stats import spearmanr

    rows = []
    for j, p in enumerate(spec.parameters):
        x_of = {v.number: p.numeric(v.values[j]) for v in variants}
        for key in keys:
            got = forces.get(key, {})
            pts = [(x_of[n], f) for n, f in got.items()
                   if math.isfinite(f) and math.isfinite(x_of.get(n, math.nan))]
            if len(pts) < 3:
                rows.append(SensitivityRow(p.key, *key, math.nan,
                                           f"rank correlation needs ≥ 3 valid variants, got "
                                           f"{len(pts)}"))
                continue
            x, y = np.array(pts).T
            if np.ptp(x) == 0 or np.ptp(y) == 0:
                rows.append(SensitivityRow(p.key, *key, 0.0,
                                           f"rank correlation undefined (constant), n = "
                                           f"{len(x)}"))
                continue
            rho = float(spearmanr(x, y).statistic)
            slope = float(np.polyfit(x, y, 1)[0])
            span = float(np.percentile(x, 95) - np.percentile(x, 5))
            rows.append(SensitivityRow(p.key, *key, slope * span,
                                       f"rank correlation {rho:+.3f}, n = {len(x)}"))
    return rows
