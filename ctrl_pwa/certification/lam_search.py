"""The 1-D search of the decay rate lambda, UNTRUSTED: `search_lambda`
(the feasibility limit, then a golden section on the corrected D9 bound)
and `golden_section`.

Shared by both solvers of `~ctrl_pwa.certification.solve.certify` (the
monolithic LMIs of `ctrl_pwa.certification.lmi` and `ctrl_pwa.certification.constraint_generation`)
and by the gain co-design (`ctrl_pwa.synthesis.codesign`).  It only decides which
verified certificate is returned: ``attempt(lam)`` returns certificates
that passed `~ctrl_pwa.certification.certificate.Certificate.verify`.  An extension
beyond the paper (docs/solvers.md).
"""

import logging
import math
import numbers
import time

import numpy as np

from ..cluster import chunks_for, map_chunks
from ..config import get_default
from ..errors import CertificateError, ModelError
from .proof import proof_parts, proof_report, prove_part
from .proof_repair import repair_certificate

__all__ = []

_log = logging.getLogger(__name__)


def check_positive(name, value, allow_zero=True):
    """A real number (int, float or numpy scalar; not a string or a bool,
    which are refused rather than coerced) that is finite and > 0 (or
    >= 0 with ``allow_zero``): the check of `certify`'s and
    `certify_constraint_generation`'s numeric arguments, kept below both.

    Examples
    --------
    >>> from ctrl_pwa.certification.lam_search import check_positive
    >>> check_positive("margin", 1e-7, allow_zero=False)
    1e-07
    >>> try:
    ...     check_positive("margin", 0.0, allow_zero=False)
    ... except Exception as err:
    ...     print(type(err).__name__)
    ModelError
    """
    if isinstance(value, (bool, np.bool_)) or \
            not isinstance(value, numbers.Real):
        raise ModelError(f"certify: {name} must be a real number (int or "
                         f"float), got {type(value).__name__} {value!r}.")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ModelError(f"certify: {name} must be finite and "
                         f"{'>= 0' if allow_zero else '> 0'}, got {value!r}.")
    return v


_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def decay_rate(J):
    """Decay rate -max Re eig(A') of a pair's joint system ``J``."""
    return -float(np.max(np.linalg.eigvals(np.asarray(J.A_prime,
                                                      float)).real))


def claims_infeasible(status):
    """Whether a solver ``status`` claims that the LMIs are infeasible
    (picos/cvxpy "infeasible", Clarabel "PrimalInfeasible").  Weak or
    other claims are not counted: "infeasible_inaccurate",
    "AlmostPrimalInfeasible", a dual infeasibility, "infeasible or
    unbounded", and every other status (a failure, issue 19 item 6).

    Examples
    --------
    >>> from ctrl_pwa.certification.lam_search import claims_infeasible
    >>> [claims_infeasible(s) for s in ("infeasible", "PrimalInfeasible",
    ...  "infeasible_inaccurate", "DualInfeasible", "unknown", None)]
    [True, True, False, False, False, False]
    """
    s = str(status).lower().replace("_", " ").replace("-", " ")
    s = s.replace("primalinfeasible", "primal infeasible")
    if "infeasible" not in s:
        return False
    weak = ("inaccurate", "almost", "dual", "unbounded", "or ")
    return not any(w in s for w in weak)


class SolveFailure:
    """What an ``attempt(lam)`` of `search_lambda` returns when every
    solver path failed at ``lam`` without a claim of infeasibility: no
    information about lambda (a failure is not infeasibility, issue 19
    item 6; an extension beyond the paper).

    Parameters
    ----------
    status : str
        The solvers' statuses, for the record and the messages.

    Examples
    --------
    >>> from ctrl_pwa.certification.lam_search import SolveFailure
    >>> SolveFailure("solver error").status
    'solver error'
    """

    def __init__(self, status):
        self.status = str(status)

    def __repr__(self):
        return f"SolveFailure({self.status!r})"


#: The golden section of `search_lambda` reuses the best sample of the
#: bisection as one of its two first points when a bracket that puts it
#: there needs fewer solves, and is skipped when the bracket is already
#: within the width
#: (issue 21 item 6: fewer solves; the result is never worse, because the
#: best certificate of every solve is kept).  False: the search as before
#: (the baseline of benchmarks/bench_small_models.py).
REUSE_SAMPLES = True

