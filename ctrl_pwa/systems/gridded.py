"""`GriddedPWASystem`: a `~ctrl_pwa.PWASystem` (paper eq. (1)) whose
regions are the boxes of a grid, the result of `pwa_from_nonlinear`.

An extension beyond the paper: the boxes and their facet adjacency are
read off the grid (no LP), and a state's cell is found by bisection on the
edges.
"""

import itertools

import numpy as np

from ..config import get_default
from ..errors import DimensionError, OutsideDomainError
from ..geometry.adjacency import RegionAdjacency
from ..geometry.grid import cell_box, check_edges
from .pwa import PWASystem
from .pwa_checks import fmt_point

__all__ = ["GriddedPWASystem"]


# the PWA system on a box grid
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

    def __init__(self, modes, edges, coords, *, bounded=False, offsets=None,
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
        # is read off the grid (RegionAdjacency.from_grid, no LP).
        check_edges(self._edges, self._coords, n)
        ncells = int(np.prod(self._shape))
        if ncells != nmodes:
            raise DimensionError(
                f"the grid has {ncells} cells {self._shape} but {nmodes} "
                "modes were given; give one mode per cell (C order).")
        boxes = [cell_box(self._edges, self._coords, k, n, self._bounded)
                 for k in itertools.product(*(range(s) for s in self._shape))]
        return boxes, RegionAdjacency.from_grid(boxes, self._shape)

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

    def mode(self, x, *, tol=None, hint=None):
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
            k = self._adjacency.locate_near(x, hint, tol=tol)
            if k is not None:
                return k
        cell = self.cell_of(x)
        if cell is not None:
            k = int(np.ravel_multi_index(cell, self._shape))
            if self._regions[k].contains(x, tol=tol):
                return k
        return super().mode(x, tol=tol)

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
            f"state {fmt_point(x)}{when} lies outside the grid of {self.name}: "
            + "; ".join(what) + f". The nearest cell is {cell} (mode {k}). "
            "Widen the edges, or build the model with bounded=False so that "
            "the outermost cells extend to infinity.",
            state=x.copy(), time=time)

    def __repr__(self):
        return (f"GriddedPWASystem(name={self.name!r}, nmodes={self.nmodes}, "
                f"grid={self._shape} over coords {list(self._coords)}, "
                f"nstates={self.nstates}, ninputs={self.ninputs})")
