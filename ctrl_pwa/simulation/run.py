"""The run loop of `~ctrl_pwa.simulation.hybrid.simulate_hybrid`: one run
walks from segment to segment (a mode, or a Filippov sliding motion),
locates each switching instant, decides how the run continues there and
books the samples, the switches and the sliding intervals into a
`HybridTrajectory` (paper eq. (1) and the joint system of paper eq. (11)
are both run through it; the semantics are in the docstring of
`ctrl_pwa.simulation.hybrid` and on docs/decisions.md, "Simulation
semantics").

Internal to `ctrl_pwa.simulation`: `Run` holds the book-keeping and the
named steps of a run, on an `ctrl_pwa.simulation.engine.Engine`.
"""

import time as _time

import numpy as np

from ..progress import SIMULATION_BAR_DELAY, bar as progress_bar
from ..errors import (ChatteringWarning, OutsideDomainError, SimulationError,
                      SlidingWarning, SwitchingLimitWarning)
from .results import HybridTrajectory, Switch
from .integrator import Runaway, warn_user, RHS_BUDGET
from .switching import Move, Outside, Slide, Stuck

__all__ = []

#: The grazing check subdivides a suspect step into this many sub-steps,
#: recursively, until a sub-step is shorter than ``event_tol``.
_GRAZING_SPLIT = 16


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


class Run:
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
