"""`ApproximateSimulation`: the façade that ties the method together.

Given a concrete PWA system Sigma (paper eq. (1)) and an
abstraction, a linear `control.StateSpace` Sigma' (paper eq.
(2), Theorem 1) or a `PWASystem` Sigma'' (paper eq.
(3), Theorem 2), it

1. finds the admissible pairs (i, j) and solves the matching equations
   (paper eqs. (6), (9)) for one
   common P and a Q_ij per pair (decisions D3, D4, D5);
2. designs the interface gains K_i, L_j, R_ij (paper eqs. (10), (21), D1);
3. certifies a simulation function with the LMIs (paper eqs. (14),
   (15), (25), (26)) through picos, re-verified
   in numpy;
4. simulates the hierarchical closed loop (paper Fig. 1) with exact
   event-based switching of both systems, and returns the output error
   together with the three bounds of decision D9.
"""

import dataclasses
import logging
import warnings

import numpy as np
import control as ct

from ..certification import bounds as _bounds
from ..config import get_default
from ..errors import (CertificateError, DimensionError, HypothesisWarning,
                     MatchingError, ModelError, OutsideDomainError,
                     SimulationError, real_vector,
                     warn_deprecated)
from ..simulation.hybrid import one_sided, simulate_hybrid
from ..simulation.integrator import io_rhs
from ..systems.pwa_simulation import partition_neighbors
from ..synthesis.interface_design import design_interface
from ..certification.solve import certify as _certify
from ..certification.lam_search import prove_or_repair
from ..certification.certificate import Certificate
from .falsification import falsify as _falsify
from ..relation.joint import joint_systems
from ..relation.matching_search import match_and_pair
from ..certification.pair_decay import PairTrajectoryBound
from ..certification.explain import explain_precision, explain_trajectory
from ..relation.pairs import pair_region
from .planning import plan as _plan
from .hypotheses import error_box_check, warn_error_box
from .reach import reach_bound as _reach
from ..relation.modes import mode_data, pinv_each
from ..geometry.polyhedron import Polyhedron
from ..systems.pwa import PWASystem
from ..simulation.signals import as_signal
from ..present.tables import approx_table

__all__ = ["ApproximateSimulation", "ApproximateSimulationResponse"]

_log = logging.getLogger(__name__)

_KINDS = ("trajectory", "corrected", "paper", "reach")


def _alias(what, **named):
    """The one value given among a name and its python-control aliases
    (None if none), as `PWASystem.simulate` reads them."""
    given = {k: v for k, v in named.items() if v is not None}
    if len(given) > 1:
        raise SimulationError(
            f"{what} was given as {' and '.join(given)}; these are aliases "
            "(python-control's names), give only one.")
    return next(iter(given.values()), None)


def _as_abstraction(abstraction):
    """Check the abstraction; return ``(abstraction, is_linear)``."""
    if isinstance(abstraction, PWASystem):
        return abstraction, False
    if isinstance(abstraction, ct.StateSpace):
        if not abstraction.isctime():
            raise ModelError(
                "the abstraction is discrete-time; give a continuous-time "
                "control.StateSpace.")
        return abstraction, True
    raise ModelError(
        "abstraction must be a control.StateSpace (Theorem 1) or a "
        f"PWASystem (Theorem 2), got {type(abstraction).__name__}.")


