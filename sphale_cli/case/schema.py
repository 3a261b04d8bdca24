"""The case file schema: every section, key, default and allowed range of a sphale case.

The models are frozen and forbid unknown keys, so a typo fails at load time with the
field's dotted path. Field descriptions are the user documentation: ``docgen`` turns
them into ``docs/case-reference.md``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
AboveOne = Annotated[float, Field(gt=1.0, allow_inf_nan=False)]


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- [case] ---------------------------------------------------------------------------
class CaseInfo(Section):
    name: str = Field(description="Short identifier; the default output directory is runs/<name>.",
                      pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = Field("", description="Free text, copied to the run's metadata.")
    dimension: Literal[1, 2] = Field(description="Spatial dimension D.")


# --- [eos] ----------------------------------------------------------------------------
class TaitEOS(Section):
    """Barotropic Tait law: p = rho0 c0^2/gamma ((rho/rho0)^gamma - 1) + p0. No energy equation."""
    kind: Literal["tait"]
    rho0: PositiveFloat = Field(description="Reference density [kg/m^3].")
    c0: PositiveFloat = Field(description="Reference sound speed [m/s].")
    gamma: AboveOne = Field(description="Polytropic exponent, > 1.")
    p0: FiniteFloat = Field(0.0, description="Background pressure [Pa].")


class TammannEOS(Section):
    """Stiffened gas: p = (gamma - 1) rho e - gamma pc. Full energy equation."""
    kind: Literal["tammann"]
    gamma: AboveOne = Field(description="Ratio of specific heats, > 1.")
    pc: FiniteFloat = Field(0.0, ge=0.0, description="Stiffening pressure [Pa], >= 0 (0: ideal gas).")


EOS = Annotated[Union[TaitEOS, TammannEOS], Field(discriminator="kind")]


# --- [fluid] --------------------------------------------------------------------------
class Fluid(Section):
    viscosity: FiniteFloat = Field(0.0, ge=0.0, description="Dynamic viscosity mu [Pa s]; 0 = inviscid "
                                   "(no viscous flux is computed at all).")
    body_force: list[FiniteFloat] | None = Field(None, description="Body force per unit mass [m/s^2], "
                                                 "D components; omitted = none.")


# --- [frame] --------------------------------------------------------------------------
class Frame(Section):
    kind: Literal["eulerian", "lagrangian"] = Field(
        description="eulerian: particles fixed, w = 0, neighbours and MLS operators built once; "
                    "lagrangian: w = u, particles move (eq. 7) and volumes evolve (eq. 6).")


# --- [particles] ----------------------------------------------------------------------
class CartesianParticles(Section):
    layout: Literal["cartesian"]
    bounds: list[list[FiniteFloat]] = Field(description="Box [[xmin, xmax], ...] per dimension "
                                            "(1D also accepts [xmin, xmax]).")
    count: list[int] | None = Field(None, description="Particles per dimension (1D also accepts an "
                                    "integer). Give count or spacing, not both.")
    spacing: PositiveFloat | None = Field(None, description="Particle spacing dx; the count per "
                                          "dimension is round(length/dx).")
    jitter: float = Field(0.0, ge=0.0, lt=0.5, description="Disorder: each coordinate of each particle moves by "
                          "jitter x the spacing x a uniform draw on [-1, 1), so every particle stays inside its own "
                          "cell (off the box's sides and walls); volumes stay the cell's. In [0, 0.5); 0: the lattice.")
    seed: int = Field(0, ge=0, description="Seed of the jitter's draws.")

    @field_validator("bounds", mode="before")
    @classmethod
    def _flat_bounds(cls, value):
        if isinstance(value, (list, tuple)) and len(value) == 2 and all(
                isinstance(v, (int, float)) for v in value):
            return [list(value)]
        return value

    @field_validator("count", mode="before")
    @classmethod
    def _scalar_count(cls, value):
        return [value] if isinstance(value, int) else value

    @model_validator(mode="after")
    def _check(self):
        for axis, pair in enumerate(self.bounds):
            if len(pair) != 2 or not pair[1] > pair[0]:
                raise ValueError(f"bounds[{axis}] = {pair} is not allowed: it must be [lo, hi] with hi > lo")
        if (self.count is None) == (self.spacing is None):
            raise ValueError("give exactly one of count or spacing")
        if self.count is not None:
            if len(self.count) != len(self.bounds):
                raise ValueError(f"count = {self.count} has {len(self.count)} entries, "
                                 f"bounds has {len(self.bounds)}")
            if any(n < 2 for n in self.count):
                raise ValueError(f"count = {self.count} is not allowed: at least 2 particles per dimension")
        return self

    def counts(self) -> list[int]:
        if self.count is not None:
            return list(self.count)
        return [max(2, int(round((hi - lo) / self.spacing))) for lo, hi in self.bounds]


    def bounding_box(self) -> list[list[float]]:
        return [list(pair) for pair in self.bounds]


class DiscDomain(Section):
    kind: Literal["disc"]
    centre: list[FiniteFloat] = Field(description="Centre [x, y] [m].")
    radius: PositiveFloat = Field(description="Radius [m].")

    @field_validator("centre")
    @classmethod
    def _two(cls, value):
        if len(value) != 2:
            raise ValueError(f"centre = {value} must have 2 components")
        return value

    def bounding_box(self) -> list[list[float]]:
        (cx, cy), r = self.centre, self.radius
        return [[cx - r, cx + r], [cy - r, cy + r]]


class RectangleDomain(Section):
    kind: Literal["rectangle"]
    bounds: list[list[FiniteFloat]] = Field(description="[[xmin, xmax], [ymin, ymax]] [m].")

    @model_validator(mode="after")
    def _check(self):
        if len(self.bounds) != 2:
            raise ValueError(f"bounds = {self.bounds} must give 2 axes")
        for axis, pair in enumerate(self.bounds):
            if len(pair) != 2 or not pair[1] > pair[0]:
                raise ValueError(f"bounds[{axis}] = {pair} is not allowed: it must be [lo, hi] with hi > lo")
        return self

    def bounding_box(self) -> list[list[float]]:
        return [list(pair) for pair in self.bounds]


Domain2D = Annotated[Union[DiscDomain, RectangleDomain], Field(discriminator="kind")]


class _LayoutInDomain(Section):
    """A layout that fills a domain: its box is the domain's."""

    def bounding_box(self) -> list[list[float]]:
        return self.domain.bounding_box()


