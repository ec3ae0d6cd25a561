"""Branches of patterns and their folds (:class:`Branch`, :class:`Fold`), and the parameters
a branch can be continued in (:data:`CONTINUATION_PARAMETERS`): reading and setting the
continuation parameter of a state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from ..parameters import ParameterError, Parameters
from .state import PatternState

__all__ = ["CONTINUATION_PARAMETERS", "Fold", "Branch"]


#: Names accepted by :func:`~gelphase.patterns.continuation.continue_branch` as the continuation
#: parameter.
CONTINUATION_PARAMETERS: tuple[str, ...] = (
    "period", "phi_mean", "chi", "G", "K", "G=K", "ell", "phi0",
)


def _parameter_value(params: Parameters, period: float, name: str) -> float:
    if name == "period":
        return float(period)
    if name == "G=K":
        if params.G != params.K:
            raise ParameterError(
                f"continuation in 'G=K' needs G = K at the start (G = {params.G:g}, K = {params.K:g})"
            )
        return float(params.G)
    if name not in CONTINUATION_PARAMETERS:
        raise ParameterError(
            f"parameter = {name!r} cannot be continued: choose one of {CONTINUATION_PARAMETERS}"
        )
    return float(getattr(params, name))


def _with_parameter(params: Parameters, period: float, name: str, value: float) -> tuple[Parameters, float]:
    value = float(value)
    if name == "period":
        return params, value
    if name == "G=K":
        return params.replace(G=value, K=value), period
    return params.replace(**{name: value}), period


@dataclass(frozen=True)
class Fold:
    """A fold (saddle-node, turning point) of a branch.

    Attributes
    ----------
    parameter : str
        The continuation parameter.
    value : float
        Its value at the fold (an extremum of the parameter along the branch).
    state : PatternState
        The pattern at the fold.
    index : int
        Position of the fold point in :attr:`Branch.states`.
    """

    parameter: str
    value: float
    state: PatternState
    index: int


@dataclass
class Branch:
    """A branch of steady patterns from continuation.

    Attributes
    ----------
    parameter : str
        Continuation parameter (``"period"``, a field of :class:`Parameters`, or ``"G=K"``).
    states : list of PatternState
        The patterns along the branch, in arclength order.
    folds : list of Fold
        Folds passed (each also in ``states``).
    end_reason : str
        Why the continuation stopped.
    arclength : numpy.ndarray
        Arclength at each state (``ds^2 = mean(dphi^2) + du^2``, u the scaled parameter).
    direction : numpy.ndarray
        Sign of ``d(parameter)/ds`` at each state (+1 or -1; 0 at a fold).
    """

    parameter: str
    states: list[PatternState]
    folds: list[Fold] = field(default_factory=list)
    end_reason: str = ""
    arclength: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    direction: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.states)

    @property
    def values(self) -> NDArray[np.float64]:
        """Parameter value at each state."""
        return np.array([_parameter_value(s.params, s.period, self.parameter) for s in self.states])

    @property
    def periods(self) -> NDArray[np.float64]:
        return np.array([s.period for s in self.states])

    @property
    def energy_density(self) -> NDArray[np.float64]:
        """Free energy per unit length ``F / lambda`` at each state."""
        return np.array([s.energy_density for s in self.states])

    @property
    def amplitude(self) -> NDArray[np.float64]:
        return np.array([s.amplitude for s in self.states])

    @property
    def phi_min(self) -> NDArray[np.float64]:
        return np.array([s.phi_min for s in self.states])

    @property
    def phi_max(self) -> NDArray[np.float64]:
        return np.array([s.phi_max for s in self.states])

    @property
    def residual(self) -> NDArray[np.float64]:
        return np.array([s.residual for s in self.states])

    def to_dataset(self) -> xr.Dataset:
        """Scalars per branch point and the profiles ``phi(point, i)`` (NaN-padded)."""
        n = max(s.n_points for s in self.states)
        phi = np.full((len(self.states), n), np.nan)
        sigma = np.full_like(phi, np.nan)
        for k, s in enumerate(self.states):
            phi[k, : s.n_points] = s.phi
            sigma[k, : s.n_points] = s.sigma
        is_fold = np.zeros(len(self.states), bool)
        for f in self.folds:
            is_fold[f.index] = True
        scalars = {
            "value": (self.values, f"continuation parameter {self.parameter}"),
            "period": (self.periods, "period lambda"),
            "dx": (np.array([s.dx for s in self.states]), "grid spacing"),
            "n_points": (np.array([s.n_points for s in self.states]), "grid points per period"),
            "energy_density": (self.energy_density, "free energy per unit length F / lambda"),
            "amplitude": (self.amplitude, "max(phi) - min(phi)"),
            "phi_min": (self.phi_min, "minimum of phi"),
            "phi_max": (self.phi_max, "maximum of phi"),
            "residual": (self.residual, "max |phi_t| of the discrete model"),
            "arclength": (np.asarray(self.arclength, float), "arclength"),
            "direction": (np.asarray(self.direction, float), "sign of d(parameter)/ds"),
            "is_fold": (is_fold.astype(np.int8), "1 at a fold"),
        }
        data = {k: ("point", v, {"long_name": d}) for k, (v, d) in scalars.items()}
        data["phi"] = (("point", "i"), phi, {"long_name": "network fraction at x = i dx"})
        data["sigma"] = (("point", "i"), sigma, {"long_name": "Cauchy stress at x = i dx"})
        first = self.states[0].params.to_dict()
        if self.parameter in first:
            first.pop(self.parameter)
        if self.parameter == "G=K":
            first.pop("G"), first.pop("K")
        attrs = {"parameter": self.parameter, "end_reason": self.end_reason,
                 "fold_values": np.array([f.value for f in self.folds], float)}
        attrs.update(first)
        if self.parameter != "period" and len({s.period for s in self.states}) == 1:
            attrs["period"] = self.states[0].period
        return xr.Dataset(data, coords={"point": np.arange(len(self.states))}, attrs=attrs)
