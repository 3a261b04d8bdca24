"""What bounds a step of the Eulerian viscous MOOD scheme: the kernels' times at one and two threads, what a
parallel loop costs to launch, and how much the step gains when the derivative pass streams half the bytes.

    python benchmarks/step_bounds.py [--steps 10] [--rounds 8]

For Taylor-Green dx = 1/100 and the 100 x 100 cavity, with bench_viscous_2d's three-stage settings:
- each numerics kernel's milliseconds a stage (cProfile over real steps, so each kernel runs on the data
  and with the arguments a step gives it), at one thread and at two, and the ratio: a kernel bound by
  memory bandwidth gains little from the second core, and one too small to pay for the launch loses.
  "Python" is the rest of the stage, the profiler's own cost (about a microsecond a call) included;
- the launch of an empty parallel loop, which every parallel kernel pays (numerics/__init__.py);
- whole steps with float32 copies of the MLS derivative weights against the float64 ones, the two
  integrators stepping in alternation: those weights (their bytes a particle are printed) are about half of
  what a stage streams from memory, so the ratio shows what cutting memory traffic can buy. Not the same
  bits: the largest relative difference of VU at the end is printed beside it.

Run it on a quiet machine and more than once: the shared machine's speed drifts by up to 2x within minutes,
which moves the absolute times but, the two sides being interleaved, less the ratios.
"""
from __future__ import annotations

import argparse
import cProfile
import importlib
import pstats
import statistics
import time
from pathlib import Path

import numba as nb
import numpy as np
from bench_viscous_2d import THREE_STAGE
from numba.core.dispatcher import Dispatcher

from sphale_cli.assemble import assemble
from sphale_cli.case import load_case

SCENES = {
    "taylor_green dx=1/100": "cases/taylor_green_re100.toml",
    "cavity 100x100": "cases/cavity_re100.toml",
}
WARM_UP = 3


def _is_kernel(path: str, name: str) -> bool:
    """Whether the profiled function is a compiled numerics kernel (a numba dispatcher, or the wrapper
    plane_tait puts around one), not Python of the integrator's."""
    if "/numerics/" not in path:
        return False
    module = importlib.import_module(f"sphale_cli.numerics.{Path(path).stem}")
    function = getattr(module, name, None)
    return isinstance(function, Dispatcher) or isinstance(getattr(function, "__wrapped__", None), Dispatcher)


@nb.njit(parallel=True)
def _empty_parallel_loop(out):
    for i in nb.prange(out.size):
        out[i] = 0.0


def _steps(integrator, state, case, count):
    seconds = []
    for _ in range(count):
        tick = time.perf_counter()
        state, _ = integrator.step(state, integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl))
        seconds.append(time.perf_counter() - tick)
    return state, statistics.median(seconds)


def kernel_times(case, threads: tuple[int, ...], steps: int, rounds: int):
    """Per thread count: the median over rounds of each numerics kernel's milliseconds a stage, and of the whole
    stage's ("stage"); also the median per-round ratio (one thread over two) of each, the particle count and
    the stages a step. The thread counts take turns within every round, on one integrator each."""
    sims = {t: assemble(case) for t in threads}
    states = {t: sims[t].initial for t in threads}
    samples = {t: [] for t in threads}
    for round_ in range(rounds + 1):
        for t in threads:
            nb.set_num_threads(t)
            integrator = sims[t].integrator
            if not round_:
                states[t], _ = _steps(integrator, states[t], case, WARM_UP)
                continue
            profile = cProfile.Profile()
            tick = time.perf_counter()
            profile.enable()
            states[t], _ = _steps(integrator, states[t], case, steps)
            profile.disable()
            stages = len(integrator.stages) * steps
            kernels = {"stage": (time.perf_counter() - tick) / stages * 1e3}
            for (path, _, name), (_, _, own, _, _) in pstats.Stats(profile).stats.items():
                if _is_kernel(path, name):
                    kernels[name] = kernels.get(name, 0.0) + own * 1e3 / stages
            samples[t].append(kernels)
    names = set().union(*(row.keys() for rows in samples.values() for row in rows))
    medians = {t: {k: statistics.median(row.get(k, 0.0) for row in samples[t]) for k in names} for t in threads}
    scaling = {}
    if len(threads) == 2:
        for k in names:
            pairs = [(one.get(k, 0.0), two.get(k, 0.0)) for one, two in zip(samples[1], samples[2])]
            scaling[k] = statistics.median(a / b for a, b in pairs if b > 0.0) if any(b for _, b in pairs) else 0.0
    return medians, scaling, sims[threads[0]].n_particles, len(sims[threads[0]].integrator.stages)


