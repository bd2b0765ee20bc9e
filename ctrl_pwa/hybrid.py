"""Event-based simulation of switched (piecewise) vector fields.

This is the simulation engine behind `PWASystem.simulate` (the concrete
system of paper eq. (PWA_concrete)) and behind the closed-loop simulation
of the joint system (paper eq. (entire_under_In)).  It knows nothing about
PWA matrices: it integrates a list of vector fields ``fields[q](t, z)``, mode
``q`` being active while ``z`` lies in the polyhedron ``regions[q]``.

How a run proceeds (SPEC section 4)
-----------------------------------
* Every *segment* (one mode, or one sliding motion, between two events) is
  integrated by `control.input_output_response` on a cached per-mode
  `control.NonlinearIOSystem` with no inputs, ``evaluation_times=None`` and
  one terminal event per region row (``E_k z - f_k`` crossing zero
  downwards; a row that starts on its boundary is shifted by a tiny margin
  so that it neither fires at once nor misses a slow exit).
  python-control drops the event data, so the crossing is read from the
  last sample (scipy puts the terminal event point last, located by
  ``brentq`` on the step interpolant to 4 eps), the crossed row is
  identified from the region rows, and the time is refined by Newton steps
  on that row, ``g(t) = E_k z(t) - f_k``, ``g' = E_k f_q(t, z)``, with tiny
  corrective `scipy.integrate.solve_ivp` steps (forward or backward) until
  the correction is below ``event_tol``.
* An integrator step can jump over a crossing and its return (polynomial
  trajectories give huge steps).  After each mode segment the cubic Hermite
  interpolant of every row between samples (with the field at the samples,
  which explicit Runge-Kutta solvers provide for free) is checked; a step
  where a row may dip below zero is re-integrated with sub-steps of 1/16,
  which are checked again the same way, recursively, down to
  ``event_tol`` (``check_grazing``).  The Newton refinement never steps
  back before output already written.
* Breakpoints (jump times of piecewise-constant inputs) end a segment too.
  Inside a segment ending at a breakpoint the fields are evaluated with
  ``t`` clamped to just below it, so no stage sees the value after the jump.
* After a crossing, the next mode is chosen by the vector field: among the
  regions containing the point, one whose field points into it (for every
  active row ``E_k f >= 0``), preferring the largest minimum entry rate --
  never by index order.  When the field of the current mode points out
  through one facet and the field of a neighbour across it points back, the
  motion is *sliding*: with ``sliding="filippov"`` it continues on the facet
  with Filippov's convex combination ``f_s = a f_a + (1 - a) f_b``,
  ``a = e.f_b / (e.f_b - e.f_a)``, until ``e.f_a`` turns positive (back into
  a), ``e.f_b`` turns negative (into b) or another row of a or b is reached
  (a corner: the mode is chosen again, or the run stops with a
  `SlidingWarning`); the state is projected back onto the facet at the end
  of every sliding segment.  With ``sliding="stop"`` the run ends.
* A field tangent to a facet at a decision point is decided by a short
  probe integration (higher-order information: the side the trajectory
  curves into), not by the zero first-order rate.
* Mode ``q``'s field on a facet is its one-sided limit from inside region
  ``q``: `simulate_pwa` (and the closed loop of `ApproximateSimulation`)
  evaluate a state-dependent disturbance at the state nudged into the
  region (`one_sided`).  The Filippov weight is in [0, 1] at the start of
  a slide, watched by the exit events at every step, and clipped, never
  extrapolated, inside a step.
* ``max_switches`` bounds the number of switches plus events without a
  switch (zero-length segments, boundary touches), so chattering and Zeno
  behaviour end with a `SwitchingLimitWarning` instead of a hang.  A field
  that chatters *inside* one integrator call (a discontinuity inside a
  region) is detected by the integrator subclass and ends the run with
  status ``"chattering"`` and a `ChatteringWarning`; so does a call that
  exceeds a budget of field evaluations.  An explicit method at its
  stability limit warns (`StiffnessWarning`) to use an implicit one.
* Tolerances are read at call time from `ctrl_pwa.defaults`
  (``hybrid.*``, ``polyhedron.contains_rtol``); a gap narrower than the
  ``polyhedron.interior_rtol`` test of `PWASystem.check` is bridged.
* A crossing after which no region contains the state, or only the region
  being left, leaves the domain: `OutsideDomainError`, or with
  ``outside="stop"`` the run ends there and keeps its data.

Output samples
--------------
With a float ``T`` the output holds the integrator's natural steps.  With an
array ``T`` it holds exactly the requested times plus the switching
instants: each segment is run with ``evaluation_times = [t_start,
requested times inside, t_end]``; scipy stops at the terminal event but then
does not return the event point, so it is recovered from the solver's
interpolant of the last step (same ``brentq`` root finding as scipy), for
``lean=True`` and ``lean=False`` alike (a second short call with
``evaluation_times=None`` from the last returned sample is the fallback
when no solver step is at hand).  Every switching instant appears twice,
before (old mode) and after (new mode) the switch.

Speed
-----
By default (``lean=True``) the segment system's own right-hand side is
handed to the integrator through a thin `scipy.integrate.OdeSolver`
subclass passed as ``method``, so python-control's input interpolation
(empty here: the segment systems have no inputs) is not evaluated at every
right-hand-side call; `control.input_output_response` still runs the
segment, builds the response and evaluates the outputs.  ``lean=False``
uses python-control's own wrapper (integrated by the same subclass, which
also runs the chattering watch); both integrate the same function.
"""

import math
import os
import sys
import time as _time
import warnings
from dataclasses import dataclass, field as _dc_field

import numpy as np
import control as ct
from scipy.integrate import (BDF, DOP853, LSODA, RK23, RK45, OdeSolver,
                             Radau, solve_ivp)
from scipy.optimize import brentq

from .config import get_default
from .errors import (ChatteringWarning, DimensionError, ModelError,
                     OutsideDomainError, SimulationError, SlidingWarning,
                     StiffnessWarning, SwitchingLimitWarning, real_array)
from .polyhedron import Polyhedron
from .signals import as_signal

__all__ = ["Switch", "HybridTrajectory", "HybridResponse",
           "simulate_hybrid", "simulate_pwa", "one_sided"]


_SCIPY_METHODS = {"RK23": RK23, "RK45": RK45, "DOP853": DOP853,
                  "Radau": Radau, "BDF": BDF, "LSODA": LSODA}
_RK_METHODS = (RK23, RK45, DOP853)     # explicit Runge-Kutta with FSAL f

#: At most this many Newton corrections per located crossing.
_MAX_REFINE = 8

#: The grazing check subdivides a suspect step into this many sub-steps,
#: recursively, until a sub-step is shorter than ``event_tol``.
_GRAZING_SPLIT = 16

#: Chattering inside one integrator call, judged on windows of
#: _CHATTER_WINDOW accepted steps: the field recorded at the steps claims
#: a motion I = sum h (f_k + f_{k-1}) / 2 of length S = sum h (||f_k|| +
#: ||f_{k-1}||) / 2 above the integrator's error tolerance
#: (S > _CHATTER_MOTION * ||atol + rtol |z|||), but the state moved by D
#: with ||D - I|| > _CHATTER_RATIO * S (for a smooth, even a stiff, field
#: D = I up to the trapezoidal and integration errors): the field jumps
#: where the state hovers -- or the mode is stiff (the recorded field is
#: the error amplified by the large eigenvalue).  A suspect window is then
#: decided by a jump test: bisect the segment between the two stage states
#: of the last step whose fields differ most, _JUMP_BISECTIONS times,
#: keeping the half whose fields differ more; a discontinuity keeps at
#: least half of the difference at every halving (more than
#: _JUMP_KEEP of it at the end), a Lipschitz field loses half of it.
_CHATTER_WINDOW = 200
_CHATTER_RATIO = 0.5
_CHATTER_MOTION = 1.0
_JUMP_BISECTIONS = 20
_JUMP_KEEP = 0.25

#: Budget of right-hand-side evaluations of one integrator call; a call
#: that exceeds it stops the run (status ``"chattering"``) whatever the
#: method, so that no simulation can run forever.
_RHS_BUDGET = 1_000_000

#: An explicit Runge-Kutta call in which more than half of the accepted
#: steps of a window of _CHATTER_WINDOW steps have h * L >= _STIFF_HL (L:
#: local Lipschitz estimate ||f_k - f_{k-1}|| / ||z_k - z_{k-1}||: the
#: step size sits at the explicit stability limit, not at the accuracy
#: limit, where h * L << 1) warns that the mode is stiff.
_STIFF_HL = 1.0

#: Tangential contact: the side is decided by probe integrations of
#: length event_tol * _PROBE_GROWTH**k, k = 1.._PROBE_TRIES, until a row's
#: slack changes by more than the rounding noise.
_PROBE_GROWTH = 10.0
_PROBE_TRIES = 12

#: Rounding noise of a row slack E_k z - f_k, in units of eps times
#: |f_k| + ||E_k|| ||z||.
_NOISE_EPS = 64.0

_EPS = float(np.finfo(float).eps)
_TINY = float(np.finfo(float).tiny)

_VALID_OPTIONS = ("mode0", "breakpoints", "event_tol", "max_switches",
                  "sliding", "outside", "method", "rtol", "atol", "max_step",
                  "mode_labels", "lean", "check_grazing")


# ---------------------------------------------------------------------------
# result containers
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Switch:
    """One discrete transition of a hybrid run: the active mode i of paper
    eq. (PWA_concrete) (or pair (i, j)) changes, or a sliding motion starts
    or ends.

    Attributes
    ----------
    time : float
        Switching instant.
    from_mode, to_mode : int
        Mode indices (0-based) before and after.  For ``"sliding_start"``
        ``to_mode`` is the mode across the sliding facet; for
        ``"sliding_end"`` ``from_mode`` is the mode the sliding motion came
        from and ``to_mode`` the mode it leaves into.
    kind : str
        ``"crossing"``, ``"sliding_start"`` or ``"sliding_end"``.
    state : ndarray or None
        The state at the switch.

    Examples
    --------
    >>> from ctrl_pwa.hybrid import Switch
    >>> Switch(1.0, 0, 1, "crossing").kind
    'crossing'
    """

    time: float
    from_mode: int
    to_mode: int
    kind: str
    state: np.ndarray = _dc_field(default=None, compare=False)


