"""Bad input to any ``gelphase`` command: one clear line on stderr, exit status 2, no traceback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr


@pytest.fixture
def bad(tmp_path):
    """Inputs of the wrong kind: a text file, a missing path, a directory, a foreign netCDF."""
    text = tmp_path / "notes.txt"
    text.write_text("not a netCDF file\n")
    directory = tmp_path / "somedir"
    directory.mkdir()
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(foreign, engine="h5netcdf")
    return {"text": text, "missing": tmp_path / "missing.nc", "dir": directory,
            "foreign": foreign, "out": tmp_path / "out.nc"}


# (command line with placeholders, the input it names, what the message says about it)
CASES = [
    (["show", "{text}"], "text", "not a netCDF file"),
    (["show", "{missing}"], "missing", "no such file"),
    (["show", "{dir}"], "dir", "is a directory"),
    (["show", "{foreign}"], "foreign", "not a run file written by gelphase simulate (no variable 'time'"),
    (["plot", "{text}"], "text", "not a netCDF file"),
    (["plot", "{missing}"], "missing", "no such file"),
    (["plot", "{dir}"], "dir", "is a directory"),
    (["plot", "{foreign}"], "foreign", "not a run file written by gelphase simulate (no variable"),
    (["status", "{dir}"], "dir", "is not a sweep directory (no sweep.json)"),
    (["status", "{missing}"], "missing", "is not a sweep directory (no such directory)"),
    (["status", "{text}"], "text", "is not a sweep directory (it is a file"),
    (["collate", "{dir}"], "dir", "is not a sweep directory (no sweep.json)"),
    (["collate", "{missing}"], "missing", "is not a sweep directory (no such directory)"),
    (["collate", "{text}"], "text", "is not a sweep directory (it is a file"),
    (["simulate", "{missing}", "-o", "{out}"], "missing", "does not exist"),
    (["simulate", "{dir}", "-o", "{out}"], "dir", "is a directory"),
    (["simulate", "{text}", "-o", "{out}"], "text", "not valid TOML"),
    (["sweep", "{missing}", "-o", "{dir}"], "missing", "does not exist"),
    (["sweep", "{dir}", "-o", "{out}"], "dir", "is a directory"),
]


def _ids(case):
    return f"{case[0][0]}-{case[1]}"


@pytest.mark.parametrize("argv, subject, problem", CASES, ids=[_ids(c) for c in CASES])
def test_bad_input_is_one_line(bad, gelphase_cli, argv, subject, problem):
    args = [a.format(**bad) for a in argv]
    code, out, err = gelphase_cli(*args)
    assert code == 2
    assert "Traceback" not in err and out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith(f"gelphase {argv[0]}: error: ")
    assert str(bad[subject]) in err and problem in err, err
    assert not bad["out"].exists()


def test_corrupt_sweep_description(tmp_path, gelphase_cli):
    (tmp_path / "sweep.json").write_text("{not json")
    for command in ("status", "collate"):
        code, _, err = gelphase_cli(command, tmp_path)
        assert code == 2 and err.count("\n") == 1
        assert str(tmp_path / "sweep.json") in err and "unreadable sweep description" in err


def test_unwritable_output_names_the_file(tmp_path, gelphase_cli, run_file):
    # a run file written by simulate, plotted into a directory that does not exist
    run = tmp_path / "run.nc"
    code, _, _ = gelphase_cli("simulate", run_file, "-o", run, "--t-end", "10", "--quiet")
    assert code == 0
    target = tmp_path / "no" / "such" / "dir" / "fig"
    code, _, err = gelphase_cli("plot", run, "-o", target)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert str(target) in err and "no such file or directory" in err


def test_internal_errors_keep_their_traceback(bad, gelphase_cli, monkeypatch):
    def broken(*args, **kwargs):
        raise KeyError("a bug")

    monkeypatch.setattr("gelphase.commands._inputs.open_run_file", broken)
    with pytest.raises(KeyError, match="a bug"):
        gelphase_cli("show", bad["foreign"])


def test_console_script_prints_no_traceback(bad):
    proc = subprocess.run([sys.executable, "-m", "gelphase.cli", "show", str(bad["text"])],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert str(bad["text"]) in proc.stderr