class RadialParticles(_LayoutInDomain):
    """Concentric rings at spacing dx inside a disc, about 2 pi r / dx particles per ring."""
    layout: Literal["radial"]
    domain: DiscDomain
    spacing: PositiveFloat = Field(description="Ring spacing and nominal particle spacing dx [m].")


class DelaunayParticles(_LayoutInDomain):
    """Barycentres of a Delaunay triangulation of a quasi-uniform point set; volume = triangle area."""
    layout: Literal["delaunay"]
    domain: Domain2D
    spacing: PositiveFloat = Field(description="Nominal particle spacing dx (sqrt of the mean volume) [m].")
    seed: int = Field(0, ge=0, description="Seed of the generating points' jitter.")


class RandomParticles(_LayoutInDomain):
    """The Delaunay layout with each particle displaced by a random fraction of its local spacing."""
    layout: Literal["random"]
    domain: Domain2D
    spacing: PositiveFloat = Field(description="Nominal particle spacing dx [m].")
    seed: int = Field(0, ge=0, description="Seed of the layout and of the displacements.")
    amplitude: float = Field(0.25, gt=0.0, le=1.0, description="Largest displacement as a fraction of the "
                             "local spacing sqrt(V), in (0, 1].")


Particles = Annotated[Union[CartesianParticles, RadialParticles, DelaunayParticles, RandomParticles],
                      Field(discriminator="layout")]


# --- [initial] ------------------------------------------------------------------------
class FluidState(Section):
    density: PositiveFloat = Field(description="Density [kg/m^3], > 0.")
    velocity: list[FiniteFloat] = Field(description="Velocity [m/s], D components (1D also accepts a number).")
    pressure: FiniteFloat | None = Field(None, description="Pressure [Pa]; tammann only (Tait derives "
                                         "it from density).")

    @field_validator("velocity", mode="before")
    @classmethod
    def _scalar_velocity(cls, value):
        return [value] if isinstance(value, (int, float)) else value


class RiemannInitial(Section):
    kind: Literal["riemann"]
    interface: FiniteFloat = Field(description="x position of the initial discontinuity; x <= interface is left.")
    left: FluidState
    right: FluidState


class BlastInitial(Section):
    """The inside state within a circle (1D: an interval) of the given radius, the outside state beyond."""
    kind: Literal["blast"]
    centre: list[FiniteFloat] = Field(description="Centre of the blast, D components [m].")
    radius: PositiveFloat = Field(description="Radius of the high-pressure region [m]; r <= radius is inside.")
    inside: FluidState
    outside: FluidState


class UniformInitial(Section):
    """One state everywhere."""
    kind: Literal["uniform"]
    state: FluidState


class TaylorGreenInitial(Section):
    """Taylor-Green vortices (paper eqs. 12-14) on [0, L]^2; density from the EOS of the analytic pressure."""
    kind: Literal["taylor_green"]
    length: PositiveFloat = Field(1.0, description="Period L [m].")
    speed: PositiveFloat = Field(1.0, description="Velocity scale U0 [m/s].")


