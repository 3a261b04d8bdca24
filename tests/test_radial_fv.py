"""The 1D radial finite-volume reference (the blast's reference solution).

What is checked, and why it matters for a reference:

* a uniform state at rest is an exact steady state in every geometry (the
  geometric pressure source is well balanced), so nothing spurious starts at
  the axis;
* in planar geometry the scheme converges to the exact Riemann solutions
  (R1 Tait, R2 stiffened gas) at the first order that discontinuities allow;
* in cylindrical geometry the blast converges under refinement, and the
  16000-cell solution is within ~1e-4 of the jump of the 8000-cell one;
* mass (and energy) are conserved to round-off while no wave reaches r_max;
* the blast's physics: shock position and speed, geometric (r^-1/2) decay of
  the cylindrical shock, finite solution on the axis, even when the
  rarefaction focuses there.

Cell counts are modest so that the module runs in a few seconds once numba's
cache is warm.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sphale_cli.reference.exact_riemann import RiemannState, StiffenedGasRiemann, TaitRiemann
from sphale_cli.reference.radial_fv import (
    CYLINDRICAL,
    PLANAR,
    SPHERICAL,
    RadialSolution,
    _face_areas,
    _integrate,
    _power,
    _residual,
    _STIFFENED,
    _stiffened_params,
    _TAIT,
    _tait_params,
    blast_reference,
    radial_cell_volumes,
    solve_radial_stiffened,
    solve_radial_tait,
)

WATER = {"rho0": 1000.0, "c0": 1466.0, "gamma": 7.0, "p0": 0.0}
TAMMANN = {"gamma": 7.15, "pc": 3e8}
MC = 1

#: Blast set-up: disc of radius 0.1 m, rho = 1100 for r <= 0.05, t = 1e-5 s.
BLAST_RADIUS, BLAST_R_MAX, BLAST_TIME = 0.05, 0.1, 1e-5
BLAST_JUMP = 100.0


def step(x0: float, left: float, right: float):
    """A piecewise-constant initial profile: left for r <= x0, right beyond."""
    return lambda r: np.where(r <= x0, left, right)


def relative_l1(values: np.ndarray, exact: np.ndarray) -> float:
    """Mean |error| over the (uniform) cells, relative to the exact solution's range."""
    return float(np.mean(np.abs(values - exact)) / np.ptp(exact))


def observed_orders(errors: list[float], ratio: float = 2.0) -> np.ndarray:
    errors = np.asarray(errors)
    return np.log(errors[:-1] / errors[1:]) / math.log(ratio)


def coarsened(values: np.ndarray, volumes: np.ndarray) -> np.ndarray:
    """Volume-weighted average of pairs of fine cells: the fine solution on the coarse mesh."""
    weighted = values * volumes
    return (weighted[0::2] + weighted[1::2]) / (volumes[0::2] + volumes[1::2])


def blast_density_difference(coarse: RadialSolution, fine: RadialSolution) -> float:
    """Area-weighted L1 difference over the disc, relative to the initial density jump."""
    coarse_volumes = radial_cell_volumes(BLAST_R_MAX, coarse.r.size, CYLINDRICAL)
    fine_volumes = radial_cell_volumes(BLAST_R_MAX, fine.r.size, CYLINDRICAL)
    difference = np.abs(coarse.density - coarsened(fine.density, fine_volumes))
    return float(np.sum(difference * coarse_volumes) / np.sum(coarse_volumes) / BLAST_JUMP)


def shock_front(solution: RadialSolution, ambient: float = 1000.0) -> float:
    """Outermost radius where the density excess is half its peak: the shock's mid-point."""
    excess = solution.density - ambient
    outside = solution.r > BLAST_RADIUS
    peak = excess[outside].max()
    return float(solution.r[outside][excess[outside] > 0.5 * peak].max())


