"""The local (P1) 2D scheme: exact discrete structure, linearisation, sparse Newton matrix.

Each check is independent of the code it checks: the mechanics against complex-step derivatives
of the discrete energy, conservation and dissipation identities at random states, discrete
growth rates (from Jacobian-vector products of the residual) against the continuous dispersion
relation of ``gelphase.twod.stability``, the coloured sparse Newton matrix against dense
complex-step Jacobians, and its LU solve against a dense least-squares Newton correction.
"""

from __future__ import annotations

import numpy as np
import pytest

from gelphase.parameters import ParameterError
from gelphase.twod import stability as st2
from gelphase.twod.grid import ReferenceGrid
from gelphase.twod.local import REACH, LocalDiscretisation2D, TriangleMesh, colour_period
from gelphase.twod.local.modes import growth_rate, mode_wavevector
from gelphase.twod.local.scheme import COMPLEX_STEP, N_EXTENDED, PENALTY_MARGIN_POWER

LAWS = [{"rheology": "neo-hookean"}, {"rheology": "gent", "Jm": 20.0}]
BASES = ["isotropic", "confined"]
H = COMPLEX_STEP


def _disc(law, base, *, ell=1.3, eta=0.7, shape=(12, 10), L=(9.0, 7.0), chi=2.5, phi0=0.9,
          beta=0.0):
    params = dict(phi_mean=0.4, chi=chi, G=0.05, K=0.03, ell=ell, phi0=phi0, **law)
    grid = ReferenceGrid(L[0], L[1], shape[0], shape[1], ell=ell)
    return LocalDiscretisation2D(params, grid, base, couple_modulus=eta, swelling_penalty=beta)


def _random_state(disc, seed=0, amp=0.05):
    rng = np.random.default_rng(seed)
    u1, u2 = (amp * rng.standard_normal(disc.shape) for _ in range(2))
    p = 0.1 * rng.standard_normal(disc.shape)
    return np.stack((u1, u2, p)), rng


def _params(disc):
    return {k: v for k, v in disc.values.items() if not (isinstance(v, float) and np.isnan(v))}


# ---------------------------------------------------------------------- mesh operators
def test_p1_stiffness_is_the_five_point_laplacian_and_the_kernel_is_its_helmholtz_inverse():
    grid = ReferenceGrid(9.0, 7.0, 12, 10, ell=1.3)
    m = TriangleMesh(grid)
    rng = np.random.default_rng(0)
    v, w = rng.standard_normal((2,) + grid.shape)
    g1, g2 = m.gradient(v)
    stiffness = m.gradient_adjoint(m.triangle_area * g1, m.triangle_area * g2)
    np.testing.assert_allclose(-stiffness / m.node_area, m.laplacian(v), atol=1e-12)
    # adjoints are transposes
    a1, a2 = rng.standard_normal((2, 2) + grid.shape)
    assert np.sum(a1 * g1 + a2 * g2) == pytest.approx(np.sum(m.gradient_adjoint(a1, a2) * v), rel=1e-13)
    t = rng.standard_normal((2,) + grid.shape)
    assert np.sum(t * m.vertex_mean(v)) == pytest.approx(np.sum(m.vertex_mean_adjoint(t) * v), rel=1e-13)
    # the kernel: inverse of the local Helmholtz operator, symmetric, mean preserving
    np.testing.assert_allclose(m.helmholtz(m.smooth(v)), v, atol=1e-12)
    assert np.sum(w * m.smooth(v)) == pytest.approx(np.sum(v * m.smooth(w)), rel=1e-13)
    assert np.mean(m.smooth(v)) == pytest.approx(np.mean(v), abs=1e-14)
    # the P1 gradient of a linear function is exact on every triangle
    X1, X2 = grid.coordinates()
    d1, d2 = m.gradient(0.3 * X1 - 0.7 * X2 + 0 * X1)  # periodic only away from the wrap
    inner = np.s_[:, :-1, :-1]
    np.testing.assert_allclose(d1[inner], 0.3, atol=1e-12)
    np.testing.assert_allclose(d2[inner], -0.7, atol=1e-12)


