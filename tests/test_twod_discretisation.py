"""The 2D discretisation and solver: exact discrete structure, linearisation, reduction to 1D.

Each check is independent of the code it checks: the stress against complex-step derivatives of
the discrete energy, the Fourier mode matrix against Jacobian-vector products of the residual,
discrete growth rates against the closed forms of ``gelphase.twod.stability``, a 2D run against
the 1D solver, conservation laws, the dissipation identity and the rotation symmetry.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

import gelphase
from gelphase.parameters import ParameterError
from gelphase.twod import stability as st2
from gelphase.twod.discretisation import Discretisation2D
from gelphase.twod.grid import ReferenceGrid, grid_from_spacing, grid_scale_fraction
from gelphase.twod.integrator import KrylovNDF, consistent_state, initial_state

LAWS = [{"rheology": "neo-hookean"}, {"rheology": "gent", "Jm": 20.0}]
BASES = ["isotropic", "confined"]


def _disc(law, base, *, ell=1.3, eta=0.7, shape=(12, 10), L=(9.0, 7.0), chi=2.5, phi0=0.9):
    params = dict(phi_mean=0.4, chi=chi, G=0.05, K=0.03, ell=ell, phi0=phi0, **law)
    grid = ReferenceGrid(L[0], L[1], shape[0], shape[1], ell=ell)
    return Discretisation2D(params, grid, base, couple_modulus=eta)


def _state(disc, w0=None, seed=0):
    """A consistent state of the cell from a noisy swelling."""
    rng = np.random.default_rng(seed)
    J = disc.J_mean * (1.0 + 0.05 * rng.standard_normal(disc.shape))
    J += disc.J_mean - J.mean()
    return consistent_state(disc, J, w0)


@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("eta", [0.0, 0.7])
def test_stress_is_the_gradient_of_the_discrete_energy(law, base, eta):
    disc = _disc(law, base, eta=eta)
    g = disc.grid
    rng = np.random.default_rng(1)
    u1, u2 = (0.05 * rng.standard_normal(g.shape) for _ in range(2))
    v1, v2 = (rng.standard_normal(g.shape) for _ in range(2))
    S = disc.stress(u1, u2)
    analytic = g.cell_area * np.sum(-g.divergence(S[0], S[1]) * v1 - g.divergence(S[2], S[3]) * v2)
    h = 1e-30
    complex_step = np.sum(disc.energy_density(u1 + 1j * h * v1, u2 + 1j * h * v2)).imag / h * g.cell_area
    assert complex_step == pytest.approx(analytic, rel=1e-12)


@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
@pytest.mark.parametrize("base", BASES)
def test_mode_matrix_is_the_linearisation_of_the_residual(law, base):
    """The Fourier-space Newton matrix (the preconditioner) equals the Jacobian-vector products
    of the residual at the homogeneous state, mode by mode, to round-off."""
    disc = _disc(law, base)
    g = disc.grid
    w0 = np.zeros((3,) + g.shape)
    b = np.full(g.shape, disc.J_mean)
    c = 0.7
    N = disc.mode_matrix(c)
    rng = np.random.default_rng(2)
    keep = ~disc._blind
    for comp in range(3):
        v = np.zeros((3,) + g.shape)
        v[comp] = rng.standard_normal(g.shape)
        Av = np.fft.rfft2(disc.jvp(w0, v, b, c), axes=(1, 2))
        predicted = np.einsum("...ij,j...->i...", N, np.fft.rfft2(v, axes=(1, 2)))
        assert np.max(np.abs((predicted - Av)[:, keep])) <= 1e-13 * np.max(np.abs(Av))


@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
def test_difference_quotient_product_has_the_error_of_its_step(law):
    """The step's Jacobian-vector product (one-sided difference quotient) agrees with the exact
    complex-step one to O(sqrt(eps)) relative, and its error shrinks with the step (a product
    that ignored part of ``v`` or used the wrong residual would miss by O(1))."""
    from gelphase.twod.integrator import _weights

    disc = _disc(law, "confined", eta=0.7)
    w = _state(disc)
    rng = np.random.default_rng(3)
    b = disc.project(disc.fields(w[0], w[1]).J) * (1.0 + 1e-3 * rng.standard_normal(disc.shape))
    c = 0.9
    weights = _weights(disc)
    r0 = disc.residual(w, b, c)
    v = rng.standard_normal((3,) + disc.shape) / weights
    exact = disc.jvp(w, v, b, c)
    approx = disc.jvp_difference(w, v, b, c, r0, weights)
    err = np.linalg.norm(approx - exact) / np.linalg.norm(exact)
    assert 1e-12 < err < 1e-6
    assert np.array_equal(disc.jvp_difference(w, 0 * v, b, c, r0, weights), 0 * r0)


def test_step_products_give_the_same_run():
    """A run with difference-quotient products equals the complex-step run to far below the
    integration tolerance (Newton converges to the same step solutions), with the same steps."""
    params = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
    grid = ReferenceGrid(8.0, 8.0, 16, 16, ell=1.0)
    disc = Discretisation2D(params, grid, "isotropic")
    X1, X2 = grid.coordinates()
    k = 2 * np.pi / 8.0
    J0 = disc.J_mean * (1 + 0.01 * (np.cos(2 * k * X1 + 0.4) + 0.7 * np.cos(k * (X1 + 2 * X2) + 1.1)))
    J0 += disc.J_mean - J0.mean()
    ia, (za,) = _run(disc, J0, [40.0], rtol=1e-5, atol=1e-7, jacobian_product="difference")
    ib, (zb,) = _run(disc, J0, [40.0], rtol=1e-5, atol=1e-7, jacobian_product="complex-step")
    assert np.ptp(za[..., 0]) > 3 * np.ptp(J0)  # the pattern has grown
    assert np.max(np.abs(za[..., 0] - zb[..., 0])) <= 1e-7 * np.ptp(za[..., 0])
    assert ia.stats.steps == ib.stats.steps
    with pytest.raises(ValueError, match="jacobian_product = 'exact' is not one of 'difference', 'complex-step'"):
        KrylovNDF(disc, 0.0, za, jacobian_product="exact")


def _discrete_growth_rates(disc, m1, m2):
    """Growth rate of the Fourier mode (m1, m2) of the discrete linearised DAE: ``det N(c) = 0``
    at ``c = 1/s`` (``N`` is affine in ``c``)."""
    N0 = disc.mode_matrix(0.0)[m1, m2]
    N1 = disc.mode_matrix(1.0)[m1, m2]
    d0 = np.linalg.det(N0)
    d1 = np.linalg.det(N1)
    c_star = -d0 / (d1 - d0)
    return (1.0 / c_star).real


@pytest.mark.parametrize("law", LAWS, ids=["nh", "gent"])
@pytest.mark.parametrize("base", BASES)
def test_discrete_growth_rates_equal_the_2d_dispersion_relation(law, base):
    """Several |K| and directions (axes and oblique): the discrete growth rate of every resolved
    grid mode equals the continuous one exactly (a pseudo-spectral scheme has no
    discretisation error on a single Fourier mode: the order of convergence is infinite)."""
    eta = 0.7
    disc = _disc(law, base, eta=eta, shape=(24, 20), L=(30.0, 25.0))
    params = {k: v for k, v in disc.values.items() if not (isinstance(v, float) and np.isnan(v))}
    ops = disc.grid.operators("real")
    for m1, m2 in [(1, 0), (3, 0), (0, 2), (0, 5), (2, 1), (5, 3), (23, 4), (1, 7)]:
        K1 = float(np.broadcast_to(ops["K1"], ops["E"].shape)[m1, m2])
        K2 = float(np.broadcast_to(ops["K2"], ops["E"].shape)[m1, m2])
        s_discrete = _discrete_growth_rates(disc, m1, m2)
        s_exact = float(st2.growth_rate_wavevector(K1, K2, params, base=base, couple_modulus=eta))
        assert s_discrete == pytest.approx(s_exact, rel=1e-10, abs=1e-14), (m1, m2)


def test_couple_modulus_changes_only_gent_oblique_growth_rates_in_the_stability_analysis():
    p = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.03, ell=1.3, rheology="gent", Jm=20.0)
    K1, K2 = 0.8, 0.5
    for base in BASES:
        nh = {**p, "rheology": "neo-hookean"}
        nh.pop("Jm")
        a = st2.growth_rate_wavevector(K1, K2, nh, base=base)
        b = st2.growth_rate_wavevector(K1, K2, nh, base=base, couple_modulus=3.0)
        assert b == pytest.approx(a, rel=1e-13)
        axis = st2.growth_rate_wavevector(K1, 0.0, p, base=base, couple_modulus=3.0)
        assert axis == pytest.approx(st2.growth_rate_wavevector(K1, 0.0, p, base=base), rel=1e-13)
    oblique = [st2.growth_rate_wavevector(K1, K2, p, base="confined", couple_modulus=eta)
               for eta in (0.0, 3.0)]
    assert abs(oblique[1] - oblique[0]) > 1e-6 * abs(oblique[0])
    with pytest.raises(ParameterError, match="couple_modulus = -1 is out of range"):
        st2.growth_rate_wavevector(K1, K2, p, base="confined", couple_modulus=-1)


def test_rotation_gradient_leaves_neo_hookean_growth_rates_unchanged():
    """The couple-stress term penalises lab rotations only, perpendicular to the lab wavevector:
    every neo-Hookean growth rate is the same with and without it (both bases, oblique K)."""
    for base in BASES:
        a = _disc(LAWS[0], base, eta=0.0, shape=(16, 16), L=(20.0, 20.0))
        b = _disc(LAWS[0], base, eta=5.0, shape=(16, 16), L=(20.0, 20.0))
        for m in [(1, 1), (3, 2), (2, 5)]:
            assert _discrete_growth_rates(a, *m) == pytest.approx(_discrete_growth_rates(b, *m), rel=1e-12)


@pytest.mark.parametrize("base", BASES)
def test_volume_and_network_mass_are_exact_for_any_displacement(base):
    disc = _disc(LAWS[0], base)
    g = disc.grid
    rng = np.random.default_rng(3)
    u1, u2 = (0.1 * rng.standard_normal(g.shape) for _ in range(2))
    s = disc.fields(u1, u2)
    assert np.ptp(s.J) > 0.5
    # the discrete null Lagrangian: sum det(Fbar + Du) = N det Fbar
    assert np.sum(s.J) * g.cell_area == pytest.approx(disc.J_mean * g.L1 * g.L2, rel=1e-14)
    assert np.sum(s.phi * s.J) * g.cell_area == pytest.approx(disc.phi0 * g.L1 * g.L2, rel=1e-14)
    p = rng.standard_normal(g.shape)
    assert abs(np.sum(disc.darcy(u1, u2, p))) <= 1e-12 * np.sum(np.abs(disc.darcy(u1, u2, p)))


@pytest.mark.parametrize("base", BASES)
def test_dissipation_identity(base):
    """sum p J' = -sum Dp . (1 - phi) J C^-1 Dp <= 0 (discrete integration by parts)."""
    disc = _disc(LAWS[1], base)
    g = disc.grid
    w = _state(disc)
    s = disc.fields(w[0], w[1])
    p = w[2]
    rate = np.sum(p * disc.darcy(w[0], w[1], p))
    p1, p2 = g.gradient(p)
    J = s.J
    A11 = (s.F22 ** 2 + s.F12 ** 2) / J
    A12 = -(s.F22 * s.F21 + s.F12 * s.F11) / J
    A22 = (s.F21 ** 2 + s.F11 ** 2) / J
    quad = np.sum((1 - s.phi) * (p1 * (A11 * p1 + A12 * p2) + p2 * (A12 * p1 + A22 * p2)))
    assert quad > 0
    assert rate == pytest.approx(-quad, rel=1e-12)


