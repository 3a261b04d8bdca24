"""Figures of a compared run (matplotlib, Agg backend; files only, no windows)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

LABELS = {"density": r"$\rho$ [kg/m$^3$]", "velocity": "u [m/s]", "pressure": "p [Pa]",
          "internal_energy": "e [J/kg]"}


def plot_profiles_1d(path: Path, x: np.ndarray, fields: dict, reference: dict, x_fine: np.ndarray,
                     title: str) -> Path:
    """Particles as dots over the reference line, one panel per variable (the paper's Figs. 3-4)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
