"""A floating-point PROOF of a certificate's LMIs: the trusted kernel.

`Certificate.verify` recomputes the eigenvalues of (L1)-(L3) in floating
point and accepts them up to a tolerance: a diagnostic, not a proof (the
matrices are formed with rounding, the eigenvalues are computed with
rounding, and the tolerance lets a false certificate through, issue 19).
This module proves, in float64 arithmetic with round-to-nearest only (no
switching of rounding modes, no dependency beyond numpy), that the numbers
stored in a `Certificate` satisfy the paper's LMIs (paper eqs. (14),
(15) of Theorem 1 and paper eqs. (25), (26) of Theorem 2, in
the form (L1)-(L3) of decisions D7 and D9; see `ctrl_pwa.certification.certificate`)
exactly, as real-number inequalities.  It is an extension beyond the
paper, which states the LMIs but not how to check them.

What is proven
--------------
For the joint data as stored floats (A'_p, C'_p, Ebar_p of every
`JointSystem`), the stored M, m, U_p, W_p and lambda (or lambda_p) satisfy,
as exact real matrices, for every certified pair p:

* (L1) Mbar - Cbar' Cbar >= 0,
* (L2) Mbar - Ebar' U_p Ebar > 0 (strictly),
* (L3) -(Abar' Mbar + Mbar Abar + Ebar' W_p Ebar + lambar Mbar) >= 0,

together with the exact side conditions `Certificate.verify` checks up to a
tolerance, here checked exactly: M, U_p, W_p symmetric (bit for bit), U_p,
W_p >= 0 entrywise, m > 0 on lifted pairs and m == 0 on reduced ones, the
multipliers of a reduced pair zero on every row of Ebar with an affine part,
one common M (and m) bit for bit with ``structure="common"``, lambda (and
every lambda_p) finite and positive with lambda <= min lambda_p, and a
balance T (if stored) of positive powers of two.  The precision
`proven_precision` is then a mathematical upper bound of the corrected
precision of D9 for these numbers.  NOT covered: that the joint data are
the exact joint system of the model (forming A' = blkdiag(A_i + B_i K_i,
F + G L) etc. rounds), and the numerical integration of a trajectory bound.

Step 1: forming each matrix with a rigorous error bound
-------------------------------------------------------
Let u = 2^-53 (unit roundoff), eta = 2^-1074 (the underflow unit, the
smallest subnormal) and gamma_k = k u / (1 - k u).  Every product P = A B
with inner dimension k, computed by numpy/BLAS in ANY order of summation
(with or without FMA; not Strassen-like algorithms, which BLAS libraries do
not use for matmul), satisfies (Higham, *Accuracy and Stability of
Numerical Algorithms*, 2nd ed., eq. (3.13) and Section 3.5, plus the
underflow term of each product, ``|fl(ab) - ab| <= u|ab| + eta/2``)::

    |fl(A B) - A B| <= gamma_k |A| |B| + k eta          (entrywise),

and a sum or difference satisfies ``|fl(a +- b) - (a +- b)| <= u |fl(a +- b)|``
(Higham eq. (2.5); additions never underflow).  A triple product
fl(fl(E' W) E) has the bound ``gamma_2k |E|' W |E|`` plus underflow terms
(gamma_k + gamma_k + gamma_k^2 <= gamma_2k).  The bounds themselves are
evaluated in floating point with every operation rounded UP: a single
correctly rounded operation on nonnegative numbers is made an upper bound
by `numpy.nextafter` towards +inf (the exact result is within half a unit
in the last place of the rounded one, and the next float above is at least
eta above), and a float sum or product of k nonnegative terms S_hat
bounds the exact one by (S_hat + k eta) / (1 - gamma_k).  So for each LMI
matrix X (exact, real) the kernel has a float matrix X_hat and a float
matrix R >= 0 with ``|X - X_hat| <= R`` entrywise.  X_hat is made exactly
symmetric by mirroring its upper triangle (the exact X is symmetric, so
the mirrored entries keep their bounds; no rounding).  The rows and columns
whose every contributing product is exactly zero (structurally zero: the
last row of (L3) on a lifted cone pair, or on a lifted cell whose affine
rows carry no multiplier) are zero in X exactly; they are removed exactly
(X >= 0 iff the rest is), for (L1) and (L3) only: (L2) is strict, so a zero
row there is a failure.

A balance T (power-of-two entries, D9's congruence) is not needed: a
congruence by a diagonal matrix of powers of two commutes with rounding
(barring underflow), so forming Tb X Tb gives the same floats as forming X
and scaling; the kernel forms X in the stored coordinates and then applies
ONE diagonal power-of-two congruence per matrix, the van der Sluis scaling
of Rump's ``isspd`` that brings every diagonal entry into [1/4, 1), and
adds eta to every bound for a possible underflow of that scaling.  This
subsumes whatever T did for the conditioning; the lower bounds are
reported in the coordinates `verify` uses (after T).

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

Gains and precision
-------------------
Each gain g = ||Mbar^1/2 B|| of D9 (B = B2bar, C_c_bar, B1bar; their last
row is zero, so g = ||M^1/2 B||) satisfies g^2 = lambda_max(B' M B) < t
when t I - B' M B > 0 is proven by the same test (M >= 0 follows from
(L1)); t starts from a float estimate and is inflated until the proof
passes.  The precision sqrt(m) + 2 dbar / lambda (D9, `proven_precision`)
is then evaluated with every operation rounded up (`math.nextafter`).

Examples
--------
>>> import numpy as np
>>> from ctrl_pwa.certification.proof import prove_psd
>>> bool(prove_psd(np.array([[2.0, 1.0], [1.0, 2.0]]))[0])
True
>>> bool(prove_psd(np.array([[1.0, 1.0], [1.0, 1.0 - 2.0 ** -52]]))[0])
False
"""

import dataclasses
import gc
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import CertificateError

__all__ = ["ProofRow", "ProofReport", "prove_certificate", "prove_psd",
           "proven_gains", "proven_precision", "repair_certificate",
           "RepairInfo", "REPAIR_LADDER"]

#: Unit roundoff of float64 (round to nearest).
UNIT = 2.0 ** -53
#: Underflow unit: the smallest positive subnormal float64.
ETA = 2.0 ** -1074
#: The (eps, eta) tried in turn by `repair_certificate`.
REPAIR_LADDER = ((1e-12, 1e-12), (1e-11, 1e-11), (1e-10, 1e-10),
                 (1e-9, 1e-9), (1e-8, 1e-8), (1e-7, 1e-7), (1e-6, 1e-6))
#: Relative inflations of a gain's trial t (`proven_gains`).
_GAIN_LADDER = (2.0 ** -40, 2.0 ** -30, 2.0 ** -20, 2.0 ** -10, 1.0)
#: Largest |exponent| of a van der Sluis scaling factor (beyond: not proven).
_MAX_EXP = 511

_INF = np.inf


# ---------------------------------------------------------------------------
# rounding-safe scalar and array helpers
# ---------------------------------------------------------------------------
#: 1 + 4u, exactly representable.
_UPF = 1.0 + 4.0 * UNIT