class SnapshotInitial(Section):
    """A snapshot of an earlier run (its run.h5). mode = "resume": the particles, their volumes and fields as
    they were, and the clock goes on from the snapshot's time (time.end stays absolute); the [particles] layout
    must hold as many particles. mode = "map": the [particles] layout, with density, velocity (and pressure)
    interpolated by quadratic MLS from the snapshot's particles and the clock from 0: a coarse run's state as
    the start of a finer one, for steady problems whose end state does not depend on the start."""
    kind: Literal["snapshot"]
    run: str = Field(description="The earlier run's directory, or its run.h5 (relative to the working directory).")
    index: int = Field(-1, description="Snapshot number; negative counts from the last (-1: the final snapshot).")
    mode: Literal["resume", "map"] = Field("resume", description="resume (same particles, the clock goes on) or "
                                           "map (this layout, fields interpolated, the clock from 0).")


Initial = Annotated[Union[RiemannInitial, BlastInitial, UniformInitial, TaylorGreenInitial, SnapshotInitial],
                    Field(discriminator="kind")]


# --- [boundaries] ---------------------------------------------------------------------
class FreeSide(Section):
    """Nothing beyond the edge: truncated kernel support (waves must not reach it)."""
    kind: Literal["free"]


class PeriodicSide(Section):
    """Neighbours across the period; the opposite side must be periodic too."""
    kind: Literal["periodic"]


class WallSide(Section):
    """No-slip solid wall on the box edge, by mirror ghost particles (u_G = 2 u_W - u_F, eq. 19)."""
    kind: Literal["wall"]
    velocity: list[FiniteFloat] | None = Field(None, description="Wall velocity [m/s], D components "
                                               "(tangential; omitted = at rest).")


SideCondition = Annotated[Union[FreeSide, PeriodicSide, WallSide], Field(discriminator="kind")]
_FREE = FreeSide(kind="free")


class Boundaries(Section):
    left: SideCondition = Field(_FREE, description="x = xmin.")
    right: SideCondition = Field(_FREE, description="x = xmax.")
    bottom: SideCondition = Field(_FREE, description="y = ymin (2D only).")
    top: SideCondition = Field(_FREE, description="y = ymax (2D only).")

    def closed(self, dimension: int) -> bool:
        """Every side periodic or a wall: nothing enters or leaves the domain (1D: left and right)."""
        sides = (self.left, self.right) if dimension == 1 else (self.left, self.right, self.bottom, self.top)
        return all(side.kind != "free" for side in sides)

    def periodic_axes(self) -> list[bool]:
        return [self.left.kind == "periodic", self.bottom.kind == "periodic"]

    def walls(self) -> dict[str, "WallSide"]:
        return {name: side for name in ("left", "right", "bottom", "top")
                if (side := getattr(self, name)).kind == "wall"}


