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
    pattern_G=(0.1,), pattern_dx=1.0, pattern_n=4, window_local=40.0, window_nonlocal=40.0,
    twod_L=6.0, twod_t_end=60.0, twod_phi_mean=(0.5,), twod_G=(0.01, 0.3), twod_ell=(2.0,))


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
    soft, stiff = _series(100, 30), _series(60, 20)
    soft[:2] = 0  # no droplet before the onset: t = 10 for the soft network,
    stiff[:4] = 0  # t = 1e2 for the stiff one
    counts = [[soft] * 2, [stiff] * 2]
    # stiffer network: F changes later too
    F = np.stack([np.stack([-np.clip(np.log10(t) - s, 0, 1)] * 2) for s in (1.0, 2.0)])
    claim = rp.check_local_stiffness(_collated([0.0, 0.02], counts, free_energy=F))
    assert claim.verdict == rp.SUPPORTED
    assert claim.value == pytest.approx(20 / 30)
    assert "first droplet at t ~ 10" in claim.finding and "first droplet at t ~ 100" in claim.finding
    # more droplets for the stiffer network: the claim fails on the counts
    claim = rp.check_local_stiffness(_collated([0.0, 0.02], counts[::-1], free_energy=F))
    assert claim.verdict in (rp.PARTLY, rp.NOT_SUPPORTED)
    # the same onset for both: the claim is only partly supported
    claim = rp.check_local_stiffness(_collated([0.0, 0.02], [[soft] * 2, [soft * 0.6] * 2],
                                               free_energy=F))
    assert claim.verdict == rp.PARTLY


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


# ----------------------------------------------------------------------------- deciding numbers
def test_report_names_each_deciding_number(tmp_path):
    import html

    falling = [[_series(100, 20), _series(110, 22)], [_series(80, 15), _series(90, 18)]]
    arrested = [[[_series(100, 40, arrest_at=4)] * 2 for _ in range(3)]]
    claims = rp.evaluate_claims({"fig4_counts": _collated([0.0, 0.01], falling),
                                 "fig8_coarsening": _collated([1e-3, 0.01, 0.1], arrested, chi=[3.0])})
    numbered = [c for c in claims if np.isfinite(c.value)]
    assert {c.key for c in numbered} >= {"local_coarsening", "local_stiffness", "nonlocal_arrest",
                                         "lpatt_stiffness", "kstar_patterned_A"}
    assert all(c.quantity and c.meaning for c in numbered)
    by_key = {c.key: c for c in claims}
    kstar = by_key["kstar_patterned_A"]
    assert kstar.deciding_number() == f"k*_min = {kstar.value:.3g}"
    drop = by_key["local_coarsening"]
    assert drop.unit == "%" and drop.deciding_number() == f"count drop = {100 * drop.value:.3g} %"
    arrest = by_key["nonlocal_arrest"]
    assert arrest.deciding_number().startswith("t_arrest = ") and "G = K = 0.01" in arrest.meaning
    assert by_key["domain_size"].deciding_number() == "-"  # not computed: no number

    md, htm = rp.write_report(tmp_path, claims)
    text, page = md.read_text(), htm.read_text()
    assert "| # | claim | verdict | deciding number | what it is |" in text
    for i, c in enumerate(claims, 1):
        row = next(line for line in text.splitlines() if line.startswith(f"| {i} |"))
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        if np.isfinite(c.value):
            assert cells[3] == f"`{c.deciding_number()}`" and cells[4] == c.meaning
            assert (f"<td>{html.escape(c.deciding_number())}</td>"
                    f"<td>{html.escape(c.meaning)}</td>") in page
        else:
            assert cells[3] == "-"
    assert "<th>deciding number</th><th>what it is</th>" in page
    assert f"*Deciding number:* `{arrest.deciding_number()}` ({arrest.meaning})" in text


# ----------------------------------------------------------------------------- linear stability mask
def _sweep_attrs(ds, parameters, axes):
    import json

    ds.attrs["sweep"] = json.dumps({"parameters": parameters, "axes": axes,
                                    "grid": {"L": 1000.0, "dx": 0.5}})
    return ds


