"""Tests of gelphase.figures.twod and ``gelphase plot`` on 2D files: the pictures are drawn on the
deformed grid, closed periodically, at the requested times; movies have the requested frames."""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr
from matplotlib import animation
from matplotlib.collections import LineCollection, QuadMesh
from matplotlib.figure import Figure
from PIL import Image

from gelphase import ParameterError, simulate
from gelphase.cli import main
from gelphase.figures import twod
from gelphase.figures.twod import movie, movie_writer, snapshot, snapshot_strip
from gelphase.twod.model import principal_stretches

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
L = (16.0, 8.0)  # not square: a swap of the axes would show
TIMES = [0.0, 0.5, 1.0, 2.0]


@pytest.fixture(scope="module", params=["isotropic", "confined"])
def run(request, tmp_path_factory):
    """A tiny real run (16 x 8 points, 4 output times) in each base state, and its file."""
    path = tmp_path_factory.mktemp(request.param) / "run2d.nc"
    ds = simulate(PARAMS, L=L, dx=1.0, times=TIMES, seed=3, noise=0.05, base=request.param,
                  output=path, progress=False)
    return ds, path


def synthetic(times, shape=(8, 6), mu=(1.5, 0.8), amplitude=0.3) -> xr.Dataset:
    """A dataset laid out as a 2D run's: periodic displacement, phi varying in time."""
    N1, N2 = shape
    L1, L2 = float(N1), float(N2)
    X, Y = np.arange(N1) * 1.0, np.arange(N2) * 1.0
    XX, YY = np.meshgrid(X, Y, indexing="ij")
    t = np.asarray(times, dtype=float)
    ramp = (np.arange(t.size) + 1.0)[:, None, None]
    u1 = amplitude * np.sin(2 * np.pi * YY / L2) * np.cos(2 * np.pi * XX / L1)
    u2 = amplitude * np.sin(2 * np.pi * XX / L1)
    phi = 0.4 + 0.01 * ramp * np.cos(2 * np.pi * XX / L1) * np.cos(2 * np.pi * YY / L2)
    dims = ("time", "X", "Y")
    return xr.Dataset(
        {"phi": (dims, phi), "x": (dims, np.broadcast_to(mu[0] * XX + u1, phi.shape).copy()),
         "y": (dims, np.broadcast_to(mu[1] * YY + u2, phi.shape).copy())},
        coords={"time": t, "X": X, "Y": Y},
        attrs={"dims": 2, "Fbar": np.array(mu), "L1": L1, "L2": L2},
    )


def one_d() -> xr.Dataset:
    x = np.arange(8.0)
    return xr.Dataset({"phi": (("time", "x"), np.full((2, 8), 0.4)),
                       "sigma": (("time", "x"), np.zeros((2, 8)))},
                      coords={"time": [0.0, 1.0], "x": x}, attrs={"L": 8.0, "dx": 1.0})


def mesh_of(ax) -> QuadMesh:
    meshes = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 1
    return meshes[0]


