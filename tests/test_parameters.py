"""Parameters: validation messages, defaults and round trips."""

import math

import pytest

from gelphase import ParameterError, Parameters
from gelphase.grid import PeriodicGrid


def test_defaults_and_derived():
    p = Parameters(phi_mean=0.4, chi=3)
    assert (p.G, p.K, p.ell, p.phi0, p.flux, p.stress) == (0.0, 0.0, 0.0, 1.0, "A", "paper")
    assert p.is_local
    assert p.J_mean == pytest.approx(2.5)
    assert isinstance(p.chi, float)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"phi_mean": 1.0}, "phi_mean = 1.0 is out of range: the mean network fraction must satisfy 0 < phi_mean < 1"),
        ({"phi_mean": 0.0}, "phi_mean = 0.0 is out of range: the mean network fraction must satisfy 0 < phi_mean < 1"),
        ({"phi0": 1.5}, "phi0 = 1.5 is out of range: the relaxed network fraction must satisfy 0 < phi0 <= 1"),
        ({"phi0": 0.0}, "phi0 = 0.0 is out of range: the relaxed network fraction must satisfy 0 < phi0 <= 1"),
        ({"G": -0.1}, "G = -0.1 is out of range: G must be >= 0"),
        ({"K": -1e-9}, "K = -1e-09 is out of range: K must be >= 0"),
        ({"ell": -2}, "ell = -2.0 is out of range: ell must be >= 0"),
        ({"chi": math.nan}, "chi = nan is not finite: a finite real number is required"),
        ({"G": math.inf}, "G = inf is not finite: a finite real number is required"),
        ({"chi": "3"}, "chi = '3' is not a real number"),
        ({"chi": True}, "chi = True is not a real number"),
        ({"flux": "C"}, "flux = 'C' is not a known flux form: choose one of ('A', 'B')"),
        ({"stress": "exact"}, "stress = 'exact' is not a known stress law: choose one of ('paper', 'variational')"),
    ],
)
def test_validation_messages(changes, message):
    kwargs = {"phi_mean": 0.4, "chi": 3.0, **changes}
    with pytest.raises(ParameterError) as err:
        Parameters(**kwargs)
    assert str(err.value) == message


def test_elasticity_free_case_is_valid():
    p = Parameters(phi_mean=0.4, chi=2.5, G=0, K=0, ell=0)
    assert p.G == p.K == 0.0


def test_immutable():
    p = Parameters(phi_mean=0.4, chi=3)
    with pytest.raises(AttributeError):
        p.chi = 2.0  # type: ignore[misc]
    q = p.replace(chi=2.0)
    assert q.chi == 2.0 and p.chi == 3.0
    with pytest.raises(ParameterError, match="phi_mean = 2.0"):
        p.replace(phi_mean=2.0)


def test_dict_and_toml_round_trip():
    p = Parameters(phi_mean=0.35, chi=2.7, G=0.01, K=0.02, ell=2, phi0=0.9, flux="B", stress="variational")
    assert Parameters.from_dict(p.to_dict()) == p
    assert Parameters.from_toml(p.to_toml()) == p
    assert 'flux = "B"' in p.to_toml()


def test_from_dict_unknown_and_missing_keys():
    with pytest.raises(ParameterError) as err:
        Parameters.from_dict({"phi_mean": 0.4, "chi": 3, "kappa": 1})
    assert str(err.value).startswith("unknown parameter(s) 'kappa': valid names are phi_mean, chi")
    with pytest.raises(ParameterError) as err:
        Parameters.from_dict({"phi_mean": 0.4})
    assert str(err.value) == "missing required parameter(s): chi"


@pytest.mark.parametrize(
    "L, dx, message",
    [
        (100, 0.3, "L / dx = 333.333333333 is not an integer: choose dx so that L = N dx (L = 100, dx = 0.3)"),
        (2, 0.5, "L / dx = 4 grid points is too few: at least 8 are required"),
        (-1, 0.5, "L = -1.0 is out of range: L must be > 0 and finite"),
        (10, 0, "dx = 0.0 is out of range: dx must be > 0 and finite"),
    ],
)
def test_grid_validation(L, dx, message):
    with pytest.raises(ParameterError) as err:
        PeriodicGrid(L, dx)
    assert str(err.value) == message


def test_grid():
    g = PeriodicGrid(10, 0.5)
    assert g.N == 20 and g.x[1] == 0.5 and g.x[-1] == 9.5