def _up(x):
    """For x >= 0 the correctly rounded result of ONE operation (or any
    float standing for a nonnegative real y with y <= x (1 + 2u) +
    eta / 2): a float >= the exact value.  Computed as fl(fl(x (1 + 4u))
    + eta): for a normal x, fl(x (1 + 4u)) >= x (1 + 4u) / (1 + u) >=
    x (1 + 2u) >= y; for a subnormal x the exact value is <= x + eta / 2
    and fl(... + eta) >= x + eta (monotone rounding, x + eta exact).
    Cheaper than `numpy.nextafter` (which `_dn` uses for signed values).
    Only for NONNEGATIVE arrays."""
    return x * _UPF + ETA


def _dn(x):
    """The float just below a correctly rounded result: <= the exact one."""
    return np.nextafter(x, -_INF)


def _sup(x):
    """Python-float version of `_up`."""
    return math.nextafter(float(x), math.inf)


def next_up(x):
    """The float just above ``x`` (`math.nextafter` towards +inf): for the
    correctly rounded result x of ONE floating-point operation, a float
    >= the exact result.  How the bounds of a certificate are evaluated
    rounded up (an extension beyond the paper, issue 19).

    Parameters
    ----------
    x : float

    Returns
    -------
    float

    Examples
    --------
    >>> from ctrl_pwa.certification.proof import next_up
    >>> next_up(1.0) - 1.0 == 2.0 ** -52
    True
    """
    return _sup(x)


def _gamma(k):
    """An upper bound of gamma_k = k u / (1 - k u) (k u < 1/2)."""
    k = int(k)
    if k <= 0:
        return 0.0
    if k * UNIT >= 0.25:
        raise CertificateError(f"dimension {k} too large for the proof")
    # k*UNIT is exact; 1 - k*UNIT and the quotient round once each:
    # (1 + u)^2 <= 1 + 4u, and one nextafter for the product itself
    return _sup(_sup((k * UNIT) / (1.0 - k * UNIT)) * (1.0 + 4.0 * UNIT))


def _inv1m(g):
    """An upper bound of 1 / (1 - g) for 0 <= g < 1/2."""
    return _sup(_sup(1.0 / (1.0 - g)) * (1.0 + 4.0 * UNIT))


def _up_(x):
    """`_up` in place on a temporary array x (returns x)."""
    np.multiply(x, _UPF, out=x)
    np.add(x, ETA, out=x)
    return x


def _ub_mm(A, B, k):
    """Upper bound of the exact product A @ B of NONNEGATIVE float
    arrays (inner dimension k): (fl(A B) + k eta) / (1 - gamma_k)."""
    P = np.matmul(A, B)
    P += k * ETA
    _up_(P)
    P *= _inv1m(_gamma(k))
    return _up_(P)


def _ub_sum(X, axis, k):
    """Upper bound of the exact sum of k NONNEGATIVE floats along axis
    (additions do not underflow): fl(sum) / (1 - gamma_k)."""
    return _up_(np.sum(X, axis=axis) * _inv1m(_gamma(k)))


def _lin(terms, const=0.0):
    """Upper bound of sum_i c_i t_i + const for nonnegative float
    constants c_i, nonnegative float arrays t_i and a float const >= 0.

    With m terms the float evaluation s_hat (each product rounded once,
    then m - 1 additions, which do not underflow) satisfies
    fl(c t) >= c t (1 - u) - eta / 2 and so
    sum c_i t_i <= s_hat / (1 - u)^m + m eta <= s_hat (1 + 2 m u) + m eta.
    Returned: up(fl(fl(s_hat F) + (m + 1) eta + const)) with
    F = (1 + 2 m u)(1 + 4 u) rounded up, so that fl(s_hat F) >=
    s_hat (1 + 2 m u) - eta / 2; the last addition is covered by `_up`."""
    m = len(terms)
    c0, t0 = terms[0]
    acc = np.multiply(t0, c0) if c0 != 1.0 else np.array(t0, dtype=float)
    for c, t in terms[1:]:
        if c == 1.0:
            acc += t
        else:
            acc += np.multiply(t, c)
    # (m + 4): a t_i may itself be a float sum of up to 4 nonnegative terms
    F = _sup(_sup(1.0 + 2.0 * (m + 4) * UNIT) * (1.0 + 4.0 * UNIT))
    acc *= F
    acc += _sup((m + 1) * ETA + const)
    return _up_(acc)


def _radd(*terms):
    """Upper bound of the exact sum of nonnegative float arrays."""
    return _lin([(1.0, t) for t in terms])


def _rmul(a, b):
    """Upper bound of the exact product of nonnegative floats."""
    return _up(np.multiply(a, b))


def _mirror(X):
    """The exactly symmetric matrix with the upper triangle of X."""
    D = X.shape[-1]
    iu = np.triu(np.ones((D, D), dtype=bool))
    return np.where(iu, X, np.swapaxes(X, -1, -2))


def _nz(X):
    return (X != 0).astype(float)


# ---------------------------------------------------------------------------
# the Cholesky test (Rump 2006, Corollary 2.7)
# ---------------------------------------------------------------------------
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


def _scaled(Xh, R, keep):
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
        # + eta (in _up): covers an underflow of Xh * S and of R * S
        Rs = _up(R * S) * (S != 0)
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
    alpha = np.array([_gamma(i + 2) for i in range(D)])
    w = np.array([_sup(a * _inv1m(a)) for a in alpha])   # alpha/(1-alpha)
    dg = np.diagonal(As, axis1=-2, axis2=-1)
    # sum_j w_j A_jj: D products and sums of nonnegative terms
    c = _up(_up(np.sum(w * dg, axis=-1) + D * ETA) * _inv1m(_gamma(D)))
    # + sum_j w_j 2 j eta (w_j < 1) + 4 eta D (D + 1 + 1): exact constant
    c = _up(c + float((2 * int(j.sum()) + 4 * D * (D + 2)) * ETA))
    # r >= rho(Rs): the infinity norm and the Frobenius norm, rounded up
    rinf = np.max(_ub_sum(Rs, -1, D), axis=-1) if D else np.zeros(len(As))
    sq = _up(_up(np.sum(Rs * Rs, axis=(-2, -1)) + D * D * ETA)
             * _inv1m(_gamma(D * D)))
    rf = _up(np.sqrt(sq))
    return c, np.minimum(rinf, rf)


def _psd_batch(Xh, R, keep, mu=None):
    """Prove X > mu I (on the kept rows, after scaling) for every X with
    |X - Xh| <= R.  Returns (ok, shift, delta, c, r)."""
    B, D = Xh.shape[0], Xh.shape[-1]
    As, Rs, delta, ok = _scaled(Xh, R, keep)
    if D == 0:
        return ok, np.zeros(B), delta, np.zeros(B), np.zeros(B)
    c, r = _rump_shift(As, Rs)
    s = _up(c + r)
    if mu is not None:
        s = _up(s + mu)
    dg = np.diagonal(As, axis1=-2, axis2=-1)
    At = As.copy()
    idx = np.arange(D)
    At[:, idx, idx] = _dn(dg - s[:, None])   # <= A_ii - s exactly
    ok = ok & np.isfinite(s) & _cholesky_ok(At)
    return ok, s, delta, c, r


def prove_psd(X, R=None, strict=False):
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
    >>> from ctrl_pwa.certification.proof import prove_psd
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
        ok, s, _, _, _ = _psd_batch(X[None], _mirror(R)[None], keep[None])
    return bool(ok[0]), float(s[0])


