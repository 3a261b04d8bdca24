"""The 2D Tait fast path (numerics/plane_tait.py) is the generic kernels' arithmetic in scalars: the
same states, bit for bit, on every kind of scene it serves."""
import numpy as np
import pytest

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case

SCENES = {
    # walls, a moving lid, slip images, bent ghosts, the low-Mach flux with viscous damping, and MOOD
    # dropping the lid corners to order 1 (mixed orders in the pair loop)
    "cavity, MOOD on": ("cases/ci/cavity_re100.toml", ["particles.count=[12, 12]", "mood.enabled=true"]),
    # the NAD bounds merged with the step's start in the fused bounds-and-detection pass, MOOD flagging
    "cavity, MOOD on, step-start bounds": ("cases/ci/cavity_re100.toml",
                                           ["particles.count=[12, 12]", "mood.enabled=true",
                                            'mood.nad_bounds="stage_and_step"']),
    # the paper's scheme: plain Rusanov, eq. 9 viscous terms, straight ghosts
    "cavity, the paper's scheme": ("cases/ci/cavity_re100.toml",
                                   ["particles.count=[12, 12]", 'scheme.flux="rusanov"',
                                    'scheme.viscous_operator="paper"', 'scheme.wall_extrapolation="linear"']),
    # an MLS fit narrower than the kernel, by walls: the derivative pass's shorter lists (fit_entries) reach
    # ghosts, and the velocity Hessians still take every neighbour
    "cavity, MLS support 3": ("cases/ci/cavity_re100.toml", ["particles.count=[12, 12]", "scheme.mls_support=3.0"]),
    # a body force, periodic in x
    "poiseuille": ("cases/ci/poiseuille_re10.toml", ["particles.count=[8, 16]"]),
    # periodic both ways, no walls, MOOD on
    "taylor-green": ("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.05"]),
    # a Tait gamma other than water's: the general pressure branch of the vectorised Riemann solves
    "taylor-green, gamma = 5": ("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.05", "eos.gamma=5.0"]),
    # second order: the generic derivative pass, every row of the pair kernel's Taylor data filled after it
    "taylor-green, order 2": ("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.05", "scheme.order=2"]),
    # inviscid: no viscous Hessian in the fused derivative pass
    "taylor-green, inviscid": ("cases/ci/taylor_green_re100_dx50.toml",
                               ["particles.spacing=0.05", "fluid.viscosity=0.0", 'reference = { kind = "none" }']),
}


def advance(case_file, overrides, fast, steps=6):
    case = load_case(case_file, overrides)
    sim = assemble(case)
    integrator, state = sim.integrator, sim.initial
    assert integrator.plane_tait  # every scene here is one the fast path serves
    integrator.plane_tait = fast
    dt = integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl)
    fallbacks = 0
    for _ in range(steps):
        state, report = integrator.step(state, dt)
        fallbacks += report.fallbacks
    return state.VU, fallbacks


@pytest.mark.parametrize("scene", SCENES)
def test_the_fast_path_reproduces_the_generic_kernels_bit_for_bit(scene):
    case_file, overrides = SCENES[scene]
    fast, fast_fallbacks = advance(case_file, overrides, True)
    generic, generic_fallbacks = advance(case_file, overrides, False)
    assert np.array_equal(fast, generic)
    assert fast_fallbacks == generic_fallbacks
    if scene.startswith("cavity, MOOD on"):
        assert fast_fallbacks > 0  # the mixed-order branches were exercised


def test_the_rates_pass_forms_the_viscous_rows_of_the_generic_operator():
    # MOOD's recomputation adds these rows to the neighbourhoods it solves again, so they must be the rows that
    # viscous.hessian_viscous_rates forms, not only their sum with the fluxes
    rows = {}
    for fast in (True, False):
        sim = assemble(load_case("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.05"]))
        sim.integrator.plane_tait = fast
        sim.integrator.step(sim.initial, 1e-4)
        rows[fast] = sim.integrator._dVU_viscous
    assert np.any(rows[True][:, 1:] != 0.0)
    assert np.array_equal(rows[True], rows[False])


def test_scenes_off_the_fast_path_keep_the_generic_kernels():
    for case_file in ("cases/ci/blast_radial.toml", "cases/ci/riemann_r1_strip.toml"):
        assert not assemble(load_case(case_file)).integrator.plane_tait


def test_every_pair_is_listed_once_and_read_by_both_of_its_rows():
    from sphale_cli.numerics.plane_tait import half_pairs
    sim = assemble(load_case("cases/ci/cavity_re100.toml", ["particles.count=[12, 12]"]))
    geo = sim.integrator.geometry(sim.initial)
    pair_start, second, shape, entry_pair = half_pairs(geo.start, geo.index, geo.disp, geo.dist, geo.mate)
    n_fluid = geo.start.size - 1
    first = np.repeat(np.arange(n_fluid), np.diff(pair_start))  # listed particle by particle
    rows = np.repeat(np.arange(n_fluid), np.diff(geo.start))
    assert np.all(first < second)  # from the lower-index particle; ghosts come after the fluid
    assert len(set(zip(first.tolist(), second.tolist()))) == first.size
    # every entry reads the pair of its two particles, fluid-ghost pairs included
    low, high = np.minimum(rows, geo.index), np.maximum(rows, geo.index)
    assert np.array_equal(first[entry_pair], low) and np.array_equal(second[entry_pair], high)
    assert np.count_nonzero(geo.index > rows) == first.size  # no pair missing, none twice
    k = np.flatnonzero(geo.index > rows)
    assert np.array_equal(shape[4], geo.dist[k])
    assert np.array_equal(shape[0], geo.disp[k, 0] / geo.dist[k])
    assert np.array_equal(shape[3], 0.5 * geo.disp[k, 1])