# ---------------------------------------------------------------------- 1. mechanics = gradient
@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("eta, beta", [(0.0, 0.0), (0.7, 0.0), (0.7, 2.0)])
@pytest.mark.parametrize("ell", [0.0, 1.0])
def test_mechanics_is_the_gradient_of_the_discrete_energy(law, base, eta, beta, ell):
    r"""A_i r_u . v = d/de [Psi_h - sum_i A_i p_i J_i](u + e v) (complex step), every term of the
    energy active (the swelling penalty with beta > 0)."""
    disc = _disc(law, base, eta=eta, ell=ell, beta=beta)
    w, rng = _random_state(disc, seed=1)
    u1, u2, p = w
    v1, v2 = rng.standard_normal((2,) + disc.shape)
    A = disc.mesh.node_area
    r = disc.mechanics(u1, u2, p)
    analytic = A * np.sum(r[0] * v1 + r[1] * v2)
    z1, z2 = u1 + 1j * H * v1, u2 + 1j * H * v2
    lagrangian = disc.free_energy(z1, z2) - A * np.sum(p * disc.fields(z1, z2).Jn)
    assert lagrangian.imag / H == pytest.approx(analytic, rel=1e-12)
    # and the energy gradient alone
    G = disc.energy_gradient(u1, u2)
    assert disc.free_energy(z1, z2).imag / H == pytest.approx(np.sum(G[0] * v1 + G[1] * v2), rel=1e-12)
    terms = disc.energy_terms(u1, u2)
    off = {"rotation": eta == 0, "penalty": beta == 0}
    assert all(abs(x) > 0 for k, x in terms.items() if not off.get(k, False))
    assert all(x == 0 for k, x in terms.items() if off.get(k, False))


# ---------------------------------------------------------------------- 2. exact discrete properties
@pytest.mark.parametrize("base", BASES)
def test_volume_and_network_mass_are_exact_for_any_displacement(base):
    disc = _disc(LAWS[1], base)
    g, m = disc.grid, disc.mesh
    for seed in range(3):
        w, _ = _random_state(disc, seed=seed, amp=0.1)
        s = disc.fields(w[0], w[1])
        assert np.ptp(s.Jn) > 0.2 and np.ptp(s.J) > 0.5
        volume = disc.J_mean * g.L1 * g.L2
        assert m.triangle_area * np.sum(s.J) == pytest.approx(volume, rel=1e-13)
        assert m.node_area * np.sum(s.Jn) == pytest.approx(volume, rel=1e-13)
        assert m.node_area * np.sum(s.phi * s.Jn) == pytest.approx(disc.phi0 * g.L1 * g.L2, rel=1e-13)
        darcy = disc.darcy(*w)
        assert abs(np.sum(darcy)) <= 1e-13 * np.sum(np.abs(darcy))


@pytest.mark.parametrize("base", BASES)
def test_dissipation_identity(base):
    """sum_i A_i p_i Darcy_i = -sum_T |T| m_T grad p . A_T grad p < 0 (discrete integration by
    parts; the P1 stiffness in the deformed metric is symmetric)."""
    disc = _disc(LAWS[1], base)
    w, _ = _random_state(disc, seed=2, amp=0.1)
    rate = disc.mesh.node_area * np.sum(w[2] * disc.darcy(*w))
    dissipation = disc.dissipation(*w)
    assert dissipation > 0
    assert rate == pytest.approx(-dissipation, rel=1e-13)


def test_energy_rate_at_mechanical_equilibrium_is_the_pressure_work():
    """At a solution of a BDF step (Newton with the sparse matrix, quadratic convergence), the
    mechanics holds, so along any displacement rate dPsi_h/dt = sum_i A_i p_i dJ_i/dt: with
    dJ/dt = Darcy this is -dissipation <= 0."""
    disc = _disc(LAWS[1], "confined", shape=(8, 8), L=(6.0, 5.0))
    rng = np.random.default_rng(4)
    b = disc.J_mean * (1.0 + 0.05 * rng.standard_normal(disc.shape))
    b += disc.J_mean - b.mean()
    c = 0.5
    w = np.zeros((3,) + disc.shape)
    norms = []
    for _ in range(8):
        r = disc.residual(w, b, c)
        norms.append(np.max(np.abs(r)))
        if norms[-1] < 1e-12:
            break
        w = w + disc.newton_correction(w, b, c)
    assert norms[-1] < 1e-12
    # quadratic convergence (exact Jacobian): measured 0.26, 8.2e-3, 5.9e-5, 2.9e-9, 1.3e-14
    assert all(b < 10.0 * a * a for a, b in zip(norms[1:-1], norms[2:-1]))
    u1, u2, p = w
    v1, v2 = rng.standard_normal((2,) + disc.shape)
    z1, z2 = u1 + 1j * H * v1, u2 + 1j * H * v2
    energy_rate = disc.free_energy(z1, z2).imag / H
    work = disc.mesh.node_area * np.sum(p * disc.fields(z1, z2).Jn.imag / H)
    assert energy_rate == pytest.approx(work, rel=1e-10, abs=1e-12 * np.abs(work))
    assert np.ptp(disc.fields(u1, u2).Jn) > 0.2


