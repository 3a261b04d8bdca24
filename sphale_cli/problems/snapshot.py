"""A start from an earlier run's snapshot: resumed as it was, or mapped onto a new layout."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io import RUN_H5, read_snapshot, read_snapshot_times
from ..io.hdf5 import snapshot_position
from ..mls_sampling import mls_interpolate


CARRIED = ("lagged_velocity_hessian",)  # snapshot datasets of the integrator's carried state


class SnapshotError(ValueError):
    """The snapshot cannot start this case; the message names what does not fit."""


@dataclass
class SnapshotStart:
    x: np.ndarray
    V: np.ndarray
    rho: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray | None
    time: float        # the clock the run starts from
    source: str        # "<run.h5> snapshot <n> (t = ...)", for the log
    carried: dict      # the integrator's own carried state (resume only; Integrator.carried_state)


def run_file(run: str) -> Path:
    """initial.run names a run directory or its run.h5: the run file either way."""
    path = Path(run)
    return path / RUN_H5 if path.is_dir() else path


def start_time(run: str, index: int, mode: str) -> float | None:
    """The clock a snapshot start begins at, from the run file's attributes alone: 0 for mode = 'map', the
    snapshot's time for 'resume'; None where the run file or the snapshot is not there (yet)."""
    path = run_file(run)
    try:
        times = read_snapshot_times(path)
        resumed = times[snapshot_position(len(times), index, path)][1]
    except (OSError, ValueError, IndexError, KeyError):
        return None
    return resumed if mode == "resume" else 0.0


def snapshot_start(run: str, index: int, mode: str, x: np.ndarray, V: np.ndarray,
                   with_pressure: bool) -> SnapshotStart:
    """resume: the snapshot's particles and fields, its clock. map: the layout (x, V), fields by quadratic MLS
    from the snapshot's particles (support 2h = 2.6 of its spacing, as for the cavity's centrelines), clock 0."""
    path = run_file(run)
    if not path.is_file():
        raise SnapshotError(f"initial.run = {run!r}: no run file at {path}")
    try:
        snap = read_snapshot(path, index)
    except (IndexError, ValueError) as error:
        raise SnapshotError(f"initial.index = {index}: {error}") from None
    f = snap.fields
    dim = x.shape[1]
    if f["position"].shape[1] != dim:
        raise SnapshotError(f"initial.run = {run!r} is a {f['position'].shape[1]}D run; this case is {dim}D")
    if with_pressure and "internal_energy" not in f:
        raise SnapshotError(f"initial.run = {run!r} solved no energy equation (a Tait run): its pressure does not "
                            "make a stiffened-gas state")
    source = f"{path} snapshot {snap.index} (t = {snap.time:.6g}, step {snap.step})"
    pressure = f["pressure"].astype(float) if with_pressure else None
    if mode == "resume":
        if f["position"].shape[0] != x.shape[0]:
            raise SnapshotError(f"initial.mode = 'resume': the snapshot holds {f['position'].shape[0]} particles, "
                                f"the [particles] layout {x.shape[0]}; use mode = 'map' to change the layout")
        carried = {name: f[name] for name in CARRIED if name in f}
        return SnapshotStart(f["position"].astype(float), f["volume"].astype(float), f["density"].astype(float),
                             f["velocity"].astype(float).reshape(-1, dim), pressure, snap.time, source, carried)
    spacing = float(np.mean(f["volume"])) ** (1.0 / dim)
    columns = [f["density"][:, None], f["velocity"].reshape(-1, dim)] + ([f["pressure"][:, None]] if with_pressure
                                                                        else [])
    mapped = mls_interpolate(x, f["position"], np.hstack(columns), 1.3 * spacing)
    if np.isnan(mapped).any():
        far = int(np.flatnonzero(np.isnan(mapped).any(axis=1))[0])
        raise SnapshotError(f"initial.mode = 'map': particle {far} at {x[far].tolist()} lies too far from the "
                            f"snapshot's particles for an MLS fit (does the layout cover another domain?)")
    return SnapshotStart(x, V, mapped[:, 0], mapped[:, 1:1 + dim], mapped[:, 1 + dim] if with_pressure else None,
                         0.0, source, {})