@dataclass
class HybridTrajectory:
    """Result of `simulate_hybrid` (a run of paper eq. (PWA_concrete) or of
    the joint system eq. (entire_under_In)).

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times (a switching instant appears twice).
    states : ndarray, shape (nz, N)
    modes : ndarray of int, shape (N,)
        Active mode at each sample; during sliding the mode the trajectory
        came from.
    sliding : ndarray of bool, shape (N,)
        True at samples taken during a sliding motion.
    switches : list of Switch
    sliding_intervals : list of tuple
        ``(t_start, t_end, mode_a, mode_b)``.
    status : str
        ``"completed"``, ``"max_switches"``, ``"outside"``,
        ``"sliding_stop"`` or ``"chattering"`` (the right-hand side
        chatters inside one integrator call, see `ChatteringWarning`).
    message : str
    stats : dict
        ``segments``, ``rhs_evaluations``, ``switches``, ``stalls`` (events
        without a switch: zero-length segments, boundary touches),
        ``refinement_steps`` (corrective Newton integrations),
        ``integrator_calls`` (calls of input_output_response),
        ``sliding_segments``, ``grazing_checks`` (steps re-integrated by the
        grazing check), ``wall_time``.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.hybrid import simulate_hybrid
    >>> tr = simulate_hybrid([lambda t, z: np.array([1.0])],
    ...                      [Polyhedron.universe(1)], 2.0, [0.0])
    >>> tr.status, round(float(tr.states[0, -1]), 9)
    ('completed', 2.0)
    """

    time: np.ndarray
    states: np.ndarray
    modes: np.ndarray
    sliding: np.ndarray
    switches: list = _dc_field(default_factory=list)
    sliding_intervals: list = _dc_field(default_factory=list)
    status: str = "completed"
    message: str = ""
    stats: dict = _dc_field(default_factory=dict)

    @property
    def final_state(self):
        """State at the last sample."""
        return self.states[:, -1].copy()

    @property
    def final_mode(self):
        """Mode at the last sample."""
        return int(self.modes[-1])


class HybridResponse(ct.TimeResponseData):
    """Time response of a PWA system (`simulate_pwa`), a
    `control.TimeResponseData` with the discrete information of the run.

    Simulates paper eq. (PWA_concrete).  ``time``, ``outputs``, ``states``,
    ``inputs`` behave as in python-control; ``outputs`` are ``C_i x`` with
    the active mode ``i`` at each sample.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times.
    outputs, states, inputs : array_like, shape (p, N), (n, N), (m, N)
        The samples, as for `control.TimeResponseData`.
    modes : array_like of int, shape (N,)
        The mode active at each sample (0-based).
    switches : sequence of Switch, optional
        The switching events of the run.
    sliding_intervals : sequence of tuple, optional
        ``(t_start, t_end, ...)`` of every sliding motion.
    sliding : array_like of bool, shape (N,), optional
        Whether the run slides at each sample (default: never).
    status : str, optional
        ``"completed"`` (default) or why the run stopped
        (``"max_switches"``, ``"chattering"``, ``"sliding_stop"``,
        ``"outside"``).
    message : str, optional
        Human-readable account of ``status``.
    stats : dict, optional
        Counters of the engine (segments, integrator calls, ...).
    trajectory : HybridTrajectory, optional
        The engine's raw trajectory.
    **kwargs
        Further keywords of `control.TimeResponseData` (e.g. ``title``,
        ``issiso``, signal labels); an unknown one raises its `TypeError`.

    Attributes
    ----------
    active_modes : ndarray of int, shape (N,)
        The mode active at each sample (``modes`` is a deprecated alias).
    sliding : ndarray of bool, shape (N,)
    switches : list of Switch
    sliding_intervals : list of tuple
    status : str
    message : str
    stats : dict
    trajectory : HybridTrajectory

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa.hybrid import HybridResponse
    >>> r = HybridResponse([0.0, 1.0], np.zeros((1, 2)), np.zeros((1, 2)),
    ...                    np.zeros((1, 2)), modes=np.zeros(2, int))
    >>> isinstance(r, ct.TimeResponseData), r.status
    (True, 'completed')
    """

    def __init__(self, time, outputs, states, inputs, *, modes,
                 switches=(), sliding_intervals=(), sliding=None,
                 status="completed", message="", stats=None,
                 trajectory=None, **kwargs):
        outputs = np.asarray(outputs, dtype=float)
        inputs = np.asarray(inputs, dtype=float)
        if "issiso" not in kwargs:
            kwargs["issiso"] = bool(inputs.shape[0] == 1
                                    and outputs.shape[0] == 1)
        kwargs.setdefault("success", status == "completed")
        super().__init__(time, outputs, states, inputs, message=message,
                         **kwargs)
        self.modes = np.asarray(modes, dtype=int)
        self.sliding = (np.zeros(self._active_modes.shape, dtype=bool)
                        if sliding is None else np.asarray(sliding, bool))
        self.switches = list(switches)
        self.sliding_intervals = list(sliding_intervals)
        self.status = status
        self.stats = dict(stats or {})
        self.trajectory = trajectory

    # -- python-control conventions (docs: "Coming from python-control") --
    @property
    def active_modes(self):
        """Index of the mode active at each sample, shape (N,), 0-based."""
        return self._active_modes

    @property
    def modes(self):
        """Deprecated name of `active_modes` (removed in ctrl_pwa 0.3)."""
        warnings.warn("HybridResponse.modes is deprecated; use "
                      "HybridResponse.active_modes (same array).",
                      DeprecationWarning, stacklevel=2)
        return self._active_modes

    @modes.setter
    def modes(self, value):
        self._active_modes = value

    def to_pandas(self):
        """Table of the run: python-control's columns plus ``mode`` and
        ``sliding`` (`ctrl_pwa.tables.to_pandas`; an extension beyond the
        paper, see the docs page "Coming from python-control").

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> r = cp.PWASystem([m], [cp.Polyhedron.universe(1)]).simulate(
        ...     [0.0, 1.0], [1.0])
        >>> r.to_pandas().columns.tolist()
        ['time', 'u[0]', 'y[0]', 'x[0]', 'mode', 'sliding']
        """
        from .tables import to_pandas
        return to_pandas(self)

    def plot(self, ax=None, **kwargs):
        """Outputs over time with the active mode shaded
        (`ctrl_pwa.plotting.plot_hybrid_response`); a `control.ControlPlot`.
        An extension beyond the paper (which has no plotting), see the
        docs page "Coming from python-control".

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Defaults to the current axes.
        **kwargs
            ``outputs``, ``shade``, ``index_base``, ``legend`` as in
            `~ctrl_pwa.plotting.plot_hybrid_response`; an unknown keyword
            raises `PWATypeError` naming the valid ones.

        Returns
        -------
        control.ControlPlot

        Examples
        --------
        >>> import matplotlib; matplotlib.use("Agg")
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> cplt = sys.simulate(2.0, [-1.0], inputs=1.0).plot()
        >>> isinstance(cplt, ct.ControlPlot)
        True
        """
        from .plotting import plot_hybrid_response
        return plot_hybrid_response(self, ax=ax, **kwargs)


# ---------------------------------------------------------------------------
# integrator plumbing
# ---------------------------------------------------------------------------
_LEAN_CLASSES = {}

#: Accepted steps of one integrator call before the chattering and
#: stiffness watch starts (short segments cost nothing extra).  From then
#: on every window of _CHATTER_WINDOW accepted steps is gated by its
#: rejection rate (field evaluations beyond n_stages per accepted step);
#: only after a window with more than _WATCH_REJECT rejected steps per
#: accepted step (chattering and stiffness make the error control reject
#: often, smooth problems rarely) is each step examined (`_watch`).
_WATCH_AFTER = 100
_WATCH_REJECT = 0.05

#: Gate of the watch for methods without stages at hand (LSODA, Radau,
#: BDF): a window of _CHATTER_WINDOW accepted steps that advanced by less
#: than this fraction of the call's time span (a collapsed step size).
_COLLAPSE_RTOL = 1e-6


class _Runaway(SimulationError):
    """Raised from inside an integrator call that cannot end in bounded
    time: the field chatters (``kind="chattering"``) or the call exceeded
    the rhs budget (``kind="budget"``).  Carries the solver's last accepted
    point.  The engine catches it and stops the run (status
    ``"chattering"``); it is a `SimulationError` so that it could never
    reach a user as an untyped error."""

    def __init__(self, kind, t, y, h, nfev, flips=0):
        super().__init__(kind)
        self.kind, self.t, self.y = kind, float(t), np.array(y, dtype=float)
        self.h, self.nfev, self.flips = float(h), int(nfev), int(flips)


def _lean_method(base):
    """OdeSolver subclass of ``base`` that integrates ``lean_fun`` (the
    segment system's own rhs) instead of python-control's wrapper.

    With ``lean_sink`` (a list) the solver appends itself to it, so that
    the caller can read ``nfev`` afterwards; Runge-Kutta solvers also keep
    ``_rec``, the derivative f(t_k, y_k) at every accepted step (their FSAL
    value, no extra evaluation), used by the grazing check.

    Every call is watched so that it ends in bounded time: more than
    ``_RHS_BUDGET`` evaluations raise `_Runaway` ("budget"); for Runge-Kutta
    solvers, after ``_WATCH_AFTER`` accepted steps, a field that keeps
    reversing its direction between accepted steps (a discontinuity of the
    rhs inside the region that the step size collapses onto) raises
    `_Runaway` ("chattering"), and ``_STIFF_STEPS`` steps in a row at the
    explicit stability limit set ``_stiff`` (the caller warns).
    """
    cls = _LEAN_CLASSES.get(base)
    if cls is None:
        is_rk = issubclass(base, _RK_METHODS)

        def __init__(self, fun, t0, y0, t_bound, lean_fun=None,
                     lean_sink=None, lean_stiff=None, **kw):
            base.__init__(self, fun if lean_fun is None else lean_fun,
                          t0, y0, t_bound, **kw)
            self._rec = [self.f.copy()] if (is_rk and lean_sink is not None) \
                else None
            self._nacc = 0
            self._detail = False
            self._gate = None
            self._span = abs(t_bound - t0)
            self._win = 0
            self._jpair = (0.0,)
            self._yprev = self._tprev = None
            # the integrator's error tolerances (LSODA keeps them inside)
            self._rtol = np.asarray(getattr(self, "rtol", kw.get("rtol")),
                                    dtype=float)
            self._atol = np.asarray(getattr(self, "atol", kw.get("atol")),
                                    dtype=float)
            self._wy = None
            self._wint = 0.0
            self._wabs = 0.0
            self._nstiff = 0
            self._stiff = lean_stiff
            self._fprev = None
            if lean_sink is not None:
                lean_sink.append(self)

        def _watch(self):
            """Chattering / stiffness watch of one accepted step."""
            if is_rk:
                f = self.f
            else:       # one extra evaluation per step, in detail mode only
                f = np.asarray(self.fun(self.t, self.y), dtype=float)
            fp, yp, tp = self._fprev, self._yprev, self._tprev
            self._fprev, self._yprev, self._tprev = (f.copy(), self.y.copy(),
                                                     self.t)
            if fp is None:
                return
            h = self.t - tp
            ddz = self.y - yp
            if self._wy is None:
                self._wy = yp
            self._wint = self._wint + (0.5 * h) * (f + fp)
            self._wabs += 0.5 * abs(h) * (float(np.linalg.norm(f))
                                          + float(np.linalg.norm(fp)))
            self._win += 1
            df = float(np.linalg.norm(f - fp))
            if df > self._jpair[0]:
                self._jpair = (df, yp, self.y.copy(), fp, f.copy())
            dy = float(np.linalg.norm(ddz))
            if dy > 0.0 and abs(h) * df >= _STIFF_HL * dy:
                self._nstiff += 1
            if self._win >= _CHATTER_WINDOW:
                if is_rk and self._stiff is not None and \
                        2 * self._nstiff > self._win:
                    self._stiff(self.t, h, self.nfev)
                    self._stiff = None
                tol = float(np.linalg.norm(self._atol
                                           + self._rtol * np.abs(self.y)))
                miss = float(np.linalg.norm(self.y - self._wy - self._wint))
                if self._wabs > _CHATTER_MOTION * tol and \
                        miss > _CHATTER_RATIO * self._wabs and \
                        self._jump(h):
                    raise _Runaway("chattering", self.t, self.y, h,
                                   self.nfev, self._win)
                self._win, self._wy, self._nstiff = 0, None, 0
                self._wint, self._wabs = 0.0, 0.0
                self._jpair = (0.0,)

        def _jump(self, h):
            """Does the field jump between the two accepted states of the
            window whose fields differ most, or (Runge-Kutta) between the
            stage states of the last step (see _JUMP_BISECTIONS)?"""
            pairs = []
            if len(self._jpair) > 1:
                d0, a, b, fa, fb = self._jpair
                pairs.append((d0, a, b, fa, fb))
            if is_rk:
                ns = self.n_stages
                K = self.K[:ns + 1]
                ys = [self.y_old + h * (self.A[i, :i] @ K[:i])
                      for i in range(ns)] + [self.y]
                d0, i, j = max((float(np.linalg.norm(K[i] - K[j])), i, j)
                               for i in range(ns + 1) for j in range(i))
                pairs.append((d0, ys[i], ys[j], K[i], K[j]))
            t = self.t
            for d0, a, b, fa, fb in pairs:
                # at one time, so that only the state dependence is probed
                fa = np.asarray(self.fun(t, a), dtype=float)
                fb = np.asarray(self.fun(t, b), dtype=float)
                d0 = float(np.linalg.norm(fb - fa))
                if d0 == 0.0:
                    continue
                for _ in range(_JUMP_BISECTIONS):
                    m = 0.5 * (a + b)
                    fm = np.asarray(self.fun(t, m), dtype=float)
                    if np.linalg.norm(fm - fa) >= np.linalg.norm(fb - fm):
                        b, fb = m, fm
                    else:
                        a, fa = m, fm
                if float(np.linalg.norm(fb - fa)) > _JUMP_KEEP * d0:
                    return True
            return False

        def _step_impl(self):
            out = base._step_impl(self)
            if out[0]:
                if self._rec is not None:
                    self._rec.append(self.f.copy())
                self._nacc += 1
                if self._nacc > _WATCH_AFTER:
                    if self._detail:
                        self._watch()
                    elif (self._nacc - _WATCH_AFTER) % _CHATTER_WINDOW == 1:
                        self._detail = self._suspect()
                        self._gate = (self.nfev, self.t)
            if self.nfev > _RHS_BUDGET:
                raise _Runaway("budget", self.t, self.y,
                               self.t - (self.t_old or self.t), self.nfev)
            return out

        def _suspect(self):
            """Gate of the watch, once per window: Runge-Kutta steps are
            rejected often, or (other methods) the window advanced by less
            than _COLLAPSE_RTOL of the call's time span."""
            if self._gate is None:
                return False
            nfev0, t0 = self._gate
            if is_rk:
                return (self.nfev - nfev0) > (1.0 + _WATCH_REJECT) * \
                    self.n_stages * _CHATTER_WINDOW
            return abs(self.t - t0) < _COLLAPSE_RTOL * self._span
        body = {"__init__": __init__, "__doc__": base.__doc__,
                "_step_impl": _step_impl, "_watch": _watch, "_jump": _jump,
                "_suspect": _suspect}
        cls = type("Lean" + base.__name__, (base,), body)
        _LEAN_CLASSES[base] = cls
    return cls


