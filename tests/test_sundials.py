"""Tests of the SUNDIALS IDA backend (gelphase.integrators.sundials).

The contract every integrator fulfils (growth rate, conservation, agreement with scipy,
interpolated output, counters, checkpoints) is tested for IDA in ``test_integrators.py``.
"""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest
import scipy.sparse as sp

pytest.importorskip("sksundae")

from gelphase import Parameters  # noqa: E402
from gelphase.discretisation import Discretisation  # noqa: E402
from gelphase.grid import PeriodicGrid  # noqa: E402
from gelphase.integrators import IntegrationError, get_integrator  # noqa: E402
from gelphase.integrators import _sundae_internals, sundials  # noqa: E402
from gelphase.integrators.sundials import IDAIntegrator, jacobian_pattern  # noqa: E402

PHI_MEAN = 0.4


def make_disc(ell: float = 2.0, flux: str = "A", L: float = 64.0, **kw) -> Discretisation:
    params = Parameters(phi_mean=PHI_MEAN, chi=3.0, G=0.01, K=0.01, ell=ell, flux=flux, **kw)
    return Discretisation(params, PeriodicGrid(L=L, dx=0.5))


def noisy_state(disc: Discretisation, amplitude: float = 1e-3, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    phi = PHI_MEAN + amplitude * rng.standard_normal(disc.grid.N)
    phi += PHI_MEAN - phi.mean()
    return disc.consistent_state(phi)


def test_outputs_exactly_at_requested_times():
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)
    one = IDAIntegrator(disc, 0.0, y0, rtol=1e-8, atol=1e-10)
    many = IDAIntegrator(disc, 0.0, y0, rtol=1e-8, atol=1e-10)
    y_one = one.advance(80.0)
    for t in np.linspace(2.5, 80.0, 7):
        y_many = many.advance(float(t))
        assert many.t == float(t)
    assert one.t == 80.0
    # interpolated output: the steps do not depend on the output times
    assert np.array_equal(y_one, y_many)
    assert one.stats.steps == many.stats.steps
    # the algebraic fields of the output are consistent with phi
    assert np.abs(disc.rhs(y_many)[~disc.differential]).max() < 1e-12
    assert many.advance(80.0) is not y_many and many.t == 80.0


def test_stop_at_outputs_ends_steps_on_output_times():
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)
    ref = IDAIntegrator(disc, 0.0, y0, rtol=1e-8, atol=1e-10).advance(80.0)
    ida = IDAIntegrator(disc, 0.0, y0, rtol=1e-8, atol=1e-10, stop_at_outputs=True)
    for t in np.linspace(2.5, 80.0, 7):
        y = ida.advance(float(t))
        assert ida.t == float(t) and ida._accepted[0] == float(t)
    assert np.abs(y - ref).max() < 1e-5
    assert np.abs(disc.rhs(y)[~disc.differential]).max() < 1e-7


def test_portable_counters_without_ida_memory(monkeypatch):
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)
    native = IDAIntegrator(disc, 0.0, y0, rtol=1e-6, atol=1e-8)
    monkeypatch.setattr(_sundae_internals.IDAMemory, "attach", classmethod(lambda cls, solver: None))
    with pytest.warns(RuntimeWarning, match="SuppressAlg"):
        portable = IDAIntegrator(disc, 0.0, y0, rtol=1e-6, atol=1e-8)
    assert not portable.native_counters
    y_p = portable.advance(100.0)
    y_n = native.advance(100.0)
    assert np.abs(y_p - y_n).max() < 1e-3
    assert portable.stats.steps > 10 and portable.stats.rhs_calls > portable.stats.steps
    assert portable.stats.jacobians == portable.stats.factorizations > 0
    assert portable.step_size > 0.0


# ----------------------------------------------------------------------- (d) failures
def test_too_many_steps_raises():
    disc = make_disc(ell=2.0, L=50.0)
    ida = IDAIntegrator(disc, 0.0, noisy_state(disc), rtol=1e-6, atol=1e-8, max_steps=5)
    with pytest.raises(IntegrationError) as info:
        ida.advance(1000.0)
    err = info.value
    assert 0.0 < err.t < 1000.0 and err.h > 0.0
    assert "t = " in str(err) and "h = " in str(err) and "maximum number of steps" in str(err)


def test_ida_error_flag_raises_with_message():
    disc = make_disc(ell=2.0, L=50.0)
    ida = IDAIntegrator(disc, 0.0, noisy_state(disc), rtol=1e-6, atol=1e-8, max_step=1e-2)
    # once called beyond t = 1 the residual stays NaN (as for a state out of range): the
    # Newton iteration fails at every step size and IDA gives up with an error flag
    residual = ida._residual
    broken = {"on": False}

    def failing(t, y, yp, res):
        broken["on"] = broken["on"] or t > 1.0
        residual(t, y, yp, res)
        if broken["on"]:
            res.fill(np.nan)

    ida._residual = failing
    ida._start(ida.t, ida.y, ida.yp, None)
    with pytest.raises(IntegrationError) as info:
        ida.advance(10.0)
    err = info.value
    assert 0.95 < err.t <= 1.0 and err.h > 0.0
    assert "IDA flag -4" in err.reason and "t = " in str(err) and "h = " in str(err)
    assert ida.t == err.t  # the last accepted state is kept
    assert ida.stats.newton_failures >= 10


