r"""Linear stability of the homogeneous states of the two-dimensional model.

The derivation is in ``docs/model2d.md`` (section 6); this is its result. The homogeneous state
of mean network fraction :math:`\bar\phi` (``phi_mean``) and mean deformation
:math:`\bar F = \mathrm{diag}(\mu_1, \mu_2)` (``base``: ``"isotropic"`` :math:`\sqrt{\bar J}\,I`,
``"confined"`` :math:`\mathrm{diag}(\bar J, 1)`, :math:`\bar J = \phi_0/\bar\phi`) is perturbed by
a displacement :math:`\delta u = \hat a\,e^{iK\cdot X + st}` with a *reference* wavevector
:math:`K` (the network's own coordinates). Its lab wavevector is :math:`k = \bar F^{-T}K`.

Modes
-----
For each :math:`K` the second variation of the free energy is a 2 x 2 matrix :math:`H(K)`
(:func:`mode_matrices`) and the Darcy dissipation is
:math:`D = \bar J\,\hat k\hat k^T/(1-\bar\phi)`: only the longitudinal (volume-changing,
:math:`\hat a\parallel\hat k`) component of the network velocity moves solvent. Onsager's
linear dynamics :math:`D\dot a = -Ha` has

* **one longitudinal branch**, relaxing through Darcy flow, with growth rate

  .. math:: s = -\frac{1-\bar\phi}{\bar J}\,\Bigl(H_{kk} - \frac{H_{kt}^2}{H_{tt}}\Bigr),

  the longitudinal stiffness after the transverse displacement has relaxed;
* **one transverse (shear, isochoric) branch** with no solvent flow and no dynamics of its own:
  the mechanical equilibrium :math:`H_{tt}\hat a_t + H_{tk}\hat a_k = 0` slaves it
  instantaneously. :math:`H_{tt} > 0` for every admissible homogeneous state of the
  neo-Hookean and Gent laws with :math:`G > 0` (:func:`transverse_stiffness`): the equilibrium
  problem stays elliptic and the transverse branch never becomes unstable. For :math:`G = 0`,
  :math:`H_{tt} = 0`: isochoric displacements cost nothing (a neutral, undetermined branch).

Growth rate
-----------
With the lab wavenumber :math:`k = |k|`, :math:`u = k^2` and the *stretch along the direction*
:math:`\lambda = |K|/|k| = 1/|\bar F^{-T}\hat d|` (:math:`\hat d = K/|K|`; isotropic
:math:`\sqrt{\bar J}`, confined :math:`\bar J` along :math:`X_1` and 1 along :math:`X_2`),

.. math::

    s = (1-\bar\phi)\bar\phi^2\,u\Bigl[\Delta f - u - T(u)/\bar\phi^2\Bigr], \qquad
    E = \frac1{1 + \ell^2|K|^2} = \frac1{1 + \ell^2\lambda^2u},

:math:`\Delta f = 2\chi - 1/\bar\phi - 1/(1-\bar\phi)`. For the neo-Hookean law, in every
direction,

.. math:: T = K\bar J\,E + \frac G{\bar J}\bigl(\lambda^2E + E^2\bigr);

for the Gent law along a principal axis of :math:`\bar F` (every direction isotropic, the axes
confined) :math:`T` gains :math:`(G/\bar J)(2\lambda^2\delta' + 4\lambda^4\delta'')E^2` with
:math:`\delta', \delta''` the derivatives of the stiffening excess at
:math:`\bar y = \bar F:\bar F - 2`; along an oblique direction of the confined state the
transverse relaxation adds a rational term (``docs/model2d.md``). Confined along :math:`X_1`
this is exactly the 1D growth rate (:func:`gelphase.stability.growth_rate`, flux ``"A"``,
stress ``"variational"``) at the lab wavenumber :math:`k = K/\bar J`.

Closed forms
------------
Wherever :math:`T = t_0 + t_1E + t_2E^2` with :math:`t_1, t_2 \ge 0` (neo-Hookean in every
direction; Gent along principal axes) the growth rate has the structure of the 1D one,
:math:`s = C\,u\,h(u)`, :math:`h = (\Delta f - c_0) - u - c_1E - c_2E^2`,
:math:`E = 1/(1 + a^2u)`, with :math:`c_i = t_i/\bar\phi^2` and :math:`a = \ell\lambda`
(:func:`dispersion_coefficients`), and the closed forms of :mod:`gelphase.stability` (cases,
:math:`k_*`, band, spinodals) apply unchanged. Elsewhere (Gent, confined, oblique) the same
quantities are computed numerically, vectorised: a grid in :math:`u`, golden-section maxima of
:math:`h` and of :math:`\mathrm d(uh)/\mathrm du` (derivatives by complex steps) and bisection
for the roots.

Frames
------
Wavenumbers passed in and returned are **reference-frame** wavenumbers :math:`|K|` along the
chosen direction unless ``frame="lab"``, which returns the lab wavenumbers :math:`|k| = |K|/\lambda`
(the lab wavevector :math:`k = \bar F^{-T}K` points along :math:`\hat d` only for principal
directions). Growth rates, cases and spinodals (values of :math:`\chi`) do not depend on the
frame. A direction is ``direction=1`` or ``2`` (the reference axes :math:`X_1`, :math:`X_2`) or
``angle`` (radians from :math:`X_1`, arrays allowed).

Parameters
----------
Every function takes the parameters like :mod:`gelphase.stability` (a
:class:`~gelphase.Parameters` object, a mapping or keyword arguments, arrays broadcast), checked
by :func:`gelphase.twod.model.resolve_parameters`: flux ``"A"``, stress ``"variational"`` (the
default when not given), a law with a 2D form. ``base`` is ``"isotropic"`` or ``"confined"``.
``couple_modulus`` (default :data:`~gelphase.twod.model.DEFAULT_COUPLE_MODULUS`, the 2D
solver's) is the modulus of the network rotation gradient of ``docs/model2d.md`` section 9;
it changes only Gent growth rates along oblique directions of the confined state, and
``couple_modulus=0`` gives the model of sections 1-8.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model.laws import get_law
from ..parameters import ParameterError
from ..stability import ParamsLike, _analyse, _finite_or_none, _maxima
from .model import DEFAULT_COUPLE_MODULUS, check_base, check_direction, principal_stretches, resolve_parameters

__all__ = [
    "ModeMatrices",
    "DispersionCoefficients2D",
    "mode_matrices",
    "growth_rate_wavevector",
    "growth_rate",
    "transverse_stiffness",
    "stretch",
    "dispersion_coefficients",
    "instability_case",
    "has_patterned_spinodal",
    "most_unstable_wavenumber",
    "unstable_band",
    "chi_spinodal_macroscopic",
    "chi_spinodal_patterned",
    "chi_local_maximum",
    "summary",
]

_FRAMES = ("reference", "lab")
_GRID = 256  # grid points in u of the numerical analysis
_CHUNK = 4096  # parameter points per block of the numerical analysis
_STEP = 1e-60  # complex step


# ----------------------------------------------------------------------------- setting
def _scalarise(arr: NDArray) -> NDArray:
    arr = np.asarray(arr)
    return arr[()] if arr.ndim == 0 else arr


def _unit_direction(direction: Any, angle: ArrayLike | None) -> tuple[NDArray, NDArray]:
    if angle is not None:
        if direction is not None:
            raise ParameterError("give either direction or angle, not both")
        theta = np.asarray(angle, dtype=float)
        if not np.all(np.isfinite(theta)):
            raise ParameterError(f"angle = {angle!r} is not finite")
        return np.cos(theta), np.sin(theta)
    d = check_direction(1 if direction is None else direction)
    return (np.asarray(1.0), np.asarray(0.0)) if d == 1 else (np.asarray(0.0), np.asarray(1.0))


@dataclass(frozen=True)
class _Mode:
    """chi-independent coefficients of the modes along one reference direction (arrays)."""

    pb: NDArray
    Jb: NDArray
    fh: NDArray  # 1/pb + 1/(1 - pb): Delta f = 2 chi - fh
    lam2: NDArray  # lambda^2 = |K|^2/|k|^2
    tau2: NDArray  # |Fbar d|^2 - lambda^2: squared part of Fbar d transverse to k
    ell2: NDArray
    e: dict  # derivatives of the law's non-local energy at the base state
    chi: NDArray | None
    eta: float = 0.0  # couple-stress modulus of the network rotation gradient (model2d s. 9)

    @property
    def Df(self) -> NDArray:
        return 2.0 * self.chi - self.fh

    def take(self, sel: NDArray) -> "_Mode":
        return _Mode(self.pb[sel], self.Jb[sel], self.fh[sel], self.lam2[sel], self.tau2[sel],
                     self.ell2[sel], {n: x[sel] for n, x in self.e.items()},
                     None if self.chi is None else self.chi[sel], self.eta)

    def column(self) -> "_Mode":
        """Coefficients as column vectors, to broadcast against a grid in u."""
        c = lambda x: x[:, None]  # noqa: E731
        return _Mode(c(self.pb), c(self.Jb), c(self.fh), c(self.lam2), c(self.tau2),
                     c(self.ell2), {n: c(x) for n, x in self.e.items()},
                     None if self.chi is None else c(self.chi), self.eta)


_E_NAMES = ("ec", "ey", "eJJ", "eJJt", "eJtJt", "ecc", "ecy", "eyy", "ecJ", "ecJt", "eyJ", "eyJt")


def _law_derivatives(v: dict, base: str) -> dict:
    """Derivatives of e(c, y, J, J~) at the homogeneous base state, for every selected law."""
    Jb = v["phi0"] / v["phi_mean"]
    mu1, mu2 = principal_stretches(base, Jb)
    ybar = mu1 * mu1 + mu2 * mu2 - 2.0
    out = {name: np.asarray(0.0) for name in _E_NAMES}
    with np.errstate(invalid="ignore", divide="ignore"):
        for law_name in np.unique(v["rheology"]):
            law = get_law(str(law_name))
            a = law.arguments(v)
            grad = law.nonlocal_energy_2d_gradient(ybar, ybar, Jb, Jb, a)
            hess = law.nonlocal_energy_2d_hessian(ybar, ybar, Jb, Jb, a)
            values = {
                "ec": grad[0], "ey": grad[1],
                "eJJ": hess[2][2], "eJJt": hess[2][3], "eJtJt": hess[3][3],
                "ecc": hess[0][0], "ecy": hess[0][1], "eyy": hess[1][1],
                "ecJ": hess[0][2], "ecJt": hess[0][3], "eyJ": hess[1][2], "eyJt": hess[1][3],
            }
            selected = v["rheology"] == law_name
            for name in _E_NAMES:
                out[name] = np.where(selected, values[name], out[name])
    return out


def _setup(params, kwargs, base, d1, d2, required) -> tuple[tuple[int, ...], _Mode]:
    """Resolve the parameters and the direction; flat arrays of one common shape."""
    base = check_base(base)
    kwargs = dict(kwargs)
    eta = _couple_modulus(kwargs.pop("couple_modulus", DEFAULT_COUPLE_MODULUS))
    v = resolve_parameters(params, kwargs, base=base, required=required)
    pb, phi0 = v["phi_mean"], v["phi0"]
    Jb = phi0 / pb
    mu1, mu2 = principal_stretches(base, Jb)
    s1, s2 = d1 * d1, d2 * d2
    lam2 = 1.0 / (s1 / (mu1 * mu1) + s2 / (mu2 * mu2))
    # |Fbar d|^2 - lambda^2 = lambda^2 d1^2 d2^2 (mu1/mu2 - mu2/mu1)^2: exactly 0 on the axes
    tau2 = lam2 * s1 * s2 * (mu1 / mu2 - mu2 / mu1) ** 2
    e = _law_derivatives(v, base)
    chi = v["chi"] if "chi" in required else None
    fields = [pb, Jb, lam2, tau2, v["ell"], *e.values()] + ([] if chi is None else [chi])
    shape = np.broadcast_shapes(*(np.shape(x) for x in fields))
    flat = lambda x: np.array(np.broadcast_to(x, shape), dtype=float).ravel()  # noqa: E731
    pbf = flat(pb)
    mode = _Mode(
        pb=pbf, Jb=flat(Jb), fh=1.0 / pbf + 1.0 / (1.0 - pbf), lam2=flat(lam2), tau2=flat(tau2),
        ell2=flat(v["ell"]) ** 2, e={n: flat(x) for n, x in e.items()},
        chi=None if chi is None else flat(chi), eta=eta,
    )
    return shape, mode


def _couple_modulus(value: Any) -> float:
    """The couple-stress modulus ``eta >= 0`` (``ParameterError`` otherwise)."""
    try:
        eta = float(value)
    except (TypeError, ValueError):
        eta = np.nan
    if not (np.isfinite(eta) and eta >= 0.0):
        raise ParameterError(
            f"couple_modulus = {value!r} is out of range: it must be a finite number >= 0"
        )
    return eta


# ---------------------------------------------------------------------- the bracket T(u)
def _parts(E, m: _Mode, u):
    """Per-u pieces of H in the (k, t) basis: H_kk/u - mixing, H_kt/u, H_tt/u (lab ``u = |k|^2``).

    The network rotation gradient adds ``eta |K|^2 |k|^2 / 4`` to ``H_tt`` only
    (docs/model2d.md section 9)."""
    e, lam2, Jb = m.e, m.lam2, m.Jb
    alpha = Jb * Jb * (e["eJJ"] + E * (2.0 * e["eJJt"] + E * e["eJtJt"]))
    b = 2.0 * lam2 * E * (e["ec"] + E * e["ey"])
    aww = e["ecc"] * (1.0 + E) ** 2 + 4.0 * e["ecy"] * E * (1.0 + E) + 4.0 * e["eyy"] * E * E
    awk = Jb * (e["ecJ"] * (1.0 + E) + e["ecJt"] * (1.0 + E) * E + 2.0 * e["eyJ"] * E
                + 2.0 * e["eyJt"] * E * E)
    kk = alpha + b + lam2 * (lam2 * aww + 2.0 * awk)
    kt2 = m.tau2 * lam2 * (lam2 * aww + awk) ** 2
    tt = b + lam2 * m.tau2 * aww + 0.25 * m.eta * lam2 * u
    return kk, kt2, tt


def _T(u, m: _Mode):
    """T(u) of s = C u [Delta f - u - T/pb^2]; u may be complex (complex-step derivatives)."""
    E = 1.0 / (1.0 + m.ell2 * m.lam2 * u)
    kk, kt2, tt = _parts(E, m, u)
    nonzero = tt != 0
    schur = np.where(nonzero, kt2 / np.where(nonzero, tt, 1.0), 0.0)
    return (kk - schur) / m.Jb


def _polynomial(m: _Mode) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(t0, t1, t2, closed)``: T = t0 + t1 E + t2 E^2 where ``closed`` (no transverse term)."""
    e, lam2, Jb = m.e, m.lam2, m.Jb
    l4 = lam2 * lam2
    t0 = Jb * Jb * e["eJJ"] + l4 * e["ecc"] + 2.0 * Jb * lam2 * e["ecJ"]
    t1 = (2.0 * Jb * Jb * e["eJJt"] + 2.0 * lam2 * e["ec"] + l4 * (2.0 * e["ecc"] + 4.0 * e["ecy"])
          + 2.0 * Jb * lam2 * (e["ecJ"] + e["ecJt"] + 2.0 * e["eyJ"]))
    t2 = (Jb * Jb * e["eJtJt"] + 2.0 * lam2 * e["ey"]
          + l4 * (e["ecc"] + 4.0 * e["ecy"] + 4.0 * e["eyy"])
          + 2.0 * Jb * lam2 * (e["ecJt"] + 2.0 * e["eyJt"]))
    coupling = np.zeros_like(Jb, dtype=bool)
    for name in ("ecc", "ecy", "eyy", "ecJ", "ecJt", "eyJ", "eyJt"):
        coupling |= e[name] != 0
    closed = (m.tau2 == 0) | ~coupling
    return t0 / Jb, t1 / Jb, t2 / Jb, closed


