"""Benchmark of the cyclic block-banded LU (:mod:`gelphase.linalg`) against SciPy.

For each size n (block rows; b = 3 unknowns per point, block half-bandwidth p = 2, so
3n unknowns and scalar half-bandwidth 8) it times, in one process and on the same matrix:

* ``CyclicBlockBandedLU``: factorisation of a fresh object, ``refactor`` into existing
  storage, one solve, and four right-hand sides at once;
* ``scipy.sparse.linalg.splu`` (SuperLU, default COLAMD ordering) on the cyclic CSC matrix;
* LAPACK ``dgbtrf`` / ``dgbtrs`` (``scipy.linalg.lapack``) on the band part alone, i.e.
  without the periodic corners (a lower bound for any banded approach).

Times are the best over several rounds, each a burst of three calls, taken round-robin
over the sizes (the machine may be shared); conversions to the SciPy formats are not
timed. Ratios are SciPy time / gelphase time. The last column is
the factorisation time per unknown, constant under linear scaling. Residuals are
``max|A x - r| / (max_i sum_j |a_ij| * max|x|)``.

Matrices (``--matrix``):

``model``
    Newton matrix ``M - c J`` of the gel model (phi, smoothed stress, smoothed swelling)
    from :mod:`gelphase.discretisation`, at a droplet pattern, with ``c = --c``;
``synthetic``
    a self-contained look-alike: phi rows ``1 - c (D(x) d2 - d4)`` with a coefficient
    ``D(x)`` that changes sign, coupled to two algebraic Helmholtz rows
    ``c [(1 + 2a) u - a (u_{i-1} + u_{i+1}) - h phi]``;
``random``
    standard normal blocks (non-symmetric, indefinite, lots of pivoting).

    python benchmarks/bench_linalg.py                           # model matrix, n = 1e3..4e4
    python benchmarks/bench_linalg.py --matrix random --n 40000
    python benchmarks/bench_linalg.py --cases                   # all matrices at n = 4e4
    python benchmarks/bench_linalg.py --precision               # float32 against float64 factors

``--precision`` times ``refactor`` and one solve with float64 and with float32 factors
(``dtype=np.float32``; the solve takes and returns float64) on the model matrix, in one process
and interleaved, and reports the backward error of the float32 solve, its distance from the
float64 solution, and the refinement steps ``x += solve(r - A x)`` (the residual in float64, as
in the integrator's Newton iteration) until the backward error is that of float64.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import scipy
import scipy.linalg.lapack as lapack
import scipy.sparse.linalg as spla

import gelphase.linalg as gl

B, P = 3, 2
DEFAULT_N = (1000, 2000, 5000, 10000, 20000, 40000)


# --------------------------------------------------------------------------- matrices
def model_blocks(n: int, c: float, seed: int = 0) -> np.ndarray:
    """Newton matrix M - c J of the gel model (paper parameters, dx = 0.5, ell = 2)."""
    from gelphase import Parameters
    from gelphase.discretisation import BLOCK_HALF_BANDWIDTH, Discretisation
    from gelphase.grid import PeriodicGrid

    dx = 0.5
    disc = Discretisation(
        Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), PeriodicGrid(n * dx, dx)
    )
    rng = np.random.default_rng(seed)
    x = np.arange(n) * dx
    wavelength = 40.0  # a droplet pattern of the early coarsening stage
    phi = 0.4 + 0.3 * np.tanh(3.0 * np.sin(2 * np.pi * x / wavelength + rng.uniform(0, 6)))
    phi = np.clip(phi + 0.01 * rng.standard_normal(n), 0.05, 0.95)
    y = disc.consistent_state(phi)
    jac = disc.jacobian(y)
    b = disc.n_fields
    a = -c * jac
    a[:, BLOCK_HALF_BANDWIDTH, np.arange(b), np.arange(b)] += disc.mass_diagonal[:b]
    return a


def synthetic_blocks(n: int, c: float, seed: int = 0) -> np.ndarray:
    """Self-contained look-alike of the model's Newton matrix (b = 3, p = 2)."""
    rng = np.random.default_rng(seed)
    dx = 0.5
    x = np.arange(n) / n
    d2 = np.array([1.0, -2.0, 1.0]) / dx**2
    d4 = np.array([1.0, -4.0, 6.0, -4.0, 1.0]) / dx**4
    jac = np.zeros((n, 2 * P + 1, B, B))
    dcoef = 2.0 * np.sin(2 * np.pi * 50 * x) + 0.3 * rng.standard_normal(n)  # changes sign
    jac[:, 1:4, 0, 0] += dcoef[:, None] * d2
    jac[:, :, 0, 0] -= d4
    a = 16.0 * (1.0 + 0.2 * rng.random(n))  # ell^2 / dx^2
    for f in (1, 2):
        jac[:, 1:4, 0, f] += 0.05 * (1.0 + rng.random(n))[:, None] * d2
        jac[:, 2, f, f] = -(1.0 + 2.0 * a)
        jac[:, 1, f, f] = a
        jac[:, 3, f, f] = a
        jac[:, 2, f, 0] = 0.1 * (1.0 + rng.random(n))
    jac[:, 2, 2, 1] = 0.3
    blocks = -c * jac
    blocks[:, P, 0, 0] += 1.0
    return blocks


