"""Sweeps: validation, seeds, run files, manifest, serial vs Dask execution, collation, commands."""

import importlib.util
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from gelphase.cli import main
from gelphase.ensembles import (
    ANALYSIS_NAMES,
    Manifest,
    collate,
    inspect_run,
    load_sweep,
    local_cluster,
    parse_sweep,
    point_id,
    run_logs,
    run_seed,
    run_sweep,
    sweep_status,
)
from gelphase.parameters import ParameterError, Parameters
from conftest import comparable, file_ids

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep_small.toml"

# 2 parameter points x 3 realisations, tiny grid: the reference sweep of these tests
SWEEP = """
[sweep]
name = "tiny"
realisations = 3
seed = 7

[parameters]
phi_mean = 0.4
chi = 3.0
ell = 2.0

[axes]
"G=K" = [0.005, 0.02]

[grid]
L = 32.0
dx = 0.5

[time]
t_end = 1000.0
per_decade = 4
field_times = [10.0]
"""


def tiny_spec(**tables):
    import tomllib

    data = tomllib.loads(SWEEP)
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_sweep(data)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny sweep run serially, in this process."""
    directory = tmp_path_factory.mktemp("serial") / "sweep"
    status = run_sweep(tiny_spec(), directory, serial=True, progress=False)
    assert status.finished and status.complete == 6
    return directory, comparable(collate(directory))


# ----------------------------------------------------------------------------- the sweep file
def test_example_sweep_file_parses():
    spec = load_sweep(EXAMPLE)
    assert spec.name == "small" and spec.shape == (2, 2) and spec.n_runs == 12
    points = spec.points()
    assert [p.index for p in points] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert all(p.parameters.G == p.parameters.K for p in points)
    assert points[1].coords == {"G": 0.005, "chi": 3.0}
    assert spec.output_times()[-1] == 1e4


def test_point_ids_and_seeds_do_not_depend_on_axis_order_or_other_points():
    a = tiny_spec(axes={"chi": [2.8, 3.0]})
    b = parse_sweep({**a.model_dump(), "axes": {"chi": [3.0, 2.8, 3.2], "G=K": [0.02, 0.005]}})
    seeds_a = {(t.point_id, t.realisation): t.seed for t in a.tasks("/d")}
    seeds_b = {(t.point_id, t.realisation): t.seed for t in b.tasks("/d")}
    assert set(seeds_a) < set(seeds_b)
    assert all(seeds_b[k] == v for k, v in seeds_a.items())
    assert len(set(seeds_b.values())) == len(seeds_b)  # all different
    pid = point_id(Parameters(phi_mean=0.4, chi=3.0, G=0.005, K=0.005, ell=2.0))
    ss = np.random.SeedSequence(7, spawn_key=(int(pid[1:9], 16), int(pid[9:13], 16), 2))
    assert run_seed(7, pid, 2) == int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert seeds_a[(pid, 2)] == run_seed(7, pid, 2) and 0 <= run_seed(7, pid, 2) < 2**63


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"sweep": {"realisation": 3}}, "unknown key 'realisation' in [sweep] (did you mean 'realisations'?)"),
        ({"grids": {"L": 3}}, "unknown key 'grids' in the top level (did you mean 'grid'?)"),
        ({"axes": {"chii": [1.0]}}, "[axes] 'chii': unknown parameter 'chii' (did you mean 'chi'?)"),
        ({"axes": {"chi": []}}, "[axes] chi = []: an axis needs at least one value"),
        ({"axes": {"G=K": [0.01, -0.01]}}, "[axes] G=K = -0.01: G = -0.01 is out of range: G must be >= 0"),
        ({"axes": {"chi": [3.0, "x"]}}, "[axes] chi contains 'x', which is not a real number"),
        ({"axes": {"chi": [3.0, 3]}}, "[axes] chi contains 3 more than once"),
        ({"axes": {"flux": ["A", "C"]}}, "[axes] flux = C: flux = 'C' is not a known flux form"),
        ({"axes": {"G": [0.1]}}, "parameter 'G' is already varied by axis 'G=K'"),
        ({"parameters": {"phi_mean": 1.5}}, "phi_mean = 1.5 is out of range"),
        ({"parameters": {"kappa": 1.0}}, "[parameters] unknown parameter 'kappa'"),
        ({"sweep": {"realisations": 0}}, "[sweep] realisations = 0: input should be greater than or equal to 1"),
        ({"sweep": {"seed": -1}}, "[sweep] seed = -1: input should be greater than or equal to 0"),
        ({"grid": {"L": -1.0}}, "[grid] L = -1.0: input should be greater than 0"),
        ({"time": {"field_times": [11.0]}}, "[time] field_times contains 11, which is not an output time"),
        ({"time": {"field_times": "last"}}, "[time] field_times = 'last'"),
    ],
)
def test_bad_sweep_files_are_rejected_with_clear_messages(change, message):
    with pytest.raises(ParameterError) as info:
        tiny_spec(**change)
    assert message in str(info.value)


def test_missing_tables_and_keys():
    with pytest.raises(ParameterError, match=r"missing table \[sweep\]"):
        parse_sweep({"grid": {"L": 10.0}, "time": {"t_end": 1.0}})
    with pytest.raises(ParameterError, match=r"missing key 'realisations' in \[sweep\]"):
        parse_sweep({"sweep": {"seed": 1}, "grid": {"L": 10.0}, "time": {"t_end": 1.0},
                     "parameters": {"phi_mean": 0.4, "chi": 3.0}})
    with pytest.raises(ParameterError, match=r"\[parameters\] missing required parameter\(s\): chi"):
        parse_sweep({"sweep": {"seed": 1, "realisations": 1}, "grid": {"L": 10.0},
                     "time": {"t_end": 1.0}, "parameters": {"phi_mean": 0.4}})


def test_bad_sweep_file_fails_on_the_command_line_before_any_run(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(SWEEP.replace('"G=K" = [0.005, 0.02]', '"G=K" = []'))
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "-o", str(out), "--serial", "--quiet"]) == 2
    assert "[axes] G=K = []: an axis needs at least one value" in capsys.readouterr().err
    assert not out.exists()
    # an unknown solver option is caught by building the first run's integrator
    cfg.write_text(SWEEP + "\n[solver]\noptions = { max_ordr = 3 }\n")
    assert main(["sweep", str(cfg), "-o", str(out), "--serial", "--quiet"]) == 2
    assert "[solver] options = {'max_ordr': 3}" in capsys.readouterr().err
    assert not out.exists()


# ----------------------------------------------------------------------------- running
def test_serial_sweep_writes_self_describing_run_files(reference):
    directory, ds = reference
    spec = tiny_spec()
    assert json.loads((directory / "sweep.json").read_text())["sweep"]["seed"] == 7
    manifest = Manifest(directory)
    for task in spec.tasks(directory):
        path = Path(task.output)
        assert inspect_run(path, seed=task.seed, n_times=task.n_times).state == "complete"
        assert manifest.runs[task.run_id]["status"] == "complete"
        assert manifest.runs[task.run_id]["bytes"] == path.stat().st_size
        with xr.open_dataset(path, engine="h5netcdf") as run:
            assert run.attrs["seed"] == task.seed and run.attrs["realisation"] == task.realisation
            assert run.attrs["point_id"] == task.point_id and run.attrs["root_seed"] == 7
            assert run.attrs["G"] == run.attrs["K"] == task.parameters["G"]
            np.testing.assert_array_equal(run.attrs["field_times"], [10.0, 1000.0])
        assert not (path.parent / (path.name + ".parts")).exists()
    point = json.loads((Path(spec.tasks(directory)[0].output).parent / "point.json").read_text())
    assert point["coords"] == {"G": 0.005} and point["parameters"]["K"] == 0.005


def test_collated_dataset_layout_and_statistics(reference):
    directory, ds = reference
    assert dict(ds.sizes) == {"G": 2, "realisation": 3, "time": ds.sizes["time"]}
    np.testing.assert_array_equal(ds.K.values, ds.G.values)
    assert (ds.status == 1).all() and ds.attrs["runs_complete"] == 6
    for name in ANALYSIS_NAMES:
        assert ds[name].dims == ("G", "realisation", "time")
        np.testing.assert_allclose(ds[f"{name}_mean"], np.nanmean(ds[name], axis=1), rtol=1e-14)
        np.testing.assert_allclose(ds[f"{name}_std"], np.nanstd(ds[name], axis=1, ddof=1), rtol=1e-12)
    # pattern length is NaN where there is no droplet: statistics ignore those realisations
    count = ds.droplet_count.values
    assert np.array_equal(np.isnan(ds.pattern_length.values), count == 0)
    np.testing.assert_array_equal(ds.pattern_length_count, (count > 0).sum(axis=1))
    assert ds.arrest_time.dims == ("G", "realisation")
    # the stored file is the returned dataset
    with xr.open_dataset(directory / "collated.nc", engine="h5netcdf") as saved:
        xr.testing.assert_identical(comparable(saved.load()), ds)
    assert json.loads(ds.attrs["sweep"])["axes"] == {"G=K": [0.005, 0.02]}


def test_two_worker_local_cluster_gives_the_serial_result(reference, tmp_path):
    from distributed import Client

    with local_cluster(2) as cluster, Client(cluster) as client:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert all(w.startswith("tcp://127.0.0.1:") for w in client.nthreads())
        assert set(client.nthreads().values()) == {1} and len(client.nthreads()) == 2
        # as with --scheduler: the sweep connects to the running cluster by its address
        status = run_sweep(tiny_spec(), tmp_path / "sweep", scheduler=cluster.scheduler_address,
                           progress=False)
        workers = set(client.run(os.getpid).values())
    assert status.finished and status.complete == 6
    xr.testing.assert_identical(comparable(collate(tmp_path / "sweep")), reference[1])
    used = {e["pid"] for _, events in run_logs(tmp_path / "sweep") for e in events}
    assert used <= workers and os.getpid() not in used


def test_rerun_of_a_finished_sweep_computes_nothing(reference, tmp_path):
    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    before = file_ids(directory)
    logs = dict(run_logs(directory))
    (directory / "manifest.json").unlink()  # the files are the truth
    status = run_sweep(tiny_spec(), directory, serial=True, progress=False)
    assert status.finished and file_ids(directory) == before and dict(run_logs(directory)) == logs
    assert len(Manifest(directory).runs) == 6


def test_extended_sweep_reuses_finished_runs(reference, tmp_path):
    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    before = file_ids(directory)
    bigger = tiny_spec(sweep={"realisations": 4}, axes={"G=K": [0.005, 0.02, 0.01]})
    status = run_sweep(bigger, directory, serial=True, progress=False)
    assert status.finished and status.complete == 12
    after = file_ids(directory)
    assert all(after[p] == ident for p, ident in before.items())
    ds = comparable(collate(directory, write=False))
    old = reference[1]
    for name in ANALYSIS_NAMES:
        xr.testing.assert_identical(ds[name].sel(G=[0.005, 0.02], realisation=[0, 1, 2]), old[name])


def test_directory_with_other_run_settings_is_refused(reference, tmp_path):
    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    with pytest.raises(ParameterError, match=r"different run settings \(time.t_end: 10000.0 here, 1000.0 there\)"):
        run_sweep(tiny_spec(time={"t_end": 10000.0}), directory, serial=True, progress=False)
    with pytest.raises(ParameterError, match="seed: 8 here, 7 there"):
        run_sweep(tiny_spec(sweep={"seed": 8}), directory, serial=True, progress=False)


def test_corrupt_and_half_written_files_are_redone(reference, tmp_path):
    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    tasks = tiny_spec().tasks(directory)
    bad = Path(tasks[1].output)
    data = bad.read_bytes()
    bad.write_bytes(data[: len(data) // 2])  # a half-written file under the final name
    Path(tasks[4].output).rename(tasks[4].output + ".tmp")  # an assembly killed before its rename
    status = sweep_status(directory)
    assert status.states[tasks[1].run_id].state == "corrupt"
    assert status.states[tasks[4].run_id].state == "pending" and status.complete == 4
    run_sweep(tiny_spec(), directory, serial=True, progress=False)
    assert not Path(tasks[4].output + ".tmp").exists()
    xr.testing.assert_identical(comparable(collate(directory)), reference[1])
    events = dict(run_logs(directory))
    assert [e["event"] for e in events[tasks[1].run_id]] == ["start", "complete", "corrupt", "start", "complete"]


def test_failed_runs_are_recorded_and_do_not_stop_the_sweep(tmp_path, monkeypatch, capsys):
    from gelphase.integrators.base import IntegrationError
    from gelphase.integrators.bdf import BDFIntegrator

    advance = BDFIntegrator.advance

    def failing(self, t):
        if self.disc.params.G == 0.02 and t > 20:
            raise IntegrationError(self.t, 1e-3, "injected failure")
        return advance(self, t)

    monkeypatch.setattr(BDFIntegrator, "advance", failing)
    directory = tmp_path / "sweep"
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(SWEEP)
    assert main(["sweep", str(cfg), "-o", str(directory), "--serial", "--quiet"]) == 0
    status = sweep_status(directory)
    assert status.finished and status.complete == 3 and status.failed == 3
    assert all("injected failure" in msg for msg in status.failed_runs().values())
    assert main(["status", str(directory)]) == 0
    shown = capsys.readouterr().out
    assert "complete 3, failed 3" in shown and "failed runs:" in shown
    assert "(G=0.02): integration failed at t = " in shown and "injected failure" in shown
    ds = collate(directory)
    np.testing.assert_array_equal(ds.status.values, [[1, 1, 1], [2, 2, 2]])
    assert (ds.t_reached.sel(G=0.02) < 1000).all() and np.isnan(ds.free_energy_mean.sel(G=0.02)).all()
    assert np.isfinite(ds.free_energy.sel(G=0.02).isel(time=0)).all()  # kept up to the failure
    # failed runs are done: a rerun does not repeat them
    monkeypatch.setattr(BDFIntegrator, "advance", advance)
    before = file_ids(directory)
    assert main(["sweep", str(cfg), "-o", str(directory), "--serial", "--quiet"]) == 0
    assert file_ids(directory) == before


def test_other_errors_are_recorded_and_retried_by_the_next_sweep(tmp_path, monkeypatch, capsys):
    import gelphase.ensembles.run as ens

    original = ens._SweepRun.run

    def broken(self, resume=False):
        if self.params.G == 0.02:
            raise OSError("disk on fire")
        return original(self, resume)

    monkeypatch.setattr(ens._SweepRun, "run", broken)
    directory = tmp_path / "sweep"
    status = run_sweep(tiny_spec(), directory, serial=True, progress=False)
    assert not status.finished and status.complete == 3 and len(status.errors) == 3
    assert all(msg == "OSError: disk on fire" for msg in status.errors.values())
    assert "runs that raised an error" in status.summary()
    monkeypatch.setattr(ens._SweepRun, "run", original)
    status = run_sweep(tiny_spec(), directory, serial=True, progress=False)
    assert status.finished and status.complete == 6 and not status.errors


def test_status_and_collate_commands(reference, tmp_path, capsys):
    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    shutil.rmtree(directory / "runs" / tiny_spec().points()[1].id)
    assert main(["status", str(directory), "--runs"]) == 0
    shown = capsys.readouterr().out
    assert "2 parameter point(s) x 3 realisation(s) = 6 runs" in shown
    assert "complete 3, failed 0, interrupted 0, pending 3" in shown and shown.count(": pending") == 3
    out = tmp_path / "partial.nc"
    assert main(["collate", str(directory), "-o", str(out), "--fields"]) == 0
    assert "collated 3 complete, 0 failed and 3 missing runs" in capsys.readouterr().out
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.phi_final.dims == ("G", "realisation", "x") and ds.sizes["x"] == 64
        assert np.isnan(ds.phi_final.sel(G=0.02)).all() and (ds.status.sel(G=0.02) == 0).all()
        np.testing.assert_allclose(ds.phi_final.sel(G=0.005).mean("x"), 0.4, rtol=1e-10)
    assert main(["status", str(tmp_path / "nowhere")]) == 2
    assert "is not a sweep directory" in capsys.readouterr().err
    if importlib.util.find_spec("zarr") is None:  # zarr is optional
        assert main(["collate", str(directory), "--format", "zarr"]) == 2
        assert "needs the 'zarr' package" in capsys.readouterr().err


def test_interrupted_run_with_an_unusable_checkpoint_is_restarted(reference, tmp_path):
    from gelphase.io import RunDirectory
    from gelphase.simulation import Simulation

    directory = tmp_path / "sweep"
    shutil.copytree(reference[0], directory)
    task = tiny_spec().tasks(directory)[2]
    out = Path(task.output)
    out.unlink()
    sim = Simulation(Parameters.from_dict(task.parameters), seed=task.seed, **task.simulation)
    parts = RunDirectory(out)
    parts.create(sim.config())
    parts.write_checkpoint({"next_index": np.int64(3)})  # not a state the integrator can use
    assert sweep_status(directory).states[task.run_id].state == "interrupted"
    run_sweep(tiny_spec(), directory, serial=True, progress=False)
    kinds = [e["event"] for e in dict(run_logs(directory))[task.run_id]]
    assert kinds[-3:] == ["resume", "restart", "complete"]
    xr.testing.assert_identical(comparable(collate(directory)), reference[1])


def test_ensemble_without_axes_and_a_string_axis(tmp_path):
    import tomllib

    data = tomllib.loads(SWEEP)
    del data["axes"]
    data["parameters"].update(G=0.01, K=0.01)
    data["sweep"]["realisations"] = 2
    plain = parse_sweep(data)
    assert plain.shape == () and plain.n_runs == 2
    run_sweep(plain, tmp_path / "plain", serial=True, progress=False)
    ds = collate(tmp_path / "plain")
    assert ds.droplet_count.dims == ("realisation", "time") and ds.droplet_count_mean.dims == ("time",)
    assert ds.point_id.item() == plain.points()[0].id

    data["axes"] = {"flux": ["A", "B"]}
    data["sweep"]["realisations"] = 1
    flux = parse_sweep(data)
    run_sweep(flux, tmp_path / "flux", serial=True, progress=False)
    collate(tmp_path / "flux")
    with xr.open_dataset(tmp_path / "flux" / "collated.nc", engine="h5netcdf") as saved:
        assert list(saved.flux.values) == ["A", "B"]
        # the same noise seed is never reused across points
        assert saved.seed.sel(flux="A").item() != saved.seed.sel(flux="B").item()
        assert (saved.status == 1).all()


# ----------------------------------------------------------------------------- fast-forward
# two stiff points on a short domain: most runs arrest and are fast-forwarded before t_end
ARRESTING = dict(axes={"G=K": [0.05, 0.1]}, grid={"L": 64.0},
                 time={"t_end": 1e6, "per_decade": 4, "field_times": []}, sweep={"realisations": 2})


def _fast_forward_attrs(directory):
    out = {}
    for path in sorted(Path(directory).glob("runs/*/r*.nc")):
        with xr.open_dataset(path, engine="h5netcdf") as run:
            out[path.relative_to(directory)] = (run.attrs.get("fast_forward_options"),
                                                run.attrs.get("fast_forwarded_from"))
    return out


def test_sweep_runs_are_fast_forwarded_by_default_and_single_runs_are_not(reference, tmp_path):
    from gelphase import Simulation
    from gelphase.config import parse_run_config
    from gelphase.fastforward import FastForward

    defaults = json.dumps(FastForward().to_dict(), sort_keys=True)
    # a sweep without [solver] fast_forward: every run carries the default options
    assert tiny_spec().simulation_kwargs()["fast_forward"] is True
    attrs = _fast_forward_attrs(reference[0])
    assert len(attrs) == 6 and all(options == defaults for options, _ in attrs.values())
    # the sweep's own options reach the runs; false turns it off
    table = tiny_spec(solver={"fast_forward": {"window": 0.5}})
    assert all(t.simulation["fast_forward"] == {"window": 0.5} for t in table.tasks(tmp_path))
    off = tiny_spec(solver={"fast_forward": False}, sweep={"realisations": 1}, axes={"G=K": [0.02]})
    assert run_sweep(off, tmp_path / "off", serial=True, progress=False).complete == 1
    assert list(_fast_forward_attrs(tmp_path / "off").values()) == [(None, None)]
    # a single run (run file or Simulation) integrates to the end unless asked
    cfg = parse_run_config({"parameters": {"phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01,
                                           "ell": 2.0}, "grid": {"L": 32.0}, "time": {"t_end": 10.0}})
    assert cfg.simulation_kwargs()["fast_forward"] is False
    assert Simulation(cfg.params, L=32.0, t_end=10.0).fast_forward is None


def test_fast_forwarded_sweep_does_not_depend_on_the_number_of_workers(tmp_path):
    from distributed import Client

    spec = tiny_spec(**ARRESTING)
    serial = run_sweep(spec, tmp_path / "serial", serial=True, progress=False)
    assert serial.complete == 4
    with local_cluster(2) as cluster, Client(cluster):
        parallel = run_sweep(spec, tmp_path / "parallel", scheduler=cluster.scheduler_address,
                             progress=False)
    assert parallel.complete == 4
    a, b = _fast_forward_attrs(tmp_path / "serial"), _fast_forward_attrs(tmp_path / "parallel")
    assert a == b
    forwarded = [t for _, t in a.values() if t is not None]
    assert forwarded and all(0 < t < 1e6 for t in forwarded)  # the test exercises the fast-forward
    ds = comparable(collate(tmp_path / "serial"))
    xr.testing.assert_identical(ds, comparable(collate(tmp_path / "parallel")))
    np.testing.assert_array_equal(np.isfinite(ds.fast_forwarded_from).sum(), len(forwarded))
