"""Spatial algebra on tuples of scalars, for the compiled kernels.

Poses are 12-tuples ``(r00, r01, r02, r10, r11, r12, r20, r21, r22, p0, p1, p2)`` (rotation
row-major, then position); spatial vectors are 6-tuples ``[linear; angular]``; a spatial
inertia is its 10 parameters ``(m, h = m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` about a frame's
origin (:mod:`kinedyn.compiled`'s order). Tuples live in registers: no allocation, no BLAS.
See :mod:`kinedyn.kernels` for the names against Featherstone's.
"""
from __future__ import annotations

from math import atan2, isfinite, sqrt

from kinedyn.kernels._jit import kernel

IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
ZERO10 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# --- 3-vectors and poses -------------------------------------------------------------

@kernel(internal=True)
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel(fastmath=False, internal=True)
def compose(A, B):
    """``A @ B`` for poses."""
    return (
        A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
        A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
        A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
        A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
        A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
        A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
        A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
        A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
        A[6] * B[2] + A[7] * B[5] + A[8] * B[8],
        A[0] * B[9] + A[1] * B[10] + A[2] * B[11] + A[9],
        A[3] * B[9] + A[4] * B[10] + A[5] * B[11] + A[10],
        A[6] * B[9] + A[7] * B[10] + A[8] * B[11] + A[11],
    )


@kernel(fastmath=False, internal=True)
def row_pose(row, off_r, off_p):
    """A pose stored as 9 rotation entries at ``off_r`` and 3 position ones at ``off_p``."""
    return (row[off_r], row[off_r + 1], row[off_r + 2], row[off_r + 3], row[off_r + 4],
            row[off_r + 5], row[off_r + 6], row[off_r + 7], row[off_r + 8],
            row[off_p], row[off_p + 1], row[off_p + 2])


@kernel(fastmath=False, internal=True)
def write_pose(X, out):
    """``X`` into the ``(4, 4)`` array ``out``."""
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = X[0], X[1], X[2], X[9]
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = X[3], X[4], X[5], X[10]
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = X[6], X[7], X[8], X[11]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@kernel(fastmath=False)
def all_finite(x):
    for v in x.flat:
        if not isfinite(v):
            return False
    return True


@kernel(fastmath=False)
def log_so3(m00, m01, m02, m10, m11, m12, m20, m21, m22):
    """Rotation vector ``(w0, w1, w2)`` [rad] and angle ``th`` in ``[0, pi]`` of a rotation.

    The angle is ``atan2(|v|, c)`` from both the skew part ``v = sin(th) a`` and the trace
    ``c = cos(th)``, accurate everywhere (``arccos`` of the trace loses half the digits
    near 0 and near pi). Near a half turn ``v`` carries no axis, which is read off the
    symmetric part ``(R + R^T)/2 - c 1 = (1 - c) a a^T`` instead, its sign off ``v``.
    """
    v0, v1, v2 = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)
    s = sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (m00 + m11 + m22 - 1.0)
    th = atan2(s, c)
    if c > -0.99:
        k = 1.0 + th * th / 6.0 if s < 1e-8 else th / s
        return v0 * k, v1 * k, v2 * k, th
    b0, b1, b2 = m00 - c, m11 - c, m22 - c
    if b0 >= b1 and b0 >= b2:
        a0, a1, a2 = b0, 0.5 * (m01 + m10), 0.5 * (m02 + m20)
    elif b1 >= b2:
        a0, a1, a2 = 0.5 * (m01 + m10), b1, 0.5 * (m12 + m21)
    else:
        a0, a1, a2 = 0.5 * (m02 + m20), 0.5 * (m12 + m21), b2
    na = sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if na == 0.0:
        return 0.0, 0.0, 0.0, th
    if a0 * v0 + a1 * v1 + a2 * v2 < 0.0:
        na = -na
    k = th / na
    return a0 * k, a1 * k, a2 * k, th


@kernel(fastmath=False)
def log_so3_rows(R, out):
    """:func:`log_so3` of each ``R[k]`` ``(3, 3)`` into ``out[k]`` ``(3,)``."""
    for k in range(R.shape[0]):
        r = R[k]
        w0, w1, w2, _ = log_so3(r[0, 0], r[0, 1], r[0, 2], r[1, 0], r[1, 1], r[1, 2],
                                r[2, 0], r[2, 1], r[2, 2])
        out[k, 0], out[k, 1], out[k, 2] = w0, w1, w2


# --- spatial vectors -----------------------------------------------------------------

