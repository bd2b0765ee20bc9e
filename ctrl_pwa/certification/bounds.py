"""The simulation function and the three error bounds of decision D9.

Paper eqs. (12), (13), (23), (24) (the simulation function),
the inequality of paper eq. (17) in the proof of Theorem 1
(S >= ||e||), and paper eqs. (16), (27) (the precisions of
Theorems 1 and 2), as corrected by decision D9 (docs/decisions.md).
With a `~ctrl_pwa.certification.certificate.Certificate` (Mbar = blkdiag(M, m), lambda) and
omega_bar = [omega; 1]::

    S(omega_bar) = sqrt(omega_bar' Mbar omega_bar) >= ||e||       (by L1)
    V            = S / kappa                  (paper eqs. (12), (13), (23), (24))

and, along the joint system (paper eq. (22)) in a certified
cell, for almost every t::

    S' <= -(lam/2) S + (lam/2) sqrt(m) + d(t),
    d(t) = ||Mbar^½ (B1bar x_2 + B2bar u~_2 + C_c_bar c)||
         <= g1 ||u~_2|| + g2 ||c|| + g3 ||x_2||,

with g1 = ||Mbar^½ B2bar||, g2 = ||Mbar^½ C_c_bar||, g3 = ||Mbar^½ B1bar||
(`Certificate.gains`).  This gives the three kinds (proofs in the docs):

- ``"trajectory"``: beta' = -(lam/2) beta + (lam/2) sqrt(m) + d_p(t),
  beta(0) = S(0), with the known signals kept together,
  d_p(t) = ||Mbar^½ (B1bar x_2(t) + B2bar u~_2(t))|| + g2_p c_sup_p for the
  active pair p; then ||e(t)|| <= S(t) <= beta(t) (comparison lemma).
- ``"corrected"``: delta = max(S(0), sqrt(m) + 2 dbar / lam), dbar = max_p
  (g1 ubar_sup + g2 c_sup_p + g3 x2_sup); ||e(t)|| <= delta for all t.
- ``"paper"``: Theorem 1/2's formula, delta(t) = max(S(t), kappa b_p(t)),
  b_p = 2 d_p / lam (+ sqrt(m_p) on affine cells: b_0 / b_1), which is
  conservative by about a factor kappa.

The bounds need one M for all pairs (S continuous across switches), so
they refuse (`CertificateError`) a ``structure="per_pair"`` certificate with
more than one pair, except the paper's formula, which the paper itself
states with per-pair M_ij.  With the common structure and at least one
affine cell, every pair uses the lifted Mbar (see `ctrl_pwa.certification.certificate`),
so S and the bounds are continuous across every switch.
"""

import math

import numpy as np

from .certificate import Certificate
from .certificate_bounds import factors
from .proof_bounds import upper_storage
from .proof_rounding import next_up
from ..errors import CertificateError, DimensionError, ModelError

__all__ = ["KINDS", "storage", "S_value", "simulation_function",
           "precision", "paper_b", "paper_bound", "corrected_bound",
           "TrajectoryBound", "trajectory_rate", "trajectory_bound_samples"]

#: The three bound kinds of D9.
KINDS = ("trajectory", "corrected", "paper")


def _check_cert(cert):
    if not isinstance(cert, Certificate):
        raise ModelError("expected a ctrl_pwa Certificate (from "
                         f"ctrl_pwa.certify), got {type(cert).__name__}.")
    return cert


def _require_common(cert, what):
    if cert.structure != "common" and len(cert.pairs) > 1:
        raise CertificateError(
            f"{what} needs one M for all pairs (S must be continuous across "
            "switches), but this certificate has structure='per_pair' with "
            f"{len(cert.pairs)} pairs; certify with structure='common'.")