def random_blocks(n: int, c: float, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, 2 * P + 1, B, B))


MATRICES = {"model": model_blocks, "synthetic": synthetic_blocks, "random": random_blocks}


def band_storage(blocks: np.ndarray) -> tuple[np.ndarray, int, int]:
    """LAPACK band storage (for dgbtrf) of the non-periodic band part of the matrix."""
    n, w, b, _ = blocks.shape
    p = (w - 1) // 2
    kl = ku = p * b + b - 1
    N = n * b
    ab = np.zeros((2 * kl + ku + 1, N), order="F")
    i, d, r, q = np.meshgrid(np.arange(n), np.arange(w), np.arange(b), np.arange(b), indexing="ij")
    jb = i + d - p
    keep = (jb >= 0) & (jb < n)
    rows = (i * b + r)[keep]
    cols = (jb * b + q)[keep]
    ab[kl + ku + rows - cols, cols] = blocks[keep]
    return ab, kl, ku


# --------------------------------------------------------------------------- timing
def timed(func, burst: int = 3) -> float:
    """Best of a short burst of calls (the first one may find cold caches)."""
    best = np.inf
    for _ in range(burst):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def residual(A, x: np.ndarray, rhs: np.ndarray) -> float:
    anorm = abs(A).sum(axis=1).max()
    return float(np.abs(A @ x - rhs).max() / (anorm * np.abs(x).max()))


class Case:
    """One matrix with everything needed to time the solvers on it."""

    def __init__(self, blocks: np.ndarray, seed: int = 1) -> None:
        self.blocks = blocks
        N = blocks.shape[0] * blocks.shape[2]
        rng = np.random.default_rng(seed)
        self.rhs = rng.standard_normal(N)
        self.rhs4 = rng.standard_normal((N, 4))
        self.lu = gl.CyclicBlockBandedLU(blocks)  # also compiles / loads the kernels
        self.A = gl.to_sparse(blocks)
        self.Acsc = self.A.tocsc()
        self.slu = spla.splu(self.Acsc)
        self.ab, self.kl, self.ku = band_storage(blocks)
        self.lub, self.piv, _ = lapack.dgbtrf(self.ab.copy(order="F"), self.kl, self.ku)
        self.best: dict[str, float] = {}

    def _dgbtrf(self, burst: int = 3) -> float:
        best = np.inf
        for _ in range(burst):
            ab = self.ab.copy(order="F")
            t0 = time.perf_counter()
            lapack.dgbtrf(ab, self.kl, self.ku, overwrite_ab=1)
            best = min(best, time.perf_counter() - t0)
        return best

    def run_once(self, with_splu_factor: bool) -> None:
        t = {
            "factor": timed(lambda: gl.CyclicBlockBandedLU(self.blocks)),
            "refactor": timed(lambda: self.lu.refactor(self.blocks)),
            "solve": timed(lambda: self.lu.solve(self.rhs)),
            "solve4": timed(lambda: self.lu.solve(self.rhs4)),
            "splu_solve": timed(lambda: self.slu.solve(self.rhs)),
            "dgbtrf": self._dgbtrf(),
            "dgbtrs": timed(lambda: lapack.dgbtrs(self.lub, self.kl, self.ku, self.rhs, self.piv)),
        }
        if with_splu_factor:
            t["splu"] = timed(lambda: spla.splu(self.Acsc), burst=1)
        for k, v in t.items():
            self.best[k] = min(self.best.get(k, np.inf), v)

    def results(self) -> dict[str, float]:
        out = dict(self.best)
        out["res"] = residual(self.A, self.lu.solve(self.rhs), self.rhs)
        out["splu_res"] = residual(self.A, self.slu.solve(self.rhs), self.rhs)
        out["min_pivot"] = self.lu.min_pivot
        return out


