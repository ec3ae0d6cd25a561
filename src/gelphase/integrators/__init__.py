"""Time integrators, selectable by name.

``"bdf"``: gelphase's own variable-order BDF with Jacobian and factorisation reuse on the
cyclic block-banded structure (:mod:`gelphase.integrators.bdf`). ``"ida"``: SUNDIALS IDA
through scikit-sundae (:mod:`gelphase.integrators.sundials`, optional extra ``sundials``).
"""

from __future__ import annotations

import importlib

from .base import IntegrationError, Integrator, IntegratorStats

__all__ = ["IntegrationError", "Integrator", "IntegratorStats", "get_integrator", "INTEGRATORS"]

#: name -> "module:class"
INTEGRATORS: dict[str, str] = {
    "bdf": "gelphase.integrators.bdf:BDFIntegrator",
    "ida": "gelphase.integrators.sundials:IDAIntegrator",
}


def get_integrator(name: str) -> type[Integrator]:
    """The integrator class registered under ``name``."""
    from ..parameters import ParameterError

    if name not in INTEGRATORS:
        raise ParameterError(
            f"solver = {name!r} is not a known integrator: choose one of {tuple(INTEGRATORS)}"
        )
    module, cls = INTEGRATORS[name].split(":")
    return getattr(importlib.import_module(module), cls)
