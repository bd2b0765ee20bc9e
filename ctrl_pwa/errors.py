"""Exception and warning types of ctrl_pwa.

Every error that ctrl_pwa raises on purpose is a subclass of `PWAError`,
which is itself a `ValueError`, so ``except ValueError`` keeps working for
code written against python-control.  Messages name the offending mode,
region or pair and say what to change.
"""

import functools
import math
import numbers
import inspect
import warnings

import numpy as np

__all__ = [
    "PWAError", "PWATypeError", "PWAImportError", "ModelError",
    "DimensionError", "RegionError",
    "OutsideDomainError", "MatchingError", "GainError", "CertificateError",
    "SimulationError", "SignalError",
    "PlanningError", "ReachError", "DefaultsError", "FalsificationError",
    "PWAWarning", "SwitchingLimitWarning", "SlidingWarning",
    "ChatteringWarning", "StiffnessWarning",
]


#: Where the documentation lives.  The messages of the errors that have a
#: section on the troubleshooting page end with
#: ``See <DOCS_URL>troubleshooting.html#<section>``; a locally built copy
#: of the docs has the same page and anchors (``docs/_build/html/``), so
#: ``ctrl_pwa.errors.DOCS_URL = "file:///path/to/html/"`` points the
#: messages there instead (read when the message is formatted).
DOCS_URL = "https://ctrl-pwa.readthedocs.io/en/latest/"


class PWAError(ValueError):
    """Base class of every error raised by ctrl_pwa.

    A subclass with a section on the troubleshooting page names it in
    `doc_section` (the HTML anchor); its message then ends with a link to
    that section (`doc_url`)."""

    #: Anchor of this error's section on ``troubleshooting.html``, or None.
    doc_section = None

    def doc_url(self):
        """The docs URL of this error's troubleshooting section, or None."""
        section = self.doc_section
        if not section:
            return None
        return f"{DOCS_URL}troubleshooting.html#{section}"

    def __str__(self):
        message = super().__str__()
        url = self.doc_url()
        if url is None or url in message:
            return message
        return f"{message} See {url}"


class PWATypeError(PWAError, TypeError):
    """An argument of the wrong type, or an unknown keyword.  Also a
    `TypeError`, so ``except TypeError`` keeps working."""


class PWAImportError(PWAError, ImportError):
    """An optional dependency that a function needs is not installed (the
    message says which extra to install).  Also an `ImportError`, so
    ``except ImportError`` keeps working."""


class ModelError(PWAError):
    """Invalid model data: NaN/inf entries, D != 0, discrete-time modes."""


class DimensionError(ModelError):
    """Sizes that do not fit: modes, regions, gains or signals."""


class RegionError(PWAError):
    """Empty, lower-dimensional or overlapping regions, or a gap."""


class OutsideDomainError(PWAError):
    """A state lies outside every region of a PWA system.

    Attributes
    ----------
    state : ndarray or None
        The offending state.
    time : float or None
        The time at which it was reached (None outside a simulation).
    """

    doc_section = "outsidedomainerror"

    def __init__(self, message, state=None, time=None):
        super().__init__(message)
        self.state = state
        self.time = time


class MatchingError(PWAError):
    """The matching equations H = C_i P, P F_j = A_i P + B_i Q have no
    (accurate enough) solution, or P is not injective.

    Attributes
    ----------
    pair : tuple or None
        The (concrete, abstraction) mode pair, 0-based, that fails worst.
    residual : float or None
        Its relative residual.
    P : ndarray or None
        The closest candidate P, when the error comes from the search for
        a common P (`~ctrl_pwa.relation.matching_search.find_matching`).
    pairs : list of tuple or None
        The pairs of that candidate.
    search : object or None
        The search's record (what was tried).
    entries : list of tuple or None
        The largest entries of the failing pair's residuals, largest
        first, as ``(term, pair, row, column, value)``: term ``"A"`` for
        the A-equation residual A_i P + B_i Q_ij - P F_j (row: concrete
        state, column: abstraction state), ``"C"`` for the C-equation
        residual C_i P - H_j (row: output).  The message names them too.
    """

    doc_section = "matchingerror"

    def __init__(self, message, pair=None, residual=None, *, P=None,
                 pairs=None, search=None, entries=None):
        super().__init__(message)
        self.pair = pair
        self.residual = residual
        self.P = P
        self.pairs = pairs
        self.search = search
        self.entries = entries


