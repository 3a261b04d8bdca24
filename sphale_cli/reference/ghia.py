"""Lid-driven cavity centreline velocities of Ghia, Ghia & Shin (1982).

U. Ghia, K. N. Ghia, C. T. Shin, "High-Re solutions for incompressible flow using the
Navier-Stokes equations and a multigrid method", J. Comput. Phys. 48 (1982) 387-411:
Table I (u along the vertical line through the geometric centre, x = 0.5, against y) and
Table II (v along the horizontal line through the centre, y = 0.5, against x), for the
unit square cavity with the lid y = 1 moving at u = 1 (coordinates in units of the cavity
side, velocities in units of the lid speed). 17 points per line, wall points included
(u = 0 at y = 0, u = 1 at y = 1; v = 0 at x = 0 and x = 1). Only the Re = 100, 400 and
1000 columns are shipped (``reference/data/ghia1982_*.csv``).
"""
from __future__ import annotations

from .tables import read_table

U_TABLE = "ghia1982_u_vertical_centerline.csv"
V_TABLE = "ghia1982_v_horizontal_centerline.csv"


def available_reynolds() -> list[int]:
    """The Reynolds numbers present in both tables."""
    u_head, _ = read_table(U_TABLE)
    v_head, _ = read_table(V_TABLE)
    common = set(u_head[1:]) & set(v_head[1:])
    return sorted(int(h[2:]) for h in common if h.startswith("Re"))


def ghia_centrelines(reynolds: int) -> dict:
    """{"y", "u"}: u/U on x = 0.5 against y; {"x", "v"}: v/U on y = 0.5 against x (numpy arrays)."""
    u_head, u_data = read_table(U_TABLE)
    v_head, v_data = read_table(V_TABLE)
    column = f"Re{int(reynolds)}" if float(reynolds) == int(reynolds) else None
    if column is None or column not in u_head or column not in v_head:
        raise ValueError(f"Ghia et al. (1982) tables: no Re = {reynolds}; available: "
                         f"{', '.join(str(r) for r in available_reynolds())}")
    return {"y": u_data[:, 0].copy(), "u": u_data[:, u_head.index(column)].copy(),
            "x": v_data[:, 0].copy(), "v": v_data[:, v_head.index(column)].copy()}
