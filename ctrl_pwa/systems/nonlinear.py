"""From a nonlinear model dx/dt = f(x, u) to a PWA model on a box grid.

The paper motivates PWA systems as approximations of nonlinear ones on a
partition, with the affine term c_i(t) of paper eq. (1) covering the
approximation error.  `pwa_from_nonlinear` builds that approximation
(an extension beyond the paper; the derivation is on the docs page
"From a nonlinear model", ``docs/theory.md``):

* the state space is gridded by boxes in chosen coordinates (``edges``);
* on each cell, f is linearised at the cell centre (x_i, u_i):
  A_i = df/dx, B_i = df/du, offset_i = f(x_i, u_i) - A_i x_i - B_i u_i;
* the linearisation error over the cell and the input range,
  ||f(x, u) - (A_i x + B_i u + offset_i)||, is bounded either
  rigorously from a bound H on the second derivatives (Taylor's theorem:
  0.5 H r^2, r the largest distance from the centre in (x, u)), or by a
  sampled estimate (clearly labelled as such), and enters the PWA
  system's ``disturbance_bound``.

The result is a `GriddedPWASystem` (a `~ctrl_pwa.PWASystem` whose regions
are the grid's boxes) with a ``linearization`` report.
"""

import itertools
from dataclasses import dataclass, field

import numpy as np
import control as ct

from ..geometry.adjacency import RegionAdjacency
from ..cluster import as_client, chunks_for, map_chunks
from ..config import get_default
from ..errors import (DimensionError, LinearizationError, ModelError,
                     OutsideDomainError)
from ..geometry.polyhedron import Polyhedron
from ..simulation.integrator import io_output, io_rhs
from .pwa import PWASystem

__all__ = ["pwa_from_nonlinear", "GriddedPWASystem", "Linearization",
           "CellLinearization", "SAMPLED_SAFETY", "SAMPLES_PER_CELL"]

#: Default safety factor of the sampled error estimate: the estimate is
#: ``SAMPLED_SAFETY * (largest error seen at the samples)``.
SAMPLED_SAFETY = 2.0

#: Default number of quasi-random (scrambled Halton) samples per cell of
#: the sampled error estimate, in addition to the corners of the cell's
#: (x, u) box.
SAMPLES_PER_CELL = 128

#: An entry of a numerical Jacobian with |J| <= JACOBIAN_NOISE * (its
#: error estimate) is rounding noise and becomes exactly 0 (its value stays
#: in the error bound).  scipy's estimate of an entry whose differences are
#: rounding only is about half the entry (status -2, "error increased").
JACOBIAN_NOISE = 4.0

#: A row of f whose sampled error is below ROW_NOISE_RTOL times the size of
#: f_k and of its model at the samples carries no linearisation error (only
#: rounding) for ``disturbance_rows="auto"``; its estimate is reported as
#: the ``remainder`` of the structure.
ROW_NOISE_RTOL = 1e-10

#: Corners of the (x, u) box are added to the samples up to this dimension
#: (2**12 = 4096 corners).
_MAX_CORNER_DIM = 12


# ---------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CellLinearization:
    """How one mode of a `GriddedPWASystem` was obtained: the mode
    (A_i, B_i, offset_i) of paper eq. (1) on one cell and the bound of
    its linearisation error, which enters the certificate as the
    disturbance bound of that mode (an extension beyond the paper, see
    the theory page, "From a nonlinear model").

    Attributes
    ----------
    mode : int
        Mode (and region) index in the PWA system.
    cell : tuple of int
        Grid index of the cell, one entry per gridded coordinate.
    lower, upper : ndarray
        The cell's bounds in the gridded coordinates (``-inf``/``inf`` for
        the outermost cells with ``bounded=False``).
    x_point, u_point : ndarray
        The linearisation point (x_i, u_i).
    box_lower, box_upper : ndarray (n + p,)
        The box in (x, u) over which ``error_bound`` holds: the cell,
        clipped by ``x_range``, times the input range.
    radius : float
        Largest distance from (x_i, u_i) to a point of the box.
    error_bound : float
        Bound on ||f(x, u) - (A_i x + B_i u + offset_i)|| over the box.
    method : {"rigorous", "sampled"}
        ``"rigorous"``: 0.5 H r^2 from the given second-derivative bound
        (plus ||dJ||_F r for the estimated error dJ of a numerical
        Jacobian).  ``"sampled"``: an *estimate*, ``safety`` times the
        largest error at the samples; not a proof.
    samples : int
        Number of points where the error was evaluated (0 for rigorous).
    sampled_max : float or None
        The largest error at the samples (before the safety factor).
    safety : float or None
        Safety factor of a sampled estimate.
    hessian_bound : float, ndarray (n, n + p, n + p) or None
        H used by a rigorous bound: a scalar (a bound on the Euclidean
        norm of the second derivative) or the per-row, per-coordinate
        bounds ``H[k][i, j] >= |d^2 f_k / dz_i dz_j|`` (read-only).
    jacobian_error : float
        Frobenius norm of ``jacobian_entry_error`` (0 for a user-supplied
        Jacobian).
    row_error : ndarray (n,)
        Bound (rigorous) or estimate (sampled) of
        ``|f_k(x, u) - (A_i x + B_i u + offset_i)_k|`` over the box, per
        row k of f (read-only).
        Rows that are 0 carry no linearisation error.  ``error_bound``
        bounds the Euclidean norm of the whole vector.
    half_widths : ndarray (n + p,)
        rho_j, the largest ``|z_j - z_i,j|`` over the box, per coordinate of
        z = (x, u); 0 for the coordinates of ``independent_of``, which do
        not enter the bound (read-only).
    jacobian_entry_error : ndarray (n, n + p)
        Error bound dJ of each entry of the numerical Jacobian [A_i, B_i]
        after the noise cleaning: scipy's error estimate, plus the
        removed value for entries set to 0 (read-only; zeros for a
        user-supplied Jacobian).

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> sys = cp.pwa_from_nonlinear(lambda x, u: x ** 2 + u, [[0.0, 1.0]],
    ...                             u_range=([-1.0], [1.0]), bounded=True,
    ...                             hessian_bound=2.0)
    >>> c = sys.linearization[0]
    >>> c.cell, c.method, c.x_point.tolist(), round(c.error_bound, 6)
    ((0,), 'rigorous', [0.5], 1.25)
    """

    mode: int
    cell: tuple
    lower: np.ndarray
    upper: np.ndarray
    x_point: np.ndarray
    u_point: np.ndarray
    box_lower: np.ndarray
    box_upper: np.ndarray
    radius: float
    error_bound: float
    method: str
    samples: int = 0
    sampled_max: float = None
    safety: float = None
    hessian_bound: float = None
    jacobian_error: float = 0.0
    row_error: np.ndarray = None
    half_widths: np.ndarray = None
    jacobian_entry_error: np.ndarray = None

    @property
    def is_estimate(self):
        """True for a sampled estimate (not a proven bound)."""
        return self.method == "sampled"

    def contains(self, x, u, rtol=None):
        """Whether (x, u) lies in the box where ``error_bound`` holds
        (an extension beyond the paper: the box of the cell's error bound,
        see the theory page, "From a nonlinear model").

        Membership is relative, as in `Polyhedron.contains`
        (``polyhedron.contains_rtol``).

        Parameters
        ----------
        x : array_like (n,)
            State.
        u : array_like (p,)
            Input.
        rtol : float, optional
            Relative membership tolerance; default
            ``defaults["polyhedron.contains_rtol"]``.

        Returns
        -------
        bool

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> sys = cp.pwa_from_nonlinear(lambda x, u: x ** 2 + u,
        ...                             [[0.0, 1.0]], u_range=([-1.0], [1.0]),
        ...                             bounded=True, hessian_bound=2.0)
        >>> c = sys.linearization[0]
        >>> c.contains([0.5], [0.0]), c.contains([0.5], [2.0])
        (True, False)
        """
        rtol = get_default("polyhedron.contains_rtol", rtol)
        z = np.concatenate([np.asarray(x, dtype=float).reshape(-1),
                            np.asarray(u, dtype=float).reshape(-1)])
        tol = rtol * np.maximum(1.0, np.abs(z))
        return bool(np.all(z >= self.box_lower - tol)
                    and np.all(z <= self.box_upper + tol))


