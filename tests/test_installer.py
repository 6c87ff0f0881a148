"""Smoke test of the one-folder desktop bundle (issue 7): build it, then run it without Python.

Slow (the PyInstaller build alone takes a few minutes), so skipped unless asked for::

    CABLEGRASP_BUILD_BUNDLE=1 python -m pytest -m slow tests/test_installer.py -v

``CABLEGRASP_BUNDLE=installer/dist/cablegrasp`` instead tests an already built bundle
(no rebuild). The bundle's programs run from a temporary working directory, with HOME in
that directory, PYTHONPATH/PYTHONHOME unset and every Python / virtualenv directory
removed from PATH, so that only what is inside the bundle can be used.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
INSTALLER = ROOT / "installer"
SAMPLE_REL = Path("_internal/samples/battery_modules/battery_modules_cu.toml")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (os.environ.get("CABLEGRASP_BUILD_BUNDLE") == "1"
                            or os.environ.get("CABLEGRASP_BUNDLE")),
                       reason="builds the PyInstaller bundle: set CABLEGRASP_BUILD_BUNDLE=1 "
                              "(or CABLEGRASP_BUNDLE=DIR to test a built one)"),
    pytest.mark.skipif(not sys.platform.startswith("linux"),
                       reason="the smoke test drives the Linux bundle (build.sh, Xvfb)"),
]

# Variables that could make a bundled program pick up the build environment.
LEAKY_VARS = ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONUSERBASE", "VIRTUAL_ENV",
              "CONDA_PREFIX", "PYENV_VERSION", "LD_LIBRARY_PATH", "QT_PLUGIN_PATH",
              "QT_QPA_PLATFORM_PLUGIN_PATH", "QT_API", "MPLBACKEND", "MPLCONFIGDIR",
              "CABLEGRASP_CABLES", "DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")


def _is_python_dir(entry: str) -> bool:
    prefixes = {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    real = os.path.realpath(entry)
    low = entry.lower()
    return (any(real == p or real.startswith(p + os.sep) for p in prefixes)
            or any(k in low for k in ("pyenv", "venv", "conda", "virtualenv", "python")))


def bundle_env(home: Path) -> dict[str, str]:
    """The environment of a designer's machine: no Python of ours anywhere."""
    env = {k: v for k, v in os.environ.items() if k not in LEAKY_VARS}
    path = [p for p in os.environ.get("PATH", "").split(os.pathsep) if p and not _is_python_dir(p)]
    env["PATH"] = os.pathsep.join(path or ["/usr/bin", "/bin"])
    env["HOME"] = str(home)  # no ~/.config/cablegrasp, fresh matplotlib/Qt caches
    env["XDG_CONFIG_HOME"] = str(home / ".config")
    env["XDG_CACHE_HOME"] = str(home / ".cache")
    env["LANG"] = env.get("LANG", "C.UTF-8")
    return env


@pytest.fixture(scope="module")
def bundle() -> Path:
    given = os.environ.get("CABLEGRASP_BUNDLE")
    if given:
        path = Path(given).resolve()
    else:
        env = dict(os.environ, PYTHON=sys.executable)
        proc = subprocess.run(["bash", str(INSTALLER / "build.sh")], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=1800)
        assert proc.returncode == 0, f"build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
        assert "size:" in proc.stdout, proc.stdout[-2000:]
        path = INSTALLER / "dist" / "cablegrasp"
    for exe in ("cablegrasp", "cablegrasp-solver"):
        assert os.access(path / exe, os.X_OK), f"{exe} missing in {path}"
    return path


def test_bundle_layout(bundle: Path):
    """Data where solver/library.py and solver/bench.py look for it, one shared _internal."""
    internal = bundle / "_internal"
    assert (internal / "resources" / "cables" / "HV-50-Cu.toml").is_file()
    assert (internal / "resources" / "plugs" / "hv50" / "plug.stl").is_file()
    for n in range(1, 5):
        assert (internal / "resources" / "plugs" / "hv50" / f"sp{n}_a.stl").is_file()
    assert (bundle / SAMPLE_REL).is_file()
    assert len(list((internal / "samples" / "battery_modules" / "scene").glob("*.stl"))) >= 5
    # one Python runtime shared by both executables, no second _internal
    assert len(list(internal.glob("libpython3*.so*"))) == 1
    assert [p.name for p in bundle.iterdir() if p.is_dir()] == ["_internal"]
    # what the spec excludes stays out
    for name in ("tkinter", "IPython", "pytest", "hypothesis", "PySide6/QtNetwork.abi3.so",
                 "PySide6/Qt/translations", "libgtk-3.so.0"):
        assert not (internal / name).exists(), f"{name} should not be bundled"


