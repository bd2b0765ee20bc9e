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

from . import tolerances as _tol
from .errors import PWAError

__all__ = ["defaults", "set_defaults", "reset_defaults", "get_default",
           "DefaultsError"]

#: The factory values, keyed ``"module.name"``.  Each key names the module
#: that owns the check; the values live in :mod:`ctrl_pwa.tolerances`.
_factory = {
    "polyhedron.contains_rtol": _tol.CONTAINS_RTOL,
    "polyhedron.interior_rtol": _tol.INTERIOR_RTOL,
    "polyhedron.vertex_dedup_rtol": _tol.VERTEX_DEDUP_RTOL,
    "polyhedron.radius_cap_rtol": _tol.RADIUS_CAP_RTOL,
    "polyhedron.recession_tol": _tol.RECESSION_TOL,
    "polyhedron.vertex_rank_rtol": _tol.VERTEX_RANK_RTOL,
    "matching.rtol": _tol.MATCHING_RTOL,
    "matching.injective_rtol": _tol.INJECTIVE_RTOL,
    "interface.hurwitz_margin": _tol.HURWITZ_MARGIN,
    "certificate.lmi_margin": _tol.LMI_MARGIN,
    "certificate.verify_rtol": _tol.LMI_VERIFY_RTOL,
    "certificate.cross_check_rtol": _tol.CROSS_CHECK_RTOL,
    "certificate.lam_search_rtol": _tol.LAM_SEARCH_RTOL,
    "certificate.lam_search_floor": _tol.LAM_SEARCH_FLOOR,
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
    "block_sdp.tol": _tol.BLOCK_SDP_TOL,
    "block_sdp.accept": _tol.BLOCK_SDP_ACCEPT,
    "block_sdp.max_iter": _tol.BLOCK_SDP_MAX_ITER,
}

#: The current defaults, keyed ``"module.name"``.  Change them with
#: :func:`set_defaults` (or by item assignment to an existing key) and
#: restore the factory values with :func:`reset_defaults`.
defaults = dict(_factory)


class DefaultsError(PWAError, KeyError):
    """An unknown defaults key, or a value that is not a number >= 0."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def _check_value(key, value):
    try:
        ok = float(value) >= 0 and float(value) == float(value)
    except (TypeError, ValueError):
        ok = False
    if not ok or isinstance(value, bool):
        raise DefaultsError(
            f"defaults[{key!r}] must be a real number >= 0, got {value!r}")
    return float(value)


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
        For an unknown module or name, or a value that is not a number
        >= 0 (nothing is changed then).

    Notes
    -----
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
    >>> cp.reset_defaults()
    """
    new = {}
    for name, value in keywords.items():
        key = f"{module}.{name}"
        if key not in defaults:
            known = sorted(k for k in defaults if k.startswith(module + "."))
            hint = (f"known keys of {module!r}: {known}" if known else
                    "known modules: " + ", ".join(
                        sorted({k.split('.')[0] for k in defaults})))
            raise DefaultsError(f"unknown default {key!r}; {hint}")
        new[key] = _check_value(key, value)
    defaults.update(new)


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
    defaults.clear()
    defaults.update(_factory)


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