@dataclass(frozen=True, eq=False)
class DisturbanceStructure:
    """The directions in which the model error of a `GriddedPWASystem`
    acts (an extension beyond the paper): the rows of f that carry a
    linearisation error, together with the physical disturbance channel,
    as an orthonormal matrix D.  On every cell's error box,

        c_i(t) - offset_i = eps_i(x, u) + w(t)  lies in range(D)

    up to ``remainder`` (a bound on the part outside range(D), from rows
    whose error is rounding noise only), so the PWA model reads
    dx/dt = A_i x + B_i u + offset_i + D xi with ||xi|| <=
    ``disturbance_bound[i]``.  Built by `pwa_from_nonlinear` with
    ``disturbance_rows=`` / ``disturbance_matrix=``; recorded as
    ``sys.linearization.structure``.

    Attributes
    ----------
    matrix : ndarray (n, q)
        D, orthonormal columns spanning the unit vectors of ``rows`` and
        the columns of ``physical`` (exactly those unit vectors when the
        span is a coordinate subspace).  Read-only.
    rows : tuple of int
        Rows of f whose linearisation error enters D.
    physical : ndarray (n, r) or None
        The user's physical disturbance channel (``disturbance_matrix=``);
        None: the external disturbance acts in every direction when
        ``disturbance_bound > 0`` (then D is the identity) and not at all
        when it is 0.
    row_error : ndarray (n,)
        Largest per-row error bound over the cells (read-only).
    row_method : tuple of str
        ``"rigorous"`` or ``"sampled"`` per row of f: whether the row's
        error is a proven bound or an estimate.
    remainder : float
        Bound on the part of the linearisation error outside range(D)
        (largest over the cells of the norm of the row errors that were
        left out as rounding noise); 0 when every row with an error is
        in D.

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> def pendulum(x, u):
    ...     return np.array([x[1], -np.sin(x[0]) + u[0]])
    >>> H = np.zeros((2, 3, 3)); H[1, 0, 0] = 1.0     # |d2 f_1/dx0^2| <= 1
    >>> sys = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-1, 1, 5)], u_range=([-1], [1]),
    ...     x_range=([-1, -2], [1, 2]), hessian_bound=H,
    ...     disturbance_rows="auto")
    >>> st = sys.linearization.structure
    >>> st.rows, st.matrix.tolist(), st.row_method
    ((1,), [[0.0], [1.0]], ('rigorous', 'rigorous'))
    """

    matrix: np.ndarray
    rows: tuple
    physical: np.ndarray
    row_error: np.ndarray
    row_method: tuple
    remainder: float = 0.0


@dataclass(eq=False)
class Linearization:
    """Per-mode report of `pwa_from_nonlinear` (the ``linearization``
    attribute of a `GriddedPWASystem`): how each mode of paper eq.
    (1) was linearised and its error bound (an extension beyond
    the paper, see the theory page, "From a nonlinear model").

    ``report[i]`` is the `CellLinearization` of mode i.

    Attributes
    ----------
    cells : list of CellLinearization
        One per mode, in mode order.
    edges : list of ndarray
        Cell edges, one array per gridded coordinate.
    coords : tuple of int
        The gridded state coordinates.
    shape : tuple of int
        Number of cells along each gridded coordinate.
    bounded : bool
        Whether the outermost cells end at the outermost edges.
    method : {"rigorous", "sampled"}
    u_range, x_range : (ndarray, ndarray)
        The input range (or the callable giving it per cell) and the state
        range used for the error boxes.
    disturbance_bound : float
        The external disturbance bound added to every error bound.
    meta : dict
        Further settings of the linearisation (free-form, for reports).
    independent_of : tuple of int
        State coordinates f does not depend on (they need no range and do
        not enter the error bound).
    structure : DisturbanceStructure or None
        The disturbance directions, when ``disturbance_rows`` or
        ``disturbance_matrix`` was given (see also ``disturbance_matrix``,
        ``row_error``).

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> sys = cp.pwa_from_nonlinear(lambda x, u: np.sin(x) + u,
    ...                             [np.linspace(-1, 1, 5)],
    ...                             u_range=([-1.0], [1.0]), bounded=True)
    >>> rep = sys.linearization
    >>> len(rep), rep.method, rep.shape, rep.is_estimate
    (4, 'sampled', (4,), True)
    >>> bool(rep.max_error_bound < 0.1)
    True
    """

    cells: list
    edges: list
    coords: tuple
    shape: tuple
    bounded: bool
    method: str
    u_range: tuple
    x_range: tuple
    disturbance_bound: float = 0.0
    meta: dict = field(default_factory=dict)
    independent_of: tuple = ()
    structure: DisturbanceStructure = None

    def __len__(self):
        return len(self.cells)

    def __getitem__(self, i):
        return self.cells[i]

    def __iter__(self):
        return iter(self.cells)

    @property
    def error_bounds(self):
        """Error bound of every mode, ndarray (nmodes,)."""
        return np.array([c.error_bound for c in self.cells])

    @property
    def max_error_bound(self):
        """Largest error bound over the modes."""
        return float(self.error_bounds.max())

    @property
    def is_estimate(self):
        """True when the bounds are sampled estimates, not proofs."""
        return self.method == "sampled"

    @property
    def row_error(self):
        """Per-row linearisation error of every mode, read-only ndarray
        (nmodes, n): ``row_error[i, k]`` bounds (or, sampled, estimates)
        ``|f_k - (A_i x + B_i u + offset_i)_k|`` over cell i's error box
        (without the external ``disturbance_bound``)."""
        out = np.array([c.row_error for c in self.cells], dtype=float)
        out.flags.writeable = False
        return out

    @property
    def row_method(self):
        """``"rigorous"`` or ``"sampled"`` per row of f, tuple."""
        n = self.cells[0].row_error.size if self.cells else 0
        return tuple(self.method for _ in range(n))

    @property
    def disturbance_matrix(self):
        """The orthonormal D (n, q) of the disturbance structure, or None
        when none was asked for (the identity: the model error may act
        in every direction).  Read-only; see `DisturbanceStructure`."""
        return None if self.structure is None else self.structure.matrix

    def mode_of_cell(self, cell):
        """Mode index of the grid cell ``cell`` (C order): the region of
        paper eq. (1) that the cell is.

        Parameters
        ----------
        cell : sequence of int
            Grid index, one entry per gridded coordinate.

        Returns
        -------
        int

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> sys = cp.pwa_from_nonlinear(
        ...     lambda x, u: np.zeros(2) + u.sum(), [[0, 1, 2], [0, 1, 2, 3]],
        ...     u_range=([0.0], [1.0]), bounded=True, hessian_bound=0.0)
        >>> sys.linearization.mode_of_cell((1, 2))
        5
        """
        return int(np.ravel_multi_index(tuple(int(k) for k in cell),
                                        self.shape))

    def __str__(self):
        b = self.error_bounds
        kind = ("sampled ESTIMATE (not a proof)" if self.is_estimate
                else "rigorous (Taylor, second-derivative bound)")
        lines = [f"Linearization: {len(self)} cells {self.shape} over "
                 f"coordinates {list(self.coords)}, "
                 f"{'bounded' if self.bounded else 'outer cells unbounded'}",
                 f"  error bound: {kind}",
                 f"  max {b.max():.4g}, mean {b.mean():.4g}, min "
                 f"{b.min():.4g}"]
        if self.is_estimate:
            c = self.cells[0]
            lines.append(f"  {c.samples} samples per cell, safety factor "
                         f"{c.safety:g}")
        if self.disturbance_bound:
            lines.append(f"  plus an external disturbance bound "
                         f"{self.disturbance_bound:g}")
        if self.independent_of:
            lines.append(f"  f independent of states "
                         f"{list(self.independent_of)}")
        if self.structure is not None:
            st = self.structure
            lines.append(f"  disturbance directions: rows {list(st.rows)}"
                         + ("" if st.physical is None else
                            " and the physical channel")
                         + f" -> D of {st.matrix.shape[1]} columns"
                         + (f", remainder {st.remainder:.3g}"
                            if st.remainder else ""))
        return "\n".join(lines)


