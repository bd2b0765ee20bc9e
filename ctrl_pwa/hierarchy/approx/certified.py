"""The methods of `~ctrl_pwa.hierarchy.approx.ApproximateSimulation` that
certify its closed loop and evaluate the bounds of Theorems 1 and 2 (paper
eqs. (14)-(16), (25)-(27); the corrected and trajectory bounds of decision
D9): `certify` (with the LMIs on the whole space for
``s_procedure=False``), the certificate a bound uses and its check, the
trajectory bound of a certificate, the simulation function, the a-priori
precision and its explanation.

Each is a function of the façade (``self``), bound in the class body of
`ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation`; this module is
internal to `ctrl_pwa.hierarchy.approx`.
"""

import dataclasses
import types

import numpy as np

from ...certification import bounds as _bounds
from ...config import get_default
from ...errors import CertificateError, ModelError
from ...certification.solve import certify as _certify
from ...certification.lam_search import prove_or_repair
from ...certification.certificate import Certificate
from ...certification.explain import explain_precision
from . import scaling as _scaling

__all__ = []


@dataclasses.dataclass(frozen=True, eq=False)
class CertifyOptions:
    """The options that `certify` (the method) passes unchanged to every
    `ctrl_pwa.certify` it makes: that of each scale candidate and the
    grouped LMIs of ``s_procedure=False`` (an extension beyond the paper,
    issue 20 item 7), built once by `CertifyOptions.of` from the method's
    keywords.  ``passed`` are the method's ``**options`` for
    `ctrl_pwa.certify`, which checks their names; ``group_rtol`` is
    `certify_global`'s own (None: ``defaults['approx.joint_group_rtol']``).
    """

    solver: object
    ubar_sup: float
    x2_sup: float
    passed: types.MappingProxyType
    group_rtol: object = None

    @classmethod
    def of(cls, *, solver, ubar_sup, x2_sup, s_procedure, options):
        """From the keywords of the method; ``group_rtol`` is taken out of
        ``options`` only for ``s_procedure=False`` (with the S-procedure
        `ctrl_pwa.certify` refuses it as an unknown keyword)."""
        options = dict(options)
        group_rtol = None if s_procedure else options.pop("group_rtol", None)
        return cls(solver, ubar_sup, x2_sup,
                   types.MappingProxyType(options), group_rtol)

    @property
    def client(self):
        """The Dask client passed to `ctrl_pwa.certify` (or None)."""
        return self.passed.get("client")

    def certify(self, joints, lam):
        """`ctrl_pwa.certify` of ``joints`` at ``lam`` with these options."""
        return _certify(joints, lam=lam, solver=self.solver,
                        ubar_sup=self.ubar_sup, x2_sup=self.x2_sup,
                        **self.passed)


