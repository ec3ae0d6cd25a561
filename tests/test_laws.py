"""Standard tests of every registered network law and flux form (parametrised over the
registries, so a new law or flux form is tested without editing this file).

For each combination: the analytic Jacobian against finite differences, the compiled residual
against the numpy reference, the discrete linearisation against ``growth_rate`` (with its
second-order convergence), mass conservation, the consistency of W, W', W'' and of the
treatments' sources and stresses, and energy dissipation where the model is a gradient flow.
"""

import itertools

import numpy as np
import pytest

from gelphase import Parameters
from gelphase.discretisation import Discretisation, reference_rhs
from gelphase.grid import PeriodicGrid
from gelphase.model import TREATMENTS, get_flux, get_law, registered_fluxes, registered_laws
from gelphase.stability import growth_rate

LAWS = registered_laws()
FLUXES = registered_fluxes()


def params_for(law, flux="A", stress="paper", ell=2.0, **kw):
    base = dict(phi_mean=0.4, chi=3.0, G=0.02, K=0.01, ell=ell, flux=flux, stress=stress,
                rheology=law, **get_law(law).example)
    base.update(kw)
    return Parameters(**base)


# (ell, stress, G): local, shear-free, and both treatments with shear
STRUCTURES = [(0.0, "paper", 0.02), (2.0, "paper", 0.0)] + [(2.0, t, 0.02) for t in TREATMENTS]
COMBOS = list(itertools.product(LAWS, FLUXES, STRUCTURES))
IDS = [f"{law}-{flux}-ell{s[0]:g}-{s[1]}-G{s[2]:g}" for law, flux, s in COMBOS]


def _disc(law, flux, structure, L=10.0, dx=0.5):
    ell, stress, G = structure
    return Discretisation(params_for(law, flux, stress, ell, G=G), PeriodicGrid(L, dx))


def _state(disc, amplitude=0.05, seed=3, perturb=1e-2):
    rng = np.random.default_rng(seed)
    # inside every law's admissible set (the Gent example, Jm = 20, needs phi > 0.218)
    phi = np.clip(0.4 + amplitude * rng.standard_normal(disc.n_points), 0.25, 0.6)
    y = disc.consistent_state(phi)
    return y * (1 + perturb * rng.standard_normal(disc.size))


@pytest.mark.parametrize("law, flux, structure", COMBOS, ids=IDS)
def test_jacobian_matches_finite_differences(law, flux, structure):
    disc = _disc(law, flux, structure)
    y = _state(disc)
    jac = disc.jacobian_sparse(y).toarray()
    fd = np.empty_like(jac)
    for j in range(y.size):
        h = 1e-6 * max(1.0, abs(y[j]))
        e = np.zeros(y.size)
        e[j] = h
        fd[:, j] = (disc.rhs(y + e) - disc.rhs(y - e)) / (2 * h)
    assert np.abs(jac - fd).max() <= 1e-8 * np.abs(jac).max()


@pytest.mark.parametrize("law, flux, structure", COMBOS, ids=IDS)
def test_compiled_residual_equals_numpy_reference(law, flux, structure):
    disc = _disc(law, flux, structure, L=25.0)
    y = _state(disc, amplitude=0.08)
    compiled = disc.rhs(y)
    reference = reference_rhs(disc, y)
    b = disc.n_fields
    for f in range(b):  # each field's rows against its own scale
        scale = np.abs(reference[f::b]).max()
        assert np.abs(compiled[f::b] - reference[f::b]).max() <= 1e-12 * scale


@pytest.mark.parametrize("law, flux, structure", COMBOS, ids=IDS)
def test_rhs_conserves_mass_and_keeps_homogeneous_state(law, flux, structure):
    disc = _disc(law, flux, structure, L=20.0)
    rng = np.random.default_rng(1)
    phi = 0.4 + 0.1 * rng.uniform(-1, 1, disc.n_points)
    rate = disc.phi_dot(phi)
    assert abs(np.sum(rate)) < 1e-12 * np.abs(rate).sum()
    assert np.abs(disc.phi_dot(np.full(disc.n_points, 0.4))).max() < 1e-12