class _SegmentSystem(ct.NonlinearIOSystem):
    """A `control.NonlinearIOSystem` with no inputs whose state derivative
    is ``rhs(t, x)``; ``_rhs``/``_out`` skip python-control's conversions."""

    def __init__(self, rhs, nz, name):
        super().__init__(lambda t, x, u, params: rhs(t, x), None,
                         inputs=0, states=nz, name=name)
        self._direct = rhs

    def _rhs(self, t, x, u):
        return self._direct(t, x)

    def _out(self, t, x, u):
        return x


def _resolve_method(method):
    if isinstance(method, str):
        if method not in _SCIPY_METHODS:
            raise SimulationError(
                f"unknown integration method {method!r}; valid methods are "
                f"{sorted(_SCIPY_METHODS)} or an OdeSolver subclass.")
        return _SCIPY_METHODS[method]
    if isinstance(method, type) and issubclass(method, OdeSolver):
        return method
    raise SimulationError(
        f"method must be one of {sorted(_SCIPY_METHODS)} or an OdeSolver "
        f"subclass, got {method!r}.")


def _warn(warning):
    """Issue ``warning`` at the first caller outside ctrl_pwa."""
    pkg = os.path.dirname(os.path.abspath(__file__))
    level, frame = 1, sys._getframe(1)
    while frame is not None and os.path.dirname(
            os.path.abspath(frame.f_code.co_filename)) == pkg:
        frame = frame.f_back
        level += 1
    warnings.warn(warning, stacklevel=level)


def _label(labels, q):
    return q if labels is None else labels[q]