# ---------------------------------------------------------------------------
# the PWA system on a box grid
# ---------------------------------------------------------------------------
class GriddedPWASystem(PWASystem):
    """A `~ctrl_pwa.PWASystem` whose regions are the boxes of a grid
    (paper eq. (1) on a box partition).

    Returned by `pwa_from_nonlinear`.  The boxes of a grid with strictly
    increasing edges are full-dimensional and meet only on faces by
    construction, so the constructor checks the edges instead of running
    an LP per region pair, and `mode` finds the cell by bisection in the
    edges.

    Parameters
    ----------
    modes, offsets, disturbance_bound, name
        As for `~ctrl_pwa.PWASystem`, one mode per cell in C order of the
        grid index.
    edges : list of array_like
        Strictly increasing cell edges, one array per gridded coordinate.
    coords : sequence of int
        The state coordinates that ``edges`` grid.
    bounded : bool
        False: the outermost cells extend to infinity.
    linearization : Linearization, optional
        The report of `pwa_from_nonlinear`.

    Examples
    --------
    >>> import numpy as np, control as ct, ctrl_pwa as cp
    >>> m = ct.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), 0)
    >>> sys = cp.GriddedPWASystem([m] * 6, [[0, 1, 2], [0, 1, 2, 3]],
    ...                           coords=(0, 1), bounded=False)
    >>> sys.nmodes, sys.mode([1.5, 2.5]), sys.mode([-7.0, 9.0])
    (6, 5, 2)
    >>> bool(sys.regions[5].contains([1.5, 2.5]))
    True
    """

    def __init__(self, modes, edges, coords, bounded=False, offsets=None,
                 disturbance_bound=None, linearization=None, name=None):
        self._edges = [np.asarray(e, dtype=float) for e in edges]
        self._coords = tuple(int(c) for c in coords)
        self._bounded = bool(bounded)
        self._shape = tuple(e.size - 1 for e in self._edges)
        self.linearization = linearization
        # the hypotheses of the cells' bounds (issue 21): each cell's error
        # box and whether its bound is proven, kept on the PWASystem so a
        # plain copy (save/load) still carries them
        box = method = None
        if linearization is not None:
            box = [(c.box_lower, c.box_upper) for c in linearization.cells]
            method = linearization.method
        super().__init__(modes, None, offsets=offsets,
                         disturbance_bound=disturbance_bound, name=name,
                         error_box=box, linearization_method=method)

    @property
    def edges(self):
        """Cell edges, list of ndarray."""
        return list(self._edges)

    @property
    def coords(self):
        """Gridded state coordinates."""
        return self._coords

    @property
    def grid_shape(self):
        """Number of cells along each gridded coordinate."""
        return self._shape

    @property
    def bounded(self):
        """Whether the outermost cells end at the outermost edges."""
        return self._bounded

    def _check_regions(self, regions, nmodes, n):
        # Box grid: regions are built here from the edges; strictly
        # increasing edges make every box full-dimensional and the boxes
        # meet only on faces, so no LP per pair is needed, and the facet
        # adjacency (cells whose indices differ by one in one coordinate)
        # is read off the grid (RegionAdjacency._from_grid, no LP).
        _check_edges(self._edges, self._coords, n)
        ncells = int(np.prod(self._shape))
        if ncells != nmodes:
            raise DimensionError(
                f"the grid has {ncells} cells {self._shape} but {nmodes} "
                "modes were given; give one mode per cell (C order).")
        boxes = [_cell_box(self._edges, self._coords, k, n, self._bounded)
                 for k in itertools.product(*(range(s) for s in self._shape))]
        return boxes, RegionAdjacency._from_grid(boxes, self._shape)

    def cell_of(self, x):
        """Grid index of the cell containing ``x`` (lowest on a face), or
        None when ``x`` is outside a bounded grid: the region of paper eq.
        (1), found by bisection in the edges.

        Parameters
        ----------
        x : array_like (n,)
            State.

        Returns
        -------
        tuple of int or None

        Examples
        --------
        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> m = ct.ss(0, 1, 1, 0)
        >>> sys = cp.GriddedPWASystem([m] * 2, [[0, 1, 2]], coords=(0,),
        ...                           bounded=True)
        >>> sys.cell_of([0.5]), sys.cell_of([1.0]), sys.cell_of([3.0])
        ((0,), (0,), None)
        """
        x = self._as_state(x)
        idx = []
        for e, c in zip(self._edges, self._coords):
            k = int(np.searchsorted(e, x[c], side="left")) - 1
            if self._bounded and (x[c] < e[0] or x[c] > e[-1]):
                return None
            idx.append(min(max(k, 0), e.size - 2))
        return tuple(idx)

    def mode(self, x, tol=None, hint=None):
        """Index of the first grid cell containing ``x`` (paper eq.
        (1)); on a shared face the lower cell.

        Found by bisection in the edges; points just outside a bounded
        grid (within the membership tolerance) fall back to
        `PWASystem.mode`.  With ``hint`` the rule of `PWASystem.mode`:
        ``hint`` if its cell contains ``x``, else the lowest-index cell
        sharing a facet (or, next, a corner) with ``hint`` that does, else
        the bisection.

        Parameters
        ----------
        x : array_like (n,)
            State.
        tol : float, optional
            Relative membership tolerance; default
            ``defaults["polyhedron.contains_rtol"]``.
        hint : int, optional
            A mode to try first (e.g. the current one), as in
            `PWASystem.mode`.

        Returns
        -------
        int

        Examples
        --------
        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> m = ct.ss(0, 1, 1, 0)
        >>> sys = cp.GriddedPWASystem([m] * 2, [[0, 1, 2]], coords=(0,),
        ...                           bounded=True)
        >>> sys.mode([0.5]), sys.mode([1.0]), sys.mode([1.5])
        (0, 0, 1)
        >>> sys.mode([1.0], hint=1), sys.neighbors(0)
        (1, [1])
        """
        tol = get_default("polyhedron.contains_rtol", tol)
        x = self._as_state(x)
        hint = self._check_hint(hint)
        if hint is not None:
            k = self._adjacency.locate_near(x, hint, tol)
            if k is not None:
                return k
        cell = self.cell_of(x)
        if cell is not None:
            k = int(np.ravel_multi_index(cell, self._shape))
            if self._regions[k].contains(x, tol):
                return k
        return super().mode(x, tol)

    def simulate(self, T=None, x0=None, inputs=None, disturbance=None,
                 **options):
        """`PWASystem.simulate` (paper eq. (1)), after checking that
        the grid covers the initial state (`OutsideDomainError` naming the
        nearest cell otherwise).

        Parameters
        ----------
        T : float or array_like
            Final time or output times (python-control's ``timepts=``
            also works).
        x0 : array_like (n,), optional
            Initial state (``initial_state=`` or ``X0=`` also work);
            default zero.
        inputs : callable, array_like or (timepts, values), optional
            The input u(t), as in `PWASystem.simulate`.
        disturbance : callable, array_like or (timepts, values), optional
            The additive term w(t) (or w(t, x)) on the state.
        **options
            Every further keyword of `PWASystem.simulate` (``timepts``,
            ``initial_state``, ``X0``, ``U``, ``input_hold``, ``params``
            and the solver options); an unknown keyword raises
            `SimulationError`.

        Returns
        -------
        HybridResponse

        Examples
        --------
        >>> import numpy as np, control as ct, ctrl_pwa as cp
        >>> m = ct.ss(0, 1, 1, 0)
        >>> sys = cp.GriddedPWASystem([m] * 2, [[0, 1, 2]], coords=(0,),
        ...                           bounded=True)
        >>> round(float(sys.simulate(1.0, [0.5], inputs=1.0).states[0, -1]), 6)
        1.5
        """
        start = [v for v in (x0, options.get("initial_state"),
                             options.get("X0")) if v is not None]
        if len(start) == 1:             # several: the parent names them
            self.mode(start[0])
        return super().simulate(T, x0, inputs=inputs,
                                disturbance=disturbance, **options)

    def _outside_error(self, x, time=None):
        x = np.asarray(x, dtype=float).reshape(-1)
        if not self._bounded or self.cell_of(x) is not None:
            return super()._outside_error(x, time)
        near = []
        what = []
        for e, c in zip(self._edges, self._coords):
            k = int(np.clip(np.searchsorted(e, x[c]) - 1, 0, e.size - 2))
            near.append(k)
            if x[c] < e[0] or x[c] > e[-1]:
                what.append(f"x[{c}] = {x[c]:.6g} is outside the edges "
                            f"[{e[0]:.6g}, {e[-1]:.6g}]")
        cell = tuple(near)
        k = int(np.ravel_multi_index(cell, self._shape))
        when = "" if time is None else f" at t={time:.6g}"
        return OutsideDomainError(
            f"state {_fmt(x)}{when} lies outside the grid of {self.name}: "
            + "; ".join(what) + f". The nearest cell is {cell} (mode {k}). "
            "Widen the edges, or build the model with bounded=False so that "
            "the outermost cells extend to infinity.",
            state=x.copy(), time=time)

    def __repr__(self):
        return (f"GriddedPWASystem(name={self.name!r}, nmodes={self.nmodes}, "
                f"grid={self._shape} over coords {list(self._coords)}, "
                f"nstates={self.nstates}, ninputs={self.ninputs})")


def _check_edges(edges, coords, n):
    if len(edges) != len(coords):
        raise DimensionError(
            f"{len(edges)} edge arrays for {len(coords)} gridded coordinates; "
            "give one array of edges per coordinate.")
    if len(set(coords)) != len(coords):
        raise DimensionError(f"coords {list(coords)} repeats a coordinate.")
    for d, (e, c) in enumerate(zip(edges, coords)):
        if not 0 <= c < n:
            raise DimensionError(
                f"coordinate {c} is out of range for {n} states (coords are "
                "0-based state indices).")
        if e.ndim != 1 or e.size < 2:
            raise DimensionError(
                f"edges of coordinate {c} must be a 1-D array of at least two "
                f"values, got shape {e.shape}.")
        if not np.all(np.isfinite(e)):
            raise ModelError(f"edges of coordinate {c} contain NaN or inf; "
                             "give finite edges (use bounded=False for "
                             "outer cells that extend to infinity).")
        if np.any(np.diff(e) <= 0):
            k = int(np.argmax(np.diff(e) <= 0))
            raise ModelError(
                f"edges of coordinate {c} are not strictly increasing at "
                f"positions {k}, {k + 1} ({e[k]:g}, {e[k + 1]:g}); cells "
                "need a positive width.")


def _cell_bounds(edges, cell, bounded):
    lo = np.array([e[k] for e, k in zip(edges, cell)])
    hi = np.array([e[k + 1] for e, k in zip(edges, cell)])
    if not bounded:
        for d, (e, k) in enumerate(zip(edges, cell)):
            if k == 0:
                lo[d] = -np.inf
            if k == e.size - 2:
                hi[d] = np.inf
    return lo, hi


