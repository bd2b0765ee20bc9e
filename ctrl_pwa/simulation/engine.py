"""The engine of one `~ctrl_pwa.simulation.hybrid.simulate_hybrid` run:
the fields, the partition, the integrator and the cached segment systems
of each mode and sliding motion (paper eq. (1) and the joint system of
paper eq. (11) are both run through it), the probes that decide tangential
contact, and the Newton refinement of a located crossing.

Internal to `ctrl_pwa.simulation` (the run loop, `ctrl_pwa.simulation.run`,
drives it); the semantics are in the docstring of
`ctrl_pwa.simulation.hybrid` and on docs/decisions.md, "Simulation
semantics".
"""

import numpy as np

from ..config import get_default
from ..errors import SimulationError
from .integrator import SegmentIntegrator
from .switching import (NOISE_EPS, EPS, Move, Partition, Slide, decide,
                        vnorm)

__all__ = []

#: At most this many Newton corrections per located crossing.
_MAX_REFINE = 8

#: Tangential contact: the side is decided by probe integrations of
#: length event_tol * _PROBE_GROWTH**k, k = 1.._PROBE_TRIES, until a row's
#: slack changes by more than the rounding noise.
_PROBE_GROWTH = 10.0
_PROBE_TRIES = 12


def _label(labels, q):
    return q if labels is None else labels[q]


class _RowEvent:
    """The terminal event of a region row, ``E_k z - f_k + off`` crossing
    zero downwards (``off``: the shift of `Engine.set_offsets`).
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


# ---------------------------------------------------------------------------
# the engine
# ---------------------------------------------------------------------------
class Engine:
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
