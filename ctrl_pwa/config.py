"""Settable defaults of ctrl_pwa, in the style of ``control.config``.

Every numerical tolerance of the library has a key ``"module.name"`` in
:data:`defaults`.  Library code reads the dictionary *at call time*, so
changing a value changes the behaviour of every later call::

    import ctrl_pwa as cp
    cp.set_defaults("polyhedron", contains_rtol=1e-6)
    ...
    cp.reset_defaults()

Functions that take a tolerance keyword (``tol=None``, ``event_tol=None``,
...) use the value passed, and the key in :data:`defaults` when the keyword
is left at ``None``.  The factory values, with what each one is relative
to, are documented in :mod:`ctrl_pwa.tolerances`.
"""

import math
import numbers

import numpy as np

from . import tolerances as _tol
from .errors import DefaultsError

__all__ = ["defaults", "set_defaults", "reset_defaults", "get_default",
           "default_range"]

#: The factory values, keyed ``"module.name"``.  Each key names the module
#: that owns the check; the values live in :mod:`ctrl_pwa.tolerances`.
_factory = {
    "polyhedron.contains_rtol": _tol.CONTAINS_RTOL,
    "polyhedron.interior_rtol": _tol.INTERIOR_RTOL,
    "polyhedron.vertex_dedup_rtol": _tol.VERTEX_DEDUP_RTOL,
    "polyhedron.radius_cap_rtol": _tol.RADIUS_CAP_RTOL,
    "polyhedron.recession_tol": _tol.RECESSION_TOL,
    "polyhedron.vertex_rank_rtol": _tol.VERTEX_RANK_RTOL,
    "polyhedron.redundancy_rtol": _tol.REDUNDANCY_RTOL,
    "matching.rtol": _tol.MATCHING_RTOL,
    "matching.injective_rtol": _tol.INJECTIVE_RTOL,
    "interface.hurwitz_margin": _tol.HURWITZ_MARGIN,
    "certificate.lmi_margin": _tol.LMI_MARGIN,
    "certificate.verify_rtol": _tol.LMI_VERIFY_RTOL,
    "certificate.cross_check_rtol": _tol.CROSS_CHECK_RTOL,
    "certificate.lam_search_rtol": _tol.LAM_SEARCH_RTOL,
    "certificate.lam_search_floor": _tol.LAM_SEARCH_FLOOR,
    "certificate.lam_search_stop_rtol": _tol.LAM_SEARCH_STOP_RTOL,
    "certificate.balance_min_spread": _tol.BALANCE_MIN_SPREAD,
    "certificate.balance_zero_rtol": _tol.BALANCE_ZERO_RTOL,
    "certificate.scaling_spread": _tol.SCALING_SPREAD,
    "hybrid.event_tol": _tol.EVENT_TOL,
    "hybrid.rtol": _tol.DEFAULT_RTOL,
    "hybrid.atol": _tol.DEFAULT_ATOL,
    "hybrid.direction_rtol": _tol.DIRECTION_RTOL,
    "hybrid.event_margin_rtol": _tol.EVENT_MARGIN_RTOL,
    "hybrid.parallel_rtol": _tol.PARALLEL_RTOL,
    "hybrid.facet_nudge_rtol": _tol.FACET_NUDGE_RTOL,
    "approx.disturbance_bound_rtol": _tol.DISTURBANCE_BOUND_RTOL,
    "planning.check_rtol": _tol.PLAN_CHECK_RTOL,
    "planning.margin_growth": _tol.PLAN_MARGIN_GROWTH,
    "nonlinear.output_rtol": _tol.OUTPUT_LINEAR_RTOL,
    "approx.joint_group_rtol": _tol.JOINT_GROUP_RTOL,
    "saving.rebuild_rtol": _tol.REBUILD_RTOL,
    "falsification.settle_rtol": _tol.FALSIFY_SETTLE_RTOL,
    "pair_decay.margin": _tol.PAIR_DECAY_MARGIN,
    "pair_decay.fraction": _tol.PAIR_DECAY_FRACTION,
    "pair_decay.max_iter": _tol.PAIR_DECAY_MAX_ITER,
    "constraint_generation.objective_rtol": _tol.CG_OBJECTIVE_RTOL,
    "constraint_generation.reduce_rows": _tol.CG_REDUCE_ROWS,
    "block_sdp.tol": _tol.BLOCK_SDP_TOL,
    "block_sdp.accept": _tol.BLOCK_SDP_ACCEPT,
    "block_sdp.max_iter": _tol.BLOCK_SDP_MAX_ITER,
    "interface.lqr_batch_min": _tol.LQR_BATCH_MIN,
    "interface.lqr_residual_rtol": _tol.LQR_RESIDUAL_RTOL,
}

