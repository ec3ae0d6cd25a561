r"""Compressible neo-Hookean network, the paper's law (paper, eq. for W_el and section 2.4).

Under uniaxial strain ``F = diag(J, 1, 1)``:

.. math::

    W(J) = \frac{G}{2}\,(J^2 - 1 - 2\log J) + \frac{K}{2}\,(J - 1)^2, \qquad
    W'(J) = G\,(J - 1/J) + K\,(J - 1), \qquad W''(J) = G\,(1 + 1/J^2) + K.

Non-local treatments (smoothed fields ``s1``, ``Jt`` = J~, ``v``):

* ``"paper"`` (eqs. sigPrimeEq, sigStarEq): ``s1 = g * (G J + K (J - 1))``, ``J~ = g * J``,
  ``sigma = s1 - G / J~``;
* ``"variational"``: the exact derivative of the non-local energy (eq. PsiNL)
  ``e(J, J~) = G/2 (J J~ - 1 - 2 log J~) + K/2 (J - 1)(J~ - 1)``, i.e.
  ``sigma = s1 - G v`` with ``v = g * (1 / J~)``.

Linear response about ``Jb``: paper ``b1 = W''(Jb)``, ``b2 = 0``; variational ``b1 = G + K``,
``b2 = G / Jb^2``.

Two dimensions (plane strain, ``docs/model2d.md``): ``W = G/2 (I1 - 3 - 2 log J) + K/2 (J - 1)^2``
with ``I1 - 3 = F:F - 2``, and the non-local energy

.. math::

    e = \frac G2 (F:gF - 2) - G\log(gJ) + \frac K2 (J - 1)\,g(J - 1),

which for ``F = diag(J, 1)`` (``F:gF - 2 = J J~ - 1``) is the 1D density above.
"""

from __future__ import annotations

import numpy as np

from .base import NetworkLaw, Treatment, _is_variational

__all__ = ["NeoHookean", "NeoHookeanPaper", "NeoHookeanVariational"]


class NeoHookeanPaper(Treatment):
    """``sigma = s1 - G / J~`` with ``s1 = g * (G J + K (J - 1))`` and ``J~ = g * J``."""

    fields = ("s1", "Jt")
    variational = False

    @staticmethod
    def source(f, J, y, k, a):
        if f == 1:
            return a[0] * J + a[1] * (J - 1.0)
        return J

    @staticmethod
    def source_dJ(f, J, y, k, a):
        if f == 1:
            return a[0] + a[1]
        return 1.0

    @staticmethod
    def source_daux(f, g, J, y, k, a):
        return 0.0

    @staticmethod
    def stress(y, k, a):
        return y[k + 1] - a[0] / y[k + 2]

    @staticmethod
    def stress_daux(g, y, k, a):
        if g == 1:
            return 1.0
        return a[0] / (y[k + 2] * y[k + 2])


class NeoHookeanVariational(Treatment):
    """``sigma = s1 - G v`` with ``v = g * (1 / J~)``: the derivative of eq. PsiNL."""

    fields = ("s1", "Jt", "v")
    variational = True

    @staticmethod
    def source(f, J, y, k, a):
        if f == 1:
            return a[0] * J + a[1] * (J - 1.0)
        if f == 2:
            return J
        return 1.0 / y[k + 2]

    @staticmethod
    def source_dJ(f, J, y, k, a):
        if f == 1:
            return a[0] + a[1]
        if f == 2:
            return 1.0
        return 0.0

    @staticmethod
    def source_daux(f, g, J, y, k, a):
        if f == 3 and g == 2:
            return -1.0 / (y[k + 2] * y[k + 2])
        return 0.0

    @staticmethod
    def stress(y, k, a):
        return y[k + 1] - a[0] * y[k + 3]

    @staticmethod
    def stress_daux(g, y, k, a):
        if g == 1:
            return 1.0
        if g == 2:
            return 0.0
        return -a[0]


class NeoHookean(NetworkLaw):
    """The compressible neo-Hookean law of the paper (default rheology)."""

    name = "neo-hookean"
    description = "compressible neo-Hookean network (the paper's law)"
    treatments = {"paper": NeoHookeanPaper, "variational": NeoHookeanVariational}

    @staticmethod
    def energy(J, lnJ, a):
        return 0.5 * a[0] * (J * J - 1.0 - 2.0 * lnJ) + 0.5 * a[1] * (J - 1.0) ** 2

    @staticmethod
    def stress(J, a):
        return a[0] * (J - 1.0 / J) + a[1] * (J - 1.0)

    @staticmethod
    def stiffness(J, a):
        return a[0] * (1.0 + 1.0 / (J * J)) + a[1]

    @staticmethod
    def nonlocal_energy(J, Jt, a):
        return 0.5 * a[0] * (J * Jt - 1.0 - 2.0 * np.log(Jt)) + 0.5 * a[1] * (J - 1.0) * (Jt - 1.0)

    @classmethod
    def linear_response(cls, stress, Jb, a):
        G, K = a[0], a[1]
        variational = _is_variational(stress)
        b1 = np.where(variational, G + K, cls.stiffness(Jb, a))
        b2 = np.where(variational, G / (Jb * Jb), 0.0)
        return b1, b2

    # ------------------------------------------------------------------ two dimensions
    two_dimensional = True

    @staticmethod
    def energy_2d(i1, J, a):
        return 0.5 * a[0] * i1 - a[0] * np.log(J) + 0.5 * a[1] * (J - 1.0) ** 2

    @staticmethod
    def nonlocal_energy_2d(c, y, J, Jt, a):
        return 0.5 * a[0] * c - a[0] * np.log(Jt) + 0.5 * a[1] * (J - 1.0) * (Jt - 1.0)

    @staticmethod
    def nonlocal_energy_2d_gradient(c, y, J, Jt, a):
        G, K = a[0], a[1]
        return 0.5 * G, 0.0, 0.5 * K * (Jt - 1.0), -G / Jt + 0.5 * K * (J - 1.0)

    @staticmethod
    def nonlocal_energy_2d_hessian(c, y, J, Jt, a):
        G, K = a[0], a[1]
        return ((0.0, 0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0, 0.5 * K),
                (0.0, 0.0, 0.5 * K, G / (Jt * Jt)))
