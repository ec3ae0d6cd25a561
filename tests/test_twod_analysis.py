"""Tests of gelphase.twod.analysis on synthetic 2D fields with known answers, and on a 2D run."""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr
from scipy import ndimage
from scipy.optimize import brentq

import gelphase
from gelphase import ParameterError
from gelphase.analysis import DROPLET_DEPTH, arrest_time
from gelphase.twod import analysis as A

LOW, HIGH = 0.2, 0.6  # the two phases of the step fields; the midpoint threshold is 0.4
N = 64


def grid(n1: int = N, n2: int = N, dx1: float = 1.0, dx2: float = 1.0):
    """Reference coordinates (X, Y) of an n1 x n2 grid, indexing 'ij'."""
    return np.meshgrid(np.arange(n1) * dx1, np.arange(n2) * dx2, indexing="ij")


def periodic_distance(X, Y, cx, cy, L1, L2):
    d1 = (X - cx + L1 / 2) % L1 - L1 / 2
    d2 = (Y - cy + L2 / 2) % L2 - L2 / 2
    return np.hypot(d1, d2)


def discs(centres, radius, n1=N, n2=N, dx=1.0):
    """Step field: LOW inside the discs (solvent-rich droplets), HIGH outside."""
    X, Y = grid(n1, n2, dx, dx)
    inside = np.zeros(X.shape, dtype=bool)
    for cx, cy in centres:
        inside |= periodic_distance(X, Y, cx, cy, n1 * dx, n2 * dx) < radius
    return np.where(inside, LOW, HIGH), inside


def sharp(s):
    """Smooth two-phase field from a signed pattern s: LOW where s < 0, HIGH where s > 0."""
    return 0.5 * (LOW + HIGH) + 0.5 * (HIGH - LOW) * np.tanh(3.0 * s)


def hexagonal(wavelength, n1=64, n2=64, stretches=(1.0, 1.0)):
    """sum of three cosines at 60 degrees in the lab frame, on a reference cell that fits them.

    The lab cell is (4 lambda, 8 lambda / sqrt 3): 16 hexagonal unit cells; the reference cell is
    the lab cell divided by the stretches. Returns (field h, (dx1, dx2)).
    """
    mu1, mu2 = stretches
    L1, L2 = 4 * wavelength / mu1, 8 * wavelength / np.sqrt(3) / mu2
    dx = (L1 / n1, L2 / n2)
    X, Y = grid(n1, n2, *dx)
    x, y = mu1 * X, mu2 * Y
    k = 2 * np.pi / wavelength
    h = sum(np.cos(k * (np.cos(a) * x + np.sin(a) * y)) for a in (0, np.pi / 3, 2 * np.pi / 3))
    return h, dx


def smoothed_noise(seed, n=128, sigma=4.0):
    """Isotropic random field thresholded at its median (equal phase areas), smooth interfaces."""
    g = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal((n, n)), sigma,
                                mode="wrap")
    return sharp((g - np.median(g)) / g.std())


