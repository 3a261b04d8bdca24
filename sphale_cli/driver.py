"""The run loop: time steps, output cadence, stability stop, interruption, timings.

Python decides when to write, report and stop; the compiled integrator does the
work. Progress goes to a ``Reporter`` (the CLI's is rich; tests use the silent one).
"""
from __future__ import annotations

import resource
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from . import __version__
from .assemble import Simulation
from .io import (LOG, RUN_H5, SUMMARY, Hdf5SnapshotWriter, RunLog, VtuSeriesWriter, prepare_run_directory,
                 write_summary)
from .numerics.integrate import Instability, ParticleState
from .steady import SteadyExtrapolator, SteadyForecast

EXIT_OK = 0
EXIT_UNSTABLE = 3
EXIT_MAX_STEPS = 4
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM, as shells report it


class Terminated(Exception):
    """SIGTERM (a batch scheduler's stop, or kill) arrived during the run."""


class _TerminationRequest:
    """Notes SIGTERM; the run loop stops at the end of the step under way. Raising from the handler itself
    is unsafe: the signal may land while a compiled kernel calls back into Python."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        self.requested = True


@contextmanager
def _sigterm_requests_a_stop():
    """While the run loop runs, SIGTERM asks it to stop, so the final snapshot is written as for Ctrl-C.
    Only the main thread may own signal handlers; elsewhere the default (immediate exit) stays."""
    request = _TerminationRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    previous = signal.signal(signal.SIGTERM, request)
    try:
        yield request
    finally:
        signal.signal(signal.SIGTERM, previous)


@dataclass
class Progress:
    step: int
    time: float
    end: float
    dt: float
    fallbacks: int
    wall: float
    change_rate: float | None = None   # the last steady window's velocity change rate (steady runs only)
    steady_time: float | None = None   # when that rate's decay reaches time.steady_tolerance (steady.py)


class Reporter(Protocol):
    def start(self, sim: Simulation, run_dir: Path) -> None: ...
    def progress(self, p: Progress) -> None: ...
    def finish(self, summary: dict) -> None: ...


class SilentReporter:
    def start(self, sim, run_dir):
        pass

    def progress(self, p):
        pass

    def finish(self, summary):
        pass


@dataclass
class RunResult:
    status: str
    exit_code: int
    message: str
    run_dir: Path
    summary: dict = field(default_factory=dict)


class _Snapshots:
    """Writes each snapshot to every requested format and counts the time spent."""

    def __init__(self, sim: Simulation, run_dir: Path, case_toml: str):
        formats = sim.case.output.formats
        self.sim = sim
        self.hdf5 = Hdf5SnapshotWriter(run_dir / RUN_H5, case_toml, __version__) if "hdf5" in formats else None
        self.vtu = VtuSeriesWriter(run_dir) if "vtu" in formats else None
        self.count = 0
        self.seconds = 0.0

    def write(self, state: ParticleState, order: np.ndarray, t: float, step: int) -> None:
        tick = time.perf_counter()
        fields = self.sim.fields(state, order)
        if self.hdf5 is not None:
            ghosts = self.sim.integrator.ghost_state(state) if self.sim.case.output.ghosts else None
            carried = self.sim.integrator.carried_state()  # for an exact resume ([initial] kind = "snapshot")
            self.hdf5.write(self.count, t, step, {**fields, **(ghosts or {}), **carried})
        if self.vtu is not None:
            data = {k: v for k, v in fields.items() if k != "position"}
            self.vtu.write(self.count, t, fields["position"], data)
        self.count += 1
        self.seconds += time.perf_counter() - tick

    def close(self):
        if self.hdf5 is not None:
            self.hdf5.close()


def _time_equal(a: float, b: float, scale: float) -> bool:
    return abs(a - b) <= 1e-12 * scale


def run_simulation(sim: Simulation, run_dir: str | Path, case_toml: str, *, overwrite: bool = False,
                   reporter: Reporter | None = None, setup_seconds: float = 0.0) -> RunResult:
    """Run the case to its end time; always leaves the last good state as the final snapshot."""
    reporter = reporter or SilentReporter()
    run_dir = prepare_run_directory(run_dir, overwrite)
    case = sim.case
    end, every = case.time.end, case.output.every
    integrator = sim.integrator
    state = sim.initial
    start_mass = float(state.VU[:, 0].sum())
    order = np.full(sim.n_particles, sim.mood.cascade[0], dtype=np.int8)
    snapshots = _Snapshots(sim, run_dir, case_toml)
    log = RunLog(run_dir / LOG)
    reporter.start(sim, run_dir)
    warmup = _compile_on_a_throwaway_step(integrator, state, case)

    t, step = sim.start_time, 0
    snapshots.write(state, order, t, step)
    if sim.start_note:
        log.record(step=step, time=t, event="start", message=sim.start_note)
    output_count = int(t // every) + 1 if every else 1
    next_output = min(output_count * every, end) if every else end
    mood = _MoodTally()
    watch = _SteadyWatch(case, sim.physics.dim, state, t)
    status, exit_code, message = "completed", EXIT_OK, f"reached t = {end:g}"
    solve_seconds = 0.0
    start_wall = time.perf_counter()
    with _sigterm_requests_a_stop() as termination:
        try:
            while not _time_equal(t, end, end) and t < end:
                if termination.requested:
                    raise Terminated
                if step >= case.time.max_steps:
                    status, exit_code = "max_steps", EXIT_MAX_STEPS
                    message = f"stopped at time.max_steps = {case.time.max_steps} (t = {t:.6g} of {end:g})"
                    break
                tick = time.perf_counter()
                dt = integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl)
                dt = min(dt, next_output - t, end - t)
                try:
                    if not np.isfinite(dt) or dt <= 0.0:
                        raise Instability(-1, f"time step {dt!r} is not positive and finite")
                    new_state, report = integrator.step(state, dt)
                except Instability as error:
                    status, exit_code = "unstable", EXIT_UNSTABLE
                    message = (f"unstable at step {step + 1}, t = {t + dt:.6g}: {error}; "
                               f"the last good state (step {step}, t = {t:.6g}) is the final snapshot")
                    log.record(step=step + 1, time=t + dt, dt=dt, event="unstable", particle=error.particle,
                               reason=error.reason)
                    break
                solve_seconds += time.perf_counter() - tick
                watch.accumulate(state, new_state, dt)
                state, order = new_state, report.order
                t += dt
                step += 1
                state, change = watch.close_window(state, t, step, integrator, log)
                mood.add(report)
                wall = time.perf_counter() - start_wall
                if step % case.output.log_every == 0:
                    log.record(step=step, time=t, dt=dt, fallbacks=report.fallbacks,
                               mood_iterations=report.mood_iterations, wall=wall, **watch.log_fields(change))
                if watch.steady(change, step, t, integrator, log):
                    status, message = "steady", (f"steady state at t = {t:.6g} (step {step}): velocity change rate "
                                                 f"{change:.3g} /s < time.steady_tolerance = {watch.tolerance:g}")
                    log.record(step=step, time=t, event="steady", velocity_change_rate=change)
                    reporter.progress(_progress(step, t, end, dt, report.fallbacks, wall, watch.forecast))
                    break
                if _time_equal(t, next_output, end) or t >= next_output:
                    t = next_output if _time_equal(t, next_output, end) else t
                    if not _time_equal(t, end, end):
                        snapshots.write(state, order, t, step)
                    output_count += 1
                    next_output = min(output_count * every, end) if every else end
                reporter.progress(_progress(step, t, end, dt, report.fallbacks, wall, watch.forecast))
        except KeyboardInterrupt:
            status, exit_code = "interrupted", EXIT_INTERRUPTED
            message = f"interrupted at step {step}, t = {t:.6g}; final snapshot written"
        except Terminated:
            status, exit_code = "terminated", EXIT_TERMINATED
            message = f"terminated (SIGTERM) at step {step}, t = {t:.6g}; final snapshot written"
        finally:
            if status == "completed" and watch.tolerance:
                # a run asked for a steady state that ends on its clock has none, and must say so
                message += watch.not_steady_note()
            snapshots.write(state, order, t, step)
            snapshots.close()
            log.record(step=step, time=t, event=status, message=message)
            log.close()

    wall_seconds = {
        "setup": setup_seconds,
        "compile": max(0.0, warmup - (solve_seconds / step if step else 0.0)),
        "solve": solve_seconds,
        "output": snapshots.seconds,
        "total": setup_seconds + warmup + time.perf_counter() - start_wall,
    }
    summary = _summary(sim, (status, exit_code, message), step, t, state, start_mass, wall_seconds, snapshots,
                       watch, mood)
    write_summary(run_dir / SUMMARY, summary)
    reporter.finish(summary)
    return RunResult(status, exit_code, message, run_dir, summary)


def _compile_on_a_throwaway_step(integrator, state: ParticleState, case) -> float:
    """Compile (or load from the cache) every kernel on a step whose result is dropped, so that the solve time is
    the solver's alone; its seconds."""
    tick = time.perf_counter()
    carried = integrator.carried_state()
    try:
        integrator.step(state.copy(), 1e-3 * integrator.stable_dt(state, case.time.cfl, case.time.viscous_cfl))
    except Instability:
        pass  # compiled all the same; the real first step reports it
    integrator.restore(carried)  # the throw-away step leaves no trace in the run
    seconds = time.perf_counter() - tick
    integrator.timer.reset()
    return seconds


