"""Rich progress bar for the driver's Reporter protocol (sim time, step, dt, MOOD fallbacks, ETA)."""
from __future__ import annotations

from rich.console import Console


class RichReporter:
    """Rich progress for the Reporter protocol of the driver."""

    def __init__(self, console: Console, quiet: bool = False):
        self.console = console
        self.quiet = quiet or not console.is_terminal
        self._progress = None

    def start(self, sim, run_dir):
        if self.quiet:
            return
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
        self._progress = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(),
            TextColumn("t = {task.fields[t]:.4g} s"), TextColumn("step {task.fields[step]}"),
            TextColumn("dt {task.fields[dt]:.3g}"), TextColumn("MOOD fallbacks {task.fields[fallbacks]}"),
            TimeRemainingColumn(), console=self.console)
        self._task = self._progress.add_task(sim.case.case.name, total=sim.case.time.end, t=0.0, step=0,
                                             dt=0.0, fallbacks=0)
        self._progress.start()

    def progress(self, p):
        if self._progress is not None:
            self._progress.update(self._task, completed=p.time, t=p.time, step=p.step, dt=p.dt,
                                  fallbacks=p.fallbacks)

    def finish(self, summary):
        if self._progress is not None:
            self._progress.stop()
