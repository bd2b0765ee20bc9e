"""Input and disturbance signals for the hybrid simulator.

The plan ubar_2(t) and the disturbance c_i(t) of the paper (the lumped
affine term of paper eq. (1)) enter the right-hand side of every mode.
`as_signal` turns the forms a user may give -- nothing, a constant, a
callable ``f(t)`` (a disturbance also ``f(t, x)``), or samples
``(timepts, values)`` -- into one `Signal` object whose ``__call__`` is
cheap enough for an ODE right-hand side and checks the shape and finiteness
of what it returns.

Samples are interpolated as python-control's `input_output_response`
interpolates its inputs (``hold="linear"``, the default): linearly between
``t_k`` and ``t_{k+1}``, with the same formula, so both give the same
values.  ``hold="zoh"`` holds them piecewise constant instead (zero-order
hold): the value on ``[t_k, t_{k+1})`` is ``values[k]``.  In both cases the
value before ``t_0`` is ``values[0]`` and after the last sample time
``values[-1]`` (python-control extrapolates linearly there).  The sample
times where the value (zoh) or its slope (linear) may jump are the
signal's `Signal.breakpoints`; the hybrid simulator ends an integration
segment at each of them.
"""

import bisect
import inspect

import numpy as np

from ..errors import SignalError, real_array

__all__ = ["Signal", "as_signal", "HOLDS"]

#: Interpolations of sampled signals: python-control's linear
#: interpolation (the default) and the zero-order hold.
HOLDS = ("linear", "zoh")


def _shape_msg(name, got, size):
    return (f"signal '{name}' has shape {got}, expected ({size},)")