# ---------------------------------------------------------------------------
# the engine
# ---------------------------------------------------------------------------
class _Engine:
    """State shared by one run of `simulate_hybrid`."""

    def __init__(self, fields, regions, nz, opts):
        self.fields = fields
        self.nq = len(fields)
        self.nz = nz
        self.labels = opts["mode_labels"]
        self.event_tol = opts["event_tol"]
        self.base_method = opts["method"]
        self.ivp_opts = dict(rtol=opts["rtol"], atol=opts["atol"],
                             max_step=opts["max_step"])
        self.lean = opts["lean"]
        self.method_arg = _lean_method(self.base_method)
        # tolerances, read once per run (SPEC: resolved at call time)
        self.contains_rtol = get_default("polyhedron.contains_rtol")
        self.gap_rtol = get_default("polyhedron.interior_rtol")
        self.direction_rtol = get_default("hybrid.direction_rtol")
        self.margin_rtol = get_default("hybrid.event_margin_rtol")
        self.parallel_rtol = get_default("hybrid.parallel_rtol")
        self.nudge_rtol = get_default("hybrid.facet_nudge_rtol")
        self.stiff_warned = False
        self.tf = np.inf          # end of the run (probe horizon)
        # stacked rows of all regions
        Es = [r.E for r in regions]
        fs = [r.f for r in regions]
        self.counts = np.array([E.shape[0] for E in Es], dtype=int)
        self.starts = np.concatenate([[0], np.cumsum(self.counts)])
        self.E = np.vstack(Es) if Es else np.zeros((0, nz))
        self.f = np.concatenate(fs) if fs else np.zeros(0)
        self.owner = np.repeat(np.arange(self.nq), self.counts)
        self.rn = np.linalg.norm(self.E, axis=1)
        self.rn_safe = np.where(self.rn > 0, self.rn, 1.0)
        self.absf = np.maximum(1.0, np.abs(self.f))
        self.rows_of = [np.arange(self.starts[q], self.starts[q + 1])
                        for q in range(self.nq)]
        # mutable state read by every rhs: [time clamp, rhs evaluations]
        self.st = [np.inf, 0]
        self.mode_cache = {}
        self.slide_cache = {}
        self.checked = np.zeros(self.nq, dtype=bool)
        self.bp_set = frozenset()
        self.last_rec = None
        self.last_solver = None
        self.stats = dict(segments=0, rhs_evaluations=0, switches=0,
                          stalls=0, refinement_steps=0, integrator_calls=0,
                          sliding_segments=0, grazing_checks=0)

    # -- geometry ------------------------------------------------------
    def lab(self, q):
        return _label(self.labels, q)

    def field(self, q, t, z):
        out = self.fields[q](t, z)
        if not self.checked[q]:
            arr = np.asarray(out, dtype=float)
            if arr.shape != (self.nz,):
                raise SimulationError(
                    f"field of mode {self.lab(q)} returned shape "
                    f"{arr.shape}, expected ({self.nz},).")
            if not np.all(np.isfinite(arr)):
                raise SimulationError(
                    f"field of mode {self.lab(q)} returned a non-finite "
                    f"value at t={t:.6g}, z={z.tolist()}.")
            self.checked[q] = True
        return np.asarray(out, dtype=float)

    def membership(self, z, bridge=False):
        """(slack, tol scale, per-region containment)

        ``scale`` is the containment tolerance of `Polyhedron.contains`
        (``polyhedron.contains_rtol``), and rows within it of their
        boundary are the active rows.  With ``bridge`` a region also
        contains z when no row is violated by more than the gap tolerance
        of `PWASystem.check` (``polyhedron.interior_rtol * max(1, ||z||)``,
        its Chebyshev-radius test): a gap that check does not report is
        bridged, so that check and simulate apply one tolerance policy."""
        s = self.E @ z - self.f
        zn = float(np.linalg.norm(z))
        scale = self.contains_rtol * np.maximum(self.absf, self.rn * zn)
        lim = scale
        if bridge:
            lim = np.maximum(scale, self.gap_rtol * max(1.0, zn) * self.rn)
        bad = s < -lim
        nbad = np.bincount(self.owner[bad], minlength=self.nq)
        return s, scale, nbad == 0

    def rate(self, q, t, z, s, scale):
        """(min entry rate over active rows, field value, tolerance)."""
        fq = self.field(q, t, z)
        rows = self.rows_of[q]
        tol = self.direction_rtol * float(np.linalg.norm(fq))
        if rows.size == 0:
            return math.inf, fq, tol
        act = rows[np.abs(s[rows]) <= scale[rows]]
        if act.size == 0:
            return math.inf, fq, tol
        r = (self.E[act] @ fq) / self.rn_safe[act]
        return float(r.min()), fq, tol

    def decide(self, t, z, prefer=None):
        """Mode (or sliding pair) to continue with at (t, z).

        Returns ``("m", q)``, ``("s", a, b, row)``, ``("stuck", q)`` (no
        field points in, no sliding; best effort) or ``("outside",)``.
        Where the state would leave every region, a gap narrower than the
        tolerance of `PWASystem.check` is bridged (see `membership`).
        """
        d = self._decide(t, z, prefer, False)
        if d[0] == "outside":
            d = self._decide(t, z, prefer, True)
        return d

    def _decide(self, t, z, prefer, bridge):
        s, scale, inside = self.membership(z, bridge)
        cands = [int(q) for q in np.flatnonzero(inside)]
        if not cands:
            return ("outside",)
        info = {}
        valid = []
        for q in cands:
            r, fq, tol = self.rate(q, t, z, s, scale)
            info[q] = (r, fq, tol)
            if r >= -tol:
                valid.append((r, q, tol))
        if valid:
            rmax = max(v[0] for v in valid)
            order = sorted(valid, key=lambda v: (
                not (v[1] == prefer and v[0] >= rmax - v[2]), -v[0], v[1]))
            fallback = None
            for r, q, tol in order:
                if r > tol:
                    return ("m", q)      # enters through every active row
                # tangent to an active row: the side is decided by
                # higher-order information (a short probe integration)
                side = self.probe(q, t, z, s, scale)
                if side > 0:
                    return ("m", q)
                if side == 0 and fallback is None:
                    fallback = q
            if fallback is not None:
                return ("m", fallback)
            return ("m", order[0][1])
        # no field points into its region: sliding on one facet?
        order = ([prefer] if prefer in info else []) + \
            [q for q in cands if q != prefer]
        for a in order:
            ra, fa, tola = info[a]
            rows = self.rows_of[a]
            act = rows[np.abs(s[rows]) <= scale[rows]]
            if act.size == 0:
                continue
            rates = (self.E[act] @ fa) / self.rn_safe[act]
            out = act[rates < -tola]
            if out.size != 1:
                continue             # leaves through a corner: no sliding
            k = int(out[0])
            n = self.E[k] / self.rn_safe[k]
            sa = float(n @ fa)
            partners = []
            for b in cands:
                if b == a:
                    continue
                rb, fb, tolb = info[b]
                sb = float(n @ fb)
                if sb <= tolb:
                    continue
                brows = self.rows_of[b]
                bact = brows[np.abs(s[brows]) <= scale[brows]]
                score = 0.0
                if bact.size:
                    cos = (self.E[bact] @ n) / self.rn_safe[bact]
                    score = float(-cos.min())
                partners.append((-score, b, sb, fb))
            for _, b, sb, fb in sorted(partners, key=lambda p: p[:2]):
                # the Filippov field must not leave a or b through another
                # active row (that would be sliding on a corner)
                al = sb / (sb - sa)
                fs = fb + al * (fa - fb)
                tols = self.direction_rtol * max(float(np.linalg.norm(fa)),
                                                 float(np.linalg.norm(fb)))
                ok = True
                for r in np.concatenate([self.rows_of[a], self.rows_of[b]]):
                    if r == k or abs(s[r]) > scale[r]:
                        continue
                    er = self.E[r] / self.rn_safe[r]
                    if abs(abs(float(er @ n)) - 1.0) < self.parallel_rtol:
                        continue     # the facet itself
                    if float(er @ fs) < -tols:
                        ok = False
                        break
                if ok:
                    return ("s", a, b, k)
        if cands == [prefer]:
            # only the region being left contains the point and its field
            # points out: the trajectory leaves the domain
            return ("outside",)
        # stuck: best effort, the least outward field
        stuck = max(cands, key=lambda q: (info[q][0], q != prefer, -q))
        return ("stuck", stuck)

    def probe(self, q, t, z, s, scale):
        """Side of a tangential contact: integrate mode q from (t, z) over
        event_tol * _PROBE_GROWTH**k (k = 1, 2, ...) until the slack of an
        active row with zero entry rate changes by more than its noise
        (rounding, and rtol times the motion).  Returns +1 (the trajectory
        stays in the region), -1 (it leaves) or 0 (undecided: tangent up
        to the horizon)."""
        fq = self.field(q, t, z)
        rows = self.rows_of[q]
        act = rows[np.abs(s[rows]) <= scale[rows]]
        tol = self.direction_rtol * float(np.linalg.norm(fq))
        tang = act[np.abs(self.E[act] @ fq) / self.rn_safe[act] <= tol]
        if tang.size == 0:
            return 1
        horizon = self.tf - t
        if not horizon > 0:
            return 0
        Et, ft = self.E[tang], self.f[tang]
        g0 = Et @ z - ft
        rtol = float(np.max(self.ivp_opts["rtol"]))
        for k in range(1, _PROBE_TRIES + 1):
            h = min(self.event_tol * _PROBE_GROWTH ** k, horizon)
            self.stats["refinement_steps"] += 1
            sol = solve_ivp(self.fields[q], (t, t + h), z,
                            method=self.method_arg, lean_sink=[],
                            **self.ivp_opts)
            if not sol.success:
                return 0
            zh = sol.y[:, -1]
            dg = Et @ zh - ft - g0
            noise = (_NOISE_EPS * _EPS * (np.abs(ft) + self.rn[tang] * max(
                float(np.linalg.norm(z)), float(np.linalg.norm(zh))))
                + rtol * self.rn[tang] * float(np.linalg.norm(zh - z)))
            if np.any(dg < -noise):
                return -1
            if np.any(dg > noise):
                return 1
            if h >= horizon:
                break
        return 0

    def outward_rows(self, q, t, z):
        """True when the field of mode q points out of its region at z."""
        s, scale, inside = self.membership(z)
        r, fq, tol = self.rate(q, t, z, s, scale)
        return (not inside[q]) or r < -tol

    def closest_region(self, z):
        s = self.E @ z - self.f
        worst = []
        for q in range(self.nq):
            rows = self.rows_of[q]
            if rows.size == 0:
                worst.append((0.0, -1))
                continue
            g = s[rows] / self.rn_safe[rows]
            j = int(np.argmin(g))
            worst.append((float(g[j]), j))
        q = int(np.argmax([w[0] for w in worst]))
        return q, worst[q]

    # -- segment systems -------------------------------------------------
    def _row_event(self, row, off):
        e = self.E[row].copy()
        c = float(self.f[row])

        def ev(t, z):
            return e @ z - c + off[0]
        ev.terminal = True
        ev.direction = -1
        return ev

    def mode_system(self, q):
        entry = self.mode_cache.get(q)
        if entry is not None:
            return entry
        fq = self.fields[q]
        st = self.st

        def rhs(t, z):
            st[1] += 1
            if t > st[0]:
                t = st[0]
            return fq(t, z)
        sysobj = _SegmentSystem(rhs, self.nz, f"hybrid_mode_{q}")
        sysobj._raw = fq
        rows = self.rows_of[q]
        offs = [[0.0] for _ in rows]
        events = [self._row_event(int(r), o) for r, o in zip(rows, offs)]
        entry = (sysobj, rhs, events, rows, offs)
        self.mode_cache[q] = entry
        return entry

    def slide_system(self, a, b, k):
        key = (a, b, k)
        entry = self.slide_cache.get(key)
        if entry is not None:
            return entry
        fa, fb = self.fields[a], self.fields[b]
        n = self.E[k].copy()
        st = self.st

        def rhs(t, z):
            st[1] += 1
            if t > st[0]:
                t = st[0]
            va = np.asarray(fa(t, z))
            vb = np.asarray(fb(t, z))
            sa = n @ va
            sb = n @ vb
            # Filippov weight; outside [0, 1] the slide is over (the exit
            # events fire) and the weight is clipped, never extrapolated
            den = sb - sa
            al = sb / den if den > 0.0 else (1.0 if sa >= 0.0 else 0.0)
            if al < 0.0:
                al = 0.0
            elif al > 1.0:
                al = 1.0
            return vb + al * (va - vb)
        sysobj = _SegmentSystem(rhs, self.nz, f"hybrid_slide_{a}_{b}")
        sysobj._raw = None

        def ev_a(t, z):      # field of a turns back into a
            return n @ fa(t, z)
        ev_a.terminal, ev_a.direction = True, 1

        def ev_b(t, z):      # field of b turns into b
            return n @ fb(t, z)
        ev_b.terminal, ev_b.direction = True, -1
        # other rows of a and b (not the sliding facet itself)
        nn = n / self.rn_safe[k]
        c = self.f[k] / self.rn_safe[k]
        rows = []
        for r in np.concatenate([self.rows_of[a], self.rows_of[b]]):
            r = int(r)
            if r == k:
                continue
            er = self.E[r] / self.rn_safe[r]
            fr = self.f[r] / self.rn_safe[r]
            cos = float(er @ nn)
            ptol = self.parallel_rtol
            if (abs(abs(cos) - 1.0) < ptol
                    and abs(fr - cos * c) <= ptol * max(1.0, abs(c))):
                continue     # the same hyperplane as the facet
            rows.append(r)
        rows = np.array(rows, dtype=int)
        offs = [[0.0] for _ in rows]
        events = [ev_a, ev_b] + [self._row_event(int(r), o)
                                 for r, o in zip(rows, offs)]
        entry = (sysobj, rhs, events, rows, offs, n, ev_a, ev_b)
        self.slide_cache[key] = entry
        return entry

    def set_offsets(self, rows, offs, z):
        """Shift the row events of a segment starting at z: a row whose
        slack at z is below ``margin`` gets the event ``slack + off`` with
        ``off = margin - slack``, so that the event starts at the small
        positive value ``margin`` (``hybrid.event_margin_rtol`` times the
        row scale,
        far above rounding noise and far below the containment tolerance).
        Otherwise a row that starts at (or rounding-wise just below) zero
        and stays there (a field tangent to the facet) would trigger
        scipy's event detection at once, and one that starts slightly
        negative and decreases would never trigger."""
        if len(rows):
            s = self.E[rows] @ z - self.f[rows]
            margin = self.margin_rtol * np.maximum(
                self.absf[rows], self.rn[rows] * np.linalg.norm(z))
            for o, v, mg in zip(offs, s, margin):
                o[0] = (mg - v) if v < mg else 0.0

    # -- integration ---------------------------------------------------------
    def integrate(self, sysobj, rhs, events, t, z, t1, teval, clamp=None,
                  max_step=None):
        """One call of input_output_response; returns (ts, zs)."""
        tc = t1 if clamp is None else clamp
        self.st[0] = np.nextafter(tc, -np.inf)
        kw = dict(events=events, method=self.method_arg, **self.ivp_opts)
        if max_step is not None:
            kw["max_step"] = min(kw["max_step"], max_step)
        sink = kw["lean_sink"] = []
        if not self.stiff_warned:
            name = sysobj.name

            def stiff(ts, h, nfev):
                if self.stiff_warned:
                    return
                self.stiff_warned = True
                _warn(StiffnessWarning(
                    f"{name}: the step size of {self.base_method.__name__} "
                    f"sits at its stability limit (about {h:.2g} s at "
                    f"t={ts:.6g}, {nfev} field evaluations in this "
                    "segment): the mode looks stiff and an explicit method "
                    "is slow; pass an implicit method, method='Radau' or "
                    "method='LSODA'."))
            kw["lean_stiff"] = stiff
        if self.lean:
            # the raw field needs no time clamp unless the segment ends at a
            # breakpoint; its evaluations are counted by the solver (nfev)
            raw = sysobj._raw
            kw["lean_fun"] = raw if (raw is not None and
                                     tc not in self.bp_set) else rhs
        self.stats["integrator_calls"] += 1
        try:
            resp = ct.input_output_response(
                sysobj, np.array([t, t1]), 0, z, evaluation_times=teval,
                solve_ivp_kwargs=kw)
        except _Runaway as ex:
            if self.lean and kw["lean_fun"] is not rhs:
                self.st[1] += ex.nfev
            raise
        except RuntimeError as exc:
            raise SimulationError(
                f"integration failed on [{t:.6g}, {t1:.6g}] "
                f"({sysobj.name}): {exc}; the step size collapsed: the "
                "field may be discontinuous inside the region (e.g. a "
                "state-dependent disturbance with sign(); put the "
                "discontinuity on a region boundary), or the mode is stiff "
                "(try method='LSODA' or 'Radau'), or try a smaller max_step "
                "or looser rtol/atol.") from exc
        ts, zs = resp.t, resp.x
        self.last_rec = None
        self.last_solver = sink[-1] if sink else None
        if sink:
            solver = sink[-1]
            if self.lean and kw["lean_fun"] is not rhs:
                self.st[1] += solver.nfev
            rec = solver._rec
            if rec is not None and len(rec) >= ts.size - 1 and teval is None:
                # derivative at every natural sample (the last one may be a
                # terminal event point, whose derivative is not recorded)
                self.last_rec = rec
        if not np.all(np.isfinite(zs[:, -1])):
            raise SimulationError(
                f"the state became non-finite near t={ts[-1]:.6g} "
                f"({sysobj.name}); the vector field diverges.")
        return ts, zs

    def find_dip(self, rhs, rows, ts, zs, start=0, rec=None):
        """First sample interval k >= start on which a row of the region may
        go below zero although no event was reported (a crossing and return
        inside one integrator step, or a sample already outside).  Uses the
        cubic Hermite interpolant of g = E z - f with g' = E rhs(t, z)
        (``rec[k]``, the
        derivatives recorded by the solver at the samples, when given).
        Returns k or None."""
        N = ts.size
        if N - start < 2 or not len(rows):
            return None
        idx = np.arange(start, N)
        Er, fr = self.E[rows], self.f[rows]
        G = Er @ zs[:, idx] - fr[:, None]
        F = np.empty((self.nz, idx.size))
        for j, k in enumerate(idx):
            if rec is not None and k < len(rec):
                F[:, j] = rec[k]
            else:
                F[:, j] = rhs(ts[k], zs[:, k])
        h = np.diff(ts[idx])
        D = Er @ F
        g0, g1 = G[:, :-1], G[:, 1:]
        d0, d1 = D[:, :-1] * h, D[:, 1:] * h
        zn = np.linalg.norm(zs[:, idx[:-1]], axis=0)
        tol = self.contains_rtol * np.maximum(self.absf[rows][:, None],
                                              self.rn[rows][:, None] * zn)
        # quick bound: the Hermite cubic differs from the chord by at most
        # max(|d0 - dg|, |d1 - dg|) / 4 (dg = g1 - g0)
        dg = g1 - g0
        low = np.minimum(g0, g1) - 0.25 * np.maximum(np.abs(d0 - dg),
                                                     np.abs(d1 - dg))
        cand = (low < -tol) & (g0 >= -tol)
        if not np.any(cand):
            return None
        a = 2.0 * (g0 - g1) + d0 + d1
        b = 3.0 * (g1 - g0) - 2.0 * d0 - d1
        c = d0
        pmin = np.minimum(g0, g1)
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.maximum(b * b - 3.0 * a * c, 0.0)
            sq = np.sqrt(disc)
            lin = np.abs(a) <= _NOISE_EPS * _EPS * (np.abs(b) + np.abs(c)
                                                    + _TINY)
            roots = [np.where(lin, -c / (2.0 * b), (-b + sq) / (3.0 * a)),
                     np.where(lin, np.nan, (-b - sq) / (3.0 * a))]
            for s in roots:
                ok = (s > 0.0) & (s < 1.0)
                ps = ((a * s + b) * s + c) * s + g0
                pmin = np.where(ok & cand, np.minimum(pmin, ps), pmin)
        bad = np.any((pmin < -tol) & cand, axis=0)
        hits = np.flatnonzero(bad)
        return int(idx[hits[0]]) if hits.size else None

    def event_in_last_step(self, events):
        """Terminal event of the last integrator step, from the solver's
        dense output (used with ``evaluation_times``, where scipy does not
        return the event point).  Same root finding as scipy: the earliest
        root, to 4 eps, of the events that changed sign in the direction
        they watch.  Returns (t, z) or None."""
        solver = self.last_solver
        if solver is None or solver.t_old is None:
            return None
        sol = solver.dense_output()
        ta, tb = float(solver.t_old), float(solver.t)
        za, zb = sol(ta), solver.y
        best = None
        for ev in events:
            ga, gb = ev(ta, za), ev(tb, zb)
            d = ev.direction
            if not ((d <= 0 and ga >= 0 >= gb) or (d >= 0 and ga <= 0 <= gb)):
                continue
            if ga == 0:
                root = ta
            else:
                root = brentq(lambda tt: ev(tt, sol(tt)), ta, tb,
                              xtol=4 * np.finfo(float).eps,
                              rtol=4 * np.finfo(float).eps)
            if best is None or root < best:
                best = root
        if best is None:
            return None
        return float(best), np.asarray(sol(best), dtype=float)

    def step(self, rhs, t, z, tn):
        """Tiny corrective integration from t to tn (either direction)."""
        self.stats["refinement_steps"] += 1
        sol = solve_ivp(rhs, (t, tn), z, method=self.method_arg,
                        lean_sink=[], **self.ivp_opts)
        if not sol.success:
            raise SimulationError(f"event refinement failed near t={t:.6g}: "
                                  f"{sol.message}")
        return sol.y[:, -1]

    def refine(self, rhs, row, t, z, tlo, thi):
        """Newton on g(t) = E_row z(t) - f_row, g' = E_row rhs(t, z)."""
        e = self.E[row]
        c = self.f[row]
        for _ in range(_MAX_REFINE):
            g = float(e @ z - c)
            gd = float(e @ rhs(t, z))
            if not gd < 0.0:
                break
            dt = -g / gd
            if abs(dt) <= self.event_tol:
                break
            tn = min(max(t + dt, tlo), thi)
            if tn == t:
                break
            z = self.step(rhs, t, z, tn)
            t = tn
        return t, z