def test_step_size_underflow_raises():
    disc = make_disc(ell=2.0, L=50.0)
    ida = IDAIntegrator(disc, 0.0, noisy_state(disc), rtol=1e-6, atol=1e-8, max_step=1e-2)
    residual = ida._residual

    def failing(t, y, yp, res):  # NaN beyond t = 1 only: IDA creeps up to t = 1
        residual(t, y, yp, res)
        if t > 1.0:
            res.fill(np.nan)

    ida._residual = failing
    ida._start(ida.t, ida.y, ida.yp, None)
    with pytest.raises(IntegrationError, match="step size underflow") as info:
        ida.advance(10.0)
    assert info.value.t == pytest.approx(1.0, abs=1e-12)
    assert ida.stats.steps < 2000


def test_state_check_rejection_raises():
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)

    def check(y):
        return "phi spread above 0.01" if np.ptp(y[:: disc.n_fields]) > 0.01 else None

    ida = IDAIntegrator(disc, 0.0, y0, rtol=1e-6, atol=1e-8, check=check, max_check_failures=4)
    with pytest.raises(IntegrationError, match="state check failed: phi spread") as info:
        ida.advance(500.0)
    err = info.value
    assert 0.0 < err.t < 500.0 and err.h > 0.0
    assert check(ida.y) is None  # the state kept is the last admissible one
    assert ida.stats.failed_steps >= 5


def test_state_check_rejection_recovers():
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)
    calls = {"n": 0}

    def check(y):  # reject the third accepted step once
        calls["n"] += 1
        return "rejected once" if calls["n"] == 3 else None

    ida = IDAIntegrator(disc, 0.0, y0, rtol=1e-8, atol=1e-10, check=check)
    y = ida.advance(50.0)
    ref = IDAIntegrator(disc, 0.0, y0, rtol=1e-8, atol=1e-10).advance(50.0)
    assert np.abs(y - ref).max() < 1e-5
    assert ida.stats.failed_steps >= 1


def test_residual_is_nan_outside_admissible_range():
    disc = make_disc(ell=2.0, L=50.0)
    y0 = noisy_state(disc)
    ida = IDAIntegrator(disc, 0.0, y0)
    res = np.empty_like(y0)
    ida._residual(0.0, y0, ida.yp, res)
    assert np.all(np.isfinite(res)) and np.abs(res).max() < 1e-10  # consistent start
    bad = y0.copy()
    bad[0] = 1.0
    ida._residual(0.0, bad, ida.yp, res)
    assert np.all(np.isnan(res))


def test_inadmissible_initial_state_rejected():
    disc = make_disc(ell=0.0, L=50.0)
    y0 = noisy_state(disc)
    y0[3] = -0.1
    with pytest.raises(ValueError, match=r"\(0, 1\)"):
        IDAIntegrator(disc, 0.0, y0)
    with pytest.raises(ValueError, match="before the current time"):
        IDAIntegrator(disc, 1.0, noisy_state(disc)).advance(0.5)


# ----------------------------------------------------------------------- Jacobian
@pytest.mark.parametrize(
    "ell, stress", [(0.0, "paper"), (2.0, "paper"), (2.0, "variational")]
)
def test_iteration_matrix_matches_jacobian(ell, stress):
    disc = make_disc(ell=ell, L=20.0, stress=stress)
    y = noisy_state(disc, amplitude=0.05)
    pattern = jacobian_pattern(disc)
    jac = disc.jacobian_sparse(y)
    jac.eliminate_zeros()
    covered = sp.csr_matrix((np.ones(jac.nnz), jac.indices, jac.indptr), shape=jac.shape)
    assert (covered - covered.multiply(pattern)).nnz == 0  # the pattern covers df/dy
    gather = sundials._CSCGather(disc, pattern)
    cj = 3.7
    data = np.empty(pattern.nnz)
    gather.fill(disc, y, cj, data)
    matrix = sp.csc_matrix((data, pattern.indices, pattern.indptr), shape=pattern.shape)
    expected = cj * np.diag(disc.mass_diagonal) - jac.toarray()
    assert np.abs(matrix.toarray() - expected).max() < 1e-12 * np.abs(expected).max()


def test_missing_sksundae_gives_clear_import_error(monkeypatch):
    """Without scikit-sundae "ida" stays registered, and selecting it says what to install."""
    from gelphase import Parameters, Simulation
    from gelphase.integrators import registered_integrators

    monkeypatch.setitem(sys.modules, "sksundae", None)
    monkeypatch.setitem(sys.modules, "sksundae.ida", None)
    monkeypatch.delitem(sys.modules, "gelphase.integrators._sundae_internals")
    monkeypatch.delattr(sys.modules["gelphase.integrators"], "_sundae_internals")
    message = r"the SUNDIALS IDA integrator \('ida'\) needs scikit-sundae: .* pip install gelphase\[sundials\]"
    with pytest.raises(ImportError, match=message):
        importlib.import_module("gelphase.integrators._sundae_internals")
    assert "ida" in registered_integrators()
    with pytest.raises(ImportError, match=message):
        get_integrator("ida")
    with pytest.raises(ImportError, match=message):  # before any work
        Simulation(Parameters(phi_mean=0.4, chi=3), L=20, t_end=1, solver="ida")
    disc = make_disc(L=20.0)
    with pytest.raises(ImportError, match=message):
        IDAIntegrator(disc, 0.0, noisy_state(disc))
