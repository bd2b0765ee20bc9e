"""`certify`: the lambda search and the failure diagnosis, UNTRUSTED.

`certify` checks its arguments, solves the LMIs of `ctrl_pwa.certification.lmi` at one
lambda or searches lambda (bisection for the feasibility limit, then a
golden-section search on the corrected D9 bound), and explains a failure
(`_diagnose`: the tightest pair, from the numpy verification of the best
or of a relaxed solution).  Every certificate it returns passed
`~ctrl_pwa.certification.certificate.Certificate.verify` (the trusted numpy check in
`ctrl_pwa.certification.certificate`); the search only decides which verified
certificate is returned.
"""

import dataclasses
import logging


import numpy as np

from .constraint_generation import loop as _cg
from .. import progress as _progress
from .certificate import STRUCTURES
from .certificate_lmis import scale_spread
from .certificate_verify import INFEASIBLE_HINT
from ..cluster import as_client
from ..config import get_default
from ..errors import (CertificateError, DimensionError, ModelError,
                     real_array, reject_unknown_keywords)
from .lam_search import (SolveFailure, check_positive, claims_infeasible,
                         decay_rate, prove_or_repair, search_lambda)
from .lmi import (attempt_lmis, backend_solver, balance_scales,
                  make_certificate, solve_lmis)

__all__ = ["certify"]

_log = logging.getLogger(__name__)


def _check_joints(joints, structure):
    if isinstance(joints, dict):
        joints = list(joints.values())
    try:
        joints = list(joints)
    except TypeError:
        raise ModelError("certify: joints must be a list of JointSystem "
                         f"objects, got {type(joints).__name__}.") from None
    if not joints:
        raise ModelError("certify: no joint systems given (no admissible "
                         "pairs?); check the cells of the pairs.")
    out = {}
    for J in joints:
        try:
            p = tuple(int(k) for k in J.pair)
            N = int(J.N)
        except (AttributeError, TypeError, ValueError):
            raise ModelError("certify: every element of joints must be a "
                             "JointSystem (with .pair, .A_prime, .B1, .B2, "
                             f".C_prime, .Ebar, .c_bound); got "
                             f"{type(J).__name__}.") from None
        if p in out:
            raise ModelError(f"certify: pair {p} appears twice in joints.")
        shapes = {"A_prime": ((N, N), J.A_prime), "B1": ((N, None), J.B1),
                  "B2": ((N, None), J.B2), "C_prime": ((None, N), J.C_prime),
                  "Ebar": ((None, N + 1), J.Ebar)}
        for name, (shape, val) in shapes.items():
            arr = real_array(f"certify: pair {p}: {name}", val,
                             "real matrices (the real form of the system)")
            if arr.ndim != 2 or any(s is not None and s != a
                                    for s, a in zip(shape, arr.shape)):
                raise DimensionError(
                    f"certify: pair {p}: {name} has shape {arr.shape}, "
                    f"expected {tuple('*' if s is None else s for s in shape)}"
                    f" (N = n + m = {N}).")
            if not np.all(np.isfinite(arr)):
                raise ModelError(f"certify: pair {p}: {name} contains NaN "
                                 "or inf.")
        cb = float(J.c_bound)
        if not (np.isfinite(cb) and cb >= 0):
            raise ModelError(f"certify: pair {p}: c_bound must be a finite "
                             f"number >= 0, got {J.c_bound!r}.")
        out[p] = J
    Ns = {J.N for J in out.values()}
    if len(Ns) > 1:
        raise DimensionError(f"certify: the pairs have different joint "
                             f"dimensions N = n + m: {sorted(Ns)}.")
    if structure not in STRUCTURES:
        raise ModelError(f"certify: structure must be one of {STRUCTURES}, "
                         f"got {structure!r}.")
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class SolveOptions:
    """The options of the monolithic LMIs that travel together through
    `attempt_or_fallback`, its re-solves, the lambda search and the
    diagnosis (an extension beyond the paper, issue 20 item 7): built once
    by `certify` from its keyword arguments.  ``balance`` is the balancing
    T of `ctrl_pwa.certification.lmi.balance_scales` (or None)."""

    structure: str
    ubar_sup: float
    x2_sup: float
    margin: float
    solver: object
    verbose: bool
    backend: str
    balance: object

    def lmi_arguments(self):
        """The keyword arguments of `attempt_lmis` (all of the fields)."""
        return {f.name: getattr(self, f.name)
                for f in dataclasses.fields(self)}


