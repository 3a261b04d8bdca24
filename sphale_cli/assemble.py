"""Case -> solver: the only module that knows both the schema and the kernels.

It builds exactly what the case needs: a Tait case gets no energy column, an inviscid
one no viscous terms, an Eulerian one a geometry built once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .case import CaseError
from .case.schema import (BlastInitial, CartesianParticles, Case, DelaunayParticles, DiscDomain, RadialParticles,
                          RandomParticles, RiemannInitial, SnapshotInitial, TaitEOS, TammannEOS, TaylorGreenInitial,
                          UniformInitial)
from .layouts import Disc, Rectangle, cartesian, delaunay_barycentres, perturbed, radial
from .numerics.eos import STIFFENED, TAIT, tait_density
from .numerics.flux import RUSANOV, RUSANOV_LOW_MACH
from .numerics.ghosts import Wall
from .numerics.integrate import INTEGRATORS, Domain, Integrator, Mood, ParticleState, Physics
from .numerics.mood import inadmissible
from .numerics.state import conservative_from_primitive, primitives
from .problems.blast import blast_initial, uniform_initial
from .problems.riemann import riemann_initial
from .problems.snapshot import SnapshotError, snapshot_start
from .problems.taylor_green import taylor_green_initial


FLUXES = {"rusanov": RUSANOV, "rusanov_low_mach": RUSANOV_LOW_MACH}


@dataclass
class Simulation:
    case: Case
    physics: Physics
    mood: Mood
    domain: Domain
    integrator: Integrator
    initial: ParticleState
    start_time: float = 0.0        # the clock at the initial state (a resumed snapshot's time)
    start_note: str | None = None  # where the initial state came from, when not from the case alone

    @property
    def n_particles(self) -> int:
        return self.initial.V.size

    def fields(self, state: ParticleState, order: np.ndarray) -> dict[str, np.ndarray]:
        """The per-particle output fields of a snapshot."""
        # the integrator's: the next step's stable_dt reads the same state's
        U, prim, p, _ = self.integrator.fields(state)
        d = self.physics.dim
        out = {
            "position": state.x.copy(),
            "density": prim[:, 0].copy(),
            "velocity": prim[:, 1:1 + d].copy(),
            "pressure": p.copy(),
            "volume": state.V.copy(),
            "order": order.astype(np.int8),
        }
        if self.case.solves_energy:
            u2 = (prim[:, 1:1 + d] ** 2).sum(axis=1)
            out["internal_energy"] = U[:, -1] / U[:, 0] - 0.5 * u2
        return out


def eos_parameters(eos) -> tuple[int, np.ndarray]:
    if isinstance(eos, TaitEOS):
        return TAIT, np.array([eos.rho0, eos.c0, eos.gamma, eos.p0])
    if isinstance(eos, TammannEOS):
        return STIFFENED, np.array([eos.gamma, eos.pc])
    raise TypeError(f"no builder for eos kind {eos.kind!r}")


def _domain(spec):
    if isinstance(spec, DiscDomain):
        return Disc(tuple(spec.centre), spec.radius)
    (x0, x1), (y0, y1) = spec.bounds
    return Rectangle((x0, y0), (x1, y1))


def build_particles(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N x D) and volumes (N) of the case's layout."""
    particles = case.particles
    if isinstance(particles, CartesianParticles):
        return cartesian(particles.bounds, particles.counts(), particles.jitter, particles.seed)
    if isinstance(particles, RadialParticles):
        return radial(_domain(particles.domain), particles.spacing)
    if isinstance(particles, DelaunayParticles):
        return delaunay_barycentres(_domain(particles.domain), particles.spacing, seed=particles.seed)
    if isinstance(particles, RandomParticles):
        domain = _domain(particles.domain)
        x, V = delaunay_barycentres(domain, particles.spacing, seed=particles.seed)
        return perturbed(x, V, particles.amplitude, particles.seed, domain)
    raise TypeError(f"no builder for particle layout {particles.layout!r}")


