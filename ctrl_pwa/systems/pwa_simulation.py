"""Simulation of a PWA system: the adapter from `PWASystem` to the
hybrid engine.

`simulate_pwa` (behind `PWASystem.simulate`) builds, for every mode i of
paper eq. (1), the vector field ``A_i x + B_i u(t) + c_i +
w(t)`` (or ``w(t, x)``, evaluated at the one-sided limit of the mode, see
`ctrl_pwa.simulation.switching.one_sided`), runs the generic switched-system engine
`ctrl_pwa.simulation.hybrid.simulate_hybrid` on the regions X_i, and returns the
outputs ``C_i x`` in a `HybridResponse`.  The engine itself knows nothing
about PWA matrices; this module is the only place where they meet it.
"""

import numpy as np

from ..errors import DimensionError, ModelError, SignalError, SimulationError
from ..simulation.hybrid import SIMULATE_OPTIONS, as_regions, simulate_hybrid
from ..simulation.results import HybridResponse
from ..simulation.signals import HOLDS, Signal, as_signal
from ..simulation.switching import one_sided

__all__ = ["simulate_pwa"]


from ..errors import real_array  # noqa: E402


def _model_array(what, value, elementwise=False):
    """``value`` as a float array: a float64 ndarray that owns its
    C-ordered data as it is (only read here: the same numbers, as
    `real_array`'s copy would hold them, without the per-mode copies and
    checks; with ``elementwise``, for data only added elementwise, any
    float64 ndarray), anything else through `real_array` (the checks and
    message of the library)."""
    if type(value) is np.ndarray and value.dtype == np.float64 and (
            elementwise or (value.base is None
                            and value.flags.c_contiguous)):
        return value
    return real_array(what, value, error=ModelError)


def partition_neighbors(sys):
    """Per mode, the candidate next modes after a crossing: the regions
    that may share any boundary point with its region (corners included:
    ``sys.adjacency.contact_neighbors``, no LP), so that the candidates
    hold every region that can contain a crossing point and the run is
    the one of a full scan; else the facet neighbours (``neighbors(i)``);
    else None (the engine then scans every region after a crossing)."""
    adj = getattr(sys, "adjacency", None)
    contact = getattr(adj, "contact_neighbors", None)
    if callable(contact):
        return [list(contact(q)) for q in range(len(sys.regions))]
    nb = getattr(sys, "neighbors", None)
    if not callable(nb):
        return None
    return [list(nb(q)) for q in range(len(sys.regions))]


def simulation_model(sys):
    """The per-mode data `simulate_pwa` reads: ``(As, Bs, Cs, cs,
    neighbors, regions)``, checked and shaped, `partition_neighbors` and
    the regions as tuples (the engine then checks each only once).

    A system with a ``simulation_cache`` dict (`PWASystem`, whose modes
    and regions are read-only) keeps them there, so only its first
    simulation pays for them (with 1000 modes, 4000 array checks and 1000
    neighbour lists per call); any other (duck-typed) system is read
    afresh on every call.

    Parameters
    ----------
    sys : PWASystem
        Or any object with the attributes `simulate_pwa` reads.

    Returns
    -------
    tuple
        ``(As, Bs, Cs, cs, neighbors, regions)``: lists of (n, n), (n, m),
        (p, n) arrays and (n,) offsets; ``neighbors`` a tuple of tuples of
        mode indices, or None; ``regions`` a tuple.
    """
    cache = getattr(sys, "simulation_cache", None)
    if isinstance(cache, dict) and "model" in cache:
        return cache["model"]
    n, m, p = int(sys.nstates), int(sys.ninputs), int(sys.noutputs)
    As = [_model_array(f"A of mode {q}", A)
          for q, A in enumerate(sys.As)]
    Bs = [_model_array(f"B of mode {q}", B).reshape(n, m)
          for q, B in enumerate(sys.Bs)]
    Cs = [_model_array(f"C of mode {q}", C).reshape(p, n)
          for q, C in enumerate(sys.Cs)]
    offsets = getattr(sys, "offsets", None)
    if offsets is None:
        offsets = [np.zeros(n)] * len(As)
    cs = [_model_array(f"offset of mode {q}", c,
                       elementwise=True).reshape(n)
          for q, c in enumerate(offsets)]
    nbs = partition_neighbors(sys)
    if nbs is not None:
        nbs = tuple(tuple(int(j) for j in nb) for nb in nbs)
    model = (As, Bs, Cs, cs, nbs, tuple(sys.regions))
    if isinstance(cache, dict):
        cache["model"] = model
    return model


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

    Paper eq. (1), with the lumped affine term split into the
    constant offset c_i and the disturbance w(t) (or w(t, x)).  Uses only
    the public attributes ``As, Bs, Cs, offsets, regions, nstates, ninputs,
    noutputs, name`` of the system (duck typing).

    Parameters
    ----------
    sys : PWASystem
        The system (or any object with the attributes above).
    T : float or array_like
        Final time, or output times (see `simulate_hybrid`).
    x0 : array_like, shape (n,)
        Initial state.
    inputs : None, constant, callable f(t) or (timepts, values)
        The input u (`ctrl_pwa.simulation.signals.as_signal`); None is zero.
    disturbance : None, constant, callable f(t) or f(t, x), or samples
        The disturbance w; a state-dependent w(t, x) is evaluated, for
        each mode, at its one-sided limit (`one_sided`).  None is zero.
    squeeze : bool, optional
        Passed to `control.TimeResponseData`.
    **opts
        Options of `simulate_hybrid` (``mode0``, ``breakpoints``,
        ``event_tol``, ``max_switches``, ``sliding``, ``outside``,
        ``method``, ``rtol``, ``atol``, ``max_step``, ``lean``,
        ``check_grazing``, ``neighbors``); any other keyword raises
        `SimulationError`.  Without ``neighbors``, the partition's facet
        adjacency is used when the system exposes one (a method
        ``neighbors(i)``).

    Returns
    -------
    HybridResponse

    Examples
    --------
    A 1-D system with two modes (a duck-typed stand-in for PWASystem):

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.systems.pwa_simulation import simulate_pwa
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
    As, Bs, Cs, cs, nbs, regions = simulation_model(sys)
    x0 = real_array("x0", x0, error=SimulationError)
    if x0.ndim > 1 and x0.size == n and 1 in x0.shape:
        x0 = x0.reshape(n)
    if x0.shape != (n,):
        raise DimensionError(
            f"x0 for system '{name}' has shape {x0.shape}, expected ({n},).")
    if not np.all(np.isfinite(x0)):
        raise ModelError(f"x0 = {x0.tolist()} contains NaN or inf; give a "
                         "finite initial state.")
    if "mode_labels" in opts:
        raise SimulationError(
            "mode_labels is set by simulate_pwa (the regions' indices); "
            "drop it, or call simulate_hybrid to label the modes yourself.")
    valid = [o for o in SIMULATE_OPTIONS if o != "mode_labels"]
    bad = sorted(set(opts) - set(valid))
    if bad:
        raise SimulationError(
            f"unknown option(s) {bad}; valid options are "
            f"{', '.join(valid)}, squeeze.")
    if opts.get("neighbors") is None:
        opts["neighbors"] = nbs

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
        inside = (one_sided(as_regions([reg], 1)[0])
                  if has_w and w.depends_on_state else None)
        fields.append(_pwa_field(A, B, k, uf, wf, has_u, has_w,
                                 w.depends_on_state, inside))
    bps = np.union1d(u.breakpoints, w.breakpoints)
    extra = opts.pop("breakpoints", ())
    bps = np.union1d(bps, real_array("breakpoints", extra,
                                     error=SimulationError).reshape(-1))
    tr = simulate_hybrid(fields, regions, T, x0, breakpoints=bps,
                         **opts)

    N = tr.time.size
    y = np.zeros((p, N))
    # the samples of each mode, in time order (a stable sort instead of
    # one mask per mode: the cost does not grow with modes x samples)
    order = np.argsort(tr.modes, kind="stable")
    sm = tr.modes[order]
    cuts = np.flatnonzero(np.diff(sm)) + 1
    for sel in np.split(order, cuts) if N else ():
        y[:, sel] = Cs[int(tr.modes[sel[0]])] @ tr.states[:, sel]
    uu = np.zeros((m, N))
    if m and u.is_constant:
        uu[:, :] = uc[:, None]            # u(t) is that constant
    elif m:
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


