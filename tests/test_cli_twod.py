"""``gelphase stability --dims 2``: the 2D linear stability from the command line."""

from __future__ import annotations

import json

import pytest

from gelphase import stability as st1
from gelphase.cli import main
from gelphase.twod import stability as st2

ARGS = ["stability", "--phi-mean", "0.4", "--chi", "2.7", "--G", "0.01", "--K", "0.01",
        "--ell", "2"]
P = {"phi_mean": 0.4, "chi": 2.7, "G": 0.01, "K": 0.01, "ell": 2.0}


def run_json(capsys, *extra: str) -> dict:
    assert main([*ARGS, "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("base", ["isotropic", "confined"])
@pytest.mark.parametrize("direction", [None, "1", "2"])
@pytest.mark.parametrize("rheology", [[], ["--rheology", "gent", "--Jm", "20"]])
def test_json_keys_and_values(capsys, base, direction, rheology):
    one_d = run_json(capsys)
    extra = ["--dims", "2", "--base", base, *rheology]
    if direction is not None:
        extra += ["--direction", direction]
    out = run_json(capsys, *extra)
    assert list(out) == list(one_d)
    p = dict(P, **({"rheology": "gent", "Jm": 20.0} if rheology else {}))
    expected = st2.summary(p, base=base, direction=int(direction or 1))
    assert out == expected


def test_confined_along_x1_reports_the_1d_values_in_the_reference_frame(capsys):
    out = run_json(capsys, "--dims", "2", "--base", "confined")
    one_d = st1.summary(P, stress="variational")
    assert out["k_star"] == pytest.approx(2.5 * one_d["k_star"], rel=1e-9)
    assert out["band"] == pytest.approx([2.5 * x for x in one_d["band"]], rel=1e-9)
    assert out["s_max"] == pytest.approx(one_d["s_max"], rel=1e-9)
    assert out["chi_spinodal_patterned"] == pytest.approx(one_d["chi_spinodal_patterned"])


def test_dims_1_is_unchanged(capsys):
    assert run_json(capsys) == st1.summary(P)
    assert run_json(capsys, "--dims", "1") == st1.summary(P)


def test_human_output_gives_both_frames(capsys):
    assert main([*ARGS, "--dims", "2", "--base", "confined", "--direction", "1"]) == 0
    text = capsys.readouterr().out
    ref = st2.summary(P, base="confined")
    lab = st2.summary(P, base="confined", frame="lab")
    assert "stress='variational'" in text and "base confined (Fbar = diag(J, 1))" in text
    line = next(x for x in text.splitlines() if x.startswith("most unstable wavenumber"))
    assert f"{ref['k_star']:.6g} (reference; lab {lab['k_star']:.6g})" in line
    assert "lab k = K / 2.5" in text


def test_plot_in_two_dimensions(tmp_path, capsys):
    path = tmp_path / "s.png"
    assert main([*ARGS, "--dims", "2", "--base", "isotropic", "--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("extra,message", [
    (["--base", "confined"],
     "--base applies to --dims 2 only (the 1D model is the laterally confined state)"),
    (["--direction", "2"],
     "--direction applies to --dims 2 only (the 1D model is the laterally confined state)"),
    (["--dims", "3"], "--dims 3 is not supported: choose 1 or 2"),
    (["--dims", "2"], "--dims 2 needs --base isotropic or --base confined"),
    (["--dims", "2", "--base", "free"],
     "--base free is not a base state: choose isotropic or confined"),
    (["--dims", "2", "--base", "confined", "--direction", "3"],
     "--direction 3 is not a reference axis: choose 1 (X1) or 2 (X2)"),
    (["--dims", "2", "--base", "confined", "--flux", "B"],
     "flux = 'B' is not available in two dimensions: the 2D dynamics is Onsager's gradient "
     "flow, which is flux form 'A'; form 'B' is not a gradient flow and has no 2D form"),
    (["--dims", "2", "--base", "isotropic", "--stress", "paper"],
     "stress = 'paper' is not available in two dimensions: the paper's non-variational stress "
     "has no unique 2D form; use stress = 'variational'"),
])
def test_bad_combinations_are_one_line(capsys, extra, message):
    assert main([*ARGS, *extra]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"gelphase stability: error: {message}\n"