# ---------------------------------------------------------------------- 3. linear stability
MODES = [(1, 0), (0, 1), (2, 0), (1, 1), (2, -1), (1, -1)]


@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("beta", [0.0, 1.0])
def test_discrete_growth_rates_converge_at_second_order(law, base, beta):
    """Growth rates of grid modes of the linearised semi-discrete DAE at fixed reference
    wavevectors (axes and oblique) on h = L/8, L/16, L/32 against the continuous dispersion
    relation with the same couple modulus: observed order > 1.8 on both refinements, with and
    without the swelling penalty (a consistent O(h^2) term)."""
    eta = 0.7
    L = (20.0, 16.0)
    discs = [_disc(law, base, eta=eta, shape=(n, n), L=L, beta=beta) for n in (8, 16, 32)]
    exact, finest = [], []
    for mode in MODES:
        K1, K2 = mode_wavevector(discs[0], *mode)
        exact.append(float(st2.growth_rate_wavevector(K1, K2, _params(discs[0]), base=base, couple_modulus=eta)))
        errors = [abs(growth_rate(d, *mode) - exact[-1]) for d in discs]
        orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert np.all(orders > 1.8), (mode, errors, orders)
        finest.append(errors[-1])
    if beta == 0.0:
        assert max(finest) < 0.1 * max(np.abs(exact))  # h = L/32: measured up to 0.08
    else:  # second order, but with a large constant: up to 0.66 of the largest rate measured
        assert 0.1 * max(np.abs(exact)) < max(finest) < 0.7 * max(np.abs(exact))


def test_rotation_asymmetry_of_the_mesh_is_second_order():
    """Isotropic square cell: the mesh is symmetric under X1 <-> X2 (mode (1, 0) and (0, 1) grow
    alike) but not under a 90-degree rotation; the growth rates of (1, 1) and (1, -1) differ
    by O(h^2)."""
    diffs = []
    for n in (8, 16, 32):
        d = _disc(LAWS[1], "isotropic", shape=(n, n), L=(16.0, 16.0))
        assert growth_rate(d, 1, 0) == pytest.approx(growth_rate(d, 0, 1), rel=1e-12)
        diffs.append(abs(growth_rate(d, 1, 1) - growth_rate(d, 1, -1)))
    orders = np.log2(np.array(diffs[:-1]) / np.array(diffs[1:]))
    assert diffs[0] > 0 and np.all(orders > 1.8), (diffs, orders)


# ---------------------------------------------------------------------- 4. the sparse Newton matrix
def _dense(fun, x0, n):
    out = []
    for k in range(n):
        v = np.zeros(n)
        v[k] = 1.0
        out.append(fun(x0 + (1j * H) * v.reshape(x0.shape)).imag.ravel() / H)
    return np.array(out).T


@pytest.mark.parametrize("law, base, ell, eta", [(LAWS[1], "confined", 1.3, 0.7),
                                                 (LAWS[0], "isotropic", 0.0, 0.0)])
