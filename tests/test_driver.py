"""Run-loop behaviour: interruption, output cadence, step limit."""
import pytest
from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.driver import EXIT_INTERRUPTED, EXIT_MAX_STEPS, SilentReporter, run_simulation
from sphale_cli.io import read_run, read_summary


class InterruptAt(SilentReporter):
    def __init__(self, step):
        self.step = step

    def progress(self, p):
        if p.step == self.step:
            raise KeyboardInterrupt


def test_ctrl_c_writes_a_final_snapshot(tmp_path):
    case = load_case("cases/riemann_r1.toml")
    result = run_simulation(assemble(case), tmp_path / "run", case_to_toml(case), reporter=InterruptAt(7))
    assert result.exit_code == EXIT_INTERRUPTED and result.status == "interrupted"
    run = read_run(tmp_path / "run" / "run.h5")
    assert run.final.step == 7 and 0.0 < run.final.time < case.time.end
    assert read_summary(tmp_path / "run" / "summary.json")["status"] == "interrupted"


def test_snapshots_fall_exactly_on_output_times(tmp_path):
    case = load_case("cases/riemann_r1_eulerian.toml", ["output.every=2.5e-6"])
    run_simulation(assemble(case), tmp_path / "run", case_to_toml(case))
    times = [s.time for s in read_run(tmp_path / "run" / "run.h5").snapshots]
    assert times == pytest.approx([0.0, 2.5e-6, 5e-6, 7.5e-6, 1e-5], rel=1e-12, abs=0.0)


def test_max_steps_stops_with_its_own_exit_code(tmp_path):
    case = load_case("cases/riemann_r1.toml", ["time.max_steps=3"])
    result = run_simulation(assemble(case), tmp_path / "run", case_to_toml(case))
    assert result.exit_code == EXIT_MAX_STEPS and result.summary["steps"] == 3
