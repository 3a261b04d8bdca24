"""Steps and solve time to a steady state with plain time stepping and with reduced-rank extrapolation.

    python benchmarks/bench_steady_acceleration.py [--only couette|cavity_re100|cavity_re1000_30]

Each scene runs twice from the same start, `[time.steady_acceleration] kind = "none"` and `"rre"`,
to its own steady-state stop; the table gives steps, simulated time, solve seconds, the number of
jumps, and how far apart the two steady states are (max and RMS of the velocity difference, in
units of the largest speed). Step counts do not depend on the machine; solve seconds do.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from sphale_cli.assemble import assemble
from sphale_cli.case import case_to_toml, load_case
from sphale_cli.compare import load_run
from sphale_cli.driver import run_simulation

QUIET = ["output.every=1000.0", 'output.formats=["hdf5"]']
SCENES = {
    "couette": ("cases/ci/couette_re10.toml", ["time.end=40.0"], 'kind = "rre", rank = 2, start = 2.0'),
    "cavity_re100": ("cases/ci/cavity_re100.toml", [], 'kind = "rre"'),
    "cavity_re1000_30": ("cases/cavity_re1000.toml", ["particles.count=[30, 30]"], 'kind = "rre"'),
}


def run(case_file: str, overrides: list[str], acceleration: str, directory: Path):
    case = load_case(case_file, overrides + QUIET + [f"time.steady_acceleration = {{ {acceleration} }}"])
    result = run_simulation(assemble(case), directory, case_to_toml(case))
    return result.summary, load_run(result.run_dir).fields["velocity"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=sorted(SCENES), nargs="+", default=sorted(SCENES))
    args = parser.parse_args()
    header = (f"{'scene':18} {'mode':5} {'steps':>7} {'t_end':>8} {'solve s':>8} {'jumps':>5} "
              f"{'max |du|':>9} {'rms |du|':>9}")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only:
            case_file, overrides, acceleration = SCENES[name]
            plain, u_plain = run(case_file, overrides, 'kind = "none"', Path(tmp) / f"{name}_plain")
            fast, u_fast = run(case_file, overrides, acceleration, Path(tmp) / f"{name}_rre")
            scale = float(np.abs(u_plain).max())
            difference = np.abs(u_fast - u_plain) / scale
            apart = f" {difference.max():>9.2e} {np.sqrt(np.mean(difference ** 2)):>9.2e}"
            for mode, s, extra in (("plain", plain, ""), ("rre", fast, apart)):
                jumps = s["steady_acceleration"]["extrapolations"] if s["steady_acceleration"] else 0
                print(f"{name:18} {mode:5} {s['steps']:>7} {s['final_time']:>8.2f} {s['wall_seconds']['solve']:>8.1f} "
                      f"{jumps:>5}{extra}", flush=True)


if __name__ == "__main__":
    main()