def peak_pressure_ahead(solution: RadialSolution, radius: float) -> tuple[float, float]:
    """Largest pressure beyond radius, and where it is."""
    beyond = solution.r > radius
    k = int(np.argmax(solution.pressure[beyond]))
    return float(solution.pressure[beyond][k]), float(solution.r[beyond][k])


# ----------------------------------------------------------------- 1. well balanced


def _uniform_rest_state(eos: str, gamma: float, n: int):
    """(conserved state, EOS code, packed parameters) of a uniform state at rest."""
    if eos == "tait":
        rho = np.full(n, 1050.0)
        return np.stack([rho, np.zeros(n)]), _TAIT, _tait_params(1000.0, 1466.0, gamma, 1e5)
    rho, p = np.full(n, 1000.0), 1e5
    energy = np.full(n, (p + gamma * TAMMANN["pc"]) / (gamma - 1.0))
    return np.stack([rho, np.zeros(n), energy]), _STIFFENED, _stiffened_params(gamma, TAMMANN["pc"])


@pytest.mark.parametrize("geometry", [PLANAR, CYLINDRICAL, SPHERICAL])
@pytest.mark.parametrize(("eos", "gamma"), [("tait", 7.0), ("tait", 7.15), ("stiffened", 7.15)])
def test_uniform_rest_state_is_exactly_steady(geometry, eos, gamma):
    """Zero residual and no motion at all, also with the active-window shortcut off."""
    n, r_max = 200, 0.1
    state, code, params = _uniform_rest_state(eos, gamma, n)
    areas = _face_areas(r_max, n, geometry)
    inverse_volumes = 1.0 / radial_cell_volumes(r_max, n, geometry)
    rate = np.full_like(state, np.nan)
    _residual(state, areas, inverse_volumes, code, params, MC, 0, n, rate)
    assert np.all(rate == 0.0)
    final, steps = _integrate(state, 2e-5, r_max / n, areas, inverse_volumes, code, params, 0.5, MC, False)
    assert steps > 100
    np.testing.assert_array_equal(final, state)


def test_public_solver_keeps_rest_state():
    solution = solve_radial_tait(0.1, 500, 1e-5, lambda r: np.full_like(r, 1020.0), np.zeros_like, **WATER)
    assert np.all(solution.density == 1020.0)
    assert np.all(solution.velocity == 0.0)


# ------------------------------------------------------- 2. planar vs exact Riemann


def _assert_first_order_convergence(errors: list[list[float]], finest_bound: float) -> None:
    """Each field: errors fall at every refinement, at ~first order overall, and end small."""
    for field_errors in np.asarray(errors).T:
        orders = observed_orders(list(field_errors))
        overall = math.log2(field_errors[0] / field_errors[-1]) / (len(field_errors) - 1)
        assert np.all(orders > 0.4), orders
        assert overall > 0.8, overall
        assert field_errors[-1] < finest_bound, field_errors


def test_planar_tait_r1_converges_to_exact_riemann():
    """R1: rho 1100 | 1000 at 0.05 on [0, 0.1], t = 1e-5; at rest, so the wall at 0 stays quiet."""
    exact = TaitRiemann(1100.0, 0.0, 1000.0, 0.0, **WATER)
    errors = []
    for n in (200, 400, 800, 1600):
        solution = solve_radial_tait(
            0.1, n, 1e-5, step(0.05, 1100.0, 1000.0), np.zeros_like, geometry=PLANAR, **WATER
        )
        reference = exact.sample(solution.r, 1e-5, 0.05)
        fields = ("density", "velocity", "pressure")
        errors.append([relative_l1(getattr(solution, k), reference[k]) for k in fields])
    _assert_first_order_convergence(errors, finest_bound=2e-3)


