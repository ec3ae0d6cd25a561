"""Solvent-flux forms, one file each; importing a form's module registers it.

To add a flux form: write ``model/fluxes/<form>.py`` with a :class:`~.base.FluxForm` subclass
and add its import below (see ``docs/extending.md``).
"""

from .base import FluxForm, get_flux, registered_fluxes
from .form_a import FluxA
from .form_b import FluxB

__all__ = ["FluxForm", "get_flux", "registered_fluxes", "FluxA", "FluxB"]
