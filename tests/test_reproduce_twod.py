"""The 2D part of gelphase reproduce (figure 11): sweep, cost, figure and report section."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

from gelphase import reproduce as rp
from gelphase.reproduce.cost import (TWOD_G_EXPONENT, TWOD_QUIET_FRACTION, TWOD_SECONDS,
                                     TWOD_SEPARATION, estimate_cost, run_cost_2d)
from gelphase.reproduce.running import load_runs
from gelphase.twod import analysis as an
from gelphase.twod import stability as st2
from gelphase.twod.grid import grid_scale_fraction

from test_reproduce import TINY

TINY_2D = dataclasses.replace(TINY, twod_phi_mean=(0.4, 0.5), figures=(11,))


def test_each_scale_with_a_2d_part_has_its_2d_sweep():
    for name in ("demo", "medium", "paper"):
        scale = rp.SCALES[name]
        spec = rp.sweep_specs(scale)["fig11_twod"]
        assert spec.dims == 2
        assert spec.grid.L == (scale.twod_L, scale.twod_L)
        assert [float(v) for v in spec.axes["phi_mean"]] == list(scale.twod_phi_mean)
        assert [float(v) for v in spec.axes["G=K"]] == list(scale.twod_G)
        assert spec.time.t_end == scale.twod_t_end
        assert spec.time.per_decade == scale.twod_per_decade
        assert (spec.grid.scheme or "spectral") == scale.twod_scheme
        assert spec.grid.linear_solver == (scale.twod_linear_solver if scale.twod_scheme == "local" else None)
        assert spec.n_runs == (len(scale.twod_phi_mean) * len(scale.twod_G) * len(scale.twod_ell)
                               * scale.twod_realisations)
    assert "fig11_twod" not in rp.sweep_specs(rp.SCALES["paper-slice"])
    # the paper scale's 2D part is the map to rest of examples/twod_morphology_local.toml
    import tomllib
    from pathlib import Path

    example = tomllib.loads((Path(__file__).parents[1] / "examples" / "twod_morphology_local.toml").read_text())
    spec = rp.sweep_specs(rp.SCALES["paper"])["fig11_twod"]
    assert spec.grid.scheme == example["grid"]["scheme"] == "local"
    assert spec.grid.linear_solver == example["grid"]["linear_solver"]
    assert spec.time.t_end == example["time"]["t_end"] and spec.time.per_decade == example["time"]["per_decade"]
    assert (spec.solver.rtol, spec.solver.atol) == (example["solver"]["rtol"], example["solver"]["atol"])
    assert [float(v) for v in spec.axes["phi_mean"]] == example["axes"]["phi_mean"]
    assert [float(v) for v in spec.axes["G=K"]] == example["axes"]["G=K"]
    assert [float(v) for v in spec.axes["ell"]] == example["axes"]["ell"]
    assert spec.grid.L == tuple(example["grid"]["L"]) and spec.grid.dx == example["grid"]["dx"]
    assert rp.sweeps_for([11]) == ["fig8_coarsening", "fig11_twod"]


def test_2d_cost_model_scales_with_points_time_and_stiffness():
    base = {"G": 0.05}
    assert run_cost_2d(base, (16.0, 16.0), 0.5, 300.0) == pytest.approx(TWOD_SECONDS)
    assert run_cost_2d(base, (32.0, 16.0), 0.5, 300.0) == pytest.approx(2 * TWOD_SECONDS)
    assert run_cost_2d(base, (16.0, 16.0), (0.25, 0.5), 600.0) == pytest.approx(4 * TWOD_SECONDS)
    assert run_cost_2d({"G": 1e-3}, (16.0, 16.0), 0.5, 300.0) == pytest.approx(
        TWOD_SECONDS * 50 ** TWOD_G_EXPONENT)
    # a point that does not separate by t_end (stable, or s_max t_end < 7) costs little
    unstable = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)
    assert run_cost_2d(unstable, (16.0, 16.0), 0.5, 300.0) == pytest.approx(TWOD_SECONDS)
    for quiet in (dict(unstable, phi_mean=0.2), dict(unstable, G=1.0, K=1.0)):
        assert _fastest_growth(quiet["phi_mean"], quiet["G"]) * 300.0 < TWOD_SEPARATION
        assert run_cost_2d(quiet, (16.0, 16.0), 0.5, 300.0) == pytest.approx(
            TWOD_QUIET_FRACTION * run_cost_2d({"G": quiet["G"]}, (16.0, 16.0), 0.5, 300.0))
    spec = rp.sweep_specs(rp.SCALES["medium"])["fig11_twod"]
    est = estimate_cost({"fig11_twod": spec})
    expected = sum(run_cost_2d(task.parameters, spec.grid.L, spec.grid.dx, spec.time.t_end)
                   for task in spec.tasks("."))
    assert est.core_seconds["fig11_twod"] == pytest.approx(expected)
    assert est.pending["fig11_twod"] == est.runs["fig11_twod"] == 30


def test_2d_cost_model_of_the_local_scheme():
    """The local scheme's runs: TWOD_LOCAL_SECONDS for a separating 32 x 32 run to t = 1e5 at
    G = 0.05, growing as points**1.3 and log(t_end / 10); cheaper at ell = 0, dearer with SuperLU
    and softer networks, a small fraction for a run that does not separate."""
    from gelphase.reproduce.cost import (TWOD_LOCAL_ELL0_FRACTION, TWOD_LOCAL_G_EXPONENT,
                                         TWOD_LOCAL_POINTS_EXPONENT, TWOD_LOCAL_QUIET_FRACTION,
                                         TWOD_LOCAL_SECONDS, TWOD_LOCAL_SUPERLU_FACTOR)

    def local(params, L=(16.0, 16.0), t_end=1e5, solver="pardiso"):
        return run_cost_2d(params, L, 0.5, t_end, "local", solver)

    base = {"G": 0.05}
    assert local(base) == pytest.approx(TWOD_LOCAL_SECONDS)
    assert local(base, L=(32.0, 32.0)) == pytest.approx(TWOD_LOCAL_SECONDS * 4 ** TWOD_LOCAL_POINTS_EXPONENT)
    assert local(base, t_end=1e3) == pytest.approx(TWOD_LOCAL_SECONDS * 2 / 4)
    assert local({"G": 1e-3}) == pytest.approx(TWOD_LOCAL_SECONDS * 50 ** TWOD_LOCAL_G_EXPONENT)
    assert local({"G": 0.05, "ell": 0.0}) == pytest.approx(TWOD_LOCAL_ELL0_FRACTION * TWOD_LOCAL_SECONDS)
    assert local(base, solver="superlu") == pytest.approx(TWOD_LOCAL_SUPERLU_FACTOR * TWOD_LOCAL_SECONDS)
    quiet = dict(phi_mean=0.2, chi=3.0, G=0.05, K=0.05, ell=2.0)
    assert local(quiet) == pytest.approx(TWOD_LOCAL_QUIET_FRACTION * TWOD_LOCAL_SECONDS)
    # the paper scale's 2D sweep is estimated with it
    spec = rp.sweep_specs(rp.SCALES["paper"])["fig11_twod"]
    est = estimate_cost({"fig11_twod": spec})
    expected = sum(local(task.parameters) for task in spec.tasks("."))
    assert est.core_seconds["fig11_twod"] == pytest.approx(expected)


def test_reproduce_refuses_a_2d_sweep_whose_sparse_lu_is_missing(tmp_path, monkeypatch):
    """Without pypardiso the paper scale's local 2D sweep is refused before any run, naming
    the scale, the sweep and the package; the cost estimate still works."""
    import sys

    monkeypatch.setitem(sys.modules, "pypardiso", None)  # import fails
    scale = dataclasses.replace(TINY_2D, twod_scheme="local", twod_linear_solver="pardiso")
    est = rp.reproduce(tmp_path / "out", scale, serial=True, progress=False, log=lambda m: None,
                       estimate_only=True)["estimate"]
    assert est.pending["fig11_twod"] == len(scale.twod_phi_mean) * len(scale.twod_G)
    from gelphase.parameters import ParameterError

    with pytest.raises(ParameterError) as err:
        rp.reproduce(tmp_path / "out", scale, serial=True, progress=False, log=lambda m: None)
    assert str(err.value).startswith(
        "scale 'tiny', sweep fig11_twod: linear_solver = 'pardiso' needs the optional package "
        "pypardiso (MKL PARDISO): pip install 'gelphase[pardiso]'")
    assert not (tmp_path / "out" / "data" / "tiny" / "fig11_twod").exists()


def _fastest_growth(phi_mean, G):
    """Largest growth rate over a fine grid of wavenumbers (isotropic base: any direction)."""
    K = np.linspace(1e-3, 4.0, 4001)
    p = dict(phi_mean=phi_mean, chi=3.0, G=G, K=G, ell=2.0, stress="variational")
    return float(np.max(st2.growth_rate_wavevector(K, 0 * K, p, base="isotropic")))


def test_2d_part_of_reproduce_end_to_end(tmp_path):
    out = tmp_path / "out"
    result = rp.reproduce(out, TINY_2D, serial=True, progress=False, log=lambda m: None)
    assert result["figures"] == ["fig11_two_dimensions"]
    for ext in ("png", "pdf"):
        assert (out / f"fig11_two_dimensions.{ext}").stat().st_size > 1000
    md = (out / "report.md").read_text()
    section = md.split("## Two dimensions: morphology and pattern length (beyond the paper)")[1]
    section = section.split("\n## ")[0]
    rows = [line for line in section.splitlines() if re.match(r"^\| 2 \| 0\.[45] \|", line)]
    assert len(rows) == len(TINY_2D.twod_phi_mean) * len(TINY_2D.twod_G)
    # each row's morphology is the classification of its run's last field, recomputed here
    runs = load_runs(out / "data" / "tiny" / "fig11_twod")
    assert len(runs) == len(rows)
    unstable = 0
    for coords, ds in runs:
        phi = ds["phi"].isel(time=-1).values
        kind = an.classify(phi, an.grid_spacings(ds), stretches=an.mean_stretches(ds)).kind
        row = next(r for r in rows if r.startswith(f"| 2 | {coords['phi_mean']:g} | {coords['G']:g} |"))
        assert row.split("|")[4].strip().startswith(kind)
        s = _fastest_growth(coords["phi_mean"], coords["G"])
        unstable += s > 0
        assert float(row.split("|")[8]) == pytest.approx(s, rel=0.05)
        if kind == "uniform":  # no pattern length or arrest for a field without domains
            assert row.split("|")[6].strip() == "-" and row.split("|")[9].strip() == "-"
        # the grid-scale share of the swelling J = phi0 / phi at t_end, recomputed here
        assert row.split("|")[10].strip() == format(grid_scale_fraction(1.0 / phi), ".2g")
    assert f"the homogeneous state is unstable at {unstable} of {len(rows)} points" in section
    kinds = {r.split("|")[4].strip() for r in rows}
    assert "uniform" in kinds and kinds - {"uniform"}  # the stiff point stays uniform, a soft one separates
    assert f"All {len(rows)} runs reached t_end." in section
    shares = [float(r.split("|")[10]) for r in rows if not r.split("|")[4].strip().startswith("uniform")]
    assert f"is {min(shares):.2g} to {max(shares):.2g} at t_end over the separated points" in section
    assert ("the reference grid does not resolve the pattern" in section) == (max(shares) > 0.01)
    # a failed run is named with its point
    from gelphase.reproduce import load_collated
    from gelphase.reproduce.twod import twod_section

    collated = load_collated(out / "data" / "tiny" / "fig11_twod")
    status = collated["status"].values.copy()
    status.flat[0] = 2
    collated["status"] = (collated["status"].dims, status)
    first = {d: float(collated[d].values[0]) for d in ("ell", "phi_mean", "G")}
    text = " ".join(twod_section(collated).paragraphs)
    assert (f"1 of {status.size} runs stopped before t_end and are left out of the statistics: "
            f"ell = {first['ell']:g}, phi_mean = {first['phi_mean']:g}, G = {first['G']:g} (1).") in text


def test_2d_section_states_arrest_and_the_1d_length_from_the_data(tmp_path):
    """The arrest paragraph counts the separated points whose every realisation arrested, per
    ell; it says how many of them had coarsened to one domain of each phase (the cell's size),
    and compares the length of the others with the 1D L_patt of a collated 1D sweep at the
    same phi_mean, ell and G; with no arrested point it says so."""
    import xarray as xr

    from gelphase.reproduce import load_collated
    from gelphase.reproduce.twod import twod_section, twod_table

    out = tmp_path / "out"
    rp.reproduce(out, TINY_2D, serial=True, progress=False, log=lambda m: None)
    collated = load_collated(out / "data" / "tiny" / "fig11_twod")
    rows = twod_table(collated)
    separated = [r for r in rows if r["morphology"] not in ("uniform", "no data")]
    assert separated  # the tiny scale has a separating point
    collated["arrested_mean"] = xr.zeros_like(collated["arrested_mean"])
    text = " ".join(twod_section(collated).paragraphs)
    assert "Arrest: no separated point has arrested by t_end" in text
    # one separated point arrested, with three network-rich domains at t_end
    first = separated[0]
    idx = tuple(int(np.flatnonzero(np.isclose(collated[d].values, first[d]))[0])
                for d in ("ell", "phi_mean", "G"))

    def set_at(name, value, last_time=False):
        values = collated[name].values.copy()
        at = idx + ((-1,) if last_time else ())
        values[at] = value
        collated[name] = (collated[name].dims, values)

    set_at("arrested_mean", 1.0)
    set_at("network_domain_count_mean", 3.0, last_time=True)
    G = collated["G"].values
    one_d = xr.Dataset({"pattern_length_mean": (("G", "time"), np.full((G.size, 2), 2.0))},
                       coords={"G": G, "time": [1.0, 2.0]})
    one_d["pattern_length_mean"][:, -1] = 4.0  # the last time counts
    text = " ".join(twod_section(collated, one_d).paragraphs)
    assert (f"Arrest: 1 of {len(separated)} separated points arrested (the domain counts of both "
            f"phases of every realisation unchanged over the last decade before t_end, as for "
            f"figure 8): ell = 2: 1 of {len(separated)}.") in text
    assert "the size of the cell" not in text
    ratio = first["length"] / 4.0
    assert (f"The length of those arrested with several domains is {ratio:.2f} to {ratio:.2f} "
            f"times the 1D L_patt at the same parameters (1 point at phi_mean = "
            f"{first['phi_mean']:g}, ell = 2).") in text
    # a 1D sweep made at another phi_mean (a base value, not an axis) is not compared
    one_d.attrs["sweep"] = json.dumps({"parameters": {"phi_mean": first["phi_mean"] + 0.05, "ell": 2.0}})
    assert "times the 1D L_patt" not in " ".join(twod_section(collated, one_d).paragraphs)
    one_d.attrs["sweep"] = json.dumps({"parameters": {"phi_mean": first["phi_mean"], "ell": 2.0}})
    assert "times the 1D L_patt" in " ".join(twod_section(collated, one_d).paragraphs)
    # coarsened to one domain of each phase: the cell's arrest, not compared with 1D
    set_at("network_domain_count_mean", 1.0, last_time=True)
    set_at("domain_count_mean", 1.0, last_time=True)
    text = " ".join(twod_section(collated, one_d).paragraphs)
    assert ("1 of them had coarsened to one domain of each phase, the size of the cell: their "
            "arrest is the cell's, not the network's. None arrested with several domains.") in text
    assert "times the 1D L_patt" not in text
