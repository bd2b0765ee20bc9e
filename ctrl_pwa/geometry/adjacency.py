"""Which regions of a partition can meet: candidate filtering and the
facet adjacency of the regions X^i = {E_i x >= f_i} of paper eq. (1).

The paper's method is meant for PWA systems "with a great number of
partitions".  Deciding for every pair of regions with a linear program
whether they overlap (or share a facet) costs O(N^2) LPs.  This module
decides most pairs without any LP, exactly:

* Every row ``E_k x >= f_k`` is normalised to a unit normal ``d`` and an
  offset, and rows with the same normal up to sign share a *direction*.
  Along a direction ``d`` each region lies in an interval
  ``lo <= d.x <= hi`` (``lo`` from its rows with normal ``+d``, ``hi`` from
  those with ``-d``; +-inf where it has none).  These intervals are outer
  bounds, so two regions whose intervals along some direction overlap by at
  most ``tol`` cannot have an intersection with interior (its Chebyshev
  radius is at most half the overlap).  Only the pairs whose intervals
  overlap in every direction are *candidates*; they are found by sorting
  along one direction (a sweep), never by looping over all pairs.
* The candidates whose intervals overlap with width > ``tol`` in every
  direction may overlap: one Chebyshev LP decides.  Those that touch in
  exactly one direction (``|overlap| <= tol``) and overlap in all others may
  share a facet: one Chebyshev LP inside the common hyperplane decides.
  Pairs touching in two or more directions meet in at most an
  (n-2)-dimensional set (a corner) and share no facet.

Two regions share a facet when their intersection is (n-1)-dimensional:
it then spans a hyperplane that is a facet of both, and any H-description
of a full-dimensional polyhedron has a row for each of its facets, so the
hyperplane is one of the directions above and the pair is a candidate.
The results are the same as the brute-force LPs over all pairs (the tests
compare them on random strips, boxes, cones and hyperplane arrangements).

This is an extension beyond the paper; see ``docs/scale.md``.
"""

import itertools

import numpy as np
from scipy.optimize import linprog

from ..config import get_default
from ..errors import DimensionError

__all__ = ["RegionAdjacency", "region_adjacency"]

#: Normals are grouped into directions after rounding to this many decimals
#: (a grouping key only: two normals that round differently are simply
#: treated as different directions, which makes the filter weaker, never
#: wrong).
_DIRECTION_DECIMALS = 9


def _chebyshev(E, f, A_eq=None, b_eq=None, norms=None):
    """Chebyshev centre and radius of {E x >= f} (optionally within
    {A_eq x = b_eq}, with ``norms`` the row norms projected on that
    subspace).  Returns (centre or None, radius)."""
    n = E.shape[1]
    if norms is None:
        norms = np.linalg.norm(E, axis=1)
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-E, norms[:, None]])
    Aeq = None if A_eq is None else np.hstack(
        [A_eq, np.zeros((A_eq.shape[0], 1))])
    res = linprog(c, A_ub=A_ub, b_ub=-f, A_eq=Aeq, b_eq=b_eq,
                  bounds=[(None, None)] * n + [(None, 1.0)], method="highs")
    if res.status != 0:
        return None, -np.inf
    return res.x[:n], float(res.x[-1])


