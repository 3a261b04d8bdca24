"""Runs that several test files judge: made once per session."""
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.compare import load_run
from sphale_cli.driver import run_simulation


def _couette_steady(directory, name, *overrides):
    """cases/ci/couette_re10.toml run to its steady state (at most t = 40 s): the result and the final fields."""
    case = load_case("cases/ci/couette_re10.toml", ["time.end=40.0", "output.every=40.0", 'output.formats=["hdf5"]',
                                                     *overrides])
    result = run_simulation(assemble(case), directory / name, case_to_toml(case))
    assert result.status == "steady", result.message
    return result, load_run(result.run_dir).fields


@pytest.fixture(scope="session")
def couette_steady():
    return _couette_steady


@pytest.fixture(scope="session")
def plain_couette(tmp_path_factory):
    """The Couette start-up stepped plainly to steady: 4,123 steps (t = 15.0 s) when measured."""
    return _couette_steady(tmp_path_factory.mktemp("couette"), "plain")