# ---------------------------------------------------------------------------
# the LMI matrices and their error bounds, batched over pairs
# ---------------------------------------------------------------------------
def _form_L1(Mb, C):
    """Mbar - C'C with its bound; row structurally zero where Mbar's row
    and C's column vanish."""
    k = C.shape[-2]
    aC = np.abs(C)
    aCt = np.swapaxes(aC, -1, -2)
    X = Mb - np.matmul(np.swapaxes(C, -1, -2), C)
    P = _ub_mm(aCt, aC, k)
    # |fl(C'C) - C'C| <= gamma_k |C|'|C| + k eta; the subtraction u |X|
    R = _lin([(_gamma(k), P), (UNIT, np.abs(X))], k * ETA)
    zero = np.all(Mb == 0, axis=-1) & np.all(C == 0, axis=-2)
    return _mirror(X), _mirror(R), zero


def _triple(E, W):
    """fl(fl(E' W) E) and the terms of its error bound (W >= 0):
    |H - E'WE| <= gamma_2b T + eta_t with T >= |E|' W |E|; plus the
    structure (which products are nonzero).

    Stage 1 errs by gamma_b |E|'W + b eta, stage 2 by gamma_b |H1||E| +
    b eta with |H1| <= (1 + gamma_b)|E|'W + b eta; gamma_b (2 + gamma_b)
    <= gamma_2b, and the underflow terms are <= (b + 2 b colsum|E|) eta."""
    b = E.shape[-2]
    Et = np.swapaxes(E, -1, -2)
    H = np.matmul(np.matmul(Et, W), E)
    aE = np.abs(E)
    Q1 = _ub_mm(np.swapaxes(aE, -1, -2), W, b)   # >= |E|' W (exact)
    T = _ub_mm(Q1, aE, b)                         # >= |E|' W |E|
    cs = _ub_sum(aE, -2, b)                       # (B, D)
    eta_t = _up_(cs * (2.0 * b * ETA) + b * ETA)[:, None, :]
    nzE = _nz(E)
    cnt = np.matmul(np.matmul(np.swapaxes(nzE, -1, -2), _nz(W)), nzE)
    return H, T, eta_t, cnt


def _form_L2(Mb, E, U):
    b = E.shape[-2]
    H, T, eta_t, _ = _triple(E, U)
    X = Mb - H
    R = _lin([(_gamma(2 * b), T), (1.0, eta_t), (UNIT, np.abs(X))])
    return _mirror(X), _mirror(R)


def _form_L3(Mb, A, E, W, lamv):
    """-(A'Mb + Mb A + E'WE + diag(lamv) Mb) with its bound and its
    structurally zero rows.  S = fl(A'Mb) errs by gamma_D |A|'|Mb| +
    D eta; S + S' is A'Mb + Mb A (Mb symmetric) and is formed exactly
    symmetric; lamv Mb errs by u |.| + eta; each of the three sums by u
    times its result."""
    D = A.shape[-1]
    b = E.shape[-2]
    At = np.swapaxes(A, -1, -2)
    S = np.matmul(At, Mb)
    Z1 = S + np.swapaxes(S, -1, -2)             # exactly symmetric
    PS = _ub_mm(np.abs(At), np.abs(Mb), D)
    H, T, eta_t, cH = _triple(E, W)
    L = lamv[:, :, None] * Mb
    Z2 = Z1 + H
    Y = Z2 + L
    aY = np.abs(Z1)
    aY += np.abs(Z2)
    aY += np.abs(Y)
    aY += np.abs(L)
    R = _lin([(_gamma(D), PS), (_gamma(D), np.swapaxes(PS, -1, -2)),
              (_gamma(2 * b), T), (1.0, eta_t), (UNIT, aY)],
             _sup(2.0 * D * ETA + ETA))
    cS = np.matmul(_nz(At), _nz(Mb))
    zero = (np.all(cS == 0, axis=-1) & np.all(cS == 0, axis=-2)
            & np.all(cH == 0, axis=-1)
            & np.all((Mb == 0) | (lamv[:, :, None] == 0), axis=-1))
    np.negative(Y, out=Y)
    return _mirror(Y), _mirror(R), zero


def _form_gain(M, Bm, t):
    """t I - B' M B with its bound (M symmetric, any sign); the same
    triple-product bound as `_triple` with inner dimension N."""
    N = M.shape[-1]
    Bt = np.swapaxes(Bm, -1, -2)
    G = np.matmul(np.matmul(Bt, M), Bm)
    aB = np.abs(Bm)
    T = _ub_mm(_ub_mm(np.swapaxes(aB, -1, -2), np.abs(M), N), aB, N)
    cs = _ub_sum(aB, -2, N)
    eta_t = _up_(cs * (2.0 * N * ETA) + N * ETA)[:, None, :]
    q = Bm.shape[-1]
    idx = np.arange(q)
    X = -G
    X[:, idx, idx] = t[:, None] - G[:, idx, idx]
    R = _lin([(_gamma(2 * N), T), (1.0, eta_t), (UNIT, np.abs(X))])
    return _mirror(X), _mirror(R)


# ---------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ProofRow:
    """One row of a `ProofReport`: one check of one pair.

    Attributes
    ----------
    pair : tuple or None
        The pair, or None for a global check.
    lmi : str
        "L1", "L2", "L3" (the Cholesky proofs of paper eqs. (14),
        (15)); "exact" (all exact side conditions of the pair
        hold); or the exact check that failed: "lam", "pair lam",
        "balance", "pairs", "shape", "finite", "M sym", "U sym", "W sym",
        "U>=0", "W>=0", "m", "affine rows", "common".
    ok : bool
        Proven (an LMI) or exactly satisfied (an exact check).
    lower : float
        For L1-L3: a proven lower bound of lambda_min of the LMI's
        matrix (of -(...) for L3) in the coordinates `verify` uses (after
        the balance T), with the ``removed`` exactly-zero rows and
        columns deleted (the full matrix then has lambda_min = 0);
        lambda_min > lower holds strictly.  0.0 when only "> 0" was
        proven (``bounds=False``, or the second test failed); NaN if not
        proven or an exact check.
    margin : float
        ``lower`` relative to max(1, ||Tb Mbar Tb||_F) (comparable with
        `VerificationReport` margins, which use spectral norms).
    shift : float
        The shift s of the deciding Cholesky test (scaled coordinates,
        diagonal in [1/4, 1)); NaN for exact checks.
    removed : int
        Exactly-zero rows and columns removed before the test.
    detail : str
        What an exact check found, or why a proof failed.

    Examples
    --------
    >>> from ctrl_pwa.certification.proof import ProofRow
    >>> ProofRow((0, 0), "L1", True, 0.0, 0.0, 1e-15, 0, "").ok
    True
    """

    pair: object
    lmi: str
    ok: bool
    lower: float
    margin: float
    shift: float
    removed: int
    detail: str


_PROOF_LMIS = ("L1", "L2", "L3")


