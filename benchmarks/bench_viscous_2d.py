"""Eulerian viscous MOOD scheme: particle-steps per second on Taylor-Green and the cavity.

    python benchmarks/bench_viscous_2d.py [--steps 50]

Full SSP-RK3 steps from the initial state after one warm-up step (compiled kernels
loaded), with the solver phases apart, for:
- Taylor-Green Re 100 at dx = 1/50 and 1/100, and the same scene inviscid (viscosity 0),
  which computes no viscous term at all: the `viscous` column shows the saving; at 1/50
  also with the paper's scheme (Rusanov, eq. 9), to show what the quartic-Hessian viscous
  operator and the low-Mach flux cost;
- the lid-driven cavity Re 100 at 50 x 50 and 100 x 100 (walls: ghost refresh included), and at
  100 x 100 also with MOOD on (at nad_absolute = 1e-2, as the Re 400 and Re 1000 cases ship), with the
  generic kernels in place of the 2D Tait fast path (numerics/plane_tait.py, bit-identical), to show what
  the fast path saves, and with low-Mach preconditioning, to show what a step of it costs. On the fast
  path the Hessian viscous operator's velocity Hessian is formed in the derivative pass and its rows in
  the rates pass, so their cost sits in the mls_derivatives and fluxes columns, and the viscous column
  reads zero (the paper's operator, eq. 9, keeps its own pass and column).
"""
from __future__ import annotations

import argparse
import resource
import time

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case

PHASES = ("mls_derivatives", "viscous", "fluxes", "mood_detect", "mood_recompute")
# the figures are per full three-stage step (the measure), whatever integrator a case ships with, and
# without the residual smoothing of the steady cavities (a pseudo-time device: its larger step is not counted)
THREE_STAGE = ['time.integrator="ssprk3"', "time.cfl=0.4", 'mood.nad_bounds="stage"',
               "time.residual_smoothing.coefficient=0.0"]
# the paper's kernel, beta = 2, with the MLS weight equal to it (support 4): the shipped 100 x 100 cavity is at beta 1.5
PAPER_SCHEME = ['scheme.flux="rusanov"', 'scheme.viscous_operator="paper"', "scheme.beta=2.0", "scheme.mls_support=4.0"]
RUNS = [
    ("taylor_green Re100 dx=1/50", "cases/taylor_green_re100.toml", ["particles.spacing=0.02"]),
    ("  same, the paper's scheme", "cases/taylor_green_re100.toml", ["particles.spacing=0.02"] + PAPER_SCHEME),
    ("  same, inviscid", "cases/taylor_green_re100.toml",
     ["particles.spacing=0.02", "fluid.viscosity=0.0", 'reference = { kind = "none" }']),
    ("taylor_green Re100 dx=1/100", "cases/taylor_green_re100.toml", []),
    ("  same, inviscid", "cases/taylor_green_re100.toml", ["fluid.viscosity=0.0", 'reference = { kind = "none" }']),
    ("cavity Re100 50x50", "cases/cavity_re100.toml", ["particles.count=[50, 50]"]),
    ("  same, the paper's scheme", "cases/cavity_re100.toml",
     ["particles.count=[50, 50]", 'scheme.wall_extrapolation="linear"', "mood.enabled=true",
      "mood.nad_absolute=1e-4"] + PAPER_SCHEME),
    ("cavity Re100 100x100", "cases/cavity_re100.toml", []),
    # MOOD as the Re 400 and Re 1000 cavities ship it: the lid corners fall back in these first steps from rest
    ("  same, MOOD on (nad 1e-2)", "cases/cavity_re100.toml", ["mood.enabled=true"]),
    ("  same, generic kernels", "cases/cavity_re100.toml", [], False),
    # one pass over the rates a stage (numerics/preconditioning.py); the longer step it allows is not counted here
    ("  same, preconditioned c'=4", "cases/cavity_re100.toml", ["time.preconditioning.sound_speed=4.0"]),
]


def measure(case_file: str, overrides: list[str], steps: int, fast_path: bool = True) -> dict:
    case = load_case(case_file, overrides + THREE_STAGE)
    sim = assemble(case)
    integrator, state = sim.integrator, sim.initial
    integrator.plane_tait = integrator.plane_tait and fast_path
    integrator.step(state.copy(), integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl))
    integrator.timer.reset()
    tick = time.perf_counter()
    for _ in range(steps):
        state, _ = integrator.step(state, integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl))
    seconds = time.perf_counter() - tick
    return {"n": sim.n_particles, "per_step": seconds / steps, "rate": sim.n_particles * steps / seconds,
            "phases": {p: integrator.timer.seconds.get(p, 0.0) / steps for p in PHASES}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=50)
    args = parser.parse_args()
    header = f"{'run':30} {'N':>6} {'s/step':>8} {'p-steps/s':>10} " + " ".join(f"{p[:13]:>13}" for p in PHASES)
    print(header)
    print("-" * len(header))
    for label, case_file, overrides, *fast_path in RUNS:
        r = measure(case_file, overrides, args.steps, *fast_path)
        print(f"{label:30} {r['n']:>6} {r['per_step']:>8.4f} {r['rate']:>10.3e} "
              + " ".join(f"{r['phases'][p]:>13.5f}" for p in PHASES), flush=True)
    print(f"phase columns: seconds per step; peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
