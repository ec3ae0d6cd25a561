"""The steady periodic state on one period: :class:`PatternState`.

A continuum pattern has two grid images, centred on a grid point (``centre = 0``) or a half point
(``centre = 0.5``); the grid pins one (negative translation eigenvalue) and repels the other.
Their energies differ by an amount exponentially small in interface width / dx. A state records
which image it is, its diagnostics (residuals, energy, amplitude, droplets) and its summary and
dataset forms.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from ..discretisation import Discretisation
from ..parameters import Parameters
from .model import (
    _points_of,
    _resample_periodic,
    _row_scale,
    homogeneous_energy_density,
    is_energy_consistent,
    make_discretisation,
)

__all__ = ["PatternState"]


@dataclass(frozen=True, eq=False)
class PatternState:
    """A steady periodic state on one period.

    Attributes
    ----------
    params : Parameters
        Model parameters.
    period : float
        Period lambda (lab frame).
    y : numpy.ndarray
        Full state vector on the grid of one period (interleaved unknowns, see
        :mod:`gelphase.discretisation`).
    newton_iterations : int
        Newton iterations used by the last solve.
    multipliers : (float, float)
        The border multipliers ``(a, b)`` of the bordered system (zero at a true steady state).
    centre : float
        Reflection centre of the pattern in units of dx: 0 (droplet centred on the grid point
        ``x = 0``) or 0.5 (centred on the half point ``x = dx/2``). The two are the discrete
        images of one continuum pattern; the grid pins one of them (stable translation mode)
        and repels the other.
    """

    params: Parameters
    period: float
    y: NDArray[np.float64]
    newton_iterations: int = 0
    multipliers: tuple[float, float] = (0.0, 0.0)
    centre: float = 0.0

    # --------------------------------------------------------------- geometry
    @property
    def n_points(self) -> int:
        """Grid points N on one period."""
        return self.y.size // self.disc.n_fields

    @property
    def dx(self) -> float:
        """Grid spacing lambda / N."""
        return self.period / self.n_points

    @cached_property
    def disc(self) -> Discretisation:
        """The discretisation on one period."""
        return make_discretisation(self.params, self.period, _points_of(self.params, self.y))

    @property
    def x(self) -> NDArray[np.float64]:
        """Grid positions ``i dx``, i = 0..N-1."""
        return np.arange(self.n_points) * self.dx

    @property
    def phi(self) -> NDArray[np.float64]:
        """Network fraction on the grid."""
        return self.y[:: self.disc.n_fields]

    @cached_property
    def sigma(self) -> NDArray[np.float64]:
        """Cauchy stress on the grid."""
        return self.disc.stress(self.y)

    # --------------------------------------------------------------- diagnostics
    @cached_property
    def residual(self) -> float:
        """``max_i |phi_t,i|`` of the discrete model at this state (round-off if steady)."""
        return float(np.max(np.abs(self.disc.rhs(self.y)[:: self.disc.n_fields])))

    @cached_property
    def algebraic_residual(self) -> float:
        """Largest residual of the algebraic (Helmholtz) rows relative to the size of their
        terms (round-off, ~1e-15, if consistent); 0 for local elasticity."""
        b = self.disc.n_fields
        if b == 1:
            return 0.0
        r = self.disc.rhs(self.y)
        J = self.disc.jacobian_sparse(self.y)
        rel = np.abs(r) / _row_scale(J, self.y, r)
        mask = np.ones(r.size, bool)
        mask[::b] = False
        return float(np.max(rel[mask]))

    @cached_property
    def free_energy(self) -> float:
        """Free energy ``F`` of one period (:meth:`Discretisation.free_energy`)."""
        return self.disc.free_energy(self.phi)

    @property
    def energy_density(self) -> float:
        """Free energy per unit length ``F / lambda``."""
        return self.free_energy / self.period

    @property
    def homogeneous_energy_density(self) -> float:
        """Free energy per unit length of the homogeneous state with the same mean."""
        return homogeneous_energy_density(self.params)

    @property
    def amplitude(self) -> float:
        """``max(phi) - min(phi)``."""
        return float(self.phi.max() - self.phi.min())

    @property
    def phi_min(self) -> float:
        return float(self.phi.min())

    @property
    def phi_max(self) -> float:
        return float(self.phi.max())

    @property
    def mean(self) -> float:
        """Spatial mean of phi."""
        return float(self.phi.mean())

    @property
    def droplet_count(self) -> int:
        """Number of network-poor droplets (phase-separated domains below phi_mean) in one period."""
        from ..analysis import droplet_count

        return int(droplet_count(self.phi, self.params.phi_mean))

    @property
    def interfaces(self) -> int:
        """Number of crossings of phi_mean in one period (2 for one droplet per period)."""
        above = self.phi > self.params.phi_mean
        return int(np.count_nonzero(above != np.roll(above, 1)))

    @property
    def symmetry_error(self) -> float:
        """``max |phi(c + s) - phi(c - s)|`` about the centre c (zero for the states built here)."""
        phi = self.phi
        shift = 1 if self.centre == 0.0 else 2
        return float(np.max(np.abs(phi - np.roll(phi[::-1], shift))))

    # --------------------------------------------------------------- transforms
    def tile(self, m: int) -> NDArray[np.float64]:
        """phi repeated over ``m`` periods (a state on ``L = m lambda`` with the same dx)."""
        return np.tile(self.phi, int(m))

    def resampled(self, n_points: int) -> NDArray[np.float64]:
        """phi interpolated (periodic, trigonometric) onto ``n_points`` points of the period."""
        return _resample_periodic(self.phi, n_points)

    def with_params(self, params: Parameters) -> "PatternState":
        """The same state vector with other parameters (not re-solved)."""
        return PatternState(params, self.period, self.y.copy(), centre=self.centre)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary of the state."""
        return {
            "period": self.period,
            "n_points": self.n_points,
            "dx": self.dx,
            "phi_min": self.phi_min,
            "phi_max": self.phi_max,
            "amplitude": self.amplitude,
            "sigma_min": float(self.sigma.min()),
            "sigma_max": float(self.sigma.max()),
            "free_energy": self.free_energy,
            "energy_density": self.energy_density,
            "homogeneous_energy_density": self.homogeneous_energy_density,
            "residual": self.residual,
            "algebraic_residual": self.algebraic_residual,
            "newton_iterations": self.newton_iterations,
            "energy_consistent": is_energy_consistent(self.params),
        }

    def to_dataset(self) -> xr.Dataset:
        """phi and sigma on the period, with the summary as attributes."""
        attrs = {k: (int(v) if isinstance(v, bool) else v) for k, v in self.summary().items()}
        attrs.update({k: v for k, v in self.params.to_dict().items()})
        return xr.Dataset(
            {
                "phi": ("x", self.phi.copy(), {"long_name": "network fraction"}),
                "sigma": ("x", self.sigma.copy(), {"long_name": "Cauchy stress"}),
            },
            coords={"x": self.x},
            attrs=attrs,
        )
