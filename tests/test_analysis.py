"""Tests of gelphase.analysis on synthetic profiles with known answers."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from gelphase.analysis import (
    Droplet,
    analyse,
    arrest_time,
    coarsening_exponent,
    droplet_count,
    droplet_sizes,
    find_droplets,
    is_arrested,
    mean_droplet_size,
    pattern_length,
    peak_wavelength,
    peak_wavenumber,
    structure_factor,
    total_droplet_size,
)

DX = 0.5
N = 400
L = N * DX
X = np.arange(N) * DX
LOW, HIGH = 0.2, 0.6  # step profiles: threshold 0.4 lies half way, so each a = b = 1/2


def steps(inside: list[tuple[int, int]], n: int = N) -> np.ndarray:
    """Profile HIGH with LOW on the index ranges [i, j) given (wrapping allowed via negatives)."""
    phi = np.full(n, HIGH)
    for i, j in inside:
        phi[np.arange(i, j) % n] = LOW
    return phi


def tanh_droplet(x_left: float, x_right: float, width: float) -> np.ndarray:
    """Droplet whose profile crosses 0.4 exactly at x_left and x_right (0.1 inside, 0.7 outside)."""
    return 0.4 - 0.3 * np.tanh((X - x_left) / width) * np.tanh((x_right - X) / width)


# --------------------------------------------------------------------------- droplets
class TestFindDroplets:
    def test_wrap_around_droplet_counted_once_with_right_size(self):
        phi = steps([(-5, 5)])  # points 395..399 and 0..4
        (d,) = find_droplets(phi, DX, 0.4)
        assert (d.start, d.end, d.n_points) == (395, 4, 10)
        # 10 points, interfaces half way between the last outside and first inside point
        assert d.size == pytest.approx(10 * DX)
        assert d.left == pytest.approx(395 * DX - DX / 2)
        assert d.right == pytest.approx(4 * DX + DX / 2)
        assert d.center == pytest.approx(L - DX / 2)
        assert droplet_count(phi, 0.4) == 1
        # same droplet shifted off the boundary: identical size and count
        shifted = np.roll(phi, 20)
        (e,) = find_droplets(shifted, DX, 0.4)
        assert (e.start, e.end, e.n_points) == (15, 24, 10)
        assert e.size == pytest.approx(d.size)
        assert e.center == pytest.approx(d.center + 20 * DX - L)

    def test_wrap_around_with_other_droplets(self):
        phi = steps([(-3, 4), (100, 130), (250, 251)])
        drops = find_droplets(phi, DX, 0.4)
        assert [(d.start, d.end, d.n_points) for d in drops] == [
            (100, 129, 30),
            (250, 250, 1),
            (397, 3, 7),
        ]
        assert droplet_sizes(phi, DX, 0.4) == pytest.approx([15.0, 0.5, 3.5])
        assert droplet_count(phi, 0.4) == 3

    def test_adjacent_droplets_separated_by_one_point(self):
        phi = steps([(10, 15), (16, 21)])
        drops = find_droplets(phi, DX, 0.4)
        assert [(d.start, d.end, d.n_points) for d in drops] == [(10, 14, 5), (16, 20, 5)]
        assert droplet_count(phi, 0.4) == 2
        # the separating point is the only one at 0.45: a threshold above it merges them
        phi[15] = 0.45
        assert droplet_count(phi, 0.4) == 2
        (merged,) = find_droplets(phi, DX, 0.5)
        assert (merged.start, merged.end, merged.n_points) == (10, 20, 11)
        # 0.5 is crossed between 0.6 and 0.2 three quarters of a cell out from each end point
        assert merged.size == pytest.approx((10 + 0.75 + 0.75) * DX)

    def test_threshold_changes_the_answer(self):
        phi = np.full(N, HIGH)
        phi[50:60] = 0.2  # deep droplet
        phi[200:230] = 0.35  # shallow droplet
        assert droplet_count(phi, 0.4) == 2
        assert droplet_count(phi, 0.3) == 1
        assert droplet_count(phi, 0.1) == 0
        assert droplet_count(phi, 0.7) == 0  # everything below: no interface, no droplet
        # one threshold per profile of a history
        history = np.stack([phi, phi, phi])
        assert list(droplet_count(history, [0.4, 0.3, 0.1])) == [2, 1, 0]
        # a point exactly at the threshold is outside
        assert droplet_count(phi, 0.35) == 1

    def test_no_droplet(self):
        phi = 0.5 + 0.05 * np.sin(2 * np.pi * 3 * X / L)
        assert find_droplets(phi, DX, 0.4) == []
        assert droplet_count(phi, 0.4) == 0
        assert np.isnan(mean_droplet_size(phi, DX, 0.4))
        assert total_droplet_size(phi, DX, 0.4) == 0.0
        assert droplet_sizes(phi, DX, 0.4).size == 0
        assert np.isnan(pattern_length(droplet_count(phi, 0.4), L))

    @pytest.mark.parametrize("threshold", [None, 0.3, 0.4, 0.5])
    def test_uniform_profile_has_no_droplet(self, threshold):
        phi = np.full(N, 0.4)
        assert droplet_count(phi, threshold) == 0
        assert find_droplets(phi, DX, threshold) == []
        assert np.isnan(mean_droplet_size(phi, DX, threshold))
        assert total_droplet_size(phi, DX, threshold) == 0.0

    def test_tanh_droplet_size_matches_analytic_width(self):
        # Linear interpolation of the crossing at a tanh interface (an inflection point) errs by
        # at most ~ dx^3 / (4 w^2) per interface; the point count alone errs by up to dx.
        width = 2.0
        bound = DX**3 / (4 * width**2)
        naive_errors = []
        for offset in np.linspace(0.0, 1.0, 11):
            x_left, x_right = 60.0 + offset * DX, 123.3 + 0.7 * offset * DX
            phi = tanh_droplet(x_left, x_right, width)
            (d,) = find_droplets(phi, DX, 0.4)
            assert d.size == pytest.approx(x_right - x_left, abs=bound)
            assert d.left == pytest.approx(x_left, abs=bound)
            assert d.right == pytest.approx(x_right, abs=bound)
            assert mean_droplet_size(phi, DX, 0.4) == pytest.approx(d.size, rel=1e-12)
            naive_errors.append(abs(d.n_points * DX - (x_right - x_left)))
        assert max(naive_errors) > 20 * bound

    def test_size_is_continuous_in_the_data(self):
        # moving an interface by a tiny amount changes the size by a tiny amount
        sizes = [
            find_droplets(tanh_droplet(60.0, 100.0 + s, 2.0), DX, 0.4)[0].size
            for s in np.linspace(0.2, 0.3, 21)  # crosses the grid point x = 100.25
        ]
        assert np.max(np.abs(np.diff(sizes))) < 0.01

    def test_history_equals_per_time_calls(self):
        rng = np.random.default_rng(3)
        history = np.stack(
            [
                0.4 + 0.2 * np.sin(2 * np.pi * k * X / L + rng.uniform(0, 2 * np.pi))
                + 0.05 * np.sin(2 * np.pi * 3 * k * X / L) + 0.01 * rng.standard_normal(N)
                for k in (1, 2, 5, 9, 13, 20)
            ]
            + [np.full(N, 0.4), np.full(N, 0.6)]
        )
        thresholds = 0.4 + 0.01 * np.arange(len(history))
        for thr in (None, 0.4, thresholds):
            per_row = thr if thr is not None and np.ndim(thr) else [thr] * len(history)
            counts = droplet_count(history, thr)
            means = mean_droplet_size(history, DX, thr)
            totals = total_droplet_size(history, DX, thr)
            sizes = droplet_sizes(history, DX, thr)
            assert counts.shape == (len(history),)
            for k, (row, t) in enumerate(zip(history, per_row)):
                drops = find_droplets(row, DX, t)
                assert counts[k] == droplet_count(row, t) == len(drops)
                np.testing.assert_allclose(sizes[k], [d.size for d in drops], rtol=1e-12)
                np.testing.assert_allclose(totals[k], sum(d.size for d in drops), rtol=1e-12)
                np.testing.assert_allclose(means[k], mean_droplet_size(row, DX, t), rtol=1e-12)
        assert counts[0] >= 1 and counts[5] >= 15  # the profiles do contain droplets

    def test_grid_point_sizes(self):
        phi = steps([(10, 25)])
        assert droplet_sizes(phi, DX, 0.4, interpolate=False) == pytest.approx([15 * DX])
        assert total_droplet_size(phi, DX, 0.5, interpolate=False) == pytest.approx(15 * DX)
        assert isinstance(find_droplets(phi, DX, 0.4)[0], Droplet)

    def test_pattern_length(self):
        np.testing.assert_array_equal(
            pattern_length([0, 1, 4, 8], 100.0), [np.nan, 100.0, 25.0, 12.5]
        )

    def test_rejects_bad_input(self):
        with pytest.raises(ValueError):
            find_droplets(np.zeros((2, 5)), DX)
        with pytest.raises(ValueError):
            droplet_count(0.3)


# --------------------------------------------------------------------------- structure factor
class TestStructureFactor:
    def test_normalisation(self):
        amplitude, m = 0.1, 25
        q, S = structure_factor(0.4 + amplitude * np.cos(2 * np.pi * m * X / L), DX)
        assert q.shape == S.shape == (N // 2 + 1,)
        assert q[m] == pytest.approx(2 * np.pi * m / L)
        assert S[m] == pytest.approx(N * amplitude**2 / 4)
        assert np.delete(S, m).max() < 1e-20
        # white noise of variance v: <S> = v (2048 modes, relative scatter ~ 2 %)
        noise = 0.03 * np.random.default_rng(1).standard_normal(4096)
        assert structure_factor(noise, DX)[1][1:].mean() == pytest.approx(0.03**2, rel=0.1)

    @pytest.mark.parametrize("refine", ["parabolic", "sinc", "none"])
    def test_integer_periods_exact(self, refine):
        phi = 0.4 + 0.1 * np.sin(2 * np.pi * 25 * X / L + 0.7)
        assert peak_wavelength(phi, DX, refine) == pytest.approx(L / 25, rel=1e-12)
        assert peak_wavenumber(phi, DX, refine) == pytest.approx(2 * np.pi * 25 / L, rel=1e-12)

    @pytest.mark.parametrize("phase", np.linspace(0, np.pi, 7))
    def test_non_integer_periods_sinc(self, phase):
        # m = 40.3 periods over L. The ratio estimator is exact for one complex line; the mirror
        # line at -q perturbs it by at most ~1/m bins (scan over phases: 0.87/m at m = 5..20),
        # i.e. a relative wavelength error below 1/m^2 = 6e-4.
        m = 40.3
        phi = 0.4 + 0.1 * np.sin(2 * np.pi * m * X / L + phase)
        assert peak_wavelength(phi, DX, "sinc") == pytest.approx(L / m, rel=1 / m**2)
        # parabolic interpolation of a single sharp line is biased but stays within half a bin
        n_parabolic = L / peak_wavelength(phi, DX, "parabolic")
        assert abs(n_parabolic - m) <= 0.5
        assert L / peak_wavelength(phi, DX, "none") == pytest.approx(40)

    def test_broad_peak_parabolic(self):
        # S is a Gaussian of width 4 modes centred between modes: parabolic refinement through
        # three modes recovers its centre to ~3e-3 modes (asymmetry of the Gaussian's tails)
        centre, width = 30.37, 4.0
        n = np.arange(N // 2 + 1)
        target = np.exp(-((n - centre) ** 2) / (2 * width**2))
        target[0] = 0.0
        phi = 0.4 + 0.01 * np.fft.irfft(np.sqrt(target * N), n=N)
        assert L / peak_wavelength(phi, DX) == pytest.approx(centre, abs=0.01)
        assert L / peak_wavelength(phi, DX, "none") == pytest.approx(30)

    def test_vectorised_over_time_and_uniform_is_nan(self):
        rows = [
            0.4 + 0.1 * np.sin(2 * np.pi * m * X / L) for m in (3, 7.5, 12, 40.3)
        ] + [np.full(N, 0.4)]
        history = np.stack(rows)
        for refine in ("parabolic", "sinc", "none"):
            together = peak_wavelength(history, DX, refine)
            separately = [peak_wavelength(r, DX, refine) for r in rows]
            np.testing.assert_array_equal(together, separately)
        assert np.isnan(together[-1])
        assert together[0] == pytest.approx(L / 3)

    def test_single_domain_peak_at_first_mode(self):
        phi = steps([(0, N // 2)])
        assert peak_wavelength(phi, DX) == pytest.approx(L)

    def test_unknown_refinement(self):
        with pytest.raises(ValueError, match="refine"):
            peak_wavenumber(np.sin(2 * np.pi * 4 * X / L), DX, "cubic")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- arrest
class TestArrest:
    times = np.array([0.0, 1.0, 10.0, 100.0, 1e3, 1e4])

    def test_arrested(self):
        counts = [40, 30, 20, 12, 12, 12]
        assert arrest_time(self.times, counts) == 100.0
        assert is_arrested(self.times, counts) is True

    def test_never_arrested(self):
        counts = [40, 30, 20, 12, 12, 11]
        assert np.isnan(arrest_time(self.times, counts))
        assert is_arrested(self.times, counts) is False

    def test_arrested_from_the_start(self):
        assert arrest_time(self.times, [7] * 6) == 0.0

    def test_change_and_return_counts_as_change(self):
        assert arrest_time(self.times, [40, 12, 13, 12, 12, 12]) == 100.0

    def test_min_intervals(self):
        counts = [40, 30, 20, 20, 12, 12]
        assert arrest_time(self.times, counts) == 1e3
        assert np.isnan(arrest_time(self.times, counts, min_intervals=2))
        assert arrest_time(self.times, [40, 30, 20, 12, 12, 12], min_intervals=2) == 100.0
        with pytest.raises(ValueError):
            arrest_time(self.times, counts, min_intervals=0)

    def test_tolerance_for_ensemble_means(self):
        means = [40.0, 30.2, 20.01, 20.0, 20.03, 20.0]
        assert np.isnan(arrest_time(self.times, means))  # 20.03 -> 20.0 over the last interval
        assert arrest_time(self.times, means, tolerance=0.05) == 10.0

    def test_vectorised_over_runs(self):
        runs = np.array(
            [[40, 30, 20, 12, 12, 12], [40, 30, 20, 12, 12, 11], [7, 7, 7, 7, 7, 7]]
        )
        np.testing.assert_array_equal(arrest_time(self.times, runs), [100.0, np.nan, 0.0])
        np.testing.assert_array_equal(is_arrested(self.times, runs), [True, False, True])

    def test_shape_mismatch(self):
        with pytest.raises(ValueError):
            arrest_time(self.times, [1, 2, 3])

    def test_coarsening_exponent(self):
        t = np.logspace(0, 6, 13)
        assert coarsening_exponent(t, 3 * t**0.25) == pytest.approx(0.25)
        values = np.where(t < 1e3, t**0.5, 1e3**0.5)
        assert coarsening_exponent(t, values, t_max=1e3) == pytest.approx(0.5)
        assert coarsening_exponent(t, values, t_min=1e3) == pytest.approx(0.0, abs=1e-12)
        assert np.isnan(coarsening_exponent([0.0, 1.0], [1.0, 2.0]))


# --------------------------------------------------------------------------- analyse
def synthetic_run() -> xr.Dataset:
    """Uniform, then 8, 4, 4 equal droplets of 20, 40, 40 points, then 1 domain."""
    profiles = [
        np.full(N, 0.4),
        steps([(50 * k, 50 * k + 20) for k in range(8)]),
        steps([(100 * k - 10, 100 * k + 30) for k in range(4)]),  # first one wraps
        steps([(100 * k - 10, 100 * k + 30) for k in range(4)]),
        steps([(0, 160)]),
    ]
    times = np.array([0.0, 1.0, 10.0, 100.0, 1000.0])
    return xr.Dataset(
        {
            "phi": (("time", "x"), np.stack(profiles)),
            "sigma": (("time", "x"), 0.01 * np.stack(profiles)),
            "free_energy": ("time", np.array([0.0, -1.0, -2.0, -2.5, -3.0])),
            "mass": ("time", np.full(5, 0.4 * L)),
        },
        coords={"time": times, "x": X},
        attrs={"L": L, "dx": DX, "phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01,
               "ell": 2.0, "phi0": 1.0, "flux": "A", "stress": "paper"},
    )


class TestAnalyse:
    def test_values_and_dims(self):
        ds = synthetic_run()
        out = analyse(ds)
        for name in ("droplet_count", "mean_droplet_size", "pattern_length", "peak_wavelength",
                     "peak_wavenumber", "free_energy", "mass"):
            assert out[name].dims == ("time",), name
        np.testing.assert_array_equal(out["time"], ds["time"])
        np.testing.assert_array_equal(out["droplet_count"], [0, 8, 4, 4, 1])
        assert out["droplet_count"].dtype.kind == "i"
        np.testing.assert_allclose(
            out["mean_droplet_size"], [np.nan, 20 * DX, 40 * DX, 40 * DX, 160 * DX]
        )
        np.testing.assert_allclose(out["pattern_length"], [np.nan, L / 8, L / 4, L / 4, L])
        # equally spaced equal droplets: the fundamental of the square wave, exactly
        np.testing.assert_allclose(
            out["peak_wavelength"], [np.nan, L / 8, L / 4, L / 4, L], rtol=1e-12
        )
        np.testing.assert_allclose(out["peak_wavenumber"], 2 * np.pi / out["peak_wavelength"])
        np.testing.assert_array_equal(out["free_energy"], ds["free_energy"])
        np.testing.assert_array_equal(out["mass"], ds["mass"])
        for key, value in ds.attrs.items():
            assert out.attrs[key] == value
        assert out.attrs["threshold"] == 0.4

    def test_threshold_and_inferred_grid(self):
        ds = synthetic_run()
        ds.attrs = {}  # dx from x, L = N dx, threshold = spatial mean at each time
        ds = ds.drop_vars(["free_energy", "mass"])
        out = analyse(ds)
        np.testing.assert_array_equal(out["droplet_count"], [0, 8, 4, 4, 1])
        np.testing.assert_allclose(out["pattern_length"], [np.nan, L / 8, L / 4, L / 4, L])
        assert "free_energy" not in out
        # a threshold below the low phase sees no droplets at all
        low = analyse(synthetic_run(), threshold=0.1)
        np.testing.assert_array_equal(low["droplet_count"], [0, 0, 0, 0, 0])
        assert low.attrs["threshold"] == 0.1

    def test_arrest_of_analysed_run(self):
        out = analyse(synthetic_run())
        # the count changes from 4 to 1 over the last interval: not arrested
        assert np.isnan(arrest_time(out["time"], out["droplet_count"]))
        assert arrest_time(out["time"][:4], out["droplet_count"][:4]) == 10.0
