"""Lid-driven cavity: centreline velocities against Ghia, Ghia & Shin (1982) (paper Figs. 22-23).

The cavity is the particle box [x0, x1] x [y0, y1] (the unit square in the paper), lid
y = y1 moving at U = boundaries.top.velocity[0]; Re = U (y1 - y0)/nu, nu = mu/rho0.
Ghia's points (in units of the side) are mapped into the box; the particle velocity is
interpolated there by moving least squares: a quadratic in (r - r_p)/h fitted with
cubic-spline weights of support 2h = 2.6 dy (dy = sqrt(mean particle volume)), scipy
cKDTree neighbours, the support widened by 1.5x (up to 4 times) where fewer than 6
particles, or a rank-deficient set, fall in it. The fit reproduces quadratic fields
exactly, also one-sided next to a wall. Points on a wall (Ghia's first and last point of
each line) take the wall value: u = U on the lid, 0 on the other walls, v = 0.

Errors are in units of U, over all 17 points of each line (the two wall points contribute
zero error): rms = sqrt(mean((phi/U - phi_Ghia)^2)), max = max |phi/U - phi_Ghia|.

The same norms are also taken, at the same points, against two references independent of
Ghia's table, and the report states how far Ghia's table itself is from each:

* at Re = 1000, the spectral solution of Botella & Peyret (1998) (errors "u_centreline_spectral",
  "v_centreline_spectral"; "spectral_reference"): Ghia is 0.0094 RMS off it on v, so errors
  against Ghia below about 0.01 no longer rank solutions;
* at Re = 100, 400 and 1000, the fine-grid finite differences of reference/fd_cavity.py,
  extrapolated from 256 x 256 and 512 x 512 intervals ("*_fine_grid"; "fine_grid_reference",
  with the table's largest error estimate, "table_error"): within 5.4e-5 of Botella & Peyret
  at Re = 1000. Ghia is off it by RMS 2.4e-3 (u) and 4.8e-3 (v) at Re = 100, and at Re = 400
  by 0.151 on v at x = 0.9063 (Ghia's -0.23827 against -0.38968), where the 15 other interior
  points of the line are within 6.3e-3.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..agg import agg_pyplot
from ..mls_sampling import mls_interpolate
from ..reference.fd_cavity import fine_grid_centrelines, fine_grid_reynolds
from ..reference.ghia import available_reynolds, ghia_centrelines
from ..reference.spectral_cavity import spectral_centrelines, spectral_reynolds
from .errors import CompareError

SUPPORT = 2.6     # MLS support radius 2h in particle spacings
DENSE_POINTS = 101  # points per centreline in "centrelines_dense" (for the plot)
_WALL_TOL = 1e-9  # a point this close to a wall (relative to the side) is on it
SPECTRAL_SOURCE = "Botella & Peyret (1998), Chebyshev N = 160"
FINE_GRID_SOURCE = ("stream-function/vorticity finite differences, Richardson-extrapolated from 256 x 256 and "
                    "512 x 512 intervals (reference/fd_cavity.py)")
# the references beside Ghia's: (name in the report's keys, source, Reynolds numbers it has, its table, its
# marker and label in the plot)
INDEPENDENT_REFERENCES = (
    ("spectral", SPECTRAL_SOURCE, spectral_reynolds, spectral_centrelines, "r+", "Botella & Peyret (1998)"),
    ("fine_grid", FINE_GRID_SOURCE, fine_grid_reynolds, fine_grid_centrelines, "gx", "fine-grid finite differences"),
)
# their names: each report has "<name>_reference" (None where that reference has no table)
INDEPENDENT_NAMES = tuple(reference[0] for reference in INDEPENDENT_REFERENCES)


def _lid_speed(case) -> float:
    try:
        return float(case.boundaries.top.velocity[0])
    except (AttributeError, TypeError, IndexError):
        raise CompareError("cavity: the case has no boundaries.top.velocity (the lid)") from None


def cavity_reynolds(case) -> float:
    """U L / nu from the case (L = the box height, nu = viscosity/rho0)."""
    (_, _), (y0, y1) = case.particles.bounds
    mu, rho0 = float(case.fluid.viscosity), float(case.eos.rho0)
    if not mu > 0.0:
        raise CompareError("cavity: fluid.viscosity must be positive to define Re")
    return abs(_lid_speed(case)) * (float(y1) - float(y0)) * rho0 / mu


def _table_reynolds(re: float) -> int:
    for candidate in available_reynolds():
        if abs(re - candidate) <= 0.01 * candidate:
            return candidate
    raise CompareError(f"cavity: Re = {re:.6g} has no Ghia et al. (1982) table; available: "
                       f"{', '.join(str(r) for r in available_reynolds())}")


def _case_reynolds_or_none(case) -> float | None:
    try:
        return float(cavity_reynolds(case))
    except (ValueError, AttributeError, TypeError):
        return None


def _line_errors(numeric: np.ndarray, reference: np.ndarray) -> dict:
    err = numeric - reference
    return {"rms": float(np.sqrt(np.mean(err * err))), "max": float(np.max(np.abs(err)))}


def reference_gap(ghia: dict, other: dict) -> dict:
    """Ghia's table against another at the same points: {"u": {rms, max}, "v": {rms, max}}."""
    return {"u": _line_errors(ghia["u"], other["u"]), "v": _line_errors(ghia["v"], other["v"])}


