"""Viscous flow and walls: Taylor-Green convergence, Couette/Poiseuille against their series,
no-slip walls, the cavity's vortex, and that inviscid scenes carry none of it."""
import json
import math

import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.compare import compare_run, load_run
from sphale_cli.driver import run_simulation
from sphale_cli.numerics.ghosts import Wall, extend_fields, extend_slopes, make_ghosts, own_curvature_rows, wall_bend
from sphale_cli.numerics.integrate import build_geometry
from sphale_cli.numerics.mls import apply_operators

TG = "cases/ci/taylor_green_re100_dx50.toml"


def run_case(tmp_path, case_file, *overrides):
    case = load_case(case_file, list(overrides) + ['output.formats=["hdf5"]'])
    run_dir = tmp_path / f"{case.case.name}_{abs(hash(overrides))}"
    result = run_simulation(assemble(case), run_dir, case_to_toml(case))
    assert result.exit_code == 0, result.message
    return result, compare_run(load_run(result.run_dir))


def _log(result) -> list[dict]:
    return [json.loads(line) for line in (result.run_dir / "log.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def taylor_green(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tg")
    return {dx: run_case(tmp, TG, f"particles.spacing={dx}", "output.every=0.25")[1] for dx in (0.04, 0.02)}


def test_taylor_green_velocity_error_converges_at_better_than_second_order(taylor_green):
    """Measured (sphale convergence cases/taylor_green_re100.toml --vary particles.spacing=0.04,0.02,0.01
    --set time.end=1.0): velocity L2 2.72e-2, 3.12e-3, 2.18e-4, orders 3.12 and 3.84, with the
    fourth-order viscous operator and the low-Mach flux (2.74e-2, 3.12e-3, 2.19e-4 with ssprk3 and
    the paper's NAD bounds); the paper's scheme gave 2.6 on the first rung. 2.5 is the target the
    scheme is held to."""
    coarse = taylor_green[0.04]["errors"]["velocity"]["L2"]
    fine = taylor_green[0.02]["errors"]["velocity"]["L2"]
    order = math.log(coarse / fine) / math.log(2.0)
    assert order >= 2.5, (coarse, fine, order)


def test_taylor_green_kinetic_energy_within_its_discretisation_error(taylor_green):
    """The same ladder's kinetic-energy error at t* = 1: -7.5% at dx = 1/25, -0.88% at 1/50,
    +0.048% at 1/100 (the paper's scheme: -30% and -3.4%). At 1/50 the scheme must stay within
    the 1% the case is judged on at every snapshot, and may gain no more energy than the finer
    rung's measured +0.05% (the sign flips between 1/50 and 1/100): 0.1%."""
    series = taylor_green[0.02]["time_series"]
    for row in series:
        assert -0.01 <= row["ke_error"] <= 1e-3, row
        assert row["max_speed"] <= row["max_speed_exact"] * (1 + 1e-3), row
    assert series[-1]["t_star"] == pytest.approx(1.0)


def test_taylor_green_on_a_jittered_lattice_stays_within_the_targets(tmp_path):
    """The vortex on particles each moved at random by up to 0.3 of the spacing per coordinate
    (particles.jitter), with MOOD on: the kinetic energy within the issue's 2% (its dx = 1/100 target, at dx =
    1/50) and the velocity within 1% of the peak speed. Measured: -1.54% and 7.9e-3, against -0.88% and 3.1e-3
    on the lattice. It needs the NAD's absolute tolerance at 1e-3: at the paper's 1e-4 the layout's acoustic noise
    (pressure L2 3.4e-2) trips it, 7% of the particles fall to order 1 every step, whose sound-speed dissipation
    loses 86% of the energy by t* = 1 at a jitter of 0.1. With the kernel's pair weights, whose open sums make the
    zero-order term a mass source (-6.5e-4 by t* = 1 here)."""
    result, report = run_case(tmp_path, TG, "particles.jitter=0.3", "mood.nad_absolute=1e-3",
                              'scheme.pair_weights="kernel"')
    errors = report["errors"]
    assert abs(errors["kinetic_energy"]["final"]) < 0.02, errors["kinetic_energy"]
    assert errors["velocity"]["L2"] < 1e-2, errors["velocity"]
    assert result.summary["mood"]["mean_fallback_fraction"] < 1e-3, result.summary["mood"]
    assert result.summary["mass"]["relative_change"] < -1e-4  # the run's summary shows the loss
    # and so does the comparison, from the snapshots
    assert report["conservation"]["mass_change"] == pytest.approx(result.summary["mass"]["relative_change"],
                                                                  abs=1e-12)


def test_taylor_green_on_a_jittered_lattice_keeps_its_mass_with_closed_pair_weights(tmp_path):
    """The same vortex with the pair weights closed (the default): mass to round-off, the kinetic energy within
    the issue's dx = 1/50 target (10%; measured -2.09%, against -1.54% with the kernel's weights: closing the sums
    moves the pairs' first moments a little further off, 7.6% against 7.0% on average, docs/schemes.md)."""
    result, report = run_case(tmp_path, TG, "particles.jitter=0.3", "mood.nad_absolute=1e-3")
    assert result.summary["pair_weights"]["closure"]["open_sum_after"] < 1e-11
    run = load_run(result.run_dir)
    first, last = run.snapshots[0], run.snapshots[-1]
    mass = [np.sum(s.fields["density"] * s.fields["volume"]) for s in (first, last)]
    assert abs(mass[1] / mass[0] - 1.0) < 1e-12
    assert abs(result.summary["mass"]["relative_change"]) < 1e-12
    assert abs(report["conservation"]["mass_change"]) < 1e-12
    assert abs(report["errors"]["kinetic_energy"]["final"]) < 0.1, report["errors"]["kinetic_energy"]
    assert result.summary["mood"]["mean_fallback_fraction"] < 1e-3, result.summary["mood"]


@pytest.mark.slow
def test_taylor_green_order_holds_to_dx_100(tmp_path, taylor_green):
    _, report = run_case(tmp_path, TG, "particles.spacing=0.01", "output.every=0.5")
    fine = report["errors"]["velocity"]["L2"]
    order = math.log(taylor_green[0.02]["errors"]["velocity"]["L2"] / fine) / math.log(2.0)
    assert order >= 2.5, order  # measured 3.83


def _slip_of_the_series(params: dict, rows: int, t: float) -> dict:
    """What the no-slip check gives for the exact solution at the particle rows: its own extrapolation error."""
    from sphale_cli.reference.analytic import couette_velocity, poiseuille_velocity
    L = params["L"]
    y = (np.arange(rows) + 0.5) * L / rows
    if params["flow"] == "couette":
        u, walls = couette_velocity(y, t, L, params["plate_velocity"], params["nu"]), (0.0, params["plate_velocity"])
    else:
        u, walls = poiseuille_velocity(y, t, L, params["fx"], params["nu"]), (0.0, 0.0)
    at_wall = (np.polyval(np.polyfit(y[:3], u[:3], 2), 0.0), np.polyval(np.polyfit(y[-3:], u[-3:], 2), L))
    return {side: (value - wall) / params["peak_speed"] for side, value, wall in zip(("bottom", "top"), at_wall, walls)}


@pytest.mark.parametrize("flow", ["couette", "poiseuille"])
def test_channel_flows_converge_to_their_series_with_no_slip(tmp_path, flow):
    """u(y, t = 1 s) against eq. 17 / eq. 18 at dx = L/20 and L/40: the error must fall at
    least at first order (the viscous operator is second order in the interior) and the
    wall must hold: the parabola through the three rows nearest each wall meets it where the
    series' own parabola does, up to the row errors times the extrapolation's weights
    (15/8, -5/4, 3/8 for rows at dy/2, 3dy/2, 5dy/2: 3.5 in all)."""
    errors = {}
    for rows in (20, 40):
        _, report = run_case(tmp_path / str(rows), f"cases/ci/{flow}_re10.toml", f"particles.count=[{rows // 2}, {rows}]",
                             "time.end=1.0", "output.every=0.5")
        errors[rows] = report["errors"]["velocity"]["Linf"]
        exact = _slip_of_the_series(report["parameters"], rows, report["time"])
        for side in ("bottom", "top"):
            slip = report["wall_slip"][side]
            assert abs(slip - exact[side]) <= 3.5 * errors[rows], (rows, side, slip, exact[side], errors[rows])
    order = math.log(errors[20] / errors[40]) / math.log(2.0)
    assert order >= 1.0, (errors, order)
    assert errors[40] < 0.01, errors


def test_couette_reaches_the_linear_profile(tmp_path):
    _, report = run_case(tmp_path, "cases/ci/couette_re10.toml", "time.end=8.0", "output.every=8.0")
    # the series' transient at t = 8 s is exp(-nu pi^2 t) = 4e-4 of the plate speed: what is left is the scheme's
    assert report["errors"]["velocity"]["Linf"] < 1e-3, report["errors"]


def test_cavity_spins_up_its_primary_vortex_without_blowing_up(tmp_path):
    result, report = run_case(tmp_path, "cases/ci/cavity_re100.toml", "particles.count=[20, 20]", "time.end=5.0",
                              "output.every=5.0")
    final = load_run(result.run_dir).fields
    assert all(np.all(np.isfinite(v)) for v in final.values())
    lines = report["centrelines"]
    u_mid = np.interp(0.5, lines["y"], lines["u"])
    v_left = np.interp(0.25, lines["x"], lines["v"])
    v_right = np.interp(0.75, lines["x"], lines["v"])
    assert u_mid < 0.0 < v_left and v_right < 0.0, (u_mid, v_left, v_right)
    assert np.abs(final["velocity"]).max() < 1.5  # the lid moves at 1
    # t = 5 s is far from the steady state the case asks for (1e-4 /s): the run ends on its clock and says so
    assert result.status == "completed" and "not steady: the last change rate" in result.message, result.message


def test_cavity_reaches_a_steady_state_that_matches_ghia(tmp_path):
    """The shipped test-sized cavity at 20 x 20 must stop on its own steady-state test (1e-4 /s)
    with its mass intact. Its centreline error against Ghia is bounded by what it measured at
    30 x 30 (RMS 8.1e-3 / 6.9e-3) scaled by the second-order ratio (30/20)^2 = 2.25, with the
    3.5e-2 / 2.8e-2 the paper's scheme reaches at 30 x 30 well outside."""
    result, report = run_case(tmp_path, "cases/ci/cavity_re100.toml", "particles.count=[20, 20]", "output.every=60.0")
    assert result.status == "steady", result.message
    fields = load_run(result.run_dir).fields
    assert all(np.all(np.isfinite(v)) for v in fields.values())
    errors = report["errors"]
    assert errors["u_centreline"]["rms"] < 2.25 * 8.1e-3, errors
    assert errors["v_centreline"]["rms"] < 2.25 * 6.9e-3, errors


MOOD_CAVITY = ("cases/ci/cavity_re100.toml", "particles.count=[20, 20]", "output.every=60.0", "mood.enabled=true",
               "mood.nad_absolute=1e-2")
SMOOTHED = ("time.residual_smoothing.coefficient=2.0", "time.integrator='ssprk43'", "time.cfl=4.0")


@pytest.fixture(scope="module")
def mood_cavity(tmp_path_factory):
    """The 20 x 20 cavity with MOOD on from rest at nad_absolute = 1e-2, plain (the case's SSP RK3 at CFL 0.4) and
    with smoothed rates at ten times the step. Their steady states are not the same: the corners fall back in two
    of three stages and in three of four, and the NAD's violation there grows with the step (docs/schemes.md,
    "MOOD and the step")."""
    tmp = tmp_path_factory.mktemp("mood_cavity")
    return {"plain": run_case(tmp, *MOOD_CAVITY), "smoothed": run_case(tmp, *MOOD_CAVITY, *SMOOTHED)}


# the impulsive start at ten times the step: its first four steps (to t = 0.14 s) lower up to 30 particles along the
# lid, where the shear layer forms within one step
@pytest.mark.parametrize("stepping, settled_after", [("plain", 0.0), ("smoothed", 0.2)])
def test_cavity_with_mood_on_from_rest_reaches_its_steady_state_with_only_the_lid_corners_at_order_1(mood_cavity,
                                                                                                   stepping,
                                                                                                   settled_after):
    """MOOD on from rest, with the NAD's absolute tolerance at 1e-2 of the initial magnitudes instead of the paper's
    1e-4: the NAD no longer flags the spin-up's new extrema, only the two particles at the lid's ends, where the
    velocity jumps from the lid's to the wall's (the paper's Fig. 21 corners). Those two stay at order 1 and
    everything else at order 3, and the run stops on its own steady-state test with the mass of a closed box. Its
    error against Ghia is held to the MOOD-free test's bounds above; with the paper's tolerance 17% of the
    particles fall back and the centreline RMS is 7.4e-2 (docs/schemes.md, "MOOD in the cavity"). The same with
    smoothed rates, where each MOOD recomputation smooths the whole field again."""
    result, report = mood_cavity[stepping]
    assert result.status == "steady", result.message
    fields = load_run(result.run_dir).fields
    assert all(np.all(np.isfinite(v)) for v in fields.values())
    fallen = fields["position"][fields["order"] < 3]
    assert sorted(map(tuple, np.round(fallen * 20 - 0.5).astype(int))) == [(0, 19), (19, 19)], fallen
    fallbacks = [e["fallbacks"] for e in _log(result) if "fallbacks" in e and e["time"] > settled_after]
    assert len(fallbacks) > 0.9 * result.summary["steps"] and max(fallbacks) <= 2, max(fallbacks)
    assert abs(float(fields["density"] @ fields["volume"]) - 1.0) < 1e-12
    errors = report["errors"]
    assert errors["u_centreline"]["rms"] < 2.25 * 8.1e-3, errors
    assert errors["v_centreline"]["rms"] < 2.25 * 6.9e-3, errors


def test_the_re400_cavity_with_mood_on_ends_in_the_steady_state_of_its_scheme_without_mood(tmp_path):
    """The Re 400 case as it ships (wall-curvature ghosts, beta 1.5, smoothed and preconditioned pseudo-time, MOOD on
    at nad_absolute = 1e-2) at 20 x 20: MOOD lowers particles along the lid in the impulsive start's first steps
    only, ends with every particle at order 3, and so in the steady state of the same scheme without MOOD. Each run
    stops below the case's 1e-5 /s, and its slowest mode decays at lambda (the smallest steady_decay_rate the
    MOOD-free run logs, about 0.23 /s), so each stands within 1e-5 / lambda of that state (volume-weighted L2 over
    the norm) and the two within twice that. Measured 5.4e-6."""
    runs = {mood: run_case(tmp_path, "cases/cavity_re400.toml", "particles.count=[20, 20]", "output.every=100.0",
                           f"mood.enabled={mood}")[0] for mood in ("true", "false")}
    assert all(r.status == "steady" for r in runs.values()), [r.message for r in runs.values()]
    lowered = [e for e in _log(runs["true"]) if e.get("fallbacks")]
    assert lowered and max(e["time"] for e in lowered) < 0.5, lowered
    with_mood, without = (load_run(runs[k].run_dir).fields for k in ("true", "false"))
    assert np.all(with_mood["order"] == 3)
    decay = min(e["steady_decay_rate"] for e in _log(runs["false"]) if "steady_decay_rate" in e)
    volume = without["volume"][:, None]
    distance = np.sqrt(np.sum(volume * (with_mood["velocity"] - without["velocity"]) ** 2)
                       / np.sum(volume * without["velocity"] ** 2))
    assert distance < 2 * 1e-5 / decay, (distance, decay)
    assert abs(float(with_mood["density"] @ with_mood["volume"]) - 1.0) < 1e-12


def test_cavity_with_the_wall_curvature_ghosts_reaches_its_steady_state_with_its_mass(tmp_path):
    """The ghosts of the Re 400 and Re 1000 cases (the curvature at the wall, from the first two rows) on the
    test-sized cavity: it stops on its steady-state test with finite fields and the mass it started with, a closed
    box's. Their accuracy is not judged here: at 20 x 20 the wall layers are two particles thick and the
    extrapolation is worse than the source's own curvature (docs/schemes.md); the continuation itself is checked
    on a cubic profile above, and the 100 x 100 cavities by make reproduce."""
    result, report = run_case(tmp_path, "cases/ci/cavity_re100.toml", "particles.count=[20, 20]", "output.every=60.0",
                              "scheme.wall_extrapolation='wall_curvature'")
    assert result.status == "steady", result.message
    fields = load_run(result.run_dir).fields
    assert all(np.all(np.isfinite(v)) for v in fields.values())
    assert abs(float(fields["density"] @ fields["volume"]) - 1.0) < 1e-12


def test_antisymmetric_ghosts_carry_a_linear_shear_through_the_wall():
    """u = a y with the wall at y = 0 at rest: u_G = -u_F is the same linear field beyond the
    wall, so MLS gradients next to the wall are exact and the ghosts' own are a."""
    case = load_case("cases/ci/couette_re10.toml")
    sim = assemble(case)
    state = sim.initial
    a = 0.7
    x = state.x
    walls = (Wall(axis=1, position=0.0, inward=1.0, velocity=np.zeros(2)),)
    geo = build_geometry(x, state.V, sim.physics, sim.domain, walls=walls)
    prim = np.column_stack([np.ones(len(x)), a * x[:, 1], np.zeros(len(x))])
    U = prim.copy()
    U[:, 1:] *= prim[:, :1]
    prim_all, *_ = extend_fields(geo.ghosts, prim, U, state.V, np.zeros(len(x)), np.ones(len(x)), False)
    grad, hess = apply_operators(geo.start, geo.index, geo.grad_w, geo.hess_w, prim_all, True)
    grad_all, _ = extend_slopes(geo.ghosts, grad, hess)
    near = x[:, 1] < 0.5 * case.particles.bounds[1][1]
    assert np.allclose(grad[near, 1, 1], a, rtol=1e-10), grad[near, 1, 1]
    assert np.allclose(grad_all[len(x):, 1, 1], a, rtol=1e-10)
    assert np.allclose(prim_all[len(x):, 1], a * geo.ghosts.position[:, 1], rtol=1e-12)


@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_wall_curvature_ghosts_continue_a_cubic_wall_profile_exactly(jitter):
    """u = y + b y^2 (1 - y) meets both plates of the Couette channel (0 at y = 0, the lid's 1 at y = 1). Its
    continuation through a wall is u(-d) = 2 u_W - u(d) + d^2 u_yy(wall) + O(d^4), exactly so for a cubic:
    given the exact Hessian, the wall_curvature ghosts (the wall's curvature, extrapolated linearly from the
    first two rows) carry the profile itself, while the source's own curvature ("quadratic") is off by
    |u_yyy| d^3 = 6 b d^3, which is what a boundary layer a few particles thick makes of the order of the wall
    speed. Jittered by up to 0.2 spacings the particles form no rows, and the two nearest the points 0.5 and
    1.5 spacings inside the wall still extrapolate a linear curvature exactly."""
    case = load_case("cases/ci/couette_re10.toml", ["scheme.wall_extrapolation='wall_curvature'"])
    sim = assemble(case)
    x, n = sim.initial.x.copy(), sim.initial.V.size
    spacing = float(np.sqrt(sim.initial.V[0]))
    x += jitter * spacing * np.random.default_rng(3).uniform(-1.0, 1.0, x.shape)
    geo = build_geometry(x, sim.initial.V, sim.physics, sim.domain, walls=sim.integrator.walls)
    plane = geo.ghosts.normal_axis >= 0
    assert np.all(geo.wall_rows.w_second[plane] != 0.0)  # every plane ghost found its two rows
    b = 0.8

    def u(y):
        return y + b * y * y * (1.0 - y)

    hessian = np.zeros((n, 2, 3))
    hessian[:, 0, 2] = b * (2.0 - 6.0 * x[:, 1])
    prim = np.column_stack([np.ones(n), u(x[:, 1]), np.zeros(n)])
    U = prim.copy()
    ghosts = geo.ghosts
    exact = u(ghosts.position[:, 1])
    d = 0.5 * np.abs(ghosts.span[:, 1])
    for rows, error in ((geo.wall_rows, np.zeros(ghosts.count)), (own_curvature_rows(ghosts), 6.0 * b * d ** 3)):
        bend = wall_bend(ghosts, hessian, rows)
        prim_all, *_ = extend_fields(ghosts, prim, U, sim.initial.V, np.zeros(n), np.ones(n), False, bend)
        assert np.allclose(np.abs(prim_all[n:, 1] - exact), error, rtol=1e-9, atol=1e-12)
        assert np.all(prim_all[n:, 2] == 0.0)


def test_a_stiffened_gas_ghost_keeps_its_source_s_density_pressure_and_internal_energy():
    """The mirror image changes the velocity only: rho, p, c and the internal energy rho E - rho |u|^2 / 2
    are the source's, on plane-wall and corner ghosts alike, and the momentum is rho u_G."""
    rng = np.random.default_rng(4)
    x = rng.random((40, 2))
    walls = [Wall(0, 0.0, 1.0, np.zeros(2)), Wall(1, 1.0, -1.0, np.array([1.0, 0.0]))]
    ghosts = make_ghosts(x, walls, 0.3)
    assert np.any(ghosts.normal_axis < 0)  # corner ghosts too
    rho, velocity, internal = 1.0 + rng.random(40), rng.standard_normal((40, 2)), 2.0 + rng.random(40)
    U = np.column_stack([rho, rho[:, None] * velocity, internal + 0.5 * rho * (velocity ** 2).sum(axis=1)])
    p, c = rng.random(40), 1.0 + rng.random(40)
    prim = np.column_stack([rho, velocity, p])
    prim_all, U_all, V_all, p_all, c_all = extend_fields(ghosts, prim, U, np.ones(40), p, c, True)
    src, g = ghosts.source, slice(40, None)
    u_g = ghosts.offset + ghosts.sign[:, None] * velocity[src]
    assert np.array_equal(prim_all[g, 0], rho[src]) and np.array_equal(p_all[g], p[src])
    assert np.array_equal(c_all[g], c[src]) and np.array_equal(prim_all[g, 3], p[src])
    assert np.array_equal(prim_all[g, 1:3], u_g)
    assert np.allclose(U_all[g, 1:3], rho[src, None] * u_g, rtol=1e-15)
    ghost_internal = U_all[g, 3] - 0.5 * U_all[g, 0] * (prim_all[g, 1:3] ** 2).sum(axis=1)
    assert np.allclose(ghost_internal, internal[src], rtol=1e-13)
    assert np.array_equal(prim_all[:40], prim) and np.array_equal(U_all[:40], U)


def test_ghosts_exist_only_where_walls_do():
    x = np.random.default_rng(1).random((50, 2))
    assert make_ghosts(x, [], 0.2).count == 0
    walls = [Wall(0, 0.0, 1.0, np.zeros(2)), Wall(1, 0.0, 1.0, np.zeros(2))]
    g = make_ghosts(x, walls, 0.2)
    corner = np.sum((x[:, 0] < 0.2) & (x[:, 1] < 0.2))
    assert g.count == np.sum(x[:, 0] < 0.2) + np.sum(x[:, 1] < 0.2) + corner
    assert np.all((g.position[:, 0] < 0) | (g.position[:, 1] < 0))


def test_an_inviscid_scene_has_no_viscous_machinery():
    inviscid = assemble(load_case(TG, ["fluid.viscosity=0.0", 'reference = { kind = "none" }']))
    viscous = assemble(load_case(TG))
    assert not inviscid.integrator.viscous and inviscid.integrator._dVU_viscous is None
    assert viscous.integrator.viscous
    state = inviscid.initial
    inviscid.integrator.step(state, 1e-4)
    assert "viscous" not in inviscid.integrator.timer.seconds
    assert inviscid.integrator.fixed_geometry.ghosts is None


def test_ghosts_are_written_only_on_request_and_never_as_fluid(tmp_path):
    from sphale_cli.io import read_run
    for flag in ("false", "true"):
        case = load_case("cases/ci/couette_re10.toml", [f"output.ghosts={flag}", "time.end=0.02",
                                                       'output.formats=["hdf5"]'])
        result = run_simulation(assemble(case), tmp_path / flag, case_to_toml(case))
        final = read_run(result.run_dir / "run.h5").final.fields
        assert final["position"].shape[0] == 200  # fluid only, whatever the flag
        assert ("ghost_position" in final) == (flag == "true")
    top = final["ghost_position"][:, 1] > 1.0
    source = final["ghost_source"][top]
    expected = 2.0 * np.array([1.0, 0.0]) - final["velocity"][source]  # eq. 19 with the moving plate
    assert np.allclose(final["ghost_velocity"][top], expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("frame", ["eulerian", "lagrangian"])
def test_walls_without_corners_conserve_mass(frame):
    """Mirror ghosts pair up across a plane wall: the pair (i, ghost of s) is the mirror image
    of (s, ghost of i), and their mass fluxes cancel exactly (static or tangentially moving wall).
    In the Lagrangian frame the mass row's frame velocity comes from the same slip image, so it
    mirrors with the states: with the no-slip ghost's velocity there the channel lost 8e-6 of its
    mass in 3,000 steps (cases/poiseuille_re10_lagrangian.toml)."""
    case = load_case("cases/ci/couette_re10.toml", [f'frame.kind="{frame}"'])
    sim = assemble(case)
    state = sim.initial
    mass0 = state.VU[:, 0].sum()
    for _ in range(200):
        state, _ = sim.integrator.step(state, sim.integrator.stable_dt(state, 0.4, 0.125))
    assert abs(state.VU[:, 0].sum() / mass0 - 1.0) < 1e-13


def test_box_corners_conserve_mass():
    """The mass row of every ghost pair comes from the slip image, which reflects the whole pair onto
    its partner (ghosts.py): a closed box with a moving lid keeps its mass to round-off. With the
    no-slip image in the mass row the 20 x 20 cavity lost 7e-4 of its mass per second."""
    case = load_case("cases/ci/cavity_re100.toml", ["particles.count=[20, 20]"])
    sim = assemble(case)
    state, t = sim.initial, 0.0
    mass0 = state.VU[:, 0].sum()
    while t < 1.0:
        dt = sim.integrator.stable_dt(state, 0.4, 0.125)
        state, _ = sim.integrator.step(state, dt)
        t += dt
    assert abs(state.VU[:, 0].sum() / mass0 - 1.0) < 1e-13


@pytest.mark.parametrize("extrapolation, operator, bound", [
    ("quadratic", "hessian", 1e-9),    # exact: the smooth continuation and the quartic Hessian
    ("wall_curvature", "hessian", 1e-9),  # the same: the curvature is the same on every row
    ("linear", "hessian", None),       # the kink of eq. 19's mirror: the residual the bend removes
])
def test_the_exact_poiseuille_profile_is_a_discrete_steady_state(extrapolation, operator, bound):
    """u = f y (L - y) / (2 nu) balances the body force exactly. With the quadratic wall extrapolation
    the ghosts continue it smoothly and the quartic Hessian is exact on it, so every rate vanishes
    to round-off once the bend (one stage late, a contracting fixed-point iteration) has converged on
    the profile's curvature; with eq. 19's mirror the wall rows keep a residual of the order of the
    body force."""
    case = load_case("cases/ci/poiseuille_re10.toml", [f"scheme.wall_extrapolation='{extrapolation}'",
                                                       f"scheme.viscous_operator='{operator}'"])
    sim = assemble(case)
    y = sim.initial.x[:, 1]
    force, nu = case.fluid.body_force[0], case.fluid.viscosity

    def exact():
        state = sim.initial.copy()
        state.VU[:, 1] = state.VU[:, 0] * force * y * (1.0 - y) / (2.0 * nu)
        return state

    dt = 1e-6
    for _ in range(60):  # the bend converges on the profile's curvature (about 0.9 per stage)
        sim.integrator.step(exact(), dt)
    state, _ = sim.integrator.step(exact(), dt)
    residual = np.abs(state.U[:, 1] - exact().U[:, 1]).max() / (dt * force)
    if bound is not None:
        assert residual < bound, residual
    else:
        assert residual > 1e-2, residual


def test_couette_start_keeps_its_rows_uniform(tmp_path):
    """The shipped Couette case (low-Mach flux, Hessian viscous operator, quadratic walls) at dx = L/40
    to t = 8 s: every row of particles must move as one. Without the viscous damping speed
    (scheme.viscous_damping = 0) a grid-scale wave grew near the fixed wall between t = 4 and 8 s
    until rows spread by 0.1 of the plate speed; with it the spread is round-off and the profile
    matches the series to 5e-7 (bound 1e-5)."""
    _, report = run_case(tmp_path, "cases/couette_re10.toml", "time.end=8.0", "output.every=8.0")
    final = report["profiles"][-1]
    assert max(final["u_spread"]) < 1e-6, max(final["u_spread"])
    assert report["errors"]["velocity"]["Linf"] < 1e-5, report["errors"]


@pytest.fixture(scope="module")
def coarse_vortex_ssprk3(tmp_path_factory):
    """The coarsest Taylor-Green rung with the paper's integrator and NAD: the reference of the next test."""
    return run_case(tmp_path_factory.mktemp("tg_ssprk3"), TG, "particles.spacing=0.04", "output.every=0.25",
                    'time.integrator="ssprk3"', "time.cfl=0.4", 'mood.nad_bounds="stage"')[1]


@pytest.mark.parametrize("nad_bounds", ["stage", "stage_and_step"])
def test_ssprk43_keeps_the_coarse_vortex_at_top_order_with_bounds_over_the_step_start(tmp_path, taylor_green,
                                                                                      coarse_vortex_ssprk3, nad_bounds):
    """ssprk43's third stage is 2/3 y0 + 1/3 (y2 + dt/2 L(y2)): a blend of the step's start and a state a step
    and a half ahead. A decaying extremum leaves the bounds of y2's neighbourhood there, so the paper's NAD
    (bounds from the stage's input alone) flags the coarse vortex: at dx = 1/25, CFL 0.8, 13% of the particles
    fall to order 1 and 99.6% of the kinetic energy is gone by t* = 1. Bounds over both states are the range
    a convex blend can reach; with them nothing is flagged. The energy error is then the three-stage run's:
    measured -7.5291% for ssprk43 at 0.8 and for ssprk3 at 0.4 with either bounds, -7.5870% for ssprk3 with
    the paper's (which flags 1e-4 of the particle-steps). 1e-3 of the energy is that gap with room; the space
    error it sits on is 7.5%."""
    if nad_bounds == "stage_and_step":
        # the CI case as shipped, so the taylor_green fixture's coarse rung is this run
        case = load_case(TG)
        assert (case.time.integrator, case.time.cfl, case.mood.nad_bounds) == ("ssprk43", 0.8, "stage_and_step")
        report = taylor_green[0.04]
    else:
        _, report = run_case(tmp_path, TG, "particles.spacing=0.04", "output.every=0.25",
                             'time.integrator="ssprk43"', "time.cfl=0.8", f'mood.nad_bounds="{nad_bounds}"')
    energy = report["errors"]["kinetic_energy"]["final"]
    if nad_bounds == "stage":
        assert report["mood"]["mean_fallback_fraction"] > 0.05, report["mood"]
        assert energy < -0.5
    else:
        assert report["mood"]["mean_fallback_fraction"] == 0.0, report["mood"]
        reference = coarse_vortex_ssprk3["errors"]["kinetic_energy"]["final"]
        assert energy == pytest.approx(reference, abs=1e-3), (energy, reference)
