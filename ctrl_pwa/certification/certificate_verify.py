"""The numpy check of a certificate's LMIs (`Certificate.verify`) and its
report types (`VerificationReport`, `LMICheck`).  Trusted: part of the
kernel of `ctrl_pwa.certification.certificate`.

The LMIs (paper eqs. (14), (15) for a linear abstraction,
Theorem 1, and paper eqs. (25), (26) for a PWA abstraction,
Theorem 2), in the form fixed by decisions D7 and D9 (see
``docs/decisions.md`` and the theory page, "The certificate: LMIs
(L1)-(L3)").  For every admissible pair p = (i, j) with joint system
`~ctrl_pwa.relation.joint.JointSystem` ``J_p`` and N = n + m:

    (L1)  Mbar - Cbar' Cbar                          >= 0
    (L2)  Mbar - Ebar' U_p Ebar                      >  0
    (L3)  Abar' Mbar + Mbar Abar + Ebar' W_p Ebar + lambar Mbar <= 0

with U_p, W_p symmetric and elementwise nonnegative, Mbar = blkdiag(M, m)
and lambar = blkdiag(lam I_N, 0).  On cone cells (the paper's I_0,
``J.is_cone``) the affine row and column are dropped (D7): the LMIs use M,
``Ebar[:, :N]``, ``C_prime`` and ``A_prime``.

Why the LMIs give a simulation function (stated here, proved in the docs):
for omega_bar in the cell, Ebar omega_bar >= 0 and U_p, W_p >= 0 give
omega_bar' Ebar' U_p Ebar omega_bar >= 0 (S-procedure), so (L1) gives
S(omega_bar) = sqrt(omega_bar' Mbar omega_bar) >= ||C' omega|| = ||e||,
(L2) gives S > 0 on the cell, and (L3) gives the decay used in D9.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import CertificateError, import_pandas
from .certificate_lmis import (balanced_matrices, lmi_matrices, maxabs,
                               norm2)

__all__ = ["VerificationReport", "LMICheck"]


INFEASIBLE_HINT = ("try a smaller lam, faster gains K (place poles further "
                   "left), or check that the cells are correct")


@dataclass(frozen=True)
class LMICheck:
    """One row of a `VerificationReport`: one check of paper eqs.
    (14)/(25) or (15)/(26) for one pair.

    Attributes
    ----------
    pair : tuple or None
        The pair, or None for a global check (lambda).
    lmi : str
        "L1", "L2", "L3" (the eigenvalue checks), "U>=0", "W>=0",
        "U sym", "W sym", "M sym", "m", "common", "finite", "shape", "lam",
        "pair lam" (per-pair rates: positive, one per pair, >= lam).
    value : float
        The raw number checked: lambda_min for L1/L2, -lambda_max for L3,
        the smallest entry for U>=0/W>=0, minus the largest asymmetry for
        the symmetry checks, m for "m".
    scale : float
        What ``value`` is divided by to give ``margin``.
    margin : float
        ``value / scale``; positive is good.
    ok : bool
        Whether the check passed.

    Examples
    --------
    >>> from ctrl_pwa.certification.certificate_verify import LMICheck
    >>> LMICheck((0, 0), "L1", 0.5, 1.0, 0.5, True).ok
    True
    """

    pair: object
    lmi: str
    value: float
    scale: float
    margin: float
    ok: bool


_EIG_CHECKS = ("L1", "L2", "L3")


@dataclass
class VerificationReport:
    """Outcome of `Certificate.verify`: every LMI of every pair recomputed
    in numpy (paper eqs. (14), (15), (25),
    (26)).

    Attributes
    ----------
    rows : list of LMICheck
    ok : bool
        True when every check passed.
    worst : tuple
        ``(pair, lmi, margin)``: the failed check with the smallest margin,
        or, when all pass, the eigenvalue check (L1-L3) with the smallest
        margin.
    rtol : float
        The tolerance used.

    Examples
    --------
    >>> from ctrl_pwa.certification.certificate_verify import LMICheck, VerificationReport
    >>> rep = VerificationReport([LMICheck((0, 0), "L3", 0.1, 1.0, 0.1,
    ...                                    True)], 1e-9)
    >>> rep.ok, rep.worst
    (True, ((0, 0), 'L3', 0.1))
    """

    rows: list
    rtol: float
    ok: bool = field(init=False)
    worst: tuple = field(init=False)

    def __post_init__(self):
        self.ok = all(r.ok for r in self.rows)
        bad = [r for r in self.rows if not r.ok]
        pool = bad or [r for r in self.rows if r.lmi in _EIG_CHECKS] \
            or self.rows
        if pool:
            r = min(pool, key=lambda r: (r.margin if np.isfinite(r.margin)
                                         else -np.inf))
            self.worst = (r.pair, r.lmi, r.margin)
        else:
            self.worst = (None, None, np.nan)

    @property
    def failures(self):
        """The rows that failed."""
        return [r for r in self.rows if not r.ok]

    def margins(self, lmi):
        """Dict pair -> margin of one check, e.g. ``margins("L3")``.

        The margins of the LMIs of paper eqs. (14), (15).


        Parameters
        ----------
        lmi : str
            The check, e.g. 'L1', 'L2' or 'L3' (see `LMICheck`).
        """
        return {r.pair: r.margin for r in self.rows if r.lmi == lmi}

    def __bool__(self):
        return self.ok

    def __str__(self):
        head = (f"{'pair':<10} {'check':<7} {'value':>12} {'scale':>10} "
                f"{'margin':>11}  ok")
        lines = [head, "-" * len(head)]
        for r in self.rows:
            lines.append(f"{str(r.pair):<10} {r.lmi:<7} {r.value:>12.4e} "
                         f"{r.scale:>10.3e} {r.margin:>11.3e}  "
                         f"{'yes' if r.ok else 'NO'}")
        p, lmi, mg = self.worst
        lines.append(f"{'verified' if self.ok else 'FAILED'} "
                     f"(rtol={self.rtol:g}); worst: pair {p}, {lmi}, "
                     f"margin {mg:.3e}")
        return "\n".join(lines)

    def to_pandas(self):
        """One row per check: ``pair``, ``check``, ``value``, ``scale``,
        ``margin``, ``ok`` (`ctrl_pwa.present.tables.to_pandas`).

        Returns
        -------
        pandas.DataFrame

        Notes
        -----
        The rows are the checks of (L1)-(L3) of Theorems 1 and 2.

        Examples
        --------
        >>> from ctrl_pwa.certification.certificate_verify import LMICheck, VerificationReport
        >>> VerificationReport([LMICheck((0, 0), "L3", 0.1, 1.0, 0.1, True)],
        ...                    1e-9).to_pandas()["margin"].tolist()
        [0.1]
        """
        pd = import_pandas()
        rows = [(tuple(r.pair) if r.pair is not None else None, r.lmi,
                 float(r.value), float(r.scale), float(r.margin), bool(r.ok))
                for r in self.rows]
        return pd.DataFrame(rows, columns=["pair", "check", "value", "scale",
                                           "margin", "ok"])


def verification_report(rows, rtol, raise_on_failure):
    report = VerificationReport(rows, rtol)
    if raise_on_failure and not report.ok:
        p, lmi, mg = report.worst
        raise CertificateError(
            f"certificate verification failed: pair {p}, check {lmi}, "
            f"margin {mg:.3e} (rtol {rtol:g}). The solver's numbers do "
            f"not satisfy the LMIs; {INFEASIBLE_HINT}, or certify with a "
            "larger margin.", pair=p, margin=mg)
    return report

def verify_pair(self, p, rtol):
    """The rows of `Certificate.verify` for one pair."""
    return verify_pairs(self, [p], rtol)[0]


def verify_pairs(self, pairs, rtol):
    """The rows of `Certificate.verify` for each of ``pairs`` (a list of
    row lists, in the order of ``pairs``).

    The side checks are made pair by pair; the eigenvalues and spectral
    norms of (L1)-(L3) are computed for all pairs whose matrices have
    the same shapes at once, as stacks (numpy's batched ``eigvalsh``
    and ``svd`` run the same LAPACK routine on each matrix, so every
    number is the one the pair alone gives; tested in
    tests/test_certificate_verify_batch.py).  With 10,000 pairs the
    per-call overhead of 15 small LAPACK calls per pair was most of
    `Certificate.verify`.
    """
    out, todo = [], {}
    # the side checks from stacks, one stack per shape of (M, U, W) (the
    # end cells of a partition have fewer rows, so fewer multipliers)
    side, by_shape = [None] * len(pairs), {}
    for k, p in enumerate(pairs):
        try:
            key = (np.shape(self.M[p]), np.shape(self.U[p]),
                   np.shape(self.W[p]))
        except (TypeError, ValueError, KeyError):
            continue                    # the per-pair checks report it
        by_shape.setdefault(key, []).append(k)
    for ks in by_shape.values():
        res = _side_checks_stacked(self, [pairs[k] for k in ks], rtol)
        for k, r in zip(ks, res or ()):
            side[k] = r
    for k, p in enumerate(pairs):
        rows, inputs = (_side_checks(self, p, rtol) if side[k] is None
                        else side[k])
        out.append(rows)
        if inputs is not None:
            mats, Mb, unit, U, W = inputs
            key = (Mb.shape, mats.C.shape, mats.E.shape, U.shape)
            todo.setdefault(key, []).append((k, p, mats, Mb, unit, U, W))
    for group in todo.values():
        for (k, p, *_), lmi_rows in zip(group, _lmi_rows(group, rtol)):
            out[k].extend(lmi_rows)
    return out


def _side_checks(self, p, rtol):
    """The rows of one pair before (L1)-(L3) (shapes, finiteness,
    symmetry, signs, m, affine rows) and the inputs of its LMI checks
    ``(mats, Mbar, unit, U, W)`` (None when the shapes or values do not
    allow them)."""
    rows = []
    J = self.joints[p]
    lifted = bool(self.lifted[p])
    try:
        M = np.array(self.M[p], dtype=float)
        m = float(self.m[p])
        U = np.array(self.U[p], dtype=float)
        W = np.array(self.W[p], dtype=float)
    except (TypeError, ValueError, KeyError):
        return [LMICheck(p, "shape", np.nan, 1.0, -np.inf, False)], None
    N = J.N
    b = np.asarray(J.Ebar).shape[0]
    shapes_ok = (M.shape == (N, N) and U.shape == (b, b)
                 and W.shape == (b, b))
    if not shapes_ok:
        return [LMICheck(p, "shape", np.nan, 1.0, -np.inf, False)], None
    finite = bool(np.all(np.isfinite(M)) and np.isfinite(m)
                  and np.all(np.isfinite(U)) and np.all(np.isfinite(W)))
    if not finite:
        return [LMICheck(p, "finite", np.nan, 1.0, -np.inf, False)], None
    # symmetry of M (eigvalsh would silently use one triangle)
    for name, X in (("M sym", M), ("U sym", U), ("W sym", W)):
        asym = maxabs(X - X.T)
        sc = max(1.0, maxabs(X))
        rows.append(LMICheck(p, name, -asym, sc, -asym / sc,
                             asym <= rtol * sc))
    # nonnegativity of the S-procedure multipliers
    for name, X in (("U>=0", U), ("W>=0", W)):
        lo = float(X.min()) if X.size else 0.0
        sc = max(1.0, maxabs(X))
        rows.append(LMICheck(p, name, lo, sc, lo / sc,
                             lo >= -rtol * sc))
    # m
    sc_m = max(1.0, maxabs(M))
    rows.append(LMICheck(p, "m", m, sc_m, m / sc_m,
                         (m > 0) if lifted else (m == 0.0)))
    # the reduced form drops the affine column of Ebar, so its
    # S-procedure terms (E_k w)(E_l w) >= 0 hold on the cell only for
    # rows without an affine part: every multiplier touching a row
    # with one must be exactly zero
    if not lifted:
        aff = np.asarray(J.Ebar, dtype=float)[:, N] != 0.0
        if np.any(aff):
            bad = max(maxabs(U[aff, :]), maxabs(U[:, aff]),
                      maxabs(W[aff, :]), maxabs(W[:, aff]))
            rows.append(LMICheck(p, "affine rows", -bad, 1.0, -bad,
                                 bad == 0.0))
    mats, Mb, unit = _pair_lmi_data(self, J, p, lifted)
    U = 0.5 * (U + U.T)
    W = 0.5 * (W + W.T)
    return rows, (mats, Mb, unit, U, W)


def _pair_lmi_data(self, J, p, lifted):
    """(the LMI matrices of pair p at its rate, its symmetrised Mbar, the
    unit floor of the scales), both in the balanced coordinates when the
    certificate carries a balance; one home for the per-pair and the
    stacked side checks."""
    lam_p = (float(self.lam) if self.pair_lam is None
             else float(self.pair_lam[p]))
    mats = lmi_matrices(J, lam_p, lifted)
    Mb = self.Mbar(p)
    Mb = 0.5 * (Mb + Mb.T)
    # the unit floor of the scales below is in the user's coordinates;
    # through the congruence by Tb it becomes min(Tb)^2 (so a balance
    # of 2^-20 everywhere checks exactly what no balance checks)
    unit = 1.0
    if self.balance is not None:            # congruence by Tb
        T = np.asarray(self.balance, dtype=float)
        tb = np.append(T, 1.0) if lifted else T
        mats = balanced_matrices(mats, T)
        Mb = Mb * tb[:, None] * tb[None, :]
        unit = float(np.min(tb)) ** 2
    return mats, Mb, unit


def _side_checks_stacked(self, pairs, rtol):
    """`_side_checks` of every pair, the maxima and minima taken over
    stacks (exact operations: the same numbers as pair by pair), when
    all pairs' M, U, W have one shape each, are finite and their joints
    one N; else None (the pair-by-pair checks then run)."""
    if len(pairs) < 2:
        return None
    try:
        M = np.array([np.asarray(self.M[p], dtype=float) for p in pairs])
        m = np.array([float(self.m[p]) for p in pairs])
        U = np.array([np.asarray(self.U[p], dtype=float) for p in pairs])
        W = np.array([np.asarray(self.W[p], dtype=float) for p in pairs])
    except (TypeError, ValueError, KeyError):
        return None
    Js = [self.joints[p] for p in pairs]
    N = Js[0].N
    if M.ndim != 3 or U.ndim != 3 or W.ndim != 3 or \
            any(J.N != N for J in Js) or M.shape[1:] != (N, N):
        return None
    Ebars = [np.asarray(J.Ebar, dtype=float) for J in Js]
    b = U.shape[1]
    if U.shape[1:] != (b, b) or W.shape[1:] != (b, b) or \
            any(E.shape != (b, N + 1) for E in Ebars):
        return None
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(m))
            and np.all(np.isfinite(U)) and np.all(np.isfinite(W))):
        return None

    def amax(X):            # maxabs of each matrix of the stack
        return np.abs(X).max(axis=(1, 2)) if X[0].size else \
            np.zeros(len(X))
    sym = [(name, amax(X - np.swapaxes(X, 1, 2)), np.maximum(1.0, amax(X)))
           for name, X in (("M sym", M), ("U sym", U), ("W sym", W))]
    sgn = [(name, X.min(axis=(1, 2)) if X[0].size else np.zeros(len(X)),
            np.maximum(1.0, amax(X))) for name, X in (("U>=0", U),
                                                      ("W>=0", W))]
    sc_m = np.maximum(1.0, amax(M))
    aff = np.array([E[:, N] != 0.0 for E in Ebars]).reshape(len(pairs), b)
    absU, absW = np.abs(U), np.abs(W)
    out = []
    for k, p in enumerate(pairs):
        rows = []
        for name, asym, sc in sym:
            a, c = float(asym[k]), float(sc[k])
            rows.append(LMICheck(p, name, -a, c, -a / c, a <= rtol * c))
        for name, lo, sc in sgn:
            a, c = float(lo[k]), float(sc[k])
            rows.append(LMICheck(p, name, a, c, a / c, a >= -rtol * c))
        lifted = bool(self.lifted[p])
        mk, c = float(m[k]), float(sc_m[k])
        rows.append(LMICheck(p, "m", mk, c, mk / c,
                             (mk > 0) if lifted else (mk == 0.0)))
        if not lifted and np.any(aff[k]):
            r = aff[k]
            bad = max(float(absU[k][r, :].max()), float(absU[k][:, r].max()),
                      float(absW[k][r, :].max()), float(absW[k][:, r].max()))
            rows.append(LMICheck(p, "affine rows", -bad, 1.0, -bad,
                                 bad == 0.0))
        mats, Mb, unit = _pair_lmi_data(self, Js[k], p, lifted)
        Uk, Wk = U[k], W[k]
        out.append((rows, (mats, Mb, unit, 0.5 * (Uk + Uk.T),
                           0.5 * (Wk + Wk.T))))
    return out


def _norms2(X):
    """The spectral norm of each matrix of the stack X (0 for empty
    matrices): the largest singular value, as `norm2` gives it."""
    if X.shape[1] == 0 or X.shape[2] == 0:
        return np.zeros(X.shape[0])
    return np.linalg.svd(X, compute_uv=False).max(axis=1)


def _lmi_rows(group, rtol):
    """The (L1)-(L3) rows of a group of pairs whose matrices have the
    same shapes, from stacked products, eigenvalues and norms."""
    ps = [g[1] for g in group]
    A = np.array([g[2].A for g in group], dtype=float)
    C = np.array([g[2].C for g in group], dtype=float)
    E = np.array([g[2].E for g in group], dtype=float)
    Lam = np.array([g[2].Lam for g in group], dtype=float)
    Mb = np.array([g[3] for g in group], dtype=float)
    unit = [g[4] for g in group]
    U = np.array([g[5] for g in group], dtype=float)
    W = np.array([g[6] for g in group], dtype=float)
    Ct, Et, At = (np.swapaxes(X, 1, 2) for X in (C, E, A))
    # (L1)
    CtC = Ct @ C
    e1 = np.linalg.eigvalsh(Mb - CtC).min(axis=1)
    nM, nC = _norms2(Mb), _norms2(CtC)
    # (L2), strict
    EUE = Et @ U @ E
    e2 = np.linalg.eigvalsh(Mb - EUE).min(axis=1)
    nU = _norms2(EUE)
    # (L3)
    AM = At @ Mb + Mb @ A
    EWE = Et @ W @ E
    LM = Lam @ Mb
    X = AM + EWE + LM
    X = 0.5 * (X + np.swapaxes(X, 1, 2))
    e3 = -np.linalg.eigvalsh(X).max(axis=1)
    nA, nW, nL = _norms2(AM), _norms2(EWE), _norms2(LM)
    out = []
    for k, p in enumerate(ps):
        rows = []
        e, sc = float(e1[k]), max(unit[k], float(nM[k]), float(nC[k]))
        rows.append(LMICheck(p, "L1", e, sc, e / sc, e >= -rtol * sc))
        e, sc = float(e2[k]), max(unit[k], float(nM[k]), float(nU[k]))
        rows.append(LMICheck(p, "L2", e, sc, e / sc, e > 0))
        e = float(e3[k])
        sc = max(unit[k], float(nA[k]), float(nW[k]), float(nL[k]))
        rows.append(LMICheck(p, "L3", e, sc, e / sc, e >= -rtol * sc))
        out.append(rows)
    return out
