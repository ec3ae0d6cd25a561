"""The network law and its own parameters on the command line, in run files and in sweeps."""

import json
import subprocess
import sys

import numpy as np
import pytest

from gelphase import Parameters
from gelphase.cli import main
from gelphase.stability import summary


def test_stability_json_for_gent(capsys):
    assert main(["stability", "--phi-mean", "0.4", "--chi", "3", "--G", "0.01", "--K", "0.01",
                 "--ell", "2", "--rheology", "gent", "--Jm", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    expected = summary(Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2, rheology="gent",
                                  Jm=20))
    assert out == expected
    # stiffening moves the macroscopic spinodal to larger chi than the neo-Hookean one
    nh = summary(Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2))
    assert out["chi_spinodal_macro"] > nh["chi_spinodal_macro"]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--rheology", "gent"], "rheology = 'gent' needs Jm, the limiting value of I1 - 3 (Jm > 0)"),
        (["--Jm", "20"], "Jm = 20 is a parameter of rheology = 'gent', not of rheology = 'neo-hookean'"),
        (["--rheology", "gent", "--Jm", "4"], "Jm = 4 is too small for the homogeneous state"),
    ],
)
def test_stability_bad_law_input_is_one_clear_line(extra, message):
    proc = subprocess.run(
        [sys.executable, "-m", "gelphase.cli", "stability", "--phi-mean", "0.4", "--chi", "3",
         "--G", "0.01", *extra],
        capture_output=True, text=True,
    )
    assert proc.returncode != 0
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_rheology_flags_override_a_run_file(tmp_path):
    from gelphase.config import load_run_config

    path = tmp_path / "run.toml"
    path.write_text('[parameters]\nphi_mean = 0.4\nchi = 3.0\nG = 0.01\nK = 0.01\n'
                    'rheology = "gent"\nJm = 50.0\n[grid]\nL = 100.0\n[time]\nt_end = 10.0\n')
    cfg = load_run_config(path, {"parameters": {"Jm": 30.0}})
    assert cfg.params.rheology == "gent" and cfg.params.Jm == 30.0
    path.write_text('[parameters]\nphi_mean = 0.4\nchi = 3.0\nJm = 50.0\n'
                    '[grid]\nL = 100.0\n[time]\nt_end = 10.0\n')
    from gelphase import ParameterError

    with pytest.raises(ParameterError, match="Jm = 50 is a parameter of rheology = 'gent'"):
        load_run_config(path)


def test_sweep_over_Jm_runs_and_collates(tmp_path):
    """A sweep with a Gent base and an axis over Jm: every point is a valid Gent model, the
    runs complete and the collated dataset has Jm as a dimension."""
    from gelphase.ensembles import collate, parse_sweep, run_sweep

    spec = parse_sweep({
        "sweep": {"name": "gent", "realisations": 1, "seed": 7},
        "parameters": {"phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01, "ell": 2.0,
                       "rheology": "gent"},
        "axes": {"Jm": [10.0, 40.0]},
        "grid": {"L": 60.0, "dx": 0.5},
        "time": {"t_end": 1e3, "per_decade": 3},
    })
    assert [p.parameters.Jm for p in spec.points()] == [10.0, 40.0]
    status = run_sweep(spec, tmp_path / "s", serial=True, progress=False)
    assert status.failed == 0 and status.finished
    ds = collate(tmp_path / "s")
    assert list(ds["Jm"].values) == [10.0, 40.0]
    assert ds.attrs.get("rheology", "gent") == "gent"
    # each run is the Gent model of its point, held above its own stiffening limit
    import xarray as xr

    for Jm in (10.0, 40.0):
        runs = sorted((tmp_path / "s" / "runs").glob("*/r000.nc"))
        matches = [xr.open_dataset(r) for r in runs]
        run = next(r for r in matches if r.attrs["Jm"] == Jm)
        assert run.attrs["rheology"] == "gent"
        assert float(run.phi.min()) > 1 / np.sqrt(1 + Jm)
        for r in matches:
            r.close()


def test_sweep_rejects_Jm_without_gent():
    from gelphase.ensembles import parse_sweep

    with pytest.raises(Exception, match="Jm = 10 is a parameter of rheology = 'gent'"):
        parse_sweep({
            "sweep": {"name": "bad", "realisations": 1, "seed": 1},
            "parameters": {"phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01},
            "axes": {"Jm": [10.0]},
            "grid": {"L": 60.0}, "time": {"t_end": 10.0},
        })


def test_show_prints_the_law_and_its_parameters(tmp_path, capsys):
    from gelphase import simulate

    path = tmp_path / "gent.nc"
    simulate(Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, rheology="gent", Jm=20.0),
             L=50.0, t_end=10.0, progress=False, output=path)
    assert main(["show", str(path)]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("parameters:"))
    assert line.endswith("flux=A, stress=paper, rheology=gent, Jm=20.0")
