# ruff: noqa: F821
r"""The stencil of the semi-discrete model: the source that the compiled kernels are made from.

The three functions below are the residual ``f(y)`` and Jacobian of
:mod:`gelphase.discretisation` for *one* combination of network law, non-local treatment and
flux form. They are never called as they stand: :mod:`gelphase.discretisation.kernels` compiles
them with numba once per combination, binding the free names

``LOCAL``, ``PRESSURE``
    constants: local elasticity (ell = 0); the elastic-pressure form of a local law under a
    flux form with ``c(phi) = phi`` (exact discrete gradient flow);
``energy``, ``stress``, ``stiffness``
    the law's W(J), W'(J), W''(J) (:class:`~gelphase.model.laws.base.NetworkLaw`);
``source``, ``source_dJ``, ``source_daux``, ``nl_stress``, ``nl_stress_daux``
    the treatment's Helmholtz sources and stress (:class:`~gelphase.model.laws.base.Treatment`);
``mobility``, ``mobility_dphi``, ``mu_weight``, ``mu_weight_dphi``
    the flux form's M(phi) and c(phi) (:class:`~gelphase.model.fluxes.base.FluxForm`);

so that no branch on the modelling choice is left in a loop (the ``LOCAL``/``PRESSURE`` branches
are compiled away). Layout: field ``f`` at point ``i`` is ``y[i * b + f]``; the Jacobian is
``blocks[i, d + 2, r, q] = d f_{i, r} / d y_{(i + d) mod n, q}``.
"""

import numpy as np


def potentials(y, b, n, dx, chi, phi0, a, mu, sig, J):
    """Chemical potential mu, the elastic driving field sig and the swelling J."""
    inv_dx2 = 1.0 / (dx * dx)
    log_phi0 = np.log(phi0)
    for i in range(n):
        ip = i + 1 if i + 1 < n else 0
        im = i - 1 if i > 0 else n - 1
        ph = y[i * b]
        lph = np.log(ph)
        mu[i] = (np.log(1.0 - ph) - lph - chi * (1.0 - 2.0 * ph)
                 + (y[ip * b] - 2.0 * ph + y[im * b]) * inv_dx2)
        Ji = phi0 / ph
        J[i] = Ji
        if LOCAL:
            if PRESSURE:  # elastic pressure p = (W - J W') / phi0
                sig[i] = (energy(Ji, log_phi0 - lph, a) - Ji * stress(Ji, a)) / phi0
            else:
                sig[i] = stress(Ji, a)
        else:
            sig[i] = nl_stress(y, i * b, a)


def rhs(y, out, b, n, dx, chi, ell, phi0, a):
    """phi_t = (F_{i+1/2} - F_{i-1/2}) / dx on phi rows, Helmholtz residuals on the others."""
    inv_dx = 1.0 / dx
    inv_dx2 = inv_dx * inv_dx
    mu = np.empty(n)
    sig = np.empty(n)
    J = np.empty(n)
    potentials(y, b, n, dx, chi, phi0, a, mu, sig, J)
    # flux through the half point i+1/2; the one through i-1/2 is carried from the step before
    prev = 0.0
    for i in range(-1, n):
        j = i if i >= 0 else n - 1
        jp = j + 1 if j + 1 < n else 0
        ph = 0.5 * (y[j * b] + y[jp * b])
        dmu = mu[jp] - mu[j]
        ds = sig[jp] - sig[j]
        if PRESSURE:
            q = mu_weight(ph) * (dmu - ds)
        else:
            q = mu_weight(ph) * dmu + ds
        f = -mobility(ph) * q * inv_dx
        if i >= 0:
            out[i * b] = (f - prev) * inv_dx
        prev = f
    if LOCAL:
        return
    c = ell * ell * inv_dx2
    for i in range(n):
        ip = i + 1 if i + 1 < n else 0
        im = i - 1 if i > 0 else n - 1
        Ji = J[i]
        jhp = 0.5 * (Ji + J[ip])
        jhm = 0.5 * (J[im] + Ji)
        cJ = c * Ji
        k = i * b
        for f in range(1, b):
            u = y[k + f]
            out[k + f] = (source(f, Ji, y, k, a) - u
                          + cJ * (jhp * (y[ip * b + f] - u) - jhm * (u - y[im * b + f])))


