"""Continuous-time piecewise-affine (PWA) systems.

A `PWASystem` is the concrete system of the paper, eq. (1):

    dx/dt = A_i x + B_i u + c_i,  y = C_i x,  while x in X^i = {E_i x >= f_i},

for modes i = 0, ..., nmodes - 1 (the paper counts from 1).  The affine term
is split into a constant ``offsets[i]`` and an additive disturbance w(t)
whose Euclidean norm is bounded by ``disturbance_bound[i]`` (D8,
docs/decisions.md), so that the paper's c_i(t) is ``offsets[i] + w(t)``.  It also serves as the
PWA abstraction of paper eq. (3).
"""

import copy
import logging
from dataclasses import dataclass, field

import numpy as np
import control as ct

from .pwa_simulation import simulate_pwa

from ..errors import (DimensionError, ModelError, OutsideDomainError,
                     PWAError, RegionError, SignalError,
                     SimulationError, real_array)
from ..config import get_default
from ..geometry.adjacency import RegionAdjacency, RegionRows, candidate_pairs
from ..geometry.polyhedron import Polyhedron
from ..present.plotting import (BACKGROUND_GID, check_index_base,
                                control_plot, signal_label)
from ..simulation.signals import HOLDS, Signal, as_signal
from ..present.tables import partition_table

__all__ = ["PWASystem", "PartitionReport"]

#: Largest max |D'D - I| accepted for a disturbance matrix: far above
#: rounding (scipy.linalg.orth gives ~1e-15), far below anything that
#: would change a bound visibly.
ORTHONORMAL_TOL = 1e-9

_log = logging.getLogger(__name__)


# ---------------------------------------------------------------------------
# partition helpers (shared by the constructor and PWASystem.check)
# ---------------------------------------------------------------------------
def _find_empty(regions, tol=None):
    """Indices (and radii) of the regions without interior."""
    out = []
    for k, R in enumerate(regions):
        c, r = R.interior_witness(tol)
        if c is None:
            out.append((k, r))
    return out


def _find_overlaps(regions, tol=None):
    """Pairs (i, j, witness), i < j, whose intersection has interior.

    Only candidate pairs (outer intervals overlapping along every row
    direction, `ctrl_pwa.geometry.adjacency`) get an LP; the result is the one of
    an LP for every pair.
    """
    return RegionAdjacency(regions, tol, facets=False).overlaps


def _separated(P, Q, tol=None):
    """True when P and Q cannot share interior because their outer
    intervals along a common row direction overlap by at most ``tol``
    (no LP; see `ctrl_pwa.geometry.adjacency`).  False means "maybe"."""
    tol = get_default("polyhedron.interior_rtol", tol)
    rows = RegionRows([P, Q])
    return len(candidate_pairs(rows, tol)[0]) == 0


def _tighten(P):
    """P with only the tightest of each group of parallel rows of the same
    orientation (the others are implied), or None when two opposite rows
    leave no interior (an empty interval, decided without an LP)."""
    rows = RegionRows([P])
    keep = []
    best = {}
    for r in range(P.nconstraints):
        d = int(rows.row_dir[r])
        if d < 0:
            keep.append(r)
            continue
        k = (d, rows.row_sign[r] > 0)
        if k not in best or rows.row_off[r] > rows.row_off[best[k]]:
            best[k] = r
    for (d, pos), r in best.items():
        if pos and (d, False) in best:
            width = -rows.row_off[best[(d, False)]] - rows.row_off[r]
            if width <= 0:
                return None
    keep = sorted(keep + list(best.values()))
    return Polyhedron(P.E[keep], P.f[keep], dim=P.dim)


def _difference(P, Q, tol=None):
    """Pieces (closed polyhedra with interior) covering P minus Q.

    With Q = {E x >= f} of rows k = 0..b-1, the k-th piece is
    P and {E_l x >= f_l, l < k} and {E_k x <= f_k}; the pieces cover the
    closure of P \\ Q and intersect only on boundaries.
    """
    if _separated(P, Q, tol) or \
            P.intersect(Q).interior_witness(tol)[0] is None:
        return [P]                 # Q does not cut P: keep P whole
    pieces = []
    E, f = P.E, P.f
    for k in range(Q.nconstraints):
        rows_E = np.vstack([E, Q.E[:k], -Q.E[k:k + 1]])
        rows_f = np.concatenate([f, Q.f[:k], -Q.f[k:k + 1]])
        piece = _tighten(Polyhedron(rows_E, rows_f, dim=P.dim))
        if piece is not None and \
                piece.interior_witness(tol)[0] is not None:
            pieces.append(piece)
    return pieces


def _find_gaps(domain, regions, tol=None):
    """Witness points of the parts of ``domain`` covered by no region.

    Exact recursive polyhedral set difference ``domain - R_0 - R_1 - ...``,
    keeping only pieces with non-empty interior; one witness (Chebyshev
    centre) per remaining piece.
    """
    pieces = [domain] if domain.interior_witness(tol)[0] is not None \
        else []
    for R in regions:
        new = []
        for piece in pieces:
            new.extend(_difference(piece, R, tol))
        pieces = new
        if not pieces:
            break
    return [p.interior_witness(tol)[0] for p in pieces]


