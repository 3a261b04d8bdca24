"""Low-Mach preconditioning of a steady run's pseudo-time: the map of the rates keeps the velocity's rate and scales
the continuity rate, its wave speeds are the preconditioned system's eigenvalues, and a cavity reaches the steady
state of the unpreconditioned scheme in fewer steps."""
import json

import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import CaseError, case_to_toml, load_case
from sphale_cli.compare import load_run
from sphale_cli.driver import run_simulation
from sphale_cli.numerics.integrate import Integrator
from sphale_cli.numerics.preconditioning import precondition_rates, wave_speed


@pytest.mark.parametrize("u, c, beta", [(0.0, 10.0, 0.16), (1.0, 10.0, 0.16), (-2.5, 10.0, 0.04),
                                        (1.0, 10.0, 1.0), (0.3, 1.5, 0.5)])
def test_the_step_speed_is_the_fastest_eigenvalue_of_the_preconditioned_1d_system(u, c, beta):
    """d(rho, u)/dtau + A d(rho, u)/dx = 0 with the continuity row scaled by beta: A = [[beta u, beta rho],
    [c^2 / rho, u]] (the velocity row is the Euler one). At beta = 1 the waves are u +- c."""
    rho = 1.3
    jacobian = np.array([[beta * u, beta * rho], [c * c / rho, u]])
    fastest = np.abs(np.linalg.eigvals(jacobian)).max()
    assert wave_speed(abs(u), c, beta) == pytest.approx(fastest, rel=1e-12)
    if beta == 1.0:
        assert wave_speed(abs(u), c, beta) == pytest.approx(abs(u) + c, rel=1e-14)


def test_preconditioned_rates_keep_the_velocity_rate_and_scale_the_continuity_rate():
    """With V rho du/dt = R_m - u R_rho (the product rule on the conservative rows), the map R_rho -> beta R_rho,
    R_m -> R_m + (beta - 1) u R_rho leaves du/dt as it was; particles outside active are not touched."""
    rng = np.random.default_rng(11)
    n, beta = 50, 0.09
    prim = np.column_stack([1.0 + 0.01 * rng.normal(size=n), rng.normal(size=(n, 2))])
    rates = rng.normal(size=(n, 3))
    active = np.arange(0, n, 2)
    out = rates.copy()
    precondition_rates(active, beta, prim, out)
    velocity_rate = lambda r: r[:, 1:] - prim[:, 1:] * r[:, :1]  # noqa: E731  V rho du/dt
    np.testing.assert_allclose(velocity_rate(out)[active], velocity_rate(rates)[active], rtol=0, atol=1e-14)
    np.testing.assert_allclose(out[active, 0], beta * rates[active, 0], rtol=1e-15)
    idle = np.setdiff1d(np.arange(n), active)
    assert np.array_equal(out[idle], rates[idle])


def _steady_cavity(directory, name, *overrides):
    case = load_case("cases/cavity_re100.toml", ["particles.count=[30, 30]", "output.every=100.0",
                                                 'output.formats=["hdf5"]', 'time.steady_acceleration.kind="none"',
                                                 *overrides])
    result = run_simulation(assemble(case), directory / name, case_to_toml(case))
    assert result.status == "steady", result.message
    return result, load_run(result.run_dir).fields


def test_the_preconditioned_cavity_reaches_the_unpreconditioned_steady_state_in_fewer_steps(tmp_path):
    """The 30 x 30 Re 100 cavity with the 100 x 100 case's settings, stepped plainly (no extrapolation, whose jumps
    land nearer or farther by chance). Its slowest mode decays at 0.51 /s (the plain run's steady_decay_rate), so a
    state whose velocity changes at the tolerance's rate r = 1e-5 /s is about r / 0.51 of the RMS speed from the
    steady state; two such states are at most twice that apart. The step grows with the preconditioned sound speed
    c' = 4 m/s (c0 = 10 m/s) from h / 11 to about h / 4.6 at the lid, and CFL 3 instead of 4 keeps the lid corner
    stable: 1.79 times the step, so 0.56 times the steps at an equal pseudo-time; the preconditioned change rate
    decays at 0.44 to 0.53 /s instead, and one more window is stepped unpreconditioned. Measured: plain 945 steps
    (t = 21.0 s), preconditioned 635 (t = 24.7 s, the last second unpreconditioned), 1.1e-5 of the RMS speed
    apart."""
    plain, plain_fields = _steady_cavity(tmp_path, "plain")
    fast, fields = _steady_cavity(tmp_path, "preconditioned", "time.preconditioning.sound_speed=4.0", "time.cfl=3.0")
    u0, u1 = plain_fields["velocity"], fields["velocity"]
    distance = np.sqrt(((u1 - u0) ** 2).sum(axis=1).mean() / (u0 ** 2).sum(axis=1).mean())
    assert distance < 2 * 1e-5 / 0.51, distance
    assert fast.summary["steps"] < 0.75 * plain.summary["steps"], (fast.summary["steps"], plain.summary["steps"])
    # the continuity rate is only scaled: a closed box keeps its mass
    mass = lambda f: (f["density"] * f["volume"]).sum()  # noqa: E731
    assert abs(mass(fields) - mass(plain_fields)) < 1e-12 * fast.summary["steps"]
    # the steady test passed on a window of unpreconditioned steps, after the preconditioned ones had passed it
    events = [json.loads(line) for line in (fast.run_dir / "log.jsonl").read_text().splitlines()]
    ended = [e for e in events if e.get("event") == "preconditioning_stopped"]
    steady = [e for e in events if e.get("event") == "steady"][0]
    assert len(ended) == 1 and ended[0]["velocity_change_rate"] < 1e-5
    assert steady["time"] >= ended[0]["time"] + 1.0 - 1e-9  # the case's steady window
    assert fast.summary["preconditioning"] == {"sound_speed": 4.0, "ended_at_step": ended[0]["step"],
                                               "ended_at_time": ended[0]["time"]}
    assert plain.summary["preconditioning"] is None


@pytest.mark.parametrize("overrides, message", [
    (["time.preconditioning.sound_speed=4.0"], "time.preconditioning.sound_speed = 4 needs time.steady_tolerance"),
    (["time.steady_tolerance=1e-3", "time.preconditioning.sound_speed=10.0"],
     "time.preconditioning.sound_speed = 10 must lie below eos.c0 = 10"),
    (["time.steady_tolerance=1e-3", "time.preconditioning.sound_speed=-1.0"], "sound_speed"),
    (["time.steady_tolerance=1e-3", 'frame={kind="lagrangian"}', "time.preconditioning.sound_speed=4.0"],
     "time.preconditioning.sound_speed = 4 needs frame.kind = 'eulerian'"),
])
def test_preconditioning_outside_a_steady_eulerian_tait_run_is_an_error_naming_the_field(overrides, message):
    with pytest.raises(CaseError, match=message):
        load_case("cases/ci/taylor_green_re100_dx50.toml", overrides)


def test_preconditioning_a_stiffened_gas_is_an_error_naming_the_eos():
    with pytest.raises(CaseError, match="needs eos.kind = 'tait'"):
        load_case("cases/riemann_r2.toml", ["time.steady_tolerance=1e-3", "time.preconditioning.sound_speed=0.5"])


def test_the_integrator_refuses_a_beta_outside_0_1():
    sim = assemble(load_case("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.125"]))
    with pytest.raises(ValueError, match="must lie in"):
        Integrator(sim.physics, sim.mood, sim.domain, sim.initial, preconditioning=1.5)
