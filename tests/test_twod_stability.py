"""Linear stability of the homogeneous states of the 2D model (gelphase.twod.stability).

The checks, each of which could fail:

* the reduction: confined state, K along X1 = gelphase's 1D growth rate (flux A, variational
  stress) at the lab wavenumber k = K / J;
* an independent linearisation: the second variation of a pseudo-spectral evaluation of the
  nonlinear energy functional on a tiny periodic reference grid (finite differences at small
  amplitude) and a pseudo-spectral Darcy dissipation give the growth rate, for both base states,
  several directions and |K|, neo-Hookean and Gent;
* the local limit against the acoustic tensor of the local plane-strain law, and a physical
  check of the anisotropy of the confined state (stress difference sigma_11 - sigma_22);
* rotation invariance of the isotropic state, the Flory-Huggins limit;
* spinodals, k* and bands against brute-force scans of s(K); the numerical path against the
  closed forms.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gelphase import Parameters, ParameterError
from gelphase import stability as st1
from gelphase.model.laws import get_law
from gelphase.twod import stability as st2
from gelphase.twod.model import mean_deformation, resolve_parameters

GENT = {"rheology": "gent", "Jm": 20.0}


def _params(law: str, **values) -> dict:
    base = {"phi_mean": 0.4, "chi": 2.7, "G": 0.02, "K": 0.015, "ell": 1.3, "phi0": 0.9}
    base.update(values)
    if law == "gent":
        base.update(GENT)
    return base


# ------------------------------------------------------------------------- the reduction
@pytest.mark.parametrize("law", ["neo-hookean", "gent"])
def test_confined_along_x1_is_the_1d_model(law):
    rng = np.random.default_rng(7)
    n = 60
    p = {
        "phi_mean": rng.uniform(0.15, 0.8, n), "chi": rng.uniform(1.5, 4.0, n),
        "G": rng.uniform(0.0, 0.1, n), "K": rng.uniform(0.0, 0.1, n),
        "ell": np.where(rng.random(n) < 0.25, 0.0, rng.uniform(0.0, 5.0, n)),
        "phi0": np.where(rng.random(n) < 0.3, 1.0, rng.uniform(0.3, 1.0, n)),
    }
    if law == "gent":
        Jb = p["phi0"] / p["phi_mean"]
        p.update(rheology="gent", Jm=(Jb * Jb - 1.0) + rng.uniform(0.5, 30.0, n))
    Jb = p["phi0"] / p["phi_mean"]
    K = np.linspace(0.0, 6.0, 97)[:, None]
    s2 = st2.growth_rate(K, p, base="confined", direction=1)
    s1 = st1.growth_rate(K / Jb, p, stress="variational", flux="A")
    scale = np.abs(s1).max(axis=0)
    assert np.all(np.abs(s2 - s1) <= 1e-13 * scale)
    # the stability summary too: wavenumbers map K = J k, everything else is the same
    for i in range(0, n, 7):
        point = {name: (v[i] if isinstance(v, np.ndarray) else v) for name, v in p.items()}
        one = st1.summary(point, stress="variational")
        two = st2.summary(point, base="confined", direction=1)
        lab = st2.summary(point, base="confined", direction=1, frame="lab")
        assert one["case"] == two["case"] == lab["case"]
        assert two["k_star"] == pytest.approx(Jb[i] * one["k_star"], rel=1e-9, abs=1e-14)
        assert lab["k_star"] == pytest.approx(one["k_star"], rel=1e-9, abs=1e-14)
        assert two["s_max"] == pytest.approx(one["s_max"], rel=1e-9, abs=1e-300)
        for key in ("chi_spinodal_macro", "chi_spinodal_patterned"):
            assert two[key] == pytest.approx(one[key], rel=1e-13)
        if one["band"] is None:
            assert two["band"] is None
        else:
            assert two["band"] == pytest.approx([Jb[i] * x for x in one["band"]], rel=1e-9)


def test_2d_growth_rate_accepts_parameters_objects_and_checks_them():
    p = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0, stress="variational")
    s = st2.growth_rate(np.array([0.5, 1.0]), p, base="confined")
    assert np.allclose(s, st1.growth_rate(np.array([0.5, 1.0]) / 2.5, p), rtol=1e-13)


# ------------------------------------------------------- an independent linearisation
def _fh(phi, chi):
    return phi * np.log(phi) + (1 - phi) * np.log(1 - phi) + chi * phi * (1 - phi)


class _Cell:
    """A tiny periodic reference cell on which one Fourier mode K fits, with spectral tools."""

    def __init__(self, K, n=6):
        K = np.asarray(K, dtype=float)
        self.K = K
        self.L = [2 * np.pi / abs(k) if k != 0 else 2.0 for k in K]
        self.n = n
        q = [2 * np.pi * np.fft.fftfreq(n, L / n) for L in self.L]
        self.q = np.meshgrid(*q, indexing="ij")
        X = np.meshgrid(*[np.arange(n) * L / n for L in self.L], indexing="ij")
        self.mode = np.cos(K[0] * X[0] + K[1] * X[1])
        self.area = self.L[0] * self.L[1]

    def d(self, f, j):
        return np.real(np.fft.ifft2(1j * self.q[j] * np.fft.fft2(f)))

    def smooth(self, f, ell):
        return np.real(np.fft.ifft2(np.fft.fft2(f) / (1 + ell**2 * (self.q[0]**2 + self.q[1]**2))))

    def mean(self, f):
        return f.sum() * self.area / self.n**2


def _energy(cell, Fbar, u, p, law):
    """The nonlinear free energy of the 2D model (docs/model2d.md, section 2), directly."""
    F = np.array([[Fbar[i, j] + cell.d(u[i], j) for j in range(2)] for i in range(2)])
    J = F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]
    phi = p["phi0"] / J
    grad_X = np.array([cell.d(phi, 0), cell.d(phi, 1)])
    Finv = np.array([[F[1, 1], -F[0, 1]], [-F[1, 0], F[0, 0]]]) / J
    grad_x = np.einsum("Ji...,J...->i...", Finv, grad_X)  # F^-T grad_X phi
    mixing = J * (_fh(phi, p["chi"]) + 0.5 * (grad_x**2).sum(0))  # current frame, per dX
    gF = np.array([[cell.smooth(F[i, j], p["ell"]) for j in range(2)] for i in range(2)])
    c = (F * gF).sum((0, 1)) - 2.0
    y = (gF * gF).sum((0, 1)) - 2.0
    a = law.arguments(p)
    network = law.nonlocal_energy_2d(c, y, J, cell.smooth(J, p["ell"]), a)
    return cell.mean(mixing + network)


def _hessian(cell, Fbar, p, law, h=3e-3):
    """2 x 2 second variation of the energy along u = a cos(K.X) (Richardson-extrapolated)."""
    def E(a):
        return _energy(cell, Fbar, np.array([a[0] * cell.mode, a[1] * cell.mode]), p, law)

    def d2(v, w, step):
        return (E(step * (v + w)) - E(step * (v - w)) - E(step * (w - v))
                + E(-step * (v + w))) / (4 * step * step)

    eye = np.eye(2)
    H = np.array([[(4 * d2(eye[i], eye[j], h) - d2(eye[i], eye[j], 2 * h)) / 3
                   for j in range(2)] for i in range(2)])
    return H / (cell.area / 2)  # E = E0 + (area/2) a.H a / 2 for a cos mode


def _dissipation(cell, Fbar, pb):
    """Darcy dissipation of a network velocity v = adot cos(K.X): the least-dissipating solvent
    flux with div_x(v + j) = 0, Phi = 1/2 int zeta |j|^2 dx, zeta = phi / Lambda(phi)."""
    zeta = pb / (pb * (1 - pb))
    Finv = np.linalg.inv(Fbar)
    J = np.linalg.det(Fbar)
    lap = -sum(sum(Finv[J_, i] * cell.q[J_] for J_ in range(2)) ** 2 for i in range(2))

    def phi_of(adot):
        v = [adot[0] * cell.mode, adot[1] * cell.mode]
        div = sum(Finv[J_, i] * cell.d(v[i], J_) for i in range(2) for J_ in range(2))
        rhs = np.fft.fft2(-div)
        psi = np.real(np.fft.ifft2(np.where(lap != 0, rhs / np.where(lap != 0, lap, 1), 0)))
        j = [sum(Finv[J_, i] * cell.d(psi, J_) for J_ in range(2)) for i in range(2)]
        return 0.5 * zeta * cell.mean(J * (j[0] ** 2 + j[1] ** 2))

    eye = np.eye(2)
    D = np.empty((2, 2))
    for i in range(2):
        for k in range(2):
            D[i, k] = (phi_of(eye[i] + eye[k]) - phi_of(eye[i] - eye[k])) / 4
    return D / (cell.area / 4)  # Phi = (area/2) adot.D adot / 2


CASES = [
    (base, K)
    for base in ("confined", "isotropic")
    for K in ((0.5, 0.0), (0.0, 0.5), (0.4, 0.3), (0.25, -0.6), (1.1, 0.7))
]


@pytest.mark.parametrize("law", ["neo-hookean", "gent"])
@pytest.mark.parametrize("base,K", CASES)
@pytest.mark.parametrize("ell,phi0", [(1.3, 0.9), (0.0, 1.0)])
def test_growth_rate_against_a_pseudo_spectral_linearisation(law, base, K, ell, phi0):
    p = _params(law, ell=ell, phi0=phi0)
    lawc = get_law(law)
    Fbar = mean_deformation(base, p["phi0"] / p["phi_mean"])
    cell = _Cell(K)
    H = _hessian(cell, Fbar, p, lawc)
    D = _dissipation(cell, Fbar, p["phi_mean"])
    rates = scipy.linalg.eigvals(-H, D)
    rates = rates[np.argsort(np.abs(rates))]
    # one longitudinal branch; the other is infinite (D is singular up to rounding)
    assert abs(rates[0].imag) < 1e-12 and not abs(rates[1]) < 1e8 * abs(rates[0])
    s_fd = rates[0].real
    # the independent energy above has no couple stress (the model of docs/model2d.md 1-8)
    s = st2.growth_rate_wavevector(*K, p, base=base, couple_modulus=0.0)
    assert s == pytest.approx(s_fd, rel=2e-7)
    # the transverse direction (the null vector of D) has the stiffness transverse_stiffness
    w, V = np.linalg.eigh(D)
    t = V[:, 0]
    assert w[0] < 1e-12 * w[1]
    assert st2.transverse_stiffness(*K, p, base=base, couple_modulus=0.0) == pytest.approx(t @ H @ t, rel=1e-6)
    # and mode_matrices is the same second variation
    mm = st2.mode_matrices(*K, p, base=base, couple_modulus=0.0)
    assert np.allclose(mm.H, H, rtol=1e-6, atol=1e-8 * np.abs(H).max())
    assert np.allclose(mm.D, D, rtol=1e-10, atol=1e-12 * np.abs(D).max())


@pytest.mark.parametrize("law", ["neo-hookean", "gent"])
def test_x2_independent_confined_states_are_the_1d_model(law):
    """Nonlinear part of the reduction (docs/model2d.md, section 4) at a strongly inhomogeneous
    state: the 2D energy is L2 times the 1D energy (1D law densities, 1D Helmholtz smoothing,
    lab-frame mixing energy), and a shear u2(X1) raises it at second order only."""
    p = _params(law, ell=1.7, phi0=0.9, Jm=12.0)
    lawc = get_law(law)
    Jb = p["phi0"] / p["phi_mean"]
    n = 32
    cell = _Cell((2 * np.pi / 40.0, 0.0), n=n)
    cell.L[1] = 3.0  # any width
    cell.area = cell.L[0] * cell.L[1]
    X1 = np.arange(n) * cell.L[0] / n
    u1 = 3.0 * np.sin(2 * np.pi * X1 / cell.L[0]) + 1.0 * np.cos(6 * np.pi * X1 / cell.L[0])
    u = np.array([np.repeat(u1[:, None], n, 1), np.zeros((n, n))])
    Fbar = mean_deformation("confined", Jb)
    E2 = _energy(cell, Fbar, u, p, lawc)
    # the 1D energy of the same state, from the 1D law
    q = 2 * np.pi * np.fft.fftfreq(n, cell.L[0] / n)
    d = lambda f: np.real(np.fft.ifft(1j * q * np.fft.fft(f)))  # noqa: E731
    g = lambda f: np.real(np.fft.ifft(np.fft.fft(f) / (1 + p["ell"] ** 2 * q * q)))  # noqa: E731
    J = Jb + d(u1)
    assert J.min() > 1.0 and J.max() / J.min() > 1.5
    phi = p["phi0"] / J
    phi_x = d(phi) / J  # d/dx = (1/J) d/dX
    network = lawc.nonlocal_energy(J, g(J), lawc.arguments(p))
    density = J * (_fh(phi, p["chi"]) + 0.5 * phi_x**2) + network
    E1 = density.sum() * cell.L[0] / n
    assert E2 == pytest.approx(cell.L[1] * E1, rel=1e-13)
    # a shear u2 = eps b(X1) of the layers: no first-order change (the mirror symmetry
    # x2 -> -x2) and a positive second-order one, as the proof's energy identity says
    b = np.repeat((np.cos(2 * np.pi * X1 / cell.L[0]) + 0.5 * np.sin(4 * np.pi * X1 / cell.L[0]))
                  [:, None], n, 1)
    h = 1e-3
    Ep, Em = (_energy(cell, Fbar, u + np.array([0 * b, s_ * h * b]), p, lawc) for s_ in (1, -1))
    assert abs(Ep - Em) < 1e-12 * abs(E2)
    assert (Ep + Em - 2 * E2) / h**2 > 0


# ------------------------------------------------------------------ the local limit
def _local_growth(K, p, base, law):
    """ell = 0: the elastic Hessian from the acoustic tensor of the local law W(F) (finite
    differences of energy_2d), the mixing part and the Darcy dissipation of the model."""
    lawc = get_law(law)
    a = lawc.arguments(p)
    Jb = p["phi0"] / p["phi_mean"]
    Fbar = mean_deformation(base, Jb)

    def W(F):
        return lawc.energy_2d((F * F).sum() - 2.0, np.linalg.det(F), a)

    h = 1e-4
    basis = np.eye(4).reshape(4, 2, 2)
    C = np.array([[(W(Fbar + h * (A + B)) - W(Fbar + h * (A - B)) - W(Fbar - h * (A - B))
                    + W(Fbar - h * (A + B))) / (4 * h * h) for B in basis] for A in basis])
    C = C.reshape(2, 2, 2, 2)  # d^2 W / dF_iJ dF_kL
    K = np.asarray(K, float)
    A = np.einsum("iJkL,J,L->ik", C, K, K)
    k = np.linalg.solve(Fbar.T, K)
    pb = p["phi_mean"]
    fpp = 1 / pb + 1 / (1 - pb) - 2 * p["chi"]
    H = A + pb * pb * Jb * (fpp + k @ k) * np.outer(k, k)
    khat = k / np.linalg.norm(k)
    return -(1 - pb) / (Jb * khat @ np.linalg.solve(H, khat))


@pytest.mark.parametrize("law", ["neo-hookean", "gent"])
@pytest.mark.parametrize("base", ["confined", "isotropic"])
def test_local_limit_is_the_plane_strain_law(law, base):
    p = _params(law, ell=0.0)
    for K in [(0.3, 0.0), (0.0, 0.8), (0.5, 0.5), (-0.2, 0.9)]:
        # the closed form is the model without couple stress (docs/model2d.md, sections 1-8)
        s = st2.growth_rate_wavevector(*K, p, base=base, couple_modulus=0.0)
        assert s == pytest.approx(_local_growth(K, p, base, law), rel=1e-6)
        # continuous in ell
        assert st2.growth_rate_wavevector(*K, dict(p, ell=1e-7), base=base,
                                           couple_modulus=0.0) == pytest.approx(
            s, rel=1e-12)
    # only cases 1 and 4, k*^2 = (Delta f - c) / 2 in the lab frame, no distinct spinodals
    for chi in (1.5, 2.5, 3.5):
        for direction in (1, 2):
            q = dict(p, chi=chi)
            c = st2.dispersion_coefficients(q, base=base, direction=direction)
            case = st2.instability_case(q, base=base, direction=direction)
            assert case in (1, 4)
            k_lab, _ = st2.most_unstable_wavenumber(q, base=base, direction=direction,
                                                    frame="lab")
            expected = np.sqrt(max((c.Df - c.c1 - c.c2) / 2, 0.0))
            assert k_lab == pytest.approx(expected, rel=1e-12, abs=1e-14)
            assert st2.chi_spinodal_patterned(q, base=base, direction=direction) == \
                st2.chi_spinodal_macroscopic(q, base=base, direction=direction)


def _bracket_T(s, u, p):
    """T from s = (1 - pb) pb^2 u [Delta f - u - T / pb^2]."""
    pb = p["phi_mean"]
    Df = 2 * p["chi"] - 1 / pb - 1 / (1 - pb)
    return pb * pb * (Df - u - s / ((1 - pb) * pb * pb * u))


@pytest.mark.parametrize("phi_mean,phi0", [(0.4, 1.0), (0.3, 0.8), (0.6, 0.5)])
def test_confined_anisotropy_is_the_stress_difference(phi_mean, phi0):
    """Along X2 the confined network is unstretched: at ell = 0 its longitudinal stiffness is
    smaller than along X1 by exactly the normal-stress difference sigma_11 - sigma_22 of the
    base state (neo-Hookean; Gent adds its stiffening W_ii term)."""
    for law in ("neo-hookean", "gent"):
        p = _params(law, phi_mean=phi_mean, phi0=phi0, ell=0.0)
        lawc = get_law(law)
        a = lawc.arguments(p)
        Jb = phi0 / phi_mean
        k = 0.37  # the same lab wavenumber along both axes: K = J k along X1, K = k along X2
        T1 = _bracket_T(st2.growth_rate(Jb * k, p, base="confined", direction=1), k * k, p)
        T2 = _bracket_T(st2.growth_rate(k, p, base="confined", direction=2), k * k, p)
        # the Cauchy stress of the base state from the local 2D law (finite differences):
        # sigma_ii = F_ii dW/dF_ii / J on F = diag(J, 1)
        W = lambda F11, F22: lawc.energy_2d(F11**2 + F22**2 - 2.0, F11 * F22, a)  # noqa: E731
        h = 1e-6
        s11 = Jb * (W(Jb + h, 1.0) - W(Jb - h, 1.0)) / (2 * h) / Jb
        s22 = 1.0 * (W(Jb, 1.0 + h) - W(Jb, 1.0 - h)) / (2 * h) / Jb
        assert s11 == pytest.approx(lawc.stress(Jb, a), rel=1e-8)  # the 1D stress
        i1 = Jb * Jb - 1.0
        Wii = (lawc.energy_2d(i1 + 1e-4, Jb, a) - 2 * lawc.energy_2d(i1, Jb, a)
               + lawc.energy_2d(i1 - 1e-4, Jb, a)) / 1e-8
        stiffening = 4 * Wii * (Jb**4 - 1.0) / Jb
        if law == "neo-hookean":
            assert abs(stiffening) < 1e-6
        assert T1 - T2 == pytest.approx(s11 - s22 + stiffening, rel=1e-5, abs=1e-9)
        # so a swollen confined gel is less stable along X2, a compressed one along X1
        swollen = Jb > 1
        s1 = st2.growth_rate(Jb * k, p, base="confined", direction=1)
        s2 = st2.growth_rate(k, p, base="confined", direction=2)
        assert (s2 > s1) == swollen
        m1 = st2.chi_spinodal_macroscopic(p, base="confined", direction=1)
        m2 = st2.chi_spinodal_macroscopic(p, base="confined", direction=2)
        assert (m2 < m1) == swollen
    # non-local, neo-Hookean, equal reference wavenumbers: the kernel smooths the difference
    p = _params("neo-hookean", phi_mean=phi_mean, phi0=phi0, ell=1.7)
    Jb = phi0 / phi_mean
    K = 0.9
    T1 = _bracket_T(st2.growth_rate(K, p, base="confined", direction=1), (K / Jb) ** 2, p)
    T2 = _bracket_T(st2.growth_rate(K, p, base="confined", direction=2), K * K, p)
    sigma_difference = p["G"] * (Jb - 1 / Jb)
    assert T1 - T2 == pytest.approx(sigma_difference / (1 + p["ell"] ** 2 * K * K), rel=1e-10)


# ------------------------------------------------------------------- symmetry, limits
@pytest.mark.parametrize("law", ["neo-hookean", "gent"])
def test_isotropic_state_depends_only_on_the_wavenumber(law):
    p = _params(law, ell=2.0, chi=3.0)
    rng = np.random.default_rng(3)
    K = rng.uniform(0, 3, 200)
    theta = rng.uniform(0, 2 * np.pi, 200)
    s = st2.growth_rate_wavevector(K * np.cos(theta), K * np.sin(theta), p, base="isotropic")
    s_axis = st2.growth_rate(K, p, base="isotropic", direction=1)
    assert np.allclose(s, s_axis, rtol=1e-13, atol=1e-16)
    assert np.array_equal(st2.growth_rate(K, p, base="isotropic", direction=2), s_axis)
    one = st2.summary(p, base="isotropic", direction=1)
    assert st2.summary(p, base="isotropic", direction=2) == one
    oblique = st2.summary(p, base="isotropic", angle=0.61)
    for key, value in one.items():
        assert oblique[key] == pytest.approx(value, rel=1e-12)
    # it is not the 1D model: the shear term of the isotropic state is G, not G J
    Jb = p["phi0"] / p["phi_mean"]
    s1d = st1.growth_rate(K / Jb, p, stress="variational")
    assert not np.allclose(st2.growth_rate(K, p, base="confined"), s_axis)
    assert np.allclose(st2.growth_rate(K, p, base="confined"), s1d, rtol=1e-13)


def test_confined_state_is_symmetric_under_reflections():
    p = _params("gent", ell=2.0, chi=3.0)
    K1, K2 = 0.7, 0.4
    s = st2.growth_rate_wavevector(K1, K2, p, base="confined")
    for a, b in ((-K1, K2), (K1, -K2), (-K1, -K2)):
        assert st2.growth_rate_wavevector(a, b, p, base="confined") == pytest.approx(s, rel=1e-14)
    assert st2.growth_rate_wavevector(0.0, 0.0, p, base="confined") == 0.0


@pytest.mark.parametrize("phi0", [1.0, 0.7])
def test_flory_huggins_limit_is_the_same_for_every_base_state(phi0):
    """G = K = 0: no elasticity, the same growth rate as a function of the lab wavenumber for both
    base states and every direction; reference wavenumbers differ by the stretch."""
    p = {"phi_mean": 0.35, "chi": 2.6, "ell": 2.0, "phi0": phi0}
    Jb = phi0 / 0.35
    k = np.linspace(0, 1.2, 50)
    s1d = st1.growth_rate(k, p, stress="variational")
    lab = st1.summary(p, stress="variational")
    for base, direction, stretch in (("isotropic", 1, np.sqrt(Jb)), ("isotropic", 2, np.sqrt(Jb)),
                                     ("confined", 1, Jb), ("confined", 2, 1.0)):
        assert st2.stretch(p, base=base, direction=direction) == pytest.approx(stretch)
        s = st2.growth_rate(stretch * k, p, base=base, direction=direction)
        assert np.allclose(s, s1d, rtol=1e-13, atol=1e-17)
        out = st2.summary(p, base=base, direction=direction, frame="lab")
        ref = st2.summary(p, base=base, direction=direction)
        for key in ("case", "s_max", "chi_spinodal_macro", "chi_spinodal_patterned"):
            assert out[key] == pytest.approx(lab[key], rel=1e-13)
        assert out["k_star"] == pytest.approx(lab["k_star"], rel=1e-12)
        assert ref["k_star"] == pytest.approx(stretch * lab["k_star"], rel=1e-12)
        assert ref["band"] == pytest.approx([stretch * x for x in lab["band"]], rel=1e-12)
    # the Flory-Huggins spinodal
    assert lab["chi_spinodal_macro"] == pytest.approx(0.5 * (1 / 0.35 + 1 / 0.65))
    # oblique too
    s = st2.growth_rate_wavevector(0.3, 0.4, p, base="confined")
    kk = np.hypot(0.3 / Jb, 0.4)
    assert s == pytest.approx(float(st1.growth_rate(kk, p)), rel=1e-13)


def test_transverse_branch_is_stable_and_neutral_without_shear_modulus():
    rng = np.random.default_rng(11)
    n = 400
    pb = rng.uniform(0.1, 0.9, n)
    phi0 = rng.uniform(0.2, 1.0, n)
    Jb = phi0 / pb
    common = {"phi_mean": pb, "phi0": phi0, "G": rng.uniform(1e-4, 0.2, n),
              "K": rng.uniform(0, 0.2, n), "ell": rng.uniform(0, 5, n)}
    K = rng.uniform(0.01, 5, n)
    theta = rng.uniform(0, np.pi, n)
    for base in ("confined", "isotropic"):
        for law in ("neo-hookean", "gent"):
            p = dict(common)
            if law == "gent":
                p.update(rheology="gent", Jm=np.maximum(Jb**2 - 1, 0) + rng.uniform(1e-3, 5, n))
            H_tt = st2.transverse_stiffness(K * np.cos(theta), K * np.sin(theta), p, base=base,
                                            couple_modulus=0.0)
            assert np.all(H_tt > 0)
            # the couple stress (default modulus) stiffens the rotational (transverse) modes
            assert np.all(st2.transverse_stiffness(K * np.cos(theta), K * np.sin(theta), p,
                                                   base=base) > H_tt)
            E = 1 / (1 + p["ell"] ** 2 * K * K)
            if law == "neo-hookean":  # the shear stiffness of the smoothed network, any direction
                assert np.allclose(H_tt, p["G"] * E * K * K, rtol=1e-13)
            else:  # the stiffening adds 2 delta' E (> -1) and a positive oblique term
                y = np.sum(mean_deformation(base, Jb) ** 2, axis=(-1, -2)) - 2
                dp = y / (2 * (p["Jm"] - y))
                assert np.all(1 + 2 * dp * E > 0)
                assert np.all(H_tt >= p["G"] * E * K * K * (1 + 2 * dp * E) * (1 - 1e-12))
            zero = st2.transverse_stiffness(K, K, dict(p, G=0.0), base=base, couple_modulus=0.0)
            assert np.all(zero == 0)
            # without shear modulus only the couple stress resists rotation
            assert np.all(st2.transverse_stiffness(K, K, dict(p, G=0.0), base=base) > 0)


# ------------------------------------------------------- analysis against brute force
def _scan(p, base, direction=None, angle=None, Kmax=None, n=200001):
    if Kmax is None:
        lam = st2.stretch(p, base=base, direction=direction, angle=angle)
        pb = p["phi_mean"]
        Df = 2 * p["chi"] - 1 / pb - 1 / (1 - pb)
        Kmax = 1.3 * lam * np.sqrt(max(Df, 0.05))
    K = np.linspace(0, Kmax, n)
    return K, st2.growth_rate(K, p, base=base, direction=direction, angle=angle)


def _unstable_somewhere(p, base, direction, angle):
    K, s = _scan(p, base, direction, angle, n=20001)
    return s[1:].max() > 0


SCAN_CASES = [
    ("neo-hookean", "confined", 1, None),
    ("neo-hookean", "confined", 2, None),
    ("neo-hookean", "confined", None, 0.7),
    ("gent", "confined", 2, None),
    ("gent", "isotropic", 1, None),
    ("gent", "confined", None, 0.7),  # the numerical path
    ("gent", "confined", None, 1.2),
]


@pytest.mark.parametrize("law,base,direction,angle", SCAN_CASES)
def test_spinodals_kstar_and_band_against_brute_force(law, base, direction, angle):
    where = {"base": base, "direction": direction, "angle": angle}
    p = _params(law, ell=2.0, G=0.03, K=0.03, phi0=1.0, phi_mean=0.4)
    if law == "gent":
        p["Jm"] = 8.0
    chi_m = st2.chi_spinodal_macroscopic(p, **where)
    chi_p = st2.chi_spinodal_patterned(p, **where)
    chi_l = st2.chi_local_maximum(p, **where)
    assert st2.has_patterned_spinodal(p, **where)
    assert chi_l < chi_p < chi_m
    # the spinodals: brute-force signs of s
    for chi, delta in ((chi_p, 2e-5), (chi_m, 2e-5)):
        below, above = dict(p, chi=chi - delta), dict(p, chi=chi + delta)
        if chi is chi_p:
            assert _unstable_somewhere(above, base, direction, angle)
            assert not _unstable_somewhere(below, base, direction, angle)
        else:  # long waves: the sign of s / K^2 at small K
            K = 1e-4
            assert st2.growth_rate(K, above, **where) > 0 > st2.growth_rate(K, below, **where)
    # the four cases, k* and the band at one chi in each
    chis = {1: chi_m + 0.2, 2: 0.5 * (chi_p + chi_m), 3: 0.5 * (chi_l + chi_p), 4: chi_l - 0.2}
    for case, chi in chis.items():
        q = dict(p, chi=chi)
        assert st2.instability_case(q, **where) == case
        K, s = _scan(q, **where)
        dK = K[1]
        interior = np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] > s[2:])) + 1
        k_star, s_max = st2.most_unstable_wavenumber(q, **where)
        k1, k2 = st2.unstable_band(q, **where)
        if case == 4:
            assert interior.size == 0 and np.all(np.diff(s) < 0)
            assert k_star == 0 and s_max == 0 and np.isnan(k1) and np.isnan(k2)
            continue
        assert interior.size == 1
        i = interior[0]
        assert abs(k_star - K[i]) <= dK
        assert s_max >= s[i] and s_max == pytest.approx(s[i], rel=1e-7, abs=1e-16)
        if case >= 3:
            assert s_max < 0 and np.isnan(k1) and np.isnan(k2) and np.all(s[1:] < 0)
            continue
        positive = K[s > 0]
        assert abs(k2 - positive.max()) <= dK
        if case == 1:
            assert k1 == 0 and s[1] > 0
        else:
            assert abs(k1 - positive.min()) <= dK and s[1] < 0
        # lab-frame values are the reference ones over the stretch
        lam = st2.stretch(q, **where)
        kl, _ = st2.most_unstable_wavenumber(q, frame="lab", **where)
        assert kl == pytest.approx(k_star / lam, rel=1e-14)


@pytest.mark.parametrize("base,direction", [("confined", 1), ("confined", 2), ("isotropic", 1)])
def test_numerical_path_agrees_with_the_closed_forms(base, direction):
    from gelphase.twod.stability import _analysis, _setup, _unit_direction

    rng = np.random.default_rng(5)
    n = 300
    pb = rng.uniform(0.2, 0.7, n)
    p = {"phi_mean": pb, "chi": rng.uniform(1.8, 3.5, n), "G": rng.uniform(0, 0.08, n),
         "K": rng.uniform(0, 0.08, n), "ell": rng.uniform(0, 4, n), "rheology": "gent",
         "Jm": (1 / pb) ** 2 + rng.uniform(0.5, 20, n)}
    d1, d2 = _unit_direction(direction, None)
    _, m = _setup(p, {}, base, d1, d2, ("phi_mean", "chi"))
    closed = _analysis(m, need_chi=True)
    numeric = _analysis(m, need_chi=True, force_numeric=True)
    assert set(np.unique(closed["case"])) == {1, 2, 3, 4}
    assert np.array_equal(closed["case"], numeric["case"])
    assert np.array_equal(closed["patterned"], numeric["patterned"])
    for key in ("chi_macro", "chi_patterned", "chi_local_max", "s_max"):
        assert np.allclose(closed[key], numeric[key], rtol=1e-10, atol=1e-14), key
    for key in ("k_star", "k1", "k2"):
        assert np.allclose(closed[key], numeric[key], rtol=1e-7, atol=1e-9, equal_nan=True), key


def test_vectorised_results_equal_pointwise_ones():
    chi = np.array([2.3, 2.6, 3.0])
    angle = np.array([[0.0], [0.7], [np.pi / 2]])
    p = _params("gent", ell=2.0, G=0.03, K=0.03, phi0=1.0, Jm=8.0)
    k_star, s_max = st2.most_unstable_wavenumber(p, base="confined", angle=angle, chi=chi)
    assert k_star.shape == (3, 3)
    for i in range(3):
        for j in range(3):
            one = st2.summary(dict(p, chi=chi[j]), base="confined", angle=float(angle[i, 0]))
            assert k_star[i, j] == pytest.approx(one["k_star"], rel=1e-12)
            assert s_max[i, j] == pytest.approx(one["s_max"], rel=1e-12)
    # angle 0 and pi/2 are the axes, up to the rounding of cos(pi/2)
    ax2 = st2.summary(dict(p, chi=2.6), base="confined", direction=2)
    assert k_star[2, 1] == pytest.approx(ax2["k_star"], rel=1e-9)


# -------------------------------------------------------------------- parameter rules
def test_parameter_rules_of_the_2d_model():
    p = {"phi_mean": 0.4, "chi": 3.0, "G": 0.01, "K": 0.01, "ell": 2.0}
    with pytest.raises(ParameterError) as err:
        st2.growth_rate(1.0, p, base="confined", flux="B")
    assert str(err.value) == (
        "flux = 'B' is not available in two dimensions: the 2D dynamics is Onsager's gradient "
        "flow, which is flux form 'A'; form 'B' is not a gradient flow and has no 2D form")
    with pytest.raises(ParameterError) as err:
        st2.summary(Parameters(**p), base="isotropic")  # Parameters' default stress is "paper"
    assert str(err.value) == (
        "stress = 'paper' is not available in two dimensions: the paper's non-variational "
        "stress has no unique 2D form; use stress = 'variational'")
    with pytest.raises(ParameterError) as err:
        st2.summary(p, base="free")
    assert str(err.value) == (
        "base = 'free' is not a known base state: choose one of ('isotropic', 'confined') "
        "(isotropic: Fbar = sqrt(J) I, confined: Fbar = diag(J, 1))")
    with pytest.raises(ParameterError) as err:
        st2.summary(p, base="confined", direction=3)
    assert str(err.value) == "direction = 3 is not a reference axis: choose 1 (X1) or 2 (X2)"
    with pytest.raises(ParameterError, match="give either direction or angle"):
        st2.summary(p, base="confined", direction=2, angle=0.3)
    with pytest.raises(ParameterError, match="phi_mean = 1.5 is out of range"):
        st2.summary(dict(p, phi_mean=1.5), base="confined")
    # Gent: the isotropic state of J = 2.5 has I1 - 3 = 2 (J - 1) = 3, the confined one J^2 - 1
    gent = dict(p, rheology="gent", Jm=4.0)
    assert st2.summary(gent, base="isotropic")["case"] in (1, 2, 3, 4)
    with pytest.raises(ParameterError) as err:
        st2.summary(gent, base="confined")
    assert str(err.value) == (
        "the homogeneous state is not admissible for rheology = 'gent' in two dimensions "
        "(gF:gF - 2 < Jm (I1 - 3 of the smoothed deformation below Jm)) at base = 'confined' "
        "(Fbar = diag(J, 1)): Fbar:Fbar - 2 = 5.25 at J_mean = phi0/phi_mean = 2.5")
    v = resolve_parameters(p, {}, base="confined")
    assert v["stress"] == "variational" and v["flux"] == "A"
