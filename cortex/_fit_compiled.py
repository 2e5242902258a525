"""The numba kernels of :mod:`cortex.fit_kernels` (imported only when numba is installed and
enabled; cached on disk by numba): loops over nodes, each node the formulas of the numpy code
of :mod:`cortex.fit` named in the comments, in the same order where the order matters.

The normal matrices are solved by Cholesky (they are positive definite; numpy's path uses
LAPACK's LU: the same solution to round-off, ~eps × their condition).  Status codes of a node
(``status`` arrays): 0 fitted; 1 its degree-2 fit is singular (the equilibrated eigenvalue
ratio below ``singular_ratio``: the numpy path's ValueError); 2 a numerical failure the numpy
path must decide (a pivot that is not positive, an eigenvalue iteration that did not converge,
a non-finite result).

All are compiled with numpy's error model: a division by zero gives inf or NaN as in the numpy
path (a degenerate stencil then fails, and the numpy path decides), not a ZeroDivisionError.
The helpers take whole arrays and row numbers (no slices) and are compiled without numba's
reference counting (``_nrt=False``: they allocate nothing): the atomic reference counts of the
slices and array arguments were a fifth of the 2562-node kernel's time (perf: NRT_incref and
NRT_decref).  Only the kernels called from :mod:`cortex.fit_kernels` allocate their scratch
arrays, once per call.
"""

import math

import numba
import numpy as np

