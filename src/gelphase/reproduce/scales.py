"""The reproduction scales: :class:`Scale` and :data:`SCALES` (``demo``, ``medium``, ``paper``,
``paper-slice``).

Each scale fixes the domain lengths, grid, final time, realisations and the parameter lists of
every figure; :mod:`~gelphase.reproduce.sweeps` turns a scale into sweeps. A scale may be limited
to some figures and sweeps (``Scale.figures``, ``Scale.sweeps``): ``paper-slice`` is
figure 8B at chi = 3 at the paper's sizes, with 3 realisations per modulus.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Scale", "SCALES"]


@dataclasses.dataclass(frozen=True)
class Scale:
    """Sizes and parameter lists of one reproduction scale.

    Attributes
    ----------
    name : str
        ``"demo"``, ``"medium"``, ``"paper"`` or ``"paper-slice"``.
    L_local, L_nonlocal : float
        Domain lengths of figure 4 (ell = 0) and of figures 6-8 (ell > 0).
    dx : float
        Grid spacing (the paper's 0.5).
    t_end : float
        Final time of every run.
    per_decade : int
        Output times per decade (log-spaced from t = 1).
    realisations : int
        Realisations per parameter point of the ensemble sweeps (figures 4B and 8).
    G_counts : tuple of float
        G = K of figure 4B.
    G_kymograph_local : tuple of float
        G = K of figure 4A (soft and stiff network).
    ell_profiles : tuple of float
        ell of figure 6.
    G_kymograph_nonlocal : tuple of float
        G = K of figure 7.
    G_coarsening : tuple of float
        G = K of figure 8 (dark to light).
    chi_coarsening : tuple of float
        chi of figure 8B (chi = 3 is figure 8A).
    window_local, window_nonlocal : float
        Width of the part of the domain shown in kymographs and profiles.
    G_checks : tuple of float
        G = K (a subset of ``G_coarsening``) of the domain-size and resolution checks.
    check_realisations : int
        Realisations per point of the checks.
    pattern_G : tuple of float
        G = K of the pattern-selection computation (a subset of ``G_coarsening``).
    pattern_dx, pattern_n : float, int
        Grid spacing and number of sampled periods of the pattern-selection computation.
    limits : str
        What this scale cannot show, for the report.
    stiffening_Jm : tuple of float
        Limiting extensibilities J_m of the Gent networks of the strain-stiffening figure
        (beyond the paper; compared with the neo-Hookean runs of figure 8 at chi = 3).
    stiffening_G : tuple of float
        G = K of its simulations (a subset of ``G_coarsening``).
    stiffening_pattern_G : tuple of float
        G = K of its stable bands and equilibrium periods.
    twod_L, twod_dx : float
        Side of the square reference cell and grid spacing of the 2D runs (figure 11, beyond
        the paper; ``twod_L = 0``: the scale has no 2D part).
    twod_t_end : float
        Final time of the 2D runs.
    twod_phi_mean, twod_G, twod_ell : tuple of float
        Axes of the 2D sweep (mean network fraction, G = K, ell), at chi = 3 in an isotropic
        cell.
    twod_realisations : int
        Realisations per point of the 2D sweep.
    twod_scheme : str
        The 2D discretisation (``"spectral"``, or ``"local"``: the scheme that runs to rest,
        ``docs/twod.md``, "The morphology map to rest").
    twod_linear_solver : str
        The sparse LU of the local scheme (``"superlu"``, or ``"pardiso"``, which needs the
        optional package pypardiso); unused by the spectral scheme.
    twod_per_decade : int
        Output times per decade of the 2D runs.
    figures : tuple of int
        The figures this scale can draw (empty: all of them); ``reproduce`` draws these by
        default and refuses others.
    sweeps : tuple of str
        The sweeps this scale runs (empty: every sweep its figures need); a figure's other
        sweeps (e.g. the domain-size and resolution checks of figure 8) are left out, and the
        claims that need them are reported as not computed.
    """

    name: str
    L_local: float
    L_nonlocal: float
    dx: float
    t_end: float
    per_decade: int
    realisations: int
    G_counts: tuple[float, ...]
    G_kymograph_local: tuple[float, ...]
    ell_profiles: tuple[float, ...]
    G_kymograph_nonlocal: tuple[float, ...]
    G_coarsening: tuple[float, ...]
    chi_coarsening: tuple[float, ...]
    window_local: float
    window_nonlocal: float
    G_checks: tuple[float, ...]
    check_realisations: int
    pattern_G: tuple[float, ...]
    pattern_dx: float
    pattern_n: int
    limits: str = ""
    stiffening_Jm: tuple[float, ...] = ()
    stiffening_G: tuple[float, ...] = ()
    stiffening_pattern_G: tuple[float, ...] = ()
    twod_L: float = 0.0
    twod_dx: float = 0.5
    twod_t_end: float = 0.0
    twod_phi_mean: tuple[float, ...] = ()
    twod_G: tuple[float, ...] = ()
    twod_ell: tuple[float, ...] = ()
    twod_realisations: int = 1
    twod_scheme: str = "spectral"
    twod_linear_solver: str = "superlu"
    twod_per_decade: int = 10
    figures: tuple[int, ...] = ()
    sweeps: tuple[str, ...] = ()

    def describe(self) -> str:
        """One paragraph listing the sizes."""
        if self.figures:
            shown = ", ".join(map(str, self.figures))
            return (f"scale {self.name!r}: figure{'s' if len(self.figures) > 1 else ''} {shown} "
                    f"only ({', '.join(self.sweeps) or 'all its sweeps'}), L = "
                    f"{self.L_nonlocal:g}, dx = {self.dx:g}, t_end = {self.t_end:g}, "
                    f"{self.realisations} realisations per point, "
                    f"G = K of figure 8: {', '.join(f'{g:g}' for g in self.G_coarsening)}; "
                    f"chi: {', '.join(f'{c:g}' for c in self.chi_coarsening)}")
        return (f"scale {self.name!r}: L = {self.L_local:g} (figure 4), {self.L_nonlocal:g} "
                f"(figures 6-8), dx = {self.dx:g}, t_end = {self.t_end:g}, "
                f"{self.realisations} realisations per point (checks: {self.check_realisations}), "
                f"G = K of figure 8: {', '.join(f'{g:g}' for g in self.G_coarsening)}; "
                f"chi: {', '.join(f'{c:g}' for c in self.chi_coarsening)}")


_PAPER_G = (1e-4, 3e-4, 1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3)


SCALES: dict[str, Scale] = {
    "demo": Scale(
        name="demo", L_local=1000.0, L_nonlocal=500.0, dx=0.5, t_end=1e6, per_decade=5,
        realisations=3, G_counts=(0.0, 0.01, 0.02), G_kymograph_local=(0.01, 0.035),
        ell_profiles=(0.0, 1.0, 5.0), G_kymograph_nonlocal=(0.001, 0.01, 0.1),
        G_coarsening=(1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3), chi_coarsening=(2.5, 3.0, 3.5),
        window_local=400.0, window_nonlocal=200.0, G_checks=(0.01, 0.1), check_realisations=3,
        pattern_G=(1e-3, 0.01, 0.03, 0.1, 0.3), pattern_dx=1.0, pattern_n=10,
        limits=("domains 10-40x shorter than the paper's, t_end = 1e6 instead of 1e8 and 3 "
                "realisations instead of 100: every verdict is indicative only; ensemble "
                "standard deviations rest on 3 runs, and the pattern-selection data use a "
                "coarse grid (dx = 1)"),
        stiffening_Jm=(10.0, 30.0), stiffening_G=(1e-3, 0.01, 0.1),
        stiffening_pattern_G=(1e-3, 0.01, 0.1),
        twod_L=8.0, twod_dx=0.5, twod_t_end=300.0, twod_phi_mean=(0.3, 0.5),
        twod_G=(0.01, 0.1), twod_ell=(2.0,), twod_realisations=1,
    ),
    "medium": Scale(
        name="medium", L_local=2000.0, L_nonlocal=2000.0, dx=0.5, t_end=1e7, per_decade=10,
        realisations=8, G_counts=(0.0, 0.01, 0.02), G_kymograph_local=(0.01, 0.035),
        ell_profiles=(0.0, 1.0, 5.0), G_kymograph_nonlocal=(0.001, 0.01, 0.1),
        G_coarsening=(1e-4, 1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3), chi_coarsening=(2.5, 3.0, 3.5),
        window_local=500.0, window_nonlocal=300.0, G_checks=(0.01, 0.1), check_realisations=8,
        pattern_G=(1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3), pattern_dx=0.5, pattern_n=16,
        limits=("domains 5-10x shorter than the paper's, t_end = 1e7 instead of 1e8 and 8 "
                "realisations instead of 100: trends are resolved, error bars are wide"),
        stiffening_Jm=(10.0, 20.0, 50.0), stiffening_G=(1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3),
        stiffening_pattern_G=(1e-3, 0.01, 0.03, 0.1, 0.3),
        twod_L=16.0, twod_dx=0.5, twod_t_end=300.0, twod_phi_mean=(0.2, 0.3, 0.4, 0.5, 0.6),
        twod_G=(1e-3, 0.01, 0.1), twod_ell=(2.0,), twod_realisations=2,
    ),
    "paper": Scale(
        name="paper", L_local=1e4, L_nonlocal=2e4, dx=0.5, t_end=1e8, per_decade=10,
        realisations=100, G_counts=(0.0, 0.01, 0.02), G_kymograph_local=(0.01, 0.035),
        ell_profiles=(0.0, 1.0, 5.0), G_kymograph_nonlocal=(0.001, 0.01, 0.1),
        G_coarsening=_PAPER_G, chi_coarsening=(2.5, 3.0, 3.5),
        window_local=1000.0, window_nonlocal=500.0, G_checks=(0.01, 0.1), check_realisations=20,
        pattern_G=tuple(float(g) for g in np.geomspace(1e-4, 0.3, 15)), pattern_dx=0.5,
        pattern_n=24,
        limits=("the paper's sizes; the G = K and chi lists of figures 7 and 8 are not stated "
                "in the paper and are gelphase's choice"),
        stiffening_Jm=(10.0, 20.0, 50.0), stiffening_G=(1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3),
        stiffening_pattern_G=(1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3),
        # the 2D part: the morphology map to rest of examples/twod_morphology_local.toml
        # (local scheme with PARDISO, t_end = 1e5), with 2 realisations
        twod_L=16.0, twod_dx=0.5, twod_t_end=1e5,
        twod_phi_mean=(0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6),
        twod_G=(1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3), twod_ell=(2.0, 0.0), twod_realisations=2,
        twod_scheme="local", twod_linear_solver="pardiso", twod_per_decade=5,
    ),
}


#: figure 8B at chi = 3 at the paper's sizes (L = 2e4, t_end = 1e8) for its eight moduli, 3
#: realisations each: 24 runs, about an hour on 2 cores
SCALES["paper-slice"] = dataclasses.replace(
    SCALES["paper"], name="paper-slice", realisations=3, chi_coarsening=(3.0,),
    figures=(8,), sweeps=("fig8_coarsening",),
    limits=("the paper's L = 2e4, dx = 0.5 and t_end = 1e8, but figure 8 only, at chi = 3 only, "
            "with 3 realisations per modulus instead of 100: the standard errors of L_patt rest "
            "on 3 runs, the checks of domain size and resolution and the chi ordering are not "
            "computed"),
)