# ---------------------------------------------------------------------------
# public driver
# ---------------------------------------------------------------------------
def _check_regions(regions, nq):
    """Regions as Polyhedra without repeated rows: a facet given twice
    (e.g. by an intersection of two partitions) is one facet, not a corner,
    for the crossing and sliding logic."""
    out = []
    for q, r in enumerate(regions):
        if isinstance(r, (tuple, list)) and len(r) == 2:
            r = Polyhedron(r[0], r[1])
        if not isinstance(r, Polyhedron):
            raise ModelError(f"region {q} must be a Polyhedron or a tuple "
                             f"(E, f), got {type(r).__name__}.")
        out.append(r.remove_duplicate_rows())
    if len(out) != nq:
        raise DimensionError(f"{nq} fields but {len(out)} regions; give one "
                             "region per mode.")
    return out


def simulate_hybrid(fields, regions, T, x0, *, mode0=None, breakpoints=(),
                    event_tol=None, max_switches=1000,
                    sliding="filippov", outside="raise", method="RK45",
                    rtol=None, atol=None, max_step=np.inf,
                    mode_labels=None, lean=True, check_grazing=True,
                    **unknown):
    """Simulate a switched system z' = f_q(t, z), q active while z in X_q.

    The generic engine behind the concrete system of paper
    eq. (PWA_concrete) and the joint system of eq. (entire_under_In); see
    the module docstring for the event, sliding and sampling semantics.

    Parameters
    ----------
    fields : sequence of callable
        ``fields[q](t, z) -> ndarray (nz,)``.
    regions : sequence of Polyhedron or (E, f)
        ``regions[q] = {z : E z >= f}`` in R^nz (zero columns allowed).
    T : float or array_like
        Final time (start at 0) or increasing output times (start T[0],
        end T[-1]).
    x0 : array_like, shape (nz,)
        Initial state.
    mode0 : int, optional
        Initial mode; default: the containing region chosen by the field.
    breakpoints : array_like, optional
        Times where the fields may jump (piecewise-constant inputs); each
        ends a segment.
    event_tol : float, optional
        Switching instants are located to within this many seconds;
        default ``hybrid.event_tol`` of `ctrl_pwa.defaults`.
    max_switches : int, optional
        Bound on switches plus events without a switch; reaching it stops
        the run (status ``"max_switches"``, `SwitchingLimitWarning`).
    sliding : {"filippov", "stop"}
        At a facet where both fields point into the other region:
        continue along the Filippov sliding motion (default) or stop the
        run (status ``"sliding_stop"``).
    outside : {"raise", "stop"}
        When the trajectory leaves every region: raise
        `OutsideDomainError` (default) or stop the run and keep the data
        (status ``"outside"``).
    method, rtol, atol, max_step
        Passed to `scipy.integrate.solve_ivp`; ``rtol``/``atol`` default
        to ``hybrid.rtol``/``hybrid.atol`` of `ctrl_pwa.defaults`.
    mode_labels : sequence, optional
        Names of the modes used in messages (e.g. pairs (i, j)).
    lean : bool, optional
        Hand the segment rhs to the integrator directly (default) instead of
        through python-control's input interpolation; same result.
    check_grazing : bool, optional
        After each mode segment, look for a region row that dips below zero
        and comes back between two samples (a crossing the integrator
        stepped over, e.g. for polynomial trajectories where steps are
        huge), using the cubic Hermite interpolant of the row with the
        field at the samples; such a step is re-integrated with small steps.
        Free for RK23/RK45/DOP853 with ``lean=True`` (the solver's own
        derivatives are used), one field evaluation per sample otherwise
        (default True).
    **unknown
        Catches misspelt options: any other keyword raises
        `SimulationError` naming it and the valid options (nothing is
        ignored silently).

    Returns
    -------
    HybridTrajectory

    Notes
    -----
    Switching times are located relative to the computed trajectory: the
    event point is scipy's root of the row on the step interpolant, and the
    Newton correction integrates from there.  Sliding exits (sign changes
    of ``e.f_a``, ``e.f_b``) are located by scipy's root finding only, and
    the grazing check is applied to mode segments, not to sliding ones.
    Sliding is handled on one facet at a time; where a Filippov solution
    would need several facets at once (a corner), the run stops with a
    `SlidingWarning` (status ``"sliding_stop"``).

    Raises
    ------
    OutsideDomainError
        ``x0`` lies in no region, or (``outside="raise"``) the trajectory
        leaves every region.
    SimulationError
        Unknown options or option values (complex, NaN, a fractional
        ``max_switches``, a 2-D ``T``, a boolean ``mode0``), a field of the
        wrong shape, integrator failure (the message names the mode and
        the interval).

    Warns
    -----
    SwitchingLimitWarning
        ``max_switches`` reached (status ``"max_switches"``).
    ChatteringWarning
        The right-hand side chatters inside one integrator call, or a call
        exceeded the budget of field evaluations (status
        ``"chattering"``).
    StiffnessWarning
        An explicit method sits at its stability limit.
    SlidingWarning
        A sliding motion reached a corner (status ``"sliding_stop"``).

    Examples
    --------
    Two half planes with constant fields; the switch at x_0 = 1 is found at
    t = 1:

    >>> import numpy as np
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.hybrid import simulate_hybrid
    >>> fields = [lambda t, z: np.array([1.0, 0.0]),
    ...           lambda t, z: np.array([1.0, 1.0])]
    >>> regions = [Polyhedron([[-1, 0]], [-1]), Polyhedron([[1, 0]], [1])]
    >>> tr = simulate_hybrid(fields, regions, 3.0, [0.0, 0.0])
    >>> sw = tr.switches[0]
    >>> round(sw.time, 9), sw.from_mode, sw.to_mode, sw.kind
    (1.0, 0, 1, 'crossing')
    >>> np.round(tr.final_state, 9)
    array([3., 2.])
    """
    wall0 = _time.perf_counter()
    if unknown:
        raise SimulationError(
            f"unknown option(s) {sorted(unknown)}; valid options are "
            f"{', '.join(_VALID_OPTIONS)}.")
    fields = list(fields)
    nq = len(fields)
    if nq == 0:
        raise ModelError("simulate_hybrid needs at least one mode.")
    for q, fq in enumerate(fields):
        if not callable(fq):
            raise ModelError(f"field of mode {q} is not callable.")
    regions = _check_regions(regions, nq)
    nz = regions[0].dim
    for q, r in enumerate(regions):
        if r.dim != nz:
            raise DimensionError(f"region {q} lives in R^{r.dim}, region 0 "
                                 f"in R^{nz}; all regions need one space.")
    if mode_labels is not None:
        mode_labels = list(mode_labels)
        if len(mode_labels) != nq:
            raise DimensionError(f"{len(mode_labels)} mode_labels for {nq} "
                                 "modes.")
    z0 = real_array("x0", x0, error=SimulationError)
    if z0.ndim > 1 and z0.size == nz and 1 in z0.shape:
        z0 = z0.reshape(nz)
    if z0.shape != (nz,):
        raise DimensionError(f"x0 has shape {z0.shape}, expected ({nz},).")
    if not np.all(np.isfinite(z0)):
        raise ModelError(f"x0 = {z0.tolist()} contains NaN or inf.")

    # time grid
    Tarr = real_array("T", T, error=SimulationError)
    if Tarr.ndim > 1:
        raise SimulationError(
            f"T has shape {Tarr.shape}; give a final time or a 1-D array of "
            "output times.")
    if Tarr.ndim == 0:
        t0, tf = 0.0, float(Tarr)
        if not (np.isfinite(tf) and tf > 0):
            raise SimulationError(f"final time T={T!r} must be a positive "
                                  "finite number (or give an array).")
        requested = None
    else:
        Tarr = Tarr.reshape(-1)
        if Tarr.size < 2 or not np.all(np.isfinite(Tarr)) or \
                np.any(np.diff(Tarr) <= 0):
            raise SimulationError(
                "T must be a positive final time or a strictly increasing "
                "array of at least two finite output times.")
        t0, tf = float(Tarr[0]), float(Tarr[-1])
        requested = Tarr

    # options
    if sliding not in ("filippov", "stop"):
        raise SimulationError(f"sliding={sliding!r}; valid: 'filippov', "
                              "'stop'.")
    if outside not in ("raise", "stop"):
        raise SimulationError(f"outside={outside!r}; valid: 'raise', "
                              "'stop'.")
    base = _resolve_method(method)
    event_tol = get_default("hybrid.event_tol", event_tol)
    rtol = get_default("hybrid.rtol", rtol)
    atol = get_default("hybrid.atol", atol)
    for nm, v in (("rtol", rtol), ("atol", atol), ("max_step", max_step),
                  ("event_tol", event_tol)):
        arr = real_array(nm, v, error=SimulationError)
        if arr.size == 0 or not np.all(arr > 0) or np.any(np.isnan(arr)) \
                or (nm != "max_step" and not np.all(np.isfinite(arr))):
            raise SimulationError(f"{nm}={v!r} must be positive (and finite"
                                  f"{', or inf' if nm == 'max_step' else ''}"
                                  ").")
        if nm in ("max_step", "event_tol") and arr.ndim:
            raise SimulationError(f"{nm}={v!r} must be a number.")
    event_tol, max_step = float(event_tol), float(max_step)
    if isinstance(max_switches, (bool, np.bool_)) or not isinstance(
            max_switches, (int, np.integer, float, np.floating)) or \
            not float(max_switches).is_integer() or max_switches < 0:
        raise SimulationError(
            f"max_switches={max_switches!r} must be a whole number >= 0.")
    max_switches = int(max_switches)
    bps = np.unique(real_array("breakpoints", breakpoints,
                               error=SimulationError).reshape(-1))
    if not np.all(np.isfinite(bps)):
        raise SimulationError("breakpoints must be finite times.")
    bps = bps[(bps > t0) & (bps < tf)]

    eng = _Engine(fields, regions, nz, dict(
        mode_labels=mode_labels, event_tol=float(event_tol), method=base,
        rtol=rtol, atol=atol, max_step=max_step, lean=bool(lean)))

    eng.bp_set = frozenset(bps.tolist())
    eng.tf = tf
    run = _Run(eng, nz, requested, max_switches, sliding, outside)
    run.check_grazing = bool(check_grazing)
    run.start(t0, z0, mode0)
    if run.status is None:
        run.loop(tf, bps.tolist())
    return run.finish(wall0)