def test_the_pair_chunks_partition_the_particles_within_their_limit():
    from sphale_cli.numerics.plane_tait import pair_chunks
    pair_start = np.concatenate([[0], np.cumsum([3, 0, 5, 9, 1, 1, 0, 4, 2])])
    for limit in (1, 4, 6, 100):
        bounds = pair_chunks(pair_start, limit)
        assert bounds[0] == 0 and bounds[-1] == pair_start.size - 1 and np.all(np.diff(bounds) > 0)
        pairs = pair_start[bounds[1:]] - pair_start[bounds[:-1]]
        # over the limit only where one particle has more pairs than it
        assert np.all((pairs <= limit) | (np.diff(bounds) == 1))
    assert np.array_equal(pair_chunks(pair_start, 6), [0, 2, 3, 4, 8, 9])  # 3, 5, 9 alone, 6, 2 pairs


def test_the_slp_vectorised_kernels_leave_numba_s_setting_as_it_was():
    from numba.core import config
    sim = assemble(load_case("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.05"]))
    before = config.SLP_VECTORIZE
    sim.integrator.step(sim.initial, 1e-4)  # the derivative pass, the NAD bounds and the rates, each compiled with SLP
    assert config.SLP_VECTORIZE == before


def test_the_pair_kernel_gives_the_generic_fluxes_at_every_mix_of_orders(monkeypatch):
    # the full evaluation has every particle at order 3 but where an MLS fit failed, and the pair kernel keeps a
    # copy of its loops for that case: both copies must give the generic kernel's G . n, slip images included,
    # from the stage's Taylor data, which must be its derivatives, ghost rows included
    from sphale_cli.numerics import plane_tait, rates
    sim = assemble(load_case("cases/ci/cavity_re100.toml", ["particles.count=[12, 12]"]))
    integrator = sim.integrator
    solve, rates_pass, slopes_of = plane_tait.pair_fluxes, plane_tait.rates, integrator._slopes
    captured = {}

    def keep_pairs(*args):
        captured.setdefault("pairs", args[:3] + (args[3].copy(),) + args[4:])  # the Taylor rows are reused
        return solve(*args)

    def keep(name, kernel):
        def call(*args):
            out = kernel(*args)
            captured.setdefault(name, (args, out))
            return out
        return call

    monkeypatch.setattr(plane_tait, "pair_fluxes", keep_pairs)
    monkeypatch.setattr(plane_tait, "rates", keep("rates", rates_pass))
    monkeypatch.setattr(integrator, "_slopes", keep("slopes", slopes_of))
    integrator.step(sim.initial, 1e-4)
    ppd, pairs, n_fluid, taylor, slip, physics, flux = captured["pairs"]
    fields = captured["rates"][0][5]
    slopes = captured["slopes"][1][0]
    prim, (grad, hess) = fields[0], slopes
    assert np.all(ppd == 3) and slip[0].shape[0] > 0 and prim.shape[0] > n_fluid
    for v in range(3):
        assert np.array_equal(taylor[:, v], prim[:, v])
        assert np.array_equal(taylor[:, [4 + v, 8 + v]], grad[:, v, :])
        assert np.array_equal(taylor[:, [12 + v, 16 + v, 20 + v]], hess[:, v, :])
    assert not np.any(taylor[:, 3::4])
    geo = integrator.fixed_geometry
    rows = np.repeat(np.arange(n_fluid), np.diff(geo.start))
    solved_here = (geo.index > rows) & (geo.dist > 0.0)
    mixed = np.random.default_rng(7).integers(1, 4, ppd.size).astype(ppd.dtype)
    for orders in (ppd, mixed):
        fast = np.zeros_like(flux)
        solve(orders, pairs, n_fluid, taylor, slip, physics, fast)
        generic = np.zeros((geo.index.size, flux.shape[1]))
        rates.pair_fluxes(orders, geo.as_tuple(), fields, slopes, slip, physics, generic)
        assert np.array_equal(fast[integrator._entry_pair[solved_here]], generic[solved_here])


def test_the_derivative_pass_leaves_out_exactly_the_entries_the_fit_gives_no_weight():
    # Taylor-Green: MLS support 3 at beta = 2, a fit narrower than the kernel's four spacings, so the bit-for-bit
    # test above runs the derivative pass over the shorter lists
    sim = assemble(load_case("cases/ci/taylor_green_re100_dx50.toml", ["particles.spacing=0.05"]))
    geo = sim.integrator.fixed_geometry
    fit_start, fit_index, fit_grad_w, fit_hess_w = sim.integrator._fit_entries
    weightless = np.all(geo.grad_w == 0.0, axis=1) & np.all(geo.hess_w == 0.0, axis=1)
    assert 0 < np.count_nonzero(weightless) < weightless.size
    n = geo.start.size - 1
    rows = np.repeat(np.arange(n), np.diff(geo.start))
    assert np.array_equal(np.diff(fit_start), np.bincount(rows[~weightless], minlength=n))
    assert np.array_equal(fit_index, geo.index[~weightless])  # each particle's entries in their own order
    assert np.array_equal(fit_grad_w, geo.grad_w[~weightless])
    assert np.array_equal(fit_hess_w, geo.hess_w[~weightless])
    # where the fit reaches every neighbour (support 4 at beta = 2) the pass reads the geometry's own lists
    cavity = assemble(load_case("cases/ci/cavity_re100.toml", ["particles.count=[12, 12]"])).integrator
    assert cavity._fit_entries[1] is cavity.fixed_geometry.index