OK, SINGULAR, FAILED = 0, 1, 2
TINY = np.finfo(np.float64).tiny
EPS = np.finfo(np.float64).eps


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def n_coefficients(degree):  # pragma: no cover - compiled
    return (degree + 1) * (degree + 2) // 2 - 1


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _basis(local, mask, row, scale, degree, exp_i, exp_j, coef, up, wp, basis):  # pragma: no cover - compiled
    """fit._normal_matrices' Φ of node ``row``, stored transposed, (m, K+1): the monomials
    ξ^i η^j / (i! j!) of (ξ, η) / scale (powers by repeated products, as fit._monomials), the
    entries of the node itself (column 0) and of padding entries zero.  Coefficient-major, so that
    the sums over the stencil entries (ΦᵀΦ, Φᵀh, the weights) run along contiguous memory:
    measured the quartic 2-ring Gram matrices of 642 nodes 0.53 against 0.79 ms, the same sums in
    the same order (bitwise the same results)."""
    width = local.shape[1]
    m = n_coefficients(degree)
    for a in range(width):
        if a == 0 or not mask[row, a]:
            for k in range(m):
                basis[k, a] = 0.0
            continue
        u = local[row, a, 0] / scale
        w = local[row, a, 1] / scale
        up[0] = 1.0
        wp[0] = 1.0
        up[1] = u
        wp[1] = w
        for p in range(2, degree + 1):
            up[p] = up[p - 1] * u
            wp[p] = wp[p - 1] * w
        for k in range(m):
            basis[k, a] = up[exp_i[k]] * wp[exp_j[k]] * coef[k]


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _gram(basis, width, m, alpha):  # pragma: no cover - compiled
    """α = ΦᵀΦ (S1.7)."""
    for k in range(m):
        for l in range(k, m):
            s = 0.0
            for a in range(width):
                s += basis[k, a] * basis[l, a]
            alpha[k, l] = s
            alpha[l, k] = s


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _tridiagonal(z, n, d, e):  # pragma: no cover - compiled
    """Householder reduction of the symmetric z[:n, :n] (its lower triangle; destroyed) to the
    tridiagonal form with diagonal d[:n] and off-diagonal e[1:n] (e[i] couples i − 1 and i;
    e[0] = 0): EISPACK's tred1, as Numerical Recipes' tred2 without vectors (LAPACK's dsytrd
    does the same for dsyevd)."""
    for i in range(n - 1, 0, -1):
        l = i - 1
        h = 0.0
        scl = 0.0
        if l > 0:
            for k in range(i):
                scl += abs(z[i, k])
            if scl == 0.0:
                e[i] = z[i, l]
            else:
                rs = 1.0 / scl  # (reciprocals instead of divisions in the loops: a third faster)
                for k in range(i):
                    z[i, k] *= rs
                    h += z[i, k] * z[i, k]
                f = z[i, l]
                g = -math.sqrt(h) if f >= 0.0 else math.sqrt(h)
                e[i] = scl * g
                h -= f * g
                z[i, l] = f - g
                f = 0.0
                hinv = 1.0 / h
                for j in range(i):
                    g = 0.0
                    for k in range(j + 1):
                        g += z[j, k] * z[i, k]
                    for k in range(j + 1, i):
                        g += z[k, j] * z[i, k]
                    e[j] = g * hinv
                    f += e[j] * z[i, j]
                hh = 0.5 * f * hinv
                for j in range(i):
                    f = z[i, j]
                    g = e[j] - hh * f
                    e[j] = g
                    for k in range(j + 1):
                        z[j, k] -= f * e[k] + g * z[i, k]
        else:
            e[i] = z[i, l]
    e[0] = 0.0
    for i in range(n):
        d[i] = z[i, i]


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _ql_extremes(d, e, n):  # pragma: no cover - compiled
    """(smallest, largest, converged) eigenvalue of the tridiagonal form of _tridiagonal (d, e
    destroyed) by the implicit QL iteration with Wilkinson shifts (EISPACK tql1, Numerical
    Recipes' tqli; LAPACK's dsterf is its root-free variant): all eigenvalues, the extremes kept."""
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    for l in range(n):
        it = 0
        while True:
            m = l
            while m < n - 1:
                dd = abs(d[m]) + abs(d[m + 1])
                if abs(e[m]) <= EPS * dd:
                    break
                m += 1
            if m == l:
                break
            if it == 60:
                return 0.0, 0.0, False
            it += 1
            g = (d[l + 1] - d[l]) / (2.0 * e[l])
            r = math.sqrt(g * g + 1.0)  # no overflow: |e[l]| > eps (|d_l| + |d_l+1|), so |g| < 1 / eps
            g = d[m] - d[l] + e[l] / (g + (r if g >= 0.0 else -r))
            s = 1.0
            c = 1.0
            p = 0.0
            underflow = False
            i = m - 1
            while i >= l:
                f = s * e[i]
                b = c * e[i]
                r = math.sqrt(f * f + g * g)  # f, g of the matrix's scale (unit diagonal: ≤ n)
                e[i + 1] = r
                if r == 0.0:
                    d[i + 1] -= p
                    e[m] = 0.0
                    underflow = True
                    break
                rinv = 1.0 / r
                s = f * rinv
                c = g * rinv
                g = d[i + 1] - p
                r = (d[i] - g) * s + 2.0 * c * b
                p = s * r
                d[i + 1] = g + p
                g = c * r - b
                i -= 1
            if underflow:
                continue
            d[l] -= p
            e[l] = g
            e[m] = 0.0
    lo = d[0]
    hi = d[0]
    for i in range(1, n):
        if not (d[i] == d[i]):  # NaN
            return 0.0, 0.0, False
        lo = min(lo, d[i])
        hi = max(hi, d[i])
    if not (lo == lo):
        return 0.0, 0.0, False
    return lo, hi, True


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _laguerre_root(d, e2, a, b, x, tol):  # pragma: no cover - compiled
    """The eigenvalue of the unreduced tridiagonal block a:b (diagonal d, squared couplings e2)
    next to x, x outside its spectrum: Laguerre's iteration on p(x) = det(T − x I) (its
    derivatives by the three-term recurrence), which converges monotonically and cubically to
    the neighbouring root of a polynomial with real roots.  (root, converged: a step ≤ tol)."""
    nb = b - a
    for _ in range(60):
        p0 = 1.0
        p1 = d[a] - x
        q0 = 0.0  # p'
        q1 = -1.0
        r0 = 0.0  # p''
        r1 = 0.0
        for k in range(a + 1, b):
            t = d[k] - x
            p2 = t * p1 - e2[k] * p0
            q2 = t * q1 - p1 - e2[k] * q0
            r2 = t * r1 - 2.0 * q1 - e2[k] * r0
            p0 = p1
            p1 = p2
            q0 = q1
            q1 = q2
            r0 = r1
            r1 = r2
        if p1 == 0.0:  # x is the root
            return x, True
        g = q1 / p1  # Σ 1 / (x − λ)
        h = g * g - r1 / p1  # Σ 1 / (x − λ)²
        root = math.sqrt(max((nb - 1) * (nb * h - g * g), 0.0))
        den = g - root if g < 0.0 else g + root
        step = nb / den
        if not math.isfinite(step):
            return x, False
        x -= step
        if abs(step) <= tol:
            return x, True
    return x, False


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _eigen_extremes(z, n, d, e, e2):  # pragma: no cover - compiled
    """(smallest, largest, converged) eigenvalue of the symmetric z[:n, :n] with unit diagonal
    (its lower triangle; destroyed).  The tridiagonal form (_tridiagonal), split where a
    coupling is negligible (|e_i| ≤ eps (|d_i−1| + |d_i|), QL's deflation test), then in each
    block the two extreme roots by Laguerre's iteration from Gershgorin's bounds (3-5 steps each;
    several times cheaper than all the eigenvalues by QL, which stays the fallback where an
    iteration does not converge).  Both backward stable as LAPACK's dsyevd: absolute errors
    ~ eps ‖z‖, so the condition numbers agree to ~ eps × condition."""
    _tridiagonal(z, n, d, e)
    rho = 0.0
    lower = np.inf
    for i in range(n):
        r = abs(e[i]) + (abs(e[i + 1]) if i + 1 < n else 0.0)
        rho = max(rho, abs(d[i]) + r)
        lower = min(lower, d[i] - r)
        e2[i] = e[i] * e[i]
    tol = 4.0 * EPS * rho
    lo = np.inf
    hi = -np.inf
    ok = math.isfinite(rho)
    a = 0
    while ok and a < n:
        b = a + 1
        while b < n and abs(e[b]) > EPS * (abs(d[b - 1]) + abs(d[b])):
            b += 1
        if b - a == 1:
            lo = min(lo, d[a])
            hi = max(hi, d[a])
        else:
            x, ok_lo = _laguerre_root(d, e2, a, b, lower, tol)
            lo = min(lo, x)
            y, ok_hi = _laguerre_root(d, e2, a, b, rho, tol)
            hi = max(hi, y)
            ok = ok_lo and ok_hi
        a = b
    if ok and lo <= hi:
        return lo, hi, True
    return _ql_extremes(d, e, n)


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _condition(alpha, m, scratch, dvec, d, e):  # pragma: no cover - compiled
    """fit._equilibrated_condition of one α: (condition, singular(ratio), converged); the
    condition is λ_max / max(λ_min, tiny) of α scaled to unit diagonal."""
    for k in range(m):
        dvec[k] = math.sqrt(max(alpha[k, k], TINY))
    for k in range(m):
        for l in range(k + 1):
            scratch[k, l] = alpha[k, l] / (dvec[k] * dvec[l])
    lo, hi, ok = _eigen_extremes(scratch, m, d, e, dvec)  # (dvec: free again, the squared couplings)
    return hi / max(lo, TINY), lo, hi, ok


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _surely_conditioned(alpha, m, threshold, scratch, dvec, c, rdiag):  # pragma: no cover - compiled
    """Whether the equilibrated condition of α is certainly below ``threshold`` (True), without
    its eigenvalues: the Cholesky factorisation of à − σ I succeeds for σ = 1.000001 ρ / threshold,
    ρ ≥ λ_max(Ã) Gershgorin's bound, so λ_min > σ (the factorisation's backward error, ≲ m² eps,
    is a 1e-7 part of σ ≥ 1e-6: the margin) and λ_max / λ_min < threshold.  False: undecided
    (the eigenvalues decide).  The first pass needs only this decision, ~15 times cheaper than
    the eigenvalues of a 14 × 14 matrix."""
    for k in range(m):
        dvec[k] = math.sqrt(max(alpha[k, k], TINY))
    for k in range(m):
        dvec[m + k] = 0.0  # the rows' absolute sums
    for k in range(m):
        for l in range(k + 1):
            v = alpha[k, l] / (dvec[k] * dvec[l])
            scratch[k, l] = v
            dvec[m + k] += abs(v)
            if l != k:
                dvec[m + l] += abs(v)
    rho = 0.0
    for k in range(m):
        rho = max(rho, dvec[m + k])
    sigma = 1.000001 * rho / threshold
    if not (sigma >= 0.0):
        return False
    for k in range(m):
        scratch[k, k] -= sigma
    return _cholesky(scratch, m, c, rdiag)


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _cholesky(a, m, c, rdiag):  # pragma: no cover - compiled
    """The Cholesky factor of the normal matrix a[:m, :m] (symmetric positive definite) into the
    lower triangle of c, the reciprocals of its diagonal into rdiag; False at a pivot that is not
    positive (numerically singular: the caller takes the numpy path, LAPACK's LU decides)."""
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= c[j, k] * c[j, k]
        if not (s > 0.0):
            return False
        cjj = math.sqrt(s)
        c[j, j] = cjj
        r = 1.0 / cjj
        rdiag[j] = r
        for i in range(j + 1, m):
            t = a[i, j]
            for k in range(j):
                t -= c[i, k] * c[j, k]
            c[i, j] = t * r
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _cholesky_solve(c, rdiag, m, x, first):  # pragma: no cover - compiled
    """Solve a x = b in place (x: b, then the solution) with the factor of _cholesky; b[:first] is
    zero (a unit right-hand side: the forward sweep starts there)."""
    for i in range(first, m):
        t = x[i]
        for k in range(first, i):
            t -= c[i, k] * x[k]
        x[i] = t * rdiag[i]
    for i in range(m - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, m):
            t -= c[k, i] * x[k]
        x[i] = t * rdiag[i]


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _node_weights(local, mask, row, scale, degree, fallback_degree, threshold, singular_ratio, check, exp_i, exp_j,
                  coef, up, wp, basis, alpha, scratch, dvec, d, e, lu, piv, x, inv5, weights, condition, degrees,
                  heights, shape, out):  # pragma: no cover - compiled
    """fit.fit_weights of the node of row ``row`` of local (its fallback to a lower degree
    included); the derivative weights into weights[out] (6, K+1), and with ``heights`` (K+1,)
    (h, the mask applied) the fitted shape Σ_a w[k, a] h_a into shape[out] (else shape is not
    touched). Returns the status."""
    width = local.shape[1]
    deg = degree
    while True:
        m = n_coefficients(deg)
        _basis(local, mask, row, scale, deg, exp_i, exp_j, coef, up, wp, basis)
        _gram(basis, width, m, alpha)
        if check or deg > 2 or deg < degree:  # a fit that fell back is checked (fit_weights' recursion)
            cond, lo, hi, ok = _condition(alpha, m, scratch, dvec, d, e)
            if not ok:
                return FAILED
            if deg > 2:
                if not (cond <= threshold):  # fit._fallback_rows (NaN falls back too)
                    deg = min(fallback_degree, deg - 1)  # fit._lower
                    continue
            elif lo <= singular_ratio * hi:
                return SINGULAR
            condition[out] = cond
        break
    degrees[out] = deg
    # fit._solve_weights: the first five rows of α⁻¹ (its columns: α symmetric), times Φᵀ; α
    # factored by Cholesky (positive definite: a zero or negative pivot -> the numpy path's LU)
    if not _cholesky(alpha, m, lu, piv):
        return FAILED
    for k in range(5):
        for l in range(m):
            x[l] = 0.0
        x[k] = 1.0
        _cholesky_solve(lu, piv, m, x, k)
        for l in range(m):
            inv5[k, l] = x[l]
    inv = 1.0 / scale
    inv2 = inv * inv
    for k in range(5):
        # w[a] = Σ_l inv5[k, l] Φ[a, l], l in order (the sums of the row-by-row loop, bitwise), with
        # the loop over the stencil entries innermost: contiguous in Φ (stored coefficient-major)
        for a in range(1, width):
            weights[out, k + 1, a] = 0.0
        for l in range(m):
            c = inv5[k, l]
            for a in range(1, width):
                weights[out, k + 1, a] += c * basis[l, a]
        total = 0.0
        for a in range(1, width):
            s = weights[out, k + 1, a]
            if not math.isfinite(s):
                return FAILED
            total += s
        weights[out, k + 1, 0] = -total  # f_ν enters through (f_a − f_ν), S1.14
        f = inv if k < 2 else inv2
        for a in range(width):
            weights[out, k + 1, a] *= f
    weights[out, 0, 0] = 1.0
    for a in range(1, width):
        weights[out, 0, a] = 0.0
    if heights.shape[0] > 0:  # fit._fit_in_frame's shape
        for k in range(6):
            s = 0.0
            for a in range(width):
                s += weights[out, k, a] * heights[a]
            shape[out, k] = s
    return OK


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _node_slope(local, mask, row, scale, degree, fallback_degree, threshold, exp_i, exp_j, coef, up, wp, basis, alpha,
                scratch, dvec, d, e, lu, piv, x, slope):  # pragma: no cover - compiled
    """fit._slope_from_local of one node: the fitted (A, B) into slope (2,); the fallback of a
    degree > 2 decided on its condition as fit_weights does. Returns the status (never SINGULAR:
    the first pass does not check)."""
    width = local.shape[1]
    deg = degree
    while True:
        m = n_coefficients(deg)
        _basis(local, mask, row, scale, deg, exp_i, exp_j, coef, up, wp, basis)
        _gram(basis, width, m, alpha)
        if deg > 2 and not _surely_conditioned(alpha, m, threshold, scratch, dvec, lu, piv):
            cond, lo, hi, ok = _condition(alpha, m, scratch, dvec, d, e)
            if not ok:
                return FAILED
            if not (cond <= threshold):
                deg = min(fallback_degree, deg - 1)
                continue
        break
    # fit._slope_solve: α c = Φᵀ (h mask)
    for k in range(m):
        s = 0.0
        for a in range(width):
            h = local[row, a, 2] if mask[row, a] else 0.0
            s += basis[k, a] * h
        x[k] = s
    if not _cholesky(alpha, m, lu, piv):
        return FAILED
    _cholesky_solve(lu, piv, m, x, 0)
    for k in range(2):
        v = x[k] / scale
        if not math.isfinite(v):
            return FAILED
        slope[k] = v
    return OK


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _workspace(degree, width):  # pragma: no cover - compiled
    """The scratch arrays of one node's fit of ``degree`` on ``width`` stencil entries, allocated
    once per kernel call: (mmax, up, wp, basis, alpha, scratch, lu, dvec, d, e, x, piv) — piv the
    Cholesky factor's reciprocal diagonal."""
    mmax = n_coefficients(max(degree, 2))
    return (mmax, np.empty(degree + 1), np.empty(degree + 1), np.empty((mmax, width)), np.empty((mmax, mmax)),
            np.empty((mmax, mmax)), np.empty((mmax, mmax)), np.empty(2 * mmax), np.empty(mmax), np.empty(mmax),
            np.empty(mmax), np.empty(mmax))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fit_weights(local, mask, scale, degree, fallback_degree, threshold, singular_ratio, check, exp_i, exp_j, coef,
                weights, condition, degrees, status):  # pragma: no cover - compiled
    """fit.fit_weights over the rows of local (N, K+1, ≥2); weights (N, 6, K+1), condition (N,)
    (not written without ``check`` at degree 2), degrees (N,), status (N,) filled."""
    n, width = local.shape[0], local.shape[1]
    mmax, up, wp, basis, alpha, scratch, lu, dvec, d, e, x, piv = _workspace(degree, width)
    inv5 = np.empty((5, mmax))
    none = np.empty(0)
    shape = np.empty((1, 6))
    for i in range(n):
        status[i] = _node_weights(local, mask, i, scale[i], degree, fallback_degree, threshold, singular_ratio, check,
                                  exp_i, exp_j, coef, up, wp, basis, alpha, scratch, dvec, d, e, lu, piv, x, inv5,
                                  weights, condition, degrees, none, shape, i)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def slopes(local, mask, scale, degree, fallback_degree, threshold, exp_i, exp_j, coef, shape):  # pragma: no cover
    """fit._slope_from_local over the rows of local (N, K+1, 3): (A, B) into shape[:, 1:3] (the
    rest of the (N, 6) shape zero). Returns False at the first node that fails."""
    n, width = local.shape[0], local.shape[1]
    mmax, up, wp, basis, alpha, scratch, lu, dvec, d, e, x, piv = _workspace(degree, width)
    slope = np.empty(2)
    for i in range(n):
        if _node_slope(local, mask, i, scale[i], degree, fallback_degree, threshold, exp_i, exp_j, coef, up, wp, basis,
                       alpha, scratch, dvec, d, e, lu, piv, x, slope) != OK:
            return False
        for k in range(6):
            shape[i, k] = 0.0
        shape[i, 1] = slope[0]
        shape[i, 2] = slope[1]
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _tangent_pair(x0, x1, x2, n0, n1, n2, out, row):  # pragma: no cover - compiled
    """out[row, 0] = x/|x| and out[row, 1] = n × x/|x| (x a tangent direction, n the unit normal)."""
    xn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0 /= xn
    x1 /= xn
    x2 /= xn
    out[row, 0, 0] = x0
    out[row, 0, 1] = x1
    out[row, 0, 2] = x2
    out[row, 1, 0] = n1 * x2 - n2 * x1
    out[row, 1, 1] = n2 * x0 - n0 * x2
    out[row, 1, 2] = n0 * x1 - n1 * x0


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _frame(v0, v1, v2, reference, row, out, orow):  # pragma: no cover - compiled
    """fit.local_frames of node ``row`` with the normal direction (v0, v1, v2): rows ξ̂, η̂, n̂
    into out[orow] (3, 3)."""
    nn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    n0 = v0 / nn
    n1 = v1 / nn
    n2 = v2 / nn
    r0 = reference[row, 0]
    r1 = reference[row, 1]
    r2 = reference[row, 2]
    dot = r0 * n0 + r1 * n1 + r2 * n2
    _tangent_pair(r0 - dot * n0, r1 - dot * n1, r2 - dot * n2, n0, n1, n2, out, orow)
    out[orow, 2, 0] = n0
    out[orow, 2, 1] = n1
    out[orow, 2, 2] = n2


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _chart_normal(frame, a, b):  # pragma: no cover - compiled
    """fit.chart_normals of one node's frame (3, 3): (e₁ × e₂)/|e₁ × e₂|, e₁ = ξ̂ + A n̂,
    e₂ = η̂ + B n̂."""
    e10 = frame[0, 0, 0] + a * frame[0, 2, 0]
    e11 = frame[0, 0, 1] + a * frame[0, 2, 1]
    e12 = frame[0, 0, 2] + a * frame[0, 2, 2]
    e20 = frame[0, 1, 0] + b * frame[0, 2, 0]
    e21 = frame[0, 1, 1] + b * frame[0, 2, 1]
    e22 = frame[0, 1, 2] + b * frame[0, 2, 2]
    c0 = e11 * e22 - e12 * e21
    c1 = e12 * e20 - e10 * e22
    c2 = e10 * e21 - e11 * e20
    cn = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    return c0 / cn, c1 / cn, c2 / cn


@numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _local(points, stencil, row, frame, frow, local):  # pragma: no cover - compiled
    """fit._fit_in_frame's local coordinates (ξ, η, h) of the stencil of node ``row`` in
    frame[frow] into local[0] (K+1, 3)."""
    width = stencil.shape[1]
    p0 = points[row, 0]
    p1 = points[row, 1]
    p2 = points[row, 2]
    for a in range(width):
        q = stencil[row, a]
        o0 = points[q, 0] - p0
        o1 = points[q, 1] - p1
        o2 = points[q, 2] - p2
        for r in range(3):
            local[0, a, r] = o0 * frame[frow, r, 0] + o1 * frame[frow, r, 1] + o2 * frame[frow, r, 2]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fit_surface(points, stencil, mask, normals, reference, degree, realign, fallback_degree, threshold, singular_ratio,
                exp_i, exp_j, coef, frame, weights, condition, degrees, shape, status):  # pragma: no cover - compiled
    """fit.fit_surface after the stencils and reference directions, node by node: the stencil
    scale, the frame of the vertex normal, with ``realign`` the first pass's slope and the frame of
    its chart normal, then the checked fit (weights, condition, degrees, shape) in that frame.
    status[i] as fit_weights (FAILED also for a first pass that fails)."""
    n, width = stencil.shape
    mmax, up, wp, basis, alpha, scratch, lu, dvec, d, e, x, piv = _workspace(degree, width)
    inv5 = np.empty((5, mmax))
    local = np.empty((1, width, 3))
    lmask = np.empty((1, width), dtype=np.bool_)
    heights = np.empty(width)
    first = np.empty((1, 3, 3))
    slope = np.empty(2)
    for i in range(n):
        # the scale: the largest distance to a stencil node
        scale = 0.0
        p0 = points[i, 0]
        p1 = points[i, 1]
        p2 = points[i, 2]
        for a in range(width):
            lmask[0, a] = mask[i, a]
            q = stencil[i, a]
            o0 = points[q, 0] - p0
            o1 = points[q, 1] - p1
            o2 = points[q, 2] - p2
            dist = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
            if mask[i, a] and dist > scale:
                scale = dist
        _frame(normals[i, 0], normals[i, 1], normals[i, 2], reference, i, first, 0)
        if realign:
            _local(points, stencil, i, first, 0, local)
            if _node_slope(local, lmask, 0, scale, degree, fallback_degree, threshold, exp_i, exp_j, coef, up, wp,
                           basis, alpha, scratch, dvec, d, e, lu, piv, x, slope) != OK:
                status[i] = FAILED
                continue
            v0, v1, v2 = _chart_normal(first, slope[0], slope[1])
            _frame(v0, v1, v2, reference, i, frame, i)
        else:
            for r in range(3):
                for c in range(3):
                    frame[i, r, c] = first[0, r, c]
        _local(points, stencil, i, frame, i, local)
        for a in range(width):
            heights[a] = local[0, a, 2] if mask[i, a] else 0.0
        status[i] = _node_weights(local, lmask, 0, scale, degree, fallback_degree, threshold, singular_ratio, True,
                                  exp_i, exp_j, coef, up, wp, basis, alpha, scratch, dvec, d, e, lu, piv, x, inv5,
                                  weights, condition, degrees, heights, shape, i)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def chart_geometry(frame, shape, tangents, second, normal, metric, inv_metric, curvature, mean_curvature, dual,
                   tensor):  # pragma: no cover - compiled
    """fit.Geometry.__init__ after the fit, node by node: the tangents e_α = ξ̂_α + ∂_α h n̂₀, the
    second derivatives ∂_α∂_β X = ∂_α∂_β h n̂₀, the chart normal (fit.chart_normals), the metric
    and its inverse (fit._inverse_2x2), the curvature C_αβ = −n·∂_α∂_β X, H = g^αβ C_αβ, the dual
    tangents e^α = g^αβ e_β and the Cartesian curvature tensor Σ C_ab e^a ⊗ e^b."""
    n = frame.shape[0]
    for i in range(n):
        n0 = frame[i, 2, 0]
        n1 = frame[i, 2, 1]
        n2 = frame[i, 2, 2]
        for a in range(2):
            slope = shape[i, 1 + a]
            tangents[i, a, 0] = frame[i, a, 0] + slope * n0
            tangents[i, a, 1] = frame[i, a, 1] + slope * n1
            tangents[i, a, 2] = frame[i, a, 2] + slope * n2
        h00 = shape[i, 3]
        h11 = shape[i, 4]
        h01 = shape[i, 5]
        for a in range(2):
            for b in range(2):
                h = h00 if a == 0 and b == 0 else (h11 if a == 1 and b == 1 else h01)
                second[i, a, b, 0] = h * n0
                second[i, a, b, 1] = h * n1
                second[i, a, b, 2] = h * n2
        # chart_normals: (e₁ × e₂)/|e₁ × e₂| of the same e₁, e₂
        e10 = tangents[i, 0, 0]
        e11 = tangents[i, 0, 1]
        e12 = tangents[i, 0, 2]
        e20 = tangents[i, 1, 0]
        e21 = tangents[i, 1, 1]
        e22 = tangents[i, 1, 2]
        c0 = e11 * e22 - e12 * e21
        c1 = e12 * e20 - e10 * e22
        c2 = e10 * e21 - e11 * e20
        cn = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        c0 /= cn
        c1 /= cn
        c2 /= cn
        normal[i, 0] = c0
        normal[i, 1] = c1
        normal[i, 2] = c2
        for a in range(2):
            for b in range(2):
                metric[i, a, b] = (tangents[i, a, 0] * tangents[i, b, 0] + tangents[i, a, 1] * tangents[i, b, 1]
                                   + tangents[i, a, 2] * tangents[i, b, 2])
                curvature[i, a, b] = -(second[i, a, b, 0] * c0 + second[i, a, b, 1] * c1 + second[i, a, b, 2] * c2)
        det = metric[i, 0, 0] * metric[i, 1, 1] - metric[i, 0, 1] * metric[i, 1, 0]
        inv_metric[i, 0, 0] = metric[i, 1, 1] / det
        inv_metric[i, 1, 1] = metric[i, 0, 0] / det
        inv_metric[i, 0, 1] = -metric[i, 0, 1] / det
        inv_metric[i, 1, 0] = -metric[i, 1, 0] / det
        mean_curvature[i] = (inv_metric[i, 0, 0] * curvature[i, 0, 0] + inv_metric[i, 0, 1] * curvature[i, 0, 1]
                             + inv_metric[i, 1, 0] * curvature[i, 1, 0] + inv_metric[i, 1, 1] * curvature[i, 1, 1])
        for a in range(2):
            for k in range(3):
                dual[i, a, k] = inv_metric[i, a, 0] * tangents[i, 0, k] + inv_metric[i, a, 1] * tangents[i, 1, k]
        for k in range(3):
            cd0 = curvature[i, 0, 0] * dual[i, 0, k] + curvature[i, 0, 1] * dual[i, 1, k]  # (C e^)_0k
            cd1 = curvature[i, 1, 0] * dual[i, 0, k] + curvature[i, 1, 1] * dual[i, 1, k]
            for j in range(3):
                tensor[i, j, k] = dual[i, 0, j] * cd0 + dual[i, 1, j] * cd1