def simulate_arguments(sys, T, x0, inputs, disturbance, *, timepts,
                       initial_state, X0, U, params, input_hold):
    """``(T, x0, inputs, disturbance)`` of `PWASystem.simulate` (which
    documents them) from its arguments and python-control's aliases
    (``timepts``, ``initial_state``/``X0``, ``U``): one value per alias
    group, no params, the input hold applied to sampled inputs and
    disturbances."""
    tname = "T" if timepts is None else "timepts"
    T = _one_of("the time", T=T, timepts=timepts)
    if T is None:
        raise SimulationError(
            "simulate() needs the time: a final time or output times, "
            "as T (positional) or timepts=.")
    x0 = _one_of("the initial state", x0=x0, initial_state=initial_state,
                 X0=X0)
    if x0 is None:
        x0 = np.zeros(sys.nstates)          # python-control's default
    inputs = _one_of("the input", inputs=inputs, U=U)
    if params is not None:
        extra = sorted(set(dict(params)) - set(sys.params))
        if extra:
            raise SimulationError(
                f"params {extra} are not parameters of PWASystem "
                f"'{sys.name}': its dynamics A_i x + B_i u + c_i have "
                "none.  Change the modes or the offsets instead.")
    if input_hold not in HOLDS:
        raise SimulationError(
            f"input_hold must be 'linear' (python-control's "
            f"interpolation) or 'zoh' (piecewise constant), got "
            f"{input_hold!r}.")
    # typed errors (complex, non-numeric) before any float conversion
    tarr = real_array(tname, T, error=SimulationError)
    if isinstance(inputs, (list, np.ndarray)) and tarr.ndim == 1 and \
            tarr.size >= 2:
        arr = real_array("inputs", inputs, error=SignalError)
        N, m = tarr.size, sys.ninputs
        if arr.shape == (m, N) or (m == 1 and arr.shape == (N,)):
            # python-control's layout: u sampled at timepts
            inputs = Signal((tarr, arr.reshape(m, N).T), m, "inputs",
                            hold=input_hold)
    # (times, values) samples: Signal's own default is "linear"
    if _is_samples(inputs) and input_hold != "linear":
        inputs = as_signal(inputs, sys.ninputs, "inputs",
                           hold=input_hold)
    if _is_samples(disturbance) and input_hold != "linear":
        disturbance = as_signal(disturbance, sys.nstates, "disturbance",
                                allow_state=True, hold=input_hold)
    return T, x0, inputs, disturbance


def _one_of(what, **named):
    """The one value given among a name and its aliases (None if none)."""
    given = {k: v for k, v in named.items() if v is not None}
    if len(given) > 1:
        raise SimulationError(
            f"{what} was given as {' and '.join(given)}; these are aliases "
            "(python-control's names), give only one.")
    return next(iter(given.values()), None)


def _is_samples(value):
    """A ``(times, values)`` pair, as `ctrl_pwa.simulation.signals.Signal` reads it."""
    return isinstance(value, tuple) and len(value) == 2 and \
        np.ndim(value[0]) >= 1