def _cell_box(edges, coords, cell, n, bounded):
    lo, hi = _cell_bounds(edges, cell, bounded)
    rows, rhs = [], []
    for d, c in enumerate(coords):
        if np.isfinite(lo[d]):
            r = np.zeros(n)
            r[c] = 1.0
            rows.append(r)
            rhs.append(lo[d])
        if np.isfinite(hi[d]):
            r = np.zeros(n)
            r[c] = -1.0
            rows.append(r)
            rhs.append(-hi[d])
    E = np.array(rows).reshape(-1, n)
    return Polyhedron(E, np.array(rhs), dim=n)


# ---------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------
def _fmt(v):
    return np.array2string(np.asarray(v, dtype=float), precision=4,
                           separator=", ")


def _as_pair(value):
    """A `scipy.optimize.Bounds` (anything with ``lb``/``ub``) as a pair."""
    if hasattr(value, "lb") and hasattr(value, "ub"):
        return value.lb, value.ub
    return value


def _range_size(value, what):
    """Length of a range given as (lower, upper) or a Bounds."""
    value = _as_pair(value)
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise DimensionError(
            f"{what} must be a pair (lower, upper) of arrays or a "
            "scipy.optimize.Bounds.") from None
    return max(np.size(lo), np.size(hi))


def _range(value, size, what):
    """(lo, hi) arrays of length ``size`` (infinite when None); a pair or
    a `scipy.optimize.Bounds`."""
    if value is None:
        return np.full(size, -np.inf), np.full(size, np.inf)
    value = _as_pair(value)
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise DimensionError(
            f"{what} must be a pair (lower, upper) of arrays of length "
            f"{size}.") from None
    lo = np.broadcast_to(np.asarray(lo, dtype=float).reshape(-1)
                         if np.ndim(lo) else float(lo), (size,)).copy() \
        if np.size(lo) in (1, size) else None
    hi = np.broadcast_to(np.asarray(hi, dtype=float).reshape(-1)
                         if np.ndim(hi) else float(hi), (size,)).copy() \
        if np.size(hi) in (1, size) else None
    if lo is None or hi is None:
        raise DimensionError(
            f"{what} must be a pair (lower, upper) of arrays of length "
            f"{size}.")
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ModelError(f"{what} = ({_fmt(lo)}, {_fmt(hi)}) needs "
                         "lower <= upper (no NaN).")
    return lo, hi


def _plant_functions(f, vectorized):
    """(f(x, u) for one point, f for columns (d, K), ninputs, nstates, h)."""
    if isinstance(f, ct.NonlinearIOSystem) or isinstance(f, ct.StateSpace):
        sys = f
        if not sys.isctime():
            raise ModelError(f"{sys.name} is discrete-time; give a "
                             "continuous-time system (dt = 0).")

        def point(x, u):
            return io_rhs(sys, 0.0, x, u)

        def out(x, u):
            return io_output(sys, 0.0, x, u)

        return point, None, sys.ninputs, sys.nstates, out
    if not callable(f):
        raise ModelError(
            "f must be a callable f(x, u) -> dx/dt or a "
            f"control.NonlinearIOSystem, got {type(f).__name__}.")
    if vectorized:
        def point(x, u):
            return np.asarray(f(x[:, None], u[:, None]),
                              dtype=float).reshape(-1)
        return point, f, None, None, None

    def point(x, u):
        return np.asarray(f(x, u), dtype=float).reshape(-1)

    return point, None, None, None, None


def _columns(point, fvec, n, Z):
    """Evaluate f at the columns z = [x; u] of Z (d, K) -> (n, K)."""
    if fvec is not None:
        out = np.asarray(fvec(Z[:n], Z[n:]), dtype=float)
        return out.reshape(n, Z.shape[1])
    out = np.empty((n, Z.shape[1]))
    for k in range(Z.shape[1]):
        out[:, k] = point(Z[:n, k], Z[n:, k])
    return out


def _centre(lo, hi, fallback):
    """Centre of [lo, hi] per coordinate; ``fallback`` where infinite."""
    fin = np.isfinite(lo) & np.isfinite(hi)
    c = np.where(fin, 0.5 * (np.where(fin, lo, 0.0) + np.where(fin, hi, 0.0)),
                 fallback)
    return np.clip(c, lo, hi)


def _unit_samples(d, count, seed):
    """Corners of [0, 1]^d (d <= 12) and ``count`` scrambled Halton points."""
    from scipy.stats import qmc
    pts = []
    if d <= _MAX_CORNER_DIM:
        pts.append(np.array(list(itertools.product((0.0, 1.0), repeat=d))))
    if count > 0:
        pts.append(qmc.Halton(d, scramble=True, seed=seed).random(count))
    return np.vstack(pts) if pts else np.zeros((0, d))


