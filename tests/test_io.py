"""Run output layer: run.h5, VTU/PVD series, run directory, log and summary."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from sphale_cli.io import (
    LOG,
    RUN_H5,
    RUN_PVD,
    SUMMARY,
    Hdf5SnapshotWriter,
    RunDirectoryExists,
    RunLog,
    VtuSeriesWriter,
    prepare_run_directory,
    read_log,
    read_run,
    read_snapshot_times,
    read_summary,
    write_summary,
)

CASE_TOML = '# a case\n[domain]\nname = "Taylor–Green ✓"\nsize = [1.0, 1.0]\n\n  trailing = "spaces"   \n'


def _fields(n: int, dim: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "position": rng.random((n, dim)),
        "velocity": rng.random((n, dim)),
        "density": rng.random(n),
        "order": rng.integers(0, 3, n).astype(np.int8),
    }


# ---- run.h5 ---------------------------------------------------------------------------


def test_hdf5_round_trip(tmp_path):
    path = tmp_path / RUN_H5
    written = {0: _fields(5, 2, 0), 1: _fields(5, 2, 1)}
    written[1]["internal_energy"] = np.linspace(0.0, 1.0, 5, dtype=np.float32)
    with Hdf5SnapshotWriter(path, CASE_TOML, "0.1.0") as writer:
        writer.write(1, 0.25, 40, written[1])  # out of order: reader sorts by index
        writer.write(0, 0.0, 0, written[0])

    run = read_run(path)
    assert run.case_toml == CASE_TOML
    assert run.version == "0.1.0"
    assert [s.index for s in run.snapshots] == [0, 1]
    assert run.final.index == 1
    assert run.final.time == 0.25 and isinstance(run.final.time, float)
    assert run.final.step == 40 and isinstance(run.final.step, int)
    for snapshot in run.snapshots:
        expected = written[snapshot.index]
        assert snapshot.fields.keys() == expected.keys()
        for name, values in expected.items():
            assert snapshot.fields[name].dtype == values.dtype
            np.testing.assert_array_equal(snapshot.fields[name], values)
    assert read_snapshot_times(path) == [(0, 0.0, 0), (1, 0.25, 40)]


def test_hdf5_readable_after_two_writes(tmp_path):
    path = tmp_path / RUN_H5
    writer = Hdf5SnapshotWriter(path, CASE_TOML, "0.1.0")
    for i in range(2):
        writer.write(i, 0.1 * i, 10 * i, _fields(3, 1, i))
    writer.close()
    writer.close()  # idempotent
    assert [s.index for s in read_run(path).snapshots] == [0, 1]


def test_hdf5_snapshots_survive_a_killed_process(tmp_path):
    """The writer flushes after each snapshot, so a run that dies without close() keeps them."""
    path = tmp_path / RUN_H5
    script = textwrap.dedent(
        f"""
        import os, numpy as np
        from sphale_cli.io.hdf5 import Hdf5SnapshotWriter
        w = Hdf5SnapshotWriter({str(path)!r}, "x = 1", "0.1.0")
        w.write(0, 0.0, 0, {{"density": np.ones(4)}})
        w.write(1, 0.5, 7, {{"density": np.full(4, 2.0)}})
        os._exit(3)
        """
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode == 3, result.stderr
    run = read_run(path)
    assert [(s.index, s.time, s.step) for s in run.snapshots] == [(0, 0.0, 0), (1, 0.5, 7)]
    np.testing.assert_array_equal(run.final.fields["density"], np.full(4, 2.0))


def test_run_file_without_snapshots_has_no_final(tmp_path):
    path = tmp_path / RUN_H5
    Hdf5SnapshotWriter(path, CASE_TOML, "0.1.0").close()
    with pytest.raises(ValueError):
        read_run(path).final


# ---- VTU / PVD --------------------------------------------------------------------------


def test_vtu_points_and_vectors_padded(tmp_path):
    positions = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    velocity = np.array([[1.0, -1.0], [0.5, 0.25], [0.0, 2.0]])
    density = np.array([1000.0, 1001.5, 999.25])
    order = np.array([0, 1, 2], dtype=np.int8)
    path = VtuSeriesWriter(tmp_path).write(
        0, 0.0, positions, {"velocity": velocity, "density": density, "order": order}
    )
    assert path == tmp_path / "snapshot_000000.vtu"

    mesh = meshio.read(path)
    np.testing.assert_array_equal(mesh.points, np.column_stack([positions, np.zeros(3)]))
    np.testing.assert_array_equal(mesh.point_data["velocity"], np.column_stack([velocity, np.zeros(3)]))
    np.testing.assert_array_equal(mesh.point_data["density"], density)
    np.testing.assert_array_equal(mesh.point_data["order"], order)
    assert np.issubdtype(mesh.point_data["order"].dtype, np.integer)
    assert mesh.cells[0].type == "vertex"
    np.testing.assert_array_equal(mesh.cells[0].data.ravel(), np.arange(3))


def test_vtu_rejects_mismatched_field(tmp_path):
    with pytest.raises(ValueError, match="density"):
        VtuSeriesWriter(tmp_path).write(0, 0.0, np.zeros((3, 2)), {"density": np.zeros(4)})


def test_pvd_lists_files_and_times_in_order(tmp_path):
    writer = VtuSeriesWriter(tmp_path)
    times = [0.0, 0.1, 0.30000000000000004]
    for index, time in enumerate(times):
        writer.write(index, time, np.zeros((2, 3)), {"density": np.ones(2)})

    root = ET.parse(tmp_path / RUN_PVD).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    datasets = root.find("Collection").findall("DataSet")
    assert [d.get("file") for d in datasets] == [f"snapshot_{i:06d}.vtu" for i in range(3)]
    assert [float(d.get("timestep")) for d in datasets] == times
    assert all((tmp_path / d.get("file")).is_file() for d in datasets)
    assert not list(tmp_path.glob(".*.tmp"))


# ---- run directory ----------------------------------------------------------------------


def test_prepare_creates_nested_directory(tmp_path):
    target = tmp_path / "a" / "b"
    assert prepare_run_directory(target, overwrite=False) == target
    assert target.is_dir()


def test_prepare_ignores_non_sphale_files(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    prepare_run_directory(tmp_path, overwrite=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_prepare_refuses_existing_run(tmp_path):
    (tmp_path / RUN_H5).write_bytes(b"old")
    with pytest.raises(RunDirectoryExists, match="--overwrite") as info:
        prepare_run_directory(tmp_path, overwrite=False)
    assert str(tmp_path) in str(info.value)
    assert "output.directory" in str(info.value)
    assert isinstance(info.value, FileExistsError)
    assert (tmp_path / RUN_H5).exists()


def test_prepare_overwrite_removes_only_known_outputs(tmp_path):
    outputs = [RUN_H5, RUN_PVD, "snapshot_000000.vtu", "snapshot_000001.vtu", LOG, SUMMARY,
               "compare.json", "compare_tgv.json", "error.png"]
    for name in outputs:
        (tmp_path / name).write_text("old")
    keep = ["notes.txt", "case.toml", "snapshot.txt", "run.h5.bak"]
    for name in keep:
        (tmp_path / name).write_text("mine")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / RUN_H5).write_text("nested, not ours to touch")

    prepare_run_directory(tmp_path, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep + ["sub"])
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert (tmp_path / "sub" / RUN_H5).exists()


# ---- log and summary --------------------------------------------------------------------


def test_log_lines_are_strict_json(tmp_path):
    path = tmp_path / LOG
    with RunLog(path) as log:
        log.record(step=np.int64(3), time=np.float64(0.125), ok=np.bool_(True), dt=1e-4)
        log.record(step=4, energy=float("nan"), max_speed=np.float32("inf"), low=-math.inf,
                   residuals=np.array([1.0, np.nan]))

    lines = path.read_text().splitlines()
    assert len(lines) == 2
    strict = [json.loads(line, parse_constant=lambda c: pytest.fail(f"non-strict {c}")) for line in lines]
    assert strict == read_log(path)
    first, second = strict
    assert first == {"step": 3, "time": 0.125, "ok": True, "dt": 1e-4}
    assert type(first["step"]) is int and type(first["ok"]) is bool
    assert second["energy"] == "NaN"
    assert second["max_speed"] == "Infinity"
    assert second["low"] == "-Infinity"
    assert second["residuals"] == [1.0, "NaN"]


def test_log_is_flushed_per_record(tmp_path):
    path = tmp_path / LOG
    log = RunLog(path)
    log.record(step=1)
    assert read_log(path) == [{"step": 1}]
    log.close()


def test_read_log_drops_truncated_last_line(tmp_path):
    path = tmp_path / LOG
    path.write_text('{"step": 1}\n{"step": 2}\n{"st')
    assert read_log(path) == [{"step": 1}, {"step": 2}]
    path.write_text('{"step": 1}\n{"st\n{"step": 3}\n')
    with pytest.raises(ValueError, match=":2:"):
        read_log(path)


def test_unknown_types_are_rejected(tmp_path):
    with RunLog(tmp_path / LOG) as log, pytest.raises(TypeError, match="object"):
        log.record(thing=object())


def test_summary_round_trip(tmp_path):
    path = tmp_path / SUMMARY
    summary = {
        "case": "tgv",
        "steps": np.int32(120),
        "l2_error": {"velocity": np.float64(1.5e-3), "pressure": np.nan},
        "final_time": 1.0,
        "order_counts": np.array([10, 2, 0], dtype=np.int64),
    }
    write_summary(path, summary)
    text = path.read_text()
    assert text.endswith("\n") and "\n  " in text  # pretty-printed
    assert read_summary(path) == {
        "case": "tgv",
        "steps": 120,
        "l2_error": {"velocity": 1.5e-3, "pressure": "NaN"},
        "final_time": 1.0,
        "order_counts": [10, 2, 0],
    }
    assert not list(tmp_path.glob(".*.tmp"))
