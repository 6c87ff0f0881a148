"""Persistent on-disk cache of derived contact data: what a ``run`` computes from the plug
and jaw files before it solves (a plug mesh's facts, the checked jaw patches of a surface
pair, its contact model), kept between runs so that a run of unchanged inputs needs
neither the mesh files' loading and checks nor the model build (nor trimesh).

An entry's key is the SHA-256 of

- the *content* (SHA-256) of every input file that enters, and every parameter that
  enters (unit scale, face indices, friction, pressure, twists, ... ; the caller lists
  them, :func:`entry_key`);
- the solver's version, the Python version, the source of the modules that compute the
  data (:data:`CODE_FILES`: the whole contact package, the study's and the check's
  modules, this one) and the installed numerical libraries (:data:`LIBRARIES`, by their
  package's file stamp).

So any changed byte of an input, parameter or code gives another key: an entry is never
stale, it is only not found. Entries are written atomically (a temporary file in the same
folder, then ``os.replace``), so concurrent writers of the same key each leave a complete
entry and readers never see a partial one. Every entry carries the SHA-256 of its pickle;
an entry that is truncated, corrupt or unreadable is ignored (and removed) and the data
computed again. The folder is kept below :data:`DEFAULT_MAX_MB` (``CABLEGRASP_CACHE_MB``)
by removing the least recently used entries after each write.

Where: ``solver.jit.user_cache_root() / "derived"`` (``CABLEGRASP_CACHE_DIR`` overrides it),
never in a result folder. ``CABLEGRASP_CACHE=0`` (or ``off``/``no``/``false``) disables it;
so does ``python -m solver run --no-cache``. Only pickles this module wrote are read: the
folder is the user's own, like numba's cache beside it.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import pickle
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from solver import __version__
from solver.jit import user_cache_root

#: set to 0/off/no/false to disable the cache
ENV = "CABLEGRASP_CACHE"
#: the cache folder instead of the per-user default
DIR_ENV = "CABLEGRASP_CACHE_DIR"
#: the size cap in MB (default :data:`DEFAULT_MAX_MB`)
SIZE_ENV = "CABLEGRASP_CACHE_MB"
DEFAULT_MAX_MB = 256.0
#: after pruning the folder holds at most this share of the cap (room for a few writes)
PRUNE_TO = 0.8
#: first bytes of an entry (bump the digit when the entry layout changes)
MAGIC = b"CABLEGRASP-CACHE-1\n"
_DIGEST = 32  # bytes of a SHA-256
_SUFFIX = ".pkl"
#: temporary files older than this (s) are left-overs of a killed writer
_STALE_TMP_S = 3600.0

_SOLVER = Path(__file__).resolve().parent
#: the sources the cached data are computed by (relative to the solver package; a folder
#: stands for all of its ``.py`` files)
CODE_FILES = ("contact", "study.py", "validation.py", "selection/loads.py", "scenario",
              "frames.py", "errors.py", "formats.py", "cache.py")
#: libraries whose code computes the cached data (their installed files are stamped)
LIBRARIES = ("numpy", "scipy", "trimesh", "numba", "clarabel")


def enabled() -> bool:
    """False when :data:`ENV` disables the cache."""
    return os.environ.get(ENV, "").strip().lower() not in ("0", "off", "no", "false")


def cache_folder() -> Path:
    """Where the entries are kept (:data:`DIR_ENV`, else the per-user cache root)."""
    custom = os.environ.get(DIR_ENV, "").strip()
    return Path(custom) if custom else user_cache_root() / "derived"


def max_bytes() -> float:
    """The size cap of the folder in bytes (:data:`SIZE_ENV` MB, default 256 MB)."""
    try:
        mb = float(os.environ.get(SIZE_ENV, "") or DEFAULT_MAX_MB)
    except ValueError:
        mb = DEFAULT_MAX_MB
    return max(mb, 0.0) * 1e6


# ------------------------------------------------------------------------------ keys
_FILE_DIGESTS: dict[tuple, str] = {}
_DIGESTS_LOCK = threading.Lock()


def file_digest(path: str | Path | None) -> str | None:
    """SHA-256 of a file's bytes, None when there is no such readable file (then nothing
    that depends on it can be cached). Within a process the digest is remembered for the
    file's stat (inode, size, modification and change times in ns): the plug mesh of four
    surface pairs is read once."""
    if path is None:
        return None
    try:
        st = os.stat(path)
    except OSError:
        return None
    stamp = (str(path), st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    with _DIGESTS_LOCK:
        known = _FILE_DIGESTS.get(stamp)
    if known is not None:
        return known
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    except OSError:
        return None
    digest = h.hexdigest()
    with _DIGESTS_LOCK:
        _FILE_DIGESTS[stamp] = digest
    return digest


_CODE: list[str | None] = []


def code_digest() -> str | None:
    """SHA-256 of the solver version, the Python version, the sources of
    :data:`CODE_FILES` and the stamps of :data:`LIBRARIES` (computed once per process).

    In a frozen bundle (installer/) the solver's modules live inside its executable, so
    the executable's stamp stands for their sources (a rebuilt bundle is another file).
    None (nothing is cached) when a source is missing otherwise, e.g. an install of
    bytecode only: the code that computed an entry could not be told apart."""
    if _CODE:
        return _CODE[0]
    h = hashlib.sha256(f"{__version__}\0{sys.version}\0".encode())
    if getattr(sys, "frozen", False):
        h.update(repr(_file_stamp(sys.executable)).encode())
    else:
        for name in CODE_FILES:
            p = _SOLVER / name
            files = sorted(p.rglob("*.py")) if p.is_dir() else [p]
            try:
                for f in files:
                    h.update(f.relative_to(_SOLVER).as_posix().encode() + b"\0")
                    h.update(f.read_bytes())
            except OSError:
                _CODE.append(None)
                return None
    for lib in LIBRARIES:
        h.update(repr(library_stamp(lib)).encode())
    _CODE.append(h.hexdigest())
    return _CODE[0]


def _file_stamp(path: str | Path) -> tuple:
    """(path, size, mtime in ns) of a file; (path,) when it cannot be read."""
    try:
        st = os.stat(path)
    except OSError:
        return (str(path),)
    return (str(path), st.st_size, st.st_mtime_ns)


def library_stamp(name: str) -> tuple:
    """(name, file, size, mtime) of a library's package file, without importing it (an
    upgrade rewrites it); ``(name, None)`` when it is not installed."""
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        spec = None
    origin = None if spec is None else spec.origin
    return (name, None) if origin is None else (name, *_file_stamp(origin))


def entry_key(kind: str, parts: tuple) -> str | None:
    """The key of an entry of ``kind`` computed from ``parts``: a tuple of plain values
    (str, int, float, bool, None, nested tuples), with files given by
    :func:`file_digest`. None (do not cache) when a part is None where a file digest
    should be, i.e. when any part is the marker :data:`NO_FILE`, or when the code cannot
    be identified (:func:`code_digest`)."""
    code = code_digest()
    if code is None or _contains(parts, NO_FILE):
        return None
    h = hashlib.sha256(f"{kind}\0{code}\0".encode())
    h.update(repr(parts).encode())
    return h.hexdigest()


class _NoFile:
    """Marker for an input file that cannot be read (its data are not cached)."""

    def __repr__(self) -> str:
        return "<no file>"


NO_FILE = _NoFile()


def file_part(path: str | Path | None) -> str | _NoFile | None:
    """A file as a key part: its content digest; None for no file; :data:`NO_FILE` for a
    file that is named but cannot be read (then :func:`entry_key` gives no key)."""
    if path is None:
        return None
    digest = file_digest(path)
    return NO_FILE if digest is None else digest


def _contains(parts, marker) -> bool:
    if parts is marker:
        return True
    if isinstance(parts, tuple | list):
        return any(_contains(p, marker) for p in parts)
    return False


# ------------------------------------------------------------------------------ store
@dataclass
class CacheStats:
    """What a :class:`DiskCache` did in this process (for the run's timings)."""

    hits: int = 0
    misses: int = 0
    writes: int = 0
    corrupt: int = 0
    pruned: int = 0


class DiskCache:
    """Entries in ``folder / kind / key.pkl`` (see the module docstring)."""

    def __init__(self, folder: Path | str | None = None, max_size: float | None = None
                 ) -> None:
        self.folder = Path(folder) if folder is not None else cache_folder()
        self.max_size = max_bytes() if max_size is None else float(max_size)
        self.stats = CacheStats()
        self._lock = threading.Lock()

    def _path(self, kind: str, key: str) -> Path:
        return self.folder / kind / f"{key}{_SUFFIX}"

    def contains(self, kind: str, key: str | None) -> bool:
        """Whether an entry of ``key`` is there (it may still turn out corrupt)."""
        return key is not None and self._path(kind, key).is_file()

    def load(self, kind: str, key: str | None):
        """The value stored under ``key``, or None (not there, unreadable or corrupt: a
        corrupt entry is removed, and the caller computes the value again)."""
        if key is None:
            return None
        path = self._path(kind, key)
        try:
            blob = path.read_bytes()
        except OSError:
            self._count("misses")
            return None
        value = _decode(blob)
        if value is _CORRUPT:
            self._count("corrupt")
            self._count("misses")
            with contextlib.suppress(OSError):
                path.unlink()
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # least recently used goes first when pruning
        self._count("hits")
        return value

    def store(self, kind: str, key: str | None, value) -> None:
        """Write ``value`` under ``key`` atomically, then prune the folder to its cap. A
        cache that cannot be written is skipped silently (the run does not need it)."""
        if key is None:
            return
        path = self._path(kind, key)
        try:
            payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=_SUFFIX)
            try:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(MAGIC + hashlib.sha256(payload).digest() + payload)
                os.replace(tmp, path)
            except BaseException:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
                raise
        except (OSError, pickle.PicklingError, TypeError, AttributeError):
            return
        self._count("writes")
        self.prune()

    def prune(self) -> None:
        """Remove the least recently used entries while the folder holds more than its
        cap (down to :data:`PRUNE_TO` of it), and temporary files of killed writers."""
        entries, total, now = [], 0, time.time()
        for p in self.folder.glob(f"*/*{_SUFFIX}"):
            try:
                st = p.stat()
            except OSError:
                continue  # removed by another process meanwhile
            if p.name.startswith(".tmp-"):
                if now - st.st_mtime > _STALE_TMP_S:
                    with contextlib.suppress(OSError):
                        p.unlink()
                continue
            entries.append((st.st_mtime, st.st_size, p))
            total += st.st_size
        if total <= self.max_size:
            return
        for _, size, p in sorted(entries, key=lambda e: e[0]):
            if total <= PRUNE_TO * self.max_size:
                break
            with contextlib.suppress(OSError):
                p.unlink()
                self._count("pruned")
            total -= size

    def _count(self, what: str) -> None:
        with self._lock:
            setattr(self.stats, what, getattr(self.stats, what) + 1)


_CORRUPT = object()


def _decode(blob: bytes):
    """The value of an entry's bytes, or :data:`_CORRUPT`."""
    head = len(MAGIC) + _DIGEST
    if len(blob) < head or not blob.startswith(MAGIC):
        return _CORRUPT
    payload = blob[head:]
    if hashlib.sha256(payload).digest() != blob[len(MAGIC):head]:
        return _CORRUPT
    try:
        return pickle.loads(payload)
    except Exception:  # noqa: BLE001 - e.g. a class renamed since: compute it again
        return _CORRUPT


def default_cache() -> DiskCache | None:
    """The per-user cache, or None when :data:`ENV` disables it."""
    return DiskCache() if enabled() else None


__all__ = ["DIR_ENV", "ENV", "NO_FILE", "SIZE_ENV", "CacheStats", "DiskCache", "cache_folder",
           "code_digest", "default_cache", "enabled", "entry_key", "file_digest", "file_part",
           "library_stamp", "max_bytes"]
