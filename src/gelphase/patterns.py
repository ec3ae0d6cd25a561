r"""Steady periodic patterns: Newton solves, continuation, free energy and Bloch stability.

A *pattern* is a steady state of the semi-discrete model of :mod:`gelphase.discretisation` on
one period ``lambda`` of a periodic lattice of droplets: ``M y' = f(y) = 0`` with the mean
network fraction fixed at ``phi_mean``. The states built here are reflection-symmetric, so the
discrete flux vanishes everywhere: ``phi mu_x + sigma_x = 0`` (flux form A) or
``mu_x + sigma_x = 0`` (form B), to round-off. Everything is computed on the discretisation
gelphase simulates, so a long simulation on one period reaches the same state.

Steady states (:func:`steady_state`)
------------------------------------
The ``N`` network equations sum to zero identically (conservation), and the grid preserves
translations only nearly (it pins the phase). Newton's method is applied to the bordered system

.. math::

    f_\phi(y) + a\,\mathbf 1 + b\,t = 0, \qquad f_{\rm aux}(y) = 0, \qquad
    \tfrac1N\textstyle\sum_i \phi_i = \bar\phi, \qquad \tfrac1N\sum_i t_i\phi_i = 0,

with ``t_i = sin(2 pi (i - c) / N)``, odd about the pattern centre ``c`` (in units of dx, 0 or
1/2), and multipliers ``a``, ``b`` that vanish at the solution (``a`` by conservation, ``b`` by
the reflection symmetry). The Jacobian is the analytic one of
:meth:`~gelphase.discretisation.Discretisation.jacobian_sparse` plus the border (sparse LU);
steps are damped by an affine-invariant natural monotonicity test. The period has ``N`` points
and ``dx = lambda / N``; along a branch in ``lambda`` ``N`` is fixed and ``dx`` scales.

Start profiles (:func:`initial_guess`): a tanh droplet between coexisting fractions of the local
free energy, or a cosine at the period. If damped Newton fails from them, pseudo-transient
continuation (implicit-Euler steps with growing time step) takes over.

A continuum pattern has two grid images, centred on a grid point (``centre = 0``) or a half point
(``centre = 0.5``); the grid pins one (negative translation eigenvalue) and repels the other.
Their energies differ by an amount exponentially small in interface width / dx.

Continuation (:func:`continue_branch`, :func:`period_branch`)
---------------------------------------------------------------
Pseudo-arclength continuation in the period, in ``"G=K"`` or in any numeric field of
:class:`~gelphase.parameters.Parameters`, with ``ds^2 = mean(dphi^2) + du^2`` (``u`` the
logarithm or the relative value of the parameter) and adaptive steps. A fold is a sign change of
``du/ds``, located by a secant iteration and reported (:class:`Fold`); the branch continues past
it. A turning point at the homogeneous state (the pitchfork by which patterns bifurcate from the
uniform state) ends the branch as the bifurcation. Other ends: parameter bounds, the pattern of
half the period (period-doubling branch point), a closed loop, collapse of the step size.
:func:`period_branch` re-meshes segments to keep ``dx`` near its target over wide ranges.

Free energy and the equilibrium period (:func:`equilibrium_period`)
-------------------------------------------------------------------
``E(lambda) = F / lambda`` with ``F`` the discrete free energy
(:meth:`~gelphase.discretisation.Discretisation.free_energy`). For the energy-consistent models
(:func:`is_energy_consistent`: flux form A with ``ell = 0``, ``G = 0`` or the variational
stress) steady states are the constrained critical points of ``F`` and the equilibrium period of
an infinite lattice is ``lambda_eq = argmin E``. For ``ell = 0`` ``E`` falls monotonically (the
local model coarsens without end); for ``ell > 0`` and stiff enough networks it has a finite
minimum. :func:`equilibrium_period_scan` tabulates it against a parameter with a power-law fit
(:func:`fit_power_law`).

Bloch stability (:func:`bloch_growth_rates`, :func:`pattern_stability`, :func:`stable_band`)
---------------------------------------------------------------------------------------------
Perturbations ``exp(i q x) p(x)``, ``p`` of period ``lambda``, see the Jacobian on one period with
the entries that wrap around multiplied by ``exp(+- i q lambda)``. ``q = 2 pi j/(m lambda)``,
``j = 0..m-1``, are the perturbations spanning ``m`` periods; ``q`` and ``-q`` give conjugate
spectra, so ``q in [0, pi/lambda]`` suffices. Growth rates: eigenvalues of the Schur complement
``A(q) = J_pp - J_pa J_aa^{-1} J_ap`` (dense), or those nearest a shift above the rightmost one of
``J(q) v = s M v`` by shift-invert Arnoldi (sparse). At ``q = 0`` the mass mode and the
translation mode are removed. The repelled grid image is replaced by the pinned one, since
otherwise the small-``q`` phase modes inherit its spurious positive pinning rate. A period is
stable if every growth rate is below ``tol``; :func:`stable_band` finds the stable periods,
the set a simulation can be trapped in.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from . import stability as st
from .discretisation import Discretisation
from .grid import PeriodicGrid
from .parameters import ParameterError, Parameters

__all__ = [
    "PatternError",
    "PatternState",
    "Fold",
    "Branch",
    "BlochSpectrum",
    "PatternStability",
    "StableBand",
    "EquilibriumPeriod",
    "PowerLaw",
    "CONTINUATION_PARAMETERS",
    "is_energy_consistent",
    "coexisting_fractions",
    "make_discretisation",
    "homogeneous_energy_density",
    "initial_guess",
    "steady_state",
    "continue_branch",
    "period_branch",
    "scan_periods",
    "energy_per_length",
    "equilibrium_period",
    "bloch_wavenumbers",
    "bloch_growth_rates",
    "pattern_stability",
    "stable_band",
    "fit_power_law",
    "equilibrium_period_scan",
]

#: Names accepted by :func:`continue_branch` as the continuation parameter.
CONTINUATION_PARAMETERS: tuple[str, ...] = (
    "period", "phi_mean", "chi", "G", "K", "G=K", "ell", "phi0",
)

_DEFAULT_TOL = 1e-11


class PatternError(RuntimeError):
    """A steady pattern could not be computed (Newton failed, or the state left 0 < phi < 1)."""


# ------------------------------------------------------------------------- model helpers
def is_energy_consistent(params: Parameters) -> bool:
    """True if the simulated dynamics is a gradient flow of the free energy.

    That is flux form A with local elasticity (``ell = 0``), with ``G = 0`` (only the bulk part,
    whose non-local form is exactly variational) or with the variational stress law.
    """
    return params.flux == "A" and (
        params.ell == 0.0 or params.G == 0.0 or params.stress == "variational"
    )


def _local_energy_density(phi: NDArray, params: Parameters) -> NDArray:
    """Free energy per lab volume of a homogeneous state with local elasticity."""
    from . import physics

    J = params.phi0 / phi
    return physics.flory_huggins_density(phi, params.chi) + physics.strain_energy(
        J, params.G, params.K
    ) / J


def coexisting_fractions(params: Parameters, *, elastic: bool = True) -> tuple[float, float] | None:
    """Coexisting network fractions (common tangent) of the local free energy density.

    Parameters
    ----------
    params : Parameters
        Model parameters (``phi_mean`` is not used).
    elastic : bool
        Include the local strain energy ``W(J)/J`` per lab volume (as for ``ell = 0``); without
        it the plain Flory-Huggins binodal is returned.

    Returns
    -------
    (float, float) or None
        ``(phi_low, phi_high)``, or None if the density has no common tangent (a single phase).
    """
    from scipy.optimize import brentq

    def f(phi):
        return (
            _local_energy_density(phi, params)
            if elastic
            else _local_energy_density(phi, params.replace(G=0.0, K=0.0))
        )

    def df(phi, h=1e-7):
        return (f(phi + h) - f(phi - h)) / (2.0 * h)

    # tangent construction by convex hull on a fine grid, then polish
    grid = np.linspace(1e-4, 1.0 - 1e-4, 4001)
    values = f(grid)
    hull = [0]
    for i in range(1, grid.size):
        while len(hull) >= 2:
            i0, i1 = hull[-2], hull[-1]
            cross = (grid[i1] - grid[i0]) * (values[i] - values[i0]) - (values[i1] - values[i0]) * (
                grid[i] - grid[i0]
            )
            if cross <= 0.0:
                hull.pop()
            else:
                break
        hull.append(i)
    gaps = np.diff(grid[hull])
    j = int(np.argmax(gaps))
    if gaps[j] < 10 * (grid[1] - grid[0]):
        return None
    a, b = float(grid[hull[j]]), float(grid[hull[j + 1]])
    # polish: equal slopes and the tangent condition
    for _ in range(30):
        slope = (f(b) - f(a)) / (b - a)
        try:
            a_new = brentq(lambda p: df(p) - slope, max(a - 0.05, 1e-6), min(a + 0.05, 0.5 * (a + b)))
            b_new = brentq(lambda p: df(p) - slope, max(0.5 * (a + b), b - 0.05), min(b + 0.05, 1 - 1e-6))
        except ValueError:
            break
        done = abs(a_new - a) + abs(b_new - b) < 1e-12
        a, b = a_new, b_new
        if done:
            break
    return a, b


# ------------------------------------------------------------------------- the state
@dataclass(frozen=True, eq=False)
class PatternState:
    """A steady periodic state on one period.

    Attributes
    ----------
    params : Parameters
        Model parameters.
    period : float
        Period lambda (lab frame).
    y : numpy.ndarray
        Full state vector on the grid of one period (interleaved unknowns, see
        :mod:`gelphase.discretisation`).
    newton_iterations : int
        Newton iterations used by the last solve.
    multipliers : (float, float)
        The border multipliers ``(a, b)`` of the bordered system (zero at a true steady state).
    centre : float
        Reflection centre of the pattern in units of dx: 0 (droplet centred on the grid point
        ``x = 0``) or 0.5 (centred on the half point ``x = dx/2``). The two are the discrete
        images of one continuum pattern; the grid pins one of them (stable translation mode)
        and repels the other.
    """

    params: Parameters
    period: float
    y: NDArray[np.float64]
    newton_iterations: int = 0
    multipliers: tuple[float, float] = (0.0, 0.0)
    centre: float = 0.0

    # --------------------------------------------------------------- geometry
    @property
    def n_points(self) -> int:
        """Grid points N on one period."""
        return self.y.size // self.disc.n_fields

    @property
    def dx(self) -> float:
        """Grid spacing lambda / N."""
        return self.period / self.n_points

    @cached_property
    def disc(self) -> Discretisation:
        """The discretisation on one period."""
        return make_discretisation(self.params, self.period, _points_of(self.params, self.y))

    @property
    def x(self) -> NDArray[np.float64]:
        """Grid positions ``i dx``, i = 0..N-1."""
        return np.arange(self.n_points) * self.dx

    @property
    def phi(self) -> NDArray[np.float64]:
        """Network fraction on the grid."""
        return self.y[:: self.disc.n_fields]

    @cached_property
    def sigma(self) -> NDArray[np.float64]:
        """Cauchy stress on the grid."""
        return self.disc.stress(self.y)

    # --------------------------------------------------------------- diagnostics
    @cached_property
    def residual(self) -> float:
        """``max_i |phi_t,i|`` of the discrete model at this state (round-off if steady)."""
        return float(np.max(np.abs(self.disc.rhs(self.y)[:: self.disc.n_fields])))

    @cached_property
    def algebraic_residual(self) -> float:
        """Largest residual of the algebraic (Helmholtz) rows relative to the size of their
        terms (round-off, ~1e-15, if consistent); 0 for local elasticity."""
        b = self.disc.n_fields
        if b == 1:
            return 0.0
        r = self.disc.rhs(self.y)
        J = self.disc.jacobian_sparse(self.y)
        rel = np.abs(r) / _row_scale(J, self.y, r)
        mask = np.ones(r.size, bool)
        mask[::b] = False
        return float(np.max(rel[mask]))

    @cached_property
    def free_energy(self) -> float:
        """Free energy ``F`` of one period (:meth:`Discretisation.free_energy`)."""
        return self.disc.free_energy(self.phi)

    @property
    def energy_density(self) -> float:
        """Free energy per unit length ``F / lambda``."""
        return self.free_energy / self.period

    @property
    def homogeneous_energy_density(self) -> float:
        """Free energy per unit length of the homogeneous state with the same mean."""
        return homogeneous_energy_density(self.params)

    @property
    def amplitude(self) -> float:
        """``max(phi) - min(phi)``."""
        return float(self.phi.max() - self.phi.min())

    @property
    def phi_min(self) -> float:
        return float(self.phi.min())

    @property
    def phi_max(self) -> float:
        return float(self.phi.max())

    @property
    def mean(self) -> float:
        """Spatial mean of phi."""
        return float(self.phi.mean())

    @property
    def droplet_count(self) -> int:
        """Number of network-poor droplets (runs below phi_mean) in one period."""
        from .analysis import droplet_count

        return int(droplet_count(self.phi, self.params.phi_mean))

    @property
    def interfaces(self) -> int:
        """Number of crossings of phi_mean in one period (2 for one droplet per period)."""
        above = self.phi > self.params.phi_mean
        return int(np.count_nonzero(above != np.roll(above, 1)))

    @property
    def symmetry_error(self) -> float:
        """``max |phi(c + s) - phi(c - s)|`` about the centre c (zero for the states built here)."""
        phi = self.phi
        shift = 1 if self.centre == 0.0 else 2
        return float(np.max(np.abs(phi - np.roll(phi[::-1], shift))))

    # --------------------------------------------------------------- transforms
    def tile(self, m: int) -> NDArray[np.float64]:
        """phi repeated over ``m`` periods (a state on ``L = m lambda`` with the same dx)."""
        return np.tile(self.phi, int(m))

    def resampled(self, n_points: int) -> NDArray[np.float64]:
        """phi interpolated (periodic, trigonometric) onto ``n_points`` points of the period."""
        return _resample_periodic(self.phi, n_points)

    def with_params(self, params: Parameters) -> "PatternState":
        """The same state vector with other parameters (not re-solved)."""
        return PatternState(params, self.period, self.y.copy(), centre=self.centre)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary of the state."""
        return {
            "period": self.period,
            "n_points": self.n_points,
            "dx": self.dx,
            "phi_min": self.phi_min,
            "phi_max": self.phi_max,
            "amplitude": self.amplitude,
            "sigma_min": float(self.sigma.min()),
            "sigma_max": float(self.sigma.max()),
            "free_energy": self.free_energy,
            "energy_density": self.energy_density,
            "homogeneous_energy_density": self.homogeneous_energy_density,
            "residual": self.residual,
            "algebraic_residual": self.algebraic_residual,
            "newton_iterations": self.newton_iterations,
            "energy_consistent": is_energy_consistent(self.params),
        }

    def to_dataset(self) -> xr.Dataset:
        """phi and sigma on the period, with the summary as attributes."""
        attrs = {k: (int(v) if isinstance(v, bool) else v) for k, v in self.summary().items()}
        attrs.update({k: v for k, v in self.params.to_dict().items()})
        return xr.Dataset(
            {
                "phi": ("x", self.phi.copy(), {"long_name": "network fraction"}),
                "sigma": ("x", self.sigma.copy(), {"long_name": "Cauchy stress"}),
            },
            coords={"x": self.x},
            attrs=attrs,
        )


