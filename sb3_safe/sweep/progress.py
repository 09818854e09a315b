"""Live progress of runs, read from their folders: ``started.json`` (env steps done, rewritten after every rollout,
and the phase) while a run trains, ``result.json`` once it finished.

:class:`RunProgress` draws a rich progress bar per run (``sb3-safe run``: both runs; ``sb3-safe benchmark``: the
runs in flight) and, for a benchmark, one bar of all the runs' env steps with the estimated time left. Where the
output is not a terminal (a log file) it prints a progress line every ``log_every`` seconds instead.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from sb3_safe.sweep.runner import RESULT_FILE, STARTED_FILE


def run_budget(spec: dict[str, Any]) -> int:
    """The env steps a run takes: SB3 learns whole rollouts, so ``n_timesteps`` rounded up to one (``n_steps ×
    n_envs``; a config without ``n_steps`` is taken as given)."""
    hyperparams = spec["hyperparams"]
    total = int(hyperparams["n_timesteps"])
    if "n_steps" not in hyperparams:
        return total
    rollout = int(hyperparams["n_steps"]) * int(hyperparams.get("n_envs", 1))
    return int(math.ceil(total / rollout) * rollout)


def format_duration(seconds: float) -> str:
    """``42 s``, ``12 min``, ``3 h 05 min``, ``2 d 04 h``."""
    if not math.isfinite(seconds):
        return "unknown"
    seconds = max(seconds, 0.0)
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes = seconds / 60
    if minutes < 90:
        return f"{minutes:.0f} min"
    hours, minutes = divmod(round(minutes), 60)
    if hours < 48:
        return f"{hours} h {minutes:02d} min"
    days, hours = divmod(hours, 24)
    return f"{days} d {hours:02d} h"


def read_run_state(run_dir: str | Path) -> tuple[str, int]:
    """``("done", steps)``, ``("training" | "evaluating", steps done)`` or ``("pending", 0)`` of a run folder."""
    run_dir = Path(run_dir)
    for name, default_phase in ((RESULT_FILE, "done"), (STARTED_FILE, "training")):
        try:
            data = json.loads((run_dir / name).read_text())
        except (OSError, ValueError):
            continue
        if name == RESULT_FILE:
            return "done", int(data.get("n_timesteps", 0))
        return str(data.get("phase", default_phase)), int(data.get("num_timesteps", 0))
    return "pending", 0


class RunProgress:
    """Progress bars (or log lines) of ``specs``, polled from their run folders by a background thread.

    :param specs: run dicts of :func:`~sb3_safe.sweep.run_one` (``run_dir``, ``hyperparams``)
    :param labels: the bar label of each run (default: ``"<env> <label> seed <s>"``)
    :param every_run: a bar for every run from the start (``sb3-safe run``); otherwise bars for the runs in flight
        only, and a bar of all runs' env steps with the estimated time left (``sb3-safe benchmark``)
    :param console: the rich console to draw on (default: stdout's)
    :param poll: seconds between two reads of the run folders
    :param log_every: seconds between two progress lines when the console is not a terminal
    """

    def __init__(
        self,
        specs: Sequence[dict[str, Any]],
        labels: Sequence[str] | None = None,
        every_run: bool = False,
        console: Any = None,
        poll: float = 0.5,
        log_every: float = 300.0,
    ):

        self.specs = list(specs)
        self.labels = list(labels) if labels is not None else [self._default_label(s) for s in self.specs]
        self.budgets = [run_budget(spec) for spec in self.specs]
        self.every_run = every_run
        self.console = console if console is not None else Console()
        self.poll = poll
        self.log_every = log_every
        # 78 characters with a 28-character label (UnconstrainedPPO (reference)): an 80-column terminal shows it whole
        width = min(max((len(label) for label in self.labels), default=10), 28)
        digits = len(f"{max(self.budgets, default=0):,}")
        self.progress = Progress(
            TextColumn(f"{{task.description:<{width}.{width}}}"),
            BarColumn(bar_width=10),
            TextColumn(f"{{task.completed:>{digits},.0f}}/{{task.total:<{digits},.0f}}"),
            TextColumn("eta"),
            TimeRemainingColumn(elapsed_when_finished=True),
            TextColumn("{task.fields[phase]}"),
            console=self.console,
        )
        self.tasks: dict[int, Any] = {}
        self.overall: Any = None
        self.states: list[tuple[str, int]] = [("pending", 0)] * len(self.specs)
        self._start_time = time.time()
        self._start_steps = 0
        self._last_log = self._start_time
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    @staticmethod
    def _default_label(spec: dict[str, Any]) -> str:
        return f"{spec.get('env')} {spec.get('label') or spec.get('override') or spec.get('algo')} seed {spec.get('seed')}"

    # -- figures ----------------------------------------------------------------------------------------------------
    def steps_done(self) -> int:
        """Env steps of all runs so far (a finished run counts its whole budget)."""
        return sum(
            budget if state == "done" else min(steps, budget)
            for (state, steps), budget in zip(self.states, self.budgets, strict=True)
        )

    def eta_seconds(self) -> float:
        """Seconds left at the rate (env steps per second of wall time) of this session so far; inf before any step."""
        done = self.steps_done() - self._start_steps
        elapsed = time.time() - self._start_time
        if done <= 0 or elapsed <= 0:
            return math.inf
        return (sum(self.budgets) - self.steps_done()) / (done / elapsed)

    def summary(self) -> str:
        """``12/140 runs finished, 3,400,000/42,000,000 env steps (8 %), about 5 h 10 min left``."""
        finished = sum(state == "done" for state, _ in self.states)
        total, done = sum(self.budgets), self.steps_done()
        share = 100.0 * done / total if total else 100.0
        left = "" if finished == len(self.specs) else f", about {format_duration(self.eta_seconds())} left"
        return f"{finished}/{len(self.specs)} runs finished, {done:,}/{total:,} env steps ({share:.0f} %){left}"

    # -- drawing ----------------------------------------------------------------------------------------------------
    def update(self) -> None:
        """Read every run folder and move the bars (called by the thread; once more on exit)."""
        self.states = [read_run_state(spec["run_dir"]) for spec in self.specs]
        for index, ((state, steps), budget) in enumerate(zip(self.states, self.budgets, strict=True)):
            shown = index in self.tasks
            if not shown and (self.every_run or state in ("training", "evaluating")):
                self.tasks[index] = self.progress.add_task(self.labels[index], total=budget, phase=state)
            if index not in self.tasks:
                continue
            task = self.tasks[index]
            if state == "done" and not self.every_run:
                self.progress.remove_task(task)
                del self.tasks[index]
                continue
            completed = budget if state == "done" else min(steps, budget)
            self.progress.update(task, completed=completed, phase=state)
        if self.overall is not None:
            self.progress.update(self.overall, completed=self.steps_done())

    def print(self, text: str) -> None:
        """Print a line (above the live bars when there are any)."""
        self.console.print(text, highlight=False, markup=False, soft_wrap=True)

    def _loop(self) -> None:
        while not self._stop.wait(self.poll):
            self.update()
            if not self.console.is_terminal and time.time() - self._last_log >= self.log_every:
                self._last_log = time.time()
                self.print(f"progress: {self.summary()}")

    def __enter__(self) -> RunProgress:
        self.states = [read_run_state(spec["run_dir"]) for spec in self.specs]
        self._start_steps = self.steps_done()  # runs finished before this session do not count for the rate
        self._start_time = time.time()
        if not self.every_run:  # started at the steps already done, so that its rate counts this session only
            self.overall = self.progress.add_task("all runs", total=sum(self.budgets), completed=self._start_steps, phase="")
        self.update()
        self.progress.start()
        self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.update()
        self.progress.stop()
