"""The numba kernels of :mod:`cortex.axisym.kernels` (imported only when numba is installed and
enabled; cached on disk by numba). Each is the loop form of the numpy code named in its caller."""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def evaluate(poly, col, j, t, spacing, out):  # pragma: no cover - compiled
    """Derivatives 0..3 of the raw periodic spline (interval j + 3 of the table, column col)."""
    a0 = poly[j, 0, col]
    a1 = poly[j, 1, col]
    a2 = poly[j, 2, col]
    a3 = poly[j, 3, col]
    a4 = poly[j, 4, col]
    a5 = poly[j, 5, col]
    out[0] = a0 + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    out[1] = (a1 + t * (2.0 * a2 + t * (3.0 * a3 + t * (4.0 * a4 + t * 5.0 * a5)))) / spacing
    out[2] = (2.0 * a2 + t * (6.0 * a3 + t * (12.0 * a4 + t * 20.0 * a5))) / (spacing * spacing)
    out[3] = (6.0 * a3 + t * (24.0 * a4 + t * 60.0 * a5)) / (spacing * spacing * spacing)


@numba.njit(cache=True, nogil=True)
def coefficients(s, spacing, n, xz_poly, zeta_poly, pole_zone, e, r, K, eta_b, eta_cb, A, b, d,
                 out):  # pragma: no cover - compiled
    m = s.size
    zp3 = np.empty((zeta_poly.shape[0], 6, 1))
    zp3[:, :, 0] = zeta_poly
    vx = np.empty(4)
    vz = np.empty(4)
    vzeta = np.empty(4)
    mx = np.empty(4)
    mz = np.empty(4)
    mzeta = np.empty(4)
    for i in range(m):
        si = s[i]
        u = si / spacing
        jf = np.floor(u)
        t = u - jf
        j = int(jf) + 3
        if j > n + 3:
            j = n + 3
        evaluate(xz_poly, 0, j, t, spacing, vx)
        evaluate(xz_poly, 1, j, t, spacing, vz)
        evaluate(zp3, 0, j, t, spacing, vzeta)
        if abs(si) < pole_zone:  # the exact odd (x) / even (z, zeta) part about the pole
            u = -si / spacing
            jf = np.floor(u)
            t = u - jf
            j = int(jf) + 3
            evaluate(xz_poly, 0, j, t, spacing, mx)
            evaluate(xz_poly, 1, j, t, spacing, mz)
            evaluate(zp3, 0, j, t, spacing, mzeta)
            sign = 1.0
            for nu in range(4):  # d^nu/ds^nu f(-s) = (-1)^nu f^(nu)(-s)
                vx[nu] = 0.5 * (vx[nu] + (-sign) * mx[nu])
                vz[nu] = 0.5 * (vz[nu] + sign * mz[nu])
                vzeta[nu] = 0.5 * (vzeta[nu] + sign * mzeta[nu])
                sign = -sign
        x, xp, xpp, xppp = vx[0], vx[1], vx[2], vx[3]
        z, zp, zpp, zppp = vz[0], vz[1], vz[2], vz[3]
        zeta = vzeta[0]
        # the geometry (Shape.geometry)
        jac = np.hypot(xp, zp)
        cos_psi = xp / jac
        sin_psi = zp / jac
        cross = xp * zpp - zp * xpp
        jac3 = jac ** 3.0
        c1 = cross / jac3
        dc1_label = (xp * zppp - zp * xppp) / jac3 - 3.0 * cross * (xp * xpp + zp * zpp) / jac ** 5.0
        dc1 = dc1_label / jac
        pole = si <= 0.0
        if pole:
            c = 0.0
            c2 = c1
        else:
            c = xp / (jac * x)
            c2 = sin_psi / x
        dH = dc1 + c * (c1 - c2)
        flux = 2.0 * np.pi * x
        if pole:
            kappa = c1
            two_eta_b = 2.0 * eta_b
            A[i, 0, 1] = 1.0 / two_eta_b * jac
            A[i, 0, 4] = -kappa / two_eta_b * jac
            A[i, 0, 2] = -kappa * jac
            b[i, 0] = -zeta / two_eta_b * jac
            A[i, 2, 3] = 1.0 * jac
            A[i, 3, 2] = -kappa * kappa * jac
            A[i, 3, 4] = -0.5 / eta_cb * jac
            A[i, 4, 5] = 1.0 * jac
            A[i, 5, 1] = kappa * jac
            d[i, 5] = -0.5 * jac
            flux = 0.0
        else:
            # (ode.deformable_coefficients, then times J)
            A[i, 0, 0] = (-r * c) * jac
            A[i, 0, 1] = (1.0 / e) * jac
            A[i, 0, 2] = (-r * c2 - c1) * jac
            A[i, 0, 4] = (-c1 / e) * jac
            A[i, 1, 0] = (K * c * c) * jac
            A[i, 1, 1] = (-(1.0 - r) * c) * jac
            A[i, 1, 2] = (K * c * c2) * jac
            A[i, 1, 4] = (-c * ((c1 - c2) - (1.0 - r) * c1)) * jac
            A[i, 1, 5] = (-c1) * jac
            A[i, 2, 3] = jac
            A[i, 3, 3] = (-c) * jac
            A[i, 3, 2] = (-(c1 * c1 + c2 * c2)) * jac
            A[i, 3, 0] = dH * jac
            A[i, 3, 4] = (-1.0 / eta_cb) * jac
            A[i, 4, 5] = jac
            A[i, 5, 1] = (c1 + r * c2) * jac
            A[i, 5, 4] = (c2 * (c2 - r * c1)) * jac
            A[i, 5, 0] = (K * c * c2) * jac
            A[i, 5, 2] = (K * c2 * c2) * jac
            A[i, 5, 5] = (-c) * jac
            b[i, 0] = (-zeta / e) * jac
            b[i, 1] = ((1.0 - r) * c * zeta) * jac
            b[i, 5] = ((1.0 - r) * c2 * zeta) * jac
            d[i, 5] = -jac
        out[0, i] = flux * jac
        out[1, i] = zeta
        out[2, i] = x
        out[3, i] = z
        out[4, i] = jac
        out[5, i] = cos_psi
        out[6, i] = sin_psi
        out[7, i] = c1
        out[8, i] = c2
        out[9, i] = dH
        out[10, i] = c