def _nonneg(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a number, got {value!r}.") from None
    if not (np.isfinite(v) and v >= 0):
        raise ModelError(f"{name} must be finite and >= 0, got {value!r}.")
    return v


def _kappa(kappa):
    k = _nonneg("kappa", kappa)
    if k == 0:
        raise ModelError("kappa must be > 0 (V = S / kappa).")
    return k


def storage(cert, pair, omega):
    """S = sqrt(omega_bar' Mbar omega_bar), the simulation function with
    kappa = 1 (paper eqs. (12)/(13)/(23)/(24) times kappa;
    D9).  ``S >= ||C' omega|| = ||e||`` by (L1), the inequality of
    paper eq. (17) in the proof of Theorem 1.  Evaluated rounded up: the
    float returned is >= the exact S of the stored M, m and omega
    (`ctrl_pwa.certification.proof_bounds.upper_storage`; an extension
    beyond the paper, issue 19), a few units in the last place above it.

    Parameters
    ----------
    cert : Certificate
    pair : tuple
        The pair whose Mbar is used (all equal with the common structure).
    omega : array_like, shape (N,) or (N, T)
        omega = [x~; x_2]; the 1 of omega_bar is appended on lifted pairs.

    Returns
    -------
    float or ndarray (T,)

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.certification.bounds import storage
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
    ...                 {(0, 0): 9.0}, {}, {}, {(0, 0): True}, "common",
    ...                 "cvxopt", "optimal", 0.0, {(0, 0): None})
    >>> S = storage(c, (0, 0), [1.0, 0.0])      # sqrt(4 + 9), rounded up
    >>> bool(np.sqrt(13.0) < S <= np.sqrt(13.0) * (1 + 1e-14))
    True
    >>> S0 = storage(c, (0, 0), np.zeros((2, 3)))
    >>> bool(np.all((3.0 < S0) & (S0 <= 3.0 * (1 + 1e-15))))
    True
    """
    cert = _check_cert(cert)
    pair = cert.check_pair(pair)
    M = np.asarray(cert.M[pair], dtype=float)
    N = M.shape[0]
    w = np.asarray(omega, dtype=float)
    if w.ndim not in (1, 2) or w.shape[0] != N:
        raise DimensionError(f"omega has shape {w.shape}, expected ({N},) or "
                             f"({N}, T) for pair {pair} (omega = [x~; x_2]).")
    # rounded up: an upper bound of the exact S at the stored numbers, as
    # every bound that starts from S(0) needs (`upper_storage`, issue 19)
    m = float(cert.m[pair]) if cert.lifted[pair] else 0.0
    return upper_storage(M, w, m)


#: Alias of `storage`.
S_value = storage


def simulation_function(cert, pair, omega, *, kappa=1.0):
    """V = S / kappa, paper eqs. (12), (13) (Theorem 1) and paper eqs. (23),
    (24) (Theorem 2); ``kappa * V >= ||e||``.

    Parameters
    ----------
    cert : Certificate
    pair : tuple
    omega : array_like, shape (N,) or (N, T)
    kappa : float
        The paper's adjustable kappa > 0.

    Returns
    -------
    float or ndarray (T,)

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.certification.bounds import simulation_function
    >>> c = Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
    ...                 {(0, 0): 0.0}, {}, {}, {(0, 0): False}, "common",
    ...                 "cvxopt", "optimal", 0.0, {(0, 0): None})
    >>> simulation_function(c, (0, 0), [1.0, 0.0], kappa=8)
    0.25
    """
    return storage(cert, pair, omega) / _kappa(kappa)


def paper_b(cert, pair, ubar_sup, x2_sup):
    """The paper's b_0 (cone cells) / b_1 (affine cells) of paper eqs.
    (16), (27): 2 (g1 ubar_sup + g2 c_sup_p + g3
    x2_sup) / lam (+ sqrt(m_p) when the pair is lifted).

    Parameters
    ----------
    cert : Certificate
        A verified certificate.
    pair : tuple (i, j)
        A certified pair (0-based mode indices).
    ubar_sup : float
        Bound on sup ||u~_2|| (the plan).
    x2_sup : float
        Bound on sup ||x_2|| (the abstraction state).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import paper_b
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> paper_b(c, (0, 0), 1.0, 1.0)              # (1 + 0.5 + 1) * 2 / 2
    2.5
    """
    cert = _check_cert(cert)
    pair = cert.check_pair(pair)
    u = _nonneg("ubar_sup", ubar_sup)
    x = _nonneg("x2_sup", x2_sup)
    # proven gains (d_bar proves the certificate), every step rounded up
    b = next_up(next_up(2.0 * cert.d_bar(u, x, pair=pair))
                / float(cert.lam))
    if cert.lifted[pair]:
        b = next_up(b + next_up(math.sqrt(max(float(cert.m[pair]), 0.0))))
    return b


def precision(cert, S0, ubar_sup, x2_sup, *, kind="corrected", kappa=1.0,
              u2_sup=None):
    """A-priori precision delta with ||e(t)|| <= delta for all t >= 0.

    ``kind="corrected"`` (D9): max(S0, sqrt(m) + 2 dbar / lam), dbar =
    max_p (g1 ubar_sup + g2 c_sup_p + g3 x2_sup); independent of kappa.
    ``kind="paper"``: Theorem 1/2 (paper eqs. (16), (27)),
    max(S0, kappa max_p b_p) with `paper_b`.

    Parameters
    ----------
    cert : Certificate
    S0 : float
        S at the initial joint state (`storage`).
    ubar_sup, x2_sup : float
        sup_t ||u~_2(t)|| and sup_t ||x_2(t)||.
    kind : {"corrected", "paper"}
    kappa : float
        Only used by "paper"; must be >= 1 (for kappa < 1 the formula
        is not a proven bound and `ModelError` is raised).
    u2_sup : float, optional
        sup_t ||u_2(t)||, u_2 = L_j x_2 + u~_2 (the abstraction's commanded
        input); "corrected" then uses, per pair, the smaller of the two
        bounds of the plan forcing (`Certificate.d_bar`; an extension
        beyond the paper, docs/theory/bound_corrected.md).  Not used by
        "paper".

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import precision
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> precision(c, 0.3, 1.0, 1.0)
    2.5
    >>> precision(c, 0.3, 1.0, 1.0, kind="paper", kappa=8)
    20.0
    """
    cert = _check_cert(cert)
    S0 = _nonneg("S0", S0)
    u = _nonneg("ubar_sup", ubar_sup)
    x = _nonneg("x2_sup", x2_sup)
    if kind == "corrected":
        _require_common(cert, "the corrected precision")
        if u2_sup is None:
            return cert.precision(S0, u, x)
        return cert.precision(S0, u, x, u2_sup=_nonneg("u2_sup", u2_sup))
    if kind == "paper":
        k = _kappa(kappa)
        if k < 1.0:
            raise ModelError(
                f"kind='paper' needs kappa >= 1, got {k!r}: for kappa < 1 the "
                "paper's formula is not a proven bound (its derivation "
                "divides the decay rate by kappa, see the docs' page on the "
                "paper's bound). Use kind='corrected'.")
        return max(S0, next_up(k * max(paper_b(cert, p, u, x)
                                       for p in cert.pairs)))
    raise ModelError(f"kind must be 'corrected' or 'paper' for an a-priori "
                     f"precision, got {kind!r} (the 'trajectory' bound needs "
                     "signals: use TrajectoryBound or "
                     "trajectory_bound_samples).")


def paper_bound(cert, S, pairs_t, ubar_sup, x2_sup, kappa):
    """The paper's bound along a run, max(S(t), kappa b_p(t)) (Theorem 1/2,
    paper eqs. (16), (27)), with the active pair's b_0 / b_1
    (`paper_b`).

    Parameters
    ----------
    cert : Certificate
    S : array_like, shape (T,)
        S along the run (`storage`).
    pairs_t : sequence of tuple, length T
        Active pair at each sample.
    ubar_sup, x2_sup : float
    kappa : float

    Returns
    -------
    ndarray (T,)

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import paper_bound
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> paper_bound(c, [30.0, 1.0], [(0, 0)] * 2, 1.0, 1.0, 2).tolist()
    [30.0, 5.0]
    """
    cert = _check_cert(cert)
    S = np.asarray(S, dtype=float).reshape(-1)
    pairs_t = [tuple(int(k) for k in p) for p in pairs_t]
    if len(pairs_t) != S.size:
        raise DimensionError(f"paper_bound: {S.size} values of S but "
                             f"{len(pairs_t)} pairs.")
    k = _kappa(kappa)
    bs = {p: next_up(k * paper_b(cert, p, ubar_sup, x2_sup))
          for p in set(pairs_t)}
    b = np.array([bs[p] for p in pairs_t], dtype=float)
    return np.maximum(S, b)


def corrected_bound(cert, S, ubar_sup, x2_sup):
    """The corrected precision of D9 (replacing paper eqs. (16),
    (27)) as a constant time series (uses S[0]):
    ``np.full(len(S), precision(cert, S[0], ubar_sup, x2_sup))``.

    Parameters
    ----------
    cert : Certificate
        A verified certificate.
    S : array_like (T,)
        The simulation function along a trajectory; only S[0] is used.
    ubar_sup : float
        Bound on sup ||u~_2|| (the plan).
    x2_sup : float
        Bound on sup ||x_2|| (the abstraction state).
    Like every ``*_bound`` it is a series over the samples of a run; the
    number itself is `precision` (or `Certificate.precision`).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import corrected_bound
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> corrected_bound(c, [3.0, 1.0, 0.5], 1.0, 1.0).tolist()
    [3.0, 3.0, 3.0]
    """
    S = np.asarray(S, dtype=float).reshape(-1)
    if S.size == 0:
        raise DimensionError("corrected_bound: S is empty.")
    return np.full(S.shape, precision(cert, S[0], ubar_sup, x2_sup,
                                      kind="corrected"))


class TrajectoryBound:
    """The comparison-lemma bound of D9, evaluated fast inside an ODE::

        beta' = -(lam/2) beta + (lam/2) sqrt(m)
                + ||Mbar^½ (B1bar x_2 + B2bar u~_2)|| + g2_p c_sup_p,

    beta(0) = S(0), with the active pair p.  Then ||e(t)|| <= S(t) <=
    beta(t) (D9; refines paper eqs. (16), (27)).
    ``Mbar^½ B1bar`` and ``Mbar^½ B2bar`` are precomputed per pair.

    Parameters
    ----------
    cert : Certificate
        Common structure (or a single pair).
    check : bool
        Also run the float diagnostic `Certificate.verify` (default
        True).  The certificate is PROVEN in any case (cached after the
        first proof, `Certificate.require_proof`; issue 19), and the
        constant terms (g2 c_sup_p, sqrt(m)) are proven and rounded up;
        the float evaluation of ||Mbar^½ (B1bar x_2 + B2bar u~_2)|| along
        the run, like the ODE integration, is not covered by the proof.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import TrajectoryBound
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> tb = TrajectoryBound(c, check=False)
    >>> tb.beta0(1.5), tb.rate((0, 0), 1.0, np.zeros(1), np.zeros(1))
    (1.5, -0.5)
    """

    def __init__(self, cert, *, check=True):
        cert = _check_cert(cert)
        _require_common(cert, "the trajectory bound")
        # the bound needs a proven certificate (cached after the first
        # proof; CertificateError naming the pair and the LMI if not)
        cert.require_proof()
        if check:
            cert.verify()               # the float diagnostic, as before
        self.cert = cert
        self.half_lam = 0.5 * float(cert.lam)
        self.sqrt_m = next_up(math.sqrt(cert.m_max))
        self._data = {}
        Rs = factors(cert)              # once per distinct M
        for p in cert.pairs:
            J = cert.joints[p]
            R = Rs[p]                   # R' R = M (Mhalf, or balanced)
            F1 = R @ np.asarray(J.B1, dtype=float)
            F2 = R @ np.asarray(J.B2, dtype=float)
            # g2 c_bound, plus the remainder channel of a structured
            # disturbance (docs/theory/structured.md): proven, rounded up
            self._data[p] = (F1, F2, cert.disturbance_term(p))

    def beta0(self, S0):
        """beta(0) = S(0) (a float); D9.

        Parameters
        ----------
        S0 : float
            S at the initial state.

        Examples
        --------
        The comparison bound starts at the simulation function of the
        initial state, S(omega_0) = sqrt(omega_0' M omega_0):

        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa.certification.bounds import TrajectoryBound, storage
        >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
        ...                 np.zeros((1, 1)), 0.5)
        >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
        >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0])},
        ...                 {(0, 0): 0.0}, E, E, {(0, 0): False}, "common",
        ...                 "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> tb = TrajectoryBound(c, check=False)
        >>> b0 = tb.beta0(storage(c, (0, 0), np.array([1.0, 3.0])))
        >>> round(b0, 12), type(b0).__name__       # sqrt(4 + 9), rounded up
        (3.605551275464, 'float')
        """
        return float(S0)

    def d(self, pair, x2, ubar):
        """d_p = ||Mbar^½ (B1bar x_2 + B2bar u~_2)|| + g2_p c_sup_p (D9).

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).
        x2 : array_like (m,)
            Abstraction state x_2.
        ubar : array_like (q,)
            Plan input u~_2.

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> tb = cp.TrajectoryBound(asim.certify(lam=1.0))
        >>> x2, ub = np.array([1.0, 0.0]), np.array([1.0, 0.0])
        >>> bool(tb.d((0, 0), x2, ub) > 0)
        True
        """
        F1, F2, c = self._data[pair]
        v = F1 @ x2 + F2 @ ubar
        return math.sqrt(float(v @ v)) + c

    def rate(self, pair, beta, x2, ubar):
        """beta' of D9 for the active pair (call it in the ODE rhs):
        beta' = (lam/2)(sqrt(m) - beta) + d_p.

        Parameters
        ----------
        pair : tuple (i, j)
            A certified pair (0-based mode indices).
        beta : float
            Current value of the comparison bound beta.
        x2 : array_like (m,)
            Abstraction state x_2.
        ubar : array_like (q,)
            Plan input u~_2.

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> tb = cp.TrajectoryBound(asim.certify(lam=1.0))
        >>> x2, ub = np.array([1.0, 0.0]), np.array([1.0, 0.0])
        >>> bool(np.isclose(tb.rate((0, 0), 0.0, x2, ub), tb.d((0, 0), x2, ub)))
        True
        """
        F1, F2, c = self._data[pair]
        v = F1 @ x2 + F2 @ ubar
        return (self.half_lam * (self.sqrt_m - beta)
                + math.sqrt(float(v @ v)) + c)

    def __repr__(self):
        return (f"TrajectoryBound(lam={2 * self.half_lam:.4g}, "
                f"pairs={len(self._data)})")


def trajectory_rate(cert, pair, beta, x2, ubar):
    """beta' of the comparison bound of D9 (the corrected differential
    inequality of the proof of Theorem 1; functional form of
    `TrajectoryBound.rate`; builds the cache each call, so use
    `TrajectoryBound` inside an ODE).

    Parameters
    ----------
    cert : Certificate
        A verified certificate.
    pair : tuple (i, j)
        A certified pair (0-based mode indices).
    beta : float
        Current value of the comparison bound beta.
    x2 : array_like (m,)
        Abstraction state x_2.
    ubar : array_like (q,)
        Plan input u~_2.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import trajectory_rate
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> trajectory_rate(c, (0, 0), 0.0, np.array([3.0]), np.array([4.0]))
    5.5
    """
    return TrajectoryBound(cert, check=False).rate(
        tuple(pair), float(beta), np.asarray(x2, dtype=float),
        np.asarray(ubar, dtype=float))


#: Below this x, `_psi` uses its Taylor series (the closed form loses
#: digits to cancellation there; the series' truncation error is ~x^3/30).
#: A switch point of the evaluation, not a tolerance of any check.
_PSI_SERIES_BELOW = 1e-3


def _psi(x):
    """(1 - e^{-x}(1 + x)) / x^2, accurate for small x."""
    if x < _PSI_SERIES_BELOW:
        return 0.5 - x / 3.0 + x * x / 8.0
    return (-math.expm1(-x) - x * math.exp(-x)) / (x * x)


def trajectory_bound_samples(cert, time, pairs_t, x2, ubar, S0):
    """Offline comparison bound beta(t) of D9 for sampled signals (the
    trajectory version of paper eqs. (16), (27)).

    Integrates beta' = -(lam/2) beta + (lam/2) sqrt(m) + d_p(t) exactly
    (closed form of the linear ODE) with d_p linearly interpolated between
    the samples; on each interval the pair of its left sample is active.
    Since d_p is a norm of an affine function, its linear interpolation
    bounds it from above for piecewise-linear x_2, u~_2 (convexity), so the
    result is a bound for those interpolants; it is accurate to the
    sampling of the signals.  Repeated times (a switch) are allowed.

    Parameters
    ----------
    cert : Certificate
    time : array_like (T,)
        Non-decreasing sample times.
    pairs_t : sequence of tuple, length T
    x2 : array_like (m, T)
    ubar : array_like (q, T)
    S0 : float
        S at time[0].

    Returns
    -------
    ndarray (T,)

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.bounds import trajectory_bound_samples
    >>> J = JointSystem((0, 0), 1, 1, -2 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> E = {(0, 0): np.zeros((0, 0))}     # no cell rows: U, W are 0 x 0
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 E, E, {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> t = np.linspace(0, 20, 5)
    >>> b = trajectory_bound_samples(c, t, [(0, 0)] * 5, np.zeros((1, 5)),
    ...                              np.zeros((1, 5)), 0.0)
    >>> round(float(b[-1]), 6)          # -> c_bound / 1 = 0.5
    0.5
    """
    cert = _check_cert(cert)
    tb = TrajectoryBound(cert, check=False)
    t = np.asarray(time, dtype=float).reshape(-1)
    T = t.size
    x2 = np.asarray(x2, dtype=float).reshape(-1, T) if T else x2
    ubar = np.asarray(ubar, dtype=float).reshape(-1, T) if T else ubar
    pairs_t = [tuple(int(k) for k in p) for p in pairs_t]
    if len(pairs_t) != T:
        raise DimensionError(f"trajectory_bound_samples: {T} times but "
                             f"{len(pairs_t)} pairs.")
    if T and np.any(np.diff(t) < 0):
        raise ModelError("trajectory_bound_samples: time must be "
                         "non-decreasing.")
    out = np.empty(T)
    if T == 0:
        return out
    a = tb.half_lam
    base = a * tb.sqrt_m
    beta = float(S0)
    out[0] = beta
    for k in range(T - 1):
        h = t[k + 1] - t[k]
        p = pairs_t[k]
        if h <= 0:
            out[k + 1] = beta
            continue
        g0 = base + tb.d(p, x2[:, k], ubar[:, k])
        g1 = base + tb.d(p, x2[:, k + 1], ubar[:, k + 1])
        x = a * h
        e = math.exp(-x)
        phi1 = -math.expm1(-x) / a          # int_0^h e^{-a(h-s)} ds
        lin = h * phi1 - h * h * _psi(x)    # int_0^h e^{-a(h-s)} s ds
        beta = e * beta + g0 * phi1 + (g1 - g0) / h * lin
        out[k + 1] = beta
    return out
