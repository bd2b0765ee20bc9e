"""`ApproximateSimulationResponse`, the result of
`ApproximateSimulation.simulate` (a `control.TimeResponseData`): both
outputs, the error, the simulation function (paper eqs. (12), (13), (23),
(24)), the active pairs and the three bounds of decision D9 along the run.
"""

import warnings

import numpy as np
import control as ct

from ...certification import bounds as _bounds
from ...config import get_default
from ...errors import (CertificateError, HypothesisWarning, ModelError,
                       ReachError, warn_deprecated)
from ...certification.explain import explain_precision, explain_trajectory
from ..hypotheses import error_box_check, warn_error_box
from ...present.tables import approx_table

__all__ = ["ApproximateSimulationResponse"]

_KINDS = ("trajectory", "corrected", "paper", "reach")
#: The arguments of `ApproximateSimulation.reach_bound` that a run fixes.
_RUN_FIXED = ("T", "x1_0", "x2_0", "ubar", "certificate")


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

    def __init__(self, asim, cert, traj, ubar, disturbance, *, plant=None,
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

    def bound(self, kind="trajectory", *, kappa=1.0):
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

    def explain(self, kind="trajectory", *, at=None):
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
        fixed = sorted(set(options) & set(_RUN_FIXED))
        if fixed:
            raise ReachError(
                f"response.reach_bound: {fixed} are fixed by this run (its "
                f"horizon, initial states, plan and certificate); drop them, "
                f"or call asim.reach_bound(T, x1_0, x2_0, ubar, "
                f"certificate=...) for other ones.")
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

    def to_pandas(self, *, kappa=1.0):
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
