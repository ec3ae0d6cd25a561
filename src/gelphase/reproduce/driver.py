"""The reproduction driver: :func:`reproduce` runs what the figures need (cached), computes the
pattern-selection data (cached as ``DIR/fig9_pattern_selection_<flux>.nc``), draws the figures
from the saved data and writes the report.
"""

from __future__ import annotations

import json
import os
import time as _time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..ensembles.execute import _available_cores
from ..parameters import ParameterError
from .claim import NOT_COMPUTED
from .claims import evaluate_claims
from .cost import estimate_cost, format_estimate
from .report import write_report
from .running import load_runs, run_sweeps
from .scales import SCALES, Scale
from .sweeps import ALL_FIGURES, sweep_specs, sweeps_for

__all__ = ["reproduce"]


def _pattern_data(scale: Scale, flux: str, path: Path, log: Callable[[str], None]) -> xr.Dataset:
    """Pattern-selection data (cached in ``path``; recomputed only if the settings differ)."""
    from ..patterns.selection import PAPER_BASE, pattern_selection_data

    settings = json.dumps({"G": list(scale.pattern_G), "dx": scale.pattern_dx, "n": scale.pattern_n,
                           "flux": flux}, sort_keys=True)
    if path.exists():
        with xr.open_dataset(path, engine="h5netcdf") as cached:
            if cached.attrs.get("reproduce_settings") == settings:
                return cached.load()
    log(f"pattern selection (flux {flux}): {len(scale.pattern_G)} moduli at dx = {scale.pattern_dx:g}")
    data = pattern_selection_data(
        PAPER_BASE.replace(flux=flux), G=list(scale.pattern_G), dx=scale.pattern_dx,
        n=scale.pattern_n,
        progress=lambda g, row: log(f"  G = K = {g:g}: lambda_eq = {row['period_eq']:.3g}, "
                                    f"band [{row['band_lower']:.3g}, {row['band_upper']:.3g}]"))
    data.attrs["reproduce_settings"] = settings
    tmp = path.with_name(path.name + ".tmp")
    attrs = {k: (np.asarray(v) if isinstance(v, (list, tuple)) else v) for k, v in data.attrs.items()}
    data.attrs = attrs
    data.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, path)
    return data


def _save(fig, directory: Path, stem: str, log: Callable[[str], None]) -> str:
    for ext in ("png", "pdf"):
        fig.savefig(directory / f"{stem}.{ext}", dpi=200)
    log(f"wrote {directory / stem}.png, .pdf")
    return stem


