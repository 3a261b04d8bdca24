"""Error norms of a finished run against the reference its case names, next to its cost.

Norms are volume-weighted over the particles and normalised by the range
(max - min) of the reference solution over the domain, so they are dimensionless
and comparable between variables:

    L1   = sum_i V_i |phi_i - phi_ref(x_i)| / (range * sum_i V_i)
    L2   = sqrt(sum_i V_i (phi_i - phi_ref(x_i))^2 / sum_i V_i) / range
    Linf = max_i |phi_i - phi_ref(x_i)| / range

For the 1D Riemann problems, L1 of pressure is the paper's L1(p) / (dp * length).
``overshoot`` is the largest excursion beyond the reference's [min, max], over range.

Blast cases compare each particle, at its radius from the blast centre, with the
radial finite-volume reference. Their *radial scatter* measures the loss of radial
symmetry: particles are binned by radius in bins one particle spacing wide; in each
bin the density is fitted linearly in r (so the radial gradient across the bin does
not count) and the standard deviation of the residuals is taken; the report gives the
largest and the particle-weighted RMS over bins, both divided by the density range.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..case import Case, case_from_toml
from ..case.schema import (BlastInitial, CavityReference, CouetteReference, ExactRiemannReference,
                           PoiseuilleReference, RadialFVReference, RiemannInitial, TaitEOS, TaylorGreenReference)
from ..io import RUN_H5, SUMMARY, read_run, read_summary, snapshot_position
from ..reference.exact_riemann import RiemannState, StiffenedGasRiemann, TaitRiemann
from ..reference.radial_fv import solve_radial_stiffened, solve_radial_tait
from .errors import CompareError
from .norms import weighted_norms

NORMS = ("L1", "L2", "Linf")


@dataclass
class LoadedRun:
    directory: Path
    case: Case
    time: float
    step: int
    fields: dict[str, np.ndarray]
    summary: dict
    snapshots: list = None  # every snapshot (io.Snapshot), oldest first


def load_run(directory: str | Path, snapshot: int = -1) -> LoadedRun:
    """The run in directory, its state taken from snapshot number ``snapshot`` (negative: from the last, so
    -1 is the final state); the snapshots after it are left out, as if the run had ended there."""
    directory = Path(directory)
    h5 = directory / RUN_H5
    if not h5.is_file():
        raise CompareError(f"{directory}: no {RUN_H5} (was the run written with output.formats including 'hdf5'?)")
    run = read_run(h5)
    case = case_from_toml(run.case_toml, source=str(h5))
    try:
        position = snapshot_position(len(run.snapshots), snapshot, h5)
    except (IndexError, ValueError) as error:
        raise CompareError(f"--snapshot {snapshot}: {error}") from None
    chosen = run.snapshots[position]
    summary = read_summary(directory / SUMMARY) if (directory / SUMMARY).is_file() else {}
    return LoadedRun(directory, case, chosen.time, chosen.step, chosen.fields, summary,
                     run.snapshots[:position + 1])


def exact_riemann_solution(case: Case):
    """The exact Riemann solver object for a 1D Riemann case."""
    init = case.initial
    if not isinstance(init, RiemannInitial):
        raise CompareError("exact_riemann reference needs initial.kind = 'riemann'")
    if isinstance(case.eos, TaitEOS):
        e = case.eos
        return TaitRiemann(init.left.density, init.left.velocity[0], init.right.density, init.right.velocity[0],
                           e.rho0, e.c0, e.gamma, e.p0)
    left = RiemannState(init.left.density, init.left.velocity[0], init.left.pressure)
    right = RiemannState(init.right.density, init.right.velocity[0], init.right.pressure)
    return StiffenedGasRiemann(left, right, case.eos.gamma, case.eos.pc)


def radial_fv_solution(case: Case, t: float):
    """The fine-mesh cylindrical finite-volume solution of a blast case, out to its farthest particle."""
    init = case.initial
    if not isinstance(init, BlastInitial):
        raise CompareError("radial_fv reference needs initial.kind = 'blast'")
    box = np.asarray(case.particles.bounding_box())
    centre = np.asarray(init.centre)
    r_max = float(np.max(np.linalg.norm(np.stack(np.meshgrid(*box), -1).reshape(-1, 2) - centre, axis=1)))
    cells = case.reference.cells

    def piecewise(inside, outside):
        return lambda r: np.where(r <= init.radius, inside, outside)

    rho = piecewise(init.inside.density, init.outside.density)
    u_in = float(np.dot(init.inside.velocity, init.inside.velocity)) ** 0.5
    if u_in or any(init.outside.velocity):
        raise CompareError("radial_fv reference needs the blast at rest (radial symmetry)")
    if isinstance(case.eos, TaitEOS):
        e = case.eos
        return solve_radial_tait(r_max, cells, t, rho, np.zeros_like, e.rho0, e.c0, e.gamma, e.p0)
    p = piecewise(init.inside.pressure, init.outside.pressure)
    return solve_radial_stiffened(r_max, cells, t, rho, np.zeros_like, p, case.eos.gamma, case.eos.pc)


def blast_radius(case: Case, positions: np.ndarray) -> np.ndarray:
    return np.linalg.norm(positions - np.asarray(case.initial.centre)[None, :], axis=1)


def reference_profiles(case: Case, x: np.ndarray, t: float) -> dict[str, np.ndarray]:
    """Reference values at coordinates x (1D: positions; blast: radii)."""
    if isinstance(case.reference, ExactRiemannReference):
        return exact_riemann_solution(case).sample(x, t, case.initial.interface)
    if isinstance(case.reference, RadialFVReference):
        return radial_fv_solution(case, t).interpolate(x)
    raise CompareError(f"reference.kind = {case.reference.kind!r}: nothing to compare against")


def radial_scatter(radius: np.ndarray, values: np.ndarray, spacing: float, value_range: float) -> dict:
    """Spread of values among particles at equal radius (see the module docstring)."""
    bins = np.floor(radius / spacing).astype(np.int64)
    order = np.argsort(bins, kind="stable")
    bins, r, v = bins[order], radius[order], values[order]
    edges = np.flatnonzero(np.diff(bins)) + 1
    worst, total, count = 0.0, 0.0, 0
    for rb, vb in zip(np.split(r, edges), np.split(v, edges)):
        if vb.size < 4:
            continue
        slope, intercept = np.polyfit(rb - rb.mean(), vb, 1)
        residual = vb - (intercept + slope * (rb - rb.mean()))
        sd = float(residual.std())
        worst = max(worst, sd)
        total += sd * sd * vb.size
        count += vb.size
    scale = value_range if value_range > 0.0 else 1.0
    return {"max": worst / scale, "rms": (total / count) ** 0.5 / scale if count else 0.0, "bin_width": spacing}


def _particle_values(fields: dict[str, np.ndarray], name: str) -> np.ndarray:
    value = fields[name]
    return value[:, 0] if value.ndim == 2 else value


def _radial_velocity(fields: dict, case: Case) -> np.ndarray:
    offset = fields["position"] - np.asarray(case.initial.centre)[None, :]
    r = np.linalg.norm(offset, axis=1)
    return np.einsum("ij,ij->i", fields["velocity"], offset) / np.where(r > 0.0, r, 1.0)


def error_norms(numeric: np.ndarray, reference: np.ndarray, weights: np.ndarray, value_range: float) -> dict:
    return weighted_norms(numeric - reference, weights, value_range)


def compare_run(run: LoadedRun) -> dict:
    """The comparison report: per-variable norms, cost figures, and how the norms are normalised."""
    reference = run.case.reference
    if isinstance(reference, TaylorGreenReference):
        from .taylor_green import compare_taylor_green
        return _with_cost(run, compare_taylor_green(run))
    if isinstance(reference, (CouetteReference, PoiseuilleReference)):
        from .channel import compare_channel
        return _with_cost(run, compare_channel(run, reference.kind))
    if isinstance(reference, CavityReference):
        from .cavity import compare_cavity
        return _with_cost(run, compare_cavity(run))
    return _with_cost(run, compare_profiles(run))


def compare_profiles(run: LoadedRun) -> dict:
    """1D Riemann problems and blasts: every particle against the reference along x or r."""
    case = run.case
    blast = isinstance(case.reference, RadialFVReference)
    if blast:
        x = blast_radius(case, run.fields["position"])
        fine_x = np.linspace(0.0, float(x.max()), 20001)
    else:
        x = run.fields["position"][:, 0]
        lo, hi = case.particles.bounding_box()[0]
        fine_x = np.linspace(lo, hi, 20001)
    ref = reference_profiles(case, x, run.time)
    fine = reference_profiles(case, fine_x, run.time)
    errors = {}
    for name, ref_values in ref.items():
        if name not in run.fields:
            continue
        numeric = _particle_values(run.fields, name) if not blast or name != "velocity" else \
            _radial_velocity(run.fields, case)
        value_range = float(fine[name].max() - fine[name].min())
        norms = error_norms(numeric, ref_values, run.fields["volume"], value_range)
        scale = value_range if value_range > 0.0 else 1.0
        norms["overshoot"] = float(max(0.0, numeric.max() - fine[name].max(), fine[name].min() - numeric.min())
                                   / scale)
        norms["range"] = value_range
        if blast and name in ("density", "pressure"):
            spacing = float(np.sqrt(run.fields["volume"].mean()))
            norms["radial_scatter"] = radial_scatter(x, numeric, spacing, value_range)
        errors[name] = norms
    normalisation = ("volume-weighted over particles, divided by the reference's range (max - min)"
                     + ("; particles compared at their radius, velocity = radial component" if blast else ""))
    partial = {"errors": errors, "normalisation": normalisation}
    if blast:
        partial["error_profile"] = radial_error_profile(x, run.fields, ref, errors)
    return partial


def radial_error_profile(radius: np.ndarray, fields: dict, reference: dict, errors: dict, bins: int = 50) -> dict:
    """L1 of density and pressure in radial bins (volume-weighted, over the reference range): where the error is."""
    edges = np.linspace(0.0, float(radius.max()) * (1 + 1e-12), bins + 1)
    which = np.clip(np.digitize(radius, edges) - 1, 0, bins - 1)
    profile = {"r": (0.5 * (edges[1:] + edges[:-1])).tolist()}
    for name in ("density", "pressure"):
        if name not in errors:
            continue
        err = np.abs(fields[name] - reference[name]) * fields["volume"]
        weight = np.bincount(which, fields["volume"], bins)
        scale = errors[name]["range"] or 1.0
        values = np.bincount(which, err, bins) / np.where(weight > 0, weight, 1.0) / scale
        profile[f"{name}_L1"] = [float(v) if w > 0 else None for v, w in zip(values, weight)]  # None: empty bin
    return profile


def _mass_change(run: LoadedRun) -> float:
    """The total mass of the compared snapshot over the first one's, minus 1: round-off in a closed domain or the
    Lagrangian frame (docs/schemes.md, "Closed pair weights")."""
    first = run.snapshots[0].fields if run.snapshots else run.fields
    return float(np.sum(run.fields["density"] * run.fields["volume"])
                 / np.sum(first["density"] * first["volume"]) - 1.0)


def _with_cost(run: LoadedRun, partial: dict) -> dict:
    case = run.case
    summary = run.summary
    walls = summary.get("wall_seconds", {})
    order = run.fields.get("order")
    return {
        "run": str(run.directory),
        "case": case.case.name,
        "reference": case.reference.kind,
        "time": run.time,
        "step": run.step,
        "particles": int(run.fields["volume"].size),
        **partial,
        "cost": {
            "status": summary.get("status"),
            "wall_seconds": walls.get("total"),
            "solve_seconds": walls.get("solve"),
            "compile_seconds": walls.get("compile"),
            "particle_steps_per_second": summary.get("particle_steps_per_second"),
            "steps": summary.get("steps"),
        },
        "conservation": {"mass_change": _mass_change(run)},
        "mood": {"final_fallback_fraction": float(np.mean(order < order.max())) if order is not None else None,
                 "mean_fallback_fraction": summary.get("mood", {}).get("mean_fallback_fraction")},
    }


def parse_thresholds(items: list[str]) -> list[tuple[str, str, float]]:
    """``VAR=VALUE`` (L1) or ``VAR.NORM=VALUE`` -> (variable, norm, limit)."""
    out = []
    for item in items:
        if "=" not in item:
            raise CompareError(f"--max-error {item!r}: expected VAR=VALUE or VAR.NORM=VALUE")
        key, value = item.split("=", 1)
        var, _, norm = key.partition(".")
        norm = norm or "L1"
        try:
            limit = float(value)
        except ValueError:
            raise CompareError(f"--max-error {item!r}: {value!r} is not a number") from None
        out.append((var, norm, limit))
    return out


def check_thresholds(report: dict, thresholds: list[tuple[str, str, float]]) -> list[str]:
    """Messages for every threshold exceeded (empty when all hold)."""
    failures = []
    for var, norm, limit in thresholds:
        if var not in report["errors"]:
            failures.append(f"{var}: not compared in this run (have {', '.join(report['errors'])})")
            continue
        norms = {k.lower(): k for k, v in report["errors"][var].items() if isinstance(v, (int, float))}
        if norm.lower() not in norms:
            failures.append(f"{var}: no norm {norm!r} (have {', '.join(norms.values())})")
            continue
        value = abs(report["errors"][var][norms[norm.lower()]])
        if not value <= limit:
            failures.append(f"{var} {norm} = {value:.4e} exceeds {limit:.4e}")
    return failures