@numba.njit(cache=True, nogil=True, error_model="numpy")
def folded_faces(vertex_normals, faces, face_normals, out):  # pragma: no cover - compiled
    """fit.check_not_folded's test, face by face: (Σ of the face's vertex normals)·(face normal)
    ≤ 0; the folded faces' numbers into out, returns their count."""
    count = 0
    for f in range(faces.shape[0]):
        a = faces[f, 0]
        b = faces[f, 1]
        c = faces[f, 2]
        s = 0.0
        for k in range(3):
            s += (vertex_normals[a, k] + vertex_normals[b, k] + vertex_normals[c, k]) * face_normals[f, k]
        if s <= 0.0:
            out[count] = f
            count += 1
    return count


@numba.njit(cache=True, nogil=True, error_model="numpy")
def chart_derivatives(e, x2, gi, c, cc, dcart):  # pragma: no cover - compiled
    """∂_γ g_ab, ∂_γ g^ab, ∂_γ C_ab, C^ab and ∂_γ C^ab (the cached properties of
    :class:`cortex.fit.Geometry`), node by node.

    e (N,2,3) tangents, x2 (N,2,2,3) ∂_a∂_b X, gi (N,2,2) g^ab, c (N,2,2) C_ab, cc (N,3,3) the
    Cartesian curvature tensor, dcart (N,2,3,3) its fitted chart derivatives."""
    n = e.shape[0]
    dg = np.empty((n, 2, 2, 2))
    dgi = np.empty((n, 2, 2, 2))
    dc = np.empty((n, 2, 2, 2))
    cup = np.empty((n, 2, 2))
    dcup = np.empty((n, 2, 2, 2))
    xe = np.empty((2, 2, 2))  # ∂_ab X · e_c
    t1 = np.empty((2, 2, 2))
    cgi = np.empty((2, 2))
    tmp = np.empty((2, 2))
    xc = np.empty(3)
    for p in range(n):
        g = gi[p]
        for a in range(2):
            for b in range(2):
                for k in range(2):
                    xe[a, b, k] = x2[p, a, b, 0] * e[p, k, 0] + x2[p, a, b, 1] * e[p, k, 1] + x2[p, a, b, 2] * e[p, k, 2]
        for y in range(2):
            for a in range(2):
                for b in range(2):
                    dg[p, y, a, b] = xe[a, y, b] + xe[b, y, a]
            # ∂_γ g^ab = −g^am ∂_γ g_mv g^vb
            for a in range(2):
                for v in range(2):
                    tmp[a, v] = g[a, 0] * dg[p, y, 0, v] + g[a, 1] * dg[p, y, 1, v]
            for a in range(2):
                for b in range(2):
                    dgi[p, y, a, b] = -(tmp[a, 0] * g[0, b] + tmp[a, 1] * g[1, b])
        # ∂_γ C_de = t1[γ,d,e] + t2[γ,d,e] + t1[γ,e,d]; t1 = ∂_dγX C e_e, t2 = e_d ∂_γC e_e
        for y in range(2):
            for d in range(2):
                for j in range(3):
                    xc[j] = x2[p, d, y, 0] * cc[p, 0, j] + x2[p, d, y, 1] * cc[p, 1, j] + x2[p, d, y, 2] * cc[p, 2, j]
                for k in range(2):
                    t1[y, d, k] = xc[0] * e[p, k, 0] + xc[1] * e[p, k, 1] + xc[2] * e[p, k, 2]
        for y in range(2):
            for d in range(2):
                for k in range(2):
                    s = 0.0
                    for i in range(3):
                        s += e[p, d, i] * (dcart[p, y, i, 0] * e[p, k, 0] + dcart[p, y, i, 1] * e[p, k, 1]
                                           + dcart[p, y, i, 2] * e[p, k, 2])
                    dc[p, y, d, k] = t1[y, d, k] + s + t1[y, k, d]
        # C^ab = g^am C_mv g^vb and its derivative
        for a in range(2):
            for b in range(2):
                cgi[a, b] = c[p, a, 0] * g[0, b] + c[p, a, 1] * g[1, b]
        for a in range(2):
            for b in range(2):
                cup[p, a, b] = g[a, 0] * cgi[0, b] + g[a, 1] * cgi[1, b]
        for y in range(2):
            for a in range(2):
                for v in range(2):
                    tmp[a, v] = g[a, 0] * dc[p, y, 0, v] + g[a, 1] * dc[p, y, 1, v]
            for a in range(2):
                for b in range(2):
                    half_ab = dgi[p, y, a, 0] * cgi[0, b] + dgi[p, y, a, 1] * cgi[1, b]
                    half_ba = dgi[p, y, b, 0] * cgi[0, a] + dgi[p, y, b, 1] * cgi[1, a]
                    dcup[p, y, a, b] = half_ab + half_ba + (tmp[a, 0] * g[0, b] + tmp[a, 1] * g[1, b])
    return dg, dgi, dc, cup, dcup


