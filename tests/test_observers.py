"""Observers: user quantities recorded at output times with the built-in diagnostics.

Values and intervals, the crash-safe records, failures of an observer, bad input, resume
with observers, the progress bar as an observer, ``gelphase show``.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from gelphase import Parameters, ParameterError, Simulation, SimulationError, simulate
from gelphase.io import SCALAR_NAMES, RunDirectory, open_run
from gelphase.observers import BUILTIN_NAMES, ObservedState, Observer

PARAMS = Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2)
RUN = dict(L=50, t_end=1e3, seed=1, progress=False)


def spread(state: ObservedState) -> float:
    """max phi - min phi"""
    return float(np.ptp(state.phi))


def quantiles(state: ObservedState):
    return np.quantile(state.phi, [0.1, 0.5, 0.9])


def largest_stress(state: ObservedState) -> float:
    return float(state.sigma.max())


def user_observers():
    return [
        Observer("spread", spread),
        Observer("quantiles", quantiles, interval=3, long_name="phi quantiles 10/50/90 %"),
        Observer("largest_stress", largest_stress, interval=2),
        Observer("seen", lambda s: [s.t, s.index, s.step_size, s.stats.steps, s.threshold]),
    ]


@pytest.fixture(scope="module")
def observed(tmp_path_factory):
    out = tmp_path_factory.mktemp("observed") / "run.nc"
    return simulate(PARAMS, observers=user_observers(), output=out, **RUN), out


def test_builtin_diagnostics_are_the_builtin_observers():
    assert BUILTIN_NAMES == SCALAR_NAMES == (
        "free_energy", "mass", "droplet_count", "mean_droplet_size", "pattern_length",
        "peak_wavelength", "step_size", "steps",
    )


def test_user_observer_values_equal_a_direct_computation(observed):
    ds, out = observed
    phi, sigma, t = ds.phi.values, ds.sigma.values, ds.time.values
    assert t.size == 32
    # every output time (interval 1), on the run's time axis
    assert ds.spread.dims == ("time",)
    np.testing.assert_array_equal(ds.spread.values, np.ptp(phi, axis=1))
    assert ds.spread.attrs == {"long_name": "max phi - min phi", "observer_interval": 1}
    # every third output time, on its own time coordinate; array valued
    assert ds.quantiles.dims == ("time_quantiles", "quantiles_dim_0")
    np.testing.assert_array_equal(ds.time_quantiles.values, t[::3])
    expected = np.stack([np.quantile(p, [0.1, 0.5, 0.9]) for p in phi[::3]])
    np.testing.assert_array_equal(ds.quantiles.values, expected)
    assert ds.quantiles.attrs["long_name"] == "phi quantiles 10/50/90 %"
    assert ds.quantiles.attrs["observer_interval"] == 3
    # the stress accessor is the stored sigma
    np.testing.assert_array_equal(ds.time_largest_stress.values, t[::2])
    np.testing.assert_array_equal(ds.largest_stress.values, sigma[::2].max(axis=1))
    # the observed state: time, index, step size, steps, threshold of the run
    seen = ds.seen.values
    np.testing.assert_array_equal(seen[:, 0], t)
    np.testing.assert_array_equal(seen[:, 1], np.arange(t.size))
    np.testing.assert_array_equal(seen[:, 2], ds.step_size.values)
    np.testing.assert_array_equal(seen[:, 3], ds.steps.values)
    assert np.all(seen[:, 4] == 0.4)
    xr.testing.assert_identical(open_run(out), ds)


def test_observers_change_nothing_else(observed):
    ds, _ = observed
    plain = simulate(PARAMS, **RUN)
    for name in ("phi", "sigma", *BUILTIN_NAMES):
        np.testing.assert_array_equal(ds[name].values, plain[name].values, err_msg=name)
    assert set(ds.data_vars) - set(plain.data_vars) == {"spread", "quantiles", "largest_stress", "seen"}


def test_values_are_in_the_crash_safe_records(tmp_path):
    """An interrupted run leaves records holding the observers due at each output time."""

    def stop(state):
        if state.index == 7:
            raise KeyboardInterrupt  # not an Exception: it interrupts the run, as a kill would
        return 0.0

    out = tmp_path / "run.nc"
    with pytest.raises(KeyboardInterrupt):
        simulate(PARAMS, observers=[*user_observers(), Observer("stop", stop)], output=out, **RUN)
    parts = RunDirectory(out)
    assert parts.rows() == list(range(7))
    for index in parts.rows():
        rec = parts.read_row(index)
        assert ("quantiles" in rec) == (index % 3 == 0)
        assert ("largest_stress" in rec) == (index % 2 == 0)
        assert rec["spread"] == np.ptp(rec["phi"])
        assert set(BUILTIN_NAMES) <= set(rec)


def test_progress_bar_is_an_observer_that_stores_nothing(monkeypatch):
    import tqdm

    bars = []

    class Recorder:
        def __init__(self, **kwargs):
            self.kwargs, self.n, self.descriptions, self.closed = kwargs, 0.0, [], False
            bars.append(self)

        def set_description_str(self, text, refresh=True):
            self.descriptions.append(text)

        def update(self, delta):
            self.n += delta

        def close(self):
            self.closed = True

    monkeypatch.setattr(tqdm, "tqdm", Recorder)
    shown = simulate(PARAMS, **{**RUN, "progress": True})
    (bar,) = bars
    assert bar.kwargs["disable"] is False and bar.closed
    assert len(bar.descriptions) == shown.time.size
    last = shown.isel(time=-1)
    assert bar.descriptions[-1] == (
        f"simulate t={1e3:.3g} h={float(last.step_size):.2g} droplets={int(last.droplet_count)}"
    )
    assert bar.n == pytest.approx(100.0)
    hidden = simulate(PARAMS, **RUN)
    assert bars[1].kwargs["disable"] is True
    for name in ("phi", *BUILTIN_NAMES):
        np.testing.assert_array_equal(shown[name].values, hidden[name].values)
    assert "progress" not in shown


# ----------------------------------------------------------------------- failures
def test_raising_observer_names_itself_and_the_time_and_keeps_the_output(tmp_path):
    def fragile(state):
        if state.t > 50.0:
            raise ZeroDivisionError("no droplets to divide by")
        return 1.0

    out = tmp_path / "fail.nc"
    with pytest.raises(SimulationError) as err:
        simulate(PARAMS, observers=[Observer("spread", spread), Observer("fragile", fragile)],
                 output=out, **RUN)
    e = err.value
    t_fail = float(e.t)
    assert 50.0 < t_fail < 70.0 and e.observer == "fragile"
    assert isinstance(e.__cause__, ZeroDivisionError)
    msg = str(e)
    assert msg.startswith(f"simulation failed at t = {t_fail:.6g} (step size h = ")
    assert "observer 'fragile' raised ZeroDivisionError: no droplets to divide by" in msg
    ds = open_run(out)
    assert msg.endswith(f"; output up to t = {ds.time.values[-1]:.6g} kept in {out}")
    assert ds.attrs["status"] == "failed"
    assert ds.attrs["error"] == (
        f"observer 'fragile' at t = {t_fail:.6g} raised ZeroDivisionError: no droplets to divide by"
    )
    # everything up to the last output time before the failure is kept, observers included
    assert ds.time.values[-1] < t_fail and ds.time.size == 18
    np.testing.assert_array_equal(ds.fragile.values, 1.0)
    np.testing.assert_array_equal(ds.spread.values, np.ptp(ds.phi.values, axis=1))
    xr.testing.assert_identical(e.dataset, ds)
    assert not RunDirectory(out).path.exists()


@pytest.mark.parametrize(
    "function, message",
    [
        (lambda s: "big", r"t = 0 \(.*\): observer 'bad' returned 'big' \(str\): an observer returns a real number"),
        (lambda s: None, r"t = 0 \(.*\): observer 'bad' returned None \(NoneType\)"),
        (lambda s: 1j, r"t = 0 \(.*\): observer 'bad' returned 1j \(complex\)"),
        (lambda s: np.ones(1 + s.index), r"t = 1 \(.*\): observer 'bad' returned an array of shape \(2,\), "
                                         r"but of shape \(1,\) before: an observer's values have a fixed shape"),
        (lambda s: s.phi.__setitem__(0, 0.5), r"t = 0 \(.*\): observer 'bad' raised ValueError: assignment destination is read-only"),
    ],
    ids=["string", "none", "complex", "shape-change", "writes-state"],
)
def test_unusable_observer_values_fail_the_run(function, message):
    with pytest.raises(SimulationError, match="^simulation failed at " + message) as err:
        simulate(PARAMS, observers=[Observer("bad", function)], **RUN)
    assert err.value.observer == "bad"


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Observer("a", 42),
         "observer 'a': function = 42 is not callable: give a function of the observed state"),
        (lambda: Observer("a", spread, interval=0),
         "observer 'a': interval = 0 is out of range: interval must be an integer >= 1 (output steps)"),
        (lambda: Observer("a", spread, interval=2.5),
         "observer 'a': interval = 2.5 is out of range: interval must be an integer >= 1 (output steps)"),
        (lambda: Observer("a", spread, interval=True),
         "observer 'a': interval = True is out of range"),
        (lambda: Observer("2nd", spread),
         "observer name = '2nd' is not a valid name: use letters, digits and underscores, starting with a letter"),
        (lambda: Simulation(PARAMS, L=50, t_end=10, observers=[Observer("mass", spread)]),
         "observer name = 'mass' is reserved: choose a name other than time, x, phi, sigma, progress, "
         "free_energy, mass,"),
        (lambda: Simulation(PARAMS, L=50, t_end=10, observers=[Observer("time_a", spread)]),
         "observer name = 'time_a' is reserved"),
        (lambda: Simulation(PARAMS, L=50, t_end=10, observers=[Observer("a_dim_0", spread)]),
         "observer name = 'a_dim_0' is reserved"),
        (lambda: Simulation(PARAMS, L=50, t_end=10, observers=[Observer("a", spread), Observer("a", quantiles)]),
         "observer name = 'a' is used by more than one observer: names must be unique"),
        (lambda: Simulation(PARAMS, L=50, t_end=10, observers=[spread]),
         "observers[0] = <function spread"),
        (lambda: Simulation(PARAMS, L=50, t_end=10, observers=Observer("a", spread)),
         "observers = Observer('a', interval=1) is not a list of gelphase.observers.Observer"),
    ],
)
def test_bad_observer_input_fails_before_any_work(make, message, monkeypatch):
    from gelphase import simulation

    def no_work(*args, **kwargs):
        raise AssertionError("work started")

    monkeypatch.setattr(simulation, "Discretisation", no_work)
    with pytest.raises(ParameterError) as err:
        make()
    assert str(err.value).startswith(message)


# ----------------------------------------------------------------------- resume, show
class _Interrupt(Exception):
    pass


@pytest.mark.parametrize("solver", ["bdf", "ida"])
def test_observers_survive_an_interrupted_run(tmp_path, monkeypatch, solver):
    if solver == "ida":
        pytest.importorskip("sksundae")
    from gelphase.integrators import get_integrator

    kwargs = dict(RUN, solver=solver, checkpoint_interval=0.0)
    ref = simulate(PARAMS, observers=user_observers(), **kwargs)
    cls = get_integrator(solver)
    original = cls.advance
    calls = {"n": 0}

    def interrupted(self, t):
        calls["n"] += 1
        if calls["n"] == 20:
            raise _Interrupt
        return original(self, t)

    monkeypatch.setattr(cls, "advance", interrupted)
    out = tmp_path / "run.nc"
    with pytest.raises(_Interrupt):
        simulate(PARAMS, observers=user_observers(), output=out, **kwargs)
    monkeypatch.setattr(cls, "advance", original)
    with pytest.raises(ParameterError, match=r"observers = \[none\] do not match the run at .*, started "
                                             r"with observers \[spread \(interval 1\), quantiles \(interval 3\)"):
        Simulation.resume(out)
    resumed = Simulation.resume(out, observers=user_observers())
    names = ("spread", "quantiles", "largest_stress", "time_quantiles", "time_largest_stress")
    if solver == "bdf":
        for name in (*names, "phi", *BUILTIN_NAMES):
            np.testing.assert_array_equal(resumed[name].values, ref[name].values, err_msg=name)
    else:
        for name in names:
            assert resumed[name].shape == ref[name].shape
        # identical before the interruption, within the tolerances after it
        np.testing.assert_array_equal(resumed.spread.values[:19], ref.spread.values[:19])
        np.testing.assert_allclose(resumed.spread.values, ref.spread.values, atol=1e-3)
        np.testing.assert_allclose(resumed.quantiles.values, ref.quantiles.values, atol=1e-3)
    np.testing.assert_array_equal(resumed.time_quantiles.values, ref.time.values[::3])


def test_show_lists_the_observers(observed, tmp_path, capsys):
    from gelphase.cli import main

    _, out = observed
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    ds = open_run(out)
    assert (f"observer spread (every output): {ds.spread.values[0]:.6g} -> {ds.spread.values[-1]:.6g} "
            "(32 values, t = 0 .. 1000)") in text
    assert "observer quantiles (every 3 outputs): shape (3,), last [" in text
    assert "(11 values, t = 0 .. 794.328)" in text
    plain = tmp_path / "plain.nc"
    simulate(PARAMS, output=plain, **RUN)
    assert main(["show", str(plain)]) == 0
    assert "\nobserver " not in capsys.readouterr().out