def _points_of(params: Parameters, y: NDArray) -> int:
    return y.size // _n_fields(params)


def _n_fields(params: Parameters) -> int:
    if params.ell == 0.0:
        return 1
    if params.G == 0.0:
        return 2
    return 3 if params.stress == "paper" else 4


def make_discretisation(params: Parameters, period: float, n_points: int) -> Discretisation:
    """Discretisation of one period with ``n_points`` points (``dx = period / n_points``)."""
    if not (period > 0 and math.isfinite(period)):
        raise ParameterError(f"period = {period!r} is out of range: the period must be > 0")
    return Discretisation(params, PeriodicGrid(float(period), float(period) / int(n_points)))


def homogeneous_energy_density(params: Parameters) -> float:
    """Free energy per unit length of the homogeneous state ``phi = phi_mean``."""
    return float(_local_energy_density(np.array(params.phi_mean), params))


def _resample_periodic(phi: NDArray, n: int, shift: float = 0.0) -> NDArray:
    """Trigonometric interpolation of a periodic sample onto ``n`` equispaced points.

    ``shift`` (a fraction of the period) moves the profile: the result samples
    ``phi(x - shift * lambda)``.
    """
    phi = np.asarray(phi, dtype=float)
    m = phi.size
    if m == n and shift == 0.0:
        return phi.copy()
    c = np.fft.rfft(phi) / m
    if shift != 0.0:
        c = c * np.exp(-2j * np.pi * np.arange(c.size) * shift)
    out = np.zeros(n // 2 + 1, dtype=complex)
    k = min(c.size, out.size)
    out[:k] = c[:k]
    if m % 2 == 0 and k == c.size and n > m:
        out[k - 1] *= 0.5  # split the Nyquist mode of the coarse sample
    if n % 2 == 0 and k == out.size and n < m:
        out[-1] = out[-1].real * 2.0 if m > n else out[-1]
    res = np.fft.irfft(out * n, n)
    # linear fallback keeps the range (Gibbs oscillations could leave (0, 1))
    if res.min() <= 0.0 or res.max() >= 1.0:
        xs = np.arange(m + 1) / m
        res = np.interp((np.arange(n) / n - shift) % 1.0, xs, np.append(phi, phi[0]))
    return res


# ------------------------------------------------------------------------- start profiles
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


# ------------------------------------------------------------------------- Newton solver
@dataclass
class _System:
    """The bordered steady-state system at fixed parameters and period."""

    params: Parameters
    period: float
    n_points: int
    centre: float = 0.0

    def __post_init__(self) -> None:
        self.disc = make_discretisation(self.params, self.period, self.n_points)
        self.b = self.disc.n_fields
        n = self.n_points
        # odd under the reflection about the pattern centre: the phase condition
        self.t = np.sin(2.0 * np.pi * (np.arange(n) - self.centre) / n)
        self.size = n * self.b + 2

    def residual(self, z: NDArray) -> NDArray:
        n, b = self.n_points, self.b
        y = z[: n * b]
        a, beta = z[n * b], z[n * b + 1]
        r = np.empty(self.size)
        r[: n * b] = self.disc.rhs(y)
        r[: n * b : b] += a + beta * self.t
        phi = y[::b]
        r[n * b] = phi.mean() - self.params.phi_mean
        r[n * b + 1] = np.dot(self.t, phi) / n
        return r

    def jacobian(self, z: NDArray) -> sp.csc_matrix:
        n, b = self.n_points, self.b
        y = z[: n * b]
        J = self.disc.jacobian_sparse(y)
        idx = np.arange(n) * b
        col_a = sp.csc_matrix((np.ones(n), (idx, np.zeros(n, int))), shape=(n * b, 1))
        col_b = sp.csc_matrix((self.t, (idx, np.zeros(n, int))), shape=(n * b, 1))
        row_m = sp.csr_matrix((np.full(n, 1.0 / n), (np.zeros(n, int), idx)), shape=(1, n * b))
        row_t = sp.csr_matrix((self.t / n, (np.zeros(n, int), idx)), shape=(1, n * b))
        return sp.bmat([[J, col_a, col_b], [row_m, None, None], [row_t, None, None]], format="csc")

    def pack(self, y: NDArray, a: float = 0.0, beta: float = 0.0) -> NDArray:
        return np.concatenate([y, [a, beta]])

    def unpack(self, z: NDArray) -> tuple[NDArray, float, float]:
        m = self.n_points * self.b
        return z[:m], float(z[m]), float(z[m + 1])


def _phi_ok(z: NDArray, b: int, m: int) -> bool:
    phi = z[:m:b]
    return bool(np.all(np.isfinite(z)) and phi.min() > 0.0 and phi.max() < 1.0)


def _row_scale(J: sp.spmatrix, z: NDArray, r: NDArray) -> NDArray:
    """Magnitude of the terms summed in each row (``|J| |z|``), for relative residuals."""
    return abs(J) @ np.abs(z) + np.abs(r) + 1e-300


def _newton(
    system: _System,
    z: NDArray,
    *,
    tol: float,
    maxiter: int,
    extra: Callable[[NDArray], tuple[NDArray, sp.spmatrix]] | None = None,
) -> tuple[NDArray, int, bool]:
    """Damped Newton's method (affine-invariant natural monotonicity test).

    ``extra(Z)`` returns ``(residual, jacobian)`` of an augmented system whose first unknowns
    are those of ``system`` (used by the continuation corrector); without it the bordered
    steady-state system of ``system`` is solved. Converged when the network rows of the
    residual are below ``tol`` and every row is below ``tol`` relative to the size of its terms
    (round-off), after which at most two more steps polish while they help.
    """
    b, m = system.b, system.n_points * system.b

    def evaluate(Z, with_jacobian: bool):
        if extra is None:
            return system.residual(Z), (system.jacobian(Z) if with_jacobian else None)
        res, jac = extra(Z)
        return res, jac

    def converged(Z, r, J) -> tuple[bool, float]:
        rel = np.abs(r) / _row_scale(J, Z, r)
        measure = max(float(np.max(np.abs(r[:m:b]))) / tol, float(np.max(rel)) / tol)
        return measure <= 1.0, measure

    r, J = evaluate(z, True)
    polish = 0
    best: tuple[float, NDArray, int] | None = None  # (measure, state, iterations)
    for it in range(maxiter + 1):
        ok, measure = converged(z, r, J)
        if ok:
            if best is None or measure < best[0]:
                best = (measure, z, it)
            if polish >= 2 or measure < 1e-3:
                break
            polish += 1
        if it == maxiter:
            break
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", spla.MatrixRankWarning)
                lu = spla.splu(sp.csc_matrix(J))
            step = lu.solve(-r)
        except (RuntimeError, spla.MatrixRankWarning):
            break
        if not np.all(np.isfinite(step)):
            break
        step_norm = np.linalg.norm(step)
        lam = 1.0
        phi, dphi = z[:m:b], step[:m:b]
        neg, pos = dphi < 0, dphi > 0
        if np.any(neg):
            lam = min(lam, 0.95 * float(np.min(phi[neg] / -dphi[neg])))
        if np.any(pos):
            lam = min(lam, 0.95 * float(np.min((1.0 - phi[pos]) / dphi[pos])))
        accepted = False
        while lam >= 1e-6:
            zn = z + lam * step
            if _phi_ok(zn, b, m):
                rn, _ = evaluate(zn, False)
                if np.all(np.isfinite(rn)):
                    simplified = lu.solve(-rn)
                    if (
                        np.linalg.norm(simplified) <= (1.0 - 0.25 * lam) * step_norm
                        or ok
                        or step_norm < 1e-10
                    ):
                        accepted = True
                        break
            lam *= 0.5
        if not accepted:
            break
        z = zn
        r, J = evaluate(z, True)
    if best is not None:
        # while polishing, the best state seen is kept
        return best[1], best[2], True
    ok, measure = converged(z, r, J)
    return z, maxiter, ok


def _pseudo_transient(
    system: _System, z: NDArray, *, tol: float, maxiter: int = 400, dt0: float = 1.0
) -> tuple[NDArray, bool]:
    """Pseudo-transient continuation: implicit-Euler steps, dt grown as the residual falls."""
    b, m = system.b, system.n_points * system.b
    mass = np.zeros(system.size)
    mass[:m:b] = 1.0
    r = system.residual(z)
    norm = np.linalg.norm(r)
    dt = dt0
    for _ in range(maxiter):
        A = sp.diags(mass / dt) - system.jacobian(z)
        try:
            step = spla.splu(sp.csc_matrix(A)).solve(r)
        except RuntimeError:
            dt *= 0.25
            continue
        zn = z + step
        if not _phi_ok(zn, b, m):
            dt *= 0.25
            if dt < 1e-12:
                return z, False
            continue
        rn = system.residual(zn)
        nn = np.linalg.norm(rn)
        if not np.isfinite(nn):
            dt *= 0.25
            continue
        dt = min(dt * max(0.5, min(4.0, norm / max(nn, 1e-300))), 1e15)
        z, r, norm = zn, rn, nn
        if np.max(np.abs(r)) <= 1e-6:
            return z, True
    return z, False


def steady_state(
    params: Parameters,
    period: float,
    *,
    dx: float = 0.5,
    n_points: int | None = None,
    initial: ArrayLike | PatternState | None = None,
    guess: Literal["auto", "tanh", "cosine"] = "auto",
    tol: float = _DEFAULT_TOL,
    maxiter: int = 60,
    droplets: int | None = 1,
    centre: float | None = None,
) -> PatternState:
    """The steady periodic pattern of period ``period`` (one droplet per period).

    Parameters
    ----------
    params : Parameters
        Model parameters.
    period : float
        Period lambda (lab frame).
    dx : float
        Target grid spacing; ``N = round(period / dx)`` points (ignored if ``n_points`` or a
        :class:`PatternState` ``initial`` is given).
    n_points : int, optional
        Number of grid points on the period (then ``dx = period / n_points``).
    initial : array or PatternState, optional
        Start profile phi (resampled to N points if needed; it should be symmetric about
        ``x = 0``) or a state to start from (its N is used unless ``n_points`` is given).
    guess : {"auto", "tanh", "cosine"}
        Start profile built here when ``initial`` is None; ``"auto"`` tries tanh then cosine.
    tol : float
        Accept when ``max_i |phi_t,i| <= tol`` and every row's residual is below ``tol``
        relative to the size of its terms (round-off); at most two further steps polish.
    maxiter : int
        Newton iterations per attempt.
    droplets : int or None
        Accept only states with this many droplets per period (``2 * droplets`` crossings of
        ``phi_mean``); None accepts any non-homogeneous state (amplitude > 1e-6).
    centre : {0, 0.5}, optional
        Reflection centre in units of dx (default: that of a state ``initial``, else 0). A state
        ``initial`` with the other centre is shifted by half a grid spacing.

    Returns
    -------
    PatternState

    Raises
    ------
    PatternError
        If no attempt converges.
    """
    if not (isinstance(period, (int, float, np.floating)) and math.isfinite(period) and period > 0):
        raise ParameterError(f"period = {period!r} is out of range: the period must be > 0")
    if n_points is None:
        if isinstance(initial, PatternState):
            n_points = initial.n_points
        else:
            if not dx > 0:
                raise ParameterError(f"dx = {dx!r} is out of range: dx must be > 0")
            n_points = max(int(round(period / dx)), 16)
    old_centre = initial.centre if isinstance(initial, PatternState) else 0.0
    if centre is None:
        centre = old_centre
    if centre not in (0.0, 0.5):
        raise ParameterError(f"centre = {centre!r}: use 0 (grid point) or 0.5 (half point)")
    system = _System(params, float(period), int(n_points), float(centre))
    starts: list[NDArray] = []
    if initial is not None:
        phi0 = initial.phi if isinstance(initial, PatternState) else np.asarray(initial, float)
        n_old = phi0.size
        shift = (centre / system.n_points) - (old_centre / n_old)
        phi0 = _resample_periodic(phi0, system.n_points, shift)
        phi0 = phi0 + (params.phi_mean - phi0.mean())
        starts.append(phi0)
    else:
        kinds = ("tanh", "cosine") if guess == "auto" else (guess,)
        for kind in kinds:
            starts.append(initial_guess(params, period, system.n_points, kind, centre=centre))
    last_error = "no start profile"
    for phi0 in starts:
        if phi0.min() <= 0.0 or phi0.max() >= 1.0:
            last_error = "start profile leaves 0 < phi < 1"
            continue
        z = system.pack(system.disc.consistent_state(phi0))
        z, iters, ok = _newton(system, z, tol=tol, maxiter=maxiter)
        if not ok:
            zp, ok_p = _pseudo_transient(system, system.pack(system.disc.consistent_state(phi0)), tol=tol)
            if ok_p:
                z, iters, ok = _newton(system, zp, tol=tol, maxiter=maxiter)
        if not ok:
            last_error = "Newton's method did not converge"
            continue
        y, a, beta = system.unpack(z)
        state = PatternState(params, float(period), y.copy(), iters, (a, beta), float(centre))
        if state.amplitude < 1e-6:
            last_error = "converged to the homogeneous state"
            continue
        if droplets is not None and state.interfaces != 2 * droplets:
            last_error = f"converged to a state with {state.interfaces // 2} droplets per period"
            continue
        return state
    raise PatternError(
        f"no steady pattern found for period {period:g} with {params}: {last_error}"
    )


# ------------------------------------------------------------------------- Bloch stability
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


# ------------------------------------------------------------------------- continuation
_POSITIVE = {"period", "phi_mean", "G", "K", "G=K", "ell", "phi0"}


def _parameter_value(params: Parameters, period: float, name: str) -> float:
    if name == "period":
        return float(period)
    if name == "G=K":
        if params.G != params.K:
            raise ParameterError(
                f"continuation in 'G=K' needs G = K at the start (G = {params.G:g}, K = {params.K:g})"
            )
        return float(params.G)
    if name not in CONTINUATION_PARAMETERS:
        raise ParameterError(
            f"parameter = {name!r} cannot be continued: choose one of {CONTINUATION_PARAMETERS}"
        )
    return float(getattr(params, name))


def _with_parameter(params: Parameters, period: float, name: str, value: float) -> tuple[Parameters, float]:
    value = float(value)
    if name == "period":
        return params, value
    if name == "G=K":
        return params.replace(G=value, K=value), period
    return params.replace(**{name: value}), period


@dataclass(frozen=True)
class Fold:
    """A fold (saddle-node, turning point) of a branch.

    Attributes
    ----------
    parameter : str
        The continuation parameter.
    value : float
        Its value at the fold (an extremum of the parameter along the branch).
    state : PatternState
        The pattern at the fold.
    index : int
        Position of the fold point in :attr:`Branch.states`.
    """

    parameter: str
    value: float
    state: PatternState
    index: int


@dataclass
class Branch:
    """A branch of steady patterns from continuation.

    Attributes
    ----------
    parameter : str
        Continuation parameter (``"period"``, a field of :class:`Parameters`, or ``"G=K"``).
    states : list of PatternState
        The patterns along the branch, in arclength order.
    folds : list of Fold
        Folds passed (each also in ``states``).
    end_reason : str
        Why the continuation stopped.
    arclength : numpy.ndarray
        Arclength at each state (``ds^2 = mean(dphi^2) + du^2``, u the scaled parameter).
    direction : numpy.ndarray
        Sign of ``d(parameter)/ds`` at each state (+1 or -1; 0 at a fold).
    """

    parameter: str
    states: list[PatternState]
    folds: list[Fold] = field(default_factory=list)
    end_reason: str = ""
    arclength: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    direction: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.states)

    @property
    def values(self) -> NDArray[np.float64]:
        """Parameter value at each state."""
        return np.array([_parameter_value(s.params, s.period, self.parameter) for s in self.states])

    @property
    def periods(self) -> NDArray[np.float64]:
        return np.array([s.period for s in self.states])

    @property
    def energy_density(self) -> NDArray[np.float64]:
        """Free energy per unit length ``F / lambda`` at each state."""
        return np.array([s.energy_density for s in self.states])

    @property
    def amplitude(self) -> NDArray[np.float64]:
        return np.array([s.amplitude for s in self.states])

    @property
    def phi_min(self) -> NDArray[np.float64]:
        return np.array([s.phi_min for s in self.states])

    @property
    def phi_max(self) -> NDArray[np.float64]:
        return np.array([s.phi_max for s in self.states])

    @property
    def residual(self) -> NDArray[np.float64]:
        return np.array([s.residual for s in self.states])

    def to_dataset(self) -> xr.Dataset:
        """Scalars per branch point and the profiles ``phi(point, i)`` (NaN-padded)."""
        n = max(s.n_points for s in self.states)
        phi = np.full((len(self.states), n), np.nan)
        sigma = np.full_like(phi, np.nan)
        for k, s in enumerate(self.states):
            phi[k, : s.n_points] = s.phi
            sigma[k, : s.n_points] = s.sigma
        is_fold = np.zeros(len(self.states), bool)
        for f in self.folds:
            is_fold[f.index] = True
        scalars = {
            "value": (self.values, f"continuation parameter {self.parameter}"),
            "period": (self.periods, "period lambda"),
            "dx": (np.array([s.dx for s in self.states]), "grid spacing"),
            "n_points": (np.array([s.n_points for s in self.states]), "grid points per period"),
            "energy_density": (self.energy_density, "free energy per unit length F / lambda"),
            "amplitude": (self.amplitude, "max(phi) - min(phi)"),
            "phi_min": (self.phi_min, "minimum of phi"),
            "phi_max": (self.phi_max, "maximum of phi"),
            "residual": (self.residual, "max |phi_t| of the discrete model"),
            "arclength": (np.asarray(self.arclength, float), "arclength"),
            "direction": (np.asarray(self.direction, float), "sign of d(parameter)/ds"),
            "is_fold": (is_fold.astype(np.int8), "1 at a fold"),
        }
        data = {k: ("point", v, {"long_name": d}) for k, (v, d) in scalars.items()}
        data["phi"] = (("point", "i"), phi, {"long_name": "network fraction at x = i dx"})
        data["sigma"] = (("point", "i"), sigma, {"long_name": "Cauchy stress at x = i dx"})
        first = self.states[0].params.to_dict()
        if self.parameter in first:
            first.pop(self.parameter)
        if self.parameter == "G=K":
            first.pop("G"), first.pop("K")
        attrs = {"parameter": self.parameter, "end_reason": self.end_reason,
                 "fold_values": np.array([f.value for f in self.folds], float)}
        attrs.update(first)
        if self.parameter != "period" and len({s.period for s in self.states}) == 1:
            attrs["period"] = self.states[0].period
        return xr.Dataset(data, coords={"point": np.arange(len(self.states))}, attrs=attrs)