class GainError(PWAError):
    """A gain does not stabilise: A_i + B_i K_i or F_j + G_j L_j is not
    Hurwitz, or a gain cannot be designed.

    Attributes
    ----------
    factor : float or None
        For a co-design whose ``gain_bound`` is too tight: the smallest
        multiple of it found feasible (None: none found, or not a
        co-design error).
    """

    doc_section = "gainerror"

    def __init__(self, message, factor=None):
        super().__init__(message)
        self.factor = factor


class CertificateError(PWAError):
    """The simulation-function LMIs are infeasible, or a solver's answer
    failed the independent numpy re-verification.

    Attributes
    ----------
    pair : tuple or None
        The pair whose LMI is tightest (most violated).
    margin : float or None
        Its smallest eigenvalue margin (negative means violated).
    reason : {"infeasible", "solver_failure"} or None
        "infeasible": a solver reported the LMIs infeasible (or a rate
        argument proves it); "solver_failure": every solver path failed
        without such a claim, which is not infeasibility (issue 19);
        None: not classified (e.g. a failed proof or bad data).
    """

    doc_section = "certificateerror"

    def __init__(self, message, pair=None, margin=None, reason=None):
        super().__init__(message)
        self.pair = pair
        self.margin = margin
        self.reason = reason


class SimulationError(PWAError):
    """The hybrid simulation cannot proceed (integrator failure, bad
    options)."""


class SignalError(SimulationError, DimensionError):
    """An input or disturbance signal has the wrong shape or non-finite
    values."""


class ReachError(PWAError):
    """Bad arguments to `~ctrl_pwa.hierarchy.reach.reach_bound` (the step, the number
    of directions, the initial set, the covers); the message names the
    field."""


class PlanningError(PWAError):
    """No guaranteed plan exists for a task, or the planner could not find
    one (`ctrl_pwa.hierarchy.planning`).

    Attributes
    ----------
    reason : str
        A short code: ``"target_smaller_than_margin"``,
        ``"blocked_corridor"``, ``"start_in_obstacle"``,
        ``"infeasible_program"``, ``"not_converged"``, ``"unsupported"``
        or ``"outside_error_box"`` (the plan cannot keep the concrete
        state and the interface's input within the error boxes of the
        cells it may visit, with the certified error bound as margin).
    margin : float or None
        The margin (error bound) that made the task impossible.
    """

    @property
    def doc_section(self):
        """The reason's own subsection, ``planningerror-<reason>``."""
        if self.reason:
            return "planningerror-" + self.reason.replace("_", "-")
        return "planningerror"

    def __init__(self, message, reason=None, margin=None):
        super().__init__(message)
        self.reason = reason
        self.margin = margin


class DefaultsError(PWAError, KeyError):
    """An unknown defaults key, or a value outside the key's allowed range
    (see `ctrl_pwa.config.default_range`; raised by `ctrl_pwa.config`)."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class FalsificationError(PWAError):
    """Bad arguments to `falsify` (unknown method or backend, budgets)."""


class PWAWarning(UserWarning):
    """Base class of ctrl_pwa's warnings."""


class SwitchingLimitWarning(PWAWarning):
    """A simulation stopped at ``max_switches`` (Zeno or chattering)."""


class SlidingWarning(PWAWarning):
    """A sliding motion stopped or could not be continued."""


def reject_unknown_keywords(func):
    """Decorator: a call with an unknown keyword (or the wrong number of
    arguments) raises `PWATypeError` naming the function and its valid
    keywords, instead of Python's bare `TypeError`.  The signature seen by
    `inspect.signature` and the docs is the function's own."""
    sig = inspect.signature(func)

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            sig.bind(*args, **kwargs)
        except TypeError as err:
            raise PWATypeError(
                f"{func.__name__}: {err}; valid keywords: "
                f"{', '.join(sig.parameters)}.") from None
        return func(*args, **kwargs)

    return wrapper