# --------------------------------------------------------------------------- domains
class TestDomains:
    def test_droplet_cut_by_an_edge_is_one_domain_with_its_whole_area(self):
        centred, _ = discs([(32, 32)], 7.0)
        (ref,) = A.find_domains(centred, 1.0)
        for centre in [(0, 32), (32, 0), (0, 0), (63, 63)]:  # edge X, edge Y, corners
            phi, inside = discs([centre], 7.0)
            # without the periodic merge the droplet is cut into 2 (edge) or 4 (corner) pieces
            assert ndimage.label(inside)[1] in (2, 4)
            for connectivity in (4, 8):
                (d,) = A.find_domains(phi, 1.0, connectivity=connectivity)
                assert d.n_points == ref.n_points == inside.sum()
                assert d.area == pytest.approx(ref.area)
                assert d.percolates == (False, False) and d.winding_rank == 0
                np.testing.assert_allclose(d.centroid, centre, atol=1e-9)
                assert d.fill == pytest.approx(ref.fill)

    def test_n_discs_count_area_radius_and_euler(self):
        r = 6.0
        centres = [(10, 12), (40, 20), (20, 45), (52, 52), (0, 63)]
        phi, inside = discs(centres, r)
        domains = A.find_domains(phi, 1.0, phi0=0.8)
        assert len(domains) == A.domain_count(phi) == 5
        for d in domains:
            # pixel accuracy: the digitised disc differs from pi r^2 by less than its perimeter
            # times half a pixel
            assert abs(d.area - np.pi * r**2) < np.pi * r
            assert abs(d.radius_reference - r) < 0.5
            # current frame: every point inside has J = phi0 / LOW
            assert d.area_current == pytest.approx(d.n_points * 0.8 / LOW, rel=1e-12)
            assert d.radius == pytest.approx(np.sqrt(0.8 / LOW) * d.radius_reference)
            assert d.fill == pytest.approx(1.0, abs=0.02)
            assert d.extreme == LOW
        found = sorted(tuple(np.round(d.centroid, 6)) for d in domains)
        assert found == sorted((float(cx), float(cy)) for cx, cy in centres)
        np.testing.assert_allclose(A.domain_radii(phi, 1.0, frame="reference"),
                                   [d.radius_reference for d in domains])
        for connectivity in (4, 8):
            solvent = A.phase_mask(phi, connectivity=connectivity)
            np.testing.assert_array_equal(solvent, inside)
            assert A.euler_characteristic(solvent, connectivity) == 5
            assert A.euler_characteristic(~solvent, connectivity) == -5
        topo = A.phase_topology(phi, 1.0)
        assert (topo.domain_count, topo.euler, topo.winding_rank) == (5, 5, 0)
        assert topo.percolates == (False, False)
        assert A.classify(phi, 1.0).kind == "droplets"

    def test_current_areas_add_up_to_the_lab_cell(self):
        phi, _ = discs([(20, 20), (44, 44)], 8.0, dx=0.5)
        phi0 = 0.9
        total = sum(A.domain_areas(phi, 0.5, phase=p, phi0=phi0).sum() for p in A.PHASES)
        assert total == pytest.approx(np.sum(phi0 / phi) * 0.25, rel=1e-12)
        fractions = [A.phase_topology(phi, 0.5, phase=p, phi0=phi0).area_fraction for p in A.PHASES]
        assert sum(fractions) == pytest.approx(1.0, rel=1e-12)

    def test_shallow_dips_and_noise_are_not_domains(self):
        phi, _ = discs([(20, 20)], 6.0)
        X, Y = grid()
        dip = 0.22 * np.exp(-periodic_distance(X, Y, 45, 45, N, N) ** 2 / 8.0)
        phi = phi - dip  # a dip to 0.38: below the threshold 0.4, but by less than the depth
        thr = A.default_threshold(phi)
        assert thr == pytest.approx(0.4)
        assert thr - DROPLET_DEPTH < phi[45, 45] < thr
        assert A.domain_count(phi) == 1
        assert A.domain_count(phi, depth=0.0) == 2
        # the dip is given to the network-rich phase: the masks stay complementary
        solvent = A.phase_mask(phi)
        np.testing.assert_array_equal(A.phase_mask(phi, "network"), ~solvent)
        assert not solvent[45, 45]
        # noise of amplitude 1e-3 about a uniform state: not phase separated
        noisy = 0.4 + 1e-3 * np.random.default_rng(3).standard_normal((N, N))
        assert A.domain_count(noisy) == 0 and A.domain_count(noisy, phase="network") == 0
        assert not A.phase_mask(noisy).any() and not A.phase_mask(noisy, "network").any()
        assert A.domain_count(noisy, depth=0.0) > 10

    def test_domain_count_is_vectorised_over_leading_axes(self):
        one, _ = discs([(20, 20)], 6.0)
        three, _ = discs([(10, 10), (30, 40), (50, 15)], 5.0)
        stack = np.stack([one, three, np.full((N, N), 0.4)])
        np.testing.assert_array_equal(A.domain_count(stack), [1, 3, 0])
        np.testing.assert_array_equal(A.domain_count(stack[:2], threshold=[0.3, 0.5]), [1, 3])
        np.testing.assert_allclose(A.default_threshold(stack), [0.4, 0.4, 0.4])

    def test_eight_connectivity_joins_corner_neighbours_across_the_edges(self):
        n = 16
        mask = np.eye(n, dtype=bool)  # a diagonal line of single points, wrapping at the corner
        four = A.label_periodic(mask, 4)
        eight = A.label_periodic(mask, 8)
        assert four.count == n and not four.percolates().any()
        assert eight.count == 1 and eight.percolates().tolist() == [[True, True]]
        assert eight.winding_rank().tolist() == [1]
        assert A.euler_characteristic(mask, 4) == n and A.euler_characteristic(mask, 8) == 0
        anti = np.fliplr(mask)
        lab = A.label_periodic(anti, 8)
        assert lab.count == 1
        w = lab.windings[0][0]
        assert abs(w[0]) == abs(w[1]) == 1 and w[0] == -w[1]  # direction (1, -1)