class _Continuation:
    """Pseudo-arclength machinery for one branch at fixed N."""

    def __init__(self, start: PatternState, parameter: str, log: bool, tol: float) -> None:
        self.parameter = parameter
        self.base_params = start.params
        self.base_period = start.period
        self.n_points = start.n_points
        self.centre = start.centre
        self.log = log
        p0 = _parameter_value(start.params, start.period, parameter)
        if log and not p0 > 0:
            raise ParameterError(
                f"{parameter} = {p0:g}: logarithmic continuation needs a positive start value"
            )
        self.scale = 1.0 if log else max(abs(p0), 1e-12)
        self.tol = tol
        self._cache: dict[float, _System] = {}
        sys0 = self.system(self.to_u(p0))
        self.b = sys0.b
        self.m = self.n_points * self.b
        self.weights = np.zeros(sys0.size + 1)
        self.weights[: self.m : self.b] = 1.0 / self.n_points
        self.weights[-1] = 1.0

    # parameter <-> scaled variable u
    def to_u(self, p: float) -> float:
        return math.log(p) if self.log else p / self.scale

    def to_p(self, u: float) -> float:
        return math.exp(u) if self.log else u * self.scale

    def system(self, u: float) -> _System:
        key = float(u)
        sys_ = self._cache.get(key)
        if sys_ is None:
            params, period = _with_parameter(self.base_params, self.base_period, self.parameter,
                                             self.to_p(u))
            sys_ = _System(params, period, self.n_points, self.centre)
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = sys_
        return sys_

    def residual_u(self, z: NDArray, u: float) -> NDArray:
        """dR/du by central differences."""
        h = 1e-6
        return (self.system(u + h).residual(z) - self.system(u - h).residual(z)) / (2.0 * h)

    def jacobian(self, Z: NDArray) -> sp.csc_matrix:
        z, u = Z[:-1], float(Z[-1])
        Jz = self.system(u).jacobian(z)
        Ru = self.residual_u(z, u)
        return sp.hstack([Jz, sp.csc_matrix(Ru[:, None])], format="csc")

    def tangent(self, Z: NDArray, reference: NDArray) -> NDArray:
        """Unit tangent (weighted norm) with positive projection on ``reference``."""
        A = sp.vstack([self.jacobian(Z), sp.csr_matrix((self.weights * reference)[None, :])],
                      format="csc")
        rhs = np.zeros(A.shape[0])
        rhs[-1] = 1.0
        tau = spla.splu(A).solve(rhs)
        return tau / math.sqrt(float(np.dot(self.weights * tau, tau)))

    def correct(self, Zp: NDArray, row: NDArray, target: float, maxiter: int = 12
                ) -> tuple[NDArray, int, bool]:
        """Newton on ``R(z, u) = 0``, ``row . Z = target``, started from ``Zp``."""

        def extended(Z):
            z, u = Z[:-1], float(Z[-1])
            sys_ = self.system(u)
            r = np.append(sys_.residual(z), float(np.dot(row, Z)) - target)
            Ru = self.residual_u(z, u)
            J = sp.bmat([[sys_.jacobian(z), sp.csc_matrix(Ru[:, None])],
                         [sp.csr_matrix(row[None, :-1]), sp.csr_matrix(row[None, -1:])]],
                        format="csc")
            return r, J

        sys0 = self.system(float(Zp[-1]))
        return _newton(sys0, Zp, tol=self.tol, maxiter=maxiter, extra=extended)

    def state(self, Z: NDArray, iterations: int = 0) -> PatternState:
        u = float(Z[-1])
        sys_ = self.system(u)
        y, a, beta = sys_.unpack(Z[:-1])
        return PatternState(sys_.params, sys_.period, y.copy(), iterations, (a, beta), self.centre)

    def pack(self, state: PatternState) -> NDArray:
        u = self.to_u(_parameter_value(state.params, state.period, self.parameter))
        return np.concatenate([state.y, list(state.multipliers), [u]])


