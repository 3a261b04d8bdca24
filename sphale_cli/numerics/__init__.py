"""Numerical kernels: numpy and numba only, no configuration, no files, no printing.

Numba's on-disk cache checks only the timestamp of the file that defines a function,
not of the functions it inlines from other files, so an edited flux could keep running
from a stale compiled rates kernel. The cache directory is therefore keyed by a hash of
this package's sources: any change to any numerics file starts a fresh cache.

GNU OpenMP threads spin between parallel regions by default; when another process
shares the cores (two runs, a test suite beside a run) the spinning threads starve the
workers and a step can take ten times longer than on one thread. Passive waiting keeps
the parallel kernels at least as fast as one thread under contention. Its price is the
wake-up: on the 2-core machine a parallel loop costs about 0.1 ms to launch against
2-8 us with spinning threads, which is why the fast path forms the viscous rows in its rates pass
and the ghost loops run serially. Measured on whole steps (Taylor-Green dx = 1/100 and the
100 x 100 cavity, medians of 8 paired rounds), spinning (OMP_WAIT_POLICY=active) took
0.95 and 1.02 of the passive step time on an idle machine, and a bounded spin
(GOMP_SPINCOUNT=300000, libgomp's own default) 1.5 to 6 times longer with two runs
sharing the cores. Set OMP_WAIT_POLICY (or GOMP_SPINCOUNT) yourself to override. A bounded spin
of 1,000 or 10,000 spins did no better: 0.95 to 1.01 of the step idle at 10,000 particles (down
to 0.73 at 2,500), but 1.08 to 3.5 times longer with two runs sharing the cores.

Inside a parallel kernel numba turns whole-array operations (np.zeros, np.ones, a.min(), array
arithmetic) into parallel loops of their own, each with that wake-up, and its parallel min() drops
NaNs. So the per-stage kernels clear their outputs and take their minima inside their
own loops, or in a plain serial loop.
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
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
