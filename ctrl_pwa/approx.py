"""`ApproximateSimulation`: the façade that ties the method together.

Given a concrete PWA system Sigma (paper eq. (PWA_concrete)) and an
abstraction, a linear `control.StateSpace` Sigma' (eq.
(linear_abstraction), Theorem 1) or a `PWASystem` Sigma'' (eq.
(PWA_abstraction), Theorem 2), it

1. finds the admissible pairs (i, j) and solves the matching equations
   (eqs. (approximate_relation_i), (approximate_relation_ij)) for one
   common P and a Q_ij per pair (decisions D3, D4, D5);
2. designs the interface gains K_i, L_j, R_ij (eqs. (In), (In_ij), D1);
3. certifies a simulation function with the LMIs (eqs. (LMI_M),
   (LMI_stable), (LMI_Mij), (LMI_stable_ij)) through picos, re-verified
   in numpy;
4. simulates the hierarchical closed loop (paper Fig. 1) with exact
   event-based switching of both systems, and returns the output error
   together with the three bounds of decision D9.
"""

import warnings

import numpy as np
import control as ct

from . import bounds as _bounds
from .certificate import certify as _certify
from .errors import (CertificateError, DimensionError, MatchingError,
                     ModelError, OutsideDomainError, PWAWarning)
from .hybrid import simulate_hybrid
from .interface import design_interface
from .joint import joint_system, match_and_pair, pair_region
from .matching import _modes
from .polyhedron import Polyhedron
from .pwa import PWASystem
from .signals import as_signal
from .tolerances import DISTURBANCE_BOUND_RTOL

__all__ = ["ApproximateSimulation", "ApproximateSimulationResponse"]

