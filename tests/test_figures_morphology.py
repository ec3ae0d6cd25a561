"""The morphology map and the 2D pattern length, drawn from synthetic collated sweeps."""

import json

import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import QuadMesh

from gelphase.figures.morphology import (
    MORPHOLOGY_STYLE,
    morphology_map,
    pattern_length_2d,
    spinodal_stiffness,
)
from gelphase.parameters import ParameterError
from gelphase.twod import stability as st2
from gelphase.twod.analysis import MORPHOLOGIES

PHI = np.array([0.25, 0.35, 0.45, 0.55])
G = np.array([0.001, 0.01, 0.1])
ELL = np.array([2.0, 0.0])
TIMES = np.array([0.0, 100.0, 300.0])
CHI = 3.0

# the morphology code of each (phi_mean, G) cell at t_end for ell = 2; -1: no complete run
CODES = np.array([[0, 0, -1],
                  [1, 1, 0],
                  [4, 3, 1],
                  [2, 4, 1]], np.int8)


def collated_2d():
    """A collated sweep over 2D runs (dims ell, phi_mean, G, realisation, time), as collate
    writes it, with known morphologies: CODES for ell = 2, all droplets for ell = 0."""
    shape = (ELL.size, PHI.size, G.size)
    mode = np.empty(shape + (TIMES.size,), np.int8)
    mode[..., 0] = 0  # the initial noise is uniform
    mode[0, ..., 1:] = CODES[..., None]
    mode[1, ..., 1:] = 1
    mode[0][CODES == -1] = -1  # at every time
    fraction = np.ones(mode.shape)
    fraction[0, 1, 1, -1] = 0.5  # phi_mean = 0.35, G = 0.01: one of two realisations
    length = np.where(mode[..., -1] > 0, 7.0 + 0.1 * np.arange(np.prod(shape)).reshape(shape), np.nan)
    length[0, 2, 0] = np.nan  # bicontinuous, still coarsening
    rng = np.random.default_rng(3)
    wavelength = 6.0 + rng.random(shape + (2, TIMES.size))
    wavelength[0, 0] = np.nan  # uniform: no characteristic length
    arrested = np.isfinite(length).astype(float)
    return xr.Dataset(
        {
            "morphology_mode": (("ell", "phi_mean", "G", "time"), mode),
            "morphology_fraction": (("ell", "phi_mean", "G", "time"), fraction),
            "arrested_length_mean": (("ell", "phi_mean", "G"), length),
            "arrested_mean": (("ell", "phi_mean", "G"), arrested),
            "peak_wavelength": (("ell", "phi_mean", "G", "realisation", "time"), wavelength),
            "status": (("ell", "phi_mean", "G", "realisation"), np.ones(shape + (2,), np.int8)),
        },
        coords={"ell": ELL, "phi_mean": PHI, "G": G, "K": ("G", G), "realisation": [0, 1],
                "time": TIMES},
        attrs={"dims": 2, "base": "isotropic", "couple_modulus": 1.0,
               "sweep": json.dumps({"parameters": {"chi": CHI, "stress": "variational"}}),
               "axes": json.dumps({"ell": ["ell"], "phi_mean": ["phi_mean"], "G": ["G", "K"]})},
    )


def collated_1d():
    """A collated sweep over 1D runs (dims ell, G, realisation, time)."""
    G1 = np.array([0.001, 0.003, 0.01])
    rng = np.random.default_rng(4)
    lengths = 5.0 + rng.random((2, G1.size, 3, 2))
    return xr.Dataset(
        {
            "pattern_length": (("ell", "G", "realisation", "time"), lengths),
            "droplet_count": (("ell", "G", "realisation", "time"), np.ones(lengths.shape)),
            "status": (("ell", "G", "realisation"), np.ones(lengths.shape[:-1], np.int8)),
        },
        coords={"ell": [0.0, 2.0], "G": G1, "K": ("G", G1), "realisation": [0, 1, 2],
                "time": [0.0, 1e4]},
        attrs={"dims": 1, "sweep": json.dumps({"parameters": {"chi": CHI, "phi_mean": 0.45}}),
               "axes": json.dumps({"ell": ["ell"], "G": ["G", "K"]})},
    )


def lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_morphology_map_puts_each_kind_in_its_cell():
    fig = morphology_map(collated_2d(), ell=2.0)
    ax = fig.axes[0]
    drawn = lines(ax)
    for code, kind in enumerate(MORPHOLOGIES):
        i, j = np.nonzero(CODES == code)
        if i.size == 0:
            assert kind not in drawn
            continue
        line = drawn[kind]
        assert line.get_marker() == MORPHOLOGY_STYLE[kind]["marker"]
        got = sorted(zip(line.get_xdata(), line.get_ydata()))
        assert got == sorted(zip(PHI[i], G[j]))
    # the cells: one per point, coloured by its code (masked without a complete run)
    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    cells = mesh.get_array()
    assert cells.shape == (G.size, PHI.size)
    np.testing.assert_array_equal(cells.mask, (CODES == -1).T)
    np.testing.assert_array_equal(cells.filled(-1), CODES.T)
    # annotations: the arrested length, and the fraction where realisations disagree
    texts = {(round(t.xy[0], 6), round(t.xy[1], 6)): t.get_text() for t in ax.texts}
    ds = collated_2d().sel(ell=2.0)
    for i, j in np.ndindex(CODES.shape):
        value = float(ds.arrested_length_mean[i, j])
        text = texts.get((PHI[i], G[j]), "")
        assert (f"{value:.3g}" in text) == np.isfinite(value)
    assert texts[(0.35, 0.01)].endswith("50%")
    # the legend names the kinds drawn and the spinodal
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == [m for m in MORPHOLOGIES if (CODES == MORPHOLOGIES.index(m)).any()] + ["2D spinodal"]
    # at an earlier output time every point is uniform
    early = lines(morphology_map(collated_2d(), ell=2.0, time=0).axes[0])
    assert len(early["uniform"].get_xdata()) == CODES.size - 1


@pytest.mark.parametrize("ell", [2.0, 0.0])
def test_morphology_map_draws_the_2d_spinodal(ell):
    ax = morphology_map(collated_2d(), ell=ell).axes[0]
    line = lines(ax)["2D spinodal"]
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    ok = np.isfinite(y)
    assert ok.sum() > 20
    # every point of the curve is on the spinodal of twod.stability: chi_sp(phi, G = K) = chi
    chi_sp = st2.chi_spinodal_patterned(phi_mean=x[ok], G=y[ok], K=y[ok], ell=ell, chi=CHI,
                                        stress="variational", base="isotropic", couple_modulus=1.0)
    np.testing.assert_allclose(chi_sp, CHI, rtol=1e-9)
    # unstable below the curve, stable above it
    for factor, unstable in ((0.8, True), (1.25, False)):
        _, s = st2.most_unstable_wavenumber(phi_mean=x[ok], G=factor * y[ok], K=factor * y[ok],
                                            ell=ell, chi=CHI, base="isotropic")
        assert np.all((np.asarray(s) > 0) == unstable)
    # the curve spans the map, and is missing only where the spinodal leaves the G range
    lo, hi = ax.get_ylim()
    assert np.all((y[ok] >= lo) & (y[ok] <= hi))
    chi_lo = st2.chi_spinodal_patterned(phi_mean=x[~ok], G=lo, K=lo, ell=ell, base="isotropic")
    chi_hi = st2.chi_spinodal_patterned(phi_mean=x[~ok], G=hi, K=hi, ell=ell, base="isotropic")
    assert np.all((chi_lo >= CHI) | (chi_hi <= CHI))


def test_confined_base_takes_the_most_unstable_direction():
    ds = collated_2d().assign_attrs(base="confined")
    line = lines(morphology_map(ds, ell=2.0).axes[0])["2D spinodal"]
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    ok = np.isfinite(y)
    assert ok.sum() > 20
    angles = np.linspace(0.0, np.pi / 2, 91)[:, None]
    chi_sp = st2.chi_spinodal_patterned(phi_mean=x[ok], G=y[ok], K=y[ok], ell=2.0, angle=angles,
                                        base="confined", couple_modulus=1.0)
    np.testing.assert_allclose(chi_sp.min(axis=0), CHI, rtol=1e-9)
    # 2 pi / k* of the fastest direction
    ax = pattern_length_2d(ds, phi_mean=0.45, ell=2.0).axes[0]
    dashed = next(l for l in ax.get_lines() if l.get_linestyle() == "--")
    g = np.asarray(dashed.get_xdata(), float)
    k, s = st2.most_unstable_wavenumber(phi_mean=0.45, G=g, K=g, ell=2.0, chi=CHI, angle=angles,
                                        base="confined", couple_modulus=1.0, frame="lab")
    fastest = np.take_along_axis(k, np.argmax(s, axis=0)[None], axis=0)[0]
    np.testing.assert_allclose(dashed.get_ydata(), 2 * np.pi / fastest, rtol=1e-9)


