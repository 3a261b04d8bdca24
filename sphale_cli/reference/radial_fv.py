"""Fine-mesh 1D finite-volume reference for radially symmetric compressible flow.

The 2D "blast" benchmark (water at rest, denser inside a disc) has no closed-form
solution, but it is exactly one-dimensional in r. This module solves

    d_t U + r^-alpha d_r (r^alpha F(U)) = S(U),   S = (0, alpha p / r[, 0]),

with alpha = 0 (planar, r is just x), 1 (cylindrical) or 2 (spherical), for

* the barotropic Tait EOS (mass and radial momentum only), and
* the stiffened gas (mass, momentum, total energy),

on a uniform mesh fine enough (10^4 cells and more) to serve as the reference
that the particle solutions are compared against.

Discretisation, and why:

* Finite volumes on annular cells, face "areas" A = r^alpha and cell volumes
  V = int r^alpha dr (the 2 pi or 4 pi factors cancel). Mass and energy are then
  conserved to round-off, whatever the geometry, and A = 0 on the axis.
* The geometric pressure source is integrated as p_i (A_{i+1/2} - A_{i-1/2}),
  and the momentum update is written as
      V_i d_t (rho u)_i = -[A_{i+1/2} (F_{i+1/2} - p_i) - A_{i-1/2} (F_{i-1/2} - p_i)],
  which is the flux divergence plus that source, rearranged so that a uniform
  state at rest (face flux exactly p_i) stays *exactly* at rest: the scheme is
  well balanced, and no spurious flow starts from the r^-alpha factor near the
  axis.
* MUSCL reconstruction of the primitive variables (rho, u[, p]) with a TVD
  limiter (MC by default, minmod optional), HLL flux for Tait (no contact wave
  to resolve) and HLLC for the stiffened gas (keeps the contact sharp), and
  third-order SSP Runge-Kutta (Shu-Osher): second order in smooth regions, no
  new extrema at the shock.
* Ghost cells: mirror at r = 0 (u -> -u: the symmetry axis, or a wall in the
  planar case), zero gradient at r = r_max.

Cost. The cell loops and the time loop are compiled with numba, with one
kernel per equation of state (a generic kernel branching on the EOS inside
the face loop ran three times slower). Each step evaluates only the window
of cells that are not uniform and at rest, plus a margin (_active_window):
outside it the well-balanced residual is exactly zero, so this changes no bit
of the result, and in the blast the waves cover a fifth of the disc on average.
2 * 10^4 cells to t = 1e-5 s then take about two seconds.

MC overshoots a strong shock by a few per cent (R2: ~3 % in u, in the cells
just behind it, at every resolution); limiter="minmod" is monotone there at
about 1.7 times the L1 error. The blast's shock is weak (~0.4 % in u with MC).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np

PLANAR, CYLINDRICAL, SPHERICAL = 0, 1, 2

#: Equation-of-state codes passed to the compiled kernels.
_TAIT, _STIFFENED = 0, 1

#: Limiter codes passed to the compiled kernels.
_LIMITERS = {"minmod": 0, "mc": 1}
_MINMOD = 0

#: Compiled with numpy's error model: a division by zero gives inf/nan (caught
#: by the signal-speed check) instead of a per-division Python-exception test.
_JIT = {"cache": True, "error_model": "numpy"}

Profile = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RadialSolution:
    """Cell-centre values of the radial solution at one time."""

    r: np.ndarray
    density: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    internal_energy: np.ndarray | None
    time: float

    def interpolate(self, radius: np.ndarray) -> dict[str, np.ndarray]:
        """Linear interpolation in r (end values held beyond the first and last centres).

        Holding the first value below r[0] is the symmetric extension at the
        axis, where the exact profile has zero slope.
        """
        radius = np.asarray(radius, dtype=float)
        fields = {"density": self.density, "velocity": self.velocity, "pressure": self.pressure}
        if self.internal_energy is not None:
            fields["internal_energy"] = self.internal_energy
        return {name: np.interp(radius, self.r, values) for name, values in fields.items()}


# --------------------------------------------------------------------------- mesh


def radial_faces(r_max: float, n_cells: int) -> np.ndarray:
    """Face radii of the uniform mesh on [0, r_max]."""
    return np.linspace(0.0, r_max, n_cells + 1)


def radial_cell_volumes(r_max: float, n_cells: int, geometry: int) -> np.ndarray:
    """V_i = int r^alpha dr over each cell, without the 2 pi / 4 pi factor.

    Written as dr times a mean of the face radii rather than as a difference of
    powers, so that cells far from the axis keep full precision.
    """
    faces = radial_faces(r_max, n_cells)
    inner, outer = faces[:-1], faces[1:]
    dr = outer - inner
    if geometry == PLANAR:
        return dr
    if geometry == CYLINDRICAL:
        return dr * 0.5 * (inner + outer)
    return dr * (inner * inner + inner * outer + outer * outer) / 3.0


def _face_areas(r_max: float, n_cells: int, geometry: int) -> np.ndarray:
    """A = r^alpha at each face (1 everywhere for the planar case)."""
    return radial_faces(r_max, n_cells) ** geometry


def _cell_centres(r_max: float, n_cells: int) -> np.ndarray:
    faces = radial_faces(r_max, n_cells)
    return 0.5 * (faces[:-1] + faces[1:])


# ---------------------------------------------------------------- equations of state
# Parameters are packed once, with the inverses the kernels need, so that the
# per-face work has as few divisions as possible:
#   Tait: (1/rho0, B = rho0 c0^2/gamma, gamma, p0); stiffened gas: (gamma, pc, 1/(gamma-1)).

#: Integer exponents up to this are raised by repeated multiplication.
_MAX_INTEGER_EXPONENT = 16


def _tait_params(rho0: float, c0: float, gamma: float, p0: float) -> np.ndarray:
    return np.array([1.0 / rho0, rho0 * c0**2 / gamma, gamma, p0])


def _stiffened_params(gamma: float, pc: float) -> np.ndarray:
    return np.array([gamma, pc, 1.0 / (gamma - 1.0)])


@nb.njit(**_JIT)
def _power(base, exponent):
    """base^exponent, by binary exponentiation when the exponent is a small integer.

    The Tait pressure is evaluated at every face of every stage; for water's
    gamma = 7 this avoids a log and an exp per evaluation, which would
    otherwise dominate the cost of the solver.
    """
    if exponent == math.floor(exponent) and 1.0 <= exponent <= _MAX_INTEGER_EXPONENT:
        remaining = int(exponent)
        result = 1.0
        square = base
        while remaining > 0:
            if remaining & 1:
                result *= square
            square *= square
            remaining >>= 1
        return result
    return math.exp(exponent * math.log(base))


@nb.njit(**_JIT)
def _tait_shifted_pressure(rho, params):
    """p - p0 + B = B (rho/rho0)^gamma, the pressure measured from the vacuum state."""
    return params[1] * _power(rho * params[0], params[2])


@nb.njit(**_JIT)
def _tait_pressure_from_shifted(shifted, params):
    """p = (p - p0 + B) - B + p0: one formula for cells and faces, so that a uniform
    state gives bit-identical pressures everywhere (well balancing).

    Forming p as a difference with B costs an absolute error of ~1e-16 B, far
    below what the reference resolves.
    """
    return shifted - params[1] + params[3]


@nb.njit(**_JIT)
def _tait_pressure(rho, params):
    """p = B ((rho/rho0)^gamma - 1) + p0."""
    return _tait_pressure_from_shifted(_tait_shifted_pressure(rho, params), params)


@nb.njit(**_JIT)
def _tait_sound_speed(rho, params):
    """c = c0 (rho/rho0)^((gamma-1)/2), written as sqrt(gamma (p - p0 + B) / rho)."""
    return math.sqrt(params[2] * _tait_shifted_pressure(rho, params) / rho)


@nb.njit(**_JIT)
def _stiffened_pressure(rho, momentum, energy, params):
    """p = (gamma - 1) (E - (rho u)^2 / (2 rho)) - gamma pc."""
    gamma, pc = params[0], params[1]
    return (gamma - 1.0) * (energy - 0.5 * momentum * momentum / rho) - gamma * pc


@nb.njit(**_JIT)
def _stiffened_sound_speed(rho, p, params):
    return math.sqrt(params[0] * (p + params[1]) / rho)


@nb.njit(**_JIT)
def _stiffened_total_energy(rho, u, p, params):
    """E = rho e + rho u^2 / 2 with rho e = (p + gamma pc) / (gamma - 1)."""
    return (p + params[0] * params[1]) * params[2] + 0.5 * rho * u * u


# ------------------------------------------------------------------ Riemann fluxes


@nb.njit(**_JIT)
def _hll_tait(rho_l, u_l, c_l, rho_r, u_r, c_r, params):
    """HLL flux (mass, momentum) with Davis wave-speed estimates.

    Written as the central flux minus the HLL dissipation, so that identical
    left and right states give exactly their physical flux (well balancing).
    """
    p_l, p_r = _tait_pressure(rho_l, params), _tait_pressure(rho_r, params)
    s_l = min(u_l - c_l, u_r - c_r)
    s_r = max(u_l + c_l, u_r + c_r)
    m_l, m_r = rho_l * u_l, rho_r * u_r
    g_l, g_r = m_l * u_l + p_l, m_r * u_r + p_r
    if s_l >= 0.0:
        return m_l, g_l
    if s_r <= 0.0:
        return m_r, g_r
    inverse_width = 1.0 / (s_r - s_l)
    upwind = 0.5 * (s_r + s_l) * inverse_width
    jump = s_l * s_r * inverse_width
    mass = 0.5 * (m_l + m_r) - upwind * (m_r - m_l) + jump * (rho_r - rho_l)
    momentum = 0.5 * (g_l + g_r) - upwind * (g_r - g_l) + jump * (m_r - m_l)
    return mass, momentum


@nb.njit(**_JIT)
def _hllc_star_flux(rho, u, p, energy, s_k, s_star):
    """Toro's HLLC flux F*_K = F_K + S_K (U*_K - U_K) on one side of the contact.

    The star state is written as factor * (...) with factor = (S_K - u)/(S_K - S*),
    which is exactly 1 for a state at rest, so the rest state keeps its flux exactly.
    """
    factor = (s_k - u) / (s_k - s_star)
    mass_star = rho * factor
    mom_star = mass_star * s_star
    energy_star = factor * (energy + rho * (s_star - u) * (s_star + p / (rho * (s_k - u))))
    mom = rho * u
    mass = mom + s_k * (mass_star - rho)
    momentum = mom * u + p + s_k * (mom_star - mom)
    energy_flux = u * (energy + p) + s_k * (energy_star - energy)
    return mass, momentum, energy_flux


@nb.njit(**_JIT)
def _hllc_stiffened(rho_l, u_l, p_l, c_l, rho_r, u_r, p_r, c_r, params):
    """HLLC flux (mass, momentum, energy) for the stiffened gas, Davis wave speeds."""
    s_l = min(u_l - c_l, u_r - c_r)
    s_r = max(u_l + c_l, u_r + c_r)
    e_l = _stiffened_total_energy(rho_l, u_l, p_l, params)
    e_r = _stiffened_total_energy(rho_r, u_r, p_r, params)
    if s_l >= 0.0:
        return rho_l * u_l, rho_l * u_l * u_l + p_l, u_l * (e_l + p_l)
    if s_r <= 0.0:
        return rho_r * u_r, rho_r * u_r * u_r + p_r, u_r * (e_r + p_r)
    mass_flow_l = rho_l * (s_l - u_l)
    mass_flow_r = rho_r * (s_r - u_r)
    s_star = (p_r - p_l + mass_flow_l * u_l - mass_flow_r * u_r) / (mass_flow_l - mass_flow_r)
    if s_star >= 0.0:
        return _hllc_star_flux(rho_l, u_l, p_l, e_l, s_l, s_star)
    return _hllc_star_flux(rho_r, u_r, p_r, e_r, s_r, s_star)


# ------------------------------------------------------------ reconstruction


@nb.njit(**_JIT)
def _limited_slope(minus, centre, plus, limiter):
    """TVD-limited undivided slope: zero at extrema, minmod or monotonised central."""
    back = centre - minus
    forward = plus - centre
    if back * forward <= 0.0:
        return 0.0
    sign = 1.0 if back > 0.0 else -1.0
    a, b = abs(back), abs(forward)
    if limiter == _MINMOD:
        return sign * min(a, b)
    return sign * min(2.0 * a, 2.0 * b, 0.5 * (a + b))


@nb.njit(**_JIT)
def _half_slopes(values, limiter):
    """Half the limited slope of every entry but the two ends (left unset: never read).

    A face state is the cell value plus (right of the cell) or minus (left) this.
    """
    half = np.empty(values.size)
    for c in range(1, values.size - 1):
        half[c] = 0.5 * _limited_slope(values[c - 1], values[c], values[c + 1], limiter)
    return half


# ------------------------------------------------------------ spatial operators
# A residual evaluates the cells [lo, hi) only (see _active_window). Their
# fluxes sit at faces [lo, hi], which read cells [lo - 2, hi + 1]: each face
# state uses a slope, and a slope reaches one cell further. The work arrays
# therefore cover cells [lo - _GHOSTS, hi + _GHOSTS): entry e is cell
# lo - _GHOSTS + e, and face lo + f lies between entries f + 1 and f + 2.
# _GHOSTS is also how far a disturbance spreads in one stage.

_GHOSTS = 2


@nb.njit(**_JIT)
def _source_cell(cell, n):
    """The mesh cell that supplies a (possibly ghost) cell, and the velocity's parity.

    Mirror at r = 0 (the symmetry axis, or a wall in the planar case: u is odd),
    zero gradient at r_max.
    """
    if cell < 0:
        return -cell - 1, -1.0
    if cell >= n:
        return n - 1, 1.0
    return cell, 1.0


@nb.njit(**_JIT)
def _conservative_divergence(flux, areas, inverse_volumes, lo, hi, out):
    """out_i = -(A_out F_out - A_in F_in) / V_i for cells [lo, hi)."""
    for i in range(lo, hi):
        f = i - lo
        out[i] = -(areas[i + 1] * flux[f + 1] - areas[i] * flux[f]) * inverse_volumes[i]


@nb.njit(**_JIT)
def _momentum_divergence(flux, pressure, areas, inverse_volumes, lo, hi, out):
    """Momentum flux divergence plus the geometric source p_i (A_out - A_in) / V_i.

    Rearranged as -(A_out (F_out - p_i) - A_in (F_in - p_i)) / V_i so that it
    is exactly zero when both face fluxes equal the cell pressure (rest state).
    """
    for i in range(lo, hi):
        f = i - lo
        p = pressure[f + _GHOSTS]
        out[i] = -(areas[i + 1] * (flux[f + 1] - p) - areas[i] * (flux[f] - p)) * inverse_volumes[i]


@nb.njit(**_JIT)
def _tait_cells(state, params, lo, hi):
    """Density, velocity, pressure and sound speed of cells [lo - 2, hi + 2), ghosts included."""
    n = state.shape[1]
    size = hi - lo + 2 * _GHOSTS
    rho, u, p, c = np.empty(size), np.empty(size), np.empty(size), np.empty(size)
    for e in range(size):
        source, parity = _source_cell(lo - _GHOSTS + e, n)
        density = state[0, source]
        inverse_density = 1.0 / density
        shifted = _tait_shifted_pressure(density, params)  # one power for p and c
        rho[e] = density
        u[e] = parity * state[1, source] * inverse_density
        p[e] = _tait_pressure_from_shifted(shifted, params)
        c[e] = math.sqrt(params[2] * shifted * inverse_density)
    return rho, u, p, c


@nb.njit(**_JIT)
def _tait_residual(state, areas, inverse_volumes, params, limiter, lo, hi, rate):
    """d_t (rho, rho u) of cells [lo, hi) for the Tait EOS, written into rate.

    The HLL wave speeds use the sound speeds of the two cells beside a face, not
    of the reconstructed states: they differ by O(dr), any bound of the signal
    speeds keeps HLL stable, and it saves a square root and two divisions per face.
    """
    rho, u, p, c = _tait_cells(state, params, lo, hi)
    half_rho, half_u = _half_slopes(rho, limiter), _half_slopes(u, limiter)
    n_faces = hi - lo + 1
    mass, momentum = np.empty(n_faces), np.empty(n_faces)
    for f in range(n_faces):
        lc, rc = f + 1, f + 2
        mass[f], momentum[f] = _hll_tait(
            rho[lc] + half_rho[lc], u[lc] + half_u[lc], c[lc],
            rho[rc] - half_rho[rc], u[rc] - half_u[rc], c[rc], params,
        )
    _conservative_divergence(mass, areas, inverse_volumes, lo, hi, rate[0])
    _momentum_divergence(momentum, p, areas, inverse_volumes, lo, hi, rate[1])


@nb.njit(**_JIT)
def _stiffened_cells(state, params, lo, hi):
    """Density, velocity, pressure and sound speed of cells [lo - 2, hi + 2), ghosts included."""
    n = state.shape[1]
    size = hi - lo + 2 * _GHOSTS
    rho, u, p, c = np.empty(size), np.empty(size), np.empty(size), np.empty(size)
    for e in range(size):
        source, parity = _source_cell(lo - _GHOSTS + e, n)
        density = state[0, source]
        pressure = _stiffened_pressure(density, state[1, source], state[2, source], params)
        rho[e] = density
        u[e] = parity * state[1, source] / density
        p[e] = pressure
        c[e] = _stiffened_sound_speed(density, pressure, params)
    return rho, u, p, c


@nb.njit(**_JIT)
def _stiffened_residual(state, areas, inverse_volumes, params, limiter, lo, hi, rate):
    """d_t (rho, rho u, E) of cells [lo, hi) for the stiffened gas (wave speeds as for Tait)."""
    rho, u, p, c = _stiffened_cells(state, params, lo, hi)
    half_rho, half_u, half_p = _half_slopes(rho, limiter), _half_slopes(u, limiter), _half_slopes(p, limiter)
    n_faces = hi - lo + 1
    mass, momentum, energy = np.empty(n_faces), np.empty(n_faces), np.empty(n_faces)
    for f in range(n_faces):
        lc, rc = f + 1, f + 2
        mass[f], momentum[f], energy[f] = _hllc_stiffened(
            rho[lc] + half_rho[lc], u[lc] + half_u[lc], p[lc] + half_p[lc], c[lc],
            rho[rc] - half_rho[rc], u[rc] - half_u[rc], p[rc] - half_p[rc], c[rc], params,
        )
    _conservative_divergence(mass, areas, inverse_volumes, lo, hi, rate[0])
    _momentum_divergence(momentum, p, areas, inverse_volumes, lo, hi, rate[1])
    _conservative_divergence(energy, areas, inverse_volumes, lo, hi, rate[2])


@nb.njit(**_JIT)
def _residual(state, areas, inverse_volumes, eos, params, limiter, lo, hi, rate):
    """d_t U of cells [lo, hi) into rate[:, lo:hi]; the EOS branch sits outside the cell loops."""
    if eos == _TAIT:
        _tait_residual(state, areas, inverse_volumes, params, limiter, lo, hi, rate)
    else:
        _stiffened_residual(state, areas, inverse_volumes, params, limiter, lo, hi, rate)


@nb.njit(**_JIT)
def _max_signal_speed(state, eos, params, lo, hi):
    """An upper bound of |u| + c over cells [lo, hi), for the CFL condition.

    The active window holds every distinct state (see _active_window), so its
    maximum is the global one. For Tait, c grows with rho, so max|u| + c(max rho)
    bounds it with one sound-speed evaluation.
    """
    fastest_flow, densest, fastest = 0.0, 0.0, 0.0
    for i in range(lo, hi):
        rho = state[0, i]
        speed = abs(state[1, i] / rho)
        if eos == _TAIT:
            fastest_flow = max(fastest_flow, speed)
            densest = max(densest, rho)
        else:
            p = _stiffened_pressure(rho, state[1, i], state[2, i], params)
            fastest = max(fastest, speed + _stiffened_sound_speed(rho, p, params))
    if eos == _TAIT:
        return fastest_flow + _tait_sound_speed(densest, params)
    return fastest


# ------------------------------------------------------------------ time loop

#: Residual evaluations per time step (SSP-RK3).
_STAGES = 3


@nb.njit(**_JIT)
def _is_quiet_pair(state, i):
    """Cells i and i + 1 hold the same state, at rest."""
    if state[1, i] != 0.0 or state[1, i + 1] != 0.0:
        return False
    for k in range(state.shape[0]):
        if state[k, i] != state[k, i + 1]:
            return False
    return True


@nb.njit(**_JIT)
def _active_window(state, previous_lo, previous_hi):
    """Cells [lo, hi) outside which the residual stays exactly zero for the next step.

    Beyond the outermost cells that differ from a neighbour or move, the state
    is uniform and at rest; there the well-balanced residual is exactly zero
    until a disturbance arrives, and that spreads by at most _GHOSTS cells per
    stage, hence the margin. Skipping those cells gives bit-identical results
    and saves most of the work in the blast, whose waves cover a small part of
    the disc for most of the run.

    Cells outside the previous window were not touched, so only the pairs from
    previous_lo - 1 to previous_hi can have changed; pass (0, n) the first time.
    Returns (0, 0) when the whole state is uniform and at rest.
    """
    n = state.shape[1]
    first_pair, stop_pair = max(previous_lo - 1, 0), min(previous_hi, n - 1)
    lo = first_pair
    while lo < stop_pair and _is_quiet_pair(state, lo):
        lo += 1
    if lo == stop_pair:
        return 0, 0
    hi = stop_pair - 1
    while _is_quiet_pair(state, hi):
        hi -= 1
    margin = _STAGES * _GHOSTS
    return max(lo - margin, 0), min(hi + 2 + margin, n)


@nb.njit(**_JIT)
def _rk_stage(base, previous, rate, dt, weight, lo, hi, out):
    """out = base + weight ((previous - base) + dt rate) on cells [lo, hi).

    Shu-Osher's stages (u1 = u + dt L(u), u2 = 3/4 u + 1/4 (u1 + dt L(u1)),
    u3 = 1/3 u + 2/3 (u2 + dt L(u2))) written as increments of u, so that a
    zero residual leaves a cell bit-for-bit unchanged: 3/4 u + 1/4 u is not
    always u in floating point.
    """
    for k in range(base.shape[0]):
        for i in range(lo, hi):
            out[k, i] = base[k, i] + weight * ((previous[k, i] - base[k, i]) + dt * rate[k, i])


@nb.njit(**_JIT)
def _integrate(state, t_end, dr, areas, inverse_volumes, eos, params, cfl, limiter, skip_quiet):
    """SSP-RK3 (Shu-Osher) from t = 0 to t_end; returns the final state and the step count.

    The step is set from the CFL condition at the start of each step and the
    last one is shortened to land on t_end exactly. With skip_quiet, only the
    active window is evaluated (same result, see _active_window).
    """
    n = state.shape[1]
    current = state.copy()
    stage1 = state.copy()  # the stage arrays equal current outside the window at every step start
    stage2 = state.copy()
    rate = np.zeros_like(state)
    lo, hi = 0, n
    t = 0.0
    steps = 0
    while t < t_end:
        if skip_quiet:
            lo, hi = _active_window(current, lo, hi)
            if lo == hi:
                break  # uniform and at rest: nothing will ever change
        speed = _max_signal_speed(current, eos, params, lo, hi)
        if not (speed > 0.0 and math.isfinite(speed)):
            raise ValueError("non-finite or zero signal speed: the solution broke down")
        dt = cfl * dr / speed
        last = t + dt >= t_end
        if last:
            dt = t_end - t
        _residual(current, areas, inverse_volumes, eos, params, limiter, lo, hi, rate)
        _rk_stage(current, current, rate, dt, 1.0, lo, hi, stage1)
        _residual(stage1, areas, inverse_volumes, eos, params, limiter, lo, hi, rate)
        _rk_stage(current, stage1, rate, dt, 0.25, lo, hi, stage2)
        _residual(stage2, areas, inverse_volumes, eos, params, limiter, lo, hi, rate)
        _rk_stage(current, stage2, rate, dt, 2.0 / 3.0, lo, hi, current)
        stage1[:, lo:hi] = current[:, lo:hi]
        stage2[:, lo:hi] = current[:, lo:hi]
        steps += 1
        t = t_end if last else t + dt
    return current, steps


# ------------------------------------------------------------------ public API


def _check_common(r_max: float, n_cells: int, t_end: float, geometry: int, cfl: float, gamma: float) -> None:
    if not gamma > 1.0:
        raise ValueError(f"gamma must exceed 1, got {gamma}")
    if not r_max > 0.0:
        raise ValueError(f"r_max must be positive, got {r_max}")
    if int(n_cells) != n_cells or n_cells < 2:
        raise ValueError(f"n_cells must be an integer >= 2, got {n_cells}")
    if not t_end >= 0.0:
        raise ValueError(f"t_end must be non-negative, got {t_end}")
    if geometry not in (PLANAR, CYLINDRICAL, SPHERICAL):
        raise ValueError(f"geometry must be 0 (planar), 1 (cylindrical) or 2 (spherical), got {geometry}")
    if not 0.0 < cfl <= 1.0:
        raise ValueError(f"cfl must lie in (0, 1], got {cfl}")


def _sample_profile(profile: Profile, r: np.ndarray, name: str) -> np.ndarray:
    """Evaluate an initial profile at the cell centres as a float array of the mesh's shape."""
    values = np.broadcast_to(np.asarray(profile(r), dtype=float), r.shape).copy()
    if not np.all(np.isfinite(values)):
        raise ValueError(f"initial {name} is not finite")
    return values