def test_linearly_unstable_uses_the_full_parameters_of_the_sweep():
    from gelphase import stability as st
    from gelphase.figures import paper as pf
    from gelphase.parameters import Parameters

    def unstable(**kw):
        return float(st.most_unstable_wavenumber(Parameters(**kw))[1]) > 0

    G = [1e-3, 1e-2, 0.1]
    counts = [[np.full(5, 50.0)] * 2 for _ in G]
    # a sweep over G alone, with a stiff bulk modulus K = 1 from the base parameters
    ds = _sweep_attrs(_collated(G, counts), {"phi_mean": 0.4, "chi": 2.5, "ell": 2.0, "K": 1.0},
                      {"G": G})
    expected = [unstable(phi_mean=0.4, chi=2.5, ell=2.0, G=g, K=1.0) for g in G]
    assert expected == [False] * 3
    assert list(rp.linearly_unstable(ds, "A")) == expected
    # with K = G instead (what phi_mean, chi, ell and G alone would give) all of them grow
    assert all(unstable(phi_mean=0.4, chi=2.5, ell=2.0, G=g, K=g) for g in G)
    # so no point has a pattern: L_patt is masked in the claim and in the figure's table
    assert rp.check_lpatt_stiffness(ds).verdict == rp.INCONCLUSIVE
    assert np.isnan(pf.lpatt_table(ds)["L_patt_mean"]).all()

    # a tied axis "G=K" (K a coordinate along G) with chi and flux selected, phi0 and the stress
    # law from the base: at G = K = 0.1, phi0 = 0.6 only the variational stress is unstable,
    # and with phi0 = 1 both are
    verdicts = {}
    for stress in ("paper", "variational"):
        ds = _collated([0.1], [[np.full(5, 50.0)] * 2]).assign_coords(K=("G", [0.1]), chi=2.5,
                                                                     flux="A")
        ds = _sweep_attrs(ds, {"phi_mean": 0.4, "ell": 2.0, "phi0": 0.6, "stress": stress},
                          {"flux": ["A", "B"], "chi": [2.5], "G=K": [0.1]})
        (p,) = rp.point_parameters(ds)
        assert p == Parameters(phi_mean=0.4, chi=2.5, G=0.1, K=0.1, ell=2.0, phi0=0.6, flux="A",
                               stress=stress)
        verdicts[stress] = bool(rp.linearly_unstable(ds)[0])
        assert verdicts[stress] == unstable(**p.to_dict())
        assert unstable(**p.replace(phi0=1.0).to_dict())
        assert bool(rp.linearly_unstable(ds, "B")[0]) == unstable(**p.replace(flux="B").to_dict())
    assert verdicts == {"paper": False, "variational": True}
    # without any description of the model nothing is masked
    assert rp.linearly_unstable(_collated(G, counts)).all()


# ----------------------------------------------------------------------------- scales and sweeps
@pytest.mark.parametrize("name", ["demo", "medium", "paper"])
def test_each_scale_has_the_sweeps_its_figures_and_claims_need(name):
    from gelphase.ensembles import point_id

    scale = rp.SCALES[name]
    specs = rp.sweep_specs(scale, flux=("A", "B"))
    assert set(rp.sweeps_for(rp.ALL_FIGURES)) == set(specs)
    assert set().union(*rp.FIGURE_SWEEPS.values()) == set(specs)
    assert rp.sweeps_for([2, 3, 5]) == []  # linear stability only: nothing to simulate
    assert "fig8_coarsening" in rp.sweeps_for([9])  # the simulated L_patt of figure 9

    def values(spec, axis):
        return [float(v) for v in spec.axes[axis]]

    kym = specs["fig4_kymographs"]
    assert kym.axes["flux"] == ["A", "B"] and kym.time.field_times == "all"
    assert any(np.isclose(g, 0.035) for g in values(kym, "G=K"))  # the stiff case of check_flux_forms
    counts = specs["fig4_counts"]
    assert counts.parameters["ell"] == 0.0 and len(values(counts, "G=K")) >= 2
    assert counts.realisations >= 2
    ells = values(specs["fig6_profiles"], "ell")
    assert 0.0 in ells and max(ells) > 0.0
    assert specs["fig7_kymographs"].time.field_times == "all"
    fig8 = specs["fig8_coarsening"]
    chis = values(fig8, "chi")
    assert 3.0 in chis and len(chis) >= 2 and fig8.realisations >= 2
    assert 0.01 in values(fig8, "G=K")  # the reference modulus of check_nonlocal_arrest
    # the checks repeat points of figure 8 (same point ids) at 2L or dx/2, to the same end time
    fig8_points = {p.id for p in fig8.points()}
    for check in ("check_domain_size", "check_resolution"):
        points = {p.id for p in specs[check].points()}
        assert points and points <= fig8_points, check
        assert specs[check].time.t_end == fig8.time.t_end
        assert np.array_equal(specs[check].output_times(), fig8.output_times())
    assert specs["check_domain_size"].grid.L == 2 * fig8.grid.L
    assert specs["check_resolution"].grid.dx == fig8.grid.dx / 2
    assert specs["check_resolution"].grid.L == fig8.grid.L
    for spec in specs.values():
        assert all(point_id(p.parameters) == p.id for p in spec.points())
    assert scale.window_local <= scale.L_local and scale.window_nonlocal <= scale.L_nonlocal


