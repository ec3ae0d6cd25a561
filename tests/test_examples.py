"""The examples run and the example run files are valid."""

import runpy
import subprocess
import sys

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
