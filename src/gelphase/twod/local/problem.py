r"""The local scheme as a time-integrable 2D discretisation (``simulate(..., scheme="local")``).

:class:`LocalProblem2D` gives :class:`~gelphase.twod.local.scheme.LocalDiscretisation2D` the
interface that the 2D integrator (:class:`~gelphase.twod.integrator.KrylovNDF`), the consistent
state solves and the observers use: the state per node is ``(J_i, u1, u2, p)`` with the nodal
swelling :math:`J_i` as the differential variable (``docs/model2d.md`` section 11).

**Preconditioner.** GMRES is preconditioned by a sparse LU factorisation of the scheme's extended
Newton matrix (:func:`~gelphase.twod.local.sparse.newton_matrix`, gauged, assembled by difference
quotients, :data:`ASSEMBLY_DERIVATIVE`) or, by default, of its reduction to ``(u1, u2, p)`` with
the smoothed fields on a grid twice as coarse (``preconditioner``, :data:`PRECONDITIONERS`;
:class:`~gelphase.twod.local.coarse.CoarseSmoothing`), cheaper to factorise and to apply and,
in runs, as effective. A factorisation is kept and reused while the step coefficient
``c`` stays within :data:`C_CHANGE` (relative) of the one it was made at and the previous GMRES
solve needed at most ``refresh`` iterations. After a solve that needed more, the matrix is
assembled again at the current Newton iterate. When only ``c`` has moved, the assembled matrix is
refactorised at the new ``c``: the residual is affine in ``c``, so the matrix at ``c'`` is the
assembly plus ``(c' - c)`` times the derivative of the Darcy term
(:func:`~gelphase.twod.local.sparse.darcy_matrix`, cheap), and no new assembly is needed
(:data:`REUSE_ASSEMBLY`).
Equilibrium solves (the initial state and the outputs) keep their own factorisation. They are
solved, and factorised, at the small step coefficient :data:`EQUILIBRIUM_SHIFT` rather than at
``c = 0`` (:func:`~gelphase.twod.integrator.consistent_state`): at ``c = 0`` the pressure modes
that the nodal swelling does not see, or hardly sees, are undetermined or nearly so, and a
round-off inconsistency of the interpolated swelling there became a pressure of any size (the
Nyquist mode of a stripe state grew to 7 over five outputs and the output solve then failed,
``benchmarks/RESULTS.md``). The equilibrium is then that of an implicit Euler step of size
``1e-4`` after the target swelling. Each factorisation is a deterministic function of the
state, history and ``c`` it was made at (and, with PARDISO, of those of the matrix its analysis
was made on); they are part of the run's checkpoint
(:meth:`LocalProblem2D.checkpoint_state`), so a resumed run rebuilds the same factors and
continues bit-identically.

**Representable swelling.** On a grid divisible by 3 along both axes the nodal swelling has no
component on the two period-3 modes along the mesh diagonal, for any displacement
(section 11): :meth:`LocalProblem2D.project` removes them. An initial swelling is also cleared of
the wavenumbers above half of Nyquist (:meth:`LocalProblem2D.representable`), where the nodal
swelling is weakly seen or blind.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ...parameters import ParameterError, Parameters
from ..discretisation import DEFAULT_COUPLE_MODULUS, difference_product
from ..grid import ReferenceGrid
from .scheme import N_EXTENDED, LocalDiscretisation2D, LocalFields
from .coarse import COARSENING, CoarseSmoothing
from .sparse import GAUGE_ROWS, NewtonPattern, darcy_matrix

__all__ = ["LocalProblem2D", "NodalFields", "LINEAR_SOLVERS", "DEFAULT_SWELLING_PENALTY", "DEFAULT_REFRESH",
           "C_CHANGE", "EQUILIBRIUM_SHIFT", "EQUILIBRIUM_REFRESH", "EQUILIBRIUM_PRECISION", "MAX_ORDER", "INITIAL_BAND", "REUSE_ASSEMBLY", "FACTOR_PRECISIONS",
           "ASSEMBLY_DERIVATIVE", "PRECONDITIONERS"]

#: sparse LU factorisations of the Newton matrix: SuperLU (scipy, COLAMD ordering; the default)
#: and MKL PARDISO (nested dissection; the optional package pypardiso, ``gelphase[pardiso]``)
LINEAR_SOLVERS = ("superlu", "pardiso")
#: default swelling penalty of runs with the local scheme: the smallest of the measured values
#: that runs the benchmark case through separation to t = 1e4 on 32 x 32 points (0.03 fails
#: there at t = 209; benchmarks/RESULTS.md, "Local P1 scheme")
DEFAULT_SWELLING_PENALTY = 0.1
#: a GMRES solve that needed more iterations than this refreshes the factorisation
DEFAULT_REFRESH = 8
#: the same threshold for the factorisation of the equilibrium solves (initial state, outputs).
#: Higher than the steps': a double-precision factorisation costs 70-140 of its solves (64 x 64
#: to 128 x 128), and a stale one still converges. On 64 x 64 to t = 2000, 40 instead of 8: 11
#: instead of 15 equilibrium factorisations for 876 instead of 757 GMRES iterations, 73 s
#: instead of 84 s in those solves, the same steps and outputs; on 128 x 128 to t = 316 a wash
#: (one factorisation fewer for 140 more iterations; benchmarks/RESULTS.md)
EQUILIBRIUM_REFRESH = 40
#: precision of the equilibrium factorisation: "double". Single-precision factors need twice
#: the GMRES iterations and more factorisations in these solves to round-off, and cost more
#: than they save (measured on 64 x 64: 92-95 s against 73-84 s; benchmarks/RESULTS.md)
EQUILIBRIUM_PRECISION = "double"
#: ... as does a step coefficient c that moved by more than this (relative). 0.6 rather than
#: 0.3: on 64 x 64 to t = 2000 a sixth fewer factorisations (80 against 96 with orders up to 5,
#: 83 against 98 with NDF2) for 0.5 % more GMRES iterations (benchmarks/RESULTS.md); each of
#: them is a refactorisation without assembly, about 7 s on 128 x 128
C_CHANGE = 0.6
#: a change of c alone refactorises the assembled matrix at the new c (the residual is affine in
#: c) instead of assembling it again at the current iterate; False: assemble again (measurement)
REUSE_ASSEMBLY = True
#: how the preconditioner's Newton matrix is assembled (:data:`gelphase.twod.local.sparse.DERIVATIVES`):
#: difference quotients of the real residual, about 2-3 times cheaper than the complex step and
#: within 1e-7 of it relative to each row (a preconditioner needs no more)
ASSEMBLY_DERIVATIVE = "difference"
#: initial swelling fields keep the wavenumbers below this fraction of Nyquist on each axis
INITIAL_BAND = 0.5
#: the step coefficient of the equilibrium solves (initial state, outputs), at which they are solved
#: and their Newton matrix factorised (``precondition(x, 0.0)`` selects that factorisation)
EQUILIBRIUM_SHIFT = 1e-4
#: highest NDF order of runs with the local scheme. On the benchmark case (32 x 32 to t = 300,
#: 64 x 64 to t = 2000) orders up to 5 take 36-41 % fewer steps than NDF2 at the same
#: tolerances and are closer to a reference run at 100 times smaller ones, with the same domain
#: counts and X1 <-> X2 symmetry (benchmarks/RESULTS.md, "Integrator order")
MAX_ORDER = 5
#: precisions of the step factorisations: "single" (float32 factors, the default) or "double"
#: (float64); the equilibrium factorisation is always in double precision
FACTOR_PRECISIONS = ("single", "double")
_DTYPES = {"double": np.float64, "single": np.float32}


def _without_swelling_sum(r: NDArray) -> NDArray:
    """The residual ``r = (r_J, r_u1, r_u2)`` with the mean of ``r_J`` removed.

    ``sum_i A_i r_J,i = sum_i A_i (J_i(u) - b_i - c Darcy_i)`` does not depend on the state: the
    deformed triangles tile the cell and Darcy's law conserves volume (``docs/model2d.md``
    section 11), and the history ``b`` has the cell's mean. What a computation of it gives is the
    round-off of a sum over all nodes, about ``N eps J`` (7e-12 on 128 x 128, against the
    equilibrium tolerance 2.5e-12), and no correction can change it: the gauge row of the Newton
    matrix (``GAUGE_ROWS``) leaves that sum to the gauge node. Removing the mean keeps the
    residual in the range of its Newton matrix and changes the equations by round-off only."""
    r = np.asarray(r)  # a fresh array of the scheme's residual or product
    r[0] -= r[0].mean()
    return r


class _SuperLU:
    """SuperLU (COLAMD) factors of a sparse matrix, in the precision of ``dtype``; every
    factorisation is made from scratch (``analyses`` stays 0)."""

    analyses = 0

    def __init__(self, dtype: Any = np.float64):
        self.dtype = np.dtype(dtype)
        self._lu = None

    def factorise(self, matrix: Any, *, analyse: bool = False) -> None:
        self._lu = None
        try:
            self._lu = spla.splu(matrix.tocsc().astype(self.dtype))
        except RuntimeError as err:  # SuperLU: "Factor is exactly singular"
            raise np.linalg.LinAlgError(str(err)) from err

    def solve(self, rhs: NDArray) -> NDArray:
        return np.asarray(self._lu.solve(np.asarray(rhs, dtype=self.dtype)), dtype=float)

    def close(self) -> None:
        self._lu = None


def _pardiso_lu(dtype: Any = np.float64) -> Any:
    from .pardiso import PardisoLU

    return PardisoLU(dtype)


_FACTORISATIONS = {"superlu": _SuperLU, "pardiso": _pardiso_lu}


def check_linear_solver(linear_solver: Any) -> str:
    """``linear_solver`` if it is one of :data:`LINEAR_SOLVERS` and available, else ParameterError."""
    if not isinstance(linear_solver, str) or linear_solver not in LINEAR_SOLVERS:
        raise ParameterError(
            f"linear_solver = {linear_solver!r} is not a sparse LU of the local scheme: choose one "
            f"of {LINEAR_SOLVERS}"
        )
    if linear_solver == "pardiso":
        try:
            import pypardiso  # noqa: F401
        except ImportError:
            raise ParameterError(
                "linear_solver = 'pardiso' needs the optional package pypardiso (MKL PARDISO): "
                "pip install 'gelphase[pardiso]', or use linear_solver = 'superlu'"
            ) from None
    return linear_solver


#: preconditioners of the local scheme: the sparse LU of the reduction of its extended Newton
#: matrix with the smoothed fields on a grid twice as coarse (:mod:`gelphase.twod.local.coarse`;
#: the default), or of the extended matrix itself
PRECONDITIONERS = ("coarse-smoothing", "extended")


def check_preconditioner(preconditioner: Any, shape: tuple[int, int], ell: float) -> str:
    """``preconditioner`` if it is one of :data:`PRECONDITIONERS`, else a ``ParameterError``; also
    one for ``"coarse-smoothing"`` with ``ell > 0`` on a grid whose sizes are not divisible by
    :data:`~gelphase.twod.local.coarse.COARSENING` (at ``ell = 0`` it has no coarse grid; runs
    always have even point counts, :func:`~gelphase.twod.grid.grid_from_spacing`)."""
    if not isinstance(preconditioner, str) or preconditioner not in PRECONDITIONERS:
        raise ParameterError(f"preconditioner = {preconditioner!r} is not a preconditioner of the local "
                             f"scheme: choose one of {PRECONDITIONERS}")
    if (preconditioner == "coarse-smoothing" and ell > 0.0
            and (shape[0] % COARSENING or shape[1] % COARSENING)):
        raise ParameterError(f"preconditioner = 'coarse-smoothing' needs grid sizes divisible by "
                             f"{COARSENING} (ell = {ell:g} > 0): the grid has {shape[0]} x {shape[1]} "
                             "points; use preconditioner = 'extended'")
    return preconditioner


def check_factor_precision(factor_precision: Any) -> str:
    """``factor_precision`` if it is one of :data:`FACTOR_PRECISIONS`, else ParameterError."""
    if not isinstance(factor_precision, str) or factor_precision not in FACTOR_PRECISIONS:
        raise ParameterError(
            f"factor_precision = {factor_precision!r} is not a precision of the local scheme's "
            f"factorisations: choose one of {FACTOR_PRECISIONS}"
        )
    return factor_precision


@dataclass
class NodalFields:
    """What the integrator and the observers read: nodal swelling ``J`` and ``phi``; the
    scheme's triangle and nodal fields in ``local``."""

    J: NDArray
    phi: NDArray
    local: LocalFields