@pytest.mark.parametrize("base", BASES)
def test_consistent_state_is_in_equilibrium_with_the_given_swelling(base):
    disc = _disc(LAWS[0], base)
    rng = np.random.default_rng(4)
    J = disc.J_mean * (1 + 0.05 * rng.standard_normal(disc.shape))
    J += disc.J_mean - J.mean()
    w = consistent_state(disc, J)
    r = disc.residual(w, disc.project(J), 0.0)
    assert np.max(np.abs(r[0])) <= 1e-12 * disc.J_mean
    assert np.max(np.abs(r[1:])) <= 1e-9
    assert abs(w[0].mean()) < 1e-12 and abs(w[1].mean()) < 1e-12  # the translation gauge


def _run(disc, J0, t_out, **options):
    integ = KrylovNDF(disc, 0.0, initial_state(disc, J0), **options)
    return integ, [integ.advance(t) for t in t_out]


def test_run_dissipates_conserves_and_stays_in_equilibrium():
    params = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)
    grid = ReferenceGrid(12.0, 12.0, 24, 24, ell=2.0)
    disc = Discretisation2D(params, grid, "isotropic")
    rng = np.random.default_rng(0)
    phi = 0.4 + 1e-3 * rng.standard_normal(grid.shape)
    J0 = disc.phi0 / phi
    J0 += disc.J_mean - J0.mean()
    times = [1.0, 10.0, 30.0, 60.0, 90.0]
    integ, states = _run(disc, J0, times, rtol=1e-5, atol=1e-7)
    energies = []
    for z in states:
        w = np.moveaxis(z[..., 1:], -1, 0)
        s = disc.fields(w[0], w[1])
        energies.append(disc.free_energy(w[0], w[1]))
        r = disc.residual(w, z[..., 0], 0.0)
        assert np.max(np.abs(r[1:])) <= 1e-9  # mechanical equilibrium at every output
        assert np.sum(s.J) * grid.cell_area == pytest.approx(disc.J_mean * 144.0, rel=1e-14)
    assert np.all(np.diff(energies) < 0)
    assert np.ptp(1.0 / np.moveaxis(states[-1], -1, 0)[0]) > 0.01  # the mixture has separated


