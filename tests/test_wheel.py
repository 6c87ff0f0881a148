"""The installed product: build the wheel, install it elsewhere, check and run the reference
study from outside the checkout with only the installed copy importable."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SKIP = shutil.ignore_patterns(".git", "build", "dist", "*.egg-info", "__pycache__", ".venv",
                              ".pytest_cache", ".hypothesis", ".ruff_cache", "results",
                              "tests", "docs", "installer")


def run(args: list[str], cwd: Path, env: dict | None = None, timeout: float = 300
        ) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """site folder holding the installed wheel (dependencies from this environment)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=SKIP)  # build from a copy: the checkout stays clean
    r = run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q",
             "-w", str(tmp / "dist")], cwd=tmp)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = (tmp / "dist").glob("cablegrasp-*.whl")
    site = tmp / "site"
    r = run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
             str(site), str(wheel)], cwd=tmp)
    assert r.returncode == 0, r.stdout + r.stderr
    return site


def solver_env(site: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CABLEGRASP")}
    env["PYTHONPATH"] = str(site)
    env["HOME"] = str(site.parent / "home")  # no user cable library either
    return env


def seed_kernel_cache(site: Path) -> int:
    """Copy numba's cache of the checkout's compiled kernels (beside each kernel module,
    where this test run's other tests compiled them) into the installed copy, and give each
    installed module that is byte for byte the checkout's its modification time, which
    numba's cache index compares: the installed run loads those kernels instead of
    compiling them once more (~100 s of CPU, a fifth of the suite). A kernel not compiled
    yet is compiled by the installed copy as before. Compiling in a fresh install is what
    the bundle test (tests/test_installer.py) and the slow test below do. Returns the
    number of files copied."""
    copied = 0
    for cache in (ROOT / "solver").rglob("__pycache__"):
        files = [f for f in cache.iterdir() if f.suffix in (".nbi", ".nbc")]
        rel = cache.parent.relative_to(ROOT)
        for stem in {f.name.split(".", 1)[0] for f in files}:
            src, dest = ROOT / rel / f"{stem}.py", site / rel / f"{stem}.py"
            if dest.is_file() and src.read_bytes() == dest.read_bytes():
                st = src.stat()
                os.utime(dest, ns=(st.st_atime_ns, st.st_mtime_ns))
        if files:
            (site / rel / "__pycache__").mkdir(exist_ok=True)
        for f in files:
            shutil.copy2(f, site / rel / "__pycache__" / f.name)
            copied += 1
    return copied


def test_wheel_ships_the_data(installed):
    pkg = installed / "solver"
    assert (pkg / "resources" / "cables" / "HV-50-Cu.toml").is_file()
    assert (pkg / "resources" / "plugs" / "hv50" / "plug.stl").is_file()
    assert (pkg / "samples" / "battery_modules" / "battery_modules_cu.toml").is_file()
    assert not (pkg / "resources" / "__pycache__").exists()


def outside_copy(installed: Path, tmp_path: Path) -> Path:
    """The installed reference sample copied to a folder outside the checkout, its plug
    meshes pointing at those shipped inside the installed package."""
    pkg = installed / "solver"
    sample = pkg / "samples" / "battery_modules"
    work = tmp_path / "elsewhere"
    shutil.copytree(sample / "scene", work / "scene")
    text = (sample / "battery_modules_cu.toml").read_text(encoding="utf-8")
    assert "../../resources/plugs/hv50" in text
    text = text.replace("../../resources/plugs/hv50",
                        (pkg / "resources" / "plugs" / "hv50").as_posix())
    (work / "study.toml").write_text(text, encoding="utf-8")
    return work


def check_run_output(work: Path) -> None:
    with open(work / "out" / "grasp_forces.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 * 2 * 4 * 17  # cables × grippers × pairs × (15 + 16* + mating-only)
    assert all(r["status"] for r in rows) and rows[0]["status"] == "ok"
    assert (work / "out" / "report.xlsx").is_file()


def test_check_and_run_the_reference_study_outside_the_checkout(installed, tmp_path):
    """``run`` with the 6DLS LP route: a fresh install's first exact solve compiles the
    numba kernel (tens of CPU seconds), which the slow test below covers; the kernels the
    checkout compiled already are loaded from a copy of its cache (:func:`seed_kernel_cache`)."""
    work = outside_copy(installed, tmp_path)
    pkg = installed / "solver"
    env = solver_env(installed)

    where = run([sys.executable, "-c", "import solver.library as m; print(m.__file__); "
                 "print(m.RESOURCES)"], cwd=work, env=env)
    assert where.returncode == 0, where.stderr
    module, resources = where.stdout.split()
    assert Path(module).is_relative_to(installed) and Path(resources) == pkg / "resources"

    r = run([sys.executable, "-m", "solver", "check", "study.toml"], cwd=work, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "HV-50-Cu" in r.stdout
    # the installed sample itself also resolves its relative paths in place
    al = pkg / "samples" / "battery_modules" / "battery_modules_al.toml"
    r = run([sys.executable, "-m", "solver", "check", str(al)], cwd=work, env=env)
    assert r.returncode == 0, r.stdout + r.stderr

    # with the checkout's compiled kernels where its tests compiled them already; a kernel
    # compiled here takes minutes on a busy machine (the timeout only catches a hang)
    seed_kernel_cache(installed)
    r = run([sys.executable, "-m", "solver", "run", "study.toml", "--out", "out", "--quiet",
             "--method", "lp"], cwd=work, env=env, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    check_run_output(work)


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("CABLEGRASP_SLOW") != "1",
                    reason="compiles the exact kernel in a fresh install (minutes on a busy "
                           "machine): set CABLEGRASP_SLOW=1")
def test_run_with_the_default_exact_method_from_the_installed_wheel(installed, tmp_path):
    work = outside_copy(installed, tmp_path)
    r = run([sys.executable, "-m", "solver", "run", "study.toml", "--out", "out", "--quiet"],
            cwd=work, env=solver_env(installed), timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    check_run_output(work)
