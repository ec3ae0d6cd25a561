"""Uniform periodic grid in the lab frame."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .parameters import ParameterError

__all__ = ["PeriodicGrid"]

MIN_POINTS = 8


@dataclass(frozen=True, slots=True)
class PeriodicGrid:
    """Cell-centred uniform grid on the periodic domain [0, L).

    Parameters
    ----------
    L : float
        Domain length (lab frame), in units of the interfacial width sqrt(kappa).
    dx : float
        Grid spacing. ``L / dx`` must be an integer number of points (to 1e-9 relative),
        at least 8.

    Notes
    -----
    Grid point i sits at ``x_i = i dx``; fluxes live on the half points ``x_{i+1/2}``.
    """

    L: float
    dx: float

    def __post_init__(self) -> None:
        for name in ("L", "dx"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ParameterError(f"{name} = {value!r} is not a real number")
            value = float(value)
            if not math.isfinite(value) or value <= 0.0:
                raise ParameterError(f"{name} = {value} is out of range: {name} must be > 0 and finite")
            object.__setattr__(self, name, value)
        ratio = self.L / self.dx
        n = round(ratio)
        if abs(ratio - n) > 1e-9 * max(ratio, 1.0):
            raise ParameterError(
                f"L / dx = {ratio:.12g} is not an integer: choose dx so that L = N dx "
                f"(L = {self.L:g}, dx = {self.dx:g})"
            )
        if n < MIN_POINTS:
            raise ParameterError(
                f"L / dx = {n} grid points is too few: at least {MIN_POINTS} are required"
            )

    @property
    def N(self) -> int:
        """Number of grid points."""
        return round(self.L / self.dx)

    @property
    def x(self) -> NDArray[np.float64]:
        """Positions ``x_i = i dx`` of the grid points."""
        return np.arange(self.N) * self.dx

    @property
    def wavenumbers(self) -> NDArray[np.float64]:
        """Non-negative wavenumbers ``2 pi m / L`` of the real Fourier modes, m = 0..N/2."""
        return 2.0 * np.pi * np.arange(self.N // 2 + 1) / self.L
