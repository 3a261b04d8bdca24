"""Error norms of a finished run against the reference its case names, next to its cost.

Norms are volume-weighted over the particles and normalised by the range
(max - min) of the reference solution over the domain, so they are dimensionless
and comparable between variables:

    L1   = sum_i V_i |phi_i - phi_ref(x_i)| / (range * sum_i V_i)
    L2   = sqrt(sum_i V_i (phi_i - phi_ref(x_i))^2 / sum_i V_i) / range
    Linf = max_i |phi_i - phi_ref(x_i)| / range

For the 1D Riemann problems, L1 of pressure is the paper's L1(p) / (dp * length).
``overshoot`` is the largest excursion beyond the reference's [min, max], over range.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .case import Case, case_from_toml
from .case.schema import ExactRiemannReference, RiemannInitial, TaitEOS
from .io import RUN_H5, SUMMARY, read_run, read_summary
from .reference.exact_riemann import RiemannState, StiffenedGasRiemann, TaitRiemann

NORMS = ("L1", "L2", "Linf")


class CompareError(ValueError):
    pass


@dataclass
class LoadedRun:
    directory: Path
    case: Case
    time: float
    step: int
    fields: dict[str, np.ndarray]
    summary: dict


def load_run(directory: str | Path) -> LoadedRun:
    directory = Path(directory)
    h5 = directory / RUN_H5
    if not h5.is_file():
        raise CompareError(f"{directory}: no {RUN_H5} (was the run written with output.formats including 'hdf5'?)")
    run = read_run(h5)
    case = case_from_toml(run.case_toml, source=str(h5))
    final = run.final
    summary = read_summary(directory / SUMMARY) if (directory / SUMMARY).is_file() else {}
    return LoadedRun(directory, case, final.time, final.step, final.fields, summary)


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


def reference_profiles(case: Case, x: np.ndarray, t: float) -> dict[str, np.ndarray]:
    if isinstance(case.reference, ExactRiemannReference):
        return exact_riemann_solution(case).sample(x, t, case.initial.interface)
    raise CompareError(f"reference.kind = {case.reference.kind!r}: nothing to compare against")


def _particle_values(fields: dict[str, np.ndarray], name: str) -> np.ndarray:
    value = fields[name]
    return value[:, 0] if value.ndim == 2 else value


def error_norms(numeric: np.ndarray, reference: np.ndarray, weights: np.ndarray, value_range: float) -> dict:
    err = numeric - reference
    scale = value_range if value_range > 0.0 else 1.0
    w = weights / weights.sum()
    return {
        "L1": float(np.sum(w * np.abs(err)) / scale),
        "L2": float(np.sqrt(np.sum(w * err * err)) / scale),
        "Linf": float(np.max(np.abs(err)) / scale),
    }


def compare_run(run: LoadedRun) -> dict:
    """The comparison report: per-variable norms, cost figures, and how the norms are normalised."""
    case = run.case
    x = run.fields["position"][:, 0]
    ref = reference_profiles(case, x, run.time)
    lo, hi = case.particles.bounds[0]
    fine = reference_profiles(case, np.linspace(lo, hi, 20001), run.time)
    errors = {}
    for name, ref_values in ref.items():
        if name not in run.fields:
            continue
        numeric = _particle_values(run.fields, name)
        value_range = float(fine[name].max() - fine[name].min())
        norms = error_norms(numeric, ref_values, run.fields["volume"], value_range)
        scale = value_range if value_range > 0.0 else 1.0
        norms["overshoot"] = float(max(0.0, numeric.max() - fine[name].max(), fine[name].min() - numeric.min())
                                   / scale)
        norms["range"] = value_range
        errors[name] = norms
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
        "normalisation": "volume-weighted over particles, divided by the reference's range (max - min)",
        "errors": errors,
        "cost": {
            "status": summary.get("status"),
            "wall_seconds": walls.get("total"),
            "solve_seconds": walls.get("solve"),
            "compile_seconds": walls.get("compile"),
            "particle_steps_per_second": summary.get("particle_steps_per_second"),
            "steps": summary.get("steps"),
        },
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
        match = {n.lower(): n for n in (*NORMS, "overshoot")}
        if norm.lower() not in match:
            raise CompareError(f"--max-error {item!r}: norm {norm!r} is not one of L1, L2, Linf, overshoot")
        try:
            limit = float(value)
        except ValueError:
            raise CompareError(f"--max-error {item!r}: {value!r} is not a number") from None
        out.append((var, match[norm.lower()], limit))
    return out


def check_thresholds(report: dict, thresholds: list[tuple[str, str, float]]) -> list[str]:
    """Messages for every threshold exceeded (empty when all hold)."""
    failures = []
    for var, norm, limit in thresholds:
        if var not in report["errors"]:
            failures.append(f"{var}: not compared in this run (have {', '.join(report['errors'])})")
            continue
        value = report["errors"][var][norm]
        if not value <= limit:
            failures.append(f"{var} {norm} = {value:.4e} exceeds {limit:.4e}")
    return failures
