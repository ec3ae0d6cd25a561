"""Tests of gelphase.patterns: steady patterns, continuation, energy, Bloch stability, and the
pattern commands and figure."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr

from gelphase import ParameterError, Parameters, simulate
from gelphase import patterns as pt
from gelphase import stability as st
from gelphase.analysis import droplet_count
from gelphase.cli import main

# the paper's non-local parameters (figures 6-8) at two stiffnesses, and the local problem B3
PAPER = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
STIFF = PAPER.replace(G=0.05, K=0.05)
VERY_STIFF = PAPER.replace(G=0.2, K=0.2)
LOCAL = Parameters(phi_mean=0.4, chi=2.5, G=0.01, K=0.01, ell=0.0)

MODELS = [
    PAPER,
    PAPER.replace(stress="variational"),
    PAPER.replace(flux="B"),
    PAPER.replace(G=0.0, K=0.02),
    LOCAL,
    LOCAL.replace(flux="B"),
]


# ------------------------------------------------------------------------- steady states
@pytest.mark.parametrize("params", MODELS, ids=lambda p: f"{p.flux}-{p.stress}-G{p.G}-ell{p.ell}")
def test_steady_state_is_steady_to_round_off(params):
    state = pt.steady_state(params, 16.0, dx=0.5)
    assert state.n_points == 32
    assert state.residual < 1e-11
    assert state.algebraic_residual < 1e-13
    assert abs(state.mean - params.phi_mean) < 1e-14
    assert state.symmetry_error < 1e-12
    a, b = state.multipliers
    assert abs(a) < 1e-13 and abs(b) < 1e-12
    assert state.interfaces == 2 and state.amplitude > 0.3
    # the zero-flux condition itself: the discrete flux vanishes, so a state on a shifted
    # period boundary is steady too (the flux is determined up to nothing)
    y2 = np.roll(state.y, 5 * state.disc.n_fields)
    assert np.max(np.abs(state.disc.rhs(y2)[:: state.disc.n_fields])) < 1e-11


def test_steady_state_equals_long_simulation():
    """Newton's state is the one a long run on one period reaches."""
    period = 12.0
    state = pt.steady_state(STIFF, period, dx=0.5)
    start = pt.initial_guess(STIFF, period, state.n_points)
    assert abs(start.mean() - STIFF.phi_mean) < 1e-14
    ds = simulate(STIFF, L=period, dx=state.dx, t_end=5e3, initial=start, rtol=1e-8,
                  atol=1e-10, progress=False)
    assert np.max(np.abs(ds.phi[-1].values - state.phi)) < 1e-7


def test_steady_state_centre_images():
    """The two grid images of a pattern (centred on a grid point or a half point): same
    energy up to the grid's pinning, and opposite-sign pinning rates."""
    a = pt.steady_state(PAPER, 16.0, dx=0.5)
    b = pt.steady_state(PAPER, 16.0, n_points=a.n_points, initial=a, centre=0.5)
    assert b.residual < 1e-11 and b.symmetry_error < 1e-12
    assert abs(a.energy_density - b.energy_density) < 1e-6
    pa = pt.bloch_growth_rates(a, 0.0).excluded["translation"].real
    pb = pt.bloch_growth_rates(b, 0.0).excluded["translation"].real
    assert pa * pb < 0


def test_steady_state_errors():
    with pytest.raises(ParameterError):
        pt.steady_state(PAPER, -1.0)
    with pytest.raises(pt.PatternError):
        # far below the unstable band the one-droplet pattern does not exist
        pt.steady_state(PAPER, 3.0, dx=0.1)


def test_resample_and_shift_round_trip():
    from gelphase.patterns.model import _resample_periodic

    phi = pt.initial_guess(PAPER, 20.0, 40)
    there = _resample_periodic(phi, 64, 0.125)
    back = _resample_periodic(there, 40, -0.125)
    assert np.max(np.abs(back - phi)) < 1e-3


# ------------------------------------------------------------------------- energy
def test_local_model_energy_falls_monotonically_with_period():
    """ell = 0: no finite optimum, the local model coarsens for ever."""
    branch = pt.period_branch(LOCAL, (12.0, 80.0), dx=0.5, start=12.0)
    periods = branch.periods
    assert np.all(np.diff(periods) > 0) and periods[-1] == pytest.approx(80.0)
    assert np.all(np.diff(branch.energy_density) < 0)
    assert not branch.folds
    eq = pt.equilibrium_period(LOCAL, dx=0.5, bounds=(10.0, 200.0))
    assert not eq.found and math.isinf(eq.period)
    assert np.all(np.diff(eq.energies) < 0)


