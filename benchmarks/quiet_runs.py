"""A case run for a benchmark: one snapshot at the end, HDF5 only, into a directory of the caller's."""
from __future__ import annotations

from pathlib import Path

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.driver import RunResult, run_simulation

QUIET = ["output.every=1000.0", 'output.formats=["hdf5"]']


def run_quietly(case_file: str, overrides: list[str], directory: Path) -> RunResult:
    case = load_case(case_file, overrides + QUIET)
    return run_simulation(assemble(case), directory, case_to_toml(case))
