"""Whole-step time of this checkout against a git revision, the two stepping in turns, and whether both end in
the same bits.

    python benchmarks/paired_steps.py --base REV [--rounds 40] [--steps 3]

The shared machine's speed drifts by up to 2x within minutes, so a single timing compares nothing, and two
timings compare only what they share. Two long-lived processes, one on a worktree of REV and one on this checkout
(REV itself for an A/A run, --base HEAD on a clean tree, which shows the method's own spread), each build the
scenes of bench_viscous_2d (Taylor-Green dx = 1/100 and 1/50, the 100 x 100 cavity) with its three-stage
settings and take 4 warm-up steps. Then, scene by scene, they take turns: a round is a block of --steps steps in
one process, then the same in the other, the first of the two alternating from round to round; a waiting process
sleeps (its OpenMP threads wait passively), so the block in turn has the cores. Each round gives one ratio (this
checkout's block over REV's, a second or less apart), and the report is their median with the quartiles, and
whether the final VU and x of each scene hash the same in both.

An earlier version ran whole processes in turn, each scene's 25 steps 10 s or more from the other side's: an A/A
run of 6 such rounds gave medians of 0.95 to 1.045. This one's A/A medians were 0.976 to 1.010 at 40 rounds and
0.998 to 1.020 at 120: two processes of the same code differ by up to 2% by themselves, so ratios within 2% of 1
are noise (docs/performance.md).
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


def serve() -> None:
    """One side: build every scene and warm it up, then answer each request on stdin ("SCENE\\tSTEPS") with the
    seconds those steps took, and a final "hash SCENE" with the hash of the scene's state, as JSON lines."""
    from sphale_cli.assemble import assemble
    from sphale_cli.case import load_case
    runs = {}
    for name, (case_file, overrides) in SCENES.items():
        case = load_case(case_file, overrides + THREE_STAGE)
        sim = assemble(case)
        runs[name] = [case, sim.integrator, sim.initial]
        _advance(runs[name], WARM_UP)
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        command, name = line.rstrip("\n").split("\t")
        if command == "hash":
            state = runs[name][2]
            print(json.dumps({"hash": hashlib.sha1(state.VU.tobytes() + state.x.tobytes()).hexdigest()}), flush=True)
        else:
            tick = time.perf_counter()
            _advance(runs[name], int(command))
            print(json.dumps({"seconds": time.perf_counter() - tick}), flush=True)


def _advance(run: list, steps: int) -> None:
    case, integrator, state = run
    for _ in range(steps):
        state, _ = integrator.step(state, integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl))
    run[2] = state


class Side:
    """A serving process on one tree."""

    def __init__(self, tree: Path):
        env = dict(os.environ, PYTHONPATH=str(tree))
        self.process = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--serve"], cwd=tree, env=env,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self._read()  # built and warmed up

    def ask(self, command: str, scene: str) -> dict:
        self.process.stdin.write(f"{command}\t{scene}\n")
        self.process.stdin.flush()
        return self._read()

    def _read(self) -> dict:
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError(f"the serving process ended (exit {self.process.wait()})")
        return json.loads(line)

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def _quartiles(values: list[float]) -> tuple[float, float]:
    ordered = sorted(values)
    q = len(ordered) // 4
    return ordered[q], ordered[-1 - q]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--base", help="the git revision to compare against")
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--steps", type=int, default=3, help="steps a side takes in its turn")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        serve()
        return
    if not args.base:
        parser.error("--base REV is required")
    here = Path(__file__).resolve().parent.parent
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        base_tree = Path(scratch) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base_tree), args.base], cwd=here, check=True)
        try:
            base, this = Side(base_tree), Side(here)
            try:
                for name in SCENES:
                    ratios, base_seconds, this_seconds = [], [], []
                    for number in range(args.rounds):
                        turns = (base, this) if number % 2 == 0 else (this, base)
                        seconds = {side: side.ask(str(args.steps), name)["seconds"] / args.steps for side in turns}
                        base_seconds.append(seconds[base])
                        this_seconds.append(seconds[this])
                        ratios.append(seconds[this] / seconds[base])
                    same = base.ask("hash", name)["hash"] == this.ask("hash", name)["hash"]
                    rows.append((name, statistics.median(base_seconds), statistics.median(this_seconds),
                                 statistics.median(ratios), _quartiles(ratios), same))
                    print(f"{name} done", file=sys.stderr, flush=True)
            finally:
                base.close()
                this.close()
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=here, check=True)
    print(f"{'scene':24} {'base s/step':>12} {'this s/step':>12} {'ratio':>7} {'quartiles':>13}  same bits")
    for name, base_step, this_step, ratio, (low, high), same in rows:
        print(f"{name:24} {base_step:>12.5f} {this_step:>12.5f} {ratio:>7.3f} {low:>6.3f}-{high:<6.3f}  "
              f"{'yes' if same else 'no'}")
    print(f"{args.rounds} rounds of {args.steps} steps a side per scene, after {WARM_UP} warm-up steps; the ratio is "
          "the median of the rounds' (this checkout / base)")


if __name__ == "__main__":
    main()