#: The lambda search stops probing after this many failed solves (each
#: one has already been re-solved by the other paths); lam_max is then the
#: largest certified lambda, with the failures said in the record.
MAX_FAILED_SOLVES = 4


def search_lambda(attempt, joints, lam_range, lam_rtol, infeasible):
    """Search the decay rate lambda of paper eqs. (15)/(26) that
    gives the smallest corrected bound (paper Theorems 1 and 2; the
    search itself is an extension beyond the paper, see docs/solvers.md).

    Shared by both solvers of `certify` (the monolithic LMIs and
    `ctrl_pwa.certification.constraint_generation`).  Step 1 finds the feasibility limit
    lam_max (doubling from 2 x the slowest pair's decay rate, or bisection
    below it); step 2 runs a golden section for the smallest bound on
    (lo, lam_max), started from the bracket around the best sample of
    step 1 (for a unimodal bound the minimiser lies between its
    neighbours).  The golden section also stops once the lower envelope
    of the secants through its bracket's samples (`secant_floor`: a
    bound on the smallest value for a bound convex in lambda, an estimate
    otherwise) is within ``defaults["certificate.lam_search_stop_rtol"]``
    of the best bound (0: run it to ``lam_rtol``).  The certificate
    returned is always the best proven sample, so this can only cost the
    improvement the remaining samples would have found (measured: none on
    the paper's Cases 1 and 2, +3e-5 relative on the 6-cell PVTOL of
    benchmarks/bench_small_models.py, 3 solves of 18 fewer).  With a
    positive stop_rtol the bisection of step 1 also stops as soon as a
    certified sample has certified worse ones on both sides (the
    minimiser of a unimodal bound is then inside, and only lam_max, the
    largest certified lambda, is less precise); stop_rtol = 0 is the
    search as it was before (issue 21 item 6).

    Feasibility is monotone in lambda (a certificate at lambda is one at
    every smaller lambda, since Mbar > 0 in (L3)), so an *infeasible*
    lambda is an upper end of the bracket.  A *failed* one (`SolveFailure`:
    every solver path failed, none claimed infeasibility) says nothing:
    it never becomes an upper end.  The bisection then probes the lowest
    gap between the bracket's ends and the failures that is wider than
    ``lam_rtol`` (below a failure, then above it), at most
    `MAX_FAILED_SOLVES` failures; failures are recorded in
    ``search`` (bound inf: no bound is known there), in the returned
    certificate's ``status`` and in the log.

    Parameters
    ----------
    attempt : callable
        ``attempt(lam)`` returns a verified `Certificate`, None when the
        LMIs are infeasible at lam (a solver claims it, see
        `claims_infeasible`), or a `SolveFailure`.
    joints : dict
        The pairs' joint systems (for the initial bracket).
    lam_range : (lo, hi) or None
        The bracket; None starts from the pairs' decay rates and may grow.
    lam_rtol : float
        Relative width of the final bracket (of lam_max).
    infeasible : callable
        ``infeasible(lam)`` is called with the last infeasible (or failed)
        lambda when no lambda is feasible; it must raise
        `CertificateError`.  Below ``defaults["certificate.lam_search_floor"]``
        times the upper bracket the search stops.

    Returns
    -------
    Certificate
        The best certificate, with ``search`` (every (lam, bound) tried,
        bound None when infeasible, inf when every solver path failed) and
        ``lam_max``.

    Raises
    ------
    ModelError
        A malformed ``lam_range``.
    CertificateError
        No lambda certified: raised by ``infeasible``, or, when some
        lambdas failed, with ``reason="solver_failure"`` and the failed
        lambdas in the message.

    Examples
    --------
    >>> from ctrl_pwa.certification.lam_search import search_lambda
    >>> class C:                      # a stand-in: bound (lam - 1)^2 + 1
    ...     def __init__(self, lam):
    ...         self.lam, self.bound = lam, (lam - 1.0) ** 2 + 1.0
    ...     def annotated(self, **changes):
    ...         vars(self).update(changes)
    ...         return self
    >>> best = search_lambda(lambda lam: C(lam) if lam < 3 else None, {},
    ...                      (0.0, 4.0), 1e-3, None)
    >>> round(best.lam, 2), round(best.lam_max, 2)
    (1.0, 3.0)
    """
    log, best = [], [None]
    outcome = {}                  # lam -> "feasible" | "infeasible" | "failed"
    failed = {}                   # lam -> status

    def evaluate(lam):
        lam = float(lam)
        cert = attempt(lam)
        if isinstance(cert, SolveFailure):
            outcome[lam] = "failed"
            failed[lam] = cert.status
            log.append((lam, math.inf))
            _log.info("lambda search: every solver path failed at "
                      "lam=%.6g (%s); not counted as infeasible", lam,
                      cert.status)
            return None
        log.append((lam, None if cert is None else cert.bound))
        if cert is None:
            outcome[lam] = "infeasible"
            return None
        outcome[lam] = "feasible"
        if best[0] is None or cert.bound < best[0].bound:
            best[0] = cert
        return cert

    if lam_range is not None:
        try:
            lo_b, hi_b = (float(v) for v in lam_range)
        except (TypeError, ValueError):
            raise ModelError("certify: lam_range must be (lo, hi), got "
                             f"{lam_range!r}.") from None
        if not (np.isfinite(hi_b) and 0 <= lo_b < hi_b):
            raise ModelError("certify: lam_range must satisfy 0 <= lo < hi "
                             f"< inf, got {lam_range!r}.")
        expand = False
    else:
        rate = min(decay_rate(J) for J in joints.values())
        lo_b, hi_b = 0.0, (2.0 * rate if rate > 0 else 1.0)
        expand = True
    # 1. feasibility limit
    floor = get_default("certificate.lam_search_floor")
    stop_rtol = get_default("certificate.lam_search_stop_rtol")

    def bracketed():
        # a certified sample with certified worse ones on both sides: the
        # minimiser of a unimodal bound lies between them
        pts = sorted((lv, bv) for lv, bv in log
                     if bv is not None and bv < math.inf)
        k = min(range(len(pts)), key=lambda q: pts[q][1], default=0)
        return 0 < k < len(pts) - 1

    if evaluate(hi_b) is not None:
        lam_max = hi_b
        for _ in range(3 if expand else 0):   # S-procedure may allow more
            if evaluate(2.0 * lam_max) is None:
                break
            lam_max *= 2.0
    else:
        lam_max = _feasibility_limit(evaluate, outcome, lo_b, hi_b,
                                     lam_rtol, floor,
                                     bracketed if stop_rtol > 0 else None)
        if lam_max is None:
            _no_feasible_lambda(infeasible, outcome, failed, floor, hi_b)
    # 2. golden section on (lo_b, lam_max)
    cache = {float(lv): b for lv, b in log}

    def f(lam):
        if lam not in cache:
            c = evaluate(lam)
            cache[lam] = None if c is None else c.bound
        b = cache[lam]
        return np.inf if b is None else b

    pts = sorted((lv, bv) for lv, bv in cache.items()
                 if bv is not None and bv < np.inf and lo_b < lv <= lam_max)
    a, b, seed = lo_b, lam_max, None
    if pts:
        k = min(range(len(pts)), key=lambda q: pts[q][1])
        a = pts[k - 1][0] if k > 0 else lo_b
        b = pts[k + 1][0] if k + 1 < len(pts) else lam_max
        if REUSE_SAMPLES and lo_b < pts[k][0] < lam_max:
            a, b, seed = _seeded_bracket(a, pts[k][0], b,
                                         lam_rtol * lam_max, lo_b, lam_max)
    if not REUSE_SAMPLES or b - a > lam_rtol * lam_max:
        # (a bracket already within the width needs no solve: its best
        # sample is an end, and every solve is in cert.search)
        golden_section(f, a, b, width=lam_rtol * lam_max, seed=seed,
                       stop_rtol=stop_rtol,
                       ends=(f(a) if a in cache else math.inf,
                             f(b) if b in cache else math.inf))
    out = best[0].annotated(search=log, lam_max=float(lam_max))
    if failed:
        above = sorted(lv for lv in failed if lv > lam_max)
        note = (f"lambda search: every solver path failed at lam="
                f"{', '.join(f'{v:.6g}' for v in sorted(failed))} (not "
                "counted as infeasible)")
        hi_inf = min([v for v, o in outcome.items()
                      if o == "infeasible" and v > lam_max]
                     + [max(outcome)])
        open_gap = [v for v in above if v < hi_inf] and \
            hi_inf - lam_max > lam_rtol * hi_inf
        if above:
            note += (f"; lam_max {lam_max:.6g} is the largest certified "
                     f"lambda, the failed ones above it are not known to "
                     f"be infeasible")
        _log.log(logging.WARNING if open_gap else logging.INFO, "%s", note)
        out = out.annotated(status=f"{out.status}; {note}")
    return out


