"""Diagonal coordinate scaling of `certify` (``scale=``; an extension
beyond the paper, docs/theory/structured.md, "Coordinate scaling"): the
LMIs solved in the coordinates x_1 = T x_1', the certificate mapped back
to the user's coordinates by the congruence and proven there, and the
small outer search of ``scale="auto"``.

Why it is sound.  With x_1 = T x_1' (T = diag(t) > 0) the error state is
x~ = x_1 - P x_2 = T x~' (P' = T^-1 P), so omega = S omega' with
S = blkdiag(T, I_m), and the scaled joint system is

    A'_s = S^-1 A' S,  B'_1s = S^-1 B'_1,  B'_2s = S^-1 B'_2,
    C'_s = C' S,       Ebar_s = Ebar blkdiag(S, 1),
    C_c,s = S^-1 C_c,  C_perp,s = S^-1 C_perp  (the user's disturbance set).

Every LMI (L1)-(L3) of the scaled pair is Sbar' (the user's LMI) Sbar with
Sbar = blkdiag(S, 1), when Mbar = Sbar^-T Mbar_s Sbar^-1, that is
M = S^-1 M_s S^-1 (elementwise M_ab = M_s,ab / (s_a s_b)), m = m_s, and
U_p, W_p unchanged (the cell rows Ebar_s omega_bar_s = Ebar omega_bar are
the same numbers).  A congruence by an invertible matrix keeps the sign
of every eigenvalue, so the mapped-back certificate satisfies the user's
LMIs whenever the scaled one satisfies the scaled LMIs; it is not trusted
on that account: it is re-verified in numpy and PROVEN in the user's
coordinates (`prove_or_repair`) before it is used.  The gains
||Mbar^½ B|| and S = sqrt(omega_bar' Mbar omega_bar) are the same numbers
in both coordinates, so each bound is in the user's units.

What moves with T is only the solver's choice of M: the strictness
margins (margin * scale * I in the scaled coordinates is
margin * scale * S'S in the user's), the trace regulariser, and the
solver's path.  ``scale="auto"`` therefore compares the PROVEN bounds in
the user's units of a few candidate T, T = I first.

The scaling replaces `certify`'s own balancing (a diagonal similarity by
powers of two chosen by least squares, `balance_scales`): a scaled
candidate is solved as stated in its coordinates (`as_stated`), since the
balancing would map any power-of-two T back to the same balanced
problem.  T = I is solved with the default balancing, so ``"auto"`` is a
search over balancings that starts from the least-squares one.
"""

import contextlib
import dataclasses
import math
import time

import numpy as np

from ...certification.certificate import Certificate
from ...certification.lam_search import prove_or_repair
from ...certification.lmi import balance_scales
from ...config import get_default, set_defaults
from ...errors import CertificateError, DimensionError, ModelError
from ...relation.joint import JointSystem

__all__ = []

#: The coarse grid of ``scale="auto"``: log2 of a group's factor.  Powers
#: of two make M = S^-1 M_s S^-1 an exact rescaling in floating point.
AUTO_COARSE = (-6, -3, 3, 6)

#: The refinement around the best coarse point, in log2.
AUTO_REFINE = (-1, 1)

#: Default cap on the number of certify calls of ``scale="auto"`` (the
#: first one at T = I and the final one included).
AUTO_BUDGET = 16

#: Above this many free coordinates without a structured disturbance, the
#: default rule puts them into one group instead of one group each.
AUTO_MAX_SINGLE = 4


@dataclasses.dataclass(frozen=True, eq=False)
class ScaledJointSystem(JointSystem):
    """A `JointSystem` stated in the coordinates omega = S omega',
    S = blkdiag(diag(t), I_m) (`scaled_joint`).  Its disturbance channels
    are the user's mapped by S^-1, so it describes the same disturbance
    set: C_c = [T^-1 D; 0] through ``D`` and the remainder channel
    C_perp = [T^-1; 0] (overridden here).

    Attributes
    ----------
    scale : ndarray (n,)
        The factors t of the concrete coordinates, x_1 = diag(t) x_1'.
    """

    scale: object = None

    @property
    def C_perp(self):
        """The remainder channel [T^-1; 0], shape (N, n)."""
        t = np.asarray(self.scale, dtype=float)
        return np.vstack([np.diag(1.0 / t), np.zeros((self.m, self.n))])


