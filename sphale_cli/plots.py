"""Figures of a compared run (matplotlib, Agg backend; files only, no windows)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .agg import agg_pyplot


LABELS = {"density": r"$\rho$ [kg/m$^3$]", "velocity": "u [m/s]", "pressure": "p [Pa]",
          "internal_energy": "e [J/kg]"}


def plot_profiles_1d(path: Path, x: np.ndarray, fields: dict, reference: dict, x_fine: np.ndarray,
                     title: str) -> Path:
    """Particles as dots over the reference line, one panel per variable (the paper's Figs. 3-4)."""
    plt = agg_pyplot()

    names = [n for n in ("density", "velocity", "pressure", "internal_energy") if n in fields and n in reference]
    cols = 2
    rows = (len(names) + 1) // 2
    fig, axes = plt.subplots(rows, cols, figsize=(10, 3.6 * rows), squeeze=False)
    order = fields.get("order")
    for ax, name in zip(axes.flat, names):
        values = fields[name][:, 0] if fields[name].ndim == 2 else fields[name]
        ax.plot(x_fine, reference[name], "k-", lw=1.2, label="exact")
        if order is not None and np.any(order < order.max()):
            low = order < order.max()
            ax.plot(x[~low], values[~low], "o", ms=3.5, mfc="tab:blue", mec="tab:blue", label="SPH-ALE-MOOD")
            ax.plot(x[low], values[low], "s", ms=4, mfc="none", mec="tab:red", label="fell back to order 1")
        else:
            ax.plot(x, values, "o", ms=3.5, mfc="tab:blue", mec="tab:blue", label="SPH-ALE")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(LABELS.get(name, name))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_blast(path: Path, radius: np.ndarray, positions: np.ndarray, density: np.ndarray, r_fine: np.ndarray,
               reference_density: np.ndarray, title: str) -> Path:
    """Density of every particle against its radius over the reference (paper Fig. 7) and a map (Fig. 6)."""
    plt = agg_pyplot()
    from matplotlib.tri import Triangulation

    fig, (ax_r, ax_map) = plt.subplots(1, 2, figsize=(12, 5))
    ax_r.plot(radius, density, ".", ms=1.0, color="tab:blue", alpha=0.5, label="particles")
    ax_r.plot(r_fine, reference_density, "k-", lw=1.0, label="radial FV reference")
    ax_r.set_xlabel("r [m]")
    ax_r.set_ylabel(LABELS["density"])
    ax_r.grid(alpha=0.3)
    ax_r.legend(fontsize=8, markerscale=8)
    tri = Triangulation(positions[:, 0], positions[:, 1])
    image = ax_map.tripcolor(tri, density, shading="gouraud", cmap="viridis")
    ax_map.set_aspect("equal")
    ax_map.set_xlabel("x [m]")
    ax_map.set_ylabel("y [m]")
    fig.colorbar(image, ax=ax_map, label=LABELS["density"])
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_taylor_green(path: Path, report: dict, title: str) -> Path:
    """r(t) and peak speed against eqs. 15-16 (Fig. 11), centre pressure (Fig. 12), p on y = L/2 (Fig. 13)."""
    plt = agg_pyplot()

    series = report["time_series"]
    t = [s["t_star"] for s in series]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    ax.plot(t, [s["ke_ratio_exact"] for s in series], "k-", label="r(t) exact")
    ax.plot(t, [s["ke_ratio"] for s in series], "o", ms=4, label="r(t) sphale")
    ax.plot(t, [s["max_speed_exact"] for s in series], "k--", label="max |u| exact")
    ax.plot(t, [s["max_speed"] for s in series], "s", ms=4, mfc="none", label="max |u| sphale")
    ax.set_xlabel("t*")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(t, [s["centre_pressure_exact"] for s in series], "k-", label="exact")
    ax.plot(t, [s["centre_pressure"] for s in series], "o-", ms=3, label="sphale")
    ax.set_xlabel("t*")
    ax.set_ylabel("p at the centre [Pa]")
    ax.legend(fontsize=8)
    ax = axes[2]
    line = report["pressure_line_y_half"]
    ax.plot(line["x"], line["pressure_exact"], "k-", label="exact")
    ax.plot(line["x"], line["pressure"], "-", label="sphale")
    ax.set_xlabel("x [m] (y = L/2)")
    ax.set_ylabel("p [Pa]")
    ax.legend(fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_comparison(loaded, report: dict | None = None) -> Path:
    """compare.png for a loaded run, in the form its reference calls for."""
    from .compare import blast_radius, reference_profiles
    case = loaded.case
    fields = loaded.fields
    title = f"{case.case.name}: t = {loaded.time:.3g} s, {fields['volume'].size} particles"
    path = loaded.directory / "compare.png"
    if case.reference.kind in ("taylor_green", "couette", "poiseuille", "ghia1982"):
        from .compare import compare_run
        report = report or compare_run(loaded)
        if case.reference.kind == "taylor_green":
            return plot_taylor_green(path, report, title)
        if case.reference.kind == "ghia1982":
            from .compare.cavity import plot_cavity
            plot_cavity(path, report, fields, title)
            return path
        from .compare.channel import plot_channel
        plot_channel(path, report, title)
        return path
    if case.reference.kind == "radial_fv":
        radius = blast_radius(case, fields["position"])
        r_fine = np.linspace(0.0, float(radius.max()), 4001)
        ref = reference_profiles(case, r_fine, loaded.time)
        return plot_blast(path, radius, fields["position"], fields["density"], r_fine, ref["density"], title)
    lo, hi = case.particles.bounding_box()[0]
    x_fine = np.linspace(lo, hi, 4001)
    ref = reference_profiles(case, x_fine, loaded.time)
    return plot_profiles_1d(path, fields["position"][:, 0], fields, ref, x_fine, title)


def plot_convergence(path: Path, report: dict, metric: str, against: list[dict]) -> Path:
    """Error against particle count and against solve time (work-precision), other ladders overlaid."""
    plt = agg_pyplot()

    fig, (ax_n, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2))
    rungs = report["rungs"]
    series = [{"label": Path(report["case"]).stem, "n": [r["particles"] for r in rungs],
               "wall_s": [r["solve_seconds"] for r in rungs],
               "error": [abs(r["errors"].get(metric, float("nan"))) for r in rungs]}] + against
    for s, marker in zip(series, "os^vD<>"):
        ax_n.loglog(s["n"], s["error"], marker + "-", label=s["label"])
        ax_t.loglog(s["wall_s"], s["error"], marker + "-", label=s["label"])
    ax_n.set_xlabel("particles")
    ax_t.set_xlabel("solve wall time [s]")
    for ax in (ax_n, ax_t):
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(f"convergence of {metric}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
