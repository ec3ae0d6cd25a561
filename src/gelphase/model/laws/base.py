r"""The contract of a network law (constitutive law of the elastic network) in one dimension.

A law is a subclass of :class:`NetworkLaw` with a ``name``; defining the subclass registers it
(``Parameters(rheology=name)`` then selects it). Its numerical arguments are the tuple
``a = (G, K, *own parameters)``. Everything pointwise is written once as a plain function of
numbers that works both on numpy arrays (the reference residual, the stability analysis) and
inside the compiled kernels (the discretisation compiles it with numba).

One dimension, laterally confined: the 3D law is evaluated at the uniaxial deformation gradient
``F = diag(J, 1, 1)`` with ``J = phi0 / phi`` (paper, section 2.1), so ``I1 - 3 = J^2 - 1``.

Non-local treatments
--------------------
With the exponential kernel ``g`` of range ``ell`` in the reference frame, ``g * u`` is the
solution of ``(1 - ell^2 d_X^2) (g * u) = u``. A law makes its stress non-local in one of the
ways listed in :data:`TREATMENTS`; each is a :class:`Treatment` that declares the smoothed
(algebraic) fields it needs, their Helmholtz sources and the stress as a function of them:

``"paper"``
    each term of the local stress ``W'(J) = A(J) + B(J)`` smoothed once: the part ``A`` through
    ``s1 = g * A(J)``, the part ``B`` through the smoothed swelling ``J~ = g * J``, so
    ``sigma = s1 + B(J~)`` (for neo-Hookean: paper eqs. sigPrimeEq, sigStarEq). It linearises
    about a homogeneous state to ``W''(J) E`` with ``E = 1 / (1 + ell^2 J^2 k^2)``.
``"variational"``
    the variational derivative ``sigma = delta Psi_nl / delta J`` of a non-local energy
    ``Psi_nl = int e(J, J~) dX`` that reduces to ``int W(J) dX`` for ``ell = 0``.

Stability coefficients
----------------------
About a homogeneous state ``J = Jb`` every treatment's stress responds as
``delta sigma = (b1 E + b2 E^2) delta J`` (:meth:`NetworkLaw.linear_response`), which is the
form the closed forms of :mod:`gelphase.stability` are written for (``b1, b2 >= 0``).

Two dimensions (plane strain)
-----------------------------
A law that also has a two-dimensional form (``two_dimensional = True``; the model is derived in
``docs/model2d.md``) provides it in invariants of the deformation gradient ``F`` (2 x 2, with
``F33 = 1``, so ``I1 - 3 = F:F - 2``) and of its kernel-smoothed ``gF``, where
``g = (1 - ell^2 Laplacian_X)^-1`` acts in the reference frame:

``energy_2d(i1, J, a)``
    the local strain energy ``W(F)`` per reference area, ``i1 = F:F - 2``;
``nonlocal_energy_2d(c, y, J, Jt, a)``
    the non-local energy density ``e`` with ``c = F:gF - 2``, ``y = gF:gF - 2``, ``Jt = gJ``;
    ``e(i1, i1, J, J) = energy_2d(i1, J)`` (``ell = 0``), and under uniaxial strain
    ``F = diag(J, 1)`` (``c = J Jt - 1``, ``y = Jt^2 - 1``) it is the 1D
    :meth:`NetworkLaw.nonlocal_energy`;
``nonlocal_energy_2d_gradient``, ``nonlocal_energy_2d_hessian``
    its first and second partial derivatives in the order ``(c, y, J, Jt)``;
``admissible_2d(y, J, Jt, a)``
    the admissible set.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..specs import NumberSpec, ParameterError

__all__ = ["NetworkLaw", "Treatment", "BulkOnly", "TREATMENTS", "registered_laws", "get_law"]

#: names of the non-local treatments every law provides (the ``stress`` parameter)
TREATMENTS: tuple[str, ...] = ("paper", "variational")


class Treatment:
    """A non-local stress: smoothed fields, their Helmholtz sources and the stress.

    Every method is a plain function of numbers (``staticmethod``). ``y`` is the interleaved
    state vector, ``k`` the index of ``phi`` at the grid point (aux field ``f`` is ``y[k + f]``,
    ``f = 1 .. len(fields)``), ``J`` the swelling there and ``a`` the law's arguments. The
    Helmholtz residual of field ``f`` is ``source(f) - u_f + ell^2 d_X^2 u_f``.
    """

    #: names of the smoothed (algebraic) fields, in state order after ``phi``
    fields: ClassVar[tuple[str, ...]] = ()
    #: True if the stress is the exact variational derivative of the non-local energy
    variational: ClassVar[bool] = False
    #: the swelling the law's admissible set applies to: the local ``"J"`` or a smoothed field
    limited: ClassVar[str] = "J"

    @staticmethod
    def source(f, J, y, k, a):  # pragma: no cover - interface
        """Right-hand side of the Helmholtz equation of field ``f``."""
        raise NotImplementedError

    @staticmethod
    def source_dJ(f, J, y, k, a):  # pragma: no cover - interface
        """Partial derivative of :meth:`source` with respect to the swelling J."""
        raise NotImplementedError

    @staticmethod
    def source_daux(f, g, J, y, k, a):  # pragma: no cover - interface
        """Partial derivative of :meth:`source` of field ``f`` with respect to field ``g``."""
        raise NotImplementedError

    @staticmethod
    def stress(y, k, a):  # pragma: no cover - interface
        """Cauchy stress from the smoothed fields at the point."""
        raise NotImplementedError

    @staticmethod
    def stress_daux(g, y, k, a):  # pragma: no cover - interface
        """Partial derivative of :meth:`stress` with respect to field ``g``."""
        raise NotImplementedError


class BulkOnly(Treatment):
    """Non-local stress without shear (``G = 0``): ``sigma = s1 = g * K (J - 1)``.

    It is at once the paper's law and the variational derivative of
    ``int K/2 (J - 1)(J~ - 1) dX``, so both treatments reduce to it.
    """

    fields = ("s1",)
    variational = True

    @staticmethod
    def source(f, J, y, k, a):
        return a[0] * J + a[1] * (J - 1.0)

    @staticmethod
    def source_dJ(f, J, y, k, a):
        return a[0] + a[1]

    @staticmethod
    def source_daux(f, g, J, y, k, a):
        return 0.0

    @staticmethod
    def stress(y, k, a):
        return y[k + 1]

    @staticmethod
    def stress_daux(g, y, k, a):
        return 1.0


class NetworkLaw:
    """Base class of the network laws; a subclass with a ``name`` registers itself.

    Subclasses provide the pointwise functions below as ``staticmethod`` (plain arithmetic and
    numpy ufuncs only, so numba can compile them), the two treatments in ``treatments`` and,
    if they have parameters of their own, their :class:`~gelphase.model.specs.NumberSpec`.
    """

    #: registry key, the value of ``Parameters.rheology``
    name: ClassVar[str] = ""
    #: one line for tables and ``--help``
    description: ClassVar[str] = ""
    #: the law's own parameters (beyond G and K), appended to its arguments in this order
    parameters: ClassVar[tuple[NumberSpec, ...]] = ()
    #: the treatment class of each name in :data:`TREATMENTS`
    treatments: ClassVar[Mapping[str, type[Treatment]]] = {}
    #: values of the law's own parameters for a typical case (documentation, standard tests)
    example: ClassVar[Mapping[str, float]] = {}

    _registry: ClassVar[dict[str, type["NetworkLaw"]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            missing = [t for t in TREATMENTS if t not in cls.treatments]
            if missing:
                raise TypeError(f"law {cls.name!r} lacks the treatment(s) {missing}")
            NetworkLaw._registry[cls.name] = cls

    # ------------------------------------------------------------------ arguments
    @classmethod
    def arguments(cls, values: Mapping[str, Any]) -> tuple:
        """``a = (G, K, *own parameters)`` from a mapping of parameter values."""
        return (values["G"], values["K"], *(values[p.name] for p in cls.parameters))

    @classmethod
    def treatment(cls, stress: str, G: float) -> type[Treatment]:
        """The treatment class for the ``stress`` name (the shear-free one for ``G = 0``)."""
        return BulkOnly if G == 0.0 else cls.treatments[stress]

    # ------------------------------------------------------------------ local law
    @staticmethod
    def energy(J, lnJ, a):  # pragma: no cover - interface
        """Strain energy W(J) per reference volume; ``lnJ = log J`` is passed in."""
        raise NotImplementedError

    @staticmethod
    def stress(J, a):  # pragma: no cover - interface
        """Local Cauchy stress W'(J) (force per current area in 1D)."""
        raise NotImplementedError

    @staticmethod
    def stiffness(J, a):  # pragma: no cover - interface
        """Incremental stiffness W''(J)."""
        raise NotImplementedError

    @staticmethod
    def nonlocal_energy(J, Jt, a):  # pragma: no cover - interface
        """Density e(J, J~) of the non-local energy per reference volume (e(J, J) = W(J))."""
        raise NotImplementedError

    # ------------------------------------------------------------------ admissible states
    #: the admissible set in words (error messages)
    admissible_rule: ClassVar[str] = "J > 0"

    @staticmethod
    def admissible(J, a):
        """Boolean (array): is the swelling J in the law's admissible set?"""
        return J > 0.0

    @classmethod
    def validate(cls, values: Mapping[str, Any]) -> None:
        """Raise :class:`ParameterError` unless the homogeneous state is admissible."""

    # ------------------------------------------------------------------ stability
    @classmethod
    def linear_response(cls, stress, Jb, a):
        """``(b1, b2)`` of ``delta sigma = (b1 E + b2 E^2) delta J`` about ``J = Jb``.

        ``stress`` may be a string or an array of treatment names; arrays broadcast.
        """
        raise NotImplementedError  # pragma: no cover - interface

    # ------------------------------------------------------------------ two dimensions
    #: True if the law provides the plane-strain (2D) methods below
    two_dimensional: ClassVar[bool] = False
    #: the admissible set of the 2D law in words (error messages)
    admissible_rule_2d: ClassVar[str] = "J > 0 and gJ > 0"

    @staticmethod
    def energy_2d(i1, J, a):  # pragma: no cover - interface
        """Local plane-strain energy W(F) per reference area, ``i1 = I1 - 3 = F:F - 2``."""
        raise NotImplementedError

    @staticmethod
    def nonlocal_energy_2d(c, y, J, Jt, a):  # pragma: no cover - interface
        """Non-local 2D density e(c, y, J, J~): ``c = F:gF - 2``, ``y = gF:gF - 2``, ``Jt = gJ``."""
        raise NotImplementedError

    @staticmethod
    def nonlocal_energy_2d_gradient(c, y, J, Jt, a):  # pragma: no cover - interface
        """``(e_c, e_y, e_J, e_Jt)``: first partial derivatives of :meth:`nonlocal_energy_2d`."""
        raise NotImplementedError

    @staticmethod
    def nonlocal_energy_2d_hessian(c, y, J, Jt, a):  # pragma: no cover - interface
        """Second partial derivatives of :meth:`nonlocal_energy_2d`, a 4 x 4 nested tuple in the
        order ``(c, y, J, Jt)`` (symmetric)."""
        raise NotImplementedError

    @staticmethod
    def admissible_2d(y, J, Jt, a):
        """Boolean (array): is the 2D state admissible (``y = gF:gF - 2``, ``Jt = gJ``)?"""
        return (J > 0.0) & (Jt > 0.0)


def registered_laws() -> tuple[str, ...]:
    """Names of the registered network laws (the valid values of ``rheology``)."""
    return tuple(NetworkLaw._registry)


def get_law(name: str) -> type[NetworkLaw]:
    """The law registered under ``name``."""
    try:
        return NetworkLaw._registry[name]
    except KeyError:
        raise ParameterError(
            f"rheology = {name!r} is not a known network law: choose one of {registered_laws()}"
        ) from None


def _is_variational(stress: Any) -> Any:
    return np.asarray(stress) == "variational"
