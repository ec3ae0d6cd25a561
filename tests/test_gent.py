"""The Gent strain-stiffening law: its neo-Hookean limit, an independent linearisation, the
admissible set and a run whose swollen phase is held at the stiffening limit."""

import numpy as np
import pytest

from gelphase import ParameterError, Parameters, simulate
from gelphase import stability as st
from gelphase.discretisation import Discretisation
from gelphase.grid import PeriodicGrid

BASE = dict(phi_mean=0.4, chi=3.0, G=0.02, K=0.01)
HUGE = 1e14  # Jm -> infinity: the stiffening excess is O(x / Jm) ~ 1e-13


def gent_3d_energy(J, G, K, Jm):
    """The compressible 3D Gent energy at F = diag(J, 1, 1), written from I1 and J directly."""
    I1 = J * J + 2.0
    return -0.5 * G * Jm * np.log(1.0 - (I1 - 3.0) / Jm) - G * np.log(J) + 0.5 * K * (J - 1) ** 2


@pytest.mark.parametrize("flux", ["A", "B"])
@pytest.mark.parametrize("stress", ["paper", "variational"])
@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_large_Jm_equals_neo_hookean_in_stability(flux, stress, ell):
    nh = Parameters(**BASE, ell=ell, flux=flux, stress=stress)
    gent = nh.replace(rheology="gent", Jm=HUGE)
    k = np.linspace(0.01, 1.5, 60)
    s_nh = st.growth_rate(k, nh)
    assert np.abs(st.growth_rate(k, gent) - s_nh).max() <= 1e-12 * np.abs(s_nh).max()
    for func in (st.chi_spinodal_macroscopic, st.chi_spinodal_patterned):
        assert float(func(gent)) == pytest.approx(float(func(nh)), rel=1e-12)
    assert st.most_unstable_wavenumber(gent)[0] == pytest.approx(
        st.most_unstable_wavenumber(nh)[0], rel=1e-10)
    assert int(st.instability_case(gent)) == int(st.instability_case(nh))


@pytest.mark.parametrize("stress", ["paper", "variational"])
@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_large_Jm_equals_neo_hookean_in_the_residual(stress, ell):
    nh = Parameters(**BASE, ell=ell, stress=stress)
    grid = PeriodicGrid(30.0, 0.5)
    d_nh = Discretisation(nh, grid)
    d_gent = Discretisation(nh.replace(rheology="gent", Jm=HUGE), grid)
    assert d_gent.fields == d_nh.fields
    rng = np.random.default_rng(4)
    phi = 0.4 + 0.1 * rng.uniform(-1, 1, grid.N)
    y = d_nh.consistent_state(phi)
    assert np.allclose(d_gent.consistent_state(phi), y, rtol=1e-12, atol=0)
    r = d_nh.rhs(y)
    assert np.abs(d_gent.rhs(y) - r).max() <= 1e-11 * np.abs(r).max()
    assert d_gent.free_energy(phi) == pytest.approx(d_nh.free_energy(phi), rel=1e-12)


def test_large_Jm_equals_neo_hookean_in_a_short_run():
    nh = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
    kw = dict(L=100.0, dx=0.5, t_end=2e3, seed=3, progress=False)
    a = simulate(nh, **kw)
    b = simulate(nh.replace(rheology="gent", Jm=HUGE), **kw)
    assert np.abs(a.phi.values - b.phi.values).max() < 1e-7
    assert b.attrs["rheology"] == "gent" and b.attrs["Jm"] == HUGE


@pytest.mark.parametrize("Jm", [8.0, 20.0, 100.0])
@pytest.mark.parametrize("ell", [0.0, 1.0, 2.0])
def test_growth_rate_equals_an_independent_linearisation(Jm, ell):
    """Paper treatment: s = (1-pb) pb^2 [Df k^2 - k^4 - B k^2 E / pb^2], B = Jb W''(Jb), with
    W'' taken by finite differences of the 3D Gent energy and E = 1/(1 + ell^2 Jb^2 k^2)."""
    p = Parameters(**BASE, ell=ell, rheology="gent", Jm=Jm)
    pb, Jb = p.phi_mean, p.J_mean
    W = lambda J: gent_3d_energy(J, p.G, p.K, Jm)  # noqa: E731
    D = lambda h: (W(Jb + h) - 2 * W(Jb) + W(Jb - h)) / h**2  # noqa: E731
    W2 = (4 * D(5e-4) - D(1e-3)) / 3  # Richardson: error O(h^4)
    B = Jb * W2
    Df = 2 * p.chi - 1 / pb - 1 / (1 - pb)
    k = np.linspace(0.01, 2.0, 50)
    E = 1 / (1 + (ell * Jb * k) ** 2)
    expected = (1 - pb) * pb**2 * (Df * k**2 - k**4 - B * k**2 * E / pb**2)
    elastic = (1 - pb) * B * k**2 * E
    # finite-difference W'' is good to ~1e-8 (round-off of W at h = 5e-4); a wrong law would be
    # off by O(x / Jm) >= 5e-2
    assert np.abs(st.growth_rate(k, p) - expected).max() <= 1e-7 * elastic.max()


def test_stiffening_stabilises_and_tends_to_neo_hookean():
    """The macroscopic spinodal moves to larger chi as Jm falls (stiffer network) and tends
    to the neo-Hookean one as Jm grows."""
    nh = float(st.chi_spinodal_macroscopic(phi_mean=0.4, chi=3.0, G=0.02, K=0.02))
    chis = [float(st.chi_spinodal_macroscopic(phi_mean=0.4, chi=3.0, G=0.02, K=0.02,
                                             rheology="gent", Jm=Jm))
            for Jm in (6.0, 10.0, 30.0, 100.0, 1e4)]
    assert all(a > b for a, b in zip(chis, chis[1:]))
    assert chis[-1] > nh and chis[-1] == pytest.approx(nh, rel=1e-3)


