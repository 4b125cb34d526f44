"""Where numba caches the package's compiled kernels: one directory per version of the source.

numba invalidates a cached kernel when *its own* file changes, not when a kernel it calls in
another module does, so an edit to, say, the observer left the PEFC kernel running stale code
until someone deleted ``__pycache__/*.nbi``. Here the cache directory is keyed by a digest of
every source file of the package (and the numba and Python versions): any edit starts a fresh
cache, and no cache is ever stale. Directories unused for :data:`KEEP_DAYS` are removed.

``NUMBA_CACHE_DIR`` set by the user wins (then stale caches are the user's to manage);
``MARINE_FTC_CACHE`` moves the root (default ``$XDG_CACHE_HOME/marine-ftc`` or
``~/.cache/marine-ftc``).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
KEEP_DAYS = 3.0


def source_digest(root: Path = PACKAGE) -> str:
    """A digest of every ``.py`` file under ``root`` (paths and contents) and the toolchain."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    try:
        h.update(version("numba").encode())
    except PackageNotFoundError:
        pass
    h.update(sys.version.encode())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    if os.environ.get("MARINE_FTC_CACHE"):
        return Path(os.environ["MARINE_FTC_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "marine-ftc"


def _prune(numba_root: Path, keep: Path) -> None:
    cutoff = time.time() - KEEP_DAYS * 86400
    for d in numba_root.iterdir():
        with contextlib.suppress(OSError):
            if d != keep and d.is_dir() and d.stat().st_mtime < cutoff:
                shutil.rmtree(d, ignore_errors=True)


def configure() -> Path | None:
    """Point numba's cache at this source version's directory (before any kernel is defined).
    Returns the directory, or None when the user chose one or none can be created."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    numba_root = cache_root() / "numba"
    path = numba_root / source_digest()
    try:
        path.mkdir(parents=True, exist_ok=True)
        os.utime(path)
        _prune(numba_root, path)
    except OSError:  # a read-only home: numba falls back to its own locations
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before us: its config has already read the environment
        numba.config.CACHE_DIR = str(path)
    return path