@dataclass
class PartitionReport:
    """Result of `PWASystem.check`: does the partition of paper eq. (1)
    consist of full-dimensional, non-overlapping regions covering a domain?

    Attributes
    ----------
    empty : list of int
        Regions without interior.
    overlaps : list of (int, int, ndarray)
        Region pairs ``(i, j)`` whose intersection has interior, with a
        witness point (Chebyshev centre of the intersection).
    gaps : list of ndarray
        Witness points of the domain covered by no region (one per piece of
        the uncovered set); empty when no domain was given.
    domain : Polyhedron or None
        The domain the gaps were computed in.

    Examples
    --------
    >>> import numpy as np, control as ct, ctrl_pwa as cp
    >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> sys = cp.PWASystem([m, m], [([[-1.0]], [1.0]), ([[1.0]], [2.0])])
    >>> rep = sys.check(domain=cp.Polyhedron([[1.0], [-1.0]], [-5.0, -5.0]))
    >>> rep.ok, len(rep.gaps), round(float(rep.gaps[0][0]), 6)
    (False, 1, 0.5)
    """

    empty: list = field(default_factory=list)
    overlaps: list = field(default_factory=list)
    gaps: list = field(default_factory=list)
    domain: object = None

    @property
    def ok(self):
        """True when there are no empty regions, overlaps or gaps."""
        return not (self.empty or self.overlaps or self.gaps)

    def __str__(self):
        if self.ok:
            tail = " covering the domain" if self.domain is not None else ""
            return f"PartitionReport: ok (no empty regions, no overlaps{tail})"
        lines = ["PartitionReport: problems found"]
        for k in self.empty:
            lines.append(f"  region {k} has no interior")
        for i, j, w in self.overlaps:
            lines.append(f"  regions {i} and {j} overlap, e.g. at "
                         f"{np.array2string(np.asarray(w), precision=4)}")
        for w in self.gaps:
            lines.append(f"  gap: no region contains "
                         f"{np.array2string(np.asarray(w), precision=4)}")
        return "\n".join(lines)

    def to_pandas(self):
        """One row per problem: ``problem`` ("empty", "overlap", "gap"),
        ``region``, ``other_region``, ``witness``
        (`ctrl_pwa.present.tables.to_pandas`): the partition check of the regions
        X_i of paper eq. (1) as a table.

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [1.0]), ([[1.0]], [2.0])])
        >>> sys.check().to_pandas().shape        # no domain: no gaps
        (0, 4)
        """
        return partition_table(self)


#: A polygon is degenerate (its label goes to the vertex mean) when its
#: area is below this fraction of max(1, max |vertex|)^2 (plotting only).
_DEGENERATE_AREA_RTOL = 1e-12


