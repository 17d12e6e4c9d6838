"""Where numba keeps the droplet's compiled kernels on disk, and when it recompiles them.

Every compiled function of :mod:`sph` and :mod:`sph.axisymmetric` is ``@njit(cache=True)``:
numba writes its machine code to an index (``.nbi``) and data (``.nbc``) file and a new process
loads it instead of compiling. numba checks a cached function against the stamp
(modification time and size) of the one file that defines it, so a cached pass would outlive
an edit of a kernel it calls from another file (``kernel.py``, ``eos.py``). The locators here
give every function defined in this package the stamp of all the package's ``.py`` files
instead: an edit anywhere in ``sph/`` recompiles all of it, and nothing else does.

The cache directory is chosen as numba chooses it, the first writable of: ``NUMBA_CACHE_DIR``
if set; ``__pycache__`` beside the source; numba's user-wide directory
(``~/.cache/numba``). Where none is writable numba itself refuses to define a cached function
(``RuntimeError`` at import); the last resort here is a temporary directory of the process,
removed at exit (every process then compiles, as without a cache).

Every numba module of the package imports this one before its first ``@njit``: the locator
is chosen when a function is decorated. The classes extend numba's own locators
(``numba.core.caching``, the same in numba 0.56 and 0.61); if a numba release renames them,
numba's per-file stamps apply and a warning says so.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path

from numba.core import caching

__all__ = ["package_stamp", "PACKAGE_LOCATORS"]

_PACKAGE = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def package_stamp() -> tuple[tuple[str, float, int], ...]:
    """(path, modification time, size) of every ``.py`` file of the package, sorted by path.

    Read once per process: the modules are imported from these files.
    """
    files = sorted(_PACKAGE.rglob("*.py"))
    return tuple(
        (str(f.relative_to(_PACKAGE)), st.st_mtime, st.st_size) for f in files for st in [f.stat()]
    )


def _in_package(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE)
    except ValueError:
        return False
    return True


@lru_cache(maxsize=1)
def _temporary_dir() -> str:
    path = tempfile.mkdtemp(prefix="sph-numba-cache-")
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


PACKAGE_LOCATORS: list[type] = []

try:
    _BASES = (
        caching._UserProvidedCacheLocator,
        caching._InTreeCacheLocator,
        caching._UserWideCacheLocator,
    )
    _REGISTRY = caching.CacheImpl._locator_classes
except AttributeError:  # pragma: no cover - a numba release without these internals
    warnings.warn(
        "sph: numba's cache locators are not where numba 0.56-0.61 has them; a cached kernel "
        "is checked against its own file only (clear sph/__pycache__ after editing sph/)",
        stacklevel=1,
    )
else:

    class _PackageStamp:
        """Mixin: functions of this package only, stamped with the whole package's files."""

        def get_source_stamp(self):
            return package_stamp()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _in_package(py_file):
                return None
            return super().from_function(py_func, py_file)

    class _UserProvided(_PackageStamp, _BASES[0]):
        """``NUMBA_CACHE_DIR``, if set and writable."""

    class _InTree(_PackageStamp, _BASES[1]):
        """``__pycache__`` beside the source, if writable."""

    class _UserWide(_PackageStamp, _BASES[2]):
        """numba's user-wide cache directory, if writable."""

    class _Temporary(_PackageStamp, _BASES[1]):
        """A temporary directory of this process (the last resort)."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = _temporary_dir()

    PACKAGE_LOCATORS[:] = [_UserProvided, _InTree, _UserWide, _Temporary]
    if not any(cls in _REGISTRY for cls in PACKAGE_LOCATORS):
        _REGISTRY[:0] = PACKAGE_LOCATORS
