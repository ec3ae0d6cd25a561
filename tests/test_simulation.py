"""Simulation runs: growth against the dispersion relation, conservation, energy,
convergence in space and time, determinism, failure handling and validation."""

import numpy as np
import pytest
import xarray as xr

from gelphase import Parameters, ParameterError, Simulation, SimulationError, simulate
from gelphase.integrators import IntegrationError
from gelphase.io import open_run
from gelphase.stability import growth_rate, most_unstable_wavenumber

FAST = dict(progress=False)


def _mode_amplitude(phi, x, k):
    return 2 * np.mean((phi - phi.mean()) * np.cos(k * x))


@pytest.mark.parametrize("flux", ["A", "B"])
@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_single_mode_grows_at_the_linear_rate(flux, ell):
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=ell, flux=flux)
    k_star, s_max = most_unstable_wavenumber(params)
    k_star, s_max = float(k_star), float(s_max)
    assert s_max > 0
    dx = 0.1
    N = int(round(2 * np.pi / k_star * 2 / dx))  # two periods of (nearly) k*
    L = N * dx
    k = 4 * np.pi / L
    x = np.arange(N) * dx
    eps = 1e-5  # the local error test is relative to phi ~ 0.4: keep eps well above rtol
    phi0 = params.phi_mean + eps * np.cos(k * x)
    s = float(growth_rate(k, params))
    t_end = 3.0 / s  # amplitude grows by e^3 to ~2e-4, still linear
    ds = simulate(params, L=L, dx=dx, times=[0.0, 0.5 * t_end, t_end], initial=phi0,
                  rtol=1e-10, atol=1e-12, **FAST)
    a = [_mode_amplitude(ds.phi.values[i], x, k) for i in range(3)]
    s_measured = np.log(a[2] / a[1]) / (0.5 * t_end)
    assert s_measured == pytest.approx(s, rel=1e-2)


def test_mass_is_conserved_over_a_whole_run():
    ds = simulate(Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2), L=100, t_end=1e5,
                  seed=3, **FAST)
    mass = ds.mass.values
    assert np.max(np.abs(mass / mass[0] - 1)) < 1e-12
    assert mass[0] == pytest.approx(0.4 * 100, rel=1e-14)
    assert ds.droplet_count.values[-1] >= 1  # it did phase separate


@pytest.mark.parametrize(
    "kw",
    [dict(ell=0.0, chi=2.5), dict(ell=2.0, stress="variational")],
    ids=["local-flux-A", "nonlocal-variational"],
)
def test_free_energy_never_increases(kw):
    params = Parameters(**{"phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01, **kw})
    ds = simulate(params, L=200, t_end=1e5, seed=2, **FAST)
    F = ds.free_energy.values
    assert F[-1] < F[0] - 1.0  # it phase separated and coarsened
    assert np.max(np.diff(F)) <= 1e-9 * np.max(np.abs(F))


def test_free_energy_with_the_paper_stress_is_reported(record_property):
    """The paper's sigma* is not variational: F need not decrease. Report what it does."""
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, stress="paper")
    ds = simulate(params, L=200, t_end=1e5, seed=2, **FAST)
    F = ds.free_energy.values
    largest_rise = float(np.max(np.diff(F)))
    record_property("paper_stress_largest_free_energy_rise", largest_rise)
    print(f"paper stress, ell = 2: F {F[0]:.6g} -> {F[-1]:.6g}, largest rise between outputs {largest_rise:.3g}")
    assert F[-1] < F[0]
    assert np.all(np.isfinite(F))


def test_flux_form_B_is_not_a_gradient_flow():
    """MODEL.md section 2: under form B the free energy rises for the stiff local network."""
    params = Parameters(phi_mean=0.4, chi=2.5, G=0.01, K=0.01, ell=0.0, flux="B")
    ds = simulate(params, L=200, t_end=1e5, seed=2, **FAST)
    assert np.max(np.diff(ds.free_energy.values)) > 1e-3


def _smooth_initial(L, dx):
    x = np.arange(int(round(L / dx))) * dx
    phi = 0.4 + 0.01 * (np.cos(2 * np.pi * 5 * x / L) + 0.7 * np.sin(2 * np.pi * 7 * x / L + 0.3))
    return phi - phi.mean() + 0.4


@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_grid_convergence_is_second_order(ell):
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=ell)
    L, t = 40.0, 60.0  # interfaces formed, no coarsening yet
    phis = {}
    for dx in (0.5, 0.25, 0.125, 0.0625):
        ds = simulate(params, L=L, dx=dx, times=[0.0, t], initial=_smooth_initial(L, dx),
                      rtol=1e-10, atol=1e-13, **FAST)
        phis[dx] = ds.phi.values[-1]
    ref = phis[0.0625]
    errors = []
    for dx in (0.5, 0.25, 0.125):
        stride = int(round(dx / 0.0625))
        errors.append(np.max(np.abs(phis[dx] - ref[::stride])))
    assert np.max(np.abs(ref - 0.4)) > 0.05  # a developed pattern, not the linear regime
    # second order: e(h) = C (h^2 - h_ref^2) against the finite reference h_ref = 0.0625
    h = np.array([0.5, 0.25, 0.125])
    C = np.array(errors) / (h**2 - 0.0625**2)
    # C settles as h -> 0 (dx = 0.5 is not yet asymptotic for interfaces of width ~ 1)
    assert abs(C[1] / C[2] - 1) < 0.05, C
    assert abs(C[0] / C[2] - 1) < 0.15, C


