"""Numba on-disk cache keyed by the kernel sources.

Numba invalidates a cached function only when its own file changes, not when a jitted
function it calls from another module does: after an edit of `hypoplastic.py` the cached
integrators would silently run the old law. The cache directory is therefore keyed by a
hash of all kernel sources, so any edit starts a fresh cache. An explicit
``NUMBA_CACHE_DIR`` set by the user is respected.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

KERNEL_SOURCES = ("parameters.py", "hypoplastic.py", "integrators.py")


def configure_cache() -> Path | None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for name in KERNEL_SOURCES:
        digest.update((here / name).read_bytes())
    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    path = root / "soilbag_fenicsx" / f"numba-{digest.hexdigest()[:16]}"
    numba.config.CACHE_DIR = str(path)
    return path
