"""gelphase's own BDF/NDF integrator: exact checkpoints, order and reuse, options.

The contract every integrator fulfils is tested for bdf in ``test_integrators.py``.
"""

import numpy as np
import pytest

from gelphase import Parameters
from gelphase.discretisation import Discretisation
from gelphase.grid import PeriodicGrid
from gelphase.integrators.bdf import BDFIntegrator
from gelphase.simulation import initial_profile


def _problem(ell=2.0, L=100.0, seed=3):
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=ell)
    grid = PeriodicGrid(L, 0.5)
    disc = Discretisation(params, grid)
    return disc, disc.consistent_state(initial_profile(params, grid, seed, 1e-3))


@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_state_round_trip_continues_bit_identically(ell):
    disc, y0 = _problem(ell)
    a = BDFIntegrator(disc, 0.0, y0)
    a.advance(300.0)
    state = a.checkpoint_state()
    assert {"D", "jac", "c_lu", "newton_rate", "stats_steps"} <= set(state)
    b = BDFIntegrator.restore(disc, {k: np.asarray(v).copy() for k, v in state.items()})
    assert b.order == a.order and b.h == a.h and b.t == a.t
    for t in (500.0, 2000.0, 1e4):
        np.testing.assert_array_equal(a.advance(t), b.advance(t))
    assert a.stats.steps == b.stats.steps and a.stats.factorizations == b.stats.factorizations


def test_order_rises_and_factorisations_are_reused():
    disc, y0 = _problem(ell=2.0)
    integ = BDFIntegrator(disc, 0.0, y0)
    orders = set()
    for t in np.logspace(0, 5, 26):
        integ.advance(t)
        orders.add(integ.order)
    st = integ.stats
    assert max(orders) == 5 and min(orders) < 5  # the order adapts
    assert st.factorizations < 0.5 * st.steps
    assert st.jacobians <= st.factorizations
    assert integ.h > 100.0  # large steps in the coarsening regime
    assert st.rhs_calls == st.newton_iterations + 1


@pytest.mark.parametrize("ell", [0.0, 2.0])
def test_block_lu_and_superlu_give_the_same_solution(ell):
    disc, y0 = _problem(ell, L=50.0)
    a = BDFIntegrator(disc, 0.0, y0, linear_solver="block").advance(1e3)
    b = BDFIntegrator(disc, 0.0, y0, linear_solver="splu").advance(1e3)
    # different round-off only: far below the tolerance
    assert np.max(np.abs(a - b)[:: disc.n_fields]) < 1e-7


def test_bad_options():
    disc, y0 = _problem(L=20.0)
    with pytest.raises(ValueError, match=r"max_order = 7 is out of range: 1 <= max_order <= 5"):
        BDFIntegrator(disc, 0.0, y0, max_order=7)
    with pytest.raises(ValueError, match=r"linear_solver = 'lapack': choose 'block' or 'splu'"):
        BDFIntegrator(disc, 0.0, y0, linear_solver="lapack")


# --------------------------------------------------------------------------- new options
def _state_through_npz(state: dict) -> dict:
    import io

    buf = io.BytesIO()
    np.savez(buf, **state)
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _size_problem(ell, chi, L=1000.0, seed=1):
    """B1 (ell = 2) and B3 (ell = 0) of benchmarks/bench_simulation.py: N = 2000 points."""
    params = Parameters(phi_mean=0.4, chi=chi, G=0.01, K=0.01, ell=ell)
    grid = PeriodicGrid(L, 0.5)
    disc = Discretisation(params, grid)
    return disc, disc.consistent_state(initial_profile(params, grid, seed, 1e-3))