def test_sparse_newton_matrix_equals_the_dense_linearisation(law, base, ell, eta):
    """The coloured complex-step matrix (grid 16 x 14: several probes per colour along each
    axis) equals the dense complex-step Jacobian of the extended system entry by entry; the
    extended system at the FFT-smoothed auxiliaries reproduces the residual; its gauged LU solve
    gives the Newton correction of the original system (dense least squares, up to the gauge)."""
    disc = _disc(law, base, ell=ell, eta=eta, shape=(16, 14), L=(12.0, 9.0))
    assert colour_period(16) < 16 and colour_period(14) < 14
    w, rng = _random_state(disc, seed=3)
    b = disc.fields(w[0], w[1]).Jn * (1.0 + 0.01 * rng.standard_normal(disc.shape))
    b += disc.J_mean - b.mean()
    c = 0.8
    Wx = disc.extend(w)
    R = disc.extended_residual(Wx, b, c)
    r = disc.residual(w, b, c)
    assert np.max(np.abs(R[:3] - r)) <= 1e-13 * np.max(np.abs(r))
    assert np.max(np.abs(R[3:])) <= 1e-13 * max(1.0, np.max(np.abs(Wx[3:])))
    N = disc.grid.size
    bc = b.astype(complex)
    dense = _dense(lambda x: disc.extended_residual(x, bc, c), Wx, N_EXTENDED * N)
    M = disc.newton_matrix(w, b, c, gauge=False)
    assert np.max(np.abs(M.toarray() - dense)) <= 1e-12 * np.max(np.abs(dense))
    # the Newton correction of the original (non-extended) system
    D = _dense(lambda x: disc.residual(x, bc, c), w, 3 * N)
    dw = disc.newton_correction(w, b, c)
    assert np.max(np.abs(D @ dw.ravel() + r.ravel())) <= 1e-11 * np.max(np.abs(r))
    ref = np.linalg.lstsq(D, -r.ravel(), rcond=None)[0].reshape(dw.shape)
    gauge = lambda a: a - a.mean(axis=(1, 2), keepdims=True)  # noqa: E731
    assert np.max(np.abs(gauge(dw) - gauge(ref))) <= 1e-10 * np.max(np.abs(ref))
    assert np.allclose(dw[:, 0, 0], 0.0)


def test_sparse_newton_matrix_has_bounded_nonzeros_per_row():
    """Nonzeros per row (and the number of residual evaluations of the assembly) do not grow
    with the grid: 8 x 8, 16 x 16 and 32 x 32 give the same counts."""
    counts = []
    for n in (8, 16, 32):
        disc = _disc(LAWS[1], "confined", shape=(n, n), L=(0.6 * n, 0.5 * n))
        w, _ = _random_state(disc, seed=5)
        M = disc.newton_matrix(w, disc.fields(w[0], w[1]).Jn, 0.8, gauge=False)
        per_row = np.diff(M.indptr).reshape(N_EXTENDED, -1)
        counts.append((per_row.max(axis=1).tolist(), per_row.sum() / per_row.size))
        assert colour_period(n) == 8
    # the largest count per equation is the same on every grid (the mean varies by entries that
    # happen to vanish at the state)
    assert counts[0][0] == counts[1][0] == counts[2][0], counts
    assert max(counts[0][0]) <= N_EXTENDED * (2 * REACH + 1) ** 2
    assert max(counts[0][0]) == 101 and all(m < 37 for _, m in counts)