def certify(self, lam=None, *, solver=None, ubar_sup=1.0, x2_sup=1.0,
            s_procedure=True, scale=None, scale_groups=None,
            scale_merit=None, scale_budget=None, **options):
    """Certify a simulation function with the LMIs (paper eqs. (14),
    (15), (25), (26)).

    Parameters
    ----------
    lam : float, optional
        Decay rate lambda; None searches it for the smallest bound.
    solver : str, optional
        Solver name for the backend (picos: default cvxopt; cvxpy:
        Clarabel or SCS).  None (default) with no ``backend=``: the path
        `ctrl_pwa.certify` chooses (constraint generation with the
        block_sdp master for the common structure); a named solver or
        backend gets the monolithic LMIs of that backend (the cross-check
        path) below ``AUTO_MIN_PAIRS`` pairs.
    ubar_sup, x2_sup : float
        Expected sizes of ||u~_2|| and ||x_2||, used to weight the
        objective (the bound of D9).
    s_procedure : bool
        True (default): the LMIs use each pair's cell through the
        S-procedure multipliers U_p, W_p.  False (an extension for
        many similar modes, see the theory page): U_p = W_p = 0, so
        the LMIs must hold on the whole space, not only on the cell.
        That is more demanding but sound on every cell, and pairs with
        the same joint matrices (A', B'_1, B'_2, C') then share one
        LMI: only the distinct ones are solved (with the largest
        c_bound of each group), and the certificate for all pairs is
        re-verified in numpy as usual.
    scale : None, "auto" or array_like (n,)
        None (default): the LMIs as stated, today's certificate.  Positive
        factors t, one per concrete state coordinate: the LMIs are solved
        in the coordinates x_1 = diag(t) x_1' and the certificate is
        mapped back by the congruence (M = S^-1 M_s S^-1 with
        S = blkdiag(diag(t), I_m); m, U_p, W_p unchanged) and proven in
        the user's coordinates, so every bound is in the user's units (an
        extension beyond the paper, docs/theory/structured.md,
        "Coordinate scaling").  "auto": a small search over such t that
        keeps the best proven certificate by ``scale_merit``, T = I
        (today's certificate) included; the coordinates the output reads
        keep the factor 1, the others are grouped by ``scale_groups``
        (default: those a structured D touches and the rest; with D = I
        one group per coordinate when there are at most four, else one
        group), each group's factor 2^k searched over k in
        {-6, -3, 3, 6} and the neighbours of the best (one pass of
        coordinate descent at the lambda of the first certificate, then
        one certify with a lambda search at the best t when ``lam`` is
        None).  A candidate that fails (infeasible, solver failure, no
        proof) is recorded and skipped.  What was tried is
        ``self.scale_search`` (a ``ScaleSearch``: candidates, certify calls,
        LMI solves, CPU time).
    scale_groups : list of sequence of int, optional
        For ``scale="auto"``: disjoint groups of concrete coordinates
        that share one factor; coordinates in no group keep 1.
    scale_merit : callable, optional
        ``merit(cert) -> float`` of a proven user-coordinate certificate,
        smaller is better; default ``cert.bound`` (the proven corrected
        precision with S(0) = 0).  For example
        ``lambda c: asim.precision(x1_0, x2_0, ubar_sup, x2_sup,
        certificate=c)``, or a run's trajectory bound.
    scale_budget : int, optional
        For ``scale="auto"``: at most this many certify calls (default
        16, the first at T = I and the final one included).
    **options
        Passed to `ctrl_pwa.certify` (e.g. ``backend="cvxpy"``,
        ``structure``, ``margin``, or ``client=`` a
        `dask.distributed.Client` to run the per-pair work on a
        cluster: docs/scale.md, "On a cluster").

    Returns
    -------
    Certificate
        Already re-verified in numpy; also kept as ``self.certificate``.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> cert.lam, cert.verify().ok, asim.certificate is cert
    (1.0, True, True)

    The same LMIs solved in other units of the velocities, the
    certificate proven in the user's coordinates, and a small search:

    >>> sc = asim.certify(lam=1.0, scale=[1, 1, 4, 4, 0.5, 0.5])
    >>> sc.prove().ok, sc.joints[sc.pairs[0]] is asim.joint(0, 0)
    (True, True)
    >>> auto = asim.certify(lam=1.0, scale="auto", scale_budget=3)
    >>> rec = asim.scale_search
    >>> rec.groups, rec.calls
    ([(2,), (3,), (4,), (5,)], 3)
    >>> bool(auto.bound <= cert.bound), auto.prove().ok
    (True, True)
    """
    joints = [self._joints[p] for p in self.pairs]
    scale = _scaling.check_scale(scale, self.concrete.nstates)
    opts = CertifyOptions.of(solver=solver, ubar_sup=ubar_sup, x2_sup=x2_sup,
                             s_procedure=s_procedure, options=options)
    if scale is None:
        if scale_groups is not None or scale_budget is not None or \
                scale_merit is not None:
            raise ModelError(
                "certify: scale_groups, scale_merit and scale_budget need "
                "scale='auto' (or scale= factors for scale_merit); with "
                "scale=None certify's own balancing chooses the "
                "coordinates.")
        self.scale_search = None
        if not s_procedure:
            self.certificate = certify_global(joints, opts, lam=lam)
            return self.certificate
        self.certificate = opts.certify(joints, lam)
        return self.certificate

    def solve(js, lam_run):
        if not s_procedure:
            return certify_global(js, opts, lam=lam_run)
        return opts.certify(js, lam_run)

    cert, record = _scaling.scaled_certify(
        solve, {J.pair: J for J in joints}, scale, lam,
        groups=scale_groups, merit=scale_merit, budget=scale_budget,
        client=opts.client)
    self.certificate, self.scale_search = cert, record
    return cert


