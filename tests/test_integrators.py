"""The integrator contract, for every registered integrator: registry, accuracy, conservation,
output at requested times, counters, checkpoint round trip.

The contract tests are parametrised over ``registered_integrators()``: a new integrator (one
module plus its import in ``gelphase.integrators``) is tested here without editing this file.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
import scipy.integrate as si
from numpy.typing import NDArray

from gelphase import Parameters, ParameterError, Simulation, simulate
from gelphase.discretisation import Discretisation
from gelphase.grid import PeriodicGrid
from gelphase.integrators import Integrator, get_integrator, registered_integrators

PHI_MEAN = 0.4


def _available(name: str) -> bool:
    try:
        get_integrator(name)
    except ImportError:
        return False
    return True


INTEGRATORS = [
    pytest.param(name, marks=pytest.mark.skipif(not _available(name), reason=f"{name}: dependency missing"))
    for name in registered_integrators()
]


def make_disc(ell: float = 2.0, flux: str = "A", L: float = 64.0, **kw) -> Discretisation:
    params = Parameters(phi_mean=PHI_MEAN, chi=3.0, G=0.01, K=0.01, ell=ell, flux=flux, **kw)
    return Discretisation(params, PeriodicGrid(L=L, dx=0.5))


def noisy_state(disc: Discretisation, amplitude: float = 1e-3, seed: int = 1) -> NDArray:
    rng = np.random.default_rng(seed)
    phi = PHI_MEAN + amplitude * rng.standard_normal(disc.grid.N)
    phi += PHI_MEAN - phi.mean()
    return disc.consistent_state(phi)


@pytest.fixture
def scratch_registry(monkeypatch):
    """Integrators defined in a test register into a copy of the registry, dropped afterwards."""
    monkeypatch.setattr(Integrator, "_registry", dict(Integrator._registry))


# ----------------------------------------------------------------------- registry
def test_registry_lists_bdf_and_ida_and_rejects_unknown_names():
    assert {"bdf", "ida"} <= set(registered_integrators())
    assert registered_integrators() == tuple(sorted(registered_integrators()))
    from gelphase.integrators.bdf import BDFIntegrator
    from gelphase.integrators.sundials import IDAIntegrator

    assert get_integrator("bdf") is BDFIntegrator
    if _available("ida"):
        assert get_integrator("ida") is IDAIntegrator
    with pytest.raises(ParameterError) as err:
        get_integrator("rk4")
    assert str(err.value) == (
        f"solver = 'rk4' is not a known integrator: choose one of {registered_integrators()}"
    )
    assert str(err.value) == "solver = 'rk4' is not a known integrator: choose one of ('bdf', 'ida')"


class _Euler(Integrator):
    """Explicit Euler with a fixed step (a toy for the local model, ell = 0).

    It sets no name of its own, so defining it registers nothing.
    """

    def __init__(self, disc, t0, y0, *, dt: float = 2e-3, **kwargs):
        super().__init__(disc, t0, y0, **kwargs)
        self.dt = float(dt)

    @property
    def step_size(self) -> float:
        return self.dt

    def advance(self, t_out: float) -> NDArray:
        while self.t < t_out - 1e-12:
            h = min(self.dt, t_out - self.t)
            self.y = self.y + h * self.disc.rhs(self.y)
            self.t += h
            self.stats.steps += 1
            self.stats.rhs_calls += 1
        return self.y.copy()


def test_a_subclass_defined_anywhere_registers_itself(scratch_registry, tmp_path):
    assert "toy_euler" not in registered_integrators()  # (its class body ran before the fixture)

    class ToyEuler(_Euler):
        name = "toy_euler"

    assert "toy_euler" in registered_integrators()
    assert get_integrator("toy_euler") is ToyEuler

    class Variant(ToyEuler):  # no name of its own: a variant, not registered
        pass

    assert get_integrator("toy_euler") is ToyEuler
    with pytest.raises(TypeError, match="integrator name 'toy_euler' of .*Clash is already registered by .*ToyEuler"):
        type("Clash", (ToyEuler,), {"name": "toy_euler"})
    with pytest.raises(TypeError, match=r"Bad.name = 'Bad Name' is not a valid integrator name"):
        type("Bad", (ToyEuler,), {"name": "Bad Name"})
    # selected by name in a run, checkpointed and resumed with the default contract (a
    # restart at (t, y), which is exact for a one-step method)
    params = Parameters(phi_mean=0.4, chi=3.0)
    kwargs = dict(L=20, times=[0.0, 0.05, 0.1, 0.15], solver="toy_euler", progress=False,
                  solver_options={"dt": 1e-3}, checkpoint_interval=0.0)
    ref = simulate(params, **kwargs)
    assert ref.attrs["solver"] == "toy_euler" and ref.attrs["stats_steps"] == 150
    original = ToyEuler.advance

    def interrupted(self, t):
        if t > 0.1:
            raise KeyboardInterrupt
        return original(self, t)

    out = tmp_path / "toy.nc"
    ToyEuler.advance = interrupted
    try:
        with pytest.raises(KeyboardInterrupt):
            simulate(params, output=out, **kwargs)
    finally:
        ToyEuler.advance = original
    resumed = Simulation.resume(out)
    np.testing.assert_array_equal(resumed.phi.values, ref.phi.values)
    assert resumed.attrs["stats_steps"] == 150


# ----------------------------------------------------------------------- accuracy
@pytest.mark.parametrize("solver", INTEGRATORS)
@pytest.mark.parametrize("flux", ["A", "B"])
@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_cosine_mode_grows_at_linear_rate(solver, ell, flux):
    disc = make_disc(ell=ell, flux=flux, L=64.0)
    x = disc.grid.x
    c = np.cos(2.0 * np.pi * 4 * x / disc.grid.L)
    a0 = 1e-6
    phi0 = PHI_MEAN + a0 * c
    sigma = disc.phi_dot(phi0) @ c / (a0 * (c @ c))  # discrete linear growth rate
    assert sigma > 0.0
    t_end = 3.0 / sigma
    integ = get_integrator(solver)(disc, 0.0, disc.consistent_state(phi0), rtol=1e-10, atol=1e-14)
    y = integ.advance(t_end)
    amplitude = (y[:: disc.n_fields] - PHI_MEAN) @ c / (c @ c)
    rate = np.log(amplitude / a0) / t_end
    assert rate == pytest.approx(sigma, rel=1e-2)


@pytest.mark.parametrize("solver", INTEGRATORS)
def test_total_mass_conserved(solver):
    disc = make_disc(ell=2.0, L=100.0)
    y0 = noisy_state(disc)
    b = disc.n_fields
    mass0 = disc.total_mass(y0[::b])
    integ = get_integrator(solver)(disc, 0.0, y0, rtol=1e-6, atol=1e-8)
    for t in (10.0, 100.0, 1000.0):
        y = integ.advance(t)
        assert abs(disc.total_mass(y[::b]) - mass0) <= 1e-12 * mass0
    assert y[::b].std() > 0.1  # the run did phase separate
    assert np.all((y[::b] > 0.0) & (y[::b] < 1.0))


@pytest.mark.parametrize("solver", INTEGRATORS)
def test_agrees_with_scipy_bdf_on_local_ode(solver):
    disc = make_disc(ell=0.0, L=50.0)
    assert disc.n_fields == 1  # an ODE: no algebraic fields
    y0 = noisy_state(disc)
    t_end = 100.0  # interfaces formed, before coarsening
    ref = si.solve_ivp(
        lambda t, y: disc.rhs(y), (0.0, t_end), y0, method="BDF", rtol=1e-10, atol=1e-12,
        jac=lambda t, y: disc.jacobian_sparse(y),
    )
    assert ref.success
    y_ref = ref.y[:, -1]
    assert y_ref.std() > 0.02
    errors = {}
    for rtol in (1e-6, 1e-8):
        integ = get_integrator(solver)(disc, 0.0, y0, rtol=rtol, atol=1e-2 * rtol)
        errors[rtol] = np.abs(integ.advance(t_end) - y_ref).max()
        assert errors[rtol] <= 200.0 * rtol
    assert errors[1e-8] < 0.1 * errors[1e-6]  # the error follows the tolerance


# ----------------------------------------------------------------------- output and counters
@pytest.mark.parametrize("solver", INTEGRATORS)
def test_interpolated_output_does_not_change_the_steps(solver):
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)
    cls = get_integrator(solver)
    coarse = cls(disc, 0.0, y0, rtol=1e-8, atol=1e-10)
    fine = cls(disc, 0.0, y0, rtol=1e-8, atol=1e-10)
    y_coarse = coarse.advance(80.0)
    for t in np.linspace(2.5, 80.0, 7):
        y_fine = fine.advance(float(t))
    np.testing.assert_array_equal(y_coarse, y_fine)
    assert coarse.stats.steps == fine.stats.steps
    again = fine.advance(80.0)  # the output time itself once more: a copy of the same state
    np.testing.assert_array_equal(again, y_fine)
    assert again is not y_fine


@pytest.mark.parametrize("solver", INTEGRATORS)
def test_stats_are_filled(solver):
    disc = make_disc(ell=2.0, L=50.0)
    integ = get_integrator(solver)(disc, 0.0, noisy_state(disc), rtol=1e-6, atol=1e-8)
    integ.advance(200.0)
    s = integ.stats
    assert s.steps > 10
    assert s.jacobians > 0 and s.factorizations >= s.jacobians
    assert s.rhs_calls >= s.steps and s.newton_iterations >= s.steps
    assert s.wall_time > 0.0
    assert integ.step_size > 0.0
    assert s.failed_steps >= s.error_test_failures >= 0
    assert set(s.as_dict()) >= {"steps", "rhs_calls", "jacobians", "wall_time"}


# ----------------------------------------------------------------------- checkpoints
def _through_npz(state: dict) -> dict:
    """What a checkpoint file gives back: 0-d arrays for scalars, no pickling."""
    buf = io.BytesIO()
    np.savez(buf, **state)
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("solver", INTEGRATORS)
@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_checkpoint_round_trip(solver, ell):
    """restore(checkpoint_state()) continues exactly (exact_restart) or within the tolerances."""
    disc = make_disc(ell=ell, L=50.0)
    y0 = noisy_state(disc)
    cls = get_integrator(solver)
    options = dict(rtol=1e-8, atol=1e-10)
    a = cls(disc, 0.0, y0, **options)
    y_a = a.advance(100.0)
    state = a.checkpoint_state()
    assert all(isinstance(v, (np.ndarray, float, int, bool, np.generic)) for v in state.values())
    b = cls.restore(disc, _through_npz(state), **options)
    assert type(b) is cls
    assert b.stats.steps == a.stats.steps and b.stats.rhs_calls >= a.stats.rhs_calls
    steps_at_checkpoint = a.stats.steps
    for t in (150.0, 400.0, 1000.0):
        ya, yb = a.advance(t), b.advance(t)
        if cls.exact_restart:
            np.testing.assert_array_equal(ya, yb)
        else:
            assert np.max(np.abs(ya - yb)[:: disc.n_fields]) < 1e-4
    assert np.ptp(ya[:: disc.n_fields]) > np.ptp(y_a[:: disc.n_fields])  # it kept evolving
    assert b.stats.steps > steps_at_checkpoint  # the counters continue
    if cls.exact_restart:
        assert a.stats.steps == b.stats.steps and a.stats.factorizations == b.stats.factorizations