@dataclass
class _Factor:
    """One reusable factorisation: the Newton matrix assembled at ``(w, b, c_assembled)``, its
    coefficient of ``c`` (:func:`~gelphase.twod.local.sparse.darcy_matrix`), and the ``c`` of the
    current factors. ``lu`` is kept across refactorisations (PARDISO keeps its analysis);
    ``analysis`` is ``(w, b, c_assembled, c)`` of the matrix that analysis was made on."""

    lu: Any = None
    made: bool = False
    w: NDArray | None = None
    b: NDArray | None = None
    c: float = np.nan
    c_assembled: float = np.nan
    matrix: Any = field(default=None, repr=False)
    c_matrix: Any = field(default=None, repr=False)
    analysis: tuple | None = field(default=None, repr=False)
    last_iterations: int = 0
    count: int = field(default=0, repr=False)

    def state(self, prefix: str) -> dict[str, Any]:
        if not self.made:
            return {f"{prefix}_made": np.int64(0), f"{prefix}_last": np.int64(self.last_iterations)}
        state = {f"{prefix}_made": np.int64(1), f"{prefix}_w": self.w, f"{prefix}_b": self.b,
                 f"{prefix}_c": np.float64(self.c), f"{prefix}_ca": np.float64(self.c_assembled),
                 f"{prefix}_last": np.int64(self.last_iterations)}
        if self.analysis is not None:
            aw, ab, aca, ac = self.analysis
            state.update({f"{prefix}_aw": aw, f"{prefix}_ab": ab, f"{prefix}_aca": np.float64(aca),
                          f"{prefix}_ac": np.float64(ac)})
        return state


