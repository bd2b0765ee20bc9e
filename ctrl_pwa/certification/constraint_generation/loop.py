"""Certificates for many pairs by constraint generation (an extension
beyond the paper; see ``docs/scale.md``).

The LMIs of paper eqs. (14) and (15) (Theorem 1) or paper eqs. (25)
and (26) (Theorem 2) with one common M (``structure="common"``)
are, for every pair p,

    (L1)  Mbar - Cbar' Cbar                          >= 0
    (L2)  Mbar - Ebar' U_p Ebar                      >  0
    (L3)  Abar' Mbar + Mbar Abar + Ebar' W_p Ebar + lambar Mbar <= 0

plus the objective's per-pair terms tau >= sum_k w_k^2 ||M^½ B_pk||^2 +
(lam/2)^2 m (see `ctrl_pwa.certify`).  With M and m fixed each pair's
(L2) and (L3) are LMIs in that pair's multipliers (U_p, W_p) alone.  So:

1. solve the problem on a *working set* of pairs (the master problem:
   (L3) of the working set, (L1) of an (L1) working set, the objective
   terms of every pair; (L2) is implied by (L1) with U_p = 0);
2. take every other pair with M, m fixed: (L1) and the objective term are
   numbers; (L3) is first tried with W_p = 0 (eigenvalues only), else by
   the pair's own small SDP in W_p;
3. the pairs that fail join the working set, worst first; repeat.

Whatever the loop does, the certificate returned holds one M for all
pairs and passes `Certificate.verify` on every pair, or it is not returned
(sound by construction).  At the end no pair outside the working set has
an objective term above the master's tau (up to
``defaults['constraint_generation.objective_rtol']``), so the objective
equals the optimum over all pairs to that tolerance: the master is a
relaxation of the full problem and its solution is feasible for it.

Pairs with identical LMI data (matrices, rows, weights) are stated once.

The degenerate lifted form
--------------------------
On a cell whose affine rows all have right-hand sides of one sign (an end
strip with one facet, or a cell containing the origin), the last diagonal
entry of (L3), -f' W f, is <= 0 with no margin, which forces the
multipliers of those rows to vanish: the lifted problem then has no
strictly feasible point and solvers return numbers that fail the
verification by about 1e-8.  When any pair is degenerate the problem is
stated in the reduced form: m = 0, the LMIs in omega only, and
multipliers only on the homogeneous rows (f_k = 0) of each cell.  This is
sound: the homogeneous rows define a cone that contains the cell, so the
S-procedure on that cone holds on the cell; an affine row's multipliers
are zero.

This module holds the loop; the master problem is in
`~ctrl_pwa.certification.constraint_generation.masters`, the checks with
M fixed and the per-pair multiplier SDPs in
`~ctrl_pwa.certification.constraint_generation.multipliers`, the per-pair
data in `~ctrl_pwa.certification.constraint_generation.packing`.
"""

import dataclasses
import logging
import math
import time

import numpy as np

from ..certificate import Certificate
from ..certificate_lmis import norm2
from ...cluster import (as_client, chunks_for, map_calls, map_chunks,
                       scatter_chunks)
from ...config import get_default
from ...errors import CertificateError, ModelError
from ...progress import bar as progress_bar
from ..lam_search import (SolveFailure, check_positive, claims_infeasible,
                          prove_or_repair, search_lambda)
from ..lmi import balance_scales
from .masters import MASTERS, master_clarabel, master_cvxpy, master_ipm
from .multipliers import check_margins, pair_multipliers, pair_multipliers_of
from .packing import PairData, cell_rows, lmi_form, mbar

__all__ = ["certify_constraint_generation", "ConstraintGenerationInfo",
           "AUTO_MIN_PAIRS", "CERTIFY_METHODS"]

#: Allowed values of ``certify(method=...)`` (``cp.CERTIFY_METHODS``;
#: `falsify`'s are `~ctrl_pwa.hierarchy.falsification.FALSIFY_METHODS`).
CERTIFY_METHODS = ("auto", "monolithic", "constraint_generation")

# the logger of the subpackage, named as before the split
logger = logging.getLogger(__package__)

#: ``certify(method="auto")`` with the common structure uses constraint
#: generation (block_sdp master) at every size unless the user names a
#: ``backend=`` or ``solver=``; from this many pairs on it does so even
#: then (a count).  Below it a named backend or solver gets the monolithic
#: LMIs of that backend, the cross-check path.  The measurements that
#: chose this are in docs/solvers.md.  Per-pair M and per-pair rates are
#: monolithic at every size.
AUTO_MIN_PAIRS = 40