@numba.njit(cache=True, nogil=True)
def band(a_nodes, a_mid, h, kl, ku, p, bc_rows, bc_cols, ab):  # pragma: no cover - compiled
    """left = -I - h/6 (A_i + 2 A_m + h/2 A_m A_i), right = I - h/6 (A_j + 2 A_m - h/2 A_m A_j)."""
    n, k = a_nodes.shape[0], a_nodes.shape[1]
    top = kl + ku
    for i in range(n - 1):
        hi = h[i]
        half = 0.5 * hi
        sixth = -hi / 6.0
        for r in range(k):
            row = p + k * i + r
            for c in range(k):
                left = 0.0
                right = 0.0
                for q in range(k):
                    left += a_mid[i, r, q] * a_nodes[i, q, c]
                    right += a_mid[i, r, q] * a_nodes[i + 1, q, c]
                mid2 = 2.0 * a_mid[i, r, c]
                left = (left * half + a_nodes[i, r, c] + mid2) * sixth
                right = (right * -half + a_nodes[i + 1, r, c] + mid2) * sixth
                if r == c:
                    left -= 1.0
                    right += 1.0
                col = k * i + c
                ab[top + row - col, col] = left
                ab[top + row - col - k, col + k] = right
    for m in range(bc_rows.size):
        ab[top + bc_rows[m] - bc_cols[m], bc_cols[m]] = 1.0


@numba.njit(cache=True, nogil=True)
def sources(a_mid, b_nodes, b_mid, h, p, rhs):  # pragma: no cover - compiled
    """h/6 (b_i + b_j + 4 b_m - h/2 A_m (b_j - b_i)) per interval and source column."""
    n, k, nc = b_nodes.shape
    for i in range(n - 1):
        hi = h[i]
        for c in range(nc):
            for r in range(k):
                prod = 0.0
                for q in range(k):
                    prod += a_mid[i, r, q] * (b_nodes[i + 1, q, c] - b_nodes[i, q, c])
                rhs[p + k * i + r, c] = hi / 6.0 * (b_nodes[i, r, c] + b_nodes[i + 1, r, c] + 4.0 * b_mid[i, r, c]
                                                    - 0.5 * hi * prod)


@numba.njit(cache=True, nogil=True)
def _ode_rhs(a, b, d, point, r, k, y, pressure, deformable):  # pragma: no cover - compiled
    """Row r of the linear ODE's right-hand side at ``point``: Σ_q a[point, r, q] y_q + b[point, r]
    (+ d[point, r] p for the deformable shell)."""
    out = 0.0
    for q in range(k):
        out += a[point, r, q] * y[q]
    out += b[point, r]
    if deformable:
        out += d[point, r] * pressure
    return out


