"""The checks of the data of a `PWASystem` (paper eq. (1)): the modes
(A_i, B_i, C_i), the regions X^i, the offsets, the disturbance bounds and
directions (D8, docs/decisions.md), the error boxes and the linearisation
method (issue 21).  Each returns the data as the system keeps it
(read-only arrays) or raises a `ModelError`, `DimensionError` or
`RegionError` naming the mode or region.
"""

import numpy as np
import control as ct

from ..errors import (DimensionError, ModelError, PWAError, RegionError,
                      real_array)
from ..geometry.adjacency import RegionAdjacency
from ..geometry.polyhedron import Polyhedron
from .partition import find_empty

__all__ = []

#: Largest max |D'D - I| accepted for a disturbance matrix: far above
#: rounding (scipy.linalg.orth gives ~1e-15), far below anything that
#: would change a bound visibly.
ORTHONORMAL_TOL = 1e-9


def fmt_point(x):
    """A point for an error message (4 digits)."""
    return np.array2string(np.asarray(x, dtype=float), precision=4,
                           separator=", ")


def check_modes(modes):
    if isinstance(modes, ct.StateSpace):
        modes = [modes]
    try:
        modes = list(modes)
    except TypeError:
        raise ModelError(
            "modes must be a list of control.StateSpace, got "
            f"{type(modes).__name__}.") from None
    if not modes:
        raise ModelError("PWASystem needs at least one mode.")
    for k, m in enumerate(modes):
        if not isinstance(m, ct.StateSpace):
            raise ModelError(
                f"mode {k} is a {type(m).__name__}, not a "
                "control.StateSpace; convert it with control.ss(...).")
        if not m.isctime():
            raise ModelError(
                f"mode {k} is discrete-time (dt={m.dt}); give "
                "continuous-time StateSpace (dt=0).")
        for nm in "ABCD":
            M = real_array(f"mode {k}: {nm}", getattr(m, nm),
                           error=ModelError)
            if not np.all(np.isfinite(M)):
                raise ModelError(
                    f"mode {k}: {nm} contains NaN/inf; give finite "
                    "matrices.")
        D = np.asarray(m.D, dtype=float)
        if D.size and np.any(D != 0):
            raise ModelError(
                f"mode {k} has D != 0 (max |D| = "
                f"{float(np.max(np.abs(D))):.3g}); PWA modes must be "
                "strictly proper (y = C_i x), set D = 0.")
    m0 = modes[0]
    size0 = (m0.nstates, m0.ninputs, m0.noutputs)
    for k, m in enumerate(modes[1:], start=1):
        size = (m.nstates, m.ninputs, m.noutputs)
        if size != size0:
            raise DimensionError(
                f"mode {k} has {size[0]} states, {size[1]} inputs, "
                f"{size[2]} outputs but mode 0 has {size0[0]} states, "
                f"{size0[1]} inputs, {size0[2]} outputs; all modes must "
                "have the same sizes.")
    if m0.nstates == 0:
        raise DimensionError("modes have no states; PWASystem needs "
                             "nstates >= 1.")
    return modes


def check_regions(regions, nmodes, n):
    if isinstance(regions, Polyhedron):
        regions = [regions]
    regions = list(regions)
    if len(regions) != nmodes:
        raise DimensionError(
            f"got {len(regions)} regions for {nmodes} modes; give "
            "exactly one region per mode.")
    out = []
    for k, R in enumerate(regions):
        if not isinstance(R, Polyhedron):
            if isinstance(R, (tuple, list)) and len(R) == 2:
                try:
                    R = Polyhedron(R[0], R[1])
                except PWAError as err:
                    raise type(err)(f"region {k}: {err}") from None
            else:
                raise ModelError(
                    f"region {k} is a {type(R).__name__}; give a "
                    "Polyhedron or an (E, f) tuple meaning E x >= f.")
        if R.dim != n:
            raise DimensionError(
                f"region {k} lives in R^{R.dim} but the modes have "
                f"{n} states; give E with {n} columns.")
        out.append(R)
    for k, r in find_empty(out):
        raise RegionError(
            f"region {k} has no interior (Chebyshev radius "
            f"{r + 0.0:.3g}); it is empty or lower-dimensional. Check "
            "the sign convention E x >= f (not E x <= f).")
    adj = RegionAdjacency(out, tol=None, facets=False)
    for i, j, w in adj.overlaps:
        raise RegionError(
            f"regions {i} and {j} overlap (their intersection has "
            f"interior, e.g. the point {fmt_point(w)}); regions may share "
            "boundaries only.")
    return out, adj


