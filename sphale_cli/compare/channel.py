"""Couette and Poiseuille channels: u(y, t) of the particles against eqs. 17-18 (paper Figs. 17-18).

The plates are the bottom and top of the particle box, y0 and y1 = y0 + L; the formulas
are evaluated at y - y0. Only the streamwise velocity u is compared.

* Per snapshot, particles are grouped into rows (particles at equal y: bins one particle
  spacing wide, floor((y - y0)/dy)): the row's mean y and mean u, the spread of u in the
  row (max - min, zero for a perfectly 1D solution), and the analytic u at the row's y.
* Errors are over all particles, each at its own y, and divided by the peak speed
  (Couette: |u_p|; Poiseuille: the steady centreline speed fx L^2/(8 nu)):
  L1 and L2 volume-weighted (uniform weights without a "volume" field), Linf the maximum.
  The final snapshot's go under "errors" -> "velocity".
* No-slip check: the row means of the three rows nearest each wall, extrapolated to the wall
  by the parabola through them (the two rows' straight line where a channel has only two),
  minus the wall velocity (0, or u_p for the Couette top plate), over the peak speed; signed.
  The steady Couette and Poiseuille profiles give exactly 0, and a smooth profile its
  O(dy^3) extrapolation error. (The straight line through two rows would miss the steady
  Poiseuille parabola by 3 dy^2/L^2, 1.9e-3 at dy = L/40, and hide any smaller slip.)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..agg import agg_pyplot
from ..reference.analytic import couette_velocity, poiseuille_peak, poiseuille_velocity
from .errors import CompareError
from .norms import weighted_norms

FLOWS = ("couette", "poiseuille")


def _case_value(case, path: str, what: str):
    value = case
    for name in path.split("."):
        value = getattr(value, name, None)
        if value is None:
            raise CompareError(f"{what}: the case has no {path} (pass it to compare_channel explicitly)")
    return value


def channel_parameters(case, flow: str, *, plate_velocity: float | None = None, fx: float | None = None,
                       L: float | None = None, nu: float | None = None, y0: float | None = None) -> dict:
    """The numbers the analytic profile needs; each missing one is read from the case."""
    flow = flow.lower()
    if flow not in FLOWS:
        raise CompareError(f"flow = {flow!r}: expected one of {', '.join(FLOWS)}")
    if L is None or y0 is None:
        bounds = _case_value(case, "particles.bounds", "plate positions")
        if len(bounds) < 2:
            raise CompareError(f"particles.bounds = {bounds}: a channel needs a 2D box (walls at y = ymin, ymax)")
        lo, hi = float(bounds[1][0]), float(bounds[1][1])
        y0 = lo if y0 is None else float(y0)
        L = hi - lo if L is None else float(L)
    if nu is None:
        nu = float(_case_value(case, "fluid.viscosity", "viscosity")) / float(_case_value(case, "eos.rho0", "rho0"))
    if not nu > 0.0:
        raise CompareError(f"nu = {nu}: a channel flow needs a positive viscosity")
    params = {"flow": flow, "L": float(L), "y0": float(y0), "nu": float(nu)}
    if flow == "couette":
        if plate_velocity is None:
            plate_velocity = _case_value(case, "boundaries.top.velocity", "Couette plate velocity")[0]
        params["plate_velocity"] = float(plate_velocity)
        params["peak_speed"] = abs(float(plate_velocity))
    else:
        if fx is None:
            fx = _case_value(case, "fluid.body_force", "Poiseuille body force")[0]
        params["fx"] = float(fx)
        params["peak_speed"] = abs(poiseuille_peak(float(fx), float(L), float(nu)))
    if not params["peak_speed"] > 0.0:
        raise CompareError(f"{flow}: the peak speed is zero (no plate velocity / body force), nothing to normalise by")
    return params


def analytic_u(params: dict, y: np.ndarray, t: float) -> np.ndarray:
    """Eq. 17 or 18 at absolute positions y."""
    s = np.asarray(y, float) - params["y0"]
    if params["flow"] == "couette":
        return couette_velocity(s, t, params["L"], params["plate_velocity"], params["nu"])
    return poiseuille_velocity(s, t, params["L"], params["fx"], params["nu"])


def _wall_velocities(params: dict) -> tuple[float, float]:
    return 0.0, params.get("plate_velocity", 0.0)


def _row_spacing(case, fields: dict, L: float) -> float:
    try:
        ny = int(case.particles.counts()[1])
        if ny >= 2:
            return L / ny
    except (AttributeError, TypeError, IndexError, ValueError):
        pass
    if "volume" in fields and fields["position"].shape[1] == 2:
        return float(np.sqrt(np.mean(fields["volume"])))
    y = np.unique(fields["position"][:, 1])
    if y.size < 2:
        raise CompareError("cannot tell the row spacing: fewer than two distinct y")
    return float(np.median(np.diff(y)))


def _rows(y: np.ndarray, u: np.ndarray, y0: float, dy: float, L: float) -> dict:
    ny = max(1, int(round(L / dy)))
    index = np.clip(np.floor((y - y0) / dy).astype(np.int64), 0, ny - 1)
    present = np.unique(index)
    count = np.bincount(index, minlength=ny)[present]
    y_mean = np.bincount(index, weights=y, minlength=ny)[present] / count
    u_mean = np.bincount(index, weights=u, minlength=ny)[present] / count
    u_max = np.full(ny, -np.inf)
    u_min = np.full(ny, np.inf)
    np.maximum.at(u_max, index, u)
    np.minimum.at(u_min, index, u)
    return {"y": y_mean, "u": u_mean, "u_spread": (u_max - u_min)[present], "count": count}


def _extrapolate(ys, us, y_wall: float) -> float:
    """The Lagrange polynomial through the points (ys, us), at y_wall."""
    total = 0.0
    for k, (y_k, u_k) in enumerate(zip(ys, us)):
        weight = 1.0
        for m, y_m in enumerate(ys):
            if m != k:
                weight *= (y_wall - y_m) / (y_k - y_m)
        total += weight * u_k
    return total


def _slip(rows: dict, params: dict) -> dict:
    y, u = rows["y"], rows["u"]
    if y.size < 2:
        return {"bottom": float("nan"), "top": float("nan")}
    bottom_wall, top_wall = _wall_velocities(params)
    y_bottom, y_top = params["y0"], params["y0"] + params["L"]
    peak = params["peak_speed"]
    rows_used = min(3, y.size)
    return {"bottom": float((_extrapolate(y[:rows_used], u[:rows_used], y_bottom) - bottom_wall) / peak),
            "top": float((_extrapolate(y[-rows_used:], u[-rows_used:], y_top) - top_wall) / peak)}


def compare_channel(run, flow: str, *, plate_velocity: float | None = None, fx: float | None = None,
                    L: float | None = None, nu: float | None = None, y0: float | None = None) -> dict:
    """Report of a Couette or Poiseuille run (see the module docstring); JSON-serialisable."""
    params = channel_parameters(run.case, flow, plate_velocity=plate_velocity, fx=fx, L=L, nu=nu, y0=y0)
    snapshots = list(run.snapshots) if run.snapshots else []
    if not snapshots or snapshots[-1].time != run.time:
        from types import SimpleNamespace
        snapshots.append(SimpleNamespace(time=run.time, step=run.step, fields=run.fields))
    dy = _row_spacing(run.case, snapshots[0].fields, params["L"])
    peak = params["peak_speed"]
    profiles = []
    final_norms = None
    for snap in snapshots:
        f, t = snap.fields, float(snap.time)
        y = f["position"][:, 1]
        u = f["velocity"][:, 0]
        weights = f["volume"] if "volume" in f else np.ones_like(u)
        norms = weighted_norms(u - analytic_u(params, y, t), weights, peak)
        rows = _rows(y, u, params["y0"], dy, params["L"])
        profiles.append({"time": t, "step": int(getattr(snap, "step", -1)), "y": rows["y"].tolist(),
                         "u": rows["u"].tolist(), "u_spread": rows["u_spread"].tolist(),
                         "u_exact": analytic_u(params, rows["y"], t).tolist(),
                         "Linf": norms["Linf"], "L2": norms["L2"], "L1": norms["L1"],
                         "v_max": float(np.max(np.abs(f["velocity"][:, 1]))) / peak if f["velocity"].shape[1] > 1
                         else 0.0,
                         "wall_slip": _slip(rows, params)})
        final_norms = norms
    return {"errors": {"velocity": final_norms}, "profiles": profiles, "wall_slip": profiles[-1]["wall_slip"],
            "parameters": {**params, "row_spacing": dy},
            "normalisation": (f"streamwise velocity u against eq. {'17' if params['flow'] == 'couette' else '18'}; "
                              "L1/L2 volume-weighted and Linf over all particles, divided by the peak speed ("
                              + ("|u_p|" if params["flow"] == "couette" else "fx L^2/(8 nu)")
                              + "); wall_slip: the parabola through the three nearest rows at each wall, minus the "
                                "wall velocity, over the peak speed; v_max: max |v| over the peak speed")}


def plot_channel(path, report: dict, title: str, max_curves: int = 12):
    """u(y) of the row means (spread as horizontal bars) over the analytic curve, one colour per
    snapshot (paper Figs. 17-18); at most max_curves snapshots, evenly chosen, always the last."""
    plt = agg_pyplot()

    params = report["parameters"]
    profiles = report["profiles"]
    if len(profiles) > max_curves:
        chosen = np.unique(np.round(np.linspace(0, len(profiles) - 1, max_curves)).astype(int))
        profiles = [profiles[i] for i in chosen]
    y_fine = np.linspace(params["y0"], params["y0"] + params["L"], 401)
    fig, ax = plt.subplots(figsize=(6.0, 5.0))
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(profiles)))
    for colour, prof in zip(colours, profiles):
        t = prof["time"]
        ax.plot(analytic_u(params, y_fine, t), y_fine, "-", color=colour, lw=1.0)
        ax.errorbar(prof["u"], prof["y"], xerr=0.5 * np.asarray(prof["u_spread"]), fmt="o", ms=3.0,
                    mfc="none", color=colour, elinewidth=0.8, label=f"t = {t:.3g} s")
    ax.plot([], [], "k-", lw=1.0, label="exact (eq. %s)" % ("17" if params["flow"] == "couette" else "18"))
    ax.set_xlabel("u [m/s]")
    ax.set_ylabel("y [m]")
    ax.set_ylim(params["y0"], params["y0"] + params["L"])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    final = report["errors"]["velocity"]
    ax.set_title(f"{title}\nfinal: Linf = {final['Linf']:.2e}, L2 = {final['L2']:.2e} (of the peak speed)",
                 fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
