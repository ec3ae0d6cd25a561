"""Sweeps over 2D runs and their collation: the 2D analysis of every run, ensemble statistics,
the morphology of each point, the command line, missing runs, serial vs 2 workers, the figures
of the collated file; the couple modulus of the sweep file reaches the runs."""

import os
import shutil
import tomllib

import numpy as np
import pytest
import xarray as xr

from gelphase.ensembles import (
    COLLATED_NAMES_2D,
    MISSING_MORPHOLOGY,
    collate,
    local_cluster,
    parse_sweep,
    run_logs,
    run_sweep,
)
from gelphase.ensembles.collation import _most_frequent
from gelphase.analysis import final_intervals
from gelphase.io import open_run
from gelphase.parameters import ParameterError
from gelphase.twod.analysis import MORPHOLOGIES, analyse, domain_count
from conftest import comparable

# 2 parameter points x 2 realisations on a 12 x 12 cell: a few seconds per run
SWEEP = """
[sweep]
name = "tiny2d"
realisations = 2
seed = 5

[parameters]
chi = 3.5
ell = 1.0
stress = "variational"

[axes]
phi_mean = [0.35, 0.45]
"G=K" = [0.02]

[grid]
L = [12.0, 12.0]
dx = 1.0
base = "isotropic"

[time]
t_end = 20.0
per_decade = 4

[initial]
noise = 0.01

[solver]
rtol = 1e-5
atol = 1e-7
"""

STATISTICS = ("domain_count", "mean_radius", "peak_wavelength", "free_energy", "arrest_time",
              "arrested", "arrested_length")


def tiny_spec():
    return parse_sweep(tomllib.loads(SWEEP))