def test_checkpoint_restore_is_bit_identical():
    params = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
    grid = ReferenceGrid(8.0, 8.0, 16, 16, ell=1.0)
    disc = Discretisation2D(params, grid, "confined")
    rng = np.random.default_rng(5)
    J0 = disc.J_mean * (1 + 1e-3 * rng.standard_normal(grid.shape))
    J0 += disc.J_mean - J0.mean()
    integ, _ = _run(disc, J0, [5.0], rtol=1e-6, atol=1e-8)
    state = integ.checkpoint_state()
    twin = KrylovNDF.restore(disc, state, rtol=1e-6, atol=1e-8)
    a = integ.advance(40.0)
    b = twin.advance(40.0)
    assert np.array_equal(a, b)
    assert integ.stats.steps == twin.stats.steps


def test_rotated_initial_state_gives_the_rotated_run():
    """On a square isotropic cell the scheme commutes with a 90-degree rotation (with the
    default NDF orders up to 5; this check once found the two runs parting like exp(t) with
    them, which no longer reproduces: 9e-11 relative, 3e-11 with NDF2)."""
    params = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
    grid = ReferenceGrid(8.0, 8.0, 16, 16, ell=1.0)
    disc = Discretisation2D(params, grid, "isotropic")
    X1, X2 = grid.coordinates()
    k = 2 * np.pi / 8.0
    J0 = disc.J_mean * (1 + 0.01 * (np.cos(2 * k * X1 + 0.4) + 0.7 * np.cos(k * (X1 + 2 * X2) + 1.1)
                                    + 0.5 * np.sin(k * X2)))
    J0 += disc.J_mean - J0.mean()
    _, (za,) = _run(disc, J0, [40.0], rtol=1e-7, atol=1e-9)
    _, (zb,) = _run(disc, np.rot90(J0), [40.0], rtol=1e-7, atol=1e-9)
    Ja, Jb = za[..., 0], zb[..., 0]
    assert np.ptp(Ja) > 3 * np.ptp(J0)  # the pattern has grown
    assert np.max(np.abs(np.rot90(Ja) - Jb)) <= 1e-6 * np.ptp(Ja)


