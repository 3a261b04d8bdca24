"""The viscous step's bound from the Hessian operator itself (Integrator.operator_viscous_step): the integrators'
real-axis stability limits, the operator's largest eigenvalue against its Fourier symbol on a lattice, that the
bound leaves the step of every shipped viscous case at the paper's kernel as it was, and that it keeps a narrow
kernel at low Reynolds number stable."""
import glob

import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case
from sphale_cli.numerics.integrate import SSPRK3, SSPRK43, real_axis_limit
from sphale_cli.numerics.mls import build_operators, hessians_at
from sphale_cli.numerics.viscous import (QUARTIC_STIFFNESS_LIMIT, _stress_divergence, stress_divergence_norms,
                                         viscous_spectral_radius)

# the amplification factors R(z) of the two integrators on y' = lambda y, z = lambda dt, lowest power first
AMPLIFICATION = {"ssprk3": [1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0], "ssprk43": [1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 48.0]}


@pytest.mark.parametrize("name, stages", [("ssprk3", SSPRK3), ("ssprk43", SSPRK43)])
def test_real_axis_limit_is_where_the_amplification_factor_first_reaches_one(name, stages):
    """The limit from stepping the stages on a grid of z equals the first negative real root of R(z)^2 = 1, from
    the textbook polynomial."""
    coefficients = np.array(AMPLIFICATION[name])
    roots = []
    for target in (1.0, -1.0):
        shifted = coefficients.copy()
        shifted[0] -= target
        roots += [r.real for r in np.roots(shifted[::-1]) if abs(r.imag) < 1e-12 and r.real < -1e-9]
    assert real_axis_limit(stages) == pytest.approx(-max(roots), abs=2e-4)  # the grid's spacing is 1e-4


def _lattice_symbol_radius(geometry, spacing):
    """The largest eigenvalue magnitude of the 2 x 2 Fourier symbol of lap + grad div, from one particle's quartic
    Hessian weights (every particle of a periodic lattice has the same)."""
    particle = geometry.start.size // 2
    entries = slice(geometry.start[particle], geometry.start[particle + 1])
    weights, offsets = geometry.viscous_hess_w[entries], geometry.disp[entries]
    k = np.linspace(-np.pi / spacing, np.pi / spacing, 97)
    kx, ky = np.meshgrid(k, k)
    wave = np.exp(1j * (kx[..., None] * offsets[:, 0] + ky[..., None] * offsets[:, 1])) - 1.0
    xx, xy, yy = ((weights[:, c] * wave).sum(axis=-1) for c in range(3))
    symbol = np.stack([np.stack([2.0 * xx + yy, xy], axis=-1), np.stack([xy, xx + 2.0 * yy], axis=-1)], axis=-2)
    return float(np.abs(np.linalg.eigvals(symbol)).max())


@pytest.mark.parametrize("beta", [2.0, 1.5])
def test_spectral_radius_on_a_periodic_lattice_is_the_fourier_symbols(beta):
    """Power iteration approaches the radius from below: within 1% of the symbol's (measured: 0.5% at 100
    iterations, dx = 1/25 to 1/100)."""
    spacing = 0.04
    case = load_case("cases/taylor_green_re10.toml",
                     [f"particles.spacing={spacing}", f"scheme.beta={beta}", f"scheme.mls_support={min(3.0, 2 * beta)}"])
    geometry = assemble(case).integrator.fixed_geometry
    radius = viscous_spectral_radius(geometry.start, geometry.index, geometry.viscous_hess_w, np.zeros(0, np.int64),
                                     np.zeros(0), 2)
    exact = _lattice_symbol_radius(geometry, spacing)
    assert 0.99 * exact <= radius <= exact * (1.0 + 1e-9), f"power iteration {radius:.4f}, symbol {exact:.4f}"


