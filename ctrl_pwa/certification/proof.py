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

The kernel's modules (all trusted, all importing only numpy and
``ctrl_pwa.errors``; the ``forbidden`` contract of ``pyproject.toml``):

======================================= ==================================
module                                  role
======================================= ==================================
``proof`` (here)                        Step 1 and the proof of a
                                        certificate, in one piece or in
                                        parts (`proof_parts`, `prove_part`)
`ctrl_pwa.certification.proof_rounding` the directed rounding and the
                                        a-priori error bounds of Step 1
`ctrl_pwa.certification.proof_psd`      Step 2: Rump's Cholesky test,
                                        `prove_psd`
`ctrl_pwa.certification.proof_report`   `ProofRow`, `ProofReport`
`ctrl_pwa.certification.proof_bounds`   the proven gains and precision
`ctrl_pwa.certification.proof_repair`   `repair_certificate`
======================================= ==================================
"""

import gc
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import CertificateError
from .proof_psd import psd_batch, sluis_scaled
from .proof_report import PROOF_LMIS, ProofReport, ProofRow
from .proof_rounding import (ETA, UNIT, down_float, gamma_bound, mirror_upper,
                             nonzero_mask, ub_lin, ub_matmul, ub_sum,
                             up_bound_inplace, up_float)

__all__ = ["prove_certificate"]


def _form_L1(Mb, C):
    """Mbar - C'C with its bound; row structurally zero where Mbar's row
    and C's column vanish."""
    k = C.shape[-2]
    aC = np.abs(C)
    aCt = np.swapaxes(aC, -1, -2)
    X = Mb - np.matmul(np.swapaxes(C, -1, -2), C)
    P = ub_matmul(aCt, aC, k)
    # |fl(C'C) - C'C| <= gamma_k |C|'|C| + k eta; the subtraction u |X|
    R = ub_lin([(gamma_bound(k), P), (UNIT, np.abs(X))], k * ETA)
    zero = np.all(Mb == 0, axis=-1) & np.all(C == 0, axis=-2)
    return mirror_upper(X), mirror_upper(R), zero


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
    Q1 = ub_matmul(np.swapaxes(aE, -1, -2), W, b)   # >= |E|' W (exact)
    T = ub_matmul(Q1, aE, b)                         # >= |E|' W |E|
    cs = ub_sum(aE, -2, b)                       # (B, D)
    eta_t = up_bound_inplace(cs * (2.0 * b * ETA) + b * ETA)[:, None, :]
    nzE = nonzero_mask(E)
    cnt = np.matmul(np.matmul(np.swapaxes(nzE, -1, -2), nonzero_mask(W)), nzE)
    return H, T, eta_t, cnt


def _form_L2(Mb, E, U):
    b = E.shape[-2]
    H, T, eta_t, _ = _triple(E, U)
    X = Mb - H
    R = ub_lin([(gamma_bound(2 * b), T), (1.0, eta_t), (UNIT, np.abs(X))])
    return mirror_upper(X), mirror_upper(R)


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
    PS = ub_matmul(np.abs(At), np.abs(Mb), D)
    H, T, eta_t, cH = _triple(E, W)
    L = lamv[:, :, None] * Mb
    Z2 = Z1 + H
    Y = Z2 + L
    aY = np.abs(Z1)
    aY += np.abs(Z2)
    aY += np.abs(Y)
    aY += np.abs(L)
    R = ub_lin([(gamma_bound(D), PS), (gamma_bound(D), np.swapaxes(PS, -1, -2)),
              (gamma_bound(2 * b), T), (1.0, eta_t), (UNIT, aY)],
             up_float(2.0 * D * ETA + ETA))
    cS = np.matmul(nonzero_mask(At), nonzero_mask(Mb))
    zero = (np.all(cS == 0, axis=-1) & np.all(cS == 0, axis=-2)
            & np.all(cH == 0, axis=-1)
            & np.all((Mb == 0) | (lamv[:, :, None] == 0), axis=-1))
    np.negative(Y, out=Y)
    return mirror_upper(Y), mirror_upper(R), zero


def _row(pair, lmi, ok, detail=""):
    nan = float("nan")
    return ProofRow(pair, lmi, bool(ok), nan, nan, nan, 0, detail)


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
    lower = np.where(ok, np.maximum(down_float(mu / mx), 0.0), np.nan)
    Mbs = Mb * tb[:, :, None] * tb[:, None, :]
    sc = np.maximum(np.sqrt(np.sum(Mbs * Mbs, axis=(-2, -1))),
                    np.min(tb, axis=-1) ** 2)
    return lower, lower / sc


def _prove_group(Xh, R, zero, strict, tb, Mb, bounds):
    """Decision at mu = 0, then (bounds) one attempt at a positive mu."""
    keep = np.ones(zero.shape, bool) if strict else ~zero
    ok, s, delta, c, r = psd_batch(Xh, R, keep)
    mu = np.zeros(len(ok))
    if bounds and np.any(ok):
        As, _, _, _ = sluis_scaled(Xh, R, keep)
        with np.errstate(all="ignore"):
            est = np.linalg.eigvalsh(np.where(np.isfinite(As), As, 0.0))[:, 0]
        cand = np.where(ok, 0.5 * (est - c - r), 0.0)
        cand = np.where(np.isfinite(cand) & (cand > 0), cand, 0.0)
        try_ = cand > 0
        if np.any(try_):
            ok2, _, _, _, _ = psd_batch(Xh[try_], R[try_], keep[try_],
                                         cand[try_])
            mu[np.flatnonzero(try_)[ok2]] = cand[try_][ok2]
    lower, margin = _lower_and_margin(ok, mu, delta, keep,
                                      np.any(~keep, axis=-1), tb, Mb, strict)
    return ok, s, lower, margin, np.sum(~keep, axis=-1)


def prove_certificate(cert, *, raise_on_failure=True, bounds=True):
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
    >>> from ctrl_pwa.certification.proof import proof_report
    >>> from ctrl_pwa.certification.proof_report import ProofRow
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
        for lmi in PROOF_LMIS:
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
            f"{bad.detail}. Repair it (ctrl_pwa.certification.proof_repair.repair_certificate) "
            "or certify with a larger margin.", pair=bad.pair)
    return report