@numba.njit(cache=True, nogil=True)
def rms(y, f, h, a, b, d, flux, scale, rows, deformable, w, out):  # pragma: no cover - compiled
    m = h.size
    k = a.shape[1]
    pressure = y[y.shape[0] - 1, 0]
    yy = np.empty(rows)
    dy = np.empty(rows)
    for i in range(m):
        hi = h[i]
        total = 0.0
        for side in range(2):
            point = side * m + i
            for r in range(rows):
                y0, y1 = y[r, i], y[r, i + 1]
                hf0, hf1 = f[r, i] * hi, f[r, i + 1] * hi
                yy[r] = w[0, side] * y0 + w[1, side] * hf0 + w[2, side] * y1 + w[3, side] * hf1
                dy[r] = w[4, side] * ((y0 - y1) / hi) + (w[5, side] * hf0 + w[6, side] * hf1) / hi
            for r in range(rows):
                if r < k:
                    fr = _ode_rhs(a, b, d, point, r, k, yy, pressure, deformable)
                else:  # V' = flux v^n
                    fr = flux[point] * yy[2]
                res = (dy[r] - fr) / (scale + abs(fr))
                total += res * res
        out[i] = np.sqrt(0.5 * 49.0 / 90.0 * total)


@numba.njit(cache=True, nogil=True)
def equation(y, f, h, a_mid, b_mid, d_mid, k, deformable):  # pragma: no cover - compiled
    n = y.shape[1]
    pressure = y[y.shape[0] - 1, 0]
    ym = np.empty(k)
    worst = np.zeros(k)
    scale = np.zeros(k)
    for r in range(k):
        for i in range(n - 1):
            step = abs(y[r, i + 1] - y[r, i])
            if step > scale[r]:
                scale[r] = step
        if scale[r] <= 0.0:
            scale[r] = 1.0
    for i in range(n - 1):
        hi = h[i]
        for r in range(k):
            ym[r] = 0.5 * (y[r, i] + y[r, i + 1]) - hi / 8.0 * (f[r, i + 1] - f[r, i])
        for r in range(k):
            fm = _ode_rhs(a_mid, b_mid, d_mid, i, r, k, ym, pressure, deformable)
            res = abs(y[r, i + 1] - y[r, i] - hi / 6.0 * (f[r, i] + 4.0 * fm + f[r, i + 1])) / scale[r]
            if res > worst[r]:
                worst[r] = res
    return worst.max()


@numba.njit(cache=True, nogil=True)
def _value_slope(poly, col, pole, s, spacing, pole_zone):  # pragma: no cover - compiled
    """Value and slope of column col of a parity spline at s (the exact odd/even part near the pole)."""
    value, slope = _poly_value_slope(poly, col, s, spacing)
    if abs(s) < pole_zone:
        mvalue, mslope = _poly_value_slope(poly, col, -s, spacing)
        value = 0.5 * (value + pole * mvalue)
        slope = 0.5 * (slope - pole * mslope)
    return value, slope


@numba.njit(cache=True, nogil=True)
def _poly_value_slope(poly, col, s, spacing):  # pragma: no cover - compiled
    """Value and slope at s of column col of the spline's interval polynomials (Horner's rule)."""
    u = s / spacing
    jf = np.floor(u)
    t = u - jf
    j = int(jf) + 3
    a1, a2, a3, a4, a5 = poly[j, 1, col], poly[j, 2, col], poly[j, 3, col], poly[j, 4, col], poly[j, 5, col]
    value = poly[j, 0, col] + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    slope = (a1 + t * (2.0 * a2 + t * (3.0 * a3 + t * (4.0 * a4 + t * 5.0 * a5)))) / spacing
    return value, slope


@numba.njit(cache=True, nogil=True)
def _at_fraction(poly, row, col, t, spacing):  # pragma: no cover - compiled
    """Value and slope of column col of interval table row ``row`` at the fraction t."""
    a1, a2, a3, a4, a5 = poly[row, 1, col], poly[row, 2, col], poly[row, 3, col], poly[row, 4, col], poly[row, 5, col]
    value = poly[row, 0, col] + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    slope = (a1 + t * (2.0 * a2 + t * (3.0 * a3 + t * (4.0 * a4 + t * 5.0 * a5)))) / spacing
    return value, slope