class _Run:
    """Book-keeping of one `simulate_hybrid` run (samples, switches)."""

    def __init__(self, eng, nz, requested, max_switches, sliding, outside):
        self.eng = eng
        self.nz = nz
        self.requested = requested
        self.max_switches = max_switches
        self.sliding_opt = sliding
        self.outside_opt = outside
        self.chunks = []          # (ts, zs, mode, sliding)
        self.switches = []
        self.intervals = []
        self.status = None
        self.message = ""
        self.cur = None           # ("m", q) or ("s", a, b, row)
        self.last_stuck = None
        self.slide_t0 = None
        self.t = None
        self.z = None

    # -- samples -----------------------------------------------------------
    def emit(self, ts, zs, q, sl):
        if len(ts):
            self.chunks.append((np.asarray(ts, dtype=float),
                                np.asarray(zs, dtype=float).reshape(
                                    self.nz, -1), q, sl))

    def point(self, t, z, q, sl):
        t = float(t)
        if self.chunks:
            ts, zs, q0, sl0 = self.chunks[-1]
            if ts[-1] == t and q0 == q and sl0 == sl:
                # same instant, same mode: replace instead of duplicating
                # (a requested time that coincides with an event)
                if ts.size == 1:
                    self.chunks.pop()
                else:
                    self.chunks[-1] = (ts[:-1], zs[:, :-1], q0, sl0)
        self.chunks.append((np.array([t]),
                            np.array(z, dtype=float).reshape(self.nz, 1),
                            q, sl))

    def last_time(self):
        return self.chunks[-1][0][-1] if self.chunks else None

    def mode(self):
        return self.cur[1]

    def is_sliding(self):
        return self.cur[0] == "s"

    # -- switching -----------------------------------------------------------
    def budget_left(self):
        return (len(self.switches) + self.eng.stats["stalls"]
                < self.max_switches)

    def stop(self, status, t, z, msg=None):
        eng = self.eng
        self.status = status
        if status == "max_switches":
            self.message = (
                f"stopped at t={t:.6g} after {len(self.switches)} switches "
                f"(max_switches={self.max_switches}; "
                f"{eng.stats['stalls']} segments without progress): "
                "chattering or Zeno behaviour; raise max_switches, or check "
                "the partition near the state "
                f"{np.round(z, 6).tolist()}.")
            _warn(SwitchingLimitWarning(self.message))
        elif status == "outside":
            if self.outside_opt == "raise":
                qc, _ = eng.closest_region(z)
                raise OutsideDomainError(
                    f"the trajectory left every region at t={t:.6g} (from "
                    f"mode {eng.lab(self.mode())}), state {z.tolist()}; "
                    f"closest region: mode {eng.lab(qc)}. Extend the "
                    "partition or pass outside='stop'.", state=z.copy(),
                    time=t)
            self.message = (f"the trajectory left every region at "
                            f"t={t:.6g}, state {z.tolist()} "
                            "(outside='stop').")
        else:
            self.message = msg or f"stopped at t={t:.6g}."

    def apply(self, d, t, z):
        """Apply decision d at (t, z).  Returns (running, z)."""
        eng, cur = self.eng, self.cur
        lab = eng.lab
        if d[0] == "outside":
            self.stop("outside", t, z)
            return False, z
        if d[0] in ("m", "stuck"):
            new = ("m", d[1])
            if new == cur:
                return True, z
            if not self.budget_left():
                self.stop("max_switches", t, z)
                return False, z
            self._before(t, z)
            if cur[0] == "m":
                self.switches.append(Switch(t, cur[1], d[1], "crossing",
                                            z.copy()))
            else:
                self.switches.append(Switch(t, cur[1], d[1], "sliding_end",
                                            z.copy()))
                self.intervals.append((self.slide_t0, t, cur[1], cur[2]))
        else:
            a, bb, k = d[1], d[2], d[3]
            new = ("s", a, bb, k)
            if new == cur:
                return True, z
            if self.sliding_opt == "stop":
                self._before(t, z)
                self.stop("sliding_stop", t, z, (
                    f"sliding between modes {lab(a)} and {lab(bb)} began at "
                    f"t={t:.6g}; stopped (sliding='stop')."))
                return False, z
            if not self.budget_left():
                self.stop("max_switches", t, z)
                return False, z
            self._before(t, z)
            if cur is not None and cur[0] == "s":
                self.switches.append(Switch(t, cur[1], a, "sliding_end",
                                            z.copy()))
                self.intervals.append((self.slide_t0, t, cur[1], cur[2]))
                if not self.budget_left():
                    self.stop("max_switches", t, z)
                    return False, z
            z = _project(z, eng.E[k], eng.f[k])
            self.switches.append(Switch(t, a, bb, "sliding_start", z.copy()))
            self.slide_t0 = t
        self.cur = new
        self.point(t, z, self.mode(), self.is_sliding())
        return True, z

    def _before(self, t, z):
        """Make sure the sample just before a switch exists."""
        if self.cur is not None and self.last_time() != t:
            self.point(t, z, self.mode(), self.is_sliding())

    # -- driver ------------------------------------------------------------
    def start(self, t0, z0, mode0):
        eng = self.eng
        lab = eng.lab
        nq = eng.nq
        self.t, self.z = t0, z0.copy()
        self.check_start = False
        if mode0 is not None:
            if isinstance(mode0, (bool, np.bool_)) or not (
                    isinstance(mode0, (int, np.integer)) and 0 <= mode0 < nq):
                raise SimulationError(f"mode0={mode0!r} is not a mode index "
                                      f"in 0..{nq - 1}.")
            mode0 = int(mode0)
            _, _, inside = eng.membership(z0)
            if not inside[mode0]:
                raise OutsideDomainError(
                    f"x0 = {z0.tolist()} is not in the region of mode0="
                    f"{lab(mode0)}; give a mode whose region contains x0 or "
                    "leave mode0=None.", state=z0, time=t0)
            self.cur = ("m", mode0)
            self.check_start = True
            self.point(t0, z0, mode0, False)
            return
        d = eng.decide(t0, z0)
        if d[0] == "outside":
            q, (viol, j) = eng.closest_region(z0)
            raise OutsideDomainError(
                f"x0 = {z0.tolist()} at t={t0:.6g} lies outside every "
                f"region; the closest is the region of mode {lab(q)} "
                f"(row {j} violated by {-viol:.3g}). Move x0 into a region "
                "or extend the partition.", state=z0, time=t0)
        if d[0] in ("m", "stuck"):
            self.cur = ("m", d[1])
            self.point(t0, z0, d[1], False)
            return
        # starts on a sliding facet
        self.cur = ("m", d[1])
        self.point(t0, z0, d[1], False)
        running, self.z = self.apply(d, t0, z0)

    def loop(self, tf, bp_list):
        """Integrate segment after segment up to ``tf``; a segment whose
        integrator call cannot end in bounded time (`_Runaway`) stops the
        run with status ``"chattering"``."""
        try:
            self._loop(tf, bp_list)
        except _Runaway as ex:
            eng = self.eng
            self.t, self.z = ex.t, ex.y
            if self.last_time() is None or ex.t >= self.last_time():
                self.point(ex.t, ex.y, self.mode(), self.is_sliding())
            where = (f"sliding between modes {eng.lab(self.cur[1])} and "
                     f"{eng.lab(self.cur[2])}" if self.is_sliding() else
                     f"mode {eng.lab(self.mode())}")
            if ex.kind == "chattering":
                msg = (f"the right-hand side of {where} chatters at "
                       f"t={ex.t:.6g}, state {np.round(ex.y, 9).tolist()}: "
                       f"over {ex.flips} accepted steps of about "
                       f"{ex.h:.2g} s the state did not move along the "
                       "field, which jumps where the state hovers (a "
                       "discontinuity "
                       "of the field inside the region, e.g. a "
                       "state-dependent disturbance or input with sign()); "
                       "stopped.  Put the discontinuity on a region "
                       "boundary (the run then slides on it, Filippov) or "
                       "smooth it.")
            else:
                msg = (f"one integrator call of {where} used more than "
                       f"{_RHS_BUDGET} field evaluations (stopped at "
                       f"t={ex.t:.6g}, step {ex.h:.2g} s): the step size "
                       "collapsed (chattering of the right-hand side, or a "
                       "stiff mode: try method='Radau' or 'LSODA').")
            _warn(ChatteringWarning(msg))
            self.stop("chattering", ex.t, ex.y, msg)

    def _loop(self, tf, bp_list):
        eng = self.eng
        requested = self.requested
        bp_i = 0
        t, z = self.t, self.z
        while t < tf:
            cur = self.cur
            if self.check_start:
                self.check_start = False
                d = self._start_check(t, z)
                if d is not None:
                    running, z = self.apply(d, t, z)
                    if not running:
                        break
                    cur = self.cur
            while bp_i < len(bp_list) and bp_list[bp_i] <= t:
                bp_i += 1
            t1 = bp_list[bp_i] if bp_i < len(bp_list) else tf
            tstart = t
            if cur[0] == "m":
                sysobj, rhs, events, rows, offs = eng.mode_system(cur[1])
            else:
                (sysobj, rhs, events, rows, offs, n_k, _,
                 _) = eng.slide_system(cur[1], cur[2], cur[3])
                eng.stats["sliding_segments"] += 1
            eng.set_offsets(rows, offs, z)
            eng.stats["segments"] += 1
            q, sl = self.mode(), self.is_sliding()

            # -- integrate ------------------------------------------------
            if requested is None:
                ts, zs = eng.integrate(sysobj, rhs, events, t, z, t1, None)
                if cur[0] == "m" and self.check_grazing:
                    ts, zs = self._grazing(sysobj, rhs, events, rows, offs,
                                           ts, zs, t1)
                self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
                t_end, z_end = float(ts[-1]), zs[:, -1].copy()
                hit = t_end < t1
                keep_end = True
            else:
                i0 = np.searchsorted(requested, t, side="right")
                i1 = np.searchsorted(requested, t1, side="left")
                t1_req = bool(i1 < requested.size and requested[i1] == t1)
                teval = np.concatenate([[t], requested[i0:i1], [t1]])
                ts, zs = eng.integrate(sysobj, rhs, events, t, z, t1, teval)
                found = None
                if cur[0] == "m" and self.check_grazing:
                    ts, zs, found = self._grazing(sysobj, rhs, events, rows,
                                                  offs, ts, zs, t1, keep=True)
                t_end, z_end = float(ts[-1]), zs[:, -1].copy()
                hit = t_end < t1
                keep_end = t1_req
                if found is not None:
                    # a crossing hidden inside one step, found by _grazing
                    self.emit(ts[1:], zs[:, 1:], q, sl)
                    t_end, z_end = found
                elif not hit:
                    self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
                else:
                    # scipy stopped at a terminal event but returned only
                    # the requested samples before it: the event point
                    # comes from the solver's last step (never from the
                    # segment's start sample, which may itself lie on
                    # another facet of the region)
                    ev_pt = eng.event_in_last_step(events)
                    if ev_pt is not None and ev_pt[0] >= t_end:
                        if ev_pt[0] == t_end and ts.size > 1:
                            # the last requested sample is the crossing
                            self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
                        else:
                            self.emit(ts[1:], zs[:, 1:], q, sl)
                        t_end, z_end = ev_pt
                    elif ts.size > 1 and cur[0] == "m" and _on_event(
                            eng, events, rows, t_end, z_end):
                        # the last requested sample is the crossing itself
                        self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
                    else:
                        self.emit(ts[1:], zs[:, 1:], q, sl)
                        # no solver step at hand: a second short
                        # call from the last sample returns the event last
                        eng.set_offsets(rows, offs, z_end)
                        ts2, zs2 = eng.integrate(sysobj, rhs, events, t_end,
                                                 z_end, t1, None)
                        t_end, z_end = float(ts2[-1]), zs2[:, -1].copy()
                        hit = t_end < t1

            if not hit:
                t, z = float(t1), z_end
                if cur[0] == "s":
                    z = _project(z, eng.E[cur[3]], eng.f[cur[3]])
                if keep_end:
                    self.point(t, z, q, sl)
                self.check_start = t < tf
                continue

            # -- an event ended the segment -------------------------------
            if cur[0] == "m":
                g = np.array([ev(t_end, z_end) for ev in events])
                row = int(rows[int(np.argmin(g / eng.rn_safe[rows]))])
                # never step back before output already written
                tlo = max(tstart, self.last_time())
                t_end, z_end = eng.refine(rhs, row, t_end, z_end, tlo, t1)
                self.point(t_end, z_end, q, False)
                t, z = t_end, z_end
                d = eng.decide(t, z, prefer=q)
                if d[0] == "stuck":
                    if self.last_stuck is not None and \
                            t - self.last_stuck <= eng.event_tol:
                        msg = (f"no mode can continue at t={t:.6g}, state "
                               f"{np.round(z, 9).tolist()}: every field "
                               "points out of its region and no sliding on "
                               "a single facet exists (a corner); stopped.")
                        _warn(SlidingWarning(msg))
                        self.stop("sliding_stop", t, z, msg)
                        break
                    self.last_stuck = t
            else:
                a, b, k = cur[1], cur[2], cur[3]
                which, row = _which_slide_event(eng, events, rows, n_k, a, b,
                                                t_end, z_end)
                if which == "row":
                    tlo = max(tstart, self.last_time())
                    t_end, z_end = eng.refine(rhs, row, t_end, z_end, tlo, t1)
                z_end = _project(z_end, eng.E[k], eng.f[k])
                self.point(t_end, z_end, a, True)
                t, z = t_end, z_end
                if which == "a":
                    d = ("m", a)
                elif which == "b":
                    d = ("m", b)
                else:
                    d = eng.decide(t, z, prefer=a)
                    if d[0] == "stuck":
                        msg = (f"sliding between modes {eng.lab(a)} and "
                               f"{eng.lab(b)} reached a corner at t={t:.6g} "
                               "where no mode can continue; stopped.")
                        _warn(SlidingWarning(msg))
                        self.intervals.append((self.slide_t0, t, a, b))
                        self.stop("sliding_stop", t, z, msg)
                        break
            prev = self.cur
            running, z = self.apply(d, t, z)
            if not running:
                break
            if self.cur == prev:
                # an event without a switch (a zero-length segment, or a
                # touch of the boundary after which the same mode goes on):
                # count it against the budget so that nothing loops forever
                eng.stats["stalls"] += 1
                if len(self.switches) + eng.stats["stalls"] > \
                        self.max_switches:
                    self.stop("max_switches", t, z)
                    break
        self.t, self.z = t, z

    def _grazing(self, sysobj, rhs, events, rows, offs, ts, zs, t1,
                 keep=False):
        """Look for crossings that the integrator stepped over (a row that
        dips below zero and comes back inside one step) and re-integrate
        that step with small steps, recursively (`_hidden`).  Returns the
        truncated samples (and, with ``keep``, the crossing (t, z) found,
        samples kept up to the step start)."""
        eng = self.eng
        # natural samples: the last one may be a terminal event (skip the
        # interval ending there); requested samples (keep=True) are all
        # before any event
        n = ts.size - (1 if (not keep and ts[-1] < t1) else 0)
        rec = eng.last_rec
        start = 0
        while True:
            k = eng.find_dip(rhs, rows, ts[:n], zs[:, :n], start, rec)
            if k is None:
                break
            ta, tb = float(ts[k]), float(ts[k + 1])
            hid = self._hidden(sysobj, rhs, events, rows, offs, ta,
                               zs[:, k], tb, t1)
            if hid is not None:               # the hidden crossing
                t2, z2 = hid
                if keep:
                    return ts[:k + 1], zs[:, :k + 1], (float(t2[-1]),
                                                       z2[:, -1].copy())
                return (np.concatenate([ts[:k + 1], t2[1:]]),
                        np.hstack([zs[:, :k + 1], z2[:, 1:]]))
            start = k + 1
        eng.st[0] = np.nextafter(t1, -np.inf)
        if keep:
            return ts, zs, None
        return ts, zs

    def _hidden(self, sysobj, rhs, events, rows, offs, ta, za, tb, t1):
        """Re-integrate the suspect step [ta, tb] with sub-steps of at most
        (tb - ta) / _GRAZING_SPLIT and check the sub-steps again the same
        way, recursively, down to sub-steps of ``event_tol``.  Returns the
        samples (t2, z2) from ta to the hidden crossing (the last sample),
        or None when the row stays in the region."""
        eng = self.eng
        eng.stats["grazing_checks"] += 1
        eng.set_offsets(rows, offs, za)
        hmax = (tb - ta) / _GRAZING_SPLIT
        t2, z2 = eng.integrate(sysobj, rhs, events, ta, za.copy(), tb, None,
                               clamp=t1, max_step=hmax)
        if t2[-1] < tb:
            return t2, z2
        if hmax <= eng.event_tol:
            return None
        rec = eng.last_rec
        start = 0
        while True:
            k = eng.find_dip(rhs, rows, t2, z2, start, rec)
            if k is None:
                return None
            sub = self._hidden(sysobj, rhs, events, rows, offs,
                               float(t2[k]), z2[:, k], float(t2[k + 1]), t1)
            if sub is not None:
                return (np.concatenate([t2[:k + 1], sub[0][1:]]),
                        np.hstack([z2[:, :k + 1], sub[1][:, 1:]]))
            start = k + 1

    def _start_check(self, t, z):
        """At t0 (given mode0) or a breakpoint: does the current dynamics
        still apply?  Returns a decision or None."""
        eng, cur = self.eng, self.cur
        if cur[0] == "m":
            if eng.outward_rows(cur[1], t, z):
                return eng.decide(t, z, prefer=cur[1])
            return None
        a, b, k = cur[1], cur[2], cur[3]
        n = eng.E[k] / eng.rn_safe[k]
        va, vb = eng.field(a, t, z), eng.field(b, t, z)
        if float(n @ va) >= -eng.direction_rtol * np.linalg.norm(va):
            return ("m", a)
        if float(n @ vb) <= eng.direction_rtol * np.linalg.norm(vb):
            return ("m", b)
        return None

    def finish(self, wall0):
        cur = self.cur
        if cur is not None and cur[0] == "s" and (
                not self.intervals or self.intervals[-1][0] != self.slide_t0):
            # a sliding motion still in progress at the end of the run
            self.intervals.append((self.slide_t0, float(self.t), cur[1],
                                   cur[2]))
        if self.status is None:
            self.status = "completed"
            self.message = (f"completed at t={self.t:.6g} with "
                            f"{len(self.switches)} switches.")
        return _finish(self.chunks, self.nz, self.switches, self.intervals,
                       self.status, self.message, self.eng, wall0)


