"""Steps and solve time to a steady state with plain time stepping, with reduced-rank extrapolation, with
both extrapolation and residual smoothing, and with all that and low-Mach preconditioning.

    python benchmarks/bench_steady_acceleration.py [--only couette|cavity_re100|cavity_re1000_30]
        [--rre KEY=VALUE ...] [--smoothing EPS] [--smoothing-cfl FACTOR]
        [--preconditioning C] [--preconditioning-cfl FACTOR]

Each scene runs twice from the same start, `[time.steady_acceleration] kind = "none"` and `"rre"`, to its own
steady-state stop. A third run, the reference, goes on from the plain run's end to a tolerance 1000 times
tighter, so that both stops are judged against the steady state itself: a run that stops on the steady test
is off it by about the tolerance over the slowest decay rate, and two runs that stop alike along the same slow
mode can agree with each other far better than either agrees with it. The table gives steps, simulated time,
solve seconds, the number of jumps, and each stop's distance from the reference (max and RMS of the velocity
difference, in units of the largest speed). `--rre rank=8 --rre stop_factor=1.0` overrides the scene's
settings. The third mode, rre+smooth, adds `[time.residual_smoothing] coefficient = EPS` (2 by default) with
MOOD off and the step FACTOR (2 by default) times the scene's CFL. The fourth, +precond, adds
`[time.preconditioning] sound_speed = C` (0.4 eos.c0 by default) to the third at FACTOR (0.75 by default) times its
CFL (Eulerian Tait scenes). Step counts do not depend on the machine; solve seconds do.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from quiet_runs import run_quietly

from sphale_cli.case import load_case
from sphale_cli.compare import load_run

SCENES = {
    "couette": ("cases/ci/couette_re10.toml", ["time.end=40.0"], {"rank": "2", "start": "2.0"}),
    "cavity_re100": ("cases/ci/cavity_re100.toml", [], {}),
    # the measurements in docs/schemes.md were made with ssprk3 at CFL 0.8, before the case moved to ssprk43, and
    # without the case's preconditioning (the +precond mode adds it back)
    "cavity_re1000_30": ("cases/cavity_re1000.toml",
                         ["particles.count=[30, 30]", "time.cfl=0.8", 'time.integrator="ssprk3"',
                          "time.preconditioning={}"], {}),
}
REFERENCE_TIGHTENING = 1e-3


def acceleration(options: dict[str, str]) -> str:
    return "time.steady_acceleration = { " + ", ".join(f"{k} = {v}" for k, v in options.items()) + " }"


def run(case_file: str, overrides: list[str], directory: Path):
    result = run_quietly(case_file, overrides, directory)
    return result.summary, load_run(result.run_dir).fields["velocity"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=sorted(SCENES), nargs="+", default=sorted(SCENES))
    parser.add_argument("--rre", action="append", default=[], metavar="KEY=VALUE",
                        help="an RRE setting (TOML value) for every scene, e.g. rank=8")
    parser.add_argument("--smoothing", type=float, default=2.0, metavar="EPS",
                        help="time.residual_smoothing.coefficient of the rre+smooth runs (0: leave them out)")
    parser.add_argument("--smoothing-cfl", type=float, default=2.0, metavar="FACTOR",
                        help="their CFL over the scene's")
    parser.add_argument("--preconditioning", type=float, default=0.4, metavar="C",
                        help="time.preconditioning.sound_speed of the +precond runs over eos.c0 (0: leave them out)")
    parser.add_argument("--preconditioning-cfl", type=float, default=0.75, metavar="FACTOR",
                        help="their CFL over the rre+smooth runs'")
    args = parser.parse_args()
    extra = dict(item.split("=", 1) for item in args.rre)
    header = (f"{'scene':18} {'mode':10} {'steps':>7} {'t_end':>8} {'solve s':>8} {'jumps':>5} "
              f"{'max |du|':>9} {'rms |du|':>9}")
    print(f"|du|: velocity distance from the reference, a run on from the plain stop to {REFERENCE_TIGHTENING:g} x "
          "the tolerance")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only:
            case_file, overrides, options = SCENES[name]
            rre = acceleration({"kind": '"rre"', **options, **extra})
            scene = load_case(case_file, overrides)
            tolerance = scene.time.steady_tolerance
            plain_dir = Path(tmp) / f"{name}_plain"
            plain, u_plain = run(case_file, overrides + [acceleration({"kind": '"none"'})], plain_dir)
            fast, u_fast = run(case_file, overrides + [rre], Path(tmp) / f"{name}_rre")
            runs = [("plain", plain, u_plain), ("rre", fast, u_fast)]
            if args.smoothing > 0.0:
                cfl = scene.time.cfl * args.smoothing_cfl
                smoothing = [rre, "mood.enabled = false", f"time.residual_smoothing.coefficient = {args.smoothing!r}"]
                smoothed, u_smoothed = run(case_file, overrides + smoothing + [f"time.cfl = {cfl!r}"],
                                           Path(tmp) / f"{name}_smoothed")
                runs.append(("rre+smooth", smoothed, u_smoothed))
                if args.preconditioning > 0.0 and scene.eos.kind == "tait" and scene.frame.kind == "eulerian":
                    preconditioned, u_preconditioned = run(case_file, overrides + smoothing + [
                        f"time.cfl = {cfl * args.preconditioning_cfl!r}",
                        f"time.preconditioning.sound_speed = {args.preconditioning * scene.eos.c0!r}"],
                        Path(tmp) / f"{name}_preconditioned")
                    runs.append(("+precond", preconditioned, u_preconditioned))
            reference, u_reference = run(case_file, overrides + [
                rre, f"time.steady_tolerance = {tolerance * REFERENCE_TIGHTENING!r}", "time.end = 1e6",
                f'initial = {{ kind = "snapshot", run = "{plain_dir.as_posix()}", mode = "resume" }}'],
                Path(tmp) / f"{name}_reference")
            scale = float(np.abs(u_reference).max())
            for mode, s, u in runs + [("reference", reference, None)]:
                jumps = s["steady_acceleration"]["extrapolations"] if s["steady_acceleration"] else 0
                apart = ""
                if u is not None:
                    difference = np.abs(u - u_reference) / scale
                    apart = f" {difference.max():>9.2e} {np.sqrt(np.mean(difference ** 2)):>9.2e}"
                print(f"{name:18} {mode:10} {s['steps']:>7} {s['final_time']:>8.2f} "
                      f"{s['wall_seconds']['solve']:>8.1f} {jumps:>5}{apart}", flush=True)


if __name__ == "__main__":
    main()
