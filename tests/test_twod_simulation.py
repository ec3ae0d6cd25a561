"""2D runs (gelphase.twod.simulate): dataset layout, determinism, conservation, energy decay,
equilibrium at every output, bad input, run files, sweeps, and the unchanged 1D dispatch."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import gelphase
from gelphase import ParameterError, Parameters, SimulationError
from gelphase.config import parse_run_config
from gelphase.twod import Simulation2D, simulate
from gelphase.twod.observers import BUILTIN_NAMES_2D

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0)
CELL = dict(L=(8.0, 8.0), dx=0.5)


@pytest.fixture(scope="module")
def run():
    """One tiny isotropic run, shared (16 x 16, t_end = 20)."""
    return simulate(PARAMS, **CELL, t_end=20.0, seed=1, progress=False)


@pytest.fixture(scope="module")
def confined():
    return simulate(PARAMS, **CELL, t_end=20.0, seed=2, base="confined", progress=False)


def test_dataset_layout(run):
    assert dict(run.sizes) == {"time": 16, "X": 16, "Y": 16}
    assert list(run.coords) == ["time", "X", "Y"] or set(run.coords) == {"time", "X", "Y"}
    np.testing.assert_array_equal(run.X.values, np.arange(16) * 0.5)
    np.testing.assert_array_equal(run.Y.values, np.arange(16) * 0.5)
    assert run.time.values[0] == 0.0 and np.isclose(run.time.values[-1], 20.0, rtol=1e-14)
    for name in ("phi", "x", "y", "p"):
        assert run[name].dims == ("time", "X", "Y"), name
    for name in BUILTIN_NAMES_2D:
        assert run[name].dims == ("time",), name
    a = run.attrs
    assert a["status"] == "complete" and a["dims"] == 2 and a["base"] == "isotropic"
    assert (a["L1"], a["L2"], a["N1"], a["N2"]) == (8.0, 8.0, 16, 16)
    J = 1.0 / 0.4
    np.testing.assert_allclose(a["Fbar"], [np.sqrt(J), np.sqrt(J)], rtol=1e-15)
    assert a["stats_steps"] > 0 and "stats_krylov_iterations" in a
    assert json.loads(a["parameters"])["stress"] == "variational"
    assert a["chi"] == 3.0 and a["flux"] == "A"
    # current positions: x = Fbar X + u, so the lab cell is Fbar L
    X1, X2 = np.meshgrid(run.X.values, run.Y.values, indexing="ij")
    assert np.max(np.abs(run.x.values[-1] - np.sqrt(J) * X1)) < 1e-2
    assert np.max(np.abs(run.y.values[-1] - np.sqrt(J) * X2)) < 1e-2


def test_confined_stretches(confined):
    np.testing.assert_allclose(confined.attrs["Fbar"], [2.5, 1.0], rtol=1e-15)
    assert confined.attrs["base"] == "confined"


@pytest.mark.parametrize("name", ["run", "confined"])
def test_invariants(name, request):
    ds = request.getfixturevalue(name)
    mass = ds.network_mass.values
    np.testing.assert_allclose(mass, 0.4 * (1 / 0.4) * 64.0 * np.ones_like(mass), rtol=1e-12, atol=0)
    vol = ds.solvent_volume.values
    assert np.max(np.abs(vol - vol[0])) <= 1e-13 * abs(vol[0])
    np.testing.assert_allclose(vol[0], (1 / 0.4 - 1.0) * 64.0, rtol=1e-13)
    F = ds.free_energy.values
    assert np.all(np.diff(F) <= 1e-13 * np.abs(F[1:])), np.diff(F)
    assert np.all(ds.mechanical_residual.values < 1e-9)
    phi = ds.phi.values
    assert np.all((phi > 0.39) & (phi < 0.41))  # near-homogeneous at these times


def test_determinism_and_seed(run):
    again = simulate(PARAMS, **CELL, t_end=20.0, seed=1, progress=False)
    for name in run.data_vars:
        np.testing.assert_array_equal(again[name].values, run[name].values, err_msg=name)
    other = simulate(PARAMS, **CELL, times=[0.0], t_end=1.0, seed=7, progress=False)
    assert not np.array_equal(other.phi.values[0], run.phi.values[0])


def test_initial_noise_and_given_initial(run):
    # the noise of seed 1 on the reference grid, J = phi0/phi shifted to the exact mean
    rng = np.random.default_rng(1)
    phi = 0.4 + 1e-3 * rng.standard_normal((16, 16))
    J = 1.0 / phi
    J += 2.5 - J.mean()
    # the equilibrium displacement has P J(u) = P J (P: without the Nyquist modes no derivative sees)
    disc = Simulation2D(PARAMS, **CELL, t_end=1.0).disc
    np.testing.assert_allclose(disc.project(1.0 / run.phi.values[0]), disc.project(J), rtol=1e-10)
    # the same field given as initial reproduces the run
    ds = simulate(PARAMS, **CELL, times=[0.0, 1.0], initial=phi, progress=False)
    np.testing.assert_array_equal(ds.phi.values[0], run.phi.values[0])
    assert ds.attrs["initial"] == "given"


def test_parameters_object_and_dispatch(tmp_path):
    params = Parameters(stress="variational", **PARAMS)
    a = gelphase.simulate(params, L=(8, 8), times=[0.0, 1.0], seed=3, progress=False)
    b = simulate(PARAMS, L=[8, 8], times=[0.0, 1.0], seed=3, progress=False)
    np.testing.assert_array_equal(a.phi.values, b.phi.values)
    assert a.attrs["dims"] == 2


def test_1d_dispatch_unchanged():
    params = Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2)
    ds = gelphase.simulate(params, L=20.0, t_end=10.0, seed=1, progress=False)
    assert ds.phi.dims == ("time", "x") and "dims" not in ds.attrs
    ref = gelphase.Simulation(params, L=20.0, t_end=10.0, seed=1, progress=False).run()
    np.testing.assert_array_equal(ds.phi.values, ref.phi.values)


@pytest.mark.parametrize("kwargs, message", [
    (dict(L=8.0), "L = 8.0 is not a pair of reference cell lengths: a 2D run needs L = (L1, L2), "
                  "each a finite length > 0"),
    (dict(L=(8.0, 8.0, 8.0)), "L = (8.0, 8.0, 8.0) is not a pair of reference cell lengths"),
    (dict(L=(8.0, -1.0)), "L2 = -1.0 is out of range: it must be a finite length > 0"),
    (dict(L=(8.0, "a")), "L2 = 'a' is not a number: it must be a finite length > 0"),
    (dict(dx=0.0), "dx = 0.0 is out of range: it must be a finite spacing > 0"),
    (dict(dx=2.0), "dx = 2.0 is out of range for L1 = 8: the grid needs at least 8 points per "
                   "axis, so dx <= L1/8 = 1"),
    (dict(dx=(0.5, 2.0)), "dx2 = 2.0 is out of range for L2 = 8: the grid needs at least 8 points "
                          "per axis, so dx2 <= L2/8 = 1"),
    (dict(dx=(0.5, 0.5, 0.5)), "dx = [0.5, 0.5, 0.5] is not a spacing or a pair (dx1, dx2)"),
    (dict(base="sheared"), "base = 'sheared' is not a known base state: choose one of "
                           "('isotropic', 'confined')"),
    (dict(t_end=-1.0), "t_end = -1.0 is out of range: t_end must be > 0 and finite"),
    (dict(times=[0.0, 2.0, 1.0]), "times must be strictly increasing"),
    (dict(solver="bdf"), "solver = 'bdf' is not a 2D integrator: choose one of ('krylov_ndf',)"),
    (dict(rtol=2.0), "rtol = 2.0 is out of range: 0 < rtol < 1"),
    (dict(noise=0.5), "noise = 0.5 is too large: the initial phi leaves 0 < phi < 1"),
    (dict(seed=-1), "seed = -1 is not a non-negative integer"),
    (dict(initial=np.full((16, 8), 0.4)), "initial has shape (16, 8), but the reference grid has "
                                          "shape (N1, N2) = (16, 16): give phi at every grid point"),
    (dict(initial=np.full((16, 16), 1.2)), "initial is out of range: all values must satisfy "
                                           "0 < phi < 1 (min 1.2, max 1.2)"),
    (dict(initial=np.full((16, 16), 0.41)), "initial has mean phi0/phi = 2.4390244, but "
                                            "phi0/phi_mean = 2.5: the mean swelling is fixed by "
                                            "the cell and must match within 0.001 (relative), i.e. "
                                            "lie in [2.4975, 2.5025]"),
    (dict(solver_options={"bogus": 1}), "solver_options = {'bogus': 1}: "),
])
def test_bad_input(kwargs, message):
    args = dict(CELL, t_end=1.0, progress=False)
    args.update(kwargs)
    with pytest.raises(ParameterError) as err:
        Simulation2D(PARAMS, **args)
    assert str(err.value).startswith(message), str(err.value)


@pytest.mark.parametrize("params, message", [
    ({**PARAMS, "flux": "B"}, "flux = 'B' is not available in two dimensions"),
    (Parameters(**PARAMS), "stress = 'paper' is not available in two dimensions"),
    ({**PARAMS, "G": 0.0}, "G = 0.0 is out of range for a 2D run: it must be > 0"),
    ([1, 2], "params = [1, 2] is not a gelphase.Parameters object or a mapping"),
])
def test_bad_parameters(params, message):
    with pytest.raises(ParameterError) as err:
        Simulation2D(params, **CELL, t_end=1.0)
    assert str(err.value).startswith(message), str(err.value)


def test_failure_keeps_output(tmp_path):
    """An integrator failure says when and why and keeps the output written so far."""
    out = tmp_path / "fail.nc"
    with pytest.raises(SimulationError) as err:
        simulate(PARAMS, **CELL, times=[0.0, 1.0, 5.0], progress=False, output=out,
                 solver_options={"max_step": 1e-3, "min_step": 0.9})
    exc = err.value
    assert "simulation failed at t = " in str(exc) and "step size underflow" in str(exc)
    assert f"kept in {out}" in str(exc)
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.attrs["status"] == "failed" and ds.sizes["time"] == 1 and ds.attrs["error"]
    ds.close()


def test_observers(tmp_path):
    from gelphase.observers import Observer

    spread = Observer("spread", lambda s: float(np.ptp(s.phi)))
    pos = Observer("lab_extent", lambda s: [s.x.max(), s.y.max()], interval=2)
    ds = simulate(PARAMS, **CELL, times=[0.0, 1.0, 2.0], observers=[spread, pos], progress=True)
    assert ds.spread.dims == ("time",) and ds.lab_extent.dims == ("time_lab_extent", "lab_extent_dim_0")
    np.testing.assert_allclose(ds.spread.values, np.ptp(ds.phi.values, axis=(1, 2)), rtol=1e-14)
    with pytest.raises(ParameterError, match="is reserved in 2D runs"):
        simulate(PARAMS, **CELL, t_end=1.0, observers=[Observer("network_mass", lambda s: 0.0)])


RUN_FILE = """
[parameters]
phi_mean = 0.4
chi = 3.0
G = 0.05
K = 0.05
ell = 1.0

