"""Tests of gelphase.analysis on synthetic profiles with known answers."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from gelphase.analysis import (
    Droplet,
    analyse,
    arrest_time,
    final_intervals,
    coarsening_exponent,
    DROPLET_DEPTH,
    droplet_count,
    droplet_mask,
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
        # a separating point at 0.45 (>= threshold + depth) still separates them ...
        phi[15] = 0.45
        assert droplet_count(phi, 0.4, depth=0.05) == 2
        # ... one at 0.43 is not a domain of the continuous phase: one droplet of 11 points
        phi[15] = 0.43
        assert droplet_count(phi, 0.4, depth=0.0) == 2
        (one,) = find_droplets(phi, DX, 0.4)
        assert (one.start, one.end, one.n_points) == (10, 20, 11)
        assert one.size == pytest.approx(11 * DX)
        # a threshold above the separating point merges them under any depth
        phi[15] = 0.45
        (merged,) = find_droplets(phi, DX, 0.5, depth=0.0)
        assert (merged.start, merged.end, merged.n_points) == (10, 20, 11)
        # 0.5 is crossed between 0.6 and 0.2 three quarters of a cell out from each end point
        assert merged.size == pytest.approx((10 + 0.75 + 0.75) * DX)

    def test_threshold_changes_the_answer(self):
        phi = np.full(N, HIGH)
        phi[50:60] = 0.2  # deep droplet
        phi[200:230] = 0.37  # shallow dip
        assert droplet_count(phi, 0.4, depth=0.0) == 2
        assert droplet_count(phi, 0.4) == 1  # the dip is not 0.05 deep
        assert droplet_count(phi, 0.4, depth=0.02) == 2
        for depth in (0.0, 0.05):
            assert droplet_count(phi, 0.3, depth=depth) == 1
            assert droplet_count(phi, 0.1, depth=depth) == 0
            assert droplet_count(phi, 0.7, depth=depth) == 0  # all below: no interface, no droplet
        # one threshold per profile of a history
        history = np.stack([phi, phi, phi])
        assert list(droplet_count(history, [0.4, 0.3, 0.1], depth=0.0)) == [2, 1, 0]
        assert list(droplet_count(history, [0.4, 0.3, 0.1])) == [1, 1, 0]
        # a point exactly at the threshold is outside
        assert droplet_count(phi, 0.37, depth=0.0) == 1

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

    @pytest.mark.parametrize("depth", [0.0, 0.05, 0.15])
    def test_history_equals_per_time_calls(self, depth):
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
            counts = droplet_count(history, thr, depth=depth)
            means = mean_droplet_size(history, DX, thr, depth=depth)
            totals = total_droplet_size(history, DX, thr, depth=depth)
            sizes = droplet_sizes(history, DX, thr, depth=depth)
            mask = droplet_mask(history, thr, depth=depth)
            assert counts.shape == (len(history),) and mask.shape == history.shape
            for k, (row, t) in enumerate(zip(history, per_row)):
                drops = find_droplets(row, DX, t, depth=depth)
                assert counts[k] == droplet_count(row, t, depth=depth) == len(drops)
                np.testing.assert_allclose(sizes[k], [d.size for d in drops], rtol=1e-12)
                np.testing.assert_allclose(totals[k], sum(d.size for d in drops), rtol=1e-12)
                np.testing.assert_allclose(
                    means[k], mean_droplet_size(row, DX, t, depth=depth), rtol=1e-12
                )
                assert mask[k].sum() == sum(d.n_points for d in drops)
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


# --------------------------------------------------------------------------- droplet definition
def plain_runs(phi: np.ndarray, thr: float) -> list[tuple[int, int]]:
    """(first, last) points of the maximal periodic runs with phi < thr: the plain criterion."""
    below = phi < thr
    n = phi.size
    if below.all() or not below.any():
        return []
    first_out = int(np.flatnonzero(~below)[0])
    runs, start = [], None
    for k in range(first_out, first_out + n + 1):
        j = k % n
        if below[j] and start is None:
            start = j
        elif not below[j] and start is not None:
            runs.append((start, (k - 1) % n))
            start = None
    return sorted(runs)


def schmitt_droplets(phi: np.ndarray, thr: float, depth: float) -> list[tuple[int, int]]:
    """The droplet definition written as a loop: a hysteresis walk around the periodic grid."""
    n = phi.size
    deep, high = phi < thr - depth, phi >= thr + depth
    if depth == 0:
        deep, high = phi < thr, phi >= thr
    if not deep.any() or not high.any():
        return []
    origin = int(np.flatnonzero(high)[0])
    drops, inside, left = [], False, 0
    for k in range(origin, origin + n + 1):
        if not inside and deep[k % n]:
            inside, left = True, k
            while not high[(left - 1) % n]:  # back to the last point of the continuous phase,
                left -= 1
            while phi[left % n] >= thr:  # then forward to the outermost crossing
                left += 1
        elif inside and high[k % n]:
            inside, right = False, k - 1
            while phi[right % n] >= thr:  # back to the last point below the threshold
                right -= 1
            drops.append((left % n, right % n))
    return sorted(drops)


def noisy(amplitude: float, n: int = N, seed: int = 0, mean: float = 0.4) -> np.ndarray:
    """A uniform state with white noise, mean removed (the simulator's initial condition)."""
    noise = amplitude * np.random.default_rng(seed).standard_normal(n)
    return mean + noise - noise.mean()


class TestDropletDefinition:
    @pytest.mark.parametrize("amplitude", [1e-3, 1e-2])
    @pytest.mark.parametrize("n", [N, 20_000])
    def test_noisy_uniform_state_has_no_droplet(self, amplitude, n):
        history = np.stack([noisy(amplitude, n, seed) for seed in range(5)])
        assert np.all(droplet_count(history, 0.4) == 0)
        assert np.all(droplet_count(history) == 0)  # threshold: each profile's mean
        assert np.all(np.isnan(mean_droplet_size(history, DX, 0.4)))
        assert np.all(total_droplet_size(history, DX, 0.4) == 0.0)
        assert not droplet_mask(history, 0.4).any()
        assert find_droplets(history[0], DX, 0.4) == []
        assert np.isnan(pattern_length(droplet_count(history[0], 0.4), n * DX))
        # what the plain criterion (depth 0) makes of it: N/4 "droplets" of white noise
        assert np.all(np.abs(droplet_count(history, 0.4, depth=0.0) / n - 0.25) < 0.02)

    def test_noisy_uniform_run_analyses_to_no_droplet(self):
        ds = synthetic_run()
        ds["phi"] = (("time", "x"), np.stack([noisy(a, seed=s) for s, a in
                                              enumerate([1e-3, 1e-3, 1e-2, 1e-2, 3e-3])]))
        out = analyse(ds)
        np.testing.assert_array_equal(out["droplet_count"], 0)
        assert np.isnan(out["mean_droplet_size"]).all() and np.isnan(out["pattern_length"]).all()
        assert out.attrs["droplet_depth"] == DROPLET_DEPTH == 0.05
        assert (analyse(ds, depth=0.0)["droplet_count"] > N / 5).all()

    @pytest.mark.parametrize("noise", [0.0, 1e-2])
    def test_tanh_droplet_across_the_boundary_is_one(self, noise):
        # interfaces at x = L - 20.3 and x = 14.6: the droplet contains x = 0 = L
        width, x_left, x_right = 2.0, L - 20.3, 14.6
        size = (x_right - x_left) % L
        centre = (x_left + size / 2) % L
        u = (X - centre + L / 2) % L - L / 2  # periodic signed distance from the centre
        phi = 0.4 - 0.3 * np.tanh((u + size / 2) / width) * np.tanh((size / 2 - u) / width)
        phi = phi + noise * np.random.default_rng(5).standard_normal(N)
        (d,) = find_droplets(phi, DX, 0.4)
        assert d.end < d.start  # it wraps
        assert droplet_count(phi, 0.4) == 1
        # noise of 1e-2 moves a crossing by ~ noise / slope = 0.01 / (0.3 / width) ~ 0.07
        assert d.size == pytest.approx(size, abs=0.01 if noise == 0 else 0.5)
        assert d.center == pytest.approx(centre, abs=0.01 if noise == 0 else 0.5)
        # the same profile shifted off the boundary: one droplet of the same size
        (e,) = find_droplets(np.roll(phi, 100), DX, 0.4)
        assert e.start < e.end and e.size == pytest.approx(d.size, rel=1e-12)
        assert mean_droplet_size(phi, DX, 0.4) == pytest.approx(d.size)

    def test_noise_inside_a_droplet_does_not_split_it(self):
        clean = tanh_droplet(60.0, 120.0, 2.0)
        phi = clean + 0.02 * np.random.default_rng(2).standard_normal(N)
        # three interior points poke above the threshold (by less than the depth)
        spikes = [150, 180, 205]
        phi[spikes] = [0.41, 0.44, 0.42]
        assert droplet_count(phi, 0.4, depth=0.0) >= 4  # the plain criterion splits it
        (d,) = find_droplets(phi, DX, 0.4)
        assert d.size == pytest.approx(60.0, abs=0.5)
        assert droplet_mask(phi, 0.4)[spikes].all()
        # a spike reaching threshold + depth is a (very thin) continuous-phase domain: it splits
        phi[180] = 0.46
        assert droplet_count(phi, 0.4) == 2

    def test_noisy_interfaces_give_one_droplet_each(self):
        phi = tanh_droplet(60.0, 120.0, 2.0) + tanh_droplet(150.0, 170.0, 2.0) - 0.7
        # noise at the crossings: extra sub-runs on both sides of both interfaces
        for centre in (60.0, 120.0, 150.0, 170.0):
            i = int(round(centre / DX))
            phi[i - 3:i + 4] = 0.4 + 0.01 * np.array([1, -1, 1, -1, 1, -1, 1])
        assert droplet_count(phi, 0.4, depth=0.0) > 2
        drops = find_droplets(phi, DX, 0.4)
        assert len(drops) == 2
        # each droplet extends to its outermost crossing: within the noisy stretch of 7 points
        for d, (xl, xr) in zip(drops, [(60.0, 120.0), (150.0, 170.0)]):
            assert abs(d.left - xl) <= 3.5 * DX and abs(d.right - xr) <= 3.5 * DX

    @pytest.mark.parametrize("amplitude, expected", [(0.03, 0), (0.049, 0), (0.06, 1), (0.3, 1)])
    def test_shallow_dips_are_not_droplets(self, amplitude, expected):
        # a Gaussian dip of the given depth in an otherwise phase-separated profile
        phi = tanh_droplet(20.0, 40.0, 2.0)
        phi = phi - amplitude * np.exp(-((X - 120.0) ** 2) / (2 * 4.0**2))
        phi[(X > 100) & (X < 140)] -= 0.3  # lower the continuous phase there to 0.4
        assert droplet_count(phi, 0.4) == 1 + expected
        assert droplet_count(phi, 0.4, depth=0.0) == 2
        assert droplet_count(phi, 0.4, depth=0.02) == 2

    def test_continuous_phase_between_droplets_must_be_a_domain(self):
        two = steps([(100, 140), (142, 180)])
        for bridge, merged in [(0.42, True), (0.449, True), (0.45, False), (0.6, False)]:
            phi = two.copy()
            phi[140:142] = bridge
            drops = find_droplets(phi, DX, 0.4)
            assert len(drops) == (1 if merged else 2)
            if merged:
                assert (drops[0].start, drops[0].end) == (100, 179)

    def test_state_switches_across_the_boundary(self):
        # the deep point that opens the droplet is after x = 0, the noisy sub-run before it
        phi = np.full(N, HIGH)
        phi[N - 4:] = [0.39, 0.41, 0.38, 0.39]
        phi[:10] = 0.2
        (d,) = find_droplets(phi, DX, 0.4)
        assert (d.start, d.end, d.n_points) == (N - 4, 9, 14)
        assert droplet_count(phi, 0.4, depth=0.0) == 2

    def test_only_one_phase_beyond_the_band_has_no_droplet(self):
        deep_only = np.full(N, 0.38)
        deep_only[10:20] = 0.2  # deep, but nothing reaches threshold + depth
        high_only = np.full(N, 0.42)
        high_only[10:20] = 0.7
        for phi in (deep_only, high_only):
            assert droplet_count(phi, 0.4) == 0 and find_droplets(phi, DX, 0.4) == []
            assert np.isnan(mean_droplet_size(phi, DX, 0.4))
        assert droplet_count(deep_only, 0.4, depth=0.0) == 0  # all below: no interface

    @pytest.mark.parametrize("seed", range(6))
    def test_vectorised_definition_matches_the_loop(self, seed):
        rng = np.random.default_rng(seed)
        k = rng.integers(1, 25, size=3)
        phi = 0.4 + sum(rng.uniform(0.02, 0.15) * np.sin(2 * np.pi * m * X / L + rng.uniform(0, 7))
                        for m in k) + rng.uniform(0.002, 0.03) * rng.standard_normal(N)
        phi = np.roll(phi, int(rng.integers(N)))
        for depth in (0.0, 0.01, 0.05, 0.1):
            got = [(d.start, d.end) for d in find_droplets(phi, DX, 0.4, depth=depth)]
            assert got == schmitt_droplets(phi, 0.4, depth)
            assert droplet_count(phi, 0.4, depth=depth) == len(got)
        # depth 0 is the plain criterion
        assert [(d.start, d.end) for d in find_droplets(phi, DX, 0.4, depth=0.0)] == \
            plain_runs(phi, 0.4)

    @pytest.mark.parametrize("depth", [-0.1, np.nan, np.inf])
    def test_bad_depth(self, depth):
        for call in (lambda: droplet_count(np.ones(N), 0.4, depth=depth),
                     lambda: find_droplets(np.ones(N), DX, 0.4, depth=depth),
                     lambda: analyse(synthetic_run(), depth=depth)):
            with pytest.raises(ValueError, match="depth"):
                call()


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

    def test_final_intervals_span_the_last_decade(self):
        assert final_intervals(self.times) == 1  # from 1e3 to 1e4
        assert final_intervals(self.times, decades=2.0) == 2
        assert final_intervals(self.times, decades=10.0) == 5  # shorter than that: all of them
        five_per_decade = np.concatenate(([0.0], 10.0 ** np.arange(-2.0, 5.01, 0.2)))
        assert final_intervals(five_per_decade) == 5
        assert final_intervals([0.0, 20.0]) == 1
        # a count that held over the last output interval only is not arrested over the decade
        counts = np.r_[np.full(five_per_decade.size - 3, 9), [8, 7, 7]]
        assert arrest_time(five_per_decade, counts) == five_per_decade[-2]
        assert np.isnan(arrest_time(five_per_decade, counts,
                                    min_intervals=final_intervals(five_per_decade)))
        with pytest.raises(ValueError, match=r"decades = 0.0 is out of range: it must be > 0"):
            final_intervals(self.times, decades=0.0)
        with pytest.raises(ValueError, match=r"times \(shape \(1,\)\) must be a series of at least 2"):
            final_intervals([1.0])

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


# --------------------------------------------------------------------------- simulated runs
SIMULATED = {
    # reference problems B1 (non-local) and B3 (local) on a small domain
    "nonlocal": (dict(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), 30.0),
    "local": (dict(phi_mean=0.4, chi=2.5, G=0.01, K=0.01, ell=0.0), 300.0),
}


@pytest.fixture(scope="module", params=sorted(SIMULATED))
def simulated(request):
    from gelphase import Parameters, simulate

    params, before_onset = SIMULATED[request.param]
    times = np.concatenate([[0.0], np.logspace(0, 4, 41)])
    ds = simulate(Parameters(**params), L=200.0, dx=0.5, times=times, seed=1, progress=False)
    return ds, before_onset


def test_simulated_run_counts_no_noise_and_every_domain(simulated):
    ds, before_onset = simulated
    t = ds["time"].values
    phi = ds["phi"].values
    new = droplet_count(phi, 0.4)
    old = droplet_count(phi, 0.4, depth=0.0)
    # the simulator's own diagnostics use the same definition
    np.testing.assert_array_equal(ds["droplet_count"].values, new)
    np.testing.assert_array_equal(analyse(ds)["droplet_count"].values, new)
    # before the onset: the plain criterion counts the noise (~N/4 at t = 0), droplets are none
    early = t <= before_onset
    assert old[0] > 80 and np.all(old[early] > 10)
    assert np.all(new[early] == 0)
    assert np.isnan(ds["mean_droplet_size"].values[early]).all()
    # phase separated: both definitions agree (a coalescence in progress, two droplets joined
    # by a bridge of the continuous phase below threshold + depth, may differ by one or two)
    separated = np.flatnonzero(new > 0)[0] + np.argmax(old[new > 0] == new[new > 0])
    assert np.all(np.abs(old[separated:] - new[separated:]) <= 2)
    late = slice(-4, None)
    np.testing.assert_array_equal(new[late], old[late])
    assert np.all(new[late] >= 5)
    np.testing.assert_allclose(mean_droplet_size(phi[late], DX, 0.4),
                               mean_droplet_size(phi[late], DX, 0.4, depth=0.0), rtol=1e-12)
