"""The command line as a user and a CI script see it: exit codes, messages, files."""
import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sphale_cli.cli import app

CASES = sorted(str(p) for p in Path("cases").glob("**/*.toml"))
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.mark.parametrize("case", CASES)
def test_every_shipped_case_validates(case):
    result = invoke("validate", case)
    assert result.exit_code == 0, result.output
    assert "valid" in result.output


@pytest.mark.parametrize("override, field", [
    ("initial.left.density=-1.0", "initial.left.density"),
    ("eos.gamma=1.0", "eos.gamma"),
    ("time.cfl=1.5", "time.cfl"),
    ("initial.left.pressure=1e5", "initial.left.pressure"),
    ("eos.gama=7", "eos.gama"),
    ("frame.kind=sideways", "frame.kind"),
])
def test_malformed_case_exits_2_naming_the_field(override, field):
    result = invoke("validate", "cases/riemann_r1.toml", "--set", override)
    assert result.exit_code == 2
    assert field in result.output
    assert "Traceback" not in result.output


def test_missing_case_file_exits_2():
    result = invoke("validate", "cases/no_such_case.toml")
    assert result.exit_code == 2 and "cannot read" in result.output


def test_run_then_compare(tmp_path):
    out = tmp_path / "r1"
    result = invoke("run", "cases/riemann_r1.toml", "--set", f"output.directory={out}", "--set", "output.every=5e-6",
                    "-q")
    assert result.exit_code == 0, result.output
    for name in ("run.h5", "run.pvd", "snapshot_000000.vtu", "snapshot_000002.vtu", "log.jsonl", "summary.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["snapshots"] == 3 and summary["status"] == "completed"
    assert set(summary["wall_seconds"]) >= {"compile", "solve", "output", "total"}

    result = invoke("compare", out)
    assert result.exit_code == 0, result.output
    assert "pressure" in result.output and "particle-steps/s" in result.output

    result = invoke("compare", out, "--json", "--plot")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["errors"]["pressure"]["L1"] < 1.6e-2
    assert (out / "compare.png").stat().st_size > 10_000

    result = invoke("compare", out, "--max-error", "pressure=1e-6")
    assert result.exit_code == 1 and "exceeds" in result.output
    result = invoke("compare", out, "--max-error", "pressure.Linf=1.0", "--max-error", "density=0.05")
    assert result.exit_code == 0, result.output

    # an earlier snapshot, e.g. of a run still going: its own time, and a larger error at the half-way
    # state is not asked for, only that it is that state's comparison
    middle = json.loads(invoke("compare", out, "--snapshot", "1", "--json").output)
    assert middle["time"] == pytest.approx(5e-6, rel=1e-9) and middle["errors"]["pressure"]["L1"] > 0
    assert json.loads(invoke("compare", out, "--snapshot", "-1", "--json").output)["time"] == report["time"]
    result = invoke("compare", out, "--snapshot", "3")
    assert result.exit_code == 2 and "snapshots 0..2" in " ".join(result.output.split())
    result = invoke("compare", out, "--max-error", "pressure=abc")
    assert result.exit_code == 2


def test_existing_run_is_not_overwritten(tmp_path):
    out = tmp_path / "r1"
    args = ("run", "cases/riemann_r1.toml", "--set", f"output.directory={out}", "-q")
    assert invoke(*args).exit_code == 0
    before = (out / "run.h5").stat().st_mtime_ns
    result = invoke(*args)
    assert result.exit_code == 2 and "--overwrite" in result.output
    assert (out / "run.h5").stat().st_mtime_ns == before
    assert invoke(*args, "--overwrite").exit_code == 0


def test_unstable_run_exits_3_and_keeps_last_good_snapshot(tmp_path):
    out = tmp_path / "r2"
    result = invoke("run", "cases/riemann_r2.toml", "--set", "mood.enabled=false", "--set",
                    f"output.directory={out}", "-q")
    assert result.exit_code == 3
    assert "step 1" in result.output and "particle" in result.output
    assert (out / "run.h5").is_file()


def test_compare_of_a_missing_run_exits_2(tmp_path):
    result = invoke("compare", tmp_path)
    assert result.exit_code == 2 and "run.h5" in result.output


def test_reproduce_writes_a_report_with_figures_and_costs(tmp_path):
    from sphale_cli.reproduce import main
    report = tmp_path / "docs" / "validation.md"
    assert main(["--only", "riemann_r1", "--runs", str(tmp_path / "runs"), "--report", str(report)]) == 0
    text = report.read_text()
    assert "## riemann_r1" in text and "particle-steps/s" in text and "L1" in text
    assert "Not in this report" in text and "cavity_re1000" in text  # a partial report says what it lacks
    assert (tmp_path / "docs" / "validation" / "riemann_r1.png").stat().st_size > 10_000


def test_reproduce_reuse_compares_a_finished_run_again_and_reruns_a_changed_case(tmp_path):
    from sphale_cli.reproduce import main
    runs, report = tmp_path / "runs", tmp_path / "validation.md"
    assert main(["--only", "riemann_r1", "--runs", str(runs), "--report", str(report)]) == 0
    h5 = runs / "riemann_r1" / "run.h5"
    made = h5.stat().st_mtime_ns
    first = report.read_text()
    assert main(["--only", "riemann_r1", "--reuse", "--runs", str(runs), "--report", str(report)]) == 0
    assert h5.stat().st_mtime_ns == made and report.read_text() == first  # same run, same report
    # a run of another case in that directory (here: fewer particles) is not the case's run: rerun it
    cases = tmp_path / "cases"
    cases.mkdir()
    text = Path("cases/riemann_r1.toml").read_text()
    (cases / "riemann_r1.toml").write_text(text.replace("count = 100", "count = 60"))
    assert "count = 60" in (cases / "riemann_r1.toml").read_text()
    assert main(["--only", "riemann_r1", "--reuse", "--cases", str(cases), "--runs", str(runs),
                 "--report", str(report)]) == 0
    assert h5.stat().st_mtime_ns != made and "| 60 |" in report.read_text()


def test_reproduce_keep_refreshes_some_cases_and_carries_the_others_over_unchanged(tmp_path):
    from sphale_cli.reproduce import earlier_entries, main
    runs, report = tmp_path / "runs", tmp_path / "validation.md"
    assert main(["--only", "riemann_r1", "riemann_r2", "--runs", str(runs), "--report", str(report)]) == 0
    first = earlier_entries(report.read_text())
    assert list(first) == ["riemann_r1", "riemann_r2"]
    # riemann_r2 rerun with fewer particles, riemann_r1 carried over: its row and section are the old ones
    cases = tmp_path / "cases"
    cases.mkdir()
    text = Path("cases/riemann_r2.toml").read_text()
    assert "count = 200" in text
    (cases / "riemann_r2.toml").write_text(text.replace("count = 200", "count = 100"))
    assert main(["--only", "riemann_r2", "--keep", "--cases", str(cases), "--runs", str(runs),
                 "--report", str(report)]) == 0
    second = report.read_text()
    again = earlier_entries(second)
    assert list(again) == ["riemann_r1", "riemann_r2"]  # the paper's order, whichever ran
    assert again["riemann_r1"] == first["riemann_r1"]
    assert "| riemann_r2 | completed | 100 |" in again["riemann_r2"][0] and again["riemann_r2"] != first["riemann_r2"]
    assert "Carried over unchanged from the previous report (not rerun with it): riemann_r1." in second
    assert "Not in this report" in second and "riemann_r1," not in second.split("Not in this report")[1]
    # without --keep the report holds what this invocation ran, and says what it lacks
    assert main(["--only", "riemann_r2", "--reuse", "--cases", str(cases), "--runs", str(runs),
                 "--report", str(report)]) == 0
    assert list(earlier_entries(report.read_text())) == ["riemann_r2"]


def test_reproduce_stops_at_a_sigterm_and_reports_only_the_cases_done_before_it(tmp_path, monkeypatch):
    import os
    import signal

    from sphale_cli import progress
    from sphale_cli.reproduce import earlier_entries, main

    class StoppedDuringTheSecondCase(progress.RichReporter):
        def progress(self, p):
            if "riemann_r2" in str(self.run_dir):
                os.kill(os.getpid(), signal.SIGTERM)  # a batch scheduler's stop, mid-run
            super().progress(p)

        def start(self, sim, run_dir):
            self.run_dir = run_dir
            super().start(sim, run_dir)

    monkeypatch.setattr(progress, "RichReporter", StoppedDuringTheSecondCase)
    runs, report = tmp_path / "runs", tmp_path / "validation.md"
    assert main(["--only", "riemann_r1", "riemann_r2", "riemann_r1_eulerian", "--runs", str(runs),
                 "--report", str(report)]) == 143
    assert list(earlier_entries(report.read_text())) == ["riemann_r1"]  # not the stopped one, nor the one after
    assert json.loads((runs / "riemann_r2" / "summary.json").read_text())["status"] == "terminated"
    assert not (runs / "riemann_r1_eulerian").exists()


def test_convergence_ladder_reports_orders_costs_and_overlays(tmp_path):
    external = tmp_path / "external.csv"
    external.write_text("label,n,wall_s,error\nfirst-order FV,100,0.01,0.013\nfirst-order FV,200,0.02,0.009\n")
    out = tmp_path / "ladder"
    result = invoke("convergence", "cases/riemann_r1_eulerian.toml", "--vary", "particles.count=50,100",
                    "--metric", "pressure.L1", "--output", out, "--against", external, "-q")
    assert result.exit_code == 0, result.output
    report = json.loads((out / "convergence.json").read_text())
    first, second = report["rungs"]
    assert (first["particles"], second["particles"]) == (50, 100)
    # shocks converge at first order at best (the error is dominated by the smeared discontinuities)
    assert 0.5 < second["observed_order"]["pressure.L1"] < 1.5
    assert second["solve_seconds"] > 0 and second["particle_steps_per_second"] > 0
    assert (out / "convergence.png").stat().st_size > 10_000
    again = tmp_path / "ladder2"
    result = invoke("convergence", "cases/riemann_r1_eulerian.toml", "--vary", "particles.count=50,100",
                    "--set", "scheme.flux=rusanov_low_mach", "--output", again, "--against", out / "convergence.json",
                    "--metric", "pressure.L1", "--json", "-q")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["set"] == ["scheme.flux=rusanov_low_mach"]
    result = invoke("convergence", "cases/riemann_r1_eulerian.toml", "--vary", "particles.count=50", "-q",
                    "--output", tmp_path / "bad")
    assert result.exit_code == 2 and "at least two" in result.output


def test_run_accepts_a_thread_count(tmp_path):
    result = invoke("run", "cases/riemann_r1.toml", "--threads", "1", "--set", f"output.directory={tmp_path / 'r'}", "-q")
    assert result.exit_code == 0, result.output
    assert invoke("run", "cases/riemann_r1.toml", "--threads", "0", "-q").exit_code == 2


def test_reproduce_also_runs_a_case_started_from_another_and_adds_up_both_costs(tmp_path):
    from sphale_cli.reproduce import main
    cases, runs, report = tmp_path / "cases", tmp_path / "runs", tmp_path / "validation.md"
    cases.mkdir()
    text = (Path("cases/ci/cavity_re100.toml").read_text().replace("count = [30, 30]", "count = [12, 12]")
            .replace("end = 60.0", "end = 0.05").replace("every = 5.0", "every = 0.05"))
    (cases / "cavity_re100.toml").write_text(text)
    continued = text.replace('name = "cavity_re100"', 'name = "cavity_re100_continued"').replace(
        'kind = "uniform"\nstate = { density = 1.0, velocity = [0.0, 0.0] }',
        f'kind = "snapshot"\nrun = "{(runs / "cavity_re100").as_posix()}"\nmode = "resume"').replace(
        "end = 0.05", "end = 0.1")
    assert 'kind = "snapshot"' in continued
    (cases / "cavity_re100_continued.toml").write_text(continued)
    assert main(["--only", "cavity_re100", "--also", "cavity_re100_continued", "--cases", str(cases),
                 "--runs", str(runs), "--report", str(report)]) == 0
    first = json.loads((runs / "cavity_re100" / "summary.json").read_text())["wall_seconds"]["solve"]
    second = json.loads((runs / "cavity_re100_continued" / "summary.json").read_text())["wall_seconds"]["solve"]
    section = report.read_text().split("## cavity_re100_continued")[1]
    assert f"Started from a snapshot of `{(runs / 'cavity_re100').as_posix()}`" in section
    assert f"both together {first + second:.0f} s" in section
    assert "t = 0.1 s" in section  # the clock went on from the first run's end


def test_reproduce_also_names_a_missing_case_file(tmp_path):
    from sphale_cli.reproduce import main
    with pytest.raises(SystemExit) as stop:
        main(["--also", "no_such_case", "--runs", str(tmp_path / "runs"), "--report", str(tmp_path / "v.md")])
    assert stop.value.code == 2


def _rendered_report(tmp_path, **extra):
    plot = tmp_path / "p.png"
    plot.write_bytes(b"png")
    (tmp_path / "figures").mkdir(exist_ok=True)
    return {"status": "steady", "particles": 1, "time": 1.0, "reference": "ghia1982", "plot": plot,
            "message": "steady", "errors": {}, "normalisation": "-",
            "cost": {"steps": 1, "solve_seconds": 1.0, "particle_steps_per_second": 1.0}, **extra}


def test_the_validation_report_tabulates_a_channel_runs_wall_slip(tmp_path):
    from sphale_cli.reproduce import render
    report = _rendered_report(tmp_path, wall_slip={"bottom": 1.5e-8, "top": -2.5e-8})
    text = render({"couette_re1000": report}, {}, tmp_path / "figures", tmp_path / "v.md")
    assert "| wall_slip | bottom 1.500e-08, top -2.500e-08 |" in text


def test_reproduce_names_the_run_that_stands_in_for_a_missing_paper_case(tmp_path):
    from sphale_cli.reproduce import render, stand_ins
    cases = tmp_path / "cases"
    cases.mkdir()
    paper = Path("cases/cavity_re1000.toml").read_text()
    (cases / "cavity_re1000.toml").write_text(paper)
    shutil.copy("cases/cavity_re1000_from_re400.toml", cases)
    other_fluid = Path("cases/cavity_re1000_from_re400.toml").read_text().replace("viscosity = 0.001",
                                                                                   "viscosity = 0.002")
    (cases / "cavity_re500_from_re400.toml").write_text(other_fluid)
    assert stand_ins(["cavity_re1000", "couette_re1000"], ["cavity_re500_from_re400", "cavity_re1000_from_re400"],
                     cases) == {"cavity_re1000": "cavity_re1000_from_re400"}
    report = _rendered_report(tmp_path)
    text = render({"cavity_re1000_from_re400": report}, {}, tmp_path / "figures", tmp_path / "v.md",
                  {"cavity_re1000": "cavity_re1000_from_re400"})
    assert "cavity_re1000 (here as cavity_re1000_from_re400: the same case" in text