# ---------------------------------------------------------------------- 5. bad input
def test_bad_input_gets_clear_messages():
    grid = ReferenceGrid(8.0, 8.0, 8, 8, ell=1.0)
    ok = dict(phi_mean=0.4, chi=2.5, G=0.05, K=0.05, ell=1.0)
    with pytest.raises(ParameterError, match=r"G = 0.0 is out of range for a 2D run: it must be > 0"):
        LocalDiscretisation2D({**ok, "G": 0.0}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"stress = 'paper' is not available in two dimensions"):
        LocalDiscretisation2D({**ok, "stress": "paper"}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"flux = 'B' is not available in two dimensions"):
        LocalDiscretisation2D({**ok, "flux": "B"}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"base = 'sheared' is not a known base state"):
        LocalDiscretisation2D(ok, grid, "sheared")
    for bad in (-1, float("nan"), "soft", [1.0, 2.0]):
        with pytest.raises(ParameterError, match=r"couple_modulus = .* is out of range: it must be a finite number >= 0"):
            LocalDiscretisation2D(ok, grid, "isotropic", couple_modulus=bad)
    with pytest.raises(ParameterError, match=r"grid ell = 1.0 differs from the parameters' ell = 2.0"):
        LocalDiscretisation2D({**ok, "ell": 2.0}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"grid = \(8, 8\) is not a ReferenceGrid"):
        LocalDiscretisation2D(ok, (8, 8), "isotropic")
    with pytest.raises(ParameterError, match=r"chi = .*: a 2D run takes one value per parameter"):
        LocalDiscretisation2D({**ok, "chi": [2.5, 3.0]}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"not admissible for rheology = 'gent'"):
        LocalDiscretisation2D({**ok, "rheology": "gent", "Jm": 1.0}, grid, "confined")
    disc = LocalDiscretisation2D(ok, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"w has shape \(2, 8, 8\): expected \(3, 8, 8\) on this grid"):
        disc.residual(np.zeros((2, 8, 8)), np.ones((8, 8)), 1.0)
    with pytest.raises(ParameterError, match=r"b has shape \(8, 9\): expected \(8, 8\) on this grid"):
        disc.residual(np.zeros((3, 8, 8)), np.ones((8, 9)), 1.0)
    with pytest.raises(ParameterError, match=r"W has shape \(3, 8, 8\): expected \(9, 8, 8\)"):
        disc.extended_residual(np.zeros((3, 8, 8)), np.ones((8, 8)), 1.0)
    with pytest.raises(ParameterError, match=r"u1 has dtype <U1: expected numbers"):
        disc.free_energy(np.full((8, 8), "a"), np.zeros((8, 8)))


def test_null_directions_of_the_newton_matrix():
    """On a 12 x 12 grid (divisible by 2 and 3): the gauges (uniform u1, u2 and p) are the only
    null directions of a BDF Newton matrix (c > 0), at the homogeneous state and at a random one.
    At c = 0 the homogeneous state has five more, the pressure on the modes that the linearised
    nodal swelling does not see: the Nyquist modes (pi, 0), (0, pi), (pi, pi) and the two
    modes of period three along the mesh diagonal, (2 pi/3, 2 pi/3) and (4 pi/3, 4 pi/3); at a
    random state the last two remain (docs/model2d.md section 11)."""
    disc = _disc(LAWS[0], "isotropic", shape=(12, 12), L=(6.0, 6.0))
    N = disc.grid.size
    b = np.full(disc.shape, disc.J_mean, dtype=complex)
    homogeneous = np.zeros((3,) + disc.shape)
    random_state, _ = _random_state(disc, seed=6)
    for w, c, nulls in [(homogeneous, 1.0, 3), (homogeneous, 0.0, 8), (random_state, 0.0, 5),
                        (random_state, 1.0, 3)]:
        D = _dense(lambda x: disc.residual(x, b, c), w, 3 * N)
        sv = np.linalg.svd(D, compute_uv=False)
        assert np.sum(sv < 1e-12 * sv[0]) == nulls, (c, sv[-10:])
        assert sv[-nulls - 1] > 1e-6 * sv[0]


def test_nodal_swelling_misses_the_period_three_diagonal_modes():
    """The vertex mean of p = cos(2 pi (i + j)/3) vanishes on every triangle, so on a grid
    divisible by 3 that pressure does not act on the mechanics at any state, and the nodal
    swelling J_i(u) has no Fourier component on the modes (N1/3, N2/3), (2N1/3, 2N2/3) for any
    displacement (the adjoint statement)."""
    disc = _disc(LAWS[1], "confined", shape=(12, 9), L=(6.0, 5.0))
    w, _ = _random_state(disc, seed=7, amp=0.1)
    i, j = np.meshgrid(np.arange(12), np.arange(9), indexing="ij")
    mode = np.cos(2 * np.pi * (i / 3 + j / 3) + 0.4)
    assert np.max(np.abs(disc.mesh.vertex_mean(mode))) < 1e-14
    base = disc.mechanics(*w)
    shifted = disc.mechanics(w[0], w[1], w[2] + mode)
    assert np.max(np.abs(shifted - base)) <= 1e-14 * np.max(np.abs(base))
    J_hat = np.fft.fft2(disc.fields(w[0], w[1]).Jn)
    assert np.abs(J_hat[4, 3]) < 1e-13 * np.abs(J_hat).sum() and np.abs(J_hat[8, 6]) < 1e-13 * np.abs(J_hat).sum()
    assert np.abs(J_hat[4, 0]) > 1e-3 * np.abs(J_hat).sum() / J_hat.size