def measure_all(cases: list[Case], repeats: int, splu_repeats: int) -> list[dict[str, float]]:
    """Best times over ``repeats`` rounds (bursts of 3 calls), round-robin over the cases.

    Interleaving spreads the repeats of every measurement over the whole run, so that a
    burst of load on a shared machine does not bias one size or one solver.
    """
    for rep in range(repeats):
        for case in cases:
            case.run_once(with_splu_factor=rep < splu_repeats)
    return [case.results() for case in cases]


# --------------------------------------------------------------------------- main
def header() -> str:
    return (
        f"# numpy {np.__version__}, scipy {scipy.__version__}, python {platform.python_version()}, "
        f"{platform.machine()}"
    )


def scaling_table(matrix: str, ns, c: float, repeats: int, splu_repeats: int) -> None:
    print(header())
    print(f"# matrix = {matrix}" + (f", c = {c:g}" if matrix != "random" else "")
          + f", b = {B}, p = {P}; times in ms, best of {repeats} rounds x 3 calls (splu "
          f"factorisation: {min(repeats, splu_repeats)} calls), interleaved")
    cols = ("n", "N", "factor", "refact", "solve", "solve4", "splu", "splu_s", "dgbtrf",
            "dgbtrs", "splu/f", "dgbtrf/f", "splu_s/s", "dgbtrs/s", "ns/unk", "resid", "splu_res")
    print(("{:>7}" + "{:>9}" * (len(cols) - 1)).format(*cols), flush=True)
    cases = [Case(MATRICES[matrix](n, c)) for n in ns]
    for n, r in zip(ns, measure_all(cases, repeats, splu_repeats)):
        N = n * B
        ms = {k: 1e3 * v for k, v in r.items()}
        print(
            ("{:>7d}{:>9d}" + "{:>9.2f}" * 8 + "{:>9.1f}{:>9.2f}{:>9.1f}{:>9.2f}{:>9.0f}{:>9.1e}{:>9.1e}").format(
                n, N, ms["factor"], ms["refactor"], ms["solve"], ms["solve4"], ms["splu"],
                ms["splu_solve"], ms["dgbtrf"], ms["dgbtrs"], r["splu"] / r["factor"],
                r["dgbtrf"] / r["factor"], r["splu_solve"] / r["solve"], r["dgbtrs"] / r["solve"],
                1e9 * r["factor"] / N, r["res"], r["splu_res"],
            )
        )


def cases_table(n: int, repeats: int, splu_repeats: int) -> None:
    print(header())
    print(f"# n = {n}, b = {B}, p = {P}; times in ms, best of {repeats} rounds x 3 calls (splu "
          f"factorisation: {min(repeats, splu_repeats)} calls), interleaved")
    cols = ("matrix", "c", "factor", "solve", "splu", "splu/f", "dgbtrf/f", "dgbtrs/s", "resid",
            "splu_res", "min_piv")
    print(("{:>10}" + "{:>9}" * (len(cols) - 1)).format(*cols), flush=True)
    specs = [(m, c) for m in ("model", "synthetic") for c in (1e-2, 1.0, 1e2, 1e4)] + [("random", 0.0)]
    cases = [Case(MATRICES[m](n, c)) for m, c in specs]
    for (matrix, c), r in zip(specs, measure_all(cases, repeats, splu_repeats)):
        print(
            ("{:>10}{:>9.0e}" + "{:>9.2f}" * 3 + "{:>9.1f}{:>9.2f}{:>9.2f}{:>9.1e}{:>9.1e}{:>9.1e}").format(
                matrix, c, 1e3 * r["factor"], 1e3 * r["solve"], 1e3 * r["splu"],
                r["splu"] / r["factor"], r["dgbtrf"] / r["factor"], r["dgbtrs"] / r["solve"],
                r["res"], r["splu_res"], r["min_pivot"],
            )
        )