@numba.njit(cache=True, nogil=True, error_model="numpy")
def christoffel(dual, second, out):  # pragma: no cover - compiled
    """fit.Geometry.christoffel: Γ^γ_αβ = e^γ · ∂_α∂_β X."""
    for i in range(dual.shape[0]):
        for g in range(2):
            for a in range(2):
                for b in range(2):
                    out[i, g, a, b] = (dual[i, g, 0] * second[i, a, b, 0] + dual[i, g, 1] * second[i, a, b, 1]
                                       + dual[i, g, 2] * second[i, a, b, 2])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def mean_curvature_gradient(weights, stencil, mean, gi, tangents, out):  # pragma: no cover - compiled
    """fit.Geometry.mean_curvature_gradient: (∂_α H g^αβ) e_β, ∂_α H by the stencil weights."""
    n, width = stencil.shape
    for i in range(n):
        d0 = 0.0
        d1 = 0.0
        for a in range(width):
            h = mean[stencil[i, a]]
            d0 += weights[i, 1, a] * h
            d1 += weights[i, 2, a] * h
        u0 = d0 * gi[i, 0, 0] + d1 * gi[i, 1, 0]
        u1 = d0 * gi[i, 0, 1] + d1 * gi[i, 1, 1]
        for k in range(3):
            out[i, k] = u0 * tangents[i, 0, k] + u1 * tangents[i, 1, k]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def tangent_frames(normal, tangents, projectors, basis):  # pragma: no cover - compiled
    """fit.Geometry.tangent_projectors P = I − n ⊗ n and tangent_basis (τ₁ = e₁/|e₁|, n × τ₁)."""
    for i in range(normal.shape[0]):
        for j in range(3):
            for k in range(3):
                projectors[i, j, k] = (1.0 if j == k else 0.0) - normal[i, j] * normal[i, k]
        _tangent_pair(tangents[i, 0, 0], tangents[i, 0, 1], tangents[i, 0, 2], normal[i, 0], normal[i, 1],
                      normal[i, 2], basis, i)