def _golden_calls(w, width, seeded):
    """Calls of f that `golden_section` makes on a bracket of width w."""
    n = 1 if seeded else 2
    while w > width:
        w *= _GOLDEN
        n += 1
    return n


def _seeded_bracket(a, x, b, width, lo_b=-np.inf, hi_b=np.inf):
    """A bracket for the golden section around the best sample x (a < x <
    b, f(x) <= f(a), f(b)): (a, b) itself, or the smallest bracket
    containing it in which x is one of the two golden points, when that
    needs fewer calls of f (the minimiser of a unimodal f lies in (a, b),
    so both are valid), within [lo_b, hi_b] (the search does not probe
    above its feasibility limit).  Returns (a', b', seed or None)."""
    best = (_golden_calls(b - a, width, False), a, b, None)
    for lo, hi in ((a, a + (x - a) / _GOLDEN),       # x the upper point
                   (b - (b - x) / _GOLDEN, b)):      # x the lower point
        if lo <= a and hi >= b and lo >= lo_b and hi <= hi_b:
            n = _golden_calls(hi - lo, width, True)
            if n < best[0]:
                best = (n, lo, hi, x)
    return best[1:]


def _feasibility_limit(evaluate, outcome, lo_b, hi_b, lam_rtol, floor,
                       bracketed=None):
    """Step 1 of `search_lambda` below a non-certified ``hi_b``: the
    largest certified lambda to ``lam_rtol`` of the smallest infeasible
    one, or None when none is found above ``floor * hi_b`` (or after
    `MAX_FAILED_SOLVES` failures).  The bracket [lo, hi] has a certified
    (or lo_b) lower end and an infeasible (or hi_b) upper end; failed
    lambdas inside split it.  The lowest gap wider than ``lam_rtol``
    is probed: below a failure first (solvers tend to fail near the
    edge), then above it, so a failure is never taken as an upper end.
    With ``bracketed`` the bisection also stops, at the largest certified
    lambda, as soon as ``bracketed()`` (the samples bracket the smallest
    bound, so the limit's last digits do not matter to the search)."""
    for _ in range(200):
        feas = [v for v, o in outcome.items() if o == "feasible"]
        lo = max(feas, default=lo_b)
        hi = min([v for v, o in outcome.items() if o == "infeasible"
                  and v > lo] + [hi_b])
        fails = sorted(v for v, o in outcome.items()
                       if o == "failed" and lo < v < hi)
        ends = [lo] + fails + [hi]
        wide = [k for k in range(len(ends) - 1)
                if ends[k + 1] - ends[k] > lam_rtol * hi]
        nfail = sum(o == "failed" for o in outcome.values())
        if feas and (not wide or (bracketed is not None and bracketed())):
            return lo
        if not feas and ends[1] <= floor * hi_b:
            return None
        if nfail >= MAX_FAILED_SOLVES:
            return lo if feas else None
        k = wide[0] if wide else 0
        evaluate(0.5 * (ends[k] + ends[k + 1]))
    return lo if feas else None      # pragma: no cover - 200 probes


