r"""The setting of the two-dimensional model: reference cell, base states, parameter rules.

The network deforms as :math:`x = \bar F X + u(X, t)` on a periodic reference cell, with ``u``
periodic and the mean deformation gradient :math:`\bar F` prescribed (``docs/model2d.md``,
section 1). Two homogeneous base states of mean swelling :math:`\bar J = \phi_0/\bar\phi`:

``"isotropic"``
    :math:`\bar F = \sqrt{\bar J}\,I`, a freely (isotropically) swollen gel held at its volume;
``"confined"``
    :math:`\bar F = \mathrm{diag}(\bar J, 1)`, swollen along :math:`X_1` only and laterally
    confined: the setting of gelphase's 1D model (for fields independent of :math:`X_2`).

Both are diagonal, :math:`\bar F = \mathrm{diag}(\mu_1, \mu_2)` (:func:`principal_stretches`).

Parameter rules of the 2D model (:func:`resolve_parameters`): the parameters are those of
:class:`~gelphase.Parameters`; the flux must be ``"A"`` (the dynamics is Onsager's gradient flow;
form B is not a gradient flow and has no 2D form), the stress ``"variational"`` (the paper's
non-variational stress has no unique 2D form; it is the default when ``stress`` is not given),
the law must have a 2D form (``NetworkLaw.two_dimensional``) and the base state must be in its
admissible set (Gent: :math:`\bar F:\bar F - 2 < J_m`, i.e. :math:`2(\bar J - 1) < J_m`
isotropic and :math:`\bar J^2 - 1 < J_m` confined).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model.laws import get_law
from ..parameters import ParameterError, Parameters, numeric_parameters
from ..stability import merge_parameters

__all__ = [
    "DEFAULT_COUPLE_MODULUS", "BASE_STATES", "DIRECTIONS", "check_base", "check_direction", "principal_stretches",
    "mean_deformation", "resolve_parameters", "check_nonnegative", "single_run_values",
]

#: default couple-stress modulus eta of the network rotation gradient (docs/model2d.md,
#: section 9): the 2D solver's and the 2D stability analysis' default
DEFAULT_COUPLE_MODULUS = 1.0

#: the homogeneous base states of the 2D cell
BASE_STATES: tuple[str, ...] = ("isotropic", "confined")
#: the reference axes a wavevector may be given along (``direction``)
DIRECTIONS: tuple[int, ...] = (1, 2)

_BASE_TEXT = {
    "isotropic": "Fbar = sqrt(J) I",
    "confined": "Fbar = diag(J, 1)",
}


def check_base(base: Any) -> str:
    """The base-state name, validated (:class:`ParameterError` otherwise)."""
    if not isinstance(base, str) or base not in BASE_STATES:
        raise ParameterError(
            f"base = {base!r} is not a known base state: choose one of {BASE_STATES} "
            "(isotropic: Fbar = sqrt(J) I, confined: Fbar = diag(J, 1))"
        )
    return base


def check_direction(direction: Any) -> int:
    """The reference axis 1 or 2, validated (:class:`ParameterError` otherwise)."""
    if isinstance(direction, bool) or direction not in DIRECTIONS:
        raise ParameterError(
            f"direction = {direction!r} is not a reference axis: choose 1 (X1) or 2 (X2)"
        )
    return int(direction)


def principal_stretches(base: str, J_mean: ArrayLike) -> tuple[NDArray, NDArray]:
    r"""``(mu1, mu2)``: the mean deformation is :math:`\bar F = \mathrm{diag}(\mu_1, \mu_2)`."""
    base = check_base(base)
    J = np.asarray(J_mean, dtype=float)
    if base == "isotropic":
        root = np.sqrt(J)
        return root, root
    return J, np.ones_like(J)


def mean_deformation(base: str, J_mean: ArrayLike) -> NDArray:
    r"""The mean deformation gradient :math:`\bar F` (shape ``(..., 2, 2)``) of a base state."""
    mu1, mu2 = principal_stretches(base, J_mean)
    F = np.zeros(np.shape(mu1) + (2, 2))
    F[..., 0, 0] = mu1
    F[..., 1, 1] = mu2
    return F


def _first(arr: NDArray, bad: NDArray) -> Any:
    arr = np.broadcast_to(arr, np.broadcast_shapes(np.shape(arr), np.shape(bad)))
    value = np.asarray(arr)[np.broadcast_to(bad, arr.shape)].ravel()[0]
    return value.item() if hasattr(value, "item") else value


def resolve_parameters(
    params: Parameters | Mapping[str, Any] | None,
    overrides: Mapping[str, Any],
    *,
    base: str,
    required: tuple[str, ...] = ("phi_mean", "chi"),
) -> dict[str, NDArray]:
    """Merge, complete and validate parameters for the 2D model; a dict of numpy arrays.

    ``params`` is a :class:`~gelphase.Parameters` object, a mapping of parameter names to
    values (arrays allowed) or None; ``overrides`` take precedence. Ranges and defaults are those
    of :class:`~gelphase.Parameters`, except that ``stress`` defaults to ``"variational"``; the
    2D rules of the module docstring raise :class:`ParameterError` naming the parameter, its
    value and the reason. A law's own parameters are NaN where another law is selected.
    """
    base = check_base(base)
    out = merge_parameters(params, overrides, required, defaults={"stress": "variational"})

    bad = out["flux"] != "A"
    if np.any(bad):
        raise ParameterError(
            f"flux = {_first(out['flux'], bad)!r} is not available in two dimensions: the 2D "
            "dynamics is Onsager's gradient flow, which is flux form 'A'; form 'B' is not a "
            "gradient flow and has no 2D form"
        )
    bad = out["stress"] != "variational"
    if np.any(bad):
        raise ParameterError(
            f"stress = {_first(out['stress'], bad)!r} is not available in two dimensions: the "
            "paper's non-variational stress has no unique 2D form; use stress = 'variational'"
        )
    rheology = out["rheology"]
    J_mean = out["phi0"] / out["phi_mean"]
    mu1, mu2 = principal_stretches(base, J_mean)
    y = mu1 * mu1 + mu2 * mu2 - 2.0  # Fbar:Fbar - 2 = I1 - 3 of the base state
    for law_name in np.unique(rheology):
        law = get_law(str(law_name))
        if not law.two_dimensional:
            raise ParameterError(
                f"rheology = {str(law_name)!r} has no two-dimensional form (its NetworkLaw "
                "defines no energy_2d / nonlocal_energy_2d)"
            )
        for spec in law.parameters:
            if spec.name not in out:
                raise ParameterError(
                    f"rheology = {str(law_name)!r} needs {spec.name} ({spec.description})"
                )
        selected = rheology == law_name
        with np.errstate(invalid="ignore"):
            ok = np.asarray(law.admissible_2d(y, J_mean, J_mean, law.arguments(out))) | ~selected
        if not np.all(ok):
            raise ParameterError(
                f"the homogeneous state is not admissible for rheology = {str(law_name)!r} in "
                f"two dimensions ({law.admissible_rule_2d}) at base = {base!r} "
                f"({_BASE_TEXT[base]}): Fbar:Fbar - 2 = {_first(y, ~ok):.6g} at "
                f"J_mean = phi0/phi_mean = {_first(J_mean, ~ok):.6g}"
            )
    for name in numeric_parameters():
        out.setdefault(name, np.asarray(np.nan))
    return out


def check_nonnegative(name: str, value: Any) -> float:
    """``value`` as a finite float ``>= 0`` (:class:`ParameterError` naming ``name`` otherwise)."""
    try:
        x = float(value) if np.ndim(value) == 0 else np.nan
    except (TypeError, ValueError):
        x = np.nan
    if not (np.isfinite(x) and x >= 0.0):
        raise ParameterError(f"{name} = {value!r} is out of range: it must be a finite number >= 0")
    return x


def single_run_values(params: Parameters | Mapping[str, Any] | None, base: str, ell: float) -> dict[str, Any]:
    """The resolved parameters of one 2D run as Python scalars (:func:`resolve_parameters`),
    checked for what a discretisation needs: one value per parameter, ``G > 0`` and the grid's
    ``ell`` equal to the parameters' (:class:`ParameterError` otherwise)."""
    v = resolve_parameters(params, {}, base=base)
    for name, value in v.items():
        if np.ndim(value) != 0:
            raise ParameterError(f"{name} = {value!r}: a 2D run takes one value per parameter")
    values = {k: (x.item() if hasattr(x, "item") else x) for k, x in v.items()}
    if not values["G"] > 0.0:
        raise ParameterError(
            f"G = {values['G']!r} is out of range for a 2D run: it must be > 0 (for G = 0 "
            "the isochoric displacements are undetermined, docs/model2d.md section 3)"
        )
    if float(ell) != float(values["ell"]):
        raise ParameterError(f"grid ell = {ell} differs from the parameters' ell = {values['ell']}")
    return values
