"""The examples run and the example run files are valid."""

import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from gelphase.config import load_run_config

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("name", ["B1.toml", "B3.toml"])
def test_run_files_are_valid(name):
    cfg = load_run_config(EXAMPLES / name)
    assert cfg.grid.L == 1000.0 and cfg.params.phi_mean == 0.4


def test_quickstart_runs(capsys):
    module = runpy.run_path(str(EXAMPLES / "quickstart.py"))
    module["main"](L=50.0, t_end=1e3)
    out = capsys.readouterr().out
    assert "case 1, k* = " in out and "droplets" in out


def test_quickstart_command_line():
    proc = subprocess.run([sys.executable, str(EXAMPLES / "quickstart.py"), "--L", "40", "--t-end", "100"],
                          capture_output=True, text=True, check=True)
    assert proc.stdout.count("droplets") == 3
