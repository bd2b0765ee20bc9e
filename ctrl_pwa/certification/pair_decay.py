"""Per-pair decay rates for the trajectory bound, with the certificate's one
common M.

An extension beyond the paper (docs page "Tightness of the bounds",
Proposition P1).  A certificate proves (L3) for every pair with one
lambda.  With its Mbar fixed, each pair's (L3) is an LMI in (W_p,
lambda_p) alone, so the largest lambda_p of every pair is one small SDP;
the value is kept only after (L3) at lambda_p has been re-verified in
numpy (else the certificate's own lambda and W_p are used).  S is
continuous across switches because M is common, and the trajectory bound
integrates

    beta' = -(lambda_p / 2) beta + (lambda_p / 2) sqrt(m) + d_p(t)

with the active pair's numbers (`PairTrajectoryBound`); while sliding, the
simulator combines the two pairs' rates with the Filippov weights, which
is also a valid comparison (Proposition P1).  Use it with
``asim.simulate(..., decay=pair_decay_rates(cert))`` (and ``falsify``).

`pair_decay_rates` does not change the certificate
(``ctrl_pwa.certification.certificate``): the lambda_p are chosen after it, for its M.
`optimise_pair_rates` chooses them together with M: it alternates
between raising the lambda_p for the current M and re-solving M (with
``certify(joints, lam={pair: lambda_p})``, one common M) for those rates,
keeping an iterate only when the bound decreases.  Such a certificate
records its rates (``cert.pair_lam``), `Certificate.verify` checks each
pair's (L3) at its own rate, and ``asim.simulate`` then integrates the
per-pair trajectory bound by default.
"""

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..cluster import as_client, chunks_for, map_chunks
from .bounds import TrajectoryBound
from .certificate import Certificate
from ..config import get_default
from ..errors import CertificateError, ModelError
from .solve import certify as _certify

__all__ = ["PairDecay", "pair_decay_rates", "PairTrajectoryBound",
           "PairRateSearch", "optimise_pair_rates", "rated_certificate"]


@dataclass
class PairDecay:
    """Per-pair decay rates lambda_p >= cert.lam for a certificate's Mbar
    (an extension beyond the paper; see `pair_decay_rates`).

    Attributes
    ----------
    cert : Certificate
    lam : dict
        pair -> lambda_p (verified in numpy with ``W``).
    W : dict
        pair -> the S-procedure multiplier that goes with lambda_p.
    margin : dict
        pair -> lambda_max of (L3) at lambda_p, relative to its norm
        (<= the verification tolerance).
    """

    cert: Certificate
    lam: dict
    W: dict
    margin: dict = field(default_factory=dict)

    def trajectory_bound(self):
        """The `PairTrajectoryBound` of these rates (an extension beyond
        the paper; Proposition P1 on the docs page "Tightness of the
        bounds").

        Returns
        -------
        PairTrajectoryBound

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case2()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> dec = cp.pair_decay_rates(asim.certify(lam=1.0))
        >>> dec.trajectory_bound()
        PairTrajectoryBound(lam_min=..., pairs=5)
        """
        return PairTrajectoryBound(self)


def _l3(mats, Mb, W, lam):
    D = Mb.shape[0]
    blk = np.eye(D)
    if mats.lifted:
        blk[-1, -1] = 0.0
    X = mats.A.T @ Mb + Mb @ mats.A + lam * (blk @ Mb)
    if mats.E.shape[0]:
        X = X + mats.E.T @ W @ mats.E
    return 0.5 * (X + X.T), blk