@kernel(internal=True)
def mcross(v, m):
    """Motion cross product ``v x m`` (Featherstone's ``crm(v) m``)."""
    a0, a1, a2 = cross(v[3], v[4], v[5], m[0], m[1], m[2])
    b0, b1, b2 = cross(v[0], v[1], v[2], m[3], m[4], m[5])
    c0, c1, c2 = cross(v[3], v[4], v[5], m[3], m[4], m[5])
    return (a0 + b0, a1 + b1, a2 + b2, c0, c1, c2)


@kernel(internal=True)
def fcross(v, f):
    """Force cross product ``v x* f`` (Featherstone's ``crf(v) f``)."""
    a0, a1, a2 = cross(v[3], v[4], v[5], f[0], f[1], f[2])
    b0, b1, b2 = cross(v[3], v[4], v[5], f[3], f[4], f[5])
    c0, c1, c2 = cross(v[0], v[1], v[2], f[0], f[1], f[2])
    return (a0, a1, a2, b0 + c0, b1 + c1, b2 + c2)


@kernel(internal=True)
def imul(I, u):
    """Spatial inertia with parameters ``I`` times motion ``u``:
    ``(m u_lin + u_ang x h, h x u_lin + I_o u_ang)``."""
    m, h0, h1, h2 = I[0], I[1], I[2], I[3]
    xx, xy, yy, xz, yz, zz = I[4], I[5], I[6], I[7], I[8], I[9]
    a0, a1, a2 = cross(u[3], u[4], u[5], h0, h1, h2)
    b0, b1, b2 = cross(h0, h1, h2, u[0], u[1], u[2])
    return (m * u[0] + a0, m * u[1] + a1, m * u[2] + a2,
            b0 + xx * u[3] + xy * u[4] + xz * u[5],
            b1 + xy * u[3] + yy * u[4] + yz * u[5],
            b2 + xz * u[3] + yz * u[4] + zz * u[5])


@kernel(internal=True)
def idot(I, u):
    """The inertia's rate when its body moves with the twist ``u``:
    ``u x* I - I u x``, as 10 parameters (its mass part is zero; it is symmetric).

    ``hdot = m u_lin + u_ang x h``; ``Io-dot = A + A^T - (h u_lin^T + u_lin h^T)
    + 2 (u_lin . h) 1`` with ``A = [u_ang] I_o`` (the Coriolis matrix's ``Idot_i`` and the derivatives' sweeps)."""
    m, h0, h1, h2 = I[0], I[1], I[2], I[3]
    xx, xy, yy, xz, yz, zz = I[4], I[5], I[6], I[7], I[8], I[9]
    v0, v1, v2, w0, w1, w2 = u
    c0, c1, c2 = cross(w0, w1, w2, h0, h1, h2)
    a00 = -w2 * xy + w1 * xz
    a01 = -w2 * yy + w1 * yz
    a02 = -w2 * yz + w1 * zz
    a10 = w2 * xx - w0 * xz
    a11 = w2 * xy - w0 * yz
    a12 = w2 * xz - w0 * zz
    a20 = -w1 * xx + w0 * xy
    a21 = -w1 * xy + w0 * yy
    a22 = -w1 * xz + w0 * yz
    vh = 2.0 * (v0 * h0 + v1 * h1 + v2 * h2)
    return (0.0, m * v0 + c0, m * v1 + c1, m * v2 + c2,
            2.0 * a00 - 2.0 * h0 * v0 + vh,
            a01 + a10 - (h0 * v1 + v0 * h1),
            2.0 * a11 - 2.0 * h1 * v1 + vh,
            a02 + a20 - (h0 * v2 + v0 * h2),
            a12 + a21 - (h1 * v2 + v1 * h2),
            2.0 * a22 - 2.0 * h2 * v2 + vh)


@kernel(internal=True)
def dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@kernel(internal=True)
def add6(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@kernel(internal=True)
def axpy6(s, x, y):
    """``s x + y`` for 6-tuples."""
    return (s * x[0] + y[0], s * x[1] + y[1], s * x[2] + y[2],
            s * x[3] + y[3], s * x[4] + y[4], s * x[5] + y[5])


@kernel(internal=True)
def add10(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4],
            a[5] + b[5], a[6] + b[6], a[7] + b[7], a[8] + b[8], a[9] + b[9])