VISCOUS_CASES = sorted(f for f in glob.glob("cases/*.toml") + glob.glob("cases/ci/*.toml")
                       if "from_re400" not in f and "blast" not in f and "riemann" not in f)


@pytest.mark.parametrize("case_file", VISCOUS_CASES)
def test_the_operator_bound_never_shortens_a_step_at_the_papers_kernel(case_file):
    """The shipped cases at the paper's kernel (beta = 2) were validated with the h^2 bound alone; both bounds scale
    with each particle's rho / mu, so where the operator's is the longer at every particle it stays so for the
    whole run, and every step is the one the h^2 bound (or the acoustic one) sets, bit for bit. A case at a
    narrower kernel (the 100 x 100 cavities) relies on the operator's bound."""
    case = load_case(case_file)
    sim = assemble(case)
    integrator = sim.integrator
    if integrator.operator_viscous_step == 0.0:
        assert integrator.physics.lagrangian, "only a moving geometry goes without the operator's bound"
        return
    if case.scheme.beta != 2.0:
        return
    h = integrator.fixed_geometry.h[:sim.n_particles]
    h_squared_bound = case.time.viscous_cfl * float(h.min()) ** 2
    assert integrator.operator_viscous_step > h_squared_bound, (
        f"the operator's bound {integrator.operator_viscous_step:.4e} rho / mu would shorten the step below "
        f"viscous_cfl h^2 = {h_squared_bound:.4e} rho / mu")


def test_a_narrow_kernel_at_low_reynolds_number_decays_as_it_should():
    """Taylor-Green Re 10 at beta = 1.5 and the shipped viscous_cfl = 0.25: the h^2 bound alone allows 1.17 times
    the step ssprk43 survives, and the vortex's energy grows 4-fold by t* = 0.1 instead of decaying to 0.206
    (benchmarks/viscous_step_limit.py --h-squared-only). Held under the operator's bound it decays as the exact
    solution does: the same run at viscous_cfl = 0.1 ends 0.067% under the exact energy (the spatial error), so
    within 0.1%."""
    case = load_case("cases/taylor_green_re10.toml",
                     ["scheme.beta=1.5", "scheme.mls_support=3.0", "particles.spacing=0.02", "time.viscous_cfl=0.25"])
    sim = assemble(case)
    integrator, state = sim.integrator, sim.initial
    assert integrator.operator_viscous_step > 0.0
    energy0 = float((state.VU[:, 1:] ** 2 / state.VU[:, :1]).sum())
    t, end = 0.0, 0.1
    while t < end:
        dt = min(integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl), end - t)
        state, _ = integrator.step(state, dt)
        t += dt
    nu = case.fluid.viscosity / case.eos.rho0
    exact = np.exp(-16.0 * np.pi ** 2 * nu * end)  # kinetic energy of the unit Taylor-Green mode
    energy = float((state.VU[:, 1:] ** 2 / state.VU[:, :1]).sum()) / energy0
    assert energy == pytest.approx(exact, rel=1e-3), f"kinetic energy x{energy:.5f}, exact x{exact:.5f}"


# the disc's free edge has the one-sided quartic fits QUARTIC_STIFFNESS_LIMIT guards against
DISC = "tests/cases/free_edge_disc.toml"


def _disc(beta):
    case = load_case(DISC, ["fluid.viscosity=0.1", 'scheme.viscous_operator="hessian"', f"scheme.beta={beta}",
                            f"scheme.mls_support={min(3.0, 2 * beta)}"])
    sim = assemble(case)
    return case, sim, sim.integrator.fixed_geometry