def test_spinodal_stiffness_with_an_untied_K():
    phi = np.array([0.3, 0.4, 0.5])
    G_sp = spinodal_stiffness(phi, (1e-4, 10.0), {"chi": CHI, "ell": 2.0, "K": 0.01},
                              base="isotropic", couple_modulus=1.0)
    chi_sp = st2.chi_spinodal_patterned(phi_mean=phi, G=G_sp, K=0.01, ell=2.0, base="isotropic")
    np.testing.assert_allclose(chi_sp, CHI, rtol=1e-9)


def test_pattern_length_2d_against_the_linear_wavelength_and_1d():
    ds = collated_2d()
    one_d = collated_1d()
    ax = pattern_length_2d(ds, one_d, phi_mean=0.45).axes[0]
    drawn = lines(ax)
    for ell in ELL:
        d = ds.sel(ell=ell, phi_mean=0.45).isel(time=-1)
        mean = d.peak_wavelength.mean("realisation").values
        arrested = d.arrested_mean.values == 1
        label = f"2D, $\\ell = {ell:g}$"
        line = drawn[label]
        # the first (labelled) points are the arrested ones: filled
        np.testing.assert_allclose(line.get_xdata(), G[arrested])
        np.testing.assert_allclose(line.get_ydata(), mean[arrested])
        # 2 pi / k* of the 2D stability analysis (lab frame), where the state is unstable
        dashed = next(l for l in ax.get_lines() if l.get_linestyle() == "--"
                      and l.get_color() == line.get_color())
        g = np.asarray(dashed.get_xdata(), float)
        k, s = st2.most_unstable_wavenumber(phi_mean=0.45, G=g, K=g, ell=ell, chi=CHI,
                                            base="isotropic", frame="lab")
        expected = np.where(s > 0, 2 * np.pi / np.where(k > 0, k, 1.0), np.nan)
        np.testing.assert_allclose(dashed.get_ydata(), expected, rtol=1e-12)
        assert g[0] == G[0] and g[-1] == G[-1]
        # the 1D sweep at the same ell: its mean L_patt at t_end
        one = drawn[f"1D, $\\ell = {ell:g}$"]
        ref = one_d.sel(ell=ell).isel(time=-1).pattern_length.mean("realisation")
        np.testing.assert_allclose(one.get_ydata(), ref.values)
        np.testing.assert_allclose(one.get_xdata(), one_d.G.values)
    # one ell only: one series, labelled 2D
    single = lines(pattern_length_2d(ds, phi_mean=0.45, ell=2.0).axes[0])
    assert "2D" in single and "$2\\pi/k_*$ (2D linear)" in single


def test_bad_input_names_the_parameter_and_what_was_expected():
    ds, one_d = collated_2d(), collated_1d()
    with pytest.raises(ParameterError, match=r"^collated \(dims ell, G, realisation, time\) is a "
                       r"collated sweep over 1D runs: morphology_map needs a collated sweep over 2D runs"):
        morphology_map(one_d, ell=2.0)
    with pytest.raises(ParameterError, match=r"^collated \(dims ell, G, realisation, time\) is a "
                       "collated sweep over 1D runs: pattern_length_2d needs"):
        pattern_length_2d(one_d)
    with pytest.raises(ParameterError, match="^one_d is a dataset with dims .*: pattern_length_2d "
                       "needs for one_d a collated sweep over 1D runs"):
        pattern_length_2d(ds, ds, phi_mean=0.45)
    with pytest.raises(ParameterError, match="^collated = list object is not a dataset"):
        morphology_map([1, 2])
    with pytest.raises(ParameterError, match=r"collated has a dimension ell with several values "
                       r"\(2, 0\): morphology_map draws the dimensions phi_mean, G.*ell=\.\.\."):
        morphology_map(ds)
    with pytest.raises(ParameterError, match=r"ell = 1.0 is not a value of collated: choose one of 2, 0"):
        morphology_map(ds, ell=1.0)
    with pytest.raises(ParameterError, match="chi = 3: collated has no dimension chi"):
        morphology_map(ds, ell=2.0, chi=3)
    with pytest.raises(ParameterError, match=r"time = 3 is out of range"):
        morphology_map(ds, ell=2.0, time=3)
    with pytest.raises(ParameterError, match=r"^collated has the dimensions ell \(2, 0\) and phi_mean "
                       r"\(0.25, .*0.55\) with several values: pattern_length_2d draws one curve.*"
                       r"pattern_length_2d\(collated, phi_mean=\.\.\.\)"):
        pattern_length_2d(ds)
    with pytest.raises(ParameterError, match="has no dimension phi_mean: morphology_map needs a sweep "
                       "with the axes phi_mean and G"):
        morphology_map(ds.isel(phi_mean=0), ell=2.0)


