r"""Semi-discrete form of the full non-linear model on a uniform periodic grid.

The package: :mod:`~gelphase.discretisation.core` (:class:`Discretisation`, the contract every
consumer uses), :mod:`~gelphase.discretisation.kernels` (the compiled residual and Jacobian, built
from the law, treatment and flux form by a closure factory) and
:mod:`~gelphase.discretisation.reference` (the same residual in plain numpy, for checks).

The model (paper, eqs. NetworkEvolution, jDef, chempot, sigPrimeEq, sigStarEq) is written as
a semi-explicit index-1 differential-algebraic system

.. math::

    M \dot y = f(y), \qquad M = \mathrm{diag}(1, 0, \dots, 0) \text{ per grid point},

whose unknowns per grid point are the network fraction ``phi`` (differential) and, for
non-local elasticity (ell > 0), the kernel-smoothed fields (algebraic) of the law's non-local
treatment (:class:`~gelphase.model.laws.base.Treatment`); for the neo-Hookean law

``s1``
    smoothed ``G J + K (J - 1)``, i.e. sigma' of eq. sigPrimeEq;
``Jt``
    smoothed swelling J~ = g * J (eq. sigStarEq reads ``(1 - ell^2 d_X^2) J~ = J`` once
    multiplied by G; sigma* = G / J~). Present only for G > 0;
``v``
    smoothed ``1 / J~`` (variational stress law only), so that sigma* = G g * (1/J~).

Each field ``u`` solves ``source - u + ell^2 d_X^2 u = 0`` with the treatment's source.

Discretisation (second order, conservative):

* ``mu_i = log(1 - phi_i) - log(phi_i) - chi (1 - 2 phi_i) + (phi_{i+1} - 2 phi_i + phi_{i-1})/dx^2``;
* the flux ``F = phi j_s`` lives on half points,
  ``F_{i+1/2} = -M_{i+1/2} [c_{i+1/2} (mu_{i+1} - mu_i) + (sigma_{i+1} - sigma_i)] / dx`` with
  ``phi_{i+1/2} = (phi_i + phi_{i+1})/2``, ``M = phi (1 - phi)``, ``c = phi_{i+1/2}`` for flux
  form A and ``c = 1`` for form B; ``phi_t,i = (F_{i+1/2} - F_{i-1/2}) / dx``;
* the elastic driving is the stress ``sigma`` of the treatment (or the local ``W'(J)``);
  the flux form's mobility ``M`` and weight ``c`` replace ``phi (1 - phi)`` and ``c`` above;
* for local elasticity with flux form A the elastic driving ``sigma_x`` is written as
  ``-phi p_x`` with the elastic pressure ``p = (W - J W') / phi0`` (an identity of the
  continuous model), which makes the semi-discrete system an exact gradient flow of the
  discrete free energy :meth:`Discretisation.free_energy`;
* the reference-frame Helmholtz operators ``(1 - ell^2 d_X^2)``, ``d_X = J d_x``, are
  ``u_i - ell^2 J_i [J_{i+1/2} (u_{i+1} - u_i) - J_{i-1/2} (u_i - u_{i-1})] / dx^2`` with
  ``J_{i+1/2} = (J_i + J_{i+1}) / 2``.

Unknowns are interleaved: field ``f`` at point ``i`` has index ``i * n_fields + f``. The
Jacobian ``df/dy`` is cyclic block-banded with block half-bandwidth 2 and is returned as an
array ``blocks[i, d + 2, r, q] = d f_{i, r} / d y_{(i + d) mod N, q}``.
"""

from .core import BLOCK_HALF_BANDWIDTH, Discretisation
from .kernels import compiled_kernels
from .reference import reference_jacobian, reference_rhs

__all__ = [
    "Discretisation", "BLOCK_HALF_BANDWIDTH", "compiled_kernels", "reference_rhs",
    "reference_jacobian",
]
