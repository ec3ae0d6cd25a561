"""Fast-forward of arrested runs (gelphase.fastforward): the whole-domain steady-state solver,
its growth rates against the Bloch spectra of gelphase.patterns, the criterion, runs that are
and are not fast-forwarded, options, run files, the command line, and resume after a kill."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from gelphase import Parameters, ParameterError, Simulation, simulate
from gelphase.discretisation import Discretisation
from gelphase.fastforward import (
    FastForward,
    certify,
    error_norm,
    growth_rates,
    nearest_steady_state,
    stagnant,
)
from gelphase.grid import PeriodicGrid
from gelphase.io import RunDirectory, open_run
from gelphase.patterns import bloch_growth_rates, steady_state

B1 = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
FAST = dict(progress=False)
DATA = ("phi", "sigma", "free_energy", "mass", "droplet_count", "mean_droplet_size",
        "pattern_length", "peak_wavelength", "step_size", "steps")

# a B1-like run that arrests (17 droplets from t ~ 2e4 on) and is certified at t ~ 1.6e7
ARRESTING = dict(L=200.0, t_end=1e8, seed=1)


@pytest.fixture(scope="module")
def lattice12():
    """A stable steady pattern of period 12 (Bloch-stable band [9.2, > 150] at G = 0.01)."""
    return steady_state(B1, 12.0, dx=0.5)


@pytest.fixture(scope="module")
def lattice8():
    """An unstable steady pattern of period 8 (below the stable band)."""
    return steady_state(B1, 8.0, dx=0.5)


def _whole(state, m):
    """The pattern repeated m times: its discretisation and state vector."""
    disc = Discretisation(state.params, PeriodicGrid(state.period * m, state.dx))
    return disc, disc.consistent_state(np.tile(state.phi, m))


# --------------------------------------------------------------------------- steady states
def test_steady_state_solver_reaches_round_off_at_fixed_mass(lattice12):
    disc, y = _whole(lattice12, 5)
    phi = y[::3]
    x = disc.grid.x
    # a smooth perturbation spanning the domain (mass kept) and a droplet moved
    start = phi + 2e-4 * np.cos(2 * np.pi * x / disc.grid.L) + 1e-4 * np.sin(6 * np.pi * x / disc.grid.L)
    start += phi.mean() - start.mean()
    s = nearest_steady_state(disc, disc.consistent_state(start))
    assert s.converged and s.reason == ""
    assert s.residual < 1e-13
    f = disc.rhs(s.y)
    terms = abs(disc.jacobian_sparse(s.y)) @ np.abs(s.y)  # size of the terms of each row
    assert np.max(np.abs(f) / terms) < 1e-13  # every row at round-off, algebraic ones too
    assert abs(np.sum(s.y[::3]) - np.sum(start)) < 1e-12 * np.sum(start)
    assert abs(s.multipliers[0]) < 1e-15 and abs(s.multipliers[1]) < 1e-12
    # it is the lattice again (up to a translation, which the energy does not see)
    assert disc.free_energy(s.y[::3]) == pytest.approx(disc.free_energy(phi), rel=1e-9)
    assert s.distance == pytest.approx(error_norm(s.y[::3] - start, start, 1e-6, 1e-8))
    # from the steady state itself: no step
    again = nearest_steady_state(disc, y)
    assert again.converged and again.distance < 1e-6 and again.iterations <= 2


def test_steady_state_solver_stops_early_far_from_a_steady_state(lattice12):
    disc, y = _whole(lattice12, 5)
    phi = y[::3].copy()
    start = phi + 1e-2 * np.cos(2 * np.pi * disc.grid.x / disc.grid.L)
    s = nearest_steady_state(disc, disc.consistent_state(start), distance_limit=10.0)
    assert not s.converged and s.iterations == 1
    assert "from the state (limit 10)" in s.reason


def test_a_pattern_between_its_grid_images_has_no_steady_state_nearby(lattice12):
    """Half way between the pinned and the repelled image there is no steady state; at the
    repelled image Newton converges with the translation border and the grid's pinning shows
    as a positive translation rate."""
    from gelphase.patterns.model import _resample_periodic

    disc, y = _whole(lattice12, 5)
    phi = y[::3]
    rates = growth_rates(disc, y)
    assert rates.translation_rate < -1e-7  # the grid pins this image
    for shift, converged in ((0.25, False), (0.5, True)):
        moved = _resample_periodic(phi, phi.size, shift / phi.size)
        moved += phi.mean() - moved.mean()
        s = nearest_steady_state(disc, disc.consistent_state(moved))
        assert s.converged is converged
        if converged:
            assert s.residual < 1e-13
            assert growth_rates(disc, s.y).translation_rate > 1e-7  # repelled


# --------------------------------------------------------------------------- growth rates
@pytest.mark.parametrize("period, m", [(12.0, 4), (8.0, 3)], ids=["stable", "unstable"])
def test_growth_rates_are_the_bloch_rates_of_the_repeated_pattern(period, m, lattice12, lattice8):
    state = lattice12 if period == 12.0 else lattice8
    disc, y = _whole(state, m)
    whole = growth_rates(disc, y, method="dense")
    assert abs(whole.mass_rate) < 1e-12
    bloch = []
    for j in range(m):
        spec = bloch_growth_rates(state, 2 * np.pi * j / (m * period), n_modes=40, method="dense")
        bloch.extend(spec.growth_rates.real)
        if j == 0:
            assert whole.translation_rate == pytest.approx(spec.excluded["translation"].real,
                                                           abs=1e-12)
    bloch = np.sort(bloch)[::-1]
    n = 12
    np.testing.assert_allclose(whole.rates.real[:n], bloch[:n], rtol=1e-7, atol=1e-12)
    # the sparse method (shift-invert Arnoldi at several shifts) finds the leading ones
    sparse = growth_rates(disc, y, method="sparse")
    assert sparse.max_growth == pytest.approx(whole.max_growth, rel=1e-5, abs=1e-13)
    # (each rate to ~1e-4 of the shift that resolves it, 1e-10 at the smallest)
    np.testing.assert_allclose(sparse.rates.real[:4], whole.rates.real[:4], rtol=1e-5, atol=1e-12)
    assert sparse.mass_rate == pytest.approx(0.0, abs=1e-12)
    assert sparse.translation_rate == pytest.approx(whole.translation_rate, abs=1e-12)
    assert (whole.max_growth > 1e-5) is (period == 8.0)


def test_certify_rejects_an_unstable_lattice_and_accepts_a_stable_one(lattice12, lattice8):
    options = FastForward()
    disc, y = _whole(lattice8, 4)
    cert = certify(disc, y, options, rtol=1e-6, atol=1e-8, threshold=0.4)
    assert not cert.certified and "unstable" in cert.reason
    # the neighbour-exchange (period-doubling) Bloch mode, q = pi / lambda
    bloch = bloch_growth_rates(lattice8, np.pi / 8.0, method="dense").max_growth
    assert cert.spectrum.max_growth == pytest.approx(bloch, rel=1e-9)
    assert f"growth rate {bloch:.3g} > rate_tol = 1e-09" in cert.reason
    disc, y = _whole(lattice12, 4)
    cert = certify(disc, y, options, rtol=1e-6, atol=1e-8, threshold=0.4)
    assert cert.certified, cert.reason
    assert cert.steady.distance < 1e-6 and cert.spectrum.max_growth < 0


def test_stagnation_criterion():
    opt = FastForward(window=1.0, energy_tol=1e-3)
    times = np.array([0.0, 1.0, 3.0, 10.0, 30.0, 100.0])
    energies = np.array([10.0, 9.0, 5.0, 1.0, 1.0005, 1.0009])
    assert stagnant(times, [0, 0, 4, 4, 4, 4], energies, opt)
    assert not stagnant(times, [0, 0, 4, 5, 4, 4], energies, opt)  # count changed in the window
    assert not stagnant(times[:4], [0, 0, 4, 4], energies[:4], opt)  # window not yet covered
    assert not stagnant(times, [0, 0, 4, 4, 4, 4], energies, FastForward(energy_tol=1e-4))
    assert not stagnant(times[:1], [0], energies[:1], opt)


# --------------------------------------------------------------------------- runs
@pytest.fixture(scope="module")
def arrested_pair():
    full = simulate(B1, **ARRESTING, **FAST)
    fast = simulate(B1, **ARRESTING, fast_forward=True, **FAST)
    return full, fast


def test_an_arrested_run_is_fast_forwarded_and_agrees_with_the_full_run(arrested_pair):
    full, fast = arrested_pair
    t_ff = fast.attrs["fast_forwarded_from"]
    assert 1e6 < t_ff < 1e8
    assert fast.attrs["fast_forward_max_growth_rate"] <= 1e-9
    assert fast.attrs["fast_forward_distance"] <= 1.0
    assert fast.attrs["fast_forward_checks"] >= 1
    assert "steady state" in fast.attrs["fast_forward_last_check"]
    assert fast.attrs["stats_steps"] < full.attrs["stats_steps"]
    assert fast.attrs["status"] == "complete"
    # identical up to the fast-forward, within the run's tolerance after it
    before = fast.time.values <= t_ff
    for name in DATA:
        np.testing.assert_array_equal(fast[name].values[before], full[name].values[before],
                                      err_msg=name)
    np.testing.assert_array_equal(fast.droplet_count.values, full.droplet_count.values)
    np.testing.assert_array_equal(fast.pattern_length.values, full.pattern_length.values)
    # the full run's free energy is within its own integration error of the steady state's
    # (measured on an AVX2 machine: 1.8e-10 above it at t = 2e7, 4e-11 below it at 2.5e7, then
    # back; within 1e-10 on another CPU) and reaches it to round-off (1e-14 from t = 3e7 on)
    np.testing.assert_allclose(fast.free_energy.values, full.free_energy.values, rtol=1e-9)
    np.testing.assert_allclose(fast.free_energy.values[-3:], full.free_energy.values[-3:], rtol=1e-12)
    np.testing.assert_allclose(fast.mass.values, full.mass.values, rtol=1e-13)
    # the droplet sizes are first order in phi: the full run's state within its tolerance of
    # the steady state (the error norm below) bounds them at ~rtol = 1e-6; measured on an AVX2
    # machine 1.3e-9 at t = 2e7 and 3.7e-10 from 3e7 to the end (within 1e-9 on another CPU)
    np.testing.assert_allclose(fast.mean_droplet_size.values, full.mean_droplet_size.values,
                               rtol=1e-8)
    phi_f, phi = fast.phi.values, full.phi.values
    for i in np.flatnonzero(~before):
        assert error_norm(phi_f[i] - phi[i], phi[i], 1e-6, 1e-8) <= 1.0
    # after it: the steady state at every output time, no integration
    after = ~before
    assert np.all(np.isnan(fast.step_size.values[after]))
    assert np.all(fast.steps.values[after] == fast.steps.values[before][-1])
    np.testing.assert_array_equal(phi_f[after], np.broadcast_to(phi_f[after][0], phi_f[after].shape))


def test_a_run_at_an_unstable_lattice_is_not_fast_forwarded(lattice8):
    """The stagnation criterion holds from the start (the lattice is steady), the checks find
    its growth rate and reject it; the output is that of the run without fast-forward."""
    initial = np.tile(lattice8.phi, 8)
    kw = dict(L=64.0, t_end=1e5, initial=initial, **FAST)
    fast = simulate(B1, fast_forward=True, **kw)
    assert "fast_forwarded_from" not in fast.attrs
    assert fast.attrs["fast_forward_checks"] >= 2
    assert "unstable: growth rate 0.000165" in fast.attrs["fast_forward_last_check"]
    full = simulate(B1, **kw)
    for name in DATA:
        np.testing.assert_array_equal(fast[name].values, full[name].values, err_msg=name)


def test_a_coarsening_local_run_is_never_fast_forwarded():
    params = Parameters(phi_mean=0.4, chi=2.5, G=0.01, K=0.01, ell=0.0)
    kw = dict(L=400.0, t_end=1e8, seed=0, **FAST)
    fast = simulate(params, fast_forward={"retry": 0.0}, **kw)
    assert "fast_forwarded_from" not in fast.attrs
    counts = fast.droplet_count.values
    assert counts.max() > counts[-1] > 1  # it coarsened to the end
    full = simulate(params, **kw)
    for name in DATA:
        np.testing.assert_array_equal(fast[name].values, full[name].values, err_msg=name)


def test_fast_forward_options_round_trip_through_the_run_configuration(tmp_path):
    sim = Simulation(B1, L=20, t_end=10, fast_forward={"window": 0.5, "rate_tol": 1e-10}, **FAST)
    assert sim.fast_forward == FastForward(window=0.5, rate_tol=1e-10)
    config = sim.config()
    assert config["fast_forward"]["window"] == 0.5
    assert Simulation.from_config(config).fast_forward == sim.fast_forward
    assert "fast_forward" not in Simulation(B1, L=20, t_end=10, **FAST).config()
    assert Simulation(B1, L=20, t_end=10, fast_forward=True, **FAST).fast_forward == FastForward()
    ds = simulate(B1, L=20, t_end=10, fast_forward=True, **FAST)
    assert '"window": 1.0' in ds.attrs["fast_forward_options"]
    assert ds.attrs["fast_forward_checks"] == 0
    assert "fast_forward_options" not in simulate(B1, L=20, t_end=10, **FAST).attrs


@pytest.mark.parametrize(
    "value, message",
    [
        ("yes", "fast_forward = 'yes' is not a bool or a dict of options: use True, False or "
                "e.g. {'window': 1.0, 'rate_tol': 1e-9} (options: window, energy_tol, state_tol, "
                "rate_tol, retry, method, max_newton)"),
        (1, "fast_forward = 1 is not a bool or a dict of options"),
        ({"windows": 1.0}, "fast_forward has no option 'windows': the options are window, "
                           "energy_tol, state_tol, rate_tol, retry, method, max_newton"),
        ({"window": 0}, "fast_forward window = 0 is out of range: window must be > 0 and "
                        "finite (decades of output time)"),
        ({"energy_tol": -1e-3}, "fast_forward energy_tol = -0.001 is out of range: energy_tol "
                                "must be >= 0 and finite"),
        ({"state_tol": math.inf}, "fast_forward state_tol = inf is out of range: state_tol must "
                                  "be > 0 and finite (multiples of the error norm)"),
        ({"rate_tol": "1e-9"}, "fast_forward rate_tol = '1e-9' is out of range: rate_tol must "
                               "be >= 0 and finite"),
        ({"retry": -0.5}, "fast_forward retry = -0.5 is out of range: retry must be >= 0 and "
                          "finite (decades of output time)"),
        ({"method": "eig"}, "fast_forward method = 'eig' is not a known method: choose 'auto', "
                            "'dense' or 'sparse'"),
        ({"max_newton": 2.5}, "fast_forward max_newton = 2.5 is out of range: max_newton must be "
                              "an integer >= 1"),
    ],
)
def test_bad_fast_forward_options_fail_before_any_work(tmp_path, value, message):
    out = tmp_path / "run.nc"
    with pytest.raises(ParameterError) as info:
        Simulation(B1, L=20, t_end=10, output=out, fast_forward=value, **FAST)
    assert message in str(info.value)
    assert not out.exists() and not RunDirectory(out).path.exists()


def test_run_file_and_command_line(tmp_path, run_file, gelphase_cli):
    from gelphase.config import load_run_config

    text = run_file.read_text()
    on = tmp_path / "on.toml"
    on.write_text(text + "[solver]\nfast_forward = true\n")
    assert load_run_config(on).simulation_kwargs()["fast_forward"] is True
    table = tmp_path / "table.toml"
    table.write_text(text + "[solver.fast_forward]\nwindow = 0.5\nmethod = \"sparse\"\n")
    assert load_run_config(table).simulation_kwargs()["fast_forward"] == {"window": 0.5,
                                                                          "method": "sparse"}
    bad = tmp_path / "bad.toml"
    bad.write_text(text + "[solver.fast_forward]\nwindow = -1\n")
    with pytest.raises(ParameterError, match=r"bad.toml: \[solver\] fast_forward window = -1 is "
                                             r"out of range: window must be > 0"):
        load_run_config(bad)
    bad.write_text(text + "[solver]\nfast_forward = \"on\"\n")
    with pytest.raises(ParameterError, match=r"\[solver\] fast_forward = 'on' is not a bool"):
        load_run_config(bad)

    out = tmp_path / "a.nc"
    code, _, err = gelphase_cli("simulate", run_file, "-o", out, "--quiet", "--fast-forward")
    assert code == 0, err
    assert open_run(out).attrs["fast_forward_options"].startswith("{")
    out = tmp_path / "b.nc"
    assert gelphase_cli("simulate", table, "-o", out, "--quiet", "--fast-forward")[0] == 0
    assert '"method": "sparse"' in open_run(out).attrs["fast_forward_options"]  # table kept
    out = tmp_path / "c.nc"
    assert gelphase_cli("simulate", on, "-o", out, "--quiet", "--no-fast-forward")[0] == 0
    assert "fast_forward_options" not in open_run(out).attrs


# --------------------------------------------------------------------------- resume
# A user observer that takes 20 ms per output time after t = 1e6, so that a kill can land
# between the fast-forward and the end of the run.
KILLED_RUN = """
import sys
import time