def test_local_model_patterns_all_coarsen():
    """ell = 0: every period is unstable to neighbour exchange (two periods), at a rate that
    falls exponentially with the period (Ostwald ripening between droplets)."""
    states = pt.scan_periods(LOCAL, [12.0, 20.0, 30.0], dx=0.5)
    rates = []
    for s in states:
        r = pt.pattern_stability(s, tol=0.0)
        assert not r.stable and r.most_unstable_periods == pytest.approx(2.0)
        rates.append(r.max_growth)
    decay = np.diff(np.log(rates)) / np.diff([12.0, 20.0, 30.0])
    assert np.all(decay < -0.4)


@pytest.mark.parametrize("params, expected", [(STIFF, (14.0, 19.0)), (VERY_STIFF, (8.5, 11.5))],
                         ids=["G0.05", "G0.2"])
def test_nonlocal_model_has_finite_energy_minimum(params, expected):
    """ell > 0 (G = 0.2 lies in the patterned region, case 2): a finite optimum exists."""
    params = params.replace(stress="variational")
    eq = pt.equilibrium_period(params, dx=0.5)
    assert eq.found and expected[0] < eq.period < expected[1]
    # it is the minimum: below both neighbours on a grid with the same N
    for factor in (0.85, 1.15):
        other = pt.steady_state(params, eq.period * factor, n_points=eq.state.n_points,
                                initial=eq.state)
        assert other.energy_density > eq.energy_density
    assert eq.energy_density < pt.homogeneous_energy_density(params)


def test_equilibrium_period_needs_energy_consistent_model():
    assert not pt.is_energy_consistent(PAPER)
    assert pt.is_energy_consistent(PAPER.replace(stress="variational"))
    assert pt.is_energy_consistent(LOCAL) and not pt.is_energy_consistent(LOCAL.replace(flux="B"))
    with pytest.raises(ParameterError, match="gradient flow"):
        pt.equilibrium_period(PAPER)


# ------------------------------------------------------------------------- continuation
def test_continuation_passes_a_fold_and_reports_it():
    start = pt.steady_state(VERY_STIFF, 10.0, dx=0.25)
    branch = pt.continue_branch(start, "period", bounds=(4.0, 30.0), max_steps=40)
    assert len(branch.folds) >= 1
    fold = branch.folds[0]
    assert 14.0 < fold.value < 15.2
    assert fold.state.residual < 1e-11
    values = branch.values
    # the fold is the largest period along the branch, passed: the period falls after it
    assert fold.value == pytest.approx(values.max(), rel=1e-9)
    assert values[fold.index + 1] < fold.value and branch.direction[fold.index + 1] < 0
    assert all(s.residual < 1e-10 for s in branch.states)
    ds = branch.to_dataset()
    assert ds.is_fold.sum() == len(branch.folds)
    assert float(ds.value[fold.index]) == pytest.approx(fold.value)


def test_continuation_in_chi_reaches_the_onset_of_the_pattern():
    start = pt.steady_state(PAPER, 10.0, dx=0.25)
    branch = pt.continue_branch(start, "chi", direction=-1)
    assert "homogeneous" in branch.end_reason
    chi_end = branch.values[-1]
    # the continuum onset at k = 2 pi / 10: s(k) = 0
    from scipy.optimize import brentq

    k = 2 * math.pi / 10.0
    chi_c = brentq(lambda c: float(st.growth_rate(k, PAPER.replace(chi=c))), 2.0, 3.0)
    assert abs(chi_end - chi_c) < 3e-3
    assert np.all(np.diff(branch.amplitude) < 0)


def test_continuation_in_G_equal_K():
    start = pt.steady_state(PAPER, 10.0, dx=0.5)
    branch = pt.continue_branch(start, "G=K", bounds=(None, 0.1), max_steps=60)
    assert branch.values[-1] == pytest.approx(0.1)
    last = branch.states[-1]
    assert last.params.G == last.params.K == pytest.approx(0.1)
    assert last.residual < 1e-11
    with pytest.raises(ParameterError):
        pt.continue_branch(start, "not_a_parameter")


# ------------------------------------------------------------------------- Bloch stability
def test_bloch_spectra_are_the_spectrum_on_m_periods():
    """Bloch rates at q = 2 pi j/(m lambda), j = 0..m-1, are the rates on m periods."""
    state = pt.steady_state(PAPER, 8.0, dx=0.5)
    m = 3
    bloch = np.concatenate([
        pt.bloch_growth_rates(state, 2 * math.pi * j / (m * state.period), n_modes=8,
                              method="dense").growth_rates
        for j in range(m)])
    big = pt.PatternState(PAPER, m * state.period, np.tile(state.y, m))
    whole = pt.bloch_growth_rates(big, 0.0, n_modes=8, method="dense").growth_rates
    top = np.sort(bloch.real)[::-1][:8]
    assert np.allclose(top, np.sort(whole.real)[::-1][:8], rtol=1e-7, atol=1e-12)