def continue_branch(
    start: PatternState,
    parameter: str = "period",
    *,
    bounds: tuple[float | None, float | None] = (None, None),
    direction: int = +1,
    step: float = 0.05,
    step_min: float = 1e-6,
    step_max: float = 0.5,
    max_steps: int = 400,
    log: bool | None = None,
    amplitude_min: float = 1e-3,
    droplets: int | None = None,
    locate_folds: bool = True,
    tol: float = _DEFAULT_TOL,
    callback: Callable[[PatternState], bool | None] | None = None,
    origin: PatternState | None = None,
) -> Branch:
    """Pseudo-arclength continuation of a steady pattern.

    Parameters
    ----------
    start : PatternState
        A converged pattern (from :func:`steady_state`); its N is kept along the branch, so
        for ``parameter = "period"`` the grid spacing scales with the period.
    parameter : str
        ``"period"``, ``"G=K"`` (both moduli together) or a numeric field of
        :class:`Parameters` (``"chi"``, ``"G"``, ``"K"``, ``"ell"``, ``"phi_mean"``, ``"phi0"``).
    bounds : (float or None, float or None)
        Stop when the parameter reaches one of these values (the last state lies on the bound).
        Positive parameters are always kept above zero; ``ell`` and ``G`` cannot cross zero
        (the set of unknowns changes there).
    direction : {+1, -1}
        Initial direction of the parameter.
    step, step_min, step_max : float
        Initial, minimal and maximal arclength step (``ds^2 = mean(dphi^2) + du^2`` with
        ``u = log(parameter)`` if ``log`` else ``parameter / |start value|``).
    max_steps : int
        Maximal number of continuation steps.
    log : bool, optional
        Continue in the logarithm of the parameter (default: True for ``period`` and the
        moduli, False otherwise).
    amplitude_min : float
        Stop when ``max(phi) - min(phi)`` falls below this: the branch has joined the
        homogeneous state.
    droplets : int or None
        Stop when the number of droplets per period differs from this (None: follow the branch
        through such changes; past a fold a branch often continues as a pattern with more
        droplets per period).
    locate_folds : bool
        Locate each fold by a secant iteration on the parameter component of the tangent.
    tol : float
        Newton tolerance (see :func:`steady_state`).
    callback : callable, optional
        Called with each new state; returning True stops the continuation.
    origin : PatternState, optional
        Stop when the branch returns to this state or to its image shifted by half a period
        (a closed loop; default ``start``).

    Returns
    -------
    Branch
        States, folds and the reason for stopping.
    """
    if direction not in (1, -1):
        raise ParameterError(f"direction = {direction!r}: use +1 or -1")
    if log is None:
        log = parameter in ("period", "G", "K", "G=K")
    cont = _Continuation(start, parameter, bool(log), tol)
    lo, hi = bounds
    if parameter in _POSITIVE:
        floor = 1e-8 if parameter != "period" else 8 * 1e-3
        lo = floor if lo is None else max(lo, floor)
    if parameter == "phi_mean" or parameter == "phi0":
        hi = (1.0 - 1e-6) if hi is None else min(hi, 1.0 - 1e-6)
    u_lo = -math.inf if lo is None else cont.to_u(lo)
    u_hi = math.inf if hi is None else cont.to_u(hi)

    Z = cont.pack(start)
    u_start = float(Z[-1])
    if (direction > 0 and u_start >= u_hi - 1e-12) or (direction < 0 and u_start <= u_lo + 1e-12):
        return Branch(parameter, [start], [], "the start lies on the bound", np.zeros(1),
                      np.array([float(direction)]))
    e_u = np.zeros_like(Z)
    e_u[-1] = float(direction)
    tau = cont.tangent(Z, e_u)
    states = [start]
    arc = [0.0]
    dirs = [float(np.sign(tau[-1]))]
    folds: list[Fold] = []
    ds = float(step)
    reason = f"maximum number of steps ({max_steps}) reached"
    s_total = 0.0
    origin = start if origin is None else origin
    a1_prev = _first_mode(start)
    u_origin = cont.to_u(_parameter_value(origin.params, origin.period, parameter))
    origin_images = [
        _resample_periodic(origin.phi, cont.n_points,
                           shift + start.centre / cont.n_points - origin.centre / origin.n_points)
        for shift in (0.0, 0.5)
    ]
    far = False

    def _distance(state: PatternState, u: float) -> float:
        """Weighted distance (as ds) to the origin or its half-period image."""
        return min(math.sqrt(float(np.mean((state.phi - img) ** 2)) + (u - u_origin) ** 2)
                   for img in origin_images)

    for _ in range(max_steps):
        final = False
        while True:
            ds_eff = ds
            u_next = Z[-1] + ds_eff * tau[-1]
            bound = None
            if u_next > u_hi and tau[-1] > 0:
                bound = u_hi
            elif u_next < u_lo and tau[-1] < 0:
                bound = u_lo
            if bound is not None:
                ds_eff = (bound - Z[-1]) / tau[-1]
                Zp = Z + ds_eff * tau
                row = np.zeros_like(Z)
                row[-1] = 1.0
                Zn, iters, ok = cont.correct(Zp, row, bound)
            else:
                Zp = Z + ds_eff * tau
                row = cont.weights * tau
                Zn, iters, ok = cont.correct(Zp, row, float(np.dot(row, Zp)))
            if ok:
                dist = math.sqrt(float(np.dot(cont.weights * (Zn - Zp), Zn - Zp)))
                new_state = cont.state(Zn, iters)
                if dist <= max(2.0 * abs(ds_eff), 1e-10):
                    final = bound is not None
                    break
            ds *= 0.5
            if ds < step_min:
                reason = "step size fell below step_min (no convergence)"
                break
        else:  # pragma: no cover - loop always breaks
            pass
        if ds < step_min:
            break
        tau_new = cont.tangent(Zn, tau)
        step_len = math.sqrt(float(np.dot(cont.weights * (Zn - Z), Zn - Z)))
        if locate_folds and np.sign(tau_new[-1]) != np.sign(tau[-1]) and tau[-1] != 0.0:
            fold = _locate_fold(cont, Z, tau, ds_eff, tau_new)
            if fold is not None:
                Zf, fold_state = fold
                s_f = s_total + math.sqrt(float(np.dot(cont.weights * (Zf - Z), Zf - Z)))
                states.append(fold_state)
                arc.append(s_f)
                dirs.append(0.0)
                a_before, a_after = _first_mode(states[-2]), _first_mode(new_state)
                through = np.sign(a_before) != np.sign(a_after) and _passes_homogeneous(
                    states[-2], new_state)
                if fold_state.amplitude < amplitude_min or through:
                    # the turning point of a pitchfork: the branch meets the uniform state
                    reason = (f"reached the bifurcation from the homogeneous state at "
                              f"{parameter} = {cont.to_p(float(Zf[-1])):.6g}")
                    break
                folds.append(Fold(parameter, cont.to_p(float(Zf[-1])), fold_state, len(states) - 1))
        elif np.sign(tau_new[-1]) != np.sign(tau[-1]):
            folds.append(Fold(parameter, cont.to_p(float(Zn[-1])), new_state, len(states)))
        s_total += step_len
        Z_old = Z
        Z, tau = Zn, tau_new
        states.append(new_state)
        arc.append(s_total)
        dirs.append(float(np.sign(tau[-1])))
        if callback is not None and callback(new_state):
            reason = "stopped by callback"
            break
        if final:
            reason = f"reached the bound {parameter} = {cont.to_p(float(Z[-1])):.6g}"
            break
        if (droplets is not None and new_state.interfaces != 2 * droplets
                and new_state.amplitude >= amplitude_min):
            reason = (f"the number of droplets per period changed to {new_state.interfaces // 2} "
                      f"at {parameter} = {cont.to_p(float(Z[-1])):.6g}")
            break
        if new_state.amplitude < amplitude_min:
            reason = (f"joined the homogeneous state near {parameter} = "
                      f"{cont.to_p(float(Z[-1])):.6g} (amplitude {new_state.amplitude:.2g})")
            break
        if _odd_fraction(new_state) < 1e-6:
            reason = (f"reached the pattern of half the period (a branch point of period "
                      f"doubling) at {parameter} = {cont.to_p(float(Z[-1])):.6g}")
            break
        a1 = _first_mode(new_state)
        prev_state = states[-2] if not (folds and folds[-1].index == len(states) - 2) else states[-3]
        if np.sign(a1) != np.sign(a1_prev) and _passes_homogeneous(prev_state, new_state):
            w = a1_prev / (a1_prev - a1)
            u_cross = (1.0 - w) * float(Z_old[-1]) + w * float(Z[-1])
            reason = (f"crossed the homogeneous state (bifurcation from the uniform state) near "
                      f"{parameter} = {cont.to_p(u_cross):.6g}")
            break
        a1_prev = a1
        d_origin = _distance(new_state, float(Z[-1]))
        if d_origin > 4.0 * step_len:
            far = True
        elif far and d_origin < step_len:
            reason = (f"closed loop: returned to the start pattern at {parameter} = "
                      f"{cont.to_p(float(Z[-1])):.6g}")
            break
        if iters <= 3:
            ds = min(ds * 1.5, step_max)
        elif iters >= 7:
            ds = max(ds * 0.6, step_min)
    return Branch(parameter, states, folds, reason, np.array(arc), np.array(dirs))


