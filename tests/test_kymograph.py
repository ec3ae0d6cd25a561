"""Tests of gelphase.figures.kymograph: the drawn data are the requested part of the run."""

from __future__ import annotations

import io

import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import QuadMesh
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from gelphase.figures.kymograph import kymograph, kymograph_figure, profile_figure

DX = 0.5
N = 64
X = np.arange(N) * DX
TIMES = np.array([0.0, 1.0, 10.0, 100.0, 1000.0])


@pytest.fixture
def run() -> xr.Dataset:
    rng = np.random.default_rng(7)
    phi = 0.4 + 0.1 * rng.standard_normal((TIMES.size, N))
    sigma = 0.02 * rng.standard_normal((TIMES.size, N))
    return xr.Dataset(
        {"phi": (("time", "x"), phi), "sigma": (("time", "x"), sigma)},
        coords={"time": TIMES, "x": X},
        attrs={"L": N * DX, "dx": DX, "phi_mean": 0.4},
    )


def mesh_of(ax) -> QuadMesh:
    meshes = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 1
    return meshes[0]


def test_kymograph_window_data_edges_and_colorbar(run):
    window = (5.0, 12.0)
    ax = kymograph(run, "phi", window=window)
    mesh = mesh_of(ax)
    keep = (X >= 5.0) & (X <= 12.0)
    expected = run["phi"].values[1:, keep]  # t = 0 cannot be shown on a log axis
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(expected.shape), expected)
    corners = mesh.get_coordinates()  # (T + 1, nx + 1, 2)
    assert corners.shape == (expected.shape[0] + 1, expected.shape[1] + 1, 2)
    np.testing.assert_allclose(corners[0, :, 0], np.append(X[keep] - DX / 2, X[keep][-1] + DX / 2))
    # geometric midpoints between the output times 1, 10, 100, 1000
    np.testing.assert_allclose(corners[:, 0, 1], 10.0 ** np.array([-0.5, 0.5, 1.5, 2.5, 3.5]))
    assert ax.get_yscale() == "log"
    assert mesh.colorbar is not None
    assert mesh.colorbar.ax.get_ylabel() == r"$\phi$"
    assert ax.get_xlabel() == r"$x$" and ax.get_ylabel() == r"$t$"


def test_kymograph_linear_time_whole_domain_on_given_axes(run):
    fig = Figure()
    ax = fig.add_subplot()
    assert kymograph(run, "sigma", ax=ax, log_time=False) is ax
    mesh = mesh_of(ax)
    expected = run["sigma"].values
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(expected.shape), expected)
    t_edges = mesh.get_coordinates()[:, 0, 1]
    np.testing.assert_allclose(t_edges, [-0.5, 0.5, 5.5, 55.0, 550.0, 1450.0])
    assert ax.get_yscale() == "linear"
    assert mesh.colorbar.ax.get_ylabel() == r"$\sigma$"


def test_kymograph_transposed_input_and_bad_window(run):
    ax = kymograph(run.transpose("x", "time"), "phi", window=(0.0, 3.0))
    expected = run["phi"].values[1:, :7]
    np.testing.assert_array_equal(
        np.asarray(mesh_of(ax).get_array()).reshape(expected.shape), expected
    )
    with pytest.raises(ValueError):
        kymograph(run, window=(10.0, 5.0))
    with pytest.raises(ValueError):
        kymograph(run, window=(100.0, 200.0))


def test_kymograph_figure_phi_above_sigma(run):
    fig = kymograph_figure(run, window=(2.0, 20.0))
    assert isinstance(fig, Figure)
    image_axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(image_axes) == 2
    top, bottom = image_axes
    keep = (X >= 2.0) & (X <= 20.0)
    for ax, field in ((top, "phi"), (bottom, "sigma")):
        expected = run[field].values[1:, keep]
        mesh = mesh_of(ax)
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(expected.shape), expected)
        assert mesh.colorbar.ax.get_ylabel() == {"phi": r"$\phi$", "sigma": r"$\sigma$"}[field]
    fig.savefig(io.BytesIO(), format="png")  # renders with Agg
    assert top.get_position().y0 > bottom.get_position().y0


def test_profile_figure_two_curves(run):
    fig = profile_figure(run, window=(4.0, 10.0))
    phi_ax, sigma_ax = fig.axes
    keep = (X >= 4.0) & (X <= 10.0)
    (phi_line,) = phi_ax.lines
    (sigma_line,) = sigma_ax.lines
    np.testing.assert_array_equal(phi_line.get_xdata(), X[keep])
    np.testing.assert_array_equal(phi_line.get_ydata(), run["phi"].values[-1, keep])
    np.testing.assert_array_equal(sigma_line.get_xdata(), X[keep])
    np.testing.assert_array_equal(sigma_line.get_ydata(), run["sigma"].values[-1, keep])
    assert to_rgba(phi_line.get_color()) == to_rgba("C0")
    assert to_rgba(sigma_line.get_color()) == to_rgba("C1")
    assert phi_ax.get_ylabel() == r"$\phi$" and sigma_ax.get_ylabel() == r"$\sigma$"
    fig.savefig(io.BytesIO(), format="png")


def test_profile_figure_time_selection(run):
    by_index = profile_figure(run, time=2)
    np.testing.assert_array_equal(by_index.axes[0].lines[0].get_ydata(), run["phi"].values[2])
    nearest = profile_figure(run, time=80.0)  # nearest output time is 100
    np.testing.assert_array_equal(nearest.axes[1].lines[0].get_ydata(), run["sigma"].values[3])


def test_profile_title_names_the_time(run):
    fig = profile_figure(run)  # last output, t = 1000
    assert fig.axes[0].get_title() == r"$t = 10^{3}$"
