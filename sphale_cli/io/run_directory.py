"""The run's output directory: create it, refuse to clobber a previous run, write files atomically.

A run directory may also hold the user's own files (notes, plots, the case file itself),
so ``--overwrite`` deletes only files sphale itself writes, matched by name.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

RUN_H5 = "run.h5"
RUN_PVD = "run.pvd"
LOG = "log.jsonl"
SUMMARY = "summary.json"

# Glob patterns (top level only) of every file a sphale run or post-processing step writes.
OUTPUT_PATTERNS: tuple[str, ...] = (
    RUN_H5,
    RUN_PVD,
    "snapshot_*.vtu",
    LOG,
    SUMMARY,
    "compare*.json",
    "*.png",
)


class RunDirectoryExists(FileExistsError):
    """The output directory already holds a sphale run and overwriting was not asked for."""

    def __init__(self, directory: Path):
        self.directory = directory
        super().__init__(
            f"output directory '{directory}' already contains sphale output; "
            "pass --overwrite to replace it or choose another output.directory"
        )


def find_outputs(directory: Path) -> list[Path]:
    """The sphale output files directly inside ``directory`` (files only, sorted)."""
    found = {p for pattern in OUTPUT_PATTERNS for p in directory.glob(pattern) if p.is_file()}
    return sorted(found)


def prepare_run_directory(path: str | Path, overwrite: bool) -> Path:
    """Create ``path`` (with parents) for a new run and return it.

    Raises ``RunDirectoryExists`` when it already holds sphale output, unless ``overwrite``,
    in which case only those output files are deleted so stale snapshots cannot be mixed
    with the new run's; anything else in the directory is left alone.
    """
    directory = Path(path)
    directory.mkdir(parents=True, exist_ok=True)
    outputs = find_outputs(directory)
    if outputs and not overwrite:
        raise RunDirectoryExists(directory)
    for output in outputs:
        output.unlink()
    return directory


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and ``os.replace``.

    A reader (ParaView polling run.pvd, a user opening summary.json) then sees either the
    old or the new complete file, never a half-written one, even if the run is killed.
    """
    target = Path(path)
    fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