def test_pattern_length_2d_draws_no_length_for_a_uniform_point():
    """A uniform field's structure factor still peaks somewhere (noise): a point whose most
    frequent morphology is uniform has no pattern length and is not drawn, whatever its
    peak_wavelength."""
    def marker_xs(ds):
        ax = pattern_length_2d(ds, phi_mean=0.45, ell=2.0).axes[0]
        return np.concatenate([np.asarray(l.get_xdata(), float) for l in ax.get_lines()
                               if l.get_linestyle() == "None"])

    ds = collated_2d()
    assert np.any(np.isclose(marker_xs(ds), G[0]))  # drawn while it has a pattern
    mode = ds.morphology_mode.values.copy()
    i = int(np.flatnonzero(np.isclose(ds.phi_mean.values, 0.45))[0])
    mode[0, i, 0, -1] = 0  # ell = 2, phi_mean = 0.45, the softest G: uniform at t_end
    ds["morphology_mode"] = (ds.morphology_mode.dims, mode)
    assert np.isfinite(ds.peak_wavelength.values[0, i, 0, :, -1]).all()
    xs = marker_xs(ds)
    assert xs.size > 0 and not np.any(np.isclose(xs, G[0]))


def test_pattern_length_2d_marks_points_that_reached_the_cells_size():
    """Points whose pattern has one domain of each phase at the drawn time (mean counts) are
    triangles, apart from the circles of patterns with several domains, with their own legend
    entry; without counts in the dataset every point is a circle."""
    from gelphase.twod.analysis import cell_sized

    ds = collated_2d()
    shape = (ELL.size, PHI.size, G.size, TIMES.size)
    solvent, network = np.full(shape, 3.0), np.full(shape, 4.0)
    solvent[0, 2, 1:, -1] = network[0, 2, 1:, -1] = 1.0  # ell 2, phi 0.45, G 0.01 and 0.1: one each
    network[0, 2, 0, -1] = 1.0  # G 1e-3: one network-rich domain but 3 solvent-rich ones
    dims = ("ell", "phi_mean", "G", "time")
    ds["domain_count_mean"], ds["network_domain_count_mean"] = (dims, solvent), (dims, network)
    ax = pattern_length_2d(ds, phi_mean=0.45, ell=2.0).axes[0]
    mean = ds.sel(ell=2.0, phi_mean=0.45).isel(time=-1).peak_wavelength.mean("realisation").values
    circles = [l for l in ax.get_lines() if l.get_marker() == "o"]
    triangles = [l for l in ax.get_lines() if l.get_marker() == "^" and len(l.get_xdata())]
    assert [list(l.get_xdata()) for l in triangles] == [[0.01, 0.1]]
    np.testing.assert_allclose(triangles[0].get_ydata(), mean[1:])
    assert sorted(x for l in circles for x in l.get_xdata()) == [0.001]
    assert "one domain per phase (the cell's size)" in lines(ax)
    # at an earlier time the counts are several: no triangle
    early = pattern_length_2d(ds, phi_mean=0.45, ell=2.0, time=1).axes[0]
    assert not [l for l in early.get_lines() if l.get_marker() == "^"]
    np.testing.assert_array_equal(cell_sized([1.0, 1.0, 2.0, np.nan], [0.0, 1.0, 1.0, 1.0]),
                                  [True, True, False, False])