@pytest.mark.parametrize("name", [
    "demo", "medium",
    pytest.param("paper", marks=pytest.mark.xfail(
        strict=True, reason="the paper scale's pattern_G (15 log-spaced moduli) shares only its "
        "end points with G_coarsening, so check_pattern_selection compares two moduli"))])
def test_pattern_moduli_are_simulated_moduli(name):
    scale = rp.SCALES[name]
    simulated = np.asarray(scale.G_coarsening)
    assert all(np.isclose(simulated, g, rtol=1e-6).any() for g in scale.pattern_G)


# ----------------------------------------------------------------------------- cost model
def _with(spec, **changes):
    from gelphase.ensembles import parse_sweep

    data = spec.model_dump(mode="json")
    for path, value in changes.items():
        table, key = path.split("__")
        data[table][key] = value
    return parse_sweep(data)


def test_cost_is_linear_in_runs_and_domain_and_grows_with_resolution_and_time():
    spec = rp.sweep_specs(rp.SCALES["demo"])["fig8_coarsening"]

    def cost(s):
        est = rp.estimate_cost({"s": s})
        return est.core_seconds["s"], est.disk_bytes["s"]

    base_time, base_disk = cost(spec)
    assert base_time > 0 and base_disk > 0
    more = _with(spec, sweep__realisations=2 * spec.realisations)
    assert cost(more) == pytest.approx((2 * base_time, 2 * base_disk), rel=1e-12)
    longer = _with(spec, grid__L=2 * spec.grid.L)
    assert cost(longer)[0] == pytest.approx(2 * base_time, rel=1e-12)
    assert 1.5 * base_disk < cost(longer)[1] <= 2 * base_disk  # fields ~ L, plus the series
    assert cost(_with(spec, grid__dx=spec.grid.dx / 2))[0] > 2 * base_time  # twice the points, smaller steps
    assert cost(_with(spec, time__t_end=10 * spec.time.t_end))[0] > base_time
    est = rp.estimate_cost({"a": spec, "b": more})
    assert est.total_core_seconds == pytest.approx(3 * base_time)
    assert est.wall_seconds(3) == pytest.approx(base_time)


def test_cost_grows_from_demo_to_medium_to_paper():
    est = [rp.estimate_cost(rp.sweep_specs(rp.SCALES[name])) for name in ("demo", "medium", "paper")]
    seconds = [e.total_core_seconds for e in est]
    disk = [sum(e.disk_bytes.values()) for e in est]
    runs = [sum(e.runs.values()) for e in est]
    assert seconds[0] < seconds[1] < seconds[2]
    assert disk[0] < disk[1] < disk[2]
    assert runs[0] < runs[1] < runs[2]
    assert "total:" in rp.format_estimate(est[0], 2)


def test_cost_model_against_a_measured_sweep(tmp_path):
    """The estimate of a small sweep agrees with its measured integration time within a factor
    of 5, and once its runs are on disk nothing is left to estimate."""
    from gelphase.ensembles import collate, parse_sweep, run_sweep

    spec = parse_sweep({
        "sweep": {"name": "s", "realisations": 2, "seed": 7},
        "parameters": {"phi_mean": 0.4, "chi": 3.0, "ell": 2.0},
        "axes": {"G=K": [0.01]},
        "grid": {"L": 400.0, "dx": 0.5},
        "time": {"t_end": 1e4, "per_decade": 2},
    })
    predicted = rp.estimate_cost({"s": spec}, tmp_path)
    assert predicted.pending["s"] == 2
    status = run_sweep(spec, tmp_path / "s", serial=True, progress=False)
    assert status.complete == 2
    measured = float(collate(tmp_path / "s", write=False)["wall_time"].sum())
    assert 0.2 < measured / predicted.core_seconds["s"] < 5.0
    after = rp.estimate_cost({"s": spec}, tmp_path)
    assert after.pending["s"] == 0 and after.core_seconds["s"] == 0.0 and after.runs["s"] == 2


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