[grid]
L = [8.0, 8.0]
dx = 0.5
base = "confined"

[time]
times = [0.0, 1.0, 2.0]

[initial]
seed = 4
"""


def test_run_file_round_trip(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(RUN_FILE)
    out = tmp_path / "run.nc"
    proc = subprocess.run([sys.executable, "-m", "gelphase.cli", "simulate", str(path), "-o",
                           str(out), "--quiet"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    ds = xr.open_dataset(out, engine="h5netcdf").load()
    ref = simulate(PARAMS, **CELL, base="confined", times=[0.0, 1.0, 2.0], seed=4, progress=False)
    for name in ("phi", "x", "y", "p", "free_energy"):
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)
    assert ds.attrs["base"] == "confined"
    shown = subprocess.run([sys.executable, "-m", "gelphase.cli", "show", str(out)],
                           capture_output=True, text=True)
    assert shown.returncode == 0 and "(2D)" in shown.stdout and "base confined" in shown.stdout
    share = float(ds.grid_scale_fraction.values[-1])
    assert f"grid-scale share of the swelling at the last output: {share:.3g}" in shown.stdout
    # at t = 2 the initial noise has not decayed: the grid scale still holds 0.1 of J's variation
    assert share > 0.01 and "the reference grid does not resolve the pattern" in shown.stdout


@pytest.mark.parametrize("grid, extra, message", [
    ({"L": [8.0]}, {}, "run configuration: [grid] L = [8.0] is not a pair"),
    ({"L": [8.0, 0.0]}, {}, "run configuration: [grid] L[1] = 0.0 is out of range"),
    ({"L": 8.0, "base": "confined"}, {}, "run configuration: [grid] base = 'confined' is a setting "
                                        "of 2D runs"),
    ({"L": [8.0, 8.0], "base": "bent"}, {}, "run configuration: [grid] base = 'bent' is not a known "
                                           "base state"),
    ({"L": 8.0, "dx": [0.5, 0.5]}, {}, "run configuration: [grid] dx = [0.5, 0.5] is a pair, but L"),
    ({"L": [8.0, 8.0]}, {"solver": {"name": "ida"}}, "run configuration: [solver] name = 'ida' is "
                                                     "not an integrator of 2D runs"),
    ({"L": 8.0}, {"solver": {"name": "krylov_ndf"}}, "run configuration: [solver] name = "
                                                     "'krylov_ndf' is the integrator of 2D runs"),
    ({"L": [8.0, 8.0]}, {"solver": {"fast_forward": True}}, "run configuration: [solver] "
                                                            "fast_forward = True: fast-forward is "
                                                            "not available for 2D runs"),
])
def test_run_file_errors(grid, extra, message):
    data = {"parameters": dict(PARAMS), "grid": grid, "time": {"t_end": 1.0}, **extra}
    with pytest.raises(ParameterError) as err:
        parse_run_config(data)
    assert str(err.value).startswith(message), str(err.value)


def test_run_file_kwargs():
    cfg = parse_run_config({"parameters": dict(PARAMS), "grid": {"L": [8, 6], "dx": [0.5, 0.75]},
                            "time": {"t_end": 2.0}})
    assert cfg.dims == 2 and cfg.grid.L == (8.0, 6.0)
    sim = cfg.make_simulation(progress=False)
    assert isinstance(sim, Simulation2D) and sim.grid.shape == (16, 8) and sim.base == "isotropic"


SWEEP = """
[sweep]
realisations = 1
seed = 11

