"""Result folders that appear atomically: at every instant ``DIR`` holds a complete old or
a complete new result, never a mix.

How (``write_folder``):

1. Take the lock ``.DIR.lock`` beside the folder (``flock``; the kernel drops it when the
   process dies, so a killed run never blocks the next one). A second writer gets an
   `InputError` "DIR is being written by process N" (exit 2).
2. Repair what an interrupted run left: a ``DIR.previous`` without ``DIR`` is renamed back
   (the old result); a ``DIR.previous`` beside ``DIR`` is removed (the swap was done);
   stale ``.DIR.new-*`` folders are removed.
3. Write every file into the sibling folder ``.DIR.new-PID`` and fsync it. Files in
   ``DIR`` that CableGrasp did not write (the user's notes) are linked into it, so they
   survive; our own old files (plots of a cable no longer in the study) do not.
4. Swap: on Linux one ``renameat2(RENAME_EXCHANGE)``, so ``DIR`` is never absent; the old
   result then moves to ``DIR.previous`` and is removed. Elsewhere ``DIR`` is renamed to
   ``DIR.previous`` and the new folder to ``DIR`` (step 2 repairs a kill in between).

``CABLEGRASP_FAULT_AT=k`` (tests only) makes the process SIGKILL itself at the k-th
`fault_point`, to prove the above at every step.
"""

from __future__ import annotations

import ctypes
import errno
import os
import shutil
import signal
from collections.abc import Callable, Iterable
from pathlib import Path

from solver.errors import InputError

#: Names CableGrasp writes into a result folder; everything else there is the user's.
OWN_NAMES = ("grasp_forces.csv", "results.json", "report.xlsx", "plots", "selection.csv",
             ".cablegrasp.result")
MARKER = ".cablegrasp.result"  # written last into every complete result folder
FAULT_ENV = "CABLEGRASP_FAULT_AT"
_faults = [0]
_held: dict[Path, list[int]] = {}  # lock path -> [fd, depth] of the locks this process holds


def fault_point(name: str) -> None:
    """A numbered moment of the write; with CABLEGRASP_FAULT_AT=k the k-th one kills us."""
    at = os.environ.get(FAULT_ENV)
    if not at:
        return
    _faults[0] += 1
    if _faults[0] == int(at):
        os.kill(os.getpid(), getattr(signal, "SIGKILL", signal.SIGTERM))


def _try_lock(fd: int) -> bool:
    """An exclusive, non-blocking lock on an open file; False when another process has it.

    POSIX ``flock`` (released by the kernel when the holder dies); ``msvcrt`` on Windows.
    """
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno in (errno.EWOULDBLOCK, errno.EACCES):
            return False
        raise
    return True


def previous_of(out: Path) -> Path:
    return out.with_name(out.name + ".previous")


def lock_path(out: Path) -> Path:
    return out.with_name(f".{out.name}.lock")


def _new_prefix(out: Path) -> str:
    return f".{out.name}.new-"


def check_out_path(out: Path | str) -> Path:
    """``out`` as an absolute folder path; refuses "" (it would mean the current folder)."""
    if not str(out).strip():
        raise InputError("empty output folder; give a folder name", field="--out")
    if "\0" in str(out):
        raise InputError("the path contains a null byte", field="--out")
    p = Path(out)
    if p.name in ("", "..") or p.absolute() == Path(p.absolute().anchor):
        raise InputError("give a folder of its own, not the current, parent or root folder",
                         file=out, field="--out")
    return p.absolute()


def check_is_result_folder(out: Path) -> None:
    """Refuse a folder that holds files but no CableGrasp result: swapping it would move
    the user's folder (a typo like ``--out ~/Documents``)."""
    if not out.is_dir():
        return
    names = {p.name for p in out.iterdir()}
    if names and not names & set(OWN_NAMES):
        some = ", ".join(sorted(names)[:3])
        raise InputError(f"holds files that are not a CableGrasp result ({some}"
                         f"{', …' if len(names) > 3 else ''}); give a new or empty folder, or "
                         "one a run wrote before", file=out, field="--out")