# --------------------------------------------------------------------------- percolation, topology
class TestPercolation:
    @pytest.mark.parametrize(
        "name, pattern, wraps, direction",
        [
            # phase varies along Y: bands run along X (axis 1)
            ("along axis 1", lambda X, Y: np.sin(2 * np.pi * Y / 16), (True, False), (1, 0)),
            ("along axis 2", lambda X, Y: np.sin(2 * np.pi * X / 16), (False, True), (0, 1)),
            ("diagonal", lambda X, Y: np.sin(2 * np.pi * (X - Y) / 32), (True, True), (1, 1)),
            ("anti-diagonal", lambda X, Y: np.sin(2 * np.pi * (X + Y) / 32), (True, True), (1, -1)),
        ],
    )
    def test_stripes_percolate_along_the_right_axes(self, name, pattern, wraps, direction):
        X, Y = grid()
        phi = sharp(pattern(X, Y))
        m = A.classify(phi, 1.0)
        assert m.kind == "stripes", name
        for topo in (m.solvent, m.network):
            assert topo.percolates == wraps
            assert topo.winding_rank == 1 and topo.direction == direction
            assert topo.euler == 0
        for d in A.find_domains(phi, 1.0):
            assert d.percolates == wraps and np.isnan(d.fill)
            # the centroid is defined across the stripes only
            assert tuple(np.isnan(d.centroid)) == wraps
        assert m.anisotropy > 1e3
        # the dominant wavevector is normal to the stripes
        normal = np.arctan2(-direction[0], direction[1]) % np.pi
        assert m.orientation == pytest.approx(normal, abs=1e-9)

    def test_a_band_with_a_gap_is_not_percolating(self):
        inside = np.zeros((N, N), dtype=bool)
        inside[:, 20:30] = True  # a band along axis 1, crossing the X edge
        inside[40:43, :] = False  # ... cut once
        phi = np.where(inside, LOW, HIGH)
        (d,) = A.find_domains(phi, 1.0)
        assert d.percolates == (False, False) and d.winding_rank == 0
        assert d.centroid[1] == pytest.approx(24.5)
        # points X = 43 .. 63 and 0 .. 39: unwrapped 43 .. 103, centre 73 = 9 (mod 64)
        assert d.centroid[0] == pytest.approx(9.0)
        assert A.euler_characteristic(inside) == 1
        inside[40:43, :] = False
        inside[40:43, 20:30] = True  # the gap closed: now it wraps
        (d,) = A.find_domains(np.where(inside, LOW, HIGH), 1.0)
        assert d.percolates == (True, False)
        assert A.euler_characteristic(inside) == 0

    @pytest.mark.parametrize("connectivity", [4, 8])
    def test_windings_agree_with_labelling_a_tiled_copy(self, connectivity):
        """A domain wraps along an axis iff, on a 5 x 5 tiling of the cell, one of its points is
        connected to a neighbouring image of itself shifted along that axis."""
        rng = np.random.default_rng(11)
        structure = ndimage.generate_binary_structure(2, 1 if connectivity == 4 else 2)
        wrapping = isolated = 0
        for _ in range(30):
            mask = rng.random((10, 12)) < rng.uniform(0.45, 0.65)  # near percolation
            lab = A.label_periodic(mask, connectivity)
            tiled, _ = ndimage.label(np.tile(mask, (5, 5)), structure)
            for k, wraps in enumerate(lab.percolates()):
                i, j = np.argwhere(lab.labels == k + 1)[0] + (20, 24)  # in the central tile
                found = np.zeros(2, dtype=bool)
                for s1 in (-1, 0, 1):
                    for s2 in (-1, 0, 1):
                        if (s1, s2) != (0, 0) and tiled[i, j] == tiled[i + 10 * s1, j + 12 * s2]:
                            found |= (s1 != 0, s2 != 0)
                assert tuple(found) == tuple(wraps)
                wrapping += bool(wraps.any())
                isolated += not wraps.any()
        assert wrapping >= 5 and isolated >= 5  # the sample has both kinds

    def test_euler_characteristic_of_simple_sets(self):
        full = np.ones((N, N), dtype=bool)
        ring = np.zeros((N, N), dtype=bool)
        X, Y = grid()
        r = periodic_distance(X, Y, 30, 30, N, N)
        ring[(r > 5) & (r < 10)] = True
        for c in (4, 8):
            assert A.euler_characteristic(full, c) == 0
            assert A.euler_characteristic(~full, c) == 0
            assert A.euler_characteristic(ring, c) == 0  # an annulus that does not wrap
        # chi of a mask with one connectivity is minus chi of its complement with the other
        rng = np.random.default_rng(7)
        for _ in range(5):
            mask = rng.random((20, 24)) < 0.45
            assert A.euler_characteristic(mask, 4) == -A.euler_characteristic(~mask, 8)
            assert A.euler_characteristic(mask, 8) == -A.euler_characteristic(~mask, 4)


