"""Tests of gelphase.reproduce: sweep specs, cost estimate, caching, and the claim checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import xarray as xr

from gelphase import reproduce as rp

TINY = dataclasses.replace(
    rp.SCALES["demo"], name="tiny", L_local=60.0, L_nonlocal=50.0, t_end=300.0, per_decade=2,
    realisations=2, G_counts=(0.0, 0.02), G_coarsening=(0.01, 0.1), chi_coarsening=(3.0,),
    G_kymograph_nonlocal=(0.1,), ell_profiles=(0.0, 2.0), G_checks=(0.1,), check_realisations=2,
    pattern_G=(0.1,), pattern_dx=1.0, pattern_n=4, window_local=40.0, window_nonlocal=40.0)


# ----------------------------------------------------------------------------- synthetic data
def _collated(G, counts, *, chi=None, L=1000.0, dx=0.5, free_energy=None, times=None):
    """A collated-like dataset: counts of shape (G, [chi,] realisation, time)."""
    counts = np.asarray(counts, float)
    times = np.geomspace(1.0, 1e6, counts.shape[-1]) if times is None else np.asarray(times)
    dims = ["G", "realisation", "time"] if chi is None else ["chi", "G", "realisation", "time"]
    coords = {"G": np.asarray(G, float), "realisation": np.arange(counts.shape[-2]), "time": times}
    if chi is not None:
        coords["chi"] = np.asarray(chi, float)
    with np.errstate(divide="ignore"):
        lp = np.where(counts > 0, L / counts, np.nan)
    F = np.zeros_like(counts) if free_energy is None else np.broadcast_to(free_energy, counts.shape)
    ds = xr.Dataset({
        "droplet_count": (dims, counts), "pattern_length": (dims, lp),
        "mean_droplet_size": (dims, np.where(counts > 0, 0.3 * L / np.maximum(counts, 1), np.nan)),
        "free_energy": (dims, np.asarray(F, float)),
        "status": (dims[:-1], np.ones(counts.shape[:-1], np.int8)),
    }, coords=coords)
    ds.attrs["sweep"] = '{"grid": {"L": %r, "dx": %r}}' % (L, dx)
    return ds


def _series(start, end, n=13, arrest_at=None):
    """A count falling geometrically from start to end (constant from index arrest_at on)."""
    c = np.geomspace(start, end, n).round()
    if arrest_at is not None:
        c[arrest_at:] = c[arrest_at]
    return c


def test_local_coarsening_claim_holds_and_fails():
    falling = [[_series(100, 20), _series(110, 22)], [_series(80, 15), _series(90, 18)]]
    claim = rp.check_local_coarsening(_collated([0.0, 0.01], falling))
    assert claim.verdict == rp.SUPPORTED and claim.value > 0.1
    arrested = [[_series(100, 40, arrest_at=6)] * 2, [_series(80, 30, arrest_at=6)] * 2]
    claim = rp.check_local_coarsening(_collated([0.0, 0.01], arrested))
    assert claim.verdict == rp.NOT_SUPPORTED
    assert "not falling" in claim.finding


def test_local_stiffness_counts_and_onset():
    n = 13
    t = np.geomspace(1.0, 1e6, n)
    counts = [[_series(100, 30)] * 2, [_series(60, 20)] * 2]
    # stiffer network: F changes later
    F = np.stack([np.stack([-np.clip(np.log10(t) - s, 0, 1)] * 2) for s in (1.0, 2.0)])
    claim = rp.check_local_stiffness(_collated([0.0, 0.02], counts, free_energy=F))
    assert claim.verdict == rp.SUPPORTED
    assert claim.value == pytest.approx(20 / 30)
    # more droplets for the stiffer network: the claim fails on the counts
    claim = rp.check_local_stiffness(_collated([0.0, 0.02], counts[::-1], free_energy=F))
    assert claim.verdict in (rp.PARTLY, rp.NOT_SUPPORTED)


def test_onset_time_of_non_separating_run_is_infinite():
    t = np.geomspace(1, 1e4, 9)
    assert np.isinf(rp.onset_time(t, np.zeros(9)))
    assert rp.onset_time(t, -np.clip(np.log10(t) - 2, 0, 1)) == pytest.approx(t[np.searchsorted(np.log10(t), 2.5)])


def test_nonlocal_arrest_claim():
    arrested = [[[_series(100, 40, arrest_at=4)] * 2 for _ in range(3)]]
    ds = _collated([1e-3, 0.01, 0.1], arrested, chi=[3.0])
    claim = rp.check_nonlocal_arrest(ds)
    assert claim.verdict == rp.SUPPORTED and np.isfinite(claim.value)
    coarsening = [[[_series(100, 20)] * 2 for _ in range(3)]]
    claim = rp.check_nonlocal_arrest(_collated([1e-3, 0.01, 0.1], coarsening, chi=[3.0]))
    assert claim.verdict == rp.NOT_SUPPORTED


def test_lpatt_stiffness_exponent_is_recovered():
    G = np.array([1e-3, 1e-2, 1e-1])
    L = 1000.0
    for a, verdict in ((-0.3, rp.SUPPORTED), (-0.8, rp.PARTLY), (0.2, rp.NOT_SUPPORTED)):
        lp = 20.0 * (G / 1e-2) ** a
        counts = [[[np.full(5, L / v)] * 2 for v in lp]]
        claim = rp.check_lpatt_stiffness(_collated(G, counts, chi=[3.0], L=L))
        assert claim.value == pytest.approx(a, abs=1e-9)
        assert claim.verdict == verdict


def test_lpatt_chi_ordering():
    G = [0.01, 0.1]
    L = 1000.0
    # droplet counts L / L_patt: chi 2.5 with L_patt = 60, 30; chi 3.5 with 40, 20 (smaller)
    good = [[[np.full(5, L / 60)] * 2, [np.full(5, L / 30)] * 2],
            [[np.full(5, L / 40)] * 2, [np.full(5, L / 20)] * 2]]
    assert rp.check_lpatt_chi(_collated(G, good, chi=[2.5, 3.5], L=L)).verdict == rp.SUPPORTED
    bad = good[::-1]
    claim = rp.check_lpatt_chi(_collated(G, bad, chi=[2.5, 3.5], L=L))
    assert claim.verdict == rp.NOT_SUPPORTED and claim.value == 0.0


def test_kstar_finite_on_patterned_spinodal():
    for flux in "AB":
        claim = rp.check_kstar_patterned(flux)
        assert claim.verdict == rp.SUPPORTED
        assert 0.05 < claim.value < 2.0


def test_domain_size_and_resolution_checks():
    G = [0.01, 0.1]
    c = [[[np.full(5, 50.0), np.full(5, 52.0)], [np.full(5, 100.0), np.full(5, 98.0)]]]
    base = _collated(G, c, chi=[3.0], L=1000.0)
    same = _collated(G, [[np.full(5, 100.0), np.full(5, 104.0)], [np.full(5, 200.0)] * 2], L=2000.0)
    assert rp.check_domain_size(base, same).verdict == rp.SUPPORTED
    # on the doubled domain, twice the pattern length: the claim fails
    wrong = _collated(G, [[np.full(5, 50.0), np.full(5, 52.0)], [np.full(5, 100.0)] * 2], L=2000.0)
    claim = rp.check_domain_size(base, wrong)
    assert claim.verdict == rp.NOT_SUPPORTED and claim.value == pytest.approx(1.0, rel=0.05)
    fine = _collated(G, [[np.full(5, 70.0)] * 2, [np.full(5, 140.0)] * 2], L=1000.0, dx=0.25)
    claim = rp.check_resolution(base, fine)
    assert claim.verdict == rp.NOT_SUPPORTED and "depend on the grid" in claim.finding
    assert rp.check_resolution(base, base).verdict == rp.SUPPORTED


def test_pattern_selection_claim():
    G = [0.01, 0.1]
    pattern = xr.Dataset({
        "period_eq": ("G", [50.0, 15.0]), "band_lower": ("G", [9.0, 7.0]),
        "band_upper": ("G", [150.0, 20.0]), "band_upper_open": ("G", [1, 0]),
        "fastest_wavelength": ("G", [6.5, 6.6])}, coords={"G": G})
    trapped = _collated(G, [[[np.full(5, 1000 / 12.0)] * 2, [np.full(5, 1000 / 9.0)] * 2]], chi=[3.0])
    assert rp.check_pattern_selection(pattern, trapped).verdict == rp.SUPPORTED
    equilibrium = _collated(G, [[[np.full(5, 1000 / 50.0)] * 2, [np.full(5, 1000 / 15.0)] * 2]], chi=[3.0])
    claim = rp.check_pattern_selection(pattern, equilibrium)
    assert claim.verdict == rp.NOT_SUPPORTED and "not needed" in claim.finding


def test_missing_data_are_reported_not_computed(tmp_path):
    claims = rp.evaluate_claims({}, scale="demo")
    verdicts = {c.key: c.verdict for c in claims}
    assert verdicts["local_coarsening"] == rp.NOT_COMPUTED
    assert verdicts["kstar_patterned_A"] == rp.SUPPORTED
    md, htm = rp.write_report(tmp_path, claims, scale=rp.SCALES["demo"])
    text = md.read_text()
    assert "not computed" in text and "indicative" in text
    assert "<table>" in htm.read_text()


def test_failing_claim_is_stated_in_the_report(tmp_path):
    arrested = [[_series(100, 40, arrest_at=6)] * 2, [_series(80, 30, arrest_at=6)] * 2]
    claims = rp.evaluate_claims({"fig4_counts": _collated([0.0, 0.01], arrested)})
    md, _ = rp.write_report(tmp_path, claims)
    line = next(ln for ln in md.read_text().splitlines() if ln.startswith("| 1 |"))
    assert "**not supported**" in line


# ----------------------------------------------------------------------------- sweeps and cost
def test_sweep_specs_cover_the_figures():
    specs = rp.sweep_specs(rp.SCALES["paper"], flux=("A", "B"))
    assert specs["fig4_counts"].grid.L == 1e4 and specs["fig8_coarsening"].grid.L == 2e4
    assert specs["fig8_coarsening"].realisations == 100 and specs["fig8_coarsening"].time.t_end == 1e8
    assert specs["fig4_kymographs"].axes["flux"] == ["A", "B"]
    assert specs["check_resolution"].grid.dx == 0.25
    assert specs["check_domain_size"].grid.L == 4e4
    assert rp.sweeps_for([2, 3, 5]) == []
    assert rp.sweeps_for([9]) == ["fig8_coarsening"]


def test_cost_estimate_matches_benchmarks():
    p1 = rp.run_cost({"ell": 2.0, "G": 0.01}, 2e4, 0.5, 1e8)
    assert 4 * 60 < p1 < 10 * 60
    assert rp.run_cost({"ell": 2.0, "G": 0.01}, 1000, 0.5, 1e5) == pytest.approx(rp.B1_SECONDS)
    est = rp.estimate_cost(rp.sweep_specs(rp.SCALES["medium"]))
    assert est.wall_seconds(2) < 3600
    est = rp.estimate_cost(rp.sweep_specs(rp.SCALES["demo"]))
    assert est.wall_seconds(2) < 150
    assert "total:" in rp.format_estimate(est, 2)


def test_second_reproduce_recomputes_nothing(tmp_path):
    out = tmp_path / "out"
    messages: list[str] = []
    first = rp.reproduce(out, TINY, figures=[4, 8], serial=True, progress=False, log=messages.append)
    runs = sorted((out / "data" / "tiny").glob("*/runs/*/r*.nc"))
    assert len(runs) == sum(first["estimate"].runs.values()) > 0
    mtimes = {p: p.stat().st_mtime_ns for p in runs}
    messages.clear()
    second = rp.reproduce(out, TINY, figures=[4, 8], serial=True, progress=False, log=messages.append)
    assert sum(second["estimate"].pending.values()) == 0
    assert not any("to compute" in m for m in messages)
    assert {p: p.stat().st_mtime_ns for p in runs} == mtimes
    assert (out / "report.md").exists() and (out / "report.html").exists()
    assert "fig4_local_coarsening_A" in second["figures"]


def test_pattern_data_are_cached(tmp_path, monkeypatch):
    calls = []
    import gelphase.patterns.selection as selection
    from gelphase.reproduce.driver import _pattern_data

    real = selection.pattern_selection_data

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(selection, "pattern_selection_data", counting)
    path = tmp_path / "p.nc"
    a = _pattern_data(TINY, "A", path, log=lambda s: None)
    b = _pattern_data(TINY, "A", path, log=lambda s: None)
    assert len(calls) == 1
    np.testing.assert_allclose(a["band_lower"], b["band_lower"])


def test_cli_estimate_only(tmp_path, capsys):
    from gelphase.cli import main

    assert main(["reproduce", "--scale", "paper", "--estimate", "-o", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert "fig8_coarsening" in out and "total:" in out
    assert not (tmp_path / "p" / "data" / "paper" / "fig8_coarsening").exists()
    assert main(["reproduce", "--figures", "1,2", "-o", str(tmp_path / "q")]) == 2
