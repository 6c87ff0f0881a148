"""A sweep's results on disk: resumable and crash-safe (SPEC 8.2).

Layout of the output folder::

    sweep.json                 what sweep this folder holds (name, parameters, count)
    sweep.csv                  one row per variant × cable × gripper × surface pair
    variants/NNNN/             one folder per finished variant:
        outcome.json           its values, input fingerprint, governing rows, curves
        grasp_forces.csv       SPEC section 5 format (not for a failed variant)
        scenario.toml          the variant's scenario (runs with ``python -m solver run``)

A variant's folder is written completely under a temporary name and then renamed
(atomic on one file system): a folder named ``NNNN`` is always complete, so a sweep
killed at any moment — even with SIGKILL — is resumed by running it again, and a
half-written variant is never counted as done. Temporary folders are removed on resume.
``sweep.csv`` grows as variants finish and is rewritten in variant order from the
variant folders at start and end, so it never holds a variant twice.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path

from solver.errors import InputError
from solver.formats import csv_number
from solver.scenario import atomic_write
from solver.sweep.spec import SweepSpec, Variant
from solver.sweep.task import GoverningRow, PairCurve, VariantOutcome

RESULTS_SCHEMA = "cablegrasp.sweep-results/1"
VARIANTS = "variants"
_TMP_PREFIX = ".tmp-"


def sweep_header(spec: SweepSpec) -> list[str]:
    """The exact sweep.csv header of SPEC 8.2."""
    return ["variant", *(p.column for p in spec.parameters), "cable", "gripper",
            "surface_pair", "governing_force_N", "governing_waypoint", "status"]


def _num(x: float | None) -> str:
    return csv_number(x)


def value_text(x) -> str:
    """A parameter value as sweep.csv shows it (numbers 9 significant digits)."""
    if isinstance(x, float | int) and not isinstance(x, bool):
        return _num(float(x)) if isinstance(x, float) else str(x)
    if isinstance(x, str):
        return x
    return json.dumps(x, separators=(",", ":"))


def sweep_rows(spec: SweepSpec, values: tuple, outcome: VariantOutcome) -> list[list[str]]:
    vals = [value_text(x) for x in values]
    return [[str(outcome.number), *vals, r.cable, r.gripper, r.surface_pair, _num(r.force),
             r.waypoint, r.status] for r in outcome.rows]


def check_out_folder(out: Path) -> None:
    """Refuse an --out that cannot hold this sweep, before any solving: not a folder,
    not writable, or holding files other than a sweep's results."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", file=out, field="--out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror}", file=out,
                         field="--out") from None
    if not os.access(out, os.W_OK):
        raise InputError("the folder is not writable", file=out, field="--out")
    if any(out.iterdir()) and not (out / "sweep.json").is_file():
        raise InputError("holds files that are not a sweep's results; give a new or empty "
                         "folder, or the folder of the sweep to resume", file=out,
                         field="--out")