def certify_global(joints, options, *, lam):
    """Certificate with U_p = W_p = 0 (LMIs on the whole space): solve
    one LMI per group of identical joint matrices, then state it for
    every pair and re-verify all of them in numpy.  ``options`` are the
    `CertifyOptions` of `certify` (the method)."""
    if options.passed.get("structure", "common") != "common":
        raise ModelError("s_procedure=False needs structure='common'.")
    rtol = get_default("approx.joint_group_rtol", options.group_rtol)
    names = ("A_prime", "B1", "B2", "C_prime", "C_c")
    groups = []                     # [(reference matrices, members)]
    for J in joints:
        mats = [np.asarray(getattr(J, a), dtype=float) for a in names]
        for ref, members in groups:
            if all(X.shape == Y.shape and np.max(
                    np.abs(X - Y), initial=0.0) <= rtol * max(
                    1.0, np.max(np.abs(Y), initial=0.0))
                   for X, Y in zip(mats, ref)):
                members.append(J)
                break
        else:
            groups.append((mats, [J]))
    reps = []
    for k, (_, members) in enumerate(groups):
        J0 = max(members, key=lambda J: J.c_bound)
        # the same C_c in a group; the largest remainder bound too
        reps.append(dataclasses.replace(J0, pair=(k, 0),
                            Ebar=np.zeros((0, J0.N + 1)),
                            c_perp=max(J.c_perp for J in members)))
    sub = options.certify(reps, lam)
    M = np.asarray(sub.M[reps[0].pair], dtype=float)
    pairs = [J.pair for J in joints]
    zeros = {J.pair: np.zeros((J.Ebar.shape[0],) * 2) for J in joints}
    cert = Certificate(
        lam=sub.lam, pairs=pairs, M={p: M for p in pairs},
        m={p: 0.0 for p in pairs}, U=zeros, W=dict(zeros),
        lifted={p: False for p in pairs}, structure="common",
        solver=sub.solver, status=sub.status, solve_time=sub.solve_time,
        joints={J.pair: J for J in joints}, ubar_sup=sub.ubar_sup,
        x2_sup=sub.x2_sup, margin=sub.margin, search=list(sub.search),
        lam_max=sub.lam_max, backend=sub.backend,
        balance=sub.balance)        # verify all pairs the way sub was
    cert.verify()                   # raises CertificateError on failure
    # the proof (on the cluster, if certify had one); bound = proven
    # precision
    cert = prove_or_repair(cert, options.client)
    return cert.annotated(meta_groups=len(reps))


def resolve_certificate(self, certificate=None):
    """The certificate of Theorems 1 and 2 that a bound, plan or search
    uses: ``certificate`` once checked to be for this closed loop, or
    ``self.certificate``, certifying with the defaults first when
    there is none.

    Parameters
    ----------
    certificate : Certificate, optional
        A certificate for this closed loop's joint systems.

    Returns
    -------
    Certificate

    Raises
    ------
    CertificateError
        ``certificate`` was made for other joint systems.
    """
    if certificate is not None:
        self._check_certificate(certificate)
        return certificate
    if self.certificate is None:
        self.certify()
    return self.certificate


