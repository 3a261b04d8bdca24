"""Numerical kernels: numpy and numba only, no configuration, no files, no printing.

Numba's on-disk cache checks only the timestamp of the file that defines a function,
not of the functions it inlines from other files, so an edited flux could keep running
from a stale compiled rates kernel. The cache directory is therefore keyed by a hash of
this package's sources: any change to any numerics file starts a fresh cache.
"""
import hashlib
import os
from pathlib import Path

import numba


def _source_keyed_cache_dir() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return  # the user chose a cache location
    sources = sorted(Path(__file__).parent.glob("*.py"))
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(root / "sphale" / "numba" / digest)


_source_keyed_cache_dir()