@dataclass
class _MoodTally:
    """MOOD's fallbacks over the run, for the summary."""
    fallback_particle_steps: int = 0
    max_fallbacks_in_a_step: int = 0
    iterations: int = 0
    steps_with_fallback: int = 0

    def add(self, report) -> None:
        self.fallback_particle_steps += report.fallbacks
        self.max_fallbacks_in_a_step = max(self.max_fallbacks_in_a_step, report.fallbacks)
        self.iterations += report.mood_iterations
        self.steps_with_fallback += report.fallbacks > 0

    def summary(self, enabled: bool, particles: int, steps: int) -> dict:
        return {**asdict(self), "enabled": enabled,
                "mean_fallback_fraction": self.fallback_particle_steps / (particles * steps) if steps else 0.0}


class _SteadyWatch:
    """time.steady_tolerance's test: the velocity's change rate over each window of time.steady_window, the
    forecast of when it passes, reduced-rank extrapolation at each closed window (time.steady_acceleration), and
    the end of a preconditioned pseudo-time where the test first passes. Inert without a tolerance."""

    def __init__(self, case, dim: int, state: ParticleState, t: float):
        self.tolerance = case.time.steady_tolerance
        self.window = case.time.steady_window
        self.window_state, self.window_start = state, t
        self.forecast = SteadyForecast(self.tolerance) if self.tolerance else None
        self.acceleration = case.time.steady_acceleration
        self.extrapolator = (SteadyExtrapolator(self.acceleration.rank, self.acceleration.start,
                                                self.acceleration.stop_factor * self.tolerance, dim)
                             if self.acceleration.kind == "rre" else None)
        # the time integral of VU over the open window, which RRE extrapolates from
        self.window_sum = None if self.extrapolator is None else np.zeros_like(state.VU)
        self.last_change = None
        self.preconditioning_sound_speed = case.time.preconditioning.sound_speed
        self.preconditioning_ended = {"ended_at_step": None, "ended_at_time": None}  # where its pseudo-time ended

    def accumulate(self, state: ParticleState, new_state: ParticleState, dt: float) -> None:
        if self.extrapolator is not None and self.extrapolator.active:
            self.window_sum += (0.5 * dt) * (state.VU + new_state.VU)  # trapezoidal window average

    def close_window(self, state: ParticleState, t: float, step: int, integrator,
                     log: RunLog) -> tuple[ParticleState, float | None]:
        """Where a window ends at t: the state to go on from (the extrapolated one where a cycle completed) and
        the window's change rate; elsewhere the state and None."""
        if not self.tolerance or t - self.window_start < self.window * (1.0 - 1e-9):
            return state, None
        span = t - self.window_start
        change = _velocity_change_rate(self.window_state, state, span)
        self.last_change = change
        self.window_state, self.window_start = state, t
        self.forecast.add(t, change)
        if self.extrapolator is not None:
            average = self.window_sum / span
            self.window_sum.fill(0.0)
            jumped = _extrapolate(self.extrapolator, integrator, state, average, t, change, step, log)
            if jumped is not None:
                # the jump is no part of the relaxation the window and the forecast measure
                state = self.window_state = jumped
                self.forecast = SteadyForecast(self.tolerance)
        return state, change

    def log_fields(self, change: float | None) -> dict:
        if change is None:
            return {}
        fields = {"velocity_change_rate": change}
        if self.forecast.steady_time is not None:
            fields.update(steady_forecast_time=self.forecast.steady_time, steady_decay_rate=self.forecast.decay_rate)
        return fields

    def steady(self, change: float | None, step: int, t: float, integrator, log: RunLog) -> bool:
        """Whether a window that just closed with this change rate ends the run."""
        if change is None or change >= self.tolerance:
            return False
        if not integrator.end_preconditioning():
            return True
        # a preconditioned run can pass the test far from the steady state (30 x 30 Re 1000 at c' = 3: 7.6% of
        # the RMS speed away, docs/schemes.md): it passes only on a window of the rates as they are, so the state
        # it stops in is the scheme's own; the window just closed, so the next one opens here, and the forecast
        # starts anew on the unpreconditioned relaxation
        self.preconditioning_ended = {"ended_at_step": step, "ended_at_time": t}
        log.record(step=step, time=t, event="preconditioning_stopped", velocity_change_rate=change,
                   message=f"change rate {change:.3g} /s < time.steady_tolerance: the steady test "
                           "is repeated on a window of unpreconditioned steps")
        self.forecast = SteadyForecast(self.tolerance)
        return False

    def not_steady_note(self) -> str:
        rate = ("no steady window closed" if self.last_change is None
                else f"the last change rate {self.last_change:.3g} /s")
        return f"; not steady: {rate}, time.steady_tolerance = {self.tolerance:g}"

    def summary(self) -> dict:
        extrapolator = self.extrapolator
        return {
            "steady_acceleration": None if extrapolator is None else {
                "kind": self.acceleration.kind, "rank": self.acceleration.rank,
                "extrapolations": extrapolator.accepted, "rejected": extrapolator.rejected,
                "stopped": extrapolator.stop_reason},
            "preconditioning": None if self.preconditioning_sound_speed is None else {
                "sound_speed": self.preconditioning_sound_speed, **self.preconditioning_ended},
        }


