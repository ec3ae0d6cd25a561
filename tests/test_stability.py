"""Tests of gelphase.stability: closed forms against brute force, limits, the linearisation of
the non-linear model, and vectorisation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from gelphase import ParameterError, Parameters
from gelphase import stability as st

COMBOS = [(f, s) for f in ("A", "B") for s in ("paper", "variational")]


# ------------------------------------------------------------------------------- helpers
def random_parameters(rng: np.random.Generator, flux: str, stress: str, n: int) -> list:
    """Random states spread over all four cases (chi drawn around the case boundaries)."""
    out = []
    while len(out) < n:
        pb = rng.uniform(0.05, 0.95)
        phi0 = rng.choice([1.0, rng.uniform(0.3, 1.0)])
        G = 10 ** rng.uniform(-3.5, -0.5)
        K = rng.choice([G, 10 ** rng.uniform(-3.5, -0.5)])
        ell = rng.choice([0.0, rng.uniform(0.2, 8.0)])
        p = Parameters(pb, 2.0, G, K, ell, phi0, flux, stress)
        lm, pat, mac = (float(f(p)) for f in (st.chi_local_maximum, st.chi_spinodal_patterned,
                                              st.chi_spinodal_macroscopic))
        width = mac - lm + 0.1
        # one of the (up to) four case regions, chosen at random, then chi inside it
        regions = [(lm - width, lm), (lm, pat), (pat, mac), (mac, mac + width)]
        regions = [r for r in regions if r[1] - r[0] > 1e-4]
        lo, hi = regions[rng.integers(len(regions))]
        chi = lo + rng.uniform(0.02, 0.98) * (hi - lo)
        out.append(p.replace(chi=float(chi)))
    return out


def reduced(p: Parameters, u):
    """h(u) = s / (C u), evaluated through growth_rate."""
    coef = st.dispersion_coefficients(p)
    u = np.asarray(u, dtype=float)
    return st.growth_rate(np.sqrt(u), p) / (coef.prefactor * u)


def brute_force(p: Parameters) -> dict:
    """Independent scan of s(k) on a fine grid, refined with scipy (no closed forms)."""
    coef = st.dispersion_coefficients(p)
    umax = max(float(coef.Df), 0.0) + float(coef.c2) / 27 + 1.0
    u = np.concatenate([np.geomspace(1e-10, 1e-3, 2000), np.linspace(1e-3, umax, 40001)[1:]])
    s = st.growth_rate(np.sqrt(u), p)
    res: dict = {}
    # interior local maxima of s
    imax = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:])) + 1
    if imax.size:
        i = imax[np.argmax(s[imax])]
        opt = minimize_scalar(
            lambda x: -st.growth_rate(np.sqrt(x), p),
            bounds=(u[i - 1], u[i + 1]),
            method="bounded",
            options={"xatol": 1e-14 * max(u[i], 1e-12)},
        )
        res["u_star"], res["s_max"] = opt.x, -opt.fun
    else:
        res["u_star"], res["s_max"] = 0.0, 0.0
    # band edges: sign changes of h
    h = s / (coef.prefactor * u)
    change = np.flatnonzero(np.sign(h[1:]) != np.sign(h[:-1]))
    edges = [brentq(lambda x: reduced(p, x), u[j], u[j + 1], xtol=1e-15, rtol=1e-14)
             for j in change]
    res["edges"] = edges
    # maximum of h (for spinodal checks)
    j = int(np.argmax(h))
    lo, hi = u[max(j - 1, 0)], u[min(j + 1, u.size - 1)]
    opt = minimize_scalar(lambda x: -reduced(p, x), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-14})
    res["h_max"] = max(-opt.fun, float(h.max()), float(coef.Df - coef.c1 - coef.c2))
    if s[0] > 0:
        res["case"] = 1
    elif np.any(s > 0):
        res["case"] = 2
    elif imax.size:
        res["case"] = 3
    else:
        res["case"] = 4
    return res


# --------------------------------------------------------------------- brute-force checks
@pytest.mark.parametrize("flux,stress", COMBOS)
def test_closed_forms_against_brute_force(flux, stress):
    rng = np.random.default_rng({"A": 1, "B": 2}[flux] * 10 + len(stress))
    cases_seen = set()
    for p in random_parameters(rng, flux, stress, 40):
        ref = brute_force(p)
        case = int(st.instability_case(p))
        cases_seen.add(case)
        assert case == ref["case"], p
        k_star, s_max = st.most_unstable_wavenumber(p)
        if case == 4:
            assert k_star == 0 and s_max == 0
        else:
            scale = abs(ref["s_max"]) + 1e-14
            assert s_max == pytest.approx(ref["s_max"], rel=1e-9, abs=1e-12 * scale)
            assert k_star**2 == pytest.approx(ref["u_star"], rel=2e-6)
        k1, k2 = st.unstable_band(p)
        if case <= 2:
            expected = ([0.0] if case == 1 else []) + ref["edges"]
            assert len(expected) == 2
            assert k1**2 == pytest.approx(expected[0], rel=1e-9, abs=1e-14)
            assert k2**2 == pytest.approx(expected[1], rel=1e-9)
            assert float(st.growth_rate(0.5 * (k1 + k2), p)) > 0
        else:
            assert np.isnan(k1) and np.isnan(k2) and not ref["edges"]
    assert cases_seen == {1, 2, 3, 4}


@pytest.mark.parametrize("flux,stress", COMBOS)
def test_spinodals_against_brute_force(flux, stress):
    """On chi_spinodal_patterned, max_u h = 0 (brute force); on the macroscopic one h(0) = 0;
    just above/below each boundary the case changes as documented."""
    rng = np.random.default_rng(7 + len(flux + stress))
    for p in random_parameters(rng, flux, stress, 25):
        chi_pat = float(st.chi_spinodal_patterned(p))
        chi_mac = float(st.chi_spinodal_macroscopic(p))
        chi_lm = float(st.chi_local_maximum(p))
        assert chi_lm <= chi_pat + 1e-12 <= chi_mac + 2e-12
        ref = brute_force(p.replace(chi=chi_pat))
        assert abs(ref["h_max"]) < 1e-9 * (1 + abs(chi_pat))
        assert float(reduced(p.replace(chi=chi_mac), 1e-16)) == pytest.approx(0.0, abs=1e-11)
        d = 1e-6
        assert st.instability_case(p.replace(chi=chi_mac + d)) == 1
        patterned = bool(st.has_patterned_spinodal(p))
        if patterned:
            assert chi_mac - chi_pat > 1e-9
            assert st.instability_case(p.replace(chi=chi_mac - d)) == 2
            assert st.instability_case(p.replace(chi=chi_pat + d)) == 2
            assert brute_force(p.replace(chi=chi_pat + d))["case"] == 2
            assert st.instability_case(p.replace(chi=chi_pat - d)) == 3
            assert brute_force(p.replace(chi=chi_pat - d))["case"] == 3
            if chi_pat - chi_lm > 1e-5:
                assert st.instability_case(p.replace(chi=chi_lm + d)) == 3
            assert st.instability_case(p.replace(chi=chi_lm - d)) == 4
            assert brute_force(p.replace(chi=chi_lm - d))["case"] == 4
        else:
            assert chi_pat == chi_mac == chi_lm
            assert st.instability_case(p.replace(chi=chi_mac - d)) == 4
            assert brute_force(p.replace(chi=chi_mac - d))["case"] == 4


@pytest.mark.parametrize("flux,stress", COMBOS)
def test_k_star_on_spinodals(flux, stress):
    """k* stays finite on the patterned spinodal and tends to 0 on the macroscopic one."""
    base = Parameters(0.4, 2.5, 0.02, 0.02, 2.0, 1.0, flux, stress)
    assert st.has_patterned_spinodal(base)
    chi_pat = st.chi_spinodal_patterned(base)
    k_on, s_on = st.most_unstable_wavenumber(base.replace(chi=chi_pat + 1e-10))
    assert k_on > 0.05 and abs(s_on) < 1e-9
    brute = brute_force(base.replace(chi=chi_pat))
    assert k_on**2 == pytest.approx(brute["u_star"], rel=1e-4)

    local = base.replace(ell=0.3)  # a^2 (c1 + 2 c2) < 1: onset on the macroscopic spinodal
    assert not st.has_patterned_spinodal(local)
    chi_mac = st.chi_spinodal_macroscopic(local)
    ks = [st.most_unstable_wavenumber(local.replace(chi=chi_mac + d))[0]
          for d in (1e-2, 1e-4, 1e-6)]
    assert ks[0] > ks[1] > ks[2] and ks[2] < 1e-2
    # k* ~ sqrt(chi - chi_spinodal): the ratio of successive values is 10
    assert ks[1] / ks[2] == pytest.approx(10.0, rel=1e-2)


@pytest.mark.parametrize("flux,stress", COMBOS)
def test_stiffness_spinodals(flux, stress):
    """G = K on each spinodal at given chi: consistent with the chi spinodals and brute force."""
    rng = np.random.default_rng(11)
    for _ in range(30):
        pb = rng.uniform(0.1, 0.9)
        phi0 = rng.choice([1.0, rng.uniform(0.3, 1.0)])
        ell = rng.choice([0.0, rng.uniform(0.2, 6.0)])
        r = rng.choice([1.0, rng.uniform(0.0, 3.0)])
        fh = 0.5 * (1 / pb + 1 / (1 - pb))
        chi = fh + rng.uniform(0.01, 1.0)
        kw = dict(phi_mean=pb, chi=chi, ell=ell, phi0=phi0, flux=flux, stress=stress)
        g_mac = st.stiffness_spinodal_macroscopic(kw, K_over_G=r)
        g_pat = st.stiffness_spinodal_patterned(kw, K_over_G=r)
        assert 0 < g_mac <= g_pat * (1 + 1e-12)
        pm = dict(kw, G=g_mac, K=r * g_mac)
        pp = dict(kw, G=g_pat, K=r * g_pat)
        assert st.chi_spinodal_macroscopic(pm) == pytest.approx(chi, rel=1e-12)
        assert st.chi_spinodal_patterned(pp) == pytest.approx(chi, rel=1e-10)
        ref = brute_force(Parameters(**pp))
        assert abs(ref["h_max"]) < 1e-8
        assert st.instability_case(dict(pp, G=g_pat * 0.999, K=r * g_pat * 0.999)) <= 2
        assert st.instability_case(dict(pp, G=g_pat * 1.001, K=r * g_pat * 1.001)) >= 3
    # stable without elasticity: no spinodal in G
    kw = dict(phi_mean=0.4, chi=1.5, ell=2.0, flux=flux, stress=stress)
    assert np.isnan(st.stiffness_spinodal_macroscopic(kw))
    assert np.isnan(st.stiffness_spinodal_patterned(kw))


# ---------------------------------------------------------------------------------- limits
def test_flory_huggins_limit():
    phi = np.linspace(0.02, 0.98, 49)
    expected = 0.5 * (1 / phi + 1 / (1 - phi))
    for flux, stress in COMBOS:
        for ell in (0.0, 3.0):
            kw = dict(phi_mean=phi, G=0.0, K=0.0, ell=ell, flux=flux, stress=stress)
            np.testing.assert_allclose(st.chi_spinodal_macroscopic(kw), expected, rtol=1e-14)
            np.testing.assert_allclose(st.chi_spinodal_patterned(kw), expected, rtol=1e-14)
            assert not np.any(st.has_patterned_spinodal(kw))
            assert np.all(st.instability_case(dict(kw, chi=expected + 1e-6)) == 1)
            assert np.all(st.instability_case(dict(kw, chi=expected - 1e-6)) == 4)


def test_local_elasticity_has_only_cases_1_and_4():
    rng = np.random.default_rng(3)
    n = 20000
    kw = dict(
        phi_mean=rng.uniform(0.01, 0.99, n),
        chi=rng.uniform(0.0, 8.0, n),
        G=10 ** rng.uniform(-4, 0, n),
        K=10 ** rng.uniform(-4, 0, n),
        phi0=rng.uniform(0.2, 1.0, n),
        ell=0.0,
    )
    for flux, stress in COMBOS:
        case = st.instability_case(kw, flux=flux, stress=stress)
        assert set(np.unique(case)) == {1, 4}
        # s = C [(Df - c) u - u^2]: k* = sqrt((Df - c)/2), band [0, sqrt(Df - c)]
        coef = st.dispersion_coefficients(kw, flux=flux, stress=stress)
        excess = coef.Df - coef.c1 - coef.c2
        k_star, s_max = st.most_unstable_wavenumber(kw, flux=flux, stress=stress)
        k1, k2 = st.unstable_band(kw, flux=flux, stress=stress)
        unstable = excess > 0
        np.testing.assert_array_equal(case == 1, unstable)
        np.testing.assert_allclose(k_star[unstable], np.sqrt(excess[unstable] / 2), rtol=1e-12)
        np.testing.assert_allclose(s_max[unstable],
                                   coef.prefactor[unstable] * excess[unstable] ** 2 / 4,
                                   rtol=1e-11)
        np.testing.assert_allclose(k2[unstable], np.sqrt(excess[unstable]), rtol=1e-12)
        assert np.all(k1[unstable] == 0) and np.all(np.isnan(k2[~unstable]))


def test_stress_laws_coincide_for_local_or_shear_free():
    rng = np.random.default_rng(5)
    k = np.linspace(0, 2, 41)[:, None]
    n = 200
    kw = dict(phi_mean=rng.uniform(0.05, 0.95, n), chi=rng.uniform(1.5, 4, n),
              G=rng.uniform(0, 0.2, n), K=rng.uniform(0, 0.2, n), phi0=rng.uniform(0.3, 1, n))
    for flux in "AB":
        local = dict(kw, ell=0.0, flux=flux)
        np.testing.assert_allclose(st.growth_rate(k, local, stress="paper"),
                                   st.growth_rate(k, local, stress="variational"), rtol=1e-13,
                                   atol=1e-15)
        shear_free = dict(kw, G=0.0, ell=rng.uniform(0, 5, n), flux=flux)
        for fn in (st.growth_rate,):
            np.testing.assert_array_equal(fn(k, shear_free, stress="paper"),
                                          fn(k, shear_free, stress="variational"))
        for fn in (st.chi_spinodal_patterned, st.chi_local_maximum, st.instability_case):
            np.testing.assert_array_equal(fn(shear_free, stress="paper"),
                                          fn(shear_free, stress="variational"))


def test_form_B_paper_stress_is_the_papers_dispersion_relation():
    rng = np.random.default_rng(9)
    n = 500
    kw = dict(phi_mean=rng.uniform(0.05, 0.95, n), chi=rng.uniform(1.5, 4, n),
              G=rng.uniform(0, 0.2, n), K=rng.uniform(0, 0.2, n), ell=rng.uniform(0, 6, n),
              phi0=rng.uniform(0.3, 1, n))
    k = np.linspace(0, 2, 81)[:, None]
    pb = kw["phi_mean"]
    paper = st.paper_dispersion_relation(k, kw)
    # eq. Dispersion written out independently
    Df = 2 * kw["chi"] - 1 / pb - 1 / (1 - pb)
    beta = kw["G"] * (kw["phi0"] / pb**2 + 1 / kw["phi0"]) + kw["K"] * kw["phi0"] / pb**2
    alpha = kw["ell"] * kw["phi0"] / pb
    np.testing.assert_allclose(paper, Df * k**2 - k**4 - beta * k**2 / (1 + alpha**2 * k**2),
                               rtol=1e-12, atol=1e-14)
    sB = st.growth_rate(k, kw, flux="B", stress="paper")
    np.testing.assert_allclose(sB, (1 - pb) * pb * paper, rtol=1e-12, atol=1e-14)
    # form A is not: its stiffness is larger by 1/phi_mean
    sA = st.growth_rate(k, kw, flux="A", stress="paper")
    assert not np.allclose(sA, (1 - pb) * pb**2 * paper)


def test_stiff_network_of_figure_4A():
    """pb 0.4, chi 2.5, G = K = 0.035, ell 0: stable under form A, unstable under form B."""
    p = Parameters(0.4, 2.5, 0.035, 0.035, 0.0)
    coef = st.dispersion_coefficients(p)
    assert float(coef.Df) == pytest.approx(0.8333333333, rel=1e-9)
    assert float(coef.c1) == pytest.approx(1.18125, rel=1e-12)  # B / pb^2
    assert st.instability_case(p) == 4
    assert st.instability_case(p.replace(flux="B")) == 1
    assert float(st.dispersion_coefficients(p.replace(flux="B")).c1) == pytest.approx(0.4725)


# -------------------------------------------------------- linearisation of the full model
def _spectral_rhs(phi: np.ndarray, L: float, p: Parameters) -> np.ndarray:
    """phi_t of the non-linear model (flux form and stress law of p) on a periodic grid."""
    N = phi.size
    kk = 2 * np.pi * np.fft.fftfreq(N, L / N)
    kk[N // 2] = 0.0
    D = np.real(np.fft.ifft(1j * kk[:, None] * np.fft.fft(np.eye(N), axis=0), axis=0))
    J = p.phi0 / phi
    DX = J[:, None] * D
    H = np.eye(N) - p.ell**2 * DX @ DX
    s1 = np.linalg.solve(H, p.G * J + p.K * (J - 1))
    if p.G > 0:
        w = np.linalg.solve(H, J / p.G)  # (1 - ell^2 d_X^2) w = J / G, w = 1/sigma*
        star = 1 / w if p.stress == "paper" else np.linalg.solve(H, 1 / w)
        sigma = s1 - star
    else:
        sigma = s1
    mu = np.log1p(-phi) - np.log(phi) - p.chi * (1 - 2 * phi) + D @ (D @ phi)
    c = phi if p.flux == "A" else 1.0
    return -D @ ((1 - phi) * phi * (c * (D @ mu) + D @ sigma))


@pytest.mark.parametrize("flux,stress", COMBOS)
def test_growth_rate_is_the_linearisation_of_the_model(flux, stress):
    """Project the non-linear right-hand side at pb + eps cos(kx) onto cos(kx)."""
    rng = np.random.default_rng(13)
    N = 32
    for _ in range(6):
        p = Parameters(rng.uniform(0.2, 0.8), rng.uniform(1.5, 3.5), rng.uniform(0.005, 0.2),
                       rng.uniform(0.0, 0.2), rng.uniform(0.0, 4.0), rng.uniform(0.5, 1.0),
                       flux, stress)
        k = rng.uniform(0.1, 1.5)
        L = 2 * np.pi / k
        x = np.arange(N) * L / N
        eps = 1e-5
        proj = []
        for sign in (1, -1):
            rhs = _spectral_rhs(p.phi_mean + sign * eps * np.cos(k * x), L, p)
            proj.append(2 / N * np.sum(rhs * np.cos(k * x)))
        s_num = (proj[0] - proj[1]) / (2 * eps)
        s = st.growth_rate(k, p)
        scale = st.dispersion_coefficients(p).prefactor * k**2 * (abs(p.chi) + k**2 + 1)
        assert s_num == pytest.approx(s, rel=1e-6, abs=1e-8 * scale), p


# ------------------------------------------------------------------------- vectorisation
@pytest.mark.parametrize("stress", ["paper", "variational"])
def test_broadcasting_equals_loop(stress):
    rng = np.random.default_rng(17)
    pb = rng.uniform(0.1, 0.9, (4, 1, 1))
    chi = rng.uniform(1.8, 3.5, (1, 5, 1))
    G = 10 ** rng.uniform(-3, -0.5, (1, 1, 3))
    ell = np.array([0.0, 2.0, 5.0])[None, None, :]
    kw = dict(phi_mean=pb, chi=chi, G=G, K=2 * G, ell=ell, phi0=0.9, stress=stress,
              flux=np.array(["A", "B", "A"]))
    case = st.instability_case(kw)
    k_star, s_max = st.most_unstable_wavenumber(kw)
    k1, k2 = st.unstable_band(kw)
    chi_mac = st.chi_spinodal_macroscopic(kw)
    chi_pat = st.chi_spinodal_patterned(kw)
    assert case.shape == k_star.shape == k1.shape == (4, 5, 3)
    assert chi_pat.shape == chi_mac.shape == (4, 1, 3)  # chi is ignored by the spinodals
    assert len(set(case.ravel())) >= 3
    for idx in np.ndindex(4, 5, 3):
        i, j, m = idx
        p = Parameters(pb[i, 0, 0], chi[0, j, 0], G[0, 0, m], 2 * G[0, 0, m], ell[0, 0, m], 0.9,
                       ["A", "B", "A"][m], stress)
        assert st.instability_case(p) == case[idx]
        ks, sm = st.most_unstable_wavenumber(p)
        assert ks == pytest.approx(k_star[idx], rel=1e-12, abs=1e-300)
        assert sm == pytest.approx(s_max[idx], rel=1e-12, abs=1e-300)
        a, b = st.unstable_band(p)
        np.testing.assert_allclose([a, b], [k1[idx], k2[idx]], rtol=1e-12)
        assert st.chi_spinodal_macroscopic(p) == pytest.approx(chi_mac[i, 0, m], rel=1e-14)
        assert st.chi_spinodal_patterned(p) == pytest.approx(chi_pat[i, 0, m], rel=1e-14)


def test_scalar_and_array_returns():
    p = Parameters(0.4, 2.5, 0.01, 0.01, 2.0)
    k_star, s_max = st.most_unstable_wavenumber(p)
    assert np.ndim(k_star) == 0 and isinstance(float(k_star), float)
    assert isinstance(st.instability_case(p), np.integer)
    # keyword arguments override the Parameters object
    assert st.instability_case(p, chi=1.0) == 4
    assert st.instability_case({"phi_mean": 0.4, "chi": 3.0}) == 1
    s = st.growth_rate(np.linspace(0, 1, 7), p)
    assert s.shape == (7,) and s[0] == 0


def test_invalid_parameters_name_the_parameter():
    with pytest.raises(ParameterError, match="phi_mean"):
        st.instability_case(phi_mean=np.array([0.3, 1.2]), chi=2.0)
    with pytest.raises(ParameterError, match="ell"):
        st.growth_rate(1.0, phi_mean=0.4, chi=2.0, ell=-1.0)
    with pytest.raises(ParameterError, match="flux"):
        st.instability_case(phi_mean=0.4, chi=2.0, flux="C")
    with pytest.raises(ParameterError, match="chi"):
        st.instability_case(phi_mean=0.4)
    with pytest.raises(ParameterError, match="unknown"):
        st.instability_case(phi_mean=0.4, chi=2, kappa=1)
    with pytest.raises(ParameterError, match="G"):
        st.instability_case(phi_mean=0.4, chi=2, G=np.nan)


# ----------------------------------------------------------------------------- phase diagram
def test_phase_diagram_matches_pointwise_functions():
    phi = np.linspace(0.05, 0.95, 23)
    chi = np.linspace(1.9, 3.5, 17)
    for stress in ("paper", "variational"):
        ds = st.phase_diagram(phi_mean=phi, chi=chi, G=0.02, K=0.01, ell=2.0, stress=stress)
        assert ds["case"].dims == ("phi_mean", "chi")
        assert ds["chi_spinodal_patterned"].dims == ("phi_mean",)
        P, C = np.meshgrid(phi, chi, indexing="ij")
        kw = dict(phi_mean=P, chi=C, G=0.02, K=0.01, ell=2.0, stress=stress)
        np.testing.assert_array_equal(ds["case"].values, st.instability_case(kw))
        np.testing.assert_allclose(ds["k_star"].values, st.most_unstable_wavenumber(kw)[0],
                                   rtol=1e-12)
        np.testing.assert_allclose(ds["k2"].values, st.unstable_band(kw)[1], rtol=1e-12)
        np.testing.assert_allclose(ds["chi_spinodal_patterned"].values,
                                   st.chi_spinodal_patterned(kw)[:, 0], rtol=1e-14)
        np.testing.assert_allclose(ds["chi_spinodal_macro"].values,
                                   st.chi_spinodal_macroscopic(kw)[:, 0], rtol=1e-14)
        # unstable exactly above the patterned spinodal
        above = C > ds["chi_spinodal_patterned"].values[:, None]
        np.testing.assert_array_equal(ds["case"].values <= 2, above)
        assert ds.attrs["stress"] == stress and ds.attrs["G"] == 0.02


def test_phase_diagram_stiffness_cut():
    g = np.linspace(0.0, 0.05, 11)
    ds = st.phase_diagram(G=g, chi=np.linspace(2, 4, 5), phi_mean=0.4, K_over_G=1.0)
    np.testing.assert_allclose(ds["K"].values, g)
    np.testing.assert_allclose(ds["chi_spinodal_macro"].values,
                               st.chi_spinodal_macroscopic(phi_mean=0.4, G=g, K=g))
    assert np.all(np.diff(ds["chi_spinodal_macro"].values) > 0)
    with pytest.raises(ParameterError):
        st.phase_diagram(G=g, K=0.1, chi=2.5, phi_mean=0.4, K_over_G=1.0)


@pytest.mark.parametrize("flux,stress", COMBOS)
def test_growth_rate_matches_the_simulators_discretisation(flux, stress):
    """The simulator's semi-discrete right-hand side linearises to growth_rate (to O((k dx)^2))."""
    from gelphase.discretisation import Discretisation
    from gelphase.grid import PeriodicGrid

    rng = np.random.default_rng(19)
    N = 128  # grid points per wavelength: (k dx)^2 = 2.4e-3
    for _ in range(4):
        p = Parameters(rng.uniform(0.2, 0.8), rng.uniform(1.5, 3.5), rng.uniform(0.005, 0.2),
                       rng.uniform(0.0, 0.2), rng.choice([0.0, rng.uniform(0.5, 4.0)]),
                       rng.uniform(0.5, 1.0), flux, stress)
        k = rng.uniform(0.2, 1.2)
        L = 2 * np.pi / k
        disc = Discretisation(p, PeriodicGrid(L=L, dx=L / N))
        x = np.arange(N) * L / N
        eps = 1e-5
        proj = [2 / N * np.sum(disc.phi_dot(p.phi_mean + sgn * eps * np.cos(k * x))
                               * np.cos(k * x)) for sgn in (1, -1)]
        s_num = (proj[0] - proj[1]) / (2 * eps)
        s = st.growth_rate(k, p)
        scale = st.dispersion_coefficients(p).prefactor * k**2 * (abs(p.chi) + k**2 + 1)
        assert s_num == pytest.approx(s, rel=2e-3, abs=2e-3 * scale), p
