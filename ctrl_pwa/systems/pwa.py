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

import numpy as np
import control as ct

from .pwa_simulation import simulate_arguments, simulate_pwa

from ..errors import DimensionError, ModelError, OutsideDomainError
from ..config import get_default
from ..geometry.polyhedron import Polyhedron
from ..present.partition_plot import partition_figure
from .partition import PartitionReport, find_empty, find_gaps, find_overlaps
from .pwa_checks import (check_dbound, check_dmatrix, check_error_box,
                         check_linearization_method, check_modes,
                         check_offsets, check_regions, fmt_point)

__all__ = ["PWASystem"]

_log = logging.getLogger(__name__)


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
        modes = check_modes(modes)
        n, q, p = modes[0].nstates, modes[0].ninputs, modes[0].noutputs
        self._modes = modes
        self._As = [np.array(m.A, dtype=float) for m in modes]
        self._Bs = [np.array(m.B, dtype=float) for m in modes]
        self._Cs = [np.array(m.C, dtype=float) for m in modes]
        for M in self._As + self._Bs + self._Cs:
            M.setflags(write=False)
        self._regions, self._adjacency = self._check_regions(
            regions, len(modes), n)
        self._offsets = check_offsets(offsets, len(modes), n)
        self._dbound = check_dbound(disturbance_bound, len(modes))
        self._dmatrix = check_dmatrix(disturbance_matrix, len(modes), n)
        self._cperp = check_dbound(disturbance_remainder, len(modes),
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

    # -- validation (ctrl_pwa.systems.pwa_checks); a GriddedPWASystem builds
    # its regions from the grid instead
    _check_regions = staticmethod(check_regions)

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
        new._dmatrix = check_dmatrix(disturbance_matrix, self.nmodes,
                                     self.nstates)
        new._cperp = check_dbound(disturbance_remainder, self.nmodes,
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

    def modes_of(self, x, *, tol=None):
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
        inside = self._adjacency.contains_all(x, tol=tol)
        return np.flatnonzero(inside).tolist()

    def mode(self, x, *, tol=None, hint=None):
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
        k = self._adjacency.locate(x, tol=tol, hint=hint)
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
            f"state {fmt_point(x)}{when} lies in no region of {self.name}; the "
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
    def check(self, domain=None, *, tol=None):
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
            empty = [k for k, _ in find_empty(regions, tol)]
            overlaps = find_overlaps(regions, tol)
        gaps = []
        if domain is not None:
            if not isinstance(domain, Polyhedron):
                domain = Polyhedron(domain[0], domain[1])
            if domain.dim != self.nstates:
                raise DimensionError(
                    f"domain lives in R^{domain.dim} but {self.name} has "
                    f"{self.nstates} states.")
            gaps = find_gaps(domain, regions, tol)
        return PartitionReport(empty=empty, overlaps=overlaps, gaps=gaps,
                               domain=domain)

    # -- plotting -----------------------------------------------------------
    def plot_partition(self, ax=None, *, dims=(0, 1), bounds=None,
                       labels=True, index_base=1, **kwargs):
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
        return partition_figure(self, ax=ax, dims=dims, bounds=bounds,
                                labels=labels, index_base=index_base,
                                **kwargs)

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
        T, x0, inputs, disturbance = simulate_arguments(
            self, T, x0, inputs, disturbance, timepts=timepts,
            initial_state=initial_state, X0=X0, U=U, params=params,
            input_hold=input_hold)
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

