"""The bad-input corpus (tests/bad_inputs/, made by make_corpus.py): every case exits 2
with one line naming the file, the key path and the reason; never a traceback.

Most cases run in-process through ``solver.cli.main`` (a subprocess each would take
minutes); a handful run as real subprocesses, as a user would start them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from solver.cli import main

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
MANIFEST = json.loads((CORPUS / "manifest.json").read_text(encoding="utf-8"))


def _argv(case: dict, out: Path) -> list[str]:
    argv = [case["command"], str(CORPUS / case["file"])]
    if case["command"] == "run":
        args = [str(CORPUS / a) if a.startswith("cases/") else a for a in case["args"]]
        argv += args if "--out" in args else [*args, "--out", str(out)]
    return argv


def _check_message(case: dict, err: str) -> None:
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"{case['case']}: expected one line, got:\n{err}"
    msg = lines[0]
    assert msg.startswith("error: "), msg
    if case["names"]:
        assert Path(case["names"]).name in msg, f"{case['case']}: file not named: {msg}"
    for fragment in case["fragments"]:
        assert fragment in msg, f"{case['case']}: {fragment!r} not in: {msg}"


def test_corpus_is_large_enough():
    assert len(MANIFEST) >= 200
    assert all(c["exit"] == 2 for c in MANIFEST)


@pytest.mark.parametrize("case", MANIFEST, ids=[c["case"] for c in MANIFEST])
def test_case_exits_2_with_one_line(case, capsys, tmp_path):
    code = main(_argv(case, tmp_path / "out"))
    _, err = capsys.readouterr()
    assert code == case["exit"], f"{case['case']}: exit {code}\n{err}"
    _check_message(case, err)


RUN_SAMPLE = [c for c in MANIFEST if c["command"] == "check"][::7]


@pytest.mark.parametrize("case", RUN_SAMPLE, ids=[c["case"] for c in RUN_SAMPLE])
def test_run_refuses_the_same_inputs_before_writing(case, capsys, tmp_path):
    out = tmp_path / "out"
    code = main(["run", str(CORPUS / case["file"]), "--out", str(out), "--quiet"])
    _, err = capsys.readouterr()
    assert code == 2, err
    _check_message(case, err)
    assert not out.exists()


SUBPROCESS = ["cable_length_chain", "syntax_deep_arrays", "cli_out_empty"]


@pytest.mark.parametrize("name", SUBPROCESS)
def test_as_a_user_starts_it(name, tmp_path):
    case = next(c for c in MANIFEST if c["case"] == name)
    p = subprocess.run([sys.executable, "-m", "solver", *_argv(case, tmp_path / "out")],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONWARNINGS": "default"})
    assert p.returncode == 2, p.stderr
    _check_message(case, p.stderr)


def test_corpus_is_what_the_script_makes(tmp_path):
    sys.path.insert(0, str(CORPUS))
    try:
        import make_corpus
    finally:
        sys.path.remove(str(CORPUS))
    manifest = make_corpus.write_corpus(tmp_path)
    assert manifest == MANIFEST
    for sub in ("base", "cases"):
        for p in sorted((tmp_path / sub).rglob("*")):
            committed = CORPUS / p.relative_to(tmp_path)
            if p.is_symlink():
                assert os.readlink(committed) == os.readlink(p), p.name
            elif p.is_file():
                assert committed.read_bytes() == p.read_bytes(), p.name
