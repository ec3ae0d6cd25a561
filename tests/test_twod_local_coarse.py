"""The coarse-smoothing preconditioner of the local 2D scheme (gelphase.twod.local.coarse): its
algebra (the two-level Schur complement it stands for, exact at ell = 0), the kernel constant,
runs that equal those of the extended preconditioner to the Newton tolerance, and its errors."""

import numpy as np
import pytest
import scipy.sparse as sp

from gelphase.parameters import ParameterError
from gelphase.twod import Simulation2D, simulate
from gelphase.twod.grid import ReferenceGrid
from gelphase.twod.local.coarse import CoarseSmoothing, high_wavenumber_kernel
from gelphase.twod.local.problem import LocalProblem2D
from gelphase.twod.local.scheme import LocalDiscretisation2D
from gelphase.twod.local.sparse import GAUGE_ROWS, NewtonPattern

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)
CELL = dict(L=(4.0, 4.0), dx=0.5)


def _state(disc, seed=3):
    n1, n2 = disc.shape
    rng = np.random.default_rng(seed)
    w = np.empty((3, n1, n2))
    w[0] = 0.02 * rng.standard_normal((n1, n2))
    w[1] = 0.02 * rng.standard_normal((n1, n2))
    w[2] = 0.1 * rng.standard_normal((n1, n2))
    return w, disc.fields(w[0], w[1]).Jn


@pytest.mark.parametrize("ell, shape", [(0.0, (8, 8)), (1.3, (8, 8)), (2.0, (12, 8))])
def test_high_wavenumber_kernel_is_the_mean_over_the_modes_the_coarse_grid_misses(ell, shape):
    """The mean of 1/(1 + ell^2 |k|_h^2) over the full 2D FFT grid, restricted to the modes with
    index >= N_a/4 along either axis, by brute force."""
    n1, n2 = shape
    grid = ReferenceGrid(0.5 * n1, 0.5 * n2, n1, n2, ell=ell)
    disc = LocalDiscretisation2D(PARAMS | {"ell": ell}, grid, "isotropic")
    m1 = np.fft.fftfreq(n1, 1.0 / n1)[:, None]
    m2 = np.fft.fftfreq(n2, 1.0 / n2)[None, :]
    k2 = 4 * np.sin(np.pi * m1 / n1) ** 2 / 0.25 + 4 * np.sin(np.pi * m2 / n2) ** 2 / 0.25
    high = (np.abs(m1) >= n1 / 4) | (np.abs(m2) >= n2 / 4)
    expected = np.mean((1.0 / (1.0 + ell * ell * k2))[np.broadcast_to(high, k2.shape)])
    assert high_wavenumber_kernel(disc.mesh) == pytest.approx(expected, rel=1e-13)
    if ell == 0.0:
        assert expected == 1.0
    else:
        assert expected < 1.0 / (1.0 + ell * ell * 4.0 / 0.25 * 0.5)  # every missed mode has |k|_h^2 >= 2/h^2


def test_at_ell_zero_the_reduction_is_the_exact_newton_matrix_of_the_residual():
    """ell = 0: the Helmholtz operators are the identity and eliminating the auxiliary fields
    is exact, so K (3N unknowns, no coarse grid) applied to v is the residual's Jacobian-vector
    product, on every row but the gauge rows (which pin du1 = du2 = dp = 0 at node 0)."""
    grid = ReferenceGrid(4.5, 4.0, 9, 8, ell=0.0)  # an odd size: no coarse grid is needed
    prob = LocalProblem2D(PARAMS | {"ell": 0.0}, grid, "isotropic", preconditioner="coarse-smoothing")
    disc = prob.local
    w, b = _state(disc)
    pattern = NewtonPattern(disc)
    K = CoarseSmoothing(disc, pattern).reduce(
        disc.newton_matrix(w, b, 0.7, gauge=True, derivative="complex-step", pattern=pattern))
    N = 72
    assert K.shape == (3 * N, 3 * N)
    rng = np.random.default_rng(4)
    v = rng.standard_normal((3, 9, 8))
    exact = disc.jvp(w, v, b, 0.7).ravel()
    got = K @ v.ravel()
    rows = np.ones(3 * N, dtype=bool)
    rows[[e * N for e, _ in GAUGE_ROWS]] = False
    np.testing.assert_allclose(got[rows], exact[rows], rtol=0, atol=1e-11 * np.abs(exact).max())
    assert np.abs(exact[rows]).max() > 1.0


