"""Implicit residual smoothing for steady runs: on a periodic lattice a Fourier mode of the rates is an eigenvector
of the neighbour average, damped by the Jacobi recurrence of its eigenvalue; constants and totals are kept; a
Couette start-up reaches the same steady profile in far fewer steps; MOOD's recomputations smooth the whole field
again; and the case refuses what it cannot do."""
import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import CaseError, load_case
from sphale_cli.numerics.smoothing import smooth_rates, smoothing_neighbours


def fixed_geometry(path, *overrides):
    sim = assemble(load_case(path, list(overrides)))
    return sim.integrator.fixed_geometry, sim.initial


def smoothed(geo, state, rates, eps, sweeps):
    V = state.V
    neighbours = smoothing_neighbours(geo.start, geo.index, geo.kern, geo.self_kern, V)
    dVU = rates * V[:, None]
    smooth_rates(neighbours, V, eps, sweeps, dVU, np.empty((3,) + dVU.shape))
    return dVU / V[:, None]


@pytest.mark.parametrize("mode", [(1, 0), (3, 2), (12, 5), (25, 25), (25, 0)])
@pytest.mark.parametrize("eps, sweeps", [(2.0, 2), (4.0, 4), (2.0, 80)])
def test_a_lattice_fourier_mode_is_damped_by_the_jacobi_recurrence_of_its_neighbour_average(mode, eps, sweeps):
    """A 50 x 50 periodic lattice (Taylor-Green's, dx = 1/50): every particle sees the same neighbour offsets d,
    so cos(k . x) is an eigenvector of the top-hat average with eigenvalue a = mean_d cos(k . d), computed here
    from the offsets alone. m Jacobi sweeps from Rs = R multiply the mode by g_m, g_0 = 1,
    g_(m+1) = (1 + eps a g_m) / (1 + eps); many sweeps reach the implicit system's 1 / (1 + eps (1 - a))."""
    geo, state = fixed_geometry("cases/ci/taylor_green_re100_dx50.toml")
    x = state.x
    k = 2.0 * np.pi * np.array(mode, dtype=float)  # the box is [0, 1]^2
    field = np.cos(x @ k)
    rates = np.column_stack([field, 0.5 * field, -2.0 * field])
    offsets = geo.disp[geo.start[0]:geo.start[1]]
    inside = geo.kern[geo.start[0]:geo.start[1]] > 1e-9 * geo.self_kern[0]
    average = np.cos(offsets[inside] @ k).mean()
    gain = 1.0
    for _ in range(sweeps):
        gain = (1.0 + eps * average * gain) / (1.0 + eps)
    if sweeps == 80:
        assert gain == pytest.approx(1.0 / (1.0 + eps * (1.0 - average)), rel=1e-12)
    result = smoothed(geo, state, rates, eps, sweeps)
    assert np.abs(result - gain * rates).max() < 1e-12
    if mode == (25, 25):  # the checkerboard: damped about 1 + eps times, as the module says
        assert abs(average) < 0.1 and gain < 1.2 / (1.0 + eps)
    if mode == (1, 0):
        # the box-scale mode is slowed too, by about eps (1 - a) ~ eps k^2 R^2 / 8 (R the support's radius, 4 dx):
        # 6% at eps = 2 here, and less for finer layouts; it is this that lengthens the pseudo-time to steady
        assert 1.0 - average == pytest.approx(k[0] ** 2 * (4.0 / 50.0) ** 2 / 8.0, rel=0.25)
        assert gain > 1.0 / (1.0 + 1.2 * eps * k[0] ** 2 * (4.0 / 50.0) ** 2 / 8.0)


def test_constant_rates_are_unchanged_and_the_volume_weighted_totals_are_kept_beside_walls():
    """Beside walls the top-hat average sees fewer (fluid) neighbours and the truncated sweeps do not conserve
    sum V R by themselves; the uniform correction keeps each column's total to round-off."""
    geo, state = fixed_geometry("cases/cavity_re100.toml", "particles.count=[30, 30]")
    rng = np.random.default_rng(7)
    rates = rng.normal(size=(state.V.size, 3))
    result = smoothed(geo, state, rates, 3.0, 3)
    V = state.V
    scale = np.abs(V[:, None] * rates).sum(axis=0)
    assert np.all(np.abs(V @ result - V @ rates) < 1e-13 * scale)
    assert np.abs(result).max() < 0.7 * np.abs(rates).max()  # noise is damped
    constant = np.tile([1.5, -0.25, 3.0], (V.size, 1))
    assert np.abs(smoothed(geo, state, constant, 3.0, 3) - constant).max() < 1e-13


