"""A local (P1 finite-element) semi-discrete 2D model with a sparse Newton matrix.

``mesh``
    the uniformly oriented triangulation of the periodic reference grid and its P1 operators;
``scheme``
    :class:`~gelphase.twod.local.scheme.LocalDiscretisation2D`: the discrete energy, its gradient, the mechanics and Darcy
    equations, the Newton residual and the extended (local) system;
``sparse``
    the sparse Newton matrix of the extended system by coloured complex-step derivatives, and
    the Newton correction by a sparse LU factorisation.

See ``docs/model2d.md`` section 11.
"""

from .mesh import TriangleMesh
from .scheme import EXTENDED_FIELDS, REACH, LocalDiscretisation2D, LocalFields
from .sparse import colour_period, newton_correction, newton_matrix

__all__ = ["TriangleMesh", "LocalDiscretisation2D", "LocalFields", "EXTENDED_FIELDS", "REACH",
           "colour_period", "newton_matrix", "newton_correction"]
