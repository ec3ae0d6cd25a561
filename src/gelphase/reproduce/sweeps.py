"""The sweeps each figure needs: :func:`sweep_specs`, :data:`FIGURE_SWEEPS`, :func:`sweeps_for`.

Each simulated figure is backed by one or more *sweeps* (:mod:`gelphase.ensembles`), stored
under ``DIR/data/<scale>/<sweep>``:

========================  =======================================================================
sweep                     content
========================  =======================================================================
``fig4_kymographs``       ell = 0, chi = 2.5: G = K = 0.01 and 0.035, flux forms A *and* B, one
                          run each, phi and sigma kept at every output time (figure 4A)
``fig4_counts``           ell = 0, chi = 2.5: G = K = 0, 0.01, 0.02, many realisations (4B)
``fig6_profiles``         G = K = 0.01, chi = 3: ell = 0, 1, 5, one run each (figure 6)
``fig7_kymographs``       ell = 2, chi = 3: several G = K, one run each, fields kept (figure 7)
``fig8_coarsening``       ell = 2: chi x G = K, many realisations (figure 8 A and B, figure 9)
``check_domain_size``     as fig8 at chi = 3 for two G = K, on the doubled domain 2L
``check_resolution``      as fig8 at chi = 3 for two G = K, at half the grid spacing
``fig10_stiffening``      as fig8 at chi = 3 for Gent networks: J_m x G = K, many realisations
                          (the strain-stiffening figure, beyond the paper)
``fig11_twod``            2D runs (square isotropic cell, chi = 3): ell x phi_mean x G = K
                          (the 2D morphology figure, beyond the paper)
========================  =======================================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .. import ensembles
from .scales import Scale

__all__ = ["ALL_FIGURES", "ROOT_SEED", "FAST_FORWARD", "FIGURE_SWEEPS", "sweep_specs", "sweeps_for"]


#: figure numbers that :func:`reproduce` can write
ALL_FIGURES: tuple[int, ...] = (2, 3, 4, 5, 6, 7, 8, 9, 10, 11)


#: root seed of every sweep's initial noise
ROOT_SEED = 2025


#: ``[solver] fast_forward`` of every sweep of a reproduction: arrested runs are fast-forwarded
#: (:mod:`gelphase.fastforward`), with the default options
FAST_FORWARD = True


def _spec(name: str, scale: Scale, parameters: dict[str, Any], axes: dict[str, list[Any]], *,
          realisations: int, L: float, dx: float | None = None,
          field_times: str | list[float] = ()) -> ensembles.SweepSpec:
    return ensembles.parse_sweep({
        "sweep": {"name": name, "realisations": realisations, "seed": ROOT_SEED},
        "parameters": {"phi_mean": 0.4, **parameters},
        "axes": axes,
        "grid": {"L": float(L), "dx": float(dx if dx is not None else scale.dx)},
        "time": {"t_end": float(scale.t_end), "per_decade": scale.per_decade,
                 "field_times": field_times if field_times == "all" else list(field_times)},
        "initial": {"noise": 1e-3},
        "solver": {"name": "bdf", "checkpoint_interval": 600.0, "fast_forward": FAST_FORWARD},
    }, source=name)


def _spec_2d(name: str, scale: Scale) -> ensembles.SweepSpec:
    """The 2D sweep of a scale: spinodal decomposition from noise in a square isotropic cell
    (the 2D model: stress "variational", flux "A"; ``examples/twod_morphology.toml``, or
    ``examples/twod_morphology_local.toml`` for a scale with the local scheme)."""
    grid: dict[str, Any] = {"L": [float(scale.twod_L)] * 2, "dx": float(scale.twod_dx),
                            "base": "isotropic"}
    if scale.twod_scheme != "spectral":
        grid["scheme"] = scale.twod_scheme
        if scale.twod_scheme == "local":
            grid["linear_solver"] = scale.twod_linear_solver
    return ensembles.parse_sweep({
        "sweep": {"name": name, "realisations": scale.twod_realisations, "seed": ROOT_SEED},
        "parameters": {"chi": 3.0, "stress": "variational"},
        "axes": {"ell": list(scale.twod_ell), "phi_mean": list(scale.twod_phi_mean),
                 "G=K": list(scale.twod_G)},
        "grid": grid,
        "time": {"t_end": float(scale.twod_t_end), "per_decade": int(scale.twod_per_decade)},
        "initial": {"noise": 1e-3},
        "solver": {"rtol": 1e-5, "atol": 1e-7, "checkpoint_interval": 600.0},
    }, source=name)


def sweep_specs(scale: Scale, flux: Sequence[str] = ("A",)) -> dict[str, ensembles.SweepSpec]:
    """Every sweep of a reproduction at ``scale``, by name (see the module docstring); only
    the scale's own sweeps if it limits them (``Scale.sweeps``).

    Parameters
    ----------
    scale : Scale
    flux : sequence of {"A", "B"}
        Flux forms simulated (an axis ``flux`` of every sweep). ``fig4_kymographs`` always holds
        both forms, since they disagree on the stiff network of figure 4A.
    """
    flux = [str(f) for f in flux]
    local = {"chi": 2.5, "ell": 0.0}
    nonlocal_ = {"chi": 3.0, "ell": 2.0}
    specs = {
        "fig4_kymographs": _spec(
            "fig4_kymographs", scale, local,
            {"flux": ["A", "B"], "G=K": list(scale.G_kymograph_local)},
            realisations=1, L=scale.L_local, field_times="all"),
        "fig4_counts": _spec(
            "fig4_counts", scale, local, {"flux": flux, "G=K": list(scale.G_counts)},
            realisations=scale.realisations, L=scale.L_local),
        "fig6_profiles": _spec(
            "fig6_profiles", scale, {"chi": 3.0, "G": 0.01, "K": 0.01},
            {"flux": flux, "ell": list(scale.ell_profiles)}, realisations=1, L=scale.L_nonlocal),
        "fig7_kymographs": _spec(
            "fig7_kymographs", scale, nonlocal_,
            {"flux": flux, "G=K": list(scale.G_kymograph_nonlocal)},
            realisations=1, L=scale.L_nonlocal, field_times="all"),
        "fig8_coarsening": _spec(
            "fig8_coarsening", scale, {"ell": 2.0},
            {"flux": flux, "chi": list(scale.chi_coarsening), "G=K": list(scale.G_coarsening)},
            realisations=scale.realisations, L=scale.L_nonlocal),
        "check_domain_size": _spec(
            "check_domain_size", scale, nonlocal_, {"flux": flux, "G=K": list(scale.G_checks)},
            realisations=scale.check_realisations, L=2 * scale.L_nonlocal),
        "check_resolution": _spec(
            "check_resolution", scale, nonlocal_, {"flux": flux, "G=K": list(scale.G_checks)},
            realisations=scale.check_realisations, L=scale.L_nonlocal, dx=scale.dx / 2),
        "fig10_stiffening": _spec(
            "fig10_stiffening", scale, {**nonlocal_, "rheology": "gent"},
            {"flux": flux, "Jm": list(scale.stiffening_Jm), "G=K": list(scale.stiffening_G)},
            realisations=scale.realisations, L=scale.L_nonlocal),
    }
    if scale.twod_L > 0:
        specs["fig11_twod"] = _spec_2d("fig11_twod", scale)
    if scale.sweeps:
        specs = {name: spec for name, spec in specs.items() if name in scale.sweeps}
    return specs


#: sweeps each figure needs (figure 8 also feeds the checks of the report)
FIGURE_SWEEPS: dict[int, tuple[str, ...]] = {
    2: (), 3: (), 5: (),
    4: ("fig4_kymographs", "fig4_counts"),
    6: ("fig6_profiles",),
    7: ("fig7_kymographs",),
    8: ("fig8_coarsening", "check_domain_size", "check_resolution"),
    9: ("fig8_coarsening",),
    10: ("fig8_coarsening", "fig10_stiffening"),
    11: ("fig8_coarsening", "fig11_twod"),
}


def sweeps_for(figures: Sequence[int], scale: Scale | None = None) -> list[str]:
    """Names of the sweeps needed for ``figures``, in a fixed order (only those that ``scale``
    runs, if it limits its sweeps, ``Scale.sweeps``)."""
    wanted = {name for f in figures for name in FIGURE_SWEEPS[int(f)]}
    if scale is not None and scale.sweeps:
        wanted &= set(scale.sweeps)
    order = ("fig4_kymographs", "fig4_counts", "fig6_profiles", "fig7_kymographs",
             "fig8_coarsening", "check_domain_size", "check_resolution", "fig10_stiffening",
             "fig11_twod")
    return [name for name in order if name in wanted]