# ---------------------------------------------------------------------- reduction to 1D
_RED = dict(phi_mean=0.4, chi=2.5, G=0.05, K=0.05, ell=1.0, phi0=1.0)


def _reference_profile(J_bar, L1):
    A1, A2 = 0.08 * J_bar, 0.03 * J_bar
    J = lambda X: J_bar + A1 * np.cos(2 * np.pi * X / L1) + A2 * np.cos(4 * np.pi * X / L1)  # noqa: E731
    x = lambda X: (J_bar * X + A1 * L1 / (2 * np.pi) * np.sin(2 * np.pi * X / L1)  # noqa: E731
                   + A2 * L1 / (4 * np.pi) * np.sin(4 * np.pi * X / L1))
    return J, x


def _one_d_on_reference_grid(dx, T, L1, X_out):
    J_bar = _RED["phi0"] / _RED["phi_mean"]
    J_ref, x_of_X = _reference_profile(J_bar, L1)
    L = J_bar * L1
    n = int(round(L / dx))
    x = np.arange(n) * dx
    X = np.array([brentq(lambda X, xi=xi: x_of_X(X) - xi, -L1, 2 * L1) for xi in x])
    phi = _RED["phi0"] / J_ref(X)
    phi += _RED["phi_mean"] - phi.mean()  # round-off of the mapped mean
    p = gelphase.Parameters(**_RED, stress="variational", flux="A")
    ds = gelphase.simulate(p, L=L, dx=dx, times=[T], initial=phi, rtol=1e-9, atol=1e-11)
    phiT = ds.phi.isel(time=-1).values
    # the reference coordinate of each lab point: X = int_0^x phi / phi0 (spectral integral);
    # the even initial profile keeps x = 0 and X = 0 together in both gauges
    q = phiT / _RED["phi0"]
    qh = np.fft.rfft(q - q.mean())
    k = 2 * np.pi * np.fft.rfftfreq(n, dx)
    ih = np.zeros_like(qh)
    ih[1:] = qh[1:] / (1j * k[1:])
    integral = np.fft.irfft(ih, n)
    Xg = q.mean() * x + integral - integral[0]
    Jg = _RED["phi0"] / phiT
    spline = CubicSpline(np.append(Xg, Xg[0] + L1), np.append(Jg, Jg[0]), bc_type="periodic")
    return spline(X_out)