class LocalProblem2D:
    """The local P1 scheme with a sparse-LU preconditioner, as
    :class:`~gelphase.twod.integrator.KrylovNDF` integrates it.

    Parameters
    ----------
    params, grid, base, couple_modulus
        As for :class:`~gelphase.twod.local.scheme.LocalDiscretisation2D`.
    swelling_penalty : float
        ``beta`` of the scheme (default :data:`DEFAULT_SWELLING_PENALTY`): it holds the
        alternation of the triangle swellings under a fixed nodal mean, at an O(h^2) accuracy
        cost (``docs/model2d.md`` section 11).
    refresh : int
        GMRES iterations above which the next solve of a step refactorises (the equilibrium
        solves use :data:`EQUILIBRIUM_REFRESH`).
    linear_solver : {"superlu", "pardiso"}
        The sparse LU (:data:`LINEAR_SOLVERS`). PARDISO factorises the 64 x 64 Newton matrix in
        3 s where SuperLU takes about 50 s (``benchmarks/RESULTS.md``); the two give the same run
        to the Newton tolerance, not bit for bit.
    factor_precision : {"single", "double"}
        Precision of the step factorisations (:data:`FACTOR_PRECISIONS`; default ``"single"``,
        ``"double"`` reproduces runs made before it was the default). They only precondition
        GMRES, which solves the Newton systems in double precision, so single-precision factors
        give the same run to the Newton tolerance (not bit for bit), with half the memory and, with
        PARDISO on 64 x 64, 1.7 times faster factorisations and 4.5 times faster solves
        (``benchmarks/RESULTS.md``). The equilibrium factorisation (``c = 0``) stays in double
        precision (:data:`EQUILIBRIUM_PRECISION`): solved to round-off, it needs more GMRES
        iterations with single-precision factors than it saves.
    preconditioner : {"coarse-smoothing", "extended"}
        What is factorised (:data:`PRECONDITIONERS`): the reduced matrix of
        :mod:`gelphase.twod.local.coarse` (the default; grid sizes divisible by 2 where
        ``ell > 0``) or the extended Newton matrix itself (runs made before the setting existed).
        Both give the same run to the Newton tolerance, not bit for bit.
    """

    scheme = "local"
    #: the step coefficient of its equilibrium solves (initial state, outputs): :data:`EQUILIBRIUM_SHIFT`
    equilibrium_shift = EQUILIBRIUM_SHIFT
    #: highest NDF order of its runs: 5 (:data:`MAX_ORDER`)
    max_order = MAX_ORDER

    def __init__(self, params: Parameters | Mapping[str, Any], grid: ReferenceGrid, base: str, *,
                 couple_modulus: float = DEFAULT_COUPLE_MODULUS,
                 swelling_penalty: float = DEFAULT_SWELLING_PENALTY,
                 refresh: int = DEFAULT_REFRESH, linear_solver: str = "superlu",
                 factor_precision: str = "single", preconditioner: str = "coarse-smoothing"):
        if isinstance(refresh, bool) or not isinstance(refresh, (int, np.integer)) or refresh < 1:
            raise ParameterError(f"refresh = {refresh!r} is out of range: an integer >= 1")
        self.local = LocalDiscretisation2D(params, grid, base, couple_modulus=couple_modulus,
                                           swelling_penalty=swelling_penalty)
        for name in ("grid", "values", "phi0", "chi", "phi_mean", "J_mean", "Fbar", "base",
                     "couple_modulus", "swelling_penalty", "law", "a"):
            setattr(self, name, getattr(self.local, name))
        self.refresh = int(refresh)
        self.linear_solver = check_linear_solver(linear_solver)
        self.factor_precision = check_factor_precision(factor_precision)
        self.preconditioner = check_preconditioner(preconditioner, self.shape, self.grid.ell)
        self._coarse: CoarseSmoothing | None = None
        n1, n2 = self.shape
        self._diagonal_modes = n1 % 3 == 0 and n2 % 3 == 0
        self._factors = {"step": _Factor(), "equilibrium": _Factor()}
        self._pattern: NewtonPattern | None = None
        self._current: str | None = None
        self._w: NDArray | None = None
        self._b: NDArray | None = None
        self.factorisations = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def settings(self) -> dict[str, Any]:
        """The scheme's own settings: ``swelling_penalty``, ``linear_solver``, ``factor_precision``,
        ``preconditioner``."""
        return {"swelling_penalty": float(self.swelling_penalty), "linear_solver": self.linear_solver,
                "factor_precision": self.factor_precision, "preconditioner": self.preconditioner}

    # ------------------------------------------------------------------ fields
    def fields(self, u1: NDArray, u2: NDArray) -> NodalFields:
        s = self.local.fields(u1, u2)
        return NodalFields(s.Jn, s.phi, s)

    def admissible(self, s: NodalFields) -> bool:
        return self.local.admissible(s.local)

    def project(self, a: NDArray) -> NDArray:
        """``a`` without the two period-3 diagonal modes (grids divisible by 3), which no nodal
        swelling has; the identity on other grids."""
        if not self._diagonal_modes:
            return a
        if np.iscomplexobj(a):
            return self.project(a.real) + 1j * self.project(a.imag)
        n1, n2 = self.shape
        a_hat = np.fft.fft2(a, axes=(-2, -1))
        a_hat[..., n1 // 3, n2 // 3] = 0.0
        a_hat[..., (2 * n1) // 3, (2 * n2) // 3] = 0.0
        return np.fft.ifft2(a_hat, axes=(-2, -1)).real

    def representable(self, J: NDArray) -> NDArray:
        """An initial swelling field band-limited to the wavenumbers below half of Nyquist on each
        axis (:data:`INITIAL_BAND`; the mean is kept). Near the Nyquist lines and the period-3
        diagonal modes the nodal swelling of a displacement is weakly seen or blind, and
        noise there has no mechanical equilibrium at ``c = 0``; the unstable band of
        ``dx <= 0.5`` lies far inside the kept modes."""
        n1, n2 = self.shape
        k1 = np.abs(np.fft.fftfreq(n1, 1.0 / n1))[:, None]
        k2 = np.abs(np.fft.fftfreq(n2, 1.0 / n2))[None, :]
        keep = (k1 < INITIAL_BAND * n1 / 2) & (k2 < INITIAL_BAND * n2 / 2)
        J_hat = np.fft.fft2(np.asarray(J, dtype=float))
        return np.fft.ifft2(np.where(keep, J_hat, 0.0)).real

    # ------------------------------------------------------------------ equations
    def darcy(self, u1: NDArray, u2: NDArray, p: NDArray) -> NDArray:
        return self.local.darcy(u1, u2, p)

    def free_energy(self, u1: NDArray, u2: NDArray) -> Any:
        return self.local.free_energy(u1, u2)

    def residual(self, w: NDArray, b: NDArray, c: float) -> NDArray:
        """:meth:`LocalDiscretisation2D.residual` with its swelling part's mean removed
        (:func:`_without_swelling_sum`); also marks ``(w, b)`` as the current Newton
        iterate (where a refreshed factorisation is made) and closes the count of the
        preconditioner applications of the previous GMRES solve."""
        self._finish_solve()
        self._w, self._b = np.array(w, dtype=float), np.array(b, dtype=float)
        return self._residual(w, b, c)

    def _residual(self, w: NDArray, b: NDArray, c: float) -> NDArray:
        return _without_swelling_sum(self.local.residual(w, b, c))

    def jvp(self, w: NDArray, v: NDArray, b: NDArray, c: float) -> NDArray:
        return _without_swelling_sum(self.local.jvp(w, v, b, c))

    def jvp_difference(self, w: NDArray, v: NDArray, b: NDArray, c: float, r0: NDArray,
                       weights: NDArray, w_norm: float | None = None) -> NDArray:
        return difference_product(lambda x: self._residual(x, b, c), w, v, r0, weights, w_norm)

    # ------------------------------------------------------------------ preconditioner
    def adapt_preconditioner(self, s: NodalFields) -> None:
        """Nothing to adapt: the factorisation is of the state's own Newton matrix."""

    def _finish_solve(self) -> None:
        if self._current is not None:
            slot = self._factors[self._current]
            if slot.count > 0:
                slot.last_iterations, slot.count = slot.count, 0
            self._current = None

    def _assemble(self, slot: _Factor, w: NDArray, b: NDArray, c: float) -> None:
        if self._pattern is None:
            self._pattern = NewtonPattern(self.local)
        slot.matrix = self.local.newton_matrix(w, b, c, gauge=True, derivative=ASSEMBLY_DERIVATIVE,
                                               pattern=self._pattern)
        slot.c_matrix = darcy_matrix(self.local, w, gauge=True, pattern=self._pattern)
        slot.w, slot.b, slot.c_assembled = np.array(w, dtype=float), np.array(b, dtype=float), float(c)

    def _factorise(self, slot: _Factor, c: float, *, analyse: bool = False) -> None:
        """Factorise the slot's matrix at ``c``: its assembly plus ``(c - c_assembled)`` times its
        coefficient of ``c`` (the residual is affine in ``c``; both have the pattern of
        :class:`~gelphase.twod.local.sparse.NewtonPattern`, so PARDISO keeps the analysis of the
        slot's first matrix, or makes a new one with ``analyse``)."""
        matrix = self._pattern.matrix(slot.matrix.data + (c - slot.c_assembled) * slot.c_matrix.data)
        if self.preconditioner == "coarse-smoothing":
            if self._coarse is None:
                self._coarse = CoarseSmoothing(self.local, self._pattern)
            matrix = self._coarse.reduce(matrix)
        if slot.lu is None:
            dtype = (_DTYPES[EQUILIBRIUM_PRECISION] if slot is self._factors["equilibrium"]
                     else _DTYPES[self.factor_precision])
            slot.lu = _FACTORISATIONS[self.linear_solver](dtype)
        slot.made = False
        analyses = slot.lu.analyses
        try:
            slot.lu.factorise(matrix, analyse=analyse)
        except np.linalg.LinAlgError as err:
            raise np.linalg.LinAlgError(f"the local Newton matrix is singular at c = {c!r} ({err})") from err
        if slot.lu.analyses != analyses:
            slot.analysis = (slot.w, slot.b, slot.c_assembled, float(c))
        slot.made = True
        slot.c = float(c)
        slot.last_iterations = 0
        self.factorisations += 1

    def precondition(self, x: NDArray, c: float) -> NDArray:
        """The sparse LU solve of the (reused) extended Newton matrix applied to ``x``."""
        name = "equilibrium" if c == 0.0 else "step"
        if self._current not in (None, name):
            self._finish_solve()
        self._current = name
        slot = self._factors[name]
        c_f = EQUILIBRIUM_SHIFT if c == 0.0 else float(c)
        refresh = EQUILIBRIUM_REFRESH if name == "equilibrium" else self.refresh
        if not slot.made or slot.last_iterations > refresh:
            if self._w is None:
                raise RuntimeError("LocalProblem2D.precondition before any residual: no Newton iterate")
            self._assemble(slot, self._w, self._b, c_f)
            self._factorise(slot, c_f)
        elif abs(c_f / slot.c - 1.0) > C_CHANGE:
            if REUSE_ASSEMBLY:
                self._factorise(slot, c_f)
            else:
                self._assemble(slot, self._w, self._b, c_f)
                self._factorise(slot, c_f)
        slot.count += 1
        n1, n2 = self.shape
        N = n1 * n2
        rhs = np.zeros(N_EXTENDED * N if self._coarse is None else self._coarse.size)
        rhs[:3 * N] = np.asarray(x, dtype=float).reshape(-1)
        for e, _ in GAUGE_ROWS:
            rhs[e * N] = 0.0
        y = slot.lu.solve(rhs)[:3 * N].reshape(3, n1, n2)
        return y - y.mean(axis=(1, 2), keepdims=True)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict[str, Any]:
        """Where the current factorisations were made (arrays), for a bit-identical resume."""
        self._finish_solve()
        state: dict[str, Any] = {"factorisations": np.int64(self.factorisations)}
        for name, slot in self._factors.items():
            state.update(slot.state(name))
        return state

    def restore_state(self, state: Mapping[str, Any]) -> None:
        """Rebuild the factorisations of :meth:`checkpoint_state` (the same factors: PARDISO's
        analysis is made again on the matrix it was made on first)."""
        for name, slot in self._factors.items():
            if f"{name}_made" not in state:
                raise ValueError(f"the checkpoint holds no local-scheme preconditioner state ({name})")
            if slot.lu is not None:
                slot.lu.close()
            slot.lu, slot.made, slot.analysis = None, False, None
            slot.matrix = slot.c_matrix = None
            if int(state[f"{name}_made"]):
                if f"{name}_aw" in state:
                    self._assemble(slot, np.asarray(state[f"{name}_aw"]), np.asarray(state[f"{name}_ab"]),
                                   float(state[f"{name}_aca"]))
                    self._factorise(slot, float(state[f"{name}_ac"]), analyse=True)
                self._assemble(slot, np.asarray(state[f"{name}_w"]), np.asarray(state[f"{name}_b"]),
                               float(state[f"{name}_ca"]))
                self._factorise(slot, float(state[f"{name}_c"]))
            slot.last_iterations = int(state[f"{name}_last"])
            slot.count = 0
        self._current = None
        self.factorisations = int(state["factorisations"])