def _centroid(xy):
    """Area centroid of a polygon (vertex mean when degenerate)."""
    x, y = xy[:, 0], xy[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    scale = max(1.0, float(np.max(np.abs(xy)))) ** 2
    if abs(area) <= _DEGENERATE_AREA_RTOL * scale:
        return xy.mean(axis=0)
    return (np.sum((x + xn) * cross) / (6 * area),
            np.sum((y + yn) * cross) / (6 * area))


def _fmt(x):
    return np.array2string(np.asarray(x, dtype=float), precision=4,
                           separator=", ")


# ---------------------------------------------------------------------------
class PWASystem(ct.NonlinearIOSystem):
    """Continuous-time piecewise-affine system, paper eq. (1).

    dx/dt = A_i x + B_i u + c_i, y = C_i x while x is in the region
    X^i = {x : E_i x >= f_i}.  ``c_i`` is the constant ``offsets[i]``; the
    additive disturbance w(t) with ||w(t)|| <= ``disturbance_bound[i]``
    (Euclidean, D8 in docs/decisions.md) is given to `simulate`
    separately.

    It is a `control.NonlinearIOSystem`, so
    ``control.input_output_response(sys, T, U, X0)`` works: the right-hand
    side picks the mode with `mode` at every evaluation (no event handling;
    use `simulate` for accurate switching and sliding).

    Parameters
    ----------
    modes : list of control.StateSpace
        Continuous-time modes (A_i, B_i, C_i) with D_i == 0, all of the same
        size (states, inputs, outputs).
    regions : list of Polyhedron or (E, f) tuples
        One region per mode, in R^nstates, each with non-empty interior;
        regions may share boundaries but may not overlap.
    offsets : list of array_like (nstates,), optional
        Constant affine terms c_i (default zeros).
    disturbance_bound : float or sequence of float, optional
        Bound on the Euclidean norm of the additive disturbance in each mode
        (default 0).  Stored as an ndarray of shape (nmodes,).  With a
        ``disturbance_matrix`` D it bounds ||c|| in w = D c + r.
    disturbance_matrix : array_like (n, q) or list of them, optional
        Structured disturbance (an extension beyond the paper, see
        docs/theory/structured.md): the disturbance of mode i is
        w(t) = D_i c(t) + r(t) with ||c(t)|| <= ``disturbance_bound[i]`` and
        ||r(t)|| <= ``disturbance_remainder[i]``, i.e.
        dx/dt = A_i x + B_i u + c_i + D_i c + r.  One matrix for every
        mode, or one per mode; each must have orthonormal columns
        (D_i' D_i = I, 1 <= q <= n).  Default None: D_i = I (the paper's
        unstructured disturbance; every result is the same as without it).
    disturbance_remainder : float or sequence of float, optional
        Bound c_perp on ||r(t)||, the part of the model error outside
        range D_i (default 0).  Needs ``disturbance_matrix``.
    name : str, optional
        System name (python-control).
    error_box : sequence of (lower, upper), optional
        Per mode, the box in (x, u) (n + p entries: the states, then the
        inputs; ``-inf``/``inf`` for no limit) in which the mode's
        disturbance bound holds, e.g. where a linearisation error was
        bounded (an extension beyond the paper, issue 21).
        `pwa_from_nonlinear` sets it from each cell's error box.  The
        planner keeps the concrete state and the interface's input in it,
        with the certified error bound as margin, and ``simulate(plant=)``
        warns (`HypothesisWarning`) when a run leaves it.  Default None:
        the model holds everywhere (the paper's cases).
    linearization_method : {None, "rigorous", "sampled"}
        How the disturbance bound was obtained: ``"rigorous"`` (a proven
        bound), ``"sampled"`` (an estimate from samples, not a proof) or
        None (given with the model).  Set by `pwa_from_nonlinear`; named in
        `Plan.guarantee`.

    Attributes
    ----------
    modes : list of control.StateSpace
    regions : list of Polyhedron
    offsets : list of ndarray (nstates,)
    disturbance_bound : ndarray (nmodes,)
    disturbance_matrix : list of ndarray (n, q_i), or None
    disturbance_remainder : ndarray (nmodes,)
    error_box : tuple of (ndarray, ndarray) or None
    linearization_method : str or None
    is_structured : bool
    nmodes, nstates, ninputs, noutputs : int
    As, Bs, Cs : list of ndarray
        The mode matrices; ``A(i)``, ``B(i)``, ``C(i)`` return one.
    is_cone : bool
        Every region is a cone (all f_i == 0, the paper's index set I_0).

    Raises
    ------
    ModelError
        Non-StateSpace, discrete-time, non-strictly-proper mode, NaN/inf data.
    DimensionError
        Sizes that do not agree.
    RegionError
        A region without interior, or two overlapping regions.

    Examples
    --------
    Two modes on the half-lines x <= 0 and x >= 0:

    >>> import numpy as np, control as ct, ctrl_pwa as cp
    >>> m0 = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> m1 = ct.ss([[-2.0]], [[1.0]], [[2.0]], [[0.0]])
    >>> sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])],
    ...                    offsets=[[1.0], [0.0]], name="half")
    >>> sys.nmodes, sys.nstates, sys.ninputs, sys.noutputs, sys.is_cone
    (2, 1, 1, 1, True)
    >>> sys.mode([-3.0]), sys.mode([2.0])
    (0, 1)
    >>> resp = ct.input_output_response(sys, np.linspace(0, 5, 51), 0, [2.0])
    >>> round(float(resp.states[0, -1]), 4)     # x = 2 exp(-2 t)
    0.0001
    """

    def __init__(self, modes, regions, offsets=None, disturbance_bound=None,
                 name=None, *, disturbance_matrix=None,
                 disturbance_remainder=None, error_box=None,
                 linearization_method=None):
        modes = self._check_modes(modes)
        n, q, p = modes[0].nstates, modes[0].ninputs, modes[0].noutputs
        self._modes = modes
        self._As = [np.array(m.A, dtype=float) for m in modes]
        self._Bs = [np.array(m.B, dtype=float) for m in modes]
        self._Cs = [np.array(m.C, dtype=float) for m in modes]
        for M in self._As + self._Bs + self._Cs:
            M.setflags(write=False)
        self._regions, self._adjacency = self._check_regions(
            regions, len(modes), n)
        self._offsets = self._check_offsets(offsets, len(modes), n)
        self._dbound = self._check_dbound(disturbance_bound, len(modes))
        self._dmatrix = self._check_dmatrix(disturbance_matrix, len(modes),
                                            n)
        self._cperp = self._check_dbound(disturbance_remainder, len(modes),
                                         "disturbance_remainder")
        if self._dmatrix is None and np.any(self._cperp > 0):
            raise ModelError(
                "disturbance_remainder bounds the part of the disturbance "
                "outside range D, but no disturbance_matrix was given; give "
                "disturbance_matrix=D, or add the remainder to "
                "disturbance_bound.")
        self._ebox = check_error_box(error_box, len(modes), n + q)
        self._lin_method = check_linearization_method(linearization_method)
        super().__init__(self._updfcn, self._outfcn, inputs=q, outputs=p,
                         states=n, name=name, dt=0)
        #: What `simulate` checks once and reuses (its modes and regions
        #: are read-only): see `ctrl_pwa.systems.pwa_simulation.simulation_model`.
        self.simulation_cache = {}

    # -- validation -------------------------------------------------------
    @staticmethod
    def _check_modes(modes):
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

    @staticmethod
    def _check_regions(regions, nmodes, n):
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
        for k, r in _find_empty(out):
            raise RegionError(
                f"region {k} has no interior (Chebyshev radius "
                f"{r + 0.0:.3g}); it is empty or lower-dimensional. Check "
                "the sign convention E x >= f (not E x <= f).")
        adj = RegionAdjacency(out, None, facets=False)
        for i, j, w in adj.overlaps:
            raise RegionError(
                f"regions {i} and {j} overlap (their intersection has "
                f"interior, e.g. the point {_fmt(w)}); regions may share "
                "boundaries only.")
        return out, adj

    @staticmethod
    def _check_offsets(offsets, nmodes, n):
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

    @staticmethod
    def _check_dmatrix(D, nmodes, n):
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

    @staticmethod
    def _check_dbound(bound, nmodes, what="disturbance_bound"):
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

    # -- attributes -------------------------------------------------------
    @property
    def modes(self):
        """The modes (A_i, B_i, C_i), list of `control.StateSpace`."""
        return list(self._modes)

    @property
    def regions(self):
        """The regions X^i = {E_i x >= f_i}, list of `Polyhedron`."""
        return list(self._regions)

    @property
    def offsets(self):
        """Constant affine terms c_i, list of ndarray (nstates,)."""
        return list(self._offsets)

    @property
    def disturbance_bound(self):
        """Euclidean bounds on the additive disturbance, ndarray (nmodes,)."""
        return self._dbound

    @property
    def disturbance_matrix(self):
        """The disturbance directions D_i (list of ndarray (n, q_i), one per
        mode), or None for the unstructured model D_i = I."""
        return None if self._dmatrix is None else list(self._dmatrix)

    @property
    def disturbance_remainder(self):
        """Bounds c_perp on the disturbance outside range D_i, ndarray
        (nmodes,) (zeros without a ``disturbance_matrix``)."""
        return self._cperp

    @property
    def error_box(self):
        """Per mode, the box ``(lower, upper)`` in (x, u) where the mode's
        disturbance bound holds (tuple of read-only ndarrays of n + p
        entries), or None: everywhere.  An extension beyond the paper
        (issue 21); see the constructor."""
        return self._ebox

    @property
    def linearization_method(self):
        """``"rigorous"``, ``"sampled"`` or None: how the disturbance bound
        was obtained (see the constructor)."""
        return self._lin_method

    def with_disturbance_matrix(self, disturbance_matrix,
                                disturbance_remainder=None):
        """A copy of this system (of the same class, with all its other
        data) whose disturbance is structured: w = D_i c + r with
        ||c|| <= ``disturbance_bound[i]`` and ||r|| <= c_perp_i (an
        extension beyond the paper, docs/theory/structured.md).

        Parameters
        ----------
        disturbance_matrix : array_like (n, q) or list of them
            As for the constructor; None gives the unstructured model.
        disturbance_remainder : float or sequence of float, optional
            As for the constructor.

        Returns
        -------
        PWASystem

        Examples
        --------
        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[0.0, 1.0], [-1.0, -1.0]], [[0.0], [1.0]],
        ...           [[1.0, 0.0]], 0)
        >>> sys = cp.PWASystem([m], [([[1.0, 0.0]], [-10.0])],
        ...                    disturbance_bound=0.1)
        >>> s2 = sys.with_disturbance_matrix([[0.0], [1.0]])
        >>> s2.is_structured, sys.is_structured
        (True, False)
        >>> s2.disturbance_matrix[0].ravel().tolist()
        [0.0, 1.0]
        """
        new = copy.copy(self)
        new._dmatrix = self._check_dmatrix(disturbance_matrix, self.nmodes,
                                           self.nstates)
        new._cperp = self._check_dbound(disturbance_remainder, self.nmodes,
                                        "disturbance_remainder")
        if new._dmatrix is None and np.any(new._cperp > 0):
            raise ModelError(
                "disturbance_remainder needs a disturbance_matrix; give "
                "one, or add the remainder to disturbance_bound.")
        return new

    @property
    def is_structured(self):
        """True when a ``disturbance_matrix`` was given."""
        return self._dmatrix is not None

    @property
    def nmodes(self):
        """Number of modes."""
        return len(self._modes)

    @property
    def As(self):
        """State matrices A_i, list of ndarray (nstates, nstates)."""
        return list(self._As)

    @property
    def Bs(self):
        """Input matrices B_i, list of ndarray (nstates, ninputs)."""
        return list(self._Bs)

    @property
    def Cs(self):
        """Output matrices C_i, list of ndarray (noutputs, nstates)."""
        return list(self._Cs)

    def A(self, i):
        """State matrix A_i of mode ``i`` (paper eq. (1)).

        Parameters
        ----------
        i : int
            Mode index (0-based).

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m0 = ct.ss([[-1.0]], [[2.0]], [[3.0]], [[0.0]])
        >>> m1 = ct.ss([[-4.0]], [[5.0]], [[6.0]], [[0.0]])
        >>> sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> sys.A(1).tolist(), sys.B(1).tolist(), sys.C(0).tolist()
        ([[-4.0]], [[5.0]], [[3.0]])
        """
        return self._As[i]

    def B(self, i):
        """Input matrix B_i of mode ``i`` (paper eq. (1)).

        Parameters
        ----------
        i : int
            Mode index (0-based).

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m0 = ct.ss([[-1.0]], [[2.0]], [[3.0]], [[0.0]])
        >>> m1 = ct.ss([[-4.0]], [[5.0]], [[6.0]], [[0.0]])
        >>> sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> sys.A(1).tolist(), sys.B(1).tolist(), sys.C(0).tolist()
        ([[-4.0]], [[5.0]], [[3.0]])
        """
        return self._Bs[i]

    def C(self, i):
        """Output matrix C_i of mode ``i`` (paper eq. (1)).

        Parameters
        ----------
        i : int
            Mode index (0-based).

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m0 = ct.ss([[-1.0]], [[2.0]], [[3.0]], [[0.0]])
        >>> m1 = ct.ss([[-4.0]], [[5.0]], [[6.0]], [[0.0]])
        >>> sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> sys.A(1).tolist(), sys.B(1).tolist(), sys.C(0).tolist()
        ([[-4.0]], [[5.0]], [[3.0]])
        """
        return self._Cs[i]

    @property
    def is_cone(self):
        """True when every region is a cone (all f_i == 0, index set I_0)."""
        return all(R.is_cone for R in self._regions)

    # -- modes ------------------------------------------------------------
    def _as_state(self, x):
        x = np.asarray(x, dtype=float).reshape(-1) \
            if np.size(x) == self.nstates else np.asarray(x, dtype=float)
        if x.shape != (self.nstates,):
            raise DimensionError(
                f"state has shape {x.shape}; {self.name} has "
                f"{self.nstates} states.")
        return x

    def modes_of(self, x, tol=None):
        """All regions containing ``x`` (several on shared boundaries).

        Membership as in `Polyhedron.contains` (regions of paper eq.
        (1)).

        Parameters
        ----------
        x : array_like (nstates,)
            The state.
        tol : float, optional
            Relative membership tolerance (`Polyhedron.contains`); default
            ``defaults['polyhedron.contains_rtol']``, read at call time.

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> sys.modes_of([0.0]), sys.modes_of([1.0])
        ([0, 1], [1])
        """
        x = self._as_state(x)
        return np.flatnonzero(self._adjacency.contains_all(x, tol)).tolist()

    def mode(self, x, tol=None, hint=None):
        """Index of the first region of paper eq. (1) containing ``x``.

        On a boundary shared by several regions the lowest index is
        returned; the hybrid simulator (`simulate`) instead chooses the next
        mode by the direction of the vector field.  All regions are tested
        in one vectorised pass over their stacked rows; with ``hint`` (a
        mode to try first, e.g. the current one) ``hint`` and its
        neighbours (`neighbors`) are tried first, so the cost of a lookup
        near ``hint`` does not grow with the number of modes.
        A point in no region
        but in a gap that `check` does not report (closer to a region than
        ``polyhedron.interior_rtol * max(1, ||x||)``) belongs to the
        nearest such region, as in `simulate`: one tolerance policy.

        Parameters
        ----------
        x : array_like (nstates,)
        tol : float, optional
            Relative membership tolerance (`Polyhedron.contains`); default
            ``defaults["polyhedron.contains_rtol"]``, read at call time.
        hint : int, optional
            Return ``hint`` if its region contains ``x``, else the
            lowest-index neighbour of ``hint`` containing ``x``, else the
            lowest index (see `RegionAdjacency.locate`).

        Raises
        ------
        OutsideDomainError
            No region contains ``x``; ``.state`` holds ``x`` and the message
            names the nearest region and its most violated row.
        DimensionError
            ``hint`` is not a mode.

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[1.0], [-1.0]], [-1.0, 0.0]),
        ...                             ([[1.0], [-1.0]], [0.0, -1.0])])
        >>> sys.mode([-0.5]), sys.mode([0.0]), sys.mode([0.5])
        (0, 0, 1)
        >>> try:
        ...     sys.mode([3.0])
        ... except cp.OutsideDomainError as err:
        ...     print(err.state)
        [3.]
        """
        x = self._as_state(x)
        hint = self._check_hint(hint)
        k = self._adjacency.locate(x, tol, hint)
        if k is not None:
            return k
        gap = get_default("polyhedron.interior_rtol") * max(
            1.0, float(np.linalg.norm(x)))
        best = None
        for k, R in enumerate(self._regions):
            rn = np.where(R._row_norms > 0, R._row_norms, 1.0)
            viol = float(np.max(-R.slack(x) / rn, initial=0.0))
            if viol <= gap and (best is None or viol < best[0]):
                best = (viol, k)
        if best is not None:
            return best[1]
        raise self._outside_error(x)

    def _check_hint(self, hint):
        """``hint`` of `mode` as an int mode index (None stays None)."""
        if hint is None:
            return None
        hint = int(hint)
        if not 0 <= hint < self.nmodes:
            raise DimensionError(
                f"hint {hint} is not a mode of {self.name}; it has "
                f"modes 0..{self.nmodes - 1}.")
        return hint

    @property
    def adjacency(self):
        """The `~ctrl_pwa.geometry.adjacency.RegionAdjacency` of the regions,
        computed once (an extension beyond the paper, for partitions with
        many regions X^i of paper eq. (1)).

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> sys.adjacency.facets
        [(0, 1)]
        """
        return self._adjacency

    def neighbors(self, i):
        """Modes whose regions share a facet with region ``i`` of paper eq.
        (1) (sorted; from `adjacency`, computed once).

        Parameters
        ----------
        i : int
            Mode index (0-based).

        Returns
        -------
        list of int

        Raises
        ------
        DimensionError
            ``i`` is not a mode.

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m] * 3, [([[-1.0]], [0.0]),
        ...                              ([[1.0], [-1.0]], [0.0, -1.0]),
        ...                              ([[1.0]], [1.0])])
        >>> sys.neighbors(1), sys.neighbors(2)
        ([0, 2], [1])
        """
        i = int(i)
        if not 0 <= i < self.nmodes:
            raise DimensionError(
                f"mode {i} does not exist; {self.name} has modes 0.."
                f"{self.nmodes - 1}.")
        return self._adjacency.neighbors(i)

    def _outside_error(self, x, time=None):
        best = None
        for k, R in enumerate(self._regions):
            s = R.slack(x)
            viol = -s / R._scale(x)
            r = int(np.argmax(viol))
            if best is None or viol[r] < best[0]:
                best = (float(viol[r]), k, r, float(-s[r]))
        _, k, r, v = best
        when = "" if time is None else f" at t={time:.6g}"
        return OutsideDomainError(
            f"state {_fmt(x)}{when} lies in no region of {self.name}; the "
            f"nearest is region {k}, whose row {r} (E x >= f) is violated "
            f"by {v:.3g}. Keep the state inside the partition or add a "
            "region.", state=x.copy(), time=time)

    # -- python-control callbacks ----------------------------------------
    def _updfcn(self, t, x, u, params):
        x = np.asarray(x, dtype=float).reshape(-1)
        try:
            i = self.mode(x)
        except OutsideDomainError as err:
            raise self._outside_error(x, time=float(t)) from err
        u = np.asarray(u, dtype=float).reshape(-1)
        return self._As[i] @ x + self._Bs[i] @ u + self._offsets[i]

    def _outfcn(self, t, x, u, params):
        x = np.asarray(x, dtype=float).reshape(-1)
        try:
            i = self.mode(x)
        except OutsideDomainError as err:
            raise self._outside_error(x, time=float(t)) from err
        return self._Cs[i] @ x

    # -- partition check ---------------------------------------------------
    def check(self, domain=None, tol=None):
        """Check the partition: empty regions, overlaps and gaps.

        The regions X^i of paper eq. (1) should be full-dimensional,
        overlap at most on boundaries and cover the state space (or a
        ``domain``).  Gaps are computed exactly, by the recursive polyhedral
        set difference ``domain - X^0 - X^1 - ...`` keeping pieces with
        non-empty interior.

        Parameters
        ----------
        domain : Polyhedron or (E, f), optional
            Set that the regions should cover (e.g. ``Polyhedron.universe(n)``
            or a box).  None skips the gap check.
        tol : float, optional
            Interior tolerance; default ``defaults["polyhedron.interior_rtol"]``
            (`~ctrl_pwa.tolerances.INTERIOR_RTOL`).  Gaps narrower than
            that are not reported, and `simulate` and `mode` bridge them
            (one tolerance policy, see the simulation semantics in
            docs/decisions.md).

        Returns
        -------
        PartitionReport

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> rep = sys.check(domain=cp.Polyhedron.universe(1))
        >>> rep.ok
        True
        >>> print(rep)
        PartitionReport: ok (no empty regions, no overlaps covering the domain)
        """
        tol = get_default("polyhedron.interior_rtol", tol)
        regions = self._regions
        if tol == self._adjacency.tol:
            # what the constructor checked with this tolerance
            empty, overlaps = [], list(self._adjacency.overlaps)
        else:
            empty = [k for k, _ in _find_empty(regions, tol)]
            overlaps = _find_overlaps(regions, tol)
        gaps = []
        if domain is not None:
            if not isinstance(domain, Polyhedron):
                domain = Polyhedron(domain[0], domain[1])
            if domain.dim != self.nstates:
                raise DimensionError(
                    f"domain lives in R^{domain.dim} but {self.name} has "
                    f"{self.nstates} states.")
            gaps = _find_gaps(domain, regions, tol)
        return PartitionReport(empty=empty, overlaps=overlaps, gaps=gaps,
                               domain=domain)

    # -- plotting -----------------------------------------------------------
    def plot_partition(self, ax=None, dims=(0, 1), bounds=None, labels=True,
                       index_base=1, **kwargs):
        """Draw the regions X^i of paper eq. (1) projected on ``dims``.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Defaults to ``plt.gca()``.
        dims : (int, int)
            State coordinates to draw.
        bounds : ((xlo, xhi), (ylo, yhi)) or (lo, hi) box, optional
            Window used to clip unbounded regions.  A pair of pairs is
            always read as the window of ``dims`` (other coordinates are
            clipped to a wide range; for n == 1 the second pair sets the
            y-limits).  Otherwise ``(lo, hi)`` with scalars or arrays of
            length n is passed to `Polyhedron.plot` as ``box``.  Default:
            the default box of `Polyhedron.plot`.
        labels : bool
            Write the region number at the centroid of its clipped drawing.
        index_base : {1, 0}
            Region numbers 1-based as in the paper (default; region
            ``regions[0]`` is labelled "1") or 0-based as in the code.
        **kwargs
            Passed to `Polyhedron.plot` (matplotlib Polygon).

        Returns
        -------
        control.ControlPlot
            ``cplt.axes[0, 0]`` is the axes drawn on.

        Examples
        --------
        >>> import matplotlib; matplotlib.use("Agg")
        >>> import matplotlib.pyplot as plt
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> fig, ax = plt.subplots()
        >>> cplt = sys.plot_partition(ax=ax, bounds=((-2, 2), (-1, 1)))
        >>> len(ax.patches), [t.get_text() for t in ax.texts]
        (2, ['1', '2'])
        >>> isinstance(cplt, ct.ControlPlot), cplt.axes[0, 0] is ax
        (True, True)
        >>> ax.get_xlabel()                   # the state's signal name
        'state x[0]'
        """
        import matplotlib.pyplot as plt
        base = check_index_base(index_base)
        if ax is None:
            ax = plt.gca()
        n = self.nstates
        box = None
        if bounds is not None:
            b = [np.asarray(v, dtype=float) for v in bounds] \
                if np.ndim(bounds) >= 1 and len(bounds) == 2 else None
            if b is not None and all(v.shape == (2,) for v in b) and \
                    not (n != 2 and all(v.shape == (n,) for v in b)):
                # a window ((xlo, xhi), (ylo, yhi)) for dims
                wide = 1e3 * max(10.0, float(np.max(np.abs(b))))
                lo, hi = np.full(n, -wide), np.full(n, wide)
                ds = tuple(dims)[:1] if n == 1 else tuple(dims)
                for d, v in zip(ds, b):
                    lo[d], hi[d] = v[0], v[1]
                box = (lo, hi)
                if n == 1:
                    ax.set_ylim(*b[1])
            else:
                box = bounds
        colors = plt.get_cmap("Pastel1").colors + \
            plt.get_cmap("Pastel2").colors
        for k, R in enumerate(self._regions):
            opts = dict(facecolor=colors[k % len(colors)], alpha=0.8,
                        edgecolor="0.3", linestyle="--", linewidth=1.0,
                        gid=BACKGROUND_GID)
            opts.update(kwargs)
            artist = R.plot(ax=ax, dims=dims, box=box, **opts)
            if labels and artist is not None:
                xy = np.asarray(artist.get_xy(), dtype=float)
                if len(xy) > 1 and np.allclose(xy[0], xy[-1]):
                    xy = xy[:-1]
                cx, cy = _centroid(xy)
                ax.text(cx, cy, str(k + base), ha="center", va="center",
                        transform=artist.get_transform())
        # axes without labels get the state names (python-control's
        # signal names) of the coordinates drawn
        d = tuple(dims)
        if not ax.get_xlabel():
            ax.set_xlabel(f"state {signal_label(self, 'state', d[0])}")
        if n > 1 and len(d) > 1 and not ax.get_ylabel():
            ax.set_ylabel(f"state {signal_label(self, 'state', d[1])}")
        return control_plot(ax, [])

    # -- simulation ---------------------------------------------------------
    def simulate(self, T=None, x0=None, inputs=None, disturbance=None, *,
                 timepts=None, initial_state=None, X0=None, U=None,
                 params=None, input_hold="linear", **solver_opts):
        """Event-based hybrid simulation of paper eq. (1).

        dx/dt = A_i x + B_i u(t) + c_i + w(t, x) while x is in X^i, with
        exact switching: each mode segment is integrated as
        `control.input_output_response` integrates it (the same scipy
        solver; ``lean=False`` calls it), with terminal events on the
        region rows, the switching time is refined to within ``event_tol`` and the
        next mode is chosen by the direction of the vector field (not by the
        region index, unlike `mode`).  Delegates to
        `ctrl_pwa.systems.pwa_simulation.simulate_pwa`.

        The keywords of `control.input_output_response` work with the same
        meanings (``timepts``/``T``, ``inputs``/``U``,
        ``initial_state``/``X0``, ``params``), so
        ``sys.simulate(timepts=t, inputs=u, initial_state=x0)`` is the
        event-based counterpart of ``ct.input_output_response(sys, t, u,
        x0)``; see the docs page "Coming from python-control".

        Parameters
        ----------
        T, timepts : float or array_like
            Final time (start at 0), or output times (``T[0]`` ..
            ``T[-1]``).  Give one of the two.
        x0, initial_state, X0 : array_like (nstates,), optional
            Initial state (must lie in some region); default 0, as in
            python-control.  Give at most one of the three.
        inputs, U : None, scalar, array, callable f(t) or (times, values)
            Input u (zeros by default).  As in python-control, an array of
            shape ``(ninputs, len(timepts))`` (or ``(len(timepts),)`` for
            one input) holds samples of u at ``timepts``; a vector of
            ``ninputs`` entries is a constant input.
        disturbance : None, array, callable f(t) or f(t, x), or samples
            Additive disturbance w in the state equation.
        params : dict, optional
            Parameter values of the update function, as in python-control.
            The dynamics of a PWASystem have no parameters, so only None
            or ``{}`` is accepted (python-control would silently ignore
            unknown names).
        input_hold : {"linear", "zoh"}
            How samples are interpolated: linearly, as python-control does
            (default), or held piecewise constant (``"zoh"``, the behaviour
            of ctrl_pwa 0.1.0).  Applies to sampled inputs and
            disturbances; every sample time ends an integration segment
            in both cases.
        **solver_opts
            ``event_tol`` (switching-time accuracy, default
            `~ctrl_pwa.tolerances.EVENT_TOL`), ``max_switches`` (default
            1000; reaching it stops with `SwitchingLimitWarning`),
            ``sliding`` ("filippov": continue on the facet with Filippov's
            convex combination, or "stop"), ``outside`` ("raise":
            `OutsideDomainError`, or "stop": end the run and keep the data),
            ``method``, ``rtol``, ``atol``, ``max_step`` (passed to
            `scipy.integrate.solve_ivp`).

        Returns
        -------
        HybridResponse
            A `control.TimeResponseData` with extra ``active_modes``,
            ``switches``, ``sliding_intervals``, ``sliding`` and
            ``status``.

        Raises
        ------
        SimulationError
            A name and its alias both given, no time given, or ``params``
            that the system does not have.

        Examples
        --------
        A 1-D system driven from x = -1 across x = 0 by a constant input:

        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> m0 = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> m1 = ct.ss([[0.0]], [[2.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
        >>> resp = sys.simulate(2.0, [-1.0], inputs=1.0)
        >>> len(resp.switches), resp.switches[0].to_mode
        (1, 1)
        >>> round(float(resp.switches[0].time), 6)
        1.0
        >>> round(float(resp.states[0, -1]), 6)
        2.0

        python-control's names, and a ramp u = t sampled at ``timepts``
        (interpolated linearly, as `control.input_output_response` does)
        on x' = u:

        >>> one = cp.PWASystem([m0], [cp.Polyhedron.universe(1)])
        >>> t = np.linspace(0.0, 2.0, 5)
        >>> r = one.simulate(timepts=t, U=t, X0=[-1.0])
        >>> io = ct.input_output_response(one, t, t, [-1.0])
        >>> round(float(r.states[0, -1]), 6), round(float(io.states[0, -1]), 6)
        (1.0, 1.0)
        >>> z = one.simulate(timepts=t, U=t, X0=[-1.0], input_hold="zoh")
        >>> round(float(z.states[0, -1]), 6)
        0.5
        """
        tname = "T" if timepts is None else "timepts"
        T = _one_of("the time", T=T, timepts=timepts)
        if T is None:
            raise SimulationError(
                "simulate() needs the time: a final time or output times, "
                "as T (positional) or timepts=.")
        x0 = _one_of("the initial state", x0=x0, initial_state=initial_state,
                     X0=X0)
        if x0 is None:
            x0 = np.zeros(self.nstates)          # python-control's default
        inputs = _one_of("the input", inputs=inputs, U=U)
        if params is not None:
            extra = sorted(set(dict(params)) - set(self.params))
            if extra:
                raise SimulationError(
                    f"params {extra} are not parameters of PWASystem "
                    f"'{self.name}': its dynamics A_i x + B_i u + c_i have "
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
            N, m = tarr.size, self.ninputs
            if arr.shape == (m, N) or (m == 1 and arr.shape == (N,)):
                # python-control's layout: u sampled at timepts
                inputs = Signal((tarr, arr.reshape(m, N).T), m, "inputs",
                                hold=input_hold)
        # (times, values) samples: Signal's own default is "linear"
        if _is_samples(inputs) and input_hold != "linear":
            inputs = as_signal(inputs, self.ninputs, "inputs",
                               hold=input_hold)
        if _is_samples(disturbance) and input_hold != "linear":
            disturbance = as_signal(disturbance, self.nstates, "disturbance",
                                    allow_state=True, hold=input_hold)
        resp = simulate_pwa(self, T, x0, inputs=inputs,
                            disturbance=disturbance, **solver_opts)
        if _log.isEnabledFor(logging.INFO) and hasattr(resp, "stats"):
            _log.info("simulated %s to t = %.6g: %s, %d switches, %s "
                      "segments", self.name, float(resp.time[-1]),
                      resp.status, len(resp.switches),
                      resp.stats.get("segments", "?"))
        return resp

    # -- printing -----------------------------------------------------------
    def __repr__(self):
        return (f"PWASystem(name={self.name!r}, nmodes={self.nmodes}, "
                f"nstates={self.nstates}, ninputs={self.ninputs}, "
                f"noutputs={self.noutputs})")

    def __str__(self):
        lines = [f"PWASystem {self.name}: {self.nmodes} modes, "
                 f"{self.nstates} states, {self.ninputs} inputs, "
                 f"{self.noutputs} outputs"
                 f"{', conic partition' if self.is_cone else ''}"]
        for k, R in enumerate(self._regions):
            lines.append(
                f"  mode {k}: region with {R.nconstraints} constraints, "
                f"||c|| = {np.linalg.norm(self._offsets[k]):.3g}, "
                f"||w|| <= {self._dbound[k]:.3g}"
                + ("" if self._dmatrix is None else
                   f" along {self._dmatrix[k].shape[1]} directions D, "
                   f"remainder <= {self._cperp[k]:.3g}"))
        return "\n".join(lines)


#: Values of `PWASystem.linearization_method` besides None.
LINEARIZATION_METHODS = ("rigorous", "sampled")


def check_linearization_method(method):
    """``method`` if it is None, ``"rigorous"`` or ``"sampled"``, else
    `ModelError` (an extension beyond the paper: the hypotheses of
    issue 21).

    Examples
    --------
    >>> from ctrl_pwa.systems.pwa import check_linearization_method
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
    >>> from ctrl_pwa.systems.pwa import check_error_box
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