def test_confined_x2_independent_run_reduces_to_the_1d_model():
    """docs/model2d.md section 4, discretely: a confined 2D run with X2-independent swelling is
    the 1D run (variational stress, flux A) of the same profile mapped to the lab frame. The
    2D scheme is spectral, so the difference is the 1D scheme's error and falls as dx^2."""
    T, L1 = 30.0, 10.0
    J_bar = _RED["phi0"] / _RED["phi_mean"]
    grid = ReferenceGrid(L1, 4.0, 32, 8, ell=_RED["ell"])
    disc = Discretisation2D({**_RED, "stress": "variational"}, grid, "confined")
    J_ref, _ = _reference_profile(J_bar, L1)
    X1, _ = grid.coordinates()
    integ, (z,) = _run(disc, J_ref(X1), [T], rtol=1e-9, atol=1e-11)
    J2 = z[..., 0]
    assert np.max(np.abs(J2 - J2[:, :1])) == 0.0  # stays X2-independent
    assert np.max(np.abs(z[..., 2] - z[0, 0, 2])) <= 1e-12  # no shear: u2 uniform
    change = np.max(np.abs(J2[:, 0] - J_ref(grid.X)))
    assert change > 0.05 * np.ptp(J2)  # the profile has evolved
    errors = [np.max(np.abs(_one_d_on_reference_grid(dx, T, L1, grid.X) - J2[:, 0]))
              for dx in (0.5, 0.25, 0.125)]
    assert errors[-1] < 1e-5
    assert change > 1e3 * errors[-1]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.8) & (orders < 2.2)), orders


