"""Starting a case from an earlier run's snapshot: resume (same particles, the clock goes on) and map (a coarse
run's state interpolated onto a finer layout)."""
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import CaseError, case_from_dict, case_to_toml
from sphale_cli.driver import run_simulation
from sphale_cli.io import Hdf5SnapshotWriter, read_run, read_summary

CAVITY = Path(__file__).resolve().parent.parent / "cases" / "ci" / "cavity_re100.toml"


def cavity(tmp_path, name, count=12, end=0.2, every=0.1, initial=None):
    data = tomllib.loads(CAVITY.read_text())
    data["particles"]["count"] = [count, count]
    data["time"].update(end=end)
    data["time"].pop("steady_tolerance", None)
    data["time"].pop("steady_acceleration", None)  # it needs the steady test
    data["output"].update(every=every, formats=["hdf5"], directory=str(tmp_path / name))
    if initial is not None:
        data["initial"] = initial
    return case_from_dict(data)


def run(case):
    return run_simulation(assemble(case), case.output.directory, case_to_toml(case))


def test_a_resumed_run_ends_where_the_uninterrupted_one_does(tmp_path):
    whole = run(cavity(tmp_path, "whole"))
    first = run(cavity(tmp_path, "first", end=0.1))
    second = run(cavity(tmp_path, "second", initial={"kind": "snapshot", "run": str(tmp_path / "first")}))
    assert second.status == "completed"
    a, b = read_run(tmp_path / "whole" / "run.h5"), read_run(tmp_path / "second" / "run.h5")
    assert b.snapshots[0].time == pytest.approx(0.1, abs=1e-12) and b.final.time == pytest.approx(0.2, abs=1e-12)
    assert first.summary["steps"] + second.summary["steps"] == whole.summary["steps"]
    # the snapshot stores primitives, so the resumed conserved state differs from the running one by an ulp;
    # a smooth stable flow carries that over ~20 steps as round-off, nowhere near the flow's own scale (1)
    for name in ("velocity", "density"):
        assert np.abs(a.final.fields[name] - b.final.fields[name]).max() < 1e-12
    log = (tmp_path / "second" / "log.jsonl").read_text()
    assert '"event": "start"' in log and "snapshot 1" in log
    assert read_summary(tmp_path / "second" / "summary.json")["final_time"] == pytest.approx(0.2, abs=1e-12)


def test_map_interpolates_a_coarse_state_onto_a_finer_layout_exactly_for_a_quadratic_field(tmp_path):
    coarse = cavity(tmp_path, "coarse", count=10)
    sim = assemble(coarse)
    x = sim.initial.x
    velocity = np.column_stack([x[:, 0] ** 2 - x[:, 0] * x[:, 1], 0.5 + x[:, 1] ** 2])
    density = 1.0 + 0.01 * x[:, 0] * x[:, 1]
    (tmp_path / "coarse").mkdir()
    with Hdf5SnapshotWriter(tmp_path / "coarse" / "run.h5", case_to_toml(coarse), "test") as writer:
        writer.write(0, 3.0, 500, {"position": x, "velocity": velocity, "density": density,
                                   "pressure": np.zeros(x.shape[0]), "volume": sim.initial.V})
    fine = assemble(cavity(tmp_path, "fine", count=24, initial={"kind": "snapshot", "mode": "map",
                                                                "run": str(tmp_path / "coarse")}))
    assert fine.start_time == 0.0 and fine.n_particles == 24 * 24
    y = fine.initial.x
    VU, V = fine.initial.VU, fine.initial.V
    np.testing.assert_allclose(VU[:, 0] / V, 1.0 + 0.01 * y[:, 0] * y[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(VU[:, 1:3] / VU[:, :1], np.column_stack([y[:, 0] ** 2 - y[:, 0] * y[:, 1],
                                                                       0.5 + y[:, 1] ** 2]), rtol=0, atol=1e-11)


@pytest.mark.parametrize("initial, end, words", [
    ({"kind": "snapshot", "run": "no/such/run"}, 0.2, ["initial.run", "no run file"]),
    ({"kind": "snapshot", "run": "{first}", "index": 7}, 0.2, ["initial.index = 7", "out of range"]),
    ({"kind": "snapshot", "run": "{first}", "mode": "resume"}, 0.05, ["time.end = 0.05", "not after"]),
])
def test_a_snapshot_that_cannot_start_the_case_is_a_clear_error(tmp_path, initial, end, words):
    run(cavity(tmp_path, "first", end=0.1))
    initial = {k: (v.format(first=tmp_path / "first") if isinstance(v, str) else v) for k, v in initial.items()}
    with pytest.raises(CaseError) as error:
        assemble(cavity(tmp_path, "next", end=end, initial=initial))
    assert all(w in str(error.value) for w in words), str(error.value)


def test_resume_needs_the_same_particle_count_and_never_its_own_directory(tmp_path):
    run(cavity(tmp_path, "first", end=0.1))
    with pytest.raises(CaseError) as error:
        assemble(cavity(tmp_path, "next", count=14, initial={"kind": "snapshot", "run": str(tmp_path / "first")}))
    assert "144 particles" in str(error.value) and "mode = 'map'" in str(error.value)
    with pytest.raises(CaseError) as error:
        cavity(tmp_path, "first", initial={"kind": "snapshot", "run": str(tmp_path / "first" / "run.h5")})
    assert "own output directory" in str(error.value)


def test_validate_says_where_a_snapshot_start_begins_its_clock(tmp_path):
    from typer.testing import CliRunner
    from sphale_cli.cli import app
    run(cavity(tmp_path, "first", end=0.1))
    runner = CliRunner()
    for mode, begins in (("resume", "0.1 -> 0.2 s"), ("map", "0 -> 0.2 s")):
        case = cavity(tmp_path, "second", initial={"kind": "snapshot", "run": str(tmp_path / "first"), "mode": mode})
        path = tmp_path / f"{mode}.toml"
        path.write_text(case_to_toml(case))
        result = runner.invoke(app, ["validate", str(path)], terminal_width=200)
        assert result.exit_code == 0 and begins in result.output and f"({mode}:" in result.output
    missing = tmp_path / "missing.toml"
    missing.write_text(case_to_toml(cavity(tmp_path, "third", initial={"kind": "snapshot", "run": str(tmp_path)})))
    result = runner.invoke(app, ["validate", str(missing)], terminal_width=200)
    assert result.exit_code == 0 and "? -> 0.2 s" in result.output and "no such run file" in result.output