_KINDS = ("trajectory", "corrected", "paper")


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

    Implements the interface (paper eqs. (In), (In_ij)), the joint system
    (eqs. (entire_under_In), (entire_under_In_ij)) and the simulation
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
    K : None, "place", array_like or list, optional
        Interface gains K_i.  None: an LQR gain per mode
        (K_i = -K_lqr); "place": pole placement with ``poles``; a matrix
        for all modes or a list per mode.
    L : None, array_like or list, optional
        Abstraction input transformation L_j (eq. (abstraction_ioft));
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
                 abstraction_switching="projected"):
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
        self._abs_modes = _modes(abstraction, "abstraction")
        self.is_linear = is_linear
        self.abstraction_switching = ("projected" if is_linear
                                      else abstraction_switching)
        self.matching = self._match(P)
        self.P = self.matching.P
        self.interface = design_interface(
            concrete, abstraction, self.matching, K=K, L=L, R=R, poles=poles,
            lqr_weights=lqr_weights)
        self.Q = self.interface.Q
        self.R = self.interface.R
        self.K = self.interface.K
        self.L = self.interface.L
        con_modes = _modes(concrete, "concrete")    # normalised once, not
        self._joints = {                            # once per pair
            p: joint_system(con_modes, self._abs_modes, self.interface, p,
                            switching=self.abstraction_switching)
            for p in self.pairs}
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
        """The joint system of pair ``(i, j)`` (eq. (entire_under_In_ij)).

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
                **options):
        """Certify a simulation function with the LMIs (eqs. (LMI_M),
        (LMI_stable), (LMI_Mij), (LMI_stable_ij)).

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
        **options
            Passed to `ctrl_pwa.certify` (e.g. ``backend="cvxpy"``,
            ``structure``, ``margin``).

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
        self.certificate = _certify(joints, lam=lam, solver=solver,
                                    ubar_sup=ubar_sup, x2_sup=x2_sup,
                                    **options)
        return self.certificate

    def _cert(self, certificate=None):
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
            if not same or mine.c_bound != theirs.c_bound:
                raise CertificateError(
                    f"the certificate was made for another joint system at "
                    f"pair {p} (different gains, matrices, cells or "
                    "disturbance bound); certify this object "
                    "(asim.certify()) instead.", pair=p)

    def _trajectory_bound(self, cert):
        """`TrajectoryBound` of ``cert`` (it re-verifies the certificate
        when built, so it is built once per certificate)."""
        cached = getattr(self, "_tb", None)
        if cached is None or cached[0] is not cert:
            self._tb = (cert, _bounds.TrajectoryBound(cert))
        return self._tb[1]

    def _omega(self, x1, x2):
        x1 = np.asarray(x1, dtype=float)
        x2 = np.asarray(x2, dtype=float)
        return np.concatenate([x1 - self.P @ x2, x2])

    def active_pair(self, x1, x2):
        """The pair (i, j) active at (x_1, x_2).

        i is the concrete region of x_1; j is the abstraction region of
        pinv(P) x_1 (projected switching, D5) or of x_2 (own switching).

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
            region = pair_region(self.concrete, self.abstraction, self.P, p,
                                 self.abstraction_switching)
            if region.contains(np.concatenate([x1, x2])):
                return p
        raise OutsideDomainError(
            f"no admissible pair contains x1={x1}, x2={x2}.",
            state=np.concatenate([x1, x2]))

    def simulation_function(self, x1, x2, kappa=1.0, certificate=None):
        """Simulation function V = sqrt(w_bar' M_bar w_bar) / kappa.

        Paper eqs. (SF_0), (SF_1), (SF_ij_0), (SF_ij_1), with
        w = [x_1 - P x_2; x_2].  ``kappa * V >= ||y_1 - y_2||``.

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
        cert = self._cert(certificate)
        pair = self.active_pair(x1, x2)
        return _bounds.simulation_function(cert, pair, self._omega(x1, x2),
                                           kappa=kappa)

    def precision(self, x1_0, x2_0, ubar_sup, x2_sup, kind="corrected",
                  kappa=1.0, certificate=None):
        """A-priori precision delta with ||e(t)|| <= delta for all t.

        ``kind="corrected"`` (default) is max(S(0), sqrt(m) + 2 d/lambda)
        (D9); ``kind="paper"`` is Theorem 1/2's formula (eqs.
        (error_bound), (error_bound_ij)), conservative by about kappa.
        ``ubar_sup`` and ``x2_sup`` bound sup ||u~_2|| and sup ||x_2||.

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
        cert = self._cert(certificate)
        pair = self.active_pair(x1_0, x2_0)
        S0 = _bounds.simulation_function(cert, pair,
                                         self._omega(x1_0, x2_0), kappa=1.0)
        return _bounds.precision(cert, S0, ubar_sup, x2_sup, kind=kind,
                                 kappa=kappa)

    # -- closed-loop simulation ---------------------------------------------
    def _closed_loop(self, pair, ubar, dist, tb):
        """Vector field of z = [x_1; x_2; beta] for one pair."""
        i, j = pair
        itf = self.interface
        n, m = self.concrete.nstates, self.P.shape[1]
        A, B = self.concrete.As[i], self.concrete.Bs[i]
        off = self.concrete.offsets[i]
        K, L, R, Q = itf.gains(pair)
        F, G = self._abs_modes.As[j], self._abs_modes.Bs[j]
        A11 = A + B @ K
        A12 = B @ (Q + R @ L - K @ self.P)
        A22 = F + G @ L
        B1u = B @ R
        rate = tb.rate

        def field(t, z):
            x1, x2, beta = z[:n], z[n:n + m], z[n + m]
            u = ubar(t)
            dz = np.empty(n + m + 1)
            dz[:n] = A11 @ x1 + A12 @ x2 + B1u @ u + off + dist(t, x1)
            dz[n:n + m] = A22 @ x2 + G @ u
            dz[n + m] = rate(pair, beta, x2, u)
            return dz

        return field

    def simulate(self, T, x1_0, x2_0, ubar, disturbance=None,
                 certificate=None, **solver_opts):
        """Simulate the hierarchical closed loop (paper Fig. 1).

        The concrete system runs under the interface (eq. (In_ij)), the
        abstraction under u_2 = L_j x_2 + u~_2 (eq. (abstraction_ioft)).
        Both switch exactly at located events; sliding follows Filippov's
        solution.  The comparison bound beta of D9 is integrated with the
        state, so ``resp.bound("trajectory")`` is as accurate as the
        trajectory itself.

        Parameters
        ----------
        T : float or array_like
            Final time, or output times.
        x1_0, x2_0 : array_like
            Initial concrete and abstraction states.
        ubar : callable, array_like or (timepts, values)
            The plan u~_2(t): a callable f(t), a constant, or
            piecewise-constant samples.
        disturbance : callable, array_like or (timepts, values), optional
            The additive term w(t) (or w(t, x_1)) on the concrete state.
            The bounds assume ||offset_i + w|| <= the concrete system's
            bound; the response flags samples where that fails.
        certificate : Certificate, optional
            Defaults to ``self.certificate`` (certified on first use).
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
        >>> resp.status, resp.modes[0].tolist()
        ('completed', [0, 0])
        >>> bool((resp.error_norm <= resp.bound("trajectory")).all())
        True
        """
        cert = self._cert(certificate)
        n, m = self.concrete.nstates, self.P.shape[1]
        q = (self.abstraction.ninputs)
        x1_0 = _vector(x1_0, n, "x1_0")
        x2_0 = _vector(x2_0, m, "x2_0")
        u_sig = as_signal(ubar, q, "ubar")
        w_sig = as_signal(disturbance, n, "disturbance", allow_state=True)
        tb = self._trajectory_bound(cert)
        pair0 = self.active_pair(x1_0, x2_0)
        S0 = float(_bounds.simulation_function(
            cert, pair0, self._omega(x1_0, x2_0), kappa=1.0))
        fields, regions = [], []
        for p in self.pairs:
            fields.append(self._closed_loop(p, u_sig, w_sig, tb))
            reg = pair_region(self.concrete, self.abstraction, self.P, p,
                              self.abstraction_switching)
            regions.append(Polyhedron(
                np.hstack([reg.E, np.zeros((reg.nconstraints, 1))]), reg.f,
                dim=n + m + 1))
        z0 = np.concatenate([x1_0, x2_0, [tb.beta0(S0)]])
        breakpoints = np.union1d(u_sig.breakpoints, w_sig.breakpoints)
        try:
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
        return ApproximateSimulationResponse(self, cert, traj, u_sig, w_sig)


def _vector(x, n, name):
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.shape != (n,):
        raise DimensionError(f"{name} has {x.size} entries, expected {n}.")
    if not np.all(np.isfinite(x)):
        raise ModelError(f"{name} contains NaN or inf.")
    return x


class ApproximateSimulationResponse(ct.TimeResponseData):
    """Result of `ApproximateSimulation.simulate` (a
    `control.TimeResponseData`).

    ``outputs`` stacks [y_1; y_2], ``states`` stacks [x_1; x_2] and
    ``inputs`` is the plan u~_2.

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
    modes : ndarray
        Active pair (i, j) at every sample, shape (N, 2).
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
    disturbance_ok : bool
        False when some sample of ||offset_i + w(t)|| exceeded the bound the
        certificate assumes (the bounds are then not guaranteed).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar)
    >>> resp.x1.shape[0], resp.y1.shape[0], resp.modes.shape[1]
    (6, 2, 2)
    >>> bool((resp.error_norm <= resp.S + 1e-12).all())
    True
    """

    def __init__(self, asim, cert, traj, ubar, disturbance):
        n, m = asim.concrete.nstates, asim.P.shape[1]
        z = traj.states
        x1, x2, beta = z[:n], z[n:n + m], z[n + m]
        t = traj.time
        pairs = asim.pairs
        modes = np.array([pairs[k] for k in traj.modes], dtype=int).reshape(-1, 2)
        Cs = asim.concrete.Cs
        Hs = asim._abs_modes.Cs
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
            message=traj.message, return_x=True)
        self.asim = asim
        self.certificate = cert
        self.trajectory = traj
        self.x1, self.x2, self.y1, self.y2 = x1, x2, y1, y2
        self.error = y1 - y2
        self.error_norm = np.linalg.norm(self.error, axis=0)
        self.modes = modes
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
        # Hypothesis of the bounds: ||offset_i + w|| <= c_bound of the pair.
        cn = np.array([
            np.linalg.norm(asim.concrete.offsets[i] + disturbance(tk, x1[:, k]))
            for k, (tk, (i, _)) in enumerate(zip(t, modes))])
        cb = np.empty(t.size)
        for p, idx in groups.items():
            cb[idx] = asim.joint(*p).c_bound
        self.disturbance_norm = cn
        self.disturbance_ok = bool(np.all(
            cn <= cb * (1 + DISTURBANCE_BOUND_RTOL) + DISTURBANCE_BOUND_RTOL))
        if not self.disturbance_ok:
            warnings.warn(PWAWarning(
                "the disturbance exceeded the bound assumed by the "
                f"certificate (max ||c|| = {cn.max():.4g} > "
                f"{cb.max():.4g}); the error bounds are not guaranteed. "
                "Raise disturbance_bound in the PWASystem."), stacklevel=3)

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
            (eqs. (error_bound), (error_bound_ij)).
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
        cert = self.certificate
        if kind == "corrected":
            delta = _bounds.precision(cert, self.S[0], self.ubar_sup,
                                      self.x2_sup, kind="corrected")
            return np.full(self.time.shape, float(delta))
        if kind == "paper":
            return np.asarray(_bounds.paper_bound(
                cert, self.S, [tuple(p) for p in self.modes], self.ubar_sup,
                self.x2_sup, kappa))
        raise ModelError(f"kind must be one of {_KINDS}, got {kind!r}.")