#: Allowed values of every key, the one table `set_defaults` checks against:
#: key -> (kind, low, high, what the value is).  Kinds:
#:
#: * ``"rtol"``: a relative tolerance, a real number with 0 < v < 1 (a
#:   relative tolerance of 1 or more accepts any value, e.g.
#:   ``certificate.verify_rtol = 1`` would let M/1e6 verify);
#: * ``"positive"``: a real number with low < v < high (``high`` may be inf);
#: * ``"ratio"``: a real number with low <= v <= inf (spreads, >= 1; inf
#:   turns the check off, e.g. ``balance_min_spread = inf`` never
#:   balances);
#: * ``"nonneg"``: a finite real number >= low (a fraction where 0 has a
#:   meaning of its own, e.g. ``lam_search_stop_rtol = 0`` runs the search
#:   out);
#: * ``"fraction"``: a real number with 0 < v <= 1;
#: * ``"count"``: an integer (Python or numpy, not bool, not float) >= low;
#: * ``"bool"``: True or False;
#: * ``"choice"``: one of the strings in ``low``.
#:
#: Values are never coerced: ``"1e-9"`` (a string), ``True`` for a number,
#: and ``2.5`` or ``2.0`` for a count are refused.
_INF = float("inf")
_RULES = {
    "polyhedron.contains_rtol": ("rtol", 0.0, 1.0, "membership tolerance"),
    "polyhedron.interior_rtol": ("rtol", 0.0, 1.0, "interior tolerance"),
    "polyhedron.vertex_dedup_rtol": ("rtol", 0.0, 1.0,
                                     "vertex de-duplication tolerance"),
    "polyhedron.radius_cap_rtol": ("rtol", 0.0, 1.0,
                                   "fraction of the radius cap"),
    "polyhedron.recession_tol": ("rtol", 0.0, 1.0,
                                 "recession tolerance (d in [-1, 1]^n)"),
    "polyhedron.vertex_rank_rtol": ("rtol", 0.0, 1.0,
                                    "singular-value ratio"),
    "polyhedron.redundancy_rtol": ("rtol", 0.0, 1.0,
                                   "redundant-row margin"),
    "matching.rtol": ("rtol", 0.0, 1.0, "matching residual tolerance"),
    "matching.injective_rtol": ("rtol", 0.0, 1.0,
                                "singular-value ratio of P"),
    "interface.hurwitz_margin": ("rtol", 0.0, 1.0,
                                 "Hurwitz margin relative to the balanced ||A||"),
    "certificate.lmi_margin": ("rtol", 0.0, 1.0,
                               "LMI strictness margin (relative)"),
    "certificate.verify_rtol": ("rtol", 0.0, 1.0,
                                "LMI re-verification tolerance"),
    "certificate.cross_check_rtol": ("rtol", 0.0, 1.0,
                                     "backend agreement tolerance"),
    "certificate.lam_search_rtol": ("rtol", 0.0, 1.0,
                                    "lambda search bracket width"),
    "certificate.lam_search_floor": ("rtol", 0.0, 1.0,
                                     "fraction of the upper bracket"),
    "certificate.lam_search_stop_rtol": ("nonneg", 0.0, _INF,
                                         "fraction of the best bound; 0 "
                                         "runs the golden section out"),
    "certificate.balance_min_spread": ("ratio", 1.0, _INF,
                                       "balancing spread ratio"),
    "certificate.balance_zero_rtol": ("rtol", 0.0, 1.0,
                                      "fraction of the largest entry"),
    "certificate.scaling_spread": ("ratio", 1.0, _INF,
                                   "entry spread ratio"),
    "hybrid.event_tol": ("positive", 0.0, _INF, "event time tolerance, s"),
    "hybrid.rtol": ("rtol", 0.0, 1.0, "integrator relative tolerance"),
    "hybrid.atol": ("positive", 0.0, _INF,
                    "integrator absolute tolerance"),
    "hybrid.direction_rtol": ("rtol", 0.0, 1.0, "direction tolerance"),
    "hybrid.event_margin_rtol": ("rtol", 0.0, 1.0, "event start slack"),
    "hybrid.parallel_rtol": ("rtol", 0.0, 1.0, "parallel-row tolerance"),
    "hybrid.facet_nudge_rtol": ("rtol", 0.0, 1.0, "facet nudge distance"),
    "approx.disturbance_bound_rtol": ("rtol", 0.0, 1.0,
                                      "disturbance bound slack"),
    "planning.check_rtol": ("rtol", 0.0, 1.0, "plan re-check tolerance"),
    "planning.margin_growth": ("positive", 0.0, 1.0,
                               "margin growth per iteration"),
    "nonlinear.output_rtol": ("rtol", 0.0, 1.0,
                              "linear-output tolerance"),
    "approx.joint_group_rtol": ("rtol", 0.0, 1.0,
                                "joint grouping tolerance"),
    "saving.rebuild_rtol": ("rtol", 0.0, 1.0,
                            "rebuilt joint system tolerance"),
    "falsification.settle_rtol": ("rtol", 0.0, 1.0,
                                  "settling tolerance"),
    "pair_decay.margin": ("rtol", 0.0, 1.0,
                          "per-pair SDP margin (relative)"),
    "pair_decay.fraction": ("fraction", 0.0, 1.0, "step share"),
    "pair_decay.max_iter": ("count", 1, None, "iteration cap"),
    "constraint_generation.objective_rtol": ("rtol", 0.0, 1.0,
                                             "objective tolerance"),
    "constraint_generation.reduce_rows": ("bool", None, None,
                                          "drop implied cell rows"),
    "block_sdp.tol": ("rtol", 0.0, 1.0, "interior-point stopping tolerance"),
    "block_sdp.accept": ("rtol", 0.0, 1.0,
                         "interior-point acceptance tolerance"),
    "block_sdp.max_iter": ("count", 1, None, "iteration cap"),
    "interface.lqr_batch_min": ("count", 1, None,
                                "distinct modes for the batched LQR"),
    "interface.lqr_residual_rtol": ("rtol", 0.0, 1.0,
                                    "batched Riccati residual"),
}


