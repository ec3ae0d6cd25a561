"""The examples run and the example run files are valid."""

import runpy
import subprocess
import sys

import numpy as np
import pytest

from gelphase.config import load_run_config


@pytest.mark.parametrize("name", ["B1.toml", "B3.toml"])
def test_run_files_are_valid(examples_dir, name):
    cfg = load_run_config(examples_dir / name)
    assert cfg.grid.L == 1000.0 and cfg.params.phi_mean == 0.4


def test_quickstart_runs(examples_dir, capsys):
    module = runpy.run_path(str(examples_dir / "quickstart.py"))
    module["main"](L=50.0, t_end=1e3)
    out = capsys.readouterr().out
    assert "case 1, k* = " in out and "droplets" in out


def test_quickstart_command_line(examples_dir):
    proc = subprocess.run([sys.executable, str(examples_dir / "quickstart.py"), "--L", "40", "--t-end", "100"],
                          capture_output=True, text=True, check=True)
    assert proc.stdout.count("droplets") == 3


def test_twod_run_file_is_valid(examples_dir):
    cfg = load_run_config(examples_dir / "twod_spinodal.toml")
    assert cfg.dims == 2
    kwargs = cfg.simulation_kwargs()
    assert kwargs["L"] == (16.0, 16.0) and kwargs["base"] == "isotropic"
    assert kwargs["couple_modulus"] == 1.0


def test_twod_morphology_sweep_file_is_valid(examples_dir):
    from gelphase.ensembles import load_sweep

    spec = load_sweep(examples_dir / "twod_morphology.toml")
    assert spec.dims == 2 and spec.name == "twod_morphology"
    assert [axis.dim for axis in spec.axis_list] == ["ell", "phi_mean", "G"]
    assert spec.shape == (2, 9, 6) and spec.n_runs == 216
    ell, phi, G = (np.asarray(axis.values) for axis in spec.axis_list)
    assert set(ell) == {0.0, 2.0}
    assert phi[0] == 0.2 and phi[-1] == 0.6 and np.allclose(np.diff(phi), 0.05)
    assert G[0] == 1e-3 and G[-1] == 0.3 and spec.axis_list[2].fields == ("G", "K")
    ratios = G[1:] / G[:-1]
    assert np.all((ratios > 2.9) & (ratios < 3.4))  # log-spaced, about half a decade apart
    kwargs = spec.simulation_kwargs()
    assert kwargs["L"] == [16.0, 16.0] and kwargs["dx"] == 0.5 and kwargs["base"] == "isotropic"
    assert kwargs["times"][-1] == pytest.approx(300.0)
    assert all(p.parameters.chi == 3.0 and p.parameters.stress == "variational" for p in spec.points())


def test_twod_morphology_to_rest_sweep_file_has_the_same_points_with_the_local_scheme(examples_dir):
    """examples/twod_morphology_local.toml: the points (and so the run seeds) of the spectral map,
    one realisation each, run with the local scheme and PARDISO to t = 1e5."""
    from gelphase.ensembles import load_sweep
    from gelphase.ensembles.spec import run_seed

    spectral = load_sweep(examples_dir / "twod_morphology.toml")
    local = load_sweep(examples_dir / "twod_morphology_local.toml")
    assert local.dims == 2 and local.name == "twod_morphology_local"
    assert local.shape == spectral.shape and local.n_runs == 108
    assert [p.id for p in local.points()] == [p.id for p in spectral.points()]
    assert run_seed(local.sweep.seed, local.points()[0].id, 0) == run_seed(
        spectral.sweep.seed, spectral.points()[0].id, 0)
    kwargs = local.simulation_kwargs()
    assert kwargs["scheme"] == "local" and kwargs["linear_solver"] == "pardiso"
    assert kwargs["L"] == [16.0, 16.0] and kwargs["dx"] == 0.5
    assert kwargs["times"][-1] == pytest.approx(1e5) and kwargs["times"][0] == 0.0


def test_twod_arrest_cell_size_sweep_doubles_the_cell_of_the_map(examples_dir):
    """examples/twod_arrest_cell_size.toml: four points of the local map (phi_mean 0.4, ell 2)
    with their run seeds, in a cell twice as wide, with the same scheme, times and tolerances."""
    from gelphase.ensembles import load_sweep
    from gelphase.ensembles.spec import run_seed

    cell = load_sweep(examples_dir / "twod_arrest_cell_size.toml")
    local = load_sweep(examples_dir / "twod_morphology_local.toml")
    points = {p.id: p for p in local.points()}
    assert cell.n_runs == 4 and all(p.id in points for p in cell.points())
    assert [p.parameters.G for p in cell.points()] == [0.003, 0.01, 0.03, 0.1]
    assert all(p.parameters.phi_mean == 0.4 and p.parameters.ell == 2.0 for p in cell.points())
    assert run_seed(cell.sweep.seed, cell.points()[0].id, 0) == run_seed(
        local.sweep.seed, cell.points()[0].id, 0)
    a, b = cell.simulation_kwargs(), local.simulation_kwargs()
    assert a["L"] == [2 * x for x in b["L"]] and a["dx"] == b["dx"]
    for key in ("scheme", "linear_solver", "times", "rtol", "atol", "base", "noise"):
        assert a[key] == b[key], key