def _project(z, e, c):
    """Project z onto the hyperplane e . z = c."""
    ee = float(e @ e)
    if ee == 0.0:
        return z
    return z - e * ((float(e @ z) - c) / ee)


def _on_event(eng, events, rows, t, z):
    """Whether (t, z) already lies on a row event surface of a mode
    segment."""
    if not len(rows):
        return False
    g = np.array([ev(t, z) for ev in events])
    scale = eng.contains_rtol * np.maximum(
        eng.absf[rows], eng.rn[rows] * np.linalg.norm(z))
    return bool(np.any(g <= scale))


def _which_slide_event(eng, events, rows, n, a, b, t, z):
    """Which exit event of a sliding segment fired: ('a'|'b'|'row', row)."""
    va = eng.fields[a](t, z)
    vb = eng.fields[b](t, z)
    nn = float(np.linalg.norm(n))
    vs = max(float(np.linalg.norm(va)), float(np.linalg.norm(vb)), _TINY)
    cand = [(abs(float(n @ va)) / (nn * vs), "a", -1),
            (abs(float(n @ vb)) / (nn * vs), "b", -1)]
    if len(rows):
        g = np.array([ev(t, z) for ev in events[2:]])
        sc = np.maximum(eng.absf[rows], eng.rn[rows] * np.linalg.norm(z))
        for r, gv, s in zip(rows, g, sc):
            cand.append((abs(float(gv)) / float(s), "row", int(r)))
    best = min(cand, key=lambda c: c[0])
    return best[1], best[2]


