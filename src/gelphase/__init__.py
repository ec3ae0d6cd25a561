"""gelphase: phase separation of a liquid mixture inside a non-local elastic network.

Reproduces and extends Paulin, Qiang & Zwicker (2025), "Dynamics of phase separation in
non-local elastic networks".
"""

from importlib.metadata import PackageNotFoundError, version

from .parameters import ParameterError, Parameters

try:
    __version__ = version("gelphase")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["Parameters", "ParameterError", "__version__"]