def default_range(key):
    """The allowed values of a defaults key, as a phrase (an extension
    beyond the paper: the table `set_defaults` checks against).

    Parameters
    ----------
    key : str
        A key of :data:`defaults`, ``"module.name"``.

    Returns
    -------
    str

    Raises
    ------
    DefaultsError
        For an unknown key.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> cp.default_range("certificate.verify_rtol")
    'a real number with 0 < value < 1 (LMI re-verification tolerance)'
    >>> cp.default_range("block_sdp.max_iter")
    'an integer >= 1 (iteration cap)'
    """
    try:
        kind, low, high, what = _RULES[key]
    except KeyError:
        raise DefaultsError(_unknown(key)) from None
    if kind == "rtol" or (kind == "positive" and high != _INF):
        text = f"a real number with {low:g} < value < {high:g}"
    elif kind == "positive":
        text = f"a finite real number > {low:g}"
    elif kind == "ratio":
        text = f"a real number >= {low:g} (inf turns the check off)"
    elif kind == "nonneg":
        text = f"a finite real number >= {low:g}"
    elif kind == "fraction":
        text = f"a real number with {low:g} < value <= {high:g}"
    elif kind == "count":
        text = f"an integer >= {low}"
    elif kind == "bool":
        text = "True or False"
    else:
        text = "one of " + ", ".join(repr(c) for c in low)
    return f"{text} ({what})"


def _unknown(key):
    module = str(key).split(".")[0]
    known = sorted(k for k in _factory if k.startswith(module + "."))
    hint = (f"known keys of {module!r}: {known}" if known else
            "known modules: " + ", ".join(
                sorted({k.split('.')[0] for k in _factory})))
    return f"unknown default {key!r}; {hint}"


def _check_value(key, value):
    """``value`` checked against ``_RULES[key]``; returns it as float, int
    or bool, or raises DefaultsError naming the key, the value and the
    allowed range."""
    if key not in _RULES:
        raise DefaultsError(_unknown(key))
    kind, low, high, _ = _RULES[key]
    if kind == "bool":
        ok = isinstance(value, (bool, np.bool_))
        out = bool(value) if ok else None
    elif kind == "choice":
        ok = isinstance(value, str) and value in low
        out = value
    elif isinstance(value, (bool, np.bool_)):
        ok = False
    elif kind == "count":
        ok = isinstance(value, numbers.Integral) and int(value) >= low
        out = int(value) if ok else None
    elif not isinstance(value, numbers.Real) or math.isnan(float(value)) \
            or (kind != "ratio" and math.isinf(float(value))):
        ok = False
    else:
        out = v = float(value)
        if kind in ("ratio", "nonneg"):
            ok = v >= low
        elif kind == "fraction":
            ok = low < v <= high
        else:
            ok = low < v < high
    if not ok:
        raise DefaultsError(f"defaults[{key!r}] must be {default_range(key)}, "
                            f"got {value!r}; nothing was changed.")
    return out