@dataclass(frozen=True)
class ProofReport:
    """Outcome of `Certificate.prove`: a floating-point proof of every LMI
    of every pair (paper eqs. (14), (15), (25),
    (26); an extension beyond the paper, see
    `ctrl_pwa.certification.proof`).

    Attributes
    ----------
    rows : tuple of ProofRow
    ok : bool
        True when every LMI is proven and every exact check holds.
    worst : tuple
        ``(pair, lmi, margin)``: the first failed row (margin NaN), or,
        when everything is proven, the LMI row with the smallest proven
        margin.
    seconds : float
        Wall time of the proof.

    Examples
    --------
    >>> from ctrl_pwa.certification.proof import ProofReport, ProofRow
    >>> rep = ProofReport((ProofRow((0, 0), "L1", True, 0.1, 0.1, 1e-15, 0,
    ...                             ""),))
    >>> rep.ok, rep.worst
    (True, ((0, 0), 'L1', 0.1))
    """

    rows: tuple
    seconds: float = 0.0
    ok: bool = field(init=False)
    worst: tuple = field(init=False)

    def __post_init__(self):
        rows = tuple(self.rows)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "ok", bool(rows) and all(r.ok for r in rows))
        bad = [r for r in rows if not r.ok]
        if bad:
            r = bad[0]
            worst = (r.pair, r.lmi, float("nan"))
        else:
            pool = [r for r in rows if r.lmi in _PROOF_LMIS]
            if pool:
                r = min(pool, key=lambda r: r.margin)
                worst = (r.pair, r.lmi, r.margin)
            else:
                worst = (None, None, float("nan"))
        object.__setattr__(self, "worst", worst)

    @property
    def failures(self):
        """The rows that failed."""
        return [r for r in self.rows if not r.ok]

    def lower_bounds(self, lmi):
        """Dict pair -> proven lower bound of one LMI, e.g. ``"L3"``
        (paper eqs. (14), (15)).

        Parameters
        ----------
        lmi : str
            "L1", "L2" or "L3".
        """
        return {r.pair: r.lower for r in self.rows if r.lmi == lmi}

    def __bool__(self):
        return self.ok

    def __str__(self):
        head = (f"{'pair':<10} {'check':<11} {'lower':>11} {'margin':>11} "
                f"{'shift':>10} {'rm':>3}  ok")
        lines = [head, "-" * len(head)]
        for r in self.rows:
            lines.append(
                f"{str(r.pair):<10} {r.lmi:<11} {r.lower:>11.3e} "
                f"{r.margin:>11.3e} {r.shift:>10.3e} {r.removed:>3}  "
                f"{'yes' if r.ok else 'NO'}"
                + (f"  {r.detail}" if r.detail and not r.ok else ""))
        p, lmi, mg = self.worst
        lines.append(f"{'proven' if self.ok else 'NOT PROVEN'} in "
                     f"{self.seconds:.3g} s; worst: pair {p}, {lmi}, "
                     f"margin {mg:.3e}")
        return "\n".join(lines)

    def to_pandas(self):
        """One row per check: ``pair``, ``check``, ``ok``, ``lower``,
        ``margin``, ``shift``, ``removed``, ``detail``.

        Returns
        -------
        pandas.DataFrame

        Notes
        -----
        The rows are the proofs of (L1)-(L3) of Theorems 1 and 2 and the
        exact side conditions.

        Examples
        --------
        >>> from ctrl_pwa.certification.proof import ProofReport, ProofRow
        >>> ProofReport((ProofRow((0, 0), "L1", True, 0.1, 0.1, 1e-15, 0,
        ...                       ""),)).to_pandas()["lower"].tolist()
        [0.1]
        """
        import pandas as pd            # presentation only, not the proof

        return pd.DataFrame(
            [dict(pair=r.pair, check=r.lmi, ok=r.ok, lower=r.lower,
                  margin=r.margin, shift=r.shift, removed=r.removed,
                  detail=r.detail) for r in self.rows])


def _row(pair, lmi, ok, detail=""):
    nan = float("nan")
    return ProofRow(pair, lmi, bool(ok), nan, nan, nan, 0, detail)


# ---------------------------------------------------------------------------
# the certificate's data, checked exactly
# ---------------------------------------------------------------------------
def _is_pow2(T):
    m, _ = np.frexp(T)
    return np.all(m == 0.5)


def _global_checks(cert):
    rows = []
    lam = cert.lam
    lam_ok = (isinstance(lam, (int, float, np.floating, np.integer))
              and not isinstance(lam, bool) and math.isfinite(float(lam))
              and float(lam) > 0)
    rows.append(_row(None, "lam", lam_ok, f"lam = {lam!r}"))
    pairs = list(cert.pairs) if isinstance(cert.pairs, (list, tuple)) else []
    rows.append(_row(None, "pairs", len(pairs) > 0,
                     f"{len(pairs)} pairs" if pairs else
                     "no certified pair: a certificate of nothing"))
    if cert.pair_lam is not None:
        try:
            vals = [float(cert.pair_lam[p]) for p in pairs]
            keys_ok = set(cert.pair_lam) == set(pairs)
        except (TypeError, KeyError, ValueError):
            vals, keys_ok = [], False
        pl_ok = bool(keys_ok and vals and lam_ok
                     and all(math.isfinite(v) and v > 0 for v in vals)
                     and float(lam) <= min(vals))
        rows.append(_row(None, "pair lam", pl_ok,
                         "one finite positive lambda_p per pair, each >= lam"))
    if cert.balance is not None:
        try:
            T = np.asarray(cert.balance, dtype=float)
            N = next(iter(cert.joints.values())).N if cert.joints else 0
            bal_ok = bool(T.shape == (N,) and np.all(np.isfinite(T))
                          and np.all(T > 0) and _is_pow2(T))
        except (TypeError, ValueError, StopIteration):
            bal_ok = False
        rows.append(_row(None, "balance", bal_ok,
                         "positive powers of two, one per joint state"))
    return rows, lam_ok, pairs


def _collect(cert, p, cache):
    """The raw arrays of one pair, shapes checked; (key, data) or a
    failing row.  ``cache`` converts an M array shared by pairs once."""
    try:
        J = cert.joints[p]
        lifted = cert.lifted[p]
        Mraw = cert.M[p]
        m = float(cert.m[p])
        U = np.asarray(cert.U[p], dtype=float)
        W = np.asarray(cert.W[p], dtype=float)
        Ap = np.asarray(J.A_prime, dtype=float)
        Cp = np.asarray(J.C_prime, dtype=float)
        Eb = np.asarray(J.Ebar, dtype=float)
        N = int(J.N)
        key = id(Mraw)
        if key not in cache:
            cache[key] = (Mraw, np.array(Mraw, dtype=float))
        M = cache[key][1]
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        return None, _row(p, "shape", False, f"missing or malformed: {exc}")
    if not isinstance(lifted, (bool, np.bool_)):
        return None, _row(p, "shape", False, "lifted is not a bool")
    b = Eb.shape[0] if Eb.ndim == 2 else -1
    if not (M.shape == (N, N) and U.shape == (b, b) and W.shape == (b, b)
            and Ap.shape == (N, N) and Cp.ndim == 2 and Cp.shape[1] == N
            and Eb.shape == (b, N + 1)):
        return None, _row(p, "shape", False, "array shapes do not fit")
    return (bool(lifted), N, Cp.shape[0], b), dict(
        M=M, Mid=key, m=m, U=U, W=W, A=Ap, C=Cp, E=Eb)