@dataclasses.dataclass
class ScaleSearch:
    """What ``certify(scale=...)`` tried
    (``ApproximateSimulation.scale_search``).

    Attributes
    ----------
    groups : list of tuple
        The coordinate groups that share one factor (coordinates in no
        group keep the factor 1).
    candidates : list of dict
        One per certify call: ``scale`` (the factors of the n concrete
        coordinates), ``lam`` (given, or None for a lambda search),
        ``merit`` (the proven bound in the user's units, or None),
        ``solves`` (the LMI solves of the call, the length of its lambda
        log), ``status`` ("proven" or why not), ``reason`` (None, or the
        `CertificateError` reason of a failure) and ``cpu`` (seconds of
        CPU time).
    best : ndarray (n,)
        The factors of the returned certificate.
    merit_name : str
        What ``merit`` measures.
    calls, solves : int
        Certify calls and LMI solves in all.
    cpu : float
        CPU seconds of the whole search (`time.process_time`).
    """

    groups: list
    candidates: list
    best: object = None
    merit_name: str = "cert.bound"
    calls: int = 0
    solves: int = 0
    cpu: float = 0.0


# ---------------------------------------------------------------------------
# checks
# ---------------------------------------------------------------------------
def check_scale(scale, n):
    """None, ``"auto"`` or the factors (n,) of a user-given diagonal T."""
    if scale is None:
        return None
    if isinstance(scale, str):
        if scale == "auto":
            return "auto"
        raise ModelError(
            f"certify: scale must be None, 'auto' or {n} positive factors "
            f"(one per concrete state coordinate, x_1 = diag(scale) x_1'), "
            f"got the string {scale!r}.")
    try:
        t = np.asarray(scale)
    except (TypeError, ValueError):
        t = None
    if t is None or t.dtype.kind not in "biuf" or t.dtype.kind == "b":
        raise ModelError(
            f"certify: scale must be None, 'auto' or {n} positive real "
            f"factors, got {type(scale).__name__} {scale!r}.")
    t = t.astype(float).ravel() if t.ndim <= 1 else t.astype(float)
    if t.ndim != 1 or t.shape[0] != n:
        raise DimensionError(
            f"certify: scale has shape {np.shape(scale)}, expected ({n},): "
            f"one factor per concrete state coordinate (n = {n}).")
    bad = [k for k in range(n) if not (np.isfinite(t[k]) and t[k] > 0)]
    if bad:
        raise ModelError(
            f"certify: scale[{bad[0]}] = {float(t[bad[0]])!r}; every factor "
            "of scale must be finite and > 0 (give 1.0 to leave a "
            "coordinate as it is).")
    return t


def check_groups(groups, n):
    """The user's ``scale_groups``: disjoint nonempty sequences of
    coordinate indices in [0, n)."""
    try:
        out = [tuple(int(k) for k in g) for g in groups]
    except (TypeError, ValueError):
        raise ModelError(
            "certify: scale_groups must be a list of sequences of concrete "
            f"coordinate indices (0 ... {n - 1}), got {groups!r}.") from None
    seen = set()
    for g in out:
        if not g:
            raise ModelError("certify: scale_groups has an empty group; "
                             "give each group at least one coordinate.")
        for k in g:
            if not 0 <= k < n:
                raise ModelError(
                    f"certify: scale_groups names coordinate {k}; the "
                    f"concrete state has coordinates 0 ... {n - 1}.")
            if k in seen:
                raise ModelError(
                    f"certify: coordinate {k} is in two scale_groups; the "
                    "groups must be disjoint.")
            seen.add(k)
    if not out:
        raise ModelError("certify: scale_groups is empty; give at least "
                         "one group of coordinates to scale.")
    return out


def default_groups(joints):
    """The default rule of ``scale="auto"``: the coordinates the output
    reads (a nonzero column of some C_i, the first n columns of C') are
    the reference and keep the factor 1, so e = y_1 - y_2 is measured as
    given.  The other coordinates form one group per kind: those a
    structured disturbance D_i touches (a nonzero row of some D_i) and
    the rest.  Without a structured disturbance the rest are one group
    each when there are at most `AUTO_MAX_SINGLE` of them, else one
    group.  (No free coordinate: no group, and "auto" is T = I.)"""
    J0 = joints[0]
    n = J0.n
    read = np.zeros(n, dtype=bool)
    hit = np.zeros(n, dtype=bool)
    structured = False
    for J in joints:
        read |= np.any(np.asarray(J.C_prime, float)[:, :n] != 0, axis=0)
        if J.D is not None:
            structured = True
            hit |= np.any(np.asarray(J.D, float) != 0, axis=1)
    free = [k for k in range(n) if not read[k]]
    if structured:
        groups = [tuple(k for k in free if hit[k]),
                  tuple(k for k in free if not hit[k])]
        return [g for g in groups if g]
    if len(free) <= AUTO_MAX_SINGLE:
        return [(k,) for k in free]
    return [tuple(free)] if free else []


