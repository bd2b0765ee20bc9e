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
``hybrid`` (this module) holds `simulate_hybrid`: it checks the
arguments and starts the run.  The run loop, which walks from segment to
segment and books samples and switches, is `ctrl_pwa.simulation.run`; the
engine it drives (the fields, the partition, the integrator and the cached
segment systems, the probes and the Newton refinement) is
`ctrl_pwa.simulation.engine`.  The result types are in `ctrl_pwa.simulation.results`; the pure
numpy switching logic (membership, entry rates, the decision `Move` /
`Slide` / `Stuck` / `Outside`, sliding geometry, the grazing test) in
`ctrl_pwa.simulation.switching`; everything that touches scipy's or python-control's
internals in `ctrl_pwa.simulation.integrator`.  The PWA adapter `simulate_pwa` lives
next to `PWASystem` in `ctrl_pwa.systems.pwa_simulation` (importable from here
too).
"""

import inspect
import time as _time

import numpy as np

from ..config import get_default
from ..errors import (DimensionError, ModelError, SimulationError,
                      real_array)
from .results import HybridResponse, HybridTrajectory, Switch
from .integrator import resolve_method
from ..geometry.polyhedron import Polyhedron
from .switching import one_sided
from .engine import Engine
from .run import Run

__all__ = ["simulate_hybrid"]

# Re-exported: the names that lived here before the split (issue 9) stay
# importable from ctrl_pwa.simulation.hybrid.
_REEXPORTED = (Switch, HybridTrajectory, HybridResponse, one_sided)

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

    eng = Engine(fields, regions, nz, dict(
        mode_labels=mode_labels, event_tol=float(event_tol), method=base,
        rtol=rtol, atol=atol, max_step=max_step, lean=bool(lean),
        neighbors=neighbors))

    eng.integ.bp_set = frozenset(bps.tolist())
    eng.tf = tf
    run = Run(eng, nz, requested, max_switches, sliding, outside)
    run.check_grazing = bool(check_grazing)
    run.start(t0, z0, mode0)
    if run.status is None:
        run.loop(tf, bps.tolist())
    return run.finish(wall0)



#: The keyword options of `simulate_hybrid` (also accepted, and checked,
#: by `ctrl_pwa.systems.pwa_simulation.simulate_pwa`), read from its
#: signature: its keyword-only parameters are their one home.
SIMULATE_OPTIONS = tuple(
    name for name, par in inspect.signature(simulate_hybrid).parameters.items()
    if par.kind is par.KEYWORD_ONLY)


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