def _first_mode(state: PatternState) -> float:
    """Signed amplitude of the first Fourier mode about the pattern centre."""
    n = state.n_points
    c = np.cos(2.0 * np.pi * (np.arange(n) - state.centre) / n)
    return float(2.0 * np.dot(state.phi - state.phi.mean(), c) / n)


def _odd_fraction(state: PatternState) -> float:
    """Share of the odd Fourier modes in phi - mean (0 for a pattern of half the period)."""
    c = np.abs(np.fft.rfft(state.phi - state.phi.mean()))
    total = float(np.sqrt(np.sum(c[1:] ** 2)))
    if total == 0.0:
        return 1.0
    return float(np.sqrt(np.sum(c[1::2] ** 2))) / total


def _passes_homogeneous(a: PatternState, b: PatternState) -> bool:
    """True if the straight segment between two states passes (nearly) through uniformity."""
    da = np.sqrt(np.mean((a.phi - a.phi.mean()) ** 2))
    db = np.sqrt(np.mean((b.phi - b.phi.mean()) ** 2))
    if a.n_points != b.n_points:
        return False
    dab = np.sqrt(np.mean((a.phi - b.phi) ** 2))
    return bool(da + db <= 1.2 * dab)


def _locate_fold(
    cont: _Continuation, Z: NDArray, tau: NDArray, ds: float, tau_end: NDArray
) -> tuple[NDArray, PatternState] | None:
    """Secant (Illinois) iteration on the parameter component of the tangent along the arc."""
    a, b = 0.0, ds
    ga, gb = float(tau[-1]), float(tau_end[-1])
    best = None
    side = 0
    for _ in range(14):
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        Zp = Z + c * tau
        row = cont.weights * tau
        Zc, iters, ok = cont.correct(Zp, row, float(np.dot(row, Zp)))
        if not ok:
            return best
        tc = cont.tangent(Zc, tau)
        gc = float(tc[-1])
        best = (Zc, cont.state(Zc, iters))
        if abs(gc) < 1e-7 or abs(b - a) < 1e-10 * max(ds, 1e-12):
            return best
        if np.sign(gc) == np.sign(gb):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return best


