"""Numba's on-disk cache of the kernels, kept fresh across the package's modules.

Numba checks a cached function against the one source file that defines it: a change in
another file goes unnoticed (a limitation its caching notes state), and a global constant is
frozen into the cached code. The kernels inline functions and constants from the package's
other modules (``scalar`` calls ``contact``, ``rk`` and ``spall``, and they all read the
``params`` constants), so a change to ``contact.py`` alone would leave ``scalar.py``'s cached
kernel running the old right-hand side. :func:`register` makes the freshness stamp of every
cache entry of the package a digest of all its modules, so a change to any of them recompiles
every kernel. The package registers before any of its kernels is defined.

This extends numba's cache locators (``numba.core.caching``, not a documented interface): each
locator numba would try is preceded by a subclass that only takes the package's functions and
stamps them with the digest; where they are stored does not change. With
``NUMBA_CACHE_LOCATOR_CLASSES`` set numba uses the locators it names instead, without this.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import caching

PACKAGE_DIR = Path(__file__).resolve().parent
"""The folder of the kernels package."""


def sources_digest(folder: Path = PACKAGE_DIR) -> str:
    """SHA-256 (hex) of the names and contents of the modules (``*.py``) in ``folder``."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        digest.update(path.name.encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _package_locator(base: type, digest: str) -> type:
    """A subclass of the locator ``base`` for the package's functions alone, stamped ``digest``."""

    class PackageLocator(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            if Path(py_file).resolve().parent != PACKAGE_DIR:
                return None  # not a kernel: numba's own locators take it
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return digest

    PackageLocator.__name__ = PackageLocator.__qualname__ = f"Kernels{base.__name__}"
    PackageLocator.package_digest = digest
    return PackageLocator


def register() -> None:
    """Put the package's locators before numba's own (once per process)."""
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # its older name
    locators = impl._locator_classes
    if any(hasattr(cls, "package_digest") for cls in locators):
        return
    digest = sources_digest()
    locators[:0] = [_package_locator(cls, digest) for cls in list(locators)]