class RegionRows:
    """All rows of a family of polyhedra, normalised and grouped."""

    def __init__(self, regions):
        self.nregions = len(regions)
        self.dim = regions[0].dim if regions else 0
        Es = [np.asarray(R.E, dtype=float) for R in regions]
        fs = [np.asarray(R.f, dtype=float) for R in regions]
        counts = np.array([E.shape[0] for E in Es], dtype=int)
        self.owner = np.repeat(np.arange(self.nregions), counts)
        self.E = np.vstack(Es) if Es else np.zeros((0, self.dim))
        self.f = np.concatenate(fs) if fs else np.zeros(0)
        self.norms = np.linalg.norm(self.E, axis=1)
        self.starts = np.concatenate([[0], np.cumsum(counts)])
        ok = self.norms > 0
        U = np.zeros_like(self.E)
        U[ok] = self.E[ok] / self.norms[ok, None]
        off = np.zeros_like(self.f)
        off[ok] = self.f[ok] / self.norms[ok]
        # canonical sign: first nonzero component positive
        lead = np.zeros(len(U))
        if len(U):
            idx = np.argmax(np.abs(U) > 1e-12, axis=1)
            lead = U[np.arange(len(U)), idx]
        sign = np.where(lead >= 0, 1.0, -1.0)
        key = np.round(U * sign[:, None], _DIRECTION_DECIMALS) + 0.0
        if len(U):
            dirs, dir_id = np.unique(key[ok], axis=0, return_inverse=True)
        else:
            dirs, dir_id = np.zeros((0, self.dim)), np.zeros(0, dtype=int)
        self.dirs = dirs
        self.row_dir = np.full(len(U), -1, dtype=int)
        self.row_dir[ok] = np.asarray(dir_id).reshape(-1)
        self.row_sign = sign
        self.row_off = off * 1.0
        self.ndirs = len(dirs)
        # along direction d: sign +1 rows give d.x >= off, sign -1 rows
        # (normal -d) give -d.x >= off, i.e. d.x <= -off
        lo = {}
        hi = {}
        for r in np.flatnonzero(ok):
            d, i = int(self.row_dir[r]), int(self.owner[r])
            if sign[r] > 0:
                k = (d, i)
                lo[k] = max(lo.get(k, -np.inf), off[r])
            else:
                k = (d, i)
                hi[k] = min(hi.get(k, np.inf), -off[r])
        # per direction: regions with a finite bound and their intervals
        self.bounds = {}
        keys = set(lo) | set(hi)
        per = {}
        for d, i in keys:
            per.setdefault(d, []).append(i)
        for d, regs in per.items():
            regs = np.array(sorted(regs), dtype=int)
            L = np.array([lo.get((d, i), -np.inf) for i in regs])
            H = np.array([hi.get((d, i), np.inf) for i in regs])
            self.bounds[d] = (regs, L, H)

    def interval(self, d):
        """Dense (lo, hi) arrays of every region along direction ``d``."""
        lo = np.full(self.nregions, -np.inf)
        hi = np.full(self.nregions, np.inf)
        regs, L, H = self.bounds[d]
        lo[regs] = L
        hi[regs] = H
        return lo, hi


def _sweep_pairs(lo, hi, tol):
    """Pairs (i, j), i < j, whose closed intervals [lo, hi] meet within
    ``tol``.  Sorting by ``lo`` makes this O(N log N + pairs) instead of
    O(N^2)."""
    order = np.argsort(lo, kind="stable")
    slo = lo[order]
    stop = np.searchsorted(slo, hi[order] + tol, side="right")
    out_i, out_j = [], []
    for a in np.flatnonzero(stop > np.arange(len(order)) + 1):
        js = order[a + 1:stop[a]]
        out_i.append(np.full(len(js), order[a]))
        out_j.append(js)
    if not out_i:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    I, J = np.concatenate(out_i), np.concatenate(out_j)
    return np.minimum(I, J), np.maximum(I, J)


def candidate_pairs(rows, tol):
    """Pairs i < j whose intervals meet (closed, within ``tol``) along every
    direction, with the number of directions in which they only touch
    (``|overlap| <= tol``) and the first such direction.  Returns
    (I, J, ntouch, touch_dir).  ``tol`` None means
    ``defaults["polyhedron.interior_rtol"]``, read at call time."""
    tol = get_default("polyhedron.interior_rtol", tol)
    n = rows.nregions
    if rows.bounds:
        d0 = max(sorted(rows.bounds), key=lambda d: len(rows.bounds[d][0]))
        I, J = _sweep_pairs(*rows.interval(d0), tol)
    else:
        I, J = np.triu_indices(n, 1)
    ntouch = np.zeros(len(I), dtype=int)
    tdir = np.full(len(I), -1, dtype=int)
    keep = np.ones(len(I), dtype=bool)
    for d in sorted(rows.bounds):
        if not len(I):
            break
        lo, hi = rows.interval(d)
        with np.errstate(invalid="ignore"):
            w = np.minimum(hi[I], hi[J]) - np.maximum(lo[I], lo[J])
        w = np.where(np.isnan(w), np.inf, w)
        keep &= w >= -tol
        touch = np.abs(w) <= tol
        tdir = np.where(touch & (ntouch == 0), d, tdir)
        ntouch += touch
    return I[keep], J[keep], ntouch[keep], tdir[keep]


