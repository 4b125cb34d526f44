"""numba's cache is keyed by the package source: an edit anywhere gives a fresh cache, so a
kernel calling an edited kernel in another module never runs stale code."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

import marine_ftc
from marine_ftc import _numba_cache


def test_digest_changes_with_any_source_byte(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(_numba_cache.PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    before = _numba_cache.source_digest(pkg)
    assert _numba_cache.source_digest(pkg) == before  # deterministic
    target = pkg / "controllers" / "observer.py"  # a callee of the PEFC kernel
    target.write_text(target.read_text() + "\n# an edit\n")
    assert _numba_cache.source_digest(pkg) != before


def test_numba_caches_into_the_directory_of_this_source():
    if marine_ftc.NUMBA_CACHE is None:
        pytest.skip("NUMBA_CACHE_DIR was set by the user: their cache directory wins (documented)")
    assert marine_ftc.NUMBA_CACHE.name == _numba_cache.source_digest()
    code = "import marine_ftc, numba; print(numba.config.CACHE_DIR)"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True, timeout=120).stdout.strip()
    assert out == str(marine_ftc.NUMBA_CACHE)


def test_a_cache_root_set_by_the_user_is_honoured(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["MARINE_FTC_CACHE"] = str(tmp_path)
    code = "import marine_ftc, numba; print(numba.config.CACHE_DIR)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True, timeout=120).stdout.strip()
    assert out.startswith(str(tmp_path / "numba"))
