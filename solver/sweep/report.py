"""The sweep's Excel report (openpyxl): summary with the worst case over all variants and
the variant that produced it, the envelope with native line charts, the sensitivities,
the variants' governing forces and the failures.

Text that comes from user input is always written as text, never as a formula.
"""

from __future__ import annotations

import math
from pathlib import Path

from openpyxl import Workbook
from openpyxl.cell.cell import ILLEGAL_CHARACTERS_RE
from openpyxl.chart import BarChart, LineChart, Reference
from openpyxl.chart.series import SeriesLabel
from openpyxl.styles import Font, PatternFill
from openpyxl.utils import get_column_letter

from solver.sweep.envelope import ENVELOPE_HEADER
from solver.sweep.sensitivity import SENSITIVITY_HEADER
from solver.sweep.store import sweep_header, value_text

HEAD = Font(bold=True, color="FFFFFF")
HEAD_FILL = PatternFill("solid", fgColor="2F5597")
TITLE = Font(bold=True, size=14)
WORST_FILL = PatternFill("solid", fgColor="FCE4D6")
CHART_ROWS = 16  # rows a chart takes on the envelope sheet


def _cell(ws, row: int, col: int, value):
    """A cell; strings are text (never formulas), non-finite numbers are words."""
    cell = ws.cell(row=row, column=col)
    if isinstance(value, str):
        cell.value = ILLEGAL_CHARACTERS_RE.sub("", value)
        cell.data_type = "s"
        if value[:1] in ("=", "+", "-", "@"):
            cell.quotePrefix = True
    elif isinstance(value, float) and not math.isfinite(value):
        cell.value = "cannot hold" if math.isinf(value) else "n/a"
    else:
        cell.value = value
    return cell


def _row(ws, row: int, values, *, head: bool = False) -> None:
    for j, v in enumerate(values, start=1):
        c = _cell(ws, row, j, v)
        if head:
            c.font, c.fill = HEAD, HEAD_FILL
        elif isinstance(v, float):
            c.number_format = "0.00"


def _widths(ws, widths: list[float]) -> None:
    for j, w in enumerate(widths, start=1):
        ws.column_dimensions[get_column_letter(j)].width = w


def write_report(res, path: Path) -> Path:
    wb = Workbook()
    _summary(wb.active, res)
    _envelope(wb.create_sheet("Envelope"), res)
    _sensitivity(wb.create_sheet("Sensitivity"), res)
    _variants(wb.create_sheet("Variants"), res)
    if res.failed:
        _failures(wb.create_sheet("Failed"), res)
    wb.save(path)
    return path


def _values_text(res, number: int) -> str:
    v = res.variant(number)
    return ", ".join(f"{p.key} = {value_text(x)} {p.unit}".strip()
                     for p, x in zip(res.spec.parameters, v.values, strict=True))


def _summary(ws, res) -> None:
    ws.title = "Summary"
    spec = res.spec
    _cell(ws, 1, 1, f"Sweep: {spec.name}").font = TITLE
    info = [("base scenario", spec.scenario_path.name), ("sweep file", spec.path.name),
            ("sampling", spec.mode if spec.mode == "grid" else
             f"{spec.mode}, n = {spec.n}, seed = {spec.seed}"),
            ("variants", len(res.variants)),
            ("failed variants", len(res.failed))]
    for p in spec.parameters:
        vals = p.values if p.values is not None else (
            f"{p.distribution}: " + (f"mean {p.mean:g}, std {p.std:g}" if p.distribution ==
                                     "normal" else f"{p.low:g} … {p.high:g}"))
        shown = ", ".join(value_text(x) for x in vals) if isinstance(vals, tuple) else vals
        info.append((f"parameter {p.column}", shown))
    for k, (a, b) in enumerate(info, start=3):
        _cell(ws, k, 1, a).font = Font(bold=True)
        _cell(ws, k, 2, b)
    row = len(info) + 4
    _cell(ws, row, 1, "Worst case over all variants (governing force = largest over the "
                      "waypoints 1…N and N+1*)").font = Font(bold=True, size=12)
    row += 1
    _row(ws, row, ["cable", "gripper", "surface pair", "worst governing force [N]",
                   "variant", "values of that variant", "variants without a valid value"],
         head=True)
    worst = res.worst()
    lowest = _lowest_worst(worst)
    for w in worst:
        row += 1
        _row(ws, row, [w.cable, w.gripper, w.surface_pair,
                       w.force if not w.invalid else math.nan,
                       w.variant if w.variant is not None else "-",
                       _values_text(res, w.variant) if w.variant else "-",
                       ", ".join(map(str, w.invalid)) or "none"])
        if lowest.get((w.cable, w.gripper)) == w.surface_pair:
            for j in range(1, 8):
                ws.cell(row=row, column=j).fill = WORST_FILL
    if res.selection is not None:
        row += 2
        _cell(ws, row, 1, "Gripper selection (SPEC 7) at the worst case over all variants"
              ).font = Font(bold=True, size=12)
        for line in res.selection.lines:
            row += 1
            _cell(ws, row, 1, line)
    row += 2
    _cell(ws, row, 1, "Highlighted: per cable and gripper the surface pair with the lowest "
                      "worst case (the pair to grip for this uncertainty). A pair with any "
                      "variant without a valid value has no worst case (n/a).")
    _widths(ws, [26, 9, 12, 22, 9, 60, 26])


