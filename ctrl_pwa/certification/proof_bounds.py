"""The proven gains and precision of a certificate (an extension beyond
the paper, issue 19): upper bounds of the norms ||Mbar^1/2 B|| of D9 and
of the corrected precision, each proven by the Cholesky test of
`ctrl_pwa.certification.proof_psd`.  Trusted: part of the proof kernel.

Gains and precision
-------------------
Each gain g = ||Mbar^1/2 B|| of D9 (B = B2bar, C_c_bar, B1bar; their last
row is zero, so g = ||M^1/2 B||) satisfies g^2 = lambda_max(B' M B) < t
when t I - B' M B > 0 is proven by the same test (M >= 0 follows from
(L1)); t starts from a float estimate and is inflated until the proof
passes.  The precision sqrt(m) + 2 dbar / lambda (D9, `proven_precision`)
is then evaluated with every operation rounded up (`math.nextafter`).
"""

import math

import numpy as np

from ..errors import CertificateError
from .proof import prove_certificate
from .proof_psd import psd_batch
from .proof_rounding import (ETA, UNIT, gamma_bound, mirror_upper, ub_lin,
                             ub_matmul, ub_sum, up_bound, up_bound_inplace,
                             up_float)

__all__ = ["proven_gains", "proven_precision"]


#: Relative inflations of a gain's trial t (`proven_gains`).
_GAIN_LADDER = (2.0 ** -40, 2.0 ** -30, 2.0 ** -20, 2.0 ** -10, 1.0)


def _form_gain(M, Bm, t):
    """t I - B' M B with its bound (M symmetric, any sign); the same
    triple-product bound as `_triple` with inner dimension N."""
    N = M.shape[-1]
    Bt = np.swapaxes(Bm, -1, -2)
    G = np.matmul(np.matmul(Bt, M), Bm)
    aB = np.abs(Bm)
    T = ub_matmul(ub_matmul(np.swapaxes(aB, -1, -2), np.abs(M), N), aB, N)
    cs = ub_sum(aB, -2, N)
    eta_t = up_bound_inplace(cs * (2.0 * N * ETA) + N * ETA)[:, None, :]
    q = Bm.shape[-1]
    idx = np.arange(q)
    X = -G
    X[:, idx, idx] = t[:, None] - G[:, idx, idx]
    R = ub_lin([(gamma_bound(2 * N), T), (1.0, eta_t), (UNIT, np.abs(X))])
    return mirror_upper(X), mirror_upper(R)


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
    >>> from ctrl_pwa.certification.proof_bounds import proven_gains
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
    >>> from ctrl_pwa.certification.proof_bounds import proven_norms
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
                t = up_bound(np.maximum(est, 0.0) * (1.0 + f) + f * scale
                        + 1e-300)
                X, R = _form_gain(Ms[todo], Bs[todo], t[todo])
                ok, _, _, _, _ = psd_batch(X, R, np.ones(X.shape[:2], bool))
                idx = np.flatnonzero(todo)
                t_final[idx[ok]] = t[todo][ok]
                todo[idx[ok]] = False
            for i, (key, p, _, _) in enumerate(items):
                if not np.isfinite(t_final[i]):
                    raise CertificateError(
                        f"pair {p}: the gain {key!r} (lambda_max(B'MB)) "
                        "could not be bounded by a proof; certify again.",
                        pair=p)
                out[key] = up_float(math.sqrt(float(t_final[i])))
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


def proven_precision(cert, S0=0.0, ubar_sup=None, x2_sup=None, *,
                     report=None):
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
    >>> from ctrl_pwa.certification.proof_bounds import proven_precision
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
        dist = up_float(g2 * cb)
        if cperp > 0:
            dist = up_float(dist + up_float(g_perp[p] * cperp))
        d = up_float(up_float(up_float(g1 * u) + dist) + up_float(g3 * x))
        dbar = max(dbar, d)
    m_max = max([float(v) for v in cert.m.values()] + [0.0])
    lam = float(cert.lam)
    val = up_float(up_float(math.sqrt(m_max)) + up_float(up_float(2.0 * dbar) / lam))
    return max(S0, val)


def upper_storage(M, w, m=0.0):
    """An upper bound, computed in float64, of the exact
    S = sqrt(w' M w + m) for the float M (N x N) and w ((N,) or (N, T)):
    the simulation function of paper eqs. (12)/(23) with kappa = 1 at the
    stored numbers (an extension beyond the paper, issue 19: S(0) enters
    every bound, so it is rounded up like the gains).

    With z = fl(M w) and q = fl(sum_i w_i z_i) (any summation order),
    Higham's bounds give ``abs(z - M w) <= gamma_N abs(M) abs(w) + N eta``
    and ``abs(q - w' z) <= gamma_N abs(w)' abs(z) + N eta``, so
    ``abs(q - w' M w) <= gamma_{2N+1} abs(w)' abs(M) abs(w)
    + N eta (2 ||w||_1 + 1)``, with ``abs(w)' abs(M) abs(w)`` itself
    bounded from above (`ub_matmul`, `ub_sum`).  Then q + err + m and the
    square root are each rounded up once.

    Parameters
    ----------
    M : ndarray (N, N)
    w : ndarray (N,) or (N, T)
    m : float
        The lifted pair's m >= 0 (0 on a cone).

    Returns
    -------
    float or ndarray (T,)

    Examples
    --------
    >>> import math
    >>> import numpy as np
    >>> from ctrl_pwa.certification.proof_bounds import upper_storage
    >>> S = upper_storage(np.diag([4.0, 1.0]), np.array([1.0, 0.0]), 9.0)
    >>> math.sqrt(13.0) < S <= math.sqrt(13.0) * (1 + 1e-14)
    True
    """
    M = np.asarray(M, dtype=float)
    w = np.asarray(w, dtype=float)
    one = w.ndim == 1
    W = w[:, None] if one else w
    N = M.shape[0]
    z = M @ W
    q = np.sum(W * z, axis=0)
    aW = np.abs(W)
    b = ub_sum(up_bound(aW * ub_matmul(np.abs(M), aW, N)), 0, N)
    g = gamma_bound(2 * N + 1)
    w1 = ub_sum(aW, 0, N)
    err = ub_lin([(g, b), (up_float(N * ETA * 2.0), w1)], up_float(N * ETA))
    mm = max(float(m), 0.0)
    tot = ub_lin([(1.0, np.maximum(q, 0.0)), (1.0, err)], mm)
    S = up_bound_inplace(np.sqrt(tot))
    # a zero state: every product is exactly 0, so S = sqrt(m) exactly
    # (0 on a cone, not the underflow allowance's 1e-161)
    zero = ~np.any(W != 0.0, axis=0)
    if np.any(zero):
        S[zero] = 0.0 if mm == 0.0 else up_float(math.sqrt(mm))
    return float(S[0]) if one else S

