"""Tests of the data behind figures 2, 3 and 5 (gelphase.figures.stability) and of the demo."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from gelphase import stability as st
from gelphase.figures import stability as figs

FLUXES = ["A", "B"]


@pytest.fixture(scope="module", params=FLUXES)
def fig3(request):
    return figs.figure3_data(request.param, num=201)


@pytest.fixture(scope="module", params=FLUXES)
def fig5(request):
    return figs.figure5_data(request.param, num=121)


@pytest.mark.parametrize("flux", FLUXES)
@pytest.mark.parametrize("stress", ["paper", "variational"])
def test_figure2_sets_are_in_their_cases(flux, stress):
    ds = figs.figure2_data(flux, stress, num=801)
    np.testing.assert_array_equal(ds["instability_case"].values, ds["case"].values)
    np.testing.assert_array_equal(ds["case"].values, [1, 2, 3, 4])
    s = ds["s"]
    assert np.all(np.isfinite(s.values)) and np.all(s.isel(k2=0).values == 0)
    u = ds["k2"].values
    # small k: below the lower band edge of case 2 (where case 2 is still decaying)
    k1 = float(ds["k1"].sel(case=2))
    assert k1 > 0 and np.isnan(ds["k1"].sel(case=3)) and ds["k1"].sel(case=1) == 0
    small = (u > 0) & (u < k1**2)
    assert small.sum() >= 5
    # case 1: s > 0 at small k; cases 2-4: s < 0 at small k
    assert np.all(s.sel(case=1).values[small] > 0)
    for case in (2, 3, 4):
        assert np.all(s.sel(case=case).values[small] < 0), case
    # case 2 has positive growth somewhere, 3 and 4 do not
    assert s.sel(case=2).max() > 0
    assert s.sel(case=3).max() <= 0 and s.sel(case=4).max() <= 0
    # case 3 has an interior local maximum on the plotted grid, case 4 is monotone
    d3 = np.diff(s.sel(case=3).values)
    assert np.any((d3[:-1] > 0) & (d3[1:] <= 0))
    assert np.all(np.diff(s.sel(case=4).values) <= 0)
    # the plotted range contains the band and k* of every case
    assert u[-1] > np.nanmax(ds["k2_edge"].values) ** 2
    assert u[-1] > np.max(ds["k_star"].values) ** 2
    fig = figs.figure2_dispersion(ds)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert len(ax.get_lines()) >= 4 and ax.get_legend() is not None
    assert "k^2" in ax.get_xlabel() and "s" in ax.get_ylabel()
    assert len(ax.child_axes) == 1  # the inset


def test_figure3_data(fig3):
    ds = fig3
    flux = ds.attrs["flux"]
    A = ds["chi_spinodal_A"]
    assert np.all(np.isfinite(A.values))
    # G = K = 0 is the Flory-Huggins spinodal
    phi = ds["phi_mean"].values
    np.testing.assert_allclose(A.sel(stiffness_A=0.0), 0.5 * (1 / phi + 1 / (1 - phi)))
    # spinodal chi rises with G = K at every phi (the unstable region shrinks)
    assert np.all(np.diff(A.values, axis=0) > 0)
    B = ds["chi_spinodal_B"]
    assert np.all(np.diff(B.values, axis=1) > 0)
    assert B.sizes["phi_mean_B"] == 6
    # k* at chi = 2.5, phi = 0.4 falls with G = K and reaches 0 at the spinodal
    k = ds["k_star"].values
    finite = np.isfinite(k)
    assert finite[0] and np.all(np.diff(k[finite]) < 0)
    coef = st.dispersion_coefficients(phi_mean=0.4, chi=2.5)
    assert k[0] == pytest.approx(np.sqrt(float(coef.Df) / 2))
    g_spin = st.stiffness_spinodal_macroscopic(phi_mean=0.4, chi=2.5, flux=flux)
    g = ds["stiffness"].values
    np.testing.assert_array_equal(finite, g < g_spin)
    # form A: the stiff network (0.035) is beyond the spinodal, form B: not
    assert (g_spin < 0.035) == (flux == "A")
    fig = figs.figure3_local_lsa(ds)
    assert len(fig.axes) >= 4  # two panels, a twin axis, colour bars
    labels = " ".join(ax.get_xlabel() + ax.get_ylabel() for ax in fig.axes)
    assert r"\chi" in labels and "G = K" in labels and "k_*" in labels


def test_figure5_data(fig5):
    ds = fig5
    flux = ds.attrs["flux"]
    macro, pat = ds["chi_macro_A"], ds["chi_patterned_A"]
    assert np.all(np.isfinite(macro.values))
    # patterned spinodal lies below the macroscopic one wherever it exists; it exists for
    # every G = K shown at ell = 2
    ok = np.isfinite(pat.values)
    assert np.all(ok.any(axis=1))
    assert np.all(pat.values[ok] < macro.values[ok])
    assert np.all(np.diff(macro.values, axis=0) > 0)
    # both spinodals rise with G = K
    common = ok.all(axis=0)
    assert np.all(np.diff(pat.values[:, common], axis=0) > 0)
    # the k* shading lives exactly in the unstable region (cases 1, 2), with k* > 0
    kmap, case = ds["k_star_map"].values, ds["case_map"].values
    np.testing.assert_array_equal(np.isfinite(kmap), case <= 2)
    assert np.all(kmap[np.isfinite(kmap)] > 0)
    assert np.any(case == 2) and np.any(case == 1)
    # panel B: patterned spinodal falls with ell (non-locality promotes instability)
    pb = ds["chi_patterned_B"]
    g = ds["stiffness"].values
    valid = np.all(np.isfinite(pb.values), axis=0) & (g > 0.02)
    assert valid.sum() > 10
    assert np.all(np.diff(pb.values[:, valid], axis=0) < 0)
    assert np.all(pb.values[:, valid] < ds["chi_macro_B"].values[valid])
    # k* at chi = 2.5, ell = 2 stays finite up to the patterned spinodal
    k = ds["k_star"].values
    finite = np.isfinite(k)
    g_pat = st.stiffness_spinodal_patterned(phi_mean=0.4, chi=2.5, ell=2.0, flux=flux)
    np.testing.assert_array_equal(finite, g < g_pat)
    assert np.nanmin(k) > 0.3
    fig = figs.figure5_nonlocal_lsa(ds)
    assert len(fig.axes) >= 4


def test_figure_functions_compute_their_data():
    fig = figs.figure2_dispersion(flux="B", stress="variational")
    assert isinstance(fig, Figure)
    assert "flux B" in fig.axes[0].get_title()


def test_demo_writes_all_figures(tmp_path, capsys, monkeypatch):
    """``gelphase demo`` (an alias of ``reproduce --scale demo``) writes every figure and the report."""
    from gelphase import reproduce as rp
    from gelphase.cli import main

    def quick(*args, flux="A", stress="paper", **kwargs):
        fig = Figure(figsize=(1, 1))
        fig.add_subplot().plot([0, 1], [0, 1])
        return fig

    for name in ("figure2_dispersion", "figure3_local_lsa", "figure5_nonlocal_lsa"):
        monkeypatch.setattr(figs, name, quick)
    from test_reproduce import TINY

    monkeypatch.setitem(rp.SCALES, "demo", TINY)
    out_dir = tmp_path / "out"
    assert main(["demo", "-o", str(out_dir), "--quiet", "--serial"]) == 0
    out = capsys.readouterr().out
    names = {p.name for p in out_dir.iterdir()}
    stems = [f"{stem}_{flux}" for stem in ("fig2_dispersion", "fig3_local_lsa", "fig5_nonlocal_lsa")
             for flux in "AB"]
    stems += [f"{stem}_A" for stem in ("fig4_local_coarsening", "fig6_nonlocal_stress",
                                       "fig7_nonlocal_dynamics", "fig8_nonlocal_coarsening",
                                       "fig9_pattern_selection")]
    stems += ["fig11_two_dimensions"]
    expected = {f"{stem}.{ext}" for stem in stems for ext in ("png", "pdf")}
    expected |= {"report.md", "report.html"}
    assert expected <= names
    assert str(out_dir) in out and "report" in out
