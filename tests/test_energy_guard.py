"""The mechanical energy of a Tait scene that nothing drives (eos.tait_mechanical_energy) and the guard that stops
such a run as unstable when it rises (integrate.EnergyGuard, time.energy_guard): the energy against its
definition by quadrature, the guard stopping a wave that reaches a free boundary and an unstable viscous step,
and no guard where something drives the flow."""
import numpy as np
import pytest
from scipy.integrate import quad

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.driver import EXIT_UNSTABLE, run_simulation
from sphale_cli.numerics.eos import fastest_particle, tait_mechanical_energy, tait_pressure
from sphale_cli.numerics.integrate import ENERGY_GROWTH_LIMIT, Instability

DISC = "tests/cases/free_edge_disc.toml"  # its edge is free, and the core's wave reaches it at t = 0.05


@pytest.mark.parametrize("gamma, p0", [(7.0, 0.0), (7.0, 250.0), (1.4, -30.0), (1.0, 10.0)])
def test_mechanical_energy_is_kinetic_plus_the_work_of_compression(gamma, p0):
    """sum_i m_i (|u_i|^2 / 2 + int_rho0^rho_i p(r) / r^2 dr), the integral by quadrature of the EOS's pressure;
    the particle the guard names is the one of the largest kinetic energy."""
    params = np.array([1000.0, 50.0, gamma, p0])
    rng = np.random.default_rng(3)
    n = 40
    rho = 1000.0 * (1.0 + 0.2 * rng.uniform(-1.0, 1.0, n))
    u = rng.normal(size=(n, 2))
    V = rng.uniform(0.5, 2.0, n)
    VU = np.column_stack([rho * V, (rho * V)[:, None] * u])
    stored = [quad(lambda r: tait_pressure(r, params) / r ** 2, 1000.0, r_i, epsabs=0.0, epsrel=1e-12)[0]
              for r_i in rho]
    kinetic = 0.5 * rho * V * (u ** 2).sum(axis=1)
    expected = float((kinetic + rho * V * np.array(stored)).sum())
    assert tait_mechanical_energy(VU, V, params) == pytest.approx(expected, rel=1e-10)
    assert fastest_particle(VU) == int(np.argmax(kinetic))


def test_stored_energy_is_zero_at_rest_density_and_positive_off_it():
    params = np.array([1.0, 10.0, 7.0, 0.0])
    V = np.ones(3)
    VU = np.column_stack([[1.0, 0.9, 1.1], np.zeros(3), np.zeros(3)])
    assert tait_mechanical_energy(VU[:1], V[:1], params) == 0.0
    assert tait_mechanical_energy(VU[1:2], V[1:2], params) > 0.0
    assert tait_mechanical_energy(VU[2:], V[2:], params) > 0.0


def _run(integrator, state, case, end):
    t = 0.0
    steps = 0
    while t < end * (1.0 - 1e-12):
        dt = min(integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl), end - t)
        state, _ = integrator.step(state, dt)
        t += dt
        steps += 1
    return state, t, steps


def test_a_wave_reaching_a_free_boundary_stops_the_run():
    """The exact flow keeps its energy; the scheme's falls to 0.118 of it by t = 0.13 (the wave's front, MOOD at
    order 1), then the truncated kernel at the edge, which acts as no free surface, raises it, to 2.9 times the
    start by t = 0.45 unguarded (measured). The guard stops it at t = 0.136, back up to 0.133 of the start; until
    the wave arrives it is silent."""
    case = load_case(DISC)
    sim = assemble(case)
    integrator = sim.integrator
    assert integrator.energy_guard is not None
    state, _, _ = _run(integrator, sim.initial, case, 0.04)
    with pytest.raises(Instability, match="mechanical energy") as stopped:
        _run(integrator, state, case, 0.3)
    assert 0 <= stopped.value.particle < sim.n_particles


def test_an_unstable_viscous_step_is_stopped_as_its_energy_grows():
    """Taylor-Green Re 10 at beta = 1.5 with the h^2 bound alone (test_viscous_step_limit): the vortex's energy
    grows 4-fold by t* = 0.1 where it should decay to 0.206; the admissibility check alone let the same run at
    dx = 1/100 go 8,271 steps, to 30 times the exact energy. The guard stops it once it has risen 1%."""
    case = load_case("cases/taylor_green_re10.toml",
                     ["scheme.beta=1.5", "scheme.mls_support=3.0", "particles.spacing=0.02", "time.viscous_cfl=0.25"])
    sim = assemble(case)
    integrator = sim.integrator
    integrator.operator_viscous_step = 0.0
    energy0 = tait_mechanical_energy(sim.initial.VU, sim.initial.V, integrator.physics.eos)
    assert integrator.energy_guard.margin == pytest.approx(energy0 * ENERGY_GROWTH_LIMIT)
    with pytest.raises(Instability, match="mechanical energy"):
        _run(integrator, sim.initial, case, 0.1)


@pytest.mark.parametrize("case_file, guarded", [
    ("cases/ci/taylor_green_re100_dx50.toml", True),
    ("cases/ci/blast_random.toml", True),
    ("cases/ci/riemann_r1_strip.toml", True),
    ("cases/ci/cavity_re100.toml", False),      # the lid
    ("cases/ci/poiseuille_re10.toml", False),   # the body force
    ("cases/ci/couette_re10.toml", False),      # the moving plate
])
def test_the_guard_watches_only_what_nothing_drives(case_file, guarded):
    integrator = assemble(load_case(case_file)).integrator
    assert (integrator.energy_guard is not None) == guarded
    if guarded:
        assert assemble(load_case(case_file, ["time.energy_guard=false"])).integrator.energy_guard is None


def test_a_stopped_run_keeps_its_last_good_state_and_reports_the_energy(tmp_path):
    """Through the driver: the unstable exit, the step and time in the message, and summary.json's energy_guard:
    the start, the lowest, the last good state's (the lowest, on this disc) and the largest rise, within the
    margin."""
    case = load_case(DISC, ['output.formats=["hdf5"]', "output.every=1.0"])
    result = run_simulation(assemble(case), tmp_path / "disc", case_to_toml(case))
    assert result.status == "unstable" and result.exit_code == EXIT_UNSTABLE
    assert "mechanical energy" in result.message and "the last good state" in result.message
    guard = result.summary["energy_guard"]
    assert guard["lowest"] <= guard["final"] <= guard["lowest"] + guard["margin"]
    assert guard["lowest"] < guard["start"] and guard["largest_rise"] <= guard["margin"]
    assert guard["margin"] == pytest.approx(guard["start"] * ENERGY_GROWTH_LIMIT)