def reproduce(directory: str | os.PathLike, scale: Scale | str = "demo", *,
              figures: Sequence[int] | None = None, flux: Sequence[str] = ("A",),
              workers: int | None = None, scheduler: str | None = None, serial: bool = False,
              progress: bool | None = None, estimate_only: bool = False,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run what the figures need (cached), write the figures and the report.

    Parameters
    ----------
    directory : path
        Output directory: figures ``figN_*.png/.pdf``, ``report.md``, ``report.html``, and the
        sweeps under ``data/<scale>/``.
    scale : Scale or {"demo", "medium", "paper", "paper-slice"}
    figures : sequence of int, optional
        Figure numbers (2-11; default: all those the scale draws, ``Scale.figures``).
    flux : sequence of {"A", "B"}
        Flux forms (figures are written for each).
    workers, scheduler, serial, progress
        Execution: local Dask workers, a Dask scheduler address, no Dask at all, progress bars.
    estimate_only : bool
        Print the cost estimate and stop.
    log : callable
        Where messages go.

    Returns
    -------
    dict
        ``figures`` (stems written), ``claims``, ``report`` (paths), ``estimate``, ``seconds``.
    """
    import matplotlib

    matplotlib.use("Agg")
    from ..figures import paper as pf
    from ..figures import stability as sf

    start = _time.perf_counter()
    if isinstance(scale, str):
        if scale not in SCALES:
            raise ParameterError(f"scale = {scale!r}: choose one of {', '.join(SCALES)}")
        scale = SCALES[scale]
    allowed = scale.figures or ALL_FIGURES
    figures = sorted({int(f) for f in (allowed if figures is None else figures)})
    bad = [f for f in figures if f not in allowed]
    if bad:
        where = f" (scale {scale.name!r} draws only these)" if scale.figures else ""
        raise ParameterError(f"figures {bad}: choose among {', '.join(map(str, allowed))}{where}")
    flux = [f for f in ("A", "B") if f in set(flux)]
    if not flux:
        raise ParameterError("flux: choose A, B or both")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    data_dir = out / "data" / scale.name
    all_specs = sweep_specs(scale, flux)
    specs = {name: all_specs[name] for name in sweeps_for(figures, scale)}
    n_workers = workers or (1 if serial else _available_cores())
    est = estimate_cost(specs, data_dir)
    log(scale.describe())
    log(format_estimate(est, n_workers))
    if estimate_only:
        return {"figures": [], "claims": [], "report": None, "estimate": est, "seconds": 0.0}
    _check_linear_solvers(specs, scale)
    collated = run_sweeps(specs, data_dir, workers=workers, scheduler=scheduler, serial=serial,
                          progress=progress, log=log)
    data: dict[str, Any] = dict(collated)
    written: list[str] = []

    # linear-stability figures
    for number, stem, func in ((2, "fig2_dispersion", sf.figure2_dispersion),
                               (3, "fig3_local_lsa", sf.figure3_local_lsa),
                               (5, "fig5_nonlocal_lsa", sf.figure5_nonlocal_lsa)):
        if number in figures:
            for f in ("A", "B"):
                written.append(_save(func(flux=f), out, f"{stem}_{f}", log))
    if 4 in figures:
        runs = load_runs(data_dir / "fig4_kymographs")
        data["fig4_kymographs_runs"] = runs
        for f in flux:
            fig = pf.figure4(runs, collated["fig4_counts"], flux=f,
                             window=(0.0, min(scale.window_local, scale.L_local)))
            written.append(_save(fig, out, f"fig4_local_coarsening_{f}", log))
    if 6 in figures:
        for f in flux:
            fig = pf.figure6(collated["fig6_profiles"], flux=f,
                             window=(0.0, min(scale.window_nonlocal, scale.L_nonlocal)))
            written.append(_save(fig, out, f"fig6_nonlocal_stress_{f}", log))
    if 7 in figures:
        runs7 = load_runs(data_dir / "fig7_kymographs")
        for f in flux:
            fig = pf.figure7(runs7, flux=f, window=(0.0, min(scale.window_nonlocal, scale.L_nonlocal)))
            written.append(_save(fig, out, f"fig7_nonlocal_dynamics_{f}", log))
    if 8 in figures:
        for f in flux:
            written.append(_save(pf.figure8(collated["fig8_coarsening"], flux=f), out,
                                 f"fig8_nonlocal_coarsening_{f}", log))
    if 9 in figures:
        from ..figures.patterns import pattern_selection_figure

        for f in flux:
            pdata = _pattern_data(scale, f, out / f"fig9_pattern_selection_{f}.nc", log)
            data[f"pattern_{f}"] = pdata
            fig = pattern_selection_figure(pdata, sweeps=pf.lpatt_table(collated["fig8_coarsening"], flux=f))
            written.append(_save(fig, out, f"fig9_pattern_selection_{f}", log))

    sections = []
    if 10 in figures:
        from ..figures.stiffening import figure10_stiffening
        from .stiffening import pattern_lengths, spinodal_shift, stiffening_bands, stiffening_section

        for f in flux:
            lengths = pattern_lengths(collated["fig8_coarsening"], collated["fig10_stiffening"], f)
            bands = stiffening_bands(scale, f, out, log)
            spin = spinodal_shift(scale.stiffening_Jm, f)
            stem = f"fig10_strain_stiffening_{f}"
            written.append(_save(figure10_stiffening(lengths, bands, spin, flux=f), out, stem, log))
            sections.append(stiffening_section(lengths, bands, spin, flux=f, figure=stem))

    if 11 in figures:
        from ..figures.two_dimensions import figure11_twod
        from .twod import twod_section

        runs11 = load_runs(data_dir / "fig11_twod")
        stem = "fig11_two_dimensions"
        written.append(_save(figure11_twod(collated["fig11_twod"], runs11,
                                           collated.get("fig8_coarsening")), out, stem, log))
        sections.append(twod_section(collated["fig11_twod"], collated.get("fig8_coarsening"), figure=stem))

    if scale.figures and 8 in figures:  # a slice of figure 8: L_patt against the smaller scales
        from .slice import other_scales, slice_section

        others = other_scales(out, tuple(n for n in ("demo", "medium") if n != scale.name))
        for f in flux:
            sections.append(slice_section(collated["fig8_coarsening"], others, flux=f,
                                          workers=n_workers))

    claims = evaluate_claims(data, flux=flux, scale=scale.name)
    if scale.figures:  # a limited scale: only the claims its data decide
        claims = [c for c in claims if c.verdict != NOT_COMPUTED]
    stats = _run_statistics(collated)
    md, htm = write_report(out, claims, scale=scale, figures=written, flux=flux, extra=stats,
                           sections=sections)
    seconds = _time.perf_counter() - start
    log(f"report: {md} and {htm}")
    log(f"figures: {out}/ ({len(written)} figures, {seconds:.0f} s)")
    return {"figures": written, "claims": claims, "report": (md, htm), "estimate": est,
            "seconds": seconds}


def _check_linear_solvers(specs: Mapping[str, Any], scale: Scale) -> None:
    """A ParameterError before any run if a 2D sweep needs a sparse LU that is not installed."""
    from ..twod.local.problem import check_linear_solver

    for name, spec in specs.items():
        if spec.grid.linear_solver is not None:  # a setting of 2D local-scheme sweeps only
            try:
                check_linear_solver(spec.grid.linear_solver)
            except ParameterError as exc:
                raise ParameterError(f"scale {scale.name!r}, sweep {name}: {exc}") from None


def _run_statistics(collated: Mapping[str, xr.Dataset]) -> str:
    lines = ["## Runs", "", "| sweep | runs complete | failed | integration time (s, sum) |",
             "|---|---|---|---|"]
    for name, ds in collated.items():
        wall = float(np.nansum(np.asarray(ds["wall_time"], float)))
        lines.append(f"| {name} | {ds.attrs.get('runs_complete', '?')} | "
                     f"{ds.attrs.get('runs_failed', '?')} | {wall:.0f} |")
    return "\n".join(lines)
