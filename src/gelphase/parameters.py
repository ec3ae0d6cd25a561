"""Physical parameters of the gel model.

All quantities are non-dimensional: lengths in units of the interfacial width
sqrt(kappa), times in units of kappa nu / (Lambda k_B T) and stresses in units of
k_B T / nu (paper, section 2.5).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from typing import Any, Literal

import tomli_w

__all__ = ["Parameters", "ParameterError", "FLUX_FORMS", "STRESS_LAWS"]

FLUX_FORMS: tuple[str, ...] = ("A", "B")
STRESS_LAWS: tuple[str, ...] = ("paper", "variational")


class ParameterError(ValueError):
    """Raised when a parameter is missing, unknown or outside its valid range."""


def _check_number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            import numpy as np

            if isinstance(value, np.generic) and np.isrealobj(value) and value.ndim == 0:
                value = float(value)
            else:
                raise TypeError
        except TypeError:
            raise ParameterError(
                f"{name} = {value!r} is not a real number"
            ) from None
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{name} = {value} is not finite: a finite real number is required")
    return value


@dataclass(frozen=True, slots=True)
class Parameters:
    """Parameters of the poroelastic phase-separation model (paper, sections 2-3).

    Parameters
    ----------
    phi_mean : float
        Mean network volume fraction phi_bar of the homogeneous initial state, 0 < phi_mean < 1.
    chi : float
        Flory interaction parameter between network and solvent (paper eq. for f_0).
    G : float
        Non-dimensional shear modulus of the network, G >= 0.
    K : float
        Non-dimensional bulk modulus of the network, K >= 0. ``G = K = 0`` is the
        elasticity-free Flory-Huggins mixture.
    ell : float
        Non-locality length xi / sqrt(kappa) of the exponential elastic kernel, ell >= 0;
        ``ell = 0`` is local (neo-Hookean) elasticity.
    phi0 : float
        Relaxed network fraction phi_n^0 (network fraction at zero deformation, J = 1),
        0 < phi0 <= 1. The swelling is J = phi0 / phi.
    flux : {"A", "B"}
        Solvent-flux law. ``"A"`` is the law the paper writes (eq. jDef),
        ``phi j_s = -(1-phi) phi (phi mu_x + sigma_x)``, a gradient flow of the free energy.
        ``"B"`` is ``phi j_s = -(1-phi) phi (mu_x + sigma_x)``, the law whose linearisation is
        the dispersion relation the paper prints (eq. Dispersion).
    stress : {"paper", "variational"}
        Non-local stress law. ``"paper"`` is sigma = sigma' - G / J~ (eqs. sigPrimeEq,
        sigStarEq); ``"variational"`` is the exact variational derivative of the non-local
        energy (eq. PsiNL), sigma = sigma' - G g*(1/J~). Both agree for ell = 0 or G = 0.
    """

    phi_mean: float
    chi: float
    G: float = 0.0
    K: float = 0.0
    ell: float = 0.0
    phi0: float = 1.0
    flux: Literal["A", "B"] = "A"
    stress: Literal["paper", "variational"] = "paper"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("phi_mean", "chi", "G", "K", "ell", "phi0"):
            set_(self, name, _check_number(name, getattr(self, name)))
        if not 0.0 < self.phi_mean < 1.0:
            raise ParameterError(
                f"phi_mean = {self.phi_mean} is out of range: the mean network fraction "
                "must satisfy 0 < phi_mean < 1"
            )
        if not 0.0 < self.phi0 <= 1.0:
            raise ParameterError(
                f"phi0 = {self.phi0} is out of range: the relaxed network fraction "
                "must satisfy 0 < phi0 <= 1"
            )
        for name in ("G", "K", "ell"):
            if getattr(self, name) < 0.0:
                raise ParameterError(
                    f"{name} = {getattr(self, name)} is out of range: {name} must be >= 0"
                )
        if self.flux not in FLUX_FORMS:
            raise ParameterError(
                f"flux = {self.flux!r} is not a known flux form: choose one of {FLUX_FORMS}"
            )
        if self.stress not in STRESS_LAWS:
            raise ParameterError(
                f"stress = {self.stress!r} is not a known stress law: choose one of {STRESS_LAWS}"
            )

    # ------------------------------------------------------------------ derived
    @property
    def is_local(self) -> bool:
        """True for local elasticity (ell = 0)."""
        return self.ell == 0.0

    @property
    def J_mean(self) -> float:
        """Swelling J_bar = phi0 / phi_mean of the homogeneous state."""
        return self.phi0 / self.phi_mean

    # -------------------------------------------------------------- conversion
    def replace(self, **changes: Any) -> "Parameters":
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of all fields."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Parameters":
        """Build from a dictionary; unknown or missing keys raise :class:`ParameterError`."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(map(repr, unknown))}: valid names are "
                f"{', '.join(names)}"
            )
        required = [
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.name not in data
        ]
        if required:
            raise ParameterError(f"missing required parameter(s): {', '.join(required)}")
        return cls(**data)

    @classmethod
    def from_attrs(cls, attrs: Any) -> "Parameters":
        """Rebuild the parameters from the attributes of a run's dataset (``ds.attrs``).

        Every parameter is stored as one attribute under its own name; other attributes are
        ignored. Missing optional parameters take their defaults, a missing required one raises
        :class:`ParameterError`.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        data: dict[str, Any] = {}
        for name in names:
            if name not in attrs:
                continue
            value = attrs[name]
            if isinstance(value, bytes):
                value = value.decode()
            elif hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
                value = value.item()
            data[name] = value
        return cls.from_dict(data)

    def to_toml(self) -> str:
        """TOML table text (``key = value`` lines) of all fields."""
        return tomli_w.dumps(self.to_dict())

    @classmethod
    def from_toml(cls, text: str) -> "Parameters":
        """Parse TOML text written by :meth:`to_toml` (or a hand-written table)."""
        return cls.from_dict(tomllib.loads(text))

    def __str__(self) -> str:
        return (
            f"Parameters(phi_mean={self.phi_mean:g}, chi={self.chi:g}, G={self.G:g}, "
            f"K={self.K:g}, ell={self.ell:g}, phi0={self.phi0:g}, flux={self.flux!r}, "
            f"stress={self.stress!r})"
        )