def _no_feasible_lambda(infeasible, outcome, failed, floor, hi_b):
    """Raise: no lambda certified.  All infeasible: ``infeasible`` names
    the pair at the smallest lambda tried.  With failures: a
    `CertificateError` with reason "solver_failure" that lists them."""
    tried = sorted(outcome)
    inf = [v for v in tried if outcome[v] == "infeasible"]
    if not failed:
        infeasible(inf[0])
        raise CertificateError(   # pragma: no cover - infeasible raises
            f"certify: no feasible lambda found (smallest tried "
            f"{inf[0]:.6g}).", reason="infeasible")
    pair = None
    try:
        infeasible(tried[0])
    except CertificateError as err:
        pair, why = err.pair, f" At lam={tried[0]:.6g}: {err}"
    else:                                  # pragma: no cover
        why = ""
    stop = ("the failure cap was reached" if len(failed) >= MAX_FAILED_SOLVES
            else f"the search floor {floor:g} x {hi_b:.4g} was reached")
    raise CertificateError(
        f"certify: no lambda certified, and this is not shown to be "
        f"infeasibility: every solver path failed at lam="
        f"{', '.join(f'{v:.6g}' for v in sorted(failed))} (status "
        f"{failed[min(failed)]!r})"
        + (f" and the LMIs are infeasible at lam="
           f"{', '.join(f'{v:.6g}' for v in inf)}" if inf else "")
        + f"; {stop}. Give the states in comparable units, name another "
        f"solver, or give lam= or lam_range= explicitly.{why}",
        pair=pair, reason="solver_failure")


