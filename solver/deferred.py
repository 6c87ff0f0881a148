"""Imports deferred to their first use: stand-ins in ``sys.modules`` for modules that a
library imports with itself but CableGrasp's use of it never needs (trimesh's optional
packages and most of SciPy's, :mod:`solver.contact.mesh`). A stand-in costs nothing
until one of its attributes is read; then the real module is imported and takes its
place, and everything bound to the stand-in keeps working through it. No figure or
result depends on whether a module was deferred.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import threading
import types
from collections.abc import Mapping


class Forward:
    """A name bound by ``from package import name`` while a library is imported with
    ``package`` deferred (:func:`import_deferring`), standing for ``package.name``:
    calling it, reading an attribute or an ``isinstance`` test imports the package, and
    then the real object replaces it where the library bound it."""

    def __init__(self, owner: Deferred, name: str) -> None:
        self._owner, self._name = owner, name

    def _target(self):
        return getattr(self._owner._stand_in_load(), self._name)

    def __call__(self, *args, **kwargs):
        return self._target()(*args, **kwargs)

    def __getattr__(self, attr: str):
        if attr in ("_owner", "_name"):  # not set yet (a copy being made)
            raise AttributeError(attr)
        return getattr(self._target(), attr)

    def __instancecheck__(self, obj) -> bool:
        return isinstance(obj, self._target())


class Deferred(types.ModuleType):
    """Stands in ``sys.modules`` for a package that is imported for real on the first
    access to one of its attributes (then it replaces this stand-in there; names bound to
    the stand-in keep working through it). Unlike :class:`importlib.util.LazyLoader`,
    importing the name again (``import cascadio``) does not load it, and its submodules
    import alone (``import scipy.spatial._ckdtree`` runs no ``scipy/spatial/__init__``;
    the real package gets them as its submodules when it loads, :func:`_import_real`).

    ``names``: attributes handed out as :class:`Forward` while the library is being
    imported (``from networkx import Graph`` at trimesh's module level); afterwards every
    attribute access loads the package."""

    def __init__(self, spec, names: tuple[str, ...] = ()) -> None:
        super().__init__(spec.name)
        self.__spec__ = spec
        if spec.submodule_search_locations is not None:
            # a package: ``from pkg import name`` then asks for the name, not __path__
            self.__path__ = list(spec.submodule_search_locations)
        self.__lock = threading.RLock()
        self.__names = set(names)
        self.__sites: list[tuple[types.ModuleType, str, Forward]] = []
        self.__module: types.ModuleType | None = None

    def _stand_in_load(self) -> types.ModuleType:
        """Import the package for real (once) and put the real objects where the library
        bound forwards to them; returns the package."""
        if self.__module is not None:
            return self.__module
        with self.__lock:
            if sys.modules.get(self.__name__) is self:
                module = _import_real(self.__name__)
            else:  # another thread's or an earlier import
                module = importlib.import_module(self.__name__)
            sites, self.__sites = self.__sites, []
        for where, name, forward in sites:
            # only objects the package has now: one it would import on request (scipy.sparse
            # imports its submodule csgraph so) is imported on the forward's first use, not
            # here, in the middle of the package's import, where it could close a cycle
            if getattr(where, name, None) is forward and forward._name in vars(module):
                setattr(where, name, vars(module)[forward._name])
        # names bound to the stand-in (``from scipy import sparse`` while it was deferred)
        # reach the package through it, from now on without the import machinery
        self.__module = module
        return module

    def __getattr__(self, attr: str):
        if attr.startswith("_Deferred") or attr == "__path__":
            # own attributes not set yet; no __path__: not a package (as the real module),
            # which the import statement asks before ``from module import name``
            raise AttributeError(attr)
        if attr in self.__names:
            return Forward(self, attr)
        return getattr(self._stand_in_load(), attr)

    def _stand_in_imported(self, package: str) -> None:
        """``package`` (the library) is imported: hand out no more forwards, and find
        where it bound them."""
        if not self.__names:
            return
        self.__names.clear()
        # a copy first: another thread may be importing something meanwhile
        loaded = list(sys.modules.items())
        for module in [m for k, m in loaded if k.split(".")[0] == package]:
            for name, value in list(vars(module).items()):
                if isinstance(value, Forward) and value._owner is self:
                    self.__sites.append((module, name, value))


class _Reimport(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Hands the import system modules imported already, as if it imported them now: a
    package's submodules that were imported while a stand-in held the package's place,
    when the real package loads (its ``__init__`` imports them again and may use the name
    the import binds: asyncio's reads ``coroutines.__all__``)."""

    def __init__(self, modules: dict[str, types.ModuleType]) -> None:
        self._modules = modules
        self._specs = {name: m.__spec__ for name, m in modules.items()}

    def find_spec(self, name, path=None, target=None):
        module = self._modules.get(name)
        if module is None:
            return None
        return importlib.util.spec_from_loader(name, self,
                                               is_package=hasattr(module, "__path__"))

    def create_module(self, spec) -> types.ModuleType:
        return self._modules[spec.name]

    def exec_module(self, module: types.ModuleType) -> None:
        module.__spec__ = self._specs[module.__name__]  # its own again, not this loader's


def _import_real(name: str) -> types.ModuleType:
    """Import package ``name`` for real in place of its stand-in, after its package if
    that is deferred too (as a usual import would). Its submodules imported under the
    stand-in are handed to the real package's import (:class:`_Reimport`), so that they
    are its submodules as after a usual import."""
    parent = name.rpartition(".")[0]
    if isinstance(sys.modules.get(parent), Deferred):
        sys.modules[parent]._stand_in_load()  # a package imports before its submodules
    if sys.modules.get(name) is not None and not isinstance(sys.modules[name], Deferred):
        return sys.modules[name]  # the package's import imported it
    prefix = name + "."
    children = {k: m for k, m in list(sys.modules.items())
                if k.startswith(prefix) and "." not in k[len(prefix):]
                and isinstance(m, types.ModuleType) and not isinstance(m, Deferred)}
    finder = _Reimport(children)
    sys.modules.pop(name, None)
    for child in children:
        sys.modules.pop(child, None)
    sys.meta_path.insert(0, finder)
    try:
        module = importlib.import_module(name)
    finally:
        sys.meta_path.remove(finder)
        for child, sub in children.items():  # those the package's import did not import
            sys.modules.setdefault(child, sub)
    for child, sub in children.items():
        if child.removeprefix(prefix) not in vars(module):
            setattr(module, child.removeprefix(prefix), sub)
    return module


def defer(name: str, names: tuple[str, ...] = ()) -> Deferred | None:
    """Put a :class:`Deferred` stand-in for ``name`` in ``sys.modules`` and, for a
    submodule, as its package's attribute (numpy's ``__getattr__`` imports
    ``numpy.f2py`` by ``import numpy.f2py as f2py``, which reads that attribute); None
    where the module is absent or already imported (nothing changes then)."""
    if name in sys.modules:
        return None
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    stand_in = Deferred(spec, names)
    sys.modules[name] = stand_in
    parent, _, child = name.rpartition(".")
    if parent and child not in vars(sys.modules[parent]):
        setattr(sys.modules[parent], child, stand_in)
    return stand_in


def import_deferring(name: str, deferred: Mapping[str, tuple[str, ...]]) -> types.ModuleType:
    """Import module ``name`` with stand-ins for the modules ``deferred`` (module → the
    names ``name`` binds from it at import time, handed out as forwards; a submodule
    after its package); afterwards the stand-ins hand out no more forwards. Returns the
    module."""
    stand_ins = [s for s in (defer(n, names) for n, names in deferred.items())
                 if s is not None]
    try:
        return importlib.import_module(name)
    finally:
        for stand_in in stand_ins:
            stand_in._stand_in_imported(name.split(".")[0])
