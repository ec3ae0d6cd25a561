"""The branch of patterns through a wide range of periods: :func:`period_branch`.

Pseudo-arclength continuation in the period (:func:`~gelphase.patterns.continuation.continue_branch`)
in segments at fixed N, re-meshed between segments to keep ``dx`` near its target; the arms
towards larger and smaller periods are joined in order of arclength.
"""

from __future__ import annotations

import numpy as np

from ..parameters import ParameterError, Parameters
from .branches import Branch, Fold
from .continuation import continue_branch
from .march import _default_start_period, _solve_near, scan_periods
from .model import _DEFAULT_TOL, PatternError
from .state import PatternState

__all__ = ["period_branch"]


def period_branch(
    params: Parameters,
    periods: tuple[float, float],
    *,
    dx: float = 0.5,
    start: PatternState | float | None = None,
    remesh: float = 1.25,
    step: float = 0.05,
    max_segments: int = 40,
    max_steps: int = 400,
    tol: float = _DEFAULT_TOL,
) -> Branch:
    """The branch of patterns through a range of periods, re-meshed to keep ``dx ~ dx``.

    Pseudo-arclength continuation in the period (:func:`continue_branch`) in segments at
    fixed N; a segment ends when ``dx`` has changed by the factor ``remesh``, and the next
    starts from the last state resampled to ``N = round(period / dx)``. The continuation
    starts at ``start`` (default 1.5 times ``2 pi / k*``, clipped to the range) and runs
    first towards larger, then towards smaller periods; the two arms are joined in order of
    arclength. Folds are reported as by :func:`continue_branch`.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    periods : (float, float)
        Range of periods.
    dx : float
        Target grid spacing.
    start : PatternState or float, optional
        Start state or period.
    remesh : float
        Largest factor by which dx may drift within a segment.
    step : float
        Initial arclength step.
    max_segments, max_steps : int
        Limits on segments per arm and steps per segment.

    Returns
    -------
    Branch
    """
    lo, hi = float(periods[0]), float(periods[1])
    if not 0 < lo < hi:
        raise ParameterError(f"periods = {periods!r}: give (lower, upper) with 0 < lower < upper")
    if isinstance(start, PatternState):
        seed = start
    else:
        p0 = float(np.clip(start if start is not None else _default_start_period(params), lo, hi))
        states = scan_periods(params, [p0], dx=dx, tol=tol)
        seed = states[0]
        if seed is None:
            for p_try in np.geomspace(lo, hi, 9):
                try:
                    seed = _solve_near(params, float(p_try), dx, None, tol)
                    break
                except PatternError:
                    continue
        if seed is None:
            raise PatternError(f"no one-droplet pattern found in periods {periods} for {params}")

    arms: list[Branch] = []
    for direction in (+1, -1):
        current = seed
        direction_now = direction
        pieces: list[Branch] = []
        for _ in range(max_segments):
            lam = current.period
            b_lo, b_hi = max(lo, lam / remesh), min(hi, lam * remesh)
            seg = continue_branch(current, "period", bounds=(b_lo, b_hi), direction=direction_now,
                                  step=step, max_steps=max_steps, tol=tol, droplets=None,
                                  origin=seed)
            pieces.append(seg)
            last = seg.states[-1]
            if not seg.end_reason.startswith("reached the bound"):
                break
            if abs(last.period - lo) < 1e-9 * lo or abs(last.period - hi) < 1e-9 * hi:
                break
            direction_now = int(seg.direction[-1]) or direction_now
            try:
                current = _solve_near(last.params, last.period, dx, last, tol, droplets=None)
            except PatternError:
                pieces.append(Branch("period", [last], [], "re-meshing failed: no steady state "
                                     f"at period {last.period:.6g} on the new grid"))
                break
        arms.append(_join(pieces))
    up, down = arms
    states = list(reversed(down.states[1:])) + up.states
    n_down = len(down.states) - 1
    arc_down = down.arclength[1:][::-1]
    arclength = np.concatenate([-arc_down, up.arclength])
    direction = np.concatenate([down.direction[1:][::-1] * -1.0, up.direction])
    folds = [Fold(f.parameter, f.value, f.state, n_down - (f.index - 1)) for f in down.folds
             if f.index > 0]
    folds = sorted(folds, key=lambda f: f.index) + [
        Fold(f.parameter, f.value, f.state, n_down + f.index) for f in up.folds]
    reason = f"larger periods: {up.end_reason}; smaller periods: {down.end_reason}"
    return Branch("period", states, folds, reason, arclength, direction)


def _join(pieces: list[Branch]) -> Branch:
    """Concatenate continuation segments (each starting where the previous ended)."""
    states: list[PatternState] = []
    folds: list[Fold] = []
    arc: list[float] = []
    dirs: list[float] = []
    offset = 0.0
    for k, seg in enumerate(pieces):
        skip = 1 if k > 0 else 0
        base = len(states) - skip
        states.extend(seg.states[skip:])
        arc.extend((seg.arclength[skip:] + offset).tolist())
        dirs.extend(seg.direction[skip:].tolist())
        folds.extend(Fold(f.parameter, f.value, f.state, base + f.index) for f in seg.folds
                     if f.index >= skip)
        offset = arc[-1]
    reason = pieces[-1].end_reason if pieces else ""
    return Branch("period", states, folds, reason, np.array(arc), np.array(dirs))
