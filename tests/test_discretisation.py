"""The semi-discrete model: Jacobian, linearisation against the stability analysis,
conservation, the local limit of the non-local stress and the discrete gradient flow."""

import numpy as np
import pytest

from gelphase import Parameters, physics
from gelphase.discretisation import Discretisation
from gelphase.linalg import to_sparse
from gelphase.grid import PeriodicGrid
from gelphase.stability import growth_rate

CASES = [
    dict(ell=0.0, flux="A"),
    dict(ell=0.0, flux="B"),
    dict(ell=2.0, G=0.0, flux="A"),
    dict(ell=2.0, flux="A"),
    dict(ell=1.0, flux="B"),
    dict(ell=2.0, flux="A", stress="variational"),
    dict(ell=5.0, flux="B", stress="variational"),
]


def make(L=10.0, dx=0.5, **kw):
    base = dict(phi_mean=0.4, chi=3.0, G=0.02, K=0.01)
    base.update(kw)
    return Discretisation(Parameters(**base), PeriodicGrid(L, dx))


@pytest.mark.parametrize("kw", CASES)
def test_jacobian_matches_finite_differences(kw):
    disc = make(**kw)
    rng = np.random.default_rng(3)
    phi = 0.4 + 0.1 * rng.standard_normal(disc.n_points)
    y = disc.consistent_state(phi) * (1 + 1e-2 * rng.standard_normal(disc.size))
    jac = disc.jacobian_sparse(y).toarray()
    fd = np.empty_like(jac)
    for j in range(y.size):
        h = 1e-6 * max(1.0, abs(y[j]))
        e = np.zeros(y.size)
        e[j] = h
        fd[:, j] = (disc.rhs(y + e) - disc.rhs(y - e)) / (2 * h)
    assert np.abs(jac - fd).max() <= 1e-8 * np.abs(jac).max()


def test_fields_per_stress_law():
    assert make(ell=0).fields == ("phi",)
    assert make(ell=2, G=0).fields == ("phi", "s1")
    assert make(ell=2).fields == ("phi", "s1", "Jt")
    assert make(ell=2, stress="variational").fields == ("phi", "s1", "Jt", "v")
    # G = 0: the two stress laws are the same model
    assert make(ell=2, G=0, stress="variational").fields == ("phi", "s1")


PARAMETER_SETS = [
    dict(phi_mean=0.4, chi=3.0, G=0.02, K=0.01),
    dict(phi_mean=0.3, chi=2.6, G=0.005, K=0.03),
    dict(phi_mean=0.55, chi=2.4, G=0.05, K=0.0, phi0=0.9),
]


def _projected_growth_rate(params, k, dx, eps=1e-7):
    """Project the discrete phi_t at phi_mean + eps cos(kx) onto cos(kx)."""
    L = 2 * np.pi / k * 4  # four periods
    N = int(round(L / dx))
    disc = Discretisation(params, PeriodicGrid(N * dx, dx))
    k = 2 * np.pi * 4 / disc.grid.L
    x = disc.grid.x
    phi = params.phi_mean + eps * np.cos(k * x)
    return 2 * np.dot(disc.phi_dot(phi), np.cos(k * x)) / N / eps, k


@pytest.mark.parametrize("flux", ["A", "B"])
@pytest.mark.parametrize("stress", ["paper", "variational"])
@pytest.mark.parametrize("ell", [0.0, 1.0, 2.0, 5.0])
@pytest.mark.parametrize("base", PARAMETER_SETS)
def test_linearisation_matches_growth_rate(flux, stress, ell, base):
    """The discrete model's growth rate equals growth_rate() to 1e-3 for k dx <= 0.05.

    The error is measured relative to the size of the terms of s (driving plus
    stabilising), not to s itself, which vanishes at the band edges. The scheme is second
    order: the fourth-order term carries a relative truncation error (k dx)^2 / 6, i.e.
    1.7e-3 at k dx = 0.1, so 1e-3 is met up to k dx ~ 0.05 and the discrepancy is checked
    to fall as dx^2 in the next test.
    """
    params = Parameters(**base, ell=ell, flux=flux, stress=stress)
    pb = params.phi_mean
    neutral = params.replace(chi=0.5 * (1 / pb + 1 / (1 - pb)))  # Delta f = 0
    for k_target in (0.05, 0.1, 0.2, 0.4, 0.7, 1.0):
        s_num, k = _projected_growth_rate(params, k_target, dx=0.05 * min(1.0, 1.0 / k_target))
        s = float(growth_rate(k, params))
        stabilising = float(growth_rate(k, neutral))
        scale = abs(s - stabilising) + abs(stabilising)
        assert abs(s_num - s) <= 1e-3 * scale, (k, s_num, s)