# --- [scheme] -------------------------------------------------------------------------
class Scheme(Section):
    kernel: Literal["cubic_spline"] = Field("cubic_spline", description="SPH kernel (Monaghan-Lattanzio cubic spline, support 2h).")
    beta: PositiveFloat = Field(2.0, description="h_i = beta V_i^(1/D).")
    flux: Literal["rusanov", "rusanov_low_mach"] = Field(
        "rusanov", description="Riemann solver at the midpoints. rusanov: the paper's, in the moving frame; "
        "rusanov_low_mach: momentum dissipation scaled by the local Mach number (S_u = |u.n| + theta c, theta = "
        "min(1, max(M, mach_floor))) on pairs where both particles keep the top order, full Rusanov on MOOD's "
        "fallback pairs (MOOD is the shock sensor).")
    mach_floor: float = Field(0.01, gt=0.0, le=1.0, description="Lower bound of theta for rusanov_low_mach: "
                              "keeps some dissipation at stagnation points.")
    order: Literal[1, 2, 3] = Field(3, description="Highest reconstruction order: 1 = first-order "
                                    "(parachute), 2 = linear, 3 = quadratic Taylor from the MLS Hessian.")
    viscous_operator: Literal["paper", "corrected", "hessian"] = Field(
        "paper", description="paper: eq. 9, sum_j V_j (Fv_j - Fv_i) . grad W_ij; corrected: the same with "
        "B_i^-1 grad W_ij, B_i = sum_j V_j grad W_ij (x) (r_j - r_i), exact for linear stress on any layout; "
        "hessian: mu (lap u + grad div u) from a quartic MLS fit's Hessian, exact on quartic velocity fields "
        "and fourth order on a uniform lattice, but a pair exchange no longer (momentum is conserved where "
        "the layout is symmetric).")
    wall_extrapolation: Literal["linear", "quadratic", "wall_curvature"] = Field(
        "linear", description="Velocity of the wall ghosts. linear: eq. 19, u_G = 2 u_W - u_F (odd about the "
        "wall, a kink in the curvature); quadratic: plus d^2 d_nn u_F (d the fluid particle's wall distance, "
        "the Hessian of the previous Runge-Kutta stage) with the ghost's derivatives continued from its "
        "fluid particle, so a profile quadratic in the wall distance continues smoothly through the wall; "
        "wall_curvature: the same with d_nn u at the wall, extrapolated linearly from the first two particle "
        "rows, so a profile cubic in the wall distance continues exactly (thin boundary layers). "
        "Needs order 3.")
    viscous_damping: FiniteFloat = Field(
        0.25, ge=0.0, description="With viscous_operator = 'hessian' and flux = 'rusanov_low_mach': the momentum "
        "jump at each top-order pair is also dissipated at viscous_damping * nu / r_ij (alpha-damping of viscous "
        "fluxes), which the quartic Hessian needs against grid-scale waves near walls; 0 turns it off.")
    mls_support: float = Field(
        4.0, gt=2.0, description="Support radius of the MLS weight (a cubic spline) in particle spacings "
        "V^(1/D); 4 = 2 beta at beta = 2 is the SPH kernel itself (METHOD.md's calibration). 3 is better on "
        "R1, R2, the blast and Taylor-Green, worse on the impulsively started Couette flow: docs/schemes.md.")
    pair_weights: Literal["kernel", "closed"] = Field(
        "closed", description="Weight of each pair's flux. kernel: the paper's, 2 V_j |grad W_ij|; on a "
        "disordered layout its sums sum_j V_j grad W_ij miss zero, and the rates' zero-order term, which keeps a "
        "uniform state uniform, is then a source of mass in the Eulerian frame (a jittered Poiseuille flow "
        "gains 15% by t = 40 s). closed: on a fixed (Eulerian) geometry of a closed domain (every side periodic "
        "or a wall), the pairs' weights take once, at the start, the least change relative to their own that "
        "closes every particle's sum, so the scheme both conserves mass and keeps a uniform state uniform. A "
        "lattice's sums are closed already: it keeps the kernel's weights bit for bit. The Lagrangian frame, "
        "whose mass flux is relative to the particles, and a domain with a free side keep the kernel's weights: "
        "docs/schemes.md, 'Closed pair weights'.")
    cascade: list[Literal[1, 2, 3]] | None = Field(
        None, min_length=1, description="MOOD order cascade, highest first, ending at 1 (default [order, 1] as in the paper).")

    @model_validator(mode="after")
    def _check_cascade(self):
        if self.mls_support > 2.0 * self.beta:
            raise ValueError(f"mls_support = {self.mls_support} is not allowed: it cannot exceed the kernel "
                             f"support 2 beta = {2.0 * self.beta} (the neighbour lists end there)")
        if self.cascade is not None:
            c = self.cascade
            if c[0] != self.order or c[-1] != 1 or any(a <= b for a, b in zip(c, c[1:])):
                raise ValueError(f"cascade = {c} is not allowed: it must start at order = {self.order}, "
                                 "decrease strictly and end at 1")
        return self

    def order_cascade(self) -> list[int]:
        if self.cascade is not None:
            return list(self.cascade)
        return [self.order, 1] if self.order > 1 else [1]


# --- [mood] ---------------------------------------------------------------------------
class Mood(Section):
    enabled: bool = Field(True, description="A posteriori order detection; off = every particle at scheme.order.")
    pad: bool = Field(True, description="Physical admissibility detector: finite values, rho > 0, and "
                      "p + pc > 0 for tammann.")
    nad: bool = Field(True, description="Numerical admissibility detector (relaxed discrete maximum principle, eqs. 10-11).")
    nad_absolute: FiniteFloat = Field(1e-4, ge=0.0, description="Absolute NAD tolerance delta_abs "
                                      "(in units of nad_scale).")
    nad_relative: FiniteFloat = Field(1e-3, ge=0.0, description="Relative NAD tolerance: delta = "
                                      "max(delta_abs, nad_relative (max - min)) over the neighbourhood.")
    smooth_extrema: bool = Field(
        True, description="Accept a NAD violation where the candidate is a smooth extremum: its MLS second "
                          "derivatives keep one sign over the neighbourhood with min|.| >= max|.|/2 in every "
                          "direction (the u2 relaxation of Diot, Clain & Loubere 2012). On by default: R1 and "
                          "the blast are unchanged to every printed digit, R2 within 0.2% of its density "
                          "overshoot (docs/schemes.md). false: the paper's NAD.")
    nad_bounds: Literal["stage", "stage_and_step"] = Field(
        "stage", description="The states the NAD takes its bounds from. stage: the state the Runge-Kutta stage "
                             "starts from (the paper). stage_and_step: that state and the step's start, since an "
                             "SSP stage a0 y0 + a1 (yk + dt L(yk)) is a convex blend of the two; it keeps "
                             "ssprk43's half-step stages from flagging smooth flow (docs/schemes.md).")
    nad_scale: Literal["initial_magnitude", "none"] = Field(
        "initial_magnitude",
        description="initial_magnitude: delta_abs is multiplied, per conservative variable, by its global "
                    "magnitude at t = 0 (density: max rho; momentum: max rho(|u| + c); energy: max rho E); "
                    "none: delta_abs is in SI units as in the paper.")