def test_run_sweeps_reports_failed_runs(tmp_path, monkeypatch):
    """A sweep with failed runs is logged with the runs' messages (and does not crash)."""
    from types import SimpleNamespace

    from gelphase.reproduce import running

    class Status:
        failed = 1

        def failed_runs(self):
            return {"p0/r000": "integration failed at t = 3: step size too small"}

    monkeypatch.setattr(running, "estimate_cost",
                        lambda specs, d: SimpleNamespace(pending={"s": 1}, runs={"s": 1}))
    monkeypatch.setattr(running.ensembles, "run_sweep", lambda *a, **k: Status())
    monkeypatch.setattr(running.ensembles, "collate", lambda *a, **k: "collated")
    lines = []
    out = running.run_sweeps({"s": object()}, tmp_path, serial=True, log=lines.append)
    assert out == {"s": "collated"}
    assert lines[-1] == ("s: 1 run(s) failed: p0/r000: integration failed at t = 3: "
                         "step size too small")


def test_droplet_onset_time():
    from gelphase.reproduce import droplet_onset_time

    times = np.array([0.0, 1.0, 10.0, 100.0, 1000.0])
    counts = np.array([[0, 0, 0, 5, 3], [0, 0, 0, 0, 0], [0, 2, 4, 4, 4], [0, 0, np.nan, 1, 1]])
    assert list(droplet_onset_time(times, counts)) == [100.0, np.inf, 1.0, 100.0]


# ----------------------------------------------------------------------------- paper slice
PAPER_MODULI = (1e-4, 3e-4, 1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3)


def test_every_reproduction_sweep_fast_forwards_arrested_runs():
    """Every 1D sweep of a reproduction fast-forwards; 2D runs have no fast-forward."""
    for name in rp.SCALES:
        for sweep, spec in rp.sweep_specs(rp.SCALES[name], flux=("A", "B")).items():
            if spec.dims == 2:
                assert spec.solver.fast_forward is False, (name, sweep)
                continue
            assert spec.solver.fast_forward is True, (name, sweep)
            assert spec.tasks(".")[0].simulation["fast_forward"] is True


def test_paper_slice_is_figure_8_at_chi_3_at_paper_size_with_the_paper_runs():
    """24 runs: the eight moduli at chi = 3, L = 2e4, dx = 0.5, t_end = 1e8, realisations 0-2
    of the paper scale's own runs (same points, same seeds)."""
    scale, paper = rp.SCALES["paper-slice"], rp.SCALES["paper"]
    specs = rp.sweep_specs(scale, flux=("A",))
    assert list(specs) == ["fig8_coarsening"] == rp.sweeps_for(scale.figures, scale)
    assert rp.sweeps_for([8]) != rp.sweeps_for([8], scale)  # the checks are left out
    spec = specs["fig8_coarsening"]
    assert (spec.grid.L, spec.grid.dx, spec.time.t_end) == (2e4, 0.5, 1e8)
    assert spec.axes["chi"] == [3.0] and spec.parameters["ell"] == 2.0
    np.testing.assert_allclose(spec.axes["G=K"], PAPER_MODULI, rtol=0)
    assert spec.realisations == 3 and spec.n_runs == 24
    full = rp.sweep_specs(paper, flux=("A",))["fig8_coarsening"]
    np.testing.assert_array_equal(spec.output_times(), full.output_times())
    paper_seeds = {(t.point_id, t.realisation): t.seed for t in full.tasks(".")}
    assert all(paper_seeds[(t.point_id, t.realisation)] == t.seed for t in spec.tasks("."))