# ------------------------------------------------------------------------ public: modes
@dataclass(frozen=True)
class ModeMatrices:
    r"""The linearisation of the 2D model for reference wavevectors :math:`K`.

    Attributes
    ----------
    H : numpy.ndarray
        Shape ``(..., 2, 2)``: the second variation of the free energy per unit reference area,
        :math:`\delta^2\Psi = \sum_K \hat a^* \cdot H(K)\,\hat a` for
        :math:`\delta u = \sum_K \hat a\,e^{iK\cdot X}` (a real field; both signs of :math:`K`).
    D : numpy.ndarray
        Shape ``(..., 2, 2)``: the dissipation of the network velocity in the same form,
        :math:`\bar J\,\hat k\hat k^T/(1-\bar\phi)` (:math:`\bar J` converts reference to lab area).
    k : numpy.ndarray
        Shape ``(..., 2)``: the lab wavevector :math:`\bar F^{-T}K`.
    """

    H: NDArray
    D: NDArray
    k: NDArray


def mode_matrices(
    K1: ArrayLike, K2: ArrayLike, params: ParamsLike = None, *, base: str, **kwargs: Any
) -> ModeMatrices:
    r"""Second variation of the free energy and the dissipation for reference wavevectors.

    .. math::

        H = \bigl[\bar\phi^2\bar J(f'' + |k|^2) + \bar J^2(e_{JJ} + 2e_{J\tilde J}E
            + e_{\tilde J\tilde J}E^2)\bigr]\,kk^T + 2(e_cE + e_yE^2)|K|^2 I
            + A_{ww}\,ww^T + A_{wk}(wk^T + kw^T),

    :math:`k = \bar F^{-T}K`, :math:`w = \bar FK`, :math:`f'' = -\Delta f`, the :math:`e_\cdot`
    the derivatives of the law's non-local energy at the base state
    (``NetworkLaw.nonlocal_energy_2d_hessian``), :math:`A_{ww}`, :math:`A_{wk}` their terms that
    couple to :math:`\bar F:\nabla u` (``docs/model2d.md``, section 6). The growth rate of the
    longitudinal branch is the finite eigenvalue of :math:`sD\hat a = -H\hat a`,
    :math:`s = -(1-\bar\phi)/(\bar J\,\hat k\cdot H^{-1}\hat k)`; the other eigenvalue is
    infinite (the transverse branch is slaved by mechanical equilibrium). ``chi`` is required.
    Meant for checks and as the homogeneous-state linearisation of a 2D solver (a
    preconditioner diagonal in Fourier space).
    """
    K1 = np.asarray(K1, dtype=float)
    K2 = np.asarray(K2, dtype=float)
    base = check_base(base)
    kwargs = dict(kwargs)
    eta = _couple_modulus(kwargs.pop("couple_modulus", DEFAULT_COUPLE_MODULUS))
    v = resolve_parameters(params, kwargs, base=base)
    pb = v["phi_mean"]
    Jb = v["phi0"] / pb
    mu1, mu2 = principal_stretches(base, Jb)
    e = _law_derivatives(v, base)
    k1, k2 = K1 / mu1, K2 / mu2
    w1, w2 = K1 * mu1, K2 * mu2
    KK = K1 * K1 + K2 * K2
    u = k1 * k1 + k2 * k2
    E = 1.0 / (1.0 + v["ell"] ** 2 * KK)
    fpp = 1.0 / pb + 1.0 / (1.0 - pb) - 2.0 * v["chi"]
    alpha = pb * pb * Jb * (fpp + u) + Jb * Jb * (e["eJJ"] + E * (2.0 * e["eJJt"] + E * e["eJtJt"]))
    beta = 2.0 * (e["ec"] * E + e["ey"] * E * E) * KK
    aww = e["ecc"] * (1.0 + E) ** 2 + 4.0 * e["ecy"] * E * (1.0 + E) + 4.0 * e["eyy"] * E * E
    awk = Jb * (e["ecJ"] * (1.0 + E) + e["ecJt"] * (1.0 + E) * E + 2.0 * e["eyJ"] * E
                + 2.0 * e["eyJt"] * E * E)
    k = np.stack(np.broadcast_arrays(k1, k2), axis=-1)
    w = np.stack(np.broadcast_arrays(w1, w2), axis=-1)
    outer = lambda p, q: p[..., :, None] * q[..., None, :]  # noqa: E731
    ex = lambda x: np.asarray(x)[..., None, None]  # noqa: E731
    kperp = np.stack(np.broadcast_arrays(-k2, k1), axis=-1)
    H = (ex(alpha) * outer(k, k) + ex(beta) * np.eye(2) + ex(aww) * outer(w, w)
         + ex(awk) * (outer(w, k) + outer(k, w)) + ex(0.25 * eta * KK) * outer(kperp, kperp))
    with np.errstate(invalid="ignore", divide="ignore"):
        khat = k / np.sqrt(u)[..., None]
    D = ex(Jb / (1.0 - pb)) * outer(khat, khat)
    shape = np.broadcast_shapes(H.shape, D.shape)
    k = np.broadcast_to(k, shape[:-1])
    return ModeMatrices(np.broadcast_to(H, shape), np.broadcast_to(D, shape), k)


