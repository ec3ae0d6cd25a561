"""Runs with the local 2D scheme (``simulate(..., scheme="local")``, docs/model2d.md section 11):
the X1 <-> X2 symmetry of the mesh (conservation and energy descent: tests/test_twod_schemes.py),
bit-identical resume after SIGKILL, bad input, and the reduction to the 1D model (slow)."""

import subprocess
import sys

import numpy as np
import pytest

from gelphase import Simulation
from gelphase.config import load_run_config
from gelphase.parameters import ParameterError
from gelphase.twod import Simulation2D, simulate
from gelphase.twod.grid import ReferenceGrid
from gelphase.twod.local.problem import LocalProblem2D
from gelphase.twod.output import RunDirectory2D
from test_twod_resume import _cli, _kill_after_checkpoint, _load

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)
CELL = dict(L=(4.0, 4.0), dx=0.5)


def test_local_scheme_is_symmetric_under_exchange_of_the_axes():
    """The mesh (diagonals from (i, j) to (i+1, j+1)) is mapped onto itself by X1 <-> X2: a run
    from the transposed initial state on a square cell is the transposed run, to the error of
    the Newton iterations (the two runs factorise transposed matrices with their own orderings,
    so their GMRES iterates differ by round-off amplified to the Newton tolerance; measured:
    phi within 8e-11 and the free energy within 2.3e-12, relative, and a round-off change of the
    residual moves both by a factor of 5 either way)."""
    rng = np.random.default_rng(11)
    phi0 = 0.4 + 1e-2 * rng.standard_normal((8, 8))
    phi0 = 1.0 / (1.0 / phi0 - np.mean(1.0 / phi0) + 1.0 / 0.4)  # the cell's mean swelling
    kw = dict(**CELL, times=[0.0, 5.0, 20.0], scheme="local", progress=False, rtol=1e-6, atol=1e-8)
    a = simulate(PARAMS, initial=phi0, **kw)
    b = simulate(PARAMS, initial=phi0.T, **kw)
    assert np.ptp(a.phi.values[-1]) > 2 * np.ptp(a.phi.values[0])  # the perturbation grew
    np.testing.assert_allclose(b.phi.values, np.swapaxes(a.phi.values, 1, 2), rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.free_energy.values, a.free_energy.values, rtol=1e-11)