def compare_cavity(run, reynolds: int | None = None, *, reference: dict | None = None) -> dict:
    """Centreline report of a cavity run (see the module docstring); JSON-serialisable.

    reynolds: which Ghia table (100, 400, 1000); default from the case. reference: a dict shaped like
    ghia_centrelines() (y, u, x, v in units of the side and of U) to compare against instead.
    """
    case = run.case
    (x0, x1), (y0, y1) = [[float(a), float(b)] for a, b in case.particles.bounds]
    lid = _lid_speed(case)
    if lid == 0.0:
        raise CompareError("cavity: the lid speed is zero, nothing to normalise by")
    if reynolds is None:
        reynolds = _table_reynolds(cavity_reynolds(case))
    ref = ghia_centrelines(int(reynolds)) if reference is None else \
        {k: np.asarray(reference[k], float) for k in ("y", "u", "x", "v")}
    f = run.fields
    positions, velocity = f["position"], f["velocity"]
    dy = float(np.sqrt(np.mean(f["volume"]))) if "volume" in f else \
        float(np.sqrt((x1 - x0) * (y1 - y0) / positions.shape[0]))
    h = 0.5 * SUPPORT * dy
    tree = cKDTree(positions)
    x_mid, y_mid = 0.5 * (x0 + x1), 0.5 * (y0 + y1)

    def lines(table: dict) -> tuple[np.ndarray, np.ndarray]:
        """u on x = mid at the table's y, v on y = mid at its x, over the lid speed (wall points: wall values)."""
        y_pts = y0 + table["y"] * (y1 - y0)
        x_pts = x0 + table["x"] * (x1 - x0)
        u_line = mls_interpolate(np.column_stack([np.full_like(y_pts, x_mid), y_pts]), positions, velocity[:, 0],
                                 h, tree) / lid
        v_line = mls_interpolate(np.column_stack([x_pts, np.full_like(x_pts, y_mid)]), positions, velocity[:, 1],
                                 h, tree) / lid
        tol_y, tol_x = _WALL_TOL * (y1 - y0), _WALL_TOL * (x1 - x0)
        u_line = np.where(np.abs(y_pts - y1) <= tol_y, 1.0, np.where(np.abs(y_pts - y0) <= tol_y, 0.0, u_line))
        v_line = np.where((np.abs(x_pts - x0) <= tol_x) | (np.abs(x_pts - x1) <= tol_x), 0.0, v_line)
        if np.any(np.isnan(u_line)) or np.any(np.isnan(v_line)):
            raise CompareError("cavity: the MLS fit failed at some centreline points (too few particles around them)")
        return u_line, v_line

    u_line, v_line = lines(ref)
    errors = {"u_centreline": _line_errors(u_line, ref["u"]), "v_centreline": _line_errors(v_line, ref["v"])}
    centrelines = {"y": ref["y"].tolist(), "u": u_line.tolist(), "u_ghia": ref["u"].tolist(),
                   "x": ref["x"].tolist(), "v": v_line.tolist(), "v_ghia": ref["v"].tolist()}
    independent = {}
    for name, source, available, load, _, _ in INDEPENDENT_REFERENCES:
        if reference is not None or int(reynolds) not in available():
            independent[name] = None
            continue
        table = load(int(reynolds))
        at_ghias_points = np.array_equal(table["y"], ref["y"]) and np.array_equal(table["x"], ref["x"])
        u_other, v_other = (u_line, v_line) if at_ghias_points else lines(table)
        errors[f"u_centreline_{name}"] = _line_errors(u_other, table["u"])
        errors[f"v_centreline_{name}"] = _line_errors(v_other, table["v"])
        centrelines.update({f"{k}_{name}": table[k].tolist() for k in ("y", "u", "x", "v")})
        independent[name] = {"source": source, f"ghia_against_{name}": reference_gap(ref, table)}
        if "u_error" in table:
            independent[name]["table_error"] = {"u": float(np.max(table["u_error"])),
                                                "v": float(np.max(table["v_error"]))}
    # the same lines, densely, for plotting (end points = wall values)
    s = np.linspace(0.0, 1.0, DENSE_POINTS)
    ys, xs = y0 + s * (y1 - y0), x0 + s * (x1 - x0)
    u_dense = mls_interpolate(np.column_stack([np.full_like(ys, x_mid), ys]), positions, velocity[:, 0], h,
                              tree) / lid
    v_dense = mls_interpolate(np.column_stack([xs, np.full_like(xs, y_mid)]), positions, velocity[:, 1], h,
                              tree) / lid
    u_dense[0], u_dense[-1], v_dense[0], v_dense[-1] = 0.0, 1.0, 0.0, 0.0
    return {
        "reynolds": int(reynolds),
        "reynolds_case": _case_reynolds_or_none(case),
        "lid_speed": lid,
        "bounds": [[x0, x1], [y0, y1]],
        "errors": errors,
        "centrelines": centrelines,
        **{f"{name}_reference": table for name, table in independent.items()},
        "centrelines_dense": {"s": s.tolist(), "u": u_dense.tolist(), "v": v_dense.tolist()},
        "normalisation": "velocities over the lid speed, coordinates over the side; rms and max over Ghia's 17 "
                         "points per centreline (wall points take the wall value); particle velocity at the points "
                         f"by quadratic MLS, support {SUPPORT} particle spacings",
    }