class ApproximateSimulation:
    """Robust approximate simulation of a PWA system by an abstraction.

    Implements the interface (paper eqs. (10), (21)), the joint system
    (paper eqs. (11), (22)) and the simulation
    function of Theorems 1 and 2.

    Parameters
    ----------
    concrete : PWASystem
        The concrete system Sigma.
    abstraction : control.StateSpace or PWASystem
        Linear abstraction Sigma' (Theorem 1) or PWA abstraction Sigma''
        (Theorem 2).  Its outputs must have the size of the concrete
        outputs.
    P : array_like, optional
        Fix the map x_1 ~ P x_2.  By default P is solved from the matching
        equations, jointly over all admissible pairs (D3).
    K : None, "place", "lmi", array_like or list, optional
        Interface gains K_i.  None: an LQR gain per mode
        (K_i = -K_lqr); "place": pole placement with ``poles``; "lmi":
        co-designed with a common M under ``||K_i|| <= gain_bound``
        (`ctrl_pwa.synthesis.codesign`); a matrix for all modes or a list per mode.
    L : None, array_like or list, optional
        Abstraction input transformation L_j (paper eq. (4));
        None gives an LQR gain for (F_j, G_j).
    R : None, array_like or dict, optional
        R_ij; None gives the least-squares choice pinv(B_i) P G_j (D1).
    poles : array_like, optional
        Closed-loop poles for ``K="place"``.
    lqr_weights : tuple, optional
        ``(Q, R)`` weights for the default LQR gains.
    abstraction_switching : {"projected", "own"}
        "projected" (default, D5): abstraction mode j is the one whose
        region contains pinv(P) x_1, which keeps the pairs matched.
        "own": the abstraction switches on its own state x_2; pairs that
        cannot be matched exactly then carry their matching residual in
        the joint system, which enlarges the bound instead of breaking it.
    compensate_offsets : bool
        True (default; an extension beyond the paper, derived on the
        theory page): the interface adds u_c,i = -pinv(B_i) offset_i, which
        cancels the part of the known offset that the input can reach.
        Only (I - B_i pinv(B_i)) offset_i + w then enters the joint system,
        so c_bound_i = ||(I - B_i pinv(B_i)) offset_i|| +
        disturbance_bound_i.  False: the paper's interface, c_bound_i =
        ||offset_i|| + disturbance_bound_i.  Both are the same when the
        offsets are zero (the paper's cases).
    gain_convention : {"paper", "python-control"}
        Sign of the given ``K`` and ``L``: the paper's u = K x (default) or
        python-control's u = -K x (pass `control.lqr`'s gain as it is);
        see `design_interface`.  ``self.K`` and ``self.L`` always hold the
        paper's sign.
    gain_bound : float or sequence, optional
        For ``K="lmi"``: spectral-norm limit on each K_i.
    codesign : dict, optional
        For ``K="lmi"``: keywords of `ctrl_pwa.synthesis.codesign.synthesize_gains`.

    Attributes
    ----------
    P : ndarray (n, m)
    Q, R : dict
        Per pair ``(i, j)``.
    K : list
        Per concrete mode.
    L : list
        Per abstraction mode.
    pairs : list of tuple
        Admissible pairs (0-based).
    pair_report : PairReport
        Pruned pairs and why.
    interface : Interface
    u_offset : list of ndarray
        Per concrete mode, the offset compensation u_c,i added to the
        interface input (zeros with ``compensate_offsets=False``).
    certificate : Certificate or None
        Set by `certify`.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> asim.pairs
    [(0, 0), (1, 0), (2, 0)]
    >>> asim.P.round(12).tolist()[:3]
    [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    """

    def __init__(self, concrete, abstraction, P=None, K=None, L=None, R=None,
                 poles=None, lqr_weights=None,
                 abstraction_switching="projected", compensate_offsets=True,
                 gain_convention="paper", gain_bound=None, codesign=None):
        if not isinstance(concrete, PWASystem):
            raise ModelError(
                "concrete must be a PWASystem, got "
                f"{type(concrete).__name__}; build one with "
                "ctrl_pwa.PWASystem(modes, regions).")
        abstraction, is_linear = _as_abstraction(abstraction)
        if abstraction_switching not in ("projected", "own"):
            raise ModelError(
                "abstraction_switching must be 'projected' or 'own', got "
                f"{abstraction_switching!r}.")
        if abstraction.noutputs != concrete.noutputs:
            raise DimensionError(
                f"the abstraction has {abstraction.noutputs} outputs and the "
                f"concrete system {concrete.noutputs}; y_1 and y_2 must have "
                "the same size to compare them.")
        if not is_linear:
            offs = [np.asarray(c, dtype=float) for c in abstraction.offsets]
            bad = [j for j, c in enumerate(offs) if np.any(c != 0)]
            if bad or np.any(np.asarray(abstraction.disturbance_bound) != 0):
                raise ModelError(
                    "the PWA abstraction has "
                    + (f"nonzero offsets in modes {bad}" if bad
                       else "a nonzero disturbance_bound")
                    + "; the joint system of Theorem 2 assumes an "
                    "abstraction x2' = F_j x2 + G_j u2 without affine terms "
                    "or disturbances (it is the plan, not a plant). Remove "
                    "them, or fold a constant into the plan u~_2.")
        self.concrete = concrete
        self.abstraction = abstraction
        # F_j, G_j, H_j as lists for both kinds of abstraction (one mode j = 0
        # for a StateSpace), as the matching code sees them.
        self._abs_modes = mode_data(abstraction, "abstraction")
        self.is_linear = is_linear
        self.abstraction_switching = ("projected" if is_linear
                                      else abstraction_switching)
        self.matching = self._match(P)
        self.P = self.matching.P
        self.interface = design_interface(
            concrete, abstraction, self.matching, K=K, L=L, R=R, poles=poles,
            lqr_weights=lqr_weights, gain_convention=gain_convention,
            gain_bound=gain_bound, codesign=codesign)
        self.Q = self.interface.Q
        self.R = self.interface.R
        self.K = self.interface.K
        self.L = self.interface.L
        self.compensate_offsets = bool(compensate_offsets)
        # normalise the modes once: the builders would redo it per pair
        self._con_modes = mode_data(concrete, "concrete")
        self._joints = {
            J.pair: J for J in joint_systems(
                self._con_modes, self._abs_modes, self.interface, self.pairs,
                switching=self.abstraction_switching,
                compensate_offsets=self.compensate_offsets)}
        # u_c,i = -pinv(B_i) offset_i and the residual (I - B_i B_i^+) c_i
        self.u_offset, self._residual_offsets = [], []
        Bp = (pinv_each(concrete.Bs) if self.compensate_offsets else None)
        for i in range(concrete.nmodes):
            B, c = concrete.Bs[i], np.asarray(concrete.offsets[i], float)
            uc = (-Bp[i] @ c if self.compensate_offsets
                  else np.zeros(B.shape[1]))
            self.u_offset.append(uc)
            self._residual_offsets.append(c + B @ uc)
        self.certificate = None

    # -- construction helpers -------------------------------------------
    def _match(self, P):
        # D3/D5: one common P; with a PWA abstraction the admissible pairs
        # depend on P and P on the pairs, which match_and_pair resolves.
        sol, report = match_and_pair(self.concrete, self.abstraction, P=P,
                                     switching=self.abstraction_switching)
        self.pair_report = report
        return sol

    # -- public API ---------------------------------------------------------
    @property
    def pairs(self):
        """Admissible pairs ``(i, j)`` (0-based)."""
        return list(self.matching.pairs)

    def joint(self, i, j=0):
        """The joint system of pair ``(i, j)`` (paper eq. (22)).

        Parameters
        ----------
        i : int
            Concrete mode (0-based).
        j : int
            Abstraction mode (0-based; 0 for a linear abstraction).

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> J = asim.joint(0, 0)
        >>> J.A_prime.shape, J.is_cone
        ((8, 8), True)
        """
        try:
            return self._joints[(int(i), int(j))]
        except KeyError:
            raise MatchingError(
                f"pair ({i}, {j}) is not admissible; admissible pairs are "
                f"{self.pairs}.", pair=(i, j)) from None

    def certify(self, lam=None, solver=None, ubar_sup=1.0, x2_sup=1.0,
                s_procedure=True, **options):
        """Certify a simulation function with the LMIs (paper eqs. (14),
        (15), (25), (26)).

        Parameters
        ----------
        lam : float, optional
            Decay rate lambda; None searches it for the smallest bound.
        solver : str, optional
            Solver name for the backend (picos: default cvxopt; cvxpy:
            Clarabel or SCS).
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
        """
        joints = [self._joints[p] for p in self.pairs]
        if not s_procedure:
            self.certificate = self._certify_global(
                joints, lam=lam, solver=solver, ubar_sup=ubar_sup,
                x2_sup=x2_sup, **options)
            return self.certificate
        self.certificate = _certify(joints, lam=lam, solver=solver,
                                    ubar_sup=ubar_sup, x2_sup=x2_sup,
                                    **options)
        return self.certificate

    def _certify_global(self, joints, **kw):
        """Certificate with U_p = W_p = 0 (LMIs on the whole space): solve
        one LMI per group of identical joint matrices, then state it for
        every pair and re-verify all of them in numpy."""
        if kw.get("structure", "common") != "common":
            raise ModelError("s_procedure=False needs structure='common'.")
        rtol = get_default("approx.joint_group_rtol",
                           kw.pop("group_rtol", None))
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
        sub = _certify(reps, **kw)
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
        cert = prove_or_repair(cert, kw.get("client"))
        return cert.annotated(meta_groups=len(reps))

    @property
    def linearization_method(self):
        """``"rigorous"``, ``"sampled"`` or None: the status of the
        concrete model's disturbance bound, which every certificate of
        this closed loop and every plan rests on (the concrete
        `PWASystem.linearization_method`; an extension beyond the paper,
        issue 21).

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> arm = cp.cases.two_link_arm(cells=2)
        >>> asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction,
        ...                                 P=arm.P, K=arm.K, L=arm.L)
        >>> asim.linearization_method
        'sampled'
        """
        return self.concrete.linearization_method

    @property
    def abstraction_modes(self):
        """The abstraction's modes F_j, G_j, H_j and regions as the matching
        code sees them (`ctrl_pwa.relation.matching.mode_data`; one mode j = 0 for
        a StateSpace abstraction), read-only."""
        return self._abs_modes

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

    def _check_certificate(self, cert):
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

    @property
    def concrete_modes(self):
        """The concrete modes A_i, B_i, C_i and regions of paper eq.
        (1) as the matching code sees them
        (`ctrl_pwa.relation.matching.mode_data`), read-only."""
        return self._con_modes

    @property
    def residual_offsets(self):
        """Per concrete mode i, the affine offset a_i + B_i u_i^c of paper
        eq. (1) that the interface's constant input leaves in
        the error dynamics (the forcing of the joint system's affine
        column; an extension beyond the paper), read-only."""
        return tuple(self._residual_offsets)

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

    def joint_state(self, x1, x2):
        """The joint state omega = [x~; x_2] = [x_1 - P x_2; x_2] of paper
        eq. (5).

        Parameters
        ----------
        x1 : array_like (n,)
            State of the concrete system.
        x2 : array_like (m,)
            State of the abstraction.

        Returns
        -------
        ndarray (n + m,)
        """
        x1 = np.asarray(x1, dtype=float)
        x2 = np.asarray(x2, dtype=float)
        return np.concatenate([x1 - self.P @ x2, x2])

    def active_pair(self, x1, x2):
        """The pair (i, j) active at (x_1, x_2).

        The pair of paper eq. (20) whose cell holds the state.

        i is the concrete region of x_1; j is the abstraction region of
        pinv(P) x_1 (projected switching, D5) or of x_2 (own switching).

        Parameters
        ----------
        x1 : array_like (n,)
            Concrete state.
        x2 : array_like (m,)
            Abstraction state.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case2()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> asim.active_pair([1.0, 0, 0, 0], [1.0, 0])
        (3, 2)
        """
        x1 = np.asarray(x1, dtype=float)
        i = self.concrete.mode(x1)
        if self.is_linear:
            return (i, 0)
        for p in self.pairs:
            if p[0] != i:
                continue
            region = pair_region(self._con_modes, self._abs_modes, self.P, p,
                                 self.abstraction_switching)
            if region.contains(np.concatenate([x1, x2])):
                return p
        raise OutsideDomainError(
            f"no admissible pair contains x1={x1}, x2={x2}.",
            state=np.concatenate([x1, x2]))

    def simulation_function(self, x1, x2, kappa=1.0, certificate=None):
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

    def precision(self, x1_0, x2_0, ubar_sup, x2_sup, kind="corrected",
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

    def explain(self, x1_0=None, x2_0=None, ubar_sup=None, x2_sup=None,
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

    # -- closed-loop simulation ---------------------------------------------
    def _closed_loop(self, pair, ubar, dist, tb):
        """Vector field of z = [x_1; x_2; beta] for one pair."""
        i, j = pair
        itf = self.interface
        n, m = self.concrete.nstates, self.P.shape[1]
        A, B = self.concrete.As[i], self.concrete.Bs[i]
        # offset_i + B_i u_c,i: (I - B_i pinv(B_i)) offset_i when compensated
        off = self._residual_offsets[i]
        K, L, R, Q = itf.gains(pair)
        F, G = self._abs_modes.As[j], self._abs_modes.Bs[j]
        A11 = A + B @ K
        A12 = B @ (Q + R @ L - K @ self.P)
        A22 = F + G @ L
        B1u = B @ R
        rate = tb.rate
        if dist.depends_on_state:
            # Filippov: w(t, x_1) as seen from inside the concrete region
            inside, dist_raw = one_sided(self.concrete.regions[i]), dist

            def dist(t, x1):
                return dist_raw(t, inside(x1))

        def field(t, z):
            x1, x2, beta = z[:n], z[n:n + m], z[n + m]
            u = ubar(t)
            dz = np.empty(n + m + 1)
            dz[:n] = A11 @ x1 + A12 @ x2 + B1u @ u + off + dist(t, x1)
            dz[n:n + m] = A22 @ x2 + G @ u
            dz[n + m] = rate(pair, beta, x2, u)
            return dz

        return field

    def simulate(self, T=None, x1_0=None, x2_0=None, ubar=None,
                 disturbance=None, certificate=None, plant=None,
                 input_hold="linear", decay=None, *, timepts=None,
                 initial_state=None, X0=None, inputs=None, U=None,
                 params=None, squeeze=None, return_x=None,
                 return_states=None, solve_ivp_kwargs=None,
                 solve_ivp_method=None, **solver_opts):
        """Simulate the hierarchical closed loop (paper Fig. 1).

        The concrete system runs under the interface (paper eq. (21)), the
        abstraction under u_2 = L_j x_2 + u~_2 (paper eq. (4)).
        Both switch exactly at located events; sliding follows Filippov's
        solution.  The comparison bound beta of D9 is integrated with the
        state, so ``resp.bound("trajectory")`` is as accurate as the
        trajectory itself.

        The keywords of `control.input_output_response` work with the
        same meanings, as on `PWASystem.simulate`: ``timepts`` for ``T``,
        ``inputs``/``U`` for the plan ``ubar`` (the input of the
        response), ``initial_state``/``X0`` for the joint initial state
        [x1_0; x2_0] (the state of the response), ``params``, ``squeeze``,
        ``return_x``/``return_states``, ``solve_ivp_kwargs`` and
        ``solve_ivp_method``; see the docs page "Coming from
        python-control".  An extension beyond the paper.

        Parameters
        ----------
        T, timepts : float or array_like
            Final time, or output times.  Give one of the two.
        x1_0, x2_0 : array_like, optional
            Initial concrete and abstraction states; default 0, as in
            python-control.
        ubar, inputs, U : callable, array_like or (timepts, values), optional
            The plan u~_2(t): a callable f(t), a constant, or samples
            (default 0).  As in python-control, an array of shape
            ``(q, len(timepts))`` (or ``(len(timepts),)`` for one input)
            holds samples of u~_2 at the output times ``timepts``.  Give
            at most one of the three.
        disturbance : callable, array_like or (timepts, values), optional
            The additive term w(t) (or w(t, x_1)) on the concrete state.
            The bounds assume ||offset_i + B_i u_c,i + w|| <= c_bound_i
            (``||offset_i + w||`` without offset compensation); the
            response flags samples where that fails.
        certificate : Certificate, optional
            Defaults to ``self.certificate`` (certified on first use).
        plant : callable or control.NonlinearIOSystem, optional
            Run the loop with this plant in place of the PWA model (an
            extension beyond the paper): x_1' = plant(x_1, u_1) + w, with
            the interface input u_1 of the active pair.  A
            NonlinearIOSystem is evaluated by its private ``_rhs(t, x, u)``
            (`ctrl_pwa.simulation.integrator.io_rhs`).  The
            interface still switches on the PWA regions with the same
            event location, and the bounds are the usual ones: they hold
            when the plant's deviation from the active mode,
            ``plant(x_1, u_1) - (A_i x_1 + B_i u_1 + offset_i)``, plus w
            stays within the certified c_bound (for a model from
            `pwa_from_nonlinear`: inside each cell's error box).  The
            response measures that deviation at every sample
            (``disturbance_norm``, ``disturbance_ok``).  For a structured
            disturbance (``disturbance_matrix`` D) the part in range D is
            checked against c_bound and the part outside against the
            remainder bound c_perp (``disturbance_norm_D``,
            ``disturbance_norm_perp``).
        input_hold : {"linear", "zoh"}
            Interpolation of sampled ``ubar`` and ``disturbance``: linear,
            as python-control (default), or piecewise constant.
        decay : PairDecay or Certificate, optional
            Per-pair decay rates of the certificate
            (`ctrl_pwa.pair_decay_rates`), or the certificate itself when
            it was certified with per-pair rates (``pair_lam``, the
            default then); the trajectory bound then uses the active
            pair's lambda_p (an extension beyond the paper).
        initial_state, X0 : array_like (n + m,), optional
            python-control's name for the joint initial state
            [x1_0; x2_0]; not together with ``x1_0``/``x2_0``.
        params : dict, optional
            As in python-control; the closed loop has no parameters, so
            only None or ``{}`` is accepted.
        squeeze : bool, optional
            As in `control.TimeResponseData` (outputs, states, inputs).
        return_x, return_states : bool, optional
            Whether ``t, y, x = resp`` unpacks the states (default True,
            unlike python-control, as in ctrl_pwa 0.1).
        solve_ivp_kwargs : dict, optional
            ``method``, ``rtol``, ``atol``, ``max_step`` for
            `scipy.integrate.solve_ivp`, as in python-control.
        solve_ivp_method : str, optional
            The solve_ivp method, as in python-control.
        **solver_opts
            ``event_tol``, ``max_switches``, ``sliding``, ``outside``,
            ``method``, ``rtol``, ``atol``, ``max_step`` as in
            `PWASystem.simulate`.

        Returns
        -------
        ApproximateSimulationResponse

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.0)
        >>> resp = asim.simulate(2.0, case.x1_0, case.x2_0, case.ubar,
        ...                      disturbance=case.disturbance)
        >>> resp.status, resp.active_pairs[0].tolist()
        ('completed', [0, 0])
        >>> bool((resp.error_norm <= resp.bound("trajectory")).all())
        True

        python-control's names: the joint initial state and samples of the
        plan at the output times:

        >>> import numpy as np
        >>> t = np.linspace(0.0, 0.5, 6)
        >>> X0 = np.concatenate([case.x1_0, case.x2_0])
        >>> r = asim.simulate(timepts=t, initial_state=X0,
        ...                   inputs=np.ones((2, t.size)))
        >>> r.states.shape, r.inputs[:, 0].tolist()
        ((8, 6), [1.0, 1.0])
        """
        cert = self.resolve_certificate(certificate)
        n, m = self.concrete.nstates, self.P.shape[1]
        q = (self.abstraction.ninputs)
        T = _alias("the time", T=T, timepts=timepts)
        if T is None:
            raise SimulationError(
                "simulate() needs the time: a final time or output times, "
                "as T (positional) or timepts=.")
        joint0 = _alias("the joint initial state", initial_state=initial_state,
                        X0=X0)
        if joint0 is not None:
            if x1_0 is not None or x2_0 is not None:
                raise SimulationError(
                    "the initial state was given as x1_0/x2_0 and as "
                    "initial_state/X0 (python-control's name for the joint "
                    "state [x1_0; x2_0]); give only one.")
            joint0 = real_vector("initial_state", joint0, n + m)
            x1_0, x2_0 = joint0[:n], joint0[n:]
        x1_0 = np.zeros(n) if x1_0 is None else x1_0
        x2_0 = np.zeros(m) if x2_0 is None else x2_0
        ubar = _alias("the plan (the input)", ubar=ubar, inputs=inputs, U=U)
        if params is not None and dict(params):
            raise SimulationError(
                f"params {sorted(dict(params))} are not parameters of the "
                "closed loop: its dynamics (the modes, the interface and the "
                "abstraction) have none.  Change the systems or the gains "
                "instead.")
        rx = _alias("return_x", return_x=return_x, return_states=return_states)
        if solve_ivp_kwargs is not None:
            for key, value in dict(solve_ivp_kwargs).items():
                if key not in ("method", "rtol", "atol", "max_step"):
                    raise SimulationError(
                        f"solve_ivp_kwargs: {key!r} is not supported; the "
                        "hybrid simulator passes method, rtol, atol and "
                        "max_step to solve_ivp.")
                if key in solver_opts:
                    raise SimulationError(
                        f"{key} was given in solve_ivp_kwargs and as a "
                        "keyword; give it once.")
                solver_opts[key] = value
        if solve_ivp_method is not None:
            if "method" in solver_opts:
                raise SimulationError(
                    "the solve_ivp method was given twice (solve_ivp_method "
                    "and method); give it once.")
            solver_opts["method"] = solve_ivp_method
        tarr = np.asarray(T, dtype=float) if np.ndim(T) else None
        if isinstance(ubar, (list, np.ndarray)) and tarr is not None and \
                tarr.size >= 2:
            arr = np.asarray(ubar, dtype=float)
            N = tarr.size
            if arr.shape == (q, N) or (q == 1 and arr.shape == (N,)):
                # python-control's layout: u sampled at timepts
                ubar = (tarr, arr.reshape(q, N).T)
        if ubar is None:
            ubar = np.zeros(q)
        x1_0 = real_vector("x1_0", x1_0, n)
        x2_0 = real_vector("x2_0", x2_0, m)
        u_sig = as_signal(ubar, q, "ubar", hold=input_hold)
        w_sig = as_signal(disturbance, n, "disturbance", allow_state=True,
                          hold=input_hold)
        if decay is None and getattr(cert, "pair_lam", None) is not None:
            decay = cert
        if decay is None:
            tb = self.trajectory_bound_of(cert)
        elif isinstance(decay, Certificate):
            if decay is not cert:
                raise CertificateError(
                    "decay is another certificate than the one simulated; "
                    "pass certificate=... and decay=... the same object.")
            tb = PairTrajectoryBound(cert)
        else:
            if getattr(decay, "cert", None) is not cert:
                raise CertificateError(
                    "decay was computed for another certificate; call "
                    "ctrl_pwa.pair_decay_rates(asim.certificate).")
            tb = decay.trajectory_bound()
        pair0 = self.active_pair(x1_0, x2_0)
        S0 = float(_bounds.simulation_function(
            cert, pair0, self.joint_state(x1_0, x2_0), kappa=1.0))
        fplant = self._plant(plant)
        fields, regions = [], []
        for p in self.pairs:
            fields.append(self._closed_loop(p, u_sig, w_sig, tb)
                          if fplant is None else
                          self._plant_loop(p, u_sig, w_sig, tb, fplant))
            reg = pair_region(self._con_modes, self._abs_modes, self.P, p,
                              self.abstraction_switching)
            regions.append(Polyhedron(
                np.hstack([reg.E, np.zeros((reg.nconstraints, 1))]), reg.f,
                dim=n + m + 1))
        z0 = np.concatenate([x1_0, x2_0, [tb.beta0(S0)]])
        breakpoints = np.union1d(u_sig.breakpoints, w_sig.breakpoints)
        try:
            solver_opts.setdefault("neighbors", self._pair_neighbors())
            traj = simulate_hybrid(fields, regions, T, z0,
                                   breakpoints=breakpoints,
                                   mode_labels=self.pairs, **solver_opts)
        except OutsideDomainError as err:
            if err.state is None or err.time is None:
                raise
            z = np.asarray(err.state)
            raise OutsideDomainError(
                f"the closed loop left every admissible pair at t = "
                f"{err.time:.6g}: x1 = {np.round(z[:n], 6)}, "
                f"x2 = {np.round(z[n:n + m], 6)}.  Keep the plan inside the "
                "partition (x1 follows P x2), or pass outside='stop' to end "
                "the run there and keep the data.",
                state=z[:n], time=err.time) from err
        resp = ApproximateSimulationResponse(
            self, cert, traj, u_sig, w_sig, plant=fplant, squeeze=squeeze,
            return_x=True if rx is None else bool(rx))
        resp.decay = decay
        _log.info("closed loop of %s simulated to t = %.6g: %s, %d switches, "
                  "max ||e|| = %.4g", self.concrete.name,
                  float(resp.time[-1]), resp.status, len(resp.switches),
                  float(resp.error_norm.max()))
        return resp

    def _pair_neighbors(self):
        """Per pair (i, j), the pairs (i', j') that can contain a crossing
        point of its region: i' equal to i or touching it, and j' equal to
        j or touching it (`pwa_simulation.partition_neighbors`), so that
        the simulator's next-pair search does not scan every pair; None
        when a partition exposes no adjacency."""
        con = partition_neighbors(self.concrete)
        abs_ = ([[]] if isinstance(self.abstraction, ct.StateSpace)
                else partition_neighbors(self.abstraction))
        if con is None or abs_ is None:
            return None
        index = {p: k for k, p in enumerate(self.pairs)}
        out = []
        for i, j in self.pairs:
            out.append(sorted(
                index[(a, b)] for a in [i] + con[i] for b in [j] + abs_[j]
                if (a, b) in index and (a, b) != (i, j)))
        return out

    # -- the interface input and a nonlinear plant ----------------------------
    def interface_input(self, x1, x2, ubar, pair=None):
        """The concrete input u_1 the interface applies (paper eq.
        (21), plus the offset compensation u_c,i of the theory page).

        u_1 = R_ij u~_2 + (Q_ij + R_ij L_j) x_2 + K_i (x_1 - P x_2) + u_c,i
        with u_c,i = -pinv(B_i) offset_i (zero with
        ``compensate_offsets=False``).

        Parameters
        ----------
        x1, x2, ubar : array_like
            Concrete state, abstraction state, plan u~_2.
        pair : tuple, optional
            The active pair; default `active_pair` (x1, x2).

        Returns
        -------
        ndarray (p,)

        Examples
        --------
        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[0.0]], [[2.0]], [[1.0]], 0)
        >>> sys = cp.PWASystem([m], [cp.Polyhedron.universe(1)],
        ...                    offsets=[[3.0]])
        >>> asim = cp.ApproximateSimulation(sys, ct.ss(0, 1, 1, 0),
        ...                                 K=[[-1.0]], L=[[-1.0]])
        >>> asim.u_offset[0].tolist()                # -pinv(B) c = -1.5
        [-1.5]
        >>> asim.interface_input([0.0], [0.0], [0.0]).tolist()
        [-1.5]
        """
        x1 = real_vector("x1", x1, self.concrete.nstates)
        x2 = real_vector("x2", x2, self.P.shape[1])
        pair = self.active_pair(x1, x2) if pair is None else tuple(pair)
        u = self.interface.u(pair, x1 - self.P @ x2, x2, ubar)
        return u + self.u_offset[pair[0]]

    def _plant(self, plant):
        """A plant as ``f(t, x, u)``, checked on the sizes, or None."""
        if plant is None:
            return None
        n, p = self.concrete.nstates, self.concrete.ninputs
        if isinstance(plant, ct.InputOutputSystem):
            if plant.nstates != n or plant.ninputs != p:
                raise DimensionError(
                    f"the plant {plant.name} has {plant.nstates} states and "
                    f"{plant.ninputs} inputs; the concrete PWA model has {n} "
                    f"and {p}.")

            def fp(t, x, u):
                return io_rhs(plant, t, x, u)
        elif callable(plant):
            def fp(t, x, u):
                return np.asarray(plant(x, u), dtype=float).reshape(-1)
        else:
            raise ModelError(
                "plant must be a callable f(x, u) or a "
                f"control.NonlinearIOSystem, got {type(plant).__name__}.")
        return fp

    def _plant_loop(self, pair, ubar, dist, tb, fplant):
        """Vector field of z = [x_1; x_2; beta] with a nonlinear plant."""
        i, j = pair
        n, m = self.concrete.nstates, self.P.shape[1]
        K, L, R, Q = self.interface.gains(pair)
        F, G = self._abs_modes.As[j], self._abs_modes.Bs[j]
        K2 = Q + R @ L - K @ self.P
        A22 = F + G @ L
        uc = self.u_offset[i]
        rate = tb.rate

        def field(t, z):
            x1, x2, beta = z[:n], z[n:n + m], z[n + m]
            u = ubar(t)
            u1 = R @ u + K2 @ x2 + K @ x1 + uc
            dz = np.empty(n + m + 1)
            dz[:n] = fplant(t, x1, u1) + dist(t, x1)
            dz[n:n + m] = A22 @ x2 + G @ u
            dz[n + m] = rate(pair, beta, x2, u)
            return dz

        return field

    def plan(self, x2_0, target, T, *, obstacles=(), margin="trajectory",
             steps=None, **options):
        """Plan u~_2 so that the concrete output provably reaches
        ``target`` at T and avoids ``obstacles`` (an extension beyond the
        paper; see `ctrl_pwa.hierarchy.planning.plan` and the docs' page "Planning
        with a guarantee").

        Parameters
        ----------
        x2_0 : array_like
            Initial abstraction state.
        target : Polyhedron or (center, radius)
            Target set in output space.
        T : float
            Horizon.
        obstacles : sequence of Polyhedron or (center, radius)
        margin : float, "corrected", "trajectory" or "reach"
        steps : int, optional
            Piecewise-constant intervals (default 100).
        **options
            ``x1_0``, ``certificate``, ``bounds``, ``disc_sides``,
            ``settle``, ``max_iter``, ``nsub``, ``solver``,
            ``raise_on_failure``, ``reach_options`` as in `ctrl_pwa.hierarchy.planning.plan`.

        Returns
        -------
        Plan

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.9)
        >>> p = asim.plan(case.x2_0, ([3.0, 0.5], 1.0), 20.0, steps=40)
        >>> p.kind, p.feasible, bool(p.bound[-1] <= p.margin)
        ('trajectory', True, True)
        """
        return _plan(self, x2_0, target, T, obstacles=obstacles,
                     margin=margin, steps=steps, **options)

    def reach_bound(self, T, x1_0, x2_0, ubar, *, dt=None, n_dirs=64,
                    initial_set=None, **options):
        """A bound on ||e(t)|| for every admissible disturbance: the
        reachable tube along the nominal pairs, sound across switching (an
        extension beyond the paper; `ctrl_pwa.hierarchy.reach.reach_bound`, docs page
        "Reachable tubes").

        Parameters
        ----------
        T, x1_0, x2_0, ubar
            As in `simulate` (T a final time).
        dt : float, optional
            Grid step (default 0.005).
        n_dirs : int
            Output directions.
        initial_set : None, ("box", radii) or ("ellipsoid", Q)
            Set of x1_0 around the point.
        **options
            ``certificate``, ``decay``, ``covers``, ``max_window`` and
            solver options of `simulate`.

        Returns
        -------
        ReachBound

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.0)
        >>> rb = asim.reach_bound(1.0, case.x1_0, case.x2_0, case.ubar,
        ...                       dt=0.01)
        >>> rb.kind, rb.sound_everywhere
        ('reach', True)
        """
        return _reach(self, T, x1_0, x2_0, ubar, dt=dt, n_dirs=n_dirs,
                      initial_set=initial_set, **options)

    def falsify(self, T, x1_0, x2_0, ubar, *, method="adjoint", n_starts=4,
                n_jobs=None, backend=None, seed=None, **options):
        """Search for the disturbance ||w(t)|| <= cbar that makes
        max ||e(t)|| largest along this run, and measure the bounds against
        it (an extension beyond the paper; see `ctrl_pwa.falsify` and the
        docs page "Tightness of the bounds").

        Parameters
        ----------
        T, x1_0, x2_0, ubar
            As in `simulate` (T a final time).
        method : {"adjoint", "random"}
        n_starts : int
        n_jobs : int, optional
            joblib workers over the starts.
        backend : None, str or dask.distributed.Client, optional
            "dask" (with ``client=``), a Client, an address, or a joblib
            backend.
        seed : int, optional
        **options
            ``max_iter``, ``budget``, ``client``, ``kappa``, ``n_grid``,
            ``n_pieces``, ``progress``, ``certificate``, ``settle_rtol``,
            ``seed_from`` and solver options of `simulate`.

        Returns
        -------
        FalsificationResult

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.0)
        >>> res = asim.falsify(2.0, case.x1_0, case.x2_0, case.ubar,
        ...                    n_starts=1, max_iter=2)
        >>> all(res.holds.values()), bool(res.tightness >= 1.0)
        (True, True)
        """
        return _falsify(self, T, x1_0, x2_0, ubar, method=method,
                        n_starts=n_starts, n_jobs=n_jobs, backend=backend,
                        seed=seed, **options)


class ApproximateSimulationResponse(ct.TimeResponseData):
    """Result of `ApproximateSimulation.simulate` (a
    `control.TimeResponseData`).

    ``outputs`` stacks [y_1; y_2], ``states`` stacks [x_1; x_2] and
    ``inputs`` is the plan u~_2.

    Parameters
    ----------
    asim : ApproximateSimulation
        The set-up that was simulated.
    cert : Certificate
        The certificate the bounds use.
    traj : HybridResponse
        The closed-loop trajectory of z = [x_1; x_2; beta].
    ubar : callable
        The plan u~_2(t).
    disturbance : callable
        The disturbance w(t, x_1).
    plant : callable, optional
        The true plant's field f(t, x_1, u_1) when the run used
        ``simulate(plant=...)``; then the deviation of the plant from the
        active mode, plus w, is measured at every sample
        (``disturbance_norm``).  None: the PWA model itself.
    squeeze, return_x : bool, optional
        As in `control.TimeResponseData`.

    Attributes
    ----------
    x1, x2 : ndarray
        Concrete and abstraction states, shapes (n, N) and (m, N).
    y1, y2 : ndarray
        Outputs, shape (k, N).
    error : ndarray
        e = y_1 - y_2, shape (k, N).
    error_norm : ndarray
        ||e(t)||, shape (N,).
    active_pairs : ndarray
        Active pair (i, j) at every sample, shape (N, 2) (``modes`` is a
        deprecated alias).
    pairs : list of tuple
        The admissible pairs (as `ApproximateSimulation.pairs`).
    switches : list
        Switching events of the closed loop; their ``from_mode`` and
        ``to_mode`` index ``pairs`` (``resp.pairs[sw.to_mode]`` is the pair
        (i, j)).
    sliding_intervals : list
    S : ndarray
        sqrt(w_bar' M_bar w_bar) >= ||e|| at every sample.
    V : ndarray
        S with kappa = 1 (use ``S / kappa`` for another kappa).
    beta : ndarray
        The comparison bound of D9 (``bound("trajectory")``).
    u1 : ndarray
        The concrete input of the interface (with the offset
        compensation), shape (p, N).
    disturbance_norm : ndarray
        ||c(t)|| at every sample: ||offset_i + B_i u_c,i + w(t)||, or with
        a ``plant``, ||plant(x_1, u_1) + w - A_i x_1 - B_i (u_1 - u_c,i)||
        (what the plant does beyond the active mode's linear part).
    disturbance_ok : bool
        False when some sample of ``disturbance_norm`` exceeded the bound
        the certificate assumes (the bounds are then not guaranteed).
    in_error_box : ndarray of bool or None
        For a concrete model from `pwa_from_nonlinear`: whether (x_1, u_1)
        lay in the active cell's error box (where its linearisation bound
        holds) at every sample; None otherwise.
    decay : PairDecay, Certificate or None
        The per-pair decay rates the trajectory bound used (``simulate``'s
        ``decay``), or None: one lambda.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar)
    >>> resp.x1.shape[0], resp.y1.shape[0], resp.active_pairs.shape[1]
    (6, 2, 2)
    >>> bool((resp.error_norm <= resp.S + 1e-12).all())
    True
    """

    def __init__(self, asim, cert, traj, ubar, disturbance, plant=None,
                 squeeze=None, return_x=True):
        n, m = asim.concrete.nstates, asim.P.shape[1]
        z = traj.states
        x1, x2, beta = z[:n], z[n:n + m], z[n + m]
        t = traj.time
        pairs = asim.pairs
        modes = np.array([pairs[k] for k in traj.modes], dtype=int).reshape(-1, 2)
        Cs = asim.concrete.Cs
        Hs = asim.abstraction_modes.Cs
        # Per-pair quantities are evaluated on all samples of a pair at once.
        groups = {}
        for k, p in enumerate(traj.modes):
            groups.setdefault(int(p), []).append(k)
        groups = {pairs[q]: np.array(idx) for q, idx in groups.items()}
        y1 = np.empty((Cs[0].shape[0], t.size))
        y2 = np.empty((Hs[0].shape[0], t.size))
        for (i, j), idx in groups.items():
            y1[:, idx] = Cs[i] @ x1[:, idx]
            y2[:, idx] = Hs[j] @ x2[:, idx]
        u = np.column_stack([ubar(tk) for tk in t])
        super().__init__(
            t, np.vstack([y1, y2]), states=z[:n + m], inputs=u,
            title=f"Approximate simulation of {asim.concrete.name}",
            sysname=asim.concrete.name, success=traj.status == "completed",
            message=traj.message, return_x=return_x, squeeze=squeeze)
        self.asim = asim
        self.certificate = cert
        self._ubar = ubar
        self._u = u
        self.decay = None
        self._reach = None
        self.trajectory = traj
        self.x1, self.x2, self.y1, self.y2 = x1, x2, y1, y2
        self.error = y1 - y2
        self.error_norm = np.linalg.norm(self.error, axis=0)
        self.active_pairs = modes
        self.pairs = pairs
        self.switches = traj.switches
        self.sliding_intervals = traj.sliding_intervals
        self.sliding = traj.sliding
        self.status = traj.status
        omega = np.vstack([x1 - asim.P @ x2, x2])
        self.S = np.empty(t.size)
        for p, idx in groups.items():
            self.S[idx] = _bounds.simulation_function(cert, p, omega[:, idx],
                                                      kappa=1.0)
        self.V = self.S
        self.beta = beta
        self.ubar_sup = float(np.max(np.linalg.norm(u, axis=0))) if u.size else 0.0
        self.x2_sup = float(np.max(np.linalg.norm(x2, axis=0)))
        # The concrete input u_1 of the interface at every sample.
        u1 = np.empty((asim.concrete.ninputs, t.size))
        for (i, j), idx in groups.items():
            K, L, R, Q = asim.interface.gains((i, j))
            u1[:, idx] = (R @ u[:, idx] + (Q + R @ L - K @ asim.P) @ x2[:, idx]
                          + K @ x1[:, idx] + asim.u_offset[i][:, None])
        self.u1 = u1
        self.plant = plant
        # Hypothesis of the bounds: ||offset_i + B_i u_c,i + w|| <= c_bound
        # of the pair (offset_i + w without offset compensation).  With a
        # plant the constant part is what the plant does beyond the mode's
        # linear part: plant(x1, u1) - A_i x1 - B_i u1 + B_i u_c,i.
        As, Bs = asim.concrete.As, asim.concrete.Bs
        cvec = np.empty((asim.concrete.nstates, t.size))
        for k, (tk, (i, _)) in enumerate(zip(t, modes)):
            w = disturbance(tk, x1[:, k])
            if plant is None:
                cvec[:, k] = asim.residual_offsets[i] + w
            else:
                cvec[:, k] = (plant(tk, x1[:, k], u1[:, k]) + w
                              - As[i] @ x1[:, k] - Bs[i] @ u1[:, k]
                              + Bs[i] @ asim.u_offset[i])
        cn = np.linalg.norm(cvec, axis=0)
        # For a model with error boxes (pwa_from_nonlinear): did
        # (x_1, u_1) stay in the box of the active cell, where its
        # linearisation bound holds?  With a plant, a violation is a
        # HypothesisWarning naming the time, cell and coordinate.
        self.in_error_box = None
        if asim.concrete.error_box is not None:
            self.in_error_box, first = error_box_check(
                asim.concrete.error_box, x1, u1, modes[:, 0])
            if plant is not None and first is not None:
                warn_error_box(first, t, asim.concrete.nstates)
        cb = np.empty(t.size)
        for p, idx in groups.items():
            cb[idx] = asim.joint(*p).c_bound
        self.disturbance_norm = cn
        rtol = get_default("approx.disturbance_bound_rtol")
        # A structured disturbance (docs/theory/structured.md): the part
        # in range D_i is bounded by c_bound, the part outside by c_perp.
        self.disturbance_norm_D = self.disturbance_norm_perp = None
        if any(asim.joint(*p).D is not None for p in groups):
            cD, cP = cn.copy(), np.zeros(t.size)
            cpb = np.zeros(t.size)
            for p, idx in groups.items():
                J = asim.joint(*p)
                if J.D is None:
                    continue
                D = np.asarray(J.D, dtype=float)
                a = D.T @ cvec[:, idx]
                cD[idx] = np.linalg.norm(a, axis=0)
                cP[idx] = np.linalg.norm(cvec[:, idx] - D @ a, axis=0)
                cpb[idx] = J.c_perp
            self.disturbance_norm_D = cD
            self.disturbance_norm_perp = cP
            ok_perp = bool(np.all(cP <= cpb * (1 + rtol) + rtol))
            self.disturbance_ok = bool(np.all(cD <= cb * (1 + rtol) + rtol)
                                       ) and ok_perp
            cn = cD
            if not ok_perp:
                k = int(np.argmax(cP - cpb))
                warnings.warn(HypothesisWarning(
                    "the disturbance has a part outside range D "
                    f"(disturbance_matrix) of norm {cP[k]:.4g} at t = "
                    f"{float(t[k]):.4g} (pair {tuple(modes[k])}), above "
                    f"the remainder bound c_perp = {cpb[k]:.4g}; the error "
                    "bounds are not guaranteed. Add the missing directions "
                    "to disturbance_matrix, or raise "
                    "disturbance_remainder.",
                    hypothesis="disturbance_remainder", time=float(t[k]),
                    cell=int(modes[k][0]), value=float(cP[k]),
                    limit=float(cpb[k])), stacklevel=3)
        else:
            self.disturbance_ok = bool(np.all(cn <= cb * (1 + rtol) + rtol))
        over = cn > cb * (1 + rtol) + rtol
        if np.any(over):
            k = int(np.argmax(over))
            warnings.warn(HypothesisWarning(
                "the disturbance exceeded the bound assumed by the "
                f"certificate (max ||c|| = {cn.max():.4g} > "
                f"{cb.max():.4g}; first at t = {float(t[k]):.4g} in cell "
                f"{int(modes[k][0])}); the error bounds are not guaranteed. "
                + ("Raise disturbance_bound in the PWASystem." if plant is None
                   else "The plant differs from its PWA model by more than "
                   "the model's bound: keep the state and the input inside "
                   "the cells' error boxes, refine the grid, or raise the "
                   "bound (a sampled estimate may be too small)."),
                hypothesis="disturbance", time=float(t[k]),
                cell=int(modes[k][0]), value=float(cn[k]),
                limit=float(cb[k])), stacklevel=3)

    def bound(self, kind="trajectory", kappa=1.0):
        """Error bound at every sample: ``||e(t)|| <= bound(t)``.

        Parameters
        ----------
        kind : {"trajectory", "corrected", "paper"}
            "trajectory": the comparison-lemma bound beta(t) of D9;
            "corrected": max(S(0), sqrt(m) + 2 d/lambda) with d from the
            sup norms of u~_2 and x_2 along this run (taken over the output
            samples, so pass a dense ``T`` for fast signals, or use
            `ApproximateSimulation.precision` with your own sup norms);
            "paper": Theorem 1/2's formula max(S(t), kappa b_p(t))
            (paper eqs. (16), (27)).
        kappa : float
            Only used by "paper".

        Returns
        -------
        ndarray, shape (N,)

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.0)
        >>> resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
        ...                      disturbance=case.disturbance)
        >>> b = {k: resp.bound(k, kappa=8.0).max()
        ...      for k in ("trajectory", "corrected", "paper")}
        >>> bool(b["trajectory"] <= b["corrected"] <= b["paper"])
        True
        """
        if kind == "trajectory":
            return self.beta.copy()
        if kind == "reach":
            return self.reach_bound().at(self.time)
        cert = self.certificate
        if kind == "corrected":
            delta = _bounds.precision(cert, self.S[0], self.ubar_sup,
                                      self.x2_sup, kind="corrected")
            return np.full(self.time.shape, float(delta))
        if kind == "paper":
            return np.asarray(_bounds.paper_bound(
                cert, self.S, [tuple(p) for p in self.active_pairs], self.ubar_sup,
                self.x2_sup, kappa))
        raise ModelError(f"kind must be one of {_KINDS}, got {kind!r}.")

    def explain(self, kind="trajectory", at=None):
        """Take this run's bound apart into its terms, each as a share of
        the bound with the knob that moves it (`ctrl_pwa.explain`; an
        extension beyond the paper).

        ``kind="trajectory"``: the comparison bound of D9 at the time
        ``at`` (default where it is largest) as the sum of S(0) decayed,
        sqrt(m), the known signals (plan and abstraction state) and the
        disturbance, the last two also per pair.  ``kind="corrected"``:
        the a-priori precision at this run's S(0) and sup norms (as
        ``bound("corrected")``; D9, replacing paper eqs. (16), (27)).

        Parameters
        ----------
        kind : {"trajectory", "corrected"}
        at : float, optional
            The time to explain (nearest sample); only "trajectory".

        Returns
        -------
        BoundExplanation
            For "trajectory" the terms add up to the bound evaluated on the
            samples (`trajectory_bound_samples`); ``reference`` is
            ``bound("trajectory")`` at that time, integrated with the run.

        Raises
        ------
        CertificateError
            ``kind="trajectory"`` for a run with per-pair decay rates.

        Examples
        --------
        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> modes = [ct.ss(-1.0, 1.0, 1.0, 0.0), ct.ss(1.0, 2.0, 1.0, 0.0)]
        >>> conc = cp.PWASystem(modes, [([[-1.0]], [0.0]), ([[1.0]], [0.0])],
        ...                     disturbance_bound=0.1)
        >>> asim = cp.ApproximateSimulation(conc, ct.ss(0.0, 1.0, 1.0, 0.0),
        ...                                 L=[[-1.0]])
        >>> cert = asim.certify(lam=1.0)
        >>> resp = asim.simulate(np.linspace(0, 4, 81), [-1.2], [-1.0], 0.8,
        ...                      disturbance=lambda t: [0.1 * np.sin(3 * t)])
        >>> ex = resp.explain()
        >>> bool(abs(ex.bound - ex.reference) < 1e-3 * ex.reference)
        True
        >>> [t.key for t in ex.terms]
        ['S0', 'sqrt_m', 'known', 'disturbance']
        """
        cert = self.certificate
        if kind == "corrected":
            if at is not None:
                raise ModelError("explain: 'at' applies to the trajectory "
                                 "bound; the corrected precision is one "
                                 "number for the whole run.")
            return explain_precision(cert, float(self.S[0]), self.ubar_sup,
                                     self.x2_sup)
        if kind != "trajectory":
            raise ModelError(f"explain: kind must be 'trajectory' or "
                             f"'corrected', got {kind!r}.")
        if self.decay is not None:
            raise CertificateError(
                "explain(kind='trajectory') takes apart the bound with one "
                "lambda, but this run used per-pair decay rates (simulate's "
                "decay=...); simulate without decay, or use "
                "kind='corrected'.")
        return explain_trajectory(cert, self.time,
                                  [tuple(p) for p in self.active_pairs],
                                  self.x2, self._u, float(self.S[0]), at=at,
                                  reference=self.beta)

    def reach_bound(self, **options):
        """The reach bound (`ApproximateSimulation.reach_bound`) for this
        run's plan, initial states and horizon, computed once and kept; it
        holds for every admissible disturbance, not only this run's (an
        extension beyond the paper; docs page "Reachable tubes").

        Parameters
        ----------
        **options
            As in `ApproximateSimulation.reach_bound`; passing any
            recomputes.

        Returns
        -------
        ReachBound

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.0)
        >>> r = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
        ...                   disturbance=case.disturbance)
        >>> bool((r.error_norm <= r.bound("reach")).all())
        True
        """
        if self._reach is None or options:
            self._reach = self.asim.reach_bound(
                float(self.time[-1]), self.x1[:, 0], self.x2[:, 0],
                self._ubar, certificate=self.certificate, **options)
        return self._reach

    # -- python-control conventions (docs: "Coming from python-control") --
    @property
    def modes(self):
        """Deprecated name of `active_pairs` (removed in ctrl_pwa 0.3,
        `ctrl_pwa.errors.REMOVAL_VERSION`)."""
        warn_deprecated("ApproximateSimulationResponse.modes",
                        ".active_pairs (same (N, 2) array of pairs)")
        return self.active_pairs

    def to_pandas(self, kappa=1.0):
        """Table of the run: time, plan, outputs, states, pair, error norm,
        S and the three bounds (`ctrl_pwa.present.tables.to_pandas`; the paper's
        bound is paper eq. (27)).

        Parameters
        ----------
        kappa : float
            The paper's kappa, used by the column ``bound_paper``.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.0)
        >>> df = asim.simulate(0.5, case.x1_0, case.x2_0,
        ...                    case.ubar).to_pandas(kappa=case.kappa)
        >>> df.columns[-6:].tolist()
        ['error_norm', 'S', 'bound_trajectory', 'bound_corrected', 'bound_paper', 'disturbance_norm']
        """
        return approx_table(self, kappa=kappa)