# --------------------------------------------------------------------------- structure factor
class TestStructureFactor:
    def test_stripe_pattern_peaks_at_its_wavelength(self):
        X, Y = grid(64, 48, 0.5, 1.0)  # L = (32, 48)
        for phi, lam in ((sharp(np.sin(2 * np.pi * X / 8)), 8.0),
                         (sharp(np.sin(2 * np.pi * Y / 12)), 12.0)):
            assert A.peak_wavelength(phi, (0.5, 1.0)) == pytest.approx(lam, rel=1e-12)
            k, S, counts = A.radial_structure_factor(phi, (0.5, 1.0))
            assert k[np.nanargmax(S)] == pytest.approx(2 * np.pi / lam, rel=0.1)
            assert counts.sum() == 64 * 48 - 1

    def test_confined_cell_gives_the_lab_wavelength(self):
        mu = (2.5, 1.0)  # confined base state at J_mean = 2.5
        X, Y = grid(64, 64, 0.5, 0.5)
        along_1 = sharp(np.sin(2 * np.pi * X / 8))  # reference wavelength 8 along axis 1
        along_2 = sharp(np.sin(2 * np.pi * Y / 8))
        assert A.peak_wavelength(along_1, 0.5) == pytest.approx(8.0)
        assert A.peak_wavelength(along_1, 0.5, mu) == pytest.approx(20.0)  # stretched by mu1
        assert A.peak_wavelength(along_2, 0.5, mu) == pytest.approx(8.0)
        np.testing.assert_allclose(A.peak_wavenumber(np.stack([along_1, along_2]), 0.5, mu),
                                   [2 * np.pi / 20, 2 * np.pi / 8])

    def test_hexagonal_pattern_is_isotropic_and_peaks_at_its_wavelength(self):
        h, dx = hexagonal(16.0)
        phi = sharp(h)
        assert A.peak_wavelength(phi, dx) == pytest.approx(16.0, rel=1e-12)
        assert A.anisotropy(h, dx).ratio == pytest.approx(1.0, abs=1e-9)
        assert A.anisotropy(phi, dx).ratio == pytest.approx(1.0, abs=0.05)
        # network-rich spots on the hexagonal lattice: 16 unit cells
        m = A.classify(phi, dx)
        assert m.kind == "inverse droplets" and m.network.domain_count == 16
        m = A.classify(sharp(-h), dx)
        assert m.kind == "droplets" and m.solvent.domain_count == 16
        assert m.solvent.euler == 16

    def test_hexagonal_pattern_in_the_lab_frame_of_a_confined_cell(self):
        mu = (2.5, 1.0)
        h, dx = hexagonal(16.0, stretches=mu)
        phi = sharp(-h)
        assert A.peak_wavelength(phi, dx, mu) == pytest.approx(16.0, rel=1e-12)
        assert A.anisotropy(phi, dx, mu).ratio == pytest.approx(1.0, abs=0.05)
        # the reference frame sees it compressed along axis 1 by mu1
        assert A.anisotropy(phi, dx).ratio > 3.0
        assert A.classify(phi, dx, stretches=mu).kind == "droplets"

    def test_stripes_are_strongly_anisotropic_with_the_right_direction(self):
        X, Y = grid()
        aniso = A.anisotropy(sharp(np.sin(2 * np.pi * Y / 16 + 0.3 * np.sin(2 * np.pi * X / 64))),
                             1.0)
        assert aniso.ratio > A.STRIPE_ANISOTROPY
        assert aniso.angle == pytest.approx(np.pi / 2, abs=0.05)

    def test_normalisation_noise_variance_and_uniform_field(self):
        noise = np.random.default_rng(1).standard_normal((4, 32, 32)) * 0.1
        k1, k2, S = A.structure_factor(noise, 1.0)
        assert S.shape == (4, 32, 32) and k1.shape == (32,) and S[0, 0, 0] == 0.0
        # Parseval: the mean of S over all modes is the variance of the field
        np.testing.assert_allclose(S.sum(axis=(-2, -1)) / (32 * 32), noise.var(axis=(-2, -1)))
        _, Sr, _ = A.radial_structure_factor(noise, 1.0)
        assert np.nanmean(Sr) == pytest.approx(0.01, rel=0.2)
        flat = np.full((16, 16), 0.3)
        assert np.isnan(A.peak_wavelength(flat, 1.0))
        assert np.isnan(A.anisotropy(flat, 1.0).ratio)


