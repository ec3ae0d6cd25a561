"""The simulate, show and plot commands."""

import pytest

from gelphase.cli import main
from gelphase.io import open_run


def test_simulate_show_plot(tmp_path, capsys, run_file):
    out = tmp_path / "run.nc"
    assert main(["simulate", str(run_file), "-o", str(out), "--chi", "2.8"]) == 0
    printed = capsys.readouterr().out
    assert "[complete]" in printed and "chi=2.8" in printed
    ds = open_run(out)
    assert ds.attrs["chi"] == 2.8 and ds.attrs["seed"] == 4
    assert main(["show", str(out)]) == 0
    shown = capsys.readouterr().out
    assert f"droplets at the last output: {int(ds.droplet_count[-1])}" in shown
    assert "mass drift" in shown and "solver bdf: steps=" in shown
    assert main(["plot", str(out), "-o", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig_kymograph.png").stat().st_size > 1000
    assert (tmp_path / "fig_profile.png").stat().st_size > 1000


def test_simulate_from_flags_only(tmp_path, capsys):
    out = tmp_path / "flags.nc"
    code = main(["simulate", "-o", str(out), "--phi-mean", "0.4", "--chi", "3", "--L", "20",
                 "--t-end", "10", "--quiet"])
    assert code == 0 and capsys.readouterr().out == ""
    assert open_run(out).attrs["L"] == 20.0


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--dx", "-1"], "grid.dx = -1.0: input should be greater than 0"),
        (["--phi-mean", "1.5"], "phi_mean = 1.5 is out of range"),
        (["--rtol", "0"], "solver.rtol = 0.0: input should be greater than 0"),
    ],
)
def test_simulate_bad_flags(tmp_path, capsys, run_file, extra, message):
    out = tmp_path / "bad.nc"
    assert main(["simulate", str(run_file), "-o", str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_resume_without_a_run(tmp_path, capsys):
    assert main(["simulate", "-o", str(tmp_path / "x.nc"), "--resume"]) == 2
    assert "no interrupted run to resume" in capsys.readouterr().err