def test_tightening_rtol_converges():
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
    L = 40.0
    init = _smooth_initial(L, 0.5)
    final = {}
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        ds = simulate(params, L=L, times=[0.0, 200.0], initial=init, rtol=rtol, atol=rtol * 1e-2, **FAST)
        final[rtol] = ds.phi.values[-1]
    errors = [np.max(np.abs(final[r] - final[1e-10])) for r in (1e-4, 1e-6, 1e-8)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6
    assert errors[1] < 1e-4


def test_same_seed_gives_identical_output_and_other_seeds_differ():
    params = Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2)
    a = simulate(params, L=50, t_end=1e3, seed=7, **FAST)
    b = simulate(params, L=50, t_end=1e3, seed=7, **FAST)
    c = simulate(params, L=50, t_end=1e3, seed=8, **FAST)
    for name in ("phi", "sigma", "free_energy", "droplet_count"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    assert not np.array_equal(a.phi.values[-1], c.phi.values[-1])


def test_initial_noise_has_exact_mean_and_uses_default_rng():
    params = Parameters(phi_mean=0.4, chi=3)
    sim = Simulation(params, L=50, t_end=10, seed=11, noise=1e-3)
    xi = np.random.default_rng(11).standard_normal(100)
    expected = 0.4 + 1e-3 * (xi - xi.mean())
    np.testing.assert_allclose(sim.initial, expected, rtol=0, atol=1e-15)
    assert abs(sim.initial.mean() - 0.4) < 1e-15


def test_dataset_contents(tmp_path):
    params = Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2)
    out = tmp_path / "run.nc"
    ds = simulate(params, L=50, t_end=1e3, seed=1, output=out, **FAST)
    assert ds.phi.dims == ("time", "x") and ds.sigma.dims == ("time", "x")
    assert ds.time.values[0] == 0.0 and ds.time.values[-1] == 1e3
    assert np.all(np.diff(np.log10(ds.time.values[1:])) == pytest.approx(0.1))
    for key in ("phi_mean", "chi", "G", "K", "ell", "flux", "stress", "seed", "gelphase_version",
                "stats_steps", "stats_failed_steps", "stats_jacobians", "stats_factorizations",
                "stats_rhs_calls", "stats_wall_time"):
        assert key in ds.attrs, key
    assert ds.attrs["status"] == "complete"
    assert ds.attrs["stats_steps"] > 0
    assert Parameters.from_attrs(ds.attrs) == params  # the attributes rebuild the parameters
    # the sigma stored is the stress of the stored phi (s1 - G/J~ of the discrete solve)
    from gelphase.discretisation import Discretisation
    from gelphase.grid import PeriodicGrid

    disc = Discretisation(params, PeriodicGrid(50, 0.5))
    sigma = disc.stress(disc.consistent_state(ds.phi.values[-1]))
    np.testing.assert_allclose(ds.sigma.values[-1], sigma, rtol=1e-5)
    on_disk = open_run(out)
    xr.testing.assert_identical(on_disk, ds)
    assert not (tmp_path / "run.nc.parts").exists()


def test_field_times_keep_fields_only_where_asked():
    params = Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2)
    ds = simulate(params, L=50, times=[0, 10, 100, 1000], field_times=[10], seed=1, **FAST)
    stored = ~np.isnan(ds.phi.values).all(axis=1)
    assert stored.tolist() == [False, True, False, True]  # the last time is always kept
    assert np.all(np.isfinite(ds.droplet_count.values))


def test_failure_raises_simulation_error_and_keeps_output(tmp_path, monkeypatch):
    from gelphase.integrators import bdf

    original = bdf.BDFIntegrator.step

    def failing_step(self):
        if self.t > 50.0:
            raise IntegrationError(self.t, self.h, "Newton iteration failed (injected)")
        original(self)

    monkeypatch.setattr(bdf.BDFIntegrator, "step", failing_step)
    out = tmp_path / "fail.nc"
    params = Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2)
    with pytest.raises(SimulationError) as err:
        simulate(params, L=50, t_end=1e3, seed=1, output=out, **FAST)
    msg = str(err.value)
    assert msg.startswith("simulation failed at t = 5")
    assert "Newton iteration failed (injected)" in msg and "step size h = " in msg
    ds = open_run(out)
    assert ds.attrs["status"] == "failed"
    assert "injected" in ds.attrs["error"]
    assert ds.time.values[-1] <= err.value.t and ds.time.values[-1] >= 10
    assert np.all(np.isfinite(ds.phi.values))
    xr.testing.assert_identical(err.value.dataset, ds)