def test_local_scheme_bad_input():
    with pytest.raises(ParameterError, match=r"scheme = 'fd' is not a 2D discretisation: choose one of \('spectral', 'local'\)"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="fd")
    with pytest.raises(ParameterError, match=r"swelling_penalty = 0.1 is a setting of the local scheme"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, swelling_penalty=0.1)
    with pytest.raises(ParameterError, match=r"swelling_penalty = -1 is out of range"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local", swelling_penalty=-1)
    with pytest.raises(ParameterError, match=r"refresh = 0 is out of range: an integer >= 1"):
        LocalProblem2D(PARAMS, ReferenceGrid(4.0, 4.0, 8, 8, ell=2.0), "isotropic", refresh=0)
    with pytest.raises(ParameterError, match=r"linear_solver = 'mumps' is not a sparse LU of the local scheme: choose one of \('superlu', 'pardiso'\)"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local", linear_solver="mumps")
    with pytest.raises(ParameterError, match=r"linear_solver = 'superlu' is a setting of the local scheme"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, linear_solver="superlu")


def test_step_and_equilibrium_factorisations_refresh_at_their_own_thresholds():
    """A solve refactorises when the previous solve in its slot needed more GMRES iterations
    than the slot's threshold: ``refresh`` for the steps, EQUILIBRIUM_REFRESH (higher: its
    double-precision factorisation costs more solves) for the equilibrium solves."""
    from gelphase.twod.local.problem import EQUILIBRIUM_REFRESH

    assert EQUILIBRIUM_REFRESH > 8
    problem = LocalProblem2D(PARAMS, ReferenceGrid(4.0, 4.0, 8, 8, ell=2.0), "isotropic", refresh=8)
    rng = np.random.default_rng(3)
    w = 1e-3 * rng.standard_normal((3, 8, 8))
    b = np.full((8, 8), problem.J_mean)
    x = rng.standard_normal((3, 8, 8))
    for c, name, threshold in ((0.0, "equilibrium", EQUILIBRIUM_REFRESH), (0.5, "step", 8)):
        problem.residual(w, b, c)
        problem.precondition(x, c)  # the slot's first factorisation
        slot = problem._factors[name]
        for iterations, refactorised in ((threshold, False), (threshold + 1, True)):
            problem.residual(w, b, c)  # closes the previous solve
            slot.last_iterations = iterations
            before = problem.factorisations
            y = problem.precondition(x, c)
            assert problem.factorisations == before + refactorised, (name, iterations)
            assert np.all(np.isfinite(y))


def test_pardiso_without_its_package_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "pypardiso", None)  # import fails as if not installed
    with pytest.raises(ParameterError, match=r"linear_solver = 'pardiso' needs the optional package pypardiso \(MKL PARDISO\): pip install 'gelphase\[pardiso\]'"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local", linear_solver="pardiso")


def test_pardiso_and_superlu_give_the_same_run():
    """Both factorisations are exact inverses where they are made: the runs agree to the Newton
    tolerance (not bit for bit), with the same steps."""
    pytest.importorskip("pypardiso")
    kw = dict(**CELL, times=[0.0, 10.0, 40.0], seed=2, noise=1e-2, scheme="local", progress=False,
              rtol=1e-6, atol=1e-8)
    a = simulate(PARAMS, linear_solver="superlu", **kw)
    b = simulate(PARAMS, linear_solver="pardiso", **kw)
    assert b.attrs["linear_solver"] == "pardiso"
    assert np.ptp(a.phi.values[-1]) > 2 * np.ptp(a.phi.values[0])
    np.testing.assert_allclose(b.phi.values, a.phi.values, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.free_energy.values, a.free_energy.values, rtol=1e-8)


@pytest.mark.parametrize("linear_solver", ["superlu", "pardiso"])
def test_single_precision_factors_give_the_run_to_the_newton_tolerance(linear_solver):
    """Float32 step factorisations only precondition GMRES, which solves the double-precision
    Newton systems: the run is that of float64 factors to the Newton tolerance, and the
    equilibrium factorisation stays float64."""
    if linear_solver == "pardiso":
        pytest.importorskip("pypardiso")
    kw = dict(**CELL, times=[0.0, 10.0, 40.0], seed=2, noise=1e-2, scheme="local",
              linear_solver=linear_solver, progress=False, rtol=1e-6, atol=1e-8)
    runs = {}
    for precision in ("double", "single"):
        sim = Simulation2D(PARAMS, factor_precision=precision, **kw)
        runs[precision] = sim.run()
        slots = sim.disc._factors
        assert slots["equilibrium"].lu.dtype == np.float64
        assert slots["step"].lu.dtype == (np.float32 if precision == "single" else np.float64)
    a, b = runs["double"], runs["single"]
    assert b.attrs["factor_precision"] == "single" and a.attrs["factor_precision"] == "double"
    assert np.ptp(a.phi.values[-1]) > 2 * np.ptp(a.phi.values[0])  # the perturbation grew
    np.testing.assert_allclose(b.phi.values, a.phi.values, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.free_energy.values, a.free_energy.values, rtol=1e-8)
    assert abs(b.attrs["stats_steps"] - a.attrs["stats_steps"]) <= 0.05 * a.attrs["stats_steps"]
    with pytest.raises(ParameterError, match=r"^factor_precision = 'half' is not a precision of the "
                                             r"local scheme's factorisations: choose one of \('single', 'double'\)$"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, scheme="local", factor_precision="half")
    with pytest.raises(ParameterError, match=r"^factor_precision = 'single' is a setting of the local scheme"):
        Simulation2D(PARAMS, **CELL, t_end=1.0, factor_precision="single")


def test_local_scheme_in_run_files(tmp_path):
    def config(grid_lines):
        path = tmp_path / "run.toml"
        path.write_text(RUN_FILE.replace('scheme = "local"', grid_lines))
        return load_run_config(path)

    cfg = config('scheme = "local"\nswelling_penalty = 0.3\nlinear_solver = "superlu"')
    kwargs = cfg.simulation_kwargs()
    assert kwargs["scheme"] == "local" and kwargs["swelling_penalty"] == 0.3
    assert kwargs["linear_solver"] == "superlu"
    kwargs = config('scheme = "local"\nfactor_precision = "double"').simulation_kwargs()
    assert kwargs["factor_precision"] == "double"
    with pytest.raises(ParameterError, match=r"\[grid\] factor_precision = 'double' is a setting of the local scheme"):
        config('factor_precision = "double"')
    with pytest.raises(ParameterError, match=r"\[grid\] linear_solver = 'superlu' is a setting of the local scheme"):
        config('linear_solver = "superlu"')
    with pytest.raises(ParameterError, match=r"\[grid\] scheme = 'fem' is not a 2D discretisation"):
        config('scheme = "fem"')
    with pytest.raises(ParameterError, match=r"\[grid\] swelling_penalty = 0.3 is a setting of the local scheme"):
        config("swelling_penalty = 0.3")
    path = tmp_path / "one.toml"
    path.write_text(RUN_FILE.replace("L = [4.0, 4.0]", "L = 100.0"))
    with pytest.raises(ParameterError, match=r"\[grid\] scheme = 'local' is a setting of 2D runs"):
        load_run_config(path)


# ---------------------------------------------------------------------- resume
RUN_FILE = """
[parameters]
phi_mean = 0.4
chi = 3.0
G = 0.05
K = 0.05
ell = 2.0

[grid]
L = [4.0, 4.0]
dx = 0.5
scheme = "local"

[time]
t_end = 30.0
per_decade = 20

[initial]
seed = 5

[solver]
checkpoint_interval = 0.0
"""


@pytest.mark.parametrize("linear_solver", ["superlu", "pardiso"])
def test_local_run_resumes_bit_identically_after_sigkill(tmp_path, linear_solver):
    """With PARDISO the factors depend on the matrix its analysis was made on (the slot's first),
    which the checkpoint records and the resume analyses again."""
    if linear_solver == "pardiso":
        pytest.importorskip("pypardiso")
    run_file = tmp_path / "run.toml"
    run_file.write_text(RUN_FILE.replace('scheme = "local"', f'scheme = "local"\nlinear_solver = "{linear_solver}"'))
    full = tmp_path / "full.nc"
    subprocess.run(_cli("simulate", str(run_file), "-o", str(full), "--quiet"), check=True)
    ref = _load(full)
    out = tmp_path / "killed.nc"
    parts = RunDirectory2D(out).path
    _kill_after_checkpoint(_cli("simulate", str(run_file), "-o", str(out), "--quiet"), parts,
                           timeout=300, rows=12)
    rows_before = len(list(parts.glob("row-*.npz")))
    assert 0 < rows_before < ref.sizes["time"]
    ds = Simulation.resume(out, progress=False)
    assert ds.attrs["status"] == "complete" and ds.attrs["scheme"] == "local"
    for name in ("phi", "x", "y", "p", "free_energy", "mechanical_residual", "step_size", "steps"):
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)
    for key in ("stats_steps", "stats_newton_iterations", "stats_krylov_iterations",
                "stats_factorizations"):
        assert ds.attrs[key] == ref.attrs[key], key
    assert ref.attrs["stats_factorizations"] > 2


# ---------------------------------------------------------------------- the 1D reduction
@pytest.mark.slow
def test_confined_x2_independent_local_run_converges_to_the_1d_model():
    """docs/model2d.md section 4 for the local scheme: a confined run with X2-independent swelling
    stays X2-independent and converges, at second order in h, to the 1D run (variational stress,
    flux A) of the same profile mapped to the lab frame. The 1D reference is the lab-frame
    finite-difference scheme at dx = 1/16, an independent discretisation."""
    from test_twod_discretisation import _RED, _one_d_on_reference_grid, _reference_profile

    from gelphase.twod.integrator import KrylovNDF, initial_state

    T, L1 = 30.0, 10.0
    J_bar = _RED["phi0"] / _RED["phi_mean"]
    J_ref, _ = _reference_profile(J_bar, L1)
    errors, changes = [], []
    for n1 in (16, 32, 64):
        grid = ReferenceGrid(L1, 4.0, n1, 8, ell=_RED["ell"])
        disc = LocalProblem2D({**_RED, "stress": "variational"}, grid, "confined")
        X1, _ = grid.coordinates()
        integ = KrylovNDF(disc, 0.0, initial_state(disc, J_ref(X1)), rtol=1e-9, atol=1e-11)
        z = integ.advance(T)
        J2 = z[..., 0]
        assert np.max(np.abs(J2 - J2[:, :1])) <= 1e-12 * J_bar  # stays X2-independent
        assert np.max(np.abs(z[..., 2] - z[0, 0, 2])) <= 1e-10  # no shear: u2 uniform
        reference = _one_d_on_reference_grid(0.0625, T, L1, grid.X)
        errors.append(np.max(np.abs(reference - J2[:, 0])))
        changes.append(np.max(np.abs(J2[:, 0] - J_ref(grid.X))) / np.ptp(J2))
    assert min(changes) > 0.05  # the profile has evolved
    assert errors[-1] < 1e-3 * J_bar
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # measured: errors 7.2e-3, 1.21e-3, 2.58e-4 (h = 0.625, 0.3125, 0.156), orders 2.57, 2.23:
    # second order, pre-asymptotic on the coarsest grid
    assert 1.8 < orders[0] < 2.7 and 1.8 < orders[1] < 2.3, (errors, orders)


def test_a_singular_factorisation_fails_the_run_with_its_reason(monkeypatch):
    """A preconditioner that meets a singular Newton matrix in the steps makes the step fail; when
    every step size fails the run stops with a SimulationError that names the reason and keeps
    the output up to then."""
    from gelphase.simulation import SimulationError

    original = LocalProblem2D.precondition

    def singular_in_steps(self, x, c):
        if c != 0.0:
            raise np.linalg.LinAlgError("test: singular")
        return original(self, x, c)

    monkeypatch.setattr(LocalProblem2D, "precondition", singular_in_steps)
    with pytest.raises(SimulationError, match="the preconditioner's factorisation met a singular Newton matrix") as info:
        simulate(PARAMS, **CELL, t_end=5.0, scheme="local", progress=False)
    assert info.value.dataset.sizes["time"] == 1  # the initial state was kept
    assert info.value.dataset.attrs["stats_factorizations"] >= 1  # the initial state's, reported


def test_initial_equilibrium_of_a_case_that_once_failed():
    """32 x 32, ell = 0, seed 2: with the equilibrium factorisation at c = 1e-8 its first Newton
    correction had pressure components of 1e3 on the modes that are null at c = 0 and the line
    search failed; at c = 1e-4 the initial state is found, with a small pressure."""
    sim = Simulation2D({**PARAMS, "ell": 0.0}, L=(16.0, 16.0), dx=0.5, t_end=1.0, seed=2,
                       scheme="local", progress=False)
    z = sim.initial_state()
    assert np.max(np.abs(z[..., 3])) < 1e-2
    w = np.moveaxis(z[..., 1:], -1, 0)
    assert np.max(np.abs(sim.disc.residual(w, z[..., 0], 0.0)[0])) < 1e-11 * sim.disc.J_mean


def test_equilibrium_solves_hold_the_pressure_modes_the_swelling_hardly_sees():
    """A stripe state (X1-independent) has pressure modes that its nodal swelling hardly sees. At
    c = 0 exactly, a 1e-10 inconsistency of the target swelling there has no nearby equilibrium
    (a 64 x 64 run's output solve once failed this way, its pressure's Nyquist mode grown to 7);
    at the local scheme's equilibrium shift the solve converges with the pressure nearly
    unchanged."""
    from gelphase.twod.integrator import KrylovStats, consistent_state
    from gelphase.twod.local.problem import EQUILIBRIUM_SHIFT

    sim = Simulation2D({**PARAMS, "ell": 0.0}, L=(8.0, 8.0), dx=0.5, t_end=1.0, scheme="local")
    disc = sim.disc
    assert disc.equilibrium_shift == EQUILIBRIUM_SHIFT
    _, X2 = disc.grid.coordinates()
    J = disc.J_mean * (1 + 0.3 * np.tanh(3 * np.cos(2 * np.pi * X2 / disc.grid.L2)))
    J = disc.representable(J - J.mean() + disc.J_mean)
    w = consistent_state(disc, J)
    target = disc.fields(w[0], w[1]).J + 1e-10 * np.random.default_rng(0).standard_normal(J.shape)
    target += disc.J_mean - target.mean()
    stats = KrylovStats()
    w2 = consistent_state(disc, target, w, stats=stats)
    assert np.max(np.abs(w2[2] - w[2])) < 1e-3 * np.ptp(w[2])
    assert stats.newton_iterations <= 3
    J2 = disc.fields(w2[0], w2[1]).J  # the swelling an implicit Euler step of 1e-4 after the target
    np.testing.assert_allclose(J2, target + EQUILIBRIUM_SHIFT * disc.darcy(*w2), rtol=0, atol=1e-11)
    # (at c = 0 the same solve needs 2,700 GMRES iterations over 3 Newton corrections and then
    # fails its line search at 124 tolerances: measured, not repeated here for its cost)


@pytest.mark.parametrize("scheme", ["local", "spectral"])
def test_equilibrium_takes_the_cell_mean_of_a_target_off_it_by_round_off(scheme):
    """Sum J_i(u) is the cell volume for every displacement, so a target whose mean is off by the
    round-off of its transforms left a residual at the gauge node that no correction removes (a
    48 x 48 initial state failed at 1.24 tolerances, the target's sum off by 3e-12); the solve
    gives the target the cell's mean, and a target farther off is an error that says why."""
    from gelphase.twod.integrator import TARGET_MEAN_RTOL, ConsistencyError, consistent_state

    sim = Simulation2D({**PARAMS, "ell": 0.0}, L=(6.0, 6.0), dx=0.5, t_end=1.0, scheme=scheme)
    disc = sim.disc
    rng = np.random.default_rng(1)
    J = disc.representable(disc.J_mean * (1 + 1e-2 * rng.standard_normal(disc.shape)))
    J += disc.J_mean - J.mean()
    off = J + 1e-12 * disc.J_mean  # a sum off by 1.4e-10 on 144 points: above tol_J = 2.5e-12
    w = consistent_state(disc, off)
    Jw = disc.fields(w[0], w[1]).J
    assert abs(Jw.mean() - disc.J_mean) <= 1e-14 * disc.J_mean
    assert np.max(np.abs(disc.project(Jw) - disc.project(J))) < 1e-6 * disc.J_mean
    with pytest.raises(ConsistencyError, match=r"is not the cell's mean swelling .* no displacement "
                                               r"of the periodic cell changes its volume"):
        consistent_state(disc, J + 10 * TARGET_MEAN_RTOL * disc.J_mean)


def test_equilibrium_is_not_held_by_the_round_off_of_the_swelling_sum(monkeypatch):
    """The swelling residual's sum is zero for every state; computed, it is the round-off of a
    sum over all nodes, about N eps J (7e-12 on 128 x 128, above the equilibrium tolerance
    2.5e-12; a 128 x 128 run once failed its first output solve at 2.9 tolerances), and the gauge
    row leaves all of it to the gauge node. Simulated on 8 x 8 by a bias of four tolerances at
    one node: the local problem's residual has the swelling sum removed and the solve converges;
    without the removal the same solve fails."""
    import gelphase.twod.local.problem as problem
    from gelphase.twod.integrator import CONSISTENT_J_TOL, ConsistencyError, consistent_state

    sim = Simulation2D({**PARAMS, "ell": 0.0}, L=(4.0, 4.0), dx=0.5, t_end=1.0, scheme="local")
    disc = sim.disc
    tol_J = CONSISTENT_J_TOL * disc.J_mean
    unbiased = disc.local.residual

    def biased(w, b, c):
        r = np.array(unbiased(w, b, c))
        r[0, 3, 5] += 4 * tol_J
        return r

    monkeypatch.setattr(disc.local, "residual", biased)
    rng = np.random.default_rng(4)
    J = disc.representable(disc.J_mean * (1 + 1e-2 * rng.standard_normal(disc.shape)))
    J += disc.J_mean - J.mean()
    w = consistent_state(disc, J)
    r = disc.residual(w, J, disc.equilibrium_shift)
    assert np.max(np.abs(r[0])) <= tol_J and abs(r[0].sum()) < 1e-3 * tol_J
    monkeypatch.setattr(problem, "_without_swelling_sum", np.asarray)
    with pytest.raises(ConsistencyError, match="times the tolerance"):
        consistent_state(disc, J)


def test_the_means_of_displacement_and_pressure_stay_zero(monkeypatch):
    """A uniform displacement and a uniform pressure are null directions that no Newton
    correction touches, so their means follow the predictor alone; with NDF orders up to 5 and
    growing steps that extrapolation amplified their round-off without bound (a 32 x 32 run had
    |u| = 2e4 at t = 6e4 and then failed). The integrator keeps them at zero (measured on this
    8 x 8 run: 9e-17 and 3e-18; without it the means reach 32 and 71, the free energy the same
    to 2e-15)."""
    import gelphase.twod.integrator as integrator

    kw = dict(L=(4.0, 4.0), dx=0.5, t_end=1e5, seed=3, noise=1e-2, scheme="local", progress=False,
              rtol=1e-7, atol=1e-9, solver_options={"max_order": 5})

    def means(ds):
        X = ds.X.values[:, None] * np.ones(ds.Y.shape)[None, :]
        u1 = ds.x.values - ds.attrs["Fbar"][0] * X
        return max(float(np.max(np.abs(u1.mean(axis=(1, 2))))),
                   float(np.max(np.abs(ds.p.values.mean(axis=(1, 2))))))

    ds = simulate(PARAMS, **kw)
    assert ds.attrs["status"] == "complete" and ds.attrs["max_order"] == 5
    assert means(ds) < 1e-13
    monkeypatch.setattr(integrator, "_remove_gauge_means", lambda D: None)
    try:
        drifted = means(simulate(PARAMS, **kw))
    except Exception:  # the drift can make the run fail, as it did on 32 x 32
        drifted = np.inf
    assert drifted > 1e-9


_SOFT = dict(phi_mean=0.3, chi=3.0, G=1e-3, K=1e-3, ell=2.0)
_SOFT_RUN = dict(L=(8.0, 8.0), dx=0.5, seed=0, scheme="local", rtol=1e-5, atol=1e-7, progress=False,
                 times=[0.0, 100.0, 500.0, 1000.0, 1200.0])


def _uniform_penalty_weight(monkeypatch):
    """The swelling penalty with weight 1 on every triangle (the scheme before the weight)."""
    import gelphase.twod.local.scheme as scheme

    weighted = scheme.LocalDiscretisation2D._penalty_deviation

    def uniform(self, s):
        d, _, _ = weighted(self, s)
        return d, 1.0, np.inf

    monkeypatch.setattr(scheme.LocalDiscretisation2D, "_penalty_deviation", uniform)


def test_a_soft_network_separates_without_drying_a_triangle():
    """A soft network (G = K = 1e-3, phi_mean 0.3) separates into network-rich domains with
    phi ~ 0.94, i.e. nodal swellings 6 % above the dry limit phi0. With a penalty of the same
    weight everywhere a triangle of such a domain reached J_T = phi0 at t = 1161 and the run
    failed (test below); weighted by the margin to the dry limit, the run goes on: the free
    energy falls at every output and every triangle stays wet."""
    ds = simulate(_SOFT, **_SOFT_RUN)
    assert ds.attrs["status"] == "complete"
    phi = ds.phi.values
    assert phi[-1].max() > 0.93  # the network-rich phase is nearly dry
    F = ds.free_energy.values
    assert np.all(np.diff(F) <= 1e-12 * np.abs(F[:-1]))
    sim = Simulation2D(_SOFT, L=(8.0, 8.0), dx=0.5, t_end=1.0, scheme="local")
    local = sim.disc.local
    m1, m2 = local.Fbar
    X1, X2 = sim.grid.coordinates()
    L1, L2 = m1 * 8.0, m2 * 8.0
    u1 = (ds.x.values[-1] - m1 * X1 + L1 / 2) % L1 - L1 / 2
    u2 = (ds.y.values[-1] - m2 * X2 + L2 / 2) % L2 - L2 / 2
    s = local.fields(u1 - u1.mean(), u2 - u2.mean())
    assert s.J.min() > local.phi0 + 0.02  # the driest triangle


@pytest.mark.slow
def test_a_soft_network_dries_a_triangle_with_a_uniform_penalty(monkeypatch):
    """The failure that the margin weight removes (test above): with weight 1 the same run stops
    at t = 1161 when a triangle of a network-rich domain reaches the dry limit."""
    from gelphase.simulation import SimulationError

    _uniform_penalty_weight(monkeypatch)
    with pytest.raises(SimulationError, match=r"simulation failed at t = 11\d\d\.\d+ .*step size underflow"):
        simulate(_SOFT, **_SOFT_RUN)