def check_offsets(offsets, nmodes, n):
    if offsets is None:
        out = [np.zeros(n) for _ in range(nmodes)]
    else:
        if isinstance(offsets, np.ndarray) and offsets.ndim == 2:
            offsets = list(offsets)
        elif isinstance(offsets, np.ndarray) and offsets.ndim <= 1:
            offsets = [offsets]
        else:
            offsets = list(offsets)
        if len(offsets) != nmodes:
            raise DimensionError(
                f"got {len(offsets)} offsets for {nmodes} modes; give "
                f"one vector of length {n} per mode.")
        out = []
        for k, c in enumerate(offsets):
            c = real_array(f"offset {k} (mode {k})", c, error=ModelError)
            c = c.reshape(-1) if c.size == n else c
            if c.shape != (n,):
                raise DimensionError(
                    f"offset {k} (mode {k}) has shape {c.shape}; give a "
                    f"vector of length {n}.")
            if not np.all(np.isfinite(c)):
                raise ModelError(f"offset {k} (mode {k}) contains "
                                 "NaN/inf; give finite numbers.")
            out.append(c)
    for c in out:
        c.setflags(write=False)
    return out


def check_dmatrix(D, nmodes, n):
    """None, or one (n, q_i) matrix with orthonormal columns per mode."""
    if D is None:
        return None
    try:
        arr = np.asarray(D, dtype=float)
    except (TypeError, ValueError):
        arr = None                    # ragged: one matrix per mode
    if arr is not None and arr.ndim == 2:
        D = [arr] * nmodes
    elif arr is not None and arr.ndim == 3:
        D = list(arr)
    elif arr is not None:
        raise DimensionError(
            f"disturbance_matrix has shape {arr.shape}; give one n x q "
            f"matrix (n = {n}) or a list of one per mode.")
    else:
        D = list(D)
    if len(D) != nmodes:
        raise DimensionError(
            f"got {len(D)} disturbance matrices for {nmodes} modes; give "
            "one matrix (n x q) for every mode, or one per mode.")
    out = []
    for k, Dk in enumerate(D):
        Dk = real_array(f"disturbance_matrix of mode {k}", Dk,
                        error=ModelError)
        if Dk.ndim == 1 and Dk.size == n:
            Dk = Dk.reshape(n, 1)
        if Dk.ndim != 2 or Dk.shape[0] != n or not 1 <= Dk.shape[1] <= n:
            raise DimensionError(
                f"disturbance_matrix of mode {k} has shape "
                f"{Dk.shape}; give an n x q matrix with n = {n} rows "
                f"and 1 <= q <= {n} columns.")
        if not np.all(np.isfinite(Dk)):
            raise ModelError(f"disturbance_matrix of mode {k} contains "
                             "NaN/inf; give finite numbers.")
        q = Dk.shape[1]
        err = float(np.max(np.abs(Dk.T @ Dk - np.eye(q))))
        if err > ORTHONORMAL_TOL:
            raise ModelError(
                f"disturbance_matrix of mode {k} does not have "
                f"orthonormal columns (max |D'D - I| = {err:.3g} > "
                f"{ORTHONORMAL_TOL:g}); give an orthonormal basis of the "
                "disturbance directions, e.g. "
                "scipy.linalg.orth(D), and put the size into "
                "disturbance_bound.")
        Dk = Dk.copy()
        Dk.setflags(write=False)
        out.append(Dk)
    return out