# --------------------------------------------------------------------------- morphology
class TestClassify:
    def test_uniform(self):
        assert A.classify(np.full((N, N), 0.4), 1.0).kind == "uniform"
        noisy = 0.4 + 1e-3 * np.random.default_rng(2).standard_normal((N, N))
        m = A.classify(noisy, 1.0)
        assert m.kind == "uniform" and not m.separated
        assert m.solvent.domain_count == m.network.domain_count == 0
        # the contrast tolerance of the default threshold is 2 depth
        phi, _ = discs([(30, 30)], 8.0)
        weak = 0.4 + (phi - 0.4) * (0.99 * DROPLET_DEPTH / 0.2)  # range 0.99 x 2 depth
        strong = 0.4 + (phi - 0.4) * (1.01 * DROPLET_DEPTH / 0.2)
        assert A.classify(weak, 1.0).kind == "uniform"
        assert A.classify(strong, 1.0).kind == "droplets"
        assert A.classify(weak, 1.0, depth=0.0).kind == "droplets"

    def test_inverse_droplets(self):
        phi, _ = discs([(15, 15), (45, 20), (30, 50)], 7.0)
        inverse = LOW + HIGH - phi  # network-rich discs in a solvent-rich matrix
        m = A.classify(inverse, 1.0)
        assert m.kind == "inverse droplets"
        assert m.network.domain_count == 3 and m.network.winding_rank == 0
        assert m.solvent.winding_rank == 2 and m.solvent.euler == -3
        assert A.domain_count(inverse, phase="network") == 3

    def test_coalescing_droplets_stay_droplets(self):
        phi, _ = discs([(20, 32), (32, 32)], 6.5)  # two discs overlapping: a dumbbell
        m = A.classify(phi, 1.0)
        assert m.solvent.domain_count == 1
        assert 0.8 < m.solvent.fill < 0.95 and m.kind == "droplets"

    def test_bicontinuous_random_field_with_both_phases_percolating(self):
        phi = smoothed_noise(seed=0)
        m = A.classify(phi, 1.0)
        assert m.solvent.area_fraction_reference == pytest.approx(0.5, abs=0.05)
        # the lab-frame fractions weigh each point by its swelling J = phi0 / phi
        solvent = A.phase_mask(phi)
        assert m.solvent.area_fraction == pytest.approx(np.sum(1 / phi[solvent]) / np.sum(1 / phi))
        assert m.solvent.area_fraction > m.solvent.area_fraction_reference + 0.1
        assert m.solvent.winding_rank >= 1 and m.network.winding_rank >= 1
        assert any(m.solvent.percolates) and any(m.network.percolates)
        assert m.anisotropy < A.STRIPE_ANISOTROPY
        assert m.kind == "bicontinuous"

    def test_labyrinth_whose_minority_phase_does_not_wrap_is_bicontinuous(self):
        phi = smoothed_noise(seed=5)
        m = A.classify(phi, 1.0)
        # one phase wraps in two directions, so the other cannot wrap at all ...
        assert sorted([m.solvent.winding_rank, m.network.winding_rank]) == [0, 2]
        dispersed = m.solvent if m.solvent.winding_rank == 0 else m.network
        # ... but its domains are tortuous, not droplets
        assert dispersed.fill < A.DROPLET_FILL
        assert m.kind == "bicontinuous"

    def test_measurements_explain_the_class(self):
        phi, _ = discs([(20, 20)], 6.0)
        m = A.classify(phi, 1.0, stretches=(1.5, 1.5))
        assert m.code == A.MORPHOLOGIES.index("droplets") == 1
        assert m.threshold == pytest.approx(0.4) and m.contrast == pytest.approx(HIGH - LOW)
        # an isotropic stretch scales the lab wavelength
        assert m.peak_wavelength == pytest.approx(1.5 * A.classify(phi, 1.0).peak_wavelength)
        assert N / 1.5 < A.classify(phi, 1.0).peak_wavelength <= N  # the first ring
        assert m.network.winding_rank == 2 and m.network.direction is None