# ---------------------------------------------------------------------------
# the congruence
# ---------------------------------------------------------------------------
def scaled_joint(J, t):
    """The joint system of ``J`` in the coordinates x_1 = diag(t) x_1'
    (module docs): a `ScaledJointSystem` with the user's disturbance set.

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.approx.scaling import scaled_joint
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> J = asim.joint(0, 0)
    >>> t = np.array([1.0, 1.0, 4.0, 4.0, 0.5, 0.5])
    >>> Js = scaled_joint(J, t)
    >>> s = np.concatenate([t, np.ones(J.m)])
    >>> bool(np.allclose(Js.A_prime, J.A_prime * s[None, :] / s[:, None]))
    True
    """
    t = np.asarray(t, dtype=float)
    s = np.concatenate([t, np.ones(J.m)])
    sb = np.concatenate([s, [1.0]])
    D = np.eye(J.n) if J.D is None else np.asarray(J.D, dtype=float)
    return ScaledJointSystem(
        pair=J.pair, n=J.n, m=J.m,
        A_prime=np.asarray(J.A_prime, float) / s[:, None] * s[None, :],
        B1=np.asarray(J.B1, float) / s[:, None],
        B2=np.asarray(J.B2, float) / s[:, None],
        C_prime=np.asarray(J.C_prime, float) * s[None, :],
        Ebar=np.asarray(J.Ebar, float) * sb[None, :],
        Delta=np.asarray(J.Delta, float) / t[:, None],
        c_bound=J.c_bound, meta=dict(J.meta), D=D / t[:, None],
        c_perp=J.c_perp, scale=t.copy())


@contextlib.contextmanager
def as_stated():
    """`certify` without its balancing inside the block (the user's value
    of ``certificate.balance_min_spread`` is restored afterwards, also on
    an error): a scaled candidate is solved in its own coordinates."""
    key = "certificate.balance_min_spread"
    old = get_default(key)
    set_defaults("certificate", balance_min_spread=math.inf)
    try:
        yield
    finally:
        set_defaults("certificate", balance_min_spread=old)


def user_certificate(cert_s, joints, t, client=None):
    """The certificate ``cert_s`` of the scaled joint systems stated for
    the user's ``joints`` (dict pair -> JointSystem): M = S^-1 M_s S^-1,
    m, U, W and lambda unchanged, re-verified in numpy and proven in the
    user's coordinates (`prove_or_repair`; raises `CertificateError`
    when it does not prove)."""
    N = next(iter(joints.values())).N
    n = N - next(iter(joints.values())).m
    s = np.concatenate([np.asarray(t, float), np.ones(N - n)])
    memo = {}

    def back(M):
        key = id(M)
        if key not in memo:
            M = np.asarray(M, dtype=float) / s[:, None] / s[None, :]
            memo[key] = 0.5 * (M + M.T)
        return memo[key]

    pairs = list(cert_s.pairs)
    cert = Certificate(
        lam=cert_s.lam, pairs=pairs, M={p: back(cert_s.M[p]) for p in pairs},
        m=dict(cert_s.m), U=dict(cert_s.U), W=dict(cert_s.W),
        lifted=dict(cert_s.lifted), structure=cert_s.structure,
        solver=cert_s.solver, status=cert_s.status,
        solve_time=cert_s.solve_time, joints={p: joints[p] for p in pairs},
        ubar_sup=cert_s.ubar_sup, x2_sup=cert_s.x2_sup,
        margin=cert_s.margin, search=list(cert_s.search),
        lam_max=cert_s.lam_max, backend=cert_s.backend,
        balance=balance_scales({p: joints[p] for p in pairs}),
        pair_lam=(None if cert_s.pair_lam is None
                  else dict(cert_s.pair_lam)),
        meta_groups=cert_s.meta_groups)
    cert.verify()                   # raises CertificateError on failure
    return prove_or_repair(cert, client)


# ---------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------
def _factors(groups, logs, n):
    t = np.ones(n)
    for g, k in zip(groups, logs):
        t[list(g)] = 2.0 ** k
    return t