def _growth(Kmag, d1, d2, params, kwargs, base):
    shape, m = _setup(params, kwargs, base, d1, d2, ("phi_mean", "chi"))
    Kmag = np.asarray(Kmag, dtype=float)
    full = np.broadcast_shapes(shape, Kmag.shape)
    if full != shape:
        idx = np.broadcast_to(np.arange(int(np.prod(shape))).reshape(shape), full).ravel()
        m = m.take(idx)
    K2 = np.broadcast_to(Kmag, full).ravel() ** 2
    u = K2 / m.lam2
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (1.0 - m.pb) * m.pb * m.pb * u * (m.Df - u - _T(u, m) / (m.pb * m.pb))
    return _scalarise(s.reshape(full))


def growth_rate_wavevector(
    K1: ArrayLike, K2: ArrayLike, params: ParamsLike = None, *, base: str, **kwargs: Any
) -> NDArray:
    r"""Growth rate :math:`s` of the longitudinal branch at the reference wavevector ``(K1, K2)``.

    See the module docstring; :math:`s(0) = 0` (the network's volume is conserved).
    """
    K1 = np.asarray(K1, dtype=float)
    K2 = np.asarray(K2, dtype=float)
    Kmag = np.hypot(K1, K2)
    zero = Kmag == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        d1 = np.where(zero, 1.0, K1 / np.where(zero, 1.0, Kmag))
        d2 = np.where(zero, 0.0, K2 / np.where(zero, 1.0, Kmag))
    return _growth(Kmag, d1, d2, params, kwargs, base)