def golden_section(f, a, b, width=0.0, steps=None, seed=None,
                   stop_rtol=0.0, ends=(math.inf, math.inf)):
    """Golden-section search for a minimiser of a unimodal ``f`` on
    [a, b]: shrink the bracket until it is at most ``width`` wide, or for
    ``steps`` steps when given.  Only the calls of ``f`` matter (callers
    cache them and keep the best point); returns the final bracket.
    Used by the lambda search of paper eq. (15) and by the gain co-design's
    lambda search (extensions beyond the paper, docs/solvers.md).

    Parameters
    ----------
    f : callable
        The function, f(x) -> float (inf where undefined).
    a, b : float
        The initial bracket.
    width : float
        Stop when ``b - a <= width`` (ignored with ``steps``).
    steps : int, optional
        Number of shrinking steps instead of a width.
    seed : float, optional
        A point of (a, b) where f is known (the caller caches it): when it
        is one of the two first golden points (to rounding), it is used
        as that point, so its value costs no new call.
    stop_rtol : float
        Also stop when the lower envelope of the secants through the four
        points a < c < d < b (`secant_floor`; exact for a convex ``f``, an
        estimate otherwise) is within ``stop_rtol`` times the best value
        of it (0: never; an extension beyond the paper, issue 21 item 6).
    ends : (float, float)
        f(a) and f(b) when known (inf otherwise: no information), for
        ``stop_rtol``.

    Returns
    -------
    (a, b)

    Examples
    --------
    >>> from ctrl_pwa.certification.lam_search import golden_section
    >>> a, b = golden_section(lambda x: (x - 0.3) ** 2, 0.0, 1.0, 1e-6)
    >>> round(0.5 * (a + b), 5)
    0.3
    """
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    if seed is not None and a < seed < b:
        near = min((c, d), key=lambda x: abs(x - seed))
        if abs(near - seed) <= 1e-9 * (b - a):
            c, d = (seed, d) if near == c else (c, seed)
            c, d = min(c, d), max(c, d)
    fa, fb = (float(v) for v in ends)
    fc, fd = f(c), f(d)
    k = 0
    while (k < steps) if steps is not None else (b - a > width):
        if stop_rtol > 0:
            top = min(fa, fb, fc, fd)
            if np.isfinite(top) and top - secant_floor(
                    (a, c, d, b), (fa, fc, fd, fb)) <= stop_rtol * abs(top):
                break
        if fc <= fd:
            b, fb, d, fd = d, fd, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, fa, c, fc = c, fc, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
        k += 1
    return a, b