# --------------------------------------------------------------------------- runs
def synthetic_run(fields, times, **attrs):
    n1, n2 = fields[0].shape
    ds = xr.Dataset(
        {"phi": (("time", "X", "Y"), np.asarray(fields)),
         "free_energy": ("time", np.linspace(10.0, 9.0, len(times)))},
        coords={"time": np.asarray(times, dtype=float), "X": np.arange(n1) * 1.0,
                "Y": np.arange(n2) * 1.0},
    )
    ds.attrs.update(attrs)
    return ds


class TestAnalyse:
    def test_synthetic_coarsening_run(self):
        four, _ = discs([(8, 8), (8, 40), (40, 8), (40, 40)], 5.0)
        two, _ = discs([(10, 10), (40, 40)], 7.0)
        noisy = 0.4 + 1e-3 * np.random.default_rng(0).standard_normal((N, N))
        fields = [noisy, four, two, two, two]
        times = [0.0, 1.0, 2.0, 3.0, 4.0]
        ds = synthetic_run(fields, times, Fbar=np.array([2.5, 1.0]), phi0=1.0, dx1=1.0, dx2=1.0)
        out = A.analyse(ds)
        np.testing.assert_array_equal(out.domain_count, [0, 4, 2, 2, 2])
        np.testing.assert_array_equal(out.domain_count, A.domain_count(np.stack(fields)))
        codes = [A.MORPHOLOGIES.index(k) for k in ("uniform", "droplets", "droplets",
                                                    "droplets", "droplets")]
        np.testing.assert_array_equal(out.morphology, codes)
        assert out.morphology.attrs["flag_meanings"].split() == [
            "uniform", "droplets", "inverse_droplets", "stripes", "bicontinuous"]
        assert "1: droplets" in out.morphology.attrs["legend"]
        assert np.isnan(out.mean_radius[0])
        radii = A.domain_radii(two, 1.0)
        assert out.mean_radius[2] == pytest.approx(radii.mean())
        assert out.attrs["arrest_time"] == 2.0 == arrest_time(times, out.domain_count.values)
        assert out.attrs["arrested"] == 1
        # confined stretches: four droplets on a square reference lattice of spacing 32 are a
        # rectangular lab lattice of spacings (80, 32); the peak is the mode (2, 0), i.e. 80
        assert out.peak_wavelength[1] == pytest.approx(80.0, rel=1e-12)
        assert out.peak_wavenumber[1] == pytest.approx(2 * np.pi / 80.0, rel=1e-12)
        np.testing.assert_array_equal(out.percolates_1, 0)
        assert out.free_energy.values[0] == 10.0
        # the grid-scale share of the swelling J = phi0 / phi: white noise at t = 0, sharp-edged
        # discs (a jump between neighbouring points) later, as an independent FFT computes it
        for k, phi in enumerate(fields):
            J_hat = np.abs(np.fft.fft2(1.0 / phi)) ** 2
            J_hat[0, 0] = 0.0
            m = np.abs(np.fft.fftfreq(N, 1.0 / N)) / N
            outer = np.maximum(m[:, None], m[None, :]) >= 1.0 / 3.0
            assert out.grid_scale_fraction[k] == pytest.approx(np.sqrt(J_hat[outer].sum() / J_hat.sum()),
                                                                rel=1e-12)
        assert out.grid_scale_fraction[0] > 0.6 and 0.01 < out.grid_scale_fraction[1] < 0.6
        netcdf_ready = out.to_netcdf()  # every attribute is storable
        assert len(netcdf_ready) > 0

    def test_not_arrested_when_the_count_changes_at_the_end(self):
        four, _ = discs([(10, 10), (10, 40), (40, 10), (40, 40)], 5.0)
        two, _ = discs([(10, 10), (40, 40)], 7.0)
        out = A.analyse(synthetic_run([four, four, two], [0.0, 1.0, 2.0]))
        assert np.isnan(out.attrs["arrest_time"]) and out.attrs["arrested"] == 0
        assert A.grid_spacings(synthetic_run([four], [0.0])) == (1.0, 1.0)
        assert A.mean_stretches(synthetic_run([four], [0.0])) == (1.0, 1.0)
        assert A.mean_stretches(synthetic_run([four], [0.0], base="confined", J_mean=2.0)) \
            == (2.0, 1.0)

    @pytest.fixture(scope="class")
    @staticmethod
    def run():
        """A 16 x 16 run started from two droplets (2 s of computing)."""
        X, Y = grid(16, 16)
        dist = np.minimum(periodic_distance(X, Y, 4, 4, 16, 16),
                          periodic_distance(X, Y, 12, 12, 16, 16))
        shape = 0.5 * (1 + np.tanh(dist - 3.0))  # 0 inside the droplets, 1 outside

        def field(outside):
            return 0.25 + (outside - 0.25) * shape

        outside = brentq(lambda o: np.mean(1.0 / field(o)) - 2.5, 0.3, 0.9)  # J_mean = 2.5
        return gelphase.simulate(dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0),
                                 L=(16.0, 16.0), dx=1.0, times=[0.0, 0.5, 1.0],
                                 initial=field(outside), progress=False)

    def test_real_run(self, run):
        out = A.analyse(run)
        phi = run.phi.transpose("time", "X", "Y").values
        np.testing.assert_array_equal(out.domain_count, [2, 2, 2])
        np.testing.assert_array_equal(out.domain_count, A.domain_count(phi))
        np.testing.assert_array_equal(out.morphology, A.MORPHOLOGIES.index("droplets"))
        assert out.attrs["arrested"] == 1 and out.attrs["arrest_time"] == 0.0
        mu = np.sqrt(2.5)
        assert A.mean_stretches(run) == pytest.approx((mu, mu))
        # two droplets on the cell diagonal: modes (1, 1) of the lab cell 16 sqrt(2.5)
        np.testing.assert_allclose(out.peak_wavelength, 16.0 * mu / np.sqrt(2), rtol=1e-12)
        # the current areas of both phases fill the lab cell J_mean L1 L2 (conserved volume)
        for k in range(3):
            total = sum(A.domain_areas(phi[k], 1.0, phase=p).sum() for p in A.PHASES)
            assert total == pytest.approx(2.5 * 16 * 16, rel=1e-9)
        assert out.mean_area[0] == pytest.approx(
            A.domain_areas(phi[0], 1.0).mean(), rel=1e-12)