def check_certificate(self, cert):
    """Refuse a certificate that was made for other joint systems: its
    M_bar says nothing about this closed loop."""
    pairs = list(getattr(cert, "pairs", []))
    if pairs != self.pairs:
        raise CertificateError(
            f"the certificate covers pairs {pairs}, this approximate "
            f"simulation has {self.pairs}; certify this object "
            "(asim.certify()) instead.")
    for p in pairs:
        mine, theirs = self._joints[p], cert.joints[p]
        same = all(
            np.array_equal(np.asarray(getattr(mine, a)),
                           np.asarray(getattr(theirs, a)))
            for a in ("A_prime", "B1", "B2", "C_prime", "Ebar", "Delta"))
        Dm, Dt = getattr(mine, "D", None), getattr(theirs, "D", None)
        same = same and (Dm is None) == (Dt is None) and (
            Dm is None or np.array_equal(np.asarray(Dm), np.asarray(Dt)))
        same = same and float(getattr(mine, "c_perp", 0.0)) == \
            float(getattr(theirs, "c_perp", 0.0))
        if not same or mine.c_bound != theirs.c_bound:
            raise CertificateError(
                f"the certificate was made for another joint system at "
                f"pair {p} (different gains, matrices, cells or "
                "disturbance bound); certify this object "
                "(asim.certify()) instead.", pair=p)


def trajectory_bound_of(self, cert):
    """`TrajectoryBound` of ``cert``, the comparison bound of D9 (an
    extension beyond the paper's eq. (16); it re-verifies the
    certificate when built, so it is built once per certificate and
    cached).

    Parameters
    ----------
    cert : Certificate
        A certificate of this closed loop (`resolve_certificate`).

    Returns
    -------
    TrajectoryBound
    """
    cached = getattr(self, "_tb", None)
    if cached is None or cached[0] is not cert:
        self._tb = (cert, _bounds.TrajectoryBound(cert))
    return self._tb[1]


def simulation_function(self, x1, x2, *, kappa=1.0, certificate=None):
    """Simulation function V = sqrt(w_bar' M_bar w_bar) / kappa.

    Paper eqs. (12), (13), (23), (24), with
    w = [x_1 - P x_2; x_2].  ``kappa * V >= ||y_1 - y_2||``.

    Parameters
    ----------
    x1 : array_like (n,) or (n, T)
        Concrete state(s).
    x2 : array_like (m,) or (m, T)
        Abstraction state(s).
    kappa : float
        The paper's kappa (V = S / kappa).
    certificate : Certificate, optional
        Default: the one of `certify`.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> V = asim.simulation_function(case.x1_0, case.x2_0, kappa=8.0)
    >>> e0 = case.x1_0[:2] - case.x2_0
    >>> bool(8.0 * V >= (e0 @ e0) ** 0.5)
    True
    """
    cert = self.resolve_certificate(certificate)
    pair = self.active_pair(x1, x2)
    return _bounds.simulation_function(cert, pair, self.joint_state(x1, x2),
                                       kappa=kappa)


def precision(self, x1_0, x2_0, ubar_sup, x2_sup, *, kind="corrected",
              kappa=1.0, certificate=None, u2_sup=None):
    """A-priori precision delta with ||e(t)|| <= delta for all t.

    ``kind="corrected"`` (default) is max(S(0), sqrt(m) + 2 d/lambda)
    (D9); ``kind="paper"`` is Theorem 1/2's formula (paper eqs.
    (16), (27)), conservative by about kappa.
    ``ubar_sup`` and ``x2_sup`` bound sup ||u~_2|| and sup ||x_2||.

    Parameters
    ----------
    x1_0 : array_like (n,)
        Initial concrete state.
    x2_0 : array_like (m,)
        Initial abstraction state.
    ubar_sup : float
        Bound on sup ||u~_2|| (the plan).
    x2_sup : float
        Bound on sup ||x_2|| (the abstraction state).
    kind : {'corrected', 'paper'}
        Which bound (see above).
    kappa : float
        The paper's kappa (only the paper's formula uses it).
    certificate : Certificate, optional
        Default: the one of `certify`.
    u2_sup : float, optional
        Bound on sup ||L_j x_2 + u~_2||, the abstraction's commanded
        input u_2 (for example ``max ||L x_2(t) + ubar(t)||`` of the
        plan).  ``kind="corrected"`` then bounds each pair's plan
        forcing by the smaller of its x2_sup and its u2_sup forms
        (`Certificate.d_bar`; an extension beyond the paper,
        docs/theory/bound_corrected.md).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> ours = asim.precision(case.x1_0, case.x2_0, 3.5, 3.1)
    >>> paper = asim.precision(case.x1_0, case.x2_0, 3.5, 3.1,
    ...                        kind="paper", kappa=8.0)
    >>> bool(ours < paper)
    True
    """
    if kind not in ("corrected", "paper"):
        raise ModelError(
            f"kind must be 'corrected' or 'paper' for an a-priori "
            f"precision, got {kind!r} (the 'trajectory' bound needs a "
            "simulation: use simulate(...).bound('trajectory')).")
    cert = self.resolve_certificate(certificate)
    pair = self.active_pair(x1_0, x2_0)
    S0 = _bounds.simulation_function(cert, pair,
                                     self.joint_state(x1_0, x2_0), kappa=1.0)
    return _bounds.precision(cert, S0, ubar_sup, x2_sup, kind=kind,
                             kappa=kappa, u2_sup=u2_sup)