# --- [time] ---------------------------------------------------------------------------
# The step's multiple of a forward-Euler step each integrator stays SSP at; the stages themselves are
# numerics.integrate.INTEGRATORS (the case layer does not import the numerics).
SSP_COEFFICIENTS = {"ssprk3": 1.0, "ssprk43": 2.0}


class SteadyAcceleration(Section):
    """Reach a steady state in fewer steps; the steady state is the scheme's own."""
    kind: Literal["none", "rre"] = Field(
        "none", description="none: plain time stepping. rre: cycles of reduced-rank extrapolation (Sidi 2017): "
                            "where each steady window closes the state is sampled, and after rank + 2 samples "
                            "the state jumps to their RRE limit. The transient is then not time-accurate; "
                            "needs time.steady_tolerance.")
    rank: int = Field(6, ge=1, le=30, description="Slow modes removed per cycle; a cycle lasts rank + 1 windows.")
    start: float = Field(5.0, ge=0.0, description="Simulated time [s] before the first sample (the spin-up).")
    stop_factor: float = Field(
        1.0, ge=1.0, description="No extrapolation once the change rate is below stop_factor x "
                                 "steady_tolerance, so that the last stretch is plain time stepping; 1: "
                                 "extrapolate until the steady test passes (its window after a jump is plain "
                                 "steps either way).")


class ResidualSmoothing(Section):
    """Implicit residual smoothing for a steady state's pseudo-time (docs/schemes.md)."""
    coefficient: float = Field(
        0.0, ge=0.0, le=50.0,
        description="eps of (1 + eps) Rs_i - eps sum_j a_ij Rs_j = R_i, a_ij a top-hat average over the fluid "
                    "neighbours: the rates' grid-scale modes are damped about 1 + eps times, the smooth ones "
                    "barely, so the step may grow where only the steady state is judged. 0: off (the rates as "
                    "they are). Needs time.steady_tolerance and the Eulerian frame; cfl may then reach (1 + eps) "
                    "times the integrator's SSP coefficient. With MOOD on, each recomputation of flagged "
                    "neighbourhoods smooths the whole field again.")
    sweeps: int = Field(2, ge=1, le=20, description="Jacobi sweeps of that system per rate evaluation, each one "
                                                    "neighbour sum per conservative variable.")


class Preconditioning(Section):
    """Low-Mach preconditioning of a steady state's pseudo-time (docs/schemes.md)."""
    sound_speed: PositiveFloat | None = Field(
        None, description="c' [m/s]: the continuity rate is scaled by (c' / eos.c0)^2 and the velocity rate kept, "
                          "so that sound runs at about c' instead of c0 and the step, h / (c + |u|), grows toward "
                          "h / (c' + |u|); the steady state is the scheme's own. Well above the flow speed and "
                          "below eos.c0; needs time.steady_tolerance, eos.kind = 'tait' and the Eulerian frame. Once the "
                          "preconditioned rates pass the steady test the run steps on without it and must pass the "
                          "test again. The step is then capped by the flow: the 100 x 100 Re 1000 cavity takes "
                          "c' = 4 at cfl = 3.0. Omitted: off.")


