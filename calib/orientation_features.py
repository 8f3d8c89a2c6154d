"""Features of a rotation that span every error a coil imperfection can cause.

A receiver whose coils have gain errors or are not orthogonal senses ``M · Rᵀ · b``
instead of ``Rᵀ · b`` (``R`` receiver2transmitter, ``b`` the field in the transmitter
frame). To first order the solver's errors are linear in the entries of ``R·E·Rᵀ``
(``E = M - I``), i.e. quadratic in the entries of ``R``. Quadratic functions on SO(3)
are spanned by the Wigner D-functions of degree 0, 1 and 2: the constant, the nine
entries of ``R`` and the 25 functions ``tr(T_a · R · T_b · Rᵀ)`` over an orthonormal
basis ``T_a`` of symmetric traceless 3×3 matrices — 35 functions in all, linearly
independent, so a least-squares fit on them is well posed. Every non-constant feature
has zero mean over uniformly distributed rotations, so a model whose orientation
coefficients are zero is exactly a position-only (3D) correction.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot


def _symmetric_traceless_basis() -> np.ndarray:
    """(5, 3, 3) orthonormal (Frobenius) basis of symmetric traceless matrices."""
    t = np.zeros((5, 3, 3))
    t[0] = np.diag([1.0, -1.0, 0.0]) / np.sqrt(2)
    t[1] = np.diag([1.0, 1.0, -2.0]) / np.sqrt(6)
    for k, (i, j) in enumerate([(0, 1), (0, 2), (1, 2)], start=2):
        t[k, i, j] = t[k, j, i] = 1 / np.sqrt(2)
    return t


_T = _symmetric_traceless_basis()
_T_FLAT = _T.reshape(5, 9)
# (81, 25): vec(R ⊗ R) -> the 25 degree-2 features, for the single-reading path.
_KRON_TO_D2 = np.einsum("af,bg->fgab", _T_FLAT, _T_FLAT).reshape(81, 25)

#: Number of columns of :func:`orientation_design`: 1 + 9 + 25.
N_FEATURES = 35


def features_from_matrix(matrix: ArrayLike) -> np.ndarray:
    """Design rows (..., 35) from rotation matrices (..., 3, 3): [1, R (9), D2 (25)]."""
    r = np.asarray(matrix, dtype=float)
    lead = r.shape[:-2]
    r = r.reshape(-1, 3, 3)
    # tr(T_a R T_b Rᵀ) = vec(T_a) · vec(R T_b Rᵀ); build R T_b Rᵀ for the five T_b.
    rtr = np.einsum("nik,bkl,njl->nbij", r, _T, r, optimize=True).reshape(len(r), 5, 9)
    d2 = np.einsum("af,nbf->nab", _T_FLAT, rtr).reshape(len(r), 25)
    out = np.concatenate([np.ones((len(r), 1)), r.reshape(len(r), 9), d2], axis=1)
    return out.reshape(lead + (N_FEATURES,))


def orientation_design(quat_wxyz: ArrayLike) -> np.ndarray:
    """Design rows (..., 35) from receiver2transmitter quaternions (..., 4), scalar-first.

    Column 0 is the constant 1; columns 1..34 are the degree-1 and degree-2 Wigner
    functions of the rotation (dimensionless, each bounded by 1 in magnitude).
    """
    return features_from_matrix(rot.matrix_from_quat(quat_wxyz))


def _design_from_monomials() -> np.ndarray:
    """(35, 100) matrix A with ``orientation_design(q) = A @ quadratic_monomials_one(q)``."""
    a = np.zeros((N_FEATURES, 100))
    a[0, 0] = 1.0
    a[1:10, 1:10] = np.eye(9)
    for i, j, k, l in np.ndindex(3, 3, 3, 3):
        # R_ij R_kl is entry ((i,k), (j,l)) of R ⊗ R and monomial (1+3i+j, 1+3k+l) of [1, R] ⊗ [1, R]
        a[10:, (1 + 3 * i + j) * 10 + 1 + 3 * k + l] += _KRON_TO_D2[(3 * i + k) * 9 + 3 * j + l]
    return a


#: (35, 100): maps :func:`quadratic_monomials_one` to :func:`orientation_design`, so a model
#: linear in the design can be precomputed as a model linear in the monomials.
DESIGN_FROM_MONOMIALS = _design_from_monomials()


def quadratic_monomials_one(quat_wxyz) -> np.ndarray:
    """(100,) products ``[1, R] ⊗ [1, R]`` (R row-major) of one quaternion (4,).

    A redundant but cheap basis of the same functions as :func:`orientation_design`: the
    single-reading path evaluates ``z @ (A.T @ C)`` instead of ``(A @ z) @ C``.
    """
    w, x, y, z = (float(v) for v in quat_wxyz)
    n = 2.0 / (w * w + x * x + y * y + z * z)
    ra = np.array((1.0, 1 - (y * y + z * z) * n, (x * y - w * z) * n, (x * z + w * y) * n,
                   (x * y + w * z) * n, 1 - (x * x + z * z) * n, (y * z - w * x) * n,
                   (x * z - w * y) * n, (y * z + w * x) * n, 1 - (x * x + y * y) * n))
    return np.multiply.outer(ra, ra).ravel()