def test_solver_runs_reference_study(bundle: Path, tmp_path: Path):
    """The headless reference study, from the bundle alone."""
    env = bundle_env(tmp_path)
    sample = bundle / SAMPLE_REL
    proc = subprocess.run([str(bundle / "cablegrasp-solver"), "run", str(sample), "--out", "tmp"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = tmp_path / "tmp"
    csv = out / "grasp_forces.csv"
    assert csv.is_file() and csv.stat().st_size > 200
    lines = csv.read_text().splitlines()
    assert len(lines) > 10 and "cable 1" in csv.read_text()
    xlsx = out / "report.xlsx"
    assert xlsx.is_file() and xlsx.read_bytes()[:2] == b"PK"  # a zip container (OOXML)
    assert (out / "results.json").is_file()
    assert list((out / "plots").glob("*.png")), "no plots (matplotlib Agg in the bundle)"
    assert "recommended" in proc.stdout
    # the frozen solver reproduces the source tree's numbers on the same (bundled) input
    dev = subprocess.run([sys.executable, "-m", "solver", "run", str(sample), "--out",
                          str(tmp_path / "dev"), "--quiet"], cwd=ROOT, capture_output=True,
                         text=True, timeout=900)
    assert dev.returncode == 0, dev.stderr[-3000:]
    frozen = _forces(csv)
    source = _forces(tmp_path / "dev" / "grasp_forces.csv")
    assert frozen.keys() == source.keys()
    worst = max(abs(frozen[k] - source[k]) / max(1.0, abs(source[k])) for k in source)
    assert worst < 1e-6, f"bundle and source tree disagree (max rel. diff {worst:.3g}); " \
                         "is the bundle older than solver/?"


def _forces(path: Path) -> dict[tuple[str, ...], float]:
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {(r["cable"], r["gripper"], r["surface_pair"], r["waypoint"]):
            float(r["required_force_N"]) for r in rows}


def test_solver_check_and_version(bundle: Path, tmp_path: Path):
    env = bundle_env(tmp_path)
    exe = str(bundle / "cablegrasp-solver")
    proc = subprocess.run([exe, "--version"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and "cablegrasp" in proc.stdout
    proc = subprocess.run([exe, "check", str(bundle / SAMPLE_REL)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "OK: scenario is valid." in proc.stdout
    # bad input still gives the documented exit status 2 and a one-line error
    bad = tmp_path / "bad.toml"
    bad.write_text('schema = "cablegrasp.scenario/1"\n[settings]\nwaypoints = "many"\n')
    proc = subprocess.run([exe, "check", str(bad)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert proc.stderr.startswith("error:")


def test_bench_finds_bundled_sample(bundle: Path, tmp_path: Path):
    """solver/bench.py locates the sample via RESOURCES.parent / "samples" (= _internal)."""
    env = bundle_env(tmp_path)
    proc = subprocess.run([str(bundle / "cablegrasp-solver"), "bench", "study", "--json",
                           "bench.json"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "reference study battery_modules_cu.toml" in proc.stdout
    assert (tmp_path / "bench.json").is_file()


def _png_stats(path: Path) -> tuple[tuple[int, int], int, float, float]:
    """(size, distinct colours, std of the 3-D scene region, std of the plug view region)."""
    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB")).astype(float)
    h, w, _ = img.shape
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    scene = img[int(0.05 * h):int(0.45 * h), int(0.45 * w):]  # top right: 3-D scene
    plug = img[int(0.1 * h):int(0.9 * h), :int(0.2 * w)]  # left: plug view
    return (w, h), colours, float(scene.std()), float(plug.std())


def test_desktop_screenshot_under_xvfb(bundle: Path, tmp_path: Path):
    """cablegrasp SAMPLE --screenshot FILE.png renders both OpenGL views from the bundle."""
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        pytest.skip("xvfb-run not installed (apt-get install xvfb)")
    env = bundle_env(tmp_path)
    env["QT_QPA_PLATFORM"] = "xcb"
    png = tmp_path / "shot.png"
    proc = subprocess.run([xvfb, "-a", "-s", "-screen 0 1600x1000x24",
                           str(bundle / "cablegrasp"), str(bundle / SAMPLE_REL),
                           "--screenshot", str(png)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert png.is_file() and png.stat().st_size > 30_000
    size, colours, scene_std, plug_std = _png_stats(png)
    assert size == (1600, 1000)
    assert colours > 200, "screenshot looks uniform"
    assert scene_std > 10 and plug_std > 10, "an OpenGL view rendered nothing"
