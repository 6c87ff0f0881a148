"""The layer rules of .importlinter hold (and the checker does catch a violation)."""

from __future__ import annotations

import configparser
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / ".importlinter"
LINT = shutil.which("lint-imports")

pytestmark = pytest.mark.skipif(LINT is None, reason="import-linter not installed (test extra)")


def lint(cwd: Path, config: Path, pythonpath: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    return subprocess.run([LINT, str(config), "--no-cache"], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_every_contract_is_kept():
    r = lint(ROOT, CONFIG, ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    parser = configparser.ConfigParser()
    parser.read(CONFIG)
    contracts = [s for s in parser.sections() if s.startswith("importlinter:contract:")]
    assert len(contracts) == 4
    assert f"Contracts: {len(contracts)} kept, 0 broken." in r.stdout


def test_a_forbidden_import_is_reported(tmp_path):
    """rod importing contact breaks the independence contract."""
    for pkg in ("solver", "solver/rod", "solver/contact", "desktop"):
        (tmp_path / pkg).mkdir(parents=True, exist_ok=True)
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "solver" / "rod" / "statics.py").write_text("import solver.contact\n")
    parser = configparser.ConfigParser()
    parser.read(CONFIG)
    keep = configparser.ConfigParser()
    for section in ("importlinter", "importlinter:contract:rod-contact"):
        keep[section] = dict(parser[section])
        keep[section].pop("ignore_imports", None)  # those modules are not in the toy tree
    cfg = tmp_path / "contracts.ini"
    with open(cfg, "w") as fh:
        keep.write(fh)
    r = lint(tmp_path, cfg, tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "BROKEN" in r.stdout and "solver.rod.statics -> solver.contact" in r.stdout


def test_import_solver_stays_light():
    """``import solver`` (and ``python -m solver check``'s first step) loads no numerics."""
    code = ("import sys, solver; heavy = {'numpy', 'scipy', 'trimesh', 'clarabel', 'numba'}"
            " & set(sys.modules); print(sorted(heavy))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr
