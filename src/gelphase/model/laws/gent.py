r"""Compressible Gent network: a strain-stiffening law (Gent 1996; Fernandez-Rico et al. 2025).

The 3D energy ``W = -(G J_m / 2) log(1 - (I1 - 3)/J_m) - G log J + (K/2)(J - 1)^2`` has a
limiting chain extensibility: it diverges as ``I1 - 3 -> J_m``. Under uniaxial strain
``F = diag(J, 1, 1)``, ``I1 - 3 = x = J^2 - 1`` and, with ``D = J_m - x > 0``,

.. math::

    W(J) &= -\frac{G J_m}{2}\log\!\Bigl(1 - \frac{x}{J_m}\Bigr) - G\log J + \frac{K}{2}(J-1)^2,\\
    W'(J) &= \frac{G J_m J}{D} - \frac{G}{J} + K(J - 1), \qquad
    W''(J) = G\Bigl(\frac{J_m}{D} + \frac{2 J_m J^2}{D^2} + \frac{1}{J^2}\Bigr) + K.

It is the neo-Hookean law plus the stiffening excess
``G Delta(J)``, ``Delta = -(J_m/2) log(1 - x/J_m) - x/2 >= 0``, which vanishes as
``J_m -> infinity``: ``Delta'(J) = J x / D``, ``Delta''(J) = x / D + 2 J_m J^2 / D^2``.
Admissible states have ``J^2 - 1 < J_m``: the swollen (solvent-rich) phase cannot swell past
``J = sqrt(1 + J_m)``, i.e. ``phi > phi0 / sqrt(1 + J_m)``.

Non-local treatments (the neo-Hookean fields ``s1``, ``Jt``, ``v``):

* ``"paper"``: each term of ``W'`` smoothed once, as the paper does for neo-Hookean: the
  stiffening shear term ``G J_m J / D`` and the bulk term go into ``s1 = g * (G J_m J / D +
  K (J - 1))``, the ``-G/J`` term becomes ``-G / J~``. It linearises to ``W''(Jb) E``, the local
  law times the kernel ``E = 1/(1 + ell^2 Jb^2 k^2)``, as the neo-Hookean one does.
* ``"variational"``: the non-local energy is the neo-Hookean one (eq. PsiNL) plus the
  stiffening excess of the smoothed swelling,
  ``e(J, J~) = G/2 (J J~ - 1 - 2 log J~) + K/2 (J - 1)(J~ - 1) + G Delta(J~)``,
  whose derivative is ``sigma = s1 - G v`` with ``s1 = g * (G J + K (J - 1))`` and
  ``v = g * (1/J~ - Delta'(J~))``. Chosen so that it (i) reduces to ``W(J)`` for ``ell = 0``,
  (ii) equals the neo-Hookean variational law for ``J_m -> infinity``, (iii) keeps the linear
  response in the form ``b1 E + b2 E^2`` (``b1 = G + K``, ``b2 = G (1/Jb^2 + Delta''(Jb))``),
  so the closed forms of the stability analysis hold, and (iv) limits the stiffening by the
  smoothed swelling, i.e. the network's extension averaged over the non-locality length.
  The admissible set is then ``J~^2 - 1 < J_m``: the limit applies to the smoothed swelling,
  so a domain narrower than ``ell`` may swell locally past ``sqrt(1 + J_m)``; with the
  ``"paper"`` treatment (and for ``ell = 0``) it applies to the local swelling ``J``.

Two dimensions (plane strain, ``docs/model2d.md``): the 3D energy above with ``I1 - 3 = F:F - 2``,
and the non-local energy of the neo-Hookean law plus the stiffening excess of the smoothed
deformation gradient,

.. math::

    e = \frac G2 (F:gF - 2) - G\log(gJ) + \frac K2 (J - 1)\,g(J - 1) + G\,\delta(gF:gF - 2),
    \qquad \delta(y) = -\frac{J_m}2\log\Bigl(1 - \frac y{J_m}\Bigr) - \frac y2 ,

so ``Delta(J~) = delta(J~^2 - 1)``: for ``F = diag(J, 1)`` (``gF:gF - 2 = J~^2 - 1``) it is the 1D
variational density, and for ``ell = 0`` the local 2D Gent law. ``delta'(y) = y / (2 (J_m - y))``,
``delta''(y) = J_m / (2 (J_m - y)^2)``. Admissible: ``gF:gF - 2 < J_m``.
"""

from __future__ import annotations

import numpy as np

from ..specs import NumberSpec, ParameterError
from .base import NetworkLaw, _is_variational
from .neo_hookean import NeoHookeanPaper, NeoHookeanVariational

__all__ = ["Gent", "GentPaper", "GentVariational"]

JM = NumberSpec(
    "Jm", "J_m", "limiting value of I1 - 3 of the Gent law (strain stiffening)", None,
    rule="the limiting value of I1 - 3 must satisfy Jm > 0", valid=lambda v: v > 0,
)


class GentPaper(NeoHookeanPaper):
    """``sigma = s1 - G / J~`` with ``s1 = g * (G J_m J / (J_m - J^2 + 1) + K (J - 1))``."""

    @staticmethod
    def source(f, J, y, k, a):
        if f == 1:
            return a[0] * a[2] * J / (a[2] - J * J + 1.0) + a[1] * (J - 1.0)
        return J

    @staticmethod
    def source_dJ(f, J, y, k, a):
        if f == 1:
            D = a[2] - J * J + 1.0
            return a[0] * a[2] * (D + 2.0 * J * J) / (D * D) + a[1]
        return 1.0


class GentVariational(NeoHookeanVariational):
    """``sigma = s1 - G v`` with ``v = g * (1/J~ - Delta'(J~))``, ``Delta' = J x / (J_m - x)``."""

    limited = "Jt"  # the stiffening limits the smoothed swelling

    @staticmethod
    def source(f, J, y, k, a):
        if f == 1:
            return a[0] * J + a[1] * (J - 1.0)
        if f == 2:
            return J
        Jt = y[k + 2]
        x = Jt * Jt - 1.0
        return 1.0 / Jt - Jt * x / (a[2] - x)

    @staticmethod
    def source_daux(f, g, J, y, k, a):
        if f == 3 and g == 2:
            Jt = y[k + 2]
            x = Jt * Jt - 1.0
            D = a[2] - x
            return -1.0 / (Jt * Jt) - x / D - 2.0 * a[2] * Jt * Jt / (D * D)
        return 0.0


class Gent(NetworkLaw):
    """Compressible Gent law: neo-Hookean with a limiting extensibility ``J_m``."""

    name = "gent"
    description = "compressible Gent network: neo-Hookean with strain stiffening (limit Jm)"
    parameters = (JM,)
    treatments = {"paper": GentPaper, "variational": GentVariational}
    admissible_rule = "J^2 - 1 < Jm"
    example = {"Jm": 20.0}

    @staticmethod
    def energy(J, lnJ, a):
        x = J * J - 1.0
        return (-0.5 * a[0] * a[2] * np.log1p(-x / a[2]) - a[0] * lnJ
                + 0.5 * a[1] * (J - 1.0) ** 2)

    @staticmethod
    def stress(J, a):
        return a[0] * (a[2] * J / (a[2] - J * J + 1.0) - 1.0 / J) + a[1] * (J - 1.0)

    @staticmethod
    def stiffness(J, a):
        D = a[2] - J * J + 1.0
        return a[0] * (a[2] / D + 2.0 * a[2] * J * J / (D * D) + 1.0 / (J * J)) + a[1]

    @staticmethod
    def nonlocal_energy(J, Jt, a):
        x = Jt * Jt - 1.0
        excess = -0.5 * a[2] * np.log1p(-x / a[2]) - 0.5 * x
        return (0.5 * a[0] * (J * Jt - 1.0 - 2.0 * np.log(Jt))
                + 0.5 * a[1] * (J - 1.0) * (Jt - 1.0) + a[0] * excess)

    @staticmethod
    def admissible(J, a):
        return (J > 0.0) & (J * J - 1.0 < a[2])

    @classmethod
    def validate(cls, values) -> None:
        if values.get("Jm") is None:
            raise ParameterError(
                "rheology = 'gent' needs Jm, the limiting value of I1 - 3 (Jm > 0)"
            )
        Jb = values["phi0"] / values["phi_mean"]
        x = Jb * Jb - 1.0
        if not x < values["Jm"]:
            raise ParameterError(
                f"Jm = {values['Jm']:g} is too small for the homogeneous state: "
                f"J_mean^2 - 1 = {x:.6g} (J_mean = phi0/phi_mean = {Jb:.6g}) must be < Jm"
            )

    @classmethod
    def linear_response(cls, stress, Jb, a):
        G, K, Jm = a[0], a[1], a[2]
        x = Jb * Jb - 1.0
        D = Jm - x
        excess_curvature = x / D + 2.0 * Jm * Jb * Jb / (D * D)
        variational = _is_variational(stress)
        b1 = np.where(variational, G + K, cls.stiffness(Jb, a))
        b2 = np.where(variational, G * (1.0 / (Jb * Jb) + excess_curvature), 0.0)
        return b1, b2

    # ------------------------------------------------------------------ two dimensions
    two_dimensional = True
    admissible_rule_2d = "gF:gF - 2 < Jm (I1 - 3 of the smoothed deformation below Jm)"

    @staticmethod
    def energy_2d(i1, J, a):
        return (-0.5 * a[0] * a[2] * np.log1p(-i1 / a[2]) - a[0] * np.log(J)
                + 0.5 * a[1] * (J - 1.0) ** 2)

    @staticmethod
    def nonlocal_energy_2d(c, y, J, Jt, a):
        excess = -0.5 * a[2] * np.log1p(-y / a[2]) - 0.5 * y
        return (0.5 * a[0] * c - a[0] * np.log(Jt) + 0.5 * a[1] * (J - 1.0) * (Jt - 1.0)
                + a[0] * excess)

    @staticmethod
    def nonlocal_energy_2d_gradient(c, y, J, Jt, a):
        G, K, Jm = a[0], a[1], a[2]
        return (0.5 * G, 0.5 * G * y / (Jm - y), 0.5 * K * (Jt - 1.0),
                -G / Jt + 0.5 * K * (J - 1.0))

    @staticmethod
    def nonlocal_energy_2d_hessian(c, y, J, Jt, a):
        G, K, Jm = a[0], a[1], a[2]
        D = Jm - y
        return ((0.0, 0.0, 0.0, 0.0),
                (0.0, 0.5 * G * Jm / (D * D), 0.0, 0.0),
                (0.0, 0.0, 0.0, 0.5 * K),
                (0.0, 0.0, 0.5 * K, G / (Jt * Jt)))

    @staticmethod
    def admissible_2d(y, J, Jt, a):
        return (J > 0.0) & (Jt > 0.0) & (y < a[2])
