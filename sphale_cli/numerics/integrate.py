"""Third-order SSP Runge-Kutta (Shu-Osher form) with the MOOD loop at every stage.

This module only sequences compiled kernels: Python runs a few calls per stage,
never a loop over particles or pairs.
"""
from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from . import plane_tait
from .eos import STIFFENED, TAIT, fastest_particle, tait_mechanical_energy
from .closure import closed_pair_weights
from .ghosts import (Ghosts, Wall, WallRows, bent_slopes, carried_gradients, extend_fields, fill_ghost_slopes,
                     make_ghosts, own_curvature_rows, slip_images, wall_bend, wall_rows, with_ghost_volumes)
from .mls import apply_operators, build_operators, hessians_at, n_hessian
from .mood import detect, inadmissible, keep_unsmooth, local_bounds, neighbourhood
from .neighbours import find_neighbours
from .pairs import pair_kernels, reverse_entries, scaled_kernels
from .preconditioning import precondition_rates, wave_speed
from .rates import compute_rates, pair_fluxes
from .smoothing import smooth_rates, smoothing_neighbours
from .state import fields_of
from .viscous import (CORRECTED, HESSIAN, PAPER, QUARTIC_STIFFNESS_LIMIT, add_rows, gradient_correction,
                      hessian_viscous_rates, stress_divergence_norms, viscous_rates, viscous_spectral_radius)

# Shu-Osher form: y_{k+1} = a0 y_0 + a1 (y_k + f dt L(y_k)), one (a0, a1, f) per stage.
# SSPRK(3,3), Shu & Osher 1988: SSP coefficient 1, three evaluations per step.
SSPRK3 = ((0.0, 1.0, 1.0), (0.75, 0.25, 1.0), (1.0 / 3.0, 2.0 / 3.0, 1.0))
# SSPRK(4,3), Kraaijevanger 1991 / Spiteri & Ruuth 2002: SSP coefficient 2, four evaluations per step, so it takes
# twice SSPRK(3,3)'s step for 4/3 of its work: 1.5 times fewer evaluations per unit of simulated time.
SSPRK43 = ((0.0, 1.0, 0.5), (0.0, 1.0, 0.5), (2.0 / 3.0, 1.0 / 3.0, 0.5), (0.0, 1.0, 0.5))
INTEGRATORS = {"ssprk3": SSPRK3, "ssprk43": SSPRK43}
# The viscous step never exceeds this fraction of the integrator's stability limit for the Hessian operator's
# largest eigenvalue (real_axis_limit, viscous_spectral_radius): room for the power iteration's estimate from below
# (within 0.5%) and for the flux terms' own eigenvalues beside the viscous ones. Taylor-Green Re 10 at beta = 1.5,
# dx = 1/50, ssprk43: stable at 0.93 of the limit, unstable at 1.17 (benchmarks/viscous_step_limit.py).
VISCOUS_STEP_MARGIN = 0.9
# EnergyGuard.margin: how far an undriven Tait scene's mechanical energy may rise over the lowest it has been before
# the run stops as unstable, as a fraction of its start (or of the floor, a fraction of M c0^2, when it starts near
# rest)
ENERGY_GROWTH_LIMIT = 0.01
ENERGY_FLOOR = 1e-6


def real_axis_limit(stages: tuple[tuple[float, float, float], ...]) -> float:
    """How far along the negative real axis the stages stay stable on y' = lambda y: the largest x with
    |R(z)| <= 1 for every z in [-x, 0], R the step's amplification factor (2.51 for SSPRK(3,3), 5.15 for
    SSPRK(4,3))."""
    z = -np.arange(0.0, 50.0, 1e-4)
    y = np.ones_like(z)
    for a0, a1, fraction in stages:
        y = a0 + a1 * (y + fraction * z * y)
    unstable = np.flatnonzero(np.abs(y) > 1.0 + 1e-12)
    return float(-z[unstable[0] - 1]) if unstable.size else float(-z[-1])


@dataclass(frozen=True)
class Physics:
    dim: int
    eos_kind: int
    eos: np.ndarray
    lagrangian: bool
    beta: float
    body_force: np.ndarray = field(default_factory=lambda: np.empty(0))
    viscosity: float = 0.0
    mls_factor: float = 1.0  # MLS weight support over the SPH kernel's (1: the kernel itself)
    viscous_operator: str = PAPER    # viscous.PAPER (eq. 9), CORRECTED (B^-1 grad W) or HESSIAN (quartic MLS)
    flux_kind: int = 0               # flux.RUSANOV or flux.RUSANOV_LOW_MACH
    mach_floor: float = 0.01
    wall_extrapolation: str = "linear"  # linear (eq. 19), quadratic or wall_curvature (ghosts.wall_bend)
    viscous_damping: float = 0.0     # alpha of the momentum damping at alpha nu / r (Hessian operator only)
    closed_pairs: bool = False       # a fixed geometry's pair weights closed (closure.py); the domain must be closed

    @property
    def bent_walls(self) -> bool:
        """Wall ghosts continue the velocity's curvature (quadratic: the source's own; wall_curvature: the wall's)."""
        return self.wall_extrapolation != "linear"


@dataclass(frozen=True)
class Domain:
    """Box for the cell grid; period[d] > 0 makes direction d periodic with that length."""
    lower: np.ndarray
    period: np.ndarray


@dataclass(frozen=True)
class Mood:
    cascade: tuple[int, ...]
    enabled: bool = True
    pad: bool = True
    nad: bool = True
    delta_abs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    delta_rel: float = 1e-3
    smooth_extrema: bool = False  # accept NAD violations at smooth extrema (u2 relaxation)
    nad_bounds_include_step_start: bool = False  # NAD bounds over the stage's input and the step's start


