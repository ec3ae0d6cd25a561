r"""Linear stability of the homogeneous, uniformly swollen network (paper, section 3).

The homogeneous state :math:`\phi = \bar\phi` (``phi_mean``) is perturbed by
:math:`\delta\phi \propto e^{st + ikx}`. Linearising the transport law of the model that
gelphase simulates,

.. math::

    \partial_t\phi = -\partial_x\bigl[(1-\phi)\phi\,(c(\phi)\,\partial_x\mu
        + \partial_x\sigma)\bigr], \qquad
    \mu = \log(1-\phi) - \log\phi - \chi(1-2\phi) + \partial_x^2\phi,

with :math:`c = \phi` for flux form ``"A"`` (the law the paper writes, eq. jDef) and
:math:`c = 1` for flux form ``"B"`` (the law whose linearisation is the paper's
eq. Dispersion), gives with :math:`u = k^2`

.. math::

    s(k) = C\,u\,h(u), \qquad
    h(u) = \Delta f - u - c_1 E(u) - c_2 E(u)^2, \qquad
    E(u) = \frac{1}{1 + a^2 u},

where :math:`\Delta f = 2\chi - 1/\bar\phi - 1/(1-\bar\phi)`, :math:`\bar J = \phi_0/\bar\phi`,
:math:`a = \ell \bar J`, :math:`C = (1-\bar\phi)\bar\phi^n` and :math:`n = 2` (form A) or
:math:`n = 1` (form B). The effective stiffnesses are

* paper stress (eqs. sigPrimeEq, sigStarEq): :math:`c_1 = B/\bar\phi^n`, :math:`c_2 = 0`,
  :math:`B = G(\bar J + 1/\bar J) + K\bar J`;
* variational stress (exact derivative of eq. PsiNL, :math:`\sigma = \sigma' - G\,g*(1/\tilde J)`):
  :math:`c_1 = (G+K)\bar J/\bar\phi^n`, :math:`c_2 = G/(\bar J\bar\phi^n)`.

For form B with the paper stress, :math:`s/(C)` equals the right-hand side of the paper's
eq. Dispersion, :math:`\Delta f k^2 - k^4 - \beta k^2/(1+\alpha^2k^2)`
(:func:`paper_dispersion_relation`). For form A the stiffness is larger by
:math:`1/\bar\phi` (see ``docs/model.md``).

Structure used by the closed forms
----------------------------------
:math:`h` is strictly concave in :math:`u`, and :math:`q(u) = \mathrm d(uh)/\mathrm du
= \Delta f - 2u - c_1E^2 - c_2E^2(2E-1)` is unimodal (concave for :math:`c_2 \le c_1`, which
includes every swollen network :math:`\bar\phi \le \phi_0`; otherwise concave then
decreasing). Both maxima are independent of :math:`\chi`:
:math:`\max h = \Delta f + m`, :math:`\max q = \Delta f + m_q`. Their interior maxima exist iff
:math:`a^2(c_1 + 2c_2) > 1` (then :math:`h'(0) = q'(0)/2 > 0`), which is exactly the condition
for a patterned spinodal distinct from the macroscopic one
(:func:`has_patterned_spinodal`).

Instability cases (paper, section 3 and figure fig:Dispersion)
---------------------------------------------------------------
1. :math:`h(0) = \Delta f - c_1 - c_2 > 0`: the band of growing modes reaches :math:`k = 0`
   (classical spinodal decomposition);
2. :math:`h(0) \le 0 < \max_{u>0} h`: growing modes form a finite band
   :math:`[k_1, k_2]`, :math:`k_1 > 0` (patterned instability);
3. :math:`s < 0` for all :math:`k > 0`, but :math:`s` has a local maximum at some
   :math:`k > 0` (:math:`\max q > 0`);
4. :math:`s < 0` for all :math:`k > 0` and :math:`s` decreases monotonically.

Parameters of every function
----------------------------
Every function takes the model parameters either as a :class:`~gelphase.parameters.Parameters`
object, as a mapping (e.g. a ``dict``) of parameter names to values, or as keyword arguments
(which override entries of the first argument). The names are those of
:class:`~gelphase.parameters.Parameters`: ``phi_mean``, ``chi``, ``G``, ``K``, ``ell``,
``phi0``, ``flux``, ``stress``, with the same defaults (``G = K = ell = 0``, ``phi0 = 1``,
``flux = "A"``, ``stress = "paper"``). Numerical values may be numpy arrays of any shape; all
arguments are broadcast against each other (``flux`` and ``stress`` may be arrays of strings).
Results have the broadcast shape (numpy scalars for scalar input). Out-of-range values raise
:class:`~gelphase.parameters.ParameterError` naming the parameter.

Performance
-----------
Everything is evaluated with closed forms (quadratics and cubics) or with a vectorised,
bracketed Newton iteration on monotone/unimodal functions; there are no Python loops over
parameter points. Measured on one core (``benchmarks/bench_stability.py``): a full
:func:`phase_diagram` of :math:`10^6` points (every variable) takes about 0.16 s with the paper
stress and about 0.3 s with the variational stress, 12-35 times faster than a brute-force scan
of :math:`s(k)` on a 400-point :math:`k` grid, which is also far less accurate (its
:math:`k_*` is off by up to :math:`3\times 10^{-3}` and it misses narrow bands). For
:math:`10^6` scattered (not gridded) points each function takes 0.1-0.3 s (paper stress) or
0.25-0.6 s (variational stress).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from .model.fluxes import get_flux
from .model.laws import get_law
from .parameters import ParameterError, Parameters, numeric_parameters, parameter_specs

__all__ = [
    "ParamsLike",
    "DispersionCoefficients",
    "CASE_DESCRIPTIONS",
    "dispersion_coefficients",
    "growth_rate",
    "paper_dispersion_relation",
    "instability_case",
    "has_patterned_spinodal",
    "most_unstable_wavenumber",
    "unstable_band",
    "chi_spinodal_macroscopic",
    "chi_spinodal_patterned",
    "chi_local_maximum",
    "stiffness_spinodal_macroscopic",
    "stiffness_spinodal_patterned",
    "phase_diagram",
    "summary",
]

ParamsLike = Parameters | Mapping[str, Any] | None
"""Type of the first argument of the functions of this module."""

CASE_DESCRIPTIONS: dict[int, str] = {
    1: "classical spinodal instability: unstable band reaches k = 0",
    2: "patterned instability: finite band [k1, k2] of unstable wavenumbers",
    3: "stable, but s(k) has a local maximum at finite k",
    4: "stable, s(k) decreases monotonically",
}
"""Short description of each instability case (paper, figure fig:Dispersion)."""

_SPECS = parameter_specs()
_NAMES: tuple[str, ...] = tuple(_SPECS)
_TINY = 1e-300


# ----------------------------------------------------------------------------- parameters
def merge_parameters(params: ParamsLike, overrides: Mapping[str, Any], required: tuple[str, ...],
                     defaults: Mapping[str, Any] | None = None) -> dict[str, NDArray]:
    """Merge ``params`` and ``overrides`` and validate each value; a dict of numpy arrays.

    Names, defaults and ranges come from the parameter declarations
    (:func:`gelphase.parameters.parameter_specs`); ``defaults`` replace declared defaults (e.g.
    the 2D model's variational stress). Values may be arrays (validated element-wise); a law's
    own parameters are absent unless given. Shared by the 1D and 2D stability analyses, which
    add their own checks of the homogeneous state.
    """
    values: dict[str, Any] = {}
    if params is None:
        pass
    elif isinstance(params, Parameters):
        values.update(params.to_dict())
    elif isinstance(params, Mapping):
        values.update(params)
    else:
        raise TypeError(
            f"params must be a Parameters object, a mapping or None, not {type(params).__name__}"
        )
    values.update(overrides)
    unknown = sorted(set(values) - set(_NAMES))
    if unknown:
        raise ParameterError(
            f"unknown parameter(s) {', '.join(map(repr, unknown))}: valid names are "
            f"{', '.join(_NAMES)}"
        )
    missing = [name for name in required if name not in values]
    if missing:
        raise ParameterError(f"missing required parameter(s): {', '.join(missing)}")
    for name, value in (defaults or {}).items():
        if values.get(name) is None:
            values[name] = value
    out: dict[str, NDArray] = {}
    for name, spec in _SPECS.items():
        if name in values and values[name] is not None:
            out[name] = spec.check_array(values[name])
        elif not spec.required and spec.default is not None:
            out[name] = np.asarray(spec.default)
    return out


def _resolve(params: ParamsLike, overrides: Mapping[str, Any], required: tuple[str, ...]) -> dict:
    """Merge, complete and validate parameters; return a dict of numpy arrays.

    :func:`merge_parameters`, then the homogeneous state must be admissible for its law; a
    law's own parameters are NaN where another law is selected and must be given where theirs is.
    """
    out = merge_parameters(params, overrides, required)
    rheology = out["rheology"]
    for law_name in np.unique(rheology):
        law = get_law(str(law_name))
        selected = rheology == law_name
        for spec in law.parameters:
            if spec.name not in out:
                raise ParameterError(
                    f"rheology = {str(law_name)!r} needs {spec.name} ({spec.description})"
                )
        if law.parameters:
            a = law.arguments({**out, "G": 0.0, "K": 0.0})
            Jb = out["phi0"] / out["phi_mean"]
            ok = np.asarray(law.admissible(Jb, a)) | ~selected
            if not np.all(ok):
                bad = np.broadcast_to(~ok, np.broadcast_shapes(ok.shape, Jb.shape))
                raise ParameterError(
                    f"the homogeneous state is not admissible for rheology = {str(law_name)!r} "
                    f"({law.admissible_rule}) at J_mean = phi0/phi_mean = "
                    f"{_first_bad(np.broadcast_to(Jb, bad.shape), bad):.6g}"
                )
    for spec_name in numeric_parameters():
        out.setdefault(spec_name, np.asarray(np.nan))
    return out


def _first_bad(arr: NDArray, bad: NDArray) -> Any:
    flat = np.asarray(arr).ravel()[np.asarray(bad).ravel()]
    value = flat[0]
    return value.item() if hasattr(value, "item") else value


def _scalarise(arr: NDArray) -> NDArray:
    """Return numpy scalars for 0-d results, arrays otherwise."""
    return arr[()] if arr.ndim == 0 else arr


# ---------------------------------------------------------------------------- coefficients
@dataclass(frozen=True)
class DispersionCoefficients:
    r"""Coefficients of the reduced dispersion relation :math:`s = C\,u\,h(u)`.

    .. math:: h(u) = \Delta f - u - c_1 E - c_2 E^2, \quad E = 1/(1 + a^2 u), \quad u = k^2.

    All attributes are numpy arrays broadcast to a common shape.

    Attributes
    ----------
    Df : numpy.ndarray
        Thermodynamic driving force :math:`\Delta f = 2\chi - 1/\bar\phi - 1/(1-\bar\phi)`.
    c1, c2 : numpy.ndarray
        Effective stiffnesses (>= 0) of the once and twice kernel-smoothed stress parts.
    a : numpy.ndarray
        Rescaled non-locality length :math:`a = \ell\phi_0/\bar\phi` (the paper's alpha).
    prefactor : numpy.ndarray
        :math:`C = (1-\bar\phi)\bar\phi^n` (n = 2 for flux form A, 1 for form B).
    """

    Df: NDArray
    c1: NDArray
    c2: NDArray
    a: NDArray
    prefactor: NDArray

    def reduced(self, u: ArrayLike) -> NDArray:
        """The bracket :math:`h(u) = s/(C u)` at :math:`u = k^2`."""
        return _h(np.asarray(u, dtype=float), self.Df, self.c1, self.c2, self.a**2)


def _elastic(v: dict) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """chi-independent coefficients c1, c2, a2 = a^2 and the prefactor C.

    The law gives the stress response ``b1 E + b2 E^2`` (``NetworkLaw.linear_response``), the
    flux form its mobility M and weight c: ``C = M(pb) c(pb)``, ``c_i = Jb b_i / (pb c(pb))``.
    """
    pb, phi0 = v["phi_mean"], v["phi0"]
    Jb = phi0 / pb
    shape = np.broadcast_shapes(*(np.shape(x) for name, x in v.items() if name != "chi"))
    b1 = np.zeros(shape)
    b2 = np.zeros(shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        for name in np.unique(v["rheology"]):
            law = get_law(str(name))
            r1, r2 = law.linear_response(v["stress"], Jb, law.arguments(v))
            selected = v["rheology"] == name
            b1 = np.where(selected, r1, b1)
            b2 = np.where(selected, r2, b2)
        prefactor = np.zeros(shape)
        weight = np.ones(shape)
        for name in np.unique(v["flux"]):
            flux = get_flux(str(name))
            selected = v["flux"] == name
            w = flux.mu_weight(pb) * np.ones(shape)
            prefactor = np.where(selected, flux.mobility(pb) * w, prefactor)
            weight = np.where(selected, w, weight)
    factor = Jb / (pb * weight)
    c1 = factor * b1
    c2 = factor * b2
    a2 = (v["ell"] * Jb) ** 2
    return c1, c2, a2, prefactor


def _fh_curvature(pb: NDArray) -> NDArray:
    """1/phi + 1/(1 - phi): Delta f = 2 chi - this."""
    return 1.0 / pb + 1.0 / (1.0 - pb)


def dispersion_coefficients(params: ParamsLike = None, **kwargs: Any) -> DispersionCoefficients:
    """Coefficients of the dispersion relation of the model as simulated.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters; see the module docstring. ``phi_mean`` and ``chi`` are required.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    DispersionCoefficients
        ``Df``, ``c1``, ``c2``, ``a`` and ``prefactor`` broadcast to a common shape.
    """
    v = _resolve(params, kwargs, ("phi_mean", "chi"))
    c1, c2, a2, pref = _elastic(v)
    Df = 2.0 * v["chi"] - _fh_curvature(v["phi_mean"])
    Df, c1, c2, a2, pref = np.broadcast_arrays(Df, c1, c2, a2, pref)
    return DispersionCoefficients(Df, c1, c2, np.sqrt(a2), pref)


# --------------------------------------------------------------------- reduced functions
def _h(u, Df, c1, c2, a2):
    E = 1.0 / (1.0 + a2 * u)
    return Df - u - E * (c1 + c2 * E)


def _h_dh(u, Df, c1, c2, a2):
    E = 1.0 / (1.0 + a2 * u)
    return Df - u - E * (c1 + c2 * E), -1.0 + a2 * E * E * (c1 + 2.0 * c2 * E)


def _neg_h_dh(u, Df, c1, c2, a2):
    h, dh = _h_dh(u, Df, c1, c2, a2)
    return -h, -dh


def _dh_d2h(u, c1, c2, a2):
    E = 1.0 / (1.0 + a2 * u)
    E2 = E * E
    return -1.0 + a2 * E2 * (c1 + 2.0 * c2 * E), -2.0 * a2 * a2 * E2 * E * (c1 + 3.0 * c2 * E)


def _q_dq(u, Df, c1, c2, a2):
    """q = d(u h)/du and its derivative."""
    E = 1.0 / (1.0 + a2 * u)
    E2 = E * E
    q = Df - 2.0 * u - E2 * (c1 + c2 * (2.0 * E - 1.0))
    dq = -2.0 + 2.0 * a2 * E2 * E * (c1 + c2 * (3.0 * E - 1.0))
    return q, dq


def _dq_d2q(u, c1, c2, a2):
    E = 1.0 / (1.0 + a2 * u)
    E2 = E * E
    dq = -2.0 + 2.0 * a2 * E2 * E * (c1 + c2 * (3.0 * E - 1.0))
    d2q = -6.0 * a2 * a2 * E2 * E2 * (c1 + c2 * (4.0 * E - 1.0))
    return dq, d2q


# --------------------------------------------------------------------------- root finders
def _bracketed_newton(
    func: Callable[..., tuple[NDArray, NDArray]],
    lo: NDArray,
    hi: NDArray,
    x0: NDArray,
    args: tuple[NDArray, ...],
    fscale: NDArray,
    *,
    rtol: float = 1e-14,
    maxiter: int = 100,
) -> NDArray:
    """Vectorised safeguarded Newton iteration (``rtsafe``) for a sign change in [lo, hi].

    ``func(x, *args)`` returns ``(f, df)``; it must satisfy ``f(lo) >= 0 >= f(hi)`` element-wise
    (``f`` positive on the left). Newton steps leaving the current bracket are replaced by
    bisection, so every element converges; converged elements are removed from the active set.
    ``fscale`` is the magnitude of the terms summed in ``f``: steps below the rounding noise
    ``eps * fscale / |df|`` count as converged, as do quadratically converging steps below
    ``1e-7 |x|``.
    """
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    x = np.array(x0, dtype=float)
    x = np.where(np.isfinite(x) & (x >= lo) & (x <= hi), x, 0.5 * (lo + hi))
    noise = 8.0 * np.finfo(float).eps * np.abs(fscale)
    prev = np.full_like(x, np.inf)
    active: NDArray | None = None  # None: all elements (avoids gathers in the first sweeps)
    for _ in range(maxiter):
        if active is None:
            xa, la, ha, pa, na, aa = x, lo, hi, prev, noise, args
        else:
            if active.size == 0:
                break
            xa, la, ha, pa, na = x[active], lo[active], hi[active], prev[active], noise[active]
            aa = tuple(arg[active] for arg in args)
        f, df = func(xa, *aa)
        positive = f > 0
        la = np.where(positive, xa, la)
        ha = np.where(positive, ha, xa)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = xa - f / df
            floor = na / np.abs(df)
        newton = (xn >= la) & (xn <= ha)
        xn = np.where(newton, xn, 0.5 * (la + ha))
        dx = np.abs(xn - xa)
        axn = np.abs(xn)
        tol = rtol * axn + floor + _TINY
        quadratic = newton & (dx <= 1e-7 * axn) & (dx <= 1e-3 * pa)
        done = (f == 0) | (dx <= tol) | (ha - la <= tol) | quadratic
        xn = np.where(f == 0, xa, xn)
        if active is None:
            x, lo, hi, prev = xn, la, ha, dx
            remaining = np.flatnonzero(~done)
            active = None if remaining.size == x.size else remaining
        else:
            x[active], lo[active], hi[active], prev[active] = xn, la, ha, dx
            active = active[~done]
    return x


def _cubic_roots(b2: NDArray, b1: NDArray, b0: NDArray) -> tuple[NDArray, NDArray]:
    """Largest and middle real root of z^3 + b2 z^2 + b1 z + b0 = 0 (Cardano, trigonometric).

    The middle root is NaN where there is only one real root.
    """
    shift = -b2 / 3.0
    p = b1 - b2 * b2 / 3.0
    q = (2.0 / 27.0) * b2 * b2 * b2 - b2 * b1 / 3.0 + b0
    p3 = p / 3.0
    disc = 0.25 * q * q + p3 * p3 * p3
    t = np.empty_like(q)
    mid = np.full_like(q, np.nan)
    one = disc > 0
    if np.any(one):  # one real root
        qo, po = q[one], p[one]
        A = -np.copysign(np.cbrt(0.5 * np.abs(qo) + np.sqrt(disc[one])), qo)
        with np.errstate(invalid="ignore", divide="ignore"):
            t[one] = np.where(A != 0.0, A - po / (3.0 * A), 0.0)
    three = ~one
    if np.any(three):  # three real roots 2 r cos(theta - 2 pi j/3): j = 0 largest, 1 middle
        r = np.sqrt(-p[three] / 3.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            arg = np.where(r > 0, -0.5 * q[three] / (r * r * r), 0.0)
        theta = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
        t[three] = 2.0 * r * np.cos(theta)
        mid[three] = 2.0 * r * np.cos(theta - 2.0 * np.pi / 3.0) + shift[three]
    return t + shift, mid


def _cubic_largest_root(b2: NDArray, b1: NDArray, b0: NDArray) -> NDArray:
    """Largest real root of z^3 + b2 z^2 + b1 z + b0 = 0."""
    return _cubic_roots(b2, b1, b0)[0]


# ------------------------------------------------------------------- chi-independent maxima
def _maxima(c1: NDArray, c2: NDArray, a2: NDArray) -> tuple[NDArray, ...]:
    r"""Interior maxima of h and q, both shifted by Delta f (they do not depend on chi).

    Returns ``(patterned, u_h, m, u_q, m_q)`` with ``max_u h = Df + m`` at ``u_h`` and
    ``max_u q = Df + m_q`` at ``u_q`` (``u_h = u_q = 0``, ``m = m_q = -(c1 + c2)`` where
    ``patterned`` is False, i.e. where :math:`a^2(c1 + 2 c2) \le 1`).
    """
    c1, c2, a2 = (np.ravel(x) for x in np.broadcast_arrays(c1, c2, a2))
    patterned = a2 * (c1 + 2.0 * c2) > 1.0
    u_h = np.zeros_like(c1)
    u_q = np.zeros_like(c1)
    m = -(c1 + c2)
    m_q = m.copy()

    # paper stress (c2 == 0): closed forms
    sel = patterned & (c2 == 0)
    if np.any(sel):
        c, aa = c1[sel], a2[sel]
        root = np.sqrt(aa * c)  # 1 + a^2 u_h = a sqrt(c)
        u_h[sel] = (root - 1.0) / aa
        m[sel] = -c + (root - 1.0) ** 2 / aa  # max h = Df - 2 sqrt(c)/a + 1/a^2
        z = np.cbrt(aa * c)  # 1 + a^2 u_q: maximum of ds/du at z^3 = c a^2
        u_q[sel] = (z - 1.0) / aa
        m_q[sel] = -c + (z - 1.0) * (z - 1.0) * (z + 2.0) / aa

    # variational stress. h' = 0: depressed cubic z^3 - a2 c1 z - 2 a2 c2 = 0 (one positive
    # root, closed form). q' = 0: z^4 - a2 (c1 - c2) z - 3 a2 c2 = 0 (convex in z > 0, one
    # positive root), Newton in z from the right, which converges monotonically. Roots with
    # z - 1 < 1e-3 lose relative accuracy in u = (z - 1)/a2 and are polished in u.
    sel = patterned & (c2 != 0)
    if np.any(sel):
        c, d, aa = c1[sel], c2[sel], a2[sel]
        z = _cubic_largest_root(np.zeros_like(c), -aa * c, -2.0 * aa * d)
        uh = (z - 1.0) / aa
        near = z - 1.0 < 1e-3
        if np.any(near):
            hi = (np.sqrt(aa[near] * (c[near] + 2.0 * d[near])) - 1.0) / aa[near]
            uh[near] = _bracketed_newton(
                _dh_d2h, np.zeros_like(hi), hi, uh[near], (c[near], d[near], aa[near]),
                1.0 + aa[near] * (c[near] + 2.0 * d[near]),
            )
        E = 1.0 / (1.0 + aa * uh)
        u_h[sel] = uh
        m[sel] = -uh - E * (c + d * E)

        b1 = aa * (c - d)
        b0 = 3.0 * aa * d
        # start right of the root, within a factor 2^(1/3): there z^4 >= 2 b1 z and z^4 >= 2 b0
        zq = np.maximum(np.cbrt(2.0 * np.maximum(b1, 0.0)), np.sqrt(np.sqrt(2.0 * b0)))
        for _ in range(60):
            z3 = zq * zq * zq
            step = (z3 * zq - b1 * zq - b0) / (4.0 * z3 - b1)
            zq = zq - step
            if np.all(np.abs(step) <= 4e-16 * zq):
                break
        uq = (zq - 1.0) / aa
        near = zq - 1.0 < 1e-3
        if np.any(near):
            hi = (np.cbrt(aa[near] * (c[near] + 2.0 * d[near])) - 1.0) / aa[near]
            uq[near] = _bracketed_newton(
                _dq_d2q, np.zeros_like(hi), hi, uq[near], (c[near], d[near], aa[near]),
                2.0 + 2.0 * aa[near] * (c[near] + 3.0 * d[near]),
            )
        E = 1.0 / (1.0 + aa * uq)
        u_q[sel] = uq
        m_q[sel] = -2.0 * uq - E * E * (c + d * (2.0 * E - 1.0))
    return patterned, u_h, m, u_q, m_q


def _case(Df, c1, c2, patterned, m, m_q) -> NDArray:
    h0 = Df - c1 - c2
    h_max = np.where(patterned, Df + m, h0)
    q_max = np.where(patterned, Df + m_q, h0)
    return np.where(
        h0 > 0, 1, np.where(h_max > 0, 2, np.where(q_max > 0, 3, 4))
    ).astype(np.int8)


def _k_star_u(Df, c1, c2, a2, u_q, case) -> NDArray:
    """u* = k*^2: largest root of q = d(uh)/du (cases 1-3), 0 in case 4."""
    u = np.zeros_like(Df)
    sel = case < 4
    if not np.any(sel):
        return u
    D, c, d, aa, lo = Df[sel], c1[sel], c2[sel], a2[sel], u_q[sel]
    hi = np.maximum(0.5 * (D + d / 27.0), lo)  # q <= Df - 2u + c2/27
    # paper stress: q = 0 is the cubic 2 z^3 - (Df a^2 + 2) z^2 + c1 a^2 = 0 in z = 1 + a^2 u
    # (largest root). Variational stress: q = Df - 2u - E^2 (c1 + c2 (2E - 1)); the same cubic
    # with the effective stiffness c1 + c2 (2E - 1), E taken at the c1 + c2 root, is the guess.
    with np.errstate(divide="ignore", invalid="ignore"):
        small = aa <= 1e-7
        c_eff = c + d
        for _ in range(2 if np.any(d != 0) else 1):
            z = _cubic_largest_root(-(D * aa + 2.0) / 2.0, np.zeros_like(D), 0.5 * c_eff * aa)
            guess = np.where(small, 0.5 * (D - c_eff), (z - 1.0) / aa)
            E = 1.0 / (1.0 + aa * np.clip(guess, lo, hi))
            c_eff = c + d * (2.0 * E - 1.0)
    u[sel] = _bracketed_newton(_q_dq, lo, hi, guess, (D, c, d, aa),
                               np.abs(D) + c + 2.0 * d + 2.0 * hi)
    return u


def _band_u(Df, c1, c2, a2, u_h, case) -> tuple[NDArray, NDArray]:
    """Edges (u1, u2) of the unstable band in u = k^2; NaN for cases 3 and 4."""
    u1 = np.full_like(Df, np.nan)
    u2 = np.full_like(Df, np.nan)
    unstable = case <= 2
    u1[case == 1] = 0.0
    paper = unstable & (c2 == 0)
    if np.any(paper):
        # a^2 u^2 - (Df a^2 - 1) u + (c - Df) = 0, numerically stable roots
        D, c, aa = Df[paper], c1[paper], a2[paper]
        p = D * aa - 1.0
        disc = np.maximum((1.0 + D * aa) ** 2 - 4.0 * aa * c, 0.0)
        Q = 0.5 * (p + np.where(p >= 0, 1.0, -1.0) * np.sqrt(disc))
        with np.errstate(divide="ignore", invalid="ignore"):
            r_a = Q / aa
            r_b = (c - D) / Q
        r_a = np.where(np.isfinite(r_a), r_a, -np.inf)
        upper = np.maximum(r_a, r_b)
        lower = np.minimum(r_a, r_b)
        u2[paper] = upper
        u1[paper] = np.where(case[paper] == 1, 0.0, lower)
    general = unstable & (c2 != 0)
    if np.any(general):
        D, c, d, aa, uh = Df[general], c1[general], c2[general], a2[general], u_h[general]
        hi = np.maximum(D, uh)  # h(u) < Df - u
        # h = 0 is the cubic z^3 - (1 + Df a^2) z^2 + a^2 c1 z + a^2 c2 = 0 in z = 1 + a^2 u:
        # its largest root is u2, its middle root u1 (case 2); polished by Newton in u
        with np.errstate(divide="ignore", invalid="ignore"):
            z2, z1 = _cubic_roots(-(1.0 + D * aa), aa * c, aa * d)
            g2 = (z2 - 1.0) / aa
            g1 = (z1 - 1.0) / aa
        fscale = np.abs(D) + c + d + hi
        u2[general] = _bracketed_newton(_h_dh, uh, hi, g2, (D, c, d, aa), fscale)
        second = case[general] == 2
        lower = np.zeros_like(D)
        if np.any(second):
            s = second
            lower[s] = _bracketed_newton(
                _neg_h_dh, np.zeros_like(D[s]), uh[s], g1[s], (D[s], c[s], d[s], aa[s]),
                fscale[s],
            )
        u1[general] = lower
    return u1, u2


# ------------------------------------------------------------------------------- helpers
def _flat_problem(params: ParamsLike, kwargs: Mapping[str, Any]):
    v = _resolve(params, kwargs, ("phi_mean", "chi"))
    c1, c2, a2, pref = _elastic(v)
    Df = 2.0 * v["chi"] - _fh_curvature(v["phi_mean"])
    arrays = np.broadcast_arrays(Df, c1, c2, a2, pref)
    shape = arrays[0].shape
    Df, c1, c2, a2, pref = (np.array(x, dtype=float).ravel() for x in arrays)
    return shape, Df, c1, c2, a2, pref


def _analyse(
    Df, c1, c2, a2, pref, *, maxima: tuple | None = None, band: bool = True, k_star: bool = True
) -> dict:
    patterned, u_h, m, u_q, m_q = _maxima(c1, c2, a2) if maxima is None else maxima
    case = _case(Df, c1, c2, patterned, m, m_q)
    out = {"case": case, "patterned": patterned, "m": m, "m_q": m_q}
    if k_star:
        u = _k_star_u(Df, c1, c2, a2, u_q, case)
        out["k_star"] = np.sqrt(u)
        out["s_max"] = np.where(case < 4, pref * u * _h(u, Df, c1, c2, a2), 0.0)
    if band:
        u1, u2 = _band_u(Df, c1, c2, a2, u_h, case)
        out["k1"] = np.sqrt(u1)
        out["k2"] = np.sqrt(u2)
    return out


# ----------------------------------------------------------------------------- public API
def growth_rate(k: ArrayLike, params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""Growth rate :math:`s(k)` of a perturbation of wavenumber ``k`` (paper, section 3).

    .. math::

        s = (1-\bar\phi)\bar\phi^2\bigl[\Delta f\,k^2 - k^4 - k^2 T(k^2)/\bar\phi^2\bigr]
        \quad\text{(form A)},\qquad
        s = (1-\bar\phi)\bar\phi\bigl[\Delta f\,k^2 - k^4 - k^2 T(k^2)/\bar\phi\bigr]
        \quad\text{(form B)},

    with :math:`T = B E` (paper stress) or :math:`T = (G+K)\bar J E + (G/\bar J) E^2`
    (variational stress), :math:`E = 1/(1 + a^2k^2)`. For form B and the paper stress this is
    :math:`(1-\bar\phi)\bar\phi` times the paper's eq. Dispersion.

    Parameters
    ----------
    k : array_like
        Wavenumber(s); broadcast against the parameters.
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray
        :math:`s(k)` with the broadcast shape of ``k`` and the parameters.
    """
    coef = dispersion_coefficients(params, **kwargs)
    u = np.asarray(k, dtype=float) ** 2
    return _scalarise(np.asarray(coef.prefactor * u * coef.reduced(u)))


def paper_dispersion_relation(k: ArrayLike, params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""The paper's printed eq. Dispersion, :math:`\Delta f k^2 - k^4 - \beta k^2/(1+\alpha^2k^2)`.

    :math:`\beta = G(\phi_0/\bar\phi^2 + 1/\phi_0) + K\phi_0/\bar\phi^2`,
    :math:`\alpha = \ell\phi_0/\bar\phi`. Provided for comparison: it equals
    ``growth_rate(k, flux="B", stress="paper") / ((1 - phi_mean) * phi_mean)``, not the
    growth rate of the flux law the paper writes (form A). ``flux`` and ``stress`` are ignored.
    """
    v = _resolve(params, kwargs, ("phi_mean", "chi"))
    pb, phi0, G, K, ell = v["phi_mean"], v["phi0"], v["G"], v["K"], v["ell"]
    Df = 2.0 * v["chi"] - _fh_curvature(pb)
    beta = G * (phi0 / pb**2 + 1.0 / phi0) + K * phi0 / pb**2
    alpha = ell * phi0 / pb
    k2 = np.asarray(k, dtype=float) ** 2
    return _scalarise(np.asarray(Df * k2 - k2 * k2 - beta * k2 / (1.0 + alpha**2 * k2)))


def instability_case(params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""Instability case 1-4 of the homogeneous state (paper, section 3, fig:Dispersion).

    With :math:`s = C u h(u)`, :math:`u = k^2` (see the module docstring):

    1. :math:`h(0) > 0`: classical spinodal instability (band reaches :math:`k = 0`);
    2. :math:`h(0) \le 0 < \max_{u>0} h`: patterned instability on a finite band;
    3. :math:`\max h \le 0`, but :math:`s` has a local maximum at some :math:`k > 0`
       (:math:`\max_u \mathrm d s/\mathrm du > 0`);
    4. :math:`s < 0` for all :math:`k > 0` and monotone.

    For the paper stress, :math:`\max h = \Delta f - 2\sqrt{c_1}/a + 1/a^2` when
    :math:`a\sqrt{c_1} > 1` (else :math:`h(0)`), and :math:`\mathrm ds/\mathrm du` is maximal at
    :math:`z^3 = c_1 a^2`, :math:`z = 1 + a^2u`. For ``ell = 0`` only cases 1 and 4 occur.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray of int8
        The case, with the broadcast shape of the parameters.
    """
    shape, Df, c1, c2, a2, pref = _flat_problem(params, kwargs)
    out = _analyse(Df, c1, c2, a2, pref, band=False, k_star=False)
    return _scalarise(out["case"].reshape(shape))


def has_patterned_spinodal(params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""Whether a patterned spinodal distinct from the macroscopic one exists.

    True iff :math:`a^2(c_1 + 2c_2) > 1` (paper stress: :math:`a\sqrt{c_1} > 1`), i.e. iff
    :math:`h'(0) > 0`. Then cases 2 and 3 occur in a range of :math:`\chi` below the
    macroscopic spinodal and the instability sets in at finite :math:`k_*`; otherwise the onset
    is at :math:`k_* \to 0` on the macroscopic spinodal. Independent of ``chi``.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` required, ``chi`` ignored).
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray of bool
    """
    v = _resolve(params, kwargs, ("phi_mean",))
    c1, c2, a2, _ = _elastic(v)
    return _scalarise(np.asarray(a2 * (c1 + 2.0 * c2) > 1.0))


def most_unstable_wavenumber(
    params: ParamsLike = None, **kwargs: Any
) -> tuple[NDArray, NDArray]:
    r"""Most unstable wavenumber :math:`k_*` and its growth rate :math:`s(k_*)`.

    :math:`k_*` is the location of the (unique) local maximum of :math:`s(k)` over
    :math:`k > 0`: the fastest-growing mode in cases 1 and 2, the least stable finite mode in
    case 3 (where ``s_max < 0``). In case 4 there is none and ``k_star = 0, s_max = 0``
    (the supremum of :math:`s`, approached as :math:`k \to 0`).

    :math:`u_* = k_*^2` is the largest root of :math:`q(u) = \mathrm d(uh)/\mathrm du`. For the
    paper stress, with :math:`z = 1 + a^2u`, it is the largest root of the cubic
    :math:`2z^3 - (\Delta f a^2 + 2)z^2 + c_1a^2 = 0` (for :math:`a = 0`:
    :math:`u_* = (\Delta f - c_1)/2`); for the variational stress a bracketed Newton iteration
    on the unimodal :math:`q` is used. On the macroscopic spinodal :math:`k_* \to 0` where
    :func:`has_patterned_spinodal` is False; on the patterned spinodal :math:`k_*` is finite.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    k_star, s_max : numpy.ndarray
        Arrays with the broadcast shape of the parameters.
    """
    shape, Df, c1, c2, a2, pref = _flat_problem(params, kwargs)
    out = _analyse(Df, c1, c2, a2, pref, band=False)
    return _scalarise(out["k_star"].reshape(shape)), _scalarise(out["s_max"].reshape(shape))


def unstable_band(params: ParamsLike = None, **kwargs: Any) -> tuple[NDArray, NDArray]:
    r"""Band :math:`[k_1, k_2]` of wavenumbers with :math:`s > 0` (paper, section 3).

    ``k1 = 0`` in case 1; both are NaN in the stable cases 3 and 4. For the paper stress the
    edges solve the quadratic :math:`a^2u^2 - (\Delta f a^2 - 1)u + (c_1 - \Delta f) = 0`
    (:math:`u = k^2`); for the variational stress (a cubic in :math:`z = 1 + a^2u`) a bracketed
    Newton iteration on the concave :math:`h` is used.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    k1, k2 : numpy.ndarray
        Arrays with the broadcast shape of the parameters.
    """
    shape, Df, c1, c2, a2, pref = _flat_problem(params, kwargs)
    out = _analyse(Df, c1, c2, a2, pref, k_star=False)
    return _scalarise(out["k1"].reshape(shape)), _scalarise(out["k2"].reshape(shape))


def _chi_from_offsets(params: ParamsLike, kwargs: Mapping[str, Any], which: str) -> NDArray:
    v = _resolve(params, kwargs, ("phi_mean",))
    c1, c2, a2, _ = _elastic(v)
    fh = _fh_curvature(v["phi_mean"])
    c1, c2, a2, fh = np.broadcast_arrays(c1, c2, a2, fh)
    shape = c1.shape
    macro = 0.5 * (fh + c1 + c2)
    if which == "macro":
        return _scalarise(np.asarray(macro))
    patterned, _, m, _, m_q = _maxima(c1, c2, a2)
    offset = m if which == "patterned" else m_q
    chi = np.where(patterned, 0.5 * (fh.ravel() - offset), macro.ravel())
    return _scalarise(chi.reshape(shape))


def chi_spinodal_macroscopic(params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""Macroscopic (classical) spinodal: the :math:`\chi` where :math:`h(0) = 0`.

    :math:`\Delta f = c_1 + c_2`, i.e. :math:`2\chi = 1/\bar\phi + 1/(1-\bar\phi) + c_1 + c_2`;
    independent of ``ell`` and of the stress law; for ``G = K = 0`` the Flory-Huggins spinodal.
    For form B this is the paper's :math:`\Delta f = \beta`; for form A
    :math:`\Delta f = B/\bar\phi^2`.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` required); see the module docstring. ``chi`` is ignored
        and does not enter the shape of the result.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray
        :math:`\chi` on the macroscopic spinodal (case 1 above it).
    """
    return _chi_from_offsets(params, kwargs, "macro")


def chi_spinodal_patterned(params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""Patterned spinodal: the :math:`\chi` where :math:`\max_{u \ge 0} h(u) = 0`.

    This is the boundary of the unstable region (cases 1 and 2 above it, 3 or 4 below); it never
    exceeds :func:`chi_spinodal_macroscopic` and coincides with it where
    :func:`has_patterned_spinodal` is False. For the paper stress with :math:`a\sqrt{c_1} > 1`
    the maximum is at :math:`1 + a^2u = a\sqrt{c_1}`, so
    :math:`\Delta f = 2\sqrt{c_1}/a - 1/a^2`. For the variational stress :math:`h' = 0` is the
    depressed cubic :math:`z^3 - a^2c_1 z - 2a^2c_2 = 0`.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` required); see the module docstring. ``chi`` is ignored
        and does not enter the shape of the result.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray
        :math:`\chi` on the patterned spinodal.
    """
    return _chi_from_offsets(params, kwargs, "patterned")


def chi_local_maximum(params: ParamsLike = None, **kwargs: Any) -> NDArray:
    r"""Boundary between cases 4 and 3: above this :math:`\chi`, :math:`s(k)` has a local maximum.

    :math:`\max_u q(u) = 0` with :math:`q = \mathrm ds/\mathrm du / C`. For the paper stress
    with :math:`a^2c_1 > 1`: :math:`z^3 = a^2c_1`,
    :math:`\Delta f = c_1 - (z-1)^2(z+2)/a^2`. Case 3 lies between this and
    :func:`chi_spinodal_patterned`; all three coincide where :func:`has_patterned_spinodal` is
    False.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` required); see the module docstring. ``chi`` is ignored
        and does not enter the shape of the result.
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray
    """
    return _chi_from_offsets(params, kwargs, "local_max")


def _unit_stiffness(v: dict, K_over_G: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """c1, c2 per unit G (with K = K_over_G * G), a^2 and Delta f."""
    r = np.asarray(K_over_G, dtype=float)
    if not np.all(np.isfinite(r) & (r >= 0)):
        raise ParameterError(
            f"K_over_G = {_first_bad(r, ~(np.isfinite(r) & (r >= 0)))} is out of range: "
            "K_over_G must be >= 0"
        )
    w = dict(v, G=np.ones_like(r), K=r)
    c1, c2, a2, _ = _elastic(w)
    Df = 2.0 * v["chi"] - _fh_curvature(v["phi_mean"])
    return np.broadcast_arrays(c1, c2, a2, Df)


def stiffness_spinodal_macroscopic(
    params: ParamsLike = None, *, K_over_G: ArrayLike = 1.0, **kwargs: Any
) -> NDArray:
    r"""Shear modulus :math:`G` on the macroscopic spinodal (:math:`K =` ``K_over_G`` :math:`G`).

    Solves :math:`\Delta f = c_1 + c_2` for the stiffness at given :math:`\chi`:
    :math:`G = \Delta f/(c_1' + c_2')` with the stiffnesses per unit :math:`G`. NaN where
    :math:`\Delta f \le 0` (stable even without elasticity). ``G`` and ``K`` in ``params`` are
    ignored.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    K_over_G : array_like
        Ratio :math:`K/G` (the paper uses 1).
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray
        :math:`G` on the spinodal (case 1 for smaller :math:`G`).
    """
    v = _resolve(params, kwargs, ("phi_mean", "chi"))
    c1, c2, _, Df = _unit_stiffness(v, K_over_G)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(Df > 0, Df / (c1 + c2), np.nan)
    return _scalarise(np.asarray(g))


def stiffness_spinodal_patterned(
    params: ParamsLike = None, *, K_over_G: ArrayLike = 1.0, **kwargs: Any
) -> NDArray:
    r"""Shear modulus :math:`G` on the patterned spinodal (:math:`K =` ``K_over_G`` :math:`G`).

    The boundary of the unstable region at given :math:`\chi`: unstable (case 1 or 2) for
    smaller :math:`G`. At the tangency :math:`h = h' = 0`; with :math:`z = 1 + a^2u` and
    stiffnesses :math:`c_i = G c_i'` this gives the quadratic
    :math:`2c_1'z^2 + (3c_2' - wc_1')z - 2wc_2' = 0`, :math:`w = 1 + \Delta f a^2`, and
    :math:`G = z^3/(a^2(c_1'z + 2c_2'))`; for the paper stress
    :math:`G = (1 + \Delta f a^2)^2/(4a^2c_1')`. This applies when
    :math:`\Delta f a^2 > (c_1' + c_2')/(c_1' + 2c_2')`; otherwise the patterned and
    macroscopic spinodals coincide. NaN where :math:`\Delta f \le 0`.

    Parameters
    ----------
    params : Parameters or mapping, optional
        Model parameters (``phi_mean`` and ``chi`` required); see the module docstring.
    K_over_G : array_like
        Ratio :math:`K/G` (the paper uses 1).
    **kwargs
        Parameter values (arrays allowed) overriding those in ``params``.

    Returns
    -------
    numpy.ndarray
        :math:`G` on the patterned spinodal.
    """
    v = _resolve(params, kwargs, ("phi_mean", "chi"))
    c1, c2, a2, Df = _unit_stiffness(v, K_over_G)
    w = 1.0 + Df * a2
    with np.errstate(divide="ignore", invalid="ignore"):
        A = 2.0 * c1
        B = 3.0 * c2 - w * c1
        C = -2.0 * w * c2
        Q = -0.5 * (B + np.where(B >= 0, 1.0, -1.0) * np.sqrt(B * B - 4.0 * A * C))
        z = np.where(B >= 0, C / Q, Q / A)
        g_tangent = z * z * z / (a2 * (c1 * z + 2.0 * c2))
        g_macro = Df / (c1 + c2)
        distinct = Df * a2 > (c1 + c2) / (c1 + 2.0 * c2)
        g = np.where(Df > 0, np.where(distinct, g_tangent, g_macro), np.nan)
    return _scalarise(np.asarray(g))


def phase_diagram(
    params: ParamsLike = None, *, K_over_G: float | None = None, **grid: Any
) -> xr.Dataset:
    r"""Linear-stability phase diagram on the outer-product grid of the given parameters.

    Every parameter given as a one-dimensional array becomes a dimension of the result (in the
    order given); scalars and strings are stored as attributes. With ``K_over_G`` set, the bulk
    modulus is tied to the shear modulus, :math:`K =` ``K_over_G`` :math:`G` (the paper's
    :math:`G = K` cuts use ``K_over_G=1``), and ``K`` must not be given.

    Examples
    --------
    >>> ds = phase_diagram(phi_mean=np.linspace(0.05, 0.95, 200),
    ...                    chi=np.linspace(2, 4, 100), G=0.01, K=0.01, ell=2)
    >>> ds = phase_diagram(G=np.linspace(0, 0.05, 200), chi=np.linspace(2, 4, 100),
    ...                    phi_mean=0.4, K_over_G=1)

    Parameters
    ----------
    params : Parameters or mapping, optional
        Base parameters; entries of ``grid`` override them.
    K_over_G : float, optional
        If given, set :math:`K = ` ``K_over_G`` :math:`G`.
    **grid
        Parameter values: 1-D arrays span the grid, scalars are fixed.

    Returns
    -------
    xarray.Dataset
        Variables (see :func:`instability_case`, :func:`most_unstable_wavenumber`,
        :func:`unstable_band`):

        * ``case`` (int8), ``k_star``, ``s_max``, ``k1``, ``k2`` (the band, NaN if stable) on the
          full grid;
        * ``chi_spinodal_macro``, ``chi_spinodal_patterned``, ``chi_local_maximum`` and
          ``has_patterned_spinodal`` on the grid without the ``chi`` dimension.

    Notes
    -----
    A grid of :math:`10^6` points takes about 0.16 s (paper stress) and about 0.3 s
    (variational stress) on one core, 12-35 times less than a 400-point brute-force scan of
    :math:`s(k)`; see ``benchmarks/bench_stability.py``. The chi-independent maxima are
    computed once per point of the grid without the ``chi`` dimension.
    """
    base: dict[str, Any] = {}
    if isinstance(params, Parameters):
        base.update(params.to_dict())
    elif isinstance(params, Mapping):
        base.update(params)
    elif params is not None:
        raise TypeError("params must be a Parameters object, a mapping or None")
    base.update(grid)
    if K_over_G is not None:
        if "K" in grid:
            raise ParameterError("give either K or K_over_G, not both")
        base.pop("K", None)
    dims = [name for name, value in base.items() if np.ndim(value) == 1 and name in _NAMES]
    bad = [name for name, value in base.items() if np.ndim(value) > 1]
    if bad:
        raise ParameterError(f"grid parameter(s) {', '.join(bad)} must be scalars or 1-D arrays")
    values: dict[str, Any] = {}
    for name, value in base.items():
        if name in dims:
            shape = [1] * len(dims)
            shape[dims.index(name)] = len(value)
            values[name] = np.asarray(value).reshape(shape)
        else:
            values[name] = value
    if K_over_G is not None:
        values["K"] = K_over_G * np.asarray(values.get("G", 0.0), dtype=float)
    v = _resolve(values, {}, ("phi_mean", "chi"))

    c1, c2, a2, pref = _elastic(v)
    fh = _fh_curvature(v["phi_mean"])
    Df = 2.0 * v["chi"] - fh
    full = np.broadcast_arrays(Df, c1, c2, a2, pref)
    shape = full[0].shape
    # chi-independent maxima on the grid without the chi dimension, then broadcast
    red_dims = [d for d in dims if d != "chi"]
    red_full_shape = list(shape)
    if "chi" in dims:
        red_full_shape[dims.index("chi")] = 1
    red_shape = tuple(n for d, n in zip(dims, shape) if d != "chi")
    c1r, c2r, a2r, fhr = (np.broadcast_to(x, red_full_shape) for x in (c1, c2, a2, fh))
    maxima_red = _maxima(c1r, c2r, a2r)
    maxima = tuple(
        np.broadcast_to(x.reshape(red_full_shape), shape).ravel() for x in maxima_red
    )
    Dff, c1f, c2f, a2f, preff = (np.array(x, dtype=float).ravel() for x in full)
    out = _analyse(Dff, c1f, c2f, a2f, preff, maxima=maxima)

    data_vars: dict[str, Any] = {}
    attrs_long = {
        "case": "instability case 1-4 (1 spinodal, 2 patterned, 3 local maximum, 4 monotone)",
        "k_star": "most unstable wavenumber (local maximum of s over k > 0; 0 in case 4)",
        "s_max": "growth rate s(k_star)",
        "k1": "lower edge of the unstable band (0 in case 1, NaN if stable)",
        "k2": "upper edge of the unstable band (NaN if stable)",
    }
    for name in ("case", "k_star", "s_max", "k1", "k2"):
        data_vars[name] = (dims, out[name].reshape(shape), {"long_name": attrs_long[name]})

    patterned, _, m, _, m_q = maxima_red
    fhf = np.array(fhr, dtype=float).ravel()
    macro = 0.5 * (fhf + np.ravel(c1r) + np.ravel(c2r))
    spin = {
        "chi_spinodal_macro": macro,
        "chi_spinodal_patterned": np.where(patterned, 0.5 * (fhf - m), macro),
        "chi_local_maximum": np.where(patterned, 0.5 * (fhf - m_q), macro),
        "has_patterned_spinodal": patterned,
    }
    long = {
        "chi_spinodal_macro": "chi on the macroscopic spinodal, h(0) = 0",
        "chi_spinodal_patterned": "chi on the patterned spinodal, max h = 0 (instability boundary)",
        "chi_local_maximum": "chi at the boundary between cases 4 and 3",
        "has_patterned_spinodal": "patterned spinodal distinct from the macroscopic one",
    }
    for name, val in spin.items():
        data_vars[name] = (red_dims, val.reshape(red_shape), {"long_name": long[name]})

    coords: dict[str, Any] = {d: np.asarray(base[d]) for d in dims}
    attrs: dict[str, Any] = {}
    for name in _NAMES:
        if name in dims:
            continue
        if name == "K" and K_over_G is not None:
            continue
        value = v[name]
        if _SPECS[name].default is None and np.all(np.isnan(value)):
            continue  # a law's own parameter, unused here
        attrs[name] = value.item() if np.ndim(value) == 0 else value
    if K_over_G is not None:
        attrs["K_over_G"] = float(K_over_G)
        if "G" in dims:
            coords["K"] = ("G", K_over_G * np.asarray(base["G"], dtype=float))
        else:
            attrs["K"] = float(K_over_G * float(np.asarray(v["G"])))
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _finite_or_none(x: Any) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def summary(params: ParamsLike = None, **kwargs: Any) -> dict[str, Any]:
    """Stability summary of one parameter point as a JSON-ready dictionary.

    Keys: ``case`` (int), ``k_star``, ``s_max``, ``band`` (``[k1, k2]`` or ``None``),
    ``chi_spinodal_macro``, ``chi_spinodal_patterned``. Non-finite numbers become ``None``.
    This is what ``gelphase stability --json`` prints.
    """
    k_star, s_max = most_unstable_wavenumber(params, **kwargs)
    k1, k2 = unstable_band(params, **kwargs)
    band = None
    if np.isfinite(float(k1)) and np.isfinite(float(k2)):
        band = [float(k1), float(k2)]
    return {
        "case": int(instability_case(params, **kwargs)),
        "k_star": _finite_or_none(k_star),
        "s_max": _finite_or_none(s_max),
        "band": band,
        "chi_spinodal_macro": _finite_or_none(chi_spinodal_macroscopic(params, **kwargs)),
        "chi_spinodal_patterned": _finite_or_none(chi_spinodal_patterned(params, **kwargs)),
    }