def pwa_from_nonlinear(f, edges, *, coords=None, u_range=None,
                       jacobian=None, hessian_bound=None,
                       samples=SAMPLES_PER_CELL, bounded=False,
                       x_range=None, disturbance_bound=0.0,
                       safety=SAMPLED_SAFETY, C=None, nstates=None,
                       ninputs=None, vectorized=False, seed=0, name=None,
                       independent_of=None, disturbance_rows=None,
                       disturbance_matrix=None, client=None):
    """Build a PWA model of dx/dt = f(x, u) on a box grid, with a
    certified or estimated linearisation-error bound per cell.

    An extension beyond the paper, which motivates PWA systems (paper eq.
    (1)) as approximations of nonlinear ones; the derivation is
    in the docs (theory page, section "From a nonlinear model").  On each
    cell i (C order of the grid index), f is linearised at the centre
    (x_i, u_i) of the cell's box, like `control.linearize`::

        A_i = df/dx,  B_i = df/du,  offset_i = f(x_i, u_i) - A_i x_i - B_i u_i

    and ``disturbance_bound[i]`` = (error bound of cell i) +
    ``disturbance_bound``, where the error bound covers
    ||f(x, u) - (A_i x + B_i u + offset_i)|| over the cell's box in
    (x, u): the cell in the gridded coordinates, ``x_range`` in the
    others (and clipping the gridded ones), times ``u_range``.

    Parameters
    ----------
    f : callable or control.NonlinearIOSystem
        ``f(x, u) -> dx/dt`` (ndarrays of length n and p), or a
        continuous-time `control.NonlinearIOSystem` (its update function
        at t = 0 with its own params; its output map must be y = C_i x).
    edges : list of array_like
        Strictly increasing cell edges, one 1-D array per gridded
        coordinate.
    coords : sequence of int, optional
        The state coordinates that ``edges`` grid (default: the first
        ``len(edges)``).
    u_range : (lower, upper), scipy.optimize.Bounds or callable, optional
        Input range (arrays of length p); its centre is the input
        linearisation point (0 where unbounded).  The error bound holds
        for inputs in this range.  A callable ``u_range(x_i) -> (lower,
        upper)`` gives a range per cell from the cell's state point x_i
        (e.g. centred on the torque that holds a robot still there; then
        give ``ninputs``).
    jacobian : callable, optional
        ``jacobian(x, u) -> (A, B)`` with shapes (n, n), (n, p).  Default:
        `scipy.differentiate.jacobian` of f (central differences of
        adaptive order with an error estimate e).  Its entries with ``|J|`` <=
        ``JACOBIAN_NOISE`` * e are rounding noise and become exactly 0
        (a true zero computed as 8e-13 would otherwise couple states
        that are not coupled); the error e + ``|removed value|`` of every
        entry stays in the rigorous bound, and a sampled estimate is
        measured against the cleaned model.
    hessian_bound : float, array_like (n, n + p, n + p) or callable, optional
        A scalar H >= ||d^2 f|| (the second derivative of f in (x, u), as
        a bilinear form, in the Euclidean norm) over every cell's box:
        the rigorous bound 0.5 H r^2 (Taylor's theorem; r the distance
        from the centre to a corner of the box), plus ||dJ||_F r with the
        error dJ of a numerical Jacobian.  H = 0 (f affine on every
        cell) gives an exact model and a zero bound, also on unbounded
        cells.  Or, per row and coordinate (an extension beyond the
        paper), an array with ``H[k][i, j] >= |d^2 f_k / dz_i dz_j|`` over
        the box, z = (x, u): row k's bound is then
        0.5 sum_ij H[k][i, j] rho_i rho_j + sum_j dJ[k, j] rho_j with
        rho_j the largest ``|z_j - z_i,j|`` on the box, so only the
        coordinates f_k is nonlinear in count (a row with H[k] = 0 is
        affine: bound 0), and ``error_bound`` is the norm of the row
        bounds.  Or a callable ``hessian_bound(lower, upper)`` of the box
        in (x, u) returning either form.
    samples : int
        Without ``hessian_bound``: the error is evaluated at the 2^(n+p)
        corners of the box (when n + p <= 12) and at ``samples``
        scrambled Halton points in it (seeded), and the estimate is
        ``safety`` times the largest value.  This is an ESTIMATE, labelled
        ``"sampled"`` in the report, not a proof.
    bounded : bool
        False (default): the outermost cells extend to infinity in the
        gridded coordinates.  True: the model is defined on the grid's
        box only.
    x_range : (lower, upper) or scipy.optimize.Bounds, optional
        Box (arrays of length n) in which the state is assumed to stay:
        it bounds the coordinates that are not gridded (whose centre is
        the linearisation point, 0 where unbounded) and clips the gridded
        ones.  The error bound holds in this box only.
    disturbance_bound : float
        External disturbance bound added to every cell's error bound.
    safety : float
        Safety factor of the sampled estimate (>= 1).
    C : array_like (k, n), optional
        Output matrix of every mode (default: identity, or the
        NonlinearIOSystem's output map linearised per cell).
    nstates, ninputs : int, optional
        Sizes, when they cannot be read from f, ``x_range`` or
        ``u_range``.
    vectorized : bool
        f accepts columns: ``f(X, U)`` with X (n, K), U (p, K) returns
        (n, K).  Much faster for the sampled estimate.
    seed : int
        Seed of the Halton scrambling.
    name : str, optional
        Name of the PWA system.
    independent_of : sequence of int, optional
        State coordinates f does not depend on (e.g. the positions of a
        vehicle).  They need no range (``x_range`` may be infinite there),
        their Jacobian columns are exactly 0 (checked against the
        numerical Jacobian: a column that is not noise raises
        `LinearizationError` naming the row), and they do not enter the
        error bound (rho_j = 0; the samples hold them at the centre).
    disturbance_rows : "auto", sequence of int or None
        Record the structure of the model error (an extension beyond the
        paper): ``"auto"`` finds the rows of f that carry a linearisation
        error on some cell (a nonzero per-row bound, or a sampled error
        above rounding, after the Jacobian cleaning); a sequence states
        them (a row left out that carries an error raises
        `LinearizationError`).  With ``disturbance_matrix`` they give the
        orthonormal D of ``sys.linearization.structure``
        (`DisturbanceStructure`, also ``sys.linearization.
        disturbance_matrix``), in which c_i(t) - offset_i lies.  Default
        None: no structure (``"auto"`` when ``disturbance_matrix`` is
        given).  With ``disturbance_bound > 0`` and no
        ``disturbance_matrix`` the external disturbance may act in every
        direction, so D is the identity.
    disturbance_matrix : array_like (n, q), optional
        The physical disturbance channel: the external disturbance w,
        ||w|| <= ``disturbance_bound``, lies in its range.
    client : dask.distributed.Client, optional
        Compute the cells' values, Jacobians and error bounds (the
        samples, or the Taylor bounds) on the client's workers, in
        contiguous chunks of cells combined in mode order (an extension
        beyond the paper; docs/scale.md, "On a cluster").  ``f``,
        ``jacobian`` and ``hessian_bound`` travel to the workers (Dask
        pickles closures with cloudpickle).  The model is bit for bit the
        one of the serial run, and so is an error (each stage, the
        values, the Jacobians, the bounds, runs on every chunk before the
        next; the first failing chunk's error is raised).  None
        (default): in this process.

    Returns
    -------
    GriddedPWASystem
        Its ``linearization`` attribute (`Linearization`) reports per mode
        the cell, the linearisation point, the error bound and
        ``"rigorous"`` or ``"sampled"``.

    Raises
    ------
    LinearizationError
        f returns NaN/inf or the wrong size, a Jacobian has the wrong
        shape or is not finite, an error bound is asked for over an
        unbounded box, or f has not the structure stated by
        ``independent_of``/``disturbance_rows`` (message, ``.cell``,
        ``.row`` and ``.coordinate`` name the cell, row of f and
        coordinate; the message says which range, ``bounded=True`` or
        ``independent_of=`` to give).  Also when f fails or returns the
        wrong size with a state size guessed from the gridded
        coordinates: the message asks for ``nstates=``.
    ModelError, DimensionError
        Bad edges, ranges or sizes.

    Examples
    --------
    A pendulum, gridded over the angle in 6 cells, with a rigorous bound
    from the bound 1 on the second derivative of sin:

    >>> import numpy as np, ctrl_pwa as cp
    >>> def pendulum(x, u):
    ...     return np.array([x[1], -np.sin(x[0]) - 0.1 * x[1] + u[0]])
    >>> sys = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-np.pi, np.pi, 7)], u_range=([-1], [1]),
    ...     x_range=([-np.pi, -2], [np.pi, 2]), hessian_bound=1.0)
    >>> sys.nmodes, sys.linearization.method
    (6, 'rigorous')
    >>> c = sys.linearization[3]
    >>> np.round(c.x_point, 4).tolist(), round(c.error_bound, 4)
    ([0.5236, 0.0], 2.6371)
    >>> np.round(sys.A(3), 4).tolist()
    [[0.0, 1.0], [-0.866, -0.1]]

    Without ``hessian_bound`` the error is estimated from samples; the
    estimate is much smaller here and says that it is one:

    >>> est = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-np.pi, np.pi, 7)], u_range=([-1], [1]),
    ...     x_range=([-np.pi, -2], [np.pi, 2]), samples=64)
    >>> est.linearization.method, bool(est.linearization[3].error_bound < 0.3)
    ('sampled', True)

    Per-row, per-coordinate second-derivative bounds count only the
    angle, in which the second row alone is nonlinear, and record where
    the error acts:

    >>> H = np.zeros((2, 3, 3)); H[1, 0, 0] = 1.0
    >>> fine = cp.pwa_from_nonlinear(
    ...     pendulum, [np.linspace(-np.pi, np.pi, 7)], u_range=([-1], [1]),
    ...     x_range=([-np.pi, -2], [np.pi, 2]), hessian_bound=H,
    ...     disturbance_rows="auto")
    >>> round(fine.linearization[3].error_bound, 4)
    0.1371
    >>> fine.linearization.row_error[3].round(4).tolist()
    [0.0, 0.1371]
    >>> fine.linearization.disturbance_matrix.tolist()
    [[0.0], [1.0]]

    A kinematic car does not depend on its position: with
    ``independent_of`` the position needs no range, and the Jacobian's
    rounding noise in the position columns is exactly 0:

    >>> def car(x, u):
    ...     return np.array([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]),
    ...                      u[0] / 3.0 * np.tan(u[1])])
    >>> from scipy.optimize import Bounds
    >>> kc = cp.pwa_from_nonlinear(
    ...     car, [np.linspace(-np.pi, np.pi, 9)], coords=(2,),
    ...     u_range=Bounds([5, -0.2], [15, 0.2]), independent_of=(0, 1),
    ...     bounded=True, samples=16)
    >>> bool(np.all(kc.A(2)[:, :2] == 0)), kc.linearization.independent_of
    (True, (0, 1))
    """
    client = as_client(client, "pwa_from_nonlinear")
    point, fvec, p_sys, n_sys, out = _plant_functions(f, vectorized)
    if isinstance(f, ct.InputOutputSystem) and name is None:
        name = f"{f.name}_pwa"
    edges = [np.asarray(e, dtype=float) for e in edges] \
        if not isinstance(edges, np.ndarray) or edges.ndim != 1 \
        else [np.asarray(edges, dtype=float)]
    # -- sizes ----------------------------------------------------------
    guessed = False
    n = nstates if nstates is not None else n_sys
    if n is None and x_range is not None:
        n = _range_size(x_range, "x_range")
    if n is None:
        n = len(edges) if coords is None else max(coords) + 1
        guessed = True
    p = ninputs if ninputs is not None else p_sys
    if p is None and u_range is not None and not callable(u_range):
        p = _range_size(u_range, "u_range")
    if p is None:
        raise DimensionError(
            "cannot tell the number of inputs: give u_range=(lower, upper) "
            "or ninputs=.")
    n, p = int(n), int(p)
    coords = tuple(range(len(edges))) if coords is None else \
        tuple(int(c) for c in coords)
    _check_edges(edges, coords, n)
    indep = _independent(independent_of, n, coords)
    xlo, xhi = _range(x_range, n, "x_range")
    if callable(u_range):
        ulo, uhi = np.full(p, np.nan), np.full(p, np.nan)   # per cell
    else:
        ulo, uhi = _range(u_range, p, "u_range")
    d = n + p
    free = np.ones(d, dtype=bool)      # the coordinates that enter r
    free[list(indep)] = False
    # -- error method -----------------------------------------------------
    if hessian_bound is not None:
        method = "rigorous"
        if not callable(hessian_bound):
            H0 = _as_hessian(hessian_bound, n, d, None, None)
    else:
        method = "sampled"
        samples = int(samples)
        if samples < 0:
            raise ModelError(f"samples must be >= 0, got {samples}.")
        safety = float(safety)
        if not (np.isfinite(safety) and safety >= 1.0):
            raise ModelError(f"safety must be a finite factor >= 1, got "
                             f"{safety!r}.")
    dist = float(disturbance_bound)
    if not (np.isfinite(dist) and dist >= 0):
        raise ModelError(f"disturbance_bound must be finite and >= 0, got "
                         f"{disturbance_bound!r}.")
    phys = _physical_channel(disturbance_matrix, n)
    if disturbance_rows is None and phys is not None:
        disturbance_rows = "auto"
    shape = tuple(e.size - 1 for e in edges)
    cells = list(itertools.product(*(range(s) for s in shape)))
    # -- boxes and linearisation points -----------------------------------
    blo = np.empty((len(cells), d))
    bhi = np.empty((len(cells), d))
    pts = np.empty((len(cells), d))
    for k, cell in enumerate(cells):
        lo, hi = xlo.copy(), xhi.copy()
        clo, chi = _cell_bounds(edges, cell, bounded)
        flo, fhi = _cell_bounds(edges, cell, True)     # finite edge cell
        fallback = np.zeros(n)
        for dd, c in enumerate(coords):
            lo[c] = max(lo[c], clo[dd])
            hi[c] = min(hi[c], chi[dd])
            if lo[c] >= hi[c]:
                raise LinearizationError(
                    f"cell {cell} (mode {k}) does not meet x_range in "
                    f"coordinate {c}: [{clo[dd]:g}, {chi[dd]:g}] vs "
                    f"[{xlo[c]:g}, {xhi[c]:g}]; widen x_range or change the "
                    "edges.", cell=cell, coordinate=c)
            fallback[c] = 0.5 * (max(flo[dd], lo[c]) + min(fhi[dd], hi[c]))
        blo[k, :n], bhi[k, :n] = lo, hi
        pts[k, :n] = _centre(lo, hi, fallback)
        if callable(u_range):
            try:
                clo_u, chi_u = _range(u_range(pts[k, :n].copy()), p,
                                      f"u_range(x) of cell {cell}")
            except ModelError as err:
                raise LinearizationError(str(err), cell=cell) from None
        else:
            clo_u, chi_u = ulo, uhi
        blo[k, n:], bhi[k, n:] = clo_u, chi_u
        pts[k, n:] = _centre(clo_u, chi_u, 0.0)
    # -- values, Jacobians and error bounds, cell by cell ------------------
    # (in one piece here, or in contiguous chunks on a Dask client's
    # workers: each cell's numbers come from the same code either way)
    K = len(cells)
    ctx = dict(point=point, fvec=fvec, jacobian=jacobian, n=n, p=p,
               guessed=guessed, ngrid=len(edges), indep=indep, free=free,
               method=method, coords=coords,
               hessian_bound=hessian_bound if method == "rigorous" else None,
               H0=H0 if method == "rigorous" and not callable(hessian_bound)
               else None, safety=safety,
               unit=_unit_samples(int(free.sum()), samples, seed)
               if method == "sampled" else None)
    bounds = [(0, K)] if client is None else chunks_for(client, K)

    def parts(**arrays):
        return [dict(first=a, cells=cells[a:b],
                     **{k: v[a:b] for k, v in arrays.items()})
                for a, b in bounds]

    def run(fn, chunked):
        if client is None:
            return [fn(q, ctx) for q in chunked]
        return map_chunks(client, fn, chunked, ctx)

    f0 = np.concatenate(run(_centre_values, parts(pts=pts)))
    jac = run(_cell_jacobians, parts(pts=pts, blo=blo, bhi=bhi))
    As, Bs, dJ = (np.concatenate([q[j] for q in jac]) for j in range(3))
    jerr = np.linalg.norm(dJ.reshape(len(cells), -1), axis=1)
    offsets = f0 - np.einsum("kij,kj->ki", As, pts[:, :n]) \
        - np.einsum("kij,kj->ki", Bs, pts[:, n:])
    # -- error bounds -------------------------------------------------------
    # rho_j: largest |z_j - z_i,j| over the box; 0 where f does not depend
    # on z_j (its error does not either)
    rho = np.maximum(bhi - pts, pts - blo)
    rho[:, ~free] = 0.0
    radius = np.where(np.all(np.isfinite(rho), axis=1),
                      np.linalg.norm(np.where(np.isfinite(rho), rho, 0.0),
                                     axis=1), np.inf)
    per_cell = [r for q in run(_cell_errors, parts(
        pts=pts, blo=blo, bhi=bhi, As=As, Bs=Bs, offsets=offsets, dJ=dJ,
        jerr=jerr, rho=rho, radius=radius)) for r in q]
    reports = []
    row_sig = np.zeros((len(cells), n), dtype=bool)
    for k, (cell, (bound, rows, sig, info)) in enumerate(zip(cells,
                                                             per_cell)):
        row_sig[k] = sig
        reports.append(CellLinearization(
            mode=k, cell=cell, lower=_cell_bounds(edges, cell, bounded)[0],
            upper=_cell_bounds(edges, cell, bounded)[1],
            x_point=pts[k, :n].copy(), u_point=pts[k, n:].copy(),
            box_lower=blo[k].copy(), box_upper=bhi[k].copy(),
            radius=float(radius[k]), error_bound=float(bound),
            method=method, jacobian_error=float(jerr[k]),
            row_error=_frozen(rows), half_widths=_frozen(rho[k]),
            jacobian_entry_error=_frozen(dJ[k]), **info))
    structure = _structure([r.row_error for r in reports], row_sig,
                           disturbance_rows, phys, dist, method, cells, n)
    # -- output maps ---------------------------------------------------------
    Cs = _output_maps(C, out, pts, n, p, cells)
    modes = [ct.ss(As[k], Bs[k], Cs[k], np.zeros((Cs[k].shape[0], p)))
             for k in range(len(cells))]
    report = Linearization(cells=reports, edges=edges, coords=coords,
                           shape=shape, bounded=bool(bounded), method=method,
                           u_range=u_range if callable(u_range)
                           else (ulo, uhi), x_range=(xlo, xhi),
                           disturbance_bound=dist, independent_of=indep,
                           structure=structure)
    dbound = np.array([r.error_bound for r in reports]) + dist
    sys = GriddedPWASystem(modes, edges, coords, bounded=bounded,
                           offsets=list(offsets), disturbance_bound=dbound,
                           linearization=report, name=name)
    if structure is not None and structure.matrix is not None:
        # the structure seen (disturbance_rows=, disturbance_matrix=) is
        # the model's: w = D c + r, ||c|| <= the cell's bound, ||r|| <= the
        # remainder (docs/theory/structured.md)
        sys = sys.with_disturbance_matrix(
            structure.matrix, disturbance_remainder=structure.remainder)
    return sys


