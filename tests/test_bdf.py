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