def _operator_matrix(geometry, n, weights):
    """The Hessian viscous operator (per unit kinematic viscosity) as a dense 2n x 2n matrix, column by column:
    the operator applied to each unit velocity field, as viscous_spectral_radius applies it."""
    columns = []
    rows = np.arange(n)
    out = np.empty((n, 2))
    for column in range(2 * n):
        field = np.zeros((n, 2))
        field[column // 2, column % 2] = 1.0
        _stress_divergence(hessians_at(rows, geometry.start, geometry.index, weights, field), out)
        columns.append(out.ravel().copy())
    return np.array(columns).T


def test_stress_divergence_norms_are_the_operators_row_sums():
    """Each particle's figure is the largest absolute row sum of its two rows of the operator, assembled here
    from the operator applied to unit fields, and so (Gershgorin) no smaller than any eigenvalue's magnitude."""
    case, sim, geometry = _disc(2.0)
    n = sim.n_particles
    matrix = _operator_matrix(geometry, n, geometry.viscous_hess_w)
    row_sums = np.abs(matrix).sum(axis=1).reshape(n, 2).max(axis=1)
    norms = stress_divergence_norms(geometry.start, geometry.viscous_hess_w, 2)
    np.testing.assert_allclose(norms, row_sums, rtol=1e-12, atol=1e-9 * row_sums.max())
    assert np.abs(np.linalg.eigvals(matrix)).max() <= norms.max()


@pytest.mark.parametrize("beta", [2.0, 1.5, 1.25])
def test_a_uniform_lattice_keeps_every_quartic_fit(beta):
    """Below the limit on every lattice the cases use (28.6, 31.1 and 23.7 / h^2), so their operator is the
    quartic fit's bit for bit."""
    case = load_case("cases/taylor_green_re10.toml",
                     [f"particles.spacing=0.04", f"scheme.beta={beta}", f"scheme.mls_support={min(3.0, 2 * beta)}"])
    geometry = assemble(case).integrator.fixed_geometry
    h = geometry.h
    _, quartic, ok = build_operators(geometry.start, geometry.disp, geometry.kern, geometry.self_kern, h, 4)
    stiffness = stress_divergence_norms(geometry.start, quartic, 2) * h ** 2
    assert ok.all() and stiffness.max() < QUARTIC_STIFFNESS_LIMIT
    np.testing.assert_array_equal(geometry.viscous_hess_w, quartic)


@pytest.mark.parametrize("beta", [2.0, 1.5])
def test_a_disordered_free_surface_leaves_the_h_squared_bound_within_the_integrators_limit(beta):
    """With every particle on its quartic fit, the one-sided fits at the disc's edge give the operator eigenvalues
    up to 27.9 / h^2 at beta = 2 and 136 / h^2 at 1.5 (h the smallest smoothing length), where ssprk3's step at
    the default viscous_cfl = 0.125 is stable up to 2.51 / 0.125 = 20.1 / h^2. With the fits past
    QUARTIC_STIFFNESS_LIMIT on the quadratic (13.8% and 13.5% of the particles) they reach 11.7 and 11.9 / h^2
    (benchmarks/viscous_operator_spectra.py), so the h^2 bound holds even where the operator's own bound does not
    reach (a moving geometry)."""
    case, sim, geometry = _disc(beta)
    n = sim.n_particles
    h_squared = float(geometry.h[:n].min()) ** 2
    no_ghosts = (np.zeros(0, np.int64), np.zeros(0))
    allowed = real_axis_limit(SSPRK3) / case.time.viscous_cfl
    assert case.time.viscous_cfl == 0.125 and case.time.integrator == "ssprk3"
    _, quartic, _ = build_operators(geometry.start, geometry.disp, geometry.kern, geometry.self_kern, geometry.h, 4)
    every_quartic = viscous_spectral_radius(geometry.start, geometry.index, quartic, *no_ghosts, 2) * h_squared
    built = viscous_spectral_radius(geometry.start, geometry.index, geometry.viscous_hess_w, *no_ghosts, 2) * h_squared
    assert every_quartic > allowed, f"every fit quartic: {every_quartic:.1f} / h^2, no stiffer than {allowed:.1f}"
    assert built < allowed, f"as built: {built:.1f} / h^2 against {allowed:.1f}"