def rated_certificate(cert, lam, W):
    """The certificate ``cert`` with per-pair decay rates ``lam`` (pair ->
    lambda_p) and multipliers ``W`` in its (L3) (paper eq. (15)
    with lambda per pair; an extension beyond the paper, Proposition P1
    on the docs page "Tightness of the bounds"), proven: a pair whose
    rate the floating-point proof does not pass falls back to the
    certificate's own lambda and W_p (which are proven).  Raises
    `CertificateError` naming the pair and the LMI if even that fails.

    Parameters
    ----------
    cert : Certificate
        A certificate with one common M.
    lam, W : dict
        pair -> lambda_p (>= cert.lam) and pair -> W_p.

    Returns
    -------
    Certificate
        With ``pair_lam`` = the kept rates; its proof is cached.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.certification.pair_decay import rated_certificate
    >>> case = cp.cases.case2()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> fast = {p: 10.0 * cert.lam for p in cert.pairs}   # too fast
    >>> rated_certificate(cert, fast, dict(cert.W)).pair_lam == {
    ...     p: 1.0 for p in cert.pairs}
    True
    >>> some = rated_certificate(cert, {p: 2.0 for p in cert.pairs},
    ...                          dict(cert.W))
    >>> some.pair_lam[(0, 0)], some.pair_lam[(4, 2)]
    (2.0, 1.0)
    """
    def build(rates, mults):
        return dataclasses.replace(
            cert, pair_lam={p: float(rates[p]) for p in cert.pairs},
            W={p: mults[p] for p in cert.pairs}, lam=float(cert.lam))

    lam = {p: float(lam.get(p, cert.lam_of(p))) for p in cert.pairs}
    W = {p: W.get(p, cert.W[p]) for p in cert.pairs}
    new = build(lam, W)
    rep = new.prove(raise_on_failure=False, bounds=False)
    if rep.ok:
        return new
    bad = {r.pair for r in rep.failures}
    if None in bad:                           # a global check: all pairs
        bad = set(cert.pairs)
    lam = {p: (cert.lam_of(p) if p in bad else v) for p, v in lam.items()}
    W = {p: (cert.W[p] if p in bad else v) for p, v in W.items()}
    new = build(lam, W)
    new.require_proof()
    return new


def _zero_affine_rows(W, J, lifted):
    """W with the rows the LMIs forbid zeroed: every affine row of a
    reduced pair, and the affine rows of a lifted cell whose affine
    entries have one sign ((L3)'s last diagonal entry -f'Wf must be
    >= 0, so W vanishes there; docs/scale.md)."""
    W = np.array(W, dtype=float)
    if not W.size:
        return W
    g = np.asarray(J.Ebar, float)[:, -1]
    aff = g != 0
    if np.any(aff) and (not lifted or not (np.any(g > 0)
                                           and np.any(g < 0))):
        W[aff, :] = 0.0
        W[:, aff] = 0.0
    return W


def _passes(mats, Mb, W, lam, rtol):
    X, _ = _l3(mats, Mb, W, lam)
    ev = float(np.linalg.eigvalsh(X).max())
    scale = max(1.0, float(np.linalg.norm(X, 2)))
    wmin = float(W.min()) if W.size else 0.0
    return ev <= rtol * scale and wmin >= 0.0, ev / scale


def _pair_rates(items, solver, rtol, margin):
    """The largest lambda_p of each pair of ``items`` ((pair, matrices,
    Mbar, the certificate's lambda_p, W_p, joint system)) with Mbar fixed:
    a list of (lambda_p, W_p, relative margin, raw) in the order of
    ``items``, raw the solver's (lambda_p, W_p) before the back-off or
    None (one chunk of the work `pair_decay_rates` hands to a Dask
    client)."""
    import cvxpy as cpy
    out = []
    for p, mats, Mb, lam0, W0, J in items:
        D = Mb.shape[0]
        blk = np.eye(D)
        if mats.lifted:
            blk[-1, -1] = 0.0
        b = mats.E.shape[0]
        lv = cpy.Variable()
        expr = mats.A.T @ Mb + Mb @ mats.A + lv * (blk @ Mb)
        cons = []
        Wv = None
        if b:
            Wv = cpy.Variable((b, b), symmetric=True)
            cons.append(Wv >= 0)
            expr = expr + mats.E.T @ Wv @ mats.E
        scale = max(1.0, float(np.linalg.norm(mats.A, 2)),
                    float(np.linalg.norm(mats.C, 2)) ** 2)
        cons.append(0.5 * (expr + expr.T) << -margin * scale * blk)
        prob = cpy.Problem(cpy.Maximize(lv), cons)
        best = (lam0, W0)
        raw = None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=solver)
            ok = prob.status in ("optimal", "optimal_inaccurate") \
                and lv.value is not None
        except cpy.error.SolverError:
            ok = False
        if ok:
            lp = float(lv.value)
            W = (np.clip(0.5 * (Wv.value + Wv.value.T), 0.0, None)
                 if Wv is not None else np.zeros((0, 0)))
            W = _zero_affine_rows(W, J, mats.lifted)
            raw = (lp, W)
            # back off a little from the solver's edge, then decide in numpy
            for shrink in (1e-6, 1e-4, 1e-2):
                cand = lp * (1.0 - shrink)
                if cand <= best[0]:
                    break
                if _passes(mats, Mb, W, cand, rtol)[0]:
                    best = (cand, W)
                    break
        if not _passes(mats, Mb, best[1], best[0], rtol)[0]:
            raise CertificateError(  # pragma: no cover - cert was verified
                f"pair {p}: (L3) fails at the certificate's own lambda.",
                pair=p)
        out.append((best[0], best[1],
                    _passes(mats, Mb, best[1], best[0], rtol)[1], raw))
    return out