def precision_table(ns, c: float, repeats: int) -> None:
    print(header())
    print(f"# matrix = model, c = {c:g}, b = {B}, p = {P}; times in ms, best of {repeats} rounds x 3 "
          "calls, interleaved; f64 = float64 factors, f32 = float32 factors (float64 solve vectors)")
    cols = ("n", "N", "ref f64", "ref f32", "ratio", "sol f64", "sol f32", "ratio", "MB f64",
            "MB f32", "res f32", "dx f32", "refine")
    print(("{:>7}" + "{:>9}" * (len(cols) - 1)).format(*cols), flush=True)
    rows = []
    for n in ns:
        blocks = model_blocks(n, c)
        rhs = np.random.default_rng(1).standard_normal(n * B)
        lus = {dt: gl.CyclicBlockBandedLU(blocks, dtype=dt) for dt in ("float64", "float32")}
        rows.append((n, blocks, rhs, lus))
    best: dict[tuple, float] = {}
    for _ in range(repeats):
        for n, blocks, rhs, lus in rows:
            for dt, lu in lus.items():
                for what, fn in (("refactor", lambda: lu.refactor(blocks)), ("solve", lambda: lu.solve(rhs))):
                    key = (n, dt, what)
                    best[key] = min(best.get(key, np.inf), timed(fn))
    for n, blocks, rhs, lus in rows:
        A = gl.to_sparse(blocks)
        x64 = lus["float64"].solve(rhs)
        x = lus["float32"].solve(rhs)
        res32 = residual(A, x, rhs)
        dx = np.abs(x - x64).max() / np.abs(x64).max()
        target = max(2.0 * residual(A, x64, rhs), 1e-15)
        steps = 0
        while residual(A, x, rhs) > target and steps < 20:
            x += lus["float32"].solve(rhs - A @ x)
            steps += 1
        b = {k: 1e3 * v for k, v in best.items() if k[0] == n}
        print(("{:>7d}{:>9d}" + "{:>9.2f}{:>9.2f}{:>9.2f}" * 2 + "{:>9.1f}{:>9.1f}{:>9.1e}{:>9.1e}{:>9d}").format(
            n, n * B, b[(n, "float64", "refactor")], b[(n, "float32", "refactor")],
            b[(n, "float64", "refactor")] / b[(n, "float32", "refactor")],
            b[(n, "float64", "solve")], b[(n, "float32", "solve")],
            b[(n, "float64", "solve")] / b[(n, "float32", "solve")],
            lus["float64"].nbytes / 1e6, lus["float32"].nbytes / 1e6, res32, dx, steps,
        ))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--matrix", choices=tuple(MATRICES), default="model")
    ap.add_argument("--c", type=float, default=100.0, help="Newton coefficient c = h / alpha")
    ap.add_argument("--n", type=int, nargs="+", default=list(DEFAULT_N), help="block rows (grid points)")
    ap.add_argument("--repeats", type=int, default=7, help="rounds over all cases")
    ap.add_argument("--splu-repeats", type=int, default=5, help="repeats of the (slow) splu factorisation")
    ap.add_argument("--cases", action="store_true", help="all matrices and several c at one n")
    ap.add_argument("--precision", action="store_true", help="float32 against float64 factors")
    args = ap.parse_args(argv)
    if args.precision:
        precision_table(args.n, args.c, args.repeats)
    elif args.cases:
        cases_table(max(args.n), args.repeats, args.splu_repeats)
    else:
        scaling_table(args.matrix, args.n, args.c, args.repeats, args.splu_repeats)


if __name__ == "__main__":
    main()