def test_paper_slice_estimate_is_the_sum_of_its_runs_and_runs_nothing(tmp_path, capsys):
    from gelphase.cli import main
    from gelphase.parameters import ParameterError

    scale = rp.SCALES["paper-slice"]
    spec = rp.sweep_specs(scale)["fig8_coarsening"]
    per_run = [rp.run_cost(t.parameters, 2e4, 0.5, 1e8) for t in spec.tasks(".")]
    result = rp.reproduce(tmp_path / "out", "paper-slice", estimate_only=True, workers=2,
                          log=lambda m: None)
    est = result["estimate"]
    assert est.runs == est.pending == {"fig8_coarsening": 24}
    assert est.total_core_seconds == pytest.approx(sum(per_run), rel=1e-12)
    assert est.wall_seconds(2) == pytest.approx(sum(per_run) / 2, rel=1e-12)
    # the soft networks cost more per run than the stiff ones; G = K = 0.01 costs P1_SECONDS
    by_G = {t.parameters["G"]: c for t, c in zip(spec.tasks("."), per_run)}
    assert by_G[1e-4] > by_G[1e-3] > by_G[0.01] > by_G[0.1] > by_G[0.3]
    assert by_G[0.01] == pytest.approx(rp.P1_SECONDS, rel=0.02)
    assert by_G[1e-4] / by_G[0.01] == pytest.approx(100 ** rp.G_EXPONENT, rel=1e-12)
    # the paper scale's figure 8 at chi = 3 costs 100 / 3 times as much
    paper = rp.sweep_specs(rp.SCALES["paper"])["fig8_coarsening"]
    at_chi3 = sum(rp.run_cost(t.parameters, 2e4, 0.5, 1e8) for t in paper.tasks(".")
                  if t.parameters["chi"] == 3.0)
    assert at_chi3 == pytest.approx(100 / 3 * est.total_core_seconds, rel=1e-12)
    assert not (tmp_path / "out" / "data" / "paper-slice" / "fig8_coarsening").exists()
    # only figure 8
    with pytest.raises(ParameterError, match=r"figures \[4\]: choose among 8 .*paper-slice"):
        rp.reproduce(tmp_path / "out", "paper-slice", figures=[4, 8], estimate_only=True,
                     log=lambda m: None)
    assert main(["reproduce", "--scale", "paper-slice", "--estimate", "--workers", "2",
                 "-o", str(tmp_path / "cli")]) == 0
    out = capsys.readouterr().out
    assert "scale 'paper-slice': figure 8 only" in out
    assert "total: 24 runs to do" in out and "on 2 worker(s)" in out
    assert main(["reproduce", "--scale", "paper-slice", "--figures", "9", "--estimate",
                 "-o", str(tmp_path / "cli")]) == 2


def test_a_slice_of_figure_8_reports_lpatt_arrest_and_cost_against_the_smaller_scales(tmp_path):
    """A scale limited to figure 8 gets a report section: L_patt per modulus at t_end (and at
    earlier decades), the runs arrested and fast-forwarded, the cost; another scale's figure 8
    sweep in the same directory becomes a column, and the exponents are compared."""
    import shutil

    sl = dataclasses.replace(TINY, name="tinyslice", G_coarsening=(0.01, 0.03, 0.1),
                             figures=(8,), sweeps=("fig8_coarsening",))
    out = tmp_path / "out"
    first = rp.reproduce(out, sl, serial=True, progress=False, log=lambda m: None)
    assert first["estimate"].runs == {"fig8_coarsening": 6}
    assert sorted(p.name for p in (out / "data" / "tinyslice").iterdir()) == ["fig8_coarsening"]
    assert first["figures"] == ["fig8_nonlocal_coarsening_A"]
    assert all(c.verdict != rp.NOT_COMPUTED for c in first["claims"])
    text = (out / "report.md").read_text()
    assert "## Slice of figure 8 at L = 50 (chi = 3, flux A)" in text
    assert "No smaller scale's figure 8 sweep was found" in text
    assert "of 6 runs" in text and "Cost of the 6 complete runs" in text and "measured / estimated" in text
    table = [line for line in text.splitlines() if line.startswith("| 0.0") or line.startswith("| 0.1")]
    assert len(table) == 3 and all(line.count("/2 |") == 2 for line in table)
    # another scale's sweep in the same directory: a column and the exponents compared
    shutil.copytree(out / "data" / "tinyslice", out / "data" / "demo")
    rp.reproduce(out, sl, serial=True, progress=False, log=lambda m: None)
    text = (out / "report.md").read_text()
    assert "| demo (L = 50, t = 300) |" in text
    assert "domain size at t = 300 (L = 50 -> 50): the exponent agrees within 2 standard errors" in text
    assert "(difference +0.000" in text
    assert (out / "report.html").read_text().count("Slice of figure 8") == 1
