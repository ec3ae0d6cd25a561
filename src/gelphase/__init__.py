"""gelphase: phase separation of a liquid mixture inside a non-local elastic network.

Reproduces and extends Paulin, Qiang & Zwicker (2025), "Dynamics of phase separation in
non-local elastic networks".
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gelphase")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

from .observers import Observer  # noqa: E402
from .parameters import ParameterError, Parameters  # noqa: E402
from .simulation import Simulation, SimulationError, simulate  # noqa: E402

__all__ = [
    "Parameters", "ParameterError", "Simulation", "SimulationError", "simulate", "Observer",
    "__version__",
]
