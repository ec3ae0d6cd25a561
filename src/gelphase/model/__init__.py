"""The modelling choices as plug-ins: network laws (``laws/``), flux forms (``fluxes/``) and the
declarations of their parameters (``specs.py``). Each law or flux form is one file plus its
import in the package's ``__init__``; the rest of gelphase finds it through the registries."""

from .fluxes import FluxForm, get_flux, registered_fluxes
from .laws import TREATMENTS, NetworkLaw, Treatment, get_law, registered_laws
from .specs import ChoiceSpec, NumberSpec, ParameterError

__all__ = [
    "FluxForm", "get_flux", "registered_fluxes", "TREATMENTS", "NetworkLaw", "Treatment",
    "get_law", "registered_laws", "ChoiceSpec", "NumberSpec", "ParameterError",
]
