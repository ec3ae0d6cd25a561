r"""The local semi-discrete 2D model: P1 finite elements on the triangulated reference grid.

Unknowns at the nodes :math:`X_{ij} = (ih_1, jh_2)` of the periodic reference grid: the
displacement :math:`u = (u_1, u_2)` and the pore pressure :math:`p`. The mesh
(:class:`~gelphase.twod.local.mesh.TriangleMesh`) splits every cell along the diagonal from
:math:`(i, j)` to :math:`(i+1, j+1)`; one orientation for the whole mesh, so the scheme is
symmetric under the reflection :math:`X_1 \leftrightarrow X_2` of a square grid but not under a
90-degree rotation (the error of that symmetry is :math:`O(h^2)`: ``docs/model2d.md`` section 11
gives the measured size).

**Kinematics.** :math:`F_T = \bar F + \nabla_hu` and :math:`J_T = \det F_T` on every triangle (P1);
the nodal swelling is the mean over the six triangles of a node,
:math:`J_i = (3A_i)^{-1}\sum_{T\ni i}|T|J_T` (:math:`A_i = h_1h_2`), and :math:`\phi_i = \phi_0/J_i`.

**Discrete free energy**

.. math::

    \Psi_h = \sum_iA_iJ_if(\phi_i)
      + \sum_T|T|\Big[\tfrac12(\nabla_h\phi)_T\cdot A_T(\nabla_h\phi)_T
      + e(c_T, y_T, J_T, \tilde J_T)\Big]
      + \frac\eta2\sum_{T}|T|\,|D_h\theta|_T^2 ,

* :math:`A_T = J_TC_T^{-1}` (the lab metric), :math:`\nabla_h\phi` the P1 gradient of the nodal
  :math:`\phi`;
* the network law's ``nonlocal_energy_2d`` with :math:`c_T = F_T:\tilde F_T - 2`,
  :math:`y_T = \tilde F_T:\tilde F_T - 2`, :math:`\tilde F_T = \bar F + \nabla_h\tilde u`,
  :math:`\tilde u = g_hu` and :math:`\tilde J_T` the vertex mean of :math:`\zeta = g_hJ`
  (:math:`g_h = (1 - \ell^2\Delta_h)^{-1}`, :math:`\Delta_h` the five-point Laplacian). With this
  choice the bulk term :math:`\sum_T|T|(J_T - 1)(\tilde J_T - 1) = \sum_iA_i(J_i - 1)\,g_h(J - 1)_i`
  is the symmetric nodal form of :math:`\int(J-1)g(J-1)`; at :math:`\ell = 0` the law is evaluated
  at :math:`\tilde J_T`, the vertex mean of the nodal swelling, not at :math:`J_T` (an
  :math:`O(h^2)` difference);
* :math:`\theta_T` the rotation angle of :math:`F_T\bar F^{-1}` (``docs/model2d.md`` section 9) and
  :math:`|D_h\theta|^2_T` the forward differences of :math:`\theta` to the triangles of the same
  orientation in the neighbouring cells (each of the two families of triangles is a rectangular
  lattice; the term is the five-point gradient energy on each).

**Semi-discrete DAE** (:math:`p` the multiplier of the nodal swelling)

.. math::

    \frac{\partial\Psi_h}{\partial u} - \sum_ip_iA_i\frac{\partial J_i}{\partial u} = 0,\qquad
    A_i\frac{\mathrm dJ_i}{\mathrm dt} = -\sum_T|T|\,(\nabla_hN_i)_T\cdot m_TA_T(\nabla_hp)_T,
    \quad m_T = 1 - \phi_0/J_T .

Exact discrete properties (``tests/test_twod_local.py``; ``docs/model2d.md`` section 11):

* cell volume :math:`\sum_iA_iJ_i = \sum_T|T|J_T = \det\bar F\,L_1L_2` for every periodic ``u``:
  :math:`J_T = \det\bar F + \operatorname{cof}\bar F:\nabla_hu_T + \det\nabla_hu_T`, the mean of
  :math:`\nabla u_h` over the periodic cell is zero and :math:`\det\nabla u_h` is a divergence
  for the continuous piecewise linear :math:`u_h`; each triangle has three vertices;
* network mass :math:`\sum_iA_i\phi_iJ_i = \phi_0L_1L_2`, node by node;
* the Darcy right-hand side sums to zero (:math:`\sum_iN_i = 1`);
* :math:`\sum_iA_ip_i\dot J_i = -\sum_T|T|m_T\nabla_hp\cdot A_T\nabla_hp`
  (:math:`\sum_ip_i\nabla N_i = \nabla p_h`), and on solutions of the mechanics
  :math:`\dot\Psi_h = \sum_iA_ip_i\dot J_i \le 0`.

Measured (``benchmarks/bench_local_scheme.py``): the mechanics equals the complex-step gradient
to 5e-15; growth rates of grid modes converge to the continuous ones at order 2.0 (2.01-2.03 on
the finest refinement, L/32 to L/64); the rotation asymmetry of the mesh is O(h^2); the
extended Newton matrix has at most 101 nonzeros per row (mean 36) on every grid. The nodal
swelling does not see the Nyquist modes (at the homogeneous state) nor, on grids divisible by
3, the two modes of period three along the mesh diagonal (at every state): with ``c = 0`` the
Newton matrix is then singular.

**Newton systems.** A BDF step (``c`` its coefficient; ``c = 0`` the consistent state) solves
:math:`r_J = J_i(u) - b_i - c\,\mathrm{Darcy}_i = 0`,
:math:`r_u = A_i^{-1}(\partial\Psi_h/\partial u - \sum p_iA_i\partial J_i/\partial u) = 0`
(:meth:`LocalDiscretisation2D.residual`, with :math:`g_h` applied by FFT). The same equations
with the smoothed fields and the smoothings of the adjoint (stress) fields as unknowns,
:math:`(\tilde u_1, \tilde u_2, \zeta, \lambda_1, \lambda_2, \mu)`, each with its Helmholtz
equation :math:`(1 - \ell^2\Delta_h)x = s`, form the *extended system*
(:meth:`LocalDiscretisation2D.extended_residual`), every equation of which couples only nodes
at most :data:`REACH` grid steps apart: its Newton matrix is sparse
(:mod:`gelphase.twod.local.sparse`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...model.laws import get_law
from ...parameters import ParameterError, Parameters
from ..grid import ReferenceGrid
from ..model import DEFAULT_COUPLE_MODULUS, check_nonnegative, principal_stretches, single_run_values
from .mesh import TriangleMesh, shift

__all__ = ["LocalDiscretisation2D", "LocalFields", "COMPLEX_STEP", "PENALTY_MARGIN_POWER", "REACH",
           "FIELD_REACH", "N_EXTENDED", "EXTENDED_FIELDS"]

#: complex-step size of the derivatives
COMPLEX_STEP = 1e-30
#: the swelling penalty of a triangle is weighted by ((J_mean - phi0) / (Jv_T - phi0))^q, q this
#: power, Jv_T the vertex mean of the nodal swellings: 1 at the homogeneous state, large where
#: the network is nearly dry (docs/model2d.md section 11, "The penalty relative to the dry limit")
PENALTY_MARGIN_POWER = 2
#: the largest distance (grid steps along either axis) between a node and the nodes whose
#: unknowns enter its equations in the extended system
REACH = 3
#: the unknowns per node of the extended system, in order
EXTENDED_FIELDS = ("u1", "u2", "p", "ut1", "ut2", "zeta", "lam1", "lam2", "mu")
N_EXTENDED = len(EXTENDED_FIELDS)
#: per unknown of the extended system: the largest distance (grid steps along either axis) from
#: its node to the nodes of the equations it enters. The displacement enters the mechanics up to
#: :data:`REACH` steps away (through the nodal swelling, the triangle fields and their adjoints);
#: the pressure (Darcy, the multiplier term) and the auxiliary fields (their Helmholtz equations
#: and the triangle fields of the nodes they sit on) one step. Checked against the dense
#: Jacobian in tests/test_twod_local.py.
FIELD_REACH = (REACH, REACH, 1, 1, 1, 1, 1, 1, 1)


@dataclass
class LocalFields:
    """Kinematic fields of a displacement: triangle fields ``(2, N1, N2)``, nodal ``(N1, N2)``."""

    F: tuple[NDArray, NDArray, NDArray, NDArray]   # F11, F12, F21, F22 per triangle
    Ft: tuple[NDArray, NDArray, NDArray, NDArray]  # smoothed deformation gradient per triangle
    J: NDArray      # J_T
    Jt: NDArray     # smoothed swelling per triangle (vertex mean of zeta)
    Jn: NDArray     # nodal swelling J_i
    phi: NDArray    # nodal phi_i
    zeta: NDArray   # g_h J_i (nodal)

    @property
    def cof(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        F11, F12, F21, F22 = self.F
        return F22, -F21, -F12, F11

    @property
    def metric(self) -> tuple[NDArray, NDArray, NDArray]:
        """``(A11, A12, A22)`` of :math:`A_T = J_TC_T^{-1}`."""
        F11, F12, F21, F22 = self.F
        J = self.J
        return ((F22 * F22 + F12 * F12) / J, -(F22 * F21 + F12 * F11) / J, (F21 * F21 + F11 * F11) / J)

    @property
    def invariants(self) -> tuple[NDArray, NDArray]:
        """``(c, y) = (F:Ft - 2, Ft:Ft - 2)`` per triangle."""
        c = sum(a * b for a, b in zip(self.F, self.Ft)) - 2.0
        y = sum(b * b for b in self.Ft) - 2.0
        return c, y


class LocalDiscretisation2D:
    r"""The local (P1) semi-discrete 2D model for one parameter set and base state.

    Parameters
    ----------
    params : Parameters or mapping
        Model parameters (flux ``"A"``, stress ``"variational"``, ``G > 0``, one value each).
    grid : ReferenceGrid
        The reference grid; its ``ell`` must equal the parameters' ``ell``.
    base : {"isotropic", "confined"}
        The mean deformation gradient of the cell.
    couple_modulus : float
        The couple-stress modulus ``eta >= 0`` of the network rotation gradient.
    swelling_penalty : float
        ``beta >= 0`` of the penalty :math:`\tfrac\beta2\sum_T|T|\,w_T(J_T - \bar J_{n,T})^2` on
        the deviation of each triangle's swelling from the vertex mean of the nodal swellings
        (default 0: none), with the weight :math:`w_T = ((\bar J - \phi_0)/(\bar J_{n,T} -
        \phi_0))^q` (:data:`PENALTY_MARGIN_POWER`), 1 at the homogeneous state and large where
        the network is nearly dry. It holds the triangle-swelling mode that the nodal swelling
        does not see, and keeps every triangle off the dry limit :math:`J_T = \phi_0`
        (docs/model2d.md section 11). For smooth fields the deviation is O(h) (a P1 gradient
        is the derivative at an edge midpoint, not at the centroid), so the penalty is a
        consistent O(h^2) change of the energy, of the order of the scheme's own error.
    """

    def __init__(self, params: Parameters | Mapping[str, Any], grid: ReferenceGrid, base: str,
                 *, couple_modulus: float = DEFAULT_COUPLE_MODULUS, swelling_penalty: float = 0.0):
        if not isinstance(grid, ReferenceGrid):
            raise ParameterError(f"grid = {grid!r} is not a ReferenceGrid")
        self.couple_modulus = check_nonnegative("couple_modulus", couple_modulus)
        self.swelling_penalty = check_nonnegative("swelling_penalty", swelling_penalty)
        self.values = single_run_values(params, base, grid.ell)
        self.grid = grid
        self.mesh = TriangleMesh(grid)
        self.base = base
        self.law = get_law(str(self.values["rheology"]))
        self.a = tuple(float(x) for x in self.law.arguments(self.values))
        self.phi0 = float(self.values["phi0"])
        self.chi = float(self.values["chi"])
        self.phi_mean = float(self.values["phi_mean"])
        self.J_mean = self.phi0 / self.phi_mean
        mu1, mu2 = principal_stretches(base, self.J_mean)
        self.Fbar = (float(mu1), float(mu2))

    # ------------------------------------------------------------------ layout and input
    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    def _check(self, name: str, a: Any, leading: tuple[int, ...] = ()) -> NDArray:
        arr = np.asarray(a)
        want = leading + self.shape
        if arr.shape != want:
            raise ParameterError(f"{name} has shape {arr.shape}: expected {want} on this grid")
        if not np.issubdtype(arr.dtype, np.number):
            raise ParameterError(f"{name} has dtype {arr.dtype}: expected numbers")
        return arr

    # ------------------------------------------------------------------ kinematics
    def fields(self, u1: NDArray, u2: NDArray, ut1: NDArray | None = None, ut2: NDArray | None = None,
               zeta: NDArray | None = None) -> LocalFields:
        """The fields of the displacement ``u``; the smoothed ``ut = g_h u`` and ``zeta = g_h J``
        are computed (FFT) unless given (the extended system)."""
        m = self.mesh
        m1, m2 = self.Fbar
        d11, d12 = m.gradient(u1)
        d21, d22 = m.gradient(u2)
        F = (m1 + d11, d12, d21, m2 + d22)
        J = F[0] * F[3] - F[1] * F[2]
        Jn = m.nodal_mean(J)
        if ut1 is None:
            ut1, ut2 = m.smooth(u1), m.smooth(u2)
        if zeta is None:
            zeta = m.smooth(Jn)
        t11, t12 = m.gradient(ut1)
        t21, t22 = m.gradient(ut2)
        Ft = (m1 + t11, t12, t21, m2 + t22)
        return LocalFields(F, Ft, J, m.vertex_mean(zeta), Jn, self.phi0 / Jn, zeta)

    def admissible(self, s: LocalFields) -> bool:
        """Whether every triangle is in the law's admissible set with ``0 < phi < 1`` at the
        nodes and ``J_T > phi0`` (positive mobility)."""
        _, y = s.invariants
        with np.errstate(invalid="ignore"):
            ok = (np.all(np.isfinite(s.J)) and np.all(s.J > self.phi0) and np.all(s.Jn > self.phi0)
                  and np.all(self.law.admissible_2d(y, s.J, s.Jt, self.a)))
        return bool(ok)

    # ------------------------------------------------------------------ pieces of the energy
    def _mixing(self, phi: NDArray) -> tuple[NDArray, NDArray]:
        """Flory-Huggins ``f(phi)`` and ``f - phi f'`` (= d(J f(phi0/J))/dJ)."""
        chi = self.chi
        lp, lq = np.log(phi), np.log(1.0 - phi)
        f = phi * lp + (1.0 - phi) * lq + chi * phi * (1.0 - phi)
        fp = lp - lq + chi * (1.0 - 2.0 * phi)
        return f, f - phi * fp

    def _rotation(self, s: LocalFields) -> tuple[NDArray, NDArray, NDArray]:
        """Rotation angle theta_T of ``F_T Fbar^-1`` and its derivatives with respect to
        ``sk = G21 - G12`` and ``tr = G11 + G22`` (``G = F Fbar^-1``)."""
        m1, m2 = self.Fbar
        F11, F12, F21, F22 = s.F
        sk = F21 / m1 - F12 / m2
        tr = F11 / m1 + F22 / m2
        r2 = sk * sk + tr * tr
        return np.arctan(sk / tr), tr / r2, -sk / r2

    def _sublattice_gradient(self, theta: NDArray) -> tuple[NDArray, NDArray]:
        """Forward differences of a triangle field to the same-orientation triangles of the
        neighbouring cells."""
        m = self.mesh
        return (shift(theta, 1, 0) - theta) / m.h1, (shift(theta, 0, 1) - theta) / m.h2

    def energy_terms(self, u1: NDArray, u2: NDArray, s: LocalFields | None = None) -> dict[str, Any]:
        """The terms of :math:`\\Psi_h`: ``mixing``, ``gradient``, ``network``, ``rotation``, ``penalty``."""
        if s is None:
            s = self.fields(u1, u2)
        m = self.mesh
        A, W = m.node_area, m.triangle_area
        f, _ = self._mixing(s.phi)
        q1, q2 = m.gradient(s.phi)
        A11, A12, A22 = s.metric
        cap = 0.5 * (q1 * (A11 * q1 + A12 * q2) + q2 * (A12 * q1 + A22 * q2))
        c, y = s.invariants
        e = self.law.nonlocal_energy_2d(c, y, s.J, s.Jt, self.a)
        out = {"mixing": A * np.sum(s.Jn * f), "gradient": W * np.sum(cap), "network": W * np.sum(e),
               "rotation": 0.0 * A}
        if self.couple_modulus > 0.0:
            g1, g2 = self._sublattice_gradient(self._rotation(s)[0])
            out["rotation"] = 0.5 * self.couple_modulus * W * np.sum(g1 * g1 + g2 * g2)
        out["penalty"] = 0.0 * A
        if self.swelling_penalty > 0.0:
            d, weight, _ = self._penalty_deviation(s)
            out["penalty"] = 0.5 * self.swelling_penalty * W * np.sum(weight * d * d)
        return out

    def _penalty_deviation(self, s: LocalFields) -> tuple[Any, Any, Any]:
        """Per triangle: the deviation ``J_T - Jv_T`` of the swelling from the vertex mean of the
        nodal swellings, the penalty's weight ``((J_mean - phi0) / (Jv_T - phi0))^q``
        (:data:`PENALTY_MARGIN_POWER` q) and the margin ``Jv_T - phi0`` to the dry limit."""
        Jv = self.mesh.vertex_mean(s.Jn)
        margin = Jv - self.phi0
        weight = ((self.J_mean - self.phi0) / margin) ** PENALTY_MARGIN_POWER
        return s.J - Jv, weight, margin

    def free_energy(self, u1: NDArray, u2: NDArray) -> Any:
        r""":math:`\Psi_h` (per unit depth; complex for complex input, for complex-step checks)."""
        u1 = self._check("u1", u1)
        u2 = self._check("u2", u2)
        return sum(self.energy_terms(u1, u2).values())

    # ------------------------------------------------------------------ the adjoint (gradient)
    def _sources(self, s: LocalFields):
        """Law derivatives per triangle and the sources of the adjoint smoothings:
        ``lam_a = g_h src_lam_a`` (the smoothed-gradient stress) and ``mu = g_h src_mu``."""
        m = self.mesh
        W = m.triangle_area
        c, y = s.invariants
        shape = s.J.shape
        ec, ey, eJ, eJt = (np.broadcast_to(x, shape) for x in
                           self.law.nonlocal_energy_2d_gradient(c, y, s.J, s.Jt, self.a))
        Ftadj = tuple(W * (ec * f + 2.0 * ey * t) for f, t in zip(s.F, s.Ft))
        src_lam = (m.gradient_adjoint(Ftadj[0], Ftadj[1]), m.gradient_adjoint(Ftadj[2], Ftadj[3]))
        src_mu = m.vertex_mean_adjoint(W * eJt)
        return (ec, ey, eJ, eJt), src_lam, src_mu

    def _adjoint(self, s: LocalFields, p: NDArray | None, derivs, lam, mu) -> tuple[NDArray, NDArray]:
        r""":math:`\partial\Psi_h/\partial u - \sum_ip_iA_i\partial J_i/\partial u` (nodal, not
        divided by the area), given the adjoint smoothings ``lam`` and ``mu``."""
        m = self.mesh
        A, W = m.node_area, m.triangle_area
        ec, ey, eJ, eJt = derivs
        F11, F12, F21, F22 = s.F
        C = s.cof
        # nodal swelling: mixing, gradient term through phi, smoothed swelling, pressure
        _, osmotic = self._mixing(s.phi)
        q1, q2 = m.gradient(s.phi)
        A11, A12, A22 = s.metric
        w1 = A11 * q1 + A12 * q2
        w2 = A12 * q1 + A22 * q2
        adj_phi = m.gradient_adjoint(W * w1, W * w2)
        adj_Jn = A * osmotic - adj_phi * s.phi / s.Jn + mu
        if p is not None:
            adj_Jn = adj_Jn - A * p
        if self.swelling_penalty > 0.0:
            d, weight, margin = self._penalty_deviation(s)
            dev = self.swelling_penalty * W * weight * d
            # d(weight)/dJv = -PENALTY_MARGIN_POWER weight / margin
            adj_Jn = adj_Jn - m.vertex_mean_adjoint(dev * (1.0 + 0.5 * PENALTY_MARGIN_POWER * d / margin))
        adj_J = W * eJ + m.nodal_mean_adjoint(adj_Jn)
        if self.swelling_penalty > 0.0:
            adj_J = adj_J + dev
        # gradient term through the metric: d(|F r|^2 / 2J)/dF, r = (q2, -q1)
        r1, r2 = q2, -q1
        Fr1 = F11 * r1 + F12 * r2
        Fr2 = F21 * r1 + F22 * r2
        half = 0.5 * (Fr1 * Fr1 + Fr2 * Fr2) / s.J
        adj_F = [W * (Fr1 * r1 / s.J) + (adj_J - W * half / s.J) * C[0],
                 W * (Fr1 * r2 / s.J) + (adj_J - W * half / s.J) * C[1],
                 W * (Fr2 * r1 / s.J) + (adj_J - W * half / s.J) * C[2],
                 W * (Fr2 * r2 / s.J) + (adj_J - W * half / s.J) * C[3]]
        for k in range(4):
            adj_F[k] = adj_F[k] + W * ec * s.Ft[k]
        if self.couple_modulus > 0.0:
            theta, d_sk, d_tr = self._rotation(s)
            g1, g2 = self._sublattice_gradient(theta)
            adj_theta = self.couple_modulus * W * (
                (shift(g1, -1, 0) - g1) / m.h1 + (shift(g2, 0, -1) - g2) / m.h2)
            m1, m2 = self.Fbar
            a_s, a_t = adj_theta * d_sk, adj_theta * d_tr
            adj_F[0] = adj_F[0] + a_t / m1
            adj_F[3] = adj_F[3] + a_t / m2
            adj_F[2] = adj_F[2] + a_s / m1
            adj_F[1] = adj_F[1] - a_s / m2
        g_u1 = m.gradient_adjoint(adj_F[0], adj_F[1]) + lam[0]
        g_u2 = m.gradient_adjoint(adj_F[2], adj_F[3]) + lam[1]
        return g_u1, g_u2

    def energy_gradient(self, u1: NDArray, u2: NDArray) -> NDArray:
        r""":math:`\partial\Psi_h/\partial u`, shape ``(2, N1, N2)``."""
        u1 = self._check("u1", u1)
        u2 = self._check("u2", u2)
        s = self.fields(u1, u2)
        derivs, src_lam, src_mu = self._sources(s)
        m = self.mesh
        lam = (m.smooth(src_lam[0]), m.smooth(src_lam[1]))
        return np.stack(self._adjoint(s, None, derivs, lam, m.smooth(src_mu)))

    # ------------------------------------------------------------------ equations
    def _darcy(self, s: LocalFields, p: NDArray) -> NDArray:
        m = self.mesh
        W = m.triangle_area
        g1, g2 = m.gradient(p)
        A11, A12, A22 = s.metric
        mob = 1.0 - self.phi0 / s.J
        flux1 = mob * (A11 * g1 + A12 * g2)
        flux2 = mob * (A12 * g1 + A22 * g2)
        return -m.gradient_adjoint(W * flux1, W * flux2) / m.node_area

    def darcy(self, u1: NDArray, u2: NDArray, p: NDArray) -> NDArray:
        r""":math:`\dot J_i = -A_i^{-1}\sum_T|T|(\nabla_hN_i)_T\cdot m_TA_T(\nabla_hp)_T`."""
        u1, u2, p = (self._check(n, a) for n, a in (("u1", u1), ("u2", u2), ("p", p)))
        return self._darcy(self.fields(u1, u2), p)

    def dissipation(self, u1: NDArray, u2: NDArray, p: NDArray) -> Any:
        r""":math:`\sum_T|T|\,m_T(\nabla_hp)_T\cdot A_T(\nabla_hp)_T \ge 0`."""
        s = self.fields(u1, u2)
        g1, g2 = self.mesh.gradient(p)
        A11, A12, A22 = s.metric
        mob = 1.0 - self.phi0 / s.J
        return self.mesh.triangle_area * np.sum(mob * (g1 * (A11 * g1 + A12 * g2) + g2 * (A12 * g1 + A22 * g2)))

    def mechanics(self, u1: NDArray, u2: NDArray, p: NDArray) -> NDArray:
        r""":math:`A_i^{-1}(\partial\Psi_h/\partial u - \sum_jp_jA_j\partial J_j/\partial u)`,
        shape ``(2, N1, N2)``."""
        u1, u2, p = (self._check(n, a) for n, a in (("u1", u1), ("u2", u2), ("p", p)))
        s = self.fields(u1, u2)
        derivs, src_lam, src_mu = self._sources(s)
        m = self.mesh
        lam = (m.smooth(src_lam[0]), m.smooth(src_lam[1]))
        return np.stack(self._adjoint(s, p, derivs, lam, m.smooth(src_mu))) / m.node_area

    def residual(self, w: NDArray, b: NDArray, c: float) -> NDArray:
        """Newton residual ``(r_J, r_u1, r_u2)`` (shape ``(3, N1, N2)``) of ``w = (u1, u2, p)``
        for a BDF step with coefficient ``c`` and history ``b`` (``r_J = J - b - c Darcy``)."""
        w = self._check("w", w, (3,))
        b = self._check("b", b)
        u1, u2, p = w
        s = self.fields(u1, u2)
        derivs, src_lam, src_mu = self._sources(s)
        m = self.mesh
        lam = (m.smooth(src_lam[0]), m.smooth(src_lam[1]))
        g1, g2 = self._adjoint(s, p, derivs, lam, m.smooth(src_mu))
        rJ = s.Jn - b - c * self._darcy(s, p)
        return np.stack((rJ, g1 / m.node_area, g2 / m.node_area))

    def jvp(self, w: NDArray, v: NDArray, b: NDArray, c: float) -> NDArray:
        """The Newton matrix of :meth:`residual` at ``w`` applied to ``v`` (complex step)."""
        h = COMPLEX_STEP
        v = self._check("v", v, (3,))
        return self.residual(np.asarray(w) + (1j * h) * v, np.asarray(b, dtype=complex), c).imag / h

    # ------------------------------------------------------------------ the extended system
    def extend(self, w: NDArray) -> NDArray:
        """The extended state ``(u1, u2, p, ut1, ut2, zeta, lam1, lam2, mu)`` of ``w = (u1, u2, p)``:
        the auxiliary fields solve their Helmholtz equations (FFT)."""
        w = self._check("w", w, (3,))
        u1, u2, p = w
        m = self.mesh
        s = self.fields(u1, u2)
        _, src_lam, src_mu = self._sources(s)
        return np.stack((u1, u2, p, m.smooth(u1), m.smooth(u2), s.zeta,
                         m.smooth(src_lam[0]), m.smooth(src_lam[1]), m.smooth(src_mu)))

    def extended_residual(self, W: NDArray, b: NDArray, c: float) -> NDArray:
        r"""The residual of the extended system (shape ``(9, N1, N2)``): the three rows of
        :meth:`residual` with the auxiliary fields taken from ``W`` (no FFT), then the Helmholtz
        equations :math:`(1 - \ell^2\Delta_h)x - s(u, \ldots) = 0` of
        ``ut1, ut2, zeta, lam1, lam2, mu``. Every row at a node depends on unknowns at most
        :data:`~gelphase.twod.local.scheme.REACH` grid steps away."""
        W = self._check("W", W, (N_EXTENDED,))
        b = self._check("b", b)
        u1, u2, p, ut1, ut2, zeta, lam1, lam2, mu = W
        m = self.mesh
        s = self.fields(u1, u2, ut1, ut2, zeta)
        derivs, src_lam, src_mu = self._sources(s)
        g1, g2 = self._adjoint(s, p, derivs, (lam1, lam2), mu)
        rJ = s.Jn - b - c * self._darcy(s, p)
        H = m.helmholtz
        return np.stack((rJ, g1 / m.node_area, g2 / m.node_area,
                         H(ut1) - u1, H(ut2) - u2, H(zeta) - s.Jn,
                         H(lam1) - src_lam[0], H(lam2) - src_lam[1], H(mu) - src_mu))

    def newton_matrix(self, w: NDArray, b: NDArray, c: float, *, gauge: bool = True,
                      derivative: str = "complex-step", pattern: Any = None):
        """The sparse Newton matrix of the extended system at ``extend(w)`` (scipy CSR, unknowns
        ordered field by field as :data:`~gelphase.twod.local.scheme.EXTENDED_FIELDS`, nodes row-major); with ``gauge`` the
        rows of ``r_J, r_u1, r_u2`` at node 0 are replaced by ``dp = du1 = du2 = 0`` there;
        ``pattern`` a :class:`~gelphase.twod.local.sparse.NewtonPattern` of this scheme
        (:func:`gelphase.twod.local.sparse.newton_matrix`)."""
        from .sparse import newton_matrix

        return newton_matrix(self, w, b, c, gauge=gauge, derivative=derivative, pattern=pattern)

    def newton_correction(self, w: NDArray, b: NDArray, c: float) -> NDArray:
        """The Newton correction ``dw`` (shape ``(3, N1, N2)``) of :meth:`residual` at ``w`` by a
        sparse LU factorisation (SuperLU) of the extended Newton matrix, in the gauge
        ``du1 = du2 = dp = 0`` at node 0."""
        from .sparse import newton_correction

        return newton_correction(self, w, b, c)