@dataclass
class ParticleState:
    """Integrated variables: positions, volumes and the extensive conservative variables V U."""
    x: np.ndarray
    V: np.ndarray
    VU: np.ndarray

    def copy(self) -> "ParticleState":
        return ParticleState(self.x.copy(), self.V.copy(), self.VU.copy())

    @property
    def U(self) -> np.ndarray:
        return self.VU / self.V[:, None]


@dataclass
class StepReport:
    order: np.ndarray          # lowest PPD each particle used over the step's stages
    mood_iterations: int       # candidate evaluations beyond the first, summed over stages
    fallbacks: int             # particles below the highest order at any stage


@dataclass
class EnergyGuard:
    """time.energy_guard: the mechanical energy (eos.tait_mechanical_energy) of a Tait scene that nothing drives may
    not rise over the lowest it has been by more than margin. The scheme only dissipates: every step of every
    shipped undriven case lowers it, so a rise is an instability, or a wave at a free boundary, whose truncated
    kernel is no free surface. The floor, 1e-6 M c0^2 (the kinetic energy at Mach 1.4e-3), serves a scene that
    starts at rest. Beside it, for the run's summary: the energy at the start, the lowest and the last over the
    steps taken, and the most any step raised it over the lowest before it (negative while every step lowers it)."""
    eos: np.ndarray
    start: float
    margin: float
    lowest: float
    last: float
    largest_rise: float = -np.inf

    @classmethod
    def watching(cls, state: "ParticleState", eos: np.ndarray) -> "EnergyGuard":
        energy = tait_mechanical_energy(state.VU, state.V, eos)
        floor = ENERGY_FLOOR * float(state.VU[:, 0].sum()) * float(eos[1]) ** 2
        return cls(eos, energy, ENERGY_GROWTH_LIMIT * max(abs(energy), floor), energy, energy)

    def check(self, state: "ParticleState") -> tuple[int, str] | None:
        """(particle, reason) if state's energy rose past the margin (the particle is the fastest), else None, the
        state taken into the figures."""
        energy = tait_mechanical_energy(state.VU, state.V, self.eos)
        if not energy <= self.lowest + self.margin:
            return (int(fastest_particle(state.VU)),
                    f"the mechanical energy rose to {energy:.6g} from its lowest, {self.lowest:.6g}, by more than "
                    f"{ENERGY_GROWTH_LIMIT:.0%} of its start ({self.start:.6g}), which a flow that nothing drives "
                    "cannot: an unstable step, or a wave at a free boundary (the particle named is the fastest; "
                    "time.energy_guard)")
        self.largest_rise = max(self.largest_rise, energy - self.lowest)
        self.lowest = min(self.lowest, energy)
        self.last = energy
        return None

    def summary(self, steps: int) -> dict:
        return {"start": self.start, "lowest": self.lowest, "final": self.last, "margin": self.margin,
                "largest_rise": self.largest_rise if steps else None}


class Instability(RuntimeError):
    def __init__(self, particle: int, reason: str):
        self.particle = particle
        self.reason = reason
        super().__init__(f"particle {particle}: {reason}")


@dataclass
class Geometry:
    start: np.ndarray
    index: np.ndarray
    disp: np.ndarray
    dist: np.ndarray
    kern: np.ndarray
    gradw: np.ndarray
    self_kern: np.ndarray
    grad_w: np.ndarray
    hess_w: np.ndarray
    mls_ok: np.ndarray
    h: np.ndarray
    ghosts: Ghosts | None = None
    viscous_hess_w: np.ndarray | None = None  # quartic-fit Hessian weights (the Hessian viscous operator only)
    mate: np.ndarray | None = None  # reverse entry of each fluid pair (Eulerian only): one Riemann solve per pair
    wall_rows: WallRows | None = None  # the rows each bent ghost reads its curvature from (bent walls only)
    closure: dict | None = None  # closure.closed_pair_weights' report, where it changed the pair weights

    def as_tuple(self):
        return (self.start, self.index, self.disp, self.dist, self.kern, self.gradw, self.self_kern)


def smoothing_length(V: np.ndarray, beta: float, dim: int) -> np.ndarray:
    return beta * V ** (1.0 / dim)


class PhaseTimer:
    """Wall seconds per solver phase (neighbours, mls, fluxes, mood, ...), for benchmarks and summaries."""

    def __init__(self):
        self.seconds = defaultdict(float)

    @contextmanager
    def __call__(self, phase: str):
        tick = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[phase] += time.perf_counter() - tick

    def reset(self):
        self.seconds.clear()