@pytest.mark.parametrize("ell, chi, times", [(2.0, 3.0, (100.0, 300.0)), (0.0, 2.5, (300.0, 3000.0))])
def test_mixed_precision_equals_float64_to_the_tolerance(ell, chi, times):
    """Float32 factors with a float64 residual converge to the float64 solution of each step."""
    disc, y0 = _size_problem(ell, chi)
    rtol = 1e-6
    mixed = BDFIntegrator(disc, 0.0, y0, rtol=rtol, atol=1e-8, mixed_precision=True)
    plain = BDFIntegrator(disc, 0.0, y0, rtol=rtol, atol=1e-8, mixed_precision=False)
    b = disc.n_fields
    for t in times:
        ym, yp = mixed.advance(t), plain.advance(t)
        assert np.max(np.abs(ym - yp)[::b]) < 0.1 * rtol
    assert set(mixed._lu_stores) == {"float32"} and set(plain._lu_stores) == {"float64"}
    assert mixed.stats.float64_fallbacks == 0
    assert np.ptp(ym[::b]) > 0.3  # phase separated
    # the work is the same: float32 factors cost no extra Newton iterations here
    assert mixed.stats.newton_iterations <= 1.05 * plain.stats.newton_iterations


def _large_step_problem():
    """A small stiff run into the late coarsening regime: steps of ~1e6, c = h / alpha ~ 1e6."""
    return _problem(ell=2.0, L=50.0, seed=5)


def test_badly_conditioned_newton_matrix_falls_back_to_float64():
    """At c ~ 1e6 the Newton matrix is too ill-conditioned for float32 factors: the
    integrator refactorises in float64 (counted), holds float64 for a while and stays accurate."""
    disc, y0 = _large_step_problem()
    mixed = BDFIntegrator(disc, 0.0, y0, mixed_precision=True)
    mixed.advance(1e4)
    assert mixed.stats.float64_fallbacks == 0 and mixed.lu_dtype == np.float32
    ym = mixed.advance(3e7)
    assert mixed.h > 1e6
    assert mixed.stats.float64_fallbacks >= 1
    plain = BDFIntegrator(disc, 0.0, y0, mixed_precision=False)
    yp = plain.advance(3e7)
    assert plain.stats.float64_fallbacks == 0
    b = disc.n_fields
    assert np.max(np.abs(ym - yp)[::b]) < 1e-5
    assert abs(disc.total_mass(ym[::b]) - disc.total_mass(y0[::b])) < 1e-12 * disc.total_mass(y0[::b])


def test_mixed_precision_conserves_the_network_volume_to_round_off():
    """Float32 solves miss the volume identity of the Newton matrix by their rounding error;
    the integrator restores it after each solve, so the volume stays conserved to round-off."""
    disc, y0 = _problem(ell=2.0)
    b = disc.n_fields
    mass0 = disc.total_mass(y0[::b])
    integ = BDFIntegrator(disc, 0.0, y0, mixed_precision=True)
    for t in (10.0, 100.0, 1e3, 1e4):
        y = integ.advance(t)
        assert abs(disc.total_mass(y[::b]) - mass0) <= 1e-13 * mass0
    assert integ.stats.float64_fallbacks == 0


def test_unresolvable_float32_pivot_refactorises_in_float64(monkeypatch):
    """A float32 elimination that meets a pivot below FLOAT32_PIVOT_TOL is repeated in float64
    at the same c, not reported as a singular matrix (which would cut the step by 4).

    numpy's LinAlgError (and so SingularMatrixError) is a ValueError: the fallback must not
    take it for the non-finite-entries error. With every float32 elimination rejected, the
    mixed-precision run is the float64 run, step for step and bit for bit.
    """
    from gelphase.integrators import bdf

    monkeypatch.setattr(bdf, "FLOAT32_PIVOT_TOL", 0.999)
    disc, y0 = _problem(ell=2.0, L=50.0)
    mixed = BDFIntegrator(disc, 0.0, y0, mixed_precision=True)
    plain = BDFIntegrator(disc, 0.0, y0, mixed_precision=False)
    for t in (10.0, 1e3, 1e5):
        np.testing.assert_array_equal(mixed.advance(t), plain.advance(t))
    assert mixed.lu_dtype == np.float64
    assert mixed.stats.float64_fallbacks >= 2
    for key in ("steps", "failed_steps", "newton_failures", "newton_iterations", "jacobians"):
        assert getattr(mixed.stats, key) == getattr(plain.stats, key), key