class Signal:
    """A vector signal s(t) or s(t, x) of fixed size.

    Used for the plan ubar_2(t) and the disturbance c_i(t) (paper
    eqs. (1) and (4)); `as_signal` is the usual way to
    build one.

    Parameters
    ----------
    value : None, scalar, array_like, callable or tuple
        ``None`` (zeros); a scalar (broadcast to ``size``) or a vector of
        ``size`` entries (constant); a callable ``f(t)`` -- or ``f(t, x)``
        when ``allow_state`` is True and it takes two required positional
        arguments (parameters with defaults do not count);
        or a tuple ``(timepts, values)`` of samples (interpolated as
        ``hold`` says), with ``values`` of shape ``(len(timepts), size)``,
        ``(size, len(timepts))`` or ``(len(timepts),)`` when ``size == 1``.
        When ``len(timepts) == size`` the first layout (one row per time)
        is assumed.  A tuple of two scalars is a constant 2-vector, not
        samples.
    size : int
        Number of entries of the signal.
    name : str
        Name used in error messages (e.g. ``"inputs"``, ``"disturbance"``).
    allow_state : bool, optional
        Accept callables ``f(t, x)`` that depend on the state.
    hold : {"linear", "zoh"}, optional
        Interpolation of samples: linear between sample times, as
        python-control (default), or held piecewise constant.

    Attributes
    ----------
    size : int
    name : str
    kind : str
        One of ``"zero"``, ``"constant"``, ``"callable"``, ``"samples"``.
    breakpoints : ndarray
        Sorted times where the value (zoh: ``timepts[1:]``) or its slope
        (linear: ``timepts``) may jump; a callable's own ``breakpoints``
        attribute if it has one; empty otherwise.
    hold : str
        ``"linear"`` or ``"zoh"`` (meaningful for samples only).
    is_constant : bool
        True for zero and constant signals.
    depends_on_state : bool
        True for callables ``f(t, x)``.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.simulation.signals import Signal
    >>> s = Signal(([0.0, 1.0, 2.0], [[1.0], [2.0], [4.0]]), 1, "u")
    >>> [float(s(t)[0]) for t in (-1.0, 0.5, 1.0, 1.5, 9.0)]
    [1.0, 1.5, 2.0, 3.0, 4.0]
    >>> z = Signal(([0.0, 1.0, 2.0], [[1.0], [2.0], [4.0]]), 1, "u",
    ...            hold="zoh")
    >>> [float(z(t)[0]) for t in (-1.0, 0.5, 1.0, 1.5, 9.0)]
    [1.0, 1.0, 2.0, 2.0, 4.0]
    >>> z.breakpoints, s.breakpoints
    (array([1., 2.]), array([0., 1., 2.]))
    """

    __slots__ = ("size", "name", "kind", "breakpoints", "is_constant",
                 "depends_on_state", "_fn", "_const", "_times", "_rows",
                 "_user", "_shape", "hold")

    def __init__(self, value=None, size=1, name="signal", *,
                 allow_state=False, hold="linear"):
        size = int(size)
        if size < 0:
            raise SignalError(f"signal '{name}' needs size >= 0, got {size}.")
        if hold not in HOLDS:
            raise SignalError(
                f"signal '{name}': hold must be 'linear' (python-control's "
                f"interpolation) or 'zoh' (piecewise constant), got "
                f"{hold!r}.")
        self.hold = hold
        self.size = size
        self.name = str(name)
        self.breakpoints = np.zeros(0)
        self.breakpoints.setflags(write=False)
        self.depends_on_state = False
        self.is_constant = False
        self._const = None
        self._times = None
        self._rows = None
        self._user = None
        self._shape = (size,)

        if value is None:
            self._set_constant(np.zeros(size), "zero")
        elif callable(value):
            self._set_callable(value, allow_state)
            # a callable may declare where it jumps (e.g. a `Plan`'s u~_2)
            bp = getattr(value, "breakpoints", None)
            if bp is not None:
                bp = np.unique(np.asarray(bp, dtype=float).reshape(-1))
                if not np.all(np.isfinite(bp)):
                    raise SignalError(
                        f"signal '{name}': its breakpoints contain NaN or "
                        "inf.")
                bp.setflags(write=False)
                self.breakpoints = bp
        elif isinstance(value, tuple) and len(value) == 2 and \
                np.ndim(value[0]) >= 1:
            self._set_samples(value[0], value[1])
        else:
            self._set_constant(self._as_vector(value), "constant")

    # -- construction helpers ----------------------------------------------
    def _as_vector(self, value):
        try:
            arr = real_array(f"signal '{self.name}'", value,
                             error=SignalError)
        except SignalError as exc:
            raise SignalError(
                f"{exc} Give None, a number, a vector of {self.size} "
                "entries, a callable or (timepts, values).") from None
        if arr.ndim == 0:
            arr = np.full(self.size, float(arr))
        elif arr.size == self.size and arr.ndim <= 2 and \
                (arr.ndim == 1 or 1 in arr.shape):
            arr = arr.reshape(self.size)
        else:
            raise SignalError(_shape_msg(self.name, arr.shape, self.size)
                              + "; give a vector with one entry per "
                              "signal component.")
        self._check_finite(arr, "constant value")
        return arr

    def _check_finite(self, arr, what):
        if not np.all(np.isfinite(arr)):
            raise SignalError(
                f"signal '{self.name}': {what} contains NaN or inf "
                f"({np.asarray(arr).tolist()}); give finite numbers.")

    def _set_constant(self, arr, kind):
        arr = np.array(arr, dtype=float)
        arr.setflags(write=False)
        self._const = arr
        self.kind = kind
        self.is_constant = True
        const = arr

        def fn(t, x=None):
            return const
        self._fn = fn

    def _set_callable(self, func, allow_state):
        npos, nreq, varargs = _arity(func)
        # Parameters with defaults (e.g. ``lambda t, c0=c0: ...``) are
        # bindings, not the state: only two required ones mean f(t, x).
        wants_state = nreq >= 2 or (varargs and nreq <= 1)
        if wants_state and not allow_state:
            if nreq >= 2:
                raise SignalError(
                    f"signal '{self.name}' must be a function of t only, "
                    f"but {func!r} needs {nreq} arguments; "
                    "state-dependent signals f(t, x) are allowed only for "
                    "the disturbance.")
            wants_state = False
        self._user = func
        self.kind = "callable"
        self.depends_on_state = bool(wants_state)
        shape = self._shape
        check = self._check_output

        if wants_state:
            def fn(t, x=None):
                out = func(t, x)
                if out.__class__ is np.ndarray and out.shape == shape:
                    s = sum(out.tolist())
                    if s.__class__ is float and s - s == 0.0:
                        return out
                return check(out, t)
        else:
            def fn(t, x=None):
                out = func(t)
                if out.__class__ is np.ndarray and out.shape == shape:
                    s = sum(out.tolist())
                    if s.__class__ is float and s - s == 0.0:
                        return out
                return check(out, t)
        self._fn = fn

    def _check_output(self, out, t):
        """Slow path of a callable's output: reshape or raise."""
        arr = real_array(f"signal '{self.name}' returned {out!r} at "
                         f"t={t!r}, which", out, error=SignalError)
        if arr.shape != self._shape:
            if (arr.ndim == 0 and self.size == 1) or (
                    arr.size == self.size and arr.ndim == 2
                    and 1 in arr.shape):
                arr = arr.reshape(self.size)
            else:
                raise SignalError(
                    _shape_msg(self.name, arr.shape, self.size)
                    + f" (value returned at t={float(t):.6g}); make the "
                    f"function return {self.size} entries.")
        if not np.all(np.isfinite(arr)):
            raise SignalError(
                f"signal '{self.name}' returned a non-finite value "
                f"{arr.tolist()} at t={float(t):.6g}; return finite numbers.")
        return arr

    def _set_samples(self, timepts, values):
        name, size = self.name, self.size
        tp = real_array(f"signal '{name}': timepts", timepts,
                        error=SignalError).reshape(-1)
        vals = real_array(f"signal '{name}': sample values", values,
                          error=SignalError)
        npts = tp.shape[0]
        if npts == 0:
            raise SignalError(f"signal '{name}': timepts is empty; give at "
                              "least one sample time.")
        if not np.all(np.isfinite(tp)):
            raise SignalError(f"signal '{name}': timepts contains NaN or "
                              "inf; give finite times.")
        if npts > 1 and np.any(np.diff(tp) <= 0):
            raise SignalError(f"signal '{name}': timepts must be strictly "
                              "increasing.")
        if vals.shape == (npts, size):
            pass
        elif vals.shape == (size, npts):
            vals = vals.T
        elif vals.ndim == 1 and size == 1 and vals.shape[0] == npts:
            vals = vals.reshape(npts, 1)
        else:
            raise SignalError(
                f"signal '{name}': sample values have shape {vals.shape}, "
                f"expected ({npts}, {size}) or ({size}, {npts}) for "
                f"{npts} sample times.")
        self._check_finite(vals, "sample values")
        if npts == 1:
            self._set_constant(vals[0], "constant")
            return
        vals = np.ascontiguousarray(vals)
        vals.setflags(write=False)
        self.kind = "samples"
        self._times = tp
        self._rows = vals
        # zoh: the value jumps at t_1..t_N; linear: the slope changes at
        # every sample time (t_0 too, where holding values[0] ends)
        bp = (tp[1:] if self.hold == "zoh" else tp).copy()
        bp.setflags(write=False)
        self.breakpoints = bp
        times = tp.tolist()
        rows = list(vals)       # read-only row views
        last = len(rows) - 1
        bisect_right = bisect.bisect_right

        if self.hold == "zoh":
            def fn(t, x=None):
                k = bisect_right(times, t) - 1
                if k < 0:
                    k = 0
                elif k > last:
                    k = last
                return rows[k]
        else:
            def fn(t, x=None):
                # python-control's formula (input_output_response's ufun):
                # u_k (1 - a) + u_{k+1} a with a = (t - t_k) / (t_{k+1} - t_k)
                k = bisect_right(times, t) - 1
                if k < 0:
                    return rows[0]
                if k >= last:
                    return rows[last]
                a = (t - times[k]) / (times[k + 1] - times[k])
                return rows[k] * (1.0 - a) + rows[k + 1] * a
        self._fn = fn

    # -- evaluation --------------------------------------------------------
    def __call__(self, t, x=None):
        """Value of the signal at time ``t`` (and state ``x``), shape
        ``(size,)``.

        Raises
        ------
        SignalError
            When a callable returns the wrong shape or a non-finite value.
        """
        return self._fn(t, x)

    @property
    def evaluator(self):
        """The bare function ``fn(t, x=None)`` behind ``__call__`` (one
        Python call less in a right-hand side)."""
        return self._fn

    @property
    def samples(self):
        """``(timepts, values)`` with values of shape (N, size) for sampled
        signals, else None."""
        if self.kind != "samples":
            return None
        return self._times.copy(), np.array(self._rows)

    def sup_norm(self, times, states=None):
        """Largest Euclidean norm of the signal over sample times.

        This is the sup norm ``||s||_inf = sup_t ||s(t)||_2`` of the paper's
        bounds (D8 in docs/decisions.md, used in eq. (precision)), estimated from samples.
        For samples the exact value over ``[min(times), max(times)]`` is
        returned: every held value inside that interval (zoh), or every
        sample inside it and the interpolated values at its ends (linear;
        the norm of a piecewise-linear signal is largest at a kink).

        Parameters
        ----------
        times : array_like, shape (N,)
            Times at which to evaluate.
        states : array_like, shape (n, N), optional
            States at those times; required for state-dependent signals.

        Returns
        -------
        float

        Examples
        --------
        >>> from ctrl_pwa.simulation.signals import as_signal
        >>> s = as_signal(([0.0, 1.0, 2.0], [0.0, 5.0, 1.0]), 1, "u",
        ...               hold="zoh")
        >>> s.sup_norm([0.0, 0.5, 1.5])      # includes the value on [1, 2)
        5.0
        >>> lin = as_signal(([0.0, 1.0, 2.0], [0.0, 5.0, 1.0]), 1, "u")
        >>> lin.sup_norm([0.0, 0.5]), lin.sup_norm([0.0, 1.5])
        (2.5, 5.0)
        >>> round(as_signal([3.0, 4.0], 2, "c").sup_norm([0.0]), 6)
        5.0
        """
        tt = np.atleast_1d(np.asarray(times, dtype=float)).reshape(-1)
        if tt.size == 0:
            return 0.0
        if self.size == 0:
            return 0.0
        if self.is_constant:
            return float(np.linalg.norm(self._const))
        if self.kind == "samples" and self.hold == "linear":
            a, b = float(tt.min()), float(tt.max())
            tp = self._times
            inside = self._rows[(tp >= a) & (tp <= b)]
            ends = np.array([self._fn(a), self._fn(b)])
            return float(np.max(np.linalg.norm(
                np.vstack([inside, ends]), axis=1)))
        if self.kind == "samples":
            a, b = float(tt.min()), float(tt.max())
            tp = self._times
            nxt = np.append(tp[1:], np.inf)
            start = tp.copy()
            start[0] = -np.inf
            keep = (start <= b) & (nxt > a)
            return float(np.max(np.linalg.norm(self._rows[keep], axis=1)))
        if self.depends_on_state:
            if states is None:
                raise SignalError(
                    f"signal '{self.name}' depends on the state; pass "
                    "states (n, N) to sup_norm.")
            xs = np.asarray(states, dtype=float)
            if xs.ndim != 2 or xs.shape[1] != tt.size:
                raise SignalError(
                    f"signal '{self.name}': states have shape {xs.shape}, "
                    f"expected (n, {tt.size}).")
            vals = [self._fn(t, xs[:, k]) for k, t in enumerate(tt)]
        else:
            vals = [self._fn(t) for t in tt]
        return float(np.max(np.linalg.norm(np.array(vals), axis=1)))

    def __repr__(self):
        extra = ""
        if self.kind == "samples":
            extra = f", {len(self._times)} samples, hold={self.hold!r}"
        if self.depends_on_state:
            extra += ", state-dependent"
        return f"Signal('{self.name}', size={self.size}, {self.kind}{extra})"