def build_geometry(x: np.ndarray, V: np.ndarray, physics: Physics, domain: Domain,
                   timer: PhaseTimer | None = None, walls: tuple[Wall, ...] = ()) -> Geometry:
    """Everything that depends on positions and volumes only; wall ghosts are appended after the fluid."""
    timer = timer or PhaseTimer()
    n = x.shape[0]
    h = smoothing_length(V, physics.beta, physics.dim)
    ghosts = None
    with timer("neighbours"):
        if walls:
            ghosts = make_ghosts(x, list(walls), 2.0 * float(h.max()))
            x = np.concatenate([x, ghosts.position])
            h = np.concatenate([h, h[ghosts.source]])
        start, index, disp = find_neighbours(x, h, n, domain.lower, domain.period)
        dist, kern, gradw, self_kern = pair_kernels(start, index, disp, h)
        closure = None
        if physics.closed_pairs and not physics.lagrangian:
            source = np.zeros(0, dtype=np.int64) if ghosts is None else ghosts.source
            reflect = np.zeros((0, physics.dim)) if ghosts is None else ghosts.reflect
            gradw, closure = closed_pair_weights(start, index, disp, dist, gradw, with_ghost_volumes(V, ghosts),
                                                 source, reflect, domain.period > 0.0)
        # the search for reverse entries costs more than the half of the Riemann solves it saves when the lists
        # are rebuilt every stage (Lagrangian blast: +0.25 s against -0.06 s per step), so only a fixed geometry
        # gets them
        mate = None if physics.lagrangian else reverse_entries(start, index)
        rows = None
        if ghosts is not None and physics.bent_walls:
            rows = (wall_rows(ghosts, x[:n], V, start, index) if physics.wall_extrapolation == "wall_curvature"
                    else own_curvature_rows(ghosts))
    with timer("mls_operators"):
        weight, self_weight = kern, self_kern
        if physics.mls_factor != 1.0:
            weight, self_weight = scaled_kernels(start, index, dist, h, physics.mls_factor, physics.dim)
        grad_w, hess_w, ok = build_operators(start, disp, weight, self_weight, h, 2)
        viscous_hess_w = None
        if physics.viscosity > 0.0 and physics.viscous_operator == HESSIAN:
            # the kernel-wide weight: 15 unknowns want every neighbour; a singular quartic fit keeps the quadratic's,
            # and so does an ill-conditioned one, whose weights would make the operator too stiff to step
            _, viscous_hess_w, quartic_ok = build_operators(start, disp, kern, self_kern, h, 4)
            stiffness = stress_divergence_norms(start, viscous_hess_w, physics.dim) * h[:n] ** 2
            quadratic_rows = np.repeat(~quartic_ok | (stiffness > QUARTIC_STIFFNESS_LIMIT), np.diff(start))
            viscous_hess_w[quadratic_rows] = hess_w[quadratic_rows]
    return Geometry(start, index, disp, dist, kern, gradw, self_kern, grad_w, hess_w, ok, h, ghosts, viscous_hess_w,
                    mate, rows, closure)


@nb.njit(cache=True, parallel=True)
def _combine(active, a0, a1, dt, moving, x0, V0, VU0, xk, Vk, VUk, dx, dV, dVU, x_out, V_out, VU_out):
    for m in nb.prange(active.size):
        i = active[m]
        for v in range(VU0.shape[1]):
            VU_out[i, v] = a0 * VU0[i, v] + a1 * (VUk[i, v] + dt * dVU[i, v])
        if moving:
            V_out[i] = a0 * V0[i] + a1 * (Vk[i] + dt * dV[i])
            for d in range(x0.shape[1]):
                x_out[i, d] = a0 * x0[i, d] + a1 * (xk[i, d] + dt * dx[i, d])
        else:  # Eulerian: positions and volumes are exactly constant
            V_out[i] = V0[i]
            for d in range(x0.shape[1]):
                x_out[i, d] = x0[i, d]


@nb.njit(cache=True)
def _lower_orders(flagged, ppd, next_order):
    for i in flagged:
        ppd[i] = next_order[ppd[i]]


@nb.njit(cache=True, parallel=True)
def closing_times(start, index, disp, dist, prim, n):
    """Per fluid particle, the shortest time in which a fluid neighbour moving towards it at the velocity
    difference would reach it: min over the approaching j of r_ij / (-(u_j - u_i) . r_ij / r_ij); inf where none
    approaches. Ghosts (index n on) are rebuilt from the fluid every stage, so they are left out."""
    out = np.empty(n)
    dim = disp.shape[1]
    for i in nb.prange(n):
        shortest = np.inf
        for k in range(start[i], start[i + 1]):
            j = index[k]
            if j >= n or dist[k] <= 0.0:
                continue
            closing = 0.0  # -(u_j - u_i) . (r_j - r_i)
            for d in range(dim):
                closing -= (prim[j, 1 + d] - prim[i, 1 + d]) * disp[k, d]
            if closing > 0.0:
                shortest = min(shortest, dist[k] * dist[k] / closing)
        out[i] = shortest
    return out


@nb.njit(cache=True, parallel=True)
def _stable_dt(h, c, prim, dim, lagrangian, viscosity, cfl, viscous_cfl, preconditioning, operator_step, closing):
    """preconditioning: beta of the continuity rate (preconditioning.py), 1 for none (the speed is then c + |u|).
    operator_step: the viscous step's bound from the operator itself, over the kinematic viscosity's inverse
    (dt <= operator_step rho / mu), 0 for none. closing: closing_times of a moving geometry (empty for a fixed
    one): no particle may close more than the Courant number's share of its distance to a neighbour in a step.
    NaN if any particle's step is NaN, so that the driver's check of the step sees it: the minimum is this loop's
    own reduction, with a count of NaNs beside it, since an array's min() here would drop them
    (numerics/__init__.py)."""
    n = h.size
    best = np.inf
    not_a_number = 0
    for i in nb.prange(n):
        speed = c[i]
        if not lagrangian:
            u2 = 0.0
            for d in range(dim):
                u2 += prim[i, 1 + d] * prim[i, 1 + d]
            speed = c[i] + np.sqrt(u2) if preconditioning == 1.0 else wave_speed(np.sqrt(u2), c[i], preconditioning)
        dt = cfl * h[i] / speed
        if closing.size > 0:
            dt = min(dt, cfl * closing[i])
        if viscosity > 0.0:
            dt = min(dt, viscous_cfl * h[i] * h[i] * prim[i, 0] / viscosity)
            if operator_step > 0.0:
                dt = min(dt, operator_step * prim[i, 0] / viscosity)
        best = min(best, dt)
        if dt != dt:
            not_a_number += 1
    return np.nan if not_a_number else best