def _exact_checks(st, lifted, N):
    """The exact side conditions, vectorised over a group: a list of
    (name, ok (B,), detail (B,) or str)."""
    ax = (-2, -1)
    fin = (np.all(np.isfinite(st["M"]), axis=ax) & np.isfinite(st["m"])
           & np.all(np.isfinite(st["U"]), axis=ax)
           & np.all(np.isfinite(st["W"]), axis=ax)
           & np.all(np.isfinite(st["A"]), axis=ax)
           & np.all(np.isfinite(st["C"]), axis=ax)
           & np.all(np.isfinite(st["E"]), axis=ax))
    out = [("finite", fin, "NaN or inf entries")]
    for name, k in (("M sym", "M"), ("U sym", "U"), ("W sym", "W")):
        X = st[k]
        out.append((name, np.all(X == np.swapaxes(X, -1, -2), axis=ax),
                    "not exactly symmetric"))
    for name, k in (("U>=0", "U"), ("W>=0", "W")):
        X = st[k]
        lo = X.min(axis=ax) if X.shape[-1] else np.zeros(len(X))
        out.append((name, lo >= 0, [f"smallest entry {v:.3e}" for v in lo]))
    m = st["m"]
    out.append(("m", (m > 0) if lifted else (m == 0.0),
                [f"m = {v!r} ({'lifted' if lifted else 'reduced'})"
                 for v in m]))
    if not lifted:
        aff = st["E"][:, :, N] != 0.0                     # (B, b)
        touch = aff[:, :, None] | aff[:, None, :]
        bad = (np.any((st["U"] != 0) & touch, axis=ax)
               | np.any((st["W"] != 0) & touch, axis=ax))
        out.append(("affine rows", ~bad, "multipliers on rows with an "
                    "affine part of a reduced pair"))
    return out


def _lmi_data(st, lifted, N, lam_p):
    """Stacked Mbar, A, C, E, lamv of a group."""
    B = len(lam_p)
    if lifted:
        D = N + 1
        Mb = np.zeros((B, D, D))
        Mb[:, :N, :N] = st["M"]
        Mb[:, N, N] = st["m"]
        A = np.zeros((B, D, D))
        A[:, :N, :N] = st["A"]
        C = np.zeros((B, st["C"].shape[1], D))
        C[:, :, :N] = st["C"]
        E = st["E"]
        lamv = np.zeros((B, D))
        lamv[:, :N] = lam_p[:, None]
    else:
        Mb, A, C = st["M"], st["A"], st["C"]
        E = np.ascontiguousarray(st["E"][:, :, :N])
        lamv = np.repeat(lam_p[:, None], N, axis=1)
    return Mb, A, C, E, lamv


def _lower_and_margin(ok, mu, delta, keep, zero_any, tb, Mb, strict):
    """Proven lower bounds (in the coordinates after T) from a proof of
    lambda_min(Delta X Delta) > mu on the kept rows."""
    # lambda_min(Tb X Tb) >= mu / max_i (delta_i / tb_i)^2 on the kept rows
    ratio = np.where(keep, (delta / tb) ** 2, 0.0)
    mx = np.max(ratio, axis=-1)
    mx = np.where(mx > 0, mx, 1.0)
    lower = np.where(ok, np.maximum(_dn(mu / mx), 0.0), np.nan)
    Mbs = Mb * tb[:, :, None] * tb[:, None, :]
    sc = np.maximum(np.sqrt(np.sum(Mbs * Mbs, axis=(-2, -1))),
                    np.min(tb, axis=-1) ** 2)
    return lower, lower / sc


def _prove_group(Xh, R, zero, strict, tb, Mb, bounds):
    """Decision at mu = 0, then (bounds) one attempt at a positive mu."""
    keep = np.ones(zero.shape, bool) if strict else ~zero
    ok, s, delta, c, r = _psd_batch(Xh, R, keep)
    mu = np.zeros(len(ok))
    if bounds and np.any(ok):
        As, _, _, _ = _scaled(Xh, R, keep)
        with np.errstate(all="ignore"):
            est = np.linalg.eigvalsh(np.where(np.isfinite(As), As, 0.0))[:, 0]
        cand = np.where(ok, 0.5 * (est - c - r), 0.0)
        cand = np.where(np.isfinite(cand) & (cand > 0), cand, 0.0)
        try_ = cand > 0
        if np.any(try_):
            ok2, _, _, _, _ = _psd_batch(Xh[try_], R[try_], keep[try_],
                                         cand[try_])
            mu[np.flatnonzero(try_)[ok2]] = cand[try_][ok2]
    lower, margin = _lower_and_margin(ok, mu, delta, keep,
                                      np.any(~keep, axis=-1), tb, Mb, strict)
    return ok, s, lower, margin, np.sum(~keep, axis=-1)


def prove_certificate(cert, raise_on_failure=True, bounds=True):
    """Prove a certificate's LMIs in floating point (see the module
    docstring for the theorem): `Certificate.prove`.

    Parameters
    ----------
    cert : Certificate
    raise_on_failure : bool
        Raise `CertificateError` naming the pair and the LMI when
        something is not proven.
    bounds : bool
        Also try to prove a positive lower bound of each lambda_min (one
        more Cholesky per LMI); else the rows say only "proven >= 0"
        (lower 0.0).

    Returns
    -------
    ProofReport

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> from ctrl_pwa.certification.proof import prove_certificate
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> prove_certificate(certify([J], lam=1.0)).ok
    True
    """
    t0 = time.perf_counter()
    # thousands of small rows would trigger full garbage collections that
    # walk every joint system of the certificate: measured 0.4 s of 2.8 s
    enabled = gc.isenabled()
    gc.disable()
    try:
        # IEEE overflow / invalid only make a test fail (inf, NaN are
        # checked); no decision reads a floating-point flag
        with np.errstate(all="ignore"):
            return _prove(cert, raise_on_failure, bounds, t0)
    finally:
        if enabled:
            gc.enable()


def _prove(cert, raise_on_failure, bounds, t0):
    rows, lam_ok, pairs = _global_checks(cert)
    if not all(r.ok for r in rows):
        return _finish(rows, t0, raise_on_failure)
    rows.extend(_pair_rows(cert, pairs, _reference(cert, pairs), bounds))
    return _finish(rows, t0, raise_on_failure)


def _reference(cert, pairs):
    """(lifted, data) of the first well-formed pair, whose M (and m) every
    pair of a common certificate must equal bit for bit; None when the
    structure is not common or no pair is well-formed."""
    if cert.structure != "common":
        return None
    cache = {}
    for p in pairs:
        key, d = _collect(cert, p, cache)
        if key is not None:
            return key[0], d
    return None


@dataclass(eq=False)
class ProofPart:
    """The data of some pairs of a certificate, enough to prove their
    LMIs (`prove_part`) in another process: one chunk of the proof that
    ``certify(client=...)`` hands to a Dask worker (an extension beyond
    the paper; docs/scale.md).  Made by `proof_parts`.

    Attributes
    ----------
    pairs : list
        The pairs of this part, in the certificate's order.
    joints, lifted, M, m, U, W : dict
        The certificate's entries of these pairs.
    lam, pair_lam, balance, structure
        The certificate's (``pair_lam`` restricted to these pairs).
    ref : tuple or None
        The reference pair's (lifted, data) of a common certificate.
    """

    pairs: list
    joints: dict
    lifted: dict
    M: dict
    m: dict
    U: dict
    W: dict
    lam: object
    pair_lam: object
    balance: object
    structure: str
    ref: object