def launch_cost(threads: int, rounds: int = 2000) -> float:
    nb.set_num_threads(threads)
    out = np.zeros(threads)
    _empty_parallel_loop(out)
    tick = time.perf_counter()
    for _ in range(rounds):
        _empty_parallel_loop(out)
    return (time.perf_counter() - tick) / rounds * 1e6


def single_precision_weights(case, steps: int, rounds: int) -> tuple[float, float, float, float, float]:
    """Median ratio of whole steps (float32 derivative weights / float64), both medians, VU's difference and the
    float64 weights' bytes a particle."""
    sims = [assemble(case), assemble(case)]
    geometry = sims[1].integrator.fixed_geometry
    weights = [w for w in (geometry.grad_w, geometry.hess_w, geometry.viscous_hess_w) if w is not None]
    per_particle = sum(w.nbytes for w in weights) / sims[1].n_particles
    integrator = sims[1].integrator
    geometry.grad_w = geometry.grad_w.astype(np.float32)
    geometry.hess_w = geometry.hess_w.astype(np.float32)
    if geometry.viscous_hess_w is not None:
        geometry.viscous_hess_w = geometry.viscous_hess_w.astype(np.float32)
    # the fast path's derivative pass reads its weights from the fit's lists (fit_entries)
    fit_start, fit_index, fit_grad_w, fit_hess_w = integrator._fit_entries
    integrator._fit_entries = (fit_start, fit_index, fit_grad_w.astype(np.float32), fit_hess_w.astype(np.float32))
    states = [sim.initial for sim in sims]
    times = ([], [])
    for round_ in range(rounds + 1):
        for side, sim in enumerate(sims):
            states[side], median = _steps(sim.integrator, states[side], case, steps if round_ else WARM_UP)
            if round_:
                times[side].append(median)
    ratio = statistics.median(b / a for a, b in zip(*times))
    difference = float(np.abs(states[1].VU - states[0].VU).max() / np.abs(states[0].VU).max())
    return ratio, statistics.median(times[0]) * 1e3, statistics.median(times[1]) * 1e3, difference, per_particle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=10, help="steps a measurement")
    parser.add_argument("--rounds", type=int, default=8, help="alternating rounds of each comparison")
    args = parser.parse_args()
    most = nb.config.NUMBA_NUM_THREADS
    threads = (1, 2) if most >= 2 else (1,)
    print("empty parallel loop: " + ", ".join(f"{launch_cost(t):.1f} us at {t} thread(s)" for t in threads))
    for label, case_file in SCENES.items():
        case = load_case(case_file, THREE_STAGE)
        medians, scaling, n, stages = kernel_times(case, threads, args.steps, args.rounds)
        last = medians[threads[-1]]
        kernels = [k for k in last if k != "stage"]
        shown = sorted((k for k in kernels if last[k] >= 0.01 * last["stage"]), key=lambda k: -last[k])
        print(f"\n{label}: ms a stage at {' and '.join(map(str, threads))} thread(s)"
              + (", and one thread's time over two's (median of the rounds' ratios)" if scaling else ""))

        def row(name, values, ratio=None):
            cells = "  ".join(f"{values[t]:7.3f}" for t in threads)
            print(f"  {name:28} {cells}" + (f"  x{ratio:.2f}" if ratio else ""))

        for name in shown:
            row(name, {t: medians[t][name] for t in threads}, scaling.get(name))
        row("other kernels", {t: sum(medians[t][k] for k in kernels if k not in shown) for t in threads})
        row("Python", {t: medians[t]["stage"] - sum(medians[t][k] for k in kernels) for t in threads})
        row("stage", {t: medians[t]["stage"] for t in threads}, scaling.get("stage"))
        rates = ", ".join(f"{n / (stages * medians[t]['stage']) * 1e3:.2e}" for t in threads)
        print(f"  {stages}-stage step: {rates} particle-steps/s at {' and '.join(map(str, threads))} thread(s)")
        ratio, full, single, difference, per_particle = single_precision_weights(case, args.steps, args.rounds)
        print(f"  float32 derivative weights ({per_particle / 1e3:.1f} kB a particle in float64): whole steps "
              f"{ratio:.3f} of float64 ({single:.2f} against {full:.2f} ms, medians of {args.rounds} alternating "
              f"rounds); VU differs by {difference:.1e} (relative)")
    nb.set_num_threads(most)


if __name__ == "__main__":
    main()
