"""Power-law fits in log-log: :class:`PowerLaw`, :func:`fit_power_law`."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PowerLaw", "fit_power_law"]


@dataclass(frozen=True)
class PowerLaw:
    """A fitted power law ``y = prefactor * x^exponent`` (least squares in log-log).

    Attributes
    ----------
    exponent, prefactor : float
    exponent_error : float
        Standard error of the exponent (NaN for two points).
    n : int
        Number of points fitted.
    x_range : (float, float)
        Range of the fitted x values.
    """

    exponent: float
    prefactor: float
    exponent_error: float
    n: int
    x_range: tuple[float, float]

    def __call__(self, x: ArrayLike) -> NDArray:
        return self.prefactor * np.asarray(x, dtype=float) ** self.exponent

    def summary(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def fit_power_law(x: ArrayLike, y: ArrayLike, *, x_range: tuple[float, float] | None = None
                  ) -> PowerLaw:
    """Least-squares fit of ``log y = log c + a log x`` over finite positive points.

    Parameters
    ----------
    x, y : array
        Data; non-finite or non-positive points are dropped.
    x_range : (float, float), optional
        Fit only points with x in this closed range.

    Returns
    -------
    PowerLaw
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if x_range is not None:
        ok &= (x >= x_range[0]) & (x <= x_range[1])
    if np.count_nonzero(ok) < 2:
        raise ValueError("a power-law fit needs at least two finite positive points")
    lx, ly = np.log(x[ok]), np.log(y[ok])
    A = np.vstack([lx, np.ones_like(lx)]).T
    coef, *_ = np.linalg.lstsq(A, ly, rcond=None)
    n = lx.size
    if n > 2:
        resid = ly - A @ coef
        s2 = float(resid @ resid) / (n - 2)
        cov = s2 * np.linalg.inv(A.T @ A)
        err = math.sqrt(max(cov[0, 0], 0.0))
    else:
        err = math.nan
    return PowerLaw(float(coef[0]), float(math.exp(coef[1])), err, n,
                    (float(x[ok].min()), float(x[ok].max())))
