"""Time integrators, selectable by name.

``"bdf"``: gelphase's own variable-order BDF with Jacobian and factorisation reuse on the
cyclic block-banded structure (:mod:`gelphase.integrators.bdf`). ``"ida"``: SUNDIALS IDA
through scikit-sundae (:mod:`gelphase.integrators.sundials`, optional extra ``sundials``; the
module imports without it, and selecting ``"ida"`` without it says what to install).

Each integrator registers itself under its ``name`` when its module is imported
(:mod:`gelphase.integrators.base`); the imports below are the registry's entries. A new
integrator is one module with a subclass of :class:`Integrator` plus one import line here.
"""

from __future__ import annotations

from .base import (
    IntegrationError,
    Integrator,
    IntegratorStats,
    get_integrator,
    registered_integrators,
)

# registry entries: importing a module registers the integrators it defines
from . import bdf  # noqa: E402,F401  "bdf"
from . import sundials  # noqa: E402,F401  "ida"

__all__ = [
    "IntegrationError",
    "Integrator",
    "IntegratorStats",
    "get_integrator",
    "registered_integrators",
]