def _centre_values(part, ctx):
    """f at the linearisation point of each cell of ``part`` (a chunk of
    the grid: ``first`` is its first mode number), checked: (K, n)."""
    point, n, guessed = ctx["point"], ctx["n"], ctx["guessed"]
    pts = part["pts"]
    f0 = np.empty((len(part["cells"]), n))
    for j, cell in enumerate(part["cells"]):
        k = part["first"] + j
        try:
            val = point(pts[j, :n], pts[j, n:])
        except Exception as exc:
            if not guessed:
                raise
            raise LinearizationError(
                f"f(x, u) failed when called with a state of length {n} "
                f"(a guess from the {ctx['ngrid']} gridded coordinates: no "
                f"nstates, x_range or system gives the size): "
                f"{type(exc).__name__}: {exc}. Pass nstates= (the length "
                "of x).", cell=cell) from exc
        if val.shape != (n,):
            hint = (f" The state size {n} is a guess from the gridded "
                    f"coordinates: pass nstates={val.size} if x has "
                    f"{val.size} entries." if guessed else "")
            raise LinearizationError(
                f"f returned {val.size} values at the centre of cell {cell} "
                f"(mode {k}); dx/dt needs {n}.{hint}", cell=cell)
        if not np.all(np.isfinite(val)):
            raise LinearizationError(
                f"f returned NaN/inf at the centre of cell {cell} (mode {k}),"
                f" x = {_fmt(pts[j, :n])}, u = {_fmt(pts[j, n:])}; f must be "
                "finite on every cell (change the edges or x_range).",
                cell=cell)
        f0[j] = val
    return f0


def _cell_jacobians(part, ctx):
    """`_jacobians` of the cells of ``part``: (A, B, dJ)."""
    return _jacobians(ctx["point"], ctx["fvec"], ctx["jacobian"],
                      part["pts"], ctx["n"], ctx["p"], part["cells"],
                      (part["blo"], part["bhi"]), ctx["indep"],
                      first=part["first"])


