r"""Fast-forward of arrested runs: the steady state a run relaxes to, and its certification.

Non-local elasticity arrests coarsening: a run's droplets stop merging long before ``t_end``.
When a run's pattern has stopped changing, :func:`certify` computes the steady state nearest to
the current state (:func:`nearest_steady_state`, Newton's method on the whole domain) and its
linear stability (:func:`growth_rates`, the rightmost eigenvalues of the pencil ``(J, M)``). If
the steady state is within the run's tolerance of the current state and no perturbation grows,
the run's remaining output times can be filled with it (:class:`~gelphase.Simulation` with
``fast_forward=True``): the full integration would stay within its tolerance of that state.

Steady state
------------
Unknowns: the full state ``y`` (``phi`` and the algebraic fields). The ``N`` network equations
sum to zero identically (conservation: the left null vector ``l`` of the Jacobian is 1 on the
phi rows) and the grid nearly preserves translations, so Newton's method is applied to the
bordered system (as :mod:`gelphase.patterns.newton` does on one period)

.. math::

    f(y) + a\,l + b\,\tau = 0, \qquad l^T (y - y_0) = 0, \qquad \tau^T (y - y_0) = 0,

with ``tau`` the discrete translation of the current state's ``phi`` (its centred difference,
on the phi rows) and multipliers ``a``, ``b`` that vanish at a steady state (``a`` by
conservation, ``b`` when the grid does not pin the pattern). The Newton matrix is solved by
block elimination with the compiled cyclic block-banded LU (:mod:`gelphase.linalg`) of the
regularised core ``J - eps M`` (``eps`` 14 orders of magnitude below the Jacobian's entries;
``l^T (J - eps M) = -eps l^T`` keeps the mass direction in the border): no dense border enters
the factorisation, so a Newton step costs one block factorisation and three solves, linear in
``N``. If the grid pins the pattern (``b`` stays finite), the translation border is dropped and
Newton continues with the mass border alone to the pinned discrete steady state.

Stability
---------
Growth rates are the eigenvalues ``s`` of ``J v = s M v`` at the steady state. ``"dense"``: all
eigenvalues of the Schur complement ``A = J_pp - J_pa J_aa^{-1} J_ap`` (the ODE matrix for phi).
``"sparse"``: shift-invert Arnoldi (``scipy.sparse.linalg.eigs`` on ``(J - sigma M)^{-1} M``,
block LU) at a decreasing sequence of shifts, from above the largest local spinodal growth rate
down to the rate tolerance, so that rates of every size are resolved. The mass mode (eigenvector
with the largest mean) and the translation mode (largest overlap with ``phi_x``) are neutral in
the continuum and reported separately.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from . import analysis
from .discretisation import Discretisation
from .linalg import CyclicBlockBandedLU, SingularMatrixError
from .parameters import ParameterError

__all__ = [
    "FastForward",
    "SteadyState",
    "Spectrum",
    "Certificate",
    "nearest_steady_state",
    "growth_rates",
    "certify",
    "stagnant",
    "error_norm",
]

_METHODS = ("auto", "dense", "sparse")
#: largest N for which "auto" computes the whole spectrum densely
DENSE_MAX_POINTS = 256


# =========================================================================== options
@dataclass(frozen=True)
class FastForward:
    """Options of the fast-forward of arrested runs (``Simulation(..., fast_forward=...)``).

    Parameters
    ----------
    window : float
        Decades of output time over which the pattern must not have changed before a check
        (``droplet_count`` constant and ``free_energy`` changed by at most ``energy_tol``).
    energy_tol : float
        Largest change of the free energy over the window, relative to the energy released
        since the start (or to ``|F|`` if larger), ``|F(t) - F(t / 10^window)| <= energy_tol
        max(|F(0) - F(t)|, |F(t)|)``.
    state_tol : float
        The steady state must lie within ``state_tol`` of the current state in the error norm
        of the integrator (RMS over the grid of ``(phi* - phi) / (atol + rtol |phi|)``).
    rate_tol : float
        Growth rates up to ``rate_tol`` count as not growing (as in :mod:`gelphase.patterns`:
        1e-9 is an e-folding time ten times the paper's longest runs).
    retry : float
        Decades of output time between two checks (a full ``window`` after a check that found
        the steady state unstable).
    method : {"auto", "dense", "sparse"}
        Eigenvalue method of :func:`growth_rates` (``"auto"``: dense for N <= 256).
    max_newton : int
        Newton iterations of the steady-state solve.
    """

    window: float = 1.0
    energy_tol: float = 1e-4
    state_tol: float = 1.0
    rate_tol: float = 1e-9
    retry: float = 0.1
    method: str = "auto"
    max_newton: int = 20

    _RANGES = {
        "window": ("window must be > 0 and finite (decades of output time)", lambda v: 0 < v),
        "energy_tol": ("energy_tol must be >= 0 and finite", lambda v: v >= 0),
        "state_tol": ("state_tol must be > 0 and finite (multiples of the error norm)",
                      lambda v: v > 0),
        "rate_tol": ("rate_tol must be >= 0 and finite", lambda v: v >= 0),
        "retry": ("retry must be >= 0 and finite (decades of output time)", lambda v: v >= 0),
    }

    def __post_init__(self) -> None:
        for name, (rule, ok) in self._RANGES.items():
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating))
                    or not math.isfinite(value) or not ok(value)):
                raise ParameterError(f"fast_forward {name} = {value!r} is out of range: {rule}")
            object.__setattr__(self, name, float(value))
        if self.method not in _METHODS:
            raise ParameterError(
                f"fast_forward method = {self.method!r} is not a known method: choose "
                "'auto', 'dense' or 'sparse'"
            )
        mx = self.max_newton
        if isinstance(mx, (bool, np.bool_)) or not isinstance(mx, (int, np.integer)) or mx < 1:
            raise ParameterError(
                f"fast_forward max_newton = {mx!r} is out of range: max_newton must be an "
                "integer >= 1"
            )
        object.__setattr__(self, "max_newton", int(mx))

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_value(cls, value: Any) -> "FastForward | None":
        """The options for a ``fast_forward`` argument: None when off.

        ``False``/``None``: off; ``True``: the defaults; a mapping of option names to values,
        or a :class:`FastForward`: those options.

        Raises
        ------
        ParameterError
            Naming the option, its value and the valid range.
        """
        if value is None or value is False:
            return None
        if value is True:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            names = cls.option_names()
            for key in value:
                if key not in names:
                    raise ParameterError(
                        f"fast_forward has no option {key!r}: the options are "
                        f"{', '.join(names)}"
                    )
            return cls(**value)
        raise ParameterError(
            f"fast_forward = {value!r} is not a bool or a dict of options: use True, False or "
            f"e.g. {{'window': 1.0, 'rate_tol': 1e-9}} (options: {', '.join(cls.option_names())})"
        )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# =========================================================================== helpers
_BLAS_THREAD_FUNCTIONS = (
    ("openblas_get_num_threads", "openblas_set_num_threads"),
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
)


def _openblas_controls() -> list[tuple[Any, Any]]:
    """(get, set) thread functions of every OpenBLAS loaded in this process (Linux; else none)."""
    import ctypes

    controls = []
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({line.split()[-1] for line in fh if "openblas" in line.lower()
                            and line.split()[-1].startswith("/")})
    except OSError:
        return controls
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, set_name in _BLAS_THREAD_FUNCTIONS:
            get, set_ = getattr(lib, get_name, None), getattr(lib, set_name, None)
            if get is not None and set_ is not None:
                get.restype = ctypes.c_int
                controls.append((get, set_))
                break
    return controls


@contextlib.contextmanager
def _single_threaded_blas():
    """Run the enclosed code with OpenBLAS on one thread (restored afterwards).

    The Arnoldi iteration and the small dense products of a check call BLAS on vectors of
    length N many times; on a machine whose cores are busy (a sweep, other runs) OpenBLAS's
    thread pool made them six times slower (N = 40,000: 37 s against 6 s).
    """
    try:
        controls = _openblas_controls()
        before = [get() for get, _ in controls]
        for _, set_ in controls:
            set_(1)
    except Exception:  # noqa: BLE001 - no control over BLAS threads: run as is
        controls, before = [], []
    try:
        yield
    finally:
        for (_, set_), n in zip(controls, before):
            set_(int(n))


def error_norm(dphi: NDArray, phi: NDArray, rtol: float, atol: float) -> float:
    """RMS over the grid of ``dphi / (atol + rtol |phi|)``: the norm of the integrator's error
    test (:mod:`gelphase.integrators.bdf`)."""
    return float(np.sqrt(np.mean((np.asarray(dphi) / (atol + rtol * np.abs(phi))) ** 2)))


def _translation(phi: NDArray) -> NDArray:
    """Centred difference of phi, normalised: the discrete translation of a profile."""
    t = np.roll(phi, -1) - np.roll(phi, 1)
    norm = float(np.linalg.norm(t))
    return t / norm if norm > 0 else t


# =========================================================================== steady state
@dataclass(frozen=True)
class SteadyState:
    """A steady state near a given state (:func:`nearest_steady_state`).

    Attributes
    ----------
    y : ndarray
        The state (the last iterate if not converged).
    converged : bool
        Newton's method converged (residual at round-off).
    iterations : int
        Newton iterations.
    distance : float
        Distance to the start state in the error norm (:func:`error_norm`).
    residual : float
        ``max |phi_t|`` at ``y``.
    multipliers : (float, float)
        Border multipliers ``(a, b)`` (zero at a steady state).
    translation_border : bool
        Whether the translation border was in use at the end (False: the grid pins the state).
    reason : str
        Why Newton stopped, if it did not converge.
    """

    y: NDArray[np.float64]
    converged: bool
    iterations: int
    distance: float
    residual: float
    multipliers: tuple[float, float] = (0.0, 0.0)
    translation_border: bool = True
    reason: str = ""


class _Bordered:
    """Newton steps on the bordered whole-domain system by block elimination."""

    def __init__(self, disc: Discretisation, y0: NDArray, translation: bool) -> None:
        self.disc = disc
        self.b = disc.n_fields
        self.n = disc.size
        self.y0 = y0
        self.phi0 = y0[:: self.b].copy()
        self.ell = disc.mass_diagonal.copy()  # 1 on phi rows: the left null vector
        self.tau = np.zeros(self.n)
        self.tau[:: self.b] = _translation(self.phi0)
        self.translation = translation and bool(np.any(self.tau))

    def step(self, y: NDArray, f: NDArray) -> tuple[NDArray, tuple[float, float], Any]:
        """The bordered Newton step at ``y`` (with ``f = rhs(y)``) and the factorisation."""
        blocks = self.disc.jacobian(y)
        self.scale = float(np.max(np.abs(blocks[:, :, 0, :])))  # size of the phi-row terms
        # regularised core J - eps M, eps fourteen orders below the largest phi-row entry: the
        # step is Newton's for every mode slower than that (the block elimination absorbs the
        # near-singular mass direction)
        eps = 1e-14 * self.scale
        blocks[:, 2, 0, 0] -= eps
        lu = CyclicBlockBandedLU(blocks, pivot_tol=0.0)
        cols = [self.ell, self.tau] if self.translation else [self.ell]
        rhs = np.column_stack([-f, *cols])
        X = lu.solve(rhs)
        xf, Xc = X[:, 0], X[:, 1:]
        # constraints: l^T (y + dy - y0) = 0, tau^T (y + dy - y0) = 0
        rows = np.array(cols)
        g = -rows @ (y - self.y0)
        S = rows @ Xc
        mult = np.linalg.solve(S, rows @ xf - g)
        dy = xf - Xc @ mult
        a = float(mult[0])
        beta = float(mult[1]) if self.translation else 0.0
        return dy, (a, beta), (lu, Xc, rows, S)

    def simplified(self, factors: Any, y: NDArray, f: NDArray) -> NDArray:
        """A step with the factorisation of an earlier iterate (for the damping test)."""
        lu, Xc, rows, S = factors
        xf = lu.solve(-f)
        g = -rows @ (y - self.y0)
        mult = np.linalg.solve(S, rows @ xf - g)
        return xf - Xc @ mult


def nearest_steady_state(
    disc: Discretisation,
    y: NDArray,
    *,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    tol: float = 1e-13,
    maxiter: int = 20,
    distance_limit: float = math.inf,
    translation: bool | None = None,
) -> SteadyState:
    """The steady state nearest to ``y`` at the same mass, by damped Newton's method.

    Parameters
    ----------
    disc : Discretisation
        The semi-discrete model.
    y : array
        A state (consistent: algebraic fields solved for its phi).
    rtol, atol : float
        Weights of the error norm in which the distance is measured.
    tol : float
        Converged when ``max |phi_t| <= tol`` times the largest entry of the phi rows of the
        Jacobian (round-off; then at most one step polishes).
    maxiter : int
        Newton iterations.
    distance_limit : float
        Stop early (not converged) once a Newton step or an iterate reaches farther than this
        from ``y`` in the error norm: the steady state, if any, is not within that distance.
    translation : bool, optional
        Fix the translation of ``phi`` (phase condition); default: if ``phi`` is not uniform.

    Returns
    -------
    SteadyState
    """
    y0 = np.array(y, dtype=float)
    b = disc.n_fields
    phi0 = y0[::b]
    if translation is None:
        translation = bool(np.ptp(phi0) > 1e-6)
    system = _Bordered(disc, y0, translation)
    scale = math.nan  # size of the terms of the phi rows (round-off scale of the residual)
    z = y0.copy()
    f = disc.rhs(z)
    mult: tuple[float, float] = (0.0, 0.0)
    reason = ""
    converged = False
    polish = 0
    it = 0
    for it in range(1, maxiter + 1):
        try:
            dy, mult, factors = system.step(z, f)
        except (SingularMatrixError, np.linalg.LinAlgError, ValueError) as exc:
            reason = f"singular Newton matrix ({exc})"
            break
        if it == 1:
            scale = system.scale
        if not np.all(np.isfinite(dy)):
            reason = "non-finite Newton step"
            break
        step_phi = float(np.max(np.abs(dy[::b])))
        reach = error_norm(z[::b] + dy[::b] - phi0, phi0, rtol, atol)
        if reach > distance_limit:  # the (undamped) Newton step leaves the ball: stop here
            reason = f"the Newton step reaches {reach:.3g} from the state (limit {distance_limit:.3g})"
            break
        # damping: keep 0 < phi < 1 and the law's admissible set, natural monotonicity test
        lam = 1.0
        phi, dphi = z[::b], dy[::b]
        neg, pos = dphi < 0, dphi > 0
        if np.any(neg):
            lam = min(lam, 0.95 * float(np.min(phi[neg] / -dphi[neg])))
        if np.any(pos):
            lam = min(lam, 0.95 * float(np.min((1.0 - phi[pos]) / dphi[pos])))
        norm = float(np.linalg.norm(dy))
        accepted = False
        while lam >= 1e-4:
            zn = z + lam * dy
            if disc.check_state(zn) is None:
                fn = disc.rhs(zn)
                if np.all(np.isfinite(fn)):
                    if step_phi <= 1e-8:
                        accepted = True
                        break
                    simple = system.simplified(factors, zn, fn)
                    if np.linalg.norm(simple) <= (1.0 - 0.25 * lam) * norm:
                        accepted = True
                        break
            lam *= 0.5
        if not accepted:
            reason = "damped Newton made no progress"
            break
        z, f = zn, fn
        distance = error_norm(z[::b] - phi0, phi0, rtol, atol)
        if distance > distance_limit:
            reason = f"an iterate is {distance:.3g} from the state (limit {distance_limit:.3g})"
            break
        residual = float(np.max(np.abs(f[::b])))
        if residual <= tol * scale:
            converged = True
            if polish >= 1 or step_phi * lam <= tol:
                break
            polish += 1
        elif system.translation and lam == 1.0:
            bordered = f[::b] + mult[0] + mult[1] * system.tau[::b]
            if float(np.max(np.abs(bordered))) <= tol * scale:
                # the bordered system is solved, but phi_t = -b tau: the grid pins the pattern,
                # so continue with the mass border alone (to the nearest discrete steady state)
                system = _Bordered(disc, y0, False)
                system.scale = scale
    residual = float(np.max(np.abs(f[::b])))
    if converged:
        converged = residual <= tol * scale
    distance = error_norm(z[::b] - phi0, phi0, rtol, atol)
    if not converged and not reason:
        reason = f"no convergence in {maxiter} iterations (max |phi_t| = {residual:.3g})"
    return SteadyState(z, converged, it, distance, residual, mult, system.translation,
                       "" if converged else reason)


# =========================================================================== stability
@dataclass(frozen=True)
class Spectrum:
    """Leading growth rates of the linearisation ``J v = s M v`` at a state (:func:`growth_rates`).

    Attributes
    ----------
    rates : ndarray
        Complex growth rates, largest real part first, the neutral modes excluded (all of them
        with ``"dense"``; those found near the shifts with ``"sparse"``).
    mass_rate, translation_rate : float
        Real parts of the rates of the mass mode (zero) and of the translation mode (the grid's
        pinning of the pattern: zero in the continuum; NaN when the state is uniform).
    method : str
        ``"dense"`` or ``"sparse"``.
    shifts : tuple of float
        The shifts of the sparse method.
    """

    rates: NDArray[np.complex128]
    mass_rate: float
    translation_rate: float
    method: str
    shifts: tuple[float, ...] = ()

    @property
    def max_growth(self) -> float:
        """Largest real part of the non-neutral rates."""
        return float(np.max(self.rates.real)) if self.rates.size else -math.inf


def _schur_matrix(disc: Discretisation, y: NDArray) -> NDArray:
    """``A = J_pp - J_pa J_aa^{-1} J_ap`` (dense): the ODE matrix of phi."""
    J = disc.jacobian_sparse(y).tocsc()
    b = disc.n_fields
    if b == 1:
        return J.toarray()
    n = disc.size
    p_idx = np.arange(0, n, b)
    a_idx = np.setdiff1d(np.arange(n), p_idx)
    Jpp = J[p_idx][:, p_idx].toarray()
    Jpa = J[p_idx][:, a_idx]
    Jap = J[a_idx][:, p_idx].toarray()
    X = spla.splu(J[a_idx][:, a_idx].tocsc()).solve(Jap)
    return Jpp - Jpa @ X


def _growth_bound(disc: Discretisation, phi: NDArray) -> float:
    """An upper estimate of the largest growth rate: the largest local spinodal rate."""
    p = disc.params
    grid = np.linspace(float(phi.min()), float(phi.max()), 201)
    Df = 2.0 * p.chi - 1.0 / grid - 1.0 / (1.0 - grid)
    flux = p.flux_form
    pref = flux.mobility(grid) * flux.mu_weight(grid)
    return float(max(np.max(pref * np.maximum(Df, 0.0) ** 2 / 4.0), 0.0))


def _neutral(values: NDArray, vectors: NDArray, phi: NDArray) -> tuple[int | None, int | None]:
    """Indices of the mass mode (largest mean) and the translation mode (largest overlap with
    phi_x) among eigenpairs (vectors: phi parts as columns); None where there is none."""
    if values.size == 0:
        return None, None
    n = vectors.shape[0]
    norms = np.linalg.norm(vectors, axis=0) + 1e-300
    mean_part = np.abs(vectors.sum(axis=0)) / (math.sqrt(n) * norms)
    i_mass = int(np.argmax(mean_part))
    phix = np.roll(phi, -1) - np.roll(phi, 1)
    if values.size < 2 or np.ptp(phi) <= 1e-6:
        return i_mass, None
    overlap = np.abs(phix @ vectors) / (np.linalg.norm(phix) * norms)
    overlap[i_mass] = -1.0
    return i_mass, int(np.argmax(overlap))


def _sparse_pairs(disc: Discretisation, y: NDArray, sigma: float, k: int,
                  tol: float) -> tuple[NDArray, NDArray]:
    """Eigenpairs of ``J v = s M v`` nearest ``sigma`` (shift-invert Arnoldi, block LU); the
    values are accurate to about ``tol |s - sigma|``, the vectors are their phi parts.

    The nonzero eigenvalues ``theta = 1 / (s - sigma)`` of ``(J - sigma M)^{-1} M`` are those of
    its phi block ``P (J - sigma M)^{-1} P^T`` (``M = P^T P``), with the phi parts of the
    eigenvectors as eigenvectors: Arnoldi works with vectors of length N, not N b.
    """
    blocks = disc.jacobian(y)
    b = disc.n_fields
    for _ in range(4):
        shifted = blocks.copy()
        shifted[:, 2, 0, 0] -= sigma
        try:
            lu = CyclicBlockBandedLU(shifted)
            break
        except SingularMatrixError:  # the shift is an eigenvalue: move it a little
            sigma *= 1.37
    else:  # pragma: no cover - four eigenvalues in a row
        raise np.linalg.LinAlgError(f"J - sigma M is singular at every shift near {sigma:g}")
    n = disc.grid.N
    work = np.zeros(disc.size)

    def apply(v: NDArray) -> NDArray:
        work[::b] = np.real(v)
        return lu.solve(work)[::b]

    op = spla.LinearOperator((n, n), matvec=apply, dtype=float)
    # deterministic start vector in the range of the operator
    v0 = apply(np.cos(0.7 * np.arange(n) + 0.3))
    k = min(k, n - 2)
    ncv = min(n - 1, 4 * k + 1)
    try:
        theta, vecs = spla.eigs(op, k=k, which="LM", v0=v0, ncv=ncv, tol=tol,
                                maxiter=max(1000, 20 * k))
    except spla.ArpackNoConvergence as exc:  # keep the pairs that converged
        theta, vecs = exc.eigenvalues, exc.eigenvectors
    keep = np.abs(theta) > 0
    return sigma + 1.0 / theta[keep], vecs[:, keep]


def _distinct(values: NDArray, vectors: NDArray, rate_tol: float) -> tuple[NDArray, NDArray]:
    """One copy of each eigenpair found at several shifts: a pair whose value is close to kept
    ones and whose vector lies in their span (degenerate pairs included) is dropped (the pairs
    come most accurate first, so the copy kept is the most accurate one)."""
    unit = vectors / (np.linalg.norm(vectors, axis=0) + 1e-300)
    keep: list[int] = []
    for i in range(values.size):
        near = [j for j in keep
                if abs(values[i] - values[j]) <= 1e-4 * abs(values[j]) + 1e-3 * rate_tol + 1e-12]
        if near:
            basis = np.linalg.qr(unit[:, near])[0]
            rest = unit[:, i] - basis @ (basis.conj().T @ unit[:, i])
            if np.linalg.norm(rest) <= 0.1:
                continue
        keep.append(i)
    return values[keep], vectors[:, keep]


def growth_rates(
    disc: Discretisation,
    y: NDArray,
    *,
    n_modes: int = 8,
    method: Literal["auto", "dense", "sparse"] = "auto",
    rate_tol: float = 1e-9,
) -> Spectrum:
    """Leading growth rates of the full linearisation at ``y`` (normally a steady state).

    Parameters
    ----------
    disc : Discretisation
        The semi-discrete model.
    y : array
        The state.
    n_modes : int
        Eigenvalues sought near each shift (``"sparse"``), besides the neutral modes.
    method : {"auto", "dense", "sparse"}
        ``"dense"``: all eigenvalues of the Schur complement (``O(N^3)``); ``"sparse"``:
        shift-invert Arnoldi at shifts from above the largest local spinodal growth rate down to
        ``rate_tol`` (a factor 100 apart, so rates of every size are resolved near some shift);
        ``"auto"``: dense for ``N <= 256``.
    rate_tol : float
        The smallest rate the sparse shifts must resolve.

    Returns
    -------
    Spectrum
    """
    with _single_threaded_blas():
        return _growth_rates(disc, y, n_modes=n_modes, method=method, rate_tol=rate_tol)


def _growth_rates(disc: Discretisation, y: NDArray, *, n_modes: int, method: str,
                  rate_tol: float) -> Spectrum:
    y = np.asarray(y, dtype=float)
    b = disc.n_fields
    phi = y[::b]
    if method == "auto":
        method = "dense" if disc.grid.N <= DENSE_MAX_POINTS else "sparse"
    if method == "dense":
        values, vectors = np.linalg.eig(_schur_matrix(disc, y))
        shifts: tuple[float, ...] = ()
    elif method == "sparse":
        # shifts a factor <= 100 apart from above the largest growth rate down to 2 rate_tol:
        # the shift s resolves the rates with |rate| in [0.01 s, 2 s] (found to 1e-4 of s); a
        # last shift far below rate_tol finds the neutral modes and the rates near zero
        top = 1.5 * _growth_bound(disc, phi) + 1e-3
        floor = max(rate_tol, 1e-12)
        count = max(1, math.ceil(math.log(top / (2.0 * floor)) / math.log(100.0))) + 1
        shifts = (*(float(s) for s in np.geomspace(top, 2.0 * floor, count)), 0.01 * floor)
        found = []
        for j, sigma in enumerate(shifts):
            last = j == len(shifts) - 1
            # above the rate tolerance only whether something grows matters: few modes
            k = n_modes + 2 if j >= len(shifts) - 3 else 4
            v, x = _sparse_pairs(disc, y, sigma, k, 1e-10 if last else 1e-4)
            resolved = np.ones(v.size, bool) if last else np.abs(v) >= 0.01 * sigma
            found.append((v[resolved], x[:, resolved]))
        # the neutral modes, from the smallest shift (they are nearest to it), and every pair
        # of the other shifts lying in their span (near-degenerate: any combination is found)
        v_last, x_last = found[-1]
        i_mass, i_trans = _neutral(v_last, x_last, phi)
        neutral = [i for i in (i_mass, i_trans) if i is not None]
        basis = np.linalg.qr(x_last[:, neutral])[0] if neutral else np.zeros((phi.size, 0))
        values_l, vectors_l = [], []
        for v, x in reversed(found):  # the most accurate first
            inside = np.linalg.norm(x - basis @ (basis.conj().T @ x), axis=0) <= (
                0.1 * np.linalg.norm(x, axis=0))
            values_l.append(v[~inside])
            vectors_l.append(x[:, ~inside])
        values, vectors = _distinct(np.concatenate(values_l), np.concatenate(vectors_l, axis=1),
                                    rate_tol)
        mass_rate = float(v_last[i_mass].real) if i_mass is not None else math.nan
        trans_rate = float(v_last[i_trans].real) if i_trans is not None else math.nan
        values = values[np.argsort(-values.real, kind="stable")]
        return Spectrum(values.astype(complex), mass_rate, trans_rate, method, shifts)
    else:
        raise ParameterError(f"method = {method!r}: choose 'auto', 'dense' or 'sparse'")
    i_mass, i_trans = _neutral(values, vectors, phi)
    mass_rate = float(values[i_mass].real) if i_mass is not None else math.nan
    trans_rate = float(values[i_trans].real) if i_trans is not None else math.nan
    drop = [i for i in (i_mass, i_trans) if i is not None]
    values = np.delete(values, drop)
    values = values[np.argsort(-values.real, kind="stable")]
    return Spectrum(values.astype(complex), mass_rate, trans_rate, method, shifts)


# =========================================================================== certification
@dataclass(frozen=True)
class Certificate:
    """The outcome of one fast-forward check (:func:`certify`).

    Attributes
    ----------
    certified : bool
        The steady state is within the tolerance and linearly stable: the run may be filled
        with :attr:`steady`.
    reason : str
        What was found (why not certified, or the numbers that certify).
    steady : SteadyState or None
        The steady state (None if Newton's method was not attempted).
    spectrum : Spectrum or None
        Its growth rates (None if not computed: the state was not within the tolerance).
    wall_time : float
        Seconds spent in the check.
    """

    certified: bool
    reason: str
    steady: SteadyState | None = None
    spectrum: Spectrum | None = None
    wall_time: float = 0.0


def certify(
    disc: Discretisation,
    y: NDArray,
    options: FastForward,
    *,
    rtol: float,
    atol: float,
    threshold: float,
) -> Certificate:
    """Is ``y`` within the tolerance of a linearly stable steady state?

    1. The steady state nearest to ``y`` at the same mass (:func:`nearest_steady_state`; stops
       early once an iterate is farther than ten times ``options.state_tol``).
    2. Its distance from ``y`` in the error norm must be at most ``options.state_tol`` and its
       droplet count (at ``threshold``) that of ``y``.
    3. Its growth rates (:func:`growth_rates`): every rate but the mass mode's must be at most
       ``options.rate_tol`` (the translation mode's too: a pattern the grid repels drifts).
    """
    with _single_threaded_blas():
        return _certify(disc, y, options, rtol=rtol, atol=atol, threshold=threshold)


def _certify(disc: Discretisation, y: NDArray, options: FastForward, *, rtol: float,
             atol: float, threshold: float) -> Certificate:
    start = time.perf_counter()

    def done(ok: bool, reason: str, steady=None, spectrum=None) -> Certificate:
        return Certificate(ok, reason, steady, spectrum, time.perf_counter() - start)

    b = disc.n_fields
    steady = nearest_steady_state(disc, y, rtol=rtol, atol=atol, maxiter=options.max_newton,
                                  distance_limit=10.0 * options.state_tol)
    if not steady.converged:
        return done(False, f"no steady state within {10 * options.state_tol:g} tolerances: "
                           f"{steady.reason}", steady)
    if steady.distance > options.state_tol:
        return done(False, f"the steady state is {steady.distance:.3g} tolerances from the "
                           f"state (state_tol = {options.state_tol:g})", steady)
    n_now = analysis.droplet_count(y[::b], threshold)
    n_steady = analysis.droplet_count(steady.y[::b], threshold)
    if int(n_now) != int(n_steady):
        return done(False, f"the steady state has {int(n_steady)} droplets, the state "
                           f"{int(n_now)}", steady)
    problem = disc.check_state(steady.y)
    if problem is not None:  # pragma: no cover - Newton keeps iterates admissible
        return done(False, f"the steady state is not admissible: {problem}", steady)
    spectrum = growth_rates(disc, steady.y, method=options.method, rate_tol=options.rate_tol)
    grow = spectrum.max_growth
    trans = spectrum.translation_rate
    if grow > options.rate_tol:
        return done(False, f"the steady state is unstable: growth rate {grow:.3g} > rate_tol = "
                           f"{options.rate_tol:g}", steady, spectrum)
    if math.isfinite(trans) and trans > options.rate_tol:
        return done(False, f"the grid repels the steady state: translation rate {trans:.3g} > "
                           f"rate_tol = {options.rate_tol:g}", steady, spectrum)
    return done(True, f"steady state {steady.distance:.3g} tolerances away, largest growth "
                      f"rate {grow:.3g}", steady, spectrum)


def stagnant(times: NDArray, counts: NDArray, energies: NDArray, options: FastForward) -> bool:
    """The stagnation criterion at the last of the recorded output times.

    With ``t`` the last time and ``t0`` the latest output time at or before ``t / 10^window``
    (there must be one, and ``t0 > 0``): the droplet count is the same at every output time from
    ``t0`` to ``t``, and ``|F(t) - F(t0)| <= energy_tol max(|F(times[0]) - F(t)|, |F(t)|)``
    (the energy released since the start, or the energy itself for a run started near a steady
    state).
    """
    times = np.asarray(times, dtype=float)
    if times.size < 2:
        return False
    t = times[-1]
    start = t * 10.0 ** (-options.window)
    earlier = np.flatnonzero(times <= start * (1 + 1e-12))
    if earlier.size == 0 or times[earlier[-1]] <= 0:
        return False
    j = int(earlier[-1])
    window = np.asarray(counts[j:], dtype=float)
    if not np.all(window == window[-1]):
        return False
    change = abs(float(energies[-1]) - float(energies[j]))
    scale = max(abs(float(energies[0]) - float(energies[-1])), abs(float(energies[-1])))
    return change <= options.energy_tol * scale


# =========================================================================== in a run
class RunTracker:
    """The fast-forward state of one run: the recorded history, the schedule of the checks and,
    once certified, the steady state that fills the remaining output times.

    Used by :meth:`gelphase.Simulation.run`; :meth:`checkpoint_state` and :meth:`restore` make a
    resumed run take the same decisions as an uninterrupted one.
    """

    def __init__(self, options: FastForward, *, rtol: float, atol: float, threshold: float) -> None:
        self.options = options
        self.rtol, self.atol, self.threshold = float(rtol), float(atol), float(threshold)
        self.times: list[float] = []
        self.counts: list[float] = []
        self.energies: list[float] = []
        self.next_check = 0.0
        self.checks = 0
        self.wall_time = 0.0
        self.last = ""
        # after a successful check
        self.y: NDArray[np.float64] | None = None
        self.t_from = math.nan
        self.result: dict[str, float] = {}

    @property
    def done(self) -> bool:
        """True once the run was fast-forwarded (:attr:`y` fills the remaining output times)."""
        return self.y is not None

    def record(self, t: float, droplet_count: float, free_energy: float) -> None:
        """The diagnostics of the run at output time ``t`` (in order)."""
        self.times.append(float(t))
        self.counts.append(float(droplet_count))
        self.energies.append(float(free_energy))

    def due(self) -> bool:
        """A check is due at the last recorded time: stagnant and not checked recently."""
        t = self.times[-1]
        return t >= self.next_check * (1 - 1e-12) and stagnant(
            np.array(self.times), np.array(self.counts), np.array(self.energies), self.options)

    def check(self, disc: Discretisation, y: NDArray) -> Certificate:
        """Certify the state ``y`` at the last recorded time; on success the run is done."""
        t = self.times[-1]
        start = time.perf_counter()
        try:
            cert = certify(disc, y, self.options, rtol=self.rtol, atol=self.atol,
                           threshold=self.threshold)
        except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            # a failed check is an outcome: the run continues (ARPACK errors are RuntimeErrors)
            cert = Certificate(False, f"the check failed: {type(exc).__name__}: {exc}",
                               wall_time=time.perf_counter() - start)
        self.checks += 1
        self.wall_time += cert.wall_time
        self.last = f"t = {t:.6g}: {cert.reason}"
        if cert.certified:
            steady, spectrum = cert.steady, cert.spectrum
            self.y = np.array(steady.y)
            self.t_from = t
            self.result = {
                "distance": steady.distance,
                "max_growth_rate": spectrum.max_growth,
                "translation_rate": spectrum.translation_rate,
                "mass_rate": spectrum.mass_rate,
                "newton_iterations": float(steady.iterations),
                "residual": steady.residual,
            }
        else:
            # an unstable steady state is looked at again only a window later
            unstable = cert.spectrum is not None
            wait = self.options.window if unstable else self.options.retry
            self.next_check = t * 10.0 ** wait
        return cert

    # ------------------------------------------------------------- checkpoints
    def checkpoint_state(self) -> dict[str, Any]:
        """Flat arrays and scalars (for ``checkpoint.npz``, keys without prefix)."""
        state: dict[str, Any] = {
            "times": np.array(self.times),
            "counts": np.array(self.counts),
            "energies": np.array(self.energies),
            "next_check": np.float64(self.next_check),
            "checks": np.int64(self.checks),
            "wall_time": np.float64(self.wall_time),
            "last": np.str_(self.last),
        }
        if self.done:
            state["y"] = self.y
            state["t_from"] = np.float64(self.t_from)
            for key, value in self.result.items():
                state[f"result_{key}"] = np.float64(value)
        return state

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`checkpoint_state` output."""
        self.times = [float(v) for v in state["times"]]
        self.counts = [float(v) for v in state["counts"]]
        self.energies = [float(v) for v in state["energies"]]
        self.next_check = float(state["next_check"])
        self.checks = int(state["checks"])
        self.wall_time = float(state["wall_time"])
        self.last = str(state["last"])
        if "y" in state:
            self.y = np.array(state["y"], dtype=float)
            self.t_from = float(state["t_from"])
            self.result = {k[7:]: float(v) for k, v in state.items() if k.startswith("result_")}

    # ------------------------------------------------------------- output
    def attrs(self) -> dict[str, Any]:
        """Dataset attributes: the check count, cost and outcome; if fast-forwarded, from when
        and the numbers that certified it."""
        out: dict[str, Any] = {
            "fast_forward_checks": self.checks,
            "fast_forward_wall_time": self.wall_time,
            "fast_forward_last_check": self.last,
        }
        if self.done:
            out["fast_forwarded_from"] = self.t_from
            for key, value in self.result.items():
                out[f"fast_forward_{key}"] = value
        return out