def pair_decay_rates(cert, *, solver=None, rtol=None, margin=None,
                     client=None):
    """The largest decay rate lambda_p of every pair for the certificate's
    Mbar (its (L3), paper eqs. (15), (26), with lambda
    per pair; an extension beyond the paper, docs page "Tightness of the
    bounds", Proposition P1).

    For each pair: maximise lambda_p subject to
    Abar' Mbar + Mbar Abar + Ebar' W_p Ebar + lambar_p Mbar <= -margin I,
    W_p >= 0 elementwise, Mbar fixed (cvxpy); then recompute (L3) at
    lambda_p in numpy and keep it only if lambda_max <= rtol * ||L3||
    (``defaults["certificate.verify_rtol"]``) and lambda_p >= cert.lam;
    otherwise the certificate's lambda and W_p.

    Parameters
    ----------
    cert : Certificate
        A verified certificate with one common M.
    solver : str, optional
        cvxpy solver (default Clarabel if installed, else SCS).
    rtol : float, optional
    margin : float, optional
        Strictness margin of the SDP relative to max(1, ||Abar||,
        ||Cbar||^2); ``defaults["pair_decay.margin"]``
        (`~ctrl_pwa.tolerances.PAIR_DECAY_MARGIN`).  It only steers the
        solver: numpy decides.
    client : dask.distributed.Client, optional
        Solve the pairs' SDPs on its workers, in contiguous chunks of
        pairs combined in pair order (an extension beyond the paper;
        docs/scale.md, "On a cluster"): the same rates bit for bit.
        None (default): in this process.

    Returns
    -------
    PairDecay

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case2()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> dec = cp.pair_decay_rates(cert)
    >>> all(dec.lam[p] >= cert.lam for p in cert.pairs)
    True
    """
    import cvxpy as cpy
    client = as_client(client, "pair_decay_rates")
    if not isinstance(cert, Certificate):
        raise CertificateError("pair_decay_rates needs a ctrl_pwa "
                               f"Certificate, got {type(cert).__name__}.")
    if cert.structure != "common" and len(cert.pairs) > 1:
        raise CertificateError(
            "per-pair decay rates need one common M (S continuous across "
            "switches); certify with structure='common'.")
    cert.verify()
    rtol = get_default("certificate.verify_rtol", rtol)
    margin = get_default("pair_decay.margin", margin)
    if solver is None:
        solver = "CLARABEL" if "CLARABEL" in cpy.installed_solvers() \
            else "SCS"
    items = [(p, cert.matrices(p), cert.Mbar(p), cert.lam_of(p),
              np.asarray(cert.W[p], dtype=float), cert.joints[p])
             for p in cert.pairs]
    if client is None:
        found = _pair_rates(items, solver, rtol, margin)
    else:
        found = [r for part in map_chunks(
            client, _pair_rates,
            [items[a:b] for a, b in chunks_for(client, len(items))],
            solver, rtol, margin) for r in part]
    lam, Ws, margins, raw = {}, {}, {}, {}
    for (p, *_), (lp, W, mg, r) in zip(items, found):
        lam[p], Ws[p], margins[p] = lp, W, mg
        if r is not None:
            raw[p] = r
    # keep a rate only where the floating-point proof passes (issue 19:
    # a float check within rtol let a false (L3) through on Case 2); a
    # pair whose rate does not prove backs off further from the solver's
    # edge, down to the certificate's own (proven) lambda and W_p
    rated = rated_certificate(cert, lam, Ws)
    for shrink in (1e-4, 1e-3, 1e-2, 5e-2):
        short = [p for p in raw if rated.pair_lam[p] < lam[p]
                 and raw[p][0] * (1.0 - shrink) > cert.lam_of(p)]
        if not short:
            break
        for p in short:
            lam[p], Ws[p] = raw[p][0] * (1.0 - shrink), raw[p][1]
        rated = rated_certificate(cert, {**rated.pair_lam, **{
            p: lam[p] for p in short}}, {**rated.W, **{
                p: Ws[p] for p in short}})
    lam = dict(rated.pair_lam)
    Ws = {p: rated.W[p] for p in cert.pairs}
    return PairDecay(cert=cert, lam=lam, W=Ws, margin=margins)


