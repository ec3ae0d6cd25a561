"""Figures 4, 6, 7, 8 and 9 at a tiny scale: the data behind each figure, not the pixels."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from gelphase import reproduce as rp
from gelphase.figures import paper as pf

from test_reproduce import TINY


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A tiny reproduction of figures 4, 6, 7, 8 (2 realisations), computed once."""
    out = tmp_path_factory.mktemp("repro")
    rp.reproduce(out, TINY, figures=[4, 6, 7, 8], serial=True, progress=False, log=lambda s: None)
    return out, out / "data" / "tiny"


def _lines(fig: Figure):
    return [line for ax in fig.axes for line in ax.get_lines()]


def test_figure4_data_and_curves(tiny):
    out, data = tiny
    runs = rp.load_runs(data / "fig4_kymographs")
    assert {(c["flux"], c["G"]) for c, _ in runs} == {(f, g) for f in "AB" for g in (0.01, 0.035)}
    for _, run in runs:
        assert np.isfinite(run["phi"].values).all()  # fields kept at every output time
    counts = rp.load_collated(data / "fig4_counts")
    mean = counts["droplet_count"].sel(flux="A").mean("realisation")
    assert np.isfinite(mean).all()
    # droplets are phase-separated domains: none in the initial noise, and once the count has
    # risen at the onset it does not rise again after its maximum (coarsening)
    assert np.all(mean.isel(time=0).values == 0) and float(mean.isel(time=-1).max()) > 0
    for series in mean.values.reshape(-1, mean.sizes["time"]):
        peak = int(np.argmax(series))
        assert np.all(np.diff(series[peak:]) <= 0.5 + 1e-9)
    fig = pf.figure4(runs, counts, window=(0.0, 40.0))
    assert len(fig.axes) >= 4  # three kymographs (+ colour bars) and panel B
    curves = _lines(fig)
    assert len(curves) == counts.sizes["G"]
    assert all(np.isfinite(np.asarray(c.get_ydata(), float)).all() for c in curves)
    assert (out / "fig4_local_coarsening_A.png").exists() and (out / "fig4_local_coarsening_A.pdf").exists()


def test_figure6_profiles(tiny):
    out, data = tiny
    prof = rp.load_collated(data / "fig6_profiles")
    assert "phi_final" in prof and "sigma_final" in prof
    phi = prof["phi_final"].sel(flux="A").isel(realisation=0)
    assert np.isfinite(phi).all() and float(phi.mean("x").min()) == pytest.approx(0.4, abs=1e-6)
    fig = pf.figure6(prof, window=(0.0, 40.0))
    curves = _lines(fig)
    assert len(curves) == 2 * prof.sizes["ell"]  # phi and sigma per ell
    assert all(np.isfinite(np.asarray(c.get_ydata(), float)).all() for c in curves)


def test_figure7_kymographs(tiny):
    out, data = tiny
    runs = rp.load_runs(data / "fig7_kymographs")
    fig = pf.figure7(runs, window=(0.0, 40.0))
    from matplotlib.collections import QuadMesh

    meshes = [coll for ax in fig.axes if ax.get_label() != "<colorbar>"
              for coll in ax.collections if isinstance(coll, QuadMesh)]
    assert len(meshes) == 2 * len(TINY.G_kymograph_nonlocal)
    for mesh in meshes:
        assert np.isfinite(np.asarray(mesh.get_array(), float)).all()


def test_figure8_and_pattern_table(tiny):
    out, data = tiny
    ds = rp.load_collated(data / "fig8_coarsening")
    fig = pf.figure8(ds)
    ax_a, ax_b = fig.axes[:2]
    assert len(ax_a.get_lines()) == ds.sizes["G"]
    for line in ax_a.get_lines():
        y = np.asarray(line.get_ydata(), float)
        assert np.isfinite(y[-1]) and y[-1] > 0
    table = pf.lpatt_table(ds)
    assert set(table.data_vars) == {"L_patt_mean", "L_patt_std"}
    assert np.isfinite(table["L_patt_mean"]).any()
    # the pattern-selection figure accepts the table
    from gelphase.figures.patterns import pattern_selection_figure
    import xarray as xr

    pdata = xr.Dataset({"period_eq": ("G", [30.0, 12.0]), "band_lower": ("G", [8.0, 7.0]),
                        "band_upper": ("G", [150.0, 20.0]), "band_upper_open": ("G", [1, 0]),
                        "fastest_wavelength": ("G", [6.5, 6.6])}, coords={"G": [0.01, 0.1]})
    assert isinstance(pattern_selection_figure(pdata, sweeps=table), Figure)


def test_report_of_tiny_run(tiny):
    out, _ = tiny
    text = (out / "report.md").read_text()
    assert "Scale:** `tiny`" in text
    assert "flux forms disagree" in text.lower() or "disagree" in text
    html = (out / "report.html").read_text()
    assert "<img src='fig4_local_coarsening_A.png'" in html
