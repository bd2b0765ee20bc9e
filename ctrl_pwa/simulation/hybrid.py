"""Event-based simulation of switched (piecewise) vector fields.

This is the simulation engine behind `PWASystem.simulate` (the concrete
system of paper eq. (1)) and behind the closed-loop simulation
of the joint system (paper eq. (11)).  It knows nothing about
PWA matrices: it integrates a list of vector fields ``fields[q](t, z)``, mode
``q`` being active while ``z`` lies in the polyhedron ``regions[q]``.

How a run proceeds (docs/decisions.md, "Simulation semantics")
--------------------------------------------------------------
* Every *segment* (one mode, or one sliding motion, between two events) is
  integrated as `control.input_output_response` integrates a per-mode
  `control.NonlinearIOSystem` with no inputs (``evaluation_times=None``),
  with one terminal event per region row (``E_k z - f_k`` crossing zero
  downwards; a row that starts on its boundary is shifted by a tiny margin
  so that it neither fires at once nor misses a slow exit); see "Speed"
  below for who runs the solver.
  The crossing is read from the last sample (scipy's event handling puts
  the terminal event point last, located by ``brentq`` on the step
  interpolant to 4 eps), the crossed row is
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
A run over many modes is made of many short segments (a few integrator
steps each), where the fixed cost of a call, not the integration,
dominates.  By default (``lean=True``) the engine drives the segment's
`scipy.integrate.OdeSolver` (a thin subclass that also runs the
chattering watch) itself, `ctrl_pwa.simulation.integrator.SegmentIntegrator.drive`:
solve_ivp's loop for terminal events written out, on the segment's own
right-hand side -- the same solver, steps, event test, ``brentq`` roots
and samples as `control.input_output_response` gives, without its
per-call argument checks, input interpolation (empty here: the segment
systems have no inputs) and `TimeResponseData`, which the engine does not
use (it builds the run's response itself).  ``lean=False`` runs every
segment through `control.input_output_response` and python-control's
right-hand-side wrapper, with the same solver subclass; both give the same
run, to the bit (tested).  ``benchmarks/bench_many_modes.py`` and
``benchmarks/bench_hybrid.py`` measure the cost against a bare
`scipy.integrate.solve_ivp` event loop.

Where the code is
-----------------
``hybrid`` (this module) holds `simulate_hybrid` and the run loop: it
checks the arguments, walks from segment to segment and books samples and
switches.  The result types are in `ctrl_pwa.simulation.results`; the pure
numpy switching logic (membership, entry rates, the decision `Move` /
`Slide` / `Stuck` / `Outside`, sliding geometry, the grazing test) in
`ctrl_pwa.simulation.switching`; everything that touches scipy's or python-control's
internals in `ctrl_pwa.simulation.integrator`.  The PWA adapter `simulate_pwa` lives
next to `PWASystem` in `ctrl_pwa.systems.pwa_simulation` (importable from here
too).
"""

import time as _time

import numpy as np

from ..config import get_default
from ..progress import SIMULATION_BAR_DELAY, bar as progress_bar
from ..errors import (ChatteringWarning, DimensionError, ModelError,
                     OutsideDomainError, SimulationError, SlidingWarning,
                     SwitchingLimitWarning)
from .results import HybridResponse, HybridTrajectory, Switch
from .integrator import (Runaway, SegmentIntegrator, resolve_method,
                         warn_user, RHS_BUDGET)
from ..geometry.polyhedron import Polyhedron
from .switching import (NOISE_EPS, EPS, Move, Outside, Partition, Slide,
                        Stuck, decide, one_sided, vnorm)

__all__ = ["simulate_hybrid"]


from ..errors import real_array  # noqa: E402

# Re-exported: the names that lived here before the split (issue 9) stay
# importable from ctrl_pwa.simulation.hybrid.
_REEXPORTED = (Switch, HybridTrajectory, HybridResponse, one_sided)

#: At most this many Newton corrections per located crossing.
_MAX_REFINE = 8

#: The grazing check subdivides a suspect step into this many sub-steps,
#: recursively, until a sub-step is shorter than ``event_tol``.
_GRAZING_SPLIT = 16

#: Tangential contact: the side is decided by probe integrations of
#: length event_tol * _PROBE_GROWTH**k, k = 1.._PROBE_TRIES, until a row's
#: slack changes by more than the rounding noise.
_PROBE_GROWTH = 10.0
_PROBE_TRIES = 12

#: The keyword options of `simulate_hybrid` (also accepted, and checked,
#: by `ctrl_pwa.systems.pwa_simulation.simulate_pwa`).
SIMULATE_OPTIONS = ("mode0", "breakpoints", "event_tol", "max_switches",
                    "sliding", "outside", "method", "rtol", "atol",
                    "max_step", "mode_labels", "lean", "check_grazing",
                    "neighbors")