def test_planar_stiffened_r2_converges_to_exact_riemann():
    """R2 shifted by 0.5 m: interface at 1.0 on [0, 1.5], compared on [0.5, 1.5].

    The left state moves away from the wall at x = 0 at 500 m/s, so the wall
    launches a rarefaction (head at u + c ~ 6400 m/s, 0.45 m by t = 7e-5 s);
    the shift keeps it apart from the problem's own left fan (head at 0.62 m),
    and the right shock (1.27 m) stays inside the domain.
    """
    exact = StiffenedGasRiemann(RiemannState(1100.0, 500.0, 5e9), RiemannState(1000.0, 0.0, 1e5), **TAMMANN)
    assert 1.0 + exact.wave_speeds()["left_head"] * 7e-5 > 0.6
    errors = []
    for n in (300, 600, 1200, 2400):
        solution = solve_radial_stiffened(
            1.5, n, 7e-5, step(1.0, 1100.0, 1000.0), step(1.0, 500.0, 0.0), step(1.0, 5e9, 1e5),
            geometry=PLANAR, **TAMMANN,
        )
        window = solution.r >= 0.5
        reference = exact.sample(solution.r[window], 7e-5, 1.0)
        fields = ("density", "velocity", "pressure", "internal_energy")
        errors.append([relative_l1(getattr(solution, k)[window], reference[k]) for k in fields])
    _assert_first_order_convergence(errors, finest_bound=2e-3)


def test_minmod_is_monotone_on_the_strong_r2_shock():
    """MC overshoots R2's shock by a few per cent; minmod stays within 0.1 % of the star state."""
    exact = StiffenedGasRiemann(RiemannState(1100.0, 500.0, 5e9), RiemannState(1000.0, 0.0, 1e5), **TAMMANN)
    overshoot = {}
    for limiter in ("minmod", "mc"):
        solution = solve_radial_stiffened(
            1.5, 800, 7e-5, step(1.0, 1100.0, 1000.0), step(1.0, 500.0, 0.0), step(1.0, 5e9, 1e5),
            geometry=PLANAR, limiter=limiter, **TAMMANN,
        )
        overshoot[limiter] = solution.velocity.max() / exact.star.velocity - 1.0
    assert overshoot["minmod"] < 1e-3
    assert overshoot["mc"] < 0.05


# ------------------------------------------------------------ 3. blast convergence


def test_cylindrical_blast_converges_under_refinement():
    solutions = [blast_reference(n) for n in (1000, 2000, 4000, 8000, 16000)]
    differences = [blast_density_difference(c, f) for c, f in zip(solutions[:-1], solutions[1:])]
    orders = observed_orders(differences)
    print(f"\nblast L1(rho) between successive meshes / jump: {differences}, orders {orders}")
    assert np.all(orders > 0.7), orders
    assert differences[-1] < 2e-4  # 8000 vs 16000 cells; measured 6.0e-5


def test_active_window_is_bit_identical_to_full_sweeps():
    """Skipping cells that are uniform and at rest changes nothing, not even round-off."""
    n = 600
    r = (np.arange(n) + 0.5) * BLAST_R_MAX / n
    rho = np.where(r <= BLAST_RADIUS, 1100.0, 1000.0)
    state = np.stack([rho, np.zeros(n)])
    params = _tait_params(**WATER)
    areas = _face_areas(BLAST_R_MAX, n, CYLINDRICAL)
    inverse_volumes = 1.0 / radial_cell_volumes(BLAST_R_MAX, n, CYLINDRICAL)
    runs = [
        _integrate(state, BLAST_TIME, BLAST_R_MAX / n, areas, inverse_volumes, _TAIT, params, 0.5, MC, skip)
        for skip in (True, False)
    ]
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


# ------------------------------------------------------------- 4. conservation