def _grid_velocity(fields: dict, bounds, n: int = 101):
    """Particle velocity on an n x n grid over the box: linear on the particles' Delaunay triangles (what
    scipy's griddata 'linear' does; matplotlib.tri here, because scipy's per-triangle LAPACK set-up was seen
    to take tens of seconds on a busy machine with threaded OpenBLAS), nearest particle in the strip
    between the outer particles and the walls."""
    import matplotlib.tri as mtri
    (x0, x1), (y0, y1) = bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    pts = np.asarray(fields["position"], float)
    vel = np.asarray(fields["velocity"], float)[:, :2]
    tri = mtri.Triangulation(pts[:, 0], pts[:, 1])
    finder = tri.get_trifinder()
    out = []
    for comp in (0, 1):
        g = mtri.LinearTriInterpolator(tri, vel[:, comp], trifinder=finder)(gx, gy)
        out.append(np.ma.filled(g.astype(float), np.nan))
    gaps = np.isnan(out[0]) | np.isnan(out[1])
    if np.any(gaps):
        _, nearest = cKDTree(pts).query(np.column_stack([gx[gaps], gy[gaps]]))
        for comp in (0, 1):
            out[comp][gaps] = vel[nearest, comp]
    return gx, gy, out[0], out[1]


def _line_title(errors: dict, component: str) -> str:
    title = (f"vs Ghia: rms {errors[f'{component}_centreline']['rms']:.3e}, "
             f"max {errors[f'{component}_centreline']['max']:.3e}")
    other = errors.get(f"{component}_centreline_fine_grid")
    return title + (f"\nvs fine grid: rms {other['rms']:.3e}, max {other['max']:.3e}" if other else "")


def plot_cavity(path, report: dict, fields: dict, title: str):
    """Three panels: u on x = 0.5 vs y and v on y = 0.5 vs x against Ghia (markers) (Fig. 22), and the
    speed |u|/U with streamlines (Fig. 23) from the particle velocity interpolated linearly onto a
    regular 101 x 101 grid (fields: the final snapshot's "position" and "velocity")."""
    plt = agg_pyplot()

    c = report["centrelines"]
    err = report["errors"]
    lid = report["lid_speed"]
    bounds = report["bounds"]
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.8))
    ax = axes[0]
    dense = report.get("centrelines_dense")
    if dense:
        ax.plot(dense["u"], dense["s"], "-", color="tab:blue", label="SPH-ALE-MOOD")
    ax.plot(c["u"], c["y"], ".", color="tab:blue", ms=4)
    ax.plot(c["u_ghia"], c["y"], "ks", mfc="none", ms=5, label="Ghia et al. (1982)")
    for name, _, _, _, marker, label in INDEPENDENT_REFERENCES:
        if f"u_{name}" in c:
            ax.plot(c[f"u_{name}"], c[f"y_{name}"], marker, ms=6, label=label)
    ax.set_xlabel("u / U on x = 0.5")
    ax.set_ylabel("y / L")
    ax.set_title(_line_title(err, "u"), fontsize=9)
    ax = axes[1]
    if dense:
        ax.plot(dense["s"], dense["v"], "-", color="tab:blue", label="SPH-ALE-MOOD")
    ax.plot(c["x"], c["v"], ".", color="tab:blue", ms=4)
    ax.plot(c["x"], c["v_ghia"], "ks", mfc="none", ms=5, label="Ghia et al. (1982)")
    for name, _, _, _, marker, label in INDEPENDENT_REFERENCES:
        if f"v_{name}" in c:
            ax.plot(c[f"x_{name}"], c[f"v_{name}"], marker, ms=6, label=label)
    ax.set_xlabel("x / L")
    ax.set_ylabel("v / U on y = 0.5")
    ax.set_title(_line_title(err, "v"), fontsize=9)
    for ax in axes[:2]:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax = axes[2]
    gx, gy, gu, gv = _grid_velocity(fields, bounds)
    speed = np.hypot(gu, gv) / abs(lid)
    mesh = ax.pcolormesh(gx, gy, speed, shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="|u| / U")
    ax.streamplot(gx[0], gy[:, 0], gu, gv, density=1.4, color="w", linewidth=0.6, arrowsize=0.6)
    ax.set_aspect("equal")
    ax.set_xlim(*bounds[0])
    ax.set_ylim(*bounds[1])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("speed and streamlines", fontsize=9)
    fig.suptitle(f"{title} (Re = {report['reynolds']})")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