@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("ell, eta", [(0.0, 0.0), (1.3, 0.7)])
def test_nonlinear_energy_and_dissipation_converge_to_the_spectral_scheme(law, base, ell, eta):
    """At a smooth, strongly deformed state (every term of the energy nonlinear) Psi_h and the
    Darcy dissipation of the local scheme approach those of the pseudo-spectral scheme (exact
    to round-off on such fields) at second order."""
    from gelphase.twod.discretisation import Discretisation2D

    L = (9.0, 7.0)
    params = dict(phi_mean=0.4, chi=2.5, G=0.05, K=0.03, ell=ell, phi0=0.9, **law)
    de, dd, ref = [], [], None
    for n in (8, 16, 32):
        grid = ReferenceGrid(L[0], L[1], n, n, ell=ell)
        X1, X2 = grid.coordinates()
        k1, k2 = 2 * np.pi / L[0], 2 * np.pi / L[1]
        u1 = 0.3 * np.sin(k1 * X1 + 0.3) * np.cos(k2 * X2) + 0.2 * np.cos(k2 * X2 + 1.0)
        u2 = 0.25 * np.cos(k1 * X1 - k2 * X2) + 0.1 * np.sin(k1 * X1)
        p = np.cos(k1 * X1 + 2 * k2 * X2) + 0.5 * np.sin(k2 * X2)
        local = LocalDiscretisation2D(params, grid, base, couple_modulus=eta)
        spectral = Discretisation2D(params, grid, base, couple_modulus=eta)
        de.append(local.free_energy(u1, u2) - spectral.free_energy(u1, u2))
        dd.append(-local.mesh.node_area * np.sum(p * local.darcy(u1, u2, p))
                  + grid.cell_area * np.sum(p * spectral.darcy(u1, u2, p)))
        ref = (spectral.free_energy(u1, u2), grid.cell_area * np.sum(p * spectral.darcy(u1, u2, p)))
    # relative tolerances at h = L/32 (|K| h up to 0.4 for the pressure): measured up to 1.4e-3, 1.2e-2
    for diff, scale, tol in ((de, ref[0], 2e-3), (dd, ref[1], 2e-2)):
        orders = np.log2(np.abs(np.array(diff[:-1]) / np.array(diff[1:])))
        assert np.all(orders > 1.7) and orders[-1] > 1.9, (diff, orders)
        assert abs(diff[-1]) < tol * abs(scale)


def test_singular_newton_system_is_reported():
    """c = 0 at the homogeneous state (Nyquist pressure modes undetermined): a clear error, not a
    correction of size 1e13."""
    disc = _disc(LAWS[0], "isotropic", shape=(8, 8), L=(4.0, 4.0))
    b = np.full(disc.shape, disc.J_mean)
    b[0, 0] += 0.01
    b += disc.J_mean - b.mean()
    with pytest.raises(np.linalg.LinAlgError, match=r"the Newton matrix is singular at c = 0.0.*use c > 0"):
        disc.newton_correction(np.zeros((3, 8, 8)), b, 0.0)
    assert np.all(np.isfinite(disc.newton_correction(np.zeros((3, 8, 8)), b, 0.5)))


# ---------------------------------------------------------------------- the swelling penalty
@pytest.mark.parametrize("base", BASES)
def test_swelling_penalty_holds_the_alternating_triangle_mode(base):
    """u1 = eps (-1)^i changes the triangle swellings, J_T = mu2 (mu1 - 2 eps (-1)^i / h1), but
    not the nodal ones: the penalty is then exactly beta N h1 h2 * 2 eps^2 mu2^2 / h1^2."""
    beta, eps = 2.0, 1e-3
    disc = _disc(LAWS[0], base, beta=beta)
    n1, n2 = disc.shape
    h1, h2 = disc.grid.spacing
    mu1, mu2 = disc.Fbar
    u1 = eps * (-1.0) ** np.arange(n1)[:, None] * np.ones((n1, n2))
    s = disc.fields(u1, 0 * u1)
    np.testing.assert_allclose(s.Jn, mu1 * mu2, rtol=1e-14)
    penalty = disc.energy_terms(u1, 0 * u1)["penalty"]
    assert penalty == pytest.approx(beta * n1 * n2 * h1 * h2 * 2 * eps ** 2 * mu2 ** 2 / h1 ** 2, rel=1e-12)