class FolderLock:
    """An exclusive lock on writing ``out`` (a context manager)."""

    def __init__(self, out: Path):
        self.out = out
        self.path = lock_path(out)
        self.fd: int | None = None

    def __enter__(self) -> FolderLock:
        if self.path in _held:  # this process holds it already (run → write_folder)
            _held[self.path][1] += 1
            self.fd = _held[self.path][0]
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        if not _try_lock(fd):
            os.lseek(fd, 0, os.SEEK_SET)
            holder = os.read(fd, 32).decode("ascii", "replace").strip() or "?"
            os.close(fd)
            raise InputError(f"{self.out} is being written by process {holder}",
                             file=self.out, field="--out")
        try:
            same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # the previous holder removed the file as we opened it: retry
            os.close(fd)
            return self.__enter__()
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, str(os.getpid()).encode())
        self.fd = fd
        _held[self.path] = [fd, 1]
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is None:
            return
        _held[self.path][1] -= 1
        if _held[self.path][1] == 0:
            del _held[self.path]
            try:
                self.path.unlink(missing_ok=True)  # still ours: nobody else holds the lock
                os.close(self.fd)
            except OSError:  # Windows refuses to remove an open file: close it first
                os.close(self.fd)
                self.path.unlink(missing_ok=True)
        self.fd = None


def repair(out: Path) -> None:
    """Undo what an interrupted write left behind (call with the lock held)."""
    prev = previous_of(out)
    if prev.exists():
        if out.exists():
            shutil.rmtree(prev, ignore_errors=True)
        else:
            os.rename(prev, out)
    for stale in out.parent.glob(_new_prefix(out) + "*"):
        shutil.rmtree(stale, ignore_errors=True)
    if out.is_dir():  # the temporary folders of versions that wrote inside DIR
        for stale in out.glob(".cablegrasp-*"):
            if stale.is_dir():
                shutil.rmtree(stale, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux renameat2). False where the system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(a))


def _keep_foreign(old: Path, new: Path) -> None:
    """Link the user's own files of the old folder into the new one (not ours)."""
    for entry in old.iterdir():
        if entry.name in OWN_NAMES or entry.name.startswith((".~lock.", "~$")):
            continue
        fault_point(f"keep {entry.name}")
        dest = new / entry.name
        if dest.exists():
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, dest, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, dest)


def _link_or_copy(src, dst) -> None:
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def _fsync_tree(root: Path) -> None:
    for p in [*sorted(root.rglob("*")), root]:
        if p.is_symlink() or (os.name == "nt" and p.is_dir()):  # no directory fsync there
            continue
        fault_point(f"fsync {p.name}")
        fd = os.open(p, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _written(root: Path, new: Path) -> list[Path]:
    return [root / f.relative_to(new) for f in sorted(new.rglob("*"))
            if f.is_file() and f.name != MARKER]


def write_folder(out: Path, fill: Callable[[Path], Iterable[Path] | None]) -> list[Path]:
    """Write a result folder atomically; ``fill(tmp)`` writes every file into ``tmp``.

    Returns the files now in ``out`` (the user's kept files included).
    """
    out = check_out_path(out)
    with FolderLock(out):
        repair(out)
        if out.exists() and not out.is_dir():
            raise InputError("exists and is not a folder", file=out, field="--out")
        check_is_result_folder(out)
        new = out.with_name(f"{_new_prefix(out)}{os.getpid()}")
        new.mkdir()
        try:
            fault_point("new folder")
            fill(new)
            fault_point("files written")
            if out.is_dir():
                _keep_foreign(out, new)
            (new / MARKER).write_text("complete\n", encoding="utf-8")
            _fsync_tree(new)
            fault_point("synced")
            _swap(out, new)
        except BaseException:
            shutil.rmtree(new, ignore_errors=True)
            raise
        files = _written(out, out)
        prev = previous_of(out)
        if prev.exists():
            shutil.rmtree(prev, ignore_errors=True)
        fault_point("previous removed")
        return files


def _swap(out: Path, new: Path) -> None:
    prev = previous_of(out)
    if out.exists():
        if _exchange(new, out):
            fault_point("exchanged")
            os.rename(new, prev)  # `new` now holds the old result
        else:
            os.rename(out, prev)
            fault_point("old moved aside")
            os.rename(new, out)
    else:
        os.rename(new, out)
    fault_point("swapped")