#: Outside pairs are accepted when their (L1), (L3) eigenvalue margins are
#: at least -this fraction of the verification tolerance (so that the final
#: `Certificate.verify` passes with room to spare; a ratio).
_ACCEPT_FRACTION = 0.1


class ConstraintGenerationInfo(dict):
    """What the loop did, a dict with the keys below.  Returned by the
    constraint-generation `certify` of the LMIs of Theorems 1 and 2 (an
    extension beyond the paper; see ``docs/scale.md``, "Certificates by
    constraint generation").

    Parameters
    ----------
    rounds : int
        Master problems solved.
    working_set : sequence of tuple
        The pairs whose LMIs the last master problem stated.
    history : sequence of dict
        One dict per round: working-set size, violators, worst violation,
        master seconds.
    form : {"lifted", "reduced", "cone"}, optional
        The form of the LMIs.
    groups : int
        Number of distinct LMI data (identical pairs are stated once).
    multiplier_sdps : int
        Per-pair multiplier SDPs solved.
    fallbacks : int
        Master problems that Clarabel solved instead of the interior-point
        master (`ctrl_pwa.certification.block_sdp`): once that master has
        not converged, or has given numbers that fail the verification,
        every later round is solved by Clarabel, and each of them counts.
    seconds : float, optional
        Wall time of the loop.

    Examples
    --------
    >>> from ctrl_pwa.certification.constraint_generation import ConstraintGenerationInfo
    >>> info = ConstraintGenerationInfo(rounds=2)
    >>> info["rounds"], info["working_set"]
    (2, [])
    """

    def __init__(self, rounds=0, working_set=(), history=(), form=None,
                 groups=0, multiplier_sdps=0, fallbacks=0, seconds=None):
        super().__init__(rounds=rounds, working_set=list(working_set),
                         history=list(history), form=form, groups=groups,
                         multiplier_sdps=multiplier_sdps,
                         fallbacks=fallbacks, seconds=seconds)


def _embed(X, rows, b):
    out = np.zeros((b, b))
    if X is not None and len(rows):
        out[np.ix_(rows, rows)] = X
    return out


# ---------------------------------------------------------------------------
def _as_joints(joints):
    if isinstance(joints, dict):
        joints = list(joints.values())
    joints = list(joints)
    if not joints:
        raise ModelError("certify: no joint systems given (no admissible "
                         "pairs?); check the cells of the pairs.")
    out = {}
    for J in joints:
        p = tuple(int(k) for k in J.pair)
        if p in out:
            raise ModelError(f"certify: pair {p} appears twice in joints.")
        out[p] = J
    if len({J.N for J in out.values()}) > 1:
        raise ModelError("certify: the pairs have different joint "
                         "dimensions N = n + m.")
    return out