def growth_rate(
    K: ArrayLike, params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    r"""Growth rate :math:`s` at the reference wavenumber ``K`` along a direction.

    Parameters
    ----------
    K : array_like
        Reference-frame wavenumber(s) :math:`|K|` (lab: :math:`|K|/\lambda`, :func:`stretch`).
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    base : {"isotropic", "confined"}
        The base state.
    direction : {1, 2}, optional
        Reference axis of the wavevector (default 1).
    angle : array_like, optional
        Instead of ``direction``: the angle of :math:`K` to the :math:`X_1` axis (radians).
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.
    """
    d1, d2 = _unit_direction(direction, angle)
    return _growth(K, d1, d2, params, kwargs, base)


def transverse_stiffness(
    K1: ArrayLike, K2: ArrayLike, params: ParamsLike = None, *, base: str, **kwargs: Any
) -> NDArray:
    r""":math:`H_{tt}`, the stiffness of the transverse (isochoric) displacement of a mode.

    :math:`H_{tt} = |K|^2\,[2(e_cE + e_yE^2) + A_{ww}(E)\,\tau^2]` with :math:`\tau^2` the squared
    component of :math:`\bar F\hat d` transverse to :math:`k` (0 along principal axes); for the
    neo-Hookean law :math:`G E|K|^2`, for Gent
    :math:`G E|K|^2(1 + 2\delta'E) + 4G\delta''E^2|K|^2\tau^2`.
    Positive for :math:`G > 0` (the transverse branch is slaved and stable), zero for
    :math:`G = 0`. Independent of :math:`\chi` (``chi`` is not needed).
    """
    K1 = np.asarray(K1, dtype=float)
    K2 = np.asarray(K2, dtype=float)
    Kmag = np.hypot(K1, K2)
    zero = Kmag == 0
    d1 = np.where(zero, 1.0, K1 / np.where(zero, 1.0, Kmag))
    d2 = np.where(zero, 0.0, K2 / np.where(zero, 1.0, Kmag))
    shape, m = _setup(params, kwargs, base, d1, d2, ("phi_mean",))
    full = np.broadcast_shapes(shape, Kmag.shape)
    if full != shape:
        idx = np.broadcast_to(np.arange(int(np.prod(shape))).reshape(shape), full).ravel()
        m = m.take(idx)
    KK = np.broadcast_to(Kmag, full).ravel() ** 2
    E = 1.0 / (1.0 + m.ell2 * KK)
    _, _, tt = _parts(E, m, KK / m.lam2)
    return _scalarise((KK / m.lam2 * tt).reshape(full))


def stretch(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    r""":math:`\lambda = |K|/|k|`, reference over lab wavenumber along the direction.

    Isotropic: :math:`\sqrt{\bar J}`; confined: :math:`\bar J` along :math:`X_1`, 1 along
    :math:`X_2`; in general :math:`1/|\bar F^{-T}\hat d|`.
    """
    d1, d2 = _unit_direction(direction, angle)
    shape, m = _setup(params, kwargs, base, d1, d2, ("phi_mean",))
    return _scalarise(np.sqrt(m.lam2).reshape(shape))


@dataclass(frozen=True)
class DispersionCoefficients2D:
    r"""Coefficients of :math:`s = Cuh(u)`, :math:`h = D_f - u - c_1E - c_2E^2`, along a direction.

    ``u`` is the squared **lab** wavenumber, :math:`E = 1/(1 + a^2u)`. NaN where ``closed`` is
    False (the transverse coupling makes :math:`h` rational in :math:`E`: Gent, confined,
    oblique).

    Attributes
    ----------
    Df : numpy.ndarray
        :math:`\Delta f - c_0` (:math:`c_0 = 0` for the neo-Hookean and Gent laws).
    c0, c1, c2 : numpy.ndarray
        Effective stiffnesses :math:`t_i/\bar\phi^2`.
    a : numpy.ndarray
        :math:`\ell\lambda`.
    prefactor : numpy.ndarray
        :math:`C = (1-\bar\phi)\bar\phi^2`.
    stretch : numpy.ndarray
        :math:`\lambda = |K|/|k|`.
    closed : numpy.ndarray of bool
        Where the closed form applies.
    """

    Df: NDArray
    c0: NDArray
    c1: NDArray
    c2: NDArray
    a: NDArray
    prefactor: NDArray
    stretch: NDArray
    closed: NDArray


def dispersion_coefficients(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> DispersionCoefficients2D:
    """The coefficients of the closed form along a direction (module docstring, "Closed forms")."""
    d1, d2 = _unit_direction(direction, angle)
    shape, m = _setup(params, kwargs, base, d1, d2, ("phi_mean", "chi"))
    t0, t1, t2, closed = _polynomial(m)
    p2 = m.pb * m.pb
    nan = lambda x: np.where(closed, x, np.nan).reshape(shape)  # noqa: E731
    return DispersionCoefficients2D(
        Df=nan(m.Df - t0 / p2), c0=nan(t0 / p2), c1=nan(t1 / p2), c2=nan(t2 / p2),
        a=np.sqrt(m.ell2 * m.lam2).reshape(shape),
        prefactor=((1.0 - m.pb) * p2).reshape(shape), stretch=np.sqrt(m.lam2).reshape(shape),
        closed=closed.reshape(shape),
    )


# ------------------------------------------------------------------- numerical analysis
def _golden_max(f: Callable, lo: NDArray, hi: NDArray, iters: int = 90) -> tuple[NDArray, NDArray]:
    """Vectorised golden-section search for the maximum of f on [lo, hi]; (x, f(x))."""
    r = 0.5 * (np.sqrt(5.0) - 1.0)
    a, b = lo.copy(), hi.copy()
    for _ in range(iters):
        c = b - r * (b - a)
        d = a + r * (b - a)
        left = f(c) >= f(d)
        b = np.where(left, d, b)
        a = np.where(left, a, c)
    x = 0.5 * (a + b)
    candidates = np.stack([x, lo, hi])
    values = np.stack([f(x), f(lo), f(hi)])
    best = np.argmax(values, axis=0)
    pick = lambda arr: np.take_along_axis(arr, best[None], axis=0)[0]  # noqa: E731
    return pick(candidates), pick(values)


def _bisect(f: Callable, lo: NDArray, hi: NDArray, iters: int = 80) -> NDArray:
    """Vectorised bisection for f(lo) > 0 >= f(hi)."""
    a, b = lo.copy(), hi.copy()
    for _ in range(iters):
        mid = 0.5 * (a + b)
        positive = f(mid) > 0
        a = np.where(positive, mid, a)
        b = np.where(positive, b, mid)
    return 0.5 * (a + b)


def _numeric_offsets(m: _Mode, U: NDArray) -> dict:
    """Maxima of h0 = h - Delta f and q0 = q - Delta f over [0, U] (chi-independent)."""
    p2 = m.pb * m.pb
    h0 = lambda u, mm=m: -u - _T(u, mm).real / (mm.pb * mm.pb)  # noqa: E731

    def q0(u, mm=m):
        z = u + 1j * _STEP
        return -2.0 * u - (z * _T(z, mm)).imag / _STEP / (mm.pb * mm.pb)

    def dh0(u, mm=m):
        z = u + 1j * _STEP
        return -1.0 - (_T(z, mm)).imag / _STEP / (mm.pb * mm.pb)

    grid = U[:, None] * (np.linspace(0.0, 1.0, _GRID + 1) ** 2)[None, :]
    mc = m.column()
    out = {}
    for name, func, func_col in (("h", h0, lambda u: h0(u, mc)), ("q", q0, lambda u: q0(u, mc))):
        values = func_col(grid)
        i = np.argmax(values, axis=1)
        lo = grid[np.arange(grid.shape[0]), np.maximum(i - 1, 0)]
        hi = grid[np.arange(grid.shape[0]), np.minimum(i + 1, _GRID)]
        x, fx = _golden_max(func, lo, hi)
        out["u_" + name] = x
        out["m_" + name] = fx
    out["h0_0"] = -_T(np.zeros_like(m.pb), m).real / p2
    out["patterned"] = dh0(np.zeros_like(m.pb)) > 0
    return out


def _numeric_analysis(m: _Mode, *, need_chi: bool) -> dict:
    """Case, k* (lab), s(k*), band (lab), spinodal offsets, by numerics; blocks of points."""
    n = m.pb.size
    keys = ("case", "k_star", "s_max", "k1", "k2", "m", "m_q", "c_macro", "patterned")
    out = {key: np.full(n, np.nan) for key in keys}
    out["case"] = np.zeros(n, dtype=np.int8)
    out["patterned"] = np.zeros(n, dtype=bool)
    for start in range(0, n, _CHUNK):
        sl = slice(start, min(start + _CHUNK, n))
        mm = m.take(sl)
        p2 = mm.pb * mm.pb
        T0 = _T(np.zeros_like(mm.pb), mm).real
        U = 3.0 * T0 / p2 + 1e-300
        if need_chi:
            U = U + 1.05 * np.maximum(mm.Df, 0.0)
        off = _numeric_offsets(mm, U)
        out["m"][sl] = off["m_h"]
        out["m_q"][sl] = off["m_q"]
        out["c_macro"][sl] = T0 / p2
        out["patterned"][sl] = off["patterned"]
        if not need_chi:
            continue
        Df = mm.Df
        h = lambda u, x=mm, D=Df: D - u - _T(u, x).real / (x.pb * x.pb)  # noqa: E731

        def q(u, x=mm, D=Df):
            z = u + 1j * _STEP
            return D - 2.0 * u - (z * _T(z, x)).imag / _STEP / (x.pb * x.pb)

        h_0 = Df + off["h0_0"]
        case = np.where(h_0 > 0, 1, np.where(Df + off["m_h"] > 0, 2,
                                             np.where(Df + off["m_q"] > 0, 3, 4))).astype(np.int8)
        # k*: the largest root of q = d(u h)/du, right of its maximum
        top = U.copy()
        for _ in range(60):
            grow = (case < 4) & (q(top) > 0)
            if not np.any(grow):
                break
            top = np.where(grow, 2.0 * top, top)
        lo = np.where(case < 4, off["u_q"], 0.0)
        ustar = np.where(case < 4, _bisect(q, lo, np.where(case < 4, top, 1.0)), 0.0)
        s_max = np.where(case < 4, (1.0 - mm.pb) * p2 * ustar * h(ustar), 0.0)
        # band: roots of h on either side of its maximum
        unstable = case <= 2
        uh = np.where(unstable, off["u_h"], 0.0)
        u2 = _bisect(h, uh, np.where(unstable, U, 1.0))
        u1 = np.where(case == 2, _bisect(lambda u: -h(u), np.zeros_like(uh), uh), 0.0)
        out["case"][sl] = case
        out["k_star"][sl] = np.sqrt(ustar)
        out["s_max"][sl] = s_max
        out["k1"][sl] = np.where(unstable, np.sqrt(u1), np.nan)
        out["k2"][sl] = np.where(unstable, np.sqrt(u2), np.nan)
    return out


# ---------------------------------------------------------------------- the analysis
def _analysis(m: _Mode, *, need_chi: bool, force_numeric: bool = False) -> dict:
    """Everything about the modes along one direction; flat arrays, wavenumbers in the lab."""
    t0, t1, t2, closed = _polynomial(m)
    p2 = m.pb * m.pb
    c0, c1, c2 = t0 / p2, t1 / p2, t2 / p2
    a2 = m.ell2 * m.lam2
    closed = closed & (c1 >= 0) & (c2 >= 0) & (not force_numeric)
    n = m.pb.size
    out = {
        "case": np.zeros(n, dtype=np.int8), "patterned": np.zeros(n, dtype=bool),
        **{key: np.full(n, np.nan) for key in ("k_star", "s_max", "k1", "k2", "m", "m_q",
                                                "c_macro")},
    }
    sel = np.flatnonzero(closed)
    if sel.size:
        cc1, cc2, aa2, cc0 = c1[sel], c2[sel], a2[sel], c0[sel]
        patterned, _, mh, _, mq = _maxima(cc1, cc2, aa2)
        out["patterned"][sel] = patterned
        out["m"][sel] = mh - cc0  # max of h0 = h - Delta f
        out["m_q"][sel] = mq - cc0
        out["c_macro"][sel] = cc0 + cc1 + cc2
        if need_chi:
            Df = m.Df[sel] - cc0
            pref = (1.0 - m.pb[sel]) * p2[sel]
            res = _analyse(Df, cc1, cc2, aa2, pref, maxima=_maxima(cc1, cc2, aa2))
            for key in ("case", "k_star", "s_max", "k1", "k2"):
                out[key][sel] = res[key]
    sel = np.flatnonzero(~closed)
    if sel.size:
        res = _numeric_analysis(m.take(sel), need_chi=need_chi)
        for key in out:
            out[key][sel] = res[key]
    fh = m.fh
    out["chi_macro"] = 0.5 * (fh + out["c_macro"])
    out["chi_patterned"] = np.where(out["patterned"], 0.5 * (fh - out["m"]), out["chi_macro"])
    out["chi_local_max"] = np.where(out["patterned"], 0.5 * (fh - out["m_q"]), out["chi_macro"])
    out["stretch"] = np.sqrt(m.lam2)
    return out


def _check_frame(frame: str) -> str:
    if frame not in _FRAMES:
        raise ParameterError(f"frame = {frame!r} is not a frame: choose one of {_FRAMES}")
    return frame


def _run(params, kwargs, base, direction, angle, *, need_chi=True, force_numeric=False):
    d1, d2 = _unit_direction(direction, angle)
    required = ("phi_mean", "chi") if need_chi else ("phi_mean",)
    shape, m = _setup(params, kwargs, base, d1, d2, required)
    return shape, _analysis(m, need_chi=need_chi, force_numeric=force_numeric)


def instability_case(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    """Instability case 1-4 along the direction (as :func:`gelphase.stability.instability_case`)."""
    shape, out = _run(params, kwargs, base, direction, angle)
    return _scalarise(out["case"].reshape(shape))


def has_patterned_spinodal(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    """Whether the patterned spinodal differs from the macroscopic one (:math:`h'(0) > 0`)."""
    shape, out = _run(params, kwargs, base, direction, angle, need_chi=False)
    return _scalarise(out["patterned"].reshape(shape))


def most_unstable_wavenumber(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, frame: str = "reference", **kwargs: Any,
) -> tuple[NDArray, NDArray]:
    r"""Most unstable wavenumber :math:`K_*` along the direction and its growth rate :math:`s(K_*)`.

    The local maximum of :math:`s` over :math:`K > 0` (cases 1-3; ``0, 0`` in case 4), as a
    reference wavenumber (``frame="reference"``) or lab wavenumber :math:`K_*/\lambda`
    (``frame="lab"``).
    """
    frame = _check_frame(frame)
    shape, out = _run(params, kwargs, base, direction, angle)
    factor = out["stretch"] if frame == "reference" else 1.0
    return (_scalarise((factor * out["k_star"]).reshape(shape)),
            _scalarise(out["s_max"].reshape(shape)))


def unstable_band(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, frame: str = "reference", **kwargs: Any,
) -> tuple[NDArray, NDArray]:
    """Band ``[K1, K2]`` of growing wavenumbers along the direction (NaN if stable)."""
    frame = _check_frame(frame)
    shape, out = _run(params, kwargs, base, direction, angle)
    factor = out["stretch"] if frame == "reference" else 1.0
    return (_scalarise((factor * out["k1"]).reshape(shape)),
            _scalarise((factor * out["k2"]).reshape(shape)))


def chi_spinodal_macroscopic(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    r"""The :math:`\chi` where :math:`h(0) = 0` along the direction (long waves along it).

    :math:`2\chi = 1/\bar\phi + 1/(1-\bar\phi) + T(0)/\bar\phi^2`. Unlike in 1D it depends on the
    direction in the confined state: the limit :math:`K \to 0` of the 2D stiffness depends on
    the direction of :math:`K`.
    """
    shape, out = _run(params, kwargs, base, direction, angle, need_chi=False)
    return _scalarise(out["chi_macro"].reshape(shape))


def chi_spinodal_patterned(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    r"""The :math:`\chi` where :math:`\max_K s = 0` along the direction (instability boundary)."""
    shape, out = _run(params, kwargs, base, direction, angle, need_chi=False)
    return _scalarise(out["chi_patterned"].reshape(shape))


def chi_local_maximum(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: ArrayLike | None = None, **kwargs: Any,
) -> NDArray:
    r"""Boundary of cases 4 and 3 along the direction: above it :math:`s` has a local maximum."""
    shape, out = _run(params, kwargs, base, direction, angle, need_chi=False)
    return _scalarise(out["chi_local_max"].reshape(shape))


def summary(
    params: ParamsLike = None, *, base: str, direction: int | None = None,
    angle: float | None = None, frame: str = "reference", **kwargs: Any,
) -> dict[str, Any]:
    """Stability summary of one parameter point along one direction, JSON-ready.

    The keys of :func:`gelphase.stability.summary`: ``case``, ``k_star``, ``s_max``, ``band``
    (``[K1, K2]`` or ``None``), ``chi_spinodal_macro``, ``chi_spinodal_patterned``. ``k_star``
    and ``band`` are reference-frame wavenumbers along the direction (``frame="lab"``: lab
    wavenumbers). This is what ``gelphase stability --dims 2 --json`` prints.
    """
    frame = _check_frame(frame)
    shape, out = _run(params, kwargs, base, direction, angle)
    if shape != ():
        raise ParameterError("summary takes one parameter point (scalar parameters)")
    factor = float(out["stretch"][0]) if frame == "reference" else 1.0
    k1, k2 = float(out["k1"][0]), float(out["k2"][0])
    band = None
    if np.isfinite(k1) and np.isfinite(k2):
        band = [factor * k1, factor * k2]
    return {
        "case": int(out["case"][0]),
        "k_star": _finite_or_none(factor * out["k_star"][0]),
        "s_max": _finite_or_none(out["s_max"][0]),
        "band": band,
        "chi_spinodal_macro": _finite_or_none(out["chi_macro"][0]),
        "chi_spinodal_patterned": _finite_or_none(out["chi_patterned"][0]),
    }