def jacobian(y, blocks, b, n, dx, chi, ell, phi0, a):
    """Analytic Jacobian df/dy in cyclic block-banded storage."""
    blocks[:] = 0.0
    mu = np.empty(n)
    sig = np.empty(n)
    J = np.empty(n)
    potentials(y, b, n, dx, chi, phi0, a, mu, sig, J)
    inv_dx = 1.0 / dx
    inv_dx2 = inv_dx * inv_dx
    # d mu_i / d phi_i and d(driving)_i / d phi_i for the local law
    dmu0 = np.empty(n)
    dsig = np.empty(n)
    for i in range(n):
        ph = y[i * b]
        dmu0[i] = -1.0 / (1.0 - ph) - 1.0 / ph + 2.0 * chi - 2.0 * inv_dx2
        if LOCAL:
            Ji = J[i]
            W2 = stiffness(Ji, a)
            if PRESSURE:
                dsig[i] = Ji * W2 / (ph * ph)  # dp/dphi
            else:
                dsig[i] = -W2 * Ji / ph  # dsigma/dphi
        else:
            dsig[i] = 0.0
    dphi = np.empty(4)  # d F_{j+1/2} / d phi_{j-1 .. j+2}
    daux = np.zeros((2, 4))  # d F_{j+1/2} / d aux_{j, j+1}
    for j in range(n):
        jp = j + 1 if j + 1 < n else 0
        ph = 0.5 * (y[j * b] + y[jp * b])
        mob = mobility(ph)
        dmob = 0.5 * mobility_dphi(ph)
        cw = mu_weight(ph)
        dcw = 0.5 * mu_weight_dphi(ph)
        dmu = mu[jp] - mu[j]
        ds = sig[jp] - sig[j]
        # d(dmu)/d phi_{j-1..j+2}
        g0 = -inv_dx2
        g1 = inv_dx2 - dmu0[j]
        g2 = dmu0[jp] - inv_dx2
        g3 = inv_dx2
        if PRESSURE:
            q = cw * (dmu - ds)
            dq0 = cw * g0
            dq1 = dcw * (dmu - ds) + cw * (g1 + dsig[j])
            dq2 = dcw * (dmu - ds) + cw * (g2 - dsig[jp])
            dq3 = cw * g3
        else:
            q = cw * dmu + ds
            dq0 = cw * g0
            dq1 = dcw * dmu + cw * g1 - dsig[j]
            dq2 = dcw * dmu + cw * g2 + dsig[jp]
            dq3 = cw * g3
        c = -inv_dx
        dphi[0] = c * mob * dq0
        dphi[1] = c * (dmob * q + mob * dq1)
        dphi[2] = c * (dmob * q + mob * dq2)
        dphi[3] = c * mob * dq3
        if not LOCAL:
            for f in range(1, b):
                daux[0, f] = c * mob * (-nl_stress_daux(f, y, j * b, a))
                daux[1, f] = c * mob * nl_stress_daux(f, y, jp * b, a)
        # scatter: row j gets +F_j/dx (offsets -1..2), row j+1 gets -F_j/dx (offsets -2..1)
        for o in range(4):
            blocks[j, o + 1, 0, 0] += dphi[o] * inv_dx
            blocks[jp, o, 0, 0] -= dphi[o] * inv_dx
        for f in range(1, b):
            blocks[j, 2, 0, f] += daux[0, f] * inv_dx
            blocks[j, 3, 0, f] += daux[1, f] * inv_dx
            blocks[jp, 1, 0, f] -= daux[0, f] * inv_dx
            blocks[jp, 2, 0, f] -= daux[1, f] * inv_dx
    if LOCAL:
        return
    c2 = ell * ell / (dx * dx)
    for i in range(n):
        ip = i + 1 if i + 1 < n else 0
        im = i - 1 if i > 0 else n - 1
        Ji = J[i]
        Jp = J[ip]
        Jm = J[im]
        dJ = -Ji / y[i * b]
        dJp = -Jp / y[ip * b]
        dJm = -Jm / y[im * b]
        jhp = 0.5 * (Ji + Jp)
        jhm = 0.5 * (Jm + Ji)
        k = i * b
        for f in range(1, b):
            for g in range(1, b):
                blocks[i, 2, f, g] += source_daux(f, g, Ji, y, k, a)
            u = y[k + f]
            up = y[ip * b + f]
            um = y[im * b + f]
            t = jhp * (up - u) - jhm * (u - um)
            blocks[i, 3, f, f] += c2 * Ji * jhp
            blocks[i, 1, f, f] += c2 * Ji * jhm
            blocks[i, 2, f, f] += -1.0 - c2 * Ji * (jhp + jhm)
            g_J = source_dJ(f, Ji, y, k, a) + c2 * t + c2 * Ji * 0.5 * ((up - u) - (u - um))
            g_Jp = c2 * Ji * 0.5 * (up - u)
            g_Jm = -c2 * Ji * 0.5 * (u - um)
            blocks[i, 2, f, 0] += g_J * dJ
            blocks[i, 3, f, 0] += g_Jp * dJp
            blocks[i, 1, f, 0] += g_Jm * dJm
