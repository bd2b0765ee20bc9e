"""The gains and the precision of a certificate (D9), as proven upper
bounds (issue 19): methods of `Certificate`, defined here and bound to the
class in `ctrl_pwa.certification.certificate` (they take the certificate
as ``self``; the class documents them).  Trusted: part of the kernel.
"""

import math

import numpy as np

from ..errors import CertificateError, ModelError, warn_deprecated
from . import proof_bounds
from .certificate_lmis import norm2
from .proof_bounds import gain_matrices, proven_norms
from .proof_rounding import next_up

__all__ = []


def factors(cert):
    """``cert.factor(p)`` of every certified pair, as a dict: formed
    once per distinct M (equal bytes give the same factor, and with
    ``structure="common"`` all pairs share one M), not once per pair;
    each is the array `Certificate.factor` returns, bit for bit."""
    out, seen = {}, {}
    for p in cert.pairs:
        key = np.asarray(cert.M[p], dtype=float).tobytes()
        if key not in seen:
            seen[key] = cert.factor(p)
        out[p] = seen[key]
    return out


def _nonneg_real(name, value):
    """A bound's argument as a float, finite and >= 0 (else ModelError)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, (bool, np.bool_)) or not (math.isfinite(v)
                                                   and v >= 0):
        raise ModelError(f"{name} must be a finite real number >= 0, got "
                         f"{value!r}.")
    return v


def _bound_of(pair, name, value):
    """A joint system's disturbance bound, finite and >= 0."""
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise CertificateError(f"pair {pair}: the joint system's {name} is "
                               f"{v!r}, not finite and >= 0; rebuild the "
                               "joint system with a finite disturbance "
                               "bound.", pair=pair)
    return v


def _plan_blocks(J):
    """[B_iR - PG; 0], [Delta; 0], [0; G_j] of `Certificate.plan_gains`,
    or None when the pair has no u2_sup form."""
    L = (getattr(J, "meta", None) or {}).get("L")
    if L is None:
        return None
    n, m = int(J.n), int(J.m)
    B1 = np.asarray(J.B1, float)
    B2 = np.asarray(J.B2, float)
    Dm, G = B2[:n], B2[n:]
    Delta = np.asarray(J.Delta, float)
    L = np.asarray(L, float)
    if L.shape != (B2.shape[1], B1.shape[1]):
        return None
    expect = Dm @ L + Delta
    tol = 1e-12 * max(1.0, float(np.max(np.abs(expect), initial=0.0)))
    if np.any(B1[n:] != 0) or \
            float(np.max(np.abs(B1[:n] - expect), initial=0.0)) > tol:
        return None
    return (np.vstack([Dm, np.zeros((m, Dm.shape[1]))]),
            np.vstack([Delta, np.zeros((m, Delta.shape[1]))]),
            np.vstack([np.zeros((n, G.shape[1])), G]))


def require_proof(self):
    """The `ProofReport` of this certificate, proving it on first use
    and caching the proof (a certificate is immutable, so a proof once
    passed stays valid).  Every bound computed from a certificate
    (`gains`, `precision`, `d_bar`, the three bound kinds of D9) calls
    it first.  An extension beyond the paper (issue 19).

    Returns
    -------
    ProofReport

    Raises
    ------
    CertificateError
        When the stored numbers are not proven to satisfy paper eqs.
        (14), (15) / (25), (26): names the
        pair and the LMI.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [2.0]], [[1.0, 0.0]],
    ...                 np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
    >>> none = {(0, 0): np.zeros((0, 0))}
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([0.5, 1.0])},
    ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
    ...                 "common", "by hand", "", 0.0, {(0, 0): J})
    >>> try:                                   # M < C'C: (L1) fails
    ...     c.precision()
    ... except Exception as err:
    ...     print(type(err).__name__, err.pair)
    CertificateError (0, 0)
    """
    if self.proof_cache is None:
        self.prove(raise_on_failure=True, bounds=False)
    return self.proof_cache


def _norm_table(self, kind):
    """Proven ||Mbar^1/2 B|| for every pair, cached: kind "gains" ->
    pair -> (g1, g2, g3, g_perp); kind "plan" -> pair -> (h_u, h_x,
    h_G) or None."""
    table = self.norm_cache.get(kind)
    if table is not None:
        return table
    self.require_proof()
    mats = {}
    if kind == "gains":
        g = proven_norms(self, gain_matrices(self))
        table = {p: tuple(g.get((p, k), 0.0) for k in range(4))
                 for p in self.pairs}
    else:
        have = {}
        for p in self.pairs:
            blocks = _plan_blocks(self.joints[p])
            have[p] = blocks is not None
            if blocks is not None:
                for k, B in enumerate(blocks):
                    mats[(p, k)] = (p, B)
        h = proven_norms(self, mats)
        table = {p: (tuple(h[(p, k)] for k in range(3)) if have[p]
                     else None) for p in self.pairs}
    self.norm_cache[kind] = table
    return table