def _cell_errors(part, ctx):
    """The linearisation-error bound of each cell of ``part``: a list of
    (bound, row bounds, significant rows, report fields)."""
    n, d, method = ctx["n"], ctx["n"] + ctx["p"], ctx["method"]
    free, coords = ctx["free"], ctx["coords"]
    point, fvec = ctx["point"], ctx["fvec"]
    hessian_bound, H0 = ctx["hessian_bound"], ctx["H0"]
    safety, unit = ctx["safety"], ctx["unit"]
    blo, bhi, pts = part["blo"], part["bhi"], part["pts"]
    As, Bs, offsets = part["As"], part["Bs"], part["offsets"]
    dJ, jerr = part["dJ"], part["jerr"]
    rho, radius = part["rho"], part["radius"]
    out = []
    for j, cell in enumerate(part["cells"]):
        k = part["first"] + j
        info = dict(samples=0, sampled_max=None, safety=None,
                    hessian_bound=None)
        if method == "rigorous":
            H = _as_hessian(hessian_bound(blo[j].copy(), bhi[j].copy()), n,
                            d, cell, k) if callable(hessian_bound) else H0
            if np.ndim(H) == 0:
                if H == 0:
                    # f affine on the box: its central differences are
                    # exact up to rounding (the error estimate is rounding
                    # noise)
                    bound, rows = 0.0, np.zeros(n)
                else:
                    _need_finite(blo[j], bhi[j], n, cell, k, "rigorous",
                                 free, coords=coords)
                    bound = 0.5 * H * radius[j] ** 2 + jerr[j] * radius[j]
                    rows = 0.5 * H * radius[j] ** 2 \
                        + np.linalg.norm(dJ[j], axis=1) * radius[j]
            else:
                rows = _row_bounds(H, dJ[j], rho[j], n, cell, k)
                bound = float(np.linalg.norm(rows))
            sig = rows > 0
            info["hessian_bound"] = H
        else:
            _need_finite(blo[j], bhi[j], n, cell, k, "sampled", free,
                         coords=coords)
            Z = np.repeat(pts[j][:, None], unit.shape[0], axis=1)
            Z[free] = (blo[j][free][:, None]
                       + (bhi[j] - blo[j])[free][:, None] * unit.T)
            vals = _columns(point, fvec, n, Z)
            bad = ~np.all(np.isfinite(vals), axis=0)
            if np.any(bad):
                z = Z[:, int(np.argmax(bad))]
                raise LinearizationError(
                    f"f returned NaN/inf in cell {cell} (mode {k}) at x = "
                    f"{_fmt(z[:n])}, u = {_fmt(z[n:])}; f must be finite on "
                    "the whole cell and input range.", cell=cell)
            lin = As[j] @ Z[:n] + Bs[j] @ Z[n:] + offsets[j][:, None]
            smax = float(np.max(np.linalg.norm(vals - lin, axis=0)))
            bound = safety * smax
            rows = safety * np.max(np.abs(vals - lin), axis=1)
            scale = np.max(np.abs(vals) + np.abs(lin), axis=1)
            sig = rows > ROW_NOISE_RTOL * scale
            info.update(samples=Z.shape[1], sampled_max=smax, safety=safety)
        out.append((bound, rows, sig, info))
    return out


def _need_finite(lo, hi, n, cell, k, method, free=None, coords=None):
    """An error bound over an unbounded box is infinite: refuse it, and
    advise only what makes the box finite for that coordinate (a finite
    range; ``bounded=True`` only for a gridded state coordinate, whose
    outer cells it ends; ``independent_of=`` when f does not depend on
    it)."""
    ok = np.isfinite(lo) & np.isfinite(hi)
    if free is not None:
        ok = ok | ~free
    bad = np.flatnonzero(~ok)
    if bad.size:
        j = int(bad[0])
        if j < n:
            what = f"state coordinate {j}"
            gridded = coords is not None and j in tuple(coords)
            edge = ("bounded=True (outer cells end at the outermost edges)"
                    if gridded else
                    f"(x[{j}] is not gridded, so bounded=True does not "
                    "bound it)")
            fix = (f"x_range with finite bounds for x[{j}] (the box the state "
                   f"stays in), {edge}, or "
                   f"independent_of=({j},) if f does not depend on x[{j}]")
        else:
            what = f"input {j - n}"
            fix = (f"u_range with finite bounds for u[{j - n}] (the range "
                   "the input stays in)")
        if method == "rigorous":
            fix += (", or a per-coordinate hessian_bound array with zeros "
                    f"in every entry of coordinate {j} together with "
                    "jacobian= (exact derivatives) if f is affine in it")
        raise LinearizationError(
            f"cell {cell} (mode {k}) is unbounded in {what}, so a {method} "
            f"linearisation-error bound over it would be infinite.  Pass "
            f"{fix}.", cell=cell, coordinate=j)


def _frozen(a):
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def _independent(value, n, coords):
    """``independent_of`` as a sorted tuple of state indices."""
    if value is None:
        return ()
    try:
        idx = [int(c) for c in np.atleast_1d(np.asarray(value))]
    except (TypeError, ValueError):
        raise ModelError(f"independent_of must be a sequence of state "
                         f"indices, got {value!r}.") from None
    for c in idx:
        if not 0 <= c < n:
            raise ModelError(
                f"independent_of: state coordinate {c} is out of range for "
                f"{n} states (0-based indices).")
        if c in coords:
            raise ModelError(
                f"independent_of: state coordinate {c} is gridded (coords "
                f"{list(coords)}); a coordinate f does not depend on needs "
                "no grid, so drop it from the edges.")
    if len(set(idx)) != len(idx):
        raise ModelError(f"independent_of {idx} repeats a coordinate.")
    return tuple(sorted(idx))


def _as_hessian(H, n, d, cell, k):
    """A scalar H >= 0, or the per-row array (n, d, d) >= 0."""
    where = "" if cell is None else f" for cell {cell} (mode {k})"
    try:
        arr = np.array(H, dtype=float)
    except (TypeError, ValueError):
        raise LinearizationError(
            f"hessian_bound{where} must be a number or an array (n, n + p, "
            f"n + p), got {type(H).__name__}.", cell=cell) from None
    if arr.ndim == 0:
        val = float(arr)
        if not (np.isfinite(val) and val >= 0):
            raise (ModelError if cell is None else LinearizationError)(
                f"hessian_bound{where} must be finite and >= 0, got "
                f"{H!r}." if cell is None else
                f"hessian_bound returned {H!r}{where}; it must be finite "
                "and >= 0.", **({} if cell is None else {"cell": cell}))
        return val
    if arr.shape != (n, d, d):
        raise DimensionError(
            f"hessian_bound{where} has shape {arr.shape}; give a scalar or "
            f"the per-row bounds H[k][i, j] >= |d^2 f_k / dz_i dz_j| of "
            f"shape ({n}, {d}, {d}) (z = (x, u)).")
    bad = np.argwhere(~(np.isfinite(arr) & (arr >= 0)))
    if bad.size:
        r, i, j = (int(v) for v in bad[0])
        raise LinearizationError(
            f"hessian_bound{where}: entry H[{r}][{i}, {j}] = "
            f"{arr[r, i, j]!r}; every entry must be finite and >= 0.",
            cell=cell, row=r, coordinate=i)
    arr.flags.writeable = False
    return arr


def _row_bounds(H, dJ, rho, n, cell, k):
    """Per-row Taylor bound 1/2 rho' H_k rho + dJ_k . rho (0 * inf = 0).

    |r_k(z)| <= 1/2 sum_ij H[k][i, j] |dz_i| |dz_j| + sum_j dJ[k, j] |dz_j|
    is increasing in every |dz_j|, and |dz_j| <= rho_j on the box, so the
    maximum over the box is the value at rho (a corner)."""
    out = np.zeros(H.shape[0])
    fin = np.isfinite(rho)
    rf = np.where(fin, rho, 0.0)
    for r in range(H.shape[0]):
        Hr = H[r]
        if not np.any(Hr):
            continue            # row affine on the box (as H = 0)
        used = np.any(Hr != 0, axis=0) | np.any(Hr != 0, axis=1) \
            | (dJ[r] != 0)
        bad = np.flatnonzero(used & ~fin)
        if bad.size:
            j = int(bad[0])
            what = f"x[{j}]" if j < n else f"u[{j - n}]"
            raise LinearizationError(
                f"row {r} of f needs a finite range in {what} (coordinate "
                f"{j}) on cell {cell} (mode {k}): hessian_bound[{r}] "
                + ("is nonzero there" if np.any(Hr[j]) or np.any(Hr[:, j])
                   else "is nonzero and the numerical Jacobian entry "
                   f"({r}, {j}) has an estimated error")
                + f", so the bound would be infinite.  Give a finite range "
                f"for {what}" + (f", or independent_of=({j},) if f does "
                                 f"not depend on it" if j < n else "")
                + ", or jacobian= (exact derivatives) if row "
                f"{r} is affine in {what}.", cell=cell, row=r, coordinate=j)
        out[r] = 0.5 * rf @ Hr @ rf + dJ[r] @ rf
    return out


def _physical_channel(value, n):
    if value is None:
        return None
    M = np.array(value, dtype=float)
    if M.ndim == 1 and M.size == n:
        M = M.reshape(n, 1)
    if M.ndim != 2 or M.shape[0] != n or not np.all(np.isfinite(M)):
        raise DimensionError(
            f"disturbance_matrix has shape {M.shape}; give a finite (n, q) = "
            f"({n}, q) matrix whose columns span the directions of the "
            "physical disturbance.")
    return M