def secant_floor(xs, fs):
    """A lower bound on min f over [xs[0], xs[-1]] for a convex ``f``
    known at the increasing points ``xs`` (values ``fs``; inf where f is
    undefined or unknown): on each gap the largest of the secants through
    the neighbouring pairs of finite samples, extended into it (a convex
    f lies above every secant outside its own interval).  -inf when a gap
    has no such secant.  The stopping rule of `golden_section` (an
    extension beyond the paper, issue 21 item 6).

    Examples
    --------
    >>> from ctrl_pwa.certification.lam_search import secant_floor
    >>> f = lambda x: (x - 0.45) ** 2
    >>> xs = (0.0, 0.3, 0.6, 1.0)
    >>> lo = secant_floor(xs, [f(x) for x in xs])
    >>> bool(lo <= 0.0), round(lo, 4)
    (True, -0.0744)
    """
    xs = [float(x) for x in xs]
    fs = [float(v) for v in fs]
    lines = [(xs[i], fs[i], xs[i + 1], fs[i + 1]) for i in range(len(xs) - 1)
             if np.isfinite(fs[i]) and np.isfinite(fs[i + 1])]
    floor = math.inf
    for lo, hi in zip(xs[:-1], xs[1:]):
        # secants of the other gaps: valid on (lo, hi) by convexity
        ok = [(x0, f0, (f1 - f0) / (x1 - x0)) for x0, f0, x1, f1 in lines
              if x1 <= lo or x0 >= hi]
        if not ok:
            return -math.inf
        cand = [lo, hi]
        for i in range(len(ok)):
            for j in range(i + 1, len(ok)):
                (x0, f0, s0), (x1, f1, s1) = ok[i], ok[j]
                if s0 != s1:
                    x = (f1 - f0 + s0 * x0 - s1 * x1) / (s0 - s1)
                    if lo < x < hi:
                        cand.append(x)
        floor = min(floor, min(max(f0 + s0 * (x - x0) for x0, f0, s0 in ok)
                               for x in cand))
    return floor


def cluster_proof(client):
    """``prove(cert) -> ProofReport`` for `repair_certificate`: the proof
    of `~ctrl_pwa.certification.proof.prove_certificate` (``bounds=False``,
    no raise) with the pairs' part run on the workers of the Dask
    ``client`` in contiguous chunks (`~ctrl_pwa.certification.proof.
    proof_parts`), the rows combined in pair order: the same report, row
    for row (an extension beyond the paper; docs/scale.md).

    Examples
    --------
    Dask is not in the base test environment, so this example is skipped
    there (``# doctest: +SKIP``); tests/test_cluster.py runs it:

    >>> from dask.distributed import Client                # doctest: +SKIP
    >>> with Client(processes=False) as client:            # doctest: +SKIP
    ...     cluster_proof(client)(cert).ok
    True
    """
    def prove(cert):
        t0 = time.perf_counter()
        rows, parts = proof_parts(cert, chunks_for(client, len(cert.pairs)))
        if parts is not None:
            for chunk in map_chunks(client, prove_part, parts, False):
                rows.extend(chunk)
        return proof_report(rows, t0, raise_on_failure=False)
    return prove


def prove_or_repair(cert, client=None):
    """The certificate `certify` returns: ``cert`` once its floating-point
    proof passes (`Certificate.prove`, the trusted kernel
    `ctrl_pwa.certification.proof`; an extension beyond the paper, issue
    19), else the repaired certificate of `repair_certificate` (M, m, W
    scaled by 1 + eps, lambda by 1 - eta), with its bound recomputed.
    ``cert.repair`` records what was done (a `RepairInfo`; eps = eta = 0
    when the raw proof passed).  Raises `CertificateError` naming the pair
    and the LMI when no repair proves.  With a Dask ``client`` the proofs
    run on its workers (`cluster_proof`), with the same outcome.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)      # proven before it is returned
    >>> cert.prove().ok, cert.repair.eps
    (True, 0.0)
    """
    out, info = repair_certificate(
        cert, return_info=True,
        prove=None if client is None else cluster_proof(client))
    # the bound becomes the PROVEN precision (gains proven, rounded up)
    out = out.annotated(bound=out.precision(0.0, out.ubar_sup, out.x2_sup),
                        search=cert.search, lam_max=cert.lam_max,
                        repair=info)
    if info.eps > 0 or info.eta > 0:
        _log.info("certify: the raw proof failed (%s); repaired with eps=%g, "
                  "eta=%g: bound %.6g -> %.6g", info.report.worst,
                  info.eps, info.eta, cert.bound, out.bound)
    return out