class RegionAdjacency:
    """Facet adjacency and overlaps of a family of regions, computed once
    (paper eq. (1): the regions X^i of a PWA system).

    Built by `region_adjacency`; `ctrl_pwa.PWASystem` keeps one (its
    ``adjacency`` property) and uses it for its overlap check, for
    `~ctrl_pwa.PWASystem.mode` and for the admissible pairs.  An extension
    beyond the paper; see ``docs/scale.md``.

    Parameters
    ----------
    regions : list of Polyhedron
        All in the same R^n.
    tol : float, optional
        Interior tolerance (default
        ``defaults['polyhedron.interior_rtol']``, read at call time), as in
        `Polyhedron.has_interior`: intersections with a Chebyshev radius
        of at most ``tol * max(1, ||centre||)`` are not overlaps or facets.
    facets : bool, optional
        True (default): decide the facet pairs now; False: only the
        overlaps, the facets on first use of `facets` or `neighbors`.

    Attributes
    ----------
    nregions : int
    facets : list of (int, int)
        Pairs ``i < j`` whose intersection is (n-1)-dimensional (they share
        a facet), sorted.
    overlaps : list of (int, int, ndarray)
        Pairs ``i < j`` whose intersection has interior, with a witness
        point (the Chebyshev centre of the intersection).
    contacts : list of (int, int)
        Every candidate pair ``i < j`` whose outer intervals meet in every
        direction: a superset of the pairs that share any boundary point
        (facet or corner); the simulator may look for the next region
        among them.
    nlp : int
        How many LPs the construction solved (for the benchmarks).

    Examples
    --------
    Three strips of the line:

    >>> import ctrl_pwa as cp
    >>> regs = [cp.Polyhedron([[-1.0]], [0.0]),              # x <= 0
    ...         cp.Polyhedron([[1.0], [-1.0]], [0.0, -1.0]), # 0 <= x <= 1
    ...         cp.Polyhedron([[1.0]], [1.0])]               # x >= 1
    >>> adj = cp.region_adjacency(regs)
    >>> adj.facets, adj.overlaps, adj.neighbors(1)
    ([(0, 1), (1, 2)], [], [0, 2])
    >>> adj.locate([0.5]), adj.locate([1.0]), adj.locate([1.0], hint=2)
    (1, 1, 2)
    """

    def __init__(self, regions, *, tol=None, facets=True):
        tol = get_default("polyhedron.interior_rtol", tol)
        self.tol = float(tol)
        self._regions = list(regions)
        self.nregions = len(self._regions)
        self.nlp = 0
        rows = RegionRows(self._regions)
        self._rows = rows
        if self.nregions > 1:
            I, J, nt, td = candidate_pairs(rows, self.tol)
        else:
            I = J = nt = td = np.zeros(0, dtype=int)
        self.contacts = sorted(zip(I.tolist(), J.tolist()))
        self._cand = (I, J, nt, td)
        self.overlaps = []
        for i, j in zip(I[nt == 0].tolist(), J[nt == 0].tolist()):
            c = self._overlap_witness(i, j)
            if c is not None:
                self.overlaps.append((i, j, c))
        self.overlaps.sort(key=lambda t: (t[0], t[1]))
        self._facets = None
        self._nbrs = None
        self._contact_nbrs = None
        if facets:
            self._build_facets()

    @classmethod
    def from_grid(cls, regions, shape, *, tol=None):
        """The adjacency of the boxes of a grid, read off the cell indices
        (no LP; the regions X^i of paper eq. (1) on a box grid, an
        extension beyond the paper, see ``docs/scale.md``).

        ``regions`` are the cells of a grid of ``shape`` cells in C order
        of the grid index, as built by `ctrl_pwa.GriddedPWASystem`.  Boxes
        of a grid with strictly increasing edges never overlap; two cells
        share a facet exactly when their indices differ by one in one
        coordinate (their boxes then meet on a common edge hyperplane and
        overlap with interior in every other coordinate), and they meet at
        all (a contact, corners included) when the indices differ by at
        most one in every coordinate.  These are the pairs the generic
        construction finds with LPs.  The boxes are not checked: give the
        cells of one grid with strictly increasing edges.

        Parameters
        ----------
        regions : list of Polyhedron
            The grid's boxes, one per cell, in C order of the cell index.
        shape : tuple of int
            Cells per gridded coordinate; ``prod(shape) == len(regions)``.
        tol : float, optional
            Interior tolerance kept for `locate` and `contains_all`
            (default ``defaults['polyhedron.interior_rtol']``, read at
            call time), as in `RegionAdjacency`.

        Returns
        -------
        RegionAdjacency
            With ``nlp == 0`` and no overlaps.

        Raises
        ------
        DimensionError
            When ``prod(shape)`` differs from the number of regions.

        Examples
        --------
        Two unit boxes side by side on a 2 x 1 grid of the line:

        >>> import ctrl_pwa as cp
        >>> boxes = [cp.Polyhedron.box([0.0], [1.0]),
        ...          cp.Polyhedron.box([1.0], [2.0])]
        >>> adj = cp.RegionAdjacency.from_grid(boxes, (2,))
        >>> adj.facets, adj.nlp, adj.locate([1.5])
        ([(0, 1)], 0, 1)
        """
        self = cls.__new__(cls)
        self.tol = float(get_default("polyhedron.interior_rtol", tol))
        self._regions = list(regions)
        self.nregions = len(self._regions)
        self.nlp = 0
        self._rows = RegionRows(self._regions)
        shape = tuple(int(s) for s in shape)
        if int(np.prod(shape)) != self.nregions:
            raise DimensionError(
                f"the grid has {int(np.prod(shape))} cells {shape} but "
                f"{self.nregions} regions were given; give one region per "
                "cell (C order).")
        lin = np.arange(self.nregions).reshape(shape)
        m = len(shape)

        def pairs(offset):
            src = tuple(slice(0, s - o) if o >= 0 else slice(-o, s)
                        for s, o in zip(shape, offset))
            dst = tuple(slice(o, s) if o >= 0 else slice(0, s + o)
                        for s, o in zip(shape, offset))
            return lin[src].reshape(-1), lin[dst].reshape(-1)

        facets = []
        for d in range(m):
            a, b = pairs(tuple(int(k == d) for k in range(m)))
            facets.extend(zip(a.tolist(), b.tolist()))
        self._facets = sorted(facets)
        contacts = []
        for off in itertools.product((-1, 0, 1), repeat=m):
            if any(off):
                a, b = pairs(off)
                keep = a < b
                contacts.extend(zip(a[keep].tolist(), b[keep].tolist()))
        self.contacts = sorted(contacts)
        self.overlaps = []
        nb = [[] for _ in range(self.nregions)]
        for i, j in self._facets:
            nb[i].append(j)
            nb[j].append(i)
        self._nbrs = [sorted(v) for v in nb]
        self._contact_nbrs = None
        self._cand = None           # facets are known: no LP candidates
        return self

    # -- LPs -------------------------------------------------------------
    def _overlap_witness(self, i, j):
        Ri, Rj = self._regions[i], self._regions[j]
        E = np.vstack([Ri.E, Rj.E])
        f = np.concatenate([Ri.f, Rj.f])
        self.nlp += 1
        c, r = _chebyshev(E, f)
        if c is None:
            return None
        if r > self.tol * max(1.0, float(np.linalg.norm(c))):
            return c
        return None

    def _facet_lp(self, i, j, d):
        """Chebyshev radius of R_i cap R_j inside the hyperplane of
        direction ``d`` where they touch."""
        rows = self._rows
        u = rows.dirs[d]
        lo_i, hi_i = rows.interval(d)
        # the common hyperplane u.x = c: the touching ends
        a = max(lo_i[i], lo_i[j])
        b = min(hi_i[i], hi_i[j])
        c0 = a if np.isfinite(a) else b
        Ri, Rj = self._regions[i], self._regions[j]
        E = np.vstack([Ri.E, Rj.E])
        f = np.concatenate([Ri.f, Rj.f])
        rid = np.concatenate([rows.row_dir[rows.starts[i]:rows.starts[i + 1]],
                              rows.row_dir[rows.starts[j]:rows.starts[j + 1]]])
        keep = rid != d
        E, f = E[keep], f[keep]
        proj = E - np.outer(E @ u, u)
        norms = np.linalg.norm(proj, axis=1)
        self.nlp += 1
        if E.shape[0] == 0:
            return np.inf, u * c0
        cx, r = _chebyshev(E, f, A_eq=u[None, :], b_eq=[c0], norms=norms)
        if cx is None:
            return -np.inf, None
        return r, cx

    def _build_facets(self):
        I, J, nt, td = self._cand
        sel = np.flatnonzero(nt == 1)
        facets = []
        for k in sel:
            i, j, d = int(I[k]), int(J[k]), int(td[k])
            r, cx = self._facet_lp(i, j, d)
            if cx is not None and r > self.tol * max(
                    1.0, float(np.linalg.norm(cx))):
                facets.append((i, j))
        self._facets = sorted(facets)
        nb = [[] for _ in range(self.nregions)]
        for i, j in self._facets:
            nb[i].append(j)
            nb[j].append(i)
        self._nbrs = [sorted(v) for v in nb]

    # -- queries ------------------------------------------------------------
    @property
    def facets(self):
        """Pairs (i, j), i < j, sharing a facet (computed on first use)."""
        if self._facets is None:
            self._build_facets()
        return list(self._facets)

    def neighbors(self, i):
        """Regions sharing a facet with region ``i`` (sorted list) among
        the regions X^i of paper eq. (1); an extension beyond the
        paper, see ``docs/scale.md``.

        Parameters
        ----------
        i : int
            Region index (0-based).

        Returns
        -------
        list of int

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> regs = [cp.Polyhedron([[-1.0]], [0.0]), cp.Polyhedron([[1.0]], [0.0])]
        >>> cp.region_adjacency(regs).neighbors(0)
        [1]
        """
        if self._nbrs is None:
            self._build_facets()
        return list(self._nbrs[int(i)])

    def contact_neighbors(self, i):
        """Regions that may share any boundary point with region ``i``
        (a superset of `neighbors`, corners included; no LP).  An
        extension beyond the paper (regions of paper eq. (1)); see
        ``docs/scale.md``.

        Parameters
        ----------
        i : int
            Region index (0-based).

        Returns
        -------
        list of int

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> regs = [cp.Polyhedron.box([0, 0], [1, 1]),
        ...         cp.Polyhedron.box([1, 1], [2, 2])]    # touch at a corner
        >>> adj = cp.region_adjacency(regs)
        >>> adj.neighbors(0), adj.contact_neighbors(0)
        ([], [1])
        """
        if self._contact_nbrs is None:
            nb = [[] for _ in range(self.nregions)]
            for a, b in self.contacts:
                nb[a].append(b)
                nb[b].append(a)
            self._contact_nbrs = [sorted(v) for v in nb]
        return list(self._contact_nbrs[int(i)])

    def contains_all(self, x, *, tol=None):
        """Boolean array: which regions X^i of paper eq. (1) contain
        ``x`` (the test of `Polyhedron.contains`, vectorised over all rows
        at once; an extension beyond the paper, see ``docs/scale.md``).

        Parameters
        ----------
        x : array_like (n,)
            The point.
        tol : float, optional
            Relative membership tolerance, as in `Polyhedron.contains`;
            default ``defaults['polyhedron.contains_rtol']``, read at call
            time.

        Returns
        -------
        ndarray of bool, shape (nregions,)

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> regs = [cp.Polyhedron([[-1.0]], [0.0]), cp.Polyhedron([[1.0]], [0.0])]
        >>> cp.region_adjacency(regs).contains_all([0.0]).tolist()
        [True, True]
        """
        tol = get_default("polyhedron.contains_rtol", tol)
        rows = self._rows
        x = np.asarray(x, dtype=float).reshape(-1)
        s = rows.E @ x - rows.f
        xn = float(np.linalg.norm(x))
        scale = np.maximum(np.maximum(1.0, np.abs(rows.f)), xn * rows.norms)
        bad = s < -tol * scale
        nbad = np.bincount(rows.owner[bad], minlength=self.nregions)
        return nbad == 0

    def locate(self, x, *, tol=None, hint=None):
        """A region containing ``x``, or None.

        Without ``hint`` the lowest index (as a scan in index order would
        find).  With ``hint`` (e.g. the current mode of a simulation),
        ``hint`` itself if it contains ``x``, else the lowest-index facet
        neighbour of ``hint`` that does, else the lowest-index contact
        neighbour, else the lowest index overall; the cost then does not
        grow with the number of regions when ``x`` is near ``hint``.
        The region of paper eq. (1) that `ctrl_pwa.PWASystem.mode`
        returns; an extension beyond the paper, see ``docs/scale.md``.

        Parameters
        ----------
        x : array_like (n,)
            The point.
        tol : float, optional
            Relative membership tolerance, as in `Polyhedron.contains`;
            default ``defaults['polyhedron.contains_rtol']``, read at call
            time.
        hint : int, optional
            A region to try first (e.g. the current mode of a simulation).

        Returns
        -------
        int or None

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> regs = [cp.Polyhedron([[-1.0]], [0.0]), cp.Polyhedron([[1.0]], [0.0])]
        >>> adj = cp.region_adjacency(regs)
        >>> adj.locate([0.0]), adj.locate([0.0], hint=1), adj.locate([2.0], hint=0)
        (0, 1, 1)
        """
        if hint is not None:
            k = self.locate_near(x, hint, tol=tol)
            if k is not None:
                return k
        inside = np.flatnonzero(self.contains_all(x, tol=tol))
        return int(inside[0]) if len(inside) else None

    def locate_near(self, x, hint, *, tol=None):
        """``hint`` if its region contains ``x``, else the lowest-index
        facet neighbour of ``hint`` that does, else the lowest-index
        contact neighbour, else None: the part of `locate` whose cost does
        not grow with the number of regions (regions of paper eq.
        (1); an extension beyond the paper, see
        ``docs/scale.md``).

        Parameters
        ----------
        x : array_like (n,)
            The point.
        hint : int
            The region to start from.
        tol : float, optional
            Relative membership tolerance, as in `Polyhedron.contains`.

        Returns
        -------
        int or None

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> regs = [cp.Polyhedron([[-1.0]], [0.0]),             # x <= 0
        ...         cp.Polyhedron([[1.0], [-1.0]], [0.0, -1.0]),  # 0..1
        ...         cp.Polyhedron([[1.0]], [5.0])]               # x >= 5
        >>> adj = cp.region_adjacency(regs)
        >>> adj.locate_near([0.5], 0), adj.locate_near([9.0], 0)
        (1, None)
        """
        hint = int(hint)
        if self._regions[hint].contains(x, tol=tol):
            return hint
        for group in (self.neighbors(hint), self.contact_neighbors(hint)):
            for k in group:
                if self._regions[k].contains(x, tol=tol):
                    return k
        return None


def region_adjacency(regions, *, tol=None):
    """Facet adjacency and overlaps of ``regions`` without an LP for every
    pair (see the module docs; an extension beyond the paper, for the
    regions of paper eq. (1)).

    Parameters
    ----------
    regions : list of Polyhedron
        All in the same R^n.
    tol : float, optional
        Interior tolerance (default ``defaults['polyhedron.interior_rtol']``),
        as in `Polyhedron.has_interior`.

    Returns
    -------
    RegionAdjacency

    Examples
    --------
    A 2 x 2 grid of unit boxes: four facets, no overlaps, and the diagonal
    boxes only touch at a corner:

    >>> import ctrl_pwa as cp
    >>> regs = [cp.Polyhedron.box([a, b], [a + 1, b + 1])
    ...         for a in (0, 1) for b in (0, 1)]
    >>> adj = cp.region_adjacency(regs)
    >>> adj.facets, adj.overlaps
    ([(0, 1), (0, 2), (1, 3), (2, 3)], [])
    >>> (0, 3) in adj.contacts, adj.nlp
    (True, 4)
    """
    return RegionAdjacency(list(regions), tol=tol)
