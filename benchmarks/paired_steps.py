"""Whole-step time of this checkout against a git revision, in alternating processes, and whether both end in
the same bits.

    python benchmarks/paired_steps.py --base REV [--rounds 6] [--steps 25]

The shared machine's speed drifts by up to 2x within minutes, so a single timing compares nothing. Each round
runs one process on a worktree of REV, then one on this checkout. Each process takes the scenes of
bench_viscous_2d (Taylor-Green dx = 1/100 and 1/50, the 100 x 100 cavity) with its three-stage settings: 4
warm-up steps, then the median of the next steps. The report is the median over the rounds of the pairwise
ratios (this checkout / REV), and whether the final VU and x of each scene hash the same in every process.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_viscous_2d import THREE_STAGE

SCENES = {
    "taylor_green dx=1/100": ("cases/taylor_green_re100.toml", []),
    "taylor_green dx=1/50": ("cases/taylor_green_re100.toml", ["particles.spacing=0.02"]),
    "cavity 100x100": ("cases/cavity_re100.toml", []),
}
WARM_UP = 4


def child(steps: int) -> None:
    """One process: every scene's median step time and the hash of its final state, as JSON on stdout."""
    from sphale_cli.assemble import assemble
    from sphale_cli.case import load_case
    out = {}
    for name, (case_file, overrides) in SCENES.items():
        case = load_case(case_file, overrides + THREE_STAGE)
        sim = assemble(case)
        integrator, state = sim.integrator, sim.initial
        seconds = []
        for step in range(WARM_UP + steps):
            tick = time.perf_counter()
            state, _ = integrator.step(state, integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl))
            if step >= WARM_UP:
                seconds.append(time.perf_counter() - tick)
        digest = hashlib.sha1(state.VU.tobytes() + state.x.tobytes()).hexdigest()
        out[name] = {"per_step": statistics.median(seconds), "state": digest}
    print(json.dumps(out))


def run(tree: Path, steps: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", "--steps", str(steps)],
                          cwd=tree, env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--base", help="the git revision to compare against")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--steps", type=int, default=25)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.steps)
        return
    if not args.base:
        parser.error("--base REV is required")
    here = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as scratch:
        base_tree = Path(scratch) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base_tree), args.base], cwd=here, check=True)
        try:
            rounds = []
            for number in range(1, args.rounds + 1):
                rounds.append((run(base_tree, args.steps), run(here, args.steps)))
                print(f"round {number} of {args.rounds} done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=here, check=True)
    print(f"{'scene':24} {'base s/step':>12} {'this s/step':>12} {'ratio':>7}  same bits")
    for name in SCENES:
        base = [b[name]["per_step"] for b, _ in rounds]
        this = [t[name]["per_step"] for _, t in rounds]
        ratio = statistics.median(t / b for b, t in zip(base, this))
        same = len({r[name]["state"] for pair in rounds for r in pair}) == 1
        print(f"{name:24} {statistics.median(base):>12.5f} {statistics.median(this):>12.5f} {ratio:>7.3f}  "
              f"{'yes' if same else 'no'}")
    print(f"medians over {args.rounds} rounds of {args.steps} steps each, after {WARM_UP} warm-up steps")


if __name__ == "__main__":
    main()