class _Defaults(dict):
    """The defaults dictionary: item assignment and ``update`` check the
    value against the table (`default_range`); keys cannot be added or
    removed."""

    def __setitem__(self, key, value):
        dict.__setitem__(self, key, _check_value(key, value))

    def update(self, *args, **kwargs):
        new = {k: _check_value(k, v) for k, v in dict(*args,
                                                       **kwargs).items()}
        dict.update(self, new)

    def setdefault(self, key, value=None):
        if key not in self:
            raise DefaultsError(_unknown(key))
        return self[key]

    def __delitem__(self, key):
        raise DefaultsError(f"defaults[{key!r}] cannot be removed; use "
                            "reset_defaults() to restore the factory "
                            "values.")

    def pop(self, key, *default):
        raise DefaultsError(f"defaults[{key!r}] cannot be removed; use "
                            "reset_defaults() to restore the factory "
                            "values.")

    def popitem(self):
        raise DefaultsError("defaults cannot be removed; use "
                            "reset_defaults().")

    def clear(self):
        raise DefaultsError("defaults cannot be removed; use "
                            "reset_defaults().")


#: The current defaults, keyed ``"module.name"``.  Change them with
#: :func:`set_defaults` (or by item assignment to an existing key, which
#: checks the value the same way) and restore the factory values with
#: :func:`reset_defaults`.
defaults = _Defaults(_factory)


def set_defaults(module, **keywords):
    """Set default values of a module's tolerances, like `control.set_defaults`.

    Parameters
    ----------
    module : str
        Module prefix of the keys, for example ``"polyhedron"``.
    **keywords
        ``name=value`` pairs; ``"module.name"`` must be a key of
        :data:`defaults`.

    Raises
    ------
    DefaultsError
        For a module that is not a str, an unknown module or name, or a
        value outside the key's allowed range (nothing is changed then).
        The message names the key, the value and the range.

    Notes
    -----
    Every key has a type and a range in one table (``_RULES`` in
    :mod:`ctrl_pwa.config`; `default_range` prints a key's): relative
    tolerances and margins are real numbers in (0, 1), absolute
    tolerances finite real numbers > 0, spread ratios >= 1 (inf turns
    the check off),
    iteration caps integers >= 1.  Values are never coerced: a string, a
    bool for a number, NaN, inf and a float for a count are refused.  The
    same check applies to item assignment ``cp.defaults[key] = value``.

    The tolerances are those of the paper's checks: membership in the
    regions Omega_i (eq. (1)), the matching equations (eq. (10)) and the
    LMIs of Theorems 1 and 2; see :mod:`ctrl_pwa.tolerances`.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> region = cp.Polyhedron([[1.0]], [0.0])        # x >= 0
    >>> bool(region.contains([-1e-7]))
    False
    >>> cp.set_defaults("polyhedron", contains_rtol=1e-6)
    >>> bool(region.contains([-1e-7]))
    True
    >>> cp.set_defaults("certificate", verify_rtol=float("inf"))
    Traceback (most recent call last):
    ...
    ctrl_pwa.errors.DefaultsError: defaults['certificate.verify_rtol'] must be a real number with 0 < value < 1 ...
    >>> cp.reset_defaults()
    """
    if not isinstance(module, str):
        raise DefaultsError(
            f"set_defaults: module must be a module name (a str such as "
            f"'polyhedron'), got {module!r}; known modules: "
            + ", ".join(sorted({k.split('.')[0] for k in _factory})) + ".")
    new = {}
    for name, value in keywords.items():
        key = f"{module}.{name}"
        if key not in _factory:
            raise DefaultsError(_unknown(key))
        new[key] = _check_value(key, value)
    dict.update(defaults, new)


def reset_defaults():
    """Restore every default to its factory value, like `control.reset_defaults`.

    Notes
    -----
    See :func:`set_defaults`; the factory values are those of
    :mod:`ctrl_pwa.tolerances` (tolerances of the paper's eq. (1), (10)
    and the LMIs of Theorems 1 and 2).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> cp.set_defaults("hybrid", event_tol=1e-6)
    >>> cp.reset_defaults()
    >>> cp.defaults["hybrid.event_tol"]
    1e-09
    """
    dict.clear(defaults)
    dict.update(defaults, _factory)


def get_default(key, value=None):
    """Return ``value`` if it is given, else the current default for ``key``.

    This is how library functions resolve a tolerance keyword left at
    ``None`` at call time.

    Parameters
    ----------
    key : str
        A key of :data:`defaults`, ``"module.name"``.
    value : float, optional
        A value passed by the caller; returned unchanged when not None.

    Raises
    ------
    DefaultsError
        For an unknown key.

    Notes
    -----
    Used for the tolerances of the paper's checks (eq. (1), (10), the
    LMIs of Theorems 1 and 2); see :mod:`ctrl_pwa.tolerances`.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> cp.get_default("polyhedron.contains_rtol")
    1e-09
    >>> cp.get_default("polyhedron.contains_rtol", 1e-3)
    0.001
    """
    if value is not None:
        return value
    try:
        return defaults[key]
    except KeyError:
        raise DefaultsError(
            f"unknown default {key!r}; known keys: {sorted(defaults)}"
        ) from None
