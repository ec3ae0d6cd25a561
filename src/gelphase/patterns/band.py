"""The band of linearly stable periods of one-droplet patterns: :func:`stable_band`.

The periods are sampled (:func:`~gelphase.patterns.march.scan_periods`), each pattern's Bloch
stability is assessed (:func:`~gelphase.patterns.bloch.pattern_stability`) and the edges between
stable and unstable samples are refined by bisection: the set of periods a simulation can be
trapped in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from ..parameters import ParameterError, Parameters
from .bloch import pattern_stability
from .march import _march_to, scan_periods
from .model import _DEFAULT_TOL
from .state import PatternState

__all__ = ["StableBand", "stable_band"]


@dataclass(frozen=True)
class StableBand:
    """Periods at which the one-droplet pattern is linearly stable (Bloch analysis).

    Attributes
    ----------
    params : Parameters
        Model parameters.
    periods : numpy.ndarray
        Periods examined (sorted; refinement points included).
    max_growth : numpy.ndarray
        Largest Bloch growth rate at each period (NaN where no one-droplet pattern exists).
    stable : numpy.ndarray
        Boolean stability at each period.
    intervals : list of (float, float)
        Maximal stable intervals, edges refined by bisection.
    lower, upper : float
        Edges of the primary interval (the one containing ``reference`` if given, else the
        widest); NaN if no period is stable.
    lower_open, upper_open : bool
        The primary interval reaches the end of the examined range (the true edge lies beyond).
    branch_end : float
        Largest examined period with a one-droplet pattern (the branch folds or ends just
        beyond it if it is below the largest period examined).
    states : list of PatternState or None
        The pattern at each entry of ``periods`` (None where none was found).
    """

    params: Parameters
    periods: NDArray[np.float64]
    max_growth: NDArray[np.float64]
    stable: NDArray[np.bool_]
    intervals: list[tuple[float, float]]
    lower: float
    upper: float
    lower_open: bool
    upper_open: bool
    branch_end: float
    states: list[PatternState | None] = field(default_factory=list, repr=False)

    def contains(self, period: float) -> bool:
        """True if ``period`` lies in one of the stable intervals."""
        return any(a <= period <= b for a, b in self.intervals)

    def summary(self) -> dict[str, Any]:
        def num(v):
            return None if not math.isfinite(v) else float(v)

        return {
            "lower": num(self.lower),
            "upper": num(self.upper),
            "lower_open": self.lower_open,
            "upper_open": self.upper_open,
            "intervals": [[float(a), float(b)] for a, b in self.intervals],
            "branch_end": num(self.branch_end),
        }

    def to_dataset(self) -> xr.Dataset:
        attrs = {k: v for k, v in self.params.to_dict().items()}
        attrs.update({"lower": self.lower, "upper": self.upper,
                      "lower_open": int(self.lower_open), "upper_open": int(self.upper_open),
                      "branch_end": self.branch_end})
        return xr.Dataset(
            {"max_growth": ("period", self.max_growth, {"long_name": "largest Bloch growth rate"}),
             "stable": ("period", self.stable.astype(np.int8))},
            coords={"period": self.periods}, attrs=attrs)


def stable_band(
    params: Parameters,
    periods: ArrayLike | tuple[float, float] = (5.0, 200.0),
    *,
    n: int = 30,
    dx: float = 0.5,
    n_q: int = 4,
    tol: float = 1e-9,
    refine: int = 8,
    reference: float | None = None,
    start: PatternState | float | None = None,
    method: Literal["auto", "dense", "sparse"] = "auto",
) -> StableBand:
    """The band of stable periods of one-droplet patterns.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    periods : (float, float) or array
        A range (sampled with ``n`` geometrically spaced periods) or explicit periods.
    n : int
        Samples of a range.
    dx : float
        Target grid spacing of each pattern.
    n_q : int
        Bloch wavenumbers per period (:func:`pattern_stability`).
    tol : float
        Growth-rate tolerance (:func:`pattern_stability`).
    refine : int
        Bisection steps per edge.
    reference : float, optional
        Choose the stable interval containing this period as the primary one.
    start : PatternState or float, optional
        Start of the period march (:func:`scan_periods`).
    method : {"auto", "dense", "sparse"}
        Eigenvalue method.

    Returns
    -------
    StableBand
    """
    arr = np.asarray(periods, dtype=float).ravel()
    if arr.size == 2 and not isinstance(periods, np.ndarray):
        if not (0 < arr[0] < arr[1]):
            raise ParameterError(f"periods = {periods!r}: give (lower, upper) with 0 < lower < upper")
        arr = np.geomspace(arr[0], arr[1], int(n))
    arr = np.sort(arr)
    states = scan_periods(params, arr, dx=dx, start=start)
    records: dict[float, tuple[PatternState | None, float, bool]] = {}

    def assess(state: PatternState | None) -> tuple[float, bool]:
        if state is None:
            return math.nan, False
        s = pattern_stability(state, n_q=n_q, tol=tol, method=method)
        return s.max_growth, s.stable

    for lam, state in zip(arr, states):
        g, ok = assess(state)
        records[float(lam)] = (state, g, ok)

    def bisect(a: float, b: float) -> float:
        """Edge between samples a (state known) and b with different verdicts."""
        sa, _, oa = records[a]
        for _ in range(int(refine)):
            mid = math.sqrt(a * b)
            ref = sa if sa is not None else records[b][0]
            state = _march_to(params, ref, mid, dx, _DEFAULT_TOL, 2) if ref is not None else None
            g, ok = assess(state)
            records[mid] = (state, g, ok)
            if ok == oa:
                a, sa = mid, (state if state is not None else sa)
            else:
                b = mid
        return math.sqrt(a * b)

    keys = sorted(records)
    verdict = [records[k][2] for k in keys]
    edges: list[tuple[int, float]] = []
    for i in range(len(keys) - 1):
        if verdict[i] != verdict[i + 1]:
            a, b = (keys[i], keys[i + 1]) if verdict[i] else (keys[i + 1], keys[i])
            # bisect from the stable side
            edge = bisect(a, b) if records[a][0] is not None else 0.5 * (a + b)
            edges.append((i, edge))
    intervals: list[tuple[float, float]] = []
    opens: list[tuple[bool, bool]] = []
    lo_edge, lo_open = keys[0], True
    for i, edge in edges:
        if verdict[i]:  # stable -> unstable at edge
            intervals.append((lo_edge, edge))
            opens.append((lo_open, False))
        else:  # unstable -> stable
            lo_edge, lo_open = edge, False
    if verdict and verdict[-1]:
        intervals.append((lo_edge, keys[-1]))
        opens.append((lo_open, True))
    keys = sorted(records)
    grow = np.array([records[k][1] for k in keys])
    stab = np.array([records[k][2] for k in keys])
    existing = [k for k in keys if records[k][0] is not None]
    branch_end = max(existing) if existing else math.nan
    if intervals:
        if reference is not None:
            pick = min(range(len(intervals)),
                       key=lambda j: 0.0 if intervals[j][0] <= reference <= intervals[j][1]
                       else min(abs(math.log(reference / intervals[j][0])),
                                abs(math.log(reference / intervals[j][1]))))
        else:
            pick = max(range(len(intervals)), key=lambda j: intervals[j][1] / intervals[j][0])
        lower, upper = intervals[pick]
        lower_open, upper_open = opens[pick]
    else:
        lower = upper = math.nan
        lower_open = upper_open = False
    return StableBand(params, np.array(keys), grow, stab, intervals, lower, upper, lower_open,
                      upper_open, branch_end, [records[k][0] for k in keys])
