"""The plane-strain (2D) methods of the network laws: their restrictions to the 1D law, their
local limit and their derivatives, for every registered law that has a 2D form."""

from __future__ import annotations

import numpy as np
import pytest

from gelphase.model.laws import get_law, registered_laws

LAWS_2D = [name for name in registered_laws() if get_law(name).two_dimensional]


def _arguments(law, G=0.013, K=0.021):
    return (G, K, *(law.example[p.name] for p in law.parameters))


def test_the_registered_laws_have_a_2d_form():
    assert set(LAWS_2D) >= {"neo-hookean", "gent"}


@pytest.mark.parametrize("name", LAWS_2D)
def test_uniaxial_restriction_is_the_1d_law(name):
    """F = diag(J, 1), gF = diag(J~, 1): F:gF - 2 = J J~ - 1 and gF:gF - 2 = J~^2 - 1."""
    law = get_law(name)
    a = _arguments(law)
    rng = np.random.default_rng(1)
    J = rng.uniform(0.6, 3.5, 200)
    Jt = np.clip(J * rng.uniform(0.8, 1.25, 200), 0.6, 3.5)
    e2 = law.nonlocal_energy_2d(J * Jt - 1.0, Jt * Jt - 1.0, J, Jt, a)
    assert np.allclose(e2, law.nonlocal_energy(J, Jt, a), rtol=1e-13, atol=1e-15)
    # the local plane-strain law under uniaxial strain is the 1D W(J)
    assert np.allclose(law.energy_2d(J * J - 1.0, J, a), law.energy(J, np.log(J), a),
                       rtol=1e-13, atol=1e-15)
    # and for ell = 0 (gF = F, gJ = J) the non-local density is the local one
    i1 = rng.uniform(-0.5, 8.0, 200)
    assert np.allclose(law.nonlocal_energy_2d(i1, i1, J, J, a), law.energy_2d(i1, J, a),
                       rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("name", LAWS_2D)
def test_local_2d_law_from_the_deformation_gradient(name):
    """W(F) is frame indifferent and isotropic: rotations on either side change nothing."""
    law = get_law(name)
    a = _arguments(law)
    rng = np.random.default_rng(2)
    F = np.eye(2) + 0.4 * rng.standard_normal((50, 2, 2))
    F = F[np.linalg.det(F) > 0.2]
    th = rng.uniform(0, 2 * np.pi, (2, len(F)))
    R = lambda t: np.stack([np.stack([np.cos(t), -np.sin(t)], -1),  # noqa: E731
                            np.stack([np.sin(t), np.cos(t)], -1)], -2)
    W = lambda F: law.energy_2d((F * F).sum((-1, -2)) - 2.0, np.linalg.det(F), a)  # noqa: E731
    assert np.allclose(W(R(th[0]) @ F @ R(th[1])), W(F), rtol=1e-13)


@pytest.mark.parametrize("name", LAWS_2D)
def test_derivatives_of_the_nonlocal_2d_energy(name):
    law = get_law(name)
    a = _arguments(law)
    x0 = np.array([1.3, 0.9, 1.8, 1.6])  # (c, y, J, J~)
    e = lambda x: law.nonlocal_energy_2d(*x, a)  # noqa: E731
    grad = np.array(law.nonlocal_energy_2d_gradient(*x0, a), dtype=float)
    hess = np.array([[float(v) for v in row] for row in law.nonlocal_energy_2d_hessian(*x0, a)])
    h = 1e-5
    eye = np.eye(4)
    fd_grad = np.array([(e(x0 + h * eye[i]) - e(x0 - h * eye[i])) / (2 * h) for i in range(4)])
    fd_hess = np.array([[(e(x0 + h * (eye[i] + eye[j])) - e(x0 + h * (eye[i] - eye[j]))
                          - e(x0 - h * (eye[i] - eye[j])) + e(x0 - h * (eye[i] + eye[j])))
                         / (4 * h * h) for j in range(4)] for i in range(4)])
    assert np.allclose(grad, fd_grad, rtol=1e-8, atol=1e-10)
    assert np.allclose(hess, hess.T)
    assert np.allclose(hess, fd_hess, rtol=1e-5, atol=1e-6)


def test_gent_2d_admissible_set_and_stiffening():
    law = get_law("gent")
    a = (0.01, 0.01, 4.0)
    y = np.array([3.9, 4.0, 4.1])
    assert list(law.admissible_2d(y, 1.0, 1.0, a)) == [True, False, False]
    # the excess diverges at the limit and vanishes as Jm -> infinity
    assert law.nonlocal_energy_2d(1.0, 3.999999, 2.0, 2.0, a) > 0.05
    neo = get_law("neo-hookean")
    e_neo = neo.nonlocal_energy_2d(1.0, 2.0, 2.0, 1.5, a[:2])
    e_gent = law.nonlocal_energy_2d(1.0, 2.0, 2.0, 1.5, (0.01, 0.01, 1e9))
    assert e_gent == pytest.approx(e_neo, rel=1e-8)