def _label(labels, q):
    return q if labels is None else labels[q]


# ---------------------------------------------------------------------------
# the engine
# ---------------------------------------------------------------------------
class _Engine:
    """State shared by one run of `simulate_hybrid`: the fields, the
    partition (`ctrl_pwa.simulation.switching.Partition`), the integrator
    (`ctrl_pwa.simulation.integrator.SegmentIntegrator`) and the cached segment
    systems."""

    def __init__(self, fields, regions, nz, opts):
        self.fields = fields
        self.nq = len(fields)
        self.nz = nz
        self.labels = opts["mode_labels"]
        self.event_tol = opts["event_tol"]
        self.stats = dict(segments=0, rhs_evaluations=0, switches=0,
                          stalls=0, refinement_steps=0, integrator_calls=0,
                          sliding_segments=0, grazing_checks=0)
        self.integ = SegmentIntegrator(opts["method"], opts["rtol"],
                                       opts["atol"], opts["max_step"],
                                       opts["lean"], self.stats)
        # mutable state read by every rhs: [time clamp, rhs evaluations]
        self.st = self.integ.st
        # tolerances, read once per run (resolved at call time, see
        # ctrl_pwa.config)
        self.part = Partition(
            regions, nz, get_default("polyhedron.contains_rtol"),
            get_default("polyhedron.interior_rtol"),
            get_default("hybrid.direction_rtol"),
            get_default("hybrid.parallel_rtol"))
        self.margin_rtol = get_default("hybrid.event_margin_rtol")
        part = self.part
        self.E, self.f = part.E, part.f
        self.rn, self.rn_safe, self.absf = part.rn, part.rn_safe, part.absf
        self.rows_of = part.rows_of
        self.direction_rtol = part.direction_rtol
        self.tf = np.inf          # end of the run (probe horizon)
        self.mode_cache = {}
        self.slide_cache = {}
        self.checked = [False] * self.nq
        # per mode, the candidate subset searched first after a crossing
        # (the mode and its neighbours), or None: scan every region
        self.near = None
        self.neighbors = opts.get("neighbors")
        if self.neighbors is not None:
            self.near = {}        # built on first use (a run visits few)

    # -- fields and decisions -------------------------------------------
    def lab(self, q):
        return _label(self.labels, q)

    def field(self, q, t, z):
        out = self.fields[q](t, z)
        if not self.checked[q]:           # the first value of each mode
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
        """(slack, tol scale, per-region containment); see
        `ctrl_pwa.simulation.switching.Partition.membership`."""
        return self.part.membership(z, bridge)

    def decide(self, t, z, prefer=None):
        """How the run continues at (t, z) (`ctrl_pwa.simulation.switching.decide`).
        With neighbours, the mode being left and its neighbours are
        searched first; every region only if none of them fits."""
        if self.near is not None and prefer is not None:
            near = self.near.get(prefer)
            if near is None:
                near = self.near[prefer] = self.part.subset(
                    [prefer] + list(self.neighbors[prefer]))
            d = decide(self.part, t, z, self.field, self.probe, prefer,
                       near)
            if isinstance(d, (Move, Slide)):
                return d
        return decide(self.part, t, z, self.field, self.probe, prefer)

    def probe(self, q, t, z, s, scale):
        """Side of a tangential contact: integrate mode q from (t, z) over
        event_tol * _PROBE_GROWTH**k (k = 1, 2, ...) until the slack of an
        active row with zero entry rate changes by more than its noise
        (rounding, and rtol times the motion).  Returns +1 (the trajectory
        stays in the region), -1 (it leaves) or 0 (undecided: tangent up
        to the horizon)."""
        fq = self.field(q, t, z)
        act = self.part.active_rows(q, s, scale)
        tol = self.direction_rtol * float(np.linalg.norm(fq))
        tang = act[np.abs(self.E[act] @ fq) / self.rn_safe[act] <= tol]
        if tang.size == 0:
            return 1
        horizon = self.tf - t
        if not horizon > 0:
            return 0
        Et, ft = self.E[tang], self.f[tang]
        g0 = Et @ z - ft
        rtol = float(np.max(self.integ.ivp_opts["rtol"]))
        for k in range(1, _PROBE_TRIES + 1):
            h = min(self.event_tol * _PROBE_GROWTH ** k, horizon)
            zh = self.integ.probe_step(self.fields[q], t, z, h)
            if zh is None:
                return 0
            dg = Et @ zh - ft - g0
            noise = (NOISE_EPS * EPS * (np.abs(ft) + self.rn[tang] * max(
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
        s, scale, inside = self.part.membership(z)
        fq = self.field(q, t, z)
        r, tol = self.part.entry_rate(q, fq, s, scale)
        return (not inside[q]) or r < -tol

    def closest_region(self, z):
        return self.part.closest_region(z)

    # -- segment systems -------------------------------------------------
    def _row_event(self, row):
        return _RowEvent(self.E[row].copy(), float(self.f[row]))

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
        sysobj = self.integ.segment_system(rhs, fq, self.nz,
                                           f"hybrid_mode_{q}")
        rows = self.rows_of[q]
        events = [self._row_event(int(r)) for r in rows]
        entry = (sysobj, rhs, events, rows, events)   # offsets: the events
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
        sysobj = self.integ.segment_system(rhs, None, self.nz,
                                           f"hybrid_slide_{a}_{b}")

        def ev_a(t, z):      # field of a turns back into a
            return n @ fa(t, z)
        ev_a.terminal, ev_a.direction = True, 1

        def ev_b(t, z):      # field of b turns into b
            return n @ fb(t, z)
        ev_b.terminal, ev_b.direction = True, -1
        # other rows of a and b (not the sliding facet itself)
        rows = self.part.slide_exit_rows(a, b, k)
        offs = [self._row_event(int(r)) for r in rows]
        events = [ev_a, ev_b] + offs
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
            Er, fr, rnr, _, absfr = self.part.block(rows)
            s = Er @ z - fr
            margin = self.margin_rtol * np.maximum(absfr, rnr * vnorm(z))
            for o, v, mg in zip(offs, s.tolist(), margin.tolist()):
                o.off = (mg - v) if v < mg else 0.0

    # -- integration ---------------------------------------------------------
    def integrate(self, sysobj, rhs, events, t, z, t1, teval, clamp=None,
                  max_step=None):
        """One segment integration (`SegmentIntegrator.run`); returns
        (ts, zs)."""
        return self.integ.run(sysobj, rhs, events, t, z, t1, teval,
                              clamp=clamp, max_step=max_step)

    def find_dip(self, rhs, rows, ts, zs, start=0, rec=None):
        """First sample interval k >= start on which a row of the region may
        go below zero although no event was reported
        (`ctrl_pwa.simulation.switching.Partition.first_dip`), with the derivatives
        recorded by the solver at the samples (``rec``) where given.
        Returns k or None."""
        N = ts.size
        if N - start < 2 or not len(rows):
            return None
        if rec is not None and N <= len(rec):
            # the solver recorded the field at every sample (C order, as
            # the loop below fills it)
            F = np.array(rec[start:N]).T.copy()
        else:
            idx = np.arange(start, N)
            F = np.empty((self.nz, idx.size))
            for j, k in enumerate(idx):
                if rec is not None and k < len(rec):
                    F[:, j] = rec[k]
                else:
                    F[:, j] = rhs(ts[k], zs[:, k])
        return self.part.first_dip(rows, ts, zs, F, start)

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
            z = self.integ.step(rhs, t, z, tn)
            t = tn
        return t, z


# ---------------------------------------------------------------------------
# public driver
# ---------------------------------------------------------------------------
#: The last tuple of Polyhedra `as_regions` read, and its result (both
#: immutable: the same tuple needs no second pass).
_LAST_REGIONS = [None, None]


def as_regions(regions, nq):
    """Regions as Polyhedra without repeated rows: a facet given twice
    (e.g. by an intersection of two partitions) is one facet, not a corner,
    for the crossing and sliding logic."""
    if regions is _LAST_REGIONS[0] and len(regions) == nq:
        return list(_LAST_REGIONS[1])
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
    if isinstance(regions, tuple) and all(
            isinstance(r, Polyhedron) for r in regions):
        _LAST_REGIONS[:] = [regions, list(out)]
    return out




def simulate_hybrid(fields, regions, T, x0, *, mode0=None, breakpoints=(),
                    event_tol=None, max_switches=1000,
                    sliding="filippov", outside="raise", method="RK45",
                    rtol=None, atol=None, max_step=np.inf,
                    mode_labels=None, lean=True, check_grazing=True,
                    neighbors=None, **unknown):
    """Simulate a switched system z' = f_q(t, z), q active while z in X_q.

    The generic engine behind the concrete system of paper
    eq. (1) and the joint system of paper eq. (11); see
    the module docstring and the simulation-semantics section of
    docs/decisions.md for the event, sliding and sampling semantics.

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
        On a sliding facet, continue with Filippov's convex combination
        (default) or end the run (status ``"sliding_stop"``).
    outside : {"raise", "stop"}
        When the trajectory leaves every region: raise
        `OutsideDomainError` (default) or end the run there (status
        ``"outside"``), keeping its data.
    method : str or OdeSolver subclass, optional
        Integration method, as in `scipy.integrate.solve_ivp` (default
        ``"RK45"``).
    rtol, atol : float or array_like, optional
        Error tolerances of the integrator; default ``hybrid.rtol`` and
        ``hybrid.atol`` of `ctrl_pwa.defaults`.
    max_step : float, optional
        Largest integrator step (default inf).
    mode_labels : sequence, optional
        Names of the modes used in messages (e.g. pairs (i, j)).
    lean : bool, optional
        Drive the segment solver directly (default) instead of calling
        `control.input_output_response` for every segment (whose fixed
        cost dominates short segments); the same run, bit for bit.
    check_grazing : bool, optional
        After each mode segment, look for a region row that dips below zero
        and comes back between two samples (a crossing the integrator
        stepped over, e.g. for polynomial trajectories where steps are
        huge), using the cubic Hermite interpolant of the row with the
        field at the samples; such a step is re-integrated with small steps.
        Free for RK23/RK45/DOP853 with ``lean=True`` (the solver's own
        derivatives are used), one field evaluation per sample otherwise
        (default True).
    neighbors : sequence of sequence of int, optional
        Per mode q, the candidate next modes after a crossing out of
        region q (e.g. the regions that share a facet with it,
        `PWASystem`'s adjacency).  The decision after a crossing looks at
        q and these candidates first and scans every region only if none
        of them can continue, so that the cost per switch does not grow
        with the number of modes.  Default None: scan every region.  The
        run is the same as without it when the lists hold every region
        that can contain a crossing point of region q (its facet
        neighbours, for a partition whose regions meet in facets).
    **unknown
        Not accepted: any other keyword raises `SimulationError` (naming
        the valid options).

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
    >>> from ctrl_pwa.simulation.hybrid import simulate_hybrid
    >>> fields = [lambda t, z: np.array([1.0, 0.0]),
    ...           lambda t, z: np.array([1.0, 1.0])]
    >>> regions = [Polyhedron([[-1, 0]], [-1]), Polyhedron([[1, 0]], [1])]
    >>> tr = simulate_hybrid(fields, regions, 3.0, [0.0, 0.0])
    >>> sw = tr.switches[0]
    >>> round(sw.time, 9), sw.from_mode, sw.to_mode, sw.kind
    (1.0, 0, 1, 'crossing')
    >>> np.round(tr.final_state, 9)
    array([3., 2.])

    The same run with the facet adjacency as the candidates of the
    next-mode search:

    >>> simulate_hybrid(fields, regions, 3.0, [0.0, 0.0],
    ...                 neighbors=[[1], [0]]).switches == tr.switches
    True
    """
    wall0 = _time.perf_counter()
    if unknown:
        raise SimulationError(
            f"unknown option(s) {sorted(unknown)}; valid options are "
            f"{', '.join(SIMULATE_OPTIONS)}.")
    fields = list(fields)
    nq = len(fields)
    if nq == 0:
        raise ModelError("simulate_hybrid needs at least one mode.")
    for q, fq in enumerate(fields):
        if not callable(fq):
            raise ModelError(f"field of mode {q} is not callable.")
    regions = as_regions(regions, nq)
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
    neighbors = _check_neighbors(neighbors, nq)
    z0 = real_array("x0", x0, error=SimulationError)
    if z0.ndim > 1 and z0.size == nz and 1 in z0.shape:
        z0 = z0.reshape(nz)
    if z0.shape != (nz,):
        raise DimensionError(f"x0 has shape {z0.shape}, expected ({nz},).")
    if not np.all(np.isfinite(z0)):
        raise ModelError(f"x0 = {z0.tolist()} contains NaN or inf.")

    t0, tf, requested = _time_grid(T)

    # options
    if sliding not in ("filippov", "stop"):
        raise SimulationError(f"sliding={sliding!r}; valid: 'filippov', "
                              "'stop'.")
    if outside not in ("raise", "stop"):
        raise SimulationError(f"outside={outside!r}; valid: 'raise', "
                              "'stop'.")
    base = resolve_method(method)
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
        rtol=rtol, atol=atol, max_step=max_step, lean=bool(lean),
        neighbors=neighbors))

    eng.integ.bp_set = frozenset(bps.tolist())
    eng.tf = tf
    run = _Run(eng, nz, requested, max_switches, sliding, outside)
    run.check_grazing = bool(check_grazing)
    run.start(t0, z0, mode0)
    if run.status is None:
        run.loop(tf, bps.tolist())
    return run.finish(wall0)



def _time_grid(T):
    """(t0, tf, requested output times or None) of the argument T of
    `simulate_hybrid`."""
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
    return t0, tf, requested


#: The last tuple of tuples `_check_neighbors` accepted, and its result:
#: immutable, so the same object needs no second check (a system's
#: cached `partition_neighbors`, simulated again and again).
_LAST_NEIGHBORS = [None, None]


def _check_neighbors(neighbors, nq):
    """The candidate lists of `simulate_hybrid` as lists of mode indices
    (or None)."""
    if neighbors is None:
        return None
    if neighbors is _LAST_NEIGHBORS[0] and len(neighbors) == nq:
        return list(_LAST_NEIGHBORS[1])
    try:
        lists = [list(nb) for nb in neighbors]
    except TypeError:
        raise SimulationError(
            "neighbors must give, per mode, a sequence of mode indices "
            "(the candidate next modes); got "
            f"{type(neighbors).__name__}.") from None
    if len(lists) != nq:
        raise DimensionError(f"{len(lists)} neighbor lists for {nq} modes; "
                             "give one (possibly empty) list per mode.")
    for q, nb in enumerate(lists):
        for j in nb:
            if isinstance(j, (bool, np.bool_)) or not isinstance(
                    j, (int, np.integer)) or not 0 <= j < nq:
                raise SimulationError(
                    f"neighbors[{q}] (the candidates of mode {q}) contains "
                    f"{j!r}, not a mode index in 0..{nq - 1}.")
    # tuples of ints: the garbage collector stops tracking them
    out = [tuple(int(j) for j in nb) for nb in lists]
    if isinstance(neighbors, tuple) and all(
            type(nb) is tuple for nb in neighbors):
        _LAST_NEIGHBORS[:] = [neighbors, out]
    return out


class _RowEvent:
    """The terminal event of a region row, ``E_k z - f_k + off`` crossing
    zero downwards (``off``: the shift of `_Engine.set_offsets`).
    An object with slots instead of a closure: a run over many modes keeps
    one per row of every region it visits, and closures (a function and a
    cell per variable) keep the garbage collector busier."""

    __slots__ = ("e", "c", "off")
    terminal = True
    direction = -1

    def __init__(self, e, c):
        self.e, self.c, self.off = e, c, 0.0

    def __call__(self, t, z):
        return self.e @ z - self.c + self.off


class _Segment:
    """One segment of a run: the dynamics (`Move` or `Slide`), its segment
    system, events and rows, and the mode / sliding flag of its samples."""

    __slots__ = ("dyn", "sysobj", "rhs", "events", "rows", "offs", "normal",
                 "q", "sl", "tstart")

    def __init__(self, dyn, entry, q, tstart):
        self.dyn = dyn
        self.sysobj, self.rhs, self.events, self.rows, self.offs = entry[:5]
        self.normal = entry[5] if len(entry) > 5 else None
        self.sl = isinstance(dyn, Slide)
        self.q = q
        self.tstart = tstart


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
        self.cur = None           # Move(q) or Slide(a, b, row)
        self.last_stuck = None
        self.slide_t0 = None
        self.t = None
        self.z = None
        self.check_grazing = True
        self.check_start = False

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
        cur = self.cur
        return cur.a if isinstance(cur, Slide) else cur.mode

    def is_sliding(self):
        return isinstance(self.cur, Slide)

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
            warn_user(SwitchingLimitWarning(self.message))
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
        if isinstance(d, Outside):
            self.stop("outside", t, z)
            return False, z
        if isinstance(d, Slide):
            return self._apply_slide(d, t, z)
        cur = self.cur
        new = Move(d.mode)                 # a Move, or Stuck's best effort
        if new == cur:
            return True, z
        if not self.budget_left():
            self.stop("max_switches", t, z)
            return False, z
        self._before(t, z)
        if isinstance(cur, Move):
            self.switches.append(Switch(t, cur.mode, d.mode, "crossing",
                                        z.copy()))
        else:
            self.switches.append(Switch(t, cur.a, d.mode, "sliding_end",
                                        z.copy()))
            self.intervals.append((self.slide_t0, t, cur.a, cur.b))
        self.cur = new
        self.point(t, z, self.mode(), self.is_sliding())
        return True, z

    def _apply_slide(self, d, t, z):
        eng, cur = self.eng, self.cur
        a, bb, k = d.a, d.b, d.facet
        if d == cur:
            return True, z
        if self.sliding_opt == "stop":
            self._before(t, z)
            self.stop("sliding_stop", t, z, (
                f"sliding between modes {eng.lab(a)} and {eng.lab(bb)} "
                f"began at t={t:.6g}; stopped (sliding='stop')."))
            return False, z
        if not self.budget_left():
            self.stop("max_switches", t, z)
            return False, z
        self._before(t, z)
        if isinstance(cur, Slide):
            self.switches.append(Switch(t, cur.a, a, "sliding_end",
                                        z.copy()))
            self.intervals.append((self.slide_t0, t, cur.a, cur.b))
            if not self.budget_left():
                self.stop("max_switches", t, z)
                return False, z
        z = eng.part.project(z, k)
        self.switches.append(Switch(t, a, bb, "sliding_start", z.copy()))
        self.slide_t0 = t
        self.cur = d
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
            self.cur = Move(mode0)
            self.check_start = True
            self.point(t0, z0, mode0, False)
            return
        d = eng.decide(t0, z0)
        if isinstance(d, Outside):
            q, (viol, j) = eng.closest_region(z0)
            raise OutsideDomainError(
                f"x0 = {z0.tolist()} at t={t0:.6g} lies outside every "
                f"region; the closest is the region of mode {lab(q)} "
                f"(row {j} violated by {-viol:.3g}). Move x0 into a region "
                "or extend the partition.", state=z0, time=t0)
        if isinstance(d, (Move, Stuck)):
            self.cur = Move(d.mode)
            self.point(t0, z0, d.mode, False)
            return
        # starts on a sliding facet
        self.cur = Move(d.a)
        self.point(t0, z0, d.a, False)
        running, self.z = self.apply(d, t0, z0)

    def loop(self, tf, bp_list):
        """Integrate segment after segment up to ``tf``; a segment whose
        integrator call cannot end in bounded time (`Runaway`) stops the
        run with status ``"chattering"``."""
        try:
            self._loop(tf, bp_list)
        except Runaway as ex:
            self._runaway(ex)

    def _runaway(self, ex):
        eng = self.eng
        self.t, self.z = ex.t, ex.y
        if self.last_time() is None or ex.t >= self.last_time():
            self.point(ex.t, ex.y, self.mode(), self.is_sliding())
        where = (f"sliding between modes {eng.lab(self.cur.a)} and "
                 f"{eng.lab(self.cur.b)}" if self.is_sliding() else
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
                   f"{RHS_BUDGET} field evaluations (stopped at "
                   f"t={ex.t:.6g}, step {ex.h:.2g} s): the step size "
                   "collapsed (chattering of the right-hand side, or a "
                   "stiff mode: try method='Radau' or 'LSODA').")
        warn_user(ChatteringWarning(msg))
        self.stop("chattering", ex.t, ex.y, msg)

    def _loop(self, tf, bp_list):
        """Segment after segment: (re)check the dynamics at a start or a
        breakpoint, integrate to the next breakpoint or event, and at an
        event locate it, decide and switch."""
        bp_i = 0
        t, z = self.t, self.z
        # a bar of the simulated time, shown where a person watches and
        # only once the run has lasted SIMULATION_BAR_DELAY seconds
        shown = progress_bar(tf - t, "simulate", unit="s",
                             delay=SIMULATION_BAR_DELAY)
        try:
            self._segments(tf, bp_list, bp_i, t, z, shown)
        finally:
            shown.close()

    def _segments(self, tf, bp_list, bp_i, t, z, shown):
        """The loop of `_loop`; ``shown`` is the progress bar."""
        t_shown = t
        while t < tf:
            if t > t_shown:
                shown.update(t - t_shown)
                t_shown = t
            if self.check_start:
                self.check_start = False
                d = self._start_check(t, z)
                if d is not None:
                    running, z = self.apply(d, t, z)
                    if not running:
                        break
            while bp_i < len(bp_list) and bp_list[bp_i] <= t:
                bp_i += 1
            t1 = bp_list[bp_i] if bp_i < len(bp_list) else tf
            seg = self._segment(t, z)
            if self.requested is None:
                hit, t_end, z_end, keep_end = self._integrate_natural(
                    seg, t, z, t1)
            else:
                hit, t_end, z_end, keep_end = self._integrate_requested(
                    seg, t, z, t1)
            if not hit:
                t, z = self._segment_end(seg, t1, z_end, keep_end)
                self.check_start = t < tf
                continue
            # an event ended the segment
            if seg.sl:
                d, t, z = self._after_slide_event(seg, t_end, z_end, t1)
            else:
                d, t, z = self._after_mode_event(seg, t_end, z_end, t1)
            if d is None:
                break
            running, z = self._switch(d, t, z)
            if not running:
                break
        self.t, self.z = t, z

    def _segment(self, t, z):
        """The segment starting at (t, z) with the current dynamics; its
        row events are shifted off the start point (`set_offsets`)."""
        eng, cur = self.eng, self.cur
        if isinstance(cur, Move):
            entry = eng.mode_system(cur.mode)
        else:
            entry = eng.slide_system(cur.a, cur.b, cur.facet)
            eng.stats["sliding_segments"] += 1
        seg = _Segment(cur, entry, self.mode(), t)
        eng.set_offsets(seg.rows, seg.offs, z)
        eng.stats["segments"] += 1
        return seg

    def _integrate_natural(self, seg, t, z, t1):
        """Integrate a segment with the integrator's natural steps; emits
        the inner samples.  Returns (hit, t_end, z_end, keep_end)."""
        eng = self.eng
        ts, zs = eng.integrate(seg.sysobj, seg.rhs, seg.events, t, z, t1,
                               None)
        if not seg.sl and self.check_grazing:
            ts, zs = self._grazing(seg.sysobj, seg.rhs, seg.events, seg.rows,
                                   seg.offs, ts, zs, t1)
        self.emit(ts[1:-1], zs[:, 1:-1], seg.q, seg.sl)
        t_end, z_end = float(ts[-1]), zs[:, -1].copy()
        return t_end < t1, t_end, z_end, True

    def _integrate_requested(self, seg, t, z, t1):
        """Integrate a segment sampled at the requested times inside it;
        emits them, and recovers the event point that scipy does not
        return.  Returns (hit, t_end, z_end, keep_end)."""
        eng, requested, q, sl = self.eng, self.requested, seg.q, seg.sl
        sysobj, rhs, events, rows, offs = (seg.sysobj, seg.rhs, seg.events,
                                           seg.rows, seg.offs)
        i0 = np.searchsorted(requested, t, side="right")
        i1 = np.searchsorted(requested, t1, side="left")
        t1_req = bool(i1 < requested.size and requested[i1] == t1)
        teval = np.concatenate([[t], requested[i0:i1], [t1]])
        ts, zs = eng.integrate(sysobj, rhs, events, t, z, t1, teval)
        found = None
        if not sl and self.check_grazing:
            ts, zs, found = self._grazing(sysobj, rhs, events, rows, offs,
                                          ts, zs, t1, keep=True)
        t_end, z_end = float(ts[-1]), zs[:, -1].copy()
        hit = t_end < t1
        if found is not None:
            # a crossing hidden inside one step, found by _grazing
            self.emit(ts[1:], zs[:, 1:], q, sl)
            t_end, z_end = found
        elif not hit:
            self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
        else:
            # scipy stopped at a terminal event but returned only the
            # requested samples before it: the event point comes from the
            # solver's last step (never from the segment's start sample,
            # which may itself lie on another facet of the region)
            ev_pt = eng.integ.event_in_last_step(events)
            if ev_pt is not None and ev_pt[0] >= t_end:
                if ev_pt[0] == t_end and ts.size > 1:
                    # the last requested sample is the crossing
                    self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
                else:
                    self.emit(ts[1:], zs[:, 1:], q, sl)
                t_end, z_end = ev_pt
            elif ts.size > 1 and not sl and eng.part.on_event(
                    [ev(t_end, z_end) for ev in events], rows, z_end):
                # the last requested sample is the crossing itself
                self.emit(ts[1:-1], zs[:, 1:-1], q, sl)
            else:
                self.emit(ts[1:], zs[:, 1:], q, sl)
                # no solver step at hand: a second short call from the
                # last sample returns the event last
                eng.set_offsets(rows, offs, z_end)
                ts2, zs2 = eng.integrate(sysobj, rhs, events, t_end, z_end,
                                         t1, None)
                t_end, z_end = float(ts2[-1]), zs2[:, -1].copy()
                hit = t_end < t1
        return hit, t_end, z_end, t1_req

    def _segment_end(self, seg, t1, z_end, keep_end):
        """The segment reached t1 (a breakpoint or the end) without an
        event.  Returns (t, z)."""
        t, z = float(t1), z_end
        if seg.sl:
            z = self.eng.part.project(z, seg.dyn.facet)
        if keep_end:
            self.point(t, z, seg.q, seg.sl)
        return t, z

    def _after_mode_event(self, seg, t_end, z_end, t1):
        """A row event ended a mode segment: identify the row, refine the
        crossing time (Newton), decide the next mode.  Returns (decision,
        t, z); decision None when the run stopped (a corner)."""
        eng = self.eng
        rows = seg.rows
        g = np.array([ev(t_end, z_end) for ev in seg.events])
        gn = (g / eng.part.block(rows)[3]).tolist()
        # np.argmin (the first smallest; numpy's answer if a value is NaN)
        k = (min(range(len(gn)), key=gn.__getitem__)
             if all(v == v for v in gn) else int(np.argmin(gn)))
        row = int(rows[k])
        # never step back before output already written
        tlo = max(seg.tstart, self.last_time())
        t, z = eng.refine(seg.rhs, row, t_end, z_end, tlo, t1)
        self.point(t, z, seg.q, False)
        d = eng.decide(t, z, prefer=seg.q)
        if isinstance(d, Stuck):
            if self.last_stuck is not None and \
                    t - self.last_stuck <= eng.event_tol:
                msg = (f"no mode can continue at t={t:.6g}, state "
                       f"{np.round(z, 9).tolist()}: every field "
                       "points out of its region and no sliding on "
                       "a single facet exists (a corner); stopped.")
                warn_user(SlidingWarning(msg))
                self.stop("sliding_stop", t, z, msg)
                return None, t, z
            self.last_stuck = t
        return d, t, z

    def _after_slide_event(self, seg, t_end, z_end, t1):
        """An exit event ended a sliding segment: back into a, into b, or
        another row of a or b reached (refined, then the mode is chosen
        again).  Returns (decision, t, z); decision None when the run
        stopped (a corner)."""
        eng = self.eng
        a, b, k = seg.dyn.a, seg.dyn.b, seg.dyn.facet
        rows = seg.rows
        va = eng.fields[a](t_end, z_end)
        vb = eng.fields[b](t_end, z_end)
        g = ([ev(t_end, z_end) for ev in seg.events[2:]] if len(rows)
             else [])
        which, row = eng.part.slide_exit(seg.normal, va, vb, g, rows, z_end)
        if which == "row":
            tlo = max(seg.tstart, self.last_time())
            t_end, z_end = eng.refine(seg.rhs, row, t_end, z_end, tlo, t1)
        z = eng.part.project(z_end, k)
        t = t_end
        self.point(t, z, a, True)
        if which == "a":
            return Move(a), t, z
        if which == "b":
            return Move(b), t, z
        d = eng.decide(t, z, prefer=a)
        if isinstance(d, Stuck):
            msg = (f"sliding between modes {eng.lab(a)} and "
                   f"{eng.lab(b)} reached a corner at t={t:.6g} "
                   "where no mode can continue; stopped.")
            warn_user(SlidingWarning(msg))
            self.intervals.append((self.slide_t0, t, a, b))
            self.stop("sliding_stop", t, z, msg)
            return None, t, z
        return d, t, z

    def _switch(self, d, t, z):
        """Apply the decision after an event.  An event without a switch
        (a zero-length segment, or a touch of the boundary after which
        the same mode goes on) counts against the budget so that nothing
        loops forever.  Returns (running, z)."""
        prev = self.cur
        running, z = self.apply(d, t, z)
        if running and self.cur == prev:
            stats = self.eng.stats
            stats["stalls"] += 1
            if len(self.switches) + stats["stalls"] > self.max_switches:
                self.stop("max_switches", t, z)
                running = False
        return running, z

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
        rec = eng.integ.last_rec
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
        rec = eng.integ.last_rec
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
        if isinstance(cur, Move):
            if eng.outward_rows(cur.mode, t, z):
                return eng.decide(t, z, prefer=cur.mode)
            return None
        a, b, k = cur.a, cur.b, cur.facet
        n = eng.E[k] / eng.rn_safe[k]
        va, vb = eng.field(a, t, z), eng.field(b, t, z)
        if float(n @ va) >= -eng.direction_rtol * np.linalg.norm(va):
            return Move(a)
        if float(n @ vb) <= eng.direction_rtol * np.linalg.norm(vb):
            return Move(b)
        return None

    def finish(self, wall0):
        """The `HybridTrajectory` of the run."""
        cur = self.cur
        if isinstance(cur, Slide) and (
                not self.intervals or self.intervals[-1][0] != self.slide_t0):
            # a sliding motion still in progress at the end of the run
            self.intervals.append((self.slide_t0, float(self.t), cur.a,
                                   cur.b))
        if self.status is None:
            self.status = "completed"
            self.message = (f"completed at t={self.t:.6g} with "
                            f"{len(self.switches)} switches.")
        return _finish(self.chunks, self.nz, self.switches, self.intervals,
                       self.status, self.message, self.eng, wall0)


def _finish(chunks, nz, switches, intervals, status, message, eng, wall0):
    if chunks:
        time = np.concatenate([c[0] for c in chunks])
        states = np.hstack([c[1] for c in chunks])
        sizes = [c[0].size for c in chunks]
        modes = np.repeat(np.array([c[2] for c in chunks], dtype=int),
                          sizes)
        sl = np.repeat(np.array([c[3] for c in chunks], dtype=bool), sizes)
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