def proof_parts(cert, chunks):
    """Cut the proof of ``cert`` (`prove_certificate`) into parts: the
    rows of the global checks, and one `ProofPart` per (start, stop) of
    ``chunks`` over ``cert.pairs`` (None when a global check fails: then
    the rows are the whole report).  ``global rows + [prove_part(q) for
    q in parts]`` concatenated is the report of `prove_certificate`, row
    for row (an extension beyond the paper: the proof of paper eqs.
    (14), (15) in pieces, for ``certify(client=...)``).

    Parameters
    ----------
    cert : Certificate
    chunks : list of (int, int)
        Contiguous ranges of pair indices covering ``cert.pairs``.

    Returns
    -------
    (list of ProofRow, list of ProofPart or None)

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> from ctrl_pwa.certification.proof import (proof_parts, prove_part,
    ...                                           prove_certificate)
    >>> J = [JointSystem((i, 0), 1, 1, np.diag([-2.0 - i, -1.0]),
    ...                  [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                  np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
    ...      for i in range(3)]
    >>> cert = certify(J, lam=1.0)
    >>> rows, parts = proof_parts(cert, [(0, 2), (2, 3)])
    >>> rows += [r for q in parts for r in prove_part(q)]
    >>> whole = prove_certificate(cert).rows
    >>> [repr(r) for r in rows] == [repr(r) for r in whole]
    True
    """
    rows, _, pairs = _global_checks(cert)
    if not all(r.ok for r in rows):
        return rows, None
    ref = _reference(cert, pairs)
    parts = []
    for a, b in chunks:
        ps = pairs[a:b]

        def pick(d, ps=ps):
            try:
                return {p: d[p] for p in ps if p in d}
            except TypeError:            # malformed: _collect reports it
                return {}
        pl = cert.pair_lam
        parts.append(ProofPart(
            pairs=ps, joints=pick(cert.joints), lifted=pick(cert.lifted),
            M=pick(cert.M), m=pick(cert.m), U=pick(cert.U), W=pick(cert.W),
            lam=cert.lam, pair_lam=None if pl is None else pick(pl),
            balance=cert.balance, structure=cert.structure, ref=ref))
    return rows, parts


def prove_part(part, bounds=True):
    """The proof rows of one `ProofPart` (see `proof_parts`; an extension
    beyond the paper): the same rows, in the same order, as those pairs
    get in `prove_certificate`.

    Parameters
    ----------
    part : ProofPart
    bounds : bool
        As in `prove_certificate`.

    Returns
    -------
    list of ProofRow

    Examples
    --------
    See `proof_parts`.
    """
    with np.errstate(all="ignore"):
        return _pair_rows(part, part.pairs, part.ref, bounds)


def proof_report(rows, t0, raise_on_failure=True):
    """The `ProofReport` of ``rows`` (raising `CertificateError` naming
    the first failing pair and LMI with ``raise_on_failure``), as
    `prove_certificate` makes it; for a proof assembled from
    `proof_parts` (an extension beyond the paper).

    Parameters
    ----------
    rows : list of ProofRow
    t0 : float
        ``time.perf_counter()`` when the proof started (for
        ``ProofReport.seconds``).
    raise_on_failure : bool

    Returns
    -------
    ProofReport

    Examples
    --------
    >>> from ctrl_pwa.certification.proof import proof_report, ProofRow
    >>> proof_report([ProofRow(None, "lam", True, 0.0, 0.0, 0.0, 0, "")],
    ...              0.0).ok
    True
    """
    return _finish(list(rows), t0, raise_on_failure)


def _pair_rows(cert, pairs, ref, bounds):
    """The rows of ``pairs`` (every row after the global checks), in pair
    order; ``cert`` is a `Certificate` or a `ProofPart`."""
    T = None if cert.balance is None else np.asarray(cert.balance, float)
    cache, groups, prow = {}, {}, {}
    for p in pairs:
        key, d = _collect(cert, p, cache)
        if key is None:
            prow[p] = [d]
        else:
            groups.setdefault(key, []).append((p, d))
    common = cert.structure == "common"
    for (lifted, N, kC, b), items in groups.items():
        ps = [it[0] for it in items]
        st = {k: np.stack([it[1][k] for it in items])
              for k in ("M", "U", "W", "A", "C", "E")}
        st["m"] = np.array([it[1]["m"] for it in items])
        lam_p = np.array([float(cert.lam) if cert.pair_lam is None
                          else float(cert.pair_lam[p]) for p in ps])
        checks = _exact_checks(st, lifted, N)
        if common and ref is not None:
            rl, rd = ref
            if rd["M"].shape == (N, N) and rl == lifted:
                same = np.array([it[1]["Mid"] == rd["Mid"] for it in items])
                same |= np.all(st["M"] == rd["M"], axis=(-2, -1))
                if lifted:
                    same &= st["m"] == rd["m"]
            else:
                same = np.zeros(len(ps), bool)
            checks.append(("common", same,
                           "M (or m) differs from the first pair's"))
        exact_ok = np.ones(len(ps), bool)
        for _, okv, _ in checks:
            exact_ok &= okv
        for k, p in enumerate(ps):
            if exact_ok[k]:
                prow[p] = [_row(p, "exact", True)]
            else:
                prow[p] = [_row(p, name, False,
                                det if isinstance(det, str) else det[k])
                           for name, okv, det in checks if not okv[k]]
        if not np.any(exact_ok):
            continue
        sel = np.flatnonzero(exact_ok)
        st = {k: v[sel] for k, v in st.items()}
        ps = [ps[k] for k in sel]
        Mb, A, C, E, lamv = _lmi_data(st, lifted, N, lam_p[sel])
        D = Mb.shape[-1]
        t1 = np.ones(D) if T is None else np.append(T, 1.0)[:D]
        tb = np.broadcast_to(t1, (len(ps), D))
        with np.errstate(over="ignore", invalid="ignore", under="ignore"):
            X1, R1, z1 = _form_L1(Mb, C)
            res = {"L1": _prove_group(X1, R1, z1, False, tb, Mb, bounds)}
            del X1, R1
            X2, R2 = _form_L2(Mb, E, st["U"])
            res["L2"] = _prove_group(X2, R2, np.zeros(z1.shape, bool),
                                     True, tb, Mb, bounds)
            del X2, R2
            X3, R3, z3 = _form_L3(Mb, A, E, st["W"], lamv)
            res["L3"] = _prove_group(X3, R3, z3, False, tb, Mb, bounds)
        fail = ("the Cholesky test of the shifted matrix failed: not proven "
                "(lambda_min may be negative or within the rounding bound "
                "of 0)")
        for lmi in _PROOF_LMIS:
            ok, sh, lower, margin, removed = res[lmi]
            for k, p in enumerate(ps):
                prow[p].append(ProofRow(
                    p, lmi, bool(ok[k]), float(lower[k]), float(margin[k]),
                    float(sh[k]), int(removed[k]), "" if ok[k] else fail))
    rows = []
    for p in pairs:
        rows.extend(prow.get(p, ()))
    return rows


def _finish(rows, t0, raise_on_failure):
    report = ProofReport(tuple(rows), time.perf_counter() - t0)
    if raise_on_failure and not report.ok:
        bad = report.failures[0]
        raise CertificateError(
            f"certificate not proven: pair {bad.pair}, {bad.lmi}: "
            f"{bad.detail}. Repair it (ctrl_pwa.certification.proof.repair_certificate) "
            "or certify with a larger margin.", pair=bad.pair)
    return report