def _lifted_flags(joints, structure):
    if structure == "common":
        anyaff = any(not J.is_cone for J in joints.values())
        return {p: anyaff for p in joints}
    return {p: not J.is_cone for p, J in joints.items()}


def _hint(joints, status, balance):
    """What to change.  An infeasible problem (claimed by the solver,
    `claims_infeasible`) gets the lambda / gains hint; any other status
    (a failure, or a weak claim such as "infeasible_inaccurate") of badly
    scaled data (entries spread by more than
    ``defaults["certificate.scaling_spread"]`` even after the balancing)
    gets the units hint instead."""
    infeasible = claims_infeasible(status)
    spread = scale_spread(joints, balance)
    if not infeasible and spread > get_default("certificate.scaling_spread"):
        after = "" if balance is None else " after balancing the joint state"
        return (f"The solver failed numerically and the data are badly "
                f"scaled: the entries of A', B and C' span a factor "
                f"{spread:.1e}{after}. "
                "Give the states in comparable units (or rescale them), "
                "then certify again")
    return INFEASIBLE_HINT[0].upper() + INFEASIBLE_HINT[1:]


def _diagnose(joints, lifted, lam, structure, margin, solver, info,
              backend="picos", balance=None):
    """Raise a CertificateError naming the tightest pair at ``lam``.

    After a failed verification the report names it.  After a solver
    failure a relaxed problem (the smallest common violation s of (L2),
    (L3)) is solved, its numbers are wrapped in a `Certificate` and the
    pair with the smallest L2/L3 margin of `Certificate.verify` is named.
    The hint depends on the cause (`_hint`).
    """
    report = info.get("report")
    status = info.get("status")
    who = "the solver" if backend == "picos" else \
        f"the solver {solver} via {backend}"
    hint = _hint(joints, status, balance)
    if report is not None:
        p, lmi, mg = report.worst
        raise CertificateError(
            f"certify: {who} (status {status!r}) returned numbers that "
            f"fail the numpy re-verification at lam={_fmt(lam)}: pair {p}, "
            f"check {lmi}, margin {mg:.3e}. {hint}, or use a larger "
            "margin.", pair=p, margin=mg, reason="solver_failure")
    values, rstatus, _ = solve_lmis(joints, lifted, lam, structure, 1.0,
                                    1.0, margin, solver, False, relax=True,
                                    backend=backend, balance=balance)
    worst_pair, worst, rows = None, None, []
    if values is not None:
        relaxed = make_certificate(joints, lifted, lam, structure, values,
                                   rstatus, 0.0, solver, 1.0, 1.0, margin,
                                   backend, balance)
        rows = [r for r in relaxed.verify(raise_on_failure=False).rows
                if r.lmi in ("L2", "L3")]
    if rows:
        r = min(rows, key=lambda r: r.margin)
        worst_pair, worst = r.pair, r.margin
        label = "L3 (LMI_stable)" if r.lmi == "L3" else "L2 (LMI_M)"
        where = (f"tightest pair {worst_pair}: {label} relative margin "
                 f"{worst:.3e} at the least-violating point")
    else:
        # fall back: the pair with the slowest closed loop
        rates = {p: decay_rate(J) for p, J in joints.items()}
        worst_pair = min(rates, key=rates.get)
        where = (f"tightest pair {worst_pair} (slowest decay rate "
                 f"{rates[worst_pair]:.4g}; the relaxed problem also failed: "
                 f"{rstatus})")
    if info.get("kind") == "failed":
        paths = "; ".join(f"{q}: {st}" for q, st in info.get("paths", []))
        raise CertificateError(
            f"certify: every solver path failed at lam={_fmt(lam)} without "
            f"a claim of infeasibility ({paths or status!r}); this is not "
            f"infeasibility; {where}. {hint}.", pair=worst_pair,
            margin=worst, reason="solver_failure")
    raise CertificateError(
        f"certify: the LMIs (LMI_M), (LMI_stable) are infeasible or "
        f"{who} failed at lam={_fmt(lam)} (status {status!r}); {where}. "
        f"{hint}.", pair=worst_pair, margin=worst,
        reason="infeasible" if claims_infeasible(status) else
        "solver_failure")


