"""Where numba keeps gsph's compiled kernels: one directory per version of
the package's sources.

Why: numba checks a cached kernel against its own file only (that file's
modification time and size). A kernel that calls or inlines functions of
other modules, as every pair loop here does (the kernels and per-point
terms of ``gsph.generated``, the MLS row of ``gsph.generated.mls2`` and ``mls3`` inside the nodal pass), stays
cached when only those modules change: after an edit or a ``git pull`` a
run, or the tests, would use the old code without a word. With the cache
keyed by a hash of all of gsph's sources, any change compiles the kernels
afresh once.

The directory is ``<base>/gsph-kernels/<hash>``, ``<base>`` being
``NUMBA_CACHE_DIR`` where set, else ``$XDG_CACHE_HOME`` or ``~/.cache``. The
eight most recently used versions are kept, older ones removed. Where the
directory cannot be written numba falls back to its own locations.
"""
from __future__ import annotations

import hashlib
import os
import shutil

KEEP = 8


def source_key(package_dir: str) -> str:
    """A hash of the names and contents of the ``.py`` files of the package
    directory and of its ``generated`` modules (sorted), the version the
    compiled kernels belong to."""
    h = hashlib.sha1()
    for sub in ("", "generated"):
        folder = os.path.join(package_dir, sub)
        if not os.path.isdir(folder):
            continue
        for name in sorted(os.listdir(folder)):
            if name.endswith(".py"):
                h.update(os.path.join(sub, name).encode())
                with open(os.path.join(folder, name), "rb") as f:
                    h.update(f.read())
    return h.hexdigest()[:16]


def cache_root() -> str:
    base = (os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME")
            or os.path.expanduser("~/.cache"))
    return os.path.join(base, "gsph-kernels")


def use_source_keyed_cache(package_dir: str | None = None) -> str | None:
    """Point numba's cache at this version's directory (before any kernel is
    defined: the locations are fixed when a kernel is decorated); returns it,
    or None where it cannot be made."""
    from numba.core import config

    package_dir = package_dir or os.path.dirname(os.path.abspath(__file__))
    root = cache_root()
    path = os.path.join(root, source_key(package_dir))
    try:
        os.makedirs(path, exist_ok=True)
        os.utime(path)          # used now: the pruning keeps it
    except OSError:
        return None
    config.CACHE_DIR = path
    _prune(root, keep=KEEP)
    return path


def _prune(root: str, keep: int) -> None:
    """Remove all but the ``keep`` most recently used versions."""
    try:
        entries = [os.path.join(root, d) for d in os.listdir(root)]
        entries = sorted((e for e in entries if os.path.isdir(e)),
                         key=os.path.getmtime, reverse=True)
    except OSError:
        return
    for old in entries[keep:]:
        shutil.rmtree(old, ignore_errors=True)
