"""Start profiles of the steady-state solver: :func:`initial_guess`.

A tanh droplet between coexisting fractions of the local free energy, or a cosine at the period
with a Landau estimate of its amplitude; both reflection-symmetric with the exact mean.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .. import stability as st
from ..parameters import Parameters
from .model import coexisting_fractions

__all__ = ["initial_guess"]


def initial_guess(
    params: Parameters,
    period: float,
    n_points: int,
    kind: Literal["tanh", "cosine"] = "tanh",
    *,
    amplitude: float | None = None,
    width: float | None = None,
    centre: float = 0.0,
) -> NDArray[np.float64]:
    """A reflection-symmetric start profile on one period, with mean exactly ``phi_mean``.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    period : float
        Period lambda.
    n_points : int
        Grid points on the period.
    kind : {"tanh", "cosine"}
        ``"tanh"``: one network-poor droplet centred at ``x = 0`` with two tanh interfaces between
        the coexisting fractions of the local free energy (:func:`coexisting_fractions`; the
        Flory-Huggins binodal when the elastic one does not exist), its size fixed by the mean.
        ``"cosine"``: ``phi_mean - A cos(2 pi x / lambda)`` with ``A`` from ``amplitude`` or
        a rough Landau estimate ``A^2 = 8 h(k^2) / f''''(phi_mean)`` from the reduced growth
        rate ``h`` at ``k = 2 pi / lambda`` (:mod:`gelphase.stability`).
    amplitude : float, optional
        Amplitude of the cosine (or, for tanh, half the jump, overriding the coexisting values).
    width : float, optional
        Interface width of the tanh profile (default from the curvature of the free energy).
    centre : float
        Droplet centre in units of dx (0: on the grid point ``x = 0``; 0.5: on ``x = dx/2``).

    Returns
    -------
    numpy.ndarray
        phi at ``x_i = i lambda / N``.
    """
    n = int(n_points)
    x = np.arange(n) * (period / n)
    xc = (x - centre * period / n) % period
    s = np.minimum(xc, period - xc)  # distance from the droplet centre, symmetric
    pb = params.phi_mean
    if kind == "cosine":
        if amplitude is None:
            k = 2.0 * np.pi / period
            coef = st.dispersion_coefficients(params)
            h = float(coef.reduced(k * k))
            # Landau estimate: A^2 ~ h / (quartic coefficient f''''/8 of Flory-Huggins)
            f4 = 2.0 / pb**3 + 2.0 / (1.0 - pb) ** 3
            amplitude = math.sqrt(max(h, 1e-3) * 8.0 / f4)
        amplitude = min(float(amplitude), 0.95 * min(pb, 1.0 - pb))
        return pb - amplitude * np.cos(2.0 * np.pi * xc / period)
    if kind != "tanh":
        raise ValueError(f"kind = {kind!r}: choose 'tanh' or 'cosine'")
    phases = coexisting_fractions(params, elastic=params.ell == 0.0)
    if phases is None or not (phases[0] < pb < phases[1]):
        phases = coexisting_fractions(params, elastic=False)
    if phases is None or not (phases[0] < pb < phases[1]):
        return initial_guess(params, period, n, "cosine", amplitude=amplitude, centre=centre)
    lo, hi = phases
    if amplitude is not None:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - amplitude, mid + amplitude
    if width is None:
        curv = max(2.0 * params.chi - 4.0, 0.2)
        width = 1.0 / math.sqrt(curv) * 1.5
    # droplet half-width by bisection on the mean, then the exact mean by a shift
    width = min(width, 0.15 * period)

    def profile(h: float) -> NDArray:
        return lo + (hi - lo) * 0.5 * (1.0 + np.tanh((s - h) / width))

    a, b = 0.0, 0.5 * period
    for _ in range(100):
        h = 0.5 * (a + b)
        if profile(h).mean() > pb:
            a = h
        else:
            b = h
    phi = profile(0.5 * (a + b))
    return phi + (pb - phi.mean())
