"""2x2 linear algebra on tuples, as kernels (:mod:`cosim.kernel`).

A matrix is the tuple of its entries row by row, ``(a11, a12, a21, a22)``; a
vector is ``(v1, v2)``. Every sum is written out in a fixed order, so the
interpreted and the compiled functions give the same bits (numpy's BLAS-backed
``@`` and ``np.linalg.solve`` give others).
"""

from __future__ import annotations

from cosim.kernel import kernel

#: The identity.
EYE = (1.0, 0.0, 0.0, 1.0)


@kernel
def add(A, B):
    """A + B."""
    return A[0] + B[0], A[1] + B[1], A[2] + B[2], A[3] + B[3]


@kernel
def sub(A, B):
    """A - B."""
    return A[0] - B[0], A[1] - B[1], A[2] - B[2], A[3] - B[3]


@kernel
def scale(s, A):
    """s A."""
    return s * A[0], s * A[1], s * A[2], s * A[3]


@kernel
def transpose(A):
    """A^T."""
    return A[0], A[2], A[1], A[3]


@kernel
def matmul(A, B):
    """A B."""
    return (A[0] * B[0] + A[1] * B[2], A[0] * B[1] + A[1] * B[3],
            A[2] * B[0] + A[3] * B[2], A[2] * B[1] + A[3] * B[3])


@kernel
def tmatmul(A, B):
    """A^T B."""
    return (A[0] * B[0] + A[2] * B[2], A[0] * B[1] + A[2] * B[3],
            A[1] * B[0] + A[3] * B[2], A[1] * B[1] + A[3] * B[3])


@kernel
def matvec(A, v):
    """A v."""
    return A[0] * v[0] + A[1] * v[1], A[2] * v[0] + A[3] * v[1]


@kernel
def tmatvec(A, v):
    """A^T v."""
    return A[0] * v[0] + A[2] * v[1], A[1] * v[0] + A[3] * v[1]


@kernel
def dot(u, v):
    """u . v."""
    return u[0] * v[0] + u[1] * v[1]


@kernel
def quad(u, A, v):
    """u^T A v, as (u^T A) v."""
    return (u[0] * A[0] + u[1] * A[2]) * v[0] + (u[0] * A[1] + u[1] * A[3]) * v[1]


@kernel
def solve(A, B):
    """A^-1 B for a regular A (Cramer's rule, one division per entry)."""
    det = A[0] * A[3] - A[1] * A[2]
    return ((A[3] * B[0] - A[1] * B[2]) / det, (A[3] * B[1] - A[1] * B[3]) / det,
            (A[0] * B[2] - A[2] * B[0]) / det, (A[0] * B[3] - A[2] * B[1]) / det)