def test_newton_failure_with_float32_factors_falls_back(monkeypatch):
    """Without the pivot guard, float32 factors of a huge first step are garbage: Newton fails
    with a fresh Jacobian, and the same matrix is refactorised in float64 before h is cut."""
    from gelphase.integrators import bdf

    monkeypatch.setattr(bdf, "FLOAT32_PIVOT_TOL", 0.0)
    disc, y0 = _problem(ell=2.0, L=50.0)
    calls = []
    original = BDFIntegrator._factor

    def spy(self, c, float32=None):
        ok = original(self, c, float32)
        calls.append((c, self.lu_dtype, self.stats.float64_fallbacks))
        return ok

    monkeypatch.setattr(BDFIntegrator, "_factor", spy)
    integ = BDFIntegrator(disc, 0.0, y0, mixed_precision=True, first_step=1e9)
    y = integ.advance(10.0)
    assert integ.stats.float64_fallbacks >= 1
    # the first fallback refactorised the same matrix (same c) in float64
    first = next(i for i, (_, _, fb) in enumerate(calls) if fb == 1)
    assert calls[first - 1][1] == np.float32 and calls[first][1] == np.float64
    assert calls[first][0] == calls[first - 1][0]
    ref = BDFIntegrator(disc, 0.0, y0, mixed_precision=False).advance(10.0)
    assert np.max(np.abs(y - ref)[:: disc.n_fields]) < 1e-5


@pytest.mark.parametrize(
    "options",
    [
        dict(mixed_precision=True),
        dict(mixed_precision=False),
        dict(mixed_precision=True, compiled=False),
        dict(slow_newton_refresh=0),
        dict(fresh_rate_safety=0.0, refactor_jacobian=False, slow_newton_refresh=0,
             refactor_on_failure=False, reuse_backoff=0),
        dict(linear_solver="splu"),
    ],
    ids=["mixed", "float64", "mixed-python", "no-refresh", "previous-heuristics", "splu"],
)
def test_round_trip_is_bit_identical_with_every_option(options):
    disc, y0 = _problem(ell=2.0)
    a = BDFIntegrator(disc, 0.0, y0, **options)
    a.advance(300.0)
    state = _state_through_npz(a.checkpoint_state())
    b = BDFIntegrator.restore(disc, state, **options)
    for t in (500.0, 2000.0, 1e4):
        np.testing.assert_array_equal(a.advance(t), b.advance(t))
    assert a.stats == b.stats.__class__(**{**b.stats.as_dict(), "wall_time": a.stats.wall_time})


def test_round_trip_during_the_float64_hold_is_bit_identical():
    """A checkpoint taken while float64 factors are held after a fallback continues identically."""
    disc, y0 = _large_step_problem()
    a = BDFIntegrator(disc, 0.0, y0, mixed_precision=True)
    t = 1e4
    while a.stats.float64_fallbacks == 0:
        t *= 1.5
        a.advance(t)
    assert a._hold64 > 0 and a.lu_dtype == np.float64
    state = _state_through_npz(a.checkpoint_state())
    assert not state["lu_float32"] and state["float64_hold"] > 0
    b = BDFIntegrator.restore(disc, state, mixed_precision=True)
    for t_out in (2 * t, 1e7, 3e7):
        np.testing.assert_array_equal(a.advance(t_out), b.advance(t_out))
    assert a.stats.factorizations == b.stats.factorizations
    assert a.stats.float64_fallbacks == b.stats.float64_fallbacks


@pytest.mark.parametrize("mixed", [False, True])
def test_compiled_and_python_newton_iterations_are_identical(mixed):
    """The compiled Newton kernel and its step-by-step Python twin do the same arithmetic."""
    disc, y0 = _problem(ell=2.0, L=50.0)
    a = BDFIntegrator(disc, 0.0, y0, mixed_precision=mixed, compiled=True)
    b = BDFIntegrator(disc, 0.0, y0, mixed_precision=mixed, compiled=False)
    for t in (10.0, 100.0, 1000.0):
        np.testing.assert_array_equal(a.advance(t), b.advance(t))
    sa, sb = a.stats.as_dict(), b.stats.as_dict()
    sa.pop("wall_time"), sb.pop("wall_time")
    assert sa == sb