@numba.njit(cache=True, nogil=True)
def _gauss_point(poly, col, pole, j, t, spacing):  # pragma: no cover - compiled
    """Value and slope at s = (j + t) h, 0 < t < 1, as ParitySpline.at_fractions: within three
    spacings of the pole the exact odd/even part, the mirror point -s in interval -j-1 at 1 - t."""
    value, slope = _at_fraction(poly, j + 3, col, t, spacing)
    if j < 3:
        mvalue, mslope = _at_fraction(poly, 2 - j, col, 1.0 - t, spacing)
        value = 0.5 * (value + pole * mvalue)
        slope = 0.5 * (slope - pole * mslope)
    return value, slope


@numba.njit(cache=True, nogil=True)
def arc_lengths(poly, spacing, n, pole_zone, nodes, weights, out):  # pragma: no cover - compiled
    """Cumulative arc lengths (N + 1, 2) of the curves (columns x_l, x_e, z_l, z_e; x odd, z even at
    the pole) at the knots: per interval h sum_k w_k |X'(s_j + h t_k)|, summed up (6-point Gauss)."""
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    for j in range(n):
        total_l = 0.0
        total_e = 0.0
        for q in range(nodes.size):
            t = nodes[q]
            _, xl = _gauss_point(poly, 0, -1.0, j, t, spacing)
            _, xe = _gauss_point(poly, 1, -1.0, j, t, spacing)
            _, zl = _gauss_point(poly, 2, 1.0, j, t, spacing)
            _, ze = _gauss_point(poly, 3, 1.0, j, t, spacing)
            total_l += np.hypot(xl, zl) * weights[q]
            total_e += np.hypot(xe, ze) * weights[q]
        out[j + 1, 0] = out[j, 0] + spacing * total_l
        out[j + 1, 1] = out[j, 1] + spacing * total_e


@numba.njit(cache=True, nogil=True)
def newton_labels(poly, spacing, pole_zone, lab, targets, ratio, tol, max_iter, lower, upper):  # pragma: no cover
    """Newton's iteration of invert_arc_length on all points at once (odd/odd deviation spline, one
    column per curve), in place; returns the iterations done, -1 for a non-finite step, 0 when an
    iterate leaves [lower, upper] (the caller continues with the numpy path)."""
    m, nc = lab.shape
    new = np.empty((m, nc))
    for it in range(max_iter):
        change = 0.0
        for i in range(m):
            for c in range(nc):
                s = lab[i, c]
                if not (lower <= s <= upper):
                    return 0
                d, dd = _value_slope(poly, c, -1.0, s, spacing, pole_zone)
                new[i, c] = s - (s / ratio[c] + d - targets[i, c]) / (1.0 / ratio[c] + dd)
                step = abs(new[i, c] - s)
                if not step <= change:
                    change = step if np.isfinite(step) else np.inf
        lab[:, :] = new
        if not np.isfinite(change):
            return -1
        if change <= tol:
            return it + 1
    return max_iter + 1


@numba.njit(cache=True, nogil=True)
def volume_area(poly, spacing, n, pole_zone, nodes, weights):  # pragma: no cover - compiled
    """(2 pi sum w x^2 z', 4 pi sum w x |X'|) over the 6 Gauss points of every knot interval of the
    (x odd, z even) shape spline: model.volume_and_area."""
    volume = 0.0
    area = 0.0
    for j in range(n):
        for q in range(nodes.size):
            w = spacing * weights[q]
            x, xp = _gauss_point(poly, 0, -1.0, j, nodes[q], spacing)
            _, zp = _gauss_point(poly, 1, 1.0, j, nodes[q], spacing)
            volume += w * x * x * zp
            area += w * x * np.hypot(xp, zp)
    return 2.0 * np.pi * volume, 4.0 * np.pi * area


@numba.njit(cache=True, nogil=True)
def values_at(poly, s, columns, pole, spacing, pole_zone, out):  # pragma: no cover - compiled
    """ParitySpline.values_at: column columns[i] (parity pole[i] at the pole) at s[i], into out."""
    for i in range(s.size):
        si = s[i]
        c = columns[i]
        u = si / spacing
        jf = np.floor(u)
        t = u - jf
        j = int(jf) + 3
        value = poly[j, 0, c] + t * (poly[j, 1, c] + t * (poly[j, 2, c] + t * (poly[j, 3, c] + t * (
            poly[j, 4, c] + t * poly[j, 5, c]))))
        if abs(si) < pole_zone:
            u = -si / spacing
            jf = np.floor(u)
            t = u - jf
            j = int(jf) + 3
            mirror = poly[j, 0, c] + t * (poly[j, 1, c] + t * (poly[j, 2, c] + t * (poly[j, 3, c] + t * (
                poly[j, 4, c] + t * poly[j, 5, c]))))
            value = 0.5 * (value + pole[i] * mirror)
        out[i] = value
