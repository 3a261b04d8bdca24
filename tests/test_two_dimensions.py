"""2D: periodic lattices, a 1D problem on a periodic strip, and the blast on three layouts."""
import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import case_from_toml, case_to_toml, load_case
from sphale_cli.compare import compare_run, exact_riemann_solution, load_run
from sphale_cli.driver import run_simulation

PERIODIC_BOX = """
[case]
name = "periodic_box"
dimension = 2
[eos]
kind = "tait"
rho0 = 1000.0
c0 = 1466.0
gamma = 7.0
[frame]
kind = "eulerian"
[particles]
layout = "cartesian"
bounds = [[0.0, 0.04], [0.0, 0.03]]
count = [40, 30]
[boundaries]
left = { kind = "periodic" }
right = { kind = "periodic" }
bottom = { kind = "periodic" }
top = { kind = "periodic" }
[initial]
kind = "uniform"
state = { density = 1010.0, velocity = [30.0, -20.0] }
[mood]
nad_absolute = 1e-6
[time]
end = 2e-6
"""

TAMMANN = ['eos = { kind = "tammann", gamma = 7.15, pc = 3e8 }',
           'initial.state = { density = 1010.0, velocity = [30.0, -20.0], pressure = 1e8 }']


def advance(sim, steps):
    state = sim.initial
    report = None
    for _ in range(steps):
        dt = sim.integrator.stable_dt(state, sim.case.time.cfl, sim.case.time.viscous_cfl)
        state, report = sim.integrator.step(state, dt)
    return state, report


@pytest.mark.parametrize("frame", ["eulerian", "lagrangian"])
@pytest.mark.parametrize("eos", ["tait", "tammann"])
def test_uniform_state_on_a_periodic_lattice_stays_uniform(frame, eos):
    overrides = [f"frame.kind={frame}"] + (TAMMANN if eos == "tammann" else [])
    sim = assemble(case_from_toml(PERIODIC_BOX, overrides))
    U0 = sim.initial.U[0].copy()
    state, _ = advance(sim, 10)
    deviation = np.abs(state.U - U0).max(axis=0) / np.abs(U0)
    assert np.all(deviation < 1e-12), deviation


def test_mass_and_momentum_conserved_to_round_off_with_mood_fallbacks():
    blast = ['initial = { kind = "blast", centre = [0.02, 0.015], radius = 0.007, '
             'inside = { density = 1100.0, velocity = [0.0, 0.0] }, '
             'outside = { density = 1000.0, velocity = [10.0, 5.0] } }']
    sim = assemble(case_from_toml(PERIODIC_BOX, blast))
    VU0 = sim.initial.VU.sum(axis=0)
    state, total_fallbacks = sim.initial, 0
    for _ in range(8):
        dt = sim.integrator.stable_dt(state, sim.case.time.cfl, 0.125)
        state, report = sim.integrator.step(state, dt)
        total_fallbacks += report.fallbacks
    assert total_fallbacks > 0, "the test needs MOOD to act"
    VU = state.VU.sum(axis=0)
    scale = np.abs(sim.initial.VU).sum(axis=0)  # round-off is relative to the summed magnitudes
    drift = np.abs(VU - VU0) / scale
    assert np.all(drift < 1e-13), drift


@pytest.mark.parametrize("frame", ["lagrangian", "eulerian"])
def test_r1_on_a_periodic_strip_matches_the_1d_run(frame):
    """Both discretise the same 1D problem with different kernels (2D vs 1D normalisation and
    neighbour geometry): their difference must be uniform in y and well below either's error."""
    def final(path):
        case = load_case(path, [f"frame.kind={frame}"])
        sim = assemble(case)
        state, t = sim.initial, 0.0
        report = None
        while t < case.time.end * (1 - 1e-12):
            dt = min(sim.integrator.stable_dt(state, case.time.cfl, 0.125), case.time.end - t)
            state, report = sim.integrator.step(state, dt)
            t += dt
        return sim.fields(state, report.order)

    strip = final("cases/ci/riemann_r1_strip.toml")
    line = final("cases/riemann_r1.toml")
    ny = 10
    p2 = strip["pressure"].reshape(-1, ny)
    dp = p2.max() - p2.min()
    assert (p2.max(axis=1) - p2.min(axis=1)).max() < 1e-12 * dp
    assert np.abs(strip["velocity"][:, 1]).max() < 1e-9 * np.abs(strip["velocity"][:, 0]).max()
    exact = exact_riemann_solution(load_case("cases/riemann_r1.toml"))
    x = line["position"][:, 0]
    ref = exact.sample(x, 1e-5, 0.05)["pressure"]
    error_1d = np.mean(np.abs(line["pressure"] - ref)) / dp
    difference = np.mean(np.abs(p2.mean(axis=1) - line["pressure"])) / dp
    assert difference < 0.15 * error_1d, (difference, error_1d)


@pytest.fixture(scope="module")
def blasts(tmp_path_factory):
    out = {}
    for layout in ("radial", "delaunay", "random"):
        for order in (3, 1):
            case = load_case(f"cases/ci/blast_{layout}.toml", [f"scheme.order={order}", 'output.formats=["hdf5"]'])
            run_dir = tmp_path_factory.mktemp(f"{layout}{order}")
            result = run_simulation(assemble(case), run_dir, case_to_toml(case))
            out[layout, order] = (result, compare_run(load_run(run_dir)))
    return out


@pytest.mark.parametrize("layout", ["radial", "delaunay", "random"])
def test_blast_is_stable_symmetric_and_beats_order_one(blasts, layout):
    result, report = blasts[layout, 3]
    assert result.status == "completed", result.message
    _, low = blasts[layout, 1]
    for name in ("density", "pressure"):
        errors = report["errors"][name]
        assert errors["L1"] < 0.8 * low["errors"][name]["L1"], (name, errors["L1"], low["errors"][name]["L1"])
        assert errors["overshoot"] < 1e-3, errors["overshoot"]
        # symmetry loss must be a minor part of the error against the radial reference; at
        # dx = 2.5 mm the shock spans a few particles (full-resolution figures: closing note of issue 3)
        assert errors["radial_scatter"]["rms"] < 0.3 * errors["L1"], (errors["radial_scatter"], errors["L1"])


def test_blast_report_locates_its_error_in_radius(blasts):
    _, report = blasts["delaunay", 3]
    profile = report["error_profile"]
    r = np.array(profile["r"])
    err = np.array([np.nan if v is None else v for v in profile["density_L1"]])
    # the rarefaction head is at r = 0.03 m and the shock at 0.066 m at t = 1e-5 s; with the
    # waves smeared over about four spacings (4 x 2.5 mm) nothing has moved inside 0.015 m or
    # beyond 0.085 m
    assert np.nanmax(err[r < 0.015]) < 1e-3 and np.nanmax(err[r > 0.085]) < 1e-3
    assert np.nanmax(err) > 10 * np.nanmax(err[r > 0.085])
