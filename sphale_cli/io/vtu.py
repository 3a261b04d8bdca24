"""ParaView output: one ``snapshot_NNNNNN.vtu`` per snapshot plus a ``run.pvd`` time series.

ParaView wants 3D points and 3-component vectors, so 1D/2D data is zero-padded; each
particle is a "vertex" cell so the points render without a Glyph filter. run.pvd is
rewritten after every snapshot, so an interrupted run still opens as a valid series.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np

from .run_directory import RUN_PVD, write_text_atomic


def snapshot_file_name(index: int) -> str:
    return f"snapshot_{index:06d}.vtu"


def _pad_columns(values: np.ndarray, width: int = 3) -> np.ndarray:
    """Append zero columns up to ``width``, keeping the dtype."""
    padded = np.zeros((values.shape[0], width), dtype=values.dtype)
    padded[:, : values.shape[1]] = values
    return padded


def _point_array(name: str, values: np.ndarray, n: int, dim: int) -> np.ndarray:
    """One field as VTU wants it: D-component vectors padded to 3, bools as uint8 (VTU has no bool)."""
    array = np.asarray(values)
    if array.shape[:1] != (n,):
        raise ValueError(f"point field '{name}' has shape {array.shape}, expected {n} rows")
    if array.dtype == np.bool_:
        array = array.astype(np.uint8)
    if array.ndim == 2 and array.shape[1] == dim and dim < 3:
        array = _pad_columns(array)
    return array


def pvd_text(entries: list[tuple[float, str]]) -> str:
    """A VTK Collection listing (time, relative file name) pairs; times written with repr."""
    root = ET.Element(
        "VTKFile", type="Collection", version="0.1", byte_order="LittleEndian"
    )
    collection = ET.SubElement(root, "Collection")
    for time, file_name in entries:
        ET.SubElement(
            collection, "DataSet", timestep=repr(float(time)), group="", part="0", file=file_name
        )
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


class VtuSeriesWriter:
    """Writes VTU snapshots into ``directory`` and keeps its run.pvd up to date."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self._times: dict[int, float] = {}

    def write(
        self,
        index: int,
        time: float,
        positions: np.ndarray,
        point_data: dict[str, np.ndarray],
    ) -> Path:
        """Write snapshot ``index`` and rewrite run.pvd; returns the .vtu path."""
        points = np.asarray(positions, dtype=np.float64)
        if points.ndim != 2 or not 1 <= points.shape[1] <= 3:
            raise ValueError(f"positions must be N x D with D in 1..3, got shape {points.shape}")
        n, dim = points.shape
        mesh = meshio.Mesh(
            points=_pad_columns(points),
            cells=[("vertex", np.arange(n, dtype=np.int64).reshape(n, 1))],
            point_data={k: _point_array(k, v, n, dim) for k, v in point_data.items()},
        )
        path = self.directory / snapshot_file_name(index)
        meshio.write(path, mesh, file_format="vtu", binary=True, compression="zlib")
        self._times[index] = float(time)
        self._write_pvd()
        return path

    def _write_pvd(self) -> None:
        entries = [(self._times[i], snapshot_file_name(i)) for i in sorted(self._times)]
        write_text_atomic(self.directory / RUN_PVD, pvd_text(entries))
