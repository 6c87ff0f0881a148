# Build the CableGrasp one-folder desktop bundle on Windows (same spec as build.sh).
#
#   powershell -ExecutionPolicy Bypass -File installer\build.ps1
#   $env:PYTHON = "C:\Python311\python.exe"; .\installer\build.ps1
#
# -> installer\dist\cablegrasp\{cablegrasp.exe, cablegrasp-solver.exe, _internal\}
#
# Notes (Windows):
# * Build on Windows 10/11 x64 with a python.org CPython 3.11+ (not the Microsoft Store
#   Python: its sandboxed paths confuse PyInstaller), in a fresh venv:
#       py -3.11 -m venv .venv; .venv\Scripts\Activate.ps1
#       pip install -e ".[gui]"; pip install -r installer\requirements.txt
# * PyInstaller cannot cross-compile: a Windows bundle is built on Windows.
# * The spec is the same file; on Windows it builds cablegrasp.exe without a console
#   window (console=False: --screenshot/--help print nothing there, use
#   cablegrasp-solver.exe for scripted runs), never strips, and the Linux-only TOC
#   pruning (ldd) and VTK stripping are skipped. The VC++ runtime DLLs the wheels ship
#   (msvcp140*.dll, vcruntime140*.dll) are collected; a target machine needs nothing else
#   than an OpenGL 3.2 capable GPU driver (any current Intel/AMD/NVIDIA driver; on VMs or
#   RDP sessions without one, put Mesa's opengl32.dll (llvmpipe) next to cablegrasp.exe).
# * Windows Defender sometimes flags fresh PyInstaller executables; UPX is off to keep
#   that rare. Sign the two .exe files for distribution.
# * Smoke test by hand (the pytest smoke test drives the Linux bundle):
#       $b = "installer\dist\cablegrasp"
#       & "$b\cablegrasp-solver.exe" run "$b\_internal\samples\battery_modules\battery_modules_cu.toml" --out $env:TEMP\cg
#       & "$b\cablegrasp.exe" "$b\_internal\samples\battery_modules\battery_modules_cu.toml" --screenshot $env:TEMP\cg.png
$ErrorActionPreference = "Stop"
Set-StrictMode -Version Latest

$Here = Split-Path -Parent $MyInvocation.MyCommand.Path
$Root = Split-Path -Parent $Here
$Python = if ($env:PYTHON) { $env:PYTHON } else { "python" }
$Dist = Join-Path $Here "dist"
$Work = Join-Path $Here "build"

Push-Location $Root
try {
    & $Python -c "import PyInstaller" 2>$null
    if ($LASTEXITCODE -ne 0) {
        & $Python -m pip install -q -r (Join-Path $Here "requirements.txt")
        if ($LASTEXITCODE -ne 0) { throw "pip install of the build tools failed" }
    }
    & $Python -c @"
import importlib.util, sys
missing = [m for m in ('solver', 'desktop', 'PySide6', 'pyvista', 'pyvistaqt', 'vtk',
                       'clarabel', 'trimesh', 'openpyxl', 'matplotlib', 'scipy', 'pint')
           if importlib.util.find_spec(m) is None]
sys.exit(f"build.ps1: not importable: {', '.join(missing)} (pip install -e .[gui])" if missing else 0)
"@
    if ($LASTEXITCODE -ne 0) { throw "the GUI stack is not installed in $Python" }

    $env:QT_API = "pyside6"
    & $Python -m PyInstaller (Join-Path $Here "cablegrasp.spec") `
        --noconfirm --clean --log-level WARN --distpath $Dist --workpath $Work
    if ($LASTEXITCODE -ne 0) { throw "PyInstaller failed" }

    $Bundle = Join-Path $Dist "cablegrasp"
    foreach ($exe in "cablegrasp.exe", "cablegrasp-solver.exe") {
        if (-not (Test-Path (Join-Path $Bundle $exe))) { throw "$exe missing in $Bundle" }
    }
    $bytes = (Get-ChildItem $Bundle -Recurse -File | Measure-Object -Property Length -Sum).Sum
    Write-Output "bundle: $Bundle"
    Write-Output ("size:   {0:N0} MB ({1} bytes)" -f ($bytes / 1MB), $bytes)
}
finally {
    Pop-Location
}
