"""The numba kernels of :mod:`cortex.force_kernels` (imported only when numba is installed and
enabled; cached on disk by numba): the loop forms of :func:`cortex.forces.force_coefficients` and
of :func:`cortex.assembly.velocity_block`'s Cartesian case."""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def force_coefficients(e, x2, nrm, gi, dgi, lg, c, dc, cup, dcup, nd, eta_s, lam):
    """vt (N,3,6,3), vn, moment, zeta (N,3,6): the same sums as the numpy code, node by node.

    e (N,2,3) tangents, x2 (N,2,2,3) ∂_a∂_b X, nrm (N,3), gi (N,2,2) g^ab, dgi (N,γ,2,2),
    lg (N,2) Γ_γ, c / dc: C_ab and ∂_γ C_ab, cup / dcup: C^ab and ∂_γ C^ab, nd (N,γ,3) ∂_γ n."""
    n = e.shape[0]
    vt = np.zeros((n, 3, 6, 3))
    vn = np.zeros((n, 3, 6))
    moment = np.zeros((n, 3, 6))
    zeta = np.zeros((n, 3, 6))
    lt = np.empty((2, 2, 2, 2))
    dl = np.empty((2, 2, 2, 2, 2))
    flux = np.empty((2, 2, 2))
    q1 = np.empty((3, 2, 2))
    q2 = np.empty((3, 2, 2, 2))
    for p in range(n):
        g = gi[p]
        d = dgi[p]
        # L^abmv and ∂_γ L^abmv
        for a in range(2):
            for b in range(2):
                for m in range(2):
                    for v in range(2):
                        val = eta_s * (g[a, m] * g[b, v] + g[a, v] * g[b, m])
                        if lam != 0.0:
                            val += lam * (g[a, b] * g[m, v])
                        lt[a, b, m, v] = val
                        for y in range(2):
                            dv = eta_s * (d[y, a, m] * g[b, v] + g[a, m] * d[y, b, v]
                                          + d[y, a, v] * g[b, m] + g[a, v] * d[y, b, m])
                            if lam != 0.0:
                                dv += lam * (d[y, a, b] * g[m, v] + g[a, b] * d[y, m, v])
                            dl[y, a, b, m, v] = dv
        # flux^bmv = ∂_γ L^γbmv + Γ_γ L^γbmv
        for b in range(2):
            for m in range(2):
                for v in range(2):
                    flux[b, m, v] = dl[0, 0, b, m, v] + dl[1, 1, b, m, v] + (lg[p, 0] * lt[0, b, m, v]
                                                                           + lg[p, 1] * lt[1, b, m, v])
        for i in range(3):
            for m in range(2):
                for v in range(2):
                    s = 0.0
                    for b in range(2):
                        s += e[p, b, i] * flux[b, m, v]
                    t = 0.0
                    for a in range(2):
                        for b in range(2):
                            t += x2[p, a, b, i] * lt[a, b, m, v]
                    q1[i, m, v] = s + t
                    for y in range(2):
                        q2[i, y, m, v] = e[p, 0, i] * lt[y, 0, m, v] + e[p, 1, i] * lt[y, 1, m, v]
        for i in range(3):
            # tangential velocity: gradient slots Σ_m q1[i,m,v] e_m + Σ_gm q2[i,g,m,v] ∂_m∂_g X
            for v in range(2):
                for l in range(3):
                    s = q1[i, 0, v] * e[p, 0, l] + q1[i, 1, v] * e[p, 1, l]
                    t = 0.0
                    for y in range(2):
                        for m in range(2):
                            t += q2[i, y, m, v] * x2[p, m, y, l]
                    vt[p, i, 1 + v, l] = s + t
            # Hessian slots from h[g,v] = Σ_m q2[i,g,m,v] e_m
            for l in range(3):
                h00 = q2[i, 0, 0, 0] * e[p, 0, l] + q2[i, 0, 1, 0] * e[p, 1, l]
                h11 = q2[i, 1, 0, 1] * e[p, 0, l] + q2[i, 1, 1, 1] * e[p, 1, l]
                h01 = q2[i, 0, 0, 1] * e[p, 0, l] + q2[i, 0, 1, 1] * e[p, 1, l]
                h10 = q2[i, 1, 0, 0] * e[p, 0, l] + q2[i, 1, 1, 0] * e[p, 1, l]
                vt[p, i, 3, l] = h00
                vt[p, i, 4, l] = h11
                vt[p, i, 5, l] = h01 + h10
            # normal velocity
            s = 0.0
            for m in range(2):
                for v in range(2):
                    s += q1[i, m, v] * c[p, m, v]
            t = 0.0
            for y in range(2):
                for m in range(2):
                    for v in range(2):
                        t += q2[i, y, m, v] * dc[p, y, m, v]
            vn[p, i, 0] = s + t
            for y in range(2):
                s = 0.0
                for m in range(2):
                    for v in range(2):
                        s += q2[i, y, m, v] * c[p, m, v]
                vn[p, i, 1 + y] = s
        # isotropic tensions: ζ g^ab and M C^ab (+ the normal tension of M)
        for which in range(2):
            for i in range(3):
                s = 0.0
                for b in range(2):
                    if which == 0:
                        fl = d[0, 0, b] + d[1, 1, b] + lg[p, 0] * g[0, b] + lg[p, 1] * g[1, b]
                    else:
                        fl = dcup[p, 0, 0, b] + dcup[p, 1, 1, b] + lg[p, 0] * cup[p, 0, b] + lg[p, 1] * cup[p, 1, b]
                    s += fl * e[p, b, i]
                t = 0.0
                for a in range(2):
                    for b in range(2):
                        t += (g[a, b] if which == 0 else cup[p, a, b]) * x2[p, a, b, i]
                if which == 0:
                    zeta[p, i, 0] = s + t
                else:
                    moment[p, i, 0] = s + t
                for y in range(2):
                    if which == 0:
                        zeta[p, i, 1 + y] = g[y, 0] * e[p, 0, i] + g[y, 1] * e[p, 1, i]
                    else:
                        nf = d[0, 0, y] + d[1, 1, y] + lg[p, 0] * g[0, y] + lg[p, 1] * g[1, y]
                        moment[p, i, 1 + y] = ((cup[p, y, 0] * e[p, 0, i] + cup[p, y, 1] * e[p, 1, i])
                                               + nf * nrm[p, i]) + (g[0, y] * nd[p, 0, i] + g[1, y] * nd[p, 1, i])
            # the moment's Hessian slots: g^ab n
        for i in range(3):
            moment[p, i, 3] = g[0, 0] * nrm[p, i]
            moment[p, i, 4] = g[1, 1] * nrm[p, i]
            moment[p, i, 5] = g[0, 1] * nrm[p, i] + g[1, 0] * nrm[p, i]
    return vt, vn, moment, zeta