class Time(Section):
    end: PositiveFloat = Field(description="Final simulation time [s].")
    integrator: Literal["ssprk3", "ssprk43"] = Field(
        "ssprk3", description="ssprk3: the paper's three-stage third-order SSP Runge-Kutta (Shu-Osher), SSP "
        "coefficient 1. ssprk43: four-stage third-order SSP Runge-Kutta (Spiteri-Ruuth), SSP coefficient 2: SSP "
        "at twice ssprk3's step for 4/3 of its work, 1.5 times fewer flux evaluations per unit time.")
    cfl: float = Field(0.4, description="Courant number on h / (c + |u - w|), in (0, C], C the integrator's SSP "
                       "coefficient (1 for ssprk3, 2 for ssprk43). In the Lagrangian frame also on the time in "
                       "which two neighbours would meet at their velocity difference.")
    viscous_cfl: float = Field(0.125, description="Viscous limit dt <= viscous_cfl h^2 rho / mu, in (0, C] as "
                               "cfl. With the Hessian viscous operator on a fixed (Eulerian) geometry the step is "
                               "also held under 0.9 of the integrator's stability limit for the operator's largest "
                               "eigenvalue, which the h^2 bound misses at a narrower kernel (scheme.beta < 2).")
    max_steps: int = Field(1_000_000, gt=0, description="Stop with an error after this many steps.")
    energy_guard: bool = Field(True, description="Stop as unstable when the mechanical energy (kinetic plus what "
                               "the Tait EOS stores in compression) of a scene that nothing drives (Tait, no body "
                               "force, no moving wall, no preconditioning, residual smoothing or steady "
                               "acceleration) rises over the lowest it has been by more than 1% of its start, which "
                               "neither the equations nor the scheme can do: an unstable step, or a wave reaching a "
                               "free boundary.")
    steady_tolerance: PositiveFloat | None = Field(
        None, description="Stop early, as a success, when the relative change of the velocity field per unit "
                          "time over the last steady_window, ||u(t) - u(t - T)|| / (||u(t)|| T), falls below this "
                          "[1/s]; omitted = run to the end time.")
    steady_window: PositiveFloat = Field(
        1.0, description="T [s] of steady_tolerance: long against acoustic periods (L/c), which a weakly "
                         "compressible flow keeps ringing with, short against the flow's own time scale.")
    steady_acceleration: SteadyAcceleration = SteadyAcceleration()
    residual_smoothing: ResidualSmoothing = ResidualSmoothing()
    preconditioning: Preconditioning = Preconditioning()

    @model_validator(mode="after")
    def _acceleration_needs_a_tolerance(self):
        if self.steady_acceleration.kind != "none" and self.steady_tolerance is None:
            raise ValueError(f"time.steady_acceleration.kind = {self.steady_acceleration.kind!r} needs "
                             "time.steady_tolerance: it accelerates the approach to a steady state")
        if self.residual_smoothing.coefficient > 0.0 and self.steady_tolerance is None:
            raise ValueError(f"time.residual_smoothing.coefficient = {self.residual_smoothing.coefficient:g} needs "
                             "time.steady_tolerance: the smoothed rates keep the steady state but not the "
                             "transient")
        if self.preconditioning.sound_speed is not None and self.steady_tolerance is None:
            raise ValueError(f"time.preconditioning.sound_speed = {self.preconditioning.sound_speed:g} needs "
                             "time.steady_tolerance: the preconditioned pseudo-time keeps the steady state but not "
                             "the transient")
        return self

    @model_validator(mode="after")
    def _within_the_ssp_coefficient(self):
        ssp = SSP_COEFFICIENTS[self.integrator]
        smoothing = self.residual_smoothing.coefficient
        for name, limit in (("cfl", ssp * (1.0 + smoothing)), ("viscous_cfl", ssp)):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value <= limit):
                reason = "the integrator's SSP coefficient"
                if name == "cfl" and smoothing > 0.0:
                    reason = (f"(1 + time.residual_smoothing.coefficient) = {1.0 + smoothing:g} times the "
                              f"integrator's SSP coefficient {ssp:g}")
                raise ValueError(f"time.{name} = {value} is not allowed: with integrator = {self.integrator!r} it "
                                 f"must lie in (0, {limit:g}] ({reason})")
        return self


# --- [output] -------------------------------------------------------------------------
class Output(Section):
    directory: str | None = Field(None, description="Run directory; default runs/<case.name>. An existing "
                                  "run is never overwritten without --overwrite.")
    every: PositiveFloat | None = Field(None, description="Snapshot interval in simulation time; snapshots "
                                        "at t = 0 and at the end are always written.")
    formats: list[Literal["vtu", "hdf5"]] = Field(["vtu", "hdf5"], description="Snapshot formats.")
    log_every: int = Field(1, gt=0, description="Write a log.jsonl record every this many steps.")
    ghosts: bool = Field(False, description="Also write the wall ghost particles of each snapshot (HDF5 datasets "
                         "ghost_position, ghost_velocity, ghost_density, ghost_source); never as fluid particles.")


# --- [reference] ----------------------------------------------------------------------
class ExactRiemannReference(Section):
    kind: Literal["exact_riemann"]


class NoReference(Section):
    kind: Literal["none"]


class RadialFVReference(Section):
    """Fine-mesh 1D finite-volume solution in cylindrical symmetry (second order), for blast cases."""
    kind: Literal["radial_fv"]
    cells: int = Field(8000, ge=100, description="Cells over the disc radius.")


