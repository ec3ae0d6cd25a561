r"""The periodic reference grid of the 2D model and its Fourier-multiplier operators.

The reference cell :math:`[0, L_1)\times[0, L_2)` carries :math:`N_1\times N_2` points
:math:`X_{ij} = (i h_1, j h_2)`, :math:`h_a = L_a/N_a`. Every operator of the discretisation is a
Fourier multiplier on this grid (pseudo-spectral collocation, ``docs/model2d.md`` section 8):

* the derivative :math:`D_a` along :math:`X_a` multiplies by :math:`i\kappa_a`, the wavenumber
  :math:`K_a = 2\pi m/L_a` with the Nyquist wavenumber set to zero, so that :math:`D_a` is a real,
  antisymmetric operator (:math:`D_a^T = -D_a`) and :math:`D_1D_2 = D_2D_1`. These two
  properties make the discrete Piola identity :math:`D\cdot\operatorname{cof}(\bar F + Du) = 0`,
  the null Lagrangian :math:`\sum\det(\bar F + Du) = N\det\bar F` and the discrete
  integration by parts exact, which is what conserves the cell volume and makes the scheme a
  discrete gradient flow;
* the non-local kernel :math:`g = (1 - \ell^2\Delta_X)^{-1}` multiplies by
  :math:`E(K) = 1/(1 + \ell^2|K|^2)` (the full wavenumbers): symmetric, positive, mean-preserving.

Fields go through ``rfft2``; complex fields (the complex-step derivatives of the solver) part by
part, so that both parts see the same real operator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..parameters import ParameterError

__all__ = ["ReferenceGrid", "grid_from_spacing", "grid_scale_fraction", "RESOLVED_GRID_SCALE_FRACTION"]

#: smallest number of grid points per axis
MIN_POINTS = 8


def _check_length(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number: it must be a finite length > 0") from None
    if not (np.isfinite(v) and v > 0.0):
        raise ParameterError(f"{name} = {value!r} is out of range: it must be a finite length > 0")
    return v


def _check_points(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name} = {value!r} is not an integer: it must be an integer >= {MIN_POINTS}")
    if value < MIN_POINTS:
        raise ParameterError(f"{name} = {value!r} is out of range: it must be an integer >= {MIN_POINTS}")
    return int(value)


def _wavenumbers(n: int, length: float, half: bool) -> tuple[NDArray, NDArray]:
    """(K, kappa): full wavenumbers and derivative wavenumbers (Nyquist zeroed)."""
    m = np.fft.rfftfreq(n, 1.0 / n) if half else np.fft.fftfreq(n, 1.0 / n)
    K = 2.0 * np.pi * m / length
    kappa = K.copy()
    if n % 2 == 0:
        kappa[np.abs(m) == n // 2] = 0.0
    return K, kappa


@dataclass(frozen=True)
class ReferenceGrid:
    """A periodic reference grid with ``shape = (N1, N2)`` points on ``[0, L1) x [0, L2)``."""

    L1: float
    L2: float
    N1: int
    N2: int
    ell: float = 0.0
    _ops: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "L1", _check_length("L1", self.L1))
        object.__setattr__(self, "L2", _check_length("L2", self.L2))
        object.__setattr__(self, "N1", _check_points("N1", self.N1))
        object.__setattr__(self, "N2", _check_points("N2", self.N2))
        ell = float(self.ell)
        if not (np.isfinite(ell) and ell >= 0.0):
            raise ParameterError(f"ell = {self.ell!r} is out of range: it must be >= 0")
        object.__setattr__(self, "ell", ell)
        for kind, half in (("real", True), ("complex", False)):
            K1, k1 = _wavenumbers(self.N1, self.L1, False)
            K2, k2 = _wavenumbers(self.N2, self.L2, half)
            K1, k1 = K1[:, None], k1[:, None]
            K2, k2 = K2[None, :], k2[None, :]
            self._ops[kind] = {
                "K1": K1, "K2": K2, "kappa1": k1, "kappa2": k2,
                "d1": 1j * k1, "d2": 1j * k2,
                "E": 1.0 / (1.0 + ell * ell * (K1 * K1 + K2 * K2)),
            }

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return (self.N1, self.N2)

    @property
    def size(self) -> int:
        return self.N1 * self.N2

    @property
    def spacing(self) -> tuple[float, float]:
        return (self.L1 / self.N1, self.L2 / self.N2)

    @property
    def cell_area(self) -> float:
        """Reference area of one grid cell, :math:`h_1h_2`."""
        return self.L1 * self.L2 / self.size

    @property
    def X(self) -> NDArray:
        return np.arange(self.N1) * (self.L1 / self.N1)

    @property
    def Y(self) -> NDArray:
        return np.arange(self.N2) * (self.L2 / self.N2)

    def coordinates(self) -> tuple[NDArray, NDArray]:
        """Reference coordinates ``(X1, X2)`` of every point, each of shape ``(N1, N2)``."""
        return np.meshgrid(self.X, self.Y, indexing="ij")

    def operators(self, kind: str = "real") -> dict[str, NDArray]:
        """Multipliers ``K1, K2`` (full), ``kappa1, kappa2`` (derivatives), ``d1, d2`` (i kappa)
        and ``E`` on the ``rfft2`` (``"real"``) or ``fft2`` (``"complex"``) frequency grid."""
        return self._ops[kind]

    # ------------------------------------------------------------------ transforms
    # Complex fields (complex-step derivatives) are transformed part by part: an FFT of a
    # complex array mixes its real and imaginary parts at round-off, which would swamp an
    # imaginary part of size 1e-30.
    def gradient(self, a: NDArray) -> tuple[NDArray, NDArray]:
        """:math:`(D_1a, D_2a)`."""
        if np.iscomplexobj(a):
            r1, r2 = self.gradient(a.real)
            i1, i2 = self.gradient(a.imag)
            return r1 + 1j * i1, r2 + 1j * i2
        ops = self._ops["real"]
        a_hat = np.fft.rfft2(a)
        return (np.fft.irfft2(ops["d1"] * a_hat, s=self.shape),
                np.fft.irfft2(ops["d2"] * a_hat, s=self.shape))

    def divergence(self, v1: NDArray, v2: NDArray) -> NDArray:
        """:math:`D_1v_1 + D_2v_2` (:math:`= -D^Tv`)."""
        if np.iscomplexobj(v1) or np.iscomplexobj(v2):
            v1, v2 = np.asarray(v1, dtype=complex), np.asarray(v2, dtype=complex)
            return self.divergence(v1.real, v2.real) + 1j * self.divergence(v1.imag, v2.imag)
        ops = self._ops["real"]
        return np.fft.irfft2(ops["d1"] * np.fft.rfft2(v1) + ops["d2"] * np.fft.rfft2(v2), s=self.shape)

    def smooth(self, a: NDArray) -> NDArray:
        """:math:`g a = (1 - \\ell^2\\Delta)^{-1}a` (identity for ``ell = 0``)."""
        if self.ell == 0.0:
            return a
        if np.iscomplexobj(a):
            return self.smooth(a.real) + 1j * self.smooth(a.imag)
        return np.fft.irfft2(self._ops["real"]["E"] * np.fft.rfft2(a), s=self.shape)

    def derivatives_and_smoothed(self, a: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """:math:`(D_1a, D_2a, D_1ga, D_2ga)` from one forward transform."""
        if np.iscomplexobj(a):
            re, im = self.derivatives_and_smoothed(a.real), self.derivatives_and_smoothed(a.imag)
            return tuple(x + 1j * y for x, y in zip(re, im))
        ops = self._ops["real"]
        a_hat = np.fft.rfft2(a)
        d1, d2 = ops["d1"] * a_hat, ops["d2"] * a_hat
        inv = lambda x: np.fft.irfft2(x, s=self.shape)  # noqa: E731
        out1, out2 = inv(d1), inv(d2)
        if self.ell == 0.0:
            return out1, out2, out1, out2
        return out1, out2, inv(ops["E"] * d1), inv(ops["E"] * d2)


def grid_from_spacing(L: tuple[float, float], dx: float | tuple[float, float], ell: float) -> ReferenceGrid:
    """The grid with the point counts that give reference spacings closest to ``dx`` (even counts)."""
    L1 = _check_length("L1", L[0])
    L2 = _check_length("L2", L[1])
    dxs = (dx, dx) if np.ndim(dx) == 0 else tuple(dx)
    if len(dxs) != 2:
        raise ParameterError(f"dx = {dx!r} must be one spacing or a pair (dx1, dx2)")
    counts = []
    for name, length, h in (("dx1", L1, dxs[0]), ("dx2", L2, dxs[1])):
        h = _check_length(name if np.ndim(dx) else "dx", h)
        n = max(MIN_POINTS, 2 * int(round(length / h / 2.0)))
        counts.append(n)
    return ReferenceGrid(L1, L2, counts[0], counts[1], ell)


#: a pattern whose swelling has a larger grid-scale share (:func:`grid_scale_fraction`) is
#: reported as not resolved by its reference grid (``gelphase show``, the report of
#: ``gelphase reproduce``)
RESOLVED_GRID_SCALE_FRACTION = 0.01


def grid_scale_fraction(a: NDArray) -> float:
    r"""The fraction of the variation of ``a`` carried by the grid scale:

    .. math:: \Big(\sum_{\max(|m_1|/N_1,\,|m_2|/N_2)\,\ge\,1/3}|\hat a_m|^2 \Big/
              \sum_{m\ne0}|\hat a_m|^2\Big)^{1/2},

    the share of the root-mean-square deviation of ``a`` from its mean in the Fourier modes of
    the outer third of the grid's wavenumbers along either axis (``a_hat`` its discrete
    Fourier transform). Small for a field the grid resolves (``tanh(3 sin(2 pi X / 16))`` on 32
    points, an interface over about three points, gives 0.004), of order one for white noise
    (about ``sqrt(5/9)``, the share of such modes) or for structure one or two points wide; 0
    for a uniform field (variation below round-off of its mean)."""
    a = np.asarray(a, dtype=float)
    if a.ndim != 2:
        raise ParameterError(f"a field on the reference grid has 2 dimensions, not {a.ndim} "
                             f"(shape {a.shape})")
    n1, n2 = a.shape
    power = np.abs(np.fft.fft2(a)) ** 2
    mean_power = float(power[0, 0])
    power[0, 0] = 0.0
    total = float(power.sum())
    if not np.isfinite(total):
        return float("nan")
    if total <= 1e-28 * mean_power * a.size or total == 0.0:
        return 0.0
    m1 = np.abs(np.fft.fftfreq(n1, 1.0 / n1))[:, None] / n1
    m2 = np.abs(np.fft.fftfreq(n2, 1.0 / n2))[None, :] / n2
    outer = np.maximum(m1, m2) >= 1.0 / 3.0
    return float(np.sqrt(power[outer].sum() / total))

