"""Tests of the ``gelphase stability`` and ``gelphase demo`` sub-commands."""

from __future__ import annotations

import json
import math
import re

import pytest

from gelphase import Parameters
from gelphase import stability as st
from gelphase.cli import main

ARGS = ["stability", "--phi-mean", "0.4", "--chi", "2.5", "--G", "0.01", "--K", "0.01",
        "--ell", "2"]


def run_json(capsys, *extra: str) -> dict:
    assert main([*ARGS, "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("flux", ["A", "B"])
@pytest.mark.parametrize("stress", ["paper", "variational"])
def test_json_matches_library(capsys, flux, stress):
    out = run_json(capsys, "--flux", flux, "--stress", stress)
    assert set(out) == {"case", "k_star", "s_max", "band", "chi_spinodal_macro",
                        "chi_spinodal_patterned"}
    p = Parameters(0.4, 2.5, 0.01, 0.01, 2.0, flux=flux, stress=stress)
    k_star, s_max = st.most_unstable_wavenumber(p)
    k1, k2 = st.unstable_band(p)
    assert out["case"] == st.instability_case(p) == 1
    assert out["k_star"] == pytest.approx(float(k_star), rel=1e-15)
    assert out["s_max"] == pytest.approx(float(s_max), rel=1e-15)
    assert out["band"] == pytest.approx([float(k1), float(k2)], rel=1e-15)
    assert out["chi_spinodal_macro"] == pytest.approx(float(st.chi_spinodal_macroscopic(p)))
    assert out["chi_spinodal_patterned"] == pytest.approx(float(st.chi_spinodal_patterned(p)))
    assert out["chi_spinodal_patterned"] < out["chi_spinodal_macro"]


def test_json_stable_state_has_null_band(capsys):
    # the stiff local network of figure 4A is stable under flux form A
    assert main(["stability", "--phi-mean", "0.4", "--chi", "2.5", "--G", "0.035", "--K",
                 "0.035", "--json"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text
    out = json.loads(text)
    assert out["case"] == 4 and out["band"] is None
    assert out["k_star"] == 0.0 and out["s_max"] == 0.0
    # ... and unstable under form B
    assert main(["stability", "--phi-mean", "0.4", "--chi", "2.5", "--G", "0.035", "--K",
                 "0.035", "--flux", "B", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["case"] == 1 and out["band"][0] == 0.0 and out["band"][1] > 0


def test_case_3_reports_interior_maximum(capsys):
    p = Parameters(0.4, 2.5, 0.05, 0.05, 2.0)
    chi = 0.5 * (st.chi_local_maximum(p) + st.chi_spinodal_patterned(p))
    assert main(["stability", "--phi-mean", "0.4", "--chi", repr(float(chi)), "--G", "0.05",
                 "--K", "0.05", "--ell", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["case"] == 3 and out["band"] is None
    assert out["k_star"] > 0 and out["s_max"] < 0


def test_human_output(capsys):
    assert main(ARGS) == 0
    text = capsys.readouterr().out
    p = Parameters(0.4, 2.5, 0.01, 0.01, 2.0)
    k_star, s_max = st.most_unstable_wavenumber(p)
    k1, k2 = st.unstable_band(p)
    assert "instability case" in text and re.search(r"case\s*:\s*1\b", text)

    def value(label: str) -> str:
        line = next(x for x in text.splitlines() if x.startswith(label))
        return line.split(":", 1)[1].strip()

    assert float(value("most unstable wavenumber")) == pytest.approx(float(k_star), rel=1e-5)
    assert float(value("growth rate")) == pytest.approx(float(s_max), rel=1e-5)
    band = [float(x) for x in re.findall(r"[-+\d.e]+", value("unstable band")[1:])]
    assert band == pytest.approx([float(k1), float(k2)], rel=1e-5, abs=1e-12)
    assert float(value("chi on macroscopic")) == pytest.approx(
        float(st.chi_spinodal_macroscopic(p)), rel=1e-5)
    assert float(value("chi on patterned")) == pytest.approx(
        float(st.chi_spinodal_patterned(p)), rel=1e-5)


def test_plot_writes_file(tmp_path, capsys):
    path = tmp_path / "dispersion.png"
    assert main([*ARGS, "--plot", str(path)]) == 0
    assert path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(path) in capsys.readouterr().out
    pdf = tmp_path / "stable.pdf"
    assert main(["stability", "--phi-mean", "0.4", "--chi", "1.5", "--json", "--plot",
                 str(pdf)]) == 0
    assert pdf.read_bytes()[:4] == b"%PDF"
    json.loads(capsys.readouterr().out)  # --json output stays pure JSON


@pytest.mark.parametrize(
    "option,value,name",
    [("--phi-mean", "1.5", "phi_mean"), ("--G", "-0.1", "G"), ("--ell", "-2", "ell"),
     ("--phi0", "0", "phi0"), ("--K", "nan", "K")],
)
def test_bad_input_exits_2(capsys, option, value, name):
    args = list(ARGS)
    if option in args:
        args[args.index(option) + 1] = value
    else:
        args += [option, value]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "error" in err and name in err


def test_bad_choice_is_rejected_by_argparse(capsys):
    with pytest.raises(SystemExit) as exc:
        main([*ARGS, "--flux", "C"])
    assert exc.value.code == 2


def test_json_values_are_finite_numbers_or_null(capsys):
    for chi in ("1.0", "2.2", "3.5"):
        assert main(["stability", "--phi-mean", "0.3", "--chi", chi, "--G", "0.02", "--K",
                     "0.02", "--ell", "5", "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        for key, val in out.items():
            if key == "band":
                assert val is None or all(math.isfinite(x) for x in val)
            else:
                assert val is None or math.isfinite(val)