def _limiter_code(limiter: str) -> int:
    try:
        return _LIMITERS[limiter]
    except KeyError:
        raise ValueError(f"limiter must be one of {sorted(_LIMITERS)}, got {limiter!r}") from None


def _run(state, r_max, n_cells, t_end, geometry, eos, params, cfl, limiter) -> np.ndarray:
    areas = _face_areas(r_max, n_cells, geometry)
    inverse_volumes = 1.0 / radial_cell_volumes(r_max, n_cells, geometry)
    final, _ = _integrate(
        state, float(t_end), r_max / n_cells, areas, inverse_volumes, eos, np.asarray(params, dtype=float),
        float(cfl), _limiter_code(limiter), True,
    )
    if not np.all(np.isfinite(final)) or not np.all(final[0] > 0.0):
        raise ValueError("the radial solution became non-finite or lost positivity")
    return final


def solve_radial_tait(
    r_max: float,
    n_cells: int,
    t_end: float,
    rho_of_r: Profile,
    u_of_r: Profile,
    rho0: float,
    c0: float,
    gamma: float,
    p0: float = 0.0,
    geometry: int = CYLINDRICAL,
    cfl: float = 0.5,
    limiter: str = "mc",
) -> RadialSolution:
    """Barotropic Tait flow p = rho0 c0^2/gamma ((rho/rho0)^gamma - 1) + p0 on [0, r_max].

    rho_of_r and u_of_r give the initial density and radial velocity; they are
    sampled at the cell centres, which gives exact cell averages for piecewise
    constant data whose jumps sit on faces (r = k r_max / n_cells).
    geometry: 0 planar (reflective wall at 0), 1 cylindrical, 2 spherical
    (symmetry at r = 0). Zero-gradient outer boundary. limiter: "mc" or "minmod".
    """
    _check_common(r_max, n_cells, t_end, geometry, cfl, gamma)
    if not (rho0 > 0.0 and c0 > 0.0):
        raise ValueError(f"rho0 and c0 must be positive, got {rho0}, {c0}")
    r = _cell_centres(r_max, n_cells)
    rho = _sample_profile(rho_of_r, r, "density")
    if not np.all(rho > 0.0):
        raise ValueError("initial density must be positive")
    u = _sample_profile(u_of_r, r, "velocity")
    params = _tait_params(rho0, c0, gamma, p0)
    final = _run(np.stack([rho, rho * u]), r_max, n_cells, t_end, geometry, _TAIT, params, cfl, limiter)
    density, velocity = final[0], final[1] / final[0]
    stiffness = rho0 * c0**2 / gamma
    pressure = p0 + stiffness * np.expm1(gamma * np.log(density / rho0))
    return RadialSolution(r, density, velocity, pressure, None, float(t_end))