# ------------------------------------------------------------------------- Bloch spectra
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
    pref = (1.0 - phi) * (phi**2 if p.flux == "A" else phi)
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


# ------------------------------------------------------------------------- period scans
def _default_start_period(params: Parameters) -> float:
    """A period at which a one-droplet pattern is expected: 1.5 times the fastest wavelength."""
    k_star, _ = st.most_unstable_wavenumber(params)
    k_star = float(k_star)
    if not (k_star > 0 and math.isfinite(k_star)):
        k_star = math.sqrt(max(float(st.dispersion_coefficients(params).Df), 0.05) / 2.0)
    return 1.5 * 2.0 * math.pi / k_star


def _solve_near(
    params: Parameters, period: float, dx: float, previous: PatternState | None, tol: float,
    droplets: int | None = 1,
) -> PatternState:
    """Steady state at ``period`` with N = round(period/dx), from ``previous`` if given."""
    n = max(int(round(period / dx)), 16)
    if previous is not None:
        return steady_state(params, period, n_points=n, initial=previous, tol=tol,
                            droplets=droplets)
    return steady_state(params, period, n_points=n, tol=tol, droplets=droplets)


def scan_periods(
    params: Parameters,
    periods: ArrayLike,
    *,
    dx: float = 0.5,
    start: PatternState | float | None = None,
    tol: float = _DEFAULT_TOL,
    max_refinements: int = 5,
) -> list[PatternState | None]:
    """One-droplet patterns at the given periods, each on a grid with ``dx ~ dx``.

    Natural continuation: starting from ``start`` (a state, a period, or by default the
    requested period nearest 1.5 times the fastest-growing wavelength ``2 pi / k*``), each
    period is solved from its neighbour's state (resampled), with up to ``max_refinements``
    bisections of a step that fails. Where the one-droplet branch ends (a fold in the
    period, or its join with the homogeneous state) the remaining entries are None.

    Returns
    -------
    list of PatternState or None
        In the order of ``periods``.
    """
    lam = np.asarray(periods, dtype=float).ravel()
    if lam.size == 0 or np.any(~np.isfinite(lam)) or np.any(lam <= 0):
        raise ParameterError("periods must be positive and finite")
    order = np.argsort(lam)
    sorted_lam = lam[order]
    out: list[PatternState | None] = [None] * lam.size
    # the start state
    if isinstance(start, PatternState):
        seed = start
    else:
        target = float(start) if start is not None else _default_start_period(params)
        candidates = sorted(sorted_lam, key=lambda v: abs(math.log(v / target)))
        seed = None
        try:
            seed = _solve_near(params, target, dx, None, tol)
        except PatternError:
            for v in candidates:
                try:
                    seed = _solve_near(params, float(v), dx, None, tol)
                    break
                except PatternError:
                    continue
        if seed is None:
            return out
    i0 = int(np.searchsorted(sorted_lam, seed.period))

    def march(indices: Iterable[int]) -> None:
        prev = seed
        for i in indices:
            target = float(sorted_lam[i])
            state = _march_to(params, prev, target, dx, tol, max_refinements)
            if state is None:
                return
            out[order[i]] = state
            prev = state

    march(range(i0, lam.size))
    march(range(i0 - 1, -1, -1))
    return out


def _march_to(
    params: Parameters, prev: PatternState, target: float, dx: float, tol: float, depth: int
) -> PatternState | None:
    try:
        return _solve_near(params, target, dx, prev, tol)
    except PatternError:
        if depth <= 0:
            return None
    mid = math.sqrt(prev.period * target)
    half = _march_to(params, prev, mid, dx, tol, depth - 1)
    if half is None:
        return None
    return _march_to(params, half, target, dx, tol, depth - 1)


def energy_per_length(state: PatternState) -> float:
    """Free energy per unit length ``F / lambda`` of a pattern (:attr:`PatternState.energy_density`)."""
    return state.energy_density


@dataclass(frozen=True)
class EquilibriumPeriod:
    """The period minimising the free energy per unit length among one-droplet patterns.

    Attributes
    ----------
    period : float
        ``lambda_eq`` (inf if ``E`` still decreases where the search stopped).
    energy_density : float
        ``E(lambda_eq)`` (or at the last period examined).
    state : PatternState or None
        The pattern at ``lambda_eq`` (or the last one examined).
    found : bool
        A finite interior minimum was located.
    periods, energies : numpy.ndarray
        The samples of ``E(lambda)`` visited by the search (sorted by period).
    message : str
        How the search ended.
    """

    period: float
    energy_density: float
    state: PatternState | None
    found: bool
    periods: NDArray[np.float64]
    energies: NDArray[np.float64]
    message: str