def _summary(sim: Simulation, outcome: tuple[str, int, str], step: int, t: float, state: ParticleState,
             start_mass: float, wall_seconds: dict, snapshots: _Snapshots, watch: _SteadyWatch,
             mood: _MoodTally) -> dict:
    """summary.json: how the run ended, what it cost, and what it conserved."""
    case, integrator = sim.case, sim.integrator
    status, exit_code, message = outcome
    n = sim.n_particles
    solve_seconds = wall_seconds["solve"]
    final_mass = float(state.VU[:, 0].sum())
    return {
        "case": case.case.name,
        "sphale_version": __version__,
        "status": status,
        "exit_code": exit_code,
        "message": message,
        "dimension": sim.physics.dim,
        "particles": n,
        "steps": step,
        "final_time": t,
        "end_time": case.time.end,
        "snapshots": snapshots.count,
        "wall_seconds": wall_seconds,
        "solver_phase_seconds": dict(integrator.timer.seconds),
        "seconds_per_step": solve_seconds / step if step else None,
        "particle_steps_per_second": n * step / solve_seconds if solve_seconds > 0 else None,
        **watch.summary(),
        # closed domains and the Lagrangian frame conserve it to round-off (docs/schemes.md, "Closed pair weights"):
        # a change here is mass through a free side, or a defect
        "mass": {"start": start_mass, "final": final_mass, "relative_change": final_mass / start_mass - 1.0},
        "pair_weights": {"kind": case.scheme.pair_weights,
                         "closure": None if integrator.fixed_geometry is None else integrator.fixed_geometry.closure},
        "energy_guard": None if integrator.energy_guard is None else integrator.energy_guard.summary(step),
        "mood": mood.summary(sim.mood.enabled, n, step),
        "memory": {"peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                   "state_bytes_per_particle": _bytes_per_particle(state),
                   "geometry_bytes_per_particle": integrator.geometry_bytes(state) // n},
    }


def _extrapolate(extrapolator: SteadyExtrapolator, integrator, state: ParticleState, average: np.ndarray,
                 t: float, change: float, step: int, log: RunLog) -> ParticleState | None:
    """Offer the window's average state at a closed steady window; the extrapolated state if a cycle completed
    and the EOS admits it (logged either way), else None."""
    was_active = extrapolator.active
    limit = extrapolator.offer(t, average, state.V, change)
    if was_active and not extrapolator.active:
        log.record(step=step, time=t, event="extrapolation_stopped", message=extrapolator.stop_reason)
    if limit is None:
        return None
    jumped = ParticleState(state.x, state.V, limit)
    bad = integrator.first_inadmissible(jumped)
    if bad is not None:
        extrapolator.reject()
        log.record(step=step, time=t, event="extrapolation_rejected", particle=bad[0], reason=bad[1])
        return None
    gamma = extrapolator.last_coefficients
    log.record(step=step, time=t, event="extrapolated", velocity_change_rate=change,
               relative_jump=_velocity_change_rate(state, jumped, 1.0),
               coefficients=[float(g) for g in gamma])
    return jumped


def _progress(step, t, end, dt, fallbacks, wall, forecast: SteadyForecast | None) -> Progress:
    if forecast is None:
        return Progress(step, t, end, dt, fallbacks, wall)
    return Progress(step, t, end, dt, fallbacks, wall, forecast.rate, forecast.steady_time)


def _velocity_change_rate(old: ParticleState, new: ParticleState, dt: float) -> float:
    """||u_new - u_old|| / (||u_old|| dt), volume-weighted; inf while the fluid is at rest."""
    d = old.x.shape[1]
    u_old = old.VU[:, 1:1 + d] / old.VU[:, :1]
    u_new = new.VU[:, 1:1 + d] / new.VU[:, :1]
    norm = float(np.sqrt(np.sum(new.V[:, None] * u_old ** 2)))
    if norm == 0.0:
        return float("inf")
    return float(np.sqrt(np.sum(new.V[:, None] * (u_new - u_old) ** 2))) / (norm * dt)


def _bytes_per_particle(state: ParticleState) -> int:
    return int((state.x.nbytes + state.V.nbytes + state.VU.nbytes) / state.V.size)