def real_array(what, value, need="real numbers", error=None):
    """``value`` as a float ndarray, refusing what a float conversion would
    silently damage (the one real-array check of ctrl_pwa: model data,
    regions, simulation options and signals).

    Complex entries with a non-zero imaginary part (numpy would drop it
    with only a ComplexWarning) and non-numeric data raise ``error``;
    complex data whose imaginary part is exactly zero are real numbers and
    are accepted.  Ragged nesting raises ``error`` too, or `DimensionError`
    when ``error`` is `ModelError`.  The message names ``what`` and says
    that ``need`` are needed.

    ``error`` is `ModelError` (default), `DimensionError`,
    `SimulationError` or `SignalError`.

    Examples
    --------
    >>> from ctrl_pwa.errors import real_array, SimulationError
    >>> real_array("x0", [1, 2.5]).tolist()
    [1.0, 2.5]
    >>> real_array("x0", [1 + 1j], error=SimulationError)
    Traceback (most recent call last):
    ...
    ctrl_pwa.errors.SimulationError: x0 has complex entries (e.g. (1+1j)); ...
    """
    error = ModelError if error is None else error
    try:
        raw = np.array(value)
    except (TypeError, ValueError):
        _raise(DimensionError if error is ModelError else error,
               f"{what} is ragged or not an array (rows of different "
               f"lengths?); give a rectangular array of {need}.")
    if np.iscomplexobj(raw):
        if np.any(raw.imag != 0):
            bad = complex(raw.reshape(-1)[np.flatnonzero(raw.imag)[0]])
            _raise(error, f"{what} has complex entries (e.g. {bad}); "
                   f"{need} are needed.")
        raw = raw.real
    try:
        return raw.astype(float)
    except (TypeError, ValueError) as exc:
        _raise(error, f"{what} is not a numeric array ({exc}); give "
               f"{need}.")


def real_vector(what, value, n):
    """``value`` as a finite float vector of ``n`` entries (a state or an
    initial condition): `real_array`, flattened, then `DimensionError`
    for another size and `ModelError` for NaN or inf.

    Examples
    --------
    >>> from ctrl_pwa.errors import real_vector
    >>> real_vector("x2_0", [[1], [2]], 2).tolist()
    [1.0, 2.0]
    """
    x = real_array(what, value).reshape(-1)
    if x.shape != (n,):
        raise DimensionError(f"{what} has {x.size} entries, expected {n}.")
    if not np.all(np.isfinite(x)):
        raise ModelError(f"{what} contains NaN or inf.")
    return x


def _raise(error, message):
    """Raise ``message`` as ``error``, one of the classes `real_array`
    documents, without numpy's traceback."""
    if error is ModelError:
        raise ModelError(message) from None
    if error is DimensionError:
        raise DimensionError(message) from None
    if error is SimulationError:
        raise SimulationError(message) from None
    if error is SignalError:
        raise SignalError(message) from None
    raise PWATypeError(f"real_array: error must be ModelError, "
                       f"DimensionError, SimulationError or SignalError, "
                       f"got {error!r}.")


def import_pandas():
    """pandas, the optional dependency of the ``to_pandas()`` tables, or a
    `PWAImportError` that names the extra to install."""
    try:
        import pandas
    except ImportError:  # pragma: no cover - pandas is in the test extra
        raise PWAImportError(
            "to_pandas() needs pandas, an optional dependency of ctrl_pwa: "
            'pip install "ctrl-pwa[pandas]" (or pip install pandas).'
        ) from None
    return pandas


class LinearizationError(ModelError):
    """A nonlinear model cannot be turned into a PWA model on the given
    grid: non-finite values of f, a Jacobian of the wrong shape, an
    error bound asked for over an unbounded cell, or a stated structure
    (``independent_of``, ``disturbance_rows``) that f does not have.

    Attributes
    ----------
    cell : tuple or None
        Grid index of the offending cell (one entry per gridded
        coordinate), or None when the problem is not tied to a cell.
    row : int or None
        The row of f (component of dx/dt) concerned, when there is one.
    coordinate : int or None
        The coordinate of z = (x, u) concerned (0..n-1 states, n.. inputs),
        when there is one.
    """

    doc_section = "linearizationerror"

    def __init__(self, message, cell=None, row=None, coordinate=None):
        super().__init__(message)
        self.cell = cell
        self.row = row
        self.coordinate = coordinate


__all__ += ["LinearizationError"]


class ChatteringWarning(SwitchingLimitWarning):
    """A simulation stopped because the right-hand side chatters inside one
    integrator call (a discontinuity of the field inside a region, e.g. a
    state-dependent disturbance with sign(); status ``"chattering"``)."""