@kernel(internal=True)
def motion_in(X, m):
    """A motion vector given in the parent's coordinates, in the child's (Featherstone's
    ``Xup m``); ``X`` is the child's pose in the parent: ``(R^T (m_v + m_w x p), R^T m_w)``."""
    u0, u1, u2 = cross(m[3], m[4], m[5], X[9], X[10], X[11])
    u0, u1, u2 = m[0] + u0, m[1] + u1, m[2] + u2
    return (X[0] * u0 + X[3] * u1 + X[6] * u2,
            X[1] * u0 + X[4] * u1 + X[7] * u2,
            X[2] * u0 + X[5] * u1 + X[8] * u2,
            X[0] * m[3] + X[3] * m[4] + X[6] * m[5],
            X[1] * m[3] + X[4] * m[4] + X[7] * m[5],
            X[2] * m[3] + X[5] * m[4] + X[8] * m[5])


@kernel(internal=True)
def force_out(X, f):
    """A force given in the child's coordinates, in the parent's (Featherstone's
    ``Xup^T f``): ``(R f, R n + p x R f)``."""
    f0 = X[0] * f[0] + X[1] * f[1] + X[2] * f[2]
    f1 = X[3] * f[0] + X[4] * f[1] + X[5] * f[2]
    f2 = X[6] * f[0] + X[7] * f[1] + X[8] * f[2]
    c0, c1, c2 = cross(X[9], X[10], X[11], f0, f1, f2)
    return (f0, f1, f2,
            X[0] * f[3] + X[1] * f[4] + X[2] * f[5] + c0,
            X[3] * f[3] + X[4] * f[4] + X[5] * f[5] + c1,
            X[6] * f[3] + X[7] * f[4] + X[8] * f[5] + c2)


# --- rows of scratch and packed arrays -----------------------------------------------

@kernel(internal=True)
def row6(W, i, c):
    return (W[i, c], W[i, c + 1], W[i, c + 2], W[i, c + 3], W[i, c + 4], W[i, c + 5])


@kernel(internal=True)
def row10(W, i, c):
    return (W[i, c], W[i, c + 1], W[i, c + 2], W[i, c + 3], W[i, c + 4], W[i, c + 5],
            W[i, c + 6], W[i, c + 7], W[i, c + 8], W[i, c + 9])


@kernel(internal=True)
def row12(W, i, c):
    return (W[i, c], W[i, c + 1], W[i, c + 2], W[i, c + 3], W[i, c + 4], W[i, c + 5],
            W[i, c + 6], W[i, c + 7], W[i, c + 8], W[i, c + 9], W[i, c + 10], W[i, c + 11])


@kernel(internal=True)
def put6(W, i, c, x):
    W[i, c], W[i, c + 1], W[i, c + 2] = x[0], x[1], x[2]
    W[i, c + 3], W[i, c + 4], W[i, c + 5] = x[3], x[4], x[5]


@kernel(internal=True)
def put12(W, i, c, x):
    for k in range(12):
        W[i, c + k] = x[k]


# --- small dense linear algebra --------------------------------------------------------

@kernel(fastmath=False, internal=True)  # as the numerical IK that solves with it, no FMA contraction
def cholesky_factor(A, k):
    """``A[:k, :k]`` (s.p.d.) -> its lower Cholesky factor, in its lower triangle; False if
    a pivot is not positive."""
    for j in range(k):
        d = A[j, j]
        for p in range(j):
            d -= A[j, p] * A[j, p]
        if not d > 0.0:
            return False
        d = sqrt(d)
        A[j, j] = d
        for i in range(j + 1, k):
            s = A[i, j]
            for p in range(j):
                s -= A[i, p] * A[j, p]
            A[i, j] = s / d
    return True


@kernel(fastmath=False, internal=True)
def cholesky_substitute(L, b, k):
    """``b[:k] <- (L L^T)^-1 b[:k]`` for the factor ``L[:k, :k]`` of :func:`cholesky_factor`."""
    for i in range(k):  # L z = b
        s = b[i]
        for p in range(i):
            s -= L[i, p] * b[p]
        b[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):  # L^T x = z
        s = b[i]
        for p in range(i + 1, k):
            s -= L[p, i] * b[p]
        b[i] = s / L[i, i]


@kernel(fastmath=False, internal=True)
def cholesky_solve(A, b, k):
    """Solve ``A x = b`` in place for s.p.d. ``A[:k, :k]``: ``b[:k]`` becomes ``x``, the
    lower triangle of ``A[:k, :k]`` its Cholesky factor. False (``b`` unsolved) if a pivot
    is not positive."""
    if not cholesky_factor(A, k):
        return False
    cholesky_substitute(A, b, k)
    return True