def test_swelling_penalty_is_weighted_by_the_margin_to_the_dry_limit():
    """Away from the homogeneous state each triangle's term carries the weight
    ((J_mean - phi0) / (Jv_T - phi0))^q, Jv_T the mean of the nodal swellings at its vertices:
    the penalty of a displacement that compresses part of the cell towards the dry limit,
    recomputed here from the triangle and nodal swellings alone."""
    beta = 2.0
    disc = _disc(LAWS[0], "isotropic", beta=beta, shape=(12, 12), L=(9.0, 9.0))
    X1, X2 = disc.grid.coordinates()
    u1 = 0.5 * np.sin(2 * np.pi * X1 / 9.0) + 0.02 * (-1.0) ** np.arange(12)[:, None]
    u2 = 0.3 * np.cos(2 * np.pi * X2 / 9.0)
    s = disc.fields(u1, u2)
    # vertex means by hand: lower triangle (i, j), (i+1, j), (i+1, j+1); upper (i, j), (i+1, j+1), (i, j+1)
    Jn = s.Jn
    up1 = np.roll(Jn, -1, axis=0)
    Jv = np.stack([(Jn + up1 + np.roll(up1, -1, axis=1)) / 3.0,
                   (Jn + np.roll(up1, -1, axis=1) + np.roll(Jn, -1, axis=1)) / 3.0])
    weight = ((disc.J_mean - disc.phi0) / (Jv - disc.phi0)) ** PENALTY_MARGIN_POWER
    assert weight.max() > 2.0 and weight.min() < 0.7  # the state is far from homogeneous
    h1, h2 = disc.grid.spacing
    expected = 0.5 * beta * 0.5 * h1 * h2 * np.sum(weight * (s.J - Jv) ** 2)
    assert disc.energy_terms(u1, u2)["penalty"] == pytest.approx(expected, rel=1e-12)


def test_swelling_penalty_is_second_order_for_smooth_fields():
    """For a smooth displacement the triangle swellings differ from the vertex means of the nodal
    ones by O(h) (a P1 gradient is the derivative at an edge midpoint, not at the centroid), so
    the penalty is a consistent O(h^2) change of the energy: it falls like h^2 under refinement."""
    values = []
    for n in (8, 16, 32):
        disc = _disc(LAWS[0], "isotropic", beta=1.0, shape=(n, n), L=(8.0, 8.0))
        X1, X2 = disc.grid.coordinates()
        u1 = 0.3 * np.sin(2 * np.pi * X1 / 8.0) * np.cos(2 * np.pi * X2 / 8.0)
        u2 = 0.2 * np.cos(2 * np.pi * (X1 + X2) / 8.0)
        values.append(disc.energy_terms(u1, u2)["penalty"])
    orders = np.log2(np.array(values[:-1]) / np.array(values[1:]))
    assert np.all(orders > 1.8), orders


def test_swelling_penalty_must_be_a_number_at_least_zero():
    with pytest.raises(ParameterError, match=r"swelling_penalty = -1\.0 is out of range: it must be a finite number >= 0"):
        _disc(LAWS[0], "isotropic", beta=-1.0)


def test_darcy_matrix_is_the_coefficient_of_c():
    """The residual is affine in c: the Newton matrix at c' is the one at c plus (c' - c) times
    darcy_matrix, entry by entry (gauged and not), on a grid with several probes per colour."""
    from gelphase.twod.local.sparse import darcy_matrix

    disc = _disc(LAWS[1], "confined", ell=1.3, eta=0.7, shape=(16, 14), L=(12.0, 9.0))
    w, _ = _random_state(disc, seed=4)
    b = disc.fields(w[0], w[1]).Jn
    for gauge in (True, False):
        M1 = disc.newton_matrix(w, b, 0.3, gauge=gauge)
        M2 = disc.newton_matrix(w, b, 2.5, gauge=gauge)
        D = darcy_matrix(disc, w, gauge=gauge)
        assert abs(D).max() > 0.1 * abs(M2 - M1).max() / 2.2
        assert abs(M1 + 2.2 * D - M2).max() <= 1e-12 * abs(M2).max()