def test_slow_newton_convergence_refreshes_the_jacobian():
    disc, y0 = _problem(ell=2.0)
    on = BDFIntegrator(disc, 0.0, y0)
    off = BDFIntegrator(disc, 0.0, y0, slow_newton_refresh=0)
    b = disc.n_fields
    np.testing.assert_allclose(on.advance(1e4)[::b], off.advance(1e4)[::b], atol=1e-4)
    assert on.stats.newton_iterations < off.stats.newton_iterations
    assert on.stats.newton_iterations < 2.8 * on.stats.steps
    # every factorisation starts from a Jacobian of its own step
    assert on.stats.factorizations - on.stats.jacobians <= 2


def test_first_iterate_of_a_fresh_factorisation_is_accepted_with_the_observed_rate():
    """With a Jacobian and factorisation of the step itself, Newton contracts by ~1e-3 per
    iteration; accepting the first iterate on the rate observed at the previous fresh
    factorisation saves iterations without changing the steps or the solution."""
    disc, y0 = _problem(ell=2.0)
    on = BDFIntegrator(disc, 0.0, y0)
    off = BDFIntegrator(disc, 0.0, y0, fresh_rate_safety=0.0)
    b = disc.n_fields
    for t in (100.0, 1e3, 1e4):
        ya, yb = on.advance(t), off.advance(t)
        assert np.max(np.abs(ya - yb)[::b]) < 1e-6  # the tolerance of the runs
    assert on.stats.newton_iterations < 0.97 * off.stats.newton_iterations
    assert abs(on.stats.steps - off.stats.steps) <= 0.02 * off.stats.steps
    assert 0.0 < on._fresh_rate < 0.1  # the contraction of Newton with a fresh matrix


def test_newton_failure_at_an_earlier_c_refactorises_before_cutting_the_step(monkeypatch):
    """After an error-test failure the retry reuses the Jacobian and factorisation while c is
    within 30% of theirs; when Newton fails there, a Jacobian at the retry's predictor is
    factorised at its c and Newton tried again, instead of cutting h by 4. The step in which
    this first happens is taken again from a checkpoint (bit-identical restore) without it
    (``refactor_on_failure=False``): that integrator cuts the step where this one does not.
    Float64 factors throughout, so that no float32 fallback (a float64 refactorisation of the
    same matrix, which may also rescue the attempt) comes first. (Comparing two whole runs
    instead would depend on where round-off makes the situation arise, which differs between
    CPUs.)"""
    disc, y0 = _problem(ell=2.0, L=100.0, seed=1)
    attempts = []
    original = BDFIntegrator._newton

    def spy(self, c):
        before = (c, self.c_lu, self.jac_current, self.stats.jacobians, self.stats.steps)
        outcome = original(self, c)
        attempts.append((*before, outcome))
        return outcome

    monkeypatch.setattr(BDFIntegrator, "_newton", spy)

    def is_event(attempt):
        c, c_lu, current, *_rest, outcome = attempt
        return outcome != 0 and current and c != c_lu

    on = BDFIntegrator(disc, 0.0, y0, mixed_precision=False)
    state = None
    while on.t < 1e8 and not any(is_event(a) for a in attempts):
        state = on.checkpoint_state()
        attempts.clear()
        on.step()
    events = [i for i, a in enumerate(attempts) if is_event(a)]
    assert events  # the situation arises in this run
    for i in events:
        c, _, _, jacobians, steps, _ = attempts[i]
        c2, c_lu2, current2, jacobians2, steps2, _ = attempts[i + 1]
        assert (c2, c_lu2, current2, jacobians2, steps2) == (c, c, True, jacobians + 1, steps)
    # the same step again, from the checkpoint before it, with and without the refactorisation
    again = BDFIntegrator.restore(disc, state, mixed_precision=False)
    attempts.clear()
    again.step()
    assert again.t == on.t and np.array_equal(again.y, on.y)  # the restore is bit-identical
    assert again.stats.newton_failures == on.stats.newton_failures
    off = BDFIntegrator.restore(disc, state, mixed_precision=False, refactor_on_failure=False)
    off.step()
    assert off.stats.newton_failures > on.stats.newton_failures  # the step was cut by 4
    assert off.t < on.t


