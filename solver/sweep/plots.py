"""PNG plots of a sweep (headless, Agg): envelope bands per cable and a tornado chart.

``envelope_<cable>.png``: per gripper, per surface pair the median over the variants as
a line, p5–p95 as a band and min–max as a lighter band, over waypoints 1…N and N+1*;
waypoints without valid values in some variant are marked ``x`` at the top (no band
drawn there). ``tornado_<cable>.png``: per gripper the effect of each parameter on each
pair's governing force (``sensitivity.csv``), largest first.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from solver.plots import _safe  # noqa: E402
from solver.sweep.envelope import EnvelopeRow  # noqa: E402


def _groups(rows, *attrs) -> dict:
    out: dict = {}
    for r in rows:
        out.setdefault(tuple(getattr(r, a) for a in attrs), []).append(r)
    return out


def draw_bands(ax, rows: list[EnvelopeRow], *, median: bool = False,
               colors: dict[str, str] | None = None) -> dict[str, str]:
    """Envelope bands of one gripper's pairs on ``ax`` at x = 1 … N+1 (the x positions of
    :func:`solver.plots.plot_gripper`, so the desktop results view can draw them around
    a study's curves): min–max light, p5–p95 darker, the max dashed, optionally the
    median. Returns the colour used per pair (``colors`` fixes them, e.g. to match the
    curves)."""
    labels: list[str] = []
    for r in rows:
        if r.waypoint not in labels:
            labels.append(r.waypoint)
    x_of = {lab: k + 1 for k, lab in enumerate(sorted(labels, key=_order))}
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    top = max((s for r in rows for s in r.stats if math.isfinite(s)), default=1.0)
    used = {}
    for k, (pair, prs) in enumerate(_groups(rows, "surface_pair").items()):
        c = (colors or {}).get(pair[0], cycle[k % len(cycle)])
        used[pair[0]] = c
        x = np.array([x_of[r.waypoint] for r in prs], float)
        st = np.array([[v if math.isfinite(v) else np.nan for v in r.stats] for r in prs])
        ax.fill_between(x, st[:, 0], st[:, 4], color=c, alpha=0.12, lw=0)
        ax.fill_between(x, st[:, 1], st[:, 3], color=c, alpha=0.30, lw=0)
        if median:
            ax.plot(x, st[:, 2], color=c, marker="o", ms=3, label=f"{pair[0]} median")
        ax.plot(x, st[:, 4], color=c, ls="--", lw=0.8, label=f"{pair[0]} max")
        bad = [x_of[r.waypoint] for r in prs if not r.complete or any(
            math.isinf(v) for v in r.stats)]
        if bad:
            ax.plot(bad, [top * 1.05] * len(bad), "x", color=c)
    return used


def _order(label: str) -> tuple[int, bool]:
    return (int(label.rstrip("*")), label.endswith("*"))


def draw_envelope(ax, rows: list[EnvelopeRow], title: str) -> None:
    """One gripper's envelope on its own axes: bands, median, labels, legend."""
    draw_bands(ax, rows, median=True)
    labels = sorted({r.waypoint for r in rows}, key=_order)
    ax.set_xticks(range(1, len(labels) + 1))
    ax.set_xticklabels(labels, fontsize=8)
    ax.set_xlabel(f"waypoint ({labels[-1] if labels else ''} = mounted + mating force)")
    ax.set_ylabel("required grasp force per jaw [N]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, ncol=2)


def write_plots(res, folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    env = _groups(res.envelope, "cable")
    n = len(res.outcomes) - len(res.failed)
    for (cable,), rows in env.items():
        by_g = _groups(rows, "gripper")
        fig, axes = plt.subplots(1, len(by_g), figsize=(6.5 * len(by_g), 4.4), squeeze=False)
        for ax, ((g,), grows) in zip(axes[0], by_g.items(), strict=True):
            draw_envelope(ax, grows, f"{cable} — gripper {g}: envelope over {n} variants")
        fig.suptitle("bands: min–max (light), p5–p95 (dark); line: median; dashed: max; "
                     "x: no valid value in some variant, or cannot hold", fontsize=9)
        fig.tight_layout()
        path = folder / f"envelope_{_safe(cable)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    for (cable,), rows in _groups(res.sensitivity, "cable").items():
        path = folder / f"tornado_{_safe(cable)}.png"
        _tornado(rows, cable, path)
        out.append(path)
    return out


def _tornado(rows, cable: str, path: Path) -> None:
    by_g = _groups(rows, "gripper")
    fig, axes = plt.subplots(1, len(by_g), figsize=(6.5 * len(by_g), 1.2 + 0.32 * max(
        len(r) for r in by_g.values())), squeeze=False)
    for ax, ((g,), grows) in zip(axes[0], by_g.items(), strict=True):
        grows = sorted(grows, key=lambda r: abs(r.effect) if math.isfinite(r.effect) else -1)
        y = np.arange(len(grows))
        eff = np.array([r.effect if math.isfinite(r.effect) else 0.0 for r in grows])
        colors = ["#2f5597" if e >= 0 else "#c55a11" for e in eff]
        ax.barh(y, eff, color=colors)
        ax.set_yticks(y)
        ax.set_yticklabels([f"{r.parameter} · {r.surface_pair}" for r in grows], fontsize=7)
        for k, r in enumerate(grows):
            if not math.isfinite(r.effect):
                ax.text(0, k, "  n/a" if math.isnan(r.effect) else "  cannot hold", va="center",
                        fontsize=7)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_xlabel("effect on the governing force [N]")
        ax.set_title(f"{cable} — gripper {g}: sensitivity", fontsize=10)
        ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