def _state(s):
    return s.density, s.velocity, s.pressure


def initial_fields(case: Case, x: np.ndarray):
    init = case.initial
    if isinstance(init, RiemannInitial):
        return riemann_initial(x, init.interface, _state(init.left), _state(init.right))
    if isinstance(init, BlastInitial):
        return blast_initial(x, init.centre, init.radius, _state(init.inside), _state(init.outside))
    if isinstance(init, UniformInitial):
        return uniform_initial(x, _state(init.state))
    if isinstance(init, TaylorGreenInitial):
        _, eos = eos_parameters(case.eos)
        return taylor_green_initial(x, init.length, init.speed, case.eos.rho0, reynolds_number(case),
                                    np.vectorize(lambda p: tait_density(p, eos)))
    raise TypeError(f"no builder for initial condition {init.kind!r}")


_SIDES = {"left": (0, 0, 1.0), "right": (0, 1, -1.0), "bottom": (1, 0, 1.0), "top": (1, 1, -1.0)}


def build_walls(case: Case) -> tuple[Wall, ...]:
    """One Wall per wall side of the particle box; empty when the scene has none (no ghost machinery)."""
    box = case.particles.bounding_box()
    dim = case.case.dimension
    walls = []
    for name, side in case.boundaries.walls().items():
        axis, end, inward = _SIDES[name]
        velocity = np.asarray(side.velocity if side.velocity is not None else [0.0] * dim, dtype=float)
        walls.append(Wall(axis=axis, position=float(box[axis][end]), inward=inward, velocity=velocity))
    return tuple(walls)


def reynolds_number(case: Case) -> float:
    """Re = rho0 U0 L / mu of a Taylor-Green case (inf when inviscid)."""
    init = case.initial
    mu = case.fluid.viscosity
    return case.eos.rho0 * init.speed * init.length / mu if mu > 0.0 else np.inf


def _check_closure(geometry) -> None:
    """A closure that would turn a pair's weight negative (an anti-dissipative pair) is refused: on layouts too
    disordered for the kernel's support (the 100 x 100 cavity at beta = 1.5 and a jitter of 0.45: a factor of -0.11)."""
    report = None if geometry is None else geometry.closure
    if report is not None and report["smallest_factor"] <= 0.0:
        raise CaseError("scheme", [
            f"pair_weights = 'closed' would take a pair's weight to {report['smallest_factor']:.3g} times the "
            f"kernel's (the sums open by up to {report['open_sum_before']:.3g} of the pair weights): the layout is "
            "too disordered for the kernel's support; use less particles.jitter, a wider kernel (scheme.beta), or "
            "pair_weights = 'kernel', which does not conserve mass there"])


def build_domain(case: Case, V: np.ndarray) -> Domain:
    """The box of the cell grid and the period of each periodic direction."""
    support = 2.0 * case.scheme.beta * float(V.max()) ** (1.0 / case.case.dimension)
    box = case.particles.bounding_box()
    periodic = case.boundaries.periodic_axes()
    lower = np.zeros(2)
    period = np.zeros(2)
    for d, (lo, hi) in enumerate(box):
        lower[d] = lo
        if periodic[d]:
            period[d] = hi - lo
            if period[d] < 2.0 * support:
                raise CaseError("boundaries", [f"the periodic length {period[d]:g} along axis {d} is shorter than "
                                               f"twice the kernel support ({2 * support:g}): use more particles "
                                               "across it"])
    return Domain(lower=lower, period=period)


def nad_scales(case: Case, U: np.ndarray, eos_kind: int, eos: np.ndarray) -> np.ndarray:
    """Per conservative variable, the magnitude the absolute NAD tolerance is measured in."""
    nvar = U.shape[1]
    if case.mood.nad_scale == "none":
        return np.ones(nvar)
    prim, _, c = primitives(U, eos_kind, eos)
    d = case.case.dimension
    rho = prim[:, 0]
    speed = np.sqrt((prim[:, 1:1 + d] ** 2).sum(axis=1))
    scales = [rho.max()] + [float((rho * (speed + c)).max())] * d
    if case.solves_energy:
        scales.append(float(np.abs(U[:, -1]).max()))
    return np.array(scales)


