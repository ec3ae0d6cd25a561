r"""The semi-discrete 2D model: a pseudo-spectral discrete gradient flow on the reference grid.

Unknowns on the reference grid (:class:`~gelphase.twod.grid.ReferenceGrid`): the displacement
``u = (u1, u2)`` and the pore pressure ``p``; the swelling :math:`J = \det(\bar F + Du)` is carried
along as the differential variable of the DAE (``docs/model2d.md``, sections 2, 3 and 8).

**Discrete free energy** (the continuous one with every derivative a Fourier multiplier,
:math:`\Delta A = h_1h_2`)

.. math::

    \Psi_h(u) = \Delta A\sum_X\Big[Jf(\phi) + \tfrac12\,Dφ\cdot(JC^{-1})D\phi
                + e(c, y, J, \tilde J)\Big], \qquad F = \bar F + Du,\ \phi = \phi_0/J,

:math:`c = F:gF - 2`, :math:`y = gF:gF - 2`, :math:`\tilde J = gJ`, ``e`` the law's
``nonlocal_energy_2d``. Its gradient is :math:`\partial\Psi_h/\partial u = \Delta A\,D^TS` with the
discrete first Piola stress (all terms, mixing included; :meth:`Discretisation2D.stress`)

.. math::

    S = (f - \phi f')\operatorname{cof}F
        + \frac{(F r)\otimes r}{J}
        + \Big[\frac{\phi}{J}\,D\cdot w - \frac{D\phi\cdot w}{2J}\Big]\operatorname{cof}F
        + e_c\,gF + g(e_cF) + 2g(e_y\,gF) + (e_J + g\,e_{\tilde J})\operatorname{cof}F,

:math:`w = JC^{-1}D\phi`, :math:`r = R^TD\phi` (:math:`R` the rotation by 90 degrees, so that
:math:`\operatorname{cof}F = RFR^T` and :math:`JC^{-1} = RCR^T/J`).

**Semi-discrete DAE**

.. math::

    D^T\big(S - p\operatorname{cof}F\big) = 0 \quad\text{(mechanical equilibrium)},\qquad
    \frac{\mathrm d}{\mathrm dt}PJ = D\cdot\big((1-\phi)\,JC^{-1}Dp\big) \quad\text{(Darcy)},

with :math:`P` the projection that removes the three Fourier modes no derivative sees (the
Nyquist modes with :math:`\kappa = 0`; for odd grids it is the identity). Exact discrete
properties (each checked in ``tests/test_twod_discretisation.py``):

* network mass :math:`\sum\phi J\Delta A = \phi_0L_1L_2` by construction;
* cell volume :math:`\sum J\,\Delta A = \bar JL_1L_2` for every periodic ``u`` (the discrete null
  Lagrangian), so the solvent volume :math:`\sum(J - \phi_0)\Delta A` is constant;
* dissipation: :math:`\dot\Psi_h = \Delta A\sum p\,\dot J = -\Delta A\sum(1-\phi)\,Dp\cdot JC^{-1}Dp
  \le 0` (the discrete Piola identity :math:`D^T\operatorname{cof}F = 0` and the antisymmetry of
  ``D``).

**Newton systems.** A BDF step (and the consistent initial state, ``c = 0``) solves

.. math::

    r_J = PJ(u) - b - c\,D\cdot\big((1-\phi)JC^{-1}Dp\big) = 0,\qquad r_u = D^T(S - p\operatorname{cof}F) = 0

for ``(u, p)``. Its Jacobian-vector products are complex-step derivatives of the residual
(exact to round-off); its preconditioner is the exact inverse of the Newton matrix at the
homogeneous state, diagonal in Fourier space (3 x 3 per wavevector, the discrete counterpart of
:func:`gelphase.twod.stability.mode_matrices`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.laws import get_law
from ..parameters import Parameters
from .grid import ReferenceGrid
from .model import DEFAULT_COUPLE_MODULUS, check_nonnegative, principal_stretches, single_run_values
from .stability import _law_derivatives

__all__ = ["DEFAULT_COUPLE_MODULUS", "Discretisation2D", "Fields", "difference_product"]

#: complex-step size of the Jacobian-vector products
COMPLEX_STEP = 1e-30
#: relative step of the difference-quotient Jacobian-vector products (square root of the
#: machine epsilon)
DIFFERENCE_STEP = float(np.sqrt(np.finfo(float).eps))


def difference_product(residual, w: NDArray, v: NDArray, r0: NDArray, weights: NDArray,
                       w_norm: float | None = None) -> NDArray:
    r"""The one-sided difference quotient :math:`(r(w + \epsilon v) - r(w))/\epsilon` of a
    residual function ``residual(w)`` with ``r0 = residual(w)``, :math:`\epsilon =
    \sqrt{\varepsilon_\mathrm{mach}}(1 + \|Ww\|)/\|Wv\|` (root-mean-square norms with the
    unknown ``weights``; ``w_norm``: ``|W w|`` if already known; Brown & Saad 1990)."""
    nv = float(np.sqrt(np.mean((weights * v) ** 2)))
    if nv == 0.0:
        return np.zeros_like(r0)
    if w_norm is None:
        w_norm = float(np.sqrt(np.mean((weights * w) ** 2)))
    eps = DIFFERENCE_STEP * (1.0 + w_norm) / nv
    return (residual(w + eps * v) - r0) / eps


@dataclass
class Fields:
    """Kinematic fields of a displacement (each of shape ``(N1, N2)``)."""

    F11: NDArray
    F12: NDArray
    F21: NDArray
    F22: NDArray
    Ft11: NDArray
    Ft12: NDArray
    Ft21: NDArray
    Ft22: NDArray
    J: NDArray
    Jt: NDArray
    phi: NDArray

    @property
    def invariants(self) -> tuple[NDArray, NDArray]:
        """``(c, y) = (F:gF - 2, gF:gF - 2)``."""
        c = self.F11 * self.Ft11 + self.F12 * self.Ft12 + self.F21 * self.Ft21 + self.F22 * self.Ft22 - 2.0
        y = self.Ft11 * self.Ft11 + self.Ft12 * self.Ft12 + self.Ft21 * self.Ft21 + self.Ft22 * self.Ft22 - 2.0
        return c, y

    @cached_property
    def metric(self) -> tuple[NDArray, NDArray, NDArray]:
        """``(A11, A12, A22)`` of :math:`A = JC^{-1} = \\operatorname{cof}F^T\\operatorname{cof}F/J`."""
        J = self.J
        return ((self.F22 * self.F22 + self.F12 * self.F12) / J,
                -(self.F22 * self.F21 + self.F12 * self.F11) / J,
                (self.F21 * self.F21 + self.F11 * self.F11) / J)


class Discretisation2D:
    """The semi-discrete 2D model on a reference grid for one parameter set and base state.

    Parameters
    ----------
    params : Parameters or mapping
        Model parameters (flux ``"A"``, stress ``"variational"``, ``G > 0``).
    grid : ReferenceGrid
        The reference grid; its ``ell`` must equal the parameters' ``ell``.
    base : {"isotropic", "confined"}
        The mean deformation gradient of the cell.
    """

    #: the name of this discretisation in run files and output attributes
    scheme = "spectral"
    #: matrix factorisations made (none: the preconditioner is a Fourier-space inverse)
    factorisations = 0
    #: step coefficient of the equilibrium solves (exactly 0 here: the projection removes the
    #: modes no derivative sees; :func:`~gelphase.twod.integrator.consistent_state`)
    equilibrium_shift = 0.0
    #: highest NDF order of its runs (:class:`~gelphase.twod.integrator.KrylovNDF`): 5. On the
    #: benchmark case (32 x 32 to t = 300) orders up to 5 take 38 % fewer steps than NDF2 and are
    #: closer to a reference at 100 times smaller tolerances, with the same domain counts; the
    #: round-off growth once seen with them does not reproduce (benchmarks/RESULTS.md,
    #: "Integrator order")
    max_order = 5

    def __init__(self, params: Parameters | Mapping[str, Any], grid: ReferenceGrid, base: str,
                 *, couple_modulus: float = DEFAULT_COUPLE_MODULUS):
        self.couple_modulus = check_nonnegative("couple_modulus", couple_modulus)
        self.values = single_run_values(params, base, grid.ell)
        self.grid = grid
        self.base = base
        self.law = get_law(str(self.values["rheology"]))
        self.a = tuple(float(x) for x in self.law.arguments(self.values))
        self.phi0 = float(self.values["phi0"])
        self.chi = float(self.values["chi"])
        self.phi_mean = float(self.values["phi_mean"])
        self.J_mean = self.phi0 / self.phi_mean
        mu1, mu2 = principal_stretches(base, self.J_mean)
        self.Fbar = (float(mu1), float(mu2))
        ops = grid.operators("real")
        # the Nyquist lines of an even grid: there a derivative vanishes along one axis, so the
        # modes are unseen by it (a checkerboard along that axis would cost no gradient energy
        # and grow); the scheme is the Galerkin projection that removes them
        blind = (ops["kappa1"] != ops["K1"]) | (ops["kappa2"] != ops["K2"])
        blind = np.broadcast_to(blind, ops["E"].shape).copy()
        self._blind = blind
        self._precond_cache: dict[tuple, NDArray] = {}
        pb = self.phi_mean
        #: coefficients of the preconditioner: the mixing curvature f'' and the Darcy mobility
        #: 1 - phi of the homogeneous state it linearises (see :meth:`adapt_preconditioner`)
        self.preconditioner_coefficients = (1.0 / pb + 1.0 / (1.0 - pb) - 2.0 * self.chi, 1.0 - pb)
        self.n_fields = 4  # J, u1, u2, p per point

    # ------------------------------------------------------------------ layout
    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def settings(self) -> dict[str, Any]:
        """The scheme's own settings (none: ``couple_modulus`` belongs to the model)."""
        return {}

    def representable(self, J: NDArray) -> NDArray:
        """An initial swelling as this scheme holds it: unchanged (the consistent-state solve
        projects out the blind modes, :meth:`project`)."""
        return J

    def checkpoint_state(self) -> dict[str, Any]:
        """Nothing: the Fourier preconditioner is a function of the state and ``c`` alone."""
        return {}

    def restore_state(self, state: Mapping[str, Any]) -> None:
        """Nothing to restore (:meth:`checkpoint_state`)."""

    def project(self, a: NDArray) -> NDArray:
        """:math:`Pa`: ``a`` without the Fourier modes no derivative sees (identity if none)."""
        if not self._blind.any():
            return a
        if np.iscomplexobj(a):
            return self.project(a.real) + 1j * self.project(a.imag)
        axes = (-2, -1)
        a_hat = np.fft.rfft2(a, axes=axes)
        a_hat[..., self._blind] = 0.0
        return np.fft.irfft2(a_hat, s=self.shape, axes=axes)

    # ------------------------------------------------------------------ kinematics
    def fields(self, u1: NDArray, u2: NDArray) -> Fields:
        g = self.grid
        d11, d12, t11, t12 = g.derivatives_and_smoothed(u1)
        d21, d22, t21, t22 = g.derivatives_and_smoothed(u2)
        m1, m2 = self.Fbar
        F11, F12, F21, F22 = m1 + d11, d12, d21, m2 + d22
        J = F11 * F22 - F12 * F21
        return Fields(F11, F12, F21, F22, m1 + t11, t12, t21, m2 + t22, J, g.smooth(J), self.phi0 / J)

    def admissible(self, s: Fields) -> bool:
        """Whether the fields lie in the law's admissible set (``NetworkLaw.admissible_2d``)
        with ``0 < phi < 1``."""
        _, y = s.invariants
        with np.errstate(invalid="ignore"):
            ok = (np.all(np.isfinite(s.J)) and np.all(s.J > self.phi0)
                  and np.all(self.law.admissible_2d(y, s.J, s.Jt, self.a)))
        return bool(ok)

    # ------------------------------------------------------------------ network rotation
    def _rotation(self, s: Fields) -> tuple[NDArray, NDArray, NDArray]:
        """Rotation angle theta of ``F Fbar^-1`` and ``(dtheta/ds, dtheta/dt)`` with
        ``s = G21 - G12``, ``t = G11 + G22`` (``G = F Fbar^-1``)."""
        m1, m2 = self.Fbar
        sk = s.F21 / m1 - s.F12 / m2
        tr = s.F11 / m1 + s.F22 / m2
        theta = np.arctan(sk / tr)
        r2 = sk * sk + tr * tr
        return theta, tr / r2, -sk / r2

    # ------------------------------------------------------------------ energy and stress
    def _mixing(self, phi: NDArray) -> tuple[NDArray, NDArray]:
        """Flory-Huggins ``f(phi)`` and ``f - phi f'``."""
        chi = self.chi
        lp, lq = np.log(phi), np.log(1.0 - phi)
        f = phi * lp + (1.0 - phi) * lq + chi * phi * (1.0 - phi)
        fp = lp - lq + chi * (1.0 - 2.0 * phi)
        return f, f - phi * fp

    def energy_density(self, u1: NDArray, u2: NDArray) -> NDArray:
        """Free energy per reference area at every grid point (its sum times ``dA`` is Psi_h)."""
        s = self.fields(u1, u2)
        q1, q2 = self.grid.gradient(s.phi)
        A11, A12, A22 = s.metric
        f, _ = self._mixing(s.phi)
        grad = 0.5 * (q1 * (A11 * q1 + A12 * q2) + q2 * (A12 * q1 + A22 * q2))
        c, y = s.invariants
        out = s.J * f + grad + self.law.nonlocal_energy_2d(c, y, s.J, s.Jt, self.a)
        if self.couple_modulus > 0.0:
            t1, t2 = self.grid.gradient(self._rotation(s)[0])
            out = out + 0.5 * self.couple_modulus * (t1 * t1 + t2 * t2)
        return out

    def free_energy(self, u1: NDArray, u2: NDArray) -> float:
        r""":math:`\Psi_h` (per unit depth of the plane-strain cell)."""
        return float(np.sum(self.energy_density(u1, u2)) * self.grid.cell_area)

    def stress(self, u1: NDArray, u2: NDArray, s: Fields | None = None) -> tuple[NDArray, ...]:
        """The discrete first Piola stress ``S`` (module docstring): ``(S11, S12, S21, S22)``."""
        g = self.grid
        if s is None:
            s = self.fields(u1, u2)
        J, phi = s.J, s.phi
        C11, C12, C21, C22 = s.F22, -s.F21, -s.F12, s.F11  # cof F
        q1, q2 = g.gradient(phi)
        A11, A12, A22 = s.metric
        w1 = A11 * q1 + A12 * q2
        w2 = A12 * q1 + A22 * q2
        divw = g.divergence(w1, w2)
        r1, r2 = -q2, q1
        Fr1 = s.F11 * r1 + s.F12 * r2
        Fr2 = s.F21 * r1 + s.F22 * r2
        _, osmotic = self._mixing(phi)
        iso = osmotic + phi / J * divw - 0.5 * (q1 * w1 + q2 * w2) / J
        # network
        c, y = s.invariants
        ec, ey, eJ, eJt = self.law.nonlocal_energy_2d_gradient(c, y, J, s.Jt, self.a)
        iso = iso + eJ + g.smooth(eJt * np.ones_like(J))
        Ft = (s.Ft11, s.Ft12, s.Ft21, s.Ft22)
        F = (s.F11, s.F12, s.F21, s.F22)
        if np.ndim(ec) == 0 and np.ndim(ey) == 0 and ey == 0.0:
            net = [2.0 * ec * t for t in Ft]  # g(ec F) = ec gF
        else:
            net = [ec * t + g.smooth(ec * f + 2.0 * ey * t) for t, f in zip(Ft, F)]
        if self.couple_modulus > 0.0:
            theta, d_s, d_t = self._rotation(s)
            t1, t2 = g.gradient(theta)
            lap = -self.couple_modulus * g.divergence(t1, t2)
            m1, m2 = self.Fbar
            net[0] = net[0] + lap * d_t / m1
            net[3] = net[3] + lap * d_t / m2
            net[2] = net[2] + lap * d_s / m1
            net[1] = net[1] - lap * d_s / m2
        S11 = Fr1 * r1 / J + net[0] + iso * C11
        S12 = Fr1 * r2 / J + net[1] + iso * C12
        S21 = Fr2 * r1 / J + net[2] + iso * C21
        S22 = Fr2 * r2 / J + net[3] + iso * C22
        return S11, S12, S21, S22

    # ------------------------------------------------------------------ equations
    def _equations(self, u1, u2, p, s: Fields):
        """``(mechanics_1, mechanics_2, darcy)``: ``D^T(S - p cof F)`` and the Darcy divergence."""
        g = self.grid
        S11, S12, S21, S22 = self.stress(u1, u2, s)
        C11, C12, C21, C22 = s.F22, -s.F21, -s.F12, s.F11
        m1 = -g.divergence(S11 - p * C11, S12 - p * C12)
        m2 = -g.divergence(S21 - p * C21, S22 - p * C22)
        p1, p2 = g.gradient(p)
        A11, A12, A22 = s.metric
        mob = 1.0 - s.phi
        darcy = g.divergence(mob * (A11 * p1 + A12 * p2), mob * (A12 * p1 + A22 * p2))
        return m1, m2, darcy

    def mechanics(self, u1: NDArray, u2: NDArray, p: NDArray) -> tuple[NDArray, NDArray]:
        """The mechanical-equilibrium residual :math:`D^T(S - p\\operatorname{cof}F)`."""
        m1, m2, _ = self._equations(u1, u2, p, self.fields(u1, u2))
        return m1, m2

    def darcy(self, u1: NDArray, u2: NDArray, p: NDArray) -> NDArray:
        """:math:`\\dot J = D\\cdot((1-\\phi)JC^{-1}Dp)`."""
        return self._equations(u1, u2, p, self.fields(u1, u2))[2]

    def residual(self, w: NDArray, b: NDArray, c: float) -> NDArray:
        """Newton residual ``(r_J, r_u1, r_u2)`` (shape ``(3, N1, N2)``) of ``w = (u1, u2, p)``."""
        u1, u2, p = w
        s = self.fields(u1, u2)
        m1, m2, darcy = self._equations(u1, u2, p, s)
        return self.project(np.stack((s.J - c * darcy, m1, m2))) - np.stack((b, 0 * b, 0 * b))

    def jvp(self, w: NDArray, v: NDArray, b: NDArray, c: float) -> NDArray:
        """The Newton matrix at ``w`` applied to ``v`` (complex-step derivative, exact to round-off)."""
        h = COMPLEX_STEP
        return self.residual(w + (1j * h) * v, b.astype(complex), c).imag / h

    def jvp_difference(self, w: NDArray, v: NDArray, b: NDArray, c: float, r0: NDArray,
                       weights: NDArray, w_norm: float | None = None) -> NDArray:
        r"""The Newton matrix at ``w`` applied to ``v`` by a one-sided difference quotient,

        .. math:: N(w)v \approx \frac{r(w + \epsilon v) - r(w)}{\epsilon},\qquad
                  \epsilon = \sqrt{\varepsilon_\mathrm{mach}}\,
                  \frac{1 + \|Ww\|}{\|Wv\|}

        (``r0 = r(w)``, ``W`` the unknown ``weights``, root-mean-square norms; Brown & Saad
        1990). One residual per product against about three for :meth:`jvp`, with a relative
        error of order :math:`\sqrt{\varepsilon_\mathrm{mach}}`: enough for the inexact Newton
        corrections of a time step (GMRES tolerance 1e-4), not for the Fourier mode checks.
        ``w_norm``: the norm ``|W w|`` if already known (the same for every product of one
        Newton correction)."""
        return difference_product(lambda x: self.residual(x, b, c), w, v, r0, weights, w_norm)

    # ------------------------------------------------------------------ preconditioner
    def _mode_matrix(self, c: float) -> NDArray:
        """Newton matrix at the homogeneous state per rfft2 wavevector, shape ``(N1, N2h, 3, 3)``."""
        ops = self.grid.operators("real")
        k1f, k2f = np.broadcast_arrays(ops["kappa1"], ops["kappa2"])
        E = ops["E"]
        v = dict(self.values)
        e = _law_derivatives({k: np.asarray(x) for k, x in v.items()}, self.base)
        e = {k: float(x) for k, x in e.items()}
        pb, Jb = self.phi_mean, self.J_mean
        mu1, mu2 = self.Fbar
        k1, k2 = k1f / mu1, k2f / mu2
        w1, w2 = k1f * mu1, k2f * mu2
        kk = k1f * k1f + k2f * k2f
        u = k1 * k1 + k2 * k2
        fpp, mob = self.preconditioner_coefficients
        alpha = pb * pb * Jb * (fpp + u) + Jb * Jb * (e["eJJ"] + E * (2.0 * e["eJJt"] + E * e["eJtJt"]))
        beta = 2.0 * (e["ec"] * E + e["ey"] * E * E) * kk
        aww = e["ecc"] * (1.0 + E) ** 2 + 4.0 * e["ecy"] * E * (1.0 + E) + 4.0 * e["eyy"] * E * E
        awk = Jb * (e["ecJ"] * (1.0 + E) + e["ecJt"] * (1.0 + E) * E + 2.0 * e["eyJ"] * E
                    + 2.0 * e["eyJt"] * E * E)
        H11 = alpha * k1 * k1 + beta + aww * w1 * w1 + 2.0 * awk * w1 * k1
        H12 = alpha * k1 * k2 + aww * w1 * w2 + awk * (w1 * k2 + k1 * w2)
        H22 = alpha * k2 * k2 + beta + aww * w2 * w2 + 2.0 * awk * w2 * k2
        # network rotation gradient: eta |kappa|^2 / 4 (k_perp k_perp^T), k_perp = (-k2, k1)
        rot = 0.25 * self.couple_modulus * kk
        H11 = H11 + rot * k2 * k2
        H12 = H12 - rot * k1 * k2
        H22 = H22 + rot * k1 * k1
        N = np.zeros(E.shape + (3, 3), dtype=complex)
        N[..., 0, 0] = 1j * Jb * k1
        N[..., 0, 1] = 1j * Jb * k2
        N[..., 0, 2] = c * mob * Jb * u
        N[..., 1, 0] = H11
        N[..., 1, 1] = H12
        N[..., 2, 0] = H12
        N[..., 2, 1] = H22
        N[..., 1, 2] = 1j * Jb * k1
        N[..., 2, 2] = 1j * Jb * k2
        return N

    def adapt_preconditioner(self, s: Fields) -> None:
        r"""Let the preconditioner linearise an effective homogeneous state of the fields ``s``:
        the mean swelling with the cell averages of the mixing stiffness
        :math:`\phi^2f''(\phi)/J` and of the Darcy coefficient :math:`(1-\phi)J` (the
        coefficients that change sign or scale most when the mixture separates)."""
        phi, J = s.phi, s.J
        Jb, pb = self.J_mean, self.phi_mean
        fpp = 1.0 / phi + 1.0 / (1.0 - phi) - 2.0 * self.chi
        fpp_eff = float(np.mean(phi * phi * fpp / J)) * Jb / (pb * pb)
        mob_eff = float(np.mean((1.0 - phi) * J)) / Jb
        self.preconditioner_coefficients = (fpp_eff, mob_eff)

    def mode_matrix(self, c: float) -> NDArray:
        """The homogeneous-state Newton matrix per wavevector (rows ``r_J, r_u1, r_u2``, columns
        ``u1, u2, p``; rfft2 layout)."""
        return self._mode_matrix(c)

    def _inverse_modes(self, c: float) -> NDArray:
        key = (c, *self.preconditioner_coefficients)
        inv = self._precond_cache.get(key)
        if inv is None:
            N = self._mode_matrix(c)
            dead = self._blind.copy()
            dead[0, 0] = True
            N[dead] = np.eye(3)
            inv = np.linalg.inv(N)
            inv[dead] = 0.0
            if len(self._precond_cache) > 8:
                self._precond_cache.clear()
            self._precond_cache[key] = inv
        return inv

    def precondition(self, r: NDArray, c: float) -> NDArray:
        """The exact inverse of the homogeneous-state Newton matrix applied to ``r``."""
        inv = self._inverse_modes(c)
        r_hat = np.fft.rfft2(r, axes=(1, 2))
        x_hat = np.einsum("...ij,j...->i...", inv, r_hat)
        return np.fft.irfft2(x_hat, s=self.shape, axes=(1, 2))
