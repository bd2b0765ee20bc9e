"""The methods of `~ctrl_pwa.hierarchy.approx.ApproximateSimulation` that
run its closed loop (paper Fig. 1): `simulate`, with the vector field of
z = [x_1; x_2; beta] of each pair (the interface of paper eq. (21), the
abstraction under paper eq. (4) and the comparison bound of D9), the
candidate next pairs of a crossing, a nonlinear plant in place of the PWA
model, and `interface_input`.

Each is a function of the façade (``self``), bound in the class body of
`ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation`; this module is
internal to `ctrl_pwa.hierarchy.approx`.
"""

import inspect
import logging

import numpy as np
import control as ct

from ...certification import bounds as _bounds
from ...errors import (CertificateError, DimensionError, ModelError,
                       OutsideDomainError, SimulationError, real_vector)
from ...simulation.hybrid import (SIMULATE_OPTIONS, one_sided,
                                  simulate_hybrid)
from ...simulation.integrator import io_rhs
from ...systems.pwa_simulation import partition_neighbors
from ...certification.certificate import Certificate
from ...certification.pair_decay import PairTrajectoryBound
from ...relation.pairs import pair_regions
from ...geometry.polyhedron import Polyhedron
from ...simulation.signals import as_signal
from .response import ApproximateSimulationResponse

__all__ = []

# the logger of the façade's package, as before the split
_log = logging.getLogger(__package__)


def _alias(what, **named):
    """The one value given among a name and its python-control aliases
    (None if none), as `PWASystem.simulate` reads them."""
    given = {k: v for k, v in named.items() if v is not None}
    if len(given) > 1:
        raise SimulationError(
            f"{what} was given as {' and '.join(given)}; these are aliases "
            "(python-control's names), give only one.")
    return next(iter(given.values()), None)




def closed_loop_field(self, pair, ubar, dist, tb):
    """Vector field of z = [x_1; x_2; beta] for one pair."""
    i, j = pair
    itf = self.interface
    n, m = self.concrete.nstates, self.P.shape[1]
    # A(i), B(i): the mode's own arrays (.As/.Bs copy the whole list)
    A, B = self.concrete.A(i), self.concrete.B(i)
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
             disturbance=None, *, certificate=None, plant=None,
             input_hold="linear", decay=None, timepts=None,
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
    bad = sorted(set(solver_opts) - set(SIMULATE_KEYWORDS))
    if bad:                   # before any certify: a typo costs no search
        raise SimulationError(
            f"simulate: unknown option(s) {bad}; valid options are "
            f"{', '.join(SIMULATE_KEYWORDS)}.")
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
    pair_regs = pair_regions(self._con_modes, self._abs_modes, self.P,
                             self.pairs, switching=self.abstraction_switching)
    for p, reg in zip(self.pairs, pair_regs):
        fields.append(self._closed_loop(p, u_sig, w_sig, tb)
                      if fplant is None else
                      self._plant_loop(p, u_sig, w_sig, tb, fplant))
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


#: python-control's names of the data arguments of `simulate`: the time,
#: the joint initial state and the plan.
DATA_ALIASES = ("timepts", "initial_state", "X0", "inputs", "U")

#: The options of `simulate`: its keyword-only parameters, read from its
#: signature, but the `DATA_ALIASES`, then the options of `simulate_hybrid`
#: that it passes on (all but ``breakpoints`` and ``mode_labels``, which it
#: sets itself).
SIMULATE_KEYWORDS = tuple(
    name for name, par in inspect.signature(simulate).parameters.items()
    if par.kind is par.KEYWORD_ONLY and name not in DATA_ALIASES) + tuple(
    o for o in SIMULATE_OPTIONS if o not in ("breakpoints", "mode_labels"))


def pair_neighbors(self):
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


def interface_input(self, x1, x2, ubar, *, pair=None):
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


def as_plant(self, plant):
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


def plant_field(self, pair, ubar, dist, tb, fplant):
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
