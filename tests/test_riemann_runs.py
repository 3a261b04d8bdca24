"""Integration: the shipped 1D Riemann cases against the exact solution, both orders, both frames.

The thresholds are the figures of an independent implementation of the same scheme
(METHOD.md, calibration facts): R1 L1(p)/(dp L) = 1.6e-2 at order 3 + MOOD with 100
particles, R2 1.0e-2 with 200 particles; over/undershoots of pressure below 0.1% of the jump.
"""
import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.compare import compare_run, load_run
from sphale_cli.driver import run_simulation
from sphale_cli.io import read_log

VARIABLES = {"riemann_r1": ("density", "velocity", "pressure"),
             "riemann_r2": ("density", "velocity", "pressure", "internal_energy")}


def run_and_compare(tmp_path_factory, case_file, *overrides):
    case = load_case(case_file, overrides)
    run_dir = tmp_path_factory.mktemp(case.case.name)
    result = run_simulation(assemble(case), run_dir, case_to_toml(case))
    assert result.status == "completed", result.message
    report = compare_run(load_run(run_dir))
    return result, report


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    cases = {
        ("r1", "lagrangian", 3): ("cases/riemann_r1.toml",),
        ("r1", "lagrangian", 1): ("cases/riemann_r1.toml", "scheme.order=1"),
        ("r1", "eulerian", 3): ("cases/riemann_r1_eulerian.toml",),
        ("r1", "eulerian", 1): ("cases/riemann_r1_eulerian.toml", "scheme.order=1"),
        ("r2", "lagrangian", 3): ("cases/riemann_r2.toml",),
        ("r2", "lagrangian", 1): ("cases/riemann_r2.toml", "scheme.order=1"),
    }
    return {key: run_and_compare(tmp_path_factory, *args) for key, args in cases.items()}


@pytest.mark.parametrize("frame", ["lagrangian", "eulerian"])
def test_r1_mood_beats_order_one_in_every_variable(reports, frame):
    high = reports[("r1", frame, 3)][1]["errors"]
    low = reports[("r1", frame, 1)][1]["errors"]
    for name in VARIABLES["riemann_r1"]:
        assert high[name]["L1"] < 0.6 * low[name]["L1"], (name, high[name]["L1"], low[name]["L1"])


@pytest.mark.parametrize("frame", ["lagrangian", "eulerian"])
def test_r1_reaches_the_independent_implementation(reports, frame):
    errors = reports[("r1", frame, 3)][1]["errors"]
    assert errors["pressure"]["L1"] <= 1.6e-2, errors["pressure"]
    for name in VARIABLES["riemann_r1"]:
        assert errors[name]["overshoot"] < 1e-3, (name, errors[name]["overshoot"])


def test_r1_first_order_matches_the_independent_implementation(reports):
    # 4.2e-2 measured independently; the first-order scheme has no free parameter left
    for frame in ("lagrangian", "eulerian"):
        value = reports[("r1", frame, 1)][1]["errors"]["pressure"]["L1"]
        assert value == pytest.approx(4.2e-2, rel=0.05), (frame, value)


def test_r2_mood_beats_order_one_and_reaches_target(reports):
    high = reports[("r2", "lagrangian", 3)][1]["errors"]
    low = reports[("r2", "lagrangian", 1)][1]["errors"]
    for name in VARIABLES["riemann_r2"]:
        assert high[name]["L1"] < 0.6 * low[name]["L1"], (name, high[name]["L1"], low[name]["L1"])
    assert high["pressure"]["L1"] <= 1.0e-2, high["pressure"]
    assert high["pressure"]["overshoot"] < 1e-3


def test_r2_needs_mood(tmp_path):
    """Order 3 without MOOD produces an inadmissible state (p + pc < 0) at once: the run stops cleanly."""
    case = load_case("cases/riemann_r2.toml", ["mood.enabled=false"])
    result = run_simulation(assemble(case), tmp_path / "r2", case_to_toml(case))
    assert result.status == "unstable"
    assert result.exit_code == 3
    assert "step 1" in result.message and "particle" in result.message
    final = load_run(tmp_path / "r2")
    assert final.step == 0 and final.time == 0.0  # the last good state was kept
    assert all(np.all(np.isfinite(v)) for v in final.fields.values())


def test_with_mood_on_an_inadmissible_order_one_update_stops_the_step_as_a_full_check_would():
    """MOOD's PAD vouches for every particle it could still lower, so after a stage only those at order 1 are
    checked for admissibility: five times the stable step breaks R2 at order 1, and the report names the
    particle and reason a check of every particle names."""
    from sphale_cli.numerics.integrate import Instability
    case = load_case("cases/riemann_r2.toml")
    reports = []
    for check_all in (False, True):
        sim = assemble(case)
        integrator, initial = sim.integrator, sim.initial
        if check_all:
            check = integrator.first_inadmissible
            integrator.first_inadmissible = lambda state, particles=None: check(state)
        dt = 5.0 * integrator.stable_dt(initial, case.time.cfl, case.time.viscous_cfl)
        with pytest.raises(Instability) as caught:
            integrator.step(initial, dt)
        reports.append((caught.value.particle, caught.value.reason))
    assert reports[0] == reports[1]
    assert "p + pc" in reports[0][1]