def _fmt(lam):
    """lambda for a message: a number, or the range of per-pair rates."""
    if isinstance(lam, dict):
        v = list(lam.values())
        return f"per-pair {min(v):.4g}..{max(v):.4g}"
    return f"{lam:.4g}"


def _pair_lams(joints, lam):
    """Check a dict of per-pair rates: one positive finite lambda_p for
    every pair of ``joints`` and no others."""
    lam = {tuple(int(k) for k in p): v for p, v in lam.items()}
    missing = [p for p in joints if p not in lam]
    extra = [p for p in lam if p not in joints]
    if missing or extra:
        raise ModelError(
            f"certify: per-pair lam must give one lambda_p for every pair; "
            f"missing {missing}, unknown {extra}.")
    return {p: check_positive(f"lam[{p}]", lam[p], allow_zero=False)
            for p in joints}


@reject_unknown_keywords
def certify(joints, lam=None, *, solver=None, structure="common",
            ubar_sup=1.0, x2_sup=1.0, lam_range=None, margin=None,
            verbose=False, lam_rtol=None, backend=None, method="auto",
            client=None):
    """Certify a simulation function for all pairs (paper Theorems 1, 2).

    Solves paper eqs. (14) and (15) (Theorem 1) or paper eqs. (25)
    and (26) (Theorem 2) for every joint system, by default by
    constraint generation with the block_sdp master (one common M), else
    with picos or cvxpy (``backend``, ``method``), then rebuilds the
    certificate from the returned numbers and re-verifies and proves it
    in numpy (`Certificate.verify`, `Certificate.prove`); the solver's
    status is never trusted.

    Strictness: (L1) and (L2) are imposed as ``>= margin*scale*I`` and
    (L3) as ``<= -margin*scale*blkdiag(I_N, 0)`` with
    scale = max(1, ||A'_p||, ||C'_p||^2).  The last diagonal entry of
    (L3) on a lifted pair is f' W f (f the affine column of Ebar), which
    can only be <= 0, so (L3) carries no margin there: W may use the
    affine rows only through products of slacks of opposite sign (e.g. the
    two faces of a strip away from the origin), which is exactly the
    S-procedure information the affine rows carry.

    Objective (D9, not trace(M)): the corrected bound is
    sqrt(m) + (2/lam) max_p sum_k w_k g_pk with g_pk = ||M^½ B_k||,
    (B_k, w_k) in {(B'_2, ubar_sup), (C_c, c_bound_p), (B'_1, x2_sup)}.
    The g_pk are square roots of convex functions, so the bound itself is
    not convex in M.  With epigraph variables w_k^2 B_k' M B_k <= t_pk I
    (so w_k g_pk <= sqrt(t_pk)) and Cauchy-Schwarz over the four terms,
    bound <= 2 sqrt(m + (4/lam^2) sum_k t_pk), so we minimise
    tau >= sum_k t_pk + (lam/2)^2 m over all pairs: a convex (SDP)
    surrogate of the bound in the same units as its square.  It is scaled
    by the largest w_k^2 ||B_k||^2, and a trace(M)/N term with relative
    weight `OBJECTIVE_TRACE_WEIGHT` fixes directions of M that no gain
    sees.  (On the paper's Case 1 a majorise-minimise refinement of the
    exact sum of square roots improved the bound by < 0.01 %, so it is not
    done.)  The reported ``cert.bound`` is recomputed in numpy from the
    verified M.

    Units (an extension beyond the paper): when the joint state is badly
    scaled (states in very different units), the LMIs are solved after a
    diagonal similarity omega = T omega_s by powers of two
    (``ctrl_pwa.certification.lmi.balance_scales``); M is returned in the original
    coordinates and ``cert.balance`` records T, so the same system in
    other units certifies with the same bound.

    Parameters
    ----------
    joints : list of JointSystem
        One per admissible pair (a dict pair -> JointSystem also works).
    lam : float or dict, optional
        Decay parameter lambda > 0.  A dict pair -> lambda_p certifies
        every pair's (L3) (paper eq. (15)) at its own rate with the one
        common M and m (structure "common", monolithic; an extension
        beyond the paper, docs page "Tightness of the bounds"):
        ``cert.pair_lam`` records the rates, ``cert.lam`` is their
        minimum, which the constant bound uses, and the objective weighs
        m with that minimum.  None searches one lambda: the feasibility
        limit lam_max is found by bisection (upper bracket 2 min_p of the
        decay rate -max Re eig(A'_p), expanded if the S-procedure makes it
        feasible), then a golden-section search minimises the corrected
        bound sqrt(m) + 2 dbar/lam (with S(0) = 0) on (0, lam_max), started
        from the bracket around the best point the bisection sampled
        (valid for a unimodal bound); the best
        *verified* certificate is returned, the log is ``cert.search``.
    solver : str, optional
        Solver name as the backend spells it: for picos (default
        "cvxopt"), one of ``picos.available_solvers()``; for cvxpy
        (default "CLARABEL" if installed, else "SCS"; case-insensitive),
        one of ``cvxpy.installed_solvers()`` that handles semidefinite
        constraints.
    structure : {"common", "per_pair"}
        One M for all pairs (default; needed by the error bounds along
        switching trajectories) or the paper's M_ij (see module docs).
    ubar_sup, x2_sup : float
        Expected sup ||u~_2|| and sup ||x_2||, the weights of the
        objective (c_sup_p is ``J_p.c_bound``).
    lam_range : (float, float), optional
        Restrict the search to [lo, hi] (hi is then the upper bracket).
    margin : float, optional
        Strictness margin, relative to the scale above; default
        ``defaults["certificate.lmi_margin"]``
        (`~ctrl_pwa.tolerances.LMI_MARGIN`), read at call time.  Must be a
        finite real number > 0: with margin 0 the LMIs hold only to the
        solver's accuracy, and such certificates were measured false.
    verbose : bool
        Show the search's log lines (logger ``"ctrl_pwa.certification.solve"``)
        on standard error, and the solver's own output.  A progress bar
        appears anyway where a person is watching (`set_progress`).
    lam_rtol : float, optional
        Relative width at which the search stops; default
        ``defaults["certificate.lam_search_rtol"]``
        (`~ctrl_pwa.tolerances.LAM_SEARCH_RTOL`).
    backend : {"picos", "cvxpy"}, optional
        The modelling layer of the monolithic LMIs (`BACKENDS`).  Both
        state the same LMIs, margins and objective; the search and the
        verification are the same.  Use `cross_check` to compare the two
        on one problem.  None (default): ``method="auto"`` chooses the
        path (below), and the monolithic path uses picos.  A named
        backend (or a named ``solver``) is honoured: "auto" then solves
        the monolithic LMIs of that backend below
        `~ctrl_pwa.certification.constraint_generation.AUTO_MIN_PAIRS`
        pairs.

    method : {"auto", "monolithic", "constraint_generation"}
        "monolithic" states every pair in one problem; "constraint_generation"
        solves a working set of pairs and checks the others with M fixed
        (`ctrl_pwa.certification.constraint_generation`, Clarabel; common structure only);
        "auto" (default) uses constraint generation for the common
        structure with one lambda (measured faster at every size,
        docs/solvers.md; issue 21 item 6), except that a named
        ``backend`` or ``solver`` keeps the monolithic LMIs below
        `~ctrl_pwa.certification.constraint_generation.AUTO_MIN_PAIRS`
        pairs; per-pair M and per-pair rates are monolithic.  Below that
        count a lambda at which constraint generation fails (not
        infeasible) is re-solved by the monolithic LMIs of both backends.
    client : dask.distributed.Client, optional
        Run the per-pair work on the client's workers, in contiguous
        chunks of pairs (an extension beyond the paper; docs/scale.md,
        "On a cluster"): on the constraint-generation path the batched
        eigenvalue screens of every round and the multiplier SDPs of the
        outside pairs, and on every path the proof of each pair's LMIs
        (`prove_certificate`).  The master problem (and the monolithic
        problem) is solved here.  The certificate is bit for bit the one
        of the serial run (each pair's numbers are computed by the same
        code; the chunks are combined in pair order).  None (default):
        everything in this process.  Needs the ``parallel`` extra.

    Returns
    -------
    Certificate

    Raises
    ------
    CertificateError
        Infeasible LMIs, solver failure or a failed re-verification; names
        the tightest pair (``.pair``) and its margin (``.margin``).
    ModelError, DimensionError
        Bad arguments (including an unknown backend) or joint systems.
    PWATypeError
        An unknown keyword, a wrong number of arguments, or a ``client``
        that is not a `dask.distributed.Client`.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa import certify
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify([J], lam=1.0)
    >>> cert.lam, cert.verify().ok, cert.m[(0, 0)]
    (1.0, True, 0.0)
    >>> try:
    ...     certify([J], lam=2.5)         # faster than the x_2 decay allows
    ... except Exception as err:
    ...     print(type(err).__name__, err.pair)
    CertificateError (0, 0)
    >>> other = certify([J], lam=1.0, backend="cvxpy")
    >>> other.backend, other.solver, other.verify().ok
    ('cvxpy', 'CLARABEL', True)
    >>> bool(abs(other.bound - cert.bound) <= 1e-4 * cert.bound)
    True
    """
    joints = _check_joints(joints, structure)
    client = as_client(client, "certify")
    fallback = solver is None
    # a named backend or solver is honoured: "auto" then keeps the
    # monolithic LMIs of that backend (the cross-check path) below
    # AUTO_MIN_PAIRS pairs (use_constraint_generation)
    named = backend is not None or solver is not None
    backend, solver = backend_solver("picos" if backend is None else backend,
                                     solver)
    ubar_sup = check_positive("ubar_sup", ubar_sup)
    x2_sup = check_positive("x2_sup", x2_sup)
    # margin 0 is refused: the LMIs were then met only to the solver's
    # accuracy, and certificates certified with margin=0 were false at 50
    # digits (issue 19: 8 of 8, relative -9e-12 picos, -6.6e-10 cvxpy)
    margin = check_positive(
        "margin", get_default("certificate.lmi_margin", margin),
        allow_zero=False)
    if lam is not None and not isinstance(lam, dict):
        lam = check_positive("lam", lam, allow_zero=False)
    lam_rtol = get_default("certificate.lam_search_rtol", lam_rtol)
    cg_failure = None
    if isinstance(lam, dict):
        if structure != "common" or method == "constraint_generation":
            raise ModelError(
                "certify: per-pair lam needs structure='common' (one M "
                "keeps S continuous across switches) and the monolithic "
                f"method; got structure={structure!r}, method={method!r}.")
        lam = _pair_lams(joints, lam)
    elif _cg.use_constraint_generation(method, joints, structure,
                                       named=named):
        resolve = None
        if fallback and len(joints) < _cg.AUTO_MIN_PAIRS:
            # few pairs: a failed lambda is re-solved monolithically too
            opts = SolveOptions("common", ubar_sup, x2_sup, margin, solver,
                                verbose, backend, balance_scales(joints))
            resolve = _monolithic_resolve(joints, opts, client)
        search = _ShownSearch(
            solver=solver if backend == "cvxpy" else None,
            ubar_sup=ubar_sup, x2_sup=x2_sup, margin=margin, client=client)
        if lam is None:
            with _progress.task("lambda search", __name__, verbose=verbose,
                                unit="solve"):
                return _cg.certify_search(joints, lam, search,
                                          lam_range=lam_range,
                                          lam_rtol=lam_rtol, resolve=resolve)
        if resolve is None:
            return _cg.certify_search(joints, lam, search, resolve=resolve)
        try:
            return _cg.certify_search(joints, lam, search, resolve=resolve)
        except CertificateError as err:
            if getattr(err, "reason", None) == "infeasible":
                raise
            # a failure is not infeasibility: one lambda is re-solved by
            # the monolithic LMIs of both backends, as the search does.
            # Only its reason is listed among the paths: its message ends
            # in the infeasibility hint, which `_diagnose` chooses itself
            why = getattr(err, "reason", None) or "solver failure"
            cg_failure = f"failed ({why})"
            _log.info("lam=%.6g: constraint generation failed (%s); "
                      "re-solved by the monolithic LMIs", lam, err)
    lifted = _lifted_flags(joints, structure)
    opts = SolveOptions(structure, ubar_sup, x2_sup, margin, solver, verbose,
                        backend, balance_scales(joints))

    if lam is not None:
        if not isinstance(lam, dict):
            lam = check_positive("lam", lam, allow_zero=False)
        cert, info = attempt_or_fallback(joints, lifted, lam, opts,
                                         fallback, client,
                                         cg_failure=cg_failure)
        if cert is None:
            _diagnose(joints, lifted, lam, structure, margin, solver, info,
                      backend, opts.balance)
        cert = cert.annotated(search=[(cert.lam, cert.bound)])
        _progress.step(__name__, "certified lam=%s: bound %.6g, %d pairs, "
                       "%.3g s", _fmt(lam), cert.bound, len(cert.pairs),
                       cert.solve_time)
        return cert

    with _progress.task("lambda search", __name__, verbose=verbose,
                        unit="solve"):
        return _search(joints, lifted, lam_range, lam_rtol, opts, fallback,
                       client)


