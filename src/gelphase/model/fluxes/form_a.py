"""Flux form A, the law the paper writes (eq. jDef): ``phi j_s = -(1-phi) phi (phi mu_x + sigma_x)``.

A gradient flow of the free energy (for a local or variational stress): ``dF/dt <= 0``.
"""

from .base import FluxForm


class FluxA(FluxForm):
    """``M = (1 - phi) phi``, ``c = phi``: the paper's eq. jDef, a gradient flow of F."""

    name = "A"
    description = "as written in the paper (eq. jDef), a gradient flow of the free energy"
    gradient_flow = True
    pressure_form = True

    @staticmethod
    def mobility(phi):
        return phi * (1.0 - phi)

    @staticmethod
    def mobility_dphi(phi):
        return 1.0 - 2.0 * phi

    @staticmethod
    def mu_weight(phi):
        return phi

    @staticmethod
    def mu_weight_dphi(phi):
        return 1.0