def run_path(directory, point, r):
    return directory / "runs" / point.id / f"r{r:03d}.nc"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny 2D sweep run serially, in this process, and collated."""
    directory = tmp_path_factory.mktemp("serial2d") / "sweep"
    status = run_sweep(tiny_spec(), directory, serial=True, progress=False)
    assert status.finished and status.complete == 4
    return directory, collate(directory)


def test_collated_2d_layout(reference):
    directory, ds = reference
    T = tiny_spec().output_times().size
    assert dict(ds.sizes) == {"phi_mean": 2, "G": 1, "realisation": 2, "time": T}
    np.testing.assert_array_equal(ds.phi_mean, [0.35, 0.45])
    np.testing.assert_array_equal(ds.K, [0.02])
    for name in COLLATED_NAMES_2D:
        assert ds[name].dims == ("phi_mean", "G", "realisation", "time")
    for name in STATISTICS:
        for suffix in ("_mean", "_std", "_count"):
            assert f"{name}{suffix}" in ds
    for name in ("arrest_time", "arrested", "arrested_length", "status", "seed", "t_reached",
                 "steps", "wall_time"):
        assert ds[name].dims == ("phi_mean", "G", "realisation")
    assert "fast_forwarded_from" not in ds and "droplet_count" not in ds
    assert (ds.status == 1).all()
    a = ds.attrs
    assert a["dims"] == 2 and a["base"] == "isotropic" and a["couple_modulus"] == 1.0
    assert (a["N1"], a["N2"], a["dx1"], a["L1"]) == (12, 12, 1.0, 12.0)
    assert a["phase"] == "solvent" and a["connectivity"] == 4 and a["runs_complete"] == 4
    # the morphology legend, on the per-run codes and on the mode of each point
    legend = ", ".join(f"{i}: {m}" for i, m in enumerate(MORPHOLOGIES))
    for name in ("morphology", "morphology_mode"):
        assert ds[name].dtype == np.int8
        assert ds[name].attrs["legend"] == legend
        assert ds[name].attrs["flag_meanings"].split() == [m.replace(" ", "_") for m in MORPHOLOGIES]
        np.testing.assert_array_equal(ds[name].attrs["flag_values"], np.arange(len(MORPHOLOGIES)))
    # the saved file is the returned dataset (integer codes stay integers)
    with xr.open_dataset(directory / "collated.nc", engine="h5netcdf") as saved:
        saved = saved.load()
    assert saved.morphology.dtype == np.int8 and saved.morphology_mode.dtype == np.int8
    xr.testing.assert_identical(comparable(saved), comparable(ds))


def test_collated_2d_series_are_the_analysis_of_each_run(reference):
    directory, ds = reference
    spec = tiny_spec()
    for point in spec.points():
        for r in range(spec.realisations):
            run = open_run(run_path(directory, point, r))
            here = ds.isel(phi_mean=point.index[0], G=point.index[1], realisation=r)
            # the final domain count is that of the run's final phi
            final = run.phi.isel(time=-1).transpose("X", "Y").values
            assert here.domain_count.values[-1] == domain_count(final)
            # arrest: both phases' counts unchanged over the last decade before t_end
            last_decade = final_intervals(run.time.values)
            result = analyse(run, min_intervals=last_decade)
            network = analyse(run, phase="network", min_intervals=last_decade)
            result["network_domain_count"] = network["domain_count"]
            for name in COLLATED_NAMES_2D:
                np.testing.assert_array_equal(here[name].values, result[name].values)
            np.testing.assert_array_equal(
                here.arrest_time, np.maximum(result.attrs["arrest_time"], network.attrs["arrest_time"]))
            assert here.arrested == (result.attrs["arrested"] and network.attrs["arrested"])
            if here.arrested:
                assert here.arrested_length == result.peak_wavelength.values[-1]
            else:
                assert np.isnan(here.arrested_length)
            assert here.seed == run.attrs["seed"] and here.t_reached == run.time.values[-1]
    # the runs separate: domains at t_end, and the lab lengths are lengths of the lab cell
    assert (ds.domain_count.isel(time=-1) >= 1).all()
    lab = 12.0 / np.sqrt(ds.phi_mean)
    assert ((ds.peak_wavelength.isel(time=-1) > 0) & (ds.peak_wavelength.isel(time=-1) <= lab)).all()


@pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:Degrees of freedom <= 0")
def test_collated_2d_ensemble_statistics(reference):
    _, ds = reference
    for name in STATISTICS:
        values = ds[name].values
        np.testing.assert_allclose(ds[f"{name}_mean"], np.nanmean(values, axis=2), rtol=1e-14)
        np.testing.assert_allclose(ds[f"{name}_std"], np.nanstd(values, axis=2, ddof=1), rtol=1e-12)
        np.testing.assert_array_equal(ds[f"{name}_count"], np.isfinite(values).sum(axis=2))
    # the mean domain count is the average of the two realisations
    np.testing.assert_array_equal(ds.domain_count_mean, 0.5 * ds.domain_count.sum("realisation"))
    # mean_radius is NaN without domains, and the statistics ignore those realisations
    assert np.array_equal(np.isnan(ds.mean_radius.values), ds.domain_count.values == 0)
    # the mode of the two realisations: their common code, or the smaller of two
    codes = ds.morphology.values
    np.testing.assert_array_equal(ds.morphology_mode, codes.min(axis=2))
    np.testing.assert_array_equal(ds.morphology_fraction,
                                  np.where(codes[:, :, 0] == codes[:, :, 1], 1.0, 0.5))
    np.testing.assert_array_equal(ds.morphology_count, 2)
    assert (codes[..., 0] == MORPHOLOGIES.index("uniform")).all()  # the initial noise


def test_most_frequent_code_with_ties_and_missing_values():
    nan = np.nan
    codes = np.array([[1, 1, 4], [3, 2, 2], [4, 0, nan], [nan, nan, nan]])  # (point, realisation)
    mode, fraction, count = _most_frequent(codes, axis=1, n_kinds=len(MORPHOLOGIES))
    np.testing.assert_array_equal(mode, [1, 2, 0, MISSING_MORPHOLOGY])
    np.testing.assert_allclose(fraction, [2 / 3, 2 / 3, 0.5, nan])
    np.testing.assert_array_equal(count, [3, 3, 2, 0])


def test_collate_command_on_a_2d_sweep_with_fields_and_a_missing_run(reference, tmp_path, gelphase_cli):
    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    spec = tiny_spec()
    gone = spec.points()[1]
    run_path(directory, gone, 1).unlink()
    out = tmp_path / "partial.nc"
    code, shown, err = gelphase_cli("collate", directory, "-o", out, "--fields")
    assert code == 0, err
    assert "collated 3 complete, 0 failed and 1 missing runs" in shown
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        ds = ds.load()
    full = reference[1]
    assert ds.phi_final.dims == ("phi_mean", "G", "realisation", "X", "Y") and ds.sizes["X"] == 12
    kept = open_run(run_path(directory, gone, 0))
    np.testing.assert_array_equal(ds.phi_final.sel(phi_mean=0.45).isel(G=0, realisation=0),
                                  kept.phi.isel(time=-1).transpose("X", "Y"))
    missing = ds.isel(phi_mean=1, G=0, realisation=1)
    assert missing.status == 0 and np.isnan(missing.phi_final).all()
    assert (missing.morphology == MISSING_MORPHOLOGY).all() and np.isnan(missing.domain_count).all()
    # the statistics of that point are those of the one realisation left
    left = full.isel(phi_mean=1, G=0, realisation=0)
    at = ds.isel(phi_mean=1, G=0)
    np.testing.assert_array_equal(at.domain_count_mean, left.domain_count)
    assert np.isnan(at.domain_count_std).all()
    np.testing.assert_array_equal(at.morphology_mode, left.morphology)
    np.testing.assert_array_equal(at.morphology_fraction, 1.0)
    np.testing.assert_array_equal(at.morphology_count, 1)
    # the other point is unchanged
    xr.testing.assert_equal(comparable(ds.isel(phi_mean=0)).drop_vars(["phi_final", "X", "Y"]),
                            comparable(full.isel(phi_mean=0)))


def test_failed_and_unreadable_runs_are_left_out_of_the_statistics(reference, tmp_path):
    import h5netcdf

    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    first, second = tiny_spec().points()
    with h5netcdf.File(run_path(directory, first, 1), "a") as f:  # a run that stopped
        f.attrs["status"] = "failed"
    with h5netcdf.File(run_path(directory, second, 0), "a") as f:  # fields the analysis rejects
        f.variables["phi"][-1, 0, 0] = np.nan
    with pytest.warns(RuntimeWarning, match=rf"{second.id}/r000: series left out, its fields "
                      r"cannot be analysed \(ds\['phi'\] has 1 non-finite value"):
        ds = collate(directory, write=False)
    full = reference[1]
    np.testing.assert_array_equal(ds.status.values[:, 0], [[1, 2], [1, 1]])
    # the failed run keeps its series but is left out of the statistics
    failed = ds.isel(phi_mean=0, G=0, realisation=1)
    np.testing.assert_array_equal(failed.domain_count, full.isel(phi_mean=0, G=0, realisation=1).domain_count)
    assert np.isnan(failed.arrest_time) and np.isnan(failed.arrested)
    kept = full.isel(phi_mean=0, G=0, realisation=0)
    np.testing.assert_array_equal(ds.domain_count_mean.isel(phi_mean=0, G=0), kept.domain_count)
    np.testing.assert_array_equal(ds.morphology_mode.isel(phi_mean=0, G=0), kept.morphology)
    np.testing.assert_array_equal(ds.morphology_count.isel(phi_mean=0, G=0), 1)
    assert ds.arrested_count.isel(phi_mean=0, G=0) == 1
    # the unreadable one: complete, without series
    bad = ds.isel(phi_mean=1, G=0, realisation=0)
    assert np.isnan(bad.domain_count).all() and (bad.morphology == MISSING_MORPHOLOGY).all()
    np.testing.assert_array_equal(ds.morphology_count.isel(phi_mean=1, G=0), 1)
    assert ds.attrs["runs_complete"] == 3 and ds.attrs["runs_failed"] == 1


def test_arrest_needs_both_counts_unchanged_over_the_last_decade(reference, tmp_path):
    """A run is arrested when the domain counts of both phases did not change over the last
    decade before t_end (as the figure 8 report decides arrest): a count that held over the last
    output interval only is not enough, and then arrest_time is NaN too."""
    import h5netcdf

    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    first = tiny_spec().points()[0]
    times = reference[1].time.values
    k = final_intervals(times)
    assert 1 < k < times.size - 1
    with h5netcdf.File(run_path(directory, first, 0), "a") as f:  # held over the last decade
        phi = f.variables["phi"]
        assert phi.dimensions[0] == "time"
        last = phi[-1]
        for i in range(times.size - 1 - k, times.size):
            phi[i] = last
    with h5netcdf.File(run_path(directory, first, 1), "a") as f:  # held over 2 intervals only
        phi = f.variables["phi"]
        last, other = phi[-1], phi[0]  # the initial noise: a different count
        assert domain_count(np.asarray(other)) != domain_count(np.asarray(last))
        phi[-3] = other
        phi[-2] = last
    ds = collate(directory, write=False)
    held, late = (ds.isel(phi_mean=0, G=0, realisation=r) for r in (0, 1))
    assert held.arrested == 1 and held.arrest_time <= times[-1 - k]
    assert held.arrested_length == held.peak_wavelength.values[-1]
    assert (held.domain_count.values[-1 - k:] == held.domain_count.values[-1]).all()
    assert late.domain_count.values[-3] != late.domain_count.values[-1]
    assert late.arrested == 0 and np.isnan(late.arrest_time) and np.isnan(late.arrested_length)
    assert ds.arrested_mean.isel(phi_mean=0, G=0) == 0.5


def test_two_workers_give_the_serial_result(reference, tmp_path):
    from distributed import Client

    with local_cluster(2) as cluster, Client(cluster) as client:
        status = run_sweep(tiny_spec(), tmp_path / "sweep", client=client, progress=False)
        workers = set(client.run(os.getpid).values())
    assert status.finished and status.complete == 4
    xr.testing.assert_identical(comparable(collate(tmp_path / "sweep")), comparable(reference[1]))
    used = {e["pid"] for _, events in run_logs(tmp_path / "sweep") for e in events}
    assert used <= workers and os.getpid() not in used


def test_figures_of_the_collated_file(reference):
    from gelphase.figures.morphology import morphology_map, pattern_length_2d
    from gelphase.reproduce import load_collated

    directory, ds = reference
    saved = load_collated(directory)
    ax = morphology_map(saved).axes[0]
    final = ds.morphology_mode.isel(time=-1, G=0).values
    for code in np.unique(final):
        line = next(l for l in ax.get_lines() if l.get_label() == MORPHOLOGIES[code])
        np.testing.assert_array_equal(line.get_xdata(), ds.phi_mean.values[final == code])
        np.testing.assert_array_equal(line.get_ydata(), 0.02)
    assert "2D spinodal" in [l.get_label() for l in ax.get_lines()]
    ax = pattern_length_2d(saved, phi_mean=0.45).axes[0]
    points = next(l for l in ax.get_lines() if l.get_label() == "2D")
    np.testing.assert_allclose(points.get_ydata(),
                               ds.peak_wavelength_mean.sel(phi_mean=0.45).isel(time=-1).values)


def test_the_couple_modulus_of_a_sweep_reaches_its_runs(tmp_path):
    data = tomllib.loads(SWEEP)
    assert "couple_modulus" not in tiny_spec().simulation_kwargs()  # the runs' default, 1
    data["grid"]["couple_modulus"] = 0.5
    spec = parse_sweep(data)
    assert spec.simulation_kwargs()["couple_modulus"] == 0.5
    assert all(task.simulation["couple_modulus"] == 0.5 for task in spec.tasks(tmp_path))
    from gelphase.ensembles.run import make_run

    assert make_run(spec.tasks(tmp_path)[0]).couple_modulus == 0.5
    for bad in (-1.0, "stiff", float("nan")):
        data["grid"]["couple_modulus"] = bad
        with pytest.raises(ParameterError, match=r"\[grid\] couple_modulus = .* is out of range: it "
                           "must be a finite number >= 0"):
            parse_sweep(data)