# ---------------------------------------------------------------------------- snapshot
def test_snapshot_mesh_is_the_deformed_grid_closed_by_the_current_period(run):
    ds, _ = run
    base = ds.attrs["base"]
    mu1, mu2 = (float(m) for m in principal_stretches(base, ds.attrs["J_mean"]))
    L1, L2 = L
    x, y, phi = (ds[v].isel(time=-1).values for v in ("x", "y", "phi"))
    ax = snapshot(ds)
    mesh = mesh_of(ax)
    nodes = mesh.get_coordinates()
    N1, N2 = x.shape
    assert (N1, N2) == (16, 8) and nodes.shape == (N1 + 1, N2 + 1, 2)
    # the nodes are the stored current positions ...
    np.testing.assert_array_equal(nodes[:N1, :N2, 0], x)
    np.testing.assert_array_equal(nodes[:N1, :N2, 1], y)
    # ... closed by the first row / column shifted by one current period
    np.testing.assert_allclose(nodes[N1, :N2, 0], x[0] + mu1 * L1, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(nodes[N1, :N2, 1], y[0])
    np.testing.assert_array_equal(nodes[:N1, N2, 0], x[:, 0])
    np.testing.assert_allclose(nodes[:N1, N2, 1], y[:, 0] + mu2 * L2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(nodes[N1, N2], [x[0, 0] + mu1 * L1, y[0, 0] + mu2 * L2])
    # the mesh spans the current cell mu L, not the reference cell
    np.testing.assert_allclose(nodes[-1, :, 0] - nodes[0, :, 0], mu1 * L1)
    np.testing.assert_allclose(nodes[:, -1, 1] - nodes[:, 0, 1], mu2 * L2)
    if base == "confined":
        assert (mu1, mu2) == (2.5, 1.0)
    else:
        assert mu1 == mu2 == pytest.approx(np.sqrt(2.5))
    np.testing.assert_array_equal(ds.attrs["Fbar"], [mu1, mu2])
    # the deformed grid is not the reference grid, nor the uniformly stretched one
    XX, YY = np.meshgrid(ds.X.values, ds.Y.values, indexing="ij")
    assert np.abs(nodes[:N1, :N2, 0] - XX).max() > 1.0
    assert np.abs(nodes[:N1, :N2, 0] - mu1 * XX).max() > 1e-3
    assert np.abs(nodes[:N1, :N2, 1] - mu2 * YY).max() > 1e-3
    # values: phi at the nodes, wrapped likewise
    values = np.asarray(mesh.get_array()).reshape(N1 + 1, N2 + 1)
    np.testing.assert_array_equal(values, np.pad(phi, ((0, 1), (0, 1)), mode="wrap"))
    assert values.size == nodes.shape[0] * nodes.shape[1]  # values at the nodes: Gouraud
    assert ax.get_aspect() == 1.0
    assert ax.get_title() == "$t = 2$"
    assert mesh.colorbar is not None and mesh.colorbar.ax.get_ylabel() == r"$\phi$"
    assert len(ax.collections) == 1  # no grid lines by default


def test_snapshot_grid_lines_follow_the_deformed_reference_lines(run):
    ds, _ = run
    fig = Figure()
    ax = fig.add_subplot()
    assert snapshot(ds, time=1, ax=ax, grid_lines=4, colorbar=False) is ax
    nodes = mesh_of(ax).get_coordinates()
    lines = ax.collections[1]
    assert isinstance(lines, LineCollection)
    segments = lines.get_segments()
    # X = X_0, X_4, X_8, X_12 and the image of X = L1; Y = Y_0, Y_4 and the image of Y = L2
    expected = [nodes[i, :, :] for i in (0, 4, 8, 12, 16)] + [nodes[:, j, :] for j in (0, 4, 8)]
    assert len(segments) == len(expected)
    for got, want in zip(segments, expected):
        np.testing.assert_array_equal(got, want)
    assert mesh_of(ax).colorbar is None
    np.testing.assert_array_equal(nodes[:16, :8, 0], ds.x.isel(time=1).values)


def test_snapshot_time_selection():
    ds = synthetic([0.0, 1.0, 10.0, 100.0])
    assert snapshot(ds, time=8.0).get_title() == "$t = 10$"       # nearest output time
    assert snapshot(ds, time=0.4).get_title() == "$t = 0$"
    assert snapshot(ds, time=100.0).get_title() == "$t = 100$"
    assert snapshot(ds, time=1).get_title() == "$t = 1$"         # an int is a position
    assert snapshot(ds, time=-4).get_title() == "$t = 0$"
    mesh = mesh_of(snapshot(ds, time=10.0, vmin=0.0, vmax=1.0))
    assert (mesh.norm.vmin, mesh.norm.vmax) == (0.0, 1.0)
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(9, 7)[:8, :6],
                                  ds.phi.isel(time=2).values)


@pytest.mark.parametrize("time, message", [
    (100.5, "time = 100.5 is outside the run: its output times go from 0 to 100, so "
            "0 <= time <= 100"),
    (-1.0, "time = -1.0 is outside the run: its output times go from 0 to 100, so "
           "0 <= time <= 100"),
    (float("nan"), "time = nan is outside the run"),
    (4, "time = 4 is out of range: an integer is a position along time, -4 <= time <= 3 "
        "(give a float for an output time, 0 <= time <= 100)"),
    (-5, "time = -5 is out of range: an integer is a position along time, -4 <= time <= 3"),
    ("late", "time = 'late' is not a number: give an output time (a float, 0 <= time <= 100) "
             "or a position along time (an integer)"),
    (True, "time = True is not an output time or a position along time"),
])
def test_snapshot_bad_time(time, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        snapshot(synthetic([0.0, 1.0, 10.0, 100.0]), time=time)


def test_snapshot_bad_grid_lines():
    message = ("grid_lines = -1 is out of range: give 0 (no grid lines) or an integer N >= 1 "
               "(every N-th reference grid line)")
    with pytest.raises(ParameterError, match=re.escape(message)):
        snapshot(synthetic([0.0, 1.0]), grid_lines=-1)
    with pytest.raises(ParameterError, match=re.escape("grid_lines = 1.5 is out of range")):
        snapshot(synthetic([0.0, 1.0]), grid_lines=1.5)


@pytest.mark.parametrize("function, call", [
    ("snapshot", lambda ds: snapshot(ds)),
    ("snapshot_strip", lambda ds: snapshot_strip(ds)),
    ("movie", lambda ds: movie(ds, "never.gif")),
])
def test_a_1d_run_is_refused(function, call, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    message = (f"ds with dimensions (time, x) is not a 2D run (a 1D run: draw it with "
               f"gelphase.figures.kymograph): {function} needs the dimensions (time, X, Y) and "
               "the variables phi, x, y")
    with pytest.raises(ParameterError, match=re.escape(message)):
        call(one_d())
    with pytest.raises(ParameterError, match=re.escape(
            f"ds = ndarray object is not a dataset: {function} needs a 2D run")):
        call(np.zeros((2, 4, 4)))
    assert not (tmp_path / "never.gif").exists()


def test_the_stretches_come_from_the_base_state_without_fbar():
    ds = synthetic([0.0, 1.0], mu=(2.5, 1.0))
    del ds.attrs["Fbar"]
    with pytest.raises(ParameterError, match=re.escape(
            "ds has neither the attribute Fbar nor base and J_mean")):
        snapshot(ds)
    ds.attrs.update(base="confined", J_mean=2.5)
    nodes = mesh_of(snapshot(ds)).get_coordinates()
    np.testing.assert_allclose(nodes[-1, :-1, 0] - nodes[0, :-1, 0], 2.5 * 8.0)
    np.testing.assert_allclose(nodes[:-1, -1, 1] - nodes[:-1, 0, 1], 1.0 * 6.0)


# ---------------------------------------------------------------------------- strip
LOG_TIMES = np.concatenate([[0.0], np.logspace(-1, 3, 41)])


def panels(fig):
    axes = fig.axes[:-1]
    return axes, [ax.get_title() for ax in axes], [mesh_of(ax) for ax in axes]


def test_strip_log_spaced_panels_share_one_colour_scale():
    ds = synthetic(LOG_TIMES)
    fig = snapshot_strip(ds, n=5)
    axes, titles, meshes = panels(fig)
    assert titles == ["$t = 0.1$", "$t = 1$", "$t = 10$", "$t = 100$", "$t = 10^{3}$"]
    shown = [1, 11, 21, 31, 41]  # positions of those times
    for mesh, k in zip(meshes, shown):
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(9, 7)[:8, :6],
                                      ds.phi.isel(time=k).values)
    assert len({id(m.norm) for m in meshes}) == 1
    phi = ds.phi.isel(time=shown).values
    assert (meshes[0].norm.vmin, meshes[0].norm.vmax) == (phi.min(), phi.max())
    assert meshes[0].norm.vmax > ds.phi.isel(time=1).values.max()  # not one panel's range
    assert fig.axes[-1].get_ylabel() == r"$\phi$"  # the one colour bar
    assert axes[0].get_ylabel() == "$y$" and axes[1].get_ylabel() == ""


def test_strip_given_times_one_and_repeated_panels(run):
    ds = synthetic(LOG_TIMES)
    _, titles, _ = panels(snapshot_strip(ds, times=[2.0, 0.11, 700.0]))
    assert titles == ["$t = 2$", "$t = 0.1$", "$t = 631$"]  # nearest output times, given order
    assert panels(snapshot_strip(ds, n=1))[1] == ["$t = 10^{3}$"]
    # the tiny run has 3 output times > 0: five log-spaced targets fall on them
    real, _ = run
    _, titles, _ = panels(snapshot_strip(real, n=5, grid_lines=2))
    assert titles == ["$t = 0.5$", "$t = 1$", "$t = 2$"]
    assert panels(snapshot_strip(synthetic([0.0]), n=5))[1] == ["$t = 0$"]


@pytest.mark.parametrize("kwargs, message", [
    (dict(n=0), "n = 0 is out of range: the strip needs n >= 1 panels"),
    (dict(times=[1.0, 2000.0]), "times[1] = 2000.0 is outside the run: its output times go "
                                "from 0 to 1000, so 0 <= times[1] <= 1000"),
    (dict(times=[]), "times = [] is not a non-empty sequence of output times (0 <= time <= 1000)"),
    (dict(times=["a"]), "times[0] = 'a' is not a number: give output times (0 <= time <= 1000)"),
    (dict(panel_width=0), "panel_width = 0 is out of range: it must be a finite number > 0"),
])
def test_strip_bad_input(kwargs, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        snapshot_strip(synthetic(LOG_TIMES), **kwargs)


# ---------------------------------------------------------------------------- movies
@pytest.fixture
def no_ffmpeg(monkeypatch):
    available = animation.writers.is_available

    monkeypatch.setattr(animation.writers, "is_available",
                        lambda name: False if name == "ffmpeg" else available(name))
    monkeypatch.setattr(animation.writers, "list", lambda: ["pillow", "html"])


def test_movie_gif_frames_and_size(run, tmp_path):
    ds, _ = run
    path = movie(ds, tmp_path / "all.gif", fps=5, width=4.0, dpi=25, grid_lines=4)
    assert path == tmp_path / "all.gif"
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == len(TIMES)
        width, height = im.size
        assert im.info["duration"] == 200  # 1000 ms / fps
    assert width == 100 and height % 2 == 0
    if ds.attrs["base"] == "confined":  # a cell 40 x 8: a wide, flat frame
        assert height < 0.45 * width
    else:  # 25.3 x 12.6
        assert 0.5 * width < height < 0.7 * width
    path = movie(ds, tmp_path / "some.GIF", frames=[0, -1], width=4.0, dpi=25)
    with Image.open(path) as im:
        assert im.n_frames == 2 and im.size == (width, height)


def test_movie_frames_differ_and_titles_follow_time(tmp_path, monkeypatch):
    titles = []
    grab = animation.PillowWriter.grab_frame

    def spy(self, **kwargs):
        titles.append(self.fig.axes[0].get_title())
        assert len([c for c in self.fig.axes[0].collections if isinstance(c, QuadMesh)]) == 1
        grab(self, **kwargs)

    monkeypatch.setattr(animation.PillowWriter, "grab_frame", spy)
    movie(synthetic([0.0, 1.0, 10.0]), tmp_path / "m.gif", width=3.0, dpi=20)
    assert titles == ["$t = 0$", "$t = 1$", "$t = 10$"]


def test_movie_without_suffix_falls_back_to_gif(tmp_path, no_ffmpeg):
    path = movie(synthetic([0.0, 1.0]), tmp_path / "run_movie", width=3.0, dpi=20)
    assert path == tmp_path / "run_movie.gif"
    with Image.open(path) as im:
        assert im.n_frames == 2
    assert movie_writer(tmp_path / "x") == (tmp_path / "x.gif", "pillow")


def test_movie_writer_prefers_mp4_with_ffmpeg(monkeypatch, tmp_path):
    monkeypatch.setattr(animation.writers, "is_available", lambda name: True)
    assert movie_writer(tmp_path / "x") == (tmp_path / "x.mp4", "ffmpeg")
    assert movie_writer(tmp_path / "x.gif") == (tmp_path / "x.gif", "pillow")


def test_mp4_without_ffmpeg_is_a_clear_error(tmp_path, no_ffmpeg):
    message = (f"path = '{tmp_path / 'run.mp4'}': writing .mp4 needs the ffmpeg movie writer, "
               "which is not available (matplotlib's available writers: pillow, html); install "
               "ffmpeg or give a .gif path (or no suffix: .gif is then written)")
    with pytest.raises(ParameterError, match=re.escape(message)):
        movie(synthetic([0.0, 1.0]), tmp_path / "run.mp4")
    assert not (tmp_path / "run.mp4").exists()


@pytest.mark.skipif(not animation.writers.is_available("ffmpeg"), reason="ffmpeg not available")
def test_movie_mp4(tmp_path):
    path = movie(synthetic([0.0, 1.0, 10.0]), tmp_path / "m.mp4", width=3.0, dpi=40)
    assert path == tmp_path / "m.mp4"
    head = path.read_bytes()[:64]
    assert b"ftyp" in head and path.stat().st_size > 1000


@pytest.mark.parametrize("kwargs, message", [
    (dict(frames=[0, 2]), "frames[1] = 2 is out of range: frames are positions along time, "
                          "integers -2 <= frame <= 1"),
    (dict(frames=[-3]), "frames[0] = -3 is out of range: frames are positions along time, "
                        "integers -2 <= frame <= 1"),
    (dict(frames=[0.5]), "frames[0] = 0.5 is out of range"),
    (dict(frames=[]), "frames = [] is not a non-empty sequence of positions along time "
                      "(-2 <= frame <= 1)"),
    (dict(fps=0), "fps = 0 is out of range: it must be a finite number > 0"),
    (dict(path="m.avi"), "path = 'm.avi' has the suffix '.avi': a movie is written as .gif "
                         "(Pillow) or .mp4 (ffmpeg); without a suffix, .mp4 if ffmpeg is "
                         "available, else .gif"),
])
def test_movie_bad_input(kwargs, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    kwargs.setdefault("path", "m.gif")
    with pytest.raises(ParameterError, match=re.escape(message)):
        movie(synthetic([0.0, 1.0]), **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_movie_into_a_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError) as info:
        movie(synthetic([0.0, 1.0]), tmp_path / "no" / "m.gif")
    assert info.value.filename == str(tmp_path / "no" / "m.gif")


# ---------------------------------------------------------------------------- gelphase plot
def test_plot_2d_file_writes_the_strip(run, tmp_path, capsys):
    ds, path = run
    prefix = tmp_path / ds.attrs["base"]
    assert main(["plot", str(path), "-o", str(prefix)]) == 0
    strip = tmp_path / f"{ds.attrs['base']}_snapshots.png"
    assert capsys.readouterr().out == f"{strip}\n"
    with Image.open(strip) as im:  # 3 panels of 1.9 in + 0.9 in, at 150 dpi
        assert im.size[0] == round((3 * 1.9 + 0.9) * 150)
    assert main(["plot", str(path), "-o", str(prefix), "--panels", "1", "--format", "pdf"]) == 0
    pdf = tmp_path / f"{ds.attrs['base']}_snapshots.pdf"
    assert capsys.readouterr().out == f"{pdf}\n" and pdf.read_bytes()[:4] == b"%PDF"


def test_plot_2d_default_prefix_time_and_movie(run, tmp_path, capsys, monkeypatch, no_ffmpeg):
    _, original = run
    path = tmp_path / "cell.nc"
    path.write_bytes(original.read_bytes())
    monkeypatch.chdir(tmp_path)
    assert main(["plot", str(path), "--time", "0.9", "--grid-lines", "2", "--movie",
                 "--fps", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [str(tmp_path / "cell_snapshot.png"), str(tmp_path / "cell_movie.gif")]
    with Image.open(tmp_path / "cell_movie.gif") as im:
        assert im.n_frames == len(TIMES) and im.info["duration"] == 250
    assert main(["plot", str(path), "--movie", "film.gif"]) == 0
    assert capsys.readouterr().out.splitlines()[1] == "film.gif"
    with Image.open(tmp_path / "film.gif") as im:
        assert im.n_frames == len(TIMES)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "cell.nc", "cell_movie.gif", "cell_snapshot.png", "cell_snapshots.png", "film.gif"]


def test_plot_2d_snapshot_is_at_the_nearest_time(run, tmp_path, monkeypatch):
    _, path = run
    seen = []

    def spy(ds, time, **kwargs):
        ax = snapshot(ds, time=time, **kwargs)
        seen.append((time, ax.get_title()))
        return ax

    monkeypatch.setattr(twod, "snapshot", spy)
    assert main(["plot", str(path), "-o", str(tmp_path / "s"), "--time", "1.2"]) == 0
    assert seen == [(1.2, "$t = 1$")]
    assert (tmp_path / "s_snapshot.png").stat().st_size > 1000


@pytest.mark.parametrize("extra, message", [
    (["--time", "3"], "--time 3 is outside the run: its output times go from 0 to 2"),
    (["--window", "0", "4"], "a 2D run; --window applies to 1D runs only (a 2D run is drawn whole)"),
    (["--panels", "0"], "--panels 0 is out of range: N >= 1"),
    (["--grid-lines", "-2"], "--grid-lines -2 is out of range: N >= 0"),
    (["--time", "1", "--panels", "3"], "--time and --panels exclude each other"),
    (["--fps", "3"], "--fps applies to the movie only: give --movie as well"),
    (["--movie", "m.mp4"], "--movie m.mp4: writing .mp4 needs the ffmpeg movie writer"),
    (["--movie", "m.webm"], "--movie m.webm has the suffix '.webm'"),
])
def test_plot_2d_bad_options(run, tmp_path, monkeypatch, gelphase_cli, no_ffmpeg, extra, message):
    _, path = run
    monkeypatch.chdir(tmp_path)
    code, out, err = gelphase_cli("plot", path, "-o", tmp_path / "f", *extra)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("gelphase plot: error: ") and message in err, err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_plot_1d_file_refuses_the_2d_options(tmp_path, gelphase_cli):
    path = tmp_path / "line.nc"
    one_d().to_netcdf(path, engine="h5netcdf")
    code, _, err = gelphase_cli("plot", path, "--movie", "--grid-lines", "2")
    assert code == 2
    assert err == (f"gelphase plot: error: {path}: a 1D run; --grid-lines, --movie apply to 2D "
                   "runs only\n")
    code, out, _ = gelphase_cli("plot", path, "-o", tmp_path / "k")
    assert code == 0 and out.splitlines() == [str(tmp_path / "k_kymograph.png"),
                                              str(tmp_path / "k_profile.png")]


def test_plot_2d_file_missing_positions(tmp_path, gelphase_cli):
    path = tmp_path / "cut.nc"
    synthetic([0.0, 1.0]).drop_vars("y").to_netcdf(path, engine="h5netcdf")
    code, _, err = gelphase_cli("plot", path)
    assert code == 2
    assert err == (f"gelphase plot: error: {path}: not a run file written by gelphase simulate "
                   "(no variable 'y')\n")


def test_strip_panels_share_axes_covering_every_panel():
    ds = synthetic([0.0, 1.0, 2.0])
    ds["x"][1] += 0.5 * np.cos(2 * np.pi * ds.Y.values / 6.0)[None, :]  # a wider cell at t = 1
    fig = snapshot_strip(ds, times=[0.0, 1.0, 2.0])
    axes, _, meshes = panels(fig)
    nodes = [m.get_coordinates() for m in meshes]
    lo = min(n[..., 0].min() for n in nodes)
    hi = max(n[..., 0].max() for n in nodes)
    assert nodes[1][..., 0].min() == lo < nodes[0][..., 0].min()
    for ax in axes:
        assert ax.get_xlim() == (lo, hi)
        assert ax.get_aspect() == 1.0