def _projected_growth_rate(params, k, dx, eps=1e-7):
    """Project the discrete phi_t at phi_mean + eps cos(kx) onto cos(kx) (four periods)."""
    N = int(round(2 * np.pi / k * 4 / dx))
    disc = Discretisation(params, PeriodicGrid(N * dx, dx))
    k = 2 * np.pi * 4 / disc.grid.L
    x = disc.grid.x
    phi = params.phi_mean + eps * np.cos(k * x)
    return 2 * np.dot(disc.phi_dot(phi), np.cos(k * x)) / N / eps, k


@pytest.mark.parametrize("law, flux, structure", COMBOS, ids=IDS)
def test_linearisation_matches_growth_rate_at_second_order(law, flux, structure):
    ell, stress, G = structure
    params = params_for(law, flux, stress, ell, G=G)
    for k_target in (0.3, 1.0):
        errors = []
        for dx in (0.1 / k_target, 0.05 / k_target, 0.025 / k_target):
            s_num, k = _projected_growth_rate(params, k_target, dx)
            errors.append(abs(s_num - float(growth_rate(k, params))))
        order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert order == pytest.approx([2.0, 2.0], abs=0.1)
        scale = abs(float(growth_rate(k, params))) + abs(float(growth_rate(k, params.replace(
            chi=0.5 * (1 / 0.4 + 1 / 0.6)))))
        assert errors[-1] < 1e-3 * scale


