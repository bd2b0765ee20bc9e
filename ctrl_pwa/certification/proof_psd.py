"""Step 2 of the floating-point proof of a certificate: Rump's Cholesky
test of positive definiteness, with the van der Sluis scaling, for every
real symmetric matrix in an entrywise box around a float matrix
(`prove_psd`).  Trusted: part of the proof kernel
(`ctrl_pwa.certification.proof` states what is proven).

Step 2: the Cholesky test (Rump 2006)
-------------------------------------
S. M. Rump, "Verification of positive definiteness", BIT Numer. Math. 46
(2006) 433-452, Theorem 2.3 with Corollaries 2.4 and 2.7, in the form
proved formally in Coq by ValidSDP (``theories/cholesky.v``, lemmas
``th_2_3``, ``corollary_2_4``, ``corollary_2_7``)::

    Let A in F^{D x D} be symmetric with 0 <= A_ii <= maxdiag and
    2 (D + 1) u < 1.  Let alpha_ij = gamma_{min(i, j) + 2} (0-based i, j),
    d_j = sqrt((A_jj + 2 j eta) / (1 - alpha_jj)) and
    Delta_ij = alpha_ij d_i d_j + 4 eta (D + 1 + maxdiag), and let c be such
    that |x|' Delta |x| <= c for all unit x.  Let Rad in F^{D x D}, Rad >= 0,
    with |x|' Rad |x| <= r for all unit x.  Let At in F^{D x D} with
    At_ij = A_ij (i < j) and At_ii <= A_ii - c - r.  If the floating-point
    Cholesky decomposition of At runs to completion (every computed
    diagonal entry of the factor is positive), then every real symmetric
    X with |X - A| <= Rad is positive definite.

The proof of that corollary shows x'X x >= x'At x + (c + r) - c - r
> 0 for unit x (th_2_3 gives ``x'At x > -|x|'Delta(At)|x| >= -c``); with
At_ii <= A_ii - c - r - mu for a mu >= 0 the same chain gives
x'X x > mu, i.e. lambda_min(X) > mu: that is how the kernel reports a
positive proven lower bound.

The kernel uses c = sum_j alpha_jj/(1 - alpha_jj) (A_jj + 2 j eta) +
4 eta D (D + 1 + maxdiag) (alpha_ij <= sqrt(alpha_ii alpha_jj) and
Cauchy-Schwarz bound ``|x|'Delta|x|`` by that), r = min(||Rad||_inf,
||Rad||_F) >= rho(Rad) (both computed rounded up), A = the scaled X_hat,
Rad = the scaled R, and At_ii = the float just below fl(A_ii - s) with
s >= c + r + mu rounded up (so At_ii <= A_ii - s exactly).  Its Cholesky
is `_cholesky_ok`: the right-looking (outer-product) algorithm, which
computes each entry as fl(fl(... fl(a_ij - fl(l_i0 l_j0)) ...) /
l_jj) left to right and each diagonal as fl(sqrt(...)) -- exactly the
algorithm of the theorem (ValidSDP's ``cholesky_spec``) -- vectorised
over all pairs of equal size.  A failed pivot (<= 0, NaN or inf) means
"not proven".  No eigenvalue decomposition takes part in a decision;
`numpy.linalg.eigvalsh` only picks the target mu of the lower bound
and the trial t of a gain (each then proven or discarded).

Examples
--------
>>> import numpy as np
>>> from ctrl_pwa.certification.proof_psd import prove_psd
>>> bool(prove_psd(np.array([[2.0, 1.0], [1.0, 2.0]]))[0])
True
>>> bool(prove_psd(np.array([[1.0, 1.0], [1.0, 1.0 - 2.0 ** -52]]))[0])
False
"""

import numpy as np

from ..errors import CertificateError
from .proof_rounding import (ETA, down_float, gamma_bound, inv1m_bound,
                             mirror_upper, ub_sum, up_bound, up_float)

__all__ = ["prove_psd"]


#: Largest |exponent| of a van der Sluis scaling factor (beyond: not proven).
_MAX_EXP = 511


def _cholesky_ok(At):
    """Right-looking floating-point Cholesky of the symmetric matrices
    At (B, D, D); True where it runs to completion (every pivot finite
    and positive).  Each entry of the lower triangle becomes
    fl(... fl(a_ij - fl(l_i0 l_j0)) ... - fl(l_i,j-1 l_j,j-1)), left to
    right, then is divided by l_jj; each diagonal entry is
    fl(sqrt(pivot)): the algorithm of Rump's Theorem 2.3 (ValidSDP's
    ``cholesky_spec``).  Only the lower triangle is read and updated;
    the batch is the last (contiguous) axis."""
    B, D = At.shape[0], At.shape[-1]
    A = np.ascontiguousarray(np.moveaxis(np.asarray(At, dtype=float), 0, -1))
    ok = np.ones(B, dtype=bool)
    for k in range(D):
        piv = A[k, k]
        good = np.isfinite(piv) & (piv > 0)
        ok &= good
        if k + 1 == D:
            break
        lkk = np.sqrt(np.where(good, piv, 1.0))
        col = A[k + 1:, k] / lkk
        for i in range(k + 1, D):
            A[i, k + 1:i + 1] -= col[i - k - 1] * col[:i - k]
    return ok