class PairTrajectoryBound(TrajectoryBound):
    """The comparison bound with per-pair decay rates.

    beta' = (lambda_p / 2)(sqrt(m) - beta) + d_p(t), beta(0) = S(0), with
    the active pair p (Proposition P1 on the docs page "Tightness of the
    bounds"; extends the trajectory bound of D9).

    Parameters
    ----------
    decay : PairDecay or Certificate
        Per-pair rates for a certificate's M (`pair_decay_rates`), or a
        certificate certified with per-pair rates (``cert.pair_lam``,
        `optimise_pair_rates`), whose own verified rates are used.

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> case = cp.cases.case2()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> dec = cp.pair_decay_rates(asim.certify(lam=1.0))
    >>> tb = cp.PairTrajectoryBound(dec)
    >>> x2, u = np.zeros(2), np.zeros(2)
    >>> bool(tb.rate((0, 0), 5.0, x2, u) <= cp.TrajectoryBound(
    ...     dec.cert).rate((0, 0), 5.0, x2, u))
    True
    """

    def __init__(self, decay):
        if isinstance(decay, Certificate):
            if decay.pair_lam is None:
                raise CertificateError(
                    "PairTrajectoryBound: the certificate has one lambda "
                    "(pair_lam is None); pass pair_decay_rates(cert), or "
                    "certify with per-pair lam.")
            decay.require_proof()        # cached; CertificateError if not
            decay = PairDecay(cert=decay, lam=dict(decay.pair_lam),
                              W=dict(decay.W))
        else:
            # the rates must be proven with the certificate's M (a
            # PairDecay can be built by hand): CertificateError if not
            rated = dataclasses.replace(
                decay.cert, pair_lam=dict(decay.lam),
                W={**decay.cert.W, **decay.W}, lam=float(decay.cert.lam))
            rated.require_proof()
        super().__init__(decay.cert, check=False)
        self.decay = decay
        self._half = {p: 0.5 * float(v) for p, v in decay.lam.items()}

    def rate(self, pair, beta, x2, ubar):
        """beta' with the active pair's lambda_p (call it in the ODE):
        beta' = (lambda_p / 2)(sqrt(m) - beta) + d_p (Proposition P1 on the
        docs page "Tightness of the bounds"; an extension beyond the paper
        that refines the trajectory bound of D9).

        Parameters
        ----------
        pair : tuple (i, j)
            The active certified pair (0-based mode indices).
        beta : float
            Current value of the comparison bound beta.
        x2 : array_like (m,)
            Abstraction state x_2.
        ubar : array_like (q,)
            Plan input u~_2.

        Returns
        -------
        float

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> case = cp.cases.case2()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> tb = cp.PairTrajectoryBound(cp.pair_decay_rates(
        ...     asim.certify(lam=1.0)))
        >>> float(tb.rate((0, 0), tb.sqrt_m, np.zeros(2), np.zeros(2))) > 0
        True
        """
        F1, F2, c = self._data[pair]
        v = F1 @ x2 + F2 @ ubar
        return (self._half[pair] * (self.sqrt_m - beta)
                + math.sqrt(float(v @ v)) + c)

    def __repr__(self):
        lo = 2 * min(self._half.values())
        return (f"PairTrajectoryBound(lam_min={lo:.4g}, "
                f"pairs={len(self._data)})")


@dataclass
class PairRateSearch:
    """Result of `optimise_pair_rates` (an extension beyond the paper;
    docs page "Tightness of the bounds", section "Per-pair decay rates
    chosen with M").

    Attributes
    ----------
    cert : Certificate
        The best verified certificate; with per-pair rates
        (``cert.pair_lam``) unless no iterate improved on the start.
    start : Certificate
        The starting certificate (one common lambda).
    score : float
        The best score: max of the trajectory bound along the given run,
        or the corrected bound ``cert.bound`` when no run was given.
    start_score : float
        The score of the start (never smaller than ``score``).
    history : list of tuple
        (iteration, min lambda_p, max lambda_p, score or None, kept) for
        every iterate tried (score None: the LMIs failed at those rates).
    """

    cert: Certificate
    start: Certificate
    score: float
    start_score: float
    history: list = field(default_factory=list)


