"""A flux form defined in one place (here: in a fixture, as a new file would) is picked up by
Parameters, the kernels, the stability analysis and the standard checks."""

import numpy as np
import pytest

from gelphase import Parameters
from gelphase.discretisation import Discretisation, reference_rhs
from gelphase.grid import PeriodicGrid
from gelphase.model.fluxes import FluxForm, registered_fluxes
from gelphase.stability import growth_rate


@pytest.fixture
def flux_c():
    """Mobility phi (1 - phi)^2, weight c = phi: a gradient flow with a different mobility."""

    class FluxC(FluxForm):
        name = "C"
        description = "test flux: mobility phi (1 - phi)^2"
        gradient_flow = True
        pressure_form = True

        @staticmethod
        def mobility(phi):
            return phi * (1.0 - phi) * (1.0 - phi)

        @staticmethod
        def mobility_dphi(phi):
            return (1.0 - phi) * (1.0 - 3.0 * phi)

        @staticmethod
        def mu_weight(phi):
            return phi

        @staticmethod
        def mu_weight_dphi(phi):
            return 1.0

    yield FluxC
    del FluxForm._registry["C"]


@pytest.mark.parametrize("ell, stress", [(0.0, "paper"), (2.0, "paper"), (2.0, "variational")])
def test_a_new_flux_form_is_one_class(flux_c, ell, stress):
    assert "C" in registered_fluxes()
    p = Parameters(phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=ell, stress=stress, flux="C")
    disc = Discretisation(p, PeriodicGrid(10.0, 0.5))
    rng = np.random.default_rng(0)
    y = disc.consistent_state(0.4 + 0.05 * rng.standard_normal(disc.n_points))
    # compiled residual = numpy reference, and its Jacobian = finite differences
    assert np.abs(disc.rhs(y) - reference_rhs(disc, y)).max() < 1e-12 * np.abs(disc.rhs(y)).max()
    jac = disc.jacobian_sparse(y).toarray()
    fd = np.column_stack([
        (disc.rhs(y + h) - disc.rhs(y - h)) / 2e-6 for h in 1e-6 * np.eye(y.size)
    ])
    assert np.abs(jac - fd).max() <= 1e-8 * np.abs(jac).max()
    # the stability analysis follows: s = M(pb) c(pb) k^2 [...], i.e. (1 - pb) times form A's
    k = np.array([0.1, 0.4, 0.8])
    assert np.allclose(growth_rate(k, p), 0.6 * growth_rate(k, p.replace(flux="A")), rtol=1e-12)
    # and the discrete linearisation agrees with it (four periods of k = 0.4, k dx = 0.03)
    L = 4 * 2 * np.pi / 0.4
    grid = PeriodicGrid(L, L / 800)
    d = Discretisation(p, grid)
    kk = 2 * np.pi * 4 / grid.L
    eps = 1e-7
    phi = 0.4 + eps * np.cos(kk * grid.x)
    s_num = 2 * np.dot(d.phi_dot(phi), np.cos(kk * grid.x)) / grid.N / eps
    assert s_num == pytest.approx(float(growth_rate(kk, p)), rel=1e-3)


def test_the_flux_is_gone_after_the_fixture():
    assert registered_fluxes() == ("A", "B")