def test_difference_quotient_assembly_is_the_newton_matrix_to_1e_7():
    """The preconditioner's assembly by difference quotients of the real residual: every entry
    within 1e-6 of its row's largest (measured 9e-8 on a separated 64 x 64 state), those where
    the derivative is exactly zero below 1e-7 of it, and a bad choice is named."""
    from gelphase.twod.local.sparse import newton_matrix

    disc = _disc(LAWS[1], "confined", ell=1.3, eta=0.7, shape=(16, 14), L=(12.0, 9.0))
    w, _ = _random_state(disc, seed=4)
    b = disc.fields(w[0], w[1]).Jn
    exact = disc.newton_matrix(w, b, 0.7)
    approx = disc.newton_matrix(w, b, 0.7, derivative="difference")
    scale = abs(exact).max(axis=1).toarray()
    assert abs(exact - approx).multiply(1.0 / scale).max() < 1e-6
    assert abs(exact - approx).max() > 0.0  # not the complex step again
    pattern = exact.copy()
    pattern.data[:] = 1.0
    outside = abs(approx) - abs(approx).multiply(pattern)  # where the derivative is exactly 0
    assert outside.multiply(1.0 / scale).max() < 1e-7
    with pytest.raises(ValueError, match=r"derivative = 'central': choose one of \('complex-step', 'difference'\)"):
        newton_matrix(disc, w, b, 0.7, derivative="central")


@pytest.mark.parametrize("law, base, ell, eta", [(LAWS[1], "confined", 1.3, 0.7),
                                                 (LAWS[0], "isotropic", 0.0, 0.0),
                                                 (LAWS[0], "isotropic", 2.0, 0.7)])
def test_newton_pattern_holds_every_matrix_of_the_scheme(law, base, ell, eta):
    """The fixed pattern (stencils measured on a small copy; 24 x 20 grid here, so a copy of
    16 x 16) holds the gauged Newton matrix of any state: assembled in it, both derivatives and the
    Darcy coefficient equal the plain assembly entry by entry, and the homogeneous state, whose
    matrix has fewer nonzeros, has the same pattern as a random one."""
    from gelphase.twod.local.sparse import NewtonPattern, darcy_matrix, newton_matrix

    disc = _disc(law, base, ell=ell, eta=eta, shape=(24, 20), L=(15.0, 12.0), beta=0.1)
    pattern = NewtonPattern(disc)
    w, rng = _random_state(disc, seed=7)
    b = disc.fields(w[0], w[1]).Jn * (1.0 + 0.01 * rng.standard_normal(disc.shape))
    for derivative in ("complex-step", "difference"):
        plain = newton_matrix(disc, w, b, 0.7, derivative=derivative)
        fixed = newton_matrix(disc, w, b, 0.7, derivative=derivative, pattern=pattern)
        assert fixed.nnz == pattern.nnz >= plain.nnz
        assert abs(plain - fixed).max() == 0.0
    assert abs(darcy_matrix(disc, w) - darcy_matrix(disc, w, pattern=pattern)).max() == 0.0
    zero = np.zeros_like(w)
    Jz = disc.fields(zero[0], zero[1]).Jn
    plain = newton_matrix(disc, zero, Jz, 0.7, derivative="difference")
    fixed = newton_matrix(disc, zero, Jz, 0.7, derivative="difference", pattern=pattern)
    assert plain.nnz < pattern.nnz and abs(plain - fixed).max() == 0.0
    np.testing.assert_array_equal(fixed.indices, pattern.indices)
    with pytest.raises(ValueError, match=r"the pattern is of the gauged matrix \(gauge=True\)"):
        newton_matrix(disc, w, b, 0.7, gauge=False, pattern=pattern)
    other = _disc(law, base, ell=ell, eta=eta, shape=(16, 16), L=(10.0, 10.0))
    with pytest.raises(ValueError, match=r"NewtonPattern of a \(24, 20\) grid used on a \(16, 16\) grid"):
        pattern.assemble(other, np.zeros((3, 16, 16)), np.ones((16, 16)), 0.7)