class HypothesisWarning(PWAWarning):
    """A hypothesis of the certified bounds was violated in a run of the
    true plant (`ApproximateSimulation.simulate` with ``plant=``): the
    state or the interface's input left the active cell's error box
    (where its linearisation bound holds), or the model error exceeded
    the disturbance bound.  The bounds of that run are then not
    guaranteed.  An extension beyond the paper (issue 21).

    Attributes
    ----------
    hypothesis : str
        ``"error_box"`` (state or input outside the box),
        ``"disturbance"`` (||c|| above the bound) or
        ``"disturbance_remainder"`` (the part outside range D above
        c_perp).
    time : float
        The first sample time at which it was violated.
    cell : int
        The concrete mode (cell) active then.
    field : str or None
        For ``"error_box"``: the coordinate, e.g. ``"x[2]"`` or
        ``"u[0]"``.
    value : float or None
        The offending value (coordinate or norm).
    limit : tuple or float or None
        The range ``(lower, upper)`` or the bound it violated.

    Examples
    --------
    >>> import warnings
    >>> from ctrl_pwa.errors import HypothesisWarning, PWAWarning
    >>> w = HypothesisWarning("u[0] = 3 outside [0, 1] of cell 2 at t = 1",
    ...                       hypothesis="error_box", time=1.0, cell=2,
    ...                       field="u[0]", value=3.0, limit=(0.0, 1.0))
    >>> isinstance(w, PWAWarning), w.cell, w.field
    (True, 2, 'u[0]')
    """

    def __init__(self, message, hypothesis=None, time=None, cell=None,
                 field=None, value=None, limit=None):
        super().__init__(message)
        self.hypothesis = hypothesis
        self.time = time
        self.cell = cell
        self.field = field
        self.value = value
        self.limit = limit


__all__ += ["HypothesisWarning"]


class StiffnessWarning(PWAWarning):
    """An explicit integrator ran at its stability limit: the mode is stiff;
    an implicit method (``method="Radau"`` or ``"LSODA"``) is much faster."""


class PairKeyError(PWAError, KeyError):
    """A pair (i, j) that does not exist was looked up in a mapping keyed
    by pairs (e.g. ``PairReport.cells``).  Also a `KeyError`, so
    ``mapping.get(pair)`` and ``pair in mapping`` keep working."""


__all__ += ["PairKeyError"]


def is_count(value, minimum=1):
    """Whether ``value`` is a count >= ``minimum``: an int or numpy
    integer, or an integral float such as ``40.0``; not NaN, inf, a
    fraction, a string, a bool or None (an extension beyond the paper:
    the argument checks of ctrl_pwa).

    Parameters
    ----------
    value : object
        The value to check.
    minimum : int
        The smallest allowed count.

    Returns
    -------
    bool

    Examples
    --------
    >>> from ctrl_pwa.errors import is_count
    >>> is_count(3), is_count(40.0), is_count(2.5), is_count(float("nan"))
    (True, True, False, False)
    >>> is_count(True), is_count("3"), is_count(0)
    (False, False, False)
    """
    return bool(not isinstance(value, (bool, np.bool_))
                and isinstance(value, numbers.Real)
                and math.isfinite(float(value))
                and float(value) == int(value) and int(value) >= minimum)


def count_arg(func, name, value, minimum=1):
    """``value`` as an int >= ``minimum`` (see `is_count`), or
    `ModelError` naming the function, the argument and what to give; an
    extension beyond the paper (the argument checks of ctrl_pwa).

    Parameters
    ----------
    func : str
        The entry point's name, for the message (e.g. ``"plan"``).
    name : str
        The argument's name.
    value : object
        The value given.
    minimum : int
        The smallest allowed count.

    Returns
    -------
    int

    Examples
    --------
    >>> from ctrl_pwa.errors import count_arg
    >>> count_arg("plan", "steps", 40.0)
    40
    >>> count_arg("plan", "nsub", float("nan"))
    Traceback (most recent call last):
    ...
    ctrl_pwa.errors.ModelError: plan: nsub must be an integer >= 1, got nan.
    """
    if not is_count(value, minimum):
        raise ModelError(f"{func}: {name} must be an integer >= {minimum}, "
                         f"got {value!r}.")
    return int(value)


#: The release in which every name deprecated in the 0.x series is
#: removed (the one home of that number; `warn_deprecated` quotes it).
REMOVAL_VERSION = "0.3"


def warn_deprecated(old, new, *, stacklevel=3):
    """Warn that ``old`` is deprecated in favour of ``new``.

    The one deprecation helper of the package (an extension; not in the
    paper): a `DeprecationWarning` whose message names the old spelling,
    the replacement and the release that removes it (`REMOVAL_VERSION`).
    ``stacklevel=3`` points at the caller of the deprecated function.

    Examples
    --------
    >>> import warnings
    >>> from ctrl_pwa.errors import warn_deprecated
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     warn_deprecated("Old.thing", "Old.new_thing (same value)")
    >>> print(w[0].message)
    Old.thing is deprecated and is removed in ctrl_pwa 0.3; use Old.new_thing (same value).
    """
    warnings.warn(f"{old} is deprecated and is removed in ctrl_pwa "
                  f"{REMOVAL_VERSION}; use {new}.", DeprecationWarning,
                  stacklevel=stacklevel)