def test_runs_are_admissible_and_logged(reports):
    for (problem, frame, order), (result, report) in reports.items():
        summary = result.summary
        assert summary["steps"] > 0 and summary["particle_steps_per_second"] > 0
        records = read_log(result.run_dir / "log.jsonl")
        steps = [r for r in records if "dt" in r and "event" not in r]
        assert len(steps) == summary["steps"]
        assert sum(r["fallbacks"] for r in steps) == summary["mood"]["fallback_particle_steps"]
        assert abs(sum(r["dt"] for r in steps) - summary["end_time"]) < 1e-12 * summary["end_time"]
        if order == 1:
            assert summary["mood"]["fallback_particle_steps"] == 0


@pytest.mark.parametrize("case_file", ["cases/riemann_r1.toml", "cases/riemann_r1_eulerian.toml",
                                       "cases/riemann_r2.toml"])
def test_low_mach_flux_keeps_shocks_clean(tmp_path_factory, case_file, reports):
    """Gated by MOOD (fallback pairs keep full Rusanov), the low-Mach flux must not be worse than
    plain Rusanov at a shock: L1 within 2% of it, pressure over/undershoot below 1e-3 of the jump."""
    _, report = run_and_compare(tmp_path_factory, case_file, "scheme.flux=rusanov_low_mach")
    key = ("r1" if "r1" in case_file else "r2", "eulerian" if "eulerian" in case_file else "lagrangian", 3)
    plain = reports[key][1]["errors"]
    for name, errors in report["errors"].items():
        assert errors["L1"] <= 1.02 * plain[name]["L1"], (name, errors["L1"], plain[name]["L1"])
    assert report["errors"]["pressure"]["overshoot"] < 1e-3


# R1's tube with two streams meeting at twice the speed of sound; at t = 5e-6 s both shocks are still inside it
COLLISION = ("time.end=5e-6", "initial.left={density=1000.0, velocity=[1500.0]}",
             "initial.right={density=1000.0, velocity=[-1500.0]}")


def test_colliding_streams_run_at_the_default_courant_number(tmp_path_factory):
    """With the acoustic bound alone (h / c: the Lagrangian frame moves with the flow) the two particles at the
    interface, 3,000 m/s apart and 1 mm from each other, passed each other in the first step (dt = 5.5e-7 s) and
    the run stopped there with a density <= 0. The step is now also held under the Courant number's share of the
    time in which any two neighbours would meet. MOOD must then beat order 1 by R1's margin, with no overshoot."""
    high = run_and_compare(tmp_path_factory, "cases/riemann_r1.toml", *COLLISION)[1]["errors"]
    low = run_and_compare(tmp_path_factory, "cases/riemann_r1.toml", *COLLISION, "scheme.order=1")[1]["errors"]
    for name in VARIABLES["riemann_r1"]:
        assert high[name]["L1"] < 0.6 * low[name]["L1"], (name, high[name]["L1"], low[name]["L1"])
        assert high[name]["overshoot"] < 1e-3, (name, high[name]["overshoot"])


def test_colliding_streams_on_a_strip_run(tmp_path):
    """The same collision on the 2D strip (100 x 10 particles, periodic in y) stopped at step 1 as the 1D one did."""
    case = load_case("cases/ci/riemann_r1_strip.toml", [
        "time.end=5e-6", "initial.left={density=1000.0, velocity=[1500.0, 0.0]}",
        "initial.right={density=1000.0, velocity=[-1500.0, 0.0]}", 'output.formats=["hdf5"]'])
    result = run_simulation(assemble(case), tmp_path / "strip", case_to_toml(case))
    assert result.status == "completed", result.message


@pytest.mark.parametrize("case_file", ["cases/riemann_r1.toml", "cases/riemann_r2.toml"])
def test_the_closing_bound_leaves_the_shipped_tubes_alone(case_file):
    """No two particles of R1 or R2 close on each other fast enough for the closing bound to set a step, so their
    steps, and the figures measured with them, are those of the acoustic bound."""
    from sphale_cli.numerics.integrate import closing_times
    from sphale_cli.numerics.state import primitives
    case = load_case(case_file)
    sim = assemble(case)
    integrator, state = sim.integrator, sim.initial
    physics = integrator.physics
    t, end = 0.0, case.time.end
    while t < end * (1.0 - 1e-12):
        dt = integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl)
        geo = integrator.geometry(state)
        prim = primitives(state.U, physics.eos_kind, physics.eos)[0]
        assert dt < case.time.cfl * closing_times(geo.start, geo.index, geo.disp, geo.dist, prim, state.V.size).min()
        dt = min(dt, end - t)
        state, _ = integrator.step(state, dt)
        t += dt