def test_step_size_underflow_is_an_integration_error():
    from gelphase.discretisation import Discretisation
    from gelphase.grid import PeriodicGrid
    from gelphase.integrators.bdf import BDFIntegrator

    params = Parameters(phi_mean=0.4, chi=3)
    disc = Discretisation(params, PeriodicGrid(10, 0.5))
    phi = 0.4 + 0.05 * np.cos(2 * np.pi * disc.grid.x / 10)
    integ = BDFIntegrator(disc, 0.0, disc.consistent_state(phi), first_step=1.0, min_step=0.5)
    with pytest.raises(IntegrationError, match=r"integration failed at t = 0 with step size h = .*: step size underflow after repeated failures \(last: local error test failed"):
        integ.advance(10.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(L=50, t_end=-1), "t_end = -1 is out of range: t_end must be > 0 and finite"),
        (dict(L=50), "t_end is required when no output times are given"),
        (dict(L=50, times=[0, 5, 3]), "times must be strictly increasing"),
        (dict(L=50, times=[]), "times is empty: give at least one output time"),
        (dict(L=50, t_end=10, rtol=2.0), "rtol = 2.0 is out of range: 0 < rtol < 1"),
        (dict(L=50, t_end=10, atol=0.0), "atol = 0.0 is out of range: 0 < atol < 1"),
        (dict(L=50, t_end=10, noise=-1.0), "noise = -1.0 is out of range: noise must be >= 0 and finite"),
        (dict(L=50, t_end=10, noise=1.0), "noise = 1.0 is too large"),
        (dict(L=50, t_end=10, seed=-3), "seed = -3 is not a non-negative integer"),
        (dict(L=50, t_end=10, solver="rk4"), "solver = 'rk4' is not a known integrator: choose one of ('bdf', 'ida')"),
        (dict(L=50, t_end=10, initial=np.full(7, 0.4)), "initial has 7 values, but the grid has N = L / dx = 100 points"),
        (dict(L=50, t_end=10, initial=np.full(100, 0.3)), "initial has mean 0.3, but phi_mean = 0.4"),
        (dict(L=50, t_end=10, initial=np.r_[np.full(99, 0.4), 1.0]), "initial is out of range: all values must satisfy 0 < phi < 1"),
        (dict(L=50, t_end=10, field_times=[3.0]), "field_times contains 3, which is not an output time"),
        (dict(L=50.3, t_end=10), "L / dx = 100.6 is not an integer"),
    ],
)
def test_bad_run_settings_fail_before_any_work(kwargs, message):
    with pytest.raises(ParameterError) as err:
        Simulation(Parameters(phi_mean=0.4, chi=3), **kwargs)
    assert str(err.value).startswith(message)


@pytest.mark.parametrize("ell", [0.0, 2.0])
@pytest.mark.parametrize("rtol", [1e-6, 1e-8])
def test_bdf_and_sundials_ida_agree(ell, rtol):
    pytest.importorskip("sksundae")
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=ell)
    L = 40.0
    init = _smooth_initial(L, 0.5)
    common = dict(L=L, times=[0.0, 100.0, 200.0], initial=init, rtol=rtol, atol=rtol * 1e-2, **FAST)
    ours = simulate(params, solver="bdf", **common)
    ida = simulate(params, solver="ida", **common)
    ref = simulate(params, solver="bdf", **{**common, "rtol": 1e-11, "atol": 1e-13})
    assert np.ptp(ref.phi.values[-1]) > 0.5  # interfaces have formed
    # global errors of both stay within a modest multiple of the tolerance
    for ds in (ours, ida):
        assert np.max(np.abs(ds.phi.values[-1] - ref.phi.values[-1])) < 100 * rtol
    assert np.max(np.abs(ours.phi.values[-1] - ida.phi.values[-1])) < 100 * rtol
    assert ida.attrs["solver"] == "ida" and ida.attrs["stats_steps"] > 0


def test_default_output_times_never_repeat_a_time():
    from gelphase.simulation import default_output_times

    for t_end in (0.3, 1.0, 1.5, 10.0, 1e5):
        times = default_output_times(t_end)
        assert times[0] == 0.0 and times[-1] == pytest.approx(t_end)
        assert np.all(np.diff(times) > 0), (t_end, times)
    assert default_output_times(1.0).tolist() == [0.0, 1.0]