@pytest.mark.parametrize("flux", ["A", "B"])
@pytest.mark.parametrize("stress", ["paper", "variational"])
@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_linearisation_converges_at_second_order(flux, stress, ell):
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=ell, flux=flux, stress=stress)
    for k_target in (0.5, 1.0, 1.5):
        errors = []
        for dx in (0.1 / k_target, 0.05 / k_target, 0.025 / k_target):  # k dx = 0.1 .. 0.025
            s_num, k = _projected_growth_rate(params, k_target, dx)
            errors.append(abs(s_num - float(growth_rate(k, params))))
        order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert order == pytest.approx([2.0, 2.0], abs=0.1)


def test_nonlocal_stress_tends_to_local_stress():
    for stress in ("paper", "variational"):
        errors = []
        for ell in (0.02, 0.01, 0.005, 0.0):
            disc = make(L=20.0, dx=0.1, ell=ell, stress=stress)
            x = disc.grid.x
            phi = 0.4 + 0.2 * np.sin(2 * np.pi * x / 20) + 0.05 * np.cos(2 * np.pi * x / 10)
            sigma = disc.stress(disc.consistent_state(phi))
            local = physics.local_stress(disc.params.phi0 / phi, disc.params.G, disc.params.K)
            errors.append(np.abs(sigma - local).max() / np.abs(local).max())
        # (1 - ell^2 d_X^2)^{-1} = 1 + ell^2 d_X^2 + ...: the difference falls like ell^2
        assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
        assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.05)
        assert errors[2] < 1e-3
        assert errors[3] < 1e-15  # ell = 0 is the local law itself


@pytest.mark.parametrize("kw", CASES)
def test_rhs_conserves_mass(kw):
    disc = make(L=20.0, **kw)
    rng = np.random.default_rng(1)
    phi = 0.4 + 0.2 * rng.uniform(-1, 1, disc.n_points)
    assert abs(np.sum(disc.phi_dot(phi))) < 1e-12 * np.abs(disc.phi_dot(phi)).sum()


def test_local_flux_A_is_an_exact_gradient_flow():
    """dF/dt = -sum M phi (Delta(mu - p))^2 / dx exactly for the discrete model (A, ell = 0)."""
    disc = make(L=20.0, ell=0.0, flux="A", G=0.05, K=0.03)
    p = disc.params
    dx = disc.grid.dx
    rng = np.random.default_rng(2)
    for _ in range(5):
        phi = 0.4 + 0.3 * rng.uniform(-1, 1, disc.n_points)
        phi += 0.4 - phi.mean()
        rate = disc.phi_dot(phi)
        h = 1e-6
        dFdt = (disc.free_energy(phi + h * rate) - disc.free_energy(phi - h * rate)) / (2 * h)
        lap = (np.roll(phi, -1) - 2 * phi + np.roll(phi, 1)) / dx**2
        nu = physics.chemical_potential(phi, lap, p.chi) - physics.elastic_pressure(
            p.phi0 / phi, p.G, p.K, p.phi0
        )
        ph = 0.5 * (phi + np.roll(phi, -1))
        dissipation = np.sum(ph * (1 - ph) * ph * (np.roll(nu, -1) - nu) ** 2) / dx
        assert dFdt == pytest.approx(-dissipation, rel=1e-6)


def test_free_energy_of_homogeneous_state():
    for ell in (0.0, 2.0):
        disc = make(L=10.0, ell=ell)
        p = disc.params
        phi = np.full(disc.n_points, p.phi_mean)
        J = p.phi0 / p.phi_mean
        expected = disc.grid.L * (
            physics.flory_huggins_density(p.phi_mean, p.chi)
            + physics.strain_energy(J, p.G, p.K) * p.phi_mean / p.phi0
        )
        assert disc.free_energy(phi) == pytest.approx(float(expected), rel=1e-12)


def test_phi_dot_of_homogeneous_state_vanishes():
    for kw in CASES:
        disc = make(**kw)
        assert np.abs(disc.phi_dot(np.full(disc.n_points, 0.4))).max() < 1e-12


def test_jacobian_block_layout():
    disc = make(ell=2.0)
    y = disc.consistent_state(np.full(disc.n_points, 0.4) + 0.01 * np.cos(disc.grid.x))
    A = to_sparse(disc.jacobian(y)).toarray()
    b = disc.n_fields
    # phi row 0 depends on phi at points N-2, N-1, 0, 1, 2 (periodic five-point stencil)
    cols = np.nonzero(A[0, 0::b])[0]
    assert set(cols) == {0, 1, 2, disc.n_points - 1, disc.n_points - 2}


def test_consistent_state_validates_shape():
    disc = make(ell=2.0)
    with pytest.raises(ValueError, match=r"phi has shape \(3,\), expected \(20,\)"):
        disc.consistent_state(np.full(3, 0.4))