class _ShownSearch(_cg.SearchOptions):
    """The constraint-generation options of `certify`, each lambda one
    step of its progress (a bar tick, and a log line with ``verbose``), as
    the monolithic search shows them."""

    def run(self, joints, lam, **kw):
        try:
            cert, info = super().run(joints, lam, **kw)
        except CertificateError as err:
            what = "infeasible" if getattr(err, "reason", None) == \
                "infeasible" else "solver failed"
            _progress.step(__name__, "lambda search: lam=%.6g -> %s", lam,
                           what, lam=f"{lam:.4g}", bound=what)
            raise
        _progress.step(__name__, "lambda search: lam=%.6g -> %.6g", lam,
                       cert.bound, lam=f"{lam:.4g}",
                       bound=f"{cert.bound:.4g}")
        return cert, info


def solver_failed(info):
    """Whether a failed monolithic attempt is a solver failure rather than
    an infeasibility the solver claims (`claims_infeasible`): no primal
    point without an "infeasible" status, numbers that fail the numpy
    verification, or a certificate without a proof."""
    return info.get("report") is not None or \
        not claims_infeasible(info.get("status"))


def _other_backend(joints, lifted, lam, opts, client):
    """The monolithic LMIs by the other modelling layer and its default
    solver (picos/cvxopt <-> cvxpy/Clarabel), proven; (cert or None,
    info)."""
    other = "cvxpy" if opts.backend == "picos" else "picos"
    try:
        backend, solver = backend_solver(other, None)
    except (CertificateError, ImportError) as err:
        return None, {"status": f"{other} unavailable ({err})",
                      "report": None}
    cert, info = attempt_lmis(joints, lifted, lam, **dataclasses.replace(
        opts, backend=backend, solver=solver).lmi_arguments())
    if cert is not None:
        try:
            cert = prove_or_repair(cert, client)
        except CertificateError as err:
            cert, info = None, {"status": f"not proven ({err})",
                                "report": None}
    info["path"] = f"{backend}/{solver}"
    return cert, info


