"""`ApproximateSimulation`, the façade: its construction (the matching,
the interface, the admissible pairs and their joint systems, paper eqs.
(6), (9), (10), (21), (22)), the data it shows, and the methods that hand
a task to the modules that solve it.

Its methods are defined by concept: this module holds the construction,
the data and the tasks (`plan`, `reach_bound`, `falsify`);
`ctrl_pwa.hierarchy.approx.certified` the certificate and the a-priori
bounds (Theorems 1 and 2), `ctrl_pwa.hierarchy.approx.closed_loop` the
simulation of the closed loop (paper Fig. 1) and the interface input.
Those are functions of the façade (``self``), bound in the class body
below, so the class shows every method as before.
"""


import numpy as np
import control as ct

from ...errors import (DimensionError, MatchingError, ModelError,
                       OutsideDomainError)
from ...synthesis.interface_design import design_interface
from ..falsification import falsify as _falsify
from ...relation.joint import joint_systems
from ...relation.matching_search import match_and_pair
from ...relation.pairs import pair_region
from ..planning import plan as _plan
from ..reach import reach_bound as _reach
from ...relation.modes import mode_data, pinv_each
from ...systems.pwa import PWASystem
from . import certified, closed_loop

__all__ = ["ApproximateSimulation"]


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
    scale_search : ScaleSearch or None
        What ``certify(scale=...)`` tried (None after ``scale=None``).
    simulate_options : tuple of str
        The options of `simulate` (its keywords but the data arguments and
        their python-control names); `reach_bound` checks its own keywords
        against them before any work.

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

    def __init__(self, concrete, abstraction, *, P=None, K=None, L=None,
                 R=None, poles=None, lqr_weights=None,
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
        # (the lists once: concrete.Bs and .offsets copy theirs per call)
        Bs, offsets = concrete.Bs, concrete.offsets
        Bp = (pinv_each(Bs) if self.compensate_offsets else None)
        for i in range(concrete.nmodes):
            B, c = Bs[i], np.asarray(offsets[i], float)
            uc = (-Bp[i] @ c if self.compensate_offsets
                  else np.zeros(B.shape[1]))
            self.u_offset.append(uc)
            self._residual_offsets.append(c + B @ uc)
        self.certificate = None
        self.scale_search = None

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

    certify = certified.certify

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

    resolve_certificate = certified.resolve_certificate
    _check_certificate = certified.check_certificate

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

    trajectory_bound_of = certified.trajectory_bound_of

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
                                 switching=self.abstraction_switching)
            if region.contains(np.concatenate([x1, x2])):
                return p
        raise OutsideDomainError(
            f"no admissible pair contains x1={x1}, x2={x2}.",
            state=np.concatenate([x1, x2]))

    simulation_function = certified.simulation_function
    precision = certified.precision
    explain = certified.explain

    # -- closed-loop simulation ---------------------------------------------
    _closed_loop = closed_loop.closed_loop_field
    simulate = closed_loop.simulate
    simulate_options = closed_loop.SIMULATE_KEYWORDS
    _pair_neighbors = closed_loop.pair_neighbors

    # -- the interface input and a nonlinear plant ----------------------------
    interface_input = closed_loop.interface_input
    _plant = closed_loop.as_plant
    _plant_loop = closed_loop.plant_field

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