def gains(self, pair):
    """(g1, g2, g3) = (||Mbar^½ B2bar||, ||Mbar^½ C_c_bar||,
    ||Mbar^½ B1bar||), spectral norms (D9; the paper's gamma_1..3
    times lambda/2, proof of Theorem 1), as PROVEN upper bounds: the
    certificate is proven first (`require_proof`) and each g^2 is
    bounded by a Cholesky proof (`ctrl_pwa.certification.proof_bounds.proven_norms`;
    the proof is an extension beyond the paper, issue 19).  They
    exceed the float norms by about 1e-12 relative.

    Parameters
    ----------
    pair : tuple (i, j)
        A certified pair (0-based mode indices).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [2.0]], [[1.0, 0.0]],
    ...                 np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
    >>> none = {(0, 0): np.zeros((0, 0))}
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
    ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
    ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
    >>> g = c.gains((0, 0))
    >>> all(2.0 <= v <= 2.0 * (1 + 1e-9) for v in g)
    True
    """
    pair = self.check_pair(pair)
    return _norm_table(self, "gains")[pair][:3]


def plan_gains(self, pair):
    """(h_u, h_x, h_G) = (||Mbar^½ [B_iR - PG; 0]||,
    ||Mbar^½ [Delta; 0]||, ||Mbar^½ [0; G_j]||) for the u2_sup form
    of the forcing bound, or None when the pair's joint system does
    not record the abstraction's L_j (``meta["L"]``) or its B'_1 is
    not [(B_iR - PG) L_j + Delta; 0] (an extension beyond the paper,
    docs/theory/bound_corrected.md, "Bounding the plan by sup ||u_2||").
    Proven upper bounds, like `gains`.

    With u_2 = L_j x_2 + u~_2, D2 gives B'_1 x_2 + B'_2 u~_2 =
    [(B_iR - PG) u_2 + Delta x_2; G_j u~_2], so by the triangle
    inequality ||Mbar^½ (B'_1 x_2 + B'_2 u~_2)|| <= h_u ||u_2|| +
    h_x ||x_2|| + h_G ||u~_2||.

    Parameters
    ----------
    pair : tuple (i, j)
        A certified pair (0-based mode indices).
    """
    pair = self.check_pair(pair)
    if _plan_blocks(self.joints[pair]) is None:
        return None
    return _norm_table(self, "plan")[pair]


def disturbance_term(self, pair):
    """sup ||Mbar^½ v_c|| over the admissible disturbances of the pair:
    g2 c_bound, plus ||Mbar^½ [I; 0]|| c_perp for a structured
    disturbance with a remainder (the joint system's
    ``disturbance_channels``; triangle inequality, extension beyond
    the paper, docs/theory/structured.md).  With C_c = [I; 0] it is
    the g2 c_bar of D9.  A proven upper bound, rounded up.

    Parameters
    ----------
    pair : tuple (i, j)
        A certified pair (0-based mode indices).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> J = JointSystem((0, 0), 2, 1, -np.eye(3), np.zeros((3, 1)),
    ...                 np.zeros((3, 1)), [[1.0, 0, 0]],
    ...                 np.zeros((0, 4)), np.zeros((2, 1)), 0.5,
    ...                 D=np.array([[0.0], [1.0]]), c_perp=0.1)
    >>> none = {(0, 0): np.zeros((0, 0))}
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1, 1])},
    ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
    ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
    >>> round(c.disturbance_term((0, 0)), 12)       # 1*0.5 + 2*0.1
    0.7
    """
    pair = self.check_pair(pair)
    J = self.joints[pair]
    _, g2, _, gp = _norm_table(self, "gains")[pair]
    out = next_up(g2 * _bound_of(pair, "c_bound", J.c_bound))
    cperp = float(getattr(J, "c_perp", 0.0) or 0.0)
    if cperp > 0:
        out = next_up(out + next_up(gp * _bound_of(pair, "c_perp",
                                                   cperp)))
    return out


def m_max(self):
    """Largest m over the pairs (the m of the common structure)."""
    return max([float(v) for v in self.m.values()] + [0.0])