# ---------------------------------------------------------------------- bad input
def test_bad_input_is_rejected_with_clear_messages():
    grid = ReferenceGrid(8.0, 8.0, 16, 16, ell=1.0)
    good = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
    with pytest.raises(ParameterError, match=r"G = 0.0 is out of range for a 2D run: it must be > 0"):
        Discretisation2D({**good, "G": 0.0}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"stress = 'paper' is not available in two dimensions"):
        Discretisation2D({**good, "stress": "paper"}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"flux = 'B' is not available in two dimensions"):
        Discretisation2D({**good, "flux": "B"}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"base = 'sheared' is not a known base state"):
        Discretisation2D(good, grid, "sheared")
    with pytest.raises(ParameterError, match=r"couple_modulus = -1 is out of range: it must be a finite number >= 0"):
        Discretisation2D(good, grid, "isotropic", couple_modulus=-1)
    with pytest.raises(ParameterError, match=r"grid ell = 1.0 differs from the parameters' ell = 2.0"):
        Discretisation2D({**good, "ell": 2.0}, grid, "isotropic")
    with pytest.raises(ParameterError, match=r"L1 = -8 is out of range: it must be a finite length > 0"):
        ReferenceGrid(-8, 8.0, 16, 16)
    with pytest.raises(ParameterError, match=r"N2 = 4 is out of range: it must be an integer >= 8"):
        ReferenceGrid(8.0, 8.0, 16, 4)
    with pytest.raises(ParameterError, match=r"N1 = 16.5 is not an integer"):
        ReferenceGrid(8.0, 8.0, 16.5, 16)
    assert grid_from_spacing((10.0, 6.0), 0.5, 1.0).shape == (20, 12)


def test_couple_modulus_reaches_the_run_and_its_files(tmp_path):
    from gelphase.twod import simulate

    params = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
    ds = simulate(params, L=(4.0, 4.0), dx=0.5, times=[0.0, 1.0], couple_modulus=0.25,
                  output=tmp_path / "run.nc", progress=False)
    assert ds.attrs["couple_modulus"] == 0.25
    with pytest.raises(ParameterError, match="couple_modulus = -2.0 is out of range"):
        simulate(params, L=(4.0, 4.0), dx=0.5, times=[0.0, 1.0], couple_modulus=-2.0)


def test_grid_scale_fraction_of_fields_with_known_spectra():
    """The grid-scale share: 0 for modes inside two thirds of Nyquist, 1 for modes outside, the
    exact energy share for their sum, small for a smooth pattern, large for noise."""
    grid = ReferenceGrid(16.0, 8.0, 32, 24)
    X1, X2 = grid.coordinates()
    low = np.cos(2 * np.pi * 5 * X1 / 16.0) + np.sin(2 * np.pi * 7 * X2 / 8.0)  # 5/32, 7/24 < 1/3
    high = np.cos(2 * np.pi * 11 * X1 / 16.0)  # 11/32 >= 1/3
    assert grid_scale_fraction(low) < 1e-13
    assert grid_scale_fraction(3.0 + high) == pytest.approx(1.0, rel=1e-13)
    # energy shares: low carries 1/2 + 1/2, 0.5 high carries 0.25/2
    assert grid_scale_fraction(low + 0.5 * high) == pytest.approx(np.sqrt(0.125 / 1.125), rel=1e-12)
    assert grid_scale_fraction(np.full(grid.shape, 2.5)) == 0.0
    smooth = np.tanh(3 * np.sin(2 * np.pi * X1 / 16.0))
    assert grid_scale_fraction(smooth) < 0.01
    noise = np.random.default_rng(0).standard_normal(grid.shape)
    assert 0.5 < grid_scale_fraction(noise) < 0.9  # white noise: ~ sqrt(5/9) of the modes
    with pytest.raises(ParameterError, match=r"has 2 dimensions, not 1 \(shape \(24,\)\)"):
        grid_scale_fraction(noise[0])