class TaylorGreenReference(Section):
    """Analytic decaying Taylor-Green flow (eqs. 12-16) with Re = rho0 U0 L / mu."""
    kind: Literal["taylor_green"]


class CouetteReference(Section):
    """Transient plane Couette flow (eq. 17) between walls at the box's bottom and top; the top moves."""
    kind: Literal["couette"]


class PoiseuilleReference(Section):
    """Transient plane Poiseuille flow (eq. 18, physical sign) driven by fluid.body_force[0]."""
    kind: Literal["poiseuille"]


class CavityReference(Section):
    """Lid-driven cavity centrelines of Ghia, Ghia & Shin (1982), Re = 100, 400 or 1000; at the same points also
    against a fine-grid finite-difference solution (reference/fd_cavity.py, Richardson-extrapolated from 256 and
    512 intervals), and at Re = 1000 against the spectral solution of Botella & Peyret (1998)."""
    kind: Literal["ghia1982"]


Reference = Annotated[Union[ExactRiemannReference, RadialFVReference, TaylorGreenReference, CouetteReference,
                            PoiseuilleReference, CavityReference, NoReference], Field(discriminator="kind")]


# --- the case -------------------------------------------------------------------------
class Case(Section):
    case: CaseInfo
    eos: EOS
    fluid: Fluid = Fluid()
    frame: Frame
    particles: Particles
    boundaries: Boundaries = Boundaries()
    initial: Initial
    scheme: Scheme = Scheme()
    mood: Mood = Mood()
    time: Time
    output: Output = Output()
    reference: Reference = NoReference(kind="none")

    @model_validator(mode="after")
    def _consistent(self):
        dim = self.case.dimension
        box = self.particles.bounding_box()
        if len(box) != dim:
            raise ValueError(f"particles (layout {self.particles.layout!r}) span {len(box)} axes but "
                             f"case.dimension = {dim}")
        if self.fluid.body_force is not None and len(self.fluid.body_force) != dim:
            raise ValueError(f"fluid.body_force = {self.fluid.body_force} must have {dim} components")
        self._check_boundaries(dim)
        smoothing = self.time.residual_smoothing.coefficient
        if smoothing > 0.0 and self.frame.kind != "eulerian":
            raise ValueError(f"time.residual_smoothing.coefficient = {smoothing:g} needs frame.kind = 'eulerian' "
                             f"(not {self.frame.kind!r}): it averages over neighbourhoods built once")
        self._check_preconditioning()
        if isinstance(self.initial, RiemannInitial):
            self._check_riemann(self.initial, dim)
        elif isinstance(self.initial, BlastInitial):
            if len(self.initial.centre) != dim:
                raise ValueError(f"initial.centre = {self.initial.centre} must have {dim} components")
            self._check_states({"inside": self.initial.inside, "outside": self.initial.outside}, dim)
        elif isinstance(self.initial, UniformInitial):
            self._check_states({"state": self.initial.state}, dim)
        if isinstance(self.initial, SnapshotInitial):
            source = Path(self.initial.run)
            if source.suffix == ".h5":
                source = source.parent
            if source.resolve() == Path(self.output_directory()).resolve():
                raise ValueError(f"initial.run = {self.initial.run!r} is this case's own output directory: a run "
                                 "there would delete the snapshot it starts from; set another output.directory")
        if isinstance(self.reference, ExactRiemannReference):
            if dim != 1 or not isinstance(self.initial, RiemannInitial):
                raise ValueError("reference.kind = 'exact_riemann' needs a 1D case with initial.kind = 'riemann'")
            if self.fluid.viscosity > 0.0:
                raise ValueError("reference.kind = 'exact_riemann' is for inviscid flow: fluid.viscosity must be 0")
        if isinstance(self.initial, TaylorGreenInitial):
            if dim != 2 or not isinstance(self.eos, TaitEOS):
                raise ValueError("initial.kind = 'taylor_green' needs a 2D case with eos.kind = 'tait'")
            self._check_taylor_green_pressure(self.initial.speed)
        if isinstance(self.reference, TaylorGreenReference):
            if not isinstance(self.initial, TaylorGreenInitial) or self.fluid.viscosity <= 0.0:
                raise ValueError("reference.kind = 'taylor_green' needs initial.kind = 'taylor_green' and "
                                 "fluid.viscosity > 0")
        if isinstance(self.reference, RadialFVReference):
            if dim != 2 or not isinstance(self.initial, BlastInitial):
                raise ValueError("reference.kind = 'radial_fv' needs a 2D case with initial.kind = 'blast'")
            if self.fluid.viscosity > 0.0:
                raise ValueError("reference.kind = 'radial_fv' is for inviscid flow: fluid.viscosity must be 0")
        return self

    def _check_taylor_green_pressure(self, speed: float) -> None:
        """The vortices' pressure falls to -rho0 U0^2 / 2 at their centres, and the Tait EOS has no density for a
        pressure at or under p0 - rho0 c0^2 / gamma (its value at rho = 0)."""
        eos = self.eos
        lowest = -0.5 * eos.rho0 * speed ** 2
        floor = eos.p0 - eos.rho0 * eos.c0 ** 2 / eos.gamma
        if not lowest > floor:
            needed = math.sqrt(eos.gamma * (0.5 * eos.rho0 * speed ** 2 + eos.p0) / eos.rho0)
            raise ValueError(
                f"initial.speed = {speed:g} is not allowed with eos.c0 = {eos.c0:g}: Taylor-Green's lowest pressure, "
                f"-rho0 U0^2 / 2 = {lowest:g} Pa, is at or below the Tait EOS's floor p0 - rho0 c0^2 / gamma = "
                f"{floor:g} Pa, which no density reaches; raise eos.c0 above {needed:.4g} m/s (the Mach number "
                f"U0 / c0 under {speed / needed:.3g}), raise eos.p0, or lower initial.speed")

    def _check_preconditioning(self) -> None:
        sound_speed = self.time.preconditioning.sound_speed
        if sound_speed is None:
            return
        name = f"time.preconditioning.sound_speed = {sound_speed:g}"
        if self.eos.kind != "tait":
            raise ValueError(f"{name} needs eos.kind = 'tait' (not {self.eos.kind!r}): the stiffened gas's energy "
                             "row is not preconditioned")
        if sound_speed >= self.eos.c0:
            raise ValueError(f"{name} must lie below eos.c0 = {self.eos.c0:g}: it is the sound speed of the "
                             "pseudo-time, which the preconditioning slows")
        if self.frame.kind != "eulerian":
            raise ValueError(f"{name} needs frame.kind = 'eulerian' (not {self.frame.kind!r}): the Lagrangian "
                             "frame moves the particles with the velocity, in physical time")

    def _check_boundaries(self, dim: int) -> None:
        b = self.boundaries
        for low, high in (("left", "right"), ("bottom", "top")):
            a, c = getattr(b, low).kind, getattr(b, high).kind
            if (a == "periodic") != (c == "periodic"):
                raise ValueError(f"boundaries.{low}.kind = {a!r} and boundaries.{high}.kind = {c!r}: "
                                 "a periodic side needs a periodic opposite side")
        if dim == 1 and (b.bottom.kind != "free" or b.top.kind != "free"):
            raise ValueError("boundaries.bottom and boundaries.top are for 2D cases only")
        if (any(b.periodic_axes()) or b.walls()) and not isinstance(self.particles, CartesianParticles):
            raise ValueError(f"periodic and wall boundaries need particles.layout = 'cartesian' (a box), "
                             f"not {self.particles.layout!r}")
        for name, wall in b.walls().items():
            if wall.velocity is not None and len(wall.velocity) != dim:
                raise ValueError(f"boundaries.{name}.velocity = {wall.velocity} must have {dim} components")

    def _check_states(self, states: dict, dim: int) -> None:
        for name, state in states.items():
            where = f"initial.{name}"
            if len(state.velocity) != dim:
                raise ValueError(f"{where}.velocity = {state.velocity} must have {dim} components")
            if isinstance(self.eos, TaitEOS) and state.pressure is not None:
                raise ValueError(f"{where}.pressure = {state.pressure} is not allowed for eos.kind = "
                                 "'tait': pressure follows from density; remove it")
            if isinstance(self.eos, TammannEOS):
                if state.pressure is None:
                    raise ValueError(f"{where}.pressure is required for eos.kind = 'tammann'")
                if not state.pressure + self.eos.pc > 0.0:
                    raise ValueError(f"{where}.pressure = {state.pressure} is not allowed: "
                                     f"p + pc must be > 0 (pc = {self.eos.pc})")

    def _check_riemann(self, init: RiemannInitial, dim: int) -> None:
        lo, hi = self.particles.bounding_box()[0]
        if not lo < init.interface < hi:
            raise ValueError(f"initial.interface = {init.interface} must lie inside the particles' x range {[lo, hi]}")
        self._check_states({"left": init.left, "right": init.right}, dim)

    # --- derived facts the rest of the code asks for -----------------------------------
    @property
    def solves_energy(self) -> bool:
        return isinstance(self.eos, TammannEOS)

    @property
    def is_viscous(self) -> bool:
        return self.fluid.viscosity > 0.0

    def output_directory(self) -> str:
        return self.output.directory or f"runs/{self.case.name}"
