"""Declarations of model parameters: the one place where a parameter's name, meaning,
default and valid range are written down.

A :class:`NumberSpec` or :class:`ChoiceSpec` is declared once (the core parameters in
:mod:`gelphase.parameters`, a law's own parameters in its file under ``model/laws/``); the
:class:`~gelphase.Parameters` class, the command-line options, run-file and sweep validation,
the vectorised checks of :mod:`gelphase.stability` and the documentation tables are all derived
from these declarations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ParameterError", "NumberSpec", "ChoiceSpec", "REQUIRED", "check_real"]


class ParameterError(ValueError):
    """Raised when a parameter is missing, unknown or outside its valid range."""


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: default of a parameter that must be given
REQUIRED: Any = _Required()


def check_real(name: str, value: Any) -> float:
    """``float(value)`` for a finite real number; :class:`ParameterError` naming ``name`` else."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        if isinstance(value, np.generic) and np.isrealobj(value) and value.ndim == 0 \
                and not isinstance(value, np.bool_):
            value = float(value)
        else:
            raise ParameterError(f"{name} = {value!r} is not a real number")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{name} = {value} is not finite: a finite real number is required")
    return value


def _first_bad(arr: NDArray, bad: NDArray) -> Any:
    value = np.asarray(arr).ravel()[np.asarray(bad).ravel()][0]
    return value.item() if hasattr(value, "item") else value


@dataclass(frozen=True)
class NumberSpec:
    """A real-valued parameter.

    Parameters
    ----------
    name : str
        Attribute name, e.g. ``"phi_mean"``.
    symbol : str
        How the documentation writes it (plain text), e.g. ``"phi_mean"`` or ``"J_m"``.
    description : str
        One line saying what it is.
    default : float, None or REQUIRED
        ``REQUIRED`` for a parameter that must be given; ``None`` for a parameter that only some
        model choices use (a law's own parameter).
    rule : str
        The valid range in words, used in error messages, e.g. ``"G must be >= 0"``.
    valid : callable
        Vectorised test ``valid(array) -> bool array`` of the range.
    """

    name: str
    symbol: str
    description: str
    default: Any
    rule: str = ""
    valid: Callable[[NDArray], NDArray] | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def check(self, value: Any) -> float:
        """Validate one value (finite real number in range); return it as a float."""
        value = check_real(self.name, value)
        if self.valid is not None and not bool(self.valid(np.asarray(value))):
            raise ParameterError(f"{self.name} = {value} is out of range: {self.rule}")
        return value

    def check_array(self, value: Any) -> NDArray:
        """Validate an array of values element-wise; return it as a float array."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{self.name} = {value!r} is not a real number") from None
        finite = np.isfinite(arr)
        if not np.all(finite):
            raise ParameterError(
                f"{self.name} = {_first_bad(arr, ~finite)} is not finite: a finite real number "
                "is required"
            )
        if self.valid is not None:
            good = np.asarray(self.valid(arr))
            if not np.all(good):
                raise ParameterError(
                    f"{self.name} = {_first_bad(arr, ~good)} is out of range: {self.rule}"
                )
        return arr


@dataclass(frozen=True)
class ChoiceSpec:
    """A parameter that names a registered model choice (a law, a flux form, a treatment).

    ``choices`` is called each time (the registries may grow after import).
    """

    name: str
    description: str
    default: str
    what: str
    choices: Callable[[], tuple[str, ...]]

    required = False
    symbol = property(lambda self: self.name)

    def check(self, value: Any) -> str:
        allowed = self.choices()
        if not isinstance(value, str) or value not in allowed:
            raise ParameterError(
                f"{self.name} = {value!r} is not a known {self.what}: choose one of {allowed}"
            )
        return value

    def check_array(self, value: Any) -> NDArray:
        allowed = self.choices()
        arr = np.asarray(value)
        good = np.isin(arr, allowed)
        if not np.all(good):
            raise ParameterError(
                f"{self.name} = {_first_bad(arr, ~good)!r} is not a known {self.what}: choose "
                f"one of {allowed}"
            )
        return arr