def test_couette_with_smoothed_rates_reaches_the_same_linear_profile_in_fewer_than_half_the_steps(
        tmp_path, plain_couette, couette_steady):
    """Couette Re 10 (nu = 0.1, L = 1): its slowest mode decays at nu pi^2 / L^2 = 0.987 /s, so a state whose
    velocity changes at the tolerance's rate r (1e-6 /s) is about r / 0.987 of the plate speed from u = y,
    smoothed or not. The smooth modes relax per unit of pseudo-time as before, and eps = 2 allows three times
    the step. (The plain run keeps MOOD on: nothing is flagged in this smooth flow, so its steps are those of
    MOOD off.) Measured: plain 4,123 steps (t = 15.0 s), L-inf 2.34e-7; smoothed 1,471 steps (t = 16.1 s),
    L-inf 2.24e-7."""
    plain, plain_fields = plain_couette
    fast, fields = couette_steady(tmp_path, "smoothed", "mood.enabled=false", "time.residual_smoothing.coefficient=2.0",
                                  "time.cfl=1.2")
    bound = 1e-6 / 0.987
    for f in (plain_fields, fields):
        assert np.abs(f["velocity"][:, 0] - f["position"][:, 1]).max() < bound
    assert fast.summary["steps"] < 0.5 * plain.summary["steps"], (fast.summary["steps"], plain.summary["steps"])
    # a closed channel: the total mass is the start's, to round-off over the steps
    rho, V = fields["density"], fields["volume"]
    assert abs((rho * V).sum() - 0.5) < 1e-12 * fast.summary["steps"]


def test_mood_over_smoothed_rates_ends_where_one_evaluation_at_its_final_orders_ends():
    """A smoothed rate depends on the raw rates of every neighbour within the sweeps' reach, so when MOOD lowers some
    orders and solves their neighbourhoods again, the whole field is smoothed again from the raw rates with those
    rows replaced. The stage's candidate must then be the one a single evaluation at MOOD's final orders gives, bit
    for bit. The 20 x 20 cavity's first stage from rest at CFL 4 (eps = 2), where MOOD lowers particles along the
    lid, against an integrator without MOOD whose MLS fits are marked failed at exactly those particles, so that
    they start (and stay) at order 1. Smoothing only the first evaluation made this run's density negative by its
    third step."""
    overrides = ["particles.count=[20, 20]", "mood.nad_absolute=1e-2", "time.residual_smoothing.coefficient=2.0",
                 "time.integrator='ssprk43'", "time.cfl=4.0"]
    case = load_case("cases/ci/cavity_re100.toml", overrides + ["mood.enabled=true"])
    sim = assemble(case)
    state = sim.initial
    dt = sim.integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl)
    candidate, order, recomputations, _ = sim.integrator._stage(state, state, dt, 0.0, 1.0)
    lowered = order < 3
    assert recomputations > 0 and lowered.any(), "set-up: MOOD lowered nothing (recomputation not exercised)"
    once = assemble(load_case("cases/ci/cavity_re100.toml", overrides + ["mood.enabled=false"])).integrator
    once.fixed_geometry.mls_ok[lowered] = False
    candidate_once, order_once, _, _ = once._stage(state, state, dt, 0.0, 1.0)
    assert np.array_equal(order_once, order)
    assert np.array_equal(candidate_once.VU, candidate.VU)


@pytest.mark.parametrize("overrides, message", [
    (["mood.enabled=false", "time.residual_smoothing.coefficient=1.0"],
     "time.residual_smoothing.coefficient = 1 needs time.steady_tolerance"),
    (["mood.enabled=false", "time.steady_tolerance=1e-3", "time.residual_smoothing.coefficient=1.0",
      "time.integrator='ssprk3'", "time.cfl=2.5"],
     r"time.cfl = 2.5 is not allowed: with integrator = 'ssprk3' it must lie in \(0, 2\]"),
])
def test_smoothing_outside_a_steady_run_or_past_its_cfl_limit_is_an_error_naming_the_field(overrides, message):
    with pytest.raises(CaseError, match=message):
        load_case("cases/ci/taylor_green_re100_dx50.toml", overrides)


def test_smoothing_in_the_lagrangian_frame_is_an_error():
    with pytest.raises(CaseError, match="needs frame.kind = 'eulerian'"):
        load_case("cases/ci/taylor_green_re100_dx50.toml", ['frame={kind="lagrangian"}', "mood.enabled=false",
                                                           "time.steady_tolerance=1e-3",
                                                           "time.residual_smoothing.coefficient=1.0"])
