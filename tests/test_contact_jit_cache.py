"""Where the compiled kernels cache their machine code (solver.jit)."""

from __future__ import annotations

import os
import stat
import sys

import pytest

from solver import jit as _jit


@pytest.fixture
def clean_env(monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", "")       # records the original state for teardown
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    import numba

    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)


def test_in_tree_when_writable(tmp_path, clean_env):
    src = tmp_path / "kernel.py"
    src.write_text("# kernel\n")
    assert _jit.cache_enabled(str(src))
    assert (tmp_path / "__pycache__").is_dir()
    assert "NUMBA_CACHE_DIR" not in os.environ


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0,
                    reason="needs a folder the user cannot write (POSIX, not root)")
def test_user_cache_when_the_package_is_read_only(tmp_path, monkeypatch, clean_env):
    pkg = tmp_path / "site"
    pkg.mkdir()
    src = pkg / "kernel.py"
    src.write_text("# kernel\n")
    pkg.chmod(stat.S_IRUSR | stat.S_IXUSR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    try:
        assert _jit.cache_enabled(str(src))
    finally:
        pkg.chmod(stat.S_IRWXU)
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "cache" / "cablegrasp" / "numba")


def test_no_cache_without_a_source_file(tmp_path, clean_env):
    assert not _jit.cache_enabled(str(tmp_path / "frozen" / "kernel.pyc"))


def test_user_cache_when_the_source_folder_is_not_writable(tmp_path, monkeypatch, clean_env):
    src = tmp_path / "kernel.py"
    src.write_text("# kernel\n")
    real = _jit._writable
    monkeypatch.setattr(_jit, "_writable",
                        lambda folder: folder.name != "__pycache__" and real(folder))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("LOCALAPPDATA", str(tmp_path / "cache"))
    assert _jit.cache_enabled(str(src))
    assert os.environ["NUMBA_CACHE_DIR"].startswith(str(tmp_path / "cache"))