@pytest.mark.parametrize("geometry", [CYLINDRICAL, SPHERICAL])
def test_tait_blast_conserves_mass(geometry):
    n = 2000
    initial = blast_reference(n, t_end=0.0, geometry=geometry)
    final = blast_reference(n, geometry=geometry)
    assert final.density[-1] == 1000.0 and final.velocity[-1] == 0.0  # no wave at r_max yet
    dr = BLAST_R_MAX / n
    if geometry == CYLINDRICAL:
        measure = 2.0 * np.pi * final.r * dr  # sum(rho 2 pi r dr), the disc's mass per unit depth
    else:
        measure = 4.0 * np.pi * radial_cell_volumes(BLAST_R_MAX, n, SPHERICAL)
    mass0, mass1 = np.sum(initial.density * measure), np.sum(final.density * measure)
    assert abs(mass1 - mass0) <= 1e-13 * mass0


def test_stiffened_blast_conserves_mass_and_energy():
    n, pc, gamma = 2000, TAMMANN["pc"], TAMMANN["gamma"]
    args = (step(BLAST_RADIUS, 1100.0, 1000.0), np.zeros_like, step(BLAST_RADIUS, 1e8, 1e5), gamma, pc)
    initial = solve_radial_stiffened(BLAST_R_MAX, n, 0.0, *args)
    final = solve_radial_stiffened(BLAST_R_MAX, n, BLAST_TIME, *args)
    assert final.pressure[-1] == pytest.approx(1e5, rel=1e-9) and final.velocity[-1] == 0.0
    volumes = radial_cell_volumes(BLAST_R_MAX, n, CYLINDRICAL)

    def totals(s: RadialSolution) -> tuple[float, float]:
        energy = s.density * (s.internal_energy + 0.5 * s.velocity**2)
        return float(np.sum(s.density * volumes)), float(np.sum(energy * volumes))

    (mass0, energy0), (mass1, energy1) = totals(initial), totals(final)
    assert abs(mass1 - mass0) <= 1e-13 * mass0
    assert abs(energy1 - energy0) <= 1e-12 * energy0
    assert final.velocity[0] == 0.0  # the core is still at rest: no wave reached the axis either


# ------------------------------------------------------------------ 5. physics


def test_blast_shock_position_matches_the_planar_shock_speed():
    """The front sits at 0.05 + S t with S the Riemann shock speed.

    S = 1628 m/s rather than c0 = 1466 m/s: the shock moves at about c0 + ((gamma+1)/2) u*
    with u* = 81 m/s (Tait, rho* = 1052), so the front is at 0.0663 m, past
    0.05 + c0 t = 0.0647 m; the weaker cylindrical shock lags the planar one slightly.
    """
    n = 8000
    speed = TaitRiemann(1100.0, 0.0, 1000.0, 0.0, **WATER).wave_speeds()["right_head"]
    planar_front = BLAST_RADIUS + speed * BLAST_TIME
    acoustic_front = BLAST_RADIUS + WATER["c0"] * BLAST_TIME
    front = shock_front(blast_reference(n))
    assert acoustic_front < front < planar_front + BLAST_R_MAX / n
    assert planar_front - front < 5e-4


def test_cylindrical_shock_is_weaker_and_decays_like_r_to_minus_one_half():
    n = 4000
    star_pressure = TaitRiemann(1100.0, 0.0, 1000.0, 0.0, **WATER).star.pressure
    planar, _ = peak_pressure_ahead(blast_reference(n, geometry=PLANAR), BLAST_RADIUS)
    spherical, _ = peak_pressure_ahead(blast_reference(n, geometry=SPHERICAL), BLAST_RADIUS)
    assert planar == pytest.approx(star_pressure, rel=1e-2)
    peaks, radii = [], []
    for t in (2.5e-6, 5e-6, 7.5e-6, 1e-5):
        # beyond the initial interface plus a little: the peak of the outgoing shock
        p, r = peak_pressure_ahead(blast_reference(n, t_end=t), BLAST_RADIUS + 1000.0 * t)
        peaks.append(p)
        radii.append(r)
    assert np.all(np.diff(peaks) < 0.0)
    assert spherical < peaks[-1] < planar
    # geometric acoustics: amplitude ~ (r / r0)^(-1/2) along a cylindrical front
    acoustic = star_pressure * np.sqrt(BLAST_RADIUS / np.asarray(radii))
    np.testing.assert_allclose(np.asarray(peaks) / acoustic, 1.0, atol=0.03)


