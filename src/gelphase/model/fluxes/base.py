r"""The contract of a solvent-flux form.

A flux form says how the network fraction is transported, ``phi_t = -d_x F`` with

.. math:: F = \phi j_s = -M(\phi)\,\bigl[c(\phi)\,\partial_x\mu + \partial_x\sigma\bigr],

by its mobility ``M`` and the weight ``c`` of the chemical-potential gradient (paper, eq. jDef:
``M = (1 - phi) phi``, ``c = phi``). A subclass of :class:`FluxForm` with a ``name`` registers
itself (``Parameters(flux=name)``). Its pointwise functions are plain arithmetic (compiled by
numba in the discretisation, used on arrays by the stability analysis).

Linearisation about ``phi = pb`` (:mod:`gelphase.stability`):
``s(k) = M(pb) c(pb) k^2 [Delta f - k^2 - (Jb / (pb c(pb))) (b1 E + b2 E^2)]``.
"""

from __future__ import annotations

from typing import Any, ClassVar

from ..specs import ParameterError

__all__ = ["FluxForm", "registered_fluxes", "get_flux"]


class FluxForm:
    """Base class of the flux forms; a subclass with a ``name`` registers itself."""

    #: registry key, the value of ``Parameters.flux``
    name: ClassVar[str] = ""
    #: one line for tables and ``--help``
    description: ClassVar[str] = ""
    #: True if, with a variational (or local) stress, the dynamics is a gradient flow of F
    gradient_flow: ClassVar[bool] = False
    #: True if ``c(phi) = phi``: then ``c mu_x + sigma_x = phi (mu - p)_x`` for a local law with
    #: the elastic pressure ``p = (W - J W') / phi0``, which the discretisation uses to make the
    #: semi-discrete system an exact gradient flow
    pressure_form: ClassVar[bool] = False

    _registry: ClassVar[dict[str, type["FluxForm"]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            FluxForm._registry[cls.name] = cls

    @staticmethod
    def mobility(phi):  # pragma: no cover - interface
        """Mobility M(phi)."""
        raise NotImplementedError

    @staticmethod
    def mobility_dphi(phi):  # pragma: no cover - interface
        """M'(phi)."""
        raise NotImplementedError

    @staticmethod
    def mu_weight(phi):  # pragma: no cover - interface
        """Weight c(phi) of the chemical-potential gradient."""
        raise NotImplementedError

    @staticmethod
    def mu_weight_dphi(phi):  # pragma: no cover - interface
        """c'(phi)."""
        raise NotImplementedError


def registered_fluxes() -> tuple[str, ...]:
    """Names of the registered flux forms (the valid values of ``flux``)."""
    return tuple(FluxForm._registry)


def get_flux(name: str) -> type[FluxForm]:
    """The flux form registered under ``name``."""
    try:
        return FluxForm._registry[name]
    except KeyError:
        raise ParameterError(
            f"flux = {name!r} is not a known flux form: choose one of {registered_fluxes()}"
        ) from None