def equilibrium_period(
    params: Parameters,
    *,
    dx: float = 0.5,
    guess: float | None = None,
    bounds: tuple[float, float] = (4.0, 2000.0),
    factor: float = 1.2,
    rtol: float = 1e-5,
    start: PatternState | None = None,
    tol: float = _DEFAULT_TOL,
    allow_inconsistent: bool = False,
) -> EquilibriumPeriod:
    """The period ``lambda_eq`` that minimises the free energy per unit length.

    The search marches downhill in ``E(lambda)`` with steps of ``factor`` (each state on a grid
    with spacing ``~ dx``) until ``E`` rises, then minimises ``E`` by Brent's method on the
    bracketing interval with the number of grid points fixed (so ``E`` is a smooth function of
    the period there).

    Parameters
    ----------
    params : Parameters
        Model parameters; the model must be energy-consistent (:func:`is_energy_consistent`),
        otherwise steady states are not critical points of ``F`` and ``lambda_eq`` has no
        meaning (override with ``allow_inconsistent``).
    dx : float
        Target grid spacing.
    guess : float, optional
        Start period (default: that of ``start``, else 1.5 times ``2 pi / k*``).
    bounds : (float, float)
        Periods outside which the search stops (``found = False``).
    factor : float
        Ratio of successive periods while bracketing.
    rtol : float
        Relative tolerance on ``lambda_eq``.
    start : PatternState, optional
        A pattern to start from.

    Returns
    -------
    EquilibriumPeriod
    """
    from scipy.optimize import minimize_scalar

    if not (is_energy_consistent(params) or allow_inconsistent):
        raise ParameterError(
            f"{params} is not a gradient flow of the free energy (flux form A with ell = 0, "
            "G = 0 or the variational stress is): its steady patterns are not critical points "
            "of F, so lambda_eq is not defined. Use stress='variational' (or "
            "allow_inconsistent=True)"
        )
    lo, hi = bounds
    if start is not None and start.params != params:
        start = start.with_params(params)
    if guess is None:
        guess = start.period if start is not None else _default_start_period(params)
    guess = float(np.clip(guess, lo, hi))
    samples: dict[float, PatternState] = {}

    def solve(period: float, prev: PatternState | None) -> PatternState | None:
        st_ = _march_to(params, prev, period, dx, tol, 3) if prev is not None else None
        if st_ is None and prev is None:
            try:
                st_ = _solve_near(params, period, dx, None, tol)
            except PatternError:
                st_ = None
        if st_ is not None:
            samples[st_.period] = st_
        return st_

    s0 = solve(guess, start)
    if s0 is None:
        raise PatternError(f"no one-droplet pattern at the start period {guess:g} for {params}")
    s1 = solve(min(guess * factor, hi), s0)
    if s1 is None or s1.energy_density > s0.energy_density:
        direction = -1
        s1 = solve(max(guess / factor, lo), s0)
        if s1 is not None and s1.energy_density > s0.energy_density:
            # s0 is already bracketed
            bracket = (s1, s0, samples[min(guess * factor, hi)] if min(guess * factor, hi) in samples else None)
        else:
            bracket = None
    else:
        direction = +1
        bracket = None
    message = ""
    if bracket is None or bracket[2] is None:
        prev2, prev1 = s0, s1
        if prev1 is None:
            return _eq_result(samples, None, False, "no pattern next to the start period")
        while True:
            nxt_period = prev1.period * factor ** direction
            if nxt_period > hi or nxt_period < lo:
                return _eq_result(samples, prev1, False,
                                  f"E still decreasing at the bound period {prev1.period:.6g}")
            nxt = solve(nxt_period, prev1)
            if nxt is None:
                return _eq_result(
                    samples, prev1, False,
                    f"E still decreasing where the one-droplet branch ends (period "
                    f"{prev1.period:.6g}); no interior minimum")
            if nxt.energy_density > prev1.energy_density:
                bracket = (prev2, prev1, nxt)
                break
            prev2, prev1 = prev1, nxt
    a_state, mid_state, c_state = bracket
    a, c = sorted((a_state.period, c_state.period))
    n_fixed = mid_state.n_points
    cache: dict[float, PatternState] = {}

    def energy(period: float) -> float:
        nearest = min([mid_state, *cache.values()], key=lambda s: abs(s.period - period))
        try:
            st_ = steady_state(params, period, n_points=n_fixed, initial=nearest, tol=tol)
        except PatternError:
            return math.inf
        cache[period] = st_
        return st_.energy_density

    res = minimize_scalar(energy, bounds=(a, c), method="bounded",
                          options={"xatol": rtol * mid_state.period})
    best = cache.get(float(res.x))
    if best is None:
        best = min(cache.values(), key=lambda s: s.energy_density) if cache else mid_state
    samples.update({s.period: s for s in cache.values()})
    message = message or f"minimum bracketed in [{a:.6g}, {c:.6g}], Brent converged"
    return _eq_result(samples, best, True, message)


def _eq_result(samples: dict[float, PatternState], state: PatternState | None, found: bool,
               message: str) -> EquilibriumPeriod:
    periods = np.array(sorted(samples))
    energies = np.array([samples[p].energy_density for p in periods])
    if state is None:
        return EquilibriumPeriod(math.nan, math.nan, None, False, periods, energies, message)
    return EquilibriumPeriod(state.period if found else math.inf, state.energy_density, state,
                             found, periods, energies, message)


# ------------------------------------------------------------------------- stable band
@dataclass(frozen=True)
class StableBand:
    """Periods at which the one-droplet pattern is linearly stable (Bloch analysis).

    Attributes
    ----------
    params : Parameters
        Model parameters.
    periods : numpy.ndarray
        Periods examined (sorted; refinement points included).
    max_growth : numpy.ndarray
        Largest Bloch growth rate at each period (NaN where no one-droplet pattern exists).
    stable : numpy.ndarray
        Boolean stability at each period.
    intervals : list of (float, float)
        Maximal stable intervals, edges refined by bisection.
    lower, upper : float
        Edges of the primary interval (the one containing ``reference`` if given, else the
        widest); NaN if no period is stable.
    lower_open, upper_open : bool
        The primary interval reaches the end of the examined range (the true edge lies beyond).
    branch_end : float
        Largest examined period with a one-droplet pattern (the branch folds or ends just
        beyond it if it is below the largest period examined).
    states : list of PatternState or None
        The pattern at each entry of ``periods`` (None where none was found).
    """

    params: Parameters
    periods: NDArray[np.float64]
    max_growth: NDArray[np.float64]
    stable: NDArray[np.bool_]
    intervals: list[tuple[float, float]]
    lower: float
    upper: float
    lower_open: bool
    upper_open: bool
    branch_end: float
    states: list[PatternState | None] = field(default_factory=list, repr=False)

    def contains(self, period: float) -> bool:
        """True if ``period`` lies in one of the stable intervals."""
        return any(a <= period <= b for a, b in self.intervals)

    def summary(self) -> dict[str, Any]:
        def num(v):
            return None if not math.isfinite(v) else float(v)

        return {
            "lower": num(self.lower),
            "upper": num(self.upper),
            "lower_open": self.lower_open,
            "upper_open": self.upper_open,
            "intervals": [[float(a), float(b)] for a, b in self.intervals],
            "branch_end": num(self.branch_end),
        }

    def to_dataset(self) -> xr.Dataset:
        attrs = {k: v for k, v in self.params.to_dict().items()}
        attrs.update({"lower": self.lower, "upper": self.upper,
                      "lower_open": int(self.lower_open), "upper_open": int(self.upper_open),
                      "branch_end": self.branch_end})
        return xr.Dataset(
            {"max_growth": ("period", self.max_growth, {"long_name": "largest Bloch growth rate"}),
             "stable": ("period", self.stable.astype(np.int8))},
            coords={"period": self.periods}, attrs=attrs)


def stable_band(
    params: Parameters,
    periods: ArrayLike | tuple[float, float] = (5.0, 200.0),
    *,
    n: int = 30,
    dx: float = 0.5,
    n_q: int = 4,
    tol: float = 1e-9,
    refine: int = 8,
    reference: float | None = None,
    start: PatternState | float | None = None,
    method: Literal["auto", "dense", "sparse"] = "auto",
) -> StableBand:
    """The band of stable periods of one-droplet patterns.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    periods : (float, float) or array
        A range (sampled with ``n`` geometrically spaced periods) or explicit periods.
    n : int
        Samples of a range.
    dx : float
        Target grid spacing of each pattern.
    n_q : int
        Bloch wavenumbers per period (:func:`pattern_stability`).
    tol : float
        Growth-rate tolerance (:func:`pattern_stability`).
    refine : int
        Bisection steps per edge.
    reference : float, optional
        Choose the stable interval containing this period as the primary one.
    start : PatternState or float, optional
        Start of the period march (:func:`scan_periods`).
    method : {"auto", "dense", "sparse"}
        Eigenvalue method.

    Returns
    -------
    StableBand
    """
    arr = np.asarray(periods, dtype=float).ravel()
    if arr.size == 2 and not isinstance(periods, np.ndarray):
        if not (0 < arr[0] < arr[1]):
            raise ParameterError(f"periods = {periods!r}: give (lower, upper) with 0 < lower < upper")
        arr = np.geomspace(arr[0], arr[1], int(n))
    arr = np.sort(arr)
    states = scan_periods(params, arr, dx=dx, start=start)
    records: dict[float, tuple[PatternState | None, float, bool]] = {}

    def assess(state: PatternState | None) -> tuple[float, bool]:
        if state is None:
            return math.nan, False
        s = pattern_stability(state, n_q=n_q, tol=tol, method=method)
        return s.max_growth, s.stable

    for lam, state in zip(arr, states):
        g, ok = assess(state)
        records[float(lam)] = (state, g, ok)

    def bisect(a: float, b: float) -> float:
        """Edge between samples a (state known) and b with different verdicts."""
        sa, _, oa = records[a]
        for _ in range(int(refine)):
            mid = math.sqrt(a * b)
            ref = sa if sa is not None else records[b][0]
            state = _march_to(params, ref, mid, dx, _DEFAULT_TOL, 2) if ref is not None else None
            g, ok = assess(state)
            records[mid] = (state, g, ok)
            if ok == oa:
                a, sa = mid, (state if state is not None else sa)
            else:
                b = mid
        return math.sqrt(a * b)

    keys = sorted(records)
    verdict = [records[k][2] for k in keys]
    edges: list[tuple[int, float]] = []
    for i in range(len(keys) - 1):
        if verdict[i] != verdict[i + 1]:
            a, b = (keys[i], keys[i + 1]) if verdict[i] else (keys[i + 1], keys[i])
            # bisect from the stable side
            edge = bisect(a, b) if records[a][0] is not None else 0.5 * (a + b)
            edges.append((i, edge))
    intervals: list[tuple[float, float]] = []
    opens: list[tuple[bool, bool]] = []
    lo_edge, lo_open = keys[0], True
    for i, edge in edges:
        if verdict[i]:  # stable -> unstable at edge
            intervals.append((lo_edge, edge))
            opens.append((lo_open, False))
        else:  # unstable -> stable
            lo_edge, lo_open = edge, False
    if verdict and verdict[-1]:
        intervals.append((lo_edge, keys[-1]))
        opens.append((lo_open, True))
    keys = sorted(records)
    grow = np.array([records[k][1] for k in keys])
    stab = np.array([records[k][2] for k in keys])
    existing = [k for k in keys if records[k][0] is not None]
    branch_end = max(existing) if existing else math.nan
    if intervals:
        if reference is not None:
            pick = min(range(len(intervals)),
                       key=lambda j: 0.0 if intervals[j][0] <= reference <= intervals[j][1]
                       else min(abs(math.log(reference / intervals[j][0])),
                                abs(math.log(reference / intervals[j][1]))))
        else:
            pick = max(range(len(intervals)), key=lambda j: intervals[j][1] / intervals[j][0])
        lower, upper = intervals[pick]
        lower_open, upper_open = opens[pick]
    else:
        lower = upper = math.nan
        lower_open = upper_open = False
    return StableBand(params, np.array(keys), grow, stab, intervals, lower, upper, lower_open,
                      upper_open, branch_end, [records[k][0] for k in keys])