# ---------------------------------------------------------------------------
# gains and precision, rounded up
# ---------------------------------------------------------------------------
def proven_gains(cert):
    """Proven upper bounds of the gains (g1, g2, g3) = (||Mbar^1/2 B2bar||,
    ||Mbar^1/2 C_c_bar||, ||Mbar^1/2 B1bar||) of D9 for every pair: each
    g^2 = lambda_max(B' M B) < t with t I - B' M B > 0 proven by the
    Cholesky test of `ctrl_pwa.certification.proof`.  Valid as gains only once
    (L1) is proven (M >= 0), see `proven_precision`.

    Parameters
    ----------
    cert : Certificate

    Returns
    -------
    dict
        pair -> (g1, g2, g3), floats, each >= the exact gain.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.proof import proven_gains
    >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [2.0]], [[1.0, 0.0]],
    ...                 np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
    ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False},
    ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
    >>> g = proven_gains(c)[(0, 0)]
    >>> all(2.0 <= v <= 2.0 * (1 + 1e-9) for v in g)
    True
    """
    with np.errstate(all="ignore"):
        return _proven_gains(cert)[0]


def proven_norms(cert, mats):
    """Proven upper bounds of ||M_p^1/2 B|| (spectral norm) for the
    matrices ``mats``: key -> (pair, B) with B of N rows (the last row of
    Bbar is zero, so ||Mbar^1/2 Bbar|| = ||M^1/2 B||).  Each g^2 =
    lambda_max(B' M B) < t with t I - B' M B > 0 proven by the Cholesky
    test of this module (t from a float estimate, inflated by 2^-40 ...
    1 relative until the proof passes).  Valid as norms only once (L1) is
    proven (M >= 0): `Certificate.gains` proves the certificate first.
    The gains of D9 (proof of Theorem 1); the proof is an extension beyond
    the paper (issue 19).

    Parameters
    ----------
    cert : Certificate
    mats : dict
        key -> (pair, B).

    Returns
    -------
    dict
        key -> float, >= the exact norm (0.0 for a zero B).

    Raises
    ------
    CertificateError
        When a norm cannot be bounded (names the pair).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.certification.proof import proven_norms
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
    ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False}, "common",
    ...                 "cvxopt", "optimal", 0.0, {(0, 0): None})
    >>> g = proven_norms(c, {"a": ((0, 0), np.array([[1.0], [0.0]]))})
    >>> bool(2.0 <= g["a"] <= 2.0 * (1 + 1e-9))
    True
    """
    out = {}
    jobs = {}
    cache = {}
    for key, (p, B) in mats.items():
        Mraw = cert.M[p]
        if id(Mraw) not in cache:
            cache[id(Mraw)] = np.array(Mraw, dtype=float)
        M = cache[id(Mraw)]
        B = np.asarray(B, dtype=float)
        if B.size and np.any(B != 0):
            jobs.setdefault((M.shape[0], B.shape[1]), []).append(
                (key, p, M, B))
        else:
            out[key] = 0.0
    with np.errstate(all="ignore"):
        for items in jobs.values():
            Ms = np.stack([it[2] for it in items])
            Bs = np.stack([it[3] for it in items])
            G = np.matmul(np.matmul(np.swapaxes(Bs, -1, -2), Ms), Bs)
            G = 0.5 * (G + np.swapaxes(G, -1, -2))
            est = np.linalg.eigvalsh(G)[:, -1]
            scale = np.max(np.abs(np.diagonal(G, axis1=-2, axis2=-1)),
                           axis=-1)
            t_final = np.full(len(items), np.nan)
            todo = np.ones(len(items), bool)
            for f in _GAIN_LADDER:
                if not np.any(todo):
                    break
                t = _up(np.maximum(est, 0.0) * (1.0 + f) + f * scale
                        + 1e-300)
                X, R = _form_gain(Ms[todo], Bs[todo], t[todo])
                ok, _, _, _, _ = _psd_batch(X, R, np.ones(X.shape[:2], bool))
                idx = np.flatnonzero(todo)
                t_final[idx[ok]] = t[todo][ok]
                todo[idx[ok]] = False
            for i, (key, p, _, _) in enumerate(items):
                if not np.isfinite(t_final[i]):
                    raise CertificateError(
                        f"pair {p}: the gain {key!r} (lambda_max(B'MB)) "
                        "could not be bounded by a proof; certify again.",
                        pair=p)
                out[key] = _sup(math.sqrt(float(t_final[i])))
    return out


def gain_matrices(cert):
    """The matrices whose ||Mbar^1/2 B|| are the gains of D9, keyed
    (pair, k) -> (pair, B): k = 0, 1, 2 for B2, C_c, B1 (g1, g2, g3) and
    k = 3 for the remainder channel C_perp of a structured disturbance
    where the pair has one (the one list of what a gain is, for
    `proven_norms`; used by `Certificate.gains` and `proven_gains`)."""
    mats = {}
    for p in cert.pairs:
        J = cert.joints[p]
        mats[(p, 0)] = (p, J.B2)
        mats[(p, 1)] = (p, J.C_c)
        mats[(p, 2)] = (p, J.B1)
        if float(getattr(J, "c_perp", 0.0) or 0.0) > 0:
            mats[(p, 3)] = (p, J.C_perp)
    return mats


def _proven_gains(cert):
    """Proven (g1, g2, g3) per pair, and the proven gain ||Mbar^1/2 C_perp||
    of a structured disturbance's remainder channel per pair (0 where the
    pair has none), as two dicts."""
    g = proven_norms(cert, gain_matrices(cert))
    return ({p: tuple(g.get((p, k), 0.0) for k in range(3))
             for p in cert.pairs},
            {p: g.get((p, 3), 0.0) for p in cert.pairs})


def proven_precision(cert, S0=0.0, ubar_sup=None, x2_sup=None, report=None):
    """A rigorous upper bound of the corrected precision of D9,
    max(S0, sqrt(m) + 2 dbar / lambda), for a PROVEN certificate:
    the LMIs are proven first (`prove_certificate`, raising
    `CertificateError` if not), every gain is bounded by `proven_gains`,
    and every operation of the formula is rounded up
    (`math.nextafter` after each correctly rounded operation).

    Parameters
    ----------
    cert : Certificate
    S0 : float
        S at the initial state (0 for the a-priori bound).
    ubar_sup, x2_sup : float, optional
        Bounds on sup ||u~_2|| and sup ||x_2|` (default: the certify
        weights); finite and >= 0.
    report : ProofReport, optional
        A proof of ``cert`` already made (skips proving again).

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> from ctrl_pwa.certification.proof import proven_precision
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> p = proven_precision(cert)
    >>> bool(cert.precision() <= p <= cert.precision() * (1 + 1e-9))
    True
    """
    rep = report if report is not None else prove_certificate(cert)
    if not rep.ok:
        raise CertificateError("proven_precision needs a proven certificate; "
                               f"{rep.worst[0]}, {rep.worst[1]} is not "
                               "proven.", pair=rep.worst[0])
    u = cert.ubar_sup if ubar_sup is None else ubar_sup
    x = cert.x2_sup if x2_sup is None else x2_sup
    vals = []
    for name, v in (("S0", S0), ("ubar_sup", u), ("x2_sup", x)):
        try:
            v = float(v)
        except (TypeError, ValueError):
            v = float("nan")
        if not (math.isfinite(v) and v >= 0):
            raise CertificateError(f"proven_precision: {name} must be finite "
                                   f"and >= 0, got {v!r}.")
        vals.append(v)
    S0, u, x = vals
    with np.errstate(all="ignore"):
        gains, g_perp = _proven_gains(cert)
    dbar = 0.0
    for p in cert.pairs:
        g1, g2, g3 = gains[p]
        cb = float(cert.joints[p].c_bound)
        if not (math.isfinite(cb) and cb >= 0):
            raise CertificateError(f"pair {p}: c_bound {cb!r} is not finite "
                                   "and >= 0.", pair=p)
        # a structured disturbance's remainder channel adds its own term
        # (triangle inequality, docs/theory/structured.md)
        cperp = float(getattr(cert.joints[p], "c_perp", 0.0) or 0.0)
        dist = _sup(g2 * cb)
        if cperp > 0:
            dist = _sup(dist + _sup(g_perp[p] * cperp))
        d = _sup(_sup(_sup(g1 * u) + dist) + _sup(g3 * x))
        dbar = max(dbar, d)
    m_max = max([float(v) for v in cert.m.values()] + [0.0])
    lam = float(cert.lam)
    val = _sup(_sup(math.sqrt(m_max)) + _sup(_sup(2.0 * dbar) / lam))
    return max(S0, val)