def explain(self, x1_0=None, x2_0=None, ubar_sup=None, x2_sup=None, *,
            kind="corrected", certificate=None, u2_sup=None):
    """Take the a-priori precision apart: S(0), sqrt(m), and the plan
    forcing, the disturbance and the abstraction-state term of the
    worst pair, each as a share of the bound with the knob that moves
    it (`ctrl_pwa.explain`; the corrected precision of D9, which
    replaces paper eqs. (16) and (27); an extension beyond the paper).

    Parameters
    ----------
    x1_0, x2_0 : array_like, optional
        Initial states; S(0) is evaluated there.  Default: S(0) = 0.
    ubar_sup, x2_sup : float, optional
        sup ||u~_2|| and sup ||x_2||; default the weights of `certify`.
    kind : {"corrected"}
        The only a-priori bound with terms (a run's trajectory bound:
        ``simulate(...).explain()``).
    certificate : Certificate, optional
        Default: the one of `certify`.
    u2_sup : float, optional
        As in `precision`.

    Returns
    -------
    BoundExplanation
        Its ``bound`` equals `precision` with the same numbers.

    Examples
    --------
    Two scalar modes split at x = 0, tracked by an integrator:

    >>> import control as ct, ctrl_pwa as cp
    >>> modes = [ct.ss(-1.0, 1.0, 1.0, 0.0), ct.ss(1.0, 2.0, 1.0, 0.0)]
    >>> conc = cp.PWASystem(modes, [([[-1.0]], [0.0]), ([[1.0]], [0.0])],
    ...                     disturbance_bound=0.1)
    >>> asim = cp.ApproximateSimulation(conc, ct.ss(0.0, 1.0, 1.0, 0.0),
    ...                                 L=[[-1.0]])
    >>> cert = asim.certify(lam=1.0)
    >>> ex = asim.explain([-1.2], [-1.0], ubar_sup=0.8, x2_sup=1.0)
    >>> bool(abs(ex.bound - asim.precision([-1.2], [-1.0], 0.8, 1.0))
    ...      < 1e-12)
    True
    >>> ex.dominant.key              # B_i R = P G: no plan forcing
    'disturbance'
    """
    if kind != "corrected":
        raise ModelError(
            f"ApproximateSimulation.explain: kind must be 'corrected', "
            f"got {kind!r}; the trajectory bound needs a run: "
            "simulate(...).explain().")
    cert = self.resolve_certificate(certificate)
    S0 = 0.0
    if (x1_0 is None) != (x2_0 is None):
        raise ModelError("explain: give both x1_0 and x2_0 (S(0) is "
                         "evaluated at the initial joint state), or "
                         "neither (S(0) = 0).")
    if x1_0 is not None:
        pair = self.active_pair(x1_0, x2_0)
        S0 = float(_bounds.simulation_function(
            cert, pair, self.joint_state(x1_0, x2_0), kappa=1.0))
    return explain_precision(cert, S0, ubar_sup, x2_sup, u2_sup=u2_sup)