# ------------------------------------------------------------------------- power laws, scans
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


def equilibrium_period_scan(
    params: Parameters,
    parameter: str,
    values: ArrayLike,
    *,
    dx: float = 0.5,
    bounds: tuple[float, float] = (4.0, 1000.0),
    fit_range: tuple[float, float] | None = None,
    progress: Callable[[float, EquilibriumPeriod], None] | None = None,
) -> xr.Dataset:
    """``lambda_eq`` against one parameter, with a power-law fit.

    Parameters
    ----------
    params : Parameters
        Base parameters (energy-consistent, see :func:`equilibrium_period`).
    parameter : str
        ``"G=K"``, ``"G"``, ``"K"``, ``"chi"``, ``"ell"``, ``"phi_mean"`` or ``"phi0"``.
    values : array
        Parameter values; each search starts from the previous minimiser (values are visited
        in the given order, so order them from the well-patterned end).
    dx : float
        Target grid spacing.
    bounds : (float, float)
        Period bounds of each search.
    fit_range : (float, float), optional
        Parameter range of the power-law fit (default: all values with a finite minimum).
    progress : callable, optional
        Called as ``progress(value, result)`` after each value.

    Returns
    -------
    xarray.Dataset
        ``period_eq``, ``energy_eq``, ``found`` and ``fastest_wavelength`` (``2 pi / k*``)
        against ``value``; attributes ``exponent``, ``prefactor``, ``exponent_error`` of the fit
        ``lambda_eq ~ value^exponent`` (NaN if fewer than two minima).
    """
    vals = np.asarray(values, dtype=float).ravel()
    period_eq = np.full(vals.size, np.nan)
    energy_eq = np.full(vals.size, np.nan)
    found = np.zeros(vals.size, bool)
    fastest = np.full(vals.size, np.nan)
    prev: PatternState | None = None
    for i, v in enumerate(vals):
        p, _ = _with_parameter(params, 1.0, parameter, float(v))
        k_star, s_max = st.most_unstable_wavenumber(p)
        if float(s_max) > 0:
            fastest[i] = 2.0 * math.pi / float(k_star)
        try:
            res = equilibrium_period(p, dx=dx, start=prev, bounds=bounds)
        except PatternError:
            res = None
        if res is not None and res.found:
            period_eq[i], energy_eq[i], found[i] = res.period, res.energy_density, True
            prev = res.state
        elif res is not None and res.state is not None:
            energy_eq[i] = res.energy_density
        if progress is not None and res is not None:
            progress(float(v), res)
    attrs: dict[str, Any] = {"parameter": parameter, "dx": dx}
    attrs.update({k: v for k, v in params.to_dict().items()
                  if k != parameter and not (parameter == "G=K" and k in ("G", "K"))})
    try:
        fit = fit_power_law(vals, period_eq, x_range=fit_range)
        attrs.update(exponent=fit.exponent, prefactor=fit.prefactor,
                     exponent_error=fit.exponent_error, fit_n=fit.n,
                     fit_range=np.array(fit.x_range))
    except ValueError:
        attrs.update(exponent=math.nan, prefactor=math.nan, exponent_error=math.nan, fit_n=0)
    return xr.Dataset(
        {
            "period_eq": ("value", period_eq, {"long_name": "equilibrium period lambda_eq"}),
            "energy_eq": ("value", energy_eq, {"long_name": "free energy per length at lambda_eq"}),
            "found": ("value", found.astype(np.int8), {"long_name": "finite minimum found"}),
            "fastest_wavelength": ("value", fastest, {"long_name": "2 pi / k*"}),
        },
        coords={"value": vals},
        attrs=attrs,
    )


def period_branch(
    params: Parameters,
    periods: tuple[float, float],
    *,
    dx: float = 0.5,
    start: PatternState | float | None = None,
    remesh: float = 1.25,
    step: float = 0.05,
    max_segments: int = 40,
    max_steps: int = 400,
    tol: float = _DEFAULT_TOL,
) -> Branch:
    """The branch of patterns through a range of periods, re-meshed to keep ``dx ~ dx``.

    Pseudo-arclength continuation in the period (:func:`continue_branch`) in segments at
    fixed N; a segment ends when ``dx`` has changed by the factor ``remesh``, and the next
    starts from the last state resampled to ``N = round(period / dx)``. The continuation
    starts at ``start`` (default 1.5 times ``2 pi / k*``, clipped to the range) and runs
    first towards larger, then towards smaller periods; the two arms are joined in order of
    arclength. Folds are reported as by :func:`continue_branch`.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    periods : (float, float)
        Range of periods.
    dx : float
        Target grid spacing.
    start : PatternState or float, optional
        Start state or period.
    remesh : float
        Largest factor by which dx may drift within a segment.
    step : float
        Initial arclength step.
    max_segments, max_steps : int
        Limits on segments per arm and steps per segment.

    Returns
    -------
    Branch
    """
    lo, hi = float(periods[0]), float(periods[1])
    if not 0 < lo < hi:
        raise ParameterError(f"periods = {periods!r}: give (lower, upper) with 0 < lower < upper")
    if isinstance(start, PatternState):
        seed = start
    else:
        p0 = float(np.clip(start if start is not None else _default_start_period(params), lo, hi))
        states = scan_periods(params, [p0], dx=dx, tol=tol)
        seed = states[0]
        if seed is None:
            for p_try in np.geomspace(lo, hi, 9):
                try:
                    seed = _solve_near(params, float(p_try), dx, None, tol)
                    break
                except PatternError:
                    continue
        if seed is None:
            raise PatternError(f"no one-droplet pattern found in periods {periods} for {params}")

    arms: list[Branch] = []
    for direction in (+1, -1):
        current = seed
        direction_now = direction
        pieces: list[Branch] = []
        for _ in range(max_segments):
            lam = current.period
            b_lo, b_hi = max(lo, lam / remesh), min(hi, lam * remesh)
            seg = continue_branch(current, "period", bounds=(b_lo, b_hi), direction=direction_now,
                                  step=step, max_steps=max_steps, tol=tol, droplets=None,
                                  origin=seed)
            pieces.append(seg)
            last = seg.states[-1]
            if not seg.end_reason.startswith("reached the bound"):
                break
            if abs(last.period - lo) < 1e-9 * lo or abs(last.period - hi) < 1e-9 * hi:
                break
            direction_now = int(seg.direction[-1]) or direction_now
            try:
                current = _solve_near(last.params, last.period, dx, last, tol, droplets=None)
            except PatternError:
                pieces.append(Branch("period", [last], [], "re-meshing failed: no steady state "
                                     f"at period {last.period:.6g} on the new grid"))
                break
        arms.append(_join(pieces))
    up, down = arms
    states = list(reversed(down.states[1:])) + up.states
    n_down = len(down.states) - 1
    arc_down = down.arclength[1:][::-1]
    arclength = np.concatenate([-arc_down, up.arclength])
    direction = np.concatenate([down.direction[1:][::-1] * -1.0, up.direction])
    folds = [Fold(f.parameter, f.value, f.state, n_down - (f.index - 1)) for f in down.folds
             if f.index > 0]
    folds = sorted(folds, key=lambda f: f.index) + [
        Fold(f.parameter, f.value, f.state, n_down + f.index) for f in up.folds]
    reason = f"larger periods: {up.end_reason}; smaller periods: {down.end_reason}"
    return Branch("period", states, folds, reason, arclength, direction)


def _join(pieces: list[Branch]) -> Branch:
    """Concatenate continuation segments (each starting where the previous ended)."""
    states: list[PatternState] = []
    folds: list[Fold] = []
    arc: list[float] = []
    dirs: list[float] = []
    offset = 0.0
    for k, seg in enumerate(pieces):
        skip = 1 if k > 0 else 0
        base = len(states) - skip
        states.extend(seg.states[skip:])
        arc.extend((seg.arclength[skip:] + offset).tolist())
        dirs.extend(seg.direction[skip:].tolist())
        folds.extend(Fold(f.parameter, f.value, f.state, base + f.index) for f in seg.folds
                     if f.index >= skip)
        offset = arc[-1]
    reason = pieces[-1].end_reason if pieces else ""
    return Branch("period", states, folds, reason, np.array(arc), np.array(dirs))