def test_dense_and_sparse_eigenvalues_agree():
    state = pt.steady_state(STIFF, 14.0, dx=0.5)
    for q in (0.0, 0.1, math.pi / state.period):
        d = pt.bloch_growth_rates(state, q, n_modes=3, method="dense").growth_rates
        s = pt.bloch_growth_rates(state, q, n_modes=3, method="sparse").growth_rates
        assert np.allclose(d.real, s.real, rtol=1e-8, atol=1e-13)


def test_bloch_rates_are_periodic_and_symmetric_in_q():
    state = pt.steady_state(PAPER, 8.0, dx=0.5)
    q = 0.2
    a = pt.bloch_growth_rates(state, q).growth_rates
    b = pt.bloch_growth_rates(state, q + 2 * math.pi / state.period).growth_rates
    c = pt.bloch_growth_rates(state, -q).growth_rates
    assert np.allclose(a.real, b.real, atol=1e-12)
    assert np.allclose(a.real, c.real, atol=1e-12)


def test_stable_band_of_the_paper_parameters():
    band = pt.stable_band(STIFF, (5.0, 40.0), n=12, dx=0.5)
    assert band.stable.any()
    assert 7.0 < band.lower < 8.6 and not band.lower_open
    assert 26.0 < band.upper < 32.0 and not band.upper_open
    assert band.branch_end < 40.0  # the one-droplet branch folds
    assert band.contains(12.0) and not band.contains(6.0)
    # the coarsening instability below the band is the neighbour-exchange mode
    small = pt.pattern_stability(pt.steady_state(STIFF, 6.0, dx=0.5))
    assert not small.stable and small.most_unstable_periods == pytest.approx(2.0)


@pytest.mark.parametrize("period, stable", [(12.0, True), (6.0, False)])
def test_stability_predicts_simulation(period, stable):
    """A perturbed pattern in the stable band persists over 4 periods; one below it coarsens."""
    state = pt.steady_state(STIFF, period, dx=0.5)
    assert pt.pattern_stability(state).stable is stable
    m = 4
    rng = np.random.default_rng(7)
    phi = state.tile(m) + 1e-3 * rng.standard_normal(m * state.n_points)
    phi += STIFF.phi_mean - phi.mean()
    ds = simulate(STIFF, L=m * period, dx=state.dx, t_end=1e5 if stable else 2e4, initial=phi,
                  progress=False)
    counts = droplet_count(ds.phi.values, STIFF.phi_mean)
    deviation = np.max(np.abs(ds.phi[-1].values - state.tile(m)))
    if stable:
        assert np.all(counts == m)
        assert deviation < 2e-3
    else:
        assert counts[-1] < m
        assert deviation > 0.1


# ------------------------------------------------------------------------- fits and scans
def test_power_law_fit():
    x = np.geomspace(0.01, 1.0, 7)
    fit = pt.fit_power_law(x, 3.0 * x**-0.4)
    assert fit.exponent == pytest.approx(-0.4, abs=1e-12)
    assert fit.prefactor == pytest.approx(3.0, rel=1e-12)
    assert fit.n == 7 and fit.exponent_error < 1e-10
    y = 3.0 * x**-0.4
    y[0] = np.inf
    assert pt.fit_power_law(x, y).n == 6
    with pytest.raises(ValueError):
        pt.fit_power_law([1.0], [1.0])


def test_equilibrium_period_scan_in_G():
    base = PAPER.replace(stress="variational")
    ds = pt.equilibrium_period_scan(base, "G=K", [0.2, 0.1, 0.05], dx=0.5)
    assert ds.found.all()
    assert np.all(np.diff(ds.period_eq.values) > 0)  # softer: longer period
    assert -0.6 < ds.attrs["exponent"] < -0.2
    assert int(st.instability_case(base.replace(G=0.2, K=0.2))) == 2
    assert np.all(np.isfinite(ds.fastest_wavelength))


