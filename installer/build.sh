#!/usr/bin/env bash
# Build the CableGrasp one-folder desktop bundle (Linux) with PyInstaller.
#
#   installer/build.sh            # -> installer/dist/cablegrasp/{cablegrasp,cablegrasp-solver,_internal}
#   PYTHON=/path/to/python installer/build.sh
#
# Needs the project installed with its GUI extra in the build Python
# (pip install -e ".[gui]") and the build tools (pip install -r installer/requirements.txt;
# this script installs them if PyInstaller is missing). Outputs go to installer/build and
# installer/dist (git-ignored). Prints the bundle's size at the end.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(dirname "$HERE")"
PYTHON="${PYTHON:-python3}"
DIST="$HERE/dist"
WORK="$HERE/build"

cd "$ROOT"
if ! "$PYTHON" -c "import PyInstaller" 2>/dev/null; then
  "$PYTHON" -m pip install -q -r "$HERE/requirements.txt"
fi
# The bundle freezes what is installed: fail early with a clear message when the GUI
# stack is missing rather than produce a bundle whose desktop app cannot start.
"$PYTHON" - <<'PY'
import importlib.util, sys
missing = [m for m in ("solver", "desktop", "PySide6", "pyvista", "pyvistaqt", "vtk",
                       "clarabel", "trimesh", "openpyxl", "matplotlib", "scipy", "pint")
           if importlib.util.find_spec(m) is None]
if missing:
    sys.exit(f"build.sh: not importable in this Python: {', '.join(missing)} "
             "(pip install -e '.[gui]')")
PY

export QT_API=pyside6
"$PYTHON" -m PyInstaller "$HERE/cablegrasp.spec" \
  --noconfirm --clean --log-level WARN \
  --distpath "$DIST" --workpath "$WORK"

BUNDLE="$DIST/cablegrasp"
test -x "$BUNDLE/cablegrasp" && test -x "$BUNDLE/cablegrasp-solver"

# Strip VTK's own libraries (~130 MB of symbol tables). Only these: PyInstaller's global
# strip=True also hits the auditwheel/patchelf-rewritten libraries of numpy/scipy/pillow
# and breaks them ("ELF load command address/offset not page-aligned"); VTK's libraries
# are built as-is with RPATH $ORIGIN and strip cleanly. CABLEGRASP_STRIP_VTK=0 skips it.
if [ "${CABLEGRASP_STRIP_VTK:-1}" = "1" ] && command -v strip >/dev/null 2>&1; then
  find "$BUNDLE/_internal/vtkmodules" -name '*.so*' -type f -exec strip --strip-unneeded {} +
fi

# The oldest glibc the bundle can run on: the newest GLIBC_x.y symbol version any of its
# ELF files requires (needs binutils' objdump; skipped without it).
if command -v objdump >/dev/null 2>&1; then
  GLIBC="$(find "$BUNDLE" -type f \( -name '*.so*' -o -name 'cablegrasp*' \) -print0 \
    | xargs -0 objdump -T 2>/dev/null | grep -o 'GLIBC_[0-9][0-9.]*' | sort -uV | tail -1)"
  echo "needs:  ${GLIBC/GLIBC_/glibc >= } on the target machine"
fi
echo "bundle: $BUNDLE"
echo "size:   $(du -sh "$BUNDLE" | cut -f1) ($(du -sb "$BUNDLE" | cut -f1) bytes)"
