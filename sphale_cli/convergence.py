"""Convergence ladders: one case run at several values of a key, errors next to their cost.

Each rung is a normal run (its own directory, summary and comparison). The table gives,
per rung, the particle count, every error norm of the comparison, the observed order of
each norm between successive rungs (with the spacing taken as N^(-1/D)), the solve time
and particle-steps per second. Another ladder (a convergence.json) or an external code's
figures (a CSV with columns label, n, wall_s, error) can be laid over the same axes.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

from .case import CaseError, case_to_toml, load_case


@dataclass
class Rung:
    value: str
    particles: int
    solve_seconds: float
    rate: float | None
    errors: dict[str, float]
    run_dir: str


def parse_vary(text: str) -> tuple[str, list[str]]:
    """``key=v1,v2,v3`` -> (key, [v1, v2, v3]); each value is a TOML literal as in --set."""
    if "=" not in text:
        raise CaseError("--vary", [f"{text!r} is not of the form dotted.key=v1,v2,..."])
    key, values = text.split("=", 1)
    items = [v.strip() for v in _split_top_level(values)]
    if len(items) < 2 or not all(items):
        raise CaseError("--vary", [f"{text!r}: give at least two comma-separated values"])
    return key.strip(), items


def _split_top_level(text: str) -> list[str]:
    """Split on commas outside brackets, so --vary particles.count=[50,50],[100,100] works."""
    parts, depth, current = [], 0, ""
    for ch in text:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return parts


def flatten_errors(errors: dict) -> dict[str, float]:
    out = {}
    for variable, norms in errors.items():
        for norm, value in norms.items():
            if isinstance(value, (int, float)) and norm != "range":
                out[f"{variable}.{norm}"] = float(value)
            elif isinstance(value, dict):  # e.g. radial_scatter: {max, rms}
                for sub, v in value.items():
                    if isinstance(v, (int, float)) and sub != "bin_width":
                        out[f"{variable}.{norm}.{sub}"] = float(v)
    return out


def run_ladder(case_path: Path, vary: list[tuple[str, list[str]]], overrides: list[str], output: Path,
               overwrite: bool, reporter_factory=None) -> dict:
    """Run every rung (the --vary lists zipped together) and return the ladder report."""
    from .assemble import assemble
    from .compare import compare_run, load_run
    from .driver import run_simulation

    lengths = {len(values) for _, values in vary}
    if len(lengths) != 1:
        raise CaseError("--vary", ["every --vary needs the same number of values"])
    rungs = []
    dimension = None
    for k in range(lengths.pop()):
        rung_overrides = list(overrides) + [f"{key}={values[k]}" for key, values in vary]
        case = load_case(case_path, rung_overrides)
        dimension = case.case.dimension
        run_dir = output / f"rung_{k}"
        reporter = reporter_factory() if reporter_factory else None
        result = run_simulation(assemble(case), run_dir, case_to_toml(case), overwrite=overwrite, reporter=reporter)
        report = compare_run(load_run(run_dir))
        summary = result.summary
        rungs.append(Rung(", ".join(values[k] for _, values in vary), summary["particles"],
                          summary["wall_seconds"]["solve"], summary["particle_steps_per_second"],
                          flatten_errors(report["errors"]), str(run_dir)))
    return ladder_report(case_path, vary, overrides, rungs, dimension)


def observed_orders(rungs: list[Rung], dimension: int) -> list[dict[str, float | None]]:
    orders = [{}]
    for previous, current in zip(rungs, rungs[1:]):
        ratio = (current.particles / previous.particles) ** (1.0 / dimension)  # h_prev / h
        row = {}
        for name, value in current.errors.items():
            before = previous.errors.get(name)
            ok = bool(before) and bool(value) and ratio != 1.0  # signed errors: the order of |e|
            row[name] = math.log(abs(before) / abs(value)) / math.log(ratio) if ok else None
        orders.append(row)
    return orders


def ladder_report(case_path, vary, overrides, rungs: list[Rung], dimension: int) -> dict:
    orders = observed_orders(rungs, dimension)
    return {
        "case": str(case_path),
        "vary": {key: values for key, values in vary},
        "set": list(overrides),
        "dimension": dimension,
        "rungs": [{"value": r.value, "particles": r.particles, "solve_seconds": r.solve_seconds,
                   "particle_steps_per_second": r.rate, "errors": r.errors, "observed_order": o,
                   "run": r.run_dir} for r, o in zip(rungs, orders)],
    }


def load_against(path: Path, metric: str) -> dict:
    """Another ladder to overlay: a convergence.json (its metric column) or a CSV label,n,wall_s,error."""
    if path.suffix == ".json":
        other = json.loads(path.read_text())
        return {"label": other.get("label") or Path(other["case"]).stem,
                "n": [r["particles"] for r in other["rungs"]],
                "wall_s": [r["solve_seconds"] for r in other["rungs"]],
                "error": [abs(r["errors"].get(metric, math.nan)) for r in other["rungs"]]}
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    missing = {"label", "n", "wall_s", "error"} - set(rows[0] if rows else {})
    if missing:
        raise CaseError(str(path), [f"the CSV needs columns label, n, wall_s, error (missing {sorted(missing)})"])
    return {"label": rows[0]["label"], "n": [float(r["n"]) for r in rows],
            "wall_s": [float(r["wall_s"]) for r in rows], "error": [abs(float(r["error"])) for r in rows]}