def _failed_reuse_attempts(monkeypatch, integ, t_end):
    """Newton attempts of ``integ`` (to ``t_end``) that failed with an earlier step's Jacobian."""
    failed = []
    original = BDFIntegrator._newton

    def spy(self, c):
        current = self.jac_current
        outcome = original(self, c)
        if outcome != 0 and not current:
            failed.append(self.t)
        return outcome

    monkeypatch.setattr(BDFIntegrator, "_newton", spy)
    y = integ.advance(t_end)
    monkeypatch.undo()
    return y, failed


def test_steps_start_with_a_fresh_jacobian_while_the_old_one_keeps_failing(monkeypatch):
    """Late in an arrested run Newton fails with the previous step's Jacobian at nearly every
    step; after two such steps in a row the next ones skip that attempt (1, 2, 4, ... at most
    reuse_backoff steps between probes), which saves most of the wasted iterations and
    changes the solution only within the tolerance."""
    disc, y0 = _problem(ell=2.0, L=200.0, seed=3)
    on = BDFIntegrator(disc, 0.0, y0)
    off = BDFIntegrator(disc, 0.0, y0, reuse_backoff=0)
    streak = []
    original = BDFIntegrator._reuse_streak

    def spy(self):
        original(self)
        streak.append(self._backoff_left)

    monkeypatch.setattr(BDFIntegrator, "_reuse_streak", spy)
    y_on, failed_on = _failed_reuse_attempts(monkeypatch, on, 1e8)
    assert streak and max(streak) == on.reuse_backoff - 1  # the back-off reached its cap
    y_off, failed_off = _failed_reuse_attempts(monkeypatch, off, 1e8)
    assert len(failed_on) < 0.5 * len(failed_off)
    assert on.stats.newton_iterations < 0.95 * off.stats.newton_iterations
    assert on.stats.factorizations < 1.05 * off.stats.factorizations
    assert abs(on.stats.steps - off.stats.steps) <= 0.02 * off.stats.steps
    b = disc.n_fields
    assert np.max(np.abs(y_on - y_off)[::b]) < 1e-5


def test_round_trip_during_a_fresh_jacobian_streak_is_bit_identical():
    disc, y0 = _problem(ell=2.0, L=200.0, seed=3)
    a = BDFIntegrator(disc, 0.0, y0)
    while a._backoff_left == 0:
        a.step()
    state = _state_through_npz(a.checkpoint_state())
    assert state["reuse_backoff_left"] > 0 and state["reuse_failures"] >= 2
    b = BDFIntegrator.restore(disc, state)
    for t in (2 * a.t, 1e7, 1e8):
        np.testing.assert_array_equal(a.advance(t), b.advance(t))
    assert a.stats == b.stats.__class__(**{**b.stats.as_dict(), "wall_time": a.stats.wall_time})


def test_bad_options_of_the_newton_iteration():
    disc, y0 = _problem(L=20.0)
    assert BDFIntegrator(disc, 0.0, y0).mixed_precision  # the default
    assert not BDFIntegrator(disc, 0.0, y0, linear_solver="splu").mixed_precision  # float64 only
    with pytest.raises(ValueError, match=r"fresh_rate_safety = -1.0 is out of range: it must be >= 0"):
        BDFIntegrator(disc, 0.0, y0, fresh_rate_safety=-1.0)
    with pytest.raises(ValueError, match=r"reuse_backoff = -1 is out of range: it must be >= 0"):
        BDFIntegrator(disc, 0.0, y0, reuse_backoff=-1)