def attempt_or_fallback(joints, lifted, lam, opts, fallback, client=None,
                        cg_failure=None):
    """`attempt_lmis` on the monolithic LMIs; when the solver *fails* (not
    infeasible, see `solver_failed`), the same problem is re-solved by the
    other paths before the attempt counts as failed: constraint generation
    with the block_sdp master, which falls back to Clarabel
    (`ctrl_pwa.certification.constraint_generation`; common structure, one
    lambda), then the monolithic LMIs by the other modelling layer (cvxpy
    with Clarabel after picos, picos after cvxpy).  A solver failure is not
    infeasibility (measured: picos/cvxopt returned 'empty' at every lambda
    on Case 1 with co-designed gains whose cross-coupling entries are
    1e-11 SDP noise, under OpenBLAS's Haswell kernel; block_sdp certified
    the same data at lam = 1.9).  Only when the user named no solver
    (``fallback``): a named solver is what `cross_check` compares.  A Dask
    ``client`` runs the proofs and the re-solve's per-pair work there.
    ``cg_failure`` (the error of a constraint-generation solve of the same
    lambda that already failed, `certify`'s default path) skips that
    re-solve and is listed among the paths.

    Returns (cert or None, info); without a certificate ``info["kind"]``
    is "infeasible" (a path claimed it, `claims_infeasible`) or "failed"
    (every path failed), and ``info["paths"]`` lists each path's status.
    """
    cert, info = attempt_lmis(joints, lifted, lam, **opts.lmi_arguments())
    if cert is not None:
        try:
            cert = prove_or_repair(cert, client)
        except CertificateError as err:
            # verified in floats, but no proof: a failed solve, not a
            # certificate (measured: lam = 2 x the x_2 rate, L3 +1.8e-10)
            cert, info = None, {"status": f"not proven ({err})",
                                "report": None}
    if cert is not None:
        return cert, info
    paths = [(f"{opts.backend}/{opts.solver}", info.get("status"))]
    info = dict(info, paths=paths)
    if not solver_failed(info):
        return None, dict(info, kind="infeasible")
    if not fallback:
        return None, dict(info, kind="failed")
    if cg_failure is not None:
        paths.append(("constraint generation", cg_failure))
    elif opts.structure == "common" and not isinstance(lam, dict):
        try:
            cert, _ = _cg.certify_constraint_generation(
                joints, lam, solver=None, ubar_sup=opts.ubar_sup,
                x2_sup=opts.x2_sup, margin=opts.margin, return_info=True,
                diagnose=False, client=client)   # proven when returned
        except CertificateError as err:
            paths.append(("constraint generation", str(err)))
            _log.info("lam=%.6g: %s failed (status %r), the "
                      "constraint-generation re-solve too: %s", lam,
                      opts.backend, info.get("status"), err)
            if getattr(err, "reason", None) == "infeasible":
                return None, dict(info, kind="infeasible")
        else:
            _log.info("lam=%.6g: %s failed (status %r); re-solved "
                      "by constraint generation", lam, opts.backend,
                      info.get("status"))
            return cert, {"status": cert.status, "report": None,
                          "fallback": True}
    cert, other = _other_backend(joints, lifted, lam, opts, client)
    paths.append((other["path"], other.get("status")))
    if cert is not None:
        _log.info("lam=%.6g: %s failed (status %r); re-solved by %s", lam,
                  opts.backend, info.get("status"), other["path"])
        return cert, {"status": cert.status, "report": None,
                      "fallback": True}
    kind = "failed" if solver_failed(other) else "infeasible"
    return None, dict(info, kind=kind)


