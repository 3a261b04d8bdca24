"""The two SSP Runge-Kutta integrators side by side: work (steps, rate evaluations, solve time) and error.

    python benchmarks/bench_integrators.py [--only SCENE ...] [--threads N] [--equal-cost] [--set KEY=VALUE ...]

Each scene runs with `time.integrator = "ssprk3"` at its Courant number and with `"ssprk43"` at twice it (the
ratio of their SSP coefficients), and again with `"ssprk43"` at 4/3 of it (the same evaluations per unit of
simulated time as ssprk3) where `--equal-cost` is given. The table gives steps, rate evaluations (steps x
stages, which do not depend on the machine), simulated time, solve seconds and the scene's error norms from
`sphale compare`, and the mean share of particles MOOD put below the top order. The steady scenes stop on their
own steady test, so their simulated time is an outcome too. `--set` overrides every run of every scene, e.g.
`--set mood.nad_bounds='"stage_and_step"'`.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numba
from quiet_runs import run_quietly

from sphale_cli.compare import compare_run, load_run
from sphale_cli.convergence import flatten_errors
from sphale_cli.numerics.integrate import INTEGRATORS

BLAST_NORMS = ["density.L1", "density.overshoot", "density.radial_scatter.rms"]
# scene: (case, overrides, ssprk3's Courant number, the error norms shown)
SCENES = {
    "cavity_re100_30": ("cases/ci/cavity_re100.toml", [], 0.8, ["u_centreline.rms", "v_centreline.rms"]),
    # the case's pseudo-time stepping without its preconditioning, whose step the flow caps, not the integrator
    "cavity_re1000_30": ("cases/cavity_re1000.toml", ["particles.count=[30, 30]", "time.preconditioning={}"], 1.0,
                         ["u_centreline.rms", "v_centreline.rms"]),
    # MOOD on at four particles per half wavelength: ssprk43 at twice the step trips the NAD (docs/schemes.md)
    "taylor_green_re100_dx25": ("cases/taylor_green_re100.toml", ["particles.spacing=0.04", "time.end=1.0"], 0.4,
                                ["kinetic_energy.final", "velocity.L2", "pressure.L2"]),
    "taylor_green_re100_dx50": ("cases/taylor_green_re100.toml", ["particles.spacing=0.02", "time.end=1.0"], 0.4,
                                ["kinetic_energy.final", "velocity.L2", "pressure.L2"]),
    "riemann_r1": ("cases/riemann_r1.toml", [], 0.4, ["density.L1", "velocity.L1", "velocity.overshoot"]),
    "riemann_r1_eulerian": ("cases/riemann_r1_eulerian.toml", [], 0.4,
                            ["density.L1", "velocity.L1", "velocity.overshoot"]),
    "riemann_r2": ("cases/riemann_r2.toml", [], 0.4, ["pressure.L1", "density.overshoot", "velocity.overshoot"]),
    "blast_radial_ci": ("cases/ci/blast_radial.toml", [], 0.4, BLAST_NORMS),
    "blast_random_ci": ("cases/ci/blast_random.toml", [], 0.4, BLAST_NORMS),
    "poiseuille_re10_ci": ("cases/ci/poiseuille_re10.toml", [], 0.4, ["velocity.Linf"]),
    "couette_re10_ci": ("cases/ci/couette_re10.toml", [], 0.4, ["velocity.Linf"]),
}


def run(case_file: str, overrides: list[str], directory: Path):
    result = run_quietly(case_file, overrides, directory)
    report = compare_run(load_run(result.run_dir))
    return result.summary, flatten_errors(report["errors"]), report.get("mood", {}).get("mean_fallback_fraction")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=sorted(SCENES), nargs="+", default=list(SCENES))
    parser.add_argument("--threads", type=int, default=None, help="Numba threads (default: all)")
    parser.add_argument("--equal-cost", action="store_true", help="also ssprk43 at 4/3 of ssprk3's CFL")
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="a case override for every run (repeatable)")
    args = parser.parse_args()
    if args.threads:
        numba.set_num_threads(args.threads)
    header = (f"{'scene':24} {'integrator':10} {'cfl':>6} {'steps':>7} {'evals':>7} {'t_end':>9} {'solve s':>8} "
              f"{'mood':>6}  errors")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only:
            case_file, overrides, cfl, norms = SCENES[name]
            variants = [("ssprk3", cfl), ("ssprk43", 2.0 * cfl)]
            if args.equal_cost:
                variants.append(("ssprk43", 4.0 / 3.0 * cfl))
            for integrator, courant in variants:
                settings = overrides + args.settings + [f'time.integrator="{integrator}"', f"time.cfl={courant!r}"]
                directory = Path(tmp) / f"{name}_{integrator}_{courant:g}"
                summary, errors, fallbacks = run(case_file, settings, directory)
                evaluations = summary["steps"] * len(INTEGRATORS[integrator])
                mood = "-" if fallbacks is None else f"{fallbacks:.1%}"
                shown = "  ".join(f"{norm} {errors.get(norm, float('nan')):.4e}" for norm in norms)
                print(f"{name:24} {integrator:10} {courant:>6.3g} {summary['steps']:>7} {evaluations:>7} "
                      f"{summary['final_time']:>9.4g} {summary['wall_seconds']['solve']:>8.1f} {mood:>6}  {shown}",
                      flush=True)


if __name__ == "__main__":
    main()
