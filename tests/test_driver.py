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


def test_sigterm_writes_a_final_snapshot_and_exits_143(tmp_path):
    """A batch scheduler stops a job with SIGTERM: the run must end like Ctrl-C, with its last state kept."""
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    run_dir = tmp_path / "run"
    # R1 run far past its end time only to keep a process busy: its waves reach the free ends, where the energy
    # guard would stop it at t = 2.6e-5 s, as it should
    command = [sys.executable, "-m", "sphale_cli", "run", "cases/riemann_r1.toml", "-q", "--threads", "1",
               "--set", "time.end=1.0", "--set", "output.every=1.0", "--set", "output.log_every=1",
               "--set", "time.energy_guard=false", "--set", f'output.directory="{run_dir}"']
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    log = run_dir / "log.jsonl"
    deadline = time.monotonic() + 240.0
    while time.monotonic() < deadline and process.poll() is None:
        if log.exists() and sum(1 for _ in log.open()) >= 3:
            break
        time.sleep(0.2)
    assert process.poll() is None, process.stdout.read().decode()
    os.kill(process.pid, signal.SIGTERM)
    assert process.wait(timeout=120) == 143
    summary = read_summary(run_dir / "summary.json")
    assert summary["status"] == "terminated"
    run = read_run(run_dir / "run.h5")
    assert run.final.step == summary["steps"] > 0 and 0.0 < run.final.time < 1.0
    last = json.loads(log.read_text().splitlines()[-1])
    assert last["event"] == "terminated"
