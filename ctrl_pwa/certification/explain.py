"""Which term of an error bound dominates, and which knob moves it.

`explain` takes the corrected a-priori precision of decision D9 (it
replaces the precision of Theorems 1 and 2, paper eqs. (16) and (27)) or
a run's comparison bound (the trajectory bound of D9) apart into its
terms, each in words and in numbers, as a share of the bound and with the
design knob that moves it.  An extension beyond the paper (docs page
"Tightness of the bounds").

The a-priori precision (``kind="corrected"``)::

    delta = max( S(0),  sqrt(m) + (2/lam) (g1 ubar_sup + g2 cbar_p + g3 x2_sup) )
                 ^^^^   ^^^^^^^          ^^^^^^^^^^^^   ^^^^^^^^   ^^^^^^^^^^^
                 start  affine cells     plan forcing   disturb.   abstraction state

at the pair p whose bracket is largest (`Certificate.d_bar`).  When it is
given ``u2_sup`` and a pair's plan forcing is smaller in its commanded-input
form (`Certificate.plan_gains`), the bracket of that pair is
h_G ubar_sup + g2 cbar_p + h_x x2_sup + h_u u2_sup instead.  The terms of the
winning branch of the max add up to the bound.

A run's trajectory bound (``kind="trajectory"``) solves the linear
comparison equation beta' = -(lam/2) beta + (lam/2) sqrt(m) + d_p(t),
beta(0) = S(0), with d_p(t) = ||Mbar^(1/2) (B1bar x_2 + B2bar u~_2)|| +
g2_p cbar_p.  Being linear, beta is the sum of four responses: S(0)
decaying, sqrt(m), the known signals (plan and abstraction state, kept
together as the bound keeps them) and the disturbance; the last two are
also split by the pair that was active when they entered.  They are
evaluated with the exact closed form of
`~ctrl_pwa.certification.bounds.trajectory_bound_samples` on the run's
samples, so they add up to that function's value; it matches the bound
integrated with the run (``resp.bound("trajectory")``) to the sampling of
the signals, and ``BoundExplanation.reference`` holds the latter.

Why this is a function and not a method of `Certificate`: the certificate
lives in the trusted kernel, which may import only numpy, ``config`` and
``errors`` (an import-linter contract), and the tables of
`ctrl_pwa.present` are outside it.  `ApproximateSimulation.explain` and
`ApproximateSimulationResponse.explain` call this module.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import CertificateError, ModelError, PWATypeError
from ..present.tables import explanation_table, explanation_text
from .certificate import Certificate

__all__ = ["BoundTerm", "BoundExplanation", "explain", "explain_precision",
           "explain_trajectory", "EXPLAIN_KINDS"]

#: The bounds `explain` takes apart.
EXPLAIN_KINDS = ("corrected", "trajectory")

#: What each term is, its formula, and the knob that moves it.
TERMS = {
    "S0": ("initial mismatch S(0)",
           "S(0) = sqrt(w0' Mbar w0)",
           "initial states: start x1 closer to P x2 (scaling of the states "
           "changes M)"),
    "sqrt_m": ("affine cells sqrt(m)",
               "sqrt(m)",
               "the affine part of the cells (region offsets f; an all-cone "
               "partition has m = 0) and lambda"),
    "plan": ("plan forcing",
             "2 g1 ubar_sup / lam, g1 = ||Mbar^1/2 B2bar||",
             "plan speed sup ||ubar||; R and L (D1: B_i R - P G); a larger "
             "lambda"),
    "disturbance": ("disturbance",
                    "2 g2 cbar_p / lam, g2 = ||Mbar^1/2 [I; 0]||",
                    "the disturbance bound cbar and its structure "
                    "(disturbance_matrix), offset compensation, faster "
                    "gains K with a larger lambda"),
    "state": ("abstraction-state term",
              "2 g3 x2_sup / lam, g3 = ||Mbar^1/2 B1bar||",
              "sup ||x_2|| (the abstraction's absolute position: shift its "
              "coordinates so the plan stays near 0, or pass u2_sup), L, "
              "a larger lambda"),
    "plan_G": ("plan forcing (through G)",
               "2 h_G ubar_sup / lam, h_G = ||Mbar^1/2 [0; G_j]||",
               "plan speed sup ||ubar||, a larger lambda"),
    "state_Delta": ("abstraction-state term (matching residual)",
                    "2 h_x x2_sup / lam, h_x = ||Mbar^1/2 [Delta; 0]||",
                    "the matching residual Delta (an exact P, Q), sup "
                    "||x_2||"),
    "commanded": ("commanded abstraction input",
                  "2 h_u u2_sup / lam, h_u = ||Mbar^1/2 [B_i R - P G; 0]||",
                  "sup ||L x_2 + ubar|| (a slower plan), R (D1)"),
    "known": ("plan and abstraction state (known signals)",
              "int e^(-lam(t-s)/2) ||Mbar^1/2 (B1bar x_2 + B2bar ubar)|| ds",
              "plan speed and amplitude (sup ||ubar||, the size of x_2), "
              "R and L, a larger lambda"),
}

#: The formulas of the terms of a run's trajectory bound (D9), beta(t) =
#: the sum of the four responses of beta' = -(lam/2) beta + forcing.
RUN_FORMULAS = {
    "S0": "S(0) e^(-lam t/2)",
    "sqrt_m": "sqrt(m) (1 - e^(-lam t/2))",
    "known": TERMS["known"][1],
    "disturbance": "int e^(-lam(t-s)/2) g2_p cbar_p ds",
}


@dataclass(frozen=True)
class BoundTerm:
    """One term of an error bound (an extension beyond the paper; see
    `explain`).

    Attributes
    ----------
    key : str
        Short name: ``"S0"``, ``"sqrt_m"``, ``"plan"``, ``"disturbance"``,
        ``"state"``, ``"plan_G"``, ``"state_Delta"``, ``"commanded"`` or
        ``"known"``.
    name : str
        The term in words.
    formula : str
        The term as a formula.
    value : float
        Its value (in the units of the output error).
    share : float
        ``value / bound``.  The shares of the binding terms add up to 1.
    binding : bool
        Whether the term enters the bound: the terms of the branch of
        ``max(S(0), ...)`` that wins (all terms of a trajectory bound).
    knob : str
        What moves the term.
    pair : tuple or None
        The pair (i, j) the term belongs to; None for a term of all pairs.

    Examples
    --------
    >>> from ctrl_pwa.certification.explain import BoundTerm
    >>> BoundTerm("S0", "initial mismatch S(0)", "S(0)", 0.5, 0.25, False,
    ...           "initial states", None).share
    0.25
    """

    key: str
    name: str
    formula: str
    value: float
    share: float
    binding: bool
    knob: str
    pair: object = None


@dataclass
class BoundExplanation:
    """The terms of one error bound (`explain`; an extension beyond the
    paper).

    Attributes
    ----------
    kind : str
        ``"corrected"`` (the a-priori precision of D9, replacing paper eqs.
        (16), (27)) or ``"trajectory"`` (the comparison bound of D9 at one
        time of a run).
    bound : float
        The bound the terms compose: the corrected precision, or the
        sampled trajectory bound at ``time``.
    terms : list of BoundTerm
        The terms at ``pair``; those with ``binding`` add up to ``bound``.
    pair : tuple
        The pair whose bracket sets the a-priori bound, or the pair
        active at ``time``.
    per_pair : list of BoundTerm
        The same terms for every pair (a-priori: each pair's bracket; a
        run: the known-signal and disturbance terms split by the pair that
        was active when they entered, which add up to the ``"known"`` and
        ``"disturbance"`` terms).
    lam : float
        The decay rate lambda.
    time : float or None
        The time of a run's bound (None a priori).
    reference : float or None
        For a run, the trajectory bound integrated with the run at
        ``time`` (``resp.bound("trajectory")``); ``bound`` matches it to
        the sampling of the signals.
    series : dict
        For a run: ``"time"`` and one array per term key, the term's
        response at every sample (they add up to the sampled bound).
    inputs : dict
        The numbers the bound was evaluated with (``S0``, ``ubar_sup``,
        ``x2_sup``, ``u2_sup``).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import explain
    >>> J = JointSystem((0, 0), 1, 1, -1.5 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 {(0, 0): np.zeros((0, 0))}, {(0, 0): np.zeros((0, 0))},
    ...                 {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> ex = explain(c, ubar_sup=1.0, x2_sup=1.0)
    >>> ex.bound, ex.dominant.key
    (2.5, 'plan')
    >>> [round(t.share, 2) for t in ex.terms if t.binding]
    [0.0, 0.4, 0.2, 0.4]
    """

    kind: str
    bound: float
    terms: list
    pair: object
    per_pair: list
    lam: float
    time: object = None
    reference: object = None
    series: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)

    @property
    def dominant(self):
        """The binding term with the largest value (an extension beyond the
        paper)."""
        return max((t for t in self.terms if t.binding),
                   key=lambda t: t.value)

    def total(self):
        """The sum of the binding terms (equal to ``bound``; an extension
        beyond the paper).

        Returns
        -------
        float
        """
        return math.fsum(t.value for t in self.terms if t.binding)

    def to_pandas(self, *, per_pair=False):
        """The terms as a table (`ctrl_pwa.present.tables.explanation_table`):
        one row per term with ``key``, ``term``, ``formula``, ``value``, ``share``,
        ``binding``, ``knob`` and ``pair`` (an extension beyond the paper).

        Parameters
        ----------
        per_pair : bool
            One row per term and pair (``per_pair``) instead.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.certificate import Certificate
        >>> from ctrl_pwa.relation.joint import JointSystem
        >>> from ctrl_pwa import explain
        >>> J = JointSystem((0, 0), 1, 1, -1.5 * np.eye(2), [[1.0], [0.0]],
        ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
        ...                 np.zeros((1, 1)), 0.5)
        >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)},
        ...                 {(0, 0): 0.0}, {(0, 0): np.zeros((0, 0))},
        ...                 {(0, 0): np.zeros((0, 0))}, {(0, 0): False},
        ...                 "common", "cvxopt", "optimal", 0.0, {(0, 0): J})
        >>> explain(c, ubar_sup=1.0, x2_sup=1.0).to_pandas()["value"].tolist()
        [0.0, 0.0, 1.0, 0.5, 1.0]
        """
        return explanation_table(self, per_pair=per_pair)

    def __str__(self):
        return explanation_text(self)

    def __repr__(self):
        return (f"BoundExplanation(kind={self.kind!r}, bound={self.bound:.4g}, "
                f"dominant={self.dominant.key!r}, pair={self.pair})")


def _certificate(cert):
    if not isinstance(cert, Certificate):
        raise PWATypeError("explain: expected a ctrl_pwa Certificate (from "
                           f"ctrl_pwa.certify), got {type(cert).__name__}.")
    if cert.structure != "common" and len(cert.pairs) > 1:
        raise CertificateError(
            "explain needs one M for all pairs (the bounds of D9 do), but "
            f"this certificate has structure='per_pair' with "
            f"{len(cert.pairs)} pairs; certify with structure='common'.")
    return cert


def _nonneg(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"explain: {name} must be a number, got "
                         f"{value!r}.") from None
    if not (np.isfinite(v) and v >= 0):
        raise ModelError(f"explain: {name} must be finite and >= 0, got "
                         f"{value!r}.")
    return v


def _term(key, value, bound, binding, pair=None, formula=None):
    name, formula0, knob = TERMS[key]
    formula = formula0 if formula is None else formula
    share = value / bound if bound > 0 else 0.0
    return BoundTerm(key, name, formula, float(value), float(share),
                     bool(binding), knob, pair)


def _bracket(cert, p, u, x, u2):
    """(keys, values) of pair p's bracket g1 u + g2 c + g3 x, or its
    commanded-input form when that is smaller (`Certificate.d_bar`)."""
    g1, _, g3 = cert.gains(p)
    dist = cert.disturbance_term(p)
    keys, vals = ("plan", "disturbance", "state"), (g1 * u, dist, g3 * x)
    h = None if u2 is None else cert.plan_gains(p)
    if h is not None:
        hu, hx, hG = h
        alt = (hG * u, dist, hx * x, hu * u2)
        if sum(alt) < sum(vals):
            keys, vals = ("plan_G", "disturbance", "state_Delta",
                          "commanded"), alt
    return keys, vals


def explain_precision(cert, S0=0.0, ubar_sup=None, x2_sup=None,
                      u2_sup=None):
    """The terms of the corrected a-priori precision of D9 (which replaces
    paper eqs. (16) and (27) of Theorems 1 and 2; an extension beyond the
    paper): S(0), sqrt(m), and per pair the plan forcing, the disturbance
    and the abstraction-state term, each times 2 / lambda.

    Parameters
    ----------
    cert : Certificate
        A certificate with one M for all pairs.
    S0 : float
        S at the initial joint state (0: the bound of the certificate).
    ubar_sup, x2_sup : float, optional
        sup ||u~_2|| and sup ||x_2||; default the weights ``certify`` used.
    u2_sup : float, optional
        sup ||L_j x_2 + u~_2|| (`Certificate.precision`).

    Returns
    -------
    BoundExplanation
        ``bound`` equals ``cert.precision(S0, ubar_sup, x2_sup, u2_sup)``.

    Raises
    ------
    CertificateError
        A per-pair certificate with more than one pair (no constant
        precision holds along switching runs).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> from ctrl_pwa.certification.explain import explain_precision
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> ex = explain_precision(cert, ubar_sup=1.0, x2_sup=1.0)
    >>> bool(np.isclose(ex.bound, cert.precision(0.0, 1.0, 1.0)))
    True
    >>> bool(np.isclose(ex.total(), ex.bound))
    True
    """
    cert = _certificate(cert)
    S0 = _nonneg("S0", S0)
    u = _nonneg("ubar_sup", cert.ubar_sup if ubar_sup is None else ubar_sup)
    x = _nonneg("x2_sup", cert.x2_sup if x2_sup is None else x2_sup)
    u2 = None if u2_sup is None else _nonneg("u2_sup", u2_sup)
    lam = float(cert.lam)
    sqm = math.sqrt(cert.m_max)
    brackets = {p: _bracket(cert, p, u, x, u2) for p in cert.pairs}
    # the pair whose bracket is largest (first on ties, as d_bar's max)
    worst = max(cert.pairs, key=lambda p: math.fsum(brackets[p][1]))
    steady = sqm + 2.0 * math.fsum(brackets[worst][1]) / lam
    bound = cert.precision(S0, u, x, u2_sup=u2)
    start_wins = S0 >= steady
    terms = [_term("S0", S0, bound, start_wins),
             _term("sqrt_m", sqm, bound, not start_wins)]
    keys, vals = brackets[worst]
    terms += [_term(k, 2.0 * v / lam, bound, not start_wins, worst)
              for k, v in zip(keys, vals)]
    per_pair = []
    for p in cert.pairs:
        keys, vals = brackets[p]
        per_pair += [_term(k, 2.0 * v / lam, bound,
                           p == worst and not start_wins, p)
                     for k, v in zip(keys, vals)]
    return BoundExplanation("corrected", float(bound), terms, worst,
                            per_pair, lam,
                            inputs={"S0": S0, "ubar_sup": u, "x2_sup": x,
                                    "u2_sup": u2})


def explain_trajectory(cert, time, pairs_t, x2, ubar, S0, *, at=None,
                       reference=None):
    """The terms of the comparison bound of D9 along sampled signals (the
    trajectory version of paper eqs. (16), (27); an extension beyond the
    paper): S(0) decayed, sqrt(m), the known signals and the disturbance,
    the last two also per pair.

    Each term is the response of beta' = -(lam/2) beta + forcing to its
    own forcing, with the closed form of
    `~ctrl_pwa.certification.bounds.trajectory_bound_samples`, so the
    terms add up to that function's value.

    Parameters
    ----------
    cert : Certificate
        A certificate with one M and one lambda for all pairs.
    time : array_like (T,)
        Non-decreasing sample times.
    pairs_t : sequence of tuple, length T
        The active pair at each sample.
    x2 : array_like (m, T)
        The abstraction state.
    ubar : array_like (q, T)
        The plan u~_2.
    S0 : float
        S at ``time[0]``.
    at : float, optional
        The time to explain (the nearest sample); default the sample where
        the bound is largest.
    reference : array_like (T,), optional
        The trajectory bound integrated with the run, kept in
        ``BoundExplanation.reference`` at the explained sample.

    Returns
    -------
    BoundExplanation

    Raises
    ------
    CertificateError
        The certificate has per-pair decay rates or per-pair M.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.certificate import Certificate
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.explain import explain_trajectory
    >>> J = JointSystem((0, 0), 1, 1, -1.5 * np.eye(2), [[1.0], [0.0]],
    ...                 [[0.0], [1.0]], [[0.5, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.5)
    >>> c = Certificate(2.0, [(0, 0)], {(0, 0): np.eye(2)}, {(0, 0): 0.0},
    ...                 {(0, 0): np.zeros((0, 0))}, {(0, 0): np.zeros((0, 0))},
    ...                 {(0, 0): False}, "common", "cvxopt",
    ...                 "optimal", 0.0, {(0, 0): J})
    >>> t = np.linspace(0.0, 20.0, 201)
    >>> ex = explain_trajectory(c, t, [(0, 0)] * 201, np.zeros((1, 201)),
    ...                         np.zeros((1, 201)), 3.0, at=20.0)
    >>> round(ex.bound, 6), ex.dominant.key     # -> cbar / (lam/2) = 0.5
    (0.5, 'disturbance')
    """
    cert = _certificate(cert)
    if cert.pair_lam is not None:
        raise CertificateError(
            "explain(kind='trajectory') takes apart the bound with one "
            "lambda for all pairs, but this certificate has per-pair decay "
            "rates (pair_lam); use kind='corrected', or certify with a "
            "single lam.")
    t = np.asarray(time, dtype=float).reshape(-1)
    T = t.size
    if T == 0:
        raise ModelError("explain: the run has no samples (time is empty).")
    x2 = np.asarray(x2, dtype=float).reshape(-1, T)
    ubar = np.asarray(ubar, dtype=float).reshape(-1, T)
    pairs_t = [tuple(int(k) for k in p) for p in pairs_t]
    if len(pairs_t) != T:
        raise ModelError(f"explain: {T} times but {len(pairs_t)} pairs; "
                         "give one active pair per sample.")
    if np.any(np.diff(t) < 0):
        raise ModelError("explain: time must be non-decreasing.")
    S0 = _nonneg("S0", S0)
    a = 0.5 * float(cert.lam)
    sqm = math.sqrt(cert.m_max)
    data = {}
    for p in set(pairs_t):
        cert.check_pair(p)
        J, R = cert.joints[p], cert.factor(p)
        data[p] = (R @ np.asarray(J.B1, dtype=float),
                   R @ np.asarray(J.B2, dtype=float),
                   cert.disturbance_term(p))
    # the forcing of each term at every sample (the disturbance term and
    # the known term of the pair active on the interval that starts there)
    dist = np.empty(T)
    known = np.empty(T)
    known_end = np.empty(T)   # the known term at k+1 with the pair of k
    for k, p in enumerate(pairs_t):
        F1, F2, c = data[p]
        dist[k] = c
        known[k] = float(np.linalg.norm(F1 @ x2[:, k] + F2 @ ubar[:, k]))
        if k + 1 < T:
            known_end[k] = float(np.linalg.norm(F1 @ x2[:, k + 1]
                                                + F2 @ ubar[:, k + 1]))
    # per interval: decay e, and the weights of the forcing at both ends
    h = np.diff(t)
    e = np.exp(-a * h)
    w0 = np.zeros(T - 1)          # weight of g at the left sample
    w1 = np.zeros(T - 1)          # weight of g at the right sample
    for k in range(T - 1):
        if h[k] <= 0:
            continue
        x = a * h[k]
        phi1 = -math.expm1(-x) / a
        lin = h[k] * phi1 - h[k] * h[k] * _psi(x)
        w1[k] = lin / h[k]
        w0[k] = phi1 - w1[k]
    e = np.where(h > 0, e, 1.0)
    inc = {"sqrt_m": (w0 + w1) * a * sqm,
           "known": w0 * known[:-1] + w1 * known_end[:-1],
           "disturbance": (w0 + w1) * dist[:-1]}
    series = {"time": t, "S0": np.empty(T), "sqrt_m": np.empty(T),
              "known": np.empty(T), "disturbance": np.empty(T)}
    cur = {"S0": S0, "sqrt_m": 0.0, "known": 0.0, "disturbance": 0.0}
    for key in cur:
        series[key][0] = cur[key]
    for k in range(T - 1):
        cur["S0"] = e[k] * cur["S0"]
        for key in inc:
            cur[key] = e[k] * cur[key] + inc[key][k]
        for key in cur:
            series[key][k + 1] = cur[key]
    total = series["S0"] + series["sqrt_m"] + series["known"] \
        + series["disturbance"]
    if at is None:
        K = int(np.argmax(total))
    else:
        K = int(np.argmin(np.abs(t - float(at))))
    bound = float(math.fsum(series[key][K] for key in cur))
    p_at = pairs_t[K]
    terms = [_term(key, series[key][K], bound, True,
                   formula=RUN_FORMULAS[key])
             for key in ("S0", "sqrt_m", "known", "disturbance")]
    # per pair: the forcing that entered while the pair was active,
    # decayed to t_K
    decay_to_K = np.ones(T - 1)
    if K > 0:
        # prod of e[j] for j in (k, K) = exp(-a (t_K - t_{k+1}))
        cum = np.concatenate([[0.0], np.cumsum(-np.log(e))])
        decay_to_K[:K] = np.exp(-(cum[K] - cum[1:K + 1]))
    per_pair = []
    seen = sorted(set(pairs_t[:max(K, 1)]))
    for p in seen:
        mask = np.array([q == p for q in pairs_t[:-1]], dtype=bool)
        mask[K:] = False
        for key in ("known", "disturbance"):
            v = float(np.sum(inc[key][mask] * decay_to_K[mask]))
            per_pair.append(_term(key, v, bound, True, p,
                                  formula=RUN_FORMULAS[key]))
    ref = None if reference is None else \
        float(np.asarray(reference, dtype=float).reshape(-1)[K])
    return BoundExplanation("trajectory", bound, terms, p_at, per_pair,
                            2.0 * a, time=float(t[K]), reference=ref,
                            series=series,
                            inputs={"S0": S0})


def _psi(x):
    """(1 - e^{-x}(1 + x)) / x^2, the same evaluation as in `bounds` (its
    Taylor series below x = 1e-3, where the closed form cancels)."""
    if x < 1e-3:
        return 0.5 - x / 3.0 + x * x / 8.0
    return (-math.expm1(-x) - x * math.exp(-x)) / (x * x)


def explain(obj, *, kind=None, S0=None, x1_0=None, x2_0=None,
            ubar_sup=None, x2_sup=None, u2_sup=None, at=None):
    """Take an error bound apart into its terms: which one dominates, as a
    share of the bound, and which knob moves it (an extension beyond the
    paper; the bound is the corrected precision of D9, which replaces
    paper eqs. (16) and (27), or a run's trajectory bound of D9).

    Parameters
    ----------
    obj : Certificate, ApproximateSimulation or ApproximateSimulationResponse
        A certificate (the a-priori precision with S(0) = ``S0``, default
        0; `explain_precision`), a set-up (`ApproximateSimulation.explain`:
        S(0) at ``x1_0``, ``x2_0``) or a run
        (`ApproximateSimulationResponse.explain`: the trajectory bound at
        ``at``, or with ``kind="corrected"`` the precision at the run's
        S(0) and sup norms).
    kind : {"corrected", "trajectory"}, optional
        For a run; default "trajectory".  A certificate or a set-up has
        only "corrected".
    S0 : float, optional
        For a certificate: S at the initial joint state (default 0).
    x1_0, x2_0 : array_like, optional
        For a set-up: the initial states.
    ubar_sup, x2_sup, u2_sup : float, optional
        For a certificate or a set-up: sup ||u~_2||, sup ||x_2|| (default
        the weights of ``certify``) and sup ||L x_2 + u~_2||.
    at : float, optional
        For a run: the time to explain (default where the bound is
        largest).

    Returns
    -------
    BoundExplanation
        ``print(ex)`` shows the table, ``ex.to_pandas()`` returns it.

    Raises
    ------
    PWATypeError
        ``obj`` is none of the types above.
    ModelError
        A keyword that does not apply to ``obj``, or an unknown ``kind``.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> import ctrl_pwa as cp
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                 np.array([[1.0, 1, 0]]), np.zeros((1, 1)), 0.1)
    >>> ex = cp.explain(cp.certify([J], lam=1.0), ubar_sup=1.0, x2_sup=2.0)
    >>> ex.dominant.key
    'state'
    """
    if kind is not None and kind not in EXPLAIN_KINDS:
        raise ModelError(f"explain: kind must be one of {EXPLAIN_KINDS}, got "
                         f"{kind!r}.")
    given = {k for k, v in (("S0", S0), ("x1_0", x1_0), ("x2_0", x2_0),
                            ("ubar_sup", ubar_sup), ("x2_sup", x2_sup),
                            ("u2_sup", u2_sup), ("at", at)) if v is not None}

    def refuse(allowed, what):
        extra = sorted(given - set(allowed))
        if extra:
            raise ModelError(f"explain: {', '.join(extra)} do(es) not apply "
                             f"to {what}; it takes {', '.join(allowed)}.")

    if isinstance(obj, Certificate):
        if kind not in (None, "corrected"):
            raise ModelError(
                "explain: a certificate alone has only the a-priori "
                "precision (kind='corrected'); for the trajectory bound "
                "explain a run, resp.explain().")
        refuse(("S0", "ubar_sup", "x2_sup", "u2_sup"), "a Certificate")
        return explain_precision(obj, 0.0 if S0 is None else S0, ubar_sup,
                                 x2_sup, u2_sup=u2_sup)
    method = getattr(obj, "explain", None)
    name = type(obj).__name__
    if method is None or not callable(method) or name not in (
            "ApproximateSimulation", "ApproximateSimulationResponse"):
        raise PWATypeError(
            "explain() takes a Certificate, an ApproximateSimulation or an "
            f"ApproximateSimulationResponse, got {name}.")
    if name == "ApproximateSimulation":
        refuse(("x1_0", "x2_0", "ubar_sup", "x2_sup", "u2_sup"),
               "an ApproximateSimulation")
        return method(x1_0, x2_0, ubar_sup, x2_sup,
                      kind=kind or "corrected", u2_sup=u2_sup)
    refuse(("at",), "a run (ApproximateSimulationResponse)")
    return method(kind=kind or "trajectory", at=at)
