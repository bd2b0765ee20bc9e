"""Polyhedral sets {x : E x >= f}, the regions X_1^i and X_2^j of the paper.

The paper writes every region as X = {x : E x >= f} (paper eq. (1) and
(3)); `Polyhedron` keeps exactly that convention.
"""

import numpy as np
from scipy.optimize import linprog

from ..errors import (DimensionError, ModelError, PWATypeError, RegionError,
                     real_array)
from ..config import get_default
from .chebyshev import chebyshev_lp, product_ball
from .vertices import dedup, order_along_line, vertex_points

__all__ = ["Polyhedron"]

#: Default half-width of the clipping box of `Polyhedron.plot`.
_PLOT_HALF_WIDTH = 10.0

#: `Polyhedron.remove_duplicate_rows` compares all pairs of rows in one
#: numpy pass up to this many rows (beyond, row by row).
_DEDUP_VECTOR_ROWS = 256
#: ... and in Python floats up to this many entries (rows times n + 1).
_DEDUP_SCALAR_SIZE = 48


def _as_real(name, value):
    return real_array(name, value, "real E and f (E x >= f)")


def _as_finite(name, value, ndim):
    arr = _as_real(name, value)
    if ndim == 2 and arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if ndim == 1:
        arr = np.atleast_1d(arr).reshape(-1)
    if arr.ndim != ndim:
        raise DimensionError(
            f"{name} must be a {ndim}-D array, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ModelError(
            f"{name} contains NaN or inf; give finite numbers "
            "(use fewer rows instead of infinite bounds).")
    return arr