def _monolithic_resolve(joints, opts, client):
    """``resolve(lam)`` for the constraint-generation search: the
    monolithic LMIs by ``opts``' backend, then by the other one; a proven
    certificate, None (a solver claims infeasibility) or a `SolveFailure`."""
    lifted = _lifted_flags(joints, "common")

    def resolve(lam):
        cert, info = attempt_or_fallback(joints, lifted, lam, opts, False,
                                         client)
        if cert is not None or info.get("kind") == "infeasible":
            return cert
        cert, other = _other_backend(joints, lifted, lam, opts, client)
        if cert is not None or not solver_failed(other):
            return cert
        return SolveFailure(f"{opts.backend}: {info.get('status')}; "
                            f"{other['path']}: {other.get('status')}")
    return resolve


def _search(joints, lifted, lam_range, lam_rtol, opts, fallback, client):
    """The lambda search of the monolithic path: `search_lambda` over
    `attempt_or_fallback`, with `_diagnose` naming the tightest pair when
    no lambda is feasible.  A lambda at which every path failed is a
    `SolveFailure`, not an infeasible one."""
    fails = {}

    def attempt(lam):
        cert, info = attempt_or_fallback(joints, lifted, lam, opts,
                                         fallback, client)
        what = "infeasible" if cert is None and \
            info.get("kind") != "failed" else "solver failed"
        _progress.step(__name__, "lambda search: lam=%.6g -> %s", lam,
                       what if cert is None else f"{cert.bound:.6g}",
                       lam=f"{lam:.4g}", bound=what if cert is None
                       else f"{cert.bound:.4g}")
        if cert is None:
            fails[lam] = info
            if info.get("kind") == "failed":
                return SolveFailure("; ".join(
                    f"{p}: {st}" for p, st in info.get("paths", [])))
        return cert

    def infeasible(lam_f):
        _diagnose(joints, lifted, lam_f, opts.structure, opts.margin,
                  opts.solver, fails[lam_f], opts.backend, opts.balance)

    return search_lambda(attempt, joints, lam_range, lam_rtol, infeasible)
