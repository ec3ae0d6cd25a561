"""The state of every run of a sweep directory: :class:`SweepStatus`, :func:`sweep_status`."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from .manifest import Manifest, _scan, load_sweep_directory
from .run import RunState
from .spec import SweepSpec, _format_value

__all__ = ["SweepStatus", "sweep_status"]


@dataclasses.dataclass
class SweepStatus:
    """State of every run of a sweep directory.

    Attributes
    ----------
    directory : pathlib.Path
    spec : SweepSpec
    states : dict
        Run id -> :class:`RunState`, in canonical order.
    errors : dict
        Run id -> message, for runs not done whose last attempt raised an exception other than
        :class:`~gelphase.SimulationError` (they are attempted again by the next ``sweep``).
    """

    directory: Path
    spec: SweepSpec
    states: dict[str, RunState]
    errors: dict[str, str]

    @property
    def total(self) -> int:
        return len(self.states)

    def count(self, state: str) -> int:
        return sum(1 for s in self.states.values() if s.state == state)

    @property
    def complete(self) -> int:
        return self.count("complete")

    @property
    def failed(self) -> int:
        return self.count("failed")

    @property
    def done(self) -> int:
        return self.complete + self.failed

    @property
    def finished(self) -> bool:
        """True when every run is done (complete or failed)."""
        return self.done == self.total

    def failed_runs(self) -> dict[str, str]:
        """Run id -> message of every run that stopped with a SimulationError."""
        return {run: s.message for run, s in self.states.items() if s.state == "failed"}

    def summary(self, runs: bool = False) -> str:
        """Human-readable report: counts, failed runs with messages, errors."""
        spec = self.spec
        axes = ", ".join(f"{a.key} ({len(a)})" for a in spec.axis_list) or "none"
        lines = [
            f"sweep {spec.name!r} in {self.directory}",
            f"  {spec.n_points} parameter point(s) x {spec.realisations} realisation(s) = "
            f"{self.total} runs; axes: {axes}; root seed {spec.sweep.seed}",
            f"  complete {self.complete}, failed {self.failed}, interrupted {self.count('interrupted')}, "
            f"pending {self.count('pending') + self.count('corrupt')}, errors {len(self.errors)}",
        ]
        points = {p.id: p for p in spec.points()}

        def where(run: str) -> str:
            point = points[run.split("/")[0]]
            coords = ", ".join(f"{k}={_format_value(v)}" for k, v in point.coords.items())
            return f"{run} ({coords})" if coords else run

        failed = self.failed_runs()
        if failed:
            lines.append("failed runs:")
            lines += [f"  {where(run)}: {msg}" for run, msg in failed.items()]
        if self.errors:
            lines.append("runs that raised an error (run the sweep again to retry):")
            lines += [f"  {where(run)}: {msg}" for run, msg in self.errors.items()]
        if runs:
            lines.append("runs:")
            lines += [f"  {where(run)}: {s.state}" for run, s in self.states.items()]
        return "\n".join(lines)


def sweep_status(directory: str | os.PathLike) -> SweepStatus:
    """Read-only state of a sweep directory (run files checked, manifest used for messages)."""
    directory = Path(directory).resolve()
    spec = load_sweep_directory(directory)
    manifest = Manifest(directory)
    tasks = spec.tasks(directory)
    states = _scan(tasks, manifest, update=False)
    errors = {
        t.run_id: manifest.runs[t.run_id].get("error", "")
        for t in tasks
        if not states[t.run_id].done and manifest.runs.get(t.run_id, {}).get("status") == "error"
    }
    return SweepStatus(directory, spec, states, errors)
