"""Flux form B, ``phi j_s = -(1-phi) phi (mu_x + sigma_x)``: the law whose linearisation is the
dispersion relation the paper prints (eq. Dispersion). Not a gradient flow of F.
"""

from .form_a import FluxA


class FluxB(FluxA):
    """``M = (1 - phi) phi`` (form A's mobility), ``c = 1``: linearises to eq. Dispersion."""

    name = "B"
    description = "as linearised in the paper (eq. Dispersion); not a gradient flow"
    gradient_flow = False
    pressure_form = False

    @staticmethod
    def mu_weight(phi):
        return 1.0

    @staticmethod
    def mu_weight_dphi(phi):
        return 0.0