def test_vectorised_over_laws_and_Jm():
    Jm = np.array([8.0, 20.0, 100.0])
    rates = st.growth_rate(0.3, phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=2.0,
                           rheology="gent", Jm=Jm)
    one_by_one = [float(st.growth_rate(0.3, phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=2.0,
                                       rheology="gent", Jm=j)) for j in Jm]
    assert np.allclose(rates, one_by_one, rtol=1e-14)
    mixed = st.growth_rate(0.3, phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=2.0,
                           rheology=np.array(["neo-hookean", "gent"]), Jm=20.0)
    assert mixed[0] == pytest.approx(float(st.growth_rate(
        0.3, phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=2.0)), rel=1e-14)
    assert mixed[1] == pytest.approx(one_by_one[1], rel=1e-14)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"rheology": "gent"}, "rheology = 'gent' needs Jm, the limiting value of I1 - 3 (Jm > 0)"),
        ({"rheology": "gent", "Jm": 0.0},
         "Jm = 0.0 is out of range: the limiting value of I1 - 3 must satisfy Jm > 0"),
        ({"rheology": "gent", "Jm": float("inf")},
         "Jm = inf is not finite: a finite real number is required"),
        ({"rheology": "gent", "Jm": 5.0},
         "Jm = 5 is too small for the homogeneous state: J_mean^2 - 1 = 5.25 "
         "(J_mean = phi0/phi_mean = 2.5) must be < Jm"),
        ({"Jm": 20.0}, "Jm = 20 is a parameter of rheology = 'gent', not of rheology = 'neo-hookean'"),
        ({"rheology": "mooney"},
         "rheology = 'mooney' is not a known network law: choose one of ('neo-hookean', 'gent')"),
    ],
)
def test_bad_input(changes, message):
    with pytest.raises(ParameterError) as err:
        Parameters(phi_mean=0.4, chi=3.0, **changes)
    assert str(err.value) == message


def test_stability_rejects_inadmissible_and_incomplete_input():
    with pytest.raises(ParameterError, match=r"rheology = 'gent' needs Jm"):
        st.growth_rate(0.1, phi_mean=0.4, chi=3.0, G=0.01, rheology="gent")
    with pytest.raises(ParameterError, match=r"not admissible for rheology = 'gent' \(J\^2 - 1 "
                                             r"< Jm\) at J_mean = phi0/phi_mean = 2.5"):
        st.growth_rate(0.1, phi_mean=0.4, chi=3.0, G=0.01, rheology="gent", Jm=[10.0, 5.0])


def test_check_state_names_the_limit():
    p = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, rheology="gent", Jm=8.0)
    disc = Discretisation(p, PeriodicGrid(20.0, 0.5))
    phi = np.full(disc.n_points, 0.4)
    assert disc.check_state(disc.consistent_state(phi)) is None
    phi[7] = 0.3  # J = 3.33, J^2 - 1 = 10.1 > 8
    message = disc.check_state(disc.consistent_state(phi))
    assert message == ("the swelling left the admissible set of the gent law (J^2 - 1 < Jm): "
                       "J = 3.33333 at x = 3.5")


def test_run_at_the_stiffening_limit_stays_admissible():
    """chi = 3 wants a swollen phase at phi ~ 0.07 (J^2 - 1 ~ 200); with Jm = 20 and the paper
    treatment it is held just above the limit phi0/sqrt(1 + Jm) = 0.2182, without NaN."""
    Jm = 20.0
    p = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, rheology="gent", Jm=Jm)
    ds = simulate(p, L=200.0, dx=0.5, t_end=1e5, seed=1, progress=False)
    assert ds.attrs["status"] == "complete"
    phi = ds.phi.values
    limit = p.phi0 / np.sqrt(1 + Jm)
    assert np.all(np.isfinite(phi)) and phi.min() > limit
    assert phi[-1].min() < 1.01 * limit  # the limit binds


def test_variational_run_limits_the_smoothed_swelling_and_dissipates():
    """Variational treatment (flux A: a gradient flow): the stiffening acts on J~, which stays
    admissible, while narrow swollen domains may exceed the local limit; F falls monotonically."""
    Jm = 20.0
    p = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, stress="variational",
                   rheology="gent", Jm=Jm)
    ds = simulate(p, L=200.0, dx=0.5, t_end=1e5, seed=1, progress=False)
    assert ds.attrs["status"] == "complete"
    disc = Discretisation(p, PeriodicGrid(200.0, 0.5))
    for phi in ds.phi.values[::5]:
        assert disc.check_state(disc.consistent_state(phi)) is None
    F = ds.free_energy.values
    assert np.all(np.diff(F) <= 1e-9 * np.abs(F).max())


def test_both_integrators_agree_on_a_gent_run():
    """SUNDIALS IDA and the BDF integrator give the same Gent run to the tolerance."""
    pytest.importorskip("sksundae")
    p = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, rheology="gent", Jm=20.0)
    kw = dict(L=100.0, dx=0.5, t_end=300.0, seed=2, progress=False)
    a = simulate(p, solver="bdf", **kw)
    b = simulate(p, solver="ida", **kw)
    assert a.attrs["status"] == b.attrs["status"] == "complete"
    assert np.abs(a.phi.values[-1] - b.phi.values[-1]).max() < 1e-3
    assert float(b.phi.min()) > 1 / np.sqrt(21)