from gelphase import Parameters, simulate
from gelphase.observers import Observer
from gelphase.simulation import default_output_times


def slow(state):
    if state.t > 1e6:
        time.sleep(0.02)
    return state.t


def observers():
    return [Observer("slow", slow)]


if __name__ == "__main__":
    simulate(Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), L=200.0,
             times=default_output_times(1e8, per_decade=20), seed=1, checkpoint_interval=0.0,
             fast_forward=True, progress=False, observers=observers(), output=sys.argv[1])
"""


def _kill_after_rows(cmd, parts, rows, timeout=120):
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + timeout
    while time.time() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"run ended before it could be killed: {proc.stderr.read().decode()}")
        if parts.exists() and len(list(parts.glob("row-*.npz"))) >= rows:
            break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL


@pytest.fixture(scope="module")
def killed_reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("killed")
    script = d / "killed_run.py"
    script.write_text(KILLED_RUN)
    ref = d / "ref.nc"
    subprocess.run([sys.executable, str(script), str(ref)], check=True)
    ds = open_run(ref)
    index = int(np.flatnonzero(ds.time.values == ds.attrs["fast_forwarded_from"])[0])
    sys.path.insert(0, str(d))
    try:
        import killed_run
    finally:
        sys.path.remove(str(d))
    return script, ds, index, killed_run.observers


def _same(a, b):
    for name in (*DATA, "slow"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    for key in ("fast_forwarded_from", "fast_forward_max_growth_rate", "fast_forward_distance",
                "fast_forward_checks", "fast_forward_last_check", "stats_steps"):
        assert a.attrs[key] == b.attrs[key], key
    assert b.attrs["status"] == "complete"


@pytest.mark.parametrize("when", ["before", "after"])
def test_a_killed_fast_forwarded_run_resumes_bit_identically(tmp_path, killed_reference, when):
    script, ref, index, observers = killed_reference
    out = tmp_path / "out.nc"
    parts = RunDirectory(out).path
    rows = index - 6 if when == "before" else index + 4
    _kill_after_rows([sys.executable, str(script), str(out)], parts, rows)
    assert not out.exists() and parts.exists()
    checkpoint = RunDirectory(out).read_checkpoint()
    assert ("fast_forward_y" in checkpoint) is (when == "after")
    assert int(checkpoint["fast_forward_checks"]) >= 1  # killed after checks that failed
    _same(ref, Simulation.resume(out, observers=observers()))
    assert not parts.exists()


class _Interrupt(Exception):
    pass


@pytest.mark.parametrize("offset", [1, 3])
def test_a_run_interrupted_while_filling_resumes_bit_identically(tmp_path, monkeypatch,
                                                                 killed_reference, offset):
    """Interrupted right after the fast-forward (its checkpoint holds the steady state)."""
    _, ref, index, observers = killed_reference
    original = RunDirectory.write_row

    def write_row(self, k, *args, **kwargs):
        if k == index + offset:
            raise _Interrupt
        return original(self, k, *args, **kwargs)

    from gelphase.simulation import default_output_times

    out = tmp_path / "out.nc"
    monkeypatch.setattr(RunDirectory, "write_row", write_row)
    monkeypatch.setattr("time.sleep", lambda s: None)
    with pytest.raises(_Interrupt):
        simulate(B1, L=200.0, times=default_output_times(1e8, per_decade=20), seed=1,
                 checkpoint_interval=1e9, fast_forward=True, observers=observers(),
                 output=out, **FAST)
    monkeypatch.setattr(RunDirectory, "write_row", original)
    checkpoint = RunDirectory(out).read_checkpoint()
    assert int(checkpoint["next_index"]) == index + 1 and "fast_forward_y" in checkpoint
    _same(ref, Simulation.resume(out, observers=observers()))


# --------------------------------------------------------------------------- paper scale
@pytest.mark.slow
def test_paper_scale_run_with_fast_forward_agrees_with_the_full_run():
    """P1 (L = 2e4, t_end = 1e8): the droplets keep rearranging (phase diffusion across the
    domain is slower than the run), so no check certifies; the output is the full run's."""
    kw = dict(L=2e4, t_end=1e8, seed=1, **FAST)
    fast = simulate(B1, fast_forward=True, **kw)
    full = simulate(B1, **kw)
    np.testing.assert_array_equal(fast.droplet_count.values, full.droplet_count.values)
    if "fast_forwarded_from" in fast.attrs:
        np.testing.assert_allclose(fast.free_energy.values, full.free_energy.values, rtol=1e-10)
    else:
        for name in DATA:
            np.testing.assert_array_equal(fast[name].values, full[name].values, err_msg=name)
    assert fast.attrs["fast_forward_wall_time"] < 0.05 * fast.attrs["stats_wall_time"]