def _arity(func):
    """(number of positional parameters, number of required ones,
    has *args) of a callable; (1, 1, False) when it cannot be inspected."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return 1, 1, False
    npos = nreq = 0
    varargs = False
    for p in sig.parameters.values():
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD):
            npos += 1
            if p.default is p.empty:
                nreq += 1
        elif p.kind == p.VAR_POSITIONAL:
            varargs = True
    return npos, nreq, varargs


def as_signal(value, size, name, *, allow_state=False, hold="linear"):
    """Convert an input or disturbance specification to a `Signal`.

    This is how the plan ubar_2(t) and the disturbance c_i(t) of the paper
    (paper eqs. (1), (4)) are given to the simulators.

    Parameters
    ----------
    value : None, scalar, array_like, callable, tuple or Signal
        See `Signal`.  A `Signal` is returned unchanged when its size fits.
    size : int
        Number of entries.
    name : str
        Name used in error messages.
    allow_state : bool, optional
        Accept callables ``f(t, x)`` (only for disturbances).
    hold : {"linear", "zoh"}, optional
        Interpolation of samples (see `Signal`); a given `Signal` keeps
        its own.

    Returns
    -------
    Signal

    Raises
    ------
    SignalError
        Wrong shape, non-finite values, or a state-dependent callable where
        none is allowed.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.simulation.signals import as_signal
    >>> as_signal(None, 2, "inputs")(0.0)
    array([0., 0.])
    >>> w = as_signal(lambda t, x: -0.1 * x, 2, "disturbance",
    ...               allow_state=True)
    >>> w(0.0, np.array([1.0, 2.0]))
    array([-0.1, -0.2])
    >>> u = as_signal(lambda t: np.array([np.sin(t)]), 1, "inputs")
    >>> round(float(u(np.pi / 2)[0]), 6)
    1.0
    >>> bad = as_signal(lambda t: np.zeros(3), 2, "disturbance")
    >>> bad(0.0)
    Traceback (most recent call last):
    ...
    ctrl_pwa.errors.SignalError: signal 'disturbance' has shape (3,), ...
    """
    if isinstance(value, Signal):
        if value.size != int(size):
            raise SignalError(
                f"signal '{name}' ('{value.name}') has size {value.size}, "
                f"expected ({int(size)},).")
        if value.depends_on_state and not allow_state:
            raise SignalError(
                f"signal '{name}' depends on the state, which is allowed "
                "only for the disturbance.")
        return value
    return Signal(value, size, name, allow_state=allow_state, hold=hold)