def _structure(row_errors, sig, rows, phys, dist, method, cells, n):
    """The `DisturbanceStructure` of ``disturbance_rows`` / the physical
    channel, or None when neither was given."""
    if rows is None:
        return None
    E = np.array(row_errors, dtype=float).reshape(len(cells), n)
    if isinstance(rows, str):
        if rows != "auto":
            raise ModelError(f"disturbance_rows must be 'auto', a sequence "
                             f"of rows or None, got {rows!r}.")
        rows = tuple(int(r) for r in np.flatnonzero(sig.any(axis=0)))
    else:
        try:
            rows = tuple(sorted(int(r) for r in np.atleast_1d(rows)))
        except (TypeError, ValueError):
            raise ModelError(f"disturbance_rows must be 'auto', a sequence "
                             f"of rows or None, got {rows!r}.") from None
        if len(set(rows)) != len(rows) or any(not 0 <= r < n for r in rows):
            raise ModelError(f"disturbance_rows {list(rows)} must be "
                             f"distinct rows of f in 0..{n - 1}.")
        for r in range(n):
            if r not in rows and sig[:, r].any():
                k = int(np.argmax(E[:, r] * sig[:, r]))
                raise LinearizationError(
                    f"row {r} of f carries a linearisation error of "
                    f"{E[k, r]:.3g} on cell {cells[k]} (mode {k}) but is not "
                    f"in disturbance_rows {list(rows)}; add row {r}, or pass "
                    "disturbance_rows='auto'.", cell=cells[k], row=r)
    if phys is None and dist > 0:
        # the external disturbance may act in every direction
        D = np.eye(n)
    else:
        cols = [np.eye(n)[:, list(rows)]]
        if phys is not None:
            cols.append(phys)
        M = np.hstack(cols)
        support = np.flatnonzero(np.any(M != 0, axis=1))
        if M.size and np.linalg.matrix_rank(M) == support.size:
            D = np.eye(n)[:, support]      # a coordinate subspace
        elif M.size:
            U, s, _ = np.linalg.svd(M, full_matrices=False)
            tol = max(M.shape) * np.finfo(float).eps * s[0]
            D = U[:, s > tol]
        else:
            D = np.zeros((n, 0))
    inside = np.abs(D @ D.T - np.eye(n)).max(axis=0) <= 1e-12 \
        if D.size else np.zeros(n, dtype=bool)      # unit vectors in range D
    out_rows = [r for r in range(n) if not inside[r]]
    remainder = float(np.max(np.linalg.norm(E[:, out_rows], axis=1))) \
        if out_rows and E.size else 0.0
    return DisturbanceStructure(
        matrix=_frozen(D), rows=rows,
        physical=None if phys is None else _frozen(phys),
        row_error=_frozen(E.max(axis=0) if E.size else np.zeros(n)),
        row_method=tuple(method for _ in range(n)), remainder=remainder)


def _jacobians(point, fvec, jacobian, pts, n, p, cells, boxes, indep=(),
               first=0):
    """A_i, B_i per cell and the error bound dJ (K, n, n + p) of each entry.

    A numerical Jacobian is cleaned with its own error estimate e (from
    `scipy.differentiate.jacobian`): an entry with |J| <= JACOBIAN_NOISE
    * e is rounding noise and becomes exactly 0.  The true entry then
    lies within e + |J| of the 0 kept, so dJ = e + |J - J_clean|: the
    linearisation-error bound counts dJ (``sum_j dJ[k, j] rho_j`` per
    row), and the sampled estimate is measured against the cleaned model
    itself.  The columns of ``indep`` are exactly 0 (f does not depend on
    those coordinates) with dJ = 0; a column that is not noise there
    raises `LinearizationError` naming the row and coordinate.  ``cells``
    may be a chunk of the grid: ``first`` is the mode number of its first
    cell (for the messages)."""
    K = len(cells)
    d = n + p
    As, Bs = np.empty((K, n, n)), np.empty((K, n, p))
    dJ = np.zeros((K, n, d))
    if jacobian is not None:
        for k, cell in enumerate(cells):
            try:
                A, B = jacobian(pts[k, :n].copy(), pts[k, n:].copy())
            except (TypeError, ValueError) as exc:
                raise LinearizationError(
                    f"jacobian(x, u) failed at the centre of cell {cell} "
                    f"(mode {first + k}): {exc}; it must return (A, B).",
                    cell=cell) from exc
            A = np.asarray(A, dtype=float)
            B = np.asarray(B, dtype=float)
            if A.size == n * n and A.ndim < 2:
                A = A.reshape(n, n)
            if B.size == n * p and B.ndim < 2:
                B = B.reshape(n, p)
            if A.shape != (n, n) or B.shape != (n, p):
                raise LinearizationError(
                    f"jacobian(x, u) at the centre of cell {cell} "
                    f"(mode {first + k}) "
                    f"returned A of shape {A.shape} and B of shape "
                    f"{B.shape}; expected ({n}, {n}) and ({n}, {p}).",
                    cell=cell)
            if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
                raise LinearizationError(
                    f"jacobian(x, u) returned NaN/inf at the centre of cell "
                    f"{cell} (mode {first + k}).", cell=cell)
            for c in indep:
                if np.any(A[:, c] != 0):
                    r = int(np.argmax(np.abs(A[:, c])))
                    raise LinearizationError(
                        f"jacobian(x, u) at the centre of cell {cell} (mode "
                        f"{first + k}) has A[{r}, {c}] = {A[r, c]:.3g}, but "
                        f"independent_of says f does not depend on x[{c}]; "
                        f"remove {c} from independent_of or fix the "
                        "Jacobian.", cell=cell, row=r, coordinate=c)
            As[k], Bs[k] = A, B
        return As, Bs, dJ
    from scipy.differentiate import jacobian as sp_jacobian

    def g(Z):
        shp = Z.shape
        flat = Z.reshape(d, -1)
        vals = _columns(point, fvec, n, flat)
        return vals.reshape((n,) + shp[1:])

    # steps well inside each cell's box, so that the differences of an f
    # that is affine per cell stay on one piece
    half = 0.5 * (boxes[1] - boxes[0]).T
    step = np.where(np.isfinite(half) & (half > 0), 0.25 * half, 0.5)
    res = sp_jacobian(g, pts.T.copy(), initial_step=step)   # df (n, d, K)
    df = np.asarray(res.df, dtype=float)
    err = np.asarray(res.error, dtype=float)
    for k, cell in enumerate(cells):
        J = df[:, :, k]
        if not np.all(np.isfinite(J)):
            raise LinearizationError(
                f"the numerical Jacobian of f at the centre of cell {cell} "
                f"(mode {first + k}), x = {_fmt(pts[k, :n])}, u = "
                f"{_fmt(pts[k, n:])}, is not finite (f returns NaN/inf "
                "near that point).", cell=cell)
        e = err[:, :, k]
        e = np.where(np.isfinite(e), e, 0.0)
        noise = np.abs(J) <= JACOBIAN_NOISE * e
        for c in indep:
            if not np.all(noise[:, c]):
                r = int(np.argmax(np.abs(J[:, c]) * ~noise[:, c]))
                raise LinearizationError(
                    f"f depends on x[{c}] at the centre of cell {cell} (mode "
                    f"{first + k}): df_{r}/dx_{c} = {J[r, c]:.3g} "
                    f"(estimated error "
                    f"{e[r, c]:.2g}), but independent_of says it does not; "
                    f"remove {c} from independent_of and give x[{c}] a finite "
                    "range (x_range).", cell=cell, row=r, coordinate=c)
        Jc = np.where(noise, 0.0, J)
        dJ[k] = e + np.abs(J - Jc)
        Jc[:, list(indep)] = 0.0
        dJ[k][:, list(indep)] = 0.0
        As[k], Bs[k] = Jc[:, :n], Jc[:, n:]
    return As, Bs, dJ


def _output_maps(C, out, pts, n, p, cells):
    if C is not None:
        Cm = np.array(C, dtype=float)
        if Cm.ndim == 1:
            Cm = Cm.reshape(1, -1)
        if Cm.ndim != 2 or Cm.shape[1] != n or not np.all(np.isfinite(Cm)):
            raise DimensionError(
                f"C has shape {Cm.shape}; give a finite (k, {n}) matrix.")
        return [Cm] * len(cells)
    if out is None:
        return [np.eye(n)] * len(cells)
    from scipy.differentiate import jacobian as sp_jacobian
    rtol = get_default("nonlinear.output_rtol")
    Cs = []
    d = n + p
    for k, cell in enumerate(cells):
        x, u = pts[k, :n], pts[k, n:]
        y = out(x, u)

        def g(Z):
            flat = Z.reshape(d, -1)
            vals = np.column_stack([out(flat[:n, j], flat[n:, j])
                                    for j in range(flat.shape[1])])
            return vals.reshape((y.size,) + Z.shape[1:])

        J = np.asarray(sp_jacobian(g, pts[k].copy()).df, dtype=float)
        Ck, Dk = J[:, :n], J[:, n:]
        scale = max(1.0, float(np.linalg.norm(y)),
                    float(np.linalg.norm(Ck, 2) * np.linalg.norm(x)))
        if (np.linalg.norm(Dk) > rtol * scale
                or np.linalg.norm(y - Ck @ x) > rtol * scale):
            raise LinearizationError(
                f"the output map of the system is not y = C x at the centre "
                f"of cell {cell} (mode {k}): ||dh/du|| = "
                f"{np.linalg.norm(Dk):.3g}, ||h - C x|| = "
                f"{np.linalg.norm(y - Ck @ x):.3g}; PWA modes have y = C_i x. "
                "Pass C= explicitly.", cell=cell)
        Ck = np.where(np.abs(Ck) <= rtol * scale, 0.0, Ck)
        Cs.append(Ck)
    return Cs
