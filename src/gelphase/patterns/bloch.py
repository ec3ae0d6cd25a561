"""Bloch stability of one pattern: :func:`bloch_growth_rates`, :func:`pattern_stability`.

Perturbations ``exp(i q x) p(x)``, ``p`` of period ``lambda``, see the Jacobian on one period with
the entries that wrap around multiplied by ``exp(+- i q lambda)``. ``q = 2 pi j/(m lambda)``,
``j = 0..m-1``, are the perturbations spanning ``m`` periods; ``q`` and ``-q`` give conjugate
spectra, so ``q in [0, pi/lambda]`` suffices. Growth rates: eigenvalues of the Schur complement
``A(q) = J_pp - J_pa J_aa^{-1} J_ap`` (dense), or those nearest a shift above the rightmost one of
``J(q) v = s M v`` by shift-invert Arnoldi (sparse). At ``q = 0`` the mass mode and the
translation mode are removed. The repelled grid image is replaced by the pinned one, since
otherwise the small-``q`` phase modes inherit its spurious positive pinning rate. A period is
stable if every growth rate is below ``tol``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..parameters import ParameterError
from .model import PatternError
from .newton import steady_state
from .state import PatternState

__all__ = ["BlochSpectrum", "PatternStability", "bloch_wavenumbers", "bloch_growth_rates",
           "pattern_stability"]


def _twisted_jacobian(state: PatternState, theta: float) -> sp.csr_matrix:
    """Jacobian on one period for Bloch perturbations with phase ``theta = q lambda`` per period.

    Entries coupling across the periodic wrap are multiplied by ``exp(+- i theta)``.
    Real for ``theta`` in {0, pi}.
    """
    blocks = state.disc.jacobian(state.y)
    n, w, b, _ = blocks.shape
    half = (w - 1) // 2
    i, d, r, c = np.meshgrid(np.arange(n), np.arange(w), np.arange(b), np.arange(b), indexing="ij")
    k = i + d - half
    wrap = np.floor_divide(k, n)
    rows = (i * b + r).ravel()
    cols = ((k % n) * b + c).ravel()
    if theta == 0.0:
        data = blocks.ravel()
    elif theta == math.pi:
        data = (blocks * np.where(wrap % 2 == 0, 1.0, -1.0)).ravel()
    else:
        data = (blocks * np.exp(1j * theta * wrap)).ravel()
    return sp.csr_matrix((data, (rows, cols)), shape=(n * b, n * b))


def _reduced_matrix(state: PatternState, theta: float) -> NDArray:
    """Schur complement ``A = J_pp - J_pa J_aa^{-1} J_ap`` (dense), the ODE matrix for phi."""
    J = _twisted_jacobian(state, theta)
    b = state.disc.n_fields
    n = state.n_points
    if b == 1:
        return J.toarray()
    p_idx = np.arange(n) * b
    a_idx = np.setdiff1d(np.arange(n * b), p_idx)
    Jc = J.tocsc()
    Jpp = Jc[p_idx][:, p_idx].toarray()
    Jpa = Jc[p_idx][:, a_idx]
    Jap = Jc[a_idx][:, p_idx].toarray()
    Jaa = Jc[a_idx][:, a_idx].tocsc()
    X = spla.splu(Jaa).solve(Jap)
    return Jpp - Jpa @ X


@dataclass(frozen=True)
class BlochSpectrum:
    """Leading growth rates of Bloch perturbations with wavenumber ``q`` of one pattern.

    Attributes
    ----------
    q : float
        Bloch wavenumber (``q lambda`` is the phase advance per period).
    growth_rates : numpy.ndarray
        Complex growth rates, largest real part first (the neutral modes excluded).
    excluded : dict
        At ``q = 0``: ``{"mass": s, "translation": s}``, the rates of the removed modes (the
        translation rate is the grid's pinning of the pattern, zero in the continuum).
    """

    q: float
    growth_rates: NDArray[np.complex128]
    excluded: dict[str, complex] = field(default_factory=dict)

    @property
    def max_growth(self) -> float:
        """Largest real part of the growth rates."""
        return float(np.max(self.growth_rates.real)) if self.growth_rates.size else -math.inf


def _growth_bound(state: PatternState) -> float:
    """A shift above the rightmost eigenvalue: the largest local spinodal growth rate."""
    p = state.params
    phi = np.linspace(state.phi_min, state.phi_max, 201)
    Df = 2.0 * p.chi - 1.0 / phi - 1.0 / (1.0 - phi)
    flux = p.flux_form
    pref = flux.mobility(phi) * flux.mu_weight(phi)
    return float(max(np.max(pref * np.maximum(Df, 0.0) ** 2 / 4.0), 0.0))


def _neutral_modes(values: NDArray, phi_vectors: NDArray, state: PatternState) -> tuple[int, int]:
    """Indices of the mass mode (non-zero mean) and translation mode (overlap with phi_x)."""
    n = phi_vectors.shape[0]
    norms = np.linalg.norm(phi_vectors, axis=0) + 1e-300
    mean_part = np.abs(phi_vectors.sum(axis=0)) / (math.sqrt(n) * norms)
    i_mass = int(np.argmax(mean_part))
    phi = state.phi
    phix = np.roll(phi, -1) - np.roll(phi, 1)
    overlap = np.abs(phix.conj() @ phi_vectors) / (np.linalg.norm(phix) * norms)
    overlap[i_mass] = -1.0
    i_trans = int(np.argmax(overlap))
    return i_mass, i_trans


def bloch_growth_rates(
    state: PatternState,
    q: float,
    *,
    n_modes: int = 6,
    method: Literal["auto", "dense", "sparse"] = "auto",
    shift: float | None = None,
) -> BlochSpectrum:
    """Growth rates of perturbations ``exp(i q x) p(x)``, p of period lambda, of a pattern.

    Parameters
    ----------
    state : PatternState
        A steady pattern.
    q : float
        Bloch wavenumber; only ``q mod 2 pi/lambda`` matters and ``-q`` gives the conjugate
        spectrum. ``q = 2 pi j / (m lambda)`` are the perturbations spanning ``m`` periods.
    n_modes : int
        Number of leading growth rates returned.
    method : {"auto", "dense", "sparse"}
        ``"dense"``: all eigenvalues of the Schur-reduced matrix ``A(q)``; ``"sparse"``:
        shift-invert Arnoldi for the generalised problem ``J(q) v = s M v`` about a shift above
        the rightmost eigenvalue (so the eigenvalues nearest it are the leading ones);
        ``"auto"``: dense for N <= 128.
    shift : float, optional
        Shift of the sparse method (default: an upper estimate of the largest growth rate).

    Returns
    -------
    BlochSpectrum
    """
    theta = float(q) * state.period
    theta = math.remainder(theta, 2.0 * math.pi)
    if abs(theta) < 1e-14:
        theta = 0.0
    if abs(abs(theta) - math.pi) < 1e-14:
        theta = math.pi
    at_zero = theta == 0.0
    n = state.n_points
    b = state.disc.n_fields
    if method == "auto":
        method = "dense" if n <= 128 else "sparse"
    excluded: dict[str, complex] = {}
    if method == "dense":
        A = _reduced_matrix(state, theta)
        if at_zero:
            values, vectors = np.linalg.eig(A)
            i_mass, i_trans = _neutral_modes(values, vectors, state)
            excluded = {"mass": complex(values[i_mass]), "translation": complex(values[i_trans])}
            values = np.delete(values, [i_mass, i_trans])
        else:
            values = np.linalg.eigvals(A)
    elif method == "sparse":
        J = _twisted_jacobian(state, theta).tocsc()
        M = sp.diags(state.disc.mass_diagonal).tocsc()
        sigma = (_growth_bound(state) + 1e-3) * 1.5 if shift is None else float(shift)
        dtype = float if theta in (0.0, math.pi) else complex
        lu = spla.splu((J - sigma * M).astype(dtype).tocsc())
        op = spla.LinearOperator(J.shape, matvec=lambda v: lu.solve(M @ v), dtype=dtype)
        k = min(n_modes + (2 if at_zero else 0) + 2, J.shape[0] - 2)
        theta_ev, vecs = spla.eigs(op, k=k, which="LM", tol=1e-13, maxiter=20 * J.shape[0])
        keep = np.abs(theta_ev) > 0
        values = sigma + 1.0 / theta_ev[keep]
        vecs = vecs[:, keep]
        if at_zero:
            i_mass, i_trans = _neutral_modes(values, vecs[::b], state)
            excluded = {"mass": complex(values[i_mass]), "translation": complex(values[i_trans])}
            values = np.delete(values, [i_mass, i_trans])
    else:
        raise ValueError(f"method = {method!r}: choose 'auto', 'dense' or 'sparse'")
    values = values[np.argsort(-values.real)][:n_modes]
    return BlochSpectrum(float(q), values.astype(complex), excluded)


@dataclass(frozen=True)
class PatternStability:
    """Linear stability of one pattern against Bloch perturbations.

    Attributes
    ----------
    period : float
        The pattern's period.
    q : numpy.ndarray
        Bloch wavenumbers examined, in ``[0, pi / lambda]``.
    growth : numpy.ndarray
        Largest growth rate (real part) at each ``q``.
    pinning : float
        Rate of the translation mode at ``q = 0``: the grid's pinning of the pattern (zero in
        the continuum, exponentially small in ``width / dx``; ~1e-6 at dx = 0.5, ~1e-12 at
        dx = 0.25 for the paper's parameters). Negative for the state analysed when
        ``repin`` was used.
    tol : float
        Growth rates up to ``tol`` count as neutral.
    centre : float
        Reflection centre (in units of dx) of the state analysed.
    """

    period: float
    q: NDArray[np.float64]
    growth: NDArray[np.float64]
    pinning: float
    tol: float
    centre: float = 0.0

    @property
    def threshold(self) -> float:
        """Growth rates at or below this count as not growing (``tol``)."""
        return self.tol

    @property
    def max_growth(self) -> float:
        return float(np.max(self.growth))

    @property
    def q_max(self) -> float:
        """Bloch wavenumber of the largest growth rate."""
        return float(self.q[int(np.argmax(self.growth))])

    @property
    def stable(self) -> bool:
        """True if no Bloch perturbation grows."""
        return bool(self.max_growth <= self.threshold)

    @property
    def most_unstable_periods(self) -> float:
        """``2 pi / (q_max lambda)``: periods spanned by the fastest perturbation (2 = the
        neighbour-exchange (coarsening) mode, inf = every period alike)."""
        qm = self.q_max
        return math.inf if qm == 0.0 else 2.0 * math.pi / (qm * self.period)

    def summary(self) -> dict[str, Any]:
        m = self.most_unstable_periods
        return {
            "stable": self.stable,
            "max_growth": self.max_growth,
            "q_max": self.q_max,
            "periods_spanned": None if math.isinf(m) else m,
            "pinning_rate": self.pinning,
            "threshold": self.threshold,
            "centre": self.centre,
            "q": self.q.tolist(),
            "growth": self.growth.tolist(),
        }


def bloch_wavenumbers(period: float, *, m: int | None = None, n_q: int = 8) -> NDArray[np.float64]:
    """Bloch wavenumbers in ``[0, pi/lambda]``: ``2 pi j/(m lambda)`` for ``j <= m/2`` if ``m``
    is given, otherwise ``n_q + 1`` equispaced values ``pi j / (n_q lambda)``."""
    if m is not None:
        if int(m) < 1:
            raise ParameterError(f"m = {m!r} is out of range: m must be >= 1")
        j = np.arange(int(m) // 2 + 1)
        return 2.0 * np.pi * j / (int(m) * period)
    if int(n_q) < 1:
        raise ParameterError(f"n_q = {n_q!r} is out of range: n_q must be >= 1")
    return np.pi * np.arange(int(n_q) + 1) / (int(n_q) * period)


def pattern_stability(
    state: PatternState,
    *,
    m: int | None = None,
    n_q: int = 8,
    tol: float = 1e-9,
    method: Literal["auto", "dense", "sparse"] = "auto",
    repin: bool = True,
) -> PatternStability:
    """Stability of a pattern against perturbations spanning any number of periods.

    Parameters
    ----------
    state : PatternState
        A steady pattern.
    m : int, optional
        Examine exactly the perturbations that fit ``m`` periods, ``q = 2 pi j/(m lambda)``.
    n_q : int
        Otherwise ``n_q + 1`` equispaced ``q`` in ``[0, pi/lambda]`` (``n_q = 8`` contains
        ``m`` = 1, 2, 4, 8 and 16).
    tol : float
        Growth rates up to ``tol`` count as neutral. The default 1e-9 is an e-folding time of
        1e9, ten times the paper's longest runs: far apart droplets exchange mass at
        exponentially small rates whose sign neither a simulation nor the discretisation
        resolves (the grid's pinning alone is ~1e-9..1e-6 at dx = 0.5).
    method : {"auto", "dense", "sparse"}
        Eigenvalue method (:func:`bloch_growth_rates`).
    repin : bool
        If the grid repels the state (positive translation rate at ``q = 0``), analyse instead
        its image centred half a grid spacing away, which the grid pins. Otherwise the phase
        modes at small ``q`` inherit the spurious positive pinning rate.

    Returns
    -------
    PatternStability
    """
    qs = bloch_wavenumbers(state.period, m=m, n_q=n_q)
    growth = np.empty(qs.size)
    spec0 = bloch_growth_rates(state, 0.0, n_modes=4, method=method)
    pinning = float(spec0.excluded["translation"].real)
    if repin and pinning > 0.0:
        try:
            other = steady_state(state.params, state.period, n_points=state.n_points,
                                 initial=state, centre=0.5 - state.centre, droplets=None)
            spec_o = bloch_growth_rates(other, 0.0, n_modes=4, method=method)
            pin_o = float(spec_o.excluded["translation"].real)
            if pin_o < pinning:
                state, spec0, pinning = other, spec_o, pin_o
        except PatternError:
            pass
    for k, q in enumerate(qs):
        spec = spec0 if q == 0.0 else bloch_growth_rates(state, float(q), n_modes=4,
                                                         method=method)
        growth[k] = spec.max_growth
    return PatternStability(state.period, qs, growth, pinning, float(tol), state.centre)