@numba.njit(cache=True, nogil=True)
def velocity_block(vt, vn, weights, normal_s):
    """The deformable shell's velocity blocks (N,S,3,3) of :func:`cortex.assembly.velocity_block`:
    block[a,i,d] = cw[a,i,d] + (vn·w[a,i] − cw[a,i,:]·ν_a) ν_a,d with cw[a,i,l] = Σ_k vt[i,k,l] w[k,a]
    (the projector P = I − ν⊗ν of the stencil node a applied to the tangential part)."""
    n, nk, width = weights.shape
    out = np.empty((n, width, 3, 3))
    cw = np.empty((3, 3))
    for p in range(n):
        for a in range(width):
            nu0, nu1, nu2 = normal_s[p, a, 0], normal_s[p, a, 1], normal_s[p, a, 2]
            for i in range(3):
                vnw = 0.0
                for l in range(3):
                    s = 0.0
                    for k in range(nk):
                        s += vt[p, i, k, l] * weights[p, k, a]
                    cw[i, l] = s
                for k in range(nk):
                    vnw += vn[p, i, k] * weights[p, k, a]
                along = vnw - (cw[i, 0] * nu0 + cw[i, 1] * nu1 + cw[i, 2] * nu2)
                out[p, a, i, 0] = cw[i, 0] + along * nu0
                out[p, a, i, 1] = cw[i, 1] + along * nu1
                out[p, a, i, 2] = cw[i, 2] + along * nu2
    return out