def d_bar(self, ubar_sup, x2_sup, *, pair=None, u2_sup=None):
    """dbar = max over pairs of g1 ubar_sup + g2 c_sup_p + g3 x2_sup
    (D9; the sup of the disturbance term in the proof of Theorem 1),
    with c_sup_p = ``J_p.c_bound`` (g2 c_sup_p is
    `disturbance_term`, which adds the remainder channel of a
    structured disturbance); only ``pair`` if given.  From the proven
    gains, every operation rounded up: an upper bound of the exact
    dbar of the stored numbers (issue 19).

    Parameters
    ----------
    ubar_sup : float
        Bound on sup ||u~_2|| (the plan).
    x2_sup : float
        Bound on sup ||x_2|| (the abstraction state).
    pair : tuple (i, j), optional
        Only this pair (default: the max over all pairs).
    u2_sup : float, optional
        Bound on sup ||u_2||, u_2 = L_j x_2 + u~_2 the abstraction's
        commanded input.  Where a pair has `plan_gains`, its term is
        the smaller of g1 ubar_sup + g3 x2_sup and
        h_G ubar_sup + h_x x2_sup + h_u u2_sup (both are bounds of the
        same forcing; an extension beyond the paper).  None: the
        first (D9).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> none = {(0, 0): np.zeros((0, 0))}
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.eye(2)},
    ...                 {(0, 0): 0.0}, none, none, {(0, 0): False},
    ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
    >>> d = c.d_bar(2.0, 1.0)                # 1*2 + 1*0.5 + 1*1
    >>> bool(3.5 <= d <= 3.5 * (1 + 1e-9))
    True
    """
    pairs = self.pairs if pair is None else [self.check_pair(pair)]
    u = _nonneg_real("ubar_sup", ubar_sup)
    x = _nonneg_real("x2_sup", x2_sup)
    u2 = None if u2_sup is None else _nonneg_real("u2_sup", u2_sup)
    gains = _norm_table(self, "gains")
    out = 0.0
    for p in pairs:
        g1, _, g3, _ = gains[p]
        dist = self.disturbance_term(p)
        term = next_up(next_up(next_up(g1 * u) + dist)
                       + next_up(g3 * x))
        h = None if u2 is None else self.plan_gains(p)
        if h is not None:
            hu, hx, hG = h
            alt = next_up(next_up(next_up(next_up(hG * u) + dist)
                                  + next_up(hx * x)) + next_up(hu * u2))
            term = min(term, alt)
        out = max(out, term)
    return out


def corrected_bound(self, S0=0.0, ubar_sup=None, x2_sup=None):
    """Deprecated alias of `precision` (a number; "bound" names a
    series over time, see `ctrl_pwa.certification.bounds.corrected_bound`): the
    corrected precision of D9.

    Parameters
    ----------
    S0, ubar_sup, x2_sup : float, optional
        As for `precision`.

    Examples
    --------
    >>> import warnings
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
    ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     value = cert.corrected_bound()
    >>> value == cert.precision(), w[0].category.__name__
    (True, 'DeprecationWarning')
    """
    warn_deprecated("Certificate.corrected_bound",
                    "Certificate.precision (same arguments, same number)")
    return self.precision(S0, ubar_sup, x2_sup)


def precision(self, S0=0.0, ubar_sup=None, x2_sup=None, u2_sup=None):
    """The corrected a-priori precision of D9 (replacing paper eq.
    (16) of Theorem 1),
    max(S0, sqrt(m) + 2 dbar / lam) (defaults: the certify weights),
    as a rigorous upper bound for the stored numbers: the certificate
    is proven first (`require_proof`, `CertificateError` naming the
    pair and the LMI if it is not), the gains are proven (`gains`)
    and every operation is rounded up (issue 19; an extension beyond
    the paper).  `precision_estimate` is the plain float formula.

    Parameters
    ----------
    S0 : float
        S at the initial state (0 for the a-priori bound).
    ubar_sup : float, optional
        Bound on sup ||u~_2||; default the certify weight.
    x2_sup : float, optional
        Bound on sup ||x_2||; default the certify weight.
    u2_sup : float, optional
        Bound on sup ||u_2|| = sup ||L_j x_2 + u~_2||, the
        abstraction's commanded input: each pair's plan term is then
        the smaller of its x2_sup form and its u2_sup form (`d_bar`,
        `plan_gains`; an extension beyond the paper).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
    ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> est = cert.precision_estimate()
    >>> bool(est <= cert.precision() <= est * (1 + 1e-9))
    True
    """
    u = self.ubar_sup if ubar_sup is None else ubar_sup
    x = self.x2_sup if x2_sup is None else x2_sup
    S0 = _nonneg_real("S0", S0)
    dbar = self.d_bar(u, x, u2_sup=u2_sup)
    val = next_up(next_up(math.sqrt(self.m_max))
                  + next_up(next_up(2.0 * dbar) / float(self.lam)))
    return max(S0, val)


