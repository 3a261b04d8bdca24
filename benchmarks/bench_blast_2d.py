"""2D blast: particle-steps per second per layout and frame, with solver phases apart.

    python benchmarks/bench_blast_2d.py [--steps 5] [--spacing-scale 1.0] [--layouts radial delaunay random]

Runs a fixed number of full SSP-RK3 steps from the initial state of the shipped blast
cases (after one warm-up step that loads the compiled kernels) and prints, per layout
and frame: particles, seconds per step, particle-steps per second, and the seconds
spent in neighbour search, MLS operator construction, MLS derivatives, fluxes, MOOD
detection and MOOD recomputation. The Eulerian frame builds neighbours and MLS
operators once (at set-up, reported apart): its step has neither phase.
"""
from __future__ import annotations

import argparse
import resource
import time

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case

PHASES = ("neighbours", "mls_operators", "mls_derivatives", "fluxes", "mood_detect", "mood_recompute")


def measure(layout: str, frame: str, steps: int, spacing_scale: float) -> dict:
    base = load_case(f"cases/blast_{layout}.toml")
    spacing = base.particles.spacing * spacing_scale
    case = load_case(f"cases/blast_{layout}.toml", [f"frame.kind={frame}", f"particles.spacing={spacing}"])
    tick = time.perf_counter()
    sim = assemble(case)
    setup = time.perf_counter() - tick
    integrator = sim.integrator
    state = sim.initial
    dt = integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl)
    integrator.step(state.copy(), dt)  # warm-up: compile or load from cache
    integrator.timer.reset()
    tick = time.perf_counter()
    for _ in range(steps):
        dt = integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl)
        state, _ = integrator.step(state, dt)
    seconds = time.perf_counter() - tick
    return {"layout": layout, "frame": frame, "n": sim.n_particles, "setup": setup, "per_step": seconds / steps,
            "rate": sim.n_particles * steps / seconds, "phases": dict(integrator.timer.seconds),
            "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--spacing-scale", type=float, default=1.0, help="multiply the shipped spacing (2 = 4x fewer particles)")
    parser.add_argument("--layouts", nargs="+", default=["radial", "delaunay", "random"])
    args = parser.parse_args()
    header = (f"{'layout':9} {'frame':10} {'N':>7} {'setup s':>8} {'s/step':>8} {'p-steps/s':>10} "
              + " ".join(f"{p[:12]:>12}" for p in PHASES) + f" {'peak MiB':>8}")
    print(header)
    print("-" * len(header))
    for layout in args.layouts:
        for frame in ("eulerian", "lagrangian"):
            r = measure(layout, frame, args.steps, args.spacing_scale)
            per_step = {p: r["phases"].get(p, 0.0) / args.steps for p in PHASES}
            print(f"{r['layout']:9} {r['frame']:10} {r['n']:>7} {r['setup']:>8.2f} {r['per_step']:>8.3f} "
                  f"{r['rate']:>10.3e} " + " ".join(f"{per_step[p]:>12.4f}" for p in PHASES) + f" {r['rss']:>8.0f}")
    print("phase columns: seconds per step")


if __name__ == "__main__":
    main()