def check_dbound(bound, nmodes, what="disturbance_bound"):
    if bound is None:
        out = np.zeros(nmodes)
    else:
        arr = np.array(bound, dtype=float)
        if arr.ndim == 0:
            arr = np.full(nmodes, float(arr))
        arr = arr.reshape(-1) if arr.ndim <= 1 else arr
        if arr.shape != (nmodes,):
            raise DimensionError(
                f"{what} has shape {np.shape(bound)}; give "
                f"a float or one bound per mode ({nmodes}).")
        if not np.all(np.isfinite(arr)):
            raise ModelError(f"{what} contains NaN/inf; give "
                             "finite bounds.")
        if np.any(arr < 0):
            k = int(np.argmax(arr < 0))
            raise ModelError(
                f"{what} of mode {k} is {arr[k]:g} < 0; "
                "bounds on ||w|| must be >= 0.")
        out = arr
    out.setflags(write=False)
    return out


#: Values of `PWASystem.linearization_method` besides None.
LINEARIZATION_METHODS = ("rigorous", "sampled")


def check_linearization_method(method):
    """``method`` if it is None, ``"rigorous"`` or ``"sampled"``, else
    `ModelError` (an extension beyond the paper: the hypotheses of
    issue 21).

    Examples
    --------
    >>> from ctrl_pwa.systems.pwa_checks import check_linearization_method
    >>> check_linearization_method("sampled")
    'sampled'
    """
    if method is None or (isinstance(method, str)
                          and method in LINEARIZATION_METHODS):
        return method
    raise ModelError(
        f"linearization_method must be None, 'rigorous' or 'sampled', got "
        f"{method!r}; say whether the disturbance bound is proven "
        "('rigorous') or estimated from samples ('sampled').")


def check_error_box(box, nmodes, size):
    """Per mode (lower, upper) of ``size`` entries each, lower <= upper,
    no NaN (infinite entries allowed), as a tuple of read-only arrays; None
    stays None (an extension beyond the paper: the error boxes of issue
    21).

    Examples
    --------
    >>> from ctrl_pwa.systems.pwa_checks import check_error_box
    >>> lo, hi = check_error_box([([0.0, -1.0], [1.0, float("inf")])], 1,
    ...                          2)[0]
    >>> lo.tolist(), hi.tolist()
    ([0.0, -1.0], [1.0, inf])
    """
    if box is None:
        return None
    try:
        rows = list(box)
    except TypeError:
        raise ModelError(f"error_box must be a list of (lower, upper) per "
                         f"mode, got {box!r}.") from None
    if len(rows) != nmodes:
        raise DimensionError(f"error_box has {len(rows)} entries; give one "
                             f"(lower, upper) per mode ({nmodes}).")
    out = []
    for i, row in enumerate(rows):
        try:
            lo, hi = row
        except (TypeError, ValueError):
            raise ModelError(f"error_box of mode {i} must be a pair "
                             f"(lower, upper), got {row!r}.") from None
        lo = real_array(f"error_box lower bound of mode {i}", lo).reshape(-1)
        hi = real_array(f"error_box upper bound of mode {i}", hi).reshape(-1)
        if lo.shape != (size,) or hi.shape != (size,):
            raise DimensionError(
                f"error_box of mode {i} has bounds of {lo.size} and "
                f"{hi.size} entries; give {size} (the states, then the "
                "inputs).")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise ModelError(f"error_box of mode {i} contains NaN; use "
                             "-inf/inf for no limit.")
        if np.any(lo > hi):
            k = int(np.argmax(lo > hi))
            raise ModelError(f"error_box of mode {i}: lower bound "
                             f"{lo[k]:g} > upper bound {hi[k]:g} in entry "
                             f"{k}; give lower <= upper.")
        lo.setflags(write=False)
        hi.setflags(write=False)
        out.append((lo, hi))
    return tuple(out)
