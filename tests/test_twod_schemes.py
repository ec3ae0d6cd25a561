"""Every registered 2D scheme (:mod:`gelphase.twod.schemes`): the registry and its errors, and a
run of each scheme from noise through separation that conserves the solvent volume and the
network mass, never raises the free energy, keeps mechanical equilibrium, and records its
scheme and settings so that a resumed run builds the same model. A new scheme is picked up here
by its registry entry alone."""

import numpy as np
import pytest

from gelphase.parameters import ParameterError
from gelphase.twod import Simulation2D, simulate
from gelphase.twod.schemes import (DEFAULT_SCHEME, SCHEMES, Scheme2D, SemiDiscrete2D,
                                   check_scheme_settings, get_scheme, register_scheme,
                                   registered_schemes, scheme_settings)

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)
CELL = dict(L=(4.0, 4.0), dx=0.5)


@pytest.fixture(scope="module", params=registered_schemes())
def run(request):
    """8 x 8 points from noise to t = 80 with each scheme: the mixture separates."""
    return simulate(PARAMS, **CELL, t_end=80.0, seed=3, noise=1e-2, scheme=request.param,
                    progress=False, rtol=1e-5, atol=1e-7)


def test_the_registry_holds_the_built_in_schemes():
    assert registered_schemes()[0] == DEFAULT_SCHEME == "spectral"
    assert set(registered_schemes()) >= {"spectral", "local"}
    assert scheme_settings() == {"swelling_penalty": "local", "linear_solver": "local",
                                 "factor_precision": "local", "preconditioner": "local"}
    assert get_scheme("local").settings == {"swelling_penalty": 0.1, "linear_solver": "superlu",
                                            "factor_precision": "single",
                                            "preconditioner": "coarse-smoothing"}
    assert get_scheme("local").recorded_defaults == {"preconditioner": "extended"}


def test_unknown_schemes_and_foreign_settings_are_named():
    with pytest.raises(ParameterError, match=r"^scheme = 'fd' is not a 2D discretisation: choose one "
                                             r"of \('spectral', 'local'\)$"):
        get_scheme("fd")
    with pytest.raises(ParameterError, match=r"^scheme = 3 is not a 2D discretisation"):
        get_scheme(3)
    with pytest.raises(ParameterError, match=r"^swelling_penalty = 0.2 is a setting of the local "
                                             r"scheme: give scheme = 'local', or drop swelling_penalty$"):
        check_scheme_settings("spectral", {"swelling_penalty": 0.2})
    with pytest.raises(ParameterError, match=r"^\[grid\] mesh = 'x' is not a setting of any 2D scheme$"):
        check_scheme_settings("local", {"mesh": "x"}, prefix="[grid] ")
    assert check_scheme_settings("local", {"swelling_penalty": 0.3, "linear_solver": None}) == {
        "swelling_penalty": 0.3, "linear_solver": "superlu", "factor_precision": "single",
        "preconditioner": "coarse-smoothing"}
    assert check_scheme_settings("spectral", {"swelling_penalty": None}) == {}


def test_register_refuses_a_taken_name_or_setting():
    with pytest.raises(ValueError, match="a 2D scheme named 'local' is already registered"):
        register_scheme(Scheme2D("local", "again", SCHEMES["local"].build))
    with pytest.raises(ValueError, match=r"reuses the settings \['linear_solver'\] of 'local'"):
        register_scheme(Scheme2D("other", "x", SCHEMES["local"].build, {"linear_solver": "superlu"}))
    assert "other" not in SCHEMES


def test_every_scheme_builds_the_interface_it_promises():
    for name in registered_schemes():
        sim = Simulation2D(PARAMS, **CELL, t_end=1.0, scheme=name)
        assert isinstance(sim.disc, SemiDiscrete2D)
        assert sim.disc.scheme == name
        assert set(sim.disc.settings) == set(get_scheme(name).settings)
        assert sim.scheme_settings == {k: type(v)(v) for k, v in get_scheme(name).settings.items()}


def test_a_run_records_its_scheme_and_settings(run):
    name = run.attrs["scheme"]
    assert run.attrs["status"] == "complete"
    for setting, default in get_scheme(name).settings.items():
        assert run.attrs[setting] == default
    for setting, owner in scheme_settings().items():
        if owner != name:
            assert setting not in run.attrs


def test_a_run_conserves_volume_and_network_mass_and_dissipates(run):
    phi = run.phi.values
    assert np.ptp(phi[-1]) > 0.05  # the run is no longer near the homogeneous state
    V = run.solvent_volume.values
    assert np.max(np.abs(V - V[0])) <= 1e-13 * abs(V[0])
    M = run.network_mass.values
    assert np.max(np.abs(M - M[0])) <= 1e-13 * M[0]
    F = run.free_energy.values
    assert F[-1] < F[0] - 1e-3
    assert np.all(np.diff(F) <= 1e-12 * np.abs(F[:-1]))
    assert np.max(run.mechanical_residual.values) < 1e-9


def test_the_configuration_rebuilds_the_same_scheme(tmp_path):
    for name in registered_schemes():
        sim = Simulation2D(PARAMS, **CELL, t_end=1.0, scheme=name, output=tmp_path / f"{name}.nc")
        config = sim.config()
        assert config.get("scheme", DEFAULT_SCHEME) == name
        again = Simulation2D.from_config(config, output=tmp_path / f"{name}-2.nc")
        assert again.scheme == name
        assert again.scheme_settings == sim.scheme_settings