[parameters]
phi_mean = 0.4
chi = 3.0
K = 0.05
ell = 1.0
stress = "variational"

[axes]
G = [0.05, 0.08]

[grid]
L = [8.0, 8.0]
base = "confined"

[time]
times = [0.0, 1.0]
"""


def test_sweep_over_2d_runs(tmp_path):
    from gelphase.ensembles import load_sweep, run_sweep

    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    spec = load_sweep(path)
    assert spec.dims == 2
    status = run_sweep(spec, tmp_path / "sweep", serial=True, progress=False)
    assert status.complete == 2 and status.failed == 0
    files = sorted((tmp_path / "sweep" / "runs").glob("*/r000.nc"))
    assert len(files) == 2
    for f in files:
        with xr.open_dataset(f, engine="h5netcdf") as ds:
            assert ds.attrs["dims"] == 2 and ds.attrs["base"] == "confined"
            assert ds.attrs["point_id"] == f.parent.name and ds.phi.dims == ("time", "X", "Y")
    # run again: nothing to do (every run is recognised as done)
    again = run_sweep(spec, tmp_path / "sweep", serial=True, progress=False)
    assert again.complete == 2


def test_grid_scale_fraction_is_recorded(run):
    """The run records the grid-scale share of its swelling: that of the initial noise at t = 0,
    falling as the noise decays and the pattern selects its wavelength."""
    f = run.grid_scale_fraction.values
    J = 1.0 / run.phi.values  # J = phi0 / phi; the share does not depend on the factor phi0
    from gelphase.twod.grid import grid_scale_fraction

    # the stored phi carries the swelling's small variation (1e-6 relative late) to ~1e-9
    np.testing.assert_allclose(f, [grid_scale_fraction(j) for j in J], rtol=1e-6)
    assert f[0] > 0.3  # white noise
    assert np.all(f[1:] < 1e-2) and np.all(np.diff(f[1:]) < 0)  # the pattern is resolved
