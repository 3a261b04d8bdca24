"""Taylor-Green: kinetic-energy decay and peak speed over time, centre pressure, pressure on y = L/2.

r(t) is eq. 15 evaluated with the particle volumes as quadrature weights,
sum_i V_i |u_i|^2 / sum_i V_i |u_i(0)|^2 (no density, as in the paper); its relative
error against eq. 16 is the headline figure. Final-time field errors are volume-weighted
L1/L2/Linf of the velocity vector, over the exact peak speed at that time, and of the
pressure minus its mean (weakly compressible pressure carries an additive drift that
the incompressible reference does not have), over the exact pressure range.
"""
from __future__ import annotations

import numpy as np

from ..problems.taylor_green import kinetic_energy_ratio, taylor_green_fields
from .norms import weighted_norms
from .sampling import shepard


def _reynolds(case) -> float:
    init = case.initial
    return case.eos.rho0 * init.speed * init.length / case.fluid.viscosity


def _kinetic(fields) -> float:
    return float(np.sum(fields["volume"] * np.sum(fields["velocity"] ** 2, axis=1)))


def compare_taylor_green(run) -> dict:
    case = run.case
    init = case.initial
    L, U0, rho0 = init.length, init.speed, case.eos.rho0
    Re = _reynolds(case)
    h = 2.0 * float(np.sqrt(run.fields["volume"].mean()))
    box = np.array([L, L])
    centre = np.array([[0.5 * L, 0.5 * L]])
    first = run.snapshots[0].fields
    k0 = _kinetic(first)
    series = []
    for snap in run.snapshots:
        f, t = snap.fields, snap.time
        decay = np.exp(-8.0 * np.pi ** 2 / Re * U0 / L * t)
        ratio = _kinetic(f) / k0
        exact_ratio = kinetic_energy_ratio(t, L, U0, Re)
        speed = float(np.sqrt(np.sum(f["velocity"] ** 2, axis=1)).max())
        p_centre = float(shepard(centre, f["position"], f["pressure"], h, box, np.zeros(2))[0])
        series.append({"time": t, "t_star": t * U0 / L, "ke_ratio": ratio, "ke_ratio_exact": exact_ratio,
                       "ke_error": ratio / exact_ratio - 1.0, "max_speed": speed, "max_speed_exact": U0 * decay,
                       "max_speed_error": speed / (U0 * decay) - 1.0, "centre_pressure": p_centre,
                       "centre_pressure_exact": 0.5 * rho0 * U0 ** 2 * decay ** 2})
    f, t = run.fields, run.time
    velocity, pressure = taylor_green_fields(f["position"], t, L, U0, rho0, Re)
    decay = np.exp(-8.0 * np.pi ** 2 / Re * U0 / L * t)
    speed_error = np.linalg.norm(f["velocity"] - velocity, axis=1)
    p_num = f["pressure"] - np.average(f["pressure"], weights=f["volume"])
    p_ref = pressure - np.average(pressure, weights=f["volume"])
    errors = {
        "velocity": weighted_norms(speed_error, f["volume"], U0 * decay),
        "pressure": weighted_norms(np.abs(p_num - p_ref), f["volume"], 0.5 * rho0 * U0 ** 2 * decay ** 2 * 2.0),
        "kinetic_energy": {"final": series[-1]["ke_error"], "Linf": max(abs(s["ke_error"]) for s in series)},
        "max_speed": {"final": series[-1]["max_speed_error"], "Linf": max(abs(s["max_speed_error"]) for s in series)},
    }
    line_x = np.linspace(0.0, L, 201)
    line_points = np.column_stack([line_x, np.full_like(line_x, 0.5 * L)])
    _, line_exact = taylor_green_fields(line_points, t, L, U0, rho0, Re)
    line = {"x": line_x.tolist(),
            "pressure": shepard(line_points, f["position"], f["pressure"], h, box, np.zeros(2)).tolist(),
            "pressure_exact": line_exact.tolist()}
    return {"reynolds": Re, "errors": errors, "time_series": series, "pressure_line_y_half": line,
            "normalisation": "velocity: |u - u_exact| over the exact peak speed; pressure: mean removed, over the "
                             "exact pressure range; kinetic_energy and max_speed: relative error r/r_exact - 1"}