def test_eliminating_the_coarse_unknowns_gives_the_two_level_schur_complement():
    """K's Schur complement on (u1, u2, p) is M_xx - M_xa [P (R M_aa P)^-1 R + Mt_aa^-1] M_ax,
    with Mt_aa the auxiliary block with H replaced by I / sigma: computed densely here from the
    blocks of the extended matrix (module docstring)."""
    grid = ReferenceGrid(4.0, 4.0, 8, 8, ell=2.0)
    disc = LocalDiscretisation2D(PARAMS, grid, "isotropic")
    w, b = _state(disc)
    pattern = NewtonPattern(disc)
    M = disc.newton_matrix(w, b, 3.0, gauge=True, derivative="complex-step", pattern=pattern).toarray()
    red = CoarseSmoothing(disc, pattern)
    K = red.reduce(sp.csr_matrix(M)).toarray()
    N = 64
    x, a = slice(0, 3 * N), slice(3 * N, 9 * N)
    Kxx, Kxc, Kcx, Kcc = K[:3 * N, :3 * N], K[:3 * N, 3 * N:], K[3 * N:, :3 * N], K[3 * N:, 3 * N:]
    schur = Kxx - Kxc @ np.linalg.solve(Kcc, Kcx)
    # the same from its definition, with an independently built bilinear interpolation
    P1 = np.zeros((8, 4))
    for i in range(8):
        P1[i, (i // 2) % 4] += 1.0 if i % 2 == 0 else 0.5
        if i % 2:
            P1[i, (i // 2 + 1) % 4] += 0.5
    P = np.kron(np.eye(6), np.kron(P1, P1))
    R = P.T / 4
    Maa = M[a, a]
    Mt = Maa.copy()
    for f in range(6):
        Mt[f * N:(f + 1) * N, f * N:(f + 1) * N] = np.eye(N) / red.sigma
    approx_inverse = P @ np.linalg.solve(R @ Maa @ P, R) + np.linalg.inv(Mt)
    expected = M[x, x] - M[x, a] @ approx_inverse @ M[a, x]
    np.testing.assert_allclose(schur, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    # and it approximates the exact elimination's non-local term, which it is not
    exact = M[x, a] @ np.linalg.solve(Maa, M[a, x])
    approx = M[x, a] @ approx_inverse @ M[a, x]
    error = np.linalg.norm(approx - exact) / np.linalg.norm(exact)
    assert 0.01 < error < 0.5, error


@pytest.mark.parametrize("ell", [2.0, 0.0])
def test_coarse_smoothing_gives_the_run_of_the_extended_preconditioner(ell):
    """Both only precondition GMRES on the same Newton systems: the runs agree to the Newton
    tolerance, with about the same steps and GMRES iterations (the reduced matrix preconditions
    as well as the extended one)."""
    kw = dict(**CELL, times=[0.0, 10.0, 40.0], seed=2, noise=1e-2, scheme="local", progress=False,
              rtol=1e-6, atol=1e-8)
    # at ell = 0 a softer network, so that the 4 x 4 cell is unstable
    params = PARAMS | ({"ell": ell} if ell else {"ell": 0.0, "G": 0.01, "K": 0.01})
    runs = {}
    for preconditioner in ("extended", "coarse-smoothing"):
        sim = Simulation2D(params, preconditioner=preconditioner, **kw)
        runs[preconditioner] = sim.run()
        assert (sim.disc._coarse is None) == (preconditioner == "extended")
    a, b = runs["extended"], runs["coarse-smoothing"]
    assert a.attrs["preconditioner"] == "extended" and b.attrs["preconditioner"] == "coarse-smoothing"
    assert np.ptp(a.phi.values[-1]) > 2 * np.ptp(a.phi.values[0])  # the perturbation grew
    np.testing.assert_allclose(b.phi.values, a.phi.values, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.free_energy.values, a.free_energy.values, rtol=1e-8)
    assert abs(b.attrs["stats_steps"] - a.attrs["stats_steps"]) <= 0.05 * a.attrs["stats_steps"]
    per_newton = {k: r.attrs["stats_krylov_iterations"] / r.attrs["stats_newton_iterations"]
                  for k, r in runs.items()}
    assert per_newton["coarse-smoothing"] <= 1.3 * per_newton["extended"], per_newton


def test_the_coarse_smoothing_is_the_default_and_needs_no_coarse_grid_at_ell_zero():
    sim = Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local")
    assert sim.disc.preconditioner == "coarse-smoothing"
    assert sim.scheme_settings["preconditioner"] == "coarse-smoothing"
    odd0 = ReferenceGrid(4.5, 4.0, 9, 8, ell=0.0)
    assert LocalProblem2D(PARAMS | {"ell": 0.0}, odd0, "isotropic").preconditioner == "coarse-smoothing"


def test_preconditioner_bad_input():
    with pytest.raises(ParameterError, match=r"^preconditioner = 'multigrid' is not a preconditioner "
                                             r"of the local scheme: choose one of \('coarse-smoothing', "
                                             r"'extended'\)$"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local", preconditioner="multigrid")
    with pytest.raises(ParameterError, match=r"^preconditioner = 'coarse-smoothing' needs grid sizes "
                                             r"divisible by 2 \(ell = 2 > 0\): the grid has 9 x 8 points; use "
                                             r"preconditioner = 'extended'$"):
        LocalProblem2D(PARAMS, ReferenceGrid(4.5, 4.0, 9, 8, ell=2.0), "isotropic",
                       preconditioner="coarse-smoothing")
    with pytest.raises(ParameterError, match=r"^preconditioner = 'extended' is a setting of the local scheme"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, preconditioner="extended")


def test_a_run_recorded_without_the_setting_is_rebuilt_with_the_extended_preconditioner():
    """Runs made before the setting existed used the extended matrix: their configurations rebuild
    (resume) with it, so that they continue bit for bit."""
    sim = Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local")
    config = sim.config()
    assert config["preconditioner"] == "coarse-smoothing"
    del config["preconditioner"]
    assert Simulation2D.from_config(config).disc.preconditioner == "extended"
    config["preconditioner"] = "coarse-smoothing"
    assert Simulation2D.from_config(config).disc.preconditioner == "coarse-smoothing"


def test_simulate_takes_the_setting():
    ds = simulate(PARAMS, **CELL, times=[0.0, 1.0], scheme="local", preconditioner="extended",
                  progress=False)
    assert ds.attrs["preconditioner"] == "extended"