# --------------------------------------------------------------------------- bad input
class TestBadInput:
    phi, _ = discs([(20, 20)], 6.0)

    @pytest.mark.parametrize(
        "call, message",
        [
            (lambda p: A.find_domains(p[0], 1.0),
             "phi has shape (64,): it must have two spatial axes, shape (..., N1, N2) with "
             "N1, N2 >= 3"),
            (lambda p: A.find_domains(np.stack([p, p]), 1.0),
             "phi has shape (2, 64, 64): this function takes one field of shape (N1, N2)"),
            (lambda p: A.find_domains(np.where(np.arange(64) == 5, np.nan, p), 1.0),
             "phi has 64 non-finite value(s) (NaN or inf), the first at index (0, 5): every "
             "value must be finite"),
            (lambda p: A.find_domains(p, 1.0, 0.7),
             "threshold = 0.7 is out of range: it must lie within the range of phi, [0.2, 0.6]"),
            (lambda p: A.classify(p, 1.0, threshold=float("nan")),
             "threshold = nan is out of range: it must lie within the range of phi, [0.2, 0.6]"),
            (lambda p: A.find_domains(p, 1.0, connectivity=6),
             "connectivity = 6 is not valid: choose 4 (edge neighbours) or 8 (edge and corner "
             "neighbours)"),
            (lambda p: A.domain_count(p, phase="oil"),
             "phase = 'oil' is not a phase: choose 'solvent' (phi < threshold) or 'network' "
             "(phi >= threshold)"),
            (lambda p: A.find_domains(p, -1.0),
             "dx = -1.0 is out of range: give one grid spacing > 0 or a pair (dx1, dx2) of "
             "spacings > 0"),
            (lambda p: A.peak_wavelength(p, 1.0, (2.5, 0.0)),
             "stretches = (2.5, 0.0) is out of range: give the principal stretches (mu1, mu2) "
             "of the mean deformation Fbar, each finite and > 0"),
            (lambda p: A.find_domains(p, 1.0, depth=-0.1),
             "depth = -0.1 is out of range: it must be finite and >= 0"),
            (lambda p: A.find_domains(p, 1.0, phi0=1.5),
             "phi0 = 1.5 is out of range: the relaxed network fraction must satisfy 0 < phi0 <= 1"),
            (lambda p: A.domain_areas(p, 1.0, frame="lab"),
             "frame = 'lab' is not a frame: choose 'current' or 'reference'"),
            (lambda p: A.euler_characteristic(p),
             "mask has dtype float64: it must be a boolean array"),
            (lambda p: A.analyse(xr.Dataset({"phi": (("time", "x"), p)})),
             "ds['phi'] has dims ('time', 'x'): a 2D run has phi(time, X, Y) (a 1D run, "
             "phi(time, x), goes to gelphase.analysis.analyse)"),
        ],
    )
    def test_message(self, call, message):
        with pytest.raises(ParameterError, match=f"^{re.escape(message)}$"):
            call(self.phi)

    def test_threshold_out_of_range_in_a_run_names_the_time(self):
        ds = synthetic_run([self.phi, 0.4 + 0.5 * (self.phi - 0.4)], [0.0, 1.0])
        with pytest.raises(ParameterError, match=re.escape(
                "at time index 1: threshold = 0.25 is out of range: it must lie within the range "
                "of phi, [0.3, 0.5]")):
            A.analyse(ds, threshold=0.25)