def _check_admissible(x: np.ndarray, V: np.ndarray, U: np.ndarray, eos_kind: int, eos: np.ndarray) -> None:
    """The initial state as a step's end is checked (MOOD's PAD), so that a state the EOS cannot hold is an input
    error at set-up, not a NaN time step at the first step."""
    bad = inadmissible(np.arange(V.size), U * V[:, None], V, x, eos_kind, eos)
    if bad is not None:
        particle, reason = bad
        where = ", ".join(f"{value:g}" for value in x[particle])
        raise CaseError("initial", [f"the initial state of particle {particle} at x = ({where}) is not admissible: "
                                    f"{reason}"])


def assemble(case: Case) -> Simulation:
    dim = case.case.dimension
    eos_kind, eos = eos_parameters(case.eos)
    x, V = build_particles(case)
    start_time, start_note, carried = 0.0, None, {}
    if isinstance(case.initial, SnapshotInitial):
        init = case.initial
        try:
            start = snapshot_start(init.run, init.index, init.mode, x, V, case.solves_energy)
        except SnapshotError as error:
            raise CaseError("initial", [str(error)]) from None
        if start.time >= case.time.end:
            raise CaseError("time", [f"time.end = {case.time.end:g} is not after the resumed snapshot's time "
                                     f"{start.time:g}"])
        x, V, rho, velocity, pressure = start.x, start.V, start.rho, start.velocity, start.pressure
        start_time, start_note = start.time, f"initial state ({init.mode}) from {start.source}"
        carried = start.carried
    else:
        rho, velocity, pressure = initial_fields(case, x)
    U = conservative_from_primitive(rho, velocity, pressure, eos_kind, eos)
    _check_admissible(x, V, U, eos_kind, eos)
    body_force = np.asarray(case.fluid.body_force or [], dtype=float)
    if body_force.size and not np.any(body_force):
        body_force = np.empty(0)
    physics = Physics(dim=dim, eos_kind=eos_kind, eos=eos, lagrangian=case.frame.kind == "lagrangian",
                      beta=case.scheme.beta, body_force=body_force, viscosity=case.fluid.viscosity,
                      mls_factor=case.scheme.mls_support / (2.0 * case.scheme.beta),
                      viscous_operator=case.scheme.viscous_operator,
                      wall_extrapolation=case.scheme.wall_extrapolation,
                      viscous_damping=case.scheme.viscous_damping,
                      flux_kind=FLUXES[case.scheme.flux], mach_floor=case.scheme.mach_floor,
                      closed_pairs=case.scheme.pair_weights == "closed" and case.boundaries.closed(dim))
    mood = Mood(cascade=tuple(case.scheme.order_cascade()), enabled=case.mood.enabled, pad=case.mood.pad,
                nad=case.mood.nad, delta_abs=case.mood.nad_absolute * nad_scales(case, U, eos_kind, eos),
                delta_rel=case.mood.nad_relative, smooth_extrema=case.mood.smooth_extrema,
                nad_bounds_include_step_start=case.mood.nad_bounds == "stage_and_step")
    domain = build_domain(case, V)
    state = ParticleState(x=x, V=V, VU=U * V[:, None])
    smoothing = case.time.residual_smoothing
    sound_speed = case.time.preconditioning.sound_speed
    integrator = Integrator(physics, mood, domain, state, build_walls(case), INTEGRATORS[case.time.integrator],
                            residual_smoothing=smoothing.coefficient, smoothing_sweeps=smoothing.sweeps,
                            preconditioning=1.0 if sound_speed is None else (sound_speed / case.eos.c0) ** 2,
                            watch_energy=case.time.energy_guard and case.time.steady_acceleration.kind == "none")
    _check_closure(integrator.fixed_geometry)
    integrator.restore(carried)
    return Simulation(case, physics, mood, domain, integrator, state, start_time, start_note)
