"""The two 2D discretisations against each other on a genuinely 2D, strongly non-linear run.

The pseudo-spectral scheme (Fourier collocation, Newton-Krylov) and the local scheme (P1
triangles, sparse LU) share no discretisation code; each reduces to the 1D model and matches the
dispersion relation (tests/test_twod_discretisation.py, tests/test_twod_local_runs.py). Here
both start from the same smooth field (three Fourier modes, sampled exactly by every grid) and
run until domains have formed, with finite strains and shear: their difference must fall with
the grid at the local scheme's second order, the spectral scheme converging faster.
``benchmarks/compare_twod_schemes.py`` runs the same comparison on finer grids
(``benchmarks/RESULTS.md``, "The two 2D schemes against each other")."""

import numpy as np
import pytest

from gelphase.twod import simulate
from gelphase.twod import stability as stability_2d

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0, stress="variational")


def _initial(n: int, L: float, m: int) -> np.ndarray:
    X = np.arange(n) * L / n
    X1, X2 = np.meshgrid(X, X, indexing="ij")
    k = 2 * np.pi / L
    phi = 0.4 + 0.01 * (np.cos(m * k * X1) + 0.8 * np.cos(m * k * X2 + 0.4)
                        + 0.6 * np.cos(k * (X1 + m * X2) + 1.0))
    return 1.0 / (1.0 / phi - np.mean(1.0 / phi) + 1.0 / 0.4)  # the cell's mean swelling


def _runs(sizes, wavelengths, times, rtol):
    k_star = stability_2d.summary(PARAMS, base="isotropic", direction=1)["k_star"]
    L = wavelengths * 2 * np.pi / k_star
    return {(scheme, n): simulate(PARAMS, L=(L, L), dx=L / n, times=times,
                                  initial=_initial(n, L, wavelengths), scheme=scheme,
                                  progress=False, rtol=rtol, atol=rtol / 100)
            for n in sizes for scheme in ("spectral", "local")}


def _differences(runs, sizes):
    """Per n: the largest |phi difference| at the coarsest grid's points and |F difference|,
    at the last output."""
    n0 = sizes[0]
    dphi, dF = [], []
    for n in sizes:
        a, b = runs["spectral", n], runs["local", n]
        s = n // n0
        dphi.append(float(np.max(np.abs(a.phi.values[-1, ::s, ::s] - b.phi.values[-1, ::s, ::s]))))
        dF.append(abs(float(a.free_energy[-1]) - float(b.free_energy[-1])))
    return np.array(dphi), np.array(dF)


def test_the_spectral_and_local_schemes_converge_to_each_other():
    """One fastest-growing wavelength per side on 8 x 8 and 16 x 16 points (dx 0.52 and 0.26), to
    t = 60: the mixture has separated (phi spans 0.65 to 0.79, the free energy 9 to 17 % down).
    Measured: |F difference| 0.220 and 0.063 (order 1.8, pre-asymptotic on 8 x 8; 2.2 from 16 to
    32), phi within 0.15 and 0.060; the spectral free energy moves by 0.043 from 8 to 16 points,
    the local one by 0.20."""
    sizes = (8, 16)
    runs = _runs(sizes, wavelengths=1, times=[0.0, 30.0, 60.0], rtol=1e-7)
    for (scheme, n), ds in runs.items():
        assert np.ptp(ds.phi.values[-1]) > 0.6, (scheme, n)  # separated
        F = ds.free_energy.values
        assert F[-1] < 0.95 * F[0], (scheme, n)
    dphi, dF = _differences(runs, sizes)
    assert dF[1] < 0.03 * abs(float(runs["spectral", 16].free_energy[-1]))
    assert np.log2(dF[0] / dF[1]) > 1.6, dF  # second order, pre-asymptotic
    assert dphi[1] < 0.08 and dphi[0] / dphi[1] > 2.0, dphi
    F = {key: float(ds.free_energy[-1]) for key, ds in runs.items()}
    spectral_change = abs(F["spectral", 8] - F["spectral", 16])
    local_change = abs(F["local", 8] - F["local", 16])
    assert spectral_change < 0.5 * local_change, (spectral_change, local_change)


@pytest.mark.slow
def test_the_schemes_converge_to_each_other_at_second_order_on_two_wavelengths():
    """Two wavelengths per side on 16 x 16 and 32 x 32 points, to t = 80 (domains formed, the
    free energy 17 % down). Measured: |F difference| 1.121 and 0.283 (order 1.99; 0.070 on
    64 x 64, order 2.01), phi within 0.338 and 0.112 (order 1.6)."""
    sizes = (16, 32)
    runs = _runs(sizes, wavelengths=2, times=[0.0, 40.0, 80.0], rtol=1e-8)
    dphi, dF = _differences(runs, sizes)
    assert 1.8 < np.log2(dF[0] / dF[1]) < 2.3, dF
    assert np.log2(dphi[0] / dphi[1]) > 1.3, dphi