def _finish(chunks, nz, switches, intervals, status, message, eng, wall0):
    if chunks:
        time = np.concatenate([c[0] for c in chunks])
        states = np.hstack([c[1] for c in chunks])
        modes = np.concatenate([np.full(c[0].size, c[2], dtype=int)
                                for c in chunks])
        sl = np.concatenate([np.full(c[0].size, c[3], dtype=bool)
                             for c in chunks])
    else:
        time = np.zeros(0)
        states = np.zeros((nz, 0))
        modes = np.zeros(0, dtype=int)
        sl = np.zeros(0, dtype=bool)
    stats = dict(eng.stats)
    stats["rhs_evaluations"] = eng.st[1]
    stats["switches"] = len(switches)
    stats["wall_time"] = _time.perf_counter() - wall0
    return HybridTrajectory(time, states, modes, sl, switches, intervals,
                            status, message, stats)


# ---------------------------------------------------------------------------
# PWA systems
# ---------------------------------------------------------------------------
def one_sided(region, rtol=None):
    """The map x -> x_q under which a state-dependent signal is evaluated
    for the mode of ``region`` (Filippov's one-sided limits).

    A state-dependent disturbance w(t, x) may jump on a facet of the
    partition (e.g. ``sign`` of a boundary distance).  Filippov's solution
    uses, for each mode, the field *as seen from inside its region*: its
    one-sided limit on the facet, and its continuation across it (where the
    integrator's stages overshoot the facet before the crossing is
    located).  So w is evaluated at ``x`` while ``x`` lies in the region by
    more than a tiny distance ``d = rtol * max(1, ||x||)``, and otherwise at
    ``x`` moved (minimum-norm correction) so that every row closer than
    ``d`` to its boundary has slack ``d``.  This is an extension beyond the
    paper (which assumes w(t) only); see the simulation-semantics section
    of docs/decisions.md.

    Parameters
    ----------
    region : Polyhedron
    rtol : float, optional
        Nudge distance relative to max(1, ||x||); default
        ``hybrid.facet_nudge_rtol``.

    Returns
    -------
    callable
        ``inside(x) -> ndarray``; returns ``x`` itself in the interior.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.hybrid import one_sided
    >>> inside = one_sided(Polyhedron([[1.0]], [0.5]))        # x >= 0.5
    >>> w = lambda x: -np.sign(x[0] - 0.5)
    >>> float(w(inside(np.array([0.5])))), float(w(inside(np.array([0.4]))))
    (-1.0, -1.0)
    >>> inside(np.array([2.0]))
    array([2.])
    """
    rtol = get_default("hybrid.facet_nudge_rtol", rtol)
    rn = np.linalg.norm(region.E, axis=1)
    keep = rn > 0
    E = region.E[keep] / rn[keep, None]
    f = region.f[keep] / rn[keep]
    if E.shape[0] == 0:
        return lambda x: x

    def inside(x):
        s = E @ x - f
        d = rtol * max(1.0, float(np.linalg.norm(x)))
        act = s < d
        if not act.any():
            return x
        Ea = E[act]
        if Ea.shape[0] == 1:
            return x + Ea[0] * (d - s[act][0])
        corr = np.linalg.lstsq(Ea, d - s[act], rcond=None)[0]
        return x + corr
    return inside


def _pwa_field(A, B, k, u, w, has_u, has_w, w_state, inside=None):
    """f(t, x) = A x + B u(t) + k + w(t, x) with the constant parts folded
    into k; a state-dependent w is evaluated at ``inside(x)`` (the
    one-sided limit of the mode, see `one_sided`)."""
    if w_state and has_w and inside is not None:
        w_raw = w

        def w(t, x):
            return w_raw(t, inside(x))
    if not has_u and not has_w:
        return lambda t, x: A @ x + k
    if has_u and not has_w:
        return lambda t, x: A @ x + B @ u(t) + k
    if not has_u and has_w:
        if w_state:
            return lambda t, x: A @ x + k + w(t, x)
        return lambda t, x: A @ x + k + w(t)
    if w_state:
        return lambda t, x: A @ x + B @ u(t) + k + w(t, x)
    return lambda t, x: A @ x + B @ u(t) + k + w(t)


def simulate_pwa(sys, T, x0, inputs=None, disturbance=None, *, squeeze=None,
                 **opts):
    """Simulate a PWA system x' = A_i x + B_i u + c_i + w, x in X_i.

    Paper eq. (PWA_concrete), with the lumped affine term split into the
    constant offset c_i and the disturbance w(t) (or w(t, x)).  Uses only
    the public attributes ``As, Bs, Cs, offsets, regions, nstates, ninputs,
    noutputs, name`` of the system (duck typing).

    Parameters
    ----------
    sys : PWASystem
    T : float or array_like
        Final time, or output times (see `simulate_hybrid`).
    x0 : array_like, shape (n,)
    inputs : None, constant, callable f(t) or (timepts, values)
    disturbance : None, constant, callable f(t) or f(t, x), or samples
    squeeze : bool, optional
        Passed to `control.TimeResponseData`.
    **opts
        Options of `simulate_hybrid` (``mode0``, ``event_tol``,
        ``max_switches``, ``sliding``, ``outside``, ``method``, ``rtol``,
        ``atol``, ``max_step``, ``lean``).

    Returns
    -------
    HybridResponse

    Examples
    --------
    A 1-D system with two modes (a duck-typed stand-in for PWASystem):

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.hybrid import simulate_pwa
    >>> sys = SimpleNamespace(
    ...     As=[np.zeros((1, 1))] * 2, Bs=[np.ones((1, 1))] * 2,
    ...     Cs=[np.eye(1), 2 * np.eye(1)], offsets=[np.zeros(1)] * 2,
    ...     regions=[Polyhedron([[-1]], [-1]), Polyhedron([[1]], [1])],
    ...     nstates=1, ninputs=1, noutputs=1, name="demo")
    >>> r = simulate_pwa(sys, 2.0, [0.0], inputs=1.0)
    >>> sw = r.switches[0]
    >>> round(sw.time, 9), int(r.active_modes[-1]), round(float(r.outputs[-1]), 9)
    (1.0, 1, 4.0)
    """
    n, m, p = int(sys.nstates), int(sys.ninputs), int(sys.noutputs)
    name = getattr(sys, "name", None) or "pwa"
    As = [real_array(f"A of mode {q}", A, error=ModelError)
          for q, A in enumerate(sys.As)]
    Bs = [real_array(f"B of mode {q}", B, error=ModelError).reshape(n, m)
          for q, B in enumerate(sys.Bs)]
    Cs = [real_array(f"C of mode {q}", C, error=ModelError).reshape(p, n)
          for q, C in enumerate(sys.Cs)]
    offsets = getattr(sys, "offsets", None)
    if offsets is None:
        offsets = [np.zeros(n)] * len(As)
    cs = [real_array(f"offset of mode {q}", c, error=ModelError).reshape(n)
          for q, c in enumerate(offsets)]
    x0 = real_array("x0", x0, error=SimulationError)
    if x0.ndim > 1 and x0.size == n and 1 in x0.shape:
        x0 = x0.reshape(n)
    if x0.shape != (n,):
        raise DimensionError(
            f"x0 for system '{name}' has shape {x0.shape}, expected ({n},).")
    if not np.all(np.isfinite(x0)):
        raise ModelError(f"x0 = {x0.tolist()} contains NaN or inf; give a "
                         "finite initial state.")
    bad = sorted(set(opts) - set(_VALID_OPTIONS))
    if bad:
        raise SimulationError(
            f"unknown option(s) {bad}; valid options are "
            f"{', '.join(_VALID_OPTIONS)}, squeeze.")
    if "mode_labels" in opts:
        raise SimulationError("mode_labels is set by simulate_pwa.")

    u = as_signal(inputs, m, "inputs")
    w = as_signal(disturbance, n, "disturbance", allow_state=True)
    has_u = m > 0 and not u.is_constant
    has_w = not w.is_constant
    uc = u(0.0) if u.is_constant else np.zeros(m)
    wc = w(0.0) if w.is_constant else np.zeros(n)
    uf, wf = u.evaluator, w.evaluator
    fields = []
    for A, B, c, reg in zip(As, Bs, cs, sys.regions):
        k = c + (B @ uc if m else 0.0) + wc
        inside = (one_sided(_check_regions([reg], 1)[0])
                  if has_w and w.depends_on_state else None)
        fields.append(_pwa_field(A, B, k, uf, wf, has_u, has_w,
                                 w.depends_on_state, inside))
    bps = np.union1d(u.breakpoints, w.breakpoints)
    extra = opts.pop("breakpoints", ())
    bps = np.union1d(bps, real_array("breakpoints", extra,
                                     error=SimulationError).reshape(-1))
    tr = simulate_hybrid(fields, list(sys.regions), T, x0, breakpoints=bps,
                         **opts)

    N = tr.time.size
    y = np.zeros((p, N))
    for q in np.unique(tr.modes):
        sel = tr.modes == q
        y[:, sel] = Cs[q] @ tr.states[:, sel]
    uu = np.zeros((m, N))
    if m:
        for kk in range(N):
            uu[:, kk] = u(tr.time[kk])

    def labels(attr, count):
        lab = getattr(sys, attr, None)
        if lab is not None and len(lab) == count:
            return list(lab)
        return None

    return HybridResponse(
        tr.time, y, tr.states, uu, modes=tr.modes, switches=tr.switches,
        sliding_intervals=tr.sliding_intervals, sliding=tr.sliding,
        status=tr.status, message=tr.message, stats=tr.stats, trajectory=tr,
        output_labels=labels("output_labels", p),
        state_labels=labels("state_labels", n),
        input_labels=labels("input_labels", m),
        title=f"Hybrid response of {name}", sysname=name, squeeze=squeeze)