class Integrator:
    """Advances a ParticleState by one SSP Runge-Kutta step (stages: SSPRK3 or SSPRK43); the Eulerian frame builds
    its geometry once."""

    def __init__(self, physics: Physics, mood: Mood, domain: Domain, state: ParticleState,
                 walls: tuple[Wall, ...] = (), stages: tuple[tuple[float, float, float], ...] = SSPRK3,
                 residual_smoothing: float = 0.0, smoothing_sweeps: int = 2, preconditioning: float = 1.0,
                 watch_energy: bool = False):
        self.physics = physics
        self.stages = stages
        self.walls = tuple(walls)
        self.mood = mood
        self.domain = domain
        self.top_order = mood.cascade[0]
        self.lowest_order = mood.cascade[-1]
        self.next_order = np.arange(4, dtype=np.int8)
        for high, low in zip(mood.cascade, mood.cascade[1:]):
            self.next_order[high] = low
        self.with_hessian = self.top_order >= 3
        # scalar kernels for the 2D Tait Eulerian scenes, bit-identical to the generic ones (plane_tait.py)
        self.plane_tait = physics.dim == 2 and physics.eos_kind == TAIT and not physics.lagrangian
        damping = physics.viscous_damping * physics.viscosity if physics.viscous_operator == HESSIAN else 0.0
        self.physics_tuple = (physics.eos_kind, physics.eos, physics.lagrangian, physics.body_force,
                              physics.flux_kind, physics.mach_floor, self.top_order, damping)
        self.energy = physics.eos_kind == STIFFENED
        self.timer = PhaseTimer()
        self.fixed_geometry = (None if physics.lagrangian
                               else build_geometry(state.x, state.V, physics, domain, self.timer, self.walls))
        # the moving geometry last built and the state it is of: stable_dt and the step's first stage (and a
        # snapshot's ghosts) read the same state, so its neighbour search runs once
        self._moving_geometry = (None, None)
        # likewise the U, prim, p and c of the state last read: stable_dt's are the step's first stage's
        self._fields = (None, None)
        self._orders = (None, None)  # the geometry last staged and its rows' starting orders
        self._no_closing = np.zeros(0)
        n, nvar = state.VU.shape
        self._everyone = np.arange(n)  # a stage's rows, all of them (the particle count is the integrator's)
        self.viscous = physics.viscosity > 0.0
        self._dVU_viscous = np.zeros((n, nvar)) if self.viscous else None
        self._no_correction = np.zeros((0, physics.dim, physics.dim))
        # plane_tait.rates' viscous argument when the rates pass forms no viscous rows
        self._no_viscous_rows = (np.zeros((0, 2, 3)), 0.0, np.zeros((0, nvar)))
        # and its update argument when the rates pass makes no update
        self._no_update = (0.0, 0.0, 0.0, np.zeros((0, nvar)), np.zeros((0, nvar)), np.zeros((0, nvar)))
        nprim = physics.dim + 1 + (1 if self.energy else 0)
        hess_terms = n_hessian(physics.dim) if self.with_hessian else 0
        self._no_slip_images = (np.zeros((0, nprim)), np.zeros((0, nprim, physics.dim)),
                                np.zeros((0, nprim, hess_terms)))
        self._correction, self._corrected_for = None, None
        self._wall_hessian = None  # last stage's velocity Hessian: the bent wall ghosts (physics.bent_walls)
        self._step_start_bounds = None  # (geometry, lower, upper) of the step's first stage (mood.nad_bounds)
        self._no_bounds = (np.zeros((0, nvar)), np.zeros((0, nvar)))  # plane_tait.nad_check's, for no step-start bounds
        self._dVU = np.zeros((n, nvar))
        self._dV = np.zeros(n)
        self._dx = np.zeros((n, physics.dim))
        fixed = self.fixed_geometry
        # G . n per neighbour entry of a fixed geometry, the generic kernels filling the lower-index side's entries;
        # made at their first solve (the fast path keeps one row per pair instead, plane_tait.half_pairs)
        self._pair_flux = np.zeros((0, nvar))
        self._rate_weights = self._half_pairs = self._entry_pair = self._half_pair_flux = self._fit_entries = None
        self._taylor = None
        if self.plane_tait:
            V_all = with_ghost_volumes(state.V, fixed.ghosts)
            self._rate_weights = plane_tait.rate_weights(fixed.start, fixed.index, fixed.disp, fixed.dist, fixed.gradw,
                                                         V_all)
            pair_start, second, shape, self._entry_pair = plane_tait.half_pairs(fixed.start, fixed.index, fixed.disp,
                                                                                fixed.dist, fixed.mate)
            self._half_pairs = (pair_start, second, shape, plane_tait.pair_chunks(pair_start, plane_tait.PAIR_BLOCK))
            # the last row stays zero: coincident particles' entries read it
            self._half_pair_flux = np.zeros((second.size + 1, nvar))
            # every stage fills its rows (_slopes); the fourth column of each group stays zero
            self._taylor = np.zeros((V_all.size, plane_tait.TAYLOR_COLUMNS))
        if self.plane_tait and self.with_hessian:  # what the fast derivative pass reads (_slopes)
            fit = plane_tait.fit_entries(fixed.start, fixed.index, fixed.grad_w, fixed.hess_w)
            # where the fit reaches every neighbour, the geometry's own lists, not a copy of them
            self._fit_entries = (fit if fit[1].size < fixed.index.size
                                 else (fixed.start, fixed.index, fixed.grad_w, fixed.hess_w))
        self._unsolved = (np.zeros((0, nvar)), np.zeros(0, dtype=np.int64))
        # time.viscous_cfl caps the step at a multiple of h^2, calibrated at the paper's kernel (beta = 2), where the
        # Hessian operator's largest eigenvalue is 3.6 / dx^2; a narrower kernel stiffens it faster than h^2 falls
        # (10.7 / dx^2 at beta = 1.5), so the step is also held under the operator's own limit. On a fixed geometry
        # only: a moving one would need the estimate again every step.
        self.operator_viscous_step = 0.0
        if self.viscous and physics.viscous_operator == HESSIAN and fixed is not None:
            ghosts = fixed.ghosts
            radius = viscous_spectral_radius(
                fixed.start, fixed.index, fixed.viscous_hess_w,
                np.zeros(0, dtype=np.int64) if ghosts is None else ghosts.source,
                np.zeros(0) if ghosts is None else ghosts.sign.astype(float), physics.dim)
            if radius > 0.0:
                self.operator_viscous_step = VISCOUS_STEP_MARGIN * real_axis_limit(stages) / radius
        # implicit residual smoothing (smoothing.py): a steady state's pseudo-time only, on a fixed geometry
        self.residual_smoothing, self.smoothing_sweeps = float(residual_smoothing), int(smoothing_sweeps)
        # low-Mach preconditioning (preconditioning.py): beta of the continuity rate, 1 for none
        self.preconditioning = float(preconditioning)
        if not 0.0 < self.preconditioning <= 1.0:
            raise ValueError(f"preconditioning beta = {preconditioning} must lie in (0, 1]")
        if self.preconditioning < 1.0 and (physics.lagrangian or self.energy):
            raise ValueError("low-Mach preconditioning needs the Eulerian frame and the Tait EOS")
        # a scene that something drives gains energy, and a pseudo-time (preconditioning, residual smoothing) does
        # not follow the equations' energy
        driven = physics.body_force.size > 0 or any(np.any(wall.velocity) for wall in self.walls)
        undriven = (physics.eos_kind == TAIT and not driven and self.preconditioning == 1.0
                    and self.residual_smoothing == 0.0)
        self.energy_guard = EnergyGuard.watching(state, physics.eos) if watch_energy and undriven else None
        self._smoothing_neighbours = self._smoothing_work = None
        if self.residual_smoothing > 0.0:
            if fixed is None:
                raise ValueError("residual smoothing needs the Eulerian frame's fixed neighbourhoods")
            self._smoothing_neighbours = smoothing_neighbours(fixed.start, fixed.index, fixed.kern, fixed.self_kern,
                                                              state.V)
            self._smoothing_work = np.empty((3, n, nvar))

    def geometry(self, state: ParticleState) -> Geometry:
        if self.fixed_geometry is not None:
            return self.fixed_geometry
        built_for, geo = self._moving_geometry
        if built_for is not state:
            geo = build_geometry(state.x, state.V, self.physics, self.domain, self.timer, self.walls)
            self._moving_geometry = (state, geo)
        return geo

    def geometry_bytes(self, state: ParticleState) -> int:
        """Bytes held by neighbour lists, kernel values, MLS operators, the pair-flux buffer, the fast path's
        rate weights, pair list and Taylor rows, and the residual smoothing's lists (built now if Lagrangian)."""
        geo = self.geometry(state)
        arrays = [getattr(geo, f) for f in ("start", "index", "disp", "dist", "kern", "gradw", "self_kern", "grad_w",
                                            "hess_w", "mls_ok", "h", "viscous_hess_w", "mate")
                  if getattr(geo, f) is not None]
        weights = 0 if self._rate_weights is None else sum(a.nbytes for a in self._rate_weights)
        if self._half_pairs is not None:
            weights += (sum(a.nbytes for a in self._half_pairs) + self._entry_pair.nbytes + self._half_pair_flux.nbytes
                        + self._taylor.nbytes)
        if self._fit_entries is not None and self._fit_entries[1] is not geo.index:
            weights += sum(a.nbytes for a in self._fit_entries)
        if geo.wall_rows is not None:
            weights += sum(a.nbytes for a in vars(geo.wall_rows).values())
        if self._smoothing_neighbours is not None:
            weights += sum(a.nbytes for a in self._smoothing_neighbours) + self._smoothing_work.nbytes
        return int(sum(a.nbytes for a in arrays)) + self._pair_flux.nbytes + weights

    def ghost_state(self, state: ParticleState) -> dict[str, np.ndarray] | None:
        """Positions and fields of the wall ghosts of this state (None without walls), for output."""
        if not self.walls:
            return None
        ghosts = self.geometry(state).ghosts
        U, prim, p, c = self.fields(state)
        prim_all, _, _, p_all, _ = extend_fields(ghosts, prim, U, state.V, p, c, self.energy)
        n, d = state.V.size, self.physics.dim
        return {"ghost_position": ghosts.position, "ghost_density": prim_all[n:, 0],
                "ghost_velocity": prim_all[n:, 1:1 + d], "ghost_pressure": p_all[n:],
                "ghost_source": ghosts.source.astype(np.int64)}

    def carried_state(self) -> dict[str, np.ndarray]:
        """What the integrator carries from one step to the next besides the particles: the lagged velocity
        Hessian of the bent wall ghosts. A snapshot stores it so that a resumed run goes on exactly."""
        return {} if self._wall_hessian is None else {"lagged_velocity_hessian": self._wall_hessian.copy()}

    def restore(self, carried: dict[str, np.ndarray]) -> None:
        hessian = carried.get("lagged_velocity_hessian")
        self._wall_hessian = None if hessian is None else np.array(hessian, dtype=float)

    def fields(self, state: ParticleState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """U, prim, p and c of state's particles, kept for the state last read: stable_dt, the step's first stage and
        a snapshot's output read the same state, and none of them writes into the arrays. Only a final state is read
        here: MOOD's loop changes a stage's candidate in place, which stable_dt and the next stage read once it is
        done."""
        read_for, fields = self._fields
        if read_for is not state:
            fields = fields_of(state.VU, state.V, self.physics.eos_kind, self.physics.eos)
            self._fields = (state, fields)
        return fields

    def stable_dt(self, state: ParticleState, cfl: float, viscous_cfl: float) -> float:
        _, prim, _, c = self.fields(state)
        h = smoothing_length(state.V, self.physics.beta, self.physics.dim)
        closing = self._no_closing
        if self.fixed_geometry is None:
            # the acoustic bound does not see particles that close on each other faster than sound (colliding
            # streams)
            geo = self.geometry(state)
            closing = closing_times(geo.start, geo.index, geo.disp, geo.dist, prim, state.V.size)
        return float(_stable_dt(h, c, prim, self.physics.dim, self.physics.lagrangian,
                                self.physics.viscosity, cfl, viscous_cfl, self.preconditioning,
                                self.operator_viscous_step, closing))

    def end_preconditioning(self) -> bool:
        """Step the rates as they are from now on; True if they were preconditioned until now."""
        was = self.preconditioning < 1.0
        self.preconditioning = 1.0
        return was

    def first_inadmissible(self, state: ParticleState, particles: np.ndarray | None = None) -> tuple[int, str] | None:
        """(particle, reason) of the first particle whose state the EOS does not admit, None if all are; among the
        given particles (ascending) only, when MOOD's PAD has vouched for the others (_stage)."""
        if particles is None:
            particles = np.arange(state.V.size)
        if particles.size == 0:
            return None
        return inadmissible(particles, state.VU, state.V, state.x, self.physics.eos_kind, self.physics.eos)

    def step(self, state: ParticleState, dt: float) -> tuple[ParticleState, StepReport]:
        y0 = state
        yk = state
        order = np.full(state.V.size, self.top_order, dtype=np.int8)
        iterations = 0
        for a0, a1, fraction in self.stages:
            yk, ppd, extra, unchecked = self._stage(y0, yk, fraction * dt, a0, a1)
            np.minimum(order, ppd, out=order)
            iterations += extra
            # MOOD cannot repair an inadmissible order-1 update (or MOOD is off): stop before it spreads
            bad = self.first_inadmissible(yk, unchecked)
            if bad is not None:
                raise Instability(*bad)
        if self.energy_guard is not None:
            bad = self.energy_guard.check(yk)
            if bad is not None:
                raise Instability(*bad)
        if self.physics.lagrangian:  # Eulerian positions never move
            self._wrap_periodic(yk.x)
        fallbacks = int(np.count_nonzero(order < self.top_order))
        return yk, StepReport(order, iterations, fallbacks)

    def _stage(self, y0: ParticleState, yk: ParticleState, stage_dt: float, a0: float, a1: float):
        """a0 y0 + a1 (yk + stage_dt L(yk)), with MOOD's loop; stage_dt is the stage's fraction of the step. Also
        returns the particles whose admissibility MOOD's PAD left unchecked (None: all of them)."""
        timer = self.timer
        geo = self.geometry(yk)
        n = yk.V.size
        ghosts = geo.ghosts
        with timer("mls_derivatives"):
            Uk, prim, p, c = self.fields(yk)
            V_all = yk.V
            bend = None
            if ghosts is not None and self.physics.bent_walls and self.with_hessian:
                # the bend lags one stage behind (the Hessian it needs is fitted through the ghosts);
                # at a steady state it is exact
                if self._wall_hessian is None or self._wall_hessian.shape[0] != n:
                    self._wall_hessian = np.zeros((n, self.physics.dim, n_hessian(self.physics.dim)))
                bend = wall_bend(ghosts, self._wall_hessian, geo.wall_rows)
            if ghosts is not None:
                prim, U_all, V_all, p, c = extend_fields(ghosts, prim, Uk, yk.V, p, c, self.energy, bend)
            slopes, slip, viscous_grad, velocity_hessian = self._slopes(geo, prim, n, bend)
        ppd = self._starting_orders(geo)
        U_read = Uk if ghosts is None else U_all
        fields = (prim, U_read, V_all, p, c)
        rates = (self._dVU, self._dV, self._dx)
        out = ParticleState(np.empty_like(yk.x), np.empty_like(yk.V), np.empty_like(yk.VU))
        everyone = self._everyone

        # where the fast path's derivative pass gave the velocity Hessian, its rates pass forms the viscous rows
        viscous_in_rates = velocity_hessian is not None
        if self.viscous and not viscous_in_rates:
            with timer("viscous"):
                self._viscous_rows(geo, yk.V, V_all, prim, slopes, viscous_grad, everyone)

        # the fast rates pass also updates VU when nothing changes the rates after it (Eulerian: x and V stay)
        update_in_rates = (self.plane_tait and (viscous_in_rates or not self.viscous) and self.preconditioning == 1.0
                           and self.residual_smoothing == 0.0)

        def evaluate(active, phase):
            """The rates of the rows active and their candidates in out; the rows whose candidates changed."""
            with timer(phase):
                pairs = self._unsolved
                if active is everyone and self.plane_tait:
                    plane_tait.pair_fluxes(ppd, self._half_pairs, n, self._taylor, slip, self.physics_tuple,
                                           self._half_pair_flux)
                    viscous = ((velocity_hessian, self.physics.viscosity, self._dVU_viscous) if viscous_in_rates
                               else self._no_viscous_rows)
                    update = ((a0, a1, stage_dt, y0.VU, yk.VU, out.VU) if update_in_rates else self._no_update)
                    plane_tait.rates(active, geo.start, self._entry_pair, *self._rate_weights, fields,
                                     self.physics.body_force, rates, self._half_pair_flux, viscous, update)
                else:
                    if active is everyone and geo.mate is not None:
                        if self._pair_flux.shape[0] != geo.index.size:
                            self._pair_flux = np.zeros((geo.index.size, Uk.shape[1]))
                        pair_fluxes(ppd, geo.as_tuple(), fields, slopes, slip, self.physics_tuple, self._pair_flux)
                        pairs = (self._pair_flux, geo.mate)
                    compute_rates(active, ppd, geo.as_tuple(), fields, slopes, slip, self.physics_tuple, rates,
                                  pairs)
                if self.viscous and not (viscous_in_rates and active is everyone):
                    add_rows(active, self._dVU, self._dVU_viscous)
                if self.preconditioning < 1.0:
                    precondition_rates(active, self.preconditioning, prim, self._dVU)
                if self.residual_smoothing > 0.0:
                    if active is not everyone:
                        # MOOD's recomputed rows replace theirs among the stage's raw rates (kept by smooth_rates),
                        # and the whole field is smoothed again: smoothing couples every rate to its neighbours'
                        raw = self._smoothing_work[0]
                        raw[active] = self._dVU[active]
                        self._dVU[:] = raw
                        active = everyone
                    smooth_rates(self._smoothing_neighbours, yk.V, self.residual_smoothing, self.smoothing_sweeps,
                                 self._dVU, self._smoothing_work)
                if active is everyone and update_in_rates:
                    out.x[:] = y0.x
                    out.V[:] = y0.V
                else:
                    _combine(active, a0, a1, stage_dt, self.physics.lagrangian, y0.x, y0.V, y0.VU, yk.x, yk.V,
                             yk.VU, self._dx, self._dV, self._dVU, out.x, out.V, out.VU)
            return active

        evaluate(everyone, "fluxes")
        extra = 0
        unchecked = None
        if self.mood.enabled and self.top_order > self.lowest_order:
            with timer("mood_detect"):
                shift = self._source_shift(prim[:n], a1 * stage_dt, Uk.shape[1])
                lower, upper, flagged = self._bounds_and_detection(geo, U_read, y0, yk, a0, bend, out, ppd, shift)
            extra = self._mood_loop(evaluate, flagged, out, ppd, geo, lower, upper, shift)
            if self.mood.pad:
                # the PAD has checked the final state of every particle it could still lower (a recomputed one
                # again), so only those at the lowest order are left
                unchecked = np.flatnonzero(ppd[:n] <= self.lowest_order)
        return out, ppd[:n], extra, unchecked

    def _starting_orders(self, geo: Geometry) -> np.ndarray:
        """Each row's order at a stage's start, the ghosts' their sources': a fresh array, which MOOD lowers."""
        built_for, orders = self._orders
        if built_for is not geo:
            orders = np.where(geo.mls_ok, self.top_order, self.lowest_order).astype(np.int8)
            if geo.ghosts is not None:
                orders = np.concatenate([orders, orders[geo.ghosts.source]])
            self._orders = (geo, orders)
        return orders.copy()

    def _mood_loop(self, evaluate, flagged: np.ndarray, out: ParticleState, ppd: np.ndarray, geo: Geometry, lower,
                   upper, shift) -> int:
        """MOOD's a posteriori loop over the stage's candidate out, from the particles the detectors flagged in it:
        lower their order (ppd, in place), evaluate their neighbourhoods again and check the candidates that
        changed, until none is flagged; how many times it evaluated again."""
        mood, timer, ghosts = self.mood, self.timer, geo.ghosts
        n = out.V.size
        extra = 0
        while True:
            if flagged.size and mood.smooth_extrema:
                with timer("mood_detect"):
                    flagged = self._not_smooth(flagged, out, geo, ghosts, lower, upper, shift)
            if flagged.size == 0:
                return extra
            with timer("mood_detect"):
                _lower_orders(flagged, ppd, self.next_order)
                if ghosts is not None:
                    ppd[n:] = ppd[ghosts.source]
                recompute = neighbourhood(flagged, geo.start, geo.index, n)
            check = evaluate(recompute, "mood_recompute")
            extra += 1
            with timer("mood_detect"):
                flagged = self._detect(check, out, ppd, lower, upper, shift)

    def _detect(self, candidates: np.ndarray, out: ParticleState, ppd: np.ndarray, lower, upper, shift) -> np.ndarray:
        """The particles among candidates whose state in out a detector flags (mood.detect)."""
        mood = self.mood
        return detect(candidates, ppd, self.lowest_order, out.VU, out.V, out.x, lower, upper, mood.delta_abs,
                      mood.delta_rel, shift, mood.pad, mood.nad, self.physics.eos_kind, self.physics.eos)

    def _viscous_rows(self, geo: Geometry, V: np.ndarray, V_all: np.ndarray, prim: np.ndarray, slopes, viscous_grad,
                      everyone: np.ndarray) -> None:
        """The viscous rows into _dVU_viscous, by the case's operator, where the rates pass does not form them."""
        correction = self._no_correction
        if self.physics.viscous_operator == HESSIAN:
            velocity = np.ascontiguousarray(prim[:, 1:1 + self.physics.dim])
            fitted = hessians_at(everyone, geo.start, geo.index, geo.viscous_hess_w, velocity)
            hessian_viscous_rates(V, prim, slopes[0], fitted, self.physics.viscosity, self.energy, self._dVU_viscous)
            return
        if self.physics.viscous_operator == CORRECTED:
            if geo is not self._corrected_for:
                self._correction = gradient_correction(geo.start, geo.index, geo.disp, geo.dist, geo.gradw, V_all)
                self._corrected_for = geo
            correction = self._correction
        viscous_rates(geo.start, geo.index, geo.disp, geo.dist, geo.gradw, V_all, prim, viscous_grad,
                      self.physics.viscosity, self.energy, correction, self._dVU_viscous)

    def _bounds_and_detection(self, geo: Geometry, U_read: np.ndarray, y0: ParticleState, yk: ParticleState,
                              a0: float, bend, out: ParticleState, ppd: np.ndarray, shift: np.ndarray):
        """The NAD's admissible range of each particle, the extrema of U over its neighbourhood (and, where
        mood.nad_bounds takes in the step's start and the stage blends y0 back in, of y0's too), and the particles
        of the stage's candidate out that a detector flags."""
        mood = self.mood
        step_start = None
        if mood.nad_bounds_include_step_start and yk is not y0 and a0 > 0.0:
            # the stage blends y0 back in: its admissible range spans both states' neighbourhoods
            start_geo, lower0, upper0 = self._step_start_bounds
            if start_geo is not geo:  # Lagrangian: y0 over this stage's neighbours
                lower0, upper0 = local_bounds(geo.start, geo.index, self._extended_conservative(y0, geo.ghosts, bend))
            step_start = (lower0, upper0)
        if self.plane_tait:
            lower, upper, flagged = plane_tait.nad_check(
                geo.start, geo.index, U_read, self._no_bounds if step_start is None else step_start, ppd,
                self.lowest_order, (out.VU, out.V, out.x), (mood.delta_abs, mood.delta_rel, shift, mood.pad, mood.nad),
                self.physics.eos_kind, self.physics.eos)
        else:
            lower, upper = local_bounds(geo.start, geo.index, U_read)
            if step_start is not None:
                np.minimum(lower, step_start[0], out=lower)
                np.maximum(upper, step_start[1], out=upper)
            flagged = self._detect(self._everyone, out, ppd, lower, upper, shift)
        if mood.nad_bounds_include_step_start and yk is y0:
            # the step's first stage: its bounds are y0's, for the stages that blend y0 back in
            self._step_start_bounds = (geo, lower, upper)
        return lower, upper, flagged

    def _slopes(self, geo: Geometry, prim: np.ndarray, n: int, bend: np.ndarray | None):
        """MLS derivatives of prim (fluid rows, then the ghosts' by the chain rule), the ghosts' slip images, the
        gradients eq. 9 reads and, on the fast path with the Hessian viscous operator, the velocity Hessians (None
        elsewhere: the viscous term forms them itself, or needs none)."""
        ghosts = geo.ghosts
        hessian_viscosity = self.viscous and self.physics.viscous_operator == HESSIAN
        velocity_hessian = None
        n_rows = prim.shape[0]
        fast_derivatives = self.plane_tait and self.with_hessian
        if fast_derivatives:
            grad, hess, formed = plane_tait.derivatives(
                *self._fit_entries, geo.start, geo.index, geo.viscous_hess_w if hessian_viscosity else geo.hess_w,
                prim, hessian_viscosity, n_rows, self._taylor)
            if hessian_viscosity:
                velocity_hessian = formed
        else:
            grad, hess = apply_operators(geo.start, geo.index, geo.grad_w, geo.hess_w, prim, self.with_hessian,
                                         n_rows)
        if bend is not None:
            self._wall_hessian = hess[:n, 1:1 + self.physics.dim].copy()
        slip = self._no_slip_images
        viscous_grad = grad
        if ghosts is not None:
            slip = slip_images(ghosts, prim, grad, hess)
            eq9_on_ghosts = self.viscous and self.physics.viscous_operator != HESSIAN
            carried = carried_gradients(ghosts, grad, hess) if eq9_on_ghosts or bend is not None else None
            if eq9_on_ghosts:
                viscous_grad = np.concatenate([grad[:n], carried])
            fill_ghost_slopes(ghosts, grad, hess, n)
            if bend is not None:
                bent_slopes(ghosts, grad, hess, n, carried)
        if self.plane_tait and (ghosts is not None or not fast_derivatives):
            # the rows of the pair kernel's Taylor data that the derivative pass has not filled
            plane_tait.taylor_rows(prim, grad, hess, n if fast_derivatives else 0, self._taylor)
        return (grad, hess), slip, viscous_grad, velocity_hessian

    def _extended_conservative(self, state: ParticleState, ghosts, bend: np.ndarray | None) -> np.ndarray:
        """U of the fluid rows, then of the ghosts built from this state (as a stage builds them)."""
        if ghosts is None:
            return state.U
        U, prim, p, c = fields_of(state.VU, state.V, self.physics.eos_kind, self.physics.eos)
        return extend_fields(ghosts, prim, U, state.V, p, c, self.energy, bend)[1]

    def _not_smooth(self, flagged, candidate: ParticleState, geo: Geometry, ghosts, lower, upper, shift):
        """Drop from flagged the smooth extrema of the candidate (its MLS curvature keeps its sign)."""
        mood = self.mood
        U_all = self._extended_conservative(candidate, ghosts, None)
        around = neighbourhood(flagged, geo.start, geo.index, candidate.V.size)
        curvature = hessians_at(around, geo.start, geo.index, geo.hess_w, U_all)
        return keep_unsmooth(flagged, candidate.VU, candidate.V, candidate.x, lower, upper, mood.delta_abs,
                             mood.delta_rel, shift, curvature, geo.start, geo.index,
                             self.physics.eos_kind, self.physics.eos)

    def _source_shift(self, prim: np.ndarray, stage_dt: float, nvar: int) -> np.ndarray:
        """Per conservative variable, the most a body force changes it in this stage (0 without one)."""
        shift = np.zeros(nvar)
        force = self.physics.body_force
        if force.size:
            d = self.physics.dim
            rho_max = float(prim[:, 0].max())
            shift[1:1 + d] = stage_dt * rho_max * np.abs(force)
            if self.energy:
                shift[-1] = stage_dt * float(np.abs(prim[:, 0] * (prim[:, 1:1 + d] @ force)).max())
        return shift

    def _wrap_periodic(self, x: np.ndarray) -> None:
        for d, period in enumerate(self.domain.period[: x.shape[1]]):
            if period > 0.0:
                x[:, d] = self.domain.lower[d] + np.mod(x[:, d] - self.domain.lower[d], period)
