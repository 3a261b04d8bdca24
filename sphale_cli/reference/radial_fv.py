"""Fine-mesh 1D finite-volume reference for radially symmetric compressible flow.

The 2D "blast" benchmark (water at rest, denser inside a disc) has no closed-form
solution, but it is exactly one-dimensional in r. This module solves

    d_t U + r^-alpha d_r (r^alpha F(U)) = S(U),   S = (0, alpha p / r[, 0]),

with alpha = 0 (planar, r is just x), 1 (cylindrical) or 2 (spherical), for

* the barotropic Tait EOS (mass and radial momentum only), and
* the stiffened gas (mass, momentum, total energy),

on a uniform mesh of annular cells fine enough (10^4 cells and more) to serve
as the reference that the particle solutions are compared against.

Discretisation, and why:

* Finite volumes on annular cells, face "areas" A = r^alpha and cell volumes
  V = int r^alpha dr (the 2 pi or 4 pi factors cancel). Mass and energy are then
  conserved to round-off, whatever the geometry.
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
  third-order SSP Runge-Kutta (Shu-Osher): second order in smooth regions and
  no new extrema at the shock.
* Ghost cells: mirror at r = 0 (u -> -u, the symmetry axis or a planar wall),
  zero gradient at r = r_max.

The cell loops and the time loop are compiled with numba, so 2 * 10^4 cells to
t = 1e-5 s take about a second.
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

#: Ghost cells on each side: MUSCL needs the slope in the first ghost cell.
_GHOSTS = 2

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
# Tait parameters: (1/rho0, B = rho0 c0^2/gamma, gamma, p0); stiffened gas: (gamma, pc).
# They are precomputed so that the per-face work has as few divisions as possible.

#: Integer exponents up to this are raised by repeated multiplication.
_MAX_INTEGER_EXPONENT = 16


def _tait_params(rho0: float, c0: float, gamma: float, p0: float) -> np.ndarray:
    return np.array([1.0 / rho0, rho0 * c0**2 / gamma, gamma, p0])


@nb.njit(cache=True)
def _power(base, exponent):
    """base^exponent, by multiplication when the exponent is a small integer.

    The Tait pressure is evaluated at every face of every stage; for water's
    gamma = 7 this avoids a log and an exp per evaluation, which would
    otherwise dominate the cost of the solver.
    """
    if exponent == math.floor(exponent) and 1.0 <= exponent <= _MAX_INTEGER_EXPONENT:
        remaining = int(exponent)
        result = 1.0
        square = base
        while remaining > 0:  # binary exponentiation: short dependency chain
            if remaining & 1:
                result *= square
            square *= square
            remaining >>= 1
        return result
    return math.exp(exponent * math.log(base))


@nb.njit(cache=True)
def _tait_shifted_pressure(rho, params):
    """p - p0 + B = B (rho/rho0)^gamma, the pressure measured from the vacuum state."""
    return params[1] * _power(rho * params[0], params[2])


@nb.njit(cache=True)
def _tait_pressure(rho, params):
    """p = B ((rho/rho0)^gamma - 1) + p0.

    Formed as a difference with B: an absolute error of ~1e-16 B, far below what
    the reference resolves. Faces and cells share this function, so a uniform
    state gives bit-identical pressures everywhere (well balancing).
    """
    return _tait_shifted_pressure(rho, params) - params[1] + params[3]


@nb.njit(cache=True)
def _tait_sound_speed(rho, params):
    """c = c0 (rho/rho0)^((gamma-1)/2), written as sqrt(gamma (p - p0 + B) / rho)."""
    return math.sqrt(params[2] * _tait_shifted_pressure(rho, params) / rho)


@nb.njit(cache=True)
def _stiffened_sound_speed(rho, p, params):
    gamma, pc = params[0], params[1]
    return math.sqrt(gamma * (p + pc) / rho)


@nb.njit(cache=True)
def _stiffened_total_energy(rho, u, p, params):
    """E = rho e + rho u^2 / 2 with rho e = (p + gamma pc) / (gamma - 1)."""
    gamma, pc = params[0], params[1]
    return (p + gamma * pc) / (gamma - 1.0) + 0.5 * rho * u * u


# ------------------------------------------------------------------ Riemann fluxes


@nb.njit(cache=True)
def _hll_tait(rho_l, u_l, c_l, rho_r, u_r, c_r, params):
    """HLL flux (mass, momentum, 0) with Davis wave-speed estimates.

    c_l and c_r are the sound speeds of the cells beside the face (see
    _face_flux). Written as the central flux minus the HLL dissipation, so that
    identical left and right states give exactly their physical flux (well
    balancing). The third component pads the tuple to the stiffened-gas length.
    """
    p_l, p_r = _tait_pressure(rho_l, params), _tait_pressure(rho_r, params)
    s_l = min(u_l - c_l, u_r - c_r)
    s_r = max(u_l + c_l, u_r + c_r)
    m_l, m_r = rho_l * u_l, rho_r * u_r
    f1_l, f1_r = m_l * u_l + p_l, m_r * u_r + p_r
    if s_l >= 0.0:
        return m_l, f1_l, 0.0
    if s_r <= 0.0:
        return m_r, f1_r, 0.0
    inverse_width = 1.0 / (s_r - s_l)
    upwind = 0.5 * (s_r + s_l) * inverse_width
    jump = s_l * s_r * inverse_width
    f0 = 0.5 * (m_l + m_r) - upwind * (m_r - m_l) + jump * (rho_r - rho_l)
    f1 = 0.5 * (f1_l + f1_r) - upwind * (f1_r - f1_l) + jump * (m_r - m_l)
    return f0, f1, 0.0


@nb.njit(cache=True)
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
    f0 = mom + s_k * (mass_star - rho)
    f1 = mom * u + p + s_k * (mom_star - mom)
    f2 = u * (energy + p) + s_k * (energy_star - energy)
    return f0, f1, f2


@nb.njit(cache=True)
def _hllc_stiffened(rho_l, u_l, p_l, c_l, rho_r, u_r, p_r, c_r, params):
    """HLLC flux (mass, momentum, energy) for the stiffened gas, Davis wave speeds.

    c_l and c_r are the sound speeds of the cells beside the face (see _face_flux).
    """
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


# ------------------------------------------------------------ spatial operator
# Primitive arrays carry _GHOSTS ghost cells on each side: cell i is column
# i + _GHOSTS, and face j (at r = j dr) lies between columns j + 1 and j + 2.


@nb.njit(cache=True)
def _padded_primitives(state, eos, params):
    """Rows rho, u, p, c (p for both EOS: the cells need it for the pressure source).

    Ghosts mirror the first cells at r = 0 (u odd: symmetry axis or planar
    wall) and copy the last cell at r_max (zero gradient).
    """
    n = state.shape[1]
    prim = np.empty((4, n + 2 * _GHOSTS))
    for i in range(n):
        rho = state[0, i]
        u = state[1, i] / rho
        if eos == _TAIT:
            shifted = _tait_shifted_pressure(rho, params)
            p = shifted - params[1] + params[3]  # as in _tait_pressure, bit for bit
            c = math.sqrt(params[2] * shifted / rho)
        else:
            gamma, pc = params[0], params[1]
            p = (gamma - 1.0) * (state[2, i] - 0.5 * rho * u * u) - gamma * pc
            c = _stiffened_sound_speed(rho, p, params)
        prim[0, i + _GHOSTS] = rho
        prim[1, i + _GHOSTS] = u
        prim[2, i + _GHOSTS] = p
        prim[3, i + _GHOSTS] = c
    for k in range(4):
        parity = -1.0 if k == 1 else 1.0
        for g in range(_GHOSTS):
            prim[k, _GHOSTS - 1 - g] = parity * prim[k, _GHOSTS + g]
            prim[k, n + _GHOSTS + g] = prim[k, n + _GHOSTS - 1]
    return prim


@nb.njit(cache=True)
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


@nb.njit(cache=True)
def _half_slopes(prim, n_reconstructed, limiter):
    """Half the limited slope of the first n_reconstructed rows, in every column but the outermost."""
    n_columns = prim.shape[1]
    half = np.zeros((n_reconstructed, n_columns))
    for k in range(n_reconstructed):
        for c in range(1, n_columns - 1):
            half[k, c] = 0.5 * _limited_slope(prim[k, c - 1], prim[k, c], prim[k, c + 1], limiter)
    return half


@nb.njit(cache=True)
def _face_flux(prim, half, j, eos, params):
    """Riemann flux at face j from the MUSCL states of the two cells beside it.

    The wave-speed estimates use the sound speeds of those two cells rather than
    of the reconstructed states: they differ by O(dr), any bound of the signal
    speeds keeps HLL stable, and it saves two square roots and divisions per
    face, which is a large share of the solver's cost.
    """
    lc = j + _GHOSTS - 1
    rc = lc + 1
    rho_l, rho_r = prim[0, lc] + half[0, lc], prim[0, rc] - half[0, rc]
    u_l, u_r = prim[1, lc] + half[1, lc], prim[1, rc] - half[1, rc]
    c_l, c_r = prim[3, lc], prim[3, rc]
    if eos == _TAIT:
        return _hll_tait(rho_l, u_l, c_l, rho_r, u_r, c_r, params)
    p_l, p_r = prim[2, lc] + half[2, lc], prim[2, rc] - half[2, rc]
    return _hllc_stiffened(rho_l, u_l, p_l, c_l, rho_r, u_r, p_r, c_r, params)


@nb.njit(cache=True)
def _residual(state, areas, inverse_volumes, eos, params, limiter):
    """d_t U: flux divergence on annular cells plus the well-balanced pressure source.

    Momentum: -[A_out (F_out - p_i) - A_in (F_in - p_i)] / V_i, the divergence of
    the momentum flux plus p_i (A_out - A_in) / V_i, in the form that vanishes
    exactly for a uniform state at rest.
    """
    n_vars, n = state.shape
    prim = _padded_primitives(state, eos, params)
    half = _half_slopes(prim, n_vars, limiter)
    rate = np.empty((n_vars, n))
    f_in = _face_flux(prim, half, 0, eos, params)
    for i in range(n):
        f_out = _face_flux(prim, half, i + 1, eos, params)
        a_in, a_out, w = areas[i], areas[i + 1], inverse_volumes[i]
        p = prim[2, i + _GHOSTS]
        rate[0, i] = -(a_out * f_out[0] - a_in * f_in[0]) * w
        rate[1, i] = -(a_out * (f_out[1] - p) - a_in * (f_in[1] - p)) * w
        if n_vars == 3:
            rate[2, i] = -(a_out * f_out[2] - a_in * f_in[2]) * w
        f_in = f_out
    return rate


@nb.njit(cache=True)
def _max_signal_speed(state, eos, params):
    """An upper bound of |u| + c over the cells, for the CFL condition.

    For Tait, c grows with rho, so max|u| + c(max rho) bounds it with a single
    sound-speed evaluation per step.
    """
    fastest_flow, densest, fastest = 0.0, 0.0, 0.0
    for i in range(state.shape[1]):
        rho = state[0, i]
        u = abs(state[1, i] / rho)
        if eos == _TAIT:
            fastest_flow = max(fastest_flow, u)
            densest = max(densest, rho)
        else:
            gamma, pc = params[0], params[1]
            p = (gamma - 1.0) * (state[2, i] - 0.5 * rho * u * u) - gamma * pc
            fastest = max(fastest, u + _stiffened_sound_speed(rho, p, params))
    if eos == _TAIT:
        return fastest_flow + _tait_sound_speed(densest, params)
    return fastest


# ------------------------------------------------------------------ time loop


@nb.njit(cache=True)
def _integrate(state, t_end, dr, areas, inverse_volumes, eos, params, cfl, limiter):
    """Shu-Osher SSP-RK3 from t = 0 to t_end; returns the final state and the step count.

    The step is set from the CFL condition at the start of each step and the
    last one is shortened to land on t_end exactly.
    """
    t = 0.0
    steps = 0
    u = state.copy()
    while t < t_end:
        speed = _max_signal_speed(u, eos, params)
        if not (speed > 0.0 and math.isfinite(speed)):
            raise ValueError("non-finite or zero signal speed: the solution broke down")
        dt = cfl * dr / speed
        last = t + dt >= t_end
        if last:
            dt = t_end - t
        u1 = u + dt * _residual(u, areas, inverse_volumes, eos, params, limiter)
        u2 = 0.75 * u + 0.25 * (u1 + dt * _residual(u1, areas, inverse_volumes, eos, params, limiter))
        u = (u + 2.0 * (u2 + dt * _residual(u2, areas, inverse_volumes, eos, params, limiter))) / 3.0
        steps += 1
        t = t_end if last else t + dt
    return u, steps


# ------------------------------------------------------------------ public API


def _check_common(r_max: float, n_cells: int, t_end: float, geometry: int, cfl: float) -> None:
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
        float(cfl), _limiter_code(limiter),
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

    rho_of_r and u_of_r give the initial density and radial velocity at the
    cell centres. geometry: 0 planar (reflective wall at 0), 1 cylindrical,
    2 spherical (symmetry at r = 0). Zero-gradient outer boundary.
    """
    _check_common(r_max, n_cells, t_end, geometry, cfl)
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
    geometry and boundaries as in solve_radial_tait.
    """
    _check_common(r_max, n_cells, t_end, geometry, cfl)
    r = _cell_centres(r_max, n_cells)
    rho = _sample_profile(rho_of_r, r, "density")
    u = _sample_profile(u_of_r, r, "velocity")
    p = _sample_profile(p_of_r, r, "pressure")
    if not np.all(rho > 0.0) or not np.all(p + pc > 0.0):
        raise ValueError("initial density and p + pc must be positive")
    energy = (p + gamma * pc) / (gamma - 1.0) + 0.5 * rho * u * u
    params = (gamma, pc)
    final = _run(np.stack([rho, rho * u, energy]), r_max, n_cells, t_end, geometry, _STIFFENED, params, cfl, limiter)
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

    The defaults are the paper's case; with 16000 cells the density differs
    from the 8000-cell solution by ~1e-5 of the density jump in L1.
    """
    def density(r: np.ndarray) -> np.ndarray:
        return np.where(r <= radius, density_inside, density_outside)

    return solve_radial_tait(
        r_max, n_cells, t_end, density, np.zeros_like, rho0, c0, gamma, p0, geometry=geometry, cfl=cfl
    )