def sluis_scaled(Xh, R, keep):
    """Van der Sluis scaling by powers of two (diagonal into [1/4, 1)) of
    the kept rows; removed rows (exactly zero in Xh) become identity rows
    with zero bound.  Returns (As, Rs, delta, ok)."""
    D = Xh.shape[-1]
    d = np.diagonal(Xh, axis1=-2, axis2=-1)
    fin = np.all(np.isfinite(Xh), axis=(-2, -1)) \
        & np.all(np.isfinite(R), axis=(-2, -1))
    okd = np.all((d > 0) | ~keep, axis=-1)
    dd = np.where(keep & (d > 0) & np.isfinite(d), d, 1.0)
    _, e = np.frexp(dd)                        # dd = f 2^e, f in [1/2, 1)
    ex = -((e + 1) // 2)                       # -ceil(e / 2)
    rng = np.all(np.abs(ex) <= _MAX_EXP, axis=-1)
    ex = np.where(np.abs(ex) <= _MAX_EXP, ex, 0)
    delta = np.ldexp(1.0, ex)
    kf = keep.astype(float)
    dk = delta * kf                            # 0 on removed rows
    S = dk[:, :, None] * dk[:, None, :]        # exact powers of two or 0
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        As = Xh * S
        # + eta (in up_bound): covers an underflow of Xh * S and of R * S
        Rs = up_bound(R * S) * (S != 0)
    idx = np.arange(D)
    As[:, idx, idx] += 1.0 - kf                # identity on removed rows
    ok = fin & okd & rng & np.all(np.isfinite(As), axis=(-2, -1)) \
        & np.all(np.isfinite(Rs), axis=(-2, -1))
    return As, Rs, delta, ok


def _rump_shift(As, Rs):
    """c + r of Rump's Corollary 2.7 for the scaled matrices (maxdiag = 1),
    rounded up; returns (c, r) arrays (B,)."""
    D = As.shape[-1]
    j = np.arange(D)
    alpha = np.array([gamma_bound(i + 2) for i in range(D)])
    w = np.array([up_float(a * inv1m_bound(a)) for a in alpha])   # alpha/(1-alpha)
    dg = np.diagonal(As, axis1=-2, axis2=-1)
    # sum_j w_j A_jj: D products and sums of nonnegative terms
    c = up_bound(up_bound(np.sum(w * dg, axis=-1) + D * ETA) * inv1m_bound(gamma_bound(D)))
    # + sum_j w_j 2 j eta (w_j < 1) + 4 eta D (D + 1 + 1): exact constant
    c = up_bound(c + float((2 * int(j.sum()) + 4 * D * (D + 2)) * ETA))
    # r >= rho(Rs): the infinity norm and the Frobenius norm, rounded up
    rinf = np.max(ub_sum(Rs, -1, D), axis=-1) if D else np.zeros(len(As))
    sq = up_bound(up_bound(np.sum(Rs * Rs, axis=(-2, -1)) + D * D * ETA)
             * inv1m_bound(gamma_bound(D * D)))
    rf = up_bound(np.sqrt(sq))
    return c, np.minimum(rinf, rf)


def psd_batch(Xh, R, keep, mu=None):
    """Prove X > mu I (on the kept rows, after scaling) for every X with
    |X - Xh| <= R.  Returns (ok, shift, delta, c, r)."""
    B, D = Xh.shape[0], Xh.shape[-1]
    As, Rs, delta, ok = sluis_scaled(Xh, R, keep)
    if D == 0:
        return ok, np.zeros(B), delta, np.zeros(B), np.zeros(B)
    c, r = _rump_shift(As, Rs)
    s = up_bound(c + r)
    if mu is not None:
        s = up_bound(s + mu)
    dg = np.diagonal(As, axis1=-2, axis2=-1)
    At = As.copy()
    idx = np.arange(D)
    At[:, idx, idx] = down_float(dg - s[:, None])   # <= A_ii - s exactly
    ok = ok & np.isfinite(s) & _cholesky_ok(At)
    return ok, s, delta, c, r


def prove_psd(X, R=None, *, strict=False):
    """Prove that every symmetric X' with ``|X' - X| <= R`` is positive
    semidefinite (definite with ``strict``), by Rump's Cholesky test (see
    the module docstring; the test behind the proof of the paper's LMIs,
    an extension beyond the paper).

    Parameters
    ----------
    X : array_like (D, D)
        A float matrix; must be exactly symmetric.
    R : array_like (D, D), optional
        Entrywise error bound, >= 0 (default 0: X itself).
    strict : bool
        Prove X' > 0 (no exactly-zero rows removed).

    Returns
    -------
    (bool, float)
        Whether it is proven, and the shift used (scaled coordinates).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.proof_psd import prove_psd
    >>> X = np.array([[1.0, 0.0], [0.0, 0.0]])      # zero row: removed
    >>> bool(prove_psd(X)[0]), bool(prove_psd(X, strict=True)[0])
    (True, False)
    """
    X = np.array(X, dtype=float)
    if X.ndim != 2 or X.shape[0] != X.shape[1] or not np.array_equal(X, X.T):
        raise CertificateError("prove_psd needs a square, exactly symmetric "
                               "matrix")
    R = np.zeros_like(X) if R is None else np.array(R, dtype=float)
    if R.shape != X.shape or np.any(~(R >= 0)):
        raise CertificateError("prove_psd needs R >= 0 of the shape of X")
    zero = np.all(X == 0, axis=1) & np.all(R == 0, axis=1)
    keep = np.ones(X.shape[0], bool) if strict else ~zero
    with np.errstate(all="ignore"):
        ok, s, _, _, _ = psd_batch(X[None], mirror_upper(R)[None], keep[None])
    return bool(ok[0]), float(s[0])