# ---------------------------------------------------------------------------
# repair
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class RepairInfo:
    """What `repair_certificate` did (an extension beyond the paper: the
    LMIs of paper eqs. (14), (15) made provable by a small scaling).

    Attributes
    ----------
    eps, eta : float
        M, m, W scaled by (1 + eps), lambda by (1 - eta); 0 when the raw
        certificate was proven.
    growth_limit : float
        sqrt(1 + eps) / (1 - eta), the largest possible growth of the
        precision.
    precision_before, precision_after : float
        The float `Certificate.precision_estimate` before and after.
    tried : int
        How many rungs of the ladder were tried.
    report : ProofReport
        The proof of the returned certificate.

    Examples
    --------
    >>> from ctrl_pwa.certification.proof import RepairInfo
    >>> RepairInfo(0.0, 0.0, 1.0, 1.0, 1.0, 0, None).growth_limit
    1.0
    """

    eps: float
    eta: float
    growth_limit: float
    precision_before: float
    precision_after: float
    tried: int
    report: object


def _repaired(cert, eps, eta):
    Ms, Us, Ws, ms = {}, {}, {}, {}
    cache = {}
    for p in cert.pairs:
        J = cert.joints[p]
        N = J.N
        key = id(cert.M[p])
        if key not in cache:
            M = np.array(cert.M[p], dtype=float)
            cache[key] = (1.0 + eps) * (0.5 * (M + M.T))
        Ms[p] = cache[key]
        ms[p] = (1.0 + eps) * float(cert.m[p])
        U = np.array(cert.U[p], dtype=float)
        W = np.array(cert.W[p], dtype=float)
        U = np.clip(0.5 * (U + U.T), 0.0, None)
        W = np.clip(0.5 * (W + W.T), 0.0, None)
        g = np.asarray(J.Ebar, float)[:, N]
        aff = g != 0
        if not cert.lifted[p]:
            U[aff, :] = 0.0
            U[:, aff] = 0.0
            W[aff, :] = 0.0
            W[:, aff] = 0.0
        elif np.any(aff) and not (np.any(g > 0) and np.any(g < 0)):
            # same-sign affine rows: (L3)'s last diagonal -f'Wf <= 0
            # forces W to vanish there (docs/scale.md)
            W[aff, :] = 0.0
            W[:, aff] = 0.0
        Us[p] = U
        Ws[p] = (1.0 + eps) * W
    lam = (1.0 - eta) * float(cert.lam)
    pl = None if cert.pair_lam is None else {
        p: (1.0 - eta) * float(v) for p, v in cert.pair_lam.items()}
    if pl is not None:
        lam = min(lam, min(pl.values()))
    new = dataclasses.replace(cert, M=Ms, m=ms, U=Us, W=Ws, lam=lam,
                              pair_lam=pl,
                              status=f"{cert.status}; repaired "
                                     f"(eps={eps:g}, eta={eta:g})")
    try:
        new = dataclasses.replace(new, bound=new.precision_estimate())
    except Exception:                      # noqa: BLE001 - informative only
        pass
    return new


def repair_certificate(cert, ladder=REPAIR_LADDER, return_info=False,
                       prove=None):
    """A certificate that is proven: ``cert`` itself when its raw proof
    passes, else a NEW one with M, m, W scaled by (1 + eps), U and W
    symmetrised and clipped at 0, W (and U on reduced pairs) zeroed on the
    affine rows the LMIs require (reduced pairs; lifted cells whose affine
    rows have one sign) and lambda (and every lambda_p) scaled by
    (1 - eta), for the first (eps, eta) of ``ladder`` that proves (an
    extension beyond the paper, issue 19).

    Why it works: (L1) and (L2) gain eps Mbar; (L3) becomes (1 + eps)
    times itself plus (1 + eps) eta lambar Mbar, a margin on the state
    block; the precision grows by at most sqrt(1 + eps) / (1 - eta).

    Parameters
    ----------
    cert : Certificate
    ladder : sequence of (eps, eta)
        Default `REPAIR_LADDER`, 1e-12 ... 1e-6.
    return_info : bool
        Also return a `RepairInfo`.
    prove : callable, optional
        ``prove(cert) -> ProofReport``, the proof of each candidate;
        default ``prove_certificate(cert, raise_on_failure=False,
        bounds=False)``.  ``certify(client=...)`` passes the same proof
        run in parts on a Dask cluster (`proof_parts`), row for row the
        same report.

    Returns
    -------
    Certificate or (Certificate, RepairInfo)

    Raises
    ------
    CertificateError
        When no rung proves; names the pair and the LMI.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> from ctrl_pwa.certification.proof import repair_certificate
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert, info = repair_certificate(certify([J], lam=1.0),
    ...                                 return_info=True)
    >>> info.eps, info.growth_limit
    (0.0, 1.0)
    """
    if prove is None:
        # Certificate.prove caches a passed proof in the (immutable)
        # certificate; a client's proof (cluster_proof) is not cached, so
        # the first bound proves once more in process
        def prove(c):
            return c.prove(raise_on_failure=False, bounds=False)
    rep = prove(cert)
    try:
        before = float(cert.precision_estimate())
    except Exception:                      # noqa: BLE001 - informative only
        before = float("nan")
    if rep.ok:
        info = RepairInfo(0.0, 0.0, 1.0, before, before, 0, rep)
        return (cert, info) if return_info else cert
    last = rep
    for k, (eps, eta) in enumerate(ladder, start=1):
        new = _repaired(cert, float(eps), float(eta))
        last = prove(new)
        if last.ok:
            info = RepairInfo(float(eps), float(eta),
                              _sup(math.sqrt(1.0 + eps) / (1.0 - eta)),
                              before, float(new.bound), k, last)
            return (new, info) if return_info else new
    bad = last.failures[0]
    raise CertificateError(
        f"certificate not proven and not repairable: pair {bad.pair}, "
        f"{bad.lmi} still fails after scaling M, m, W by 1 + {ladder[-1][0]:g}"
        f" and lambda by 1 - {ladder[-1][1]:g} ({bad.detail}); certify again "
        "with a larger margin or a smaller lam.", pair=bad.pair)
