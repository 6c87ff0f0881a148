"""Numbers as the results view shows them: engineering notation with SI prefixes, round-off
noise as 0, and the words for values that are not numbers."""

from __future__ import annotations

import math

PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G"}
NOISE = 1e-9  # |v| below NOISE × the column's scale is round-off: shown as 0
NOT_AVAILABLE = "n/a"
CANNOT_HOLD = "cannot hold"


def eng(value: float | None, unit: str = "", digits: int = 4, scale: float | None = None
        ) -> str:
    """``value`` in engineering notation with an SI prefix on ``unit``: 1234.5 N →
    "1.235 kN". ``scale``: the magnitude of the column the value belongs to; values below
    :data:`NOISE` of it print as 0. nan → "n/a", inf → "cannot hold"."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return NOT_AVAILABLE
    v = float(value)
    if math.isinf(v):
        return CANNOT_HOLD
    if v == 0.0 or (scale is not None and abs(v) < NOISE * abs(scale)):
        return f"0 {unit}".strip()
    if not unit:
        return f"{v:.{digits}g}"
    exp = 3 * math.floor(math.log10(abs(v)) / 3)
    exp = min(max(exp, min(PREFIXES)), max(PREFIXES))
    mant = v / 10.0 ** exp
    if round(abs(mant), digits - 1 - int(math.floor(math.log10(abs(mant))))) >= 1000 and \
            exp + 3 in PREFIXES:
        exp += 3
        mant = v / 10.0 ** exp
    return f"{mant:.{digits}g} {PREFIXES[exp]}{unit}"


def column_scale(values) -> float:
    """The largest finite magnitude of a column (0 when none)."""
    finite = [abs(float(v)) for v in values if v is not None and math.isfinite(float(v))]
    return max(finite, default=0.0)