def solve_radial_stiffened(
    r_max: float,
    n_cells: int,
    t_end: float,
    rho_of_r: Profile,
    u_of_r: Profile,
    p_of_r: Profile,
    gamma: float,
    pc: float = 0.0,
    geometry: int = CYLINDRICAL,
    cfl: float = 0.5,
    limiter: str = "mc",
) -> RadialSolution:
    """Stiffened-gas flow p = (gamma - 1) rho e - gamma pc on [0, r_max] (mass, momentum, energy).

    Initial density, radial velocity and pressure are given as functions of r;
    sampling, geometry, boundaries and limiter as in solve_radial_tait. For
    strong shocks prefer limiter="minmod" where monotone profiles matter more
    than sharpness (see the module docstring).
    """
    _check_common(r_max, n_cells, t_end, geometry, cfl, gamma)
    r = _cell_centres(r_max, n_cells)
    rho = _sample_profile(rho_of_r, r, "density")
    u = _sample_profile(u_of_r, r, "velocity")
    p = _sample_profile(p_of_r, r, "pressure")
    if not np.all(rho > 0.0) or not np.all(p + pc > 0.0):
        raise ValueError("initial density and p + pc must be positive")
    energy = (p + gamma * pc) / (gamma - 1.0) + 0.5 * rho * u * u
    params = _stiffened_params(gamma, pc)
    state = np.stack([rho, rho * u, energy])
    final = _run(state, r_max, n_cells, t_end, geometry, _STIFFENED, params, cfl, limiter)
    density, velocity = final[0], final[1] / final[0]
    rho_e = final[2] - 0.5 * density * velocity**2
    pressure = (gamma - 1.0) * rho_e - gamma * pc
    return RadialSolution(r, density, velocity, pressure, rho_e / density, float(t_end))


def blast_reference(
    n_cells: int = 16000,
    t_end: float = 1e-5,
    r_max: float = 0.1,
    radius: float = 0.05,
    density_inside: float = 1100.0,
    density_outside: float = 1000.0,
    rho0: float = 1000.0,
    c0: float = 1466.0,
    gamma: float = 7.0,
    p0: float = 0.0,
    geometry: int = CYLINDRICAL,
    cfl: float = 0.5,
) -> RadialSolution:
    """The benchmark blast: Tait water at rest, density_inside for r <= radius.

    The defaults are the paper's case. With 16000 cells the density differs
    from the 8000-cell solution by 6e-5 of the density jump in L1 over the disc
    (the differences converge at first order, set by the shock), and the run
    takes about a second. Use an even n_cells so that r = radius is a face.
    """
    def density(r: np.ndarray) -> np.ndarray:
        return np.where(r <= radius, density_inside, density_outside)

    return solve_radial_tait(
        r_max, n_cells, t_end, density, np.zeros_like, rho0, c0, gamma, p0, geometry=geometry, cfl=cfl
    )