def precision_estimate(self, S0=0.0, ubar_sup=None, x2_sup=None):
    """The corrected precision of D9, max(S0, sqrt(m) + 2 dbar / lam),
    evaluated in plain floating point from float gains, with no proof:
    the objective the lambda search compares before a candidate is
    proven, NOT a bound (use `precision`).  Paper eq. (16) as
    corrected by D9.

    Parameters
    ----------
    S0, ubar_sup, x2_sup : float, optional
        As for `precision`.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[1.0, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)},
    ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False}, "common",
    ...                 "cvxopt", "optimal", 0.0, {(0, 0): J})
    >>> c.precision_estimate(0.0, 1.0, 1.0)     # (1 + 0.5 + 1) * 2 / 2
    2.5
    """
    u = float(self.ubar_sup if ubar_sup is None else ubar_sup)
    x = float(self.x2_sup if x2_sup is None else x2_sup)
    Rs = factors(self)
    terms = []                   # per pair: (R, [(C, b), ...], B2, B1)
    for p in self.pairs:
        J = self.joints[p]
        terms.append((Rs[p], [(np.asarray(C, float), float(b)) for C, b in
                              (getattr(J, "disturbance_channels", None)
                               or [(J.C_c, J.c_bound)])],
                      np.asarray(J.B2, float), np.asarray(J.B1, float)))
    dbar = _dbar_stacked(terms, u, x)
    if dbar is None:            # shapes differ between pairs: pair by pair
        dbar = 0.0
        for R, chans, B2, B1 in terms:
            dist = 0.0
            for C, b in chans:
                dist += norm2(R @ C) * b
            dbar = max(dbar, norm2(R @ B2) * u + dist + norm2(R @ B1) * x)
    return max(float(S0), math.sqrt(self.m_max) + 2.0 * dbar / self.lam)


def _dbar_stacked(terms, u, x):
    """max over the pairs of ||R B2|| u + sum ||R C|| b + ||R B1|| x, the
    loop of `precision_estimate`, from stacks of the products (numpy's
    batched matmul and svd run the same BLAS/LAPACK call on each matrix,
    and the sums are formed in the loop's order: the same number); None
    when the pairs' shapes or channel counts differ."""
    def shapes(t):
        return (t[0].shape, tuple(C.shape for C, _ in t[1]), t[2].shape,
                t[3].shape)
    first = shapes(terms[0]) if terms else None
    if first is None or any(shapes(t) != first for t in terms) or \
            any(0 in s for s in (first[0], first[2], first[3])) or \
            any(0 in s for s in first[1]):
        return None
    R = np.array([t[0] for t in terms])

    def norms(X):
        return np.linalg.svd(R @ X, compute_uv=False).max(axis=1)
    dist = np.zeros(len(terms))
    for k in range(len(first[1])):
        C = np.array([t[1][k][0] for t in terms])
        b = np.array([t[1][k][1] for t in terms])
        dist = dist + norms(C) * b
    B2 = np.array([t[2] for t in terms])
    B1 = np.array([t[3] for t in terms])
    vals = norms(B2) * u + dist + norms(B1) * x
    vals = vals[~np.isnan(vals)]       # max(dbar, nan) keeps dbar
    return max(0.0, float(vals.max())) if vals.size else 0.0


def proven_precision(self, S0=0.0, ubar_sup=None, x2_sup=None):
    """A rigorous upper bound of the corrected precision of D9, by the
    proof module's own evaluation
    (`ctrl_pwa.certification.proof_bounds.proven_precision`; an extension
    beyond the paper): the same number as `precision` up to the last
    bits, kept as an independent second evaluation.

    Parameters
    ----------
    S0, ubar_sup, x2_sup : float, optional
        As for `precision`.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
    ...                 [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> est = cert.precision_estimate()
    >>> bool(est <= cert.proven_precision() <= est * (1 + 1e-9))
    True
    """
    return proof_bounds.proven_precision(self, S0, ubar_sup, x2_sup,
                            report=self.require_proof())