def optimise_pair_rates(asim, run=None, *, cert=None, fraction=None,
                        max_iter=None, kappa=None, disturbance=None,
                        solver=None):
    """Choose per-pair decay rates lambda_p together with the one common
    M to make the bound smaller (paper eqs. (15),
    (26) with lambda per pair; an extension beyond the paper,
    docs page "Tightness of the bounds", section "Per-pair decay rates
    chosen with M").

    Start from a certificate with one lambda (default: the usual lambda
    search, ``asim.certify`` with the weights of ``cert``).  Then, at most
    ``max_iter`` times: raise every pair's rate to
    lambda_p + fraction * (its largest feasible rate for the current M
    (`pair_decay_rates`) - lambda_p); re-solve M, m, U_p, W_p with these
    rates (``certify(joints, lam={pair: lambda_p})``, verified in numpy);
    keep the new certificate if its score is smaller, else stop.  The
    score is the max of the per-pair trajectory bound along ``run`` (a
    simulation with the certificate's own rates) or, without a run, the
    corrected bound ``cert.bound`` (which uses min_p lambda_p).  The
    result is never worse than the start, which is scored the same way
    (with its common lambda).

    Parameters
    ----------
    asim : ApproximateSimulation
        The system; its pairs' joint systems are certified.
    run : tuple, optional
        ``(T, x1_0, x2_0, ubar)`` as for `ApproximateSimulation.simulate`:
        the run along which the trajectory bound is minimised.
    cert : Certificate, optional
        The starting certificate (common M, one lambda); default the
        lambda search ``asim.certify()``.
    fraction : float, optional
        Share in (0, 1] of the step to the largest feasible rates;
        ``defaults["pair_decay.fraction"]``
        (`~ctrl_pwa.tolerances.PAIR_DECAY_FRACTION`).  Below 1 the
        re-solve keeps room to move M.
    max_iter : int, optional
        Iteration cap; ``defaults["pair_decay.max_iter"]``
        (`~ctrl_pwa.tolerances.PAIR_DECAY_MAX_ITER`).
    kappa : float, optional
        kappa of the bound along ``run`` (as in ``resp.bound``).
    disturbance : optional
        The disturbance of ``run`` (as in `simulate`).
    solver : str, optional
        cvxpy solver of `pair_decay_rates`.

    Returns
    -------
    PairRateSearch

    Raises
    ------
    CertificateError
        The start is not a common-M certificate or fails `verify`.
    ModelError
        ``fraction`` not in (0, 1] or ``max_iter`` < 0.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case2()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> res = cp.optimise_pair_rates(asim, cert=asim.certify(lam=1.0),
    ...                              max_iter=1)
    >>> res.score <= res.start_score, res.cert.verify().ok
    (True, True)
    """
    fraction = float(get_default("pair_decay.fraction", fraction))
    max_iter = int(get_default("pair_decay.max_iter", max_iter))
    if not 0.0 < fraction <= 1.0 or not math.isfinite(fraction):
        raise ModelError(f"optimise_pair_rates: fraction must be in (0, 1],"
                         f" got {fraction!r}.")
    if max_iter < 0:
        raise ModelError("optimise_pair_rates: max_iter must be >= 0, got "
                         f"{max_iter}.")
    if cert is None:
        cert = asim.certificate if asim.certificate is not None \
            else asim.certify()
    if not isinstance(cert, Certificate):
        raise CertificateError("optimise_pair_rates needs a ctrl_pwa "
                               f"Certificate, got {type(cert).__name__}.")
    cert.verify()
    joints = [cert.joints[p] for p in cert.pairs]

    def score(c):
        if run is None:
            return float(c.bound)
        T, x1_0, x2_0, ubar = run
        resp = asim.simulate(T, x1_0, x2_0, ubar, disturbance=disturbance,
                             certificate=c)
        kw = {} if kappa is None else {"kappa": kappa}
        return float(np.max(resp.bound("trajectory", **kw)))

    start, best = cert, cert
    best_score = start_score = score(cert)
    history = []
    for k in range(1, max_iter + 1):
        dec = pair_decay_rates(best, solver=solver)
        lam = {p: best.lam_of(p) + fraction * (dec.lam[p] - best.lam_of(p))
               for p in best.pairs}
        lo, hi = min(lam.values()), max(lam.values())
        try:
            new = _certify(joints, lam=lam, ubar_sup=best.ubar_sup,
                           x2_sup=best.x2_sup, backend=best.backend,
                           margin=best.margin)
        except CertificateError:
            history.append((k, lo, hi, None, False))
            break
        s = score(new)
        kept = s < best_score
        history.append((k, lo, hi, s, kept))
        if not kept:
            break
        best, best_score = new, s
    return PairRateSearch(cert=best, start=start, score=best_score,
                          start_score=start_score, history=history)