def test_blast_core_is_untouched_before_the_rarefaction_arrives():
    """The inward rarefaction head runs at c(1100) = c0 1.1^3; inside it the state is exact."""
    n = 4000
    solution = blast_reference(n)
    head = BLAST_RADIUS - WATER["c0"] * 1.1**3 * BLAST_TIME
    core = solution.r < head - 4 * BLAST_R_MAX / n
    assert np.all(solution.density[core] == 1100.0)
    assert np.all(solution.velocity[core] == 0.0)


def test_solution_stays_finite_on_the_axis_when_the_rarefaction_focuses():
    """At t = 3e-5 s the rarefaction (arrival at 2.6e-5 s) has focused on the axis.

    r_max = 0.2 keeps the outgoing shock inside the domain. The axis density
    converges, and u in the first cell vanishes like its centre radius dr / 2.
    """
    axis = [blast_reference(n, t_end=3e-5, r_max=0.2) for n in (2000, 4000)]
    for solution in axis:
        assert np.all(np.isfinite(solution.density)) and np.all(np.isfinite(solution.velocity))
        assert solution.density[0] < 1000.0  # the focused rarefaction did arrive
    assert abs(axis[0].density[0] - axis[1].density[0]) < 1.0
    assert axis[0].velocity[0] / axis[1].velocity[0] == pytest.approx(2.0, rel=0.2)


# ------------------------------------------------------------------- plumbing


def test_interpolate_is_linear_between_centres_and_held_beyond():
    solution = RadialSolution(
        r=np.array([0.5, 1.5, 2.5]),
        density=np.array([1.0, 3.0, 5.0]),
        velocity=np.array([0.0, 1.0, 2.0]),
        pressure=np.array([10.0, 20.0, 30.0]),
        internal_energy=None,
        time=0.0,
    )
    values = solution.interpolate(np.array([0.0, 1.0, 2.5, 9.0]))
    assert set(values) == {"density", "velocity", "pressure"}
    np.testing.assert_allclose(values["density"], [1.0, 2.0, 5.0, 5.0])
    np.testing.assert_allclose(values["pressure"], [10.0, 15.0, 30.0, 30.0])


def test_stiffened_solution_reports_internal_energy():
    solution = solve_radial_stiffened(1.0, 50, 0.0, lambda r: 1000.0, lambda r: 0.0, lambda r: 1e5, **TAMMANN)
    gamma, pc = TAMMANN["gamma"], TAMMANN["pc"]
    np.testing.assert_allclose(solution.internal_energy, (1e5 + gamma * pc) / ((gamma - 1.0) * 1000.0))
    keys = set(solution.interpolate(np.array([0.3])))
    assert keys == {"density", "velocity", "pressure", "internal_energy"}


@pytest.mark.parametrize("exponent", [7.0, 7.15, 1.0, 2.5])
def test_power_matches_numpy(exponent):
    assert _power(1.1, exponent) == pytest.approx(1.1**exponent, rel=1e-14)


@pytest.mark.parametrize(
    "kwargs",
    [{"n_cells": 1}, {"geometry": 3}, {"cfl": 1.5}, {"t_end": -1.0}, {"gamma": 1.0}, {"r_max": 0.0}],
)
def test_invalid_arguments_are_rejected(kwargs):
    arguments = {"r_max": 0.1, "n_cells": 10, "t_end": 1e-6, **WATER, **kwargs}
    with pytest.raises(ValueError):
        solve_radial_tait(rho_of_r=lambda r: 1000.0 + 0 * r, u_of_r=np.zeros_like, **arguments)
