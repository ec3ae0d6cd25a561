"""Network laws, one file each; importing a law's module registers it.

To add a law: write ``model/laws/<law>.py`` with a :class:`~.base.NetworkLaw` subclass and add
its import below (see ``docs/extending.md``).
"""

from .base import TREATMENTS, BulkOnly, NetworkLaw, Treatment, get_law, registered_laws
from .neo_hookean import NeoHookean
from .gent import Gent

__all__ = [
    "TREATMENTS", "BulkOnly", "NetworkLaw", "Treatment", "get_law", "registered_laws",
    "NeoHookean", "Gent",
]
