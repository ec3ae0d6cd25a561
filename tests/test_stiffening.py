"""The strain-stiffening part of the reproduction (beyond the paper): data, figure, report."""

import dataclasses
import math

import numpy as np
import pytest

from gelphase import reproduce as rp
from gelphase import stability as st
from gelphase.reproduce.stiffening import law_parameters, spinodal_shift

from test_reproduce import TINY

TINY_GENT = dataclasses.replace(TINY, stiffening_Jm=(10.0,), stiffening_G=(0.01, 0.1),
                                stiffening_pattern_G=(0.1,))


def test_spinodal_shift_against_the_closed_forms():
    ds = spinodal_shift((10.0, 30.0), G=[1e-3, 0.01, 0.1])
    assert list(ds["law"].values) == ["neo-Hookean", "Gent, Jm = 10", "Gent, Jm = 30"]
    for i, Jm in enumerate((None, 10.0, 30.0)):
        p = law_parameters(Jm)
        for j, G in enumerate((1e-3, 0.01, 0.1)):
            q = p.replace(G=G, K=G)
            assert ds["chi_patterned"].values[i, j] == pytest.approx(
                float(st.chi_spinodal_patterned(q)), rel=1e-12)
    # stiffening moves the spinodal to larger chi, more for smaller Jm
    chi = ds["chi_patterned"].values
    assert np.all(chi[1] > chi[2]) and np.all(chi[2] > chi[0])
    # the modulus above which chi = 3 is stable: at it, growth stops
    for i, Jm in enumerate((None, 10.0, 30.0)):
        G = float(ds["G_stable_at_chi3"].values[i])
        p = law_parameters(Jm)
        assert float(st.most_unstable_wavenumber(p.replace(G=0.98 * G, K=0.98 * G))[1]) > 0
        assert float(st.most_unstable_wavenumber(p.replace(G=1.02 * G, K=1.02 * G))[1]) <= 0
    assert ds["G_stable_at_chi3"].values[1] < ds["G_stable_at_chi3"].values[0]


def test_reproduce_figure_10_end_to_end(tmp_path):
    out = tmp_path / "out"
    result = rp.reproduce(out, TINY_GENT, figures=[10], serial=True, progress=False,
                          log=lambda s: None)
    assert "fig10_strain_stiffening_A" in result["figures"]
    assert (out / "fig10_strain_stiffening_A.png").exists()
    runs = sorted((out / "data" / "tiny" / "fig10_stiffening" / "runs").glob("*/r*.nc"))
    assert len(runs) == 2 * 2  # Jm x G = K points x realisations
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    title = "Beyond the paper: strain-stiffening (Gent) networks"
    assert f"## {title}" in md and title in html
    rows = [line for line in md.splitlines() if line.startswith("| neo-Hookean |")
            or line.startswith("| Gent, Jm = 10 |")]
    assert len(rows) == 2
    # the stiffness ratio column: 1 for neo-Hookean, W''_Gent / W''_NH at J = 2.5 for Jm = 10
    ratio = float(rows[1].split("|")[2])
    p = law_parameters(10.0).replace(G=0.01, K=0.01)
    q = law_parameters(None).replace(G=0.01, K=0.01)
    expected = p.law.stiffness(2.5, tuple(p.law_arguments)) / q.law.stiffness(2.5, tuple(q.law_arguments))
    assert float(rows[0].split("|")[2]) == 1.0
    assert ratio == pytest.approx(expected, abs=0.006)
    assert ratio > 1
    # the swollen phase's limit phi0 / sqrt(1 + Jm)
    assert rows[1].split("|")[-2].strip() == f"{1 / math.sqrt(11):.3f}"
    # a second call recomputes nothing (bands cached)
    messages = []
    rp.reproduce(out, TINY_GENT, figures=[10], serial=True, progress=False, log=messages.append)
    assert not any("stable bands" in m or "to compute" in m for m in messages)


def _synthetic(G, L, lower, eq):
    import xarray as xr

    G = np.asarray(G, float)
    lengths = xr.Dataset({"L_patt_mean": ("G", np.asarray(L, float)),
                          "L_patt_std": ("G", np.full(G.size, 0.1))}, coords={"G": G})
    bands = xr.Dataset({"band_lower": ("G", np.asarray(lower, float)),
                        "period_eq": ("G", np.asarray(eq, float)),
                        "fastest_wavelength": ("G", np.full(G.size, 6.5))}, coords={"G": G})
    return lengths, bands


def test_stiffening_section_states_what_the_numbers_say():
    from gelphase.reproduce.stiffening import stiffening_section

    G = [1e-3, 0.01, 0.1]
    nh = _synthetic(G, [14, 12, 9], [11, 10, 7], [100, 50, 13])
    gent = _synthetic(G, [19, 19, 20], [18, 18, 18], [16, 16, 11])
    spin = spinodal_shift((10.0,), G=G)
    sec = stiffening_section({None: nh[0], 10.0: gent[0]}, {None: nh[1], 10.0: gent[1]}, spin)
    text = " ".join(sec.paragraphs)
    assert "changes from -0.10 (neo-Hookean) to 0.01 (Jm = 10)" in text
    assert "simulations stop near the lower edge" in text and "carries over" in text
    assert "L_patt / lower edge at G = K = 0.01: 1.20, 1.06" in text
    # a law whose runs stop far above the band edge: no trapping claimed
    far = _synthetic(G, [60, 60, 60], [18, 18, 18], [16, 16, 11])
    sec = stiffening_section({None: nh[0], 10.0: far[0]}, {None: nh[1], 10.0: far[1]}, spin)
    text = " ".join(sec.paragraphs)
    assert "do not all stop near the lower edge" in text and "carries over" not in text
    assert [row[0] for row in sec.rows] == ["neo-Hookean", "Gent, Jm = 10"]
