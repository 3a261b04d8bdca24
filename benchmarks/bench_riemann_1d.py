"""Particle-steps per second on the 1D Riemann problems, both frames and both orders.

    python benchmarks/bench_riemann_1d.py [--scale 1 10] [--repeat 3]

--scale multiplies the shipped particle count (the end time is kept, so steps grow
with it). Compile time is reported apart: the first run of a process fills the
Numba cache, every timed run after it is solve time only. Figures are medians over
--repeat runs; compare them only within one invocation (shared machines are noisy).
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.driver import run_simulation

CASES = {
    "R1": "cases/riemann_r1.toml",
    "R2": "cases/riemann_r2.toml",
}


def run_once(case_file: str, overrides: list[str], workdir: Path) -> dict:
    case = load_case(case_file, overrides + ["output.formats=[\"hdf5\"]"])
    result = run_simulation(assemble(case), workdir / "run", case_to_toml(case), overwrite=True)
    return result.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scale", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    header = (f"{'case':4} {'frame':10} {'order':>5} {'N':>6} {'steps':>6} {'s/step':>10} "
              f"{'particle-steps/s':>17} {'compile s':>9} {'fallback %':>10} {'peak MiB':>8}")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        for name, case_file in CASES.items():
            base = load_case(case_file)
            for scale in args.scale:
                count = base.particles.counts()[0] * scale
                for frame in ("lagrangian", "eulerian"):
                    for order in (1, 3):
                        overrides = [f"frame.kind={frame}", f"scheme.order={order}", f"particles.count={count}"]
                        first = run_once(case_file, overrides, workdir)
                        runs = [run_once(case_file, overrides, workdir) for _ in range(args.repeat)]
                        per_step = statistics.median(r["seconds_per_step"] for r in runs)
                        rate = statistics.median(r["particle_steps_per_second"] for r in runs)
                        print(f"{name:4} {frame:10} {order:>5} {count:>6} {runs[0]['steps']:>6} {per_step:>10.3e} "
                              f"{rate:>17.3e} {first['wall_seconds']['compile']:>9.2f} "
                              f"{100 * runs[0]['mood']['mean_fallback_fraction']:>10.2f} "
                              f"{runs[-1]['memory']['peak_rss_mib']:>8.0f}")


if __name__ == "__main__":
    main()