def _lowest_worst(worst) -> dict[tuple[str, str], str]:
    out: dict[tuple[str, str], tuple[float, str]] = {}
    for w in worst:
        if w.invalid or not math.isfinite(w.force):
            continue
        k = (w.cable, w.gripper)
        if k not in out or w.force < out[k][0]:
            out[k] = (w.force, w.surface_pair)
    return {k: v[1] for k, v in out.items()}


def _envelope(ws, res) -> None:
    _row(ws, 1, ENVELOPE_HEADER, head=True)
    groups: dict[tuple, list] = {}
    for r in res.envelope:
        groups.setdefault((r.cable, r.gripper, r.surface_pair), []).append(r)
    row = 2
    chart_row = 1
    for (cable, gripper, pair), rows in groups.items():
        first = row
        for r in rows:
            _row(ws, row, [r.cable, r.gripper, r.surface_pair, r.waypoint, *r.stats])
            row += 1
        chart = LineChart()
        chart.title = f"{cable} / {gripper} / {pair}: envelope over variants"
        chart.y_axis.title = "required force per jaw [N]"
        chart.x_axis.title = "waypoint"
        chart.height, chart.width = 7.5, 16
        data = Reference(ws, min_col=5, max_col=9, min_row=first, max_row=row - 1)
        chart.add_data(data, titles_from_data=False)
        for s, name in zip(chart.series, ("min", "p5", "median", "p95", "max"), strict=True):
            s.tx = SeriesLabel(v=name)
        chart.set_categories(Reference(ws, min_col=4, min_row=first, max_row=row - 1))
        ws.add_chart(chart, f"K{chart_row}")
        chart_row += CHART_ROWS
    _widths(ws, [16, 8, 12, 9, 10, 10, 10, 10, 10])


def _sensitivity(ws, res) -> None:
    _row(ws, 1, SENSITIVITY_HEADER, head=True)
    for k, r in enumerate(res.sensitivity, start=2):
        _row(ws, k, [r.parameter, r.cable, r.gripper, r.surface_pair, r.effect, r.measure])
    n = len(res.sensitivity)
    if n:
        chart = BarChart()
        chart.type = "bar"
        chart.title = "effect on the governing force [N]"
        chart.height, chart.width = max(7.5, 0.45 * n), 16
        chart.add_data(Reference(ws, min_col=5, min_row=1, max_row=n + 1),
                       titles_from_data=True)
        cats = Reference(ws, min_col=8, min_row=2, max_row=n + 1)
        for k, r in enumerate(res.sensitivity, start=2):
            _cell(ws, k, 8, f"{r.parameter} · {r.cable} {r.gripper} {r.surface_pair}")
        chart.set_categories(cats)
        ws.add_chart(chart, "J2")
    _widths(ws, [30, 14, 8, 12, 12, 46, 4, 40])


def _variants(ws, res) -> None:
    _row(ws, 1, sweep_header(res.spec), head=True)
    row = 2
    for n in sorted(res.outcomes):
        o = res.outcomes[n]
        vals = [x if isinstance(x, int | float | str) else value_text(x)
                for x in res.variant(n).values]
        for r in o.rows:
            _row(ws, row, [n, *vals, r.cable, r.gripper, r.surface_pair,
                           r.force if r.force is not None else "", r.waypoint, r.status])
            row += 1


def _failures(ws, res) -> None:
    _row(ws, 1, ["variant", "values", "reason"], head=True)
    for k, o in enumerate(res.failed, start=2):
        _row(ws, k, [o.number, _values_text(res, o.number), o.error or ""])
    _widths(ws, [9, 60, 80])