def certify_constraint_generation(joints, lam, *, solver=None, ubar_sup=1.0,
                                  x2_sup=1.0, margin=None, initial=None,
                                  batch=None, max_rounds=None,
                                  verify_rtol=None, objective_rtol=None,
                                  return_info=False, progress=None,
                                  diagnose=True, master="ipm", client=None,
                                  warm_start=None, balance="auto"):
    """Certify a common simulation function for many pairs by constraint
    generation (paper eqs. (14), (15) / (25),
    (26) with one M; an extension beyond the paper, see
    ``docs/scale.md`` and the module docs).

    Usually called through ``certify(..., method="constraint_generation")``
    (or ``method="auto"`` with many pairs), which validates the joint
    systems first.

    Parameters
    ----------
    joints : list or dict of JointSystem
    lam : float
        Decay parameter lambda > 0 (the lambda search lives in `certify`).
    solver : str, optional
        cvxpy solver of the master and multiplier problems (default
        "CLARABEL").
    ubar_sup, x2_sup : float
        The objective's weights, as in `certify`.
    margin : float, optional
        Strictness margin (default ``defaults['certificate.lmi_margin']``).
    initial : list of pairs, optional
        First working set (default: the slowest-decaying pairs and those
        with the largest objective weights).
    batch : int, optional
        Most pairs added per round (default max(4, 5% of the groups)).
    max_rounds : int, optional
        Round cap (default: enough to add every pair).
    verify_rtol : float, optional
        `Certificate.verify` tolerance (default
        ``defaults['certificate.verify_rtol']``).
    objective_rtol : float, optional
        An outside pair's objective term may exceed the master's tau by
        this relative amount (default
        ``defaults['constraint_generation.objective_rtol']``).
    return_info : bool
        Also return a `ConstraintGenerationInfo`.
    progress : bool or None
        Show a tqdm progress bar of the working set, one tick per pair
        added in a round (True or False); default (None) as
        `ctrl_pwa.set_progress`: only when standard error is a terminal.
        Log lines go to the ``ctrl_pwa.certification.constraint_generation``
        logger either way.
    master : {"ipm", "clarabel", "cvxpy"}
        How the master problem is solved: by the interior-point method of
        `ctrl_pwa.certification.block_sdp`, whose Schur complement is built from
        Kronecker products, with the objective terms of a working set of
        their own (default, fastest; a round where it does not converge
        is solved by Clarabel instead); as numpy-built sparse data passed
        to Clarabel directly, with the objective terms of every pair; or
        through cvxpy (``solver``) with the objective terms of the
        working set only.
    diagnose : bool
        When the master is infeasible, solve a relaxed problem to name the
        worst pair (default); False names the slowest-decaying pair of the
        working set without that extra solve (used inside the lambda
        search).
    client : dask.distributed.Client, optional
        Run the per-pair work on its workers (an extension beyond the
        paper, docs/scale.md): the pairs' data are sent once, in
        contiguous chunks (`ctrl_pwa.cluster.chunk_bounds`); each round
        sends M, m and gets back the chunks' (L1), (L3) margins and
        objective terms, combined in pair order; the multiplier SDPs of
        the failing outside pairs are solved there too.  The master
        problem stays here.  The certificate is bit for bit the one
        without a client.  None (default): everything in this process.
    warm_start : dict, optional
        A store, shared by the calls of one lambda search
        (`certify_search`), of the last converged block_sdp iterate per
        master shape: the master starts from it (shifted into the
        interior) instead of the cold start, measured 22 -> 14-15
        iterations on the PVTOL masters of
        benchmarks/bench_small_models.py (an extension beyond the paper,
        issue 21 item 6).  The certificate is verified and proven as
        always; it differs from the cold start's only within the
        solver's accuracy.  None (default): cold starts.
    balance : "auto", None or ndarray
        The balancing T of the joint state (`ctrl_pwa.certification.lmi.balance_scales`
        of ``joints``): "auto" (default) computes it here; the lambda
        search of `certify` computes it once and passes it (None: no
        balancing), since it depends on the joint systems only.

    Returns
    -------
    Certificate or (Certificate, ConstraintGenerationInfo)
        Verified on every pair (`Certificate.verify`) and proven
        (`Certificate.prove`, repaired if the raw proof fails, as `certify`
        does: ``cert.repair``), structure "common", backend "cvxpy"; its
        ``bound`` is the proven precision.

    Raises
    ------
    CertificateError
        The LMIs are infeasible at ``lam`` (names the worst pair), the
        solver's numbers fail the verification, or no repair proves them.

    Examples
    --------
    Twelve copies of a stable pair with slightly different dynamics,
    certified from a working set of two pairs:

    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.constraint_generation import \\
    ...     certify_constraint_generation
    >>> joints = [JointSystem((i, 0), 1, 1, np.diag([-2.0 - 0.1 * i, -1.0]),
    ...                       [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                       np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
    ...           for i in range(12)]
    >>> cert, info = certify_constraint_generation(
    ...     joints, lam=1.0, initial=[(11, 0), (10, 0)], return_info=True)
    >>> cert.verify().ok, len(cert.pairs), info["rounds"] >= 1
    (True, 12, True)
    """
    t_start = time.perf_counter()
    joints = _as_joints(joints)
    client = as_client(client, "certify")
    lam = check_positive("lam", lam, allow_zero=False)
    margin = check_positive("margin", get_default("certificate.lmi_margin",
                                                   margin), allow_zero=False)
    verify_rtol = get_default("certificate.verify_rtol", verify_rtol)
    objective_rtol = get_default("constraint_generation.objective_rtol",
                                 objective_rtol)
    solver = "CLARABEL" if solver is None else str(solver).upper()
    if master not in MASTERS:
        raise ModelError(f"certify: master must be one of {MASTERS}, "
                         f"got {master!r}.")
    form = lmi_form(joints)
    lifted = form == "lifted"
    N = next(iter(joints.values())).N
    # the rounds run in the balanced coordinates omega = T omega_s of the
    # monolithic problem (`balance_scales`, None when well scaled); the
    # certificate holds M = T^-1 M_s T^-1 and records T
    if isinstance(balance, str) and balance == "auto":
        balance = balance_scales(joints)
    elif balance is not None:
        balance = np.asarray(balance, dtype=float)
        if balance.shape != (N,) or not np.all(balance > 0):
            raise ModelError(
                f"certify: balance must be 'auto', None or {N} positive "
                f"scales (balance_scales of the joints), got shape "
                f"{balance.shape}.")
    # the S-procedure on the rows of each cell that the others do not
    # imply (`cell_rows`; computed once per joint system)
    keep = (cell_rows(joints) if lifted and get_default(
        "constraint_generation.reduce_rows") else {})
    pds = {p: PairData(J, lam, form, margin, ubar_sup, x2_sup, balance,
                       keep.get(p))
           for p, J in joints.items()}
    # identical LMI data: one representative per group
    groups = {}
    for p, pd in pds.items():
        groups.setdefault(pd.key, []).append(p)
    reps = {key: pds[ps[0]] for key, ps in groups.items()}
    keys = list(reps)
    wscale = max([w ** 2 * norm2(B) ** 2 for pd in reps.values()
                  for B, w in pd.terms]
                 + [pd.cweight for pd in reps.values()] + [0.0]) or 1.0
    info = ConstraintGenerationInfo(form=form, groups=len(keys), rounds=0,
                                    history=[], multiplier_sdps=0)

    # a pair without usable multipliers needs A' + lam/2 I Hurwitz (L3)
    for key in keys:
        pd = reps[key]
        if len(pd.rows) == 0 and pd.decay <= lam / 2.0:
            p = groups[key][0]
            raise CertificateError(
                f"certify: (L3) cannot hold for pair {p} at lam={lam:.4g}: "
                f"its closed loop decays at rate {pd.decay:.4g} < lam/2 and "
                f"its cell gives the S-procedure no homogeneous rows "
                f"({form} form). Try lam < {2 * pd.decay:.4g}, or faster "
                "gains K.", pair=p, margin=pd.decay - lam / 2.0,
                reason="infeasible")

    nk = len(keys)
    if batch is None:
        batch = max(4, int(math.ceil(0.05 * nk)))
    if initial is None:
        k0 = min(nk, max(4, int(math.ceil(2 * math.sqrt(nk)))))
        by_decay = sorted(keys, key=lambda k: reps[k].decay)
        by_weight = sorted(keys, key=lambda k: -reps[k].weight)
        work = []
        for a, b in zip(by_decay, by_weight):
            for k in (a, b):
                if k not in work and len(work) < k0:
                    work.append(k)
    else:
        want = {tuple(int(v) for v in p) for p in initial}
        work = [k for k in keys if any(p in want for p in groups[k])]
        if not work:
            work = keys[:1]
    # (L1) has a working set of its own (it involves M only): the pairs
    # with the largest C'C first
    # the objective terms have a working set of their own with the ipm
    # master (the largest weights first); Clarabel states all of them, the
    # cvxpy master those of the working set
    workT = list(work)
    if master == "ipm":
        for k in sorted(keys, key=lambda k: -reps[k].weight):
            if len(workT) >= 2 * len(work):
                break
            if k not in workT:
                workT.append(k)
    elif master == "clarabel":
        workT = list(keys)
    if master == "cvxpy" or len(work) == nk:
        # (every pair given as the first working set is the monolithic
        # problem: all of (L1) too)
        work1 = list(work)
    else:
        by_c = sorted(keys, key=lambda k: -norm2(reps[k].CtC))
        work1 = []
        for k in work + by_c:
            if len(work1) >= max(2, len(work) // 4):
                break
            if k not in work1:
                work1.append(k)
    if max_rounds is None:
        max_rounds = 2 + 2 * int(math.ceil(nk / max(1, batch)))
    shared = None
    if client is not None:
        # every pair's data travel once; each round only M, m
        allpd = [reps[k] for k in keys]
        cuts = chunks_for(client, nk)
        shared = scatter_chunks(client, [allpd[i:j] for i, j in cuts])
    bar = progress_bar(nk, "working set", unit="pair", enabled=progress)
    bar.update(len(work))
    outside_W = {}
    cert = None
    status = ""
    active = master             # the master's solver this round
    try:
        for rnd in range(1, max_rounds + 1):
            in_work = set(work)
            sec = 0.0
            if active == "ipm":
                M, m, vals, status, sec = master_ipm(
                    [reps[k] for k in work], [reps[k] for k in workT], N,
                    lifted, lam, wscale, [reps[k] for k in work1],
                    warm=warm_start)
                if M is None and claims_infeasible(status):
                    # a proven infeasibility verdict of block_sdp (its
                    # Farkas certificate): no Clarabel master
                    logger.info("constraint generation round %d: %s", rnd,
                                status)
                elif M is None:
                    # not converged: this round and the next are solved by
                    # Clarabel (which states every objective term)
                    logger.info("constraint generation round %d: %s, "
                                "solved by Clarabel instead", rnd, status)
                    workT = list(keys)
                    active = "clarabel"
            if active == "clarabel":
                if master == "ipm":     # every round Clarabel solves instead
                    info["fallbacks"] += 1
                M, m, vals, status, sec2 = master_clarabel(
                    [reps[k] for k in work], [reps[k] for k in keys], N,
                    lifted, lam, wscale, [reps[k] for k in work1])
                sec += sec2
            elif active == "cvxpy":
                M, m, vals, status, sec = master_cvxpy(
                    [reps[k] for k in work], N, lifted, lam, wscale, solver)
            if M is None:
                if not diagnose:
                    a = int(np.argmin([reps[k].decay for k in work]))
                    claim = claims_infeasible(status)
                    raise CertificateError(
                        f"certify (constraint generation): "
                        f"{'infeasible' if claim else 'the master failed'} "
                        f"at lam={lam:.4g} (status {status!r}); slowest pair"
                        f" of the working set {groups[work[a]][0]}.",
                        pair=groups[work[a]][0],
                        reason="infeasible" if claim else "solver_failure")
                _diagnose(reps, groups, work, N, lifted, lam, wscale, solver,
                          status)
            Mb = mbar(M, m, lifted)
            # every pair with M, m fixed: (L1), (L3) without multipliers,
            # the objective term (batched eigenvalues)
            allpd = [reps[k] for k in keys]
            if client is None:
                l1, l3, term = check_margins(allpd, Mb, M, m, lam, lifted,
                                      verify_rtol)
            else:
                # the same per-pair numbers, chunk by chunk on the workers
                parts = map_chunks(client, check_margins, shared, Mb, M, m, lam,
                                   lifted, verify_rtol)
                l1, l3, term = (np.concatenate([q[j] for q in parts])
                                for j in range(3))
            in_workT = set(workT)
            widx = [a for a, k in enumerate(keys) if k in in_workT]
            # objective level of the master, recomputed in numpy
            tau = float(term[widx].max())
            in_work1 = set(work1)
            outside_W = {}
            viol, viol1, violT = [], [], []
            nsdp = 0
            kinds = {"L1": 0, "L3": 0, "objective": 0}
            acc = -_ACCEPT_FRACTION * verify_rtol
            tlim = tau * (1.0 + objective_rtol) + 1e-300
            bad3 = [a for a, k in enumerate(keys)
                    if k not in in_work and l3[a] < acc]
            # the pair's own multiplier SDP, if few enough fail
            if bad3 and len(bad3) <= 2 * batch:
                args = (Mb, M, m, lam, lifted, verify_rtol, solver)
                if client is None:
                    found = pair_multipliers([allpd[a] for a in bad3], *args)
                else:
                    # on the workers that hold the pairs' data: only the
                    # indices travel, and the multipliers back
                    calls = []
                    for fut, (i, j) in zip(shared, cuts):
                        loc = [a - i for a in bad3 if i <= a < j]
                        if loc:
                            calls.append((fut, loc) + args)
                    found = [r for part in map_calls(
                        client, pair_multipliers_of, calls) for r in part]
                nsdp += len(bad3)
                for a, (Wp, l3w) in zip(bad3, found):
                    if Wp is not None and l3w >= acc:
                        outside_W[keys[a]] = Wp
                        l3[a] = l3w
            for a, k in enumerate(keys):
                if k not in in_work1 and l1[a] < acc:
                    viol1.append((-l1[a], k))
                    kinds["L1"] += 1
                if k not in in_workT and term[a] > tlim:
                    violT.append(((term[a] - tau) / max(tau, 1e-300), k))
                    kinds["objective"] += 1
                if k not in in_work and l3[a] < acc:
                    viol.append((-l3[a], k))
                    kinds["L3"] += 1
            if master == "cvxpy":
                # its objective terms are those of the working set
                viol = sorted(viol + [v for v in violT
                                      if v[1] not in {k for _, k in viol}],
                              key=lambda t: -t[0])
                violT = []
            viol1.sort(key=lambda t: -t[0])
            viol.sort(key=lambda t: -t[0])
            violT.sort(key=lambda t: -t[0])
            worst = max([v for v, _ in viol[:1] + viol1[:1] + violT[:1]]
                        + [0.0])
            info["history"].append(dict(round=rnd, working_set=len(work),
                                        working_set_L1=len(work1),
                                        working_set_objective=len(workT),
                                        violators=len(viol) + len(viol1)
                                        + len(violT),
                                        worst=worst,
                                        kinds=kinds,
                                        master_seconds=sec,
                                        multiplier_sdps=nsdp))
            info["multiplier_sdps"] += nsdp
            logger.info("constraint generation round %d: working set %d "
                        "(L1: %d) of %d, violators: L1 %d, L3 %d, objective "
                        "%d, worst violation %.3e, master %.2f s (%s)", rnd,
                        len(work), len(work1), nk, kinds["L1"], kinds["L3"],
                        kinds["objective"], worst, sec, status)
            info["rounds"] = rnd
            if not viol and not viol1 and not violT:
                # the solver that solved this master, as the status says
                used = "block_sdp" if active == "ipm" else solver
                cert = _assemble(joints, pds, groups, reps, work, vals,
                                 outside_W, M, m, lam, lifted, form, status,
                                 used, ubar_sup, x2_sup, margin,
                                 time.perf_counter() - t_start, rnd,
                                 balance)
                rep = cert.verify(rtol=verify_rtol, raise_on_failure=False)
                if rep.ok:
                    break
                # a pair failed the final verification: add it, or give up
                # if the master's own numbers fail
                bad = {pr.pair for pr in rep.failures if pr.pair is not None}
                add = [pds[p].key for p in bad if pds[p].key not in in_work
                       or pds[p].key not in in_work1]
                if not add and active == "ipm":
                    # the interior-point numbers fail on the working set:
                    # solve the rounds from here on with Clarabel
                    logger.info("constraint generation round %d: block_sdp "
                                "numbers fail the verification, Clarabel "
                                "instead", rnd)
                    active = "clarabel"
                    workT = list(keys)
                    cert = None
                    continue
                if not add:
                    p, lmi, mg = rep.worst
                    raise CertificateError(
                        f"certify (constraint generation): the solver "
                        f"{solver} (status {status!r}) returned numbers that "
                        f"fail the numpy re-verification at lam={lam:.4g}: "
                        f"pair {p}, check {lmi}, margin {mg:.3e}. Try a "
                        "smaller lam or a larger margin.", pair=p, margin=mg,
                        reason="solver_failure")
                cert = None
                viol = [(0.0, k) for k in add if k not in in_work]
                viol1 = [(0.0, k) for k in add if k not in in_work1]
            new = [k for _, k in viol[:batch]]
            work = work + new
            if master == "cvxpy":
                work1 = list(work)      # the cvxpy master states (L1) there
                workT = list(work)
            else:
                work1 = work1 + [k for _, k in viol1[:batch]]
                workT = workT + [k for _, k in violT[:batch]
                                 if k not in in_workT]
            bar.update(len(new))
        else:
            raise CertificateError(
                f"certify (constraint generation): no certificate after "
                f"{max_rounds} rounds (working set {len(work)} of {nk}); "
                "raise max_rounds.", pair=groups[work[-1]][0],
                reason="solver_failure")
    finally:
        bar.close()
        if shared is not None:
            client.cancel(shared)
    info["working_set"] = [groups[k][0] for k in work]
    info["seconds"] = time.perf_counter() - t_start
    est = cert.precision_estimate(0.0, ubar_sup, x2_sup)
    cert = dataclasses.replace(cert, bound=est, search=[(lam, est)])
    # no proof: not a certificate (issue 19); the bound becomes the proven
    # precision, and a raw proof that fails is repaired or refused
    cert = prove_or_repair(cert, client)
    cert = cert.annotated(search=[(lam, cert.bound)])
    return (cert, info) if return_info else cert


def _assemble(joints, pds, groups, reps, work, vals, outside_W, M, m, lam,
              lifted, form, status, solver, ubar_sup, x2_sup, margin,
              elapsed, rounds, balance=None):
    """The certificate of the last round, in the original coordinates:
    M = T^-1 M_s T^-1 (exact: T holds powers of two) with ``balance`` T
    recorded, as the monolithic path does; U, W and m are unchanged by the
    congruence."""
    pairs = list(joints)
    if balance is not None:
        M = M / balance[:, None] / balance[None, :]
    U, W = {}, {}
    for key, ps in groups.items():
        pd = reps[key]
        Uk, Wk = vals.get(key, (None, None))
        if key in outside_W:
            Uk, Wk = None, outside_W[key]
        for p in ps:
            U[p] = _embed(Uk, pd.rows, pd.b)
            W[p] = _embed(Wk, pd.rows, pd.b)
    return Certificate(
        lam=float(lam), pairs=pairs, M={p: M for p in pairs},
        m={p: (float(m) if lifted else 0.0) for p in pairs}, U=U, W=W,
        lifted={p: lifted for p in pairs}, structure="common",
        solver=solver,
        status=(f"{status} (constraint generation: {rounds} rounds, working "
                f"set {len(work)} of {len(groups)} distinct pairs, {form} "
                "form)"),
        solve_time=float(elapsed), joints=dict(joints),
        ubar_sup=float(ubar_sup), x2_sup=float(x2_sup), margin=float(margin),
        backend="cvxpy",
        balance=None if balance is None else np.array(balance, dtype=float))


def _diagnose(reps, groups, work, N, lifted, lam, wscale, solver, status):
    """The master failed: find the most violated pair of the working set
    with the relaxed problem (smallest common violation s) and raise."""
    wl = [reps[k] for k in work]
    cap = 1e3 * N * max([1.0] + [norm2(pd.CtC) for pd in wl])
    M, m, vals, rstatus, _ = master_cvxpy(wl, N, lifted, lam, wscale, solver,
                                     relax=True, cap=cap)
    worst_key, worst = work[0], None
    if M is not None and "_slack" in vals:
        Mb = mbar(M, m, lifted)
        Ws = [vals.get(pd.key, (None, None))[1] for pd in wl]
        _, l3, _ = check_margins(wl, Mb, M, m, lam, lifted, 0.0, W=Ws)
        sl = vals["_slack"]
        a = int(np.argmax(sl))
        worst_key, worst = work[a], float(l3[a])
        where = (f"worst pair {groups[worst_key][0]}: it carries the largest "
                 f"share of the least total (L3) violation (slack "
                 f"{sl[a]:.3e}; relative (L3) margin {worst:.3e})")
    else:
        a = int(np.argmin([pd.decay for pd in wl]))
        worst_key = work[a]
        where = (f"worst pair {groups[worst_key][0]} (slowest decay rate "
                 f"{wl[a].decay:.4g}; the relaxed problem also failed: "
                 f"{rstatus})")
    p = groups[worst_key][0]
    raise CertificateError(
        f"certify (constraint generation): the LMIs (LMI_M), (LMI_stable) "
        f"are infeasible at lam={lam:.4g} on a working set of {len(work)} "
        f"pairs (status {status!r}); {where}. Try a smaller lam, faster "
        "gains K (place poles further left), or check the cells.",
        pair=p, margin=worst,
        reason="infeasible" if claims_infeasible(status) else
        "solver_failure")


# ---------------------------------------------------------------------------
# the hook of `certify` and the lambda search
# ---------------------------------------------------------------------------
def use_constraint_generation(method, joints, structure, *, named=False):
    """Whether `ctrl_pwa.certify` hands the problem to constraint
    generation: ``method="constraint_generation"``, or ``"auto"`` with the
    common structure, unless ``named`` (the user named a backend or a
    solver) with fewer than `AUTO_MIN_PAIRS` pairs: that request is
    honoured by the monolithic LMIs (issue 21 item 6; an extension beyond
    the paper, docs/solvers.md).

    Examples
    --------
    >>> from ctrl_pwa.certification.constraint_generation.loop import use_constraint_generation
    >>> use_constraint_generation("auto", {(0, 0): None}, "common")
    True
    >>> use_constraint_generation("auto", {(0, 0): None}, "common", named=True)
    False
    >>> use_constraint_generation("auto", {(0, 0): None}, "per_pair")
    False
    """
    if method not in CERTIFY_METHODS:
        raise ModelError(f"certify: method must be one of "
                         f"{CERTIFY_METHODS}, got {method!r}.")
    if method == "monolithic":
        return False
    if method == "constraint_generation":
        if structure != "common":
            raise ModelError(
                "certify: method='constraint_generation' needs "
                "structure='common' (with per-pair M the pairs are already "
                "independent problems); use method='monolithic'.")
        return True
    return structure == "common" and (not named
                                      or len(joints) >= AUTO_MIN_PAIRS)


@dataclasses.dataclass(frozen=True, eq=False)
class SearchOptions:
    """The options of `certify_constraint_generation` that `certify_search`
    passes unchanged to every lambda it tries (an extension beyond the
    paper, issue 20 item 7): built once by `certify` from its keyword
    arguments.  ``client`` is a Dask client or None."""

    solver: object = None
    ubar_sup: float = 1.0
    x2_sup: float = 1.0
    margin: float = None
    client: object = None

    def run(self, joints, lam, *, initial=None, diagnose=True,
            warm_start=None, balance="auto"):
        """`certify_constraint_generation` at ``lam`` with these options:
        (certificate, `ConstraintGenerationInfo`)."""
        return certify_constraint_generation(
            joints, lam, solver=self.solver, ubar_sup=self.ubar_sup,
            x2_sup=self.x2_sup, margin=self.margin, initial=initial,
            return_info=True, diagnose=diagnose, client=self.client,
            warm_start=warm_start, balance=balance)


def certify_search(joints, lam, options, *, lam_range=None, lam_rtol=None,
                   resolve=None):
    """`certify` by constraint generation, with the lambda search of the
    monolithic path (bisection for the feasibility limit, then golden
    section on the corrected bound; paper Theorems 1 and 2) when ``lam``
    is None.  Every lambda starts from the union of the working sets found
    so far, which do not depend on lambda much.  ``options`` (a
    `SearchOptions`) are those of `certify_constraint_generation`; its
    Dask ``client`` runs the per-pair work and the proofs on its workers
    (bit for bit the same certificate).  ``resolve(lam)`` (optional;
    `certify` gives the monolithic LMIs for few pairs) re-solves a lambda
    at which the loop failed without a claim of infeasibility, before it
    counts as a failure (issue 19 item 6).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.constraint_generation.loop import (
    ...     SearchOptions, certify_search)
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify_search({(0, 0): J}, None, SearchOptions(margin=1e-7),
    ...                       lam_rtol=0.05)
    >>> cert.verify().ok, bool(0 < cert.lam < 2.0), len(cert.search) > 3
    (True, True, True)
    """
    lam_rtol = get_default("certificate.lam_search_rtol", lam_rtol)
    work, warm = [], {}         # working set, block_sdp iterates (masters)
    # T of the balancing does not depend on lambda: computed once
    balance = balance_scales(_as_joints(joints))
    if lam is not None:
        cert, info = options.run(joints, lam, balance=balance)
        return cert                  # proven (or repaired) before returned

    def attempt(lv):
        try:
            cert, info = options.run(joints, lv, initial=work or None,
                                     diagnose=False, warm_start=warm,
                                     balance=balance)
            # proven (or repaired) before returned: no proof, no certificate
        except CertificateError as err:
            if getattr(err, "reason", None) == "infeasible":
                logger.info("certify: lam=%.6g -> infeasible", lv)
                return None
            # a failure is not infeasibility: the search never brackets on
            # it (issue 19 item 6)
            logger.info("certify: lam=%.6g -> solver failed: %s", lv, err)
            if resolve is not None:
                return resolve(lv)
            return SolveFailure(str(err))
        for p in info["working_set"]:
            if p not in work:
                work.append(p)
        logger.info("certify: lam=%.6g -> %s (%d rounds, working set %d)", lv,
                  cert.bound, info["rounds"], len(info["working_set"]))
        return cert

    def infeasible(lv):
        # name the worst pair properly at the last lambda tried
        options.run(joints, lv, balance=balance)

    return search_lambda(attempt, joints, lam_range, lam_rtol, infeasible)