@pytest.mark.parametrize("law", LAWS)
def test_law_derivatives_are_consistent(law):
    """W' and W'' are the derivatives of W; the paper treatment's parts add up to W'."""
    cls = get_law(law)
    p = params_for(law, G=0.03, K=0.02)
    a = tuple(p.law_arguments)
    J = np.linspace(0.6, 3.5, 30)
    h = 1e-5
    W = lambda x: cls.energy(x, np.log(x), a)  # noqa: E731
    assert np.allclose(cls.stress(J, a), (W(J + h) - W(J - h)) / (2 * h), rtol=1e-8, atol=1e-12)
    assert np.allclose(cls.stiffness(J, a),
                       (cls.stress(J + h, a) - cls.stress(J - h, a)) / (2 * h), rtol=1e-7)
    # the non-local energy density reduces to W when J~ = J
    assert np.allclose(cls.nonlocal_energy(J, J, a), W(J), rtol=1e-13, atol=1e-15)
    # every treatment, evaluated on a homogeneous state (smoothed fields = their sources),
    # gives the local stress
    for stress in TREATMENTS:
        t = cls.treatment(stress, p.G)
        b = 1 + len(t.fields)
        for Ji in J:
            y = np.empty(b)
            y[0] = p.phi0 / Ji
            for f in range(1, b):
                y[f] = t.source(f, Ji, y, 0, a)
            assert t.stress(y, 0, a) == pytest.approx(cls.stress(Ji, a), rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("stress", TREATMENTS)
def test_linear_response_matches_local_stiffness(law, stress):
    """For ell = 0 (E = 1) every treatment's response b1 + b2 is the local W''(Jb)."""
    cls = get_law(law)
    p = params_for(law, G=0.03, K=0.02)
    a = tuple(p.law_arguments)
    Jb = np.linspace(1.1, 3.0, 7)
    b1, b2 = cls.linear_response(stress, Jb, a)
    assert np.allclose(b1 + b2, cls.stiffness(Jb, a), rtol=1e-13)
    assert np.all(b1 >= 0) and np.all(b2 >= 0)


def _gradient_flow_combos():
    for law, flux in itertools.product(LAWS, FLUXES):
        if get_flux(flux).gradient_flow and get_flux(flux).pressure_form:
            yield law, flux


@pytest.mark.parametrize("law, flux", list(_gradient_flow_combos()))
def test_local_law_is_an_exact_discrete_gradient_flow(law, flux):
    """ell = 0: dF/dt = -sum M c (Delta(mu - p))^2 / dx exactly, for every law."""
    params = params_for(law, flux, ell=0.0, G=0.05, K=0.03)
    disc = Discretisation(params, PeriodicGrid(20.0, 0.5))
    cls, a, dx = params.law, tuple(params.law_arguments), disc.grid.dx
    rng = np.random.default_rng(2)
    for _ in range(5):
        phi = 0.4 + 0.1 * rng.uniform(-1, 1, disc.n_points)
        phi += 0.4 - phi.mean()
        rate = disc.phi_dot(phi)
        h = 1e-6
        dFdt = (disc.free_energy(phi + h * rate) - disc.free_energy(phi - h * rate)) / (2 * h)
        J = params.phi0 / phi
        lap = (np.roll(phi, -1) - 2 * phi + np.roll(phi, 1)) / dx**2
        mu = np.log1p(-phi) - np.log(phi) - params.chi * (1 - 2 * phi) + lap
        pressure = (cls.energy(J, np.log(J), a) - J * cls.stress(J, a)) / params.phi0
        nu = mu - pressure
        ph = 0.5 * (phi + np.roll(phi, -1))
        f = get_flux(flux)
        dissipation = np.sum(f.mobility(ph) * f.mu_weight(ph) * (np.roll(nu, -1) - nu) ** 2) / dx
        assert dFdt == pytest.approx(-dissipation, rel=1e-6)


@pytest.mark.parametrize("law, flux", list(itertools.product(LAWS, FLUXES)))
def test_free_energy_falls_along_the_flow_of_gradient_flow_models(law, flux):
    """dF/dt < 0 at smooth non-uniform states for the variational stress of a gradient-flow
    flux; flux forms that are not gradient flows are exempt."""
    if not get_flux(flux).gradient_flow:
        pytest.skip("not a gradient flow")
    params = params_for(law, flux, stress="variational", ell=2.0)
    assert params.is_gradient_flow
    disc = Discretisation(params, PeriodicGrid(40.0, 0.25))
    x = disc.grid.x
    for m in (1, 2, 3):
        phi = 0.4 + 0.1 * np.cos(2 * np.pi * m * x / 40.0) + 0.03 * np.sin(2 * np.pi * x / 20.0)
        rate = disc.phi_dot(phi)
        h = 1e-6
        dFdt = (disc.free_energy(phi + h * rate) - disc.free_energy(phi - h * rate)) / (2 * h)
        assert dFdt < 0


@pytest.mark.parametrize("law", LAWS)
def test_resume_after_sigkill_is_bit_identical_for_every_law(tmp_path, law):
    """A run of each law killed with SIGKILL mid-way and resumed equals the uninterrupted run."""
    import subprocess
    import sys

    from gelphase.io import RunDirectory, open_run
    from test_resume import _kill_after_rows

    extra = "".join(f"{k} = {v!r}\n" for k, v in get_law(law).example.items())
    cfg = tmp_path / "run.toml"
    cfg.write_text(
        "[parameters]\nphi_mean = 0.4\nchi = 3.0\nG = 0.01\nK = 0.01\nell = 2.0\n"
        f'rheology = "{law}"\n{extra}'
        "[grid]\nL = 200.0\n[time]\nt_end = 2e4\nper_decade = 20\n[initial]\nseed = 3\n"
        "[solver]\ncheckpoint_interval = 0.0\n")
    cli = [sys.executable, "-m", "gelphase.cli", "simulate", str(cfg), "--quiet", "-o"]
    ref, out = tmp_path / "ref.nc", tmp_path / "out.nc"
    subprocess.run(cli + [str(ref)], check=True)
    _kill_after_rows(cli + [str(out)], RunDirectory(out).path, 40)
    subprocess.run(cli + [str(out), "--resume"], check=True)
    a, b = open_run(ref), open_run(out)
    assert a.attrs["rheology"] == b.attrs["rheology"] == law
    for name in ("phi", "sigma", "free_energy", "droplet_count"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