def scaled_certify(solve, joints, scale, lam, *, groups=None, merit=None,
                   budget=None, client=None):
    """``certify(scale=...)`` (see `ApproximateSimulation.certify`).

    Parameters
    ----------
    solve : callable
        ``solve(joints_list, lam) -> Certificate``: today's certify of the
        given joint systems (proven), raising `CertificateError`.
    joints : dict
        pair -> the user's JointSystem.
    scale : ndarray or "auto"
        Checked by `check_scale`.
    lam : float, dict or None
        The user's lambda (None: a lambda search).
    groups, merit, budget
        ``scale_groups``, ``scale_merit`` and ``scale_budget``.

    Returns
    -------
    (Certificate, ScaleSearch)
    """
    c0 = time.process_time()
    Js = list(joints.values())
    n = Js[0].n
    if merit is None:
        merit_name = "cert.bound"

        def merit(c):
            return float(c.bound)
    elif callable(merit):
        merit_name = getattr(merit, "__name__", "scale_merit")
    else:
        raise ModelError(
            "certify: scale_merit must be None (the proven corrected "
            "precision cert.bound) or a callable cert -> float (e.g. "
            "lambda c: asim.precision(x1_0, x2_0, ubar_sup, x2_sup, "
            f"certificate=c)), got {type(merit).__name__}.")
    auto = isinstance(scale, str)           # "auto", checked by check_scale
    if auto:
        groups = default_groups(Js) if groups is None else \
            check_groups(groups, n)
        budget = AUTO_BUDGET if budget is None else budget
        if isinstance(budget, bool) or not isinstance(
                budget, (int, np.integer)) or budget < 1:
            raise ModelError(f"certify: scale_budget must be an int >= 1 "
                             f"(certify calls), got {budget!r}.")
    else:
        if groups is not None or budget is not None:
            raise ModelError("certify: scale_groups and scale_budget "
                             "belong to scale='auto'; a given scale is "
                             "used as it is.")
        groups = []
    record = ScaleSearch(groups=[tuple(g) for g in groups], candidates=[],
                         merit_name=merit_name)
    best = [None, None, None]           # merit, cert, t

    def run(t, lam_run):
        c1 = time.process_time()
        row = {"scale": t.copy(), "lam": lam_run, "merit": None,
               "solves": 0, "status": "", "reason": None}
        cert = None
        try:
            if np.all(t == 1.0):
                cert = solve(Js, lam_run)
            else:
                with as_stated():      # the scaling replaces the balancing
                    cs = solve([scaled_joint(J, t) for J in Js], lam_run)
                cert = user_certificate(cs, joints, t, client)
            row["solves"] = len(cert.search)
            value = float(merit(cert))
            if not np.isfinite(value):
                raise CertificateError(f"the merit is {value!r}")
            row["merit"], row["status"] = value, "proven"
        except CertificateError as err:
            # infeasible at this T, a solver failure or a failed proof: not
            # a candidate, recorded, the search goes on
            cert = None
            row["reason"] = getattr(err, "reason", None) or "failed"
            row["status"] = f"{row['reason']}: {str(err)[:200]}"
        row["cpu"] = time.process_time() - c1
        record.candidates.append(row)
        record.calls += 1
        record.solves += max(row["solves"], 1)
        if cert is not None and (best[0] is None or row["merit"] < best[0]):
            best[:] = [row["merit"], cert, t.copy()]
        return row["merit"]

    if not auto:
        run(np.asarray(scale, dtype=float), lam)
        if best[1] is None:
            raise CertificateError(
                f"certify: no certificate at scale={np.asarray(scale)}: "
                f"{record.candidates[0]['status']}. Try scale=None or "
                "other factors.", reason=record.candidates[0]["reason"])
        record.best, record.cpu = best[2], time.process_time() - c0
        return best[1], record

    m0 = run(np.ones(n), lam)           # today's certificate, T = I
    first = best[1]
    if first is None:
        # T = I failed (infeasible at the user's lambda, or a solver
        # failure): the other T are tried at the user's lambda as given
        lam_fix = lam
    else:
        lam_fix = first.lam if first.pair_lam is None \
            else dict(first.pair_lam)
    logs = [0] * len(groups)
    # one pass of coordinate descent: a coarse log2 grid per group, then
    # the neighbours of its best point; the final call (a full certify
    # at the best T when lambda was searched) is kept in the budget
    reserve = 1 if lam is None and first is not None else 0
    tried = {tuple(logs): m0}
    for gi in range(len(groups)):
        for ladder in (AUTO_COARSE, AUTO_REFINE):
            centre = logs[gi]
            for k in ladder:
                trial = list(logs)
                trial[gi] = centre + k if ladder is AUTO_REFINE else k
                key = tuple(trial)
                if key in tried:
                    continue
                if record.calls >= budget - reserve:
                    break
                tried[key] = run(_factors(groups, trial, n), lam_fix)
            ok = {key: v for key, v in tried.items() if v is not None}
            if ok:
                logs = list(min(ok, key=ok.get))
    if lam is None and first is not None and any(v != 0 for v in logs) \
            and record.calls < budget:
        run(_factors(groups, logs, n), None)    # lambda searched at best T
    record.best, record.cpu = best[2], time.process_time() - c0
    if best[1] is None:
        raise CertificateError(
            "certify(scale='auto'): no candidate certified: "
            + "; ".join(f"scale={np.round(r['scale'], 6).tolist()}: "
                        f"{r['status']}" for r in record.candidates[:4])
            + ". Try another lam, or scale=None for the diagnosis of the "
            "LMIs as stated.", reason="infeasible" if all(
                r["reason"] == "infeasible" for r in record.candidates)
            else "solver_failure")
    return best[1], record