# ------------------------------------------------------------------------- command line
def test_cli_pattern_json(capsys):
    code = main(["pattern", "--phi-mean", "0.4", "--chi", "3", "--G", "0.05", "--K", "0.05",
                 "--ell", "2", "--period", "12", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["state"]["residual"] < 1e-11
    assert out["stability"]["stable"] is True
    assert out["parameters"]["G"] == 0.05


def test_cli_pattern_text_and_files(tmp_path, capsys):
    nc, png = tmp_path / "p.nc", tmp_path / "p.png"
    code = main(["pattern", "--phi-mean", "0.4", "--chi", "3", "--G", "0.05", "--K", "0.05",
                 "--ell", "2", "--period", "6", "-o", str(nc), "--plot", str(png)])
    assert code == 0
    text = capsys.readouterr().out
    assert "UNSTABLE" in text and "spanning 2 periods" in text
    ds = xr.open_dataset(nc, engine="h5netcdf")
    assert ds.phi.size == 16 and ds.attrs["period"] == 6.0  # at least 16 points per period
    ds.close()
    assert png.stat().st_size > 0


def test_cli_pattern_scan(tmp_path, capsys):
    nc = tmp_path / "scan.nc"
    code = main(["pattern-scan", "--phi-mean", "0.4", "--chi", "3", "--G", "0.05", "--K", "0.05",
                 "--ell", "2", "--stress", "variational", "--periods", "6", "24", "--n", "6",
                 "--n-q", "4", "--no-branch", "-o", str(nc), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["table"]) == 6
    assert out["table"][0]["stable"] is False and out["table"][3]["stable"] is True
    assert 12.0 < out["equilibrium_period"] < 22.0
    ds = xr.open_dataset(nc, engine="h5netcdf")
    assert ds.sizes["period"] == 6
    ds.close()


def test_cli_pattern_errors(capsys):
    code = main(["pattern", "--phi-mean", "1.4", "--chi", "3", "--period", "10"])
    assert code == 2
    code = main(["pattern", "--phi-mean", "0.4", "--chi", "3", "--G", "0.05", "--K", "0.05",
                 "--ell", "2", "--period", "2.5", "--dx", "0.1"])
    assert code == 1


# ------------------------------------------------------------------------- figure
def test_pattern_selection_figure_with_and_without_sweeps():
    from gelphase.figures import patterns as fp
    from gelphase.patterns.selection import pattern_selection_data

    data = pattern_selection_data(G=[0.05, 0.2], periods=(5.0, 40.0), n=8, n_q=2,
                                  equilibrium_bounds=(5.0, 60.0))
    assert set(data.data_vars) >= {"period_eq", "band_lower", "band_upper", "fastest_wavelength"}
    assert np.all(data.band_lower < data.period_eq) and np.all(data.period_eq < data.band_upper)
    assert np.all(data.fastest_wavelength < data.band_lower)
    fig = fp.pattern_selection_figure(data)
    assert len(fig.axes) == 1
    sweeps = xr.Dataset({"L_patt": (("G", "run"), [[10.0, 11.0, 12.0], [7.0, 7.5, 8.0]])},
                        coords={"G": [0.05, 0.2]})
    fig = fp.pattern_selection_figure(data, sweeps)
    _, mean, std = fp.sweep_arrays(sweeps)
    assert mean == pytest.approx([11.0, 7.5]) and np.all(std > 0)
    assert fp.sweep_arrays(([0.1], [5.0], [1.0]))[1][0] == 5.0
    assert fp.sweep_arrays({"G": [0.1], "mean": [5.0]})[2][0] == 0.0
    with pytest.raises(ValueError):
        fp.sweep_arrays(xr.Dataset({"x": ("G", [1.0])}, coords={"G": [0.1]}))


# ------------------------------------------------------------------------- longer checks
@pytest.mark.slow
def test_pattern_above_the_band_splits_or_coarsens():
    """Above the upper edge of the stable band (but below the fold) the pattern does not
    persist."""
    band = pt.stable_band(VERY_STIFF, (10.0, 16.0), n=8, dx=0.5)
    period = 0.5 * (band.upper + band.branch_end)
    state = pt.steady_state(VERY_STIFF, period, dx=0.5)
    assert not pt.pattern_stability(state).stable
    m = 4
    rng = np.random.default_rng(3)
    phi = state.tile(m) + 1e-3 * rng.standard_normal(m * state.n_points)
    phi += VERY_STIFF.phi_mean - phi.mean()
    ds = simulate(VERY_STIFF, L=m * period, dx=state.dx, t_end=1e5, initial=phi, progress=False)
    counts = droplet_count(ds.phi.values, VERY_STIFF.phi_mean)
    assert counts[-1] != m


@pytest.mark.slow
def test_equilibrium_period_converges_with_dx():
    params = PAPER.replace(stress="variational")
    coarse = pt.equilibrium_period(params, dx=0.5)
    fine = pt.equilibrium_period(params, dx=0.25, start=coarse.state)
    assert coarse.found and fine.found
    assert abs(coarse.period - fine.period) < 0.03 * fine.period


@pytest.mark.slow
def test_band_edges_converge_with_dx():
    coarse = pt.stable_band(STIFF, (5.0, 40.0), n=12, dx=0.5)
    fine = pt.stable_band(STIFF, (5.0, 40.0), n=12, dx=0.25)
    assert abs(coarse.lower - fine.lower) < 0.02 * fine.lower
    assert abs(coarse.upper - fine.upper) < 0.02 * fine.upper