class SweepStore:
    """The output folder of one sweep."""

    def __init__(self, out: Path, spec: SweepSpec, n_variants: int):
        self.out = Path(out)
        self.spec = spec
        self.width = max(4, len(str(n_variants)))
        self.n = n_variants
        self.variants = self.out / VARIANTS
        self._csv = None

    # --- opening / resuming ----------------------------------------------------------
    def open(self) -> None:
        """Create the folder or check it holds this sweep; remove half-written leftovers."""
        self.out.mkdir(parents=True, exist_ok=True)
        manifest = self.out / "sweep.json"
        mine = {"schema": RESULTS_SCHEMA, "name": self.spec.name,
                "sweep_file": self.spec.path.name, "variants": self.n,
                "columns": sweep_header(self.spec)}
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
            if not isinstance(old, dict) or old.get("schema") != RESULTS_SCHEMA or (
                    old.get("columns"), old.get("variants")) != (mine["columns"], self.n):
                raise InputError("holds the results of another sweep (other parameters or "
                                 "number of variants); choose another --out or delete it",
                                 file=self.out, field="--out")
        else:
            atomic_write(manifest, json.dumps(mine, indent=1).encode())
        self.variants.mkdir(exist_ok=True)  # after sweep.json: a resumable folder has both
        for d in self.variants.iterdir():
            if d.name.startswith(_TMP_PREFIX):
                shutil.rmtree(d, ignore_errors=True)

    def folder(self, number: int) -> Path:
        return self.variants / f"{number:0{self.width}d}"

    def completed(self) -> dict[int, dict]:
        """{variant number: its outcome.json} of every complete variant folder."""
        done = {}
        for d in self.variants.iterdir():
            if not re.fullmatch(r"\d+", d.name):
                continue
            try:
                data = json.loads((d / "outcome.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue  # not written by this program: not counted as done
            done[int(data["variant"])] = data
        return done

    def check_fingerprints(self, done: dict[int, dict], variants: list[Variant]) -> None:
        """Refuse to mix results of other inputs into this sweep."""
        for v in variants:
            d = done.get(v.number)
            if d is not None and d.get("fingerprint") != self.spec.fingerprint(v):
                raise InputError(f"variant {v.number} in this folder was solved with other "
                                 "inputs (the sweep or its scenario changed); choose another "
                                 "--out or delete the folder", file=self.out, field="--out")

    # --- writing ---------------------------------------------------------------------
    def write_variant(self, variant: Variant, outcome: VariantOutcome,
                      scenario_toml: str | None) -> Path:
        """Write the variant's folder atomically (temporary folder, then rename)."""
        final = self.folder(variant.number)
        tmp = Path(tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}{final.name}-", dir=self.variants))
        try:
            if outcome.ok:
                _write(tmp / "grasp_forces.csv", outcome.grasp_forces_csv)
            if scenario_toml is not None:
                _write(tmp / "scenario.toml", scenario_toml)
            _write(tmp / "outcome.json", json.dumps(
                outcome_json(self.spec, variant, outcome), indent=1), sync=True)
            os.rename(tmp, final)  # fails if the folder exists: a variant is never twice
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return final

    def rewrite_csv(self, done: dict[int, dict]) -> None:
        """sweep.csv from the variant folders, in variant order (atomic)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(sweep_header(self.spec))
        for n in sorted(done):
            w.writerows(done[n]["sweep_rows"])
        self.close()
        atomic_write(self.out / "sweep.csv", buf.getvalue().encode("utf-8"))

    def append_csv(self, rows: list[list[str]]) -> None:
        """Stream a finished variant's rows into sweep.csv."""
        if self._csv is None:
            self._csv = open(self.out / "sweep.csv", "a", newline="", encoding="utf-8")  # noqa: SIM115
        csv.writer(self._csv, lineterminator="\n").writerows(rows)
        self._csv.flush()

    def close(self) -> None:
        if self._csv is not None:
            self._csv.close()
            self._csv = None


def _write(path: Path, text: str, *, sync: bool = False) -> None:
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        if sync:
            fh.flush()
            os.fsync(fh.fileno())


def _jnum(x: float | None):
    if x is None:
        return None
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf" if x < 0 else "nan")


def _unjnum(x) -> float | None:
    return None if x is None else float(x)


def outcome_json(spec: SweepSpec, variant: Variant, outcome: VariantOutcome) -> dict:
    return {
        "variant": variant.number,
        "fingerprint": spec.fingerprint(variant),
        "values": [v if isinstance(v, int | float | str) else json.dumps(v)
                   for v in variant.values],
        "error": outcome.error,
        "seconds": outcome.seconds,
        "sweep_rows": sweep_rows(spec, variant.values, outcome),
        "rows": [[r.cable, r.gripper, r.surface_pair, _jnum(r.force), r.waypoint, r.status]
                 for r in outcome.rows],
        "curves": [{"cable": c.cable, "gripper": c.gripper, "surface_pair": c.surface_pair,
                    "labels": list(c.labels), "forces": [_jnum(f) for f in c.forces],
                    "valid": list(c.valid)} for c in outcome.curves],
        "candidates": outcome.candidates,  # inf / nan as JSON's Infinity / NaN
    }


def outcome_from_json(data: dict) -> VariantOutcome:
    rows = [GoverningRow(c, g, p, _unjnum(f), wp, st) for c, g, p, f, wp, st in data["rows"]]
    curves = [PairCurve(c["cable"], c["gripper"], c["surface_pair"], tuple(c["labels"]),
                        tuple(float(f) for f in c["forces"]), tuple(c["valid"]))
              for c in data["curves"]]
    return VariantOutcome(int(data["variant"]), data["error"], rows, curves, "",
                          float(data.get("seconds", 0.0)), list(data.get("candidates", [])))