class Polyhedron:
    """Polyhedron {x in R^n : E x >= f} (paper, region X_1^i in
    paper eq. (1)).

    Parameters
    ----------
    E : array_like, shape (b, n)
        Constraint matrix. A polyhedron with no rows (b = 0) is R^n and
        needs ``dim``.
    f : array_like, shape (b,)
        Right-hand side.
    dim : int, optional
        State dimension n, required only when ``E`` has no rows.

    Raises
    ------
    ModelError
        NaN or inf in ``E`` or ``f``.
    DimensionError
        ``f`` does not have one entry per row of ``E``.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> X = cp.Polyhedron([[1, 0], [-1, 0]], [0, -1])   # 0 <= x_0 <= 1
    >>> bool(X.contains([0.5, 3.0])), bool(X.contains([2.0, 0.0]))
    (True, False)
    >>> X.is_cone
    False
    >>> [0.5, 0.0] in X
    True
    """

    def __init__(self, E, f, *, dim=None):
        E = _as_real("E", E)
        if E.size == 0:
            if dim is None:
                if E.ndim == 2:
                    dim = E.shape[1]
                else:
                    raise DimensionError(
                        "Polyhedron with no constraints needs dim=n.")
            E = np.zeros((0, int(dim)))
        E = _as_finite("E", E, 2)
        f = _as_real("f", f)
        f = _as_finite("f", f, 1) if f.size else np.zeros(0)
        if f.shape[0] != E.shape[0]:
            raise DimensionError(
                f"E has {E.shape[0]} rows but f has {f.shape[0]} entries; "
                "give one right-hand side per row of E.")
        if dim is not None and E.shape[1] != dim:
            raise DimensionError(
                f"E has {E.shape[1]} columns but dim={dim}.")
        self.E = E
        self.f = f
        self.E.setflags(write=False)
        self.f.setflags(write=False)
        self._row_norms = np.linalg.norm(E, axis=1)

    # -- basic properties -------------------------------------------------
    @property
    def dim(self):
        """State dimension n.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> cp.Polyhedron([[1, 0, 0]], [0]).dim
        3
        """
        return self.E.shape[1]

    @property
    def nconstraints(self):
        """Number of rows b of E.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> cp.Polyhedron([[1, 0], [0, 1]], [0, 0]).nconstraints
        2
        """
        return self.E.shape[0]

    @property
    def is_cone(self):
        """True when every f_k == 0, i.e. the paper's index set I_0.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> cp.Polyhedron([[1, -1], [1, 1]], [0, 0]).is_cone
        True
        """
        return bool(np.all(self.f == 0))

    @classmethod
    def universe(cls, dim):
        """The whole space R^dim (a polyhedron with no constraints).

        A region X^i of paper eq. (1) that covers the whole space.

        Parameters
        ----------
        dim : int
            Dimension n of the space.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> U = cp.Polyhedron.universe(2)
        >>> U.nconstraints, bool(U.contains([1e6, -1e6]))
        (0, True)
        """
        return cls(np.zeros((0, dim)), np.zeros(0), dim=dim)

    @classmethod
    def box(cls, lo, hi):
        """The box {lo <= x <= hi} (rows [I; -I], right-hand side [lo; -hi]).

        A helper to state regions of paper eq. (1) and domains for
        `PWASystem.check`.

        ``lo`` and ``hi`` are arrays of length n, or scalars with ``hi``
        or ``lo`` an array fixing n.

        Parameters
        ----------
        lo : array_like (n,) or float
            Lower corner.
        hi : array_like (n,) or float
            Upper corner.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> B = cp.Polyhedron.box([0, 0], [1, 2])
        >>> bool(B.contains([0.5, 1.5])), bool(B.contains([0.5, 2.5]))
        (True, False)
        """
        lo = np.atleast_1d(np.asarray(lo, dtype=float))
        hi = np.atleast_1d(np.asarray(hi, dtype=float))
        lo, hi = np.broadcast_arrays(lo, hi)
        n = lo.shape[0]
        return cls(np.vstack([np.eye(n), -np.eye(n)]),
                   np.concatenate([lo, -hi]), dim=n)

    def __repr__(self):
        return (f"Polyhedron(dim={self.dim}, constraints="
                f"{self.nconstraints}{', cone' if self.is_cone else ''})")

    # -- membership -------------------------------------------------------
    def slack(self, x):
        """Constraint values E x - f (>= 0 inside), shape (b,) or (N, b).

        The slacks of the region inequalities E x >= f of paper eq.
        (1).

        Parameters
        ----------
        x : array_like (n,) or (N, n)
            A point, or N points as rows.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> X = cp.Polyhedron([[1, 0], [0, 1]], [1, 2])
        >>> X.slack([3.0, 1.0]).tolist()
        [2.0, -1.0]
        >>> X.slack([[0, 0], [1, 2]]).shape
        (2, 2)
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 0 or x.shape[-1] != self.dim:
            raise DimensionError(
                f"point has shape {x.shape}, polyhedron lives in "
                f"R^{self.dim}; give points of length {self.dim}.")
        return x @ self.E.T - self.f

    def _scale(self, x):
        """Scale of the membership tolerance, max(1, |f_k|, ||E_k|| ||x||)."""
        x = np.asarray(x, dtype=float)
        xn = np.linalg.norm(x, axis=-1)
        return np.maximum(np.maximum(1.0, np.abs(self.f)),
                          np.multiply.outer(xn, self._row_norms))

    def contains(self, x, *, tol=None):
        """Whether ``x`` (shape (n,) or (N, n)) satisfies E x >= f.

        A row k may be violated by ``tol * max(1, |f_k|, ||E_k|| ||x||)``
        (a relative tolerance; default ``defaults['polyhedron.contains_rtol']``).  This
        is membership in the region X^i of paper eq. (1).

        Parameters
        ----------
        x : array_like (n,) or (N, n)
            A point, or N points as rows.
        tol : float, optional
            Relative membership tolerance; default
            ``defaults['polyhedron.contains_rtol']``, read at call time.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> X = cp.Polyhedron([[1.0]], [1.0])            # x >= 1
        >>> bool(X.contains([1.0 - 1e-12])), bool(X.contains([0.9]))
        (True, False)
        >>> X.contains([[0.0], [2.0]]).tolist()
        [False, True]
        """
        tol = get_default("polyhedron.contains_rtol", tol)
        s = self.slack(x)
        return np.all(s >= -tol * self._scale(x), axis=-1)

    def __contains__(self, x):
        return bool(self.contains(x))

    def active(self, x, *, tol=None):
        """Boolean mask of the rows that hold with equality at ``x``
        (within the tolerance of `contains`).

        The facets of a region X^i of paper eq. (1) that a trajectory
        touches.

        Parameters
        ----------
        x : array_like (n,) or (N, n)
            A point, or N points as rows.
        tol : float, optional
            Relative membership tolerance; default
            ``defaults['polyhedron.contains_rtol']``, read at call time.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> X = cp.Polyhedron([[1, 0], [0, 1]], [0, 0])
        >>> X.active([0.0, 2.0]).tolist()
        [True, False]
        """
        tol = get_default("polyhedron.contains_rtol", tol)
        s = self.slack(x)
        return np.abs(s) <= tol * self._scale(x)

    # -- LP based queries -------------------------------------------------
    def chebyshev_center(self, *, max_radius=None):
        """Centre and radius of the largest inscribed Euclidean ball.

        Used to decide whether a region of paper eq. (1) or a cell of
        paper eq. (20) has an interior.

        Solves the LP  max r  s.t.  E_k x - ||E_k|| r >= f_k  with
        `scipy.optimize.linprog`.

        Parameters
        ----------
        max_radius : float, optional
            Cap on r.  When the set contains arbitrarily large balls
            (unbounded sets) the returned radius is ``numpy.inf`` and the
            centre is that of a ball of radius ``max_radius`` (default 1).

        Returns
        -------
        center : ndarray, shape (n,) or None
            None when the set is empty.
        radius : float
            ``-inf`` for an empty set, 0 for a lower-dimensional one.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> c, r = cp.Polyhedron.box([0, 0], [2, 4]).chebyshev_center()
        >>> c.round(6).tolist()[0], round(r, 6)
        (1.0, 1.0)
        >>> cp.Polyhedron([[1, 0], [0, 1]], [0, 0]).chebyshev_center()[1]
        inf
        >>> cp.Polyhedron([[1.0], [-1.0]], [1.0, 0.0]).chebyshev_center()
        (None, -inf)
        """
        if max_radius is None:
            # E and f are read-only, so the answer can be kept: partitions
            # with many regions ask for it several times (construction,
            # admissible pairs, check)
            memo = self.__dict__.get("_chebyshev_memo")
            if memo is None:
                memo = self._chebyshev_center(None)
                self._chebyshev_memo = memo
            c, r = memo
            return (None if c is None else c.copy()), r
        return self._chebyshev_center(max_radius)

    def _chebyshev_center(self, max_radius):
        return chebyshev_lp(self.E, self.f, self._row_norms, max_radius,
                            self.contains)

    def product_chebyshev(self):
        """Chebyshev centre and radius in closed form when the set is a
        product of intervals along mutually orthogonal directions (a box,
        a strip, a grid cell, a joint cell of a linear abstraction), and
        clearly has interior; None otherwise (then `chebyshev_center`'s LP
        decides).  An extension beyond the paper: it removes the one LP per
        region that dominated the construction of partitions with
        thousands of boxes (issue 23).

        With u_k = E_k / ||E_k|| and every pair of rows either parallel
        (``abs(u_k' u_l) = 1``) or orthogonal (``u_k' u_l = 0``) to 1e-12, the set is
        {x : lo_d <= d' x <= hi_d} over the distinct directions d, so the
        largest inscribed ball has radius min_d (hi_d - lo_d) / 2 (infinite
        when no direction is bounded on both sides) and its centre is the
        midpoint along each two-sided direction; a one-sided direction puts
        the centre at the ball's radius (or 1 when it is infinite) inside
        its bound, as `chebyshev_center` does with its cap.  Empty and thin
        sets (some ``hi_d - lo_d <= 1e-9 max(1, abs(lo_d), abs(hi_d))``) return
        None.

        Returns
        -------
        (center, radius) or None

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> c, r = cp.Polyhedron.box([0, 0], [2, 4]).product_chebyshev()
        >>> c.tolist(), r
        ([1.0, 2.0], 1.0)
        >>> cp.Polyhedron([[1, 0], [0, 1]], [0, 0]).product_chebyshev()[1]
        inf
        >>> wedge = cp.Polyhedron([[1, 1], [1, -1], [-1, 0]], [0, 0, -1])
        >>> wedge.product_chebyshev() is None     # not a product: the LP
        True
        """
        return product_ball(self.E, self.f, self._row_norms)

    def is_empty(self):
        """True when no x satisfies E x >= f (LP feasibility).

        Regions of paper eq. (1) and cells of paper eq. (20) must
        not be empty.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> cp.Polyhedron([[1.0], [-1.0]], [1.0, 0.0]).is_empty()  # x>=1, x<=0
        True
        >>> cp.Polyhedron([[1.0], [-1.0]], [0.0, 0.0]).is_empty()  # x == 0
        False
        """
        center, _ = self.chebyshev_center()
        return center is None

    def has_interior(self, *, tol=None):
        """True when the Chebyshev radius exceeds
        ``tol * max(1, ||centre||)`` (default ``defaults['polyhedron.interior_rtol']``).

        The regions of paper eq. (1) must have interior.

        Parameters
        ----------
        tol : float, optional
            Relative interior tolerance; default
            ``defaults['polyhedron.interior_rtol']``, read at call time.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> cp.Polyhedron.box([0, 0], [1, 1]).has_interior()
        True
        >>> cp.Polyhedron.box([0, 0], [1, 0]).has_interior()   # a segment
        False
        """
        return self.interior_witness(tol=tol)[0] is not None

    def interior_witness(self, *, tol=None):
        """A point deep inside the set: the Chebyshev centre when the
        interior is non-empty (the test of `has_interior`), else None.

        The regions of paper eq. (1) must have interior; the witness
        is the point that error messages about empty or overlapping
        regions name.

        Parameters
        ----------
        tol : float, optional
            Relative interior tolerance; default
            ``defaults['polyhedron.interior_rtol']``, read at call time.

        Returns
        -------
        (center, radius)
            ``center`` is None when the radius is at most
            ``tol * max(1, ||centre||)`` (or the set is empty).

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> c, r = cp.Polyhedron.box([0, 0], [2, 2]).interior_witness()
        >>> c.round(6).tolist(), round(r, 6)
        ([1.0, 1.0], 1.0)
        >>> cp.Polyhedron.box([0, 0], [1, 0]).interior_witness()[0] is None
        True
        """
        tol = get_default("polyhedron.interior_rtol", tol)
        fast = self.product_chebyshev()
        if fast is not None and fast[1] > tol * max(
                1.0, float(np.linalg.norm(fast[0]))):
            return fast
        center, r = self.chebyshev_center()
        if center is None:
            return None, r
        if r > tol * max(1.0, float(np.linalg.norm(center))):
            return center, r
        return None, r

    def is_bounded(self):
        """True when the set is bounded (its recession cone {d : E d >= 0}
        is {0}); an empty set is bounded.

        An extension beyond the paper, used for plotting and vertices.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> cp.Polyhedron.box([0, 0], [1, 1]).is_bounded()
        True
        >>> cp.Polyhedron([[1, 0], [-1, 0]], [0, -1]).is_bounded()  # a strip
        False
        """
        if self.is_empty():
            return True
        n = self.dim
        if self.nconstraints < n + 1:
            return False
        En = self.E / np.maximum(self._row_norms,
                                 np.finfo(float).tiny)[:, None]
        for k in range(n):
            for sign in (1.0, -1.0):
                c = np.zeros(n)
                c[k] = -sign
                res = linprog(c, A_ub=-En, b_ub=np.zeros(self.nconstraints),
                              bounds=[(-1.0, 1.0)] * n, method="highs")
                if res.status != 0:
                    raise RegionError(
                        f"boundedness LP failed: {res.message}")
                if -res.fun > get_default("polyhedron.recession_tol"):
                    return False
        return True

    def remove_duplicate_rows(self, *, tol=None):
        """The same set without repeated constraints.

        Used on the pair regions of paper eq. (20).

        Rows are compared after scaling each (E_k, f_k) to a unit normal;
        two rows that agree within ``tol`` describe the same half-space
        and only the first is kept.  Intersections such as a pair's region
        {E_i x >= f_i} with {E_cj x >= f_cj} repeat the shared facets; the
        hybrid simulator sees one facet instead of a false corner.

        Parameters
        ----------
        tol : float, optional
            Relative row tolerance; default
            ``defaults['polyhedron.contains_rtol']``, read at call time.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> X = cp.Polyhedron([[1, 0], [2, 0], [0, 1]], [1, 2, 0])
        >>> X.remove_duplicate_rows().nconstraints
        2
        """
        tol = get_default("polyhedron.contains_rtol", tol)
        if self._no_duplicate_rows(tol):
            return self            # immutable: the same set, same rows
        keep, seen = [], []
        for k in range(self.nconstraints):
            nrm = self._row_norms[k]
            if nrm == 0:
                keep.append(k)
                continue
            row = np.append(self.E[k], self.f[k]) / nrm
            if any(np.allclose(row, r, rtol=0, atol=tol * max(1.0, abs(row[-1])))
                   for r in seen):
                continue
            seen.append(row)
            keep.append(k)
        return Polyhedron(self.E[keep], self.f[keep], dim=self.dim)

    def _no_duplicate_rows(self, tol):
        """True when `remove_duplicate_rows` (with ``tol``) would keep
        every row: the same comparison, for all pairs at once (one numpy
        pass instead of a loop of ``np.allclose``); cached per ``tol``
        (the rows are read-only).  The hybrid engine asks it of every
        region of every run."""
        cache = self.__dict__.setdefault("_nodup_cache", {})
        hit = cache.get(tol)
        if hit is not None:
            return hit
        m = self.nconstraints
        nz = self._row_norms != 0
        if m < 2 or np.count_nonzero(nz) < 2:
            ans = True
        elif m > _DEDUP_VECTOR_ROWS:
            ans = False            # the loop decides (memory m^2 n)
        else:
            R = (np.column_stack([self.E, self.f])[nz]
                 / self._row_norms[nz][:, None])
            if R.size <= _DEDUP_SCALAR_SIZE:
                # a few rows (most regions): Python floats, same test
                rows = R.tolist()
                ans = not any(
                    all(abs(a - b) <= tol * max(1.0, abs(rk[-1]))
                        for a, b in zip(rk, rj))
                    for k, rk in enumerate(rows) for rj in rows[:k])
            else:
                atol = tol * np.maximum(1.0, np.abs(R[:, -1]))
                close = np.all(np.abs(R[:, None, :] - R[None, :, :])
                               <= atol[:, None, None], axis=2)
                ans = not np.any(np.tril(close, -1))
        cache[tol] = ans
        return ans

    def intersect(self, other):
        """Intersection with another `Polyhedron` (rows stacked).

        Used to form the cells of paper eq. (20).

        Parameters
        ----------
        other : Polyhedron
            A polyhedron in the same dimension.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> X = cp.Polyhedron([[1.0]], [0.0])            # x >= 0
        >>> X = X.intersect(cp.Polyhedron([[-1.0]], [-1.0]))   # and x <= 1
        >>> X.nconstraints, bool(X.contains([0.5])), bool(X.contains([1.5]))
        (2, True, False)
        """
        if not isinstance(other, Polyhedron):
            raise PWATypeError(
                f"intersect expects a Polyhedron, got {type(other).__name__}; "
                "build one with Polyhedron(E, f) (E x >= f).")
        if other.dim != self.dim:
            raise DimensionError(
                f"cannot intersect polyhedra in R^{self.dim} and "
                f"R^{other.dim}.")
        return Polyhedron(np.vstack([self.E, other.E]),
                          np.concatenate([self.f, other.f]), dim=self.dim)

    # -- vertices and plotting ---------------------------------------------
    def _box_arrays(self, box):
        try:
            lo, hi = box
        except (TypeError, ValueError):
            raise DimensionError(
                "box must be a pair (lo, hi) of scalars or arrays of length "
                f"{self.dim}.") from None
        try:
            lo, hi = np.broadcast_arrays(
                np.asarray(lo, dtype=float).reshape(-1)
                if np.ndim(lo) else np.full(self.dim, float(lo)),
                np.asarray(hi, dtype=float).reshape(-1)
                if np.ndim(hi) else np.full(self.dim, float(hi)))
        except ValueError:
            raise DimensionError(
                f"box bounds have shapes {np.shape(lo)} and {np.shape(hi)}; "
                f"give scalars or arrays of length {self.dim}.") from None
        if lo.shape != (self.dim,):
            raise DimensionError(
                f"box bounds have length {lo.shape[0]}; the polyhedron lives "
                f"in R^{self.dim}.")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ModelError("box contains NaN or inf; give finite bounds.")
        if np.any(lo > hi):
            raise DimensionError("box has lo > hi in some coordinate.")
        return lo.astype(float), hi.astype(float)

    def vertices(self, *, box=None, tol=None):
        """Vertices of the polyhedron (clipped to ``box`` if given).

        Enumerates the n-row subsets of the (normalised) rows of E, solves
        each square system and keeps the solutions that satisfy every row
        within ``tol`` (as in `contains`), then removes duplicates.  Meant
        for small dimensions (n <= ~6); with more than 200000 subsets it
        uses `scipy.spatial.HalfspaceIntersection` from the Chebyshev centre.

        Parameters
        ----------
        box : (lo, hi), optional
            Clip to {lo <= x <= hi} (scalars or arrays of length n).
            Required when the set is unbounded.
        tol : float
            Membership tolerance (default ``defaults['polyhedron.contains_rtol']``).

        Returns
        -------
        ndarray, shape (V, n)
            The vertices; for n == 2 in counter-clockwise order, for n == 1
            sorted.  An empty set gives shape (0, n).

        Raises
        ------
        RegionError
            The set is unbounded and no ``box`` was given.

        Examples
        --------
        The triangle {x >= 0, y >= 0, x + y <= 1} (a region of paper eq.
        (1)):

        >>> import ctrl_pwa as cp
        >>> T = cp.Polyhedron([[1, 0], [0, 1], [-1, -1]], [0, 0, -1])
        >>> T.vertices().round(6).tolist()
        [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
        >>> Q = cp.Polyhedron([[1, 0], [0, 1]], [0, 0])   # quadrant: unbounded
        >>> Q.vertices(box=(-1, 2)).shape
        (4, 2)
        """
        n = self.dim
        P = self
        if box is not None:
            lo, hi = self._box_arrays(box)
            P = self.intersect(Polyhedron.box(lo, hi))
        elif not self.is_bounded():
            raise RegionError(
                f"{self!r} is unbounded; pass box=(lo, hi) to clip it "
                "before computing vertices.")
        center, r = P.chebyshev_center()
        if center is None:
            return np.zeros((0, n))
        keep_rows = P._row_norms > 0
        E = P.E[keep_rows] / P._row_norms[keep_rows, None]
        f = P.f[keep_rows] / P._row_norms[keep_rows]
        return vertex_points(E, f, center, r,
                             lambda X: P.contains(X, tol=tol))

    def _default_box(self, ax, dims):
        """Clipping box for `plot`: the axis limits on ``dims`` when the
        user fixed them, else [-10, 10]; other coordinates [-10, 10]."""
        n = self.dim
        lo = np.full(n, -_PLOT_HALF_WIDTH)
        hi = np.full(n, _PLOT_HALF_WIDTH)
        lims = (ax.get_xlim(), ax.get_ylim())
        auto = (ax.get_autoscalex_on(), ax.get_autoscaley_on())
        for d, lim, a in zip(dims, lims, auto):
            if not a:
                lo[d], hi[d] = min(lim), max(lim)
        return lo, hi

    def plot(self, ax=None, *, dims=(0, 1), box=None, **kwargs):
        """Draw the projection of the set on the coordinates ``dims``.

        An extension beyond the paper (drawing the regions of paper eq.
        (1), as in the paper's figures).

        Unbounded sets are first clipped to ``box``.  The vertices of the
        clipped set are projected on ``dims`` and their convex hull is drawn
        as a filled `matplotlib.patches.Polygon` (for n == 2 this is the set
        itself).  A 1-D set is drawn as a vertical band over its interval.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Defaults to ``plt.gca()``.
        dims : (int, int)
            Coordinates to draw (ignored for n == 1).
        box : (lo, hi), optional
            Clipping box (scalars or arrays of length n).  Default: the axis
            limits on ``dims`` if they were set by the user, else [-10, 10],
            and [-10, 10] in the other coordinates.
        **kwargs
            Passed to `matplotlib.patches.Polygon` (defaults: light blue
            fill, black edge).

        Returns
        -------
        matplotlib.patches.Polygon or None
            The artist, or None when the (clipped) set is empty.

        Examples
        --------
        >>> import matplotlib; matplotlib.use("Agg")
        >>> import matplotlib.pyplot as plt, ctrl_pwa as cp
        >>> fig, ax = plt.subplots()
        >>> T = cp.Polyhedron([[1, 0], [0, 1], [-1, -1]], [0, 0, -1])
        >>> patch = T.plot(ax=ax, facecolor="C1", alpha=0.5)
        >>> patch.get_xy().shape     # closed polygon: 3 vertices + first
        (4, 2)
        >>> plt.close(fig)
        """
        import matplotlib.pyplot as plt
        from matplotlib.patches import Polygon
        from scipy.spatial import ConvexHull, QhullError

        if ax is None:
            ax = plt.gca()
        n = self.dim
        if n == 1:
            dims = (0,)
        else:
            dims = tuple(int(d) for d in dims)
            if len(dims) != 2 or dims[0] == dims[1] or \
                    not all(0 <= d < n for d in dims):
                raise DimensionError(
                    f"dims={dims} must be two different coordinates in "
                    f"0..{n - 1}.")
        if box is None:
            box = None if self.is_bounded() else self._default_box(ax, dims)
        V = self.vertices(box=box)
        if len(V) == 0:
            return None
        opts = dict(kwargs)
        if not {"color", "fc", "facecolor"} & set(opts):
            opts["facecolor"] = "lightsteelblue"
        if not {"color", "ec", "edgecolor"} & set(opts):
            opts["edgecolor"] = "k"
        if n == 1:
            a, b = float(V[0, 0]), float(V[-1, 0])
            xy = np.array([[a, 0.0], [b, 0.0], [b, 1.0], [a, 1.0]])
            patch = Polygon(xy, closed=True,
                            transform=ax.get_xaxis_transform(), **opts)
        else:
            pts = dedup(V[:, list(dims)])
            if len(pts) >= 3:
                try:
                    hull = ConvexHull(pts)
                    pts = pts[hull.vertices]
                except QhullError:      # collinear: draw a segment
                    pts = order_along_line(pts)
            else:
                pts = order_along_line(pts)
            patch = Polygon(pts, closed=True, **opts)
        ax.add_patch(patch)
        ax.autoscale_view()
        return patch

